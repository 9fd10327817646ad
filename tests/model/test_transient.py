"""Transient manoeuvres: the exact linear solver against closed forms, linearity and time invariance, the
nonlinear gas-spring solver against it and against the statics, the ISO 2631-1 time-domain evaluation."""

import numpy as np
import pytest

from model import ParameterError, Vehicle
from model.iso2631 import weighting
from model.manoeuvres import Braking, Bump, DoubleLaneChange, SteadySteer, StepSteer, manoeuvre_from_dict
from model.paper import configuration, optimized_prihps
from model.statics import steady_roll
from model.system import interconnected_model
from model.transient import (
    iso_metrics,
    manoeuvre_loads,
    metric_names,
    modal_step_response,
    simulate_linear,
    simulate_nonlinear,
    transient_metrics,
    weighted_history,
)


@pytest.mark.parametrize("zeta", [0.05, 0.3, 0.9])
def test_mass_spring_step_response_equals_the_closed_form(zeta):
    m, k, f = 20.0, 8e3, 150.0
    wn = np.sqrt(k / m)
    c = 2 * zeta * wn * m
    a = np.array([[0.0, 1.0], [-k / m, -c / m]])
    b = np.array([[0.0], [1.0 / m]])
    h = 1e-3
    t = np.arange(3000) * h
    x = modal_step_response(a, b, np.full((t.size, 1), f), h)[:, 0]
    wd = wn * np.sqrt(1 - zeta**2)
    exact = f / k * (1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t)))
    np.testing.assert_allclose(x, exact, atol=1e-12 * f / k)


def test_linear_solver_is_linear_and_time_invariant():
    model = configuration("apr_ihps_optimized")
    one = simulate_linear(model, Braking(peak_deceleration=2.0))
    two = simulate_linear(model, Braking(peak_deceleration=4.0))
    np.testing.assert_allclose(two.displacement, 2 * one.displacement, atol=1e-15)
    late = simulate_linear(model, Braking(peak_deceleration=2.0, start=0.9))
    shift = round(0.4 / 2e-3)
    np.testing.assert_allclose(late.displacement[shift:], one.displacement[:-shift], atol=1e-12)
    steer = simulate_linear(model, StepSteer(lateral_acceleration=1.0, duration=6.0, time_step=2e-3))
    both_inputs = Braking(peak_deceleration=2.0)
    assert np.abs(steer.displacement[:, 1]).max() < 1e-12  # a symmetric vehicle: steering does not pitch
    assert np.abs(one.displacement[:, 2]).max() < 1e-12 and both_inputs.kind == "braking"


@pytest.mark.parametrize("name", ["acs", "apr_ihps_optimized"])
def test_steady_step_equals_the_static_solution(name):
    model = configuration(name)
    steer = simulate_linear(model, SteadySteer(lateral_acceleration=3.0, duration=30.0))
    static = steady_roll(ride_gas_law_statics(model), 3.0, nonlinear=False).body
    assert steer.displacement[-1, 2] == pytest.approx(static, rel=1e-6)
    brake_manoeuvre = Braking(peak_deceleration=3.0, hold_time=25.0, duration=27.0)
    brake = simulate_linear(model, brake_manoeuvre)
    inputs = brake_manoeuvre.inputs(model.vehicle.wheelbase)
    load, gravity = manoeuvre_loads(model.vehicle, inputs)
    i = np.searchsorted(brake.time, 25.0)  # late in the hold
    static = np.linalg.solve(model.stiffness + gravity, load[i])
    np.testing.assert_allclose(brake.displacement[i], static, rtol=1e-5, atol=1e-9)


def ride_gas_law_statics(model):
    """The same model whose quasi-static handling law is its ride law (transients run the ride law)."""
    if model.prihps is None:
        return model
    acc = model.prihps.accumulator
    return interconnected_model(
        model.vehicle, model.prihps.replace(accumulator=acc.replace(handling_index=acc.ride_index))
    )


@pytest.mark.parametrize("ride_index", [1.0, 1.4, 1.67])
def test_nonlinear_agrees_with_linear_for_small_inputs(ride_index):
    """The nonlinear gas law and the linearisation are one law: they agree as the inputs vanish, at any index
    (a 0.02 g stop once differed by 16 % in pitch at index 1.4)."""
    p = optimized_prihps()
    model = interconnected_model(Vehicle(), p.replace(accumulator=p.accumulator.replace(ride_index=ride_index)))
    for manoeuvre in (
        Braking(peak_deceleration=0.02 * 9.80665, duration=4.0),
        StepSteer(lateral_acceleration=0.05, duration=3.0),
        Bump(height=0.002, duration=2.5),
    ):
        lin = simulate_linear(model, manoeuvre)
        non = simulate_nonlinear(model, manoeuvre)
        scale = np.abs(lin.displacement).max()
        np.testing.assert_allclose(non.displacement, lin.displacement, atol=2e-3 * scale)


def test_nonlinear_steady_roll_equals_the_static_roll_curve():
    model = configuration("apr_ihps_optimized")
    response = simulate_nonlinear(model, SteadySteer(lateral_acceleration=5.0, duration=20.0, time_step=5e-3))
    assert response.displacement[-1, 2] == pytest.approx(steady_roll(ride_gas_law_statics(model), 5.0).body, rel=1e-6)
    linear = simulate_linear(model, SteadySteer(lateral_acceleration=5.0, duration=20.0, time_step=5e-3))
    assert abs(linear.displacement[-1, 2] - response.displacement[-1, 2]) > 1e-4  # the gas law matters here


