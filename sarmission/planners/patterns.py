"""The classic search patterns the paper compares against, and our best-of-lanes.

* :class:`SquarePattern` ("square", the paper's Figure 13): a square spiral that
  starts at the corner of the area nearest the airport and winds inward.
* :class:`TrapezoidalPattern` ("trapezoidal", Figure 12): parallel tracks
  (boustrophedon) along the area's longer side from the corner nearest the airport.
* :class:`BestLanes` ("lanes", our own): every lane orientation, start corner and
  lane order, each scored by :func:`sarmission.model.score_route`, best J kept;
  when lanes are closer than a turn's diameter, J counts the flown length.

All work on the bounding box of the searchable cells; a cell that is not
searchable (outside the area, inside a keep-out) is skipped, so the route jumps
over a zone and resumes beyond it (the path stage flies the zone-free transit).
Each route visits every searchable cell exactly once.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from dataclasses import dataclass

from sarmission.errors import PlanningError
from sarmission.types import Cell, CellRoute, Grid, LocalScenario

LANE_ORDERS = ("boustrophedon", "snake", "racetrack")


@dataclass(frozen=True)
class _Box:
    """Inclusive bounding box of the searchable cells, in cell indices."""

    ix0: int
    ix1: int
    iy0: int
    iy1: int

    @property
    def nx(self) -> int:
        return self.ix1 - self.ix0 + 1

    @property
    def ny(self) -> int:
        return self.iy1 - self.iy0 + 1


@dataclass(frozen=True)
class Corner:
    """A start corner of the box: ``east``/``north`` say which side it lies on."""

    east: bool
    north: bool

    def label(self) -> str:
        return ("N" if self.north else "S") + ("E" if self.east else "W")


ALL_CORNERS = tuple(Corner(e, n) for n in (False, True) for e in (False, True))


def _box(grid: Grid) -> _Box:
    cells = grid.searchable_cells()
    if not cells:
        raise PlanningError(
            "the grid has no searchable cell",
            "check that the search area lies outside the no-fly zones and is reachable",
        )
    xs = [c[0] for c in cells]
    ys = [c[1] for c in cells]
    return _Box(min(xs), max(xs), min(ys), max(ys))


def _corner_cell(box: _Box, corner: Corner) -> Cell:
    return (box.ix1 if corner.east else box.ix0, box.iy1 if corner.north else box.iy0)


def nearest_corner(site: LocalScenario, grid: Grid) -> Corner:
    """The corner of the searchable cells' box whose corner cell centre is nearest the airport."""
    box = _box(grid)
    return min(
        ALL_CORNERS, key=lambda c: math.dist(grid.center(_corner_cell(box, c)), site.airport_xy)
    )


def _to_cell(box: _Box, corner: Corner, along_x: bool, u: int, v: int) -> Cell:
    """Map (u along the first leg / lane, v across it) from ``corner`` to a cell."""
    du, dv = (u, v) if along_x else (v, u)
    ix = box.ix1 - du if corner.east else box.ix0 + du
    iy = box.iy1 - dv if corner.north else box.iy0 + dv
    return (ix, iy)


def _searchable_only(grid: Grid, cells: Iterator[Cell]) -> tuple[Cell, ...]:
    return tuple(c for c in cells if grid.is_searchable(c))


# --------------------------------------------------------------------------
# Square spiral.


def _spiral_uv(n_u: int, n_v: int) -> Iterator[tuple[int, int]]:
    """Inward rectangular spiral over n_u x n_v from (0, 0), first leg along +u."""
    top, bottom, left, right = 0, n_v - 1, 0, n_u - 1
    while top <= bottom and left <= right:
        for u in range(left, right + 1):
            yield u, top
        top += 1
        for v in range(top, bottom + 1):
            yield right, v
        right -= 1
        if top <= bottom:
            for u in range(right, left - 1, -1):
                yield u, bottom
            bottom -= 1
        if left <= right:
            for v in range(bottom, top - 1, -1):
                yield left, v
            left += 1


def spiral_route(grid: Grid, corner: Corner, along_x: bool) -> tuple[Cell, ...]:
    """Searchable cells in inward-spiral order from ``corner``, first leg along x if ``along_x``."""
    box = _box(grid)
    n_u, n_v = (box.nx, box.ny) if along_x else (box.ny, box.nx)
    return _searchable_only(
        grid, (_to_cell(box, corner, along_x, u, v) for u, v in _spiral_uv(n_u, n_v))
    )


def _corner_pattern(name, site: LocalScenario, grid: Grid, route_fn, notes: str) -> CellRoute:
    """A fixed pattern from the corner nearest the airport, first along the longer side."""
    started = time.perf_counter()
    box = _box(grid)
    corner = nearest_corner(site, grid)
    along_x = box.nx >= box.ny
    cells = route_fn(grid, corner, along_x)
    return CellRoute(
        method=name,
        cells=cells,
        plan_time_s=time.perf_counter() - started,
        notes=notes.format(corner=corner.label(), axis="x" if along_x else "y"),
    )


