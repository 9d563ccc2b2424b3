"""The whole job in one call: scenario file -> plans per method -> scores -> files.

Everything the CLI's ``plan`` command does is here, so a script can do the same
with ``import sarmission.pipeline``. Each stage is the library's own module; this
module only chains them and gathers what the comparison table shows.
"""

from __future__ import annotations

import gc
import math
import multiprocessing
import os
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path

import numpy as np
import shapely

from sarmission.coverage import mission_swept
from sarmission.effectiveness import Effectiveness, cell_poc, effectiveness
from sarmission.errors import PlanningError, ScenarioError
from sarmission.flown import FlownScore, flown_lower_bound, mission_flown_score
from sarmission.grid import build_grid, keep_out_union
from sarmission.mission import build_missions, fitting_fence, flight_time_s, mission_stats
from sarmission.model import RouteScore, score_route
from sarmission.parameters import FlightParameters, flight_parameters
from sarmission.path import SortieLeg, build_path
from sarmission.planners import get_planner, planner_names
from sarmission.scenario import load_scenario, localize
from sarmission.stages import NO_HOOKS, StageHooks
from sarmission.tracking_px4 import NPFGSettings
from sarmission.trackplan import TrackingPlan, choose_tracking, with_zone_room
from sarmission.types import (
    Cell,
    CellRoute,
    FlightPath,
    Grid,
    LocalScenario,
    Mission,
    PathPlan,
    PathPlanner,
)


@dataclass(frozen=True, eq=False)
class MethodResult:
    """One method's plan, from the planner's answer to the missions.

    A cell-route planner has ``route`` and ``score`` (the grid model); a path
    planner has neither (None: grid J is not defined without a cell route) and
    ``path_plan`` instead. Everything from ``path`` on is the shared stage.
    """

    method: str
    route: CellRoute | None  # cell-route planners only
    score: RouteScore | None  # the paper's grid-model figures; None for path planners
    path: FlightPath
    missions: tuple[Mission, ...]
    path_time_s: float  # the flown path, timed as the endurance check times it
    flown: FlownScore  # J and coverage measured on the missions as written (sarmission.flown)
    parameters: FlightParameters | None = None  # what the autopilot needs for these missions
    plan_time_s: float = 0.0  # the planner's own time, seconds
    path_plan: PathPlan | None = None  # path planners only
    effect: Effectiveness | None = None  # POD per cell and POS of the flown path

    @property
    def kind(self) -> str:
        """``"cells"`` (cell-route planner) or ``"path"`` (path planner)."""
        return "cells" if self.route is not None else "path"

    @property
    def coverage(self) -> FlownScore:
        """The written missions' coverage: ``covered_area_m2``, ``missed_area_m2``,
        ``research_area_m2`` and ``coverage_rate`` (of the searchable water)
        from the same pass raster as flown J, so covered + missed is the
        searchable area. Its ``research_rate`` and ``missed_rate`` are of S_A."""
        return self.flown

    @property
    def grid_J(self) -> float | None:
        """The grid model's J, or None for a path planner (no cell route to score)."""
        return None if self.score is None else self.score.J

    tracking: TrackingPlan | None = None  # guidance and the track predicted with it

    @property
    def predicted_xtrack_m(self) -> float | None:
        """The predicted cross-track bound (largest distance from the plan), metres."""
        return None if self.tracking is None else self.tracking.predicted_xtrack_m

    @property
    def flies_as_written(self) -> bool:
        """The autopilot is predicted to fly the missions as written: the
        predicted track within the tracking tolerance of them and the zone
        buffer clear of every zone (True where tracking is off: nothing is
        predicted). Its flown J, measured on the written missions, is then
        what is flown; otherwise the aircraft flies something else."""
        return self.tracking is None or self.tracking.flies_as_written

    def off_track_reason(self) -> str | None:
        """Why the missions are not flown as written (None when they are)."""
        if self.flies_as_written:
            return None
        t = self.tracking
        parts = []
        if t.predicted_xtrack_m > t.tolerance_m:
            parts.append(
                f"the autopilot is predicted to fly up to {t.predicted_xtrack_m:.0f} m off "
                f"its mission (mission.track_tolerance_m {t.tolerance_m:.0f} m)"
            )
        if t.clearance_m < t.buffer_m:
            parts.append(
                f"its predicted track comes within {t.clearance_m:.0f} m of a zone's margin "
                f"(mission.zone_buffer_m {t.buffer_m:.0f} m)"
            )
        return " and ".join(parts)

    @cached_property  # a geodesic per leg: measured once, read by the row and the map
    def flown_time_s(self) -> float:
        """The written missions' flight time, take-off to landing, every sortie,
        each leg at the speed its items set (mission.mission_stats)."""
        return sum(mission_stats(m).flight_time_s for m in self.missions)

    @property
    def mission_items(self) -> int:
        """Items including home, summed over the missions (what the vehicle stores)."""
        return sum(len(m.items) + 1 for m in self.missions)


