"""The verdict's rules on small frames: warnings ranked by consequence and never cut, each rule firing where it
should, dominance shares and the sweep's roll-moment sentence (docs/reports.md)."""

import numpy as np
import pandas as pd
import pytest

from study.report import figures, verdict
from study.report.compare import dominated_share
from study.report.pages import _roll_moment_note

UNITS = {"R_I": "m/s^2", "phi_static": "rad", "M_roll_limit": "N m", "bump.airborne_time": "s"}


def _references(**acs):
    base = {"R_I": 0.2, "D_roll": 8.6, "phi_static": 0.0816, "M_roll_limit": 4578.0, "bump.airborne_time": 0.33}
    table = pd.DataFrame(
        [
            {"configuration": "acs"} | base | acs,
            {"configuration": "apr_ihps_optimized"} | base | {"R_I": 0.25},
        ]
    )
    return table.set_index("configuration")


def test_each_consequence_rule_fires_on_its_case():
    feasible = pd.DataFrame({"R_I": [0.21, 0.23], "D_roll": [3.0, 2.5], "phi_static": [0.07, 0.09]})
    compromise = pd.Series({"R_I": 0.2062, "D_roll": 2.7, "phi_static": 0.09, "M_roll_limit": 2598.0})
    constraints = [
        {"index": "bump.airborne_time", "side": "upper", "bound": 0.02},
        {"index": "R_I", "side": "upper", "bound": 0.21},
    ]
    out = verdict.consequence_warnings(
        ["R_I", "D_roll"], ["min", "min"], feasible, compromise, _references(), constraints, UNITS, 0.0436, "apr_ihps"
    )
    kinds = [k for k, _ in out]
    assert kinds == ["finding", "requirement", "baseline", "handling", "reference"]
    text = dict(out)
    # no feasible R_I below the ACS's 0.2: the best, 0.21, is +5 %; the compromise's +3.1 % is said too
    assert "No feasible design beats the ACS on R_I" in text["finding"] and "+5.0 %" in text["finding"]
    assert "+3.1 %" in text["finding"]
    # 2598 N m is 43 % below the bars' 4578 N m
    assert "2598 N m, 43 % below the ACS bars' 4578 N m" in text["requirement"]
    assert "The ACS itself fails the constraint bump.airborne_time <= 0.02 s" in text["baseline"]
    assert "phi_static" in text["handling"] and "deg" in text["handling"]  # angles in degrees
    assert "Table 1's APR-IHPS is infeasible" in text["reference"] and "R_I = 0.25" in text["reference"]


def test_an_acs_run_is_not_judged_by_the_paper_designs():
    feasible = pd.DataFrame({"R_I": [0.18], "phi_static": [0.07]})
    compromise = pd.Series({"R_I": 0.18, "phi_static": 0.07, "M_roll_limit": 5000.0})
    constraints = [{"index": "R_I", "side": "upper", "bound": 0.21}]
    out = verdict.consequence_warnings(
        ["R_I"], ["min"], feasible, compromise, _references(), constraints, UNITS, 0.0436, "acs"
    )
    assert out == []  # better than the ACS, requirement met, and the PR-IHPS references do not apply


def test_warnings_are_ranked_heaviest_first_whatever_their_order():
    decisive = [("convergence", "c"), ("finding", "f"), ("valve", "v"), ("requirement", "r")]
    others = ["Constraint x <= 1 is never active on the front: ...", "MODEL MISMATCH: another model"]
    table = verdict.ranked_warnings(decisive, others)
    assert list(table.kind) == ["model", "finding", "requirement", "valve", "convergence", "front"]
    assert table["rank"].is_monotonic_increasing


def test_a_small_or_rising_run_is_flagged_and_a_flat_one_is_not():
    rising = pd.DataFrame({"generation": range(1, 9), "hypervolume": [1, 2, 2.5, 2.8, 3.0, 3.1, 3.2, 3.4]})
    flat = rising.assign(hypervolume=[1, 2, 3, 3.5, 3.6, 3.6, 3.6, 3.6])
    (unconverged,) = verdict.convergence_warnings(rising, 50, 400)
    assert unconverged.startswith("Unconverged") and "generations 6-8" in unconverged
    assert verdict.convergence_warnings(flat, 50, 400) == []
    (small,) = verdict.convergence_warnings(flat, 2, 60)
    assert small.startswith("Too small: 2 design(s) on the front from 60 evaluations")


def test_valves_at_a_bound_say_open_or_closed():
    bounds = pd.DataFrame(
        [
            {"variable": "Z_H", "low": 1e5, "high": 2e9, "at_bound": "low", "pinned": "low"},
            {"variable": "Z_R", "low": 1e5, "high": 2e9, "at_bound": "high", "pinned": ""},
            {"variable": "C_a", "low": 1e-10, "high": 6e-10, "at_bound": "low", "pinned": ""},
        ]
    )
    texts = verdict.valve_warnings(bounds)
    assert len(texts) == 2
    assert "Z_H" in texts[0] and "whole front" in texts[0] and "effectively open" in texts[0]
    assert "Z_R" in texts[1] and "effectively closed" in texts[1]


