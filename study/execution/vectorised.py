"""Vectorised evaluation of a chunk of design vectors (all of them at once, as stacked matrices): the same outputs as
:meth:`study.campaign.design.DesignContext.evaluate`, design by design, at a fraction of the cost.

The vectors map to stacked matrices (:mod:`model.batch`) without building a dataclass per design: each value
is checked once, vectorised, against the interval its dataclass field declares (and the cross-field rules:
mean pressure above pre-charge, two different chamber areas, a cylinder that fits its declared bore). The
state matrices are formed in one batched solve and eigen-decomposed in one batched ``numpy.linalg.eig``, each
design is labelled (:func:`model.modal.decompose_stack`),
the random-road indexes come from :meth:`model.Evaluator.evaluate_stack` and the static handling from a
vectorised Newton iteration (:func:`model.batch.statics_stack`).

Failures keep the per-design semantics exactly: a design that fails a check, whose modal decomposition
raises a :class:`model.errors.ModelError`, or whose gas-law equilibrium the iteration does not find, is
evaluated by :meth:`~study.campaign.design.DesignContext.evaluate` itself, which records its error (or raises, for a
programming error) as it always does.
"""

from __future__ import annotations

import numpy as np

from model import Accumulator, Cylinder, Vehicle
from model.batch import (
    AccumulatorStack,
    MatrixStack,
    accumulator_stack,
    conventional_stack,
    field_ok,
    interconnected_stack,
    state_space_stack,
    statics_stack,
)
from model.hydraulics import PRIHPS
from model.modal import decompose_stack
from model.transient import metric_names
from model.transient_stack import linear_metrics_stack

from ..campaign.design import ACCUMULATOR_FIELDS, FAILURES, VALVE_FIELDS, VEHICLE_FIELDS, DesignContext

__all__ = ["evaluate_designs", "vectorisable"]


def vectorisable(ctx: DesignContext) -> bool:
    """Whether :func:`evaluate_designs` evaluates ``ctx``'s designs as a stack: linear manoeuvres only
    (:func:`model.transient_stack.linear_metrics_stack`; the gas-law simulations are per design)."""
    linear = all(solver == "linear" for _, solver, _ in ctx.manoeuvres)
    return linear and ctx.base.suspension in ("acs", "apr_ihps")


