"""Modal energies where modes coalesce, the true total, and wheel labels without threshold jumps
(docs/model-energy.md).

Most designs are paper-design's (C_a, Z_A, Z_H, Z_R) on its base; the coalescence point is one where the wheel
pitch and wheel bounce eigenvalues nearly coincide (-29.2 + 98.1j rad/s, eigenvector condition 1e4) and the
paper's diagonal terms of those two modes reach several hundred times the response's energy. The bound is
also searched over the other shipped boxes: acs-design's (the conventional suspension, where near-critical
body modes and overdamped wheel modes coalesce on the real axis) and fair-prihps' (springs and dampers
retuned with the circuits)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import differential_evolution, minimize

from model import Evaluator
from model.energy import SATURATION_ONSET, bounded_by_total, coalescence_weights, energy_rows
from model.modal import MODE_LABELS, _mass_sqrt, modal_decomposition
from model.response import direct_response
from study.campaign.design import DesignContext
from study.campaign.parse import load_campaign
from study.execution.vectorised import evaluate_designs

COALESCENCE = np.array([5.52e-10, 4.86e7, 8.79e6, 5.51e6])  # C_a m^3/Pa, Z_A, Z_H, Z_R kg/(s m^4)
LOW = np.array([6.5e-11, 1e7, 1e5, 1e5])  # paper-design's box
HIGH = np.array([6.19e-10, 2e9, 2e9, 2e9])
D_LABELS = [f"D_{label}" for label in MODE_LABELS]
WHEEL_F = ["f_wheel_pitch", "f_wheel_bounce", "f_wheel_roll", "f_articulation"]


@pytest.fixture(scope="module")
def ctx():
    campaign = load_campaign("campaigns/paper-design.toml")
    return DesignContext(campaign.base, tuple(v.name for v in campaign.variables))


@pytest.fixture(scope="module")
def grid(ctx):
    e = ctx.evaluator
    return Evaluator(e.road, e.grid, e.comfort, e.vehicle)  # the 1200-point grid path


def _table(ctx, xs):
    values, errors = evaluate_designs(ctx, np.asarray(xs, dtype=float))
    assert not any(errors), [e for e in errors if e][:3]
    return {name: values[:, k] for k, name in enumerate(ctx.columns)}


def _state_energy(model, evaluator):
    """The response's energy integrated on the grid from a direct solve of the 7-DOF equations, J."""
    nodes = evaluator._grid
    coords = direct_response(model, nodes.frequency, nodes.sources.directions)  # (n_f, 7, n_src)
    flat = coords.transpose(1, 0, 2).reshape(7, -1)
    omega2 = np.abs(nodes.jw) ** 2
    kinetic = omega2 * np.einsum("dn,de,en->n", flat.conj(), model.mass, flat).real
    potential = np.einsum("dn,de,en->n", flat.conj(), model.stiffness, flat).real
    return 0.5 * (kinetic + potential) @ nodes.gw, flat, nodes


@pytest.mark.parametrize("x", [COALESCENCE, [1.85e-10, 3.5e8, 7e8, 7e8], [6.5e-11, 2e9, 1e5, 1e5]])
def test_total_is_the_energy_of_the_whole_response(ctx, grid, x):
    """D_total is the integral of the state's energy form (a direct solve, no modes), not the sum of the
    diagonal terms; the two agree to rounding on the same grid (modal against direct: 1e-8)."""
    model = ctx.model(np.asarray(x))
    idx = grid(model).indexes
    expected, _, _ = _state_energy(model, grid)
    assert idx["D_total"] == pytest.approx(expected, rel=1e-8)
    assert idx["D_sum_ratio"] == pytest.approx(sum(idx[k] for k in D_LABELS) / expected, rel=1e-8)
    adaptive = ctx.evaluator(model).indexes  # the reference quadrature: the grid is within its 5e-2
    assert adaptive["D_total"] == pytest.approx(expected, rel=5e-2)


