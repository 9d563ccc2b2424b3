"""How closely a flown (or predicted) track followed its mission.

Takes a track in the scenario's local frame (x, y metres, in flight order:
from a flight log, SITL's GLOBAL_POSITION_INT, or
:func:`sarmission.tracking.predict_track`) and the planned polyline (the
mission's positioned items, :func:`planned_xy`), and returns a
:class:`TrackCheck`:

- cross-track: each track point's distance from the planned polyline (the
  nearest point anywhere on it, as a chart would show the error), p50 / p95 /
  max in metres;
- length inside the zones: the part of the track inside any keep-out (zone
  plus margin), metres, with the number of entries and the deepest point;
- landing distance: from the track's last point (where the aircraft stopped)
  to the planned landing point (the last planned position);
- flown and planned length, metres.

Pure functions over numpy arrays and shapely geometry; no I/O.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString

from sarmission.mission import has_position
from sarmission.types import LocalScenario, Mission


@dataclass(frozen=True)
class TrackCheck:
    crosstrack_p50_m: float
    crosstrack_p95_m: float
    crosstrack_max_m: float
    inside_zone_m: float  # track length inside any keep-out
    zone_entries: int  # separate stretches inside a keep-out
    zone_depth_m: float  # deepest track point inside a keep-out (0 when none)
    landing_distance_m: float  # last track point to the planned landing point
    flown_length_m: float
    planned_length_m: float

    @property
    def length_ratio(self) -> float:
        """flown / planned length (1.0 flies exactly the planned distance)."""
        return self.flown_length_m / self.planned_length_m if self.planned_length_m else 0.0

    def row(self) -> dict[str, float]:
        """The figures as a flat dict (JSON, tables)."""
        return {
            "planned_km": self.planned_length_m / 1000,
            "flown_km": self.flown_length_m / 1000,
            "xtrack_p50_m": self.crosstrack_p50_m,
            "xtrack_p95_m": self.crosstrack_p95_m,
            "xtrack_max_m": self.crosstrack_max_m,
            "inside_zone_m": self.inside_zone_m,
            "zone_entries": self.zone_entries,
            "landing_distance_m": self.landing_distance_m,
        }


def planned_xy(site: LocalScenario, mission: Mission) -> np.ndarray:
    """The mission's positioned items (take-off, waypoints, landing) in local metres."""
    pts = [i for i in mission.items if has_position(i)]
    lat = np.array([i.lat_deg for i in pts], dtype=float)
    lon = np.array([i.lon_deg for i in pts], dtype=float)
    x, y = site.frame.to_local(lat, lon)
    return np.column_stack([np.asarray(x, float), np.asarray(y, float)])


def track_xy(site: LocalScenario, lat_deg: Sequence[float], lon_deg: Sequence[float]) -> np.ndarray:
    """A geodetic track (degrees) in the scenario's local metres, shape (n, 2)."""
    x, y = site.frame.to_local(np.asarray(lat_deg, float), np.asarray(lon_deg, float))
    return np.column_stack([np.asarray(x, float), np.asarray(y, float)])


def crosstrack_m(planned: np.ndarray, track: np.ndarray) -> np.ndarray:
    """Distance of every track point from the planned polyline, metres."""
    planned = np.asarray(planned, float)
    track = np.asarray(track, float)
    if len(track) == 0:
        return np.zeros(0)
    if len(planned) < 3:
        # one segment (or a point): measured as GEOS measures a point to it,
        # a segment too short for its squared length as its first point
        a, b = planned[:1], planned[-1:]
        return segment_m(track[:, 0], track[:, 1], a, b)
    near = _Nearest(planned, track)
    return near.exact(np.arange(len(track)))


def crosstrack_max_m(
    planned: np.ndarray, track: np.ndarray, legs: np.ndarray | None = None
) -> float:
    """``crosstrack_m(planned, track).max()`` (0 for no points), measuring
    only the points that could hold it: every point's bound (the distance to
    a segment near it) is at least its distance, so once the largest
    distance measured is at least every unmeasured point's bound, none of
    those can exceed it. The points are measured in order of falling bound,
    a growing batch at a time; each measured as :func:`crosstrack_m` would.
    ``legs``: per track point, the planned segment it was flying (a
    prediction's :meth:`~sarmission.tracking.PredictedTrack.legs`), whose
    distance and its neighbours' bound the point instead of the nearest
    segments of sampled points; any segment bounds it, so the figure is the
    same either way."""
    planned = np.asarray(planned, float)
    track = np.asarray(track, float)
    if len(track) == 0:
        return 0.0
    if len(planned) < 3:
        return float(crosstrack_m(planned, track).max())
    near = _Nearest(planned, track, legs)
    order = np.argsort(-near.bound, kind="stable")
    best, done, batch = -math.inf, 0, _MAX_FIRST_BATCH
    while done < len(order) and best < near.bound[order[done]]:
        best = max(best, float(near.exact(order[done : done + batch]).max()))
        done += batch
        batch *= 2
    return best


