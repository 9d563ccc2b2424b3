"""Missions tuned with the tracking model: the predicted track keeps to the
plan and clear of the zones (the model itself is checked against SITL in
tests/test_sitl_flight.py and docs/sitl.md)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import LineString, Point
from sites import turns_by_speed

from sarmission import pipeline
from sarmission.errors import PlanningError, ScenarioError
from sarmission.parameters import read_parm_values
from sarmission.path import search_polyline
from sarmission.pipeline import comparison_rows, plan_scenario, plan_site, write_plan_result
from sarmission.scenario import load_scenario, localize, parse_scenario
from sarmission.stages import StageLog
from sarmission.trackcheck import crosstrack_max_m
from sarmission.tracking import L1Settings, predict_track
from sarmission.tracking_px4 import NPFGSettings
from sarmission.tracking_px4 import predict_track as predict_track_px4
from sarmission.trackplan import (
    GUIDANCE_CANDIDATES,
    HEADING_STEPS_DEG,
    REFINE_FACTOR_STEP,
    REFINE_SPARE_M,
    TURN_RADIUS_FACTORS,
    airframe_roll_limit_deg,
    guidance_roll_limit_deg,
    mission_legs,
    predict_mission,
    scenario_tracking,
    track_tolerance_m,
    transit_turn_radius_m,
    with_arcs,
    zone_buffer_m,
)

ROOT = Path(__file__).resolve().parents[1]
UAV = ROOT / "examples" / "uav_sitl.toml"


@pytest.fixture(scope="module")
def uav_plan():
    return plan_scenario(UAV, "lanes,trapezoidal,optimised,sweep")


def test_by_default_every_method_is_predicted_within_the_tolerance_and_clear_of_the_zone(
    uav_plan,
):
    # the example sets no tracking lines: the defaults, 25 m and 30 m here
    mission = uav_plan.site.scenario.mission
    assert mission.tracking and mission.track_tolerance_m is None
    assert mission.zone_buffer_m is None
    assert track_tolerance_m(uav_plan.site) == 25.0
    roll = airframe_roll_limit_deg(uav_plan.site.scenario.aircraft)
    for r in uav_plan.results:
        t = r.tracking
        assert t.tuned
        assert t.tolerance_m == 25.0 and t.buffer_m == 30.0
        assert t.predicted_xtrack_m <= 25.0, r.method
        assert t.clearance_m >= 30.0, r.method
        assert t.l1.roll_limit_deg <= roll + 1e-9
        assert t.turn_radius_factor >= 1.0
        # the figures are those of the missions as built, not of some other candidate
        for m in r.missions:
            _, check, clearance = predict_mission(uav_plan.site, m, t.l1)
            assert check.crosstrack_max_m <= t.predicted_xtrack_m + 1e-9
            assert clearance >= t.clearance_m - 1e-9


def test_the_parameter_file_sets_the_guidance_the_track_was_predicted_with(uav_plan, tmp_path):
    write_plan_result(tmp_path, uav_plan)
    for r in uav_plan.results:
        values = read_parm_values((tmp_path / r.method / "mission.parm").read_text())
        assert values["NAVL1_PERIOD"] == r.tracking.l1.period_s
        assert values["WP_RADIUS"] == r.tracking.l1.wp_radius_m
        assert math.isclose(values["ROLL_LIMIT_DEG"], r.tracking.l1.roll_limit_deg, abs_tol=0.05)
    rows = {row["method"]: row for row in comparison_rows(uav_plan)}
    for r in uav_plan.results:
        assert rows[r.method]["predicted_xtrack_m"] == r.tracking.predicted_xtrack_m


def _uav_text(zone_centre_y_m: float, buffer_m: float | None, radius_m: float = 150.0) -> str:
    text = UAV.read_text()
    text = text.replace("center_xy_m = [1350, 1760]", f"center_xy_m = [1350, {zone_centre_y_m}]")
    text = text.replace("radius_m = 200", f"radius_m = {radius_m}")
    if buffer_m is None:
        return text
    return text.replace("[mission]\n", f"[mission]\nzone_buffer_m = {buffer_m}\n")


def _site(text: str):
    import tomllib

    return localize(parse_scenario(tomllib.loads(text), ROOT / "examples", default_name="t"))


def test_a_zone_150_m_beside_the_northern_lane_is_kept_clear_by_the_buffer():
    # zone edge at y = 1500 m, the northern lane at 1350 m: 150 m of room
    site = _site(_uav_text(1650, 40))
    plan = plan_site(site, ["lanes"])
    t = plan.results[0].tracking
    assert t.clearance_m >= 40.0
    assert t.predicted_xtrack_m <= track_tolerance_m(site)


def test_a_zone_beside_a_lane_end_gets_room_in_the_path_for_the_buffer():
    # the zone's edge 20 m from the northern lane's cell centres: the bulb turns
    # there swing into it unless the path is planned around a grown keep-out
    site = _site(_uav_text(1520, None))
    plan = plan_site(site, ["lanes"])
    t = plan.results[0].tracking
    assert t.zone_room_m > 0.0
    assert t.buffer_m == 30.0 and t.clearance_m >= 30.0 and t.zone_shortfall_m == 0.0
    assert t.predicted_xtrack_m <= 25.0
    assert not [w for w in plan.warnings() if "buffer" in w]
    # the fence is the zone's own, not the grown keep-out
    off = _site(_uav_text(1520, None).replace("[mission]\n", "[mission]\ntracking = false\n"))
    untuned = plan_site(off, ["lanes"]).results[0]
    assert plan.results[0].missions[0].fence == untuned.missions[0].fence


def test_a_lane_ending_beside_a_zone_is_shortened_so_its_turn_keeps_the_buffer():
    # r_min 220 m > r_s 150 m; the zone (margin 0, its keep-out the fence's
    # room) north-east of the northern lane's end cell at (1350, 1350) m, that
    # cell's centre 15 m from the keep-out: the bulb turn there needs room
    site = _site(_uav_text(1470, None).replace("[1350, 1470]", "[1500, 1470]"))
    zone = site.zones[0]
    plan = plan_site(site, ["lanes"])
    r = plan.results[0]
    t = r.tracking
    centre = Point(1350.0, 1350.0)
    assert (2, 3) in r.route.cells and plan.grid.center((2, 3)) == pytest.approx((1350, 1350))
    assert zone.keep_out.distance(centre) < 20.0
    assert t.zone_room_m > 0.0
    assert t.clearance_m >= t.buffer_m == 30.0 and t.predicted_xtrack_m <= 25.0
    # the plain polyline keeps margin + buffer too: the lane stops short of the
    # end cell's centre, which stays within the sensor's reach of the search
    assert LineString(r.path.xy()).distance(zone.shape) - zone.source.margin_m >= t.buffer_m
    assert 1.0 < search_polyline(r.path).distance(centre) <= 150.0


def test_a_method_whose_track_cannot_keep_the_default_buffer_is_left_out_with_the_reason():
    # the northern lane's end cell 1.4 m from the zone's keep-out, straight
    # ahead of it: pulling the lane end back by up to r_s is not room enough
    site = _site(_uav_text(1529, None))
    plan = plan_site(site, ["paper-dp", "creeping-line"])
    assert [r.method for r in plan.results] == ["creeping-line"]
    assert plan.results[0].tracking.clearance_m >= 30.0
    ((name, reason),) = plan.skipped
    assert name == "paper-dp" and reason.startswith("mission.zone_buffer_m: ")
    assert "30 m (the default)" in reason and "mission.tracking = false" in reason
    assert f"method paper-dp left out: {reason}" in plan.warnings()
    # mission.tracking = false is the opt-out: flown as set, only predicted
    off = _site(_uav_text(1529, None).replace("[mission]\n", "[mission]\ntracking = false\n"))
    t = plan_site(off, ["paper-dp"]).results[0].tracking
    assert t.tolerance_m is None and not t.tuned and t.clearance_m < 30.0


def test_a_buffer_no_track_can_keep_is_a_planning_error():
    site = _site(_uav_text(1650, 400))
    with pytest.raises(PlanningError, match="clear of the zones") as caught:
        plan_site(site, ["lanes"])
    message = str(caught.value)
    assert message.startswith("mission.zone_buffer_m: ") and "\n" not in message
    assert "mission.tracking = false" in message


def test_tracking_off_flies_the_arcs_as_set_and_only_predicts():
    site = _site(UAV.read_text().replace("[mission]\n", "[mission]\ntracking = false\n"))
    plan = plan_site(site, ["lanes"])
    t = plan.results[0].tracking
    assert not t.tuned and t.tolerance_m is None
    assert t.turn_radius_factor == 1.0 and t.heading_step_deg == 40.0
    # flown with ArduPlane's defaults, the bulb turns swing far off the plan
    assert t.predicted_xtrack_m > 25.0
    assert "NAVL1_PERIOD" not in {p.name for p in plan.results[0].parameters.parameters}


def test_a_paper_scale_aircraft_is_predicted_once_and_not_searched():
    # r_s 40 km: the default tolerance is 4 km, and ArduPlane's default guidance
    # already keeps within it, so the missions are the scenario's own
    plan = plan_scenario(ROOT / "examples" / "paper_no_zones.toml", "trapezoidal")
    r = plan.results[0]
    assert r.tracking.tolerance_m == 4000.0
    assert r.tracking.within_bounds
    assert not r.tracking.tuned
    assert r.tracking.l1.period_s == 17.0 and r.tracking.l1.wp_radius_m == 90.0
    assert r.predicted_xtrack_m > 0
    row = comparison_rows(plan)[0]
    assert row["predicted_xtrack_m"] == r.predicted_xtrack_m
    assert row["predicted_zone_clearance_m"] is None  # no zones


def _captured_build(site, method: str, offered: list | None = None):
    """The pipeline's build closure for ``method`` on ``site`` (each call
    recorded as (factor, step, room)) and the choice plan_site made with it;
    a path planner's runners-up, as the tracking search took them, appended
    to ``offered``."""
    calls: list[tuple[float, float, float]] = []
    captured = {}
    real = pipeline.choose_tracking

    def counting(s, build, runners_up=None):
        def counted(scenario, room_m):
            m = scenario.scenario.mission
            calls.append((m.turn_radius_factor, m.heading_step_deg, room_m))
            return build(scenario, room_m)

        def offering(scenario, room_m, planned):
            for other in runners_up(scenario, room_m, planned):
                if offered is not None:
                    offered.append(other[0])
                yield other

        captured["build"] = build
        return real(s, counted, None if runners_up is None else offering)

    pipeline.choose_tracking = counting
    try:
        result = plan_site(site, [method]).results[0]
    finally:
        pipeline.choose_tracking = real
    return captured["build"], calls, result


def _exhaustive_choice(site, build):
    """The choice rule over every candidate, each built and flown to the end:
    the scenario's own missions with the autopilot's defaults, then the own
    arcs and every (factor, step) of the search, each with the guidance
    settings in order (the first one beyond twice the tolerance goes on to the
    next candidate); the first within both bounds, else the smallest
    cross-track that clears the zones. A first within both bounds in one
    sortie at a factor of the ladder above another one tried is then bisected
    against that one on REFINE_FACTOR_STEP: the smallest factor found within
    the tolerance less REFINE_SPARE_M and the buffer in one sortie. For a plan that clears the zones itself (no room
    beside them)."""
    tolerance, buffer = track_tolerance_m(site), zone_buffer_m(site)
    settings = site.scenario.mission
    own = (settings.turn_radius_factor, settings.heading_step_deg)
    _, missions = build(site, 0.0)
    default = scenario_tracking(site, missions, tolerance, buffer)
    assert default.clearance_m >= buffer  # the rule written out here: no room needed
    roll = guidance_roll_limit_deg(site)
    transit = transit_turn_radius_m(site, roll)

    def flown(factor, step, transit_m):
        """Every guidance setting's (xtrack, clearance, arcs, l1, missions) as tried."""
        try:
            _, items = build(with_arcs(site, factor, step, transit_m), 0.0)
        except PlanningError:
            return []
        out = []
        for k, (period, accept) in enumerate(GUIDANCE_CANDIDATES):
            l1 = L1Settings(period, wp_radius_m=accept, roll_limit_deg=roll)
            got = [predict_mission(site, m, l1) for m in items]
            xtrack = max(check.crosstrack_max_m for _, check, _ in got)
            clearance = min(c for _, _, c in got)
            out.append((xtrack, clearance, (factor, step), l1, list(items)))
            if k == 0 and xtrack > 2.0 * tolerance:
                break
        return out

    def within(t):
        return t[0] <= tolerance and t[1] >= buffer

    tried = [(default.predicted_xtrack_m, default.clearance_m, own, default.l1, missions)]
    tried += flown(*own, None)  # the own arcs keep the legs as the scenario sets them
    factors = [own[0]] + [f for f in TURN_RADIUS_FACTORS if f > own[0]]
    for factor in factors:
        for step in HEADING_STEPS_DEG:
            if (factor, step) != own:
                tried += flown(factor, step, transit)
    first = next((t for t in tried if within(t)), None)
    if first is None:
        return min((t for t in tried if t[1] >= buffer), key=lambda t: t[0])
    factor = first[2][0]
    if first[2] == own or factor == own[0] or len(first[4]) != 1:
        return first
    bound = tolerance - min(REFINE_SPARE_M, 0.2 * tolerance)  # the model's error to spare
    lo = round(factors[factors.index(factor) - 1] / REFINE_FACTOR_STEP)
    hi = round(factor / REFINE_FACTOR_STEP)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        for step in HEADING_STEPS_DEG:
            tried_mid = flown(round(mid * REFINE_FACTOR_STEP, 6), step, transit)
            t = next((t for t in tried_mid if t[0] <= bound and t[1] >= buffer), None)
            if t is not None and len(t[4]) == 1:
                first, hi = t, mid
                break
        else:
            lo = mid
    return first


