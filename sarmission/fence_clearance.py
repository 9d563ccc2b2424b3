"""Fence clearance as the autopilot measures it, and on the ellipsoid.

ArduPilot does not measure on WGS84. AC_PolyFence_loader turns every polygon
vertex and the vehicle's position into north/east metres from the EKF
origin (home) with ``Location::get_distance_NE``: north = dlat x
LOCATION_SCALING_FACTOR, east = dlon x LOCATION_SCALING_FACTOR x
cos(mean latitude of the two), LOCATION_SCALING_FACTOR = 0.011131884502145034
m per 1e-7 degree (a sphere of radius 6,378,100 m), and tests the point in
that plane. A circle breaches when ``Location::get_distance`` (the same
scaling, between the vehicle and the centre) is below the radius. Over a
600 km leg these differ from the ellipsoid by up to about 1 %, more than a
fence margin.

The tolerance a flight keeps from every fence, by both models, is
``fence_tolerance_m + fence_tolerance_fraction x distance from home``
(MissionSettings; default 25 m + 0.05 %).

- :func:`fit_zone_fence` (used when a scenario is localised) sizes each
  zone's keep-out and fence together: the fence is the zone grown by
  ``fence_margin_m`` (a circle of radius + fence_margin_m; a polygon grown
  with mitred corners), the keep-out the zone grown by the margin the
  planner keeps, at least the user's ``margin_m``. Points on the keep-out's
  edge are measured against the fence by both models, and the fence pulled
  in (down to the zone itself) or the keep-out pushed out until every one is
  at least the tolerance outside the fence, and the fence still covers the
  zone by both models.
- :func:`mission_clearances` measures a built mission's flown legs (sampled
  every few metres near a zone) against its fence by both models: the
  worst clearance per zone and model, which the tests (and
  :func:`check_mission_clearance`) hold to the tolerance.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from pymavlink.dialects.v20 import common as mavlink
from pyproj import Geod, Transformer
from shapely.geometry import Polygon

from sarmission.errors import PlanningError
from sarmission.trackcheck import segment_m
from sarmission.types import (
    CircleZone,
    FenceCircle,
    FencePolygon,
    LatLon,
    LocalScenario,
    LocalZone,
    Mission,
    MissionSettings,
)

LOCATION_SCALING_FACTOR = 0.011131884502145034  # m per 1e-7 deg, R = 6,378,100 m
SAMPLE_M = 20.0  # spacing of flown-leg samples near a fence
NEAR_M = 3000.0  # legs farther than this (plus the tolerance) from every fence are not sampled
_GEOD = Geod(ellps="WGS84")
ELLIPSOID, ARDUPILOT = "ellipsoid", "ArduPilot sphere"


def tolerance_m(settings: MissionSettings, distance_from_home_m):
    return settings.fence_tolerance_m + settings.fence_tolerance_fraction * np.asarray(
        distance_from_home_m, dtype=float
    )


# --------------------------------------------------------------------------
# ArduPilot's distances (Location.cpp), vectorised.


def _e7(deg):
    return np.round(np.asarray(deg, dtype=float) * 1e7)


def _longitude_scale(lat_e7):
    return np.maximum(np.cos(np.radians(np.asarray(lat_e7) * 1e-7)), 0.01)


def _diff_longitude_e7(lon1_e7, lon2_e7):
    d = np.asarray(lon1_e7) - np.asarray(lon2_e7)
    return (d + 1_800_000_000) % 3_600_000_000 - 1_800_000_000


def ardupilot_ne_m(origin: LatLon, lat_deg, lon_deg) -> tuple[np.ndarray, np.ndarray]:
    """``origin.get_distance_NE(point)``: north and east metres from ``origin``."""
    lat0, lon0 = _e7(origin.lat_deg), _e7(origin.lon_deg)
    lat, lon = _e7(lat_deg), _e7(lon_deg)
    north = (lat - lat0) * LOCATION_SCALING_FACTOR
    east = (
        _diff_longitude_e7(lon, lon0)
        * LOCATION_SCALING_FACTOR
        * _longitude_scale((lat + lat0) / 2.0)
    )
    return north, east


def ardupilot_distance_m(a: LatLon, lat_deg, lon_deg) -> np.ndarray:
    """``Location::get_distance`` from ``a`` to each point."""
    lat0, lon0 = _e7(a.lat_deg), _e7(a.lon_deg)
    lat, lon = _e7(lat_deg), _e7(lon_deg)
    dlat = lat - lat0
    dlon = _diff_longitude_e7(lon, lon0) * _longitude_scale((lat + lat0) / 2.0)
    return np.hypot(dlat, dlon) * LOCATION_SCALING_FACTOR


def ellipsoid_distance_m(a: LatLon, lat_deg, lon_deg) -> np.ndarray:
    lat = np.atleast_1d(np.asarray(lat_deg, dtype=float))
    lon = np.atleast_1d(np.asarray(lon_deg, dtype=float))
    _, _, d = _GEOD.inv(np.full_like(lon, a.lon_deg), np.full_like(lat, a.lat_deg), lon, lat)
    return np.asarray(d, dtype=float)


# --------------------------------------------------------------------------
# Signed clearance of points from one fence shape (positive: outside it).


def _aeqd(center: LatLon) -> Transformer:
    return _aeqd_at(round(center.lat_deg, 6), round(center.lon_deg, 6))


@functools.lru_cache(maxsize=256)
def _aeqd_at(lat_deg: float, lon_deg: float) -> Transformer:
    return Transformer.from_crs(
        "EPSG:4326",
        f"+proj=aeqd +lat_0={lat_deg} +lon_0={lon_deg} +ellps=WGS84 +units=m",
        always_xy=True,
    )


# Points measured against a ring's edges at once (n x edges floats per batch).
_GAP_BATCH = 1 << 20


def _polygon_gap(poly: Polygon, x, y) -> np.ndarray:
    """Signed distance of points (x, y) from the polygon's exterior, negative
    inside. The distance is shapely's (GEOS's point-to-segment, the least
    over the ring's edges: trackcheck.segment_m) without a shapely point per
    sample, which would cost more than the measuring."""
    x, y = np.asarray(x, dtype=float).ravel(), np.asarray(y, dtype=float).ravel()
    ring = np.asarray(poly.exterior.coords, dtype=float)
    a, b = ring[:-1], ring[1:]
    d = np.empty(len(x))
    step = max(1, _GAP_BATCH // max(1, len(a)))
    for i in range(0, len(x), step):
        d[i : i + step] = segment_m(x[i : i + step, None], y[i : i + step, None], a, b).min(axis=1)
    inside = shapely.contains_xy(poly, x, y)
    return np.where(inside, -d, d)


def clearance_m(shape: FencePolygon | FenceCircle, home: LatLon, lat_deg, lon_deg) -> dict:
    """{model: clearance of each point from the exclusion ``shape``}, metres."""
    lat = np.atleast_1d(np.asarray(lat_deg, dtype=float))
    lon = np.atleast_1d(np.asarray(lon_deg, dtype=float))
    if isinstance(shape, FenceCircle):
        return {
            ELLIPSOID: ellipsoid_distance_m(shape.center, lat, lon) - shape.radius_m,
            ARDUPILOT: ardupilot_distance_m(shape.center, lat, lon) - shape.radius_m,
        }
    vlat = np.array([v.lat_deg for v in shape.vertices])
    vlon = np.array([v.lon_deg for v in shape.vertices])
    n, e = ardupilot_ne_m(home, vlat, vlon)
    pn, pe = ardupilot_ne_m(home, lat, lon)
    centre = LatLon(float(vlat.mean()), float(vlon.mean()))
    to_xy = _aeqd(centre)
    vx, vy = to_xy.transform(vlon, vlat)
    px, py = to_xy.transform(lon, lat)
    return {
        ELLIPSOID: _polygon_gap(Polygon(np.column_stack((vx, vy))), px, py),
        ARDUPILOT: _polygon_gap(Polygon(np.column_stack((e, n))), pe, pn),
    }


# --------------------------------------------------------------------------
# Sizing the keep-out and the fence of one zone.


@dataclass(frozen=True)
class ZoneFence:
    keep_out: Polygon  # what the planner keeps out of, local metres
    keep_out_margin_m: float  # >= the zone's margin_m
    fence_margin_m: float  # the fence is the zone grown by this (>= 0)


def fence_shape(frame, zone: LocalZone, fence_margin_m: float) -> FencePolygon | FenceCircle:
    """The exclusion fence of ``zone`` grown by ``fence_margin_m``."""
    src = zone.source
    if isinstance(src, CircleZone):
        return FenceCircle(center=src.center, radius_m=src.radius_m + fence_margin_m)
    ring = zone.shape
    if fence_margin_m > 0:
        grown = zone.shape.buffer(fence_margin_m, join_style="mitre", mitre_limit=4.0)
        if grown.geom_type == "Polygon":
            ring = grown
    coords = list(ring.exterior.coords)[:-1]
    return FencePolygon(vertices=tuple(frame.latlon(float(x), float(y)) for x, y in coords))


def _boundary_latlon(frame, poly: Polygon, step_m: float) -> tuple[np.ndarray, np.ndarray]:
    ring = shapely.segmentize(poly.exterior, step_m)
    xy = np.asarray(ring.coords)[:-1]
    lat, lon = frame.to_geodetic(xy[:, 0], xy[:, 1])
    return np.asarray(lat, dtype=float), np.asarray(lon, dtype=float)


def _zone_edge_latlon(frame, zone: LocalZone) -> tuple[np.ndarray, np.ndarray]:
    """Points on the zone's own edge: the true circle (every 0.5 degrees of
    azimuth on the ellipsoid), or the polygon's edges every 200 m."""
    src = zone.source
    if isinstance(src, CircleZone):
        az = np.arange(0.0, 360.0, 0.5)
        lon, lat, _ = _GEOD.fwd(
            np.full_like(az, src.center.lon_deg),
            np.full_like(az, src.center.lat_deg),
            az,
            np.full_like(az, src.radius_m),
        )
        return np.asarray(lat), np.asarray(lon)
    return _boundary_latlon(frame, zone.shape, 200.0)


