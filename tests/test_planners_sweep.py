"""The sweep path planner: coverage of the searchable water, clearance, order, costs."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, Polygon

from sarmission.coverage import searchable_region
from sarmission.dubins import Pose, shortest_dubins
from sarmission.flown import flown_score, score_lines
from sarmission.grid import build_grid
from sarmission.lane_order import _exact, _lkh, cost_matrix, dubins_lengths, tour_cost
from sarmission.path import corner_fillet_radii, search_polyline
from sarmission.pipeline import plan_site
from sarmission.planners import get_planner
from sarmission.planners.sweep import SweepPlanner
from sarmission.scenario import load_scenario, localize
from sarmission.swaths import Swath, covering_lanes, strip_lanes, unswept
from sarmission.trackplan import with_arcs
from sarmission.types import Aircraft, PathPlanner, Phase, Planner
from tests.sites import KM, make_site

poses = st.tuples(st.floats(-3000, 3000), st.floats(-3000, 3000), st.floats(-math.pi, math.pi))


@settings(max_examples=60, deadline=None)
@given(poses, poses, st.floats(50, 800))
@example((0.0, 0.0, 1 / 3), (0.0, 0.0, 1 / 3), 50.0)  # the same pose: no turn, not a full circle
def test_vectorised_dubins_lengths_match_the_scalar_shortest_path(p, q, r):
    got = dubins_lengths(*(np.array(v) for v in (*p, *q)), r)
    want = shortest_dubins(Pose(*p), Pose(*q), r).length_m
    assert float(got) == pytest.approx(want, rel=1e-6, abs=1e-3)


@settings(max_examples=25, deadline=None)
@given(
    st.floats(0.6, 12.0),
    st.floats(0.6, 8.0),
    st.floats(0.0, math.pi),
    st.floats(0.3, 1.0),
)
def test_strip_lanes_cover_a_polygon_to_its_edges(w_km, h_km, angle, skew):
    r_s = 150.0
    poly = Polygon([(0, 0), (w_km * KM, 0), (skew * w_km * KM, h_km * KM), (0, h_km * KM)])
    lanes = strip_lanes(poly, angle, r_s, 0)
    left = unswept(poly, lanes, r_s * (1 + 1e-6))
    # only the buffers' polygonal approximation is left (quad_segs=8): a sliver
    assert left.area <= 1e-3 * poly.area
    across = [
        abs(-math.sin(angle) * w.a[0] + math.cos(angle) * w.a[1]) for w in lanes
    ]  # offsets of the lanes across the sweep
    gaps = np.diff(sorted(set(np.round(across, 6))))
    assert (gaps <= 2 * r_s + 1e-6).all()


def _uav_site(area: Polygon, zones, airport=(-1500.0, -1000.0)):
    site = make_site(area, airport, zones, r_s_m=150.0)
    ac = Aircraft(150.0, 220.0, 25.0, 30.0, 120.0, 150.0)
    sc = site.scenario
    from dataclasses import replace

    return replace(site, scenario=replace(sc, aircraft=ac))


areas = st.builds(
    lambda w, h, notch: Polygon(
        [
            (0, 0),
            (w, 0),
            (w, h),
            (0.6 * w, h),
            (0.6 * w, notch * h),
            (0.3 * w, notch * h),
            (0.3 * w, h),
            (0, h),
        ]
    ),
    st.floats(3000, 7000),
    st.floats(2000, 4000),
    st.floats(0.4, 0.8),
)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(areas, st.floats(0.2, 0.8), st.floats(0.2, 0.8), st.floats(150, 500))
def test_sweep_covers_reachable_water_and_never_enters_a_zone(area, fx, fy, zone_r):
    minx, miny, maxx, maxy = area.bounds
    centre = (minx + fx * (maxx - minx), miny + fy * 0.4 * (maxy - miny))
    zone = Point(centre).buffer(zone_r)
    site = _uav_site(area, [zone])
    plan = SweepPlanner().plan_path(site, None)
    xy = plan.path.xy()
    line = LineString(xy)
    assert line.intersection(zone).length < 1e-6
    assert corner_fillet_radii(xy).min() >= 220.0 * (1 - 1e-9)
    search = search_polyline(plan.path)
    region = searchable_region(site)
    left = region.difference(search.buffer(150.0 * 1.01, quad_segs=16))
    # what no turn at r_min can reach: water within r_min of the zone, beyond r_s of any lane
    hard = zone.buffer(220.0 + 150.0).intersection(region)
    # the plan is chosen by flown J, whose k2 = 5 prices water left (trimmed lane
    # ends, cusps, a lane no turn reaches) against the flight that would reach
    # it: a few per cent at most on these UAV cases
    assert left.difference(hard).area <= 0.04 * region.area
    assert left.area <= 0.06 * region.area


def test_lane_order_is_optimal_for_few_lanes_and_lkh_agrees():
    lanes = [Swath((0.0, y), (2000.0, y), 0, k) for k, y in enumerate(np.arange(6) * 300.0)]
    c = cost_matrix(lanes, (-1000.0, -1000.0), 220.0, None)
    exact = _exact(c, len(lanes))
    assert sorted(i for i, _ in exact) == list(range(6))
    lkh = _lkh(c, len(lanes), runs=3)
    assert tour_cost(c, lkh) == pytest.approx(tour_cost(c, exact), rel=1e-3)
    # lanes 300 m apart, turn diameter 440 m: a skip-lane order, at most one
    # bulb between neighbours (where the pattern turns back)
    pos = [i for i, _ in exact]
    steps = [abs(a - b) for a, b in zip(pos[:-1], pos[1:], strict=False)]
    assert steps.count(1) <= 1
    assert tour_cost(c, exact) < tour_cost(c, [(k, k % 2 == 1) for k in range(6)])
    # and lanes alternate direction, so each U-turn is a turn and not a loop
    dirs = [rev for _, rev in exact]
    assert all(a != b for a, b in zip(dirs[:-1], dirs[1:], strict=False))


def test_both_kinds_are_registered_and_meet_at_the_flight_path():
    assert isinstance(get_planner("sweep"), PathPlanner)
    assert isinstance(get_planner("paper-dp"), Planner)
    site = make_site(
        Polygon([(0, 0), (400 * KM, 0), (400 * KM, 400 * KM), (0, 400 * KM)]),
        (-100 * KM, -100 * KM),
    )
    plan = plan_site(site, ["paper-dp", "sweep"])
    dp, sweep = plan.results
    assert dp.kind == "cells" and sweep.kind == "path"
    assert sweep.route is None and sweep.score is None and sweep.grid_J is None
    assert dp.grid_J == dp.score.J
    assert sweep.plan_time_s > 0.0 and sweep.path_plan.lanes
    # the shared stage: missions, coverage and phases exactly as for a cell route
    assert sweep.missions and sweep.missions[0].items[0].command == 22
    phases = [p.phase for p in sweep.path.points]
    assert phases[0] is Phase.TRANSIT_OUT and phases[-1] is Phase.TRANSIT_HOME
    # judged by flown J: it flies the square better than the paper's DP, and the
    # water its trimmed lane ends leave (corners, where k2 prices it below the
    # flight that would reach it) stays a few per cent
    assert sweep.flown.J < dp.flown.J
    assert sweep.coverage.coverage_rate >= 0.97


def test_planner_names_by_kind_match_the_protocols():
    from sarmission.planners import planner_names

    assert set(planner_names("cells")) | set(planner_names("path")) == set(planner_names())
    assert all(isinstance(get_planner(n), PathPlanner) for n in planner_names("path"))
    assert not any(isinstance(get_planner(n), PathPlanner) for n in planner_names("cells"))
    assert "sweep" in planner_names("path")


def test_lane_costs_round_zones_are_the_same_by_dijkstra_as_by_floyd_warshall(monkeypatch):
    """Joins that a zone blocks pay the shortest way round it. Over many
    corners (a hundred zones' worth) the detours are found by a Dijkstra per
    lane end instead of Floyd-Warshall; both give the same costs."""
    import sarmission.lane_order as lane_order
    from sarmission.transit import TransitGraph

    zones = [Point(600.0 + 700.0 * k, 900.0 + 400.0 * (k % 2)).buffer(150.0) for k in range(4)]
    graph = TransitGraph(zones, clearance_m=30.0)
    lanes = [Swath((0.0, y), (3500.0, y), 0, k) for k, y in enumerate(np.arange(8) * 300.0)]
    floyd = cost_matrix(lanes, (-1000.0, -1000.0), 220.0, graph)
    monkeypatch.setattr(lane_order, "FLOYD_WARSHALL_MAX_CORNERS", 0)
    dijkstra = cost_matrix(lanes, (-1000.0, -1000.0), 220.0, graph)
    open_water = cost_matrix(lanes, (-1000.0, -1000.0), 220.0, None)
    assert (floyd > open_water + 1.0).sum() >= 8  # the zones do block joins
    np.testing.assert_allclose(dijkstra, floyd, rtol=1e-12, atol=1e-6)
    # the blocked pairs summed a block at a time: the same costs, bit for bit
    monkeypatch.setattr(lane_order, "DETOUR_BLOCK", 1)
    graph = TransitGraph(zones, clearance_m=30.0)  # nothing kept from the calls above
    assert np.array_equal(cost_matrix(lanes, (-1000.0, -1000.0), 220.0, graph), dijkstra)


def test_one_lane_fewer_only_where_the_gaps_cost_less_than_the_lane():
    r_s = 1852.0
    prices = (740.0, 5.0 / (2 * r_s), 1.0 / (2 * r_s))  # turn radius, k2 and k3 over k1
    rows = lambda lanes: len({w.row for w in lanes})  # noqa: E731
    # 30 km across at 2 r_s = 3.7 km: 9 lanes overlap by 0.37 km each, 8 leave 46 m gaps
    slightly_wide = Polygon([(0, 0), (20000, 0), (20000, 30000), (0, 30000)])
    assert rows(strip_lanes(slightly_wide, 0.0, r_s, 0)) == 9
    assert rows(strip_lanes(slightly_wide, 0.0, r_s, 0, prices)) == 8
    # 2.4 sweep widths: two lanes would leave 0.2 r_s-wide strips unswept at k2 = 5
    wide = Polygon([(0, 0), (20000, 0), (20000, 2.4 * 2 * r_s), (0, 2.4 * 2 * r_s)])
    assert rows(strip_lanes(wide, 0.0, r_s, 0, prices)) == 3


def test_trimmed_ends_stay_trimmed_only_where_a_neighbour_joins_them():
    from sarmission.planners.sweep import loose_ends_restored

    r_s = 1000.0
    full = [
        Swath((0.0, y), (10000.0, y), 0, k, 2 * r_s) for k, y in enumerate((0.0, 2000.0, 4000.0))
    ]
    cut = [Swath((r_s, w.a[1]), (10000.0 - r_s, w.b[1]), 0, w.row, 2 * r_s) for w in full]
    # boustrophedon: 0 east, 1 west, 2 east; joins at the east (0-1) and the west (1-2)
    flown = loose_ends_restored(cut, full, [(0, False), (1, True), (2, False)], r_s)
    assert flown[0].a == full[0].a and flown[0].b == cut[0].b  # start loose, east end joined
    assert flown[1].a == cut[1].a and flown[1].b == cut[1].b  # both ends joined
    assert flown[2].a == cut[2].a and flown[2].b == full[2].b  # west joined, last end loose
    # lanes 0 and 2 are 4 r_s apart, no neighbours: the ends of that join fly full length
    flown = loose_ends_restored(cut, full, [(0, False), (2, True), (1, False)], r_s)
    assert flown[0] == full[0] and flown[2].b == full[2].b
    assert flown[2].a == cut[2].a and flown[1].a == cut[1].a  # the west join 2-1 keeps them


PAPER_SECTION4 = Path(__file__).resolve().parents[1] / "examples/paper_section4.toml"


def test_trim_keeps_ends_a_zone_lies_ahead_of_and_trims_ends_beside_one():
    """paper_section4's rows, as the comb lays them (km): an end a zone lies
    ahead of keeps its place (the way round the zone beyond it sweeps nothing
    there), an end that only passes a zone's corner is trimmed like any other."""
    from shapely.ops import unary_union

    from sarmission.planners.sweep import trimmed

    site = localize(load_scenario(PAPER_SECTION4))
    zones = unary_union([z.keep_out for z in site.zones])
    r_s = site.scenario.aircraft.sensor_radius_m
    lanes = [
        # west end at the circle; east end at the band, 37 km past the rectangle's north corner
        Swath((-114.4 * KM, 0.0), (120.0 * KM, 0.0), 1, 2, 2 * r_s),
        # west end at the area's edge, east end into the rectangle's west corner
        Swath((-200.0 * KM, -80.0 * KM), (5.0 * KM, -80.0 * KM), 1, 1, 2 * r_s),
    ]
    row0, row80 = trimmed(site, lanes, r_s, zones)
    assert row0.a == lanes[0].a  # the circle ahead: kept
    assert row0.b == pytest.approx((120.0 * KM - r_s, 0.0))  # the rectangle beside: trimmed
    assert row80.a == pytest.approx((-200.0 * KM + r_s, -80.0 * KM))  # the area's edge
    assert row80.b == lanes[1].b  # the rectangle ahead: kept


def test_sweep_on_paper_section4_below_the_best_grid_route():
    """The comb (four rows, a band down the east side, the bottom row back to
    the south-west corner) with its rows trimmed at the band: flown J 1.5594,
    under optimised's 1.5776 (it was 1.6053 while the rows' ends beside the
    rectangle were left untrimmed and their turns swept the band again)."""
    site = localize(load_scenario(PAPER_SECTION4))
    plan = SweepPlanner().plan_path(site, build_grid(site))
    assert flown_score(site, plan.path).J < 1.5776


def _runway_site(heading_deg):
    from dataclasses import replace

    site = _uav_site(Polygon([(0, 0), (2000, 0), (2000, 1200), (0, 1200)]), [], (-800.0, -600.0))
    return replace(site, scenario=replace(site.scenario, runway_heading_deg=heading_deg))


@pytest.mark.parametrize("heading_deg", [None, 90.0, 250.0])
def test_lane_order_prices_the_runway_legs_the_path_flies(heading_deg):
    """Take-off (airport, climb fix, turn onto the lane) and landing (lane end,
    approach fix, final) cost in the lane order what path.airport_legs flies."""
    from sarmission.lane_order import end_poses
    from sarmission.path import _settings, airport_legs, plan_radius_m
    from sarmission.planners.sweep import airport_legs_for
    from sarmission.transit import Airspace

    site = _runway_site(heading_deg)
    fly_r, step = _settings(site)
    radius = plan_radius_m(fly_r, step)
    air = Airspace([], inner_margin_m=radius - fly_r)
    lanes = [Swath((300.0, y), (1700.0, y), 0, k) for k, y in enumerate((150.0, 450.0, 750.0))]
    legs = airport_legs_for(site, air, lanes, fly_r, radius, step, lanes[1].b)
    c = cost_matrix(lanes, site.airport_xy, radius, None, legs=legs)
    xy, h_in = end_poses(lanes)
    for k, (p, h) in enumerate(zip(xy, h_in, strict=True)):
        end = Pose(float(p[0]), float(p[1]), float(h) + math.pi)
        # a tour ending at lane 1's b end takes off on that end's runway
        out, _ = airport_legs(
            site, air, Pose(*p, float(h)), Pose(*lanes[1].b, 0.0), fly_r, radius, step
        )
        _, home = airport_legs(site, air, Pose(*p, float(h)), end, fly_r, radius, step)
        assert c[0, 1 + k] == pytest.approx(sum(q.length_m for q in out), rel=1e-6)
        assert c[1 + k, 0] == pytest.approx(sum(q.length_m for q in home), rel=1e-6)
    if heading_deg is not None:  # a given runway: take-off and landing differ
        assert np.abs(c[0, 1:] - c[1:, 0]).max() > radius


def test_lkh_agrees_with_the_exact_order_when_take_off_and_landing_cost_differently():
    rng = np.random.default_rng(3)
    lanes = [Swath((0.0, y), (2000.0, y), 0, k) for k, y in enumerate(np.arange(7) * 300.0)]
    c = cost_matrix(lanes, (-1000.0, -1000.0), 220.0, None)
    c[0, 1:] = rng.uniform(0.0, 6000.0, 14)  # take-off
    c[1:, 0] = rng.uniform(0.0, 6000.0, 14)  # landing
    exact = _exact(c, len(lanes))
    lkh = _lkh(c, len(lanes), runs=3)
    assert tour_cost(c, lkh) == pytest.approx(tour_cost(c, exact), rel=1e-3)
    # read from take-off to landing: the reversed tour costs differently
    back = [(i, not r) for i, r in reversed(exact)]
    assert tour_cost(c, back) != pytest.approx(tour_cost(c, exact), rel=1e-6)


@pytest.mark.parametrize("lanes_n", [20, 77, 157, 200])
def test_lkh_with_capped_trials_is_elkai_below_the_cap_and_a_tour_above(lanes_n):
    """The solver call gives elkai's own tour where the trials are not capped
    (up to about 78 lanes) and above it still a tour that keeps every lane
    edge and costs within 1 % of elkai's uncapped one."""
    import elkai

    from sarmission.lane_order import _solve_tsp, max_trials

    rng = np.random.default_rng(lanes_n)
    lanes = [
        Swath((0.0, y), (float(rng.uniform(1500.0, 2500.0)), y), 0, k)
        for k, y in enumerate(np.arange(lanes_n) * 300.0)
    ]
    c = cost_matrix(lanes, (-1000.0, -1000.0), 220.0, None)
    order = _lkh(c, lanes_n, runs=1)
    assert sorted(i for i, _ in order) == list(range(lanes_n))
    q = np.rint(c / c.max() * 4000).astype(np.int64)
    q = q + q.T  # symmetric, integer
    np.fill_diagonal(q, 0)
    ours = _solve_tsp(q, 1)
    theirs = list(elkai.DistanceMatrix(q.tolist()).solve_tsp(runs=1)[:-1])
    assert sorted(ours) == list(range(len(q)))

    def cost(t):
        return int(q[t, np.roll(t, -1)].sum())

    if max_trials(len(q)) == len(q):
        assert ours == theirs
    else:
        assert max_trials(len(q)) < len(q)
        assert cost(ours) <= 1.01 * cost(theirs)


SWEEP_REFERENCE = Path(__file__).resolve().parent / "data/sweep_reference.json"


@pytest.mark.parametrize("case", ["own", "1.3x-15deg"])
def test_same_plan_as_the_stored_reference(case):
    """The planner's output on examples/geojson_area.toml (15 lanes round two
    zones) at two arc settings, as tests/make_sweep_reference.py stored it
    before the planner was made fast: the same vertices to 1e-6 m, phases,
    lanes, notes and flown J, so a later speed-up cannot change the plan."""
    ref = json.loads(SWEEP_REFERENCE.read_text())
    want = ref["cases"][case]
    site = localize(load_scenario(SWEEP_REFERENCE.parents[2] / ref["file"]))
    tuned = site if want["arcs"] is None else with_arcs(site, *want["arcs"])
    plan = SweepPlanner().plan_path(tuned, build_grid(site))
    assert plan.notes == want["notes"]
    xy = plan.path.xy()
    assert xy.shape == np.asarray(want["xy"]).shape
    np.testing.assert_allclose(xy, want["xy"], rtol=0.0, atol=1e-6)
    assert [p.phase.value for p in plan.path.points] == want["phases"]
    np.testing.assert_allclose(
        np.asarray(plan.lanes, dtype=float), want["lanes"], rtol=0.0, atol=1e-6
    )
    assert flown_score(site, plan.path).J == pytest.approx(want["flown_J"], rel=1e-12)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(-4000.0, 4000.0), st.floats(-4000.0, 4000.0)), min_size=3, max_size=9
    ),
    st.floats(0.0, math.pi),
)
def test_covering_lanes_sweep_a_pocket_whole_and_no_longer_than_strip_lanes(pts, angle):
    """Every point of the pocket is within r_s of a covering lane (the lane's
    capsule holds its convex hull's corners, so the whole hull), and where one
    strip does, the lane is no longer than :func:`strip_lanes`' at that angle,
    which shortens its ends by the worst case across the strip."""
    poly = Polygon(pts).convex_hull
    if not isinstance(poly, Polygon) or poly.area < 1.0:
        return
    r_s = 900.0
    lanes = covering_lanes(poly, angle, r_s, 0)
    sweeps = [
        (LineString([w.a, w.b]) if w.a != w.b else Point(w.a)).buffer(r_s * (1 + 1e-6), 64)
        for w in lanes
    ]
    from shapely.ops import unary_union

    assert poly.difference(unary_union(sweeps)).area <= 1e-4 * poly.area
    if len(lanes) == 1:
        (strip,) = strip_lanes(poly, angle, r_s, 0) or [None]
        if strip is not None:
            assert lanes[0].length_m <= strip.length_m + 1e-6


