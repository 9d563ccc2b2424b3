"""Read a written mission back into a :class:`~sarmission.types.Mission`.

- ``.plan``: QGroundControl's JSON (``mission.plannedHomePosition``,
  ``mission.items`` with their ``params``, ``geoFence`` polygons and circles).
  Complex items (a QGC survey) are read through the simple items QGC stores in
  them.
- ``.waypoints``: Mission Planner's ``QGC WPL 110`` text, parsed by pymavlink's
  ``mavwp.MAVWPLoader``; row 0 is home.

A malformed file raises :class:`~sarmission.errors.ScenarioError` naming the
file and what is wrong with it.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from sarmission.errors import ScenarioError
from sarmission.types import FenceCircle, FencePolygon, Firmware, LatLon, Mission, MissionItem

MAV_AUTOPILOT_PX4 = 12
MAV_AUTOPILOT_ARDUPILOTMEGA = 3


def read_mission_file(path: str | Path) -> Mission:
    """A ``.plan`` or ``.waypoints`` file as a Mission (home kept out of ``items``)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".plan":
        return read_plan(path)
    if suffix in (".waypoints", ".txt"):
        return read_waypoints(path)
    raise ScenarioError(
        str(path),
        f"unknown mission file type {suffix or '(none)'!r}",
        "give a .plan (QGroundControl) or .waypoints (Mission Planner) file",
    )


# --------------------------------------------------------------------------
# .plan


def _bad(path: Path, problem: str, fix: str = "") -> ScenarioError:
    return ScenarioError(
        str(path), problem, fix or "write it again with sarmission or QGroundControl"
    )


def _number(value, path: Path, where: str) -> float:
    if value is None:
        return math.nan  # QGC writes NaN (e.g. an unset yaw) as null
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _bad(path, f"{where} is {value!r}, not a number")
    return float(value)


def _latlon(value, path: Path, where: str) -> LatLon:
    if not isinstance(value, list) or len(value) < 2:
        raise _bad(path, f"{where} is {value!r}, not [lat, lon]")
    lat, lon = (_number(v, path, where) for v in value[:2])
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise _bad(path, f"{where} {value!r} is outside lat -90..90, lon -180..180")
    return LatLon(lat, lon)


def _simple_item(raw, path: Path, where: str) -> MissionItem:
    if not isinstance(raw, dict):
        raise _bad(path, f"{where} is not an object")
    for key in ("command", "frame", "params"):
        if key not in raw:
            raise _bad(path, f"{where} has no {key!r}")
    params = raw["params"]
    if not isinstance(params, list) or len(params) != 7:
        raise _bad(path, f"{where}: params must be a list of 7 values, got {params!r}")
    p = [_number(v, path, f"{where} params[{i}]") for i, v in enumerate(params)]
    command, frame = raw["command"], raw["frame"]
    if not isinstance(command, int) or not isinstance(frame, int):
        raise _bad(path, f"{where}: command and frame must be integers")
    return MissionItem(
        command=command,
        frame=frame,
        param1=p[0],
        param2=p[1],
        param3=p[2],
        param4=p[3],
        lat_deg=0.0 if math.isnan(p[4]) else p[4],
        lon_deg=0.0 if math.isnan(p[5]) else p[5],
        alt_m=0.0 if math.isnan(p[6]) else p[6],
        autocontinue=bool(raw.get("autoContinue", True)),
    )


def _plan_items(raw_items, path: Path) -> list[MissionItem]:
    if not isinstance(raw_items, list):
        raise _bad(path, "mission.items is not a list")
    items: list[MissionItem] = []
    for n, raw in enumerate(raw_items):
        where = f"mission.items[{n}]"
        kind = raw.get("type", "SimpleItem") if isinstance(raw, dict) else None
        if kind == "SimpleItem":
            items.append(_simple_item(raw, path, where))
        elif kind == "ComplexItem":
            inner = (raw.get("TransectStyleComplexItem") or {}).get("Items")
            if not isinstance(inner, list):
                raise _bad(
                    path,
                    f"{where} is a {raw.get('complexItemType', 'complex')} item without its "
                    "generated items",
                    "open and save it in QGroundControl, which stores them",
                )
            items += [_simple_item(r, path, f"{where} Items[{k}]") for k, r in enumerate(inner)]
        else:
            raise _bad(path, f"{where} has an unknown type {kind!r}")
    return items


