"""Uncertain operating parameters (``[[uncertain]]``): what a design meets away from its nominal conditions.

Each entry names a parameter, a distribution and physical bounds; :func:`sample` draws a Latin-hypercube sample
of all of them (``scipy.stats.qmc``, mapped through each distribution's quantile function), and
:func:`operating_point` turns one sample point into what it changes: overrides of the vehicle's fields and the
ratio by which the accumulators' gas pressures scale.

The parameters and their physics:

* ``gas_temperature`` (K): the accumulators are charged at :data:`CHARGE_TEMPERATURE` (20 C). A charge of fixed
  gas mass in the fixed pre-charge volume ``V_p`` is an ideal gas at constant volume, so its pre-charge pressure
  scales with the absolute temperature: ``P_p(T) = P_p T / T_charge``. The circuit is closed and passive (no
  pump; the coil springs carry the static load), and its fluid is taken as incompressible and of fixed volume
  (its thermal expansion is neglected), so the gas in the working circuit keeps the volume it had when charged:
  ``Vbar = P_p V_p / Pbar`` stays, and the mean pressure scales like the pre-charge, ``Pbar(T) = Pbar T /
  T_charge``. The capacity ``C_a = P_p V_p / Pbar^2 = Vbar / Pbar`` then scales by ``T_charge / T``: a cold
  accumulator is softer (less roll and pitch stiffness), a hot one stiffer; the pressures' ratio, and with it
  how far the gas can give before a diaphragm bottoms out, stays
  (:meth:`model.Accumulator.at_gas_temperature`; a sample point sets the base's ``gas_temperature``).
  A conventional suspension (ACS) has no gas: the temperature changes nothing there.
* ``payload_mass`` (kg) at ``payload_position`` (m ahead of the body's CG, on the centre line; 0 when not
  declared): a point mass added to the body. The sprung mass grows by it, the CG moves by
  ``d = m x / (M + m)`` towards it (``cg_to_front_axle`` shrinks by ``d``, ``cg_to_rear_axle`` grows), and the
  pitch inertia about the new CG is ``I + M d^2 + m (x - d)^2`` (parallel axes). On the centre line and at the
  CG's height it adds nothing to the roll inertia.
* any field of :class:`model.Vehicle` by its name (``tyre_rate`` in N/m: the tyre pressure's effect), set to
  the sampled value.

Distributions: ``uniform`` on ``[low, high]``; ``normal`` with ``mean`` and ``sd``, which must lie within
``[low, high]`` with negligible mass outside (more than 4 sd away), the physical bounds; ``truncnormal``: the
normal with ``mean`` and ``sd`` truncated to ``[low, high]``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np

from model import Vehicle
from model.hydraulics import CHARGE_TEMPERATURE  # K: the accumulators' pressures are stated at 20 C

__all__ = [
    "CHARGE_TEMPERATURE",
    "DISTRIBUTIONS",
    "SPECIAL",
    "Uncertain",
    "distribution",
    "gas_temperature",
    "operating_point",
    "sample",
    "vehicle_units",
]


DISTRIBUTIONS = ("uniform", "normal", "truncnormal")
SPECIAL = {"gas_temperature": "K", "payload_mass": "kg", "payload_position": "m"}  # name -> unit


def vehicle_units() -> dict[str, str]:
    """The fields of :class:`model.Vehicle` that ``[[uncertain]]`` may name, with their units."""
    return {f.name: f.metadata.get("unit", "") for f in fields(Vehicle)}


@dataclass(frozen=True)
class Uncertain:
    """One ``[[uncertain]]`` entry.

    Attributes
    ----------
    name : str; ``gas_temperature``, ``payload_mass``, ``payload_position`` or a field of :class:`model.Vehicle`
    distribution : str; one of :data:`DISTRIBUTIONS`
    low, high : float; the physical bounds, in the parameter's unit (uniform: its range)
    mean, sd : float; normal and truncnormal (NaN for uniform)
    unit : str
    """

    name: str
    distribution: str
    low: float
    high: float
    mean: float = float("nan")
    sd: float = float("nan")
    unit: str = ""


def distribution(u: Uncertain):
    """The frozen ``scipy.stats`` distribution of an entry."""
    from scipy import stats

    if u.distribution == "uniform":
        return stats.uniform(loc=u.low, scale=u.high - u.low)
    if u.distribution == "normal":
        return stats.norm(loc=u.mean, scale=u.sd)
    return stats.truncnorm((u.low - u.mean) / u.sd, (u.high - u.mean) / u.sd, loc=u.mean, scale=u.sd)


def sample(entries: Sequence[Uncertain], n: int, seed: int) -> np.ndarray:
    """A Latin-hypercube sample of the entries, shape (n, len(entries)), each column in its unit; a normal's
    values are clipped to its physical bounds (beyond 4 sd: see the module docstring)."""
    from scipy.stats import qmc

    u = qmc.LatinHypercube(d=len(entries), seed=seed).random(n)
    columns = [np.clip(distribution(e).ppf(u[:, k]), e.low, e.high) for k, e in enumerate(entries)]
    return np.column_stack(columns) if columns else np.empty((n, 0))


def gas_temperature(entries: Sequence[Uncertain], point: np.ndarray, nominal: float) -> float:
    """The accumulators' gas temperature at one sample point, K (``nominal``, the base's, without a
    ``gas_temperature`` entry); :attr:`study.campaign.design.BaseConfig.gas_temperature` carries it."""
    for e, value in zip(entries, point, strict=True):
        if e.name == "gas_temperature":
            return float(value)
    return nominal


def operating_point(vehicle: Vehicle, entries: Sequence[Uncertain], point: np.ndarray) -> dict[str, float]:
    """The overrides of ``vehicle``'s fields at one sample point (module docstring), by field name.

    Parameters
    ----------
    vehicle : model.Vehicle; the nominal vehicle (the campaign's base)
    entries : sequence of Uncertain
    point : numpy.ndarray, shape (len(entries),); the sampled values, in the entries' units

    Returns
    -------
    dict of str to float
    """
    values = {e.name: float(v) for e, v in zip(entries, point, strict=True)}
    out = {k: v for k, v in values.items() if k not in SPECIAL}
    mass = values.get("payload_mass", 0.0)
    if mass:
        x = values.get("payload_position", 0.0)
        m0 = out.get("sprung_mass", vehicle.sprung_mass)
        d = mass * x / (m0 + mass)
        out["sprung_mass"] = m0 + mass
        out["cg_to_front_axle"] = out.get("cg_to_front_axle", vehicle.cg_to_front_axle) - d
        out["cg_to_rear_axle"] = out.get("cg_to_rear_axle", vehicle.cg_to_rear_axle) + d
        out["pitch_inertia"] = out.get("pitch_inertia", vehicle.pitch_inertia) + m0 * d**2 + mass * (x - d) ** 2
    return out
