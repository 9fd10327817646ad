"""Reports: every figure renders from a small saved run, the PDF has one page per figure, and the summary
table's numbers are the run's."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from study import load_run, parse_campaign
from study.report_data import select_designs

from .test_engine import run_cli

CAMPAIGNS = Path(__file__).resolve().parents[2] / "campaigns"
PNG = b"\x89PNG\r\n\x1a\n"


def pdf_pages(path: Path) -> int:
    data = path.read_bytes()
    assert data.startswith(b"%PDF")
    return data.count(b"/Type /Page\n") + data.count(b"/Type /Page ") + data.count(b"/Type /Page>>")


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


def check_report(directory: Path, expected_figures: int) -> list[Path]:
    report = directory / "report"
    pngs = sorted(report.glob("*.png"))
    assert len(pngs) == expected_figures
    for png in pngs:
        data = png.read_bytes()
        assert data.startswith(PNG) and len(data) > 10_000, png
    assert pdf_pages(report / "report.pdf") == expected_figures
    return pngs


def test_nsga2_report_has_every_figure(nsga2_run):
    pngs = check_report(nsga2_run, 9)
    stems = [p.stem for p in pngs]
    for part in (
        "summary",
        "radar",
        "pareto",
        "convergence",
        "acceleration-psd",
        "mesd-spectra",
        "mode-energy",
        "hydraulic-forces",
        "roll-moment",
    ):
        assert any(part in s for s in stems), part


def test_grid_report_has_the_contour_maps(grid_run):
    pngs = check_report(grid_run, 8)
    assert any("contours-comfort" in p.stem for p in pngs) and any("contours-sws-tdf" in p.stem for p in pngs)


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
    check_report(nsga2_run, 9)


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
    text = text.replace('upper = "acs"', 'upper = { relative_to = "acs", factor = 1.5 }')  # a feasible compromise
    path = tmp_path / "m.toml"
    path.write_text(text)
    run_cli("run", path, report=True)
    run = load_run(tmp_path / "run")
    assert run.evaluations["stop.pitch_peak"].between(0.005, 0.2).all()
    assert run.evaluations["bump.pelvis_vertical_vdv"].gt(0).all()
    pngs = check_report(tmp_path / "run", 11)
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
kind = "nsga2"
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