@dataclass(frozen=True, eq=False)
class PlanResult:
    site: LocalScenario
    grid: Grid
    results: tuple[MethodResult, ...]
    flown_bound: float  # a lower bound on any plan's flown J (flown.flown_lower_bound)
    skipped: tuple[tuple[str, str], ...] = ()  # (method, why) that could not plan this site
    # --method best: (method, flown J, flown as written) of every planner
    # compared, the kept one the only result
    compared: tuple[tuple[str, float, bool], ...] = ()

    def best(self) -> MethodResult:
        """The method whose written mission has the lowest flown J, of those
        the autopilot is predicted to fly as written
        (:attr:`MethodResult.flies_as_written`) when any is: another's flown J
        is not what its aircraft would fly."""
        flown = [r for r in self.results if r.flies_as_written] or list(self.results)
        return min(flown, key=lambda r: r.flown.J)

    def lower_off_track(self) -> list[MethodResult]:
        """The methods with a lower flown J than :meth:`best` that are left
        out of the recommendation because they are not flown as written."""
        best = self.best()
        return [r for r in self.results if r.flown.J < best.flown.J and not r.flies_as_written]

    def warnings(self) -> list[str]:
        """Every method's parameter warnings, each once, in order, then the
        methods that could not plan this scenario."""
        seen: dict[str, None] = {}
        for r in self.results:
            for w in r.parameters.warnings if r.parameters else ():
                seen.setdefault(w, None)
        for r in self.results:
            if (why := r.off_track_reason()) is not None:
                seen.setdefault(
                    f"method {r.method}: {why}; its flown J is not what it would fly "
                    "(raise aircraft.max_roll_deg or mission.track_tolerance_m)",
                    None,
                )
        for name, reason in self.skipped:
            seen.setdefault(f"method {name} left out: {reason}", None)
        return list(seen)


# ``--method best`` (the default of plan, upload and verify): our planners,
# each through the whole pipeline, and the one whose written mission has the
# lowest flown J kept (sweep is best on most of bench.bench_flown, optimised on
# the rest; docs/sweep.md)
BEST = "best"
BEST_OF = ("sweep", "optimised")


def resolve_methods(method: str) -> list[str]:
    """``all``, ``best`` (:data:`BEST_OF`) or a comma-separated list ->
    planner names (checked by get_planner)."""
    if method == "all":
        return planner_names()
    if method.strip() == BEST:
        return list(BEST_OF)
    names = [m.strip() for m in method.split(",") if m.strip()]
    if not names:
        raise ScenarioError(
            "--method",
            f"{method!r} names no method",
            f"give one of {', '.join(planner_names())}, a comma-separated list or 'all'",
        )
    if BEST in names:
        raise ScenarioError(
            "--method",
            f"{BEST!r} stands alone in {method!r}",
            f"use --method {BEST}, or list the planners to compare",
        )
    for name in names:
        get_planner(name)  # raises a ScenarioError naming --method
    return names


