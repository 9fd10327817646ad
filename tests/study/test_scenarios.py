"""Scenario sets: columns, aggregates against hand computations, reuse of one model's decomposition across
road scenarios, load scenarios, the bit-for-bit equality of one scenario with the plain campaign, bad input."""

import subprocess
import sys

import numpy as np
import pytest

from study import CampaignError, parse_campaign
from study.campaign.design import DesignContext
from study.execution.vectorised import evaluate_designs

BASE = """
[campaign]
name = "s"
kind = "optimisation"
[base]
suspension = "apr_ihps"
start = "apr_ihps_original"
grid = {{ n_points = 300 }}
{base}
[variables]
C_a = {{ low = 1.0e-10, high = 6.19e-10, scale = "log" }}
Z_A = {{ low = 1e7, high = 2e9, scale = "log" }}
{scenarios}
{objectives}
[output]
directory = "OUT"
"""
LOADED = "vehicle = { sprung_mass = 3840.0, pitch_inertia = 6810.0, cg_to_front_axle = 1.858, cg_to_rear_axle = 1.242 }"
SCENARIOS = f"""
[[scenarios]]
name = "urban"
share = 3.0
road_class = "C"
speed_kmh = 30.0
[[scenarios]]
name = "rough"
share = 1.0
road_class = "C"
[[scenarios]]
name = "loaded"
share = 2.0
speed_kmh = 70.0
{LOADED}
"""
OBJECTIVES = """
[[objectives]]
index = "R_I"
over = "scenarios"
aggregate = "exposure"
[[objectives]]
index = "M_roll_limit"
sense = "max"
over = "scenarios"
aggregate = "max"
[[objectives]]
index = "D_pitch"
over = "scenarios"
aggregate = "mean"
[[constraints]]
index = "gamma_TDF_front"
upper = "acs"
over = "scenarios"
aggregate = "all"
[[constraints]]
index = "D_roll"
upper = 1e3
lower = 0.0
over = "scenarios"
aggregate = "max"
"""
SHARES = {"urban": 3.0, "rough": 1.0, "loaded": 2.0}


def campaign(scenarios=SCENARIOS, objectives=OBJECTIVES, base=""):
    return parse_campaign(BASE.format(base=base, scenarios=scenarios, objectives=objectives), "s.toml")


DESIGNS = np.array([[1.2e-10, 3e8], [3e-10, 2e7], [6e-10, 1.5e9], [2e-10, 1e8]])


@pytest.fixture(scope="module")
def scenario_run():
    c = campaign()
    ctx = DesignContext(c.base, c.variable_names)
    values, errors = evaluate_designs(ctx, DESIGNS)
    assert not any(errors)
    return c, ctx, values


def test_columns_objectives_and_expanded_constraints(scenario_run):
    c, ctx, _ = scenario_run
    assert c.objectives == ("exposure(R_I)", "min(M_roll_limit)", "mean(D_pitch)")
    assert [k.index for k in c.constraints] == [
        "urban.gamma_TDF_front",
        "rough.gamma_TDF_front",
        "loaded.gamma_TDF_front",
        "max(D_roll)",
        "min(D_roll)",
    ]
    assert c.constraints[3].upper.value == 1e3 and c.constraints[3].lower is None
    assert c.constraints[4].lower.value == 0.0 and c.constraints[4].upper is None
    assert {"R_I", "urban.R_I", "loaded.f_body_pitch", "exposure(R_I)", "max(D_roll)"} <= set(ctx.columns)
    assert ctx.outputs["exposure(R_I)"] == "m/s^2" and ctx.outputs["min(M_roll_limit)"] == "N m"
    assert len(ctx.points) == 4 and ctx.donors == {2: (0, 4.0)}  # class C = 4 x class B's G_d(n0), same speed


