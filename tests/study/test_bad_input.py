"""One contract for bad input: every command gives exit 2 and one line for an unreadable or malformed file, and
never a traceback; contradictory options are refused; Ctrl-C at any moment is one line and 130; the resume hint
names the interpreter that ran the command. Real files and real processes."""

import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

from .test_engine import _foreground_sigint
from .test_safety import _assert_one_line, cli

DAMAGE = {
    "binary manifest.json": ("manifest.json", b"\x89PNG\r\n\x1a\n\xff\xfe"),
    "invalid campaign.toml": ("campaign.toml", b"[campaign\nname = "),
    "truncated evaluations.parquet": ("evaluations.parquet", None),  # cut to its first 300 bytes
    "empty history.csv": ("history.csv", b""),
}


def _damage(run, name, data):
    path = run / name
    path.write_bytes(path.read_bytes()[:300] if data is None else data)
    return path


@pytest.mark.parametrize("case", list(DAMAGE))
def test_report_and_compare_refuse_a_damaged_run_file_in_one_line(run_copy, tmp_path, case):
    run, _ = run_copy
    path = _damage(run, *DAMAGE[case])
    report = cli("report", run)
    _assert_one_line(report, 2, str(path) if case != "invalid campaign.toml" else "campaign.toml")
    compare = cli("compare", run, "--out", tmp_path / "cmp")
    _assert_one_line(compare, 2)
    assert str(run) in compare.stderr or str(path) in compare.stderr
    assert not (tmp_path / "cmp").exists()


def test_export_refuses_a_truncated_parquet_in_one_line(run_copy):
    run, _ = run_copy
    path = _damage(run, *DAMAGE["truncated evaluations.parquet"])
    before = (run / "evaluations.csv").read_bytes()
    _assert_one_line(cli("export", run), 2, str(path))
    assert (run / "evaluations.csv").read_bytes() == before and not list(run.glob(".*.tmp"))


def test_compare_out_is_never_a_file_nor_a_run_directory(run_copy, tmp_path):
    run, _ = run_copy
    listing = sorted(p.name for p in run.iterdir())
    a_file = tmp_path / "notes.txt"
    a_file.write_text("mine\n")
    _assert_one_line(cli("compare", run, "--out", a_file), 2, str(a_file), "is a file")
    assert a_file.read_text() == "mine\n"
    _assert_one_line(cli("compare", run, "--out", run), 2, "run directory")
    _assert_one_line(cli("compare", run, "--out", run / "report" / "cmp"), 2, "inside the run directory")
    assert sorted(p.name for p in run.iterdir()) == listing


@pytest.mark.parametrize(
    "options",
    [
        ["--resume", "--restart"],
        ["--cache", "somewhere", "--no-cache"],
        ["--backend", "loky", "--scheduler", "tcp://127.0.0.1:8786"],
        ["--tls-cert", "cert.pem"],
    ],
)
def test_contradictory_options_are_refused_in_one_line(tiny_campaign, tmp_path, options):
    proc = cli("run", tiny_campaign(generations=1), "--out", tmp_path / "r", *options)
    _assert_one_line(proc, 2)
    assert not (tmp_path / "r").exists()


def test_validate_reports_every_bad_file_of_a_list(tiny_campaign, tmp_path):
    good = tiny_campaign(generations=1)
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    missing = tmp_path / "missing.toml"
    bad_key = tmp_path / "bad.toml"
    bad_key.write_text(good.read_text().replace("seed = 3", "seed = 3\nsede = 4"))
    proc = cli("validate", binary, good, missing, bad_key)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    assert [str(p) in e for p, e in zip((binary, missing, bad_key), errors, strict=True)] == [True] * 3, errors
    assert f"{good}: valid" in proc.stdout


def test_ctrl_c_at_any_moment_is_one_line_and_130_and_the_hint_names_this_interpreter(tiny_campaign, tmp_path):
    """SIGINT to the whole process group, as a terminal sends it, at moments from the imports to the run."""
    path = tiny_campaign(population=16, generations=200)
    statuses = []
    for k, delay in enumerate((0.4, 1.0, 2.5, 5.0, 9.0)):
        out = tmp_path / f"r{k}"
        proc = subprocess.Popen(
            [sys.executable, "-m", "study", "run", str(path), "--out", str(out), "--n-jobs", "2", "--no-cache"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
            preexec_fn=_foreground_sigint,
        )
        try:
            time.sleep(delay)
            os.killpg(proc.pid, signal.SIGINT)
            _, err = proc.communicate(timeout=120)
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        lines = [line for line in err.splitlines() if "interrupted" in line]  # besides the run's log lines
        assert proc.returncode == 130 and "Traceback" not in err, (delay, err)
        assert len(lines) == 1 and err.rstrip().endswith(lines[0]), (delay, err)
        if "continue with" in lines[0]:
            assert lines[0].split("continue with: ")[1].startswith(sys.executable + " -m study run")
        statuses.append("continue with" in lines[0])
    assert any(statuses), "no Ctrl-C reached a running run: the test did not test the resume hint"
    shutil.rmtree(tmp_path, ignore_errors=True)
