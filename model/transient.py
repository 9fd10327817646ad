"""Time-domain responses to manoeuvres: an exact linear solver and the nonlinear PR-IHPS with tyre lift-off.

Loads are those of :func:`model.statics.body_loads` (braking through the CG height, cornering through the
roll arm, the link load transfer, gravity); the road enters through the tyres.

``simulate_linear`` solves the linear model exactly for inputs linear between samples (first-order hold):
each mode obeys ``q' = lambda q + w(t)``, so ``q_{k+1} = e^{lambda h} q_k + beta_0 w_k + beta_1 w_{k+1}``,
a first-order recursion run by :func:`scipy.signal.lfilter`. Its tyres act in tension as in compression: it
flags the first time a tyre load reaches zero (``lift_time``); everything after it is not physical
(:attr:`TransientResponse.valid_until`), and its airborne metrics are NaN when a wheel lifts.

``simulate_nonlinear`` integrates the model with each circuit's gas pressure instead of the linearised
accumulator stiffness (``scipy.integrate.solve_ivp``, DOP853), and with unilateral tyre contact:
a tyre's load is ``max(F_0 + k_t (z_g - z_u), 0)``, it cannot pull. When it reaches zero the wheel flies free
of the road, under its suspension forces and gravity, until its tyre is compressed again (touchdown). Each
lift-off and touchdown is an event located by ``solve_ivp``, where the integration restarts (with a short
first step), so each piece is smooth; the force law itself does not depend on the events, so a flight too
short to be seen between two steps cannot leave a wheel inside the road. Valves
and everything else stay linear, as in the linear model. The vehicle model's tyres have no damping, so by
default the tyre force is continuous through lift-off and touchdown; ``tyre_damping`` adds a viscous tyre
damper that acts only while the tyre is compressed (its load jumps at touchdown, and never pulls).

Both solvers use the accumulators' *ride* gas law (``Accumulator.ride_index`` about the isothermally charged
working point), so they agree as the inputs vanish, at any index.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from .comfort import ComfortPoint
from .constants import N_DOF, STANDARD_GRAVITY
from .errors import AccumulatorBottomedOut, IntegrationFailed
from .iso2631 import weighted_history
from .manoeuvres import Manoeuvre, ManoeuvreInput
from .statics import body_loads, gas_spring_force, gas_spring_split
from .system import LinearModel
from .vehicle import Vehicle, corner_deflection_matrix, static_tyre_load

__all__ = [
    "SETTLE_BAND",
    "SETTLE_CONFIRM",
    "TRANSIENT_UNITS",
    "TransientEvaluation",
    "TransientResponse",
    "evaluate_transient",
    "iso_metrics",
    "manoeuvre_loads",
    "metric_names",
    "modal_step_response",
    "patient_accelerations",
    "simulate",
    "simulate_linear",
    "simulate_nonlinear",
    "transient_metrics",
    "weighted_history",
]

WHEELS = ("fl", "fr", "rl", "rr")
SETTLE_BAND = 0.05
"""Settling band: the response must stay within this fraction of its steady value (or of its peak)."""
SETTLE_CONFIRM = 0.5
"""Time (s) the response must stay inside the band before the window ends for the window to count as settled;
the steady value is the mean over the same last interval."""
MAX_EXTENSIONS = 4
"""How often :func:`simulate` doubles the window after the input of a manoeuvre that has not settled."""


@dataclass(frozen=True)
class TransientResponse:
    """Histories of one manoeuvre.

    Attributes
    ----------
    time : shape (n,), s
    displacement, velocity, acceleration : shape (n, 7); coordinates and their rates (SI)
    travel : shape (n, 4); suspension deflection change from static, m (positive extension)
    tyre_load : shape (n, 4); total vertical tyre load (static plus dynamic), N; zero while a wheel is airborne
        (nonlinear solver), negative (not physical) where the linear solver's tyre pulls
    patient : dict of name -> shape (n,); specific force at the stretcher points (what the body feels,
        gravity components of body tilt included in the horizontal channels), m/s^2
    inputs : ManoeuvreInput
    solver : {"linear", "nonlinear"}
    contact : shape (n, 4), bool; whether each tyre touches the road (linear solver: its load is positive)
    airborne : tuple of (wheel, lift, touchdown)
        Flight phases of the nonlinear solver: wheel index (fl, fr, rl, rr), lift-off and touchdown times (s);
        touchdown is NaN for a wheel still airborne at the end of the window. Empty for the linear solver.
    steady_state : shape (7,) or None
        Static equilibrium under the constant input of the manoeuvre's steady interval (None without one, or
        if the nonlinear equilibrium was not found).
    window : float or None
        End of the metric window, s (:func:`evaluate_transient`): the manoeuvre's own duration, also when
        :func:`simulate` ran it longer to see it settle; None: the whole history.
    """

    time: np.ndarray
    displacement: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    travel: np.ndarray
    tyre_load: np.ndarray
    patient: dict[str, np.ndarray]
    inputs: ManoeuvreInput
    solver: str
    contact: np.ndarray = field(default=None)  # type: ignore[assignment]
    airborne: tuple[tuple[int, float, float], ...] = ()
    steady_state: np.ndarray | None = None
    window: float | None = None

    def __post_init__(self) -> None:
        if self.contact is None:
            object.__setattr__(self, "contact", self.tyre_load > 0.0)

    @property
    def wheel_lift(self) -> bool:
        """Whether any tyre load reached zero."""
        return bool(self.airborne) or bool(np.any(self.tyre_load <= 0.0))

    @property
    def lift_time(self) -> float:
        """First time a tyre load reached zero, s; NaN if none did."""
        if self.airborne:
            return min(lift for _, lift, _ in self.airborne)
        lifted = np.flatnonzero(np.any(self.tyre_load <= 0.0, axis=1))
        return float(self.time[lifted[0]]) if lifted.size else float("nan")

    @property
    def valid_until(self) -> float:
        """End of the physically valid part of the histories, s: the first lift-off for the linear solver
        (its tyres pull after it), the end of the window otherwise."""
        if self.solver == "linear" and self.wheel_lift:
            return self.lift_time
        return float(self.time[-1])


def manoeuvre_loads(vehicle: Vehicle, inputs: ManoeuvreInput) -> tuple[np.ndarray, np.ndarray]:
    """Generalised load history (N, N m), shape (n, 7), and the gravity stiffness, shape (7, 7), of a
    manoeuvre's decelerations and lateral accelerations (:func:`model.statics.body_loads`)."""
    return body_loads(vehicle, inputs.deceleration, inputs.lateral)


