"""The numbers behind a run's report, as DataFrames (the only thing the figures see).

Everything here is recomputed from what the run directory holds (``campaign.toml``, ``evaluations.csv``,
``pareto.csv``, ``references.csv``), so any saved run can be re-reported; the tables are also written to
``report/data/`` as CSV.

Selected designs: the **best compromise** is the Pareto design nearest (Euclidean) to the ideal point after
each objective is scaled to [0, 1] over the front; the **best in each objective** is the front's minimum of it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from model.hydraulics import corner_forces
from model.indexes import Evaluator
from model.iso2631 import weighting_power
from model.modal import MODE_LABELS
from model.response import direct_response
from model.statics import arb_roll_moment, prihps_roll_moment
from model.system import LinearModel

from ..campaign.design import ACCUMULATOR_FIELDS, VALVE_FIELDS, VEHICLE_FIELDS, DesignContext
from ..campaign.design import VARIABLES as _VARIABLES
from ..campaign.parse import Campaign, parse_campaign
from ..common.results import RunResults, load_run
from . import verdict

VARIABLE_UNITS = {name: v.unit for name, v in _VARIABLES.items()}

__all__ = [
    "CHANGE_INDEXES",
    "PAPER_DESIGNS",
    "RADAR_INDEXES",
    "ReportData",
    "compute_report_data",
    "reference_designs",
    "scenario_tables",
    "select_designs",
]

RADAR_INDEXES = (
    "R_I",
    "sigma_PAD",
    "sigma_RAD",
    "D_bounce",
    "D_pitch",
    "D_roll",
    "gamma_SWS_front",
    "gamma_SWS_rear",
    "gamma_TDF_front",
    "gamma_TDF_rear",
)
PAPER_DESIGNS = ("acs", "apr_ihps_original", "apr_ihps_optimized")
CHANGE_INDEXES = (*RADAR_INDEXES, "M_roll_limit", "phi_static")


def reference_designs(campaign: Campaign) -> tuple[str, ...]:
    """The reference configurations a run's report shows: the ACS and, for a PR-IHPS study, the paper's two
    PR-IHPS designs (for a study of the conventional suspension they mean nothing)."""
    return ("acs",) if campaign.base.suspension == "acs" else PAPER_DESIGNS


def select_designs(pareto: pd.DataFrame, campaign: Campaign) -> pd.DataFrame:
    """The best compromise and the best design in each objective (module docstring), one row each, with a
    ``label`` column; plain column names (units stripped)."""
    front = pareto.rename(columns=lambda c: c.split(" [")[0]).copy()  # one block: many columns with scenarios
    if front.empty or not campaign.objectives:
        return front.assign(label=[]).iloc[0:0]
    f = front[list(campaign.objectives)].to_numpy(float)
    span = np.ptp(f, axis=0)
    scaled = (f - f.min(axis=0)) / np.where(span > 0, span, 1.0)
    rows = [front.iloc[[int(np.argmin(np.linalg.norm(scaled, axis=1)))]].assign(label="compromise")]
    for j, objective in enumerate(campaign.objectives):
        rows.append(front.iloc[[int(np.argmin(f[:, j]))]].assign(label=f"best {objective}"))
    return pd.concat(rows, ignore_index=True)


class ReportData:
    """All tables of a run's report."""

    def __init__(self, run: RunResults, campaign: Campaign, tables: dict[str, pd.DataFrame]) -> None:
        self.run, self.campaign, self.tables = run, campaign, tables

    def save(self, directory: Path) -> None:
        """Write every table to ``directory/<name>.csv`` atomically."""
        from ..common.atomic import write_csv

        for name, frame in self.tables.items():
            write_csv(directory / f"{name}.csv", frame)


