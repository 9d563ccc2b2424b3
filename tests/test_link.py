"""sarmission.link and the stand-in vehicle, over real MAVLink on 127.0.0.1.

The vehicle runs in another process (``python -m cli.vehicle_cmd``); uploads go
through MAVSDK from this one. Link faults come from tests/udp_relay.py.
"""

from __future__ import annotations

import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sarmission.errors import LinkError, ScenarioError
from sarmission.link import (
    MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
    MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
    _failure,
    check_url,
    compare,
    download,
    fence_wire_items,
    upload,
    wire_items,
)
from sarmission.types import FenceCircle, FencePolygon, Firmware, LatLon, Mission, MissionItem
from tests.udp_relay import UdpRelay

ROOT = Path(__file__).resolve().parents[1]
NAV_WAYPOINT, NAV_TAKEOFF, NAV_RTL, DO_CHANGE_SPEED = 16, 22, 20, 178
REL_ALT, MISSION_FRAME = 3, 2


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def make_mission(n_items: int, firmware: Firmware = Firmware.ARDUPILOT, fence=()) -> Mission:
    """Take-off, a speed change, waypoints with awkward decimals, RTL: n_items in all."""
    items = [
        MissionItem(
            NAV_TAKEOFF,
            REL_ALT,
            param1=15.0,
            param4=math.nan,
            lat_deg=47.3987,
            lon_deg=8.5466,
            alt_m=100.0,
        ),
        MissionItem(DO_CHANGE_SPEED, MISSION_FRAME, param1=0.0, param2=27.3, param3=-1.0),
    ]
    for k in range(n_items - 3):
        items.append(
            MissionItem(
                NAV_WAYPOINT,
                REL_ALT,
                param2=12.5,
                lat_deg=47.39 + k * 1.234567e-4,
                lon_deg=8.54 + (k % 37) * 9.87654e-5,
                alt_m=150.0 + (k % 7) * 0.25,
            )
        )
    items.append(MissionItem(NAV_RTL, MISSION_FRAME))
    return Mission(
        home=LatLon(47.3977419, 8.5455938),
        home_alt_m=488.0,
        items=tuple(items[:n_items]),
        fence=tuple(fence),
        firmware=firmware,
    )


FENCE = (
    FencePolygon(
        (LatLon(47.40, 8.55), LatLon(47.401, 8.55), LatLon(47.401, 8.552), LatLon(47.40, 8.552))
    ),
    FenceCircle(LatLon(47.395, 8.56), 350.5),
)


def _sigint_default() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


class Vehicle:
    """``sarmission vehicle`` in a child process, torn down with SIGTERM."""

    def __init__(self, firmware: str = "ardupilot", once: bool = False, listen: str | None = None):
        self.port = free_udp_port()
        self.listen = listen or f"udpin://127.0.0.1:{self.port}"
        args = [
            sys.executable,
            "-m",
            "cli.vehicle_cmd",
            "--listen",
            self.listen,
            "--firmware",
            firmware,
        ]
        if once:
            args.append("--once")
        env = dict(os.environ, PYTHONPATH=str(ROOT))
        self.proc = subprocess.Popen(
            args,
            cwd=ROOT,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            # as at a terminal: a run started in the background by a shell
            # without job control (nohup cmd &) ignores SIGINT, and the
            # child would inherit that
            preexec_fn=_sigint_default,
        )
        banner = self.proc.stdout.readline()
        assert "not a simulator" in banner, banner + self.proc.stderr.read()

    @property
    def connect(self) -> str:
        return f"udpout://127.0.0.1:{self.port}"

    def stop(self) -> tuple[int, str]:
        if self.proc.poll() is None:
            self.proc.terminate()
        out, err = self.proc.communicate(timeout=10)
        assert "\x1b[" not in out + err, "MAVSDK's coloured log leaked"
        return self.proc.returncode, out


@pytest.fixture(scope="module")
def ardupilot():
    v = Vehicle("ardupilot")
    yield v
    rc, _ = v.stop()
    assert rc == 0


@pytest.fixture(scope="module")
def px4():
    v = Vehicle("px4")
    yield v
    rc, _ = v.stop()
    assert rc == 0


# --------------------------------------------------------------------------
# Wire format and comparison (no link).


