"""Transient manoeuvres: input histories with named, validated parameters.

Each manoeuvre gives, on a fixed time grid, the body's longitudinal deceleration ``a_x(t)`` (m/s^2, positive
when braking), its lateral acceleration ``a_y(t)`` (m/s^2, positive in a left turn) and the road height under
each wheel ``z_g(t)`` (m, (fl, fr, rl, rr)). How they load the body is :func:`model.transient.manoeuvre_loads`.

``Braking``
                  a ramp to a peak deceleration, a hold, a ramp back to zero (an emergency stop at 0.7 g by
                  default).
``SteadySteer``
                  a ramp to a constant lateral acceleration (slow enough to be quasi-static).
``StepSteer``
                  a fast rise to a constant lateral acceleration (ISO 7401-style step input).
``DoubleLaneChange``
                  the lateral acceleration of a path on the ISO 3888-1 course (lane offset 3.5 m; a 30 m
                  transition, 25 m in the side lane, a 25 m transition back); each transition is a cycloid
                  ``y = Y (s - sin(2 pi s) / 2 pi)``, whose curvature (hence ``a_y = V^2 y''``) is continuous and
                  zero at both ends. ``variant = "course"`` (default) keeps the course's geometry and drives it at
                  the speed whose peak lateral acceleration is ``peak_lateral_acceleration`` (6 m/s^2: about
                  47 km/h; at the standard's 80 km/h the course asks 17 m/s^2, more grip than a van has), or at a
                  given ``speed_kmh``. ``variant = "scaled"`` keeps the timing of ``speed_kmh`` and scales the
                  history to the peak: the path then reaches only :attr:`DoubleLaneChange.path_offset`, not the
                  course's offset.
``Bump``
                  a discrete obstacle under both wheels of an axle (or one side), the rear wheels after the
                  wheelbase delay ``(a + b) / V``; ``shape`` is ``"haversine"`` (``(1 - cos) / 2``, the default),
                  ``"half_sine"`` (``sin``, a slope step at both ends) or ``"plateau"`` (a flat top with haversine
                  flanks).

Time steps are checked: every ``time_step`` keeps the ISO 2631-1 band below half the Nyquist frequency
(:data:`model.iso2631.MAX_TIME_STEP`, 3.125 ms), and resolves the manoeuvre's shortest input event (a bump
crossing or flank, a ramp, a rise, a lane-change transition) with at least :data:`MIN_SAMPLES_PER_EVENT`
samples.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .iso2631 import MAX_TIME_STEP
from .parameters import ParameterError, ParameterSet, quantity

__all__ = [
    "BUMP_SHAPES",
    "DLC_VARIANTS",
    "MANOEUVRES",
    "MIN_SAMPLES_PER_EVENT",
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


MIN_SAMPLES_PER_EVENT = 20
"""Fewest samples a manoeuvre's shortest input event (bump crossing or flank, ramp, rise, transition) may span."""

BUMP_SHAPES = ("haversine", "half_sine", "plateau")
DLC_VARIANTS = ("course", "scaled")


