"""Reports: every page renders from a small saved run; the PDF has one bookmarked A4 page per PNG; the verdict's
numbers are the run's tables; the warnings fire on a degenerate front."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from study import load_run, parse_campaign
from study.report import verdict
from study.report.data import select_designs

from .test_engine import run_cli

CAMPAIGNS = Path(__file__).resolve().parents[2] / "campaigns"
PNG = b"\x89PNG\r\n\x1a\n"


def pdf_outline(path: Path) -> tuple[int, list[str], set[tuple[float, float]]]:
    """Page count, bookmark titles and the set of page sizes (points) of a PDF."""
    from pypdf import PdfReader

    reader = PdfReader(path)
    sizes = {(round(float(p.mediabox.width)), round(float(p.mediabox.height))) for p in reader.pages}
    return len(reader.pages), [item.title for item in reader.outline], sizes


@pytest.fixture(scope="module")
def nsga2_run(tmp_path_factory):
    from .conftest import TINY

    tmp = tmp_path_factory.mktemp("report")
    path = tmp / "tiny.toml"
    path.write_text(
        TINY.format(population=12, generations=3, out=(tmp / "run").as_posix(), cache=(tmp / "c").as_posix())
    )
    run_cli("run", path, "--out", tmp / "run", report=True)
    return tmp / "run"


@pytest.fixture(scope="module")
def grid_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("grid")
    text = (CAMPAIGNS / "sweep-zh-zr.toml").read_text().replace("points = 41", "points = 3")
    text = text.replace(
        'directory = "reports/runs/sweep-zh-zr"', f'directory = "{(tmp / "run").as_posix()}"\ncache = false'
    )
    (tmp / "g.toml").write_text(text)
    run_cli("run", tmp / "g.toml", report=True)
    return tmp / "run"


A4_POINTS = (595, 842)


def check_report(directory: Path, parts: list[str]) -> list[Path]:
    """Every page is a PNG and a bookmarked page of one A4 PDF; the stems contain ``parts`` in that order."""
    report = directory / "report"
    pngs = sorted(report.glob("*.png"))
    for png in pngs:
        data = png.read_bytes()
        assert data.startswith(PNG) and len(data) > 10_000, png
    pages, titles, sizes = pdf_outline(report / "report.pdf")
    assert pages == len(pngs) == len(titles)
    assert sizes == {A4_POINTS}
    stems = [p.stem for p in pngs]
    found = [next(k for k, s in enumerate(stems) if part in s) for part in parts]
    assert found == sorted(found), stems
    return pngs


def test_nsga2_report_has_every_page(nsga2_run):
    pngs = check_report(
        nsga2_run,
        [
            "verdict",
            "constraints-variables-modes",
            "radar",
            "pareto",
            "convergence",
            "acceleration-psd",
            "mesd-spectra",
            "mode-energy",
            "hydraulic-forces",
            "roll-moment",
            "indexes",
        ],
    )
    assert pngs[0].stem == "01-verdict"
    _, titles, _ = pdf_outline(nsga2_run / "report" / "report.pdf")
    verdicts = [t for t in titles if t.startswith("Verdict")]  # warnings that do not fit continue on the next
    assert titles[0] == "Verdict" and titles[len(verdicts)] == "Constraints, variables and modes"


def test_grid_report_has_the_contour_maps(grid_run):
    pngs = check_report(grid_run, ["sweep-summary", "contours-comfort", "contours-sws-tdf"])
    assert len(pngs) == 3  # no repeated pages of the paper's fixed configurations


def test_summary_table_equals_the_runs_csvs(nsga2_run):
    run = load_run(nsga2_run)
    summary = pd.read_csv(nsga2_run / "report" / "data" / "summary.csv").set_index("quantity")
    refs = run.references.set_index("configuration")
    for quantity in ("R_I", "D_pitch", "gamma_TDF_front", "M_roll_limit"):
        assert summary.loc[quantity, "acs"] == pytest.approx(refs.loc["acs", quantity], rel=1e-12)
    selected = pd.read_csv(nsga2_run / "report" / "data" / "selected_parameters.csv")
    ev = run.evaluations
    for _, row in selected.iterrows():
        match = ev[np.isclose(ev.Z_A, row.Z_A, rtol=1e-15) & np.isclose(ev.C_a, row.C_a, rtol=1e-15)].iloc[0]
        for quantity in ("R_I", "D_pitch", "sigma_RAD"):
            assert summary.loc[quantity, row.label] == pytest.approx(match[quantity], rel=1e-12)


def test_report_command_rebuilds_from_the_saved_run(nsga2_run):
    for png in (nsga2_run / "report").glob("*.png"):
        png.unlink()
    proc = subprocess.run(
        [sys.executable, "-m", "study", "report", str(nsga2_run)], capture_output=True, text=True, check=False
    )
    assert proc.returncode == 0, proc.stderr
    check_report(nsga2_run, ["verdict", "radar", "pareto"])


def test_manoeuvre_campaign_reports_its_time_histories(tmp_path):
    from .conftest import TINY

    text = TINY.format(
        population=8, generations=1, out=(tmp_path / "run").as_posix(), cache=(tmp_path / "c").as_posix()
    )
    text = text.replace(
        "[algorithm]",
        '[[manoeuvres]]\nname = "stop"\nkind = "braking"\nduration = 4.0\n\n'
        '[[manoeuvres]]\nname = "bump"\nkind = "bump"\nsolver = "nonlinear"\nheight = 0.02\n'
        "duration = 2.0\n\n[algorithm]",
    )
    text = text.replace('index = "D_pitch"', 'index = "stop.pitch_peak"')
    path = tmp_path / "m.toml"
    path.write_text(text)
    run_cli("run", path, report=True)
    run = load_run(tmp_path / "run")
    assert run.evaluations["stop.pitch_peak"].between(0.005, 0.2).all()
    assert run.evaluations["bump.pelvis_vertical_vdv"].gt(0).all()
    pngs = check_report(tmp_path / "run", ["verdict", "roll-moment", "manoeuvre"])
    assert any("manoeuvre-stop" in p.stem for p in pngs) and any("manoeuvre-bump" in p.stem for p in pngs)
    histories = pd.read_csv(tmp_path / "run" / "report" / "data" / "manoeuvres.csv")
    assert set(histories.configuration) == {"acs", "compromise"} and set(histories.manoeuvre) == {"stop", "bump"}


def test_report_command_rejects_a_non_run(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "study", "report", str(tmp_path)], capture_output=True, text=True, check=False
    )
    assert proc.returncode == 2 and "not a run directory" in proc.stderr


def test_compromise_is_nearest_to_the_ideal_point():
    campaign = parse_campaign("""