class SquarePattern:
    """The classic square search route (the paper's Figure 13).

    Variant: a square spiral that starts at the corner of the area nearest the
    airport, first leg along the area's longer side, and winds inward, each ring
    one lane (2 r_s) inside the last. The IAMSAR expanding square is the other
    textbook pattern, but it is made for a datum (a last known position) and
    grows a square around it: on a rectangular area it runs out of area on the
    short side first and must be clipped. The inward spiral covers a rectangle
    exactly, starts searching where the aircraft arrives rather than after a
    deadhead to the centre, and its straight legs shrink ring by ring as in the
    paper's figure. Cells that are not searchable are skipped: the spiral
    resumes at the next searchable cell of its ring, beyond the zone.
    """

    name = "square"

    def plan(self, site: LocalScenario, grid: Grid) -> CellRoute:
        return _corner_pattern(
            self.name,
            site,
            grid,
            spiral_route,
            "inward spiral from the {corner} corner, first leg along {axis}",
        )


# --------------------------------------------------------------------------
# Parallel lanes.


def _lane_order(n_lanes: int, order: str) -> list[int]:
    """Indices of lanes (0 nearest the start corner) in the order they are flown.

    ``boustrophedon``: 0, 1, 2, ...; ``snake`` (Fields2Cover's SnakeOrder): every
    other lane out and the skipped ones back, so each turn spans two lanes;
    ``racetrack``: 0, h, 1, h + 1, ... with h = ceil(n / 2), turns spanning about
    half the area (for turn radii much larger than r_s).
    """
    if order == "boustrophedon":
        return list(range(n_lanes))
    if order == "snake":
        return list(range(0, n_lanes, 2)) + list(range(n_lanes - 1 - (n_lanes % 2), 0, -2))
    if order == "racetrack":
        half = (n_lanes + 1) // 2
        out: list[int] = []
        for i in range(half):
            out.append(i)
            if i + half < n_lanes:
                out.append(i + half)
        return out
    raise ValueError(f"unknown lane order {order!r}; use one of {LANE_ORDERS}")


def lane_route(
    grid: Grid, corner: Corner, along_x: bool, order: str = "boustrophedon"
) -> tuple[Cell, ...]:
    """Searchable cells lane by lane from ``corner``; lanes run along x if ``along_x``.

    The first lane is flown away from the corner, each next non-empty lane in the
    opposite direction of the one before. Unsearchable cells are skipped, so a
    lane resumes beyond a zone.
    """
    box = _box(grid)
    n_u, n_v = (box.nx, box.ny) if along_x else (box.ny, box.nx)
    cells: list[Cell] = []
    forward = True
    for v in _lane_order(n_v, order):
        us = range(n_u) if forward else range(n_u - 1, -1, -1)
        lane = _searchable_only(grid, (_to_cell(box, corner, along_x, u, v) for u in us))
        if lane:
            cells.extend(lane)
            forward = not forward
    return tuple(cells)


class TrapezoidalPattern:
    """The classic parallel-track ("trapezoidal") route of the paper's Figure 12.

    Straight lanes along the longer side of the searchable area (x on a tie),
    spaced one cell (2 r_s) apart, starting at the corner nearest the airport and
    alternating direction lane by lane. A lane cut by a zone resumes beyond it.
    """

    name = "trapezoidal"

    def plan(self, site: LocalScenario, grid: Grid) -> CellRoute:
        return _corner_pattern(
            self.name, site, grid, lane_route, "lanes along {axis} from the {corner} corner"
        )


@dataclass(frozen=True)
class LaneSpec:
    """How a lane route is laid out: lane order, orientation and start corner."""

    order: str
    along_x: bool
    corner: Corner

    def label(self) -> str:
        return f"{self.order} lanes along {'x' if self.along_x else 'y'} from {self.corner.label()}"


def _lane_specs(grid: Grid, orders: tuple[str, ...]) -> Iterator[tuple[LaneSpec, tuple[Cell, ...]]]:
    """Every distinct lane route, first layout found for each."""
    seen: set[tuple[Cell, ...]] = set()
    for along_x in (True, False):
        for corner in ALL_CORNERS:
            for order in orders:
                cells = lane_route(grid, corner, along_x, order)
                if cells in seen:
                    continue
                seen.add(cells)
                yield LaneSpec(order, along_x, corner), cells


def lane_candidates(
    grid: Grid, orders: tuple[str, ...] = LANE_ORDERS
) -> Iterator[tuple[str, tuple[Cell, ...]]]:
    """Every (description, route) over both orientations, four corners and ``orders``."""
    for spec, cells in _lane_specs(grid, orders):
        yield spec.label(), cells


def turn_radius_m(site: LocalScenario) -> float:
    """The radius turns are flown at: r_min * turn_radius_factor (metres)."""
    return site.scenario.aircraft.min_turn_radius_m * site.scenario.mission.turn_radius_factor


