"""``python -m study reproduce``: the paper's three configurations against every number it prints.

Writes ``modes.csv``, ``indexes.csv`` and ``comparison.csv`` (paper value, our value, ratio, conventions)
and prints the comparison. Nothing here is tuned to a printed number; where a value does not reproduce, the
documentation's reproduction page (docs/reproduction.md) lists the hypotheses tested.

The one hard check: the ACS natural frequencies with the ``paper_lever`` bar convention must lie within 2 %
of Appendix 3; otherwise the command exits with status 1.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from scipy.optimize import brentq, minimize

from model import Evaluator, ParameterError, modal_decomposition
from model.constants import DOF_NAMES
from model.hydraulics import Accumulator, cylinder_from_areas, linearised_matrices
from model.paper import CONFIGURATIONS, PAPER_VALUES, configuration, original_prihps
from model.statics import capacity_for_roll_moment, suspension_roll_moment
from model.system import conventional_model, interconnected_model
from model.vehicle import Vehicle

from .common.atomic import write_csv

__all__ = ["ACS_FREQUENCY_TOLERANCE", "REPORTED_INDEXES", "comparison_table", "reproduce"]

ACS_FREQUENCY_TOLERANCE = 0.02
REPORTED_INDEXES = {
    "R_I": "m/s^2",
    "sigma_PAD": "rad",
    "sigma_RAD": "rad",
    "D_bounce": "J",
    "D_pitch": "J",
    "D_roll": "J",
    "gamma_SWS_front": "1",
    "gamma_SWS_rear": "1",
    "gamma_TDF_front": "1",
    "gamma_TDF_rear": "1",
}
LIMIT_ROLL_ANGLE = 0.0436
ACS_ROLL_MOMENT = 4578.0
MID_DESIGN_CAPACITY = 4.6e-10
RIDE_INDEXES = (Accumulator().ride_index, 1.0)
"""The accumulators' ride gas-law indexes compared: the default (adiabatic nitrogen) first, then isothermal."""


def _convention(name: str, arb: str, reading: str, ride: float | None = None) -> str:
    base = {"acs": f"arb={arb}", "apr_ihps_original": f"D_B reading={reading}"}.get(name, "Table 1")
    return base if name == "acs" or ride is None else f"{base}, ride n={ride:g}"


def mode_rows(models: dict[str, object]) -> pd.DataFrame:
    """``modes.csv``: configuration, mode, undamped frequency and damping ratio of every mode."""
    rows = []
    for name, model in models.items():
        modal = modal_decomposition(model.state_space()[0], model.mass, interconnected=model.prihps is not None)  # type: ignore[attr-defined]
        for mode in modal.modes:
            rows.append(
                {
                    "configuration": name,
                    "mode": mode.label,
                    "frequency_hz": mode.frequency_hz,
                    "damping_ratio": mode.damping_ratio,
                }
            )
    return pd.DataFrame(rows)


def _zero_bounce_ratios(vehicle: Vehicle, eta_r: float = 0.6) -> tuple[float, float]:
    """Minimise our assembled K_PR[z_s, z_s] over (mu, eta_f) at fixed eta_r (Fig. 7)."""
    base = original_prihps()
    s_rt = 1e-3

    def bounce_stiffness(p: np.ndarray) -> float:
        mu, eta_f = p
        try:
            front = cylinder_from_areas(mu * s_rt, eta_f * mu * s_rt)
            rear = cylinder_from_areas(s_rt, eta_r * s_rt)
        except ParameterError:
            return 1e9
        k = linearised_matrices(vehicle, base.replace(front=front, rear=rear))[2]
        return float(k[0, 0] * base.accumulator.ride_capacitance / s_rt**2)

    result = minimize(
        bounce_stiffness, x0=np.array([1.2, 1.2]), method="Nelder-Mead", options={"xatol": 1e-8, "fatol": 1e-14}
    )
    return float(result.x[0]), float(result.x[1])


def _with_capacity(vehicle: Vehicle, capacity: float, ride: float):
    p = original_prihps()
    acc = p.accumulator.replace(ride_index=ride).with_capacity(capacity)
    return interconnected_model(vehicle, p.replace(accumulator=acc))


