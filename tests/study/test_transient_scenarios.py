"""Scenarios of transient campaigns: every manoeuvre output per scenario, the ISO 2631-1 VDV exposure
``(sum_i w_i VDV_i^4)^(1/4)`` against hand computations, a scenario's speed driving a bump (and no other
manoeuvre), one simulation per load case and manoeuvre, the bit-for-bit one-scenario case, bad input."""

import numpy as np
import pytest

import study.campaign.design
from study import CampaignError, parse_campaign
from study.campaign.design import DesignContext
from study.campaign.scenarios import aggregate_values
from study.execution.vectorised import evaluate_designs, vectorisable

BASE = """
[campaign]
name = "t"
kind = "optimisation"
[base]
suspension = "apr_ihps"
start = "apr_ihps_original"
grid = {{ n_points = 200 }}
comfort = {{ kind = "stretcher" }}
{base}
[variables]
C_a = {{ low = 1.0e-10, high = 6.19e-10, scale = "log" }}
Z_A = {{ low = 1e7, high = 2e9, scale = "log" }}
{manoeuvres}
{scenarios}
{objectives}
[output]
directory = "OUT"
"""
MANOEUVRES = """
[[manoeuvres]]
name = "brake"
kind = "braking"
[[manoeuvres]]
name = "bump"
kind = "bump"
height = 0.03
[[manoeuvres]]
name = "dlc"
kind = "double_lane_change"
peak_lateral_acceleration = 4.0
"""
LOADED = "vehicle = { sprung_mass = 3840.0, pitch_inertia = 6810.0, cg_to_front_axle = 1.858, cg_to_rear_axle = 1.242 }"
SCENARIOS = f"""
[[scenarios]]
name = "urban"
share = 3.0
road_class = "C"
speed_kmh = 20.0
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
index = "bump.pelvis_vertical_vdv"
over = "scenarios"
aggregate = "exposure"
[[objectives]]
index = "brake.pitch_peak"
over = "scenarios"
aggregate = "max"
[[constraints]]
index = "dlc.roll_peak"
upper = "acs"
over = "scenarios"
aggregate = "all"
[[constraints]]
index = "brake.head_vertical_vdv"
upper = 10.0
over = "scenarios"
aggregate = "exposure"
scenarios = ["urban", "loaded"]
"""
SHARES = {"urban": 3.0, "rough": 1.0, "loaded": 2.0}
DESIGNS = np.array([[1.2e-10, 3e8], [3e-10, 2e7], [6e-10, 1.5e9]])


def campaign(scenarios=SCENARIOS, objectives=OBJECTIVES, base="", manoeuvres=MANOEUVRES):
    text = BASE.format(base=base, manoeuvres=manoeuvres, scenarios=scenarios, objectives=objectives)
    return parse_campaign(text, "t.toml")


@pytest.fixture(scope="module")
def run():
    c = campaign()
    ctx = DesignContext(c.base, c.variable_names)
    values, errors = evaluate_designs(ctx, DESIGNS)
    assert not any(errors)
    return c, ctx, {name: values[:, j] for j, name in enumerate(ctx.columns)}


def test_every_manoeuvre_output_of_every_scenario_is_a_column(run):
    c, ctx, col = run
    assert vectorisable(ctx)  # linear manoeuvres: as a stack (model.transient_stack)
    assert c.objectives == ("exposure(bump.pelvis_vertical_vdv)", "max(brake.pitch_peak)")
    assert [k.index for k in c.constraints] == [
        "urban.dlc.roll_peak",
        "rough.dlc.roll_peak",
        "loaded.dlc.roll_peak",
        "exposure(brake.head_vertical_vdv over urban+loaded)",
    ]
    for s in SHARES:
        assert {f"{s}.bump.airborne_time", f"{s}.brake.pitch_peak", f"{s}.R_I"} <= set(ctx.columns)
    assert ctx.outputs["exposure(bump.pelvis_vertical_vdv)"] == "m/s^1.75"
    assert np.all(col["loaded.bump.pelvis_vertical_vdv"] > 0)


def test_vdv_exposure_is_the_fourth_power_sum_of_the_scenarios(run):
    _, _, col = run
    t = np.array(list(SHARES.values()))
    vdv = np.column_stack([col[f"{s}.bump.pelvis_vertical_vdv"] for s in SHARES])
    hand = (vdv**4 @ (t / t.sum())) ** 0.25
    np.testing.assert_allclose(col["exposure(bump.pelvis_vertical_vdv)"], hand, rtol=1e-14)
    head = np.column_stack([col[f"{s}.brake.head_vertical_vdv"] for s in ("urban", "loaded")])
    hand = ((3.0 * head[:, 0] ** 4 + 2.0 * head[:, 1] ** 4) / 5.0) ** 0.25
    np.testing.assert_allclose(col["exposure(brake.head_vertical_vdv over urban+loaded)"], hand, rtol=1e-14)
    pitch = np.column_stack([col[f"{s}.brake.pitch_peak"] for s in SHARES])
    np.testing.assert_array_equal(col["max(brake.pitch_peak)"], pitch.max(axis=1))
    # a dose is dominated by its worst period: between the largest VDV times w_max^(1/4) and the largest
    assert np.all(col["exposure(bump.pelvis_vertical_vdv)"] <= vdv.max(axis=1))


