"""GeoJSON, KML and PNG writers, and write_outputs.

GeoJSON is read back with json + shapely.geometry.shape, KML with
xml.etree, PNG with matplotlib's image reader.
"""

from __future__ import annotations

import json
import os
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from matplotlib import image as mpimg
from shapely.geometry import LinearRing, LineString, Point, box, shape

sys.path.insert(0, os.path.dirname(__file__))
from test_mission import make_path, make_site  # noqa: E402

from sarmission.errors import ScenarioError  # noqa: E402
from sarmission.mission import POSITIONED_COMMANDS, build_missions, has_position  # noqa: E402
from sarmission.trackcheck import planned_xy  # noqa: E402
from sarmission.types import CellRoute, Grid, Phase  # noqa: E402
from sarmission.writers import geojson_dict, swept_coverage, write_outputs  # noqa: E402
from sarmission.writers.geojson import flown_runs  # noqa: E402
from sarmission.writers.kml import KML_NS, write_kml  # noqa: E402
from sarmission.writers.png import MapPanel, comparison_png, map_png, write_png  # noqa: E402

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def make_grid(site) -> Grid:
    size = 2 * site.scenario.aircraft.sensor_radius_m
    x0, y0, x1, y1 = site.area.bounds
    nx, ny = int(np.ceil((x1 - x0) / size)), int(np.ceil((y1 - y0) / size))
    searchable = np.zeros((nx, ny), dtype=bool)
    area = np.zeros((nx, ny))
    for ix in range(nx):
        for iy in range(ny):
            cell = box(x0 + ix * size, y0 + iy * size, x0 + (ix + 1) * size, y0 + (iy + 1) * size)
            free = cell.intersection(site.area)
            for z in site.zones:
                free = free.difference(z.keep_out)
            area[ix, iy] = free.area
            c = cell.centroid
            searchable[ix, iy] = site.area.contains(c) and not any(
                z.keep_out.contains(Point(c)) for z in site.zones
            )
    return Grid(x0, y0, size, nx, ny, searchable, area)


def make_route(grid: Grid) -> CellRoute:
    cells = []
    for iy in range(grid.ny):
        xs = range(grid.nx) if iy % 2 == 0 else reversed(range(grid.nx))
        cells += [(ix, iy) for ix in xs if grid.searchable[ix, iy]]
    return CellRoute("snake", tuple(cells))


@pytest.fixture(scope="module")
def plan():
    site = make_site()
    grid = make_grid(site)
    route = make_route(grid)
    path = make_path(site)
    missions = build_missions(site, path)
    return site, grid, route, path, missions


def test_geojson_features(plan):
    site, grid, route, path, missions = plan
    doc = json.loads(json.dumps(geojson_dict(site, grid, route, path, missions), allow_nan=False))
    assert doc["type"] == "FeatureCollection"
    kinds = [f["properties"]["kind"] for f in doc["features"]]
    assert kinds.count("area") == 1
    assert kinds.count("zone") == kinds.count("keep_out") == len(site.zones)
    assert kinds.count("route") == 1
    cells = [f for f in doc["features"] if f["properties"]["kind"] == "cell"]
    assert sum(c["properties"]["searchable"] for c in cells) == int(grid.searchable.sum())
    phases = [
        f["properties"]["phase"] for f in doc["features"] if f["properties"]["kind"] == "path"
    ]
    assert phases == [p.value for p in Phase]
    wps = [f for f in doc["features"] if f["properties"]["kind"] == "waypoint"]
    assert len(wps) == sum(has_position(i) for i in missions[0].items)
    assert wps[0]["properties"]["command_name"] == "MAV_CMD_NAV_TAKEOFF"
    positioned = [i for i in missions[0].items if has_position(i)]
    for f, item in zip(wps, positioned, strict=True):
        # RFC 7946: a third coordinate would be height above the ellipsoid; 2-D instead
        assert len(f["geometry"]["coordinates"]) == 2
        assert f["properties"]["alt_m"] == item.alt_m
        assert f["properties"]["alt_amsl_m"] == missions[0].home_alt_m + item.alt_m
    for f in doc["features"]:
        g = shape(f["geometry"])
        assert g.is_valid
    # RFC 7946: [lon, lat], exterior rings counter-clockwise.
    area = next(f for f in doc["features"] if f["properties"]["kind"] == "area")
    ring = area["geometry"]["coordinates"][0]
    want = {(round(v.lon_deg, 6), round(v.lat_deg, 6)) for v in site.scenario.area}
    assert {(round(p[0], 6), round(p[1], 6)) for p in ring} == want
    assert LinearRing(ring).is_ccw
    # Path geometry follows the points through the frame.
    first_path = next(f for f in doc["features"] if f["properties"]["kind"] == "path")
    p0 = site.frame.latlon(path.points[0].x_m, path.points[0].y_m)
    assert first_path["geometry"]["coordinates"][0] == pytest.approx(
        [p0.lon_deg, p0.lat_deg], abs=1e-8
    )


