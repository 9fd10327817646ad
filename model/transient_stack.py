"""Linear manoeuvres of a stack of designs at once: the metrics of :func:`model.transient.transient_metrics`
(:func:`~model.transient.simulate` with the linear solver) for every design of a chunk.

A stack shares one vehicle geometry (:mod:`model.batch`), so it shares the manoeuvre's inputs, its loads and
the gravity stiffness that comes with them; what differs are the matrices. The designs' state matrices are
formed in one batched solve and eigen-decomposed in one batched ``numpy.linalg.eig``; each mode's first-order
hold recursion (:func:`model.transient.modal_step_response`) runs for every design and mode in one compiled
loop (:func:`model.compiled.first_order_hold`); the histories, the ISO 2631-1 weighting (one FFT over every
design's channel) and the metrics are array operations over the stack. The per-design path keeps only the
modes with ``Im lambda >= 0`` and doubles the pairs' real parts; here every mode is kept and the real part
of the sum taken (the same number, to rounding), so that every design has the same shape.

:func:`linear_metrics_stack` follows :func:`~model.transient.simulate` (the window is extended for designs
that have not settled, on the same rule, design by design) and :func:`~model.transient.evaluate_transient`
(the same windows, noise floors and definitions) step for step; it returns the metrics without the notes
(the per-design path gives those).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .comfort import ComfortPoint
from .constants import N_DOF
from .iso2631 import weighted_history
from .manoeuvres import Manoeuvre, ManoeuvreInput
from .statics import body_loads
from .transient import (
    MAX_EXTENSIONS,
    NOISE,
    NOISE_ANGLE,
    PATIENT_CHANNELS,
    SETTLE_BAND,
    SETTLE_CONFIRM,
    manoeuvre_loads,
    metric_names,
    patient_accelerations,
)
from .vehicle import Vehicle, corner_deflection_matrix, static_tyre_load

__all__ = ["STACK_BLOCK", "linear_metrics_stack"]

STACK_BLOCK = 16
"""Designs simulated together (the histories of a block are held at once: a few MB per design)."""


@dataclass(frozen=True)
class _Histories:
    """The linear responses of a block of designs on one grid, channel by channel (the last axis is time):
    displacements (n, 7, k), pitch and roll rates (n, 2, k), travel (n, 4, k), tyre loads (n, 4, k), patient
    channels (n, k) and the steady states (n, 7) or None."""

    inputs: ManoeuvreInput
    x: np.ndarray
    rate: np.ndarray
    travel: np.ndarray
    load: np.ndarray
    patient: dict[str, np.ndarray]
    steady_state: np.ndarray | None


def _simulate(
    vehicle: Vehicle,
    mass: np.ndarray,
    damping: np.ndarray,
    stiffness: np.ndarray,
    road_input: np.ndarray,
    manoeuvre: Manoeuvre,
    comfort: ComfortPoint,
) -> _Histories:
    """:func:`model.transient.simulate_linear` of a stack (matrices (n, 7, 7), ``road_input`` (7, 4))."""
    from .compiled import modal_outputs  # here, not at import: numba takes a while to import

    n = mass.shape[0]
    inputs = manoeuvre.inputs(vehicle.wheelbase)
    load, gravity = manoeuvre_loads(vehicle, inputs)  # load: for the steady state
    # the loads are linear in the two accelerations: the inputs (a_x, a_y, road), (k, 6), and their map to the
    # loads and road of model.transient._state_model, (11, 6)
    u = np.column_stack([inputs.deceleration, inputs.lateral, inputs.road])
    spread = np.zeros((N_DOF + 4, 6))
    spread[:N_DOF, :2] = np.column_stack([body_loads(vehicle, 1.0, 0.0)[0], body_loads(vehicle, 0.0, 1.0)[0]])
    spread[N_DOF:, 2:] = np.eye(4)
    step = inputs.time[1] - inputs.time[0]
    # the state model of model.transient._state_model, stacked
    a = np.zeros((n, 2 * N_DOF, 2 * N_DOF))
    a[:, :N_DOF, N_DOF:] = np.eye(N_DOF)
    a[:, N_DOF:, :N_DOF] = -np.linalg.solve(mass, stiffness + gravity)
    a[:, N_DOF:, N_DOF:] = -np.linalg.solve(mass, damping)
    b = np.zeros((n, 2 * N_DOF, N_DOF + 4))
    b[:, N_DOF:, :N_DOF] = np.linalg.inv(mass)
    b[:, N_DOF:, N_DOF:] = np.linalg.solve(mass, np.broadcast_to(road_input, (n, N_DOF, 4)))
    b = b @ spread  # (n, 14, 6)
    # the outputs read: the displacements, the pitch and roll rates, the body's accelerations (heave, pitch,
    # roll; their input part added below)
    rows = [*range(N_DOF), N_DOF + 1, N_DOF + 2]
    select = np.broadcast_to(np.eye(2 * N_DOF)[rows], (n, len(rows), 2 * N_DOF))
    c = np.concatenate([select, a[:, N_DOF : N_DOF + 3]], axis=1)
    # modal_step_response: the modes with Im lambda >= 0, a pair's member counted twice (its real part)
    lam, right = np.linalg.eig(a)
    modal_input = np.linalg.solve(right, b.astype(complex))
    output = c @ right
    kept = lam.imag >= 0
    order = np.argsort(~kept, axis=1, kind="stable")  # each design's kept modes first
    lam = np.take_along_axis(lam, order, 1)
    modal_input = np.take_along_axis(modal_input, order[..., None], 1)
    output = np.take_along_axis(output, order[:, None, :], 2) * np.where(lam.imag > 0, 2.0, 1.0)[:, None, :]
    e = np.exp(lam * step)
    beta1 = (e - 1.0) / (lam**2 * step) - 1.0 / lam
    beta0 = (e - 1.0) / lam - beta1
    y = modal_outputs(e, beta0, beta1, modal_input, np.ascontiguousarray(output), kept.sum(axis=1), u)
    x, rate = y[:, :N_DOF], y[:, N_DOF : N_DOF + 2]
    acc = y[:, N_DOF + 2 :] + b[:, N_DOF : N_DOF + 3] @ u.T  # heave, pitch, roll accelerations
    travel = corner_deflection_matrix(vehicle) @ x
    tyre = static_tyre_load(vehicle)[:, None] + vehicle.tyre_rate * (inputs.road.T[None] - x[:, 3:])
    patient = patient_accelerations(acc, x, inputs, comfort)
    steady = None
    if inputs.steady is not None:
        i = int(np.searchsorted(inputs.time, 0.5 * (inputs.steady[0] + inputs.steady[1])))
        rhs = load[i] + road_input @ inputs.road[i]
        steady = np.linalg.solve(stiffness + gravity, np.broadcast_to(rhs, (n, N_DOF))[..., None])[..., 0]
    return _Histories(inputs, x, rate, travel, tyre, patient, steady)


def _max_abs(values: np.ndarray, k: int) -> np.ndarray:
    """Largest ``|value|`` of each design over the first ``k`` samples: values (n, k) or (n, m, k) -> (n,)."""
    part = values[..., :k]
    return np.maximum(part.max(axis=-1), -part.min(axis=-1)).reshape(values.shape[0], -1).max(axis=1)


def _settling(h: _Histories, dof: int, k: int) -> dict[str, np.ndarray]:
    """:func:`model.transient._settling` of every design, its peak over the first ``k`` samples: peak, steady,
    overshoot, settling of ``dof`` and ``unsettled`` (the reason "not inside the band"), shapes (n,)."""
    t, inputs = h.inputs.time, h.inputs
    y = h.x[:, dof]
    n = y.shape[0]
    peak = _max_abs(y, k)
    out = {"peak": peak}
    if inputs.steady is not None:
        t0, t1 = inputs.steady
        steady = h.steady_state[:, dof].copy()
        steady[np.abs(steady) < NOISE_ANGLE] = 0.0
        out["steady"] = steady
        reference, start, end = np.abs(steady), t0, t1
    else:
        steady, reference, start, end = np.zeros(n), peak, inputs.input_end, float(t[-1])
    quiet = peak < NOISE_ANGLE
    measured = ~quiet & np.isfinite(steady)
    out["peak"] = np.where(quiet, 0.0, peak)
    if inputs.steady is not None:
        with np.errstate(divide="ignore", invalid="ignore"):
            overshoot = np.where(reference >= NOISE_ANGLE, (peak - reference) / reference, np.nan)
        out["overshoot"] = np.where(measured, overshoot, np.nan)
        reference = np.maximum(reference, peak - reference)
    span = np.flatnonzero((t >= start) & (t <= end))
    lo, hi = (int(span[0]), int(span[-1]) + 1) if span.size else (0, 0)
    with np.errstate(invalid="ignore"):
        outside = np.abs(y[:, lo:hi] - steady[:, None]) > SETTLE_BAND * reference[:, None]
    any_out = outside.any(axis=1)
    last_index = lo + outside.shape[1] - 1 - np.argmax(outside[:, ::-1], axis=1)
    last = np.where(any_out, t[np.minimum(last_index, t.size - 1)], start)
    unsettled = measured & (last > end - SETTLE_CONFIRM)
    out["settling"] = np.where(measured & ~unsettled, np.maximum(0.0, last - start), np.nan)
    out["unsettled"] = unsettled
    return out


def _iso(a: np.ndarray, step: float, weighting: str) -> dict[str, np.ndarray]:
    """:func:`model.transient.iso_metrics` of every design's history ``a`` (n, k)."""
    aw = weighted_history(a, step, weighting)
    window = max(1, round(1.0 / step))
    squares = aw**2
    if aw.shape[1] > window:
        csum = np.concatenate([np.zeros((a.shape[0], 1)), np.cumsum(squares, axis=1)], axis=1)
        running = (csum[:, window:] - csum[:, :-window]) / window
    else:
        running = squares.mean(axis=1)[:, None]
    return {
        "peak": np.max(np.abs(a), axis=1),
        "rms": np.sqrt(np.mean(squares, axis=1)),
        "mtvv": np.sqrt(np.max(running, axis=1)),
        "vdv": (np.sum(squares**2, axis=1) * step) ** 0.25,
    }


