"""KML 2.2 of a plan, for Google Earth.

Folders: the search area and zones (keep-outs as an unfilled outline; KML
has no dashed lines), the flown path one LineString per phase run at its
flight altitude (the written missions' legs, every sortie's, when missions are
given; else the planned path), and the waypoints of each mission.
Coordinates are ``lon,lat[,alt]``.

Altitudes use ``altitudeMode`` absolute (above mean sea level) at home's
altitude plus the mission altitude: the mission flies MAV_FRAME_GLOBAL_RELATIVE_ALT,
heights above home, which is one fixed reference. relativeToGround would
measure from the terrain under each point instead, which over land (the
airport, a coast) is not home.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from shapely.geometry import Polygon

from sarmission.mission import HOME_ALT_M, has_position
from sarmission.text import clean_text
from sarmission.types import FlightPath, LocalScenario, Mission, Phase
from sarmission.writers.atomic import write_with
from sarmission.writers.geojson import command_name, flown_runs

KML_NS = "http://www.opengis.net/kml/2.2"

# KML colours are aabbggrr.
_STYLES = {
    "area": ("ff00a5ff", "3300a5ff", 2.0),
    "zone": ("ff0000ff", "550000ff", 2.0),
    "keep_out": ("ff0000ff", "00000000", 1.0),
    Phase.TRANSIT_OUT.value: ("ffff7f00", None, 3.0),
    Phase.SEARCH.value: ("ff00ff00", None, 3.0),
    Phase.TRANSIT_HOME.value: ("ffff00ff", None, 3.0),
}


def _sub(parent: ET.Element, tag: str, text: str | None = None) -> ET.Element:
    el = ET.SubElement(parent, f"{{{KML_NS}}}{tag}")
    if text is not None:
        el.text = clean_text(text)  # XML 1.0 holds no control or non-characters
    return el


def _fmt(lon: float, lat: float, alt: float | None = None) -> str:
    if alt is None:
        return f"{lon:.9f},{lat:.9f}"
    return f"{lon:.9f},{lat:.9f},{alt:.2f}"


def kml_tree(
    site: LocalScenario, path: FlightPath | None, missions: Sequence[Mission] = ()
) -> ET.ElementTree:
    ET.register_namespace("", KML_NS)
    frame = site.frame
    aircraft = site.scenario.aircraft
    root = ET.Element(f"{{{KML_NS}}}kml")
    doc = _sub(root, "Document")
    _sub(doc, "name", site.scenario.name)
    for sid, (line, fill, width) in _STYLES.items():
        style = _sub(doc, "Style")
        style.set("id", sid)
        ls = _sub(style, "LineStyle")
        _sub(ls, "color", line)
        _sub(ls, "width", f"{width:g}")
        if fill is not None:
            ps = _sub(style, "PolyStyle")
            _sub(ps, "color", fill)

    def ring_text(coords) -> str:
        xy = np.asarray(coords, dtype=float)
        lat, lon = frame.to_geodetic(xy[:, 0], xy[:, 1])
        return " ".join(_fmt(float(a), float(b)) for a, b in zip(lon, lat, strict=True))

    def polygon_placemark(folder: ET.Element, name: str, style: str, geom) -> None:
        pm = _sub(folder, "Placemark")
        _sub(pm, "name", name)
        _sub(pm, "styleUrl", f"#{style}")
        parts = [geom] if isinstance(geom, Polygon) else list(getattr(geom, "geoms", []))
        target = pm if len(parts) == 1 else _sub(pm, "MultiGeometry")
        for poly in parts:
            pg = _sub(target, "Polygon")
            _sub(pg, "altitudeMode", "clampToGround")
            outer = _sub(_sub(pg, "outerBoundaryIs"), "LinearRing")
            _sub(outer, "coordinates", ring_text(poly.exterior.coords))
            for interior in poly.interiors:
                inner = _sub(_sub(pg, "innerBoundaryIs"), "LinearRing")
                _sub(inner, "coordinates", ring_text(interior.coords))

    areas = _sub(doc, "Folder")
    _sub(areas, "name", "Area and zones")
    polygon_placemark(areas, "search area", "area", site.area)
    for z in site.zones:
        polygon_placemark(areas, z.name, "zone", z.shape)
        polygon_placemark(areas, f"{z.name} (keep-out)", "keep_out", z.keep_out)

    home_alt = missions[0].home_alt_m if missions else HOME_ALT_M
    runs = flown_runs(site, path, missions)
    if runs:
        folder = _sub(doc, "Folder")
        _sub(folder, "name", "Flown path")
        for phase, xy in runs:
            alt = (
                aircraft.search_altitude_m
                if phase == Phase.SEARCH.value
                else aircraft.transit_altitude_m
            )
            lat, lon = frame.to_geodetic(xy[:, 0], xy[:, 1])
            pm = _sub(folder, "Placemark")
            _sub(pm, "name", phase)
            _sub(pm, "styleUrl", f"#{phase}")
            ls = _sub(pm, "LineString")
            _sub(ls, "tessellate", "1")
            _sub(ls, "altitudeMode", "absolute")
            _sub(
                ls,
                "coordinates",
                " ".join(
                    _fmt(float(a), float(b), home_alt + alt) for a, b in zip(lon, lat, strict=True)
                ),
            )

    for k, m in enumerate(missions, start=1):
        folder = _sub(doc, "Folder")
        _sub(folder, "name", f"Waypoints {m.name or k}")
        for seq, item in enumerate(m.items, start=1):
            if not has_position(item):
                continue
            pm = _sub(folder, "Placemark")
            _sub(pm, "name", str(seq))
            _sub(pm, "description", f"{command_name(item.command)} alt {item.alt_m:g} m")
            pt = _sub(pm, "Point")
            _sub(pt, "altitudeMode", "absolute")
            _sub(pt, "coordinates", _fmt(item.lon_deg, item.lat_deg, m.home_alt_m + item.alt_m))
    return ET.ElementTree(root)


def write_kml(
    path: str | os.PathLike,
    site: LocalScenario,
    flight_path: FlightPath | None,
    missions: Sequence[Mission] = (),
) -> Path:
    tree = kml_tree(site, flight_path, missions)
    ET.indent(tree)
    return write_with(
        path, lambda f: tree.write(f, encoding="UTF-8", xml_declaration=True), binary=True
    )
