"""The pitch-roll-interconnected hydro-pneumatic suspension (PR-IHPS).

Four double-acting cylinders, one per corner, and four diagonal fluid circuits (eq. 9, corrected)::

    I  = {fl T, rr B}    II = {fl B, rr T}    III = {fr T, rl B}    IV = {fr B, rl T}

Each circuit runs chamber 1 -> its damper valve -> pipe -> three-way junction with the accumulator (behind its
own valve Z_A) -> pipe -> damper valve -> chamber 2. The valve of a "T" chamber has loss coefficient Z_H,
that of a "B" chamber Z_R.

Kinematics are explicit per corner: the chamber called "T" in the paper is either the head
(full bore) or the annulus (bore minus rod), and ``motion_ratio`` is the signed rod extension per unit
suspension extension. The paper's layout (:func:`paper_cylinders`) has the head as T at the front with a
direct mounting (+1) and the annulus as T at the rear behind a motion-reversing linkage (-1), so every T
chamber grows in suspension extension. A plainly inverted rear cylinder is ``motion_ratio = +1`` with an
annulus T.

Two models of the same fluid system:

* :func:`linearised_matrices` - added mass, damping and stiffness (eqs. 15-23) built from the chamber
  volume-change vectors ``d_k`` and the circuit vectors ``g_c = sum of d_k over the circuit``:
  ``K = sum g g^T / (C_a / n_ride + C_p)``, ``C = Z_A sum g g^T + sum (Z_k + R_p) d d^T``, ``M = I_p sum d d^T``.
* :func:`added_dynamic_stiffness` - the frequency-dependent transfer-matrix model (eqs. 3-9): each circuit's
  impedance from the product of its valve, pipe and accumulator two-ports. With no pipes it equals the
  linearised model exactly; with pipes it tends to it as f -> 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .constants import N_DOF
from .parameters import ParameterError, ParameterSet, quantity
from .vehicle import Vehicle, corner_deflection_matrix

__all__ = [
    "CHAMBERS",
    "CHARGE_TEMPERATURE",
    "CIRCUITS",
    "PRIHPS",
    "Accumulator",
    "Cylinder",
    "Fluid",
    "Pipe",
    "added_dynamic_stiffness",
    "chamber_volume_vectors",
    "circuit_impedance",
    "circuit_volume_vectors",
    "corner_forces",
    "cylinder_from_areas",
    "linearised_matrices",
    "paper_cylinders",
    "polytropic_pressure",
]

CHAMBERS = ("flT", "flB", "frT", "frB", "rlT", "rlB", "rrT", "rrB")

# K: the gas temperature at which an accumulator's pre-charge and its circuit's mean pressure are stated (20 C)
CHARGE_TEMPERATURE = 293.15
"""Chamber order of eqs. 2, 8 and 10."""

CIRCUITS = ((0, 7), (1, 6), (2, 5), (3, 4))
"""Chamber index pairs of circuits I, II, III and IV; the first chamber of each is at the front."""

CIRCUIT_NAMES = ("I", "II", "III", "IV")


@dataclass(frozen=True)
class Cylinder(ParameterSet):
    """One corner's double-acting cylinder and its mounting kinematics."""

    bore: float = quantity(0.05, "m", "cylinder bore D_T (piston diameter)", high=1.0)
    rod_diameter: float = quantity(0.0306, "m", "piston-rod diameter D_B", high=1.0)
    motion_ratio: float = quantity(
        1.0, "1", "signed rod extension per unit suspension extension", low=-10.0, low_inclusive=True, high=10.0
    )
    t_chamber: str = "head"

    def _check(self) -> None:
        if self.rod_diameter >= self.bore:
            raise ParameterError(
                f"Cylinder.rod_diameter = {self.rod_diameter:g} m is not allowed; it must be smaller than "
                f"bore = {self.bore:g} m"
            )
        if self.motion_ratio == 0.0:
            raise ParameterError("Cylinder.motion_ratio = 0 is not allowed; expected a non-zero value in [-10, 10]")
        if self.t_chamber not in ("head", "annulus"):
            raise ParameterError(
                f"Cylinder.t_chamber = {self.t_chamber!r} is not allowed; expected 'head' or 'annulus'"
            )

    @property
    def head_area(self) -> float:
        """Full-bore piston area, m^2."""
        return np.pi * self.bore**2 / 4.0

    @property
    def annulus_area(self) -> float:
        """Rod-side (annulus) piston area, m^2."""
        return np.pi * (self.bore**2 - self.rod_diameter**2) / 4.0

    def chamber_volume_rates(self) -> tuple[float, float]:
        """Volume increase of the T and the B chamber per unit suspension extension, m^3/m."""
        head = self.motion_ratio * self.head_area
        annulus = -self.motion_ratio * self.annulus_area
        return (head, annulus) if self.t_chamber == "head" else (annulus, head)

    @property
    def area_ratio(self) -> float:
        """``eta = S_B / S_T`` of the paper (always of the chambers' areas), 1."""
        t, b = (self.head_area, self.annulus_area) if self.t_chamber == "head" else (self.annulus_area, self.head_area)
        return b / t

    @property
    def t_area(self) -> float:
        """Area of the chamber the paper calls T, m^2."""
        return self.head_area if self.t_chamber == "head" else self.annulus_area


