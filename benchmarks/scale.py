"""A million-evaluation grid study in bounded memory: Z_H x Z_R at 1000 x 1000 (``campaigns/sweep-zh-zr.toml``'s
study, more points), run through the CLI in a temporary directory with its shared cache, report included; then
run again, which continues the finished run: it must compute nothing.

Prints each run's wall time, evaluations computed and peak RSS of the whole process tree (the CLI process, its
loky workers and the report's drawing processes: the largest sum of their resident set sizes, sampled every
0.2 s from /proc; shared pages count once per process, so this overstates the memory used), and last
``peak RSS N MB``. Run: ``python benchmarks/scale.py [--points N] [--n-jobs N] [--keep DIR]``. Expect many
minutes on two cores (about 0.5-1 ms per evaluation).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CAMPAIGN = """\
# benchmarks/scale.py: campaigns/sweep-zh-zr.toml's grid with {points} x {points} points
[campaign]
name = "scale-zh-zr"
kind = "grid"

[base]
suspension = "apr_ihps"
start = "apr_ihps_optimized"

[variables]
Z_H = {{ low = 0.0, high = 1e9, points = {points} }}
Z_R = {{ low = 0.0, high = 1e9, points = {points} }}

[fixed]
Z_A = 3.5e8

[[constraints]]
index = "R_I"
upper = "acs"

[execution]
n_jobs = {n_jobs}
chunks_per_worker = 4             # 250-design chunks: a worker peaks at ~200 MB (~280 MB with 1000)

[output]
directory = "{run}"
cache = "{cache}"
"""


def _children() -> dict[int, list[int]]:
    tree: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat", encoding="ascii", errors="replace") as handle:
                stat = handle.read()
        except OSError:
            continue
        ppid = int(stat[stat.rindex(")") + 2 :].split()[1])
        tree.setdefault(ppid, []).append(int(entry))
    return tree


def _rss_kb(pid: int) -> int:
    try:
        with open(f"/proc/{pid}/status", encoding="ascii", errors="replace") as handle:
            for line in handle:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def _pss_kb(pid: int) -> int:
    try:
        with open(f"/proc/{pid}/smaps_rollup", encoding="ascii", errors="replace") as handle:
            for line in handle:
                if line.startswith("Pss:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def tree_memory_mb(root: int) -> tuple[float, float, int]:
    """Sums of the resident and of the proportional set sizes of ``root`` and all its descendants (MB), and
    the number of processes."""
    tree, rss, pss, todo, n = _children(), 0, 0, [root], 0
    while todo:
        pid = todo.pop()
        rss, pss, n = rss + _rss_kb(pid), pss + _pss_kb(pid), n + 1
        todo.extend(tree.get(pid, []))
    return rss / 1024, pss / 1024, n


def timed(cmd: list[str]) -> tuple[float, float, float, int]:
    """Run ``cmd``; its wall time (s), the peak RSS and PSS of its process tree (MB) and the number of
    processes at the RSS peak."""
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=ROOT)
    peak = peak_pss = 0.0
    count = 0
    done = threading.Event()

    def sample() -> None:
        nonlocal peak, peak_pss, count
        while not done.is_set():
            rss, pss, n = tree_memory_mb(proc.pid)
            if rss > peak:
                peak, count = rss, n
            peak_pss = max(peak_pss, pss)
            done.wait(0.2)

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    code = proc.wait()
    done.set()
    sampler.join()
    if code != 0:
        raise SystemExit(f"{' '.join(cmd)} exited {code}")
    return time.perf_counter() - start, peak, peak_pss, count


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--points", type=int, default=1000, help="points per axis (default 1000: 1,000,000)")
    parser.add_argument("--n-jobs", type=int, default=2)
    parser.add_argument("--keep", type=Path, help="work in this directory and keep it (default: a temporary one)")
    args = parser.parse_args()
    work = args.keep or Path(tempfile.mkdtemp(prefix="scale-"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        run, cache = work / "run", work / "cache"
        path = work / "scale.toml"
        text = CAMPAIGN.format(points=args.points, n_jobs=args.n_jobs, run=run.as_posix(), cache=cache.as_posix())
        path.write_text(text, encoding="utf-8")
        cmd = [sys.executable, "-m", "study", "run", str(path), "--no-progress"]
        peaks = []
        for label in ("first run", "second run (continues the finished run)"):
            wall, peak, pss, count = timed(cmd)
            peaks.append(peak)
            m = json.loads((run / "manifest.json").read_text(encoding="utf-8"))
            print(
                f"{label}: {args.points**2} evaluations, {m['evaluations_computed']} computed, "
                f"{m['evaluations_cached']} from the stores; {wall:.1f} s wall, peak RSS {peak:.0f} MB "
                f"({count} processes; peak PSS {pss:.0f} MB)",
                flush=True,
            )
        size = sum(p.stat().st_size for p in run.iterdir() if p.is_file()) / 2**20
        parquet = (run / "evaluations.parquet").stat().st_size / 2**20
        print(f"run directory {size:.0f} MB (evaluations.parquet {parquet:.0f} MB)")
        print(f"peak RSS {max(peaks):.0f} MB")
    finally:
        if args.keep is None:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
