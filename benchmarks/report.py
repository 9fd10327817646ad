"""Report build time: ``python benchmarks/report.py RUN_DIR [REPEAT]``.

Builds RUN_DIR's report with one drawing process and with two (this one and a loky worker), REPEAT times
each, and prints the best wall time, the CPU time of this process and their ratio. The machine is shared:
read the best of several runs, and compare the two settings within one invocation.
"""

import study  # noqa: F401  (pins BLAS threads before numpy loads)

import sys
import time

from study.report import build_report


def main(directory: str, repeat: int = 3) -> None:
    build_report(directory, progress=None, n_jobs=2)  # warm the loky worker and the font caches
    results = {}
    for n_jobs in (1, 2):
        walls, cpus = [], []
        for _ in range(repeat):
            wall, cpu = time.perf_counter(), time.process_time()
            build_report(directory, progress=None, n_jobs=n_jobs)
            walls.append(time.perf_counter() - wall)
            cpus.append(time.process_time() - cpu)
        results[n_jobs] = min(walls)
        print(
            f"n_jobs {n_jobs}: best wall {min(walls):.2f} s (all {', '.join(f'{w:.2f}' for w in walls)}), "
            f"this process's CPU {min(cpus):.2f} s"
        )
    print(f"two processes over one: {results[1] / results[2]:.2f}x")


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 3)
