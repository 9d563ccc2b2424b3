"""Value types shared by the pipeline stages.

scenario (geodetic) -> LocalScenario (metres) -> Grid -> CellRoute
-> FlightPath -> Mission. Units are in the names; geodetic values are
``lat_deg``/``lon_deg`` (WGS84), local values ``x_m``/``y_m`` (east, north) in
the scenario's projected frame (see :mod:`sarmission.frame`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np
from shapely.geometry import Polygon

if TYPE_CHECKING:
    from sarmission.frame import LocalFrame


# --------------------------------------------------------------------------
# Scenario: what the user wrote, validated, geodetic.


@dataclass(frozen=True)
class LatLon:
    lat_deg: float
    lon_deg: float


@dataclass(frozen=True)
class CircleZone:
    name: str
    center: LatLon
    radius_m: float
    margin_m: float = 0.0


@dataclass(frozen=True)
class RectangleZone:
    """The paper's rotated rectangle, formula (3): sides ``length_m`` (a) >=
    ``width_m`` (b); the a side makes ``angle_deg`` (theta, -90..90) with local
    east, counter-clockwise positive."""

    name: str
    center: LatLon
    length_m: float
    width_m: float
    angle_deg: float
    margin_m: float = 0.0


@dataclass(frozen=True)
class PolygonZone:
    name: str
    vertices: tuple[LatLon, ...]
    margin_m: float = 0.0


Zone = CircleZone | RectangleZone | PolygonZone


@dataclass(frozen=True)
class Aircraft:
    sensor_radius_m: float  # r_s: radar/camera sweep radius
    min_turn_radius_m: float  # r_min (given, or v^2 / (g tan(bank)))
    search_speed_mps: float
    transit_speed_mps: float
    search_altitude_m: float  # above home (MAVLink GLOBAL_RELATIVE_ALT)
    transit_altitude_m: float
    endurance_s: float | None = None  # None: not checked
    reserve_fraction: float = 0.1  # share of endurance kept in reserve
    max_glide_slope_deg: float = 6.0  # steepest final approach the airframe flies
    # steepest bank the autopilot may command (ROLL_LIMIT_DEG); None: the bank
    # of a turn of min_turn_radius_m at the fastest planned speed
    max_roll_deg: float | None = None


@dataclass(frozen=True)
class Weights:
    """The paper's formula (1)-(2) weights. ``k1_per_m`` None means 2 r_s / S_A."""

    k1_per_m: float | None = None
    k2: float = 5.0
    k3: float = 1.0


class Firmware(str, Enum):
    ARDUPILOT = "ardupilot"
    PX4 = "px4"


class Landing(str, Enum):
    LAND = "land"  # DO_LAND_START + NAV_LAND at the airport
    RTL = "rtl"  # NAV_RETURN_TO_LAUNCH


@dataclass(frozen=True)
class MissionSettings:
    firmware: Firmware = Firmware.ARDUPILOT
    landing: Landing = Landing.LAND
    takeoff_altitude_m: float = 100.0
    takeoff_pitch_deg: float = 15.0
    max_items: int = 655  # including home; ArduPilot 16 KB boards and SITL
    max_fence_items: int = 84  # ArduPilot
    split: bool = False  # split an over-long mission instead of refusing it
    heading_step_deg: float = 40.0  # heading change per waypoint on arcs
    turn_radius_factor: float = 1.0  # >= 1: arcs planned at factor * r_min
    # The flown radius of the legs at transit speed (take-off to the search,
    # the search to the landing, a split mission's sorties out and home), when
    # that speed needs wider turns than the search arcs' (sarmission.trackplan
    # sets it); None: the same radius as the search arcs.
    transit_turn_radius_m: float | None = None
    # ArduPilot: choose the arc radius, the waypoint step and the guidance
    # parameters so the predicted track keeps within track_tolerance_m of the
    # plan and zone_buffer_m beyond every zone's margin (sarmission.trackplan);
    # False: fly the arcs as set above with ArduPlane's default guidance and
    # only predict the track
    tracking: bool = True
    # None: the default for the aircraft, max(25 m, 0.1 sensor radius)
    # (trackplan.default_track_tolerance_m)
    track_tolerance_m: float | None = None
    # the predicted track at least margin + this from every zone (PlanningError
    # when no setting keeps it); None: 30 m where the plan allows it
    # (trackplan.zone_buffer_m)
    zone_buffer_m: float | None = None
    approach_slope_deg: float = 4.0  # glide slope from the approach fix to NAV_LAND
    # Clearance kept from every fence by the autopilot's distance model and on
    # the ellipsoid: fence_tolerance_m + fence_tolerance_fraction x distance from home.
    fence_tolerance_m: float = 25.0
    fence_tolerance_fraction: float = 0.0005


