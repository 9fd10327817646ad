"""Global sensitivity of a campaign's indexes to its design variables over their box (``kind = "sensitivity"``).

The sample and the analysis are SALib's:

* ``method = "sobol"``: Saltelli's extension of a scrambled Sobol' sequence (``SALib.sample.sobol``), ``N`` base
  samples giving ``N (2 D + 2)`` evaluations for ``D`` variables (``N (D + 2)`` without second-order indices);
  first-order ``S1`` and total ``ST`` indices (and ``S2`` with ``second_order``) by ``SALib.analyze.sobol``, with
  bootstrap confidence intervals (``resamples`` resamples at level ``confidence``).
* ``method = "morris"``: Morris's elementary effects on ``levels`` grid levels, ``N`` trajectories giving
  ``N (D + 1)`` evaluations; ``mu_star`` (mean absolute elementary effect, in the index's unit), its bootstrap
  confidence interval, and ``sigma`` (spread: interactions and non-linearity).

Every variable is sampled uniformly over its box in the space an optimiser searches: linear variables in their
unit, ``scale = "log"`` ones in log10 of it. Internally the sample lives in the unit hypercube, so an elementary
effect is the index's change over a share of the box whatever the variable's unit.

Which variables *matter* for an index, the rule the verdict states:

* Sobol: ``ST > threshold`` and the confidence interval of ``ST`` excludes 0 (``ST - ST_conf > 0``);
* Morris: ``mu_star > threshold * max(mu_star)`` over the index's variables and ``mu_star - mu_star_conf > 0``.

A sample point whose evaluation failed (NaN outputs) leaves no estimator defined: the index is then not analysed,
and the verdict says how many points failed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

__all__ = [
    "METHODS",
    "SensitivitySpec",
    "analyse",
    "evaluations_needed",
    "from_unit",
    "sample",
    "to_unit",
    "unit_problem",
]

METHODS = ("sobol", "morris")
PAIR_COLUMNS = ["variable_1", "variable_2", "S2", "S2_conf"]


@dataclass(frozen=True)
class SensitivitySpec:
    """The ``[sensitivity]`` table of a campaign (module docstring).

    Attributes
    ----------
    method : str; "sobol" or "morris"
    samples : int; Sobol: base samples N (a power of 2); Morris: trajectories
    seed : int; seeds the sample and the bootstrap
    second_order : bool; Sobol: also the second-order indices S2 (N (2 D + 2) evaluations instead of N (D + 2))
    confidence : float; level of the bootstrap confidence intervals, in (0.5, 1)
    resamples : int; bootstrap resamples
    levels : int; Morris: grid levels (even)
    threshold : float; the "matters" rule's threshold (module docstring), in (0, 1)
    indexes : tuple of str; the outputs analysed
    """

    method: str = "sobol"
    samples: int = 1024
    seed: int = 1
    second_order: bool = True
    confidence: float = 0.95
    resamples: int = 500
    levels: int = 4
    threshold: float = 0.05
    indexes: tuple[str, ...] = ()


def unit_problem(names: Sequence[str]) -> dict:
    """SALib's problem over the unit hypercube of the variables ``names``."""
    return {"num_vars": len(names), "names": list(names), "bounds": [[0.0, 1.0]] * len(names)}


def _scaled(variables) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    log = np.array([v.scale == "log" for v in variables])
    low = np.array([np.log10(v.low) if lg else v.low for v, lg in zip(variables, log, strict=True)], dtype=float)
    high = np.array([np.log10(v.high) if lg else v.high for v, lg in zip(variables, log, strict=True)], dtype=float)
    return log, low, high


def from_unit(variables, u: np.ndarray) -> np.ndarray:
    """Physical design vectors (n, D) of unit-hypercube points ``u`` (n, D): uniform in each variable's sampling
    space (its unit, or log10 of it for ``scale = "log"``)."""
    log, low, high = _scaled(variables)
    s = low + np.asarray(u, dtype=float) * (high - low)
    return np.where(log, 10.0 ** np.where(log, s, 0.0), s)


def to_unit(variables, xs: np.ndarray) -> np.ndarray:
    """Unit-hypercube points (n, D) of physical design vectors ``xs`` (n, D); :func:`from_unit`'s inverse."""
    log, low, high = _scaled(variables)
    xs = np.asarray(xs, dtype=float)
    s = np.where(log, np.log10(np.where(log, xs, 1.0)), xs)
    return (s - low) / (high - low)


def _unit_sample(spec: SensitivitySpec, d: int) -> np.ndarray:
    names = [f"x{k}" for k in range(d)]
    problem = unit_problem(names)
    if spec.method == "sobol":
        from SALib.sample import sobol

        return sobol.sample(problem, spec.samples, calc_second_order=spec.second_order, scramble=True, seed=spec.seed)
    from SALib.sample import morris

    return morris.sample(problem, spec.samples, num_levels=spec.levels, seed=spec.seed)


