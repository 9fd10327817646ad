"""Modal energies that stay bounded where modes coalesce (definitions: ``docs/model-energy.md``).

The paper's per-mode energy ``D_j`` is the diagonal term ``int x_j^H W x_j`` of the response's energy, ``x_j``
mode ``j``'s share of the state response and ``W = 1/2 blockdiag(K, M)`` the energy form. Where modes
coalesce their eigenvectors turn parallel: the ``x_j`` of the coalescing modes grow while their sum, the
response in their joint invariant subspace, stays finite. This module decides, from the eigenvalues and
eigenvectors alone, how strongly each pair of modes belongs together (a weight that rises continuously from 0
to 1 as their responses become inseparable), and turns each mode's weighted neighbourhood energy into its
reported energy.

Frequency-free and per design: every function acts on stacks of designs, each design alone.
"""

from __future__ import annotations

import numpy as np

from .constants import N_DOF
from .modal import REAL_ROOT_TOL

__all__ = [
    "CLUSTER_CORRELATION",
    "coalescence_weights",
    "energy_rows",
    "neighbourhoods",
    "pair_correlations",
    "split_energies",
]

CLUSTER_CORRELATION = (0.6, 0.85)
"""Correlation of two modes' responses (:func:`pair_correlations`, dimensionless, 0 to 1): at or below the first
value the pair's weight is 0 (the modes are told apart, the paper's diagonal terms are kept), at or above the
second it is 1 (one cluster), in between a smooth step."""


def _smooth_step(t: np.ndarray) -> np.ndarray:
    """``3 t^2 - 2 t^3`` of ``t`` clipped to [0, 1]: continuous with its slope, 0 at or below 0, 1 at or above 1."""
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def energy_rows(stiffness: np.ndarray, mass: np.ndarray) -> np.ndarray:
    """Rows ``E`` with ``E^T E = W = 1/2 blockdiag(K, M)``: the energy of a state ``s`` is ``|E s|^2``.

    Parameters
    ----------
    stiffness, mass : numpy.ndarray, shape (n, 7, 7); symmetric positive definite, SI units per coordinate

    Returns
    -------
    numpy.ndarray, shape (n, 14, 14); square roots of J per unit state (states ``[x, x']``)
    """
    rows = np.zeros((stiffness.shape[0], 2 * N_DOF, 2 * N_DOF))
    rows[:, :N_DOF, :N_DOF] = np.linalg.cholesky(0.5 * stiffness).transpose(0, 2, 1)
    rows[:, N_DOF:, N_DOF:] = np.linalg.cholesky(0.5 * mass).transpose(0, 2, 1)
    return rows


def _largest_singular_value_2x2(m: np.ndarray) -> np.ndarray:
    """Largest singular value of 2 x 2 matrices ``m`` (..., 2, 2), in closed form: the square root of the larger
    eigenvalue of ``m^T m``."""
    a, b, c, d = m[..., 0, 0], m[..., 0, 1], m[..., 1, 0], m[..., 1, 1]
    frobenius = a * a + b * b + c * c + d * d
    det = a * d - b * c
    return np.sqrt(0.5 * (frobenius + np.sqrt(np.maximum(frobenius * frobenius - 4.0 * det * det, 0.0))))