@pytest.mark.parametrize(
    ("method", "tolerance_m"), [("lanes", None), ("paper-dp", None), ("lanes", 4.0)]
)
def test_the_search_chooses_what_every_candidate_evaluated_to_the_end_would(method, tolerance_m):
    # 25 m: the first candidate within both bounds; 4 m: none is, the smallest
    # cross-track is chosen, so a candidate cut off too early would show
    text = UAV.read_text()
    if tolerance_m is not None:
        text = text.replace("[mission]\n", f"[mission]\ntrack_tolerance_m = {tolerance_m}\n")
    site = _site(text)
    build, calls, r = _captured_build(site, method)
    xtrack, clearance, arcs, l1, missions = _exhaustive_choice(site, build)
    t = r.tracking
    assert t.within_bounds == (tolerance_m is None)
    assert (t.turn_radius_factor, t.heading_step_deg) == arcs
    assert t.l1 == l1
    assert t.predicted_xtrack_m == xtrack and t.clearance_m == clearance
    assert list(r.missions) == missions


def test_the_scenarios_own_arcs_are_built_once_when_the_search_tries_them_too():
    # heading_step_deg = 15 is one of the search's steps: (1.0, 15) is the plan
    # itself, not a candidate to build and predict again
    site = _site(UAV.read_text().replace("[mission]\n", "[mission]\nheading_step_deg = 15\n"))
    build, calls, r = _captured_build(site, "lanes")
    assert calls[0] == (1.0, 15.0, 0.0)
    assert len(calls) == len(set(calls)), calls
    t = r.tracking
    assert t.within_bounds and t.turn_radius_factor > 1.0
    xtrack, clearance, arcs, l1, _ = _exhaustive_choice(site, build)
    assert (t.turn_radius_factor, t.heading_step_deg, t.l1) == (*arcs, l1)
    assert t.predicted_xtrack_m == xtrack and t.clearance_m == clearance