def _metrics(h: _Histories, window: float) -> dict[str, np.ndarray]:
    """:func:`model.transient.evaluate_transient`'s metrics of linear responses whose metric window is
    ``window`` (s)."""
    t = h.inputs.time
    step = t[1] - t[0]
    k = int(np.count_nonzero(t <= window + 1e-9 * window))  # the window: the first k samples
    out: dict[str, np.ndarray] = {}
    for dof, prefix in ((1, "pitch"), (2, "roll")):
        values = _settling(h, dof, k)
        del values["unsettled"]
        out |= {f"{prefix}_{name}": v for name, v in values.items()}
    for j, prefix in enumerate(("pitch", "roll")):
        rate = _max_abs(h.rate[:, j], k)
        out[f"{prefix}_rate_peak"] = np.where(rate < NOISE["rate"], 0.0, rate)
    travel = _max_abs(h.travel, k)
    out["travel_peak"] = np.where(travel < NOISE["travel"], 0.0, travel)
    load = h.load[..., :k]
    out["tyre_load_min"] = load.min(axis=(1, 2))
    out["tyre_load_max"] = load.max(axis=(1, 2))
    lifted = np.any(load <= 0.0, axis=1)  # (n, k)
    lift = lifted.any(axis=1)
    out["lift_time"] = np.where(lift, t[np.argmax(lifted, axis=1)], np.nan)
    out["wheel_lift"] = lift.astype(float)
    out["airborne_time"] = out["touchdown_load_peak"] = np.where(lift, np.nan, 0.0)
    for name, weighting in PATIENT_CHANNELS.items():
        metrics = _iso(h.patient[name][:, :k], step, weighting)
        quiet = metrics["peak"] < NOISE["acceleration"]
        out |= {f"{name}_{m}": np.where(quiet, 0.0, value) for m, value in metrics.items()}
    out["window"] = np.full(h.x.shape[0], float(t[k - 1]))
    return out


