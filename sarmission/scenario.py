"""Scenario files: read, validate, and put into the local metric frame.

A scenario is a TOML file written by hand; every quantity carries its unit in
its name (``radius_km``, ``search_speed_kn``). :func:`load_scenario` reads a
file, :func:`parse_scenario` an already parsed table, both returning a
validated, geodetic :class:`~sarmission.types.Scenario`; :func:`localize`
projects it into a :class:`~sarmission.types.LocalScenario` in metres.
Anything wrong raises :class:`~sarmission.errors.ScenarioError` naming the
field (``aircraft.sensor_radius_m``, ``zones[1].radius_km``; zones count from
0 in file order). The full reference is ``docs/scenario.md``; in short::

    name = "..."                       # optional, default: the file name
    description = "..."                # optional, free text

    [frame]                            # optional
    origin = { lat_deg = 13.0, lon_deg = 116.5 }
    origin_xy_km = [500, 500]          # optional, default [0, 0]; or origin_xy_m

    [airport]                          # lat_deg + lon_deg, or xy_km / xy_m (needs [frame])
    lat_deg = 18.3
    lon_deg = 109.4
    runway_heading_deg = 270           # optional, true; default: the heading of the way home

    [area]                             # exactly one of:
    polygon = [[lat, lon], ...]        #   geodetic, [lat_deg, lon_deg] per vertex
    xy_km = [[x, y], ...]              #   local (or xy_m), needs [frame]
    geojson = "area.geojson"           #   relative to this file, RFC 7946 [lon, lat]

    [[zones]]                          # any number; kind = circle | rectangle | polygon
    kind = "circle"
    name = "storm"                     # optional
    center = { lat_deg = .., lon_deg = .. }   # or [lat, lon], or center_xy_km = [x, y]
    radius_km = 60
    margin_m = 0                       # optional keep-out margin around the zone

    [[zones]]
    kind = "rectangle"                 # the paper's formula (3)
    center_xy_km = [560, 430]
    length_km = 100                    # a, along angle_deg; a >= b
    width_km = 70                      # b
    angle_deg = 30                     # -90..90, counter-clockwise from east

    [[zones]]
    kind = "polygon"
    vertices = [[lat, lon], ...]       # or vertices_xy_km = [[x, y], ...]

    [zones_geojson]                    # optional: more zones from GeoJSON
    file = "zones.geojson"
    margin_m = 500                     # optional default for features without margin_m

    [aircraft]
    sensor_radius_km = 40              # r_s
    min_turn_radius_km = 3             # r_min, or max_bank_deg (r = v^2/(g tan phi))
    search_speed_kmh = 350             # _mps, _kmh, _kn
    transit_speed_kmh = 450            # optional, default: search speed
    search_altitude_m = 400
    transit_altitude_m = 400           # optional, default: search altitude
    endurance_h = 10                   # optional (_s, _min, _h)
    reserve_fraction = 0.1             # optional
    max_glide_slope_deg = 6            # optional: steepest final the airframe flies
    max_roll_deg = 30                  # optional: steepest bank the autopilot may command;
                                       #   default the bank of a turn of r_min at the fastest speed

    [weights]                          # optional, formula (2)
    k1_per_m = 2.5e-7                  # optional, default 2 r_s / S_A
    k2 = 5
    k3 = 1

    [mission]                          # optional, defaults in MissionSettings
    firmware = "ardupilot"             # or "px4"
    landing = "land"                   # or "rtl"
    takeoff_altitude_m = 100
    takeoff_pitch_deg = 15
    max_items = 655
    max_fence_items = 84
    split = false
    heading_step_deg = 40
    turn_radius_factor = 1.0
    approach_slope_deg = 4             # glide slope of the final, <= max_glide_slope_deg
    fence_tolerance_m = 25             # clearance from every fence, plus
    fence_tolerance_fraction = 0.0005  #   this share of the distance from home
    tracking = true                    # choose arcs and guidance so the predicted
    track_tolerance_m = 25             #   track keeps this close to the plan (default
                                       #   max(25 m, 0.1 r_s))
    zone_buffer_m = 30                 #   and this far beyond each zone's margin

    [search]                           # optional: IAMSAR patterns and POC
    datum = { lat_deg = .., lon_deg = .. }    # SS, VS; or datum_xy_km
    track_spacing_nmi = 1              # S (default 2 r_s); sweep_width_nmi = W
    first_leg_bearing_deg = 0          # true bearing; turn = "right" | "left"
    sector_radius_nmi = 3              # VS R; sector_patterns = 1 | 2; legs = SS legs
    csp = { lat_deg = .., lon_deg = .. }      # PS, CS, with the three below
    major_axis_bearing_deg = 90
    length_nmi = 16
    width_nmi = 10
    track = [[lat, lon], ...]          # TS; track_return = true; traversals = 2
    poc_map = "poc.geojson"            # or a .csv of lat,lon,poc; default uniform

Units: lengths ``_m _km _nmi _ft``, speeds ``_mps _kmh _kn``, times ``_s _min
_h``, angles ``_deg _rad``. Local coordinates (``xy_*``, ``center_xy_*``,
``vertices_xy_*``) are metres east/north in the azimuthal equidistant frame
centred on ``frame.origin``, shifted so that ``frame.origin`` sits at
``origin_xy``. A rectangle's ``angle_deg`` is measured from the x axis of that
frame when its centre is given as ``center_xy_*`` (as in the paper) and from
true east at its centre when the centre is geodetic; it is stored as the
latter.

GeoJSON (RFC 7946, as QGIS and geojson.io write it): a FeatureCollection, a
Feature or a bare geometry. The search area is the feature whose property
``role`` is ``"area"``, or, when no feature says so, the file's only Polygon
(a MultiPolygon whose parts touch, as RFC 7946 cuts rings at the
antimeridian, is joined back into one).
Zones are the features with ``role = "zone"``, or, when none says so, every
feature not marked as the area. Polygon and MultiPolygon features become
polygon zones; a Point becomes a circle with property ``radius_m`` (or
``radius_km``), or a rectangle with ``kind = "rectangle"``, ``length_m``,
``width_m`` and ``angle_deg`` (from true east). Optional properties: ``name``,
``margin_m``. :func:`scenario_geojson` writes a scenario's area and zones in
that form.
"""

from __future__ import annotations

import json
import math
import re
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from shapely.geometry import Point, Polygon
from shapely.geometry.polygon import orient
from shapely.ops import unary_union
from shapely.validation import explain_validity

from sarmission.errors import ScenarioError
from sarmission.frame import LocalFrame, local_frame
from sarmission.limits import (
    MAX_AREA_VERTICES,
    MAX_GEOJSON_BYTES,
    MAX_MAGNITUDE,
    MAX_SCENARIO_BYTES,
    MAX_WEIGHT,
    MAX_ZONE_VERTICES,
    MAX_ZONES,
    check_nesting,
    load_json_limited,
    read_bytes_limited,
    too_deep,
)
from sarmission.text import MAX_NAME_CHARS
from sarmission.types import (
    Aircraft,
    CircleZone,
    Firmware,
    Landing,
    LatLon,
    LocalScenario,
    LocalZone,
    MissionSettings,
    PolygonZone,
    RectangleZone,
    Scenario,
    SearchParams,
    Weights,
    Zone,
)
from sarmission.units import UNITS, suffixes, turn_radius_m

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "CIRCLE_SEGMENTS",
    "MAX_FRAME_RADIUS_M",
    "circumscribed_circle",
    "load_scenario",
    "localize",
    "outer_buffer",
    "parse_scenario",
    "rectangle_polygon",
    "scenario_geojson",
]

