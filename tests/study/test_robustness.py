"""Uncertain operating parameters (``[[uncertain]]``): the physics of each against closed forms, the propagation
against Gauss quadrature of the same model, the statistics, the campaign's validation and the robustness page."""

import math
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from study import CampaignError, parse_campaign
from study.campaign.design import BaseConfig, DesignContext
from study.campaign.robustness import evaluate_over, per_design, summarise
from study.campaign.uncertainty import CHARGE_TEMPERATURE, Uncertain, operating_point, sample
from study.execution.vectorised import evaluate_designs

BASE = BaseConfig(suspension="apr_ihps", start="apr_ihps_original", grid={"n_points": 300})
VARIABLES = ("C_a", "Z_A")
DESIGN = np.array([[1.5e-10, 3.5e8]])


def _column(columns, name):
    return list(columns).index(name)


def test_gas_temperature_scales_the_pressures_and_keeps_the_charged_gas_volume():
    """P V = n R T in a closed circuit of incompressible fluid: P_p and Pbar scale with T / T_charge, the gas
    volumes stay, so the capacity P_p V_p / Pbar^2 scales with T_charge / T; the ACS has no gas."""
    entries = [Uncertain("gas_temperature", "uniform", 233.15, 333.15, unit="K")]
    points = np.array([[253.15], [CHARGE_TEMPERATURE], [313.15]])
    values, errors, columns = evaluate_over(BASE, VARIABLES, DESIGN, entries, points, evaluate=evaluate_designs)
    assert not errors.any()
    capacity = values[:, 0, _column(columns, "C_a")]
    np.testing.assert_allclose(capacity, 1.5e-10 * CHARGE_TEMPERATURE / points[:, 0], rtol=1e-12)
    nominal_accumulator = DesignContext(BASE, VARIABLES).model(DESIGN[0]).prihps.accumulator
    for t in points[:, 0]:
        base = replace(BASE, gas_temperature=float(t))
        accumulator = DesignContext(base, VARIABLES).model(DESIGN[0]).prihps.accumulator
        for name in ("precharge_pressure", "mean_pressure"):
            scaled = getattr(nominal_accumulator, name) * t / CHARGE_TEMPERATURE
            assert math.isclose(getattr(accumulator, name), scaled, rel_tol=1e-12), name
        assert math.isclose(accumulator.precharge_volume, nominal_accumulator.precharge_volume, rel_tol=1e-12)
    nominal, _ = DesignContext(BASE, VARIABLES).evaluate(DESIGN[0])
    np.testing.assert_allclose(values[1, 0], nominal, rtol=1e-12, equal_nan=True)
    acs = values[:, 1, _column(columns, "R_I")]
    np.testing.assert_allclose(acs, acs[1], rtol=1e-12)
    # a cold accumulator is softer in roll: the steady roll is larger
    assert values[0, 0, _column(columns, "phi_static")] > values[2, 0, _column(columns, "phi_static")]


def test_a_payload_moves_the_cg_and_adds_its_pitch_inertia_about_it():
    vehicle = BASE.vehicle_parameters()
    m, x = 120.0, -0.9  # a patient 0.9 m behind the CG
    entries = [Uncertain("payload_mass", "uniform", 0, 200, unit="kg"), Uncertain("payload_position", "uniform", -2, 0)]
    out = operating_point(vehicle, entries, np.array([m, x]))
    total = vehicle.sprung_mass + m
    assert math.isclose(out["sprung_mass"], total, rel_tol=1e-12)
    # moments about the front axle: the new CG is the mass-weighted mean of the body's and the payload's
    a = (vehicle.sprung_mass * vehicle.cg_to_front_axle + m * (vehicle.cg_to_front_axle - x)) / total
    assert math.isclose(out["cg_to_front_axle"], a, rel_tol=1e-12)
    assert math.isclose(out["cg_to_front_axle"] + out["cg_to_rear_axle"], vehicle.wheelbase, rel_tol=1e-12)
    shift = vehicle.cg_to_front_axle - a
    inertia = vehicle.pitch_inertia + vehicle.sprung_mass * shift**2 + m * (x - shift) ** 2
    assert math.isclose(out["pitch_inertia"], inertia, rel_tol=1e-12)
    assert operating_point(vehicle, entries, np.array([0.0, x])) == {}


