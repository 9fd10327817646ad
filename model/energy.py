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
    "SATURATION_ONSET",
    "bounded_by_total",
    "coalescence_weights",
    "energy_rows",
    "neighbourhoods",
    "pair_correlations",
    "root_unity",
    "split_energies",
]

CLUSTER_CORRELATION = (0.6, 0.85)
"""Correlation of two modes' responses (:func:`pair_correlations`, dimensionless, 0 to 1): at or below the first
value the pair's weight is 0 (the modes are told apart, the paper's diagonal terms are kept), at or above the
second it is 1 (one cluster), in between a smooth step."""


SATURATION_ONSET = 0.9
"""Share of the response's energy (``D_j / D_total``, dimensionless) up to which a mode's energy is reported
unchanged; above it :func:`bounded_by_total` compresses it smoothly towards ``D_total``."""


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
    """How inseparable the response of every mode is from that of every root: the product of their shapes'
    alignment and their spectral correlation.

    A root stands for its mode's real plane if it is one of a complex pair (``Re v, Im v``), for its own line if
    it is real: each real root of an overdamped mode has its own spectral projector, so a mode is compared with
    each of another overdamped mode's roots on its own, and the result does not depend on how real roots are
    paired into modes.

    * Alignment: the cosine of the smallest principal angle between the mode's real plane (``Re v, Im v`` of a
      complex pair, the two real eigenvectors of an overdamped mode) and the root's plane or line, in energy
      coordinates ``E s``; 0 orthogonal, 1 parallel.
    * Spectral correlation of two roots ``a, b``: ``2 sqrt(Re a Re b) / |conj(a) + b|``, the correlation of
      ``1 / (j w - a)`` and ``1 / (j w - b)`` over all frequencies (1 for equal roots; for two lightly damped
      roots of equal width ``1 / sqrt(1 + s^2)`` with ``s`` their distance over the sum of their half-power
      widths; near 1 for any two real roots of similar size); the largest over the mode's roots and, of a
      complex pair, the pair's two roots.

    Parameters
    ----------
    lam : numpy.ndarray, shape (n, 14), complex, rad/s; in mode order (roots 2 m, 2 m + 1 are mode m's, the
        upper root first for a complex pair)
    right : numpy.ndarray, shape (n, 14, 14), complex; eigenvectors as columns, in mode order
    rows : numpy.ndarray, shape (n, 14, 14); :func:`energy_rows`

    Returns
    -------
    numpy.ndarray, shape (n, 7 modes, 14 roots); in [0, 1], 1 at each mode's own roots
    """
    n = lam.shape[0]
    first = lam[:, 0::2]
    oscillating = first.imag > REAL_ROOT_TOL * np.abs(first)  # (n, 7)
    u = rows @ right  # (n, 14 states, 14 roots) in energy coordinates
    first_u, second_u = u[:, :, 0::2], u[:, :, 1::2]
    planes = np.stack([first_u.real, np.where(oscillating[:, None, :], first_u.imag, second_u.real)], axis=-1)
    basis, _ = np.linalg.qr(planes.transpose(0, 2, 1, 3))  # (n, 7, 14, 2): each mode's plane, orthonormal
    flat = basis.transpose(0, 1, 3, 2).reshape(n, 2 * N_DOF, 2 * N_DOF)  # rows (mode, plane vector), columns states
    planes_overlap = (flat @ flat.transpose(0, 2, 1)).reshape(n, N_DOF, 2, N_DOF, 2).transpose(0, 1, 3, 2, 4)
    plane_alignment = np.minimum(_largest_singular_value_2x2(planes_overlap), 1.0)  # (n, 7, 7)
    line = u.real / np.linalg.norm(u.real, axis=1, keepdims=True)  # (n, 14, 14 roots): a real root's line
    line_alignment = np.linalg.norm((flat @ line).reshape(n, N_DOF, 2, 2 * N_DOF), axis=2)  # (n, 7, 14)
    complex_root = np.repeat(oscillating, 2, axis=1)[:, None, :]  # (n, 1, 14)
    # a complex root stands for its mode's plane, a real root for its line
    alignment = np.where(complex_root, np.repeat(plane_alignment, 2, axis=2), np.minimum(line_alignment, 1.0))
    roots = lam.reshape(n, N_DOF, 2)
    a, b = roots[:, :, :, None], lam[:, None, None, :]  # (n, 7, 2, 1) against (n, 1, 1, 14)
    tiny = np.finfo(float).tiny
    spectral = np.minimum(
        (2.0 * np.sqrt(a.real * b.real) / np.maximum(np.abs(np.conj(a) + b), tiny)).max(axis=2), 1.0
    )  # (n, 7, 14)
    by_root = alignment * spectral
    # the same of each mode's plane against the other mode's plane and all its roots: a complex pair's always,
    # and an overdamped mode's as far as its two roots are one (root_unity), continuous through critical damping
    by_mode = plane_alignment * spectral.reshape(n, N_DOF, N_DOF, 2).max(axis=3)  # (n, 7, 7)
    unity = np.repeat(root_unity(lam, right, rows), 2, axis=1)[:, None, :]  # (n, 1, 14)
    return unity * np.repeat(by_mode, 2, axis=2) + (1.0 - unity) * by_root


