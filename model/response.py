"""Frequency responses of a linear model to the road sources, total and per mode.

Axis order everywhere: ``(n_freq, ..., n_sources)``; transfer arrays give the response per unit source
amplitude (see :class:`model.road.RoadSources`).

The modal route uses ``(j w I - A)^-1 = V diag(1 / (j w - lambda)) V^-1``: one eigen-decomposition, then a
batched product over the grid. Where the eigenvector matrix is ill-conditioned the total response is solved
directly from ``(K - w^2 M + j w C) X = B_road b`` at every frequency, and the result says so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .constants import N_DOF
from .modal import ModalDecomposition, modal_decomposition
from .parameters import ParameterError, ParameterSet, quantity
from .road import RoadSources
from .system import LinearModel

__all__ = [
    "FrequencyGrid",
    "Response",
    "direct_response",
    "frequency_response",
    "modal_coordinates",
    "modal_state_response",
    "output_variances",
]


def simpson_weights(x: np.ndarray) -> np.ndarray:
    """Quadrature weights of Simpson's rule on a (non-uniform) grid: ``w @ y == scipy.integrate.simpson(y, x=x)``.

    Pairs of intervals use the non-uniform composite rule; an odd number of intervals ends with the
    three-point correction for the last interval that :func:`scipy.integrate.simpson` uses.

    Parameters
    ----------
    x : numpy.ndarray, shape (n,), increasing, n >= 3

    Returns
    -------
    numpy.ndarray, shape (n,)
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    if n < 3:
        raise ValueError("Simpson's rule needs at least three points")
    h = np.diff(x)
    w = np.zeros(n)
    pairs = (n - 1) // 2
    h0, h1 = h[0 : 2 * pairs : 2], h[1 : 2 * pairs : 2]
    hs = h0 + h1
    np.add.at(w, np.arange(0, 2 * pairs, 2), hs / 6.0 * (2.0 - h1 / h0))
    np.add.at(w, np.arange(1, 2 * pairs, 2), hs / 6.0 * hs**2 / (h0 * h1))
    np.add.at(w, np.arange(2, 2 * pairs + 1, 2), hs / 6.0 * (2.0 - h0 / h1))
    if (n - 1) % 2:
        h0, h1 = h[-2], h[-1]
        w[-1] += (2.0 * h1**2 + 3.0 * h0 * h1) / (6.0 * (h0 + h1))
        w[-2] += (h1**2 + 3.0 * h0 * h1) / (6.0 * h0)
        w[-3] -= h1**3 / (6.0 * h0 * (h0 + h1))
    return w


@dataclass(frozen=True)
class FrequencyGrid(ParameterSet):
    """The frequency grid, which is also the integration band of every index.

    The default, 0.5-80 Hz, is ISO 2631-1's band for comfort; 1200 logarithmically spaced points put about
    40 points inside the half-power bandwidth of the lightest-damped body mode. Indexes are integrated with
    Simpson's rule on this grid (the paper's choice).
    """

    f_min: float = quantity(0.5, "Hz", "lower end of the band")
    f_max: float = quantity(80.0, "Hz", "upper end of the band", high=1e4)
    n_points: int = 1200
    spacing: str = "log"

    def _check(self) -> None:
        if self.f_max <= self.f_min:
            raise ParameterError(
                f"FrequencyGrid.f_max = {self.f_max:g} Hz is not allowed; it must exceed f_min = {self.f_min:g} Hz"
            )
        if isinstance(self.n_points, bool) or not isinstance(self.n_points, int) or not 16 <= self.n_points <= 200000:
            raise ParameterError(
                f"FrequencyGrid.n_points = {self.n_points!r} is not allowed; expected an integer in [16, 200000]"
            )
        if self.spacing not in ("log", "linear"):
            raise ParameterError(f"FrequencyGrid.spacing = {self.spacing!r} is not allowed; expected 'log' or 'linear'")

    def frequencies(self) -> np.ndarray:
        """Grid points, Hz, shape (n_points,)."""
        if self.spacing == "log":
            return np.geomspace(self.f_min, self.f_max, self.n_points)
        return np.linspace(self.f_min, self.f_max, self.n_points)


@dataclass(frozen=True)
class Response:
    """Responses of the coordinates to the road sources.

    Attributes
    ----------
    frequency : numpy.ndarray, shape (n_freq,), Hz
    sources : RoadSources
    displacement, velocity : numpy.ndarray, shape (n_freq, 7, n_sources), complex
        Per unit source amplitude; m (or rad) and m/s (or rad/s).
    modal_displacement, modal_velocity : numpy.ndarray or None, shape (n_freq, 7 modes, 7, n_sources)
        Contribution of each labelled mode (:data:`~model.modal.MODE_LABELS` order); they sum to the totals.
        ``None`` where the solver was direct.
    modal : ModalDecomposition
    solver : {"modal", "direct"}
    """

    frequency: np.ndarray
    sources: RoadSources
    displacement: np.ndarray
    velocity: np.ndarray
    modal_displacement: np.ndarray | None
    modal_velocity: np.ndarray | None
    modal: ModalDecomposition
    solver: str

    @property
    def omega(self) -> np.ndarray:
        """Angular frequency, rad/s, shape (n_freq,)."""
        return 2.0 * np.pi * self.frequency

    def acceleration(self) -> np.ndarray:
        """``j w`` times :attr:`velocity`, m/s^2 (rad/s^2), shape (n_freq, 7, n_sources)."""
        return 1j * self.omega[:, None, None] * self.velocity


