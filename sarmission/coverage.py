"""What the flown path actually sweeps, measured with shapely.

The sensor sweeps a disc of radius r_s around the aircraft while it flies the
SEARCH part of the path, so the swept area is the r_s buffer of that polyline.
Only what lies in the search area outside every keep-out counts (the
*searchable* region; its area is the denominator of ``coverage_rate``).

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

from dataclasses import dataclass

import shapely
from shapely.geometry import LineString, Point, Polygon
from shapely.geometry.base import BaseGeometry
from shapely.ops import substring, unary_union
from shapely.strtree import STRtree

from sarmission.path import search_polyline
from sarmission.types import FlightPath, LocalScenario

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
    r_s = site.scenario.aircraft.sensor_radius_m
    region = searchable_region(site)
    total = float(region.area)
    line = search_polyline(path)
    if line is None:
        empty = Polygon()
        return PathCoverage(0.0, total, 0.0, 0.0, total, empty, empty)
    swept = line.buffer(r_s).intersection(region)
    covered = float(swept.area)
    research = _research(line, r_s).intersection(region)
    return PathCoverage(
        covered_area_m2=covered,
        missed_area_m2=max(0.0, total - covered),
        coverage_rate=covered / total if total > 0 else 0.0,
        research_area_m2=float(research.area),
        searchable_area_m2=total,
        swept=swept,
        research=research,
    )


def _research(line: LineString | Point, r_s: float) -> BaseGeometry:
    if line.geom_type != "LineString" or line.length <= 0.0:
        return Polygon()
    n = max(1, round(line.length / (2.0 * r_s)))
    step = line.length / n
    pieces = [substring(line, i * step, (i + 1) * step) for i in range(n)]
    discs = shapely.buffer(pieces, r_s)
    tree = STRtree(discs)
    overlaps = []
    for i, disc in enumerate(discs):
        far = [int(j) for j in tree.query(disc) if j < i - RESEARCH_GAP_PIECES]
        if far:
            overlaps.append(disc.intersection(unary_union([discs[j] for j in far])))
    return unary_union(overlaps) if overlaps else Polygon()
