"""GeoJSON (RFC 7946) of a plan, for QGIS and web maps.

One FeatureCollection, one feature a line, WGS84 ``[lon, lat]``, exterior
rings counter-clockwise.
Positions are 2-D: RFC 7946 (section 4) reserves the third element for the
height above the WGS84 ellipsoid, which the mission does not know (its
altitudes are above home, and home's is above mean sea level); the
altitudes are properties instead (``alt_m`` above home as the mission flies
it, ``alt_amsl_m`` = home altitude + ``alt_m``).
Every feature has a ``kind`` property so a map can style it:

- ``area`` the search area; ``zone`` each no-fly zone as given and
  ``keep_out`` the zone grown by its margin (``name``, ``margin_m``);
- ``cell`` every grid cell that touches the area (``ix``, ``iy``,
  ``searchable``, ``area_m2``);
- ``route`` the planner's cell centres in order (``method``, ``cells``);
- ``path`` the planned flight path, one LineString per phase run (``phase``,
  ``length_m``);
- ``mission_path`` what the written missions fly, waypoint to waypoint, one
  LineString per phase run of each (``mission`` 1.., ``phase``,
  ``length_m``): a split mission's sorties each with their own legs out and
  home, which the planned path does not have;
- ``home`` and ``waypoint`` the mission items with a position (``mission``
  1.., ``seq`` as uploaded with home at 0, ``command``, ``command_name``,
  ``frame``, ``alt_m``, ``alt_amsl_m``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
import shapely
from pymavlink.dialects.v20 import common as mavlink
from shapely.geometry import LineString, Polygon
from shapely.geometry.polygon import orient

from sarmission.coverage import mission_runs
from sarmission.mission import has_position
from sarmission.types import CellRoute, FlightPath, Grid, LocalScenario, Mission
from sarmission.writers.antimeridian import crossing, cut_geometry
from sarmission.writers.atomic import atomic_open

_DECIMALS = 9  # about 0.1 mm


def command_name(command: int) -> str:
    entry = mavlink.enums["MAV_CMD"].get(command)
    return entry.name if entry is not None else str(command)


def phase_runs(path: FlightPath) -> list[tuple[str, np.ndarray]]:
    """Contiguous runs of one phase as (phase value, xy array); runs share their seam point."""
    runs: list[tuple[str, list[tuple[float, float]]]] = []
    prev = None
    for p in path.points:
        if not runs or p.phase.value != runs[-1][0]:
            start = [prev] if prev is not None else []
            runs.append((p.phase.value, start))
        runs[-1][1].append((p.x_m, p.y_m))
        prev = (p.x_m, p.y_m)
    return [(phase, np.asarray(xy, dtype=float)) for phase, xy in runs if len(xy) >= 2]


def flown_runs(
    site: LocalScenario, path: FlightPath | None, missions: Sequence[Mission] = ()
) -> list[tuple[str, np.ndarray]]:
    """What a map draws as flown, as (phase value, xy) runs: the written
    missions' legs (:func:`sarmission.coverage.mission_runs`; a split
    mission's sorties each fly out and home), else the planned path's."""
    if missions:
        return [(ph.value, xy) for m in missions for ph, xy in mission_runs(site, m)]
    return phase_runs(path) if path is not None else []


def geojson_dict(
    site: LocalScenario,
    grid: Grid | None,
    route: CellRoute | None,
    path: FlightPath | None,
    missions: Sequence[Mission] = (),
) -> dict:
    features = list(geojson_features(site, grid, route, path, missions))
    return {"type": "FeatureCollection", "features": features}


def geojson_features(
    site: LocalScenario,
    grid: Grid | None,
    route: CellRoute | None,
    path: FlightPath | None,
    missions: Sequence[Mission] = (),
) -> Iterator[dict]:
    """The features of :func:`geojson_dict`, one at a time, each already cut
    at the antimeridian, so that a writer need not hold them all."""
    frame = site.frame

    def lonlat(xy) -> list[list[float]]:
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        lat, lon = frame.to_geodetic(xy[:, 0], xy[:, 1])
        lat, lon = np.atleast_1d(lat), np.atleast_1d(lon)
        return [
            [round(float(a), _DECIMALS), round(float(b), _DECIMALS)]
            for a, b in zip(lon, lat, strict=True)
        ]

    def polygon(poly: Polygon) -> dict:
        poly = orient(poly, 1.0)
        rings = [lonlat(poly.exterior.coords)] + [lonlat(r.coords) for r in poly.interiors]
        return {"type": "Polygon", "coordinates": rings}

    def area_geom(geom) -> dict:
        if geom.geom_type == "Polygon":
            return polygon(geom)
        parts = [polygon(g)["coordinates"] for g in geom.geoms if g.geom_type == "Polygon"]
        return {"type": "MultiPolygon", "coordinates": parts}

    def feature(geometry: dict, **props) -> dict:
        return {"type": "Feature", "geometry": geometry, "properties": props}

    def cut(f: dict) -> dict:  # RFC 7946 3.1.9: no edge across +-180
        f["geometry"] = cut_geometry(f["geometry"])
        return f

    yield cut(feature(area_geom(site.area), kind="area", name=site.scenario.name))
    for z in site.zones:
        kind_of = type(z.source).__name__
        yield cut(feature(area_geom(z.shape), kind="zone", name=z.name, shape=kind_of))
        yield cut(
            feature(
                area_geom(z.keep_out),
                kind="keep_out",
                name=z.name,
                margin_m=float(z.source.margin_m),
            )
        )
    if grid is not None:
        for ring, props, crosses in _cells(site, grid):
            cell = feature({"type": "Polygon", "coordinates": [ring]}, **props)
            yield cut(cell) if crosses else cell  # a cell is cut only where it crosses
    if grid is not None and route is not None and len(route.cells) >= 1:
        centres = [grid.center(c) for c in route.cells]
        coords = lonlat(centres)
        geom = (
            {"type": "LineString", "coordinates": coords}
            if len(coords) >= 2
            else {"type": "Point", "coordinates": coords[0]}
        )
        yield cut(feature(geom, kind="route", method=route.method, cells=len(route.cells)))
    if path is not None:
        for phase, xy in phase_runs(path):
            length = float(LineString(xy).length)
            yield cut(
                feature(
                    {"type": "LineString", "coordinates": lonlat(xy)},
                    kind="path",
                    phase=phase,
                    length_m=length,
                )
            )
    for k, m in enumerate(missions, start=1):
        for phase, xy in mission_runs(site, m):
            yield cut(
                feature(
                    {"type": "LineString", "coordinates": lonlat(xy)},
                    kind="mission_path",
                    mission=k,
                    phase=phase.value,
                    length_m=float(LineString(xy).length),
                )
            )
    for k, m in enumerate(missions, start=1):
        yield cut(
            feature(
                {
                    "type": "Point",
                    "coordinates": [
                        round(m.home.lon_deg, _DECIMALS),
                        round(m.home.lat_deg, _DECIMALS),
                    ],
                },
                kind="home",
                mission=k,
                seq=0,
                alt_m=0.0,
                alt_amsl_m=float(m.home_alt_m),
            )
        )
        for seq, item in enumerate(m.items, start=1):
            if not has_position(item):
                continue
            yield cut(
                feature(
                    {
                        "type": "Point",
                        "coordinates": [
                            round(item.lon_deg, _DECIMALS),
                            round(item.lat_deg, _DECIMALS),
                        ],
                    },
                    kind="waypoint",
                    mission=k,
                    seq=seq,
                    command=int(item.command),
                    command_name=command_name(item.command),
                    frame=int(item.frame),
                    alt_m=float(item.alt_m),
                    alt_amsl_m=float(m.home_alt_m + item.alt_m),
                )
            )


def _cells(site: LocalScenario, grid: Grid):
    """(ring, properties, whether the ring crosses +-180) of every cell that
    is searchable or touches the area, in the order ix, then iy: the ring
    counter-clockwise from the south-east corner as shapely's ``box`` gives
    it, every corner of every cell in one transform (250,000 cells in
    seconds, not one Polygon each)."""
    size = grid.cell_size_m
    ix, iy = (a.ravel() for a in np.meshgrid(np.arange(grid.nx), np.arange(grid.ny), indexing="ij"))
    x0 = grid.origin_x_m + ix * size
    y0 = grid.origin_y_m + iy * size
    x1, y1 = x0 + size, y0 + size
    searchable = grid.searchable[ix, iy]
    keep = searchable.copy()
    out = ~searchable
    keep[out] = shapely.intersects(shapely.box(x0[out], y0[out], x1[out], y1[out]), site.area)
    ix, iy, searchable = ix[keep], iy[keep], searchable[keep]
    x0, y0, x1, y1 = x0[keep], y0[keep], x1[keep], y1[keep]
    xs = np.column_stack([x1, x1, x0, x0, x1]).ravel()
    ys = np.column_stack([y0, y1, y1, y0, y0]).ravel()
    lat, lon = site.frame.to_geodetic(xs, ys)
    lons = [round(v, _DECIMALS) for v in np.atleast_1d(lon).tolist()]
    lats = [round(v, _DECIMALS) for v in np.atleast_1d(lat).tolist()]
    areas = grid.cell_area_m2[ix, iy].tolist()
    crosses = crossing(np.reshape(lons, (-1, 5))).tolist()  # cut_geometry's test, every ring
    for k, (i, j, sea) in enumerate(
        zip(ix.tolist(), iy.tolist(), searchable.tolist(), strict=True)
    ):
        ring = [[lons[5 * k + c], lats[5 * k + c]] for c in range(5)]
        props = {"kind": "cell", "ix": i, "iy": j, "searchable": sea, "area_m2": areas[k]}
        yield ring, props, crosses[k]


def write_geojson(
    path: str | os.PathLike,
    site: LocalScenario,
    grid: Grid | None,
    route: CellRoute | None,
    flight_path: FlightPath | None,
    missions: Sequence[Mission] = (),
) -> Path:
    """The features stream to the file, one a line, so that a 250,000-cell
    grid is neither held as one document nor encoded by the indenting (pure
    Python) JSON encoder."""
    features = geojson_features(site, grid, route, flight_path, missions)
    with atomic_open(path) as f:
        f.write('{"type": "FeatureCollection", "features": [\n')
        for k, feat in enumerate(features):
            f.write(",\n" if k else "")
            f.write(json.dumps(feat, allow_nan=False))
        f.write("\n]}\n")
    return Path(path)