def test_geojson_cells_are_the_grid_cells_that_are_searchable_or_touch_the_area(plan):
    """Each cell feature is its grid box through the frame, counter-clockwise,
    and the cells listed are the searchable ones plus those touching the area."""
    site, grid, route, path, missions = plan
    doc = geojson_dict(site, grid, None, None)
    cells = [f for f in doc["features"] if f["properties"]["kind"] == "cell"]
    size = grid.cell_size_m
    want = []
    for ix in range(grid.nx):
        for iy in range(grid.ny):
            x0, y0 = grid.origin_x_m + ix * size, grid.origin_y_m + iy * size
            cell = box(x0, y0, x0 + size, y0 + size)
            if grid.searchable[ix, iy] or cell.intersects(site.area):
                want.append((ix, iy, cell))
    assert [(f["properties"]["ix"], f["properties"]["iy"]) for f in cells] == [
        (ix, iy) for ix, iy, _ in want
    ]
    assert any(not f["properties"]["searchable"] for f in cells)
    for f, (ix, iy, cell) in zip(cells, want, strict=True):
        assert f["properties"]["searchable"] == bool(grid.searchable[ix, iy])
        assert f["properties"]["area_m2"] == float(grid.cell_area_m2[ix, iy])
        ring = f["geometry"]["coordinates"][0]
        assert len(ring) == 5 and LinearRing(ring).is_ccw
        for (lon, lat), (x, y) in zip(ring, cell.exterior.coords, strict=True):
            p = site.frame.latlon(x, y)
            assert (lon, lat) == pytest.approx((p.lon_deg, p.lat_deg), abs=1e-8)


def test_kml_parses(tmp_path, plan):
    site, grid, route, path, missions = plan
    out = write_kml(tmp_path / "m.kml", site, path, missions)
    raw = out.read_bytes()
    assert raw.startswith(b"<?xml")
    root = ET.parse(out).getroot()
    assert root.tag == f"{{{KML_NS}}}kml"
    ns = {"k": KML_NS}
    lines = root.findall(".//k:LineString", ns)
    assert len(lines) == 3
    # heights above mean sea level: home's altitude plus the mission's relative one
    home_alt = missions[0].home_alt_m
    flight_alts = {
        site.scenario.aircraft.search_altitude_m,
        site.scenario.aircraft.transit_altitude_m,
    }
    for ls in lines:
        assert ls.find("k:altitudeMode", ns).text == "absolute"
        coords = ls.find("k:coordinates", ns).text.split()
        lon, lat, alt = map(float, coords[0].split(","))
        assert 4 < lon < 5 and 42 < lat < 44 and alt - home_alt in flight_alts
    points = root.findall(".//k:Point", ns)
    positioned = [i for i in missions[0].items if has_position(i)]
    assert len(points) == len(positioned)
    for pt, item in zip(points, positioned, strict=True):
        assert pt.find("k:altitudeMode", ns).text == "absolute"
        alt = float(pt.find("k:coordinates", ns).text.split(",")[2])
        assert alt == pytest.approx(home_alt + item.alt_m, abs=0.01)
    polys = root.findall(".//k:Polygon", ns)
    assert len(polys) == 1 + 2 * len(site.zones)


def test_png_and_comparison(tmp_path, plan):
    site, grid, route, path, missions = plan
    swept = swept_coverage(site, path)
    assert 0 < swept.area <= site.area.area
    out = write_png(tmp_path / "m.png", site, grid, path, swept, {"J": "0.42", "coverage": "81 %"})
    assert out.read_bytes()[:8] == PNG_SIGNATURE
    img = mpimg.imread(out)
    assert img.ndim == 3 and img.shape[0] > 300 and img.shape[1] > 500
    assert float(np.std(img[..., :3])) > 0.01  # not blank
    panels = [MapPanel("snake", 0.4213, path, swept), MapPanel("greedy", 0.39, path, None)]
    cmp_out = comparison_png(tmp_path / "cmp.png", site, panels, grid=grid)
    img2 = mpimg.imread(cmp_out)
    assert img2.shape[1] > img2.shape[0]  # side by side
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cmp.png", "m.png"]


