"""Dispatch of design evaluations to workers: in process, a local process pool, or a dask cluster.

Evaluations cost under a millisecond, far below joblib's or dask's per-task overhead, so designs travel in
chunks (``chunks_per_worker`` per worker per generation, as large as that allows: a stacked evaluation of 10
designs costs 40 % more per design than one of 80) to a pool that lives as long as the :class:`Executor`.
Workers keep one :class:`~study.design.DesignContext` per namespace, built on first use.
:func:`evaluate_chunk` is the one function that evaluates designs, wherever they go.

:meth:`Executor.submit` returns at once: with ``n_jobs > 1`` the ``n_jobs`` pool workers (or the dask
workers) evaluate while the calling process does the bookkeeping of the previous step (:func:`study.engine.
execute`); the calling process itself evaluates only with ``n_jobs = 1``.

The local pool (backend ``"loky"``, the name campaigns know it by) is :class:`LocalPool`: one pipe per worker,
written and read by the calling thread alone, workers forked on Linux (they start at once) and spawned
elsewhere. It replaced joblib's loky executor, whose queue-feeder and management threads had to win the
interpreter lock from the bookkeeping before a chunk left or its result was taken, and whose workers took
about a second to spawn and import.

BLAS and the heap: every process that evaluates (the parent, each pool and each dask worker) limits its BLAS
pools to one thread with ``threadpoolctl`` before its first evaluation (environment variables alone do nothing
once numpy is loaded) and, with glibc, keeps the memory a chunk frees for the next one (:func:`keep_heap`).

Dask: each chunk is a task submitted with ``Client.submit`` that carries its designs (nothing is scattered to
one worker's memory), ``pure`` and with retries, so the scheduler recomputes the chunks of a worker that dies
on another worker; the results, a pure function of the chunk, are the same bit for bit.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from dataclasses import dataclass

import numpy as np

from .batch import evaluate_designs
from .design import BaseConfig, DesignContext

__all__ = [
    "ClusterLost",
    "Executor",
    "LocalPool",
    "Pending",
    "Task",
    "WorkerLost",
    "evaluate_chunk",
    "keep_heap",
    "limit_blas_threads",
    "prepare_process",
]

_CONTEXTS: dict[tuple, DesignContext] = {}
DASK_RETRIES = 3
# The local pool's workers and the bookkeeper (study.engine) run this much lower in CPU priority than the parent,
# whose ask, tell and dispatch are the serial part of every generation: a worker woken by its chunk then does not
# preempt the parent before the other worker has its chunk (lower_priority also makes them SCHED_BATCH). Where the
# scheduler groups processes by session (Linux autogroup), this weighs only against the run's own processes.
CHILD_NICE = 5
# glibc malloc (keep_heap): allocations under HEAP_MMAP_THRESHOLD come from the heap (32 MiB, the largest value
# glibc's own adaptive threshold reaches), whose top is returned to the kernel beyond HEAP_TRIM_THRESHOLD free.
HEAP_MMAP_THRESHOLD = 32 << 20
HEAP_TRIM_THRESHOLD = 64 << 20
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # mallopt's parameter numbers (malloc.h)
# glibc reads these at a process's start; whoever set them chose the process's malloc policy (keep_heap leaves it)
MALLOC_ENVIRONMENT = ("MALLOC_TRIM_THRESHOLD_", "MALLOC_MMAP_THRESHOLD_", "MALLOC_TOP_PAD_", "MALLOC_MMAP_MAX_")
_LIMITED = False
_PREPARED = False


class ClusterLost(RuntimeError):
    """The dask scheduler (or every worker) was lost while a run was going."""


def limit_blas_threads() -> None:
    """Limit this process's BLAS thread pools to one thread (once per process; :mod:`threadpoolctl`)."""
    global _LIMITED
    if not _LIMITED:
        from threadpoolctl import threadpool_limits

        threadpool_limits(limits=1, user_api="blas")
        _LIMITED = True


