"""The paper's three configurations and every number it prints, for the reproduction.

Configurations (Tan et al. 2019):

``acs``
                        conventional suspension with both anti-roll bars (Appendix 2)
``apr_ihps_original``
                        PR-IHPS with Appendix 2's hydraulic data
``apr_ihps_optimized``
                        PR-IHPS with Table 1's optimised set (D_B = 30.6 mm, Pbar = 1.5 MPa, P_p = 1.12 MPa,
                        V_p = 7.8e-4 m^3, Z_A = 3.5e8, Z_H = 4.7e8, Z_R = 3.8e8)

Appendix 2's ``D_B = 0.04 m`` can be read two ways: as the rod diameter literally
(``"appendix2_rod"``: eta_f = 0.36, eta_r = mu = 2.78) or as the study's adopted ratios 0.625 / 1.6 / 1.6,
i.e. Table 1's 30.6 mm rod (``"adopted_ratios"``, the default: the text says the study adopts them).
"""

from __future__ import annotations

from dataclasses import dataclass

from .hydraulics import PRIHPS, Accumulator, paper_cylinders
from .system import LinearModel, conventional_model, interconnected_model
from .vehicle import Vehicle

__all__ = [
    "CONFIGURATIONS",
    "ORIGINAL_READINGS",
    "PAPER_VALUES",
    "PaperValue",
    "configuration",
    "optimized_prihps",
    "original_prihps",
]

CONFIGURATIONS = ("acs", "apr_ihps_original", "apr_ihps_optimized")
ORIGINAL_READINGS = {"adopted_ratios": 0.0306, "appendix2_rod": 0.04}


def original_prihps(reading: str = "adopted_ratios") -> PRIHPS:
    """Appendix 2's PR-IHPS under one reading of its ``D_B`` (module docstring)."""
    if reading not in ORIGINAL_READINGS:
        raise ValueError(
            f"unknown reading {reading!r} of Appendix 2's D_B; expected one of {sorted(ORIGINAL_READINGS)}"
        )
    front, rear = paper_cylinders(rod_diameter=ORIGINAL_READINGS[reading])
    return PRIHPS(
        head_valve=7e8,
        rod_valve=7e8,
        accumulator_valve=3e8,
        front=front,
        rear=rear,
        accumulator=Accumulator(precharge_pressure=0.5e6, precharge_volume=6.3e-4, mean_pressure=1.8e6),
    )


def optimized_prihps() -> PRIHPS:
    """Table 1's optimised PR-IHPS."""
    front, rear = paper_cylinders(rod_diameter=0.0306)
    return PRIHPS(
        head_valve=4.7e8,
        rod_valve=3.8e8,
        accumulator_valve=3.5e8,
        front=front,
        rear=rear,
        accumulator=Accumulator(precharge_pressure=1.12e6, precharge_volume=7.8e-4, mean_pressure=1.5e6),
    )


def configuration(
    name: str,
    *,
    vehicle: Vehicle | None = None,
    arb_convention: str = "paper_lever",
    original_reading: str = "adopted_ratios",
    ride_index: float | None = None,
) -> LinearModel:
    """The linear model of one of :data:`CONFIGURATIONS`.

    Parameters
    ----------
    name : str, one of :data:`CONFIGURATIONS`
    vehicle : Vehicle, optional; Appendix 2's by default
    arb_convention : str; the ACS bars' convention (``model.suspension.ARB_CONVENTIONS``)
    original_reading : str; the reading of Appendix 2's ``D_B`` (:data:`ORIGINAL_READINGS`)
    ride_index : float, optional; the accumulators' ride polytropic index (``Accumulator.ride_index``, 1),
        which the paper does not state; the accumulator's default when omitted
    """
    vehicle = vehicle or Vehicle()
    if name == "acs":
        return conventional_model(vehicle, arb_convention=arb_convention)
    if name in ("apr_ihps_original", "apr_ihps_optimized"):
        prihps = original_prihps(original_reading) if name == "apr_ihps_original" else optimized_prihps()
        if ride_index is not None:
            prihps = prihps.replace(accumulator=prihps.accumulator.replace(ride_index=ride_index))
        return interconnected_model(vehicle, prihps)
    raise ValueError(f"unknown configuration {name!r}; expected one of {CONFIGURATIONS}")


@dataclass(frozen=True)
class PaperValue:
    """One number printed in the paper.

    ``quantity`` names what our model computes for it (see ``study.reproduce``); ``value`` may be complex
    (mode-shape entries).
    """

    quantity: str
    configuration: str
    value: complex | float
    unit: str
    source: str


