"""The narrow failure contract: only the model's domain exceptions make a design failed (NaN outputs, the
message kept, infeasible through an explicit constraint); anything else stops the run and is never cached; a
run where every design fails exits non-zero; feasibility is the same rule for every study kind."""

import json

import numpy as np
import pytest

import study.execution.vectorised
from model.errors import NoEquilibrium, UnstableSystem
from study import load_campaign, load_run
from study.campaign.design import BaseConfig, DesignContext
from study.campaign.plan import plan_batch
from study.cli import main
from study.common.scoring import FAILED, ResolvedBound, Scoring
from study.execution.store import ResultStore


def _run(path, out, *extra):
    return main(["run", str(path), "--out", str(out), "--no-progress", "--no-report", *extra])


@pytest.fixture
def patch_outputs(monkeypatch):
    """Put ``fail(model) -> exception or None`` before DesignContext._outputs for the designs (the ACS reference,
    which has no PR-IHPS, is left alone)."""

    def install(fail):
        real = DesignContext._outputs

        def outputs(self, model):
            error = fail(model) if model.prihps is not None else None
            if error is not None:
                raise error
            return real(self, model)

        monkeypatch.setattr(DesignContext, "_outputs", outputs)
        monkeypatch.setattr(
            study.execution.vectorised, "vectorisable", lambda ctx: False
        )  # every design through _outputs

    return install


def test_a_programming_error_stops_the_run_and_nothing_is_cached(tiny_campaign, tmp_path, patch_outputs, capsys):
    # a numpy shape error is a ValueError, but not a failed design
    patch_outputs(lambda m: ValueError("operands could not be broadcast together with shapes (7,) (4,)"))
    status = _run(tiny_campaign(generations=2), tmp_path / "r", "--cache", str(tmp_path / "cache"))
    err = capsys.readouterr().err
    assert status == 1
    assert "ValueError: operands could not be broadcast" in err and "run.log" in err and "Traceback" not in err
    assert "while evaluating the design" in (tmp_path / "r" / "run.log").read_text()
    assert "Traceback" in (tmp_path / "r" / "run.log").read_text()
    m = json.loads((tmp_path / "r" / "manifest.json").read_text())
    assert m["status"] == "stopped" and "ValueError" in m["reason"]
    cache_dirs = [d for d in (tmp_path / "cache").iterdir() if d.is_dir()]
    columns = DesignContext(load_campaign(tiny_campaign()).base, ("C_a", "Z_A", "Z_H", "Z_R")).columns
    assert all(len(ResultStore(d, 4, columns)) == 0 for d in [*cache_dirs, tmp_path / "r" / "store"])


def test_a_run_where_every_design_fails_exits_non_zero_naming_the_commonest_error(
    tiny_campaign, tmp_path, patch_outputs, capsys
):
    patch_outputs(lambda m: UnstableSystem("max Re(lambda) = 0.1 rad/s"))
    status = _run(tiny_campaign(generations=2), tmp_path / "r")
    err = capsys.readouterr().err
    assert status == 3
    assert "every one of its 24 designs failed" in err and "UnstableSystem: max Re(lambda) = 0.1 rad/s" in err
    ev = load_run(tmp_path / "r").evaluations  # the results are still written
    assert (ev.error != "").all() and not ev.feasible.any() and ev.R_I.isna().all()


def test_a_generation_where_most_designs_fail_is_flagged(tiny_campaign, tmp_path, patch_outputs, capsys):
    patch_outputs(lambda m: NoEquilibrium("no roll equilibrium") if m.prihps.head_valve < 1e9 else None)
    main(["run", str(tiny_campaign(generations=1)), "--out", str(tmp_path / "r"), "--no-report", "--no-progress"])
    err = capsys.readouterr().err
    ev = load_run(tmp_path / "r").evaluations
    share = (ev.error != "").mean()
    assert share > 0.5, "the test needs most designs to fail"
    assert f"FAILED {share:.0%} (most designs fail)" in err
    assert f"WARNING: generation 1: {share:.0%} of the designs failed" in (tmp_path / "r" / "run.log").read_text()


def test_failed_designs_are_infeasible_through_a_constraint_not_a_huge_objective():
    scoring = Scoring(("a", "b", "c"), ("a", "b"), (1.0, -1.0), [ResolvedBound("c", "upper", 2.0)])
    values = np.array([[1.0, 5.0, 1.0], [np.nan, np.nan, np.nan], [3.0, 4.0, np.nan], [2.0, 7.0, 3.0]])
    errors = ["", "UnstableSystem: x", "", ""]
    f, g = scoring.optimiser_arrays(values, errors)
    # objectives stay finite and within the range of the evaluated ones (the maximised b is negated)
    assert np.isfinite(f).all() and f.max() <= 3.0 and f.min() >= -7.0
    np.testing.assert_array_equal(f[0], [1.0, -5.0])
    # the last constraint says whether the design was evaluated (finite objectives and constrained outputs)
    np.testing.assert_array_equal(g[:, -1], [0.0, FAILED, FAILED, 0.0])
    np.testing.assert_allclose(g[:, 0], [-0.5, 0.0, 0.0, 0.5])
    np.testing.assert_array_equal(scoring.feasible(values, errors), [True, False, False, False])


def test_an_accumulator_bottoming_out_is_a_failed_design_with_its_message():
    ctx = DesignContext(BaseConfig(grid={"n_points": 300}), ("C_a",))
    values, error = ctx.evaluate(np.array([1e-12]))
    assert error.startswith("AccumulatorBottomedOut") and np.isnan(values).all()


def test_a_grid_study_of_an_acs_is_feasible_although_c_a_is_nan(tmp_path):
    path = tmp_path / "acs.toml"
    path.write_text(
        "[campaign]\nname = 'acs-grid'\nkind = 'grid'\n[base]\nsuspension = 'acs'\nstart = 'acs'\n"
        "grid = { n_points = 300 }\n[variables]\nk_arb_front = { low = 1e4, high = 5e4, points = 3 }\n"
        f"[output]\ndirectory = '{(tmp_path / 'r').as_posix()}'\ncache = false\n"
    )
    assert _run(path, tmp_path / "r") == 0
    ev = load_run(tmp_path / "r").evaluations
    assert ev.C_a.isna().all() and ev.feasible.all() and len(ev) == 3


def test_the_manifest_is_updated_as_the_run_goes(tiny_campaign, tmp_path):
    from study.execution.engine import Run, execute
    from study.execution.observers import Observer, default_observers
    from study.execution.parallel import Executor

    seen = []

    class Probe(Observer):  # the run's observers receive frozen records; this one reads what they wrote
        def step(self, record):
            assert not record.population.flags.writeable
            seen.append(json.loads((self.info.directory / "manifest.json").read_text())["evaluations_computed"])

    plan = plan_batch([tiny_campaign(generations=3)], out=tmp_path / "r", per_campaign_out=False, cache=False)
    run = Run(plan.runs[0], {}, [*default_observers(), Probe()])
    with Executor(1) as executor:
        execute([run], executor)
    assert seen == [12, 24, 36]