def modal_step_response(a: np.ndarray, b: np.ndarray, u: np.ndarray, step: float) -> np.ndarray:
    """Exact response of ``x' = A x + B u`` from rest to ``u`` linear between samples (first-order hold).

    Parameters
    ----------
    a : shape (n, n), diagonalisable and stable; b : shape (n, m)
    u : shape (k, m); input samples at ``t_i = i step``
    step : float, s

    Returns
    -------
    numpy.ndarray, shape (k, n)
    """
    from scipy.signal import lfilter  # here, not at import: scipy.signal takes 0.5 s to import

    lam, right = np.linalg.eig(a)
    # real inputs: a complex-conjugate pair contributes twice the real part of one member's contribution
    keep = np.flatnonzero(lam.imag >= 0)
    paired = np.where(lam[keep].imag > 0, 2.0, 1.0)
    lam_k = lam[keep]
    w = u @ np.linalg.solve(right, b)[keep].T  # (k, modes kept)
    e = np.exp(lam_k * step)
    beta1 = (e - 1.0) / (lam_k**2 * step) - 1.0 / lam_k
    beta0 = (e - 1.0) / lam_k - beta1
    q = np.empty_like(w, dtype=complex)
    for j in range(lam_k.size):
        # initial state chosen so that q_0 = 0 (rest at t = 0, whatever u_0 is)
        q[:, j] = lfilter([beta1[j], beta0[j]], [1.0, -e[j]], w[:, j], zi=[-beta1[j] * w[0, j]])[0]
    return (q @ (right[:, keep] * paired).T).real


