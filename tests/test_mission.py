"""Mission items, fence, limits and splitting (sarmission.mission).

``make_site`` / ``make_path`` are shared with the writer tests: a scenario in
the Gulf of Lion, built by hand in local metres (no scenario loader needed).
"""

from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink import mavutil
from shapely import affinity
from shapely.geometry import LineString, Point, Polygon, box

from sarmission.errors import PlanningError
from sarmission.frame import local_frame
from sarmission.mission import (
    build_fence,
    build_missions,
    fence_item_count,
    flight_time_s,
    has_position,
    mission_stats,
)
from sarmission.types import (
    Aircraft,
    CircleZone,
    FenceCircle,
    FencePolygon,
    FlightPath,
    Landing,
    LatLon,
    LocalScenario,
    LocalZone,
    MissionSettings,
    PathPoint,
    Phase,
    PolygonZone,
    RectangleZone,
    Scenario,
)

M = mavutil.mavlink
ORIGIN = LatLon(43.0, 4.5)


def make_site(
    *,
    landing: Landing = Landing.LAND,
    max_items: int = 655,
    max_fence_items: int = 84,
    split: bool = False,
    endurance_s: float | None = None,
    zones: bool = True,
) -> LocalScenario:
    frame = local_frame(ORIGIN)
    area_xy = [(-10000.0, -5000.0), (10000.0, -5000.0), (10000.0, 5000.0), (-10000.0, 5000.0)]
    airport_xy = (-15000.0, 0.0)
    local_zones: list[LocalZone] = []
    if zones:
        c = CircleZone("wind farm", frame.latlon(5000.0, 2000.0), radius_m=800.0, margin_m=200.0)
        circle = Point(5000.0, 2000.0).buffer(800.0)
        local_zones.append(LocalZone("wind farm", c, circle, circle.buffer(200.0)))
        rect = affinity.rotate(box(-1500.0, -300.0, 1500.0, 300.0), 30.0, origin=(0, 0))
        rect = affinity.translate(rect, -4000.0, -2000.0)
        r = RectangleZone(
            "firing range", frame.latlon(-4000.0, -2000.0), 3000.0, 600.0, 30.0, 150.0
        )
        # Like scenario.outer_buffer: fillet chords pushed out beyond the margin.
        keep = rect.buffer(150.0 / math.cos(math.pi / 32), quad_segs=8)
        local_zones.append(LocalZone("firing range", r, rect, keep))
        tri_xy = [(0.0, -4000.0), (2000.0, -4500.0), (1000.0, -2500.0)]
        tri = Polygon(tri_xy)
        pz = PolygonZone("reserve", tuple(frame.latlon(x, y) for x, y in tri_xy), margin_m=0.0)
        local_zones.append(LocalZone("reserve", pz, tri, tri))
    scenario = Scenario(
        name="gulf of lion",
        area=tuple(frame.latlon(x, y) for x, y in area_xy),
        airport=frame.latlon(*airport_xy),
        zones=tuple(z.source for z in local_zones),
        aircraft=Aircraft(
            sensor_radius_m=500.0,
            min_turn_radius_m=300.0,
            search_speed_mps=30.0,
            transit_speed_mps=45.0,
            search_altitude_m=300.0,
            transit_altitude_m=600.0,
            endurance_s=endurance_s,
        ),
        mission=MissionSettings(
            landing=landing, max_items=max_items, max_fence_items=max_fence_items, split=split
        ),
    )
    return LocalScenario(
        scenario=scenario,
        frame=frame,
        area=Polygon(area_xy),
        airport_xy=airport_xy,
        zones=tuple(local_zones),
    )


def make_path(site: LocalScenario, rows: int = 4, per_row: int = 10) -> FlightPath:
    """Airport -> two transit points -> a lawnmower of rows x per_row -> one transit point -> airport."""
    ax, ay = site.airport_xy
    pts = [PathPoint(ax, ay, Phase.TRANSIT_OUT), PathPoint(-12500.0, 1000.0, Phase.TRANSIT_OUT)]
    pts.append(PathPoint(-11000.0, 3000.0, Phase.TRANSIT_OUT))
    for r in range(rows):
        y = 4500.0 - r * (9000.0 / max(rows - 1, 1))
        xs = [-9500.0 + k * (19000.0 / max(per_row - 1, 1)) for k in range(per_row)]
        if r % 2:
            xs.reverse()
        # Like a real path, no search point inside a keep-out.
        pts += [PathPoint(x, y, Phase.SEARCH) for x in xs if not _in_keep_out(site, x, y)]
    pts.append(PathPoint(-8000.0, -6500.0, Phase.TRANSIT_HOME))  # beyond the final approach
    pts.append(PathPoint(ax, ay, Phase.TRANSIT_HOME))
    return FlightPath(tuple(pts), min_turn_radius_m=300.0)


