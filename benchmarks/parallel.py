"""Speed-up of n_jobs=2 over n_jobs=1 on the quick campaign, and the dask backend's per-generation overhead.

Every run starts from an empty cache (the cache is disabled), so each evaluates the same designs; the runs are
timed in this process from the start of the campaign to its last generation (pool start-up included). The last
line ends with the n_jobs=2 speed-up. Run: ``python benchmarks/parallel.py [--generations N]``.
"""

from __future__ import annotations

import study  # noqa: F401  (first: one BLAS thread per process, before numpy loads)

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

from study.campaign import load_campaign
from study.engine import Run, execute
from study.parallel import Executor

QUICK = Path(__file__).resolve().parents[1] / "campaigns" / "quick.toml"


def timed_run(campaign, n_jobs: int, backend: str = "loky") -> tuple[float, float]:
    """Wall time of the whole run, and the mean time per generation after the first."""
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        run = Run(campaign, Path(tmp) / "run", resume=False, caches={})
        with Executor(n_jobs, backend, "local", campaign.chunks_per_worker) as executor:
            execute([run], executor, report=False)
        elapsed = time.perf_counter() - start
        assert run.computed == campaign.population * campaign.generations
        steps = [h["elapsed_s"] for h in run.history]
    return elapsed, (steps[-1] - steps[0]) / (len(steps) - 1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--generations", type=int, help="override the quick campaign's generations")
    args = parser.parse_args()
    campaign = dataclasses.replace(load_campaign(QUICK), cache=None)
    if args.generations:
        campaign = dataclasses.replace(campaign, generations=args.generations)
    n_eval = campaign.population * campaign.generations
    print(f"quick campaign: population {campaign.population}, {campaign.generations} generations, {n_eval} evaluations")
    one, _ = timed_run(campaign, 1)
    two, _ = timed_run(campaign, 2)
    print(f"n_jobs=1: {one:.2f} s ({one / n_eval * 1e3:.2f} ms per evaluation)")
    print(f"n_jobs=2: {two:.2f} s")
    short = dataclasses.replace(campaign, generations=10)
    (loky_total, loky_step), (dask_total, dask_step) = timed_run(short, 2, "loky"), timed_run(short, 2, "dask")
    startup = dask_total - loky_total - 9 * (dask_step - loky_step)
    print(
        f"10 generations on 2 workers: loky {loky_total:.2f} s ({loky_step * 1e3:.0f} ms per generation), dask "
        f"LocalCluster {dask_total:.2f} s ({dask_step * 1e3:.0f} ms per generation): the dask backend costs "
        f"{(dask_step - loky_step) * 1e3:.0f} ms more per generation, plus {startup:.1f} s "
        "to start the cluster"
    )
    print(f"speed-up of n_jobs=2 over n_jobs=1 on the quick campaign: {one / two:.2f}x")


if __name__ == "__main__":
    main()
