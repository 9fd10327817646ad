"""The robustness page of an optimisation with ``[[uncertain]]`` parameters: the selected designs and the ACS
over a sample of the operating parameters (:mod:`study.campaign.uncertainty`, :mod:`study.campaign.robustness`).

Per design and index: the mean and the 5-95 % band over the sample, the probability that a constraint is
violated (a failed evaluation counting as violated), and the probability that an accumulator reaches its gas
law's limit. The page states the sample (size, seed, Latin hypercube) and each parameter's distribution.
"""

from __future__ import annotations

import hashlib
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd

from ..campaign.parse import Campaign
from ..campaign.robustness import Evaluate, evaluate_over, per_design, summarise
from ..campaign.scenarios import aggregated_output
from ..campaign.uncertainty import CHARGE_TEMPERATURE, sample
from . import figures

__all__ = ["DESIGNS_PER_TABLE", "cached_robustness_table", "robustness_figure", "robustness_table"]

DESIGNS_PER_TABLE = 3  # columns of designs in one table of the page


def _indexes(campaign: Campaign, columns: tuple[str, ...], bounds) -> list[str]:
    wanted = [*map(_plain_index, campaign.objectives), *(b.index for b in bounds), "phi_static", "M_roll_limit"]
    return [i for i in dict.fromkeys(wanted) if i in columns]


def _plain_index(name: str) -> str:
    """The base output an objective of a scenario campaign aggregates (``max(R_I)``, ``exposure(R_I over a+b)``:
    ``R_I``); any other name unchanged. The sample is evaluated at the base's operating point."""
    return aggregated_output(name) or name


def _base_bounds(campaign: Campaign, constraints: list[dict]) -> list[SimpleNamespace]:
    """The constraints as they bound the base's outputs: a plain campaign's as they are; a scenario campaign's
    expanded ones of a scenario that changes nothing (its bound is the base's), under the output's plain name."""
    nominal = {s.name for s in campaign.base.scenarios if not s.overrides}
    out = []
    for c in constraints:
        index = c["index"]
        if campaign.base.scenarios:
            scenario, _, rest = index.partition(".")
            if scenario not in nominal or not rest:
                continue
            index = rest
        out.append(SimpleNamespace(index=index, side=c["side"], value=c["bound"]))
    return out


def robustness_table(
    campaign: Campaign, selected: pd.DataFrame, constraints: list[dict], evaluate: Evaluate = per_design
) -> pd.DataFrame:
    """The statistics of the selected designs and the ACS over the campaign's ``[[uncertain]]`` sample.

    Parameters
    ----------
    campaign : Campaign; with ``uncertain`` entries
    selected : pandas.DataFrame; the selected designs (:func:`study.report.data.select_designs`), plain names
    constraints : list of dict; the run manifest's ``constraints`` (``index``, ``side``, ``bound``)
    evaluate : callable; how a chunk of designs is evaluated (:func:`study.campaign.robustness.evaluate_over`)

    Returns
    -------
    pandas.DataFrame
        One row per design (``design``: its label, or "ACS") and index: the columns of
        :func:`study.campaign.robustness.summarise`.
    """
    base = campaign.base
    plain = replace(base, scenarios=(), aggregates=())
    points = sample(campaign.uncertain, campaign.robustness_samples, campaign.robustness_seed)
    names = campaign.variable_names
    designs = selected[list(names)].to_numpy(float) if len(selected) else np.empty((0, len(names)))
    values, errors, columns = evaluate_over(plain, names, designs, campaign.uncertain, points, evaluate=evaluate)
    bounds = _base_bounds(campaign, constraints)
    indexes = _indexes(campaign, columns, bounds)
    labels = [*selected["label"], "ACS"] if len(selected) else ["ACS"]
    frames = []
    for k, label in enumerate(labels):
        frame = summarise(values[:, k], errors[:, k], columns, indexes, bounds)
        frame.insert(0, "design", label)
        frames.append(frame)
    return pd.concat(frames, ignore_index=True)


def cached_robustness_table(
    data_directory: Path,
    campaign: Campaign,
    selected: pd.DataFrame,
    constraints: list[dict],
    evaluate: Evaluate | None = None,
) -> pd.DataFrame:
    """:func:`robustness_table`, read back from ``data_directory/robustness.csv`` when that was computed for the
    same campaign file, selected designs, model and evaluation source and libraries (its ``key`` column), else
    computed: a report's drawing processes, each of which recomputes the report's tables, then evaluate the
    sample once (``evaluate`` None: :func:`study.campaign.robustness.per_design`)."""
    from ..common.provenance import evaluation_source_hash, library_versions, model_source_hash

    names = list(campaign.variable_names)
    designs = selected[names].to_numpy(float) if len(selected) else np.empty((0, len(names)))
    # what the table follows from: the campaign, the designs, the model's and the evaluation's source, this
    # module (which indexes and bounds), the libraries; not a version string someone must remember to bump
    determines = [
        campaign.source,
        model_source_hash(),
        evaluation_source_hash(),
        hashlib.sha256(Path(__file__).read_bytes()).hexdigest(),
        repr(sorted(library_versions().items())),
    ]
    digest = hashlib.sha256("\n".join(determines).encode() + designs.tobytes()).hexdigest()[:24]
    path = Path(data_directory) / "robustness.csv"
    if path.exists():
        try:
            saved = pd.read_csv(path)
        except (OSError, ValueError, pd.errors.ParserError):
            saved = None
        if saved is not None and "key" in saved and len(saved) and (saved["key"] == digest).all():
            return saved
    table = robustness_table(campaign, selected, constraints, evaluate or per_design)
    return table.assign(key=digest)


