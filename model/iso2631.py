"""ISO 2631-1:1997 frequency weightings (Annex A), defined once as analogue stages.

``H(p) = H_h(p) H_l(p) H_t(p) H_s(p)`` with ``p = j 2 pi f``:

* high-pass ``H_h = 1 / (1 + sqrt2 w1/p + (w1/p)^2)``, low-pass ``H_l = 1 / (1 + sqrt2 p/w2 + (p/w2)^2)``;
* acceleration-velocity transition ``H_t = (1 + p/w3) / (1 + p/(Q4 w4) + (p/w4)^2)``;
* upward step ``H_s = (w5/w6)^2 (1 + p/(Q5 w5) + (p/w5)^2) / (1 + p/(Q6 w6) + (p/w6)^2)``;

``w_i = 2 pi f_i``; a stage whose frequencies are not given is absent (infinite ``f``).

:func:`weighting_stages` writes each stage as a pair of s-polynomials; everything else derives from them: the
frequency response :func:`weighting` (``scipy.signal.freqs``), its squared magnitude :func:`weighting_power`
(real arithmetic on the same coefficients, for the random-road integrals) and the time-domain weighting
:func:`weighted_history`. The latter is matched exactly to the analogue weighting: the record, padded with
zeros until the weighting's impulse response has decayed (no wrap-around), is transformed with ``rfft``,
multiplied by ``H(j 2 pi f_k)`` at every bin and transformed back. A sampled band-limited signal is thus
weighted with the analogue gain and phase at every frequency up to Nyquist (a recursive bilinear filter at the
2 ms default step, even pre-warped at each stage's corner, is 5.7 % low at 80 Hz for Wk). The step must keep
the ISO band (up to :data:`BAND_UPPER_FREQUENCY`) below :data:`NYQUIST_FRACTION` of the Nyquist frequency, so
that the weighted band is resolved by the simulated samples: ``step <= MAX_TIME_STEP``.
"""

from __future__ import annotations

import math
from functools import cache, lru_cache

import numpy as np
from scipy.fft import irfft, next_fast_len, rfft, rfftfreq

__all__ = [
    "BAND_UPPER_FREQUENCY",
    "MAX_TIME_STEP",
    "NYQUIST_FRACTION",
    "WEIGHTINGS",
    "weighted_history",
    "weighting",
    "weighting_power",
    "weighting_stages",
]

# name: (f1, f2, f3, f4, Q4, f5, Q5, f6, Q6), Hz; None = stage absent.
WEIGHTINGS: dict[str, tuple[float | None, ...]] = {
    "Wk": (0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91),
    "Wd": (0.4, 100.0, 2.0, 2.0, 0.63, None, None, None, None),
    "We": (0.4, 100.0, 1.0, 1.0, 0.63, None, None, None, None),
    "Wj": (0.4, 100.0, None, None, None, 3.75, 0.91, 5.32, 0.91),
}

BAND_UPPER_FREQUENCY = 80.0
"""Upper edge of the ISO 2631-1 evaluation band (Hz): the weightings are specified from 0.5 to 80 Hz."""

NYQUIST_FRACTION = 0.5
"""The evaluation band must end below this fraction of the Nyquist frequency ``1 / (2 step)``."""

MAX_TIME_STEP = NYQUIST_FRACTION / (2.0 * BAND_UPPER_FREQUENCY)
"""Largest time step (s) whose samples resolve the ISO band: 3.125 ms."""

_DECAY_DIGITS = 20.0  # pad until the slowest pole has decayed by e^-20 (2e-9): no wrap-around to speak of


def _check_name(name: str) -> None:
    if name not in WEIGHTINGS:
        raise ValueError(f"unknown ISO 2631-1 weighting {name!r}; expected one of {sorted(WEIGHTINGS)}")


@cache
def weighting_stages(name: str) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    """The stages of an ISO 2631-1 weighting as analogue transfer functions (module docstring).

    Parameters
    ----------
    name : {"Wk", "Wd", "We", "Wj"}

    Returns
    -------
    tuple of (b, a)
        Numerator and denominator coefficients of each stage in descending powers of ``s`` (rad/s), each of
        shape (3,); ``H(s)`` is the product of ``b(s) / a(s)`` over the stages.
    """
    _check_name(name)
    f1, f2, f3, f4, q4, f5, q5, f6, q6 = WEIGHTINGS[name]
    w1, w2 = 2 * math.pi * f1, 2 * math.pi * f2
    stages = [
        ([1.0, 0.0, 0.0], [1.0, math.sqrt(2) * w1, w1**2]),  # high-pass
        ([0.0, 0.0, w2**2], [1.0, math.sqrt(2) * w2, w2**2]),  # low-pass
    ]
    if f3 is not None:
        w3, w4 = 2 * math.pi * f3, 2 * math.pi * f4
        stages.append(([0.0, w4**2 / w3, w4**2], [1.0, w4 / q4, w4**2]))  # transition
    if f5 is not None:
        w5, w6 = 2 * math.pi * f5, 2 * math.pi * f6
        # (w5/w6)^2 (1 + s/(Q5 w5) + s^2/w5^2) / (1 + s/(Q6 w6) + s^2/w6^2), times w6^2 / w6^2
        stages.append(([1.0, w5 / q5, w5**2], [1.0, w6 / q6, w6**2]))  # upward step
    out = []
    for b, a in stages:
        b, a = np.array(b, dtype=float), np.array(a, dtype=float)
        b.setflags(write=False)
        a.setflags(write=False)
        out.append((b, a))
    return tuple(out)