def test_cluster_energy_is_the_spectral_projector_energy(ctx, grid):
    """At the coalescence point the wheel pitch and bounce modes form one cluster (weight 1); their two
    energies sum to the energy of the response projected onto their invariant subspace, built independently
    from a reordered real Schur form block-diagonalised by a Sylvester equation (1e-6: the modal sums cancel
    about four digits there)."""
    model = ctx.model(COALESCENCE)
    a, _ = model.state_space()
    modal = modal_decomposition(a, model.mass, interconnected=True)
    j, k = MODE_LABELS.index("wheel_pitch"), MODE_LABELS.index("wheel_bounce")
    order = modal.groups.ravel()
    rows = energy_rows(model.stiffness[None], model.mass[None])
    weights = coalescence_weights(modal.eigenvalues[order][None], modal.right[:, order][None], rows)[0]
    assert weights[j, 2 * k : 2 * k + 2] == pytest.approx(1.0, abs=1e-12)
    assert weights[k, 2 * j : 2 * j + 2] == pytest.approx(1.0, abs=1e-12)
    cluster = modal.eigenvalues[np.concatenate([modal.groups[j], modal.groups[k]])]

    def in_cluster(re, im):
        return bool(np.min(np.abs(cluster - (re + 1j * im))) < 1e-6 * np.abs(cluster).max())

    t, z, size = scipy.linalg.schur(a, output="real", sort=in_cluster)
    assert size == 4
    y = scipy.linalg.solve_sylvester(t[:4, :4], -t[4:, 4:], -t[:4, 4:])
    projector = z[:, :4] @ np.hstack([np.eye(4), -y]) @ z.T
    assert np.linalg.norm(projector @ projector - projector) < 1e-8 * np.linalg.norm(projector)
    _, flat, nodes = _state_energy(model, grid)
    state = np.concatenate([flat, nodes.jw[None, :] * flat])
    e = rows[0] @ (projector @ state)
    expected = (e.real**2 + e.imag**2).sum(axis=0) @ nodes.gw
    idx = grid(model).indexes
    assert idx["D_wheel_pitch"] + idx["D_wheel_bounce"] == pytest.approx(expected, rel=1e-6)
    assert max(idx[k] for k in D_LABELS) <= idx["D_total"]


def test_paper_values_unchanged_away_from_coalescence(ctx, grid):
    """Where no pair of modes has a positive cluster weight the reported energies are the paper's diagonal
    terms, ``int x_j^H W x_j`` with ``x_j = V_j V^-1_j x`` (eq. 29), computed here from the modal projectors
    alone (1e-9)."""
    rng = np.random.default_rng(7)
    checked = 0
    for x in np.exp(np.log(LOW) + rng.random((12, 4)) * np.log(HIGH / LOW)):
        model = ctx.model(x)
        a, _ = model.state_space()
        modal = modal_decomposition(a, model.mass, interconnected=True)
        order = modal.groups.ravel()
        rows = energy_rows(model.stiffness[None], model.mass[None])
        if np.any(coalescence_weights(modal.eigenvalues[order][None], modal.right[:, order][None], rows) > 0):
            continue
        _, flat, nodes = _state_energy(model, grid)
        state = np.concatenate([flat, nodes.jw[None, :] * flat])
        idx = grid(model).indexes
        for label, g in zip(MODE_LABELS, modal.groups, strict=True):
            x_j = rows[0] @ ((modal.right[:, g] @ modal.left[g, :]) @ state)
            expected = (x_j.real**2 + x_j.imag**2).sum(axis=0) @ nodes.gw
            assert idx[f"D_{label}"] == pytest.approx(expected, rel=1e-9), label
        checked += 1
    assert checked >= 6


def _wheel_separation(ctx, x):
    """Smallest separation of two symmetric wheel modes of design ``x``: the distance of their poles over the
    sum of their half-power widths."""
    model = ctx.model(np.exp(x))
    modal = modal_decomposition(model.state_space()[0], model.mass, interconnected=True)
    lam = modal.eigenvalues[modal.groups[[3, 4], 0]]
    return abs(lam[0] - lam[1]) / (abs(lam[0].real) + abs(lam[1].real))


