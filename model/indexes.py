"""Random-road performance indexes of one design: the evaluator the optimiser calls.

All indexes are integrals over the :class:`~model.response.FrequencyGrid` band (Simpson's rule on the grid,
or the design-adapted quadrature of :mod:`model.quadrature`) of one-sided PSDs of the responses to the
:class:`~model.road.RoadInput`:

``R_I``
                        comfort index, m/s^2 (definition: :mod:`model.comfort`)
``sigma_PAD, sigma_RAD``
                        RMS body pitch and roll angle, rad
``sigma_SWS_<axle>``
                        RMS suspension deflection, m, averaged in variance over the axle's two corners
``gamma_SWS_<axle>``
                        ``sigma_SWS / D_0``, with ``D_0`` the static deflection (sprung share / spring rate)
``sigma_TDF_<axle>``
                        RMS dynamic tyre force ``k_t (z_u - z_g)``, N
``gamma_TDF_<axle>``
                        ``sigma_TDF / F_0``, with ``F_0`` the static tyre load (sprung share + unsprung weight)
``D_<mode>``
                        motion-mode energy (MESD integral) of each of the seven modes, J;
                        ``D_bounce, D_pitch, D_roll`` are those of the body modes; where modes coalesce
                        they share their cluster's energy, and none exceeds ``D_total`` (:mod:`model.energy`)
``D_total``
                        energy of the whole response, ``int x^H W x`` of the full state, J (not the sum of the
                        ``D_<mode>``: those are diagonal terms and miss the cross terms)
``D_sum_ratio``
                        the sum of the seven ``D_<mode>`` over ``D_total``, 1: how far the split is from additive
``f_<mode>, zeta_<mode>``
                        undamped natural frequency (Hz) and damping ratio

MESD (eqs. 24-43, made consistent): the state response is split into the modes' contributions
``x_j = sum over the mode's eigenpair of V_k V^-1_k x``; the mode's energy spectral density is
``D_j(f) = 1/2 sum_sources G_s(f) (v_j^H M v_j + x_j^H K x_j)``, kinetic plus potential, J/Hz, with ``K`` the
total stiffness: springs, bars, tyres (road held at rest) and the PR-IHPS accumulators, whose energy
``1/2 sum_c V_c^2 / (C_a / n_ride + C_p)`` equals ``1/2 x^T K_PR x``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .comfort import ComfortPoint, comfort_channels
from .constants import N_DOF
from .energy import bounded_by_total, coalescence_weights, energy_rows, neighbourhoods, root_unity, split_energies
from .iso2631 import WEIGHTINGS, weighting_power
from .modal import BODY_MODES, MODE_LABELS, REAL_ROOT_TOL, ModalDecomposition, Mode, modal_decomposition
from .quadrature import GAUSS_NODES, gauss_panels, oscillatory_weights, weighting_poles
from .response import FrequencyGrid, direct_response, modal_state_response, simpson_weights
from .road import RoadInput, RoadSources
from .system import LinearModel
from .vehicle import Vehicle, corner_deflection_matrix, static_suspension_deflection, static_tyre_load, wheel_selector

__all__ = [
    "EVALUATION_METHODS",
    "INDEX_UNITS",
    "Evaluation",
    "Evaluator",
    "Spectra",
    "StackResponses",
    "evaluate",
    "mode_energy_density",
    "psd",
    "simpson_weights",
]


def _index_units() -> dict[str, str]:
    units = {"R_I": "m/s^2", "sigma_PAD": "rad", "sigma_RAD": "rad"}
    for axle in ("front", "rear"):
        units |= {
            f"sigma_SWS_{axle}": "m",
            f"gamma_SWS_{axle}": "1",
            f"sigma_TDF_{axle}": "N",
            f"gamma_TDF_{axle}": "1",
        }
    units |= {f"D_{short}": "J" for short in BODY_MODES}
    units |= {f"D_{label}": "J" for label in MODE_LABELS}
    units["D_total"] = "J"
    units["D_sum_ratio"] = "1"
    units |= {f"f_{label}": "Hz" for label in MODE_LABELS}
    units |= {f"zeta_{label}": "1" for label in MODE_LABELS}
    return units


INDEX_UNITS: dict[str, str] = _index_units()
"""Every index :func:`evaluate` returns (besides the comfort channels ``a_w_<channel>``), with its unit."""


@dataclass(frozen=True)
class Spectra:
    """One-sided PSDs on the grid, for plots.

    Attributes
    ----------
    frequency : shape (n_freq,), Hz
    body_acceleration : shape (n_freq, 3); bounce (m^2/s^4/Hz), pitch and roll (rad^2/s^4/Hz)
    mesd : shape (n_freq, 7); each mode's energy spectral density, J/Hz, :data:`MODE_LABELS` order
    comfort : dict of channel name -> weighted acceleration PSD, shape (n_freq,), m^2/s^4/Hz
    """

    frequency: np.ndarray
    body_acceleration: np.ndarray
    mesd: np.ndarray
    comfort: dict[str, np.ndarray]


@dataclass(frozen=True)
class Evaluation:
    """Indexes, modes and solver report of one design.

    Attributes
    ----------
    indexes : dict of str -> float, units in :data:`INDEX_UNITS`
    modes : tuple of Mode, :data:`MODE_LABELS` order
    solver : {"modal", "direct"}; "direct" means the eigenvectors were ill-conditioned, MESD is NaN
    condition : float; condition number of the eigenvector matrix
    spectra : Spectra or None
    """

    indexes: dict[str, float]
    modes: tuple[Mode, ...]
    solver: str
    condition: float
    spectra: Spectra | None = None


def psd(transfer: np.ndarray, source_psd: np.ndarray) -> np.ndarray:
    """PSD of outputs from their transfer to uncorrelated sources.

    Parameters
    ----------
    transfer : shape (n_freq, n_out, n_sources), complex
    source_psd : shape (n_freq, n_sources)

    Returns
    -------
    shape (n_freq, n_out), real
    """
    return np.einsum("fos,fs->fo", transfer.real**2 + transfer.imag**2, source_psd)


STACK_BLOCK = 8
"""Most designs :meth:`Evaluator.evaluate_stack` evaluates together at the nodes (designs with equal node
counts; few enough for their responses to stay in cache)."""

STACK_QUANTUM = GAUSS_NODES
"""A design's node count in a stack is rounded up to a multiple of this (zero-weight nodes at the band's top):
one panel, so adaptive nodes are never padded, and designs of equal count are evaluated together."""

_AXLE_INPUTS = np.array([[1, 1, 0, 0], [1, -1, 0, 0], [0, 0, 1, 1], [0, 0, 1, -1]], dtype=float).T / np.sqrt(2.0)
"""Wheel inputs (fl, fr, rl, rr) of the four unit inputs the responses are computed for: the front axle's
in-phase and anti-phase ``(q_l +- q_r) / sqrt2`` and the rear axle's, undelayed (a road's sources combine
them, :meth:`Evaluator.evaluate_stack`)."""


def _per_design(flat: np.ndarray, start: int, m: int, count: int) -> np.ndarray:
    """A flat-layout array (..., N) at the ``count`` nodes of each of ``m`` designs from node ``start`` on, as
    (m, ..., count): a view."""
    part = flat[..., start : start + m * count].reshape(*flat.shape[:-1], m, count)
    return np.moveaxis(part, -2, 0)


@dataclass(frozen=True)
class _Group:
    """Responses of designs with equal node counts ``C`` (:meth:`Evaluator.stack_responses`); their nodes are
    contiguous in the stack's flat layout, design ``k``'s from ``start + k C`` to ``start + (k + 1) C``."""

    rows: np.ndarray  # (m,), the designs' places in the stack
    start: int
    count: int
    power: np.ndarray  # (m, 2, R, C); per source and output: |F|^2 + |R|^2
    cross: np.ndarray  # (m, 2, 2, R, C); per source: the real and imaginary parts of F conj(R) per output
    products: np.ndarray  # (m, 7, 4, C); per mode: |B0|^2, |B1|^2, Re and Im of conj(B0) B1
    clusters: np.ndarray  # (k,), the places in StackResponses.clusters of the group's neighbourhoods
    cluster_power: np.ndarray  # (k, 2, C); per source: the neighbourhood's response energy |E x_F|^2 + |E x_R|^2
    cluster_cross: np.ndarray  # (k, 2, 2, C); per source: Re and Im of (E x_F)^H (E x_R)

    def view(self, flat: np.ndarray) -> np.ndarray:
        """A flat-layout array (..., N) at the group's nodes as (m, ..., C), a view (:func:`_per_design`)."""
        return _per_design(flat, self.start, self.rows.size, self.count)