# Beyond this distance from the frame centre the azimuthal equidistant scale
# error passes 1.6 % (k - 1 ~ rho^2 / 6R^2) and one flat frame stops being honest.
MAX_FRAME_RADIUS_M = 2_000_000.0
CIRCLE_SEGMENTS = 64  # vertices of a circle's polygon
BUFFER_QUAD_SEGS = 16  # segments per quarter circle in margin buffers

_REQUIRED = object()
_ZONE_KINDS = ("circle", "rectangle", "polygon")


# --------------------------------------------------------------------------
# Public entry points.


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file; relative file names inside it
    (GeoJSON) are taken relative to the file's directory."""
    p = Path(path)
    raw = read_bytes_limited(p, str(p), MAX_SCENARIO_BYTES)
    try:
        data = check_nesting(tomllib.loads(raw.decode("utf-8")), str(p))
    except RecursionError:
        raise too_deep(str(p)) from None
    except UnicodeDecodeError:
        raise ScenarioError(str(p), "not UTF-8 text", "save the scenario as UTF-8 TOML") from None
    except tomllib.TOMLDecodeError as exc:
        msg = " ".join(str(exc).split())
        raise ScenarioError(str(p), f"TOML syntax error: {msg}", "fix that line") from None
    return parse_scenario(data, p.parent, default_name=p.stem)


def parse_scenario(data: dict, base_dir: Path, *, default_name: str = "scenario") -> Scenario:
    """Validate a parsed scenario table (see the module docstring) and build
    the geodetic :class:`Scenario`. ``base_dir`` resolves GeoJSON file names."""
    base_dir = Path(base_dir)
    top = _Table(
        data,
        "",
        keys=(
            "name",
            "description",
            "frame",
            "airport",
            "area",
            "zones",
            "zones_geojson",
            "aircraft",
            "weights",
            "mission",
            "search",
        ),
    )
    name = _name(top.string("name", default=default_name), "name")
    top.string("description", default="")
    local = _parse_frame(top.data["frame"]) if "frame" in top.data else None
    airport_table = top.require_table("airport", "lat_deg and lon_deg")
    airport, airport_label = _parse_airport(airport_table, local)
    runway_heading = _runway_heading(airport_table)
    area, area_label = _parse_area(top.require_table("area", "polygon"), local, base_dir)
    zones, zone_labels = _parse_zones(top.data.get("zones", []), local)
    if "zones_geojson" in top.data:
        more, more_labels = _parse_zones_geojson(top.data["zones_geojson"], base_dir)
        zones += more
        zone_labels += more_labels
    _check_budgets(area, zones, zone_labels)
    aircraft = _parse_aircraft(top.require_table("aircraft", "sensor_radius_m"))
    weights = _parse_weights(top.data.get("weights", {}))
    mission = _parse_mission(top.data.get("mission", {}))
    if mission.approach_slope_deg > aircraft.max_glide_slope_deg:
        raise ScenarioError(
            "mission.approach_slope_deg",
            f"{mission.approach_slope_deg:g} deg is steeper than the airframe flies "
            f"(aircraft.max_glide_slope_deg = {aircraft.max_glide_slope_deg:g})",
            "use a shallower slope (3-5 degrees) or raise aircraft.max_glide_slope_deg",
        )
    search = _parse_search(top.data.get("search", {}), local, base_dir)
    scenario = Scenario(
        name=name,
        area=tuple(area),
        airport=airport,
        zones=tuple(zones),
        aircraft=aircraft,
        weights=weights,
        mission=mission,
        frame_origin=local.origin if local else None,
        runway_heading_deg=runway_heading,
        search=search,
    )
    # Geometry checks need metres: run them now so a bad file fails on load.
    site = _localize(scenario, _Labels(area_label, airport_label, tuple(zone_labels)))
    _check_search(site)
    return scenario


def localize(scenario: Scenario) -> LocalScenario:
    """Project a scenario into its local frame (AEQD centred on
    ``scenario.frame_origin``, else on the search area) as shapely polygons.

    Circles become circumscribed polygons (:func:`circumscribed_circle`), so a
    polygon keep-out never lets a flight clip the true circle; margins are
    buffered outwards the same way (:func:`outer_buffer`).
    """
    return _localize(scenario, _Labels())


def circumscribed_circle(
    center_xy: tuple[float, float], radius_m: float, segments: int = CIRCLE_SEGMENTS
) -> Polygon:
    """A regular polygon whose edges touch the circle from outside (vertex
    radius r / cos(pi / n)): it contains the true circle."""
    n = max(int(segments), 8)
    r_vertex = radius_m / math.cos(math.pi / n)
    t = 2.0 * math.pi * np.arange(n) / n
    cx, cy = center_xy
    return Polygon(np.column_stack((cx + r_vertex * np.cos(t), cy + r_vertex * np.sin(t))))


def rectangle_polygon(
    center_xy: tuple[float, float], length_m: float, width_m: float, angle_deg: float
) -> Polygon:
    """The paper's formula (3) rectangle: side ``length_m`` (a) along
    ``angle_deg`` (counter-clockwise from the frame's x axis), ``width_m`` (b)
    across it. Corners counter-clockwise, starting at (-a/2, -b/2)."""
    th = math.radians(angle_deg)
    c, s = math.cos(th), math.sin(th)
    cx, cy = center_xy
    half_a, half_b = length_m / 2.0, width_m / 2.0
    corners = [(-half_a, -half_b), (half_a, -half_b), (half_a, half_b), (-half_a, half_b)]
    return Polygon([(cx + c * u - s * v, cy + s * u + c * v) for u, v in corners])


def outer_buffer(shape: Polygon, margin_m: float, quad_segs: int = BUFFER_QUAD_SEGS) -> Polygon:
    """``shape`` grown by ``margin_m`` so that the result contains the true
    (round-cornered) offset: the buffer distance is raised by 1/cos of half a
    fillet segment, so fillet chords stay outside the true arc."""
    if margin_m <= 0:
        return shape
    grown = shape.buffer(margin_m / math.cos(math.pi / (4 * quad_segs)), quad_segs=quad_segs)
    return orient(grown, 1.0)


def scenario_geojson(scenario: Scenario) -> dict:
    """The scenario's area and zones as an RFC 7946 FeatureCollection that
    :func:`load_scenario` reads back (``[area] geojson`` / ``[zones_geojson]``)."""

    def ll(p: LatLon) -> list[float]:
        return [p.lon_deg, p.lat_deg]

    def ring(pts: Sequence[LatLon]) -> list[list[list[float]]]:
        coords = [ll(p) for p in pts]
        return [coords + [coords[0]]]

    features: list[dict] = [
        {
            "type": "Feature",
            "properties": {"role": "area", "name": scenario.name},
            "geometry": {"type": "Polygon", "coordinates": ring(scenario.area)},
        }
    ]
    for z in scenario.zones:
        props: dict[str, Any] = {"role": "zone", "name": z.name, "margin_m": z.margin_m}
        if isinstance(z, CircleZone):
            props.update(kind="circle", radius_m=z.radius_m)
            geom = {"type": "Point", "coordinates": ll(z.center)}
        elif isinstance(z, RectangleZone):
            props.update(
                kind="rectangle", length_m=z.length_m, width_m=z.width_m, angle_deg=z.angle_deg
            )
            geom = {"type": "Point", "coordinates": ll(z.center)}
        else:
            props.update(kind="polygon")
            geom = {"type": "Polygon", "coordinates": ring(z.vertices)}
        features.append({"type": "Feature", "properties": props, "geometry": geom})
    return {"type": "FeatureCollection", "features": features}


