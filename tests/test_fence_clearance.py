"""Fence clearance the autopilot agrees with: every flown leg keeps the
tolerance from every fence by ArduPilot's spherical distances and on the
ellipsoid, on every example and on generated scenarios; the fence still
covers its zone by both."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from pyproj import Geod

from sarmission.errors import PlanningError
from sarmission.fence_clearance import (
    ARDUPILOT,
    ELLIPSOID,
    ardupilot_distance_m,
    ardupilot_ne_m,
    clearance_m,
    mission_clearances,
    tolerance_m,
)
from sarmission.pipeline import plan_scenario, plan_site
from sarmission.scenario import localize, parse_scenario
from sarmission.types import FenceCircle, LatLon, MissionSettings

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.toml"))
GEOD = Geod(ellps="WGS84")
R_ARDUPILOT = 6_378_100.0


def test_ardupilot_distances_are_on_its_sphere():
    a = LatLon(50.0, -5.0)
    # north: dlat x R; east: dlon x R x cos(mean latitude) (Location.cpp)
    d = float(ardupilot_distance_m(a, 50.01, -5.0))
    assert d == pytest.approx(math.radians(0.01) * R_ARDUPILOT, rel=1e-6)
    n, e = ardupilot_ne_m(a, np.array([50.0]), np.array([-4.99]))
    assert n[0] == 0 and e[0] == pytest.approx(
        math.radians(0.01) * R_ARDUPILOT * math.cos(math.radians(50.0)), rel=1e-6
    )
    # the case: 2.3 m outside a 6,000 m circle on WGS84 east of the
    # centre at 50 N is inside it by ArduPilot's sphere
    lon, lat, _ = GEOD.fwd(-5.0, 50.0, 90.0, 6002.3)
    gap = clearance_m(FenceCircle(a, 6000.0), a, lat, lon)
    assert gap[ELLIPSOID][0] == pytest.approx(2.3, abs=0.01)
    assert gap[ARDUPILOT][0] < -8.0


def test_tolerance_grows_with_the_distance_from_home():
    s = MissionSettings()
    assert tolerance_m(s, 0.0) == 25.0
    assert tolerance_m(s, 400_000.0) == pytest.approx(225.0)


def _all_clear(plan) -> list[str]:
    bad = []
    for r in plan.results:
        for m in r.missions:
            for c in mission_clearances(plan.site, m):
                if not c.ok:
                    bad.append(f"{r.method} fence {c.zone} {c.model}: {c.clearance_m:.1f} m")
    return bad


def _fences_cover_their_zones(plan) -> None:
    from sarmission.fence_clearance import _zone_edge_latlon

    site = plan.site
    fence = plan.results[0].missions[0].fence
    assert len(fence) == len(site.zones)
    for zone, shape in zip(site.zones, fence, strict=True):
        lat, lon = _zone_edge_latlon(site.frame, zone)
        for model, gap in clearance_m(shape, site.scenario.airport, lat, lon).items():
            assert gap.max() <= 1e-6, f"{zone.name}: the {model} fence misses the zone"


@pytest.mark.parametrize("example", EXAMPLES, ids=lambda p: p.stem)
def test_every_example_keeps_the_tolerance_by_both_models(example):
    plan = plan_scenario(example, "paper-dp,lanes")
    assert _all_clear(plan) == []
    if plan.site.zones:
        _fences_cover_their_zones(plan)
        # the fence is not the keep-out: the path may touch the keep-out, never the fence
        for r in plan.results:
            gaps = [c.clearance_m for m in r.missions for c in mission_clearances(plan.site, m)]
            assert min(gaps, default=math.inf) >= plan.site.scenario.mission.fence_tolerance_m


def _scenario(lat0, lon0, side_km, zone_kind, zone_fx, zone_fy, zone_km, margin_m, tol_m):
    zone = {"name": "z", "margin_m": margin_m}
    cx, cy = 300 + zone_fx * side_km, 300 + zone_fy * side_km
    if zone_kind == "circle":
        zone |= {"kind": "circle", "center_xy_km": [cx, cy], "radius_km": zone_km}
    else:
        zone |= {
            "kind": "rectangle",
            "center_xy_km": [cx, cy],
            "length_km": zone_km * 2,
            "width_km": zone_km,
            "angle_deg": 25,
        }
    return {
        "name": "generated",
        "frame": {"origin": {"lat_deg": lat0, "lon_deg": lon0}, "origin_xy_km": [300, 300]},
        "airport": {"xy_km": [300 - side_km / 3, 300 - side_km / 4]},
        "area": {
            "xy_km": [
                [300, 300],
                [300 + side_km, 300],
                [300 + side_km, 300 + side_km],
                [300, 300 + side_km],
            ]
        },
        "zones": [zone],
        "aircraft": {
            "sensor_radius_km": side_km / 10,
            "min_turn_radius_km": side_km / 40,
            "search_speed_mps": 50,
            "transit_speed_mps": 60,
            "search_altitude_m": 300,
        },
        "mission": {"fence_tolerance_m": tol_m},
    }


@settings(
    max_examples=8,
    deadline=None,
    suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow],
)
@given(
    lat0=st.floats(-65, 65),
    lon0=st.floats(-179, 179),
    side_km=st.floats(20, 400),
    zone_kind=st.sampled_from(["circle", "rectangle"]),
    zone_fx=st.floats(0.3, 0.7),
    zone_fy=st.floats(0.3, 0.7),
    zone_frac=st.floats(0.04, 0.12),
    margin_frac=st.floats(0.0, 0.02),
    tol_m=st.sampled_from([0.0, 25.0, 100.0]),
)
def test_generated_scenarios_keep_the_tolerance_by_both_models(
    lat0, lon0, side_km, zone_kind, zone_fx, zone_fy, zone_frac, margin_frac, tol_m
):
    data = _scenario(
        lat0,
        lon0,
        side_km,
        zone_kind,
        zone_fx,
        zone_fy,
        zone_frac * side_km,
        margin_frac * side_km * 1000,
        tol_m,
    )
    site = localize(parse_scenario(data, ROOT))
    try:
        plan = plan_site(site, ["lanes"])
    except PlanningError as exc:
        # a fence breach is a failure; an unplannable geometry is not this test's
        assert "fence" not in str(exc), exc
        assume(False)
    assert _all_clear(plan) == []
    _fences_cover_their_zones(plan)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([10.0, 300.0, 3000.0, 30000.0]))
def test_polygon_gaps_and_samples_are_shapelys_and_linspaces(seed, spread_m):
    # the gap is measured without a shapely point per sample and the samples
    # laid without a loop per leg: the same figures as shapely's distance and
    # np.linspace per leg
    import shapely
    from shapely import affinity
    from shapely.geometry import Polygon, box

    from sarmission.fence_clearance import KEEP_REACHES, SAMPLE_M, _polygon_gap, _samples

    rng = np.random.default_rng(seed)
    fence = affinity.rotate(box(-3000.0, -1200.0, 3000.0, 1200.0), rng.uniform(0, 90))
    fence = fence.buffer(400.0, join_style="mitre") if seed % 2 else fence
    fence = affinity.translate(fence, *rng.uniform(-1e5, 1e5, 2))
    poly = Polygon(fence.exterior.coords) if seed % 3 else fence.buffer(50.0, quad_segs=8)
    c = np.asarray(poly.centroid.coords[0])
    x, y = (c + rng.normal(0.0, spread_m, (5000, 2))).T
    ring = np.asarray(poly.exterior.coords)
    on_edges = ring[:-1] + (ring[1:] - ring[:-1]) * rng.random((len(ring) - 1, 1))
    x, y = np.r_[x, ring[:, 0], on_edges[:, 0]], np.r_[y, ring[:, 1], on_edges[:, 1]]
    d = shapely.distance(poly.exterior, shapely.points(x, y))
    want = np.where(shapely.contains_xy(poly, x, y), -d, d)
    assert np.array_equal(_polygon_gap(poly, x, y), want)

    xy = c + np.cumsum(rng.normal(0.0, spread_m / 3.0, (300, 2)), axis=0)
    xy[5:8] = xy[4]  # legs of no length
    legs = shapely.linestrings(np.stack([xy[:-1], xy[1:]], axis=1))
    close = shapely.dwithin(legs, poly, 0.5 * spread_m)
    want = [
        a
        + (b - a)
        * np.linspace(0.0, 1.0, max(1, math.ceil(math.dist(a, b) / SAMPLE_M)) + 1)[:, None]
        for a, b, hit in zip(xy[:-1], xy[1:], close, strict=True)
        if hit
    ]
    got = _samples(xy, poly, 0.5 * spread_m)
    every = np.vstack(want) if want else np.zeros((0, 2))
    # of those, in order, what lies near the fence: every sample within
    # KEEP_REACHES reaches of it (less the buffer's chords), none beyond it
    # but a step
    reach = KEEP_REACHES * 0.5 * spread_m
    kept = {tuple(p) for p in got}
    in_got = np.array([tuple(p) in kept for p in every], dtype=bool)
    assert np.array_equal(got, every[in_got])
    far = shapely.distance(poly, shapely.points(every))
    assert in_got[far <= 0.99 * reach].all()
    assert (far[in_got] <= reach + 2 * SAMPLE_M).all()


def test_clearances_are_those_of_legs_sampled_end_to_end(monkeypatch):
    """A leg is sampled only near the fence: the worst clearance per fence
    and model is the same figure at the same point as sampling every leg
    from end to end (a long lane ending at a zone; the examples with zones)."""
    import dataclasses

    import sarmission.fence_clearance as fc

    def clearances(plans):
        return [
            dataclasses.astuple(c)
            for plan in plans
            for r in plan.results
            for m in r.missions
            for c in fc.mission_clearances(plan.site, m)
        ]

    data = _scenario(48.0, -4.0, 400.0, "rectangle", 0.5, 0.5, 40.0, 2000.0, 25.0)
    data["aircraft"] |= {"sensor_radius_km": 10.0, "min_turn_radius_km": 2.0}
    plans = [plan_site(localize(parse_scenario(data, ROOT)), ["lanes"])]
    plans += [plan_scenario(e, "lanes") for e in EXAMPLES if "zones" in e.read_text()]
    near = clearances(plans)
    calls = []
    samples = fc._samples
    monkeypatch.setattr(fc, "_samples", lambda *a: calls.append(len(samples(*a))) or samples(*a))
    near_counts = (clearances(plans), list(calls))[1]
    monkeypatch.setattr(fc, "KEEP_REACHES", 1e9)
    calls.clear()
    assert clearances(plans) == near
    assert len(near) > 4 and sum(near_counts) < 0.5 * sum(calls)
