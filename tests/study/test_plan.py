"""Plan, then run: every input of a run or a batch is checked before anything is written (exit 2, one message
naming the file and the key), and a run directory is locked while a run holds it."""

import http.server
import subprocess
import sys
import threading
import time

import pytest

from .test_engine import manifest, run_cli


def _edit(path, old, new, name=None):
    text = path.read_text()
    assert old in text, old
    target = path.with_name(name) if name else path
    target.write_text(text.replace(old, new))
    return target


def _assert_bad_input(proc, *needles):
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr  # one message, no traceback
    for needle in needles:
        assert needle in proc.stderr, (needle, proc.stderr)


IMPOSSIBLE = [
    # inverted relative bounds
    (
        'upper = {{ relative_to = "acs", factor = 0.5 }}',
        'upper = {{ relative_to = "acs", factor = 0.5 }}\nlower = {{ relative_to = "acs", factor = 2.0 }}',
        ["[constraints.2.lower]", "above upper", "no design can meet it"],
    ),
    # a numeric upper below a reference lower
    (
        'upper = {{ relative_to = "acs", factor = 1.1 }}\n[[constraints]]',
        'upper = 1e-3\nlower = "acs"\n[[constraints]]',
        ["[constraints.1.lower]", "above upper"],
    ),
    # a negative factor
    ("factor = 0.5", "factor = -0.5", ["[constraints.2.upper.factor]", "positive"]),
    # a bound relative to a reference whose value is NaN (C_a of the ACS)
    (
        '[[constraints]]\nindex = "R_I"',
        '[[constraints]]\nindex = "C_a"\nupper = "acs"\n[[constraints]]\nindex = "R_I"',
        ["[constraints.1.upper]", "'acs' has no finite C_a"],
    ),
]


@pytest.mark.parametrize(("old", "new", "needles"), IMPOSSIBLE)
def test_impossible_campaigns_are_refused_by_run_and_validate(tiny_campaign, tmp_path, old, new, needles):
    path = tiny_campaign(generations=1)
    bad = _edit(path, old.replace("{{", "{").replace("}}", "}"), new.replace("{{", "{").replace("}}", "}"))
    proc = run_cli("run", bad, "--out", tmp_path / "r", check=False)
    _assert_bad_input(proc, str(bad), *needles)
    assert not (tmp_path / "r").exists()
    assert not (tmp_path / "cache").exists()
    val = subprocess.run([sys.executable, "-m", "study", "validate", str(bad)], capture_output=True, text=True)
    _assert_bad_input(val, *needles)


def test_out_that_is_a_file_or_below_one_is_bad_input(tiny_campaign, tmp_path):
    path = tiny_campaign(generations=1)
    a_file = tmp_path / "file.txt"
    a_file.write_text("not a directory")
    _assert_bad_input(run_cli("run", path, "--out", a_file, check=False), "--out", "is a file")
    _assert_bad_input(run_cli("run", path, "--out", a_file / "run", check=False), "--out", "which is a file")
    _assert_bad_input(run_cli("batch", path, "--out", a_file, check=False), "--out", "which is a file")
    assert a_file.read_text() == "not a directory"


def test_campaign_names_are_one_path_component(tiny_campaign, tmp_path):
    path = tiny_campaign(generations=1)
    for name in ("../escape", "a/b", "..", "."):
        bad = _edit(path, 'name = "tiny"', f'name = "{name}"', "bad.toml")
        proc = run_cli("batch", bad, "--out", tmp_path / "batch", check=False)
        _assert_bad_input(proc, "[campaign.name]", "one path component")
    assert not (tmp_path / "batch").exists() and not (tmp_path / "escape").exists()


def test_a_batch_writes_nothing_when_a_later_run_cannot_start(tiny_campaign, tmp_path):
    a = tiny_campaign(generations=1, name="a.toml")
    b = _edit(a, 'name = "tiny"', 'name = "other"', "b.toml")
    c = _edit(a, "seed = 3", "seed = 5", "c.toml")
    c = _edit(c, 'name = "tiny"', 'name = "other"')
    run_cli("run", c, "--out", tmp_path / "batch" / "other")  # "other" holds a run of another campaign
    before = manifest(tmp_path / "batch" / "other")
    proc = run_cli("batch", a, b, "--out", tmp_path / "batch", check=False)
    _assert_bad_input(proc, "another campaign")
    assert not (tmp_path / "batch" / "tiny").exists()
    assert manifest(tmp_path / "batch" / "other") == before
    # the batch still runs once the clash is gone
    run_cli("batch", a, b, "--out", tmp_path / "batch", "--restart")
    assert manifest(tmp_path / "batch" / "tiny")["status"] == "finished"


def test_n_jobs_zero_is_bad_input(tiny_campaign, tmp_path):
    proc = run_cli("run", tiny_campaign(generations=1), "--out", tmp_path / "r", "--n-jobs", "0", check=False)
    _assert_bad_input(proc, "--n-jobs = 0")
    assert not (tmp_path / "r").exists()


def test_a_run_directory_is_locked_while_a_run_holds_it(tiny_campaign, tmp_path):
    path = tiny_campaign(population=24, generations=200)
    first = subprocess.Popen(
        [sys.executable, "-m", "study", "run", str(path), "--out", str(tmp_path / "r"), "--no-progress", "--no-report"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.time() + 60
        while not (tmp_path / "r" / "checkpoint.json").exists() and time.time() < deadline:
            time.sleep(0.05)
        assert (tmp_path / "r" / "checkpoint.json").exists()
        second = run_cli("run", path, "--out", tmp_path / "r", check=False)
        _assert_bad_input(second, "is in use by another run", f"pid {first.pid}")
    finally:
        first.kill()
        first.wait()


@pytest.mark.parametrize("address", ["not a url", "http://127.0.0.1:8786", "tcp://127.0.0.1:notaport"])
def test_malformed_scheduler_address_is_bad_input(tiny_campaign, tmp_path, address):
    path = tiny_campaign(generations=1)
    proc = run_cli("run", path, "--out", tmp_path / "d", "--backend", "dask", "--scheduler", address, check=False)
    _assert_bad_input(proc, "--scheduler", "tcp://HOST:PORT")
    assert not (tmp_path / "d").exists()


def test_an_http_server_at_the_scheduler_address_is_refused_in_bounded_time(tiny_campaign, tmp_path):
    server = http.server.HTTPServer(("127.0.0.1", 0), http.server.SimpleHTTPRequestHandler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        address = f"tcp://127.0.0.1:{server.server_address[1]}"
        t0 = time.time()
        args = ["run", str(tiny_campaign(generations=1)), "--out", str(tmp_path / "d"), "--backend", "dask"]
        proc = subprocess.run(
            [sys.executable, "-m", "study", *args, "--scheduler", address, "--no-progress"],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert time.time() - t0 < 30
    finally:
        server.shutdown()
    _assert_bad_input(proc, address, "not a dask scheduler")
    assert not (tmp_path / "d").exists()