@pytest.mark.parametrize("firmware", ["ardupilot", "px4"])
def test_a_prediction_stopped_at_a_waypoint_is_the_start_of_the_whole_one(firmware):
    site = localize(load_scenario(UAV))
    if firmware == "px4":
        site = _site(UAV.read_text().replace('firmware = "ardupilot"', 'firmware = "px4"'))
        l1 = NPFGSettings(10.0, switch_distance_multiplier=0.5, roll_limit_deg=35.0)
        predict = predict_track_px4
    else:
        l1 = L1Settings(8.0, wp_radius_m=30.0, roll_limit_deg=14.8)
        predict = predict_track
    mission = plan_site(site, ["lanes"]).results[0].missions[0]
    xy, speeds = mission_legs(site, mission)
    whole = predict(xy, np.maximum(speeds, 1.0), l1)
    asked = []

    def stop(leg, xs, ys, settled):
        asked.append(len(xs))
        assert leg == len(asked)  # asked as each waypoint is reached
        return len(asked) == 12

    part = predict(xy, np.maximum(speeds, 1.0), l1, stop=stop)
    assert len(asked) == 12 and len(part.xy) == asked[-1] < len(whole.xy)
    assert np.array_equal(part.xy, whole.xy[: len(part.xy)])
    assert np.array_equal(part.settled, whole.settled[: len(part.xy)])
    assert part.reached == whole.reached[: len(part.reached)]


