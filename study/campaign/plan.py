"""Plan, then run: every input of a ``run`` or ``batch`` command is checked before a byte is written or a worker
started.

:func:`plan_batch` reads every campaign, checks the names (one path component each, distinct in a batch), the
output directories (not a file or below one, distinct, holding no run or a run of the same campaign and the
same key), the cache directory, evaluates the reference configurations and resolves every bound (finite,
lower below upper), and checks the dask scheduler (the address parses, something answers, it speaks dask's
protocol, it has workers; every wait bounded). Any problem is a :class:`~study.campaign.parse.CampaignError` naming
the file (or the command-line option) and the key: exit status 2, nothing written.

A directory that holds a run of the same campaign and key is *continued* (replayed from its store; a finished
run computes nothing). One whose key changed (the model's source, numpy/scipy/pymoo, the resolved base) is
refused, naming what changed, unless ``--restart`` asks to start it over in place. :class:`RunLock` holds a run
directory for as long as a run uses it.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import socket
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..common.provenance import changed_entries
from ..common.safety import check_run_directory, clean_temporaries, is_temporary, open_nofollow, refuse_symlinks
from ..common.scoring import ResolvedBound
from .cluster import parse_address, resolve_scheduler
from .design import FAILURES, DesignContext
from .parse import Campaign, CampaignError, load_campaign

__all__ = ["BatchPlan", "RunLock", "RunPlan", "check_campaign", "check_directory", "check_scheduler", "plan_batch"]

RUN_FILES = (
    "manifest.json",
    "evaluations.parquet",
    "checkpoint.json",
    "campaign.toml",
    "evaluations.csv",
    "pareto.csv",
    "history.csv",
    "references.csv",
    "run.log",
)
RUN_DIRS = ("store", "report")
HANDSHAKE_MARKER = b"pickle-protocol"  # in the first message a dask scheduler sends on every new connection


@dataclass
class RunPlan:
    """One checked run: its campaign, directory (absolute), design context, key, references, bounds, cache
    directory, and ``state`` ("new", "continue" or "restart")."""

    campaign: Campaign
    directory: Path
    ctx: DesignContext
    references: dict[str, dict[str, float]]
    bounds: list[ResolvedBound]
    cache_dir: Path | None
    state: str

    @property
    def key(self) -> dict[str, str]:
        """The run's design key (:meth:`study.campaign.design.DesignContext.key`)."""
        return self.ctx.key()


@dataclass
class BatchPlan:
    """Checked runs and the execution settings they share."""

    runs: list[RunPlan]
    n_jobs: int | str
    backend: str
    scheduler: str
    chunks_per_worker: int | None  # None: chosen by the evaluations' cost (study.execution.parallel.Executor)
    chunk_timeout: float | None = None
    argv: list[str] = field(default_factory=list)
    security: object = None  # distributed.security.Security for a dask scheduler

    @property
    def expensive(self) -> bool:
        """Whether any run evaluates transient manoeuvres or load cases (``n_jobs = "auto"`` then uses the
        workers from the first generation)."""
        return any(rp.campaign.base.manoeuvres or rp.campaign.base.scenarios for rp in self.runs)


def _no_file_on_the_way(path: Path, where: str) -> None:
    for p in (path, *path.parents):
        if p.exists():
            if not p.is_dir():
                what = "is a file" if p == path else f"is below {p}, which is a file"
                raise CampaignError(f"{where}: {path} {what}; expected a directory")
            return


