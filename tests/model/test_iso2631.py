"""ISO 2631-1 frequency weightings against reference check values."""

import numpy as np
import pytest

from model.iso2631 import MAX_TIME_STEP, weighted_history, weighting

# (weighting, frequency Hz, |W|, rtol): check values of ISO 2631-1:1997 (Annex A / Table 3)
CHECKS = [
    ("Wk", 1.0, 0.482, 2e-3),
    ("Wk", 6.31, 1.054, 2e-3),
    ("Wk", 79.4, 0.134, 5e-3),
    ("Wd", 1.0, 1.011, 2e-3),
]


@pytest.mark.parametrize(("name", "frequency", "expected", "rtol"), CHECKS)
def test_weighting_check_values(name, frequency, expected, rtol):
    assert abs(weighting(name, np.array([frequency]))[0]) == pytest.approx(expected, rel=rtol)


def test_unknown_weighting_is_rejected():
    with pytest.raises(ValueError, match="unknown ISO 2631-1 weighting 'Wz'"):
        weighting("Wz", np.array([1.0]))


def test_band_limits_remove_low_and_high_frequencies():
    f = np.array([0.01, 1000.0])
    for name in ("Wk", "Wd", "We", "Wj"):
        assert np.all(np.abs(weighting(name, f)) < 0.01)


def test_weightings_are_unity_gain_in_their_flat_band():
    # Wd is flat (0.9-1.0) between its high-pass and its 2 Hz transition; Wk peaks near 1 between 4 and 8 Hz
    assert abs(weighting("Wd", np.array([1.0]))[0]) == pytest.approx(1.0, abs=0.02)
    assert np.max(np.abs(weighting("Wk", np.geomspace(4, 8, 50)))) == pytest.approx(1.06, abs=0.02)


def _annex_a(name, f):
    """ISO 2631-1 Annex A written out independently, to check the stage definitions."""
    params = {
        "Wk": (0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91),
        "Wd": (0.4, 100.0, 2.0, 2.0, 0.63, None, None, None, None),
        "Wj": (0.4, 100.0, None, None, None, 3.75, 0.91, 5.32, 0.91),
    }[name]
    f1, f2, f3, f4, q4, f5, q5, f6, q6 = params
    p = 2j * np.pi * f
    w = lambda x: 2 * np.pi * x  # noqa: E731
    h = 1 / (1 + np.sqrt(2) * w(f1) / p + (w(f1) / p) ** 2) / (1 + np.sqrt(2) * p / w(f2) + (p / w(f2)) ** 2)
    if f3:
        h *= (1 + p / w(f3)) / (1 + p / (q4 * w(f4)) + (p / w(f4)) ** 2)
    if f5:
        upper = 1 + p / (q5 * w(f5)) + (p / w(f5)) ** 2
        h *= (w(f5) / w(f6)) ** 2 * upper / (1 + p / (q6 * w(f6)) + (p / w(f6)) ** 2)
    return h


@pytest.mark.parametrize("name", ["Wk", "Wd", "Wj"])
def test_stages_give_the_annex_a_weighting(name):
    f = np.geomspace(0.1, 400, 60)
    np.testing.assert_allclose(weighting(name, f), _annex_a(name, f), rtol=1e-12)


@pytest.mark.parametrize("name", ["Wk", "Wd", "We", "Wj"])
@pytest.mark.parametrize("step", [1e-3, 2e-3])  # the manoeuvres' default steps
def test_time_domain_weighting_is_the_analogue_one_up_to_80_hz(name, step):
    # a sine's weighted RMS and VDV against |W(f)| a / sqrt(2) and |W| a (3 T / 8)^(1/4), within 0.5 %
    t = np.arange(0, 24, step)
    for f in (0.5, 1.0, 4.0, 8.0, 16.0, 31.5, 63.0, 80.0):
        gain = abs(weighting(name, np.array([f]))[0])
        y = weighted_history(np.sin(2 * np.pi * f * t), step, name)[t >= 8.0]  # after the start transient
        assert np.sqrt(np.mean(y**2)) == pytest.approx(gain / np.sqrt(2), rel=5e-3)
        assert (np.sum(y**4) * step) ** 0.25 == pytest.approx(gain * (3 * 16.0 / 8) ** 0.25, rel=5e-3)


def test_a_step_too_coarse_for_the_band_is_rejected():
    assert MAX_TIME_STEP == pytest.approx(1 / (4 * 80.0))
    with pytest.raises(ValueError, match="too coarse for ISO 2631-1 weighting"):
        weighted_history(np.zeros(100), 0.004, "Wk")


def test_weighting_is_causal_and_linear():
    step = 2e-3
    x = np.zeros(4000)
    x[1000:1100] = 1.0
    y = weighted_history(x, step, "Wk")
    assert np.max(np.abs(y[:990])) < 1e-3 * np.max(np.abs(y))  # nothing before the step but band-limit ringing
    np.testing.assert_allclose(weighted_history(3 * x, step, "Wk"), 3 * y, atol=1e-12)
