"""Cost of one manoeuvre evaluation (simulation and metrics) against one random-road evaluation.

Both run in this process on the Table 1 design: the random-road evaluation is ``model.Evaluator`` on its
default grid; each manoeuvre is simulated with the exact linear solver on its default step and evaluated with
:func:`model.transient.transient_metrics`; the gas-law solver is timed once for scale. The last line ends with
the worst ratio of a linear manoeuvre evaluation to a random-road evaluation. Run:
``python benchmarks/transient.py``.
"""

from __future__ import annotations

import study  # noqa: F401  (first: one BLAS thread per process)


from _timing import best_time

from model import Evaluator
from model.manoeuvres import Braking, Bump, DoubleLaneChange, SteadySteer, StepSteer
from model.paper import configuration
from model.transient import simulate_linear, simulate_nonlinear, transient_metrics


def main() -> None:
    model = configuration("apr_ihps_optimized")
    evaluator = Evaluator()
    t_road = best_time(lambda: evaluator(model), 30)
    print(f"random-road evaluation: {t_road * 1e3:.2f} ms")
    worst = 0.0
    for manoeuvre in (Braking(), SteadySteer(), StepSteer(), DoubleLaneChange(), Bump()):
        t = best_time(lambda m=manoeuvre: transient_metrics(simulate_linear(model, m)), 30)
        steps = manoeuvre.inputs(model.vehicle.wheelbase).time.size
        worst = max(worst, t / t_road)
        print(f"{manoeuvre.kind:20s} linear: {t * 1e3:6.2f} ms for {steps} steps ({t / t_road:.2f} x random road)")
    t_nl = best_time(lambda: transient_metrics(simulate_nonlinear(model, Braking())), 2)
    print(f"braking, nonlinear gas law (solve_ivp): {t_nl * 1e3:.0f} ms ({t_nl / t_road:.0f} x random road)")
    print(f"worst linear manoeuvre evaluation / random-road evaluation: {worst:.2f}x")


if __name__ == "__main__":
    main()
