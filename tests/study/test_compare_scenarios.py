"""Comparisons across scenarios: runs that share scenario columns compare them from their results; with
``--scenarios FILE`` each run's selected designs are evaluated at FILE's operating points (the run's design,
FILE's roads, speeds, loads and aggregates), the ACS in the same scenarios, FILE's constraints checked; bad
input exits 2 with the file and key named and nothing written."""

import numpy as np
import pandas as pd
import pytest

from study import parse_campaign
from study.campaign.design import DesignContext
from study.report.compare import load_runs

from .conftest import TINY
from .test_compare import cli
from .test_report import pdf_outline

SCENARIOS = """
[[scenarios]]
name = "urban"
share = 0.4
road_class = "C"
speed_kmh = 30.0
[[scenarios]]
name = "loaded"
share = 0.6
vehicle = { sprung_mass = 3840.0, pitch_inertia = 6810.0, cg_to_front_axle = 1.858, cg_to_rear_axle = 1.242 }
"""
AGGREGATES = """
[[objectives]]
index = "R_I"
over = "scenarios"
aggregate = "exposure"
[[objectives]]
index = "D_pitch"
over = "scenarios"
aggregate = "max"
[[constraints]]
index = "gamma_TDF_front"
upper = "acs"
over = "scenarios"
aggregate = "all"
"""


def _scenario_campaign(seed, out, cache):
    text = TINY.format(population=8, generations=2, out=out, cache=cache).replace("seed = 3", f"seed = {seed}")
    head, _, rest = text.partition("[[objectives]]")
    _, _, tail = rest.partition("[algorithm]")
    return head + SCENARIOS + AGGREGATES + "[algorithm]" + tail


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("compare-scenarios")
    cache = (tmp / "cache").as_posix()
    (tmp / "plain.toml").write_text(TINY.format(population=8, generations=2, out="unused", cache=cache))
    (tmp / "s1.toml").write_text(_scenario_campaign(3, "unused", cache).replace('name = "tiny"', 'name = "s1"'))
    (tmp / "s2.toml").write_text(_scenario_campaign(9, "unused", cache).replace('name = "tiny"', 'name = "s2"'))
    for name in ("plain", "s1", "s2"):
        proc = cli("run", tmp / f"{name}.toml", "--out", tmp / name, "--no-progress", "--no-report")
        assert proc.returncode == 0, proc.stderr
    return tmp


def test_runs_sharing_scenarios_compare_them_from_their_results(runs, tmp_path):
    out = tmp_path / "cmp"
    proc = cli("compare", runs / "s1", runs / "s2", "--out", out)
    assert proc.returncode == 0, proc.stderr
    _, titles, _ = pdf_outline(out / "report.pdf")
    assert titles[-1] == "Across the scenarios"
    changes = pd.read_csv(out / "data" / "scenario_changes.csv").set_index("index")
    assert list(changes.index[:2]) == ["exposure(R_I)", "max(D_pitch)"]
    assert {"urban.R_I", "loaded.R_I", "loaded.phi_static", "urban.gamma_TDF_front"} <= set(changes.index)
    a, b = load_runs([runs / "s1", runs / "s2"])
    for column in ("exposure(R_I)", "loaded.D_roll"):
        ref = a.acs[column]
        assert changes.loc[column, "acs"] == ref
        assert changes.loc[column, "s2"] == b.compromise[column]
        assert changes.loc[column, "s1 vs ACS [%]"] == pytest.approx(100 * (a.compromise[column] / ref - 1), rel=1e-9)
        expected = 100 * (b.compromise[column] / a.compromise[column] - 1)
        assert changes.loc[column, "s2 vs s1 [%]"] == pytest.approx(expected, rel=1e-9)
    # a plain run has no scenario columns: no scenario page without --scenarios
    proc = cli("compare", runs / "s1", runs / "plain", "--out", tmp_path / "mixed")
    assert proc.returncode == 0, proc.stderr
    assert not (tmp_path / "mixed" / "data" / "scenario_changes.csv").exists()