def cylinder_from_areas(t_area: float, b_area: float) -> Cylinder:
    """A cylinder with the given T and B chamber areas (m^2) in the paper's uniform convention (the T chamber
    grows in suspension extension): the larger area is the head; a head T is mounted directly, an annulus T
    behind a motion-reversing linkage."""
    if not (t_area > 0 and b_area > 0) or t_area == b_area:
        raise ParameterError(
            f"chamber areas T = {t_area!r}, B = {b_area!r} m^2 are not allowed; expected two different positive areas"
        )
    head, annulus = max(t_area, b_area), min(t_area, b_area)
    bore = float(np.sqrt(4.0 * head / np.pi))
    rod = float(np.sqrt(4.0 * (head - annulus) / np.pi))
    if t_area > b_area:
        return Cylinder(bore=bore, rod_diameter=rod, motion_ratio=1.0, t_chamber="head")
    return Cylinder(bore=bore, rod_diameter=rod, motion_ratio=-1.0, t_chamber="annulus")


def paper_cylinders(rod_diameter: float = 0.0306, bore: float = 0.05) -> tuple[Cylinder, Cylinder]:
    """Front and rear cylinders in the paper's layout (module docstring).

    With the default rod (Table 1's 30.6 mm) the area ratios are the adopted ``eta_f = 0.625``,
    ``eta_r = mu = 1.6`` and ``Lambda_00 = Omega_00 = 0``.
    """
    front = Cylinder(bore=bore, rod_diameter=rod_diameter, motion_ratio=1.0, t_chamber="head")
    rear = Cylinder(bore=bore, rod_diameter=rod_diameter, motion_ratio=-1.0, t_chamber="annulus")
    return front, rear


def polytropic_pressure(
    mean_pressure: np.ndarray,
    mean_gas_volume: np.ndarray,
    fluid_held: np.ndarray,
    volume_drawn: np.ndarray,
    index: float,
) -> np.ndarray:
    """The accumulator gas law about its working point, ``Pbar (Vbar / (Vbar + dV))^index``, Pa.

    Parameters
    ----------
    mean_pressure, mean_gas_volume, fluid_held : array_like, Pa, m^3, m^3; broadcast against ``volume_drawn``
    volume_drawn : array_like, m^3; fluid drawn from the accumulator (negative: pushed in)
    index : float; polytropic index

    Returns
    -------
    numpy.ndarray, the broadcast shape, Pa: NaN where more is drawn than the fluid held (the diaphragm bottoms
    out), +inf where more is pushed in than there is gas (``-dV >= Vbar``: the gas is gone, the circuit locks).
    """
    volume_drawn = np.asarray(volume_drawn, dtype=float)
    gas = mean_gas_volume + volume_drawn
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = mean_gas_volume / np.where(gas > 0.0, gas, 1.0)
        pressure = np.where(gas > 0.0, mean_pressure * ratio**index, np.inf)
    return np.where(volume_drawn <= fluid_held, pressure, np.nan)


