"""Mode identity: energy-based labels, overdamped modes grouped by shape, the paper's wheel-mode names, and
continuity of every body-mode output over the design box."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from model import Evaluator, FrequencyGrid, UnstableSystem, Vehicle, modal_decomposition
from model.modal import (
    BODY_MODES,
    MODE_LABELS,
    _assign,
    _assign_stack,
    _best_matching,
    _best_matching_stack,
    _group_roots,
    _mass_weighted,
    _matchings,
    _shares,
    _wheel_scores,
    decompose,
    decompose_stack,
    energy_shares,
)
from model.paper import configuration, original_prihps
from model.system import LinearModel, interconnected_model

BODY_COORDINATE = {"body_bounce": 0, "body_pitch": 1, "body_roll": 2}


def modes_of(model):
    return modal_decomposition(model.state_space()[0], model.mass, interconnected=model.prihps is not None)


def design(capacity=None, z_a=None, z_h=None, z_r=None, **accumulator):
    """An APR-IHPS on Appendix 2's pressures, as the shipped campaigns build it (C_a sets V_p)."""
    p = original_prihps()
    acc = p.accumulator.replace(**accumulator)
    if capacity is not None:
        acc = acc.with_capacity(capacity)
    valves = {"accumulator_valve": z_a, "head_valve": z_h, "rod_valve": z_r}
    return interconnected_model(
        Vehicle(), p.replace(accumulator=acc, **{k: v for k, v in valves.items() if v is not None})
    )


def assert_body_labels_follow_the_energy(modal, mass):
    """Each body label sits on the mode where its coordinate holds the largest kinetic-energy share, whenever
    those modes are distinct (one to one is then no compromise). The shares are computed here from the
    eigenvectors and the diagonal mass matrix, independently of ``model.modal.energy_shares``."""
    m = np.diag(mass)
    assert np.allclose(mass, np.diag(m))  # no pipes: a diagonal mass matrix

    def share(k):
        power = m * np.abs(modal.right[:7, k]) ** 2
        return power / power.sum()

    shares = np.array([0.5 * (share(i) + share(j)) for i, j in modal.groups])  # (7 modes, 7 dof)
    best = {label: int(np.argmax(shares[:, dof])) for label, dof in BODY_COORDINATE.items()}
    if len(set(best.values())) == len(best):
        for label, k in best.items():
            assert MODE_LABELS[k] == label, (label, MODE_LABELS[k], shares[:, BODY_COORDINATE[label]])


# the designs of the issue: inside the paper-design box, where the old labels gave the pitch label to two
# unrelated real roots and reported D_pitch 0.436 J
ISSUE_DESIGNS = [dict(capacity=1.85e-10, z_h=3.78e7, z_r=7.16e8, z_a=z_a) for z_a in (1.0e9, 1.54e9, 1.75e9)]


@pytest.mark.parametrize("values", ISSUE_DESIGNS)
def test_issue_designs_have_physical_body_labels(values):
    model = design(**values)
    modal = modes_of(model)
    assert_body_labels_follow_the_energy(modal, model.mass)
    pitch = modal.mode("body_pitch")
    assert pitch.shares[1] > 0.8  # the pitch label is on a mode that is mostly pitch
    assert 1.0 < pitch.frequency_hz < 5.0 and pitch.damping_ratio < 1.0
    for label in BODY_MODES.values():
        assert modal.mode(label).shares[BODY_COORDINATE[label]] > 0.8


def test_issue_designs_have_no_spurious_low_pitch_energy():
    evaluator = Evaluator(grid=FrequencyGrid(n_points=600))
    d_pitch = [evaluator(design(**values)).indexes["D_pitch"] for values in ISSUE_DESIGNS]
    # once 5.70 J at Z_A = 1e9 and 0.436 J at 1.54e9: the valve moves the pitch energy by a few percent
    assert max(d_pitch) / min(d_pitch) < 1.3, d_pitch


