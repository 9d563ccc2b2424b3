import math

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, box

from sarmission.errors import PlanningError
from sarmission.frame import local_frame
from sarmission.grid import build_grid
from sarmission.path import build_path, corner_fillet_radii, search_polyline
from sarmission.scenario import load_scenario, localize
from sarmission.types import (
    Aircraft,
    CellRoute,
    CircleZone,
    Grid,
    LatLon,
    LocalScenario,
    LocalZone,
    MissionSettings,
    Phase,
    RectangleZone,
    Scenario,
)

FRAME = local_frame(LatLon(10.0, 110.0))


def make_site(width_m, height_m, r_s, r_min, zones=(), airport=(-2000.0, -1500.0), step_deg=40.0):
    """zones: ("c", cx, cy, radius, margin) or ("r", cx, cy, length, width, margin)."""
    aircraft = Aircraft(r_s, r_min, 40.0, 50.0, 300.0, 500.0)
    scenario = Scenario(
        "test",
        (LatLon(10, 110),),
        LatLon(10, 110),
        (),
        aircraft,
        mission=MissionSettings(heading_step_deg=step_deg),
    )
    local = []
    for i, z in enumerate(zones):
        if z[0] == "c":
            _, cx, cy, radius, margin = z
            shape = Point(cx, cy).buffer(radius)
            source = CircleZone(f"z{i}", LatLon(10, 110), radius, margin)
        else:
            _, cx, cy, length, width, margin = z
            shape = box(cx - length / 2, cy - width / 2, cx + length / 2, cy + width / 2)
            source = RectangleZone(f"z{i}", LatLon(10, 110), length, width, 0.0, margin)
        local.append(LocalZone(f"z{i}", source, shape, shape.buffer(margin)))
    return LocalScenario(scenario, FRAME, box(0, 0, width_m, height_m), airport, tuple(local))


def make_grid(site):
    cell = 2 * site.scenario.aircraft.sensor_radius_m
    minx, miny, maxx, maxy = site.area.bounds
    nx, ny = math.ceil((maxx - minx) / cell), math.ceil((maxy - miny) / cell)
    searchable = np.zeros((nx, ny), bool)
    for i in range(nx):
        for j in range(ny):
            p = Point(minx + (i + 0.5) * cell, miny + (j + 0.5) * cell)
            searchable[i, j] = site.area.contains(p) and not any(
                z.keep_out.contains(p) for z in site.zones
            )
    grid = Grid(minx, miny, cell, nx, ny, searchable, np.full((nx, ny), cell * cell))
    blocked = set()
    for c in grid.searchable_cells():
        for nb in ((c[0] + 1, c[1]), (c[0], c[1] + 1)):
            if grid.is_searchable(nb):
                seg = LineString([grid.center(c), grid.center(nb)])
                if any(seg.intersection(z.keep_out).length > 0 for z in site.zones):
                    blocked.add(frozenset((c, nb)))
    return Grid(minx, miny, cell, nx, ny, searchable, grid.cell_area_m2, frozenset(blocked))


def snake(grid, by_columns=False):
    cells = []
    if by_columns:
        for i in range(grid.nx):
            col = [(i, j) for j in range(grid.ny) if grid.searchable[i, j]]
            cells += col if i % 2 == 0 else col[::-1]
    else:
        for j in range(grid.ny):
            row = [(i, j) for i in range(grid.nx) if grid.searchable[i, j]]
            cells += row if j % 2 == 0 else row[::-1]
    return CellRoute("snake", tuple(cells))