def evaluations_needed(spec: SensitivitySpec, d: int) -> int:
    """Evaluations of a study of ``d`` variables: N (2 D + 2), N (D + 2) or N (D + 1) (module docstring)."""
    if spec.method == "morris":
        return spec.samples * (d + 1)
    return spec.samples * (2 * d + 2 if spec.second_order else d + 2)


def sample(spec: SensitivitySpec, variables) -> np.ndarray:
    """The study's design vectors in SALib's order (the analysis relies on it), physical units.

    Parameters
    ----------
    spec : SensitivitySpec
    variables : sequence of objects with ``low``, ``high`` and ``scale`` (``DesignVariable``)

    Returns
    -------
    numpy.ndarray, shape (:func:`evaluations_needed`, D)
    """
    return from_unit(variables, _unit_sample(spec, len(variables)))


def analyse(spec: SensitivitySpec, variables, xs: np.ndarray, y: np.ndarray) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The sensitivity indices of one output over the sample.

    Parameters
    ----------
    spec : SensitivitySpec
    variables : sequence of objects with ``name``, ``low``, ``high`` and ``scale``
    xs : numpy.ndarray, shape (n, D); the sample's design vectors (physical units, :func:`sample`'s order)
    y : numpy.ndarray, shape (n,); the output at each of them (finite)

    Returns
    -------
    pandas.DataFrame
        One row per variable: ``variable``, then for Sobol ``S1``, ``S1_conf``, ``ST``, ``ST_conf`` (shares of
        the output's variance; ``*_conf`` the half-width of the confidence interval), for Morris ``mu_star``,
        ``mu_star_conf``, ``sigma``, ``mu`` (the output's unit per whole box) and ``mu_star_share``
        (``mu_star / max(mu_star)``); and ``matters`` (the module docstring's rule).
    pandas.DataFrame
        Sobol with ``second_order``: one row per pair of variables, ``variable_1``, ``variable_2``, ``S2``,
        ``S2_conf``; otherwise empty.

    Raises
    ------
    ValueError
        If ``y`` is not finite or does not match the sample's length.
    """
    y = np.asarray(y, dtype=float)
    names = [v.name for v in variables]
    n_expected = evaluations_needed(spec, len(names))
    if y.shape != (n_expected,):
        raise ValueError(f"{len(y)} outputs for a sample of {n_expected} points")
    if not np.all(np.isfinite(y)):
        raise ValueError(f"{int(np.sum(~np.isfinite(y)))} of {len(y)} outputs are not finite")
    problem = unit_problem(names)
    if spec.method == "sobol":
        from SALib.analyze import sobol

        si = sobol.analyze(
            problem,
            y,
            calc_second_order=spec.second_order,
            num_resamples=spec.resamples,
            conf_level=spec.confidence,
            seed=spec.seed,
        )
        out = pd.DataFrame(
            {
                "variable": names,
                "S1": np.asarray(si["S1"], dtype=float),
                "S1_conf": np.asarray(si["S1_conf"], dtype=float),
                "ST": np.asarray(si["ST"], dtype=float),
                "ST_conf": np.asarray(si["ST_conf"], dtype=float),
            }
        )
        out["matters"] = (out.ST > spec.threshold) & (out.ST - out.ST_conf > 0)
        pairs = []
        if spec.second_order:
            s2, s2_conf = np.asarray(si["S2"], dtype=float), np.asarray(si["S2_conf"], dtype=float)
            pairs = [
                {"variable_1": names[i], "variable_2": names[j], "S2": s2[i, j], "S2_conf": s2_conf[i, j]}
                for i in range(len(names))
                for j in range(i + 1, len(names))
            ]
        return out, pd.DataFrame(pairs, columns=PAIR_COLUMNS)
    from SALib.analyze import morris

    u = to_unit(variables, xs)
    si = morris.analyze(
        problem, u, y, num_resamples=spec.resamples, conf_level=spec.confidence, num_levels=spec.levels,
        seed=spec.seed,
    )  # fmt: skip
    mu_star = np.asarray(si["mu_star"], dtype=float)
    top = float(np.max(mu_star)) if mu_star.size else 0.0
    out = pd.DataFrame(
        {
            "variable": names,
            "mu_star": mu_star,
            "mu_star_conf": np.asarray(si["mu_star_conf"], dtype=float),
            "sigma": np.asarray(si["sigma"], dtype=float),
            "mu": np.asarray(si["mu"], dtype=float),
            "mu_star_share": mu_star / top if top > 0 else np.zeros_like(mu_star),
        }
    )
    out["matters"] = (out.mu_star_share > spec.threshold) & (out.mu_star - out.mu_star_conf > 0)
    return out, pd.DataFrame(columns=PAIR_COLUMNS)