def _time_step(default: float) -> Any:
    return quantity(
        default,
        "s",
        f"output and integration step; at most {MAX_TIME_STEP:g} s keeps the ISO 2631-1 band (80 Hz) below half "
        f"the Nyquist frequency, and at least {MIN_SAMPLES_PER_EVENT} samples must span the shortest input event",
        high=MAX_TIME_STEP,
    )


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

    def _events(self) -> tuple[tuple[str, float], ...]:
        """``(what, seconds)`` of the input events the time step must resolve (none by default)."""
        return ()

    def _check_grid(self) -> None:
        duration, step = getattr(self, "duration"), getattr(self, "time_step")  # noqa: B009
        if duration / step > 200000:
            raise ParameterError(
                f"{type(self).__name__}: duration / time_step = {duration / step:.0f} steps is too many "
                "(at most 200000)"
            )
        for what, seconds in self._events():
            if 0.0 < seconds < MIN_SAMPLES_PER_EVENT * step * (1 - 1e-9):
                raise ParameterError(
                    f"{type(self).__name__}.time_step = {step:g} s does not resolve the {what} ({seconds:.4g} s): "
                    f"at least {MIN_SAMPLES_PER_EVENT} samples are needed (time_step <= "
                    f"{seconds / MIN_SAMPLES_PER_EVENT:.3g} s)"
                )

    def extended(self, extra: float) -> Manoeuvre | None:
        """A copy simulating ``extra`` (s) longer after the input has stopped changing, or None if the windows
        its metrics use cannot be lengthened (or the longer copy is not allowed)."""
        field = self._window_field()
        if field is None:
            return None
        try:
            return self.replace(**{field: getattr(self, field) + extra})  # type: ignore[return-value]
        except ParameterError:
            return None

    def _window_field(self) -> str | None:
        return "duration"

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
    time_step: float = _time_step(2e-3)
    kind = "braking"

    def _events(self) -> tuple[tuple[str, float], ...]:
        return (("brake ramp (ramp_time)", self.ramp_time),)

    def _window_field(self) -> str | None:
        return None  # the steady window is the hold, fixed by the manoeuvre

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
    time_step: float = _time_step(2e-3)
    kind = "steady_steer"

    def _events(self) -> tuple[tuple[str, float], ...]:
        return (("steer ramp (ramp_time)", self.ramp_time),)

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
    time_step: float = _time_step(2e-3)
    kind = "step_steer"

    def _events(self) -> tuple[tuple[str, float], ...]:
        return (("steer rise (rise_time)", self.rise_time),)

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
    """Lateral acceleration of a double lane change on the ISO 3888-1 course (module docstring)."""

    speed_kmh: float = quantity(
        0.0,
        "km/h",
        "driving speed; 0 (course variant): the speed at which the course's peak lateral acceleration is "
        "peak_lateral_acceleration",
        low_inclusive=True,
        high=200.0,
    )
    lane_offset: float = quantity(3.5, "m", "lateral offset of the side lane", high=10.0)
    entry_length: float = quantity(15.0, "m", "straight before the first transition", low_inclusive=True, high=200.0)
    transition_out: float = quantity(30.0, "m", "length of the first transition", high=200.0)
    side_lane_length: float = quantity(25.0, "m", "length driven in the side lane", low_inclusive=True, high=200.0)
    transition_back: float = quantity(25.0, "m", "length of the transition back", high=200.0)
    peak_lateral_acceleration: float = quantity(
        6.0,
        "m/s^2",
        "peak lateral acceleration: sets the speed (course variant) or scales the history (scaled variant); "
        "0 with a given speed_kmh: as the course gives it",
        low_inclusive=True,
        high=15.0,
    )
    settle_time: float = quantity(3.0, "s", "simulated time after the path", high=600.0)
    time_step: float = _time_step(2e-3)
    variant: str = "course"
    kind = "double_lane_change"

    def _check(self) -> None:
        if self.variant not in DLC_VARIANTS:
            raise ParameterError(
                f"DoubleLaneChange.variant = {self.variant!r} is not allowed; expected one of {DLC_VARIANTS}"
            )
        given_speed, given_peak = self.speed_kmh > 0, self.peak_lateral_acceleration > 0
        if self.variant == "course" and given_speed == given_peak:
            raise ParameterError(
                f"DoubleLaneChange (course variant): set exactly one of speed_kmh (= {self.speed_kmh:g} km/h) and "
                f"peak_lateral_acceleration (= {self.peak_lateral_acceleration:g} m/s^2); the other follows from "
                "the course's geometry (or use variant = 'scaled')"
            )
        if self.variant == "scaled" and not (given_speed and given_peak):
            raise ParameterError(
                "DoubleLaneChange (scaled variant) needs both speed_kmh > 0 and peak_lateral_acceleration > 0; got "
                f"{self.speed_kmh:g} km/h and {self.peak_lateral_acceleration:g} m/s^2"
            )
        self._check_grid()

    def _transitions(self) -> tuple[tuple[float, float, float], ...]:
        back = self.entry_length + self.transition_out + self.side_lane_length
        return ((self.entry_length, self.transition_out, 1.0), (back, self.transition_back, -1.0))

    def _course_peak(self, speed: float) -> float:
        """Peak lateral acceleration of the course's path driven at ``speed`` (m/s), m/s^2."""
        shortest = min(self.transition_out, self.transition_back)
        return speed**2 * self.lane_offset * 2 * np.pi / shortest**2

    @property
    def speed(self) -> float:
        """Driving speed, m/s (derived from the peak lateral acceleration in the course variant without a
        speed)."""
        if self.speed_kmh > 0:
            return self.speed_kmh / 3.6
        return float(np.sqrt(self.peak_lateral_acceleration / self._course_peak(1.0)))

    @property
    def path_offset(self) -> float:
        """Lateral offset the driven path reaches, m: the course's ``lane_offset``, or less in the scaled
        variant (the scale factor times ``lane_offset``)."""
        if self.variant == "course":
            return self.lane_offset
        return self.lane_offset * self.peak_lateral_acceleration / self._course_peak(self.speed)

    @property
    def duration(self) -> float:
        """Simulated time: the course at :attr:`speed` plus ``settle_time``, s."""
        length = self.entry_length + self.transition_out + self.side_lane_length + self.transition_back
        return length / self.speed + self.settle_time

    def _events(self) -> tuple[tuple[str, float], ...]:
        return (("shorter lane-change transition", min(self.transition_out, self.transition_back) / self.speed),)

    def _window_field(self) -> str | None:
        return "settle_time"

    def inputs(self, wheelbase: float) -> ManoeuvreInput:
        """Input histories of this manoeuvre for a vehicle of ``wheelbase`` (m); see :class:`ManoeuvreInput`."""
        v = self.speed
        t = _grid(self.duration, self.time_step)
        x = v * t
        offset = self.path_offset
        a_y = np.zeros_like(t)
        for start, length, sign in self._transitions():
            s = (x - start) / length
            inside = (s >= 0) & (s <= 1)
            # cycloid y = sign Y (s - sin(2 pi s) / (2 pi)): continuous curvature, y'' = sign Y 2 pi sin(2 pi s) / L^2
            a_y[inside] += sign * v**2 * offset * 2 * np.pi / length**2 * np.sin(2 * np.pi * s[inside])
        end = (self.entry_length + self.transition_out + self.side_lane_length + self.transition_back) / v
        return ManoeuvreInput(t, np.zeros_like(t), a_y, np.zeros((t.size, 4)), None, end)


