"""The cached evaluator: a run's own store first, then the shared cache, then the workers.

:meth:`CachedEvaluator.lookup` finds what is already known (designs recovered from the shared cache are copied
into the run store at once); :meth:`CachedEvaluator.record` appends what the workers computed to both stores:
found at once, on disk after :meth:`CachedEvaluator.flush` (the run flushes each step while the workers compute
the next).
Both stores belong to the run's namespace (:mod:`study.common.provenance`), so a changed model never reads them.
"""

from __future__ import annotations

import numpy as np

from .store import ResultStore

__all__ = ["CachedEvaluator"]


class CachedEvaluator:
    """Lookups and records of one run.

    Parameters
    ----------
    store : ResultStore; the run's own (``RUN/store``)
    cache : ResultStore or None; the shared cache of the namespace
    """

    def __init__(self, store: ResultStore, cache: ResultStore | None) -> None:
        self.store, self.cache = store, cache
        self.computed = self.cached = 0

    @property
    def damaged(self) -> int:
        """Damaged records skipped when the stores were read (their designs are recomputed)."""
        return self.store.damaged + (self.cache.damaged if self.cache is not None else 0)

    def lookup(self, xs: np.ndarray, n_out: int) -> tuple[np.ndarray, list[str], np.ndarray]:
        """Outputs (n, n_out) and errors of the designs already stored, and the mask of those that are not."""
        values = np.full((len(xs), n_out), np.nan)
        errors = [""] * len(xs)
        miss = np.ones(len(xs), dtype=bool)
        recovered = []
        for i, x in enumerate(xs):
            hit = self.store.get(x)
            if hit is None and self.cache is not None:
                hit = self.cache.get(x)
                if hit is not None:
                    recovered.append(i)
            if hit is not None:
                values[i], errors[i] = hit
                miss[i] = False
        if recovered:
            idx = np.array(recovered)
            self.store.put_many(xs[idx], values[idx], [errors[i] for i in recovered], durable=False)
        return values, errors, miss

    def record(self, xs: np.ndarray, values: np.ndarray, errors: list[str], computed: np.ndarray) -> None:
        """Append the designs the workers computed (``computed`` mask) to both stores; count hits and misses."""
        if computed.any():
            idx = np.flatnonzero(computed)
            self.store.put_many(xs[idx], values[idx], [errors[i] for i in idx], durable=False)
            if self.cache is not None:
                self.cache.put_many(xs[idx], values[idx], [errors[i] for i in idx], durable=False)
        self.computed += int(computed.sum())
        self.cached += int((~computed).sum())

    def get(self, x: np.ndarray) -> tuple[np.ndarray, str]:
        """The run store's outputs and error of a design it holds."""
        hit = self.store.get(x)
        if hit is None:
            raise KeyError("design not in the run store")
        return hit

    def flush(self) -> None:
        """Write and fsync what both stores buffered."""
        self.store.flush()
        if self.cache is not None:
            self.cache.flush()

    def close(self) -> None:
        """Flush both stores and close the run store's segment (the shared cache is closed by its owner)."""
        self.flush()
        self.store.close()
