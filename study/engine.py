"""Running planned campaigns: campaign -> plan -> driver <-> cached evaluator -> observers -> results -> report.

A :class:`Run` joins one :class:`~study.plan.RunPlan` to a driver (:mod:`study.drivers`, ask/tell), a cached
evaluator (:mod:`study.evaluation`: the run store and the shared cache) and observers (:mod:`study.observers`:
checkpoint, history, results, manifest, log, progress). :func:`execute` steps every run side by side on one
:class:`~study.parallel.Executor` and returns their :class:`~study.results.RunResults`.

Determinism and resume: a run is a pure function of its campaign (the algorithm draws from its own generator
seeded by the campaign). Every evaluation is appended, CRC-checked, to the run's store and to the shared cache
when its step returns (found at once; written and fsynced by the step's bookkeeping).

The parent's share: :meth:`Run.tell` does only what the next step needs (store lookups stay current, the
driver advances); the step's bookkeeping (:meth:`Run.flush`: the history entry and hypervolume, the
observers - checkpoint, history, streamed evaluations, manifest, log, progress - and the stores' fsync) runs
while the workers compute the next step, so with ``n_jobs > 1`` it costs no wall time. Nothing of a run is held
per evaluation in memory: the evaluations stream to disk, and the Pareto front is kept incrementally
(:meth:`Run.pareto_frame`). Continuing a run replays it from the start: finished work comes back from the stores at
dictionary-lookup cost, so a run killed at any moment and resumed reaches the same populations, bit for bit,
and computes only what was never finished; the checkpoint verifies every replayed generation.

Failures (:data:`study.design.FAILURES`) are recorded designs; any other exception stops the run (see
:func:`execute`). A run in which every design failed raises :class:`AllDesignsFailed` after writing its results.
"""

from __future__ import annotations

import contextlib
import functools
import pickle
import platform
import signal
import socket
import sys
import threading
import time
import traceback
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from model import MODEL_VERSION

from .atomic import write_text
from .drivers import make_driver
from .evaluation import CachedEvaluator
from .observers import Observer, default_observers, now
from .parallel import Executor, Task, _fork_safe, forking, lower_priority
from .plan import RunPlan, clear_run
from .results import RunResults
from .safety import append_line
from .scoring import Scoring, normalised_hypervolume
from .store import ResultStore

__all__ = ["AllDesignsFailed", "Run", "RunError", "Step", "execute"]


class RunError(ValueError):
    """A run cannot go on (its directory or store is unusable)."""


class AllDesignsFailed(RuntimeError):
    """Every design of a run failed."""


@functools.cache
def _versions() -> dict[str, str]:
    """The libraries' versions from their installed metadata: importing them here (matplotlib, lazily) could
    be cut by a Ctrl-C and leave a half-imported module behind for the stop that follows."""
    from importlib.metadata import PackageNotFoundError, version

    def installed(name: str) -> str:
        try:
            return version(name)
        except PackageNotFoundError:
            return "unknown"

    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": installed("scipy"),
        "pandas": pd.__version__,
        "pymoo": installed("pymoo"),
        "joblib": installed("joblib"),
        "matplotlib": installed("matplotlib"),
        "model": MODEL_VERSION,
    }


@dataclass(frozen=True)
class Step:
    """One finished step, as its bookkeeping (:meth:`Run.flush`) sees it.

    Attributes
    ----------
    generation : int; the step's number, from 1
    xs : numpy.ndarray, shape (n, n_var); its designs
    values : numpy.ndarray, shape (n, n_out); their outputs
    errors : list of str; their error messages ("" if none)
    population : numpy.ndarray, shape (m, n_var); the driver's population after the step
    computed, cached : int; designs computed by workers and taken from the stores so far, this invocation
    elapsed_s : float; seconds since the run started, at the end of the step
    population_values : numpy.ndarray, shape (m, n_out), or None; the population's outputs (None: ``values``, the
        population being the step's designs)
    population_errors : list of str or None; their error messages
    """

    generation: int
    xs: np.ndarray
    values: np.ndarray
    errors: list[str]
    population: np.ndarray
    computed: int
    cached: int
    elapsed_s: float
    population_values: np.ndarray | None = None
    population_errors: list[str] | None = None