def check_path(site, grid, route, path):
    xy = path.xy()
    r_fly = path.min_turn_radius_m
    assert r_fly == site.scenario.aircraft.min_turn_radius_m
    # flyable at r_min at every corner
    radii = corner_fillet_radii(xy)
    assert radii.size == 0 or radii.min() >= r_fly * (1 - 1e-9), radii.min()
    # never inside a keep-out
    for a, b in zip(xy[:-1], xy[1:], strict=True):
        seg = LineString([a, b])
        for z in site.zones:
            assert seg.intersection(z.keep_out).length < 1e-6, z.name
    # starts and ends at the airport, phases in order
    assert math.dist(xy[0], site.airport_xy) < 1e-6
    assert math.dist(xy[-1], site.airport_xy) < 1e-6
    order = {Phase.TRANSIT_OUT: 0, Phase.SEARCH: 1, Phase.TRANSIT_HOME: 2}
    ranks = [order[p.phase] for p in path.points]
    assert ranks == sorted(ranks)
    assert ranks[0] == 0 and ranks[-1] == 2 and 1 in ranks
    # every route cell is searched
    line = search_polyline(path)
    r_s = site.scenario.aircraft.sensor_radius_m
    for c in set(route.cells):
        assert line.distance(Point(grid.center(c))) <= r_s, c


sites = st.builds(
    # r_min kept under the turn-size rule (2 r <= sqrt(area)) of build_path
    lambda w, h, r_s, ratio, step: (w, h, r_s, min(r_s * ratio, 0.45 * math.sqrt(w * h)), step),
    st.floats(2000, 7000),
    st.floats(2000, 7000),
    st.floats(300, 800),
    st.floats(0.2, 2.5),  # r_min / r_s: > 1 means lanes narrower than the turn diameter
    st.sampled_from([30.0, 40.0, 45.0]),
)


@settings(max_examples=30, deadline=None)
@given(sites, st.booleans())
def test_snake_without_zones(params, by_columns):
    w, h, r_s, r_min, step = params
    site = make_site(w, h, r_s, r_min, step_deg=step)
    grid = make_grid(site)
    route = snake(grid, by_columns)
    path = build_path(site, grid, route)
    check_path(site, grid, route, path)


zones = st.one_of(
    st.builds(
        lambda fx, fy, rad, m: ("c", fx, fy, rad, m),
        st.floats(0.2, 0.8),
        st.floats(0.2, 0.8),
        st.floats(200, 1000),
        st.floats(0, 200),
    ),
    st.builds(
        lambda fx, fy, a, b, m: ("r", fx, fy, max(a, b), min(a, b), m),
        st.floats(0.2, 0.8),
        st.floats(0.2, 0.8),
        st.floats(200, 2000),
        st.floats(100, 1000),
        st.floats(0, 200),
    ),
)


@settings(max_examples=30, deadline=None)
@given(sites, zones, st.booleans())
# the way out from the airport to a lane start just past a long zone's corner
@example(
    params=(2000.0, 2517.5403606788677, 300.0, 706.6026233134725, 30.0),
    zone=("r", 0.3929183959225341, 0.2, 2000.0, 656.0, 0.0),
    by_columns=True,
)
def test_snake_around_a_zone(params, zone, by_columns):
    w, h, r_s, r_min, step = params
    kind, fx, fy, *rest = zone
    site = make_site(w, h, r_s, r_min, [(kind, fx * w, fy * h, *rest)], step_deg=step)
    grid = make_grid(site)
    route = snake(grid, by_columns)
    assume(route.cells)
    # open problem: a cell centre (almost) on a keep-out's edge, or a lane
    # between two centres that grazes one (test_a_lane_grazing_a_keep_out_edge),
    # may leave no flyable way out; such routes are kept out of this property
    margin = r_min * (1 / math.cos(math.radians(step) / 2) - 1) + 1.0
    edge = site.zones[0].keep_out.exterior
    assume(all(edge.distance(Point(grid.center(c))) > margin for c in route.cells))
    assume(not _grazes_keep_out(site, grid, route, margin))
    path = build_path(site, grid, route)
    check_path(site, grid, route, path)