def computed_values(
    vehicle: Vehicle, evaluator: Evaluator, arb: str, reading: str
) -> dict[tuple[str, str, str], float | complex]:
    """Our value of every :data:`~model.paper.PAPER_VALUES` quantity, keyed by (quantity, configuration, convention)."""
    out: dict[tuple[str, str, str], float | complex] = {}
    for conv in ("paper_lever", "torsion_bar"):
        model = conventional_model(vehicle, arb_convention=conv)
        modal = modal_decomposition(model.state_space()[0], model.mass)
        for mode in modal.modes:
            out[(f"f_{mode.label}", "acs", f"arb={conv}")] = mode.frequency_hz
            out[(f"zeta_{mode.label}", "acs", f"arb={conv}")] = mode.damping_ratio
            for dof, value in zip(DOF_NAMES, mode.shape, strict=True):
                out[(f"shape_{mode.label}_{dof}", "acs", f"arb={conv}")] = complex(value)
        for key, value in evaluator(model).indexes.items():
            out[(key, "acs", f"arb={conv}")] = value
        out[("arb_moment_at_limit", "acs", f"arb={conv}")] = suspension_roll_moment(model, LIMIT_ROLL_ANGLE)
    static = "handling n=1 (isothermal), nonlinear gas, wheels held, Appendix 2 pressures"
    out[("capacity_upper_bound", "apr_ihps_original", static)] = capacity_for_roll_moment(
        vehicle, original_prihps(reading), LIMIT_ROLL_ANGLE, ACS_ROLL_MOMENT
    )
    acs = evaluator(conventional_model(vehicle, arb_convention=arb)).indexes
    for ride in RIDE_INDEXES:
        for rd in ("adopted_ratios", "appendix2_rod"):
            model = configuration("apr_ihps_original", vehicle=vehicle, original_reading=rd, ride_index=ride)
            for key, value in evaluator(model).indexes.items():
                out[(key, "apr_ihps_original", _convention("apr_ihps_original", arb, rd, ride))] = value
        opt = configuration("apr_ihps_optimized", vehicle=vehicle, ride_index=ride)
        for key, value in opt.prihps.area_ratios.items():  # type: ignore[union-attr]
            out[(key, "apr_ihps_optimized", _convention("apr_ihps_optimized", arb, reading, ride))] = value
        for key, value in evaluator(opt).indexes.items():
            out[(key, "apr_ihps_optimized", _convention("apr_ihps_optimized", arb, reading, ride))] = value
        mesd = f"Appendix 2 valves, arb={arb}, D_B reading={reading}, ride n={ride:g}"

        def pitch_excess(log_c: float, ride: float = ride) -> float:
            return evaluator(_with_capacity(vehicle, float(np.exp(log_c)), ride)).indexes["D_pitch"] - acs["D_pitch"]

        lo, hi = np.log(3e-11), np.log(3e-9)
        crossing = (
            float(np.exp(brentq(pitch_excess, lo, hi, xtol=1e-6)))
            if pitch_excess(lo) * pitch_excess(hi) < 0
            else float("nan")
        )
        out[("capacity_lower_bound", "apr_ihps_original", mesd + ", C_a where D_pitch = ACS")] = crossing
        mid = evaluator(_with_capacity(vehicle, MID_DESIGN_CAPACITY, ride)).indexes
        for short in ("bounce", "roll"):
            out[(f"kappa_D_{short}", "apr_ihps_original", mesd + f", C_a = {MID_DESIGN_CAPACITY:g}")] = (
                acs[f"D_{short}"] - mid[f"D_{short}"]
            ) / acs[f"D_{short}"]
    mu, eta_f = _zero_bounce_ratios(vehicle)
    out[("zero_bounce_mu", "design", "min K_PR[z_s,z_s] at eta_r=0.6")] = mu
    out[("zero_bounce_eta_f", "design", "min K_PR[z_s,z_s] at eta_r=0.6")] = eta_f
    return out


