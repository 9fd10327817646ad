"""The evaluator core against closed forms and Lyapunov variances; modal superposition; grid convergence."""

import numpy as np
import pytest
import scipy.linalg as sl
from hypothesis import given, settings
from hypothesis import strategies as st

from model import PRIHPS, Accumulator, Evaluator, FrequencyGrid, RoadInput, Vehicle, modal_decomposition
from model.modal import MODE_LABELS
from model.paper import configuration
from model.response import direct_response, frequency_response, output_variances
from model.system import interconnected_model

# quarter car (closed forms from the Lyapunov equation, e.g. sigma^2(z_s - z_u) = W (m_s + m_u) / (2 c), and an
# independent symbolic Lyapunov solution)
MS, MU, KS, C, KT = 400.0, 40.0, 2.0e4, 1.5e3, 2.0e5
GD, N0, V = 64e-6, 0.1, 50 / 3.6
W = 2 * np.pi**2 * GD * N0**2 * V  # road-velocity white-noise intensity


def quarter_car_closed_forms():
    sws = W * (MS + MU) / (2 * C)
    acc = W / (2 * MS**2) * (KT * C + KS**2 * (MS + MU) / C)
    tyre = (
        W
        * (C**2 * KT * (MS + MU) ** 2 + KS**2 * (MS + MU) ** 3 - 2 * KS * KT * MS * MU * (MS + MU) + KT**2 * MS**2 * MU)
        / (2 * C * MS**2)
    )
    return sws, tyre, acc


def test_quarter_car_rms_equals_closed_forms():
    m, c, k = np.diag([MS, MU]), np.array([[C, -C], [-C, C]]), np.array([[KS, -KS], [-KS, KS + KT]])
    b_road = np.array([[0.0], [KT]])
    a = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(m, k), -np.linalg.solve(m, c)]])
    b = np.vstack([np.zeros((2, 1)), np.linalg.solve(m, b_road)])
    out_c = np.vstack([[1.0, -1.0, 0, 0], KT * np.array([0, 1.0, 0, 0]), a[2]])
    out_d = np.array([[0.0], [-KT], [b[2, 0]]])
    f = np.geomspace(1e-3, 1e4, 40000)
    road = RoadInput(roughness=GD, speed=V).temporal_psd(f)[:, None]
    variances = output_variances(a, b, out_c, out_d, f, road)
    for got, expected in zip(variances, quarter_car_closed_forms(), strict=True):
        assert got == pytest.approx(expected, rel=2e-3)


def _lyapunov_variances(model, road):
    """Stationary variances with a first-order-filtered road (cutoff) at four independent wheels."""
    a, b = model.state_space()
    alpha = 2 * np.pi * road.cutoff_wavenumber * road.speed
    n = a.shape[0]
    big = np.block([[a, b], [np.zeros((4, n)), -alpha * np.eye(4)]])
    noise = np.zeros((n + 4, 4))
    noise[n:] = np.eye(4)
    w = 2 * np.pi**2 * road.roughness * road.reference_wavenumber**2 * road.speed
    cov = sl.solve_continuous_lyapunov(big, -w * noise @ noise.T)
    vehicle = model.vehicle
    rows = {}
    e = np.array(
        [
            [1.0, -vehicle.cg_to_front_axle, vehicle.half_track_front, -1, 0, 0, 0],
            [1.0, vehicle.cg_to_rear_axle, vehicle.half_track_rear, 0, 0, -1, 0],
        ]
    )
    sel = np.zeros((2, n + 4))
    sel[:, :7] = e
    rows["sigma_SWS"] = sel
    tyre = np.zeros((2, n + 4))
    tyre[0, 3], tyre[0, n] = 1.0, -1.0
    tyre[1, 5], tyre[1, n + 2] = 1.0, -1.0
    rows["tyre"] = tyre
    ang = np.zeros((2, n + 4))
    ang[0, 1] = ang[1, 2] = 1.0
    rows["angles"] = ang
    return {key: np.sqrt(np.diag(r @ cov @ r.T)) for key, r in rows.items()}


@pytest.mark.parametrize("name", ["acs", "apr_ihps_original"])
def test_seven_dof_rms_equal_lyapunov_variances(name):
    model = configuration(name)
    road = RoadInput(coherence="independent_wheels", cutoff_wavenumber=0.01)
    ev = Evaluator(road=road, grid=FrequencyGrid(f_min=1e-5, f_max=2e3, n_points=30000))
    idx = ev(model).indexes
    ref = _lyapunov_variances(model, road)
    assert idx["sigma_SWS_front"] == pytest.approx(ref["sigma_SWS"][0], rel=2e-3)
    assert idx["sigma_SWS_rear"] == pytest.approx(ref["sigma_SWS"][1], rel=2e-3)
    assert idx["sigma_TDF_front"] == pytest.approx(model.vehicle.tyre_rate * ref["tyre"][0], rel=2e-3)
    assert idx["sigma_TDF_rear"] == pytest.approx(model.vehicle.tyre_rate * ref["tyre"][1], rel=2e-3)
    assert idx["sigma_PAD"] == pytest.approx(ref["angles"][0], rel=2e-3)
    assert idx["sigma_RAD"] == pytest.approx(ref["angles"][1], rel=2e-3)