def test_aggregates_equal_hand_computations(scenario_run):
    _, ctx, values = scenario_run
    col = {name: values[:, j] for j, name in enumerate(ctx.columns)}
    t = np.array(list(SHARES.values()))

    def per(index):
        return np.column_stack([col[f"{s}.{index}"] for s in SHARES])

    np.testing.assert_allclose(col["exposure(R_I)"], np.sqrt(per("R_I") ** 2 @ t / t.sum()), rtol=1e-14)
    np.testing.assert_allclose(col["mean(D_pitch)"], per("D_pitch") @ t / t.sum(), rtol=1e-14)
    np.testing.assert_array_equal(col["min(M_roll_limit)"], per("M_roll_limit").min(axis=1))
    np.testing.assert_array_equal(col["max(D_roll)"], per("D_roll").max(axis=1))
    # a load case changes the steady roll and the modes; a road does not (nor the moment at the limit angle)
    assert np.all(col["loaded.phi_static"] > col["phi_static"])
    np.testing.assert_array_equal(col["loaded.M_roll_limit"], col["M_roll_limit"])
    np.testing.assert_array_equal(col["urban.f_body_pitch"], col["f_body_pitch"])
    assert np.all(col["loaded.f_body_pitch"] < col["f_body_pitch"])  # heavier body, same springs


def test_an_aggregate_over_some_scenarios():
    objectives = OBJECTIVES + (
        '[[objectives]]\nindex = "R_I"\nover = "scenarios"\naggregate = "exposure"\nscenarios = ["loaded", "urban"]\n'
        '[[constraints]]\nindex = "R_I"\nupper = 2.0\nover = "scenarios"\naggregate = "all"\nscenarios = ["rough"]\n'
    )
    c = campaign(objectives=objectives)
    assert c.objectives[-1] == "exposure(R_I over urban+loaded)" and c.constraints[-1].index == "rough.R_I"
    ctx = DesignContext(c.base, c.variable_names)
    values, _ = evaluate_designs(ctx, DESIGNS[:2])
    col = {name: values[:, j] for j, name in enumerate(ctx.columns)}
    expected = np.sqrt((3.0 * col["urban.R_I"] ** 2 + 2.0 * col["loaded.R_I"] ** 2) / 5.0)
    np.testing.assert_allclose(col["exposure(R_I over urban+loaded)"], expected, rtol=1e-14)
    every = '[[objectives]]\nindex = "R_I"\nover = "scenarios"\naggregate = "exposure"\n'
    every += 'scenarios = ["loaded", "urban", "rough"]'
    everyone = campaign(objectives=every)
    assert everyone.objectives[-1] == "exposure(R_I)"  # naming every scenario is no subset


def test_batched_reuse_equals_separate_evaluations(scenario_run):
    """Each scenario's outputs, from the shared decomposition (and the roughness scaling of 'rough'), equal a
    plain campaign at that operating point evaluated on its own (1e-12), and the per-design path."""
    _, ctx, values = scenario_run
    points = {
        "urban": 'road_class = "C"\nspeed_kmh = 30.0',
        "rough": 'road_class = "C"',
        "loaded": f"speed_kmh = 70.0\n{LOADED}",
    }
    for name, base in points.items():
        plain = campaign(scenarios="", objectives='[[objectives]]\nindex = "R_I"', base=base)
        pctx = DesignContext(plain.base, plain.variable_names)
        expected, _ = evaluate_designs(pctx, DESIGNS)
        got = values[:, [ctx.columns.index(f"{name}.{k}") for k in pctx.columns]]
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=0.0, err_msg=name)
    one_by_one = np.array([ctx.evaluate(x)[0] for x in DESIGNS])
    np.testing.assert_allclose(one_by_one, values, rtol=1e-12, atol=0.0)


def test_one_scenario_is_the_plain_campaign_bit_for_bit():
    scenario = '[[scenarios]]\nname = "only"\nshare = 0.4\nspeed_kmh = 70.0\nroad_class = "C"\n'
    objectives = '[[objectives]]\nindex = "R_I"\nover = "scenarios"\naggregate = "{}"\n'
    point = 'speed_kmh = 70.0\nroad_class = "C"'
    plain = campaign(scenarios="", objectives='[[objectives]]\nindex = "R_I"', base=point)
    pctx = DesignContext(plain.base, plain.variable_names)
    expected, _ = evaluate_designs(pctx, DESIGNS)
    for kind in ("exposure", "mean", "max"):
        one = campaign(scenarios=scenario, objectives=objectives.format(kind))
        ctx = DesignContext(one.base, one.variable_names)
        values, _ = evaluate_designs(ctx, DESIGNS)
        got = values[:, [ctx.columns.index(f"only.{k}") for k in pctx.columns]]
        np.testing.assert_array_equal(got, expected)
        np.testing.assert_array_equal(
            values[:, ctx.columns.index(one.objectives[0])], expected[:, pctx.columns.index("R_I")]
        )
    # without scenarios nothing changes: the same columns and resolved base as before scenarios existed
    assert "scenarios" not in pctx.resolved() and pctx.points == [] and not plain.base.aggregates