# --------------------------------------------------------------------------
# Tables with unit-suffixed keys.


def _name(value: str, field: str) -> str:
    if len(value) > MAX_NAME_CHARS:
        raise ScenarioError(
            field,
            f"is {len(value)} characters long, over the ceiling of {MAX_NAME_CHARS}",
            "give a shorter name",
        )
    return value


def _zone_vertices(zone: Zone) -> int:
    if isinstance(zone, PolygonZone):
        return len(zone.vertices)
    return 4 if isinstance(zone, RectangleZone) else CIRCLE_SEGMENTS


def _check_budgets(area: Sequence[LatLon], zones: Sequence[Zone], labels: Sequence[str]) -> None:
    """The ceilings of docs/scenario.md on the geometry, before any planning work."""
    if len(area) > MAX_AREA_VERTICES:
        raise ScenarioError(
            "area",
            f"has {len(area)} vertices, over the ceiling of {MAX_AREA_VERTICES}",
            "simplify the polygon (QGIS: Vector > Geometry Tools > Simplify)",
        )
    if len(zones) > MAX_ZONES:
        raise ScenarioError(
            "zones",
            f"{len(zones)} no-fly zones, over the ceiling of {MAX_ZONES}",
            "merge nearby zones into polygons or plan the search in parts",
        )
    total = 0
    for zone, label in zip(zones, labels, strict=True):
        _name(zone.name, f"{label}.name")
        total += _zone_vertices(zone)
    if total > MAX_ZONE_VERTICES:
        raise ScenarioError(
            "zones",
            f"{total} zone vertices in all (a circle counts {CIRCLE_SEGMENTS}), over the ceiling "
            f"of {MAX_ZONE_VERTICES}",
            "simplify the zone polygons or merge zones",
        )


def _type_name(value: Any) -> str:
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, str):
        return f"string {value!r}"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return "an array"
    return f"{type(value).__name__} {value!r}"


def _number(value: Any, field: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(
            field, f"expected a number, got {_type_name(value)}", "write a plain number"
        )
    try:
        x = float(value)
    except OverflowError:  # an integer too large for a float
        x = math.inf
    if not math.isfinite(x):
        shown = (
            value if isinstance(value, float) else f"an integer of {len(str(abs(value)))} digits"
        )
        raise ScenarioError(field, f"must be finite, got {shown}", "write a finite number")
    if abs(x) > MAX_MAGNITUDE:
        raise ScenarioError(
            field, f"{x:g} is beyond the ceiling of +-{MAX_MAGNITUDE:g}", "correct the value"
        )
    return x


def _check_range(
    x: float,
    field: str,
    *,
    lo: float | None = None,
    lo_open: bool = False,
    hi: float | None = None,
    hi_open: bool = False,
    shown: Any = None,
    unit: str = "",
) -> None:
    bad_lo = lo is not None and (x <= lo if lo_open else x < lo)
    bad_hi = hi is not None and (x >= hi if hi_open else x > hi)
    if not (bad_lo or bad_hi):
        return
    u = f" {unit}" if unit else ""
    if lo is not None and hi is not None:
        want = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}{u}"
        text = f"must be in {want}"
    elif lo is not None:
        text = f"must be {'>' if lo_open else '>='} {lo:g}{u}"
    else:
        text = f"must be {'<' if hi_open else '<='} {hi:g}{u}"
    raise ScenarioError(
        field, f"{text}, got {x if shown is None else shown:g}", "correct the value"
    )


