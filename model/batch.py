"""Population-batched model building and statics: the matrices and static handling of a stack of designs.

A stack shares one vehicle geometry (masses, inertias, lever arms, tyres) and, for the APR-IHPS, one fluid,
pipe and gas; what varies from design to design are the quantities a design study sets: spring, damper and
anti-roll bar rates, valve loss coefficients, accumulator pressures and volumes (or capacity), and the
cylinders' chamber areas. The arrays here follow the per-design path (:func:`model.system.conventional_model`,
:func:`model.system.interconnected_model`, :mod:`model.statics`) operation for operation, so the numbers agree
with it to rounding; parameters are *not* validated here (the caller checks the stack's values once,
vectorised, against the dataclasses' declared intervals: :func:`field_ok`).

The gas laws of the stack live in one place, :class:`AccumulatorStack`, with the semantics of
:class:`model.hydraulics.Accumulator` (ride law in the linear model, handling law in the statics).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .constants import N_DOF
from .hydraulics import CHARGE_TEMPERATURE, CIRCUITS, PRIHPS, Accumulator, polytropic_pressure
from .statics import body_loads
from .suspension import arb_twist_vectors, tyre_input_matrix
from .vehicle import Vehicle, corner_deflection_matrix, wheel_selector

__all__ = [
    "AccumulatorStack",
    "MatrixStack",
    "StaticsStack",
    "accumulator_stack",
    "conventional_stack",
    "field_ok",
    "interconnected_stack",
    "state_space_stack",
    "statics_stack",
]


def field_ok(owner: type, name: str, values: np.ndarray) -> np.ndarray:
    """Which ``values`` the declared field ``owner.name`` (a :func:`model.parameters.quantity`) allows: the
    vectorised form of :class:`~model.parameters.ParameterSet`'s check (finite, inside the declared interval).

    Parameters
    ----------
    owner : a ParameterSet dataclass, e.g. :class:`~model.vehicle.Vehicle`
    name : str; one of its declared fields
    values : numpy.ndarray, shape (n,), in the field's unit

    Returns
    -------
    numpy.ndarray of bool, shape (n,)
    """
    meta = {f.name: f.metadata for f in dataclasses.fields(owner)}[name]
    v = np.asarray(values, dtype=float)
    low = v >= meta["low"] if meta["low_inclusive"] else v > meta["low"]
    high = v <= meta["high"] if meta["high_inclusive"] else v < meta["high"]
    return np.isfinite(v) & low & high


@dataclass(frozen=True)
class AccumulatorStack:
    """The accumulators of a stack of designs (one per circuit, the same in the four circuits of a design):
    the stacked :class:`~model.hydraulics.Accumulator`, its two gas laws (ride and handling) included.

    Attributes
    ----------
    precharge_pressure, precharge_volume, mean_pressure : numpy.ndarray, shape (n,); Pa, m^3, Pa
    ride_index, handling_index : float; the gas laws' polytropic indexes (shared by the stack)
    """

    precharge_pressure: np.ndarray
    precharge_volume: np.ndarray
    mean_pressure: np.ndarray
    ride_index: float
    handling_index: float

    @property
    def mean_gas_volume(self) -> np.ndarray:
        """Gas volume at the static pressure after the isothermal charge, m^3, shape (n,)
        (:attr:`Accumulator.mean_gas_volume`)."""
        return self.precharge_pressure * self.precharge_volume / self.mean_pressure

    @property
    def capacity(self) -> np.ndarray:
        """The design variable ``C_a``, m^3/Pa, shape (n,) (:attr:`Accumulator.capacity`)."""
        return self.mean_gas_volume / self.mean_pressure

    def capacitance(self, index: float) -> np.ndarray:
        """``C_a / index``, m^3/Pa, shape (n,) (:meth:`Accumulator.capacitance`)."""
        return self.capacity / index

    def with_capacity(self, capacity: np.ndarray) -> AccumulatorStack:
        """Same pressures, ``V_p`` such that :attr:`capacity` is ``capacity`` (m^3/Pa, shape (n,))."""
        volume = capacity * self.mean_pressure**2 / self.precharge_pressure
        return dataclasses.replace(self, precharge_volume=volume)

    def gas_pressure(self, volume_drawn: np.ndarray, index: float) -> np.ndarray:
        """Gas pressure after ``volume_drawn`` (m^3, shape (n, ...)) left each accumulator, Pa; NaN where the
        diaphragm bottoms out, +inf where the gas is gone (:func:`~model.hydraulics.polytropic_pressure`)."""
        shape = (-1,) + (1,) * (np.ndim(volume_drawn) - 1)
        v_bar = self.mean_gas_volume.reshape(shape)
        fluid_held = self.precharge_volume.reshape(shape) - v_bar
        return polytropic_pressure(self.mean_pressure.reshape(shape), v_bar, fluid_held, volume_drawn, index)

    def gas_stiffness(self, volume_drawn: np.ndarray, index: float) -> np.ndarray:
        """``-dP/dV`` of :meth:`gas_pressure`, Pa/m^3, shape of ``volume_drawn`` (:meth:`Accumulator.gas_stiffness`)."""
        shape = (-1,) + (1,) * (np.ndim(volume_drawn) - 1)
        return index * self.gas_pressure(volume_drawn, index) / (self.mean_gas_volume.reshape(shape) + volume_drawn)

    def at_gas_temperature(self, temperature: float, charged_at: float = CHARGE_TEMPERATURE) -> AccumulatorStack:
        """The stack at gas ``temperature`` (K) of closed circuits charged at ``charged_at`` (K)
        (:meth:`Accumulator.at_gas_temperature`: both pressures scale with the ratio, the volumes stay)."""
        ratio = temperature / charged_at
        if ratio == 1.0:
            return self
        return dataclasses.replace(
            self, precharge_pressure=self.precharge_pressure * ratio, mean_pressure=self.mean_pressure * ratio
        )

    def rows(self, rows: np.ndarray) -> AccumulatorStack:
        """The accumulators of the designs ``rows``."""
        fields = ("precharge_pressure", "precharge_volume", "mean_pressure")
        return dataclasses.replace(self, **{name: getattr(self, name)[rows] for name in fields})


def accumulator_stack(base: Accumulator, n: int, **arrays: np.ndarray) -> AccumulatorStack:
    """An :class:`AccumulatorStack` of ``n`` copies of ``base`` with some fields (``precharge_pressure``,
    ``precharge_volume``, ``mean_pressure``; arrays of shape (n,)) changed."""
    values = {
        name: np.broadcast_to(np.asarray(arrays.get(name, getattr(base, name)), dtype=float), (n,)).copy()
        for name in ("precharge_pressure", "precharge_volume", "mean_pressure")
    }
    return AccumulatorStack(**values, ride_index=base.ride_index, handling_index=base.handling_index)


@dataclass(frozen=True)
class MatrixStack:
    """Total matrices of a stack of designs.

    Attributes
    ----------
    mass, damping, stiffness : numpy.ndarray, shape (n, 7, 7)
    road_input : numpy.ndarray, shape (7, 4); the same for every design
    circuits : numpy.ndarray, shape (n, 4, 7), or None for an ACS; circuit volume vectors ``g_c``, m^3 per
        coordinate (:func:`model.hydraulics.circuit_volume_vectors`)
    added_stiffness : numpy.ndarray, shape (n, 7, 7), or None; the PR-IHPS's linearised stiffness ``K_PR``
    accumulator : AccumulatorStack or None
    arb_rates : numpy.ndarray, shape (n, 2), or None; the bars' rates (front, rear), N m/rad, of an ACS
    """

    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    road_input: np.ndarray
    circuits: np.ndarray | None = None
    added_stiffness: np.ndarray | None = None
    accumulator: AccumulatorStack | None = None
    arb_rates: np.ndarray | None = None


def _per_corner(front: np.ndarray, rear: np.ndarray) -> np.ndarray:
    return np.stack([front, front, rear, rear], axis=1)


def _field(vehicle: Vehicle, changes: dict[str, np.ndarray], name: str, n: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(changes.get(name, getattr(vehicle, name)), dtype=float), (n,))


def _vehicle_matrices(
    vehicle: Vehicle, changes: dict[str, np.ndarray], n: int, *, anti_roll_bars: bool, arb_convention: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    """Stacked :func:`model.suspension.conventional_matrices` for Vehicle fields changed per design."""
    unknown = set(changes) - {
        f"{kind}_{axle}" for kind in ("spring_rate", "damping", "arb_rate") for axle in ("front", "rear")
    }
    if unknown:
        raise ValueError(f"a stack cannot vary the vehicle fields {sorted(unknown)}; only rates and damping")
    e = corner_deflection_matrix(vehicle)
    w = wheel_selector()
    ks = _per_corner(_field(vehicle, changes, "spring_rate_front", n), _field(vehicle, changes, "spring_rate_rear", n))
    cs = _per_corner(_field(vehicle, changes, "damping_front", n), _field(vehicle, changes, "damping_rear", n))
    kt = np.full(4, vehicle.tyre_rate)
    k = e.T @ (ks[:, :, None] * e) + w.T @ (kt[:, None] * w)
    c = e.T @ (cs[:, :, None] * e)
    arb = None
    if anti_roll_bars:
        twist = arb_twist_vectors(vehicle, arb_convention)
        arb = np.stack([_field(vehicle, changes, "arb_rate_front", n), _field(vehicle, changes, "arb_rate_rear", n)], 1)
        k = k + twist.T @ (arb[:, :, None] * twist)
    m = np.broadcast_to(vehicle.mass_matrix(), (n, N_DOF, N_DOF)).copy()
    return m, c, k, arb


def conventional_stack(
    vehicle: Vehicle, changes: dict[str, np.ndarray], n: int, *, arb_convention: str = "paper_lever"
) -> MatrixStack:
    """The ACS matrices of ``n`` designs (stacked :func:`model.system.conventional_model`).

    Parameters
    ----------
    vehicle : Vehicle; the fields not in ``changes``
    changes : dict of Vehicle field name -> numpy.ndarray, shape (n,); ``spring_rate_*``, ``damping_*``,
        ``arb_rate_*`` (front, rear) in their units
    n : int; designs
    arb_convention : str; see :mod:`model.suspension`
    """
    m, c, k, arb = _vehicle_matrices(vehicle, changes, n, anti_roll_bars=True, arb_convention=arb_convention)
    return MatrixStack(m, c, k, tyre_input_matrix(vehicle), arb_rates=arb)


def interconnected_stack(
    vehicle: Vehicle,
    prihps: PRIHPS,
    changes: dict[str, np.ndarray],
    n: int,
    *,
    valves: dict[str, np.ndarray] | None = None,
    accumulator: AccumulatorStack | None = None,
    areas: dict[str, np.ndarray] | None = None,
) -> MatrixStack:
    """The APR-IHPS matrices of ``n`` designs (stacked :func:`model.system.interconnected_model`).

    Parameters
    ----------
    vehicle : Vehicle; with ``changes`` (as :func:`conventional_stack`, bars absent)
    prihps : PRIHPS; cylinders, valves, fluid and pipe not changed per design
    n : int; designs
    valves : dict, optional; ``head_valve``, ``rod_valve``, ``accumulator_valve`` -> shape (n,), kg/(s m^4)
    accumulator : AccumulatorStack, optional; default ``n`` copies of ``prihps.accumulator``
    areas : dict, optional; ``front_t``, ``front_b``, ``rear_t``, ``rear_b`` -> shape (n,), m^2: chamber areas
        in the paper's uniform convention (:func:`model.hydraulics.cylinder_from_areas`: the T chamber grows,
        the B chamber shrinks in suspension extension)
    """
    m, c, k, _ = _vehicle_matrices(vehicle, changes, n, anti_roll_bars=False, arb_convention="paper_lever")
    valves = valves or {}
    acc = accumulator or accumulator_stack(prihps.accumulator, n)
    e = corner_deflection_matrix(vehicle)
    if areas is None:
        rates = [cyl.chamber_volume_rates() for cyl in (prihps.front, prihps.front, prihps.rear, prihps.rear)]
        rate = np.broadcast_to(np.array(rates).ravel(), (n, 8))  # (T, B) per corner
    else:
        front = np.stack([areas["front_t"], -areas["front_b"]], axis=1)
        rear = np.stack([areas["rear_t"], -areas["rear_b"]], axis=1)
        rate = np.concatenate([front, front, rear, rear], axis=1)
    d = rate[:, :, None] * np.repeat(e, 2, axis=0)[None]  # (n, 8 chambers, 7)
    g = np.stack([d[:, i] + d[:, j] for i, j in CIRCUITS], axis=1)  # (n, 4, 7)
    resistance, inertance, _ = prihps.pipe.lumped(prihps.fluid)
    compliance = acc.capacitance(acc.ride_index) + prihps.pipe_capacitance()
    head = _field(prihps, valves, "head_valve", n)
    rod = _field(prihps, valves, "rod_valve", n)
    branch = np.stack([head, rod] * 4, axis=1) + resistance  # (n, 8)
    gt = g.transpose(0, 2, 1)
    gg = gt @ g
    k_add = gg / compliance[:, None, None]
    dt = d.transpose(0, 2, 1)
    c_add = _field(prihps, valves, "accumulator_valve", n)[:, None, None] * gg + dt @ (branch[:, :, None] * d)
    m_add = inertance * (dt @ d)
    return MatrixStack(m + m_add, c + c_add, k + k_add, tyre_input_matrix(vehicle), g, k_add, acc)


def state_space_stack(stack: MatrixStack) -> tuple[np.ndarray, np.ndarray]:
    """Stacked :meth:`model.system.LinearModel.state_space`: ``A`` shape (n, 14, 14), ``B`` shape (n, 14, 4)."""
    n = stack.mass.shape[0]
    a = np.zeros((n, 2 * N_DOF, 2 * N_DOF))
    a[:, :N_DOF, N_DOF:] = np.eye(N_DOF)
    a[:, N_DOF:, :N_DOF] = -np.linalg.solve(stack.mass, stack.stiffness)
    a[:, N_DOF:, N_DOF:] = -np.linalg.solve(stack.mass, stack.damping)
    b = np.zeros((n, 2 * N_DOF, 4))
    b[:, N_DOF:] = np.linalg.solve(stack.mass, np.broadcast_to(stack.road_input, (n, N_DOF, 4)))
    return a, b


@dataclass(frozen=True)
class StaticsStack:
    """Static handling of a stack (:mod:`model.statics`).

    Attributes
    ----------
    roll_moment_limit : numpy.ndarray, shape (n,), N m; :func:`~model.statics.suspension_roll_moment`
    body, suspension : numpy.ndarray, shape (n,), rad; :class:`~model.statics.SteadyRoll` angles
    converged : numpy.ndarray of bool, shape (n,); False where the gas-law equilibrium was not found (the
        per-design path reports those designs' failures)
    """

    roll_moment_limit: np.ndarray
    body: np.ndarray
    suspension: np.ndarray
    converged: np.ndarray


NEWTON_ITERATIONS = 50


def statics_stack(vehicle: Vehicle, stack: MatrixStack, roll_angle: float, lateral_acceleration: float) -> StaticsStack:
    """Roll moment at ``roll_angle`` (rad, wheels held) and the steady roll at ``lateral_acceleration`` (m/s^2)
    of every design, the gas-law equilibrium by a vectorised Newton iteration from the linear solution.

    Parameters
    ----------
    vehicle : Vehicle; the stack's geometry
    stack : MatrixStack
    roll_angle : float, rad
    lateral_acceleration : float, m/s^2

    Returns
    -------
    StaticsStack
    """
    n = stack.stiffness.shape[0]
    load, gravity = body_loads(vehicle, 0.0, lateral_acceleration)
    loads = np.broadcast_to(load, (n, N_DOF))[..., None]
    converged = np.ones(n, dtype=bool)
    if stack.accumulator is None:
        moment = (stack.arb_rates[:, 0] + stack.arb_rates[:, 1]) * roll_angle
        x = np.linalg.solve(stack.stiffness + gravity, loads)[..., 0]
    else:  # quasi-static: the handling gas law (model.statics)
        acc, g = stack.accumulator, stack.circuits
        index = acc.handling_index
        g_phi = g[:, :, 2]
        moment = -np.sum((acc.gas_pressure(roll_angle * g_phi, index) - acc.mean_pressure[:, None]) * g_phi, axis=1)
        k_base = stack.stiffness - stack.added_stiffness  # less the ride K_PR (statics.gas_spring_split)
        handling = k_base + (g.transpose(0, 2, 1) @ g) / acc.capacitance(index)[:, None, None]
        x = np.linalg.solve(handling + gravity, loads)[..., 0]
        x, converged = _gas_law_equilibrium(k_base + gravity, g, acc, load, x)
    front = x[:, 2] - (x[:, 3] - x[:, 4]) / (2.0 * vehicle.half_track_front)
    rear = x[:, 2] - (x[:, 5] - x[:, 6]) / (2.0 * vehicle.half_track_rear)
    return StaticsStack(moment, x[:, 2].copy(), 0.5 * (front + rear), converged)


def _gas_law_equilibrium(
    k_base: np.ndarray, g: np.ndarray, acc: AccumulatorStack, load: np.ndarray, x: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Newton on ``k_base x - g^T (P(g x) - Pbar) - load = 0`` with the handling gas law
    (:func:`model.statics.steady_roll`), from ``x``;
    converged when a step changes no coordinate by more than 1e-13 of the largest one. Stacked matrix
    products and solves only, so that each design's iterates depend on its own values alone."""
    done = np.zeros(x.shape[0], dtype=bool)
    gt = g.transpose(0, 2, 1)
    index = acc.handling_index
    for _ in range(NEWTON_ITERATIONS):
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):  # a diverging design: not converged
            drawn = (g @ x[..., None])[..., 0]
            force = (gt @ (acc.gas_pressure(drawn, index) - acc.mean_pressure[:, None])[..., None])[..., 0]
            residual = (k_base @ x[..., None])[..., 0] - force - load
            jacobian = k_base + gt @ (acc.gas_stiffness(drawn, index)[..., None] * g)
        finite = np.all(np.isfinite(residual), axis=1) & np.all(np.isfinite(jacobian), axis=(1, 2))
        step = np.zeros_like(x)
        active = finite & ~done
        if not active.any():
            break
        step[active] = np.linalg.solve(jacobian[active], residual[active][..., None])[..., 0]
        x = x - step
        done |= active & (np.abs(step).max(axis=1) <= 1e-13 * np.abs(x).max(axis=1))
        if done.all():
            break
    return x, done & np.all(np.isfinite(x), axis=1)