def _in_keep_out(site: LocalScenario, x: float, y: float) -> bool:
    return any(z.keep_out.buffer(5.0).contains(Point(x, y)) for z in site.zones)


def commands(mission) -> list[int]:
    return [i.command for i in mission.items]


# --------------------------------------------------------------------------


def test_item_sequence_land():
    site = make_site()
    path = make_path(site)
    [mission] = build_missions(site, path)
    cmds = commands(mission)
    ac = site.scenario.aircraft
    assert cmds[0] == M.MAV_CMD_NAV_TAKEOFF
    assert cmds[1] == M.MAV_CMD_DO_CHANGE_SPEED and mission.items[1].param2 == ac.transit_speed_mps
    assert cmds[-2:] == [M.MAV_CMD_DO_LAND_START, M.MAV_CMD_NAV_LAND]
    takeoff = mission.items[0]
    assert takeoff.param1 == site.scenario.mission.takeoff_pitch_deg
    assert takeoff.alt_m == site.scenario.mission.takeoff_altitude_m
    assert (takeoff.lat_deg, takeoff.lon_deg) == (
        site.scenario.airport.lat_deg,
        site.scenario.airport.lon_deg,
    )
    land = mission.items[-1]
    assert (land.lat_deg, land.lon_deg, land.alt_m) == (
        site.scenario.airport.lat_deg,
        site.scenario.airport.lon_deg,
        0.0,
    )
    # Waypoints: every path point but the airport ends, in order.
    wps = [i for i in mission.items if i.command == M.MAV_CMD_NAV_WAYPOINT]
    inner = path.points[1:-1]
    assert len(wps) == len(inner)
    for wp, p in zip(wps, inner, strict=True):
        ll = site.frame.latlon(p.x_m, p.y_m)
        assert wp.lat_deg == pytest.approx(ll.lat_deg, abs=1e-12)
        assert wp.lon_deg == pytest.approx(ll.lon_deg, abs=1e-12)
        want = ac.search_altitude_m if p.phase == Phase.SEARCH else ac.transit_altitude_m
        assert wp.alt_m == want
    # Speeds: transit, search after the first search waypoint, transit after the last.
    speeds = [
        (k, i.param2) for k, i in enumerate(mission.items) if i.command == M.MAV_CMD_DO_CHANGE_SPEED
    ]
    assert [s for _, s in speeds] == [
        ac.transit_speed_mps,
        ac.search_speed_mps,
        ac.transit_speed_mps,
    ]
    first_search = next(k for k, i in enumerate(mission.items) if i.alt_m == ac.search_altitude_m)
    assert speeds[1][0] == first_search + 1
    last_search = max(
        k
        for k, i in enumerate(mission.items)
        if i.command == M.MAV_CMD_NAV_WAYPOINT and i.alt_m == ac.search_altitude_m
    )
    assert speeds[2][0] == last_search + 1
    for s in mission.items:
        if s.command == M.MAV_CMD_DO_CHANGE_SPEED:
            assert (s.param1, s.param3) == (0, -1)


def test_item_sequence_rtl():
    site = make_site(landing=Landing.RTL)
    [mission] = build_missions(site, make_path(site))
    cmds = commands(mission)
    assert cmds[-1] == M.MAV_CMD_NAV_RETURN_TO_LAUNCH
    assert M.MAV_CMD_NAV_LAND not in cmds and M.MAV_CMD_DO_LAND_START not in cmds


def test_frames_follow_qgc():
    site = make_site()
    [mission] = build_missions(site, make_path(site))
    for item in mission.items:
        if has_position(item):
            assert item.frame == M.MAV_FRAME_GLOBAL_RELATIVE_ALT
        else:
            assert item.frame == M.MAV_FRAME_MISSION
    [rtl] = build_missions(make_site(landing=Landing.RTL), make_path(site))
    assert rtl.items[-1].frame == M.MAV_FRAME_MISSION