@dataclass(frozen=True)
class PocArea:
    """Part of a probability-of-containment map: ``poc`` spread evenly over a polygon."""

    vertices: tuple[LatLon, ...]
    poc: float


@dataclass(frozen=True)
class PocPoint:
    """Part of a probability-of-containment map: ``poc`` at one position."""

    at: LatLon
    poc: float


@dataclass(frozen=True)
class PocMap:
    """Relative probabilities of containment (any positive total; what falls
    outside the searchable water is probability the search cannot find)."""

    source: str  # the file, for messages
    areas: tuple[PocArea, ...] = ()
    points: tuple[PocPoint, ...] = ()


@dataclass(frozen=True)
class SearchParams:
    """The IAMSAR planning values of the ``[search]`` table (geodetic).

    None means "derive from the area" (see :mod:`sarmission.search`). Bearings
    are true, degrees clockwise from north.
    """

    track_spacing_m: float | None = None  # S; None: 2 r_s
    sweep_width_m: float | None = None  # W; None: 2 r_s
    datum: LatLon | None = None  # SS, VS; None: the area's centre
    first_leg_bearing_deg: float = 0.0  # SS, VS
    turn: str = "right"  # SS, VS turn direction; PS, CS side stepped to
    legs: int | None = None  # SS; None: until the square covers the area
    sector_radius_m: float | None = None  # VS R; None: the area's reach from the datum
    sector_patterns: int = 1  # VS: 1, or 2 (the second turned 30 degrees)
    csp: LatLon | None = None  # PS, CS commence search point; None: a corner of the area
    major_axis_bearing_deg: float | None = None  # PS, CS
    length_m: float | None = None  # PS, CS rectangle along the major axis
    width_m: float | None = None  # PS, CS rectangle across it
    track: tuple[LatLon, ...] = ()  # TS intended track; (): the area's long axis
    track_return: bool = True  # TS: TSR (True) or TSN
    traversals: int = 0  # TS; 0: 2 (TSR) or 3 (TSN)
    poc: PocMap | None = None  # None: uniform over the searchable water


@dataclass(frozen=True)
class Scenario:
    name: str
    area: tuple[LatLon, ...]  # search area polygon, open ring
    airport: LatLon  # take-off, landing and home
    zones: tuple[Zone, ...]
    aircraft: Aircraft
    weights: Weights = Weights()
    mission: MissionSettings = MissionSettings()
    frame_origin: LatLon | None = None  # centre of the local frame; None: the area's centre
    runway_heading_deg: float | None = None  # true; None: the heading of the way home
    search: SearchParams = SearchParams()  # IAMSAR patterns and POC ([search] table)


# --------------------------------------------------------------------------
# The same scenario in local metres.


@dataclass(frozen=True)
class LocalZone:
    name: str
    source: Zone  # as the user gave it (for the geofence)
    shape: Polygon  # the zone itself, local metres
    keep_out: Polygon  # shape buffered by its margin: no flight inside
    # The geofence is the zone grown by this (None: by margin_m, the keep-out);
    # see sarmission.fence_clearance. keep_out then reaches at least as far.
    fence_margin_m: float | None = None


@dataclass(frozen=True, eq=False)
class LocalScenario:
    scenario: Scenario
    frame: LocalFrame
    area: Polygon
    airport_xy: tuple[float, float]
    zones: tuple[LocalZone, ...]


# --------------------------------------------------------------------------
# Grid model (paper section 2.1-2.3).

Cell = tuple[int, int]  # (ix, iy): column counted east, row counted north


@dataclass(frozen=True, eq=False)
class Grid:
    """Cells of side ``cell_size_m`` = 2 r_s over the area's bounding box.

    Arrays are indexed ``[ix, iy]``. ``cell_area_m2`` is the part of each cell
    inside the search area and outside every keep-out zone. A cell is
    ``searchable`` when its centre is in the area, outside every keep-out, and
    reachable from the airport. ``blocked`` holds the pairs of 4-neighbours
    whose straight centre-to-centre flight crosses a keep-out.
    """

    origin_x_m: float  # lower-left corner of cell (0, 0)
    origin_y_m: float
    cell_size_m: float
    nx: int
    ny: int
    searchable: np.ndarray  # bool [nx, ny]
    cell_area_m2: np.ndarray  # float [nx, ny]
    blocked: frozenset[frozenset[Cell]] = field(default_factory=frozenset)

    def center(self, cell: Cell) -> tuple[float, float]:
        ix, iy = cell
        return (
            self.origin_x_m + (ix + 0.5) * self.cell_size_m,
            self.origin_y_m + (iy + 0.5) * self.cell_size_m,
        )

    def is_searchable(self, cell: Cell) -> bool:
        ix, iy = cell
        return 0 <= ix < self.nx and 0 <= iy < self.ny and bool(self.searchable[ix, iy])

    def neighbors(self, cell: Cell) -> list[Cell]:
        """Searchable 4-neighbours reachable by a straight flight (the connected domain)."""
        ix, iy = cell
        out = []
        for nb in ((ix + 1, iy), (ix, iy + 1), (ix - 1, iy), (ix, iy - 1)):
            if self.is_searchable(nb) and frozenset((cell, nb)) not in self.blocked:
                out.append(nb)
        return out

    def searchable_cells(self) -> list[Cell]:
        return [(int(i), int(j)) for i, j in zip(*np.nonzero(self.searchable), strict=True)]