def direct_response(
    model: LinearModel, frequency: np.ndarray, directions: np.ndarray, added_stiffness: np.ndarray | None = None
) -> np.ndarray:
    """Displacement response by a direct solve at each frequency.

    Parameters
    ----------
    frequency : numpy.ndarray, shape (n_freq,), Hz
    directions : numpy.ndarray, shape (n_freq, 4, n_sources)
        Wheel inputs per unit source.
    added_stiffness : numpy.ndarray, shape (n_freq, 7, 7), optional
        Frequency-dependent dynamic stiffness added to the model's (the transfer-matrix PR-IHPS).

    Returns
    -------
    numpy.ndarray, shape (n_freq, 7, n_sources), complex
    """
    w = 2.0 * np.pi * np.asarray(frequency, dtype=float)
    dyn = model.stiffness[None] - w[:, None, None] ** 2 * model.mass[None] + 1j * w[:, None, None] * model.damping[None]
    if added_stiffness is not None:
        dyn = dyn + added_stiffness
    rhs = np.einsum("dw,fws->fds", model.road_input, directions)
    return np.linalg.solve(dyn, rhs)


def frequency_response(
    model: LinearModel,
    frequency: np.ndarray,
    sources: RoadSources,
    *,
    modal: ModalDecomposition | None = None,
    per_mode: bool = True,
) -> Response:
    """Responses of all seven coordinates, by modal superposition where it is well conditioned.

    Parameters
    ----------
    model : LinearModel
    frequency : numpy.ndarray, shape (n_freq,), Hz
    sources : RoadSources on the same grid
    modal : ModalDecomposition, optional; computed from ``model`` when omitted
    per_mode : bool
        Also return each mode's contribution (needed for MESD).
    """
    a, b = model.state_space()
    if modal is None:
        modal = modal_decomposition(a, model.mass, interconnected=model.prihps is not None)
    w = 2.0 * np.pi * np.asarray(frequency, dtype=float)
    if not modal.reliable:
        x = direct_response(model, frequency, sources.directions)
        v = 1j * w[:, None, None] * x
        return Response(frequency, sources, x, v, None, None, modal, "direct")
    q = modal_coordinates(modal, b, sources.directions, w)
    vx, vv = modal.right[:N_DOF], modal.right[N_DOF:]
    if not per_mode:
        return Response(frequency, sources, vx @ q, vv @ q, None, None, modal, "modal")
    g = modal.groups  # (7 modes, 2 eigenvalues)
    qg = q[:, g, :]  # (n_freq, 7 modes, 2, n_src)
    xm = np.einsum("dmk,fmks->fmds", vx[:, g], qg)
    vm = np.einsum("dmk,fmks->fmds", vv[:, g], qg)
    return Response(frequency, sources, xm.sum(axis=1), vm.sum(axis=1), xm, vm, modal, "modal")


def modal_coordinates(
    modal: ModalDecomposition, b: np.ndarray, directions: np.ndarray, omega: np.ndarray
) -> np.ndarray:
    """Modal coordinates ``q = diag(1 / (j w - lambda)) V^-1 B b`` per unit source.

    Parameters
    ----------
    modal : ModalDecomposition
    b : numpy.ndarray, shape (14, 4); state input matrix for the wheel displacements
    directions : numpy.ndarray, shape (n_freq, 4, n_sources)
    omega : numpy.ndarray, shape (n_freq,), rad/s

    Returns
    -------
    numpy.ndarray, shape (n_freq, 14, n_sources), complex; the state is ``V q``.
    """
    flat = directions.transpose(1, 0, 2).reshape(directions.shape[1], -1)
    jw = np.repeat(1j * omega, directions.shape[2])
    q = modal_state_response(modal.eigenvalues, modal.left, b, flat, jw)
    return q.reshape(q.shape[0], omega.size, directions.shape[2]).transpose(1, 0, 2)


def modal_state_response(
    eigenvalues: np.ndarray, left: np.ndarray, b: np.ndarray, inputs: np.ndarray, jw: np.ndarray
) -> np.ndarray:
    """Modal coordinates of any linear system ``x' = A x + B u`` with ``A = V diag(lambda) V^-1``.

    Parameters
    ----------
    eigenvalues : numpy.ndarray, shape (n,), rad/s
    left : numpy.ndarray, shape (n, n); ``V^-1``
    b : numpy.ndarray, shape (n, m)
    inputs : numpy.ndarray, shape (m, k); input vectors, one per column
    jw : numpy.ndarray, shape (k,); ``j omega`` of each column, rad/s

    Returns
    -------
    numpy.ndarray, shape (n, k); the state response is ``V`` times this.
    """
    return ((left @ b) @ inputs) / (jw[None, :] - eigenvalues[:, None])


def output_variances(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray, frequency: np.ndarray, input_psd: np.ndarray
) -> np.ndarray:
    """Variances of ``y = C x + D u`` of any stable system ``x' = A x + B u`` driven by uncorrelated inputs.

    The evaluator's core, for any state-space model: modal superposition on the grid, then Simpson's rule.

    Parameters
    ----------
    a : shape (n, n); b : shape (n, m); c : shape (p, n); d : shape (p, m)
    frequency : shape (n_freq,), Hz; the integration band and grid
    input_psd : shape (n_freq, m); one-sided PSD of each input

    Returns
    -------
    numpy.ndarray, shape (p,)
    """
    lam, right = np.linalg.eig(a)
    left = np.linalg.inv(right)
    m = b.shape[1]
    f = np.asarray(frequency, dtype=float)
    inputs = np.tile(np.eye(m), f.size)  # column f * m + i is input i at frequency f
    jw = np.repeat(2j * np.pi * f, m)
    y = (c @ right) @ modal_state_response(lam, left, b, inputs, jw) + d @ inputs
    weights = (input_psd * simpson_weights(f)[:, None]).ravel()
    return (y.real**2 + y.imag**2) @ weights