def _state_model(model: LinearModel, gravity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = N_DOF
    k = model.stiffness + gravity
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -np.linalg.solve(model.mass, k)
    a[n:, n:] = -np.linalg.solve(model.mass, model.damping)
    b = np.zeros((2 * n, n + 4))
    b[n:, :n] = np.linalg.inv(model.mass)
    b[n:, n:] = np.linalg.solve(model.mass, model.road_input)
    return a, b


def _response(
    model: LinearModel,
    inputs: ManoeuvreInput,
    state: np.ndarray,
    acc: np.ndarray,
    comfort: ComfortPoint,
    solver: str,
    contact: np.ndarray | None = None,
    airborne: tuple[tuple[int, float, float], ...] = (),
) -> TransientResponse:
    vehicle = model.vehicle
    x, v = state[:, :N_DOF], state[:, N_DOF:]
    travel = x @ corner_deflection_matrix(vehicle).T
    load = static_tyre_load(vehicle)[None, :] + vehicle.tyre_rate * (inputs.road - x[:, 3:])  # compression +
    if contact is not None:
        load = np.where(contact, np.maximum(load, 0.0), 0.0)
    patient = patient_accelerations(acc, x, inputs, comfort)
    return TransientResponse(inputs.time, x, v, acc, travel, load, patient, inputs, solver, contact, airborne)


def patient_accelerations(
    acc: np.ndarray, x: np.ndarray, inputs: ManoeuvreInput, comfort: ComfortPoint
) -> dict[str, np.ndarray]:
    """The patient's channels (:data:`PATIENT_CHANNELS`), m/s^2, from the body's heave, pitch and roll
    accelerations ``acc`` and the coordinates ``x``, indexed along axis 1: one history, ``acc`` (T, 3) and ``x``
    (T, 7), or a stack, (n, 3, T) and (n, 7, T); ``inputs``' decelerations and lateral accelerations (T,)."""
    patient = {}
    for name, px in (("pelvis", comfort.pelvis_x), ("head", comfort.head_x)):
        patient[f"{name}_vertical"] = acc[:, 0] - px * acc[:, 1] + comfort.lateral_y * acc[:, 2]
    # specific force along the tilted floor: nose-down pitch adds -g theta, left-side-up roll +g phi
    g = STANDARD_GRAVITY
    patient["longitudinal"] = -inputs.deceleration + comfort.height * acc[:, 1] - g * x[:, 1]
    patient["lateral"] = inputs.lateral - comfort.height * acc[:, 2] + g * x[:, 2]
    return patient


def _steady_index(inputs: ManoeuvreInput) -> int | None:
    if inputs.steady is None:
        return None
    return int(np.searchsorted(inputs.time, 0.5 * (inputs.steady[0] + inputs.steady[1])))


def simulate_linear(model: LinearModel, manoeuvre: Manoeuvre, comfort: ComfortPoint | None = None) -> TransientResponse:
    """Exact linear response to ``manoeuvre`` (module docstring); tyres that would pull are only flagged."""
    comfort = comfort or ComfortPoint(kind="stretcher")
    inputs = manoeuvre.inputs(model.vehicle.wheelbase)
    load, gravity = manoeuvre_loads(model.vehicle, inputs)
    a, b = _state_model(model, gravity)
    u = np.hstack([load, inputs.road])
    h = inputs.time[1] - inputs.time[0]
    state = modal_step_response(a, b, u, h)
    deriv = state @ a.T + u @ b.T
    response = _response(model, inputs, state, deriv[:, N_DOF:], comfort, "linear")
    i = _steady_index(inputs)
    if i is not None:
        x_ss = np.linalg.solve(model.stiffness + gravity, load[i] + model.road_input @ inputs.road[i])
        object.__setattr__(response, "steady_state", x_ss)
    return response


class _NonlinearForces:
    """Generalised forces of the nonlinear model (gas law, unilateral tyres) on the manoeuvre's sample grid."""

    def __init__(self, model: LinearModel, inputs: ManoeuvreInput, tyre_damping: float = 0.0) -> None:
        self.model, self.inputs, self.c_t = model, inputs, float(tyre_damping)
        load, self.gravity = manoeuvre_loads(model.vehicle, inputs)
        self.k_base, self.g = gas_spring_split(model)
        # the ride gas law: the same law and working point the linear model linearises
        self.index = model.prihps.accumulator.ride_index if model.prihps is not None else 1.0
        self.k_base = self.k_base + self.gravity
        self.u_ext = load + inputs.road @ model.road_input.T
        self._inputs = np.hstack([self.u_ext, inputs.road])  # interpolated together in :meth:`force`
        self.m_inv = np.linalg.inv(model.mass)
        self.f0 = static_tyre_load(model.vehicle)
        self.k_t = model.vehicle.tyre_rate
        self.t = inputs.time
        self.h = self.t[1] - self.t[0]
        self.bottomed_out = 0  # evaluations of the gas law past a bottomed-out diaphragm (NaN)

    def gas(self, x: np.ndarray) -> np.ndarray:
        """The accumulators' gas-law force at ``x`` (the one place the transient solver calls the gas law)."""
        f = gas_spring_force(self.model, self.g, x, self.index)
        if np.isnan(f).any():
            # a trial stage past the diaphragm's end; the integrator may step back, but not for ever
            self.bottomed_out += 1
            if self.bottomed_out > MAX_BOTTOMED_TRIALS:
                raise AccumulatorBottomedOut(
                    "an accumulator bottomed out (more fluid drawn than it holds at the mean pressure): the "
                    "integration keeps running into the end of the gas law"
                )
        return f

    def _at(self, series: np.ndarray, time: float) -> np.ndarray:
        i = min(int(time / self.h), self.t.size - 2)
        s = (time - self.t[i]) / self.h
        return (1.0 - s) * series[i] + s * series[i + 1]

    def tyre(self, time: float, y: np.ndarray) -> np.ndarray:
        """Tyre loads ``F_0 + k_t (z_g - z_u)`` if in contact, N, shape (4,); negative: the wheel is clear."""
        return self.f0 + self.k_t * (self._at(self.inputs.road, time) - y[3:N_DOF])

    def compression_rate(self, time: float, y: np.ndarray) -> np.ndarray:
        """Rate of tyre compression ``z_g' - z_u'``, m/s, shape (4,)."""
        i = min(int(time / self.h), self.t.size - 2)
        return (self.inputs.road[i + 1] - self.inputs.road[i]) / self.h - y[N_DOF + 3 :]

    def tyre_rate_of_change(self, time: float, y: np.ndarray) -> np.ndarray:
        """Time derivative of :meth:`tyre`, N/s, shape (4,)."""
        return self.k_t * self.compression_rate(time, y)

    def tyre_load(self, time: float, y: np.ndarray, unilateral: bool = True) -> np.ndarray:
        """Total tyre loads, N, shape (4,): spring and damper ``F_0 + k_t (z_g - z_u) + c_t (z_g' - z_u')``;
        with ``unilateral``, zero where the tyre is not compressed (:meth:`tyre` <= 0) and never negative."""
        spring = self.tyre(time, y)
        load = spring + self.c_t * self.compression_rate(time, y) if self.c_t else spring
        return np.where(spring > 0.0, np.maximum(load, 0.0), 0.0) if unilateral else load

    def sampled_spring(self, states: np.ndarray) -> np.ndarray:
        """:meth:`tyre` at every sample, N, shape (n, 4); <= 0 where a tyre is clear of the road."""
        return self.f0 + self.k_t * (self.inputs.road - states[:, 3:N_DOF])

    def sampled_tyres(self, states: np.ndarray, unilateral: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`tyre` > 0 (compressed) and :meth:`tyre_load` at every sample, shapes (n, 4)."""
        spring = self.sampled_spring(states)
        load = spring
        if self.c_t:
            i = np.minimum((self.t / self.h).astype(int), self.t.size - 2)
            road_rate = (self.inputs.road[i + 1] - self.inputs.road[i]) / self.h
            load = spring + self.c_t * (road_rate - states[:, N_DOF + 3 :])
        if unilateral:
            load = np.where(spring > 0.0, np.maximum(load, 0.0), 0.0)
        return spring > 0.0, load

    def force(self, time: float, y: np.ndarray, unilateral: bool = True) -> np.ndarray:
        """Generalised force less the inertia term, N and N m, shape (7,); the tyres act through
        :meth:`tyre_load` (the linear tyre spring, already in the stiffness, is replaced by it)."""
        x, v = y[:N_DOF], y[N_DOF:]
        inputs = self._at(self._inputs, time)
        f = inputs[:N_DOF] - self.k_base @ x - self.model.damping @ v + self.gas(x)
        if self.c_t:
            f[3:] += self.tyre_load(time, y, unilateral) - self.tyre(time, y)
        elif unilateral:  # the same without a damper, in fewer operations
            f[3:] -= np.minimum(self.f0 + self.k_t * (inputs[N_DOF:] - x[3:]), 0.0)
        return f

    def rhs(self, time: float, y: np.ndarray, unilateral: bool = True) -> np.ndarray:
        """State derivative, shape (14,)."""
        return np.concatenate([y[N_DOF:], self.m_inv @ self.force(time, y, unilateral)])

    def static_state(self, i: int, unilateral: bool = True) -> np.ndarray | None:
        """Equilibrium with the constant input of sample ``i`` (a tyre that would pull is off the road); None
        if not found. Newton-like iteration on the linearised stiffness (the tyres of lifted wheels removed)."""
        time, y = float(self.t[i]), np.zeros(2 * N_DOF)
        k_lin = self.model.stiffness + self.gravity
        scale = max(float(np.max(np.abs(self.u_ext[i]))), 1.0)
        for _ in range(200):
            lifted = (self.tyre(time, y) < 0.0) & unilateral
            r = self.force(time, y, unilateral)
            if not np.all(np.isfinite(r)):
                return None
            if np.max(np.abs(r)) <= 1e-10 * scale:
                return y[:N_DOF].copy()
            k = k_lin.copy()
            k[3 + np.flatnonzero(lifted), 3 + np.flatnonzero(lifted)] -= self.k_t
            y[:N_DOF] += np.linalg.solve(k, r)
        return None


MAX_BOTTOMED_TRIALS = 200
"""Evaluations of the gas law past a bottomed-out diaphragm after which the integration stops (it creeps along
the end of the gas law otherwise, with ever smaller steps)."""

NONLINEAR_METHODS = ("compiled", "reference")
"""Integrations of :func:`simulate_nonlinear`: compiled (numba) or ``solve_ivp``, step for step the same."""

MAX_CONTACT_EVENTS = 2000
"""More lift-off and touchdown events than this in one manoeuvre is chatter, reported as a failed integration."""


def simulate_nonlinear(
    model: LinearModel,
    manoeuvre: Manoeuvre,
    comfort: ComfortPoint | None = None,
    *,
    rtol: float = 1e-8,
    atol: float = 1e-11,
    unilateral: bool = True,
    tyre_damping: float = 0.0,
    method: str = "compiled",
) -> TransientResponse:
    """Response with the PR-IHPS accumulators' polytropic gas law and unilateral tyre contact (module
    docstring); an ACS model is linear in its suspension and is solved the same way.

    Parameters
    ----------
    model : LinearModel
    manoeuvre : Manoeuvre
    comfort : ComfortPoint, optional; stretcher points of the patient channels
    rtol, atol : float; DOP853 tolerances (atol in m, rad and their rates)
    unilateral : bool; False lets the tyres pull (bilateral contact, as the linear model)
    tyre_damping : float, N s/m; viscous damping of each tyre, acting only while it is compressed (0: none,
        as in the linear model)
    method : {"compiled", "reference"}; the same integration compiled (:mod:`model.compiled`), or run through
        ``scipy.integrate.solve_ivp`` (the reference, slower; the compiled path falls back to it when its
        integration stops: a bottomed-out accumulator, chatter, too small a step)

    Returns
    -------
    TransientResponse

    Raises
    ------
    AccumulatorBottomedOut
        If an accumulator's diaphragm bottoms out (the gas law has no answer there).
    IntegrationFailed
        If the integration fails otherwise or the contact chatters.
    """
    comfort = comfort or ComfortPoint(kind="stretcher")
    if method not in NONLINEAR_METHODS:
        raise ValueError(f"method = {method!r} is not allowed; expected one of {NONLINEAR_METHODS}")
    inputs = manoeuvre.inputs(model.vehicle.wheelbase)
    if not (np.isfinite(tyre_damping) and tyre_damping >= 0.0):
        raise ValueError(f"tyre_damping = {tyre_damping!r} N s/m is not allowed; expected a finite value >= 0")
    forces = _NonlinearForces(model, inputs, tyre_damping)
    t = inputs.time
    segments = _input_segments(forces)
    compiled = None
    if method == "compiled":
        from .compiled import OK, integrate  # here, not at import: numba takes a while to import

        status, states, acc, flights = integrate(
            forces, segments, rtol=rtol, atol=atol, unilateral=unilateral, max_events=MAX_CONTACT_EVENTS
        )
        compiled = status == OK  # otherwise the reference integrates it again, and raises what it raises
    if not compiled:
        states, flights = _integrate_reference(forces, segments, rtol, atol, unilateral)
        acc = np.array([forces.m_inv @ forces.force(ti, yi, unilateral) for ti, yi in zip(t, states, strict=True)])
    contact, load = forces.sampled_tyres(states, unilateral)
    if unilateral:
        flights += _flights_seen_only_in_samples(t, forces.sampled_spring(states), flights)
    response = _response(
        model, inputs, states, acc, comfort, "nonlinear", contact if unilateral else None, tuple(sorted(flights))
    )
    object.__setattr__(response, "tyre_load", load)
    i = _steady_index(inputs)
    if i is not None:
        object.__setattr__(response, "steady_state", forces.static_state(i, unilateral))
    return response


def _integrate_reference(
    forces: _NonlinearForces, segments: list[tuple[int, bool]], rtol: float, atol: float, unilateral: bool
) -> tuple[np.ndarray, list[tuple[int, float, float]]]:
    """The reference integration (``solve_ivp``, DOP853): the samples, shape (n, 14), and the flights located
    by events or seen at the ends of the input's runs (touchdown NaN for a wheel airborne at the end)."""
    t = forces.t
    n2 = 2 * N_DOF
    states = np.empty((t.size, n2))
    airborne = np.zeros(4, dtype=bool)  # which side of its kink each tyre is on (events, records)
    lifted_at = np.full(4, np.nan)
    flights: list[tuple[int, float, float]] = []
    t0, y0, filled, first_step = float(t[0]), np.zeros(n2), 0, None
    events_seen = 0
    while t0 < t[-1]:
        stop, active = next((t[j], a) for j, a in segments if t[j] > t0)
        last = int(np.searchsorted(t, stop))
        events = [_contact_event(forces, i, airborne[i]) for i in range(4)] if unilateral else None
        sol = solve_ivp(
            lambda tt, yy: forces.rhs(tt, yy, unilateral),
            (t0, stop),
            y0,
            t_eval=t[filled : last + 1],
            events=events,
            method="DOP853",
            rtol=rtol,
            atol=atol,
            # while the input changes, steps short enough not to skip it; free steps while it is constant
            max_step=max(forces.h, 1e-3) * 5 if active else np.inf,
            first_step=first_step,
        )
        if sol.status == -1 or not np.all(np.isfinite(sol.y)):
            if forces.bottomed_out:
                raise AccumulatorBottomedOut(
                    f"an accumulator bottomed out after {t0:.4g} s (more fluid drawn than it holds at the mean "
                    "pressure): the gas law has no answer there"
                )
            raise IntegrationFailed(f"the nonlinear integration failed after {t0:.4g} s: {sol.message}")
        k = len(sol.t)  # 0 (a list) when an event comes before the next sample
        if k:
            states[filled : filled + k] = sol.y.T
        filled += k
        if sol.status != 1:
            t0, y0, first_step = float(stop), states[last].copy(), None
            # a flight shorter than one step has no event; the force law holds anyway: resynchronise
            side = forces.tyre(t0, y0) < 0.0
            for i in np.flatnonzero(side != airborne):
                _flip(i, t0, airborne, lifted_at, flights)
            continue
        events_seen += 1
        if events_seen > MAX_CONTACT_EVENTS:
            raise IntegrationFailed(
                f"more than {MAX_CONTACT_EVENTS} tyre lift-off and touchdown events: contact chatters"
            )
        t0 = min(te[0] for te in sol.t_events if te.size)
        y0 = next(ye[0] for te, ye in zip(sol.t_events, sol.y_events, strict=True) if te.size and te[0] == t0)
        triggered = {i for i, te in enumerate(sol.t_events) if te.size and te[0] <= t0 + 1e-12}
        load, rate = forces.tyre(t0, y0), forces.tyre_rate_of_change(t0, y0)
        for i in range(4):
            at_zero = abs(load[i]) <= 1e-9 * forces.f0[i]
            if i in triggered or (at_zero and (rate[i] > 0 if airborne[i] else rate[i] < 0)):
                _flip(i, t0, airborne, lifted_at, flights)
        first_step = forces.h / 50  # restart with a short step: a flight of a few steps is not stepped over
    if filled != t.size:
        raise IntegrationFailed(f"the nonlinear integration stopped at {t[filled - 1]:g} s of {t[-1]:g} s")
    flights += [(i, float(lifted_at[i]), float("nan")) for i in range(4) if airborne[i]]
    return states, flights


def _flip(
    wheel: int, time: float, airborne: np.ndarray, lifted_at: np.ndarray, flights: list[tuple[int, float, float]]
) -> None:
    """Record a lift-off or a touchdown of ``wheel`` at ``time`` (s)."""
    if airborne[wheel]:
        flights.append((wheel, float(lifted_at[wheel]), time))
    else:
        lifted_at[wheel] = time
    airborne[wheel] = not airborne[wheel]


def _flights_seen_only_in_samples(
    t: np.ndarray, spring: np.ndarray, flights: list[tuple[int, float, float]]
) -> list[tuple[int, float, float]]:
    """Flights that the samples show but no event located: a wheel that grazes the road's edge can leave it and
    come back inside one integration step, with its tyre compressed at both ends of the step.

    Parameters
    ----------
    t : shape (n,), s; sample times
    spring : shape (n, 4), N; ``F_0 + k_t (z_g - z_u)`` at the samples (<= 0: the tyre is clear)
    flights : the ``(wheel, lift, touchdown)`` located by events, s

    Returns
    -------
    list of (wheel, lift, touchdown), s: each run of clear samples outside a located flight, its ends where the
    spring's linear interpolation between neighbouring samples crosses zero (touchdown NaN at the window's end).
    """
    found: list[tuple[int, float, float]] = []
    margin = 1e-9  # s; a sample at a located lift-off or touchdown belongs to that flight
    for wheel in range(spring.shape[1]):
        clear = spring[:, wheel] <= 0.0
        for w, lift, touchdown in flights:
            if w == wheel:
                end = t[-1] if np.isnan(touchdown) else touchdown
                clear &= ~((t >= lift - margin) & (t <= end + margin))
        if not clear.any():
            continue
        edges = np.diff(np.concatenate(([0], clear.astype(np.int8), [0])))
        for first, after in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True):
            lift = _zero_crossing(t, spring[:, wheel], first - 1) if first > 0 else float(t[0])
            touchdown = _zero_crossing(t, spring[:, wheel], after - 1) if after < t.size else float("nan")
            found.append((wheel, lift, touchdown))
    return found