@pytest.mark.slow
def test_every_mode_energy_is_bounded_by_the_total_over_the_box(ctx):
    """5000 random designs of paper-design's box, then a search towards coalescence (Nelder-Mead on the
    separation of the two symmetric wheel modes from the coalescence point and from random starts, every
    visited design kept): no D_j above 1.05 times the total; the search does reach the coalescence."""
    rng = np.random.default_rng(2019)
    xs = [np.exp(np.log(LOW) + rng.random((5000, 4)) * np.log(HIGH / LOW))]
    visited: list[np.ndarray] = []
    lo, hi = np.log(LOW), np.log(HIGH)

    def objective(x):
        x = np.clip(x, lo, hi)
        visited.append(np.exp(x))
        return _wheel_separation(ctx, x)

    best = np.inf
    for start in [np.log(COALESCENCE), *(lo + rng.random((3, 4)) * (hi - lo))]:
        result = minimize(objective, start, method="Nelder-Mead", options={"maxfev": 250, "xatol": 1e-9})
        best = min(best, result.fun)
    assert best < 1e-3  # within 0.1 % of the modes' width: a coalescence
    xs.append(np.array(visited))
    table = _table(ctx, np.vstack(xs))
    total = table["D_total"]
    energies = np.column_stack([table[k] for k in D_LABELS])
    assert np.all(np.isfinite(total)) and np.all(total > 0)
    assert np.nanmax(energies / total[:, None]) <= 1.05
    assert np.all(np.isfinite(energies))


def test_energies_continuous_through_a_coalescence(ctx):
    """2000 points along Z_H through the coalescence point: no D_j steps by more than 1 % of the total between
    neighbours, though the paper's diagonal terms there reach hundreds of times the total."""
    xs = np.repeat(COALESCENCE[None], 2000, axis=0)
    xs[:, 2] = COALESCENCE[2] * np.geomspace(0.7, 1.4, 2000)
    table = _table(ctx, xs)
    total = table["D_total"]
    for name in [*D_LABELS, "D_total"]:
        steps = np.abs(np.diff(table[name])) / total[:-1]
        assert steps.max() <= 0.01, (name, steps.max(), xs[np.argmax(steps), 2])
    assert np.all(np.column_stack([table[k] for k in D_LABELS]) <= 1.05 * total[:, None])
    assert min(_wheel_separation(ctx, np.log(x)) for x in xs[::50]) < 0.02  # it does pass the coalescence


def _axle_share(ctx, x):
    """Largest share one axle holds of a wheel mode's wheel kinetic energy, over the four wheel modes."""
    model = ctx.model(x)
    modal = modal_decomposition(model.state_space()[0], model.mass, interconnected=True)
    u = modal.right[:7, modal.groups[3:, 0]].T @ _mass_sqrt(model.mass).T
    power = np.abs(u[:, 3:]) ** 2
    front = power[:, :2].sum(axis=1) / power.sum(axis=1)
    return np.maximum(front, 1.0 - front).max()


@pytest.mark.parametrize(
    ("base", "axis", "low", "high"),
    [
        ([1.64e-10, 3.56e7, 1.46e5, 4.26e8], 3, 3.0e8, 6.0e8),  # through the point, along Z_R
        ([2.4e-10, 3.51e7, 2.79e8, 3.19e7], 0, 6.5e-11, 6.19e-10),  # along C_a
        ([3.40e-10, 1.83e7, 2.4e8, 1.67e7], 2, 1e5, 2e9),  # along Z_H
    ],
)
def test_wheel_labels_continuous_where_no_frequency_crosses(ctx, base, axis, low, high):
    """Sweeps across the axle-confinement share 0.9 (where the former threshold rule swapped names): every
    wheel label keeps its branch, each f_ and D_ of a wheel mode moves by less than 0.1 Hz and 5 % of the
    total between neighbours (the swapped branches are 1 Hz apart)."""
    xs = np.repeat(np.asarray(base, dtype=float)[None], 400, axis=0)
    xs[:, axis] = np.geomspace(low, high, 400)
    shares = [_axle_share(ctx, x) for x in xs[::20]]
    assert min(shares) < 0.9 < max(shares)  # the sweep does cross the former threshold
    table = _table(ctx, xs)
    for name in WHEEL_F:
        assert np.abs(np.diff(table[name])).max() < 0.1, name
    for name in D_LABELS[3:]:
        assert (np.abs(np.diff(table[name])) / table["D_total"][:-1]).max() < 0.05, name