def fit_zone_fence(
    frame,
    home: LatLon,
    settings: MissionSettings,
    zone: LocalZone,
    grow: Callable[[float], Polygon],
) -> ZoneFence:
    """Keep-out and fence margins for ``zone`` (see the module docstring).
    ``grow(margin_m)`` builds the keep-out for a margin."""
    # the smallest fence that covers the zone by both models
    zone_lat, zone_lon = _zone_edge_latlon(frame, zone)
    fence_min = 0.0
    for _ in range(6):
        cover = clearance_m(fence_shape(frame, zone, fence_min), home, zone_lat, zone_lon)
        poke = max(float(np.max(g)) for g in cover.values())
        if poke <= 0.0:
            break
        fence_min += poke + 0.5
    keep_m = float(zone.source.margin_m)
    fence_m: float | None = None
    for _ in range(12):
        # below a millimetre a buffer can come out degenerate: the zone itself then
        keep_out = grow(keep_m) if keep_m > 1e-3 else zone.shape
        step = max(25.0, min(500.0, keep_out.length / 4000.0))
        lat, lon = _boundary_latlon(frame, keep_out, step)
        tol = tolerance_m(settings, ellipsoid_distance_m(home, lat, lon))
        if fence_m is None:
            fence_m = max(fence_min, keep_m - float(tol.max()))
        gaps = clearance_m(fence_shape(frame, zone, fence_m), home, lat, lon)
        deficit = min(float(np.min(g - tol)) for g in gaps.values())
        if deficit >= 0.0:
            return ZoneFence(keep_out, keep_m, fence_m)
        shrink = -deficit + 0.5
        room = fence_m - fence_min
        fence_m -= min(room, shrink)
        keep_m += max(0.0, shrink - room)
    raise PlanningError(
        f"no fence for zone {zone.name!r} keeps the tolerance "
        f"{settings.fence_tolerance_m:g} m + {settings.fence_tolerance_fraction:g} x distance "
        "by both ArduPilot's and the ellipsoid's distances",
        "raise the zone's margin_m",
    )


