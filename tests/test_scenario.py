"""Scenario files: examples, the paper's geometry, every refusal, GeoJSON."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

from sarmission.errors import ScenarioError
from sarmission.scenario import (
    MAX_FRAME_RADIUS_M,
    circumscribed_circle,
    load_scenario,
    localize,
    outer_buffer,
    parse_scenario,
    rectangle_polygon,
    scenario_geojson,
)
from sarmission.types import (
    Aircraft,
    CircleZone,
    Firmware,
    LatLon,
    PolygonZone,
    RectangleZone,
    Scenario,
)
from sarmission.units import KNOT_MPS, turn_radius_m

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
KM = 1000.0


def _paper() -> Scenario:
    return load_scenario(EXAMPLES / "paper_section4.toml")


# A small valid scenario as a parsed table; each bad-input test breaks one thing.
BASE = {
    "name": "base",
    "frame": {"origin": {"lat_deg": 13.0, "lon_deg": 116.5}, "origin_xy_km": [500, 500]},
    "airport": {"xy_km": [200, 20]},
    "area": {"xy_km": [[300, 300], [700, 300], [700, 700], [300, 700]]},
    "zones": [
        {"kind": "circle", "center_xy_km": [350, 550], "radius_km": 60},
        {
            "kind": "rectangle",
            "center_xy_km": [560, 430],
            "length_km": 100,
            "width_km": 70,
            "angle_deg": 30,
        },
    ],
    "aircraft": {
        "sensor_radius_km": 40,
        "min_turn_radius_km": 3,
        "search_speed_kmh": 350,
        "transit_speed_kmh": 450,
        "search_altitude_m": 400,
    },
}

GEO_BASE = {
    "airport": {"lat_deg": 50.0858, "lon_deg": -5.2558},
    "area": {"polygon": [[49.55, -5.55], [49.55, -4.72], [49.91, -4.72], [49.91, -5.55]]},
    "aircraft": {
        "sensor_radius_m": 2000,
        "min_turn_radius_m": 600,
        "search_speed_kmh": 180,
        "search_altitude_m": 300,
    },
}


def _with(base: dict, path: str, value, *, delete: bool = False) -> dict:
    """A deep copy of ``base`` with ``path`` ("aircraft.sensor_radius_km",
    "zones.1.width_km") set to ``value`` or deleted."""
    data = copy.deepcopy(base)
    node = data
    parts = path.split(".")
    for p in parts[:-1]:
        node = node[int(p)] if isinstance(node, list) else node.setdefault(p, {})
    last = parts[-1]
    if isinstance(node, list):
        node[int(last)] = value
    elif delete:
        del node[last]
    else:
        node[last] = value
    return data


def _error(data: dict, tmp_path: Path | None = None) -> ScenarioError:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data, tmp_path or Path("."))
    err = info.value
    assert "\n" not in str(err)
    assert str(err).startswith(err.field + ": ")
    return err


# --------------------------------------------------------------------------
# Examples and the paper's geometry.


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.toml")), ids=lambda p: p.name)
def test_every_example_loads_and_localizes(path):
    scenario = load_scenario(path)
    site = localize(scenario)
    assert site.area.is_valid and site.area.area > 0
    assert site.area.exterior.is_ccw  # oriented counter-clockwise
    for z in site.zones:
        assert z.shape.is_valid and z.keep_out.is_valid
        assert z.keep_out.covers(z.shape)
        assert not z.keep_out.covers(Point(site.airport_xy))
    assert scenario.aircraft.sensor_radius_m > 0


def test_examples_exist():
    names = {p.name for p in EXAMPLES.iterdir()}
    assert {
        "paper_section4.toml",
        "paper_no_zones.toml",
        "geojson_area.toml",
        "search_area.geojson",
    } <= names


def test_paper_area_airport_and_zones_in_km():
    s = _paper()
    site = localize(s)
    assert s.frame_origin == LatLon(13.0, 116.5)
    assert site.area.area == pytest.approx(1.6e11, rel=1e-3)
    minx, miny, maxx, maxy = site.area.bounds
    for got, want in zip((minx, miny, maxx, maxy), (-200, -200, 200, 200), strict=True):
        assert got == pytest.approx(want * KM, abs=1.0)
    assert site.airport_xy == pytest.approx((-300 * KM, -480 * KM), abs=1.0)
    circle, rect = site.zones
    assert isinstance(circle.source, CircleZone) and circle.source.radius_m == 60 * KM
    c = circle.shape.centroid
    assert (c.x, c.y) == pytest.approx((-150 * KM, 50 * KM), abs=1.0)
    assert isinstance(rect.source, RectangleZone)
    assert (rect.shape.centroid.x, rect.shape.centroid.y) == pytest.approx(
        (60 * KM, -70 * KM), abs=1.0
    )
    assert rect.shape.area == pytest.approx(100 * 70 * KM * KM, rel=1e-9)
    a = s.aircraft
    assert a.sensor_radius_m == 40 * KM and a.min_turn_radius_m == 3 * KM
    assert a.search_speed_mps == pytest.approx(350 / 3.6)
    assert a.transit_speed_mps == pytest.approx(450 / 3.6)
    assert a.search_altitude_m == 400 and a.transit_altitude_m == 400
    assert s.weights.k1_per_m is None and s.weights.k2 == 5 and s.weights.k3 == 1
    assert s.mission.firmware is Firmware.ARDUPILOT


def test_paper_rectangle_corners_follow_formula_3():
    site = localize(_paper())
    rect = site.zones[1].shape
    th = math.radians(30.0)
    # Inverse of formula (3): a point (X, Y) in the zone's axes sits at
    # centre + R(theta) (X, Y), with the a side along theta from east.
    rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    centre = np.array([60 * KM, -70 * KM])
    want = [centre + rot @ np.array([sx * 50 * KM, sy * 35 * KM]) for sx, sy in
            ((-1, -1), (1, -1), (1, 1), (-1, 1))]  # fmt: skip
    got = np.asarray(rect.exterior.coords)[:4]
    assert np.allclose(got, want, atol=1.0)
    # Formula (3) as a membership test: inside iff |X| <= a/2 and |Y| <= b/2.
    rng = np.random.default_rng(3)
    for x, y in centre + rng.uniform(-80 * KM, 80 * KM, size=(200, 2)):
        X, Y = rot.T @ (np.array([x, y]) - centre)
        inside = abs(X) <= 50 * KM and abs(Y) <= 35 * KM
        if min(abs(abs(X) - 50 * KM), abs(abs(Y) - 35 * KM)) > 1.0:
            assert rect.contains(Point(x, y)) == inside


def test_paper_no_zones_matches_section_4_without_zones():
    s = load_scenario(EXAMPLES / "paper_no_zones.toml")
    assert s.zones == ()
    site = localize(s)
    assert site.area.area == pytest.approx(1.6e11, rel=1e-3)
    assert site.airport_xy == pytest.approx((-300 * KM, -480 * KM), abs=1.0)


def test_geojson_example():
    s = load_scenario(EXAMPLES / "geojson_area.toml")
    assert s.frame_origin is None
    kinds = sorted(type(z).__name__ for z in s.zones)
    assert kinds == ["CircleZone", "PolygonZone"]
    circle = next(z for z in s.zones if isinstance(z, CircleZone))
    assert circle.radius_m == 5000 and circle.margin_m == 1000
    site = localize(s)
    w = site.area.bounds[2] - site.area.bounds[0]
    h = site.area.bounds[3] - site.area.bounds[1]
    assert 55 * KM < w < 65 * KM and 35 * KM < h < 45 * KM
    assert s.aircraft.endurance_s == 6 * 3600
    # Centred on the area: the frame centre is the middle of its box.
    cx = 0.5 * (site.area.bounds[0] + site.area.bounds[2])
    cy = 0.5 * (site.area.bounds[1] + site.area.bounds[3])
    assert abs(cx) < 1.0 and abs(cy) < 1.0


# --------------------------------------------------------------------------
# Zone shapes.


@settings(max_examples=50, deadline=None)
@given(
    st.floats(-1e5, 1e5),
    st.floats(-1e5, 1e5),
    st.floats(10.0, 1e5),
    st.integers(64, 200),
)
def test_circle_polygon_contains_the_true_circle(cx, cy, r, n):
    poly = circumscribed_circle((cx, cy), r, n)
    t = np.linspace(0, 2 * np.pi, 2000, endpoint=False)
    ring = np.column_stack((cx + r * np.cos(t), cy + r * np.sin(t)))
    shrunk = Polygon(ring)
    assert poly.buffer(1e-6 * r).covers(shrunk)
    # ... and only just: every vertex within r / cos(pi / n) of the centre.
    d = np.hypot(*(np.asarray(poly.exterior.coords) - (cx, cy)).T)
    assert d.max() == pytest.approx(r / math.cos(math.pi / n), rel=1e-9)
    assert len(poly.exterior.coords) - 1 >= 64


@settings(max_examples=50, deadline=None)
@given(
    st.floats(10.0, 5e4),  # GEOS simplifies shapes far below the margin by ~1e-6
    st.floats(0.2, 1.0),
    st.floats(-90.0, 90.0),
    st.floats(1.0, 1e4),
)
def test_margin_buffer_contains_the_true_offset(a, ratio, angle, margin):
    rect = rectangle_polygon((0.0, 0.0), a, a * ratio, angle)
    grown = outer_buffer(rect, margin)
    # Points exactly margin away from the rectangle: on a fine round buffer's
    # vertices (which GEOS puts on the true arcs).
    fine = rect.buffer(margin, quad_segs=64)
    pts = np.asarray(fine.exterior.coords)
    slack = 1e-9 * (a + margin)
    assert all(grown.buffer(slack).covers(Point(p)) for p in pts)
    assert grown.area < fine.area * 1.01


def test_zone_keep_out_with_margin(tmp_path):
    data = _with(BASE, "zones.0.margin_km", 10)
    data = _with(data, "zones.1.margin_m", 5000)
    site = localize(parse_scenario(data, tmp_path))
    circle, rect = site.zones
    c = circle.shape.centroid
    t = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    ring = Polygon(np.column_stack((c.x + 70 * KM * np.cos(t), c.y + 70 * KM * np.sin(t))))
    assert circle.keep_out.covers(ring)
    assert rect.keep_out.covers(rect.shape.buffer(5 * KM, quad_segs=4))
    assert rect.keep_out.area > rect.shape.area


def test_rectangle_angle_from_true_east_when_centre_is_geodetic(tmp_path):
    data = copy.deepcopy(GEO_BASE)
    data["zones"] = [
        {
            "kind": "rectangle",
            "center": {"lat_deg": 49.8, "lon_deg": -5.0},
            "length_km": 10,
            "width_km": 4,
            "angle_deg": 0,
        }
    ]
    site = localize(parse_scenario(data, tmp_path))
    pts = np.asarray(site.zones[0].shape.exterior.coords)[:4]
    # The long side runs along the parallel: its two ends sit at equal latitude.
    lat0, _ = site.frame.to_geodetic(*((pts[0] + pts[3]) / 2))
    lat1, _ = site.frame.to_geodetic(*((pts[1] + pts[2]) / 2))
    assert lat0 == pytest.approx(lat1, abs=1e-4)


# --------------------------------------------------------------------------
# Units, defaults, alternatives.


def test_units_and_defaults(tmp_path):
    data = _with(GEO_BASE, "aircraft.search_speed_kmh", None, delete=True)
    data["aircraft"]["search_speed_kn"] = 100
    data["aircraft"]["endurance_min"] = 90
    data["mission"] = {"firmware": "PX4", "landing": "rtl", "max_items": 300, "split": True}
    s = parse_scenario(data, tmp_path)
    assert s.aircraft.search_speed_mps == pytest.approx(100 * KNOT_MPS)
    assert s.aircraft.transit_speed_mps == s.aircraft.search_speed_mps
    assert s.aircraft.transit_altitude_m == 300
    assert s.aircraft.endurance_s == 5400
    assert s.aircraft.reserve_fraction == 0.1
    assert s.mission.firmware is Firmware.PX4 and s.mission.max_items == 300 and s.mission.split
    assert s.name == "scenario"


def test_turn_radius_from_bank(tmp_path):
    data = _with(GEO_BASE, "aircraft.min_turn_radius_m", None, delete=True)
    data["aircraft"]["max_bank_deg"] = 30
    s = parse_scenario(data, tmp_path)
    v = 180 / 3.6
    assert s.aircraft.min_turn_radius_m == pytest.approx(v * v / (9.80665 * math.tan(math.pi / 6)))
    assert s.aircraft.min_turn_radius_m == pytest.approx(turn_radius_m(v, 30.0))


def test_local_frame_round_trip_gives_input_back(tmp_path):
    s = parse_scenario(BASE, tmp_path)
    site = localize(s)
    xy = np.asarray(site.area.exterior.coords)[:-1]
    want = {(-200, -200), (200, -200), (200, 200), (-200, 200)}
    assert {(round(x / KM, 6), round(y / KM, 6)) for x, y in xy} == want


def test_python_built_scenario_centres_on_the_area():
    area = (LatLon(10, 20), LatLon(10, 21), LatLon(11, 21), LatLon(11, 20))
    s = Scenario(
        name="py",
        area=area,
        airport=LatLon(9.5, 20.5),
        zones=(CircleZone("c", LatLon(10.5, 20.5), 5000.0),),
        aircraft=Aircraft(2000.0, 500.0, 50.0, 60.0, 300.0, 300.0),
    )
    site = localize(s)
    assert site.frame.origin.lat_deg == pytest.approx(10.5, abs=0.01)
    assert site.frame.origin.lon_deg == pytest.approx(20.5, abs=1e-6)
    assert site.area.area == pytest.approx(111.0 * 109.5 * KM * KM, rel=0.02)


def test_area_across_the_antimeridian(tmp_path):
    data = copy.deepcopy(GEO_BASE)
    data["airport"] = {"lat_deg": -17.75, "lon_deg": 177.44}  # Nadi, Fiji
    data["area"] = {"polygon": [[-17.0, 179.5], [-17.0, -179.5], [-18.0, -179.5], [-18.0, 179.5]]}
    site = localize(parse_scenario(data, tmp_path))
    assert abs(abs(site.frame.origin.lon_deg) - 180.0) < 0.01
    w = site.area.bounds[2] - site.area.bounds[0]
    assert w == pytest.approx(106 * KM, rel=0.02)  # 1 degree of longitude at 17.5 S, not 359
    assert site.area.area == pytest.approx(106 * 110.6 * KM * KM, rel=0.02)


def test_high_latitude_area(tmp_path):
    data = copy.deepcopy(GEO_BASE)
    data["airport"] = {"lat_deg": 69.68, "lon_deg": 18.92}  # Tromso
    data["area"] = {"polygon": [[70.5, 17.0], [70.5, 20.0], [71.0, 20.0], [71.0, 17.0]]}
    site = localize(parse_scenario(data, tmp_path))
    assert site.area.is_valid
    assert site.frame.origin.lat_deg == pytest.approx(70.75, abs=0.05)


# --------------------------------------------------------------------------
# Refusals: each names its field.


@pytest.mark.parametrize(
    ("path", "value", "field"),
    [
        ("aircraft.sensor_radius_km", "40", "aircraft.sensor_radius_km"),
        ("aircraft.sensor_radius_km", True, "aircraft.sensor_radius_km"),
        ("aircraft.sensor_radius_km", float("nan"), "aircraft.sensor_radius_km"),
        ("aircraft.search_speed_kmh", float("inf"), "aircraft.search_speed_kmh"),
        ("aircraft.sensor_radius_km", -1, "aircraft.sensor_radius_km"),
        ("aircraft.search_speed_kmh", 0, "aircraft.search_speed_kmh"),
        ("aircraft.search_altitude_m", 0, "aircraft.search_altitude_m"),
        ("aircraft.min_turn_radius_km", 0, "aircraft.min_turn_radius_km"),
        ("aircraft.reserve_fraction", 1.5, "aircraft.reserve_fraction"),
        ("aircraft.sensor_radus_km", 40, "aircraft.sensor_radus_km"),
        ("aircraft.search_speed_mph", 200, "aircraft.search_speed_mph"),
        ("aircraft.max_bank_deg", 30, "aircraft.max_bank_deg"),
        ("zones.0.radius_km", -60, "zones[0].radius_km"),
        ("zones.0.radius_km", 0, "zones[0].radius_km"),
        ("zones.1.width_km", 120, "zones[1].width_km"),
        ("zones.1.angle_deg", 120, "zones[1].angle_deg"),
        ("zones.1.angle_deg", -91, "zones[1].angle_deg"),
        ("zones.1.length_km", 0, "zones[1].length_km"),
        ("zones.0.margin_m", -5, "zones[0].margin_m"),
        ("zones.0.kind", "ellipse", "zones[0].kind"),
        ("zones.0.length_km", 3, "zones[0].length_km"),
        ("zones.0", {"kind": "circle", "radius_km": 5}, "zones[0].center"),
        ("airport.lat_deg", 13.0, "airport.lat_deg"),
        ("frame.origin", {"lat_deg": 91, "lon_deg": 0}, "frame.origin.lat_deg"),
        ("frame.origin", {"lat": 13, "lon_deg": 0}, "frame.origin.lat"),
        ("frame.origin_xy_km", [1, 2, 3], "frame.origin_xy_km"),
        ("weights.k2", -1, "weights.k2"),
        ("weights.k4", 1, "weights.k4"),
        ("mission.firmware", "inav", "mission.firmware"),
        ("mission.max_items", 3.5, "mission.max_items"),
        ("mission.split", "yes", "mission.split"),
        ("mission.takeoff_altitude_m", -10, "mission.takeoff_altitude_m"),
        ("mission.turn_radius_factor", 0.5, "mission.turn_radius_factor"),
        ("airprot", {}, "airprot"),
        ("name", 3, "name"),
    ],
)
def test_bad_value_names_its_field(tmp_path, path, value, field):
    err = _error(_with(BASE, path, value), tmp_path)
    assert err.field == field


@pytest.mark.parametrize(
    ("path", "field"),
    [
        ("aircraft.sensor_radius_km", "aircraft.sensor_radius_m"),
        ("aircraft.search_speed_kmh", "aircraft.search_speed_mps"),
        ("aircraft.search_altitude_m", "aircraft.search_altitude_m"),
        ("aircraft.min_turn_radius_km", "aircraft.min_turn_radius_m"),
        ("aircraft", "aircraft"),
        ("airport", "airport"),
        ("area", "area"),
        ("zones.0.kind", "zones[0].kind"),
        ("zones.0.radius_km", "zones[0].radius_m"),
        ("zones.1.width_km", "zones[1].width_m"),
        ("area.xy_km", "area.polygon"),
    ],
)
def test_missing_field_is_named(tmp_path, path, field):
    err = _error(_with(BASE, path, None, delete=True), tmp_path)
    assert err.field == field
    assert "missing" in err.problem


def test_unknown_key_lists_the_allowed_ones(tmp_path):
    err = _error(_with(BASE, "aircraft.sensor_radus_km", 40), tmp_path)
    assert "unknown key" in err.problem
    assert "sensor_radius_" in err.fix and "search_speed_" in err.fix


def test_unknown_unit_lists_the_suffixes(tmp_path):
    err = _error(_with(BASE, "aircraft.search_speed_mph", 200), tmp_path)
    assert "mph" in err.problem
    assert "search_speed_kmh" in err.fix and "search_speed_kn" in err.fix


@pytest.mark.parametrize(
    ("path", "value", "keys"),
    [
        ("zones.0.radius_m", 60000, ("zones[0].radius_m", "zones[0].radius_km")),
        (
            "aircraft.sensor_radius_m",
            4e4,
            ("aircraft.sensor_radius_m", "aircraft.sensor_radius_km"),
        ),
        ("aircraft.endurance_h", 4, None),
    ],
)
def test_two_units_at_once(tmp_path, path, value, keys):
    data = _with(BASE, path, value)
    if keys is None:  # two variants of an optional field
        data = _with(data, "aircraft.endurance_min", 240)
        keys = ("aircraft.endurance_min", "aircraft.endurance_h")
    err = _error(data, tmp_path)
    assert err.field in keys
    other = keys[1] if err.field == keys[0] else keys[0]
    assert other.split(".")[-1] in err.problem and "together" in err.problem


def test_lat_lon_out_of_range(tmp_path):
    err = _error(_with(GEO_BASE, "airport.lat_deg", 91), tmp_path)
    assert err.field == "airport.lat_deg"
    err = _error(_with(GEO_BASE, "airport.lon_deg", -180.5), tmp_path)
    assert err.field == "airport.lon_deg"
    swapped = [[-5.55, 49.55], [-4.72, 49.55], [-4.72, 49.91]]
    ok = _with(GEO_BASE, "area.polygon", swapped)
    parse_scenario(_with(ok, "airport", {"lat_deg": -5.0, "lon_deg": 49.0}), tmp_path)
    bad = [[13.0, 116.5], [13.0, 181.0], [14.0, 116.5]]
    err = _error(_with(GEO_BASE, "area.polygon", bad), tmp_path)
    assert err.field == "area.polygon[1]"
    err = _error(_with(GEO_BASE, "area.polygon", [[116.5, 13.0], [117, 13], [117, 14]]), tmp_path)
    assert err.field == "area.polygon[0]" and "swapped" in err.fix


def test_area_too_few_vertices(tmp_path):
    err = _error(_with(GEO_BASE, "area.polygon", [[49.5, -5.5], [49.9, -5.5]]), tmp_path)
    assert err.field == "area.polygon" and "at least 3" in err.fix
    closed = [[49.5, -5.5], [49.9, -5.5], [49.5, -5.5]]
    assert _error(_with(GEO_BASE, "area.polygon", closed), tmp_path).field == "area.polygon"


def test_area_zero_area(tmp_path):
    line = [[49.5, -5.5], [49.6, -5.5], [49.7, -5.5]]
    err = _error(_with(GEO_BASE, "area.polygon", line), tmp_path)
    assert err.field == "area.polygon" and "no area" in err.problem


def test_area_self_intersecting(tmp_path):
    bow = [[49.5, -5.5], [49.9, -5.0], [49.5, -5.0], [49.8, -5.5]]
    err = _error(_with(GEO_BASE, "area.polygon", bow), tmp_path)
    assert err.field == "area.polygon" and "self-intersection near" in err.problem
    err = _error(_with(BASE, "area.xy_km", [[300, 300], [700, 700], [700, 300], [300, 690]]))
    assert err.field == "area.xy_km"


def test_self_intersecting_zone_polygon(tmp_path):
    data = _with(BASE, "zones.0", {"kind": "polygon", "vertices_xy_km": [[400, 400], [450, 450], [450, 400], [400, 460]]})  # fmt: skip
    assert _error(data, tmp_path).field == "zones[0]"


def test_zone_covering_the_airport(tmp_path):
    data = _with(BASE, "zones.0.center_xy_km", [210, 30])
    err = _error(data, tmp_path)
    assert err.field == "zones[0]" and "airport" in err.problem
    # Only the margin reaches it.
    data = _with(BASE, "zones.0.center_xy_km", [200, 90])
    parse_scenario(data, tmp_path)
    err = _error(_with(data, "zones.0.margin_km", 15), tmp_path)
    assert err.field == "zones[0]" and "margin" in err.problem


def test_area_too_large_for_one_frame(tmp_path):
    data = _with(GEO_BASE, "area.polygon", [[0, 0], [0, 40], [30, 40], [30, 0]])
    data = _with(data, "airport", {"lat_deg": 15.0, "lon_deg": 20.0})
    err = _error(data, tmp_path)
    assert err.field == "area.polygon"
    assert f"{MAX_FRAME_RADIUS_M / 1000:.0f} km" in err.problem
    far = _with(GEO_BASE, "airport", {"lat_deg": 20.0, "lon_deg": -5.0})
    assert _error(far, tmp_path).field == "airport"


def test_local_coordinates_need_a_frame(tmp_path):
    data = _with(BASE, "frame", None, delete=True)
    err = _error(data, tmp_path)
    assert err.field == "airport.xy_km" and "[frame]" in err.problem


def test_exclusive_alternatives(tmp_path):
    data = _with(BASE, "area.polygon", [[13, 116], [13.5, 116], [13.5, 117]])
    err = _error(data, tmp_path)
    assert err.field in ("area.xy_km", "area.polygon") and "together" in err.problem
    err = _error(_with(BASE, "airport.lat_deg", 13.0), tmp_path)
    assert err.field == "airport.lat_deg"
    err = _error(_with(BASE, "aircraft.max_bank_deg", 30), tmp_path)
    assert err.field == "aircraft.max_bank_deg"
    err = _error(_with(BASE, "zones.1.center", [12.0, 117.0]), tmp_path)
    assert err.field == "zones[1].center_xy_km" and "center" in err.problem


def test_wrong_table_types(tmp_path):
    assert _error(_with(BASE, "aircraft", 3), tmp_path).field == "aircraft"
    assert _error(_with(BASE, "zones", "none"), tmp_path).field == "zones"
    assert _error(_with(BASE, "zones.0", 5), tmp_path).field == "zones[0]"


def test_missing_toml_file(tmp_path):
    path = tmp_path / "nope.toml"
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.field == str(path) and "not found" in info.value.problem


def test_toml_syntax_error_names_the_line(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('name = "x"\n[aircraft]\nsensor_radius_km = = 4\n')
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert "line 3" in msg and "\n" not in msg
    assert info.value.field == str(path)


def test_toml_file_errors_name_the_field(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(
        'name = "t"\n[airport]\nlat_deg = 50.0858\nlon_deg = -5.2558\n'
        "[area]\npolygon = [[49.55, -5.55], [49.55, -4.72], [49.91, -4.72], [49.91, -5.55]]\n"
        "[aircraft]\nsensor_radius_m = 2000\nmin_turn_radius_m = 600\n"
        "search_speed_kmh = nan\nsearch_altitude_m = 300\n"
    )
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.field == "aircraft.search_speed_kmh" and "finite" in info.value.problem
    path.write_text(path.read_text().replace("nan", "180"))
    assert load_scenario(path).name == "t"


# --------------------------------------------------------------------------
# GeoJSON.


def _write_toml_for(tmp_path: Path, geojson_name: str, zones: bool = True) -> Path:
    path = tmp_path / "g.toml"
    text = (
        f'[airport]\nlat_deg = 13.0\nlon_deg = 116.5\n[area]\ngeojson = "{geojson_name}"\n'
        "[aircraft]\nsensor_radius_km = 40\nmin_turn_radius_km = 3\n"
        "search_speed_kmh = 350\nsearch_altitude_m = 400\n"
    )
    if zones:
        text += f'[zones_geojson]\nfile = "{geojson_name}"\n'
    path.write_text(text)
    return path


def test_geojson_round_trip(tmp_path):
    s = _paper()
    (tmp_path / "paper.geojson").write_text(json.dumps(scenario_geojson(s)))
    back = load_scenario(_write_toml_for(tmp_path, "paper.geojson"))
    for p, q in zip(s.area, back.area, strict=True):
        assert (p.lat_deg, p.lon_deg) == pytest.approx((q.lat_deg, q.lon_deg), abs=1e-12)
    assert len(back.zones) == 2
    for z, w in zip(s.zones, back.zones, strict=True):
        assert type(z) is type(w) and z.name == w.name
        assert z.margin_m == w.margin_m
    assert back.zones[0].radius_m == s.zones[0].radius_m
    assert back.zones[1].angle_deg == s.zones[1].angle_deg
    # Same frame, same geometry.
    back = Scenario(**{**back.__dict__, "frame_origin": s.frame_origin})
    a, b = localize(s), localize(back)
    assert a.area.symmetric_difference(b.area).area < 1.0
    for za, zb in zip(a.zones, b.zones, strict=True):
        assert za.shape.symmetric_difference(zb.shape).area < 1.0


def test_geojson_as_qgis_writes_it(tmp_path):
    # No roles: the single polygon is the area; a MultiPolygon zone file and
    # a Point with radius and QGIS attributes.
    area = {
        "type": "FeatureCollection",
        "name": "area",
        "crs": {"type": "name", "properties": {"name": "urn:ogc:def:crs:OGC:1.3:CRS84"}},
        "features": [
            {
                "type": "Feature",
                "properties": {"fid": 1, "name": None},
                "geometry": {
                    "type": "Polygon",
                    "coordinates": [
                        [[116, 12.5], [117, 12.5], [117, 13.5], [116, 13.5], [116, 12.5]]
                    ],
                },
            }
        ],
    }
    zones = {
        "type": "FeatureCollection",
        "features": [
            {
                "type": "Feature",
                "properties": {"fid": 1, "name": "reef", "margin_m": 500},
                "geometry": {
                    "type": "MultiPolygon",
                    "coordinates": [
                        [[[116.2, 12.7], [116.3, 12.7], [116.3, 12.8], [116.2, 12.7]]],
                        [[[116.6, 13.1], [116.7, 13.1], [116.7, 13.2], [116.6, 13.1]]],
                    ],
                },
            },
            {
                "type": "Feature",
                "properties": {"fid": 2, "radius_km": 5},
                "geometry": {"type": "Point", "coordinates": [116.8, 12.9, 0.0]},
            },
        ],
    }
    (tmp_path / "area.geojson").write_text(json.dumps(area))
    (tmp_path / "zones.geojson").write_text(json.dumps(zones))
    path = _write_toml_for(tmp_path, "area.geojson", zones=False)
    path.write_text(path.read_text() + '[zones_geojson]\nfile = "zones.geojson"\nmargin_m = 100\n')
    s = load_scenario(path)
    assert s.area[0] == LatLon(12.5, 116.0) and len(s.area) == 4
    assert [type(z) for z in s.zones] == [PolygonZone, PolygonZone, CircleZone]
    assert s.zones[0].name == "reef/0" and s.zones[0].margin_m == 500
    assert s.zones[2].radius_m == 5000 and s.zones[2].margin_m == 100
    assert s.zones[2].center == LatLon(12.9, 116.8)
    localize(s)


def _geojson_error(tmp_path: Path, doc, zones: bool = True) -> ScenarioError:
    (tmp_path / "x.geojson").write_text(doc if isinstance(doc, str) else json.dumps(doc))
    with pytest.raises(ScenarioError) as info:
        load_scenario(_write_toml_for(tmp_path, "x.geojson", zones))
    assert "\n" not in str(info.value)
    return info.value


def _fc(*features) -> dict:
    return {"type": "FeatureCollection", "features": list(features)}


def _feat(geom: dict, **props) -> dict:
    return {"type": "Feature", "properties": props, "geometry": geom}


SQUARE = {"type": "Polygon", "coordinates": [[[116, 12.5], [117, 12.5], [117, 13.5], [116, 13.5]]]}


def test_geojson_refusals(tmp_path):
    err = _geojson_error(tmp_path, "{not json")
    assert err.field == "area.geojson" and "line 1" in err.problem
    (tmp_path / "x.geojson").unlink()
    with pytest.raises(ScenarioError) as info:
        load_scenario(_write_toml_for(tmp_path, "missing.geojson"))
    assert info.value.field == "area.geojson" and "not found" in info.value.problem

    err = _geojson_error(tmp_path, _fc(_feat(SQUARE), _feat(SQUARE)), zones=False)
    assert err.field == "area.geojson" and "role" in err.fix

    point = {"type": "Point", "coordinates": [116.5, 13.2]}
    err = _geojson_error(tmp_path, _fc(_feat(SQUARE, role="area"), _feat(point, name="p")))
    assert err.field == "x.geojson:features[1].properties.radius_m"

    err = _geojson_error(tmp_path, _fc(_feat(SQUARE, role="area"), _feat(point, radius_m=-3)))
    assert err.field == "x.geojson:features[1].properties.radius_m"

    swapped = {"type": "Point", "coordinates": [13.2, 116.5]}
    err = _geojson_error(tmp_path, _fc(_feat(SQUARE, role="area"), _feat(swapped, radius_m=3)))
    assert err.field == "x.geojson:features[1].coordinates" and "RFC 7946" in err.fix

    err = _geojson_error(tmp_path, _fc(_feat(SQUARE, role="search")))
    assert err.field == "x.geojson:features[0].properties.role"

    holed = {"type": "Polygon", "coordinates": SQUARE["coordinates"] * 2}
    err = _geojson_error(tmp_path, _fc(_feat(holed, role="area")), zones=False)
    assert err.field == "x.geojson:features[0]" and "holes" in err.problem

    line = {"type": "LineString", "coordinates": [[116, 13], [117, 13]]}
    err = _geojson_error(tmp_path, _fc(_feat(SQUARE, role="area"), _feat(line)))
    assert err.field == "x.geojson:features[1]"


def test_geojson_area_cut_at_the_antimeridian(tmp_path):
    # RFC 7946 section 3.1.9: a ring crossing 180 degrees is cut in two.
    cut = {
        "type": "MultiPolygon",
        "coordinates": [
            [[[179.5, -17.0], [180.0, -17.0], [180.0, -18.0], [179.5, -18.0], [179.5, -17.0]]],
            [[[-180.0, -17.0], [-179.5, -17.0], [-179.5, -18.0], [-180.0, -18.0], [-180.0, -17.0]]],
        ],
    }
    (tmp_path / "x.geojson").write_text(json.dumps(_fc(_feat(cut, role="area"))))
    path = _write_toml_for(tmp_path, "x.geojson", zones=False)
    path.write_text(
        path.read_text().replace(
            "lat_deg = 13.0\nlon_deg = 116.5", "lat_deg = -17.75\nlon_deg = 177.44"
        )
    )
    site = localize(load_scenario(path))
    assert site.area.area == pytest.approx(106 * 110.6 * KM * KM, rel=0.02)
    assert len(site.area.interiors) == 0
    apart = {
        "type": "MultiPolygon",
        "coordinates": [
            cut["coordinates"][0],
            [[[-179, -17], [-178, -17], [-178, -18], [-179, -17]]],
        ],
    }
    (tmp_path / "x.geojson").write_text(json.dumps(_fc(_feat(apart, role="area"))))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.field == "x.geojson:features[0]" and "separate" in info.value.problem
