"""Running planned campaigns: campaign -> plan -> driver <-> cached evaluator -> observers -> results -> report.

A :class:`Run` joins one :class:`~study.plan.RunPlan` to a driver (:mod:`study.drivers`, ask/tell), a cached
evaluator (:mod:`study.evaluation`: the run store and the shared cache) and observers (:mod:`study.observers`:
checkpoint, history, results, manifest, log, progress). :func:`execute` steps every run side by side on one
:class:`~study.parallel.Executor` and returns their :class:`~study.results.RunResults`.

Determinism and resume: a run is a pure function of its campaign (the algorithm draws from its own generator
seeded by the campaign). Every evaluation is appended, CRC-checked, to the run's store and to the shared cache
when its step returns. Continuing a run replays it from the start: finished work comes back from the stores at
dictionary-lookup cost, so a run killed at any moment and resumed reaches the same populations, bit for bit,
and computes only what was never finished; the checkpoint verifies every replayed generation.

Failures (:data:`study.design.FAILURES`) are recorded designs; any other exception stops the run (see
:func:`execute`). A run in which every design failed raises :class:`AllDesignsFailed` after writing its results.
"""

from __future__ import annotations

import platform
import socket
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pandas as pd

from model import MODEL_VERSION

from .atomic import write_text
from .drivers import make_driver
from .evaluation import CachedEvaluator
from .observers import Observer, default_observers, now
from .parallel import Executor, Task
from .plan import RunPlan, clear_run
from .results import RunResults
from .scoring import Scoring, normalised_hypervolume
from .store import ResultStore

__all__ = ["AllDesignsFailed", "Run", "RunError", "execute"]


class RunError(ValueError):
    """A run cannot go on (its directory or store is unusable)."""


class AllDesignsFailed(RuntimeError):
    """Every design of a run failed."""


