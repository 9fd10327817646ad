"""Comparisons across runs: runs of different suspensions, variables and objectives compare on their shared
indexes (and say so), chi is normalised over the union of the runs' feasible designs, a batch writes the
comparison, and a directory without a finished run is bad input (exit 2, nothing written)."""

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from study.report.compare import load_runs, shared_indexes

from .conftest import TINY
from .test_report import A4_POINTS, pdf_outline

ACS_TINY = """
[campaign]
name = "acs-tiny"
kind = "optimisation"

[base]
suspension = "acs"
start = "acs"
grid = { n_points = 300 }

[variables]
k_s_front = { low = 6e4, high = 2e5, scale = "log" }
c_s_front = { low = 1e3, high = 8e3, scale = "log" }
k_arb_front = { low = 3e4, high = 1.5e5 }

[[objectives]]
index = "R_I"
[[objectives]]
index = "D_roll"

[algorithm]
population = 8
generations = 2
seed = 4

[execution]
n_jobs = 1

[output]
directory = "unused"
cache = false
"""


def cli(*args):
    return subprocess.run([sys.executable, "-m", "study", *map(str, args)], capture_output=True, text=True, check=False)


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    """A batch of a PR-IHPS and an ACS study, run in this process; the runs' own reports are skipped (they
    are tested in test_report), the batch's comparison is not."""
    import study.report.pages
    from study.cli import main

    tmp = tmp_path_factory.mktemp("compare")
    (tmp / "a.toml").write_text(TINY.format(population=8, generations=2, out="unused", cache=(tmp / "c").as_posix()))
    (tmp / "b.toml").write_text(ACS_TINY)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(study.report.pages, "build_report", lambda directory, **kwargs: [])
        assert (
            main(["batch", str(tmp / "a.toml"), str(tmp / "b.toml"), "--out", str(tmp / "runs"), "--no-progress"]) == 0
        )
    assert not (tmp / "runs" / "tiny" / "report").exists()
    return tmp / "runs"


def test_batch_writes_the_comparison(batch):
    compare = batch / "compare"
    pages, titles, sizes = pdf_outline(compare / "report.pdf")
    assert titles == ["Verdict", "Comparison", "Fronts overlaid", "Radar of the compromises"]
    assert pages == len(list(compare.glob("*.png"))) == 4 and sizes == {A4_POINTS}
    names = ("changes", "best", "fronts", "radar", "radar_range", "runs", "differences")
    for name in (*names, "verdict_pairs", "verdict_wins", "verdict_caveats"):
        assert (compare / "data" / f"{name}.csv").exists(), name


def test_runs_that_differ_compare_on_shared_indexes_and_say_so(batch, tmp_path):
    proc = cli("compare", batch / "tiny", batch / "acs-tiny", "--out", tmp_path / "cmp")
    assert proc.returncode == 0, proc.stderr
    data = tmp_path / "cmp" / "data"
    notes = " ".join(pd.read_csv(data / "differences.csv").note)
    assert "differ in their variables" in notes and "differ in their objectives" in notes
    assert "differ in their suspension" in notes
    runs = load_runs([batch / "tiny", batch / "acs-tiny"])
    shared = shared_indexes(runs)
    assert list(pd.read_csv(data / "shared.csv")["index"]) == shared
    assert "R_I" in shared and "D_pitch" in shared and "M_roll_limit" in shared
    # the fronts are drawn in the union of the objectives, each divided by its run's ACS value
    fronts = pd.read_csv(data / "fronts.csv")
    assert {"R_I / ACS", "D_pitch / ACS", "D_roll / ACS"} <= set(fronts.columns)
    acs = runs[0].acs
    tiny = fronts[fronts.run == "tiny"]
    np.testing.assert_allclose(tiny["D_roll / ACS"], tiny["D_roll"] / acs["D_roll"], rtol=1e-12)
    # changes: each run's compromise against the ACS
    changes = pd.read_csv(data / "changes.csv").set_index("index")
    for run in runs:
        value = run.compromise["R_I"]
        assert changes.loc["R_I", run.label] == pytest.approx(value, rel=1e-12)
        assert changes.loc["R_I", f"{run.label} vs ACS [%]"] == pytest.approx(100 * (value / acs["R_I"] - 1), rel=1e-9)


def test_radar_chi_is_normalised_over_the_union_of_the_runs(batch, tmp_path):
    proc = cli("compare", batch / "tiny", batch / "acs-tiny", "--out", tmp_path / "cmp")
    assert proc.returncode == 0, proc.stderr
    ranges = pd.read_csv(tmp_path / "cmp" / "data" / "radar_range.csv").set_index("index")
    runs = load_runs([batch / "tiny", batch / "acs-tiny"])
    for index in ("R_I", "D_pitch", "D_roll", "gamma_TDF_front"):
        values = np.concatenate([r.feasible[index].to_numpy(float) for r in runs] + [[runs[0].acs[index]]])
        assert ranges.loc[index, "min"] == pytest.approx(values.min(), rel=1e-12)
        assert ranges.loc[index, "max"] == pytest.approx(values.max(), rel=1e-12)
        # neither run alone spans the common range (otherwise the test could not tell the union apart)
    alone = runs[0].feasible["D_roll"]
    assert (alone.min(), alone.max()) != (ranges.loc["D_roll", "min"], ranges.loc["D_roll", "max"])


def test_a_directory_without_a_finished_run_is_bad_input(batch, tmp_path):
    out = tmp_path / "cmp"
    proc = cli("compare", batch / "tiny", tmp_path, "--out", out)
    assert proc.returncode == 2 and "not a run directory" in proc.stderr
    assert not out.exists()
    running = tmp_path / "running"
    running.mkdir()
    for name in ("manifest.json", "evaluations.csv", "pareto.csv", "history.csv", "references.csv", "campaign.toml"):
        (running / name).write_bytes((batch / "tiny" / name).read_bytes())
    manifest = json.loads((running / "manifest.json").read_text())
    (running / "manifest.json").write_text(json.dumps(manifest | {"status": "running"}))
    proc = cli("compare", running, "--out", out)
    assert proc.returncode == 2 and "has not finished" in proc.stderr
    assert not out.exists()
