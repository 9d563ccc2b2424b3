"""The PX4 NPFG track model (sarmission.tracking_px4) against first principles:
convergence onto a line, the bank a steady circle needs, the waypoint switch
at NPFG's switch distance, the roll limit. Derived from PX4's source; no PX4
flight checks it (docs/sitl.md)."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from sarmission.trackcheck import crosstrack_m
from sarmission.tracking import G_MPS2
from sarmission.tracking_px4 import NPFGSettings, predict_track

V = 22.0


def _apart_m(a: np.ndarray, b: np.ndarray) -> float:
    """The farthest either track strays from the other (the Hausdorff distance
    at every fifth track point), metres."""
    return max(crosstrack_m(b, a[::5]).max(), crosstrack_m(a, b[::5]).max())


def test_switch_distance_is_the_multiplier_times_speed_times_period_times_damping():
    s = NPFGSettings(period_s=10.0, damping=0.7, switch_distance_multiplier=0.32)
    assert math.isclose(s.track_error_bound_m(V), V * 10.0 * 0.7)
    assert math.isclose(s.switch_distance_m(V), 0.32 * V * 10.0 * 0.7)
    # the mission's param2 is 0: the switch distance, whatever NAV_ACC_RAD says
    assert s.acceptance_m(V) == s.switch_distance_m(V)
    assert NPFGSettings(nav_acc_rad_m=150.0).acceptance_m(V) == s.acceptance_m(V)
    # a waypoint's own radius counts when it is the larger
    assert NPFGSettings(item_acceptance_m=120.0).acceptance_m(V) == 120.0
    # NPFG caps the switch distance at the 500 m the position controller passes
    assert NPFGSettings(period_s=100.0, switch_distance_multiplier=1.0).switch_distance_m(V) == 500


def test_the_period_is_bounded_below_by_the_roll_time_constant():
    s = NPFGSettings(period_s=1.0, damping=0.7, roll_time_const_s=0.5, period_safety_factor=1.5)
    assert math.isclose(s.adapted_period_s(), math.pi * 0.5 / 0.7 * 1.5)
    assert NPFGSettings(period_s=1.0, period_lower_bound=False).adapted_period_s() == 1.0
    assert NPFGSettings(period_s=10.0).adapted_period_s() == 10.0


def _offset_leg(offset_m: float, heading_rad: float, s: NPFGSettings, start_heading_rad=None):
    """A take-off point ``offset_m`` left of an 8 km leg along ``heading_rad``,
    the first waypoint accepted at once (its radius covers the start); the
    aircraft starts parallel to the leg unless ``start_heading_rad``."""
    u = np.array([math.cos(heading_rad), math.sin(heading_rad)])
    n = np.array([-u[1], u[0]])
    wps = np.array([offset_m * n, [0.0, 0.0], 8000.0 * u])
    start = heading_rad if start_heading_rad is None else start_heading_rad
    track = predict_track(wps, V, s, start_heading_rad=start)
    return track, track.xy @ n, wps  # the signed distance left of the leg


@settings(max_examples=20, deadline=None)
@given(st.floats(0, 2 * math.pi), st.floats(5.0, 1000.0), st.sampled_from([-1.0, 1.0]))
def test_an_offset_aircraft_converges_onto_the_line_without_overshooting(heading, offset, side):
    offset *= side
    s = NPFGSettings(item_acceptance_m=abs(offset) + 50.0)  # FW_R_LIM 50: not saturated long
    track, left, wps = _offset_leg(offset, heading, s)
    # settles onto the line ...
    assert np.abs(left[-len(left) // 4 :]).max() < 0.1
    # ... and crosses it by no more than the damping allows: a second-order
    # response at NPFG_DAMPING 0.7 overshoots exp(-pi z / sqrt(1 - z^2)) = 4.6 %
    # of the error it closes (half a metre for the roll lag)
    z = s.damping
    overshoot = math.exp(-math.pi * z / math.sqrt(1 - z * z))
    beyond = (-np.sign(offset) * left).max()
    assert beyond <= overshoot * abs(offset) + 0.5
    assert len(track.reached) == len(wps) - 1


def test_far_from_the_line_the_aircraft_heads_straight_at_it():
    # beyond the track error bound the look-ahead angle is 0: the bearing is the
    # normal to the line, so the aircraft first turns to cross it at 90 degrees
    s = NPFGSettings(item_acceptance_m=2000.0)
    bound = s.track_error_bound_m(V)
    track, left, _ = _offset_leg(1500.0, 0.0, s, start_heading_rad=-math.pi / 2)
    far = left > bound + 50.0
    xy = track.xy[far]
    headings = np.arctan2(np.diff(xy[:, 1]), np.diff(xy[:, 0]))
    assert np.abs(headings + math.pi / 2).max() < 0.01


def _circle(radius_m: float, laps: float = 2.0, step_deg: float = 5.0) -> np.ndarray:
    th = np.radians(np.arange(0.0, 360.0 * laps + step_deg, step_deg))
    return np.column_stack([radius_m * np.sin(th), radius_m - radius_m * np.cos(th)])


def test_a_circle_within_the_roll_limit_is_held_at_its_coordinated_bank():
    for radius_m, limit_deg in ((300.0, 50.0), (600.0, 35.0), (190.0, 14.8)):
        need = math.degrees(math.atan(V * V / (G_MPS2 * radius_m)))
        assert need < limit_deg
        wps = _circle(radius_m)
        track = predict_track(wps, V, NPFGSettings(roll_limit_deg=limit_deg))
        second_lap = slice(len(track.xy) // 2, -5)
        assert abs(np.median(track.bank_deg[second_lap]) - need) < 0.3, radius_m
        assert crosstrack_m(wps, track.xy[second_lap]).max() < 2.0, radius_m
        assert len(track.reached) == len(wps) - 1


def test_a_circle_tighter_than_the_roll_limit_allows_is_left_at_the_limit():
    radius_m, limit_deg = 150.0, 14.8  # needs 18.2 degrees at 22 m/s
    wps = _circle(radius_m)
    track = predict_track(wps, V, NPFGSettings(roll_limit_deg=limit_deg))
    assert track.bank_deg.max() <= limit_deg + 1e-9
    assert np.isclose(track.bank_deg, limit_deg).sum() > len(track.xy) // 4
    # the turn at the limit is wider than the circle: the track leaves it
    turn_r = V * V / (G_MPS2 * math.tan(math.radians(limit_deg)))
    assert crosstrack_m(wps, track.xy).max() > 0.5 * (turn_r - radius_m)
    # waypoints it cannot reach are given up: the prediction ends
    assert len(track.reached) == len(wps) - 1


def test_a_waypoint_is_switched_at_the_switch_distance():
    for period_s in (5.0, 10.0, 16.0):
        s = NPFGSettings(period_s=period_s)
        wps = np.array([[-3000.0, 0.0], [0.0, 0.0], [0.0, 3000.0], [3000.0, 3000.0]])
        track = predict_track(wps, V, s, skip_settled=False)
        accept = s.switch_distance_m(V)
        for k, i in enumerate(track.reached[:2]):
            corner = wps[k + 1]
            d = np.hypot(*(track.xy[: i + 1] - corner).T)
            assert d[i] <= accept < d[i - 1], (period_s, k)  # the first step within it
    # and NAV_ACC_RAD does not move it (param2 = 0, PX4 uses the switch distance)
    a = predict_track(wps, V, NPFGSettings(nav_acc_rad_m=10.0))
    b = predict_track(wps, V, NPFGSettings(nav_acc_rad_m=150.0))
    assert np.array_equal(a.xy, b.xy)


def test_behind_the_previous_waypoint_the_aircraft_flies_to_it_first():
    # accepted 120 m short of a waypoint whose next leg turns 30 degrees: the
    # aircraft is behind that waypoint on the new leg and farther from it than
    # the switch distance (49 m), so PX4 flies to it (navigateWaypoints)
    # before following the leg, instead of cutting the corner
    s = NPFGSettings(item_acceptance_m=120.0)
    turn = math.radians(30.0)
    wps = np.array([[-3000.0, 0.0], [0.0, 0.0], [3000 * math.cos(turn), 3000 * math.sin(turn)]])
    track = predict_track(wps, V, s, skip_settled=False)
    i = track.reached[0]
    assert 120.0 - s.step_m(V) <= np.hypot(*track.xy[i]) <= 120.0
    closest = np.hypot(*track.xy[i:].T).min()
    assert closest <= s.switch_distance_m(V) + s.step_m(V)


@settings(max_examples=30, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-3000, 3000), st.floats(-3000, 3000)), min_size=3, max_size=8),
    st.floats(5.0, 65.0),
    st.floats(12.0, 40.0),
    st.floats(3.0, 20.0),
)
def test_the_track_never_banks_beyond_the_roll_limit(points, limit_deg, speed, period_s):
    wps = np.array(points, float)
    track = predict_track(wps, speed, NPFGSettings(period_s=period_s, roll_limit_deg=limit_deg))
    assert track.bank_deg.max() <= limit_deg + 1e-9
    assert np.isfinite(track.xy).all()


def test_laying_settled_stretches_along_the_leg_gives_the_same_track():
    s = NPFGSettings(period_s=8.0, roll_limit_deg=30.0)
    wps = [[0.0, -300.0]]
    for i in range(5):
        x0, x1 = (0.0, 3000.0) if i % 2 == 0 else (3000.0, 0.0)
        wps += [[x0, i * 400.0], [x1, i * 400.0]]
    wps = np.array(wps)
    step = 2.0
    full = predict_track(wps, V, s, step_m=step, skip_settled=False)
    fast = predict_track(wps, V, s, step_m=step)
    assert fast.settled.sum() > len(fast.xy) // 2  # most of the lanes are laid
    assert abs(len(fast.xy) - len(full.xy)) <= 0.01 * len(full.xy)
    assert _apart_m(fast.xy, full.xy) <= 1.0 + step
    xt_full, xt_fast = crosstrack_m(wps, full.xy), crosstrack_m(wps, fast.xy)
    assert abs(xt_fast.max() - xt_full.max()) <= 0.1
    assert abs(fast.bank_deg.max() - full.bank_deg.max()) <= 0.5


def test_half_the_step_gives_the_same_track():
    # the default step is 0.05 s of flight; a 90 degree turn between lanes
    # 400 m apart, overshot by some 120 m at this roll limit, moves by a few
    # metres (the lanes' missions of uav_sitl by under 0.5 m, docs/sitl.md)
    s = NPFGSettings(period_s=6.0, roll_limit_deg=25.0)
    wps = np.array([[0.0, 0.0], [2000.0, 0.0], [2000.0, 400.0], [0.0, 400.0], [0.0, 1200.0]])
    coarse = predict_track(wps, V, s, skip_settled=False)
    fine = predict_track(wps, V, s, step_m=s.step_m(V) / 2, skip_settled=False)
    assert _apart_m(coarse.xy, fine.xy) < 3.0
    xt_c, xt_f = crosstrack_m(wps, coarse.xy).max(), crosstrack_m(wps, fine.xy).max()
    assert xt_c > 100.0  # the overshoot is real: the turn needs more than 25 degrees
    assert abs(xt_c - xt_f) < 2.5