class _Nearest:
    """The planned polyline's segments in a tree and, per track point, a
    bound on its distance from them: the distance to the nearest segment of
    the sampled point (every 16th, through the tree) before and after it.

    GEOS would measure every point against every segment (a long track on a
    long plan); :meth:`exact` measures a point only against the segments
    whose boxes come within its bound."""

    def __init__(
        self, planned: np.ndarray, track: np.ndarray, legs: np.ndarray | None = None
    ) -> None:
        self.a, self.b = a, b = planned[:-1], planned[1:]
        self.tree = tree = shapely.STRtree(shapely.linestrings(np.stack([a, b], axis=1)))
        self.px, self.py = px, py = track[:, 0], track[:, 1]
        if legs is not None:
            # the segment each point was flying, and the ones before and after it
            j = np.clip(np.asarray(legs, dtype=np.int64), 0, len(a) - 1)
            self.bound = segment_m(px, py, a[j], b[j])
            for k in (np.maximum(j - 1, 0), np.minimum(j + 1, len(a) - 1)):
                self.bound = np.minimum(self.bound, segment_m(px, py, a[k], b[k]))
        else:
            n = len(track)
            sample = np.arange(0, n, _SAMPLE_EVERY)
            if sample[-1] != n - 1:
                sample = np.append(sample, n - 1)
            near = tree.query_nearest(shapely.points(track[sample]), all_matches=False)[1]
            at = np.searchsorted(sample, np.arange(n), side="right") - 1
            j0, j1 = near[at], near[np.minimum(at + 1, len(sample) - 1)]
            self.bound = np.minimum(
                segment_m(px, py, a[j0], b[j0]), segment_m(px, py, a[j1], b[j1])
            )
        self.far_m = _FAR_SEGMENTS * float(np.median(np.hypot(*(b - a).T)))

    def exact(self, idx: np.ndarray) -> np.ndarray:
        """The distances of the track points ``idx`` from the plan: through
        the segments whose boxes come within a point's bound, a chunk of
        points at a time (about _MAX_PAIRS point-segment pairs: a track on a
        plan that crosses itself densely, a UAV mission of thousands of bulb
        turns, meets hundreds of segments a point), or, for a point whose
        bound is beyond _FAR_SEGMENTS median segment lengths, the tree's
        nearest segment. GEOS measures that one as segment_m does: the same
        figures."""
        out = np.empty(len(idx))
        far = self.bound[idx] > self.far_m
        if far.any():
            pts = shapely.points(self.px[idx[far]], self.py[idx[far]])
            out[far] = self.tree.query_nearest(pts, return_distance=True, all_matches=False)[1]
        near = np.flatnonzero(~far)
        start, size = 0, _FIRST_CHUNK
        while start < len(near):
            part = near[start : start + size]
            got, pairs = self._boxed(idx[part])
            if got is None:  # too many pairs at once: a smaller chunk
                size = max(1, int(len(part) * _MAX_PAIRS / pairs / 2))
                continue
            out[part] = got
            start += len(part)
            size = max(1, min(2 * size, int(len(part) * _MAX_PAIRS / max(pairs, 1))))
        return out

    def _boxed(self, idx: np.ndarray) -> tuple[np.ndarray | None, int]:
        """The distances of the points ``idx`` through the segments within
        their bounds, and the number of point-segment pairs; None instead of
        the distances when the pairs exceed _MAX_PAIRS and there is more than
        one point (a smaller chunk would do)."""
        a, b = self.a, self.b
        px, py, bound = self.px[idx], self.py[idx], self.bound[idx]
        point, seg = self.tree.query(shapely.box(px - bound, py - bound, px + bound, py + bound))
        if len(idx) > 1 and len(point) > _MAX_PAIRS:
            return None, len(point)
        out = bound.copy()
        if len(point):
            if (np.diff(point) < 0).any():
                order = np.argsort(point, kind="stable")
                point, seg = point[order], seg[order]
            d = segment_m(px[point], py[point], a[seg], b[seg])
            first = np.flatnonzero(np.r_[True, point[1:] != point[:-1]])
            owner = point[first]
            out[owner] = np.minimum(out[owner], np.minimum.reduceat(d, first))
        return out, len(point)


# Track points measured exactly at first by crosstrack_max_m (doubling after).
_MAX_FIRST_BATCH = 256
_SAMPLE_EVERY = 16
# A point further off than this many median segment lengths is measured to
# the tree's nearest segment instead of to every segment within its bound.
_FAR_SEGMENTS = 4.0
# Point-segment pairs measured at once by _Nearest.exact (each pair's
# temporaries are about 200 bytes), and the points of its first chunk.
_MAX_PAIRS = 2**20
_FIRST_CHUNK = 1024