def _zero_crossing(t: np.ndarray, value: np.ndarray, i: int) -> float:
    """Where the straight line through ``(t[i], value[i])`` and ``(t[i+1], value[i+1])`` crosses zero, s."""
    a, b = value[i], value[i + 1]
    return float(t[i] + (t[i + 1] - t[i]) * a / (a - b))


def _input_segments(forces: _NonlinearForces) -> list[tuple[int, bool]]:
    """``(end sample, input changing)`` of the runs of sample intervals over which the input changes or not."""
    changing = np.any(np.diff(forces.u_ext, axis=0) != 0, axis=1) | np.any(
        np.diff(forces.inputs.road, axis=0) != 0, axis=1
    )
    ends = np.flatnonzero(np.diff(changing.astype(int))) + 1  # sample indices where the activity switches
    bounds = [*ends.tolist(), changing.size]
    return [(int(j), bool(changing[j - 1])) for j in bounds]


def _contact_event(forces: _NonlinearForces, wheel: int, airborne: bool):
    def event(time: float, y: np.ndarray) -> float:
        return float(forces.tyre(time, y)[wheel])

    event.terminal = True  # type: ignore[attr-defined]
    event.direction = 1.0 if airborne else -1.0  # type: ignore[attr-defined]
    return event


def simulate(
    model: LinearModel,
    manoeuvre: Manoeuvre,
    comfort: ComfortPoint | None = None,
    *,
    solver: str = "linear",
    settle: bool = True,
    method: str = "compiled",
) -> TransientResponse:
    """:func:`simulate_linear` or :func:`simulate_nonlinear`, with a window long enough to settle.

    With ``settle``, a response whose body pitch or roll has not stayed inside the settling band for the last
    :data:`SETTLE_CONFIRM` seconds of its window is simulated again with the time after the input doubled,
    up to :data:`MAX_EXTENSIONS` times (where the manoeuvre allows it: a braking hold is fixed); its metrics
    are NaN if it still has not settled (:func:`evaluate_transient` says why). The response's ``window`` is the
    manoeuvre's own duration whatever the extensions: the metrics other than settling span it, so that every
    design is measured over the same time. ``method`` is :func:`simulate_nonlinear`'s (the nonlinear
    solver's integration: "compiled" or "reference").
    """
    if solver not in ("linear", "nonlinear"):
        raise ValueError(f"unknown solver {solver!r}; expected 'linear' or 'nonlinear'")
    if solver == "linear":
        run = simulate_linear
    else:

        def run(m: LinearModel, man: Manoeuvre, c: ComfortPoint | None) -> TransientResponse:
            return simulate_nonlinear(m, man, c, method=method)

    response = run(model, manoeuvre, comfort)
    window = float(response.time[-1])  # the manoeuvre's own window: every design's metrics span it
    for _ in range(MAX_EXTENSIONS):
        if not settle or not _unsettled(response):
            break
        longer = manoeuvre.extended(float(response.time[-1] - response.inputs.input_end))
        if longer is None:
            break
        manoeuvre = longer
        response = run(model, manoeuvre, comfort)
    object.__setattr__(response, "window", window)
    return response