class _Table:
    """One TOML table: known keys, unit variants of quantities, and the field
    names errors use. Unknown keys are refused on construction (``strict``)."""

    def __init__(
        self,
        data: Any,
        path: str,
        keys: Iterable[str] = (),
        quantities: dict[str, str] | None = None,
        *,
        strict: bool = True,
    ) -> None:
        if not isinstance(data, dict):
            raise ScenarioError(
                path or "scenario",
                f"expected a table, got {_type_name(data)}",
                "write it as a TOML table of key = value pairs",
            )
        self.data = data
        self.path = path
        self.keys = tuple(keys)
        self.quantities = dict(quantities or {})
        self.variants = {
            base: tuple(f"{base}_{s}" for s in suffixes(kind))
            for base, kind in self.quantities.items()
        }
        if strict:
            self._check_unknown()
        for variants in self.variants.values():
            given = [v for v in variants if v in data]
            if len(given) > 1:
                raise ScenarioError(
                    self.field(given[1]),
                    f"given together with {given[0]}",
                    "give the value once, in one unit",
                )

    def field(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def _check_unknown(self) -> None:
        allowed = set(self.keys)
        for variants in self.variants.values():
            allowed.update(variants)
        for key in self.data:
            if key in allowed:
                continue
            bases = [b for b in self.variants if str(key).startswith(b + "_")]
            if bases:
                base = max(bases, key=len)
                unit = str(key)[len(base) + 1 :]
                raise ScenarioError(
                    self.field(str(key)),
                    f"unknown unit '{unit}'",
                    f"use one of {', '.join(self.variants[base])}",
                )
            listing = list(self.keys) + [
                f"{b}_{{{','.join(suffixes(k))}}}" for b, k in self.quantities.items()
            ]
            raise ScenarioError(
                self.field(str(key)), "unknown key", f"allowed keys here: {', '.join(listing)}"
            )

    def require_table(self, key: str, example: str) -> Any:
        if key not in self.data:
            raise ScenarioError(
                self.field(key), "missing table", f"add the [{key}] table ({example}, ...)"
            )
        return self.data[key]

    def qkey(self, base: str) -> str | None:
        """The unit variant of ``base`` the file uses, if any."""
        for v in self.variants[base]:
            if v in self.data:
                return v
        return None

    def qraw(self, base: str) -> tuple[Any, str, float] | None:
        """(value as written, key, factor to SI) of a quantity, or None."""
        key = self.qkey(base)
        if key is None:
            return None
        unit = key[len(base) + 1 :]
        return self.data[key], key, UNITS[self.quantities[base]][unit]

    def missing(self, key: str, fix: str = "") -> ScenarioError:
        if key in self.variants:
            v = self.variants[key]
            return ScenarioError(
                self.field(v[0]), "missing", fix or f"give {v[0]} (or {', '.join(v[1:])})"
            )
        return ScenarioError(self.field(key), "missing", fix or f"give {key}")

    def quantity(
        self,
        base: str,
        *,
        default: Any = _REQUIRED,
        lo: float | None = 0.0,
        lo_open: bool = True,
        hi: float | None = None,
        hi_open: bool = False,
    ) -> Any:
        """A scalar quantity in SI (degrees for angles); bounds are in SI."""
        got = self.qraw(base)
        if got is None:
            if default is _REQUIRED:
                raise self.missing(base)
            return default
        raw, key, factor = got
        x = _number(raw, self.field(key)) * factor
        unit = suffixes(self.quantities[base])[0]
        _check_range(abs(x), self.field(key), hi=MAX_MAGNITUDE, shown=x, unit=unit)
        _check_range(
            x, self.field(key), lo=lo, lo_open=lo_open, hi=hi, hi_open=hi_open, shown=x, unit=unit
        )
        return x

    def number(
        self,
        key: str,
        *,
        default: Any = _REQUIRED,
        lo: float | None = None,
        lo_open: bool = False,
        hi: float | None = None,
        hi_open: bool = False,
    ) -> Any:
        if key not in self.data:
            if default is _REQUIRED:
                raise self.missing(key)
            return default
        x = _number(self.data[key], self.field(key))
        _check_range(x, self.field(key), lo=lo, lo_open=lo_open, hi=hi, hi_open=hi_open)
        return x

    def integer(self, key: str, *, default: int, lo: int, hi: int = 2**31 - 1) -> int:
        if key not in self.data:
            return default
        v = self.data[key]
        if isinstance(v, bool) or not isinstance(v, int):
            raise ScenarioError(
                self.field(key), f"expected an integer, got {_type_name(v)}", "write a whole number"
            )
        if not lo <= v <= hi:  # compared as integers: a 400-digit one does not overflow
            shown = v if abs(v) < 10**15 else f"an integer of {len(str(abs(v)))} digits"
            raise ScenarioError(
                self.field(key), f"must be in [{lo}, {hi}], got {shown}", "correct the value"
            )
        return int(v)

    def boolean(self, key: str, *, default: bool) -> bool:
        if key not in self.data:
            return default
        v = self.data[key]
        if not isinstance(v, bool):
            raise ScenarioError(
                self.field(key),
                f"expected true or false, got {_type_name(v)}",
                "write true or false",
            )
        return v

    def string(self, key: str, *, default: Any = _REQUIRED, choices: Sequence[str] = ()) -> Any:
        if key not in self.data:
            if default is _REQUIRED:
                raise self.missing(
                    key, f"give {key} = one of {', '.join(map(repr, choices))}" if choices else ""
                )
            return default
        v = self.data[key]
        if not isinstance(v, str):
            raise ScenarioError(
                self.field(key),
                f"expected a string, got {_type_name(v)}",
                'write it in double quotes: "..."',
            )
        if choices and v.lower() not in choices:
            raise ScenarioError(
                self.field(key),
                f"unknown value {v!r}",
                f"use one of {', '.join(map(repr, choices))}",
            )
        return v.lower() if choices else v


# --------------------------------------------------------------------------
# Coordinates.


def _lat_lon(
    lat: Any, lon: Any, field: str, *, geojson: bool = False, named: bool = False
) -> LatLon:
    """Checked lat/lon; ``named``: the errors name ``field.lat_deg`` / ``field.lon_deg``."""
    order = "[lon, lat] (RFC 7946)" if geojson else "[lat_deg, lon_deg]"
    lat_field = f"{field}.lat_deg" if named else field
    lon_field = f"{field}.lon_deg" if named else field
    lat_f = _number(lat, lat_field)
    lon_f = _number(lon, lon_field)
    if not -90.0 <= lat_f <= 90.0:
        hint = "latitudes are -90..90" if named else f"points are {order}"
        if not named and -90.0 <= lon_f <= 90.0 and abs(lat_f) <= 180.0:
            hint += "; are latitude and longitude swapped?"
        raise ScenarioError(lat_field, f"latitude {lat_f:g} outside [-90, 90]", hint)
    if not -180.0 <= lon_f <= 180.0:
        raise ScenarioError(
            lon_field, f"longitude {lon_f:g} outside [-180, 180]", "write longitudes in -180..180"
        )
    return LatLon(lat_f, lon_f)


def _latlon(value: Any, field: str) -> LatLon:
    """``{ lat_deg = .., lon_deg = .. }`` or ``[lat, lon]``."""
    if isinstance(value, dict):
        t = _Table(value, field, keys=("lat_deg", "lon_deg"))
        for k in ("lat_deg", "lon_deg"):
            if k not in value:
                raise t.missing(k)
        return _lat_lon(value["lat_deg"], value["lon_deg"], field, named=True)
    if isinstance(value, list) and len(value) == 2:
        return _lat_lon(value[0], value[1], field)
    raise ScenarioError(
        field,
        f"expected a point, got {_type_name(value)}",
        "write { lat_deg = .., lon_deg = .. } or [lat, lon]",
    )


def _xy(value: Any, field: str, factor: float) -> tuple[float, float]:
    if not (isinstance(value, list) and len(value) == 2):
        raise ScenarioError(
            field, f"expected [x, y], got {_type_name(value)}", "write two numbers: [x, y]"
        )
    return _number(value[0], field) * factor, _number(value[1], field) * factor


def _drop_closing(points: list) -> list:
    if len(points) > 1 and points[0] == points[-1]:
        return points[:-1]
    return points


def _ring(value: Any, field: str, parse) -> list:
    if not isinstance(value, list):
        raise ScenarioError(
            field,
            f"expected an array of points, got {_type_name(value)}",
            "write [[..], [..], [..], ...]",
        )
    if len(value) > MAX_AREA_VERTICES + 1:  # refuse before parsing a million points
        raise ScenarioError(
            field,
            f"has {len(value)} vertices, over the ceiling of {MAX_AREA_VERTICES}",
            "simplify the polygon",
        )
    points = _drop_closing([parse(v, f"{field}[{i}]") for i, v in enumerate(value)])
    if len(points) < 3:
        raise ScenarioError(
            field, f"has {len(points)} distinct vertices", "a polygon needs at least 3"
        )
    return points


@dataclass(frozen=True, eq=False)
class _LocalInput:
    """The [frame] table: local coordinates as the file writes them."""

    origin: LatLon
    origin_xy_m: tuple[float, float]
    frame: LocalFrame

    def latlon(self, xy_m: tuple[float, float]) -> LatLon:
        return self.frame.latlon(xy_m[0] - self.origin_xy_m[0], xy_m[1] - self.origin_xy_m[1])


def _need_frame(local: _LocalInput | None, field: str) -> _LocalInput:
    if local is None:
        raise ScenarioError(
            field,
            "local coordinates need a [frame] table",
            "add [frame] with origin = { lat_deg = .., lon_deg = .. } and origin_xy_km, or give lat/lon",
        )
    return local


def _local_point(t: _Table, base: str, local: _LocalInput | None) -> LatLon:
    raw, key, factor = t.qraw(base)
    loc = _need_frame(local, t.field(key))
    return loc.latlon(_xy(raw, t.field(key), factor))


def _local_ring(t: _Table, base: str, local: _LocalInput | None) -> list[LatLon]:
    raw, key, factor = t.qraw(base)
    loc = _need_frame(local, t.field(key))
    return [loc.latlon(xy) for xy in _ring(raw, t.field(key), lambda v, f: _xy(v, f, factor))]


def _one_of(t: _Table, options: Sequence[str]) -> str:
    """Which one of mutually exclusive keys/quantity bases the table gives."""
    given = [o for o in options if (t.qkey(o) if o in t.variants else (o if o in t.data else None))]
    names = [
        f"{o}_{{{','.join(u[len(o) + 1 :] for u in t.variants[o])}}}" if o in t.variants else o
        for o in options
    ]
    if not given:
        first = t.variants[options[0]][0] if options[0] in t.variants else options[0]
        raise ScenarioError(t.field(first), "missing", f"give one of {', '.join(names)}")
    if len(given) > 1:
        a, b = (t.qkey(o) if o in t.variants else o for o in given[:2])
        raise ScenarioError(
            t.field(b), f"given together with {a}", f"give only one of {', '.join(names)}"
        )
    return given[0]


# --------------------------------------------------------------------------
# Sections.


def _parse_frame(value: Any) -> _LocalInput:
    t = _Table(value, "frame", keys=("origin",), quantities={"origin_xy": "length"})
    if "origin" not in value:
        raise t.missing("origin", "give origin = { lat_deg = .., lon_deg = .. }")
    origin = _latlon(value["origin"], "frame.origin")
    got = t.qraw("origin_xy")
    origin_xy = (0.0, 0.0) if got is None else _xy(got[0], t.field(got[1]), got[2])
    return _LocalInput(origin, origin_xy, local_frame(origin))


def _runway_heading(value: Any) -> float | None:
    """``airport.runway_heading_deg``: degrees true in [0, 360), or None."""
    if not isinstance(value, dict) or "runway_heading_deg" not in value:
        return None
    field = "airport.runway_heading_deg"
    x = _number(value["runway_heading_deg"], field)
    _check_range(x, field, lo=0.0, hi=360.0, hi_open=True, unit="deg")
    return x


def _parse_airport(value: Any, local: _LocalInput | None) -> tuple[LatLon, str]:
    t = _Table(
        value,
        "airport",
        keys=("name", "lat_deg", "lon_deg", "runway_heading_deg"),
        quantities={"xy": "length"},
    )
    t.string("name", default="")
    if t.qkey("xy"):
        if "lat_deg" in value or "lon_deg" in value:
            key = "lat_deg" if "lat_deg" in value else "lon_deg"
            raise ScenarioError(
                t.field(key),
                f"given together with {t.qkey('xy')}",
                "give lat_deg/lon_deg or xy, not both",
            )
        return _local_point(t, "xy", local), t.field(t.qkey("xy"))
    for k in ("lat_deg", "lon_deg"):
        if k not in value:
            raise t.missing(k, "give lat_deg and lon_deg (or xy_km with a [frame])")
    return _lat_lon(value["lat_deg"], value["lon_deg"], "airport", named=True), "airport"


def _parse_area(value: Any, local: _LocalInput | None, base_dir: Path) -> tuple[list[LatLon], str]:
    t = _Table(value, "area", keys=("polygon", "geojson"), quantities={"xy": "length"})
    which = _one_of(t, ("polygon", "xy", "geojson"))
    if which == "polygon":
        return _ring(value["polygon"], "area.polygon", _latlon), "area.polygon"
    if which == "xy":
        return _local_ring(t, "xy", local), t.field(t.qkey("xy"))
    name = t.string("geojson")
    features = _read_geojson(name, "area.geojson", base_dir)
    return _geojson_area(features, Path(name).name)


def _zone_table(value: Any, field: str) -> tuple[str, _Table]:
    if not isinstance(value, dict):
        raise ScenarioError(
            field,
            f"expected a table, got {_type_name(value)}",
            "write each zone as a [[zones]] table",
        )
    if "kind" not in value:
        raise ScenarioError(
            f"{field}.kind", "missing", f"give kind = one of {', '.join(map(repr, _ZONE_KINDS))}"
        )
    kind = _Table({"kind": value["kind"]}, field, keys=("kind",)).string(
        "kind", choices=_ZONE_KINDS
    )
    quantities = {"margin": "length"}
    keys = ["kind", "name"]
    if kind == "circle":
        keys.append("center")
        quantities.update(center_xy="length", radius="length")
    elif kind == "rectangle":
        keys.append("center")
        quantities.update(center_xy="length", length="length", width="length", angle="angle")
    else:
        keys.append("vertices")
        quantities.update(vertices_xy="length")
    return kind, _Table(value, field, keys=keys, quantities=quantities)


def _parse_zones(value: Any, local: _LocalInput | None) -> tuple[list[Zone], list[str]]:
    if isinstance(value, dict):
        value = [value]  # a single [zones] table: take it as one zone
    if not isinstance(value, list):
        raise ScenarioError(
            "zones",
            f"expected an array of tables, got {_type_name(value)}",
            "write each zone as [[zones]]",
        )
    zones: list[Zone] = []
    labels: list[str] = []
    for i, item in enumerate(value):
        label = f"zones[{i}]"
        kind, t = _zone_table(item, label)
        name = t.string("name", default=label)
        margin = t.quantity("margin", default=0.0, lo=0.0, lo_open=False)
        zone: Zone
        if kind == "polygon":
            which = _one_of(t, ("vertices", "vertices_xy"))
            if which == "vertices":
                verts = _ring(item["vertices"], t.field("vertices"), _latlon)
            else:
                verts = _local_ring(t, "vertices_xy", local)
            zone = PolygonZone(name, tuple(verts), margin)
        else:
            which = _one_of(t, ("center", "center_xy"))
            center = (
                _latlon(item["center"], t.field("center"))
                if which == "center"
                else _local_point(t, "center_xy", local)
            )
            if kind == "circle":
                zone = CircleZone(name, center, t.quantity("radius"), margin)
            else:
                length = t.quantity("length")
                width = t.quantity("width")
                if width > length:
                    raise ScenarioError(
                        t.field(t.qkey("width")),
                        f"width {width:g} m exceeds length {length:g} m",
                        "length is the longer side (a >= b): swap them and turn angle_deg by 90",
                    )
                angle = t.quantity("angle", default=0.0, lo=-90.0, lo_open=False, hi=90.0)
                if (
                    which == "center_xy"
                ):  # a grid angle in the file's frame: store it from true east
                    angle = _wrap_half_turn(angle - _east_angle_deg(local.frame, center))
                zone = RectangleZone(name, center, length, width, angle, margin)
        zones.append(zone)
        labels.append(label)
    return zones, labels


def _parse_zones_geojson(value: Any, base_dir: Path) -> tuple[list[Zone], list[str]]:
    t = _Table(value, "zones_geojson", keys=("file",), quantities={"margin": "length"})
    name = t.string("file")
    margin = t.quantity("margin", default=0.0, lo=0.0, lo_open=False)
    features = _read_geojson(name, "zones_geojson.file", base_dir)
    return _geojson_zones(features, Path(name).name, margin)


def _parse_aircraft(value: Any) -> Aircraft:
    t = _Table(
        value,
        "aircraft",
        keys=("reserve_fraction",),
        quantities={
            "sensor_radius": "length",
            "min_turn_radius": "length",
            "max_bank": "angle",
            "search_speed": "speed",
            "transit_speed": "speed",
            "search_altitude": "length",
            "transit_altitude": "length",
            "endurance": "time",
            "max_glide_slope": "angle",
            "max_roll": "angle",
        },
    )
    sensor = t.quantity("sensor_radius")
    search_speed = t.quantity("search_speed")
    transit_speed = t.quantity("transit_speed", default=search_speed)
    which = _one_of(t, ("min_turn_radius", "max_bank"))
    if which == "min_turn_radius":
        r_min = t.quantity("min_turn_radius")
    else:
        bank = t.quantity("max_bank", lo=0.0, hi=90.0, hi_open=True)
        r_min = turn_radius_m(search_speed, bank)
    search_alt = t.quantity("search_altitude")
    return Aircraft(
        sensor_radius_m=sensor,
        min_turn_radius_m=r_min,
        search_speed_mps=search_speed,
        transit_speed_mps=transit_speed,
        search_altitude_m=search_alt,
        transit_altitude_m=t.quantity("transit_altitude", default=search_alt),
        endurance_s=t.quantity("endurance", default=None),
        reserve_fraction=t.number("reserve_fraction", default=0.1, lo=0.0, hi=1.0, hi_open=True),
        max_glide_slope_deg=t.quantity(
            "max_glide_slope", default=Aircraft.max_glide_slope_deg, hi=30.0
        ),
        max_roll_deg=t.quantity("max_roll", default=None, lo=0.0, hi=90.0, hi_open=True),
    )


def _parse_weights(value: Any) -> Weights:
    t = _Table(value, "weights", keys=("k1_per_m", "k2", "k3"))
    d = Weights()
    return Weights(
        k1_per_m=t.number("k1_per_m", default=d.k1_per_m, lo=0.0, hi=MAX_WEIGHT),
        k2=t.number("k2", default=d.k2, lo=0.0, hi=MAX_WEIGHT),
        k3=t.number("k3", default=d.k3, lo=0.0, hi=MAX_WEIGHT),
    )


def _parse_search(value: Any, local: _LocalInput | None, base_dir: Path) -> SearchParams:
    t = _Table(
        value,
        "search",
        keys=(
            "datum",
            "turn",
            "legs",
            "sector_patterns",
            "csp",
            "track",
            "track_return",
            "traversals",
            "poc_map",
        ),
        quantities={
            "track_spacing": "length",
            "sweep_width": "length",
            "first_leg_bearing": "angle",
            "sector_radius": "length",
            "major_axis_bearing": "angle",
            "length": "length",
            "width": "length",
            "datum_xy": "length",
            "csp_xy": "length",
        },
    )

    def point(base: str) -> LatLon | None:
        if base in value and t.qkey(f"{base}_xy"):
            raise ScenarioError(
                t.field(t.qkey(f"{base}_xy")), f"given together with {base}", "give one of them"
            )
        if base in value:
            return _latlon(value[base], t.field(base))
        if t.qkey(f"{base}_xy"):
            return _local_point(t, f"{base}_xy", local)
        return None

    rect = {k: t.quantity(k, default=None) for k in ("length", "width")}
    rect["major_axis_bearing"] = t.quantity(
        "major_axis_bearing", default=None, lo=-360.0, lo_open=False, hi=360.0
    )
    csp = point("csp")
    if csp is not None or any(v is not None for v in rect.values()):
        for k, v in rect.items():
            if v is None:
                raise t.missing(
                    k, f"with a csp or a rectangle give csp, length_*, width_* and {k}_*"
                )
        if csp is None:
            raise t.missing("csp", "give csp = { lat_deg = .., lon_deg = .. } with the rectangle")
    track: tuple[LatLon, ...] = ()
    if "track" in value:
        raw = value["track"]
        if not isinstance(raw, list) or len(raw) < 2:
            raise ScenarioError(
                t.field("track"),
                f"expected at least 2 points, got {_type_name(raw)}",
                "write track = [[lat, lon], [lat, lon], ...]",
            )
        track = tuple(_latlon(v, f"{t.field('track')}[{i}]") for i, v in enumerate(raw))
    legs = t.integer("legs", default=0, lo=1) or None
    poc = None
    if "poc_map" in value:
        from sarmission.poc import read_poc_map

        poc = read_poc_map(t.string("poc_map"), base_dir, t.field("poc_map"))
    return SearchParams(
        track_spacing_m=t.quantity("track_spacing", default=None),
        sweep_width_m=t.quantity("sweep_width", default=None),
        datum=point("datum"),
        first_leg_bearing_deg=t.quantity(
            "first_leg_bearing", default=0.0, lo=-360.0, lo_open=False, hi=360.0
        ),
        turn=t.string("turn", default="right", choices=("right", "left")),
        legs=legs,
        sector_radius_m=t.quantity("sector_radius", default=None),
        sector_patterns=t.integer("sector_patterns", default=1, lo=1),
        csp=csp,
        major_axis_bearing_deg=rect["major_axis_bearing"],
        length_m=rect["length"],
        width_m=rect["width"],
        track=track,
        track_return=t.boolean("track_return", default=True),
        traversals=t.integer("traversals", default=0, lo=1),
        poc=poc,
    )


def _check_search(site: LocalScenario) -> None:
    """The datum and the CSP lie in the search area; the track crosses it."""
    search = site.scenario.search
    for name, p in (("datum", search.datum), ("csp", search.csp)):
        if p is None:
            continue
        xy = site.frame.point(p)
        if not site.area.covers(Point(xy)):
            d_km = site.area.exterior.distance(Point(xy)) / 1000.0
            raise ScenarioError(
                f"search.{name}",
                f"({p.lat_deg:.5f}, {p.lon_deg:.5f}) lies {d_km:.2f} km outside the search area",
                "move it into the area or widen the area to include it",
            )
    if search.track:
        from shapely.geometry import LineString

        line = LineString([site.frame.point(p) for p in search.track])
        if not line.intersects(site.area):
            raise ScenarioError(
                "search.track",
                "the intended track does not cross the search area",
                "give the track the missing craft was to follow through the area",
            )


def _parse_mission(value: Any) -> MissionSettings:
    t = _Table(
        value,
        "mission",
        keys=(
            "firmware",
            "landing",
            "max_items",
            "max_fence_items",
            "split",
            "tracking",
            "turn_radius_factor",
            "fence_tolerance_fraction",
        ),
        quantities={
            "takeoff_altitude": "length",
            "takeoff_pitch": "angle",
            "heading_step": "angle",
            "approach_slope": "angle",
            "fence_tolerance": "length",
            "track_tolerance": "length",
            "zone_buffer": "length",
        },
    )
    d = MissionSettings()
    return MissionSettings(
        firmware=Firmware(
            t.string("firmware", default=d.firmware.value, choices=[f.value for f in Firmware])
        ),
        landing=Landing(
            t.string("landing", default=d.landing.value, choices=[x.value for x in Landing])
        ),
        takeoff_altitude_m=t.quantity("takeoff_altitude", default=d.takeoff_altitude_m),
        takeoff_pitch_deg=t.quantity(
            "takeoff_pitch", default=d.takeoff_pitch_deg, hi=90.0, hi_open=True
        ),
        max_items=t.integer("max_items", default=d.max_items, lo=2, hi=65535),
        max_fence_items=t.integer("max_fence_items", default=d.max_fence_items, lo=0, hi=65535),
        split=t.boolean("split", default=d.split),
        heading_step_deg=t.quantity("heading_step", default=d.heading_step_deg, hi=180.0),
        turn_radius_factor=t.number("turn_radius_factor", default=d.turn_radius_factor, lo=1.0),
        approach_slope_deg=t.quantity("approach_slope", default=d.approach_slope_deg, hi=90.0),
        fence_tolerance_m=t.quantity("fence_tolerance", default=d.fence_tolerance_m, lo_open=False),
        fence_tolerance_fraction=t.number(
            "fence_tolerance_fraction", default=d.fence_tolerance_fraction, lo=0.0, hi=0.1
        ),
        tracking=t.boolean("tracking", default=d.tracking),
        track_tolerance_m=t.quantity("track_tolerance", default=d.track_tolerance_m),
        zone_buffer_m=t.quantity("zone_buffer", default=d.zone_buffer_m, lo_open=False),
    )


# --------------------------------------------------------------------------
# GeoJSON input.


@dataclass(frozen=True)
class _Feature:
    label: str
    geometry: dict
    properties: dict


def _read_geojson(name: str, field: str, base_dir: Path) -> list[_Feature]:
    path = base_dir / name
    if not path.exists() and not path.is_symlink():
        raise ScenarioError(
            field, f"file {str(path)!r} not found", "give a path relative to the scenario file"
        )
    raw = read_bytes_limited(path, field, MAX_GEOJSON_BYTES)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(
            field, f"cannot read {str(path)!r} ({exc})", "give a UTF-8 GeoJSON file"
        ) from None
    try:
        doc = load_json_limited(text, field)
    except json.JSONDecodeError as exc:
        raise ScenarioError(field, f"{path.name}: invalid JSON: {exc}", "fix that line") from None
    short = path.name
    if not isinstance(doc, dict) or "type" not in doc:
        raise ScenarioError(field, f"{short}: not a GeoJSON object", "give a FeatureCollection")
    kind = doc["type"]
    if kind == "FeatureCollection":
        raw = doc.get("features")
        if not isinstance(raw, list):
            raise ScenarioError(
                field,
                f"{short}: FeatureCollection without a features array",
                "give a valid GeoJSON file",
            )
        items = [(f"{short}:features[{i}]", f) for i, f in enumerate(raw)]
    elif kind == "Feature":
        items = [(f"{short}:feature", doc)]
    else:
        items = [(f"{short}:geometry", {"type": "Feature", "geometry": doc, "properties": {}})]
    out = []
    for label, f in items:
        if (
            not isinstance(f, dict)
            or f.get("type") != "Feature"
            or not isinstance(f.get("geometry"), dict)
        ):
            raise ScenarioError(label, "not a Feature with a geometry", "give GeoJSON Features")
        props = f.get("properties") or {}
        if not isinstance(props, dict):
            raise ScenarioError(
                f"{label}.properties", "not an object", "give properties as a JSON object"
            )
        out.append(_Feature(label, f["geometry"], props))
    return out


def _role(f: _Feature) -> str | None:
    role = f.properties.get("role")
    if role is None:
        return None
    if not isinstance(role, str) or role.lower() not in ("area", "zone"):
        raise ScenarioError(
            f"{f.label}.properties.role", f"unknown role {role!r}", "use 'area' or 'zone'"
        )
    return role.lower()


def _geo_position(value: Any, field: str) -> LatLon:
    if not (isinstance(value, list) and len(value) in (2, 3)):
        raise ScenarioError(
            field, f"expected a position [lon, lat], got {_type_name(value)}", "write [lon, lat]"
        )
    return _lat_lon(value[1], value[0], field, geojson=True)


def _geo_ring(rings: Any, field: str) -> list[LatLon]:
    if not isinstance(rings, list) or not rings:
        raise ScenarioError(field, "Polygon without rings", "give coordinates [[[lon, lat], ...]]")
    if len(rings) > 1:
        raise ScenarioError(
            field, "Polygon with holes", "give the outer ring only; model islands as zones"
        )
    return _ring(rings[0], f"{field}.coordinates[0]", _geo_position)


def _geo_polygons(f: _Feature) -> list[list[LatLon]]:
    g = f.geometry
    coords = g.get("coordinates")
    if g.get("type") == "Polygon":
        return [_geo_ring(coords, f.label)]
    if g.get("type") == "MultiPolygon" and isinstance(coords, list):
        return [_geo_ring(p, f"{f.label}.coordinates[{i}]") for i, p in enumerate(coords)]
    raise ScenarioError(
        f.label, f"geometry {g.get('type')!r} is not a Polygon", "draw the shape as a polygon"
    )


def _geojson_area(features: list[_Feature], short: str) -> tuple[list[LatLon], str]:
    marked = [f for f in features if _role(f) == "area"]
    if not marked:
        marked = [
            f
            for f in features
            if _role(f) is None and f.geometry.get("type") in ("Polygon", "MultiPolygon")
        ]
    if len(marked) != 1:
        raise ScenarioError(
            "area.geojson",
            f"{short} has {len(marked)} candidate search areas",
            'mark exactly one polygon feature with property "role": "area"',
        )
    polys = _geo_polygons(marked[0])
    if len(polys) == 1:
        return polys[0], marked[0].label
    return _merge_parts(polys, marked[0].label), marked[0].label


def _merge_parts(parts: list[list[LatLon]], label: str) -> list[LatLon]:
    """One polygon from touching parts: RFC 7946 cuts rings at the antimeridian."""
    frame = local_frame(_area_centre([p for part in parts for p in part]))
    eps_m = 1e-3  # closes the fp seam where the parts meet
    local = []
    for part in parts:
        xy = _project(frame, part)
        if not np.all(np.isfinite(xy)):
            raise ScenarioError(label, "a part lies too far from the others", "give one polygon")
        local.append(Polygon(xy).buffer(eps_m, join_style="mitre"))
    merged = unary_union(local).buffer(-eps_m, join_style="mitre")
    if not isinstance(merged, Polygon) or merged.is_empty:
        raise ScenarioError(
            label,
            f"MultiPolygon with {len(parts)} separate parts",
            "give the search area as one polygon (or one scenario per part)",
        )
    xy = np.asarray(merged.exterior.coords)[:-1]
    return [frame.latlon(float(x), float(y)) for x, y in xy]


def _geojson_zones(
    features: list[_Feature], short: str, margin_default: float
) -> tuple[list[Zone], list[str]]:
    roles = [_role(f) for f in features]
    if "zone" in roles:
        chosen = [f for f, r in zip(features, roles, strict=True) if r == "zone"]
    else:
        chosen = [f for f, r in zip(features, roles, strict=True) if r != "area"]
    zones: list[Zone] = []
    labels: list[str] = []
    for f in chosen:
        t = _Table(
            f.properties,
            f"{f.label}.properties",
            quantities={
                "margin": "length",
                "radius": "length",
                "length": "length",
                "width": "length",
                "angle": "angle",
            },
            strict=False,  # QGIS adds its own attributes (fid, ...)
        )
        name = f.properties.get("name")
        name = str(name) if name not in (None, "") else f.label
        margin = t.quantity("margin", default=margin_default, lo=0.0, lo_open=False)
        gtype = f.geometry.get("type")
        if gtype == "Point":
            center = _geo_position(f.geometry.get("coordinates"), f"{f.label}.coordinates")
            kind = str(f.properties.get("kind", "circle")).lower()
            if kind == "rectangle":
                length, width = t.quantity("length"), t.quantity("width")
                if width > length:
                    raise ScenarioError(
                        t.field(t.qkey("width")),
                        f"width {width:g} m exceeds length {length:g} m",
                        "length is the longer side (a >= b)",
                    )
                angle = t.quantity("angle", default=0.0, lo=-90.0, lo_open=False, hi=90.0)
                zones.append(RectangleZone(name, center, length, width, angle, margin))
            elif kind == "circle":
                zones.append(CircleZone(name, center, t.quantity("radius"), margin))
            else:
                raise ScenarioError(
                    f"{f.label}.properties.kind",
                    f"unknown kind {kind!r} for a Point",
                    "use 'circle' (with radius_m) or 'rectangle'",
                )
            labels.append(f.label)
        else:
            polys = _geo_polygons(f)
            for i, verts in enumerate(polys):
                zones.append(
                    PolygonZone(name if len(polys) == 1 else f"{name}/{i}", tuple(verts), margin)
                )
                labels.append(f.label)
    return zones, labels


# --------------------------------------------------------------------------
# Local frame.


@dataclass(frozen=True)
class _Labels:
    """Field names for geometry errors; defaults name the Scenario's attributes."""

    area: str = "area"
    airport: str = "airport"
    zones: tuple[str, ...] | None = None

    def zone(self, i: int) -> str:
        return self.zones[i] if self.zones is not None else f"zones[{i}]"


def _wrap_half_turn(angle_deg: float) -> float:
    """An undirected axis angle folded into [-90, 90)."""
    return (angle_deg + 90.0) % 180.0 - 90.0


def _east_angle_deg(frame: LocalFrame, p: LatLon) -> float:
    """Direction of true east at ``p`` in ``frame``, counter-clockwise from x."""
    h = 1e-5  # degrees of longitude: ~1 m, far above projection noise
    x, y = frame.to_local(
        np.array([p.lat_deg, p.lat_deg]), np.array([p.lon_deg - h, p.lon_deg + h])
    )
    return math.degrees(math.atan2(y[1] - y[0], x[1] - x[0]))


def _area_centre(area: Sequence[LatLon]) -> LatLon:
    """Centre of the area's bounding box in a frame around its vertices' mean
    direction (a unit-vector mean: continuous across the antimeridian and
    the poles, unlike an arithmetic mean of longitudes)."""
    lat = np.radians([p.lat_deg for p in area])
    lon = np.radians([p.lon_deg for p in area])
    v = np.array([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)]).mean(axis=1)
    if np.linalg.norm(v) < 1e-6:
        return LatLon(0.0, 0.0)  # vertices all around the globe: the reach check refuses it
    first = LatLon(
        math.degrees(math.atan2(v[2], math.hypot(v[0], v[1]))), math.degrees(math.atan2(v[1], v[0]))
    )
    frame = local_frame(first)
    x, y = frame.to_local(np.degrees(lat), np.degrees(lon))
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        return first
    return frame.latlon(0.5 * (x.min() + x.max()), 0.5 * (y.min() + y.max()))


