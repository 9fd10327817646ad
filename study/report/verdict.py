"""The verdict of a run, as DataFrames: what was run, the recommended design in engineering units, its change
against the paper's configurations, which constraints shape the front, which variables sit at a bound, the
modal table, and plain warnings.

Thresholds (module constants): a front **spans too little** in an objective when ``(max - min) / |median|``
over the front is below :data:`SPAN_WARNING` (5 %); a variable is **at a bound** when it lies within
:data:`BOUND_TOLERANCE` (1 %) of the bound, measured on the variable's own scale (log or linear) as a share of
its range, and **pinned** when every front design is; a constraint is **active** on a design when its
normalised value ``g = (value - bound) / |bound|`` (upper) or ``(bound - value) / |bound|`` (lower) is within
:data:`ACTIVE_TOLERANCE` (1 %) of zero.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

__all__ = [
    "ACTIVE_TOLERANCE",
    "BOUND_TOLERANCE",
    "ENGINEERING_UNITS",
    "SPAN_WARNING",
    "constraint_status",
    "engineering",
    "modal_table",
    "mode_warnings",
    "percent_changes",
    "variable_bounds",
    "verdict_warnings",
]

SPAN_WARNING = 0.05
BODY_MODE_MAX_HZ = 5.0  # a "body" mode above this, or overdamped, is not a body mode: its label (and D_j) is doubtful
BOUND_TOLERANCE = 0.01
ACTIVE_TOLERANCE = 0.01

# SI unit -> (engineering unit, factor); value_eng = factor * value_SI
ENGINEERING_UNITS = {
    "Pa": ("MPa", 1e-6),
    "m^3": ("L", 1e3),
    "m^3/Pa": ("L/MPa", 1e9),
    "kg/(s m^4)": ("MPa/(L/s)", 1e-9),
    "N/m": ("kN/m", 1e-3),
    "N s/m": ("kN s/m", 1e-3),
    "N m/rad": ("kN m/rad", 1e-3),
    "rad": ("deg", 180.0 / np.pi),
}


def engineering(value: float, unit: str) -> tuple[float, str]:
    """``value`` (SI, in ``unit``) in the engineering unit a suspension engineer reads (litres, MPa, kN/m ...);
    units without a listed engineering form come back unchanged."""
    eng, factor = ENGINEERING_UNITS.get(unit, (unit, 1.0))
    return float(value) * factor, eng


def percent_changes(summary: pd.DataFrame, design: str, indexes: list[str], references: list[str]) -> pd.DataFrame:
    """Percent change of ``design`` against each reference column of the report's ``summary`` table.

    Parameters
    ----------
    summary : DataFrame with columns ``quantity``, ``unit`` and one column per configuration
    design : the summary column of the design judged (e.g. ``"compromise"``)
    indexes : quantities to tabulate, in order (missing ones are skipped)
    references : summary columns to compare against (e.g. ``["acs", "apr_ihps_original", ...]``)

    Returns
    -------
    DataFrame: ``index, unit, <design>, <ref>..., change_vs_<ref> [%]...``; a change is
    ``100 (design - ref) / |ref|`` (negative: the design is lower; every index here is better lower except the
    roll moment, which the ``better`` column flags).
    """
    table = summary.set_index("quantity")
    rows = []
    for index in indexes:
        if index not in table.index:
            continue
        value = float(table.loc[index, design])
        row = {"index": index, "unit": table.loc[index, "unit"], design: value}
        for ref in references:
            r = float(table.loc[index, ref])
            row[ref] = r
            row[f"change_vs_{ref} [%]"] = 100.0 * (value - r) / abs(r) if r != 0 and np.isfinite(r) else np.nan
        row["better"] = "higher" if index.startswith("M_roll") else "lower"
        rows.append(row)
    return pd.DataFrame(rows)


def constraint_status(
    constraints: list[dict], front: pd.DataFrame, compromise: pd.Series | None, evaluations: pd.DataFrame
) -> pd.DataFrame:
    """How each constraint bears on the run.

    Parameters
    ----------
    constraints : the manifest's ``constraints`` (``index``, ``side`` "upper"/"lower", ``bound`` resolved)
    front : Pareto designs, plain column names
    compromise : the compromise design's outputs (or None for a run without one)
    evaluations : every evaluation, with the ``g_<index>_<side>`` columns

    Returns
    -------
    DataFrame: ``index, side, bound, compromise, margin [%]`` (the compromise's distance to the bound, in %
    of the bound; 0 = on it), ``active_on_front`` (designs within :data:`ACTIVE_TOLERANCE`), ``front_size``,
    ``violated_share`` (share of all evaluations violating it) and ``status`` ("active", "inactive",
    "never active", "violated").
    """
    rows = []
    for c in constraints:
        index, side, bound = c["index"], c["side"], float(c["bound"])
        scale = abs(bound) if bound != 0 else 1.0

        def g(values, side=side, bound=bound, scale=scale):
            values = np.asarray(values, dtype=float)
            return ((values - bound) if side == "upper" else (bound - values)) / scale

        g_front = g(front[index]) if index in front and len(front) else np.array([])
        g_design = float(g(compromise[index])) if compromise is not None else np.nan
        column = f"g_{index}_{side}"
        violated = float((evaluations[column] > 0).mean()) if column in evaluations and len(evaluations) else np.nan
        active = int(np.sum(np.abs(g_front) <= ACTIVE_TOLERANCE))
        if np.isfinite(g_design) and g_design > 0:
            status = "violated"
        elif np.isfinite(g_design) and abs(g_design) <= ACTIVE_TOLERANCE:
            status = "active"
        elif len(g_front) and active == 0:
            status = "never active"
        else:
            status = "inactive"
        rows.append(
            {
                "index": index,
                "side": side,
                "bound": bound,
                "compromise": float(compromise[index]) if compromise is not None else np.nan,
                "margin [%]": -100.0 * g_design,
                "active_on_front": active,
                "front_size": len(g_front),
                "violated_share": violated,
                "status": status,
            }
        )
    return pd.DataFrame(
        rows,
        columns=[
            "index",
            "side",
            "bound",
            "compromise",
            "margin [%]",
            "active_on_front",
            "front_size",
            "violated_share",
            "status",
        ],
    )


def _position(values: np.ndarray, low: float, high: float, scale: str) -> np.ndarray:
    """Where ``values`` lie in [low, high] on the variable's scale: 0 at the lower bound, 1 at the upper."""
    values = np.asarray(values, dtype=float)
    if scale == "log" and low > 0:
        return (np.log(values) - np.log(low)) / (np.log(high) - np.log(low))
    return (values - low) / (high - low) if high > low else np.zeros_like(values)


