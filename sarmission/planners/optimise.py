"""Our own optimiser: local search on the visiting order, judged by flown J.

:class:`LocalSearch` ("optimised") starts from the best route of the other
planners (square, trapezoidal, lanes, and the paper's DP when it is importable
and the grid small) and improves the order of the cells with segment reversal
(2-opt), or-opt (moving a run of one to three cells, either way round) and
dropping a repeated visit. Every move is priced exactly by the model's J,
:func:`sarmission.model.score_route` (for a route that repeats no cell, by
the exact change of J under the move, from the model's own cost terms);
only improvements are accepted. Candidates are tried in order of their change
in straight-line length (a cheap guide, not the objective), so the moves most
likely to pay are priced first. When no move improves, the search restarts
from a seeded random kick of the best route, until a patience, evaluation or
time limit ends it; runs are reproducible unless the clock is what ends them.

That grid-J search is the inner engine. What the planner returns is judged
by the J of the path the route is flown as (:mod:`sarmission.flown`): the
route is built into its :class:`~sarmission.types.FlightPath` (Dubins turns,
bulbs, transits) and scored on a coarse lattice (``SURROGATE_POINTS``
points; the bench and the tests show it within 1 % of the full flown J).
The grid-J result and the other start routes are candidates, kept only when
their flown J is lower than the start's (every start route is judged, so the
result is never worse in flight than any of them, up to the surrogate's
error); then lanes (maximal straight runs of
cells) are reordered, flipped and moved as blocks, each move accepted only
when the flown J of the rebuilt path goes down. So the grid model's blind
spots (a skip-lane order it undoes, a bulb it does not see) cannot make the
result worse in flight than the route it started from: the final choice is
checked against the start with the full flown score.

:func:`lower_bound_J` bounds J from below for every cell route over the grid,
so a caller can print the optimality gap.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence

import numpy as np

from sarmission.errors import PlanningError
from sarmission.types import Cell, CellRoute, Grid, LocalScenario

Objective = Callable[[LocalScenario, Grid, tuple[Cell, ...]], float]

DEFAULT_STARTS = ("square", "trapezoidal", "lanes", "paper-dp", "classic-dp")
SURROGATE_POINTS = 40_000  # lattice points of the flown-J surrogate
LANE_MOVES = 300  # lane-block moves priced by flown J per descent step, at most
_DP_METHODS = ("paper-dp", "classic-dp")


def model_J(site: LocalScenario, grid: Grid, cells: tuple[Cell, ...]) -> float:
    """The paper's index J of a cell order, from the one scoring module."""
    from sarmission.model import score_route

    return float(score_route(site, grid, CellRoute("optimised", cells)).J)


# --------------------------------------------------------------------------
# Moves. A route is a list of cells; E = [airport] + centres + [airport], so
# edge k joins E[k] and E[k + 1] (k = 0 .. n) and position p of the route is E[p + 1].


_REV, _OR, _DROP = 0, 1, 2
FULL_MAX_CELLS = 300  # longer routes are searched window by window
WINDOW_CELLS = 120  # route positions per window (moves stay inside one)
WINDOW_CANDIDATES = 2000  # moves priced per window descent step at most