def _spectra(ctx: DesignContext, models: dict[str, LinearModel]) -> tuple[pd.DataFrame, pd.DataFrame]:
    evaluator: Evaluator = ctx.evaluator
    spectra, energies = [], []
    for name, model in models.items():
        result = evaluator(model, spectra=True)
        sp = result.spectra
        frame = pd.DataFrame(
            {
                "configuration": name,
                "frequency_hz": sp.frequency,
                "bounce_acc_psd": sp.body_acceleration[:, 0],
                "pitch_acc_psd": sp.body_acceleration[:, 1],
                "roll_acc_psd": sp.body_acceleration[:, 2],
                # |Wk| from the squared magnitude in real arithmetic: weighting() would import scipy.signal (0.5 s)
                "wk": np.sqrt(weighting_power("Wk", sp.frequency)),
            }
        )
        for j, label in enumerate(MODE_LABELS):
            frame[f"mesd_{label}"] = sp.mesd[:, j]
        spectra.append(frame)
        energies.append({"configuration": name} | {label: result.indexes[f"D_{label}"] for label in MODE_LABELS})
    return pd.concat(spectra, ignore_index=True), pd.DataFrame(energies)


def _forces(ctx: DesignContext, models: dict[str, LinearModel]) -> pd.DataFrame:
    ev = ctx.evaluator
    f, src = ev.frequency, ev.sources
    rows = []
    for name, model in models.items():
        if model.prihps is None:
            continue
        x = direct_response(model, f, src.directions)
        forces = corner_forces(f, model.vehicle, model.prihps, x)
        psd = np.einsum("fcs,fs->fc", np.abs(forces) ** 2, src.psd)
        for c, corner in enumerate(("fl", "fr", "rl", "rr")):
            rows.append(
                pd.DataFrame({"configuration": name, "corner": corner, "frequency_hz": f, "force_psd": psd[:, c]})
            )
    return (
        pd.concat(rows, ignore_index=True)
        if rows
        else pd.DataFrame(columns=["configuration", "corner", "frequency_hz", "force_psd"])
    )


def _roll_moments(models: dict[str, LinearModel], limit: float) -> pd.DataFrame:
    angles = np.linspace(0.0, 1.5 * limit, 61)
    rows = []
    for name, model in models.items():
        if model.prihps is None:
            moment = arb_roll_moment(model.vehicle, angles)
            kind = "anti-roll bars"
        else:
            moment = prihps_roll_moment(model.vehicle, model.prihps, angles)
            kind = "PR-IHPS (gas law)"
        rows.append(
            pd.DataFrame({"configuration": name, "element": kind, "roll_angle_rad": angles, "moment_nm": moment})
        )
    return pd.concat(rows, ignore_index=True)