def variable_bounds(variables: list, front: pd.DataFrame, compromise: pd.Series | None) -> pd.DataFrame:
    """Each design variable's bounds, the front's range and whether the front sits at a bound.

    Parameters
    ----------
    variables : the campaign's :class:`~study.campaign.parse.DesignVariable` objects (``name, low, high, scale``)
    front : Pareto designs, plain column names
    compromise : the compromise design (or None)

    Returns
    -------
    DataFrame: ``variable, scale, low, high, front_min, front_max, compromise, at_bound`` ("low", "high" or "")
    for the compromise, ``pinned`` ("low"/"high" when every front design is at that bound, else "") and
    ``front_spread``, the share of the range (on the variable's scale) the front covers.
    """
    rows = []
    for v in variables:
        values = front[v.name].to_numpy(float) if v.name in front and len(front) else np.array([])
        pos = _position(values, v.low, v.high, v.scale)
        pinned = ""
        if len(pos) and np.all(pos <= BOUND_TOLERANCE):
            pinned = "low"
        elif len(pos) and np.all(pos >= 1 - BOUND_TOLERANCE):
            pinned = "high"
        at = ""
        if compromise is not None:
            p = float(_position(np.array([compromise[v.name]]), v.low, v.high, v.scale)[0])
            at = "low" if p <= BOUND_TOLERANCE else "high" if p >= 1 - BOUND_TOLERANCE else ""
        rows.append(
            {
                "variable": v.name,
                "scale": v.scale,
                "low": v.low,
                "high": v.high,
                "front_min": float(values.min()) if len(values) else np.nan,
                "front_max": float(values.max()) if len(values) else np.nan,
                "compromise": float(compromise[v.name]) if compromise is not None else np.nan,
                "at_bound": at,
                "pinned": pinned,
                "front_spread": float(np.ptp(pos)) if len(pos) else np.nan,
            }
        )
    return pd.DataFrame(rows)