def keep_heap() -> bool:
    """With glibc, keep freed memory in this process's heap for the next chunk (``mallopt``): blocks under
    :data:`HEAP_MMAP_THRESHOLD` come from the heap, and its top goes back to the kernel only beyond
    :data:`HEAP_TRIM_THRESHOLD` free. Whether both settings took (not: another C library, ``mallopt`` refused,
    or the environment sets glibc's malloc tunables, :data:`MALLOC_ENVIRONMENT`, which then stand: a dask
    nanny gives its workers ``MALLOC_TRIM_THRESHOLD_=65536`` so that they return freed memory at once).

    A chunk's arrays (a few MB, of sizes that change with its designs' quadrature nodes) are all freed at its
    end. glibc's default returns the heap's top to the kernel beyond 128 kB free, a threshold it then moves by
    itself, so that each process ends in a different state: on the quick campaign, 0-1200 page faults a chunk
    of 40 designs, about 1 us each, and one worker slower than the other by as much. Only in processes that
    evaluate (:func:`prepare_process`); one that holds a large run's frames does better with glibc's default,
    which hands large blocks back (the million-evaluation grid's peak RSS: 1336 MB with the default in the
    parent, 1416 MB with this there too). A forked child inherits the setting."""
    import os
    import platform

    if any(name in os.environ for name in MALLOC_ENVIRONMENT) or "glibc.malloc." in os.environ.get(
        "GLIBC_TUNABLES", ""
    ):
        return False
    try:
        if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
            return False
        import ctypes

        libc = ctypes.CDLL(None)
        mmap_set = bool(libc.mallopt(_M_MMAP_THRESHOLD, HEAP_MMAP_THRESHOLD))
        trim_set = bool(libc.mallopt(_M_TRIM_THRESHOLD, HEAP_TRIM_THRESHOLD))
    except (OSError, AttributeError):
        return False
    return mmap_set and trim_set


def prepare_process() -> None:
    """Once in every process that evaluates designs (a pool or dask worker; the calling process when it evaluates
    itself): :func:`limit_blas_threads` and :func:`keep_heap`."""
    global _PREPARED
    if not _PREPARED:
        limit_blas_threads()
        keep_heap()
        _PREPARED = True


def _context(base: BaseConfig, variables: tuple[str, ...]) -> DesignContext:
    key = (repr(base), variables)
    ctx = _CONTEXTS.get(key)
    if ctx is None:
        ctx = _CONTEXTS[key] = DesignContext(base, variables)
    return ctx


@contextlib.contextmanager
def forking():
    """Around a fork that :func:`_fork_safe` allowed: Python 3.12+ warns of any thread, native ones included
    (OpenBLAS, jemalloc and Arrow reset theirs in a child)."""
    import warnings

    with warnings.catch_warnings():
        warnings.filterwarnings(
            "ignore", message=".*use of fork\\(\\) may lead to deadlocks", category=DeprecationWarning
        )
        yield


def lower_priority() -> None:
    """Lower this (child) process's CPU priority by :data:`CHILD_NICE` (POSIX ``nice``) and, on Linux, make it
    a batch process (``SCHED_BATCH``: it never preempts another process when it wakes up, so a worker given
    its chunk does not take the core of the parent still sending the other chunks); elsewhere nothing."""
    import os

    with contextlib.suppress(AttributeError, OSError):
        os.nice(CHILD_NICE)
    with contextlib.suppress(AttributeError, OSError):
        os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))


def _main_thread() -> bool:
    """Whether this is the main thread (the only one that may set signal handlers)."""
    return threading.current_thread() is threading.main_thread()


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
    prepare_process()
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


class WorkerLost(RuntimeError):
    """A process of the local pool ended while the run needed it."""


def _worker_main(conn, inherited: list) -> None:
    """A local pool process: say it is ready, then evaluate what comes through ``conn`` until it closes.

    Messages in: 8 bytes of call id, then the pickled ``(fn, args)``; out: ``(call_id, True, result)`` or
    ``(call_id, False, error)``. ``inherited``: the parent's ends of the pipes made before this process was
    forked, closed here so that a pipe closes (and its worker ends) as soon as the parent is gone."""
    import pickle

    for other in inherited:
        other.close()
    lower_priority()
    prepare_process()
    try:
        conn.send((None, True, None))
    except (BrokenPipeError, OSError):  # the pool was shut down before this worker was ready
        return
    while True:
        try:
            data = conn.recv_bytes()
        except (EOFError, OSError):  # the parent is gone or shut the pool down
            return
        call_id = int.from_bytes(data[:8], "little")
        try:
            fn, args = pickle.loads(data[8:])
            result = (call_id, True, fn(*args))
        except BaseException as error:  # every error goes back to the parent, which raises it
            import traceback

            trace = "".join(traceback.format_exception(error)).rstrip()
            error.add_note(f"in a pool worker:\n{trace}")
            try:
                pickle.dumps(error)
            except Exception:  # an error that does not pickle goes back as its text
                error = RuntimeError(f"{type(error).__name__}: {error}\n{trace}")
            result = (call_id, False, error)
        try:
            conn.send(result)
        except (BrokenPipeError, OSError):
            return


