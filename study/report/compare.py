"""Comparisons across finished runs: ``python -m study compare RUN_DIRS --out DIR``.

Writes ``DIR/report.pdf`` (bookmarked, numbered A4 pages), one PNG per page and ``DIR/data/*.csv``:

- the runs side by side (suspension, variables, objectives, constraints, front size) and what differs;
- the percent change of each run's best compromise against the ACS, and the best value each run reached
  among its feasible designs in every index;
- the fronts overlaid on one normalisation: every index divided by the ACS's value (1 = the ACS);
- a radar of each run's compromise on one chi scale, ``chi = (x - min) / (max - min)`` with min and max over
  the **union** of all runs' feasible designs and the ACS, so that the runs are comparable and nothing is
  clipped.

Runs may differ in variables, objectives, constraints and outputs: only the indexes every run has are compared
(:func:`shared_indexes`), and the summary page says so. The relative changes refer to each run's own ACS
reference; when those differ (another road or comfort point), the summary page says that too.

Across scenarios (a page *Across the scenarios* and ``data/scenario_changes.csv``, ``data/scenario_designs.csv``):

- with ``--scenarios FILE`` (:func:`evaluate_in_scenarios`), each run's selected designs are evaluated at the
  operating points of campaign ``FILE`` - its ``[base]`` and ``[[scenarios]]`` (road, speed, comfort point,
  grid, vehicle and load cases, handling, manoeuvres) and its aggregates - while the *design* stays the run's:
  its suspension, start configuration, conventions, ``[fixed]`` values and variables. The ACS is evaluated in
  the same scenarios, and each design is checked against ``FILE``'s constraints;
- without it, when the runs share scenario columns (``<scenario>.<index>`` or aggregates, e.g. two runs of one
  scenario campaign), those are compared from the runs' own results (:func:`shared_scenario_columns`).

Changes are percent against the ACS in the same scenario (or its aggregate).

The first page is the **verdict** (:func:`verdict_tables`, docs/reports.md): for each pair of runs a headline
sentence, the share of each front dominated by the other on the shared objectives, the hypervolume of each on one
basis, and where each wins index by index at its best and at its compromise; always as changes against each
run's own ACS, never as absolutes (the runs may differ in road, comfort point or scenarios); then the caveats that
decide whether the comparison is fair.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

from ..campaign.parse import Campaign, CampaignError, load_campaign, parse_campaign
from ..common.results import RunResults, load_run
from .data import CHANGE_INDEXES, RADAR_INDEXES, select_designs

__all__ = [
    "CompareError",
    "ComparedRun",
    "ScenarioComparison",
    "build_comparison",
    "comparison_tables",
    "dominated_share",
    "evaluate_in_scenarios",
    "load_runs",
    "scenario_tables",
    "shared_indexes",
    "shared_scenario_columns",
    "verdict_tables",
]

# the per-scenario indexes a scenario comparison's page shows (data/scenario_changes.csv has every CHANGE_INDEXES)
PAGE_INDEXES = ("R_I", "D_pitch", "D_roll", "phi_static")


class CompareError(ValueError):
    """A directory given to ``compare`` holds no finished optimisation run (the message names it)."""


@dataclass(frozen=True)
class ComparedRun:
    """One run of a comparison: its label, results, campaign, feasible designs, front and compromise."""

    label: str
    run: RunResults
    campaign: Campaign
    feasible: pd.DataFrame
    front: pd.DataFrame
    compromise: pd.Series
    acs: pd.Series
    selected: pd.DataFrame = field(default_factory=pd.DataFrame)  # select_designs: compromise first, with "label"


def load_runs(directories: list[str | os.PathLike[str]]) -> list[ComparedRun]:
    """Load and check every run before anything is written.

    Raises
    ------
    CompareError
        If a directory holds no finished run, a run without a feasible Pareto front (e.g. a grid sweep), or
        fewer than one directory is given.
    """
    if not directories:
        raise CompareError("compare: no run directories given; expected one or more finished runs")
    runs, labels = [], []
    for directory in directories:
        d = Path(directory)
        try:
            run = load_run(d)
        except FileNotFoundError as error:
            raise CompareError(str(error)) from None
        if run.manifest.get("status") != "finished":
            raise CompareError(f"{d}: the run has not finished (status {run.manifest.get('status')!r})")
        campaign = parse_campaign((d / "campaign.toml").read_text(encoding="utf-8"), d / "campaign.toml")
        if campaign.kind != "optimisation" or run.pareto.empty:
            raise CompareError(
                f"{d}: run {campaign.name!r} has no feasible Pareto front to compare (kind {campaign.kind!r}, "
                f"{len(run.pareto)} front designs); compare takes optimisation runs"
            )
        label = campaign.name if campaign.name not in labels else f"{campaign.name} ({d.name})"
        labels.append(label)
        selected = select_designs(run.pareto, campaign)
        refs = run.references.set_index("configuration")
        if "acs" not in refs.index:
            raise CompareError(f"{d}: references.csv has no 'acs' row; rerun the campaign with this version")
        runs.append(
            ComparedRun(
                label,
                run,
                campaign,
                run.evaluations[run.evaluations.feasible],
                run.pareto.rename(columns=lambda c: c.split(" [")[0]),
                selected.iloc[0],
                refs.loc["acs"],
                selected,
            )
        )
    return runs


def shared_indexes(runs: list[ComparedRun], candidates=CHANGE_INDEXES) -> list[str]:
    """The ``candidates`` every run evaluated (finite for its compromise and its ACS), in order."""
    return [
        i
        for i in candidates
        if all(
            i in r.feasible.columns and np.isfinite(float(r.compromise.get(i, np.nan))) and i in r.acs.index
            for r in runs
        )
    ]


def _differences(runs: list[ComparedRun], shared: list[str]) -> list[str]:
    """Plain sentences on how the runs differ (variables, objectives, constraints, ACS reference)."""
    out = []
    for what, get in (
        ("variables", lambda r: tuple(r.campaign.variable_names)),
        ("objectives", lambda r: tuple(r.campaign.objectives)),
        (
            "constraints",
            lambda r: tuple(
                f"{c['index']} {'<=' if c['side'] == 'upper' else '>='} {c['bound']:.4g}"
                for c in r.run.manifest.get("constraints", [])
            ),
        ),
        ("suspension", lambda r: (r.campaign.base.suspension,)),
    ):
        values = {r.label: get(r) for r in runs}
        if len(set(values.values())) > 1:
            out.append(
                f"The runs differ in their {what}: "
                + "; ".join(f"{k}: {', '.join(map(str, v)) if v else '-'}" for k, v in values.items())
                + "."
            )
    every = [i for i in CHANGE_INDEXES if i not in shared]
    if every:
        out.append(f"Not every run has {', '.join(every)}: only the shared indexes are compared.")
    first = runs[0].acs
    for r in runs[1:]:
        same = all(np.isclose(float(r.acs[i]), float(first[i]), rtol=1e-9) for i in shared)
        if not same:
            out.append(
                f"The ACS reference of {r.label} differs from {runs[0].label}'s (another road, comfort point or "
                "vehicle): each run's changes and front are relative to its own ACS."
            )
    return out


def comparison_tables(runs: list[ComparedRun]) -> dict[str, pd.DataFrame]:
    """Every table of a comparison (module docstring), as DataFrames."""
    shared = shared_indexes(runs)
    objectives = [o for o in dict.fromkeys(o for r in runs for o in r.campaign.objectives) if o in shared]
    radar_indexes = list(dict.fromkeys([*(i for i in RADAR_INDEXES if i in shared), *objectives]))  # + phi_static
    tables: dict[str, pd.DataFrame] = {}
    tables["runs"] = pd.DataFrame(
        [
            {
                "run": r.label,
                "directory": str(r.run.directory),
                "suspension": r.campaign.base.suspension,
                "variables": ", ".join(r.campaign.variable_names),
                "objectives": ", ".join(r.campaign.objectives),
                "evaluations": len(r.run.evaluations),
                "feasible": len(r.feasible),
                "front": len(r.front),
            }
            for r in runs
        ]
    )
    tables["shared"] = pd.DataFrame({"index": shared})
    tables["differences"] = pd.DataFrame({"note": _differences(runs, shared)})
    changes, best = [], []
    for index in shared:
        row = {"index": index, "acs": float(runs[0].acs[index])}
        top = {"index": index, "acs": float(runs[0].acs[index])}
        higher = index.startswith("M_roll")
        for r in runs:
            ref = float(r.acs[index])
            value = float(r.compromise[index])
            row[r.label] = value
            row[f"{r.label} vs ACS [%]"] = 100 * (value - ref) / abs(ref) if ref else np.nan
            reached = float(r.feasible[index].max() if higher else r.feasible[index].min())
            top[r.label] = reached
            top[f"{r.label} vs ACS [%]"] = 100 * (reached - ref) / abs(ref) if ref else np.nan
        changes.append(row)
        best.append(top)
    tables["changes"] = pd.DataFrame(changes)
    tables["best"] = pd.DataFrame(best)
    union = pd.concat([r.feasible[radar_indexes] for r in runs] + [runs[0].acs[radar_indexes].to_frame().T])
    tables["radar_range"] = pd.DataFrame(
        {"index": radar_indexes, "min": union.min().to_numpy(float), "max": union.max().to_numpy(float)}
        | {"best": ["higher" if i.startswith("M_roll") else "lower" for i in radar_indexes]}
    )
    tables["radar"] = pd.DataFrame(
        [{"design": "acs"} | {i: float(runs[0].acs[i]) for i in radar_indexes}]
        + [{"design": r.label} | {i: float(r.compromise[i]) for i in radar_indexes} for r in runs]
    )
    fronts = []
    for r in runs:
        frame = r.front[objectives].copy()
        for o in objectives:
            frame[f"{o} / ACS"] = frame[o] / float(r.acs[o])
        frame.insert(0, "run", r.label)
        fronts.append(frame)
    tables["fronts"] = pd.concat(fronts, ignore_index=True)
    tables["compromises"] = pd.DataFrame(
        [{"run": r.label} | {v: float(r.compromise[v]) for v in r.campaign.variable_names} for r in runs]
    )
    return tables


@dataclass(frozen=True)
class ScenarioComparison:
    """The runs' selected designs across one set of scenarios.

    Attributes
    ----------
    source : str; the scenario campaign file, or "the runs' own scenarios"
    scenarios : tuple of (name, share) of the scenarios compared
    values : dict of run label -> pandas.DataFrame; one row per selected design (``label`` column, compromise
        first), one column per output
    acs : dict of run label -> pandas.Series; the ACS in the same scenarios (each run's own conventions)
    columns : list of str; the compared outputs: aggregates first, then ``<scenario>.<index>``
    notes : list of str; what the reader must know (which designs, where they were optimised, constraints met)
    """

    source: str
    scenarios: tuple[tuple[str, float], ...]
    values: dict[str, pd.DataFrame]
    acs: dict[str, pd.Series]
    columns: list[str]
    notes: list[str]


def _scenario_columns(names: list[str], scenarios: tuple[str, ...], available) -> list[str]:
    """Of ``available`` (column names), the aggregates (``kind(...)``) and then ``<scenario>.<index>`` for each
    index of :data:`CHANGE_INDEXES` and each scenario, in that order."""
    aggregates = [c for c in names if "(" in c and c in available]
    per = [f"{s}.{i}" for i in CHANGE_INDEXES for s in scenarios if f"{s}.{i}" in available]
    return list(dict.fromkeys(aggregates + per))


def shared_scenario_columns(runs: list[ComparedRun]) -> list[str]:
    """Scenario columns every run has for its compromise and its ACS (finite): aggregates, then
    ``<scenario>.<index>`` of the scenarios all runs share by name (empty if any run has no scenarios)."""
    if any(not r.campaign.base.scenarios for r in runs):
        return []
    names = [s.name for s in runs[0].campaign.base.scenarios]
    common = tuple(n for n in names if all(n in {s.name for s in r.campaign.base.scenarios} for r in runs))

    def finite(r: ComparedRun, c: str) -> bool:
        return c in r.acs.index and np.isfinite(float(r.compromise.get(c, np.nan))) and np.isfinite(float(r.acs[c]))

    objectives_first = [c for r in runs for c in r.campaign.objectives] + list(runs[0].compromise.index)
    columns = _scenario_columns(objectives_first, common, set(runs[0].compromise.index))
    return [c for c in columns if all(finite(r, c) for r in runs)]


def _stored_scenarios(runs: list[ComparedRun]) -> ScenarioComparison | None:
    columns = shared_scenario_columns(runs)
    if not columns:
        return None
    shares = {s.name: s.share for s in runs[0].campaign.base.scenarios}
    used = tuple((n, shares[n]) for n in shares if any(c.startswith(f"{n}.") for c in columns))
    notes = [
        "Each run's compromise from its own results, in the scenarios the runs share by name "
        f"({', '.join(n for n, _ in used)}); changes against each run's own ACS in the same scenario."
    ]
    first = runs[0].campaign.base
    for r in runs[1:]:
        if r.campaign.base.scenarios != first.scenarios or r.campaign.base.aggregates != first.aggregates:
            notes.append(
                f"{r.label}'s scenarios or aggregates are not defined as {runs[0].label}'s: columns of the same "
                "name may mean different operating points (use --scenarios FILE to evaluate both in one set)."
            )
    values = {r.label: r.compromise.to_frame().T.assign(label="compromise") for r in runs}
    return ScenarioComparison("the runs' own scenarios", used, values, {r.label: r.acs for r in runs}, columns, notes)


def _context_for(run: ComparedRun, scenarios: Campaign):
    """A :class:`study.campaign.design.DesignContext` of ``run``'s design (suspension, start, conventions, fixed values,
    variables) at the operating points of campaign ``scenarios`` (its base, scenarios and aggregates)."""
    from ..campaign.design import DesignContext

    r = run.campaign.base
    base = replace(
        scenarios.base,
        suspension=r.suspension,
        start=r.start,
        arb_convention=r.arb_convention,
        original_reading=r.original_reading,
        fixed=dict(r.fixed),
    )
    return DesignContext(base, run.campaign.variable_names)


def evaluate_in_scenarios(runs: list[ComparedRun], path: str | os.PathLike[str]) -> ScenarioComparison:
    """Evaluate every run's selected designs at the operating points of the scenario campaign ``path`` (module
    docstring), with the ACS there and ``path``'s constraints checked.

    Raises
    ------
    CompareError
        If ``path`` is not a valid campaign, has no ``[[scenarios]]``, or a run's design cannot be placed in it.
    """
    from ..campaign.design import FAILURES

    try:
        scenarios = load_campaign(path)
    except CampaignError as error:
        raise CompareError(f"--scenarios: {error}") from None
    if not scenarios.base.scenarios:
        raise CompareError(f"--scenarios: {path}: [scenarios] the campaign has no [[scenarios]] entries to compare in")
    contexts = {}
    for r in runs:
        try:
            contexts[r.label] = _context_for(r, scenarios)
        except (*FAILURES, ValueError) as error:
            raise CompareError(
                f"--scenarios: {path}: run {r.label!r} ({r.run.directory}) cannot be evaluated in its scenarios: "
                f"{error}"
            ) from None
    values, acs, notes = {}, {}, []
    base = scenarios.base
    for r in runs:
        ctx = contexts[r.label]
        designs = r.selected
        rows = []
        for _, design in designs.iterrows():
            x = design[list(r.campaign.variable_names)].to_numpy(float)
            out, error = ctx.evaluate(x)
            rows.append(dict(zip(ctx.columns, out, strict=True)) | {"label": design["label"]})
            if error:
                notes.append(f"{r.label} {design['label']} failed in {path}'s scenarios: {error}")
        values[r.label] = pd.DataFrame(rows)
        references = {name: ctx.reference(name) for name in scenarios.references_needed()}
        acs[r.label] = pd.Series(references["acs"])
        violated = []
        for c in scenarios.constraints:
            value = float(values[r.label].iloc[0][c.index])
            for side, bound in (("upper", c.upper), ("lower", c.lower)):
                if bound is None:
                    continue
                limit = bound.resolve(c.index, references)
                if not np.isfinite(value) or (value > limit if side == "upper" else value < limit):
                    violated.append(f"{c.index} {'<=' if side == 'upper' else '>='} {limit:.4g} (is {value:.4g})")
        if scenarios.constraints:
            notes.append(
                f"{r.label}'s compromise meets every constraint of {scenarios.name}"
                if not violated
                else f"{r.label}'s compromise violates {len(violated)} constraint(s) of {scenarios.name}: "
                + "; ".join(violated[:6])
                + (f"; and {len(violated) - 6} more" if len(violated) > 6 else "")
            )
        own = r.campaign.base
        differ = [
            what
            for what, a, b in (
                ("road and speed", own.road(), base.road()),
                ("comfort point", own.comfort_point(), base.comfort_point()),
                ("vehicle", own.vehicle_parameters(), base.vehicle_parameters()),
            )
            if a != b
        ]
        if differ or own.scenarios != base.scenarios:
            notes.append(
                f"{r.label} was optimised at other operating points (its {', '.join(differ or ['scenarios'])}); "
                f"here it is evaluated at {scenarios.name}'s."
            )
    notes.insert(
        0,
        f"Each run's selected designs (its variables and fixed values, its suspension and start) evaluated at the "
        f"operating points of {path} ({scenarios.name}: [base] and {len(base.scenarios)} scenarios), the ACS in the "
        "same scenarios; changes against the ACS in the same scenario.",
    )
    first = next(iter(contexts.values()))
    columns = _scenario_columns(
        list(scenarios.objectives) + [c.index for c in scenarios.constraints] + list(first.columns),
        tuple(s.name for s in base.scenarios),
        set.intersection(*(set(c.columns) for c in contexts.values())),
    )
    shares = tuple((s.name, s.share) for s in base.scenarios)
    return ScenarioComparison(str(path), shares, values, acs, columns, notes)


def scenario_tables(comparison: ScenarioComparison, labels: list[str]) -> dict[str, pd.DataFrame]:
    """``scenario_changes`` (one row per compared output: the ACS, each run's compromise and its change against
    the ACS in percent; with two runs, the second against the first) and ``scenario_designs`` (every selected
    design of every run, long format)."""
    rows = []
    for column in comparison.columns:
        ref = float(comparison.acs[labels[0]][column])
        row = {"index": column, "acs": ref}
        for label in labels:
            value = float(comparison.values[label].iloc[0][column])
            own = float(comparison.acs[label][column])
            row[label] = value
            row[f"{label} vs ACS [%]"] = 100 * (value - own) / abs(own) if own else np.nan
        if len(labels) == 2:
            a, b = row[labels[0]], row[labels[1]]
            row[f"{labels[1]} vs {labels[0]} [%]"] = 100 * (b - a) / abs(a) if a else np.nan
        rows.append(row)
    designs = []
    for label in labels:
        frame = comparison.values[label]
        acs = comparison.acs[label]
        for _, design in frame.iterrows():
            for column in comparison.columns:
                ref, value = float(acs[column]), float(design[column])
                designs.append(
                    {
                        "run": label,
                        "design": design["label"],
                        "index": column,
                        "value": value,
                        "acs": ref,
                        "vs ACS [%]": 100 * (value - ref) / abs(ref) if ref else np.nan,
                    }
                )
    return {
        "scenario_changes": pd.DataFrame(rows),
        "scenario_designs": pd.DataFrame(designs),
        "scenario_notes": pd.DataFrame({"note": comparison.notes}),
    }


def _pages(runs: list[ComparedRun], tables: dict[str, pd.DataFrame]):
    from . import figures

    labels = [r.label for r in runs]
    objectives = [c[: -len(" / ACS")] for c in tables["fronts"].columns if c.endswith(" / ACS")]
    pages = [
        ("verdict", "Verdict", lambda: figures.comparison_verdict_figure(tables, labels)),
        ("summary", "Comparison", lambda: figures.comparison_figure(tables, labels)),
    ]
    if len(objectives) >= 2:
        pages.append(("fronts", "Fronts overlaid", lambda: figures.fronts_figure(tables["fronts"], objectives, labels)))
    pages.append(
        (
            "radar",
            "Radar of the compromises",
            lambda: figures.radar_figure(tables["radar"], tables["radar_range"], scope="all runs' feasible designs"),
        )
    )
    if "scenario_changes" in tables:
        shown = tables["scenario_changes"]
        keep = shown["index"].map(lambda c: "(" in c or c.split(".", 1)[-1] in PAGE_INDEXES)
        pages.append(
            (
                "scenarios",
                "Across the scenarios",
                lambda: figures.scenario_comparison_figure(
                    shown[keep], labels, list(tables["scenario_notes"]["note"]), len(shown) - int(keep.sum())
                ),
            )
        )
    return [(f"{k + 1:02d}-{stem}", title, factory) for k, (stem, title, factory) in enumerate(pages)]


def build_comparison(
    directories: list[str | os.PathLike[str]],
    out: str | os.PathLike[str],
    scenarios: str | os.PathLike[str] | None = None,
) -> list[Path]:
    """Compare the runs in ``directories`` into ``out`` (module docstring), across the scenarios of campaign
    ``scenarios`` if given; returns the PNG paths and the PDF path (last). Every run and the scenario campaign
    are checked, and every design evaluated, before anything is written (:func:`load_runs`,
    :func:`evaluate_in_scenarios`)."""
    from ..common.atomic import write_csv
    from .pages import write_pages

    runs = load_runs(directories)
    across = evaluate_in_scenarios(runs, scenarios) if scenarios is not None else _stored_scenarios(runs)
    tables = comparison_tables(runs) | verdict_tables(runs)
    if across is not None:
        tables |= scenario_tables(across, [r.label for r in runs])
    out = Path(out)
    (out / "data").mkdir(parents=True, exist_ok=True)
    for name, frame in tables.items():
        write_csv(out / "data" / f"{name}.csv", frame)
    return write_pages(_pages(runs, tables), out, "comparison of " + ", ".join(r.label for r in runs))


LIGHT_DAMPING = 0.1
"""A body mode of the ACS with damping ratio below this is lightly damped: a gain against such a baseline is partly
one that more conventional damping would also give, which the verdict's caveats say."""


