"""Transient manoeuvres: input histories with named, validated parameters.

Each manoeuvre gives, on a fixed time grid, the body's longitudinal deceleration ``a_x(t)`` (m/s^2, positive
when braking), its lateral acceleration ``a_y(t)`` (m/s^2, positive in a left turn) and the road height under
each wheel ``z_g(t)`` (m, (fl, fr, rl, rr)). How they load the body is :func:`model.transient.manoeuvre_loads`.

``Braking``       a ramp to a peak deceleration, a hold, a ramp back to zero (an emergency stop at 0.7 g by
                  default).
``SteadySteer``   a ramp to a constant lateral acceleration (slow enough to be quasi-static).
``StepSteer``     a fast rise to a constant lateral acceleration (ISO 7401-style step input).
``DoubleLaneChange``  the lateral acceleration of a path shaped after ISO 3888-1 (lane offset 3.5 m; a 30 m
                  transition, 25 m in the side lane, a 25 m transition back) driven at ``speed``; each transition
                  is a cycloid ``y = Y (s - sin(2 pi s) / 2 pi)``, whose curvature (hence ``a_y = V^2 y''``) is
                  continuous and zero at both ends; the history is scaled to ``peak_lateral_acceleration``
                  (default 6 m/s^2: the path at 80 km/h would ask for more grip than a van has).
``Bump``          a discrete obstacle (half-sine or plateau with half-sine flanks) under both wheels of an axle
                  (or one side), the rear wheels after the wheelbase delay ``(a + b) / V``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .parameters import ParameterError, ParameterSet, quantity

__all__ = [
    "MANOEUVRES",
    "Braking",
    "Bump",
    "DoubleLaneChange",
    "Manoeuvre",
    "ManoeuvreInput",
    "SteadySteer",
    "StepSteer",
    "manoeuvre_from_dict",
]


@dataclass(frozen=True)
class ManoeuvreInput:
    """Input histories on a uniform grid.

    Attributes
    ----------
    time : numpy.ndarray, shape (n,), s, uniform step
    deceleration : numpy.ndarray, shape (n,), m/s^2 (positive braking)
    lateral : numpy.ndarray, shape (n,), m/s^2 (positive left turn)
    road : numpy.ndarray, shape (n, 4), m
    steady : tuple of float or None; ``(t0, t1)``, s, the interval where the inputs are constant and non-zero
    input_end : float, s; when the input stops changing for the last time
    """

    time: np.ndarray
    deceleration: np.ndarray
    lateral: np.ndarray
    road: np.ndarray
    steady: tuple[float, float] | None
    input_end: float


def _grid(duration: float, step: float) -> np.ndarray:
    return np.arange(round(duration / step) + 1) * step


def _ramp(t: np.ndarray, start: float, length: float) -> np.ndarray:
    """0 before ``start``, 1 after ``start + length``, a half-cosine blend between (smooth in a_x and jerk)."""
    if length <= 0:
        return (t >= start).astype(float)
    s = np.clip((t - start) / length, 0.0, 1.0)
    return 0.5 - 0.5 * np.cos(np.pi * s)


class Manoeuvre(ParameterSet):
    """Common part of the manoeuvres: ``duration`` and ``time_step`` fields and :meth:`inputs`."""

    kind = ""

    def _check_grid(self) -> None:
        duration, step = getattr(self, "duration"), getattr(self, "time_step")  # noqa: B009
        if duration / step > 200000:
            raise ParameterError(
                f"{type(self).__name__}: duration / time_step = {duration / step:.0f} steps is too many "
                "(at most 200000)"
            )

    def inputs(self, wheelbase: float) -> ManoeuvreInput:  # pragma: no cover - overridden
        """Input histories of this manoeuvre for a vehicle of ``wheelbase`` (m); see :class:`ManoeuvreInput`."""
        raise NotImplementedError


@dataclass(frozen=True)
class Braking(Manoeuvre):
    """Emergency braking: deceleration ramp to a peak, hold, release."""

    peak_deceleration: float = quantity(0.7 * 9.80665, "m/s^2", "peak deceleration (0.7 g)", high=15.0)
    start: float = quantity(0.5, "s", "time the brakes are applied", low_inclusive=True, high=60.0)
    ramp_time: float = quantity(0.3, "s", "time to reach the peak (and to release)", low_inclusive=True, high=10.0)
    hold_time: float = quantity(2.5, "s", "time held at the peak", high=60.0)
    duration: float = quantity(6.0, "s", "simulated time", high=600.0)
    time_step: float = quantity(2e-3, "s", "output and integration step", high=0.05)
    kind = "braking"

    def _check(self) -> None:
        self._check_grid()
        end = self.start + 2 * self.ramp_time + self.hold_time
        if end > self.duration:
            raise ParameterError(
                f"Braking: start + 2 ramp_time + hold_time = {end:g} s exceeds duration = {self.duration:g} s"
            )

    def inputs(self, wheelbase: float) -> ManoeuvreInput:
        """Input histories of this manoeuvre for a vehicle of ``wheelbase`` (m); see :class:`ManoeuvreInput`."""
        t = _grid(self.duration, self.time_step)
        on = _ramp(t, self.start, self.ramp_time)
        off = _ramp(t, self.start + self.ramp_time + self.hold_time, self.ramp_time)
        a_x = self.peak_deceleration * (on - off)
        steady = (self.start + self.ramp_time, self.start + self.ramp_time + self.hold_time)
        return ManoeuvreInput(t, a_x, np.zeros_like(t), np.zeros((t.size, 4)), steady, steady[1] + self.ramp_time)


@dataclass(frozen=True)
class SteadySteer(Manoeuvre):
    """A slow ramp to a constant lateral acceleration (steady-state cornering)."""

    lateral_acceleration: float = quantity(
        5.0, "m/s^2", "steady lateral acceleration (positive: left turn)", low=-15.0, low_inclusive=True, high=15.0
    )
    start: float = quantity(0.5, "s", "start of the ramp", low_inclusive=True, high=60.0)
    ramp_time: float = quantity(2.0, "s", "ramp duration", high=60.0)
    duration: float = quantity(8.0, "s", "simulated time", high=600.0)
    time_step: float = quantity(2e-3, "s", "output and integration step", high=0.05)
    kind = "steady_steer"

    def _check(self) -> None:
        self._check_grid()
        if self.start + self.ramp_time + 1.0 > self.duration:
            raise ParameterError(f"SteadySteer: duration = {self.duration:g} s leaves less than 1 s after the ramp")

    def inputs(self, wheelbase: float) -> ManoeuvreInput:
        """Input histories of this manoeuvre for a vehicle of ``wheelbase`` (m); see :class:`ManoeuvreInput`."""
        t = _grid(self.duration, self.time_step)
        a_y = self.lateral_acceleration * _ramp(t, self.start, self.ramp_time)
        end = self.start + self.ramp_time
        return ManoeuvreInput(t, np.zeros_like(t), a_y, np.zeros((t.size, 4)), (end, self.duration), end)


@dataclass(frozen=True)
class StepSteer(Manoeuvre):
    """A step steer: a fast rise to a constant lateral acceleration."""

    lateral_acceleration: float = quantity(
        4.0, "m/s^2", "final lateral acceleration (positive: left turn)", low=-15.0, low_inclusive=True, high=15.0
    )
    start: float = quantity(0.5, "s", "start of the rise", low_inclusive=True, high=60.0)
    rise_time: float = quantity(0.15, "s", "rise duration", low_inclusive=True, high=5.0)
    duration: float = quantity(5.0, "s", "simulated time", high=600.0)
    time_step: float = quantity(2e-3, "s", "output and integration step", high=0.05)
    kind = "step_steer"

    def _check(self) -> None:
        self._check_grid()
        if self.start + self.rise_time + 1.0 > self.duration:
            raise ParameterError(f"StepSteer: duration = {self.duration:g} s leaves less than 1 s after the rise")

    def inputs(self, wheelbase: float) -> ManoeuvreInput:
        """Input histories of this manoeuvre for a vehicle of ``wheelbase`` (m); see :class:`ManoeuvreInput`."""
        t = _grid(self.duration, self.time_step)
        a_y = self.lateral_acceleration * _ramp(t, self.start, self.rise_time)
        end = self.start + self.rise_time
        return ManoeuvreInput(t, np.zeros_like(t), a_y, np.zeros((t.size, 4)), (end, self.duration), end)


@dataclass(frozen=True)
class DoubleLaneChange(Manoeuvre):
    """Lateral acceleration of a double lane change shaped after ISO 3888-1."""

    speed_kmh: float = quantity(80.0, "km/h", "entry speed (ISO 3888-1: 80 km/h)", high=200.0)
    lane_offset: float = quantity(3.5, "m", "lateral offset of the side lane", high=10.0)
    entry_length: float = quantity(15.0, "m", "straight before the first transition", low_inclusive=True, high=200.0)
    transition_out: float = quantity(30.0, "m", "length of the first transition", high=200.0)
    side_lane_length: float = quantity(25.0, "m", "length driven in the side lane", low_inclusive=True, high=200.0)
    transition_back: float = quantity(25.0, "m", "length of the transition back", high=200.0)
    peak_lateral_acceleration: float = quantity(
        6.0, "m/s^2", "scale the history to this peak (0: as the path gives it)", low_inclusive=True, high=15.0
    )
    settle_time: float = quantity(3.0, "s", "simulated time after the path", high=60.0)
    time_step: float = quantity(2e-3, "s", "output and integration step", high=0.05)
    kind = "double_lane_change"

    @property
    def duration(self) -> float:
        length = self.entry_length + self.transition_out + self.side_lane_length + self.transition_back
        return length / (self.speed_kmh / 3.6) + self.settle_time

    def _check(self) -> None:
        self._check_grid()

    def inputs(self, wheelbase: float) -> ManoeuvreInput:
        """Input histories of this manoeuvre for a vehicle of ``wheelbase`` (m); see :class:`ManoeuvreInput`."""
        v = self.speed_kmh / 3.6
        t = _grid(self.duration, self.time_step)
        x = v * t
        a_y = np.zeros_like(t)
        for start, length, sign in (
            (self.entry_length, self.transition_out, 1.0),
            (self.entry_length + self.transition_out + self.side_lane_length, self.transition_back, -1.0),
        ):
            s = (x - start) / length
            inside = (s >= 0) & (s <= 1)
            # cycloid y = sign Y (s - sin(2 pi s) / (2 pi)): continuous curvature, y'' = sign Y 2 pi sin(2 pi s) / L^2
            a_y[inside] += sign * v**2 * self.lane_offset * 2 * np.pi / length**2 * np.sin(2 * np.pi * s[inside])
        if self.peak_lateral_acceleration > 0:
            a_y *= self.peak_lateral_acceleration / np.abs(a_y).max()
        end = (self.entry_length + self.transition_out + self.side_lane_length + self.transition_back) / v
        return ManoeuvreInput(t, np.zeros_like(t), a_y, np.zeros((t.size, 4)), None, end)


@dataclass(frozen=True)
class Bump(Manoeuvre):
    """A discrete bump crossed at constant speed."""

    height: float = quantity(0.05, "m", "bump height", low=-0.5, low_inclusive=True, high=0.5)
    length: float = quantity(0.5, "m", "bump length along the road (flanks included)", high=20.0)
    plateau: float = quantity(0.0, "m", "flat top length (0: a half-sine)", low_inclusive=True, high=20.0)
    speed_kmh: float = quantity(30.0, "km/h", "crossing speed", high=200.0)
    start: float = quantity(0.5, "s", "time the front wheels reach the bump", low_inclusive=True, high=60.0)
    duration: float = quantity(4.0, "s", "simulated time", high=600.0)
    time_step: float = quantity(1e-3, "s", "output and integration step", high=0.05)
    sides: str = "both"
    kind = "bump"

    def _check(self) -> None:
        self._check_grid()
        if self.sides not in ("both", "left"):
            raise ParameterError(f"Bump.sides = {self.sides!r} is not allowed; expected 'both' or 'left'")
        if self.plateau >= self.length:
            raise ParameterError(f"Bump.plateau = {self.plateau:g} m must be shorter than length = {self.length:g} m")

    def profile(self, distance: np.ndarray) -> np.ndarray:
        """Bump height at ``distance`` (m) past its start, m."""
        flank = (self.length - self.plateau) / 2
        d = np.asarray(distance, dtype=float)
        z = np.zeros_like(d)
        rise = (d >= 0) & (d < flank)
        top = (d >= flank) & (d <= flank + self.plateau)
        fall = (d > flank + self.plateau) & (d <= self.length)
        z[rise] = 0.5 - 0.5 * np.cos(np.pi * d[rise] / flank)
        z[top] = 1.0
        z[fall] = 0.5 + 0.5 * np.cos(np.pi * (d[fall] - flank - self.plateau) / flank)
        return self.height * z

    def inputs(self, wheelbase: float) -> ManoeuvreInput:
        """Input histories of this manoeuvre for a vehicle of ``wheelbase`` (m); see :class:`ManoeuvreInput`."""
        v = self.speed_kmh / 3.6
        t = _grid(self.duration, self.time_step)
        front = self.profile(v * (t - self.start))
        rear = self.profile(v * (t - self.start) - wheelbase)
        right = 1.0 if self.sides == "both" else 0.0
        road = np.column_stack([front, right * front, rear, right * rear])
        end = self.start + (wheelbase + self.length) / v
        if end > self.duration:
            raise ParameterError(
                f"Bump: the rear wheels leave the bump at {end:.3g} s, after duration = {self.duration:g} s"
            )
        return ManoeuvreInput(t, np.zeros_like(t), np.zeros_like(t), road, None, end)


MANOEUVRES: dict[str, type[Manoeuvre]] = {
    cls.kind: cls
    for cls in (Braking, SteadySteer, StepSteer, DoubleLaneChange, Bump)  # type: ignore[misc]
}


def manoeuvre_from_dict(spec: dict) -> Manoeuvre:
    """Build a manoeuvre from ``{"kind": ..., <parameters>}``; raises :class:`ParameterError` or ``TypeError``
    naming the unknown kind or parameter."""
    spec = dict(spec)
    kind = spec.pop("kind", None)
    if kind not in MANOEUVRES:
        raise ParameterError(f"manoeuvre kind {kind!r} is unknown; expected one of {sorted(MANOEUVRES)}")
    cls = MANOEUVRES[kind]
    allowed = set(cls.__dataclass_fields__)  # type: ignore[attr-defined]
    unknown = sorted(set(spec) - allowed)
    if unknown:
        raise ParameterError(f"{cls.__name__} has no parameter {unknown[0]!r}; allowed: {', '.join(sorted(allowed))}")
    return cls(**spec)
