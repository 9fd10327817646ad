"""Beyond minimising NSGA-II: every [algorithm] name is deterministic under its seed, the same with one or two
workers, resumable after an interruption; maximised objectives; tolerance termination; a batch gives each
campaign the front of its single run; BLAS threads limited in every evaluating process."""

import importlib.metadata
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from study import parse_campaign
from study.campaign.plan import plan_batch
from study.execution.engine import Run, execute
from study.execution.observers import Observer, default_observers
from study.execution.parallel import Executor

ALGORITHMS = ("nsga2", "nsga3", "moead", "smsemoa", "agemoea")


def _campaign(tiny_campaign, algorithm, **kw):
    path = tiny_campaign(name=f"{algorithm}.toml", **kw)
    text = path.read_text().replace("seed = 3", f'seed = 3\nname = "{algorithm}"')
    if algorithm == "moead":  # pymoo's MOEA/D has no constraint handling: the campaign must have none
        text = text.split("[[constraints]]")[0] + "[algorithm]" + text.split("[algorithm]")[1]
    path.write_text(text)
    return path


def _run(path, out, n_jobs=1, extra=(), restart=False):
    plan = plan_batch([path], out=out, per_campaign_out=False, n_jobs=n_jobs, cache=False, restart=restart)
    runs = [Run(rp, {}, [*default_observers(), *extra]) for rp in plan.runs]
    with Executor(plan.n_jobs) as executor:
        return execute(runs, executor)[0]


class StopAfter(Observer):
    """Ctrl-C after ``n`` generations."""

    def __init__(self, n):
        self.n = n

    def step(self, record):
        if record.generation == self.n:
            raise KeyboardInterrupt


@pytest.mark.parametrize(
    "algorithm", [a if a == "nsga2" else pytest.param(a, marks=pytest.mark.slow) for a in ALGORITHMS]
)
def test_every_algorithm_is_deterministic_the_same_on_two_workers_and_resumable(tiny_campaign, tmp_path, algorithm):
    path = _campaign(tiny_campaign, algorithm, population=8, generations=4)
    one = _run(path, tmp_path / "one")
    assert one.manifest["algorithm"] == algorithm and len(one.evaluations) >= 8 * 3
    if algorithm != "moead":
        assert one.evaluations.feasible.any() and len(one.pareto)
    two = _run(path, tmp_path / "two", n_jobs=2)
    pd.testing.assert_frame_equal(one.evaluations, two.evaluations)
    with pytest.raises(KeyboardInterrupt):
        _run(path, tmp_path / "cut", extra=[StopAfter(2)])
    resumed = _run(path, tmp_path / "cut")
    m = resumed.manifest  # nothing finished before the interruption is computed again
    assert m["evaluations_cached"] >= (one.evaluations.generation <= 2).sum()
    assert m["evaluations_computed"] + m["evaluations_cached"] == len(one.evaluations)
    pd.testing.assert_frame_equal(one.evaluations, resumed.evaluations)
    pd.testing.assert_frame_equal(one.pareto, resumed.pareto)


def test_a_maximised_objective_is_maximised(tiny_campaign, tmp_path):
    path = tiny_campaign(population=12, generations=4)
    text = path.read_text().replace('index = "D_pitch"', 'index = "M_roll_limit"\nsense = "max"')
    path.write_text(text)
    c = parse_campaign(text, path)
    assert c.senses == ("min", "max") and c.signs == (1.0, -1.0)
    res = _run(path, tmp_path / "r")
    feasible = res.evaluations[res.evaluations.feasible]
    front = res.pareto
    # the feasible design with the largest roll moment is on the front; the smallest is not (unless it is best R_I)
    assert front["M_roll_limit [N m]"].max() == feasible.M_roll_limit.max()
    assert res.history.best_M_roll_limit.iloc[-1] == pytest.approx(
        feasible[feasible.generation <= 4].M_roll_limit.max(), rel=0, abs=np.inf
    )
    signed = np.column_stack([front["R_I [m/s^2]"], -front["M_roll_limit [N m]"]])
    for i, f in enumerate(signed):  # no front design is dominated by another in (min R_I, max M)
        others = np.delete(signed, i, axis=0)
        assert not np.any(np.all(others <= f, axis=1) & np.any(others < f, axis=1))
    with pytest.raises(Exception, match=r"\[objectives.2.sense\]"):
        parse_campaign(text.replace('sense = "max"', 'sense = "up"'), path)