@dataclass(frozen=True)
class Accumulator(ParameterSet):
    """A gas-charged diaphragm accumulator, one per circuit, with two gas laws: ride and handling.

    The gas is charged slowly, at ambient temperature, from the pre-charge ``(P_p, V_p)`` to the static
    circuit pressure ``Pbar``: the mean gas volume is the isothermal ``Vbar = P_p V_p / Pbar``. About that
    working point the gas follows a polytropic law ``P V^n = Pbar Vbar^n`` whose index depends on how fast it
    is worked:

    * ``ride_index`` (default 1.4, adiabatic nitrogen) for the random-road response and the transients, whose
      body and wheel modes (1-18 Hz) compress the gas faster than it exchanges heat;
    * ``handling_index`` (default 1.0, isothermal) for the quasi-static handling checks (steady turn, the
      static roll moment), slow enough for the gas to stay at ambient temperature.

    The design variable ``C_a`` (:attr:`capacity`) has one meaning: the isothermal capacity
    ``Vbar / Pbar = P_p V_p / Pbar^2``, the paper's eq. 7 ``P_p V_p / (gamma Pbar^2)`` read at gamma = 1 (which
    puts Table 1's design inside the paper's own C_a range). A model worked at index ``n`` sees the hydraulic
    capacitance ``C_a / n`` (:meth:`capacitance`), the linearisation of its gas law at the working point; the
    ride model's is eq. 7 with gamma = ``ride_index``.
    """

    precharge_pressure: float = quantity(0.5e6, "Pa", "gas pre-charge pressure P_p")
    precharge_volume: float = quantity(6.3e-4, "m^3", "gas volume at pre-charge V_p")
    mean_pressure: float = quantity(1.8e6, "Pa", "static (mean) circuit pressure Pbar")
    ride_index: float = quantity(
        1.4,
        "1",
        "polytropic index of the gas in the ride model (random road, transients)",
        low=1.0,
        low_inclusive=True,
        high=1.67,
    )
    handling_index: float = quantity(
        1.0,
        "1",
        "polytropic index of the gas in the quasi-static handling model (steady roll, roll moment)",
        low=1.0,
        low_inclusive=True,
        high=1.67,
    )

    def _check(self) -> None:
        if self.mean_pressure < self.precharge_pressure:
            raise ParameterError(
                f"Accumulator.mean_pressure = {self.mean_pressure:g} Pa is not allowed; it must be at least "
                f"precharge_pressure = {self.precharge_pressure:g} Pa (below it the diaphragm bottoms out)"
            )

    @property
    def mean_gas_volume(self) -> float:
        """Gas volume at the static pressure after the isothermal charge, ``Vbar = P_p V_p / Pbar``, m^3."""
        return self.precharge_pressure * self.precharge_volume / self.mean_pressure

    @property
    def capacity(self) -> float:
        """The design variable ``C_a``: isothermal capacity ``P_p V_p / Pbar^2``, m^3/Pa."""
        return self.mean_gas_volume / self.mean_pressure

    def capacitance(self, index: float) -> float:
        """Hydraulic capacitance ``C_a / index`` of the gas law with polytropic ``index`` at the working
        point, m^3/Pa."""
        return self.capacity / index

    @property
    def ride_capacitance(self) -> float:
        """Capacitance of the ride model, ``C_a / ride_index`` (the paper's eq. 7), m^3/Pa."""
        return self.capacitance(self.ride_index)

    @property
    def handling_capacitance(self) -> float:
        """Capacitance of the quasi-static handling model, ``C_a / handling_index``, m^3/Pa."""
        return self.capacitance(self.handling_index)

    def with_capacity(self, capacity: float) -> Accumulator:
        """Same pressures and indexes, with ``V_p`` chosen so that :attr:`capacity` equals ``capacity``
        (m^3/Pa)."""
        if not (np.isfinite(capacity) and capacity > 0):
            raise ParameterError(f"accumulator capacity = {capacity!r} m^3/Pa is not allowed; expected > 0")
        return self.replace(precharge_volume=capacity * self.mean_pressure**2 / self.precharge_pressure)  # type: ignore[return-value]

    def at_gas_temperature(self, temperature: float, charged_at: float = CHARGE_TEMPERATURE) -> Accumulator:
        """The accumulator of a closed circuit charged at ``charged_at`` and working at gas ``temperature``
        (both K, > 0).

        The circuit is passive (no pump) and its fluid incompressible, of fixed volume (its thermal expansion
        neglected): the gas masses and volumes stay as charged, and by the ideal gas law at constant volume
        both the pre-charge ``P_p`` and the mean pressure ``Pbar`` scale with ``temperature / charged_at``.
        ``V_p`` stays, so :attr:`capacity` ``P_p V_p / Pbar^2`` scales with ``charged_at / temperature``: a
        cold accumulator is softer. The ratio ``Pbar / P_p``, and with it how far the gas can give before the
        diaphragm bottoms out, stays.
        """
        for name, value in (("temperature", temperature), ("charged_at", charged_at)):
            if not (np.isfinite(value) and value > 0):
                raise ParameterError(f"gas {name} = {value!r} K is not allowed; expected an absolute temperature > 0 K")
        ratio = temperature / charged_at
        if ratio == 1.0:
            return self
        return self.replace(  # type: ignore[return-value]
            precharge_pressure=self.precharge_pressure * ratio, mean_pressure=self.mean_pressure * ratio
        )

    def gas_pressure(self, volume_drawn: np.ndarray, index: float) -> np.ndarray:
        """Gas pressure after ``volume_drawn`` m^3 of fluid left the accumulator, Pa:
        ``Pbar (Vbar / (Vbar + dV))^index`` about the working point.

        Parameters
        ----------
        volume_drawn : array_like, m^3 (negative: fluid pushed in)
        index : float; the polytropic index, :attr:`ride_index` or :attr:`handling_index`

        Returns
        -------
        numpy.ndarray, shape of ``volume_drawn``, Pa. Where the draw exceeds the fluid the accumulator holds at
        the mean pressure, ``V_p - Vbar``, the diaphragm has bottomed out and the circuit cavitates: NaN there.
        Where more fluid is pushed in than there is gas, ``-dV >= Vbar``, the gas is gone: +inf there.
        """
        v_bar = self.mean_gas_volume
        return polytropic_pressure(self.mean_pressure, v_bar, self.precharge_volume - v_bar, volume_drawn, index)

    def gas_stiffness(self, volume_drawn: np.ndarray, index: float) -> np.ndarray:
        """``-dP/dV`` of :meth:`gas_pressure`, Pa/m^3 (shape of ``volume_drawn``)."""
        volume_drawn = np.asarray(volume_drawn, dtype=float)
        return index * self.gas_pressure(volume_drawn, index) / (self.mean_gas_volume + volume_drawn)