def _candidates(route: list[Cell], xy: np.ndarray, airport: np.ndarray, limit: int) -> np.ndarray:
    """Up to ``limit`` moves, as rows (kind, i, j, k, flip), by change in straight-line length.

    ``airport`` is the point both ends of the route fly to, or a [2, 2] array of
    the point before the first cell and the point after the last (a window of
    a longer route). Memory grows as len(route)^2: call it on at most a few
    hundred cells.
    """
    n = len(route)
    ends = np.asarray(airport, dtype=float).reshape(-1, 2)
    pts = np.vstack([ends[0], xy, ends[-1]])
    dist = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
    edge = dist[np.arange(n + 1), np.arange(1, n + 2)]
    deltas: list[np.ndarray] = []
    rows: list[np.ndarray] = []

    def add(delta: np.ndarray, kind: int, i, j=0, k=0, flip=0) -> None:
        delta = np.ravel(delta)
        cols = [np.broadcast_to(np.ravel(c), delta.shape) for c in (kind, i, j, k, flip)]
        deltas.append(delta)
        rows.append(np.stack(cols, axis=1))

    # segment reversal of route[i..j]: edges i and j + 1 replaced
    i, j = np.triu_indices(n, k=1)
    if len(i):
        add(dist[i, j + 1] + dist[i + 1, j + 2] - edge[i] - edge[j + 1], _REV, i, j)

    # or-opt: route[i .. i+L-1] (E[a..b]) re-inserted on edge k, either way round
    for length in (1, 2, 3):
        if length >= n:
            break
        a = np.arange(1, n - length + 2)
        b = a + length - 1
        gain = dist[a - 1, a] + dist[b, b + 1] - dist[a - 1, b + 1]
        aa, kk = np.meshgrid(a, np.arange(n + 1), indexing="ij")
        bb = aa + length - 1
        ok = (kk < aa - 1) | (kk > bb)
        aa, bb, kk = aa[ok], bb[ok], kk[ok]
        base = dist[kk, kk + 1] + gain[aa - 1]
        add(dist[kk, aa] + dist[bb, kk + 1] - base, _OR, aa - 1, length, kk, 0)
        if length > 1:
            add(dist[kk, bb] + dist[aa, kk + 1] - base, _OR, aa - 1, length, kk, 1)

    # drop a repeated visit
    counts: dict[Cell, int] = {}
    for c in route:
        counts[c] = counts.get(c, 0) + 1
    reps = np.array([p for p, c in enumerate(route) if counts[c] > 1], dtype=int)
    if len(reps):
        q = reps + 1
        add(dist[q - 1, q + 1] - dist[q - 1, q] - dist[q, q + 1], _DROP, reps)

    if not rows:
        return np.zeros((0, 5), dtype=int)
    delta = np.concatenate(deltas)
    moves = np.concatenate(rows).astype(int)
    if len(delta) > limit:
        keep = np.argpartition(delta, limit - 1)[:limit]
        delta, moves = delta[keep], moves[keep]
    return moves[np.argsort(delta, kind="stable")]


def _apply(route: list[Cell], move: Sequence[int]) -> list[Cell]:
    kind, i, j, k, flip = (int(v) for v in move)
    if kind == _REV:
        return route[:i] + route[i : j + 1][::-1] + route[j + 1 :]
    if kind == _OR:
        seg = route[i : i + j]
        if flip:
            seg = seg[::-1]
        rest = route[:i] + route[i + j :]
        pos = k if k <= i else k - j  # edge k lies before or after the segment
        return rest[:pos] + seg + rest[pos:]
    return route[:i] + route[i + 1 :]


def _with_every_cell(grid: Grid, cells: Sequence[Cell]) -> list[Cell]:
    """``cells`` without unsearchable ones, each missing searchable cell inserted cheapest."""
    route = [c for c in cells if grid.is_searchable(c)]
    present = set(route)
    for cell in grid.searchable_cells():
        if cell in present:
            continue
        cx, cy = grid.center(cell)
        if not route:
            route.append(cell)
        else:
            xy = np.array([grid.center(c) for c in route])
            d = np.hypot(xy[:, 0] - cx, xy[:, 1] - cy)
            # insert right after the nearest cell
            p = int(np.argmin(d))
            route.insert(p + 1, cell)
        present.add(cell)
    return route


