"""The Python API: run campaigns from a notebook or a script; the command line (:mod:`study.cli`) is a thin layer
over it.

>>> import study
>>> results = study.run("campaigns/quick.toml", out="reports/runs/quick")  # doctest: +SKIP
>>> results.pareto.head()  # doctest: +SKIP

Every problem is an exception: :class:`~study.campaign.parse.CampaignError` for bad input (raised before anything is
written or any worker started, except loky's, which start while the campaign is planned and are stopped again),
``KeyboardInterrupt`` for Ctrl-C, :class:`~study.execution.parallel.ClusterLost`,
:class:`~study.execution.parallel.WorkerLost` and
:class:`~study.execution.parallel.ChunkTimeout` for lost or stalled workers,
:class:`~study.execution.observers.ReplayMismatch` for a
continued run whose replay differs from its checkpoint, :class:`RunStopped` for any other error while the run
went (a programming error in an evaluation: nothing of its generation was stored),
:class:`~study.execution.engine.AllDesignsFailed` after the results of a run in which every design failed are written,
and :class:`~study.report.pages.ReportError` when the results are complete but a report could not be drawn.
A run that stops early is continued by calling :func:`run` again with the same arguments.
"""

from __future__ import annotations

import os
from pathlib import Path

from .campaign.parse import Campaign, CampaignError, load_campaign
from .common.results import RunResults, load_run

__all__ = ["RunStopped", "load_campaign", "load_run", "run", "run_batch"]


class RunStopped(RuntimeError):
    """A run stopped on an error that is not a failed design (its cause is chained; the traceback is in each
    run's ``run.log``, listed in :attr:`logs`)."""

    def __init__(self, message: str, logs: list[Path]) -> None:
        super().__init__(message)
        self.logs = logs


def run(
    campaign: Campaign | str | os.PathLike[str],
    *,
    out: str | os.PathLike[str] | None = None,
    n_jobs: int | str | None = "auto",
    backend: str | None = None,
    resume: bool = False,
    report: bool = True,
    restart: bool = False,
    scheduler: str | None = None,
    cache: str | os.PathLike[str] | bool | None = None,
    chunk_timeout: float | None = None,
    progress: str | None = "auto",
    security=None,
) -> RunResults:
    """Run one campaign to its end and return its results.

    Parameters
    ----------
    campaign : Campaign or path of a campaign file
    out : run directory (default: the campaign's ``[output] directory``)
    n_jobs : worker processes, "auto" (the cores, where the evaluations pay for them) or None for the campaign's
        ``[execution] n_jobs``
    backend : "loky" or "dask" (None: the campaign's)
    resume : continue the run the directory holds (the default anyway when it holds a run of the same campaign
        and key; a finished run is replayed from its store, computing nothing)
    report : write ``report/`` after the run
    restart : start over in place a run whose campaign or key changed
    scheduler : dask scheduler address or "local" (None: the campaign's)
    cache : shared evaluation cache directory, False for none, None for the campaign's
    chunk_timeout : seconds a chunk may take (None: the campaign's, else derived from the measured chunk cost)
    progress : "auto" (to stderr: a bar on a terminal, else a line per generation), "lines", "bar", or None
        (nothing)
    security : distributed.security.Security for a tls:// dask scheduler (None: dask's configuration;
        :func:`study.campaign.cluster.make_security`)

    Returns
    -------
    RunResults

    Raises
    ------
    CampaignError, KeyboardInterrupt, ClusterLost, WorkerLost, ChunkTimeout, ReplayMismatch, RunStopped,
    AllDesignsFailed
        Module docstring.
    """
    del resume  # continuing is what a directory holding the same run always does; the flag says it is meant
    return run_batch(
        [campaign],
        out=out,
        n_jobs=n_jobs,
        backend=backend,
        report=report,
        restart=restart,
        scheduler=scheduler,
        cache=cache,
        chunk_timeout=chunk_timeout,
        progress=progress,
        security=security,
        _per_campaign=False,
    )[0]


