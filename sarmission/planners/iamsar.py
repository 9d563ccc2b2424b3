"""The IAMSAR Manual's patterns as path planners: ``expanding-square``,
``sector``, ``parallel-track``, ``creeping-line``, ``track-line``.

Each takes its geometry from :mod:`sarmission.search` (the scenario's
``[search]`` values, or defaults for the whole area) and flies it with
:func:`sarmission.leg_path.fly_legs`: legs cut to the searchable water,
corners flown as arcs of at least r_min, joins and the airport legs by the
zone-free transit. They answer with the flyable path itself, so the grid
model's J is not defined for them; their rows carry the flown figures, POD
and POS.
"""

from __future__ import annotations

import time

from sarmission.leg_path import fly_legs
from sarmission.search import pattern_legs
from sarmission.types import Grid, LocalScenario, PathPlan


class PatternPlanner:
    """One IAMSAR pattern, named by its CLI method: a path planner
    (:class:`sarmission.types.PathPlanner`)."""

    name = ""

    def legs(self, site: LocalScenario):
        return pattern_legs(site, self.name)

    def plan_path(self, site: LocalScenario, grid: Grid) -> PathPlan:
        started = time.perf_counter()
        legs = self.legs(site)
        path, flown = fly_legs(site, legs, self.name)
        return PathPlan(
            method=self.name,
            path=path,
            plan_time_s=time.perf_counter() - started,
            notes=f"IAMSAR {self.name}: {len(legs)} legs, {len(flown)} flown",
            lanes=tuple(flown),
        )


class ExpandingSquare(PatternPlanner):
    name = "expanding-square"


class SectorSearch(PatternPlanner):
    name = "sector"


class ParallelTrack(PatternPlanner):
    name = "parallel-track"


class CreepingLine(PatternPlanner):
    name = "creeping-line"


class TrackLine(PatternPlanner):
    name = "track-line"


PATTERN_PLANNERS = {
    cls.name: cls for cls in (ExpandingSquare, SectorSearch, ParallelTrack, CreepingLine, TrackLine)
}
