"""PR-IHPS: the paper's matrices, symmetry and passivity, the closed forms of eqs. 17-23, and the limits of the
transfer-matrix model."""

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from model import PRIHPS, Accumulator, ParameterError, Pipe, Vehicle
from model.hydraulics import (
    added_dynamic_stiffness,
    chamber_volume_vectors,
    circuit_impedance,
    circuit_volume_vectors,
    cylinder_from_areas,
    linearised_matrices,
    paper_cylinders,
)

VEHICLE = Vehicle()
EXACT_ROD = 0.05 * np.sqrt(1 - 0.625)  # eta_f = 0.625 exactly, eta_r = mu = 1.6


def paper_areas(p: PRIHPS):
    s_ft, s_fb = p.front.t_area, p.front.t_area * p.front.area_ratio
    s_rt, s_rb = p.rear.t_area, p.rear.t_area * p.rear.area_ratio
    return s_ft, s_fb, s_rt, s_rb


def printed_dm(v: Vehicle, p: PRIHPS) -> np.ndarray:
    """Eq. 10 as printed, with the B rows' sign reversed (power balance needs D_p = -D_m^T)."""
    a, b, tf, tr = v.cg_to_front_axle, v.cg_to_rear_axle, v.half_track_front, v.half_track_rear
    s_ft, s_fb, s_rt, s_rb = paper_areas(p)
    rows = [
        [-s_ft, a * s_ft, -tf * s_ft, s_ft, 0, 0, 0],
        [-s_fb, a * s_fb, -tf * s_fb, s_fb, 0, 0, 0],
        [-s_ft, a * s_ft, tf * s_ft, 0, s_ft, 0, 0],
        [-s_fb, a * s_fb, tf * s_fb, 0, s_fb, 0, 0],
        [-s_rt, -b * s_rt, -tr * s_rt, 0, 0, s_rt, 0],
        [-s_rb, -b * s_rb, -tr * s_rb, 0, 0, s_rb, 0],
        [-s_rt, -b * s_rt, tr * s_rt, 0, 0, 0, s_rt],
        [-s_rb, -b * s_rb, tr * s_rb, 0, 0, 0, s_rb],
    ]
    dm = np.array(rows)
    dm[1::2] *= -1.0
    return dm


def printed_dp(v: Vehicle, p: PRIHPS) -> np.ndarray:
    """Eq. 2 as printed, with row 6 corrected to ``0 0 0 0 -S_rlT S_rlB 0 0`` (an OCR error)."""
    a, b, tf, tr = v.cg_to_front_axle, v.cg_to_rear_axle, v.half_track_front, v.half_track_rear
    s_ft, s_fb, s_rt, s_rb = paper_areas(p)
    return np.array(
        [
            [s_ft, -s_fb, s_ft, -s_fb, s_rt, -s_rb, s_rt, -s_rb],
            [-a * s_ft, a * s_fb, -a * s_ft, a * s_fb, b * s_rt, -b * s_rb, b * s_rt, -b * s_rb],
            [tf * s_ft, -tf * s_fb, -tf * s_ft, tf * s_fb, tr * s_rt, -tr * s_rb, -tr * s_rt, tr * s_rb],
            [-s_ft, s_fb, 0, 0, 0, 0, 0, 0],
            [0, 0, -s_ft, s_fb, 0, 0, 0, 0],
            [0, 0, 0, 0, -s_rt, s_rb, 0, 0],
            [0, 0, 0, 0, 0, 0, -s_rt, s_rb],
        ]
    )


def test_chamber_kinematics_match_the_corrected_eqs_2_and_10():
    p = PRIHPS()
    d = chamber_volume_vectors(VEHICLE, p)
    dm, dp = printed_dm(VEHICLE, p), printed_dp(VEHICLE, p)
    np.testing.assert_allclose(-d, dm, rtol=1e-12, atol=1e-15)  # D_m: flow out of each chamber
    np.testing.assert_allclose(d.T, dp, rtol=1e-12, atol=1e-15)  # D_p: force per pressure
    np.testing.assert_allclose(dp, -dm.T, rtol=1e-12, atol=1e-15)  # power balance