def test_a_wedge_is_covered_by_a_lane_shorter_than_the_strip_rule():
    """A wedge 30 km long and 12 km wide at its base, swept along its axis: its
    tip lies on the lane's line, so the lane may stop r_s short of it; the
    strip rule stops only sqrt(r_s^2 - (d/2)^2) = 5.29 km short of the tip and
    flies 2.7 km farther."""
    r_s = 8000.0
    wedge = Polygon([(0.0, -6000.0), (30000.0, 0.0), (0.0, 6000.0)])
    (lane,) = covering_lanes(wedge, 0.0, r_s, 0)
    (strip,) = strip_lanes(wedge, 0.0, r_s, 0)
    e = math.sqrt(r_s**2 - 6000.0**2)
    assert strip.length_m == pytest.approx(30000.0 - 2 * e)
    assert lane.length_m == pytest.approx(30000.0 - r_s - e)
    swept = LineString([lane.a, lane.b]).buffer(r_s * 1.000001, 64)
    assert wedge.difference(swept).area < 1.0


def test_pass_raster_pockets_are_the_separate_unswept_patches():
    """Two lanes far apart over a strip leave the water between them and at
    both ends unswept: the raster's pockets are those patches, each holding its
    lattice points, largest first, and together about the unswept area."""
    site = make_site(
        Polygon([(0, 0), (40 * KM, 0), (40 * KM, 10 * KM), (0, 10 * KM)]),
        (-5 * KM, 0.0),
        [],
        r_s_m=2 * KM,
    )
    r_s = site.scenario.aircraft.sensor_radius_m
    lines = [
        np.array([[10 * KM, -KM], [10 * KM, 11 * KM]]),
        np.array([[30 * KM, -KM], [30 * KM, 11 * KM]]),
    ]
    score = score_lines(site, lines, 24 * KM)
    mask = score.raster.passes == 0
    pockets = score.raster.pockets(mask)
    assert len(pockets) == 3  # west end, between the lanes, east end
    assert pockets[0].area >= pockets[1].area >= pockets[2].area
    points = shapely.points(score.raster.points_xy(mask))
    assert all(any(p.covers(q) for p in pockets) for q in points)
    # boxes 1.5 spacings across round the points: the patches, a little grown
    assert sum(p.area for p in pockets) == pytest.approx(score.missed_area_m2, rel=0.1)
    assert pockets[0].bounds[0] == pytest.approx(10 * KM + r_s, abs=score.raster.spacing_m)