NOISE = {"angle": 1e-8, "rate": 1e-6, "travel": 1e-9, "acceleration": 1e-6}
"""Noise floors of the channels, in SI units (rad, rad/s, m, m/s^2): a channel whose largest ``|value|`` over the
metric window stays below its floor is not excited by the manoeuvre (roll in straight braking, lateral
acceleration on a bump under both wheels). Its peaks, RMS, VDV and MTVV are reported as 0, its settling time
and overshoot as NaN, each with a note saying so; a steady value below the floor is 0. The solvers' round-off
there reaches about 4e-11 rad, 1.2e-8 rad/s and 4e-10 m/s^2 over transient-liftoff's box (the rate the
largest: it carries the integration's high-frequency error): each floor is at least 80 times that, and far
below anything a manoeuvre that does excite a channel gives (1e-4 of those units or more)."""
NOISE_ANGLE = NOISE["angle"]
"""Body angles (rad) whose peak stays below this are not excited by a manoeuvre (:data:`NOISE`)."""


def _settling(response: TransientResponse, dof: int) -> tuple[dict[str, float], str]:
    """Peak, steady value, overshoot and settling time of body coordinate ``dof`` (1 pitch, 2 roll), and why
    any of them is NaN ("" if none is)."""
    t, inputs = response.time, response.inputs
    y = response.displacement[:, dof]
    peak = float(np.max(np.abs(y[_in_window(response)])))
    out = {"peak": peak}
    if inputs.steady is not None:
        t0, t1 = inputs.steady
        steady_state = response.steady_state
        steady = float(steady_state[dof]) if steady_state is not None else float("nan")
        steady = 0.0 if abs(steady) < NOISE_ANGLE else steady
        out["steady"] = steady
        reference, start, end = abs(steady), t0, t1
    else:
        steady, reference, start, end = 0.0, peak, inputs.input_end, float(t[-1])
    if peak < NOISE_ANGLE:
        out |= {"peak": 0.0, "settling": float("nan")}
        out |= {"overshoot": float("nan")} if inputs.steady is not None else {}
        return out, f"not excited: |{('pitch', 'roll')[dof - 1]}| < {NOISE_ANGLE:g} rad over the window"
    if not np.isfinite(steady):
        out |= {"settling": float("nan"), "overshoot": float("nan")}
        return out, "no static equilibrium under the constant input was found"
    if inputs.steady is not None:
        out["overshoot"] = (peak - reference) / reference if reference >= NOISE_ANGLE else float("nan")
        # a coordinate the input barely moves in steady state (|steady| << peak) settles relative to its swing
        reference = max(reference, peak - reference)
    span = (t >= start) & (t <= end)
    outside = np.flatnonzero(span & (np.abs(y - steady) > SETTLE_BAND * reference))
    last = float(t[outside[-1]]) if outside.size else start
    if last > end - SETTLE_CONFIRM:
        out["settling"] = float("nan")
        return out, (
            f"not inside the {SETTLE_BAND:.0%} band for the last {SETTLE_CONFIRM:g} s before {end:.3g} s "
            f"(last outside at {last:.3g} s)"
        )
    out["settling"] = max(0.0, last - start)
    return out, ""