@dataclass(frozen=True)
class Fluid(ParameterSet):
    """Hydraulic oil (Appendix 2; the paper's mu for viscosity is ``viscosity`` here)."""

    density: float = quantity(870.0, "kg/m^3", "oil density rho")
    viscosity: float = quantity(0.05, "Pa s", "oil dynamic viscosity")
    bulk_modulus: float = quantity(1.4e9, "Pa", "oil bulk modulus B")


@dataclass(frozen=True)
class Pipe(ParameterSet):
    """One pipeline between a chamber's valve and the circuit junction (two per circuit).

    The paper does not give the length; the default 0 m makes the transfer-matrix model equal the
    linearised one. A pipe is split into ``segments`` lumped elements of eq. 4 (laminar resistance,
    inertance, wall-compliant capacitance).
    """

    length: float = quantity(0.0, "m", "pipe length (not given in the paper)", low_inclusive=True, high=100.0)
    inner_radius: float = quantity(1e-2, "m", "pipe inner radius r_p", high=1.0)
    wall_thickness: float = quantity(1e-2, "m", "pipe wall thickness t_p", high=1.0)
    youngs_modulus: float = quantity(2.1e11, "Pa", "pipe wall Young's modulus E")
    segments: int = 1

    def _check(self) -> None:
        if isinstance(self.segments, bool) or not isinstance(self.segments, int) or not 1 <= self.segments <= 1000:
            raise ParameterError(f"Pipe.segments = {self.segments!r} is not allowed; expected an integer in [1, 1000]")

    def lumped(self, fluid: Fluid) -> tuple[float, float, float]:
        """Whole-pipe laminar resistance (Pa s/m^3), inertance (kg/m^4) and capacitance (m^3/Pa)."""
        area = np.pi * self.inner_radius**2
        resistance = 8.0 * fluid.viscosity * self.length / (np.pi * self.inner_radius**4)
        inertance = fluid.density * self.length / area
        effective_bulk = 1.0 / (
            1.0 / fluid.bulk_modulus + 2.0 * self.inner_radius / (self.youngs_modulus * self.wall_thickness)
        )
        capacitance = area * self.length / effective_bulk
        return resistance, inertance, capacitance


