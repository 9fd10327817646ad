"""Report figures. Every function takes DataFrames (never live model objects) and returns a
:class:`matplotlib.figure.Figure` of one page size (A4 portrait, :data:`PAGE`); nothing here touches
matplotlib's global state.

Conventions an engineer expects: spectra on log-log axes with 1-2-5 ticks, the Wk weighting and the mode
frequencies marked; ISO 2631-1 Annex C comfort bands behind every R_I axis; log axes for log-spaced sweeps;
Pareto axes on the feasible region with the paper's designs drawn; tables paginated, never cut.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from model.modal import MODE_LABELS

if TYPE_CHECKING:  # matplotlib is imported when the first page is drawn, not with this module
    from matplotlib.figure import Figure

__all__ = [
    "COMFORT_BANDS",
    "PAGE",
    "acceleration_psd_figure",
    "comparison_figure",
    "comparison_verdict_figure",
    "contour_figure",
    "convergence_figure",
    "detail_figure",
    "fronts_figure",
    "hydraulic_force_figure",
    "mesd_spectra_figure",
    "mode_energy_figure",
    "parallel_figure",
    "pareto_figure",
    "radar_figure",
    "roll_moment_family_figure",
    "roll_moment_figure",
    "scenario_figure",
    "sweep_figure",
    "sweep_summary_figure",
    "table_page",
    "table_page_count",
    "table_pages",
    "verdict_figure",
    "verdict_figures",
    "warning_lines",
]

PAGE = (8.27, 11.69)  # A4 portrait, inches: every page of every report
COLOURS = {"acs": "#444444", "apr_ihps_original": "#1f77b4", "apr_ihps_optimized": "#2ca02c", "compromise": "#d62728"}
# further designs (best in each objective, other runs): distinct from the four above and from each other
EXTRA_COLOURS = ("#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f")
MARKERS = {"acs": "*", "apr_ihps_original": "s", "apr_ihps_optimized": "^", "compromise": "D"}
NAMES = {
    "acs": "ACS",
    "apr_ihps_original": "original APR-IHPS (App. 2)",
    "apr_ihps_optimized": "optimised APR-IHPS (Table 1)",
    "compromise": "best compromise (this run)",
}
SHORT = {"acs": "ACS", "apr_ihps_original": "original", "apr_ihps_optimized": "Table 1", "compromise": "compromise"}
LABELS = {
    "R_I": "R_I [m/s²]",
    "sigma_PAD": "σ_PAD [deg]",
    "sigma_RAD": "σ_RAD [deg]",
    "phi_static": "φ_static [deg]",
    "D_bounce": "D_bounce [J]",
    "D_pitch": "D_pitch [J]",
    "D_roll": "D_roll [J]",
    "gamma_SWS_front": "γ(σ_SWS) front",
    "gamma_SWS_rear": "γ(σ_SWS) rear",
    "gamma_TDF_front": "γ(σ_TDF) front",
    "gamma_TDF_rear": "γ(σ_TDF) rear",
    "M_roll_limit": "roll moment at limit [N m]",
}
# ISO 2631-1:1997 Annex C, likely reactions to the frequency-weighted RMS acceleration (m/s^2); the bands overlap
COMFORT_BANDS = (
    (0.0, 0.315, "not uncomfortable"),
    (0.315, 0.63, "a little uncomfortable"),
    (0.5, 1.0, "fairly uncomfortable"),
    (0.8, 1.6, "uncomfortable"),
    (1.25, 2.5, "very uncomfortable"),
    (2.0, np.inf, "extremely uncomfortable"),
)
MODE_LABEL_GAP = 0.045  # decades: mode lines closer than this on a log frequency axis share one label
MAX_LINES = 600  # parallel coordinates: at most about this many front designs drawn
PAPER_CA_RANGE = (3e-10, 6.19e-10)  # m^3/Pa, the paper's design range for C_a (Section 4)


OVERLAY = "overlay"  # gid of a text drawn over another on purpose (a table's bold header)


def _text_artists(fig: Figure) -> list:
    """Every visible, non-empty text of ``fig``: figure texts, and per axes its texts, title, axis labels, tick
    labels and legend texts (a polar axes' labels included)."""
    texts = list(fig.texts)
    for ax in fig.axes:
        texts += [*ax.texts, ax.title, ax._left_title, ax._right_title]
        for axis in (ax.xaxis, ax.yaxis):
            texts.append(axis.label)
            lo, hi = sorted(axis.get_view_interval())
            span = (hi - lo) * 1e-9
            drawn = [t for t in axis.get_major_ticks() if lo - span <= t.get_loc() <= hi + span]  # the others are not
            texts += [t.label1 for t in drawn] + [t.label2 for t in drawn]
        legend = ax.get_legend()
        if legend is not None:
            texts += list(legend.get_texts())
    for legend in fig.legends:
        texts += list(legend.get_texts())
    return [t for t in texts if t.get_visible() and t.get_text().strip() and t.get_gid() != OVERLAY]


def layout_problems(fig: Figure, tolerance: float = 1.0) -> list[str]:
    """Texts of ``fig`` that overlap another text or leave the figure, as plain descriptions (empty: clean).

    Every text's extent is taken from a real draw (``get_window_extent``, pixels at the figure's dpi); two
    texts overlap when their boxes share more than ``tolerance`` pixels in both directions; a text leaves the
    figure when its box extends more than ``tolerance`` pixels beyond it. Tick labels hidden by the axis (outside
    the view limits) are not drawn and not counted."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.text import Text

    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    renderer = canvas.get_renderer()
    fig.draw(renderer)
    page = fig.bbox
    boxes = []
    for t in _text_artists(fig):
        try:
            box = Text.get_window_extent(t, renderer)  # the text alone (an annotation's includes its arrow)
        except (RuntimeError, ValueError):
            continue
        if box.width <= 0 or box.height <= 0:
            continue
        boxes.append((t, box))
    out = []
    for t, box in boxes:
        if (
            box.x0 < page.x0 - tolerance
            or box.y0 < page.y0 - tolerance
            or box.x1 > page.x1 + tolerance
            or box.y1 > page.y1 + tolerance
        ):
            out.append(f"leaves the page: {t.get_text()[:60]!r}")
    for i, (a, box_a) in enumerate(boxes):
        for b, box_b in boxes[i + 1 :]:
            dx = min(box_a.x1, box_b.x1) - max(box_a.x0, box_b.x0)
            dy = min(box_a.y1, box_b.y1) - max(box_a.y0, box_b.y0)
            if dx > tolerance and dy > tolerance:
                out.append(f"overlap: {a.get_text()[:40]!r} and {b.get_text()[:40]!r}")
    return out


def _colour(name: str, i: int = 0) -> str:
    return COLOURS.get(name, EXTRA_COLOURS[i % len(EXTRA_COLOURS)])


def _caption(fig: Figure, text: str) -> None:
    fig.text(0.5, 0.022, text, ha="center", va="bottom", fontsize=8, wrap=True)


def _layout(fig: Figure, bottom: float, top: float) -> None:
    """Fixed margins (much faster than tight_layout, and the same on every page)."""
    fig.subplots_adjust(left=0.12, right=0.9, bottom=bottom, top=top, hspace=0.32, wspace=0.38)


def _engineering(value: float, unit: str) -> tuple[float, str]:
    """Angles in degrees; everything else as given (the verdict's change table)."""
    return (float(np.degrees(value)), "deg") if unit == "rad" else (float(value), unit)


def _ordinal(n: int) -> str:
    """``n`` as an English ordinal: 2nd, 3rd, 4th, 11th, 21st."""
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def _page(size: tuple[float, float] = PAGE) -> Figure:
    from matplotlib.figure import Figure

    return Figure(figsize=size)


def _fmt(value: float) -> str:
    if not np.isfinite(value):
        return "-"
    return f"{value:.4g}"


def _log_ticks(axis) -> None:
    """1-2-5 ticks with plain labels on a log axis (``ax.xaxis`` or ``ax.yaxis``), no minor ticks."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullLocator

    axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0), numticks=30))
    axis.set_major_formatter(FuncFormatter(_plain))
    axis.set_minor_locator(NullLocator())


def _plain(value: float, _position=None) -> str:
    return f"{value:g}"


def _decades(axis) -> None:
    """Major ticks at the decades of a log axis, no minor ticks (log-scaled PSD axes span 5 decades)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullLocator

    axis.set_major_locator(LogLocator(base=10, numticks=8))
    axis.set_major_formatter(FuncFormatter(_power_of_ten))
    axis.set_minor_locator(NullLocator())


_SUPERSCRIPTS = str.maketrans("-0123456789", "\u207b\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079")


def _power_of_ten(value: float, _position=None) -> str:
    """A decade as 10 with a Unicode superscript exponent ("10⁻³"): the look of matplotlib's default log labels
    without its mathtext, whose parser costs a report a few tenths of a second to set up."""
    if value <= 0 or not np.isfinite(value):
        return ""
    exponent = round(float(np.log10(value)))
    if not np.isclose(value, 10.0**exponent, rtol=1e-9):
        return _plain(value)
    return "10" + str(exponent).translate(_SUPERSCRIPTS)


def _comfort_bands(ax, axis: str = "y") -> None:
    """Shade the ISO 2631-1 Annex C bands that the current R_I axis range crosses and name those whose name fits
    in its band's visible part without touching the previous name (the bands overlap; a name never leaves the
    axes)."""
    lo, hi = ax.get_ylim() if axis == "y" else ax.get_xlim()
    shades = ("#e8f5e9", "#fffde7", "#fff3e0", "#ffebee", "#fce4ec", "#f3e5f5")
    box = ax.get_position()
    size = ax.figure.get_size_inches() * 72.0  # points
    length = (box.height * size[1]) if axis == "y" else (box.width * size[0])  # the axis's length, points
    fontsize, taken = 6.0, -np.inf  # taken: where the last name ends, points along the axis
    for k, (a, b, name) in enumerate(COMFORT_BANDS):
        if b < lo or a > hi:
            continue
        span = ax.axhspan if axis == "y" else ax.axvspan
        a_in, b_in = max(a, lo), min(b, hi)
        span(a_in, b_in, color=shades[k], zorder=0, lw=0)
        text = f"ISO 2631-1: {name}"
        start, end = ((a_in - lo) / (hi - lo) * length, (b_in - lo) / (hi - lo) * length)
        need = 1.4 * fontsize if axis == "y" else 0.62 * fontsize * (len(text) + 1)
        if end - start < need or start < taken:
            continue
        if axis == "y":
            mid = (a_in + b_in) / 2
            ax.text(
                0.99,
                mid,
                text,
                transform=ax.get_yaxis_transform(),
                ha="right",
                va="center",
                fontsize=fontsize,
                color="#555555",
                zorder=1,
            )
            taken = (start + end) / 2 + 0.7 * fontsize
        else:
            ax.text(
                a_in,
                0.01,
                " " + text,
                transform=ax.get_xaxis_transform(),
                ha="left",
                va="bottom",
                fontsize=fontsize,
                color="#555555",
                zorder=1,
            )
            taken = start + need
    (ax.set_ylim if axis == "y" else ax.set_xlim)(lo, hi)


def _table(ax, frame: pd.DataFrame, fontsize: float = 7, col_labels=None) -> None:
    """``frame`` as an aligned monospace table at the top of ``ax`` (axis off): one text object per table, which
    draws about a hundred times faster than matplotlib's cell tables."""
    ax.axis("off")
    if frame.empty:
        ax.text(0, 1, "(none)", fontsize=fontsize, va="top", transform=ax.transAxes)
        return
    labels = [_short_aggregate(str(c)) for c in (col_labels or list(frame.columns))]
    cells = [
        [_short_aggregate(v) if isinstance(v, str) else _fmt(float(v)) for v in row]
        for row in frame.itertuples(index=False)
    ]
    widths = [max(len(labels[k]), *(len(r[k]) for r in cells)) for k in range(len(labels))]
    line = "  ".join(label.ljust(w) for label, w in zip(labels, widths, strict=True))
    rows = ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in cells]
    # a table wider than its axes is set smaller rather than cut at the page edge (monospace: 0.6 em a character)
    available = ax.get_position().width * ax.figure.get_figwidth() * 72.0
    fontsize = min(fontsize, available / (0.61 * len(line)))
    ax.text(
        0,
        1,
        line + "\n" + "\n".join(rows),
        transform=ax.transAxes,
        va="top",
        ha="left",
        fontsize=fontsize,
        family="monospace",
        linespacing=1.45,
    )
    ax.text(
        0,
        1,
        line,
        transform=ax.transAxes,
        va="top",
        ha="left",
        fontsize=fontsize,
        family="monospace",
        weight="bold",
        linespacing=1.45,
        gid=OVERLAY,  # drawn over the table's own first line on purpose: not an overlap
    )


def _rows_height(n: int, fontsize: float) -> float:
    """Figure-height share of a monospace table of ``n`` rows and a header at ``fontsize``."""
    return (n + 1) * fontsize * 1.45 / 72 / PAGE[1] + 0.004


def _text_block(
    fig: Figure,
    y: float,
    title: str,
    lines: list[str],
    width: int = 120,
    size: float = 7.5,
    *,
    bottom: float | None = None,
    rest: str = "",
) -> float:
    """Write a titled block of wrapped lines from height ``y`` (figure fraction) down; returns the next y.

    With ``bottom``, the lines that would go below it are left out and a last line says how many, and ``rest``
    where they are."""
    import textwrap

    line_height = 0.0145
    fig.text(0.06, y, title, fontsize=10, weight="bold", va="top")
    y -= 0.022
    wrapped = [textwrap.wrap(line, width) or [""] for line in lines]
    if bottom is not None:
        room, used = int((y - bottom) / line_height), 0
        for k, parts in enumerate(wrapped):
            if used + len(parts) > room - (1 if k < len(wrapped) - 1 else 0):
                wrapped = [*wrapped[:k], [f"... and {len(wrapped) - k} more{rest}"]]
                break
            used += len(parts)
    for parts in wrapped:
        for k, part in enumerate(parts):
            fig.text(0.06 if k == 0 else 0.08, y, part, fontsize=size, va="top")
            y -= line_height
    return y - 0.008


WARNING_TAGS = {
    "model": "MODEL",
    "finding": "FINDING",
    "requirement": "REQUIREMENT MISSED",
    "baseline": "BASELINE FAILS",
    "handling": "HANDLING",
    "reference": "REFERENCE INFEASIBLE",
    "valve": "VALVE/BOUND",
    "modes": "MODES",
    "convergence": "CONVERGENCE",
    "front": "FRONT",
}
LINE_HEIGHT = 0.0145  # figure fraction per line of a text block
WARNING_WIDTH = 112  # characters a warning line is wrapped at (7.5 pt on the page's text width)


def warning_lines(warnings: pd.DataFrame) -> list[str]:
    """The verdict's warnings as printed: heaviest first (their order in ``warnings``), each tagged with its
    kind (``kind`` column, :data:`study.report.verdict.WARNING_KINDS`)."""
    if not len(warnings):
        return []
    kinds = warnings["kind"] if "kind" in warnings else ["front"] * len(warnings)
    return [
        f"- {WARNING_TAGS.get(k, str(k).upper())}: {_short_aggregate(w)}"
        for k, w in zip(kinds, warnings["warning"], strict=True)
    ]


def _lines_fitting(lines: list[str], y: float, bottom: float, width: int = WARNING_WIDTH) -> int:
    """How many of ``lines`` (whole, wrapped at ``width``) fit in a text block from ``y`` down to ``bottom``."""
    import textwrap

    room = int((y - 0.022 - bottom) / LINE_HEIGHT)
    used = 0
    for k, line in enumerate(lines):
        used += len(textwrap.wrap(line, width) or [""])
        if used > room:
            return k
    return len(lines)


def _verdict_head(
    fig: Figure,
    title: str,
    headline: list[str],
    info: pd.DataFrame,
    recommended: pd.DataFrame | None,
    changes: pd.DataFrame | None,
) -> float:
    """Everything on the verdict page above the warnings; returns the height where the warnings start."""
    fig.text(0.06, 0.975, title, fontsize=15, weight="bold", va="top")
    y = 0.945
    if headline:
        y = _text_block(fig, y, "Verdict", [_short_aggregate(line) for line in headline], 105, 8.5)
    y = _text_block(
        fig, y, "What was run", [f"{r.item}: {_short_aggregate(str(r.value))}" for r in info.itertuples()], 125, 7
    )
    if recommended is not None and len(recommended):
        shown = pd.DataFrame(
            {
                "quantity": recommended.quantity,
                "value": [f"{v:.4g} {u}" for v, u in zip(recommended.value_eng, recommended.unit_eng, strict=True)],
                "SI": [f"{v:.4g} {u}" for v, u in zip(recommended.value, recommended.unit, strict=True)],
                "": recommended.note,
            }
        )
        fig.text(0.06, y, "Recommended design (the best compromise of the front)", fontsize=10, weight="bold", va="top")
        h = _rows_height(len(shown), 7.5)
        _table(fig.add_axes([0.06, y - 0.02 - h, 0.88, h]), shown, fontsize=7.5)
        y -= 0.04 + h
    if changes is not None and len(changes):
        refs = [c[len("change_vs_") : -len(" [%]")] for c in changes.columns if c.startswith("change_vs_")]
        values = [_engineering(v, u) for v, u in zip(changes.compromise, changes.unit, strict=True)]
        shown = pd.DataFrame(
            {
                "index": [LABELS.get(i, i).split(" [")[0] for i in changes["index"]],
                "unit": [u or "1" for _, u in values],
                "compromise": [f"{v:.4g}" for v, _ in values],
            }
            | {f"vs {SHORT.get(r, r)} [%]": [f"{v:+.1f}" for v in changes[f"change_vs_{r} [%]"]] for r in refs}
            | {"better": changes.better}
        )
        fig.text(0.06, y, "Change of the recommended design (negative: lower)", fontsize=10, weight="bold", va="top")
        h = _rows_height(len(shown), 7.5)
        _table(fig.add_axes([0.06, y - 0.02 - h, 0.88, h]), shown, fontsize=7.5)
        y -= 0.04 + h
    return y


def verdict_figures(
    title: str,
    info: pd.DataFrame,
    recommended: pd.DataFrame | None,
    changes: pd.DataFrame | None,
    warnings: pd.DataFrame,
    headline: list[str] = (),
) -> list:
    """The verdict page and as many continuation pages as its warnings need (never cut), as figure factories.

    Page 1: the headline, what was run, the recommended design in engineering units, its change against the ACS
    and the paper's designs, and the warnings heaviest first; the warnings that do not fit continue on the next
    page(s), with the same numbering."""
    lines = warning_lines(warnings) or ["none"]
    probe = _page()
    first = _lines_fitting(lines, _verdict_head(probe, title, list(headline), info, recommended, changes), 0.035)
    chunks, k = [lines[:first]], first
    while k < len(lines):
        n = max(1, _lines_fitting(lines[k:], 0.945, 0.035))
        chunks.append(lines[k : k + n])
        k += n
    total = len(lines) if len(warnings) else 0

    def page(j: int):
        fig = _page()
        if j == 0:
            y = _verdict_head(fig, title, list(headline), info, recommended, changes)
        else:
            fig.text(0.06, 0.975, f"{title} (continued)", fontsize=15, weight="bold", va="top")
            y = 0.945
        done = sum(len(c) for c in chunks[:j])
        if not chunks[j]:  # none fits under the head: they all start on the next page
            fig.text(
                0.06, y, f"Warnings ({total}): on the next page, heaviest first", fontsize=10, weight="bold", va="top"
            )
            return fig
        span = f"{done + 1}-{done + len(chunks[j])} of {total}" if len(chunks) > 1 else f"{total}"
        more = "; continued on the next page" if j < len(chunks) - 1 else ""
        _text_block(fig, y, f"Warnings, heaviest first ({span}{more})", chunks[j], WARNING_WIDTH, 7.5)
        return fig

    return [lambda j=j: page(j) for j in range(len(chunks))]


def verdict_figure(
    title: str,
    info: pd.DataFrame,
    recommended: pd.DataFrame | None,
    changes: pd.DataFrame | None,
    warnings: pd.DataFrame,
    headline: list[str] = (),
) -> Figure:
    """The first verdict page (:func:`verdict_figures`; further warnings are on its continuation pages)."""
    return verdict_figures(title, info, recommended, changes, warnings, headline)[0]


UNITS = {"phi_static": "rad", "sigma_PAD": "rad", "sigma_RAD": "rad", "M_roll_limit": "N m", "R_I": "m/s^2"}


def _unit_of(index: str) -> str:
    """The SI unit of a report index (``D_*``: J; a ratio: 1): of the output an aggregate (``max(R_I)``,
    ``exposure(R_I over a+b)``) or a scenario's column (``urban.R_I``) is made of, and of a manoeuvre's metric
    (``brake.pitch_peak``: rad)."""
    from model.indexes import INDEX_UNITS
    from model.transient import TRANSIENT_UNITS

    from ..campaign.scenarios import aggregated_output

    aggregate = aggregated_output(index)
    if aggregate:
        return _unit_of(aggregate)
    if index in UNITS:
        return UNITS[index]
    if index in INDEX_UNITS:
        return INDEX_UNITS[index] or "1"
    if "." in index:
        rest = index.partition(".")[2]
        metric = rest.rpartition(".")[2]
        if metric in TRANSIENT_UNITS:
            return TRANSIENT_UNITS[metric] or "1"
        return _unit_of(rest)
    return "J" if index.startswith("D_") else "1"


def _degrees(frame, columns: list[str]):
    """A copy of ``frame`` (DataFrame or Series) with ``columns`` (angles in rad) in degrees."""
    out = frame.copy()
    for c in columns:
        if c in out.index if isinstance(out, pd.Series) else c in out.columns:
            out[c] = np.degrees(out[c].astype(float)) if not isinstance(out, pd.Series) else np.degrees(float(out[c]))
    return out


def _in_unit(value: float, unit: str) -> tuple[float, str]:
    """A value in the unit its table shows: angles in degrees, others as given (``1`` for a ratio)."""
    v, u = _engineering(value, unit)
    return v, u or "1"


def detail_figure(
    constraints: pd.DataFrame, bounds: pd.DataFrame, modes: pd.DataFrame, units: dict[str, str] | None = None
) -> Figure:
    """Second page: how each constraint bears on the front, where each variable sits in its box (bounds with
    their units), and the modal table (natural frequency and damping ratio of every mode). Angles in degrees."""
    units = units or {}
    fig = _page()
    y = 0.965
    if len(constraints):
        rows = [
            (c, _in_unit(c.bound, units.get(c.index, "")), _in_unit(c.compromise, units.get(c.index, "")))
            for c in constraints.itertuples()
        ]
        shown = pd.DataFrame(
            {
                "constraint": [f"{c.index} {'<=' if c.side == 'upper' else '>='}" for c, _, _ in rows],
                "bound": [_fmt(b[0]) for _, b, _ in rows],
                "unit": [b[1] for _, b, _ in rows],
                "compromise": [_fmt(v[0]) for _, _, v in rows],
                "margin [%]": [f"{v:.2f}" for v in constraints["margin [%]"]],
                "active on front": [
                    f"{a} of {n}" for a, n in zip(constraints.active_on_front, constraints.front_size, strict=True)
                ],
                "violated by [% of evaluations]": [f"{100 * v:.1f}" for v in constraints.violated_share],
                "status": constraints.status,
            }
        )
        fig.text(0.06, y, "Constraints (active: within 1 % of the bound)", fontsize=10, weight="bold", va="top")
        h = _rows_height(len(shown), 7)
        _table(fig.add_axes([0.06, y - 0.02 - h, 0.88, h]), shown)
        y -= 0.05 + h
    if len(bounds):
        eng = [_in_unit(1.0, units.get(v, "")) for v in bounds.variable]
        scale = [e[0] for e in eng]  # 1 for SI units, 180/pi for angles
        shown = pd.DataFrame(
            {
                "variable": bounds.variable,
                "unit": [e[1] for e in eng],
                "low": [_fmt(k * v) for k, v in zip(scale, bounds.low, strict=True)],
                "high": [_fmt(k * v) for k, v in zip(scale, bounds.high, strict=True)],
                "scale": bounds.scale,
                "front range": [
                    f"{_fmt(k * a)} to {_fmt(k * b)}"
                    for k, a, b in zip(scale, bounds.front_min, bounds.front_max, strict=True)
                ],
                "share of range [%]": [f"{100 * v:.1f}" for v in bounds.front_spread],
                "compromise": [_fmt(k * v) for k, v in zip(scale, bounds.compromise, strict=True)],
                "at bound": [a or "-" for a in bounds.at_bound],
                "front pinned": [p or "-" for p in bounds.pinned],
            }
        )
        fig.text(
            0.06,
            y,
            "Design variables (at a bound: within 1 % of the range)",
            fontsize=10,
            weight="bold",
            va="top",
        )
        h = _rows_height(len(shown), 7)
        _table(fig.add_axes([0.06, y - 0.02 - h, 0.88, h]), shown)
        y -= 0.05 + h
    if len(modes):
        configs = [c[2:-5] for c in modes.columns if c.startswith("f_")]
        shown = pd.DataFrame(
            {"mode": [m.replace("_", " ") for m in modes["mode"]]}
            | {
                f"{SHORT.get(c, c)}: f [Hz], ζ [1]": [
                    f"{f:.3f}, ζ {z:.3f}" for f, z in zip(modes[f"f_{c} [Hz]"], modes[f"zeta_{c}"], strict=True)
                ]
                for c in configs
            }
        )
        fig.text(0.06, y, "Modes: undamped natural frequency and damping ratio", fontsize=10, weight="bold", va="top")
        h = _rows_height(len(shown), 7)
        _table(fig.add_axes([0.06, y - 0.02 - h, 0.88, h]), shown)
    return fig


ROWS_PER_PAGE = 48


def table_page_count(frame: pd.DataFrame, rows_per_page: int = ROWS_PER_PAGE) -> int:
    """How many pages :func:`table_page` needs for ``frame``."""
    return max(1, int(np.ceil(len(frame) / rows_per_page)))


def table_page(frame: pd.DataFrame, title: str, page: int, rows_per_page: int = ROWS_PER_PAGE) -> Figure:
    """Page ``page`` (from 0) of a long table split into pages of ``rows_per_page`` rows, numbers to 4 digits."""
    n = table_page_count(frame, rows_per_page)
    part = frame.iloc[page * rows_per_page : (page + 1) * rows_per_page]
    fig = _page()
    fig.text(0.06, 0.975, f"{title}" + (f" ({page + 1}/{n})" if n > 1 else ""), fontsize=11, weight="bold", va="top")
    h = min(0.9, _rows_height(len(part), 6.5))
    _table(fig.add_axes([0.04, 0.95 - h, 0.92, h]), part, fontsize=6.5)
    return fig


def table_pages(frame: pd.DataFrame, title: str, rows_per_page: int = ROWS_PER_PAGE) -> list[Figure]:
    """Every page of a long table (:func:`table_page`)."""
    return [table_page(frame, title, k, rows_per_page) for k in range(table_page_count(frame, rows_per_page))]


def sweep_summary_figure(
    title: str,
    info: pd.DataFrame,
    summary: pd.DataFrame,
    workable_share: float,
    warnings: pd.DataFrame,
    notes: list[str] = (),
    units: dict[str, str] | None = None,
) -> Figure:
    """First page of a sweep report: range, fixed values, the best point in each index (with its unit, angles
    in degrees) and the workable share."""
    fig = _page()
    fig.text(0.06, 0.975, title, fontsize=15, weight="bold", va="top")
    y = _text_block(
        fig, 0.945, "What was run", [f"{r.item}: {_short_aggregate(str(r.value))}" for r in info.itertuples()], 125, 7
    )
    y = _text_block(
        fig,
        y,
        "Workable region",
        [
            f"{100 * workable_share:.1f} % of the grid is workable (feasible under the campaign's constraints, or, "
            "without constraints, R_I no worse than the ACS's).",
            *notes,
        ],
    )
    units = units or {}
    factor = [_in_unit(1.0, units.get(i, "")) for i in summary["index"]]  # degrees for an angle
    shown = pd.DataFrame(
        {
            "index": [LABELS.get(i, i).split(" [")[0] for i in summary["index"]],
            "unit": [u for _, u in factor],
            "best": [_fmt(k * v) for (k, _), v in zip(factor, summary.best, strict=True)],
            "at": summary["at"],
            "ACS": [_fmt(k * v) for (k, _), v in zip(factor, summary.acs, strict=True)],
            "change vs ACS [%]": [f"{v:+.1f}" for v in summary["change_vs_acs [%]"]],
            "worst": [_fmt(k * v) for (k, _), v in zip(factor, summary.worst, strict=True)],
        }
    )
    fig.text(
        0.06, y, "Best point of the sweep in each index (roll moment: largest)", fontsize=10, weight="bold", va="top"
    )
    h = _rows_height(len(shown), 7.5)
    _table(fig.add_axes([0.06, y - 0.02 - h, 0.88, h]), shown, fontsize=7.5)
    y -= 0.05 + h
    if len(warnings):
        _text_block(fig, y, "Warnings, heaviest first", warning_lines(warnings), WARNING_WIDTH, 7.5)
    return fig


def radar_figure(radar: pd.DataFrame, ranges: pd.DataFrame, scope: str = "the run's feasible designs") -> Figure:
    """Fig. 14: indexes normalised as chi = (x - min) / (max - min), min and max over ``ranges`` (which should
    cover every design drawn, so that nothing leaves the chart)."""
    fig = _page()
    ax = fig.add_axes([0.14, 0.36, 0.72, 0.52], projection="polar")
    names = list(ranges["index"])
    lo, hi = ranges["min"].to_numpy(float), ranges["max"].to_numpy(float)
    span = np.where(hi > lo, hi - lo, 1.0)
    flip = (ranges["best"] == "higher").to_numpy(bool) if "best" in ranges else np.zeros(len(names), bool)
    angles = np.linspace(0, 2 * np.pi, len(names), endpoint=False)
    extra = 0

    def chi_of(values: np.ndarray) -> np.ndarray:  # 0 at the best end of each axis (the centre), 1 at the worst
        chi = (values - lo) / span
        return np.where(flip, 1.0 - chi, chi)

    for _, row in radar.iterrows():
        design = row["design"]
        chi = chi_of(row[names].to_numpy(float))
        if design in COLOURS:
            colour, style, width = COLOURS[design], "-", 2.0
        else:
            colour, style, width = EXTRA_COLOURS[extra % len(EXTRA_COLOURS)], "--", 1.2
            extra += 1
        ax.plot(
            np.append(angles, angles[0]),
            np.append(chi, chi[0]),
            style,
            label=NAMES.get(design, design),
            color=colour,
            lw=width,
            marker=MARKERS.get(design, "."),
            ms=4,
        )
    top = max(1.0, float(np.nanmax(chi_of(radar[names].to_numpy(float)))))
    ax.set_rlim(0, top * 1.02)
    ax.set_rticks([0, 0.25, 0.5, 0.75, 1.0])
    ax.tick_params(axis="y", labelsize=7)
    ax.set_xticks(angles)
    ax.set_xticklabels([LABELS.get(n, n).split(" [")[0] for n in names], fontsize=8)
    ax.tick_params(axis="x", pad=12)
    ax.set_title("Normalised indexes χ: the centre is best (0), the rim worst (1)", fontsize=11, pad=28)
    fig.legend(*ax.get_legend_handles_labels(), loc="upper center", ncol=2, fontsize=8, bbox_to_anchor=(0.5, 0.30))
    rows = []
    for k, n in enumerate(names):
        a, unit = _in_unit(lo[k], _unit_of(n))
        b, _ = _in_unit(hi[k], _unit_of(n))
        best, worst = (b, a) if flip[k] else (a, b)
        rows.append(f"{LABELS.get(n, n).split(' [')[0]} [{unit}]: {best:.4g} to {worst:.4g}")
    fig.text(
        0.08, 0.20, "χ = 0 (best) and 1 (worst) are:\n" + "\n".join(rows), fontsize=7, va="top", family="monospace"
    )
    _caption(fig, f"Fig. 14 (paper): χ(•) = (• − min)/(max − min), min and max over {scope} and every design drawn.")
    return fig


def _limits(values: np.ndarray, margin: float = 0.08) -> tuple[float, float]:
    lo, hi = float(np.nanmin(values)), float(np.nanmax(values))
    pad = (hi - lo) * margin or abs(hi) * 0.01 or 1.0
    return lo - pad, hi + pad


def pareto_figure(
    evaluations: pd.DataFrame,
    objectives: list[str],
    units: dict[str, str],
    references: pd.DataFrame,
    pareto: pd.DataFrame,
    compromise: pd.Series | None = None,
) -> Figure:
    """Pareto front on the feasible region, with the paper's designs drawn (off-axis ones as arrows on the
    border, with their value) and the ISO 2631-1 comfort bands behind R_I axes."""
    n = len(objectives)
    fig = _page()
    front = pareto.rename(columns=lambda c: c.split(" [")[0])
    angles = [o for o in objectives if units.get(o) == "rad"]  # drawn in degrees
    if angles:
        evaluations, front, references = (_degrees(f, angles) for f in (evaluations, front, references))
        compromise = None if compromise is None else _degrees(compromise, angles)
        units = units | dict.fromkeys(angles, "deg")
    feas = evaluations[evaluations.feasible]
    infeas = evaluations[~evaluations.feasible]
    pairs = [(i, j) for i in range(n) for j in range(n) if i < j]
    rows = len(pairs)
    for k, (i, j) in enumerate(pairs):
        ax = fig.add_subplot(rows, 1, k + 1) if rows <= 3 else fig.add_subplot((rows + 1) // 2, 2, k + 1)
        xi, yj = objectives[i], objectives[j]
        region = feas if len(feas) else evaluations
        xlim, ylim = _limits(region[xi].to_numpy(float)), _limits(region[yj].to_numpy(float))
        # one marker line per set (much faster to draw than scatter collections), rasterised in the PDF
        dots = {"ls": "", "marker": "o", "mew": 0, "rasterized": True}
        ax.plot(infeas[xi], infeas[yj], ms=1.6, color="#c8c8c8", label="infeasible", **dots)
        ax.plot(feas[xi], feas[yj], ms=1.8, color="#9ecae1", label="feasible", **dots)
        ax.plot(front[xi], front[yj], ms=2.6, color="#08519c", label="Pareto front", zorder=3, **dots)
        if compromise is not None:
            ax.scatter(
                [compromise[xi]],
                [compromise[yj]],
                marker="D",
                s=60,
                c=COLOURS["compromise"],
                edgecolors="k",
                label="best compromise",
                zorder=5,
            )
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
        off = 0  # off-axis references: their labels listed down the axes' left edge, one line each
        for _, ref in references.iterrows():
            name = ref["configuration"]
            x, y = float(ref[xi]), float(ref[yj])
            inside = xlim[0] <= x <= xlim[1] and ylim[0] <= y <= ylim[1]
            label = SHORT.get(name, name)
            if inside:
                ax.scatter(
                    [x],
                    [y],
                    marker=MARKERS.get(name, "o"),
                    s=120 if name == "acs" else 60,
                    c=_colour(name),
                    edgecolors="k",
                    label=label,
                    zorder=4,
                )
            else:
                cx, cy = float(np.clip(x, *xlim)), float(np.clip(y, *ylim))
                ax.annotate(
                    f"{label} ({x:.3g}, {y:.3g})",
                    xy=(cx, cy),
                    xytext=(0.02, 0.96 - 0.11 * off),
                    textcoords="axes fraction",
                    ha="left",
                    va="top",
                    fontsize=6.5,
                    color=_colour(name),
                    arrowprops={"arrowstyle": "->", "color": _colour(name), "lw": 0.8},
                    zorder=4,
                )
                off += 1
        if xi == "R_I":
            _comfort_bands(ax, "x")
        if yj == "R_I":
            _comfort_bands(ax, "y")
        ax.set_xlabel(f"{xi} [{units.get(xi, '')}]", fontsize=8)
        ax.set_ylabel(f"{yj} [{units.get(yj, '')}]", fontsize=8)
        ax.tick_params(labelsize=7)
    handles = {}
    for ax in fig.axes:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(label, handle)
    fig.legend(list(handles.values()), list(handles), loc="upper center", ncol=4, fontsize=7)
    _layout(fig, bottom=0.09, top=0.92)  # the two-line caption below the last axis label
    _caption(
        fig,
        "Pareto front (objectives minimised), axes on the feasible designs; grey: infeasible, light blue: "
        "feasible, dark blue: non-dominated feasible; the paper's designs as markers, or as arrows with their "
        "values when off the axes.",
    )
    return fig


def parallel_figure(
    front: pd.DataFrame,
    objectives: list[str],
    units: dict[str, str],
    references: pd.DataFrame,
    compromise: pd.Series | None,
) -> Figure:
    """Parallel coordinates of the front (three or more objectives): each design a line, each objective an axis
    scaled to the front's range (its ends labelled with the values), the reference designs' values listed."""
    fig = _page()
    ax = fig.add_axes([0.1, 0.35, 0.8, 0.55])
    angles = [o for o in objectives if units.get(o) == "rad"]  # drawn in degrees
    if angles:
        front, references = _degrees(front, angles), _degrees(references, angles)
        compromise = None if compromise is None else _degrees(compromise, angles)
        units = units | dict.fromkeys(angles, "deg")
    f = front[objectives].to_numpy(float)
    lo, hi = f.min(axis=0), f.max(axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    order = np.argsort(f[:, 0])
    colours = np.linspace(0.15, 0.85, len(f))
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    x = np.arange(len(objectives))
    from matplotlib.collections import LineCollection

    step = max(1, len(order) // MAX_LINES)  # a large front: every step-th design (in the sort order) is drawn
    lines = [np.column_stack([x, (f[k] - lo) / span]) for k in order[::step]]
    collection = LineCollection(lines, colors=cmap(colours[::step]), linewidths=0.6, alpha=0.6, rasterized=True)
    ax.add_collection(collection)
    if compromise is not None:
        ax.plot(
            x,
            (compromise[objectives].to_numpy(float) - lo) / span,
            color=COLOURS["compromise"],
            lw=2.5,
            marker="D",
            label="best compromise",
        )
        ax.legend(fontsize=8, loc="upper right")
    ax.set_xticks(x)
    ax.set_xticklabels([f"{_short_aggregate(o)}\n[{units.get(o, '')}]" for o in objectives], fontsize=8)
    ax.set_yticks([0, 1])
    ax.set_yticklabels(["front min", "front max"], fontsize=8)
    for k in x:
        ax.axvline(k, color="k", lw=0.8)
        ax.text(k, -0.04, f"{lo[k]:.4g}", ha="center", va="top", fontsize=7)
        ax.text(k, 1.03, f"{hi[k]:.4g}", ha="center", va="bottom", fontsize=7)
    ax.set_ylim(-0.12, 1.12)
    drawn = f"{len(f)} designs" + (f", every {_ordinal(step)} drawn" if step > 1 else "")
    ax.set_title(
        f"Pareto front, {drawn}: parallel coordinates\n(colour: rank in {_short_aggregate(objectives[0])})",
        fontsize=10,
        pad=18,
    )
    rows = [
        f"{SHORT.get(r['configuration'], r['configuration']):<11}"
        + "  ".join(f"{_short_aggregate(o)} {r[o]:.4g}" for o in objectives)
        for _, r in references.iterrows()
    ]
    fig.text(
        0.1,
        0.27,
        "The paper's designs on the same objectives:\n" + "\n".join(rows),
        fontsize=8,
        va="top",
        family="monospace",
    )
    _caption(fig, "Each line is one front design; lines that cross between two axes trade those objectives.")
    return fig


def convergence_figure(history: pd.DataFrame) -> Figure:
    """Hypervolume and feasible share per generation."""
    fig = _page()
    ax = fig.add_subplot(2, 1, 1)
    ax.plot(history.generation, history.hypervolume, marker=".", color="#d62728")
    ax.set_ylabel("hypervolume [1]\n(objectives / ACS, ref. 2)", fontsize=8)
    ax2 = fig.add_subplot(2, 1, 2, sharex=ax)
    ax2.plot(history.generation, 100 * history.feasible_share, marker=".", color="#1f77b4")
    ax2.set_ylabel("feasible share [%]", fontsize=8)
    ax2.set_xlabel("generation", fontsize=8)
    ax2.set_ylim(-5, 105)
    _layout(fig, bottom=0.45, top=0.97)
    _caption(
        fig,
        "Convergence: hypervolume of the feasible population and the feasible share of the population per generation.",
    )
    return fig


def _mark_modes(ax, modes: pd.DataFrame | None, configuration: str, f_range: tuple[float, float]) -> None:
    """Vertical dotted lines at ``configuration``'s natural frequencies, labelled at the top of ``ax``."""
    if modes is None or f"f_{configuration} [Hz]" not in modes:
        return
    colour = _colour(configuration)
    rows = modes.sort_values(f"f_{configuration} [Hz]")
    shown = [
        (float(r[f"f_{configuration} [Hz]"]), r["mode"].replace("_", " "))
        for _, r in rows.iterrows()
        if f_range[0] <= float(r[f"f_{configuration} [Hz]"]) <= f_range[1]
    ]
    groups: list[list[tuple[float, str]]] = []
    for f, name in shown:  # modes closer than MODE_LABEL_GAP decades share one label: never stacked
        if groups and np.log10(f) - np.log10(groups[-1][-1][0]) < MODE_LABEL_GAP:
            groups[-1].append((f, name))
        else:
            groups.append([(f, name)])
    for group in groups:
        for f, _ in group:
            ax.axvline(f, color=colour, lw=0.7, ls=":", zorder=1)
        ax.text(
            group[0][0],
            1.0,
            " " + ", ".join(name for _, name in group),
            transform=ax.get_xaxis_transform(),
            rotation=90,
            fontsize=5.5,
            va="top",
            ha="right",
            color=colour,
        )


def _stacked_spectra(
    spectra: pd.DataFrame,
    panels: list[tuple[str, str]],
    caption: str,
    modes: pd.DataFrame | None = None,
    weighting: bool = False,
    f_range: tuple[float, float] | None = None,
) -> Figure:
    """One log-log panel per ``(column, y label)``, a line per configuration, mode frequencies marked; the
    frequency axis over ``f_range`` (Hz; default: the whole grid)."""
    fig = _page()
    f = spectra.frequency_hz
    f_lo, f_hi = f_range if f_range is not None else (float(f.min()), float(f.max()))
    marked = "compromise" if "compromise" in set(spectra.configuration) else "acs"
    for k, (column, label) in enumerate(panels):
        ax = fig.add_subplot(len(panels), 1, k + 1)
        for i, (name, g) in enumerate(spectra.groupby("configuration", sort=False)):
            ax.loglog(g.frequency_hz, g[column], label=NAMES.get(name, name), color=_colour(name, i), lw=1.3)
        peak = float(spectra[column].max())
        ax.set_ylim(peak * 1e-5, peak * 3)
        ax.set_xlim(f_lo, f_hi)
        _log_ticks(ax.xaxis)
        _decades(ax.yaxis)
        ax.grid(True, which="major", lw=0.3, color="#cccccc")
        _mark_modes(ax, modes, marked, (f_lo, f_hi))
        ax.set_ylabel(label, fontsize=8)
        ax.tick_params(labelsize=7)
        if weighting and k == 0 and "wk" in spectra:
            w = spectra[spectra.configuration == spectra.configuration.iloc[0]]
            tw = ax.twinx()
            tw.semilogx(w.frequency_hz, w.wk, color="#7f7f7f", ls="--", lw=1.0, label="|Wk| (ISO 2631-1)")
            tw.set_ylim(0, 1.2)
            tw.set_ylabel("|Wk| [1]", fontsize=7, color="#7f7f7f")
            tw.tick_params(labelsize=6, colors="#7f7f7f")
            tw.legend(fontsize=7, loc="lower left")
            _log_ticks(ax.xaxis)
        if k == 0:
            ax.legend(fontsize=7, loc="lower center")
    ax.set_xlabel("frequency [Hz]", fontsize=8)
    _layout(fig, bottom=0.1, top=0.97)
    _caption(fig, caption + f" Dotted: the natural frequencies of the {SHORT.get(marked, marked)}.")
    return fig


def acceleration_psd_figure(spectra: pd.DataFrame, modes: pd.DataFrame | None = None) -> Figure:
    """Fig. 4: bounce, pitch and roll acceleration PSDs (log-log), with the Wk weighting on the bounce panel."""
    panels = [
        ("bounce_acc_psd", "bounce [(m/s²)²/Hz]"),
        ("pitch_acc_psd", "pitch [(rad/s²)²/Hz]"),
        ("roll_acc_psd", "roll [(rad/s²)²/Hz]"),
    ]
    return _stacked_spectra(
        spectra,
        panels,
        "Fig. 4 (paper): acceleration PSDs of the body on the campaign's road (unweighted); dashed grey: the Wk "
        "weighting that R_I applies to the vertical acceleration.",
        modes,
        weighting=True,
    )


BELOW_RESONANCE = 0.7
"""A mode's energy "below its resonance band" is the part of its MESD below this fraction of its undamped
natural frequency: quasi-static road following rather than the mode's resonance (docs/reports.md)."""
ENERGY_TRIM = (1e-3, 0.999)  # the MESD page's frequency axis spans the cumulative energy between these shares


def band_shares(spectra: pd.DataFrame, modes: pd.DataFrame | None, mode: str) -> dict[str, tuple[float, float]]:
    """Per configuration, the share of ``mode``'s MESD integral below :data:`BELOW_RESONANCE` x its natural
    frequency, and that frequency (Hz): ``{configuration: (share 0-1, f_below)}``."""
    out = {}
    if modes is None:
        return out
    table = modes.set_index("mode")
    for name, g in spectra.groupby("configuration", sort=False):
        column = f"f_{name} [Hz]"
        if column not in table.columns or mode not in table.index:
            continue
        f, e = g.frequency_hz.to_numpy(float), g[f"mesd_{mode}"].to_numpy(float)
        total = float(np.trapezoid(e, f))
        edge = BELOW_RESONANCE * float(table.loc[mode, column])
        below = f <= edge
        part = float(np.trapezoid(e[below], f[below])) if below.sum() > 1 else 0.0
        out[name] = (part / total if total > 0 else float("nan"), edge)
    return out


def _energy_range(spectra: pd.DataFrame, columns: list[str]) -> tuple[float, float]:
    """The frequency range holding all but the :data:`ENERGY_TRIM` tails of every configuration's energy in
    ``columns``, widened by 20 % each side and kept within the grid."""
    lo, hi = np.inf, -np.inf
    for _, g in spectra.groupby("configuration", sort=False):
        f = g.frequency_hz.to_numpy(float)
        for c in columns:
            e = g[c].to_numpy(float)
            cum = np.concatenate([[0.0], np.cumsum(0.5 * (e[1:] + e[:-1]) * np.diff(f))])
            if not cum[-1] > 0:
                continue
            cum /= cum[-1]
            lo = min(lo, float(f[np.searchsorted(cum, ENERGY_TRIM[0])]))
            hi = max(hi, float(f[min(np.searchsorted(cum, ENERGY_TRIM[1]), len(f) - 1)]))
    f = spectra.frequency_hz
    if not np.isfinite(lo):
        return float(f.min()), float(f.max())
    return max(float(f.min()), lo / 1.2), min(float(f.max()), hi * 1.2)


def mesd_spectra_figure(spectra: pd.DataFrame, modes: pd.DataFrame | None = None) -> Figure:
    """Fig. 5: MESD spectra of the body modes (log-log), the frequency axis trimmed to where the energy is, and
    in each panel the share of each configuration's D_j below its own resonance band (:func:`band_shares`)."""
    body = ("body_bounce", "body_pitch", "body_roll")
    panels = [(f"mesd_{mode}", f"{mode.replace('_', ' ')} MESD [J/Hz]") for mode in body]
    fig = _stacked_spectra(
        spectra,
        panels,
        "Fig. 5 (paper): motion-mode energy spectral densities of the body bounce, pitch and roll modes; in each "
        f"panel, the share of D_j below {BELOW_RESONANCE:g} x the mode's own natural frequency (quasi-static road "
        "following, not the mode's resonance). D_j depends on the band it is integrated over.",
        modes,
        f_range=_energy_range(spectra, [c for c, _ in panels]),
    )
    axes = [ax for ax in fig.axes if ax.get_ylabel().endswith("MESD [J/Hz]")]
    for ax, mode in zip(axes, body, strict=False):
        shares = band_shares(spectra, modes, mode)
        lines = [
            f"{SHORT.get(name, name)}: {100 * share:.0f} % below {edge:.2g} Hz"
            for name, (share, edge) in shares.items()
            if np.isfinite(share)
        ]
        if lines:
            ax.text(
                0.01,
                0.03,
                "\n".join(lines),
                transform=ax.transAxes,
                fontsize=6,
                va="bottom",
                ha="left",
                color="#333333",
                bbox={"facecolor": "white", "alpha": 0.8, "lw": 0},
            )
    return fig


def mode_energy_figure(energy: pd.DataFrame) -> Figure:
    """Figs. 6 and 15: MESD integral of every mode."""
    fig = _page()
    ax = fig.add_subplot(1, 1, 1)
    width = 0.8 / len(energy)
    x = np.arange(len(MODE_LABELS))
    for i, (_, row) in enumerate(energy.iterrows()):
        name = row["configuration"]
        ax.bar(
            x + (i - (len(energy) - 1) / 2) * width,
            [row[m] for m in MODE_LABELS],
            width,
            label=NAMES.get(name, name),
            color=_colour(name, i),
        )
    ax.set_xticks(x)
    ax.set_xticklabels([m.replace("_", "\n") for m in MODE_LABELS], fontsize=7)
    ax.set_ylabel("motion-mode energy D_j [J]", fontsize=8)
    ax.legend(fontsize=7)
    _layout(fig, bottom=0.55, top=0.97)
    _caption(fig, "Figs. 6 and 15 (paper): MESD integrals over the band for all seven modes.")
    return fig


def hydraulic_force_figure(forces: pd.DataFrame) -> Figure:
    """Fig. 16: PSD of the dynamic cylinder force per corner (log-log)."""
    fig = _page()
    for k, corner in enumerate(("fl", "rl")):
        ax = fig.add_subplot(2, 1, k + 1)
        data = forces[forces.corner == corner]
        for i, (name, g) in enumerate(data.groupby("configuration", sort=False)):
            rms = np.sqrt(np.trapezoid(g.force_psd, g.frequency_hz))
            ax.loglog(
                g.frequency_hz, g.force_psd, color=_colour(name, i), label=f"{NAMES.get(name, name)} (RMS {rms:.0f} N)"
            )
        peak = float(data.force_psd.max())
        ax.set_ylim(peak * 1e-5, peak * 3)
        _log_ticks(ax.xaxis)
        _decades(ax.yaxis)
        ax.grid(True, which="major", lw=0.3, color="#cccccc")
        ax.set_ylabel(f"{corner} cylinder force PSD [N²/Hz]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=7)
    ax.set_xlabel("frequency [Hz]", fontsize=8)
    _layout(fig, bottom=0.3, top=0.97)
    _caption(
        fig,
        "Fig. 16 (paper): dynamic hydraulic cylinder forces (front-left and rear-left; the right side is symmetric).",
    )
    return fig


def _roll_moment_axes(fig: Figure, ax, limit: float, acs_moment: float, ylabel: str) -> None:
    """Dress a Fig. 9 axes: the limit angle and the bars' moment dotted, labels, legend, page layout."""
    ax.axvline(np.degrees(limit), color="k", lw=0.8, ls=":")
    ax.axhline(acs_moment, color="k", lw=0.8, ls=":")
    ax.set_xlabel("body roll angle, wheels held [deg]", fontsize=8)
    ax.set_ylabel(ylabel, fontsize=8)
    ax.legend(fontsize=7)
    _layout(fig, bottom=0.52, top=0.97)


def roll_moment_figure(moments: pd.DataFrame, limit: float, acs_moment: float) -> Figure:
    """Fig. 9: static roll moment against roll angle."""
    fig = _page()
    ax = fig.add_subplot(1, 1, 1)
    for i, (name, g) in enumerate(moments.groupby("configuration", sort=False)):
        style = "--" if g.element.iloc[0] == "anti-roll bars" else "-"
        ax.plot(
            np.degrees(g.roll_angle_rad),
            g.moment_nm,
            style,
            color=_colour(name, i),
            label=f"{NAMES.get(name, name)}: {g.element.iloc[0]}",
        )
    _roll_moment_axes(fig, ax, limit, acs_moment, "restoring roll moment [N m]")
    _caption(
        fig,
        f"Fig. 9 (paper): static roll moment of the PR-IHPS (handling gas law) and of the anti-roll bars; "
        f"dotted: the limit angle {np.degrees(limit):.2f} deg and the bars' {acs_moment:.0f} N m there.",
    )
    return fig


def roll_moment_family_figure(family: pd.DataFrame, limit: float, acs_moment: float, handling_ca: float) -> Figure:
    """Fig. 9 as a family over a swept C_a: the PR-IHPS static roll moment curve at several capacities."""
    fig = _page()
    ax = fig.add_subplot(1, 1, 1)
    from matplotlib import colormaps

    values = sorted(set(family.C_a))
    cmap = colormaps["viridis"]
    for k, c_a in enumerate(values):
        g = family[family.C_a == c_a]
        ax.plot(
            np.degrees(g.roll_angle_rad),
            g.moment_nm,
            color=cmap(k / max(len(values) - 1, 1)),
            label=f"C_a = {c_a:.3g} m³/Pa ({c_a * 1e9:.3g} L/MPa)",
        )
    _roll_moment_axes(fig, ax, limit, acs_moment, "PR-IHPS restoring roll moment [N m]")
    limit_text = (
        f"the handling limit (the bars' {acs_moment:.0f} N m at {np.degrees(limit):.2f} deg) needs C_a <= "
        f"{handling_ca:.3g} m³/Pa"
        if np.isfinite(handling_ca)
        else "no swept C_a meets the handling limit"
    )
    _caption(
        fig,
        f"Fig. 9 (paper) over the swept C_a (handling gas law); dotted: the limit angle and moment; {limit_text}. "
        "A curve that ends early: the accumulator bottoms out.",
    )
    return fig


def crossing(x: np.ndarray, y: np.ndarray, level: float, log: bool = True) -> float:
    """First ``x`` where ``y`` crosses ``level`` (interpolated in log x if ``log``); NaN if it never does."""
    x, y = np.asarray(x, float), np.asarray(y, float) - level
    for k in range(len(x) - 1):
        if np.isfinite(y[k]) and np.isfinite(y[k + 1]) and y[k] * y[k + 1] <= 0 and y[k] != y[k + 1]:
            t = y[k] / (y[k] - y[k + 1])
            if log and x[k] > 0:
                return float(np.exp(np.log(x[k]) + t * (np.log(x[k + 1]) - np.log(x[k]))))
            return float(x[k] + t * (x[k + 1] - x[k]))
    return float("nan")


def sweep_figure(
    evaluations: pd.DataFrame,
    variable: str,
    unit: str,
    acs: dict[str, float],
    figure: str,
    scale: str = "linear",
    paper_values: pd.DataFrame | None = None,
) -> Figure:
    """Figs. 10 and 11: the body-mode energies' change against the ACS along a one-variable sweep, R_I with the
    ISO 2631-1 bands, the roll moment with the handling limit, and (Fig. 11) the energies' gradients."""
    ev = evaluations.sort_values(variable)
    x = ev[variable].to_numpy(float)
    log = scale == "log"
    gradients = variable == "Z_A"
    n = 4 if gradients else 3
    fig = _page()
    axes = [fig.add_subplot(n, 1, 1)]
    axes += [fig.add_subplot(n, 1, k + 1, sharex=axes[0]) for k in range(1, n)]
    modes = ("bounce", "pitch", "roll")
    colours = dict(zip(modes, ("#1f77b4", "#d62728", "#2ca02c"), strict=True))
    for mode in modes:
        kappa = (acs[f"D_{mode}"] - ev[f"D_{mode}"]) / acs[f"D_{mode}"]
        axes[0].plot(x, 100 * kappa, marker=".", color=colours[mode], label=f"κ(D_{mode})")
    axes[0].axhline(0, color="k", lw=0.8)
    axes[0].set_ylabel("κ(D_j) = (D_ACS − D)/D_ACS [%]", fontsize=8)
    axes[0].legend(fontsize=7)
    axes[1].plot(x, ev.R_I, marker=".", color="#444444", label="R_I")
    axes[1].axhline(acs["R_I"], color="k", ls=":", lw=0.8, label=f"ACS {acs['R_I']:.4g}")
    axes[1].set_ylim(*_limits(np.append(ev.R_I.to_numpy(float), acs["R_I"])))
    _comfort_bands(axes[1], "y")
    axes[1].set_ylabel("R_I [m/s²]", fontsize=8)
    axes[1].legend(fontsize=7, loc="upper left")
    axes[2].plot(x, ev.M_roll_limit, marker=".", color="#8c564b", label="roll moment at the limit angle")
    axes[2].axhline(acs["M_roll_limit"], color="k", ls=":", lw=0.8, label=f"ACS bars {acs['M_roll_limit']:.0f} N m")
    axes[2].set_ylabel("roll moment [N m]", fontsize=8)
    limit = crossing(x, ev.M_roll_limit.to_numpy(float), acs["M_roll_limit"], log=log)
    if np.isfinite(limit):
        for ax in axes:
            ax.axvline(limit, color="#8c564b", lw=1.2, ls="--")
        axes[2].text(
            limit,
            0.95,
            f" handling limit {limit:.3g}",
            transform=axes[2].get_xaxis_transform(),
            fontsize=7,
            va="top",
            color="#8c564b",
        )
    axes[2].legend(fontsize=7, loc="lower left")
    marks = []
    if variable == "C_a":
        marks += [(v, f"paper's range {v:.3g}") for v in PAPER_CA_RANGE]
    if paper_values is not None and variable in paper_values:
        for _, r in paper_values.iterrows():
            if np.isfinite(r[variable]) and x.min() <= r[variable] <= x.max():
                marks.append((float(r[variable]), SHORT.get(r["configuration"], r["configuration"])))
    for value, text in marks:
        for ax in axes:
            ax.axvline(value, color="#7f7f7f", lw=0.8, ls="-.")
        axes[0].text(
            value,
            0.02,
            f" {text}",
            transform=axes[0].get_xaxis_transform(),
            rotation=90,
            fontsize=6,
            va="bottom",
            color="#555555",
        )
    if gradients:
        lx = np.log10(x)
        for mode in modes:
            axes[3].plot(
                x,
                np.gradient(ev[f"D_{mode}"].to_numpy(float), lx),
                marker=".",
                color=colours[mode],
                label=f"dD_{mode}/dlog10 {variable}",
            )
        axes[3].axhline(0, color="k", lw=0.8)
        axes[3].set_ylabel("gradient [J per decade]", fontsize=8)
        axes[3].legend(fontsize=7)
    if log:
        axes[0].set_xscale("log")
    axes[-1].set_xlabel(f"{variable} [{unit}]", fontsize=8)
    for ax in axes:
        ax.tick_params(labelsize=7)
    _layout(fig, bottom=0.1, top=0.97)
    _caption(
        fig,
        f"{figure}: body-mode energies against the ACS, R_I (ISO 2631-1 bands shaded), the roll moment at the limit "
        "angle (dashed: where it meets the ACS's, the handling limit)"
        + ("; bottom: the energies' gradients (Fig. 11's arrows)" if gradients else "")
        + "; dash-dot: the paper's values.",
    )
    return fig


CONTOUR_MAX_POINTS = 250  # points a side drawn by contour_figure


def contour_figure(
    evaluations: pd.DataFrame,
    x: str,
    y: str,
    units: dict[str, str],
    indexes: list[str],
    acs: dict[str, float],
    figure: str,
    paper_values: pd.DataFrame | None = None,
    workable: np.ndarray | None = None,
    scales: dict[str, str] | None = None,
) -> Figure:
    """Figs. 12 and 13: contour maps over two swept variables, with the ACS level, the workable region (hatched
    where not workable) and the paper's designs marked; an axis is logarithmic where ``scales`` (variable name to
    ``"linear"`` or ``"log"``, the sweep's spacing) says ``"log"``."""
    fig = _page()
    frame = evaluations[[x, y, *indexes]].assign(_workable=workable if workable is not None else True)
    failed = frame[indexes].isna().all(axis=1).to_numpy()  # a failed design has NaN outputs (its error is kept)
    frame["_workable"] = frame["_workable"].astype(bool) & ~failed
    # one (y, x) lattice for every index: a failed design is a NaN cell, never a dropped row or column
    xs_all, ys_all = np.unique(frame[x].to_numpy(float)), np.unique(frame[y].to_numpy(float))
    cells = frame.groupby([y, x], sort=True).first()

    def lattice(column: str) -> np.ndarray:
        return cells[column].unstack(x).reindex(index=ys_all, columns=xs_all).to_numpy(float)

    # a quarter page resolves no more than a few hundred points a side: a 1000 x 1000 grid is drawn from every
    # k-th point (the contours' paths, not the data, are what a drawing process holds in memory)
    k_step = max(1, -(-max(len(ys_all), len(xs_all)) // CONTOUR_MAX_POINTS))
    sub = (slice(None, None, k_step), slice(None, None, k_step))
    xs, ys = xs_all[sub[1]], ys_all[sub[0]]
    ok = np.nan_to_num(lattice("_workable"), nan=0.0)[sub] > 0.5
    for k, index in enumerate(indexes):
        ax = fig.add_subplot(2, 2, k + 1)
        z = lattice(index)[sub]
        if not np.isfinite(z).any():
            ax.text(0.5, 0.5, f"{index}: every design failed", ha="center", va="center", transform=ax.transAxes)
            continue
        cs = ax.contourf(xs, ys, z, levels=14, cmap="viridis")
        if failed.any():
            bad = frame[failed]
            ax.plot(bad[x], bad[y], "x", color="#d62728", ms=4, mew=1.0, label=f"failed ({int(failed.sum())})")
        fig.colorbar(cs, ax=ax).ax.tick_params(labelsize=6)
        note = ""
        if index in acs:
            ref = acs[index]
            if np.nanmin(z) < ref < np.nanmax(z):
                ax.contour(xs, ys, z, levels=[ref], colors="r", linestyles="--", linewidths=1.5)
            else:
                note = " - all below the ACS" if np.nanmax(z) <= ref else " - all above the ACS"
        if workable is not None and not ok.all():
            ax.contourf(xs, ys, (~ok).astype(float), levels=[0.5, 1.5], colors="none", hatches=[".."])
        if paper_values is not None:
            for _, r in paper_values.iterrows():
                if np.isfinite(r[x]) and np.isfinite(r[y]):
                    ax.scatter(
                        [r[x]],
                        [r[y]],
                        marker=MARKERS.get(r["configuration"], "o"),
                        s=70,
                        c=_colour(r["configuration"]),
                        edgecolors="w",
                        zorder=5,
                        label=SHORT.get(r["configuration"], r["configuration"]),
                    )
        ax.set_title(
            f"{LABELS.get(index, index)}" + (f"  (ACS {acs[index]:.4g}{note})" if index in acs else ""), fontsize=8
        )
        ax.set_xlabel(f"{x} [{units.get(x, '')}]", fontsize=7)
        ax.set_ylabel(f"{y} [{units.get(y, '')}]", fontsize=7)
        for name, axis, set_scale in ((x, ax.xaxis, ax.set_xscale), (y, ax.yaxis, ax.set_yscale)):
            if (scales or {}).get(name) == "log":  # a log-spaced sweep on a log axis: its points evenly spread
                set_scale("log")
                _decades(axis)
        ax.tick_params(labelsize=6)
        if k == 0 and paper_values is not None:
            ax.legend(fontsize=6, loc="upper right")
    fig.subplots_adjust(left=0.1, right=0.92, bottom=0.3, top=0.95, hspace=0.35, wspace=0.35)
    _caption(
        fig,
        f"{figure}: contour maps over {x} × {y}; red dashed: the ACS level; hatched: outside the workable region "
        "(feasible under the campaign's constraints, or R_I no worse than the ACS's); markers: the paper's designs"
        + ("; red x: failed designs (no result, e.g. the gas runs out)." if failed.any() else "."),
    )
    return fig


def _versus_table(frame: pd.DataFrame, labels: list[str]) -> pd.DataFrame:
    """Rows of ``index, unit, acs, <label>, <label> vs ACS [%]...`` as text: value (angles in degrees) and change
    per run."""
    k = [_in_unit(1.0, _unit_of(str(i).split(".", 1)[-1])) for i in frame["index"]]
    return pd.DataFrame(
        {
            "index": [LABELS.get(i, i).split(" [")[0] for i in frame["index"]],
            "unit": [u for _, u in k],
            "ACS": [_fmt(f * v) for (f, _), v in zip(k, frame["acs"], strict=True)],
        }
        | {
            f"{label} (vs ACS [%])": [
                f"{_fmt(f * v)} ({c:+.1f})"
                for (f, _), v, c in zip(k, frame[label], frame[f"{label} vs ACS [%]"], strict=True)
            ]
            for label in labels
        }
    )


def comparison_verdict_figure(tables: dict[str, pd.DataFrame], labels: list[str]) -> Figure:
    """First page of a comparison: a headline per pair of runs, the dominance shares and hypervolumes of the
    fronts, where each wins index by index at its best and at its compromise, and the caveats on fairness;
    every number a change against each run's own ACS (:func:`study.report.compare.verdict_tables`)."""
    fig = _page()
    fig.text(0.06, 0.975, "Verdict: " + " vs ".join(labels), fontsize=14, weight="bold", va="top")
    pairs, wins = tables["verdict_pairs"], tables["verdict_wins"]
    y = _text_block(fig, 0.945, "Headline", list(pairs["headline"]) or ["(one run: nothing to compare)"], 105, 8.5)
    if len(pairs):
        shown = pd.DataFrame(
            {
                "runs (a vs b)": [f"{a} vs {b}" for a, b in zip(pairs.a, pairs.b, strict=True)],
                "a dominated by b [%]": [f"{100 * v:.1f}" for v in pairs.a_dominated_by_b],
                "b dominated by a [%]": [f"{100 * v:.1f}" for v in pairs.b_dominated_by_a],
                "hypervolume a [1]": [_fmt(v) for v in pairs.hv_a],
                "hypervolume b [1]": [_fmt(v) for v in pairs.hv_b],
            }
        )
        fig.text(
            0.06, y, "Fronts on the shared objectives, each against its own ACS", fontsize=10, weight="bold", va="top"
        )
        h = _rows_height(len(shown), 7.5)
        _table(fig.add_axes([0.06, y - 0.02 - h, 0.88, h]), shown, fontsize=7.5)
        y -= 0.03 + h
        fig.text(
            0.06,
            y,
            "Hypervolume: objectives / own ACS (a maximised one: ACS / value), reference point 2 in each; larger\n"
            "is better. Dominated: another front's design is no worse in every shared objective and better in one.",
            fontsize=6.5,
            va="top",
            color="#444444",
        )
        y -= 0.04
    for (a, b), group in wins.groupby(["a", "b"], sort=False) if len(wins) else []:
        for at, what in (("best", "at its best (among its feasible designs)"), ("compromise", "at its compromise")):
            part = group[group["at"] == at]
            shown = pd.DataFrame(
                {
                    "index": [LABELS.get(i, i).split(" [")[0] for i in part["index"]],
                    f"{a} [%]": [f"{v:+.1f}" for v in part["a [%]"]],
                    f"{b} [%]": [f"{v:+.1f}" for v in part["b [%]"]],
                    "better": ["higher" if h else "lower" for h in part.higher_is_better],
                    "wins": part.winner,
                }
            )
            title = f"Where each wins {what}: change against its own ACS"
            fig.text(0.06, y, title, fontsize=10, weight="bold", va="top")
            h = _rows_height(len(shown), 7.5)
            _table(fig.add_axes([0.06, y - 0.02 - h, 0.6, h]), shown, fontsize=7.5)
            y -= 0.035 + h
    notes = [
        *tables["verdict_caveats"]["note"],
        "Best: the best value each run reached among its feasible designs (roll moment: largest). Values are never "
        "compared as absolutes: each is the change against the run's own ACS on its own road and comfort point.",
    ]
    _text_block(fig, y, "Caveats that decide fairness", notes, 118, 7.5)
    return fig


def comparison_figure(tables: dict[str, pd.DataFrame], labels: list[str]) -> Figure:
    """First page of a comparison: the runs, how they differ, and each run's compromise and best reached value
    in every shared index against the ACS."""
    fig = _page()
    fig.text(0.06, 0.975, "Comparison: " + " vs ".join(labels), fontsize=14, weight="bold", va="top")
    runs = tables["runs"]
    lines = [
        f"{r.run}: {r.suspension}, variables {r.variables}; objectives {r.objectives}; {r.evaluations} evaluations, "
        f"{r.feasible} feasible, {r.front} on the front ({r.directory})"
        for r in runs.itertuples()
    ]
    y = _text_block(fig, 0.945, "Runs", lines, width=125, size=7)
    notes = list(tables["differences"]["note"]) or ["The runs share variables, objectives and constraints."]
    notes.append("Compared indexes (every run has them): " + ", ".join(tables["shared"]["index"]) + ".")
    y = _text_block(fig, y, "What differs", notes, width=125, size=7)
    for key, title in (
        ("changes", "Each run's best compromise (change against the ACS)"),
        ("best", "Best value each run reached among its feasible designs (roll moment: largest)"),
    ):
        shown = _versus_table(tables[key], labels)
        fig.text(0.06, y, title, fontsize=10, weight="bold", va="top")
        h = _rows_height(len(shown), 7)
        _table(fig.add_axes([0.06, y - 0.02 - h, 0.88, h]), shown)
        y -= 0.045 + h
    verdict = []
    changes = tables["changes"]
    for row in changes.to_dict("records"):
        index = row["index"]
        factor, unit = _in_unit(1.0, _unit_of(str(index).split(".", 1)[-1]))  # angles in degrees, as in the tables
        unit = "" if unit == "1" else f" {unit}"
        values = {label: row[label] for label in labels}
        better = max if index.startswith("M_roll") else min
        winner = better(values, key=values.get)
        others = [f"{label} {factor * values[label]:.4g}{unit}" for label in labels if label != winner]
        verdict.append(f"{index}: {winner} best ({factor * values[winner]:.4g}{unit}; {', '.join(others)})")
    _text_block(fig, y, "Compromise against compromise", verdict, width=125, size=7)
    return fig


def scenario_comparison_figure(changes: pd.DataFrame, labels: list[str], notes: list[str], left_out: int) -> Figure:
    """A comparison's page across scenarios: each run's compromise in every compared output (aggregates, then
    ``<scenario>.<index>``) against the ACS in the same scenario, and with two runs the second against the first;
    ``left_out`` rows are only in ``data/scenario_changes.csv``."""
    fig = _page()
    fig.text(0.06, 0.975, "Across the scenarios: " + " vs ".join(labels), fontsize=14, weight="bold", va="top")
    y = _text_block(fig, 0.945, "What is compared", notes, width=125, size=7)
    shown = _versus_table(changes, labels)
    pair = f"{labels[-1]} vs {labels[0]} [%]"
    if pair in changes.columns:
        shown[pair.replace(" [%]", "")] = [f"{v:+.1f} %" if np.isfinite(v) else "-" for v in changes[pair]]
    title = "Each run's compromise (change against the ACS in the same scenario)"
    fig.text(0.06, y, title, fontsize=10, weight="bold", va="top")
    h = _rows_height(len(shown), 7)
    _table(fig.add_axes([0.06, max(0.05, y - 0.02 - h), 0.88, min(h, y - 0.07)]), shown)
    if left_out:
        fig.text(
            0.06,
            0.035,
            f"{left_out} more rows (every index in every scenario) in data/scenario_changes.csv; every selected "
            "design in data/scenario_designs.csv.",
            fontsize=7,
        )
    return fig


def fronts_figure(fronts: pd.DataFrame, objectives: list[str], labels: list[str]) -> Figure:
    """The runs' fronts overlaid in every pair of objectives, each index divided by its run's ACS value (the ACS
    is at 1, 1), ISO 2631-1 bands noted on R_I axes."""
    fig = _page()
    pairs = [(i, j) for i in range(len(objectives)) for j in range(len(objectives)) if i < j]
    rows = len(pairs)
    for k, (i, j) in enumerate(pairs):
        ax = fig.add_subplot(rows, 1, k + 1) if rows <= 3 else fig.add_subplot((rows + 1) // 2, 2, k + 1)
        xi, yj = f"{objectives[i]} / ACS", f"{objectives[j]} / ACS"
        for n, label in enumerate(labels):
            g = fronts[fronts.run == label]
            ax.scatter(
                g[xi],
                g[yj],
                s=5,
                alpha=0.6,
                lw=0,
                color=EXTRA_COLOURS[n % len(EXTRA_COLOURS)],
                label=f"{label} ({len(g)})",
                rasterized=True,
            )
        ax.scatter([1.0], [1.0], marker="*", s=150, c=COLOURS["acs"], edgecolors="k", label="ACS (App. 2)", zorder=5)
        ax.axvline(1.0, color="k", lw=0.6, ls=":")
        ax.axhline(1.0, color="k", lw=0.6, ls=":")
        ax.set_xlabel(f"{objectives[i]} / its ACS value", fontsize=8)
        ax.set_ylabel(f"{objectives[j]} / its ACS value", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, lw=0.3, color="#dddddd")
        if k == 0:
            ax.legend(fontsize=7, loc="best")
    _layout(fig, bottom=0.1, top=0.97)
    _caption(
        fig,
        "Pareto fronts of every run, each index divided by the ACS's (1 = the conventional ambulance, below 1 = "
        "better); a run's front is non-dominated in its own objectives, which may not be the ones drawn.",
    )
    return fig


NOISE_FLOOR = 1e-9
"""A history whose largest ``|value|`` is below this fraction of its panel's scale (1 rad, 1 N, 1 m/s^2) is numerical
noise (e.g. pitch in a steer of a symmetric vehicle, ~1e-17 rad): :func:`manoeuvre_figure` says so instead of
drawing it."""


def _lifted_spans(time: np.ndarray, lifted: np.ndarray) -> list[tuple[float, float]]:
    """``(start, end)`` of each run of True in ``lifted`` (times in s)."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], lifted.astype(int), [0]])))
    return [(float(time[a]), float(time[min(b, time.size - 1)])) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def manoeuvre_figure(histories: pd.DataFrame, manoeuvre: str) -> Figure:
    """Time histories of one manoeuvre: body angles, the smallest tyre load and the patient's accelerations.

    A tyre load at or below zero means a wheel has lifted: the load is drawn at zero and the span shaded (the
    linear solver's tyres would pull there, and its histories are not physical after the first lift). A
    configuration whose history is numerical noise in a panel (below :data:`NOISE_FLOOR`) is not drawn; a panel
    that no drawn configuration excites says so in words, without axes.
    """
    data = histories[histories.manoeuvre == manoeuvre]
    kind = data.kind.iloc[0]
    solver = data.solver.iloc[0] if "solver" in data else "linear"  # runs reported before the column: linear
    window = float(data.window_s.max()) if "window_s" in data else float("nan")
    fig = _page((8, 8))
    panels = [
        ("pitch_rad", "pitch [deg]", np.degrees),
        ("roll_rad", "roll [deg]", np.degrees),
        ("tyre_load_min_n", "smallest tyre load [N]", None),
        ("pelvis_vertical_m_s2", "pelvis vertical acc. [m/s²]", None),
        ("head_vertical_m_s2", "head vertical acc. [m/s²]", None),
        (
            "longitudinal_m_s2" if kind == "braking" else "lateral_m_s2",
            "patient longitudinal acc. [m/s²]" if kind == "braking" else "patient lateral acc. [m/s²]",
            None,
        ),
    ]
    lifted_any, legend_drawn = False, False
    for k, (column, label, transform) in enumerate(panels):
        ax = fig.add_subplot(3, 2, k + 1)
        quiet, drawn = [], 0
        for i, (config, g) in enumerate(data.groupby("configuration", sort=False)):
            y = g[column].to_numpy(float)
            t = g.time_s.to_numpy(float)
            name, colour = NAMES.get(config, config), _colour(config, i)
            if np.nanmax(np.abs(y), initial=0.0) < NOISE_FLOOR:
                quiet.append(name)
                continue
            if column == "tyre_load_min_n":
                lifted = y <= 0.0
                for j, (a, b) in enumerate(_lifted_spans(t, lifted)):
                    ax.axvspan(a, b, color=colour, alpha=0.25, lw=0, label=f"{name}: wheel lifted" if j == 0 else None)
                    ax.plot([a], [0.0], marker="v", color=colour, ms=5, ls="none")  # visible however short
                lifted_any |= bool(lifted.any())
                y = np.maximum(y, 0.0)
            ax.plot(t, transform(y) if transform else y, color=colour, label=name)
            drawn += 1
        if drawn and np.isfinite(window) and window < data.time_s.max():  # a history simulated past it
            ax.axvline(window, color="0.5", lw=0.8, ls="--")  # the metrics' window ends here
        if not drawn:  # nothing to draw: an empty 0-1 frame would read as a flat zero history
            ax.set_axis_off()
            quantity = label.split(" [")[0]
            ax.text(
                0.5,
                0.5,
                f"{quantity}: not excited by this manoeuvre\n({', '.join(quiet) or 'no design'}: below {NOISE_FLOOR:g} "
                "of its scale)",
                transform=ax.transAxes,
                ha="center",
                va="center",
                fontsize=8,
                color="#555555",
            )
            continue
        if quiet:
            ax.text(0.02, 0.95, "not excited: " + ", ".join(quiet), transform=ax.transAxes, fontsize=7, va="top")
        if column == "tyre_load_min_n":
            ax.axhline(0.0, color="k", lw=0.8, ls=":")
            if lifted_any:
                ax.legend(fontsize=6, loc="lower right")
                legend_drawn = True
        ax.set_ylabel(label, fontsize=8)
        ax.tick_params(labelsize=7)
        if k >= 4:
            ax.set_xlabel("time [s]", fontsize=8)
        if not legend_drawn:  # the configurations' legend, on the first panel that draws them
            ax.legend(fontsize=7)
            legend_drawn = True
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    lift = (
        "linear solver: its results after the first lift are not physical"
        if solver == "linear"
        else "gas-law solver: the wheel flies until it touches down"
    )
    longer = np.isfinite(window) and window < data.time_s.max()
    ends = f"; dashed: the end of the metrics' window ({window:g} s, the same for both)" if longer else ""
    _caption(
        fig,
        f"Manoeuvre {manoeuvre!r} ({kind.replace('_', ' ')}): the best compromise against the ACS; shaded: a "
        f"wheel is off the road ({lift}){ends}.",
    )
    return fig


def _short_aggregate(label: str) -> str:
    """``best exposure(R_I over a+b+c)`` as ``best exposure(R_I over 3 scenarios)``: titles that fit a panel."""
    import re

    # scenario names are lower-case letters, digits and "_"; a subset of one stays spelled out
    return re.sub(
        r" over ([a-z0-9_]+(?:\+[a-z0-9_]+)+)\)", lambda m: f" over {m.group(1).count('+') + 1} scenarios)", label
    )


def scenario_figure(changes: pd.DataFrame, worst: pd.DataFrame) -> Figure:
    """The scenario page: for each selected design (at most four panels), a heat map of its change against the
    ACS in the same scenario (rows: indexes, columns: scenarios with their time share; green better, red
    worse - lower, or higher where ``higher_is_better`` - clipped at 50 %, the signed percent written in each
    cell), and the worst scenario of each objective.

    Parameters
    ----------
    changes : DataFrame; ``design, scenario, share, index, change, higher_is_better``
        (:func:`study.report.data.scenario_tables`)
    worst : DataFrame; ``objective, design, scenario, value, acs_in_that_scenario, acs_worst_scenario, acs_worst``
    """
    fig = _page()
    fig.text(
        0.06, 0.975, "Scenarios: change against the ACS in the same scenario", fontsize=13, weight="bold", va="top"
    )
    designs = list(dict.fromkeys(changes.design))[:4]
    scenarios = list(dict.fromkeys(changes.scenario))
    shares = changes.drop_duplicates("scenario").set_index("scenario").share
    indexes = list(dict.fromkeys(changes["index"]))
    n_rows = 2 if len(designs) > 2 else 1
    top, slot = 0.935, 0.33  # each row of panels: title, heat map, scenario labels below
    image = None
    for k, design in enumerate(designs):
        col, row = k % 2, k // 2
        ax = fig.add_axes([0.17 + 0.42 * col, top - (row + 1) * slot + 0.085, 0.3, slot - 0.11])
        table = changes[changes.design == design].pivot(index="index", columns="scenario", values="change")
        table = table.reindex(index=indexes, columns=scenarios)
        percent = 100.0 * table.to_numpy(float)
        higher = changes.drop_duplicates("index").set_index("index").higher_is_better.reindex(indexes)
        better = np.where(higher.to_numpy(bool)[:, None], percent, -percent)
        image = ax.imshow(np.clip(better, -50, 50), cmap="RdYlGn", vmin=-50, vmax=50, aspect="auto")
        for (i, j), value in np.ndenumerate(percent):
            text = "-" if not np.isfinite(value) else f"{value:+.0f}" if abs(value) >= 0.95 else f"{value:+.1f}"
            ax.text(j, i, text, ha="center", va="center", fontsize=6)
        ax.set_xticks(range(len(scenarios)))
        ax.set_xticklabels([f"{s}\n{100 * shares[s]:.0f} %" for s in scenarios], rotation=90, fontsize=6)
        ax.set_yticks(range(len(indexes)))
        ax.set_yticklabels([LABELS.get(i, i).split(" [")[0] for i in indexes] if col == 0 else [], fontsize=6.5)
        ax.set_title(_short_aggregate(NAMES.get(design, design)), fontsize=8)
    if image is not None:
        bar = fig.colorbar(image, cax=fig.add_axes([0.92, top - n_rows * slot + 0.085, 0.015, n_rows * slot - 0.11]))
        bar.set_ticks([-50, -25, 0, 25, 50])
        bar.set_ticklabels(["50 %\nworse", "25 %\nworse", "as\nACS", "25 %\nbetter", "50 %\nbetter"])
        bar.set_label("against the ACS (colour clipped at 50 %)", fontsize=7)
        bar.ax.tick_params(labelsize=6)
    y = top - n_rows * slot - 0.01
    lines = []
    for objective in dict.fromkeys(worst.objective):
        rows = worst[worst.objective == objective].assign(design=lambda f: f.design.map(_short_aggregate))
        first = rows.iloc[0]
        si = first.unit if "unit" in rows and isinstance(first.unit, str) else ""
        scale, shown = _engineering(1.0, si)  # angles in degrees, as on every other page
        unit = f" {shown}" if shown else ""
        parts = [
            f"{r.design} in {r.scenario} ({scale * r.value:.4g}{unit}; ACS there {scale * r.acs_in_that_scenario:.4g})"
            for r in rows.itertuples()
        ]
        lines.append(
            f"{_short_aggregate(objective)}: ACS worst in {first.acs_worst_scenario} "
            f"({scale * first.acs_worst:.4g}{unit}); " + "; ".join(parts)
        )
    _text_block(fig, y, "Worst scenario of each objective", lines or ["(no objective over the scenarios)"], width=120)
    _caption(
        fig,
        "Each cell: the design's index in that scenario against the ACS's in the same scenario, percent (negative:\n"
        "lower). Columns: the scenarios with their share of the mission time. Angles in degrees.",
    )
    return fig