@dataclass(frozen=True)
class Bump(Manoeuvre):
    """A discrete bump crossed at constant speed (module docstring for the shapes)."""

    height: float = quantity(0.05, "m", "bump height", low=-0.5, low_inclusive=True, high=0.5)
    length: float = quantity(0.5, "m", "bump length along the road (flanks included)", high=20.0)
    plateau: float = quantity(0.0, "m", "flat top length (shape 'plateau' only)", low_inclusive=True, high=20.0)
    speed_kmh: float = quantity(30.0, "km/h", "crossing speed", high=200.0)
    start: float = quantity(0.5, "s", "time the front wheels reach the bump", low_inclusive=True, high=60.0)
    duration: float = quantity(4.0, "s", "simulated time", high=600.0)
    time_step: float = _time_step(1e-3)
    sides: str = "both"
    shape: str = "haversine"
    kind = "bump"

    def _check(self) -> None:
        if self.sides not in ("both", "left"):
            raise ParameterError(f"Bump.sides = {self.sides!r} is not allowed; expected 'both' or 'left'")
        if self.shape not in BUMP_SHAPES:
            raise ParameterError(f"Bump.shape = {self.shape!r} is not allowed; expected one of {BUMP_SHAPES}")
        if self.shape == "plateau" and not 0.0 < self.plateau < self.length:
            raise ParameterError(
                f"Bump.plateau = {self.plateau:g} m must be positive and shorter than length = {self.length:g} m "
                "for shape 'plateau'"
            )
        if self.shape != "plateau" and self.plateau != 0.0:
            raise ParameterError(f"Bump.plateau = {self.plateau:g} m needs shape = 'plateau' (shape is {self.shape!r})")
        self._check_grid()

    def _events(self) -> tuple[tuple[str, float], ...]:
        v = self.speed_kmh / 3.6
        if self.shape == "plateau":
            return (("bump flank", (self.length - self.plateau) / 2 / v),)
        return (("bump crossing", self.length / v),)

    def profile(self, distance: np.ndarray) -> np.ndarray:
        """Bump height at ``distance`` (m) past its start, m."""
        d = np.asarray(distance, dtype=float)
        z = np.zeros_like(d)
        if self.shape == "half_sine":
            on = (d >= 0) & (d <= self.length)
            z[on] = np.sin(np.pi * d[on] / self.length)
            return self.height * z
        flank = (self.length - self.plateau) / 2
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
