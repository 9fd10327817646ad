"""Running planned campaigns: campaign -> plan -> driver <-> cached evaluator -> observers -> results -> report.

A :class:`Run` joins one :class:`~study.campaign.plan.RunPlan` to a driver (:mod:`study.execution.drivers`,
ask/tell), a cached evaluator (:mod:`study.execution.evaluation`: the run store and the shared cache) and
observers (:mod:`study.execution.observers`: checkpoint, history, results, manifest, log, progress).
:func:`execute` steps every run side by side on one :class:`~study.execution.parallel.Executor` and returns their
:class:`~study.common.results.RunResults`.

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

Failures (:data:`study.campaign.design.FAILURES`) are recorded designs; any other exception stops the run (see
:func:`execute`). A run in which every design failed is :class:`AllDesignsFailed` (raised by :func:`study.api.run`
after its results are written).
"""

from __future__ import annotations

import functools
import platform
import socket
import sys
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from model import MODEL_VERSION

from ..campaign.plan import RunPlan, clear_run
from ..common.atomic import write_text
from ..common.results import RunResults
from ..common.scoring import Scoring, normalised_hypervolume
from .archive import ParetoArchive
from .drivers import make_driver
from .evaluation import CachedEvaluator
from .observers import Observer, RunEnd, RunInfo, StepRecord, append_log, default_observers, now
from .parallel import Executor, Task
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
    observers : list of Observer; default :func:`study.execution.observers.default_observers`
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
        self.archive = ParetoArchive(len(c.variables), len(self.columns), c.signs)
        self._population: dict[bytes, tuple[np.ndarray, str]] = {}  # the driver's population's outputs, by design
        self.started = now()
        self.t0 = time.perf_counter()
        self.pareto: pd.DataFrame | None = None
        self.record: StepRecord | None = None  # the last step's, as the observers got it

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
        info = RunInfo(
            directory=self.directory,
            campaign=self.campaign,
            state=self.plan.state,
            namespace=self.ctx.fingerprint(),
            damaged=self.evaluator.damaged,
            repaired=tuple(
                s.repaired for s in (self.evaluator.store, self.evaluator.cache) if s is not None and s.repaired
            ),
            total_steps=self.total_steps,
            planned_evaluations=self.planned_evaluations,
            references=_frozen(self.references),
            empty_evaluations=_frozen(self.step_columns(self.empty_step())),
            manifest=_frozen(self.manifest("running")),
            started=self.t0,
        )
        for observer in self.observers:
            observer.start(info)

    @property
    def done(self) -> bool:
        """Whether the driver is done."""
        return self.driver.done

    @property
    def generation(self) -> int:
        """Finished steps."""
        return self.driver.step

    @property
    def computed(self) -> int:
        """Designs evaluated by workers in this invocation."""
        return self.evaluator.computed if self.evaluator else 0

    @property
    def cached(self) -> int:
        """Designs taken from the stores in this invocation."""
        return self.evaluator.cached if self.evaluator else 0

    def ask(self) -> np.ndarray:
        """The designs of the next step, shape (n, n_var)."""
        return self.driver.ask()

    def lookup(self, xs: np.ndarray) -> tuple[np.ndarray, list[str], np.ndarray]:
        """Stored outputs and errors of ``xs`` and the mask of the designs still to evaluate."""
        return self.evaluator.lookup(xs, len(self.columns))

    def tell(self, xs: np.ndarray, values: np.ndarray, errors: list[str], computed: np.ndarray) -> None:
        """Record the step's outputs (in memory) and advance the driver; the step's bookkeeping waits for
        :meth:`flush`, which the loop calls while the workers compute the next step."""
        self.flush()
        self.evaluator.record(xs, values, errors, computed)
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
        stores' fsync, then the observers."""
        step, self._pending = self._pending, None
        if step is None:
            return
        self.last_step = step
        self.record = self._prepare(step)
        self.evaluator.flush()  # on disk before the checkpoint counts the step as finished
        for observer in self.observers:
            observer.step(self.record)

    def _prepare(self, step: Step) -> StepRecord:
        """The in-memory bookkeeping of a step (counts, the front, the history entry) and its record."""
        self.n_evaluations += len(step.xs)
        failed = [e for e in step.errors if e]
        self.n_failed += len(failed)
        self.error_counts.update(failed)
        self.last_errors = step.errors
        columns = self.step_columns(step)
        self.n_feasible += int(columns["feasible"].sum())
        if self.campaign.objectives:
            objectives = np.column_stack([columns[o] for o in self.campaign.objectives])
            self.archive.update(step.generation, step.xs, step.values, objectives, columns["feasible"])
        entry = self._history_entry(step)
        self.history.append(entry)
        return StepRecord(
            generation=step.generation,
            population=_read_only(step.population),
            evaluations=_frozen(columns),
            errors=tuple(step.errors),
            history=_frozen(entry),
            n_evaluations=self.n_evaluations,
            n_failed=self.n_failed,
            n_feasible=self.n_feasible,
            computed=step.computed,
            cached=step.cached,
            manifest=_frozen(self.manifest("running")),
        )

    def _end(self, pareto: pd.DataFrame | None, manifest: dict) -> RunEnd:
        return RunEnd(
            generation=self.generation,
            n_evaluations=self.n_evaluations,
            n_failed=self.n_failed,
            n_feasible=self.n_feasible,
            computed=self.computed,
            cached=self.cached,
            pareto=pareto,
            manifest=_frozen(manifest),
        )

    def finish(self) -> RunResults:
        """Build the front, tell the observers (which write the results), close the run store."""
        self.flush()
        self.pareto = self.pareto_frame()
        manifest = self.manifest("finished")
        end = self._end(self.pareto, manifest)
        for observer in self.observers:
            observer.finish(end)
        self.evaluator.close()
        refs = pd.DataFrame([{"configuration": n} | v for n, v in self.references.items()])
        return RunResults(self.directory, manifest, self.pareto, pd.DataFrame(self.history), refs)

    def stop(self, error: BaseException) -> None:
        """The run ends early: tell the observers, close the run store."""
        if self.evaluator is None:
            return
        self._stop_observers(error)
        self.evaluator.close()

    def _stop_observers(self, error: BaseException) -> None:
        end = self._end(None, self.manifest("running"))
        for observer in self.observers:
            try:
                observer.stop(end, error)
            except Exception as inner:  # an observer failing while stopping must not hide the first error
                self.log(f"observer {type(observer).__name__} failed while stopping: {inner}")

    # ----- bookkeeping ---------------------------------------------------------------------------------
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
        """:func:`study.common.scoring.normalised_hypervolume` of feasible designs' outputs (n, n_out)."""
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

    @property
    def planned_evaluations(self) -> int:
        """Evaluations the campaign plans: a grid's or a sensitivity sample's points, or population x generations."""
        points = getattr(self.driver, "points", None)
        if points is not None:
            return len(points)
        return self.campaign.population * self.campaign.generations

    def pareto_frame(self) -> pd.DataFrame:
        """Feasible non-dominated designs of all evaluations (in evaluation order), readable column names with
        units."""
        c = self.campaign
        units = {v.name: v.unit for v in c.variables} | self.ctx.outputs
        keep = list(dict.fromkeys([*c.variable_names, *c.objectives, *self.columns]))
        generation, x, values = self.archive.arrays()
        front = self.step_frame(Step(0, x, values, [""] * len(x), x, 0, 0, 0.0))
        front["generation"] = generation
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
            "algorithm": c.algorithm if c.kind == "optimisation" else None,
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
        """Append a time-stamped line to ``run.log``."""
        append_log(self.directory, line)


