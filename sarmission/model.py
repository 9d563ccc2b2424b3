"""The paper's comprehensive index J, formula (1): the one score every planner gets.

    J = k1 * l_f + k2 * S_miss / S_A + k3 * S_d / S_A
    k1 = 2 r_s / S_A  (or Weights.k1_per_m),  k2 = 5,  k3 = 1     (formula 2)

Definitions (docs/model.md has the reasoning and the paper's check):

S_A
    Area of the search polygon. Keep-out area inside it cannot be searched
    legally: it is reported as ``excluded_area_m2`` and is neither searched nor
    missed, so S_miss = (S_A - excluded) - S_f (the paper writes S_A - S_f;
    its missed rates of ~0.4 % with two zones inside the area show that it
    does not count the zones as missed).
l_f
    Airport -> first cell centre (shortest zone-free transit), cell centre to
    cell centre (straight when the segment is clear of every keep-out, else
    the zone-free transit), last cell centre -> airport. Lengths run through
    cell centres, as the paper's "80 km per repeated grid point"; the turn
    waypoint offset below changes a turn's length by under 1 % of a leg and
    is left to the path stage. Flight time: the two airport legs at the
    transit speed, the rest at the search speed.
S_f (searched)
    The sum of ``cell_area_m2`` over the distinct cells visited, minus the
    turn misses of their first visits.
S_d (re-searched)
    * a revisit re-searches the whole cell (its ``cell_area_m2``);
    * a 90 degree turn at a first visit re-searches ``turn_areas(0.2634)[1]``
      r_s^2 and misses ``turn_areas(0.2634)[0]`` r_s^2 (scaled by the cell's
      share of a full cell), formula (5). Any other change of heading (a
      transit jump's chord against the axis, a diagonal hop) is charged the
      same: a route cannot dodge turn costs by jumping;
    * a 180 degree reversal (straight back the way it came) re-searches
      the whole turning cell; the previous cell is then a revisit;
    * a flight between 4-neighbours that a keep-out blocks (flown as the
      zone-free transit) adds formula (6) S_re_stg(d1) at the arrival cell if
      the route goes straight on there, or formula (7) S_re_turn(d2) if it
      turns; d1 = d2 = the largest distance of the zone-avoiding transit from
      the centre-to-centre segment it replaces, clipped to [0, r_s].
    The first and last cells have no turn terms (the airport legs sweep them
    on the way in and out). Each term is charged once, at the visit it belongs to,
    and depends only on (previous, current, next) cell, which is what lets the
    DP add J up step by step: :meth:`CostModel.start_cost`,
    :meth:`CostModel.step_cost` and :meth:`CostModel.finish_cost` sum to
    :func:`score_route`'s J.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from enum import Enum
from functools import lru_cache

import numpy as np
from shapely.geometry import LineString, Point

from sarmission.errors import PlanningError
from sarmission.grid import transit_graph
from sarmission.types import Cell, CellRoute, Grid, LocalScenario

TURN_OFFSET_OVER_RS = 0.2634  # the paper's optimal turn waypoint offset l / r_s, section 2.3.1
TURN_MISS_WEIGHT = 5.0  # formula (5): J_turn = 5 S_m + S_d

# --------------------------------------------------------------------------
# Turn geometry, formula (5).


def _visibility_runs(polyline: np.ndarray, pts: np.ndarray, radius: float) -> np.ndarray:
    """For each point, how many separate time intervals a disc of ``radius``
    flown along ``polyline`` covers it (0: never seen)."""
    a, b = polyline[:-1], polyline[1:]
    seg = b - a
    length = np.hypot(seg[:, 0], seg[:, 1])
    unit = seg / length[:, None]
    rel = pts[:, None, :] - a[None, :, :]
    along = (rel * unit[None]).sum(-1)
    perp2 = (rel**2).sum(-1) - along**2
    half = np.sqrt(np.clip(radius * radius - perp2, 0.0, None))
    lo = np.maximum(along - half, 0.0)
    hi = np.minimum(along + half, length[None])
    seen = (perp2 <= radius * radius) & (lo <= hi)
    # a run that reaches the end of one segment continues on the next one
    joined = (
        seen[:, :-1]
        & seen[:, 1:]
        & (hi[:, :-1] >= length[None, :-1] - 1e-12)
        & (lo[:, 1:] <= 1e-12)
    )
    return seen.sum(1) - joined.sum(1)


@lru_cache(maxsize=64)
def turn_areas(offset_over_rs: float, samples: int = 480) -> tuple[float, float]:
    """(S_m, S_d) / r_s^2 inside a cell where the route turns 90 degrees.

    Geometry (r_s = 1, cell [-1, 1]^2 centred on the origin): the route comes
    from the previous cell's centre (-2, 0), flies to the turn waypoint
    (l, -l), i.e. pushed by l along both axes toward the corner the turn would
    otherwise miss, and on to the next cell's centre (0, 2); both neighbours
    fly straight on. The sensor sees a disc of radius r_s. S_m is the cell area
    never seen; S_d the cell area seen in two separate time intervals (seen,
    lost, seen again). Midpoint sampling on ``samples``^2 points: the error is
    about 1e-4 r_s^2 at the default.
    """
    off = float(offset_over_rs)
    poly = np.array([[-4.0, 0.0], [-2.0, 0.0], [off, -off], [0.0, 2.0], [0.0, 4.0]])
    g = (np.arange(samples) + 0.5) / samples * 2.0 - 1.0
    gx, gy = np.meshgrid(g, g)
    pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
    runs = np.concatenate([_visibility_runs(poly, chunk, 1.0) for chunk in np.array_split(pts, 8)])
    cell = 4.0 / len(pts)
    return float((runs == 0).sum() * cell), float((runs >= 2).sum() * cell)


# --------------------------------------------------------------------------
# No-fly-zone cell terms, formulas (6) and (7).


def s_re_stg(d1_m: float, r_s_m: float) -> float:
    """Formula (6): re-search area (m^2) of a straight pass whose zone-avoiding
    track leaves the cell's axis by at most ``d1_m`` (clipped to [0, r_s])."""
    d1 = min(max(d1_m, 0.0), r_s_m)
    return math.sqrt(max(2.0 * r_s_m * d1 - d1 * d1, 0.0)) * (r_s_m - d1)