@dataclass(frozen=True)
class StackResponses:
    """Road-free responses of a stack of designs (:meth:`Evaluator.stack_responses`), shared by every road on
    the same band, method and comfort point (``basis``, :attr:`Evaluator.response_basis`).

    The designs' nodes are laid out flat, design after design (ordered by node count), ``N`` in all.

    Attributes
    ----------
    basis : tuple; the :attr:`Evaluator.response_basis` they were computed for
    n : int; designs
    groups : tuple of the responses of designs with equal node counts
    frequency_hz, damping_ratio : numpy.ndarray, shape (n, 7); the modes', :data:`MODE_LABELS` order
    nodes, weights : numpy.ndarray, shape (N,), Hz; the nodes and quadrature weights (zero on padding)
    forms : numpy.ndarray, shape (n, 7, 2, 2, 2, 2); per mode and source the plain and cross energy forms
    reliable : numpy.ndarray, shape (n,), bool; False: the modes' energies are not defined (NaN)
    clusters : numpy.ndarray, shape (k, 2), int; design and mode of each mode with a neighbourhood
        (:func:`model.energy.neighbourhoods`)
    cluster_weights : numpy.ndarray, shape (k, 14); their neighbourhoods' root weights, in [0, 1]
    unity : numpy.ndarray, shape (n, 7); how far each mode's two roots act as one (:func:`model.energy.root_unity`)
    """

    basis: tuple
    n: int
    groups: tuple
    frequency_hz: np.ndarray
    damping_ratio: np.ndarray
    nodes: np.ndarray
    weights: np.ndarray
    forms: np.ndarray
    reliable: np.ndarray
    clusters: np.ndarray
    cluster_weights: np.ndarray
    unity: np.ndarray


EVALUATION_METHODS = ("grid", "adaptive")
"""How :class:`Evaluator` integrates the indexes over the band (see its docstring)."""


@dataclass(frozen=True)
class _Nodes:
    """Quadrature nodes with everything the indexes need there; flattened (frequency, source) layout, column
    ``f * n_src + s``."""

    frequency: np.ndarray  # (n_f,), Hz
    sources: RoadSources
    directions: np.ndarray  # (4, n_f * n_src), complex
    jw: np.ndarray  # (n_f * n_src,), rad/s
    gw: np.ndarray  # (n_f * n_src,), source PSD times quadrature weight
    gw_comfort: np.ndarray  # (n_f * n_src, n_ch), the same times w^2 |W|^2 of each comfort channel
    weights_comfort: np.ndarray  # (n_f, n_ch), |W|^2 of each comfort channel


def _complex(real: np.ndarray, imag: np.ndarray) -> np.ndarray:
    out = np.empty(np.broadcast_shapes(np.shape(real), np.shape(imag)), dtype=complex)
    out.real, out.imag = real, imag
    return out


def _complex_pairs(lam: np.ndarray) -> np.ndarray:
    """Which modes of eigenvalues ``lam`` (n, 14) in mode order are complex pairs, upper root first (n, 7), by
    the tolerance :mod:`model.modal` groups roots with (:data:`model.modal.REAL_ROOT_TOL`); the others are two
    real roots."""
    return lam[:, 0::2].imag > REAL_ROOT_TOL * np.abs(lam[:, 0::2])