def test_designs_evaluated_in_another_campaigns_scenarios_equal_a_direct_evaluation(runs, tmp_path):
    out = tmp_path / "cmp"
    proc = cli("compare", runs / "plain", runs / "s1", "--out", out, "--scenarios", runs / "s2.toml")
    assert proc.returncode == 0, proc.stderr
    data = out / "data"
    changes = pd.read_csv(data / "scenario_changes.csv").set_index("index")
    designs = pd.read_csv(data / "scenario_designs.csv")
    notes = " ".join(pd.read_csv(data / "scenario_notes.csv").note)
    assert "s2: [base] and 2 scenarios" in notes and "constraint" in notes
    # by hand: the plain run's compromise vector placed in s2's scenarios (the runs share base and variables)
    s2 = parse_campaign((runs / "s2.toml").read_text(), "s2.toml")
    ctx = DesignContext(s2.base, s2.variable_names)
    acs = ctx.reference("acs")
    for run in load_runs([runs / "plain", runs / "s1"]):
        x = run.compromise[list(s2.variable_names)].to_numpy(float)
        values = dict(zip(ctx.columns, ctx.evaluate(x)[0], strict=True))
        for column in ("exposure(R_I)", "max(D_pitch)", "urban.R_I", "loaded.D_roll", "loaded.phi_static"):
            assert changes.loc[column, run.label] == pytest.approx(values[column], rel=1e-12)
            assert changes.loc[column, "acs"] == pytest.approx(acs[column], rel=1e-12)
            change = 100 * (values[column] / acs[column] - 1)
            assert changes.loc[column, f"{run.label} vs ACS [%]"] == pytest.approx(change, rel=1e-9)
        # every selected design (the compromise and the best in each objective), not only the compromise
        mine = designs[designs.run == run.label]
        assert set(mine.design) == {"compromise", *(f"best {o}" for o in run.campaign.objectives)}
        one = mine[(mine.design == "compromise") & (mine["index"] == "urban.R_I")]
        assert float(one.value.iloc[0]) == pytest.approx(values["urban.R_I"], rel=1e-12)
    # the constraint check: each design's gamma_TDF_front in every scenario against the ACS's there
    for label in ("tiny", "s1"):
        ok = all(changes.loc[f"{s}.gamma_TDF_front", label] <= acs[f"{s}.gamma_TDF_front"] for s in ("urban", "loaded"))
        assert (f"{label}'s compromise meets every constraint of s2" in notes) == ok


BAD = [
    ("missing.toml", None, ["--scenarios", "missing.toml", "cannot be read"]),
    ("plain.toml", None, ["--scenarios", "plain.toml", "[scenarios]", "no [[scenarios]]"]),
    ("bad.toml", ("share = 0.4", "shares = 0.4"), ["--scenarios", "bad.toml", "[scenarios.1.share] is required"]),
]


@pytest.mark.parametrize(("name", "edit", "fragments"), BAD, ids=[b[0] for b in BAD])
def test_a_bad_scenario_campaign_is_bad_input_and_nothing_is_written(runs, tmp_path, name, edit, fragments):
    path = runs / name
    if edit is not None:
        path = tmp_path / name
        path.write_text((runs / "s1.toml").read_text().replace(*edit))
    out = tmp_path / "cmp"
    proc = cli("compare", runs / "s1", runs / "plain", "--out", out, "--scenarios", path)
    assert proc.returncode == 2, proc.stderr
    for fragment in fragments:
        assert fragment in proc.stderr, proc.stderr
    assert not out.exists()


def test_a_scenario_comparison_page_shows_aggregates_and_main_indexes(runs, tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from study.report import figures
    from study.report.compare import evaluate_in_scenarios, scenario_tables

    loaded = load_runs([runs / "plain", runs / "s1"])
    across = evaluate_in_scenarios(loaded, runs / "s2.toml")
    tables = scenario_tables(across, [r.label for r in loaded])
    shown = tables["scenario_changes"].iloc[:6]
    fig = figures.scenario_comparison_figure(shown, ["tiny", "s1"], across.notes, 3)
    text = " ".join(t.get_text() for t in fig.texts) + " ".join(t.get_text() for a in fig.axes for t in a.texts)
    assert "Across the scenarios: tiny vs s1" in text and "3 more rows" in text and "s1 vs tiny" in text
    assert np.isfinite(shown["s1 vs tiny [%]"]).all()