def comparison_table(
    vehicle: Vehicle | None = None,
    evaluator: Evaluator | None = None,
    *,
    arb: str = "paper_lever",
    reading: str = "adopted_ratios",
) -> pd.DataFrame:
    """Every printed number next to ours: columns ``quantity, configuration, convention, paper_value,
    our_value, ratio, unit, source``. Complex mode-shape entries are compared by magnitude."""
    vehicle = vehicle or Vehicle()
    evaluator = evaluator or Evaluator(vehicle=vehicle)
    ours = computed_values(vehicle, evaluator, arb, reading)
    rows = []
    for pv in PAPER_VALUES:
        matches = [(k, v) for k, v in ours.items() if k[0] == pv.quantity and k[1] == pv.configuration]
        if not matches:
            continue
        for (_, _, conv), value in matches:
            paper_value, our_value = pv.value, value
            quantity = pv.quantity
            if isinstance(paper_value, complex) or isinstance(our_value, complex):
                paper_value, our_value, quantity = abs(paper_value), abs(our_value), f"{quantity} (magnitude)"
            ratio = our_value / paper_value if paper_value else float("nan")
            rows.append(
                {
                    "quantity": quantity,
                    "configuration": pv.configuration,
                    "convention": conv,
                    "paper_value": float(paper_value),
                    "our_value": float(our_value),
                    "ratio": float(ratio),
                    "unit": pv.unit,
                    "source": pv.source,
                }
            )
    # relative changes between configurations (Table 2), which a scale error in the road would not touch
    paper = {(p.quantity, p.configuration): p.value for p in PAPER_VALUES if p.source == "Table 2"}
    for ride in RIDE_INDEXES:
        for name in REPORTED_INDEXES:
            if (name, "acs") not in paper:
                continue
            p_change = paper[(name, "apr_ihps_original")] / paper[(name, "acs")] - 1.0
            original = ours[(name, "apr_ihps_original", _convention("apr_ihps_original", arb, reading, ride))]
            o_change = original / ours[(name, "acs", f"arb={arb}")] - 1.0
            rows.append(
                {
                    "quantity": f"change_{name}",
                    "configuration": "apr_ihps_original vs acs",
                    "convention": f"arb={arb}, D_B reading={reading}, ride n={ride:g}",
                    "paper_value": p_change,
                    "our_value": o_change,
                    "ratio": o_change / p_change if p_change else float("nan"),
                    "unit": "1",
                    "source": "Table 2",
                }
            )
    return pd.DataFrame(rows)


def reproduce(out: str | Path, *, arb: str = "paper_lever", reading: str = "adopted_ratios", echo: bool = True) -> int:
    """Write the reproduction files to ``out`` and print the comparison; returns the exit status."""
    out = Path(out)
    vehicle = Vehicle()
    evaluator = Evaluator(vehicle=vehicle)
    models = {
        name: configuration(name, vehicle=vehicle, arb_convention=arb, original_reading=reading)
        for name in CONFIGURATIONS
    }
    modes = mode_rows(models)
    index_rows = []
    for name, model in models.items():
        values = evaluator(model).indexes
        index_rows += [
            {"configuration": name, "index": k, "value": values[k], "unit": u} for k, u in REPORTED_INDEXES.items()
        ]
    indexes = pd.DataFrame(index_rows)
    comparison = comparison_table(vehicle, evaluator, arb=arb, reading=reading)
    write_csv(out / "modes.csv", modes)
    write_csv(out / "indexes.csv", indexes)
    write_csv(out / "comparison.csv", comparison)
    acs = comparison[
        (comparison.configuration == "acs")
        & comparison.quantity.str.startswith("f_")
        & (comparison.convention == "arb=paper_lever")
    ]
    worst = float(np.max(np.abs(acs.ratio - 1.0)))
    if echo:
        with pd.option_context("display.max_rows", None, "display.width", 200, "display.max_colwidth", 60):
            print(comparison.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
        print(f"\nwrote {out / 'modes.csv'}, {out / 'indexes.csv'}, {out / 'comparison.csv'}")
        print(
            f"ACS natural frequencies (arb=paper_lever) vs Appendix 3: worst error {worst:.2%} "
            f"(limit {ACS_FREQUENCY_TOLERANCE:.0%})"
        )
    return 0 if worst <= ACS_FREQUENCY_TOLERANCE else 1