def test_power_balance_pressure_power_equals_mechanical_power():
    rng = np.random.default_rng(1)
    d = chamber_volume_vectors(VEHICLE, PRIHPS())
    for _ in range(20):
        velocity, pressure = rng.normal(size=7), rng.normal(size=8) * 1e6
        flow_out = -d @ velocity
        force = d.T @ pressure
        assert force @ velocity == pytest.approx(-(pressure @ flow_out), rel=1e-12)


def closed_form_kco(v: Vehicle, eta_f: float, eta_r: float, mu: float) -> np.ndarray:
    """K_co / S_rT^2 from eqs. 17-19 (eq. 17 is K_b)."""
    a, b, tf, tr = v.cg_to_front_axle, v.cg_to_rear_axle, v.half_track_front, v.half_track_rear

    def lam(m, n):
        return a**m * tf**n * mu - (-1) ** (m + n) * b**m * tr**n * eta_r

    def om(m, n):
        return a**m * tf**n * eta_f * mu - (-1) ** (m + n) * b**m * tr**n

    kb = np.array(
        [
            [2 * (lam(0, 0) ** 2 + om(0, 0) ** 2), -2 * (lam(1, 0) * lam(0, 0) + om(1, 0) * om(0, 0)), 0],
            [-2 * (lam(1, 0) * lam(0, 0) + om(1, 0) * om(0, 0)), 2 * (lam(1, 0) ** 2 + om(1, 0) ** 2), 0],
            [0, 0, 2 * (lam(0, 1) ** 2 + om(0, 1) ** 2)],
        ]
    )
    p1 = mu * lam(0, 0) + eta_f * mu * om(0, 0)
    p2 = mu * lam(1, 0) + eta_f * mu * om(1, 0)
    p3 = mu * lam(0, 1) + eta_f * mu * om(0, 1)
    r1 = eta_r * lam(0, 0) + om(0, 0)
    r2 = eta_r * lam(1, 0) + om(1, 0)
    r3 = eta_r * lam(0, 1) + om(0, 1)
    kbw = np.array([[-p1, -p1, r1, r1], [p2, p2, -r2, -r2], [-p3, p3, -r3, r3]])
    c1, c2 = mu**2 * (eta_f**2 + 1), -mu * (eta_r + eta_f)
    kw = np.array([[c1, 0, 0, c2], [0, c1, c2, 0], [0, c2, eta_r**2 + 1, 0], [c2, 0, 0, eta_r**2 + 1]])
    return np.block([[kb, kbw], [kbw.T, kw]])


def closed_form_cb(v: Vehicle, eta_f: float, eta_r: float, mu: float, i: int) -> np.ndarray:
    """The i-th valve damping area matrix of eqs. 21-23 (/ S_rT^2)."""
    a, b, tf, tr = v.cg_to_front_axle, v.cg_to_rear_axle, v.half_track_front, v.half_track_rear
    ef, er = eta_f**i * mu**2, eta_r**i
    cb = np.array(
        [
            [2 * (ef + er), -2 * (a * ef - b * er), 0],
            [-2 * (a * ef - b * er), 2 * (a**2 * ef + b**2 * er), 0],
            [0, 0, 2 * (tf**2 * ef + tr**2 * er)],
        ]
    )
    cbw = np.array([[-ef, -ef, -er, -er], [a * ef, a * ef, -b * er, -b * er], [-tf * ef, tf * ef, -tr * er, tr * er]])
    return np.block([[cb, cbw], [cbw.T, np.diag([ef, ef, er, er])]])


@pytest.mark.parametrize("rod", [0.0306, 0.04, 0.02])
def test_stiffness_and_damping_equal_the_closed_forms_of_eqs_16_to_23(rod):
    front, rear = paper_cylinders(rod_diameter=rod)
    p = PRIHPS(front=front, rear=rear, head_valve=4e8, rod_valve=2e8, accumulator_valve=3e8)
    r = p.area_ratios
    s_rt = p.rear.t_area
    kco = closed_form_kco(VEHICLE, r["eta_f"], r["eta_r"], r["mu"]) * s_rt**2
    _, c_add, k_add = linearised_matrices(VEHICLE, p)
    np.testing.assert_allclose(
        k_add,
        kco / p.accumulator.ride_capacitance,
        rtol=1e-10,
        atol=1e-9 * np.abs(kco).max() / p.accumulator.ride_capacitance,
    )
    c_expected = (
        p.accumulator_valve * kco
        + p.head_valve * closed_form_cb(VEHICLE, r["eta_f"], r["eta_r"], r["mu"], 0) * s_rt**2
        + p.rod_valve * closed_form_cb(VEHICLE, r["eta_f"], r["eta_r"], r["mu"], 2) * s_rt**2
    )
    np.testing.assert_allclose(c_add, c_expected, rtol=1e-10, atol=1e-9 * np.abs(c_expected).max())