def _normalised(frame: pd.DataFrame, objectives: list[str], senses: list[str], acs: pd.Series) -> np.ndarray:
    """Objective values against the run's own ACS, every one minimised: ``value / ACS`` (min) or ``ACS / value``
    (max); shape (n, n_objectives)."""
    columns = []
    for o, sense in zip(objectives, senses, strict=True):
        v, ref = frame[o].to_numpy(float), float(acs[o])
        with np.errstate(divide="ignore", invalid="ignore"):
            columns.append(v / ref if sense == "min" else np.where(v > 0, ref / v, np.inf))
    return np.column_stack(columns) if columns else np.empty((len(frame), 0))


def dominated_share(a: np.ndarray, b: np.ndarray, chunk: int = 512) -> float:
    """The share of the points ``a`` (n, m; minimised) that some point of ``b`` (k, m) dominates: no worse in
    every objective and better in one."""
    if not len(a) or not len(b):
        return float("nan")
    hit = np.zeros(len(a), dtype=bool)
    for start in range(0, len(a), chunk):
        x = a[start : start + chunk, None, :]
        no_worse = np.all(b[None, :, :] <= x, axis=2)
        better = np.any(b[None, :, :] < x, axis=2)
        hit[start : start + chunk] = np.any(no_worse & better, axis=1)
    return float(hit.mean())


