"""Static handling: roll moments and the steady roll angle under lateral acceleration.

Everything here is quasi-static, so the accumulators follow their *handling* gas law
(:attr:`~model.hydraulics.Accumulator.handling_index`, default 1.0, isothermal), not the ride law of the
linear model. The PR-IHPS moment is nonlinear through that law: a body roll ``phi`` with the wheels held draws
``dV_c = g_c[phi] * phi`` from circuit ``c``'s accumulator, whose pressure becomes
``Pbar (Vbar / (Vbar + dV_c))^n``; the moment is ``-sum_c (P_c - Pbar) g_c[phi]``. Its slope at zero is
the linearised handling roll stiffness ``sum_c g_c[phi]^2 n / C_a``. The anti-roll bars' moment is linear,
``(k_ARBf + k_ARBr) phi``. Pipe capacitance is left out of the gas-law models (pipes default to none).

Steady cornering (positive lateral acceleration = left turn, the body rolls left side up, ``phi > 0``): the
body meets the moment ``m_s a_y h_r`` about the roll axis (``h_r`` = :attr:`Vehicle.roll_arm`) and the
gravity moments ``m_s g h_r phi`` and ``m_s g h_cg theta`` (:func:`body_loads`); the rest of the overturning
moment, ``m_s a_y (h_cg - h_r)``, goes to the tyres through the links (shared by axle in proportion to the
static load) and deflects only the tyres. The 7-DOF static equilibrium is solved with the nonlinear
accumulators (``scipy.optimize.root``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, root

from .constants import N_DOF, STANDARD_GRAVITY
from .errors import AccumulatorBottomedOut, GasFullyCompressed, NoEquilibrium
from .hydraulics import PRIHPS, circuit_volume_vectors, linearised_matrices
from .system import LinearModel
from .vehicle import Vehicle

__all__ = [
    "SteadyRoll",
    "arb_roll_moment",
    "body_loads",
    "capacity_for_roll_moment",
    "gas_spring_force",
    "gas_spring_split",
    "handling_stiffness",
    "prihps_roll_moment",
    "steady_roll",
    "suspension_roll_moment",
]


def arb_roll_moment(vehicle: Vehicle, roll_angle: np.ndarray) -> np.ndarray:
    """Restoring moment of both anti-roll bars for a body roll with the wheels held, N m.

    Parameters
    ----------
    roll_angle : array_like, rad
    """
    return (vehicle.arb_rate_front + vehicle.arb_rate_rear) * np.asarray(roll_angle, dtype=float)


def prihps_roll_moment(vehicle: Vehicle, prihps: PRIHPS, roll_angle: np.ndarray, *, linear: bool = False) -> np.ndarray:
    """Restoring moment of the PR-IHPS for a body roll with the wheels held, N m.

    Parameters
    ----------
    roll_angle : array_like, rad
    linear : bool
        Use the linearised stiffness instead of the gas law.
    """
    phi = np.asarray(roll_angle, dtype=float)
    g_phi = circuit_volume_vectors(vehicle, prihps)[:, 2]  # m^3/rad, per circuit
    acc = prihps.accumulator
    if linear:
        return np.sum(g_phi**2) / acc.handling_capacitance * phi
    drawn = phi[..., None] * g_phi  # (..., 4)
    return -np.sum((acc.gas_pressure(drawn, acc.handling_index) - acc.mean_pressure) * g_phi, axis=-1)


def capacity_for_roll_moment(vehicle: Vehicle, prihps: PRIHPS, roll_angle: float, moment: float) -> float:
    """Accumulator capacity ``C_a`` at which the nonlinear PR-IHPS moment at ``roll_angle`` (rad) equals
    ``moment`` (N m), keeping the pressures and the gas-law indexes; m^3/Pa."""

    def excess(log_c: float) -> float:
        p = prihps.replace(accumulator=prihps.accumulator.with_capacity(float(np.exp(log_c))))
        return float(prihps_roll_moment(vehicle, p, roll_angle)) - moment  # type: ignore[arg-type]

    high = np.log(1e-7)
    if not excess(high) < 0:
        raise NoEquilibrium(f"even C_a = 1e-7 m^3/Pa gives more than {moment:g} N m at {roll_angle:g} rad")
    # a small accumulator bottoms out (NaN) before it reaches the angle; walk up to the first that does not
    low = np.log(1e-13)
    while not excess(low) > 0:
        low += 0.25
        if low >= high:
            raise NoEquilibrium(
                f"no accumulator capacity gives {moment:g} N m at {roll_angle:g} rad without bottoming out"
            )
    return float(np.exp(brentq(excess, low, high, xtol=1e-9)))


def body_loads(vehicle: Vehicle, deceleration: np.ndarray, lateral: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Generalised loads of braking and cornering, and the gravity stiffness they come with.

    Braking at ``a_x`` (m/s^2, positive decelerating) pitches the body with ``m_s a_x h_cg`` (no anti-dive
    geometry); cornering at ``a_y`` (m/s^2, positive left turn) rolls it with ``m_s a_y h_r`` about the roll
    axis and sends ``m_s a_y (h_cg - h_r)`` to the tyres through the links, shared by axle in proportion to the
    static load. Gravity adds ``m_s g h_cg theta`` and ``m_s g h_r phi``.

    Parameters
    ----------
    deceleration, lateral : array_like, shape (n,) or scalars, m/s^2

    Returns
    -------
    load : numpy.ndarray, shape (n, 7) (or (7,) for scalars); N and N m
    gravity : numpy.ndarray, shape (7, 7); to be added to the stiffness (negative entries)
    """
    a_x, a_y = np.broadcast_arrays(np.asarray(deceleration, dtype=float), np.asarray(lateral, dtype=float))
    m_s, h_r, h_cg = vehicle.sprung_mass, vehicle.roll_arm, vehicle.cg_height
    load = np.zeros((*a_x.shape, N_DOF))
    load[..., 1] = m_s * a_x * h_cg
    load[..., 2] = m_s * a_y * h_r
    transfer = m_s * a_y * (h_cg - h_r)
    l = vehicle.wheelbase
    for (left, right), share, half_track in (
        ((3, 4), vehicle.cg_to_rear_axle / l, vehicle.half_track_front),
        ((5, 6), vehicle.cg_to_front_axle / l, vehicle.half_track_rear),
    ):
        force = transfer * share / (2.0 * half_track)
        load[..., left] += force  # the links lift the inner (left) wheel and press the outer one down
        load[..., right] -= force
    gravity = np.zeros((N_DOF, N_DOF))
    gravity[1, 1] = -m_s * STANDARD_GRAVITY * h_cg
    gravity[2, 2] = -m_s * STANDARD_GRAVITY * h_r
    return load, gravity