def _in_window(response: TransientResponse) -> np.ndarray:
    """Which samples lie in the metric window (:attr:`TransientResponse.window`), shape (n,) bool."""
    if response.window is None:
        return np.ones(response.time.size, dtype=bool)
    return response.time <= response.window + 1e-9 * response.window  # s; the window's last sample included


def _quiet(value: float, floor: float) -> float:
    """``value`` (a peak), or 0 below the channel's noise ``floor``."""
    return 0.0 if value < floor else value


def _unsettled(response: TransientResponse) -> bool:
    return any(_settling(response, dof)[1].startswith("not inside") for dof in (1, 2))


TOUCHDOWN_WINDOW = 0.1
"""Time after a touchdown (s) over which its load peak is taken (or until the wheel lifts again)."""


def _contact_metrics(response: TransientResponse) -> tuple[dict[str, float], dict[str, str]]:
    inside = _in_window(response)
    end = float(response.time[inside][-1])
    load = response.tyre_load
    lifting = [f for f in response.airborne if f[1] <= end]
    if response.solver == "linear":
        lifted = np.flatnonzero(np.any(load[inside] <= 0.0, axis=1))
        lift_time = float(response.time[lifted[0]]) if lifted.size else float("nan")
    else:
        lift_time = min((lift for _, lift, _ in lifting), default=float("nan"))
    out = {
        "tyre_load_min": float(np.min(load[inside])),
        "tyre_load_max": float(np.max(load[inside])),
        "wheel_lift": float(np.isfinite(lift_time)),
        "lift_time": lift_time,
    }
    notes = {}
    if response.solver == "linear":
        if np.isfinite(lift_time):
            out["airborne_time"] = out["touchdown_load_peak"] = float("nan")
            notes["airborne_time"] = notes["touchdown_load_peak"] = (
                f"a tyre load reaches zero at {lift_time:.4g} s: the linear solver's tyres pull after "
                "it; use the nonlinear solver"
            )
        else:
            out["airborne_time"] = out["touchdown_load_peak"] = 0.0
        return out, notes
    t = response.time
    flights = tuple(lifting)  # the flights that start in the window (their touchdown may come after it)
    if any(np.isnan(touch) for _, _, touch in flights):
        out["airborne_time"] = float("nan")
        notes["airborne_time"] = "a wheel is still airborne at the end of the window"
    else:
        out["airborne_time"] = max((touch - lift for _, lift, touch in flights), default=0.0)
    peak = 0.0
    for wheel, _, touch in flights:
        if np.isnan(touch):
            continue
        later = [lift for w, lift, _ in response.airborne if w == wheel and lift > touch]
        until = min([touch + TOUCHDOWN_WINDOW, *later])
        window = (t >= touch) & (t <= until)
        if window.any():
            peak = max(peak, float(np.max(load[window, wheel])))
    out["touchdown_load_peak"] = peak
    return out, notes


