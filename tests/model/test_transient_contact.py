"""Unilateral tyre contact, settling windows and the manoeuvre definitions: a wheel hop against its closed
form (ballistic flight of a free unsprung mass), the energy balance through lift-off, agreement with the linear
solver where no wheel lifts, windows extended until the 5 % band holds, and the manoeuvres by their names."""

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid
from scipy.optimize import brentq

from model.constants import STANDARD_GRAVITY
from model.manoeuvres import Bump, DoubleLaneChange, SteadySteer, StepSteer
from model.paper import configuration
from model.system import LinearModel
from model.transient import evaluate_transient, simulate, simulate_linear, simulate_nonlinear
from model.vehicle import static_tyre_load


def _free_wheels(model: LinearModel) -> LinearModel:
    """The model with its wheels decoupled from the body: each a mass on its tyre (no damping)."""
    k, c = np.array(model.stiffness), np.array(model.damping)
    k[3:, :] = k[:, 3:] = 0.0
    c[3:, :] = c[:, 3:] = 0.0
    k[3:, 3:] = np.diag(model.road_input[3:].diagonal())
    return LinearModel(model.vehicle, model.mass, c, k, model.road_input, "acs")


@pytest.mark.slow
def test_a_lifted_wheel_flies_on_the_closed_form_parabola():
    model = _free_wheels(configuration("acs"))
    bump = Bump(height=0.05, speed_kmh=30.0, time_step=2e-4, duration=1.2)
    non = simulate_nonlinear(model, bump, rtol=1e-11, atol=1e-13)
    lin = simulate_linear(model, bump)
    v = model.vehicle
    k_t, f0, m_u = v.tyre_rate, static_tyre_load(v)[0], v.unsprung_mass_front
    front = [f for f in non.airborne if f[0] == 0]
    assert front, "the 5 cm bump at 30 km/h must launch the front-left wheel"
    _, lift, touch = front[0]
    t = non.time
    # until lift-off the contact solution is the linear one (exact), and lifts where its tyre load crosses zero
    before = t < lift
    np.testing.assert_allclose(non.displacement[before, 3], lin.displacement[before, 3], atol=1e-9)
    j = np.flatnonzero(lin.tyre_load[:, 0] <= 0)[0]
    y0, y1 = lin.tyre_load[j - 1, 0], lin.tyre_load[j, 0]
    crossing = t[j - 1] + (t[j] - t[j - 1]) * y0 / (y0 - y1)
    assert lift == pytest.approx(crossing, abs=2e-6)
    # in flight: z = z_a + v_a tau - F0 tau^2 / (2 m_u) (suspension preload F0 - m_u g plus gravity m_u g),
    # from the first sample in the air; at lift-off the wheel sits at road height plus the tyre's static deflection
    a = np.searchsorted(t, lift, side="right")
    z_a, v_a = non.displacement[a, 3], non.velocity[a, 3]

    def parabola(time):
        tau = time - t[a]
        return z_a + v_a * tau - f0 / (2 * m_u) * tau**2

    road = bump.inputs(v.wheelbase).road[:, 0]
    assert parabola(lift) == pytest.approx(np.interp(lift, t, road) + f0 / k_t, abs=1e-9)
    v_l = v_a + f0 / m_u * (t[a] - lift)
    flying = (t > lift) & (t < touch)
    np.testing.assert_allclose(non.displacement[flying, 3], parabola(t[flying]), atol=1e-9)
    gap = lambda time: parabola(time) - np.interp(time, t, road) - f0 / k_t  # noqa: E731
    grid = np.linspace(lift + 1e-4, lift + 2 * v_l * m_u / f0 + 0.05, 4000)
    first = np.flatnonzero(np.diff(np.sign(gap(grid))) < 0)[0]
    assert touch == pytest.approx(brentq(gap, grid[first], grid[first + 1], xtol=1e-12), abs=1e-6)
    # exact: an airborne tyre's load is set to 0, not computed
    assert np.all(non.tyre_load[flying, 0] == 0.0) and not non.contact[flying, 0].any()
    # the undamped free wheel keeps hopping to the end of the window: no capped flight time
    ev = evaluate_transient(non)
    assert np.isnan(touch_last := non.airborne[-1][2]) and touch_last != touch
    assert np.isnan(ev.metrics["airborne_time"]) and "still airborne" in ev.notes["airborne_time"]


