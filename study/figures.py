"""Report figures. Every function takes DataFrames (never live model objects) and returns a
:class:`matplotlib.figure.Figure`; nothing here touches matplotlib's global state."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from model.modal import MODE_LABELS

__all__ = [
    "acceleration_psd_figure",
    "contour_figure",
    "convergence_figure",
    "hydraulic_force_figure",
    "mesd_spectra_figure",
    "mode_energy_figure",
    "pareto_figure",
    "radar_figure",
    "roll_moment_figure",
    "summary_figure",
    "sweep_figure",
]

COLOURS = {"acs": "#444444", "apr_ihps_original": "#1f77b4", "apr_ihps_optimized": "#2ca02c", "compromise": "#d62728"}
NAMES = {
    "acs": "ACS",
    "apr_ihps_original": "original APR-IHPS (App. 2)",
    "apr_ihps_optimized": "optimised APR-IHPS (Table 1)",
    "compromise": "best compromise (this run)",
}
SHORT = {"acs": "ACS", "apr_ihps_original": "original", "apr_ihps_optimized": "Table 1", "compromise": "compromise"}
LABELS = {
    "R_I": "R_I [m/s²]",
    "sigma_PAD": "σ_PAD [rad]",
    "sigma_RAD": "σ_RAD [rad]",
    "D_bounce": "D_bounce [J]",
    "D_pitch": "D_pitch [J]",
    "D_roll": "D_roll [J]",
    "gamma_SWS_front": "γ(σ_SWS) front",
    "gamma_SWS_rear": "γ(σ_SWS) rear",
    "gamma_TDF_front": "γ(σ_TDF) front",
    "gamma_TDF_rear": "γ(σ_TDF) rear",
}


def _colour(name: str, i: int = 0) -> str:
    return COLOURS.get(name, f"C{(i + 4) % 10}")


def _caption(fig: Figure, text: str) -> None:
    fig.text(0.5, 0.01, text, ha="center", va="bottom", fontsize=8, wrap=True)


def summary_figure(manifest: dict, summary: pd.DataFrame, parameters: pd.DataFrame) -> Figure:
    """First page: what was run, and the selected designs' parameters and indexes next to the paper's."""
    fig = Figure(figsize=(8.27, 11.69))
    fig.text(0.06, 0.965, f"Campaign {manifest['campaign']!r} ({manifest['kind']})", fontsize=15, weight="bold")
    v = manifest.get("versions", {})
    lines = [
        f"file {manifest['campaign_file']}   seed {manifest['seed']}   status {manifest['status']}",
        f"started {manifest['started']}   ended {manifest.get('ended')}   host {manifest['host']}",
        f"evaluations computed {manifest['evaluations_computed']}, from cache {manifest['evaluations_cached']}   "
        f"model {manifest['model_version']}   namespace {manifest['namespace']}",
        "versions: " + ", ".join(f"{k} {val}" for k, val in v.items()),
        f"variables {', '.join(manifest['variables'])}   objectives {', '.join(manifest['objectives']) or '-'}",
        "constraints: "
        + (
            "; ".join(
                f"{c['index']} {'<=' if c['side'] == 'upper' else '>='} {c['bound']:.4g}"
                for c in manifest["constraints"]
            )
            or "-"
        ),
    ]
    versions = lines.pop(3)
    lines[3:3] = [
        versions[: len(versions) // 2].rsplit(", ", 1)[0] + ",",
        "          " + versions[len(versions[: len(versions) // 2].rsplit(", ", 1)[0]) + 2 :],
    ]
    for i, line in enumerate(lines):
        fig.text(0.06, 0.935 - 0.017 * i, line, fontsize=7, family="monospace")
    if manifest.get("model_warning"):  # the run was made by another model than the installed one
        fig.text(0.06, 0.99, f"WARNING: {manifest['model_warning']}", fontsize=7, color="red", va="top")
    y = 0.80
    if len(parameters):
        ax = fig.add_axes([0.06, y - 0.02 - 0.022 * len(parameters), 0.88, 0.022 * (len(parameters) + 1)])
        ax.axis("off")
        cells = [
            [row["label"]] + [f"{row[c]:.4g}" for c in parameters.columns if c != "label"]
            for _, row in parameters.iterrows()
        ]
        ax.table(
            cellText=cells,
            colLabels=["design"] + [c for c in parameters.columns if c != "label"],
            loc="upper left",
            cellLoc="left",
        ).auto_set_font_size(False)
        ax.set_title("Selected designs (SI units)", fontsize=9, loc="left")
        y -= 0.05 + 0.022 * len(parameters)
    shown = summary[~summary.quantity.str.startswith(("f_", "zeta_", "a_w_"))]
    ax = fig.add_axes([0.06, 0.05, 0.88, y - 0.07])
    ax.axis("off")
    cols = [c for c in shown.columns if c not in ("quantity", "unit")]
    cells = [[row["quantity"], row["unit"]] + [f"{row[c]:.4g}" for c in cols] for _, row in shown.iterrows()]
    table = ax.table(
        cellText=cells, colLabels=["index", "unit"] + [SHORT.get(c, c) for c in cols], loc="upper left", cellLoc="left"
    )
    table.auto_set_font_size(False)
    table.set_fontsize(6)
    ax.set_title(
        "Indexes: the paper's configurations (ACS, original = App. 2, Table 1; evaluated under this\n"
        "campaign's base) and the selected designs",
        fontsize=9,
        loc="left",
    )
    return fig


def radar_figure(radar: pd.DataFrame, ranges: pd.DataFrame) -> Figure:
    """Fig. 14: indexes normalised as chi = (x - min) / (max - min) over the run's feasible designs.

    The radius shows chi clipped to [-0.25, 1.5]; clipped values are marked with a cross at the limit.
    """
    lo_r, hi_r = -0.25, 1.5
    fig = Figure(figsize=(8, 8.5))
    ax = fig.add_axes([0.12, 0.25, 0.76, 0.66], projection="polar")
    names = list(ranges["index"])
    lo, hi = ranges["min"].to_numpy(float), ranges["max"].to_numpy(float)
    span = np.where(hi > lo, hi - lo, 1.0)
    angles = np.linspace(0, 2 * np.pi, len(names), endpoint=False)
    for i, (_, row) in enumerate(radar.iterrows()):
        chi = (row[names].to_numpy(float) - lo) / span
        shown = np.clip(chi, lo_r, hi_r)
        colour = _colour(row["design"], i)
        ax.plot(
            np.append(angles, angles[0]),
            np.append(shown, shown[0]),
            label=NAMES.get(row["design"], row["design"]),
            color=colour,
            lw=1.8 if row["design"] in COLOURS else 1.0,
        )
        clipped = shown != chi
        ax.scatter(angles[clipped], shown[clipped], marker="x", color=colour, s=40)
    ax.set_rlim(lo_r, hi_r)
    ax.set_rticks([0, 0.5, 1.0, 1.5])
    ax.tick_params(axis="y", labelsize=7)
    ax.set_xticks(angles)
    ax.set_xticklabels([LABELS.get(n, n) for n in names], fontsize=8)
    ax.set_title("Normalised indexes χ (0: best, 1: worst of the run's feasible designs)", fontsize=10, pad=18)
    fig.legend(*ax.get_legend_handles_labels(), loc="lower center", ncol=2, fontsize=8, bbox_to_anchor=(0.5, 0.07))
    _caption(
        fig,
        "Fig. 14 (paper): χ(•) = (• − min)/(max − min) over the run's workable (feasible) designs; "
        "crosses: values beyond the axis range [−0.25, 1.5], drawn at its limit.",
    )
    return fig


def pareto_figure(
    evaluations: pd.DataFrame, objectives: list[str], units: dict[str, str], acs: dict[str, float], pareto: pd.DataFrame
) -> Figure:
    """Pareto front: feasible and infeasible evaluations, the front and the ACS baseline."""
    n = len(objectives)
    fig = Figure(figsize=(8, 7) if n > 2 else (7.5, 5.5))
    front = pareto.rename(columns=lambda c: c.split(" [")[0])
    feas = evaluations[evaluations.feasible]
    infeas = evaluations[~evaluations.feasible]
    pairs = [(0, 1)] if n == 2 else [(i, j) for i in range(n) for j in range(n) if i < j]
    cols = 1 if n == 2 else n - 1
    for k, (i, j) in enumerate(pairs):
        ax = fig.add_subplot(cols, cols, (i * cols + j) if n > 2 else 1)
        xi, yj = objectives[i], objectives[j]
        ax.scatter(infeas[xi], infeas[yj], s=4, c="#bbbbbb", label="infeasible", rasterized=True)
        ax.scatter(feas[xi], feas[yj], s=5, c="#7fa7d9", label="feasible", rasterized=True)
        ax.scatter(front[xi], front[yj], s=12, c="#d62728", label="Pareto front")
        if xi in acs and yj in acs:
            ax.scatter([acs[xi]], [acs[yj]], marker="*", s=160, c="k", label="ACS")
        ax.set_xlabel(f"{xi} [{units.get(xi, '')}]", fontsize=8)
        ax.set_ylabel(f"{yj} [{units.get(yj, '')}]", fontsize=8)
        ax.tick_params(labelsize=7)
        if k == 0:
            ax.legend(fontsize=7)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    _caption(
        fig,
        "Pareto front of all evaluations (objectives minimised); grey: infeasible, blue: feasible, red: "
        "non-dominated feasible, star: ACS baseline under the same road and comfort definition.",
    )
    return fig


def convergence_figure(history: pd.DataFrame) -> Figure:
    """Hypervolume and feasible share per generation."""
    fig = Figure(figsize=(7.5, 5))
    ax = fig.add_subplot(2, 1, 1)
    ax.plot(history.generation, history.hypervolume, marker=".", color="#d62728")
    ax.set_ylabel("hypervolume [1]\n(objectives / ACS, ref. 2)", fontsize=8)
    ax2 = fig.add_subplot(2, 1, 2, sharex=ax)
    ax2.plot(history.generation, 100 * history.feasible_share, marker=".", color="#1f77b4")
    ax2.set_ylabel("feasible share [%]", fontsize=8)
    ax2.set_xlabel("generation", fontsize=8)
    ax2.set_ylim(-5, 105)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    _caption(
        fig,
        "Convergence: hypervolume of the feasible population and the feasible share of the population per generation.",
    )
    return fig


def _stacked_spectra(spectra: pd.DataFrame, panels: list[tuple[str, str]], caption: str) -> Figure:
    """One semilog panel per ``(column, y label)``, a line per configuration."""
    fig = Figure(figsize=(7.5, 8))
    for k, (column, label) in enumerate(panels):
        ax = fig.add_subplot(len(panels), 1, k + 1)
        for i, (name, g) in enumerate(spectra.groupby("configuration", sort=False)):
            ax.semilogx(g.frequency_hz, g[column], label=NAMES.get(name, name), color=_colour(name, i))
        ax.set_ylabel(label, fontsize=8)
        ax.tick_params(labelsize=7)
        if k == 0:
            ax.legend(fontsize=7)
    ax.set_xlabel("frequency [Hz]", fontsize=8)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    _caption(fig, caption)
    return fig


def acceleration_psd_figure(spectra: pd.DataFrame) -> Figure:
    """Fig. 4: bounce, pitch and roll acceleration PSDs."""
    panels = [
        ("bounce_acc_psd", "bounce [(m/s²)²/Hz]"),
        ("pitch_acc_psd", "pitch [(rad/s²)²/Hz]"),
        ("roll_acc_psd", "roll [(rad/s²)²/Hz]"),
    ]
    return _stacked_spectra(
        spectra, panels, "Fig. 4 (paper): acceleration PSDs of the body (bounce, pitch, roll) on the campaign's road."
    )


def mesd_spectra_figure(spectra: pd.DataFrame) -> Figure:
    """Fig. 5: MESD spectra of the body modes."""
    panels = [
        (f"mesd_{mode}", f"{mode.replace('_', ' ')} MESD [J/Hz]") for mode in ("body_bounce", "body_pitch", "body_roll")
    ]
    return _stacked_spectra(
        spectra,
        panels,
        "Fig. 5 (paper): motion-mode energy spectral densities of the body bounce, pitch and roll modes.",
    )


def mode_energy_figure(energy: pd.DataFrame) -> Figure:
    """Figs. 6 and 15: MESD integral of every mode."""
    fig = Figure(figsize=(8, 4.8))
    ax = fig.add_subplot()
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
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    _caption(fig, "Figs. 6 and 15 (paper): MESD integrals over the band for all seven modes.")
    return fig


def hydraulic_force_figure(forces: pd.DataFrame) -> Figure:
    """Fig. 16: PSD of the dynamic cylinder force per corner."""
    fig = Figure(figsize=(7.5, 6))
    for k, corner in enumerate(("fl", "rl")):
        ax = fig.add_subplot(2, 1, k + 1)
        for i, (name, g) in enumerate(forces[forces.corner == corner].groupby("configuration", sort=False)):
            rms = np.sqrt(np.trapezoid(g.force_psd, g.frequency_hz))
            ax.semilogx(
                g.frequency_hz, g.force_psd, color=_colour(name, i), label=f"{NAMES.get(name, name)} (RMS {rms:.0f} N)"
            )
        ax.set_ylabel(f"{corner} cylinder force PSD [N²/Hz]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=7)
    ax.set_xlabel("frequency [Hz]", fontsize=8)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    _caption(
        fig,
        "Fig. 16 (paper): dynamic hydraulic cylinder forces (front-left and rear-left; the right side is symmetric).",
    )
    return fig


def roll_moment_figure(moments: pd.DataFrame, limit: float, acs_moment: float) -> Figure:
    """Fig. 9: static roll moment against roll angle."""
    fig = Figure(figsize=(7.5, 5))
    ax = fig.add_subplot()
    for i, (name, g) in enumerate(moments.groupby("configuration", sort=False)):
        style = "--" if g.element.iloc[0] == "anti-roll bars" else "-"
        ax.plot(
            np.degrees(g.roll_angle_rad),
            g.moment_nm,
            style,
            color=_colour(name, i),
            label=f"{NAMES.get(name, name)}: {g.element.iloc[0]}",
        )
    ax.axvline(np.degrees(limit), color="k", lw=0.8, ls=":")
    ax.axhline(acs_moment, color="k", lw=0.8, ls=":")
    ax.set_xlabel("body roll angle, wheels held [deg]", fontsize=8)
    ax.set_ylabel("restoring roll moment [N m]", fontsize=8)
    ax.legend(fontsize=7)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    _caption(
        fig,
        f"Fig. 9 (paper): static roll moment of the PR-IHPS (polytropic gas law) and of the anti-roll bars; "
        f"dotted: the limit angle {np.degrees(limit):.2f} deg and the bars' {acs_moment:.0f} N m there.",
    )
    return fig


def sweep_figure(evaluations: pd.DataFrame, variable: str, unit: str, acs: dict[str, float], figure: str) -> Figure:
    """Figs. 10 and 11: relative MESD change against ACS and the MESDs along a one-variable sweep."""
    ev = evaluations.sort_values(variable)
    fig = Figure(figsize=(7.5, 8))
    ax = fig.add_subplot(2, 1, 1)
    for mode in ("bounce", "pitch", "roll"):
        kappa = (acs[f"D_{mode}"] - ev[f"D_{mode}"]) / acs[f"D_{mode}"]
        ax.plot(ev[variable], 100 * kappa, marker=".", label=f"κ(D_{mode})")
    ax.axhline(0, color="k", lw=0.8)
    ax.set_ylabel("κ(D_j) = (D_ACS − D)/D_ACS [%]", fontsize=8)
    ax.legend(fontsize=7)
    ax2 = fig.add_subplot(2, 1, 2, sharex=ax)
    for mode in ("bounce", "pitch", "roll"):
        ax2.plot(ev[variable], ev[f"D_{mode}"], marker=".", label=f"D_{mode}")
        ax2.axhline(acs[f"D_{mode}"], lw=0.8, ls=":", color=ax2.lines[-1].get_color())
    ax2.set_ylabel("motion-mode energy [J]", fontsize=8)
    ax2.set_xlabel(f"{variable} [{unit}]", fontsize=8)
    ax2.legend(fontsize=7)
    if ev[variable].min() > 0 and ev[variable].max() / ev[variable].min() > 20:
        ax.set_xscale("log")
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    _caption(
        fig,
        f"{figure}: relative change of the body-mode energies against the ACS (top) and the energies "
        "(bottom; dotted: ACS) along the sweep.",
    )
    return fig


def contour_figure(
    evaluations: pd.DataFrame,
    x: str,
    y: str,
    units: dict[str, str],
    indexes: list[str],
    acs: dict[str, float],
    figure: str,
) -> Figure:
    """Figs. 12 and 13: contour maps over two swept variables, with the ACS level drawn."""
    fig = Figure(figsize=(8.27, 8))
    xs, ys = np.unique(evaluations[x]), np.unique(evaluations[y])
    table = evaluations.set_index([x, y])
    for k, index in enumerate(indexes):
        ax = fig.add_subplot(2, 2, k + 1)
        z = np.array([[table.loc[(xv, yv), index] for xv in xs] for yv in ys])
        cs = ax.contourf(xs, ys, z, levels=14, cmap="viridis")
        fig.colorbar(cs, ax=ax).ax.tick_params(labelsize=6)
        if index in acs and np.nanmin(z) < acs[index] < np.nanmax(z):
            ax.contour(xs, ys, z, levels=[acs[index]], colors="r", linestyles=":", linewidths=1.5)
        ax.set_title(f"{LABELS.get(index, index)}" + (f"  (ACS {acs[index]:.4g})" if index in acs else ""), fontsize=8)
        ax.set_xlabel(f"{x} [{units.get(x, '')}]", fontsize=7)
        ax.set_ylabel(f"{y} [{units.get(y, '')}]", fontsize=7)
        ax.tick_params(labelsize=6)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    _caption(
        fig, f"{figure}: contour maps over {x} × {y}; red dotted line: the ACS level (below it is the workable region)."
    )
    return fig


NOISE_FLOOR = 1e-9
"""A history whose largest |value| is below this fraction of its panel's scale (1 rad, 1 N, 1 m/s^2) is numerical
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
    configuration whose history is numerical noise in a panel (below :data:`NOISE_FLOOR`) is not drawn.
    """
    data = histories[histories.manoeuvre == manoeuvre]
    kind = data.kind.iloc[0]
    fig = Figure(figsize=(8, 8))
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
    lifted_any = False
    for k, (column, label, transform) in enumerate(panels):
        ax = fig.add_subplot(3, 2, k + 1)
        quiet = []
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
        if quiet:
            ax.text(0.02, 0.95, "not excited: " + ", ".join(quiet), transform=ax.transAxes, fontsize=7, va="top")
        if column == "tyre_load_min_n":
            ax.axhline(0.0, color="k", lw=0.8, ls=":")
            if lifted_any:
                ax.legend(fontsize=6, loc="lower right")
        ax.set_ylabel(label, fontsize=8)
        ax.tick_params(labelsize=7)
        if k >= 4:
            ax.set_xlabel("time [s]", fontsize=8)
        if k == 0:
            ax.legend(fontsize=7)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    _caption(
        fig,
        f"Manoeuvre {manoeuvre!r} ({kind.replace('_', ' ')}): the best compromise against the ACS; shaded: a "
        "wheel is off the road (linear solver: its results after the first lift are not physical).",
    )
    return fig