def unreachable_cells(site: LocalScenario, grid: Grid) -> list[Cell]:
    """Cells whose centre is in the area and outside every zone, yet that no
    zone-free flight from the airport reaches (enclosed by no-fly zones)."""
    ix, iy = np.meshgrid(np.arange(grid.nx), np.arange(grid.ny), indexing="ij")
    cx = grid.origin_x_m + (ix + 0.5) * grid.cell_size_m
    cy = grid.origin_y_m + (iy + 0.5) * grid.cell_size_m
    open_water = shapely.contains_xy(site.area, cx, cy)
    keep_out = keep_out_union(site)
    if not keep_out.is_empty:
        open_water &= ~shapely.intersects_xy(keep_out, cx, cy)
    enclosed = open_water & ~grid.searchable
    return [(int(i), int(j)) for i, j in zip(*np.nonzero(enclosed), strict=True)]


# Planning makes millions of small objects that live until it ends (poses,
# pieces, Dubins paths and transits kept in the airspace's caches); at the
# interpreter's default threshold (700) the cyclic collector runs thousands of
# times over them, a quarter of the CPU time of a UAV case. Planning frees
# nothing in cycles worth collecting that often.
_GC_THRESHOLD0 = 50_000


@contextmanager
def _fewer_collections() -> Iterator[None]:
    """Raise the collector's first threshold while planning; put it back after."""
    before = gc.get_threshold()
    gc.set_threshold(max(before[0], _GC_THRESHOLD0), *before[1:])
    try:
        yield
    finally:
        gc.set_threshold(*before)


def plan_site(site: LocalScenario, methods: list[str], hooks: StageHooks = NO_HOOKS) -> PlanResult:
    """Plan ``site`` with each method. PlanningError when part of the area
    cannot be reached at all: a search plan must not leave it out silently.
    ``hooks`` times the stages or shows their progress (see sarmission.stages)."""
    with _fewer_collections():
        return _plan_site(site, methods, hooks)


def _plan_site(site: LocalScenario, methods: list[str], hooks: StageHooks) -> PlanResult:
    fitting_fence(site)  # a geofence over the item limit is refused before any work
    with hooks.stage("grid"):
        grid = build_grid(site)
        enclosed = unreachable_cells(site, grid)
    if enclosed:
        where = site.frame.latlon(*grid.center(enclosed[0]))
        raise PlanningError(
            f"{len(enclosed)} search cell(s) are enclosed by no-fly zones and cannot be reached "
            f"from the airport (the first centred at {where.lat_deg:.5f}, {where.lon_deg:.5f})",
            "shrink the zones' margins to open a way in, or cut that part out of the area",
        )
    poc = cell_poc(site, grid)
    results = []
    skipped: list[tuple[str, str]] = []
    for name, got in _each_method(site, grid, methods, poc, hooks):
        if isinstance(got, PlanningError):
            if len(methods) == 1:
                raise got
            # One method that cannot fly this scenario does not sink the comparison.
            skipped.append((name, str(got)))
        else:
            results.append(got)
    if not results:
        name, reason = skipped[0]
        raise PlanningError(f"no method could plan this scenario ({name}: {reason})", "")
    return PlanResult(
        site=site,
        grid=grid,
        results=tuple(results),
        flown_bound=flown_lower_bound(site),
        skipped=tuple(skipped),
    )


JOBS_ENV = "SARMISSION_JOBS"  # processes the methods of one plan may run in (1: one after another)


def method_jobs(n_methods: int, hooks: StageHooks = NO_HOOKS) -> int:
    """How many processes the methods of one plan run in: one per method, up
    to the CPUs this process may use, or ``SARMISSION_JOBS``. One (in this
    process, one after another) for a single method, for hooks that measure
    this process's stages (:class:`sarmission.stages.StageLog`: the bench),
    and where processes cannot be forked."""
    if n_methods < 2 or hooks.one_process or sys.platform != "linux":
        return 1
    asked = os.environ.get(JOBS_ENV, "").strip()
    if asked:
        try:
            jobs = int(asked)
        except ValueError:
            raise ScenarioError(
                JOBS_ENV, f"{asked!r} is not a whole number", "set it to 1 or more, or unset it"
            ) from None
        if jobs < 1:
            raise ScenarioError(JOBS_ENV, f"{jobs} is below 1", "set it to 1 or more, or unset it")
    else:
        jobs = len(os.sched_getaffinity(0))
    return max(1, min(n_methods, jobs))


# What the forked method processes plan: (site, grid, poc), set just before
# the pool forks, so nothing of it is pickled on the way in.
_FORKED: tuple | None = None


