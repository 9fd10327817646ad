"""Dispatch of design evaluations to workers: in process, a loky pool, or a dask cluster.

Evaluations cost about a millisecond, far below joblib's or dask's per-task overhead, so designs travel in
chunks (``chunks_per_worker`` per worker per generation) to a pool that lives as long as the
:class:`Executor`. Workers keep one :class:`~study.design.DesignContext` per namespace, built on first use.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass

import numpy as np

from .batch import evaluate_designs
from .design import BaseConfig, DesignContext

__all__ = ["Executor", "Task", "evaluate_chunk"]

_CONTEXTS: dict[tuple, DesignContext] = {}
LOCAL_SPLIT = 4


def _context(base: BaseConfig, variables: tuple[str, ...]) -> DesignContext:
    key = (repr(base), variables)
    ctx = _CONTEXTS.get(key)
    if ctx is None:
        ctx = _CONTEXTS[key] = DesignContext(base, variables)
    return ctx


def _warm_up() -> None:
    """Sent to each new pool process: importing this module loads numpy, scipy and the model."""


def evaluate_chunk(base: BaseConfig, variables: tuple[str, ...], xs: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Evaluate the designs ``xs`` (n, n_var) as a stack (:func:`study.batch.evaluate_designs`); returns outputs
    (n, n_out) and error messages."""
    return evaluate_designs(_context(base, variables), xs)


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
        self.workers = n_jobs
        # with loky the calling process evaluates its own share while the n_jobs - 1 pool workers do theirs
        self.local_share = backend == "loky" and n_jobs > 1

    def __enter__(self) -> Executor:
        from joblib import Parallel

        if self.backend == "dask":
            from dask.distributed import Client, LocalCluster
            from joblib import parallel_config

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
                client = self._stack.enter_context(Client(cluster))
            else:
                client = self._stack.enter_context(Client(self.scheduler, timeout="10s"))
            self.workers = max(1, len(client.scheduler_info().get("workers", {})) or self.n_jobs)
            self._stack.enter_context(parallel_config(backend="dask"))
            self._parallel = self._stack.enter_context(Parallel(n_jobs=-1))
        elif self.n_jobs > 1:
            from joblib.externals.loky import get_reusable_executor

            self._pool = get_reusable_executor(max_workers=self.n_jobs - 1, reuse=False)
            for _ in range(self.n_jobs - 1):  # start the workers' imports while the runs are set up
                self._pool.submit(_warm_up)
            self._stack.callback(self._pool.shutdown, wait=True)
            self._parallel = self._pool
        return self

    def __exit__(self, *exc: object) -> None:
        self._stack.close()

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
        from joblib import delayed

        if self._parallel is None or not any(len(t.xs) for t in tasks):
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
        if self.local_share:
            results = self._shared_run(chunks)
        else:
            results = list(self._parallel(delayed(evaluate_chunk)(*c) for c in chunks))
        out: list[tuple[list[np.ndarray], list[str]]] = [([], []) for _ in tasks]
        for owner, (values, errors) in zip(owners, results, strict=True):
            out[owner][0].append(values)
            out[owner][1].extend(errors)
        return [
            (np.vstack(v), e) if v else evaluate_chunk(t.base, t.variables, t.xs)
            for (v, e), t in zip(out, tasks, strict=True)
        ]