def test_the_headline_says_where_the_design_is_worse():
    changes = pd.DataFrame({"index": ["R_I", "D_roll", "M_roll_limit"], "change_vs_acs [%]": [3.1, -69.0, -43.0]})
    warnings = verdict.ranked_warnings([("finding", "No feasible design beats the ACS on R_I: the best ...")], [])
    lines = verdict.headline(changes, ["R_I", "D_roll"], warnings, "apr_ihps")
    assert "R_I +3.1 %" in lines[0] and "D_roll -69.0 %" in lines[0]
    assert lines[1].startswith("It is worse than the ACS on R_I (+3.1 %), M_roll_limit (-43.0 %)")
    assert lines[2] == "No feasible design beats the ACS on R_I."


def _texts(fig):
    return [t.get_text() for t in fig.texts] + [t.get_text() for ax in fig.axes for t in ax.texts]


def test_warnings_are_never_cut_but_continue_on_the_next_page():
    n = 60
    warnings = verdict.ranked_warnings([("front", f"warning number {k} " + "word " * 30) for k in range(n)], [])
    info = pd.DataFrame({"item": ["campaign"], "value": ["x"]})
    pages = figures.verdict_figures("Verdict: x", info, None, None, warnings, ["headline"])
    assert len(pages) >= 2
    text = " ".join(t for page in pages for t in _texts(page()))
    assert all(f"warning number {k} " in text for k in range(n))
    assert "more" not in text.replace("continued", "")  # no "... and N more"
    assert "continued on the next page" in text


def test_dominated_shares_on_a_hand_made_pair():
    a = np.array([[1.0, 1.0], [2.0, 2.0], [0.5, 3.0]])
    b = np.array([[1.5, 1.5], [0.5, 3.0]])
    # a's (2, 2) is dominated by b's (1.5, 1.5); the equal points (0.5, 3) do not dominate each other
    assert dominated_share(a, b) == pytest.approx(1 / 3)
    # b's (1.5, 1.5) is dominated by a's (1, 1)
    assert dominated_share(b, a) == pytest.approx(1 / 2)


@pytest.mark.parametrize(
    ("moments", "expected"),
    [
        ([11937.0] * 4, "at or above the ACS bars' 4578 N m over the whole sweep"),
        ([1000.0, 2000.0, 3000.0, 4000.0], "stays below the ACS bars' 4578 N m"),
        ([3000.0, 4000.0, 5000.0, 6000.0], "meets the ACS bars' 4578 N m at Z_A ="),
    ],
)
def test_the_sweep_roll_moment_sentence_reads_as_the_numbers_are(moments, expected):
    from study.campaign.parse import DesignVariable

    v = DesignVariable(name="Z_A", low=1e7, high=2e9, scale="log", points=4)
    ev = pd.DataFrame({"Z_A": np.geomspace(1e7, 2e9, 4), "M_roll_limit": moments})
    assert expected in _roll_moment_note(ev, v, 4578.0, 0.0436)


def test_the_headline_calls_a_change_under_half_a_percent_a_tie():
    """transient-liftoff's roll moment, +0.0 % on its constraint, was called "better"."""
    changes = pd.DataFrame({"index": ["R_I", "D_roll", "M_roll_limit"], "change_vs_acs [%]": [0.8, 15.9, 0.04]})
    lines = verdict.headline(changes, ["R_I", "D_roll"], verdict.ranked_warnings([], []), "apr_ihps")
    expected = "It is worse than the ACS on R_I (+0.8 %), D_roll (+15.9 %) and within 0.5 % of it on M_roll_limit."
    assert lines[1] == expected
    changes["change_vs_acs [%]"] = [-0.2, -30.0, 12.0]
    lines = verdict.headline(changes, ["R_I", "D_roll"], verdict.ranked_warnings([], []), "apr_ihps")
    assert lines[1].endswith("(within 0.5 % of it on R_I).") and "better" not in lines[1]


def test_a_wheel_lifting_in_a_linear_manoeuvre_is_a_warning():
    """transient-design's double lane change lifts a wheel of every design, the ACS's too, under the linear
    solver; a gas-law manoeuvre's lift is physics, not a warning."""
    manoeuvres = [
        {"name": "dlc", "kind": "double_lane_change"},
        {"name": "bump", "kind": "bump", "solver": "nonlinear"},
    ]
    compromise = pd.Series({"dlc.wheel_lift": 1.0, "dlc.tyre_load_min": -707.0, "bump.wheel_lift": 1.0})
    references = pd.DataFrame({"dlc.wheel_lift": [1.0], "bump.wheel_lift": [1.0]}, index=["acs"])
    texts = verdict.lift_warnings(manoeuvres, compromise, references)
    assert len(texts) == 1
    assert texts[0].startswith("The recommended design and the ACS lift a wheel in manoeuvre 'dlc'")
    assert "-707 N" in texts[0] and 'solver = "nonlinear"' in texts[0]
    quiet = pd.Series({"dlc.wheel_lift": 0.0})
    only_acs = verdict.lift_warnings(manoeuvres, quiet, references)
    assert only_acs[0].startswith("The ACS lifts a wheel")
    assert verdict.lift_warnings(manoeuvres, quiet, references.assign(**{"dlc.wheel_lift": [0.0]})) == []