def _senses(run: ComparedRun) -> dict[str, str]:
    return dict(zip(run.campaign.objectives, run.campaign.objective_senses, strict=True))


def _best_change(run: ComparedRun, index: str, higher: bool) -> float:
    ref = float(run.acs[index])
    values = run.feasible[index].to_numpy(float)
    reached = float(np.nanmax(values) if higher else np.nanmin(values))
    return 100 * (reached - ref) / abs(ref) if ref else np.nan


def _caveats(runs: list[ComparedRun]) -> list[str]:
    """What decides whether the comparison is fair: variables that differ, another road, comfort point, band or
    scenarios, different budgets, a run unconverged or too small, a lightly damped baseline."""
    out = []
    names = {r.label: set(r.campaign.variable_names) for r in runs}
    for a in runs:
        for b in runs:
            if a.label < b.label or a is b:
                continue
            only_a, only_b = sorted(names[a.label] - names[b.label]), sorted(names[b.label] - names[a.label])
            if only_a or only_b:
                out.append(
                    f"Different design freedom: {a.label} varies {', '.join(only_a) or 'nothing more'}, "
                    f"{b.label} varies {', '.join(only_b) or 'nothing more'} that the other does not"
                    + (
                        "; springs and dampers are retuned by one run only, so this is not like for like."
                        if {"k_s_front", "c_s_front"} & (set(only_a) ^ set(only_b))
                        else "."
                    )
                )
    first = runs[0].campaign.base
    for r in runs[1:]:
        b = r.campaign.base
        differ = [
            what
            for what, x, y in (
                ("road and speed", first.road(), b.road()),
                ("comfort point", first.comfort_point(), b.comfort_point()),
                ("band", first.frequency_grid(), b.frequency_grid()),
                ("vehicle", first.vehicle_parameters(), b.vehicle_parameters()),
                ("scenarios", first.scenarios, b.scenarios),
                (
                    "handling",
                    (first.lateral_acceleration, first.limit_roll_angle),
                    (b.lateral_acceleration, b.limit_roll_angle),
                ),
            )
            if x != y
        ]
        if differ:
            out.append(
                f"{r.label} and {runs[0].label} differ in their {', '.join(differ)}: their values are not comparable "
                "as absolutes; every number here is a change against each run's own ACS."
            )
    budgets = {r.label: len(r.run.evaluations) for r in runs}
    if len(set(budgets.values())) > 1:
        out.append(
            "Different budgets: "
            + ", ".join(f"{label} {n} evaluations" for label, n in budgets.items())
            + "; the larger search may owe part of its front to its budget, not to its suspension."
        )
    from .verdict import convergence_warnings

    for r in runs:
        out += [f"{r.label}: {w}" for w in convergence_warnings(r.run.history, len(r.front), len(r.run.evaluations))]
    acs = runs[0].acs
    light = [
        f"{m.removeprefix('zeta_').replace('_', ' ')} ζ {float(acs[m]):.3f}"
        for m in ("zeta_body_bounce", "zeta_body_pitch", "zeta_body_roll")
        if m in acs.index and float(acs[m]) < LIGHT_DAMPING
    ]
    if light:
        out.append(
            f"The ACS baseline is lightly damped ({', '.join(light)}): part of any gain against it is what more "
            "damping would give a conventional suspension too; compare the runs with each other, not only with it."
        )
    return out