class _Delta:
    """Exact change of the model's J under a move, for routes that repeat no cell.

    Without repeats, J is a constant (the area terms) plus k1 times every edge
    (airport legs included) plus each cell's miss and re-search terms, which
    depend only on the cell's predecessor and successor (see
    :mod:`sarmission.model`). A move changes a few edges and the neighbours of
    a few cells; a reversal also swaps predecessor and successor of every cell
    inside the segment, summed here with prefix sums. So a move is priced in
    constant time from :class:`sarmission.model.CostModel`'s cached geometry.
    """

    def __init__(self, site: LocalScenario, grid: Grid) -> None:
        from sarmission.model import cost_model

        self.m = cost_model(site, grid)
        self._cell: dict[tuple, float] = {}
        self._edge: dict[tuple, float] = {}

    def cell(self, prev: Cell | None, cur: Cell, nxt: Cell | None) -> float:
        key = (prev, cur, nxt)
        hit = self._cell.get(key)
        if hit is None:
            m = self.m
            t = m.cell_terms(prev, cur, nxt)
            hit = (m.k2 * t.miss_m2 + m.k3 * t.research_m2) / m.area_m2
            self._cell[key] = hit
        return hit

    def edge(self, a: Cell | None, b: Cell | None) -> float:
        key = (a, b)
        hit = self._edge.get(key)
        if hit is None:
            m = self.m
            if a is None or b is None:
                hit = m.k1_per_m * m.airport_m(b if a is None else a)
            else:
                hit = m.k1_per_m * m.link(a, b).length_m
            self._edge[key] = hit
        return hit

    def prepare(self, route: list[Cell], lo: int = 0, hi: int | None = None) -> None:
        """Cache per-position terms of ``route`` (call before :meth:`delta`).

        Moves priced afterwards must lie within positions ``lo`` .. ``hi`` - 1
        (default: the whole route); the cache costs O(hi - lo).
        """
        self.route = route
        self.n = len(route)
        ext = [None, *route, None]
        self.ext = ext
        hi = self.n if hi is None else min(hi, self.n)
        swap = [0.0]
        for p in range(lo + 1, hi + 1):
            prev, cur, nxt = ext[p - 1], ext[p], ext[p + 1]
            swap.append(swap[-1] + self.cell(nxt, cur, prev) - self.cell(prev, cur, nxt))
        self.swap_lo = lo
        self.swap = swap  # swap[p - lo] - swap[q - lo] = reversal gain of route[q..p-1]

    def span(self, route: list[Cell], lo: int, hi: int) -> float:
        """J of the edges between padded positions lo .. hi and of the cells at
        lo .. hi, padded meaning ``[None, *route, None]`` (None: the airport).
        A change confined to route positions lo .. hi - 2 changes J by exactly
        the change of this sum (for routes that repeat no cell)."""
        n = len(route)

        def at(p: int) -> Cell | None:
            return route[p - 1] if 1 <= p <= n else None

        total = 0.0
        for p in range(max(lo, 0), min(hi, n + 1) + 1):
            c = at(p)
            if p < hi:
                total += self.edge(c, at(p + 1))
            if c is not None:
                total += self.cell(at(p - 1), c, at(p + 1))
        return total

    def _cells_delta(self, new_nb: dict) -> float:
        ext = self.ext
        total = 0.0
        for x, (p, (prev, nxt)) in new_nb.items():
            total += self.cell(prev, x, nxt) - self.cell(ext[p], x, ext[p + 2])
        return total

    def delta(self, move: Sequence[int]) -> float:
        kind, i, j, k, flip = (int(v) for v in move)
        ext, e = self.ext, self.edge
        if kind == _REV:
            a, ci, cj, b = ext[i], ext[i + 1], ext[j + 1], ext[j + 2]
            d = e(a, cj) + e(ci, b) - e(a, ci) - e(cj, b)
            nb: dict = {ci: (i, (ext[i + 2] if j > i + 1 else cj, b))}
            nb[cj] = (j, (a, ext[j] if j > i + 1 else ci))
            if a is not None:
                nb[a] = (i - 1, (ext[i - 1], cj))
            if b is not None:
                nb[b] = (j + 1, (ci, ext[j + 3]))
            # cells strictly inside the segment keep their neighbours, swapped
            lo = self.swap_lo
            inside = self.swap[j - lo] - self.swap[i + 1 - lo] if j > i + 1 else 0.0
            return d + inside + self._cells_delta(nb)
        # or-opt: route[i .. i+L-1] moved onto edge k (between ext[k] and ext[k+1])
        length = j
        seg = self.route[i : i + length]
        a, b = ext[i], ext[i + length + 1]
        u, w = ext[k], ext[k + 1]
        t = seg[::-1] if flip else seg
        d = e(a, b) + e(u, t[0]) + e(t[-1], w) - e(a, seg[0]) - e(seg[-1], b) - e(u, w)
        pos = {x: i + q for q, x in enumerate(seg)}
        prev_of: dict = {}
        next_of: dict = {}
        if a is not None:
            next_of[a] = b
        if b is not None:
            prev_of[b] = a
        if u is not None:
            next_of[u] = t[0]
        if w is not None:
            prev_of[w] = t[-1]
        for q, x in enumerate(t):
            prev_of[x] = u if q == 0 else t[q - 1]
            next_of[x] = w if q == len(t) - 1 else t[q + 1]
        for x, p in ((a, i - 1), (b, i + length), (u, k - 1), (w, k)):
            if x is not None:
                pos[x] = p
        nb = {}
        for x, p in pos.items():
            nb[x] = (p, (prev_of.get(x, ext[p]), next_of.get(x, ext[p + 2])))
        return d + self._cells_delta(nb)