def test_wire_items_ardupilot_prepends_home():
    m = make_mission(5)
    items = wire_items(m, Firmware.ARDUPILOT)
    assert len(items) == 6
    assert [i.seq for i in items] == list(range(6))
    assert [i.current for i in items] == [1, 0, 0, 0, 0, 0]
    assert {i.mission_type for i in items} == {0}
    home = items[0]
    assert (home.command, home.frame, home.x, home.y, home.z) == (16, 0, 473977419, 85455938, 488.0)
    assert items[1].command == NAV_TAKEOFF and items[1].x == 473987000
    assert all(isinstance(i.x, int) and isinstance(i.y, int) for i in items)


def test_wire_items_px4_has_no_home():
    items = wire_items(make_mission(5, Firmware.PX4))
    assert len(items) == 5 and items[0].command == NAV_TAKEOFF and items[0].current == 1


def test_fence_wire_items():
    items = fence_wire_items(make_mission(3, fence=FENCE))
    assert [i.command for i in items] == [MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION] * 4 + [
        MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
    ]
    assert [i.param1 for i in items] == [4.0] * 4 + [350.5]
    assert [i.seq for i in items] == list(range(5)) and {i.mission_type for i in items} == {1}
    assert (items[4].x, items[4].y) == (473950000, 85600000)


def _copy(item, **changes):
    fields = {k: getattr(item, k) for k in vars(item)}
    fields.update(changes)
    return type(item)(**fields)


def test_compare_models_each_firmwares_storage():
    """The read-back is compared with what the firmware stores, not with an echo."""
    from sarmission.storage import stored_item

    sent = wire_items(make_mission(6), Firmware.ARDUPILOT)
    stored = [stored_item(i, Firmware.ARDUPILOT) for i in sent]
    assert compare(sent, stored, Firmware.ARDUPILOT) == []
    # ... and an echo is NOT what ArduPilot gives back: take-off's NaN yaw comes
    # back 0, DO_CHANGE_SPEED in frame 0.
    echo = compare(sent, sent, Firmware.ARDUPILOT)
    assert any("item 1: param4" in d for d in echo) and any("item 2: frame" in d for d in echo)
    back = list(stored)
    back[0] = _copy(stored[0], x=1, y=2, z=3.0)  # ArduPilot writes its own home
    back[1] = _copy(stored[1], current=1)  # current flags are not compared
    assert compare(sent, back, Firmware.ARDUPILOT) == []
    bad = list(stored)
    bad[3] = _copy(stored[3], x=stored[3].x + 1)
    bad[4] = _copy(stored[4], z=stored[4].z + 0.02, command=17)
    diffs = compare(sent, bad[:-1], Firmware.ARDUPILOT)
    assert any("item count" in d for d in diffs)
    assert any("item 3: x" in d for d in diffs)
    assert any("item 4: command" in d for d in diffs) and any("item 4: z" in d for d in diffs)
    # PX4 has no home item: a changed item 0 is a difference there.
    px4_sent = wire_items(make_mission(6, Firmware.PX4), Firmware.PX4)
    px4_back = [stored_item(i, Firmware.PX4) for i in px4_sent]
    assert compare(px4_sent, px4_back, Firmware.PX4) == []
    px4_back[0] = _copy(px4_back[0], x=1)
    assert compare(px4_sent, px4_back, Firmware.PX4)


def test_compare_items_outside_the_model_must_echo():
    from mavsdk.plugins.mission_raw.mission_raw import MissionItem as RawItem

    winch = RawItem(1, 2, 42600, 0, 1, 1.0, 2.0, 3.0, 4.0, 0, 0, 0.0, 0)
    assert compare([winch], [winch], Firmware.PX4) == []
    changed = _copy(winch, param3=0.0)
    (diff,) = compare([winch], [changed], Firmware.PX4)
    assert "param3" in diff and "compared as sent" in diff


def test_check_url():
    for good in ("udpin://0.0.0.0:14540", "tcpout://127.0.0.1:5760", "serial:///dev/ttyUSB0:57600"):
        assert check_url(good) == good
    for bad in (
        "127.0.0.1:14540",
        "udp://:14540",
        "http://x:1",
        "udpin://127.0.0.1",
        "udpout://:14540",
        "tcpout://h:70000",
    ):
        with pytest.raises(ScenarioError) as exc:
            check_url(bad)
        assert exc.value.field == "--connect"


def test_empty_mission_refused_before_sending():
    started = time.monotonic()
    with pytest.raises(ScenarioError, match="no items"):
        upload(f"udpin://127.0.0.1:{free_udp_port()}", make_mission(0), timeout_s=5)
    assert time.monotonic() - started < 1


