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
from model.modal import MODE_LABELS
from model.response import direct_response
from model.statics import arb_roll_moment, prihps_roll_moment
from model.system import LinearModel

from .campaign import Campaign, parse_campaign
from .design import DesignContext
from .results import RunResults, load_run

__all__ = ["RADAR_INDEXES", "ReportData", "compute_report_data", "select_designs"]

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


def select_designs(pareto: pd.DataFrame, campaign: Campaign) -> pd.DataFrame:
    """The best compromise and the best design in each objective (module docstring), one row each, with a
    ``label`` column; plain column names (units stripped)."""
    front = pareto.rename(columns=lambda c: c.split(" [")[0])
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
        from .atomic import write_csv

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


def _histories(ctx: DesignContext, models: dict[str, LinearModel]) -> pd.DataFrame:
    """Time histories of every campaign manoeuvre for the ACS and the compromise (every 5th sample)."""
    from model.transient import simulate

    frames = []
    for name, solver, manoeuvre in ctx.manoeuvres:
        for config in ("acs", "compromise"):
            if config not in models:
                continue
            r = simulate(models[config], manoeuvre, ctx.transient_comfort, solver=solver)
            keep = slice(None, None, 5)
            frame = pd.DataFrame(
                {
                    "manoeuvre": name,
                    "kind": manoeuvre.kind,
                    "configuration": config,
                    "time_s": r.time[keep],
                    "deceleration": r.inputs.deceleration[keep],
                    "lateral_acceleration": r.inputs.lateral[keep],
                    "pitch_rad": r.displacement[keep, 1],
                    "roll_rad": r.displacement[keep, 2],
                    "tyre_load_min_n": r.tyre_load[keep].min(axis=1),
                }
            )
            for corner, column in zip(("fl", "fr", "rl", "rr"), r.travel.T, strict=True):
                frame[f"travel_{corner}_m"] = column[keep]
            for channel, values in r.patient.items():
                frame[f"{channel}_m_s2"] = values[keep]
            frames.append(frame)
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def compute_report_data(directory: str | Path) -> ReportData:
    """Load a run and compute every table its report shows."""
    run = load_run(directory)
    campaign = parse_campaign(
        (Path(directory) / "campaign.toml").read_text(encoding="utf-8"), Path(directory) / "campaign.toml"
    )
    ctx = DesignContext(campaign.base, campaign.variable_names)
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
    refs = pd.concat([refs, extra]) if extra is not None else refs
    summary = refs.loc[list(PAPER_DESIGNS), [c for c in ctx.columns if c in refs.columns]].T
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
    feasible = run.evaluations[run.evaluations.feasible]
    tables["radar_range"] = pd.DataFrame(
        {
            "index": RADAR_INDEXES,
            "min": [feasible[i].min() for i in RADAR_INDEXES],
            "max": [feasible[i].max() for i in RADAR_INDEXES],
        }
    )
    radar = []
    for name in PAPER_DESIGNS:
        radar.append({"design": name} | {i: refs.loc[name, i] for i in RADAR_INDEXES})
    for _, row in selected.iterrows():
        radar.append({"design": row["label"]} | {i: row[i] for i in RADAR_INDEXES})
    tables["radar"] = pd.DataFrame(radar)
    models = {name: campaign.base.paper_model(name) for name in PAPER_DESIGNS}
    if len(selected):
        compromise = selected.iloc[0]
        models["compromise"] = ctx.model(np.array([compromise[v] for v in campaign.variable_names], dtype=float))
    tables["spectra"], tables["mode_energy"] = _spectra(ctx, models)
    tables["hydraulic_forces"] = _forces(ctx, models)
    tables["roll_moment"] = _roll_moments(models, campaign.base.limit_roll_angle)
    tables["manoeuvres"] = _histories(ctx, models)
    tables["references"] = refs.reset_index()
    return ReportData(run, campaign, tables)