@dataclass(frozen=True)
class SteadyRoll:
    """Steady cornering equilibrium.

    Attributes
    ----------
    body : float, rad; roll angle of the body (relative to the ground, tyres included)
    suspension : float, rad; body roll relative to the axles, ``phi - (z_ul - z_ur) / (2 t)``, mean of the axles
    displacement : numpy.ndarray, shape (7,); the equilibrium coordinates
    """

    body: float
    suspension: float
    displacement: np.ndarray


def _steady(vehicle: Vehicle, x: np.ndarray) -> SteadyRoll:
    front = x[2] - (x[3] - x[4]) / (2.0 * vehicle.half_track_front)
    rear = x[2] - (x[5] - x[6]) / (2.0 * vehicle.half_track_rear)
    return SteadyRoll(float(x[2]), float(0.5 * (front + rear)), x)


EQUILIBRIUM_RESIDUAL = 1e-12
"""Largest residual of the gas-law roll equilibrium (N, N m) over the largest load at which a solve that stopped
short of its step tolerance is still an equilibrium."""


def steady_roll(model: LinearModel, lateral_acceleration: float = 5.0, *, nonlinear: bool = True) -> SteadyRoll:
    """Steady-cornering roll equilibrium (module docstring).

    Parameters
    ----------
    model : LinearModel; an APR-IHPS model uses its accumulators' handling gas law, nonlinear or (when
        ``nonlinear`` is false) linearised at the working point
    lateral_acceleration : float, m/s^2
    nonlinear : bool

    Returns
    -------
    SteadyRoll

    Raises
    ------
    ValueError
        If no equilibrium is found (e.g. an accumulator bottoms out first).
    """
    vehicle = model.vehicle
    load, gravity = body_loads(vehicle, 0.0, lateral_acceleration)
    k_base, g = gas_spring_split(model)
    x_lin = np.linalg.solve(_handling_stiffness(model, k_base, g) + gravity, load)
    if model.prihps is None or not nonlinear:
        return _steady(vehicle, x_lin)
    k_base = k_base + gravity
    acc = model.prihps.accumulator
    index = acc.handling_index

    def residual(x: np.ndarray) -> np.ndarray:
        return k_base @ x - gas_spring_force(model, g, x, index) - load

    def jacobian(x: np.ndarray) -> np.ndarray:
        return k_base + g.T @ (acc.gas_stiffness(g @ x, index)[:, None] * g)

    sol = root(residual, x_lin, jac=jacobian, method="hybr", options={"xtol": 1e-12})
    # hybr can stop short of its step tolerance at an equilibrium already found to rounding ("not making good
    # progress", e.g. a large, nearly linear accumulator): the residual decides, as in model.batch's Newton
    settled = np.all(np.isfinite(sol.fun)) and np.abs(sol.fun).max() <= EQUILIBRIUM_RESIDUAL * np.abs(load).max()
    if not (sol.success or settled) or not np.all(np.isfinite(sol.fun)):
        raise NoEquilibrium(f"the static roll equilibrium did not converge: {sol.message}")
    return _steady(vehicle, sol.x)


