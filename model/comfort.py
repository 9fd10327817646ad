"""Where and how ride comfort is measured: the definition of R_I.

``ComfortPoint(kind="cg")`` (default, the paper's reading): ``R_I`` is the ISO 2631-1 Wk-weighted RMS of the
body's vertical acceleration at its centre of gravity over the analysis band. Rotations do not enter.

``ComfortPoint(kind="stretcher")``: a patient lying on a stretcher fixed to the body. With body-fixed
positions ``x`` (forward of the CG, m) and ``y`` (left of the CG, m), the vertical acceleration at a point is
``z_s'' - x theta'' + y phi''``; a point ``height`` above the CG also moves horizontally,
``a_x = height * theta''`` and ``a_y = -height * phi''``. Following ISO 2631-1 for recumbent persons, Wk weights
the vertical acceleration under the pelvis, Wj that under the head and Wd the horizontal ones under the
pelvis; ``R_I`` is the root sum of squares of these weighted RMS values (multiplying factors 1). The
stretcher position is not in the paper; the defaults put the pelvis 0.7 m behind and the head 0.2 m ahead of
the CG, 0.3 m left of the centreline, at CG height (an assumed, typical patient-compartment layout).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .parameters import ParameterError, ParameterSet, quantity

__all__ = ["ComfortPoint", "comfort_channels"]


@dataclass(frozen=True)
class ComfortPoint(ParameterSet):
    """Definition of the comfort index R_I (module docstring)."""

    kind: str = "cg"
    pelvis_x: float = quantity(-0.7, "m", "pelvis position forward of the CG", low=-10.0, low_inclusive=True, high=10.0)
    head_x: float = quantity(0.2, "m", "head position forward of the CG", low=-10.0, low_inclusive=True, high=10.0)
    lateral_y: float = quantity(
        0.3, "m", "stretcher position left of the centreline", low=-5.0, low_inclusive=True, high=5.0
    )
    height: float = quantity(0.0, "m", "stretcher height above the body CG", low=-5.0, low_inclusive=True, high=5.0)

    def _check(self) -> None:
        if self.kind not in ("cg", "stretcher"):
            raise ParameterError(f"ComfortPoint.kind = {self.kind!r} is not allowed; expected 'cg' or 'stretcher'")


def comfort_channels(point: ComfortPoint) -> list[tuple[str, str, np.ndarray]]:
    """Weighted acceleration channels whose root sum of squares is R_I.

    Returns
    -------
    list of (name, weighting, row)
        ``row`` (shape (7,)) maps the coordinate accelerations to the channel's acceleration, m/s^2.
    """
    if point.kind == "cg":
        return [("cg_vertical", "Wk", np.array([1.0, 0, 0, 0, 0, 0, 0]))]
    x_p, x_h, y, h = point.pelvis_x, point.head_x, point.lateral_y, point.height
    channels = [
        ("pelvis_vertical", "Wk", np.array([1.0, -x_p, y, 0, 0, 0, 0])),
        ("head_vertical", "Wj", np.array([1.0, -x_h, y, 0, 0, 0, 0])),
    ]
    if h != 0.0:
        channels += [
            ("pelvis_longitudinal", "Wd", np.array([0.0, h, 0, 0, 0, 0, 0])),
            ("pelvis_lateral", "Wd", np.array([0.0, 0, -h, 0, 0, 0, 0])),
        ]
    return channels
