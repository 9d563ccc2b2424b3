"""QGC WPL 110 writer: format details and a round trip through pymavlink's mavwp."""

from __future__ import annotations

import math
import os
import sys

import pytest
from pymavlink import mavutil, mavwp

sys.path.insert(0, os.path.dirname(__file__))
from test_mission import make_path, make_site  # noqa: E402

from sarmission.mission import build_missions, has_position  # noqa: E402
from sarmission.types import Landing  # noqa: E402
from sarmission.writers.waypoints import waypoints_text, write_waypoints  # noqa: E402

M = mavutil.mavlink


def _mission(**kw):
    site = make_site(**kw)
    [mission] = build_missions(site, make_path(site))
    return mission


def _same(got: float, want: float) -> bool:
    return math.isnan(got) if math.isnan(want) else got == pytest.approx(want, abs=1e-6)


@pytest.mark.parametrize("landing", [Landing.LAND, Landing.RTL])
def test_mavwp_loads_same_items(tmp_path, landing):
    mission = _mission(landing=landing)
    path = write_waypoints(tmp_path / "m.waypoints", mission)
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(path)) == 1 + len(mission.items)
    home = loader.wp(0)
    assert (home.seq, home.current, home.frame, home.command) == (0, 1, 0, M.MAV_CMD_NAV_WAYPOINT)
    assert home.x == pytest.approx(mission.home.lat_deg, abs=1e-7)
    assert home.y == pytest.approx(mission.home.lon_deg, abs=1e-7)
    assert home.z == mission.home_alt_m
    for seq, item in enumerate(mission.items, start=1):
        w = loader.wp(seq)
        assert (w.seq, w.current, w.frame, w.command) == (seq, 0, item.frame, item.command)
        assert w.autocontinue == 1
        for g, want in zip(
            (w.param1, w.param2, w.param3, w.param4),
            (item.param1, item.param2, item.param3, item.param4),
            strict=True,
        ):
            assert _same(g, want)
        assert w.x == pytest.approx(item.lat_deg, abs=1e-7)
        assert w.y == pytest.approx(item.lon_deg, abs=1e-7)
        assert w.z == pytest.approx(item.alt_m, abs=1e-6)


def test_format_details(tmp_path):
    mission = _mission()
    raw = write_waypoints(tmp_path / "m.waypoints", mission).read_bytes()
    assert b"\r" not in raw and raw.endswith(b"\n")
    lines = raw.decode().split("\n")[:-1]
    assert lines[0] == "QGC WPL 110"
    rows = [line.split("\t") for line in lines[1:]]
    assert all(len(r) == 12 for r in rows)
    assert [int(r[0]) for r in rows] == list(range(len(rows)))
    assert rows[0][1:4] == ["1", "0", str(M.MAV_CMD_NAV_WAYPOINT)]
    assert all(r[1] == "0" for r in rows[1:])
    for r in rows:
        for col in (0, 1, 2, 3, 11):
            assert r[col].isdigit(), r  # integer columns as integers
        for col in (8, 9):
            assert len(r[col].split(".")[1]) == 8
    for r, item in zip(rows[1:], mission.items, strict=True):
        frame = int(r[2])
        if has_position(item):
            assert frame == M.MAV_FRAME_GLOBAL_RELATIVE_ALT
        else:
            assert frame == M.MAV_FRAME_MISSION
    assert waypoints_text(mission) == raw.decode()


def test_non_finite_writes_nothing(tmp_path):
    import dataclasses

    mission = _mission()
    bad_item = dataclasses.replace(mission.items[2], lon_deg=math.nan)
    bad = dataclasses.replace(mission, items=mission.items[:2] + (bad_item,) + mission.items[3:])
    with pytest.raises(ValueError):
        write_waypoints(tmp_path / "bad.waypoints", bad)
    assert list(tmp_path.iterdir()) == []


def test_split_files_each_load(tmp_path):
    site = make_site(max_items=30, split=True)
    missions = build_missions(site, make_path(site, rows=6, per_row=10))
    for k, m in enumerate(missions, start=1):
        p = write_waypoints(tmp_path / f"m_{k}.waypoints", m)
        loader = mavwp.MAVWPLoader()
        assert loader.load(str(p)) == 1 + len(m.items) <= 30
        assert loader.wp(1).command == M.MAV_CMD_NAV_TAKEOFF
        assert loader.wp(loader.count() - 1).command == M.MAV_CMD_NAV_LAND
