"""From a design's outputs to what an optimiser sees: signed objectives ``F``, constraints ``G <= 0``, feasibility.

A design is **feasible** when it did not fail, its objectives and its constrained outputs are finite, and every
bound is met; the same rule holds for every study kind (a grid study of an ACS is not infeasible because C_a is
NaN for it). The optimiser gets one constraint per bound, ``(value - upper) / |upper|`` or
``(lower - value) / |lower|``, plus an explicit *evaluated* constraint: 0 when the objectives and the
constrained outputs are finite, :data:`FAILED` otherwise, so a failed design ranks behind every evaluated one
by constraint violation alone. Its objectives are never made huge (that would distort crowding): they are set to
the worst finite value seen so far in the run (0 before any), which is also what MOEA/D, with no constraint
handling, sees.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["FAILED", "ResolvedBound", "Scoring", "normalised_hypervolume"]

FAILED = 1e6  # value of the "evaluated" constraint of a design that failed or has non-finite needed outputs


def normalised_hypervolume(objectives: np.ndarray, signs: np.ndarray, scale: np.ndarray) -> float:
    """Hypervolume of objective values (n, n_obj), each against its ACS value ``scale`` (positive): a minimised
    objective as ``value / scale``, a maximised one as ``scale / value`` (infinite unless positive); reference
    point 2 in each (twice worse than the ACS). 0 for no points inside it."""
    if not len(objectives) or not objectives.shape[1]:
        return 0.0
    from pymoo.indicators.hv import HV

    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.where(signs > 0, objectives / scale, np.where(objectives > 0, scale / objectives, np.inf))
    f = f[np.all(f < 2.0, axis=1)]
    if not len(f):
        return 0.0
    return float(HV(ref_point=np.full(f.shape[1], 2.0))(f))


@dataclass(frozen=True)
class ResolvedBound:
    """A constraint bound with its value: ``index`` (output name), ``side`` ("upper"/"lower"), ``value``."""

    index: str
    side: str
    value: float


class Scoring:
    """Objectives, constraints and feasibility of a campaign's outputs.

    Parameters
    ----------
    columns : tuple of str; the output columns, in order
    objectives : tuple of str; objective outputs
    signs : tuple of float; +1 minimise, -1 maximise, per objective
    bounds : list of ResolvedBound
    """

    def __init__(
        self, columns: tuple[str, ...], objectives: tuple[str, ...], signs: tuple[float, ...], bounds: list
    ) -> None:
        self.columns = tuple(columns)
        self.objectives = tuple(objectives)
        self.signs = np.array(signs, dtype=float)
        self.bounds = list(bounds)
        self.objective_cols = [self.columns.index(o) for o in objectives]
        self.bound_cols = [self.columns.index(b.index) for b in self.bounds]
        self.needed_cols = sorted(set(self.objective_cols) | set(self.bound_cols))
        self.n_constr = len(self.bounds) + 1
        self._worst: np.ndarray | None = None

    def constraint_values(self, values: np.ndarray) -> np.ndarray:
        """Normalised bound violations ``g <= 0``, shape (n, n_bounds); NaN where the output is NaN."""
        g = np.empty((len(values), len(self.bounds)))
        for j, (b, col) in enumerate(zip(self.bounds, self.bound_cols, strict=True)):
            scale = abs(b.value) if b.value != 0 else 1.0
            raw = (values[:, col] - b.value) if b.side == "upper" else (b.value - values[:, col])
            g[:, j] = raw / scale
        return g

    def evaluated(self, values: np.ndarray, errors: list[str]) -> np.ndarray:
        """Whether each design was evaluated with finite objectives and constrained outputs, shape (n,)."""
        ok = np.array([not e for e in errors], dtype=bool)
        if self.needed_cols:
            ok &= np.all(np.isfinite(values[:, self.needed_cols]), axis=1)
        return ok

    def feasible(self, values: np.ndarray, errors: list[str]) -> np.ndarray:
        """Evaluated and every bound met, shape (n,)."""
        ok = self.evaluated(values, errors)
        if self.bounds:
            with np.errstate(invalid="ignore"):
                ok &= np.all(self.constraint_values(values) <= 0, axis=1)
        return ok

    def signed_objectives(self, values: np.ndarray) -> np.ndarray:
        """``sign * value`` of each objective (what is minimised), shape (n, n_obj)."""
        return values[:, self.objective_cols] * self.signs

    def optimiser_arrays(self, values: np.ndarray, errors: list[str]) -> tuple[np.ndarray, np.ndarray]:
        """``F`` (n, n_obj) and ``G`` (n, n_bounds + 1) for pymoo (module docstring)."""
        f = self.signed_objectives(values)
        finite = np.isfinite(f)
        seen = np.where(finite, f, -np.inf).max(axis=0, initial=-np.inf)
        self._worst = seen if self._worst is None else np.maximum(self._worst, seen)
        fill = np.where(np.isfinite(self._worst), self._worst, 0.0)
        f = np.where(finite, f, fill)
        ok = self.evaluated(values, errors)
        g = np.where(ok[:, None], self.constraint_values(values), 0.0)
        g = np.column_stack([g, np.where(ok, 0.0, FAILED)])
        return f, g