@dataclass(frozen=True)
class PRIHPS(ParameterSet):
    """The complete PR-IHPS: cylinders, accumulators, valves, fluid and pipes (defaults: Appendix 2,
    with Table 1's 30.6 mm rod, i.e. the adopted area ratios)."""

    head_valve: float = quantity(7e8, "kg/(s m^4)", "loss coefficient Z_H of each T-chamber valve", low_inclusive=True)
    rod_valve: float = quantity(7e8, "kg/(s m^4)", "loss coefficient Z_R of each B-chamber valve", low_inclusive=True)
    accumulator_valve: float = quantity(
        3e8, "kg/(s m^4)", "loss coefficient Z_A of each accumulator valve", low_inclusive=True
    )
    front: Cylinder = field(default_factory=lambda: paper_cylinders()[0])
    rear: Cylinder = field(default_factory=lambda: paper_cylinders()[1])
    accumulator: Accumulator = field(default_factory=Accumulator)
    fluid: Fluid = field(default_factory=Fluid)
    pipe: Pipe = field(default_factory=Pipe)

    def _check(self) -> None:
        for name, kind in (
            ("front", Cylinder),
            ("rear", Cylinder),
            ("accumulator", Accumulator),
            ("fluid", Fluid),
            ("pipe", Pipe),
        ):
            value = getattr(self, name)
            if not isinstance(value, kind):
                raise ParameterError(f"PRIHPS.{name} must be a {kind.__name__}; got {type(value).__name__}")

    @property
    def area_ratios(self) -> dict[str, float]:
        """The paper's ``eta_f``, ``eta_r`` and ``mu = S_fT / S_rT``, 1."""
        return {
            "eta_f": self.front.area_ratio,
            "eta_r": self.rear.area_ratio,
            "mu": self.front.t_area / self.rear.t_area,
        }

    def branch_valves(self) -> np.ndarray:
        """Valve loss coefficient of each chamber's branch, in :data:`CHAMBERS` order, kg/(s m^4)."""
        return np.array([self.head_valve, self.rod_valve] * 4)

    def pipe_capacitance(self) -> float:
        """Fluid capacitance of one circuit's two pipes, m^3/Pa."""
        return 2.0 * self.pipe.lumped(self.fluid)[2]