def _forked_method(name: str):
    """One method in a forked process: its MethodResult, or the error's kind
    and arguments (an exception with arguments of its own does not unpickle)."""
    site, grid, poc = _FORKED
    with _fewer_collections():
        try:
            return _plan_method(site, grid, name, poc, NO_HOOKS)
        except PlanningError as exc:
            return ("planning", exc.cause, exc.fix)
        except ScenarioError as exc:
            return ("scenario", exc.field, exc.problem, exc.fix)


def _each_method(site: LocalScenario, grid: Grid, methods: list[str], poc, hooks: StageHooks):
    """(name, MethodResult or PlanningError) of each method, in order. With
    several methods and CPUs they run in forked processes at once, each what
    it would run alone (its search budgets are CPU time, which another
    process's load does not cut), the hooks' stages shown as one "planning
    ..." stage counting them."""
    jobs = method_jobs(len(methods), hooks)
    if jobs == 1:
        for name in methods:
            try:
                yield name, _plan_method(site, grid, name, poc, hooks)
            except PlanningError as exc:
                yield name, exc
        return
    global _FORKED
    from concurrent.futures import ProcessPoolExecutor

    _FORKED = (site, grid, poc)
    try:
        context = multiprocessing.get_context("fork")
        with ProcessPoolExecutor(jobs, mp_context=context) as pool:
            # with fork the first submit starts every worker, before the pool's
            # own thread and before the progress bar's: no thread is copied
            futures = [pool.submit(_forked_method, name) for name in methods]
            with hooks.stage(f"planning {', '.join(methods)}", total=len(methods)) as tick:
                for f in futures:
                    f.add_done_callback(lambda _f: tick(1))
                got = [f.result() for f in futures]
    finally:
        _FORKED = None
    for name, r in zip(methods, got, strict=True):
        if isinstance(r, tuple) and r[0] == "scenario":
            raise ScenarioError(*r[1:])
        yield name, PlanningError(*r[1:]) if isinstance(r, tuple) else r


def _plan_method(
    site: LocalScenario, grid: Grid, name: str, poc, hooks: StageHooks
) -> MethodResult:
    """One method from the planner to the written missions' scores. A split
    mission's sorties fly to and from the airport as the path's transits are
    flown, on the arcs and with the room beside the zones of the build
    (build_missions, sarmission.path.SortieLeg)."""
    planner = get_planner(name)
    route: CellRoute | None = None
    score: RouteScore | None = None
    path_plan: PathPlan | None = None
    with hooks.stage("planner", name):
        started = time.perf_counter()
        if isinstance(planner, PathPlanner):
            path_plan = planner.plan_path(site, grid)
            plan_time_s = path_plan.plan_time_s or time.perf_counter() - started
        else:
            route = planner.plan(site, grid)
            if not route.plan_time_s:
                route = CellRoute(
                    route.method, route.cells, time.perf_counter() - started, route.notes
                )
            plan_time_s = route.plan_time_s
    if route is not None:
        with hooks.stage("score", name):
            score = score_route(site, grid, route)

        def build(
            s: LocalScenario, room_m: float, route=route, name=name
        ) -> tuple[FlightPath, list[Mission]]:
            with hooks.stage("path", name):
                path = build_path(s, grid, route, hooks=hooks, zone_room_m=room_m)
            with hooks.stage("mission", name):
                return path, build_missions(s, path, leg=SortieLeg(s, room_m))

        runners_up = None  # a cell route is built one way
    else:

        def build(
            s: LocalScenario, room_m: float, planned=path_plan, name=name
        ) -> tuple[PathPlan, list[Mission]]:
            if s is not site or room_m > 0:  # other arc settings or room (sarmission.trackplan)
                with hooks.stage("planner", name):
                    planned = planner.plan_path(with_zone_room(s, room_m), grid)
            with hooks.stage("mission", name):
                return planned, build_missions(s, planned.path, leg=SortieLeg(s, room_m))

        def runners_up(s: LocalScenario, room_m: float, planned: PathPlan, name=name):
            # the planner's next best plans for the arcs ``planned`` was built at
            for rank, other in enumerate(planned.runners_up, start=2):
                with hooks.stage("mission", name):
                    missions = build_missions(s, other.path, leg=SortieLeg(s, room_m))
                note = (
                    f"; the planner's choice no. {rank}: "
                    "the ones before it missed the tracking bounds"
                )
                yield replace(other, notes=other.notes + note), missions

    result = _shared_stage(site, name, build, route, score, plan_time_s, hooks, runners_up)
    return replace(result, effect=effectiveness(site, grid, result.path, poc))


