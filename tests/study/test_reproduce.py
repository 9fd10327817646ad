"""``python -m study reproduce`` end to end."""

import subprocess
import sys

import pandas as pd
import pytest

from model.modal import MODE_LABELS
from study.reproduce import REPORTED_INDEXES


@pytest.fixture(scope="module")
def reproduction(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduction")
    run = subprocess.run(
        [sys.executable, "-m", "study", "reproduce", "--out", str(out)], capture_output=True, text=True, check=False
    )
    return run, out


def test_reproduce_exits_cleanly_and_prints_the_table(reproduction):
    run, _ = reproduction
    assert run.returncode == 0, run.stderr
    assert "paper_value" in run.stdout and "worst error" in run.stdout


def test_modes_csv(reproduction):
    _, out = reproduction
    modes = pd.read_csv(out / "modes.csv")
    assert list(modes.columns) == ["configuration", "mode", "frequency_hz", "damping_ratio"]
    assert set(modes.configuration) == {"acs", "apr_ihps_original", "apr_ihps_optimized"}
    assert set(modes["mode"]) == set(MODE_LABELS)
    assert len(modes) == 21
    appendix3 = {
        "body_bounce": 1.527,
        "body_roll": 1.546,
        "body_pitch": 1.897,
        "wheel_pitch": 15.576,
        "wheel_bounce": 16.514,
        "wheel_roll": 17.349,
        "articulation": 18.936,
    }
    acs = modes[modes.configuration == "acs"].set_index("mode")
    for label, f in appendix3.items():
        assert acs.loc[label, "frequency_hz"] == pytest.approx(f, rel=0.02)


def test_indexes_csv(reproduction):
    _, out = reproduction
    indexes = pd.read_csv(out / "indexes.csv")
    assert list(indexes.columns) == ["configuration", "index", "value", "unit"]
    assert set(indexes["index"]) == set(REPORTED_INDEXES)
    assert indexes.value.notna().all() and (indexes.value > 0).all()


def test_comparison_csv_has_both_bar_conventions_and_ratios(reproduction):
    _, out = reproduction
    comp = pd.read_csv(out / "comparison.csv")
    assert {"quantity", "configuration", "convention", "paper_value", "our_value", "ratio", "unit", "source"} <= set(
        comp.columns
    )
    freq = comp[comp.quantity.str.startswith("f_") & (comp.configuration == "acs")]
    assert set(freq.convention) == {"arb=paper_lever", "arb=torsion_bar"}
    standard = freq[freq.convention == "arb=torsion_bar"]
    assert (standard.ratio - 1).abs().max() > 0.05  # the standard bar misses the roll-plane modes by over 5 %
    assert comp.ratio.notna().sum() > 100
    assert (comp.our_value / comp.paper_value - comp.ratio).abs().max() < 1e-9
