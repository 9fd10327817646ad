"""What every evaluating process sets up once (:func:`study.parallel.prepare_process`): one BLAS thread and,
with glibc, a heap that keeps what a chunk frees for the next chunk, unless the environment chose glibc's malloc
policy (as a dask nanny does for its workers)."""

import os
import platform
import subprocess
import sys
from pathlib import Path

import pytest

from study.parallel import MALLOC_ENVIRONMENT

ROOT = Path(__file__).resolve().parents[2]

# A chunk's pattern: 40 arrays of 256 kB (above glibc's first mmap threshold, 128 kB) held together, then all
# freed. Prints whether keep_heap took and the most page faults of a repetition after the first.
PROBE = """
import resource, sys
import numpy as np
from study.parallel import keep_heap, prepare_process
took = False
if sys.argv[1] == "prepared":
    prepare_process()
    took = keep_heap()
faults = []
for _ in range(8):
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    arrays = [np.ones(32768) for _ in range(40)]
    del arrays
    faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
print(took, max(faults[1:]))
"""

glibc = pytest.mark.skipif(
    platform.system() != "Linux" or platform.libc_ver()[0] != "glibc", reason="mallopt is glibc's"
)


def _probe(mode: str, **environ: str) -> tuple[bool, int]:
    # a dask nanny started earlier in this process leaves MALLOC_TRIM_THRESHOLD_ in os.environ: not inherited here
    env = {k: v for k, v in os.environ.items() if k not in MALLOC_ENVIRONMENT and k != "GLIBC_TUNABLES"} | environ
    out = subprocess.run(
        [sys.executable, "-c", PROBE, mode], cwd=ROOT, env=env, capture_output=True, text=True, check=True, timeout=60
    )
    took, faults = out.stdout.split()
    return took == "True", int(faults)


@glibc
def test_a_prepared_process_reuses_the_memory_a_chunk_freed():
    # 10 MB a repetition is 2560 pages: glibc's default gives the heap's top back and faults it all in again
    # (the control), a prepared process faults none of it after the first repetition
    assert _probe("default")[1] > 2000
    took, faults = _probe("prepared")
    assert took
    assert faults < 50


@glibc
@pytest.mark.parametrize(
    "environ",
    [{"MALLOC_TRIM_THRESHOLD_": "65536"}, {"GLIBC_TUNABLES": "glibc.malloc.trim_threshold=65536"}],
    ids=["dask-nanny", "tunables"],
)
def test_a_malloc_policy_in_the_environment_stands(environ):
    took, faults = _probe("prepared", **environ)
    assert not took
    assert faults > 2000  # the environment's policy (return freed memory at once) is what the process does
