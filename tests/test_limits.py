"""Ceilings before work (docs/scenario.md, Ceilings): each refused input is one
line naming the field and the ceiling, exit 2, nothing written. Reproductions
of issue 11."""

from __future__ import annotations

import json
import os

import pytest

from cli.main import main
from sarmission.errors import ScenarioError
from sarmission.limits import MAX_GEOJSON_BYTES, MAX_NESTING, nesting_depth
from tests.test_cli import scenario_text

ZERO = "/dev/zero"


def _plan(tmp_path, capsys, text: str | None = None, *extra: str, scenario=None):
    if scenario is None:
        scenario = tmp_path / "s.toml"
        scenario.write_text(text, encoding="utf-8")
    out_dir = tmp_path / "out"
    code = main(["plan", str(scenario), "--out", str(out_dir), *extra])
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith("sarmission: error: "), err
    assert "Traceback" not in err and out == ""
    assert not out_dir.exists()
    return lines[0]


def test_dev_zero_as_the_scenario(tmp_path, capsys):
    line = _plan(tmp_path, capsys, scenario=ZERO)
    assert "not a regular file" in line


def test_dev_zero_as_geojson(tmp_path, capsys):
    text = scenario_text().replace(
        "xy_km = [[300, 300], [700, 300], [700, 700], [300, 700]]", f'geojson = "{ZERO}"'
    )
    line = _plan(tmp_path, capsys, text)
    assert "area.geojson" in line and "not a regular file" in line


def test_geojson_over_its_size_ceiling(tmp_path, capsys):
    big = tmp_path / "big.geojson"
    with open(big, "wb") as f:
        f.truncate(MAX_GEOJSON_BYTES + 1)
    text = scenario_text().replace(
        "xy_km = [[300, 300], [700, 300], [700, 700], [300, 700]]", 'geojson = "big.geojson"'
    )
    assert "over the ceiling of 32 MB" in _plan(tmp_path, capsys, text)


@pytest.mark.parametrize("depth", [MAX_NESTING + 1, 5_000, 100_000])
def test_toml_nested_deep(tmp_path, capsys, depth):
    text = scenario_text() + "\n[mission]\nx = " + "[" * depth + "]" * depth + "\n"
    assert "nested over 64 deep" in _plan(tmp_path, capsys, text)


@pytest.mark.parametrize("depth", [MAX_NESTING + 1, 5_000, 100_000])
def test_geojson_nested_deep(tmp_path, capsys, depth):
    (tmp_path / "a.geojson").write_text(
        '{"type": "FeatureCollection", "features": [], "x": ' + "[" * depth + "]" * depth + "}"
    )
    text = scenario_text().replace(
        "xy_km = [[300, 300], [700, 300], [700, 700], [300, 700]]", 'geojson = "a.geojson"'
    )
    assert "nested over 64 deep" in _plan(tmp_path, capsys, text)


def test_nesting_depth_needs_no_recursion():
    doc: list = []
    for _ in range(200_000):
        doc = [doc]
    assert nesting_depth(doc) > MAX_NESTING
    assert nesting_depth({"a": [1, {"b": 2}]}) == 3


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("sensor_radius_km = 40", "sensor_radius_km = " + "9" * 400, "sensor_radius_km"),
        ("sensor_radius_km = 40", "sensor_radius_km = 1e308", "sensor_radius_km"),
        ("sensor_radius_km = 40", "sensor_radius_km = 1e7", "sensor_radius_km"),
        ("search_speed_kmh = 350", "search_speed_kmh = -1e300", "search_speed_kmh"),
        ("search_altitude_m = 400", "search_altitude_m = " + "1" * 400, "search_altitude_m"),
    ],
)
def test_huge_numbers(tmp_path, capsys, old, new, field):
    line = _plan(tmp_path, capsys, scenario_text().replace(old, new))
    assert f"aircraft.{field}" in line


def test_huge_integer_setting(tmp_path, capsys):
    text = scenario_text(extra="[mission]\nmax_items = " + "9" * 400 + "\n")
    line = _plan(tmp_path, capsys, text)
    assert "mission.max_items" in line and "400 digits" in line


@pytest.mark.parametrize("key", ["k1_per_m", "k2", "k3"])
@pytest.mark.parametrize(("value", "ceiling"), [("1e308", "1e+09"), ("1e8", "1e+06")])
def test_huge_weights_refused_before_any_file(tmp_path, capsys, key, value, ceiling):
    text = scenario_text(extra=f"[weights]\n{key} = {value}\n")
    line = _plan(tmp_path, capsys, text, "--json", "--method", "square,lanes")
    assert f"weights.{key}" in line and ceiling in line


@pytest.mark.parametrize("method", ["", ",", " , ,"])
def test_empty_method_list(tmp_path, capsys, method):
    assert "--method" in _plan(tmp_path, capsys, scenario_text(), "--method", method)


