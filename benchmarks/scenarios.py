"""Marginal cost of a scenario: one extra road/speed operating point, and one extra load case, as a fraction
of a full evaluation, on the batched path a campaign runs (:func:`study.execution.vectorised.evaluate_designs`).

The quick campaign's base is evaluated alone (the full evaluation: matrices, one batched eigendecomposition,
labelling, every random-road index, the statics) and with scenarios added:

* a road/speed scenario (class A at 90 km/h): the same model, so the same matrices, decomposition and
  responses at the quadrature nodes (:meth:`model.Evaluator.stack_responses`; the nodes do not depend on the
  speed); only its road's weights are applied - the PSD, the coherence and the Filon weights of its wheelbase
  delay (:meth:`model.Evaluator.evaluate_stack` with ``responses``) - target <= 0.3;
* three road/speed scenarios (class C at 30, A at 90, B at 70 km/h), per scenario;
* a road-class scenario (class C at the base's speed): its indexes are the base's scaled by the roughness ratio
  (:mod:`study.campaign.scenarios`), nothing integrated;
* a load case (340 kg, CG 0.078 m rearward): a different model, its own stack and decomposition - target <= 1.1.

Times are process CPU time per design, the best of ``--repeat`` runs of each chunk of ``--chunk`` designs (a
population); the runs repeat ``--runs`` times and each line gives every run's fraction. The last line is the
road/speed fraction (one extra scenario, the median run). Run: ``python benchmarks/scenarios.py``.
"""

from __future__ import annotations

import study  # noqa: F401  (first: one BLAS thread per process)

import argparse
from dataclasses import replace

import numpy as np
from _timing import best_cpu_time
from throughput import QUICK, designs

from study.execution.vectorised import evaluate_designs
from study.campaign.parse import load_campaign
from study.campaign.design import DesignContext
from study.campaign.scenarios import Scenario

LOADED = {
    "vehicle": {
        "sprung_mass": 3840.0,
        "pitch_inertia": 6810.0,
        "roll_inertia": 1960.0,
        "cg_to_front_axle": 1.858,
        "cg_to_rear_axle": 1.242,
    }
}
CASES = {
    "road/speed (1 extra)": [{"road_class": "A", "speed_kmh": 90.0}],
    "road/speed (3 extra, per scenario)": [
        {"road_class": "C", "speed_kmh": 30.0},
        {"road_class": "A", "speed_kmh": 90.0},
        {"speed_kmh": 70.0},
    ],
    "road class only (1 extra)": [{"road_class": "C"}],
    "load (1 extra)": [LOADED],
}


def per_design(ctx: DesignContext, xs: np.ndarray, chunk: int, repeat: int) -> float:
    """CPU time per design of the batched path over ``xs`` in chunks of ``chunk``, s."""
    chunks = np.array_split(xs, max(1, len(xs) // chunk))
    return sum(best_cpu_time(lambda c=c: evaluate_designs(ctx, c), repeat) for c in chunks) / len(xs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--designs", type=int, default=240)
    parser.add_argument("--chunk", type=int, default=80)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    campaign = load_campaign(QUICK)
    xs = designs(campaign, args.designs)
    plain = DesignContext(campaign.base, campaign.variable_names)
    contexts = {}
    for name, overrides in CASES.items():
        scenarios = tuple(Scenario(f"s{k}", 1.0, o) for k, o in enumerate(overrides))
        contexts[name] = (
            DesignContext(replace(campaign.base, scenarios=scenarios), campaign.variable_names),
            len(overrides),
        )
    evaluate_designs(plain, xs[: args.chunk])  # warm-up
    fractions: dict[str, list[float]] = {name: [] for name in CASES}
    for _ in range(args.runs):
        full = per_design(plain, xs, args.chunk, args.repeat)
        for name, (ctx, extra) in contexts.items():
            fractions[name].append((per_design(ctx, xs, args.chunk, args.repeat) - full) / extra / full)
        print(f"full evaluation (batched, chunks of {args.chunk}): {1e3 * full:.3f} ms CPU per design")
    for name, values in fractions.items():
        runs = ", ".join(f"{v:.3f}" for v in values)
        print(f"marginal cost of a {name} scenario: {np.median(values):.3f} of a full evaluation (runs: {runs})")
    print(f"road/speed scenario: {np.median(fractions['road/speed (1 extra)']):.3f} of a full evaluation")


if __name__ == "__main__":
    main()
