"""``report/`` of a run: a multi-page PDF (bookmarked, numbered, A4 portrait) and one PNG per page, headless.

:func:`build_report` computes the tables (:mod:`study.report.data`, written to ``report/data/``), draws every
page from them (:mod:`study.report.figures`) and writes the files atomically. ``python -m study report RUN_DIR``
rebuilds it; every finished run writes it.

Each page is drawn once, by matplotlib's PDF backend; its PNG is that PDF page rasterised by pdfium (pypdfium2), in
a tenth of the time a second draw by matplotlib's Agg would take, and showing exactly the PDF's layout. The pages'
PDFs are joined, with an outline (bookmarks), by pypdf, because matplotlib's PDF backend cannot write one and pypdf
is a small, pure-Python, well-kept library for exactly that.
"""

from __future__ import annotations

import gc
import io
import multiprocessing
import os
import sys
import tempfile
import time
from collections.abc import Callable
from datetime import UTC
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..common.safety import append_line, check_run_directory, creation_mode
from . import figures  # matplotlib only when a page is drawn (study.report.figures imports it lazily)
from .data import reference_designs

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "Page",
    "ReportError",
    "build_report",
    "build_reports",
    "log_report_failure",
    "render_pages",
    "report_figures",
    "report_pages",
    "write_pages",
    "write_pdf",
]

Page = tuple[str, str, Callable[[], "Figure"]]  # (file stem, bookmark title, figure factory)


def _optimisation_pages(data) -> list[Page]:
    run, campaign, t = data.run, data.campaign, data.tables
    units = {v.name: v.unit for v in campaign.variables} | _output_units(t["summary"])
    refs = t["references"]
    refs = refs[refs.configuration.isin(reference_designs(campaign))]  # markers of this run's references only
    compromise = t["selected"].iloc[0] if len(t["selected"]) else None
    objectives = list(campaign.objectives)
    title = f"Verdict: {campaign.name}"
    headline = list(t["headline"]["line"]) if "headline" in t else []
    verdicts = figures.verdict_figures(
        title, t["run_info"], t.get("recommended"), t.get("changes"), t["warnings"], headline
    )
    pages = [
        ("verdict" if k == 0 else f"verdict-{k + 1}", "Verdict" if k == 0 else f"Verdict (warnings, {k + 1})", f)
        for k, f in enumerate(verdicts)
    ]
    if "robustness" in t:
        from .robustness import robustness_figure

        pages.append(("robustness", "Robustness", lambda: robustness_figure(campaign, t["robustness"], units)))
    pages += [
        (
            "constraints-variables-modes",
            "Constraints, variables and modes",
            lambda: figures.detail_figure(t["constraints"], t["bounds"], t["modes"], units),
        ),
        ("radar", "Radar of the indexes (Fig. 14)", lambda: figures.radar_figure(t["radar"], t["radar_range"])),
        (
            "pareto",
            "Pareto front",
            lambda: figures.pareto_figure(run.evaluations, objectives, units, refs, run.pareto, compromise),
        ),
    ]
    if len(objectives) >= 3 and len(run.pareto):
        front = run.pareto.rename(columns=lambda c: c.split(" [")[0])
        pages.append(
            (
                "parallel",
                "Front in parallel coordinates",
                lambda: figures.parallel_figure(front, objectives, units, refs, compromise),
            )
        )
    pages.append(("convergence", "Convergence", lambda: figures.convergence_figure(run.history)))
    modes = t["modes"]
    pages += [
        (
            "acceleration-psd",
            "Acceleration PSDs (Fig. 4)",
            lambda: figures.acceleration_psd_figure(t["spectra"], modes),
        ),
        ("mesd-spectra", "MESD spectra (Fig. 5)", lambda: figures.mesd_spectra_figure(t["spectra"], modes)),
        ("mode-energy", "Mode energies (Figs. 6, 15)", lambda: figures.mode_energy_figure(t["mode_energy"])),
    ]
    if len(t["hydraulic_forces"]):
        pages.append(
            (
                "hydraulic-forces",
                "Cylinder forces (Fig. 16)",
                lambda: figures.hydraulic_force_figure(t["hydraulic_forces"]),
            )
        )
    acs = refs.set_index("configuration").loc["acs"]
    pages.append(
        (
            "roll-moment",
            "Static roll moment (Fig. 9)",
            lambda: figures.roll_moment_figure(
                t["roll_moment"], campaign.base.limit_roll_angle, float(acs["M_roll_limit"])
            ),
        )
    )
    histories = t["manoeuvres"]
    if len(histories):
        for name in dict.fromkeys(histories.manoeuvre):
            pages.append(
                (f"manoeuvre-{name}", f"Manoeuvre {name}", lambda name=name: figures.manoeuvre_figure(histories, name))
            )
    if "scenario_changes" in t and len(t["scenario_changes"]):
        pages.append(
            (
                "scenarios",
                "Scenarios",
                lambda: figures.scenario_figure(t["scenario_changes"], t["scenario_worst"]),
            )
        )
    modal = t["summary"].quantity.str.startswith(("f_", "zeta_"))  # on page 2 already, as the modal table
    # each scenario's outputs are on the scenario page (and in data/summary.csv); the tables keep the base's
    scenarios = tuple(f"{s.name}." for s in campaign.base.scenarios)
    modal |= t["summary"].quantity.str.startswith(scenarios) if scenarios else False
    summary = _in_degrees(t["summary"][~modal]).rename(columns=figures.SHORT)
    table_title = "All indexes: the paper's designs and the selected ones"
    for k in range(figures.table_page_count(summary)):
        pages.append(
            (
                f"indexes-{k + 1}",
                "All indexes" + (f" ({k + 1})" if k else ""),
                lambda k=k: figures.table_page(summary, table_title, k),
            )
        )
    return pages