class Run:
    """One planned campaign's run (module docstring).

    Parameters
    ----------
    plan : RunPlan
    caches : dict; shared :class:`ResultStore` objects by directory, so that a batch shares one per namespace
    observers : list of Observer; default :func:`study.observers.default_observers`
    """

    def __init__(self, plan: RunPlan, caches: dict[Path, ResultStore], observers: list[Observer] | None = None):
        c = plan.campaign
        self.plan, self.campaign, self.directory, self.ctx = plan, c, plan.directory, plan.ctx
        self.columns = self.ctx.columns
        self.references, self.bounds = plan.references, plan.bounds
        self.scoring = Scoring(self.columns, c.objectives, c.signs, plan.bounds)
        acs = self.references["acs"]
        scale = np.array([abs(acs.get(o, np.nan)) for o in c.objectives])
        self.hv_scale = np.where(np.isfinite(scale) & (scale > 0), scale, 1.0)
        self.driver = make_driver(c, self.scoring, self.hv_scale)
        self.total_steps = self.driver.total_steps
        self.observers = default_observers() if observers is None else observers
        self._caches = caches
        self.evaluator: CachedEvaluator | None = None
        self.n_evaluations = 0
        self.n_failed = 0
        self.n_feasible = 0
        self.error_counts: Counter[str] = Counter()
        self.history: list[dict[str, float]] = []
        self.last_errors: list[str] = []
        self.last_step: Step | None = None  # the step whose bookkeeping is under way or done last
        self._pending: Step | None = None
        self._front: dict | None = None  # feasible non-dominated evaluations so far, as arrays (evaluation order)
        self._population: dict[bytes, tuple[np.ndarray, str]] = {}  # the driver's population's outputs, by design
        self._book: _Bookkeeper | None = None  # the process doing this run's bookkeeping, if not this one
        self._index = 0  # this run's number in the bookkeeper
        self._mirror: dict | None = None  # in the bookkeeper: generation and counts as the parent last said
        self.started = now()
        self.t0 = time.perf_counter()
        self.log_path = self.directory / "run.log"
        self.step_evaluations: dict[str, np.ndarray] | None = None  # the step being flushed: step_columns
        self.pareto: pd.DataFrame | None = None

    # ----- lifecycle ---------------------------------------------------------------------------------
    def start(self) -> None:
        """Open the stores, write the campaign copy, tell the observers."""
        if self.plan.state == "restart":
            clear_run(self.directory)
        key = self.ctx.fingerprint()
        store = ResultStore(self.directory / "store", len(self.campaign.variables), self.columns, key)
        cache = None
        if self.plan.cache_dir is not None:
            path = self.plan.cache_dir
            if path not in self._caches:
                self._caches[path] = ResultStore(path, len(self.campaign.variables), self.columns, key)
            cache = self._caches[path]
        self.evaluator = CachedEvaluator(store, cache)
        write_text(self.directory / "campaign.toml", self.campaign.source)
        self._notify("start")

    def _notify(self, hook: str, *args) -> None:
        for observer in self.observers:
            getattr(observer, hook)(self, *args)

    @property
    def done(self) -> bool:
        """Whether the driver is done."""
        return self.driver.done

    @property
    def generation(self) -> int:
        """Finished steps."""
        return self._mirror["generation"] if self._mirror is not None else self.driver.step

    @property
    def computed(self) -> int:
        """Designs evaluated by workers in this invocation."""
        if self._mirror is not None:
            return self._mirror["computed"]
        return self.evaluator.computed if self.evaluator else 0

    @property
    def cached(self) -> int:
        """Designs taken from the stores in this invocation."""
        if self._mirror is not None:
            return self._mirror["cached"]
        return self.evaluator.cached if self.evaluator else 0

    def ask(self) -> np.ndarray:
        """The designs of the next step, shape (n, n_var)."""
        return self.driver.ask()

    def lookup(self, xs: np.ndarray) -> tuple[np.ndarray, list[str], np.ndarray]:
        """Stored outputs and errors of ``xs`` and the mask of the designs still to evaluate."""
        return self.evaluator.lookup(xs, len(self.columns))

    def tell(self, xs: np.ndarray, values: np.ndarray, errors: list[str], computed: np.ndarray) -> None:
        """Record the step's outputs (in memory) and advance the driver; the step's bookkeeping waits for
        :meth:`flush` (with a bookkeeper, the part that needs only the evaluations starts at once)."""
        self.flush()
        self.evaluator.record(xs, values, errors, computed)
        if self._book is not None:  # the evaluations' bookkeeping starts while the driver tells
            self._book.send(
                ("evaluations", self._index, Step(self.generation + 1, xs, values, list(errors), xs, 0, 0, 0.0))
            )
        self.driver.tell(xs, values, errors)
        population = self.driver.population()
        pop_values, pop_errors = self._population_outputs(xs, values, errors, population)
        self._pending = Step(
            self.generation,
            xs,
            values,
            list(errors),
            population,
            self.computed,
            self.cached,
            time.perf_counter() - self.t0,
            pop_values,
            pop_errors,
        )

    def _population_outputs(
        self, xs: np.ndarray, values: np.ndarray, errors: list[str], population: np.ndarray
    ) -> tuple[np.ndarray | None, list[str] | None]:
        """The outputs and errors of the driver's population after a step: None if it is the step's designs (a
        grid's batch), else from the last population and the step (an optimiser's survivors), or the run store."""
        if population is xs or (population.shape == xs.shape and np.array_equal(population, xs)):
            self._population = {}
            return None, None
        known = self._population
        rows = np.ascontiguousarray(np.reshape(xs, (len(xs), -1)), dtype="<f8")
        fresh = {row.tobytes(): (values[i], errors[i]) for i, row in enumerate(rows)}
        out_values, out_errors, current = [], [], {}
        for x in np.ascontiguousarray(population, dtype="<f8"):
            key = x.tobytes()
            hit = known.get(key) or fresh.get(key)
            if hit is None:
                hit = self.evaluator.get(x)
            current[key] = hit
            out_values.append(hit[0])
            out_errors.append(hit[1])
        self._population = current
        return np.array(out_values).reshape(len(population), len(self.columns)), out_errors

    def flush(self) -> None:
        """The bookkeeping of the last told step, if not done yet: counts, the history entry, the front, the
        stores' fsync, then the observers. With a bookkeeper, this process sends it the step's population (the
        loop calls this once the workers compute: a large message that waits for the bookkeeper to read it waits
        while they do) and fsyncs the stores, and the bookkeeper, told so, runs the observers."""
        step, self._pending = self._pending, None
        if step is None:
            return
        self.last_step = step
        if self._book is not None:
            self._book.send(("step", self._index, step))
            self.evaluator.flush()  # on disk before the checkpoint counts the step as finished
            self._book.send(("durable", self._index, step.generation))
            self._book.raise_error()
            return
        self._prepare(step)
        self.evaluator.flush()  # on disk before the checkpoint counts the step as finished
        self._notify("step")

    def _prepare(self, step: Step) -> None:
        """The in-memory bookkeeping of a step: counts, its evaluations' rows, the front, the history entry."""
        self._prepare_evaluations(step)
        self._prepare_population(step)

    def _prepare_evaluations(self, step: Step) -> None:
        """The part of :meth:`_prepare` that needs only the step's generation and evaluations (``xs``,
        ``values``, ``errors``; a bookkeeper does it while the driver tells): counts, rows, the front."""
        self.n_evaluations += len(step.xs)
        failed = [e for e in step.errors if e]
        self.n_failed += len(failed)
        self.error_counts.update(failed)
        self.last_errors = step.errors
        columns = self.step_columns(step)
        self.n_feasible += int(columns["feasible"].sum())
        self._update_front(step, columns)
        self.step_evaluations = columns

    def _prepare_population(self, step: Step) -> None:
        """The rest of :meth:`_prepare`, after :meth:`_prepare_evaluations`: the history entry."""
        self.last_step = step
        self.history.append(self._history_entry(step))

    def finish(self) -> RunResults:
        """Build the front, tell the observers (which write the results), close the run store."""
        self.flush()
        if self._book is not None:
            state = self._book.request(("finish", self._index))
            for name, value in state.items():
                setattr(self, name, value)
            manifest = state["final_manifest"]
        else:
            self.pareto = self.pareto_frame()
            self._notify("finish")
            manifest = self.manifest("finished")
        self.evaluator.close()
        refs = pd.DataFrame([{"configuration": n} | v for n, v in self.references.items()])
        return RunResults(self.directory, manifest, self.pareto, pd.DataFrame(self.history), refs)

    def stop(self, error: BaseException) -> None:
        """The run ends early: tell the observers, close the run store."""
        if self.evaluator is None:
            return
        if self._book is not None:
            try:
                counts = {"generation": self.generation, "computed": self.computed, "cached": self.cached}
                self._book.request(("stop", self._index, _forwarded(error), counts), timeout=60)
            except Exception as inner:  # the bookkeeper failing while stopping must not hide the first error
                self.log(f"the bookkeeper failed while stopping: {type(inner).__name__}: {inner}")
                # it wrote neither the manifest's status nor the traceback: this process does (its counts
                # are the true ones; the front and history it does not hold are the checkpoint's to restore)
                self._stop_observers(error)
        else:
            self._stop_observers(error)
        self.evaluator.close()

    def _stop_observers(self, error: BaseException) -> None:
        for observer in self.observers:
            try:
                observer.stop(self, error)
            except Exception as inner:  # an observer failing while stopping must not hide the first error
                self.log(f"observer {type(observer).__name__} failed while stopping: {inner}")

    # ----- bookkeeping ---------------------------------------------------------------------------------
    @staticmethod
    def commonest_error(errors: list[str]) -> str:
        """The most frequent non-empty error message and its count, or "-"."""
        counts = Counter(e for e in errors if e)
        if not counts:
            return "-"
        message, n = counts.most_common(1)[0]
        return f"{message} ({n} times)"

    def _history_entry(self, step: Step) -> dict[str, float]:
        errors = step.errors
        if step.population_values is None:
            values, pop_errors = step.values, step.errors  # a grid's population is its last batch
        else:
            values, pop_errors = step.population_values, step.population_errors
        feasible = self.scoring.feasible(values, pop_errors)
        entry = {
            "generation": step.generation,
            "evaluations": self.n_evaluations,
            "computed": step.computed,
            "cached": step.cached,
            "failed_share": float(np.mean([bool(e) for e in errors])) if errors else 0.0,
            "feasible_share": float(feasible.mean()) if len(feasible) else 0.0,
            "hypervolume": self._hypervolume(values[feasible]),
            "elapsed_s": step.elapsed_s,
        }
        for o, col, sign in zip(self.campaign.objectives, self.scoring.objective_cols, self.scoring.signs, strict=True):
            best = float(np.min(sign * values[feasible, col]) * sign) if feasible.any() else float("nan")
            entry[f"best_{o}"] = best
        return entry

    def _hypervolume(self, values: np.ndarray) -> float:
        """:func:`study.scoring.normalised_hypervolume` of feasible designs' outputs (n, n_out)."""
        raw = values[:, self.scoring.objective_cols]
        return normalised_hypervolume(raw, self.scoring.signs, self.hv_scale)

    # ----- results ------------------------------------------------------------------------------------
    def step_frame(self, step: Step) -> pd.DataFrame:
        """The step's evaluations: generation, design, outputs, constraint values, feasible, error (the rows of
        ``evaluations.parquet``)."""
        return pd.DataFrame(self.step_columns(step), copy=False)

    def step_columns(self, step: Step) -> dict[str, np.ndarray]:
        """The columns of :meth:`step_frame`, by name in its order, each of shape (n,): what a step keeps of
        its evaluations (a frame costs 0.36 ms to build for a quick-campaign step of 80 rows, 2.2 ms for a
        Parquet row group of 50000: one per row group, not one per step)."""
        c = self.campaign
        n = len(step.xs)
        xs = np.reshape(step.xs, (n, len(c.variables)))
        values = np.reshape(step.values, (n, len(self.columns)))
        data: dict[str, np.ndarray] = {"generation": np.full(n, step.generation, dtype=np.int64)}
        data.update((name, xs[:, j]) for j, name in enumerate(c.variable_names))
        # an output that is also a variable (e.g. C_a) keeps the variable's column
        data.update((name, values[:, j]) for j, name in enumerate(self.columns) if name not in data)
        g = self.scoring.constraint_values(values)
        data.update((f"g_{b.index}_{b.side}", g[:, j]) for j, b in enumerate(self.bounds))
        data["feasible"] = self.scoring.feasible(values, step.errors)
        data["error"] = np.array(step.errors, dtype=object).reshape(n)
        return data

    def empty_step(self) -> Step:
        """A step without evaluations (its columns are every step's)."""
        none = np.empty((0, len(self.campaign.variables)))
        return Step(0, none, np.empty((0, len(self.columns))), [], none, 0, 0, 0.0)

    def empty_evaluations(self) -> pd.DataFrame:
        """The evaluations' columns, no rows."""
        return self.step_frame(self.empty_step())

    @property
    def planned_evaluations(self) -> int:
        """Evaluations the campaign plans: a grid's points, or population x generations."""
        points = getattr(self.driver, "points", None)
        if points is not None:
            return len(points)
        return self.campaign.population * self.campaign.generations

    def _update_front(self, step: Step, columns: dict[str, np.ndarray]) -> None:
        """Merge a step's feasible evaluations into the front kept so far: the front of all feasible
        evaluations (the first of equal designs) is the front of the last front and the new ones, since
        domination is transitive. The front is kept as arrays (generation, design, outputs, signed objectives);
        its rows become a frame only at the end (:meth:`pareto_frame`)."""
        from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

        c = self.campaign
        if not c.objectives:
            return
        if self._front is None:
            self._front = {
                "generation": np.empty(0, dtype=np.int64),
                "x": np.empty((0, len(c.variables))),
                "values": np.empty((0, len(self.columns))),
                "f": np.empty((0, len(c.objectives))),
                "keys": [],
            }
        feasible = columns["feasible"]
        if not feasible.any():
            return
        rows = np.flatnonzero(feasible)
        xs = np.ascontiguousarray(np.reshape(step.xs, (len(step.xs), -1))[rows], dtype="<f8")
        keys, fresh, known = [], [], set(self._front["keys"])
        for i, row in enumerate(xs):  # the first of equal designs, as in the whole run's record
            key = row.tobytes()
            if key not in known:
                known.add(key)
                keys.append(key)
                fresh.append(i)
        if not fresh:
            return
        fresh = np.array(fresh)
        new_f = np.column_stack([columns[o] for o in c.objectives]).astype(float)[rows[fresh]] * np.array(c.signs)
        front = self._front
        f = np.vstack([front["f"], new_f])
        keep = np.sort(NonDominatedSorting().do(f, only_non_dominated_front=True))
        m = len(front["f"])
        old, added = keep[keep < m], keep[keep >= m] - m
        if not len(added) and len(old) == m:
            return
        new_rows = rows[fresh[added]]
        self._front = {
            "generation": np.concatenate([front["generation"][old], np.full(len(added), step.generation)]),
            "x": np.vstack([front["x"][old], xs[fresh[added]]]),
            "values": np.vstack([front["values"][old], np.reshape(step.values, (len(step.xs), -1))[new_rows]]),
            "f": f[keep],
            "keys": [front["keys"][i] for i in old] + [keys[j] for j in added],
        }

    def pareto_frame(self) -> pd.DataFrame:
        """Feasible non-dominated designs of all evaluations (in evaluation order), readable column names with
        units."""
        c = self.campaign
        units = {v.name: v.unit for v in c.variables} | self.ctx.outputs
        keep = list(dict.fromkeys([*c.variable_names, *c.objectives, *self.columns]))
        if self._front is None:
            front = self.empty_evaluations()
        else:
            n = len(self._front["x"])
            x, values = self._front["x"], self._front["values"]
            front = self.step_frame(Step(0, x, values, [""] * n, x, 0, 0, 0.0))
            front["generation"] = self._front["generation"]
        out = front[["generation", *keep]].copy()
        out.columns = ["generation"] + [f"{k} [{units[k]}]" for k in keep]
        return out.reset_index(drop=True)

    def manifest(self, status: str, reason: str | None = None) -> dict:
        """The run's ``manifest.json`` contents with ``status`` (and the ``reason`` it stopped)."""
        c = self.campaign
        return {
            "campaign": c.name,
            "campaign_file": str(c.path),
            "kind": c.kind,
            "algorithm": c.algorithm if c.kind != "grid" else None,
            "status": status,
            "reason": reason,
            "campaign_source_sha256": c.source_sha256,
            "seed": c.seed,
            "population": c.population,
            "generations": c.generations,
            "generation": self.generation,
            "variables": list(c.variable_names),
            "objectives": list(c.objectives),
            "senses": list(c.senses),
            "constraints": [{"index": b.index, "side": b.side, "bound": b.value} for b in self.bounds],
            "started": self.started,
            "ended": now() if status != "running" else None,
            "host": socket.gethostname(),
            "model_version": MODEL_VERSION,
            "versions": _versions(),
            "key": self.ctx.key(),
            "namespace": self.ctx.fingerprint(),
            "evaluations_computed": self.computed,
            "evaluations_cached": self.cached,
            "evaluations_failed": self.n_failed,
            "damaged_records": self.evaluator.damaged if self.evaluator else 0,
            "argv": sys.argv,
        }

    def log(self, line: str) -> None:
        """Append a time-stamped line to ``run.log`` (never through a symbolic link)."""
        append_line(self.log_path, f"{now()} {line}")


