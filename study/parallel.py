"""Dispatch of design evaluations to workers: in process, a loky pool, or a dask cluster.

Evaluations cost under a millisecond, far below joblib's or dask's per-task overhead, so designs travel in
chunks (``chunks_per_worker`` per worker per generation, as large as that allows: a stacked evaluation of 10
designs costs 40 % more per design than one of 80) to a pool that lives as long as the :class:`Executor`.
Workers keep one :class:`~study.design.DesignContext` per namespace, built on first use.
:func:`evaluate_chunk` is the one function that evaluates designs, wherever they go.

:meth:`Executor.submit` returns at once: with ``n_jobs > 1`` the ``n_jobs`` pool workers (or the dask
workers) evaluate while the calling process does the bookkeeping of the previous step (:func:`study.engine.
execute`); the calling process itself evaluates only with ``n_jobs = 1``.

BLAS: every process that evaluates (the parent, each loky and each dask worker) limits its BLAS pools to one
thread with ``threadpoolctl`` before its first evaluation; environment variables alone do nothing once numpy
is loaded.

Dask: each chunk is a task submitted with ``Client.submit`` that carries its designs (nothing is scattered to
one worker's memory), ``pure`` and with retries, so the scheduler recomputes the chunks of a worker that dies
on another worker; the results, a pure function of the chunk, are the same bit for bit.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from dataclasses import dataclass

import numpy as np

from .batch import evaluate_designs
from .design import BaseConfig, DesignContext

__all__ = ["ClusterLost", "Executor", "Pending", "Task", "evaluate_chunk", "limit_blas_threads"]

_CONTEXTS: dict[tuple, DesignContext] = {}
DASK_RETRIES = 3
_LIMITED = False


class ClusterLost(RuntimeError):
    """The dask scheduler (or every worker) was lost while a run was going."""


def limit_blas_threads() -> None:
    """Limit this process's BLAS thread pools to one thread (once per process; :mod:`threadpoolctl`)."""
    global _LIMITED
    if not _LIMITED:
        from threadpoolctl import threadpool_limits

        threadpool_limits(limits=1, user_api="blas")
        _LIMITED = True


def _context(base: BaseConfig, variables: tuple[str, ...]) -> DesignContext:
    key = (repr(base), variables)
    ctx = _CONTEXTS.get(key)
    if ctx is None:
        ctx = _CONTEXTS[key] = DesignContext(base, variables)
    return ctx


def _main_thread() -> bool:
    """Whether this is the main thread (the only one that may set signal handlers)."""
    return threading.current_thread() is threading.main_thread()


def _warm_up() -> None:
    """Sent to each new pool process: importing this module loads numpy, scipy and the model."""
    limit_blas_threads()


