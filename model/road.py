"""Random road input (ISO 8608) for the four wheels.

Spatial displacement PSD ``G_d(n) = G_d(n0) (n / n0)^-w`` (one-sided, m^3, ``n`` in cycles/m, ``n0 = 0.1``);
at speed ``V`` the temporal PSD is ``G_q(f) = G_d(f / V) / V = G_d(n0) n0^w f^-w V^(w-1)`` (m^2/Hz), the
paper's form. An optional ``cutoff_wavenumber`` ``n_c`` flattens the spectrum below it,
``G_d(n) = G_d(n0) n0^w (n^2 + n_c^2)^(-w/2)``, which makes the road displacement stationary (for w = 2, a
first-order filtered white noise).

The rear wheels follow the front ones with the delay ``(a + b) / V``. Left/right coherence ``c(n)``:

``"independent"``
                   the two tracks are uncorrelated, ``c = 0``;
``"coherent"``
                   both tracks identical, ``c = 1`` (no roll excitation);
``"isotropic"``
                   an isotropic surface of waviness 2, ``c(n) = x K1(x)`` with ``x = 2 pi n B`` and ``B`` the
                   track width (Kamash & Robson; ``c -> 1`` as ``n -> 0``, ``-> 0`` for short waves);
``"independent_wheels"``
                   all four wheel inputs mutually uncorrelated (no wheelbase delay): a limiting case.

The four wheel inputs are written as a sum of uncorrelated *sources*: for two tracks, the in-phase
``(q_l + q_r)/sqrt2`` with PSD ``G_q (1 + c)`` and the anti-phase ``(q_l - q_r)/sqrt2`` with PSD
``G_q (1 - c)``, each reaching the wheels through a direction vector carrying the rear delay.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import k1

from .parameters import ParameterError, ParameterSet, quantity

__all__ = ["COHERENCE_MODELS", "ISO8608_CLASSES", "RoadInput", "RoadSources"]

ISO8608_CLASSES: dict[str, float] = {
    "A": 16e-6,
    "B": 64e-6,
    "C": 256e-6,
    "D": 1024e-6,
    "E": 4096e-6,
    "F": 16384e-6,
    "G": 65536e-6,
    "H": 262144e-6,
}
"""Geometric-mean ``G_d(n0)`` of each ISO 8608 class, m^3 (n0 = 0.1 cycles/m)."""

COHERENCE_MODELS = ("independent", "coherent", "isotropic", "independent_wheels")


@dataclass(frozen=True)
class RoadSources:
    """Four wheel inputs as uncorrelated sources on a frequency grid.

    Attributes
    ----------
    psd : numpy.ndarray, shape (n_freq, n_sources)
        One-sided PSD of each source, m^2/Hz.
    directions : numpy.ndarray, shape (n_freq, 4, n_sources), complex
        Wheel displacement (fl, fr, rl, rr) per unit source amplitude.
    """

    psd: np.ndarray
    directions: np.ndarray

    def cross_spectrum(self) -> np.ndarray:
        """Wheel-input cross-spectral matrix ``S_ik = E[q_i q_k^*]``, m^2/Hz, shape (n_freq, 4, 4)."""
        d = self.directions
        return np.einsum("fis,fs,fks->fik", d, self.psd, d.conj())


@dataclass(frozen=True)
class RoadInput(ParameterSet):
    """A straight run at constant speed over a random road (default: the paper's class B at 50 km/h)."""

    roughness: float = quantity(64e-6, "m^3", "G_d(n0), displacement PSD at n0 (ISO 8608 class B: 64e-6)")
    speed: float = quantity(50.0 / 3.6, "m/s", "forward speed V", high=100.0)
    waviness: float = quantity(2.0, "1", "exponent w of the spatial PSD", low=1.0, low_inclusive=True, high=3.5)
    reference_wavenumber: float = quantity(0.1, "cycles/m", "reference spatial frequency n0")
    cutoff_wavenumber: float = quantity(
        0.0, "cycles/m", "spatial frequency below which the PSD is flat (0: pure power law)", low_inclusive=True
    )
    track_width: float = quantity(1.28, "m", "distance B between the left and right wheel tracks (2 t)", high=5.0)
    coherence: str = "independent"

    def _check(self) -> None:
        if self.coherence not in COHERENCE_MODELS:
            raise ParameterError(
                f"RoadInput.coherence = {self.coherence!r} is not allowed; expected one of {COHERENCE_MODELS}",
                "coherence",
            )

    @classmethod
    def iso_class(cls, road_class: str, **kwargs: object) -> RoadInput:
        """Road of ISO 8608 class ``road_class`` ("A" to "H") with its geometric-mean roughness."""
        key = str(road_class).upper()
        if key not in ISO8608_CLASSES:
            raise ParameterError(
                f"ISO 8608 road class {road_class!r} is unknown; expected one of {sorted(ISO8608_CLASSES)}"
            )
        return cls(roughness=ISO8608_CLASSES[key], **kwargs)  # type: ignore[arg-type]

    def temporal_psd(self, frequency: np.ndarray) -> np.ndarray:
        """One track's displacement PSD ``G_q(f)``, m^2/Hz, the shape of ``frequency`` (Hz, positive)."""
        f = np.asarray(frequency, dtype=float)
        n = f / self.speed
        w, n0 = self.waviness, self.reference_wavenumber
        spatial = self.roughness * n0**w * (n**2 + self.cutoff_wavenumber**2) ** (-w / 2.0)
        return spatial / self.speed

    def track_coherence(self, frequency: np.ndarray) -> np.ndarray:
        """Left/right coherence ``c(f)`` (real, in [0, 1]), the shape of ``frequency``."""
        f = np.asarray(frequency, dtype=float)
        if self.coherence in ("independent", "independent_wheels"):
            return np.zeros_like(f)
        if self.coherence == "coherent":
            return np.ones_like(f)
        x = 2.0 * np.pi * (f / self.speed) * self.track_width
        return x * k1(x)

    def sources(self, frequency: np.ndarray, wheelbase: float) -> RoadSources:
        """The wheel inputs as uncorrelated sources (module docstring).

        Parameters
        ----------
        frequency : numpy.ndarray, shape (n_freq,), Hz
        wheelbase : float, m; the rear wheels lag by ``wheelbase / speed``.
        """
        f = np.asarray(frequency, dtype=float).ravel()
        g = self.temporal_psd(f)
        if self.coherence == "independent_wheels":
            directions = np.broadcast_to(np.eye(4, dtype=complex), (f.size, 4, 4)).copy()
            return RoadSources(psd=np.repeat(g[:, None], 4, axis=1), directions=directions)
        delay = np.exp(-2j * np.pi * f * wheelbase / self.speed)
        one = np.ones_like(delay)
        c = self.track_coherence(f)
        in_phase = np.stack([one, one, delay, delay], axis=1) / np.sqrt(2.0)
        anti_phase = np.stack([one, -one, delay, -delay], axis=1) / np.sqrt(2.0)
        if self.coherence == "coherent":
            return RoadSources(psd=(2.0 * g)[:, None], directions=in_phase[:, :, None])
        psd = np.stack([g * (1.0 + c), g * (1.0 - c)], axis=1)
        return RoadSources(psd=psd, directions=np.stack([in_phase, anti_phase], axis=2))
