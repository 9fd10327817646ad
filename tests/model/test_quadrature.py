"""The design-adapted evaluator against closed forms, Lyapunov variances and a 20000-point grid.

The reference for every index is Simpson's rule on 20000 log-spaced points (the grid path, converged to about
1e-7 even at 0.3 % damping); the adaptive evaluator must agree to 1e-6 relative on every index, MESD of every
mode included, over the campaigns' design boxes and at the lightly damped corners.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import spherical_jn

from model import PRIHPS, Accumulator, ComfortPoint, Evaluator, FrequencyGrid, RoadInput, Vehicle
from model.iso2631 import WEIGHTINGS
from model.modal import modal_decomposition
from model.paper import configuration
from model.quadrature import gauss_panels, oscillatory_weights, second_order_poles, spherical_bessel, weighting_poles
from model.system import conventional_model, interconnected_model

from .test_response import _lyapunov_variances

REFERENCE = FrequencyGrid(n_points=20000)
TOLERANCE = 1e-6


def _worst(model, road=None, comfort=None):
    """Worst relative difference of the adaptive evaluator from the 20000-point grid, and its index."""
    ref = Evaluator(road, REFERENCE, comfort, method="grid")(model).indexes
    new = Evaluator(road, None, comfort, method="adaptive")(model).indexes
    # indexes that vanish by symmetry (roll on coherent tracks, ~1e-17 of rounding) have no relative accuracy
    errors = {k: abs(new[k] / ref[k] - 1.0) for k in ref if abs(ref[k]) > 1e-12 and not k.startswith(("f_", "zeta_"))}
    key = max(errors, key=errors.get)
    return errors[key], key


def test_panels_integrate_a_lightly_damped_resonance_exactly():
    # |1/(j w - lambda)|^2 of a pole at 2 Hz with 0.1 % damping: the integral is an arctan difference
    x, y = 2.0, 0.002
    nodes, weights = gauss_panels(0.5, 80.0, np.array([[x, y], [0.0, 0.0]]))
    value = weights @ (1.0 / ((nodes - x) ** 2 + y**2))
    exact = (np.arctan((80.0 - x) / y) - np.arctan((0.5 - x) / y)) / y
    assert value == pytest.approx(exact, rel=1e-8)


@pytest.mark.parametrize("tau", [0.0, 0.01, 0.25, 1.26, 40.0])
def test_filon_weights_integrate_the_delay_factor_exactly_at_any_delay(tau):
    # the panels do not follow the ripple: the weights integrate g(f) exp(2 pi j f tau) exactly for g a
    # polynomial of degree < GAUSS_NODES on each panel - here (f - 2)^3 - against the closed form
    nodes, weights = gauss_panels(0.5, 80.0, np.array([[2.0, 0.01], [0.0, 0.0]]))
    w = oscillatory_weights(nodes, weights, tau)
    g = (nodes - 2.0) ** 3
    if tau == 0.0:
        exact = ((80.0 - 2.0) ** 4 - (0.5 - 2.0) ** 4) / 4
    else:  # the antiderivative of u^3 exp(s f), u = f - 2: exp(s f) (u^3/s - 3u^2/s^2 + 6u/s^3 - 6/s^4)
        s = 2j * np.pi * tau

        def primitive(f):
            u = f - 2.0
            return np.exp(s * f) * (u**3 / s - 3 * u**2 / s**2 + 6 * u / s**3 - 6 / s**4)

        exact = primitive(80.0) - primitive(0.5)
    # rounding: relative to the terms' sizes, and to the phase 2 pi f tau (its rounding turns the exponential)
    scale = (np.abs(w) @ np.abs(g)) * (1.0 + 2 * np.pi * tau * 80.0)
    assert abs(w @ g - exact) < 1e-13 * scale
    np.testing.assert_allclose(oscillatory_weights(nodes, weights, 0.0).real, weights, rtol=1e-13, atol=0)


def test_spherical_bessel_matches_scipy():
    x = np.concatenate([[0.0, 1e-12, 1e-3, 0.4999, 0.5, 15.99, 16.0, 16.01, 300.0], np.linspace(0.01, 60.0, 400)])
    ours = spherical_bessel(x)
    ref = spherical_jn(np.arange(ours.shape[1])[None, :], x[:, None])
    np.testing.assert_allclose(ours, ref, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize(("frequency", "quality"), [(0.4, 1 / np.sqrt(2)), (12.5, 0.63), (3.35, 0.91), (2.0, 0.3)])
def test_second_order_poles_are_the_roots_of_the_section(frequency, quality):
    w = 2 * np.pi * frequency
    poles = second_order_poles(frequency, quality)
    assert len(poles) == (1 if quality > 0.5 else 2)
    for x, y in poles:
        p = 2j * np.pi * (x + 1j * y)  # s at the complex frequency x + j y
        assert abs(1 + p / (quality * w) + (p / w) ** 2) < 1e-12
        assert y > 0 and x >= 0


def test_weighting_poles_count_the_weightings_stages():
    counts = {name: len(weighting_poles(stages)) for name, stages in WEIGHTINGS.items()}
    assert counts == {"Wk": 4, "Wd": 3, "We": 3, "Wj": 3}


LIGHT = {  # name: (model, its lightest damping ratio is below)
    "acs_150_dampers": (conventional_model(Vehicle(damping_front=150.0, damping_rear=150.0)), 0.003),
    "apr_small_valves": (
        interconnected_model(Vehicle(), PRIHPS(head_valve=1e6, rod_valve=1e6, accumulator_valve=1e6)),
        0.04,
    ),
    "apr_small_valves_150_dampers": (
        interconnected_model(
            Vehicle(damping_front=150.0, damping_rear=150.0),
            PRIHPS(head_valve=0.0, rod_valve=0.0, accumulator_valve=1e6),
        ),
        0.003,
    ),
}


@pytest.mark.parametrize("name", sorted(LIGHT))
def test_lightly_damped_corners_match_the_fine_grid(name):
    model, zeta_below = LIGHT[name]
    zeta = min(m.damping_ratio for m in modal_decomposition(model.state_space()[0], model.mass).modes)
    assert zeta < zeta_below  # the corner the issue names: 0.3 % damping
    worst, key = _worst(model)
    assert worst < TOLERANCE, key


@pytest.mark.parametrize("name", ["acs", "apr_ihps_original", "apr_ihps_optimized"])
@pytest.mark.parametrize(
    "road",
    [
        RoadInput(),
        RoadInput(speed=20 / 3.6, coherence="isotropic"),
        RoadInput(speed=100 / 3.6, coherence="coherent"),
        RoadInput(coherence="independent_wheels", waviness=2.5, cutoff_wavenumber=0.02),
    ],
    ids=["paper", "slow-isotropic", "fast-coherent", "wheels-w2.5-cutoff"],
)
def test_paper_configurations_match_the_fine_grid_on_other_roads(name, road):
    worst, key = _worst(configuration(name), road=road, comfort=ComfortPoint(kind="stretcher", height=0.4))
    assert worst < TOLERANCE, key


@pytest.mark.parametrize("name", ["acs", "apr_ihps_original"])
def test_adaptive_rms_equal_lyapunov_variances(name):
    # the Lyapunov solution is the integral over all frequencies; the band 1e-5-2e3 Hz misses a share below 1e-5
    model = configuration(name)
    road = RoadInput(coherence="independent_wheels", cutoff_wavenumber=0.01)
    grid = FrequencyGrid(f_min=1e-5, f_max=2e3, n_points=30000)
    idx = Evaluator(road=road, grid=grid, method="adaptive")(model).indexes
    ref = _lyapunov_variances(model, road)
    assert idx["sigma_SWS_front"] == pytest.approx(ref["sigma_SWS"][0], rel=2e-3)
    assert idx["sigma_SWS_rear"] == pytest.approx(ref["sigma_SWS"][1], rel=2e-3)
    assert idx["sigma_TDF_front"] == pytest.approx(model.vehicle.tyre_rate * ref["tyre"][0], rel=2e-3)
    assert idx["sigma_PAD"] == pytest.approx(ref["angles"][0], rel=2e-3)
    assert idx["sigma_RAD"] == pytest.approx(ref["angles"][1], rel=2e-3)


def test_spectra_stay_on_the_grid():
    model = configuration("apr_ihps_optimized")
    grid, adaptive = Evaluator(), Evaluator(method="adaptive")
    a, b = grid(model, spectra=True).spectra, adaptive(model, spectra=True).spectra
    np.testing.assert_array_equal(a.frequency, b.frequency)
    np.testing.assert_allclose(b.mesd, a.mesd, rtol=1e-12, atol=0)
    np.testing.assert_allclose(b.body_acceleration, a.body_acceleration, rtol=1e-12, atol=0)


def test_unknown_method_is_rejected():
    with pytest.raises(ValueError, match="method 'simpson' is unknown"):
        Evaluator(method="simpson")


def _log(low, high):
    return st.floats(np.log10(low), np.log10(high)).map(lambda e: 10.0**e)


# the campaigns' boxes (campaigns/*.toml) widened to the damper-rate and valve corners a study can reach
apr_designs = st.builds(
    lambda cap, za, zh, zr, cf, cr: interconnected_model(
        Vehicle(damping_front=cf, damping_rear=cr),
        PRIHPS(head_valve=zh, rod_valve=zr, accumulator_valve=za, accumulator=Accumulator().with_capacity(cap)),
    ),
    _log(5e-11, 1e-9),
    _log(1e6, 2e9),
    st.one_of(st.just(0.0), _log(1e5, 2e9)),
    st.one_of(st.just(0.0), _log(1e5, 2e9)),
    _log(150.0, 5e3),
    _log(150.0, 5e3),
)
acs_designs = st.builds(
    lambda ks, cf, cr, kf, kr: conventional_model(
        Vehicle(
            spring_rate_front=ks,
            spring_rate_rear=ks,
            damping_front=cf,
            damping_rear=cr,
            arb_rate_front=kf,
            arb_rate_rear=kr,
        )
    ),
    _log(4e4, 3e5),
    _log(150.0, 5e3),
    _log(150.0, 5e3),
    st.floats(0.0, 2e5),
    st.floats(0.0, 2e5),
)


@settings(max_examples=25, deadline=None)
@given(st.one_of(apr_designs, acs_designs))
def test_random_designs_match_the_fine_grid_on_every_index(model):
    worst, key = _worst(model)
    assert worst < TOLERANCE, key


def _stack_inputs(models):
    ab = [m.state_space() for m in models]
    stack = [np.stack([getattr(m, name) for m in models]) for name in ("mass", "damping", "stiffness")]
    return (
        *stack,
        np.stack([b for _, b in ab]),
        [
            modal_decomposition(a, m.mass, interconnected=m.prihps is not None)
            for (a, _), m in zip(ab, models, strict=True)
        ],
    )


@pytest.mark.parametrize("method", ["grid", "adaptive"])
def test_a_stack_gives_each_designs_own_indexes(method):
    models = [configuration("acs"), configuration("apr_ihps_optimized"), *(m for m, _ in LIGHT.values())] * 2
    evaluator = Evaluator(method=method)
    stack = evaluator.evaluate_stack(*_stack_inputs(models), block=4)
    assert tuple(stack) == evaluator.index_names()
    for i, model in enumerate(models):
        one = evaluator(model).indexes
        assert set(one) == set(stack)
        for key, value in one.items():
            assert stack[key][i] == pytest.approx(value, rel=1e-12, abs=1e-300), key
    empty = evaluator.evaluate_stack(*(a[:0] for a in _stack_inputs(models)[:4]), [])
    assert tuple(empty) == evaluator.index_names() and all(v.shape == (0,) for v in empty.values())


def test_a_stack_solves_ill_conditioned_designs_directly(monkeypatch):
    import model.modal as modal_module

    models = [configuration("acs"), configuration("apr_ihps_optimized")]
    monkeypatch.setattr(modal_module, "ILL_CONDITIONED", 0.0)
    evaluator = Evaluator(method="adaptive")
    stack = evaluator.evaluate_stack(*_stack_inputs(models))
    monkeypatch.undo()
    for i, model in enumerate(models):
        reliable = evaluator(model).indexes
        for key, value in reliable.items():
            if key.startswith("D_") and key != "D_total":  # the total is the state's, defined either way
                assert np.isnan(stack[key][i]), key
            else:
                assert stack[key][i] == pytest.approx(value, rel=1e-8), key


@pytest.mark.parametrize("name", sorted(LIGHT))
@pytest.mark.parametrize("kmh", [10.0, 130.0])
def test_lightly_damped_corners_match_the_fine_grid_at_any_speed(name, kmh):
    # the nodes do not follow the delay: at 10 km/h the ripple has 30 periods per 10 Hz, at 130 km/h 3
    worst, key = _worst(LIGHT[name][0], road=RoadInput(speed=kmh / 3.6, coherence="isotropic"))
    assert worst < TOLERANCE, key


def test_roads_on_one_band_share_a_designs_responses_exactly():
    models = [configuration("acs"), configuration("apr_ihps_optimized"), *(m for m, _ in LIGHT.values())]
    inputs = _stack_inputs(models)
    first = Evaluator(RoadInput(), method="adaptive")
    responses = first.stack_responses(*inputs)
    for road in (
        RoadInput.iso_class("C", speed=30 / 3.6),
        RoadInput(speed=90 / 3.6, coherence="isotropic"),
        RoadInput(coherence="independent_wheels"),
    ):
        other = Evaluator(road, method="adaptive")
        shared = other.evaluate_stack(*inputs, responses=responses)
        alone = other.evaluate_stack(*inputs)
        for key, value in alone.items():
            np.testing.assert_array_equal(shared[key], value, err_msg=key)
    stretcher = Evaluator(comfort=ComfortPoint(kind="stretcher", height=0.4), method="adaptive")
    with pytest.raises(ValueError, match="another band, method or comfort point"):
        stretcher.evaluate_stack(*inputs, responses=responses)