def _grid_pages(data) -> list[Page]:
    run, campaign, t = data.run, data.campaign, data.tables
    units = {v.name: v.unit for v in campaign.variables} | _output_units(t["summary"])
    acs = t["references"].set_index("configuration").loc["acs"].to_dict()
    workable = t["workable"]["workable"].to_numpy(bool)
    names = list(campaign.variable_names)
    ev = run.evaluations
    notes = [_partners_note(campaign, t.get("sweep_partners"))]
    if len(names) == 1:
        (v,) = campaign.variables
        notes.append(_roll_moment_note(ev, v, acs["M_roll_limit"], campaign.base.limit_roll_angle))
    pages = [
        (
            "sweep-summary",
            "Sweep summary",
            lambda: figures.sweep_summary_figure(
                f"Sweep: {campaign.name}",
                t["run_info"],
                t["sweep_summary"],
                float(workable.mean()) if len(workable) else float("nan"),
                t["warnings"],
                notes,
                units,
            ),
        ),
    ]
    if len(names) == 1:
        (v,) = campaign.variables
        fig_no = {"C_a": "Fig. 10 (paper)", "Z_A": "Fig. 11 (paper)"}.get(v.name, "Sweep")
        pages.append(
            (
                "sweep",
                fig_no.replace(" (paper)", "") + " sweep",
                lambda: figures.sweep_figure(ev, v.name, units[v.name], acs, fig_no, v.scale, t["paper_values"]),
            )
        )
        if "roll_moment_family" in t:
            x = ev.sort_values(v.name)
            limit = figures.crossing(
                x[v.name].to_numpy(float), x.M_roll_limit.to_numpy(float), acs["M_roll_limit"], log=v.scale == "log"
            )
            pages.append(
                (
                    "roll-moment-family",
                    "Static roll moment over C_a (Fig. 9)",
                    lambda: figures.roll_moment_family_figure(
                        t["roll_moment_family"], campaign.base.limit_roll_angle, acs["M_roll_limit"], limit
                    ),
                )
            )
    elif len(names) == 2:
        x, y = names
        scales = {v.name: v.scale for v in campaign.variables}
        for stem, title, indexes, fig_no in (
            (
                "contours-comfort",
                "Comfort and energies (Fig. 12)",
                ["R_I", "D_bounce", "D_pitch", "D_roll"],
                "Fig. 12 (paper)",
            ),
            (
                "contours-sws-tdf",
                "Working space and tyre load (Fig. 13)",
                ["gamma_SWS_front", "gamma_SWS_rear", "gamma_TDF_front", "gamma_TDF_rear"],
                "Fig. 13 (paper)",
            ),
        ):
            pages.append(
                (
                    stem,
                    title,
                    lambda indexes=indexes, fig_no=fig_no: figures.contour_figure(
                        ev, x, y, units, indexes, acs, fig_no, t["paper_values"], workable, scales
                    ),
                )
            )
    return pages