# --------------------------------------------------------------------------


class LocalSearch:
    """Local search on the cell order that minimises J exactly.

    ``time_budget_s`` (CPU seconds, for the search after the start routes are planned) and
    ``max_evaluations`` (moves priced) both end it; with the default seed and a
    binding evaluation cap two runs give the same route. ``starts`` names the
    planners whose routes seed it; the DP ones are used only when importable
    and the grid has at most ``dp_max_cells`` searchable cells. A start route
    that repeats cells is also tried without its repeats. Each descent step
    prices at most ``max_candidates`` moves (the best by straight-line
    length); when none improves, the best route is kicked (double bridge) and
    the descent resumes, until ``patience`` kicks in a row found nothing better. With the model's J, a route that repeats no cell is
    priced move by move in constant time (:class:`_Delta`); otherwise each
    trial is scored whole. ``objective`` replaces the model's J (for studies
    and tests); the default is :func:`model_J`.
    """

    name = "optimised"

    def __init__(
        self,
        time_budget_s: float = 1.5,
        max_evaluations: int = 2_000_000,
        seed: int = 0,
        starts: Sequence[str] = DEFAULT_STARTS,
        dp_max_cells: int = 900,
        max_candidates: int = 20_000,
        patience: int = 50,
        objective: Objective | None = None,
        flown: bool = True,
        flown_budget_s: float = 2.5,
    ) -> None:
        if time_budget_s <= 0 or max_evaluations < 1 or max_candidates < 1:
            raise ValueError("time_budget_s must be > 0, max_evaluations and max_candidates >= 1")
        self.time_budget_s = time_budget_s
        self.max_evaluations = max_evaluations
        self.seed = seed
        self.starts = tuple(starts)
        self.dp_max_cells = dp_max_cells
        self.max_candidates = max_candidates
        self.patience = patience
        self.objective = objective or model_J
        # flown J judges the result unless another objective is being studied
        self.flown = flown and objective is None
        self.flown_budget_s = flown_budget_s

    def start_routes(self, site: LocalScenario, grid: Grid) -> list[CellRoute]:
        """The other planners' routes this search may start from."""
        from sarmission.planners import get_planner

        n_cells = int(np.count_nonzero(grid.searchable))
        out = []
        for name in self.starts:
            if name in _DP_METHODS and n_cells > self.dp_max_cells:
                continue
            try:
                planner = get_planner(name)
            except ImportError:
                continue  # the DP module is optional
            out.append(planner.plan(site, grid))
        return out

    def plan(self, site: LocalScenario, grid: Grid) -> CellRoute:
        started = time.perf_counter()
        if not grid.searchable.any():
            raise PlanningError(
                "the grid has no searchable cell",
                "check that the search area lies outside the no-fly zones and is reachable",
            )
        seeds = self.start_routes(site, grid)
        if not seeds:
            raise PlanningError(
                "the optimiser has no start route", "name at least one importable planner"
            )
        scored = []
        for r in seeds:
            cells = _with_every_cell(grid, r.cells)
            scored.append((self._score(site, grid, cells), r.method, cells))
            once = list(dict.fromkeys(cells))
            if len(once) < len(cells):
                scored.append((self._score(site, grid, once), f"{r.method} without repeats", once))
        j0, start_method, start = min(scored, key=lambda s: s[0])
        route, j_route, evaluations = self.improve(site, grid, start, j0)
        notes = (
            f"start {start_method} J={j0:.4f}; reached J={j_route:.4f} ({evaluations} moves priced)"
        )
        if self.objective is model_J:
            bound = lower_bound_J(site, grid)
            notes += (
                f"; lower bound J={bound:.4f} (gap <= {100 * (j_route - bound) / j_route:.1f} %)"
            )
        if self.flown:
            others = [cells for _, _, cells in sorted(scored, key=lambda s: s[0])]
            route, flown_notes = FlownSearch(site, grid, self.flown_budget_s).improve(
                start, [route, *others]
            )
            notes += "; " + flown_notes
        return CellRoute(
            method=self.name,
            cells=tuple(route),
            plan_time_s=time.perf_counter() - started,
            notes=notes,
        )

    def _score(self, site: LocalScenario, grid: Grid, cells: list[Cell]) -> float:
        return self.objective(site, grid, tuple(cells))

    def improve(
        self, site: LocalScenario, grid: Grid, route: list[Cell], j_route: float
    ) -> tuple[list[Cell], float, int]:
        """Descent with seeded kicks from ``route`` (of J ``j_route``).

        Returns the best route, its J (scored whole) and the moves priced.
        Routes of more than ``FULL_MAX_CELLS`` positions go to
        :meth:`improve_windowed`.
        """
        if len(route) > FULL_MAX_CELLS:
            return self.improve_windowed(site, grid, route, j_route)
        cpu_started = time.process_time()  # CPU time: other processes do not eat the budget
        rng = np.random.default_rng(self.seed)
        airport = np.asarray(site.airport_xy, dtype=float)
        fast = _Delta(site, grid) if self.objective is model_J else None
        evaluations = 0
        best, j_best = route, j_route
        current, j_current = route, j_route
        stale_kicks = 0

        def out_of_budget() -> bool:
            return (
                stale_kicks > self.patience
                or evaluations >= self.max_evaluations
                or time.process_time() - cpu_started >= self.time_budget_s
            )

        while not out_of_budget():
            xy = np.array([grid.center(c) for c in current], dtype=float)
            use_fast = fast is not None and len(set(current)) == len(current)
            if use_fast:
                fast.prepare(current)
            improved = False
            for move in _candidates(current, xy, airport, self.max_candidates):
                if evaluations >= self.max_evaluations or (
                    evaluations % 256 == 0 and out_of_budget()
                ):
                    break
                evaluations += 1
                if use_fast:
                    gain = fast.delta(move)
                    if gain < -1e-12:
                        current = _apply(current, move)
                        j_current += gain
                        improved = True
                        break
                else:
                    trial = _apply(current, move)
                    j_trial = self._score(site, grid, trial)
                    if j_trial < j_current - 1e-12:
                        current, j_current = trial, j_trial
                        improved = True
                        break
            if improved and use_fast:
                j_current = self._score(site, grid, current)  # no drift from summed gains
            if j_current < j_best - 1e-12:
                best, j_best = current, j_current
                stale_kicks = 0
            if not improved and not out_of_budget():
                stale_kicks += 1
                current = _kick(best, rng)
                evaluations += 1
                j_current = self._score(site, grid, current)
        return best, j_best, evaluations

    def improve_windowed(
        self, site: LocalScenario, grid: Grid, route: list[Cell], j_route: float
    ) -> tuple[list[Cell], float, int]:
        """:meth:`improve` for long routes, in O(len(route)) memory.

        Moves are drawn from a window of ``WINDOW_CELLS`` consecutive positions
        (the cells just outside it stay fixed), so generating them costs
        O(WINDOW_CELLS^2) instead of O(n^2) and pricing one stays O(1). Windows
        overlap by half and are swept from the start of the route to its end
        until a sweep improves nothing; then a window of the best route gets a
        double bridge kick and is descended again, kept only if J went down.
        """
        cpu_started = time.process_time()  # CPU time: other processes do not eat the budget
        rng = np.random.default_rng(self.seed)
        airport = np.asarray(site.airport_xy, dtype=float)
        fast = _Delta(site, grid) if self.objective is model_J else None
        if len(set(route)) < len(route):
            fast = None  # repeats: every trial is scored whole (no drop across windows)
        n, width = len(route), WINDOW_CELLS
        stride = width // 2
        starts = list(range(0, n - width + 1, stride))
        if starts[-1] != n - width:
            starts.append(n - width)
        evaluations = 0
        stale_kicks = 0

        def out_of_budget() -> bool:
            return (
                stale_kicks > self.patience * len(starts)
                or evaluations >= self.max_evaluations
                or time.process_time() - cpu_started >= self.time_budget_s
            )

        def descend(current: list[Cell], j_current: float, lo: int):
            """First-improvement descent inside positions lo .. lo + width - 1."""
            nonlocal evaluations
            improved = False
            while not out_of_budget():
                sub = current[lo : lo + width]
                xy = np.array([grid.center(c) for c in sub], dtype=float)
                before = grid.center(current[lo - 1]) if lo > 0 else airport
                after = grid.center(current[lo + width]) if lo + width < n else airport
                ends = np.array([before, after], dtype=float)
                limit = min(self.max_candidates, WINDOW_CANDIDATES)
                moves = _candidates(sub, xy, ends, limit)
                moves[:, 1] += lo
                moves[:, 3] += np.where(moves[:, 0] == _OR, lo, 0)
                moves[:, 2] += np.where(moves[:, 0] == _REV, lo, 0)
                if fast is not None:
                    fast.prepare(current, lo, lo + width)
                step = False
                for move in moves:
                    if evaluations >= self.max_evaluations or (
                        evaluations % 256 == 0 and out_of_budget()
                    ):
                        break
                    evaluations += 1
                    if fast is not None:
                        gain = fast.delta(move)
                        if gain < -1e-12:
                            current, j_current, step = _apply(current, move), j_current + gain, True
                            break
                    else:
                        trial = _apply(current, move)
                        j_trial = self._score(site, grid, trial)
                        if j_trial < j_current - 1e-12:
                            current, j_current, step = trial, j_trial, True
                            break
                if not step:
                    break
                improved = True
            return current, j_current, improved

        current, j_current = list(route), j_route
        while not out_of_budget():
            any_gain = False
            for lo in starts:
                if out_of_budget():
                    break
                current, j_current, gain = descend(current, j_current, lo)
                any_gain |= gain
            if not any_gain:
                break
        best, j_best = current, j_current
        while not out_of_budget():
            at = int(rng.integers(len(starts)))
            lo = starts[at]
            a, b, c = sorted(int(x) for x in rng.choice(np.arange(1, width), 3, replace=False))
            a, b, c = lo + a, lo + b, lo + c
            current = best[:a] + best[b:c] + best[a:b] + best[c:]
            evaluations += 1
            if fast is not None:
                j_current = j_best + fast.span(current, a, c + 1) - fast.span(best, a, c + 1)
            else:
                j_current = self._score(site, grid, current)
            for near in starts[max(at - 1, 0) : at + 2]:
                current, j_current, _ = descend(current, j_current, near)
            if j_current < j_best - 1e-12:
                best, j_best = current, j_current
                stale_kicks = 0
            else:
                stale_kicks += 1
        j_best = self._score(site, grid, best)  # no drift from summed gains
        if j_best > j_route:  # only rounding could do this: never return worse than the start
            return list(route), j_route, evaluations
        return best, j_best, evaluations


