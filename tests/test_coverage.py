import math
from pathlib import Path

import pytest
from shapely.geometry import Point, box

from sarmission.coverage import path_coverage, searchable_region
from sarmission.frame import local_frame
from sarmission.path import build_path
from sarmission.types import (
    Aircraft,
    CircleZone,
    FlightPath,
    LatLon,
    LocalScenario,
    LocalZone,
    PathPoint,
    Phase,
    Scenario,
)


def _site(r_s=100.0, zones=()):
    aircraft = Aircraft(r_s, 50.0, 40.0, 50.0, 300.0, 500.0)
    scenario = Scenario("c", (LatLon(0, 0),), LatLon(0, 0), (), aircraft)
    return LocalScenario(
        scenario, local_frame(LatLon(0, 0)), box(0, 0, 1000, 400), (-500, 0), zones
    )


def _path(points):
    return FlightPath(tuple(PathPoint(x, y, ph) for x, y, ph in points), 50.0)


def test_two_lanes_cover_the_strip_without_research():
    site = _site()
    s, t = Phase.SEARCH, Phase.TRANSIT_OUT
    path = _path(
        [
            (-500, 0, t),
            (0, 100, s),
            (1000, 100, s),
            (1000, 300, s),
            (0, 300, s),
            (-500, 0, Phase.TRANSIT_HOME),
        ]
    )
    cov = path_coverage(site, path)
    assert math.isclose(cov.searchable_area_m2, 400_000)
    assert cov.coverage_rate > 0.97  # only the far corners beyond the end caps are missed
    assert math.isclose(cov.covered_area_m2 + cov.missed_area_m2, 400_000)
    # lanes 2 r_s apart only touch; the 200 m link is one pass with its lanes
    assert cov.research_area_m2 < 1e-6


def test_flying_a_lane_twice_is_research():
    site = _site()
    s = Phase.SEARCH
    path = _path(
        [
            (-500, 0, Phase.TRANSIT_OUT),
            (0, 100, s),
            (1000, 100, s),
            (0, 100, s),
            (-500, 0, Phase.TRANSIT_HOME),
        ]
    )
    cov = path_coverage(site, path)
    # the whole first lane band is swept again on the way back
    assert cov.research_area_m2 > 0.8 * 1000 * 200 - 2 * 600 * 200 / 5


def test_transit_does_not_count_and_keep_outs_are_excluded():
    zone = Point(500, 200).buffer(100)
    lz = LocalZone("z", CircleZone("z", LatLon(0, 0), 100), zone, zone)
    site = _site(zones=(lz,))
    assert math.isclose(searchable_region(site).area, 400_000 - zone.area)
    path = _path(
        [(-500, 0, Phase.TRANSIT_OUT), (0, 0, Phase.SEARCH), (-500, 0, Phase.TRANSIT_HOME)]
    )
    cov = path_coverage(site, path)
    assert cov.covered_area_m2 < math.pi * 100**2 / 4 + 1
    assert cov.research_area_m2 == 0


def test_built_path_covers_its_grid():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from test_path import make_grid, make_site, snake

    site = make_site(5000, 4000, 500, 300)
    grid = make_grid(site)
    path = build_path(site, grid, snake(grid))
    cov = path_coverage(site, path)
    assert cov.coverage_rate > 0.98
    assert cov.swept.area == cov.covered_area_m2


def test_coverage_of_the_written_mission_matches_the_path_it_was_built_from(tmp_path):
    from sarmission.coverage import mission_coverage, path_coverage
    from sarmission.pipeline import plan_scenario
    from sarmission.readers import read_plan
    from sarmission.writers.plan import write_plan

    root = Path(__file__).resolve().parents[1]
    plan = plan_scenario(root / "examples" / "paper_section4.toml", "paper-dp")
    [r] = plan.results
    on_path = path_coverage(plan.site, r.path)
    write_plan(tmp_path / "m.plan", r.missions[0])
    from_file = mission_coverage(plan.site, [read_plan(tmp_path / "m.plan")])
    assert from_file.covered_area_m2 > 0
    # the file holds the same search legs: the same swept area to a square metre per km^2
    assert from_file.covered_area_m2 == pytest.approx(on_path.covered_area_m2, rel=1e-6)
    in_memory = mission_coverage(plan.site, r.missions)
    assert in_memory.covered_area_m2 == pytest.approx(from_file.covered_area_m2, rel=1e-9)
    # the row's figure is the flown raster's (one measure with missed %), the
    # exact one to 0.1 % of S_A
    tol = 1e-3 * plan.site.area.area
    assert r.coverage.covered_area_m2 == pytest.approx(from_file.covered_area_m2, abs=tol)
