"""Cost of one manoeuvre evaluation (simulation and metrics): the compiled gas-law solver against the
``solve_ivp`` reference, and the linear manoeuvres against one random-road evaluation.

Everything runs in this process on the Table 1 design (process CPU time, the least disturbed of several calls:
the machine may be shared). The random-road evaluation is ``model.Evaluator`` on its default grid; each linear
manoeuvre is simulated with the exact linear solver on its default step. The gas-law solver with unilateral tyre
contact is timed on the manoeuvres of ``campaigns/transient-liftoff.toml`` (a bump that lifts a wheel, a
3.5 m/s^2 step steer) and on braking, with ``method="compiled"`` (numba) and ``method="reference"``
(``solve_ivp``), and the worst metric difference between the two is printed (relative to the reference's value;
times in s). ``--compile`` also measures, in fresh processes, numba's import and the first call with an empty
cache (compilation) and with the cache it left (a later run).

The last line ends with the smallest nonlinear speed-up (reference / compiled) over transient-liftoff's
manoeuvres, as ``Nx``. The linear manoeuvres are also evaluated for a stack of random designs of
``campaigns/transient-design.toml``'s box at once (:func:`model.transient_stack.linear_metrics_stack`, as a
chunk of a campaign is), against the per-design path on the same designs (cost per design, worst metric
difference). Run: ``python benchmarks/transient.py [--compile]``.
"""

from __future__ import annotations

import study  # noqa: F401  (first: one BLAS thread per process)


import os
import subprocess
import sys
import tempfile

import numpy as np
from _timing import best_cpu_time

from model import Evaluator
from model.manoeuvres import Braking, Bump, DoubleLaneChange, SteadySteer, StepSteer
from model.paper import configuration
from model.transient import TRANSIENT_UNITS, simulate, transient_metrics
from model.transient_stack import linear_metrics_stack

STACK = 32
"""Designs of the stacked linear manoeuvres: a chunk of random designs of transient-design's box."""

_FIRST_CALL = """
import time
t = time.perf_counter()
import numba
t_import = time.perf_counter() - t
import study
from model.manoeuvres import Bump
from model.paper import configuration
from model.transient import simulate_nonlinear
m = configuration("apr_ihps_optimized")
t = time.perf_counter()
simulate_nonlinear(m, Bump())
print(f"{t_import:.3f} {time.perf_counter() - t:.3f}")
"""


def _worst_difference(fast: dict[str, float], ref: dict[str, float]) -> tuple[float, str]:
    """Largest difference over the metrics: absolute (s) for times, relative to the reference otherwise."""
    worst = (0.0, "")
    for k, b in ref.items():
        a = fast[k]
        if np.isnan(a) and np.isnan(b):
            continue
        d = abs(a - b) if TRANSIENT_UNITS[k] == "s" else abs(a - b) / abs(b) if b else abs(a)
        worst = max(worst, (float(d), k))
    return worst


def _compile_cost() -> None:
    with tempfile.TemporaryDirectory() as cache:
        env = os.environ | {"NUMBA_CACHE_DIR": cache}
        for label in ("empty numba cache (first run)", "with its cache (later run)"):
            out = subprocess.run(
                [sys.executable, "-c", _FIRST_CALL], env=env, capture_output=True, text=True, check=True
            ).stdout.split()
            print(f"numba import {float(out[0]):.2f} s; first bump simulation, {label}: {float(out[1]):.2f} s")


def _stack_models(n: int) -> list:
    """``n`` models of random designs of ``campaigns/transient-design.toml``'s box that evaluate."""
    from pathlib import Path

    from study.campaign.parse import load_campaign
    from study.campaign.design import FAILURES, DesignContext

    campaign = load_campaign(Path(__file__).resolve().parents[1] / "campaigns" / "transient-design.toml")
    ctx = DesignContext(campaign.base, campaign.variable_names)
    rng = np.random.default_rng(23)
    models = []
    while len(models) < n:
        x = [
            np.exp(rng.uniform(np.log(v.low), np.log(v.high))) if v.scale == "log" else rng.uniform(v.low, v.high)
            for v in campaign.variables
        ]
        try:
            models.append(ctx.model(np.array(x)))
        except FAILURES:
            continue
    return models


