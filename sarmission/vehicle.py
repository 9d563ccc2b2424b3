"""A stand-in autopilot built from MAVSDK's own server components.

NOT a flight simulator: it flies nothing. It is a MAVLink AUTOPILOT component
(system 1, component 1) that speaks the vehicle side of the MAVLink mission
protocol (MISSION_COUNT / MISSION_REQUEST_INT / MISSION_ITEM_INT / MISSION_ACK,
for missions and geofences) over MAVSDK's MavlinkDirectServer, and **stores
each item the way the firmware it claims to be stores it**
(:func:`sarmission.storage.stored_item`): an upload to the ArduPilot stand-in
reads back with NAV_LAND's param4 as a sign, DO_CHANGE_SPEED in frame 0 and
altitudes truncated to centimetres, as ArduPlane does; items the firmware
refuses are refused with the MAV_MISSION_RESULT it would send. Item 0 of an
ArduPilot mission is home, served back as the vehicle's own home.

Why not MAVSDK's MissionRawServer: it stores and serves back exactly what it
received, with no way to change the stored items, so it cannot behave like
an autopilot's storage. A heartbeat with MAV_AUTOPILOT_ARDUPILOTMEGA or
MAV_AUTOPILOT_PX4 and MAV_TYPE_FIXED_WING, and AUTOPILOT_VERSION announcing
MISSION_INT, make a MAVSDK client see an ArduPilot or PX4 fixed-wing vehicle.
"""

from __future__ import annotations

import json
import threading
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass

from sarmission.link import add_connection, new_mavsdk
from sarmission.mission_server import RESULT_NAMES, MissionProtocolServer, StoredUpload
from sarmission.storage import NotModelled, WireItem, stored_item
from sarmission.types import Firmware, LatLon

# The upload command's default (udpin://127.0.0.1:14540) listens where PX4 SITL
# sends; the stand-in sends there too, so both defaults meet.
DEFAULT_LISTEN_URL = "udpout://127.0.0.1:14540"

MAV_TYPE_FIXED_WING = 1
MAV_AUTOPILOT = {Firmware.ARDUPILOT: 3, Firmware.PX4: 12}  # ARDUPILOTMEGA, PX4
MAV_STATE_STANDBY = 3
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
# MAV_PROTOCOL_CAPABILITY: MISSION_FLOAT 1, PARAM_FLOAT 2, MISSION_INT 4, COMMAND_INT 8,
# PARAM_ENCODE_BYTEWISE 16, MISSION_FENCE 16384, MISSION_RALLY 32768, MAVLINK2 8192.
# MAVSDK's client refuses mission transfers (INT_MESSAGES_NOT_SUPPORTED) without MISSION_INT.
_AUTOPILOT_VERSION = {
    "capabilities": 1 | 2 | 4 | 8 | 8192 | 16384 | 32768,
    "flight_sw_version": 0,
    "middleware_sw_version": 0,
    "os_sw_version": 0,
    "board_version": 0,
    "flight_custom_version": [0] * 8,
    "middleware_custom_version": [0] * 8,
    "os_custom_version": [0] * 8,
    "vendor_id": 0,
    "product_id": 0,
    "uid": 0,
}
MISSION_TYPE_NAMES = {0: "mission", 1: "geofence", 2: "rally points"}


@dataclass(frozen=True)
class ReceivedUpload:
    """One upload as the stand-in received it."""

    mission_type: int  # 0 mission, 1 geofence, 2 rally
    items: tuple[WireItem, ...]  # as stored (the firmware's storage model applied)
    result: str  # the MAV_MISSION_RESULT name of the final MISSION_ACK; ACCEPTED when stored
    at_s: float  # time.monotonic() when it arrived
    reason: str = ""  # why it was refused, when it was

    @property
    def ok(self) -> bool:
        return self.result == "ACCEPTED"

    def summary(self) -> str:
        kind = MISSION_TYPE_NAMES.get(self.mission_type, f"mission type {self.mission_type}")
        if not self.ok:
            why = f" ({self.reason})" if self.reason else ""
            return f"{kind} upload refused: {self.result}{why}"
        commands = Counter(int(i.command) for i in self.items)
        top = ", ".join(f"{cmd} x{n}" for cmd, n in commands.most_common(4))
        more = ", ..." if len(commands) > 4 else ""
        return f"received {kind}: {len(self.items)} items (commands {top}{more})"


