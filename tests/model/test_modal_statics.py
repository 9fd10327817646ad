"""Modes against Appendix 3, labels, and the static handling against closed forms."""

import numpy as np
import pytest

from model import PRIHPS, Vehicle, modal_decomposition
from model.hydraulics import circuit_volume_vectors
from model.modal import MODE_LABELS
from model.paper import PAPER_VALUES, configuration, optimized_prihps, original_prihps
from model.statics import (
    arb_roll_moment,
    capacity_for_roll_moment,
    prihps_roll_moment,
    steady_roll,
    suspension_roll_moment,
)
from model.system import conventional_model, interconnected_model


def modes_of(model):
    return modal_decomposition(model.state_space()[0], model.mass, interconnected=model.prihps is not None)


APPENDIX3 = {
    p.quantity: p.value for p in PAPER_VALUES if p.source == "Appendix 3" and p.quantity.startswith(("f_", "zeta_"))
}


@pytest.mark.parametrize(("convention", "tolerance"), [("paper_lever", 0.02), ("torsion_bar", 0.065)])
def test_acs_frequencies_match_appendix3(convention, tolerance):
    modal = modes_of(conventional_model(arb_convention=convention))
    for mode in modal.modes:
        assert mode.frequency_hz == pytest.approx(APPENDIX3[f"f_{mode.label}"], rel=tolerance), mode.label


def test_acs_wheel_bounce_mode_matches_exactly():
    mode = modes_of(conventional_model()).mode("wheel_bounce")
    assert mode.frequency_hz == pytest.approx(16.514, abs=6e-4)
    assert mode.damping_ratio == pytest.approx(0.243, abs=6e-4)


def test_acs_roll_mode_shape_matches_appendix3():
    shape = modes_of(conventional_model()).mode("body_roll").shape
    assert np.argmax(np.abs(shape)) == 2  # roll is the largest component, so it is the one scaled to 1
    assert shape[2] == pytest.approx(1.0, abs=1e-12)  # set by the scaling, rounding aside
    assert shape[3] == pytest.approx(0.224 + 0.014j, abs=2e-3)
    assert shape[4] == pytest.approx(-0.224 - 0.014j, abs=2e-3)
    assert abs(shape[5]) == pytest.approx(abs(0.207 + 0.019j), rel=0.03)


@pytest.mark.parametrize("name", ["acs", "apr_ihps_original", "apr_ihps_optimized"])
def test_labels_are_one_to_one_and_dominated_by_their_pattern(name):
    modal = modes_of(configuration(name))
    assert [m.label for m in modal.modes] == list(MODE_LABELS)
    dominant = {"body_bounce": 0, "body_roll": 2, "body_pitch": 1}
    for label, dof in dominant.items():
        shape = modal.mode(label).shape
        assert abs(shape[dof]) == pytest.approx(1.0)
    wheel = modal.mode("wheel_bounce").shape
    assert abs(wheel[3] - wheel[4]) < 0.1 * abs(wheel[3])  # front wheels in phase
    art = modal.mode("articulation").shape
    assert abs(art[3] + art[4]) < 0.1 * abs(art[3])  # front wheels anti-phase


def test_prihps_raises_pitch_and_roll_frequencies():
    acs = modes_of(configuration("acs"))
    apr = modes_of(configuration("apr_ihps_original"))
    assert apr.mode("body_pitch").frequency_hz > 1.2 * acs.mode("body_pitch").frequency_hz
    assert apr.mode("body_roll").frequency_hz > acs.mode("body_roll").frequency_hz
    for label in MODE_LABELS[:3]:
        assert apr.mode(label).damping_ratio > acs.mode(label).damping_ratio  # "decay rate ... increased"


def test_overdamped_modes_are_labelled_and_paired():
    p = PRIHPS(head_valve=5e10, rod_valve=5e10, accumulator_valve=5e10)
    modal = modes_of(interconnected_model(Vehicle(), p))
    assert sorted(m.label for m in modal.modes) == sorted(MODE_LABELS)
    assert np.unique(modal.groups).size == 14
    assert any(m.damping_ratio >= 1.0 for m in modal.modes)


def test_arb_moment_is_the_texts_4578_nm():
    assert arb_roll_moment(Vehicle(), 0.0436) == pytest.approx(4578.0, rel=1e-12)
    assert suspension_roll_moment(configuration("acs")) == pytest.approx(4578.0, rel=1e-12)


def test_prihps_moment_slope_at_zero_is_the_linear_roll_stiffness():
    v, p = Vehicle(), original_prihps()
    phi = np.array([1e-7, -1e-7])
    k_lin = (
        interconnected_model(v, p).stiffness[2, 2]
        - conventional_model(v).stiffness[2, 2]
        + (v.arb_rate_front + v.arb_rate_rear)
    )
    slope = prihps_roll_moment(v, p, phi) / phi
    g = circuit_volume_vectors(v, p)[:, 2]
    np.testing.assert_allclose(slope, np.sum(g**2) / p.accumulator.handling_capacitance, rtol=1e-5)
    # the linear (ride) model is stiffer by the ratio of the gas-law indexes
    acc = p.accumulator
    np.testing.assert_allclose(slope * acc.ride_index / acc.handling_index, k_lin, rtol=1e-5)