def execute(runs: list[Run], executor: Executor, *, report: bool = True) -> list[RunResults]:
    """Step every run to completion side by side on ``executor``'s workers; return each run's results (and
    write its report unless ``report`` is false).

    Any exception (Ctrl-C, a lost cluster, a programming error in an evaluation) stops every run: each
    observer's ``stop`` is called (the manifest says why, ``run.log`` keeps the traceback), nothing of the
    unfinished step is stored, and the exception propagates.

    Raises
    ------
    AllDesignsFailed
        After the results are written, if every design of a run failed.
    study.report.ReportError
        After the results are written, if a run's report could not be drawn (its traceback is in its run.log).
    """
    book = None
    try:
        for run in runs:
            run.start()
            run.log(f"{executor.n_jobs} job(s), backend {executor.backend}")
        if executor.forks and all(r.campaign.kind != "grid" for r in runs) and _fork_safe():
            book = _Bookkeeper(runs, executor.inherited_pipes())
        while True:
            active = [r for r in runs if not r.done]
            if not active:
                break
            asks = [(r, r.ask()) for r in active]
            lookups = [r.lookup(xs) for r, xs in asks]
            tasks = [
                Task(r.campaign.base, r.campaign.variable_names, xs[miss])
                for (r, xs), (_, _, miss) in zip(asks, lookups, strict=True)
            ]
            pending = executor.submit(tasks)
            for run in runs:  # the last step's bookkeeping, while the workers compute this one
                run.flush()
            results = pending.result()
            for (run, xs), (values, errors, miss), (new_values, new_errors) in zip(asks, lookups, results, strict=True):
                idx = np.flatnonzero(miss)
                values[idx] = new_values
                for k, i in enumerate(idx):
                    errors[i] = new_errors[k]
                run.tell(xs, values, errors, miss)
        out = [run.finish() for run in runs]
    except BaseException as error:
        for run in runs:
            run.stop(error)
        raise
    finally:
        if book is not None:
            book.close()
    report_error = None
    if report:
        from .report import build_reports

        executor.release()  # the workers' and the stores' memory is not needed while the report is drawn
        for run in runs:
            for cache in run._caches.values():
                cache.close()
        report_error = build_reports([run.directory for run in runs], n_jobs=getattr(executor, "n_jobs", None))
        for run in runs:
            if report_error is None or run.directory not in {d for d, _ in report_error.failures}:
                run.log(f"report written to {run.directory / 'report'}")
    failed = [r for r in runs if r.n_evaluations and r.n_failed == r.n_evaluations]
    if failed:
        r = failed[0]
        message, n = r.error_counts.most_common(1)[0]
        raise AllDesignsFailed(
            f"{r.campaign.name}: every one of its {r.n_evaluations} designs failed; commonest error: "
            f"{message} ({n} times)"
        )
    if report_error is not None:  # the results are complete; only the report stage failed (study.report)
        raise report_error
    return out