@pytest.mark.slow
def test_energy_balances_through_lift_off():
    model = configuration("acs")
    bump = Bump(height=0.05, time_step=2e-4, duration=1.5)
    r = simulate_nonlinear(model, bump, rtol=1e-10, atol=1e-12)
    assert r.airborne, "the default bump lifts the ACS wheels"
    v = model.vehicle
    k_t, f0 = v.tyre_rate, static_tyre_load(v)
    _, gravity = __import__("model.transient", fromlist=["manoeuvre_loads"]).manoeuvre_loads(v, r.inputs)
    k_base = np.array(model.stiffness + gravity)
    k_base[3:, 3:] -= np.diag(model.road_input[3:].diagonal())
    x, vel, load = r.displacement, r.velocity, r.tyre_load
    spring = np.maximum(f0 + k_t * (r.inputs.road - x[:, 3:]), 0.0)  # the tyre spring's share of the load

    # E = kinetic + suspension/gravity + tyre spring (F_s^2 / 2 k_t) + preload F0 z_u;
    # dE/dt = sum F z_g' - v^T C v - sum (F - F_s) (z_g' - z_u')  (the last: the tyre damper's loss)
    def energy(i):
        return (
            0.5 * vel[i] @ model.mass @ vel[i]
            + 0.5 * x[i] @ k_base @ x[i]
            + np.sum(spring[i] ** 2) / (2 * k_t)
            + f0 @ x[i, 3:]
        )

    h = bump.time_step
    road_rate = np.diff(r.inputs.road, axis=0) / h
    road_work = np.sum(0.5 * (load[1:] + load[:-1]) * road_rate) * h
    dissipation = np.trapezoid(np.einsum("ij,jk,ik->i", vel, model.damping, vel), r.time)
    change = energy(-1) - energy(0)
    assert change == pytest.approx(road_work - dissipation, abs=1e-4 * dissipation)
    metrics = evaluate_transient(r).metrics
    assert metrics["airborne_time"] == pytest.approx(max(touch - lift for _, lift, touch in r.airborne))
    assert metrics["touchdown_load_peak"] > f0.max() and metrics["tyre_load_min"] == 0.0  # exact: clipped at 0
    # the bilateral tyre (the linear model's) gives another history: the balance above is not vacuous
    assert np.max(np.abs(simulate_nonlinear(model, bump, unilateral=False).displacement - x)) > 1e-3


@pytest.mark.slow
@pytest.mark.parametrize(("tyre_damping", "rtol"), [(0.0, 1e-5), (800.0, 5e-4)])
def test_energy_balances_through_lift_off_with_a_damped_tyre(tyre_damping, rtol):
    # a step steer on a flat road lifts the inner wheels of the ACS for about 0.5 s: the loads' work goes into
    # the suspension's and the tyres' dampers and the stored energy; the tyre damper acts only when compressed
    model = configuration("acs")
    steer = StepSteer(lateral_acceleration=4.0, duration=3.0, time_step=5e-4)
    r = simulate_nonlinear(model, steer, rtol=1e-10, atol=1e-12, tyre_damping=tyre_damping)
    assert r.airborne
    v = model.vehicle
    k_t, f0 = v.tyre_rate, static_tyre_load(v)
    u, gravity = __import__("model.transient", fromlist=["manoeuvre_loads"]).manoeuvre_loads(v, r.inputs)
    k_base = np.array(model.stiffness + gravity)
    k_base[3:, 3:] -= np.diag(model.road_input[3:].diagonal())
    x, vel, load = r.displacement, r.velocity, r.tyre_load
    spring = np.maximum(f0 + k_t * (r.inputs.road - x[:, 3:]), 0.0)
    stored = (
        0.5 * np.einsum("ij,jk,ik->i", vel, model.mass, vel)
        + 0.5 * np.einsum("ij,jk,ik->i", x, k_base, x)
        + np.sum(spring**2, axis=1) / (2 * k_t)
        + x[:, 3:] @ f0
    )
    work = np.trapezoid(np.sum(vel * u, axis=1), r.time)
    dissipation = np.trapezoid(np.einsum("ij,jk,ik->i", vel, model.damping, vel), r.time)
    tyre_loss = np.trapezoid(np.sum((load - spring) * -vel[:, 3:], axis=1), r.time)  # road flat: z_g' = 0
    assert (tyre_loss > 0.01 * dissipation) == (tyre_damping > 0) and tyre_loss >= 0.0
    assert stored[-1] - stored[0] == pytest.approx(work - dissipation - tyre_loss, abs=rtol * dissipation)