# --------------------------------------------------------------------------
# Judged by flown J.


class FlownSearch:
    """Choose and improve a cell route by the flown J of its built path.

    ``judge(cells)`` builds the path (:func:`sarmission.path.build_path`) and
    scores it on a lattice of about ``SURROGATE_POINTS`` points
    (:func:`sarmission.flown.score_lines`); results are cached per route and a
    route the path stage refuses scores infinity.
    """

    def __init__(self, site: LocalScenario, grid: Grid, budget_s: float) -> None:
        from sarmission.coverage import searchable_region
        from sarmission.flown import lattice_spacing_m

        self.site, self.grid, self.budget_s = site, grid, budget_s
        area = float(searchable_region(site).area)
        r_s = site.scenario.aircraft.sensor_radius_m
        self.spacing_m = max(
            lattice_spacing_m(area, r_s), min(math.sqrt(area / SURROGATE_POINTS), r_s / 3.0)
        )
        self._cache: dict[tuple[Cell, ...], float] = {}
        self._paths: dict[tuple[Cell, ...], object] = {}  # built paths, reused by full()
        self.paths = 0

    def path(self, cells: Sequence[Cell]):
        """The route's built path (cached); PlanningError if the path stage refuses it."""
        from sarmission.path import build_path

        key = tuple(cells)
        hit = self._paths.get(key)
        if hit is None:
            self.paths += 1
            hit = build_path(self.site, self.grid, CellRoute("optimised", key))
            self._paths[key] = hit
        return hit

    def judge(self, cells: Sequence[Cell]) -> float:
        from sarmission.flown import score_lines, search_runs

        key = tuple(cells)
        hit = self._cache.get(key)
        if hit is None:
            try:
                path = self.path(key)
            except PlanningError:
                hit = math.inf
            else:
                runs = search_runs(path)
                hit = score_lines(self.site, runs, path.length_m(), self.spacing_m).J
            self._cache[key] = hit
        return hit

    def full(self, cells: Sequence[Cell]) -> float:
        """The flown J the pipeline reports (default lattice), on the path."""
        from sarmission.flown import flown_score

        try:
            return flown_score(self.site, self.path(cells)).J
        except PlanningError:
            return math.inf

    def improve(
        self, start: list[Cell], candidates: Sequence[list[Cell]]
    ) -> tuple[list[Cell], str]:
        """The best route by flown J among ``start``, every one of
        ``candidates`` and, as time allows, lane-block moves from the best;
        never one whose full flown J exceeds ``start``'s."""
        cpu_started = time.process_time()  # CPU time: other processes do not eat the budget

        def late() -> bool:
            return time.process_time() - cpu_started >= self.budget_s

        j_start = self.judge(start)
        best, j_best = list(start), j_start
        for cells in candidates:  # every one: a few routes, already planned
            j = self.judge(cells)
            if j < j_best - 1e-12:
                best, j_best = list(cells), j
        moves = 0
        while not late():
            step = False
            for trial in lane_moves(self.grid, self.site.airport_xy, best, LANE_MOVES):
                if late():
                    break
                moves += 1
                j = self.judge(trial)
                if j < j_best - 1e-12:
                    best, j_best, step = trial, j, True
                    break
            if not step:
                break
        kept = "improved"
        if best != list(start) and self.full(best) > self.full(start):
            best, j_best, kept = list(start), j_start, "start kept (full score)"
        notes = (
            f"flown J {j_start:.4f} -> {j_best:.4f} ({kept}; {self.paths} paths flown, "
            f"{moves} lane moves, lattice {self.spacing_m:.0f} m)"
        )
        return best, notes


