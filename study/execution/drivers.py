"""Drivers: one per study kind, each with pymoo's ask/tell protocol.

``ask()`` gives the designs of the next step (physical units, shape (n, n_var)); ``tell(xs, values, errors)``
hands back their outputs; ``done`` says whether the study is over; ``population()`` is the set of designs that
sums up the state after the last step (an optimiser's population, a grid's last batch). A driver knows nothing of
files, caches or workers.

Optimisation: ``[algorithm] name`` selects pymoo's NSGA-II, NSGA-III, MOEA/D (the generation-wise
``ParallelMOEAD``), SMS-EMOA or AGE-MOEA. NSGA-III and MOEA/D take Riesz-energy reference directions, one per
population member (``get_reference_directions("energy", n_obj, population, seed=1)``, deterministic). Every
algorithm draws from its own generator seeded by the campaign, so a run is a pure function of its campaign;
termination is after ``generations`` or, whichever is first, with ``termination = "ftol"`` when pymoo's
objective-space tolerance (``MultiObjectiveSpaceTermination(ftol)``) holds over ``period`` generations, with
``termination = "hvtol"`` when the relative change of the feasible designs' hypervolume (the run's own,
:func:`study.common.scoring.normalised_hypervolume`; a pymoo ``DeltaToleranceTermination``) stays within ``hvtol`` over
``period`` generations.
"""

from __future__ import annotations

import numpy as np
from pymoo.termination.delta import DeltaToleranceTermination

from ..campaign.parse import Campaign
from ..common.scoring import Scoring, normalised_hypervolume

__all__ = [
    "GRID_BATCH",
    "Driver",
    "GridDriver",
    "HypervolumeTolerance",
    "OptimisationDriver",
    "SensitivityDriver",
    "make_driver",
]

GRID_BATCH = 2000


class Driver:
    """Base class: ``ask``, ``tell``, ``done``, ``population``; ``step`` counts finished steps."""

    total_steps: int = 0

    def __init__(self) -> None:
        self.step = 0

    @property
    def done(self) -> bool:
        """Whether the study is over."""
        raise NotImplementedError

    def ask(self) -> np.ndarray:
        """The designs of the next step, shape (n, n_var), physical units."""
        raise NotImplementedError

    def tell(self, xs: np.ndarray, values: np.ndarray, errors: list[str]) -> None:
        """The outputs (n, n_out) and error messages of the designs of the last :meth:`ask`."""
        raise NotImplementedError

    def population(self) -> np.ndarray:
        """The designs that sum up the state after the last step, shape (m, n_var)."""
        raise NotImplementedError


def _algorithm(c: Campaign):
    n_obj = len(c.objectives)
    if c.algorithm == "nsga2":
        from pymoo.algorithms.moo.nsga2 import NSGA2

        return NSGA2(pop_size=c.population, eliminate_duplicates=True)
    if c.algorithm == "smsemoa":
        from pymoo.algorithms.moo.sms import SMSEMOA

        return SMSEMOA(pop_size=c.population, n_offsprings=c.population, eliminate_duplicates=True)
    if c.algorithm == "agemoea":
        from pymoo.algorithms.moo.age import AGEMOEA

        return AGEMOEA(pop_size=c.population, eliminate_duplicates=True)
    from pymoo.util.ref_dirs import get_reference_directions

    ref_dirs = get_reference_directions("energy", n_obj, c.population, seed=1)
    if c.algorithm == "nsga3":
        from pymoo.algorithms.moo.nsga3 import NSGA3

        return NSGA3(ref_dirs=ref_dirs, pop_size=c.population, eliminate_duplicates=True)
    if c.algorithm == "moead":
        from pymoo.algorithms.moo.moead import ParallelMOEAD

        return ParallelMOEAD(ref_dirs=ref_dirs, n_neighbors=min(15, c.population))
    raise AssertionError(c.algorithm)


class HypervolumeTolerance(DeltaToleranceTermination):
    """pymoo termination: the relative change of the hypervolume of the algorithm's feasible optimum between
    generations is at most ``tol`` (objectives signed as pymoo sees them; ``signs`` and ``scale`` as in
    :func:`study.common.scoring.normalised_hypervolume`)."""

    def __init__(self, tol: float, signs: np.ndarray, scale: np.ndarray) -> None:
        super().__init__(tol)
        self.signs, self.scale = np.asarray(signs), np.asarray(scale)

    def _data(self, algorithm) -> float:
        opt = algorithm.opt
        feasible = np.asarray(opt.get("CV"), dtype=float).reshape(len(opt), -1)[:, 0] <= 0
        f = opt.get("F")[feasible] * self.signs  # back to the outputs' own signs
        return normalised_hypervolume(f, self.signs, self.scale)

    def _delta(self, prev: float, current: float) -> float:
        return abs(current - prev) / max(abs(prev), 1e-12)


def _termination(c: Campaign, signs: np.ndarray, scale: np.ndarray):
    from pymoo.termination.max_gen import MaximumGenerationTermination

    limit = MaximumGenerationTermination(c.generations)
    if c.termination == "generations":
        return limit
    from pymoo.termination.collection import TerminationCollection
    from pymoo.termination.ftol import MultiObjectiveSpaceTermination
    from pymoo.termination.robust import RobustTermination

    if c.termination == "ftol":
        tolerance = MultiObjectiveSpaceTermination(tol=c.ftol, only_feas=True)
    else:
        tolerance = HypervolumeTolerance(c.hvtol, signs, scale)
    return TerminationCollection(limit, RobustTermination(tolerance, period=c.period))


