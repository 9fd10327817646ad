"""The report of a ``kind = "sensitivity"`` run: the indices of every analysed output, a verdict naming the
variables that matter for each, and ranked bar charts.

:func:`sensitivity_data` reads the run's evaluations back, checks that they are the campaign's sample in SALib's
order (regenerated from the campaign: a pure function of it) and computes the indices with
:func:`study.campaign.sensitivity.analyse`; :func:`sensitivity_pages` draws them. The rule for "matters" is the
one :mod:`study.campaign.sensitivity` states, and the verdict page states it too, with the sample size and the
confidence level, so that a reader can judge the intervals.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..campaign.design import DesignContext
from ..campaign.parse import Campaign
from ..campaign.sensitivity import analyse, evaluations_needed, sample
from ..common.results import RunResults
from . import figures

__all__ = ["BARS_PER_PAGE", "sensitivity_data", "sensitivity_pages", "verdict_lines"]

BARS_PER_PAGE = 4  # indexes (one bar chart each) per page


def _method_text(campaign: Campaign) -> str:
    s, d = campaign.sensitivity, len(campaign.variables)
    n = evaluations_needed(s, d)
    if s.method == "sobol":
        order = "first, total and second order" if s.second_order else "first and total order"
        return (
            f"Sobol' indices ({order}), Saltelli sample of N = {s.samples} base points ({n} evaluations), seed "
            f"{s.seed}; {s.confidence:.0%} bootstrap intervals, {s.resamples} resamples"
        )
    return (
        f"Morris screening, {s.samples} trajectories on {s.levels} levels ({n} evaluations), seed {s.seed}; "
        f"{s.confidence:.0%} bootstrap intervals, {s.resamples} resamples"
    )


def rule_text(campaign: Campaign) -> str:
    """The "matters" rule of the campaign's method, as the verdict states it."""
    s = campaign.sensitivity
    if s.method == "sobol":
        return (
            f"A variable matters for an index if its total index ST exceeds {s.threshold:g} (it explains more than "
            f"{s.threshold:.0%} of the index's variance over the box, alone or with others) and the "
            f"{s.confidence:.0%} interval of ST excludes 0."
        )
    return (
        f"A variable matters for an index if its mu* (mean absolute elementary effect) exceeds {s.threshold:g} "
        f"times the largest mu* of that index and the {s.confidence:.0%} interval of mu* excludes 0."
    )


def sensitivity_data(run: RunResults, campaign: Campaign, ctx: DesignContext):
    """Every table of a sensitivity run's report (a :class:`study.report.data.ReportData`).

    Tables: ``indices`` (one row per index and variable: the method's indices, ``matters``, ``rank`` by ST or
    mu*), ``pairs`` (Sobol S2 per pair, second-order studies), ``outputs`` (per index: unit, samples, failed,
    mean, standard deviation, minimum, maximum over the sample, the share of variance of first-order effects
    ``sum_S1``, whether it was analysed and why not), ``run_info``.

    Raises
    ------
    ValueError
        If the run's evaluations are not the campaign's sample (a damaged or edited run).
    """
    from .data import ReportData, _run_info

    spec = campaign.sensitivity
    names = list(campaign.variable_names)
    ev = run.evaluations
    xs = sample(spec, campaign.variables)
    got = ev[names].to_numpy(float)
    if got.shape != xs.shape or not np.allclose(got, xs, rtol=1e-12, atol=0.0):
        raise ValueError(
            f"{run.directory}: the evaluations ({len(got)} rows) are not the campaign's sample ({len(xs)} points, "
            "SALib's order); rerun the study with --restart"
        )
    units = ctx.outputs
    indices, pairs, outputs = [], [], []
    for index in spec.indexes:
        y = ev[index].to_numpy(float)
        failed = int(np.sum(~np.isfinite(y)))
        finite = y[np.isfinite(y)]
        row = {
            "index": index,
            "unit": units.get(index, ""),
            "samples": len(y),
            "failed": failed,
            "mean": float(np.mean(finite)) if finite.size else np.nan,
            "std": float(np.std(finite, ddof=1)) if finite.size > 1 else np.nan,
            "min": float(np.min(finite)) if finite.size else np.nan,
            "max": float(np.max(finite)) if finite.size else np.nan,
            "sum_S1": np.nan,
            "analysed": False,
            "note": "",
        }
        if failed:
            row["note"] = f"{failed} of {len(y)} sample points failed: no estimator is defined"
        elif not np.std(y) > 1e-12 * max(abs(float(np.mean(y))), 1e-300):
            row["note"] = "constant over the box: no variance to share"
        else:
            frame, s2 = analyse(spec, campaign.variables, xs, y)
            frame.insert(0, "index", index)
            key = "ST" if spec.method == "sobol" else "mu_star"
            frame["rank"] = frame[key].rank(ascending=False, method="first").astype(int)
            indices.append(frame)
            if len(s2):
                s2.insert(0, "index", index)
                pairs.append(s2)
            row["analysed"] = True
            if spec.method == "sobol":
                row["sum_S1"] = float(frame.S1.sum())
        outputs.append(row)
    columns = ["index", "variable"]
    tables = {
        "indices": pd.concat(indices, ignore_index=True) if indices else pd.DataFrame(columns=columns),
        "pairs": pd.concat(pairs, ignore_index=True) if pairs else pd.DataFrame(columns=["index", "variable_1"]),
        "outputs": pd.DataFrame(outputs),
    }
    info = _run_info(run, campaign, units)
    info.loc[info.item == "algorithm", "value"] = _method_text(campaign)
    info.loc[info.item == "objectives", ["item", "value"]] = ["indexes analysed", ", ".join(spec.indexes)]
    failed = int((~np.isfinite(ev[list(spec.indexes)].to_numpy(float))).any(axis=1).sum())
    m = run.manifest
    info.loc[info.item == "evaluations", "value"] = (
        f"{len(ev)} ({m.get('evaluations_computed')} computed, {m.get('evaluations_cached')} from cache); "
        f"{failed} failed"
    )
    tables["run_info"] = info
    return ReportData(run, campaign, tables)