def test_no_space_names_the_limit():
    from mavsdk.plugins.mission_raw.mission_raw import MissionRawResult

    msg = str(_failure("mission upload", MissionRawResult.TOO_MANY_MISSION_ITEMS, "u", 900))
    assert "900 items" in msg and "655" in msg and "84" in msg and "PX4 500" in msg


# --------------------------------------------------------------------------
# Uploads to the stand-in vehicle.


def test_small_mission_with_fence(ardupilot):
    m = make_mission(8, fence=FENCE)
    report = upload(ardupilot.connect, m, timeout_s=5)
    assert report.verified and report.items_sent == 9 and report.fence_items_sent == 5
    assert report.vehicle_autopilot == "ardupilot"
    assert compare(wire_items(m), download(ardupilot.connect, 5), Firmware.ARDUPILOT) == []
    assert (
        compare(fence_wire_items(m), download(ardupilot.connect, 5, fence=True), Firmware.ARDUPILOT)
        == []
    )


def test_700_items_from_a_plan_file(px4, tmp_path):
    from sarmission.readers import read_mission_file
    from sarmission.writers.plan import write_plan

    path = write_plan(tmp_path / "big.plan", make_mission(700, Firmware.PX4, fence=FENCE))
    m = read_mission_file(path)
    report = upload(px4.connect, m, timeout_s=5)
    assert report.verified and report.items_sent == 700 and report.vehicle_autopilot == "px4"
    back = download(px4.connect, 5)
    assert len(back) == 700
    assert compare(wire_items(m), back, Firmware.PX4) == []
    # Item by item against the file, as PX4 stores it: global frames come back
    # as their *_INT twins, positions exactly.
    int_twin = {0: 5, 3: 6, 2: 2}
    for item, raw in zip(m.items, back, strict=True):
        assert (raw.command, raw.frame) == (item.command, int_twin[item.frame])
        if item.frame != 2:
            assert (raw.x, raw.y) == (round(item.lat_deg * 1e7), round(item.lon_deg * 1e7))


def test_waypoints_file(ardupilot, tmp_path):
    from sarmission.readers import read_mission_file
    from sarmission.writers.waypoints import write_waypoints

    path = write_waypoints(tmp_path / "m.waypoints", make_mission(20))
    report = upload(ardupilot.connect, read_mission_file(path), timeout_s=5)
    assert report.verified and report.items_sent == 21


def test_firmware_mismatch_is_refused(px4):
    with pytest.raises(LinkError, match="runs px4 but the mission is for ardupilot"):
        upload(px4.connect, make_mission(5, Firmware.ARDUPILOT), timeout_s=5)


def test_cli_upload_and_vehicle_once(tmp_path, capsys):
    from cli.main import main
    from sarmission.writers.plan import write_plan

    path = write_plan(tmp_path / "m.plan", make_mission(12, fence=FENCE))
    vehicle = Vehicle("ardupilot", once=True)
    try:
        # the mission's 27.3 m/s and its fence need parameters a default ArduPlane lacks
        args = ["upload", str(path), "--connect", vehicle.connect, "--timeout", "5"]
        rc = main(args + ["--set-params"])
        out = capsys.readouterr()
        assert rc == 0, out.err
        assert "uploaded 13 mission items + 5 fence items" in out.out and "verified" in out.out
        assert "\x1b[" not in out.out + out.err
        vehicle.proc.wait(timeout=10)  # --once: gone after the read-back
    finally:
        rc_vehicle, printed = vehicle.stop()
    assert rc_vehicle == 0
    assert "received mission: 13 items" in printed and "received geofence: 5 items" in printed


def test_default_urls_meet(tmp_path):
    """`sarmission vehicle --listen udpout://...` sends to where `upload` listens."""
    port = free_udp_port()
    vehicle = Vehicle("px4", once=True, listen=f"udpout://127.0.0.1:{port}")
    try:
        report = upload(f"udpin://127.0.0.1:{port}", make_mission(4, Firmware.PX4), timeout_s=5)
        assert report.verified
    finally:
        vehicle.stop()


def test_no_vehicle_is_exit_code_1(tmp_path, capsys):
    from cli.main import main
    from sarmission.writers.plan import write_plan

    path = write_plan(tmp_path / "m.plan", make_mission(5))
    url = f"udpin://127.0.0.1:{free_udp_port()}"
    started = time.monotonic()
    rc = main(["upload", str(path), "--connect", url, "--timeout", "1"])
    elapsed = time.monotonic() - started
    err = capsys.readouterr().err
    assert rc == 1 and 0.9 < elapsed < 4
    assert f"no autopilot answered on {url} within 1 s; is SITL running? check the URL" in err
    assert err.count("\n") == 1


