"""QGroundControl ``.plan`` files (JSON), as QGC itself writes them.

Followed from QGC's sources (MissionController, MissionItem::save,
SimpleMissionItem::save, GeoFenceController, QGCFencePolygon/QGCFenceCircle):

- top level ``fileType: "Plan"``, ``version: 1``, ``groundStation``,
  ``mission`` (version 2), ``geoFence`` (version 2), ``rallyPoints`` (version 2);
- ``plannedHomePosition`` is ``[lat, lon, alt AMSL]``; home is not an item;
- ``cruiseSpeed`` and ``hoverSpeed`` are whole m/s: Mission Planner's loader
  (MissionFile.cs) declares them ``int`` and refuses ``125.0``; QGC reads
  either (the mission's own speeds are in its DO_CHANGE_SPEED items);
- each item is a ``SimpleItem`` with ``autoContinue``, ``command``,
  ``doJumpId`` (its sequence number: 1.., home being 0), ``frame`` and seven
  ``params`` (lat/lon/alt in params 5-7). Items that specify an altitude
  (take-off, waypoint, land) also carry ``AltitudeMode`` (1 = relative to
  home), ``Altitude`` and ``AMSLAltAboveTerrain`` (null: not terrain-
  following); QGC leaves these keys off DO items and RTL, and so do we,
  except DO_LAND_START, which carries the approach fix as QGC's landing
  pattern writes it (relative frame, params 5-7);
- NaN params (yaw "no preference") are written as null, which QGC and MAVSDK
  read back as NaN; a JSON file never holds NaN or Infinity;
- fence polygons ``{"polygon": [[lat, lon], ...], "inclusion", "version": 1}``
  and circles ``{"circle": {"center": [lat, lon], "radius"}, "inclusion",
  "version": 1}``.

Latitudes and longitudes are printed with 10 decimals (0.01 mm).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink

from sarmission.mission import has_position
from sarmission.types import FenceCircle, FencePolygon, Firmware, Mission, MissionItem
from sarmission.writers.atomic import write_text_atomic
from sarmission.writers.jsontext import Coord, dumps

FIRMWARE_TYPE = {
    Firmware.ARDUPILOT: mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,  # 3
    Firmware.PX4: mavlink.MAV_AUTOPILOT_PX4,  # 12
}
ALTITUDE_MODE_RELATIVE = 1  # QGroundControlQmlGlobal::AltitudeModeRelative


def plan_json(mission: Mission) -> dict:
    """The ``.plan`` document as a dict; lat/lon values are :class:`Coord` floats."""
    return {
        "fileType": "Plan",
        "geoFence": {
            "circles": [_circle(f) for f in mission.fence if isinstance(f, FenceCircle)],
            "polygons": [_polygon(f) for f in mission.fence if isinstance(f, FencePolygon)],
            "version": 2,
        },
        "groundStation": "QGroundControl",
        "mission": {
            "cruiseSpeed": int(round(mission.cruise_speed_mps)),
            "firmwareType": FIRMWARE_TYPE[Firmware(mission.firmware)],
            "globalPlanAltitudeMode": ALTITUDE_MODE_RELATIVE,
            "hoverSpeed": int(round(mission.hover_speed_mps)),
            "items": [_item(item, seq) for seq, item in enumerate(mission.items, start=1)],
            "plannedHomePosition": [
                Coord(mission.home.lat_deg),
                Coord(mission.home.lon_deg),
                float(mission.home_alt_m),
            ],
            "vehicleType": mavlink.MAV_TYPE_FIXED_WING,
            "version": 2,
        },
        "rallyPoints": {"points": [], "version": 2},
        "version": 1,
    }


def plan_text(mission: Mission) -> str:
    return dumps(plan_json(mission))


def write_plan(path: str | os.PathLike, mission: Mission) -> Path:
    """Write ``mission`` as a QGroundControl .plan file, atomically."""
    return write_text_atomic(path, plan_text(mission))


def _param(x: float) -> float | None:
    return None if math.isnan(x) else float(x)


def _item(item: MissionItem, seq: int) -> dict:
    positioned = has_position(item)
    lat = Coord(item.lat_deg) if positioned else float(item.lat_deg)
    lon = Coord(item.lon_deg) if positioned else float(item.lon_deg)
    out: dict = {}
    if positioned:
        out["AMSLAltAboveTerrain"] = None
        out["Altitude"] = float(item.alt_m)
        out["AltitudeMode"] = ALTITUDE_MODE_RELATIVE
    out.update(
        {
            "autoContinue": bool(item.autocontinue),
            "command": int(item.command),
            "doJumpId": seq,
            "frame": int(item.frame),
            "params": [
                _param(item.param1),
                _param(item.param2),
                _param(item.param3),
                _param(item.param4),
                lat,
                lon,
                float(item.alt_m),
            ],
            "type": "SimpleItem",
        }
    )
    return out


def _polygon(f: FencePolygon) -> dict:
    return {
        "inclusion": bool(f.inclusion),
        "polygon": [[Coord(v.lat_deg), Coord(v.lon_deg)] for v in f.vertices],
        "version": 1,
    }


def _circle(f: FenceCircle) -> dict:
    return {
        "circle": {
            "center": [Coord(f.center.lat_deg), Coord(f.center.lon_deg)],
            "radius": float(f.radius_m),
        },
        "inclusion": bool(f.inclusion),
        "version": 1,
    }