# (site params, zone as shares of the area) of the lane 15 m inside a keep-out
_GRAZED_15M = ((3797.0, 2143.0, 737.0, 1283.6419389767536, 45.0), ("c", 0.5, 0.5, 300.0, 50.0))


def _open_problem(reason: str):
    return pytest.mark.xfail(strict=True, raises=PlanningError, reason="open problem: " + reason)


@pytest.mark.parametrize(
    "params, zone, cells",
    [
        # found by test_snake_around_a_zone: r_min 1,248 m, a 414 x 200 m zone
        # whose keep-out's west edge lies 0.75 m west of the first column's centres
        pytest.param(
            (3325.0, 3121.0, 624.0, 1248.0, 30.0),
            ("r", 0.25, 0.5, 414.0, 200.0, 1.0),
            "snake by columns",
            marks=_open_problem(
                "the lane between two cell centres runs 0.75 m inside a keep-out's edge; "
                "the transit round it is refused, not flown"
            ),
            id="snake-0.75m-inside",
        ),
        # found by test_route_with_jumps_and_repeats (random, not derandomized):
        # r_min 1,284 m at 45 degree steps, a circle of 300 m with a 50 m margin
        # whose keep-out the lane between cells (0, 0) and (1, 0) passes 15.5 m
        # inside; one way it is flown round (below), out and back not
        pytest.param(
            *_GRAZED_15M,
            ((0, 0), (1, 0), (0, 0)),
            marks=_open_problem(
                "a lane 15 m inside a keep-out's edge flown there and back; the chords "
                "of the turn's return leg cut 8 m into it and the path is refused"
            ),
            id="there-and-back-15m-inside",
        ),
        pytest.param(*_GRAZED_15M, ((0, 0), (1, 0)), id="one-way-15m-inside"),
    ],
)
def test_a_lane_grazing_a_keep_out_edge(params, zone, cells):
    """Lanes between cell centres that graze a keep-out: build_path refuses
    the open problems with a one-line PlanningError naming the zone (the
    pipeline leaves the method out); when one flies round, strict xfail fails
    it, to be turned into a plain case."""
    w, h, r_s, r_min, step = params
    kind, fx, fy, *size = zone
    site = make_site(w, h, r_s, r_min, [(kind, fx * w, fy * h, *size)], step_deg=step)
    grid = make_grid(site)
    route = snake(grid, True) if cells == "snake by columns" else CellRoute("lane", cells)
    path = build_path(site, grid, route)
    check_path(site, grid, route, path)


def _grazes_keep_out(site, grid, route, margin: float) -> bool:
    """A lane between two of the route's cell centres passes within
    ``margin`` of the first zone's keep-out without crossing its core (the
    keep-out shrunk by ``margin``: a lane through that crosses the zone, not
    grazes it)."""
    keep_out = site.zones[0].keep_out
    core = keep_out.buffer(-margin)
    centres = [grid.center(c) for c in route.cells]
    return any(
        a != b
        and LineString([a, b]).distance(keep_out) <= margin
        and not LineString([a, b]).intersects(core)
        for a, b in zip(centres, centres[1:], strict=False)
    )


@settings(max_examples=20, deadline=None)
@given(sites, st.randoms(use_true_random=False))
def test_route_with_jumps_and_repeats(params, rnd):
    w, h, r_s, r_min, step = params
    site = make_site(w, h, r_s, r_min, [("c", w / 2, h / 2, 300, 50)], step_deg=step)
    grid = make_grid(site)
    # the open problem of test_snake_around_a_zone: a cell centre (almost) on
    # the keep-out's edge (1 m from it, with r_min 1,450 m, was found) may leave
    # no flyable way out; such cells are kept out of this property
    margin = r_min * (1 / math.cos(math.radians(step) / 2) - 1) + 1.0
    edge = site.zones[0].keep_out.exterior
    cells = [c for c in grid.searchable_cells() if edge.distance(Point(grid.center(c))) > margin]
    assume(cells)
    route = CellRoute("random", tuple(rnd.choice(cells) for _ in range(12)))
    # and a lane between two centres that grazes the keep-out, as there
    # (test_a_lane_grazing_a_keep_out_edge, found here)
    assume(not _grazes_keep_out(site, grid, route, margin))
    path = build_path(site, grid, route)
    check_path(site, grid, route, path)