def _quantity(value: float, unit: str) -> str:
    v, u = figures._engineering(value, unit)
    return f"{v:.3g} {u if u != '1' else ''}".strip()


def verdict_lines(campaign: Campaign, tables: dict[str, pd.DataFrame]) -> list[str]:
    """One line per analysed output: the variables that matter for it (ranked, with their indices and
    intervals) and those that do not; an output left out says why."""
    spec = campaign.sensitivity
    sobol = spec.method == "sobol"
    lines = []
    indices = tables["indices"]
    for out in tables["outputs"].itertuples():
        if not out.analysed:
            lines.append(f"{out.index}: not analysed ({out.note}).")
            continue
        rows = indices[indices["index"] == out.index].sort_values("rank")
        if sobol:
            cells = [f"{r.variable} ST {r.ST:.2f} ± {r.ST_conf:.2f} (S1 {r.S1:.2f})" for r in rows.itertuples()]
        else:
            cells = [
                f"{r.variable} mu* {_quantity(r.mu_star, out.unit)} ± {_quantity(r.mu_star_conf, out.unit)} "
                f"({r.mu_star_share:.0%} of the largest)"
                for r in rows.itertuples()
            ]
        matters = [c for c, m in zip(cells, rows.matters, strict=True) if m]
        rest = [r.variable for r in rows.itertuples() if not r.matters]
        head = f"{out.index}: " + ("; ".join(matters) if matters else "no variable matters")
        tail = f". Not: {', '.join(rest)}." if rest else "."
        extra = ""
        if sobol:
            interactions = max(0.0, 1.0 - out.sum_S1)
            extra = f" First-order effects explain {out.sum_S1:.0%} of the variance" + (
                f", interactions about {interactions:.0%}." if out.sum_S1 < 0.9 else " (all of it, within the error)."
            )
        lines.append(head + tail + extra)
    return lines


def _box_table(outputs: pd.DataFrame) -> pd.DataFrame:
    """The analysed outputs' spread over the sample, angles in degrees, counts as text."""
    shown = outputs[["index", "unit", "samples", "failed", "mean", "std", "min", "max"]].copy()
    angles = shown.unit == "rad"
    for column in ("mean", "std", "min", "max"):
        shown[column] = shown[column].astype(float)
        shown.loc[angles, column] = np.degrees(shown.loc[angles, column])
    shown.loc[angles, "unit"] = "deg"
    for column in ("samples", "failed"):
        shown[column] = shown[column].astype(int).astype(str)
    return shown


def _verdict_figure(data):
    c, t = data.campaign, data.tables
    fig = figures._page()
    fig.text(0.06, 0.975, f"Verdict: {c.name} (sensitivity)", fontsize=13, weight="bold", va="top")
    info = [f"{r.item}: {r.value}" for r in t["run_info"].itertuples()]
    y = figures._text_block(fig, 0.94, "What was run", info, width=118, size=7)
    y = figures._text_block(fig, y, "The rule", [rule_text(c)], width=118)
    y = figures._text_block(fig, y, "Which variables matter, per index (ranked)", verdict_lines(c, t), width=118,
                            bottom=0.30, rest=" (the indices table)")  # fmt: skip
    shown = _box_table(t["outputs"])
    fig.text(0.06, y, "The indexes over the box (the spread the indices share out)", fontsize=10, weight="bold",
             va="top")  # fmt: skip
    h = figures._rows_height(len(shown), 7)
    figures._table(fig.add_axes([0.06, y - 0.02 - h, 0.88, h]), shown, fontsize=7)
    if len(t["pairs"]):
        pairs = t["pairs"]
        top = pairs.loc[pairs.groupby("index", sort=False)["S2"].idxmax()]
        lines = [
            f"{r.index}: {r.variable_1} x {r.variable_2}, S2 = {r.S2:.2f} ± {r.S2_conf:.2f}" for r in top.itertuples()
        ]
        figures._text_block(fig, y - 0.04 - h, "Strongest pair interaction per index (second-order S2)", lines,
                            width=118, bottom=0.05)  # fmt: skip
    return fig