@dataclass(frozen=True)
class _Candidate:
    spec: LaneSpec
    cells: tuple[Cell, ...]
    j: float  # the grid model's J
    grid_length_m: float  # the grid model's l_f
    flown_length_m: float = math.nan  # build_path's length; NaN: not built or not buildable


class BestLanes:
    """Our own: the best-J lane route over orientations, start corners and lane orders.

    Each candidate of :func:`lane_candidates` (2 orientations x 4 corners x
    ``orders``) is scored with :func:`sarmission.model.score_route`; the lowest
    J wins (first found on a tie).

    Narrow lanes: when the turn diameter 2 r (r = r_min * turn_radius_factor)
    exceeds the lane spacing 2 r_s (``grid.cell_size_m``), a turn to the next
    lane cannot be a plain U; the path stage flies a bulb (omega) turn, which the
    grid model counts as one 2 r_s step. Then a skip-lane order (``snake``,
    ``racetrack``), whose turns span two lanes or half the area, can fly much
    shorter although its grid J is higher. So in that case every candidate's path
    is built (:func:`sarmission.path.build_path`) and candidates are ranked by
    the J they would have with the flown length,
    J + k1 * (flown length - grid-model length), k1 the cost model's; a
    candidate whose path cannot be built (PlanningError) is skipped, and if none
    can be, the grid J decides. ``CellRoute.notes`` then names the chosen
    layout, its flown length and how much shorter it flies than the
    boustrophedon (plain U-order) route of the same orientation and corner.
    When 2 r <= 2 r_s the grid J alone decides, as in the paper's examples.
    """

    name = "lanes"

    def __init__(self, orders: tuple[str, ...] = LANE_ORDERS) -> None:
        self.orders = orders

    def plan(self, site: LocalScenario, grid: Grid) -> CellRoute:
        from sarmission.model import score_route

        started = time.perf_counter()
        candidates = []
        for spec, cells in _lane_specs(grid, self.orders):
            score = score_route(site, grid, CellRoute(self.name, cells))
            candidates.append(_Candidate(spec, cells, score.J, score.length_m))
        assert candidates  # _box raised if the grid was empty
        best = min(candidates, key=lambda c: c.j)
        notes = f"{best.spec.label()}; best of {len(candidates)} lane routes, J={best.j:.4f}"
        r_turn = turn_radius_m(site)
        if 2.0 * r_turn > grid.cell_size_m:
            best, notes = self._by_flown_length(site, grid, candidates, best, r_turn)
        return CellRoute(
            method=self.name,
            cells=best.cells,
            plan_time_s=time.perf_counter() - started,
            notes=notes,
        )

    def _by_flown_length(
        self,
        site: LocalScenario,
        grid: Grid,
        candidates: list[_Candidate],
        by_grid: _Candidate,
        r_turn: float,
    ) -> tuple[_Candidate, str]:
        """The candidate of least J with the flown length, and its notes."""
        from sarmission.model import cost_model
        from sarmission.path import build_path

        why = (
            f"turn diameter {2 * r_turn:.0f} m > lane spacing {grid.cell_size_m:.0f} m, "
            "ranked by J with the flown length"
        )
        built = []
        for c in candidates:
            try:
                path = build_path(site, grid, CellRoute(self.name, c.cells))
            except PlanningError:
                continue
            built.append(_Candidate(c.spec, c.cells, c.j, c.grid_length_m, path.length_m()))
        if not built:
            return by_grid, (
                f"{by_grid.spec.label()}; best of {len(candidates)} lane routes, "
                f"J={by_grid.j:.4f}; {why}, but no candidate's path could be built"
            )
        k1 = cost_model(site, grid).k1_per_m

        def j_flown(c: _Candidate) -> float:
            return c.j + k1 * (c.flown_length_m - c.grid_length_m)

        best = min(built, key=j_flown)
        skipped = len(candidates) - len(built)
        notes = (
            f"{best.spec.label()}; best of {len(built)} lane routes"
            f"{f' ({skipped} not flyable)' if skipped else ''} ({why}), "
            f"J={best.j:.4f}, J_flown={j_flown(best):.4f}, flown {best.flown_length_m / 1000:.1f} km"
        )
        plain_cells = lane_route(grid, best.spec.corner, best.spec.along_x, "boustrophedon")
        if plain_cells == best.cells:
            return best, notes + "; the plain boustrophedon order is the best here"
        plain_m = next((c.flown_length_m for c in built if c.cells == plain_cells), None)
        if plain_m is None:  # not among the orders, or not buildable
            try:
                plain_m = build_path(site, grid, CellRoute(self.name, plain_cells)).length_m()
            except PlanningError:
                return best, notes + "; the boustrophedon route of this layout cannot be flown"
        saved_m = plain_m - best.flown_length_m
        notes += (
            f", {abs(saved_m) / 1000:.1f} km {'shorter' if saved_m >= 0 else 'longer'} than "
            f"boustrophedon lanes of the same layout ({plain_m / 1000:.1f} km)"
        )
        return best, notes
