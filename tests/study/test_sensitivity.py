"""Sensitivity studies (``kind = "sensitivity"``): the indices against closed forms (Ishigami, a linear model),
Morris's ranking of a function with known effects, the [sensitivity] table's validation, and a tiny study run
end to end, interrupted, resumed and reported."""

import json
import subprocess
import sys
import textwrap

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import study
from study import CampaignError, parse_campaign
from study.campaign.parse import DesignVariable
from study.campaign.sensitivity import SensitivitySpec, analyse, evaluations_needed, from_unit, sample, to_unit


def _spec(**kw) -> SensitivitySpec:
    return SensitivitySpec(**({"resamples": 100, "second_order": False, "seed": 7} | kw))


def _ishigami(x: np.ndarray, a: float = 7.0, b: float = 0.1) -> np.ndarray:
    return np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])


def _ishigami_indices(a: float = 7.0, b: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form first-order and total indices of the Ishigami function on [-pi, pi]^3."""
    v1 = 0.5 * (1.0 + b * np.pi**4 / 5.0) ** 2
    v2 = a**2 / 8.0
    v13 = b**2 * np.pi**8 * (1.0 / 18.0 - 1.0 / 50.0)
    variance = v1 + v2 + v13
    return np.array([v1, v2, 0.0]) / variance, np.array([v1 + v13, v2, v13]) / variance


def test_sobol_indices_of_the_ishigami_function_match_the_closed_form():
    variables = [DesignVariable(f"x{k}", -np.pi, np.pi) for k in range(3)]
    spec = _spec(samples=1024)
    xs = sample(spec, variables)
    assert xs.shape == (evaluations_needed(spec, 3), 3) == (1024 * 5, 3)
    frame, pairs = analyse(spec, variables, xs, _ishigami(xs))
    s1, st_ = _ishigami_indices()
    np.testing.assert_allclose(frame.S1, s1, atol=0.04)
    np.testing.assert_allclose(frame.ST, st_, atol=0.04)
    assert (frame.S1_conf < 0.1).all() and (frame.ST_conf < 0.1).all()
    assert list(frame.matters) == [True, True, True] and pairs.empty  # x3 acts only through its interaction


def test_sobol_indices_of_a_linear_model_are_its_shares_of_variance():
    """y = sum a_i x_i on a box: S1_i = ST_i = a_i^2 var(x_i) / sum_j a_j^2 var(x_j), no interactions (S2 = 0);
    a log-scaled variable is uniform in log10, as sampled."""
    variables = [DesignVariable("x0", 0.0, 1.0), DesignVariable("x1", 0.0, 2.0), DesignVariable("x2", 1e2, 1e4, "log")]
    spec = _spec(samples=512, second_order=True)
    xs = sample(spec, variables)
    y = 3.0 * xs[:, 0] + 1.0 * xs[:, 1] + 0.5 * np.log10(xs[:, 2])
    share = np.array([3.0**2 * 1.0, 1.0**2 * 4.0, 0.5**2 * 4.0]) / 12.0  # var of U(0, w) is w^2 / 12
    share /= share.sum()
    frame, pairs = analyse(spec, variables, xs, y)
    np.testing.assert_allclose(frame.S1, share, atol=0.03)
    np.testing.assert_allclose(frame.ST, share, atol=0.03)
    assert len(pairs) == 3
    np.testing.assert_allclose(pairs.S2, 0.0, atol=0.05)


def test_morris_ranks_the_variables_of_a_function_with_known_effects():
    """A linear function's elementary effects are its slopes times the sampled ranges, whatever the trajectory:
    mu* = (6, 2, 0), sigma = 0; an inert variable does not matter."""
    variables = [DesignVariable("x0", 1e2, 1e4, "log"), DesignVariable("x1", 0.0, 2.0), DesignVariable("x2", 0.0, 1.0)]
    spec = _spec(method="morris", samples=20, levels=4)
    xs = sample(spec, variables)
    assert xs.shape == (20 * 4, 3)
    y = 3.0 * np.log10(xs[:, 0]) + 1.0 * xs[:, 1]
    frame, _ = analyse(spec, variables, xs, y)
    np.testing.assert_allclose(frame.mu_star, [6.0, 2.0, 0.0], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(frame.sigma, 0.0, atol=1e-9)
    assert list(frame.matters) == [True, True, False]


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=2, max_size=2))
def test_the_unit_hypercube_maps_onto_the_box_and_back(u):
    variables = [DesignVariable("x0", 6.5e-11, 6.19e-10, "log"), DesignVariable("x1", -3.0, 5.0)]
    xs = from_unit(variables, np.array([u]))
    assert 6.5e-11 * (1 - 1e-12) <= xs[0, 0] <= 6.19e-10 * (1 + 1e-12) and -3.0 <= xs[0, 1] <= 5.0
    np.testing.assert_allclose(to_unit(variables, xs), [u], atol=1e-12)


def test_analyse_refuses_failed_points():
    variables = [DesignVariable("x0", 0.0, 1.0), DesignVariable("x1", 0.0, 1.0)]
    spec = _spec(samples=8)
    xs = sample(spec, variables)
    y = xs[:, 0].copy()
    y[3] = np.nan
    with pytest.raises(ValueError, match="1 of 32 outputs are not finite"):
        analyse(spec, variables, xs, y)


CAMPAIGN = """
[campaign]
name = "tiny-sensitivity"
kind = "sensitivity"
[base]
suspension = "apr_ihps"
start = "apr_ihps_original"
grid = {{ n_points = 300 }}
[variables]
C_a = {{ low = 6.5e-11, high = 6.19e-10, scale = "log" }}
Z_A = {{ low = 1e7, high = 2e9, scale = "log" }}
[sensitivity]
method = "sobol"
samples = 32
second_order = false
seed = 5
resamples = 100
indexes = ["R_I", "D_roll", "phi_static"]
[execution]
n_jobs = 1
[output]
directory = "{out}"
cache = false
"""

BAD = [
    ('method = "sobol"', 'method = "fast"', ["[sensitivity.method]", "'fast'", "'sobol'", "'morris'"]),
    ("samples = 32", "samples = 1000", ["[sensitivity.samples]", "= 1000", "power of 2", "512 or 1024"]),
    ("samples = 32", "samples = 1", ["[sensitivity.samples]", "[2, 1048576]"]),
    ('method = "sobol"', 'method = "morris"\nlevels = 5', ["[sensitivity.levels]", "= 5", "even"]),
    ("resamples = 100", "confidence = 1.5", ["[sensitivity.confidence]", "1.5", "(0.5, 1)"]),
    ("resamples = 100", "threshold = 0.0", ["[sensitivity.threshold]", "(0, 1)"]),
    ("resamples = 100", 'colour = "red"', ["[sensitivity.colour]", "not a known key", "method", "samples"]),
    ('"D_roll"', '"comfort"', ["[sensitivity.indexes]", "'comfort'", "R_I", "phi_static"]),
    ('"D_roll"', '"R_I"', ["[sensitivity.indexes]", "twice"]),
    ('"D_roll", "phi_static"', "3", ["[sensitivity.indexes]", "3"]),
    ("[execution]", "[algorithm]\npopulation = 8\n[execution]", ["[algorithm]", "does not apply", "[sensitivity]"]),
    ('kind = "sensitivity"', 'kind = "grid"', ["[variables.C_a.points]"]),
]


@pytest.mark.parametrize(("old", "new", "fragments"), BAD, ids=[f[0] for *_, f in BAD])
def test_bad_sensitivity_input_names_the_key_and_what_is_allowed(old, new, fragments):
    text = CAMPAIGN.format(out="OUT")
    assert old in text
    with pytest.raises(CampaignError) as info:
        parse_campaign(text.replace(old, new, 1), "bad.toml")
    message = str(info.value)
    assert message.startswith("bad.toml: ")
    for fragment in fragments:
        assert fragment in message, message


def test_a_sensitivity_table_in_an_optimisation_is_refused():
    text = CAMPAIGN.format(out="OUT").replace('kind = "sensitivity"', 'kind = "optimisation"')
    text = text.replace("[sensitivity]", '[[objectives]]\nindex = "R_I"\n[sensitivity]')
    with pytest.raises(CampaignError, match=r"\[sensitivity\.method\] belongs to kind = 'sensitivity'"):
        parse_campaign(text, "bad.toml")


def test_cli_exits_2_and_writes_nothing_on_bad_sensitivity_input(tmp_path):
    out = tmp_path / "out"
    bad = tmp_path / "bad.toml"
    bad.write_text(CAMPAIGN.format(out=out.as_posix()).replace("samples = 32", "samples = 1000"))
    proc = subprocess.run([sys.executable, "-m", "study", "run", str(bad)], capture_output=True, text=True)
    assert proc.returncode == 2
    assert str(bad) in proc.stderr and "[sensitivity.samples]" in proc.stderr and proc.stderr.count("\n") == 1
    assert not out.exists()


class Interrupted(RuntimeError):
    """Stands for a run stopped in its second batch."""


def test_a_sensitivity_study_runs_resumes_and_reports(tmp_path, monkeypatch):
    """32 base points of two variables: 128 evaluations, in two batches of at most 100. The first run stops in
    its second batch; the resumed one computes only that batch, and the report's indices are the analysis of the
    campaign's sample."""
    from study.execution import drivers, parallel

    monkeypatch.setattr(drivers, "GRID_BATCH", 100)

    out = tmp_path / "run"
    path = tmp_path / "tiny-sensitivity.toml"
    path.write_text(textwrap.dedent(CAMPAIGN.format(out=out.as_posix())))
    real, calls = parallel.evaluate_chunk, []

    def stop_in_the_second_batch(*args):
        calls.append(len(args[2]))
        if len(calls) == 2:
            raise Interrupted("stopped")
        return real(*args)

    monkeypatch.setattr(parallel, "evaluate_chunk", stop_in_the_second_batch)
    with pytest.raises(study.RunStopped, match="Interrupted: stopped"):
        study.run(path, n_jobs=1, report=False, progress=None)
    assert calls == [100, 28]
    assert json.loads((out / "manifest.json").read_text())["status"] == "stopped"
    monkeypatch.setattr(parallel, "evaluate_chunk", real)

    results = study.run(path, n_jobs=1, progress=None)
    m = results.manifest
    assert m["status"] == "finished" and m["kind"] == "sensitivity" and m["seed"] == 5
    assert (m["evaluations_cached"], m["evaluations_computed"], m["evaluations_failed"]) == (100, 28, 0)
    report = out / "report"
    assert (report / "report.pdf").stat().st_size > 0
    assert sorted(p.name for p in report.glob("*.png")) == [
        "01-verdict.png",
        "02-indices-1.png",
        "03-indices-table-1.png",
    ]
    indices = pd.read_csv(report / "data" / "indices.csv")
    campaign = study.load_campaign(path)
    evaluations = results.evaluations
    xs = sample(campaign.sensitivity, campaign.variables)
    np.testing.assert_allclose(evaluations[["C_a", "Z_A"]].to_numpy(), xs, rtol=1e-12)
    for index in ("R_I", "D_roll", "phi_static"):
        expected, _ = analyse(campaign.sensitivity, campaign.variables, xs, evaluations[index].to_numpy())
        got = indices[indices["index"] == index]
        np.testing.assert_allclose(got.ST, expected.ST, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(got.S1, expected.S1, rtol=1e-9, atol=1e-12)
    roll = indices[indices["index"] == "phi_static"].set_index("variable")
    assert roll.loc["C_a", "ST"] > 0.9 and not roll.loc["Z_A", "matters"]  # a valve does not set the steady roll