def _in_degrees(summary):
    """The summary table with every angle (unit ``rad``) in degrees, for the page (data/summary.csv stays SI)."""
    out = summary.copy()
    angles = out["unit"] == "rad"
    numeric = [c for c in out.columns if c not in ("quantity", "unit")]
    out.loc[angles, numeric] = out.loc[angles, numeric].astype(float) * (180.0 / np.pi)
    out.loc[angles, "unit"] = "deg"
    return out


def _partners_note(campaign, partners) -> str:
    """One sentence: what is swept over which range, and the swept variables' fixed partners."""
    from .verdict import engineering

    swept = "; ".join(
        f"{v.name} from {v.low:.3g} to {v.high:.3g} {v.unit} ({v.points} points, {v.scale})" for v in campaign.variables
    )
    held = []
    for r in partners.itertuples() if partners is not None else ():
        value, unit = engineering(r.value, r.unit)
        held.append(f"{r.variable} = {value:.4g} {unit} ({r.source})")
    return f"Swept: {swept}. Held fixed: {', '.join(held) or 'nothing else'}."


def _roll_moment_note(ev, v, ref: float, angle: float) -> str:
    """Where a one-variable sweep's roll moment at the limit angle meets the ACS bars', said as it is: it meets
    it at a value, lies above it everywhere or below it everywhere."""
    x = ev.sort_values(v.name)
    moment = x.M_roll_limit.to_numpy(float)
    finite = moment[np.isfinite(moment)]
    deg = np.degrees(angle)
    limit = figures.crossing(x[v.name].to_numpy(float), moment, ref, log=v.scale == "log")
    if not finite.size:
        return "No design of the sweep has a roll moment (every one failed)."
    span = f"{finite.min():.0f} to {finite.max():.0f} N m"
    if np.isfinite(limit):
        return (
            f"Handling limit: the roll moment at {deg:.2f} deg ({span} over the sweep) meets the ACS bars' "
            f"{ref:.0f} N m at {v.name} = {limit:.3g} {v.unit}."
        )
    if finite.min() >= ref:
        return (
            f"The roll moment at {deg:.2f} deg ({span}) is at or above the ACS bars' {ref:.0f} N m over the whole "
            f"sweep: handling does not limit {v.name} here."
        )
    return (
        f"The roll moment at {deg:.2f} deg ({span}) stays below the ACS bars' {ref:.0f} N m over the whole sweep: "
        f"no {v.name} in it meets the handling requirement."
    )


def report_pages(data) -> list[Page]:
    """The report's pages, in order, as (file stem, bookmark title, figure factory); stems numbered from 01.
    Figures are built only when drawn, so that each drawing process builds only its own."""
    if data.campaign.kind == "sensitivity":
        from .sensitivity import sensitivity_pages

        pages = sensitivity_pages(data)
    else:
        pages = _optimisation_pages(data) if data.campaign.kind == "optimisation" else _grid_pages(data)
    return [(f"{k + 1:02d}-{stem}", title, fig) for k, (stem, title, fig) in enumerate(pages)]