def test_narrow_lanes_make_bulb_turns_and_sample_figures():
    site = make_site(8000, 6000, 500, 800)
    grid = make_grid(site)
    route = snake(grid)
    path = build_path(site, grid, route)
    check_path(site, grid, route, path)
    # 6 lanes of 7 km plus 5 bulbs, transits, and the runway legs (climb-out
    # and final, each flown out and back at most); waypoints only where the
    # heading changes
    ac, m = site.scenario.aircraft, site.scenario.mission
    approach_m = ac.transit_altitude_m / math.tan(math.radians(m.approach_slope_deg))
    climb_m = max(2 * ac.min_turn_radius_m, ac.transit_altitude_m / math.tan(math.radians(15)))
    runway_m = 2 * (approach_m + climb_m)
    assert path.length_m() < 6 * 7000 + 5 * 6000 + 2 * 6000 + runway_m
    assert len(path.points) < 80


def test_corner_fillet_radii_formula():
    # right angle with legs of 100 m: fillet 50 m; straight: inf
    r = corner_fillet_radii([(0, 0), (100, 0), (100, 100), (100, 300)])
    assert math.isclose(r[0], 50.0)
    assert math.isinf(r[1])
    assert corner_fillet_radii([(0, 0), (1, 0)]).size == 0


def test_cell_inside_a_zone_is_a_planning_error():
    site = make_site(4000, 4000, 500, 200, [("c", 1500, 1500, 700, 0)])
    grid = make_grid(site)
    with pytest.raises(PlanningError, match="inside no-fly zone"):
        build_path(site, grid, CellRoute("bad", ((0, 0), (1, 1))))


def test_cell_next_to_a_zone_turns_away_from_it():
    # (2500, 2500) is 7 m outside the keep-out; the way home crosses the zone
    site = make_site(4000, 4000, 500, 200, [("c", 2000, 2000, 700, 0)])
    grid = make_grid(site)
    route = CellRoute("near", ((0, 0), (2, 2)))
    check_path(site, grid, route, build_path(site, grid, route))


def test_a_one_cell_lane_centimetres_from_a_zone_is_flown_past(tmp_path):
    """The 10,000-cell UAV case: cell (68, 23)'s centre is 0.096 m outside the
    rotated rectangle, too close for any flight over it at any heading (the arcs' strips
    reach further), and a one-cell lane after another: the path passes it
    within reach instead, the way into it redone."""
    from bench.cases import Case

    site = localize(load_scenario(Case(10000, "uav", True).write(tmp_path)))
    grid = build_grid(site)
    centre = Point(grid.center((68, 23)))
    assert min(centre.distance(z.keep_out) for z in site.zones) == pytest.approx(0.096, abs=1e-3)
    route = CellRoute("pos-greedy", ((67, 22), (68, 23), (73, 25), (74, 25)))
    check_path(site, grid, route, build_path(site, grid, route))


def test_empty_route_is_a_planning_error():
    site = make_site(4000, 4000, 500, 200)
    with pytest.raises(PlanningError, match="no cells"):
        build_path(site, make_grid(site), CellRoute("none", ()))


def test_huge_turn_radius_is_a_planning_error():
    site = make_site(2000, 2000, 250, 20000)
    grid = make_grid(site)
    with pytest.raises(PlanningError, match="leave the area"):
        build_path(site, grid, snake(grid))


