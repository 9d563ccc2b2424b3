"""A flight path as MAVLink mission items, a geofence, and the checks an
autopilot would otherwise make at upload time (item limit, fence limit,
endurance).

Item sequence of one sortie (``Mission.items``; home is never among them)::

    NAV_TAKEOFF            at the airport, takeoff altitude, param1 = pitch
    DO_CHANGE_SPEED        transit speed
    NAV_WAYPOINT           the climb fix, ahead on the runway heading
    NAV_WAYPOINT ...       transit out, at transit altitude
    NAV_WAYPOINT           first search point, at search altitude
    DO_CHANGE_SPEED        search speed: from the first search point on
    NAV_WAYPOINT ...       the search, at search altitude
    DO_CHANGE_SPEED        transit speed: from the last search point on
    NAV_WAYPOINT ...       the way home, at transit altitude and speed ...
    NAV_WAYPOINT           ... to the approach fix on the extended centreline
    DO_LAND_START          (Landing.LAND) at the approach fix ...
    NAV_LAND               ... at the airport, altitude 0: the glide slope
    NAV_RETURN_TO_LAUNCH   (Landing.RTL) instead of the two above

The path's ends are the runway lanes of :mod:`sarmission.runway`; nothing
before the approach fix is part of the landing, so ArduPlane flies the way
home as a transit (not as its landing stage) and keeps the fence on.

A leg is flown at search speed when both its ends are SEARCH points, otherwise
at transit speed; a DO_CHANGE_SPEED follows the waypoint where that changes
(a DO item runs as soon as the NAV item before it completes).

Frames follow what QGroundControl writes: MAV_FRAME_GLOBAL_RELATIVE_ALT for
the items with a position (take-off, waypoints, land), MAV_FRAME_MISSION for
the items without one (DO_CHANGE_SPEED as QGC's SpeedSection writes it, and
NAV_RETURN_TO_LAUNCH, which QGC gives MAV_FRAME_MISSION because it specifies
no coordinate). DO_LAND_START carries the approach fix in
MAV_FRAME_GLOBAL_RELATIVE_ALT, as LandingComplexItem writes it where the
firmware takes its position (ArduPilot picks the nearest landing sequence by
it); for PX4, which refuses it with a global frame, it is a MAV_FRAME_MISSION
item without one. Yaw params are 0, as
Mission Planner writes them: a fixed-wing autopilot ignores them, and a NaN
(MAVLink's "no preference") is text that not every ground station parses.

Item limits (home included, as the autopilot counts them):

- ArduPilot: (mission storage bytes - 4) / 15 items: 655 on 16 KB boards and
  SITL (the default ``max_items``), 1312 on 32 KB boards, 308 on 8-15 KB.
  Fence: 84 items (one per polygon vertex, one per circle).
- PX4: 500 items on flight controllers (10000 in SITL); fence 63 items.

Set ``MissionSettings.max_items`` / ``max_fence_items`` for the target.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import shapely
from pymavlink.dialects.v20 import common as mavlink
from pyproj import Geod
from shapely.geometry import Polygon

from sarmission.dubins import Pose
from sarmission.errors import PlanningError
from sarmission.types import (
    CircleZone,
    FenceCircle,
    FencePolygon,
    Firmware,
    FlightPath,
    Landing,
    LatLon,
    LocalScenario,
    Mission,
    MissionItem,
    PathPoint,
    Phase,
)

if TYPE_CHECKING:
    from sarmission.path import SortieLeg

XY = tuple[float, float]
Transit = Callable[[XY, XY], Sequence[XY]]

NAV_FRAME = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
DO_FRAME = mavlink.MAV_FRAME_MISSION
SPEED_TYPE_AIRSPEED = 0  # DO_CHANGE_SPEED param1 (MAVLink SPEED_TYPE_AIRSPEED)
THROTTLE_UNCHANGED = -1.0  # DO_CHANGE_SPEED param3
HOME_ALT_M = 0.0  # maritime airports: home at sea level unless told otherwise
_AT_AIRPORT_M = 1.0  # a path end this close to the airport is the airport

# Commands whose item carries a position (lat/lon/alt in params 5-7).
POSITIONED_COMMANDS = frozenset(
    {
        mavlink.MAV_CMD_NAV_TAKEOFF,
        mavlink.MAV_CMD_NAV_WAYPOINT,
        mavlink.MAV_CMD_NAV_LAND,
        mavlink.MAV_CMD_DO_LAND_START,
    }
)
# Positioned commands the aircraft flies to (DO_LAND_START only marks a place).
NAV_POSITIONED_COMMANDS = POSITIONED_COMMANDS - {mavlink.MAV_CMD_DO_LAND_START}

_GEOD = Geod(ellps="WGS84")


@dataclass(frozen=True)
class MissionStats:
    """What one built mission holds, counted from its item list."""

    item_count: int  # home + items: what the autopilot's limit counts
    waypoint_count: int  # NAV_WAYPOINT items
    speed_change_count: int
    fence_item_count: int  # polygon vertices + circles
    distance_m: float  # along the positioned items (and back home for RTL)
    flight_time_s: float  # each leg at the speed in effect when it starts


# --------------------------------------------------------------------------
# Public entry points.


def fitting_fence(site: LocalScenario) -> tuple[FencePolygon | FenceCircle, ...]:
    """The scenario's geofence, or PlanningError when it needs more items than
    ``mission.max_fence_items``. It depends on the zones alone, so the pipeline
    asks before any planning work."""
    settings = site.scenario.mission
    fence = build_fence(site)
    fence_items = fence_item_count(fence)
    if fence_items > settings.max_fence_items:
        raise PlanningError(
            f"geofence needs {fence_items} items, over the limit max_fence_items = "
            f"{settings.max_fence_items} (ArduPilot 84, PX4 63)",
            "simplify the polygon zones (fewer vertices), use circle zones, "
            "or raise max_fence_items if the autopilot allows it",
        )
    return fence


def build_missions(
    site: LocalScenario,
    path: FlightPath,
    transit: Transit | None = None,
    leg: SortieLeg | None = None,
) -> list[Mission]:
    """The mission(s) flying ``path``; one unless the scenario allows a split.

    Without ``MissionSettings.split`` a mission over the item limit or the
    usable endurance raises :class:`PlanningError`. With it, the search part
    is cut into sorties, each with its own take-off and landing. A sortie
    flies from its climb fix to where its search resumes, and from where it
    breaks off to its approach fix, as the path stage flies its transits
    (``leg``, default :class:`sarmission.path.SortieLeg` of ``site``): turns
    at the path's radius from the runway heading onto the heading of the
    search leg it resumes, and from the heading it breaks off on back onto
    the runway heading; an end no direct transit reaches is not made a seam.
    ``transit`` (two points to a zone-free polyline, such as
    ``TransitGraph.shortest_path`` of :mod:`sarmission.transit`) flies them
    as that polyline instead, corners and all, for callers that ask for it.
    A flight closer to a fence than the fence tolerance, by ArduPilot's or
    the ellipsoid's distances, raises PlanningError too
    (:mod:`sarmission.fence_clearance`).
    """
    fence = fitting_fence(site)
    mission = _mission(site, path, fence, name=site.scenario.name)
    missions = _fitting_missions(site, path, fence, mission, transit, leg)
    if site.zones and all(z.fence_margin_m is not None for z in site.zones):
        from sarmission.fence_clearance import check_mission_clearance

        check_mission_clearance(site, missions)
    return missions


def _fitting_missions(site, path, fence, mission, transit, leg) -> list[Mission]:
    settings = site.scenario.mission
    count = 1 + len(mission.items)
    time_s = flight_time_s(site, path)
    usable_s = usable_endurance_s(site)
    over_items = count > settings.max_items
    over_time = usable_s is not None and time_s > usable_s
    if not (over_items or over_time):
        return [mission]
    if not settings.split:
        if over_items:
            raise PlanningError(
                f"mission has {count} items (home included), over the limit "
                f"max_items = {settings.max_items}",
                "raise max_items if the autopilot has more mission storage "
                "(ArduPilot 1312 on 32 KB boards), set split = true to fly it in "
                "several sorties, or use a larger sensor radius (fewer cells)",
            )
        raise PlanningError(
            f"mission needs {time_s / 60:.1f} min of flight, over the usable endurance "
            f"{usable_s / 60:.1f} min (endurance_s x (1 - reserve_fraction))",
            "set split = true to fly it in several sorties, shrink the area, "
            "or use a larger sensor radius",
        )
    if transit is not None:
        return _split(site, path, fence, *_polyline_ends(site, path, transit))
    if leg is None:
        from sarmission.path import SortieLeg

        leg = SortieLeg(site)
    return _split(site, path, fence, *_flyable_ends(site, path, leg))


def mission_stats(mission: Mission) -> MissionStats:
    """Count what was built: items, waypoints, distance and time from the items."""
    speed = mission.cruise_speed_mps
    time_s = 0.0
    distance = 0.0
    here: LatLon | None = None
    for item in mission.items:
        if (commanded := commanded_speed_mps(item)) is not None:
            speed = commanded
            continue
        target = None
        if item.command in NAV_POSITIONED_COMMANDS:
            target = LatLon(item.lat_deg, item.lon_deg)
        elif item.command == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            target = mission.home
        if target is None:
            continue
        if here is not None:
            leg = _geodesic_m(here, target)
            distance += leg
            if speed > 0:
                time_s += leg / speed
        here = target
    return MissionStats(
        item_count=1 + len(mission.items),
        waypoint_count=sum(i.command == mavlink.MAV_CMD_NAV_WAYPOINT for i in mission.items),
        speed_change_count=sum(i.command == mavlink.MAV_CMD_DO_CHANGE_SPEED for i in mission.items),
        fence_item_count=fence_item_count(mission.fence),
        distance_m=distance,
        flight_time_s=time_s,
    )


def flight_time_s(site: LocalScenario, path: FlightPath) -> float:
    """Time along ``path``: search legs at search speed, all others at transit speed."""
    aircraft = site.scenario.aircraft
    total = 0.0
    for a, b in zip(path.points, path.points[1:], strict=False):
        leg = math.hypot(b.x_m - a.x_m, b.y_m - a.y_m)
        total += leg / (
            aircraft.search_speed_mps if _is_search_leg(a, b) else aircraft.transit_speed_mps
        )
    return total


def usable_endurance_s(site: LocalScenario) -> float | None:
    """endurance_s x (1 - reserve_fraction), or None when endurance is not given."""
    aircraft = site.scenario.aircraft
    if aircraft.endurance_s is None:
        return None
    return aircraft.endurance_s * (1.0 - aircraft.reserve_fraction)


def build_fence(site: LocalScenario) -> tuple[FencePolygon | FenceCircle, ...]:
    """Exclusion fences for the no-fly zones.

    A localised scenario sizes each zone's fence (``LocalZone.fence_margin_m``,
    :mod:`sarmission.fence_clearance`): inside the keep-out by the fence
    tolerance as ArduPilot and the ellipsoid measure it, never smaller than
    the zone. Without it (zones built by hand), the fence is the keep-out:

    Circle zones become a circle of radius + margin. Polygon and rectangle
    zones become a polygon around the keep-out: the zone grown with mitred
    corners as far as the keep-out reaches (it covers the rounded keep-out
    with about as many vertices as the zone has, not one per fillet segment),
    or the keep-out itself where that would not cover it.
    """
    from sarmission.fence_clearance import fence_shape

    fence: list[FencePolygon | FenceCircle] = []
    for zone in site.zones:
        if zone.fence_margin_m is not None:  # sized for the autopilot's distances
            fence.append(fence_shape(site.frame, zone, zone.fence_margin_m))
            continue
        if isinstance(zone.source, CircleZone):
            fence.append(
                FenceCircle(
                    center=zone.source.center,
                    radius_m=zone.source.radius_m + zone.source.margin_m,
                )
            )
            continue
        ring = _fence_ring(zone.shape, zone.keep_out, zone.source.margin_m)
        fence.append(FencePolygon(vertices=tuple(site.frame.latlon(x, y) for x, y in ring)))
    return tuple(fence)


def fence_item_count(fence: Sequence[FencePolygon | FenceCircle]) -> int:
    """Fence items as uploaded: one per polygon vertex, one per circle."""
    return sum(len(f.vertices) if isinstance(f, FencePolygon) else 1 for f in fence)


def commanded_speed_mps(item: MissionItem) -> float | None:
    """The speed a DO_CHANGE_SPEED sets (param2), or None: another command,
    or a speed of -1 (no change), -2 (back to the default), 0, NaN or
    infinite (which a hand-edited file may hold and ArduPilot refuses)."""
    if item.command != mavlink.MAV_CMD_DO_CHANGE_SPEED:
        return None
    speed = float(item.param2)
    return speed if math.isfinite(speed) and speed > 0.0 else None


def has_position(item: MissionItem) -> bool:
    """The item carries a position (PX4's DO_LAND_START, in MAV_FRAME_MISSION, does not)."""
    return item.command in POSITIONED_COMMANDS and item.frame != DO_FRAME


# --------------------------------------------------------------------------
# Items.


def _mission(
    site: LocalScenario,
    path: FlightPath,
    fence: tuple[FencePolygon | FenceCircle, ...],
    name: str,
) -> Mission:
    scenario = site.scenario
    return Mission(
        home=scenario.airport,
        home_alt_m=HOME_ALT_M,
        items=tuple(_items(site, path.points)),
        fence=fence,
        firmware=scenario.mission.firmware,
        cruise_speed_mps=scenario.aircraft.transit_speed_mps,
        # QGC only uses hoverSpeed for multirotors; it carries the search speed here.
        hover_speed_mps=scenario.aircraft.search_speed_mps,
        name=name,
    )


def _items(site: LocalScenario, points: Sequence[PathPoint]) -> list[MissionItem]:
    scenario = site.scenario
    aircraft = scenario.aircraft
    settings = scenario.mission
    airport = scenario.airport
    ax, ay = site.airport_xy
    nan = 0.0  # yaw param: ignored by fixed-wing autopilots (see the module docstring)

    def at_airport(p: PathPoint) -> bool:
        return math.hypot(p.x_m - ax, p.y_m - ay) <= _AT_AIRPORT_M

    pts = list(points)
    # NAV_TAKEOFF stands for the airport at the start, NAV_LAND / RTL at the end;
    # the climb fix is the first waypoint, the approach fix the last.
    start = 1 if pts and at_airport(pts[0]) else 0
    end = len(pts) - 1 if len(pts) > start and at_airport(pts[-1]) else len(pts)

    def speed(mps: float) -> MissionItem:
        return MissionItem(
            command=mavlink.MAV_CMD_DO_CHANGE_SPEED,
            frame=DO_FRAME,
            param1=SPEED_TYPE_AIRSPEED,
            param2=mps,
            param3=THROTTLE_UNCHANGED,
        )

    items = [
        MissionItem(
            command=mavlink.MAV_CMD_NAV_TAKEOFF,
            frame=NAV_FRAME,
            param1=settings.takeoff_pitch_deg,
            param4=nan,
            lat_deg=airport.lat_deg,
            lon_deg=airport.lon_deg,
            alt_m=settings.takeoff_altitude_m,
        ),
        speed(aircraft.transit_speed_mps),
    ]
    searching = False
    last_wp: MissionItem | None = None
    # every waypoint's position in one transform: the same figures as
    # site.frame.latlon point by point, without a PROJ call per waypoint
    lat, lon = site.frame.to_geodetic(
        np.array([p.x_m for p in pts[start:end]], dtype=float),
        np.array([p.y_m for p in pts[start:end]], dtype=float),
    )
    lats, lons = np.atleast_1d(lat).tolist(), np.atleast_1d(lon).tolist()
    for i in range(start, end):
        p = pts[i]
        alt = aircraft.search_altitude_m if p.phase == Phase.SEARCH else aircraft.transit_altitude_m
        last_wp = MissionItem(
            command=mavlink.MAV_CMD_NAV_WAYPOINT,
            frame=NAV_FRAME,
            param4=nan,
            lat_deg=lats[i - start],
            lon_deg=lons[i - start],
            alt_m=alt,
        )
        items.append(last_wp)
        nxt = pts[i + 1] if i + 1 < len(pts) else None
        search_next = nxt is not None and _is_search_leg(p, nxt)
        if search_next != searching:
            searching = search_next
            items.append(
                speed(aircraft.search_speed_mps if searching else aircraft.transit_speed_mps)
            )

    if settings.landing == Landing.RTL:
        items.append(MissionItem(command=mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, frame=DO_FRAME))
        return items
    # The landing pattern: the way home ends at the approach fix (the last
    # waypoint, at transit speed); DO_LAND_START marks the landing there, as
    # QGC's LandingComplexItem writes it for firmware that wants its position
    # (frame relative, params 5-7 the final approach fix), and the final is
    # the glide from that fix to NAV_LAND (ArduPlane starts the landing stage
    # at the waypoint before NAV_LAND).
    # PX4 takes DO_LAND_START in MAV_FRAME_MISSION only and refuses it with a
    # global frame (MavlinkMissionManager::parse_mavlink_mission_item); it
    # finds the landing by the item's place in the mission, not a position.
    fix = last_wp or items[0]
    if settings.firmware is Firmware.PX4:
        items.append(MissionItem(command=mavlink.MAV_CMD_DO_LAND_START, frame=DO_FRAME))
    else:
        items.append(
            MissionItem(
                command=mavlink.MAV_CMD_DO_LAND_START,
                frame=NAV_FRAME,
                lat_deg=fix.lat_deg,
                lon_deg=fix.lon_deg,
                alt_m=fix.alt_m,
            )
        )
    items.append(
        MissionItem(
            command=mavlink.MAV_CMD_NAV_LAND,
            frame=NAV_FRAME,
            param4=nan,
            lat_deg=airport.lat_deg,
            lon_deg=airport.lon_deg,
            alt_m=0.0,
        )
    )
    return items


def _item_count(site: LocalScenario, points: Sequence[PathPoint]) -> int:
    """``len(_items(site, points))`` without building the items (no geodetic
    conversion): what the sortie split asks of every candidate sortie."""
    ax, ay = site.airport_xy
    n = len(points)

    def at_airport(p: PathPoint) -> bool:
        return math.hypot(p.x_m - ax, p.y_m - ay) <= _AT_AIRPORT_M

    start = 1 if n and at_airport(points[0]) else 0
    end = n - 1 if n > start and at_airport(points[-1]) else n
    count = 2 + max(0, end - start)  # take-off, its speed, the waypoints
    searching = False
    for i in range(start, end):
        search_next = i + 1 < n and _is_search_leg(points[i], points[i + 1])
        if search_next != searching:
            searching = search_next
            count += 1
    return count + (1 if site.scenario.mission.landing == Landing.RTL else 2)


def _is_search_leg(a: PathPoint, b: PathPoint) -> bool:
    return a.phase == Phase.SEARCH and b.phase == Phase.SEARCH


# --------------------------------------------------------------------------
# Splitting into sorties.


# A sortie's flight out: climb fix (or airport) -> the point its search
# resumes at, both included; and home: the point it breaks off at -> its
# approach fix (or airport), both included.
LegLine = Callable[[int], Sequence[XY]]


def _runway_ends(site: LocalScenario, path: FlightPath) -> tuple[XY, XY, int, int]:
    """The climb fix and the approach fix of ``path`` (the airport where it
    has none), and the indices of its first and last search points."""
    pts = path.points
    search_idx = [i for i, p in enumerate(pts) if p.phase == Phase.SEARCH]
    if len(search_idx) < 2:
        raise PlanningError(
            "the mission is over its limits and has no search legs to split",
            "raise max_items or the endurance, or shorten the transit",
        )
    first, last = search_idx[0], search_idx[-1]
    # Every sortie keeps the path's runway ends: take-off to its climb fix
    # (point 1), and from its approach fix (point -2) to the landing.
    airport = (float(site.airport_xy[0]), float(site.airport_xy[1]))
    climb = (pts[1].x_m, pts[1].y_m) if first > 1 else airport
    approach = (pts[-2].x_m, pts[-2].y_m) if last < len(pts) - 2 else airport
    return climb, approach, first, last


def _polyline_ends(
    site: LocalScenario, path: FlightPath, transit: Transit
) -> tuple[LegLine, LegLine]:
    """The sorties' flights out and home as ``transit``'s polylines."""
    pts = path.points
    climb, approach, _, _ = _runway_ends(site, path)
    return (
        lambda a: transit(climb, (pts[a].x_m, pts[a].y_m)),
        lambda b: transit((pts[b].x_m, pts[b].y_m), approach),
    )


def _flyable_ends(site: LocalScenario, path: FlightPath, leg: SortieLeg) -> tuple[LegLine, LegLine]:
    """The sorties' flights out and home as the path stage flies a transit:
    from the climb fix on the runway heading to the resume point on the
    heading of the search chord that leaves it, and from the break point on
    the heading of the chord that reaches it to the approach fix on the
    runway heading (where the path has no runway end, the heading straight
    at the other end).

    Each vertex of the curve keeps the fillet rule; where the polyline meets
    the path's own chords it keeps it only if it arrives (leaves) near enough
    their heading. Where it does not (the path's chord there is short, part
    of an arc of the search), the curve ends one straight chord short of the
    resume point, or begins one after the break point, on that heading
    (:attr:`SortieLeg.chord_max_m`): a long chord next to a curve keeps the
    rule whatever the chord after it, at the cost of one waypoint."""
    from sarmission.path import corner_fillet_radii

    pts = path.points
    climb, approach, first, last = _runway_ends(site, path)
    fly_r = path.min_turn_radius_m * (1.0 - 1e-9)
    lead_m = leg.chord_max_m * (1.0 + 1e-6) + 1e-3
    # the runway chords next to the fixes (none without a runway end)
    before_climb = [(pts[0].x_m, pts[0].y_m)] if first > 1 else []
    after_approach = [(pts[-1].x_m, pts[-1].y_m)] if last < len(pts) - 2 else []

    def heading(p: XY, q: XY) -> float:
        return math.atan2(q[1] - p[1], q[0] - p[0])

    def xy(i: int) -> XY:
        return (pts[i].x_m, pts[i].y_m)

    climb_h = heading(before_climb[0], climb) if before_climb else None
    approach_h = heading(approach, after_approach[0]) if after_approach else None

    def flyable(line) -> bool:
        return bool(np.all(corner_fillet_radii(line) >= fly_r))

    def first_flyable(tries, around) -> list[XY]:
        """The first of ``tries`` (thunks giving a polyline) flyable between
        the chords ``around`` adds, else the first that could be flown at all;
        PlanningError when none could."""
        fallback: list[XY] | None = None
        error: PlanningError | None = None
        for attempt in tries:
            try:
                line = [(float(x), float(y)) for x, y in attempt()]
            except PlanningError as exc:
                error = error or exc
                continue
            if flyable(around(line)):
                return line
            fallback = fallback or line
        if fallback is None:
            assert error is not None
            raise error
        return fallback

    def out_line(a: int) -> Sequence[XY]:
        at, h = xy(a), heading(xy(a), xy(a + 1))
        start = Pose(*climb, heading(climb, at) if climb_h is None else climb_h)
        back = (at[0] - lead_m * math.cos(h), at[1] - lead_m * math.sin(h))
        tries = [lambda: leg(start, Pose(*at, h))]
        if leg.segment_clear(back, at):
            tries.append(lambda: [*leg(start, Pose(*back, h)), at])
        return first_flyable(tries, lambda line: [*before_climb, *line, xy(a + 1)])

    def home_line(b: int) -> Sequence[XY]:
        at, h = xy(b), heading(xy(b - 1), xy(b))
        end = Pose(*approach, heading(at, approach) if approach_h is None else approach_h)
        ahead = (at[0] + lead_m * math.cos(h), at[1] + lead_m * math.sin(h))
        tries = [lambda: leg(Pose(*at, h), end)]
        if leg.segment_clear(at, ahead):
            tries.append(lambda: [at, *leg(Pose(*ahead, h), end)])
        return first_flyable(tries, lambda line: [xy(b - 1), *line, *after_approach])

    return out_line, home_line


def _split(
    site: LocalScenario,
    path: FlightPath,
    fence: tuple[FencePolygon | FenceCircle, ...],
    out_line: LegLine,
    home_line: LegLine,
) -> list[Mission]:
    settings = site.scenario.mission
    usable_s = usable_endurance_s(site)
    pts = path.points
    search_idx = [i for i, p in enumerate(pts) if p.phase == Phase.SEARCH]
    _, _, first, last = _runway_ends(site, path)
    out_cache: dict[int, tuple[PathPoint, ...]] = {}
    home_cache: dict[int, tuple[PathPoint, ...]] = {}

    def out_leg(a: int) -> tuple[PathPoint, ...]:
        if a == first:
            return pts[:first]
        if a not in out_cache:
            line = out_line(a)
            head = (pts[0],) if first > 1 else ()
            out_cache[a] = head + tuple(PathPoint(x, y, Phase.TRANSIT_OUT) for x, y in line[:-1])
        return out_cache[a]

    def home_leg(b: int) -> tuple[PathPoint, ...]:
        if b == last:
            return pts[last + 1 :]
        if b not in home_cache:
            line = home_line(b)
            tail = (pts[-1],) if last < len(pts) - 2 else ()
            home_cache[b] = tuple(PathPoint(x, y, Phase.TRANSIT_HOME) for x, y in line[1:]) + tail
        return home_cache[b]

    def sortie(a: int, b: int) -> FlightPath:
        return FlightPath(out_leg(a) + pts[a : b + 1] + home_leg(b), path.min_turn_radius_m)

    def reachable(b: int) -> bool:
        """A sortie can break off at ``b`` and the next one resume there."""
        try:
            home_leg(b)
            if b != last:
                out_leg(b)
        except PlanningError:
            return False  # no flight between the airport and this end
        return True

    # Time along the path up to each point (each leg at the speed
    # flight_time_s flies it), for the bound in ``beyond_limits``.
    xy = np.array([(p.x_m, p.y_m) for p in pts], dtype=float)
    search_leg = np.array([_is_search_leg(p, q) for p, q in zip(pts, pts[1:], strict=False)])
    aircraft = site.scenario.aircraft
    leg_s = np.hypot(*np.diff(xy, axis=0).T) / np.where(
        search_leg, aircraft.search_speed_mps, aircraft.transit_speed_mps
    )
    time_to_s = np.concatenate([[0.0], np.cumsum(leg_s)])

    def beyond_limits(a: int, b: int) -> bool:
        """The sortie from ``a`` to ``b`` is over a limit whatever its flight
        home, so ``fits`` is False without planning that flight.

        Its flight out and ``pts[a : b + 1]`` alone already are: a flight
        home (never empty, starting off the search) only adds waypoints and
        speed changes after them (``_item_count`` of the head is at most the
        whole sortie's) and legs of positive length (IEEE addition of a
        non-negative number never lowers a sum: ``flight_time_s`` of the
        head is at most the whole's). Before counting that head, two O(1)
        bounds turn away the ends the bisection below probes far beyond what
        a sortie can hold: each point of the head is a waypoint but the
        first and last, with take-off, its speed change and a landing on
        top; and the time along the path (relative 1e-9 for the order of
        summation)."""
        head = out_leg(a)
        if len(head) + (b - a) + 3 > settings.max_items:
            return True
        if usable_s is not None and time_to_s[b] - time_to_s[a] > usable_s * (1.0 + 1e-9):
            return True
        head_path = FlightPath(head + pts[a : b + 1], path.min_turn_radius_m)
        if 1 + _item_count(site, head_path.points) > settings.max_items:
            return True
        return usable_s is not None and flight_time_s(site, head_path) > usable_s

    def fits(a: int, b: int) -> bool:
        """``reachable(b)`` and the sortie from ``a`` to ``b`` within the
        limits; the flight out from ``b`` (the next sortie's, which the
        limits do not need) is planned only for a sortie within them."""
        if beyond_limits(a, b):
            return False
        try:
            home_leg(b)
        except PlanningError:
            return False
        sub = sortie(a, b)
        if 1 + _item_count(site, sub.points) > settings.max_items:
            return False
        if usable_s is not None and flight_time_s(site, sub) > usable_s:
            return False
        return reachable(b)

    # Chunk ends are search points, so every sortie starts and ends searching.
    pos = {i: k for k, i in enumerate(search_idx)}
    chunks: list[tuple[int, int]] = []
    a = first
    while a != last:
        ka = pos[a]
        lo, hi = ka + 1, len(search_idx) - 1
        # the nearest end the flights to and from the airport reach (a search
        # point whose pose leaves no room to turn beside a zone is passed)
        while lo < hi and not reachable(search_idx[lo]):
            lo += 1
        if not fits(a, search_idx[lo]):
            raise PlanningError(
                f"a sortie cannot fly even one search leg from point {a} within "
                f"max_items = {settings.max_items} and the usable endurance "
                f"{(usable_s or math.inf) / 60:.1f} min",
                "raise max_items or endurance_s, lower reserve_fraction, "
                "or move the airport closer to the area",
            )
        # Largest end that fits; the cost grows with the end almost monotonically.
        while lo < hi:
            mid = (lo + hi + 1) // 2
            if fits(a, search_idx[mid]):
                lo = mid
            else:
                hi = mid - 1
        b = search_idx[lo]
        chunks.append((a, b))
        a = b

    n = len(chunks)
    name = site.scenario.name
    return [
        _mission(site, sortie(a, b), fence, name=f"{name} ({k}/{n})")
        for k, (a, b) in enumerate(chunks, start=1)
    ]


# --------------------------------------------------------------------------
# Geometry helpers.


def _fence_ring(shape: Polygon, keep_out: Polygon, margin_m: float) -> list[XY]:
    candidate = shape
    if margin_m > 0:
        # The keep-out may sit a little beyond the margin (chords of a rounded
        # buffer pushed outwards); grow by the farthest it reaches, mitred.
        reach_m = max(margin_m, shapely.hausdorff_distance(shape, keep_out, densify=0.25))
        candidate = shape.buffer(reach_m * (1 + 1e-6) + 1e-3, join_style="mitre", mitre_limit=4.0)
    if candidate.geom_type != "Polygon" or not candidate.buffer(1e-3).covers(keep_out):
        candidate = keep_out
    if candidate.geom_type != "Polygon":
        candidate = max(candidate.geoms, key=lambda g: g.area)
    coords = list(candidate.exterior.coords)[:-1]
    return [(float(x), float(y)) for x, y in coords]


def _geodesic_m(a: LatLon, b: LatLon) -> float:
    _, _, d = _GEOD.inv(a.lon_deg, a.lat_deg, b.lon_deg, b.lat_deg)
    return float(d)