def s_re_turn(d2_m: float, r_s_m: float) -> float:
    """Formula (7): re-search area (m^2) of a turn whose zone-avoiding track is
    ``d2_m`` from the cell centre on its diagonal (clipped to [0, r_s]); zero
    up to (sqrt 2 - 1) r_s, as the paper writes it (the step there is the
    paper's)."""
    d2 = min(max(d2_m, 0.0), r_s_m)
    if d2 <= (math.sqrt(2.0) - 1.0) * r_s_m:
        return 0.0
    dh = r_s_m - d2
    theta = math.asin(dh / (math.sqrt(2.0) * r_s_m))
    return (math.pi / 4.0 - theta) * r_s_m**2 - (
        math.cos(theta) * r_s_m - dh / math.sqrt(2.0)
    ) * dh / math.sqrt(2.0)


# --------------------------------------------------------------------------
# The scoring context.


class Motion(str, Enum):
    STRAIGHT = "straight"
    TURN = "turn"  # 90 degrees
    REVERSAL = "reversal"  # 180 degrees, back to the previous cell
    FREE = "free"  # first or last cell: the airport legs sweep it


@dataclass(frozen=True)
class Link:
    """One cell-to-cell flight."""

    length_m: float
    adjacent: bool  # 4-neighbours
    straight: bool  # flown as the straight segment (else the zone-free transit)
    detour_m: float = 0.0  # adjacent and blocked: max distance of the transit from the segment


@dataclass(frozen=True)
class CellTerms:
    """Miss and re-search areas (m^2) charged at one visit of a cell."""

    miss_m2: float = 0.0
    research_m2: float = 0.0
    motion: Motion = Motion.FREE


def _motion(prev: Cell | None, cur: Cell, nxt: Cell | None) -> Motion:
    """How the heading changes at ``cur``, from the grid vectors of the two links
    (a transit jump's vector is its chord, the bearing it is flown at)."""
    if prev is None or nxt is None:
        return Motion.FREE
    din = (cur[0] - prev[0], cur[1] - prev[1])
    dout = (nxt[0] - cur[0], nxt[1] - cur[1])
    if din == (0, 0) or dout == (0, 0):
        return Motion.FREE
    cross = din[0] * dout[1] - din[1] * dout[0]
    if cross != 0:
        return Motion.TURN
    return Motion.STRAIGHT if din[0] * dout[0] + din[1] * dout[1] > 0 else Motion.REVERSAL