def test_fourth_power_sum_limits():
    shares = np.array([1.0, 1.0])
    got = aggregate_values(
        "exposure",
        np.array([[0.0, 0.0], [1.0, 0.0], [np.nan, 1.0], [1e100, 1e100]]),
        shares,
        "bump.pelvis_vertical_vdv",
    )
    np.testing.assert_allclose(got[:2], [0.0, 0.5**0.25], rtol=1e-15)
    assert np.isnan(got[2]) and got[3] == pytest.approx(1e100, rel=1e-15)  # no overflow of v^4
    v = np.array([[0.1234567891234], [7.654321e-3]])
    np.testing.assert_array_equal(aggregate_values("exposure", v, np.array([0.37]), "b.lateral_vdv"), v[:, 0])


def test_a_scenario_speed_drives_a_bump_only_and_load_cases_change_every_manoeuvre(run):
    *_, col = run
    # rough keeps the base's manoeuvres (road class only): the base's values, bit for bit
    for name in ("brake.pitch_peak", "bump.pelvis_vertical_vdv", "dlc.roll_peak"):
        np.testing.assert_array_equal(col[f"rough.{name}"], col[name])
    # urban drives at 20 km/h: the bump (no speed of its own; [base]'s 50 km/h) is crossed at 20, the
    # lane change (speed fixed by its peak lateral acceleration) and the stop are the base's
    assert not np.allclose(col["urban.bump.pelvis_vertical_vdv"], col["bump.pelvis_vertical_vdv"], rtol=1e-3)
    np.testing.assert_array_equal(col["urban.dlc.roll_peak"], col["dlc.roll_peak"])
    np.testing.assert_array_equal(col["urban.brake.pitch_peak"], col["brake.pitch_peak"])
    # each equals a plain campaign at that operating point (a bump at 20 km/h; the loaded van at 70 km/h)
    for point, speed, vehicle in (("urban", 20.0, ""), ("loaded", 70.0, LOADED)):
        plain = campaign(
            scenarios="",
            objectives='[[objectives]]\nindex = "R_I"',
            base=f'road_class = "{"C" if point == "urban" else "B"}"\nspeed_kmh = {speed}\n{vehicle}',
            manoeuvres=MANOEUVRES.replace("height = 0.03", f"height = 0.03\nspeed_kmh = {speed}"),
        )
        pctx = DesignContext(plain.base, plain.variable_names)
        expected, _ = evaluate_designs(pctx, DESIGNS)
        got = np.column_stack([col[f"{point}.{k}"] for k in pctx.columns])
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=0.0, err_msg=point)
    assert not np.allclose(col["loaded.brake.pitch_peak"], col["brake.pitch_peak"], rtol=1e-3)


def test_each_load_case_simulates_each_manoeuvre_once(monkeypatch):
    c = campaign()
    ctx = DesignContext(c.base, c.variable_names)
    calls = []
    real = study.campaign.design.simulate

    def counted(model, manoeuvre, comfort, solver):
        calls.append((model.vehicle.sprung_mass, manoeuvre.kind, getattr(manoeuvre, "speed_kmh", None)))
        return real(model, manoeuvre, comfort, solver=solver)

    monkeypatch.setattr(study.campaign.design, "simulate", counted)
    _, error = ctx.evaluate(DESIGNS[0])
    assert error == ""
    # empty: the stop and the lane change once, the bump at 50 km/h (base, rough) and at 20 (urban); loaded:
    # all three once (the bump at 70 km/h)
    assert len(calls) == len(set(calls)) == 7
    calls.clear()
    ctx.reference("acs")
    assert len(calls) == 7


def test_one_scenario_is_the_plain_transient_campaign_bit_for_bit():
    scenario = f'[[scenarios]]\nname = "only"\nshare = 0.4\n{LOADED}\n'
    plain = campaign(scenarios="", objectives='[[objectives]]\nindex = "R_I"', base=LOADED)
    pctx = DesignContext(plain.base, plain.variable_names)
    expected, _ = evaluate_designs(pctx, DESIGNS)
    objectives = '[[objectives]]\nindex = "bump.pelvis_vertical_vdv"\nover = "scenarios"\naggregate = "exposure"\n'
    one = campaign(scenarios=scenario, objectives=objectives)
    ctx = DesignContext(one.base, one.variable_names)
    values, _ = evaluate_designs(ctx, DESIGNS)
    got = values[:, [ctx.columns.index(f"only.{k}") for k in pctx.columns]]
    np.testing.assert_array_equal(got, expected)
    np.testing.assert_array_equal(
        values[:, ctx.columns.index(one.objectives[0])], expected[:, pctx.columns.index("bump.pelvis_vertical_vdv")]
    )