class _Call:
    """A call sent to one pool worker (:meth:`LocalPool.submit`)."""

    def __init__(self, pool: LocalPool, worker: int, call_id: int) -> None:
        self._pool, self.worker, self.call_id = pool, worker, call_id

    def result(self):
        """Wait for the call's result; its error is raised here."""
        return self._pool.wait(self)


class LocalPool:
    """``n`` worker processes on this machine, each behind its own pipe, driven only from the calling thread.

    The calling thread pickles each call into its worker's pipe and reads the results itself: no feeder or
    queue-management thread stands between a chunk and its worker (such threads wait for the interpreter lock
    while the calling thread does the run's bookkeeping: up to a switch interval, 5 ms, per hop, every
    generation). On Linux, while this process runs no other Python thread, the workers are forked: they start at
    once, with every module already imported and BLAS already limited; otherwise (another platform, or another
    Python thread alive, which could hold a lock the child inherits) they are spawned and import for about a
    second, and :meth:`ready` says when they can take work. Each worker is born ignoring SIGINT (a Ctrl-C
    interrupts this process, which kills them) and ends by itself when this process goes (its pipe closes).
    """

    def __init__(self, n: int) -> None:
        self.method = "fork" if sys.platform == "linux" and _fork_safe() else "spawn"
        self._conns: list = []
        self._procs: list = []
        self._ready: list[bool] = []
        self._calls: list[int | None] = []  # the call each worker has under way
        self._results: dict[int, tuple[bool, object]] = {}
        self._next_id = 0
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if _main_thread() else None
        try:
            for _ in range(n):
                self._start_worker()
        except BaseException:
            self.shutdown(kill=True)
            raise
        finally:
            if previous is not None:
                signal.signal(signal.SIGINT, previous)

    def _start_worker(self) -> None:
        import multiprocessing
        from multiprocessing.connection import Connection

        if self.method == "fork":
            for stream in (sys.stdout, sys.stderr):  # so that a child inherits no unwritten output
                stream.flush()
            ctx = multiprocessing.get_context("fork")
            parent_end, child_end = ctx.Pipe(duplex=True)
            proc = ctx.Process(target=_worker_main, args=(child_end, [*self._conns, parent_end]), daemon=True)
            with forking():
                proc.start()
            child_end.close()
            worker = _Forked(proc)
        else:
            import socket
            import subprocess

            parent_sock, child_sock = socket.socketpair()
            code = (
                f"import sys; sys.path[:] = {sys.path!r}; from multiprocessing.connection import Connection; "
                f"from study.parallel import _worker_main; _worker_main(Connection({child_sock.fileno()}), [])"
            )
            proc = subprocess.Popen([sys.executable, "-c", code], pass_fds=[child_sock.fileno()])
            child_sock.close()
            parent_end = Connection(parent_sock.detach())
            worker = _Spawned(proc)
        self._conns.append(parent_end)
        self._procs.append(worker)
        self._ready.append(False)
        self._calls.append(None)

    @property
    def n_workers(self) -> int:
        """The pool's processes."""
        return len(self._procs)

    def ready(self) -> bool:
        """Whether every worker has started (without waiting)."""
        for i, conn in enumerate(self._conns):
            if not self._ready[i] and conn.poll():
                self._receive(i)
        return all(self._ready)

    def idle(self) -> list[int]:
        """The workers that are ready and have no call under way."""
        self.ready()
        return [i for i in range(len(self._procs)) if self._ready[i] and self._calls[i] is None]

    def submit(self, fn, *args, worker: int | None = None) -> _Call:
        """Send ``fn(*args)`` to ``worker`` (default: the first idle one, else the first), at once."""
        if worker is None:
            idle = self.idle()
            worker = idle[0] if idle else 0
        while self._calls[worker] is not None or not self._ready[worker]:  # one call per worker at a time
            self._receive(worker)
        call_id, self._next_id = self._next_id, self._next_id + 1
        payload = call_id.to_bytes(8, "little") + _cloudpickle().dumps((fn, args))
        try:
            self._conns[worker].send_bytes(payload)
        except (BrokenPipeError, OSError) as error:
            raise self._lost(worker) from error
        self._calls[worker] = call_id
        return _Call(self, worker, call_id)

    def _lost(self, worker: int) -> WorkerLost:
        proc = self._procs[worker]
        proc.join(timeout=1)
        return WorkerLost(f"pool worker {worker} (pid {proc.pid}) ended unexpectedly (exit code {proc.exitcode})")

    def _receive(self, worker: int) -> None:
        """Read the next message of ``worker`` (blocking)."""
        try:
            call_id, ok, value = self._conns[worker].recv()
        except (EOFError, OSError) as error:
            raise self._lost(worker) from error
        if call_id is None:
            self._ready[worker] = True
            return
        self._calls[worker] = None
        self._results[call_id] = (ok, value)

    def wait_any(self) -> int:
        """Wait until a worker with a call under way returns it; that worker's index."""
        from multiprocessing.connection import wait

        busy = [i for i in range(len(self._procs)) if self._calls[i] is not None]
        if not busy:
            raise RuntimeError("no call under way")
        ready = wait([self._conns[i] for i in busy])
        worker = busy[[self._conns[i] for i in busy].index(ready[0])]
        self._receive(worker)
        return worker

    def wait(self, call: _Call):
        """The result of ``call`` (its error raised here)."""
        while call.call_id not in self._results:
            self._receive(call.worker)
        ok, value = self._results.pop(call.call_id)
        if not ok:
            raise value
        return value

    def shutdown(self, kill: bool = False) -> None:
        """End the workers: close their pipes (they return) or, with ``kill``, kill them; wait for them."""
        for conn in self._conns:
            conn.close()
        for proc in self._procs:
            if kill:
                proc.kill()
            proc.join(timeout=None if kill else 10)
            if proc.is_alive():
                proc.kill()
                proc.join()
        self._conns, self._procs = [], []