def test_fence_from_zones():
    site = make_site()
    fence = build_fence(site)
    circles = [f for f in fence if isinstance(f, FenceCircle)]
    polys = [f for f in fence if isinstance(f, FencePolygon)]
    assert len(circles) == 1 and circles[0].radius_m == 1000.0 and not circles[0].inclusion
    assert len(polys) == 2 and not any(p.inclusion for p in polys)
    # The mitred rectangle keeps 4 vertices and covers the rounded keep-out.
    rect_zone = site.zones[1]
    rect_poly = Polygon([site.frame.point(v) for v in polys[0].vertices])
    assert len(polys[0].vertices) == 4
    assert rect_poly.buffer(0.01).covers(rect_zone.keep_out)
    assert len(polys[1].vertices) == 3
    assert fence_item_count(fence) == 4 + 3 + 1


def test_fence_limit():
    site = make_site(max_fence_items=7)
    with pytest.raises(PlanningError, match="max_fence_items = 7"):
        build_missions(site, make_path(site))


def test_item_limit_refused_with_fixes():
    site = make_site(max_items=50)
    path = make_path(site, rows=6, per_row=10)
    with pytest.raises(PlanningError) as err:
        build_missions(site, path)
    text = str(err.value)
    [big] = build_missions(make_site(), path)
    assert f"{1 + len(big.items)} items" in text
    for fix in ("max_items", "split = true", "sensor radius"):
        assert fix in text


@pytest.mark.parametrize("landing", [Landing.LAND, Landing.RTL])
def test_split_missions(landing):
    site = make_site(max_items=30, split=True, landing=landing)
    path = make_path(site, rows=6, per_row=10)
    missions = build_missions(site, path)
    assert len(missions) > 1
    search_alt = site.scenario.aircraft.search_altitude_m
    flown = []
    for m in missions:
        assert 1 + len(m.items) <= 30
        assert m.items[0].command == M.MAV_CMD_NAV_TAKEOFF
        end = (
            [M.MAV_CMD_NAV_RETURN_TO_LAUNCH]
            if landing == Landing.RTL
            else [M.MAV_CMD_DO_LAND_START, M.MAV_CMD_NAV_LAND]
        )
        assert commands(m)[-len(end) :] == end
        assert m.fence == missions[0].fence
        flown += [
            (round(i.lat_deg, 9), round(i.lon_deg, 9))
            for i in m.items
            if i.command == M.MAV_CMD_NAV_WAYPOINT and i.alt_m == search_alt
        ]
    # Every search point is flown; sorties share only their seam points.
    want = [site.frame.latlon(p.x_m, p.y_m) for p in path.points if p.phase == Phase.SEARCH]
    want = [(round(p.lat_deg, 9), round(p.lon_deg, 9)) for p in want]
    assert set(flown) == set(want)
    assert len(flown) == len(want) + len(missions) - 1


def test_split_transit_avoids_zones():
    site = make_site(max_items=30, split=True)
    missions = build_missions(site, make_path(site, rows=6, per_row=10))
    assert len(missions) >= 3
    search_alt = site.scenario.aircraft.search_altitude_m
    for m in missions:
        pos = [i for i in m.items if has_position(i)]
        xy = [site.frame.point(LatLon(i.lat_deg, i.lon_deg)) for i in pos]
        searching = [k for k, i in enumerate(pos) if i.alt_m == search_alt]
        transit_legs = list(range(searching[0])) + list(range(searching[-1], len(pos) - 1))
        for k in transit_legs:
            leg = LineString([xy[k], xy[k + 1]])
            for z in site.zones:
                assert leg.intersection(z.keep_out).length < 1.0, (m.name, k, z.name)


def test_endurance_refused_naming_both_figures():
    site0 = make_site()
    path = make_path(site0)
    t = flight_time_s(site0, path)
    site = make_site(endurance_s=t * 0.8)
    with pytest.raises(PlanningError) as err:
        build_missions(site, path)
    usable = t * 0.8 * 0.9
    assert f"{t / 60:.1f} min" in str(err.value)
    assert f"{usable / 60:.1f} min" in str(err.value)


