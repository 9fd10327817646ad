"""Design-adapted quadrature of the random-road band: Gauss-Legendre panels graded around the integrand's poles.

Every index is an integral over ``[f_min, f_max]`` of a function that is analytic near the real axis except
at known points of the complex frequency plane: the modes' poles (``f = (Im lambda - j Re lambda) / 2 pi``,
a distance ``zeta f_n`` from the axis), the ISO 2631-1 weightings' poles, and the road PSD's singularity at
``f = j n_c V`` (at 0 for a pure power law). The front/rear cross terms add the entire but oscillating factor
``cos(2 pi f tau)``, ``tau`` the wheelbase delay. Gauss-Legendre on a panel converges geometrically with a
rate set by the panel's length over its distance to the nearest singularity, so the panels are graded: each
is at most ``ratio`` times the distance of its points to the nearest singularity, and at most ``ripple``
periods of the delay long. The panel edges equidistribute that density (its cumulative trapezoid over
candidate points placed uniformly in each singularity's own variable ``asinh((f - x) / y)``).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import cumulative_trapezoid

__all__ = ["GAUSS_NODES", "PANEL_RATIO", "RIPPLE_PERIODS", "gauss_panels", "second_order_poles", "weighting_poles"]

GAUSS_NODES = 16
"""Gauss-Legendre nodes per panel."""

PANEL_RATIO = 2.5
"""Largest panel length over the distance of its points to the nearest singularity."""

RIPPLE_PERIODS = 3.5
"""Largest panel length in periods of the wheelbase-delay ripple ``cos(2 pi f tau)``."""

_CANDIDATES_PER_PANEL = 3  # oversampling of the ripple's density when placing the panel edges
_CANDIDATES = 32  # candidate points per singularity (asinh spacing <= 1 down to y = 1e-6 f_max)

_GL_X, _GL_W = np.polynomial.legendre.leggauss(GAUSS_NODES)


def second_order_poles(frequency: float, quality: float) -> list[tuple[float, float]]:
    """Poles of ``1 / (1 + p/(Q w) + (p/w)^2)`` (``w = 2 pi frequency``) as ``(x, y)`` points of the complex
    frequency plane: real part ``x`` (Hz, >= 0) and distance ``y`` (Hz, > 0) from the real axis.

    Parameters
    ----------
    frequency : float, Hz
    quality : float, 1

    Returns
    -------
    list of (float, float); one pole for an underdamped section, two for an overdamped one
    """
    half = 1.0 / (2.0 * quality)
    if half < 1.0:
        return [(frequency * math.sqrt(1.0 - half**2), frequency * half)]
    root = math.sqrt(half**2 - 1.0)
    return [(0.0, frequency * (half - root)), (0.0, frequency * (half + root))]


def weighting_poles(stages: tuple[float | None, ...]) -> list[tuple[float, float]]:
    """Poles of one ISO 2631-1 weighting (a :data:`model.iso2631.WEIGHTINGS` row), ``(x, y)`` in Hz.

    The band limits are Butterworth sections (``Q = 1/sqrt2`` at ``f1`` and ``f2``), the transition's
    denominator is ``(f4, Q4)``, the step's ``(f6, Q6)``; absent stages have no poles.
    """
    f1, f2, _f3, f4, q4, _f5, _q5, f6, q6 = stages
    poles = second_order_poles(f1, 1.0 / math.sqrt(2.0)) + second_order_poles(f2, 1.0 / math.sqrt(2.0))
    if f4 is not None:
        poles += second_order_poles(f4, q4)
    if f6 is not None:
        poles += second_order_poles(f6, q6)
    return poles


def gauss_panels(
    f_min: float,
    f_max: float,
    singularities: np.ndarray,
    delay: float = 0.0,
    *,
    ratio: float = PANEL_RATIO,
    ripple: float = RIPPLE_PERIODS,
) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights of a Gauss-Legendre rule on ``[f_min, f_max]`` graded around ``singularities``.

    Parameters
    ----------
    f_min, f_max : float, Hz; the band
    singularities : numpy.ndarray, shape (m, 2) for one design or (n, m, 2) for a stack; ``(x, y)``, real
        part and distance from the real axis (Hz) of each singular point of the integrand in the complex
        frequency plane
    delay : float, s; the wheelbase delay whose ripple the panels must follow (0: none)
    ratio : float; largest panel length over the distance to the nearest singularity
    ripple : float; largest panel length in periods of ``cos(2 pi f delay)``

    Returns
    -------
    nodes, weights : numpy.ndarray, shape (n_panels * GAUSS_NODES,), or (n, N) for a stack; Hz and Hz.
        ``weights @ g(nodes)`` approximates the integral of ``g`` over the band. In a stack each design has
        its own panels; the rows are padded to a common length with zero-weight nodes at ``f_max``, and a
        design's nodes are the same whatever stack it is in.
    """
    single = singularities.ndim == 2
    sing = singularities[None] if single else singularities
    n = sing.shape[0]
    x = sing[..., 0]
    y = np.maximum(sing[..., 1], 1e-9 * f_max)
    # candidates: _CANDIDATES points per singularity, uniform in its own variable u = asinh((f - x) / y)
    u_lo, u_hi = np.arcsinh((f_min - x) / y), np.arcsinh((f_max - x) / y)
    t = np.linspace(0.0, 1.0, _CANDIDATES)
    u = u_lo[..., None] + t * (u_hi - u_lo)[..., None]  # (n, m, K)
    parts = [(x[..., None] + y[..., None] * np.sinh(u)).reshape(n, -1), np.tile([f_min, f_max], (n, 1))]
    if delay > 0.0:
        n_ripple = math.ceil((f_max - f_min) * delay * _CANDIDATES_PER_PANEL / ripple)
        parts.append(np.tile(np.linspace(f_min, f_max, n_ripple + 1), (n, 1)))
    c = np.sort(np.clip(np.concatenate(parts, axis=1), f_min, f_max), axis=1)
    nearest = np.full(c.shape, np.inf)  # squared distance to the nearest singularity, one at a time (in cache)
    for k in range(x.shape[1]):
        nearest = np.minimum(nearest, (c - x[:, k : k + 1]) ** 2 + y[:, k : k + 1] ** 2)
    distance = np.sqrt(nearest)
    density = 1.0 / (ratio * distance)
    if delay > 0.0:
        density = np.maximum(density, delay / ripple)
    cumulative = cumulative_trapezoid(density, c, axis=1, initial=0.0)
    panels = np.maximum(1, np.ceil(cumulative[:, -1])).astype(int)
    edges = _equidistributed_edges(c, cumulative, panels, f_min, f_max)
    half = 0.5 * np.diff(edges, axis=1)
    mid = 0.5 * (edges[:, 1:] + edges[:, :-1])
    nodes = (mid[:, :, None] + half[:, :, None] * _GL_X).reshape(n, -1)
    weights = (half[:, :, None] * _GL_W).reshape(n, -1)
    return (nodes[0], weights[0]) if single else (nodes, weights)


