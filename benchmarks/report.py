"""Report build time: ``python benchmarks/report.py RUN_DIR [REPEAT]``.

Builds RUN_DIR's report with one drawing process and with two (this one and a forked one), REPEAT times
each, and prints the best wall time, the CPU time of this process and their ratio; then times the command as a
user runs it, ``python -m study report RUN_DIR`` from a fresh interpreter (imports included), against the
import of ``study.report.pages`` alone in a fresh interpreter. The machine is shared: read the best of several runs,
and compare the settings within one invocation.
"""

import study  # noqa: F401  (pins BLAS threads before numpy loads)

import subprocess
import sys
import time

from study.report.pages import build_report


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
    command, imports = [], []
    for _ in range(repeat):
        wall = time.perf_counter()
        subprocess.run([sys.executable, "-m", "study", "report", directory], check=True, capture_output=True)
        command.append(time.perf_counter() - wall)
        wall = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import study.report.pages"], check=True)
        imports.append(time.perf_counter() - wall)
    print(
        f"command `python -m study report`: best {min(command):.2f} s (all {', '.join(f'{w:.2f}' for w in command)});"
        f" fresh `import study.report.pages` alone: best {min(imports):.2f} s ({min(imports) / min(command):.0%} of it)"
    )


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 3)