def test_endurance_split():
    site0 = make_site()
    path = make_path(site0, rows=6, per_row=10)
    t = flight_time_s(site0, path)
    site = make_site(endurance_s=t * 0.7, split=True)
    missions = build_missions(site, path)
    assert len(missions) >= 2
    for m in missions:
        assert mission_stats(m).flight_time_s <= t * 0.7 * 0.9 * 1.01


def test_stats_count_what_was_built():
    site = make_site()
    path = make_path(site)
    [m] = build_missions(site, path)
    s = mission_stats(m)
    assert s.item_count == 1 + len(m.items)
    assert s.waypoint_count == len(path.points) - 2
    assert s.speed_change_count == 3
    assert s.fence_item_count == 8
    # Geodesic distance from the items vs planar distance in the local frame.
    assert s.distance_m == pytest.approx(path.length_m(), rel=2e-3)
    assert s.flight_time_s == pytest.approx(flight_time_s(site, path), rel=2e-3)


@settings(max_examples=30, deadline=None)
@given(
    rows=st.integers(1, 8),
    per_row=st.integers(2, 12),
    # a sortie turns from the runway heading onto its search and back at the
    # turn radius (up to half a circle each way, a waypoint per 40 degrees):
    # 28 items fit one search leg of any of these paths
    max_items=st.integers(28, 80),
    landing=st.sampled_from([Landing.LAND, Landing.RTL]),
)
def test_split_property(rows, per_row, max_items, landing):
    site = make_site(max_items=max_items, split=True, landing=landing, zones=False)
    path = make_path(site, rows=rows, per_row=per_row)
    missions = build_missions(site, path)
    n_search = sum(p.phase == Phase.SEARCH for p in path.points)
    searched = 0
    for m in missions:
        assert 1 + len(m.items) <= max_items
        assert m.items[0].command == M.MAV_CMD_NAV_TAKEOFF
        assert m.items[-1].command in (M.MAV_CMD_NAV_LAND, M.MAV_CMD_NAV_RETURN_TO_LAUNCH)
        searched += sum(
            i.command == M.MAV_CMD_NAV_WAYPOINT
            and i.alt_m == site.scenario.aircraft.search_altitude_m
            for i in m.items
        )
        for i in m.items:
            assert all(math.isfinite(v) or math.isnan(v) for v in (i.param1, i.param4))
    assert searched == n_search + len(missions) - 1


def test_mission_is_frozen_value():
    site = make_site()
    [m] = build_missions(site, make_path(site))
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.name = "x"  # type: ignore[misc]


@settings(max_examples=40, deadline=None)
@given(
    rows=st.integers(1, 6),
    per_row=st.integers(2, 8),
    lo=st.integers(0, 40),
    span=st.integers(0, 60),
    landing=st.sampled_from([Landing.LAND, Landing.RTL]),
)
def test_item_count_is_the_built_items(rows, per_row, lo, span, landing):
    # the sortie split counts candidate sorties without building them
    from sarmission.mission import _item_count, _items

    site = make_site(landing=landing, zones=False)
    pts = make_path(site, rows=rows, per_row=per_row).points
    sub = pts[min(lo, len(pts)) : lo + span]
    assert _item_count(site, sub) == len(_items(site, sub))


@pytest.fixture(scope="module")
def split_uav():
    """tests/data/uav_two_zones.toml's square route on wide arcs (the ones
    the tracking search picks for it), cut into sorties of 400 items."""
    from pathlib import Path

    from sarmission.grid import build_grid
    from sarmission.path import build_path
    from sarmission.planners import get_planner
    from sarmission.scenario import load_scenario, localize
    from sarmission.trackplan import with_arcs

    scenario = load_scenario(Path(__file__).parent / "data" / "uav_two_zones.toml")
    scenario = dataclasses.replace(
        scenario, mission=dataclasses.replace(scenario.mission, max_items=400, split=True)
    )
    site = with_arcs(localize(scenario), 1.75, 15.0)
    grid = build_grid(site)
    path = build_path(site, grid, get_planner("square").plan(site, grid))
    missions = build_missions(site, path)
    assert len(missions) >= 3
    return site, path, missions


