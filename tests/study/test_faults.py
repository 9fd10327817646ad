"""Faults of loky workers, with real processes: a worker killed with SIGKILL costs nothing but time (its
generation goes again to a fresh pool, and the front is the one of an uninterrupted n_jobs=1 run), a stalled
worker (SIGSTOP) ends the run after the chunk timeout with one line naming the resume command, and the resume
gives the same front. Every wait is bounded and every process started here is stopped here."""

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from .test_cluster import _generation, _slow_campaign, _wait_for
from .test_engine import _descendants, manifest, run_cli


def _loky_workers(pid):
    """The loky worker processes below ``pid`` (not loky's resource tracker)."""
    out = []
    for child in _descendants(pid):
        with contextlib.suppress(OSError):
            if b"popen_loky" in Path(f"/proc/{child}/cmdline").read_bytes():
                out.append(child)
    return out


def _start(path, out, *extra):
    return subprocess.Popen(
        [sys.executable, "-m", "study", "run", str(path), "--out", str(out), "--no-progress", "--no-report", *extra],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


@pytest.mark.slow
def test_a_killed_loky_worker_costs_only_time_and_gives_the_same_front(tiny_campaign, tmp_path):
    path = _slow_campaign(tiny_campaign, tmp_path)
    run_cli("run", path, "--out", tmp_path / "reference", "--n-jobs", "1")
    out = tmp_path / "killed"
    proc = _start(path, out, "--n-jobs", "2")
    try:
        _wait_for(lambda: _generation(out) >= 3 or proc.poll() is not None, 120, "generation 3")
        workers = _loky_workers(proc.pid)
        assert proc.poll() is None and len(workers) == 2, "the run finished before a worker could be killed"
        killed_at = _generation(out)
        os.kill(workers[0], signal.SIGKILL)
        _, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    assert killed_at < 30
    m = manifest(out)
    assert m["status"] == "finished" and m["evaluations_computed"] == 32 * 30
    assert (tmp_path / "reference" / "pareto.csv").read_bytes() == (out / "pareto.csv").read_bytes()
    assert (tmp_path / "reference" / "evaluations.csv").read_bytes() == (out / "evaluations.csv").read_bytes()


BRAKING = """
[[manoeuvres]]
name = "brake"
kind = "braking"
peak_deceleration = 6.865
ramp_time = 0.3
hold_time = 1.0
"""


@pytest.mark.slow
def test_a_stalled_loky_worker_ends_the_run_after_the_chunk_timeout_and_the_resume_finishes_it(tiny_campaign, tmp_path):
    # a transient manoeuvre makes the evaluations expensive: every generation waits for the workers (cheap ones
    # would be evaluated in the parent while workers still start, and a worker stopped before it started would
    # stall nothing)
    path = _slow_campaign(tiny_campaign, tmp_path, generations=6)
    text = path.read_text().replace("[[objectives]]", BRAKING + "\n[[objectives]]", 1)
    path.write_text(text.replace("population = 32", "population = 8"))
    out = tmp_path / "stalled"
    proc = _start(path, out, "--n-jobs", "2", "--chunk-timeout", "15")
    workers = []
    try:
        _wait_for(lambda: _generation(out) >= 2 or proc.poll() is not None, 120, "generation 2")
        workers = _loky_workers(proc.pid)
        assert proc.poll() is None and len(workers) == 2
        # both: a worker stopped while idle takes no chunk (loky gives them all to the other, which is no hang);
        # one stopped while it holds a chunk is this case
        for pid in workers:
            os.kill(pid, signal.SIGSTOP)
        started = time.time()
        _, err = proc.communicate(timeout=120)
        waited = time.time() - started
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for pid in workers:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGCONT)
    assert proc.returncode == 1, err
    lines = [line for line in err.splitlines() if line.strip() and not line.startswith("tiny: generation")]
    assert len(lines) == 1 and "did not come back within 15 s" in lines[0] and "--resume" in lines[0], err
    assert 15 <= waited < 60
    assert manifest(out)["status"] == "stopped"
    _wait_for(lambda: not any(Path(f"/proc/{pid}").exists() for pid in workers), 10, "the workers to end")
    # the command it names continues the run; its front is the uninterrupted run's
    resumed = run_cli("run", path, "--out", out, "--n-jobs", "2", "--resume")
    assert resumed.returncode == 0 and manifest(out)["status"] == "finished"
    run_cli("run", path, "--out", tmp_path / "reference", "--n-jobs", "1")
    assert (tmp_path / "reference" / "pareto.csv").read_bytes() == (out / "pareto.csv").read_bytes()