class OptimisationDriver(Driver):
    """A pymoo algorithm over the campaign's variables (log-scaled ones optimised in log10).

    Parameters
    ----------
    campaign : Campaign
    scoring : Scoring; turns outputs into ``F`` and ``G``
    hv_scale : numpy.ndarray, shape (n_obj,); the objectives' ACS values, for ``termination = "hvtol"``
    """

    def __init__(self, campaign: Campaign, scoring: Scoring, hv_scale: np.ndarray | None = None) -> None:
        super().__init__()
        from pymoo.core.problem import Problem

        v = campaign.variables
        self.scoring = scoring
        self.log_scale = np.array([x.scale == "log" for x in v])
        low, high = np.array([x.low for x in v]), np.array([x.high for x in v])
        xl = np.where(self.log_scale, np.log10(np.where(self.log_scale, low, 1.0)), low)
        xu = np.where(self.log_scale, np.log10(np.where(self.log_scale, high, 1.0)), high)
        constrained = campaign.algorithm != "moead"
        self.problem = Problem(
            n_var=len(v),
            n_obj=len(campaign.objectives),
            n_ieq_constr=scoring.n_constr if constrained else 0,
            xl=xl,
            xu=xu,
        )
        self.constrained = constrained
        self.algorithm = _algorithm(campaign)
        scale = np.ones(len(campaign.objectives)) if hv_scale is None else hv_scale
        termination = _termination(campaign, scoring.signs, scale)
        self.algorithm.setup(self.problem, termination=termination, seed=campaign.seed, verbose=False)
        self.total_steps = campaign.generations
        self._pending = None

    def decode(self, genes: np.ndarray) -> np.ndarray:
        """Physical design vectors of genes, shape (n, n_var)."""
        x = np.array(genes, dtype=float)
        x[:, self.log_scale] = 10.0 ** x[:, self.log_scale]  # only the log-scaled genes: 10**P_bar overflows
        return x

    @property
    def done(self) -> bool:
        return not self.algorithm.has_next()

    def ask(self) -> np.ndarray:
        """The designs of the next step, shape (n, n_var)."""
        self._pending = self.algorithm.ask()
        return self.decode(self._pending.get("X"))

    def tell(self, xs: np.ndarray, values: np.ndarray, errors: list[str]) -> None:
        """Take the outputs of the last asked designs."""
        from pymoo.core.evaluator import Evaluator
        from pymoo.problems.static import StaticProblem

        f, g = self.scoring.optimiser_arrays(values, errors)
        kwargs = {"F": f, "G": g} if self.constrained else {"F": f}
        Evaluator().eval(StaticProblem(self.problem, **kwargs), self._pending)
        self.algorithm.tell(infills=self._pending)
        self.step += 1

    def population(self) -> np.ndarray:
        """The designs that sum up the state, shape (m, n_var)."""
        return self.decode(self.algorithm.pop.get("X"))


class GridDriver(Driver):
    """The full-factorial grid of the campaign's variables, in batches of :data:`GRID_BATCH` points."""

    def __init__(self, campaign: Campaign) -> None:
        super().__init__()
        axes = [
            np.geomspace(v.low, v.high, v.points) if v.scale == "log" else np.linspace(v.low, v.high, v.points)
            for v in campaign.variables
        ]
        mesh = np.meshgrid(*axes, indexing="ij")
        self.points = np.column_stack([m.ravel() for m in mesh])
        self.total_steps = int(np.ceil(len(self.points) / GRID_BATCH))
        self._last = self.points[:0]

    @property
    def done(self) -> bool:
        return self.step >= self.total_steps

    def ask(self) -> np.ndarray:
        """The designs of the next step, shape (n, n_var)."""
        return self.points[self.step * GRID_BATCH : (self.step + 1) * GRID_BATCH]

    def tell(self, xs: np.ndarray, values: np.ndarray, errors: list[str]) -> None:
        """Take the outputs of the last asked designs."""
        self._last = xs
        self.step += 1

    def population(self) -> np.ndarray:
        """The designs that sum up the state, shape (m, n_var)."""
        return self._last


class SensitivityDriver(GridDriver):
    """A ``kind = "sensitivity"`` study's SALib sample (:func:`study.campaign.sensitivity.sample`, a pure function
    of the campaign), evaluated in SALib's order in batches of :data:`GRID_BATCH` points like a grid, so that a
    stopped study resumes from its store and shares the cache."""

    def __init__(self, campaign: Campaign) -> None:
        Driver.__init__(self)
        from ..campaign.sensitivity import sample

        self.points = sample(campaign.sensitivity, campaign.variables)
        self.total_steps = int(np.ceil(len(self.points) / GRID_BATCH))
        self._last = self.points[:0]


def make_driver(campaign: Campaign, scoring: Scoring, hv_scale: np.ndarray | None = None) -> Driver:
    """The driver of the campaign's study kind (``hv_scale``: :class:`OptimisationDriver`)."""
    if campaign.kind == "grid":
        return GridDriver(campaign)
    if campaign.kind == "sensitivity":
        return SensitivityDriver(campaign)
    return OptimisationDriver(campaign, scoring, hv_scale)