def _lane_blocked_by_a_big_circle(gap_m=2.0):
    """The bundled geojson_area geometry: cells 4 km apart, arcs at 639 m, and a
    6 km keep-out whose edge passes ``gap_m`` from cell (5, 3)'s centre, with a
    lane flown south onto that cell (heading into the zone) and the next lane
    starting on the far side of the zone."""
    a = (22000.0, 14000.0)  # centre of cell (5, 3)
    cx, cy = a[0] - 5838.0, a[1] - 1396.0
    for _ in range(3):  # move the circle until its polygon is gap_m from a
        site = make_site(40000, 28000, 2000, 600, [("c", cx, cy, 5000, 1000)], (-3000, -2000))
        d = site.zones[0].keep_out.exterior.distance(Point(a))
        n = math.dist(a, (cx, cy))
        cx, cy = cx + (a[0] - cx) / n * (d - gap_m), cy + (a[1] - cy) / n * (d - gap_m)
    return site, make_grid(site)


def test_lane_ending_at_the_edge_of_a_big_circle_turns_along_it():
    site, grid = _lane_blocked_by_a_big_circle()
    assert site.zones[0].keep_out.exterior.distance(Point(grid.center((5, 3)))) < 3.0
    route = CellRoute("edge", ((5, 6), (5, 5), (5, 4), (5, 3), (2, 3), (1, 3), (0, 3)))
    path = build_path(site, grid, route)
    check_path(site, grid, route, path)


def test_snake_past_a_big_circle():
    site, grid = _lane_blocked_by_a_big_circle()
    for by_columns in (False, True):
        route = snake(grid, by_columns)
        check_path(site, grid, route, build_path(site, grid, route))


@settings(max_examples=25, deadline=None)
@given(
    st.floats(300, 2000),  # r_s
    st.floats(0.2, 1.5),  # r_min / r_s
    st.floats(0.5, 3.0),  # circle radius / cell size
    st.floats(-0.6, 0.6),  # circle centre off the lane, in circle radii
    st.floats(-1.0, 1.0),  # circle centre off the area's middle, in cells
    st.floats(0.0, 0.3),  # margin / radius
    st.sampled_from([30.0, 40.0, 45.0]),
    st.booleans(),
)
def test_circle_across_a_lane(r_s, ratio, rad_cells, off_lane, off_mid, margin, step, by_columns):
    site, grid, route = _circle_across_a_lane(
        r_s, ratio, rad_cells, off_lane, off_mid, margin, step, by_columns
    )
    # the open problem of test_snake_around_a_zone (test_a_lane_end_on_a_keep_out_edge)
    r_min = r_s * ratio
    edge_m = r_min * (1 / math.cos(math.radians(step) / 2) - 1) + 1.0
    edge = site.zones[0].keep_out.exterior
    assume(all(edge.distance(Point(grid.center(c))) > edge_m for c in route.cells))
    check_path(site, grid, route, build_path(site, grid, route))