def check_directory(directory: Path, campaign: Campaign, key: dict[str, str], where: str, *, restart: bool) -> str:
    """Whether ``directory`` can take the run: "new", "continue" (a run of the same campaign and key) or
    "restart" (``restart`` and a run is there); raises :class:`CampaignError` otherwise."""
    _no_file_on_the_way(directory, where)
    if not directory.exists():
        return "new"
    check_run_directory(directory)
    entries = {e.name for e in directory.iterdir() if not is_temporary(e.name)} - {".lock"}
    manifest_path = directory / "manifest.json"
    if not manifest_path.exists():
        if entries:
            raise CampaignError(
                f"{where}: {directory} is not empty and holds no run (no manifest.json); choose another directory"
            )
        return "new"
    if restart:  # whatever the manifest holds, damaged included: the run starts over in place
        return "restart"
    try:
        old = json.loads(manifest_path.read_text(encoding="utf-8"))
        if not isinstance(old, dict):
            raise ValueError(f"expected a JSON object, got {type(old).__name__}")
    except (OSError, ValueError) as error:  # JSONDecodeError and UnicodeDecodeError are ValueErrors
        raise CampaignError(
            f"{where}: {manifest_path} is unreadable ({error}); pass --restart or another --out"
        ) from None
    if old.get("campaign_source_sha256") != campaign.source_sha256:
        raise CampaignError(
            f"{where}: {directory} holds a run of another campaign file ({old.get('campaign_file')}); "
            "pass --restart to start it over in place, or --out for a new directory"
        )
    changes = changed_entries(old.get("key"), key)
    if changes:
        raise CampaignError(
            f"{where}: {directory} holds a run made with another {'; '.join(changes)}: it cannot be continued; "
            "pass --restart to start it over in place, or --out for a new directory"
        )
    return "continue"


def clear_run(directory: Path) -> None:
    """Remove a run's files from ``directory`` (``--restart``), nothing else (a symbolic link is removed, never
    followed)."""
    for name in RUN_FILES:
        (directory / name).unlink(missing_ok=True)
    for name in RUN_DIRS:
        path = directory / name
        if path.is_symlink():
            path.unlink()
        elif path.is_dir():
            shutil.rmtree(path)


def _resolve_bounds(campaign: Campaign, references: dict[str, dict[str, float]]) -> list[ResolvedBound]:
    out = []
    for i, c in enumerate(campaign.constraints):
        values = {}
        for side, bound in (("upper", c.upper), ("lower", c.lower)):
            if bound is None:
                continue
            value = bound.resolve(c.index, references)
            if not np.isfinite(value):
                raise CampaignError(
                    f"{campaign.path}: [constraints.{i + 1}.{side}] = {bound.factor:g} x {c.index} of "
                    f"{bound.relative_to!r}, which is {value} ({bound.relative_to!r} has no finite {c.index}); "
                    "expected a bound with a finite value"
                )
            values[side] = value
            out.append(ResolvedBound(c.index, side, float(value)))
        if len(values) == 2 and values["lower"] > values["upper"]:
            raise CampaignError(
                f"{campaign.path}: [constraints.{i + 1}.lower] resolves to {values['lower']:.6g}, above upper = "
                f"{values['upper']:.6g}: no design can meet it; expected lower <= upper"
            )
    return out


def _references(campaign: Campaign, ctx: DesignContext) -> dict[str, dict[str, float]]:
    out = {}
    for name in sorted(campaign.references_needed()):
        try:
            out[name] = ctx.reference(name)
        except FAILURES as error:
            raise CampaignError(
                f"{campaign.path}: [base] the reference configuration {name!r} cannot be evaluated under this base: "
                f"{type(error).__name__}: {error}"
            ) from None
    return out


def check_campaign(campaign: Campaign) -> tuple[DesignContext, dict[str, dict[str, float]], list[ResolvedBound]]:
    """What a campaign needs besides its file being valid: its design context, the reference configurations
    evaluated under its base, and its bounds resolved (finite, lower <= upper).

    Raises
    ------
    CampaignError
        Naming the file and the key.
    """
    ctx = DesignContext(campaign.base, campaign.variable_names)
    references = _references(campaign, ctx)
    return ctx, references, _resolve_bounds(campaign, references)


