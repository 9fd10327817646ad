"""Invalid parameters are rejected on construction with a message naming the field, value and allowed range."""

import math

import pytest

from model import PRIHPS, Accumulator, ComfortPoint, Cylinder, FrequencyGrid, ParameterError, Pipe, RoadInput, Vehicle
from model.parameters import describe


@pytest.mark.parametrize(
    ("build", "fragments"),
    [
        (lambda: Vehicle(sprung_mass=-1.0), ["Vehicle.sprung_mass = -1 kg", "(0, inf)"]),
        (lambda: Vehicle(tyre_rate=math.nan), ["Vehicle.tyre_rate = nan N/m"]),
        (lambda: Vehicle(damping_front=-5.0), ["Vehicle.damping_front", "[0, inf)"]),
        (lambda: Vehicle(roll_arm=2.0, cg_height=1.0), ["roll_arm = 2 m", "cg_height"]),
        (lambda: Vehicle(sprung_mass="heavy"), ["must be a real number in kg", "'heavy'"]),
        (lambda: Cylinder(bore=0.05, rod_diameter=0.06), ["rod_diameter = 0.06 m", "smaller than bore"]),
        (lambda: Cylinder(motion_ratio=0.0), ["motion_ratio = 0"]),
        (lambda: Cylinder(t_chamber="top"), ["t_chamber = 'top'", "'head' or 'annulus'"]),
        (lambda: Accumulator(mean_pressure=0.4e6), ["mean_pressure = 400000 Pa", "precharge_pressure"]),
        (lambda: Accumulator(ride_index=2.0), ["ride_index = 2", "[1, 1.67]"]),
        (lambda: Accumulator(handling_index=0.9), ["handling_index = 0.9", "[1, 1.67]"]),
        (lambda: Pipe(segments=0), ["Pipe.segments = 0", "[1, 1000]"]),
        (lambda: Pipe(length=-1.0), ["Pipe.length = -1 m"]),
        (lambda: PRIHPS(head_valve=-1.0), ["PRIHPS.head_valve = -1 kg/(s m^4)"]),
        (lambda: PRIHPS(front="cylinder"), ["PRIHPS.front must be a Cylinder"]),
        (lambda: RoadInput(coherence="partial"), ["RoadInput.coherence = 'partial'", "isotropic"]),
        (lambda: RoadInput.iso_class("Z"), ["road class 'Z'", "'A'"]),
        (lambda: RoadInput(speed=0.0), ["RoadInput.speed = 0 m/s"]),
        (lambda: FrequencyGrid(f_min=10.0, f_max=5.0), ["f_max = 5 Hz", "f_min = 10 Hz"]),
        (lambda: FrequencyGrid(n_points=3), ["n_points = 3"]),
        (lambda: ComfortPoint(kind="seat"), ["ComfortPoint.kind = 'seat'"]),
    ],
)
def test_invalid_parameters_are_rejected(build, fragments):
    with pytest.raises(ParameterError) as info:
        build()
    for fragment in fragments:
        assert fragment in str(info.value)


def test_parameter_errors_are_value_errors():
    assert issubclass(ParameterError, ValueError)


def test_every_vehicle_parameter_is_documented_with_a_unit():
    rows = describe(Vehicle())
    assert len(rows) == 18
    for name, value, unit, description in rows:
        assert unit and description, name
        assert math.isfinite(value)


def test_appendix2_defaults():
    v = Vehicle()
    assert (v.sprung_mass, v.pitch_inertia, v.roll_inertia) == (3.5e3, 6.5e3, 1.9e3)
    assert (v.cg_to_front_axle, v.cg_to_rear_axle, v.half_track_front, v.half_track_rear) == (1.78, 1.32, 0.64, 0.64)
    assert v.arb_rate_front + v.arb_rate_rear == pytest.approx(4578.0 / 0.0436)


def test_replace_validates_again():
    with pytest.raises(ParameterError):
        Vehicle().replace(sprung_mass=0.0)
