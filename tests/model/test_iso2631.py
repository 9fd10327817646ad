"""ISO 2631-1 frequency weightings against reference check values."""

import numpy as np
import pytest

from model.iso2631 import weighting

# (weighting, frequency Hz, |W|, rtol): the check values of MODEL-NOTES (ISO 2631-1:1997 Annex A / Table 3)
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
