"""The adaptive evaluator against the grid path and a python-control reference, on the same random designs.

Designs (``--designs``, default 500): a third from the quick campaign's box (C_a, Z_A, Z_H, Z_R), a third
APR-IHPS designs with small valve coefficients and soft dampers, a third ACS designs with damper rates down
to 150 N s/m (0.3 % damping in the lightest mode). For each index the script prints the worst relative
difference over the designs of

* the adaptive evaluator (``Evaluator(method="adaptive")``) from the grid path on 20000 points (the converged
  reference),
* today's grid path (``Evaluator()``, 1200 points) from the same reference,
* the grid path from a reference built on python-control's frequency response on the same 1200 points (for
  ``--control`` designs, default all; it checks the grid path itself).

Timing (models built beforehand; every evaluator includes its modal decomposition; process CPU time, the best
of several runs, as the machine is shared): the grid path design by design, the adaptive evaluator design by
design, and the adaptive evaluator on chunks of 80 designs (a quick-campaign population, what a study's
worker gets) as a stack: the stacked state matrices (:func:`model.batch.state_space_stack`), one batched
``numpy.linalg.eig``, :func:`model.modal.decompose_stack` and :meth:`model.Evaluator.evaluate_stack`, as
:func:`study.execution.vectorised.evaluate_designs` does. The last line is the
speed-up of the stacked adaptive evaluator over the grid path. Run: ``python benchmarks/evaluator.py``
(needs the ``bench`` extra).
"""

from __future__ import annotations

import study  # noqa: F401  (first: one BLAS thread per process)

import argparse
import time

import numpy as np
from scipy.integrate import simpson

from _timing import best_cpu_time, best_time

from model import PRIHPS, Accumulator, Evaluator, FrequencyGrid, RoadInput, Vehicle, modal_decomposition
from model.batch import MatrixStack, state_space_stack
from model.constants import N_DOF
from model.iso2631 import weighting
from model.modal import decompose_stack
from model.system import conventional_model, interconnected_model
from model.vehicle import corner_deflection_matrix, static_suspension_deflection, static_tyre_load, wheel_selector

REFERENCE_POINTS = 20000


def reference_evaluation(model, road: RoadInput, grid: FrequencyGrid) -> dict[str, float]:
    """The same indexes, computed with python-control."""
    import control

    a, b = model.state_space()
    v = model.vehicle
    f = grid.frequencies()
    w = 2 * np.pi * f
    src = road.sources(f, v.wheelbase)
    x_rows = np.vstack([np.eye(N_DOF)[1:3], corner_deflection_matrix(v), wheel_selector()])
    c = np.vstack([np.hstack([x_rows, np.zeros((10, N_DOF))]), a[N_DOF]])  # + bounce acceleration row
    d = np.vstack([np.zeros((10, 4)), b[N_DOF]])
    h = control.frequency_response(control.ss(a, b, c, d), w).frdata  # (n_out, n_in, n_freq)
    y = np.einsum("oif,fis->fos", h, src.directions)
    y[:, 6:10] -= src.directions
    p = np.einsum("fos,fs->fo", np.abs(y) ** 2, src.psd)
    out = {"R_I": np.sqrt(simpson(p[:, 10] * np.abs(weighting("Wk", f)) ** 2, x=f))}
    var = simpson(p[:, :10], x=f, axis=0)
    out["sigma_PAD"], out["sigma_RAD"] = np.sqrt(var[0]), np.sqrt(var[1])
    d0, f0 = static_suspension_deflection(v), static_tyre_load(v)
    for axle, sl in (("front", slice(0, 2)), ("rear", slice(2, 4))):
        out[f"gamma_SWS_{axle}"] = np.sqrt(var[2:6][sl].mean()) / d0[sl].mean()
        out[f"gamma_TDF_{axle}"] = v.tyre_rate * np.sqrt(var[6:10][sl].mean()) / f0[sl].mean()
    modal = modal_decomposition(a, model.mass)
    if not modal.reliable:
        return {k: float(val) for k, val in out.items()}
    for mode, group in zip(modal.modes, modal.groups, strict=True):
        t = modal.right[:, group] @ modal.left[group, :]  # Pi_j Pi_j^-1 + c.c., real for a mode pair
        t = t.real
        hj = control.frequency_response(control.ss(a, b, t, np.zeros((14, 4))), w).frdata
        xj = np.einsum("oif,fis->fos", hj, src.directions)
        e = 0.5 * (
            np.einsum("fds,de,fes->fs", xj[:, N_DOF:].conj(), model.mass, xj[:, N_DOF:]).real
            + np.einsum("fds,de,fes->fs", xj[:, :N_DOF].conj(), model.stiffness, xj[:, :N_DOF]).real
        )
        out[f"D_{mode.label}"] = simpson(np.einsum("fs,fs->f", e, src.psd), x=f)
    return {k: float(val) for k, val in out.items()}


