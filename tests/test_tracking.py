import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString

from sarmission.trackcheck import crosstrack_m
from sarmission.tracking import G_MPS2, L1Settings, predict_track


def test_l1_distance_is_period_times_damping_times_speed_over_pi():
    s = L1Settings(period_s=17.0, damping=0.75)
    assert math.isclose(s.l1_m(22.0), 17.0 * 0.75 * 22.0 / math.pi)


@settings(max_examples=25, deadline=None)
@given(st.floats(0, 2 * math.pi), st.floats(-150.0, 150.0), st.floats(-0.8, 0.8))
def test_an_offset_aircraft_converges_onto_a_straight_leg(heading, offset_m, heading_error):
    u = np.array([math.cos(heading), math.sin(heading)])
    n = np.array([-u[1], u[0]])
    start = offset_m * n
    wps = np.array([start, 4000.0 * u])
    # the leg runs from the start; the line to track is the 0 .. 4000 m one
    line = np.array([[0.0, 0.0], 4000.0 * u])
    track = predict_track(
        wps, 22.0, L1Settings(period_s=15.0, roll_limit_deg=45.0), heading + heading_error
    )
    xt = crosstrack_m(line, track.xy)
    # ArduPlane's L1 closes on the line it flies: here the leg from the start
    leg = crosstrack_m(wps, track.xy)
    assert leg[-len(leg) // 4 : -1].max() < 1.0  # the last step is past the leg's end
    assert xt.max() < abs(offset_m) + 200.0


def test_right_of_a_northbound_leg_the_aircraft_turns_left():
    # a leg from (0, 0) north; the aircraft starts 100 m east of it, heading north
    wps = np.array([[0.0, 0.0], [0.0, 3000.0]])
    track = predict_track(wps, 22.0, L1Settings(), math.pi / 2)
    track_from_east = predict_track(
        np.array([[100.0, 0.0], [100.0, 0.5], [0.0, 3000.0]]), 22.0, L1Settings(), math.pi / 2
    )
    assert np.all(np.abs(track.xy[:, 0]) < 1e-9)  # on the leg it stays on it
    x = track_from_east.xy[:, 0]
    assert x[len(x) // 2] < 50.0 and x.max() <= 100.0 + 1e-6


@settings(max_examples=20, deadline=None)
@given(st.floats(8.0, 40.0), st.floats(15.0, 40.0))
def test_the_bank_never_exceeds_the_roll_limit(limit_deg, speed_mps):
    wps = np.array([[0.0, 0.0], [1000.0, 0.0], [1000.0, 300.0], [0.0, 300.0], [0.0, 600.0]])
    track = predict_track(wps, speed_mps, L1Settings(roll_limit_deg=limit_deg))
    assert track.bank_deg.max() <= limit_deg + 1e-9


def test_at_the_roll_limit_it_turns_at_the_calibrated_radius():
    # a reversal far tighter than the aircraft can fly: it banks to the limit
    s = L1Settings(period_s=10.0, roll_limit_deg=15.0, turn_efficiency=0.7)
    wps = np.array([[0.0, 0.0], [2000.0, 0.0], [0.0, 1.0]])
    track = predict_track(wps, 22.0, s, step_m=0.5)
    saturated = track.bank_deg > 14.99
    assert saturated.sum() > 100
    xy = track.xy
    d = np.diff(xy, axis=0)
    psi = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    rate = np.abs(np.diff(psi)) / 0.5  # rad per metre
    radius = 1.0 / np.median(rate[saturated[1:-1]])
    expected = 22.0**2 / (G_MPS2 * 0.7 * math.tan(math.radians(15.0)))
    assert math.isclose(radius, expected, rel_tol=0.02)


def test_a_waypoint_is_accepted_at_the_turn_distance_before_it():
    # a 45 degree corner: accepted min(WP_RADIUS, L1) * 45 / 90 before the corner
    s = L1Settings(period_s=15.0, wp_radius_m=50.0)
    wps = np.array([[0.0, 0.0], [2000.0, 0.0], [4000.0, 2000.0]])
    track = predict_track(wps, 22.0, s, step_m=0.5)
    at = track.xy[track.reached[0]]
    expected = min(50.0, s.l1_m(22.0)) * 45.0 / 90.0
    assert math.isclose(math.hypot(*(at - wps[1])), expected, abs_tol=1.0)
    # a straight continuation (0 degrees) is flown up to the waypoint
    straight = predict_track(np.array([[0.0, 0.0], [1000.0, 0.0], [2000.0, 0.0]]), 22.0, s)
    assert abs(straight.xy[straight.reached[0]][0] - 1000.0) <= 2.0 + 1e-9


@settings(max_examples=15, deadline=None)
@given(
    st.floats(15.0, 130.0),
    st.floats(6.0, 20.0),
    st.floats(10.0, 90.0),
    st.floats(0.3, 2.0),
    st.floats(10.0, 45.0),  # roll limits an airframe flies (SITL: 14.8)
)
@example(24.25, 9.25, 54.0, 1.0, 10.0)  # the turns cannot be flown: loops 919 m off
def test_laying_settled_stretches_along_the_leg_keeps_the_integrated_track(
    speed_mps, period_s, wp_radius_m, spacing_in_l1, roll_limit_deg
):
    # long lanes (where most steps are settled) joined by turns the aircraft
    # cannot fly exactly: the track laid along the legs stays on the integrated one
    s = L1Settings(period_s=period_s, wp_radius_m=wp_radius_m, roll_limit_deg=roll_limit_deg)
    l1 = s.l1_m(speed_mps)
    lane_m, gap_m = 40.0 * l1, spacing_in_l1 * l1
    wps = [[0.0, 0.0]]
    for i in range(4):
        x0, x1 = (0.0, lane_m) if i % 2 == 0 else (lane_m, 0.0)
        wps += [[x0, i * gap_m], [x1, i * gap_m]]
    wps = np.array(wps[1:])
    step = max(1.0, l1 / 20.0)
    full = predict_track(wps, speed_mps, s, step_m=step, skip_settled=False)
    fast = predict_track(wps, speed_mps, s, step_m=step)
    # the stated tolerance (docs/sitl.md): 1 m plus a step between the tracks, 0.1 m
    # on the cross-track maximum, 0.5 m on its p95 (a waypoint may be accepted a
    # step earlier or later). Where the turns cannot be flown at all the track
    # loops hundreds of metres off the plan, and that step's timing shifts the
    # whole loop: there the two agree to 1 % of the cross-track, far beyond any
    # tolerance the planner accepts either way.
    assert abs(len(fast.xy) - len(full.xy)) <= 0.01 * len(full.xy)
    xt_full, xt_fast = crosstrack_m(wps, full.xy), crosstrack_m(wps, fast.xy)
    loops = 0.01 * xt_full.max()
    assert LineString(fast.xy).hausdorff_distance(LineString(full.xy)) <= 1.0 + step + loops
    assert abs(xt_fast.max() - xt_full.max()) <= 0.1 + loops
    assert abs(np.percentile(xt_fast, 95) - np.percentile(xt_full, 95)) <= 0.5 + loops
    assert abs(fast.bank_deg.max() - full.bank_deg.max()) <= 0.5


def _mission_waypoints(firmware: str):
    """uav_sitl's lanes mission as the tracking search flies it: its positioned
    items in local metres and the speed of each leg."""
    from pathlib import Path

    import tomllib

    from sarmission.pipeline import plan_site
    from sarmission.scenario import localize, parse_scenario
    from sarmission.trackplan import mission_legs

    examples = Path(__file__).resolve().parent.parent / "examples"
    text = (examples / "uav_sitl.toml").read_text()
    if firmware == "px4":
        text = text.replace('firmware = "ardupilot"', 'firmware = "px4"')
    site = localize(parse_scenario(tomllib.loads(text), examples, default_name="t"))
    mission = plan_site(site, ["lanes"]).results[0].missions[0]
    xy, speeds = mission_legs(site, mission)
    return xy, np.maximum(speeds, 1.0)


@pytest.mark.parametrize("firmware", ["ardupilot", "px4"])
@pytest.mark.parametrize("skip_settled", [True, False])
def test_the_compiled_flight_is_the_plain_python_one_point_for_point(
    firmware, skip_settled, monkeypatch
):
    from sarmission import tracking, tracking_px4

    xy, speeds = _mission_waypoints(firmware)
    if firmware == "px4":
        predict = tracking_px4.predict_track
        settings_ = tracking_px4.NPFGSettings(10.0, switch_distance_multiplier=0.5)
    else:
        predict = tracking.predict_track
        settings_ = L1Settings(8.0, wp_radius_m=30.0, roll_limit_deg=14.8)
    plain = predict(xy, speeds, settings_, skip_settled=skip_settled, jit=False)
    fast = predict(xy, speeds, settings_, skip_settled=skip_settled)
    # buffers far too small: grown many times, in turns and in laid stretches
    monkeypatch.setattr(
        tracking_px4 if firmware == "px4" else tracking, "track_capacity", lambda *_: 16
    )
    grown = predict(xy, speeds, settings_, skip_settled=skip_settled)
    assert len(plain.xy) > 5_000 and len(plain.reached) == len(xy) - 1
    for other in (fast, grown):
        # the same arithmetic; the compiled maths library may round a bank a
        # unit in the last place differently (seen on PX4's: 4e-15 degrees)
        np.testing.assert_allclose(other.xy, plain.xy, rtol=0, atol=1e-9)
        np.testing.assert_allclose(other.bank_deg, plain.bank_deg, rtol=0, atol=1e-9)
        assert np.array_equal(other.settled, plain.settled)
        assert other.reached == plain.reached
    assert plain.settled.any() == skip_settled