def run_batch(
    campaigns: list[Campaign | str | os.PathLike[str]],
    *,
    out: str | os.PathLike[str] | None = None,
    n_jobs: int | str | None = "auto",
    backend: str | None = None,
    report: bool = True,
    restart: bool = False,
    scheduler: str | None = None,
    cache: str | os.PathLike[str] | bool | None = None,
    chunk_timeout: float | None = None,
    progress: str | None = "auto",
    security=None,
    _per_campaign: bool = True,
) -> list[RunResults]:
    """Run several campaigns side by side, sharing the workers and the cache (each in ``out/<name>``, or its own
    ``[output] directory``); with ``report``, each run's report and, for two or more optimisations, a comparison
    in ``out/compare``. Parameters, returns and exceptions as :func:`run`, one result per campaign."""
    from .campaign.plan import RunLock, check_directory, plan_batch
    from .execution.engine import Run, execute
    from .execution.observers import default_observers
    from .execution.parallel import Executor
    from .execution.progress import Progress

    if progress not in ("auto", "lines", "bar", None):
        raise ValueError(f"progress = {progress!r} is not allowed; expected 'auto', 'lines', 'bar' or None")
    loaded = [c if isinstance(c, Campaign) else load_campaign(c) for c in campaigns]
    # loky's workers spawn and import while the rest is planned (they write nothing; stopped again on bad input)
    executor = _early_executor(loaded, n_jobs, backend, chunk_timeout)
    try:
        plan = plan_batch(
            loaded,
            out=None if out is None else Path(out),
            per_campaign_out=_per_campaign,
            n_jobs=n_jobs,
            backend=backend,
            scheduler=scheduler,
            cache=cache if cache is None or cache is False else Path(cache),
            restart=restart,
            chunk_timeout=chunk_timeout,
            security=security,
        )
    except BaseException:
        if executor is not None:
            executor.close()
        raise
    if executor is None:
        executor = Executor(
            plan.n_jobs,
            plan.backend,
            plan.scheduler,
            plan.chunks_per_worker,
            chunk_timeout=plan.chunk_timeout,
            expensive=plan.expensive,
            security=plan.security,
        )
    locks: list[RunLock] = []
    caches: dict = {}
    runs: list[Run] = []
    try:
        try:  # nothing is written before every run is planned; then each directory is locked and checked again
            for rp in plan.runs:
                locks.append(RunLock(rp.directory))
                rp.state = check_directory(rp.directory, rp.campaign, rp.key, "--out", restart=restart)
        except CampaignError:
            for lock in locks:
                lock.release(remove_created=True)
            locks = []
            raise
        tty = {"auto": None, "lines": False, "bar": True}.get(progress)
        shown = None if progress is None else Progress(tty=tty)
        runs = [Run(rp, caches, default_observers(shown)) for rp in plan.runs]
        with executor:
            try:
                results = execute(runs, executor)
            except KeyboardInterrupt:
                raise
            except Exception as error:
                if _known(error):
                    raise
                _log_early_stop(runs, error)
                where = ", ".join(str(r.directory / "run.log") for r in runs)
                raise RunStopped(
                    f"the run stopped: {type(error).__name__}: {error} (not a failed design: nothing of this "
                    f"generation was stored; traceback in {where})",
                    [r.directory / "run.log" for r in runs],
                ) from error
        for store in caches.values():
            store.close()
        report_error = None
        if report:
            n = None if plan.n_jobs == "auto" else plan.n_jobs
            report_error = _reports(runs, out if _per_campaign and len(runs) > 1 else None, n)
        _raise_if_all_failed(runs)
        if report_error is not None:  # the results are complete; only the report stage failed
            raise report_error
        return results
    finally:
        executor.close()
        for store in caches.values():
            store.close()
        for lock in locks:
            lock.release()