@dataclass(frozen=True)
class TransientEvaluation:
    """Metrics of one manoeuvre and the reasons for any NaN among them.

    Attributes
    ----------
    metrics : dict of str -> float; keys and units in :data:`TRANSIENT_UNITS`
    notes : dict of str -> str; metric name -> why it is NaN (or why it cannot be trusted)
    """

    metrics: dict[str, float]
    notes: dict[str, str]


def evaluate_transient(response: TransientResponse) -> TransientEvaluation:
    """Scalar metrics of one manoeuvre, with the reasons for NaN values.

    ``pitch_* / roll_*`` (rad; rates ``*_rate_peak`` in rad/s): ``peak`` max ``|.|``; ``steady`` the static
    equilibrium under the constant input (manoeuvres with a constant-input interval); ``overshoot``
    ``(peak - |steady|) / |steady|``; ``settling`` the time after the input reaches its constant level (or,
    without one, after it ends) until the response stays within 5 % of the steady value (of the peak, about
    zero; a coordinate with ``|steady|`` below its swing ``peak - |steady|`` settles relative to the swing). A
    response that has not stayed inside the band for the last 0.5 s of its interval has a NaN settling time
    (:func:`simulate` first extends the window where it can); the steady value is exact whatever the window,
    so the overshoot stays defined. ``travel_peak`` (m);
    ``tyre_load_min`` / ``tyre_load_max`` (N) over the corners; ``wheel_lift`` 1 if a tyre load reached zero
    and ``lift_time`` when it first did (s, NaN if never); ``airborne_time`` the longest flight of a wheel (s)
    and ``touchdown_load_peak`` the largest tyre load within 0.1 s after a touchdown (N), both 0 without
    lift-off and NaN from the linear solver when a wheel lifts. For each patient channel (Wk pelvis vertical,
    Wj head vertical, Wd longitudinal and lateral, ISO 2631-1): ``*_rms`` weighted RMS over the event,
    ``*_mtvv`` the maximum transient vibration value (largest 1 s running RMS) and ``*_vdv`` the vibration dose
    value ``(int a_w^4 dt)^(1/4)`` (m/s^1.75), and ``*_peak`` the largest unweighted ``|a|`` (m/s^2).

    Every metric but the settling time (and the steady value) spans the response's metric window,
    ``window`` (s, :attr:`TransientResponse.window`): the manoeuvre's own duration, the same for every design,
    also when :func:`simulate` ran longer for the settling time; a flight counts if it lifts in the window.
    A channel that the manoeuvre does not excite (below its :data:`NOISE` floor) has peaks, RMS, VDV and MTVV 0
    and a NaN settling time and overshoot, each with a note that says so.
    """
    h = response.time[1] - response.time[0]
    inside = _in_window(response)
    out: dict[str, float] = {}
    notes: dict[str, str] = {}
    for dof, prefix in ((1, "pitch"), (2, "roll")):
        values, reason = _settling(response, dof)
        out |= {f"{prefix}_{k}": v for k, v in values.items()}
        if reason:
            notes |= {f"{prefix}_{k}": reason for k, v in values.items() if np.isnan(v)}
            if reason.startswith("not excited"):
                notes[f"{prefix}_peak"] = reason
    for dof, prefix in ((1, "pitch"), (2, "roll")):
        rate = float(np.max(np.abs(response.velocity[inside, dof])))
        out[f"{prefix}_rate_peak"] = _quiet(rate, NOISE["rate"])
        if rate < NOISE["rate"]:
            notes[f"{prefix}_rate_peak"] = f"not excited: |{prefix} rate| < {NOISE['rate']:g} rad/s over the window"
    travel = float(np.max(np.abs(response.travel[inside])))
    out["travel_peak"] = _quiet(travel, NOISE["travel"])
    if travel < NOISE["travel"]:
        notes["travel_peak"] = f"not excited: |travel| < {NOISE['travel']:g} m over the window"
    contact, contact_notes = _contact_metrics(response)
    out |= contact
    notes |= contact_notes
    for name, weighting in PATIENT_CHANNELS.items():
        a = response.patient[name][inside]
        metrics = iso_metrics(a, h, weighting)
        if metrics["peak"] < NOISE["acceleration"]:
            metrics = dict.fromkeys(metrics, 0.0)
            notes |= {
                f"{name}_{m}": f"not excited: |a| < {NOISE['acceleration']:g} m/s^2 over the window" for m in metrics
            }
        out |= {f"{name}_{metric}": value for metric, value in metrics.items()}
    out["window"] = float(response.time[inside][-1])
    return TransientEvaluation(out, notes)