def _histories(ctx: DesignContext, models: dict[str, LinearModel]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Time histories of every campaign manoeuvre for the ACS and the compromise (every 5th sample; ``window_s``
    is the end of the metric window, the same for both), and their metrics: one row per manoeuvre,
    configuration and metric, with its unit and note (why it is NaN, or "not excited: ..." below the channel's
    noise floor; "" otherwise)."""
    from model.transient import TRANSIENT_UNITS, evaluate_transient, simulate

    frames, metrics = [], []
    for name, solver, manoeuvre in ctx.manoeuvres:
        for config in ("acs", "compromise"):
            if config not in models:
                continue
            r = simulate(models[config], manoeuvre, ctx.transient_comfort, solver=solver)
            evaluation = evaluate_transient(r)
            metrics.append(
                pd.DataFrame(
                    {
                        "manoeuvre": name,
                        "configuration": config,
                        "metric": list(evaluation.metrics),
                        "value": list(evaluation.metrics.values()),
                        "unit": [TRANSIENT_UNITS[k] for k in evaluation.metrics],
                        "note": [evaluation.notes.get(k, "") for k in evaluation.metrics],
                    }
                )
            )
            keep = slice(None, None, 5)
            frame = pd.DataFrame(
                {
                    "manoeuvre": name,
                    "kind": manoeuvre.kind,
                    "solver": solver,
                    "configuration": config,
                    "time_s": r.time[keep],
                    "deceleration": r.inputs.deceleration[keep],
                    "lateral_acceleration": r.inputs.lateral[keep],
                    "pitch_rad": r.displacement[keep, 1],
                    "roll_rad": r.displacement[keep, 2],
                    "tyre_load_min_n": r.tyre_load[keep].min(axis=1),
                    "window_s": evaluation.metrics["window"],
                }
            )
            for corner, column in zip(("fl", "fr", "rl", "rr"), r.travel.T, strict=True):
                frame[f"travel_{corner}_m"] = column[keep]
            for channel, values in r.patient.items():
                frame[f"{channel}_m_s2"] = values[keep]
            frames.append(frame)
    if not frames:
        return pd.DataFrame(), pd.DataFrame()
    return pd.concat(frames, ignore_index=True), pd.concat(metrics, ignore_index=True)


def variable_value(model: LinearModel, name: str) -> float:
    """The value a model has for design variable ``name`` (NaN where it does not apply, e.g. C_a of an ACS)."""
    if name in VEHICLE_FIELDS:
        return float(getattr(model.vehicle, VEHICLE_FIELDS[name]))
    p = model.prihps
    if p is None:
        return float("nan")
    if name == "C_a":
        return float(p.accumulator.capacity)
    if name in ACCUMULATOR_FIELDS:
        return float(getattr(p.accumulator, ACCUMULATOR_FIELDS[name]))
    if name in VALVE_FIELDS:
        return float(getattr(p, VALVE_FIELDS[name]))
    return float(p.area_ratios[name])


def _recommended(ctx: DesignContext, campaign: Campaign, compromise: pd.Series) -> pd.DataFrame:
    """The compromise's design variables and, for a PR-IHPS, its accumulator charge, in SI and engineering
    units."""
    units = {v.name: v.unit for v in campaign.variables}
    rows = [(v, float(compromise[v]), units[v], "design variable") for v in campaign.variable_names]
    model = ctx.model(np.array([compromise[v] for v in campaign.variable_names], dtype=float))
    if model.prihps is not None:
        acc = model.prihps.accumulator
        rows += [
            ("V_p", acc.precharge_volume, "m^3", "accumulator gas volume at pre-charge"),
            ("P_p", acc.precharge_pressure, "Pa", "pre-charge pressure"),
            ("P_bar", acc.mean_pressure, "Pa", "mean circuit pressure"),
        ]
    out = []
    for name, value, unit, note in rows:
        eng, eng_unit = verdict.engineering(value, unit)
        out.append(
            {"quantity": name, "value": value, "unit": unit, "value_eng": eng, "unit_eng": eng_unit, "note": note}
        )
    return pd.DataFrame(out)


def _base_index(column: str, scenarios: tuple[str, ...]) -> str:
    """The output a column is of: ``R_I`` for ``exposure(R_I)``, ``urban.R_I`` or ``R_I``."""
    if column.endswith(")") and "(" in column:
        return column[column.index("(") + 1 : -1].split(" over ")[0]
    prefix, _, rest = column.partition(".")
    return rest if rest and prefix in scenarios else column


def _scenario_indexes(campaign: Campaign) -> list[str]:
    """The outputs a scenario page shows: those of the objectives and constraints, then the usual changes."""
    names = tuple(s.name for s in campaign.base.scenarios)
    used = [_base_index(c, names) for c in (*campaign.objectives, *(k.index for k in campaign.constraints))]
    return list(dict.fromkeys([*used, *CHANGE_INDEXES]))


def scenario_tables(
    campaign: Campaign, selected: pd.DataFrame, references: pd.DataFrame, units: dict[str, str] | None = None
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """A scenario campaign's per-scenario table and worst scenarios.

    Parameters
    ----------
    campaign : Campaign with ``[[scenarios]]``
    selected : the selected designs (:func:`select_designs`), plain column names
    references : the reference configurations' outputs, indexed by configuration
    units : unit of each output (:attr:`DesignContext.outputs`)

    Returns
    -------
    changes : DataFrame; ``design, scenario, share, index, value, acs, change, higher_is_better`` (``change`` =
        value / ACS - 1 in the same scenario, a fraction; ``higher_is_better`` for the index of a maximised
        objective, a lower-bounded constraint and the roll-moment limit), one row per selected design,
        scenario and index
    worst : DataFrame
        ``objective, index, unit, design, scenario, value, acs_in_that_scenario, acs_worst_scenario, acs_worst``:
        for each
        objective over the scenarios (those it is taken over), the scenario where each selected design (and the
        ACS) does worst
    """
    scenarios = campaign.base.scenarios
    names = tuple(s.name for s in scenarios)
    total = sum(s.share for s in scenarios)
    acs = references.loc["acs"]
    designs = [(row["label"], row) for _, row in selected.iterrows()]
    senses = campaign.objective_senses
    higher = (
        {"M_roll_limit"}
        | {_base_index(o, names) for o, sense in zip(campaign.objectives, senses, strict=True) if sense == "max"}
        | {_base_index(c.index, names) for c in campaign.constraints if c.lower is not None and c.upper is None}
    )  # maximised objectives and lower-bounded constraints (e.g. a tyre's smallest load >= 0)
    rows = []
    for label, row in designs:
        for s in scenarios:
            for index in _scenario_indexes(campaign):
                column = f"{s.name}.{index}"
                if column not in acs.index:
                    continue
                value, ref = float(row.get(column, np.nan)), float(acs[column])
                change = value / ref - 1.0 if ref else np.nan
                rows.append(
                    dict(design=label, scenario=s.name, share=s.share / total, index=index, value=value, acs=ref)
                    | {"change": change, "higher_is_better": index in higher}
                )
    worst = []
    for objective, sense in zip(campaign.objectives, senses, strict=True):
        if not (objective.endswith(")") and "(" in objective):  # a plain or one scenario's output: no worst
            continue
        index = _base_index(objective, names)
        over = objective[:-1].split(" over ")[1].split("+") if " over " in objective else names
        if not all(f"{n}.{index}" in acs.index for n in over):
            continue
        pick = np.nanargmax if sense == "min" else np.nanargmin
        ref_values = np.array([float(acs[f"{n}.{index}"]) for n in over])
        k_acs = int(pick(ref_values))
        for label, row in designs:
            values = np.array([float(row.get(f"{n}.{index}", np.nan)) for n in over])
            if not np.isfinite(values).any():
                continue
            k = int(pick(values))
            worst.append(
                {
                    "objective": objective,
                    "index": index,
                    "unit": (units or {}).get(index, ""),
                    "design": label,
                    "scenario": over[k],
                    "value": values[k],
                    "acs_in_that_scenario": ref_values[k],
                    "acs_worst_scenario": over[k_acs],
                    "acs_worst": ref_values[k_acs],
                }
            )
    return pd.DataFrame(rows), pd.DataFrame(worst)


def _grouped_constraints(constraints: list[dict], scenarios: tuple[str, ...], units: dict | None = None) -> str:
    """The verdict header's constraint list, a constraint that holds in every scenario as one entry; bounds with
    their units (angles in degrees)."""
    units = units or {}

    def bound(index: str, value: float) -> str:
        unit = units.get(index.split(".", 1)[-1], units.get(index, ""))
        return verdict.shown(value, unit)

    out, groups = [], {}
    for c in constraints:
        prefix, _, rest = c["index"].partition(".")
        sign = "<=" if c["side"] == "upper" else ">="
        if rest and prefix in scenarios:
            groups.setdefault((rest, sign), []).append(c["bound"])
            if len(groups[(rest, sign)]) == 1:
                out.append((rest, sign))
        else:
            out.append(f"{c['index']} {sign} {bound(c['index'], c['bound'])}")
    text = []
    for item in out:
        if isinstance(item, str):
            text.append(item)
            continue
        bounds = groups[item]
        where = "every scenario" if len(bounds) == len(scenarios) else f"{len(bounds)} scenarios"
        text.append(f"{item[0]} {item[1]} {bound(item[0], min(bounds))}..{bound(item[0], max(bounds))} in {where}")
    return "; ".join(text)


def _grouped_warnings(warnings: list[str], scenarios: tuple[str, ...]) -> list[str]:
    """Warnings with those about one output's per-scenario constraints (never active, active on the whole
    front) collapsed into one line each."""
    import re

    kinds = {
        "idle": (
            re.compile(r"^Constraint ([a-z][a-z0-9_]*)\.(\S+) (<=|>=) \S+ is never active on the front"),
            "Constraint {} {} (per scenario) is never active on the front in {}: it does not shape the result there.",
        ),
        "binding": (
            re.compile(r"^Constraint ([a-z][a-z0-9_]*)\.(\S+)() is active on every front design"),
            "Constraint {}{} (per scenario) is active on every front design in {}: the requirement, not the "
            "objectives, sets the design there.",
        ),
    }
    out, found = [], {}
    for w in warnings:
        for kind, (pattern, _) in kinds.items():
            m = pattern.match(w)
            if m and m.group(1) in scenarios:
                key = (kind, m.group(2), m.group(3))
                if key not in found:
                    found[key] = []
                    out.append(key)
                found[key].append(m.group(1))
                break
        else:
            out.append(w)
    return [w if isinstance(w, str) else kinds[w[0]][1].format(w[1], w[2], ", ".join(found[w])) for w in out]


def _run_info(run: RunResults, campaign: Campaign, units: dict[str, str] | None = None) -> pd.DataFrame:
    """What was run, one ``item, value`` row per line of the verdict page's header."""
    b, m, ev = campaign.base, run.manifest, run.evaluations
    road = f"ISO 8608 class {b.road_class}" if b.roughness is None else f"G_d(n0) = {b.roughness:.3g} m^3"
    grid = b.frequency_grid()
    comfort = ", ".join(f"{k} = {v}" for k, v in b.comfort.items())
    bounds = "; ".join(
        f"{v.name} in [{v.low:.3g}, {v.high:.3g}] {VARIABLE_UNITS.get(v.name, '')} ({v.scale}"
        + (f", {v.points} points)" if v.points else ")")
        for v in campaign.variables
    )
    names = tuple(s.name for s in b.scenarios)
    constraints = _grouped_constraints(m.get("constraints", []), names, units)
    if campaign.kind == "optimisation":
        algorithm = (
            f"NSGA-II, population {campaign.population}, {campaign.generations} generations, seed {campaign.seed}"
        )
    else:
        algorithm = f"full grid, {len(ev)} points"
    rows = [
        ("campaign", f"{campaign.name} ({campaign.kind}), file {m.get('campaign_file')}, status {m.get('status')}"),
        ("suspension", f"{b.suspension}, starting from {b.start}; ARB convention {b.arb_convention}"),
        ("road", f"{road}, waviness {b.waviness:g}, {b.speed_kmh:g} km/h, {b.coherence} tracks"),
        ("comfort point", f"{comfort}; band {grid.f_min:g}-{grid.f_max:g} Hz, {grid.n_points} points"),
        (
            "handling",
            f"{b.lateral_acceleration:g} m/s^2 steady turn; roll moment at {np.degrees(b.limit_roll_angle):.2f} deg",
        ),
        ("fixed", ", ".join(f"{k} = {v:.4g}" for k, v in b.fixed.items()) or "-"),
        *([("scenarios", _scenario_summary(campaign))] if b.scenarios else []),
        ("variables", bounds),
        ("objectives", ", ".join(campaign.objectives) or "- (grid: every index recorded)"),
        ("constraints", constraints or "-"),
        ("algorithm", algorithm),
        (
            "evaluations",
            f"{len(ev)} ({m.get('evaluations_computed')} computed, {m.get('evaluations_cached')} from cache); "
            f"{int(ev.feasible.sum())} feasible ({ev.feasible.mean():.0%}); {len(run.pareto)} on the front",
        ),
        ("model", f"MODEL_VERSION {m.get('model_version')}, namespace {m.get('namespace')}"),
    ]
    return pd.DataFrame(rows, columns=["item", "value"])


