"""A scenario campaign on a real dask cluster (`dask scheduler`, `dask worker` on 127.0.0.1): the same results
as with loky, byte for byte, after a worker is killed with SIGKILL mid-run. Every wait is bounded and every
process started here is stopped here (the cluster fixture of test_cluster.py)."""

import pandas as pd
import pytest

from .test_cluster import _run_losing_a_worker, cluster  # noqa: F401 (cluster: a fixture)
from .test_engine import manifest, run_cli

CAMPAIGN = """
[campaign]
name = "scen"
kind = "optimisation"
[base]
suspension = "apr_ihps"
start = "apr_ihps_optimized"
grid = {{ n_points = 300 }}
comfort = {{ kind = "stretcher" }}
[variables]
C_a = {{ low = 1e-10, high = 6.19e-10, scale = "log" }}
Z_A = {{ low = 1e7, high = 2e9, scale = "log" }}
Z_H = {{ low = 1e7, high = 2e9, scale = "log" }}
[[manoeuvres]]
name = "brake"
kind = "braking"
[[scenarios]]
name = "urban"
share = 0.3
road_class = "C"
speed_kmh = 30.0
[[scenarios]]
name = "highway"
share = 0.5
road_class = "A"
speed_kmh = 90.0
[[scenarios]]
name = "loaded"
share = 0.2
vehicle = {{ sprung_mass = 3840.0, pitch_inertia = 6810.0, cg_to_front_axle = 1.858, cg_to_rear_axle = 1.242 }}
[[objectives]]
index = "R_I"
over = "scenarios"
aggregate = "exposure"
[[objectives]]
index = "brake.pelvis_vertical_vdv"
over = "scenarios"
aggregate = "exposure"
[[constraints]]
index = "gamma_TDF_front"
upper = "acs"
over = "scenarios"
aggregate = "all"
[algorithm]
population = 12
generations = {generations}
seed = 7
[output]
directory = "{out}"
cache = false
"""


@pytest.mark.slow
def test_a_scenario_campaign_on_dask_survives_a_killed_worker_and_equals_loky(tmp_path, cluster):  # noqa: F811
    generations = 10  # the worker is killed at generation 2: eight more leave the run time to notice
    path = tmp_path / "scen.toml"
    path.write_text(CAMPAIGN.format(generations=generations, out=(tmp_path / "run").as_posix()))
    run_cli("run", path, "--out", tmp_path / "loky", "--n-jobs", "2", "--backend", "loky")
    c = cluster(2)
    out = tmp_path / "dask"
    returncode, err, killed_at = _run_losing_a_worker(path, out, c, 2, timeout=180)
    assert returncode == 0, err
    assert killed_at < generations
    done = manifest(out)
    assert done["status"] == "finished" and done["evaluations_computed"] == 12 * generations
    for name in ("pareto.csv", "evaluations.csv", "references.csv"):
        assert (tmp_path / "loky" / name).read_bytes() == (out / name).read_bytes(), name
    columns = pd.read_csv(out / "evaluations.csv", nrows=1).columns
    for column in ("urban.R_I", "loaded.brake.pitch_peak", "exposure(brake.pelvis_vertical_vdv)", "exposure(R_I)"):
        assert any(c.split(" [")[0] == column for c in columns), column
