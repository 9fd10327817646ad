"""The compiled gas-law solver against the ``solve_ivp`` reference it replaces: the same metrics (1e-4
relative, times 1e-4 s) on random designs of transient-liftoff's box, lifting designs included, the same
flights, the same errors; the closed-form flight and the energy balance of test_transient_contact run on it
(it is :func:`simulate_nonlinear`'s default)."""

from pathlib import Path

import numpy as np
import pytest
from joblib import Parallel, delayed

from model.errors import AccumulatorBottomedOut
from model.manoeuvres import Braking, Bump, StepSteer
from model.paper import configuration
from model.transient import TRANSIENT_UNITS, evaluate_transient, simulate, simulate_nonlinear

CAMPAIGN = Path(__file__).resolve().parents[2] / "campaigns" / "transient-liftoff.toml"
RELATIVE = 1e-4  # the agreement: both integrate to rtol 1e-8, so 1e-4 leaves room only for a real flaw
TIME = 1e-4  # s, absolute, for the metrics that are times


def _context():
    from study.campaign.design import DesignContext
    from study.campaign.parse import load_campaign

    campaign = load_campaign(CAMPAIGN)
    return campaign, DesignContext(campaign.base, campaign.variable_names)


def _designs(n: int, seed: int) -> np.ndarray:
    """``n`` designs uniform in the campaign's box (log-uniform where its scale is log)."""
    from study.campaign.sensitivity import from_unit

    campaign, _ = _context()
    return from_unit(campaign.variables, np.random.default_rng(seed).random((len(campaign.variables), n)).T)


def _both(x: np.ndarray, which: tuple[int, ...]) -> list[tuple[dict, dict, tuple, tuple]]:
    """(compiled metrics, reference metrics, compiled flights, reference flights) of the campaign's manoeuvres
    ``which`` (indices) at design ``x``; an error's type name in place of the metrics."""
    _, ctx = _context()
    model = ctx.model(x)
    out = []
    for _, solver, manoeuvre in (ctx.manoeuvres[i] for i in which):
        assert solver == "nonlinear"
        pair = []
        for method in ("compiled", "reference"):
            try:
                r = simulate(model, manoeuvre, ctx.transient_comfort, solver="nonlinear", method=method)
                pair.append((evaluate_transient(r).metrics, r.airborne))
            except AccumulatorBottomedOut as error:
                pair.append((type(error).__name__, ()))
        out.append((pair[0][0], pair[1][0], pair[0][1], pair[1][1]))
    return out


def _disagreements(fast, ref) -> list[str]:
    if isinstance(fast, str) or isinstance(ref, str):
        return [] if fast == ref else [f"compiled {fast!r}, reference {ref!r}"]
    assert fast.keys() == ref.keys()
    bad = []
    for k, b in ref.items():
        a = fast[k]
        if np.isnan(a) or np.isnan(b):
            if not (np.isnan(a) and np.isnan(b)):
                bad.append(f"{k}: {a!r} against {b!r}")
            continue
        tol = TIME if TRANSIENT_UNITS[k] == "s" else RELATIVE * abs(b)
        if abs(a - b) > tol:
            bad.append(f"{k}: {a!r} against {b!r}")
    return bad


def _check(designs: np.ndarray, which: list[tuple[int, ...]], n_jobs: int) -> tuple[int, int]:
    """Compare at every design, on the manoeuvres ``which[i]`` for design ``i``; returns how many designs lift a
    wheel in some manoeuvre and how many failed."""
    results = Parallel(n_jobs=n_jobs)(delayed(_both)(x, w) for x, w in zip(designs, which, strict=True))
    lifting = failed = 0
    problems = []
    for x, per_manoeuvre in zip(designs, results, strict=True):
        lifted = False
        for fast, ref, fast_flights, ref_flights in per_manoeuvre:
            bad = _disagreements(fast, ref)
            if bad:
                problems.append(f"design {x.tolist()}: " + "; ".join(bad))
            if isinstance(ref, str):
                failed += 1
                continue
            lifted |= ref["wheel_lift"] == 1.0
            assert [w for w, _, _ in fast_flights] == [w for w, _, _ in ref_flights]
            np.testing.assert_allclose(
                np.array([f[1:] for f in fast_flights]), np.array([f[1:] for f in ref_flights]), atol=TIME, rtol=0
            )
        lifting += lifted
    assert not problems, "\n".join(problems[:10])
    return lifting, failed


def test_compiled_agrees_with_the_reference_on_a_few_designs():
    lifting, _ = _check(_designs(3, seed=1), [(0, 1)] * 3, n_jobs=1)
    assert lifting >= 1  # the box's lifting designs are in the sample


@pytest.mark.slow
@pytest.mark.parametrize(
    "n",
    [
        24,  # in every CI run
        pytest.param(200, marks=pytest.mark.validation),  # the sample: `pytest -m validation`, ~4 CPU-minutes
    ],
)
def test_compiled_agrees_with_the_reference_over_the_box(n):
    """Random designs of transient-liftoff's box, each on one of the campaign's two manoeuvres in turn (the
    reference costs about a second a manoeuvre: both at every design would double the cost)."""
    lifting, failed = _check(_designs(n, seed=23), [(i % 2,) for i in range(n)], n_jobs=2)
    assert lifting >= n // 10, f"only {lifting} of {n} designs lift a wheel: the comparison must include lift-off"
    assert failed < n // 10


@pytest.mark.parametrize(
    "manoeuvre", [Bump(), Bump(height=0.12, speed_kmh=40.0), StepSteer(lateral_acceleration=4.0), Braking()]
)
def test_compiled_samples_match_the_reference(manoeuvre):
    """The histories themselves, on the paper's design: the same step sequence up to round-off."""
    model = configuration("apr_ihps_original")
    fast = simulate_nonlinear(model, manoeuvre)
    ref = simulate_nonlinear(model, manoeuvre, method="reference")
    # the states are within a few nm of each other (rtol 1e-8 of travels of cm): step control follows round-off
    np.testing.assert_allclose(fast.displacement, ref.displacement, rtol=0, atol=1e-7)
    np.testing.assert_allclose(fast.tyre_load, ref.tyre_load, rtol=0, atol=1e-3 * ref.tyre_load.max())
    assert [w for w, _, _ in fast.airborne] == [w for w, _, _ in ref.airborne]
    for (_, lift, touch), (_, lift_r, touch_r) in zip(fast.airborne, ref.airborne, strict=True):
        assert lift == pytest.approx(lift_r, abs=1e-7) and touch == pytest.approx(touch_r, abs=1e-7, nan_ok=True)


def test_bilateral_and_damped_tyres_match_the_reference():
    model = configuration("apr_ihps_original")
    bump = Bump(height=0.08)
    for kw in ({"unilateral": False}, {"tyre_damping": 500.0}):
        fast = simulate_nonlinear(model, bump, **kw)
        ref = simulate_nonlinear(model, bump, method="reference", **kw)
        np.testing.assert_allclose(fast.displacement, ref.displacement, rtol=0, atol=1e-7)
        assert len(fast.airborne) == len(ref.airborne)


def test_an_acs_model_runs_compiled():
    """No accumulators (an empty gas law): the compiled path is the reference's too."""
    model = configuration("acs")
    fast = simulate_nonlinear(model, Bump())
    ref = simulate_nonlinear(model, Bump(), method="reference")
    np.testing.assert_allclose(fast.displacement, ref.displacement, rtol=0, atol=1e-7)


def test_an_unknown_method_is_refused():
    with pytest.raises(ValueError, match="method"):
        simulate_nonlinear(configuration("acs"), Bump(), method="fast")