def lanes_of(grid: Grid, cells: Sequence[Cell]) -> list[tuple[int, int]]:
    """Maximal runs of a route flown straight between 4-neighbours, as
    (first, last) positions, inclusive; a lone cell is a run of one."""
    out: list[tuple[int, int]] = []
    first, heading = 0, None
    for p in range(1, len(cells)):
        step = (cells[p][0] - cells[p - 1][0], cells[p][1] - cells[p - 1][1])
        if abs(step[0]) + abs(step[1]) == 1 and heading in (None, step):
            heading = step
            continue
        out.append((first, p - 1))
        first, heading = p, None
    if cells:
        out.append((first, len(cells) - 1))
    return out


def lane_moves(
    grid: Grid, airport_xy: Sequence[float], cells: Sequence[Cell], limit: int
) -> list[list[Cell]]:
    """Routes one lane-block move away from ``cells``: a run of lanes reversed
    (their order and each one's direction), or one lane moved to another gap,
    either way round; the ``limit`` best by the change in straight length
    between lane ends (a guide: flown J judges them)."""
    lanes = lanes_of(grid, cells)
    m = len(lanes)
    if m < 2:
        return []
    blocks = [list(cells[a : b + 1]) for a, b in lanes]
    air = np.asarray(airport_xy, dtype=float)
    first = np.array([grid.center(b[0]) for b in blocks], dtype=float)
    last = np.array([grid.center(b[-1]) for b in blocks], dtype=float)
    # ends[k]: where the flight is before lane k (k = 0: the airport); heads[k]: after lane k - 1
    tail = np.vstack([air, last])  # tail[k] = end of lane k - 1
    head = np.vstack([first, air])  # head[k] = start of lane k
    guided: list[tuple[float, int, int, int, int]] = []
    for i in range(m):
        for j in range(i + 1, m):
            d = (
                np.linalg.norm(tail[i] - last[j])
                + np.linalg.norm(first[i] - head[j + 1])
                - np.linalg.norm(tail[i] - first[i])
                - np.linalg.norm(last[j] - head[j + 1])
            )
            guided.append((float(d), 0, i, j, 0))
    for i in range(m):
        gain = (
            np.linalg.norm(tail[i] - head[i + 1])
            - np.linalg.norm(tail[i] - first[i])
            - np.linalg.norm(last[i] - head[i + 1])
        )
        for k in range(m + 1):
            if k in (i, i + 1):
                continue
            for flip in (0, 1):
                a, b = (last[i], first[i]) if flip else (first[i], last[i])
                d = (
                    gain
                    + np.linalg.norm(tail[k] - a)
                    + np.linalg.norm(b - head[k])
                    - np.linalg.norm(tail[k] - head[k])
                )
                guided.append((float(d), 1, i, k, flip))
    guided.sort()
    out = []
    for _, kind, i, j, flip in guided[:limit]:
        if kind == 0:
            new = blocks[:i] + [b[::-1] for b in blocks[i : j + 1][::-1]] + blocks[j + 1 :]
        else:
            lane = blocks[i][::-1] if flip else blocks[i]
            rest = blocks[:i] + blocks[i + 1 :]
            pos = j if j < i else j - 1
            new = rest[:pos] + [lane] + rest[pos:]
        out.append([c for b in new for c in b])
    return out


