"""Assembled linear vehicle models: ``M x'' + C x' + K x = B_road z_g``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .constants import N_DOF
from .hydraulics import PRIHPS, linearised_matrices
from .suspension import ARB_CONVENTIONS, conventional_matrices, tyre_input_matrix
from .vehicle import Vehicle

__all__ = ["LinearModel", "conventional_model", "interconnected_model"]


@dataclass(frozen=True, eq=False)
class LinearModel:
    """A linear 7-DOF vehicle model.

    Attributes
    ----------
    vehicle : Vehicle
    mass, damping, stiffness : numpy.ndarray, shape (7, 7)
        Total matrices (vehicle plus any hydraulic additions), SI units per coordinate.
    road_input : numpy.ndarray, shape (7, 4)
        Generalised force per road displacement at (fl, fr, rl, rr), N/m.
    suspension : {"acs", "apr_ihps"}
    arb_convention : str or None
        Anti-roll bar convention of an ACS model.
    prihps : PRIHPS or None
        Hydraulic system of an APR-IHPS model.
    """

    vehicle: Vehicle
    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    road_input: np.ndarray
    suspension: str
    arb_convention: str | None = None
    prihps: PRIHPS | None = None

    def __post_init__(self) -> None:
        for name in ("mass", "damping", "stiffness"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (N_DOF, N_DOF):
                raise ValueError(f"LinearModel.{name} has shape {value.shape}; expected ({N_DOF}, {N_DOF})")
            if not np.all(np.isfinite(value)):
                raise ValueError(f"LinearModel.{name} has non-finite entries")
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    def state_space(self) -> tuple[np.ndarray, np.ndarray]:
        """State matrices for ``s = [x, x']``: ``A`` shape (14, 14) and ``B`` shape (14, 4) (eq. 14, corrected)."""
        n = N_DOF
        m_inv_k = np.linalg.solve(self.mass, self.stiffness)
        m_inv_c = np.linalg.solve(self.mass, self.damping)
        a = np.zeros((2 * n, 2 * n))
        a[:n, n:] = np.eye(n)
        a[n:, :n] = -m_inv_k
        a[n:, n:] = -m_inv_c
        b = np.zeros((2 * n, 4))
        b[n:] = np.linalg.solve(self.mass, self.road_input)
        return a, b


def conventional_model(vehicle: Vehicle | None = None, *, arb_convention: str = "paper_lever") -> LinearModel:
    """The ambulance with its conventional suspension and both anti-roll bars (ACS)."""
    vehicle = vehicle or Vehicle()
    if arb_convention not in ARB_CONVENTIONS:
        raise ValueError(f"unknown anti-roll bar convention {arb_convention!r}; expected one of {ARB_CONVENTIONS}")
    m, c, k = conventional_matrices(vehicle, anti_roll_bars=True, arb_convention=arb_convention)
    return LinearModel(vehicle, m, c, k, tyre_input_matrix(vehicle), "acs", arb_convention=arb_convention)


def interconnected_model(vehicle: Vehicle | None = None, prihps: PRIHPS | None = None) -> LinearModel:
    """The ambulance with the PR-IHPS replacing the anti-roll bars (APR-IHPS), linearised (eqs. 15-23)."""
    vehicle = vehicle or Vehicle()
    prihps = prihps or PRIHPS()
    m, c, k = conventional_matrices(vehicle, anti_roll_bars=False)
    m_add, c_add, k_add = linearised_matrices(vehicle, prihps)
    return LinearModel(vehicle, m + m_add, c + c_add, k + k_add, tyre_input_matrix(vehicle), "apr_ihps", prihps=prihps)