def test_sweeping_what_the_flown_path_missed_lowers_flown_j_on_paper_section4(monkeypatch):
    """On the paper's section 4 the chosen plan leaves a wedge west of the
    circular zone unswept; the planner adds a lane for it because flown J
    drops, and never keeps a fill that raises it (without the fill: the plan
    before)."""
    import sarmission.planners.sweep as sweep

    site = localize(
        load_scenario(Path(__file__).resolve().parents[1] / "examples/paper_section4.toml")
    )
    filled = SweepPlanner().plan_path(site)
    monkeypatch.setattr(sweep, "MAX_FILL_ROUNDS", 0)
    plain = SweepPlanner().plan_path(site)
    assert "added where the flown path left water unswept" in filled.notes
    assert "added" not in plain.notes
    j_filled, j_plain = flown_score(site, filled.path), flown_score(site, plain.path)
    assert j_filled.J < j_plain.J - 0.005
    assert j_filled.missed_rate < j_plain.missed_rate


def _turning_rad(xy: np.ndarray) -> float:
    """Total absolute heading change along a polyline."""
    d = np.diff(xy, axis=0)
    d = d[np.hypot(*d.T) > 1e-9]
    h = np.arctan2(d[:, 1], d[:, 0])
    return float(np.abs(np.angle(np.exp(1j * np.diff(h)))).sum())


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(-600.0, 600.0), st.floats(150.0, 450.0), st.floats(0.0, math.pi / 2))
def test_a_row_a_zone_cuts_is_one_lane_flown_round_it_without_a_loop(offset, half, angle):
    """A row cut in two by a square zone (of any size and turn, anywhere across
    the row) becomes one lane with one gap where the way round costs less
    than the two turns the split would; flown, the way round keeps out of the
    zone, turns no tighter than r_min, makes no loop (turns less than a full
    circle) and leaves the row no later than needed for that."""
    from shapely import affinity

    from sarmission.planners.sweep import rows_passing_zones
    from sarmission.swaths import clip_to_free, turn_cost_m
    from sarmission.transit import Airspace

    zone = affinity.rotate(
        Polygon([(-half, -half), (half, -half), (half, half), (-half, half)]),
        angle,
        use_radians=True,
    )
    zone = affinity.translate(zone, 3000.0, offset)
    air = Airspace([zone])
    row = [Swath((0.0, 0.0), (6000.0, 0.0), 0, 0, 300.0)]
    pieces = clip_to_free(row, zone.buffer(1.0))
    if len(pieces) != 2:  # the zone misses or only grazes the row
        return
    (lane,) = rows_passing_zones(air, pieces, 220.0) or [None]
    if lane is None or not lane.gaps:
        return  # not worth it here: the two turns cost less
    assert lane.a == pieces[0].a and lane.b == pieces[1].b and len(lane.gaps) == 1
    leave, rejoin = lane.gaps[0]
    way = air.transit(Pose(*leave, 0.0), Pose(*rejoin, 0.0), 220.0, last_resort=False)
    pts = np.array([p.pose_at(s).xy for p in way for s in np.linspace(0.0, p.length_m, 24)])
    assert LineString(pts).intersection(zone).length < 1e-6
    assert _turning_rad(pts) < 2.0 * math.pi
    extra = sum(p.length_m for p in way) - math.dist(leave, rejoin)
    assert extra < 2.0 * turn_cost_m(220.0, 300.0)
    assert leave[0] <= pieces[0].b[0] + 1e-6 and rejoin[0] >= pieces[1].a[0] - 1e-6