def segment_m(px: np.ndarray, py: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of points (px, py) from segments a -> b, elementwise (or every
    point from every segment, with px, py of shape (n, 1)): GEOS's
    Distance::pointToSegment step for step, so the same figures as shapely's."""
    ax, ay, bx, by = a[:, 0], a[:, 1], b[:, 0], b[:, 1]
    ex, ey = bx - ax, by - ay
    len2 = ex * ex + ey * ey
    with np.errstate(divide="ignore", invalid="ignore"):
        r = ((px - ax) * ex + (py - ay) * ey) / len2
        s = ((ay - py) * ex - (ax - px) * ey) / len2
    to_a = np.sqrt((px - ax) * (px - ax) + (py - ay) * (py - ay))
    to_b = np.sqrt((px - bx) * (px - bx) + (py - by) * (py - by))
    across = np.abs(s) * np.sqrt(len2)
    point_like = len2 == 0.0  # the ends equal, or too close for their squared distance
    return np.where(point_like | (r <= 0.0), to_a, np.where(r >= 1.0, to_b, across))


def polyline_length_m(xy: np.ndarray) -> float:
    xy = np.asarray(xy, float)
    return float(np.hypot(*np.diff(xy, axis=0).T).sum()) if len(xy) > 1 else 0.0


def zone_intrusion(site: LocalScenario, track: np.ndarray) -> tuple[float, int, float]:
    """(length inside any keep-out in metres, number of entries, deepest point in metres)."""
    track = np.asarray(track, float)
    keep_outs = [z.keep_out for z in site.zones]
    if not keep_outs or len(track) < 2:
        return 0.0, 0, 0.0
    union = shapely.union_all(keep_outs)
    shapely.prepare(union)
    inside = shapely.intersection(LineString(track), union)
    length = float(inside.length)
    # a point object made only for the points inside (a predicted track has
    # tens of thousands of points, nearly all outside)
    is_in = shapely.contains_xy(union, track[:, 0], track[:, 1])
    entries = int(np.count_nonzero(is_in[1:] & ~is_in[:-1]) + int(is_in[0]))
    if length > 0 and entries == 0:
        entries = 1  # a stretch that cuts a corner between two samples
    if not is_in.any():
        return length, entries, 0.0
    depth = float(shapely.distance(union.boundary, shapely.points(track[is_in])).max())
    return length, entries, depth


def track_crosstrack_m(
    planned: np.ndarray, track: np.ndarray, on_plan: np.ndarray | None = None
) -> np.ndarray:
    """Every track point's distance from the ``planned`` polyline
    (:func:`crosstrack_m`), 0 where ``on_plan`` marks it as on the plan."""
    if on_plan is None:
        return crosstrack_m(planned, track)
    xt = np.zeros(len(track))
    xt[~on_plan] = crosstrack_m(planned, track[~on_plan])
    return xt


def track_crosstrack_max_m(
    planned: np.ndarray,
    track: np.ndarray,
    on_plan: np.ndarray | None = None,
    legs: np.ndarray | None = None,
) -> float:
    """``track_crosstrack_m(planned, track, on_plan).max()`` for a non-empty
    track, through :func:`crosstrack_max_m` (the points on the plan count 0;
    ``legs`` as there)."""
    if on_plan is None:
        return crosstrack_max_m(planned, track, legs)
    return crosstrack_max_m(planned, track[~on_plan], None if legs is None else legs[~on_plan])


def check_track(
    site: LocalScenario,
    planned: np.ndarray,
    track: np.ndarray,
    on_plan: np.ndarray | None = None,
    crosstrack: np.ndarray | None = None,
) -> TrackCheck:
    """Compare ``track`` (local metres, flight order) with the ``planned`` polyline.

    ``on_plan`` (a predicted track's ``settled`` mask) marks points known to
    lie on the plan (within 0.01 m, sarmission.tracking.SETTLED_XTRACK_M):
    their cross-track is taken as 0 instead of measured. ``crosstrack``: the
    points' distances from the plan (:func:`track_crosstrack_m`) when the
    caller has measured them already."""
    track = np.asarray(track, float)
    planned = np.asarray(planned, float)
    if len(track) == 0:
        raise ValueError("an empty track has nothing to check")
    xt = track_crosstrack_m(planned, track, on_plan) if crosstrack is None else crosstrack
    inside, entries, depth = zone_intrusion(site, track)
    return TrackCheck(
        crosstrack_p50_m=float(np.percentile(xt, 50)),
        crosstrack_p95_m=float(np.percentile(xt, 95)),
        crosstrack_max_m=float(xt.max()),
        inside_zone_m=inside,
        zone_entries=entries,
        zone_depth_m=depth,
        landing_distance_m=float(np.hypot(*(track[-1] - planned[-1]))),
        flown_length_m=polyline_length_m(track),
        planned_length_m=polyline_length_m(planned),
    )