@pytest.mark.parametrize("name", ["acs", "apr_ihps_optimized"])
def test_nonlinear_equals_linear_where_no_wheel_lifts(name):
    model = configuration(name)
    bump = Bump(height=0.01, duration=2.5)
    non = simulate_nonlinear(model, bump)
    lin = simulate_linear(model, bump)
    assert not non.wheel_lift and not lin.wheel_lift and non.airborne == ()
    scale = np.abs(lin.displacement).max()
    rtol = 1e-6 if name == "acs" else 2e-2  # the gas law is nonlinear at 1 cm already
    np.testing.assert_allclose(non.displacement, lin.displacement, atol=rtol * scale)
    assert evaluate_transient(non).metrics["airborne_time"] == 0.0  # exact: no flight, no time


def test_linear_solver_says_its_results_after_lift_are_invalid():
    model = configuration("acs")
    r = simulate_linear(model, Bump())
    ev = evaluate_transient(r)
    assert r.wheel_lift and r.valid_until == r.lift_time == ev.metrics["lift_time"]
    assert 0.5 < r.lift_time < 0.6  # on the front axle's bump
    assert np.isnan(ev.metrics["airborne_time"]) and "linear solver" in ev.notes["airborne_time"]
    calm = evaluate_transient(simulate_linear(model, Bump(height=0.005)))
    assert np.isnan(calm.metrics["lift_time"]) and calm.metrics["airborne_time"] == 0.0  # exact: no flight, no time


def test_an_unsettled_window_is_extended_until_the_band_holds():
    model = configuration("acs")
    short = simulate(model, StepSteer(), settle=False)
    ev = evaluate_transient(short)
    assert np.isnan(ev.metrics["roll_settling"]) and "5% band" in ev.notes["roll_settling"]
    extended = evaluate_transient(simulate(model, StepSteer())).metrics
    reference = evaluate_transient(simulate(model, StepSteer(duration=30.0), settle=False)).metrics
    assert extended["roll_settling"] == pytest.approx(reference["roll_settling"], abs=2.1e-3)
    assert extended["roll_settling"] > 5.0  # beyond the default window (about 6.4 s)
    assert extended["roll_steady"] == pytest.approx(reference["roll_steady"], rel=1e-12)
    assert extended["roll_overshoot"] == pytest.approx(reference["roll_overshoot"], rel=1e-12)


def test_bump_shapes_follow_their_names():
    length = 0.5
    d = np.array([0.0, length / 4, length / 2, 3 * length / 4, length])
    np.testing.assert_allclose(Bump(shape="haversine").profile(d) / 0.05, [0, 0.5, 1, 0.5, 0], atol=1e-15)
    np.testing.assert_allclose(Bump(shape="half_sine").profile(d) / 0.05, [0, 0.5**0.5, 1, 0.5**0.5, 0], atol=1e-15)
    plateau = Bump(shape="plateau", plateau=0.3, time_step=5e-4).profile(np.array([0.05, 0.1, 0.25, 0.4, 0.45]))
    np.testing.assert_allclose(plateau / 0.05, [0.5, 1, 1, 1, 0.5], atol=1e-12)
    model = configuration("apr_ihps_optimized")
    haversine = evaluate_transient(simulate_linear(model, Bump(height=0.01))).metrics["pitch_peak"]
    half_sine = evaluate_transient(simulate_linear(model, Bump(height=0.01, shape="half_sine"))).metrics["pitch_peak"]
    assert half_sine > 1.1 * haversine  # the larger area of sin over (1 - cos) / 2


def _path(manoeuvre):
    inputs = manoeuvre.inputs(3.1)
    velocity = cumulative_trapezoid(inputs.lateral, inputs.time, initial=0.0)
    return inputs, cumulative_trapezoid(velocity, inputs.time, initial=0.0)