def test_malformed_url_is_exit_code_2(tmp_path, capsys):
    from cli.main import main
    from sarmission.writers.plan import write_plan

    path = write_plan(tmp_path / "m.plan", make_mission(5))
    assert main(["upload", str(path), "--connect", "udp://:14540"]) == 2
    assert "--connect" in capsys.readouterr().err


# --------------------------------------------------------------------------
# Link faults: succeed and verify, or fail clearly in bounded time; never a
# success for a mission the vehicle does not hold.


@pytest.mark.parametrize(
    "faults",
    [
        dict(drop=0.05, seed=1),
        dict(drop=0.15, seed=2),
        dict(delay_share=0.3, delay_s=(0.02, 0.3), seed=3),
        dict(drop=0.5, seed=5),
    ],
    ids=["drop5", "drop15", "delay30", "drop50"],
)
def test_lossy_link(faults, capfd):
    # MAVSDK re-requests a lost item after 0.5 s, so keep the mission short.
    m = make_mission(30, fence=FENCE)
    vehicle = Vehicle("ardupilot")  # its own: a failed transfer leaves no state behind
    try:
        with UdpRelay(vehicle.port, lifetime_s=60, **faults) as relay:
            started = time.monotonic()
            try:
                report = upload(f"udpout://127.0.0.1:{relay.port}", m, timeout_s=5)
            except LinkError as exc:
                message = str(exc)
                assert "\n" not in message and ";" in message  # one line, cause and fix
                report = None
            elapsed = time.monotonic() - started
        assert elapsed < 40
        if report is not None:
            assert report.verified
            # What the vehicle holds, asked over a clean link.
            mission, fence = settled_download(vehicle.connect)
            assert compare(wire_items(m), mission, Firmware.ARDUPILOT) == []
            assert compare(fence_wire_items(m), fence, Firmware.ARDUPILOT) == []
    finally:
        assert vehicle.stop()[0] == 0
    out, err = capfd.readouterr()
    assert out == err == ""  # MAVSDK's own warnings stay out of the output


def settled_download(url: str) -> tuple[list, list]:
    """Download mission and fence, retrying while the stand-in still finishes the
    lossy session (it waits for the last MISSION_ACK, which the relay may drop)."""
    for attempt in range(5):
        try:
            return download(url, 5), download(url, 5, fence=True)
        except LinkError:
            if attempt == 4:
                raise
            time.sleep(1.0)
    raise AssertionError("unreachable")


def test_link_dies_mid_upload(ardupilot):
    m = make_mission(600)
    # Enough time to find the vehicle and start; then nothing passes any more.
    with UdpRelay(
        ardupilot.port, cut_after_s=0.6, delay_share=1.0, delay_s=(0.001, 0.003)
    ) as relay:
        started = time.monotonic()
        with pytest.raises(LinkError) as exc:
            upload(f"udpout://127.0.0.1:{relay.port}", m, timeout_s=5)
        elapsed = time.monotonic() - started
    assert elapsed < 45
    assert "\n" not in str(exc.value)


def test_vehicle_exits_cleanly_on_ctrl_c():
    vehicle = Vehicle("px4")
    vehicle.proc.send_signal(signal.SIGINT)
    try:
        rc = vehicle.proc.wait(timeout=10)
    finally:
        vehicle.proc.kill()
    assert rc == 0, vehicle.proc.stderr.read()
    vehicle.stop()


def test_cli_upload_plans_a_scenario(capsys):
    from cli.main import main

    scenario = ROOT / "examples" / "paper_section4.toml"
    if not scenario.exists():
        pytest.skip("no example scenario")
    vehicle = Vehicle("ardupilot", once=True)
    try:
        args = ["upload", str(scenario), "--connect", vehicle.connect, "--timeout", "5"]
        rc = main(args + ["--set-params"])
        out = capsys.readouterr()
        assert rc == 0, out.err
        assert "verified" in out.out
    finally:
        vehicle.stop()


# --------------------------------------------------------------------------
# The stand-in stores like the firmware it claims to be.


