"""Scenario sets: operating points of one design (road, speed, coherence, comfort point, load, lateral
acceleration) and the aggregates over them (ISO 2631-1 exposure, time-share mean, worst case).

A campaign's ``[[scenarios]]`` each name a ``share`` of the mission time and overrides of ``[base]``
(:data:`OVERRIDES`). Every output of every scenario is a column ``<scenario>.<output>``; the ``[base]`` itself
stays evaluated under its plain names (the nominal operating point the report's pages show). Aggregates are
columns ``<kind>(<output>)`` (over every scenario) or ``<kind>(<output> over <a>+<b>)`` (over the scenarios a
campaign's ``scenarios = [...]`` names, e.g. the patient's exposure over the runs that carry one):

- ``exposure``: the ISO 2631-1 combined exposure (:func:`exposure_rule`), with ``w_i = t_i / sum t``: for the
  frequency-weighted RMS accelerations (``R_I``, ``a_w_<channel>``) the energy-equivalent RMS
  ``sqrt(sum_i w_i a_i^2)``; for a manoeuvre's vibration dose values (``<manoeuvre>.<channel>_vdv``) the
  fourth-power sum ``(sum_i w_i VDV_i^4)^(1/4)`` (ISO 2631-1's fourth-power vibration dose method: the VDVs
  of the periods or events that make up an exposure combine by their fourth powers). The shares enter a VDV as
  relative numbers of events: an event that recurs at a steady rate during a scenario occurs ``n_i = N w_i``
  times in ``N`` events, so the mission's dose ``(sum_i n_i VDV_i^4)^(1/4)`` is ``N^(1/4)`` times this
  per-event value (a constant factor: the same ranking and Pareto front; a constraint on it is a bound on one
  representative event);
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
import re
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

__all__ = [
    "AGGREGATES",
    "OVERRIDES",
    "Scenario",
    "aggregate_column",
    "aggregate_values",
    "aggregated_output",
    "exposure_allowed",
    "exposure_rule",
    "roughness_ratio",
    "scaled_outputs",
    "with_speed",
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
    "gas_temperature",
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
        """``base`` (a :class:`study.campaign.design.BaseConfig` without scenarios) with this scenario's overrides;
        ``vehicle`` overrides are merged over the base's, a road class replaces a base roughness and a
        roughness a base road class (its ``speed_kmh`` also drives a bump without a speed of its own:
        :meth:`study.campaign.design.BaseConfig.manoeuvre_objects`)."""
        changes = dict(self.overrides)
        if "vehicle" in changes:
            changes["vehicle"] = dict(base.vehicle) | dict(changes["vehicle"])
        if "road_class" in changes and "roughness" not in changes:
            changes["roughness"] = None
        if "roughness" in changes and "road_class" not in changes:
            changes["road_class"] = None
        return replace(base, **changes)


def with_speed(spec: dict[str, Any], speed_kmh: float) -> dict[str, Any]:
    """A ``[[manoeuvres]]`` entry driven at an operating point's ``speed_kmh`` (``[base]``'s or a scenario's):
    a bump whose entry gives no speed of its own is crossed at it; every other entry is returned unchanged (a
    double lane change always fixes its speed: from its peak lateral acceleration on the course, or its own
    ``speed_kmh``; braking and steering have none)."""
    if spec.get("kind") == "bump" and "speed_kmh" not in spec:
        return dict(spec) | {"speed_kmh": speed_kmh}
    return spec


def aggregate_column(kind: str, index: str, subset: tuple[str, ...] = ()) -> str:
    """The column name of aggregate ``kind`` (one of :data:`COLUMN_KINDS`) of output ``index``: over every
    scenario, ``kind(index)``; over the scenarios ``subset`` only, ``kind(index over a+b)``."""
    return f"{kind}({index} over {'+'.join(subset)})" if subset else f"{kind}({index})"


def aggregated_output(column: str) -> str | None:
    """The output an aggregate column (:func:`aggregate_column`) is made of: ``max(R_I)`` and
    ``exposure(R_I over a+b)`` give ``R_I``; any other column None."""
    kinds = "|".join(COLUMN_KINDS)
    match = re.fullmatch(rf"(?:{kinds})\((.+?)(?: over [a-z0-9_+]+)?\)", column)
    return match.group(1) if match else None


def exposure_rule(index: str) -> str | None:
    """How ISO 2631-1 combines output ``index`` over the periods of an exposure: ``"rms"`` (energy-equivalent,
    the frequency-weighted RMS accelerations ``R_I`` and ``a_w_<channel>``), ``"vdv"`` (fourth-power sum, a
    manoeuvre's vibration dose values ``<manoeuvre>.<channel>_vdv``), or None (no exposure defined)."""
    if index == "R_I" or index.startswith("a_w_"):
        return "rms"
    if "." in index and index.endswith("_vdv"):
        return "vdv"
    return None


def exposure_allowed(index: str) -> bool:
    """Whether an ISO 2631-1 combined exposure applies to ``index`` (:func:`exposure_rule`)."""
    return exposure_rule(index) is not None


def _fourth_power_sum(values: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``(sum_i w_i v_i^4)^(1/4)`` per row, scaled by the row's largest value (no overflow, and one scenario of
    weight 1 gives its value bit for bit)."""
    top = np.max(values, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        total = top * (((values / top[:, None]) ** 4) @ w) ** 0.25
    return np.where(top == 0.0, 0.0, total)


def aggregate_values(kind: str, values: np.ndarray, shares: np.ndarray, index: str = "R_I") -> np.ndarray:
    """Aggregate ``kind`` over scenarios.

    Parameters
    ----------
    kind : one of :data:`COLUMN_KINDS`
    values : numpy.ndarray, shape (n, n_scenarios); one output of n designs in each scenario
    shares : numpy.ndarray, shape (n_scenarios,); time shares (>= 0, positive sum)
    index : str; the output's name, which decides how ``"exposure"`` combines it (:func:`exposure_rule`)

    Returns
    -------
    numpy.ndarray, shape (n,); NaN where a scenario's value is NaN
    """
    values = np.asarray(values, dtype=float)
    w = np.asarray(shares, dtype=float) / float(np.sum(shares))
    if kind == "exposure":
        rule = exposure_rule(index)
        if rule == "vdv":
            return _fourth_power_sum(values, w)
        if rule is None:
            raise ValueError(f"output {index!r} has no ISO 2631-1 exposure; see exposure_rule")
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
    else None (both :class:`study.campaign.design.BaseConfig` without scenarios)."""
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
        if name in _ROAD_FREE or name.startswith(("f_", "zeta_")) or "." in name:  # "." : a manoeuvre's, road-free
            out[name] = value
        elif name == "D_sum_ratio":  # energies over an energy: the same on any roughness
            out[name] = value
        elif name.startswith("D_"):
            out[name] = value * ratio
        elif name.startswith(_RMS_PREFIXES):
            out[name] = value * root
        else:
            return None
    return out