def linear_metrics_stack(
    vehicle: Vehicle,
    mass: np.ndarray,
    damping: np.ndarray,
    stiffness: np.ndarray,
    road_input: np.ndarray,
    manoeuvre: Manoeuvre,
    comfort: ComfortPoint | None = None,
    *,
    settle: bool = True,
) -> dict[str, np.ndarray]:
    """:func:`model.transient.transient_metrics` of ``simulate(model, manoeuvre, comfort, solver="linear",
    settle=settle)`` for each design of a stack sharing ``vehicle`` (its geometry, masses and tyres).

    Parameters
    ----------
    vehicle : Vehicle; the stack's geometry (the manoeuvre's inputs and loads, the tyres, the corners)
    mass, damping, stiffness : numpy.ndarray, shape (n, 7, 7); the designs' total matrices (SI)
    road_input : numpy.ndarray, shape (7, 4), N/m; the same for every design
    manoeuvre : Manoeuvre
    comfort : ComfortPoint, optional; stretcher points of the patient channels (default stretcher)
    settle : bool; extend the window of a design that has not settled (:func:`model.transient.simulate`)

    Returns
    -------
    dict of str -> numpy.ndarray, shape (n,)
        The keys of :func:`model.transient.metric_names` (units in :data:`model.transient.TRANSIENT_UNITS`).
    """
    comfort = comfort or ComfortPoint(kind="stretcher")
    n = mass.shape[0]
    out = {k: np.full(n, np.nan) for k in metric_names(manoeuvre)}
    for lo in range(0, n, STACK_BLOCK):
        rows = np.arange(lo, min(n, lo + STACK_BLOCK))
        _block(vehicle, mass, damping, stiffness, road_input, manoeuvre, comfort, settle, rows, out)
    return out


