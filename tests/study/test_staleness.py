"""Staleness is derived: the cache namespace and the run key follow the model's source, the library versions
and the resolved base parameters; a changed key stops a resume (exit 2, naming what changed) however often it
is tried; a report of a run made by another model says so."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

from study import parse_campaign
from study.campaign.design import DesignContext
from study.common.provenance import model_source_hash

from .test_engine import manifest

MODEL_DIR = Path(__file__).resolve().parents[2] / "model"


def _context(text):
    c = parse_campaign(text, "x.toml")
    return DesignContext(c.base, c.variable_names)


BASE = "[campaign]\nname = 't'\nkind = 'nsga2'\n[base]\n{base}\n[variables]\nZ_A = {{ low = 1e7, high = 1e9 }}\n"
BASE += "[[objectives]]\nindex = 'R_I'\n"


def test_the_namespace_follows_the_resolved_base_not_its_spelling():
    implicit = _context(BASE.format(base="grid = {}"))
    explicit = _context(
        BASE.format(
            base="grid = { f_min = 0.5, f_max = 80.0, n_points = 1200, spacing = 'log' }\nroad_class = 'B'\n"
            "speed_kmh = 50\nvehicle = { tyre_rate = 3.7e5 }"
        )
    )
    assert implicit.fingerprint() == explicit.fingerprint()
    assert implicit.key() == explicit.key()
    other = _context(BASE.format(base="vehicle = { tyre_rate = 3.8e5 }"))
    assert other.fingerprint() != implicit.fingerprint()
    assert (
        other.key()["base"] != implicit.key()["base"] and other.key()["model_source"] == implicit.key()["model_source"]
    )


def _modified_model(tmp_path):
    """A copy of the model package with another default tyre stiffness (MODEL_VERSION unchanged)."""
    root = tmp_path / "modified"
    shutil.copytree(MODEL_DIR, root / "model", ignore=shutil.ignore_patterns("__pycache__"))
    vehicle = root / "model" / "vehicle.py"
    text = vehicle.read_text()
    assert "quantity(3.7e5," in text
    vehicle.write_text(text.replace("quantity(3.7e5,", "quantity(3.8e5,"))
    return root


def _cli(args, cwd, pythonpath=None):
    env = dict(os.environ)
    if pythonpath is not None:
        env["PYTHONPATH"] = str(pythonpath)
    return subprocess.run(
        [sys.executable, "-m", "study", *map(str, args), "--no-progress", "--no-report"],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=env,
        check=False,
    )


def test_a_model_change_without_a_version_bump_changes_the_namespace_and_stops_a_resume(tiny_campaign, tmp_path):
    modified = _modified_model(tmp_path)
    work = tmp_path / "work"
    work.mkdir()  # the subprocesses run here, so that `import model` finds the copy first
    probe = subprocess.run(
        [
            sys.executable,
            "-c",
            "import model, study.common.provenance as p; print(model.__file__, p.model_source_hash())",
        ],
        capture_output=True,
        text=True,
        cwd=work,
        env=dict(os.environ, PYTHONPATH=str(modified)),
        check=True,
    ).stdout.split()
    assert probe[0].startswith(str(modified)) and probe[1] != model_source_hash()

    path = tiny_campaign(generations=2)
    first = _cli(["run", path, "--out", tmp_path / "r"], work)
    assert first.returncode == 0, first.stderr
    old = manifest(tmp_path / "r")
    # the same campaign and cache under the modified model: a new namespace, everything computed again
    fresh = _cli(["run", path, "--out", tmp_path / "fresh"], work, modified)
    assert fresh.returncode == 0, fresh.stderr
    new = manifest(tmp_path / "fresh")
    assert new["namespace"] != old["namespace"] and new["evaluations_computed"] == 24
    assert new["model_version"] == old["model_version"]
    # resuming the old run under the modified model is refused, naming what changed, every time it is tried
    for _ in range(2):
        again = _cli(["run", path, "--out", tmp_path / "r", "--resume"], work, modified)
        assert again.returncode == 2, again.stderr
        assert "the model's source code" in again.stderr and old["key"]["model_source"] in again.stderr
        assert manifest(tmp_path / "r") == old
    # --restart starts it over in place under the new model
    restarted = _cli(["run", path, "--out", tmp_path / "r", "--restart"], work, modified)
    assert restarted.returncode == 0, restarted.stderr
    assert manifest(tmp_path / "r")["namespace"] == new["namespace"]
    # a report of the new run under the original model says it was made by another model
    report = subprocess.run(
        [
            sys.executable,
            "-c",
            f"import study; print(study.load_run({str(tmp_path / 'r')!r}).manifest['model_warning'])",
        ],
        capture_output=True,
        text=True,
        cwd=work,
        check=True,
    ).stdout
    assert "another model" in report and new["key"]["model_source"][:12] in report
    assert (
        subprocess.run(
            [sys.executable, "-m", "study", "report", str(tmp_path / "r")], cwd=work, capture_output=True, check=False
        ).returncode
        == 0
    )


def test_a_failed_replay_check_fails_again_on_every_resume(tiny_campaign, tmp_path):
    path = tiny_campaign(generations=3)
    assert _cli(["run", path, "--out", tmp_path / "r"], tmp_path).returncode == 0
    checkpoint = tmp_path / "r" / "checkpoint.json"
    record = json.loads(checkpoint.read_text())
    record["populations"][2] = "0" * 16  # as if generation 3 had given another population
    checkpoint.write_text(json.dumps(record))
    for _ in range(2):
        proc = _cli(["run", path, "--out", tmp_path / "r", "--resume"], tmp_path)
        assert proc.returncode == 2 and "replaying generation 3 gave another population" in proc.stderr
        assert json.loads(checkpoint.read_text()) == record


def test_the_evaluation_code_in_study_is_part_of_the_key(tmp_path):
    """The study modules that evaluate a design are found by parsing imports from campaign/design.py and
    execution/vectorised.py: a change in one of them (here campaign/scenarios.py, which aggregates) changes the
    hash; a change in a module they do not import (the report's pages) does not."""
    from study.common.provenance import evaluation_modules, evaluation_source_hash

    modules = set(evaluation_modules())
    assert {"campaign/design.py", "execution/vectorised.py", "campaign/scenarios.py", "campaign/__init__.py"} <= modules
    assert {"common/provenance.py", "__init__.py"} <= modules  # design imports provenance; every package's init
    assert not {"report/pages.py", "cli.py", "execution/engine.py"} & modules
    copy = tmp_path / "study"
    shutil.copytree(MODEL_DIR.parent / "study", copy, ignore=shutil.ignore_patterns("__pycache__"))
    before = evaluation_source_hash(str(copy))
    (copy / "report" / "pages.py").write_text((copy / "report" / "pages.py").read_text() + "\n# cosmetic\n")
    assert evaluation_source_hash.__wrapped__(str(copy)) == before
    scenarios = copy / "campaign" / "scenarios.py"
    scenarios.write_text(scenarios.read_text() + "\n# an aggregate fixed\n")
    assert evaluation_source_hash.__wrapped__(str(copy)) != before