@pytest.mark.parametrize("name", ["acs", "apr_ihps_optimized"])
def test_modal_contributions_sum_to_the_direct_solution(name):
    model = configuration(name)
    f = np.geomspace(0.3, 100, 400)
    sources = RoadInput(coherence="isotropic").sources(f, model.vehicle.wheelbase)
    resp = frequency_response(model, f, sources)
    direct = direct_response(model, f, sources.directions)
    np.testing.assert_allclose(
        resp.modal_displacement.sum(axis=1), direct, rtol=1e-8, atol=1e-10 * np.abs(direct).max()
    )
    np.testing.assert_allclose(resp.displacement, direct, rtol=1e-8, atol=1e-10 * np.abs(direct).max())
    # a mode's contribution peaks near its own natural frequency
    modal = resp.modal
    for m, label in enumerate(MODE_LABELS[:3]):
        share = np.linalg.norm(resp.modal_displacement[:, m], axis=(1, 2))
        assert f[np.argmax(share)] == pytest.approx(modal.mode(label).frequency_hz, rel=0.35)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["acs", "apr_ihps_original", "apr_ihps_optimized"])
def test_every_index_converges_in_the_grid(name):
    model = configuration(name)
    coarse, default, fine = (Evaluator(grid=FrequencyGrid(n_points=n))(model).indexes for n in (300, 1200, 9600))
    for key, value in fine.items():
        if key.startswith(("f_", "zeta_")):
            continue
        assert default[key] == pytest.approx(value, rel=2e-4), key
        assert abs(default[key] - value) <= abs(coarse[key] - value) + 1e-15 * abs(value), key


def test_direct_fallback_gives_the_same_indexes(monkeypatch):
    model = configuration("apr_ihps_optimized")
    modal_result = Evaluator()(model)
    import model.modal as modal_module

    monkeypatch.setattr(modal_module, "ILL_CONDITIONED", 0.0)
    direct = Evaluator()(model)
    assert modal_result.solver == "modal" and direct.solver == "direct"
    for key, value in modal_result.indexes.items():
        if key.startswith("D_") and key != "D_total":  # the total is the state's, defined either way
            assert np.isnan(direct.indexes[key]), key
        else:
            assert direct.indexes[key] == pytest.approx(value, rel=1e-8), key


def test_coherent_tracks_excite_no_roll():
    idx = Evaluator(road=RoadInput(coherence="coherent"))(configuration("acs")).indexes
    assert idx["sigma_RAD"] < 1e-12
    assert idx["D_roll"] < 1e-12 and idx["D_articulation"] < 1e-12 and idx["D_wheel_roll"] < 1e-12


def test_isotropic_coherence_lies_between_the_limits():
    model = configuration("acs")
    rad = {
        c: Evaluator(road=RoadInput(coherence=c))(model).indexes["sigma_RAD"]
        for c in ("independent", "isotropic", "coherent")
    }
    assert rad["coherent"] < rad["isotropic"] < rad["independent"]
    assert RoadInput(coherence="isotropic").track_coherence(np.array([1e-6]))[0] == pytest.approx(1.0, abs=1e-6)


def test_indexes_scale_with_road_roughness():
    model = configuration("acs")
    b, d = (Evaluator(road=RoadInput.iso_class(c))(model).indexes for c in ("B", "D"))
    assert d["R_I"] == pytest.approx(4 * b["R_I"], rel=1e-12)  # RMS ~ sqrt(G_d): 1024/64 = 16
    assert d["D_pitch"] == pytest.approx(16 * b["D_pitch"], rel=1e-12)


def test_left_and_right_corners_respond_alike():
    model = configuration("apr_ihps_optimized")
    f = np.geomspace(0.5, 80, 200)
    sources = RoadInput().sources(f, model.vehicle.wheelbase)
    x = direct_response(model, f, sources.directions)
    psd = np.einsum("fds,fs->fd", np.abs(x) ** 2, sources.psd)
    np.testing.assert_allclose(psd[:, 3], psd[:, 4], rtol=1e-10)
    np.testing.assert_allclose(psd[:, 5], psd[:, 6], rtol=1e-10)


def test_stretcher_comfort_point_at_the_cg_equals_the_cg_reading():
    from model import ComfortPoint

    model = configuration("acs")
    cg = Evaluator()(model).indexes["R_I"]
    point = ComfortPoint(kind="stretcher", pelvis_x=0.0, head_x=0.0, lateral_y=0.0)
    idx = Evaluator(comfort=point)(model).indexes
    assert idx["a_w_pelvis_vertical"] == pytest.approx(cg, rel=1e-12)
    assert idx["R_I"] > cg  # the head channel (Wj) adds
    shifted = Evaluator(comfort=ComfortPoint(kind="stretcher", height=0.5))(model).indexes
    assert shifted["a_w_pelvis_longitudinal"] > 0 and shifted["a_w_pelvis_lateral"] > 0


design_strategy = st.builds(
    lambda zh, zr, za, cap: PRIHPS(
        head_valve=zh, rod_valve=zr, accumulator_valve=za, accumulator=Accumulator().with_capacity(cap)
    ),
    st.floats(1e6, 3e9),
    st.floats(1e6, 3e9),
    st.floats(1e6, 3e9),
    st.floats(5e-11, 3e-9),
)


@settings(max_examples=40, deadline=None)
@given(design_strategy)
def test_random_valid_designs_are_stable_with_finite_non_negative_indexes(prihps):
    model = interconnected_model(Vehicle(), prihps)
    a, _ = model.state_space()
    assert np.linalg.eigvals(a).real.max() < 0
    result = Evaluator()(model)
    for key, value in result.indexes.items():
        if key.startswith("D_") and result.solver == "direct":
            continue
        assert np.isfinite(value), key
        if not key.startswith("f_"):
            assert value >= -1e-12 * max(1.0, abs(value)), key
    assert sorted(m.label for m in result.modes) == sorted(MODE_LABELS)


def test_modal_decomposition_rejects_unstable_systems():
    a = np.eye(14)
    with pytest.raises(ValueError, match="not asymptotically stable"):
        modal_decomposition(a, np.eye(7))
