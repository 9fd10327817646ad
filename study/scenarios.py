"""Scenario sets: operating points of one design (road, speed, coherence, comfort point, load, lateral
acceleration) and the aggregates over them (ISO 2631-1 exposure, time-share mean, worst case).

A campaign's ``[[scenarios]]`` each name a ``share`` of the mission time and overrides of ``[base]``
(:data:`OVERRIDES`). Every output of every scenario is a column ``<scenario>.<output>``; the ``[base]`` itself
stays evaluated under its plain names (the nominal operating point the report's pages show). Aggregates are
columns ``<kind>(<output>)`` (over every scenario) or ``<kind>(<output> over <a>+<b>)`` (over the scenarios a
campaign's ``scenarios = [...]`` names, e.g. the patient's exposure over the runs that carry one):

- ``exposure``: the ISO 2631-1 energy-equivalent RMS ``sqrt(sum_i w_i a_i^2)`` with ``w_i = t_i / sum t``; only
  for the frequency-weighted RMS accelerations (:func:`exposure_allowed`: ``R_I`` and ``a_w_<channel>``);
- ``mean``: the time-share weighted mean ``sum_i w_i a_i``;
- ``max`` / ``min``: the largest / smallest value over the scenarios (a campaign's ``aggregate = "max"`` is the
  *worst case*: the largest of a minimised objective or an upper-bounded constraint, the smallest of a
  maximised one or a lower-bounded one).

The weights are normalised first, so that one scenario of any share gives ``w = 1`` exactly and every aggregate
equals its scenario's value bit for bit.

A scenario that differs from an earlier one only in its road roughness (road class) shares its model *and* its
responses: every random-road variance is linear in ``G_d(n0)`` (:class:`model.RoadInput`), so its RMS indexes
are the other's times ``sqrt(r)``, its mode energies times ``r`` and everything else equal
(:func:`scaled_outputs`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

__all__ = [
    "AGGREGATES",
    "OVERRIDES",
    "Scenario",
    "aggregate_column",
    "aggregate_values",
    "exposure_allowed",
    "roughness_ratio",
    "scaled_outputs",
]

AGGREGATES = ("exposure", "mean", "max", "all")  # what a campaign may ask for (aggregate = ...)
COLUMN_KINDS = ("exposure", "mean", "max", "min")  # aggregate columns: "<kind>(<output>)"
OVERRIDES = (
    "road_class",
    "roughness",
    "speed_kmh",
    "waviness",
    "coherence",
    "comfort",
    "vehicle",
    "lateral_acceleration",
    "limit_roll_angle",
)
# outputs a road's roughness does not change (model and statics); the rest scale (module docstring)
_ROAD_FREE = ("M_roll_limit", "phi_static", "phi_static_suspension", "C_a")
_RMS_PREFIXES = ("a_w_", "R_I", "sigma_", "gamma_")


@dataclass(frozen=True)
class Scenario:
    """One operating point: ``name``, time ``share`` (any unit, >= 0) and ``[base]`` ``overrides``."""

    name: str
    share: float
    overrides: dict[str, Any] = field(default_factory=dict)

    def apply(self, base):
        """``base`` (a :class:`study.design.BaseConfig` without scenarios) with this scenario's overrides;
        ``vehicle`` overrides are merged over the base's, a road class replaces a base roughness and a
        roughness a base road class."""
        changes = dict(self.overrides)
        if "vehicle" in changes:
            changes["vehicle"] = dict(base.vehicle) | dict(changes["vehicle"])
        if "road_class" in changes and "roughness" not in changes:
            changes["roughness"] = None
        if "roughness" in changes and "road_class" not in changes:
            changes["road_class"] = None
        return replace(base, **changes)


def aggregate_column(kind: str, index: str, subset: tuple[str, ...] = ()) -> str:
    """The column name of aggregate ``kind`` (one of :data:`COLUMN_KINDS`) of output ``index``: over every
    scenario, ``kind(index)``; over the scenarios ``subset`` only, ``kind(index over a+b)``."""
    return f"{kind}({index} over {'+'.join(subset)})" if subset else f"{kind}({index})"


def exposure_allowed(index: str) -> bool:
    """Whether the ISO 2631-1 energy-equivalent exposure applies: frequency-weighted RMS accelerations only
    (``R_I``, ``a_w_<channel>``)."""
    return index == "R_I" or index.startswith("a_w_")


def aggregate_values(kind: str, values: np.ndarray, shares: np.ndarray) -> np.ndarray:
    """Aggregate ``kind`` over scenarios.

    Parameters
    ----------
    kind : one of :data:`COLUMN_KINDS`
    values : numpy.ndarray, shape (n, n_scenarios); one output of n designs in each scenario
    shares : numpy.ndarray, shape (n_scenarios,); time shares (>= 0, positive sum)

    Returns
    -------
    numpy.ndarray, shape (n,); NaN where a scenario's value is NaN
    """
    values = np.asarray(values, dtype=float)
    w = np.asarray(shares, dtype=float) / float(np.sum(shares))
    if kind == "exposure":
        return np.sqrt((values**2) @ w)
    if kind == "mean":
        return values @ w
    if kind == "max":
        return np.max(values, axis=1)
    if kind == "min":
        return np.min(values, axis=1)
    raise ValueError(f"aggregate {kind!r} is unknown; expected one of {COLUMN_KINDS}")


def roughness_ratio(base, other) -> float | None:
    """``G_d(n0)`` of ``other`` over that of ``base`` if the two bases differ in their road roughness only,
    else None (both :class:`study.design.BaseConfig` without scenarios)."""
    plain = {"road_class": None, "roughness": 1.0}
    if replace(base, **plain) != replace(other, **plain):
        return None
    ratio = other.road().roughness / base.road().roughness
    return float(ratio) if math.isfinite(ratio) and ratio > 0 else None


def scaled_outputs(values: dict[str, Any], ratio: float) -> dict[str, Any] | None:
    """Outputs of a design on a road ``ratio`` times as rough (module docstring), from ``values`` (floats or
    arrays by output name); None if an output is not known to scale (the caller then evaluates it)."""
    root = math.sqrt(ratio)
    out = {}
    for name, value in values.items():
        if name in _ROAD_FREE or name.startswith(("f_", "zeta_")):
            out[name] = value
        elif name.startswith("D_"):
            out[name] = value * ratio
        elif name.startswith(_RMS_PREFIXES):
            out[name] = value * root
        else:
            return None
    return out