def _scenario_summary(campaign: Campaign) -> str:
    """One line: each scenario's name, time share and what it changes (the campaign file has the values)."""
    total = sum(s.share for s in campaign.base.scenarios)
    words = {
        "road_class": lambda v: f"class {v}",
        "roughness": lambda v: f"G_d(n0) {v:.3g} m^3",
        "speed_kmh": lambda v: f"{v:g} km/h",
        "waviness": lambda v: f"waviness {v:g}",
        "coherence": lambda v: f"{v} tracks",
        "comfort": lambda v: "comfort point moved",
        "vehicle": lambda v: f"vehicle: {', '.join(v)}",
        "lateral_acceleration": lambda v: f"{v:g} m/s^2 turn",
        "limit_roll_angle": lambda v: f"limit {np.degrees(v):.2f} deg",
        "gas_temperature": lambda v: f"gas at {v - 273.15:+.0f} C",
    }
    parts = []
    for s in campaign.base.scenarios:
        changes = ", ".join(words[k](v) for k, v in s.overrides.items())
        parts.append(f"{s.name} {100 * s.share / total:.0f} % ({changes or 'the base'})")
    return "; ".join(parts) + ". The pages below show the base; the scenario page each scenario."


def workable(evaluations: pd.DataFrame, acs: pd.Series, constraints: list) -> pd.Series:
    """The workable designs of a sweep: feasible under the campaign's constraints if it has any, else those
    with R_I no worse than the ACS (the paper's Fig. 12 definition)."""
    if constraints:
        return evaluations.feasible.astype(bool)
    return evaluations.R_I <= float(acs["R_I"])


