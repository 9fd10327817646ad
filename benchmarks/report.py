"""Report build time: ``python benchmarks/report.py RUN_DIR [REPEAT]``.

Draws RUN_DIR's report pages in this process (the tables computed once) in one process and in two through each
joblib backend the drawing could use: ``multiprocessing`` (forked workers, which inherit the tables and the
imports; what the report uses), ``loky`` (fresh worker interpreters, started afresh each time as a command would)
and ``threading``; REPEAT times each, interleaved, and prints the best wall time and all of them. Then it times
the command as a user runs it, ``python -m study report RUN_DIR`` from a fresh interpreter (imports included),
with its CPU time (children included), against the import of ``study.report.pages`` alone in a fresh
interpreter. The machine is shared: read the best of several runs, and compare the settings within one invocation.
"""

import study  # noqa: F401  (pins BLAS threads before numpy loads)

import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from study.report.data import compute_report_data
from study.report.pages import _render_in_parallel, report_pages

BACKENDS = ("multiprocessing", "loky", "threading")
SETTINGS = (("one process", 1, "multiprocessing"), *((f"two, {b}", 2, b) for b in BACKENDS))


def _drawing(directory: str, repeat: int) -> None:
    from joblib.externals.loky import get_reusable_executor

    data = compute_report_data(directory)
    pages = report_pages(data)
    with tempfile.TemporaryDirectory() as tmp:
        _render_in_parallel(pages, Path(tmp), "benchmark", 1)  # warm the font caches
        walls = {name: [] for name, _, _ in SETTINGS}
        for _ in range(repeat):
            for name, n_jobs, backend in SETTINGS:
                wall = time.perf_counter()
                _render_in_parallel(pages, Path(tmp), "benchmark", n_jobs, backend)
                walls[name].append(time.perf_counter() - wall)
                if backend == "loky":
                    get_reusable_executor().shutdown(wait=True)  # a command starts its workers afresh
    print(f"drawing {len(pages)} pages (tables computed once, in this process):")
    for name, values in walls.items():
        print(f"  {name}: best {min(values):.2f} s (all {', '.join(f'{w:.2f}' for w in values)})")


def _command(directory: str, repeat: int) -> None:
    walls, cpus, imports = [], [], []
    for _ in range(repeat):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        wall = time.perf_counter()
        subprocess.run([sys.executable, "-m", "study", "report", directory], check=True, capture_output=True)
        walls.append(time.perf_counter() - wall)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
        wall = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import study.report.pages"], check=True)
        imports.append(time.perf_counter() - wall)
    print(
        f"command `python -m study report`: best {min(walls):.2f} s (all {', '.join(f'{w:.2f}' for w in walls)}); "
        f"CPU {', '.join(f'{c:.2f}' for c in cpus)} s; fresh `import study.report.pages` alone: best "
        f"{min(imports):.2f} s ({min(imports) / min(walls):.0%} of it)"
    )


def main(directory: str, repeat: int = 3) -> None:
    _drawing(directory, repeat)
    _command(directory, repeat)


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 3)