def test_a_split_within_bounds_gives_way_to_a_coarser_step_that_fits_one_sortie():
    # uav_sitl with room for 100 items: the 15 degree arcs of the radius the
    # ladder first keeps both bounds at need more, so that plan is two
    # sorties (a second take-off, transit and landing); the 20 degree arcs of
    # that radius keep both bounds in one, and the radius is then refined
    # below it with the sortie kept whole
    site = localize(load_scenario(UAV))
    settings = dataclasses.replace(site.scenario.mission, max_items=100, split=True)
    site = dataclasses.replace(site, scenario=dataclasses.replace(site.scenario, mission=settings))
    _, calls, r = _captured_build(site, "lanes")
    assert r.tracking.within_bounds
    assert len(r.missions) == 1 and len(r.missions[0].items) <= 100
    assert r.tracking.heading_step_deg == 20.0
    # the ladder's radius (1.5) at 15 degrees is built, and something below it after it
    k = calls.index((1.5, 15.0, 0.0))
    assert any(f < 1.5 for f, _, _ in calls[k + 1 :])
    assert r.tracking.turn_radius_factor <= 1.5


UAV_TWO_ZONES = ROOT / "tests" / "data" / "uav_two_zones.toml"


def test_a_turn_at_the_transit_radius_is_held_at_transit_speed_and_one_at_r_min_is_not():
    # uav_two_zones: r_min 220 m flown at 20 m/s search and 25 m/s transit, the
    # roll limit the bank of r_min at 25 m/s (16.2 deg); the model's aircraft
    # turns at 0.7 of the coordinated rate, so at 25 m/s it holds ~313 m
    site = localize(load_scenario(UAV_TWO_ZONES))
    roll = guidance_roll_limit_deg(site)
    aircraft = site.scenario.aircraft
    radius = transit_turn_radius_m(site, roll)
    assert radius > 1.3 * aircraft.min_turn_radius_m
    l1 = L1Settings(8.0, wp_radius_m=30.0, roll_limit_deg=roll)

    def off_m(r_m: float, speed: float) -> float:
        # a straight, then a full circle of radius r_m in 15 degree steps, then a straight
        a = np.radians(np.arange(0.0, 361.0, 15.0)) - np.pi / 2
        circle = np.c_[r_m * np.cos(a), r_m * (1.0 + np.sin(a))]
        xy = np.r_[[[-2000.0, 0.0]], circle, [[2000.0, 0.0]]]
        return crosstrack_max_m(xy, predict_track(xy, speed, l1).xy)

    assert off_m(radius, aircraft.transit_speed_mps) <= track_tolerance_m(site)
    assert off_m(aircraft.min_turn_radius_m, aircraft.transit_speed_mps) > 2 * track_tolerance_m(
        site
    )
    # at search speed r_min is held
    assert off_m(aircraft.min_turn_radius_m, aircraft.search_speed_mps) <= track_tolerance_m(site)


