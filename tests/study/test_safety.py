"""Run directories that cannot be turned against the user, and recovery from every damaged file: real files and
real processes (symbolic links planted in a run directory, SIGKILL mid-write, damaged metadata)."""

import json
import os
import shutil
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from study.common.results import effective_status
from study.common.safety import lock_is_held

from .test_engine import _foreground_sigint, manifest, run_cli


def cli(*args):
    """``python -m study ARGS`` as given (run_cli adds run's options)."""
    return subprocess.run([sys.executable, "-m", "study", *map(str, args)], capture_output=True, text=True)


def _assert_one_line(proc, status, *needles):
    assert proc.returncode == status, (proc.returncode, proc.stderr)
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    for needle in needles:
        assert needle in proc.stderr, (needle, proc.stderr)


# ----- Ctrl-C while worker processes start ----------------------------------------------------------------------
_HELD_BACK = """
import os, signal, subprocess, sys, time
from study.common.safety import sigint_ignored
signal.signal(signal.SIGINT, signal.default_int_handler)
ended = False
try:
    with sigint_ignored():
        child = subprocess.run(
            [sys.executable, "-c", "import signal; print(signal.getsignal(signal.SIGINT) == signal.SIG_IGN)"],
            capture_output=True, text=True,
        )
        os.kill(os.getpid(), signal.SIGINT)  # the terminal's Ctrl-C, pressed while the workers start
        time.sleep(0.2)
        ended = True
except KeyboardInterrupt:
    print("child ignores:", child.stdout.strip(), "| block ended:", ended, "| raised after it")
else:
    print("the Ctrl-C was lost")
"""


@pytest.mark.skipif(
    not sys.platform.startswith("linux"), reason="a blocked signal stays pending while ignored on Linux"
)
def test_a_ctrl_c_while_workers_start_is_held_back_not_lost_and_the_workers_ignore_it():
    proc = subprocess.run([sys.executable, "-c", _HELD_BACK], capture_output=True, text=True, timeout=60)
    assert proc.stdout.strip() == "child ignores: True | block ended: True | raised after it", proc


# ----- symbolic links ------------------------------------------------------------------------------------------
def test_a_report_directory_linked_elsewhere_is_refused_and_the_target_untouched(run_copy, tmp_path):
    run, _ = run_copy
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "photo.png").write_bytes(b"not a report page")
    (run / "report").symlink_to(elsewhere)
    proc = cli("report", run)
    _assert_one_line(proc, 2, str(run / "report"), "symbolic link")
    assert [p.name for p in elsewhere.iterdir()] == ["photo.png"]
    assert (elsewhere / "photo.png").read_bytes() == b"not a report page"