def evaluate_chunk(base: BaseConfig, variables: tuple[str, ...], xs: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Evaluate the designs ``xs`` (n, n_var) of one namespace, as a stack (:func:`study.batch.evaluate_designs`).

    Returns
    -------
    values : numpy.ndarray, shape (n, n_out); outputs in :attr:`DesignContext.columns` order, NaN for a failed
        design
    errors : list of str; "" or the failure's message, per design

    A failure (:data:`study.design.FAILURES`) is a recorded design; any other exception propagates, with a
    note naming the chunk's designs.
    """
    limit_blas_threads()
    ctx = _context(base, variables)
    try:
        return evaluate_designs(ctx, xs)
    except Exception as error:
        designs = [dict(zip(variables, x.tolist(), strict=True)) for x in np.asarray(xs)]
        error.add_note(f"while evaluating the design(s) {designs}")
        raise


@dataclass(frozen=True)
class Task:
    """Designs of one namespace to evaluate."""

    base: BaseConfig
    variables: tuple[str, ...]
    xs: np.ndarray


class Executor:
    """A pool of workers for the whole run (context manager).

    Parameters
    ----------
    n_jobs : int; 1 evaluates in this process
    backend : {"loky", "dask"}
    scheduler : str; for dask, "local" starts a LocalCluster on loopback with ``n_jobs`` single-threaded worker
        processes, otherwise the address of a running scheduler (e.g. ``tcp://10.0.0.5:8786``)
    chunks_per_worker : int; chunks per worker per dispatch

    With loky, ``n_jobs`` pool processes evaluate; the calling process keeps the bookkeeping.
    """

    def __init__(
        self, n_jobs: int = 1, backend: str = "loky", scheduler: str = "local", chunks_per_worker: int = 1
    ) -> None:
        self.n_jobs, self.backend, self.scheduler, self.chunks_per_worker = (
            n_jobs,
            backend,
            scheduler,
            chunks_per_worker,
        )
        self._stack = contextlib.ExitStack()
        self._parallel = None
        self._pool = None
        self._client = None
        self._warming: list = []
        self.workers = n_jobs

    def __enter__(self) -> Executor:
        limit_blas_threads()
        if self.backend == "dask":
            import logging

            from dask.distributed import Client, LocalCluster

            # the client's own logging of a lost connection is a page of tracebacks; the run reports it in one line
            names = ["distributed", *(n for n in logging.root.manager.loggerDict if n.startswith("distributed."))]
            for logger in map(logging.getLogger, names):
                self._stack.callback(logger.setLevel, logger.level)
                logger.setLevel(logging.CRITICAL)

            if self.scheduler == "local":
                cluster = self._stack.enter_context(
                    LocalCluster(
                        n_workers=self.n_jobs,
                        threads_per_worker=1,
                        processes=True,
                        host="127.0.0.1",
                        dashboard_address=None,
                        silence_logs=40,
                    )
                )
                client = self._stack.enter_context(Client(cluster, set_as_default=False))
            else:
                client = self._stack.enter_context(Client(self.scheduler, timeout="10s", set_as_default=False))
            self._client = client
            self.workers = max(1, len(client.scheduler_info().get("workers", {})) or self.n_jobs)
        elif self.n_jobs > 1:
            from joblib.externals.loky import get_reusable_executor

            # the workers are born ignoring SIGINT (an ignored signal stays ignored across exec, and Python then
            # installs no KeyboardInterrupt handler): a Ctrl-C interrupts this process, which kills them, instead
            # of printing the traceback of every worker it catches in its imports
            previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if _main_thread() else None
            try:
                self._pool = get_reusable_executor(max_workers=self.n_jobs, reuse=False, initializer=_warm_up)
                # start the workers' imports while the runs are set up; until they are done, this process evaluates
                self._warming = [self._pool.submit(_warm_up) for _ in range(self.n_jobs)]
            finally:
                if previous is not None:
                    signal.signal(signal.SIGINT, previous)
            self._parallel = self._pool
        return self

    def __exit__(self, exc_type: object = None, *exc: object) -> None:
        if self._pool is not None:
            # after an error or Ctrl-C, kill the pool's workers rather than wait for their chunks
            self._pool.shutdown(wait=exc_type is None, kill_workers=exc_type is not None)
            self._pool = None
        self._stack.close()

    def submit(self, tasks: list[Task]) -> Pending:
        """Start evaluating every task (split into chunks across the workers); :meth:`Pending.result` gives the
        results in task order. With ``n_jobs = 1``, and with loky while the pool's workers are still starting,
        the evaluation happens in this process, in ``result``."""
        if self._warming and all(f.done() for f in self._warming):
            self._warming = []
        if (self._parallel is None and self._client is None) or self._warming or not any(len(t.xs) for t in tasks):
            # in this process: n_jobs = 1, nothing to do, or the pool's workers are still starting (about a
            # second of imports; a chunk's results do not depend on where or in how many chunks it is evaluated)
            return Pending(lambda: [evaluate_chunk(t.base, t.variables, t.xs) for t in tasks])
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
        if self._client is not None:
            futures = [self._client.submit(evaluate_chunk, *c, pure=True, retries=DASK_RETRIES) for c in chunks]
            gather = self._dask_gather
        else:
            futures = [self._pool.submit(evaluate_chunk, *c) for c in chunks]
            gather = self._loky_gather

        def collect() -> list[tuple[np.ndarray, list[str]]]:
            results = gather(futures)
            out: list[tuple[list[np.ndarray], list[str]]] = [([], []) for _ in tasks]
            for owner, (values, errors) in zip(owners, results, strict=True):
                out[owner][0].append(values)
                out[owner][1].extend(errors)
            return [
                (np.vstack(v), e) if v else evaluate_chunk(t.base, t.variables, t.xs)
                for (v, e), t in zip(out, tasks, strict=True)
            ]

        return Pending(collect)

    @staticmethod
    def _loky_gather(futures: list) -> list[tuple[np.ndarray, list[str]]]:
        return [f.result() for f in futures]

    def release(self) -> None:
        """Stop the workers now (their memory is freed before, say, a report is drawn); the executor cannot
        evaluate in parallel afterwards."""
        self.__exit__(None)
        self._parallel = self._client = None

    def _dask_gather(self, futures: list) -> list[tuple[np.ndarray, list[str]]]:
        """Gather pure tasks submitted with retries, in order; a lost cluster is :class:`ClusterLost`."""
        from concurrent.futures import CancelledError

        from dask.distributed import KilledWorker

        try:
            return self._client.gather(futures)
        except (CancelledError, KilledWorker, OSError, TimeoutError) as error:
            raise ClusterLost(" ".join(f"{type(error).__name__}: {error}".split())) from error
        finally:
            for future in futures:
                future.release()

    def run(self, tasks: list[Task]) -> list[tuple[np.ndarray, list[str]]]:
        """Evaluate every task; results in task order (:meth:`submit`, then :meth:`Pending.result`)."""
        return self.submit(tasks).result()


class Pending:
    """Evaluations under way (:meth:`Executor.submit`)."""

    def __init__(self, collect) -> None:
        self._collect = collect

    def result(self) -> list[tuple[np.ndarray, list[str]]]:
        """Wait for the results: per task, the outputs (n, n_out) and the error messages."""
        return self._collect()