def test_zero_bounce_stiffness_when_lambda00_and_omega00_vanish():
    front, rear = paper_cylinders(rod_diameter=EXACT_ROD)
    p = PRIHPS(front=front, rear=rear)
    assert p.area_ratios["eta_f"] == pytest.approx(0.625, rel=1e-12)
    _, _, k = linearised_matrices(VEHICLE, p)
    scale = np.abs(k).max()
    assert abs(k[0, 0]) < 1e-12 * scale  # no bounce stiffness
    assert abs(k[0, 1]) < 1e-12 * scale  # bounce and pitch decoupled
    assert np.linalg.matrix_rank(k, tol=1e-9 * scale) == 2  # reacts only to e_fl - e_rr and e_fr - e_rl
    e = np.array(
        [
            [1.0, -1.78, 0.64, -1, 0, 0, 0],
            [1.0, -1.78, -0.64, 0, -1, 0, 0],
            [1.0, 1.32, 0.64, 0, 0, -1, 0],
            [1.0, 1.32, -0.64, 0, 0, 0, -1],
        ]
    )
    warp = e.T @ np.linalg.lstsq(e @ e.T, np.array([1.0, -1.0, -1.0, 1.0]), rcond=None)[0]
    assert warp @ k @ warp < 1e-12 * scale  # no warp stiffness


def test_same_direction_cylinders_give_bounce_stiffness():
    cyl = cylinder_from_areas(2e-3, 1.2e-3)
    k = linearised_matrices(VEHICLE, PRIHPS(front=cyl, rear=cyl))[2]
    assert k[0, 0] > 1e3


designs = st.builds(
    lambda zh, zr, za, cap, rod_f, rod_r, length: PRIHPS(
        head_valve=zh,
        rod_valve=zr,
        accumulator_valve=za,
        front=paper_cylinders(rod_diameter=rod_f)[0],
        rear=paper_cylinders(rod_diameter=rod_r)[1],
        accumulator=Accumulator().with_capacity(cap),
        pipe=Pipe(length=length),
    ),
    st.floats(0, 2e9),
    st.floats(0, 2e9),
    st.floats(0, 2e9),
    st.floats(5e-11, 2e-9),
    st.floats(0.005, 0.045),
    st.floats(0.005, 0.045),
    st.floats(0, 5),
)


@settings(max_examples=60, deadline=None)
@given(designs)
def test_added_matrices_are_symmetric_and_positive_semidefinite(p):
    for matrix in linearised_matrices(VEHICLE, p):
        scale = max(np.abs(matrix).max(), 1e-300)
        np.testing.assert_allclose(matrix, matrix.T, atol=1e-12 * scale)
        assert np.linalg.eigvalsh(matrix).min() >= -1e-10 * scale


@settings(max_examples=30, deadline=None)
@given(designs, st.floats(0.1, 60.0))
def test_transfer_matrix_model_is_passive(p, f):
    z = added_dynamic_stiffness(np.array([f]), VEHICLE, p)[0]
    dissipation = (z - z.conj().T) / 2j  # omega * C_eff: the hydraulics can only absorb power
    assert np.linalg.eigvalsh(dissipation).min() >= -1e-9 * np.abs(z).max()


def test_transfer_matrix_model_equals_linearised_model_without_pipes():
    p = PRIHPS(head_valve=4.7e8, rod_valve=3.8e8, accumulator_valve=3.5e8)
    f = np.geomspace(0.01, 200.0, 60)
    s = 2j * np.pi * f[:, None, None]
    m, c, k = linearised_matrices(VEHICLE, p)
    np.testing.assert_allclose(
        added_dynamic_stiffness(f, VEHICLE, p), k + s * c + s**2 * m, rtol=1e-10, atol=1e-9 * np.abs(k).max()
    )


