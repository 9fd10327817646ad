"""End-to-end evaluation throughput per core on the quick campaign: batched against the per-design path.

The quick campaign's designs (``--designs`` random vectors in its box, log-scaled as the campaign says) are
evaluated in this process, everything included (model building, modal analysis, all random-road indexes,
the static roll moment and the gas-law steady roll, the outputs in column order), three ways:

* today's per-design path: :meth:`DesignContext.evaluate` design by design with the grid evaluator
  (1200 points), as ``evaluate_chunk`` did before;
* the per-design path with the adaptive evaluator (the studies' evaluator now);
* the batched path, :func:`study.execution.vectorised.evaluate_designs` on chunks of a population (80 designs, what a
  worker gets at ``n_jobs=1``) and of 10 (the loky work-sharing chunks at ``n_jobs=2``).

Times are process CPU time, the best of ``--repeat`` runs of each chunk (the machine is shared). The batched
outputs are checked against the per-design adaptive ones (1e-12) first. The last line is the speed-up of the
batched path over today's per-design path. Run: ``python benchmarks/throughput.py``.
"""

from __future__ import annotations

import study  # noqa: F401  (first: one BLAS thread per process)

import argparse
from pathlib import Path

import numpy as np
from _timing import best_cpu_time

from model import Evaluator
from study.execution.vectorised import evaluate_designs
from study.campaign.parse import load_campaign
from study.campaign.design import DesignContext

QUICK = Path(__file__).resolve().parents[1] / "campaigns" / "quick.toml"


def designs(campaign, n: int, seed: int = 7) -> np.ndarray:
    """``n`` random design vectors in the campaign's box, shape (n, n_var)."""
    rng = np.random.default_rng(seed)
    columns = []
    for v in campaign.variables:
        if v.scale == "log":
            columns.append(10 ** rng.uniform(np.log10(v.low), np.log10(v.high), n))
        else:
            columns.append(rng.uniform(v.low, v.high, n))
    return np.column_stack(columns)


def chunked(fn, xs: np.ndarray, size: int, repeat: int) -> float:
    """CPU time per design of ``fn`` over ``xs`` in chunks of ``size``, s."""
    return sum(best_cpu_time(lambda c=c: fn(c), repeat) for c in np.array_split(xs, max(1, len(xs) // size))) / len(xs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--designs", type=int, default=400)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    campaign = load_campaign(QUICK)
    base, names = campaign.base, campaign.variable_names
    xs = designs(campaign, args.designs)
    batched = DesignContext(base, names)
    today = DesignContext(base, names)
    today.evaluator = Evaluator(base.road(), base.frequency_grid(), base.comfort_point(), base.vehicle_parameters())

    values, errors = evaluate_designs(batched, xs)
    for i, x in enumerate(xs):
        one, error = batched.evaluate(x)
        if error != errors[i] or not np.allclose(values[i], one, rtol=1e-12, atol=0, equal_nan=True):
            raise SystemExit(f"the batched path differs from the per-design path at design {i}")
    failed = sum(bool(e) for e in errors)
    print(f"quick campaign box, {len(xs)} designs ({failed} failed designs, per-design messages); outputs agree")

    def per_design(ctx):
        return lambda chunk: [ctx.evaluate(x) for x in chunk]

    t_today = chunked(per_design(today), xs, 80, args.repeat)
    t_adaptive = chunked(per_design(batched), xs, 80, args.repeat)
    t_80 = chunked(lambda c: evaluate_designs(batched, c), xs, 80, args.repeat)
    t_10 = chunked(lambda c: evaluate_designs(batched, c), xs, 10, args.repeat)
    print(f"per design, grid evaluator (today):  {t_today * 1e3:7.3f} ms per evaluation")
    print(f"per design, adaptive evaluator:      {t_adaptive * 1e3:7.3f} ms per evaluation")
    print(f"batched, chunks of 80:               {t_80 * 1e3:7.3f} ms per evaluation")
    print(f"batched, chunks of 10:               {t_10 * 1e3:7.3f} ms per evaluation")
    print(f"batched (80) over the per-design path with the same evaluator: {t_adaptive / t_80:.1f}x")
    print(f"speed-up of the batched path (chunks of 80) over today's per-design path: {t_today / t_80:.1f}x")


if __name__ == "__main__":
    main()