def _shared_stage(
    site: LocalScenario,
    name: str,
    build,
    route: CellRoute | None,
    score: RouteScore | None,
    plan_time_s: float,
    hooks: StageHooks,
    runners_up=None,
) -> MethodResult:
    """Everything after the FlightPath, the same for both kinds of planner.
    ``build(site)`` gives the path (a path planner's PathPlan) and its
    missions; the tracking choice (sarmission.trackplan) may call it again
    with other arc settings, and fly a path planner's ``runners_up`` where its
    pick misses the tracking bounds."""
    with hooks.stage("tracking", name):  # the builds inside are timed as path / mission
        tracking, flown_site, built_path, built = choose_tracking(site, build, runners_up)
    path_plan = built_path if isinstance(built_path, PathPlan) else None
    path = built_path.path if path_plan is not None else built_path
    missions = tuple(built)
    path_time_s = flight_time_s(flown_site, path)
    with hooks.stage("coverage", name):
        # one measure for every coverage figure of the row (sarmission.flown's
        # pass raster): linear in the path, where coverage.py's exact
        # re-search unites pairwise piece overlaps
        flown = mission_flown_score(site, missions)
    return MethodResult(
        method=name,
        route=route,
        score=score,
        path=path,
        missions=missions,
        path_time_s=path_time_s,
        flown=flown,
        parameters=flight_parameters(flown_site, missions, tracking),
        plan_time_s=plan_time_s,
        path_plan=path_plan,
        tracking=tracking,
    )


def plan_scenario(
    scenario_path: str | Path, method: str = BEST, hooks: StageHooks = NO_HOOKS
) -> PlanResult:
    """Load, localise and plan a scenario file with one or more methods
    (``best``: :func:`keep_best` of :data:`BEST_OF`)."""
    site = localize(load_scenario(scenario_path))
    plan = plan_site(site, resolve_methods(method), hooks)
    return keep_best(plan) if method.strip() == BEST else plan


def keep_best(plan: PlanResult) -> PlanResult:
    """``plan`` with only its lowest flown J result, the others' flown J in
    ``compared`` (``--method best``)."""
    compared = tuple((r.method, r.flown.J, r.flies_as_written) for r in plan.results)
    return replace(plan, results=(plan.best(),), compared=compared)


def comparison_rows(plan: PlanResult) -> list[dict]:
    """One dict per method: the Table 3 figures (grid model) plus the flown
    mission's own; ``flown_J_bound`` (the same on every row) is the scenario's
    lower bound on flown J.

    The grid-model figures (``J``, ``length_m``, ``flight_time_s``,
    ``missed_rate``, ``research_rate``, ``cells``, ``revisits``, ``turns``)
    are None for a path planner, which has no cell route to score."""
    rows = []
    for r in plan.results:
        s = r.score
        rows.append(
            {
                "method": r.method,
                "kind": r.kind,
                "length_m": None if s is None else s.length_m,
                "flight_time_s": None if s is None else s.flight_time_s,
                "missed_rate": None if s is None else s.missed_rate,
                "research_rate": None if s is None else s.research_rate,
                "J": None if s is None else s.J,
                "plan_time_s": r.plan_time_s,
                "cells": None if s is None else s.n_cells,
                "revisits": None if s is None else s.n_revisits,
                "turns": None if s is None else s.n_turns,
                "path_length_m": r.path.length_m(),
                "path_flight_time_s": r.path_time_s,
                # the flown raster's, as flown_missed_rate and flown_research_rate
                "path_coverage_rate": r.flown.coverage_rate,
                "path_missed_area_m2": r.flown.missed_area_m2,
                "path_research_area_m2": r.flown.research_area_m2,
                "missions": len(r.missions),
                "mission_items": r.mission_items,
                "flown_J": r.flown.J,
                "flown_length_m": r.flown.length_m,
                "flown_flight_time_s": r.flown_time_s,
                "flown_missed_rate": r.flown.missed_rate,
                "flown_research_rate": r.flown.research_rate,
                "flown_J_bound": plan.flown_bound,
                **_tracking_row(r.tracking),
            }
        )
        e = r.effect  # search effectiveness (sarmission.effectiveness)
        if e is not None:
            rows[-1] |= {
                "pos": e.pos,
                "pod_mean": e.pod_mean,
                "time_to_pos50_s": e.time_to_pos50_s,
                "time_to_pos90_s": e.time_to_pos90_s,
            }
    return rows