def _block(vehicle, mass, damping, stiffness, road_input, manoeuvre, comfort, settle, rows, out) -> None:
    """Metrics of the designs ``rows`` into ``out`` (:func:`linear_metrics_stack`)."""

    def run(which: np.ndarray, man: Manoeuvre) -> _Histories:
        return _simulate(vehicle, mass[which], damping[which], stiffness[which], road_input, man, comfort)

    h = run(rows, manoeuvre)
    window = float(h.inputs.time[-1])  # the manoeuvre's own window: every design's metrics span it
    pending = [(rows, h)]  # histories, by the designs they hold
    todo = rows
    for _ in range(MAX_EXTENSIONS):
        if not settle:
            break
        every = h.inputs.time.size  # simulate checks the whole history
        unsettled = _settling(h, 1, every)["unsettled"] | _settling(h, 2, every)["unsettled"]
        if not unsettled.any():
            break
        longer = manoeuvre.extended(float(h.inputs.time[-1] - h.inputs.input_end))
        if longer is None:
            break
        manoeuvre = longer
        todo = todo[unsettled]
        h = run(todo, manoeuvre)
        pending.append((todo, h))
    done = np.zeros(mass.shape[0], dtype=bool)
    for which, histories in reversed(pending):  # the longest window a design reached counts
        metrics = _metrics(histories, window)
        keep = ~done[which]
        for k in out:
            out[k][which[keep]] = metrics[k][keep]
        done[which] = True