def _waypoint_xy(site, mission):
    """The positioned items the aircraft flies to, in local metres."""
    import numpy as np

    from sarmission.mission import NAV_POSITIONED_COMMANDS

    return np.array(
        [
            site.frame.point(LatLon(i.lat_deg, i.lon_deg))
            for i in mission.items
            if i.command in NAV_POSITIONED_COMMANDS
        ]
    )


def test_split_sorties_turn_at_the_turn_radius(split_uav):
    # each sortie's flight out and home turns like the path's own transits:
    # no corner sharper than the flown radius where it meets the runway lane
    # or the search it resumes (straight transits met them at up to 180 degrees)
    from sarmission.path import corner_fillet_radii

    site, path, missions = split_uav
    for m in missions:
        xy = _waypoint_xy(site, m)
        fillet = corner_fillet_radii(xy)
        k = int(fillet.argmin())
        assert fillet[k] >= 0.999 * path.min_turn_radius_m, (m.name, k, fillet[k])
        legs = [LineString(xy[i : i + 2]) for i in range(len(xy) - 1)]
        for z in site.zones:
            assert max(leg.intersection(z.keep_out).length for leg in legs) < 1e-3, m.name


def test_split_sorties_are_tracked_near_their_plan(split_uav):
    # ArduPlane's L1 guidance as the tracking search first tries it keeps
    # every sortie within a few times the tolerance of its plan; with straight
    # transits the later sorties went ~600 m off at the climb fix
    from sarmission.tracking import L1Settings
    from sarmission.trackplan import guidance_roll_limit_deg, predict_mission, track_tolerance_m

    site, _, missions = split_uav
    l1 = L1Settings(8.0, wp_radius_m=30.0, roll_limit_deg=guidance_roll_limit_deg(site))
    bound = 3.0 * track_tolerance_m(site)
    for m in missions:
        _, check, _ = predict_mission(site, m, l1)
        assert check.crosstrack_max_m <= bound, (m.name, check.crosstrack_max_m)


def test_split_with_a_given_transit_flies_its_polylines():
    # a caller's transit (two points -> a polyline) is flown as given
    from sarmission.transit import TransitGraph

    site = make_site(max_items=30, split=True)
    graph = TransitGraph([z.keep_out for z in site.zones])
    asked = []

    def transit(a, b):
        asked.append((a, b))
        return graph.shortest_path(a, b)

    path = make_path(site, rows=6, per_row=10)
    missions = build_missions(site, path, transit)
    assert len(missions) >= 3 and asked
    search_alt = site.scenario.aircraft.search_altitude_m
    climb = (path.points[1].x_m, path.points[1].y_m)
    for m in missions[1:]:
        wps = [i for i in m.items if i.command == M.MAV_CMD_NAV_WAYPOINT]
        k = next(k for k, i in enumerate(wps) if i.alt_m == search_alt)
        xy = [site.frame.point(LatLon(i.lat_deg, i.lon_deg)) for i in wps[: k + 1]]
        want = graph.shortest_path(climb, xy[-1])
        assert len(xy) == len(want)
        assert all(math.dist(p, q) < 0.01 for p, q in zip(xy, want, strict=True)), m.name


def _plain_split(site, path):
    """The sortie split as first written (the reference): every end the
    bisection probes, however far beyond what a sortie can hold, has its
    flights to and from the airport planned before the limits are asked."""
    from sarmission.mission import (
        _flyable_ends,
        _item_count,
        _mission,
        _runway_ends,
        build_fence,
        usable_endurance_s,
    )
    from sarmission.path import SortieLeg

    settings = site.scenario.mission
    usable_s = usable_endurance_s(site)
    fence = build_fence(site)
    out_line, home_line = _flyable_ends(site, path, SortieLeg(site))
    pts = path.points
    search_idx = [i for i, p in enumerate(pts) if p.phase == Phase.SEARCH]
    _, _, first, last = _runway_ends(site, path)

    def out_leg(a):
        if a == first:
            return pts[:first]
        head = (pts[0],) if first > 1 else ()
        return head + tuple(PathPoint(x, y, Phase.TRANSIT_OUT) for x, y in out_line(a)[:-1])

    def home_leg(b):
        if b == last:
            return pts[last + 1 :]
        tail = (pts[-1],) if last < len(pts) - 2 else ()
        return tuple(PathPoint(x, y, Phase.TRANSIT_HOME) for x, y in home_line(b)[1:]) + tail

    def sortie(a, b):
        return FlightPath(out_leg(a) + pts[a : b + 1] + home_leg(b), path.min_turn_radius_m)

    def reachable(b):
        try:
            home_leg(b)
            if b != last:
                out_leg(b)
        except PlanningError:
            return False
        return True

    def fits(a, b):
        if not reachable(b):
            return False
        sub = sortie(a, b)
        if 1 + _item_count(site, sub.points) > settings.max_items:
            return False
        return usable_s is None or flight_time_s(site, sub) <= usable_s

    pos = {i: k for k, i in enumerate(search_idx)}
    chunks = []
    a = first
    while a != last:
        lo, hi = pos[a] + 1, len(search_idx) - 1
        while lo < hi and not reachable(search_idx[lo]):
            lo += 1
        assert fits(a, search_idx[lo])
        while lo < hi:
            mid = (lo + hi + 1) // 2
            if fits(a, search_idx[mid]):
                lo = mid
            else:
                hi = mid - 1
        chunks.append((a, search_idx[lo]))
        a = search_idx[lo]
    return [_mission(site, sortie(a, b), fence, name="") for a, b in chunks]