def _altered(mission: Mission) -> Mission:
    """One waypoint moved by about 1 m north, another raised by 1 m."""
    import dataclasses

    items = list(mission.items)
    wps = [k for k, i in enumerate(items) if i.command == NAV_WAYPOINT]
    a, b = wps[len(wps) // 3], wps[2 * len(wps) // 3]
    items[a] = dataclasses.replace(items[a], lat_deg=items[a].lat_deg + 1.0 / 111_320)
    items[b] = dataclasses.replace(items[b], alt_m=items[b].alt_m + 1.0)
    return dataclasses.replace(mission, items=tuple(items))


@pytest.mark.parametrize("suffix", [".plan", ".waypoints"])
def test_planned_example_verifies_against_ardupilot_storage(ardupilot, tmp_path, suffix):
    """An example's mission uploads and verifies although the ArduPilot stand-in,
    like ArduPlane, gives NAV_LAND's param4 back as 1 and DO_CHANGE_SPEED in
    frame 0; an independent pymavlink download agrees; a 1 m change fails."""
    from cli.main import main
    from sarmission.readers import read_mission_file
    from tests.pymavlink_download import connect
    from tests.pymavlink_download import download as pymavlink_download

    out = tmp_path / "out"
    assert main(["plan", str(ROOT / "examples" / "geojson_area.toml"), "--out", str(out)]) == 0
    path = out / f"mission{suffix}"
    rc = main(
        ["upload", str(path), "--connect", ardupilot.connect, "--timeout", "5", "--set-params"]
    )
    assert rc == 0
    mission = read_mission_file(path)
    sent = wire_items(mission)
    conn = connect(ardupilot.connect.replace("udpout://", "udpout:"))
    try:
        back = pymavlink_download(conn, 0)
    finally:
        conn.close()
    assert compare(sent, back, Firmware.ARDUPILOT) == []
    land = [b for s, b in zip(sent, back, strict=True) if s.command == 21]
    speeds = [b for s, b in zip(sent, back, strict=True) if s.command == DO_CHANGE_SPEED]
    assert land and all(b.param4 == 1.0 for b in land)
    assert any(s.command == 21 and s.param4 == 0.0 for s in sent)  # sent as 0
    assert speeds and all(b.frame == 0 for b in speeds)
    diffs = compare(wire_items(_altered(mission)), back, Firmware.ARDUPILOT)
    assert any(": x expected" in d for d in diffs) and any(": z expected" in d for d in diffs)


def test_stand_in_refuses_what_ardupilot_refuses(ardupilot):
    """Our own checks refuse an infinite param before sending; sent anyway (raw,
    through MAVSDK), the ArduPilot stand-in refuses it as ArduPilot does and
    keeps the mission it held."""
    import dataclasses

    from mavsdk.plugins.mission_raw.mission_raw import MissionRaw, MissionRawError

    from sarmission.link import add_connection, new_mavsdk

    good = make_mission(6)
    assert upload(ardupilot.connect, good, timeout_s=5).verified
    bad = list(good.items)
    bad[2] = dataclasses.replace(bad[2], param1=math.inf)
    with pytest.raises(ScenarioError, match="param1"):
        upload(ardupilot.connect, dataclasses.replace(good, items=tuple(bad)), timeout_s=5)
    items = list(wire_items(good))
    items[3] = _copy(items[3], param1=math.inf)  # item 3 on the wire: home comes first
    instance = new_mavsdk()
    try:
        add_connection(instance, ardupilot.connect)
        system = instance.first_autopilot(5.0)
        with pytest.raises(MissionRawError):
            MissionRaw(system).upload_mission(items)
    finally:
        instance.destroy()
    assert compare(wire_items(good), download(ardupilot.connect, 5), Firmware.ARDUPILOT) == []


def test_cli_verify_tells_the_held_mission_from_an_altered_one(ardupilot, tmp_path, capsys):
    from cli.main import main
    from sarmission.readers import read_mission_file
    from sarmission.writers.plan import write_plan

    out = tmp_path / "out"
    assert main(["plan", str(ROOT / "examples" / "paper_section4.toml"), "--out", str(out)]) == 0
    path = out / "mission.plan"
    assert (
        main(
            ["upload", str(path), "--connect", ardupilot.connect, "--timeout", "5", "--set-params"]
        )
        == 0
    )
    assert main(["verify", str(path), "--connect", ardupilot.connect, "--timeout", "5"]) == 0
    altered = write_plan(tmp_path / "altered.plan", _altered(read_mission_file(path)))
    capsys.readouterr()
    rc = main(["verify", str(altered), "--connect", ardupilot.connect, "--timeout", "5"])
    err = capsys.readouterr().err
    assert rc == 1 and "does not hold this mission" in err and len(err.strip().splitlines()) == 1