def front_spans(front: pd.DataFrame, objectives: list[str]) -> pd.DataFrame:
    """Relative span ``(max - min) / |median|`` of the front in each objective (columns ``objective, min, max,
    span``)."""
    rows = []
    for o in objectives:
        values = front[o].to_numpy(float) if len(front) else np.array([np.nan])
        median = float(np.median(values))
        span = float(np.ptp(values) / abs(median)) if median != 0 and np.isfinite(median) else np.nan
        rows.append({"objective": o, "min": float(np.min(values)), "max": float(np.max(values)), "span": span})
    return pd.DataFrame(rows, columns=["objective", "min", "max", "span"])


def verdict_warnings(spans: pd.DataFrame, bounds: pd.DataFrame, constraints: pd.DataFrame) -> list[str]:
    """Plain warnings an engineer must read before trusting the front (module docstring for the thresholds)."""
    out = []
    binding = [c["index"] for _, c in constraints.iterrows() if c["front_size"] and c["active_on_front"]]
    for _, s in spans.iterrows():
        if np.isfinite(s["span"]) and s["span"] < SPAN_WARNING:
            out.append(
                f"The front spans only {100 * s['span']:.2g} % in {s['objective']} "
                f"({s['min']:.4g} to {s['max']:.4g}): it is degenerate there; the variables barely move it."
            )
    for _, b in bounds.iterrows():
        if b["pinned"]:
            value = b["low"] if b["pinned"] == "low" else b["high"]
            out.append(
                f"{b['variable']} is pinned at its {'lower' if b['pinned'] == 'low' else 'upper'} bound "
                f"({value:.4g}) on the whole front: the optimum lies beyond the box; widen the bound or say why "
                "it is a hard limit."
            )
        elif b["at_bound"]:
            value = b["low"] if b["at_bound"] == "low" else b["high"]
            out.append(
                f"The recommended design has {b['variable']} at its {'lower' if b['at_bound'] == 'low' else 'upper'}"
                f" bound ({value:.4g})."
            )
        if not b["pinned"] and np.isfinite(b["front_spread"]) and b["front_spread"] < BOUND_TOLERANCE:
            out.append(
                f"{b['variable']} hardly varies over the front ({b['front_min']:.4g} to {b['front_max']:.4g}, "
                f"{100 * b['front_spread']:.2g} % of its range)"
                + (f": the active constraint(s) {', '.join(binding)} fix it." if binding else ".")
            )
    for _, c in constraints.iterrows():
        if c["status"] == "never active":
            out.append(
                f"Constraint {c['index']} {'<=' if c['side'] == 'upper' else '>='} {c['bound']:.4g} is never "
                "active on the front: it does not shape the result (it only rejects designs elsewhere)."
            )
        elif c["status"] == "violated":
            out.append(
                f"The recommended design violates {c['index']} ({c['compromise']:.4g} against {c['bound']:.4g})."
            )
    active = constraints[constraints.front_size > 0]
    for _, c in active.iterrows():
        if c["front_size"] and c["active_on_front"] == c["front_size"]:
            out.append(
                f"Constraint {c['index']} is active on every front design: the front sits on it, so the "
                "requirement, not the objectives, sets the design there."
            )
    return out


def mode_warnings(front: pd.DataFrame, what: str = "front designs") -> list[str]:
    """Warnings for body modes (``f_body_*``, ``zeta_body_*`` columns) that do not look like body modes on the
    front: above :data:`BODY_MODE_MAX_HZ` or overdamped (zeta > 1). There the modal labelling has probably
    given the body label to another root, and that mode's energy index D_j cannot be trusted."""
    out = []
    for column in [c for c in front.columns if c.startswith("f_body_")]:
        mode = column[2:]
        f = front[column].to_numpy(float)
        zeta = front[f"zeta_{mode}"].to_numpy(float) if f"zeta_{mode}" in front else np.zeros_like(f)
        odd = (f > BODY_MODE_MAX_HZ) | (zeta > 1.0)
        if odd.any():
            out.append(
                f"On {int(odd.sum())} of {len(f)} {what} the '{mode}' mode is at {np.nanmin(f[odd]):.3g}-"
                f"{np.nanmax(f[odd]):.3g} Hz with damping ratio up to {np.nanmax(zeta[odd]):.2g}: not a body mode; "
                f"the mode label and D_{mode.removeprefix('body_')} there are doubtful (check sigma_PAD/sigma_RAD)."
            )
    return out