def chamber_volume_vectors(vehicle: Vehicle, prihps: PRIHPS) -> np.ndarray:
    """Volume increase of each chamber per unit generalised displacement, ``d_k = dV_k/dx``.

    Returns
    -------
    numpy.ndarray, shape (8, 7)
        Rows in :data:`CHAMBERS` order; m^3/m for translations, m^3/rad for rotations. The paper's
        ``D_m`` (eq. 10, flow out of each chamber per velocity) is the negative of this, and its ``D_p``
        (eq. 2) the transpose.
    """
    e = corner_deflection_matrix(vehicle)
    rows = []
    for corner, cylinder in enumerate((prihps.front, prihps.front, prihps.rear, prihps.rear)):
        t_rate, b_rate = cylinder.chamber_volume_rates()
        rows.extend([t_rate * e[corner], b_rate * e[corner]])
    return np.array(rows)


def circuit_volume_vectors(vehicle: Vehicle, prihps: PRIHPS) -> np.ndarray:
    """Fluid volume each circuit draws from its accumulator per unit displacement, ``g_c``; shape (4, 7)."""
    d = chamber_volume_vectors(vehicle, prihps)
    return np.array([d[i] + d[j] for i, j in CIRCUITS])


def linearised_matrices(vehicle: Vehicle, prihps: PRIHPS) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Added mass, damping and stiffness of the PR-IHPS (eqs. 15-23 with pipes lumped).

    Returns
    -------
    M_add, C_add, K_add : numpy.ndarray, each shape (7, 7)
        Symmetric; ``K_add`` and ``C_add`` positive semi-definite. Units as the vehicle matrices.
    """
    d = chamber_volume_vectors(vehicle, prihps)
    g = circuit_volume_vectors(vehicle, prihps)
    resistance, inertance, _ = prihps.pipe.lumped(prihps.fluid)
    compliance = prihps.accumulator.ride_capacitance + prihps.pipe_capacitance()
    branch = prihps.branch_valves() + resistance
    gg = g.T @ g
    K_add = gg / compliance
    C_add = prihps.accumulator_valve * gg + d.T @ (branch[:, None] * d)
    M_add = inertance * (d.T @ d)
    return M_add, C_add, K_add


def _valve(z: complex | np.ndarray, n: int) -> np.ndarray:
    t = np.zeros((n, 2, 2), dtype=complex)
    t[:, 0, 0] = t[:, 1, 1] = 1.0
    t[:, 0, 1] = -z
    return t


def _pipe_element(s: np.ndarray, resistance: float, inertance: float, capacitance: float) -> np.ndarray:
    """Two-port of one lumped element of eq. 4 (mean pressure and flow), shape (n, 2, 2)."""
    z = resistance + s * inertance
    y = s * capacitance
    n = s.size
    left = np.zeros((n, 2, 2), dtype=complex)
    right = np.zeros((n, 2, 2), dtype=complex)
    left[:, 0, 0] = left[:, 1, 1] = right[:, 0, 0] = right[:, 1, 1] = 1.0
    left[:, 0, 1], left[:, 1, 0] = z / 2, y / 2
    right[:, 0, 1], right[:, 1, 0] = -z / 2, -y / 2
    return np.linalg.solve(left, right)


def circuit_impedance(s: np.ndarray, prihps: PRIHPS, z_first: float, z_second: float) -> np.ndarray:
    """Impedance of one circuit from its transfer-matrix chain (eqs. 3-9, corrected).

    Parameters
    ----------
    s : numpy.ndarray, shape (n,)
        Laplace variable, rad/s (``j 2 pi f``); must be non-zero.
    z_first, z_second : float
        Loss coefficients of the two chambers' valves, kg/(s m^4).

    Returns
    -------
    numpy.ndarray, shape (n, 2, 2)
        ``P = Z Q`` with ``P`` the two chamber pressures (Pa, relative to the mean) and ``Q`` the flows out
        of them (m^3/s): ``[[-T22/T21, -1/T21], [-1/T21, -T11/T21]]``.
    """
    s = np.asarray(s, dtype=complex).ravel()
    n = s.size
    acc = prihps.accumulator
    admittance = 1.0 / (prihps.accumulator_valve + 1.0 / (s * acc.ride_capacitance))
    junction = np.zeros((n, 2, 2), dtype=complex)
    junction[:, 0, 0] = junction[:, 1, 1] = 1.0
    junction[:, 1, 0] = -admittance
    pipe = np.broadcast_to(np.eye(2, dtype=complex), (n, 2, 2)).copy()
    if prihps.pipe.length > 0.0:
        r, i, c = prihps.pipe.lumped(prihps.fluid)
        k = prihps.pipe.segments
        element = _pipe_element(s, r / k, i / k, c / k)
        for _ in range(k):
            pipe = element @ pipe
    chain = _valve(z_second, n) @ pipe @ junction @ pipe @ _valve(z_first, n)
    t11, t21, t22 = chain[:, 0, 0], chain[:, 1, 0], chain[:, 1, 1]
    z = np.empty((n, 2, 2), dtype=complex)
    z[:, 0, 0] = -t22 / t21
    z[:, 0, 1] = z[:, 1, 0] = -1.0 / t21
    z[:, 1, 1] = -t11 / t21
    return z


def added_dynamic_stiffness(frequency: np.ndarray, vehicle: Vehicle, prihps: PRIHPS) -> np.ndarray:
    """Frequency-dependent added dynamic stiffness of the transfer-matrix model.

    ``Z_PR(s) = s sum_c D_c^T Z_c(s) D_c`` (eq. 12's ``-s D_p T(s) D_m``), to be added to
    ``-omega^2 M + j omega C + K`` of the vehicle.

    Parameters
    ----------
    frequency : numpy.ndarray, shape (n,)
        Frequencies, Hz, positive.

    Returns
    -------
    numpy.ndarray, shape (n, 7, 7), complex
    """
    frequency = np.asarray(frequency, dtype=float).ravel()
    if np.any(frequency <= 0):
        raise ValueError("added_dynamic_stiffness needs positive frequencies")
    s = 2j * np.pi * frequency
    d = chamber_volume_vectors(vehicle, prihps)
    valves = prihps.branch_valves()
    out = np.zeros((frequency.size, N_DOF, N_DOF), dtype=complex)
    for first, second in CIRCUITS:
        z = circuit_impedance(s, prihps, valves[first], valves[second])
        dc = d[[first, second]]
        out += s[:, None, None] * np.einsum("ki,fkl,lj->fij", dc, z, dc)
    return out


def corner_forces(frequency: np.ndarray, vehicle: Vehicle, prihps: PRIHPS, displacement: np.ndarray) -> np.ndarray:
    """Dynamic cylinder force at each corner from the coordinates' response (transfer-matrix model).

    The force along the suspension (positive extending it) is ``F_i = sum over the corner's chambers of
    P_k dV_k/de_i``, with the chamber pressures ``P = Z_c(s) Q`` of each circuit and the flows out of the
    chambers ``Q = -s d x``.

    Parameters
    ----------
    frequency : numpy.ndarray, shape (n_freq,), Hz, positive
    displacement : numpy.ndarray, shape (n_freq, 7, n_sources); the coordinates per unit source

    Returns
    -------
    numpy.ndarray, shape (n_freq, 4, n_sources), complex, N per unit source; corners (fl, fr, rl, rr)
    """
    frequency = np.asarray(frequency, dtype=float).ravel()
    s = 2j * np.pi * frequency
    d = chamber_volume_vectors(vehicle, prihps)
    flow = -s[:, None, None] * np.einsum("kd,fds->fks", d, displacement)
    pressure = np.zeros_like(flow)
    valves = prihps.branch_valves()
    for first, second in CIRCUITS:
        z = circuit_impedance(s, prihps, valves[first], valves[second])
        pressure[:, [first, second]] = np.einsum("fkl,fls->fks", z, flow[:, [first, second]])
    rates = []
    for cylinder in (prihps.front, prihps.front, prihps.rear, prihps.rear):
        rates.extend(cylinder.chamber_volume_rates())
    weighted = pressure * np.array(rates)[None, :, None]
    return weighted[:, 0::2] + weighted[:, 1::2]
