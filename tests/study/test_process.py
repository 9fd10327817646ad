"""What every evaluating process sets up once (:func:`study.parallel.prepare_process`): one BLAS thread and,
with glibc, a heap that keeps what a chunk frees for the next chunk."""

import platform
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

# A chunk's pattern: 40 arrays of 256 kB (above glibc's first mmap threshold, 128 kB) held together, then all
# freed; the page faults of each repetition after the first are printed.
PROBE = """
import resource, sys
import numpy as np
if sys.argv[1] == "prepared":
    from study.parallel import prepare_process
    prepare_process()
faults = []
for _ in range(8):
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    arrays = [np.ones(32768) for _ in range(40)]
    del arrays
    faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
print(max(faults[1:]))
"""

glibc = pytest.mark.skipif(
    platform.system() != "Linux" or platform.libc_ver()[0] != "glibc", reason="mallopt is glibc's"
)


def _faults(mode: str) -> int:
    out = subprocess.run(
        [sys.executable, "-c", PROBE, mode], cwd=ROOT, capture_output=True, text=True, check=True, timeout=60
    )
    return int(out.stdout)


@glibc
def test_a_prepared_process_reuses_the_memory_a_chunk_freed():
    # 10 MB a repetition is 2560 pages: glibc's default gives the heap's top back and faults it all in again
    # (the control), a prepared process faults none of it after the first repetition
    assert _faults("default") > 2000
    assert _faults("prepared") < 50


@glibc
def test_keep_heap_applies_with_glibc():
    from study.parallel import keep_heap

    assert keep_heap() is True
