"""Cost of one manoeuvre evaluation (simulation and metrics) against one random-road evaluation.

Both run in this process on the Table 1 design: the random-road evaluation is ``model.Evaluator`` on its
default grid; each manoeuvre is simulated with the exact linear solver on its default step and evaluated with
:func:`model.transient.transient_metrics`; the gas-law solver with unilateral tyre contact is timed on the
manoeuvres of ``campaigns/transient-liftoff.toml`` (a bump that lifts a wheel, a step steer) and on braking,
and once with bilateral tyres for the cost of the contact events. The ISO 2631-1 weighting (frequency domain,
exact) is timed against the recursive bilinear filter it replaced. The last line ends with the worst ratio of
a linear manoeuvre evaluation to a random-road evaluation. Run: ``python benchmarks/transient.py``.
"""

from __future__ import annotations

import study  # noqa: F401  (first: one BLAS thread per process)


import numpy as np
from _timing import best_time
from scipy.signal import bilinear, sosfilt

from model import Evaluator
from model.iso2631 import weighted_history, weighting_stages
from model.manoeuvres import Braking, Bump, DoubleLaneChange, SteadySteer, StepSteer
from model.paper import configuration
from model.transient import simulate, simulate_nonlinear, transient_metrics


def _bilinear_sections(step: float, name: str) -> np.ndarray:
    """The replaced discretisation: each stage through the bilinear transform (no pre-warping)."""
    sos = []
    for b, a in weighting_stages(name):
        bz, az = bilinear(b, a, fs=1.0 / step)
        sos.append(np.concatenate([np.pad(bz, (3 - len(bz), 0)), np.pad(az, (3 - len(az), 0))]))
    return np.array(sos)


def main() -> None:
    model = configuration("apr_ihps_optimized")
    evaluator = Evaluator()
    t_road = best_time(lambda: evaluator(model), 30)
    print(f"random-road evaluation: {t_road * 1e3:.2f} ms")
    worst = 0.0
    for manoeuvre in (Braking(), SteadySteer(), StepSteer(), DoubleLaneChange(), Bump()):
        t = best_time(lambda m=manoeuvre: transient_metrics(simulate(model, m)), 20)
        steps = manoeuvre.inputs(model.vehicle.wheelbase).time.size
        worst = max(worst, t / t_road)
        print(f"{manoeuvre.kind:20s} linear: {t * 1e3:6.2f} ms for {steps} steps ({t / t_road:.2f} x random road)")
    for label, manoeuvre in (
        ("bump (lifts a wheel)", Bump()),
        ("step steer 3.5 m/s^2", StepSteer(lateral_acceleration=3.5)),
        ("braking", Braking()),
    ):
        t_nl = best_time(lambda m=manoeuvre: transient_metrics(simulate(model, m, solver="nonlinear")), 2)
        print(f"{label:20s} gas law, unilateral tyres: {t_nl * 1e3:.0f} ms ({t_nl / t_road:.0f} x random road)")
    t_bi = best_time(lambda: simulate_nonlinear(model, Bump(), unilateral=False), 2)
    t_uni = best_time(lambda: simulate_nonlinear(model, Bump()), 2)
    print(f"bump simulation, unilateral / bilateral tyres: {t_uni / t_bi:.2f}x")
    x = np.random.default_rng(0).standard_normal(Braking().inputs(3.1).time.size)
    t_fft = best_time(lambda: weighted_history(x, 2e-3, "Wk"), 50)
    sos = _bilinear_sections(2e-3, "Wk")  # designed once, as the old code cached it
    t_iir = best_time(lambda: sosfilt(sos, x), 50)
    print(f"Wk weighting of {x.size} samples: exact {t_fft * 1e3:.2f} ms, bilinear {t_iir * 1e3:.2f} ms")
    print(f"worst linear manoeuvre evaluation / random-road evaluation: {worst:.2f}x")


if __name__ == "__main__":
    main()