@contextlib.contextmanager
def _sigint_deferred(second_interrupts: bool = False):
    """Hold a Ctrl-C (SIGINT) back until the block is done, then raise it as usual (main thread only); with
    ``second_interrupts``, a second Ctrl-C raises at once (for a block that may wait on another process)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught = []

    def hold(signum, frame):
        caught.append(frame)
        if second_interrupts and len(caught) > 1:
            raise KeyboardInterrupt

    previous = signal.signal(signal.SIGINT, hold)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if len(caught) == 1 or (caught and not second_interrupts):
            if callable(previous):
                previous(signal.SIGINT, caught[0])
            elif previous == signal.SIG_DFL:
                signal.raise_signal(signal.SIGINT)


def _picklable(error: BaseException) -> BaseException:
    """``error`` if it pickles, else a RuntimeError with its type and message."""
    try:
        pickle.dumps(error)
    except Exception:
        fallback = RuntimeError(str(error))
        fallback.original_type = type(error).__name__
        fallback.formatted_traceback = getattr(error, "formatted_traceback", None)
        return fallback
    return error


def _forwarded(error: BaseException) -> BaseException:
    """``error`` as the bookkeeper gets it: its traceback formatted here (a traceback does not pickle)."""
    if getattr(error, "formatted_traceback", None) is None:
        error.formatted_traceback = "".join(traceback.format_exception(error)).rstrip()
    return _picklable(error)


def _bookkeeper_main(conn, runs: list[Run], inherited: list) -> None:
    """The bookkeeper process (:class:`_Bookkeeper`): serve the parent's messages until its pipe closes.

    ``("evaluations", i, step)``: the bookkeeping of run ``i``'s new evaluations (:meth:`Run._prepare_evaluations`;
    sent before the driver's tell, so it runs while the parent tells and asks); ``("step", i, step)``: the rest
    (:meth:`Run._prepare_population`); ``("durable", i, generation)``: the stores hold the step on disk, so its
    observers may run: they run when the next message other than ``durable`` comes (the parent sends it when
    the workers are done, so the observers, like the rest, run while the workers are idle, not on their cores);
    ``("finish", i, id)`` and ``("stop", i, error, counts, id)``: the observers' last hooks, answered with
    ``("reply", id, value)`` or ``("error", id, error)``. The first error of a step is sent at once as
    ``("error", None, error)``, and nothing is done for any later step (a finish is answered with that
    error)."""
    for other in inherited:
        other.close()
    lower_priority()
    failed: BaseException | None = None
    durable: list[Run] = []  # runs whose last step's observers are still to run
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):  # the parent is gone (or done): a durable step is still recorded
            while durable and failed is None:
                with contextlib.suppress(Exception):
                    durable.pop(0)._notify("step")
            return
        kind, run = message[0], runs[message[1]]
        request = message[-1] if kind in ("finish", "stop") else None
        try:
            if kind == "durable":
                if failed is None:
                    durable.append(run)
                continue
            while durable and failed is None:
                durable.pop(0)._notify("step")
            if kind == "evaluations":
                if failed is None:
                    run._prepare_evaluations(message[2])
                continue
            if kind == "step":
                if failed is None:
                    step = message[2]
                    run._mirror = {"generation": step.generation, "computed": step.computed, "cached": step.cached}
                    run._prepare_population(step)
                continue
            if kind == "finish":
                if failed is not None:
                    raise failed
                run.pareto = run.pareto_frame()
                run._notify("finish")
                names = ["pareto", "history", "n_evaluations", "n_failed", "n_feasible", "error_counts", "last_errors"]
                reply = {name: getattr(run, name) for name in names} | {"final_manifest": run.manifest("finished")}
            else:  # stop
                run._mirror = message[3]
                run._stop_observers(message[2])
                reply = None
            conn.send(("reply", request, reply))
        except BaseException as error:
            durable.clear()
            if failed is not None and request is None:
                continue
            failed = failed or error
            try:
                conn.send(("error", request, _forwarded(error)))
            except (BrokenPipeError, OSError):
                return


class _Bookkeeper:
    """A forked process that does the runs' bookkeeping (:meth:`Run.flush`'s counts, front, history entry and
    observers) while this process runs the optimisers' ask and tell, between generations, when no worker has
    anything to evaluate: the bookkeeping then fills a core that would be idle instead of sharing the workers'
    cores while they compute. Only with a forked local pool (the bookkeeper is forked too: it takes over each
    run's state as it stands after :meth:`Run.start`) and only for optimisation runs (a grid's ask and tell
    cost nothing). This process still records every evaluation in the stores and fsyncs them before it tells
    the bookkeeper that a step is durable, so the checkpoint never counts a step the stores could lose.

    Ctrl-C reaches only this process (the bookkeeper is born ignoring SIGINT), which sends each run's ``stop``
    to the bookkeeper; if this process dies, the bookkeeper's pipe closes and it ends, writing nothing more.
    """

    def __init__(self, runs: list[Run], inherited: list) -> None:
        import multiprocessing

        ctx = multiprocessing.get_context("fork")
        self._conn, child = ctx.Pipe(duplex=True)
        for stream in (sys.stdout, sys.stderr):  # so that the child inherits no unwritten output
            stream.flush()
        main = threading.current_thread() is threading.main_thread()
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
        try:
            self._proc = ctx.Process(target=_bookkeeper_main, args=(child, runs, [*inherited, self._conn]), daemon=True)
            with forking():
                self._proc.start()
        finally:
            if previous is not None:
                signal.signal(signal.SIGINT, previous)
        child.close()
        self._requests = 0
        self._cut = False  # a second Ctrl-C cut a message in two: the pipe is unusable
        for i, run in enumerate(runs):
            run._book, run._index = self, i

    def _ended(self) -> RuntimeError:
        self._proc.join(timeout=1.0)  # reaped, so that its exit code is known
        return RuntimeError(f"the bookkeeper process ended (exit code {self._proc.exitcode})")

    def send(self, message: tuple) -> None:
        """Send a message (a step, or that it is durable) without waiting. A Ctrl-C is held back until the
        message is sent (one cut in two would garble the ones after it); a second Ctrl-C while a stalled
        bookkeeper blocks the send stops at once, and the pipe is given up."""
        if self._cut:
            raise RuntimeError("the bookkeeper's pipe was cut by a second Ctrl-C")
        try:
            with _sigint_deferred(second_interrupts=True):
                self._conn.send(message)
        except KeyboardInterrupt:
            self._cut = True
            raise
        except (BrokenPipeError, OSError) as error:
            raise self._ended() from error

    def _receive(self, timeout: float | None) -> tuple:
        deadline = None if timeout is None else time.monotonic() + timeout
        while not self._conn.poll(0.5):
            if not self._proc.is_alive():
                raise self._ended()
            if deadline is not None and time.monotonic() > deadline:
                raise TimeoutError(f"the bookkeeper did not answer within {timeout:.0f} s")
        if self._cut:
            raise RuntimeError("the bookkeeper's pipe was cut by a second Ctrl-C")
        try:
            with _sigint_deferred(second_interrupts=True):  # the message has begun to arrive: read all of it
                return self._conn.recv()
        except KeyboardInterrupt:
            self._cut = True
            raise
        except (EOFError, OSError) as error:
            raise self._ended() from error

    def raise_error(self) -> None:
        """Raise the error the bookkeeper reported for a step, if any (without waiting)."""
        while self._conn.poll():
            kind, request, value = self._receive(None)
            if kind == "error" and request is None:
                raise value

    def request(self, message: tuple, timeout: float | None = None):
        """Send a message and wait for its answer (an error is raised here); an error reported for a step and
        not yet raised is superseded (a finish is answered with it, a stop needs no more)."""
        self._requests += 1
        self.send((*message, self._requests))
        while True:
            kind, request, value = self._receive(timeout)
            if request == self._requests:
                break
        if kind == "error":
            raise value
        return value

    def close(self) -> None:
        """Close the pipe (the bookkeeper ends) and wait for the process (not if the pipe was cut)."""
        self._conn.close()
        if self._cut:
            self._proc.kill()
        self._proc.join(timeout=30)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join()