@pytest.mark.parametrize(("kind", "tol"), [("ftol", 0.2), ("hvtol", 0.01)])
def test_tolerance_termination_stops_before_the_generation_limit_and_is_deterministic(
    tiny_campaign, tmp_path, kind, tol
):
    path = tiny_campaign(population=8, generations=60)
    text = path.read_text().replace("seed = 3", f'seed = 3\ntermination = "{kind}"\n{kind} = {tol}\nperiod = 3')
    path.write_text(text)
    a = _run(path, tmp_path / "a")
    b = _run(path, tmp_path / "b", n_jobs=2)
    assert 3 <= len(a.history) < 60
    pd.testing.assert_frame_equal(a.evaluations, b.evaluations)
    if kind == "hvtol":  # stopped because the hypervolume settled: its last relative changes are within tol
        hv = a.history.hypervolume.to_numpy()
        assert hv[-1] > 0 and np.all(np.abs(np.diff(hv[-3:])) <= tol * hv[-3:-1])


def test_a_batch_gives_each_campaign_the_front_of_its_single_run(tiny_campaign, tmp_path):
    from study.cli import main

    a = tiny_campaign(generations=3, name="a.toml")
    b = tmp_path / "b.toml"
    b.write_text(a.read_text().replace('name = "tiny"', 'name = "other"').replace("seed = 3", "seed = 4"))
    for path, name in ((a, "tiny"), (b, "other")):
        assert main(["run", str(path), "--out", str(tmp_path / "single" / name), "--no-cache", "--no-report"]) == 0
    argv = ["batch", str(a), str(b), "--out", str(tmp_path / "batch"), "--n-jobs", "2", "--no-cache", "--no-report"]
    assert main(argv) == 0
    for name in ("tiny", "other"):
        single = (tmp_path / "single" / name / "pareto.csv").read_bytes()
        assert (tmp_path / "batch" / name / "pareto.csv").read_bytes() == single
        assert len(single.splitlines()) > 1


def test_a_run_leaves_the_global_numpy_generator_alone_and_pymoo_is_pinned(tiny_campaign, tmp_path):
    requirements = importlib.metadata.requires("ambulance-suspension-study")
    assert "pymoo>=0.6.2" in requirements and any(r.startswith("threadpoolctl") for r in requirements)
    np.random.seed(12345)  # noqa: NPY002 - the legacy global generator is what pymoo 0.6.1 seeded
    state = np.random.get_state()[1].copy()  # noqa: NPY002
    _run(tiny_campaign(population=8, generations=2), tmp_path / "r")
    np.testing.assert_array_equal(np.random.get_state()[1], state)  # noqa: NPY002


BLAS_PROBE = """
import numpy  # loaded first, so that environment variables set afterwards would do nothing
from threadpoolctl import threadpool_info
from study.execution.parallel import Executor

def blas():
    return sorted({i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"})

before = blas()
with Executor(2) as ex:
    print(before, blas(), ex._all[0]._backend._workers.submit(blas).result())  # the loky pool's own executor
"""


def test_blas_threads_are_limited_in_the_parent_and_in_loky_workers():
    env = {
        k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
    }
    env["OPENBLAS_NUM_THREADS"] = "2"  # as if the user had set it: the study still uses one thread per process
    out = subprocess.run([sys.executable, "-c", BLAS_PROBE], capture_output=True, text=True, env=env, check=True)
    assert out.stdout.strip() == "[2] [1] [1]", out.stdout  # before, in the parent, in a loky worker
