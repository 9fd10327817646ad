"""Time-domain responses to manoeuvres: an exact linear solver and the nonlinear gas-spring PR-IHPS.

Loads are those of :func:`model.statics.body_loads` (braking through the CG height, cornering through the
roll arm, the link load transfer, gravity); the road enters through the tyres.

``simulate_linear`` solves the linear model exactly for inputs linear between samples (first-order hold):
each mode obeys ``q' = lambda q + w(t)``, so ``q_{k+1} = e^{lambda h} q_k + beta_0 w_k + beta_1 w_{k+1}``,
a first-order recursion run by :func:`scipy.signal.lfilter`. ``simulate_nonlinear`` integrates the model
with each circuit's gas pressure instead of the linearised accumulator stiffness
(``scipy.integrate.solve_ivp``); valves and everything else stay linear, as in the linear model. Both use the
accumulators' *ride* gas law (``Accumulator.ride_index`` about the isothermally charged working point), so
they agree as the inputs vanish, at any index.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.integrate import solve_ivp
from scipy.signal import bilinear, lfilter, sosfilt

from .comfort import ComfortPoint
from .constants import N_DOF
from .errors import IntegrationFailed
from .iso2631 import WEIGHTINGS
from .manoeuvres import Manoeuvre, ManoeuvreInput
from .statics import body_loads, gas_spring_force, gas_spring_split
from .system import LinearModel
from .vehicle import Vehicle, corner_deflection_matrix, static_tyre_load

__all__ = [
    "TRANSIENT_UNITS",
    "TransientResponse",
    "iso_metrics",
    "manoeuvre_loads",
    "metric_names",
    "modal_step_response",
    "simulate",
    "simulate_linear",
    "simulate_nonlinear",
    "transient_metrics",
    "weighted_history",
]


@dataclass(frozen=True)
class TransientResponse:
    """Histories of one manoeuvre.

    Attributes
    ----------
    time : shape (n,), s
    displacement, velocity, acceleration : shape (n, 7); coordinates and their rates (SI)
    travel : shape (n, 4); suspension deflection change from static, m (positive extension)
    tyre_load : shape (n, 4); total vertical tyre load (static plus dynamic), N
    patient : dict of name -> shape (n,); acceleration at the stretcher points, m/s^2
    inputs : ManoeuvreInput
    solver : {"linear", "nonlinear"}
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

    @property
    def wheel_lift(self) -> bool:
        """Whether any tyre load reached zero."""
        return bool(np.any(self.tyre_load <= 0.0))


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


