import shutil
import subprocess
import sys
import textwrap

import pytest

TINY = """
[campaign]
name = "tiny"
kind = "optimisation"

[base]
suspension = "apr_ihps"
start = "apr_ihps_optimized"
grid = {{ n_points = 300 }}

[variables]
C_a = {{ low = 3e-10, high = 6.19e-10 }}
Z_A = {{ low = 1e7, high = 2e9, scale = "log" }}
Z_H = {{ low = 1e7, high = 2e9, scale = "log" }}
Z_R = {{ low = 1e7, high = 2e9, scale = "log" }}

[[objectives]]
index = "R_I"
[[objectives]]
index = "D_pitch"

[[constraints]]
index = "R_I"
upper = {{ relative_to = "acs", factor = 1.1 }}
[[constraints]]
index = "D_roll"
upper = {{ relative_to = "acs", factor = 0.5 }}

[algorithm]
population = {population}
generations = {generations}
seed = 3

[execution]
n_jobs = 1

[output]
directory = "{out}"
cache = "{cache}"
"""


@pytest.fixture
def tiny_campaign(tmp_path):
    def make(population=12, generations=4, name="tiny.toml", cache=None):
        cache = cache or (tmp_path / "cache")
        path = tmp_path / name
        path.write_text(
            textwrap.dedent(
                TINY.format(
                    population=population,
                    generations=generations,
                    out=(tmp_path / "run").as_posix(),
                    cache=cache.as_posix(),
                )
            )
        )
        return path

    return make


@pytest.fixture(scope="session")
def finished_run(tmp_path_factory):
    """One finished tiny run (no report, no cache) and its campaign file, made once; tests that change it
    take a copy (``run_copy``)."""
    tmp = tmp_path_factory.mktemp("finished")
    path = tmp / "tiny.toml"
    path.write_text(
        textwrap.dedent(TINY.format(population=8, generations=2, out=(tmp / "run").as_posix(), cache="unused"))
    )
    args = ["run", str(path), "--out", str(tmp / "run"), "--no-cache", "--no-report", "--no-progress"]
    proc = subprocess.run([sys.executable, "-m", "study", *args], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return tmp / "run", path


@pytest.fixture
def run_copy(finished_run, tmp_path):
    """A copy of :func:`finished_run`'s directory in this test's tmp_path, and the campaign file."""
    source, campaign = finished_run
    shutil.copytree(source, tmp_path / "run")
    return tmp_path / "run", campaign
