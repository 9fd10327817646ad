"""Modal analysis of the state-space model and the paper's mode labels, decided by energy.

**Modes.** The 14 eigenvalues of the state matrix form seven modes of two roots each. A complex-conjugate pair
is one mode. Real roots (overdamped motion) are paired by the similarity of their displacement shapes: the
pairing that maximises the sum of the mass-weighted modal assurance criteria
``MAC(a, b) = |a^H M b|^2 / ((a^H M a)(b^H M b))`` over all perfect matchings of the real roots - never by
what is left over.

**Frequency and damping.** Natural frequency is the undamped one, ``f = |lambda| / 2 pi``, and the damping
ratio ``zeta = -Re(lambda) / |lambda|``. An overdamped mode (real roots ``lambda_1, lambda_2 < 0``) reports
those of the second-order system with the same characteristic polynomial ``(s - lambda_1)(s - lambda_2)``:
``f = sqrt(lambda_1 lambda_2) / 2 pi`` and ``zeta = -(lambda_1 + lambda_2) / (2 sqrt(lambda_1 lambda_2)) >= 1``,
continuous with the underdamped pair where the two roots meet (``zeta = 1``).

**Energy shares.** A mode's kinetic energy is split over seven orthonormal motion patterns of the mass-weighted
coordinates ``u = M^(1/2) x``: the three body coordinates ``z_s``, ``theta``, ``phi`` (weighted by the sprung
mass and the two inertias, so metres and radians compare physically), and four four-wheel patterns of the
wheels' mass-weighted motion, bounce ``++++``, pitch ``++--`` (front against rear), roll ``+-+-`` (left against
right) and warp ``+--+`` (in the order fl, fr, rl, rr). A real pair's shares are the mean of its two roots'.

**Labels.** Body labels first: ``body_bounce``, ``body_pitch`` and ``body_roll`` go one to one to the modes with
the largest shares of ``z_s``, ``theta`` and ``phi`` (``scipy.optimize.linear_sum_assignment`` on the shares,
which is each body coordinate's largest-share mode whenever those differ). An overdamped body motion thus gets
its overdamped mode. The four remaining modes are the wheel modes. Their wheel scores (the kinetic-energy shares
of the four-wheel patterns plus those of the per-axle patterns, front and rear in and anti-phase) split them by
symmetry: the two with the most left-right symmetric motion (bounce ``++++``, pitch ``++--``, either axle in
phase) take ``wheel_bounce`` and ``wheel_pitch``, the other two (roll ``+-+-``, warp ``+--+``, either axle in
anti-phase) ``wheel_roll`` and ``articulation``. In an interconnected suspension (``interconnected=True``)
the circuits couple the axles and a wheel mode's character changes continuously from per-axle to four-wheel
motion, so within each pair the name goes by frequency: ``wheel_bounce`` and ``articulation`` are the lower of
their pairs (the four-wheel bounce and warp, which the circuits do not stiffen; the rear-right wheel is then the
largest coordinate of ``wheel_bounce`` and ``articulation``, as the paper's one printed APR-IHPS row, Appendix 3
``Z_urr``, says), and a name moves from one mode to the other only where the pair's frequencies cross (or the
modes coalesce). In a conventional suspension the axles couple only through the body and the wheel modes are
axle-confined: the wheel labels go one to one by the wheel scores (the paper's per-axle names, Appendix 3:
``wheel_bounce`` front in phase, ``wheel_pitch`` rear in phase, ``articulation`` front anti-phase,
``wheel_roll`` rear anti-phase), which change hands only where front and rear modes mix, at a crossing of
their frequencies (veering). No threshold decides a name in either case.

Mode shapes are the displacement part of the eigenvector scaled so that its largest component is exactly 1
(mixed units, m and rad, as in the paper's Appendix 3).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache, cached_property, lru_cache
from itertools import permutations

import numpy as np
from scipy.optimize import linear_sum_assignment

from .constants import N_DOF
from .errors import UnstableSystem

__all__ = [
    "BODY_MODES",
    "MODE_LABELS",
    "ModalDecomposition",
    "Mode",
    "decompose",
    "decompose_stack",
    "energy_shares",
    "modal_decomposition",
    "mode_table",
]

MODE_LABELS = (
    "body_bounce",
    "body_roll",
    "body_pitch",
    "wheel_pitch",
    "wheel_bounce",
    "wheel_roll",
    "articulation",
)
BODY_MODES = {"bounce": "body_bounce", "pitch": "body_pitch", "roll": "body_roll"}

PATTERNS = ("z_s", "theta", "phi", "bounce ++++", "pitch ++--", "roll +-+-", "warp +--+")
"""The motion patterns of :func:`energy_shares`, in column order."""

# label -> pattern column it is scored by
_BODY = {"body_bounce": 0, "body_roll": 2, "body_pitch": 1}
_WHEEL = ("wheel_pitch", "wheel_bounce", "wheel_roll", "articulation")
# the columns of the four-wheel patterns (bounce, pitch, roll, warp) and of the per-axle patterns (front in
# phase, front anti-phase, rear in phase, rear anti-phase) that score each of _WHEEL
_WHEEL_PATTERN = [1, 0, 2, 3]
_WHEEL_AXLE = [2, 0, 3, 1]

# orthonormal map of the mass-weighted wheel motion (fl, fr, rl, rr) onto the four-wheel patterns
_FOUR_WHEEL = 0.5 * np.array([[1, 1, 1, 1], [1, 1, -1, -1], [1, -1, 1, -1], [1, -1, -1, 1]], dtype=float)

REAL_ROOT_TOL = 1e-9
"""A root is real when its imaginary part is at most this share of its modulus (dimensionless): the one tolerance
of every grouping of roots into modes, per design and as a stack (and of :mod:`model.indexes`)."""

ILL_CONDITIONED = 1e10
"""Eigenvector-matrix condition number above which modal superposition is not trusted."""


@dataclass(frozen=True)
class Mode:
    """One labelled mode.

    Attributes
    ----------
    label : str, one of :data:`MODE_LABELS`
    frequency_hz : float, undamped natural frequency, Hz
    damping_ratio : float, 1
    shape : numpy.ndarray, shape (7,), complex; largest component 1
    eigenvalues : numpy.ndarray, shape (2,), complex, rad/s
    shares : numpy.ndarray, shape (7,); kinetic-energy share of each of :data:`PATTERNS`, sums to 1
    """

    label: str
    frequency_hz: float
    damping_ratio: float
    shape: np.ndarray
    eigenvalues: np.ndarray
    shares: np.ndarray

    @property
    def overdamped(self) -> bool:
        """Whether the mode is a pair of real roots."""
        return bool(np.all(np.abs(self.eigenvalues.imag) <= REAL_ROOT_TOL * np.abs(self.eigenvalues)))


@dataclass(frozen=True)
class ModalDecomposition:
    """Eigen-decomposition ``A = V diag(lambda) V^-1`` grouped into the seven labelled modes.

    Attributes
    ----------
    eigenvalues : numpy.ndarray, shape (14,), complex, rad/s
    right : numpy.ndarray, shape (14, 14), complex; columns are eigenvectors
    left : numpy.ndarray, shape (14, 14), complex; ``inv(right)`` (NaN if ``right`` is singular)
    groups : numpy.ndarray, shape (7, 2), int; eigenvalue indices of each mode, in :data:`MODE_LABELS` order
    frequency_hz : numpy.ndarray, shape (7,), Hz; each mode's undamped natural frequency (module docstring)
    damping_ratio : numpy.ndarray, shape (7,), 1
    shares : numpy.ndarray, shape (7, 7); each mode's kinetic-energy share of each of :data:`PATTERNS`
    condition : float; 2-norm condition number of ``right`` (computed when first asked for)
    condition_bound : float; ``|right|_F |left|_F``, an upper bound of ``condition`` (not finite if ``right`` is
        singular)
    modes : tuple of Mode, in :data:`MODE_LABELS` order (built when first asked for)
    """

    eigenvalues: np.ndarray
    right: np.ndarray
    left: np.ndarray
    groups: np.ndarray
    frequency_hz: np.ndarray
    damping_ratio: np.ndarray
    shares: np.ndarray = field(repr=False)
    condition_bound: float = field(repr=False)

    @cached_property
    def condition(self) -> float:
        """2-norm condition number of ``right`` (inf if it is singular)."""
        if not np.all(np.isfinite(self.left)):
            return float("inf")
        return float(np.linalg.cond(self.right))

    @cached_property
    def reliable(self) -> bool:
        """Whether modal superposition can be trusted (condition below :data:`ILL_CONDITIONED`).

        The Frobenius-norm condition ``|V|_F |V^-1|_F`` bounds the 2-norm one from above and costs two norms,
        so the singular values are computed only when it does not settle the question."""
        if not np.isfinite(self.condition_bound):
            return False
        if self.condition_bound < ILL_CONDITIONED:
            return True
        return bool(np.isfinite(self.condition) and self.condition < ILL_CONDITIONED)

    @cached_property
    def modes(self) -> tuple[Mode, ...]:
        """The labelled modes, in :data:`MODE_LABELS` order."""
        first = self.groups[:, 0]
        shapes = self.right[:N_DOF, first].T  # (7 modes, 7 coordinates)
        peak = np.argmax(np.abs(shapes), axis=1)
        rows = np.arange(len(first))
        shapes = shapes / shapes[rows, peak][:, None]
        shapes[rows, peak] = 1.0  # z / z need not round to 1 exactly; the scaling's definition does
        return tuple(
            Mode(
                label=label,
                frequency_hz=float(self.frequency_hz[k]),
                damping_ratio=float(self.damping_ratio[k]),
                shape=shapes[k],
                eigenvalues=self.eigenvalues[self.groups[k]],
                shares=self.shares[k],
            )
            for k, label in enumerate(MODE_LABELS)
        )

    def mode(self, label: str) -> Mode:
        """The mode called ``label``."""
        return self.modes[MODE_LABELS.index(label)]


def _mass_sqrt(mass: np.ndarray) -> np.ndarray:
    """Symmetric square root of the (symmetric positive definite) mass matrix (read-only; the last 64 are kept,
    as a study's designs mostly share one mass matrix)."""
    m = np.ascontiguousarray(mass, dtype=float)
    return _cached_mass_sqrt(m.tobytes(), m.shape)


@lru_cache(maxsize=64)
def _cached_mass_sqrt(key: bytes, shape: tuple[int, ...]) -> np.ndarray:
    mass = np.frombuffer(key).reshape(shape)
    w, v = np.linalg.eigh(0.5 * (mass + mass.T))
    root = (v * np.sqrt(w)) @ v.T
    root.setflags(write=False)
    return root


def _mass_weighted(shapes: np.ndarray, mass: np.ndarray) -> np.ndarray:
    """The shapes in mass-weighted coordinates ``M^(1/2) x``, shape (n, 7)."""
    return np.asarray(shapes) @ _mass_sqrt(np.asarray(mass, dtype=float)).T


def energy_shares(shapes: np.ndarray, mass: np.ndarray) -> np.ndarray:
    """Kinetic-energy share of each motion pattern (:data:`PATTERNS`) in each displacement shape.

    Parameters
    ----------
    shapes : numpy.ndarray, shape (n, 7), complex; displacement parts of eigenvectors (any scaling)
    mass : numpy.ndarray, shape (7, 7), kg and kg m^2

    Returns
    -------
    numpy.ndarray, shape (n, 7); non-negative, each row sums to 1. Columns: the body coordinates' shares of
    ``|M^(1/2) x|^2`` and the four-wheel patterns' shares of the wheels' part (module docstring).
    """
    return _shares(_mass_weighted(shapes, mass))


def _shares(u: np.ndarray) -> np.ndarray:
    """:func:`energy_shares` of mass-weighted shapes ``u`` (..., 7)."""
    patterns = np.concatenate([u[..., :3], u[..., 3:] @ _FOUR_WHEEL.T], axis=-1)
    power = patterns.real**2 + patterns.imag**2
    return power / np.maximum(power.sum(axis=-1, keepdims=True), np.finfo(float).tiny)


def _wheel_scores(u: np.ndarray) -> np.ndarray:
    """Score of each mass-weighted shape ``u`` (..., 7) for each wheel label (``_WHEEL`` order), shape (..., 4):
    the kinetic-energy share of its four-wheel pattern plus that of its per-axle pattern (module docstring).
    Both are continuous in the shape, so the labels change only where two modes' scores tie; no threshold
    decides which reading applies."""
    tiny = np.finfo(float).tiny
    total = np.maximum(np.sum(u.real**2 + u.imag**2, axis=-1), tiny)
    w = u[..., 3:]
    four = w @ _FOUR_WHEEL.T  # bounce, pitch, roll, warp
    fl, fr, rl, rr = (w[..., k] for k in range(4))
    axle = np.stack([fl + fr, fl - fr, rl + rr, rl - rr], axis=-1) / np.sqrt(2)
    by_pattern = np.abs(four[..., _WHEEL_PATTERN]) ** 2
    by_axle = np.abs(axle[..., _WHEEL_AXLE]) ** 2
    return (by_pattern + by_axle) / total[..., None]


def _mac(shapes: np.ndarray, mass: np.ndarray) -> np.ndarray:
    """Mass-weighted modal assurance criterion between every pair of displacement shapes (..., n, 7), with
    masses (..., 7, 7): shape (..., n, n)."""
    cross = shapes.conj() @ mass @ np.swapaxes(shapes, -1, -2)
    norms = np.real(np.diagonal(cross, axis1=-2, axis2=-1))
    return np.abs(cross) ** 2 / np.maximum(norms[..., :, None] * norms[..., None, :], np.finfo(float).tiny)


def _best_matching(similarity: np.ndarray) -> list[tuple[int, int]]:
    """The perfect matching of an even number of items that maximises the summed ``similarity``."""
    n = similarity.shape[0]

    @cache
    def best(free: int) -> tuple[float, tuple[tuple[int, int], ...]]:
        if free == 0:
            return 0.0, ()
        i = (free & -free).bit_length() - 1
        rest = free & ~(1 << i)
        options = []
        for j in range(i + 1, n):
            if rest >> j & 1:
                value, pairs = best(rest & ~(1 << j))
                options.append((value + similarity[i, j], ((i, j), *pairs)))
        return max(options, key=lambda o: o[0])

    return list(best((1 << n) - 1)[1])


def _group_roots(lam: np.ndarray, shapes: np.ndarray, mass: np.ndarray) -> list[tuple[int, int]]:
    """Seven pairs of eigenvalue indices: conjugate pairs, and real roots matched by shape (MAC)."""
    tol = REAL_ROOT_TOL * np.abs(lam)
    upper = np.flatnonzero(lam.imag > tol)
    lower = list(np.flatnonzero(lam.imag < -tol))
    real = np.flatnonzero(np.abs(lam.imag) <= tol)
    pairs = []
    for k in upper:
        j = min(lower, key=lambda i: abs(lam[i] - np.conj(lam[k])))
        lower.remove(j)
        pairs.append((int(k), int(j)))
    if real.size:
        matched = _best_matching(_mac(shapes[real], mass))
        for i, j in matched:
            a, b = int(real[i]), int(real[j])
            pairs.append((a, b) if abs(lam[a]) <= abs(lam[b]) else (b, a))
    return pairs


_STACK_REAL_ROOTS = 8
"""Designs with at most this many real roots are grouped as a stack (:func:`_pairs_stack`: every perfect
matching of the real roots scored at once, 105 of 8); more take :func:`_group_roots`."""


@cache
def _matchings(size: int) -> np.ndarray:
    """Every perfect matching of ``size`` items, shape (K, size / 2, 2), in :func:`_best_matching`'s order."""

    def expand(free: tuple[int, ...]) -> list[tuple[tuple[int, int], ...]]:
        if not free:
            return [()]
        i, rest = free[0], free[1:]
        return [((i, j), *tail) for j in rest for tail in expand(tuple(k for k in rest if k != j))]

    return np.array(expand(tuple(range(size))), dtype=int).reshape(-1, size // 2, 2)


def _best_matching_stack(similarity: np.ndarray) -> np.ndarray:
    """:func:`_best_matching` of a stack of similarity matrices (m, r, r): every perfect matching scored at
    once, summed in its order, the first best in its order; shape (m, r / 2, 2). (Of matchings whose sums tie
    but for their last bits the two may pick different ones, of equal score.)"""
    options = _matchings(similarity.shape[1])  # (K, r / 2, 2)
    score = np.zeros((similarity.shape[0], options.shape[0]))
    for k in range(options.shape[1] - 1, -1, -1):  # the last pair first, as _best_matching adds them
        score = score + similarity[:, options[:, k, 0], options[:, k, 1]]
    return options[np.argmax(score, axis=1)]


def _pairs_stack(
    lam: np.ndarray, shapes: np.ndarray, mass: np.ndarray, upper: np.ndarray, lower: np.ndarray, p: int
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_group_roots` of a stack of designs with ``p`` complex pairs each: the pairs (m, 7, 2), and
    whether each design's conjugates were matched one to one (if not, it takes the per-design route).

    Eigenvalues ``lam`` (m, 14), displacement shapes (m, 14, 7), masses (m, 7, 7) and the roots above and
    below the real axis (m, 14). The real roots are paired by the perfect matching that maximises the summed
    MAC (:func:`_best_matching_stack`); the smaller magnitude first in each pair."""
    m = lam.shape[0]
    idx = np.arange(2 * N_DOF)
    complex_pairs = np.zeros((m, 0, 2), dtype=int)
    distinct = np.ones(m, dtype=bool)
    if p:
        up = np.nonzero(upper)[1].reshape(m, p)  # ascending in each row
        lo = np.nonzero(lower)[1].reshape(m, p)
        lam_up = np.take_along_axis(lam, up, axis=1)
        lam_lo = np.take_along_axis(lam, lo, axis=1)
        match = np.argmin(np.abs(lam_lo[:, None, :] - np.conj(lam_up)[:, :, None]), axis=2)
        distinct = np.all(np.diff(np.sort(match, axis=1), axis=1) > 0, axis=1)
        complex_pairs = np.stack([up, np.take_along_axis(lo, match, axis=1)], axis=2)
    r = 2 * (N_DOF - p)
    if not r:
        return complex_pairs, distinct
    real = np.sort(np.where(upper | lower, 2 * N_DOF, idx), axis=1)[:, :r]  # ascending real-root indices
    chosen = _best_matching_stack(_mac(np.take_along_axis(shapes, real[:, :, None], axis=1), mass))  # (m, r/2, 2)
    a = np.take_along_axis(real, chosen[..., 0], axis=1)
    b = np.take_along_axis(real, chosen[..., 1], axis=1)
    smaller = np.abs(np.take_along_axis(lam, a, axis=1)) <= np.abs(np.take_along_axis(lam, b, axis=1))
    real_pairs = np.stack([np.where(smaller, a, b), np.where(smaller, b, a)], axis=2)
    return np.concatenate([complex_pairs, real_pairs], axis=1), distinct


def modal_decomposition(a: np.ndarray, mass: np.ndarray, *, interconnected: bool = False) -> ModalDecomposition:
    """Eigen-decompose a 14x14 state matrix of the 7-DOF model and label its modes (module docstring).

    Parameters
    ----------
    a : numpy.ndarray, shape (14, 14); state matrix, states ``[x, x']``
    mass : numpy.ndarray, shape (7, 7); the model's mass matrix, kg and kg m^2 (weights the labels)
    interconnected : bool; whether the suspension interconnects the wheels (a PR-IHPS): it decides which
        wheel mode of each pair takes which name (module docstring)

    Returns
    -------
    ModalDecomposition

    Raises
    ------
    ValueError
        If ``a`` is not 14x14 or ``mass`` not 7x7.
    UnstableSystem
        If the system is not asymptotically stable.
    """
    a = np.asarray(a, dtype=float)
    if a.shape != (2 * N_DOF, 2 * N_DOF):
        raise ValueError(f"state matrix has shape {a.shape}; expected ({2 * N_DOF}, {2 * N_DOF})")
    lam, right = np.linalg.eig(a)
    return decompose(lam, right, mass, interconnected=interconnected)


def decompose(
    eigenvalues: np.ndarray, right: np.ndarray, mass: np.ndarray, *, interconnected: bool = False
) -> ModalDecomposition:
    """Group and label an eigendecomposition computed elsewhere (e.g. a batched ``numpy.linalg.eig``).

    Parameters
    ----------
    eigenvalues : numpy.ndarray, shape (14,), complex, rad/s
    right : numpy.ndarray, shape (14, 14), complex; eigenvectors as columns
    mass : numpy.ndarray, shape (7, 7), kg and kg m^2
    interconnected : bool; see :func:`modal_decomposition`

    Returns
    -------
    ModalDecomposition

    Raises
    ------
    ValueError
        If the shapes are wrong.
    UnstableSystem
        If an eigenvalue has a non-negative real part.
    """
    lam = np.asarray(eigenvalues, dtype=complex)
    right = np.asarray(right, dtype=complex)
    mass = np.asarray(mass, dtype=float)
    if lam.shape != (2 * N_DOF,) or right.shape != (2 * N_DOF, 2 * N_DOF):
        raise ValueError(
            f"eigendecomposition has shapes {lam.shape} and {right.shape}; expected ({2 * N_DOF},) and "
            f"({2 * N_DOF}, {2 * N_DOF})"
        )
    if mass.shape != (N_DOF, N_DOF):
        raise ValueError(f"mass matrix has shape {mass.shape}; expected ({N_DOF}, {N_DOF})")
    (modal,) = decompose_stack(lam[None], right[None], mass[None], interconnected=interconnected)
    if modal is None:
        raise UnstableSystem(f"the system is not asymptotically stable: max Re(lambda) = {lam.real.max():.3g} rad/s")
    return modal


def decompose_stack(
    eigenvalues: np.ndarray, right: np.ndarray, mass: np.ndarray, *, interconnected: bool | np.ndarray = False
) -> list[ModalDecomposition | None]:
    """:func:`decompose` of a stack of designs at once; :func:`decompose` is this with a stack of one.

    The common case - seven complex-conjugate pairs and labels that no near-tie decides - is grouped and
    labelled as arrays: the one-to-one assignments of :func:`_assign` are then exhaustive maxima over the 210
    body and 24 wheel assignments, which is what ``linear_sum_assignment`` finds. Designs with real roots or a
    near-tie (the best assignment within 1e-9 of the next) take the per-design route.

    Parameters
    ----------
    eigenvalues : numpy.ndarray, shape (n, 14), complex, rad/s
    right : numpy.ndarray, shape (n, 14, 14), complex; eigenvectors as columns
    mass : numpy.ndarray, shape (n, 7, 7), kg and kg m^2
    interconnected : bool or numpy.ndarray of bool, shape (n,); see :func:`modal_decomposition`, for the whole
        stack or per design

    Returns
    -------
    list of n ModalDecomposition, None where the design is not asymptotically stable

    Raises
    ------
    ValueError
        If the shapes do not match or an eigenvector is not finite.
    """
    # copies, read-only: the decompositions keep views of them and compute modes and condition when asked
    lam = np.array(eigenvalues, dtype=complex)
    right = np.array(right, dtype=complex)
    mass = np.asarray(mass, dtype=float)
    n = lam.shape[0] if lam.ndim == 2 else -1
    if lam.shape != (n, 2 * N_DOF) or right.shape != (n, 2 * N_DOF, 2 * N_DOF) or mass.shape != (n, N_DOF, N_DOF):
        raise ValueError(
            f"a stack of eigendecompositions has shapes {lam.shape}, {right.shape} and mass {mass.shape}; expected "
            f"(n, {2 * N_DOF}), (n, {2 * N_DOF}, {2 * N_DOF}) and (n, {N_DOF}, {N_DOF})"
        )
    if n == 0:
        return []
    if not np.all(np.isfinite(right)):
        raise ValueError("the eigenvectors are not all finite")
    flags = np.broadcast_to(np.asarray(interconnected, dtype=bool), (n,))
    lam.setflags(write=False)
    right.setflags(write=False)
    stable = np.all(lam.real < 0, axis=1)
    try:
        left = np.linalg.inv(right)
    except np.linalg.LinAlgError:  # one singular matrix in the stack: invert design by design
        left = np.stack([_inverse(r) for r in right])
    left.setflags(write=False)
    shapes = right[:, :N_DOF].transpose(0, 2, 1)  # (n, 14 roots, 7)
    u = shapes @ _mass_sqrt_stack(mass).transpose(0, 2, 1)
    root_shares, root_wheel = _shares(u), _wheel_scores(u)

    # complex pairs: each upper root with its nearest conjugate, taken in index order, then the real roots
    # matched by shape (as _group_roots does), for the designs of each number of real roots at once
    tol = REAL_ROOT_TOL * np.abs(lam)
    upper, lower = lam.imag > tol, lam.imag < -tol
    n_upper = upper.sum(axis=1)
    fast = stable & (n_upper == lower.sum(axis=1)) & (2 * (N_DOF - n_upper) <= _STACK_REAL_ROOTS)
    groups = np.zeros((n, N_DOF, 2), dtype=int)
    shares = np.zeros((n, N_DOF, N_DOF))
    for p in np.unique(n_upper[fast]):
        rows = np.flatnonzero(fast & (n_upper == p))
        pairs, distinct = _pairs_stack(lam[rows], shapes[rows], mass[rows], upper[rows], lower[rows], int(p))
        r = rows[:, None]
        mode_shares = 0.5 * (root_shares[r, pairs[..., 0]] + root_shares[r, pairs[..., 1]])
        mode_wheel = 0.5 * (root_wheel[r, pairs[..., 0]] + root_wheel[r, pairs[..., 1]])
        wn = np.sqrt(np.abs(lam[r, pairs[..., 0]]) * np.abs(lam[r, pairs[..., 1]]))
        order, decided = _assign_stack(mode_shares, mode_wheel, wn, flags[rows])
        groups[rows] = np.take_along_axis(pairs, order[:, :, None], axis=1)
        shares[rows] = np.take_along_axis(mode_shares, order[:, :, None], axis=1)
        fast[rows] = distinct & decided
    for i in np.flatnonzero(stable & ~fast):  # many real roots, unmatched conjugates or a near-tie: per design
        pairs = _group_roots(lam[i], shapes[i], mass[i])
        mode_shares = np.array([0.5 * (root_shares[i, a] + root_shares[i, b]) for a, b in pairs])
        mode_wheel = np.array([0.5 * (root_wheel[i, a] + root_wheel[i, b]) for a, b in pairs])
        wn = np.array([np.sqrt(abs(lam[i, a]) * abs(lam[i, b])) for a, b in pairs])
        order = _assign(mode_shares, mode_wheel, wn, bool(flags[i]))
        groups[i] = [pairs[k] for k in order]
        shares[i] = mode_shares[order]

    first = np.take_along_axis(lam, groups[..., 0], axis=1)
    second = np.take_along_axis(lam, groups[..., 1], axis=1)
    oscillating = np.abs(first.imag) > REAL_ROOT_TOL * np.abs(first)
    with np.errstate(invalid="ignore"):
        product = np.sqrt(first.real * second.real)
    wn = np.where(oscillating, np.abs(first), product)
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta = np.where(oscillating, -first.real / wn, -(first.real + second.real) / (2.0 * wn))
    frequency = wn / (2.0 * np.pi)
    with np.errstate(invalid="ignore", over="ignore"):
        bound = np.sqrt(_squared_norm(right) * _squared_norm(left))
    return [
        ModalDecomposition(lam[i], right[i], left[i], groups[i], frequency[i], zeta[i], shares[i], float(bound[i]))
        if stable[i]
        else None
        for i in range(n)
    ]


def _squared_norm(matrices: np.ndarray) -> np.ndarray:
    """Squared Frobenius norm of each of a stack of complex matrices (n, k, k); not finite where an entry is not."""
    return np.sum(matrices.real**2 + matrices.imag**2, axis=(1, 2))


def _inverse(matrix: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.inv(matrix)
    except np.linalg.LinAlgError:
        return np.full_like(matrix, np.nan)


def _mass_sqrt_stack(mass: np.ndarray) -> np.ndarray:
    """:func:`_mass_sqrt` of a stack (n, 7, 7); once when every design has the same mass matrix."""
    if np.all(mass == mass[:1]):
        return np.broadcast_to(_mass_sqrt(mass[0]), mass.shape)
    return np.stack([_mass_sqrt(m) for m in mass])


# exhaustive one-to-one assignments: the body labels' modes (ordered triples of 7) and the wheel labels'
# permutations of the 4 modes left
_BODY_CHOICES = np.array(list(permutations(range(N_DOF), len(_BODY))))
_WHEEL_CHOICES = np.array(list(permutations(range(len(_WHEEL)))))
_TIE = 1e-9


def _assign_stack(
    shares: np.ndarray, wheel: np.ndarray, wn: np.ndarray, interconnected: bool | np.ndarray = False
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_assign` of a stack: the mode index of each label (n, 7) in :data:`MODE_LABELS` order, and
    whether each design's assignments are decided (the best beats the next by more than ``_TIE``, and the wheel
    modes' frequencies are not within ``_TIE`` of each other)."""
    n = shares.shape[0]
    body = shares[:, :, list(_BODY.values())]  # (n, 7 modes, 3 body labels)
    score = sum(body[:, _BODY_CHOICES[:, c], c] for c in range(len(_BODY)))  # (n, 210)
    best = np.argmax(score, axis=1)
    chosen = _BODY_CHOICES[best]  # (n, 3)
    free = np.ones((n, N_DOF), dtype=bool)
    free[np.arange(n)[:, None], chosen] = False
    rest = np.nonzero(free)[1].reshape(n, len(_WHEEL))  # ascending, as _assign's
    w = np.take_along_axis(wheel, rest[:, :, None], axis=1)  # (n, 4 modes, 4 wheel labels)
    f = np.take_along_axis(wn, rest, axis=1)
    flags = np.broadcast_to(np.asarray(interconnected, dtype=bool), (n,))
    wheel_score = sum(w[:, _WHEEL_CHOICES[:, c], c] for c in range(len(_WHEEL)))  # (n, 24)
    by_score = np.take_along_axis(rest, _WHEEL_CHOICES[np.argmax(wheel_score, axis=1)], axis=1)
    by_frequency = _wheel_order(rest, w, f, True)
    order = np.concatenate([chosen, np.where(flags[:, None], by_frequency, by_score)], axis=1)
    symmetric = np.sort(w[..., 0] + w[..., 1] - w[..., 2] - w[..., 3], axis=1)
    in_pairs = np.sort(f, axis=1)
    gap = np.min(np.diff(in_pairs, axis=1), axis=1) / np.maximum(in_pairs[:, -1], np.finfo(float).tiny)
    frequency_decided = (symmetric[:, 2] - symmetric[:, 1] > _TIE) & (gap > _TIE)
    decided = (_margin(score) > _TIE) & np.where(flags, frequency_decided, _margin(wheel_score) > _TIE)
    return order, decided


def _wheel_order(rest: np.ndarray, wheel: np.ndarray, wn: np.ndarray, interconnected: bool | np.ndarray) -> np.ndarray:
    """The wheel labels' modes (..., 4) in :data:`MODE_LABELS` order from the four wheel modes ``rest`` (..., 4),
    their wheel scores (..., 4, 4) and natural frequencies (..., 4): the two most symmetric (left and right in
    phase: the bounce and pitch scores against the roll and warp ones) take ``wheel_bounce`` and
    ``wheel_pitch``, the two others ``articulation`` and ``wheel_roll``; in each pair ``wheel_bounce`` and
    ``articulation`` go to the lower frequency where ``interconnected`` (the four-wheel bounce and warp, which
    the circuits do not stiffen), to the higher otherwise."""
    symmetric = wheel[..., 0] + wheel[..., 1] - wheel[..., 2] - wheel[..., 3]
    by_symmetry = np.argsort(-symmetric, axis=-1, kind="stable")  # two symmetric modes first
    f = np.take_along_axis(wn, by_symmetry, axis=-1)
    f = np.where(np.asarray(interconnected)[..., None], -f, f)
    sym, anti = by_symmetry[..., :2], by_symmetry[..., 2:]
    sym_hi = np.where(f[..., 0] >= f[..., 1], sym[..., 0], sym[..., 1])
    sym_lo = np.where(f[..., 0] >= f[..., 1], sym[..., 1], sym[..., 0])
    anti_hi = np.where(f[..., 2] >= f[..., 3], anti[..., 0], anti[..., 1])
    anti_lo = np.where(f[..., 2] >= f[..., 3], anti[..., 1], anti[..., 0])
    local = np.stack([sym_lo, sym_hi, anti_lo, anti_hi], axis=-1)  # _WHEEL order: pitch, bounce, roll, articulation
    return np.take_along_axis(rest, local, axis=-1)


def _margin(score: np.ndarray) -> np.ndarray:
    """Best score minus the next best, per row."""
    top = np.partition(score, -2, axis=1)[:, -2:]
    return top[:, 1] - top[:, 0]


def _assign(shares: np.ndarray, wheel: np.ndarray, wn: np.ndarray, interconnected: bool = False) -> list[int]:
    """Index of the mode that gets each label, in :data:`MODE_LABELS` order: body labels first by their
    coordinates' shares, then the wheel labels among the other modes: by their wheel scores (``wheel``,
    ``_WHEEL`` order) in a conventional suspension, by symmetry and frequency (:func:`_wheel_order`, ``wn`` the
    natural frequencies) in an interconnected one."""
    chosen: dict[str, int] = {}
    body = list(_BODY)
    rows, cols = linear_sum_assignment(-shares[:, [_BODY[b] for b in body]])
    chosen |= {body[c]: int(r) for r, c in zip(rows, cols, strict=True)}
    rest = np.array([k for k in range(len(shares)) if k not in chosen.values()])
    if interconnected:
        wheel_modes = _wheel_order(rest, wheel[rest], wn[rest], True)
    else:
        rows, cols = linear_sum_assignment(-wheel[rest])
        wheel_modes = rest[rows[np.argsort(cols)]]
    chosen |= {label: int(k) for label, k in zip(_WHEEL, wheel_modes, strict=True)}
    return [chosen[label] for label in MODE_LABELS]


def mode_table(decomposition: ModalDecomposition) -> list[dict[str, float | str]]:
    """Rows ``{mode, frequency_hz, damping_ratio}`` in :data:`MODE_LABELS` order."""
    return [
        {"mode": m.label, "frequency_hz": m.frequency_hz, "damping_ratio": m.damping_ratio} for m in decomposition.modes
    ]
