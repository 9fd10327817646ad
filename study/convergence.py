"""``python -m study convergence``: how every index depends on the grid density and on the band.

Prints, for one configuration, each index at 300, 600, 1200 (the default) and 9600 grid points with the
relative difference of the default from the finest, and each index for lower band limits 0.1, 0.25, 0.5
(default) and 1 Hz.
"""

from __future__ import annotations

import pandas as pd

from model import Evaluator, FrequencyGrid
from model.paper import configuration

__all__ = ["band_table", "grid_table"]

POINTS = (300, 600, 1200, 9600)
LOWER_LIMITS = (0.1, 0.25, 0.5, 1.0)
SHOWN = (
    "R_I",
    "sigma_PAD",
    "sigma_RAD",
    "gamma_SWS_front",
    "gamma_SWS_rear",
    "gamma_TDF_front",
    "gamma_TDF_rear",
    "D_bounce",
    "D_pitch",
    "D_roll",
    "D_wheel_pitch",
    "D_wheel_bounce",
    "D_wheel_roll",
    "D_articulation",
)


def grid_table(name: str = "acs") -> pd.DataFrame:
    """Indexes of configuration ``name`` against the number of grid points (default band)."""
    model = configuration(name)
    results = {n: Evaluator(grid=FrequencyGrid(n_points=n))(model).indexes for n in POINTS}
    rows = []
    for key in SHOWN:
        row = {"index": key} | {f"n={n}": results[n][key] for n in POINTS}
        row["default_vs_finest"] = results[1200][key] / results[POINTS[-1]][key] - 1.0
        rows.append(row)
    return pd.DataFrame(rows)


def band_table(name: str = "acs") -> pd.DataFrame:
    """Indexes of configuration ``name`` against the lower band limit (upper 80 Hz, same density)."""
    model = configuration(name)
    results = {}
    for f_min in LOWER_LIMITS:
        grid = FrequencyGrid(f_min=f_min, n_points=int(1200 * (1 + 0.3 * (0.5 / f_min - 1))))
        results[f_min] = Evaluator(grid=grid)(model).indexes
    return pd.DataFrame([{"index": key} | {f"f_min={f:g} Hz": results[f][key] for f in LOWER_LIMITS} for key in SHOWN])


def main(name: str) -> int:
    """Print both tables for configuration ``name``; returns the exit status."""
    with pd.option_context("display.width", 200, "display.float_format", lambda v: f"{v:.4g}"):
        print(f"{name}: indexes against grid points (band 0.5-80 Hz, log spacing)")
        print(grid_table(name).to_string(index=False))
        print(f"\n{name}: indexes against the lower band limit (upper 80 Hz)")
        print(band_table(name).to_string(index=False))
    return 0
