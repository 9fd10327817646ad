"""Dispatch of design evaluations to workers through :mod:`joblib`: in this process, loky workers, or a dask cluster.

One process model: the calling process drives the runs, observes them and writes every file; workers only
evaluate. Designs travel in chunks (``chunks_per_worker`` per worker per generation: an evaluation costs far less
than a task's dispatch, and a stacked evaluation of many designs costs less per design than one of few).
:func:`evaluate_chunk` is the one function that evaluates designs, wherever they go; its result is a pure
function of the chunk, so where and in how many chunks designs are evaluated changes nothing, bit for bit.

Every backend is a :class:`joblib.Parallel` kept open for the whole run (its workers are reused from one
generation to the next; one more for each generation of a batch's runs under way at the same time, all on the
same workers) and called with ``return_as="generator"``: the chunks are dispatched at once and the calling
process does the bookkeeping, and the other runs' ask and tell, while the workers compute.

- ``"loky"``: joblib's loky backend on this machine; each worker limits its BLAS pools to one thread and ends
  with its parent, in the executor's initialiser (:func:`worker_setup`). A killed worker breaks the pool: the
  generation's chunks go again to a fresh pool (:data:`WORKER_RETRIES` times).
- ``"dask"``: joblib's dask backend on a ``dask.distributed`` client (a LocalCluster on loopback, or a running
  scheduler). A chunk travels with its task (a tuple, which joblib never scatters to one worker's memory), with
  retries, so the scheduler recomputes the chunk of a worker that dies on another.

Each chunk has a timeout (:attr:`Executor.chunk_timeout`; by default derived from the slowest generation seen):
a stalled worker ends the run with :class:`ChunkTimeout` instead of hanging it.

``n_jobs = "auto"`` uses the cores only where a generation's evaluations pay for the dispatch: from the start when
the campaign says its evaluations are expensive (transient manoeuvres, load cases), otherwise once a generation
evaluated in this process (not the first, which also builds the design context) has cost at least
:data:`AUTO_GENERATION_S`. Until the pool's workers have started
(their spawn and imports take a second or more), generations of evaluations not known to be expensive are
evaluated in this process; expensive ones wait for the workers.
"""

from __future__ import annotations

import multiprocessing
import os
import time
from contextlib import nullcontext as _nothing
from dataclasses import dataclass

import numpy as np

__all__ = [
    "AUTO_GENERATION_S",
    "ChunkTimeout",
    "ClusterLost",
    "Executor",
    "Pending",
    "Task",
    "WorkerLost",
    "available_cores",
    "evaluate_chunk",
    "limit_blas_threads",
    "worker_setup",
]

DASK_RETRIES = 3
WORKER_RETRIES = 2  # a generation whose loky worker was killed is sent again to a fresh pool this many times
EXPENSIVE_CHUNKS_PER_WORKER = 4
"""Chunks per worker and generation where evaluations are expensive (transient manoeuvres, load cases), unless
the campaign sets ``[execution] chunks_per_worker``: a transient's cost varies with the design (a wheel that lifts
off takes more steps), a generation ends with its slowest chunk, and a chunk's round trip (milliseconds) is small
against a chunk of such evaluations."""
# n_jobs = "auto": a generation evaluated in this process that costs at least this uses the workers from then on
# (a loky round trip costs a few ms a chunk; below this the serial ask and tell dominate anyway)
AUTO_GENERATION_S = 0.25
FIRST_CHUNK_TIMEOUT_S = 300.0  # before any generation was measured: workers may still be importing
MIN_CHUNK_TIMEOUT_S = 30.0
TIMEOUT_FACTOR = 20.0  # the default timeout: this many times the slowest generation seen so far
_CONTEXTS: dict = {}
_LIMITED = False


class ClusterLost(RuntimeError):
    """The dask scheduler (or every worker) was lost while a run was going."""


class WorkerLost(RuntimeError):
    """A loky worker died, again and again, while the run needed it."""


class ChunkTimeout(RuntimeError):
    """A chunk did not come back within the chunk timeout (a stalled worker)."""


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity where the platform says, else the CPU count)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


def limit_blas_threads() -> None:
    """Limit this process's BLAS thread pools to one thread (once per process; :mod:`threadpoolctl`): the
    loky workers' initialiser, a dask worker's first chunk, and this process when it evaluates."""
    global _LIMITED
    if not _LIMITED:
        from threadpoolctl import threadpool_limits

        threadpool_limits(limits=1, user_api="blas")
        _LIMITED = True