def _title(index: str) -> str:
    """The index's label as the other reports print it, with its name when that differs."""
    label = figures.LABELS.get(index, index).split(" [")[0]
    return label if label == index else f"{label}  ({index})"


def _bars(ax, rows: pd.DataFrame, sobol: bool, out) -> None:
    """One index's ranked bars; ``out`` its row of the ``outputs`` table (unit, mean, std over the sample)."""
    index, unit = out["index"], out["unit"]
    rows = rows.sort_values("rank")
    y = np.arange(len(rows))[::-1]
    if sobol:
        h = 0.38
        ax.barh(y + h / 2, rows.ST, h, xerr=rows.ST_conf, color="#d62728", label="ST (total)", capsize=2)
        ax.barh(y - h / 2, rows.S1, h, xerr=rows.S1_conf, color="#1f77b4", label="S1 (first order)", capsize=2)
        ax.set_xlabel("share of the index's variance")
        low = min(0.0, float(np.nanmin(rows.S1 - rows.S1_conf)), float(np.nanmin(rows.ST - rows.ST_conf)))
        high = max(1.0, float(np.nanmax(rows.S1 + rows.S1_conf)), float(np.nanmax(rows.ST + rows.ST_conf)))
        ax.set_xlim(low - 0.02, high + 0.02)
    else:
        shown, u = figures._engineering(1.0, unit)
        scale = shown
        ax.barh(y, rows.mu_star * scale, 0.6, xerr=rows.mu_star_conf * scale, color="#d62728", label="mu*", capsize=2)
        ax.plot(rows.sigma * scale, y, "D", color="black", markerfacecolor="white", markersize=5,
                label="sigma")  # fmt: skip
        ax.set_xlabel(f"mean |elementary effect| [{u}] over the variable's whole range")
    ax.axvline(0.0, color="#555555", linewidth=0.6)
    ax.set_yticks(y, [f"{v}{' *' if m else ''}" for v, m in zip(rows.variable, rows.matters, strict=True)])
    ax.set_title(_title(index), fontsize=10, loc="left")
    spread = f"over the box: {_quantity(out['mean'], unit)} ± {_quantity(out['std'], unit)} (mean ± sd)"
    ax.set_title(spread, fontsize=8, loc="right", color="#444444")
    ax.grid(axis="x", alpha=0.3)


def _bar_figure(data, chosen: list[str]):
    c, t = data.campaign, data.tables
    sobol = c.sensitivity.method == "sobol"
    fig = figures._page()
    fig.text(0.06, 0.975, "Sensitivity indices, ranked" + (" (S1 and ST)" if sobol else " (Morris)"), fontsize=12,
             weight="bold", va="top")  # fmt: skip
    outputs = t["outputs"].set_index("index", drop=False)
    axes = fig.subplots(len(chosen), 1, squeeze=False)[:, 0]
    for ax, index in zip(axes, chosen, strict=True):
        _bars(ax, t["indices"][t["indices"]["index"] == index], sobol, outputs.loc[index])
    figures._layout(fig, 0.11, 0.93)
    fig.subplots_adjust(hspace=0.5)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper right", bbox_to_anchor=(0.9, 0.985), fontsize=8, ncol=len(labels))
    figures._caption(
        fig,
        f"Bars: the index estimate; whiskers: its {c.sensitivity.confidence:.0%} bootstrap interval"
        + ("" if sobol else "; diamonds: sigma, the spread of the effects (interactions, non-linearity)")
        + "; * the variable matters (verdict page).\n"
        + _method_text(c)
        + ".",
    )
    return fig


def sensitivity_pages(data) -> list:
    """The report's pages (file stem, bookmark title, figure factory): the verdict, then the ranked bar charts,
    :data:`BARS_PER_PAGE` indexes a page, then the table of every index."""
    t = data.tables
    pages = [("verdict", f"Verdict: {data.campaign.name}", lambda: _verdict_figure(data))]
    analysed = list(t["outputs"].loc[t["outputs"].analysed.astype(bool), "index"])
    for k in range(0, len(analysed), BARS_PER_PAGE):
        chosen = analysed[k : k + BARS_PER_PAGE]
        pages.append(
            (
                f"indices-{k // BARS_PER_PAGE + 1}",
                f"Indices: {', '.join(chosen)}",
                lambda c=chosen: _bar_figure(data, c),
            )
        )
    table = t["indices"].drop(columns=["matters"], errors="ignore").copy()
    if "matters" in t["indices"]:
        table["matters"] = np.where(t["indices"].matters.astype(bool), "yes", "no")
    for j, _ in enumerate(range(figures.table_page_count(table))):
        pages.append(
            (
                f"indices-table-{j + 1}",
                "Indices table",
                lambda j=j: figures.table_page(table, "Every index and variable", j),
            )
        )
    return pages