[campaign]
name = "t"
kind = "optimisation"
[variables]
Z_A = { low = 1e7, high = 1e9 }
[[objectives]]
index = "R_I"
[[objectives]]
index = "D_pitch"
""")
    front = pd.DataFrame(
        {"Z_A [kg/(s m^4)]": [1, 2, 3], "R_I [m/s^2]": [0.0, 0.45, 1.0], "D_pitch [J]": [10.0, 4.0, 0.0]}
    )
    chosen = select_designs(front, campaign)
    assert list(chosen.label) == ["compromise", "best R_I", "best D_pitch"]
    assert list(chosen.Z_A) == [2, 1, 3]


def test_verdict_numbers_are_the_runs_tables(nsga2_run):
    run = load_run(nsga2_run)
    data = nsga2_run / "report" / "data"
    changes = pd.read_csv(data / "changes.csv").set_index("index")
    recommended = pd.read_csv(data / "recommended.csv").set_index("quantity")
    selected = pd.read_csv(data / "selected_parameters.csv").set_index("label")
    refs = run.references.set_index("configuration")
    compromise = selected.loc["compromise"]
    ev = run.evaluations
    row = ev[np.isclose(ev.Z_A, compromise.Z_A, rtol=1e-15) & np.isclose(ev.C_a, compromise.C_a, rtol=1e-15)].iloc[0]
    for index in ("R_I", "D_pitch", "D_roll", "gamma_TDF_front", "M_roll_limit"):
        assert changes.loc[index, "compromise"] == pytest.approx(row[index], rel=1e-12)
        acs = refs.loc["acs", index]
        assert changes.loc[index, "acs"] == pytest.approx(acs, rel=1e-12)
        assert changes.loc[index, "change_vs_acs [%]"] == pytest.approx(100 * (row[index] - acs) / acs, rel=1e-9)
    for name in ("C_a", "Z_A", "Z_H", "Z_R"):
        assert recommended.loc[name, "value"] == pytest.approx(compromise[name], rel=1e-12)
    # engineering units: C_a in L/MPa, V_p in litres, P_p in MPa
    assert recommended.loc["C_a", "value_eng"] == pytest.approx(compromise.C_a * 1e9, rel=1e-12)
    assert recommended.loc["V_p", "unit_eng"] == "L" and recommended.loc["P_p", "unit_eng"] == "MPa"
    assert recommended.loc["V_p", "value_eng"] == pytest.approx(1e3 * recommended.loc["V_p", "value"], rel=1e-12)
    modes = pd.read_csv(data / "modes.csv").set_index("mode")
    assert modes.loc["body_bounce", "f_compromise [Hz]"] == pytest.approx(row["f_body_bounce"], rel=1e-12)
    constraints = pd.read_csv(data / "constraints.csv")
    assert list(constraints["index"]) == [c["index"] for c in run.manifest["constraints"]]
    assert (constraints["margin [%]"] >= -1e-9).all()  # the compromise is feasible


def _variable(name, low, high, scale="log"):
    from study.campaign.parse import DesignVariable

    return DesignVariable(name=name, low=low, high=high, scale=scale)


def test_warnings_fire_on_a_degenerate_front():
    # a front that spans 1 % in R_I, with Z_H pinned at its lower bound and an SWS constraint far from binding
    front = pd.DataFrame(
        {
            "Z_H": [1.0e7, 1.0e7 * 1.01, 1.0e7],
            "Z_A": [1e8, 3e8, 9e8],
            "R_I": [0.200, 0.201, 0.202],
            "D_pitch": [6.0, 4.0, 2.0],
            "gamma_SWS_front": [0.03, 0.031, 0.032],
            "M_roll_limit": [4578.0, 4700.0, 4578.5],
        }
    )
    variables = [_variable("Z_H", 1e7, 2e9), _variable("Z_A", 1e7, 2e9)]
    constraints = [
        {"index": "gamma_SWS_front", "side": "upper", "bound": 0.0775},
        {"index": "M_roll_limit", "side": "lower", "bound": 4578.0},
    ]
    evaluations = front.assign(g_gamma_SWS_front_upper=-0.5, g_M_roll_limit_lower=[0.0, -0.1, 0.2])
    compromise = front.iloc[1]
    spans = verdict.front_spans(front, ["R_I", "D_pitch"])
    assert spans.span.iloc[0] == pytest.approx(0.002 / 0.201)
    bounds = verdict.variable_bounds(variables, front, compromise)
    assert list(bounds.pinned) == ["low", ""]
    status = verdict.constraint_status(constraints, front, compromise, evaluations).set_index("index")
    assert status.loc["gamma_SWS_front", "status"] == "never active"
    assert status.loc["M_roll_limit", "active_on_front"] == 2
    assert status.loc["M_roll_limit", "violated_share"] == pytest.approx(1 / 3)
    text = " | ".join(verdict.verdict_warnings(spans, bounds, status.reset_index()))
    assert "spans only 1 % in R_I" in text
    assert "D_pitch" not in text.split("spans only")[1].split("|")[0]  # D_pitch spans 100 %: no warning
    assert "Z_H is pinned at its lower bound" in text
    assert "Z_A" not in text
    assert "gamma_SWS_front <= 0.0775 is never active" in text


def test_no_warnings_on_a_healthy_front():
    front = pd.DataFrame({"Z_A": [1e8, 3e8, 9e8], "R_I": [0.15, 0.2, 0.25], "D_pitch": [6.0, 4.0, 2.0]})
    front["M_roll_limit"] = [4578.0, 5000.0, 6000.0]
    constraints = [{"index": "M_roll_limit", "side": "lower", "bound": 4578.0}]
    compromise = front.iloc[1]
    spans = verdict.front_spans(front, ["R_I", "D_pitch"])
    bounds = verdict.variable_bounds([_variable("Z_A", 1e7, 2e9)], front, compromise)
    status = verdict.constraint_status(constraints, front, compromise, front.assign(g_M_roll_limit_lower=-0.1))
    assert status.status.iloc[0] == "inactive"  # active on one front design, not on the compromise
    assert verdict.verdict_warnings(spans, bounds, status) == []


def test_a_body_mode_that_is_not_one_is_flagged():
    # an overdamped root at 12 Hz carrying the body-pitch label (seen with a locked-out accumulator valve)
    front = pd.DataFrame({"f_body_pitch": [2.2, 12.0, 2.3], "zeta_body_pitch": [0.2, 3.0, 0.25]})
    front["f_body_roll"], front["zeta_body_roll"] = [1.6, 1.7, 1.65], [0.1, 0.2, 0.15]
    (text,) = verdict.mode_warnings(front)
    assert text.startswith("On 1 of 3 front designs the 'body_pitch' mode is at 12-12 Hz") and "D_pitch" in text
    assert verdict.mode_warnings(front.iloc[[0, 2]]) == []


@pytest.mark.parametrize("n_jobs", [1, 2])  # 2: joblib's forked workers draw the pages
def test_one_or_two_drawing_processes_give_the_same_report_and_a_true_progress_line(nsga2_run, n_jobs):
    from study.report.pages import build_report

    report = nsga2_run / "report"
    before = sorted(p.name for p in report.glob("*.png")), pdf_outline(report / "report.pdf")[1]
    lines = []
    paths = build_report(nsga2_run, progress=lines.append, n_jobs=n_jobs)
    assert paths[-1] == report / "report.pdf"
    assert (sorted(p.name for p in report.glob("*.png")), pdf_outline(report / "report.pdf")[1]) == before
    assert len(lines) == 2 and f"{len(before[0])} pages in" in lines[1]
    assert f"drawing {len(before[0])} pages ({n_jobs} process{'es' if n_jobs > 1 else ''})" in lines[0]


def test_a_manoeuvre_panel_that_nothing_excites_says_so_without_axes():
    from study.report import figures

    t = np.linspace(0.0, 2.0, 50)
    rows = []
    for config in ("acs", "compromise"):
        rows.append(
            pd.DataFrame(
                {
                    "manoeuvre": "dlc",
                    "kind": "double_lane_change",
                    "configuration": config,
                    "time_s": t,
                    "pitch_rad": 1e-17 * np.sin(t),  # a symmetric vehicle in a steer: rounding noise
                    "roll_rad": 0.05 * np.sin(3 * t),
                    "tyre_load_min_n": 7000.0 + 500.0 * np.cos(t),
                    "pelvis_vertical_m_s2": 0.3 * np.sin(5 * t),
                    "head_vertical_m_s2": 0.3 * np.sin(5 * t),
                    "lateral_m_s2": 4.0 * np.sin(t),
                }
            )
        )
    fig = figures.manoeuvre_figure(pd.concat(rows, ignore_index=True), "dlc")
    pitch, roll = fig.axes[0], fig.axes[1]
    assert not pitch.axison and not pitch.get_lines()
    assert any("not excited by this manoeuvre" in x.get_text() for x in pitch.texts)
    assert roll.axison and len(roll.get_lines()) == 2 and roll.get_legend() is not None  # the legend moved here
    assert not figures.layout_problems(fig)
