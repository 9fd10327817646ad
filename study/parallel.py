"""Dispatch of design evaluations to workers: in process, a loky pool, or a dask cluster.

Evaluations cost about a millisecond, far below joblib's or dask's per-task overhead, so designs travel in
chunks (``chunks_per_worker`` per worker per generation) to a pool that lives as long as the
:class:`Executor`. Workers keep one :class:`~study.design.DesignContext` per namespace, built on first use.
:func:`evaluate_chunk` is the one function that evaluates designs, wherever they go.

BLAS: every process that evaluates (the parent, each loky and each dask worker) limits its BLAS pools to one
thread with ``threadpoolctl`` before its first evaluation; environment variables alone do nothing once numpy
is loaded.

Dask: each chunk is a task submitted with ``Client.submit`` that carries its designs (nothing is scattered to
one worker's memory), ``pure`` and with retries, so the scheduler recomputes the chunks of a worker that dies
on another worker; the results, a pure function of the chunk, are the same bit for bit.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass

import numpy as np

from .batch import evaluate_designs
from .design import BaseConfig, DesignContext

__all__ = ["ClusterLost", "Executor", "Task", "evaluate_chunk", "limit_blas_threads"]

_CONTEXTS: dict[tuple, DesignContext] = {}
LOCAL_SPLIT = 4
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

    With loky, ``n_jobs - 1`` pool processes evaluate while the calling process evaluates its own share.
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
        self.workers = n_jobs
        # with loky the calling process evaluates its own share while the n_jobs - 1 pool workers do theirs
        self.local_share = backend == "loky" and n_jobs > 1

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

            self._pool = get_reusable_executor(max_workers=self.n_jobs - 1, reuse=False, initializer=_warm_up)
            for _ in range(self.n_jobs - 1):  # start the workers' imports while the runs are set up
                self._pool.submit(_warm_up)
            self._parallel = self._pool
        return self

    def __exit__(self, exc_type: object = None, *exc: object) -> None:
        if self._pool is not None:
            # after an error or Ctrl-C, kill the pool's workers rather than wait for their chunks
            self._pool.shutdown(wait=exc_type is None, kill_workers=exc_type is not None)
            self._pool = None
        self._stack.close()

    def _dask_run(self, chunks: list[tuple]) -> list[tuple[np.ndarray, list[str]]]:
        """Submit each chunk as a pure task carrying its designs, with retries; gather in order."""
        from concurrent.futures import CancelledError

        from dask.distributed import KilledWorker

        futures = [self._client.submit(evaluate_chunk, *chunk, pure=True, retries=DASK_RETRIES) for chunk in chunks]
        try:
            return self._client.gather(futures)
        except (CancelledError, KilledWorker, OSError, TimeoutError) as error:
            raise ClusterLost(" ".join(f"{type(error).__name__}: {error}".split())) from error
        finally:
            for future in futures:
                future.release()

    def _shared_run(self, chunks: list[tuple]) -> list[tuple[np.ndarray, list[str]]]:
        """Work sharing: the pool takes chunks from the front (two in flight per worker), this process from
        the back, until they meet; results keep the chunks' order."""
        results: list = [None] * len(chunks)
        pending: dict = {}
        front, back = 0, len(chunks) - 1
        in_flight = 2 * (self.n_jobs - 1)
        while front <= back:
            while len(pending) < in_flight and front <= back:
                pending[self._pool.submit(evaluate_chunk, *chunks[front])] = front
                front += 1
            if front > back:
                break
            results[back] = evaluate_chunk(*chunks[back])
            back -= 1
            for future in [f for f in pending if f.done()]:
                results[pending.pop(future)] = future.result()
        for future, index in pending.items():
            results[index] = future.result()
        return results

    def run(self, tasks: list[Task]) -> list[tuple[np.ndarray, list[str]]]:
        """Evaluate every task; results in task order. Tasks are split into chunks across the workers."""
        if (self._parallel is None and self._client is None) or not any(len(t.xs) for t in tasks):
            return [evaluate_chunk(t.base, t.variables, t.xs) for t in tasks]
        total = sum(len(t.xs) for t in tasks)
        # with loky the parent shares the work dynamically, so smaller chunks balance better
        n_chunks = max(1, self.workers * self.chunks_per_worker * (LOCAL_SPLIT if self.local_share else 1))
        chunks, owners = [], []
        for i, t in enumerate(tasks):
            if not len(t.xs):
                continue
            k = max(1, round(n_chunks * len(t.xs) / total))
            for part in np.array_split(t.xs, min(k, len(t.xs))):
                chunks.append((t.base, t.variables, part))
                owners.append(i)
        if self._client is not None:
            results = self._dask_run(chunks)
        elif self.local_share:
            results = self._shared_run(chunks)
        else:
            results = [f.result() for f in [self._pool.submit(evaluate_chunk, *c) for c in chunks]]
        out: list[tuple[list[np.ndarray], list[str]]] = [([], []) for _ in tasks]
        for owner, (values, errors) in zip(owners, results, strict=True):
            out[owner][0].append(values)
            out[owner][1].extend(errors)
        return [
            (np.vstack(v), e) if v else evaluate_chunk(t.base, t.variables, t.xs)
            for (v, e), t in zip(out, tasks, strict=True)
        ]