def test_labels_follow_decoupled_oscillators_exactly():
    """Seven uncoupled oscillators, some overdamped: each coordinate is its own mode, the real roots of an
    overdamped one are paired with each other (MAC 1) however they interleave with the others' roots, and f
    and zeta are the closed forms sqrt(k/m) / 2 pi and c / (2 sqrt(k m))."""
    m = np.array([3500.0, 6500.0, 1900.0, 45.0, 45.0, 50.0, 50.0])
    k = np.array([2.3e5, 9.0e5, 1.8e5, 4.0e5, 4.1e5, 4.2e5, 4.3e5])
    zeta = np.array([1.8, 3.5, 0.2, 2.5, 0.3, 1.2, 0.25])  # four overdamped, their real roots interleaved
    c = 2.0 * zeta * np.sqrt(k * m)
    model = LinearModel(Vehicle(), np.diag(m), np.diag(c), np.diag(k), np.zeros((7, 4)), "acs")
    modal = modes_of(model)
    wn = np.sqrt(k / m) / (2 * np.pi)
    for label, dof in BODY_COORDINATE.items():
        mode = modal.mode(label)
        assert mode.frequency_hz == pytest.approx(wn[dof], rel=1e-9)
        assert mode.damping_ratio == pytest.approx(zeta[dof], rel=1e-9)
    for i, j in modal.groups:
        a, b = modal.right[:7, i], modal.right[:7, j]
        assert np.argmax(np.abs(a)) == np.argmax(np.abs(b))  # both roots of one coordinate
    found = sorted((m.frequency_hz, m.damping_ratio) for m in modal.modes)
    np.testing.assert_allclose(found, sorted(zip(wn, zeta, strict=True)), rtol=1e-9)


def test_overdamped_frequency_and_damping_are_continuous_through_critical_damping():
    m, k = 3500.0, 2.3e5
    zetas = [0.999999, 1.0000001, 1.000001]
    found = []
    for z in zetas:
        mm = np.diag([m, 6500, 1900, 45, 45, 50, 50.0])
        kk = np.diag([k, 9e5, 1.8e5, 4e5, 4.1e5, 4.2e5, 4.3e5])
        cc = np.diag(2 * np.array([z, 0.2, 0.2, 0.3, 0.3, 0.3, 0.3]) * np.sqrt(np.diag(kk) * np.diag(mm)))
        mode = modes_of(LinearModel(Vehicle(), mm, cc, kk, np.zeros((7, 4)), "acs")).mode("body_bounce")
        found.append((mode.frequency_hz, mode.damping_ratio))
    np.testing.assert_allclose([f for f, _ in found], np.sqrt(k / m) / (2 * np.pi), rtol=1e-6)
    np.testing.assert_allclose([z for _, z in found], zetas, rtol=1e-6)


def test_acs_keeps_the_papers_per_axle_wheel_names():
    """Appendix 3 (ACS): wheel bounce = front in phase, wheel pitch = rear in phase, articulation = front
    anti-phase, wheel roll = rear anti-phase; the normalising entry (the printed dash) is on that axle."""
    modal = modes_of(configuration("acs"))
    lead = {m.label: int(np.argmax(np.abs(m.shape))) for m in modal.modes}
    assert lead["wheel_bounce"] in (3, 4) and lead["articulation"] in (3, 4)
    assert lead["wheel_pitch"] in (5, 6) and lead["wheel_roll"] in (5, 6)
    s = {m.label: m.shape for m in modal.modes}
    assert s["wheel_bounce"][3] == pytest.approx(s["wheel_bounce"][4])
    assert s["articulation"][3] == pytest.approx(-s["articulation"][4])
    assert s["wheel_pitch"][5] == pytest.approx(s["wheel_pitch"][6])
    assert s["wheel_roll"][5] == pytest.approx(-s["wheel_roll"][6])


