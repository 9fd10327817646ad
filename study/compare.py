"""Comparisons across finished runs: ``python -m study compare RUN_DIR... --out DIR``.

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
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .campaign import Campaign, parse_campaign
from .report_data import CHANGE_INDEXES, RADAR_INDEXES, select_designs
from .results import RunResults, load_run

__all__ = ["CompareError", "ComparedRun", "build_comparison", "comparison_tables", "load_runs", "shared_indexes"]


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
        if campaign.kind != "nsga2" or run.pareto.empty:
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
    radar_indexes = [i for i in RADAR_INDEXES if i in shared]
    objectives = [o for o in dict.fromkeys(o for r in runs for o in r.campaign.objectives) if o in shared]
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


def _pages(runs: list[ComparedRun], tables: dict[str, pd.DataFrame]):
    from . import figures

    labels = [r.label for r in runs]
    objectives = [c[: -len(" / ACS")] for c in tables["fronts"].columns if c.endswith(" / ACS")]
    pages = [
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
    return [(f"{k + 1:02d}-{stem}", title, factory) for k, (stem, title, factory) in enumerate(pages)]


def build_comparison(directories: list[str | os.PathLike[str]], out: str | os.PathLike[str]) -> list[Path]:
    """Compare the runs in ``directories`` into ``out`` (module docstring); returns the PNG paths and the PDF
    path (last). Every run is checked before anything is written (:func:`load_runs`)."""
    from .atomic import write_csv
    from .report import write_pages

    runs = load_runs(directories)
    tables = comparison_tables(runs)
    out = Path(out)
    (out / "data").mkdir(parents=True, exist_ok=True)
    for name, frame in tables.items():
        write_csv(out / "data" / f"{name}.csv", frame)
    return write_pages(_pages(runs, tables), out, "comparison of " + ", ".join(r.label for r in runs))