def _describe(u) -> str:
    def q(v: float) -> str:
        return f"{v - 273.15:.4g} C" if u.unit == "K" else f"{v:.4g} {u.unit}"

    shape = "uniform" if u.distribution == "uniform" else f"{u.distribution} (mean {q(u.mean)}, sd {u.sd:.4g} {u.unit})"
    return f"{u.name}: {shape} within [{q(u.low)}, {q(u.high)}]"


def robustness_figure(campaign: Campaign, table: pd.DataFrame, units: dict[str, str]):
    """The robustness page (module docstring) from :func:`robustness_table`'s frame; angles in degrees."""
    fig = figures._page()
    fig.text(0.06, 0.975, "Robustness: the selected designs away from nominal conditions", fontsize=13,
             weight="bold", va="top")  # fmt: skip
    about = [
        f"{campaign.robustness_samples} operating points, a Latin-hypercube sample (seed {campaign.robustness_seed}) "
        "of:",
        *[_describe(u) for u in campaign.uncertain],
        f"Gas temperature: P_p and the mean circuit pressure scale with T / {CHARGE_TEMPERATURE:g} K (fixed gas "
        "masses; the closed circuit's gas keeps its volume), so the capacity scales with its inverse. "
        "A payload is a point mass on the centre line: it adds to the sprung mass, moves the CG and adds to the "
        "pitch inertia.",
        "Per design and index: mean and 5-95 % band over the points; P(viol.): share of the points where the "
        "index breaks its constraint (a failed evaluation counts); P(gas): share where an accumulator's gas is "
        "compressed to nothing or its diaphragm bottoms out. With n points a share p has a standard error of "
        "about sqrt(p (1 - p) / n).",
    ]
    y = figures._text_block(fig, 0.94, "The sample", about, width=118)
    designs = list(dict.fromkeys(table["design"]))
    indexes = list(dict.fromkeys(table["index"]))
    cell = table.set_index(["index", "design"])
    spread_rows, risk_rows = [], []
    for index in indexes:
        unit = units.get(index, "")
        scale, shown_unit = (np.degrees(1.0), "deg") if unit == "rad" else (1.0, unit)
        row = {"index": index, "unit": shown_unit}
        for d in designs:
            c = cell.loc[(index, d)]
            row[d] = f"{c['mean'] * scale:.3g} [{c['p05'] * scale:.3g}, {c['p95'] * scale:.3g}]"
        spread_rows.append(row)
        if np.isfinite(cell.loc[(index, designs[0]), "p_violation"]) or np.isfinite(
            cell.loc[(index, designs[-1]), "p_violation"]
        ):
            risk_rows.append(
                {"constraint on": index} | {d: _share(cell.loc[(index, d), "p_violation"]) for d in designs}
            )
    first = cell.xs(indexes[0], level="index")
    risk_rows.append({"constraint on": "gas-law limit"} | {d: _share(first.loc[d, "gas_limit"]) for d in designs})
    risk_rows.append({"constraint on": "failed evaluation"} | {d: _share(first.loc[d, "failed"]) for d in designs})
    fig.text(0.06, y, "Mean [5 %, 95 %] over the sample", fontsize=10, weight="bold", va="top")
    spread = pd.DataFrame(spread_rows)
    y -= 0.02
    for k in range(0, len(designs), DESIGNS_PER_TABLE):  # a readable width: a few designs a table
        part = spread[["index", "unit", *designs[k : k + DESIGNS_PER_TABLE]]]
        h = figures._rows_height(len(part), 7)
        figures._table(fig.add_axes([0.06, y - h, 0.88, h]), part, fontsize=7)
        y -= h + 0.015
    y -= 0.02
    fig.text(0.06, y, "Probability over the sample", fontsize=10, weight="bold", va="top")
    risk = pd.DataFrame(risk_rows)
    h = figures._rows_height(len(risk), 7)
    figures._table(fig.add_axes([0.06, y - 0.02 - h, 0.88, h]), risk, fontsize=7)
    return fig


def _share(p: float) -> str:
    return "-" if not np.isfinite(p) else f"{p:.1%}"