def test_apr_ihps_rear_right_wheel_leads_wheel_bounce_and_articulation():
    """Appendix 3's one printed APR-IHPS row, Z_urr: its normalising entry (a dash) is in wheel bounce and
    articulation, i.e. those two modes, and only those, have the rear-right wheel as their largest coordinate."""
    modal = modes_of(configuration("apr_ihps_original"))
    leading = {m.label for m in modal.modes if abs(m.shape[6]) >= np.abs(m.shape).max() * (1 - 1e-9)}
    assert leading == {"wheel_bounce", "articulation"}
    # and they are the four-wheel patterns their names say
    for label, pattern in (("wheel_bounce", 3), ("wheel_pitch", 4), ("wheel_roll", 5), ("articulation", 6)):
        assert modal.mode(label).shares[pattern] > 0.75, label


def test_energy_shares_compare_metres_and_radians_physically():
    """A shape 0.9 rad of pitch with 1 m of wheel motion is a pitch mode: I_theta 0.81 against about 190 kg;
    equal wheel motion on axles of 45 and 50 kg puts (sqrt 45 + sqrt 50)^2 of it in the ++++ pattern."""
    model = configuration("apr_ihps_original")
    shares = energy_shares(np.array([[0.1, 0.9, 0.0, 1.0, 1.0, 1.0, 1.0]]), model.mass)[0]
    assert shares.sum() == pytest.approx(1.0)
    assert shares[1] > 0.9
    assert shares[1] / shares[3] == pytest.approx(6500 * 0.81 / (np.sqrt(45) + np.sqrt(50)) ** 2, rel=1e-12)


def test_decompose_equals_modal_decomposition_and_checks_its_inputs():
    model = configuration("apr_ihps_optimized")
    a = model.state_space()[0]
    lam, right = np.linalg.eig(a)
    one, two = modal_decomposition(a, model.mass), decompose(lam, right, model.mass)
    np.testing.assert_array_equal(one.groups, two.groups)
    with pytest.raises(ValueError, match=r"mass matrix has shape \(3, 3\)"):
        decompose(lam, right, np.eye(3))
    with pytest.raises(UnstableSystem):
        decompose(np.abs(lam), right, model.mass)


def test_decompose_stack_equals_decompose_design_by_design():
    """A stack mixing designs with seven complex pairs, overdamped modes (real roots, matched as a stack) and an
    unstable design: the same groups, frequencies, damping ratios and shares as :func:`decompose` of each."""
    models = [design(capacity=c, z_h=z, z_r=z, z_a=z) for c in (6.5e-11, 1.85e-10, 6e-10) for z in (1e6, 3e7, 5e9)]
    models.append(configuration("acs"))
    a = np.stack([m.state_space()[0] for m in models])
    mass = np.stack([m.mass for m in models])
    lam, right = np.linalg.eig(a)
    lam[3] = np.abs(lam[3])  # unstable
    stacked = decompose_stack(lam, right, mass)
    overdamped = 0
    for i, modal in enumerate(stacked):
        if i == 3:
            assert modal is None
            with pytest.raises(UnstableSystem):
                decompose(lam[i], right[i], mass[i])
            continue
        one = decompose(lam[i], right[i], mass[i])
        np.testing.assert_array_equal(modal.groups, one.groups)
        np.testing.assert_array_equal(modal.groups, _per_design_groups(lam[i], right[i], mass[i]))
        np.testing.assert_allclose(modal.frequency_hz, one.frequency_hz, rtol=1e-14)
        np.testing.assert_allclose(modal.damping_ratio, one.damping_ratio, rtol=1e-14)
        np.testing.assert_allclose(modal.shares, one.shares, rtol=1e-12, atol=1e-15)
        assert [m.label for m in modal.modes] == list(MODE_LABELS)
        overdamped += any(m.overdamped for m in modal.modes)
    assert overdamped >= 2  # the stack did exercise the real-root route
    assert decompose_stack(lam[:0], right[:0], mass[:0]) == []
    with pytest.raises(ValueError, match="shapes"):
        decompose_stack(lam, right, mass[:1])


