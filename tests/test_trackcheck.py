import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point

from sarmission.trackcheck import (
    check_track,
    crosstrack_m,
    crosstrack_max_m,
    planned_xy,
    track_crosstrack_m,
    track_crosstrack_max_m,
    zone_intrusion,
)
from sarmission.types import CircleZone, LatLon, LocalZone
from tests.sites import KM, km_box, make_site

SITE = make_site(km_box(0, 0, 10, 10), (0.0, 0.0))

coord = st.floats(-5000, 5000)


def _densify(xy, step_m=5.0):
    out = [xy[0]]
    for a, b in zip(xy[:-1], xy[1:], strict=True):
        n = max(1, int(math.hypot(*(b - a)) / step_m))
        out += [a + (b - a) * k / n for k in range(1, n + 1)]
    return np.array(out)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(coord, coord), min_size=2, max_size=6, unique=True))
def test_a_track_on_the_plan_has_no_crosstrack_and_the_same_length(pts):
    planned = np.array(pts, float)
    track = _densify(planned)
    c = check_track(SITE, planned, track)
    assert c.crosstrack_max_m < 1e-6
    assert math.isclose(c.flown_length_m, c.planned_length_m, rel_tol=1e-9, abs_tol=1e-6)
    assert c.landing_distance_m < 1e-6


@settings(max_examples=30, deadline=None)
@given(
    st.floats(0, 2 * math.pi),
    st.floats(1.0, 300.0),
    st.sampled_from([-1.0, 1.0]),
)
def test_a_parallel_track_is_off_by_its_offset(heading, offset_m, side):
    u = np.array([math.cos(heading), math.sin(heading)])
    n = side * np.array([-u[1], u[0]])
    planned = np.array([[0.0, 0.0], 5000.0 * u])
    s = np.linspace(500.0, 4500.0, 200)[:, None]
    track = s * u + offset_m * n
    xt = crosstrack_m(planned, track)
    np.testing.assert_allclose(xt, offset_m, rtol=1e-9, atol=1e-6)
    c = check_track(SITE, planned, track)
    assert math.isclose(c.crosstrack_p95_m, offset_m, rel_tol=1e-9)
    assert math.isclose(c.landing_distance_m, math.hypot(500.0, offset_m), rel_tol=1e-9)


def _site_with_circle(radius_m):
    zone = Point(5 * KM, 5 * KM).buffer(radius_m, quad_segs=64)
    src = CircleZone("c", LatLon(0, 0), radius_m)
    site = make_site(km_box(0, 0, 10, 10), (0.0, 0.0))
    return type(site)(
        site.scenario, site.frame, site.area, site.airport_xy, (LocalZone("c", src, zone, zone),)
    )


@settings(max_examples=25, deadline=None)
@given(st.floats(100.0, 2000.0), st.floats(-0.9, 0.9))
def test_length_inside_a_zone_is_the_chord(radius_m, offset_share):
    site = _site_with_circle(radius_m)
    off = offset_share * radius_m
    track = np.column_stack([np.linspace(0, 10 * KM, 4001), np.full(4001, 5 * KM + off)])
    length, entries, depth = zone_intrusion(site, track)
    chord = 2 * math.sqrt(radius_m**2 - off**2)
    assert math.isclose(length, chord, rel_tol=2e-3)
    assert entries == 1
    assert math.isclose(depth, radius_m - abs(off), rel_tol=2e-3, abs_tol=3.0)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(2, 400))
def test_entries_and_depth_are_those_of_the_track_points_inside(seed, n):
    """A wandering track in and out of a zone: its entries and depth are
    what the points inside it give (each counted by shapely's own contains
    on a point object), vertices on the zone's edge included."""
    import shapely

    site = _site_with_circle(1500.0)
    rng = np.random.default_rng(seed)
    track = 5 * KM + np.cumsum(rng.normal(0.0, 400.0, (n, 2)), axis=0)
    ring = np.asarray(site.zones[0].keep_out.exterior.coords)
    track[rng.random(n) < 0.1] = ring[rng.integers(0, len(ring))]  # some exactly on the edge
    _, entries, depth = zone_intrusion(site, track)
    union = site.zones[0].keep_out
    inside = shapely.contains(union, shapely.points(track))
    want = int(np.count_nonzero(inside[1:] & ~inside[:-1]) + int(inside[0]))
    assert entries == want or (want == 0 and entries == 1)  # 1: a corner cut between points
    pts = [Point(p) for p, k in zip(track, inside, strict=True) if k]
    assert depth == (max(union.boundary.distance(q) for q in pts) if pts else 0.0)


def test_a_track_beside_a_zone_is_not_inside():
    site = _site_with_circle(500.0)
    track = np.column_stack([np.linspace(0, 10 * KM, 500), np.full(500, 5 * KM + 501.0)])
    assert zone_intrusion(site, track) == (0.0, 0, 0.0)


def test_planned_polyline_of_a_mission_runs_from_the_airport_back_to_it():
    from sarmission.pipeline import plan_scenario

    plan = plan_scenario("examples/uav_sitl.toml", "lanes")
    xy = planned_xy(plan.site, plan.results[0].missions[0])
    airport = np.array(plan.site.airport_xy)
    assert np.hypot(*(xy[0] - airport)) < 0.01 and np.hypot(*(xy[-1] - airport)) < 0.01
    assert len(xy) > 20