def test_lane_change_keeps_the_course_geometry_or_reports_its_offset():
    course = DoubleLaneChange()
    inputs, y = _path(course)
    side = np.searchsorted(inputs.time, (15.0 + 30.0 + 12.5) / course.speed)
    assert y[side] == pytest.approx(3.5, rel=1e-4) and abs(y[-1]) < 1e-3 * 3.5
    assert np.abs(inputs.lateral).max() == pytest.approx(6.0, rel=1e-4)
    assert course.speed == pytest.approx(np.sqrt(6.0 * 25.0**2 / (2 * np.pi * 3.5)))
    scaled = DoubleLaneChange(variant="scaled", speed_kmh=80.0, peak_lateral_acceleration=6.0)
    inputs, y = _path(scaled)
    side = np.searchsorted(inputs.time, (15.0 + 30.0 + 12.5) / (80 / 3.6))
    assert y[side] == pytest.approx(scaled.path_offset, rel=1e-4)
    assert scaled.path_offset == pytest.approx(1.21, abs=0.01)  # not the course's 3.5 m
    at_speed = DoubleLaneChange(speed_kmh=40.0, peak_lateral_acceleration=0.0)
    assert np.abs(at_speed.inputs(3.1).lateral).max() == pytest.approx(
        (40 / 3.6) ** 2 * 3.5 * 2 * np.pi / 25.0**2, rel=1e-4
    )


def test_patient_feels_the_tilt_of_the_floor():
    model = configuration("acs")
    r = simulate_linear(model, SteadySteer(lateral_acceleration=3.0, duration=30.0))
    phi = r.displacement[-1, 2]
    assert r.patient["lateral"][-1] == pytest.approx(3.0 + STANDARD_GRAVITY * phi, rel=1e-6)


def test_a_bottomed_out_accumulator_is_named():
    from model.errors import AccumulatorBottomedOut

    model = configuration("apr_ihps_optimized")
    with pytest.raises(AccumulatorBottomedOut, match="bottomed out"):
        simulate_nonlinear(model, StepSteer(lateral_acceleration=6.0, duration=2.0))


def test_a_flight_shorter_than_a_step_is_not_lost():
    # a design whose rear wheels come off the bump on the edge of lift-off: on some floating-point paths they
    # leave the road for about 0.24 ms (a flight that one integration step could span), on others not at all.
    # A missed touchdown once let such wheels sink through the road (found with an isothermal ride gas law, kept
    # here to keep that flight). Asserted is what holds on either side of the edge: the front wheels' flight,
    # every flight closed and consistent with the sampled states, any rear flight short, the same flights
    # whatever the window.
    from model.system import interconnected_model

    base = configuration("apr_ihps_original")
    p = base.prihps
    prihps = p.replace(
        accumulator=p.accumulator.replace(ride_index=1.0).with_capacity(3.728e-10),
        accumulator_valve=2.795e7,
        head_valve=7.915e7,
        rod_valve=6.856e8,
    )
    model = interconnected_model(base.vehicle, prihps)
    short, long = (simulate_nonlinear(model, Bump(duration=d)) for d in (4.0, 7.068))
    # the windows' flights agree to well below a sample step (1e-6 s: the event location's tolerance)
    assert len(short.airborne) == len(long.airborne)
    for a, b in zip(short.airborne, long.airborne, strict=True):
        assert a[0] == b[0] and a[1:] == pytest.approx(b[1:], abs=1e-6)
    wheels = {f[0] for f in long.airborne}
    assert {0, 1} <= wheels  # the front wheels lift with a margin (a 15 ms flight)
    for wheel, lift, touchdown in long.airborne:
        assert np.isfinite(touchdown) and touchdown > lift  # every flight closed: no touchdown lost
        if wheel >= 2:
            assert touchdown - lift < 1e-3  # the rear wheels only graze the edge
    # no wheel below the road: every sample at which a tyre is clear lies inside a recorded flight of that wheel
    for wheel in range(4):
        clear = long.time[~long.contact[:, wheel]]
        inside = np.zeros(clear.size, dtype=bool)
        for w, lift, touchdown in long.airborne:
            if w == wheel:
                inside |= (clear >= lift - 1e-9) & (clear <= touchdown + 1e-9)
        assert inside.all(), f"wheel {wheel} clear of the road outside a recorded flight at {clear[~inside]}"
    n = short.time.size
    np.testing.assert_allclose(long.displacement[:n], short.displacement, atol=1e-7)
    assert long.tyre_load.max() < 5 * static_tyre_load(model.vehicle).max()


def test_negative_tyre_damping_is_rejected():
    with pytest.raises(ValueError, match=r"tyre_damping = -1\.0 N s/m is not allowed"):
        simulate_nonlinear(configuration("acs"), Bump(), tyre_damping=-1.0)