def modal_table(summary: pd.DataFrame, configurations: list[str]) -> pd.DataFrame:
    """Natural frequency and damping ratio of every mode (rows ``f_<mode>``, ``zeta_<mode>`` of the summary)
    for each configuration: columns ``mode, f_<config> [Hz], zeta_<config>``."""
    table = summary.set_index("quantity")
    modes = [q[2:] for q in table.index if q.startswith("f_")]
    rows = []
    for mode in modes:
        row = {"mode": mode}
        for c in configurations:
            row[f"f_{c} [Hz]"] = float(table.loc[f"f_{mode}", c])
            row[f"zeta_{c}"] = float(table.loc[f"zeta_{mode}", c]) if f"zeta_{mode}" in table.index else np.nan
        rows.append(row)
    return pd.DataFrame(rows)


# ---------------------------------------------------------------------------------------------------------------
# Warnings ranked by consequence (docs/reports.md, "The verdict's rules")

WARNING_KINDS = (
    ("model", "the results were made by another model version"),
    ("finding", "an objective on which no feasible design beats the baseline"),
    ("requirement", "a requirement missed by the recommended design"),
    ("baseline", "a constraint that the baseline itself fails"),
    ("handling", "the recommended design worse than the baseline on a handling index"),
    ("reference", "a reference design infeasible under this model"),
    ("valve", "a valve at a bound (effectively open or closed) or a variable pinned"),
    ("modes", "an overdamped wheel mode or a body mode that is not one"),
    ("convergence", "a run too small or unconverged"),
    ("front", "the shape of the front (spans, constraints that never or always bind)"),
)
"""Every kind of verdict warning, heaviest first: the verdict page lists them in this order."""
RANK = {kind: k for k, (kind, _) in enumerate(WARNING_KINDS)}
HANDLING_INDEXES = {"phi_static": "lower", "M_roll_limit": "higher"}
"""Handling indexes and the direction that is better: steady roll angle in the turn, roll moment at the limit."""
HV_RISE = 0.01  # a hypervolume that rises more than this (relative) over the last quarter of the run: unconverged
FEW_FRONT = 10  # fewer front designs than this: the front is too thin to choose from
TIE_PERCENT = 0.5  # %: a change against the ACS smaller than this is stated as the same, not better or worse
VALVES = ("Z_A", "Z_H", "Z_R")
REFERENCE_NAMES = {"apr_ihps_original": "the original APR-IHPS (App. 2)", "apr_ihps_optimized": "Table 1's APR-IHPS"}


def shown(value: float, unit: str) -> str:
    """``value`` (SI) as the verdict prints it: angles in degrees, every other unit as given."""
    if unit == "rad":
        return f"{np.degrees(value):.4g} deg"
    return f"{value:.4g} {unit}".rstrip()


def _change(value: float, ref: float) -> float:
    return 100.0 * (value - ref) / abs(ref) if ref and np.isfinite(ref) else np.nan


def _violation(value: float, side: str, bound: float) -> bool:
    return not np.isfinite(value) or (value > bound if side == "upper" else value < bound)