@dataclass(frozen=True)
class CellRoute:
    """A planner's answer: the order in which cell centres are flown.

    Repeats are allowed (they are re-search). Consecutive cells need not be
    neighbours: the path stage flies the shortest zone-free transit between them.
    """

    method: str
    cells: tuple[Cell, ...]
    plan_time_s: float = 0.0
    notes: str = ""


@runtime_checkable
class Planner(Protocol):
    """A cell-route planner: a grid in, an ordered cell route out (the path
    stage makes it flyable; the grid model scores the route)."""

    name: str

    def plan(self, site: LocalScenario, grid: Grid) -> CellRoute: ...


# --------------------------------------------------------------------------
# Flyable path.


class Phase(str, Enum):
    TRANSIT_OUT = "transit_out"  # airport to the first search cell
    SEARCH = "search"  # sensor on, at search altitude and speed
    TRANSIT_HOME = "transit_home"  # last search cell back to the airport


@dataclass(frozen=True)
class PathPoint:
    x_m: float
    y_m: float
    phase: Phase


@dataclass(frozen=True)
class FlightPath:
    """A polyline from the airport back to it; every corner flyable at r_min."""

    points: tuple[PathPoint, ...]
    min_turn_radius_m: float

    def xy(self) -> np.ndarray:
        return np.array([(p.x_m, p.y_m) for p in self.points], dtype=float)

    def length_m(self) -> float:
        xy = self.xy()
        return float(np.hypot(*np.diff(xy, axis=0).T).sum()) if len(xy) > 1 else 0.0


@dataclass(frozen=True)
class PathPlan:
    """A path planner's answer: the flyable path itself, airport to airport.

    ``lanes`` are the search legs as placed (local metres, ``((x0, y0), (x1,
    y1))`` each, in flight order and direction): what the planner meant to
    sweep, for maps and tests; the path is what is flown and scored.
    ``runners_up``: the planner's next best plans for the same scenario, best
    first, which the tracking stage flies instead where this one's predicted
    track misses its bounds (sarmission.trackplan).
    """

    method: str
    path: FlightPath
    plan_time_s: float = 0.0
    notes: str = ""
    lanes: tuple[tuple[tuple[float, float], tuple[float, float]], ...] = ()
    runners_up: tuple[PathPlan, ...] = ()


@runtime_checkable
class PathPlanner(Protocol):
    """A path planner: lanes placed in continuous space, flown as a FlightPath.

    It meets the cell-route planners at the FlightPath: mission, writers,
    coverage and every check after it are shared. It has no cell route, so the
    grid model's score (grid J) is not defined for it.
    """

    name: str

    def plan_path(self, site: LocalScenario, grid: Grid) -> PathPlan: ...


# --------------------------------------------------------------------------
# MAVLink mission.


@dataclass(frozen=True)
class MissionItem:
    """One MAVLink MISSION_ITEM_INT; ``command`` and ``frame`` are pymavlink
    enum values (mavutil.mavlink.MAV_CMD_*, MAV_FRAME_*). Coordinates go on the
    wire as degE7 integers."""

    command: int
    frame: int
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    lat_deg: float = 0.0
    lon_deg: float = 0.0
    alt_m: float = 0.0
    autocontinue: bool = True


@dataclass(frozen=True)
class FencePolygon:
    vertices: tuple[LatLon, ...]
    inclusion: bool = False


@dataclass(frozen=True)
class FenceCircle:
    center: LatLon
    radius_m: float
    inclusion: bool = False


@dataclass(frozen=True)
class Mission:
    """What is written and uploaded. ``items`` never holds home: the writers
    and the link add it where a format or autopilot wants it."""

    home: LatLon
    home_alt_m: float
    items: tuple[MissionItem, ...]
    fence: tuple[FencePolygon | FenceCircle, ...] = ()
    firmware: Firmware = Firmware.ARDUPILOT
    cruise_speed_mps: float = 0.0
    hover_speed_mps: float = 0.0
    name: str = ""