def check_scheduler(
    address: str, where: str, *, timeout: float = 5.0, worker_wait: float = 10.0, security=None
) -> None:
    """Check that a dask scheduler with workers answers at ``address`` (``tcp://HOST:PORT`` or
    ``tls://HOST:PORT``; "local" passes).

    Every step is bounded: a TCP connection (``timeout`` s), for tcp the scheduler's handshake, which a dask
    scheduler sends unasked on every connection (``timeout`` s; an HTTP server sends nothing), then dask's own
    handshake and an ``identity`` request with nothing unpickled (:func:`study.campaign.cluster.probe_scheduler`), until
    it has at least one worker (``worker_wait`` s). ``security``: a :class:`distributed.security.Security`
    (default: dask's configuration).

    Raises
    ------
    CampaignError
        Naming ``where`` (the option or the file and key) and what was found.
    """
    if address == "local":
        return
    parsed = parse_address(address)
    if parsed is None:
        raise CampaignError(
            f"{where} = {address!r} is not allowed; expected 'local' or tcp://HOST:PORT (tls://HOST:PORT with TLS)"
        )
    scheme, host, port = parsed
    try:
        sock = socket.create_connection((host, port), timeout=timeout)
    except OSError as error:
        raise CampaignError(f"{where} = {address!r}: cannot reach the dask scheduler: {error}") from None
    data = b""
    with sock:
        sock.settimeout(timeout)
        try:
            while scheme == "tcp" and HANDSHAKE_MARKER not in data and len(data) < 4096:
                chunk = sock.recv(4096)
                if not chunk:
                    break
                data += chunk
        except OSError:
            pass
    if scheme == "tcp" and HANDSHAKE_MARKER not in data:
        raise CampaignError(
            f"{where} = {address!r}: something answers there, but not a dask scheduler "
            f"(no dask handshake within {timeout:g} s)"
        )
    try:
        from .cluster import make_security, probe_scheduler
    except ImportError:
        raise CampaignError(f"{where}: the dask backend needs dask.distributed: pip install -e '.[dask]'") from None
    security = make_security() if security is None else security
    probe_scheduler(f"{scheme}://{host}:{port}", where, security, timeout=timeout, worker_wait=worker_wait)