def consequence_warnings(
    objectives: list[str],
    senses: list[str],
    feasible: pd.DataFrame,
    compromise: pd.Series | None,
    references: pd.DataFrame,
    constraints: list[dict],
    units: dict[str, str],
    limit_roll_angle: float,
    suspension: str,
) -> list[tuple[str, str]]:
    """The warnings that decide (kinds ``finding`` to ``reference`` of :data:`WARNING_KINDS`), as (kind, text).

    Parameters
    ----------
    objectives, senses : the campaign's objectives and their senses ("min"/"max")
    feasible : the run's feasible evaluations (plain column names)
    compromise : the recommended design's outputs, or None
    references : the reference configurations' outputs, indexed by configuration (``acs`` at least)
    constraints : the manifest's constraints (``index``, ``side``, resolved ``bound``)
    units : unit of each output
    limit_roll_angle : rad, the angle at which the roll moment is taken
    suspension : the run's suspension ("acs" or a PR-IHPS); the paper's PR-IHPS designs are checked only for one
    """
    out: list[tuple[str, str]] = []
    acs = references.loc["acs"]
    # 1. objectives on which no feasible design beats the ACS (R_I always: patient comfort is the point)
    judged = list(dict.fromkeys([*zip(objectives, senses, strict=True), ("R_I", "min")]))
    seen = set()
    for index, sense in judged:
        if index in seen or index not in feasible or index not in acs.index or not len(feasible):
            continue
        seen.add(index)
        ref = float(acs[index])
        values = feasible[index].to_numpy(float)
        if not np.isfinite(ref) or not np.isfinite(values).any():
            continue
        best = float(np.nanmin(values) if sense == "min" else np.nanmax(values))
        beaten = best < ref if sense == "min" else best > ref
        if beaten:
            continue
        unit = units.get(index, "")
        text = (
            f"No feasible design beats the ACS on {index}: the best of {len(values)} reaches {shown(best, unit)} "
            f"against the ACS's {shown(ref, unit)} ({_change(best, ref):+.1f} %)"
        )
        if compromise is not None and index in compromise:
            text += f"; the recommended design is {_change(float(compromise[index]), ref):+.1f} %"
        out.append(("finding", text + f". On {index} this suspension, as optimised here, does not beat the ACS."))
    # 2. requirements missed by the recommended design: the ACS bars' roll moment (a violated constraint is said by
    # verdict_warnings)
    if compromise is not None:
        if "M_roll_limit" in compromise and "M_roll_limit" in acs.index:
            value, ref = float(compromise["M_roll_limit"]), float(acs["M_roll_limit"])
            if np.isfinite(value) and np.isfinite(ref) and value < ref:
                out.append(
                    (
                        "requirement",
                        f"The recommended design's roll moment at {np.degrees(limit_roll_angle):.2f} deg is "
                        f"{value:.0f} N m, {-_change(value, ref):.0f} % below the ACS bars' {ref:.0f} N m (the "
                        "paper's handling requirement): it resists body roll in a turn less than the vehicle in "
                        "service.",
                    )
                )
    # 3. constraints the ACS itself fails
    for c in constraints:
        if c["index"] not in acs.index:
            continue
        value = float(acs[c["index"]])
        if _violation(value, c["side"], float(c["bound"])):
            sign = "<=" if c["side"] == "upper" else ">="
            out.append(
                (
                    "baseline",
                    f"The ACS itself fails the constraint {c['index']} {sign} "
                    f"{shown(float(c['bound']), units.get(c['index'], ''))} (it has "
                    f"{shown(value, units.get(c['index'], ''))}): "
                    "the baseline does not meet this campaign's requirement, so a change against it proves nothing "
                    "about meeting it.",
                )
            )
    # 4. the recommended design worse than the ACS on a handling index
    if compromise is not None:
        for index, better in HANDLING_INDEXES.items():
            if index == "M_roll_limit" or index not in compromise or index not in acs.index:
                continue  # the roll moment is a requirement (2.)
            value, ref = float(compromise[index]), float(acs[index])
            worse = value > ref * (1 + 1e-9) if better == "lower" else value < ref * (1 - 1e-9)
            if np.isfinite(value) and np.isfinite(ref) and worse:
                unit = units.get(index, "")
                out.append(
                    (
                        "handling",
                        f"The recommended design is worse than the ACS on {index}: {shown(value, unit)} against "
                        f"{shown(ref, unit)} ({_change(value, ref):+.1f} %).",
                    )
                )
    # 5. the paper's PR-IHPS designs infeasible under this model
    if suspension != "acs":
        for name, label in REFERENCE_NAMES.items():
            if name not in references.index:
                continue
            row = references.loc[name]
            broken = []
            for c in constraints:
                if c["index"] in row.index and _violation(float(row[c["index"]]), c["side"], float(c["bound"])):
                    sign = "<=" if c["side"] == "upper" else ">="
                    unit = units.get(c["index"], "")
                    broken.append(
                        f"{c['index']} = {shown(float(row[c['index']]), unit)} against {sign} "
                        f"{shown(float(c['bound']), unit)}"
                    )
            if broken:
                out.append(
                    ("reference", f"{label[0].upper()}{label[1:]} is infeasible under this model: {'; '.join(broken)}.")
                )
    return out