def _per_design_groups(lam, right, mass):
    """The groups of the per-design route alone (conjugates and MAC matching, ``linear_sum_assignment``), which
    the stack's array route must reproduce."""
    shapes = right[:7].T
    pairs = _group_roots(lam, shapes, mass)
    u = _mass_weighted(shapes, mass)
    root_shares, root_wheel = _shares(u), _wheel_scores(u)
    shares = np.array([0.5 * (root_shares[a] + root_shares[b]) for a, b in pairs])
    wheel = np.array([0.5 * (root_wheel[a] + root_wheel[b]) for a, b in pairs])
    wn = np.array([np.sqrt(abs(lam[a]) * abs(lam[b])) for a, b in pairs])
    return np.array([pairs[k] for k in _assign(shares, wheel, wn)])


@settings(max_examples=100, deadline=None)
@given(st.integers(min_value=0, max_value=2**32 - 1), st.sampled_from([2, 4, 6, 8]))
def test_stack_matching_of_real_roots_is_the_best_matching(seed, size):
    """Every perfect matching of ``size`` items, (size - 1)!! of them, scored at once: the stack picks the matching
    :func:`_best_matching` finds for random similarities; with ties (similarities rounded to one digit) one of
    equal score (the sums of equal matchings may differ in their last bit)."""
    rng = np.random.default_rng(seed)
    sim = rng.uniform(size=(size, size))
    tied = np.round(sim + sim.T, 1)
    sim = sim + sim.T
    assert _matchings(size).shape == (int(np.prod(np.arange(size - 1, 0, -2))), size // 2, 2)
    (chosen,) = _best_matching_stack(sim[None])
    assert [tuple(p) for p in chosen.tolist()] == _best_matching(sim)
    (chosen,) = _best_matching_stack(tied[None])
    best = _best_matching(tied)
    assert sum(tied[i, j] for i, j in chosen) == pytest.approx(sum(tied[i, j] for i, j in best), abs=1e-12)


@settings(max_examples=200, deadline=None)
@given(st.integers(min_value=0, max_value=2**32 - 1))
def test_exhaustive_stack_assignment_is_linear_sum_assignment(seed):
    """The stack's exhaustive one-to-one assignment gives each label the mode ``linear_sum_assignment`` gives it,
    whenever it calls the assignment decided (no near-tie)."""
    rng = np.random.default_rng(seed)
    shares = rng.dirichlet(np.ones(7), size=(6, 7))  # (designs, modes, patterns)
    wheel = rng.uniform(size=(6, 7, 4))
    wn = rng.uniform(50.0, 150.0, size=(6, 7))
    for interconnected in (False, True):
        order, decided = _assign_stack(shares, wheel, wn, interconnected)
        for k in range(6):
            if decided[k]:
                assert list(order[k]) == _assign(shares[k], wheel[k], wn[k], interconnected)


valve = st.floats(min_value=6.0, max_value=np.log10(5e9)).map(lambda e: 10.0**e)  # the valves' physical range


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    capacity=st.floats(min_value=-10.7, max_value=-8.7).map(lambda e: 10.0**e),
    z_a=valve,
    z_h=valve,
    z_r=valve,
    ride_index=st.floats(min_value=1.0, max_value=1.67),
)
def test_body_labels_are_where_the_body_energy_is(capacity, z_a, z_h, z_r, ride_index):
    """Random valid designs, heavy valves and overdamped modes included."""
    model = design(capacity, z_a, z_h, z_r, ride_index=ride_index)
    modal = modes_of(model)
    assert sorted(m.label for m in modal.modes) == sorted(MODE_LABELS)
    assert np.unique(modal.groups).size == 14
    assert_body_labels_follow_the_energy(modal, model.mass)
    for mode in modal.modes:
        assert mode.frequency_hz > 0 and mode.damping_ratio > 0
        if mode.overdamped:
            assert mode.damping_ratio >= 1.0 - 1e-9
            assert np.all(mode.eigenvalues.real < 0)


