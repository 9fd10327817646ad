"""Conventional suspension: corner springs and dampers, tyres and the two anti-roll bars.

Anti-roll bar conventions (a named, explicit choice: the paper does not say which bar reproduces Appendix 3):

``"torsion_bar"``
    The standard, energy-consistent bar. Its twist is ``(e_l - e_r) / (2 t)`` with ``e`` the suspension
    deflections of the axle, so it stores ``k_ARB * twist^2 / 2`` and a pure body roll ``phi`` with the
    wheels held meets a moment ``k_ARB * phi``.
``"paper_lever"``
    The bar's wheel lever is ``t / sqrt(2)`` instead of ``t``: twist ``phi - (z_ul - z_ur) / (sqrt(2) t)``.
    A body roll with the wheels held still meets the same ``k_ARB * phi`` (the text's 4578 N m), but the
    wheels' anti-phase (roll and articulation) rate doubles. It reproduces Appendix 3's ACS frequencies to
    within 1.5 %; no physical reason for it is known.

In both, ``twist = phi - (z_ul - z_ur) / (2 * lever * t)`` with ``lever`` the factor returned by
:func:`arb_lever_factor`.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from .constants import N_DOF
from .vehicle import Vehicle, corner_deflection_matrix, wheel_selector

__all__ = ["ARB_CONVENTIONS", "ArbConvention", "arb_lever_factor", "conventional_matrices", "tyre_input_matrix"]

ArbConvention = Literal["torsion_bar", "paper_lever"]
ARB_CONVENTIONS: tuple[str, ...] = ("torsion_bar", "paper_lever")


def arb_lever_factor(convention: str) -> float:
    """Ratio of the bar's wheel lever to the half-track for ``convention`` (1 or 1/sqrt(2))."""
    if convention == "torsion_bar":
        return 1.0
    if convention == "paper_lever":
        return 1.0 / np.sqrt(2.0)
    raise ValueError(f"unknown anti-roll bar convention {convention!r}; expected one of {ARB_CONVENTIONS}")


def arb_twist_vectors(vehicle: Vehicle, convention: str) -> np.ndarray:
    """Bar twist per unit generalised displacement, rad, shape (2, 7): rows front bar, rear bar."""
    lever = arb_lever_factor(convention)
    twist = np.zeros((2, N_DOF))
    twist[:, 2] = 1.0
    for row, (left, right), half_track in ((0, (3, 4), vehicle.half_track_front), (1, (5, 6), vehicle.half_track_rear)):
        twist[row, left] = -1.0 / (2.0 * lever * half_track)
        twist[row, right] = 1.0 / (2.0 * lever * half_track)
    return twist


def conventional_matrices(
    vehicle: Vehicle, *, anti_roll_bars: bool = True, arb_convention: str = "paper_lever"
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mass, damping and stiffness matrices of the conventional suspension.

    Parameters
    ----------
    vehicle : Vehicle
    anti_roll_bars : bool
        Include the front and rear bars (the ACS); the APR-IHPS removes them.
    arb_convention : {"torsion_bar", "paper_lever"}
        How a bar's twist follows the axle's deflections (module docstring).

    Returns
    -------
    M, C, K : numpy.ndarray, each shape (7, 7)
        kg / kg m^2, N s/m (and moment/rotation equivalents), N/m (and equivalents). ``K`` includes the
        tyres with the road held at rest.
    """
    e = corner_deflection_matrix(vehicle)
    w = wheel_selector()
    ks = vehicle.per_corner(vehicle.spring_rate_front, vehicle.spring_rate_rear)
    cs = vehicle.per_corner(vehicle.damping_front, vehicle.damping_rear)
    kt = np.full(4, vehicle.tyre_rate)
    K = e.T @ (ks[:, None] * e) + w.T @ (kt[:, None] * w)
    C = e.T @ (cs[:, None] * e)
    if anti_roll_bars:
        twist = arb_twist_vectors(vehicle, arb_convention)
        k_arb = np.array([vehicle.arb_rate_front, vehicle.arb_rate_rear])
        K = K + twist.T @ (k_arb[:, None] * twist)
    return vehicle.mass_matrix(), C, K


def tyre_input_matrix(vehicle: Vehicle) -> np.ndarray:
    """Road-input force matrix ``B_w`` with ``F_w = B_w z_g``, N/m, shape (7, 4) (eq. 1, corrected)."""
    return wheel_selector().T * vehicle.tyre_rate
