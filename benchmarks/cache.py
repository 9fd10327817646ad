"""Cost of a cache hit against the cost of an evaluation, and against a per-call ``joblib.Memory`` lookup.

Run: ``python benchmarks/cache.py``. The last line ends with the hit cost as a share of an evaluation.
"""

from __future__ import annotations

import study  # noqa: F401  (first: one BLAS thread per process)

import tempfile
import time
from pathlib import Path

import numpy as np
from joblib import Memory

from study.campaign.design import BaseConfig, DesignContext
from study.execution.store import ResultStore

VARIABLES = ("C_a", "Z_A", "Z_H", "Z_R")


def _evaluate(x: np.ndarray) -> np.ndarray:
    return _CTX.evaluate(x)[0]


_CTX = DesignContext(BaseConfig(), VARIABLES)


def main() -> None:
    rng = np.random.default_rng(0)
    xs = np.column_stack([rng.uniform(3e-10, 6e-10, 300), 10 ** rng.uniform(7, 9, (300, 3))])
    start = time.perf_counter()
    values = [_CTX.evaluate(x) for x in xs]
    t_eval = (time.perf_counter() - start) / len(xs)
    with tempfile.TemporaryDirectory() as tmp:
        store = ResultStore(Path(tmp) / "store", len(VARIABLES), _CTX.columns)
        store.put_many(xs, np.array([v for v, _ in values]), [e for _, e in values])
        store.close()
        start = time.perf_counter()
        reopened = ResultStore(Path(tmp) / "store", len(VARIABLES), _CTX.columns)
        t_open = time.perf_counter() - start
        start = time.perf_counter()
        for _ in range(20):
            for x in xs:
                reopened.get(x)
        t_hit = (time.perf_counter() - start) / (20 * len(xs))
        memory = Memory(Path(tmp) / "joblib", verbose=0)
        cached = memory.cache(_evaluate)
        for x in xs[:50]:
            cached(x)
        start = time.perf_counter()
        for x in xs[:50]:
            cached(x)
        t_memory = (time.perf_counter() - start) / 50
    print(
        f"evaluation: {t_eval * 1e3:.3f} ms; store hit: {t_hit * 1e6:.2f} us; "
        f"joblib.Memory hit: {t_memory * 1e3:.3f} ms "
        f"({t_memory / t_eval:.0%} of an evaluation); opening a store of {len(xs)} entries: {t_open * 1e3:.1f} ms"
    )
    print(
        f"cache hit cost as a share of one evaluation: {t_hit / t_eval:.4%}; "
        f"ratio evaluation / hit: {t_eval / t_hit:.0f}x"
    )


if __name__ == "__main__":
    main()