def _read_only(array: np.ndarray) -> np.ndarray:
    """A read-only view of ``array``."""
    view = np.asarray(array).view()
    view.flags.writeable = False
    return view


def _frozen(mapping: dict):
    """A read-only mapping of ``mapping`` (its arrays read-only views, its dicts read-only mappings)."""
    from types import MappingProxyType

    def freeze(value):
        if isinstance(value, np.ndarray):
            return _read_only(value)
        if isinstance(value, dict):
            return MappingProxyType({k: freeze(v) for k, v in value.items()})
        return value

    return freeze(mapping)


def _submit(run: Run, executor: Executor) -> tuple:
    """Ask ``run`` for its next step and dispatch the designs the stores do not hold: (designs, the lookup,
    the :class:`~study.execution.parallel.Pending` evaluation)."""
    xs = run.ask()
    lookup = run.lookup(xs)
    return xs, lookup, executor.submit([Task(run.campaign.base, run.campaign.variable_names, xs[lookup[2]])])


def execute(runs: list[Run], executor: Executor) -> list[RunResults]:
    """Step every run to completion side by side on ``executor``'s workers; return each run's results (the
    report is the caller's: :func:`study.api.run`). The runs are pipelined: while the workers evaluate one
    run's step, this process tells the others theirs, asks for their next and does their bookkeeping; each run
    is a function of its own evaluations only, so the order changes nothing in its results.

    Any exception (Ctrl-C, a lost cluster, a programming error in an evaluation) stops every run: each
    observer's ``stop`` is called (the manifest says why, ``run.log`` keeps the traceback), nothing of the
    unfinished step is stored, and the exception propagates.
    """
    try:
        for run in runs:
            run.start()
            run.log(f"{'auto: up to ' if executor.auto else ''}{executor.n_jobs} job(s), backend {executor.backend}")
        under_way = {run: _submit(run, executor) for run in runs if not run.done}
        while under_way:
            for run in list(under_way):  # each run's next step is dispatched as soon as its last one is told
                xs, (values, errors, miss), pending = under_way.pop(run)
                ((new_values, new_errors),) = pending.result()
                idx = np.flatnonzero(miss)
                values[idx] = new_values
                for k, i in enumerate(idx):
                    errors[i] = new_errors[k]
                run.tell(xs, values, errors, miss)
                if not run.done:
                    under_way[run] = _submit(run, executor)
                run.flush()  # this step's bookkeeping, while the workers compute the next ones
        out = [run.finish() for run in runs]
    except BaseException as error:
        for run in runs:
            run.stop(error)
        raise
    return out