def _announce_mission_int(component) -> None:
    """Make the server component's AUTOPILOT_VERSION carry MISSION_INT.

    MAVSDK's server component answers AUTOPILOT_VERSION requests itself, with
    the capabilities its server plugins added; MissionRawServer adds
    MISSION_INT when it is made. It is made here and destroyed again at once,
    so that the capability stays while the protocol is served by
    MissionProtocolServer alone."""
    from mavsdk.plugins.mission_raw_server.mission_raw_server import MissionRawServer

    MissionRawServer(component).destroy()


class StandInVehicle:
    """Start with :meth:`start` (or ``with``); :meth:`stop` destroys the MAVSDK
    instance. ``on_upload`` is called from a MAVSDK thread for every upload."""

    def __init__(
        self,
        url: str = DEFAULT_LISTEN_URL,
        firmware: Firmware = Firmware.ARDUPILOT,
        on_upload: Callable[[ReceivedUpload], None] | None = None,
        heartbeat_hz: float = 2.0,
        home: LatLon | None = None,
        home_alt_m: float = 0.0,
        max_items: int | None = None,
    ) -> None:
        self.url = url
        self.firmware = Firmware(firmware)
        self.home = home  # ArduPilot serves this as item 0; None: 0 N 0 E, as before a GPS fix
        self.home_alt_m = home_alt_m
        self.max_items = max_items
        self.on_upload = on_upload
        self.heartbeat_period_s = 1.0 / heartbeat_hz
        self.uploads: list[ReceivedUpload] = []
        self._acked_downloads: set[int] = set()  # mission types read back since the last upload
        self._lock = threading.Lock()
        self._changed = threading.Condition(self._lock)
        self._stop = threading.Event()
        self._instance = None
        self._thread: threading.Thread | None = None
        self.params: VehicleParams | None = None
        self.arming: ArmingGate | None = None

    # -- life cycle --------------------------------------------------------

    def start(self) -> StandInVehicle:
        from mavsdk.plugins.mavlink_direct_server.mavlink_direct_server import (
            MavlinkDirectServer,
        )

        self._instance = new_mavsdk("autopilot")
        try:
            add_connection(self._instance, self.url, field="--listen")
            component = self._instance.server_component()
            self.params = VehicleParams(self.firmware).attach(component)  # parameters section
            self.arming = ArmingGate(
                lambda: [int(i.command) for i in self.mission(0)], self.params
            ).attach(component)
            self._direct = MavlinkDirectServer(component)
            _announce_mission_int(component)
            ardupilot = self.firmware is Firmware.ARDUPILOT
            self._missions = MissionProtocolServer(
                self._direct,
                store=self._store,
                on_upload=self._incoming,
                on_download_acked=self._ack,
                max_items=self.max_items,
                home_item=self._home_item if ardupilot else None,
            ).start()
        except BaseException:
            self.stop()
            raise
        self._thread = threading.Thread(target=self._beat, name="stand-in heartbeat", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        missions = getattr(self, "_missions", None)
        if missions is not None:
            missions.stop()
        if self.arming is not None:
            self.arming.stop()
        if self._thread is not None:
            self._thread.join(5.0)
            self._thread = None
        instance, self._instance = self._instance, None
        if instance is not None:
            instance.destroy()
        with self._changed:
            self._changed.notify_all()

    def __enter__(self) -> StandInVehicle:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    # -- MAVSDK callbacks (library threads) --------------------------------

    def _beat(self) -> None:
        from mavsdk.plugins.mavlink_direct_server.mavlink_direct_server import MavlinkMessage

        fields = {
            "type": MAV_TYPE_FIXED_WING,
            "autopilot": MAV_AUTOPILOT[self.firmware],
            "base_mode": MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
            "custom_mode": 0,
            "system_status": MAV_STATE_STANDBY,
            "mavlink_version": 3,
        }
        message = MavlinkMessage("HEARTBEAT", 1, 1, 0, 0, json.dumps(fields))
        version = MavlinkMessage("AUTOPILOT_VERSION", 1, 1, 0, 0, json.dumps(_AUTOPILOT_VERSION))
        while not self._stop.is_set():
            try:
                self._direct.send_message(message)
                self._direct.send_message(version)
            except Exception:  # no peer yet on udpin, or shutting down: beat again later
                pass
            self._stop.wait(self.heartbeat_period_s)

    def _store(self, item: WireItem) -> WireItem:
        try:
            return stored_item(item, self.firmware)
        except NotModelled:
            return item  # outside the model: kept as sent, and compared as sent

    def _home_item(self) -> WireItem:
        """ArduPilot's item 0: its own home (AP_Mission::read_cmd_from_storage)."""
        lat, lon = (self.home.lat_deg, self.home.lon_deg) if self.home else (0.0, 0.0)
        return stored_item(
            WireItem(
                0,
                0,
                16,
                0,
                1,
                0.0,
                0.0,
                0.0,
                0.0,
                round(lat * 1e7),
                round(lon * 1e7),
                self.home_alt_m,
                0,
            ),
            Firmware.ARDUPILOT,
        )

    def _incoming(self, stored: StoredUpload) -> None:
        upload = ReceivedUpload(
            stored.mission_type,
            stored.items,
            RESULT_NAMES.get(stored.result, str(stored.result)),
            time.monotonic(),
            stored.reason,
        )
        with self._changed:
            self.uploads.append(upload)
            self._acked_downloads.discard(stored.mission_type)
            self._changed.notify_all()
        if self.on_upload is not None:
            self.on_upload(upload)

    def _ack(self, mission_type: int) -> None:
        with self._changed:
            self._acked_downloads.add(mission_type)
            self._changed.notify_all()

    # -- queries -----------------------------------------------------------

    def mission(self, mission_type: int = 0) -> tuple:
        """The items last stored for ``mission_type`` (() if none)."""
        with self._lock:
            for upload in reversed(self.uploads):
                if upload.mission_type == mission_type and upload.ok:
                    return upload.items
        return ()

    def wait_session(self, timeout_s: float | None = None, quiet_s: float = 3.0) -> bool:
        """Wait until an upload session is over: something was uploaded and every
        uploaded type was read back, or ``quiet_s`` passed since the last upload
        without a read-back. False if ``timeout_s`` ran out or the vehicle stopped."""
        end = None if timeout_s is None else time.monotonic() + timeout_s
        with self._changed:
            while not self._stop.is_set():
                if self.uploads:
                    types = {u.mission_type for u in self.uploads}
                    if types <= self._acked_downloads:
                        return True
                    if time.monotonic() - self.uploads[-1].at_s >= quiet_s:
                        return True
                wait = 0.2 if end is None else min(0.2, end - time.monotonic())
                if wait <= 0:
                    return False
                self._changed.wait(wait)
        return False


# ==========================================================================
# Parameters (MAVSDK ParamServer): the stand-in serves a firmware's own
# defaults, so a ground station's parameter check meets what a fresh
# ArduPlane (or PX4) would answer. Kept apart from the mission storage above.

# ArduPlane 4.7-dev defaults: ArduPlane/config.h (AIRSPEED_FBW_MIN/MAX,
# AIRSPEED_CRUISE, ROLL_LIMIT_DEG), Parameters.cpp (RTL_AUTOLAND 0),
# AC_Fence.cpp (FENCE_ENABLE 0, Plane's FENCE_TYPE = polygon 4, FENCE_ACTION
# RTL 1, FENCE_ALT_MAX 100, FENCE_RADIUS 300). Integers as the firmware types them.
ARDUPLANE_DEFAULT_PARAMS: dict[str, int | float] = {
    "AIRSPEED_MIN": 9,
    "AIRSPEED_MAX": 22,
    "AIRSPEED_CRUISE": 12.0,
    "ROLL_LIMIT_DEG": 45.0,
    "FENCE_ENABLE": 0,
    "FENCE_TYPE": 4,
    "FENCE_ACTION": 1,
    "FENCE_ALT_MAX": 100.0,
    "FENCE_RADIUS": 300.0,
    "RTL_AUTOLAND": 0,
    "NAVL1_PERIOD": 17.0,  # AP_L1_Control
    "WP_RADIUS": 90.0,
}
# PX4 fixed-wing defaults (FW_* module parameters, geofence GF_ACTION hold).
PX4_DEFAULT_PARAMS: dict[str, int | float] = {
    "FW_AIRSPD_MIN": 10.0,
    "FW_AIRSPD_MAX": 20.0,
    "FW_AIRSPD_TRIM": 15.0,
    "FW_R_LIM": 50.0,
    "GF_ACTION": 2,
    "NPFG_PERIOD": 10.0,  # fw_path_navigation_params.c
    "NPFG_SW_DST_MLT": 0.32,
}
DEFAULT_PARAMS = {Firmware.ARDUPILOT: ARDUPLANE_DEFAULT_PARAMS, Firmware.PX4: PX4_DEFAULT_PARAMS}


class VehicleParams:
    """The stand-in's parameters on a MAVSDK ParamServer; a ground station's
    set is stored by the server and read back from it.

    ArduPilot sends integer parameters as a float holding the value (C cast)
    and a MAVSDK client talking to an ArduPilot vehicle decodes them so;
    MAVSDK 4.1's ParamServer always encodes integers byte-wise and its Python
    binding offers no switch. So an ArduPilot stand-in serves its integer
    parameters as floats with the same values (a client reads them with
    get_param_float; :mod:`sarmission.vehicle_params` tries both), and a
    PX4 one serves them as integers, as PX4 does."""

    def __init__(self, firmware: Firmware = Firmware.ARDUPILOT, values: dict | None = None) -> None:
        self.firmware = Firmware(firmware)
        self.defaults = dict(DEFAULT_PARAMS[self.firmware] if values is None else values)
        self._server = None

    def attach(self, component) -> VehicleParams:
        """Provide every parameter on ``component``'s ParamServer; before any
        connection, as MAVSDK wants parameters provided before a client asks."""
        from mavsdk.plugins.param_server.param_server import ParamServer

        self._server = ParamServer(component)
        for name, value in self.defaults.items():
            if self._as_int(name):
                self._server.provide_param_int(name, int(value))
            else:
                self._server.provide_param_float(name, float(value))
        return self

    def value(self, name: str) -> int | float | None:
        """The value the server holds now (after any set from a ground station)."""
        if self._server is None or name not in self.defaults:
            return None
        if self._as_int(name):
            return int(self._server.retrieve_param_int(name))
        value = float(self._server.retrieve_param_float(name))
        return int(value) if isinstance(self.defaults[name], int) else value

    def _as_int(self, name: str) -> bool:
        return isinstance(self.defaults[name], int) and self.firmware is not Firmware.ARDUPILOT

    def values(self) -> dict[str, int | float | None]:
        return {name: self.value(name) for name in self.defaults}


def arming_problems(mission_commands, params) -> list[str]:
    """ArduPlane's mission pre-arm check (AP_Arming_Plane::mission_checks) on a
    stored mission's commands and the parameter values: the messages it
    would refuse to arm with; empty when it arms."""
    problems = []
    commands = {int(c) for c in mission_commands}
    if int(params.get("RTL_AUTOLAND", 0) or 0) == 0:
        if 189 in commands:  # MAV_CMD_DO_LAND_START
            problems.append("DO_LAND_START set and RTL_AUTOLAND disabled")
        if 188 in commands:  # MAV_CMD_DO_RETURN_PATH_START
            problems.append("DO_RETURN_PATH_START set and RTL_AUTOLAND disabled")
    return problems


class ArmingGate:
    """MAVSDK's ActionServer on the stand-in: an arm command is accepted only
    while ArduPlane's mission pre-arm rule (:func:`arming_problems`) holds for
    the stored mission and the served parameters, and refused (DENIED)
    otherwise. Re-checked every ``period_s``; PX4 stand-ins always arm."""

    def __init__(self, mission_commands, params: VehicleParams, period_s: float = 0.1) -> None:
        self.mission_commands = mission_commands
        self.params = params
        self.period_s = period_s
        self.problems: list[str] = []
        self._server = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def attach(self, component) -> ArmingGate:
        from mavsdk.plugins.action_server.action_server import ActionServer

        self._server = ActionServer(component)
        self._update()
        self._thread = threading.Thread(target=self._run, name="stand-in arming", daemon=True)
        self._thread.start()
        return self

    def _update(self) -> None:
        if self.params.firmware is Firmware.ARDUPILOT:
            self.problems = arming_problems(self.mission_commands(), self.params.values())
        self._server.set_armable(not self.problems, False)

    def _run(self) -> None:
        while not self._stop.wait(self.period_s):
            try:
                self._update()
            except Exception:  # shutting down: the server is gone
                return

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)
            self._thread = None
