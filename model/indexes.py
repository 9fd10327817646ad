"""Random-road performance indexes of one design: the evaluator the optimiser calls.

All indexes are integrals over the :class:`~model.response.FrequencyGrid` band (Simpson's rule) of one-sided
PSDs of the responses to the :class:`~model.road.RoadInput`:

``R_I``                 comfort index, m/s^2 (definition: :mod:`model.comfort`)
``sigma_PAD, sigma_RAD``  RMS body pitch and roll angle, rad
``sigma_SWS_<axle>``    RMS suspension deflection, m, averaged in variance over the axle's two corners
``gamma_SWS_<axle>``    ``sigma_SWS / D_0``, with ``D_0`` the static deflection (sprung share / spring rate)
``sigma_TDF_<axle>``    RMS dynamic tyre force ``k_t (z_u - z_g)``, N
``gamma_TDF_<axle>``    ``sigma_TDF / F_0``, with ``F_0`` the static tyre load (sprung share + unsprung weight)
``D_<mode>``            motion-mode energy (MESD integral) of each of the seven modes, J;
                        ``D_bounce, D_pitch, D_roll`` are those of the body modes
``f_<mode>, zeta_<mode>``  undamped natural frequency (Hz) and damping ratio

MESD (eqs. 24-43, made consistent): the state response is split into the modes' contributions
``x_j = sum over the mode's eigenpair of V_k V^-1_k x``; the mode's energy spectral density is
``D_j(f) = 1/2 sum_sources G_s(f) (v_j^H M v_j + x_j^H K x_j)``, kinetic plus potential, J/Hz, with ``K`` the
total stiffness: springs, bars, tyres (road held at rest) and the PR-IHPS accumulators, whose energy
``1/2 sum_c V_c^2 / (C_a + C_p)`` equals ``1/2 x^T K_PR x``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .comfort import ComfortPoint, comfort_channels
from .constants import N_DOF
from .iso2631 import weighting
from .modal import BODY_MODES, MODE_LABELS, ModalDecomposition, Mode, modal_decomposition
from .response import FrequencyGrid, direct_response, modal_state_response, simpson_weights
from .road import RoadInput
from .system import LinearModel
from .vehicle import Vehicle, corner_deflection_matrix, static_suspension_deflection, static_tyre_load, wheel_selector

__all__ = [
    "INDEX_UNITS",
    "Evaluation",
    "Evaluator",
    "Spectra",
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


class Evaluator:
    """Evaluates designs on one road, grid and comfort definition; everything that does not depend on the
    design (grid, road sources, weightings, quadrature weights, output maps) is computed once here.

    Parameters
    ----------
    road : RoadInput, default the paper's class B at 50 km/h, independent tracks
    grid : FrequencyGrid, default 0.5-80 Hz, 1200 log-spaced points
    comfort : ComfortPoint, default the body CG (the paper's reading)
    vehicle : Vehicle, default Appendix 2; fixes the geometry, static loads and wheelbase delay. Models
        passed to :meth:`__call__` must share its geometry.
    """

    def __init__(
        self,
        road: RoadInput | None = None,
        grid: FrequencyGrid | None = None,
        comfort: ComfortPoint | None = None,
        vehicle: Vehicle | None = None,
    ) -> None:
        self.road = road or RoadInput()
        self.grid = grid or FrequencyGrid()
        self.comfort = comfort or ComfortPoint()
        self.vehicle = vehicle or Vehicle()
        v = self.vehicle
        self.frequency = self.grid.frequencies()
        self.omega = 2.0 * np.pi * self.frequency
        self.sources = self.road.sources(self.frequency, v.wheelbase)
        self.quadrature = simpson_weights(self.frequency)
        self._channels = comfort_channels(self.comfort)
        self._weights = np.stack([np.abs(weighting(w, self.frequency)) ** 2 for _, w, _ in self._channels], axis=1)
        # displacement outputs: theta, phi, four deflections, four wheel displacements
        self._x_rows = np.vstack([np.eye(N_DOF)[1:3], corner_deflection_matrix(v), wheel_selector()])
        self._a_rows = np.vstack([row for _, _, row in self._channels] + [np.eye(N_DOF)[:3]])
        self._d0 = static_suspension_deflection(v)
        self._f0 = static_tyre_load(v)
        n_f, n_src = self.sources.psd.shape
        # flattened (frequency, source) layout: column f * n_src + s
        self._directions = self.sources.directions.transpose(1, 0, 2).reshape(4, n_f * n_src)
        self._jw = np.repeat(1j * self.omega, n_src)
        gw = self.sources.psd * self.quadrature[:, None]
        self._gw = gw.ravel()
        w2 = (self.omega**2)[:, None, None] * self._weights[:, None, :]  # (n_f, 1, n_ch)
        self._gw_comfort = (gw[:, :, None] * w2).reshape(n_f * n_src, -1)
        self._gw_body_acc = (gw * (self.omega**2)[:, None]).ravel()

    def _unflatten(self, y: np.ndarray) -> np.ndarray:
        """(n_out, n_f * n_src) -> (n_f, n_out, n_src)."""
        n_f, n_src = self.sources.psd.shape
        return y.reshape(y.shape[0], n_f, n_src).transpose(1, 0, 2)

    def __call__(self, model: LinearModel, *, spectra: bool = False) -> Evaluation:
        """Evaluate every random-road index of ``model`` (see the module docstring).

        Returns
        -------
        Evaluation
        """
        if model.vehicle.wheelbase != self.vehicle.wheelbase:
            raise ValueError("the model's wheelbase differs from the one this Evaluator was built for")
        a, b = model.state_space()
        modal = modal_decomposition(a, model.mass)
        if modal.reliable:
            q = modal_state_response(modal.eigenvalues, modal.left, b, self._directions, self._jw)
            x = (self._x_rows @ modal.right[:N_DOF]) @ q
            v = (self._a_rows @ modal.right[N_DOF:]) @ q
        else:
            q = None
            coords = direct_response(model, self.frequency, self.sources.directions)
            flat = coords.transpose(1, 0, 2).reshape(N_DOF, -1)
            x = self._x_rows @ flat
            v = self._jw[None, :] * (self._a_rows @ flat)
        x[6:10] -= self._directions  # wheel minus road: tyre deflection
        x_abs2 = x.real**2 + x.imag**2
        v_abs2 = v.real**2 + v.imag**2
        x_var = x_abs2 @ self._gw
        n_ch = len(self._channels)
        comfort_var = np.einsum("cn,nc->c", v_abs2[:n_ch], self._gw_comfort)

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
        if q is not None:
            density = mode_energy_density(modal, model, q)  # (7, n_f * n_src)
            energies = density @ self._gw
        else:
            density = None
            energies = np.full(len(MODE_LABELS), np.nan)
        for label, energy in zip(MODE_LABELS, energies, strict=True):
            idx[f"D_{label}"] = float(energy)
        for short, label in BODY_MODES.items():
            idx[f"D_{short}"] = idx[f"D_{label}"]
        idx["D_total"] = float(np.sum(energies))
        for mode in modal.modes:
            idx[f"f_{mode.label}"] = mode.frequency_hz
            idx[f"zeta_{mode.label}"] = mode.damping_ratio
        out = None
        if spectra:
            g = self.sources.psd
            comfort_psd = psd(self._unflatten(v[:n_ch]), g) * (self.omega**2)[:, None] * self._weights
            body_acc = psd(self._unflatten(v[n_ch:]), g) * (self.omega**2)[:, None]
            if density is None:
                mesd = np.full((self.frequency.size, len(MODE_LABELS)), np.nan)
            else:
                mesd = np.einsum("mfs,fs->fm", density.reshape(len(MODE_LABELS), *g.shape), g)
            comfort = {name: comfort_psd[:, i] for i, (name, _, _) in enumerate(self._channels)}
            out = Spectra(self.frequency, body_acc, mesd, comfort)
        return Evaluation(idx, modal.modes, "modal" if modal.reliable else "direct", modal.condition, out)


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