@settings(max_examples=40, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.integers(2, 400),
    st.integers(1, 3000),
    st.sampled_from([1.0, 20.0, 300.0, 5000.0]),
)
def test_the_largest_crosstrack_is_the_largest_of_every_points(seed, n_plan, n_track, spread_m):
    # crosstrack_max_m measures only the points whose bound could beat the
    # largest found: the same figure as measuring every point; each point as
    # GEOS measures it, near ones against the segments within their bound,
    # far ones (beyond a few segment lengths) to the tree's nearest segment
    import shapely
    from shapely.geometry import LineString

    rng = np.random.default_rng(seed)
    planned = np.cumsum(rng.normal(0.0, 200.0, (n_plan, 2)), axis=0)
    at = rng.integers(0, n_plan, n_track)  # the vertex each track point is near
    track = planned[at] + rng.normal(0.0, spread_m, (n_track, 2))
    xt = crosstrack_m(planned, track)
    assert crosstrack_max_m(planned, track) == float(xt.max())
    want = shapely.distance(LineString(planned), shapely.points(track))
    np.testing.assert_allclose(xt, want, rtol=1e-12, atol=1e-9)
    on_plan = rng.random(n_track) < 0.5
    assert track_crosstrack_max_m(planned, track, on_plan) == float(
        track_crosstrack_m(planned, track, on_plan).max()
    )
    # the points' own legs bound them instead of the tree's nearest, and so
    # does any segment: the same figure with the legs they were taken from,
    # and with legs at random
    for legs in (np.minimum(at, n_plan - 2), rng.integers(0, n_plan - 1, n_track)):
        assert crosstrack_max_m(planned, track, legs) == float(xt.max())
        assert track_crosstrack_max_m(planned, track, on_plan, legs) == float(
            track_crosstrack_m(planned, track, on_plan).max()
        )


def test_the_largest_crosstrack_of_a_predicted_uav_sortie():
    # a real case: a UAV sortie of bulb turns flown by the L1 model, most of
    # its points in turns (measured), the rest laid on the legs (0)
    from pathlib import Path

    from sarmission.grid import build_grid
    from sarmission.mission import build_missions
    from sarmission.path import build_path
    from sarmission.planners import get_planner
    from sarmission.scenario import load_scenario, localize
    from sarmission.tracking import L1Settings
    from sarmission.trackplan import _flight, mission_legs

    site = localize(load_scenario(Path(__file__).parent / "data" / "uav_two_zones.toml"))
    grid = build_grid(site)
    path = build_path(site, grid, get_planner("paper-dp").plan(site, grid))
    mission = build_missions(site, path)[0]
    xy, speeds = mission_legs(site, mission)
    for l1 in (L1Settings(8.0, wp_radius_m=30.0), L1Settings(17.0, wp_radius_m=90.0)):
        track = _flight(mission, xy, speeds, l1)
        assert track.settled.any() and not track.settled.all()
        full = track_crosstrack_m(xy, track.xy, track.settled)
        assert track_crosstrack_max_m(xy, track.xy, track.settled) == float(full.max()) > 10.0


def _crosstrack_and_peak_bytes(planned, track):
    """crosstrack_m and the most memory (bytes) traced while it ran."""
    import tracemalloc

    tracemalloc.start()
    try:
        xt = crosstrack_m(planned, track)
        return xt, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_a_track_far_off_a_dense_plan_is_measured_in_little_memory():
    # a 6,000-segment plan of 300 m lanes and a track 3 km beside it: every
    # point's bound box used to hold most of the segments, points x segments
    # pairs at once (a predicted track far off a 6,300-item UAV mission asked
    # for gigabytes); far points now go to the tree's nearest segment
    lanes = np.arange(3000) * 20.0
    planned = np.zeros((6000, 2))
    planned[0::2, 0] = planned[1::2, 0] = lanes
    planned[0::4, 1] = planned[3::4, 1] = 0.0
    planned[1::4, 1] = planned[2::4, 1] = 300.0
    track = np.c_[np.linspace(0.0, 60000.0, 40000), np.full(40000, 3300.0)]
    xt, peak = _crosstrack_and_peak_bytes(planned, track)
    assert peak < 100 * 2**20, peak
    inner = (track[:, 0] > 100) & (track[:, 0] < 59000)
    np.testing.assert_allclose(xt[inner], 3000.0, rtol=1e-4)  # within 10 m of a lane across


def test_a_track_along_a_plan_that_crosses_itself_densely_is_measured_in_little_memory():
    # 6,000 legs of 60 m folded into a 2 km square (a UAV mission of bulb
    # turns everywhere): a point's bound box met hundreds of segments, and
    # all the pairs were measured at once (12 GB for 40,000 points; a
    # 6,300-item paper-dp mission on bench/scenarios/uav_concave.toml asked
    # for more than 16 GB); now a chunk of about a million pairs at a time
    import shapely
    from shapely.geometry import LineString

    rng = np.random.default_rng(1)
    heading = np.cumsum(rng.normal(0.0, 0.6, 6000))
    planned = np.cumsum(60.0 * np.c_[np.cos(heading), np.sin(heading)], axis=0)
    planned = np.abs((planned + 1000.0) % 4000.0 - 2000.0)
    track = planned[rng.integers(0, len(planned), 10000)] + rng.normal(0.0, 150.0, (10000, 2))
    xt, peak = _crosstrack_and_peak_bytes(planned, track)
    assert peak < 150 * 2**20, peak
    want = shapely.distance(LineString(planned), shapely.points(track))
    np.testing.assert_allclose(xt, want, rtol=1e-12, atol=1e-9)