SWEEP_INDEXES = (
    "R_I",
    "D_bounce",
    "D_pitch",
    "D_roll",
    "gamma_SWS_front",
    "gamma_SWS_rear",
    "gamma_TDF_front",
    "gamma_TDF_rear",
    "M_roll_limit",
)


def _sweep_summary(run: RunResults, campaign: Campaign, acs: pd.Series) -> pd.DataFrame:
    """A grid run's best point in each index (the roll moment: its largest), where it lies, and its change
    against the ACS."""
    ev = run.evaluations[np.isfinite(run.evaluations.R_I)]
    rows = []
    for index in SWEEP_INDEXES:
        if index not in ev or not len(ev):
            continue
        k = ev[index].idxmax() if index == "M_roll_limit" else ev[index].idxmin()
        best = float(ev.loc[k, index])
        ref = float(acs[index])
        rows.append(
            {
                "index": index,
                "best": best,
                "at": ", ".join(f"{v} = {ev.loc[k, v]:.3g}" for v in campaign.variable_names),
                "acs": ref,
                "change_vs_acs [%]": 100 * (best - ref) / abs(ref) if ref else np.nan,
                "worst": float(ev[index].min() if index == "M_roll_limit" else ev[index].max()),
            }
        )
    return pd.DataFrame(rows)