def _early_executor(campaigns: list[Campaign], n_jobs, backend, chunk_timeout):
    """The loky executor of a batch, started now, if its settings are valid and it would use workers from the
    first generation; None otherwise (dask, n_jobs = 1, an invalid setting: planning says why)."""
    from .execution.parallel import Executor

    if (backend or campaigns[0].backend) != "loky":
        return None
    if n_jobs is None:
        asked = [c.n_jobs for c in campaigns]
        n_jobs = "auto" if "auto" in asked else max(asked)
    if n_jobs != "auto" and not (isinstance(n_jobs, int) and n_jobs > 1):
        return None
    timeouts = [c.chunk_timeout for c in campaigns if c.chunk_timeout is not None]
    expensive = any(c.base.manoeuvres or c.base.scenarios for c in campaigns)
    timeout = chunk_timeout if chunk_timeout is not None else (max(timeouts) if timeouts else None)
    return Executor(
        n_jobs, "loky", chunks_per_worker=campaigns[0].chunks_per_worker, chunk_timeout=timeout, expensive=expensive
    ).start()


def _known(error: BaseException) -> bool:
    """Whether ``error`` is one the API raises as it is (bad input found late, lost or stalled workers)."""
    from .execution.engine import RunError
    from .execution.observers import ReplayMismatch
    from .execution.parallel import ChunkTimeout, ClusterLost, WorkerLost
    from .execution.store import StoreError

    known = (ClusterLost, WorkerLost, ChunkTimeout, ReplayMismatch, CampaignError, RunError, StoreError)
    return isinstance(error, known)


def _log_early_stop(runs, error: BaseException) -> None:
    """A run that stopped before its observers started: its traceback is logged here."""
    import contextlib
    import traceback

    for r in runs:
        if r.evaluator is None:
            with contextlib.suppress(OSError, ValueError):
                r.log("stopped before it started: " + "".join(traceback.format_exception(error)).rstrip())


def _raise_if_all_failed(runs) -> None:
    from .execution.engine import AllDesignsFailed

    failed = [r for r in runs if r.n_evaluations and r.n_failed == r.n_evaluations]
    if failed:
        r = failed[0]
        message, n = r.error_counts.most_common(1)[0]
        raise AllDesignsFailed(
            f"{r.campaign.name}: every one of its {r.n_evaluations} designs failed; commonest error: "
            f"{message} ({n} times)"
        )


def _reports(runs, batch_out, n_jobs) -> None:
    """Each run's report, then (a batch of two or more optimisations) their comparison; a report that could not
    be drawn is :class:`study.report.pages.ReportError` (raised after the comparison and the runs' own checks, by
    :func:`run_batch`: the results are complete)."""
    import sys

    from .execution.vectorised import evaluate_designs
    from .report.pages import build_reports

    report_error = build_reports([r.directory for r in runs], n_jobs=n_jobs, evaluate=evaluate_designs)
    failed = set() if report_error is None else {d for d, _ in report_error.failures}
    for r in runs:
        if r.directory not in failed:
            r.log(f"report written to {r.directory / 'report'}")
    if report_error is not None:
        return report_error
    optimised = [r.directory for r in runs if r.campaign.kind == "optimisation"]
    if len(runs) < 2 or len(optimised) < 2:
        return
    from .common.safety import check_output_directory
    from .report.compare import CompareError, build_comparison

    target = (Path(batch_out) if batch_out is not None else Path(os.path.commonpath(optimised))) / "compare"
    try:
        check_output_directory(target, "the batch's comparison")
        paths = build_comparison(optimised, target)
    except (CompareError, CampaignError) as error:  # e.g. a run without a feasible front: the runs are done
        print(f"comparison not written: {error}", file=sys.stderr)
        return
    print(f"comparison of {len(optimised)} runs: wrote {paths[-1]}", file=sys.stderr)
    return None
