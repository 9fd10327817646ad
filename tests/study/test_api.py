"""The Python API (study.run, study.run_batch, study.load_campaign, study.load_run): results, not exit codes;
exceptions for bad input and for runs that stop; the example of docs/architecture.md runs."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import study
from study.api import RunStopped
from study.execution.engine import AllDesignsFailed

ROOT = Path(__file__).resolve().parents[2]


def test_run_returns_the_results_and_a_second_run_computes_nothing(tiny_campaign, tmp_path):
    path = tiny_campaign(generations=2)
    first = study.run(path, out=tmp_path / "r", n_jobs=1, report=False, progress=None)
    assert isinstance(first, study.RunResults) and first.manifest["status"] == "finished"
    assert len(first.history) == 2 and len(first.pareto) > 0
    again = study.run(study.load_campaign(path), out=tmp_path / "r", resume=True, report=False, progress=None)
    assert again.manifest["evaluations_computed"] == 0
    assert again.pareto.equals(first.pareto)  # the same process, the same arrays: exact
    assert study.load_run(tmp_path / "r").manifest["generation"] == 2


def test_bad_input_is_an_exception_and_nothing_is_written(tiny_campaign, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(tiny_campaign().read_text().replace("seed = 3", "seed = -1"))
    with pytest.raises(study.CampaignError, match=r"bad\.toml.*seed"):
        study.run(bad, out=tmp_path / "r", n_jobs=2)
    with pytest.raises(study.CampaignError, match="n-jobs"):
        study.run(tiny_campaign(), out=tmp_path / "r", n_jobs=0)
    with pytest.raises(ValueError, match="progress"):
        study.run(tiny_campaign(), out=tmp_path / "r", progress="loud")
    assert not (tmp_path / "r").exists()


def test_a_run_that_stops_raises_and_one_where_every_design_fails_raises_after_its_results(
    tiny_campaign, tmp_path, monkeypatch
):
    import study.execution.vectorised
    from model.errors import UnstableSystem
    from study.campaign.design import DesignContext

    real = DesignContext._outputs
    failure = {"error": ValueError("a programming error")}

    def outputs(self, model):
        if model.prihps is not None:
            raise failure["error"]
        return real(self, model)

    monkeypatch.setattr(DesignContext, "_outputs", outputs)
    monkeypatch.setattr(study.execution.vectorised, "vectorisable", lambda ctx: False)
    with pytest.raises(RunStopped, match="ValueError: a programming error") as stopped:
        study.run(tiny_campaign(generations=1), out=tmp_path / "a", n_jobs=1, report=False, progress=None)
    assert isinstance(stopped.value.__cause__, ValueError) and stopped.value.logs == [tmp_path / "a" / "run.log"]
    assert json.loads((tmp_path / "a" / "manifest.json").read_text())["status"] == "stopped"
    failure["error"] = UnstableSystem("max Re(lambda) = 0.1 rad/s")
    with pytest.raises(AllDesignsFailed, match="every one of its 12 designs failed"):
        study.run(tiny_campaign(generations=1), out=tmp_path / "b", n_jobs=1, report=False, progress=None)
    assert study.load_run(tmp_path / "b").manifest["status"] == "finished"


def test_the_documented_example_runs():
    env = {**os.environ, "MPLBACKEND": "Agg"}
    out = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "plot_python_api.py")],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
        env=env,
    )
    assert out.returncode == 0, out.stderr
    assert "quick: " in out.stdout and "designs on the front after 2 generations" in out.stdout
    assert "hypervolume by generation:" in out.stdout
    assert "examples/plot_python_api.py" in (ROOT / "docs" / "architecture.md").read_text()
