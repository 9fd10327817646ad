"""ISO 2631-1:1997 frequency weightings (Annex A, analytic form).

``H(p) = H_h(p) H_l(p) H_t(p) H_s(p)`` with ``p = j 2 pi f``:

* high-pass ``H_h = 1 / (1 + sqrt2 w1/p + (w1/p)^2)``, low-pass ``H_l = 1 / (1 + sqrt2 p/w2 + (p/w2)^2)``;
* acceleration-velocity transition ``H_t = (1 + p/w3) / (1 + p/(Q4 w4) + (p/w4)^2)``;
* upward step ``H_s = (w5/w6)^2 (1 + p/(Q5 w5) + (p/w5)^2) / (1 + p/(Q6 w6) + (p/w6)^2)``;

``w_i = 2 pi f_i``; a stage whose frequencies are not given is absent (infinite ``f``).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["WEIGHTINGS", "weighting"]

# name: (f1, f2, f3, f4, Q4, f5, Q5, f6, Q6), Hz; None = stage absent.
WEIGHTINGS: dict[str, tuple[float | None, ...]] = {
    "Wk": (0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91),
    "Wd": (0.4, 100.0, 2.0, 2.0, 0.63, None, None, None, None),
    "We": (0.4, 100.0, 1.0, 1.0, 0.63, None, None, None, None),
    "Wj": (0.4, 100.0, None, None, None, 3.75, 0.91, 5.32, 0.91),
}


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
    if name not in WEIGHTINGS:
        raise ValueError(f"unknown ISO 2631-1 weighting {name!r}; expected one of {sorted(WEIGHTINGS)}")
    f = np.asarray(frequency, dtype=float)
    if np.any(f <= 0):
        raise ValueError("ISO 2631-1 weightings need positive frequencies")
    f1, f2, f3, f4, q4, f5, q5, f6, q6 = WEIGHTINGS[name]
    p = 2j * math.pi * f
    w1, w2 = 2 * math.pi * f1, 2 * math.pi * f2
    h = 1.0 / (1.0 + math.sqrt(2) * w1 / p + (w1 / p) ** 2)
    h = h / (1.0 + math.sqrt(2) * p / w2 + (p / w2) ** 2)
    if f3 is not None:
        w3, w4 = 2 * math.pi * f3, 2 * math.pi * f4
        h = h * (1.0 + p / w3) / (1.0 + p / (q4 * w4) + (p / w4) ** 2)
    if f5 is not None:
        w5, w6 = 2 * math.pi * f5, 2 * math.pi * f6
        h = h * (w5 / w6) ** 2 * (1.0 + p / (q5 * w5) + (p / w5) ** 2) / (1.0 + p / (q6 * w6) + (p / w6) ** 2)
    return h