def valve_warnings(bounds: pd.DataFrame) -> list[str]:
    """A valve (``Z_A``, ``Z_H``, ``Z_R``) of the recommended design at a bound, said as what it means: at the
    lower bound the valve is effectively open, at the upper effectively closed."""
    out = []
    for b in bounds.itertuples():
        if b.variable not in VALVES or not (b.at_bound or b.pinned):
            continue
        where = b.pinned or b.at_bound
        value = b.low if where == "low" else b.high
        meaning = "effectively open (no damping from it)" if where == "low" else "effectively closed (locked)"
        whole = " on the whole front" if b.pinned else " in the recommended design"
        out.append(
            f"Valve {b.variable} is at its {'lower' if where == 'low' else 'upper'} bound ({value:.3g} "
            f"kg/(s m^4)){whole}: {meaning}."
        )
    return out


def wheel_mode_warnings(compromise: pd.Series | None) -> list[str]:
    """An overdamped wheel mode (``zeta_wheel_*`` > 1) of the recommended design: its wheel is damped to the
    body, and that mode's D_j and the tyre load in its band follow the damper, not a resonance."""
    if compromise is None:
        return []
    out = []
    for column in [c for c in compromise.index if c.startswith("zeta_wheel_")]:
        zeta = float(compromise[column])
        if np.isfinite(zeta) and zeta > 1.0:
            mode = column.removeprefix("zeta_")
            f = float(compromise.get(f"f_{mode}", np.nan))
            out.append(
                f"The recommended design's {mode.replace('_', ' ')} mode is overdamped (ζ = {zeta:.2f}, "
                f"undamped {f:.3g} Hz): D_{mode} follows the damper, not a resonance."
            )
    return out


def lift_warnings(manoeuvres: list[dict], compromise: pd.Series | None, references: pd.DataFrame) -> list[str]:
    """A wheel that lifts in a manoeuvre solved with the linear solver, for the recommended design or the ACS:
    the linear tyres pull the wheel back, so that manoeuvre's metrics after the lift are not physical (only
    ``solver = "nonlinear"`` lets the wheel fly), whatever its constraints say.

    Parameters
    ----------
    manoeuvres : the campaign's ``[[manoeuvres]]`` entries (``name``, ``solver``)
    compromise : the recommended design's outputs (plain names), or None
    references : the references' outputs, by configuration name (``acs``)
    """
    out = []
    for spec in manoeuvres:
        name = spec["name"]
        if spec.get("solver", "linear") != "linear":
            continue
        column = f"{name}.wheel_lift"
        who = []
        if compromise is not None and float(compromise.get(column, 0.0) or 0.0) > 0:
            who.append("the recommended design")
        if "acs" in references.index and column in references and float(references.loc["acs", column] or 0.0) > 0:
            who.append("the ACS")
        if who:
            load = f"{name}.tyre_load_min"
            lowest = float(compromise.get(load, np.nan)) if "the recommended design" in who else np.nan
            subject = " and ".join(who)
            out.append(
                f"{subject[0].upper()}{subject[1:]} lift{'' if len(who) > 1 else 's'} a wheel in manoeuvre {name!r} "
                "(linear solver"
                + (f"; the recommended design's smallest tyre load {lowest:.0f} N" if np.isfinite(lowest) else "")
                + f"): its linear tyres pull, so {name}'s metrics after the lift are not physical and its "
                f'constraints do not hold what they say. Solve it with solver = "nonlinear".'
            )
    return out


