"""The 7-DOF ambulance: body and wheel parameters and the corner kinematics.

Sign conventions (implied by eq. 10 and the mode shapes of Appendix 3): the body corner displacement is
``z_s - a*theta`` at the front and ``z_s + b*theta`` at the rear, ``+t*phi`` on the left and ``-t*phi`` on
the right. The suspension deflection ``e`` of a corner is body corner minus wheel displacement (positive in
extension).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .constants import N_DOF, STANDARD_GRAVITY
from .parameters import ParameterError, ParameterSet, quantity

__all__ = ["Vehicle", "corner_deflection_matrix", "static_suspension_deflection", "static_tyre_load"]


@dataclass(frozen=True)
class Vehicle(ParameterSet):
    """Body, wheel, spring, damper and tyre data of the ambulance (defaults: Appendix 2 of the paper).

    The anti-roll bar rates are torsional, N m/rad (Appendix 2 prints N/rad; the text's 4578 N m at
    0.0436 rad equals ``(k_arb_front + k_arb_rear) * 0.0436``). ``cg_height`` and ``roll_arm`` are not in
    the paper; they only enter the static handling (roll under lateral acceleration) and the transient
    manoeuvres.
    """

    sprung_mass: float = quantity(3.5e3, "kg", "sprung (body) mass m_s")
    pitch_inertia: float = quantity(6.5e3, "kg m^2", "body pitch inertia about its CG, I_theta")
    roll_inertia: float = quantity(1.9e3, "kg m^2", "body roll inertia about its CG, I_phi")
    unsprung_mass_front: float = quantity(45.0, "kg", "each front unsprung mass m_tfl = m_tfr")
    unsprung_mass_rear: float = quantity(50.0, "kg", "each rear unsprung mass m_trl = m_trr")
    spring_rate_front: float = quantity(1.17e5, "N/m", "each front suspension spring rate k_sf")
    spring_rate_rear: float = quantity(1.17e5, "N/m", "each rear suspension spring rate k_sr")
    damping_front: float = quantity(
        2.2e3, "N s/m", "each front suspension damping coefficient c_sf", low_inclusive=True
    )
    damping_rear: float = quantity(2.6e3, "N s/m", "each rear suspension damping coefficient c_sr", low_inclusive=True)
    tyre_rate: float = quantity(3.7e5, "N/m", "vertical stiffness of each tyre k_t")
    arb_rate_front: float = quantity(6.0e4, "N m/rad", "front anti-roll bar torsional rate k_ARBf", low_inclusive=True)
    arb_rate_rear: float = quantity(4.5e4, "N m/rad", "rear anti-roll bar torsional rate k_ARBr", low_inclusive=True)
    cg_to_front_axle: float = quantity(1.78, "m", "longitudinal distance a from the body CG to the front axle")
    cg_to_rear_axle: float = quantity(1.32, "m", "longitudinal distance b from the body CG to the rear axle")
    half_track_front: float = quantity(0.64, "m", "lateral distance t_f from the CG to each front wheel station")
    half_track_rear: float = quantity(0.64, "m", "lateral distance t_r from the CG to each rear wheel station")
    cg_height: float = quantity(
        1.05, "m", "body CG height above ground (assumed: van-based ambulance, not in the paper)", high=5.0
    )
    roll_arm: float = quantity(
        0.60, "m", "height of the body CG above the roll axis (assumed, not in the paper)", low_inclusive=True, high=5.0
    )

    def _check(self) -> None:
        if self.roll_arm > self.cg_height:
            raise ParameterError(
                f"Vehicle.roll_arm = {self.roll_arm:g} m is not allowed; it must not exceed "
                f"cg_height = {self.cg_height:g} m (the roll axis cannot lie below the ground)"
            )

    @property
    def wheelbase(self) -> float:
        """Wheelbase ``a + b``, m."""
        return self.cg_to_front_axle + self.cg_to_rear_axle

    def mass_matrix(self) -> np.ndarray:
        """Diagonal 7x7 mass matrix, kg and kg m^2, in :data:`~model.constants.DOF_NAMES` order."""
        mf, mr = self.unsprung_mass_front, self.unsprung_mass_rear
        return np.diag([self.sprung_mass, self.pitch_inertia, self.roll_inertia, mf, mf, mr, mr])

    def per_corner(self, front: float, rear: float) -> np.ndarray:
        """Broadcast a front and a rear value to the four corners ``(fl, fr, rl, rr)``."""
        return np.array([front, front, rear, rear], dtype=float)


def corner_deflection_matrix(vehicle: Vehicle) -> np.ndarray:
    """Map generalised displacements to the four suspension deflections.

    Returns
    -------
    numpy.ndarray, shape (4, 7)
        Row ``i`` gives the deflection (body corner minus wheel, m, positive in extension) of corner
        ``i`` in ``(fl, fr, rl, rr)`` order for a unit value of each coordinate.
    """
    a, b = vehicle.cg_to_front_axle, vehicle.cg_to_rear_axle
    tf, tr = vehicle.half_track_front, vehicle.half_track_rear
    body = np.array([[1.0, -a, tf], [1.0, -a, -tf], [1.0, b, tr], [1.0, b, -tr]])
    return np.hstack([body, -np.eye(4)])


def wheel_selector() -> np.ndarray:
    """Shape (4, 7): picks the four wheel displacements out of the coordinates."""
    out = np.zeros((4, N_DOF))
    out[:, 3:] = np.eye(4)
    return out


def static_tyre_load(vehicle: Vehicle) -> np.ndarray:
    """Static tyre load per corner ``F_0`` (sprung share plus unsprung weight), N, shape (4,)."""
    g = STANDARD_GRAVITY
    l = vehicle.wheelbase
    sprung_front = vehicle.sprung_mass * g * vehicle.cg_to_rear_axle / l / 2.0
    sprung_rear = vehicle.sprung_mass * g * vehicle.cg_to_front_axle / l / 2.0
    return vehicle.per_corner(
        sprung_front + vehicle.unsprung_mass_front * g, sprung_rear + vehicle.unsprung_mass_rear * g
    )


def static_suspension_deflection(vehicle: Vehicle) -> np.ndarray:
    """Static suspension deflection per corner ``D_0`` (sprung share over spring rate), m, shape (4,)."""
    g = STANDARD_GRAVITY
    l = vehicle.wheelbase
    load_front = vehicle.sprung_mass * g * vehicle.cg_to_rear_axle / l / 2.0
    load_rear = vehicle.sprung_mass * g * vehicle.cg_to_front_axle / l / 2.0
    return vehicle.per_corner(load_front / vehicle.spring_rate_front, load_rear / vehicle.spring_rate_rear)
