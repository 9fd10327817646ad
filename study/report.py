"""``report/`` of a run: a multi-page PDF and one PNG per figure, headless (matplotlib's Agg canvas).

:func:`build_report` computes the tables (:mod:`study.report_data`, written to ``report/data/``), draws every
figure from them (:mod:`study.figures`) and writes the files atomically. ``python -m study report RUN_DIR``
rebuilds it; every finished run writes it.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.backends.backend_pdf import PdfPages
from matplotlib.figure import Figure

from . import figures
from .report_data import compute_report_data

__all__ = ["build_report", "report_figures"]


def report_figures(data) -> list[tuple[str, Figure]]:
    """The report's figures, in page order, as (file stem, figure)."""
    run, campaign, t = data.run, data.campaign, data.tables
    units = {v.name: v.unit for v in campaign.variables} | _output_units(t["summary"])
    refs = t["references"].set_index("configuration")
    acs = refs.loc["acs"].to_dict()
    out = [("01-summary", figures.summary_figure(run.manifest, t["summary"], t["selected_parameters"]))]
    if campaign.kind == "nsga2":
        out.append(("02-radar", figures.radar_figure(t["radar"], t["radar_range"])))
        out.append(
            ("03-pareto", figures.pareto_figure(run.evaluations, list(campaign.objectives), units, acs, run.pareto))
        )
        out.append(("04-convergence", figures.convergence_figure(run.history)))
    else:
        names = list(campaign.variable_names)
        if len(names) == 1:
            fig_no = {"C_a": "Fig. 10 (paper)", "Z_A": "Fig. 11 (paper)"}.get(names[0], "Sweep")
            out.append(("02-sweep", figures.sweep_figure(run.evaluations, names[0], units[names[0]], acs, fig_no)))
        else:
            x, y = names
            out.append(
                (
                    "02-contours-comfort",
                    figures.contour_figure(
                        run.evaluations, x, y, units, ["R_I", "D_bounce", "D_pitch", "D_roll"], acs, "Fig. 12 (paper)"
                    ),
                )
            )
            out.append(
                (
                    "03-contours-sws-tdf",
                    figures.contour_figure(
                        run.evaluations,
                        x,
                        y,
                        units,
                        ["gamma_SWS_front", "gamma_SWS_rear", "gamma_TDF_front", "gamma_TDF_rear"],
                        acs,
                        "Fig. 13 (paper)",
                    ),
                )
            )
    n = len(out) + 1
    out.append((f"{n:02d}-acceleration-psd", figures.acceleration_psd_figure(t["spectra"])))
    out.append((f"{n + 1:02d}-mesd-spectra", figures.mesd_spectra_figure(t["spectra"])))
    out.append((f"{n + 2:02d}-mode-energy", figures.mode_energy_figure(t["mode_energy"])))
    if len(t["hydraulic_forces"]):
        out.append((f"{n + 3:02d}-hydraulic-forces", figures.hydraulic_force_figure(t["hydraulic_forces"])))
    out.append(
        (
            f"{n + 4:02d}-roll-moment",
            figures.roll_moment_figure(t["roll_moment"], campaign.base.limit_roll_angle, float(acs["M_roll_limit"])),
        )
    )
    histories = t["manoeuvres"]
    if len(histories):
        for k, name in enumerate(dict.fromkeys(histories.manoeuvre)):
            out.append((f"{n + 5 + k:02d}-manoeuvre-{name}", figures.manoeuvre_figure(histories, name)))
    return out


def _output_units(summary) -> dict[str, str]:
    return dict(zip(summary["quantity"], summary["unit"], strict=True))


def _atomic_save(path: Path, save) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        save(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def build_report(run_directory: str | os.PathLike[str]) -> list[Path]:
    """Write ``RUN/report/report.pdf``, one PNG per figure and ``report/data/*.csv``; returns the PNG paths
    and the PDF path (last)."""
    run_directory = Path(run_directory)
    data = compute_report_data(run_directory)
    target = run_directory / "report"
    (target / "data").mkdir(parents=True, exist_ok=True)
    data.save(target / "data")
    pages = report_figures(data)
    paths = []
    for stem, fig in pages:
        FigureCanvasAgg(fig)
        path = target / f"{stem}.png"
        _atomic_save(path, lambda tmp, fig=fig: fig.savefig(tmp, dpi=110, format="png"))
        paths.append(path)

    def write_pdf(tmp: str) -> None:
        with PdfPages(tmp) as pdf:
            for _, fig in pages:
                pdf.savefig(fig)

    pdf_path = target / "report.pdf"
    _atomic_save(pdf_path, write_pdf)
    paths.append(pdf_path)
    return paths