def test_rows_passing_the_zones_beat_the_cell_routes_on_the_uav_case():
    """tests/data/uav_two_zones (r_min 220 m > r_s 150 m, a circle and a
    rectangle): with the rows cut by a zone joined round it, sweep flies
    fewer lanes and beats the cell-route lanes planner on flown J (before,
    its pieces' ends turned beside the zones in loops: 1.46 against 1.32)."""
    site = localize(load_scenario(Path(__file__).resolve().parent / "data/uav_two_zones.toml"))
    grid = build_grid(site)
    sweep = SweepPlanner().plan_path(site, grid)
    lanes = plan_site(site, ["lanes"]).results[0]
    assert "rows passing the zones" in sweep.notes
    xy = sweep.path.xy()
    line = LineString(xy)
    assert all(line.intersection(z.keep_out).length < 1e-6 for z in site.zones)
    assert corner_fillet_radii(xy).min() >= 220.0 * (1 - 1e-9)
    assert flown_score(site, sweep.path).J < lanes.flown.J


@pytest.mark.parametrize("name", ["gen07", "gen21"])
def test_written_sweep_beats_the_creeping_line_where_a_runner_up_set_wins(name):
    """bench_flown's gen07 (concave, one zone beside the area, r_min 0.7 r_s)
    and gen21 (concave 4 km star): the lane set that wins once its short
    looping lane is left out came 6-7 % behind the best at the first trims,
    beyond the best two that got the leave-out (creeping-line flew 1.8536
    and 2.3710 against sweep's 1.8759 and 2.3741). Every set within 10 % of
    the best now gets it: the written missions' flown J beat the pattern's."""
    from bench.bench_flown import load

    site = load(name, 30)
    sweep, creeping = plan_site(site, ["sweep", "creeping-line"]).results
    assert sweep.flown.J < creeping.flown.J
    xy = sweep.path.xy()
    line = LineString(xy)
    assert all(line.intersection(z.keep_out).length < 1e-6 for z in site.zones)