def transient_metrics(response: TransientResponse) -> dict[str, float]:
    """The metrics of :func:`evaluate_transient` (its docstring defines them), without the notes."""
    return evaluate_transient(response).metrics


PATIENT_CHANNELS = {"pelvis_vertical": "Wk", "head_vertical": "Wj", "longitudinal": "Wd", "lateral": "Wd"}


def iso_metrics(acceleration: np.ndarray, step: float, weighting: str) -> dict[str, float]:
    """ISO 2631-1 evaluation of an acceleration history (m/s^2, uniform ``step`` s, from rest).

    Returns ``peak`` (largest unweighted ``|a|``, m/s^2), ``rms`` (weighted RMS over the history, m/s^2),
    ``mtvv`` (maximum transient vibration value: the largest running RMS with a 1 s rectangular window,
    m/s^2) and ``vdv`` (vibration dose value ``(int a_w^4 dt)^(1/4)``, m/s^1.75). The weighting is
    :func:`model.iso2631.weighted_history` (exact analogue gain and phase at every frequency).
    """
    aw = weighted_history(acceleration, step, weighting)
    window = max(1, round(1.0 / step))
    squares = aw**2
    if aw.size > window:
        csum = np.concatenate([[0.0], np.cumsum(squares)])
        running = (csum[window:] - csum[:-window]) / window
    else:
        running = squares.mean()[None]
    return {
        "peak": float(np.max(np.abs(acceleration))),
        "rms": float(np.sqrt(np.mean(squares))),
        "mtvv": float(np.sqrt(np.max(running))),
        "vdv": float((np.sum(squares**2) * step) ** 0.25),
    }


TRANSIENT_UNITS = {
    "pitch_peak": "rad",
    "pitch_steady": "rad",
    "pitch_overshoot": "1",
    "pitch_settling": "s",
    "roll_peak": "rad",
    "roll_steady": "rad",
    "roll_overshoot": "1",
    "roll_settling": "s",
    "pitch_rate_peak": "rad/s",
    "roll_rate_peak": "rad/s",
    "travel_peak": "m",
    "tyre_load_min": "N",
    "tyre_load_max": "N",
    "wheel_lift": "1",
    "lift_time": "s",
    "airborne_time": "s",
    "touchdown_load_peak": "N",
    "window": "s",
} | {
    f"{c}_{m}": u
    for c in ("pelvis_vertical", "head_vertical", "longitudinal", "lateral")
    for m, u in (("peak", "m/s^2"), ("rms", "m/s^2"), ("mtvv", "m/s^2"), ("vdv", "m/s^1.75"))
}
"""Units of :func:`transient_metrics`' keys (steady and overshoot exist for manoeuvres with a constant-input
interval)."""


def metric_names(manoeuvre: Manoeuvre) -> tuple[str, ...]:
    """The keys :func:`transient_metrics` returns for ``manoeuvre`` (steady-state ones only where its input
    has a constant interval)."""
    steady = manoeuvre.inputs(3.0).steady is not None
    skip = () if steady else ("_steady", "_overshoot")
    return tuple(k for k in TRANSIENT_UNITS if not k.endswith(skip))