def verdict_tables(runs: list[ComparedRun]) -> dict[str, pd.DataFrame]:
    """The verdict page's tables (module docstring).

    Returns
    -------
    dict of DataFrames:
        ``pairs``: one row per pair of runs ``a, b``: ``objectives`` (shared, same sense), ``a_dominated_by_b``,
        ``b_dominated_by_a`` (shares of each front, 0-1), ``hv_a``, ``hv_b`` (hypervolume of each front on the
        shared objectives, each against its own ACS, reference point 2), ``headline``;
        ``wins``: one row per shared index and ``at`` ("best", "compromise"): each run's change against its own
        ACS [%] and the ``winner``;
        ``caveats``: ``note``.
    """
    from ..common.scoring import normalised_hypervolume

    shared = shared_indexes(runs)
    pairs, wins = [], []
    for i, a in enumerate(runs):
        for b in runs[i + 1 :]:
            sa, sb = _senses(a), _senses(b)
            objectives = [o for o in sa if o in sb and sa[o] == sb[o] and o in shared]
            senses = [sa[o] for o in objectives]
            fa = _normalised(a.front, objectives, senses, a.acs)
            fb = _normalised(b.front, objectives, senses, b.acs)
            ones = np.ones(len(objectives))
            hv_a = normalised_hypervolume(fa, ones, ones) if objectives else np.nan
            hv_b = normalised_hypervolume(fb, ones, ones) if objectives else np.nan
            a_by_b, b_by_a = dominated_share(fa, fb), dominated_share(fb, fa)
            ahead, behind = [], []
            for index in shared:
                higher = index.startswith("M_roll") or sa.get(index) == "max"
                ca, cb = _best_change(a, index, higher), _best_change(b, index, higher)
                ka = 100 * (float(a.compromise[index]) / float(a.acs[index]) - 1) if float(a.acs[index]) else np.nan
                kb = 100 * (float(b.compromise[index]) / float(b.acs[index]) - 1) if float(b.acs[index]) else np.nan
                for at, x, y in (("best", ca, cb), ("compromise", ka, kb)):
                    if not (np.isfinite(x) and np.isfinite(y)) or abs(x - y) < 0.05:
                        winner = "tie"
                    else:
                        winner = a.label if (x > y) == higher else b.label
                    wins.append(
                        {"a": a.label, "b": b.label, "index": index, "at": at, "a [%]": x, "b [%]": y}
                        | {"higher_is_better": higher, "winner": winner}
                    )
                    if at == "best" and index in objectives:
                        (ahead if winner == a.label else behind if winner == b.label else []).append(
                            f"{index} ({x:+.1f} % against {y:+.1f} %)"
                        )
            on = ", ".join(objectives) or "no shared objective"
            text = (
                f"{a.label} against {b.label}, each against its own ACS, on {on}: "
                f"{100 * b_by_a:.0f} % of {b.label}'s front is dominated by {a.label}'s and {100 * a_by_b:.0f} % of "
                f"{a.label}'s by {b.label}'s; hypervolume {hv_a:.3g} against {hv_b:.3g}. "
                + (
                    f"At its best, {a.label} is ahead on {', '.join(ahead)}"
                    if ahead
                    else f"{a.label} is ahead on no objective"
                )
                + (f"; {b.label} on {', '.join(behind)}." if behind else f"; {b.label} on none.")
            )
            pairs.append(
                {"a": a.label, "b": b.label, "objectives": ", ".join(objectives)}
                | {"a_dominated_by_b": a_by_b, "b_dominated_by_a": b_by_a, "hv_a": hv_a, "hv_b": hv_b, "headline": text}
            )
    return {
        "verdict_pairs": pd.DataFrame(pairs),
        "verdict_wins": pd.DataFrame(wins),
        "verdict_caveats": pd.DataFrame({"note": _caveats(runs)}),
    }