PARTNERS = ("C_a", "Z_A", "Z_H", "Z_R", "k_s_front", "k_s_rear", "c_s_front", "c_s_rear")


def _sweep_partners(ctx: DesignContext, campaign: Campaign) -> pd.DataFrame:
    """The swept variables' fixed partners: each design variable of :data:`PARTNERS` that is not swept, its
    value over the sweep (``[fixed]`` or the start configuration's) and where it comes from."""
    x = np.array([v.low for v in campaign.variables], dtype=float)
    model = ctx.model(x)
    rows = []
    for name in PARTNERS:
        if name in campaign.variable_names:
            continue
        value = variable_value(model, name)
        if not np.isfinite(value):
            continue
        source = "fixed" if name in campaign.base.fixed else f"from {campaign.base.start}"
        rows.append({"variable": name, "value": value, "unit": VARIABLE_UNITS.get(name, ""), "source": source})
    return pd.DataFrame(rows, columns=["variable", "value", "unit", "source"])


def _roll_moment_family(ctx: DesignContext, campaign: Campaign, limit: float, n: int = 6) -> pd.DataFrame:
    """Fig. 9 as a family: the static roll moment curve at ``n`` values spread over a swept C_a."""
    v = next(v for v in campaign.variables if v.name == "C_a")
    values = np.geomspace(v.low, v.high, n) if v.scale == "log" else np.linspace(v.low, v.high, n)
    angles = np.linspace(0.0, 1.5 * limit, 61)
    rows = []
    for c_a in values:
        model = ctx.model(np.array([c_a]))
        try:
            moment = prihps_roll_moment(model.vehicle, model.prihps, angles)
        except ValueError:  # the accumulator bottoms out: the curve ends there
            moment = np.full_like(angles, np.nan)
        rows.append(pd.DataFrame({"C_a": c_a, "roll_angle_rad": angles, "moment_nm": moment}))
    return pd.concat(rows, ignore_index=True)


def _grid_columns(names: list[str], campaign: Campaign) -> list[str]:
    """The evaluation columns a grid report reads: the variables, feasibility and constraint values, the
    swept and compared indexes, and the body modes (:func:`study.report.verdict.mode_warnings`)."""
    wanted = {"generation", "feasible", "error", *campaign.variable_names, *SWEEP_INDEXES, *CHANGE_INDEXES}
    return [n for n in names if n in wanted or n.startswith(("g_", "f_body_", "zeta_body_"))]