@pytest.mark.parametrize("segments", [1, 8])
def test_transfer_matrix_model_tends_to_linearised_model_as_f_goes_to_zero(segments):
    p = PRIHPS(pipe=Pipe(length=3.0, segments=segments))
    m, c, k = linearised_matrices(VEHICLE, p)
    errors = []
    for f in (1.0, 0.1, 0.01, 0.001):
        s = 2j * np.pi * f
        z = added_dynamic_stiffness(np.array([f]), VEHICLE, p)[0]
        errors.append(np.linalg.norm(z - (k + s * c + s * s * m)) / np.linalg.norm(k))
    assert errors[-1] < 1e-4
    assert all(later < earlier / 5 for earlier, later in itertools.pairwise(errors))


def test_transfer_matrix_model_tends_to_linearised_model_as_pipe_length_goes_to_zero():
    f = np.array([2.0, 15.0])
    s = 2j * np.pi * f[:, None, None]
    errors = []
    for length in (1.0, 0.1, 0.01, 0.001):
        p = PRIHPS(pipe=Pipe(length=length))
        m, c, k = linearised_matrices(VEHICLE, p)
        lin = k + s * c + s**2 * m
        errors.append(np.abs(added_dynamic_stiffness(f, VEHICLE, p) - lin).max() / np.abs(lin).max())
    assert errors[-1] < 1e-5
    assert all(later < earlier for earlier, later in itertools.pairwise(errors))


def test_circuit_impedance_is_reciprocal():
    p = PRIHPS(pipe=Pipe(length=2.0, segments=4))
    z = circuit_impedance(2j * np.pi * np.geomspace(0.1, 100, 20), p, 7e8, 3e8)
    np.testing.assert_allclose(z[:, 0, 1], z[:, 1, 0], rtol=1e-12)


def test_pipe_inertance_adds_wheel_mass_of_the_expected_size():
    p = PRIHPS(pipe=Pipe(length=1.0))
    m = linearised_matrices(VEHICLE, p)[0]
    area = np.pi * p.pipe.inner_radius**2
    inertance = p.fluid.density * 1.0 / area
    s_t, s_b = p.front.t_area, p.front.t_area * p.front.area_ratio
    assert m[3, 3] == pytest.approx(inertance * (s_t**2 + s_b**2), rel=1e-12)


def test_circuit_vectors_sum_their_chambers():
    p = PRIHPS()
    d, g = chamber_volume_vectors(VEHICLE, p), circuit_volume_vectors(VEHICLE, p)
    np.testing.assert_allclose(g[0], d[0] + d[7])
    np.testing.assert_allclose(g[3], d[3] + d[4])


def test_left_turn_pressurises_circuits_ii_and_iii():
    """Text: a left turn (body rolls left side up) lowers I and IV and raises II and III."""
    g = circuit_volume_vectors(VEHICLE, PRIHPS())
    drawn = g[:, 2] * 0.02  # positive roll
    pressure_change = -drawn  # drawing fluid lowers the pressure
    assert pressure_change[0] < 0 and pressure_change[3] < 0
    assert pressure_change[1] > 0 and pressure_change[2] > 0


def test_accumulator_capacity_and_its_two_gas_laws():
    acc = Accumulator()
    # C_a is the isothermal capacity P_p V_p / Pbar^2 (the paper's eq. 7 at gamma = 1)
    assert acc.capacity == pytest.approx(0.5e6 * 6.3e-4 / 1.8e6**2, rel=1e-12)
    assert acc.mean_gas_volume == pytest.approx(0.5e6 * 6.3e-4 / 1.8e6, rel=1e-12)
    # the ride model sees eq. 7 with gamma = the ride index (1.4 by default), the handling model gamma = 1
    assert (acc.ride_index, acc.handling_index) == (1.4, 1.0)
    assert acc.ride_capacitance == pytest.approx(0.5e6 * 6.3e-4 / (1.4 * 1.8e6**2), rel=1e-12)
    assert acc.handling_capacitance == pytest.approx(acc.capacity, rel=1e-12)
    assert Accumulator().with_capacity(4e-10).capacity == pytest.approx(4e-10, rel=1e-12)
    # Table 1's design lies inside the paper's design range [3e-10, 6.19e-10]
    assert (
        3e-10 < Accumulator(precharge_pressure=1.12e6, precharge_volume=7.8e-4, mean_pressure=1.5e6).capacity < 6.19e-10
    )