def test_scenario_definitions_enter_the_run_key():
    keys = {
        DesignContext(c.base, c.variable_names).key()["base"]
        for c in (
            campaign(),
            campaign(scenarios=SCENARIOS.replace("share = 3.0", "share = 2.5")),
            campaign(scenarios=SCENARIOS.replace('"C"', '"E"')),
        )
    }
    assert len(keys) == 3


def test_scenario_campaign_references_resolve_per_scenario(scenario_run):
    from study.campaign.plan import check_campaign

    c, _, _ = scenario_run
    _, references, bounds = check_campaign(c)
    acs = references["acs"]
    assert [b.value for b in bounds[:3]] == [acs[f"{s}.gamma_TDF_front"] for s in ("urban", "rough", "loaded")]
    assert acs["rough.R_I"] == pytest.approx(2.0 * acs["R_I"], rel=1e-12)  # 4 x the PSD: 2 x the RMS


BAD = [
    (
        SCENARIOS.replace('road_class = "C"', 'road_colour = "C"'),
        OBJECTIVES,
        ["[scenarios.1.road_colour]", "not a known key", "speed_kmh"],
    ),
    (SCENARIOS.replace("share = 3.0", "share = -3.0"), OBJECTIVES, ["[scenarios.1.share]", ">= 0"]),
    (
        SCENARIOS.replace("3.0", "0.0").replace("1.0", "0.0").replace("share = 2.0", "share = 0.0"),
        OBJECTIVES,
        ["[scenarios.share]", "sum to 0"],
    ),
    (SCENARIOS.replace('"rough"', '"urban"'), OBJECTIVES, ["[scenarios.2.name]", "used twice"]),
    (
        SCENARIOS.replace("speed_kmh = 30.0", "speed_kmh = -30.0"),
        OBJECTIVES,
        ["[scenarios.1.speed_kmh]", "RoadInput.speed"],
    ),
    (SCENARIOS.replace("sprung_mass", "mass"), OBJECTIVES, ["[scenarios.3.vehicle]", "no parameter 'mass'"]),
    (
        SCENARIOS,
        OBJECTIVES.replace('index = "R_I"', 'index = "D_bounce"'),
        ["[objectives.1.aggregate]", "'exposure'", "R_I and a_w_"],
    ),
    (
        SCENARIOS.replace('road_class = "C"', 'road_class = "C"\ncomfort = { kind = "stretcher" }'),
        OBJECTIVES.replace('index = "R_I"', 'index = "a_w_pelvis_vertical"'),
        ["[objectives.1.index]", "'a_w_pelvis_vertical'", "scenario 'loaded' cannot produce it"],
    ),
    (
        SCENARIOS,
        OBJECTIVES.replace('index = "R_I"\nover = "scenarios"\naggregate = "exposure"', 'index = "suburb.R_I"'),
        ["[objectives.1.index]", "unknown scenario 'suburb'", "urban, rough, loaded"],
    ),
    (
        SCENARIOS,
        OBJECTIVES.replace('index = "R_I"\nover = "scenarios"\naggregate = "exposure"', 'index = "urban.R_X"'),
        ["[objectives.1.index]", "scenario 'urban' has no output 'R_X'"],
    ),
    ("", OBJECTIVES, ["[objectives.1.over]", "needs [[scenarios]]"]),
    (
        SCENARIOS,
        OBJECTIVES.replace('aggregate = "exposure"', 'aggregate = "exposure"\nscenarios = ["urban", "suburb"]'),
        ["[objectives.1.scenarios]", "unknown scenario 'suburb'"],
    ),
    (
        SCENARIOS.replace("share = 1.0", "share = 0.0"),
        OBJECTIVES.replace('aggregate = "exposure"', 'aggregate = "exposure"\nscenarios = ["rough"]'),
        ["[objectives.1.scenarios]", "sum to 0"],
    ),
    (
        SCENARIOS,
        OBJECTIVES.replace('over = "scenarios"\naggregate = "exposure"', 'scenarios = ["urban"]'),
        ["[objectives.1.scenarios]", "needs over and aggregate"],
    ),
    (
        SCENARIOS,
        OBJECTIVES.replace('aggregate = "exposure"', 'aggregate = "all"'),
        ["[objectives.1.aggregate]", "'all'", "is not allowed"],
    ),
    (
        SCENARIOS,
        OBJECTIVES.replace('aggregate = "exposure"', 'aggregate = "median"'),
        ["[objectives.1.aggregate]", "'median'"],
    ),
    (
        SCENARIOS,
        OBJECTIVES.replace('over = "scenarios"\naggregate = "exposure"', 'aggregate = "exposure"'),
        ["[objectives.1.over]", "is required"],
    ),
    (
        SCENARIOS.replace("share = 3.0", "share = 3.0\ngas_temperature = 500.0"),
        OBJECTIVES,
        ["[scenarios.1.gas_temperature]", "500.0 K", "[213.15, 373.15]"],
    ),
]