@pytest.mark.parametrize(
    ("max_items", "endurance_s"), [(120, None), (250, None), (655, 1500.0), (655, 2400.0)]
)
def test_split_is_the_plain_bisection(max_items, endurance_s):
    # the split answers the ends far beyond a sortie's limits without
    # planning the flights to and from the airport there: the same sorties,
    # item for item, as the bisection that plans them at every end it probes
    # (tests/data/uav_two_zones.toml's square route, cut by items or by time)
    from pathlib import Path

    from sarmission.grid import build_grid
    from sarmission.path import build_path
    from sarmission.planners import get_planner
    from sarmission.scenario import load_scenario, localize

    scenario = load_scenario(Path(__file__).parent / "data" / "uav_two_zones.toml")
    scenario = dataclasses.replace(
        scenario,
        mission=dataclasses.replace(scenario.mission, max_items=max_items, split=True),
        aircraft=dataclasses.replace(scenario.aircraft, endurance_s=endurance_s),
    )
    site = localize(scenario)
    grid = build_grid(site)
    path = build_path(site, grid, get_planner("square").plan(site, grid))
    missions = build_missions(site, path)
    plain = _plain_split(site, path)
    assert len(missions) >= 3
    assert [m.items for m in missions] == [m.items for m in plain]


@pytest.mark.parametrize("method", ["square", "lanes"])
def test_the_legs_at_transit_speed_turn_at_the_transit_radius(method):
    # mission.transit_turn_radius_m (set by the tracking stage where the
    # transit speed cannot hold the arcs' radius at the roll limit): the
    # take-off to the search, the search to the landing and every sortie's
    # way out and home turn no tighter than it; the search keeps its arcs
    from pathlib import Path

    from sites import turns_by_speed

    from sarmission.pipeline import plan_site
    from sarmission.scenario import load_scenario, localize
    from sarmission.trackplan import with_arcs

    scenario = load_scenario(Path(__file__).parent / "data" / "uav_two_zones.toml")
    settings = dataclasses.replace(scenario.mission, max_items=300, split=True, tracking=False)
    site = localize(dataclasses.replace(scenario, mission=settings))
    r_min = site.scenario.aircraft.min_turn_radius_m
    wide = with_arcs(site, 1.0, 20.0, transit_radius_m=2.0 * r_min)
    narrow = with_arcs(site, 1.0, 20.0)
    result = plan_site(wide, [method]).results[0]
    assert len(result.missions) >= 2  # sorties out and home too
    transit_turns = 0
    for m in result.missions:
        fillet, fast = turns_by_speed(wide, m)
        assert fillet[fast].min() >= 0.999 * 2.0 * r_min, m.name
        assert fillet[~fast].min() >= 0.999 * r_min, m.name
        transit_turns += int((fast & (fillet < 1e6)).sum())
    assert transit_turns > 0  # the transit legs do turn
    # ... and on the arcs' radius alone they would turn tighter
    tight = [turns_by_speed(narrow, m) for m in plan_site(narrow, [method]).results[0].missions]
    assert min(f[fast].min() for f, fast in tight) < 1.5 * r_min