def test_the_sample_mean_of_r_i_over_a_uniform_tyre_rate_matches_gauss_legendre_quadrature():
    """E[R_I] over k_t ~ U(3.2e5, 4.2e5) N/m: 40 Latin-hypercube points against 6-point Gauss-Legendre
    quadrature of the same evaluations (exact for a polynomial of degree 11; R_I is smooth in k_t)."""
    low, high = 3.2e5, 4.2e5
    entries = [Uncertain("tyre_rate", "uniform", low, high, unit="N/m")]
    values, errors, columns = evaluate_over(
        BASE, VARIABLES, DESIGN, entries, sample(entries, 40, 11), None, evaluate_designs
    )
    assert not errors.any()
    nodes, weights = np.polynomial.legendre.leggauss(6)
    at = low + (nodes + 1.0) * (high - low) / 2.0
    exact, _, _ = evaluate_over(BASE, VARIABLES, DESIGN, entries, at[:, None], None, evaluate_designs)
    r_i = _column(columns, "R_I")
    quadrature = float(weights @ exact[:, 0, r_i]) / 2.0
    assert values[:, 0, r_i].std() > 1e-3 * quadrature  # the tyre rate does move R_I
    np.testing.assert_allclose(values[:, 0, r_i].mean(), quadrature, rtol=5e-4)


def test_the_mean_capacity_over_a_truncated_normal_temperature_matches_quadrature():
    """E[C] = C_a T_charge E[1 / T] over a truncated normal temperature, E[1 / T] by adaptive quadrature of the
    truncated normal's density (pdf / (Phi(b) - Phi(a)) on [low, high])."""
    from scipy.integrate import quad

    mu, sd, low, high = 283.15, 15.0, 253.15, 303.15
    entries = [Uncertain("gas_temperature", "truncnormal", low, high, mu, sd, "K")]
    values, _, columns = evaluate_over(BASE, VARIABLES, DESIGN, entries, sample(entries, 64, 5), None, evaluate_designs)
    a, b = (low - mu) / sd, (high - mu) / sd
    pdf = lambda z: math.exp(-z * z / 2) / math.sqrt(2 * math.pi)  # noqa: E731
    cdf = lambda z: 0.5 * (1 + math.erf(z / math.sqrt(2)))  # noqa: E731
    inverse, _ = quad(lambda t: pdf((t - mu) / sd) / sd / t, low, high, epsabs=0, epsrel=1e-12)
    inverse /= cdf(b) - cdf(a)
    np.testing.assert_allclose(values[:, 0, _column(columns, "C_a")].mean(), 1.5e-10 * CHARGE_TEMPERATURE * inverse,
                               rtol=2e-4)  # fmt: skip


def test_summarise_counts_violations_failures_and_gas_limits():
    y = np.array([[1.0], [2.0], [3.0], [np.nan], [5.0]])
    errors = ["", "", "", "GasFullyCompressed: gone", ""]

    class Bound:
        index, side, value = "y", "upper", 2.5

    (row,) = summarise(y, errors, ["y"], ["y"], [Bound()]).to_dict("records")
    assert row["samples"] == 5 and math.isclose(row["failed"], 0.2)
    assert math.isclose(row["mean"], 11.0 / 4) and math.isclose(row["p_violation"], 0.6)  # 3, 5 and the failure
    assert math.isclose(row["gas_limit"], 0.2)
    np.testing.assert_allclose([row["p05"], row["p95"]], np.quantile([1.0, 2.0, 3.0, 5.0], [0.05, 0.95]))


ROBUST = """
[campaign]
name = "r"
kind = "optimisation"
[base]
suspension = "apr_ihps"
start = "apr_ihps_original"
grid = { n_points = 300 }
[variables]
C_a = { low = 6.5e-11, high = 6.19e-10, scale = "log" }
Z_A = { low = 1e7, high = 2e9, scale = "log" }
[[objectives]]
index = "R_I"
[[objectives]]
index = "D_pitch"
[[constraints]]
index = "phi_static"
upper = "acs"
[[uncertain]]
name = "gas_temperature"
low = 253.15
high = 313.15
[[uncertain]]
name = "payload_mass"
distribution = "truncnormal"
mean = 90.0
sd = 30.0
low = 0.0
high = 150.0
[[uncertain]]
name = "tyre_rate"
distribution = "normal"
mean = 3.7e5
sd = 1.5e4
low = 3.0e5
high = 4.4e5
[robustness]
samples = 16
seed = 3
"""

