"""Metric windows and small numbers: every design is measured over its manoeuvre's own duration whatever the
settling extensions, and a channel the manoeuvre does not excite is reported as such (0 and NaN with a note),
not as round-off or a settling time of 0."""

import numpy as np
import pytest

from model.manoeuvres import Braking, Bump, StepSteer
from model.paper import configuration
from model.transient import NOISE, TRANSIENT_UNITS, evaluate_transient, metric_names, simulate

WINDOWED = ("_peak", "_rms", "_vdv", "_mtvv", "tyre_load_min", "tyre_load_max", "travel_peak")


def test_an_extended_run_is_measured_over_the_manoeuvre_window():
    """The ACS does not settle in a step steer's 5 s: the run is extended, but its RMS, VDV and peaks are those
    of the 5 s run; only the settling time comes from the longer run."""
    model = configuration("acs")
    extended = simulate(model, StepSteer())
    short = simulate(model, StepSteer(), settle=False)
    assert extended.time[-1] > 6.0 and short.time[-1] == pytest.approx(5.0, abs=1e-12)
    long_metrics, short_metrics = evaluate_transient(extended).metrics, evaluate_transient(short).metrics
    assert long_metrics["window"] == short_metrics["window"] == pytest.approx(5.0, abs=1e-12)
    for k, v in short_metrics.items():
        if k.endswith(WINDOWED) and "settling" not in k:
            # the same samples over the window (the extended run repeats them to round-off)
            assert long_metrics[k] == pytest.approx(v, rel=1e-6, abs=1e-12, nan_ok=True), k
    assert np.isnan(short_metrics["roll_settling"]) and long_metrics["roll_settling"] > 0.5


def test_without_the_window_a_longer_run_would_be_measured_longer():
    """What the window prevents: RMS over 5 s and over the extended run differ (the test above is not empty)."""
    model = configuration("acs")
    extended = simulate(model, StepSteer())
    object.__setattr__(extended, "window", None)
    short = evaluate_transient(simulate(model, StepSteer(), settle=False)).metrics
    assert abs(evaluate_transient(extended).metrics["lateral_rms"] - short["lateral_rms"]) > 1e-3 * short["lateral_rms"]


@pytest.mark.parametrize("solver", ["linear", "nonlinear"])
def test_a_channel_the_manoeuvre_does_not_excite_is_not_excited(solver):
    """Straight braking moves no roll and no lateral acceleration; a bump under both wheels neither."""
    model = configuration("apr_ihps_original")
    for manoeuvre in (Braking(), Bump()):
        ev = evaluate_transient(simulate(model, manoeuvre, solver=solver))
        m, notes = ev.metrics, ev.notes
        assert np.isnan(m["roll_settling"]) and notes["roll_settling"].startswith("not excited")
        assert m["roll_peak"] == 0.0 and m["roll_rate_peak"] == 0.0
        for metric in ("peak", "rms", "mtvv", "vdv"):
            assert m[f"lateral_{metric}"] == 0.0 and "not excited" in notes[f"lateral_{metric}"]
        if "roll_steady" in m:
            assert m["roll_steady"] == 0.0 and np.isnan(m["roll_overshoot"])
        # what is excited stays a value, far above its floor
        assert m["pitch_peak"] > 1e3 * NOISE["angle"] and m["pelvis_vertical_rms"] > 1e3 * NOISE["acceleration"]
        assert not notes.get("pitch_settling", "").startswith("not excited")
        assert set(m) == set(metric_names(manoeuvre)) <= set(TRANSIENT_UNITS)


def test_a_one_sided_bump_excites_roll():
    model = configuration("apr_ihps_original")
    m = evaluate_transient(simulate(model, Bump(sides="left"))).metrics
    assert m["roll_peak"] > 1e3 * NOISE["angle"] and m["lateral_rms"] > 1e3 * NOISE["acceleration"]
    assert np.isfinite(m["roll_settling"])