def report_figures(data) -> list[tuple[str, Figure]]:
    """The report's figures, in page order, as (file stem, figure)."""
    return [(stem, factory()) for stem, _, factory in report_pages(data)]


def _output_units(summary) -> dict[str, str]:
    return dict(zip(summary["quantity"], summary["unit"], strict=True))


def _atomic_save(path: Path, save) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
    os.fchmod(fd, creation_mode())  # the user's umask, not mkstemp's 0600
    os.close(fd)
    try:
        save(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


PNG_DPI = 100
PNG_OPTIONS = {"compress_level": 1}  # zlib level 1: about 4x faster to encode than the default 6, files ~30 % larger


def _png_of_pdf(pdf: bytes):
    """The one-page PDF ``pdf`` rasterised at :data:`PNG_DPI` (a PIL image): each page is drawn once, as the
    PDF, and pdfium renders its PNG from it, in a tenth of the time a second draw by matplotlib's Agg takes."""
    import pypdfium2

    document = pypdfium2.PdfDocument(pdf)
    try:
        return document[0].render(scale=PNG_DPI / 72).to_pil()
    finally:
        document.close()


def render_pages(pages: list[Page], indices: list[int], target: Path, footer: str) -> dict[int, bytes]:
    """Build pages ``indices`` of ``pages``, number them (``footer``, page k of n), write each one's PNG into
    ``target`` and return each as a one-page PDF (bytes), by page index.

    Each page is drawn once, into its PDF; the PNG is that PDF rasterised (:func:`_png_of_pdf`), so that the
    two show the same layout."""
    n = len(pages)
    target.mkdir(parents=True, exist_ok=True)
    out = {}
    for k in indices:
        stem, _, factory = pages[k]
        fig = factory()
        if tuple(np.round(fig.get_size_inches(), 2)) != figures.PAGE:
            fig.set_size_inches(*figures.PAGE)  # a figure drawn elsewhere: one page size throughout the PDF
        fig.text(0.97, 0.004, f"{footer}   page {k + 1} of {n}", ha="right", va="bottom", fontsize=6.5, color="#555555")
        buffer = io.BytesIO()
        fig.savefig(buffer, format="pdf")
        out[k] = buffer.getvalue()
        image = _png_of_pdf(out[k])
        _atomic_save(target / f"{stem}.png", lambda tmp, image=image: image.save(tmp, format="png", **PNG_OPTIONS))
    return out


def write_pdf(path: Path, titles: list[str], pdfs: list[bytes]) -> None:
    """Join one-page PDFs into ``path`` (atomically) with one bookmark per page, shown when the file opens."""
    from pypdf import PdfReader, PdfWriter

    def write(tmp: str) -> None:
        writer = PdfWriter()
        for k, (title, data) in enumerate(zip(titles, pdfs, strict=True)):
            writer.append(PdfReader(io.BytesIO(data)))
            writer.add_outline_item(title=title, page_number=k)
        writer.page_mode = "/UseOutlines"
        with open(tmp, "wb") as handle:
            writer.write(handle)

    _atomic_save(path, write)


def write_pages(pages: list[Page], target: Path, footer: str) -> list[Path]:
    """Draw ``pages`` (stem, bookmark title, figure factory) into ``target``: one PNG per page and
    ``report.pdf``; returns the PNG paths and the PDF path (last)."""
    pdfs = render_pages(pages, list(range(len(pages))), target, footer)
    write_pdf(target / "report.pdf", [title for _, title, _ in pages], [pdfs[k] for k in range(len(pages))])
    return [target / f"{stem}.png" for stem, _, _ in pages] + [target / "report.pdf"]


def _drawing_processes(n_jobs: int, n_pages: int) -> int:
    """How many processes draw ``n_pages`` pages when ``n_jobs`` are allowed: never more than the pages, and one
    where the platform cannot fork (fresh worker interpreters cost more than a report's drawing saves) or where
    joblib would not start a process pool (in a daemon process or off the main thread: it would draw in one
    process, and the progress line would be wrong)."""
    import threading

    if (
        "fork" not in multiprocessing.get_all_start_methods()
        or multiprocessing.current_process().daemon
        or threading.current_thread() is not threading.main_thread()
    ):
        return 1
    return max(1, min(n_jobs, n_pages))


_FORKED: tuple | None = None  # (pages, target, footer, also), inherited by the forked drawing processes


def _render_forked(k: int) -> bytes | None:
    """Page ``k`` of the pages a forked drawing process inherited in :data:`_FORKED`, as a one-page PDF; ``k = -1``:
    the inherited ``also`` task instead (None)."""
    pages, target, footer, also = _FORKED
    return also() if k < 0 else _render_sent(pages, k, target, footer)


def _render_sent(pages: list[Page], k: int, target: Path, footer: str) -> bytes:
    """Page ``k`` of ``pages`` (sent to the worker, tables and all), as a one-page PDF."""
    return render_pages(pages, [k], target, footer)[k]


def _render_in_parallel(
    pages: list[Page],
    target: Path,
    footer: str,
    n_jobs: int,
    backend: str = "multiprocessing",
    also: Callable[[], None] | None = None,
) -> dict[int, bytes]:
    """Draw ``pages`` in ``n_jobs`` processes (here when 1; :func:`_drawing_processes`); the one-page PDFs by page
    index. ``also``: one more task for the same processes (writing the tables), run first.

    The processes are joblib's ``multiprocessing`` workers, forked: they inherit the tables, the imports and the
    font caches, so that they start in milliseconds, and each takes the next page as soon as it is free. loky's
    workers are fresh interpreters, which spend longer importing and receiving the tables than a small report
    takes to draw, and threads hold the GIL while they draw (``backend``: benchmarks/report.py compares them).
    """
    global _FORKED
    if n_jobs <= 1:
        if also is not None:
            also()
        return render_pages(pages, list(range(len(pages))), target, footer)
    # matplotlib's PDF backend and pdfium are imported here, before the fork, so that no drawing process imports them
    import matplotlib.backends.backend_pdf  # noqa: F401
    import pypdfium2  # noqa: F401
    from joblib import Parallel, delayed

    options = {"n_jobs": n_jobs, "backend": backend, "batch_size": 1, "pre_dispatch": "all", "timeout": 600}
    first = [] if also is None else [-1]
    if backend != "multiprocessing":
        tasks = [delayed(also)() for _ in first] + [
            delayed(_render_sent)(pages, k, target, footer) for k in range(len(pages))
        ]
        return dict(enumerate(Parallel(**options)(tasks)[len(first) :]))
    _FORKED = (pages, target, footer, also)
    # joblib collects garbage before it forks: with this process's objects frozen (out of the collector's sight,
    # and untouched in the children, which then copy fewer pages) the pool starts in 0.04 s instead of 0.2-0.4 s
    gc.freeze()
    try:
        parallel = Parallel(**options, context=multiprocessing.get_context("fork"))
        pdfs = parallel(delayed(_render_forked)(k) for k in first + list(range(len(pages))))
    finally:
        gc.unfreeze()
        _FORKED = None
    return dict(enumerate(pdfs[len(first) :]))


def _stderr_line(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def build_report(
    run_directory: str | os.PathLike[str],
    progress: Callable[[str], None] | None = _stderr_line,
    n_jobs: int | None = None,
    evaluate=None,
) -> list[Path]:
    """Write ``RUN/report/report.pdf``, one PNG per page and ``report/data/*.csv``; returns the PNG paths and
    the PDF path (last).

    ``evaluate``: how the robustness page's sample is evaluated (:func:`study.report.data.compute_report_data`).

    ``progress`` receives one line when the report starts and one when it is written (None: silent).
    ``n_jobs`` processes draw the pages (default: 2, or 1 on a one-core machine), each taking the next page when
    it is free (:func:`_render_in_parallel`).
    """
    from .data import compute_report_data

    t0 = time.perf_counter()
    run_directory = Path(run_directory)
    check_run_directory(run_directory)  # report/ linked elsewhere would be written, and its PNGs deleted, there
    n_jobs = n_jobs or min(2, os.cpu_count() or 1)
    data = compute_report_data(run_directory, evaluate)
    target = run_directory / "report"
    (target / "data").mkdir(parents=True, exist_ok=True)
    pages = report_pages(data)
    n_jobs = _drawing_processes(n_jobs, len(pages))
    if progress is not None:
        processes = f"{n_jobs} process" + ("es" if n_jobs > 1 else "")
        progress(f"report {data.campaign.name}: drawing {len(pages)} pages ({processes}) ...")
    footer = f"{data.campaign.name} ({run_directory.name})"
    # the tables are written by a drawing process too: a few tenths of a second fewer before the pages start
    pdfs = _render_in_parallel(pages, target, footer, n_jobs, also=partial(data.save, target / "data"))
    write_pdf(target / "report.pdf", [title for _, title, _ in pages], [pdfs[k] for k in range(len(pages))])
    paths = [target / f"{stem}.png" for stem, _, _ in pages] + [target / "report.pdf"]
    for stale in set(target.glob("*.png")) - set(paths):  # pages of an earlier build that no longer exist
        stale.unlink()
    if progress is not None:
        progress(f"report {data.campaign.name}: {len(pages)} pages in {time.perf_counter() - t0:.1f} s -> {paths[-1]}")
    return paths


class ReportError(RuntimeError):
    """The report stage failed for one or more runs whose results were already complete.

    Attributes
    ----------
    failures : list of (run directory, exception) pairs; each traceback is appended to that run's ``run.log``
    """

    def __init__(self, failures: list[tuple[Path, BaseException]]) -> None:
        self.failures = failures
        parts = [f"{d}: {type(e).__name__}: {e} (traceback in {Path(d) / 'run.log'})" for d, e in failures]
        super().__init__("; ".join(parts))

    def message(self) -> str:
        """The lines the command line prints: what failed, that the results are complete, where the traceback is
        and the command that rebuilds the report."""
        dirs = [str(d) for d, _ in self.failures]
        return (
            f"error: the report could not be written: {self}. The run's results are complete and saved "
            f"(manifest.json, evaluations, pareto.csv); only report/ is missing or stale. Rebuild it with: "
            f"{sys.executable} -m study report {' '.join(dirs)}"
        )


def log_report_failure(run_directory: Path, error: BaseException) -> None:
    """Append ``error``'s traceback to ``run_directory/run.log``, time-stamped like the run's own lines (never
    through a symbolic link)."""
    import traceback
    from datetime import datetime

    stamp = datetime.now(UTC).isoformat(timespec="seconds")
    text = "".join(traceback.format_exception(type(error), error, error.__traceback__))
    append_line(run_directory / "run.log", f"{stamp} report failed: {type(error).__name__}: {error}\n{text.rstrip()}")


def build_reports(
    run_directories: list[str | os.PathLike[str]],
    n_jobs: int | None = None,
    progress: Callable[[str], None] | None = _stderr_line,
    evaluate=None,
) -> ReportError | None:
    """The report stage: :func:`build_report` for every run, each failure's traceback appended to its
    ``run.log``; returns a :class:`ReportError` naming every failure (None if every report was written), so
    that the caller decides when to raise it (after the runs' own checks).

    ``n_jobs`` drawing processes (default: :func:`build_report`'s), never more than the machine's cores;
    ``evaluate`` as for :func:`build_report`.
    """
    failures = []
    n = None if n_jobs is None else max(1, min(int(n_jobs), os.cpu_count() or 1))
    for directory in map(Path, run_directories):
        try:
            build_report(directory, progress=progress, n_jobs=n, evaluate=evaluate)
        except Exception as error:  # any failure of this stage: the run itself is complete
            log_report_failure(directory, error)
            failures.append((directory, error))
    return ReportError(failures) if failures else None
