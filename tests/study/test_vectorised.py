"""Population-batched evaluation against the per-design path: the same numbers (to rounding, see RTOL) and the
same failures."""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from model import Accumulator, Vehicle, modal_decomposition
from model.batch import accumulator_stack, field_ok, statics_stack
from model.paper import configuration
from model.statics import steady_roll, suspension_roll_moment
from study.campaign.design import BaseConfig, DesignContext
from study.execution.parallel import evaluate_chunk
from study.execution.vectorised import evaluate_designs, vectorisable

APR_VARIABLES = ("C_a", "Z_A", "Z_H", "Z_R", "P_p", "P_bar", "eta_f", "eta_r", "mu", "k_s_front", "c_s_rear")
ACS_VARIABLES = ("k_s_front", "k_s_rear", "c_s_front", "c_s_rear", "k_arb_front", "k_arb_rear")


# The two paths assemble M, C and K with different formulas (dataclasses against stacked arrays), so their
# matrices differ by rounding (e.g. K[0, 1] 29084.296009129837 against ...129610, an exactly cancelling
# coupling -2.3e-13 against 7.0e-13 N/m). A design's eigenvectors, and with them how its MESD splits between
# close modes, amplify that by their condition number: over 200 random chunks the two paths differ by at most
# 3e-16 to 1e-15 times the condition number (seed 90: D_wheel_pitch 3.5e-11 apart at a condition of 3.3e4;
# seed 378: D_pitch 1.4e-12 at 1e3), and by under 1e-13 in nearly every output. The tolerance is 1e-12, or
# 1e-14 times the design's condition number where that is larger.
RTOL = 1e-12
CONDITION_RTOL = 1e-14


def assert_same(ctx, xs):
    values, errors = evaluate_designs(ctx, xs)
    for i, x in enumerate(xs):
        one, error = ctx.evaluate(x)
        assert errors[i] == error, i
        np.testing.assert_array_equal(np.isnan(values[i]), np.isnan(one), err_msg=str(i))
        rtol = RTOL
        if not error:
            model = ctx.model(x)
            rtol = max(RTOL, CONDITION_RTOL * modal_decomposition(model.state_space()[0], model.mass).condition)
        np.testing.assert_allclose(values[i], one, rtol=rtol, atol=0, equal_nan=True, err_msg=str(i))
    return values, errors


@pytest.fixture(scope="module")
def apr_context():
    return DesignContext(BaseConfig(start="apr_ihps_original"), APR_VARIABLES)


def _apr_designs(rng, n):
    log = lambda lo, hi: 10 ** rng.uniform(np.log10(lo), np.log10(hi), n)  # noqa: E731
    return np.column_stack(
        [
            log(5e-11, 1e-9),  # C_a: the small ones bottom out at 5 m/s^2 (no static equilibrium)
            log(1e6, 2e9),
            log(1e6, 2e9),
            log(1e6, 2e9),
            rng.uniform(0.3e6, 0.8e6, n),  # P_p
            rng.uniform(1.2e6, 2.5e6, n),  # P_bar
            rng.uniform(0.4, 0.8, n),
            rng.uniform(1.3, 2.0, n),
            rng.uniform(1.3, 2.0, n),
            log(6e4, 2e5),
            log(150.0, 5e3),
        ]
    )


def test_apr_designs_match_the_per_design_path(apr_context):
    xs = _apr_designs(np.random.default_rng(3), 60)
    _, errors = assert_same(apr_context, xs)
    assert sum(not e for e in errors) >= 30  # most designs succeed


def test_failures_have_the_per_design_messages(apr_context):
    base = _apr_designs(np.random.default_rng(4), 1)[0]
    bad = np.tile(base, (6, 1))
    bad[0, [0, 4, 5]] = 5e-11, 0.79e6, 1.2e6  # the circuits bottom out before the 2.5 deg roll moment
    bad[1, 5] = 0.2e6  # P_bar below P_p
    bad[2, 6] = 1.0  # eta_f = 1: equal chamber areas
    bad[3, 1] = -1.0  # a negative valve coefficient
    bad[4, 9] = np.nan  # a NaN spring rate
    _, errors = assert_same(apr_context, bad)
    assert all(errors[:5]) and not errors[5]
    assert errors[0].startswith("AccumulatorBottomedOut")
    assert "ParameterError" in errors[1] and "ParameterError" in errors[2] and "ParameterError" in errors[3]