def _tracking_row(t: TrackingPlan | None) -> dict:
    if t is None:
        return {}
    return {
        "track_tolerance_m": t.tolerance_m,
        "flies_as_written": t.flies_as_written,
        "predicted_xtrack_m": t.predicted_xtrack_m,
        "predicted_xtrack_p95_m": t.predicted.crosstrack_p95_m,
        "predicted_zone_clearance_m": t.clearance_m if math.isfinite(t.clearance_m) else None,
        "turn_radius_factor": t.turn_radius_factor,
        "heading_step_deg": t.heading_step_deg,
        "zone_room_m": t.zone_room_m,
        **_guidance_row(t.l1),
        "roll_limit_deg": t.l1.roll_limit_deg,
    }


def _guidance_row(guidance) -> dict:
    """The guidance parameters by the autopilot's names: ArduPlane's L1 or PX4's NPFG."""
    if isinstance(guidance, NPFGSettings):
        return {
            "npfg_period_s": guidance.period_s,
            "npfg_sw_dst_mlt": guidance.switch_distance_multiplier,
        }
    return {"navl1_period_s": guidance.period_s, "wp_radius_m": guidance.wp_radius_m}


def _hms(seconds: float) -> str:
    m, s = divmod(int(round(seconds)), 60)
    h, m = divmod(m, 60)
    return f"{h}:{m:02d}:{s:02d}"


def format_table(rows: list[dict]) -> str:
    """A plain-text table, one row per method, in the spirit of the paper's Table 3."""
    headers = [
        ("method", "method", lambda v: v),
        ("flown_J", "flown J", lambda v: f"{v:.4f}"),
        ("J", "J", lambda v: f"{v:.4f}"),
        ("length_m", "length km", lambda v: f"{v / 1000:.1f}"),
        ("flight_time_s", "time h:m:s", _hms),
        ("missed_rate", "missed %", lambda v: f"{100 * v:.2f}"),
        ("research_rate", "re-search %", lambda v: f"{100 * v:.2f}"),
        ("flown_length_m", "flown km", lambda v: f"{v / 1000:.1f}"),
        ("flown_flight_time_s", "flown time", _hms),
        ("path_coverage_rate", "flown cover %", lambda v: f"{100 * v:.2f}"),
        ("flown_missed_rate", "flown missed %", lambda v: f"{100 * v:.2f}"),
        ("flown_research_rate", "flown re-search %", lambda v: f"{100 * v:.2f}"),
        ("pos", "POS %", lambda v: f"{100 * v:.1f}"),
        ("mission_items", "items", lambda v: str(v)),
        ("plan_time_s", "plan s", lambda v: f"{v:.2f}"),
    ]
    cells = [[h[1] for h in headers]]
    for row in rows:
        # None: a figure the method does not have (grid J of a path planner)
        cells.append(["-" if row.get(key) is None else fmt(row[key]) for key, _, fmt in headers])
    widths = [max(len(c[i]) for c in cells) for i in range(len(headers))]
    lines = []
    for n, c in enumerate(cells):
        lines.append(
            "  ".join(
                v.ljust(w) if i == 0 else v.rjust(w)
                for i, (v, w) in enumerate(zip(c, widths, strict=True))
            )
        )
        if n == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)


