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
its overdamped mode. The four remaining modes get the wheel labels by the same assignment on the four-wheel
shares. A wheel mode coupled across the axles (neither axle holds more than :data:`AXLE_CONFINED` of its wheel
energy) is scored by the four-wheel patterns: ``wheel_bounce`` = bounce ``++++``, ``wheel_pitch`` = pitch
``++--``, ``wheel_roll`` = roll ``+-+-``, ``articulation`` = warp ``+--+``. In the APR-IHPS the diagonal
circuits couple the axles and the wheel modes are these patterns; the rear-right wheel is then the largest
coordinate of ``wheel_bounce`` and ``articulation``, as the paper's one printed APR-IHPS row (Appendix 3,
``Z_urr``) says. A mode confined to one axle (as in the ACS, where an axle-confined mode is an almost even mix
of two four-wheel patterns) is scored by the paper's per-axle patterns instead: ``wheel_bounce`` = front wheels
in phase, ``articulation`` = front anti-phase, ``wheel_pitch`` = rear in phase, ``wheel_roll`` = rear
anti-phase (Appendix 3). Where front and rear wheel frequencies cross (veering) per-axle names must jump.

Mode shapes are the displacement part of the eigenvector scaled so that its largest component is exactly 1
(mixed units, m and rad, as in the paper's Appendix 3).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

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

AXLE_CONFINED = 0.9
"""Share of a wheel mode's wheel kinetic energy on one axle above which it takes the per-axle names."""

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
        return bool(np.all(np.abs(self.eigenvalues.imag) <= 1e-9 * np.abs(self.eigenvalues)))


@dataclass(frozen=True)
class ModalDecomposition:
    """Eigen-decomposition ``A = V diag(lambda) V^-1`` grouped into the seven labelled modes.

    Attributes
    ----------
    eigenvalues : numpy.ndarray, shape (14,), complex, rad/s
    right : numpy.ndarray, shape (14, 14), complex; columns are eigenvectors
    left : numpy.ndarray, shape (14, 14), complex; ``inv(right)`` (NaN if ``right`` is singular)
    groups : numpy.ndarray, shape (7, 2), int; eigenvalue indices of each mode, in :data:`MODE_LABELS` order
    condition : float; 2-norm condition number of ``right``
    modes : tuple of Mode, in :data:`MODE_LABELS` order
    """

    eigenvalues: np.ndarray
    right: np.ndarray
    left: np.ndarray
    groups: np.ndarray
    condition: float
    modes: tuple[Mode, ...]

    @property
    def reliable(self) -> bool:
        """Whether modal superposition can be trusted (condition below :data:`ILL_CONDITIONED`)."""
        return bool(np.isfinite(self.condition) and self.condition < ILL_CONDITIONED)

    def mode(self, label: str) -> Mode:
        """The mode called ``label``."""
        return self.modes[MODE_LABELS.index(label)]


def _normalised_shape(vector: np.ndarray) -> np.ndarray:
    k = int(np.argmax(np.abs(vector)))
    return vector / vector[k]


def _mass_sqrt(mass: np.ndarray) -> np.ndarray:
    """Symmetric square root of the (symmetric positive definite) mass matrix."""
    w, v = np.linalg.eigh(0.5 * (mass + mass.T))
    return (v * np.sqrt(w)) @ v.T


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
    """:func:`energy_shares` of mass-weighted shapes ``u``."""
    patterns = np.concatenate([u[:, :3], u[:, 3:] @ _FOUR_WHEEL.T], axis=1)
    power = patterns.real**2 + patterns.imag**2
    return power / np.maximum(power.sum(axis=1, keepdims=True), np.finfo(float).tiny)


def _wheel_scores(u: np.ndarray) -> np.ndarray:
    """Score of each mass-weighted shape ``u`` (n, 7) for each wheel label (``_WHEEL`` order), shape (n, 4): the
    kinetic-energy share of its four-wheel pattern, or of its per-axle pattern when it is confined to one axle."""
    total = np.maximum(np.sum(u.real**2 + u.imag**2, axis=1), np.finfo(float).tiny)
    w = u[:, 3:]
    four = w @ _FOUR_WHEEL.T  # bounce, pitch, roll, warp
    axle = np.stack([w[:, 0] + w[:, 1], w[:, 0] - w[:, 1], w[:, 2] + w[:, 3], w[:, 2] - w[:, 3]], axis=1) / np.sqrt(2)
    wheel_power = np.abs(w) ** 2
    front = wheel_power[:, :2].sum(axis=1) / np.maximum(wheel_power.sum(axis=1), np.finfo(float).tiny)
    confined = np.maximum(front, 1.0 - front) > AXLE_CONFINED
    by_pattern = np.abs(four[:, _WHEEL_PATTERN]) ** 2
    by_axle = np.abs(axle[:, _WHEEL_AXLE]) ** 2
    return np.where(confined[:, None], by_axle, by_pattern) / total[:, None]


def _mac(shapes: np.ndarray, mass: np.ndarray) -> np.ndarray:
    """Mass-weighted modal assurance criterion between every pair of displacement shapes, shape (n, n)."""
    cross = shapes.conj() @ mass @ shapes.T
    norms = np.real(np.diag(cross))
    return np.abs(cross) ** 2 / np.maximum(np.outer(norms, norms), np.finfo(float).tiny)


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
    tol = 1e-9 * np.abs(lam)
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


def modal_decomposition(a: np.ndarray, mass: np.ndarray) -> ModalDecomposition:
    """Eigen-decompose a 14x14 state matrix of the 7-DOF model and label its modes (module docstring).

    Parameters
    ----------
    a : numpy.ndarray, shape (14, 14); state matrix, states ``[x, x']``
    mass : numpy.ndarray, shape (7, 7); the model's mass matrix, kg and kg m^2 (weights the labels)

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
    return decompose(lam, right, mass)


def decompose(eigenvalues: np.ndarray, right: np.ndarray, mass: np.ndarray) -> ModalDecomposition:
    """Group and label an eigendecomposition computed elsewhere (e.g. a batched ``numpy.linalg.eig``).

    Parameters
    ----------
    eigenvalues : numpy.ndarray, shape (14,), complex, rad/s
    right : numpy.ndarray, shape (14, 14), complex; eigenvectors as columns
    mass : numpy.ndarray, shape (7, 7), kg and kg m^2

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
    if not np.all(lam.real < 0):
        raise UnstableSystem(f"the system is not asymptotically stable: max Re(lambda) = {lam.real.max():.3g} rad/s")
    condition = float(np.linalg.cond(right))
    try:
        left = np.linalg.inv(right)
    except np.linalg.LinAlgError:
        left, condition = np.full_like(right, np.nan), float("inf")
    shapes = right[:N_DOF].T  # (14, 7)
    pairs = _group_roots(lam, shapes, mass)
    u = _mass_weighted(shapes, mass)
    root_shares, root_wheel = _shares(u), _wheel_scores(u)
    shares = np.array([0.5 * (root_shares[i] + root_shares[j]) for i, j in pairs])  # (7 modes, 7 patterns)
    wheel = np.array([0.5 * (root_wheel[i] + root_wheel[j]) for i, j in pairs])  # (7 modes, 4 wheel labels)
    order = _assign(shares, wheel)
    groups = np.array([pairs[k] for k in order], dtype=int)
    modes = []
    for label, (i, j), k in zip(MODE_LABELS, groups, order, strict=True):
        if abs(lam[i].imag) > 1e-9 * abs(lam[i]):
            wn = abs(lam[i])
            zeta = -lam[i].real / wn
        else:
            wn = float(np.sqrt(lam[i].real * lam[j].real))
            zeta = float(-(lam[i].real + lam[j].real) / (2.0 * wn))
        modes.append(
            Mode(
                label=label,
                frequency_hz=float(wn / (2.0 * np.pi)),
                damping_ratio=float(zeta),
                shape=_normalised_shape(right[:N_DOF, i]),
                eigenvalues=lam[[i, j]],
                shares=shares[k],
            )
        )
    return ModalDecomposition(lam, right, left, groups, condition, tuple(modes))


def _assign(shares: np.ndarray, wheel: np.ndarray) -> list[int]:
    """Index of the mode that gets each label, in :data:`MODE_LABELS` order: body labels first by their
    coordinates' shares, then the wheel labels among the other modes by their wheel scores (``_WHEEL`` order)."""
    chosen: dict[str, int] = {}
    body = list(_BODY)
    rows, cols = linear_sum_assignment(-shares[:, [_BODY[b] for b in body]])
    chosen |= {body[c]: int(r) for r, c in zip(rows, cols, strict=True)}
    rest = [k for k in range(len(shares)) if k not in chosen.values()]
    rows, cols = linear_sum_assignment(-wheel[rest])
    chosen |= {_WHEEL[c]: rest[r] for r, c in zip(rows, cols, strict=True)}
    return [chosen[label] for label in MODE_LABELS]


def mode_table(decomposition: ModalDecomposition) -> list[dict[str, float | str]]:
    """Rows ``{mode, frequency_hz, damping_ratio}`` in :data:`MODE_LABELS` order."""
    return [
        {"mode": m.label, "frequency_hz": m.frequency_hz, "damping_ratio": m.damping_ratio} for m in decomposition.modes
    ]