def random_designs(n: int, seed: int = 2026) -> list:
    """The benchmark's designs (module docstring)."""
    rng = np.random.default_rng(seed)
    log = lambda lo, hi: float(10 ** rng.uniform(np.log10(lo), np.log10(hi)))  # noqa: E731
    models = []
    for i in range(n):
        kind = i % 3
        if kind == 0:  # the quick campaign's box
            prihps = PRIHPS(
                head_valve=log(1e7, 2e9),
                rod_valve=log(1e7, 2e9),
                accumulator_valve=log(1e7, 2e9),
                accumulator=Accumulator().with_capacity(log(5e-11, 6.19e-10)),
            )
            models.append(interconnected_model(Vehicle(), prihps))
        elif kind == 1:  # small valves, soft dampers
            vehicle = Vehicle(damping_front=log(150.0, 3e3), damping_rear=log(150.0, 3e3))
            prihps = PRIHPS(
                head_valve=log(1e4, 1e8),
                rod_valve=log(1e4, 1e8),
                accumulator_valve=log(1e5, 1e8),
                accumulator=Accumulator().with_capacity(log(5e-11, 1e-9)),
            )
            models.append(interconnected_model(vehicle, prihps))
        else:  # ACS damper-rate corner
            models.append(conventional_model(Vehicle(damping_front=log(150.0, 5e3), damping_rear=log(150.0, 5e3))))
    return models


def _relative(a: dict[str, float], b: dict[str, float], keys) -> dict[str, float]:
    return {k: abs(a[k] / b[k] - 1.0) for k in keys if abs(b[k]) > 1e-300 and np.isfinite(b[k])}