def test_the_search_flies_the_legs_at_transit_speed_wider_and_keeps_the_search_arcs_tight():
    # uav_two_zones with lanes: the search's candidates fly take-off, landing
    # and the transits at the radius the transit speed holds, so the search
    # itself keeps r_min (the whole mission at 1.5 r_min before, 142 km, where
    # the transits' r_min turns went 150 m off)
    site = localize(load_scenario(UAV_TWO_ZONES))
    r = plan_site(site, ["lanes"]).results[0]
    t = r.tracking
    assert t.within_bounds
    assert t.turn_radius_factor == 1.0
    transit = transit_turn_radius_m(site, guidance_roll_limit_deg(site))
    flown_site = with_arcs(site, t.turn_radius_factor, t.heading_step_deg, transit)
    for m in r.missions:
        fillet, both = turns_by_speed(flown_site, m)
        assert fillet[both].min() >= 0.999 * transit
        assert fillet[~both].min() >= 0.999 * site.scenario.aircraft.min_turn_radius_m
        _, check, clearance = predict_mission(site, m, t.l1)
        assert check.crosstrack_max_m <= 25.0 and clearance >= 30.0
    assert r.flown.length_m < 125_000


def test_a_candidate_on_the_track_but_too_close_to_a_zone_is_built_again_with_room():
    # expanding-square on uav_two_zones: its legs at 1.0 r_min, 15 degree
    # steps are tracked within 25 m but pass a zone closer than the 30 m
    # buffer; rebuilt with room beside the zones they keep both, where the
    # search went on to 1.5 r_min before
    site = localize(load_scenario(UAV_TWO_ZONES))
    _, calls, r = _captured_build(site, "expanding-square")
    k = calls.index((1.0, 15.0, 0.0))
    factor, step, room = calls[k + 1]
    assert (factor, step) == (1.0, 15.0) and room > 0.0
    t = r.tracking
    assert t.within_bounds and t.zone_room_m > 0.0
    assert t.turn_radius_factor < 1.5


