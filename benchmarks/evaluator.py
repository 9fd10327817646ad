"""Speed of one full design evaluation against a reference built on python-control's frequency response.

Both evaluators compute the same quantities on the default grid for the same design: modal analysis, R_I,
sigma_PAD/RAD, SWS and TDF per axle and the MESD of all seven modes. The reference uses
``control.frequency_response`` for the total response and once more for each mode's projected system
``C T_j (sI - A)^-1 B`` (eq. 31), as a straightforward implementation of the paper's method would. The two are
checked to agree before timing. Run: ``python benchmarks/evaluator.py`` (needs the ``bench`` extra).
"""

from __future__ import annotations


import numpy as np
from scipy.integrate import simpson

from _timing import best_time

from model import Evaluator, FrequencyGrid, RoadInput, modal_decomposition
from model.constants import N_DOF
from model.iso2631 import weighting
from model.paper import configuration
from model.vehicle import corner_deflection_matrix, static_suspension_deflection, static_tyre_load, wheel_selector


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
    for mode, group in zip(modal.modes, modal.groups, strict=True):
        t = modal.right[:, group] @ modal.left[group, :]  # Pi_j Pi_j^-1 + c.c., real for a mode pair
        assert np.abs(t.imag).max() <= 1e-9 * np.abs(t).max()
        t = t.real
        hj = control.frequency_response(control.ss(a, b, t, np.zeros((14, 4))), w).frdata
        xj = np.einsum("oif,fis->fos", hj, src.directions)
        e = 0.5 * (
            np.einsum("fds,de,fes->fs", xj[:, N_DOF:].conj(), model.mass, xj[:, N_DOF:]).real
            + np.einsum("fds,de,fes->fs", xj[:, :N_DOF].conj(), model.stiffness, xj[:, :N_DOF]).real
        )
        out[f"D_{mode.label}"] = simpson(np.einsum("fs,fs->f", e, src.psd), x=f)
        out[f"f_{mode.label}"] = mode.frequency_hz
    return {k: float(val) for k, val in out.items()}


def main() -> None:
    import control

    road, grid = RoadInput(), FrequencyGrid()
    evaluator = Evaluator(road, grid)
    model = configuration("apr_ihps_optimized")
    ours = evaluator(model).indexes
    ref = reference_evaluation(model, road, grid)
    worst = max(abs(ours[k] / ref[k] - 1) for k in ref)
    if worst > 1e-8:
        raise SystemExit(f"the evaluators disagree (worst relative difference {worst:.2e})")
    print(
        f"python-control {control.__version__}; grid {grid.n_points} points {grid.f_min:g}-{grid.f_max:g} Hz; "
        f"{len(ref)} quantities agree to {worst:.1e}"
    )
    t_ref = best_time(lambda: reference_evaluation(model, road, grid), 5)
    t_ours = best_time(lambda: evaluator(model), 200)
    t_build = best_time(lambda: configuration("apr_ihps_optimized"), 200)
    print(f"reference (python-control) evaluation: {t_ref * 1e3:9.2f} ms")
    print(
        f"model.Evaluator evaluation:            {t_ours * 1e3:9.3f} ms  (+ {t_build * 1e3:.3f} ms to build the model)"
    )
    print(f"speed-up of model.Evaluator over the python-control reference: {t_ref / (t_ours + t_build):.1f}x")


if __name__ == "__main__":
    main()
