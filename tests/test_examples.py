"""Every bundled example, every method: the flown path keeps the rules users rely on."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import LineString, Point

from sarmission.coverage import mission_swept, searchable_region
from sarmission.path import corner_fillet_radii, search_polyline
from sarmission.pipeline import comparison_rows, plan_scenario
from sarmission.planners import planner_names
from sarmission.search import PATTERNS
from sarmission.types import Phase

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("*.toml"))


@pytest.fixture(scope="module", params=EXAMPLES, ids=lambda p: p.stem)
def plan(request):
    return plan_scenario(request.param, "all")


def test_every_method_ran(plan):
    """Every method either planned or was left out with its reason; a cell
    route or sweep only for the zone buffer its predicted track cannot keep
    (an IAMSAR pattern's fixed legs from the manual may also not fit)."""
    ran = [r.method for r in plan.results]
    left_out = [name for name, _ in plan.skipped]
    assert sorted(ran + left_out) == sorted(planner_names())
    for name, reason in plan.skipped:
        assert reason, name
        assert name in PATTERNS or "mission.zone_buffer_m" in reason, (name, reason)


def test_every_predicted_track_keeps_the_zone_buffer(plan):
    """No predicted track comes closer to a zone than its margin plus the
    buffer (``mission.zone_buffer_m``, 30 m by default); a method that
    cannot keep it is left out with the reason (test_every_method_ran)."""
    for r in plan.results:
        t = r.tracking
        if t.tolerance_m is None:  # tracking off (mission.tracking = false, or PX4)
            continue
        assert t.clearance_m >= t.buffer_m, (r.method, t.clearance_m, t.buffer_m)
        assert t.zone_shortfall_m == 0.0, r.method
    for _, reason in plan.skipped:
        if "mission.zone_buffer_m" in reason:
            assert "clear of the zones" in reason and "\n" not in reason, reason


def test_no_leg_enters_a_no_fly_zone_plus_margin(plan):
    for r in plan.results:
        line = LineString(r.path.xy())
        for zone in plan.site.zones:
            inside_m = line.intersection(zone.keep_out).length
            assert inside_m < 1e-6, f"{r.method} flies {inside_m:.1f} m inside {zone.name}"


def test_every_corner_flyable_at_the_minimum_turn_radius(plan):
    r_min = plan.site.scenario.aircraft.min_turn_radius_m
    for r in plan.results:
        radii = corner_fillet_radii(r.path.xy())
        assert radii.min() >= r_min * (1 - 1e-9), f"{r.method}: tightest corner {radii.min():.0f} m"


def test_every_searchable_cell_is_within_sensor_range_of_the_search_path(plan):
    """Not asked of the IAMSAR patterns: their extent is the manual's (datum,
    radius, track), not the grid's; POS says how much they find."""
    r_s = plan.site.scenario.aircraft.sensor_radius_m
    for r in plan.results:
        if r.method in PATTERNS:
            continue
        search = search_polyline(r.path)
        far = [
            c
            for c in plan.grid.searchable_cells()
            if search.distance(Point(plan.grid.center(c))) > r_s * (1 + 1e-9)
        ]
        assert not far, f"{r.method} leaves cells {far} out of sensor range"


def test_take_off_and_landing_at_the_airport(plan):
    ax, ay = plan.site.airport_xy
    for r in plan.results:
        xy = r.path.xy()
        assert np.hypot(*(xy[0] - (ax, ay))) < 1.0 and np.hypot(*(xy[-1] - (ax, ay))) < 1.0
        phases = [p.phase for p in r.path.points]
        assert phases[0] is Phase.TRANSIT_OUT and phases[-1] is Phase.TRANSIT_HOME
        for mission in r.missions:
            assert mission.items[0].command == 22  # MAV_CMD_NAV_TAKEOFF


def test_every_row_carries_pod_and_pos(plan):
    for row in comparison_rows(plan):
        assert 0.0 < row["pos"] <= 1.0 and 0.0 < row["pod_mean"] <= 1.0, row["method"]
        assert 0.0 < row["time_to_pos50_s"] <= row["time_to_pos90_s"] <= row["path_flight_time_s"]


def test_the_rows_coverage_is_the_flown_raster_and_agrees_with_the_exact_swept_area(plan):
    """Every coverage figure of a row is the one pass raster's (sarmission.flown):
    what it does not cover it counts missed, so flown cover % is 100 - missed %
    of the searchable water (and of S_A too where no zone lies in the area);
    its covered area agrees with the exact shapely buffer of the written search
    legs to 0.1 % of S_A."""
    searchable = searchable_region(plan.site).area
    area = plan.site.area.area
    for row, r in zip(comparison_rows(plan), plan.results, strict=True):
        missed_of_searchable = row["flown_missed_rate"] * area / searchable
        assert row["path_coverage_rate"] == pytest.approx(1.0 - missed_of_searchable, abs=1e-12)
        if searchable == pytest.approx(area, rel=1e-12):
            assert row["path_coverage_rate"] + row["flown_missed_rate"] == pytest.approx(1.0)
        assert row["path_missed_area_m2"] == r.flown.missed_area_m2
        assert row["path_research_area_m2"] == pytest.approx(row["flown_research_rate"] * area)
        exact = mission_swept(plan.site, r.missions).area
        assert r.flown.covered_area_m2 == pytest.approx(exact, abs=1e-3 * area), r.method


def test_our_optimiser_flies_no_worse_than_the_routes_it_starts_from(plan):
    """``optimised`` is judged by flown J (the written mission), so it must fly
    no worse than any of its start routes (within the 0.5 % the optimiser's
    coarse lattice and the missions' waypoints may differ from the path)."""
    from sarmission.planners.optimise import DEFAULT_STARTS

    # The optimiser searches at the scenario's arcs; where tracking-aware
    # planning (sarmission.trackplan) re-paths a method at wider arcs, the
    # optimiser never saw those and its start routes are not comparable.
    mission = plan.site.scenario.mission
    own = (mission.turn_radius_factor, mission.heading_step_deg)
    flown = {
        r.method: r.flown.J
        for r in plan.results
        if (r.tracking.turn_radius_factor, r.tracking.heading_step_deg) == own
    }
    if "optimised" not in flown:
        pytest.skip("optimised was re-pathed at wider arcs for tracking")
    for method in DEFAULT_STARTS:
        if method in flown:
            assert flown["optimised"] <= flown[method] * 1.005, (method, flown)