def test_write_outputs_single(tmp_path, plan):
    site, grid, route, path, missions = plan
    out = tmp_path / "new" / "dir"
    paths = write_outputs(out, "gulf", site, grid, route, path, missions, {"J": "0.4"})
    names = [p.name for p in paths]
    fence = ["gulf.fence.waypoints"] if missions[0].fence else []
    assert names == [
        "gulf.plan",
        "gulf.waypoints",
        *fence,
        "gulf.parm",
        "gulf.params",
        "gulf.geojson",
        "gulf.kml",
        "gulf.png",
    ]
    assert sorted(p.name for p in out.iterdir()) == sorted(names + [".sarmission"])
    # The streamed file is the document geojson_dict builds, one feature a line.
    text = (out / "gulf.geojson").read_text(encoding="utf-8")
    want = json.loads(json.dumps(geojson_dict(site, grid, route, path, missions)))
    assert json.loads(text) == want
    assert len(text.splitlines()) == len(want["features"]) + 2


def test_write_outputs_split(tmp_path):
    site = make_site(max_items=30, split=True)
    path = make_path(site, rows=6, per_row=10)
    missions = build_missions(site, path)
    paths = write_outputs(tmp_path, "s", site, None, None, path, missions, {})
    names = {p.name for p in paths}
    for k in range(1, len(missions) + 1):
        assert {f"s_{k}.plan", f"s_{k}.waypoints"} <= names
    assert "s.plan" not in names and {"s.geojson", "s.kml", "s.png"} <= names
    assert {"s.parm", "s.params"} <= names  # one parameter set for every sortie


def test_maps_of_a_split_mission_draw_every_sortie_out_and_home(tmp_path):
    # the sorties' legs out and home are the mission stage's, not the path's:
    # the maps draw what the written files fly, read back by pymavlink
    from pymavlink import mavwp

    site = make_site(max_items=30, split=True)
    path = make_path(site, rows=6, per_row=10)
    missions = build_missions(site, path)
    assert len(missions) >= 2
    write_outputs(tmp_path, "s", site, None, None, path, missions, {})
    doc = json.loads((tmp_path / "s.geojson").read_text())
    legs = [f for f in doc["features"] if f["properties"]["kind"] == "mission_path"]
    assert sorted({f["properties"]["mission"] for f in legs}) == list(range(1, len(missions) + 1))
    for k in range(1, len(missions) + 1):
        runs = [f for f in legs if f["properties"]["mission"] == k]
        assert [f["properties"]["phase"] for f in runs] == [p.value for p in Phase]
        drawn = [runs[0]["geometry"]["coordinates"][0]]
        for f in runs:
            assert f["geometry"]["coordinates"][0] == drawn[-1]  # runs share their seams
            drawn += f["geometry"]["coordinates"][1:]
        loader = mavwp.MAVWPLoader()
        loader.load(str(tmp_path / f"s_{k}.waypoints"))
        rows = [loader.wp(i) for i in range(1, loader.count())]
        written = [[w.y, w.x] for w in rows if w.command in POSITIONED_COMMANDS]
        assert np.allclose(drawn, written, atol=1e-7)
        length = sum(f["properties"]["length_m"] for f in runs)
        assert length == pytest.approx(LineString(planned_xy(site, missions[k - 1])).length)
    kml = ET.parse(tmp_path / "s.kml").getroot()
    lines = kml.findall(".//k:Folder[k:name='Flown path']//k:LineString", {"k": KML_NS})
    assert len(lines) == len(legs)
    # the PNG draws the sorties, not the path
    assert map_png(site, None, path) != map_png(site, None, path, missions=missions)
    assert len(flown_runs(site, path, missions)) == len(legs)


def test_write_outputs_bad_out_dir(tmp_path, plan):
    site, grid, route, path, missions = plan
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(ScenarioError) as err:
        write_outputs(f, "x", site, grid, route, path, missions, {})
    assert err.value.field == "--out"
    with pytest.raises(ScenarioError) as err:  # cannot be created: a file in the way
        write_outputs(f / "sub", "x", site, grid, route, path, missions, {})
    assert err.value.field == "--out"
    if os.geteuid() != 0:  # root writes anywhere
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        try:
            with pytest.raises(ScenarioError) as err:
                write_outputs(ro, "x", site, grid, route, path, missions, {})
            assert err.value.field == "--out"
        finally:
            ro.chmod(0o700)