def test_acs_designs_match_the_per_design_path():
    ctx = DesignContext(BaseConfig(suspension="acs"), ACS_VARIABLES)
    rng = np.random.default_rng(5)
    n = 30
    xs = np.column_stack(
        [
            rng.uniform(6e4, 2e5, n),
            rng.uniform(6e4, 2e5, n),
            10 ** rng.uniform(np.log10(150), np.log10(5e3), n),
            10 ** rng.uniform(np.log10(150), np.log10(5e3), n),
            rng.uniform(0.0, 1e5, n),
            rng.uniform(0.0, 1e5, n),
        ]
    )
    xs[0, 0] = -5.0  # a negative spring rate: the per-design message
    _, errors = assert_same(ctx, xs)
    assert errors[0].startswith("ParameterError") and not any(errors[1:])


def test_fixed_values_and_the_sweep_boxes_match():
    base = BaseConfig(start="apr_ihps_optimized", fixed={"Z_A": 3.5e8})
    ctx = DesignContext(base, ("Z_H", "Z_R"))
    zh, zr = np.meshgrid(np.linspace(0.0, 1e9, 5), np.linspace(0.0, 1e9, 5))
    assert_same(ctx, np.column_stack([zh.ravel(), zr.ravel()]))


def test_the_chunk_evaluation_goes_through_the_stack(apr_context):
    xs = _apr_designs(np.random.default_rng(6), 8)
    values, errors = evaluate_chunk(apr_context.base, apr_context.variables, xs)
    batch_values, batch_errors = evaluate_designs(apr_context, xs)
    np.testing.assert_array_equal(values, batch_values)
    assert errors == batch_errors


def test_linear_manoeuvres_are_evaluated_as_a_stack_and_gas_law_ones_design_by_design():
    base = BaseConfig(manoeuvres=({"name": "brake", "kind": "braking"},))
    ctx = DesignContext(base, ("Z_A",))
    assert vectorisable(ctx)  # model.transient_stack
    assert_same(ctx, np.array([[3e8], [1e9]]))
    gas = BaseConfig(manoeuvres=({"name": "brake", "kind": "braking", "solver": "nonlinear"},))
    assert not vectorisable(DesignContext(gas, ("Z_A",)))


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**32 - 1))
@example(378)  # the chunk whose D_pitch is 1.38e-12 apart
@example(90)  # D_wheel_pitch 3.5e-11 apart at a condition number of 3.3e4
def test_random_chunks_match_the_per_design_path(seed):
    ctx = DesignContext(BaseConfig(start="apr_ihps_original"), APR_VARIABLES)
    assert_same(ctx, _apr_designs(np.random.default_rng(seed), 6))


def test_a_near_linear_gas_spring_has_its_equilibrium():
    # C_a = 1e-7 m^3/Pa (the top of the physical range): the gas law is linear to 1e-3 over the roll, Newton
    # converges in two steps. (scipy's hybr, in model.statics.steady_roll, may stop on "not making good
    # progress" here: the gas force's rounding noise, not the physics.)
    from model.batch import interconnected_stack
    from model.statics import body_loads

    model = configuration("apr_ihps_original")
    acc = model.prihps.accumulator.with_capacity(1e-7)
    stack = interconnected_stack(model.vehicle, model.prihps.replace(accumulator=acc), {}, 1)
    statics = statics_stack(model.vehicle, stack, 0.0436, 5.0)
    load, gravity = body_loads(model.vehicle, 0.0, 5.0)
    linear = np.linalg.solve(stack.stiffness[0] + gravity, load)
    assert statics.converged[0]
    assert statics.body[0] == pytest.approx(linear[2], rel=1e-2)


def test_batched_statics_equal_the_per_design_statics():
    from model.batch import interconnected_stack

    model = configuration("apr_ihps_optimized")
    stack = interconnected_stack(model.vehicle, model.prihps, {}, 2)
    statics = statics_stack(model.vehicle, stack, 0.0436, 5.0)
    roll = steady_roll(model, 5.0)
    assert statics.roll_moment_limit[0] == pytest.approx(suspension_roll_moment(model, 0.0436), rel=1e-13)
    assert statics.body[1] == pytest.approx(roll.body, rel=1e-12)
    assert statics.suspension[1] == pytest.approx(roll.suspension, rel=1e-12)
    assert statics.converged.all()