def root_unity(lam: np.ndarray, right: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """How far each mode's two roots act as one: 1 for a complex pair; for an overdamped mode the smooth step of
    :data:`CLUSTER_CORRELATION` in its two roots' correlation (the alignment of their eigenvectors in energy
    coordinates times ``2 sqrt(a b) / (a + b)``), which tends to 1 at critical damping, where the two roots
    meet and their eigenvectors turn parallel.

    Parameters
    ----------
    lam, right, rows : as :func:`pair_correlations`

    Returns
    -------
    numpy.ndarray, shape (n, 7); in [0, 1]
    """
    first = lam[:, 0::2]
    oscillating = first.imag > REAL_ROOT_TOL * np.abs(first)
    u = (rows @ right).real  # the real roots' eigenvectors in energy coordinates (n, 14 states, 14 roots)
    u = u / np.linalg.norm(u, axis=1, keepdims=True)
    alignment = np.minimum(np.abs(np.einsum("nsm,nsm->nm", u[:, :, 0::2], u[:, :, 1::2])), 1.0)
    a, b = np.abs(lam[:, 0::2].real), np.abs(lam[:, 1::2].real)
    spectral = 2.0 * np.sqrt(a * b) / np.maximum(a + b, np.finfo(float).tiny)
    lo, hi = CLUSTER_CORRELATION
    return np.where(oscillating, 1.0, _smooth_step((alignment * spectral - lo) / (hi - lo)))


def coalescence_weights(lam: np.ndarray, right: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Cluster weight of every mode with every root of the other modes: the smooth step of
    :data:`CLUSTER_CORRELATION` in their :func:`pair_correlations`.

    Parameters
    ----------
    lam, right, rows : as :func:`pair_correlations`

    Returns
    -------
    numpy.ndarray, shape (n, 7 modes, 14 roots); in [0, 1], zero at each mode's own roots and equal at the two
    roots of a complex pair
    """
    lo, hi = CLUSTER_CORRELATION
    weight = _smooth_step((pair_correlations(lam, right, rows) - lo) / (hi - lo))
    own = np.repeat(np.eye(N_DOF, dtype=bool), 2, axis=1)  # (7, 14)
    weight[:, own] = 0.0
    return weight


def neighbourhoods(weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The modes whose reported energy is not their diagonal term, and their neighbourhoods: every mode with a
    positive cluster weight to a root of another mode, with its row of root weights (1 at its own roots).

    Parameters
    ----------
    weights : numpy.ndarray, shape (n, 7, 14); :func:`coalescence_weights`

    Returns
    -------
    entries : numpy.ndarray, shape (k, 2), int; design and mode of each
    vectors : numpy.ndarray, shape (k, 14); the weights ``w_jr`` of mode ``j``'s neighbourhood, 1 at its roots
    """
    design, mode = np.nonzero((weights > 0.0).any(axis=2))
    vectors = np.array(weights[design, mode]).reshape(-1, 2 * N_DOF)
    vectors[np.arange(design.size)[:, None], 2 * mode[:, None] + np.arange(2)] = 1.0
    return np.column_stack([design, mode]).astype(int).reshape(-1, 2), vectors


def split_energies(
    own: np.ndarray, roots: np.ndarray, vectors: np.ndarray, mode: np.ndarray, energy: np.ndarray
) -> np.ndarray:
    """Reported energies of modes in a neighbourhood: ``D_j = d_j N_j / (d_j + sum_r w_jr^2 e_r)``.

    ``N_j = int e(y_j) df`` is the energy of the response of mode ``j``'s neighbourhood,
    ``y_j = x_j + sum_r w_jr x_r`` (its own roots' response and the other roots' weighted by their cluster
    weights), ``d_j`` the paper's diagonal term, ``e_r`` the other roots' own diagonal terms (a complex pair's
    shared between its two roots) and the sum over the roots of the other modes. The denominator is the sum of
    the diagonal terms of ``y_j``'s parts, so ``D_j`` is ``d_j`` times the neighbourhood's true energy over its
    diagonal terms: where every weight is 0 this is ``d_j``; where a set of modes and roots are fully one
    cluster (weights 1 within, 0 to the others) its modes share the cluster's energy in proportion to their
    diagonal terms; a small weight to a root with a large diagonal term moves ``D_j`` by at most the pair's
    correlation times ``d_j`` (the weight enters the energy and the denominator in the same square).

    Parameters
    ----------
    own : numpy.ndarray, shape (k,); each entry's mode's diagonal term ``d_j``, J
    roots : numpy.ndarray, shape (k, 14); the diagonal terms ``e_r`` of each entry's design's roots, J
    vectors : numpy.ndarray, shape (k, 14); :func:`neighbourhoods`
    mode : numpy.ndarray, shape (k,), int; each entry's mode
    energy : numpy.ndarray, shape (k,); the neighbourhood energies ``N_j``, J

    Returns
    -------
    numpy.ndarray, shape (k,), J
    """
    others = np.array(vectors, dtype=float)
    others[np.arange(mode.size)[:, None], 2 * mode[:, None] + np.arange(2)] = 0.0
    weighted = own + (others * others * roots).sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(weighted > 0.0, energy * own / weighted, own)


def bounded_by_total(energies: np.ndarray, total: np.ndarray) -> np.ndarray:
    """Modes' energies no larger than the response's: ``D_j`` where ``D_j <= a D_total``, above it
    ``D_total (1 - (1 - a) exp(-(D_j / D_total - a) / (1 - a)))``, ``a`` :data:`SATURATION_ONSET`.

    Continuous with its slope at ``a D_total``, increasing, below ``D_total`` and never steeper than the
    identity, so it keeps the order of designs and adds no step. It acts where heavily damped modes overlap
    without coalescing and their cross terms cancel more than the total (``D_sum_ratio`` well above 1).

    Parameters
    ----------
    energies : numpy.ndarray, shape (n, 7); the modes' energies, J (NaN passes through)
    total : numpy.ndarray, shape (n, 1); the response's energy ``D_total``, J, positive

    Returns
    -------
    numpy.ndarray, shape (n, 7), J
    """
    onset = SATURATION_ONSET
    with np.errstate(divide="ignore", invalid="ignore"):
        share = energies / total
        saturated = total * (1.0 - (1.0 - onset) * np.exp(-(share - onset) / (1.0 - onset)))
    return np.where(share > onset, saturated, energies)