def _equidistributed_edges(
    c: np.ndarray, cumulative: np.ndarray, panels: np.ndarray, f_min: float, f_max: float
) -> np.ndarray:
    """Panel edges of each row where the cumulative density crosses ``k / panels`` of its total: shape
    (n, max(panels) + 1), each row padded with ``f_max`` (zero-length panels) after its last edge. Every row
    is computed from its own values only (a design's panels do not depend on the stack it is in)."""
    n, m = c.shape
    k = np.arange(panels.max() + 1)[None, :]
    levels = np.minimum(k, panels[:, None]) / panels[:, None] * cumulative[:, -1:]  # (n, P + 1)
    j = np.clip((cumulative[:, None, :] <= levels[:, :, None]).sum(axis=2) - 1, 0, m - 2)
    lo, hi = np.take_along_axis(cumulative, j, axis=1), np.take_along_axis(cumulative, j + 1, axis=1)
    c_lo, c_hi = np.take_along_axis(c, j, axis=1), np.take_along_axis(c, j + 1, axis=1)
    share = np.where(hi > lo, (levels - lo) / np.where(hi > lo, hi - lo, 1.0), 0.0)
    edges = np.clip(c_lo + np.clip(share, 0.0, 1.0) * (c_hi - c_lo), f_min, f_max)
    edges[:, 0] = f_min
    edges[k.repeat(n, axis=0) >= panels[:, None]] = f_max
    return edges