@pytest.mark.parametrize("index", [1.0, 1.4, 1.67])
def test_gas_law_linearises_to_its_capacitance(index):
    acc = Accumulator()
    dv = 1e-9
    slope = -(acc.gas_pressure(dv, index) - acc.gas_pressure(-dv, index)) / (2 * dv)
    assert slope == pytest.approx(1.0 / acc.capacitance(index), rel=1e-7)
    assert acc.gas_stiffness(0.0, index) == pytest.approx(1.0 / acc.capacitance(index), rel=1e-12)


def test_isothermal_gas_law_is_boyles_law_from_the_precharge():
    acc = Accumulator()
    drawn = np.linspace(-1e-4, 0.9 * (acc.precharge_volume - acc.mean_gas_volume), 7)
    np.testing.assert_allclose(
        acc.gas_pressure(drawn, 1.0) * (acc.mean_gas_volume + drawn), acc.precharge_pressure * acc.precharge_volume
    )
    assert np.isnan(acc.gas_pressure(1.01 * (acc.precharge_volume - acc.mean_gas_volume), 1.4))  # bottomed out


def test_corner_forces_add_up_to_the_added_generalised_force():
    from model.hydraulics import corner_forces
    from model.paper import configuration
    from model.response import direct_response
    from model.road import RoadInput
    from model.vehicle import corner_deflection_matrix

    model = configuration("apr_ihps_optimized")
    f = np.geomspace(0.5, 80, 200)
    x = direct_response(model, f, RoadInput().sources(f, model.vehicle.wheelbase).directions)
    forces = corner_forces(f, model.vehicle, model.prihps, x)
    generalised = np.einsum("ci,fcs->fis", corner_deflection_matrix(model.vehicle), forces)
    _, c, k = linearised_matrices(model.vehicle, model.prihps)
    s = 2j * np.pi * f[:, None, None]
    expected = -(np.einsum("ij,fjs->fis", k, x) + s * np.einsum("ij,fjs->fis", c, x))
    np.testing.assert_allclose(generalised, expected, atol=1e-12 * np.abs(expected).max())


@pytest.mark.parametrize("temperature", [213.15, 253.15, 293.15, 313.15, 373.15])
def test_a_closed_circuit_at_another_gas_temperature_follows_the_ideal_gas_at_constant_volume(temperature):
    """P V = n R T at the charged volumes: both pressures scale with T / T_charge, V_p and the mean gas volume
    stay, C_a = P_p V_p / Pbar^2 scales with T_charge / T, and the pressure ratio (how far the gas can give)
    stays."""
    from model.hydraulics import CHARGE_TEMPERATURE

    charged = Accumulator(precharge_pressure=0.5e6, precharge_volume=6.3e-4, mean_pressure=1.8e6)
    hot = charged.at_gas_temperature(temperature)
    ratio = temperature / CHARGE_TEMPERATURE
    assert math.isclose(hot.precharge_pressure, 0.5e6 * ratio, rel_tol=1e-14)
    assert math.isclose(hot.mean_pressure, 1.8e6 * ratio, rel_tol=1e-14)
    assert math.isclose(hot.precharge_volume, 6.3e-4, rel_tol=1e-14)
    assert math.isclose(hot.mean_gas_volume, charged.mean_gas_volume, rel_tol=1e-14)
    assert math.isclose(hot.capacity, charged.capacity / ratio, rel_tol=1e-14)
    assert math.isclose(hot.mean_pressure / hot.precharge_pressure, 3.6, rel_tol=1e-14)
    assert math.isclose(hot.at_gas_temperature(CHARGE_TEMPERATURE, charged_at=temperature).capacity, charged.capacity,
                        rel_tol=1e-14)  # fmt: skip


@pytest.mark.parametrize("temperature", [0.0, -20.0, float("nan")])
def test_a_gas_temperature_must_be_absolute(temperature):
    with pytest.raises(ParameterError, match="absolute temperature"):
        Accumulator().at_gas_temperature(temperature)
