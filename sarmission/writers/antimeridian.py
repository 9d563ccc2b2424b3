"""Cut GeoJSON geometries at the antimeridian, as RFC 7946 section 3.1.9 asks.

A line or polygon edge whose longitude jumps by more than 180 degrees crosses
+-180 (the short way round); it is cut there, a LineString becoming a
MultiLineString and a Polygon a MultiPolygon, so that no edge in the file
spans the globe the long way. Geometries that do not cross are returned
unchanged, coordinate for coordinate.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.affinity import translate
from shapely.geometry import Polygon, box
from shapely.geometry.polygon import orient

_DECIMALS = 9


def crossing(lons: np.ndarray) -> np.ndarray:
    """Per row of longitudes (a line or ring each; the last axis its
    positions), whether an edge jumps by more than 180 degrees: where
    :func:`cut_geometry` cuts."""
    return (np.abs(np.diff(lons, axis=-1)) > 180.0).any(axis=-1)


def _crosses(lons: np.ndarray) -> bool:
    return lons.size > 1 and bool(crossing(lons))


def cut_line(coords: list[list[float]]) -> list[list[list[float]]]:
    """A line of [lon, lat, ...] positions as parts that do not cross +-180."""
    parts: list[list[list[float]]] = [[list(coords[0])]] if coords else []
    for a, b in zip(coords, coords[1:]):  # noqa: B905 (pairs: one shorter by design)
        d = b[0] - a[0]
        if abs(d) <= 180.0:
            parts[-1].append(list(b))
            continue
        edge = 180.0 if d < 0 else -180.0  # a's side of the antimeridian
        b_lon = b[0] + (360.0 if d < 0 else -360.0)  # b moved next to a
        t = (edge - a[0]) / (b_lon - a[0]) if b_lon != a[0] else 0.0
        rest = [round(x + t * (y - x), _DECIMALS) for x, y in zip(a[1:], b[1:])]  # noqa: B905
        parts[-1].append([edge, *rest])
        parts.append([[-edge, *rest], list(b)])
    return [p for p in parts if len(p) >= 2]


def _unwrapped(ring: list[list[float]], reference: float) -> np.ndarray:
    xy = np.asarray([p[:2] for p in ring], dtype=float)
    xy[:, 0] = np.unwrap(xy[:, 0], period=360.0)
    xy[:, 0] += 360.0 * np.round((reference - xy[0, 0]) / 360.0)
    return xy


def _round(poly: Polygon) -> list[list[list[float]]]:
    poly = orient(poly, 1.0)
    rings = [poly.exterior, *poly.interiors]
    return [
        [[round(float(x), _DECIMALS), round(float(y), _DECIMALS)] for x, y in r.coords]
        for r in rings
    ]


def cut_polygon(rings: list[list[list[float]]]) -> list[list[list[list[float]]]]:
    """A polygon's rings as polygons (lists of rings) that do not cross +-180."""
    if not any(_crosses(np.asarray([p[0] for p in r], dtype=float)) for r in rings):
        return [rings]
    outer = _unwrapped(rings[0], float(rings[0][0][0]))
    holes = [_unwrapped(r, float(outer[0, 0])) for r in rings[1:]]
    shape = shapely.make_valid(Polygon(outer, holes))
    parts: list[list[list[list[float]]]] = []
    for shift in (-360.0, 0.0, 360.0):
        window = box(-180.0 - shift, -90.0, 180.0 - shift, 90.0)
        piece = shape.intersection(window)
        for g in getattr(piece, "geoms", [piece]):
            if g.geom_type == "Polygon" and not g.is_empty and g.area > 0:
                parts.append(_round(translate(g, xoff=shift)))
    return parts


def cut_geometry(geometry: dict) -> dict:
    """A GeoJSON geometry dict, cut at the antimeridian where it crosses it."""
    kind = geometry.get("type")
    coords = geometry.get("coordinates")
    if kind == "LineString":
        parts = cut_line(coords)
        if len(parts) == 1:
            return geometry
        return {"type": "MultiLineString", "coordinates": parts}
    if kind == "Polygon":
        polys = cut_polygon(coords)
        if len(polys) == 1 and polys[0] is coords:
            return geometry
        return {"type": "MultiPolygon", "coordinates": polys}
    if kind == "MultiPolygon":
        polys = [p for rings in coords for p in cut_polygon(rings)]
        if len(polys) == len(coords):
            return geometry
        return {"type": "MultiPolygon", "coordinates": polys}
    return geometry