class CostModel:
    """J's constants and cached geometry for one (scenario, grid) pair.

    Use :func:`cost_model` to get the shared instance; it caches transit
    distances, so scoring many routes over one grid is cheap.
    """

    def __init__(self, site: LocalScenario, grid: Grid) -> None:
        self.site = site
        self.grid = grid
        ac = site.scenario.aircraft
        w = site.scenario.weights
        self.r_s_m = ac.sensor_radius_m
        self.area_m2 = float(site.area.area)
        if self.area_m2 <= 0.0:
            raise PlanningError(
                "the search area has no area", "give at least three distinct vertices"
            )
        self.free_area_m2 = float(grid.cell_area_m2.sum())
        self.excluded_area_m2 = max(self.area_m2 - self.free_area_m2, 0.0)
        self.k1_per_m = w.k1_per_m if w.k1_per_m is not None else 2.0 * self.r_s_m / self.area_m2
        self.k2 = w.k2
        self.k3 = w.k3
        self.search_speed_mps = ac.search_speed_mps
        self.transit_speed_mps = ac.transit_speed_mps
        miss, research = turn_areas(TURN_OFFSET_OVER_RS)
        full = grid.cell_size_m**2
        self.cell_fraction = grid.cell_area_m2 / full
        self.turn_miss_m2 = miss * self.r_s_m**2 * self.cell_fraction
        self.turn_research_m2 = research * self.r_s_m**2 * self.cell_fraction
        self.transit = transit_graph(site)
        self._links: dict[tuple[Cell, Cell], Link] = {}
        self._airport: dict[Cell, float] = {}

    # -- geometry -----------------------------------------------------------

    def link(self, a: Cell, b: Cell) -> Link:
        key = (a, b) if a <= b else (b, a)
        hit = self._links.get(key)
        if hit is not None:
            return hit
        g = self.grid
        adjacent = abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1
        pa, pb = g.center(a), g.center(b)
        if a == b:
            out = Link(0.0, False, True)
        elif adjacent and frozenset((a, b)) not in g.blocked:
            out = Link(g.cell_size_m, True, True)
        elif not adjacent and self.transit.is_clear(pa, pb):
            out = Link(math.dist(pa, pb), False, True)
        else:
            path = self.transit.shortest_path(pa, pb)
            seg = LineString([pa, pb])
            detour = max(seg.distance(Point(p)) for p in path) if adjacent else 0.0
            out = Link(float(LineString(path).length), adjacent, len(path) == 2, detour)
        self._links[key] = out
        return out

    def airport_m(self, cell: Cell) -> float:
        """Zone-free transit length between the airport and ``cell``'s centre."""
        d = self._airport.get(cell)
        if d is None:
            d = self.transit.distance_m(self.site.airport_xy, self.grid.center(cell))
            self._airport[cell] = d
        return d

    def cell_terms(self, prev: Cell | None, cur: Cell, nxt: Cell | None) -> CellTerms:
        """Miss and re-search at the *first* visit of ``cur`` between ``prev`` and ``nxt``."""
        motion = _motion(prev, cur, nxt)
        if motion is Motion.REVERSAL:
            return CellTerms(0.0, float(self.grid.cell_area_m2[cur]), motion)
        link_in = self.link(prev, cur) if prev is not None else None
        zone_in = link_in is not None and link_in.adjacent and not link_in.straight
        if zone_in:
            if motion is Motion.TURN:
                return CellTerms(0.0, s_re_turn(link_in.detour_m, self.r_s_m), motion)
            return CellTerms(0.0, s_re_stg(link_in.detour_m, self.r_s_m), motion)
        if motion is Motion.TURN:
            return CellTerms(
                float(self.turn_miss_m2[cur]), float(self.turn_research_m2[cur]), motion
            )
        return CellTerms(0.0, 0.0, motion)

    # -- incremental J ------------------------------------------------------

    def start_cost(self, first: Cell) -> float:
        """J of the route that has flown to ``first`` and nothing else."""
        a = float(self.grid.cell_area_m2[first])
        return (
            self.k1_per_m * self.airport_m(first) + self.k2 * (self.free_area_m2 - a) / self.area_m2
        )

    def _terms_cost(self, terms: CellTerms) -> float:
        return (self.k2 * terms.miss_m2 + self.k3 * terms.research_m2) / self.area_m2

    def step_cost(
        self,
        prev: Cell | None,
        cur: Cell,
        nxt: Cell,
        cur_first: bool,
        nxt_visited: bool,
    ) -> float:
        """J added by flying on from ``cur`` to ``nxt``: the link, the terms now
        settled at ``cur`` (if that was its first visit) and ``nxt``'s visit."""
        cost = self.k1_per_m * self.link(cur, nxt).length_m
        if cur_first:
            cost += self._terms_cost(self.cell_terms(prev, cur, nxt))
        a = float(self.grid.cell_area_m2[nxt])
        if nxt_visited:
            cost += self.k3 * a / self.area_m2
        else:
            cost -= self.k2 * a / self.area_m2
        return cost

    def finish_cost(self, prev: Cell | None, last: Cell, last_first: bool) -> float:
        """J added by ending the search at ``last`` and flying home."""
        cost = self.k1_per_m * self.airport_m(last)
        if last_first:
            cost += self._terms_cost(self.cell_terms(prev, last, None))
        return cost


