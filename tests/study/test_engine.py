"""The study engine: determinism across workers and backends, resume after a hard kill, the cache, constraint
handling, grid studies."""

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from study import load_campaign, load_run
from study.campaign.design import DesignContext
from study.execution.store import ResultStore


def run_cli(*args, check=True, report=False):
    extra = ["--no-progress"] + ([] if report else ["--no-report"])
    proc = subprocess.run(
        [sys.executable, "-m", "study", *map(str, args), *extra], capture_output=True, text=True, check=False
    )
    if check:
        assert proc.returncode == 0, proc.stderr
    return proc


def _foreground_sigint():
    """In the child before exec: SIGINT at its default, as for a terminal's foreground job. A test suite started
    in the background of a non-interactive shell (``cmd &``) ignores SIGINT, a child inherits that, and Python
    then installs no Ctrl-C handler: the run would rightly ignore the test's Ctrl-C."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _descendants(pid):
    """The pids of every process below ``pid`` (Linux /proc)."""
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        for task in Path(f"/proc/{p}/task").glob("*"):
            with contextlib.suppress(OSError):
                kids = [int(k) for k in (task / "children").read_text().split()]
                out += kids
                todo += kids
    return out


def manifest(directory):
    return json.loads((Path(directory) / "manifest.json").read_text())


def test_run_writes_every_result_and_loads_back(tiny_campaign, tmp_path):
    path = tiny_campaign()
    run_cli("run", path, "--out", tmp_path / "a")
    res = load_run(tmp_path / "a")
    for name in (
        "campaign.toml",
        "manifest.json",
        "evaluations.parquet",
        "evaluations.csv",
        "pareto.csv",
        "history.csv",
        "checkpoint.json",
        "run.log",
    ):
        assert (tmp_path / "a" / name).exists(), name
    m = res.manifest
    assert m["seed"] == 3 and m["status"] == "finished" and m["model_version"]
    assert m["evaluations_computed"] + m["evaluations_cached"] == len(res.evaluations) == 12 * 4
    assert list(res.history.generation) == [1, 2, 3, 4]
    assert {"hypervolume", "feasible_share", "best_R_I", "best_D_pitch"} <= set(res.history.columns)
    assert "R_I [m/s^2]" in res.pareto.columns and "Z_A [kg/(s m^4)]" in res.pareto.columns
    log = (tmp_path / "a" / "run.log").read_text()
    assert "computed" in log and "from cache" in log


def test_infeasible_designs_are_never_on_the_front(tiny_campaign, tmp_path):
    run_cli("run", tiny_campaign(population=16, generations=5), "--out", tmp_path / "a")
    res = load_run(tmp_path / "a")
    ev = res.evaluations
    assert (~ev.feasible).any(), "the test needs infeasible designs (D_roll <= 0.5 ACS is strict)"
    bound = json.loads((tmp_path / "a" / "manifest.json").read_text())["constraints"]
    roll_limit = next(c["bound"] for c in bound if c["index"] == "D_roll")
    front = res.pareto
    assert len(front) > 0
    assert (front["D_roll [J]"] <= roll_limit).all()
    feasible_designs = ev[ev.feasible][["C_a", "Z_A", "Z_H", "Z_R"]].to_numpy()
    for row in front[["C_a [m^3/Pa]", "Z_A [kg/(s m^4)]", "Z_H [kg/(s m^4)]", "Z_R [kg/(s m^4)]"]].to_numpy():
        assert np.any(np.all(feasible_designs == row, axis=1))


def test_same_front_bit_for_bit_for_n_jobs_1_and_2_and_rerun_evaluates_nothing(tiny_campaign, tmp_path):
    path = tiny_campaign(generations=3)
    cache = ("--cache", tmp_path / "cache")  # with --out, only --cache gives a shared cache
    run_cli("run", path, "--out", tmp_path / "one", "--n-jobs", "1", *cache)
    assert manifest(tmp_path / "one")["evaluations_computed"] == 36
    # a new run of the same campaign shares the cache: nothing is evaluated again
    run_cli("run", path, "--out", tmp_path / "two", "--n-jobs", "2", *cache)
    assert manifest(tmp_path / "two")["evaluations_computed"] == 0
    # without the cache, two workers compute everything and reach the same front, bit for bit
    nocache = Path(str(path).replace("tiny.toml", "nocache.toml"))
    nocache.write_text(path.read_text().replace(f'cache = "{(tmp_path / "cache").as_posix()}"', "cache = false"))
    run_cli("run", nocache, "--out", tmp_path / "three", "--n-jobs", "2")
    assert manifest(tmp_path / "three")["evaluations_computed"] == 36
    for other in ("two", "three"):
        assert (tmp_path / "one" / "pareto.csv").read_bytes() == (tmp_path / other / "pareto.csv").read_bytes()
        assert (tmp_path / "one" / "evaluations.csv").read_bytes() == (
            tmp_path / other / "evaluations.csv"
        ).read_bytes()
    # the history and checkpoint are the same but for time
    one, three = (pd.read_csv(tmp_path / d / "history.csv").drop(columns="elapsed_s") for d in ("one", "three"))
    pd.testing.assert_frame_equal(one, three)
    checkpoints = [json.loads((tmp_path / d / "checkpoint.json").read_text()) for d in ("one", "three")]
    for c in checkpoints:
        del c["time"]
    assert checkpoints[0] == checkpoints[1] and checkpoints[0]["finished"] and checkpoints[0]["generation"] == 3


@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_front(tiny_campaign, tmp_path):
    path = tiny_campaign(generations=2)
    run_cli("run", path, "--out", tmp_path / "loky", "--n-jobs", "1")
    text = path.read_text().replace(f'cache = "{(tmp_path / "cache").as_posix()}"', "cache = false")
    dask_campaign = tmp_path / "dask.toml"
    dask_campaign.write_text(text)
    run_cli(
        "run", dask_campaign, "--out", tmp_path / "dask", "--backend", "dask", "--scheduler", "local", "--n-jobs", "2"
    )
    m = manifest(tmp_path / "dask")
    assert m["evaluations_computed"] == 24
    assert (tmp_path / "loky" / "pareto.csv").read_bytes() == (tmp_path / "dask" / "pareto.csv").read_bytes()


def test_rerun_continues_the_run_and_another_campaign_is_refused(tiny_campaign, tmp_path):
    path = tiny_campaign(generations=1)
    run_cli("run", path, "--out", tmp_path / "a")
    front = (tmp_path / "a" / "pareto.csv").read_bytes()
    # running the same campaign into its directory again replays it from the run's own store: nothing computed
    run_cli("run", path, "--out", tmp_path / "a")
    assert manifest(tmp_path / "a")["evaluations_computed"] == 0
    run_cli("run", path, "--out", tmp_path / "a", "--resume")
    assert manifest(tmp_path / "a")["evaluations_computed"] == 0
    assert (tmp_path / "a" / "pareto.csv").read_bytes() == front
    # another campaign into the same directory is refused, unless --restart starts it over in place
    other = tmp_path / "other.toml"
    other.write_text(path.read_text().replace("seed = 3", "seed = 4"))
    again = run_cli("run", other, "--out", tmp_path / "a", check=False)
    assert again.returncode == 2 and "another campaign" in again.stderr and "--restart" in again.stderr
    assert manifest(tmp_path / "a")["seed"] == 3
    run_cli("run", other, "--out", tmp_path / "a", "--restart")
    assert manifest(tmp_path / "a")["seed"] == 4


@pytest.mark.slow
@pytest.mark.parametrize("n_jobs", [1, 2])  # 2: loky workers, which must end by themselves when the parent dies
def test_resume_after_kill_9_gives_the_same_front(tiny_campaign, tmp_path, n_jobs):
    path = tiny_campaign(population=24, generations=40)
    nocache = tmp_path / "nocache.toml"
    nocache.write_text(path.read_text().replace(f'cache = "{(tmp_path / "cache").as_posix()}"', "cache = false"))
    run_cli("run", nocache, "--out", tmp_path / "whole")
    killed = tmp_path / "killed"
    args = ["--no-progress", "--no-report", "--n-jobs", str(n_jobs)]
    proc = subprocess.Popen(
        [sys.executable, "-m", "study", "run", str(nocache), "--out", str(killed), *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.time() + 120
    finished_before_kill = 0
    while time.time() < deadline:
        cp = killed / "checkpoint.json"
        if cp.exists():
            try:
                finished_before_kill = json.loads(cp.read_text())["evaluations"]
            except (json.JSONDecodeError, KeyError):
                pass
            if finished_before_kill >= 24 * 5:
                break
        time.sleep(0.02)
    children = _descendants(proc.pid)
    assert len(children) >= (2 if n_jobs == 2 else 0)  # two loky workers (and loky's resource tracker)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.time() + 5  # the parent's pipes close: its children end by themselves
    while any(Path(f"/proc/{pid}").exists() for pid in children) and time.time() < deadline:
        time.sleep(0.05)
    assert not any(Path(f"/proc/{pid}").exists() for pid in children), "orphaned children"
    assert finished_before_kill >= 24 * 5, "the run finished too fast to be killed"
    assert not (killed / "evaluations.csv").exists() or manifest(killed)["status"] == "running"
    run_cli("run", nocache, "--out", killed, "--resume")
    m = manifest(killed)
    assert m["status"] == "finished"
    assert m["evaluations_cached"] >= finished_before_kill  # no finished generation is lost
    assert m["evaluations_computed"] <= 24 * 40 - finished_before_kill
    assert (tmp_path / "whole" / "pareto.csv").read_bytes() == (killed / "pareto.csv").read_bytes()


def test_cache_hit_costs_a_small_fraction_of_an_evaluation(tmp_path):
    ctx = DesignContext(
        load_campaign(Path(__file__).resolve().parents[2] / "campaigns" / "quick.toml").base,
        ("C_a", "Z_A", "Z_H", "Z_R"),
    )
    store = ResultStore(tmp_path / "s", 4, ctx.columns)
    rng = np.random.default_rng(0)
    xs = np.column_stack([rng.uniform(3e-10, 6e-10, 200), 10 ** rng.uniform(7, 9, (200, 3))])
    t0 = time.perf_counter()
    values = [ctx.evaluate(x) for x in xs[:20]]
    t_eval = (time.perf_counter() - t0) / 20
    store.put_many(xs[:20], np.array([v for v, _ in values]), [e for _, e in values])
    t0 = time.perf_counter()
    for _ in range(50):
        for x in xs[:20]:
            assert store.get(x) is not None
    t_hit = (time.perf_counter() - t0) / 1000
    # a generous bound for a loaded machine; benchmarks/cache.py reports the actual ratio
    assert t_hit < 0.05 * t_eval


def test_concurrent_writers_do_not_corrupt_the_cache(tmp_path):
    script = (
        "import sys, numpy as np\n"
        "from study.execution.store import ResultStore\n"
        "s = ResultStore(sys.argv[1], 2, ('a', 'b', 'c'))\n"
        "k = int(sys.argv[2])\n"
        "for i in range(200):\n"
        "    x = np.array([[k, i]], dtype=float)\n"
        "    s.put_many(x, np.array([[k, i, k * i]], dtype=float), [''])\n"
        "s.close()\n"
    )
    procs = [subprocess.Popen([sys.executable, "-c", script, str(tmp_path / "c"), str(k)]) for k in range(4)]
    assert all(p.wait() == 0 for p in procs)
    store = ResultStore(tmp_path / "c", 2, ("a", "b", "c"))
    assert len(store) == 800 and store.damaged == 0
    for k in range(4):
        for i in (0, 99, 199):
            values, error = store.get(np.array([k, i], dtype=float))
            assert list(values) == [k, i, k * i] and error == ""


def test_corrupted_entry_is_detected_and_recomputed(tiny_campaign, tmp_path):
    path = tiny_campaign(generations=2)
    run_cli("run", path, "--out", tmp_path / "a", "--cache", tmp_path / "cache")
    cache_dirs = [d for d in (tmp_path / "cache").iterdir() if d.is_dir()]
    segment = next(cache_dirs[0].glob("*.seg"))
    data = bytearray(segment.read_bytes())
    data[40] ^= 0xFF  # flip bits inside the first record's payload
    segment.write_bytes(bytes(data))
    store = ResultStore(
        cache_dirs[0],
        4,
        load_run(tmp_path / "a").manifest
        and DesignContext(load_campaign(path).base, load_campaign(path).variable_names).columns,
    )
    assert store.damaged == 1 and len(store) == 23
    run_cli("run", path, "--out", tmp_path / "b", "--cache", tmp_path / "cache")
    assert manifest(tmp_path / "b")["evaluations_computed"] == 1
    # and it is reported, not only recomputed
    assert manifest(tmp_path / "b")["damaged_records"] == 1
    assert "1 damaged store record(s)" in (tmp_path / "b" / "run.log").read_text()
    a, b = load_run(tmp_path / "a").evaluations, load_run(tmp_path / "b").evaluations
    pd.testing.assert_frame_equal(a, b)


def test_grid_study_reproduces_the_model_at_its_points(tmp_path):
    campaigns = Path(__file__).resolve().parents[2] / "campaigns"
    text = (campaigns / "sweep-za.toml").read_text().replace("points = 40", "points = 5")
    path = tmp_path / "za.toml"
    path.write_text(
        text.replace(
            'directory = "reports/runs/sweep-za"', f'directory = "{(tmp_path / "g").as_posix()}"\ncache = false'
        )
    )
    run_cli("run", path, "--out", tmp_path / "g")
    res = load_run(tmp_path / "g")
    ev = res.evaluations
    np.testing.assert_allclose(ev.Z_A, np.geomspace(1e7, 2e9, 5), rtol=1e-12)
    from model import Evaluator
    from model.paper import original_prihps
    from model.system import interconnected_model

    for z_a, r_i, d_pitch in zip(ev.Z_A, ev.R_I, ev.D_pitch, strict=True):
        model = interconnected_model(
            prihps=original_prihps().replace(accumulator_valve=z_a, head_valve=0.0, rod_valve=0.0)
        )
        idx = Evaluator(method="adaptive")(model).indexes  # the studies' evaluator
        assert r_i == pytest.approx(idx["R_I"], rel=1e-12)
        assert d_pitch == pytest.approx(idx["D_pitch"], rel=1e-12)


def test_batch_runs_campaigns_side_by_side(tiny_campaign, tmp_path):
    a = tiny_campaign(generations=2, name="a.toml")
    b = tmp_path / "b.toml"
    b.write_text(a.read_text().replace('name = "tiny"', 'name = "other"').replace("seed = 3", "seed = 4"))
    run_cli("batch", a, b, "--out", tmp_path / "batch", "--n-jobs", "2")
    assert load_run(tmp_path / "batch" / "tiny").manifest["seed"] == 3
    assert load_run(tmp_path / "batch" / "other").manifest["seed"] == 4


def test_progress_is_a_bar_on_a_terminal_and_lines_otherwise():
    import io
    import types

    from study.execution.progress import Progress

    class Info:
        total_steps, started, directory = 4, time.perf_counter(), "runs/demo"
        campaign = type("C", (), {"name": "demo", "kind": "optimisation"})

    class Record:
        generation, cached, computed = 2, 3, 5
        history = types.MappingProxyType({"evaluations": 8, "feasible_share": 0.5, "hypervolume": 1.25})

    tty, plain = io.StringIO(), io.StringIO()
    Progress(tty, tty=True).update(Info, Record)
    Progress(plain, tty=False).update(Info, Record)
    assert tty.getvalue().startswith("\r[") and "\n" not in tty.getvalue()
    line = plain.getvalue()
    assert line.endswith("\n") and "generation 2/4" in line and "cache hits 3" in line and "feasible 50%" in line
    assert "hypervolume 1.25" in line and "ETA" in line

    class Sample(Info):  # a sensitivity study's sample in batches: no front, no hypervolume
        campaign = type("C", (), {"name": "demo", "kind": "sensitivity"})

    plain = io.StringIO()
    Progress(plain, tty=False).update(Sample, Record)
    line = plain.getvalue()
    assert "batch 2/4" in line and "evaluations 8" in line and "hypervolume" not in line and "feasible" not in line


def test_batch_rejects_campaigns_with_the_same_name(tiny_campaign, tmp_path):
    a = tiny_campaign(generations=1, name="a.toml")
    b = tmp_path / "b.toml"
    b.write_text(a.read_text())
    proc = run_cli("batch", a, b, "--out", tmp_path / "batch", check=False)
    assert proc.returncode == 2 and "[campaign.name] must differ" in proc.stderr
    assert not (tmp_path / "batch").exists()


def test_unreachable_dask_scheduler_is_reported(tiny_campaign, tmp_path):
    path = tiny_campaign(generations=1)
    proc = run_cli(
        "run", path, "--out", tmp_path / "d", "--backend", "dask", "--scheduler", "tcp://127.0.0.1:9", check=False
    )
    assert proc.returncode == 2 and "cannot reach the dask scheduler" in proc.stderr
    assert not (tmp_path / "d").exists()


def _nocache(tiny_campaign, tmp_path, **kwargs):
    path = tiny_campaign(**kwargs)
    nocache = tmp_path / "nocache.toml"
    nocache.write_text(path.read_text().replace(f'cache = "{(tmp_path / "cache").as_posix()}"', "cache = false"))
    return nocache


def test_a_failed_replay_check_is_refused_with_workers(tiny_campaign, tmp_path):
    path = _nocache(tiny_campaign, tmp_path, generations=5)
    out = tmp_path / "r"
    run_cli("run", path, "--out", out, "--n-jobs", "2")
    checkpoint = out / "checkpoint.json"
    record = json.loads(checkpoint.read_text())
    record["populations"][2] = "0" * 16  # as if generation 3 had given another population
    checkpoint.write_text(json.dumps(record))
    proc = run_cli("run", path, "--out", out, "--n-jobs", "2", "--resume", check=False)
    assert proc.returncode == 2 and "replaying generation 3 gave another population" in proc.stderr, proc.stderr
    assert json.loads(checkpoint.read_text()) == record
    assert manifest(out)["status"] == "stopped" and "ReplayMismatch" in manifest(out)["reason"]
    assert "Traceback" in (out / "run.log").read_text()


def test_loky_workers_evaluate_every_generation_and_give_the_same_front(tiny_campaign, tmp_path):
    from study.campaign.plan import plan_batch
    from study.execution.engine import Run, execute
    from study.execution.parallel import Executor

    path = _nocache(tiny_campaign, tmp_path, generations=3)

    def run(n_jobs, out):
        plan = plan_batch([path], out=out, per_campaign_out=False, n_jobs=n_jobs, backend="loky", scheduler="local")
        with Executor(n_jobs) as executor:
            if n_jobs > 1:
                deadline = time.time() + 120
                while not executor._ready():  # so that the workers, not the parent, evaluate every generation
                    assert time.time() < deadline
                    time.sleep(0.05)
            return execute([Run(plan.runs[0], {})], executor)[0]

    one = run(1, tmp_path / "one")
    two = run(2, tmp_path / "two")
    pd.testing.assert_frame_equal(one.pareto, two.pareto)
    assert (tmp_path / "one" / "evaluations.csv").read_bytes() == (tmp_path / "two" / "evaluations.csv").read_bytes()


def test_the_manifest_reads_library_versions_without_importing_them():
    # found in review: a Ctrl-C inside the first manifest's lazy `import matplotlib` left a half-imported module,
    # and the stop that followed failed and wrote no manifest; the versions now come from the packages' metadata
    code = "import sys, study.execution.engine as e; v = e._versions(); "
    code += "print('matplotlib' in sys.modules, v['matplotlib'])"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    import matplotlib

    assert out == ["False", matplotlib.__version__]
