"""QGroundControl .plan writer: format details and a round trip through MAVSDK's
own .plan importer (MissionRaw.import_qgroundcontrol_mission), which needs a
connected System. Two stand-ins give it one: an AUTOPILOT-type MAVSDK instance
(it reports MAV_AUTOPILOT_GENERIC: no home is inserted) and a pymavlink
heartbeat that says ArduPilot (MAVSDK then puts home in front as item 0).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import socket
import sys
import threading

import pytest
from mavsdk.autopilot import Autopilot
from mavsdk.component_type import ComponentType
from mavsdk.logging import log_subscribe
from mavsdk.mavsdk import Configuration, Mavsdk
from mavsdk.plugins.mission_raw.mission_raw import MissionRaw
from pymavlink import mavutil

sys.path.insert(0, os.path.dirname(__file__))
from test_mission import make_path, make_site  # noqa: E402

from sarmission.mission import build_missions, fence_item_count, has_position  # noqa: E402
from sarmission.types import Firmware, Landing, MissionSettings  # noqa: E402
from sarmission.writers.atomic import write_with  # noqa: E402
from sarmission.writers.plan import plan_json, plan_text, write_plan  # noqa: E402

M = mavutil.mavlink


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module", autouse=True)
def _quiet_mavsdk():
    log_subscribe(lambda level, message, file, line: True)


@pytest.fixture(scope="module")
def generic_system():
    port = _free_udp_port()
    autopilot = Mavsdk(Configuration.create_with_component_type(ComponentType.AUTOPILOT))
    assert autopilot.add_any_connection(f"udpin://127.0.0.1:{port}") == 0
    gcs = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    assert gcs.add_any_connection(f"udpout://127.0.0.1:{port}") == 0
    system = gcs.first_autopilot(10.0)
    assert system is not None
    yield system
    gcs.destroy()
    autopilot.destroy()


@pytest.fixture(scope="module")
def ardupilot_system():
    port = _free_udp_port()
    gcs = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    assert gcs.add_any_connection(f"udpin://127.0.0.1:{port}") == 0
    link = mavutil.mavlink_connection(
        f"udpout:127.0.0.1:{port}", source_system=1, source_component=M.MAV_COMP_ID_AUTOPILOT1
    )
    stop = threading.Event()

    def beat():
        while not stop.is_set():
            link.mav.heartbeat_send(M.MAV_TYPE_FIXED_WING, M.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 0)
            stop.wait(0.2)

    thread = threading.Thread(target=beat, daemon=True)
    thread.start()
    system = gcs.first_autopilot(10.0)
    assert system is not None
    yield system
    stop.set()
    thread.join()
    link.close()
    gcs.destroy()


def _same_param(got: float, want: float) -> bool:
    if math.isnan(want):
        return math.isnan(got)
    return got == pytest.approx(want, rel=1e-6, abs=1e-6)


def _check_imported(imported, mission):
    assert len(imported) == len(mission.items)
    for got, want in zip(imported, mission.items, strict=True):
        assert got.command == want.command
        assert got.frame == want.frame
        assert got.autocontinue == int(want.autocontinue)
        for g, w in zip(
            (got.param1, got.param2, got.param3, got.param4),
            (want.param1, want.param2, want.param3, want.param4),
            strict=True,
        ):
            assert _same_param(g, w), (want, got)
        # the plan keeps 10 decimals: a coordinate within 5e-11 deg of half a
        # 1e-7 deg unit is printed on the other side of it and rounds up
        assert abs(got.x - round(want.lat_deg * 1e7)) <= 1
        assert abs(got.y - round(want.lon_deg * 1e7)) <= 1
        assert got.z == pytest.approx(want.alt_m, abs=1e-4)


@pytest.mark.parametrize("landing", [Landing.LAND, Landing.RTL])
def test_mavsdk_imports_same_items(tmp_path, generic_system, landing):
    assert generic_system.autopilot_type() != Autopilot.ARDUPILOT
    site = make_site(landing=landing)
    [mission] = build_missions(site, make_path(site))
    path = write_plan(tmp_path / "m.plan", mission)
    data = MissionRaw(generic_system).import_qgroundcontrol_mission(str(path))
    _check_imported(data.mission_items, mission)
    # The fence comes through as MAVLink fence items: one per vertex, one per circle.
    assert len(data.geofence_items) == fence_item_count(mission.fence)
    cmds = {i.command for i in data.geofence_items}
    assert cmds == {
        M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
        M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
    }
    circle = next(
        i for i in data.geofence_items if i.command == M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
    )
    assert circle.param1 == pytest.approx(1000.0)
    assert data.rally_items == [] or len(data.rally_items) == 0


def test_mavsdk_ardupilot_inserts_home(tmp_path, ardupilot_system):
    assert ardupilot_system.autopilot_type() == Autopilot.ARDUPILOT
    site = make_site()
    [mission] = build_missions(site, make_path(site))
    path = write_plan(tmp_path / "m.plan", mission)
    items = MissionRaw(ardupilot_system).import_qgroundcontrol_mission(str(path)).mission_items
    home, rest = items[0], items[1:]
    assert home.command == M.MAV_CMD_NAV_WAYPOINT
    assert home.x == round(mission.home.lat_deg * 1e7)
    assert home.y == round(mission.home.lon_deg * 1e7)
    assert home.z == pytest.approx(mission.home_alt_m)
    _check_imported(rest, mission)


def test_every_split_plan_imports(tmp_path, generic_system):
    site = make_site(max_items=30, split=True)
    missions = build_missions(site, make_path(site, rows=6, per_row=10))
    assert len(missions) > 1
    raw = MissionRaw(generic_system)
    for k, m in enumerate(missions, start=1):
        p = write_plan(tmp_path / f"m_{k}.plan", m)
        _check_imported(raw.import_qgroundcontrol_mission(str(p)).mission_items, m)


def test_plan_structure():
    site = make_site()
    [mission] = build_missions(site, make_path(site))
    doc = json.loads(plan_text(mission))
    assert doc["fileType"] == "Plan" and doc["version"] == 1
    assert doc["groundStation"] == "QGroundControl"
    m = doc["mission"]
    assert m["version"] == 2 and m["firmwareType"] == M.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert m["vehicleType"] == M.MAV_TYPE_FIXED_WING
    assert m["cruiseSpeed"] == 45.0 and m["globalPlanAltitudeMode"] == 1
    home = m["plannedHomePosition"]
    assert len(home) == 3 and all(isinstance(v, (int, float)) for v in home)
    assert [it["doJumpId"] for it in m["items"]] == list(range(1, len(mission.items) + 1))
    # Home is not among the items: the first item is the take-off.
    assert m["items"][0]["command"] == M.MAV_CMD_NAV_TAKEOFF
    for it, item in zip(m["items"], mission.items, strict=True):
        assert it["type"] == "SimpleItem" and len(it["params"]) == 7
        assert it["autoContinue"] is True
        if has_position(item):
            assert it["frame"] == M.MAV_FRAME_GLOBAL_RELATIVE_ALT
            assert it["AltitudeMode"] == 1 and it["AMSLAltAboveTerrain"] is None
            assert it["Altitude"] == it["params"][6]
        else:
            assert it["frame"] == M.MAV_FRAME_MISSION
            assert "AltitudeMode" not in it
    fence = doc["geoFence"]
    assert fence["version"] == 2
    for poly in fence["polygons"]:
        assert poly["inclusion"] is False and poly["version"] == 1
        assert all(len(v) == 2 for v in poly["polygon"])
    for circle in fence["circles"]:
        assert circle["inclusion"] is False and circle["version"] == 1
        assert set(circle["circle"]) == {"center", "radius"}
    assert doc["rallyPoints"] == {"points": [], "version": 2}
    assert (
        plan_json(mission)["mission"]["items"][0]["params"][3] == 0.0
    )  # yaw, as Mission Planner writes it
    nan_yaw = dataclasses.replace(
        mission, items=(dataclasses.replace(mission.items[0], param4=math.nan),)
    )
    assert (
        plan_json(nan_yaw)["mission"]["items"][0]["params"][3] is None
    )  # NaN -> null, never NaN text


def test_px4_firmware_type():
    site = make_site()
    px4 = MissionSettings(firmware=Firmware.PX4, max_items=500, max_fence_items=63)
    site = dataclasses.replace(site, scenario=dataclasses.replace(site.scenario, mission=px4))
    [mission] = build_missions(site, make_path(site))
    assert plan_json(mission)["mission"]["firmwareType"] == M.MAV_AUTOPILOT_PX4


def test_no_nan_text_and_decimals(tmp_path):
    site = make_site()
    [mission] = build_missions(site, make_path(site))
    text = write_plan(tmp_path / "m.plan", mission).read_text()
    for bad in ("NaN", "Infinity", "nan"):
        assert bad not in text
    json.loads(text, parse_constant=lambda c: pytest.fail(f"constant {c} in JSON"))
    assert "\r" not in text and text.endswith("\n")
    doc = json.loads(text)
    # Every lat/lon in the file is printed with at least 8 decimals.
    raw_params = re.findall(r'"params": \[([^\]]*)\]', text)
    assert len(raw_params) == len(mission.items)
    for raw, item in zip(raw_params, mission.items, strict=True):
        fields = [f.strip() for f in raw.split(",")]
        if has_position(item):
            for f in fields[4:6]:
                assert len(f.split(".")[1]) >= 8, f
    home = re.search(r'"plannedHomePosition": \[([^\]]*)\]', text).group(1).split(",")
    assert all(len(f.strip().split(".")[1]) >= 8 for f in home[:2])
    for poly in re.findall(r'"polygon": \[(.*?)\]\]', text, flags=re.S):
        for num in re.findall(r"-?\d+\.\d+", poly):
            assert len(num.split(".")[1]) >= 8
    assert doc["mission"]["plannedHomePosition"][0] == pytest.approx(mission.home.lat_deg, abs=1e-9)


class _Boom(Exception):
    pass


def test_atomic_writer_leaves_nothing(tmp_path):
    target = tmp_path / "m.plan"

    def failing(f):
        f.write('{"fileType": "Plan", ')
        raise _Boom("serialisation failed half-way")

    with pytest.raises(_Boom):
        write_with(target, failing)
    assert list(tmp_path.iterdir()) == []

    # An existing file survives a failed rewrite untouched.
    site = make_site()
    [mission] = build_missions(site, make_path(site))
    write_plan(target, mission)
    before = target.read_bytes()
    with pytest.raises(_Boom):
        write_with(target, failing)
    assert target.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["m.plan"]


def test_nonfinite_value_writes_nothing(tmp_path):
    site = make_site()
    [mission] = build_missions(site, make_path(site))
    bad_item = dataclasses.replace(mission.items[3], lat_deg=math.inf)
    bad = dataclasses.replace(mission, items=mission.items[:3] + (bad_item,) + mission.items[4:])
    with pytest.raises(ValueError):
        write_plan(tmp_path / "bad.plan", bad)
    assert list(tmp_path.iterdir()) == []