def test_room_that_buys_no_clearance_is_tried_once_and_not_carried_on():
    # trapezoidal on uav_two_zones: its lanes run through their cells, so
    # more room beside the zones moves only the turns; the one rebuild that
    # gains nothing ends the rebuilding, and the candidates after it keep
    # the room they had (each rebuild added room again before, four times)
    site = localize(load_scenario(UAV_TWO_ZONES))
    _, calls, r = _captured_build(site, "trapezoidal")
    arcs = [(f, s) for f, s, _ in calls]
    again = [a for k, a in enumerate(arcs) if a in arcs[:k]]
    assert len(again) <= 1 + 1, calls  # the own arcs with room, and one rebuild
    rooms = sorted({round(room, 6) for _, _, room in calls if room > 0})
    assert len(rooms) <= 2, calls
    assert r.tracking.within_bounds


def test_methods_planned_in_forked_processes_are_the_ones_planned_one_after_another(
    monkeypatch,
):
    # the left-out case above: paper-dp refused by the zone buffer, creeping-line
    # planned; its error comes back from the child with its cause and fix
    site = _site(_uav_text(1529, None))
    monkeypatch.setenv(pipeline.JOBS_ENV, "2")
    assert pipeline.method_jobs(2) == 2
    forked = plan_site(site, ["paper-dp", "creeping-line"])
    monkeypatch.setenv(pipeline.JOBS_ENV, "1")
    assert pipeline.method_jobs(2) == 1
    alone = plan_site(site, ["paper-dp", "creeping-line"])
    assert forked.skipped == alone.skipped and forked.skipped[0][0] == "paper-dp"
    [a], [b] = forked.results, alone.results
    assert a.missions == b.missions and a.flown.J == b.flown.J
    assert a.tracking == b.tracking and a.parameters == b.parameters
    # a bench's StageLog times this process's stages: one process, whatever is set
    monkeypatch.setenv(pipeline.JOBS_ENV, "2")
    assert pipeline.method_jobs(2, StageLog()) == 1
    for bad in ("two", "0"):
        monkeypatch.setenv(pipeline.JOBS_ENV, bad)
        with pytest.raises(ScenarioError, match=r"^SARMISSION_JOBS: .*set it to 1 or more"):
            pipeline.method_jobs(2)


def test_the_search_builds_no_candidate_that_cannot_be_chosen():
    # uav_two_zones with paper-dp: the own arcs (40 degrees a waypoint) are
    # 150 m off with the default guidance and 219 m with the best guess, and
    # 26 m from a zone: room beside the zones goes to the search's candidates,
    # not to those arcs again (no guidance follows them within twice the
    # tolerance, wherever the zones are). 1.15 r_min at 15 degrees keeps both
    # bounds in 4 sorties: the 20 degree step of that radius is tried for
    # fewer sorties, and nothing wider is built.
    site = _site(UAV_TWO_ZONES.read_text())
    _, calls, r = _captured_build(site, "paper-dp")
    t = r.tracking
    assert t.within_bounds and (t.turn_radius_factor, t.heading_step_deg) == (1.15, 15.0)
    assert len(r.missions) > 1 and t.zone_room_m > 0.0
    room = t.zone_room_m
    assert calls == [
        (1.0, 40.0, 0.0),
        (1.0, 15.0, room),
        (1.0, 20.0, room),
        (1.15, 15.0, room),
        (1.15, 20.0, room),
    ]


def test_a_runner_up_that_keeps_the_bounds_is_flown_before_a_wider_radius_is_built():
    # bench_flown's gen10 (convex 80 km, two zones beside the area, r_min
    # 1.6 r_s): sweep's pick, built with room beside the zones at r_min and
    # 15 degrees a waypoint, misses the tolerance with every guidance
    # setting; the plan it ranked next keeps both bounds there, so no wider
    # radius is built (the pick alone went on to every radius up to 2 r_min
    # and flew 1.3 r_min, flown J 4.12 against 3.84)
    from bench.bench_flown import load

    site = load("gen10", 30)
    offered: list = []
    _, calls, r = _captured_build(site, "sweep", offered)
    t = r.tracking
    assert t.within_bounds and t.turn_radius_factor == 1.0 and t.zone_room_m > 0.0
    assert calls == [(1.0, 40.0, 0.0), (1.0, 15.0, t.zone_room_m)]
    assert any(r.path_plan is other for other in offered)
    assert r.flown.J < 3.9
    line = LineString(r.path.xy())
    assert all(line.intersection(z.keep_out).length < 1e-6 for z in site.zones)