def _cloudpickle():
    """cloudpickle (functions of ``__main__`` too, by value): joblib's dependency, or its bundled copy."""
    try:
        import cloudpickle
    except ImportError:  # joblib < 1.5 bundles it
        from joblib.externals import cloudpickle
    return cloudpickle


def _fork_safe() -> bool:
    """Whether this process may fork its workers: no Python thread but the main one, so that a child inherits
    no interpreter-level lock another thread holds. Native threads are allowed: OpenBLAS, jemalloc and Arrow's
    thread pools (pyarrow starts two once it has written a table) reset themselves in a forked child."""
    return threading.active_count() == 1


class _Forked:
    """A forked worker (``multiprocessing.Process``)."""

    def __init__(self, proc) -> None:
        self.proc, self.pid = proc, proc.pid

    def kill(self) -> None:
        self.proc.kill()

    def join(self, timeout: float | None = None) -> None:
        self.proc.join(timeout)

    def is_alive(self) -> bool:
        return self.proc.is_alive()

    @property
    def exitcode(self) -> int | None:
        return self.proc.exitcode


class _Spawned:
    """A spawned worker (``subprocess.Popen`` of ``python -c``)."""

    def __init__(self, proc) -> None:
        self.proc, self.pid = proc, proc.pid

    def kill(self) -> None:
        self.proc.kill()

    def join(self, timeout: float | None = None) -> None:
        import subprocess

        with contextlib.suppress(subprocess.TimeoutExpired):
            self.proc.wait(timeout)

    def is_alive(self) -> bool:
        return self.proc.poll() is None

    @property
    def exitcode(self) -> int | None:
        return self.proc.poll()


