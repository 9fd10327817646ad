"""Modal analysis of the state-space model and the paper's mode labels.

Natural frequency is the undamped one, ``f = |lambda| / 2 pi``, and the damping ratio
``zeta = -Re(lambda) / |lambda|``. A mode is a complex-conjugate pair of eigenvalues; an overdamped mode is a
pair of real eigenvalues, with ``f = sqrt(lambda_1 lambda_2) / 2 pi`` and ``zeta = -(lambda_1 + lambda_2) /
(2 sqrt(lambda_1 lambda_2)) >= 1``.

Labels (the paper's, Appendix 3): each mode is projected on an orthonormal basis of motion patterns, body
bounce ``z_s``, body pitch ``theta``, body roll ``phi``, and per axle the in-phase and anti-phase wheel motion:
"wheel bounce" = front in phase, "articulation" = front anti-phase, "wheel pitch" = rear in phase,
"wheel roll" = rear anti-phase. Each mode scores, for each label, the magnitude of that body coordinate or
the mean in/anti-phase motion of that axle's wheels, relative to the mode's largest coordinate; labels are
assigned one to one by maximum total score (``scipy.optimize.linear_sum_assignment``), which reduces to "the
largest modal coordinate" whenever that is unambiguous. Mode shapes are the displacement part of the
eigenvector, scaled so that its largest component is exactly 1 (mixed units, m and rad, as in the paper).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from .constants import N_DOF
from .errors import UnstableSystem

__all__ = ["BODY_MODES", "MODE_LABELS", "ModalDecomposition", "Mode", "modal_decomposition", "mode_table"]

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

# Rows: motion pattern of each label over (z_s, theta, phi, z_fl, z_fr, z_rl, z_rr); a wheel pattern averages
# its axle's two wheels (in or anti-phase), so a pure pattern scores 1 like a body coordinate does.
PATTERNS = np.array(
    [
        [1, 0, 0, 0, 0, 0, 0],
        [0, 0, 1, 0, 0, 0, 0],
        [0, 1, 0, 0, 0, 0, 0],
        [0, 0, 0, 0, 0, 0.5, 0.5],
        [0, 0, 0, 0.5, 0.5, 0, 0],
        [0, 0, 0, 0, 0, 0.5, -0.5],
        [0, 0, 0, 0.5, -0.5, 0, 0],
    ]
)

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
    """

    label: str
    frequency_hz: float
    damping_ratio: float
    shape: np.ndarray
    eigenvalues: np.ndarray


@dataclass(frozen=True)
class ModalDecomposition:
    """Eigen-decomposition ``A = V diag(lambda) V^-1`` grouped into the seven labelled modes.

    Attributes
    ----------
    eigenvalues : numpy.ndarray, shape (14,), complex, rad/s
    right : numpy.ndarray, shape (14, 14), complex; columns are eigenvectors
    left : numpy.ndarray, shape (14, 14), complex; ``inv(right)``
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


def _pattern_scores(shapes: np.ndarray) -> np.ndarray:
    """Score of each (n, 7) displacement shape in each label's pattern, relative to its largest coordinate:
    a body coordinate's magnitude, or the mean (in or anti-phase) of an axle's wheels; shape (n, 7)."""
    return np.abs(shapes @ PATTERNS.T) / np.maximum(np.abs(shapes).max(axis=1, keepdims=True), np.finfo(float).tiny)


def modal_decomposition(a: np.ndarray) -> ModalDecomposition:
    """Eigen-decompose a 14x14 state matrix of the 7-DOF model and label its modes.

    Raises
    ------
    ValueError
        If ``a`` is not 14x14 or the system is not asymptotically stable.
    """
    a = np.asarray(a, dtype=float)
    if a.shape != (2 * N_DOF, 2 * N_DOF):
        raise ValueError(f"state matrix has shape {a.shape}; expected ({2 * N_DOF}, {2 * N_DOF})")
    lam, right = np.linalg.eig(a)
    if not np.all(lam.real < 0):
        raise UnstableSystem(f"the system is not asymptotically stable: max Re(lambda) = {lam.real.max():.3g} rad/s")
    condition = float(np.linalg.cond(right))
    left = np.linalg.inv(right)
    tol = 1e-9 * np.abs(lam)
    upper = np.flatnonzero(lam.imag > tol)
    lower = np.flatnonzero(lam.imag < -tol)
    real = np.flatnonzero(np.abs(lam.imag) <= tol)
    partner = {}
    free = list(lower)
    for k in upper:
        j = min(free, key=lambda i: abs(lam[i] - np.conj(lam[k])))
        free.remove(j)
        partner[k] = j
    groups = np.zeros((len(MODE_LABELS), 2), dtype=int)
    taken: list[int] = []
    if upper.size:
        scores = _pattern_scores(right[:N_DOF, upper].T)
        rows, cols = linear_sum_assignment(-scores)
        for r, c in zip(rows, cols, strict=True):
            groups[c] = (upper[r], partner[upper[r]])
            taken.append(int(c))
    remaining = [c for c in range(len(MODE_LABELS)) if c not in taken]
    if real.size:
        scores = _pattern_scores(right[:N_DOF, real].T)[:, np.repeat(remaining, 2)]
        rows, cols = linear_sum_assignment(-scores)
        slots: dict[int, list[int]] = {}
        for r, c in zip(rows, cols, strict=True):
            slots.setdefault(remaining[c // 2], []).append(int(real[r]))
        for label_index, members in slots.items():
            members.sort(key=lambda i: abs(lam[i]))
            groups[label_index] = members
    modes = []
    for label, (i, j) in zip(MODE_LABELS, groups, strict=True):
        if i in partner:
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
            )
        )
    return ModalDecomposition(lam, right, left, groups, condition, tuple(modes))


def mode_table(decomposition: ModalDecomposition) -> list[dict[str, float | str]]:
    """Rows ``{mode, frequency_hz, damping_ratio}`` in :data:`MODE_LABELS` order."""
    return [
        {"mode": m.label, "frequency_hz": m.frequency_hz, "damping_ratio": m.damping_ratio} for m in decomposition.modes
    ]