def test_a_campaign_can_use_the_sum_ratio_and_it_does_not_scale_with_roughness(ctx):
    """D_sum_ratio is an output like any other (here an objective), and, energies over an energy, the same on
    a road four times as rough, as the scenarios' roughness scaling assumes (1e-12: the same nodes)."""
    from pathlib import Path

    from study.campaign.parse import parse_campaign
    from study.campaign.scenarios import scaled_outputs

    text = Path("campaigns/quick.toml").read_text().replace('index = "D_roll"', 'index = "D_sum_ratio"')
    campaign = parse_campaign(text, "quick-with-ratio.toml")
    assert "D_sum_ratio" in campaign.objectives
    model = ctx.model(COALESCENCE)
    smooth = ctx.evaluator(model).indexes
    e = ctx.evaluator
    road = e.road.replace(roughness=4 * e.road.roughness)
    rough = Evaluator(road, e.grid, e.comfort, e.vehicle, method="adaptive")(model).indexes
    assert rough["D_sum_ratio"] == pytest.approx(smooth["D_sum_ratio"], rel=1e-12)
    assert rough["D_total"] == pytest.approx(4 * smooth["D_total"], rel=1e-12)
    assert scaled_outputs(smooth, 4.0)["D_sum_ratio"] == pytest.approx(smooth["D_sum_ratio"], rel=1e-15)


# acs-design's box: a near-critical body pitch mode and an overdamped wheel bounce mode with nearly parallel
# shapes, their nearest roots 0.16 apart (relative to their size); the same with the wheel pitch mode as a third;
# the paper's diagonal terms there are 47 and 110 times the response's energy
ACS_COALESCENCE = np.array([50403.56, 59420.93, 10306.81, 8679.84, 137977.0, 34875.98])  # N/m, N s/m, N m/rad
ACS_TRIPLE = np.array([67819.96, 41335.11, 10769.94, 11199.47, 34107.99, 90229.57])
ACS_NEAR_CRITICAL = np.array([46397.17, 128860.62, 10115.97, 5127.06, 52823.86, 88191.54])
# the largest D_j / D_total a search found in acs-design's box before the bound (1.16, D_wheel_bounce): heavily
# damped modes that overlap without coalescing (wheel bounce overdamped, body pitch near critical, D_sum_ratio 3)
ACS_OVERLAP = np.array([45347.36, 47010.08, 9738.52, 11769.09, 0.0, 70905.65])


def _box(path):
    """A shipped campaign's context and a map from the unit cube to its box (log or linear per variable)."""
    campaign = load_campaign(path)
    context = DesignContext(campaign.base, tuple(v.name for v in campaign.variables))
    lo = np.array([v.low for v in campaign.variables])
    hi = np.array([v.high for v in campaign.variables])
    log = np.array([v.scale == "log" for v in campaign.variables])
    safe_lo, safe_hi = np.where(log, lo, 1.0), np.where(log, hi, 1.0)

    def design(u):
        u = np.clip(u, 0.0, 1.0)
        return np.where(log, safe_lo * (safe_hi / safe_lo) ** u, lo + u * (hi - lo))

    return context, design