def _frequencies(name: str, frequency: np.ndarray) -> np.ndarray:
    """``frequency`` as a float array, after checking the weighting's name and that every frequency is positive."""
    _check_name(name)
    f = np.asarray(frequency, dtype=float)
    if np.any(f <= 0):
        raise ValueError("ISO 2631-1 weightings need positive frequencies")
    return f


def weighting(name: str, frequency: np.ndarray) -> np.ndarray:
    """Complex ISO 2631-1 weighting ``H(j 2 pi f)``.

    Parameters
    ----------
    name : {"Wk", "Wd", "We", "Wj"}
    frequency : array_like, Hz, positive.

    Returns
    -------
    numpy.ndarray, complex, the shape of ``frequency``
        Dimensionless; ``abs`` gives the weighting factor (e.g. Wk = 0.482 at 1 Hz).
    """
    f = _frequencies(name, frequency)
    from scipy.signal import freqs  # here, not at import: scipy.signal takes 0.5 s to import, in every worker

    w = 2 * math.pi * f.ravel()
    h = np.ones(w.shape, dtype=complex)
    for b, a in weighting_stages(name):
        h *= freqs(b, a, worN=w)[1]
    return h.reshape(f.shape)


def weighting_power(name: str, frequency: np.ndarray) -> np.ndarray:
    """Squared magnitude ``|H(j 2 pi f)|^2`` of an ISO 2631-1 weighting, equal to ``abs(weighting(name, f))**2``
    to rounding: each stage ``b(s) / a(s)`` (quadratics, :func:`weighting_stages`) at ``s = j w`` is
    ``((b2 - b0 w^2)^2 + (b1 w)^2) / ((a2 - a0 w^2)^2 + (a1 w)^2)``, in real arithmetic.

    Parameters
    ----------
    name : {"Wk", "Wd", "We", "Wj"}
    frequency : array_like, Hz, positive.

    Returns
    -------
    numpy.ndarray, float, the shape of ``frequency``; dimensionless
    """
    f = _frequencies(name, frequency)
    w = 2 * math.pi * f
    w2 = w * w
    power = np.ones(f.shape)
    for b, a in weighting_stages(name):
        power *= ((b[2] - b[0] * w2) ** 2 + (b[1] * w) ** 2) / ((a[2] - a[0] * w2) ** 2 + (a[1] * w) ** 2)
    return power


@lru_cache(maxsize=64)
def _bin_response(name: str, n_fft: int, step: float) -> np.ndarray:
    f = rfftfreq(n_fft, step)
    h = np.zeros(f.size, dtype=complex)  # every weighting is zero at DC (high-pass)
    h[1:] = weighting(name, f[1:])
    h.setflags(write=False)
    return h


@cache
def _padding(name: str) -> float:
    """Time (s) for the slowest pole of the weighting to decay by e^-20."""
    decay = min(float(np.min(-np.roots(a).real)) for _, a in weighting_stages(name))
    return _DECAY_DIGITS / decay


def weighted_history(signal: np.ndarray, step: float, weighting_name: str) -> np.ndarray:
    """ISO 2631-1 frequency-weighted time history of a record that starts from rest (module docstring).

    Parameters
    ----------
    signal : array_like, shape (..., n); acceleration, m/s^2, sampled every ``step`` along the last axis (a
        stack of records is weighted at once); zero before the record
    step : float, s; at most :data:`MAX_TIME_STEP`
    weighting_name : {"Wk", "Wd", "We", "Wj"}

    Returns
    -------
    numpy.ndarray, shape of ``signal``, m/s^2

    Raises
    ------
    ValueError
        For an unknown weighting or a step too coarse for the ISO band.
    """
    _check_name(weighting_name)
    step = float(step)
    if not 0.0 < step <= MAX_TIME_STEP * (1 + 1e-12):
        raise ValueError(
            f"time step {step:g} s is too coarse for ISO 2631-1 weighting: the band up to "
            f"{BAND_UPPER_FREQUENCY:g} Hz must lie below {NYQUIST_FRACTION:g} of Nyquist (step <= {MAX_TIME_STEP:g} s)"
        )
    x = np.asarray(signal, dtype=float)
    n = x.shape[-1]
    n_fft = next_fast_len(n + math.ceil(_padding(weighting_name) / step), real=True)
    return irfft(rfft(x, n_fft) * _bin_response(weighting_name, n_fft, step), n_fft)[..., :n]
