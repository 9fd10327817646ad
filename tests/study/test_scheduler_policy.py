"""A campaign file never chooses a remote machine by itself; TLS to a real `dask scheduler`; a server that answers
garbage is one line. Real processes and servers on 127.0.0.1 only; each stops by itself (timeouts, fixtures)."""

import contextlib
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from .test_cluster import DASK, _free_port, _port_open, _wait_for
from .test_safety import _assert_one_line, cli

REMOTE = "tcp://10.255.0.7:8786"  # never contacted: the file is refused before any connection


def _with_scheduler(path: Path, address: str, name: str = "dask.toml") -> Path:
    text = path.read_text().replace(
        "[execution]\nn_jobs = 1", f'[execution]\nn_jobs = 1\nbackend = "dask"\nscheduler = "{address}"'
    )
    assert address in text
    out = path.with_name(name)
    out.write_text(text)
    return out


@pytest.mark.parametrize("command", ["run", "validate"])
def test_a_campaign_naming_a_remote_scheduler_is_refused_with_how_to_pass_it(tiny_campaign, tmp_path, command):
    path = _with_scheduler(tiny_campaign(generations=1), REMOTE)
    t0 = time.monotonic()
    proc = cli(command, path)
    _assert_one_line(proc, 2, str(path), "[execution.scheduler]", f"--scheduler {REMOTE}", "DASK_SCHEDULER_ADDRESS")
    assert time.monotonic() - t0 < 60  # no connection attempt (bounded by the interpreter's start, not a timeout)
    assert not (tmp_path / "run").exists()


def test_validate_checks_the_scheduler_as_run_does_and_reports_every_bad_file(tiny_campaign, tmp_path):
    port = _free_port()  # closed: nothing listens there
    closed = _with_scheduler(tiny_campaign(generations=1), f"tcp://127.0.0.1:{port}")
    remote = _with_scheduler(tiny_campaign(generations=1, name="other.toml"), REMOTE, "remote.toml")
    good = tiny_campaign(generations=1, name="good.toml")
    run = cli("run", closed)
    _assert_one_line(run, 2, "cannot reach the dask scheduler")
    val = cli("validate", closed, good, remote)
    assert val.returncode == 2 and "Traceback" not in val.stderr, val.stderr
    errors = [line for line in val.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 2 and "cannot reach the dask scheduler" in errors[0] and REMOTE in errors[1], val.stderr
    assert f"{good}: valid optimisation campaign" in val.stdout and "2 of 3 campaign files refused" in val.stderr


@contextlib.contextmanager
def _garbage_server(payload: bytes):
    """A server on 127.0.0.1 that sends ``payload`` to every connection and closes it; it stops by itself
    after 120 s, or when the block ends."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(16)
    server.settimeout(0.2)
    stop = threading.Event()

    def serve():
        deadline = time.monotonic() + 120
        while not stop.is_set() and time.monotonic() < deadline:
            try:
                conn, _ = server.accept()
            except OSError:
                continue
            with conn:
                with contextlib.suppress(OSError):
                    conn.sendall(payload)
                    conn.settimeout(0.5)
                    conn.recv(1 << 16)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    finally:
        stop.set()
        thread.join(timeout=10)
        server.close()


@pytest.mark.parametrize(
    "payload",
    [
        b"pickle-protocol" + bytes(range(256)),  # the marker the plan looks for, then garbage
        b"\x01\x00\x00\x00\x00\x00\x00\x00\x05\x00\x00\x00\x00\x00\x00\x00pickle-protocol\x00",  # short frames
        b"\xff" * 16 + b"pickle-protocol",  # an absurd frame length
    ],
)
def test_a_server_answering_garbage_is_one_line_not_a_struct_error(tiny_campaign, tmp_path, payload):
    path = tiny_campaign(generations=1)
    with _garbage_server(payload) as address:
        t0 = time.monotonic()
        proc = cli("run", path, "--out", tmp_path / "r", "--backend", "dask", "--scheduler", address, "--no-cache")
        elapsed = time.monotonic() - t0
    _assert_one_line(proc, 2, address, "no dask scheduler answers there")
    assert "struct.error" not in proc.stderr and elapsed < 90
    assert not (tmp_path / "r").exists()


@pytest.fixture
def bare_scheduler():
    """A real `dask scheduler` on 127.0.0.1 without workers (killed at the end)."""
    port = _free_port()
    proc = subprocess.Popen(
        [DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        _wait_for(lambda: _port_open(port), 60, "the scheduler")
        yield f"tcp://127.0.0.1:{port}"
    finally:
        proc.kill()
        proc.wait(timeout=30)


def test_the_users_dask_configuration_names_the_scheduler(tiny_campaign, tmp_path, bare_scheduler):
    path = tiny_campaign(generations=1)
    env = os.environ | {"DASK_SCHEDULER_ADDRESS": bare_scheduler}
    proc = subprocess.run(
        [sys.executable, "-m", "study", "run", str(path), "--backend", "dask", "--out", str(tmp_path / "r")],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    # the scheduler the configuration names was asked (it has no workers), not the campaign's "local"
    _assert_one_line(proc, 2, bare_scheduler, "dask configuration", "has no workers")


def _certificate(directory: Path) -> tuple[Path, Path]:
    """A self-signed certificate for 127.0.0.1 (its own CA), as dask's own TLS tests use."""
    cert, key = directory / "cert.pem", directory / "key.pem"
    subprocess.run(
        ["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", str(key), "-out", str(cert),
         "-days", "2", "-subj", "/CN=127.0.0.1", "-addext", "subjectAltName=IP:127.0.0.1"],
        check=True,
        capture_output=True,
        timeout=60,
    )  # fmt: skip
    return cert, key


@pytest.mark.slow
@pytest.mark.skipif(not Path("/usr/bin/openssl").exists(), reason="needs the openssl command to make a certificate")
def test_a_run_on_a_tls_cluster_with_the_tls_options(tiny_campaign, tmp_path):
    cert, key = _certificate(tmp_path)
    tls = ["--tls-ca-file", str(cert), "--tls-cert", str(cert), "--tls-key", str(key)]
    port = _free_port()
    address = f"tls://127.0.0.1:{port}"
    procs = [
        subprocess.Popen(
            [
                DASK,
                "scheduler",
                "--protocol",
                "tls",
                "--host",
                "127.0.0.1",
                "--port",
                str(port),
                "--no-dashboard",
                *tls,
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    try:
        _wait_for(lambda: _port_open(port), 60, "the TLS scheduler")
        procs.append(
            subprocess.Popen(
                [DASK, "worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard", "--host", "127.0.0.1",
                 "--death-timeout", "30", *tls],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )  # fmt: skip
        path = tiny_campaign(population=8, generations=2)
        base = ["run", path, "--backend", "dask", "--scheduler", address, "--no-cache", "--no-report"]
        plain = cli(*base, "--out", tmp_path / "plain")  # without the TLS settings: refused, one line
        _assert_one_line(plain, 2, address, "TLS settings")
        run = cli(*base, "--out", tmp_path / "tls", *tls)
        assert run.returncode == 0, run.stderr
        local = cli("run", path, "--no-cache", "--no-report", "--out", tmp_path / "local")
        assert local.returncode == 0, local.stderr
        assert (tmp_path / "tls" / "pareto.csv").read_bytes() == (tmp_path / "local" / "pareto.csv").read_bytes()
        partial = cli(*base, "--out", tmp_path / "x", "--tls-cert", str(cert))
        _assert_one_line(partial, 2, "--tls-ca-file")
    finally:
        for p in procs:
            p.kill()
            p.wait(timeout=30)
