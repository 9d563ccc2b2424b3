"""The autopilot parameters written beside each mission contain what the plan
asks for: speeds, bank, fence, RTL_AUTOLAND; warnings for out-of-range values."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as M

from cli.main import main
from sarmission.parameters import (
    FlightParameters,
    bank_deg,
    flight_parameters,
    planned_airspeeds_mps,
    read_parm_values,
)
from sarmission.pipeline import plan_site, write_plan_result
from sarmission.scenario import load_scenario, localize
from sarmission.types import Firmware
from sarmission.vehicle import ARDUPLANE_DEFAULT_PARAMS

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.toml"))
PAPER = ROOT / "examples" / "paper_section4.toml"
CORNWALL = ROOT / "examples" / "geojson_area.toml"
ARDUPLANE_DEFAULTS = ARDUPLANE_DEFAULT_PARAMS  # what the stand-in vehicle serves


def _plan(path: Path, firmware: Firmware = Firmware.ARDUPILOT):
    scenario = load_scenario(path)
    mission = dataclasses.replace(scenario.mission, firmware=firmware)
    return plan_site(localize(dataclasses.replace(scenario, mission=mission)), ["paper-dp"])


def _qgc_rows(text: str) -> dict[str, tuple[float, int]]:
    rows = {}
    for line in text.splitlines():
        if line.startswith("#") or not line.strip():
            continue
        sys_id, comp_id, name, value, kind = line.split("\t")
        assert (sys_id, comp_id) == ("1", "1")
        if int(kind) == 6:  # MAV_PARAM_TYPE_INT32: an integer, as QGC parses it
            int(value)
        rows[name] = (float(value), int(kind))
    return rows


@pytest.fixture(scope="module", params=EXAMPLES, ids=lambda p: p.stem)
def written(request, tmp_path_factory):
    plan = _plan(request.param)
    out = tmp_path_factory.mktemp(request.param.stem)
    write_plan_result(out, plan)
    return plan, out


def test_each_example_parameters_contain_the_planned_values(written):
    plan, out = written
    site, result = plan.site, plan.results[0]
    parm = read_parm_values((out / "mission.parm").read_text())
    qgc = _qgc_rows((out / "mission.params").read_text())
    assert {k: v for k, (v, _) in qgc.items()} == parm
    speeds = planned_airspeeds_mps(result.missions)
    assert speeds, "the mission changes speed"
    assert parm["AIRSPEED_MIN"] <= min(speeds) and parm["AIRSPEED_MAX"] >= max(speeds)
    aircraft = site.scenario.aircraft
    r = aircraft.min_turn_radius_m * site.scenario.mission.turn_radius_factor
    need = math.degrees(math.atan(max(speeds) ** 2 / (9.80665 * r)))
    assert parm["ROLL_LIMIT_DEG"] >= need
    assert parm["AIRSPEED_CRUISE"] == pytest.approx(aircraft.transit_speed_mps, abs=0.01)
    commands = {i.command for m in result.missions for i in m.items}
    if M.MAV_CMD_DO_LAND_START in commands:
        assert parm["RTL_AUTOLAND"] != 0
    if site.zones:
        assert parm["FENCE_ENABLE"] == 1
        assert int(parm["FENCE_TYPE"]) & 4 and not int(parm["FENCE_TYPE"]) & 3
        assert parm["FENCE_ACTION"] != 0
        assert (out / "mission.fence.waypoints").exists()
    else:
        assert "FENCE_ENABLE" not in parm


def test_arduplane_defaults_are_refused_with_the_value_needed():
    plan = _plan(CORNWALL)
    params = plan.results[0].parameters
    lines = params.problems(ARDUPLANE_DEFAULTS)
    named = {line.split()[0].rstrip(":") for line in lines}
    # 50 and 61 m/s are above AIRSPEED_MAX 22; fence off; DO_LAND_START without RTL_AUTOLAND;
    # and the guidance the track was predicted with (tracking-aware planning,
    # on by default, tuned it here: ArduPlane's 17 s / 90 m cut into a zone)
    assert plan.results[0].tracking.tuned
    assert named == {"AIRSPEED_MAX", "FENCE_ENABLE", "RTL_AUTOLAND", "NAVL1_PERIOD", "WP_RADIUS"}
    assert any("AIRSPEED_MAX is 22, needs >= 62" in line for line in lines)
    fixed = dict(ARDUPLANE_DEFAULTS, **params.values())
    assert params.problems(fixed) == []


def test_missing_and_wrong_bits_are_problems():
    params = _plan(CORNWALL).results[0].parameters
    values = dict(ARDUPLANE_DEFAULTS, **params.values())
    del values["RTL_AUTOLAND"]
    values["FENCE_TYPE"] = 7  # max altitude and home circle on too: this flight breaches them
    lines = params.problems(values)
    assert len(lines) == 2
    assert lines[0].startswith("FENCE_TYPE is 7") and "not on the vehicle" in lines[1]


def test_paper_speed_beyond_the_documented_range_is_a_warning(capsys):
    plan = _plan(PAPER)
    [warning] = plan.warnings()
    assert "AIRSPEED_MAX = 125" in warning and "5..100" in warning
    assert plan.results[0].parameters.get("AIRSPEED_MAX").value == 125
    assert _plan(CORNWALL).results[0].parameters.warnings == ()
    code = main(["plan", str(PAPER), "--method", "paper-dp"])
    out, err = capsys.readouterr()
    assert code == 0
    assert "warning: AIRSPEED_MAX = 125" in err and "warning" not in out


def test_px4_names_and_ranges():
    plan = _plan(CORNWALL, Firmware.PX4)
    params: FlightParameters = plan.results[0].parameters
    names = [p.name for p in params.parameters]
    assert names == ["FW_AIRSPD_MIN", "FW_AIRSPD_MAX", "FW_AIRSPD_TRIM", "FW_R_LIM", "GF_ACTION"]
    assert params.get("FW_AIRSPD_MAX").value >= 220 / 3.6
    # PX4 documents airspeeds up to 40 m/s: 61 m/s is a warning
    assert any(w.startswith("FW_AIRSPD_MAX") for w in params.warnings)


def test_bank_formula():
    # tan(bank) = v^2 / (g r): 45 degrees where v^2 = g r
    assert bank_deg(math.sqrt(9.80665 * 500), 500) == pytest.approx(45.0)
    site = _plan(CORNWALL).site
    assert flight_parameters(site, ()).get("FENCE_ENABLE") is None  # no missions, no fence items


def _waypoints(tmp_path: Path, *rows: str) -> Path:
    head = "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.3977419\t8.5455938\t488\t1\n"
    takeoff = "1\t0\t3\t22\t15\t0\t0\tnan\t47.3987\t8.5466\t100\t1\n"
    tail = [
        "\t0\t3\t16\t0\t0\t0\t0\t47.39\t8.54\t150\t1\n",
        "\t0\t2\t20\t0\t0\t0\t0\t0\t0\t0\t1\n",
    ]
    lines = [f"{k}\t{r}\n" for k, r in enumerate(rows, start=2)]
    lines += [f"{k}{r}" for k, r in enumerate(tail, start=2 + len(rows))]
    path = tmp_path / "m.waypoints"
    path.write_text(head + takeoff + "".join(lines))
    return path


@pytest.mark.parametrize("firmware", [Firmware.ARDUPILOT, Firmware.PX4])
def test_a_mission_file_without_speeds_asks_for_no_airspeed(tmp_path, firmware):
    """A .waypoints has no cruise speed; without DO_CHANGE_SPEED it flies at
    the vehicle's own airspeeds, which are then neither refused nor set."""
    from sarmission.parameters import mission_parameters
    from sarmission.readers import read_mission_file

    mission = read_mission_file(_waypoints(tmp_path))
    params = mission_parameters([mission], None, firmware)
    assert [p.name for p in params.parameters] == []
    assert params.warnings == ()
    assert params.problems(ARDUPLANE_DEFAULTS) == []


