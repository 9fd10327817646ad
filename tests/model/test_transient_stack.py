"""The linear manoeuvres of a stack (model.transient_stack) against the per-design path it batches
(``transient_metrics(simulate(model, manoeuvre, comfort))``): every metric of every manoeuvre kind at the
paper's configurations, and every output of random designs of the shipped campaigns with linear manoeuvres
(transient-design, mission-transient) through the study's chunk evaluation, window extensions and lifting
designs included.

Tolerances: the two paths do the same arithmetic in another order (every mode against the modes with
``Im lambda >= 0`` counted twice; a compiled recursion against ``lfilter``; the chunk's matrices assembled as
stacks, see tests/study/test_batch.py), so they differ by rounding amplified by the eigenvectors' condition:
2e-13 relative at most over 300 random designs of the two boxes. RELATIVE = 1e-9 leaves room for another
BLAS kernel and nothing for a real flaw (a wrong window, mode or load is 1e-3 or more). Times (settling, lift
and window) are sample times on both paths: they must be the same sample (TIME, s).
"""

from pathlib import Path

import numpy as np
import pytest

import model.transient_stack as transient_stack
from model.iso2631 import weighted_history
from model.manoeuvres import Braking, Bump, DoubleLaneChange, SteadySteer, StepSteer
from model.paper import configuration
from model.transient import TRANSIENT_UNITS, simulate, transient_metrics
from model.transient_stack import linear_metrics_stack

CAMPAIGNS = Path(__file__).resolve().parents[2] / "campaigns"
RELATIVE = 1e-9
TIME = 1e-9  # s: the same sample


def _assert_close(got: float, want: float, metric: str, label: str) -> None:
    if np.isnan(want):
        assert np.isnan(got), (label, metric, got)
        return
    if TRANSIENT_UNITS.get(metric) == "s":
        assert abs(got - want) <= TIME, (label, metric, got, want)
    else:
        assert abs(got - want) <= RELATIVE * abs(want), (label, metric, got, want)


MANOEUVRES = (
    Braking(),
    SteadySteer(),
    StepSteer(lateral_acceleration=4.0),  # lifts a wheel of the original APR-IHPS (linear: flagged)
    DoubleLaneChange(),
    Bump(),
    Bump(sides="left", height=0.1, length=1.0, shape="plateau", plateau=0.4, speed_kmh=20.0),
)


@pytest.mark.parametrize("manoeuvre", MANOEUVRES, ids=lambda m: m.kind)
def test_a_stack_of_the_paper_configurations_gives_each_ones_metrics(manoeuvre):
    names = ("acs", "apr_ihps_original", "apr_ihps_optimized")
    models = [configuration(name) for name in names]
    vehicle = models[0].vehicle
    assert all(m.vehicle == vehicle for m in models)
    stack = [np.array([getattr(m, k) for m in models]) for k in ("mass", "damping", "stiffness")]
    got = linear_metrics_stack(vehicle, *stack, models[0].road_input, manoeuvre)
    for i, (name, model) in enumerate(zip(names, models, strict=True)):
        want = transient_metrics(simulate(model, manoeuvre))
        assert set(got) == set(want)
        for metric, value in want.items():
            _assert_close(got[metric][i], value, metric, name)


def test_the_stack_flags_a_lift_as_the_linear_solver_does():
    models = [configuration(name) for name in ("acs", "apr_ihps_original")]
    stack = [np.array([getattr(m, k) for m in models]) for k in ("mass", "damping", "stiffness")]
    got = linear_metrics_stack(models[0].vehicle, *stack, models[0].road_input, Bump(height=0.1))
    np.testing.assert_array_equal(got["wheel_lift"], [1.0, 1.0])
    assert np.all(np.isnan(got["airborne_time"])) and np.all(got["tyre_load_min"] < 0)


def _designs(campaign, n: int, seed: int) -> np.ndarray:
    """``n`` designs uniform in the campaign's box, as the optimiser searches it (log-uniform where log-scaled)."""
    from study.campaign.sensitivity import from_unit

    return from_unit(campaign.variables, np.random.default_rng(seed).random((len(campaign.variables), n)).T)


SAMPLES = [("transient-design", 60), ("mission-transient", 12)]
FULL_SAMPLES = [pytest.param(name, 200, marks=pytest.mark.validation) for name, _ in SAMPLES]


@pytest.mark.parametrize(("name", "n"), SAMPLES + FULL_SAMPLES)
def test_random_designs_of_the_shipped_linear_campaigns_match_the_per_design_path(name, n, monkeypatch):
    from study.campaign.design import DesignContext
    from study.campaign.parse import load_campaign
    from study.execution.vectorised import evaluate_designs, vectorisable

    campaign = load_campaign(CAMPAIGNS / f"{name}.toml")
    ctx = DesignContext(campaign.base, campaign.variable_names)
    assert ctx.manoeuvres and vectorisable(ctx)
    windows = []
    real = transient_stack._simulate

    def recorded(*args):
        histories = real(*args)
        manoeuvre = args[5]
        windows.append((manoeuvre.kind, float(histories.inputs.time[-1]), manoeuvre.duration))
        return histories

    monkeypatch.setattr(transient_stack, "_simulate", recorded)
    xs = _designs(campaign, n, seed=23)
    values, errors = evaluate_designs(ctx, xs)
    monkeypatch.undo()
    assert sum(not e for e in errors) >= n // 2  # most of the box evaluates
    lifted = 0
    for i, x in enumerate(xs):
        one, error = ctx.evaluate(x)
        assert errors[i] == error, i
        for j, column in enumerate(ctx.columns):
            metric = column.split(".")[-1]
            if "." in column and metric in TRANSIENT_UNITS:
                _assert_close(values[i, j], one[j], metric, f"design {i} {column}")
                lifted += metric == "wheel_lift" and one[j] == 1.0
            else:
                np.testing.assert_allclose(values[i, j], one[j], rtol=RELATIVE, equal_nan=True, err_msg=column)
    if name == "transient-design":
        # the sample exercises the paths that matter: lane changes whose wheels lift (flagged) and windows
        # extended until the roll settles (a longer lane change than the manoeuvre's own)
        assert lifted >= n // 10
        lane_changes = [(end, duration) for kind, end, duration in windows if kind == "double_lane_change"]
        base = min(duration for _, duration in lane_changes)
        assert any(end > base + 1.0 for end, _ in lane_changes)


def test_weighted_history_weights_a_stack_row_by_row():
    rng = np.random.default_rng(5)
    records = rng.standard_normal((3, 1500))
    stacked = weighted_history(records, 2e-3, "Wk")
    for row, record in zip(stacked, records, strict=True):
        # the same transform of each row; 1e-13 of the record's scale leaves room for the FFT's rounding only
        np.testing.assert_allclose(row, weighted_history(record, 2e-3, "Wk"), rtol=0, atol=1e-13)