def test_the_stacks_gas_laws_are_the_accumulators():
    acc = Accumulator(precharge_pressure=0.6e6, precharge_volume=5e-4, mean_pressure=1.9e6, ride_index=1.3)
    stack = accumulator_stack(acc, 1)
    drawn = np.array([[-2e-4, 0.0, 1e-5, 1e-4, 1.0]])
    for index in (acc.ride_index, acc.handling_index):
        expected = acc.gas_pressure(drawn[0], index)[None]
        np.testing.assert_array_equal(np.isnan(stack.gas_pressure(drawn, index)), np.isnan(expected))
        np.testing.assert_allclose(stack.gas_pressure(drawn, index), expected, rtol=1e-15)
        np.testing.assert_allclose(
            stack.gas_stiffness(drawn, index), acc.gas_stiffness(drawn[0], index)[None], rtol=1e-15
        )
        assert stack.capacitance(index)[0] == pytest.approx(acc.capacitance(index), rel=1e-15)
    assert stack.capacity[0] == pytest.approx(acc.capacity, rel=1e-15)
    assert stack.with_capacity(np.array([3e-10])).capacity[0] == pytest.approx(
        acc.with_capacity(3e-10).capacity, rel=1e-15
    )


def test_field_checks_follow_the_declared_intervals():
    assert field_ok(Vehicle, "damping_front", np.array([0.0, -1.0, np.inf])).tolist() == [True, False, False]
    assert field_ok(Vehicle, "spring_rate_front", np.array([0.0, 1.0])).tolist() == [False, True]


def test_the_numbers_do_not_depend_on_the_chunking(apr_context):
    # the engine promises the same front bit for bit whatever n_jobs: a design's outputs must not depend on
    # the other designs of its chunk (numpy's complex multiply broke this: it rounds by an element's place)
    xs = _apr_designs(np.random.default_rng(7), 96)
    whole, errors = evaluate_designs(apr_context, xs)
    for parts in (2, 7, 19, 96):
        pieces = [evaluate_designs(apr_context, part) for part in np.array_split(xs, parts)]
        np.testing.assert_array_equal(np.vstack([p[0] for p in pieces]), whole)
        assert [e for p in pieces for e in p[1]] == errors


def test_failures_agree_over_the_whole_accumulator_range():
    """Large, nearly linear accumulators (C_a up to the 1e-7 physical bound): the per-design solver stopped short
    of its step tolerance at an equilibrium found to rounding and called it NoEquilibrium where the batched
    Newton converged, so a design's feasibility depended on its chunk (found in review: 30 of 200 designs)."""
    from study.campaign.parse import load_campaign

    campaign = load_campaign(Path(__file__).resolve().parents[2] / "campaigns" / "quick.toml")
    ctx = DesignContext(campaign.base, campaign.variable_names)
    rng = np.random.default_rng(1)
    log = lambda lo, hi: 10 ** rng.uniform(np.log10(lo), np.log10(hi), 40)  # noqa: E731
    xs = np.column_stack([log(6.5e-11, 1e-7), log(1e7, 2e9), log(1e5, 2e9), log(1e5, 2e9)])
    assert_same(ctx, xs)


def test_a_gas_temperature_is_applied_alike_on_both_paths_and_in_scenarios(apr_context):
    """A cold base and a scenario campaign whose points differ in gas temperature only (one stack a
    temperature): the stacked outputs equal the per-design ones, and the cold point's capacity is the charged
    one times T_charge / T."""
    from dataclasses import replace

    from model.hydraulics import CHARGE_TEMPERATURE
    from study.campaign.scenarios import Scenario

    xs = _apr_designs(np.random.default_rng(8), 12)
    cold = DesignContext(replace(apr_context.base, gas_temperature=253.15), apr_context.variables)
    values, errors = assert_same(cold, xs)
    charged, _ = evaluate_designs(apr_context, xs)
    ok = [i for i, e in enumerate(errors) if not e]
    assert len(ok) >= 4
    c_a = cold.columns.index("C_a")
    np.testing.assert_allclose(values[ok, c_a], charged[ok, c_a] * CHARGE_TEMPERATURE / 253.15, rtol=1e-12)
    scenarios = (Scenario("cold", 1.0, {"gas_temperature": 253.15}), Scenario("hot", 1.0, {"gas_temperature": 313.15}))
    both = DesignContext(
        replace(apr_context.base, scenarios=scenarios, aggregates=(("max", "phi_static", ()),)), apr_context.variables
    )
    values, errors = assert_same(both, xs)
    cold_c_a = both.columns.index("cold.C_a")
    np.testing.assert_allclose(values[ok, cold_c_a], charged[ok, c_a] * CHARGE_TEMPERATURE / 253.15, rtol=1e-12)
    worst = both.columns.index("max(phi_static)")
    np.testing.assert_array_equal(values[ok, worst], values[ok, both.columns.index("cold.phi_static")])