_MODELS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def cost_model(site: LocalScenario, grid: Grid) -> CostModel:
    """The shared :class:`CostModel` of (site, grid), built once per pair of objects."""
    hit = _MODELS.get(grid)
    if hit is not None and hit.site is site:
        return hit
    model = CostModel(site, grid)
    _MODELS[grid] = model
    return model


# --------------------------------------------------------------------------
# Scoring a whole route.


@dataclass(frozen=True)
class RouteScore:
    """A route measured against the paper's index. Areas in m^2, rates as
    fractions of S_A (``area_m2``)."""

    method: str
    length_m: float
    transit_length_m: float  # the two airport legs
    search_length_m: float  # cell centre to cell centre
    flight_time_s: float
    area_m2: float  # S_A
    searched_area_m2: float  # S_f
    missed_area_m2: float  # (S_A - excluded) - S_f
    research_area_m2: float  # S_d
    excluded_area_m2: float  # inside keep-out zones: neither searched nor missed
    missed_rate: float
    research_rate: float
    J: float
    j_length: float  # k1 * l_f
    j_missed: float  # k2 * missed / S_A
    j_research: float  # k3 * S_d / S_A
    plan_time_s: float
    n_cells: int  # distinct cells visited
    n_revisits: int
    n_turns: int  # 90 degree turns (reversals not included)
    n_reversals: int = 0
    n_jumps: int = 0  # links between non-neighbours or around a zone
    n_unvisited: int = 0  # searchable cells the route never visits


def score_route(site: LocalScenario, grid: Grid, route: CellRoute) -> RouteScore:
    """Score ``route`` with the paper's J (see the module docstring)."""
    cells = tuple((int(c[0]), int(c[1])) for c in route.cells)
    if not cells:
        raise PlanningError(f"route of {route.method!r} visits no cell", "plan at least one cell")
    for c in cells:
        if not grid.is_searchable(c):
            raise PlanningError(
                f"route of {route.method!r} visits cell {c}, which is not searchable",
                "plan over grid.searchable_cells() only",
            )
    m = cost_model(site, grid)
    transit = m.airport_m(cells[0]) + m.airport_m(cells[-1])
    search = 0.0
    searched = 0.0
    miss = 0.0
    research = 0.0
    seen: set[Cell] = set()
    n_rev = n_turns = n_reversals = n_jumps = 0
    for k, cur in enumerate(cells):
        prev = cells[k - 1] if k > 0 else None
        nxt = cells[k + 1] if k + 1 < len(cells) else None
        if nxt is not None:
            link = m.link(cur, nxt)
            search += link.length_m
            n_jumps += int(not (link.adjacent and link.straight))
        motion = _motion(prev, cur, nxt)
        n_turns += int(motion is Motion.TURN)
        n_reversals += int(motion is Motion.REVERSAL)
        if cur in seen:
            n_rev += 1
            research += float(grid.cell_area_m2[cur])
            continue
        seen.add(cur)
        searched += float(grid.cell_area_m2[cur])
        terms = m.cell_terms(prev, cur, nxt)
        miss += terms.miss_m2
        research += terms.research_m2
    searched -= miss
    length = transit + search
    missed = m.free_area_m2 - searched
    j_length = m.k1_per_m * length
    j_missed = m.k2 * missed / m.area_m2
    j_research = m.k3 * research / m.area_m2
    return RouteScore(
        method=route.method,
        length_m=length,
        transit_length_m=transit,
        search_length_m=search,
        flight_time_s=transit / m.transit_speed_mps + search / m.search_speed_mps,
        area_m2=m.area_m2,
        searched_area_m2=searched,
        missed_area_m2=missed,
        research_area_m2=research,
        excluded_area_m2=m.excluded_area_m2,
        missed_rate=missed / m.area_m2,
        research_rate=research / m.area_m2,
        J=j_length + j_missed + j_research,
        j_length=j_length,
        j_missed=j_missed,
        j_research=j_research,
        plan_time_s=route.plan_time_s,
        n_cells=len(seen),
        n_revisits=n_rev,
        n_turns=n_turns,
        n_reversals=n_reversals,
        n_jumps=n_jumps,
        n_unvisited=int(grid.searchable.sum()) - len(seen),
    )


def route_cost(site: LocalScenario, grid: Grid, cells: tuple[Cell, ...]) -> float:
    """J of ``cells`` summed step by step (start, steps, finish): the DP's sum."""
    m = cost_model(site, grid)
    j = m.start_cost(cells[0])
    seen = {cells[0]}
    first = True
    for k in range(1, len(cells)):
        prev = cells[k - 2] if k >= 2 else None
        nxt = cells[k]
        j += m.step_cost(prev, cells[k - 1], nxt, first, nxt in seen)
        first = nxt not in seen
        seen.add(nxt)
    return j + m.finish_cost(cells[-2] if len(cells) > 1 else None, cells[-1], first)