def _versions() -> dict[str, str]:
    import joblib
    import matplotlib
    import pymoo
    import scipy

    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "pandas": pd.__version__,
        "pymoo": pymoo.__version__,
        "joblib": joblib.__version__,
        "matplotlib": matplotlib.__version__,
        "model": MODEL_VERSION,
    }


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
        self.rows: list[tuple[int, np.ndarray, np.ndarray, str]] = []
        self.history: list[dict[str, float]] = []
        self.last_errors: list[str] = []
        self.started = now()
        self.t0 = time.perf_counter()
        self.log_path = self.directory / "run.log"
        self.evaluations: pd.DataFrame | None = None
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
        """Record the step's outputs, advance the driver, add the history entry, tell the observers."""
        self.evaluator.record(xs, values, errors, computed)
        self.driver.tell(xs, values, errors)
        for x, v, e in zip(xs, values, errors, strict=True):
            self.rows.append((self.generation, x, v, e))
        self.last_errors = list(errors)
        self.history.append(self._history_entry(xs, errors))
        self._notify("step")

    def finish(self) -> RunResults:
        """Build the results, tell the observers (which write them), close the run store."""
        self.evaluations = self.evaluations_frame()
        self.pareto = self.pareto_frame(self.evaluations)
        self._notify("finish")
        self.evaluator.close()
        refs = pd.DataFrame([{"configuration": n} | v for n, v in self.references.items()])
        return RunResults(
            self.directory, self.manifest("finished"), self.evaluations, self.pareto, pd.DataFrame(self.history), refs
        )

    def stop(self, error: BaseException) -> None:
        """The run ends early: tell the observers, close the run store."""
        if self.evaluator is None:
            return
        for observer in self.observers:
            try:
                observer.stop(self, error)
            except Exception as inner:  # an observer failing while stopping must not hide the first error
                self.log(f"observer {type(observer).__name__} failed while stopping: {inner}")
        self.evaluator.close()

    # ----- bookkeeping ---------------------------------------------------------------------------------
    @staticmethod
    def commonest_error(errors: list[str]) -> str:
        """The most frequent non-empty error message and its count, or "-"."""
        counts = Counter(e for e in errors if e)
        if not counts:
            return "-"
        message, n = counts.most_common(1)[0]
        return f"{message} ({n} times)"

    @property
    def n_failed(self) -> int:
        """Evaluations that failed."""
        return sum(1 for r in self.rows if r[3])

    @property
    def n_feasible(self) -> int:
        """Feasible evaluations (after :meth:`finish`)."""
        return int(self.evaluations.feasible.sum()) if self.evaluations is not None else 0

    def _history_entry(self, xs: np.ndarray, errors: list[str]) -> dict[str, float]:
        population = self.driver.population()
        hits = [self.evaluator.get(x) for x in population]
        values = np.array([v for v, _ in hits]).reshape(len(population), len(self.columns))
        feasible = self.scoring.feasible(values, [e for _, e in hits])
        entry = {
            "generation": self.generation,
            "evaluations": len(self.rows),
            "computed": self.computed,
            "cached": self.cached,
            "failed_share": float(np.mean([bool(e) for e in errors])) if errors else 0.0,
            "feasible_share": float(feasible.mean()) if len(feasible) else 0.0,
            "hypervolume": self._hypervolume(values[feasible]),
            "elapsed_s": time.perf_counter() - self.t0,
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
    def evaluations_frame(self) -> pd.DataFrame:
        """Every evaluation so far: generation, design, outputs, constraint values, feasible, error."""
        c = self.campaign
        gen = np.array([r[0] for r in self.rows], dtype=int)
        xs = np.array([r[1] for r in self.rows]).reshape(len(self.rows), len(c.variables))
        values = np.array([r[2] for r in self.rows]).reshape(len(self.rows), len(self.columns))
        errors = [r[3] for r in self.rows]
        frame = pd.DataFrame(xs, columns=list(c.variable_names))
        frame.insert(0, "generation", gen)
        outputs = pd.DataFrame(values, columns=list(self.columns))
        outputs = outputs.drop(columns=[v for v in c.variable_names if v in outputs.columns])  # e.g. C_a
        frame = pd.concat([frame, outputs], axis=1)
        g = self.scoring.constraint_values(values)
        extra = pd.DataFrame({f"g_{b.index}_{b.side}": g[:, j] for j, b in enumerate(self.bounds)})
        extra["feasible"] = self.scoring.feasible(values, errors)
        extra["error"] = errors
        return pd.concat([frame, extra], axis=1)

    def pareto_frame(self, evaluations: pd.DataFrame) -> pd.DataFrame:
        """Feasible non-dominated designs of all evaluations, readable column names with units."""
        from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

        c = self.campaign
        feasible = evaluations[evaluations.feasible].drop_duplicates(subset=list(c.variable_names))
        if c.objectives and len(feasible):
            f = feasible[list(c.objectives)].to_numpy() * np.array(c.signs)
            front = NonDominatedSorting().do(f, only_non_dominated_front=True)
            front = feasible.iloc[np.sort(front)]
        else:
            front = feasible.iloc[0:0]
        units = {v.name: v.unit for v in c.variables} | self.ctx.outputs
        keep = list(dict.fromkeys([*c.variable_names, *c.objectives, *self.columns]))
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
        """Append a time-stamped line to ``run.log``."""
        with open(self.log_path, "a", encoding="utf-8") as handle:
            handle.write(f"{now()} {line}\n")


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
    """
    try:
        for run in runs:
            run.start()
            run.log(f"{executor.n_jobs} job(s), backend {executor.backend}")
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
            results = executor.run(tasks)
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
    if report:
        from .report import build_report

        for run in runs:
            build_report(run.directory)
            run.log(f"report written to {run.directory / 'report'}")
    failed = [r for r in runs if r.rows and r.n_failed == len(r.rows)]
    if failed:
        r = failed[0]
        raise AllDesignsFailed(
            f"{r.campaign.name}: every one of its {len(r.rows)} designs failed; commonest error: "
            f"{r.commonest_error([row[3] for row in r.rows])}"
        )
    return out