def _stacked(evaluator: Evaluator, models: list) -> dict[str, np.ndarray]:
    """What a study's worker does with a chunk (:func:`study.execution.vectorised.evaluate_designs`): the stacked state
    matrices (:func:`model.batch.state_space_stack`), one batched eigendecomposition, grouped and labelled as a
    stack (:func:`model.modal.decompose_stack`), then the stacked evaluation."""
    if any(not np.array_equal(m.road_input, models[0].road_input) for m in models):
        raise SystemExit("the benchmark's designs must share their road input matrix")
    stack = MatrixStack(
        *(np.stack([getattr(m, name) for m in models]) for name in ("mass", "damping", "stiffness")),
        models[0].road_input,
    )
    a, b = state_space_stack(stack)
    lam, right = np.linalg.eig(a)
    modals = decompose_stack(lam, right, stack.mass, interconnected=np.array([m.prihps is not None for m in models]))
    return evaluator.evaluate_stack(stack.mass, stack.damping, stack.stiffness, b, modals)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--designs", type=int, default=500)
    parser.add_argument("--control", type=int, help="designs checked against python-control (default all)")
    args = parser.parse_args()
    import control

    models = random_designs(args.designs)
    road = RoadInput()
    grid, adaptive = Evaluator(road), Evaluator(road, method="adaptive")
    fine = Evaluator(road, FrequencyGrid(n_points=REFERENCE_POINTS))
    zeta = [
        min(m.damping_ratio for m in modal_decomposition(model.state_space()[0], model.mass).modes) for model in models
    ]
    print(
        f"{len(models)} designs (lightest damping ratio {min(zeta):.4f} to {max(zeta):.3f}); "
        f"reference: grid path on {REFERENCE_POINTS} points; python-control {control.__version__}"
    )
    keys = [k for k in grid.index_names() if not k.startswith(("f_", "zeta_"))]
    worst_new, worst_old = ({k: 0.0 for k in keys} for _ in range(2))
    worst_control: dict[str, float] = {}
    stacked = _stacked(adaptive, models)
    n_control = len(models) if args.control is None else args.control
    start = time.perf_counter()
    for i, model in enumerate(models):
        ref = fine(model).indexes
        new = adaptive(model).indexes
        old = grid(model).indexes
        for k, err in _relative(new, ref, keys).items():
            worst_new[k] = max(worst_new[k], err)
            if abs(stacked[k][i] / new[k] - 1.0) > 1e-12:
                raise SystemExit(f"the stacked evaluator differs from the per-design one in {k} (design {i})")
        for k, err in _relative(old, ref, keys).items():
            worst_old[k] = max(worst_old[k], err)
        if i < n_control:
            ctl = reference_evaluation(model, road, grid.grid)
            for k, err in _relative(old, ctl, ctl.keys()).items():
                worst_control[k] = max(worst_control.get(k, 0.0), err)
    checked = time.perf_counter() - start
    print(f"worst relative difference per index (python-control on {n_control} designs; {checked:.0f} s)")
    print(f"{'index':24s} {'adaptive vs 20000':>18s} {'grid 1200 vs 20000':>19s} {'grid vs control':>16s}")
    for k in keys:
        ctl = f"{worst_control[k]:16.1e}" if k in worst_control else f"{'-':>16s}"
        print(f"{k:24s} {worst_new[k]:18.1e} {worst_old[k]:19.1e} {ctl}")
    worst_ctl = f"{max(worst_control.values()):16.1e}" if worst_control else ""
    print(f"{'worst':24s} {max(worst_new.values()):18.1e} {max(worst_old.values()):19.1e} {worst_ctl}")

    # the machine is shared: process CPU times, each the best of several runs (per design, or per chunk of a
    # population of 80 designs for the stack, as a study's worker gets them)
    sample = models[:: max(1, len(models) // 60)]
    t_grid = sum(best_cpu_time(lambda m=m: grid(m), 10) for m in sample) / len(sample)
    t_adaptive = sum(best_cpu_time(lambda m=m: adaptive(m), 10) for m in sample) / len(sample)
    chunks = [models[k : k + 80] for k in range(0, len(models), 80)]
    states = [(np.stack([m.state_space()[0] for m in c]), np.stack([m.mass for m in c])) for c in chunks]
    t_modal = sum(best_cpu_time(lambda a=a, m=m: decompose_stack(*np.linalg.eig(a), m), 5) for a, m in states) / len(
        models
    )
    t_stack = sum(best_cpu_time(lambda c=c: _stacked(adaptive, c), 5) for c in chunks) / len(models)
    t_control = best_time(lambda: reference_evaluation(models[0], road, grid.grid), 2)
    print(f"python-control reference: {t_control * 1e3:8.2f} ms per design")
    print(f"grid path (1200 points):  {t_grid * 1e3:8.3f} ms per design")
    print(f"adaptive, per design:     {t_adaptive * 1e3:8.3f} ms per design ({t_grid / t_adaptive:.1f}x)")
    print(
        f"adaptive, stacked:        {t_stack * 1e3:8.3f} ms per design, of which {t_modal * 1e3:.3f} ms is the "
        "batched eigendecomposition, grouping and labelling"
    )
    print(f"speed-up of the stacked adaptive evaluator over the grid path: {t_grid / t_stack:.1f}x")


if __name__ == "__main__":
    main()
