"""What the flown path actually sweeps, measured exactly with shapely.

The sensor sweeps a disc of radius r_s around the aircraft while it flies the
SEARCH part of the path, so the swept area is the r_s buffer of that polyline.
Only what lies in the search area outside every keep-out counts (the
*searchable* region; its area is the denominator of ``coverage_rate``).

The pipeline does not score plans with this module: a written mission's
coverage, missed and re-searched figures all come from the pass raster of
:mod:`sarmission.flown` (one measure, so covered + missed is the searchable
area exactly, and its cost grows with the path's length), which the tests
hold to these exact areas. What is left here is the exact reference and
:func:`swept_region`, one buffer of the search legs that the maps draw. The
re-search below unites pairwise overlaps of pieces, quadratic in the path's
length in the worst case: for tests and small cases, not for every method run.

Re-search (``research_area_m2``): the SEARCH polyline is cut into consecutive
pieces of arc length close to 2 r_s (one cell side). A point is re-searched
when it is swept by two pieces with at least ``RESEARCH_GAP_PIECES`` other
pieces between them, i.e. by two passes at least 4 r_s of flight apart. On a
straight line pieces that far apart cannot overlap (their buffers are 2 r_s
apart), so a single pass, turns included, is never counted against itself;
adjacent lanes 2 r_s apart only touch. Overlap of bulb turns over already swept
ground, crossing lanes and revisited cells are counted.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from pymavlink.dialects.v20 import common as mavlink
from shapely.geometry import LineString, Point, Polygon
from shapely.geometry.base import BaseGeometry
from shapely.ops import substring, unary_union
from shapely.strtree import STRtree

from sarmission.mission import has_position
from sarmission.path import search_polyline
from sarmission.types import FlightPath, LocalScenario, Mission, Phase

RESEARCH_GAP_PIECES = 2


@dataclass(frozen=True, eq=False)
class PathCoverage:
    covered_area_m2: float  # searchable area swept at least once
    missed_area_m2: float  # searchable area never swept
    coverage_rate: float  # covered / searchable, 0..1
    research_area_m2: float  # searchable area swept by two passes (see module doc)
    searchable_area_m2: float  # area minus keep-outs
    swept: BaseGeometry  # the swept region within the searchable region (for maps)
    research: BaseGeometry  # the re-searched region

    @property
    def research_rate(self) -> float:
        return self.research_area_m2 / self.searchable_area_m2 if self.searchable_area_m2 else 0.0


def searchable_region(site: LocalScenario) -> BaseGeometry:
    """The search area minus every keep-out."""
    keep_outs = [z.keep_out for z in site.zones if not z.keep_out.is_empty]
    return site.area.difference(unary_union(keep_outs)) if keep_outs else site.area


def path_coverage(site: LocalScenario, path: FlightPath) -> PathCoverage:
    """Coverage of ``site``'s searchable region by ``path``'s SEARCH part."""
    line = search_polyline(path)
    return _coverage(site, [] if line is None else [line])


def mission_runs(
    site: LocalScenario, mission: Mission, commands: Sequence[int] | None = None
) -> list[tuple[Phase, np.ndarray]]:
    """The legs ``mission`` flies, as written, in runs of one phase (local
    metres): through its positioned items (take-off, waypoints, landing), or
    only those whose command is in ``commands``.

    The builder (:mod:`sarmission.mission`) changes speed in a fixed order:
    transit after take-off, search where the search begins, transit where it
    ends. A leg is flown at the speed in effect when it starts, so a search run
    begins at the point reached before the search-speed change; consecutive
    runs share that point. Transit before the first search is TRANSIT_OUT,
    after it TRANSIT_HOME; runs of fewer than two points are left out.
    """
    runs: list[tuple[Phase, list[tuple[float, float]]]] = []
    phase = Phase.TRANSIT_OUT
    last: tuple[float, float] | None = None
    changes = 0
    for item in mission.items:
        if item.command == mavlink.MAV_CMD_DO_CHANGE_SPEED:
            changes += 1
            if changes % 2 == 0:  # 1st: transit, 2nd: search, 3rd: transit, ...
                now = Phase.SEARCH
            else:
                now = Phase.TRANSIT_OUT if changes == 1 else Phase.TRANSIT_HOME
            if now is not phase:
                runs.append((now, [last] if last is not None else []))
            phase = now
        elif (item.command in commands) if commands is not None else has_position(item):
            x, y = site.frame.to_local(item.lat_deg, item.lon_deg)
            last = (float(x), float(y))
            if not runs:
                runs.append((phase, []))
            runs[-1][1].append(last)
    return [(ph, np.asarray(xy, dtype=float)) for ph, xy in runs if len(xy) >= 2]


def mission_search_lines(site: LocalScenario, mission: Mission) -> list[LineString]:
    """The legs ``mission`` flies at search speed, in local metres: the SEARCH
    runs of :func:`mission_runs` through its waypoints."""
    runs = mission_runs(site, mission, (mavlink.MAV_CMD_NAV_WAYPOINT,))
    return [LineString(xy) for phase, xy in runs if phase is Phase.SEARCH]


def mission_coverage(site: LocalScenario, missions: Sequence[Mission]) -> PathCoverage:
    """Coverage measured on the missions as written (every sortie's search legs)."""
    return _coverage(site, [line for m in missions for line in mission_search_lines(site, m)])


def swept_region(
    site: LocalScenario, lines: Sequence[LineString | Point], region: BaseGeometry | None = None
) -> BaseGeometry:
    """The searchable water within r_s of any of ``lines`` (local metres): the
    union of each leg's r_s buffer, clipped to ``region`` (default: the site's
    searchable region). Empty when there are no legs."""
    if region is None:
        region = searchable_region(site)
    if not lines:
        return Polygon()
    r_s = site.scenario.aircraft.sensor_radius_m
    # one buffer per leg (GEOS resolves a leg's own overlaps), then the union
    # of those few polygons, not of a disc per 2 r_s piece as in _research
    return unary_union([line.buffer(r_s) for line in lines]).intersection(region)


def mission_swept(site: LocalScenario, missions: Sequence[Mission]) -> BaseGeometry:
    """:func:`swept_region` of every sortie's search legs as written (for the maps)."""
    return swept_region(site, [line for m in missions for line in mission_search_lines(site, m)])


def _coverage(site: LocalScenario, lines: list[LineString | Point]) -> PathCoverage:
    r_s = site.scenario.aircraft.sensor_radius_m
    region = searchable_region(site)
    total = float(region.area)
    if not lines:
        empty = Polygon()
        return PathCoverage(0.0, total, 0.0, 0.0, total, empty, empty)
    swept = swept_region(site, lines, region)
    covered = float(swept.area)
    research = _research(lines, r_s).intersection(region)
    return PathCoverage(
        covered_area_m2=covered,
        missed_area_m2=max(0.0, total - covered),
        coverage_rate=covered / total if total > 0 else 0.0,
        research_area_m2=float(research.area),
        searchable_area_m2=total,
        swept=swept,
        research=research,
    )


def _research(lines: Sequence[LineString | Point], r_s: float) -> BaseGeometry:
    # Sorties follow one another in the piece list, with empty spacers between
    # them, so ground that two sorties both sweep (the seam) counts as re-searched.
    pieces = []
    for line in lines:
        if line.geom_type != "LineString" or line.length <= 0.0:
            continue
        n = max(1, round(line.length / (2.0 * r_s)))
        step = line.length / n
        pieces += [substring(line, i * step, (i + 1) * step) for i in range(n)]
        pieces += [Point()] * (RESEARCH_GAP_PIECES + 1)
    if not any(not p.is_empty for p in pieces):
        return Polygon()
    discs = shapely.buffer(pieces, r_s)
    tree = STRtree(discs)
    overlaps = []
    for i, disc in enumerate(discs):
        far = [int(j) for j in tree.query(disc) if j < i - RESEARCH_GAP_PIECES]
        if far:
            overlaps.append(disc.intersection(unary_union([discs[j] for j in far])))
    return unary_union(overlaps) if overlaps else Polygon()
