"""Fly UAV-scale cases in ArduPlane SITL and check the track against the plan.

Both cases (examples/uav_sitl.toml, bench/scenarios/uav_sitl_rect.toml) have
lanes narrower than the turn diameter and a zone beside the lanes, and set
no tracking lines: the missions are planned with the default tracking
settings (sarmission.trackplan).

Skipped, with the reason, when ARDUPLANE_SITL does not name the simulator
binary (tests/sitl.py, docs/sitl.md). The flight loads the mission's .parm
over MAVLink (PARAM_SET, read back), uploads the .plan with ``sarmission
upload``, arms in AUTO and records GLOBAL_POSITION_INT at 10 Hz until the
aircraft disarms after landing; sarmission.trackcheck compares the track with
the planned polyline. About 14-16 simulated minutes each, about 2 minutes of
wall clock at --speedup 8.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from sarmission.pipeline import plan_scenario, write_plan_result
from sarmission.trackcheck import check_track, planned_xy, track_xy
from tests.sitl import fly_mission, sitl_binary, skip_reason

ROOT = Path(__file__).resolve().parents[1]
SPEEDUP = int(os.environ.get("SITL_SPEEDUP", "8"))

pytestmark = pytest.mark.skipif(sitl_binary() is None, reason=skip_reason())


@pytest.mark.parametrize(
    ("scenario", "method"),
    [
        ("examples/uav_sitl.toml", "lanes"),
        ("bench/scenarios/uav_sitl_rect.toml", "trapezoidal"),
        # a path planner: its lanes, and its take-off and landing along the runway
        ("examples/uav_sitl.toml", "sweep"),
    ],
)
def test_a_uav_mission_planned_with_the_defaults_is_flown_as_planned(tmp_path, scenario, method):
    plan = plan_scenario(ROOT / scenario, method)
    out = tmp_path / "out"
    write_plan_result(out, plan)
    site, r = plan.site, plan.results[0]
    mission = site.scenario.mission
    assert mission.tracking and mission.track_tolerance_m is None and mission.zone_buffer_m is None
    assert r.tracking.within_bounds, r.tracking
    airport = site.scenario.airport
    heading = site.scenario.runway_heading_deg or 0.0
    track = fly_mission(
        tmp_path / "sitl",
        out / "mission.plan",
        out / "mission.parm",
        (airport.lat_deg, airport.lon_deg, 0.0, heading),
        speedup=SPEEDUP,
    )
    assert track.landed, "no disarm after the landing: " + " | ".join(track.statustexts[-5:])
    # the simulation kept up with the requested speed-up (else timing is off)
    assert track.sim_s / track.wall_s > 0.6 * SPEEDUP
    check = check_track(
        site, planned_xy(site, r.missions[0]), track_xy(site, track.lat_deg, track.lon_deg)
    )
    summary = check.row()
    assert check.crosstrack_p95_m <= 15.0, summary
    assert check.crosstrack_max_m <= 40.0, summary
    assert check.inside_zone_m == 0.0, summary
    assert check.landing_distance_m <= 150.0, summary
    assert abs(check.length_ratio - 1.0) <= 0.03, summary
    # the model's bound is close to what SITL flew
    assert abs(check.crosstrack_max_m - r.predicted_xtrack_m) <= 10.0, summary


def test_each_sortie_of_a_split_mission_is_flown_as_planned(tmp_path):
    # uav_sitl with at most 80 items a mission: two sorties, each taking off
    # and landing at the airport; the second turns from its climb-out onto the
    # lane where the first broke off (sarmission.path.SortieLeg), and the
    # first flies home from there. Each sortie is flown from the ground, as a
    # crew would fly it after landing.
    text = (ROOT / "examples/uav_sitl.toml").read_text()
    assert '\nlanding = "land"\n' in text
    scenario = tmp_path / "uav_sitl_split.toml"
    scenario.write_text(
        text.replace('\nlanding = "land"\n', '\nlanding = "land"\nsplit = true\nmax_items = 80\n')
    )
    plan = plan_scenario(scenario, "lanes")
    out = tmp_path / "out"
    write_plan_result(out, plan)
    site, r = plan.site, plan.results[0]
    assert len(r.missions) == 2 and r.tracking.within_bounds, r.tracking
    airport = site.scenario.airport
    heading = site.scenario.runway_heading_deg or 0.0
    worst = 0.0
    for k, sortie in enumerate(r.missions, start=1):
        track = fly_mission(
            tmp_path / f"sitl_{k}",
            out / f"mission_{k}.plan",
            out / "mission.parm",
            (airport.lat_deg, airport.lon_deg, 0.0, heading),
            speedup=SPEEDUP,
        )
        assert track.landed, f"sortie {k}: " + " | ".join(track.statustexts[-5:])
        assert track.sim_s / track.wall_s > 0.6 * SPEEDUP
        check = check_track(
            site, planned_xy(site, sortie), track_xy(site, track.lat_deg, track.lon_deg)
        )
        summary = {"sortie": k, **check.row()}
        assert check.crosstrack_p95_m <= 15.0, summary
        assert check.crosstrack_max_m <= 40.0, summary
        assert check.inside_zone_m == 0.0, summary
        assert check.landing_distance_m <= 150.0, summary
        assert abs(check.length_ratio - 1.0) <= 0.03, summary
        worst = max(worst, check.crosstrack_max_m)
    # the model's bound (its worst sortie's) is close to the worst SITL flew
    assert abs(worst - r.predicted_xtrack_m) <= 10.0, (worst, r.predicted_xtrack_m)
