"""Speed-up of n_jobs=2 over n_jobs=1 on the quick campaign, and the dask backend's per-generation overhead.

Every run starts from an empty cache (the cache is disabled), so each evaluates the same designs; the runs are
timed in this process from the start of the campaign to its last generation (pool start-up included). The last
line ends with the n_jobs=2 speed-up (the median of ``--repeat`` pairs of runs). Run:
``python benchmarks/parallel.py [--generations N] [--repeat N] [--no-dask]``.
"""

from __future__ import annotations

import study  # noqa: F401  (first: one BLAS thread per process, before numpy loads)

import argparse
import dataclasses
import statistics
import tempfile
import time
from pathlib import Path

from study.engine import Run, execute
from study.parallel import Executor
from study.plan import plan_batch

QUICK = Path(__file__).resolve().parents[1] / "campaigns" / "quick.toml"


def timed_run(generations: int | None, n_jobs: int, backend: str = "loky") -> tuple[float, float, int, float]:
    """Wall time of the whole run (planning included), the mean time per generation after the first, the
    number of evaluations, and the time from the run's start to the end of its first generation."""
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        plan = plan_batch(
            [QUICK],
            out=Path(tmp) / "run",
            per_campaign_out=False,
            n_jobs=n_jobs,
            backend=backend,
            scheduler="local",
            cache=False,
        )
        rp = plan.runs[0]
        if generations:
            rp.campaign = dataclasses.replace(rp.campaign, generations=generations)
        run = Run(rp, {})
        with Executor(n_jobs, backend, "local", rp.campaign.chunks_per_worker) as executor:
            execute([run], executor, report=False)
        elapsed = time.perf_counter() - start
        assert run.cached == 0
        steps = [h["elapsed_s"] for h in run.history]
    return elapsed, (steps[-1] - steps[0]) / (len(steps) - 1), run.computed, steps[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--generations", type=int, help="override the quick campaign's generations")
    parser.add_argument(
        "--repeat", type=int, default=1, help="pairs of runs (n_jobs=1 then 2); the last line is the median"
    )
    parser.add_argument("--no-dask", action="store_true", help="skip the dask comparison")
    args = parser.parse_args()
    ratios = []
    for _ in range(args.repeat):
        one, one_step, n_eval, one_first = timed_run(args.generations, 1)
        two, two_step, _, two_first = timed_run(args.generations, 2)
        ratios.append(one / two)
        print(f"quick campaign: {n_eval} evaluations")
        print(
            f"n_jobs=1: {one:.2f} s ({one / n_eval * 1e3:.2f} ms per evaluation, "
            f"{one_step * 1e3:.1f} ms per generation, first generation after {one_first * 1e3:.0f} ms)"
        )
        print(
            f"n_jobs=2: {two:.2f} s ({two_step * 1e3:.1f} ms per generation, first generation after "
            f"{two_first * 1e3:.0f} ms): {one / two:.2f}x"
        )
    if not args.no_dask:
        (loky_total, loky_step, *_), (dask_total, dask_step, *_) = timed_run(10, 2, "loky"), timed_run(10, 2, "dask")
        startup = dask_total - loky_total - 9 * (dask_step - loky_step)
        print(
            f"10 generations on 2 workers: local pool {loky_total:.2f} s ({loky_step * 1e3:.0f} ms per generation), "
            f"dask LocalCluster {dask_total:.2f} s ({dask_step * 1e3:.0f} ms per generation): the dask backend costs "
            f"{(dask_step - loky_step) * 1e3:.0f} ms more per generation, plus {startup:.1f} s "
            "to start the cluster"
        )
    print(f"speed-up of n_jobs=2 over n_jobs=1 on the quick campaign: {statistics.median(ratios):.2f}x")


if __name__ == "__main__":
    main()