def plan_batch(
    paths: list[Path],
    *,
    out: Path | None,
    per_campaign_out: bool,
    n_jobs: int | str | None = None,
    backend: str | None = None,
    scheduler: str | None = None,
    cache: Path | bool | None = None,
    restart: bool = False,
    scheduler_timeout: float = 5.0,
    chunk_timeout: float | None = None,
    security=None,
) -> BatchPlan:
    """Check every input of a ``run`` (one path, ``per_campaign_out`` false) or ``batch`` command.

    Parameters
    ----------
    paths : campaign files (or campaigns already read)
    out : run directory (``run``) or parent directory (``batch``: each run in ``out/<name>``); None: each
        campaign's ``[output] directory``
    n_jobs, backend, scheduler : command-line overrides of ``[execution]`` (None: the campaigns'; n_jobs: a
        positive integer or "auto")
    cache : command-line override of ``[output] cache``: a directory, False for none, None for the campaigns'
    restart : start runs over in place when their directory holds a run
    scheduler_timeout : seconds for each step of the scheduler check
    chunk_timeout : override of ``[execution] chunk_timeout``, s
    security : :class:`distributed.security.Security` for a dask scheduler (None: dask's configuration)

    Raises
    ------
    CampaignError
        The first problem found, naming the file (or option) and the key.
    """
    campaigns = [p if isinstance(p, Campaign) else load_campaign(p) for p in paths]
    paths = [c.path for c in campaigns]
    names = [c.name for c in campaigns]
    if len(set(names)) != len(names):
        raise CampaignError(f"{', '.join(map(str, paths))}: [campaign.name] must differ within a batch; got {names}")
    if n_jobs is not None and n_jobs != "auto" and not (isinstance(n_jobs, int) and n_jobs >= 1):
        raise CampaignError(f"--n-jobs = {n_jobs!r} is not allowed; expected 'auto' or a positive integer")
    first = campaigns[0]
    if n_jobs is None:  # the campaigns': "auto" if any says so, else the largest
        asked = [c.n_jobs for c in campaigns]
        n_jobs = "auto" if "auto" in asked else max(asked)
    backend = backend or first.backend
    runs = []
    seen: dict[Path, str] = {}
    for c in campaigns:
        if out is None:
            directory, where = c.output, f"{c.path}: [output.directory]"
        else:
            directory, where = (out / c.name if per_campaign_out else out), "--out"
        directory = Path(os.path.abspath(directory))
        if directory in seen:
            raise CampaignError(f"{where}: {directory} is also the directory of campaign {seen[directory]!r}")
        seen[directory] = c.name
        ctx, references, bounds = check_campaign(c)
        state = check_directory(directory, c, ctx.key(), where, restart=restart)
        # the command line's --out wins over the file's [output], its cache included: only --cache adds one
        cache_root = (c.cache if out is None else None) if cache is None else (cache or None)
        cache_dir = None
        if cache_root is not None:
            cache_dir = Path(os.path.abspath(cache_root)) / ctx.fingerprint()
            _no_file_on_the_way(cache_dir, "--cache" if cache else f"{c.path}: [output.cache]")
            refuse_symlinks(cache_dir.parent, [cache_dir.name])
            refuse_symlinks(cache_dir, recursive=True)
        runs.append(RunPlan(c, directory, ctx, references, bounds, cache_dir, state))
    if backend == "dask":
        # a remote address only from the command line or the user's dask configuration (study.campaign.cluster)
        scheduler, where = resolve_scheduler(scheduler, first.scheduler)
        if where == "[execution.scheduler]":
            where = f"{first.path}: [execution.scheduler]"
        try:
            from .cluster import make_security

            security = make_security() if security is None else security
        except ImportError:
            raise CampaignError(f"{where}: the dask backend needs dask.distributed: pip install -e '.[dask]'") from None
        check_scheduler(scheduler, where, timeout=scheduler_timeout, security=security)
    else:
        scheduler = scheduler or first.scheduler
    if chunk_timeout is not None and not chunk_timeout > 0:
        raise CampaignError(f"--chunk-timeout = {chunk_timeout!r} is not allowed; expected a positive number")
    timeouts = [c.chunk_timeout for c in campaigns if c.chunk_timeout is not None]
    if chunk_timeout is not None:
        timeouts = [chunk_timeout]
    timeout = max(timeouts) if timeouts else None
    return BatchPlan(runs, n_jobs, backend, scheduler, first.chunks_per_worker, timeout, security=security)


class RunLock:
    """An exclusive lock on a run directory (``DIR/.lock``, ``fcntl.flock``), released by :meth:`release` or
    when the process ends (even by ``kill -9``). A ``.lock`` that is a symbolic link is refused, never
    followed. Once it holds the lock, it removes the temporary files a killed run left
    (:func:`study.common.safety.clean_temporaries`; ``removed`` lists them)."""

    def __init__(self, directory: Path) -> None:
        import fcntl

        self.directory = directory
        self.created = not directory.exists()
        directory.mkdir(parents=True, exist_ok=True)
        fd = open_nofollow(directory / ".lock", os.O_RDWR | os.O_CREAT)
        self._handle = os.fdopen(fd, "r+", encoding="utf-8")
        try:
            fcntl.flock(self._handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._handle.seek(0)
            holder = self._handle.read().strip() or "?"
            self._handle.close()
            raise CampaignError(
                f"{directory}: is in use by another run (pid {holder}); wait for it to end or choose another --out"
            ) from None
        self._handle.seek(0)
        self._handle.truncate()
        self._handle.write(str(os.getpid()))
        self._handle.flush()
        self.removed = clean_temporaries(directory)

    def release(self, *, remove_created: bool = False) -> None:
        """Release the lock; with ``remove_created``, remove the directory if this lock created it (and it
        holds nothing else)."""
        if not self._handle.closed:
            self._handle.close()
        if remove_created and self.created:
            (self.directory / ".lock").unlink(missing_ok=True)
            with contextlib.suppress(OSError):
                self.directory.rmdir()