# --------------------------------------------------------------------------
# A built mission against its fence.


@dataclass(frozen=True)
class Clearance:
    zone: int  # index into mission.fence
    model: str
    clearance_m: float  # the worst (smallest) clearance of the flown legs
    tolerance_m: float  # at that point
    where: LatLon

    @property
    def ok(self) -> bool:
        return self.clearance_m >= self.tolerance_m


_FLOWN = {mavlink.MAV_CMD_NAV_TAKEOFF, mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_CMD_NAV_LAND}


def flown_polyline(site: LocalScenario, mission: Mission) -> np.ndarray:
    """The flown legs as local x, y: home, every positioned NAV item, home
    again after RTL."""
    pts = [mission.home]
    for item in mission.items:
        if item.command in _FLOWN:
            pts.append(LatLon(item.lat_deg, item.lon_deg))
        elif item.command == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            pts.append(mission.home)
    lat = np.array([p.lat_deg for p in pts])
    lon = np.array([p.lon_deg for p in pts])
    x, y = site.frame.to_local(lat, lon)
    return np.column_stack((np.atleast_1d(x), np.atleast_1d(y)))


KEEP_REACHES = 3.0  # samples kept within this many reaches of the fence (see _samples)


def _samples(xy: np.ndarray, near: Polygon, reach_m: float) -> np.ndarray:
    """Every ``SAMPLE_M`` along the legs that come within ``reach_m`` of
    ``near``, on the stretch of each leg within ``KEEP_REACHES`` reaches of
    it (a 1,000 km lane that ends at a zone is not sampled to its far end).
    A sample left out is at least three reaches from the fence and a kept
    one within a reach and a step of it, so the least clearance (both models
    agree to about 1 %) is always at a kept sample: the same point, the same
    figure as sampling the whole leg."""
    segs = shapely.linestrings(np.stack([xy[:-1], xy[1:]], axis=1))
    close = np.flatnonzero(shapely.dwithin(segs, near, reach_m))
    if not len(close):
        return np.zeros((0, 2))
    a, b = xy[close], xy[close + 1]
    n = np.array([max(1, math.ceil(math.dist(p, q) / SAMPLE_M)) for p, q in zip(a, b, strict=True)])
    # the fractions of each close leg within KEEP_REACHES reaches of ``near``
    cut = shapely.intersection(segs[close], near.buffer(KEEP_REACHES * reach_m, quad_segs=16))
    xy_cut, at = shapely.get_coordinates(cut, return_index=True)
    d = b - a
    len2 = np.maximum((d**2).sum(1), 1e-300)
    t_at = ((xy_cut - a[at]) * d[at]).sum(1) / len2[at]
    t0 = np.full(len(close), np.inf)
    t1 = np.full(len(close), -np.inf)
    np.minimum.at(t0, at, t_at)
    np.maximum.at(t1, at, t_at)
    # k / n in [t0, t1] with a step's slack either side (rounding), within 0..n
    k0 = np.where(t1 >= t0, np.clip(np.floor(t0 * n) - 1, 0, n), 0).astype(int)
    k1 = np.where(t1 >= t0, np.clip(np.ceil(t1 * n) + 1, 0, n), n).astype(int)
    count = k1 - k0 + 1
    # each close segment at fractions k / n, k0..k1, in order: what
    # np.linspace(0, 1, n + 1) gives there (k * (1 / n), the last exactly 1)
    seg = np.repeat(np.arange(len(close)), count)
    k = k0[seg] + np.arange(len(seg)) - np.repeat(np.cumsum(count) - count, count)
    t = k * (1.0 / n[seg])
    t[k == n[seg]] = 1.0
    return a[seg] + (b[seg] - a[seg]) * t[:, None]


