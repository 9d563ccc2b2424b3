"""PX4 missions planned with the NPFG track model (sarmission.tracking_px4):
the PX4 variant of examples/uav_sitl.toml end to end, from the predicted
cross-track bound in the comparison rows to the guidance in the parameter
files and the check upload makes. The model is derived from PX4's source and
not flown here (docs/sitl.md)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
import tomllib
from pymavlink.mavparm import MAVParmDict

from sarmission.parameters import mission_parameters, read_parm_values
from sarmission.pipeline import comparison_rows, plan_site, write_plan_result
from sarmission.scenario import localize, parse_scenario
from sarmission.tracking_px4 import PX4_NPFG_PERIOD_S, PX4_NPFG_SW_DST_MLT, NPFGSettings
from sarmission.trackplan import predict_mission, track_tolerance_m
from sarmission.types import Firmware
from sarmission.vehicle import PX4_DEFAULT_PARAMS
from tests.test_parameters import _qgc_rows

ROOT = Path(__file__).resolve().parents[1]
UAV = ROOT / "examples" / "uav_sitl.toml"
METHODS = ["lanes", "sweep"]


def _px4_site(mission_lines: str = ""):
    text = UAV.read_text().replace('firmware = "ardupilot"', 'firmware = "px4"')
    assert 'firmware = "px4"' in text
    text = text.replace("[mission]\n", "[mission]\n" + mission_lines)
    scenario = parse_scenario(tomllib.loads(text), ROOT / "examples", default_name="uav_px4")
    return localize(scenario)


@pytest.fixture(scope="module")
def px4_default():
    return plan_site(_px4_site(), METHODS)


@pytest.fixture(scope="module")
def px4_tight(tmp_path_factory):
    plan = plan_site(_px4_site("track_tolerance_m = 10\n"), METHODS)
    out = tmp_path_factory.mktemp("px4_tight")
    write_plan_result(out, plan)
    return plan, out


def test_px4_missions_are_predicted_with_npfg_and_the_bound_is_reported(px4_default):
    site = px4_default.site
    assert site.scenario.mission.firmware is Firmware.PX4
    assert track_tolerance_m(site) == 25.0  # on by default for PX4 too
    rows = {row["method"]: row for row in comparison_rows(px4_default)}
    for r in px4_default.results:
        t = r.tracking
        assert isinstance(t.l1, NPFGSettings)
        assert 0.0 < t.predicted_xtrack_m <= 25.0, r.method
        assert t.clearance_m >= 30.0
        row = rows[r.method]
        assert row["predicted_xtrack_m"] == t.predicted_xtrack_m
        assert row["predicted_xtrack_p95_m"] == t.predicted.crosstrack_p95_m
        assert row["npfg_period_s"] == t.l1.period_s and "navl1_period_s" not in row
        # the figures are those of the written missions
        for m in r.missions:
            _, check, _ = predict_mission(site, m, t.l1)
            assert check.crosstrack_max_m <= t.predicted_xtrack_m + 1e-9


def test_a_tight_tolerance_tunes_npfg_and_the_files_set_what_was_predicted(px4_tight):
    plan, out = px4_tight
    for r in plan.results:
        t = r.tracking
        assert t.tuned and isinstance(t.l1, NPFGSettings), r.method
        assert t.predicted_xtrack_m <= 10.0, r.method
        assert t.l1.roll_limit_deg <= plan.site.scenario.aircraft.max_roll_deg + 1e-9
        folder = out / r.method
        # .params through the strict QGC reader, .parm through pymavlink's loader
        qgc = {k: v for k, (v, _) in _qgc_rows((folder / "mission.params").read_text()).items()}
        parm = MAVParmDict()
        assert parm.load(str(folder / "mission.parm"), use_excludes=False)
        for values in (qgc, dict(parm)):
            assert values["NPFG_PERIOD"] == pytest.approx(t.l1.period_s)
            assert values["NPFG_SW_DST_MLT"] == pytest.approx(t.l1.switch_distance_multiplier)
            assert math.isclose(values["FW_R_LIM"], t.l1.roll_limit_deg, abs_tol=0.05)
            assert "NAV_ACC_RAD" not in values  # PX4 accepts at the switch distance
        # FW_R_LIM below PX4's documented 35 degrees is written, with a warning
        assert any(w.startswith("FW_R_LIM = ") for w in r.parameters.warnings)


def test_upload_checks_the_npfg_guidance_read_beside_a_plan_file(px4_tight):
    plan, out = px4_tight
    r = plan.results[0]
    path = out / r.method / "mission.plan"
    fp = mission_parameters(r.missions, None, Firmware.PX4, beside=path)
    assert fp.get("NPFG_PERIOD").value == r.tracking.l1.period_s
    lines = fp.problems(PX4_DEFAULT_PARAMS)
    assert PX4_DEFAULT_PARAMS["NPFG_PERIOD"] == PX4_NPFG_PERIOD_S  # the stand-in serves PX4's
    assert any(line.startswith("NPFG_PERIOD is 10") for line in lines), lines
    # a vehicle holding what the file sets passes
    fixed = dict(
        PX4_DEFAULT_PARAMS, **read_parm_values((out / r.method / "mission.parm").read_text())
    )
    assert fp.problems(fixed) == []
    # and the scenario's own parameters (upload of a .toml) ask for the same
    assert r.parameters.get("NPFG_PERIOD").value == r.tracking.l1.period_s


def test_tracking_off_predicts_with_px4_defaults_and_sets_no_guidance(tmp_path):
    plan = plan_site(_px4_site("tracking = false\n"), ["lanes"])
    r = plan.results[0]
    t = r.tracking
    assert not t.tuned and t.tolerance_m is None
    assert t.l1.period_s == PX4_NPFG_PERIOD_S
    assert t.l1.switch_distance_multiplier == PX4_NPFG_SW_DST_MLT
    assert t.predicted_xtrack_m > 0
    assert r.parameters.get("NPFG_PERIOD") is None
    write_plan_result(tmp_path, plan)
    assert "NPFG_PERIOD" not in read_parm_values((tmp_path / "mission.parm").read_text())


def test_upload_to_a_px4_vehicle_refuses_its_npfg_defaults_then_sets_them(px4_tight, capsys):
    from cli.main import main
    from sarmission.vehicle_params import vehicle_parameters
    from tests.test_link import Vehicle

    plan, out = px4_tight
    r = plan.results[0]
    path = out / r.method / "mission.plan"
    vehicle = Vehicle("px4")
    try:
        args = ["upload", str(path), "--connect", vehicle.connect, "--timeout", "5"]
        assert main(args) == 1
        err = capsys.readouterr().err
        names = [line.split()[0] for line in err.splitlines()[:-1]]
        assert "NPFG_PERIOD" in names, err
        # what --set-params does before the mission is sent
        fp = mission_parameters(r.missions, None, Firmware.PX4, beside=path)
        report = vehicle_parameters(vehicle.connect, fp, 5.0, set_params=True)
        assert report.remaining == [], report.remaining
        assert report.read_back["NPFG_PERIOD"] == pytest.approx(r.tracking.l1.period_s)
        again = vehicle_parameters(vehicle.connect, r.parameters, 5.0)
        assert again.problems == []
        assert again.values["NPFG_SW_DST_MLT"] == pytest.approx(
            r.tracking.l1.switch_distance_multiplier
        )
        # with the guidance set, the mission itself goes up and reads back the
        # same: its DO_LAND_START is the MAV_FRAME_MISSION item PX4 takes
        capsys.readouterr()
        assert main(args) == 0, capsys.readouterr().err
        items = json.loads(path.read_text())["mission"]["items"]
        land_start = [i for i in items if i["command"] == 189]
        assert [i["frame"] for i in land_start] == [2]
    finally:
        vehicle.stop()


def test_without_max_roll_px4_guidance_keeps_fw_r_lim_documented_minimum():
    import dataclasses

    from sarmission.parameters import PX4_ROLL_RANGE_DEG
    from sarmission.trackplan import airframe_roll_limit_deg, guidance_roll_limit_deg

    site = _px4_site()
    aircraft = dataclasses.replace(site.scenario.aircraft, max_roll_deg=None)
    free = dataclasses.replace(site, scenario=dataclasses.replace(site.scenario, aircraft=aircraft))
    assert airframe_roll_limit_deg(aircraft) < PX4_ROLL_RANGE_DEG[0]  # 12.6 deg: r_min at 22 m/s
    assert guidance_roll_limit_deg(free) == PX4_ROLL_RANGE_DEG[0]
    # a stated limit is the airframe's, below PX4's documented range or not
    assert guidance_roll_limit_deg(site) == 14.8