@pytest.mark.parametrize(("scenarios", "objectives", "fragments"), BAD, ids=[f[0] for *_, f in BAD])
def test_bad_scenarios_are_rejected_with_file_and_key(scenarios, objectives, fragments):
    with pytest.raises(CampaignError) as info:
        campaign(scenarios=scenarios, objectives=objectives)
    message = str(info.value)
    assert message.startswith("s.toml: ")
    for fragment in fragments:
        assert fragment in message, message


def test_cli_exits_2_and_writes_nothing_on_a_bad_scenario(tmp_path):
    out = tmp_path / "out"
    bad = tmp_path / "bad.toml"
    bad.write_text(BASE.format(base="", scenarios=BAD[3][0], objectives=OBJECTIVES).replace("OUT", out.as_posix()))
    run = subprocess.run([sys.executable, "-m", "study", "run", str(bad)], capture_output=True, text=True, check=False)
    assert run.returncode == 2 and "[scenarios.2.name]" in run.stderr and str(bad) in run.stderr
    assert run.stderr.count("\n") == 1 and not out.exists()


@pytest.mark.slow
def test_scenario_run_reports_resumes_and_is_deterministic(tmp_path):
    """A small scenario campaign runs end to end: the results carry every scenario's columns and the
    aggregates, the report has the scenario page (its changes the run's own numbers), a second invocation
    replays the run from its store, and a fresh run with the same seed gives the same front bit for bit."""
    import pandas as pd

    from study import load_run

    from .test_engine import manifest, run_cli
    from .test_report import check_report

    text = BASE.format(base="", scenarios=SCENARIOS, objectives=OBJECTIVES).replace(
        "[output]", "[algorithm]\npopulation = 8\ngenerations = 2\nseed = 5\n[execution]\nn_jobs = 2\n[output]"
    )
    path = tmp_path / "s.toml"
    path.write_text(text.replace('"OUT"', f'"{(tmp_path / "a").as_posix()}"\ncache = false'))
    run_cli("run", path, report=True)
    run = load_run(tmp_path / "a")
    assert {"urban.R_I", "exposure(R_I)", "min(M_roll_limit)"} <= set(run.evaluations.columns)
    assert {"urban.R_I [m/s^2]", "exposure(R_I) [m/s^2]"} <= set(run.pareto.columns)
    check_report(tmp_path / "a", ["verdict", "scenarios", "indexes"])
    data = tmp_path / "a" / "report" / "data"
    changes, selected = pd.read_csv(data / "scenario_changes.csv"), pd.read_csv(data / "selected.csv")
    refs = run.references.set_index("configuration")
    row = changes[(changes.design == "compromise") & (changes.scenario == "loaded") & (changes["index"] == "D_pitch")]
    compromise = selected[selected.label == "compromise"].iloc[0]
    expected = compromise["loaded.D_pitch"] / refs.loc["acs", "loaded.D_pitch"] - 1.0
    assert float(row.change.iloc[0]) == pytest.approx(expected, rel=1e-12)
    again = run_cli("run", path)
    assert again.returncode == 0 and manifest(tmp_path / "a")["evaluations_computed"] == 0
    run_cli("run", path, "--out", tmp_path / "b", "--n-jobs", "1")
    pd.testing.assert_frame_equal(load_run(tmp_path / "b").pareto, run.pareto)