def test_bump_reaches_the_rear_wheels_after_the_wheelbase_delay():
    bump = Bump(speed_kmh=36.0, time_step=1e-3)
    inputs = bump.inputs(3.1)
    delay = round(3.1 / 10.0 / 1e-3)
    np.testing.assert_allclose(inputs.road[delay:, 2], inputs.road[:-delay, 0], atol=1e-12)
    assert inputs.road.max() == pytest.approx(0.05)
    left = Bump(sides="left").inputs(3.1).road
    assert np.all(left[:, 1] == 0) and left[:, 0].max() > 0


def test_wheel_lift_is_flagged():
    model = configuration("acs")
    assert not simulate_linear(model, Bump(height=0.005)).wheel_lift
    assert simulate_linear(model, Bump(height=0.15, speed_kmh=60.0)).wheel_lift


@pytest.mark.parametrize("name", ["Wk", "Wd", "Wj"])
def test_time_domain_weighting_matches_the_analytic_weighting(name):
    h = 1e-3
    t = np.arange(0, 20, h)
    for f in (0.5, 2.0, 8.0, 20.0):
        y = weighted_history(np.sin(2 * np.pi * f * t), h, name)
        amplitude = np.sqrt(2 * np.mean(y[t.size // 2 :] ** 2))
        assert amplitude == pytest.approx(abs(weighting(name, np.array([f]))[0]), rel=5e-3)


def test_vdv_mtvv_and_rms_of_a_steady_sine():
    h, amplitude, duration = 1e-3, 2.0, 40.0
    t = np.arange(0, duration, h)
    gain = abs(weighting("Wk", np.array([6.31]))[0])
    m = iso_metrics(amplitude * np.sin(2 * np.pi * 6.31 * t), h, "Wk")
    a_w = amplitude * gain
    assert m["rms"] == pytest.approx(a_w / np.sqrt(2), rel=5e-3)
    assert m["rms"] <= m["mtvv"] <= 1.03 * a_w / np.sqrt(2)  # 1 s windows hold 6.31 cycles, plus the filter's start
    assert m["vdv"] == pytest.approx(a_w * (3 * duration / 8) ** 0.25, rel=5e-3)
    assert m["peak"] == pytest.approx(amplitude, rel=1e-6)


def test_metrics_cover_every_declared_name_and_make_sense():
    model = configuration("acs")
    brake = transient_metrics(simulate_linear(model, Braking()))
    assert sorted(brake) == sorted(metric_names(Braking()))
    assert brake["pitch_peak"] >= brake["pitch_steady"] > 0  # braking pitches nose down (theta > 0)
    assert brake["pitch_overshoot"] >= 0 and brake["pitch_settling"] > 0
    assert brake["longitudinal_peak"] == pytest.approx(0.7 * 9.80665, rel=1e-3)
    dlc = transient_metrics(simulate_linear(model, DoubleLaneChange()))
    assert "roll_steady" not in dlc and dlc["lateral_peak"] == pytest.approx(6.0, rel=1e-2)


def test_prihps_reduces_peak_pitch_in_braking():
    acs = transient_metrics(simulate_linear(configuration("acs"), Braking()))
    apr = transient_metrics(simulate_linear(configuration("apr_ihps_optimized"), Braking()))
    assert apr["pitch_peak"] < acs["pitch_peak"]


@pytest.mark.parametrize(
    ("build", "fragment"),
    [
        (lambda: Braking(peak_deceleration=-1.0), "Braking.peak_deceleration = -1 m/s^2"),
        (lambda: Braking(hold_time=10.0), "exceeds duration"),
        (lambda: SteadySteer(lateral_acceleration=30.0), "SteadySteer.lateral_acceleration = 30"),
        (lambda: StepSteer(duration=0.7), "leaves less than 1 s"),
        (lambda: Bump(plateau=1.0, length=0.5), "shorter than length"),
        (lambda: Bump(sides="right"), "Bump.sides = 'right'"),
        (lambda: Bump(speed_kmh=1.0, duration=2.0).inputs(3.1), "after duration"),
        (lambda: DoubleLaneChange(speed_kmh=0.0), "DoubleLaneChange.speed_kmh = 0"),
        (lambda: Braking(time_step=1e-5, duration=600.0), "too many"),
        (lambda: manoeuvre_from_dict({"kind": "drift"}), "kind 'drift' is unknown"),
        (lambda: manoeuvre_from_dict({"kind": "braking", "g": 1}), "Braking has no parameter 'g'"),
    ],
)
def test_invalid_manoeuvre_parameters_are_rejected(build, fragment):
    with pytest.raises(ParameterError) as info:
        build()
    assert fragment in str(info.value)


def test_loads_follow_the_cg_and_roll_arm_heights():
    v = Vehicle()
    inputs = Braking().inputs(v.wheelbase)
    load, gravity = manoeuvre_loads(v, inputs)
    i = np.argmax(inputs.deceleration)
    assert load[i, 1] == pytest.approx(v.sprung_mass * inputs.deceleration[i] * v.cg_height)
    steer = SteadySteer().inputs(v.wheelbase)
    load, _ = manoeuvre_loads(v, steer)
    assert load[-1, 2] == pytest.approx(v.sprung_mass * 5.0 * v.roll_arm)
    assert load[-1, 3] + load[-1, 4] == pytest.approx(0.0, abs=1e-9)  # the links' load transfer is a couple
    assert gravity[2, 2] == pytest.approx(-v.sprung_mass * 9.80665 * v.roll_arm)