# --- continuity of the body-mode outputs along fine sweeps of each design variable -------------------------

BASES = {
    "issue": dict(capacity=1.85e-10, z_a=1.0e9, z_h=3.78e7, z_r=7.16e8),
    "appendix2": dict(capacity=None, z_a=3e8, z_h=7e8, z_r=7e8),
    "sweep_za": dict(capacity=None, z_a=3.5e8, z_h=0.0, z_r=0.0),
    "heavy": dict(capacity=1e-10, z_a=2e9, z_h=2e9, z_r=2e9),
}
SWEEPS = {
    "capacity": np.geomspace(5e-11, 6.19e-10, 200),
    "z_a": np.geomspace(1e6, 5e9, 300),
    "z_h": np.geomspace(1e6, 5e9, 300),
    "z_r": np.geomspace(1e6, 5e9, 300),
}
# the largest change between neighbouring sweep points (ratio 1.029 for the valves, 1.013 for C_a) a smooth
# output may make; the old labels jumped by factors of 2 to 13
JUMP = {"D": 0.12, "f": 0.06, "zeta": 0.12}


@pytest.mark.slow
@pytest.mark.parametrize("base", list(BASES))
@pytest.mark.parametrize("variable", list(SWEEPS))
def test_body_mode_outputs_are_continuous_along_each_variable(base, variable):
    evaluator = Evaluator(grid=FrequencyGrid(n_points=500))
    rows = []
    for value in SWEEPS[variable]:
        idx = evaluator(design(**(BASES[base] | {variable: value}))).indexes
        rows.append([idx[f"{kind}_{label}"] for label in BODY_MODES.values() for kind in ("D", "f", "zeta")])
    values = np.array(rows)
    assert np.all(np.isfinite(values))
    kinds = [kind for _ in BODY_MODES for kind in ("D", "f", "zeta")]
    names = [f"{kind}_{label}" for label in BODY_MODES.values() for kind in ("D", "f", "zeta")]
    step = np.abs(np.diff(np.log(values), axis=0))  # relative change between neighbours
    for col, (kind, name) in enumerate(zip(kinds, names, strict=True)):
        worst = int(np.argmax(step[:, col]))
        assert step[worst, col] < JUMP[kind], (
            f"{name} jumps by {np.expm1(step[worst, col]):+.1%} between {variable} = {SWEEPS[variable][worst]:.4g} "
            f"and {SWEEPS[variable][worst + 1]:.4g} ({base} base)"
        )


def test_acs_wheel_names_do_not_swap_on_a_tie():
    """An ACS whose axle-confined wheel modes split almost evenly between two four-wheel patterns (shares 0.494
    and 0.493): the per-axle names hold, so the wheel outputs do not swap along a damper sweep whose wheel
    frequencies never cross (found in review: f_wheel_bounce 17.87 -> 20.44 Hz between c_f 1838 and 1904)."""
    from model.system import conventional_model

    rows = []
    for c_f in np.linspace(1500.0, 2500.0, 60):
        vehicle = Vehicle(
            spring_rate_front=195159.0,
            spring_rate_rear=440984.0,
            damping_front=c_f,
            damping_rear=386.0,
            arb_rate_front=60033.0,
            arb_rate_rear=174711.0,
        )
        modal = modes_of(conventional_model(vehicle))
        rows.append([modal.mode(label).frequency_hz for label in MODE_LABELS[3:]])
        lead = {m.label: int(np.argmax(np.abs(m.shape))) for m in modal.modes}
        assert lead["wheel_bounce"] in (3, 4) and lead["articulation"] in (3, 4)
        assert lead["wheel_pitch"] in (5, 6) and lead["wheel_roll"] in (5, 6)
    step = np.abs(np.diff(np.log(np.array(rows)), axis=0))
    assert step.max() < 0.01, step.max()