def evaluate_designs(ctx: DesignContext, xs: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """All outputs of the designs ``xs`` (n, n_var) in ``ctx.columns`` order, and their error messages ("" if
    none), equal to ``[ctx.evaluate(x) for x in xs]`` to rounding.

    Parameters
    ----------
    ctx : DesignContext
    xs : numpy.ndarray, shape (n, n_var); values of ``ctx.variables`` in their units

    Returns
    -------
    values : numpy.ndarray, shape (n, n_out)
    errors : list of str, length n
    """
    xs = np.asarray(xs, dtype=float).reshape(len(xs), len(ctx.variables))
    n = len(xs)
    values = np.full((n, len(ctx.columns)), np.nan)
    errors = [""] * n
    if not n:
        return values, errors
    if not vectorisable(ctx):
        for i, x in enumerate(xs):
            values[i], errors[i] = ctx.evaluate(x)
        return values, errors
    if ctx.scenarios:
        return _scenario_designs(ctx, xs, values, errors)
    stack, capacity, valid = _stack(ctx, ctx.start_vehicle, ctx.start_prihps, xs)
    ok = np.flatnonzero(valid)
    if ok.size:
        values[ok], batch_ok = _outputs(ctx, ctx.start_vehicle, _take(stack, ok), capacity[ok])
        valid[ok[~batch_ok]] = False
    for i in np.flatnonzero(~valid):  # the per-design path records (or raises) exactly as it always does
        values[i], errors[i] = ctx.evaluate(xs[i])
    return values, errors


def _columns(ctx: DesignContext, xs: np.ndarray) -> dict[str, np.ndarray]:
    n = len(xs)
    out = {name: np.full(n, float(value)) for name, value in ctx.base.fixed.items()}
    out |= {name: xs[:, j] for j, name in enumerate(ctx.variables)}
    return out


def _stack(
    ctx: DesignContext, vehicle: Vehicle, p: PRIHPS | None, xs: np.ndarray
) -> tuple[MatrixStack, np.ndarray, np.ndarray]:
    """The designs' matrices, their accumulator capacity (NaN for an ACS) and which designs are valid."""
    n = len(xs)
    values = _columns(ctx, xs)
    valid = np.ones(n, dtype=bool)
    changes = {}
    for name, field_name in VEHICLE_FIELDS.items():
        if name in values:
            changes[field_name] = values[name]
            valid &= field_ok(Vehicle, field_name, values[name])
    if ctx.base.suspension == "acs":
        stack = conventional_stack(vehicle, changes, n, arb_convention=ctx.base.arb_convention)
        return stack, np.full(n, np.nan), valid
    acc_fields = {f: values[name] for name, f in ACCUMULATOR_FIELDS.items() if name in values}
    for field_name, column in acc_fields.items():
        valid &= field_ok(Accumulator, field_name, column)
    acc = accumulator_stack(p.accumulator, n, **acc_fields)
    valid &= acc.mean_pressure >= acc.precharge_pressure
    if "C_a" in values:
        valid &= np.isfinite(values["C_a"]) & (values["C_a"] > 0)
        with np.errstate(all="ignore"):
            acc = acc.with_capacity(values["C_a"])
        valid &= field_ok(Accumulator, "precharge_volume", acc.precharge_volume)
    valves = {f: values[name] for name, f in VALVE_FIELDS.items() if name in values}
    for field_name, column in valves.items():
        valid &= field_ok(PRIHPS, field_name, column)
    areas = None
    if {"eta_f", "eta_r", "mu"} & values.keys():
        ratios = p.area_ratios
        eta_f, eta_r, mu = (values.get(k, np.full(n, ratios[k])) for k in ("eta_f", "eta_r", "mu"))
        s_rt = p.rear.t_area
        areas = {"front_t": mu * s_rt, "front_b": eta_f * mu * s_rt, "rear_t": np.full(n, s_rt), "rear_b": eta_r * s_rt}
        valid &= _cylinders_ok(areas["front_t"], areas["front_b"]) & _cylinders_ok(areas["rear_t"], areas["rear_b"])
    acc = acc.at_gas_temperature(ctx.base.gas_temperature)  # closed circuits: the pressures follow the gas
    valid &= _finite(acc)
    safe = _sanitised(acc, valid)
    stack = interconnected_stack(vehicle, p, changes, n, valves=valves, accumulator=safe, areas=areas)
    return stack, safe.capacity, valid


def _cylinders_ok(t_area: np.ndarray, b_area: np.ndarray) -> np.ndarray:
    """The vectorised checks of :func:`model.hydraulics.cylinder_from_areas` and :class:`Cylinder`."""
    with np.errstate(all="ignore"):
        ok = (t_area > 0) & (b_area > 0) & (t_area != b_area)
        head, annulus = np.maximum(t_area, b_area), np.minimum(t_area, b_area)
        bore = np.sqrt(4.0 * head / np.pi)
        rod = np.sqrt(4.0 * (head - annulus) / np.pi)
        return ok & field_ok(Cylinder, "bore", bore) & field_ok(Cylinder, "rod_diameter", rod) & (rod < bore)


def _finite(acc: AccumulatorStack) -> np.ndarray:
    with np.errstate(all="ignore"):
        return np.isfinite(acc.capacity) & (acc.capacity > 0)


def _sanitised(acc: AccumulatorStack, valid: np.ndarray) -> AccumulatorStack:
    """``acc`` with the invalid designs' entries replaced by the first valid one's (their rows are never
    used: the per-design path evaluates them), so that no NaN reaches the batched solves."""
    if valid.all() or not valid.any():
        return acc
    k = int(np.flatnonzero(valid)[0])
    return acc.rows(np.where(valid, np.arange(valid.size), k))


def _take(stack: MatrixStack, rows: np.ndarray) -> MatrixStack:
    def pick(value):
        if value is None:
            return None
        return value.rows(rows) if isinstance(value, AccumulatorStack) else value[rows]

    return MatrixStack(
        pick(stack.mass),
        pick(stack.damping),
        pick(stack.stiffness),
        stack.road_input,
        pick(stack.circuits),
        pick(stack.added_stiffness),
        pick(stack.accumulator),
        pick(stack.arb_rates),
    )


def _decomposed(stack: MatrixStack) -> tuple[np.ndarray, list, np.ndarray]:
    """The state input matrices (n, 14, 4), the modal decompositions of the designs it could decompose and
    which ones those are (n,): one batched eigendecomposition, grouped and labelled as a stack."""
    a, b = state_space_stack(stack)
    lam, right = np.linalg.eig(a)  # batched, and so are the grouping and labelling
    decomposed = decompose_stack(lam, right, stack.mass, interconnected=stack.circuits is not None)
    ok = np.array([m is not None for m in decomposed], dtype=bool)  # unstable: the per-design path records it
    return b, [m for m in decomposed if m is not None], ok


def _point_outputs(
    ctx: DesignContext,
    vehicle: Vehicle,
    sub: MatrixStack,
    b: np.ndarray,
    modals: list,
    capacity: np.ndarray,
    statics=None,
    responses=None,
    transients: dict | None = None,
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Outputs by name of decomposed designs at ``ctx``'s operating point, and which of them the statics
    solved (the others fail); raises :class:`numpy.linalg.LinAlgError` for an exactly singular static
    stiffness in the stack. ``statics``: the designs' :func:`model.batch.statics_stack` if already solved (at
    the same vehicle, limit roll angle and lateral acceleration); ``responses``: their
    :meth:`model.Evaluator.stack_responses` if already computed (same model, band and comfort point);
    ``transients``: the designs' manoeuvre metrics by what determines them, shared by the operating points
    (:meth:`DesignContext._outputs`' keys)."""
    indexes = ctx.evaluator.evaluate_stack(sub.mass, sub.damping, sub.stiffness, b, modals, responses=responses)
    if statics is None:
        statics = statics_stack(vehicle, sub, ctx.base.limit_roll_angle, ctx.base.lateral_acceleration)
    results = indexes | {
        "M_roll_limit": statics.roll_moment_limit,
        "phi_static": statics.body,
        "phi_static_suspension": statics.suspension,
        "C_a": capacity,
    }
    solved = statics.converged & np.isfinite(statics.roll_moment_limit)
    transients = {} if transients is None else transients
    for name, solver, manoeuvre in ctx.manoeuvres:
        key = (ctx.start_vehicle, ctx.base.gas_temperature, manoeuvre, solver, ctx.transient_comfort)
        if key not in transients:
            try:
                transients[key] = linear_metrics_stack(
                    vehicle, sub.mass, sub.damping, sub.stiffness, sub.road_input, manoeuvre, ctx.transient_comfort
                )
            except FAILURES:  # the per-design path records it
                transients[key] = None
        metrics = transients[key]
        if metrics is None:
            metrics = dict.fromkeys(metric_names(manoeuvre), np.full(sub.mass.shape[0], np.nan))
            solved = np.zeros_like(solved)
        results |= {f"{name}.{k}": v for k, v in metrics.items()}
    # no equilibrium, or a roll moment the gas law has no answer for (bottomed out, gas gone), or a manoeuvre
    # that failed: the per-design path raises the failure and records its message
    return results, solved


def _outputs(
    ctx: DesignContext, vehicle: Vehicle, stack: MatrixStack, capacity: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Outputs (n, n_out) of valid designs, and which of them the batch evaluated (the others fail)."""
    n = stack.mass.shape[0]
    b, modals, ok = _decomposed(stack)
    rows = np.flatnonzero(ok)
    out = np.full((n, len(ctx.columns)), np.nan)
    if not rows.size:
        return out, ok
    try:
        results, solved = _point_outputs(ctx, vehicle, _take(stack, rows), b[rows], modals, capacity[rows])
    except np.linalg.LinAlgError:  # an exactly singular static stiffness in the stack: design by design
        return out, np.zeros(n, dtype=bool)
    out[rows] = np.column_stack([results[c] for c in ctx.columns])
    ok[rows[~solved]] = False
    return out, ok


def _scenario_designs(
    ctx: DesignContext, xs: np.ndarray, values: np.ndarray, errors: list[str]
) -> tuple[np.ndarray, list[str]]:
    """:func:`evaluate_designs` of a scenario campaign: the operating points that share a model (all but the
    load cases) share its matrices and its one eigendecomposition, and those that also share the band and
    comfort point share its responses at the quadrature nodes (:meth:`model.Evaluator.stack_responses`: the
    nodes do not depend on the road), so another road or speed costs only its weights; each point then has
    its own statics; a roughness-scaled point is not evaluated (:meth:`DesignContext.combine`)."""
    n = len(xs)
    groups: dict[int, list[int]] = {}  # first point of each distinct model -> the points that share it

    def model_of(point: DesignContext) -> tuple:  # what, besides the design, builds a point's matrices
        return point.resolved()["vehicle"], point.base.gas_temperature

    for j, point in enumerate(ctx.points):
        lead = next((g for g in groups if model_of(ctx.points[g]) == model_of(point)), j)
        groups.setdefault(lead, []).append(j)
    stacks, valid = {}, np.ones(n, dtype=bool)
    for g in groups:
        point = ctx.points[g]
        stack, capacity, ok = _stack(point, point.start_vehicle, point.start_prihps, xs)
        stacks[g] = (point.start_vehicle, stack, capacity)
        valid &= ok
    decomposed = {}
    for g, (_, stack, _) in stacks.items():  # decompose the designs valid in every model
        rows = np.flatnonzero(valid)
        b, modals, ok = _decomposed(_take(stack, rows)) if rows.size else (None, [], np.ones(0, dtype=bool))
        decomposed[g] = (rows, b, modals, ok)
        valid[rows[~ok]] = False
    rows = np.flatnonzero(valid)
    if rows.size:
        group_of = {j: g for g, members in groups.items() for j in members}
        solved = np.ones(rows.size, dtype=bool)
        statics: dict[tuple, object] = {}  # (model, limit roll angle, lateral acceleration) -> solved statics
        models: dict[int, tuple] = {}  # model -> its stack, input matrices and decompositions of the rows
        responses: dict[tuple, object] = {}  # (model, response basis) -> road-free responses, shared by roads
        transients: dict = {}  # the manoeuvres' metrics, shared by the points of a load case

        def point(j: int) -> dict[str, np.ndarray]:
            g, base = group_of[j], ctx.points[j].base
            vehicle, stack, capacity = stacks[g]
            if g not in models:
                all_rows, b, modals, ok = decomposed[g]
                keep = np.isin(all_rows[ok], rows)
                kept = [m for m, k in zip(modals, keep, strict=True) if k]
                models[g] = (_take(stack, rows), b[ok][keep], kept)
            sub, b_rows, kept = models[g]
            key = (g, base.limit_roll_angle, base.lateral_acceleration)
            if key not in statics:
                statics[key] = statics_stack(vehicle, sub, base.limit_roll_angle, base.lateral_acceleration)
            evaluator = ctx.points[j].evaluator
            basis = (g, evaluator.response_basis)
            if basis not in responses:
                responses[basis] = evaluator.stack_responses(sub.mass, sub.damping, sub.stiffness, b_rows, kept)
            results, good = _point_outputs(
                ctx.points[j], vehicle, sub, b_rows, kept, capacity[rows], statics[key], responses[basis], transients
            )
            solved[~good] = False
            return results

        try:
            results = ctx.combine(point)
            values[rows] = np.column_stack([results[c] for c in ctx.columns])
            valid[rows[~solved]] = False
        except np.linalg.LinAlgError:  # an exactly singular static stiffness in the stack: design by design
            valid[:] = False
    for i in np.flatnonzero(~valid):  # the per-design path records (or raises) exactly as it always does
        values[i], errors[i] = ctx.evaluate(xs[i])
    return values, errors