def _circle_across_a_lane(r_s, ratio, rad_cells, off_lane, off_mid, margin, step, by_columns):
    cell = 2 * r_s
    rad = rad_cells * cell
    n = math.ceil(2 * rad / cell) + 4  # room for the way round on every side
    lane_y = (n // 2 + 0.5) * cell
    zone = ("c", n * cell / 2 + off_mid * cell, lane_y + off_lane * rad, rad, margin * rad)
    site = make_site(n * cell, n * cell, r_s, r_s * ratio, [zone], (-cell, -cell), step)
    grid = make_grid(site)
    return site, grid, snake(grid, by_columns)


@pytest.mark.xfail(
    strict=True,
    raises=PlanningError,
    reason="open problem: a lane ends 0.23 m from a keep-out it heads into; no "
    "transit turns away from it at 252 m",
)
def test_a_lane_end_on_a_keep_out_edge():
    # found by test_circle_across_a_lane: r_s 300 m, r_min 244 m (planned at
    # 252 m), a circle of 1,061 m across a column of cells, the centre of the
    # cell before it 0.23 m outside the keep-out. build_path refuses it with a
    # one-line PlanningError (the pipeline leaves the method out); when it
    # flies round, strict xfail fails this test, to be turned into a plain one.
    site, grid, route = _circle_across_a_lane(
        300.0, 0.8125764670549644, 1.767578125, 0.0, 0.09765625, 0.15412896184464728, 30.0, True
    )
    edge = site.zones[0].keep_out.exterior
    assert min(edge.distance(Point(grid.center(c))) for c in route.cells) < 0.25
    check_path(site, grid, route, build_path(site, grid, route))


def _lane_end_site(gap_m, dx_m, radius_m=150.0, margin_m=0.0):
    """N-S lanes 300 m apart (r_s 150 m < r_min 220 m: bulb turns), the first
    ending at (150, 1050) m; a circle ``gap_m`` beyond its margin from that
    end's row, ``dx_m`` east of the lane."""
    cy = 1050.0 + gap_m + radius_m + margin_m
    zone = ("c", 150.0 + dx_m, cy, radius_m, margin_m)
    return make_site(1500, 1200, 150, 220, zones=[zone], airport=(750.0, -600.0))


def test_a_lane_end_beside_a_zone_is_pulled_back_to_give_its_turn_room():
    site = _lane_end_site(20.0, 150.0)
    grid = make_grid(site)
    route = snake(grid, by_columns=True)
    keep_out = site.zones[0].keep_out
    plain = build_path(site, grid, route)
    roomy = build_path(site, grid, route, zone_room_m=60.0)
    check_path(site, grid, route, plain)
    check_path(site, grid, route, roomy)
    end = Point(grid.center((0, 3)))  # the first lane's end, 20 m from the zone's row
    assert LineString(plain.xy()).distance(keep_out) < 60.0
    assert LineString(roomy.xy()).distance(keep_out) >= 60.0
    # the lane is shortened: it no longer reaches its end cell's centre, which
    # stays within the sensor's reach of the search path
    assert LineString(plain.xy()).distance(end) < 1e-6
    assert 1.0 < search_polyline(roomy).distance(end) <= 150.0


@settings(max_examples=10, deadline=None)
@given(
    st.floats(1.0, 80.0),
    st.floats(-400.0, 400.0),
    st.floats(20.0, 120.0),
    st.floats(80.0, 300.0),
    st.sampled_from([0.0, 30.0]),
    st.booleans(),
)
def test_room_beside_a_zone_never_brings_the_path_closer(gap, dx, room, radius, margin, by_columns):
    """With room asked for, every rule of the path still holds (no keep-out
    entered, corners flyable, every cell within r_s) and the path keeps the
    room from the zone, or at least the distance the plain path kept."""
    site = _lane_end_site(gap, dx, radius, margin)
    grid = make_grid(site)
    route = snake(grid, by_columns=by_columns)
    try:
        plain = build_path(site, grid, route)
    except PlanningError:
        assume(False)
    roomy = build_path(site, grid, route, zone_room_m=room)
    check_path(site, grid, route, roomy)
    keep_out = site.zones[0].keep_out
    plain_m = LineString(plain.xy()).distance(keep_out)
    assert LineString(roomy.xy()).distance(keep_out) >= min(room, plain_m) - 1e-6


def _plain_join_with_room(air, roomy, stations, i, radius_m, reach_m, far_m, joins, pull_max_m):
    """The join kept out of the room as its docstring says it is found: every
    combo in order of total pull, its transit asked, then whether the way on
    from a one-cell lane is clear; nothing skipped, nothing prepared."""
    from sarmission import path as P

    if roomy is None:
        return P._join(air, stations, i, radius_m, reach_m, far_m, joins)
    a0, b0 = stations[i][-1], stations[i + 1][0]
    onward = None
    if len(stations[i + 1]) == 1 and i + 2 < len(stations):
        onward = P._lane_starts(air, roomy, stations, i + 2, pull_max_m)
        onward = [q for _, q in onward if not roomy.contains(q.xy)]
    if not roomy.contains(a0.xy) and not roomy.contains(b0.xy):
        saved = (list(stations[i]), list(stations[i + 1]), list(joins[i - 1]) if i else None)
        try:
            pieces = P._join(roomy, stations, i, radius_m, reach_m, far_m, joins)
            if onward is None or P._leaves(roomy, stations[i + 1][0], onward, radius_m):
                return pieces
        except PlanningError:
            pass
        stations[i][:], stations[i + 1][:] = saved[0], saved[1]
        if saved[2] is not None:
            joins[i - 1] = saved[2]
    leads = P._pulled_ends(stations[i], True, pull_max_m) if i >= 1 else [(0.0, a0)]
    tails = P._lane_starts(air, roomy, stations, i + 1, pull_max_m)
    combos = sorted(((da + db, pa, pb) for da, pa in leads for db, pb in tails), key=lambda c: c[0])
    first = None
    for _, pa, pb in combos:
        if roomy.contains(pa.xy) or roomy.contains(pb.xy):
            continue
        try:
            pieces = roomy.transit(pa, pb, radius_m, last_resort=False)
        except PlanningError:
            continue
        if onward is not None and not any(_clear_transit(roomy, pb, q, radius_m) for q in onward):
            first = first or (pa, pb, pieces)
            continue
        first = (pa, pb, pieces)
        break
    if first is None:
        return P._join(air, stations, i, radius_m, reach_m, far_m, joins)
    stations[i][-1], stations[i + 1][0], pieces = first
    return pieces


def _clear_transit(air, a, b, radius_m):
    try:
        air.transit(a, b, radius_m, last_resort=False)
    except PlanningError:
        return False
    return True


@pytest.mark.parametrize("method", ["square", "classic-dp"])
def test_a_room_build_flies_the_joins_the_plain_search_finds(method, monkeypatch, tmp_path):
    """The joins kept out of the room skip combos that cannot be the answer
    and prepare transits in batches: the path is the one the plain search,
    every combo asked in order, gives (on the UAV bench case classic-dp's
    route has one-cell lanes beside the zones, whose way on is asked too)."""
    from bench.cases import Case
    from sarmission import path as P
    from sarmission.planners import get_planner

    file = Case(300, "uav", True).write(tmp_path)
    site = localize(load_scenario(file))
    grid = build_grid(site)
    route = get_planner(method).plan(site, grid)
    fast = build_path(localize(load_scenario(file)), grid, route, zone_room_m=50.0)
    monkeypatch.setattr(P, "_join_with_room", _plain_join_with_room)
    plain = build_path(localize(load_scenario(file)), grid, route, zone_room_m=50.0)
    assert len(fast.points) == len(plain.points)
    assert np.abs(fast.xy() - plain.xy()).max() <= 1e-6
    assert [p.phase for p in fast.points] == [p.phase for p in plain.points]


def test_scenario_objects_with_the_same_keep_outs_share_their_airspace():
    """The tracking stage rebuilds the path on copies of the scenario (other
    arcs, room beside the zones): with the same keep-outs and margin they fly
    the transits already found; other keep-outs or margins get their own."""
    from sarmission.path import path_airspace, room_airspace
    from sarmission.trackplan import with_arcs, with_zone_room

    site = localize(load_scenario("tests/data/uav_two_zones.toml"))
    mission = site.scenario.mission
    same = with_arcs(site, mission.turn_radius_factor, mission.heading_step_deg)
    assert same is not site
    assert path_airspace(same) is path_airspace(site)
    assert room_airspace(same, 30.0) is room_airspace(site, 30.0)
    assert room_airspace(site, 30.0) is not room_airspace(site, 50.0)
    assert path_airspace(with_arcs(site, 1.3, 15.0)) is not path_airspace(site)
    assert path_airspace(with_zone_room(site, 30.0)) is not path_airspace(site)
