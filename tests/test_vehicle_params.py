"""The vehicle's parameters against the plan, over real MAVLink to the stand-in
vehicle (MAVSDK ParamServer with ArduPlane's defaults): upload refuses with one
line per parameter, passes with --set-params, and a read-back shows the values."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from cli.main import main
from sarmission.pipeline import plan_site, write_plan_result
from sarmission.scenario import load_scenario, localize
from sarmission.types import Firmware
from sarmission.vehicle import ARDUPLANE_DEFAULT_PARAMS, arming_problems
from sarmission.vehicle_params import vehicle_parameters
from tests.test_link import Vehicle

ROOT = Path(__file__).resolve().parents[1]
CORNWALL = ROOT / "examples" / "geojson_area.toml"
DO_LAND_START, NAV_WAYPOINT = 189, 16


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    plan = plan_site(localize(load_scenario(CORNWALL)), ["paper-dp"])
    out = tmp_path_factory.mktemp("cornwall")
    write_plan_result(out, plan)
    return plan.results[0], out


def test_upload_refuses_default_params_then_sets_them(written, capsys):
    result, out = written
    vehicle = Vehicle("ardupilot")
    try:
        args = ["upload", str(out / "mission.plan"), "--connect", vehicle.connect, "--timeout", "5"]
        assert main(args) == 1
        err = capsys.readouterr().err
        lines = [line.strip() for line in err.splitlines()[:-1]]  # then the error line
        assert err.splitlines()[-1].startswith("sarmission: error: the vehicle's parameters")
        assert [line.split()[0] for line in lines] == [
            "AIRSPEED_MAX",
            "FENCE_ENABLE",
            "RTL_AUTOLAND",
            # the guidance the track was predicted with, read from the .parm beside the .plan
            "NAVL1_PERIOD",
            "WP_RADIUS",
        ]
        assert lines[0].startswith("AIRSPEED_MAX is 22, needs >= 62")
        assert lines[1].startswith("FENCE_ENABLE is 0, needs = 1")
        assert "--set-params" in err

        assert main(args + ["--set-params"]) == 0, capsys.readouterr().err
        printed = capsys.readouterr().out
        assert "AIRSPEED_MAX = 62" in printed and "verified" in printed

        report = vehicle_parameters(vehicle.connect, result.parameters, 5.0)
        assert report.problems == []
        assert report.values["AIRSPEED_MAX"] == 62
        assert report.values["FENCE_ENABLE"] == 1
        assert report.values["RTL_AUTOLAND"] == 3
        guidance = {p.name: p.value for p in result.parameters.parameters}
        assert report.values["NAVL1_PERIOD"] == guidance["NAVL1_PERIOD"] != 17
        assert report.values["WP_RADIUS"] == guidance["WP_RADIUS"] != 90
        # set only what was wrong: the defaults that fit the plan stay
        assert report.values["AIRSPEED_MIN"] == ARDUPLANE_DEFAULT_PARAMS["AIRSPEED_MIN"]
        assert report.values["ROLL_LIMIT_DEG"] == ARDUPLANE_DEFAULT_PARAMS["ROLL_LIMIT_DEG"]
        assert main(args) == 0, capsys.readouterr().err  # now it passes without --set-params
    finally:
        vehicle.stop()


def test_px4_stand_in_serves_px4_defaults(written):
    result, _ = written
    scenario = load_scenario(CORNWALL)
    mission = dataclasses.replace(scenario.mission, firmware=Firmware.PX4)
    plan = plan_site(localize(dataclasses.replace(scenario, mission=mission)), ["paper-dp"])
    vehicle = Vehicle("px4")
    try:
        report = vehicle_parameters(vehicle.connect, plan.results[0].parameters, 5.0)
    finally:
        vehicle.stop()
    assert report.values["FW_AIRSPD_MAX"] == 20.0 and report.values["GF_ACTION"] == 2
    assert [line.split()[0] for line in report.problems] == ["FW_AIRSPD_MAX"]


def test_arduplane_prearm_rule_for_do_land_start():
    mission = [NAV_WAYPOINT, DO_LAND_START]
    assert arming_problems(mission, {"RTL_AUTOLAND": 0}) == [
        "DO_LAND_START set and RTL_AUTOLAND disabled"
    ]
    assert arming_problems(mission, {"RTL_AUTOLAND": 3}) == []
    assert arming_problems([NAV_WAYPOINT], {"RTL_AUTOLAND": 0}) == []


def _arm(url: str) -> str:
    from mavsdk.plugins.action.action import Action, ActionError

    from sarmission.link import add_connection, new_mavsdk

    instance = new_mavsdk()
    try:
        add_connection(instance, url)
        system = instance.first_autopilot(5.0)
        action = Action(system)
        try:
            action.arm()
            return "armed"
        except ActionError as exc:
            return exc.result.name
        finally:
            action.destroy()
    finally:
        instance.destroy()


def test_stand_in_arms_only_when_the_prearm_rule_holds(written):
    import time

    from sarmission.link import upload

    result, _ = written
    [mission] = result.missions
    vehicle = Vehicle("ardupilot")
    try:
        assert _arm(vehicle.connect) == "armed"  # no mission yet
        upload(vehicle.connect, mission, 5.0)  # DO_LAND_START, RTL_AUTOLAND still 0
        time.sleep(0.5)
        assert _arm(vehicle.connect) == "COMMAND_DENIED"
        report = vehicle_parameters(vehicle.connect, result.parameters, 5.0, set_params=True)
        assert report.read_back["RTL_AUTOLAND"] == 3
        time.sleep(0.5)
        assert _arm(vehicle.connect) == "armed"
    finally:
        vehicle.stop()
