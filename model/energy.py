"""Modal energies that stay bounded where modes coalesce (definitions: ``docs/model-energy.md``).

The paper's per-mode energy ``D_j`` is the diagonal term ``int x_j^H W x_j`` of the response's energy, ``x_j``
mode ``j``'s share of the state response and ``W = 1/2 blockdiag(K, M)`` the energy form. Where two modes
coalesce their eigenvectors turn parallel: ``x_j`` and ``x_k`` grow like one over the separation while their
sum, the response in the pair's invariant subspace, stays finite. This module decides, from the eigenvalues and
eigenvectors alone, which pairs of modes are treated as one cluster and how much (a weight that rises
continuously from 0 to 1 as the pair comes close), and splits a cluster's energy among its two labels.

Frequency-free and per design: every function acts on stacks of designs, each design alone.
"""

from __future__ import annotations

import numpy as np

from .constants import N_DOF
from .modal import REAL_ROOT_TOL

__all__ = [
    "CLUSTER_ALIGNMENT",
    "CLUSTER_SEPARATION",
    "coalescence_weights",
    "coalescing_pairs",
    "energy_rows",
    "split_energies",
]

CLUSTER_SEPARATION = (0.05, 0.2)
"""Separation of two modes, ``|lambda_a - lambda_b| / (|Re lambda_a| + |Re lambda_b|)`` for their nearest roots
(dimensionless: the distance of the poles over the sum of their half-power widths): at or below the first
value the pair is fully one cluster, at or above the second not at all (weight 0), in between a smooth step."""

CLUSTER_ALIGNMENT = (0.5, 0.8)
"""Alignment of two modes: the cosine of the smallest principal angle between their real invariant planes in
the energy norm (dimensionless, 0 orthogonal, 1 parallel; :func:`coalescence_weights`): at or below the first
value no cluster, at or above the second a full one, in between a smooth step. The cluster weight is the
product of both steps."""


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


def coalescence_weights(lam: np.ndarray, right: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Cluster weight of every pair of modes: the product of the smooth steps of :data:`CLUSTER_SEPARATION`
    and :data:`CLUSTER_ALIGNMENT`.

    A mode's subspace is the real plane its two roots span (``Re v, Im v`` of a complex pair, the two real
    eigenvectors of an overdamped mode); the alignment of two modes is the cosine of the smallest principal
    angle between their planes in energy coordinates, their separation the smallest of
    ``|lambda_a - lambda_b| / (|Re lambda_a| + |Re lambda_b|)`` over their roots.

    Parameters
    ----------
    lam : numpy.ndarray, shape (n, 14), complex, rad/s; in mode order (roots 2 m, 2 m + 1 are mode m's, the
        upper root first for a complex pair)
    right : numpy.ndarray, shape (n, 14, 14), complex; eigenvectors as columns, in mode order
    rows : numpy.ndarray, shape (n, 14, 14); :func:`energy_rows`

    Returns
    -------
    numpy.ndarray, shape (n, 7, 7); symmetric, zero diagonal, in [0, 1]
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
    alignment = np.linalg.svd(overlap, compute_uv=False)[..., 0]  # (n, 7, 7)
    roots = lam.reshape(n, N_DOF, 2)
    a, b = roots[:, :, None, :, None], roots[:, None, :, None, :]
    tiny = np.finfo(float).tiny
    separation = (np.abs(a - b) / np.maximum(np.abs(a.real) + np.abs(b.real), tiny)).min(axis=(3, 4))
    lo, hi = CLUSTER_SEPARATION
    a_lo, a_hi = CLUSTER_ALIGNMENT
    weight = _smooth_step((hi - separation) / (hi - lo)) * _smooth_step((alignment - a_lo) / (a_hi - a_lo))
    weight[:, np.arange(N_DOF), np.arange(N_DOF)] = 0.0
    return weight


def coalescing_pairs(weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Disjoint pairs of modes to treat as clusters: the pair of largest weight first, then the largest among
    the modes left, and so on while a weight is positive.

    Parameters
    ----------
    weights : numpy.ndarray, shape (n, 7, 7); :func:`coalescence_weights`

    Returns
    -------
    pairs : numpy.ndarray, shape (n, 3, 2), int; mode indices of up to three pairs per design
    weight : numpy.ndarray, shape (n, 3); each pair's weight, 0 for an unused slot
    """
    n = weights.shape[0]
    w = np.array(weights, dtype=float)
    pairs = np.zeros((n, N_DOF // 2, 2), dtype=int)
    chosen = np.zeros((n, N_DOF // 2))
    rows = np.arange(n)
    for slot in range(N_DOF // 2):
        flat = np.argmax(w.reshape(n, -1), axis=1)
        j, k = np.divmod(flat, N_DOF)
        chosen[:, slot] = w[rows, j, k]
        pairs[:, slot, 0], pairs[:, slot, 1] = np.minimum(j, k), np.maximum(j, k)
        for mode in (j, k):
            w[rows, mode, :] = 0.0
            w[rows, :, mode] = 0.0
    return pairs, chosen


def split_energies(diagonal: np.ndarray, weight: np.ndarray, cluster: np.ndarray) -> np.ndarray:
    """The reported energies of a pair of modes from their diagonal terms and their cluster's energy.

    ``D_j = (1 - w) d_j + w E_C d_j / (d_j + d_k)``: the paper's diagonal term where the weight ``w`` is 0, the
    cluster's energy ``E_C`` split in proportion to the diagonal terms where it is 1.

    Parameters
    ----------
    diagonal : numpy.ndarray, shape (m, 2); the two modes' diagonal terms ``d_j, d_k``, J
    weight : numpy.ndarray, shape (m,); the pair's cluster weight
    cluster : numpy.ndarray, shape (m,); the cluster's energy ``E_C``, J

    Returns
    -------
    numpy.ndarray, shape (m, 2), J
    """
    total = diagonal.sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(total > 0.0, cluster / total, 1.0)
    factor = 1.0 - weight + weight * ratio
    return diagonal * factor[:, None]