def _outer(v_re: np.ndarray, v_im: np.ndarray, a_re: np.ndarray, a_im: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Real and imaginary parts of ``a[..., :, None] * v[..., None, :]`` for vectors ``v`` (n, k, s) and
    amplitudes ``a`` (n, k, c, 1), given as real and imaginary parts: shape (n, k, c, s) each, in real
    arithmetic: numpy's complex multiply rounds an element differently by its place in the array (its vector
    loop fuses multiply-adds, its remainder loop does not), which would make a design's numbers depend on the
    other designs of its stack."""
    v_re, v_im = v_re[:, :, None, :], v_im[:, :, None, :]
    return v_re * a_re - v_im * a_im, v_re * a_im + v_im * a_re


def _power_and_cross(y_re: np.ndarray, y_im: np.ndarray, n_out: int) -> tuple[np.ndarray, np.ndarray]:
    """Per source ``s`` of responses ``y`` (m, 4 columns, R rows, C) to the four unit inputs, with ``F_s`` the
    front axle's column and ``R_s`` the rear's: ``|F_s|^2 + |R_s|^2`` (m, 2, n_out + 1, C) and the real and
    imaginary parts of ``F_s conj(R_s)`` (m, 2, 2, n_out + 1, C) of the first ``n_out`` rows, and as the last
    row those of the other rows summed (an energy: the squares of its energy rows). ``y`` is overwritten."""
    m, _, n_rows, n_f = y_re.shape
    f_re, f_im, r_re, r_im = y_re[:, 0:2], y_im[:, 0:2], y_re[:, 2:4], y_im[:, 2:4]  # (m, 2 sources, R, C)
    cross = np.empty((m, 2, 2, n_rows, n_f))  # (source, real | imaginary, output)
    np.multiply(f_re, r_re, out=cross[:, :, 0])
    scratch = f_im * r_im
    cross[:, :, 0] += scratch
    np.multiply(f_im, r_re, out=cross[:, :, 1])
    np.multiply(f_re, r_im, out=scratch)
    cross[:, :, 1] -= scratch
    np.multiply(y_re, y_re, out=y_re)  # then the squares, in place
    np.multiply(y_im, y_im, out=y_im)
    y_re += y_im
    power = y_re[:, 0:2] + y_re[:, 2:4]
    if n_out == n_rows:
        return power, cross
    summed_power = np.concatenate([power[:, :, :n_out], power[:, :, n_out:].sum(axis=2, keepdims=True)], axis=2)
    summed_cross = np.concatenate([cross[..., :n_out, :], cross[..., n_out:, :].sum(axis=3, keepdims=True)], axis=3)
    return summed_power, summed_cross


class Evaluator:
    """Evaluates designs on one road, grid and comfort definition; everything that does not depend on the
    design (grid, road sources, weightings, quadrature weights, output maps) is computed once here.

    Parameters
    ----------
    road : RoadInput, default the paper's class B at 50 km/h, independent tracks
    grid : FrequencyGrid, default 0.5-80 Hz, 1200 log-spaced points; its band is the integration band, its
        points those of the spectra (and of the indexes with ``method="grid"``)
    comfort : ComfortPoint, default the body CG (the paper's reading)
    vehicle : Vehicle, default Appendix 2; fixes the geometry, static loads and wheelbase delay. Models
        passed to :meth:`__call__` must share its geometry.
    method : {"grid", "adaptive"}
        ``"grid"`` (default): Simpson's rule on the grid's points, a cross-check and the path of the plotted
        spectra, not the reference: on lightly damped designs the default 1200 points are off by several
        per cent. ``"adaptive"`` (what studies use, and the accurate path):
        Gauss-Legendre panels graded around each design's own poles and the weightings' poles
        (:func:`model.quadrature.gauss_panels`), the wheelbase delay's cross terms with Filon weights
        (:func:`model.quadrature.oscillatory_weights`); converged to about 5e-8 whatever the damping and the
        speed, and several times cheaper than the default grid. Either way the nodes do not depend on the
        road, so evaluators that differ only in their road share a design's :meth:`stack_responses`.
    """

    def __init__(
        self,
        road: RoadInput | None = None,
        grid: FrequencyGrid | None = None,
        comfort: ComfortPoint | None = None,
        vehicle: Vehicle | None = None,
        *,
        method: str = "grid",
    ) -> None:
        if method not in EVALUATION_METHODS:
            raise ValueError(f"Evaluator method {method!r} is unknown; expected one of {EVALUATION_METHODS}")
        self.method = method
        self.road = road or RoadInput()
        self.grid = grid or FrequencyGrid()
        self.comfort = comfort or ComfortPoint()
        self.vehicle = vehicle or Vehicle()
        v = self.vehicle
        self._channels = comfort_channels(self.comfort)
        # displacement outputs: theta, phi, four deflections, four wheel displacements
        self._x_rows = np.vstack([np.eye(N_DOF)[1:3], corner_deflection_matrix(v), wheel_selector()])
        self._a_rows = np.vstack([row for _, _, row in self._channels] + [np.eye(N_DOF)[:3]])
        self._d0 = static_suspension_deflection(v)
        self._f0 = static_tyre_load(v)
        self.frequency = self.grid.frequencies()
        self.omega = 2.0 * np.pi * self.frequency
        self.quadrature = simpson_weights(self.frequency)
        self._grid = self._nodes(self.frequency, self.quadrature)
        self.sources = self._grid.sources
        self._weights = self._grid.weights_comfort
        # fixed singularities of the integrand: the road PSD's (and coherence's) at f = 0, the weightings' poles
        fixed = [(0.0, 0.0)]
        for name in dict.fromkeys(w for _, w, _ in self._channels):
            fixed += weighting_poles(WEIGHTINGS[name])
        self._fixed_singularities = np.array(fixed)
        self._delay = 0.0 if self.road.coherence == "independent_wheels" else v.wheelbase / self.road.speed

    def _nodes(self, frequency: np.ndarray, weights: np.ndarray) -> _Nodes:
        """Road sources, comfort weightings and weighted PSDs at quadrature nodes ``frequency`` (Hz)."""
        omega = 2.0 * np.pi * frequency
        sources = self.road.sources(frequency, self.vehicle.wheelbase)
        n_f, n_src = sources.psd.shape
        weights_comfort = np.stack([weighting_power(w, frequency) for _, w, _ in self._channels], axis=1)
        gw = sources.psd * weights[:, None]
        w2 = (omega**2)[:, None, None] * weights_comfort[:, None, :]  # (n_f, 1, n_ch)
        return _Nodes(
            frequency=frequency,
            sources=sources,
            directions=sources.directions.transpose(1, 0, 2).reshape(4, n_f * n_src),
            jw=np.repeat(1j * omega, n_src),
            gw=gw.ravel(),
            gw_comfort=(gw[:, :, None] * w2).reshape(n_f * n_src, -1),
            weights_comfort=weights_comfort,
        )

    def adapted_nodes(self, modal: ModalDecomposition) -> tuple[np.ndarray, np.ndarray]:
        """The ``"adaptive"`` method's nodes and weights for one design.

        Parameters
        ----------
        modal : ModalDecomposition of the design's state matrix

        Returns
        -------
        nodes, weights : numpy.ndarray, shape (n,), Hz
        """
        lam = modal.eigenvalues[modal.groups.ravel()]
        return gauss_panels(self.grid.f_min, self.grid.f_max, self._singularities(lam[None])[0])

    def _singularities(self, lam: np.ndarray) -> np.ndarray:
        """Singular points ``(x, y)`` (Hz) of the integrands of designs with eigenvalues ``lam`` (n, 14) in mode
        order (pairs 2 m, 2 m + 1): one pole per mode (a complex pair's two are mirror images; of a real pair
        the one nearer zero, whose distance from every real frequency is the smaller), and the fixed ones."""
        n = lam.shape[0]
        pair = lam.reshape(n, len(MODE_LABELS), 2)
        nearer = np.take_along_axis(pair, np.argmin(np.abs(pair), axis=2)[..., None], axis=2)[..., 0]
        poles = np.stack([np.abs(nearer.imag), -nearer.real], axis=-1) / (2.0 * np.pi)  # (n, 7, 2), Hz
        fixed = np.broadcast_to(self._fixed_singularities, (n, *self._fixed_singularities.shape))
        return np.concatenate([poles, fixed], axis=1)

    def _unflatten(self, y: np.ndarray, nodes: _Nodes) -> np.ndarray:
        """(n_out, n_f * n_src) -> (n_f, n_out, n_src)."""
        n_f, n_src = nodes.sources.psd.shape
        return y.reshape(y.shape[0], n_f, n_src).transpose(1, 0, 2)

    def _responses(
        self, model: LinearModel, modal: ModalDecomposition, b: np.ndarray, nodes: _Nodes
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray]:
        """Displacement outputs ``x`` (10, n), acceleration-row velocities ``v`` (n_ch + 3, n), the modal
        coordinates ``q`` (14, n; None where the solve was direct) and the state ``[x, x']`` (14, n), per unit
        source at the nodes."""
        if modal.reliable:
            q = modal_state_response(modal.eigenvalues, modal.left, b, nodes.directions, nodes.jw)
            x = (self._x_rows @ modal.right[:N_DOF]) @ q
            v = (self._a_rows @ modal.right[N_DOF:]) @ q
            state = modal.right @ q
        else:
            q = None
            coords = direct_response(model, nodes.frequency, nodes.sources.directions)
            flat = coords.transpose(1, 0, 2).reshape(N_DOF, -1)
            x = self._x_rows @ flat
            v = nodes.jw[None, :] * (self._a_rows @ flat)
            state = np.concatenate([flat, nodes.jw[None, :] * flat])
        x[6:10] -= nodes.directions  # wheel minus road: tyre deflection
        return x, v, q, state

    def __call__(self, model: LinearModel, *, spectra: bool = False) -> Evaluation:
        """Evaluate every random-road index of ``model`` (see the module docstring).

        Parameters
        ----------
        model : LinearModel
        spectra : bool; also return the PSDs on the grid's points (:class:`Spectra`), whatever the method

        Returns
        -------
        Evaluation
        """
        if model.vehicle.wheelbase != self.vehicle.wheelbase:
            raise ValueError("the model's wheelbase differs from the one this Evaluator was built for")
        a, b = model.state_space()
        modal = modal_decomposition(a, model.mass, interconnected=model.prihps is not None)
        density = None
        if self.method == "grid":
            x, v, q, state = self._responses(model, modal, b, self._grid)
            idx, density = self._indexes(model, modal, self._grid, x, v, q, state)
        else:  # the stack path with a stack of one: the batched evaluation gives the same numbers
            stack = self.evaluate_stack(model.mass[None], model.damping[None], model.stiffness[None], b[None], [modal])
            idx = {name: float(value[0]) for name, value in stack.items()}
        out = None
        if spectra:
            if self.method != "grid":
                x, v, q, state = self._responses(model, modal, b, self._grid)
                density = None
                if q is not None:
                    density = mode_energy_density(modal, model, q)
                    e_state = energy_rows(model.stiffness[None], model.mass[None])[0] @ state
                    total = float((e_state.real**2 + e_state.imag**2).sum(axis=0) @ self._grid.gw)
                    _, factor = self._split(model, modal, self._grid, q, density @ self._grid.gw, total)
                    density = density * factor[:, None]
            out = self._spectra(v, density)
        return Evaluation(idx, modal.modes, "modal" if modal.reliable else "direct", modal.condition, out)

    def index_names(self) -> tuple[str, ...]:
        """Names of every index :meth:`__call__` and :meth:`evaluate_stack` return, in their order."""
        names = [f"a_w_{name}" for name, _, _ in self._channels] + ["R_I", "sigma_PAD", "sigma_RAD"]
        for axle in ("front", "rear"):
            names += [f"{kind}_{axle}" for kind in ("sigma_SWS", "gamma_SWS", "sigma_TDF", "gamma_TDF")]
        names += [f"D_{label}" for label in MODE_LABELS] + [f"D_{short}" for short in BODY_MODES]
        names += ["D_total", "D_sum_ratio"]
        for label in MODE_LABELS:
            names += [f"f_{label}", f"zeta_{label}"]
        return tuple(names)

    @property
    def response_basis(self) -> tuple:
        """What the responses of :meth:`stack_responses` depend on besides the designs: the method and band,
        the output rows and the comfort channels' weightings - not the road. Evaluators with equal bases share
        responses (one per model, whatever the road's roughness, speed, waviness or coherence)."""
        grid = (self.grid.f_min, self.grid.f_max)
        if self.method == "grid":
            grid += (self.grid.n_points, self.grid.spacing)
        return (
            self.method,
            grid,
            tuple((name, w) for name, w, _ in self._channels),
            self._x_rows.tobytes(),
            self._a_rows.tobytes(),
        )

    def stack_responses(
        self,
        mass: np.ndarray,
        damping: np.ndarray,
        stiffness: np.ndarray,
        b: np.ndarray,
        modals: list[ModalDecomposition],
        *,
        block: int = STACK_BLOCK,
    ) -> StackResponses:
        """The road-free part of :meth:`evaluate_stack`: each design's nodes and, at them, the output powers and
        front/rear cross products per unit in- and anti-phase input (parameters as :meth:`evaluate_stack`).
        Every evaluator with this one's :attr:`response_basis` turns them into its road's indexes."""
        n = len(modals)
        order = np.stack([m.groups.ravel() for m in modals])  # mode order: rows 2 m, 2 m + 1 are mode m's pair
        lam = np.take_along_axis(np.stack([m.eigenvalues for m in modals]), order, axis=1)
        right = np.take_along_axis(np.stack([m.right for m in modals]), order[:, None, :], axis=2)
        left = np.take_along_axis(np.stack([m.left for m in modals]), order[:, :, None], axis=1)
        reliable = np.array([m.reliable for m in modals])
        if self.method == "grid":
            f = np.broadcast_to(self.frequency, (n, self.frequency.size))
            wq = np.broadcast_to(self.quadrature, f.shape)
        else:
            f, wq = gauss_panels(self.grid.f_min, self.grid.f_max, self._singularities(lam))
        # each design's nodes padded (zero weights at f_max) to a multiple of STACK_QUANTUM that depends on it
        # alone, laid out flat by node count, and designs of equal count evaluated together: a design's numbers
        # do not depend on the others in the stack (the same bits whatever the chunking)
        counts = -(-(wq > 0).sum(axis=1) // STACK_QUANTUM) * STACK_QUANTUM
        if counts.max() > f.shape[1]:
            extra = counts.max() - f.shape[1]
            f = np.concatenate([f, np.full((n, extra), self.grid.f_max)], axis=1)
            wq = np.concatenate([wq, np.zeros((n, extra))], axis=1)
        sequence = np.argsort(counts, kind="stable")
        kept = np.arange(f.shape[1]) < counts[sequence, None]
        nodes, weights = f[sequence][kept], wq[sequence][kept]
        start = np.empty(n, dtype=int)
        start[sequence] = np.cumsum(counts[sequence]) - counts[sequence]
        rows_e = energy_rows(stiffness, mass)
        clusters, cluster_weights = neighbourhoods(
            np.where(reliable[:, None, None], coalescence_weights(lam, right, rows_e), 0.0)
        )
        res, forms, cluster_res = self._coefficients(
            stiffness, mass, b, lam, right, left, reliable, rows_e, clusters, cluster_weights
        )
        gain = self._comfort_gain(nodes)
        groups = []
        for count in np.unique(counts):
            same = sequence[counts[sequence] == count]
            for rows in (same[k : k + block] for k in range(0, same.size, block)):
                first, m, c = int(start[rows[0]]), rows.size, int(count)
                f, g = _per_design(nodes, first, m, c), _per_design(gain, first, m, c)
                parts = self._group_responses(
                    rows,
                    mass,
                    damping,
                    stiffness,
                    b,
                    lam[rows],
                    res[rows],
                    reliable,
                    f,
                    g,
                    rows_e,
                    clusters,
                    cluster_res,
                )
                groups.append(_Group(rows, first, c, *parts))
        return StackResponses(
            self.response_basis,
            n,
            tuple(groups),
            np.stack([m.frequency_hz for m in modals]),
            np.stack([m.damping_ratio for m in modals]),
            nodes,
            weights,
            forms,
            reliable,
            clusters,
            cluster_weights,
            root_unity(lam, right, rows_e),
        )

    def evaluate_stack(
        self,
        mass: np.ndarray,
        damping: np.ndarray,
        stiffness: np.ndarray,
        b: np.ndarray,
        modals: list[ModalDecomposition],
        *,
        block: int = STACK_BLOCK,
        responses: StackResponses | None = None,
    ) -> dict[str, np.ndarray]:
        """Every index of a stack of designs at once (population-batched evaluation).

        The designs share this evaluator's vehicle geometry, road and comfort point; each is integrated on its
        own nodes (the adaptive panels of its poles, or the grid), and every sum over them is over its own nodes
        alone, so a design's indexes do not depend on the stack it is evaluated in (the same bits).

        Parameters
        ----------
        mass, damping, stiffness : numpy.ndarray, shape (n, 7, 7); SI units per coordinate
        b : numpy.ndarray, shape (n, 14, 4); state input matrices (:meth:`LinearModel.state_space`)
        modals : list of n ModalDecomposition, of the designs' state matrices
        block : int; designs evaluated together (their responses stay in cache)
        responses : StackResponses, optional; these designs' :meth:`stack_responses`, from this evaluator or
            one with the same :attr:`response_basis` (another road on the same model): then only the road's
            weights are applied, and the numbers are the same as without

        Returns
        -------
        dict of str -> numpy.ndarray, shape (n,); :meth:`index_names`, units in :data:`INDEX_UNITS` (empty arrays
        for an empty stack)
        """
        if (len(modals) if responses is None else responses.n) == 0:
            return {name: np.empty(0) for name in self.index_names()}
        if responses is None:
            responses = self.stack_responses(mass, damping, stiffness, b, modals, block=block)
        elif responses.basis != self.response_basis:
            raise ValueError("the responses were computed for another band, method or comfort point")
        variances, energies, root_energies, cluster_energy = self._road_variances(responses)
        x_var, comfort_var = variances[:, :10], variances[:, 10:-1]
        out: dict[str, np.ndarray] = {}
        for c, (name, _, _) in enumerate(self._channels):
            out[f"a_w_{name}"] = np.sqrt(comfort_var[:, c])
        out["R_I"] = np.sqrt(comfort_var.sum(axis=1))
        out["sigma_PAD"], out["sigma_RAD"] = np.sqrt(x_var[:, 0]), np.sqrt(x_var[:, 1])
        kt = self.vehicle.tyre_rate
        for axle, c in (("front", slice(0, 2)), ("rear", slice(2, 4))):
            sws = np.sqrt(x_var[:, 2:6][:, c].mean(axis=1))
            tdf = kt * np.sqrt(x_var[:, 6:10][:, c].mean(axis=1))
            out[f"sigma_SWS_{axle}"] = sws
            out[f"gamma_SWS_{axle}"] = sws / float(self._d0[c].mean())
            out[f"sigma_TDF_{axle}"] = tdf
            out[f"gamma_TDF_{axle}"] = tdf / float(self._f0[c].mean())
        clusters = responses.clusters
        if clusters.size:  # modes in a neighbourhood of coalescing modes (model.energy)
            d, j = clusters.T
            energies[d, j] = split_energies(
                energies[d, j], root_energies[d], responses.cluster_weights, j, cluster_energy
            )
        energies = bounded_by_total(energies, variances[:, -1:])
        for j, label in enumerate(MODE_LABELS):
            out[f"D_{label}"] = energies[:, j]
        for short, label in BODY_MODES.items():
            out[f"D_{short}"] = out[f"D_{label}"]
        out["D_total"] = variances[:, -1]
        out["D_sum_ratio"] = energies.sum(axis=1) / variances[:, -1]
        for j, label in enumerate(MODE_LABELS):
            out[f"f_{label}"] = responses.frequency_hz[:, j]
            out[f"zeta_{label}"] = responses.damping_ratio[:, j]
        return out

    def _delayed_weights(self, responses: StackResponses) -> np.ndarray | None:
        """Weights of ``exp(2 pi j f tau)`` on the stack's flat nodes (N,), complex (None: no delay): on the grid
        the plain weights times the factor, on Gauss panels Filon weights."""
        if self._delay <= 0.0:
            return None
        tau = self._delay
        if self.method == "grid":
            phase = 2.0 * np.pi * tau * responses.nodes
            return _complex(responses.weights * np.cos(phase), responses.weights * np.sin(phase))
        return oscillatory_weights(responses.nodes, responses.weights, tau)

    def _road_variances(self, responses: StackResponses) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Variances of the outputs (n, 10 + n_ch), then the whole response's energy (the last column, J), the
        modes' energies (n, 7; the paper's diagonal terms), the roots' (n, 14; a real root's own diagonal term, a
        complex pair's mode's shared between its two roots) and the neighbourhoods' energies (k,) on this
        evaluator's road:
        ``sum_s [G_s . P_s + 2 Re(G_s W . X_s)]`` over the in- and anti-phase sources ``s``, with ``G_s`` the
        source PSD times the quadrature weights and ``W`` the weights of the rear delay's ``exp(2 pi j f tau)``
        (:meth:`_delayed_weights`); the sums over a design's nodes are matrix products over its nodes alone."""
        r = responses
        # the road's PSD per in- and anti-phase source at every node (coherent tracks: c = 1)
        g = self.road.temporal_psd(r.nodes)
        c = self.road.track_coherence(r.nodes)
        psd = np.stack([g * (1.0 + c), g * (1.0 - c)])  # (2, N)
        delayed = self._delayed_weights(r)
        if delayed is None:
            columns = psd * r.weights  # (2, N): the energies' weights
        else:
            columns = np.empty((6, r.nodes.size))
            np.multiply(psd, r.weights, out=columns[0:2])
            np.multiply(psd, delayed.real, out=columns[2::2])  # rows 2, 4: sources 0, 1 times Re W
            np.multiply(psd, delayed.imag, out=columns[3::2])  # rows 3, 5: times Im W
        variances = np.empty((r.n, 11 + len(self._channels)))
        cluster_energy = np.empty(r.clusters.shape[0])
        n_modes = len(MODE_LABELS)
        sums = np.empty((r.n, n_modes * 4, columns.shape[0]))
        for grp in r.groups:
            weights = grp.view(columns)[..., None]  # (m, k, C, 1)
            var = grp.power[:, 0] @ weights[:, 0] + grp.power[:, 1] @ weights[:, 1]
            if delayed is not None:
                for s in range(2):  # Re(X W) = Re X Re W - Im X Im W
                    cross = grp.cross[:, s, 0] @ weights[:, 2 + 2 * s] - grp.cross[:, s, 1] @ weights[:, 3 + 2 * s]
                    var += 2.0 * cross
            variances[grp.rows] = var[..., 0]
            if grp.clusters.size:  # the same sums of the neighbourhoods' energies, on their designs' weights
                place = {int(d): i for i, d in enumerate(grp.rows)}
                mine = weights[[place[int(d)] for d in r.clusters[grp.clusters, 0]]]  # (k, n_columns, C, 1)
                e = np.einsum("ksc,ksc->k", grp.cluster_power, mine[:, 0:2, :, 0])
                if delayed is not None:
                    for s in range(2):
                        re_w, im_w = mine[:, 2 + 2 * s, :, 0], mine[:, 3 + 2 * s, :, 0]
                        e += 2.0 * (np.einsum("kc,kc->k", grp.cluster_cross[:, s, 0], re_w))
                        e -= 2.0 * (np.einsum("kc,kc->k", grp.cluster_cross[:, s, 1], im_w))
                cluster_energy[grp.clusters] = e
            # energies: each mode's basis products integrated against every weight
            sums[grp.rows] = grp.products.reshape(grp.rows.size, -1, grp.count) @ weights[:, :, :, 0].transpose(0, 2, 1)
        # then combined with each mode's quadratic forms
        sums = sums.reshape(r.n, n_modes, 4, columns.shape[0])  # (n, 7, |B0|^2 |B1|^2 Re Im c01, weight)
        energies = np.zeros((r.n, n_modes))
        roots = np.zeros((r.n, n_modes, 2))  # the basis functions' own terms: a real root's diagonal term
        for s in range(2):
            p0, p1, cr = sums[:, :, 0, s], sums[:, :, 1, s], sums[:, :, 2, s]
            form = r.forms[:, :, s, 0]
            roots[..., 0] += form[..., 0, 0] * p0
            roots[..., 1] += form[..., 1, 1] * p1
            energies += form[..., 0, 0] * p0 + form[..., 1, 1] * p1 + 2.0 * form[..., 0, 1] * cr
            if delayed is not None:  # Re sum W (h00 |B0|^2 + h11 |B1|^2 + h01 c01 + h10 conj(c01))
                k = 2 + 2 * s
                p0, p1 = sums[:, :, 0, k], sums[:, :, 1, k]
                a, b = sums[:, :, 2, k], sums[:, :, 3, k + 1]  # sum Re W Re c01, sum Im W Im c01
                h = r.forms[:, :, s, 1]
                roots[..., 0] += 2.0 * h[..., 0, 0] * p0
                roots[..., 1] += 2.0 * h[..., 1, 1] * p1
                energies += 2.0 * (h[..., 0, 0] * p0 + h[..., 1, 1] * p1)
                energies += 2.0 * (h[..., 0, 1] * (a - b) + h[..., 1, 0] * (a + b))
        unity = r.unity[..., None]  # a mode whose roots are one shares its diagonal term between them
        roots = (unity * 0.5 * energies[..., None] + (1.0 - unity) * roots).reshape(r.n, 2 * n_modes)
        reliable = r.reliable[:, None]
        return variances, np.where(reliable, energies, np.nan), np.where(reliable, roots, np.nan), cluster_energy

    def _coefficients(
        self,
        stiffness: np.ndarray,
        mass: np.ndarray,
        b: np.ndarray,
        lam: np.ndarray,
        right: np.ndarray,
        left: np.ndarray,
        reliable: np.ndarray,
        rows_e: np.ndarray,
        clusters: np.ndarray,
        cluster_weights: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The frequency-free part of the responses (:meth:`_group_responses`), for a whole stack at once (every
        operation acts on each design alone, so a design's numbers do not depend on the stack): the outputs' real
        coefficients
        ``res`` (n, 4 columns x R outputs, 15) on the basis functions (``B_0, B_1`` of each mode, then 1), and the
        modes' energy ``forms`` (n, 7, 2, 2, 2, 2), both described there. Eigenvalues ``lam`` (n, 14),
        eigenvectors ``right`` and ``left`` (n, 14, 14) in mode order; ``forms`` are zero where not ``reliable``.
        After the R outputs ``res`` holds 14 energy rows, ``rows_e`` (n, 14, 14) times the state
        (:func:`model.energy.energy_rows`): the squares of the whole response's summed give its energy. The
        same rows of each neighbourhood's response (``clusters`` (k, 2): design and mode, ``cluster_weights``
        (k, 14): the roots' weights in it) are ``cluster_res`` (k, 4 columns x 14 rows, 15): each basis
        function's coefficients times its root's weight.

        A mode's state contribution per unit input is ``A_0 / (j w - lambda_0) + A_1 / (j w - lambda_1)``. Of a
        complex pair (``lambda_1 = conj(lambda_0)``, ``A_1 = conj(A_0)``) it is ``Re(A_0) B_0 + Im(A_0) B_1``
        with ``B_0 = r_0 + r_1`` and ``B_1 = j (r_0 - r_1)``, ``r_i = 1 / (j w - lambda_i)``; of real roots
        ``Re(A_0) r_0 + Re(A_1) r_1``: real coefficients on two functions of frequency per mode."""
        n = lam.shape[0]
        n_ch = len(self._channels)
        n_out = 10 + n_ch
        n_modes = len(MODE_LABELS)
        pair = _complex_pairs(lam)
        # residue vectors A_i = V_i (V^-1 B u)_i per input column, and their real coefficients on the basis,
        # laid out (n, mode, basis function, column, state): the states innermost, long loops for numpy
        forcing = (left @ b) @ _AXLE_INPUTS  # (n, 14, 4): columns front +, front -, rear +, rear -
        vectors = right.transpose(0, 2, 1)  # (n, 14 roots, 14 states)
        v_re, v_im = np.ascontiguousarray(vectors.real), np.ascontiguousarray(vectors.imag)
        f_re, f_im = forcing.real[..., None], forcing.imag[..., None]
        a0_re, a0_im = _outer(v_re[:, 0::2], v_im[:, 0::2], f_re[:, 0::2], f_im[:, 0::2])  # (n, 7, 4, 14 states)
        a1_re, a1_im = _outer(v_re[:, 1::2], v_im[:, 1::2], f_re[:, 1::2], f_im[:, 1::2])
        cp = pair[:, :, None, None]
        coef = np.empty((n, n_modes, 2, 4, 2 * N_DOF))  # pairs: Re and Im of (A_0 + conj(A_1)) / 2
        coef[:, :, 0] = np.where(cp, 0.5 * (a0_re + a1_re), a0_re)
        coef[:, :, 1] = np.where(cp, 0.5 * (a0_im - a1_im), a1_re)
        rows = np.zeros((n_out, 2 * N_DOF))
        rows[:10, :N_DOF] = self._x_rows
        rows[10:, N_DOF:] = self._a_rows[:n_ch]
        n_e = 2 * N_DOF
        res = np.empty((n, 4, n_out + n_e, 2 * n_modes + 1))  # (column, output, basis function)
        outputs = (coef.reshape(n, -1, 2 * N_DOF) @ rows.T).reshape(n, 2 * n_modes, 4, n_out)
        res[:, :, :n_out, :-1] = outputs.transpose(0, 2, 3, 1)
        energy_out = (coef.reshape(n, -1, 2 * N_DOF) @ rows_e.transpose(0, 2, 1)).reshape(n, 2 * n_modes, 4, n_e)
        res[:, :, n_out:, :-1] = energy_out.transpose(0, 2, 3, 1)
        res[..., -1] = 0.0  # the tyre deflection is wheel minus road: a constant term, on the basis function 1
        res[:, :, 6:10, -1] = -_AXLE_INPUTS.T
        cluster_res = np.zeros((clusters.shape[0], 4, n_e, 2 * n_modes + 1))
        # a real root's basis function is its own 1 / (j w - lambda); a complex pair's two have one weight
        cluster_res[..., :-1] = res[clusters[:, 0], :, n_out:, :-1] * cluster_weights[:, None, None]
        # energies: Gram matrices of the coefficient vectors in E, per mode, over (basis function, column)
        energy = np.zeros((n, 2 * N_DOF, 2 * N_DOF))
        energy[:, :N_DOF, :N_DOF] = 0.5 * stiffness
        energy[:, N_DOF:, N_DOF:] = 0.5 * mass
        v = coef.reshape(n, n_modes, 8, 2 * N_DOF)  # (n, 7, 8 = basis x column, states)
        gram = (v @ (energy[:, None] @ v.transpose(0, 1, 3, 2))).reshape(n, n_modes, 2, 4, 2, 4)
        forms = np.empty((n, n_modes, 2, 2, 2, 2))  # (mode, source, plain | cross, i, j)
        for s, (fc, rc) in enumerate(((0, 2), (1, 3))):
            forms[:, :, s, 0] = gram[:, :, :, fc, :, fc] + gram[:, :, :, rc, :, rc]  # x_F^H E x_F + x_R^H E x_R
            forms[:, :, s, 1] = gram[:, :, :, rc, :, fc]  # x_R^H E x_F
        forms[~reliable] = 0.0
        cluster_res = cluster_res.reshape(clusters.shape[0], 4 * n_e, 2 * n_modes + 1)
        return res.reshape(n, 4 * (n_out + n_e), -1), forms, cluster_res

    def _comfort_gain(self, nodes: np.ndarray) -> np.ndarray:
        """``w |W(f)|`` of each comfort channel at the flat ``nodes`` (N,) Hz: shape (n_ch, N), 1/s."""
        omega = 2.0 * np.pi * nodes
        return omega * np.sqrt(np.stack([weighting_power(name, nodes) for _, name, _ in self._channels]))

    def _group_responses(
        self,
        rows: np.ndarray,
        mass: np.ndarray,
        damping: np.ndarray,
        stiffness: np.ndarray,
        b: np.ndarray,
        lam: np.ndarray,
        res: np.ndarray,
        reliable: np.ndarray,
        f: np.ndarray,
        gain: np.ndarray,
        rows_e: np.ndarray,
        clusters: np.ndarray,
        cluster_res: np.ndarray,
    ) -> tuple[np.ndarray, ...]:
        """Road-free responses of a group of designs (``rows`` of the stack's arrays ``mass`` .. ``b`` and
        ``reliable``) at their nodes ``f`` (m, C), per unit in-phase (``s = 0``) and anti-phase (``s = 1``)
        source, ``F_s`` the response to the front axle's input and ``R_s`` to the rear's (undelayed):

        - ``power`` (m, 2, R, C), ``|F_s|^2 + |R_s|^2`` of the R outputs, and ``cross`` (m, 2, 2, R, C), the
          real and imaginary parts of ``F_s conj(R_s)``; the outputs are the 10 displacements and the comfort
          channels' accelerations, weighted (``gain`` (m, n_ch, C), :meth:`_comfort_gain`), and as the last
          row the response's energy: the summed squares of its energy rows (``rows_e`` (n, 14, 14),
          :func:`model.energy.energy_rows`);
        - for the modes' energies (whose forms on ``(B_0, B_1)`` come from :meth:`_coefficients`):
          ``products`` (m, 7, 4, C), ``|B_0|^2``, ``|B_1|^2`` and the real and imaginary parts of
          ``conj(B_0) B_1``;
        - of the neighbourhoods of ``clusters`` (k, 2) whose designs are in the group: their places in
          ``clusters``, and the power (k, 2, C) and cross products (k, 2, 2, C) of their responses' energy
          (coefficients ``cluster_res``, :meth:`_coefficients`).

        Eigenvalues ``lam`` (m, 14) in mode order (roots 2 m, 2 m + 1 are mode m's), the outputs' coefficients
        ``res`` (m, 4 R, 15) on the basis functions (:meth:`_coefficients`). Of a complex pair ``B_0 = 2 p / D``
        and ``B_1 = -2 nu / D`` with ``p = j w - sigma``, ``D = p^2 + nu^2`` (``lambda_0 = sigma + j nu``), of
        real roots ``B_i = 1 / (j w - lambda_i)``; the outputs are two real matrix products, one per design.
        Ill-conditioned designs (not ``reliable``) are solved directly. Everything at the nodes is real
        arithmetic on separate real and imaginary parts: numpy's complex multiply rounds an element
        differently by its place in the array, which would make a design's numbers depend on the other
        designs of its group."""
        m, n_f = f.shape
        omega = 2.0 * np.pi * f
        n_ch = len(self._channels)
        n_out = 10 + n_ch
        n_modes = len(MODE_LABELS)
        pair = _complex_pairs(lam)
        # in place where it can be (fewer passes over the arrays, no new ones)
        sigma, nu = lam[:, 0::2].real[:, :, None], lam[:, 0::2].imag[:, :, None]
        w = omega[:, None, :]
        d_re = nu - w  # D's real part sigma^2 + (nu - w)(nu + w) keeps its digits at a light resonance
        tmp = nu + w
        d_re *= tmp
        d_re += sigma**2
        d_im = (-2.0 * sigma) * w
        scale = d_re * d_re
        np.multiply(d_im, d_im, out=tmp)
        scale += tmp
        np.divide(2.0, scale, out=scale)
        # |B_0|^2 = 4 |p|^2 / |D|^2, |B_1|^2 = 4 nu^2 / |D|^2, conj(B_0) B_1 = 4 nu (sigma + j w) / |D|^2
        products = np.empty((m, n_modes, 4, n_f))
        s2 = 2.0 * scale
        np.add(sigma**2, w * w, out=tmp)
        np.multiply(s2, tmp, out=products[:, :, 0])
        np.multiply(s2, nu**2, out=products[:, :, 1])
        np.multiply(s2, nu * sigma, out=products[:, :, 2])
        np.multiply(s2, nu * w, out=products[:, :, 3])
        d_re *= scale
        d_im *= scale
        re = np.empty((m, 2 * n_modes + 1, n_f))  # B_0, B_1 of each mode, then 1: real parts
        im = np.empty((m, 2 * n_modes + 1, n_f))  # and imaginary parts
        b0_re, b0_im = re[:, 0 : 2 * n_modes : 2], im[:, 0 : 2 * n_modes : 2]
        np.multiply(w, d_im, out=b0_re)
        np.multiply(sigma, d_re, out=tmp)
        b0_re -= tmp
        np.multiply(w, d_re, out=b0_im)
        np.multiply(sigma, d_im, out=tmp)
        b0_im += tmp
        np.multiply(-nu, d_re, out=re[:, 1 : 2 * n_modes : 2])
        np.multiply(nu, d_im, out=im[:, 1 : 2 * n_modes : 2])
        re[:, -1], im[:, -1] = 1.0, 0.0
        if not pair.all():  # real roots: B_0 = 1 / (j w - lambda_0), B_1 = 1 / (j w - lambda_1)
            i, k = np.nonzero(~pair)
            for which in (0, 1):
                root = lam[i, 2 * k + which].real[:, None]  # 1 / (j w - x) = -(x + j w) / (x^2 + w^2)
                size = root**2 + omega[i] ** 2
                re[i, 2 * k + which] = -root / size
                im[i, 2 * k + which] = -omega[i] / size
            b0_re, b0_im, b1_re, b1_im = re[i, 2 * k], im[i, 2 * k], re[i, 2 * k + 1], im[i, 2 * k + 1]
            products[i, k, 0] = b0_re * b0_re + b0_im * b0_im
            products[i, k, 1] = b1_re * b1_re + b1_im * b1_im
            products[i, k, 2] = b0_re * b1_re + b0_im * b1_im
            products[i, k, 3] = b0_re * b1_im - b0_im * b1_re
        y_re, y_im = res @ re, res @ im  # (m, 4 columns x (R outputs + 14 energy rows), C)
        n_e = 2 * N_DOF
        for i in np.flatnonzero(~reliable[rows]):  # ill-conditioned eigenvectors: direct solve, no MESD
            d = rows[i]
            model = LinearModel(self.vehicle, mass[d], damping[d], stiffness[d], mass[d] @ b[d, N_DOF:], "stack")
            coords = direct_response(model, f[i], np.broadcast_to(_AXLE_INPUTS, (n_f, 4, 4)))  # (n_f, 7, 4)
            state = np.concatenate([coords, 1j * omega[i][:, None, None] * coords], axis=1)  # (n_f, 14, 4)
            direct = np.concatenate(
                [
                    np.einsum("od,fdc->cof", self._x_rows, coords),
                    1j * omega[i] * np.einsum("od,fdc->cof", self._a_rows[:n_ch], coords),
                    np.einsum("od,fdc->cof", rows_e[d], state),
                ],
                axis=1,
            )
            direct[:, 6:10] -= _AXLE_INPUTS.T[:, :, None]  # wheel minus road
            y_re[i], y_im[i] = direct.real.reshape(-1, n_f), direct.imag.reshape(-1, n_f)
        y_re, y_im = y_re.reshape(m, 4, n_out + n_e, n_f), y_im.reshape(m, 4, n_out + n_e, n_f)
        weighting = gain[:, None]  # (m, 1, n_ch, C)
        y_re[:, :, 10:n_out] *= weighting  # the weighted acceleration
        y_im[:, :, 10:n_out] *= weighting
        power, cross = _power_and_cross(y_re, y_im, n_out)
        # the neighbourhoods of the group's designs: their responses' energy rows, on their basis functions
        place = {int(d): i for i, d in enumerate(rows)}
        mine = np.flatnonzero(np.isin(clusters[:, 0], rows))
        k = mine.size
        c_re = np.empty((k, 4 * n_e, n_f))
        c_im = np.empty((k, 4 * n_e, n_f))
        for c, cluster in enumerate(mine):
            i = place[int(clusters[cluster, 0])]
            np.matmul(cluster_res[cluster], re[i], out=c_re[c])
            np.matmul(cluster_res[cluster], im[i], out=c_im[c])
        c_power, c_cross = _power_and_cross(c_re.reshape(k, 4, n_e, n_f), c_im.reshape(k, 4, n_e, n_f), 0)
        return power, cross, products, mine, c_power[:, :, 0], c_cross[:, :, :, 0]

    def _indexes(
        self,
        model: LinearModel,
        modal: ModalDecomposition,
        nodes: _Nodes,
        x: np.ndarray,
        v: np.ndarray,
        q: np.ndarray | None,
        state: np.ndarray,
    ) -> tuple[dict[str, float], np.ndarray | None]:
        """Every index from the responses at the nodes; also the modes' energy densities (or None), those of a
        mode in a neighbourhood scaled as its energy is (:func:`model.energy.split_energies`)."""
        x_abs2 = x.real**2 + x.imag**2
        v_abs2 = v.real**2 + v.imag**2
        x_var = x_abs2 @ nodes.gw
        n_ch = len(self._channels)
        comfort_var = np.einsum("cn,nc->c", v_abs2[:n_ch], nodes.gw_comfort)

        idx: dict[str, float] = {}
        for (name, _, _), var in zip(self._channels, comfort_var, strict=True):
            idx[f"a_w_{name}"] = float(np.sqrt(var))
        idx["R_I"] = float(np.sqrt(comfort_var.sum()))
        idx["sigma_PAD"], idx["sigma_RAD"] = float(np.sqrt(x_var[0])), float(np.sqrt(x_var[1]))
        kt = self.vehicle.tyre_rate
        for axle, c in (("front", slice(0, 2)), ("rear", slice(2, 4))):
            sws = float(np.sqrt(x_var[2:6][c].mean()))
            tdf = float(kt * np.sqrt(x_var[6:10][c].mean()))
            idx[f"sigma_SWS_{axle}"] = sws
            idx[f"gamma_SWS_{axle}"] = sws / float(self._d0[c].mean())
            idx[f"sigma_TDF_{axle}"] = tdf
            idx[f"gamma_TDF_{axle}"] = tdf / float(self._f0[c].mean())
        rows_e = energy_rows(model.stiffness[None], model.mass[None])[0]
        e_state = rows_e @ state
        idx["D_total"] = float((e_state.real**2 + e_state.imag**2).sum(axis=0) @ nodes.gw)
        if q is not None:
            density = mode_energy_density(modal, model, q)  # (7, n_f * n_src)
            energies, factor = self._split(model, modal, nodes, q, density @ nodes.gw, idx["D_total"])
            density = density * factor[:, None]
        else:
            density = None
            energies = np.full(len(MODE_LABELS), np.nan)
        for label, energy in zip(MODE_LABELS, energies, strict=True):
            idx[f"D_{label}"] = float(energy)
        for short, label in BODY_MODES.items():
            idx[f"D_{short}"] = idx[f"D_{label}"]
        idx["D_sum_ratio"] = float(np.sum(energies)) / idx["D_total"]
        for mode in modal.modes:
            idx[f"f_{mode.label}"] = mode.frequency_hz
            idx[f"zeta_{mode.label}"] = mode.damping_ratio
        return idx, density

    def _split(
        self,
        model: LinearModel,
        modal: ModalDecomposition,
        nodes: _Nodes,
        q: np.ndarray,
        diagonal: np.ndarray,
        total: float,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The modes' reported energies (7,) from their diagonal terms ``diagonal`` (7,) at the nodes, each mode
        in a neighbourhood of coalescing modes given its share and every one bounded by the response's energy
        ``total`` (:mod:`model.energy`), and the factor (7,) each mode's energy was scaled by (1 where neither
        acts)."""
        order = modal.groups.ravel()
        rows_e = energy_rows(model.stiffness[None], model.mass[None])
        weights = coalescence_weights(modal.eigenvalues[order][None], modal.right[:, order][None], rows_e)
        entries, vectors = neighbourhoods(weights)
        energies = np.array(diagonal, dtype=float)
        if entries.size:  # the roots' own terms: a real root's diagonal term, a complex pair's shared by its roots
            y = (rows_e[0] @ modal.right[:, order])[:, :, None] * q[order][None]  # (14 rows, 14 roots, nodes)
            unity = np.repeat(root_unity(modal.eigenvalues[order][None], modal.right[:, order][None], rows_e)[0], 2)
            own = (y.real**2 + y.imag**2).sum(axis=0) @ nodes.gw
            roots = unity * 0.5 * np.repeat(diagonal, 2) + (1.0 - unity) * np.where(unity < 1.0, own, 0.0)
        for (_, j), vector in zip(entries, vectors, strict=True):
            y = rows_e[0] @ (modal.right[:, order] @ (vector[:, None] * q[order]))  # the neighbourhood's response
            cluster = (y.real**2 + y.imag**2).sum(axis=0) @ nodes.gw
            energies[j] = split_energies(
                diagonal[None, j], roots[None], vector[None], np.array([j]), np.array([cluster])
            )[0]
        energies = bounded_by_total(energies[None], np.array([[total]]))[0]
        with np.errstate(divide="ignore", invalid="ignore"):
            factor = np.where(diagonal != 0.0, energies / diagonal, 1.0)
        return energies, factor

    def _spectra(self, v: np.ndarray, density: np.ndarray | None) -> Spectra:
        """PSDs on the grid from the grid responses ``v`` and energy densities."""
        nodes = self._grid
        n_ch = len(self._channels)
        g = nodes.sources.psd
        w2 = (self.omega**2)[:, None]
        comfort_psd = psd(self._unflatten(v[:n_ch], nodes), g) * w2 * nodes.weights_comfort
        body_acc = psd(self._unflatten(v[n_ch:], nodes), g) * w2
        if density is None:
            mesd = np.full((self.frequency.size, len(MODE_LABELS)), np.nan)
        else:
            mesd = np.einsum("mfs,fs->fm", density.reshape(len(MODE_LABELS), *g.shape), g)
        comfort = {name: comfort_psd[:, i] for i, (name, _, _) in enumerate(self._channels)}
        return Spectra(self.frequency, body_acc, mesd, comfort)


def mode_energy_density(modal: ModalDecomposition, model: LinearModel, q: np.ndarray) -> np.ndarray:
    """Energy density of each mode per unit source PSD (module docstring).

    Parameters
    ----------
    modal : ModalDecomposition of ``model``
    q : numpy.ndarray, shape (14, n); modal coordinates per unit source amplitude at ``n`` (frequency,
        source) points

    Returns
    -------
    numpy.ndarray, shape (7, n); ``1/2 (v_j^H M v_j + x_j^H K x_j)`` of each mode
        (:data:`~model.modal.MODE_LABELS` order), J per unit source PSD; multiplied by the sources' PSDs
        and summed over sources it gives ``D_j(f)`` in J/Hz.
    """
    g = modal.groups
    vx = modal.right[:N_DOF][:, g]  # (7 dof, 7 modes, 2)
    vv = modal.right[N_DOF:][:, g]
    energy = 0.5 * (
        np.einsum("dmk,de,eml->mkl", vv.conj(), model.mass, vv)
        + np.einsum("dmk,de,eml->mkl", vx.conj(), model.stiffness, vx)
    )
    q0, q1 = q[g[:, 0]], q[g[:, 1]]  # (7 modes, n)
    cross = q0.conj() * q1
    e01 = energy[:, 0, 1][:, None]
    return (
        energy[:, 0, 0].real[:, None] * (q0.real**2 + q0.imag**2)
        + energy[:, 1, 1].real[:, None] * (q1.real**2 + q1.imag**2)
        + 2.0 * (e01.real * cross.real - e01.imag * cross.imag)
    )


def evaluate(
    model: LinearModel,
    road: RoadInput | None = None,
    grid: FrequencyGrid | None = None,
    comfort: ComfortPoint | None = None,
    *,
    spectra: bool = False,
) -> Evaluation:
    """Evaluate every random-road index of ``model`` once (builds an :class:`Evaluator`; reuse one for many
    designs).

    Parameters
    ----------
    model : LinearModel
    road, grid, comfort : see :class:`Evaluator`
    spectra : bool; also return the PSDs (:class:`Spectra`)
    """
    return Evaluator(road, grid, comfort, model.vehicle)(model, spectra=spectra)