def test_a_lock_link_in_an_empty_out_is_refused_and_its_target_kept(tiny_campaign, tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    out = tmp_path / "out"
    out.mkdir()
    (out / ".lock").symlink_to(victim)
    proc = run_cli("run", tiny_campaign(generations=1), "--out", out, "--no-cache", check=False)
    _assert_one_line(proc, 2, str(out / ".lock"), "symbolic link")
    assert victim.read_text() == "precious\n"
    assert sorted(p.name for p in out.iterdir()) == [".lock"]


@pytest.mark.parametrize("name", ["run.log", "store", "manifest.json"])
def test_a_link_inside_a_run_directory_is_refused_before_anything_is_written(run_copy, tmp_path, name):
    run, campaign = run_copy
    victim = tmp_path / "victim"
    if (run / name).is_dir():
        shutil.move(run / name, victim)
    else:
        victim.write_bytes((run / name).read_bytes())
        (run / name).unlink()
    (run / name).symlink_to(victim)
    before = {p: p.stat().st_mtime_ns for p in [victim, *victim.rglob("*")]}
    proc = run_cli("run", campaign, "--out", run, "--no-cache", check=False)
    _assert_one_line(proc, 2, str(run / name), "symbolic link")
    assert {p: p.stat().st_mtime_ns for p in [victim, *victim.rglob("*")]} == before


def test_a_link_inside_a_cache_namespace_is_refused(tiny_campaign, tmp_path):
    path = tiny_campaign(generations=1)
    run_cli("run", path, "--out", tmp_path / "a", "--cache", tmp_path / "cache")
    namespace = next(d for d in (tmp_path / "cache").iterdir() if d.is_dir())
    segment = next(namespace.glob("*.seg"))
    victim = tmp_path / "victim.seg"
    shutil.move(segment, victim)
    segment.symlink_to(victim)
    proc = run_cli("run", path, "--out", tmp_path / "b", "--cache", tmp_path / "cache", check=False)
    _assert_one_line(proc, 2, str(segment), "symbolic link")
    assert not (tmp_path / "b").exists()


def test_a_compare_out_holding_a_link_is_refused_and_the_target_untouched(run_copy, tmp_path):
    run, _ = run_copy
    elsewhere, out = tmp_path / "elsewhere", tmp_path / "cmp"
    elsewhere.mkdir()
    out.mkdir()
    (out / "data").symlink_to(elsewhere)
    _assert_one_line(cli("compare", run, "--out", out), 2, str(out / "data"), "symbolic link")
    assert not list(elsewhere.iterdir())


# ----- where files go, and with which permissions --------------------------------------------------------------
def test_out_wins_over_the_files_cache_unless_cache_is_given(tiny_campaign, tmp_path):
    path = tiny_campaign(generations=1)  # its [output] cache is tmp_path/cache
    run_cli("run", path, "--out", tmp_path / "a")
    assert not (tmp_path / "cache").exists()
    run_cli("run", path, "--out", tmp_path / "b", "--cache", tmp_path / "mine")
    assert any((tmp_path / "mine").iterdir()) and not (tmp_path / "cache").exists()


@pytest.mark.parametrize(("umask", "mode", "report"), [(0o022, 0o644, False), (0o027, 0o640, True)])
def test_files_get_the_users_umask(tiny_campaign, tmp_path, umask, mode, report):
    out = tmp_path / "a"
    args = ["run", str(tiny_campaign(generations=1)), "--out", str(out), "--no-cache", "--no-progress"]
    args += [] if report else ["--no-report"]  # the report's files once: drawing it costs more than the run
    proc = subprocess.run(
        [sys.executable, "-m", "study", *args],
        capture_output=True,
        text=True,
        preexec_fn=lambda: os.umask(umask),
    )
    assert proc.returncode == 0, proc.stderr
    for name in ("manifest.json", "checkpoint.json", "history.csv", "evaluations.csv", "pareto.csv", "run.log"):
        assert stat.S_IMODE((out / name).stat().st_mode) == mode, name
    if report:
        assert stat.S_IMODE((out / "report" / "report.pdf").stat().st_mode) == mode


# ----- kill -9: temporary files and stale statuses -------------------------------------------------------------
KILLED_WRITER = """
import os, sys, time
import study.common.atomic
os.replace = lambda *a: time.sleep(600)  # the rename never comes: the process is killed with its .tmp written
study.common.atomic.write_text(sys.argv[1], "x" * 1000)
"""


def _killed_mid_write(target: Path) -> None:
    """A real process writes ``target`` atomically and is killed (SIGKILL) between its write and its rename."""
    proc = subprocess.Popen([sys.executable, "-c", KILLED_WRITER, str(target)])
    try:
        deadline = time.time() + 60
        while time.time() < deadline and not list(target.parent.glob(f".{target.name}.*.tmp")):
            time.sleep(0.02)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    assert list(target.parent.glob(f".{target.name}.*.tmp"))


def test_temporary_files_left_by_a_kill_are_cleaned_by_the_next_run(run_copy):
    run, campaign = run_copy
    _killed_mid_write(run / "manifest.json")
    _killed_mid_write(run / "store" / "meta.json")
    run_cli("run", campaign, "--out", run, "--no-cache")
    assert not [p for p in run.rglob(".*") if p.name != ".lock"], list(run.rglob(".*"))
    assert manifest(run)["status"] == "finished"


def test_a_directory_holding_only_a_killed_writes_leftover_takes_a_new_run(tiny_campaign, tmp_path):
    out = tmp_path / "a"
    out.mkdir()
    _killed_mid_write(out / "manifest.json")
    run_cli("run", tiny_campaign(generations=1), "--out", out, "--no-cache")
    assert manifest(out)["status"] == "finished" and not list(out.glob("*.tmp"))


def test_a_killed_runs_status_running_is_stale_and_reported_when_continued(tiny_campaign, tmp_path):
    out = tmp_path / "a"
    path = tiny_campaign(population=16, generations=60)
    proc = subprocess.Popen(
        [sys.executable, "-m", "study", "run", str(path), "--out", str(out), "--no-cache", "--no-progress"],
        stderr=subprocess.DEVNULL,
        preexec_fn=_foreground_sigint,
    )
    try:
        deadline = time.time() + 120
        while time.time() < deadline and not (out / "checkpoint.json").exists():
            time.sleep(0.02)
        assert manifest(out)["status"] == "running"
        assert lock_is_held(out) and effective_status(out, manifest(out))[0] == "running"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    assert manifest(out)["status"] == "running"  # what the killed process left
    status, reason = effective_status(out, manifest(out))
    assert status == "interrupted" and "stale" in reason
    again = run_cli("run", path, "--out", out, "--no-cache", check=False)
    assert again.returncode == 0, again.stderr
    assert "was killed" in again.stderr and "was killed" in (out / "run.log").read_text()
    assert manifest(out)["status"] == "finished"


def test_an_interrupted_replay_of_a_finished_run_keeps_it_finished(run_copy):
    run, campaign = run_copy
    before = (run / "manifest.json").read_text()
    proc = subprocess.Popen(
        [sys.executable, "-m", "study", "run", str(campaign), "--out", str(run), "--no-cache", "--no-progress"],
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_foreground_sigint,
    )
    deadline = time.time() + 60
    while time.time() < deadline and json.loads((run / "manifest.json").read_text()).get("ended"):
        time.sleep(0.01)  # until the replay has written "running"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    if proc.returncode == 0:  # the replay won the race (it takes a fraction of a second): nothing to check
        pytest.skip("the replay finished before the Ctrl-C")
    assert proc.returncode == 130 and "Traceback" not in err, err
    assert manifest(run)["status"] == "finished" and (run / "manifest.json").read_text() == before


# ----- damaged metadata ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("damage", [b"", b"\x00\xff garbage", b'{"format": 1'])
def test_a_damaged_cache_meta_is_rebuilt_from_its_records_and_reported(tiny_campaign, tmp_path, damage):
    path = tiny_campaign(generations=2)
    cache = ("--cache", tmp_path / "cache")
    run_cli("run", path, "--out", tmp_path / "a", *cache)
    namespace = next(d for d in (tmp_path / "cache").iterdir() if d.is_dir())
    (namespace / "meta.json").write_bytes(damage)
    proc = run_cli("run", path, "--out", tmp_path / "b", *cache, check=False)
    assert proc.returncode == 0, proc.stderr
    warnings = [line for line in proc.stderr.splitlines() if "damaged store metadata" in line]
    assert len(warnings) == 1 and str(namespace / "meta.json") in warnings[0]
    assert "damaged store metadata" in (tmp_path / "b" / "run.log").read_text()
    assert manifest(tmp_path / "b")["evaluations_computed"] == 0  # every record was valid: all kept
    assert json.loads((namespace / "meta.json").read_text())["namespace"] == namespace.name
    assert (tmp_path / "a" / "pareto.csv").read_bytes() == (tmp_path / "b" / "pareto.csv").read_bytes()


@pytest.mark.parametrize("damage", [b"", b"[1, 2]"])
def test_a_damaged_run_store_meta_is_recovered_on_resume(run_copy, damage):
    run, campaign = run_copy
    front = (run / "pareto.csv").read_bytes()
    (run / "store" / "meta.json").write_bytes(damage)
    proc = run_cli("run", campaign, "--out", run, "--no-cache", check=False)
    assert proc.returncode == 0, proc.stderr
    assert "damaged store metadata" in proc.stderr and "damaged store metadata" in (run / "run.log").read_text()
    assert manifest(run)["evaluations_computed"] == 0 and (run / "pareto.csv").read_bytes() == front


@pytest.mark.parametrize("name", ["manifest.json", "checkpoint.json", "store/meta.json"])
def test_no_damage_leaves_a_directory_that_restart_refuses(run_copy, name):
    run, campaign = run_copy
    (run / name).write_bytes(b"\x89garbage\xff")
    first = run_cli("run", campaign, "--out", run, "--no-cache", check=False)
    if first.returncode != 0:
        _assert_one_line(first, 2, "--restart")
    again = run_cli("run", campaign, "--out", run, "--no-cache", "--restart", check=False)
    assert again.returncode == 0, again.stderr
    assert manifest(run)["status"] == "finished"


def test_the_pyarrow_bound_excludes_the_releases_with_the_deserialisation_cve():
    """CVE-2023-47248 (arbitrary code on reading an IPC, Feather or Parquet file) affects pyarrow 0.14.0-14.0.0;
    14.0.1 fixed it."""
    import tomllib
    from importlib.metadata import version

    from packaging.requirements import Requirement

    project = tomllib.loads((Path(__file__).parents[2] / "pyproject.toml").read_text())["project"]
    (spec,) = [Requirement(r).specifier for r in project["dependencies"] if Requirement(r).name == "pyarrow"]
    assert not any(spec.contains(v) for v in ("0.14.0", "1.0.1", "13.0.0", "14.0.0"))
    assert spec.contains("14.0.1") and spec.contains(version("pyarrow"))