class Executor:
    """A pool of workers for the whole run (context manager).

    Parameters
    ----------
    n_jobs : int; 1 evaluates in this process
    backend : {"loky", "dask"}
    scheduler : str; for dask, "local" starts a LocalCluster on loopback with ``n_jobs`` single-threaded worker
        processes, otherwise the address of a running scheduler (e.g. ``tcp://10.0.0.5:8786``)
    chunks_per_worker : int; chunks per worker per dispatch
    security : distributed.security.Security, optional; TLS settings for a remote scheduler (None: dask's
        configuration; :func:`study.cluster.make_security`)

    With loky, ``n_jobs`` :class:`LocalPool` processes evaluate; the calling process keeps the bookkeeping.
    """

    def __init__(
        self,
        n_jobs: int = 1,
        backend: str = "loky",
        scheduler: str = "local",
        chunks_per_worker: int = 1,
        security=None,
    ) -> None:
        self.security = security
        self.n_jobs, self.backend, self.scheduler, self.chunks_per_worker = (
            n_jobs,
            backend,
            scheduler,
            chunks_per_worker,
        )
        self._stack = contextlib.ExitStack()
        self._pool: LocalPool | None = None
        self._client = None
        self.workers = n_jobs

    def __enter__(self) -> Executor:
        limit_blas_threads()  # keep_heap only where designs are evaluated: this process may hold a run's results
        if self.backend == "dask":
            import logging

            from dask.distributed import Client, LocalCluster

            # the client's own logging of a lost connection is a page of tracebacks; the run reports it in one line
            names = [
                "distributed",
                "asyncio",
                *(n for n in logging.root.manager.loggerDict if n.startswith("distributed.")),
            ]
            for logger in map(logging.getLogger, names):
                self._stack.callback(logger.setLevel, logger.level)
                logger.setLevel(logging.CRITICAL)

            if self.scheduler == "local":
                from .safety import sigint_ignored

                # its worker processes inherit an ignored SIGINT: a Ctrl-C is this process's alone to report
                with sigint_ignored():
                    cluster = LocalCluster(
                        n_workers=self.n_jobs,
                        threads_per_worker=1,
                        processes=True,
                        host="127.0.0.1",
                        dashboard_address=None,
                        silence_logs=logging.CRITICAL,  # a worker that loses the scheduler at a Ctrl-C logs pages
                    )
                    self._stack.enter_context(cluster)
                client = self._stack.enter_context(Client(cluster, set_as_default=False))
            else:
                client = self._stack.enter_context(
                    Client(self.scheduler, timeout="10s", set_as_default=False, security=self.security)
                )
            self._client = client
            self.workers = max(1, len(client.scheduler_info().get("workers", {})) or self.n_jobs)
        elif self.n_jobs > 1:
            self._pool = LocalPool(self.n_jobs)
        return self

    @property
    def forks(self) -> bool:
        """Whether the workers are forked local pool processes."""
        return self._pool is not None and self._pool.method == "fork"

    def inherited_pipes(self) -> list:
        """This process's ends of the pool's pipes (a process forked from here closes them)."""
        return list(self._pool._conns) if self._pool is not None else []

    def __exit__(self, exc_type: object = None, *exc: object) -> None:
        if self._pool is not None:
            # after an error or Ctrl-C, kill the pool's workers rather than wait for their chunks
            self._pool.shutdown(kill=exc_type is not None)
            self._pool = None
        self._stack.close()

    def submit(self, tasks: list[Task]) -> Pending:
        """Start evaluating every task (split into chunks across the workers); :meth:`Pending.result` gives the
        results in task order. With ``n_jobs = 1``, and with loky while the pool's workers are still starting,
        the evaluation happens in this process, in ``result``."""
        local = self._client is None
        if (local and (self._pool is None or not self._pool.ready())) or not any(len(t.xs) for t in tasks):
            # in this process: n_jobs = 1, nothing to do, or the pool's spawned workers are still starting (about
            # a second of imports; a chunk's results do not depend on where or in how many chunks it is evaluated)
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
            futures = self._pool_dispatch(chunks)
            gather = self._pool_gather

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

    def _pool_dispatch(self, chunks: list[tuple]) -> dict:
        """Send one chunk to each idle pool worker now; the rest go as workers return (:meth:`_pool_gather`)."""
        state = {"chunks": chunks, "sent": 0, "calls": {}}
        for worker in self._pool.idle():
            if state["sent"] == len(chunks):
                break
            self._pool_send(state, worker)
        return state

    def _pool_send(self, state: dict, worker: int) -> None:
        k = state["sent"]
        state["calls"][k] = self._pool.submit(evaluate_chunk, *state["chunks"][k], worker=worker)
        state["sent"] = k + 1

    def _pool_gather(self, state: dict) -> list[tuple[np.ndarray, list[str]]]:
        """Every chunk's result, in order: each worker that returns a chunk gets the next one not yet sent."""
        pool, calls, n = self._pool, state["calls"], len(state["chunks"])
        while state["sent"] < n:
            if not pool.idle():
                pool.wait_any()
            for worker in pool.idle():
                if state["sent"] < n:
                    self._pool_send(state, worker)
        return [calls[k].result() for k in range(n)]

    def release(self) -> None:
        """Stop the workers now (their memory is freed before, say, a report is drawn); the executor cannot
        evaluate in parallel afterwards."""
        self.__exit__(None)
        self._client = None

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