def test_speed_or_its_type_nan_or_inf_asks_for_no_airspeed(tmp_path, capsys):
    """DO_CHANGE_SPEED's speed type (param1) or speed (param2) NaN or
    infinite: no airspeed, and upload fails on the link with its own line,
    not on the number."""
    from sarmission.mission import mission_stats
    from sarmission.parameters import mission_parameters
    from sarmission.readers import read_mission_file

    for speed_type, speed in (("nan", "27.3"), ("inf", "27.3"), ("0", "inf"), ("0", "nan")):
        row = f"0\t2\t178\t{speed_type}\t{speed}\t-1\t0\t0\t0\t0\t1"
        mission = read_mission_file(_waypoints(tmp_path, row))
        assert planned_airspeeds_mps([mission]) == []
        assert mission_parameters([mission], None).parameters == ()
        assert math.isfinite(mission_stats(mission).flight_time_s)
    good = _waypoints(tmp_path, "0\t2\t178\t0\t27.3\t-1\t0\t0\t0\t0\t1")
    assert planned_airspeeds_mps([read_mission_file(good)]) == [27.3]
    path = _waypoints(tmp_path, "0\t2\t178\tnan\t27.3\t-1\t0\t0\t0\t0\t1")
    code = main(["upload", str(path), "--connect", "udpin://127.0.0.1:34719", "--timeout", "0.01"])
    err = capsys.readouterr().err
    assert code == 1
    assert err.startswith("sarmission: error: no autopilot answered") and len(err.splitlines()) == 1