def compute_report_data(directory: str | Path, evaluate=None) -> ReportData:
    """Load a run and compute every table its report shows.

    ``evaluate``: how the robustness page's sample evaluates a chunk of designs, ``(ctx, xs) -> (values,
    errors)`` (the API and the command line pass the batched evaluator; None: design by design,
    :func:`study.campaign.robustness.per_design`); only a campaign with ``[[uncertain]]`` entries uses it."""
    run = load_run(directory)
    campaign = parse_campaign(
        (Path(directory) / "campaign.toml").read_text(encoding="utf-8"), Path(directory) / "campaign.toml"
    )
    ctx = DesignContext(campaign.base, campaign.variable_names)
    if campaign.kind == "sensitivity":  # its own tables: the indices (study.report.sensitivity)
        from .sensitivity import sensitivity_data

        return sensitivity_data(run, campaign, ctx)
    if campaign.kind == "grid":  # a grid may have a million points: load only the columns its pages read
        run = run.with_columns(_grid_columns(run.evaluation_names, campaign))
    tables: dict[str, pd.DataFrame] = {}
    selected = select_designs(run.pareto, campaign)
    tables["selected"] = selected
    refs = run.references.set_index("configuration")
    missing = [n for n in PAPER_DESIGNS if n not in refs.index]
    extra = (
        pd.DataFrame([{"configuration": n} | ctx.reference(n) for n in missing]).set_index("configuration")
        if missing
        else None
    )
    refs = (pd.concat([refs, extra]) if extra is not None else refs).copy()
    # the paper's PR-IHPS designs mean nothing for a study of the conventional suspension: only the ACS there
    designs = list(reference_designs(campaign))
    summary = refs.loc[designs, [c for c in ctx.columns if c in refs.columns]].T
    for _, row in selected.iterrows():
        summary[row["label"]] = [row.get(c, np.nan) for c in summary.index]
    summary.index.name = "quantity"
    units = ctx.outputs
    summary.insert(0, "unit", [units.get(q, "") for q in summary.index])
    tables["summary"] = summary.reset_index()
    design_rows = [
        {"label": row["label"]} | {v: row[v] for v in campaign.variable_names} for _, row in selected.iterrows()
    ]
    tables["selected_parameters"] = pd.DataFrame(design_rows)
    models = {name: campaign.base.paper_model(name) for name in designs}
    tables["paper_values"] = pd.DataFrame(
        [{"configuration": n} | {v: variable_value(m, v) for v in campaign.variable_names} for n, m in models.items()]
    )
    tables["run_info"] = _run_info(run, campaign, ctx.outputs)
    front = run.pareto.rename(columns=lambda c: c.split(" [")[0])
    compromise = selected.iloc[0] if len(selected) else None
    constraints = run.manifest.get("constraints", [])
    tables["constraints"] = verdict.constraint_status(constraints, front, compromise, run.evaluations)
    if campaign.uncertain:  # the selected designs and the ACS over the [[uncertain]] sample
        from .robustness import cached_robustness_table

        data_dir = Path(directory) / "report" / "data"
        tables["robustness"] = cached_robustness_table(data_dir, campaign, selected, constraints, evaluate)
    tables["bounds"] = verdict.variable_bounds(list(campaign.variables), front, compromise)
    tables["spans"] = (
        verdict.front_spans(front, list(campaign.objectives))
        if len(front)
        else verdict.front_spans(front.iloc[0:0], [])
    )
    shown = [c for c in designs if c in summary.columns] + (["compromise"] if compromise is not None else [])
    tables["modes"] = verdict.modal_table(tables["summary"], shown)
    if compromise is not None:
        tables["recommended"] = _recommended(ctx, campaign, compromise)
        # the optimised objectives first (a scenario campaign's aggregates are not among the usual indexes)
        shown = list(dict.fromkeys([*campaign.objectives, *CHANGE_INDEXES]))
        changes = verdict.percent_changes(tables["summary"], "compromise", shown, designs)
        senses = dict(zip(campaign.objectives, campaign.objective_senses, strict=True))
        if len(changes):
            changes.loc[changes["index"].map(senses) == "max", "better"] = "higher"
        tables["changes"] = changes
    if campaign.kind == "grid":
        tables["sweep_summary"] = _sweep_summary(run, campaign, refs.loc["acs"])
        tables["workable"] = pd.DataFrame(
            {"workable": workable(run.evaluations, refs.loc["acs"], constraints).to_numpy()}
        )
        tables["sweep_partners"] = _sweep_partners(ctx, campaign)
        if "C_a" in campaign.variable_names and len(campaign.variables) == 1:
            tables["roll_moment_family"] = _roll_moment_family(ctx, campaign, campaign.base.limit_roll_angle)
    warnings = verdict.verdict_warnings(tables["spans"], tables["bounds"], tables["constraints"])
    valves = verdict.valve_warnings(tables["bounds"])
    if valves:  # said once, as what the bound means for the valve
        named = tuple(f"{v} is pinned" for v in verdict.VALVES) + tuple(
            f"The recommended design has {v} at" for v in verdict.VALVES
        )
        warnings = [w for w in warnings if not w.startswith(named)]
    if campaign.kind == "grid":
        warnings += verdict.mode_warnings(run.evaluations, "grid points")
    else:
        warnings += verdict.mode_warnings(front)
    if campaign.base.scenarios:
        warnings = _grouped_warnings(warnings, tuple(sc.name for sc in campaign.base.scenarios))
        tables["scenario_changes"], tables["scenario_worst"] = scenario_tables(campaign, selected, refs, units)
    decisive = []
    if campaign.kind == "optimisation":
        plain = run.evaluations.rename(columns=lambda c: c.split(" [")[0])
        decisive = verdict.consequence_warnings(
            list(campaign.objectives),
            list(campaign.objective_senses),
            plain[plain.feasible.astype(bool)],
            compromise,
            refs,
            constraints,
            units,
            campaign.base.limit_roll_angle,
            campaign.base.suspension,
        )
        decisive += [("convergence", w) for w in verdict.convergence_warnings(run.history, len(front), len(plain))]
    decisive += [("valve", w) for w in valves]
    decisive += [("modes", w) for w in verdict.wheel_mode_warnings(compromise)]
    decisive += [("handling", w) for w in verdict.lift_warnings(list(campaign.base.manoeuvres), compromise, refs)]
    if run.manifest.get("model_warning"):  # made by another model than the installed one: say so first
        decisive.insert(0, ("model", f"MODEL MISMATCH: {run.manifest['model_warning']}"))
    tables["warnings"] = verdict.ranked_warnings(decisive, warnings)
    if campaign.kind == "optimisation":
        lines = verdict.headline(
            tables.get("changes"), list(campaign.objectives), tables["warnings"], campaign.base.suspension
        )
        tables["headline"] = pd.DataFrame({"line": lines})
    feasible = run.evaluations[run.evaluations.feasible]
    radar = []
    # an axis per objective too (phi_static is one and not among the usual indexes); a maximised one is flipped
    # so that the centre is the best everywhere
    senses = dict(zip(campaign.objectives, campaign.objective_senses, strict=True))
    axes = list(dict.fromkeys([*RADAR_INDEXES, *(o for o in campaign.objectives if o in refs.columns)]))
    axes = [i for i in axes if i in feasible.columns]
    for name in designs:
        radar.append({"design": name} | {i: refs.loc[name, i] for i in axes})
    for _, row in selected.iterrows():
        radar.append({"design": row["label"]} | {i: row[i] for i in axes})
    tables["radar"] = pd.DataFrame(radar)
    # chi's range: the run's feasible designs and every design drawn, so that no line leaves the chart
    drawn = tables["radar"]
    tables["radar_range"] = pd.DataFrame(
        {
            "index": axes,
            "min": [np.nanmin([feasible[i].min(), drawn[i].min()]) for i in axes],
            "max": [np.nanmax([feasible[i].max(), drawn[i].max()]) for i in axes],
            "best": ["higher" if senses.get(i) == "max" or i == "M_roll_limit" else "lower" for i in axes],
        }
    )
    if compromise is not None:
        models["compromise"] = ctx.model(np.array([compromise[v] for v in campaign.variable_names], dtype=float))
    if campaign.kind == "optimisation":
        tables["spectra"], tables["mode_energy"] = _spectra(ctx, models)
        tables["hydraulic_forces"] = _forces(ctx, models)
    tables["roll_moment"] = _roll_moments(models, campaign.base.limit_roll_angle)
    tables["manoeuvres"], tables["manoeuvre_metrics"] = _histories(ctx, models)
    tables["references"] = refs.reset_index()
    return ReportData(run, campaign, tables)