def _appendix3() -> list[PaperValue]:
    labels = ("body_bounce", "body_roll", "body_pitch", "wheel_pitch", "wheel_bounce", "wheel_roll", "articulation")
    freq = (1.527, 1.546, 1.897, 15.576, 16.514, 17.349, 18.936)
    zeta = (0.084, 0.047, 0.086, 0.272, 0.243, 0.241, 0.208)
    rows = [PaperValue(f"f_{m}", "acs", f, "Hz", "Appendix 3") for m, f in zip(labels, freq, strict=True)]
    rows += [PaperValue(f"zeta_{m}", "acs", z, "1", "Appendix 3") for m, z in zip(labels, zeta, strict=True)]
    # printed non-trivial mode-shape entries (normalised so the dominant entry is 1)
    shapes = {
        "body_bounce": {
            "theta": 0.332 - 0.018j,
            "z_fl": 0.097 + 0.022j,
            "z_fr": 0.094 + 0.022j,
            "z_rl": 0.337 + 0.053j,
            "z_rr": 0.337 + 0.053j,
        },
        "body_roll": {"z_fl": 0.224 + 0.014j, "z_fr": -0.224 - 0.014j, "z_rl": 0.207 + 0.019j, "z_rr": -0.207 - 0.019j},
        "body_pitch": {
            "z_s": -0.615 - 0.041j,
            "z_fl": -0.582 - 0.090j,
            "z_fr": -0.582 - 0.090j,
            "z_rl": 0.163 + 0.044j,
            "z_rr": 0.163 + 0.044j,
        },
        "wheel_pitch": {
            "z_s": -0.010 - 0.012j,
            "theta": -0.007 - 0.008j,
            "z_fl": -0.011 + 0.010j,
            "z_fr": -0.011 + 0.010j,
        },
        "wheel_bounce": {
            "z_s": -0.009 - 0.009j,
            "theta": 0.008 + 0.009j,
            "z_rl": 0.011 - 0.009j,
            "z_rr": 0.011 - 0.009j,
        },
        "wheel_roll": {"phi": -0.014 - 0.011j, "z_fl": 0.006 - 0.029j, "z_fr": -0.006 + 0.029j},
        "articulation": {"phi": 0.012 + 0.008j, "z_rl": 0.009 - 0.024j, "z_rr": -0.009 + 0.024j},
    }
    for mode, entries in shapes.items():
        for dof, value in entries.items():
            rows.append(PaperValue(f"shape_{mode}_{dof}", "acs", value, "1", "Appendix 3"))
    return rows


def _table2() -> list[PaperValue]:
    # Table 2's header is shuffled; the values are in this order (the text's ACS values 12.77 J and 2.82 J confirm it)
    names = (
        "R_I",
        "sigma_PAD",
        "D_pitch",
        "sigma_RAD",
        "D_roll",
        "gamma_SWS_front",
        "gamma_SWS_rear",
        "gamma_TDF_front",
        "gamma_TDF_rear",
    )
    units = ("m/s^2", "rad", "J", "rad", "J", "1", "1", "1", "1")
    acs = (1.085, 0.014, 12.771, 0.007, 2.816, 0.331, 0.218, 0.378, 0.265)
    original = (1.181, 0.011, 12.196, 0.004, 1.648, 0.187, 0.114, 0.414, 0.288)
    rows = [PaperValue(n, "acs", v, u, "Table 2") for n, v, u in zip(names, acs, units, strict=True)]
    rows += [
        PaperValue(n, "apr_ihps_original", v, u, "Table 2") for n, v, u in zip(names, original, units, strict=True)
    ]
    return rows


def _text() -> list[PaperValue]:
    return [
        PaperValue("R_I", "acs", 1.0849, "m/s^2", "text, Fig. 12(a)"),
        PaperValue("D_bounce", "acs", 10.95, "J", "text, Fig. 12(b)"),
        PaperValue("D_pitch", "acs", 12.77, "J", "text, Fig. 12(c)"),
        PaperValue("D_roll", "acs", 2.82, "J", "text, Fig. 12(d)"),
        PaperValue("gamma_SWS_front", "acs", 0.3306, "1", "text, Fig. 13(a)"),
        PaperValue("gamma_SWS_rear", "acs", 0.2179, "1", "text, Fig. 13(b)"),
        PaperValue("gamma_TDF_front", "acs", 0.3784, "1", "text, Fig. 13(c)"),
        PaperValue("gamma_TDF_rear", "acs", 0.2649, "1", "text, Fig. 13(d)"),
        PaperValue("arb_moment_at_limit", "acs", 4578.0, "N m", "text, Fig. 9 (at 0.0436 rad)"),
        PaperValue("capacity_upper_bound", "apr_ihps_original", 6.19e-10, "m^3/Pa", "text, Fig. 9"),
        PaperValue("capacity_lower_bound", "apr_ihps_original", 3e-10, "m^3/Pa", "text, Fig. 10(b)"),
        PaperValue("kappa_D_bounce", "apr_ihps_original", 0.20, "1", "text, Fig. 10(a): 'nearly 20 %'"),
        PaperValue("kappa_D_roll", "apr_ihps_original", 0.40, "1", "text, Fig. 10(c): 'nearly 40 %'"),
        PaperValue("zero_bounce_mu", "design", 0.6, "1", "text, Fig. 7 (eta_r = 0.6)"),
        PaperValue("zero_bounce_eta_f", "design", 1.66, "1", "text, Fig. 7 (eta_r = 0.6)"),
        PaperValue("eta_f", "apr_ihps_optimized", 0.625, "1", "text and Table 1"),
        PaperValue("eta_r", "apr_ihps_optimized", 1.6, "1", "text"),
        PaperValue("mu", "apr_ihps_optimized", 1.6, "1", "text"),
    ]


PAPER_VALUES: tuple[PaperValue, ...] = tuple(_appendix3() + _table2() + _text())
"""Every number the paper prints that the model can compute."""