def _worst_share(context, xs):
    """Each design's largest D_j over its D_total (1), and its table."""
    table = _table(context, xs)
    energies = np.column_stack([table[k] for k in D_LABELS])
    assert np.all(np.isfinite(energies)) and np.all(table["D_total"] > 0)
    return energies.max(axis=1) / table["D_total"], table


def _search_bound(path, n_random, generations, seed):
    """The largest D_j / D_total over ``n_random`` random designs of a shipped box, then a differential
    evolution towards the largest share from the worst of them (each generation one batched evaluation);
    returns the worst share found, the random designs' table, and the search's gain over the random worst."""
    context, design = _box(path)
    rng = np.random.default_rng(seed)
    u = rng.random((n_random, len(context.variables)))
    share, table = _worst_share(context, design(u))
    start = u[np.argsort(-share)[: 5 * u.shape[1]]]
    found = differential_evolution(
        lambda v: -_worst_share(context, design(v.T))[0],
        [(0.0, 1.0)] * u.shape[1],
        init=start,
        maxiter=generations,
        vectorized=True,
        updating="deferred",
        polish=False,
        tol=0.0,
        seed=seed,
    )
    return max(share.max(), -found.fun), table, -found.fun - share.max()


@pytest.mark.parametrize(
    "path", ["campaigns/acs-design.toml", pytest.param("campaigns/fair-prihps.toml", marks=pytest.mark.slow)]
)
def test_every_mode_energy_is_bounded_over_the_other_boxes(path):
    """2000 random designs of the box, then 15 generations of a search towards the largest D_j / D_total from the
    30-40 worst: no D_j above 1.05 times the total. The random designs include overdamped modes (real roots)."""
    worst, table, _ = _search_bound(path, 2000, 15, 2019)
    assert worst <= 1.05
    assert max(table[f"zeta_{label}"].max() for label in MODE_LABELS) > 1.0  # real roots are in the sample


@pytest.mark.validation
@pytest.mark.parametrize(
    "path",
    [
        "campaigns/acs-design.toml",
        "campaigns/fair-prihps.toml",
        "campaigns/paper-design.toml",
        "campaigns/quick.toml",
        "campaigns/sweep-zh-zr.toml",
    ],
)
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_every_mode_energy_is_bounded_in_a_long_search(path, seed):
    """The bound over 20000 random designs of every shipped box the batched evaluator runs without scenarios,
    and 80 generations of the search, from three seeds."""
    worst, _, _ = _search_bound(path, 20000, 80, seed)
    assert worst <= 1.05


@pytest.mark.parametrize(
    ("x", "cluster"),
    [(ACS_COALESCENCE, ("body_pitch", "wheel_bounce")), (ACS_TRIPLE, ("body_pitch", "wheel_pitch", "wheel_bounce"))],
)
def test_coalescing_modes_of_the_conventional_suspension_share_their_energy(x, cluster):
    """At the acs-design points where body pitch and wheel bounce coalesce on the real axis, alone or with wheel
    pitch (the paper's diagonal terms above 40 times the total), the modes are one neighbourhood (each has weight
    1 to a root of each other) and every D_j is within the total."""
    context, _ = _box("campaigns/acs-design.toml")
    model = context.model(x)
    modal = modal_decomposition(model.state_space()[0], model.mass, interconnected=False)
    order = modal.groups.ravel()
    rows = energy_rows(model.stiffness[None], model.mass[None])
    weights = coalescence_weights(modal.eigenvalues[order][None], modal.right[:, order][None], rows)[0]
    trio = [MODE_LABELS.index(label) for label in cluster]
    to_mode = weights.reshape(7, 7, 2).max(axis=2)  # a mode's largest weight to a root of another mode
    assert np.min(to_mode[np.ix_(trio, trio)] + np.eye(len(trio))) == pytest.approx(1.0, abs=1e-12)
    _, flat, nodes = _state_energy(model, context.evaluator)
    state = np.concatenate([flat, nodes.jw[None, :] * flat])
    diagonal = []
    for j in trio:
        x_j = rows[0] @ ((modal.right[:, modal.groups[j]] @ modal.left[modal.groups[j], :]) @ state)
        diagonal.append((x_j.real**2 + x_j.imag**2).sum(axis=0) @ nodes.gw)
    share, table = _worst_share(context, x[None])
    assert max(diagonal) > 40 * table["D_total"][0]  # the paper's diagonal terms: far above the total
    assert share[0] <= 1.0


