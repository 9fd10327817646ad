"""Running campaigns: NSGA-II and grid studies over the cached, parallel evaluator, resumable.

Determinism and resume: a run is a pure function of its campaign (pymoo's NSGA-II draws from its own
generator seeded by the campaign). Every evaluation is appended, CRC-checked, to the run's own store
(``RUN/store``) and to the shared cache the moment its chunk returns. ``--resume`` replays the run from the
start: finished work comes back from the stores at dictionary-lookup cost, so a run killed at any moment
(even ``kill -9``) and resumed reaches the same populations, bit for bit, and computes only what was never
finished. ``checkpoint.json`` records the last finished generation and a hash of its population, which the
replay verifies.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import json
import platform
import socket
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from model import MODEL_VERSION

from .atomic import write_csv, write_text
from .campaign import Campaign
from .design import DesignContext
from .parallel import Executor, Task
from .progress import Progress
from .store import ResultStore

__all__ = ["Run", "RunError", "execute"]

BAD = 1e30  # objective and constraint value given to a failed evaluation
GRID_BATCH = 2000


class RunError(ValueError):
    """A run cannot start (its directory holds another run, its cache is unusable)."""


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


def _now() -> str:
    return dt.datetime.now(dt.UTC).isoformat(timespec="seconds")


def _hash(x: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(x, dtype="<f8").tobytes()).hexdigest()[:16]


class Run:
    """One campaign's run in its directory (see the module docstring).

    Parameters
    ----------
    campaign : Campaign
    directory : Path; the run directory
    resume : bool
    caches : dict; shared :class:`ResultStore` objects by path, so that a batch shares one per namespace
    """

    def __init__(self, campaign: Campaign, directory: Path, *, resume: bool, caches: dict[Path, ResultStore]) -> None:
        self.campaign = campaign
        self.directory = Path(directory)
        manifest = self.directory / "manifest.json"
        if manifest.exists() and not resume:
            raise RunError(
                f"{self.directory}: holds a run already; pass --resume to continue it or --out for a new one"
            )
        if resume and manifest.exists():
            old = json.loads(manifest.read_text(encoding="utf-8"))
            if old.get("campaign_source_sha256") != hashlib.sha256(campaign.source.encode()).hexdigest():
                raise RunError(
                    f"{self.directory}: was started from a different campaign file; cannot resume it with this one"
                )
        self.ctx = DesignContext(campaign.base, campaign.variable_names)
        self.columns = self.ctx.columns
        self.directory.mkdir(parents=True, exist_ok=True)
        self.store = ResultStore(self.directory / "store", len(campaign.variables), self.columns)
        self.cache: ResultStore | None = None
        if campaign.cache is not None:
            path = (campaign.cache / self.ctx.fingerprint()).resolve()
            if path not in caches:
                caches[path] = ResultStore(path, len(campaign.variables), self.columns)
            self.cache = caches[path]
        self.references = {name: self.ctx.reference(name) for name in sorted(campaign.references_needed())}
        self.bounds = self._resolve_bounds()
        self.checkpoint = self._read_checkpoint() if resume else None
        self.computed = self.cached = 0
        self.rows: list[tuple[int, np.ndarray, np.ndarray, str]] = []
        self.history: list[dict[str, float]] = []
        self.generation = 0
        self.started = _now()
        self.t0 = time.perf_counter()
        self.log_path = self.directory / "run.log"
        write_text(self.directory / "campaign.toml", campaign.source)
        self._write_manifest(status="running")
        self._setup()

    # ----- set-up -------------------------------------------------------------------------------------
    def _resolve_bounds(self) -> list[tuple[str, int, str, float]]:
        out = []
        for c in self.campaign.constraints:
            col = self.columns.index(c.index)
            for side, bound in (("upper", c.upper), ("lower", c.lower)):
                if bound is not None:
                    out.append((c.index, col, side, bound.resolve(c.index, self.references)))
        return out

    def _read_checkpoint(self) -> dict | None:
        path = self.directory / "checkpoint.json"
        if not path.exists():
            return None
        try:
            return json.loads(path.read_text(encoding="utf-8"))
        except json.JSONDecodeError:
            return None

    def _setup(self) -> None:
        c = self.campaign
        self.log_scale = np.array([v.scale == "log" for v in c.variables])
        low = np.array([v.low for v in c.variables])
        high = np.array([v.high for v in c.variables])
        self.xl = np.where(self.log_scale, np.log10(np.where(self.log_scale, low, 1.0)), low)
        self.xu = np.where(self.log_scale, np.log10(np.where(self.log_scale, high, 1.0)), high)
        self.objective_cols = [self.columns.index(o) for o in c.objectives]
        acs = self.references["acs"]
        scale = np.array([abs(acs.get(o, np.nan)) for o in c.objectives])
        self.hv_scale = np.where(np.isfinite(scale) & (scale > 0), scale, 1.0)
        if c.kind == "nsga2":
            from pymoo.algorithms.moo.nsga2 import NSGA2
            from pymoo.core.problem import Problem

            self.problem = Problem(
                n_var=len(c.variables), n_obj=len(c.objectives), n_ieq_constr=len(self.bounds), xl=self.xl, xu=self.xu
            )
            self.algorithm = NSGA2(pop_size=c.population, eliminate_duplicates=True)
            self.algorithm.setup(self.problem, termination=("n_gen", c.generations), seed=c.seed, verbose=False)
            self.total_steps = c.generations
        else:
            axes = []
            for v in c.variables:
                axes.append(
                    np.geomspace(v.low, v.high, v.points) if v.scale == "log" else np.linspace(v.low, v.high, v.points)
                )
            mesh = np.meshgrid(*axes, indexing="ij")
            self.grid_points = np.column_stack([m.ravel() for m in mesh])
            self.total_steps = int(np.ceil(len(self.grid_points) / GRID_BATCH))
        self._pending_pop = None

    # ----- stepping -----------------------------------------------------------------------------------
    @property
    def done(self) -> bool:
        if self.campaign.kind == "nsga2":
            return not self.algorithm.has_next()
        return self.generation >= self.total_steps

    def decode(self, genes: np.ndarray) -> np.ndarray:
        """Physical design vectors of genes (log-scaled variables are optimised in log10)."""
        return np.where(self.log_scale, 10.0**genes, genes)

    def ask(self) -> np.ndarray:
        """The designs of the next step, shape (n, n_var)."""
        if self.campaign.kind == "nsga2":
            self._pending_pop = self.algorithm.ask()
            return self.decode(self._pending_pop.get("X"))
        start = self.generation * GRID_BATCH
        return self.grid_points[start : start + GRID_BATCH]

    def lookup(self, xs: np.ndarray) -> tuple[np.ndarray, list[str], np.ndarray]:
        """Outputs already stored (run store first, then the shared cache); the mask of misses."""
        values = np.full((len(xs), len(self.columns)), np.nan)
        errors = [""] * len(xs)
        miss = np.ones(len(xs), dtype=bool)
        recovered = []
        for i, x in enumerate(xs):
            hit = self.store.get(x)
            if hit is None and self.cache is not None:
                hit = self.cache.get(x)
                if hit is not None:
                    recovered.append(i)
            if hit is not None:
                values[i], errors[i] = hit
                miss[i] = False
        if recovered:
            idx = np.array(recovered)
            self.store.put_many(xs[idx], values[idx], [errors[i] for i in recovered])
        return values, errors, miss

    def constraint_values(self, values: np.ndarray) -> np.ndarray:
        """Normalised constraint violations ``G <= 0`` (n, n_constraints); NaN outputs give :data:`BAD`."""
        g = np.empty((len(values), len(self.bounds)))
        for j, (_, col, side, bound) in enumerate(self.bounds):
            scale = abs(bound) if bound != 0 else 1.0
            raw = (values[:, col] - bound) if side == "upper" else (bound - values[:, col])
            g[:, j] = raw / scale
        return np.where(np.isfinite(g), g, BAD)

    def tell(self, xs: np.ndarray, values: np.ndarray, errors: list[str], computed: np.ndarray) -> None:
        """Record the outputs of the step's designs and advance."""
        if computed.any():
            idx = np.flatnonzero(computed)
            self.store.put_many(xs[idx], values[idx], [errors[i] for i in idx])
            if self.cache is not None:
                self.cache.put_many(xs[idx], values[idx], [errors[i] for i in idx])
        self.computed += int(computed.sum())
        self.cached += int((~computed).sum())
        self.generation += 1
        for x, v, e in zip(xs, values, errors, strict=True):
            self.rows.append((self.generation, x, v, e))
        if self.campaign.kind == "nsga2":
            from pymoo.core.evaluator import Evaluator
            from pymoo.problems.static import StaticProblem

            f = values[:, self.objective_cols]
            f = np.where(np.isfinite(f), f, BAD)
            kwargs = {"F": f}
            if self.bounds:
                kwargs["G"] = self.constraint_values(values)
            Evaluator().eval(StaticProblem(self.problem, **kwargs), self._pending_pop)
            self.algorithm.tell(infills=self._pending_pop)
            population = self.decode(self.algorithm.pop.get("X"))
        else:
            population = xs
        self._record_history(population)

    def _feasible(self, values: np.ndarray) -> np.ndarray:
        ok = (
            np.all(np.isfinite(values[:, self.objective_cols]), axis=1)
            if self.objective_cols
            else np.all(np.isfinite(values), axis=1)
        )
        if self.bounds:
            ok &= np.all(self.constraint_values(values) <= 0, axis=1)
        return ok

    def _record_history(self, population: np.ndarray) -> None:
        pop_values = np.array([self.store.get(x)[0] for x in population])
        feasible = self._feasible(pop_values)
        entry = {
            "generation": self.generation,
            "evaluations": len(self.rows),
            "computed": self.computed,
            "cached": self.cached,
            "feasible_share": float(feasible.mean()) if len(feasible) else 0.0,
            "hypervolume": self._hypervolume(pop_values[feasible]),
            "elapsed_s": time.perf_counter() - self.t0,
        }
        for o, col in zip(self.campaign.objectives, self.objective_cols, strict=True):
            entry[f"best_{o}"] = float(np.min(pop_values[feasible, col])) if feasible.any() else float("nan")
        self.history.append(entry)
        if self.checkpoint and self.checkpoint.get("generation") == self.generation:
            if self.checkpoint.get("population") != _hash(population):
                raise RunError(
                    f"{self.directory}: replaying generation {self.generation} gave another population "
                    "than the checkpoint (the model or the library versions changed?)"
                )
        write_text(
            self.directory / "checkpoint.json",
            json.dumps(
                {
                    "generation": self.generation,
                    "population": _hash(population),
                    "evaluations": len(self.rows),
                    "finished": self.done,
                    "time": _now(),
                }
            ),
        )
        write_csv(self.directory / "history.csv", pd.DataFrame(self.history))

    def _hypervolume(self, values: np.ndarray) -> float:
        """Hypervolume of the feasible designs, objectives divided by the ACS values, reference point 2."""
        if not len(values) or not self.objective_cols:
            return 0.0
        from pymoo.indicators.hv import HV

        f = values[:, self.objective_cols] / self.hv_scale
        f = f[np.all(f < 2.0, axis=1)]
        if not len(f):
            return 0.0
        return float(HV(ref_point=np.full(f.shape[1], 2.0))(f))

    # ----- results ------------------------------------------------------------------------------------
    def evaluations_frame(self) -> pd.DataFrame:
        """Every evaluation so far: generation, design, outputs, constraint values, feasible, error."""
        c = self.campaign
        gen = np.array([r[0] for r in self.rows], dtype=int)
        xs = np.array([r[1] for r in self.rows]).reshape(len(self.rows), len(c.variables))
        values = np.array([r[2] for r in self.rows]).reshape(len(self.rows), len(self.columns))
        frame = pd.DataFrame(xs, columns=list(c.variable_names))
        frame.insert(0, "generation", gen)
        outputs = pd.DataFrame(values, columns=list(self.columns))
        outputs = outputs.drop(columns=[v for v in c.variable_names if v in outputs.columns])  # e.g. C_a
        frame = pd.concat([frame, outputs], axis=1)
        g = self.constraint_values(values) if self.bounds else np.zeros((len(values), 0))
        extra = pd.DataFrame({f"g_{index}_{side}": g[:, j] for j, (index, _, side, _) in enumerate(self.bounds)})
        extra["feasible"] = self._feasible(values)
        extra["error"] = [r[3] for r in self.rows]
        return pd.concat([frame, extra], axis=1)

    def pareto_frame(self, evaluations: pd.DataFrame) -> pd.DataFrame:
        """Feasible non-dominated designs of all evaluations, readable column names with units."""
        from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

        c = self.campaign
        feasible = evaluations[evaluations.feasible].drop_duplicates(subset=list(c.variable_names))
        if c.objectives and len(feasible):
            f = feasible[list(c.objectives)].to_numpy()
            front = NonDominatedSorting().do(f, only_non_dominated_front=True)
            front = feasible.iloc[np.sort(front)]
        else:
            front = feasible.iloc[0:0]
        units = {v.name: v.unit for v in c.variables} | self.ctx.outputs
        keep = list(dict.fromkeys([*c.variable_names, *c.objectives, *self.columns]))
        out = front[["generation", *keep]].copy()
        out.columns = ["generation"] + [f"{k} [{units[k]}]" for k in keep]
        return out.reset_index(drop=True)

    def finish(self, *, report: bool = True) -> None:
        """Write the results (evaluations, Pareto front, references, manifest) and, unless told not to, the report."""
        evaluations = self.evaluations_frame()
        write_csv(self.directory / "evaluations.csv", evaluations)
        write_csv(self.directory / "pareto.csv", self.pareto_frame(evaluations))
        refs = pd.DataFrame([{"configuration": name} | values for name, values in self.references.items()])
        write_csv(self.directory / "references.csv", refs)
        self._write_manifest(status="finished")
        self.log(
            f"finished: {len(evaluations)} evaluations, {self.computed} computed, {self.cached} from cache; "
            f"{int(evaluations.feasible.sum())} feasible"
        )
        self.store.close()
        if report:
            from .report import build_report

            build_report(self.directory)
            self.log(f"report written to {self.directory / 'report'}")

    def _write_manifest(self, status: str) -> None:
        c = self.campaign
        manifest = {
            "campaign": c.name,
            "campaign_file": str(c.path),
            "kind": c.kind,
            "status": status,
            "campaign_source_sha256": hashlib.sha256(c.source.encode()).hexdigest(),
            "seed": c.seed,
            "population": c.population,
            "generations": c.generations,
            "variables": list(c.variable_names),
            "objectives": list(c.objectives),
            "constraints": [{"index": i, "side": s, "bound": b} for i, _, s, b in self.bounds],
            "started": self.started,
            "ended": _now() if status == "finished" else None,
            "host": socket.gethostname(),
            "model_version": MODEL_VERSION,
            "versions": _versions(),
            "namespace": self.ctx.fingerprint(),
            "evaluations_computed": self.computed,
            "evaluations_cached": self.cached,
            "argv": sys.argv,
        }
        write_text(self.directory / "manifest.json", json.dumps(manifest, indent=2))

    def log(self, line: str) -> None:
        """Append a time-stamped line to ``run.log``."""
        stamp = _now()
        with open(self.log_path, "a", encoding="utf-8") as handle:
            handle.write(f"{stamp} {line}\n")


def execute(runs: list[Run], executor: Executor, progress: Progress | None = None, *, report: bool = True) -> None:
    """Step every run to completion side by side, sharing ``executor``'s workers; then write each run's
    results (and its report unless ``report`` is false)."""
    for run in runs:
        run.log(
            f"start {run.campaign.name}: {run.campaign.kind}, seed {run.campaign.seed}, "
            f"{executor.n_jobs} job(s), backend {executor.backend}"
        )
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
            h = run.history[-1]
            run.log(
                f"generation {h['generation']}: {h['evaluations']} evaluations ({run.computed} computed, "
                f"{run.cached} from cache), feasible {h['feasible_share']:.0%}, hypervolume {h['hypervolume']:.4g}"
            )
            if progress is not None:
                progress.update(run)
    for run in runs:
        run.finish(report=report)
        if progress is not None:
            progress.finish(run)