def pair_correlations(lam: np.ndarray, right: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """How inseparable the responses of every pair of modes are: the product of their shapes' alignment and
    their roots' spectral correlation.

    * Alignment: the cosine of the smallest principal angle between the two modes' real invariant planes
      (``Re v, Im v`` of a complex pair, the two real eigenvectors of an overdamped mode) in energy
      coordinates ``E s``; 0 orthogonal, 1 parallel.
    * Spectral correlation of two roots ``a, b``: ``2 sqrt(Re a Re b) / |conj(a) + b|``, the correlation of
      ``1 / (j w - a)`` and ``1 / (j w - b)`` over all frequencies (1 for equal roots; for two lightly damped
      roots of equal width ``1 / sqrt(1 + s^2)`` with ``s`` their distance over the sum of their half-power
      widths; near 1 for any two real roots of similar size), the largest over the modes' roots.

    Parameters
    ----------
    lam : numpy.ndarray, shape (n, 14), complex, rad/s; in mode order (roots 2 m, 2 m + 1 are mode m's, the
        upper root first for a complex pair)
    right : numpy.ndarray, shape (n, 14, 14), complex; eigenvectors as columns, in mode order
    rows : numpy.ndarray, shape (n, 14, 14); :func:`energy_rows`

    Returns
    -------
    numpy.ndarray, shape (n, 7, 7); symmetric, in [0, 1], ones on the diagonal
    """
    n = lam.shape[0]
    first = lam[:, 0::2]
    oscillating = first.imag > REAL_ROOT_TOL * np.abs(first)
    u = rows @ right  # (n, 14 states, 14 roots) in energy coordinates
    first_u, second_u = u[:, :, 0::2], u[:, :, 1::2]
    planes = np.stack(
        [
            first_u.real,
            np.where(oscillating[:, None, :], first_u.imag, second_u.real),
        ],
        axis=-1,
    )  # (n, 14, 7 modes, 2)
    basis, _ = np.linalg.qr(planes.transpose(0, 2, 1, 3))  # (n, 7, 14, 2), orthonormal
    overlap = np.einsum("njsa,nksb->njkab", basis, basis)
    alignment = np.minimum(_largest_singular_value_2x2(overlap), 1.0)  # (n, 7, 7)
    roots = lam.reshape(n, N_DOF, 2)
    a, b = roots[:, :, None, :, None], roots[:, None, :, None, :]
    tiny = np.finfo(float).tiny
    spectral = 2.0 * np.sqrt(a.real * b.real) / np.maximum(np.abs(np.conj(a) + b), tiny)
    return alignment * np.minimum(spectral.max(axis=(3, 4)), 1.0)


def coalescence_weights(lam: np.ndarray, right: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Cluster weight of every pair of modes: the smooth step of :data:`CLUSTER_CORRELATION` in their
    :func:`pair_correlations`.

    Parameters
    ----------
    lam, right, rows : as :func:`pair_correlations`

    Returns
    -------
    numpy.ndarray, shape (n, 7, 7); symmetric, zero diagonal, in [0, 1]
    """
    lo, hi = CLUSTER_CORRELATION
    weight = _smooth_step((pair_correlations(lam, right, rows) - lo) / (hi - lo))
    weight[:, np.arange(N_DOF), np.arange(N_DOF)] = 0.0
    return weight


def neighbourhoods(weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The modes whose reported energy is not their diagonal term, and their neighbourhoods: every mode with a
    positive cluster weight to another, with its row of weights (1 for the mode itself).

    Parameters
    ----------
    weights : numpy.ndarray, shape (n, 7, 7); :func:`coalescence_weights`

    Returns
    -------
    entries : numpy.ndarray, shape (k, 2), int; design and mode of each
    vectors : numpy.ndarray, shape (k, 7); the weights ``w_jk`` of mode ``j``'s neighbourhood, ``w_jj = 1``
    """
    design, mode = np.nonzero((weights > 0.0).any(axis=2))
    vectors = np.array(weights[design, mode])
    vectors[np.arange(design.size), mode] = 1.0
    return np.column_stack([design, mode]).astype(int).reshape(-1, 2), vectors.reshape(-1, N_DOF)


def split_energies(diagonal: np.ndarray, vectors: np.ndarray, mode: np.ndarray, energy: np.ndarray) -> np.ndarray:
    """Reported energies of modes in a neighbourhood: ``D_j = N_j d_j / sum_k w_jk d_k``.

    ``N_j = int e(sum_k w_jk x_k) df`` is the energy of the response of mode ``j``'s neighbourhood (the modes
    weighted by their cluster weights), ``d_k`` the paper's diagonal terms. Where every weight is 0 this is
    ``d_j``; where a set of modes are fully one cluster (weights 1 within, 0 to the others) their ``D_j``
    share the cluster's energy in proportion to their diagonal terms.

    Parameters
    ----------
    diagonal : numpy.ndarray, shape (k, 7); the diagonal terms of each entry's design's modes, J
    vectors : numpy.ndarray, shape (k, 7); :func:`neighbourhoods`
    mode : numpy.ndarray, shape (k,), int; each entry's mode
    energy : numpy.ndarray, shape (k,); the neighbourhood energies ``N_j``, J

    Returns
    -------
    numpy.ndarray, shape (k,), J
    """
    weighted = (vectors * diagonal).sum(axis=1)
    own = diagonal[np.arange(mode.size), mode]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(weighted > 0.0, energy * own / weighted, own)
