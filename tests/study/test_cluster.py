"""Faults with real processes: a `dask scheduler` and `dask worker`s on 127.0.0.1, killed with SIGKILL; Ctrl-C of
a loky run. Every wait is bounded and every process started here is stopped here."""

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from .test_engine import _foreground_sigint, manifest, run_cli

DASK = str(Path(sys.executable).with_name("dask"))
WORKER_OPTIONS = ("--nthreads", "1", "--no-nanny", "--no-dashboard", "--host", "127.0.0.1", "--death-timeout", "20")
BLAS_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for(predicate, timeout, what):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if predicate():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def _port_open(port):
    with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", port), timeout=0.5):
        return True
    return False


class Cluster:
    """A scheduler and ``n`` workers (no nanny: a killed worker stays dead); workers get no BLAS variables,
    so that limiting their threads is up to the study."""

    def __init__(self, n_workers):
        self.port = _free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        env = {k: v for k, v in os.environ.items() if k not in BLAS_VARS}
        self.scheduler = subprocess.Popen(
            [DASK, "scheduler", "--host", "127.0.0.1", "--port", str(self.port), "--no-dashboard"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            env=env,
        )
        self.workers = []
        _wait_for(lambda: _port_open(self.port), 30, "the scheduler")
        for _ in range(n_workers):
            self.workers.append(
                subprocess.Popen(
                    [DASK, "worker", self.address, *WORKER_OPTIONS],
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                    env=env,
                )
            )
        if n_workers:
            from dask.distributed import Client

            with Client(self.address, timeout="20s", set_as_default=False) as client:
                client.wait_for_workers(n_workers, timeout=60)

    def stop(self):
        for p in [*self.workers, self.scheduler]:
            if p.poll() is None:
                p.kill()
            p.wait(timeout=30)


@pytest.fixture
def cluster():
    made = []

    def start(n_workers):
        made.append(Cluster(n_workers))
        return made[-1]

    yield start
    for c in made:
        c.stop()


def _dask(c):
    return ["--backend", "dask", "--scheduler", c.address, "--no-progress", "--no-report"]


def _start_on(c, path, out):
    """``python -m study run path --out out`` on the cluster ``c``, started (stderr piped, as text)."""
    return subprocess.Popen(
        [sys.executable, "-m", "study", "run", str(path), "--out", str(out), *_dask(c)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def _run_losing_a_worker(path, out, c, generation, timeout):
    """Run ``path`` on the cluster ``c``, kill its first worker with SIGKILL once the checkpoint reaches
    ``generation``, and wait for the run: (return code, stderr, the generation the worker was killed at)."""
    proc = _start_on(c, path, out)
    try:
        _wait_for(lambda: _generation(out) >= generation or proc.poll() is not None, 120, f"generation {generation}")
        assert proc.poll() is None, "the run finished before a worker could be killed"
        killed_at = _generation(out)
        c.workers[0].send_signal(signal.SIGKILL)
        c.workers[0].wait(timeout=10)
        _, err = proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, err, killed_at


def _slow_campaign(tiny_campaign, tmp_path, generations=30):
    path = tiny_campaign(population=32, generations=generations)
    text = path.read_text().replace("n_points = 300", "n_points = 1200")
    text = text.replace(f'cache = "{(tmp_path / "cache").as_posix()}"', "cache = false")
    path.write_text(text)
    return path


def _generation(directory):
    with contextlib.suppress(OSError, ValueError, KeyError):
        return json.loads((directory / "checkpoint.json").read_text())["generation"]
    return 0


@pytest.mark.slow
def test_losing_a_dask_worker_costs_only_its_chunk_and_gives_the_same_front(tiny_campaign, tmp_path, cluster):
    path = _slow_campaign(tiny_campaign, tmp_path)
    run_cli("run", path, "--out", tmp_path / "reference", "--n-jobs", "1")
    c = cluster(2)
    out = tmp_path / "dask"
    returncode, err, killed_at = _run_losing_a_worker(path, out, c, 3, timeout=300)
    assert returncode == 0, err
    assert killed_at < 30
    assert manifest(out)["status"] == "finished" and manifest(out)["evaluations_computed"] == 32 * 30
    assert (tmp_path / "reference" / "pareto.csv").read_bytes() == (out / "pareto.csv").read_bytes()
    assert (tmp_path / "reference" / "evaluations.csv").read_bytes() == (out / "evaluations.csv").read_bytes()
    # the surviving worker limited its BLAS threads itself (it was started without the environment variables)
    from dask.distributed import Client

    def blas_threads():
        from threadpoolctl import threadpool_info

        return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]

    with Client(c.address, timeout="20s", set_as_default=False) as client:
        threads = list(client.run(blas_threads).values())
    assert threads and all(t and set(t) == {1} for t in threads), threads


@pytest.mark.slow
def test_losing_the_scheduler_ends_with_one_line_and_the_resume_command(tiny_campaign, tmp_path, cluster):
    path = _slow_campaign(tiny_campaign, tmp_path)
    c = cluster(1)
    out = tmp_path / "dask"
    proc = _start_on(c, path, out)
    try:
        _wait_for(lambda: _generation(out) >= 2 or proc.poll() is not None, 120, "generation 2")
        assert proc.poll() is None
        c.scheduler.send_signal(signal.SIGKILL)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    lines = [line for line in err.splitlines() if line.strip() and not line.startswith("tiny: generation")]
    assert proc.returncode == 1, err
    assert len(lines) == 1 and "was lost" in lines[0] and "--resume" in lines[0], err
    assert manifest(out)["status"] == "stopped"


@pytest.mark.slow
def test_a_scheduler_without_workers_is_bad_input(tiny_campaign, tmp_path, cluster):
    c = cluster(0)
    proc = run_cli(
        "run",
        tiny_campaign(generations=1),
        "--out",
        tmp_path / "d",
        "--backend",
        "dask",
        "--scheduler",
        c.address,
        check=False,
    )
    assert proc.returncode == 2 and "has no workers" in proc.stderr, proc.stderr
    assert not (tmp_path / "d").exists()


@pytest.mark.slow
def test_ctrl_c_ends_with_one_line_exit_130_and_no_orphaned_workers(tiny_campaign, tmp_path):
    # 200 generations (about 5 s at n_jobs = 2): with the forked pool 30 took 0.7 s, and the checkpoint the test
    # watches lags the parent, so the Ctrl-C could land after the optimisation instead of in it
    path = _slow_campaign(tiny_campaign, tmp_path, generations=200)
    out = tmp_path / "r"
    proc = subprocess.Popen(
        [sys.executable, "-m", "study", "run", str(path), "--out", str(out), "--n-jobs", "2", "--no-progress"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, which gets the SIGINT as from a terminal's Ctrl-C
        preexec_fn=_foreground_sigint,
    )
    try:
        _wait_for(lambda: _generation(out) >= 2 or proc.poll() is not None, 120, "generation 2")
        assert proc.poll() is None
        children = Path(f"/proc/{proc.pid}/task/{proc.pid}/children").read_text().split()
        assert children, "the loky pool should have worker processes"
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err
    lines = [line for line in err.splitlines() if line.strip() and not line.startswith("tiny: generation")]
    assert len(lines) == 1 and lines[0].startswith("interrupted; continue with: ") and "--resume" in lines[0], err
    _wait_for(lambda: not any(Path(f"/proc/{pid}").exists() for pid in children), 20, "the workers to end")
    assert manifest(out)["status"] == "interrupted"
    # and the command it prints continues the run to the end
    resumed = run_cli("run", path, "--out", out, "--n-jobs", "2")
    assert resumed.returncode == 0 and manifest(out)["status"] == "finished"