def _kick(route: list[Cell], rng: np.random.Generator) -> list[Cell]:
    """Double bridge (for four or more cells) or a random reversal."""
    n = len(route)
    if n < 4:
        return route[::-1]
    a, b, c = sorted(int(x) for x in rng.choice(np.arange(1, n), size=3, replace=False))
    return route[:a] + route[b:c] + route[a:b] + route[c:]


# --------------------------------------------------------------------------


def lower_bound_J(site: LocalScenario, grid: Grid) -> float:
    """A lower bound on the model's J of any cell route over ``grid``.

    Every term of J is bounded on its own (see :mod:`sarmission.model`):

    * length: the route flies from the airport to its first cell, between at
      least m - 1 pairs of distinct cells for m distinct cells visited (each
      such flight is at least the cell size 2 r_s, centres being on a lattice
      and transits no shorter than the straight line), and home from its last
      cell. With d0 <= d1 the two shortest airport-to-cell transits, the
      airport legs are at least d0 + d1, or 2 d0 + 2 r_s when the route ends
      where it began (then it needs m flights between cells);
    * missed: the free area of cells that are not searchable can never be
      searched, and a searchable cell left out misses its own area; turn misses
      are >= 0 and left out;
    * re-search: >= 0, left out.

    The bound minimises over how many and which cells are visited, so it holds
    for routes that skip cells too; for a grid whose cells all repay their
    visit (any full cell does: k2 a / S_A = 5 (2 r_s)^2 / S_A > k1 2 r_s) it is
    k1 (d0 + d1 + (n - 1) 2 r_s) plus the unsearchable area term. J minus this
    bound is an upper bound on how far a route is from the optimum.
    """
    from sarmission.model import cost_model

    cells = grid.searchable_cells()
    if not cells:
        raise PlanningError(
            "the grid has no searchable cell",
            "check that the search area lies outside the no-fly zones and is reachable",
        )
    m = cost_model(site, grid)
    step_m = grid.cell_size_m
    area = np.array([float(grid.cell_area_m2[c]) for c in cells])
    skip = m.k2 * area / m.area_m2  # J of leaving each searchable cell out
    unsearchable = m.k2 * max(m.free_area_m2 - float(area.sum()), 0.0) / m.area_m2
    d = np.array([m.airport_m(c) for c in cells])

    # one distinct cell: out and back
    best = float(np.min(2.0 * m.k1_per_m * d - skip)) + float(skip.sum())
    if len(cells) >= 2:
        d0, d1 = np.sort(d)[:2]
        legs = min(d0 + d1, 2.0 * d0 + step_m)
        visit = np.sort(m.k1_per_m * step_m - skip)  # J of visiting rather than skipping
        chosen = max(int(np.count_nonzero(visit < 0.0)), 2)
        many = m.k1_per_m * (legs - step_m) + float(skip.sum()) + float(visit[:chosen].sum())
        best = min(best, many)
    return best + unsearchable