def test_long_name(tmp_path, capsys):
    text = f'name = "{"n" * 100_000}"\n' + scenario_text().replace('name = "cli-test"', "")
    line = _plan(tmp_path, capsys, text)
    assert line.startswith("sarmission: error: name: is 100000 characters") and "200" in line


def test_long_zone_name_from_geojson(tmp_path, capsys):
    feature = {
        "type": "Feature",
        "properties": {"name": "z" * 201, "radius_m": 500},
        "geometry": {"type": "Point", "coordinates": [116.5, 13.0]},
    }
    (tmp_path / "z.geojson").write_text(
        json.dumps({"type": "FeatureCollection", "features": [feature]})
    )
    text = scenario_text(extra='[zones_geojson]\nfile = "z.geojson"\n')
    assert "z.geojson:features[0].name" in _plan(tmp_path, capsys, text)


def _circles(n: int) -> str:
    return "".join(
        f'[[zones]]\nkind = "circle"\ncenter_xy_km = [{310 + 4 * (k % 90)}, {310 + 4 * (k // 90)}]\n'
        "radius_m = 50\n"
        for k in range(n)
    )


def test_zone_count_ceiling(tmp_path, capsys):
    text = scenario_text(extra=_circles(101))
    assert "101 no-fly zones, over the ceiling of 100" in _plan(tmp_path, capsys, text)


def test_zone_vertex_ceiling(tmp_path, capsys):
    text = scenario_text(extra=_circles(32))  # 32 * 64 = 2048 vertices
    assert "2048 zone vertices" in _plan(tmp_path, capsys, text)


def test_area_vertex_ceiling(tmp_path, capsys):
    import math

    pts = [
        [
            500 + 200 * math.cos(2 * math.pi * k / 20_000),
            500 + 200 * math.sin(2 * math.pi * k / 20_000),
        ]
        for k in range(20_000)
    ]
    text = scenario_text(area=json.dumps(pts))
    assert "over the ceiling of 10000" in _plan(tmp_path, capsys, text)


def test_out_empty_is_an_error(tmp_path, capsys):
    scenario = tmp_path / "s.toml"
    scenario.write_text(scenario_text())
    code = main(["plan", str(scenario), "--out", ""])
    _, err = capsys.readouterr()
    assert code == 2 and err.startswith("sarmission: error: --out: is empty")


def test_library_names_the_field_too(tmp_path):
    from sarmission.scenario import load_scenario

    scenario = tmp_path / "s.toml"
    scenario.write_text(
        scenario_text().replace("sensor_radius_km = 40", "sensor_radius_km = 1e308")
    )
    with pytest.raises(ScenarioError) as err:
        load_scenario(scenario)
    assert err.value.field == "aircraft.sensor_radius_km"
    assert os.path.exists(scenario)


def _rectangles(n: int) -> str:
    return "".join(
        f'[[zones]]\nkind = "rectangle"\ncenter_xy_km = [{310 + 4 * (k % 90)}, {310 + 4 * (k // 90)}]\n'
        f"length_m = 300\nwidth_m = 100\nangle_deg = {k % 180 - 90}\n"
        for k in range(n)
    )


def test_geofence_over_the_item_limit_is_refused_before_planning(tmp_path, capsys, monkeypatch):
    """100 rectangles need 400 fence items, over ArduPilot's 84: known from the
    zones alone, so no grid is built (it once took minutes and GBs to say so)."""
    import sarmission.pipeline

    def no_grid(*_a, **_k):
        raise AssertionError("the grid was built before the fence limit was checked")

    monkeypatch.setattr(sarmission.pipeline, "build_grid", no_grid)
    text = scenario_text(extra=_rectangles(100))
    line = _plan(tmp_path, capsys, text)
    assert "geofence needs 400 items, over the limit max_fence_items = 84" in line


def test_the_most_circle_zones_the_ceilings_allow_plan_and_stay_clear(tmp_path, capsys):
    """31 circles of 50 m (the zone-vertex ceiling) once took minutes in the
    transit graph (1,984 corners, 2 million corner pairs); the plan is written
    and no leg enters a zone. Time: bench/bench_zones.py."""
    import numpy as np
    from shapely.geometry import LineString

    from sarmission.pipeline import plan_scenario

    scenario = tmp_path / "s.toml"
    scenario.write_text(scenario_text(extra=_circles(31)), encoding="utf-8")
    out_dir = tmp_path / "out"
    assert main(["plan", str(scenario), "--out", str(out_dir)]) == 0, capsys.readouterr().err
    assert (out_dir / "mission.plan").is_file()
    plan = plan_scenario(scenario, "paper-dp")
    line = LineString(np.asarray(plan.results[0].path.xy()))
    assert len(plan.site.zones) == 31
    for zone in plan.site.zones:
        assert line.intersection(zone.keep_out).length < 1e-6