def _check_reach(frame: LocalFrame, xy: np.ndarray, field: str) -> None:
    d = np.hypot(xy[:, 0], xy[:, 1])  # AEQD: true distance from the centre
    bad = ~(d <= MAX_FRAME_RADIUS_M)
    if bad.any():
        i = int(np.argmax(np.where(bad, np.nan_to_num(d, nan=np.inf), -1.0)))
        o = frame.origin
        raise ScenarioError(
            field,
            f"reaches {d[i] / 1000.0:.0f} km from the planning frame centre "
            f"({o.lat_deg:.4f}, {o.lon_deg:.4f}); the limit is {MAX_FRAME_RADIUS_M / 1000:.0f} km",
            "split the search into smaller scenarios or bring the airport closer",
        )


def _project(frame: LocalFrame, pts: Sequence[LatLon]) -> np.ndarray:
    x, y = frame.to_local(np.array([p.lat_deg for p in pts]), np.array([p.lon_deg for p in pts]))
    return np.column_stack((np.atleast_1d(x), np.atleast_1d(y))).astype(float)


def _where(frame: LocalFrame, reason: str) -> str:
    """GEOS's "Self-intersection[x y]" with the point in lat/lon."""
    m = re.search(r"^(.*?)\[\s*(\S+)\s+(\S+)\s*\]", reason)
    if not m:
        return reason
    try:
        p = frame.latlon(float(m.group(2)), float(m.group(3)))
    except ValueError:
        return reason
    return f"{m.group(1).strip().lower()} near ({p.lat_deg:.5f}, {p.lon_deg:.5f})"