def _plan_fence(geofence, path: Path) -> list[FencePolygon | FenceCircle]:
    if geofence is None:
        return []
    if not isinstance(geofence, dict):
        raise _bad(path, "geoFence is not an object")
    fence: list[FencePolygon | FenceCircle] = []
    for n, poly in enumerate(geofence.get("polygons", []) or []):
        where = f"geoFence.polygons[{n}]"
        vertices = poly.get("polygon") if isinstance(poly, dict) else None
        if not isinstance(vertices, list) or len(vertices) < 3:
            raise _bad(path, f"{where} needs a polygon of at least 3 [lat, lon] points")
        fence.append(
            FencePolygon(
                vertices=tuple(
                    _latlon(v, path, f"{where}.polygon[{k}]") for k, v in enumerate(vertices)
                ),
                inclusion=bool(poly.get("inclusion", False)),
            )
        )
    for n, circ in enumerate(geofence.get("circles", []) or []):
        where = f"geoFence.circles[{n}]"
        inner = circ.get("circle") if isinstance(circ, dict) else None
        if not isinstance(inner, dict) or "center" not in inner or "radius" not in inner:
            raise _bad(path, f"{where} needs circle.center and circle.radius")
        radius = _number(inner["radius"], path, f"{where}.circle.radius")
        if not radius > 0:
            raise _bad(path, f"{where}.circle.radius is {radius}, not > 0 m")
        fence.append(
            FenceCircle(
                center=_latlon(inner["center"], path, f"{where}.circle.center"),
                radius_m=radius,
                inclusion=bool(circ.get("inclusion", False)),
            )
        )
    return fence


def read_plan(path: str | Path) -> Mission:
    """A QGroundControl ``.plan`` file as a Mission."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ScenarioError(
            str(path), f"cannot read it ({exc.strerror})", "check the path"
        ) from exc
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise _bad(path, f"is not valid JSON ({exc})") from exc
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise _bad(path, 'is not a QGroundControl plan (no "fileType": "Plan")')
    mission = doc.get("mission")
    if not isinstance(mission, dict):
        raise _bad(path, 'has no "mission" object')
    home = mission.get("plannedHomePosition")
    if not isinstance(home, list) or len(home) != 3:
        raise _bad(path, "mission.plannedHomePosition must be [lat, lon, alt]")
    home_latlon = _latlon(home, path, "mission.plannedHomePosition")
    home_alt = _number(home[2], path, "mission.plannedHomePosition altitude")
    firmware_code = mission.get("firmwareType", MAV_AUTOPILOT_ARDUPILOTMEGA)
    firmware = Firmware.PX4 if firmware_code == MAV_AUTOPILOT_PX4 else Firmware.ARDUPILOT
    return Mission(
        home=home_latlon,
        home_alt_m=0.0 if math.isnan(home_alt) else home_alt,
        items=tuple(_plan_items(mission.get("items", []), path)),
        fence=tuple(_plan_fence(doc.get("geoFence"), path)),
        firmware=firmware,
        cruise_speed_mps=_number(mission.get("cruiseSpeed", 0.0), path, "mission.cruiseSpeed"),
        hover_speed_mps=_number(mission.get("hoverSpeed", 0.0), path, "mission.hoverSpeed"),
        name=path.stem,
    )


# --------------------------------------------------------------------------
# .waypoints


def read_waypoints(path: str | Path) -> Mission:
    """A Mission Planner ``QGC WPL 110`` file as an ArduPilot Mission; row 0 is home."""
    from pymavlink import mavwp

    path = Path(path)
    loader = mavwp.MAVWPLoader()
    try:
        count = loader.load(str(path))
    except OSError as exc:
        raise ScenarioError(
            str(path), f"cannot read it ({exc.strerror})", "check the path"
        ) from exc
    except (mavwp.MAVWPError, ValueError, IndexError, UnicodeDecodeError) as exc:
        raise _bad(path, f"is not a QGC WPL 110 waypoint file ({exc})") from exc
    if count == 0:
        raise _bad(path, "has no rows; row 0 must be home")
    rows = [loader.wp(i) for i in range(count)]
    home = rows[0]
    if not (-90 <= home.x <= 90 and -180 <= home.y <= 180):
        raise _bad(path, f"home row (row 0) has lat {home.x}, lon {home.y}, outside the globe")
    items = tuple(
        MissionItem(
            command=int(w.command),
            frame=int(w.frame),
            param1=float(w.param1),
            param2=float(w.param2),
            param3=float(w.param3),
            param4=float(w.param4),
            lat_deg=float(w.x),
            lon_deg=float(w.y),
            alt_m=float(w.z),
            autocontinue=bool(w.autocontinue),
        )
        for w in rows[1:]
    )
    return Mission(
        home=LatLon(float(home.x), float(home.y)),
        home_alt_m=float(home.z),
        items=items,
        firmware=Firmware.ARDUPILOT,
        name=path.stem,
    )