def format_bound(plan: PlanResult) -> str:
    """The line under the table: the bound and how far the best plan is above it
    (with ``--method best``, which planners it was chosen from)."""
    best = plan.best()
    gap = best.flown.J / plan.flown_bound - 1.0 if plan.flown_bound > 0 else float("inf")
    line = (
        f"best flown J: {best.method} ({best.flown.J:.4f}); lower bound on flown J "
        f"{plan.flown_bound:.4f} (best is {100 * gap:.1f} % above it)"
    )
    lower = plan.lower_off_track()
    if lower:
        line += "; " + ", ".join(f"{r.method} {r.flown.J:.4f}" for r in lower)
        line += " lower but not flown as written (see the warnings)"
    if plan.compared:
        others = ", ".join(
            f"{m} {j:.4f}" + ("" if flies else ", not flown as written")
            for m, j, flies in plan.compared
            if m != best.method
        )
        line += f"\nmethod best: {best.method} kept" + (f" (flown J {others})" if others else "")
    return line


def _metrics_legend(r: MethodResult) -> dict[str, str]:
    s = r.score
    legend = {"J (flown)": f"{r.flown.J:.4f}"}
    if s is not None:  # a path planner has no grid model figures
        legend |= {
            "J (paper, grid)": f"{s.J:.4f}",
            "route length": f"{s.length_m / 1000:.1f} km",
        }
    legend |= {
        "flown length": f"{r.flown.length_m / 1000:.1f} km",
        "flight time": _hms(r.flown_time_s),
    }
    if len(r.missions) > 1:
        legend["sorties"] = str(len(r.missions))
    if s is not None:
        legend |= {
            "missed (grid)": f"{100 * s.missed_rate:.2f} %",
            "re-search (grid)": f"{100 * s.research_rate:.2f} %",
        }
    legend |= {
        "coverage (flown)": f"{100 * r.flown.coverage_rate:.2f} %",
        "missed (flown)": f"{100 * r.flown.missed_rate:.2f} %",
        "re-search (flown)": f"{100 * r.flown.research_rate:.2f} %",
        "mission items": str(r.mission_items),
    }
    if r.effect is not None:
        legend["POS / mean POD"] = f"{100 * r.effect.pos:.1f} % / {100 * r.effect.pod_mean:.1f} %"
    return legend


def write_plan_result(out_dir: Path, plan: PlanResult, hooks: StageHooks = NO_HOOKS) -> list[Path]:
    """Write every method's files; with several methods, one sub-folder each plus
    ``comparison.png`` and ``comparison.json`` beside them. The whole set is one
    unit: it replaces the folder's previous set at once, or, on an error, leaves
    it as it was (:mod:`sarmission.writers.outset`)."""
    import json

    from sarmission.writers import write_outputs
    from sarmission.writers.atomic import write_text_atomic
    from sarmission.writers.outset import output_set
    from sarmission.writers.png import MapPanel, comparison_png

    stem = "mission"
    written: list[Path] = []
    several = len(plan.results) > 1
    # Before any file: a figure JSON cannot hold fails here, not after the maps.
    text = json.dumps(comparison_rows(plan), indent=2, allow_nan=False) + "\n"
    swept = {}  # each method's swept water, drawn on its map and on the comparison
    with output_set(out_dir) as target:
        out = target.dir
        for r in plan.results:
            with hooks.stage("writers", r.method):
                swept[r.method] = mission_swept(plan.site, r.missions)
                written += write_outputs(
                    out / r.method if several else out,
                    stem,
                    plan.site,
                    plan.grid,
                    r.route,
                    r.path,
                    r.missions,
                    _metrics_legend(r),
                    swept=swept[r.method],
                    parameters=r.parameters,
                    pod=None if r.effect is None else r.effect.pod,
                )
        if several:
            with hooks.stage("writers", "comparison"):
                panels = [
                    MapPanel(
                        r.method,
                        r.grid_J,
                        r.path,
                        swept[r.method],
                        flown_j=r.flown.J,
                        missions=r.missions,
                    )
                    for r in plan.results
                ]
                png = comparison_png(out / "comparison.png", plan.site, panels, grid=plan.grid)
                written.append(target.final_path(png))
                json_path = write_text_atomic(out / "comparison.json", text)
                written.append(target.final_path(json_path))
    return written