def test_a_bump_without_a_speed_is_crossed_at_the_base_speed():
    given = MANOEUVRES.replace("height = 0.03", "height = 0.03\nspeed_kmh = 40.0")
    one, other = (
        campaign(scenarios="", objectives='[[objectives]]\nindex = "R_I"', base="speed_kmh = 40.0", manoeuvres=m)
        for m in (MANOEUVRES, given)
    )
    a, b = (DesignContext(c.base, c.variable_names) for c in (one, other))
    assert a.manoeuvres == b.manoeuvres and a.manoeuvres[1][2].speed_kmh == 40.0
    np.testing.assert_array_equal(a.evaluate(DESIGNS[0])[0], b.evaluate(DESIGNS[0])[0])
    with pytest.raises(CampaignError, match=r"\[manoeuvres.2\] \(bump\) \(crossed at \[base\] speed_kmh = 150 km/h\)"):
        campaign(scenarios="", objectives='[[objectives]]\nindex = "R_I"', base="speed_kmh = 150.0")


BAD = [
    (
        SCENARIOS,
        OBJECTIVES.replace('index = "bump.pelvis_vertical_vdv"', 'index = "bump.pitch_peak"'),
        ["[objectives.1.aggregate]", "'exposure'", "<manoeuvre>.<channel>_vdv", "'bump.pitch_peak'"],
    ),
    (
        SCENARIOS,
        OBJECTIVES.replace('index = "bump.pelvis_vertical_vdv"', 'index = "bump.pelvis_vertical_rms"'),
        ["[objectives.1.aggregate]", "fourth-power sum"],
    ),
    (
        SCENARIOS.replace("speed_kmh = 70.0", "speed_kmh = 150.0"),
        OBJECTIVES,
        ["[scenarios.3.speed_kmh]", "manoeuvre 'bump' (bump) at 150 km/h", "does not resolve the bump crossing"],
    ),
    (
        SCENARIOS.replace("speed_kmh = 20.0", "speed_kmh = 2.0"),
        OBJECTIVES,
        ["[scenarios.1.speed_kmh]", "manoeuvre 'bump'", "after duration"],
    ),
    (
        SCENARIOS,
        OBJECTIVES.replace(
            'index = "bump.pelvis_vertical_vdv"\nover = "scenarios"\naggregate = "exposure"',
            'index = "loaded.bump.roll_steady"',
        ),
        ["[objectives.1.index]", "scenario 'loaded' has no output 'bump.roll_steady'"],
    ),
]


@pytest.mark.parametrize(("scenarios", "objectives", "fragments"), BAD, ids=[f[0] for *_, f in BAD])
def test_bad_transient_scenarios_are_rejected_with_file_and_key(scenarios, objectives, fragments):
    with pytest.raises(CampaignError) as info:
        campaign(scenarios=scenarios, objectives=objectives)
    message = str(info.value)
    assert message.startswith("t.toml: ")
    for fragment in fragments:
        assert fragment in message, message


def test_the_scenario_page_reads_manoeuvre_outputs_and_lower_bounds_as_higher_is_better(run):
    import pandas as pd

    from study.report.data import scenario_tables

    _, ctx, col = run
    extra = campaign(
        objectives=OBJECTIVES + '[[constraints]]\nindex = "bump.tyre_load_min"\nlower = 0.0\n'
        'over = "scenarios"\naggregate = "all"\n'
    )
    selected = pd.DataFrame([{k: v[0] for k, v in col.items()} | {"label": "compromise"}])
    references = pd.DataFrame([ctx.reference("acs")], index=pd.Index(["acs"], name="configuration"))
    changes, worst = scenario_tables(extra, selected, references, ctx.outputs)
    higher = changes.drop_duplicates("index").set_index("index").higher_is_better
    assert higher["bump.tyre_load_min"] and not higher["bump.pelvis_vertical_vdv"] and higher["M_roll_limit"]
    row = changes[(changes["index"] == "bump.pelvis_vertical_vdv") & (changes.scenario == "loaded")].iloc[0]
    assert row.value == col["loaded.bump.pelvis_vertical_vdv"][0]
    assert row.change == pytest.approx(row.value / references.loc["acs", "loaded.bump.pelvis_vertical_vdv"] - 1)
    vdv = worst[worst.objective == "exposure(bump.pelvis_vertical_vdv)"]
    assert set(vdv.scenario) <= set(SHARES) and len(vdv) == 1