def gas_spring_split(model: LinearModel) -> tuple[np.ndarray, np.ndarray]:
    """The model's stiffness without the accumulators' linearised term, and the circuit volume vectors.

    Returns
    -------
    k_base : numpy.ndarray, shape (7, 7); ``model.stiffness`` less the ride ``K_PR`` (all of it for an ACS)
    g : numpy.ndarray, shape (4, 7), m^3 per coordinate; shape (0, 7) for an ACS
    """
    if model.prihps is None:
        return model.stiffness, np.zeros((0, N_DOF))
    k_lin = linearised_matrices(model.vehicle, model.prihps)[2]
    return model.stiffness - k_lin, circuit_volume_vectors(model.vehicle, model.prihps)


def gas_spring_force(model: LinearModel, g: np.ndarray, x: np.ndarray, index: float) -> np.ndarray:
    """Generalised force of the accumulators' gas law at displacement ``x``, N and N m.

    Parameters
    ----------
    model : LinearModel
    g : numpy.ndarray, shape (4, 7); from :func:`gas_spring_split`
    x : numpy.ndarray, shape (7,); displacement from the static position, m and rad
    index : float; polytropic index of the gas law (the accumulator's ``ride_index`` or ``handling_index``)

    Returns
    -------
    numpy.ndarray, shape (7,); ``sum_c (P_c(g_c x) - Pbar) g_c``, zero for an ACS
    """
    if model.prihps is None:
        return np.zeros(N_DOF)
    acc = model.prihps.accumulator
    return g.T @ (acc.gas_pressure(g @ x, index) - acc.mean_pressure)


def handling_stiffness(model: LinearModel) -> np.ndarray:
    """The model's stiffness with the accumulators linearised by their handling gas law instead of the
    ride law, shape (7, 7), N/m and N m/rad; ``model.stiffness`` for an ACS."""
    return _handling_stiffness(model, *gas_spring_split(model))


def _handling_stiffness(model: LinearModel, k_base: np.ndarray, g: np.ndarray) -> np.ndarray:
    """:func:`handling_stiffness` from the model's :func:`gas_spring_split`."""
    if model.prihps is None:
        return k_base
    return k_base + g.T @ g / model.prihps.accumulator.handling_capacitance


def suspension_roll_moment(model: LinearModel, roll_angle: float = 0.0436) -> float:
    """Roll moment of the roll-resisting element at ``roll_angle`` (rad, wheels held), N m: the PR-IHPS (gas
    law) for an APR-IHPS model, both anti-roll bars for an ACS model. The coil springs, common to both, are
    left out, as in the paper's comparison (4578 N m at 0.0436 rad)."""
    if model.prihps is not None:
        moment = float(prihps_roll_moment(model.vehicle, model.prihps, roll_angle))
        if np.isnan(moment):  # the gas law's NaN: an accumulator's diaphragm bottomed out
            raise AccumulatorBottomedOut(f"an accumulator bottoms out before the body rolls {roll_angle:g} rad")
        if not np.isfinite(moment):  # the gas law's inf: an accumulator's gas is compressed to nothing
            raise GasFullyCompressed(
                f"an accumulator's gas is compressed to nothing before the body rolls {roll_angle:g} rad"
            )
        return moment
    return float(arb_roll_moment(model.vehicle, roll_angle))