def mission_clearances(site: LocalScenario, mission: Mission) -> list[Clearance]:
    """The worst clearance of ``mission``'s flown legs from each of its fences,
    by each model (none for a fence no leg comes near)."""
    settings = site.scenario.mission
    xy = flown_polyline(site, mission)
    out: list[Clearance] = []
    for k, shape in enumerate(mission.fence):
        if shape.inclusion:
            continue
        if isinstance(shape, FenceCircle):
            cx, cy = site.frame.point(shape.center)
            local = shapely.Point(cx, cy).buffer(shape.radius_m, 64)
        else:
            local = Polygon([site.frame.point(v) for v in shape.vertices])
        far_tol = float(tolerance_m(settings, 5_000_000.0))
        pts = _samples(xy, local, NEAR_M + far_tol)
        if not len(pts):
            continue
        lat, lon = site.frame.to_geodetic(pts[:, 0], pts[:, 1])
        lat, lon = np.atleast_1d(lat), np.atleast_1d(lon)
        tol = tolerance_m(settings, ellipsoid_distance_m(mission.home, lat, lon))
        for model, gap in clearance_m(shape, mission.home, lat, lon).items():
            i = int(np.argmin(gap - tol))
            out.append(Clearance(k, model, float(gap[i]), float(tol[i]), LatLon(lat[i], lon[i])))
    return out


def check_mission_clearance(site: LocalScenario, missions: Sequence[Mission]) -> None:
    """PlanningError naming the first fence a mission comes too close to."""
    for m in missions:
        for c in mission_clearances(site, m):
            if not c.ok:
                raise PlanningError(
                    f"the flight passes {c.clearance_m:.1f} m from fence {c.zone} by the "
                    f"{c.model} model at ({c.where.lat_deg:.5f}, {c.where.lon_deg:.5f}), "
                    f"under the tolerance {c.tolerance_m:.1f} m",
                    "raise the zone's margin_m or lower mission.fence_tolerance_m",
                )
