"""GeoJSON across the antimeridian is cut there (RFC 7946, section 3.1.9)."""

from __future__ import annotations

import json

from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon, shape

from cli.main import main
from sarmission.writers.antimeridian import cut_geometry, cut_line, cut_polygon


def _wrap(lon: float) -> float:
    return (lon + 180.0) % 360.0 - 180.0


steps = st.lists(st.tuples(st.floats(-60, 60), st.floats(-1, 1)), min_size=1, max_size=30)


@settings(max_examples=150, deadline=None)
@given(st.floats(-180, 180), st.floats(-60, 60), steps)
def test_cut_lines_never_jump_and_keep_every_point(lon0, lat0, moves):
    unwrapped = [[lon0, lat0]]
    for dlon, dlat in moves:
        unwrapped.append([unwrapped[-1][0] + dlon, max(-89.0, min(89.0, unwrapped[-1][1] + dlat))])
    line = [[_wrap(x), y] for x, y in unwrapped]
    parts = cut_line(line)
    flat = [p for part in parts for p in part]
    for part in parts:
        assert len(part) >= 2
        for a, b in zip(part, part[1:]):  # noqa: B905
            assert abs(b[0] - a[0]) <= 180.0
    # every original position survives, in order; the added ones are on +-180
    originals = iter(line)
    want = next(originals)
    for p in flat:
        if want is not None and p == want:
            want = next(originals, None)
        else:
            assert abs(p[0]) == 180.0
    assert want is None


def test_a_line_over_the_antimeridian_becomes_two():
    geom = cut_geometry({"type": "LineString", "coordinates": [[179.0, -17.0], [-179.0, -18.0]]})
    assert geom["type"] == "MultiLineString"
    (a, b) = geom["coordinates"]
    assert a == [[179.0, -17.0], [180.0, -17.5]] and b == [[-180.0, -17.5], [-179.0, -18.0]]


def test_a_line_that_does_not_cross_is_untouched():
    geom = {"type": "LineString", "coordinates": [[10.0, 1.0], [11.0, 2.0]]}
    assert cut_geometry(geom) is geom


def test_a_polygon_over_the_antimeridian_becomes_two_of_the_same_area():
    ring = [[179.0, -17.0], [-179.0, -17.0], [-179.0, -18.0], [179.0, -18.0], [179.0, -17.0]]
    polys = cut_polygon([ring])
    assert len(polys) == 2
    areas = sorted(Polygon(p[0]).area for p in polys)
    assert areas == [1.0, 1.0]
    for p in polys:
        lons = [x for x, _ in p[0]]
        assert max(lons) - min(lons) <= 1.0 + 1e-9


def test_a_plan_across_the_antimeridian(tmp_path, capsys):
    scenario = tmp_path / "fiji.toml"
    scenario.write_text(
        """
name = "fiji"
[airport]
lat_deg = -17.3
lon_deg = 179.2
[area]
polygon = [[-17.0, 179.6], [-17.0, -179.6], [-17.6, -179.6], [-17.6, 179.6]]
[aircraft]
sensor_radius_km = 5
min_turn_radius_m = 800
search_speed_kmh = 250
search_altitude_m = 300
"""
    )
    out = tmp_path / "out"
    assert main(["plan", str(scenario), "--method", "lanes", "--out", str(out)]) == 0, (
        capsys.readouterr().err
    )
    doc = json.loads((out / "mission.geojson").read_text())
    kinds = set()
    for f in doc["features"]:
        g = f["geometry"]
        kinds.add(g["type"])
        lines = []
        if g["type"] == "LineString":
            lines = [g["coordinates"]]
        elif g["type"] == "MultiLineString":
            lines = g["coordinates"]
        elif g["type"] == "Polygon":
            lines = g["coordinates"]
        elif g["type"] == "MultiPolygon":
            lines = [r for p in g["coordinates"] for r in p]
        for line in lines:
            for a, b in zip(line, line[1:]):  # noqa: B905
                assert abs(b[0] - a[0]) <= 180.0, f["properties"]
        if g["type"] in ("Polygon", "MultiPolygon"):
            assert shape(g).is_valid
    assert {"MultiLineString", "MultiPolygon"} <= kinds
    # the cells across +-180 are cut too (their test is made for all cells at once)
    cut_cells = [
        f
        for f in doc["features"]
        if f["properties"]["kind"] == "cell" and f["geometry"]["type"] == "MultiPolygon"
    ]
    assert cut_cells