BAD = [
    ('name = "tyre_rate"', 'name = "tyre_pressure"', ["[uncertain.3.name]", "'tyre_pressure'", "gas_temperature"]),
    ("low = 3.0e5", "low = 3.5e5", ["[uncertain.3.distribution]", "4 sd", "'truncnormal'"]),
    ("mean = 90.0", "mean = 190.0", ["[uncertain.2.mean]", "within [low, high]"]),
    ("sd = 30.0", "sd = -1.0", ["[uncertain.2.sd]", "> 0"]),
    ('distribution = "normal"', 'distribution = "lognormal"', ["[uncertain.3.distribution]", "'truncnormal'"]),
    ("low = 253.15", "low = -20.0", ["[uncertain.1.low]", "absolute temperature"]),
    ("low = 3.0e5", "low = -3.0e5\nsd2 = 1", ["[uncertain.3.sd2]", "not a known key"]),
    ("samples = 16", "samples = 1", ["[robustness.samples]", "[2, 100000]"]),
]


@pytest.mark.parametrize(("old", "new", "fragments"), BAD, ids=[f[0] for *_, f in BAD])
def test_bad_uncertain_input_names_the_key_and_what_is_allowed(old, new, fragments):
    assert old in ROBUST
    with pytest.raises(CampaignError) as info:
        parse_campaign(ROBUST.replace(old, new, 1), "bad.toml")
    for fragment in fragments:
        assert fragment in str(info.value), str(info.value)


def test_the_robustness_page_states_its_sample_and_is_clean():
    from study.report import figures
    from study.report.robustness import robustness_figure, robustness_table

    campaign = parse_campaign(ROBUST, "r.toml")
    assert [u.name for u in campaign.uncertain] == ["gas_temperature", "payload_mass", "tyre_rate"]
    selected = pd.DataFrame({"label": ["compromise", "best R_I"], "C_a": [1.5e-10, 3e-10], "Z_A": [3.5e8, 1e8]})
    constraints = [{"index": "phi_static", "side": "upper", "bound": 0.0816}]
    table = robustness_table(campaign, selected, constraints, evaluate_designs)
    assert set(table.design) == {"compromise", "best R_I", "ACS"} and (table.samples == 16).all()
    assert table.loc[table["index"] == "phi_static", "p_violation"].notna().all()
    units = DesignContext(campaign.base, campaign.variable_names).outputs
    fig = robustness_figure(campaign, table, units)
    text = " ".join(t.get_text() for t in fig.texts)
    assert "16 operating points" in text and "-20 C" in text and "truncnormal (mean 90 kg" in text
    fig.set_dpi(50)
    assert not figures.layout_problems(fig)


def test_the_batched_and_the_per_design_paths_agree_over_the_sample():
    entries = [
        Uncertain("gas_temperature", "uniform", 253.15, 313.15, unit="K"),
        Uncertain("payload_mass", "uniform", 0.0, 200.0, unit="kg"),
        Uncertain("payload_position", "uniform", -1.0, 0.0, unit="m"),
        Uncertain("tyre_rate", "uniform", 3.0e5, 4.4e5, unit="N/m"),
    ]
    points = sample(entries, 4, 2)
    designs = np.array([[1.5e-10, 3.5e8], [6.6e-11, 1e9], [6e-10, 1e7]])
    batched = evaluate_over(BASE, VARIABLES, designs, entries, points, evaluate=evaluate_designs)
    reference = evaluate_over(BASE, VARIABLES, designs, entries, points, evaluate=per_design)
    np.testing.assert_allclose(batched[0], reference[0], rtol=1e-9, equal_nan=True)
    assert (batched[1] == reference[1]).all()


def test_a_scenario_campaigns_objectives_and_nominal_bounds_reach_the_robustness_table():
    """The sample is evaluated at the base: an aggregate objective is shown by the output it aggregates, and a
    constraint by its bound in the scenario that changes nothing (the others' bounds are other conditions')."""
    from study.campaign.scenarios import Scenario
    from study.report.robustness import _base_bounds, _plain_index

    assert _plain_index("max(R_I)") == "R_I"
    assert _plain_index("exposure(R_I over urban_loaded+highway_loaded)") == "R_I"
    assert _plain_index("brake.pitch_peak") == "brake.pitch_peak"
    scenarios = (Scenario("nominal", 1.0), Scenario("cold", 1.0, {"gas_temperature": 253.15}))
    campaign = type("C", (), {"base": replace(BASE, scenarios=scenarios)})
    constraints = [
        {"index": "nominal.phi_static", "side": "upper", "bound": 0.08},
        {"index": "cold.phi_static", "side": "upper", "bound": 0.09},
        {"index": "nominal.dlc.roll_peak", "side": "upper", "bound": 0.1},
    ]
    got = [(b.index, b.value) for b in _base_bounds(campaign, constraints)]
    assert got == [("phi_static", 0.08), ("dlc.roll_peak", 0.1)]
