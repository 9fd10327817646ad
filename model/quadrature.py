"""Design-adapted quadrature of the random-road band: Gauss-Legendre panels graded around the integrand's poles,
and Filon weights for the wheelbase-delay factor.

Every index is an integral over ``[f_min, f_max]`` of a function that is analytic near the real axis except
at known points of the complex frequency plane: the modes' poles (``f = (Im lambda - j Re lambda) / 2 pi``,
a distance ``zeta f_n`` from the axis), the ISO 2631-1 weightings' poles, and the road PSD's singularity at
``f = j n_c V`` (at 0 for a pure power law). Gauss-Legendre on a panel converges geometrically with a rate
set by the panel's length over its distance to the nearest singularity, so the panels are graded: each is at
most ``ratio`` times the distance of its points to the nearest singularity. The panel edges equidistribute
that density (its cumulative trapezoid over candidate points placed uniformly in each singularity's own
variable ``asinh((f - x) / y)``).

The front/rear cross terms carry the entire but oscillating factor ``exp(2 pi j f tau)``, ``tau`` the wheelbase
delay. They are integrated on the same nodes with Filon weights (:func:`oscillatory_weights`): the smooth
factor is interpolated on each panel's nodes and the interpolant times the exponential integrated exactly
(Legendre moments, spherical Bessel functions), so the nodes do not depend on the delay - nor on the speed -
and every road on one band shares them. The interpolant is exact to degree ``GAUSS_NODES - 1`` only (half of
Gauss-Legendre's), so the panels are graded with the smaller :data:`PANEL_RATIO` that gives the cross terms
the accuracy the plain terms have.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import cumulative_trapezoid

__all__ = [
    "GAUSS_NODES",
    "PANEL_RATIO",
    "gauss_panels",
    "oscillatory_weights",
    "second_order_poles",
    "spherical_bessel",
    "weighting_poles",
]

GAUSS_NODES = 16
"""Gauss-Legendre nodes per panel."""

PANEL_RATIO = 1.75
"""Largest panel length over the distance of its points to the nearest singularity."""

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
    *,
    ratio: float = PANEL_RATIO,
) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights of a Gauss-Legendre rule on ``[f_min, f_max]`` graded around ``singularities``.

    Parameters
    ----------
    f_min, f_max : float, Hz; the band
    singularities : numpy.ndarray, shape (m, 2) for one design or (n, m, 2) for a stack; ``(x, y)``, real
        part and distance from the real axis (Hz) of each singular point of the integrand in the complex
        frequency plane
    ratio : float; largest panel length over the distance to the nearest singularity

    Returns
    -------
    nodes, weights : numpy.ndarray, shape (n_panels * GAUSS_NODES,), or (n, N) for a stack; Hz and Hz.
        ``weights @ g(nodes)`` approximates the integral of ``g`` over the band. In a stack each design has
        its own panels; the rows are padded to a common length with zero-weight nodes at ``f_max``, and a
        design's nodes are the same whatever stack it is in. The nodes come in whole panels of
        :data:`GAUSS_NODES` (what :func:`oscillatory_weights` relies on).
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
    c = np.sort(np.clip(np.concatenate(parts, axis=1), f_min, f_max), axis=1)
    nearest = np.full(c.shape, np.inf)  # squared distance to the nearest singularity, one at a time (in cache)
    for k in range(x.shape[1]):
        nearest = np.minimum(nearest, (c - x[:, k : k + 1]) ** 2 + y[:, k : k + 1] ** 2)
    distance = np.sqrt(nearest)
    density = 1.0 / (ratio * distance)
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
    # the last candidate at or below each level (the cumulative density does not decrease), row by row
    j = np.stack([np.searchsorted(row, level, side="right") for row, level in zip(cumulative, levels, strict=True)])
    j = np.clip(j - 1, 0, m - 2)
    lo, hi = np.take_along_axis(cumulative, j, axis=1), np.take_along_axis(cumulative, j + 1, axis=1)
    c_lo, c_hi = np.take_along_axis(c, j, axis=1), np.take_along_axis(c, j + 1, axis=1)
    share = np.where(hi > lo, (levels - lo) / np.where(hi > lo, hi - lo, 1.0), 0.0)
    edges = np.clip(c_lo + np.clip(share, 0.0, 1.0) * (c_hi - c_lo), f_min, f_max)
    edges[:, 0] = f_min
    edges[k.repeat(n, axis=0) >= panels[:, None]] = f_max
    return edges


# Filon weights on a Gauss-Legendre panel: the interpolant through the nodes t_k is sum_l a_l P_l(t) with
# a_l = (2 l + 1) / 2 sum_k w_k P_l(t_k) p_k (exact to degree GAUSS_NODES - 1), and the integral of P_l(t)
# exp(j kappa t) over [-1, 1] is 2 j^l j_l(kappa): the weight of node k is sum_l _FILON[k, l] j_l(kappa)
_ORDERS = np.arange(GAUSS_NODES)
_FILON = np.polynomial.legendre.legvander(_GL_X, GAUSS_NODES - 1) * _GL_W[:, None] * (2 * _ORDERS + 1)
_FILON_EVEN = (_FILON * (-1.0) ** (_ORDERS // 2))[:, 0::2]  # j^l of the even orders: the real part
_FILON_ODD = (_FILON * (-1.0) ** (_ORDERS // 2))[:, 1::2]  # of the odd orders: the imaginary part
_SERIES_BELOW = 0.5  # kappa below which j_l comes from its power series (8 terms: converged to rounding)
_MILLER_START = GAUSS_NODES + 36  # downward recurrence start (for kappa below GAUSS_NODES: j_52 / j_15 < 1e-17)


def spherical_bessel(kappa: np.ndarray, orders: int = GAUSS_NODES) -> np.ndarray:
    """Spherical Bessel functions ``j_0`` to ``j_{orders-1}`` of real arguments, vectorised (what
    ``scipy.special.spherical_jn`` gives, at a tenth of its cost for a whole order range).

    Series below 0.5, Miller's downward recurrence normalised by ``j_0 = sin(x)/x`` up to ``orders``, the
    (then stable) upward recurrence above.

    Parameters
    ----------
    kappa : numpy.ndarray, any shape, >= 0
    orders : int

    Returns
    -------
    numpy.ndarray, shape ``kappa.shape + (orders,)``
    """
    x = np.asarray(kappa, dtype=float)
    flat = x.ravel()
    out = np.empty((flat.size, orders))
    small = flat < _SERIES_BELOW
    up = flat >= orders
    mid = ~small & ~up
    if small.any():
        z = flat[small][:, None]
        l = np.arange(orders)[None, :]
        lead = np.cumprod(np.concatenate([np.ones((z.shape[0], 1)), z / (2 * l[:, 1:] + 1)], axis=1), axis=1)
        term, total = np.ones_like(lead), np.ones_like(lead)
        for k in range(1, 9):
            term = term * (-0.5 * z**2 / (k * (2 * l + 2 * k + 1)))
            total += term
        out[small] = lead * total
    if up.any():
        z = flat[up]
        out[up, 0] = np.sin(z) / z
        if orders > 1:
            out[up, 1] = np.sin(z) / z**2 - np.cos(z) / z
        for l in range(1, orders - 1):
            out[up, l + 1] = (2 * l + 1) / z * out[up, l] - out[up, l - 1]
    if mid.any():
        z = flat[mid]
        inv = 1.0 / z
        values = np.empty((orders, z.size))
        nxt, cur = np.zeros_like(z), np.full_like(z, 1e-300)
        for l in range(_MILLER_START, 0, -1):  # j_{l-1} = (2 l + 1) / z j_l - j_{l+1}
            if l < orders:
                values[l] = cur
            nxt, cur = cur, (2 * l + 1) * inv * cur - nxt
        values[0] = cur
        out[mid] = (values * (np.sin(z) * inv / cur)).T
    return out.reshape(*x.shape, orders)


def oscillatory_weights(nodes: np.ndarray, weights: np.ndarray, delay: float) -> np.ndarray:
    """Filon weights ``W`` for ``exp(2 pi j f delay)`` on the panels of :func:`gauss_panels`:
    ``W @ g(nodes)`` approximates the integral of ``g(f) exp(2 pi j f delay)`` over the band, exactly for a
    ``g`` of degree below :data:`GAUSS_NODES` on each panel, whatever the delay.

    Parameters
    ----------
    nodes, weights : numpy.ndarray, shape (..., n_panels * GAUSS_NODES); Hz, from :func:`gauss_panels`
        (zero-length padding panels get zero weights)
    delay : float, s

    Returns
    -------
    numpy.ndarray, the shape of ``nodes``, complex; Hz
    """
    shape = nodes.shape
    f = nodes.reshape(*shape[:-1], -1, GAUSS_NODES)
    half = 0.5 * weights.reshape(f.shape).sum(axis=-1)  # the Gauss weights of a panel sum to its length
    mid = f.mean(axis=-1)  # the nodes are symmetric about the panel's middle
    theta = 2.0 * math.pi * delay
    j = spherical_bessel(theta * half)[..., None, :]  # (..., panels, 1, orders)
    angle = theta * mid
    # elementwise products accumulated order by order, not a matrix product: a panel's weights must not depend
    # on how many other panels are computed with it (BLAS kernels round differently at a tile's edge)
    # (and complex products in real arithmetic: numpy's complex multiply rounds by an element's place)
    w_re = j[..., 0] * _FILON_EVEN[:, 0]
    w_im = j[..., 1] * _FILON_ODD[:, 0]
    for k in range(1, _FILON_EVEN.shape[1]):
        w_re += j[..., 2 * k] * _FILON_EVEN[:, k]
        w_im += j[..., 2 * k + 1] * _FILON_ODD[:, k]
    c, s = (half * np.cos(angle))[..., None], (half * np.sin(angle))[..., None]
    w = np.empty(f.shape, dtype=complex)
    w.real = w_re * c - w_im * s
    w.imag = w_re * s + w_im * c
    return w.reshape(shape)