def _watch_parent(parent: int, interval: float = 0.25) -> None:
    """End this process within ``interval`` s of the death of its parent, process ``parent`` (a daemon thread
    that polls the parent's pid: a worker orphaned by a ``kill -9`` of the run would otherwise sit idle for loky's
    idle timeout); at once if it is already gone."""
    import threading

    if os.getppid() != parent:
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(interval)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="watch-parent", daemon=True).start()


def worker_setup(parent: int) -> None:
    """The loky workers' initialiser (``parent``: the pid of the process that drives the run): Ctrl-C ignored
    (the parent stops the workers), an end with the parent, the evaluation modules imported (so that a worker is
    ready, :meth:`Executor.submit`, once it can evaluate), and one BLAS thread (:func:`limit_blas_threads`)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _watch_parent(parent)
    from . import vectorised  # noqa: F401  (first: the BLAS libraries it loads, scipy's too, are then limited)

    limit_blas_threads()


def _context(base, variables: tuple[str, ...]):
    from ..campaign.design import DesignContext

    key = (repr(base), variables)
    ctx = _CONTEXTS.get(key)
    if ctx is None:
        ctx = _CONTEXTS[key] = DesignContext(base, variables)
    return ctx


def evaluate_chunk(base, variables: tuple[str, ...], xs: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Evaluate the designs ``xs`` (n, n_var) of one namespace, as a stack
    (:func:`study.execution.vectorised.evaluate_designs`).

    Parameters
    ----------
    base : study.campaign.design.BaseConfig; what the designs share
    variables : tuple of str; the names of the columns of ``xs``
    xs : numpy.ndarray, shape (n, n_var); the designs

    Returns
    -------
    values : numpy.ndarray, shape (n, n_out); outputs in :attr:`DesignContext.columns` order, NaN for a failed
        design
    errors : list of str; "" or the failure's message, per design

    A failure (:data:`study.campaign.design.FAILURES`) is a recorded design; any other exception propagates, with a
    note naming the chunk's designs.
    """
    from .vectorised import evaluate_designs

    limit_blas_threads()
    ctx = _context(base, variables)
    try:
        return evaluate_designs(ctx, xs)
    except Exception as error:
        designs = [dict(zip(variables, x.tolist(), strict=True)) for x in np.asarray(xs)]
        error.add_note(f"while evaluating the design(s) {designs}")
        raise


def _evaluate(chunk: tuple) -> tuple[np.ndarray, list[str]]:
    """:func:`evaluate_chunk` of ``(base, variables, xs)``: one argument, a tuple, so that joblib's dask backend
    sends it with the task (it scatters large weak-referenceable arguments to one worker, whose death would lose
    them)."""
    return evaluate_chunk(*chunk)


@dataclass(frozen=True)
class Task:
    """Designs of one namespace to evaluate: ``base`` (study.campaign.design.BaseConfig), ``variables``, ``xs`` (n,
    n_var)."""

    base: object
    variables: tuple[str, ...]
    xs: np.ndarray