def _same_modes(table):
    """Whether each pair of neighbouring sweep points has the same modes under the same labels: every f_ and
    zeta_ within 2 % (a label that changes hands moves its frequency by tens of per cent)."""
    same = np.ones(len(table["D_total"]) - 1, dtype=bool)
    for label in MODE_LABELS:
        for name in (f"f_{label}", f"zeta_{label}"):
            same &= np.abs(np.diff(table[name])) <= 0.02 * np.abs(table[name][:-1])
    return same


def test_energies_continuous_through_critical_damping():
    """2000 points along c_s_front of acs-design's box: body pitch passes through critical damping (a complex
    pair turning into two real roots) while the overdamped wheel bounce mode shares its slow root's energy with
    it; no D_j steps by more than 1 % of the total between any two neighbours (also where, past critical
    damping, the four real roots of the two modes change partners and labels), none exceeds the total."""
    context, _ = _box("campaigns/acs-design.toml")
    xs = np.repeat(ACS_NEAR_CRITICAL[None], 2000, axis=0)
    xs[:, 2] = np.geomspace(7e3, 1.2e4, 2000)
    share, table = _worst_share(context, xs)
    assert table["zeta_body_pitch"].min() < 1.0 < table["zeta_body_pitch"].max()  # it does cross critical damping
    assert table["zeta_wheel_bounce"].max() > 1.0
    assert _same_modes(table).mean() > 0.99  # the four real roots change partners at one point only
    total = table["D_total"]
    for name in [*D_LABELS, "D_total"]:
        steps = np.abs(np.diff(table[name])) / total[:-1]
        assert steps.max() <= 0.01, (name, steps.max(), xs[np.argmax(steps), 2])
    assert share.max() <= 1.0


@pytest.mark.parametrize(
    ("x", "axis", "low", "high", "step"),
    [
        (ACS_NEAR_CRITICAL, 3, 1e3, 1.2e4, 0.01),
        (ACS_COALESCENCE, 3, 1e3, 1.2e4, 0.01),
        (ACS_OVERLAP, 0, 4e4, 2.5e5, 0.01),
        pytest.param(ACS_OVERLAP, 1, 4e4, 2.5e5, 0.01, marks=pytest.mark.slow),
        (ACS_OVERLAP, 4, 0.0, 1.5e5, 0.01),
        pytest.param(ACS_OVERLAP, 5, 0.0, 1.5e5, 0.01, marks=pytest.mark.slow),
        pytest.param(ACS_TRIPLE, 2, 1e3, 1.2e4, 0.06, marks=pytest.mark.slow),
        pytest.param(ACS_TRIPLE, 3, 1e3, 1.2e4, 0.06, marks=pytest.mark.slow),
    ],
)
def test_energies_continuous_over_the_conventional_box_where_labels_stay(x, axis, low, high, step):
    """2000 points along a variable of acs-design's box through the coalescences and the overlap above: between
    neighbours with the same modes under the same labels (:func:`_same_modes`) no D_j steps by more than
    ``step`` of the total; none exceeds the total. (Where overdamped modes trade labels or real roots, the
    labels' energies move with them.) Near the triple coalescence the shares follow the three modes' rapidly
    changing diagonal terms: continuous, but up to 5 % of the total between neighbours there."""
    context, _ = _box("campaigns/acs-design.toml")
    xs = np.repeat(x[None], 2000, axis=0)
    xs[:, axis] = np.geomspace(low, high, 2000) if low > 0 else np.linspace(low, high, 2000)
    share, table = _worst_share(context, xs)
    same = _same_modes(table)
    assert same.mean() > 0.99  # labels change hands at a few points only
    total = table["D_total"]
    for name in [*D_LABELS, "D_total"]:
        steps = np.abs(np.diff(table[name]))[same] / total[:-1][same]
        assert steps.max() <= step, (name, steps.max())
    assert share.max() <= 1.0