def _state_model(model: LinearModel, gravity: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = N_DOF
    k = model.stiffness + gravity
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -np.linalg.solve(model.mass, k)
    a[n:, n:] = -np.linalg.solve(model.mass, model.damping)
    b = np.zeros((2 * n, n + 4))
    b[n:, :n] = np.linalg.inv(model.mass)
    b[n:, n:] = np.linalg.solve(model.mass, model.road_input)
    return a, b, k


def _response(
    model: LinearModel,
    inputs: ManoeuvreInput,
    x: np.ndarray,
    v: np.ndarray,
    acc: np.ndarray,
    comfort: ComfortPoint,
    solver: str,
) -> TransientResponse:
    vehicle = model.vehicle
    travel = x @ corner_deflection_matrix(vehicle).T
    dynamic = vehicle.tyre_rate * (inputs.road - x[:, 3:])  # compression positive
    load = static_tyre_load(vehicle)[None, :] + dynamic
    patient = {}
    for name, px in (("pelvis", comfort.pelvis_x), ("head", comfort.head_x)):
        patient[f"{name}_vertical"] = acc[:, 0] - px * acc[:, 1] + comfort.lateral_y * acc[:, 2]
    patient["longitudinal"] = -inputs.deceleration + comfort.height * acc[:, 1]
    patient["lateral"] = inputs.lateral - comfort.height * acc[:, 2]
    return TransientResponse(inputs.time, x, v, acc, travel, load, patient, inputs, solver)


def simulate_linear(model: LinearModel, manoeuvre: Manoeuvre, comfort: ComfortPoint | None = None) -> TransientResponse:
    """Exact linear response to ``manoeuvre`` (module docstring)."""
    comfort = comfort or ComfortPoint(kind="stretcher")
    inputs = manoeuvre.inputs(model.vehicle.wheelbase)
    load, gravity = manoeuvre_loads(model.vehicle, inputs)
    a, b, _ = _state_model(model, gravity)
    u = np.hstack([load, inputs.road])
    h = inputs.time[1] - inputs.time[0]
    state = modal_step_response(a, b, u, h)
    deriv = state @ a.T + u @ b.T
    return _response(model, inputs, state[:, :N_DOF], state[:, N_DOF:], deriv[:, N_DOF:], comfort, "linear")


def simulate_nonlinear(
    model: LinearModel,
    manoeuvre: Manoeuvre,
    comfort: ComfortPoint | None = None,
    *,
    rtol: float = 1e-8,
    atol: float = 1e-11,
) -> TransientResponse:
    """Response with the PR-IHPS accumulators' polytropic gas law (module docstring); an ACS model is linear
    and is solved the same way for comparison.

    Raises
    ------
    ValueError
        If an accumulator bottoms out or the integration fails.
    """
    comfort = comfort or ComfortPoint(kind="stretcher")
    vehicle = model.vehicle
    inputs = manoeuvre.inputs(vehicle.wheelbase)
    load, gravity = manoeuvre_loads(vehicle, inputs)
    t = inputs.time
    h = t[1] - t[0]
    n = N_DOF
    m_inv = np.linalg.inv(model.mass)
    k_base, g = gas_spring_split(model)
    k_base = k_base + gravity
    index = model.prihps.accumulator.ride_index if model.prihps is not None else 1.0  # the ride gas law
    u_ext = load + inputs.road @ model.road_input.T

    def forcing(time: float) -> np.ndarray:
        i = min(int(time / h), t.size - 2)
        s = (time - t[i]) / h
        return (1.0 - s) * u_ext[i] + s * u_ext[i + 1]

    def rhs(time: float, y: np.ndarray) -> np.ndarray:
        x, v = y[:n], y[n:]
        f = forcing(time) - k_base @ x - model.damping @ v + gas_spring_force(model, g, x, index)
        return np.concatenate([v, m_inv @ f])

    sol = solve_ivp(
        rhs, (t[0], t[-1]), np.zeros(2 * n), t_eval=t, method="DOP853", rtol=rtol, atol=atol, max_step=max(h, 1e-3) * 5
    )
    if not sol.success or not np.all(np.isfinite(sol.y)):
        raise IntegrationFailed(f"the nonlinear integration failed: {sol.message or 'an accumulator bottomed out'}")
    y = sol.y.T
    acc = np.array([rhs(ti, yi)[n:] for ti, yi in zip(t, y, strict=True)])
    return _response(model, inputs, y[:, :n], y[:, n:], acc, comfort, "nonlinear")


def simulate(
    model: LinearModel, manoeuvre: Manoeuvre, comfort: ComfortPoint | None = None, *, solver: str = "linear"
) -> TransientResponse:
    """:func:`simulate_linear` or :func:`simulate_nonlinear`."""
    if solver == "linear":
        return simulate_linear(model, manoeuvre, comfort)
    if solver == "nonlinear":
        return simulate_nonlinear(model, manoeuvre, comfort)
    raise ValueError(f"unknown solver {solver!r}; expected 'linear' or 'nonlinear'")


@lru_cache(maxsize=64)
def _weighting_sos(name: str, step: float) -> np.ndarray:
    """Second-order sections of an ISO 2631-1 weighting discretised at ``step`` (bilinear, per stage)."""
    f1, f2, f3, f4, q4, f5, q5, f6, q6 = WEIGHTINGS[name]
    w1, w2 = 2 * np.pi * f1, 2 * np.pi * f2
    stages = [([1.0, 0.0, 0.0], [1.0, np.sqrt(2) * w1, w1**2]), ([0.0, 0.0, w2**2], [1.0, np.sqrt(2) * w2, w2**2])]
    if f3 is not None:
        w3, w4 = 2 * np.pi * f3, 2 * np.pi * f4
        stages.append(([0.0, w4**2 / w3, w4**2], [1.0, w4 / q4, w4**2]))
    if f5 is not None:
        w5, w6 = 2 * np.pi * f5, 2 * np.pi * f6
        stages.append(
            (
                [
                    1.0 * w6**2 / w5**2 * (w5 / w6) ** 2,
                    w5 / q5 * w6**2 / w5**2 * (w5 / w6) ** 2,
                    w6**2 * (w5 / w6) ** 2,
                ],
                [1.0, w6 / q6, w6**2],
            )
        )
    sos = []
    for num, den in stages:
        b, a = bilinear(num, den, fs=1.0 / step)
        sos.append(np.concatenate([np.pad(b, (3 - len(b), 0)), np.pad(a, (3 - len(a), 0))]))
    return np.array(sos)


def weighted_history(signal: np.ndarray, step: float, weighting: str) -> np.ndarray:
    """ISO 2631-1 frequency-weighted time history: the Annex A filter, each stage discretised with the bilinear
    transform at ``step`` (s), applied from rest."""
    if weighting not in WEIGHTINGS:
        raise ValueError(f"unknown ISO 2631-1 weighting {weighting!r}; expected one of {sorted(WEIGHTINGS)}")
    return sosfilt(_weighting_sos(weighting, float(step)), signal)


def _step_metrics(t: np.ndarray, y: np.ndarray, inputs: ManoeuvreInput, prefix: str) -> dict[str, float]:
    peak = float(np.max(np.abs(y)))
    out = {f"{prefix}_peak": peak}
    if inputs.steady is not None:
        t0, t1 = inputs.steady
        window = (t >= max(t0, t1 - 0.5)) & (t <= t1)
        steady = float(np.mean(y[window]))
        out[f"{prefix}_steady"] = steady
        out[f"{prefix}_overshoot"] = (peak - abs(steady)) / abs(steady) if steady != 0 else float("nan")
        reference = abs(steady)
        start = t0
        band = np.abs(y - steady) > 0.05 * reference
        span = (t >= start) & (t <= t1)
    else:
        reference = peak
        start = inputs.input_end
        band = np.abs(y) > 0.05 * reference
        span = t >= start
    outside = np.flatnonzero(band & span)
    out[f"{prefix}_settling"] = float(max(0.0, t[outside[-1]] - start)) if outside.size else 0.0
    return out


def transient_metrics(response: TransientResponse) -> dict[str, float]:
    """Scalar metrics of one manoeuvre.

    ``pitch_* / roll_*`` (rad; rates ``*_rate_peak`` in rad/s): ``peak`` max |.|; ``steady`` the mean over the
    last 0.5 s of the constant-input interval; ``overshoot`` ``(peak - |steady|) / |steady|``; ``settling`` the
    time after the input reaches its constant level (or, without one, after it ends) until the response stays
    within 5 % of the steady value (of the peak). ``travel_peak`` (m) and ``tyre_load_min`` (N) over the
    corners; ``wheel_lift`` 1 if a tyre load reached zero. For each patient channel (Wk pelvis vertical, Wj head
    vertical, Wd longitudinal and lateral, ISO 2631-1): ``*_rms`` weighted RMS over the event, ``*_mtvv`` the
    maximum transient vibration value (largest 1 s running RMS) and ``*_vdv`` the vibration dose value
    ``(int a_w^4 dt)^(1/4)`` (m/s^1.75), and ``*_peak`` the largest unweighted |a| (m/s^2).
    """
    t, inputs = response.time, response.inputs
    h = t[1] - t[0]
    out: dict[str, float] = {}
    out |= _step_metrics(t, response.displacement[:, 1], inputs, "pitch")
    out |= _step_metrics(t, response.displacement[:, 2], inputs, "roll")
    out["pitch_rate_peak"] = float(np.max(np.abs(response.velocity[:, 1])))
    out["roll_rate_peak"] = float(np.max(np.abs(response.velocity[:, 2])))
    out["travel_peak"] = float(np.max(np.abs(response.travel)))
    out["tyre_load_min"] = float(np.min(response.tyre_load))
    out["wheel_lift"] = float(response.wheel_lift)
    for name, weighting in PATIENT_CHANNELS.items():
        for metric, value in iso_metrics(response.patient[name], h, weighting).items():
            out[f"{name}_{metric}"] = value
    return out


PATIENT_CHANNELS = {"pelvis_vertical": "Wk", "head_vertical": "Wj", "longitudinal": "Wd", "lateral": "Wd"}


def iso_metrics(acceleration: np.ndarray, step: float, weighting: str) -> dict[str, float]:
    """ISO 2631-1 evaluation of an acceleration history (m/s^2, uniform ``step`` s).

    Returns ``peak`` (largest unweighted |a|, m/s^2), ``rms`` (weighted RMS over the history, m/s^2),
    ``mtvv`` (maximum transient vibration value: the largest running RMS with a 1 s rectangular window,
    m/s^2) and ``vdv`` (vibration dose value ``(int a_w^4 dt)^(1/4)``, m/s^1.75).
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
    "wheel_lift": "1",
} | {
    f"{c}_{m}": u
    for c in ("pelvis_vertical", "head_vertical", "longitudinal", "lateral")
    for m, u in (("peak", "m/s^2"), ("rms", "m/s^2"), ("mtvv", "m/s^2"), ("vdv", "m/s^1.75"))
}
"""Units of :func:`transient_metrics`' keys (steady, overshoot and settling exist for manoeuvres with a
constant-input interval)."""


def metric_names(manoeuvre: Manoeuvre) -> tuple[str, ...]:
    """The keys :func:`transient_metrics` returns for ``manoeuvre`` (steady-state ones only where its input
    has a constant interval)."""
    steady = manoeuvre.inputs(3.0).steady is not None
    skip = () if steady else ("_steady", "_overshoot")
    return tuple(k for k in TRANSIENT_UNITS if not k.endswith(skip))