def test_prihps_moment_is_odd_and_stiffening():
    v, p = Vehicle(), optimized_prihps()
    phi = np.linspace(0.005, 0.05, 10)
    m = prihps_roll_moment(v, p, phi)
    np.testing.assert_allclose(prihps_roll_moment(v, p, -phi), -m, rtol=1e-12)
    lin = prihps_roll_moment(v, p, phi, linear=True)
    assert np.all(m > lin)  # the gas spring hardens in both directions of roll
    assert np.all(np.diff(m / phi) > 0)


def test_capacity_for_roll_moment_inverts_the_curve():
    v, p = Vehicle(), original_prihps()
    c = capacity_for_roll_moment(v, p, 0.0436, 4578.0)
    moment = prihps_roll_moment(v, p.replace(accumulator=p.accumulator.with_capacity(c)), 0.0436)
    assert moment == pytest.approx(4578.0, rel=1e-6)


def test_steady_roll_linear_case_has_a_closed_form_for_rigid_tyres():
    v = Vehicle(tyre_rate=1e12, unsprung_mass_front=45.0, roll_arm=0.6, cg_height=0.6)
    model = conventional_model(v, arb_convention="torsion_bar")
    k_roll = (
        2 * v.spring_rate_front * v.half_track_front**2
        + 2 * v.spring_rate_rear * v.half_track_rear**2
        + (v.arb_rate_front + v.arb_rate_rear)
    )
    m_s, h = v.sprung_mass, v.roll_arm
    expected = m_s * 5.0 * h / (k_roll - m_s * 9.80665 * h)
    assert steady_roll(model, 5.0).body == pytest.approx(expected, rel=1e-6)


def test_steady_roll_nonlinear_agrees_with_linear_for_small_acceleration():
    model = configuration("apr_ihps_optimized")
    small = 0.01
    assert steady_roll(model, small).body == pytest.approx(steady_roll(model, small, nonlinear=False).body, rel=1e-3)
    assert steady_roll(model, -small).body == pytest.approx(-steady_roll(model, small).body, rel=1e-9)


def test_steady_roll_nonlinear_equals_the_static_moment_curve():
    """With rigid tyres the body roll is the suspension roll: the 7-DOF equilibrium's roll angle must solve the
    1-D balance springs + PR-IHPS moment (gas law) = m a h + m g h phi. The 7-DOF body is also free to heave
    and pitch, which the asymmetric gas stiffening excites slightly (0.1 % here), hence the tolerance."""
    from scipy.optimize import brentq

    v = Vehicle(tyre_rate=1e12)
    p = optimized_prihps()
    springs = 2 * v.spring_rate_front * v.half_track_front**2 + 2 * v.spring_rate_rear * v.half_track_rear**2

    def balance(phi):
        return springs * phi + float(prihps_roll_moment(v, p, phi)) - v.sprung_mass * v.roll_arm * (5.0 + 9.80665 * phi)

    curve = brentq(balance, 1e-4, 0.07, xtol=1e-14)
    assert steady_roll(interconnected_model(v, p), 5.0).body == pytest.approx(curve, rel=3e-3)
    assert steady_roll(interconnected_model(v, p), 5.0, nonlinear=False).body != pytest.approx(curve, rel=3e-3)


def test_bottoming_accumulator_is_reported():
    p = original_prihps()
    tiny = p.replace(accumulator=p.accumulator.with_capacity(1e-12))
    assert np.isnan(prihps_roll_moment(Vehicle(), tiny, 0.05))
    with pytest.raises(ValueError, match="did not converge"):
        steady_roll(interconnected_model(Vehicle(), tiny), 8.0)


def test_body_labels_stay_on_the_body_modes_along_a_capacity_sweep():
    """Regression: an energy-share labelling once gave the body-pitch label to a wheel mode for some C_a."""
    from model import Evaluator, FrequencyGrid

    evaluator = Evaluator(grid=FrequencyGrid(n_points=300))
    pitch_energy = []
    for capacity in np.geomspace(1e-10, 1e-9, 25):
        p = original_prihps()
        model = interconnected_model(Vehicle(), p.replace(accumulator=p.accumulator.with_capacity(capacity)))
        modal = modes_of(model)
        body = [modal.mode(m).frequency_hz for m in MODE_LABELS[:3]]
        wheels = [modal.mode(m).frequency_hz for m in MODE_LABELS[3:]]
        assert max(body) < 5.0 < min(wheels)
        pitch_energy.append(evaluator(model).indexes["D_pitch"])
    assert np.all(np.diff(pitch_energy) < 0)  # a softer accumulator lowers the pitch energy smoothly


def test_an_accumulator_whose_gas_is_compressed_to_nothing_is_a_failure_not_a_huge_moment():
    """A small accumulator holds less gas than a 2.5 deg roll pushes into it: the moment once came out as
    5e299 N m and met the handling requirement."""
    from model import GasFullyCompressed

    p = original_prihps()
    small = p.replace(accumulator=p.accumulator.with_capacity(3e-11))
    g_phi = circuit_volume_vectors(Vehicle(), small)[:, 2]
    acc = small.accumulator
    assert np.max(-g_phi * 0.0436) > acc.mean_gas_volume  # more pushed in than there is gas
    assert np.max(g_phi * 0.0436) < acc.precharge_volume - acc.mean_gas_volume  # and no diaphragm bottoms out
    assert prihps_roll_moment(Vehicle(), small, 0.0436) == np.inf
    with pytest.raises(GasFullyCompressed, match="compressed to nothing"):
        suspension_roll_moment(interconnected_model(Vehicle(), small))