def _simple_polygon(frame: LocalFrame, xy: np.ndarray, field: str, what: str) -> Polygon:
    poly = Polygon(xy)
    scale = max(float(np.ptp(xy[:, 0])), float(np.ptp(xy[:, 1])), 1.0)
    if poly.area <= 1e-9 * scale * scale:
        raise ScenarioError(
            field,
            f"{what} encloses no area (vertices collinear or folding back)",
            "give at least 3 vertices around a region",
        )
    if not poly.is_valid:
        raise ScenarioError(
            field,
            f"{what} is not a simple polygon: {_where(frame, explain_validity(poly))}",
            "list the vertices in order around the boundary, edges not crossing",
        )
    return orient(poly, 1.0)


def _local_zone(frame: LocalFrame, zone: Zone, label: str) -> LocalZone:
    if not (math.isfinite(zone.margin_m) and zone.margin_m >= 0):
        raise ScenarioError(
            f"{label}.margin_m", f"must be >= 0, got {zone.margin_m}", "correct the value"
        )
    if isinstance(zone, CircleZone):
        if not (math.isfinite(zone.radius_m) and zone.radius_m > 0):
            raise ScenarioError(
                f"{label}.radius_m", f"must be > 0, got {zone.radius_m}", "correct the value"
            )
        c = frame.point(zone.center)
        shape = circumscribed_circle(c, zone.radius_m)
        keep_out = (
            circumscribed_circle(c, zone.radius_m + zone.margin_m) if zone.margin_m > 0 else shape
        )
    elif isinstance(zone, RectangleZone):
        a, b = zone.length_m, zone.width_m
        if not (math.isfinite(a) and math.isfinite(b) and a >= b > 0):
            raise ScenarioError(
                f"{label}.width_m",
                f"need length >= width > 0, got {a} x {b}",
                "length is the longer side (a >= b)",
            )
        c = frame.point(zone.center)
        theta = zone.angle_deg + _east_angle_deg(frame, zone.center)
        shape = rectangle_polygon(c, a, b, theta)
        keep_out = outer_buffer(shape, zone.margin_m)
    else:
        if len(zone.vertices) < 3:
            raise ScenarioError(
                label, f"has {len(zone.vertices)} vertices", "a polygon needs at least 3"
            )
        shape = _simple_polygon(frame, _project(frame, zone.vertices), label, "zone polygon")
        keep_out = outer_buffer(shape, zone.margin_m)
    _check_reach(frame, np.asarray(keep_out.exterior.coords), label)
    return LocalZone(name=zone.name, source=zone, shape=shape, keep_out=keep_out)