def _stacked_linear(manoeuvres: tuple) -> float:
    """Print the stacked linear manoeuvres' cost per design against the per-design path on :data:`STACK`
    designs; return the smallest ratio."""
    models = _stack_models(STACK)
    vehicle, road_input = models[0].vehicle, models[0].road_input
    mass, damping, stiffness = (np.array([getattr(m, k) for m in models]) for k in ("mass", "damping", "stiffness"))
    ratios = []
    for manoeuvre in manoeuvres:
        stacked = linear_metrics_stack(vehicle, mass, damping, stiffness, road_input, manoeuvre)  # numba loads once
        t_stack = (
            best_cpu_time(lambda m=manoeuvre: linear_metrics_stack(vehicle, mass, damping, stiffness, road_input, m), 5)
            / STACK
        )
        t_one = best_cpu_time(lambda m=manoeuvre: [transient_metrics(simulate(d, m)) for d in models], 3) / STACK
        worst = 0.0
        for i, d in enumerate(models):
            worst = max(
                worst,
                _worst_difference({k: v[i] for k, v in stacked.items()}, transient_metrics(simulate(d, manoeuvre)))[0],
            )
        ratios.append(t_one / t_stack)
        print(
            f"{manoeuvre.kind:20s} linear, stack of {STACK}: {t_stack * 1e3:5.2f} ms a design, per design "
            f"{t_one * 1e3:5.2f} ms ({t_one / t_stack:.1f}x; worst metric difference {worst:.1e})"
        )
    return min(ratios)


def main() -> None:
    if "--compile" in sys.argv[1:]:
        _compile_cost()
    model = configuration("apr_ihps_optimized")
    evaluator = Evaluator()
    t_road = best_cpu_time(lambda: evaluator(model), 30)
    print(f"random-road evaluation: {t_road * 1e3:.2f} ms")
    worst_linear = 0.0
    for manoeuvre in (Braking(), SteadySteer(), StepSteer(), DoubleLaneChange(), Bump()):
        t = best_cpu_time(lambda m=manoeuvre: transient_metrics(simulate(model, m)), 20)
        steps = manoeuvre.inputs(model.vehicle.wheelbase).time.size
        worst_linear = max(worst_linear, t / t_road)
        print(f"{manoeuvre.kind:20s} linear: {t * 1e3:6.2f} ms for {steps} steps ({t / t_road:.2f} x random road)")
    stack_ratio = _stacked_linear((Braking(), SteadySteer(), StepSteer(), DoubleLaneChange(), Bump()))
    transient_metrics(simulate(model, Bump(), solver="nonlinear"))  # numba loads (or compiles) its code once
    speedups, worst = [], (0.0, "")
    for label, manoeuvre, liftoff in (
        ("bump (lifts a wheel)", Bump(), True),
        ("step steer 3.5 m/s^2", StepSteer(lateral_acceleration=3.5), True),
        ("braking", Braking(), False),
    ):
        runs = {}
        for method, repeat in (("compiled", 10), ("reference", 2)):
            runs[method] = best_cpu_time(
                lambda m=manoeuvre, k=method: transient_metrics(simulate(model, m, solver="nonlinear", method=k)),
                repeat,
            )
        fast = transient_metrics(simulate(model, manoeuvre, solver="nonlinear"))
        ref = transient_metrics(simulate(model, manoeuvre, solver="nonlinear", method="reference"))
        worst = max(worst, (*_worst_difference(fast, ref), label))
        ratio = runs["reference"] / runs["compiled"]
        if liftoff:
            speedups.append(ratio)
        print(
            f"{label:20s} gas law: compiled {runs['compiled'] * 1e3:.1f} ms, solve_ivp {runs['reference'] * 1e3:.0f} "
            f"ms ({ratio:.0f}x; compiled {runs['compiled'] / t_road:.1f} x random road)"
        )
    print(f"worst metric difference, compiled against solve_ivp: {worst[0]:.2e} ({worst[2]}: {worst[1] or '-'})")
    print(f"worst linear manoeuvre evaluation / random-road evaluation: {worst_linear:.2f}x")
    print(f"linear manoeuvres, per-design path / stack of {STACK} (the smaller): {stack_ratio:.1f}x")
    print(f"gas-law manoeuvres of transient-liftoff, solve_ivp / compiled (the smaller): {min(speedups):.0f}x")


if __name__ == "__main__":
    main()
