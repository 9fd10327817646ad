"""Speed-ups of parallel runs, whole runs timed in this process (planning and worker start-up included; every
run starts from an empty cache, so each evaluates the same designs):

(a) an expensive campaign: transient-liftoff shortened to 12 generations (480 designs; each simulates a bump and
    a step steer with the gas law and unilateral tyres, tens of ms), or ``--expensive transient-design`` (whose
    linear manoeuvres are evaluated as a stack, a few ms a design): n_jobs=2 against n_jobs=1;
(b) a batch of two ride campaigns (quick and a shortened acs-design) at n_jobs=2 against the two run one after
    the other at n_jobs=1;
(c) the quick campaign with n_jobs="auto" against n_jobs=1.

Each ratio is the median of ``--repeat`` pairs; the last line is (a), ending with the ratio as ``Nx``. Run:
``python benchmarks/parallel.py [--repeat N] [--only a,b,c] [--expensive NAME] [--transient-generations N]``.
"""

from __future__ import annotations

import study  # first: one BLAS thread per process, before numpy loads

import argparse
import dataclasses
import statistics
import tempfile
import time
from pathlib import Path

from study.campaign.parse import load_campaign

CAMPAIGNS = Path(__file__).resolve().parents[1] / "campaigns"


def timed(campaigns, n_jobs) -> float:
    """Wall time of one ``run_batch`` of ``campaigns`` (a run of one campaign if there is one) into a fresh
    directory, without the shared cache, the report or the progress line."""
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        if len(campaigns) == 1:
            study.run(campaigns[0], out=Path(tmp) / "run", n_jobs=n_jobs, cache=False, report=False, progress=None)
        else:
            study.run_batch(campaigns, out=Path(tmp), n_jobs=n_jobs, cache=False, report=False, progress=None)
        return time.perf_counter() - start


def shortened(name: str, **changes):
    return dataclasses.replace(load_campaign(CAMPAIGNS / f"{name}.toml"), **changes)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3, help="pairs of runs per ratio (the median is printed)")
    parser.add_argument("--only", default="a,b,c", help="which of the ratios a, b, c (comma-separated)")
    parser.add_argument(
        "--transient-generations",
        type=int,
        default=12,
        help="shorten (a)'s campaign to N generations (default 12; 0: as shipped)",
    )
    parser.add_argument(
        "--expensive",
        default="transient-liftoff",
        choices=("transient-liftoff", "transient-design"),
        help="(a)'s campaign (default transient-liftoff: gas-law manoeuvres)",
    )
    args = parser.parse_args()
    which = set(args.only.split(","))
    lines = []
    if "c" in which:
        quick = load_campaign(CAMPAIGNS / "quick.toml")
        ratios = []
        for _ in range(args.repeat):
            one, auto = timed([quick], 1), timed([quick], "auto")
            ratios.append(one / auto)
            print(f"(c) quick: n_jobs=1 {one:.2f} s, auto {auto:.2f} s: {one / auto:.2f}x", flush=True)
        lines.append(f"(c) quick campaign, auto against n_jobs=1: {statistics.median(ratios):.2f}x (target >= 0.95x)")
    if "b" in which:
        pair = [load_campaign(CAMPAIGNS / "quick.toml"), shortened("acs-design", generations=40)]
        ratios = []
        for _ in range(args.repeat):
            one = timed(pair[:1], 1) + timed(pair[1:], 1)
            two = timed(pair, 2)
            ratios.append(one / two)
            print(
                f"(b) quick + acs-design (40 generations): one after the other at n_jobs=1 {one:.2f} s, "
                f"batch at n_jobs=2 {two:.2f} s: {one / two:.2f}x",
                flush=True,
            )
        lines.append(
            f"(b) batch of two ride campaigns at n_jobs=2 against both at n_jobs=1: "
            f"{statistics.median(ratios):.2f}x (target >= 1.6x)"
        )
    if "a" in which:
        campaign = load_campaign(CAMPAIGNS / f"{args.expensive}.toml")
        if args.transient_generations:
            campaign = shortened(args.expensive, generations=args.transient_generations)
        ratios = []
        for _ in range(args.repeat):
            one, two = timed([campaign], 1), timed([campaign], 2)
            n = campaign.population * campaign.generations
            ratios.append(one / two)
            print(
                f"(a) {args.expensive} ({n} evaluations): n_jobs=1 {one:.2f} s ({one / n * 1e3:.1f} ms per "
                f"evaluation), n_jobs=2 {two:.2f} s: {one / two:.2f}x",
                flush=True,
            )
        lines.append(
            f"(a) expensive campaign ({args.expensive}), n_jobs=2 against n_jobs=1 (target >= 1.8x): "
            f"{statistics.median(ratios):.2f}x"
        )
    for line in lines:
        print(line)


if __name__ == "__main__":
    main()