def _fit_fence(frame: LocalFrame, scenario: Scenario, lz: LocalZone) -> LocalZone:
    """The keep-out and fence that keep the fence tolerance by both ArduPilot's
    and the ellipsoid's distances (:mod:`sarmission.fence_clearance`)."""
    from dataclasses import replace

    from sarmission.fence_clearance import fit_zone_fence

    zone = lz.source
    if isinstance(zone, CircleZone):
        c = frame.point(zone.center)

        def grow(m: float) -> Polygon:
            return circumscribed_circle(c, zone.radius_m + m)
    else:

        def grow(m: float) -> Polygon:
            return outer_buffer(lz.shape, m)

    fit = fit_zone_fence(frame, scenario.airport, scenario.mission, lz, grow)
    return replace(lz, keep_out=fit.keep_out, fence_margin_m=fit.fence_margin_m)


def _localize(scenario: Scenario, labels: _Labels) -> LocalScenario:
    if len(scenario.area) < 3:
        raise ScenarioError(
            labels.area, f"has {len(scenario.area)} vertices", "a search area needs at least 3"
        )
    origin = scenario.frame_origin or _area_centre(scenario.area)
    frame = local_frame(origin)
    area_xy = _project(frame, scenario.area)
    _check_reach(frame, area_xy, labels.area)
    area = _simple_polygon(frame, area_xy, labels.area, "search area")
    airport_xy = frame.point(scenario.airport)
    _check_reach(frame, np.array([airport_xy]), labels.airport)
    zones = []
    home = Point(airport_xy)
    for i, zone in enumerate(scenario.zones):
        lz = _fit_fence(frame, scenario, _local_zone(frame, zone, labels.zone(i)))
        if lz.keep_out.covers(home):
            extra = f" with its {zone.margin_m:g} m margin" if zone.margin_m > 0 else ""
            named = f" {zone.name!r}" if zone.name != labels.zone(i) else ""
            raise ScenarioError(
                labels.zone(i),
                f"zone{named}{extra} covers the airport",
                "move the zone or the airport, or reduce the margin",
            )
        zones.append(lz)
    return LocalScenario(
        scenario=scenario, frame=frame, area=area, airport_xy=airport_xy, zones=tuple(zones)
    )