def convergence_warnings(history: pd.DataFrame, front_size: int, evaluations: int) -> list[str]:
    """A run too small or unconverged: the hypervolume rising more than :data:`HV_RISE` over the last quarter of
    the generations, or fewer than :data:`FEW_FRONT` front designs."""
    out = []
    if "hypervolume" in history and len(history) >= 2:
        hv = history.hypervolume.to_numpy(float)
        k = max(0, int(np.floor(0.75 * (len(hv) - 1))))
        start, end = hv[k], hv[-1]
        if np.isfinite(start) and np.isfinite(end) and end > 0 and (end - start) > HV_RISE * abs(end):
            out.append(
                f"Unconverged: the hypervolume still rose {100 * (end - start) / abs(end):.1f} % over the last "
                f"quarter of the run (generations {int(history.generation.iloc[k])}-"
                f"{int(history.generation.iloc[-1])}); run more generations before trusting the front."
            )
    elif len(history) < 2:
        out.append(f"A run of {len(history)} generation(s): nothing says whether it has converged.")
    if front_size < FEW_FRONT:
        out.append(
            f"Too small: {front_size} design(s) on the front from {evaluations} evaluations; a front to choose from "
            f"needs more (at least {FEW_FRONT}): raise the population or the generations."
        )
    return out


def _kind_of(text: str, valves: tuple[str, ...] = VALVES) -> str:
    """The kind of a warning of :func:`verdict_warnings` or :func:`mode_warnings`."""
    if text.startswith("MODEL MISMATCH"):
        return "model"
    if " mode is at " in text:
        return "modes"
    if text.startswith("The recommended design violates"):
        return "requirement"
    if " is pinned at its " in text or text.startswith("The recommended design has "):
        return "valve"
    return "front"


def ranked_warnings(decisive: list[tuple[str, str]], others: list[str]) -> pd.DataFrame:
    """Every warning, heaviest kind first (:data:`WARNING_KINDS`), the order within a kind kept: a DataFrame
    ``rank, kind, warning``. ``others`` (plain texts) are given their kind by what they say."""
    rows = [(kind, text) for kind, text in decisive]
    rows += [(_kind_of(text), text) for text in others if (_kind_of(text), text) not in rows]
    frame = pd.DataFrame(rows, columns=["kind", "warning"])
    frame.insert(0, "rank", frame.kind.map(RANK).astype(int) if len(frame) else pd.Series(dtype=int))
    return frame.sort_values("rank", kind="stable").reset_index(drop=True)


def headline(changes: pd.DataFrame | None, objectives: list[str], warnings: pd.DataFrame, suspension: str) -> list[str]:
    """The verdict in words: the recommended design's change against the ACS in each objective (and R_I), and
    what the heaviest warnings say, one sentence each."""
    if changes is None or not len(changes):
        return ["No feasible design: nothing to recommend (the warnings say why)."]
    table = changes.set_index("index")
    shown_indexes = [i for i in dict.fromkeys([*objectives, "R_I", "M_roll_limit"]) if i in table.index]
    parts = [f"{i} {table.loc[i, 'change_vs_acs [%]']:+.1f} %" for i in shown_indexes]
    what = "the PR-IHPS" if suspension != "acs" else "the retuned ACS"
    lines = [
        f"Against the ACS on this run's road and comfort point, the recommended design of {what} changes "
        + ", ".join(parts)
        + " (negative: lower; lower is better except for the roll moment M_roll_limit)."
    ]
    if len(warnings):
        heavy = warnings[warnings["kind"].isin(["finding", "requirement", "baseline", "handling"])]
        for text in heavy["warning"]:
            lines.append(text.split(": ")[0] + "." if text.startswith("No feasible design") else text)
    senses = {i: ("higher" if i == "M_roll_limit" else "lower") for i in shown_indexes}
    worse, better, same = [], [], []
    for i in shown_indexes:
        change = table.loc[i, "change_vs_acs [%]"]
        if not np.isfinite(change):
            continue
        if abs(change) < TIE_PERCENT:  # within the model's and the optimiser's resolution: a tie, not a win
            same.append(i)
        elif (change > 0) == (senses[i] == "lower"):
            worse.append(f"{i} ({change:+.1f} %)")
        else:
            better.append(i)
    tail = [
        f"better on {', '.join(better)}" if better else "",
        f"within {TIE_PERCENT:g} % of it on {', '.join(same)}" if same else "",
    ]
    tail = [t for t in tail if t]
    if worse:
        sentence = f"It is worse than the ACS on {', '.join(worse)}"
        sentence += (", " if len(tail) == 2 else " and ") + " and ".join(tail) if tail else ""
        lines.insert(1, sentence + ".")
    else:
        lines.insert(
            1,
            f"It is no worse than the ACS on any of {', '.join(shown_indexes)}"
            + (f" ({tail[-1]})" if same else "")
            + ".",
        )
    return lines