class Executor:
    """The workers of a run (context manager): a :class:`joblib.Parallel` open for the whole run.

    Parameters
    ----------
    n_jobs : int or "auto"; workers (1: this process evaluates); "auto": the available cores, used only where
        a generation's evaluations pay for the dispatch (module docstring)
    backend : {"loky", "dask"}
    scheduler : str; for dask, "local" starts a LocalCluster on loopback with ``n_jobs`` single-threaded worker
        processes, otherwise the address of a running scheduler (e.g. ``tcp://10.0.0.5:8786``)
    chunks_per_worker : int or None; chunks per worker per generation; None: :data:`EXPENSIVE_CHUNKS_PER_WORKER`
        where the evaluations are expensive (their costs vary from design to design, and a generation waits
        for its slowest chunk), else 1 (a stacked evaluation of many designs costs less per design)
    chunk_timeout : float or None; seconds a chunk may take before the run stops with :class:`ChunkTimeout`;
        None: :data:`TIMEOUT_FACTOR` times the slowest generation so far (at least :data:`MIN_CHUNK_TIMEOUT_S`;
        :data:`FIRST_CHUNK_TIMEOUT_S` before any)
    expensive : bool; the evaluations are known to be expensive (transient manoeuvres, load cases): with
        ``n_jobs = "auto"``, the workers start at once
    security : distributed.security.Security, optional; TLS settings for a remote scheduler (None: dask's
        configuration; :func:`study.campaign.cluster.make_security`)
    """

    def __init__(
        self,
        n_jobs: int | str = 1,
        backend: str = "loky",
        scheduler: str = "local",
        chunks_per_worker: int | None = None,
        chunk_timeout: float | None = None,
        expensive: bool = False,
        security=None,
    ) -> None:
        self.auto = n_jobs == "auto"
        self.n_jobs = available_cores() if self.auto else int(n_jobs)
        if chunks_per_worker is None:
            chunks_per_worker = EXPENSIVE_CHUNKS_PER_WORKER if expensive else 1
        self.backend, self.scheduler, self.chunks_per_worker = backend, scheduler, chunks_per_worker
        self.chunk_timeout, self.expensive, self.security = chunk_timeout, expensive, security
        self.workers = self.n_jobs
        self._all: list = []  # every joblib.Parallel made (one per generation under way at a time)
        self._free: list = []  # those with no generation under way
        self._warm: list = []
        self._client = None
        self._cluster = None
        self._config = None
        self._slowest = 0.0
        self._measured = 0  # generations evaluated in this process
        self._started = False

    # ----- lifecycle ------------------------------------------------------------------------------------
    def __enter__(self) -> Executor:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def start(self) -> Executor:
        """Start the workers if the run will use them from its first generation (idempotent; returns at once
        for loky: its workers spawn while the calling process goes on)."""
        if self._started:
            return self
        self._started = True
        if self.backend == "dask":
            self._start_dask()
        elif self.n_jobs > 1 and (not self.auto or self.expensive):
            self._start_loky()
        limit_blas_threads()  # after the imports above, which may load another BLAS library
        return self

    def _new_parallel(self):
        """A :class:`joblib.Parallel` on this executor's backend, entered (its workers kept until :meth:`close`;
        every one shares loky's reusable executor, or the dask client)."""
        import warnings

        from joblib import Parallel, parallel_config

        # a generation abandoned by an error or Ctrl-C leaves its generator unconsumed; joblib's advice on that
        # would come after the run's one-line message
        warnings.filterwarnings("ignore", message=".*adjusting the input task iterator", category=UserWarning)
        if self._client is not None:
            config = parallel_config(backend="dask", client=self._client, retries=DASK_RETRIES, pure=False)
        else:
            config = parallel_config(
                backend="loky", initializer=worker_setup, initargs=(os.getpid(),), idle_worker_timeout=600
            )
        with config:
            parallel = Parallel(
                n_jobs=self.workers, return_as="generator", batch_size=1, pre_dispatch="all", max_nbytes=None
            )
        parallel.__enter__()
        self._all.append(parallel)
        return parallel

    def _start_loky(self) -> None:
        parallel = self._new_parallel()
        self._free.append(parallel)
        from ..common.safety import sigint_ignored

        pool = parallel._backend._workers  # loky's reusable executor: one no-op each says the workers are up
        with sigint_ignored():  # the workers spawn now, and would take a Ctrl-C of the terminal while importing
            self._warm = [pool.submit(limit_blas_threads) for _ in range(self.n_jobs)]

    def _start_dask(self) -> None:
        import logging

        from dask.distributed import Client, LocalCluster

        from ..common.safety import sigint_ignored

        # the client's own logging of a lost connection is a page of tracebacks; the run reports it in one line
        names = [
            "distributed",
            "asyncio",
            *(n for n in logging.root.manager.loggerDict if n.startswith("distributed.")),
        ]
        self._loggers = [(logger, logger.level) for logger in map(logging.getLogger, names)]
        for logger, _ in self._loggers:
            logger.setLevel(logging.CRITICAL)
        if self.scheduler == "local":
            # its worker processes inherit an ignored SIGINT: a Ctrl-C is this process's alone to report
            with sigint_ignored():
                self._cluster = LocalCluster(
                    n_workers=self.n_jobs,
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address=None,
                    silence_logs=logging.CRITICAL,  # a worker that loses the scheduler at a Ctrl-C logs pages
                )
            self._client = Client(self._cluster, set_as_default=False)
        else:
            self._client = Client(self.scheduler, timeout="10s", set_as_default=False, security=self.security)
        self.workers = max(1, len(self._client.scheduler_info().get("workers", {})) or self.n_jobs)
        self._free.append(self._new_parallel())

    def close(self) -> None:
        """Stop the workers (after an error too; the loky workers are killed, not waited for)."""
        pools = []
        for parallel in self._all:
            pool = getattr(getattr(parallel, "_backend", None), "_workers", None)
            if pool is not None:
                pools.append(pool)
            parallel.__exit__(None, None, None)
        for pool in pools:  # joblib keeps its reusable executor alive for later calls: this run is done
            pool.shutdown(wait=False, kill_workers=True)
        self._all, self._free = [], []
        if self._client is not None:
            self._client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None
        for logger, level in getattr(self, "_loggers", []):
            logger.setLevel(level)
        self._loggers = []

    # ----- dispatch -------------------------------------------------------------------------------------
    def _ready(self) -> bool:
        """Whether the workers can take chunks (a dask client, or loky workers that have started)."""
        if not self._all:
            return False
        if self._warm and all(f.done() for f in self._warm):
            self._warm = []
        return not self._warm

    def timeout(self) -> float:
        """The current chunk timeout, s."""
        if self.chunk_timeout is not None:
            return self.chunk_timeout
        if not self._slowest:
            return FIRST_CHUNK_TIMEOUT_S
        return max(MIN_CHUNK_TIMEOUT_S, TIMEOUT_FACTOR * self._slowest)

    def _chunks(self, tasks: list[Task]) -> tuple[list[tuple], list[int]]:
        total = sum(len(t.xs) for t in tasks)
        n_chunks = max(1, self.workers * self.chunks_per_worker)
        chunks, owners = [], []
        for i, t in enumerate(tasks):
            if not len(t.xs):
                continue
            k = max(1, round(n_chunks * len(t.xs) / total))
            for part in np.array_split(t.xs, min(k, len(t.xs))):
                chunks.append((t.base, t.variables, part))
                owners.append(i)
        return chunks, owners

    def submit(self, tasks: list[Task]) -> Pending:
        """Start evaluating every task (split into chunks across the workers); :meth:`Pending.result` gives the
        results in task order. In this process (in ``result``) with ``n_jobs = 1``, with "auto" while the
        evaluations do not pay for the workers, and while loky's workers are still starting."""
        if not any(len(t.xs) for t in tasks) or not self._all or not (self._ready() or self.expensive):
            # in this process: nothing to do, no workers, or cheap evaluations while the workers still start
            return Pending(lambda: self._here(tasks))
        self._wait_for_workers()
        chunks, owners = self._chunks(tasks)
        started = time.perf_counter()
        results = self._dispatch(chunks)

        def collect() -> list[tuple[np.ndarray, list[str]]]:
            nonlocal results
            for attempt in range(WORKER_RETRIES + 1):
                try:
                    if results is None:
                        results = self._dispatch(chunks, retry=True)
                    got = self._gather(results)
                    break
                except _Retry as error:
                    if attempt == WORKER_RETRIES:
                        message = f"a loky worker died {attempt + 1} times in one generation ({error})"
                        raise WorkerLost(message) from None
                    results = None
            self._slowest = max(self._slowest, time.perf_counter() - started)
            out: list[tuple[list[np.ndarray], list[str]]] = [([], []) for _ in tasks]
            for owner, (values, errors) in zip(owners, got, strict=True):
                out[owner][0].append(values)
                out[owner][1].extend(errors)
            return [
                (np.vstack(v), e) if v else evaluate_chunk(t.base, t.variables, t.xs)
                for (v, e), t in zip(out, tasks, strict=True)
            ]

        return Pending(collect)

    def _wait_for_workers(self) -> None:
        """Wait for loky's workers to start (expensive evaluations wait for them), so that the chunk timeout
        counts evaluations, not a spawn; a start that takes :data:`FIRST_CHUNK_TIMEOUT_S` is :class:`ChunkTimeout`."""
        from concurrent.futures import wait

        if self._warm:
            _, waiting = wait(self._warm, timeout=FIRST_CHUNK_TIMEOUT_S)
            if waiting:
                raise ChunkTimeout(f"the loky workers did not start within {FIRST_CHUNK_TIMEOUT_S:.0f} s")
            self._warm = []

    def _here(self, tasks: list[Task]) -> list[tuple[np.ndarray, list[str]]]:
        started = time.perf_counter()
        out = [evaluate_chunk(t.base, t.variables, t.xs) for t in tasks]
        elapsed = time.perf_counter() - started
        self._measured += 1  # the first generation also builds each namespace's context: it does not count
        if self.auto and not self._all and self.n_jobs > 1 and self._measured > 1 and elapsed >= AUTO_GENERATION_S:
            self._start_loky()  # the evaluations pay for the workers: they start now, used once up
        return out

    def _dispatch(self, chunks: list[tuple], retry: bool = False):
        """The chunks sent (joblib's generator of their results), or None if the loky pool was found broken (a
        worker killed while idle): :meth:`submit`'s ``collect`` sends them again (with ``retry``, the error
        propagates, as :class:`_Retry`)."""
        from joblib import delayed
        from joblib.externals.loky.process_executor import BrokenProcessPool

        from ..common.safety import sigint_ignored

        parallel = self._free.pop() if self._free else self._new_parallel()
        parallel.timeout = self.timeout()
        try:
            with sigint_ignored() if retry else _nothing():  # a fresh pool's workers spawn now
                return parallel, parallel(delayed(_evaluate)(c) for c in chunks)
        except BrokenProcessPool as error:
            self._discard(parallel)
            if self.backend == "dask":
                raise
            if retry:
                raise _Retry(_brief(error)) from error
            return None
        except Exception as error:
            self._discard(parallel)
            if self.backend == "dask" and _lost_cluster(error):
                raise ClusterLost(" ".join(f"{type(error).__name__}: {error}".split())) from error
            raise

    def _discard(self, parallel) -> None:
        """Let go of a :class:`joblib.Parallel` whose call failed (its state is the failed call's)."""
        if parallel in self._all:
            self._all.remove(parallel)
        parallel.__exit__(None, None, None)

    def _results(self, sent: tuple) -> list[tuple[np.ndarray, list[str]]]:
        """The results of ``sent`` (:meth:`_dispatch`); its Parallel is free again, or let go after an error."""
        parallel, results = sent
        try:
            got = list(results)
        except BaseException:
            self._discard(parallel)
            raise
        self._free.append(parallel)
        return got

    def _gather(self, sent: tuple) -> list[tuple[np.ndarray, list[str]]]:
        """Every chunk's result, in order (``sent``: what :meth:`_dispatch` returned)."""
        from joblib.externals.loky.process_executor import BrokenProcessPool

        parallel = sent[0]
        try:
            return self._results(sent)
        except BrokenProcessPool as error:  # TerminatedWorkerError: a worker died while it had a chunk
            if self.backend == "dask":
                raise
            raise _Retry(_brief(error)) from error
        except (TimeoutError, multiprocessing.TimeoutError) as error:  # joblib raises the latter
            if self.backend == "dask" and self._client is not None and self._client.status != "running":
                raise ClusterLost(f"the client lost its scheduler ({self._client.status})") from error
            raise ChunkTimeout(
                f"a chunk did not come back within {parallel.timeout:.0f} s (a stalled worker?)"
            ) from None
        except Exception as error:
            if self.backend == "dask" and _lost_cluster(error):
                raise ClusterLost(" ".join(f"{type(error).__name__}: {error}".split())) from error
            raise


def _brief(error: BaseException) -> str:
    """The first sentence of an error's message, on one line."""
    text = " ".join(str(error).split())
    return f"{type(error).__name__}: {text.split('. ')[0]}"


class _Retry(Exception):
    """A loky worker died: the generation goes again to a fresh pool."""


def _lost_cluster(error: BaseException) -> bool:
    """Whether a dask error means the cluster (scheduler or every worker) is gone."""
    from concurrent.futures import CancelledError

    try:
        from distributed import KilledWorker
        from distributed.comm import CommClosedError
    except ImportError:
        return False
    return isinstance(error, CancelledError | KilledWorker | CommClosedError | OSError)


class Pending:
    """Evaluations under way (:meth:`Executor.submit`)."""

    def __init__(self, collect) -> None:
        self._collect = collect

    def result(self) -> list[tuple[np.ndarray, list[str]]]:
        """Wait for the results: per task, the outputs (n, n_out) and the error messages."""
        return self._collect()