def test_overlapping_modes_are_bounded_by_the_total():
    """At ACS_OVERLAP no pair of modes coalesces, yet the paper's diagonal term of wheel bounce exceeds the
    response's energy (the modes' cross terms cancel: D_sum_ratio near 3); the reported energy is compressed
    below the total (:func:`model.energy.bounded_by_total`), on the batched and the per-design path alike."""
    context, _ = _box("campaigns/acs-design.toml")
    model = context.model(ACS_OVERLAP)
    modal = modal_decomposition(model.state_space()[0], model.mass, interconnected=False)
    rows = energy_rows(model.stiffness[None], model.mass[None])
    _, flat, nodes = _state_energy(model, context.evaluator)
    state = np.concatenate([flat, nodes.jw[None, :] * flat])
    g = modal.groups[MODE_LABELS.index("wheel_bounce")]
    x_j = rows[0] @ ((modal.right[:, g] @ modal.left[g, :]) @ state)
    share, table = _worst_share(context, ACS_OVERLAP[None])
    assert (x_j.real**2 + x_j.imag**2).sum(axis=0) @ nodes.gw > 1.1 * table["D_total"][0]
    assert SATURATION_ONSET < share[0] < 1.0
    single = context.evaluator(model).indexes
    for name in D_LABELS:
        assert single[name] == pytest.approx(table[name][0], rel=1e-9), name


@pytest.mark.parametrize("x", [ACS_COALESCENCE, ACS_TRIPLE, ACS_NEAR_CRITICAL, ACS_OVERLAP])
def test_grid_path_splits_the_energies_as_the_batched_path(x):
    """The grid path (per design, the plotted spectra's) and the batched adaptive path compute the
    neighbourhoods, the real roots' own terms and the bound separately; at these heavily damped acs-design points
    both quadratures are converged, so every D_j agrees to 1e-6 of the total (a wrong contraction of the real
    roots' own terms on the grid path once put them 0.57 of the total apart)."""
    context, _ = _box("campaigns/acs-design.toml")
    e = context.evaluator
    grid = Evaluator(e.road, e.grid, e.comfort, e.vehicle)
    model = context.model(x)
    batched, single = e(model).indexes, grid(model).indexes
    assert single["D_total"] == pytest.approx(batched["D_total"], rel=1e-6)
    for name in D_LABELS:
        assert single[name] == pytest.approx(batched[name], abs=1e-6 * batched["D_total"]), name


@given(
    share=st.floats(min_value=0.0, max_value=1e6, allow_nan=False),
    total=st.floats(min_value=1e-6, max_value=1e6, allow_nan=False),
)
def test_bounded_by_total_is_the_identity_below_its_onset_and_below_the_total_above(share, total):
    """``bounded_by_total`` keeps energies up to the onset share, stays below the total, increases and is never
    steeper than the identity (so it adds no step to a sweep); its value and slope are continuous at the
    onset (1e-12)."""
    energy = np.array([[share * total, 1.001 * share * total]])
    out = bounded_by_total(energy, np.array([[total]]))
    if share <= SATURATION_ONSET:
        assert out[0, 0] == pytest.approx(energy[0, 0], rel=1e-15)
    assert out[0, 0] <= total and out[0, 1] <= total
    assert 0.0 <= out[0, 1] - out[0, 0] <= 0.001 * share * total * (1 + 1e-9)
    onset = SATURATION_ONSET * total
    near = bounded_by_total(np.array([[onset * (1 - 1e-9), onset * (1 + 1e-9)]]), np.array([[total]]))
    assert (near[0, 1] - near[0, 0]) / (2e-9 * onset) == pytest.approx(1.0, abs=1e-5)
