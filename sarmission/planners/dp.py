"""The paper's forward ("reverse") dynamic programming planners, section 3.

Both planners grow routes one cell per step from the searchable cell nearest
the airport (step 4). A layer holds, per grid cell, the best partial route
that ends there after ``step`` cells: the paper's Point, here a row of numpy
arrays (cell, previous cell, incoming direction = the paper's velocity,
PerIndex J, traceback index, visited set as packed bits, parent row =
Pre-Point). A state moves to every cell of its connected domain
(:meth:`Grid.neighbors`; moving to a visited cell is a re-search), and, when
none of those is unvisited, may also jump by zone-free transit to the nearest
unvisited cell (so disconnected searchable parts are still covered). A route
is complete when it has visited every searchable cell; its final J adds the
last cell's terms and the flight home (step 10), and the best complete route
is the answer.

PerIndex is the J of :mod:`sarmission.model` summed step by step
(:meth:`CostModel.start_cost` / ``step_cost`` / ``finish_cost``), so the DP
minimises the same J every planner is scored by, not the paper's ad-hoc
formula (8)/(9) increments (+1, -0.4146, -4). The sum of a route's step costs
equals :func:`sarmission.model.score_route`'s J.

``paper-dp`` breaks exact ties in J (|dJ| <= 1e-9) with the grid screening
principle of section 3.2: the traceback index of formula (10) adds, at each
step, Z = how many of the two cells beside the cell being left (perpendicular
to the velocity) are already searched; a side that is outside the area, in a
zone or off the grid counts as searched, since it leaves no gap either. The
higher index wins (case c); equal indices keep both (up to ``max_ties`` per
cell). ``classic-dp`` is the same DP without screening: on a tie the
first-found source is kept, which is the "traditional" DP the paper compares
against.

The search stops when no live state's lower bound (J so far + the cheapest
possible cost of its unvisited cells + the shortest flight home) can beat the
best complete route, or after ``max_steps`` layers. Each layer is capped at
``max_states`` rows, ranked by that lower bound (an A*-style beam); with the
default cap a 50 x 50 grid plans in a few seconds. If the cap leaves no
complete route by ``max_steps``, the best partial route is completed by
nearest-unvisited transits and the route's notes say so.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from sarmission.model import cost_model
from sarmission.types import Cell, CellRoute, Grid, LocalScenario

_DIRS = ((1, 0), (0, 1), (-1, 0), (0, -1))  # E, N, W, S: the paper's four velocities
_FREE = 4  # no incoming direction: the start cell
_SLOW = 5  # arrived by a transit (a jump, or around a zone): priced by the scalar model
_TIE_J = 1e-9


def nearest_cell(site: LocalScenario, grid: Grid) -> Cell:
    """The searchable cell whose centre is the shortest zone-free flight from the airport."""
    m = cost_model(site, grid)
    cells = grid.searchable_cells()
    ax, ay = site.airport_xy
    centres = np.array([grid.center(c) for c in cells])
    euclid = np.hypot(centres[:, 0] - ax, centres[:, 1] - ay)
    best, best_d = cells[int(np.argmin(euclid))], math.inf
    for i in np.argsort(euclid, kind="stable"):
        if euclid[i] >= best_d:
            break  # straight-line distance bounds the transit from below
        d = m.airport_m(cells[i])
        if d < best_d - 1e-9:
            best, best_d = cells[i], d
    return best


@dataclass(frozen=True)
class _Net:
    """Static tables of the grid, indexed by searchable-cell number."""

    cells: list[Cell]
    centres: np.ndarray  # [N, 2] m
    nbr: np.ndarray  # [N, 4] neighbour number per direction, -1: none
    side: np.ndarray  # [N, 4, 2] cells beside a move, -1: a wall (counts as searched)
    term: np.ndarray  # [N, 5, 4] J of the first-visit terms by (incoming, outgoing) direction
    visit_new: np.ndarray  # [N] J of a first visit
    visit_re: np.ndarray  # [N] J of a revisit
    gain: np.ndarray  # [N] cheapest possible J of visiting a cell for the first time
    step_j: float  # J of a clear move to a neighbour


def _net(site: LocalScenario, grid: Grid) -> _Net:
    m = cost_model(site, grid)
    cells = grid.searchable_cells()
    n = len(cells)
    index = -np.ones((grid.nx, grid.ny), dtype=np.int64)
    c = np.array(cells, dtype=np.int64).reshape(n, 2)
    index[c[:, 0], c[:, 1]] = np.arange(n)

    def lookup(offset: tuple[int, int]) -> np.ndarray:
        q = c + np.array(offset)
        ok = (q[:, 0] >= 0) & (q[:, 0] < grid.nx) & (q[:, 1] >= 0) & (q[:, 1] < grid.ny)
        out = -np.ones(n, dtype=np.int64)
        out[ok] = index[q[ok, 0], q[ok, 1]]
        return out

    nbr = np.stack([lookup(d) for d in _DIRS], axis=1)
    for i, j in zip(*np.nonzero(nbr >= 0), strict=True):
        if frozenset((cells[i], cells[nbr[i, j]])) in grid.blocked:
            nbr[i, j] = -1
    side = np.stack(
        [np.stack([lookup((-dy, dx)), lookup((dy, -dx))], axis=1) for dx, dy in _DIRS], axis=1
    )
    area = grid.cell_area_m2[c[:, 0], c[:, 1]]
    sa = m.area_m2
    turn = (
        m.k2 * m.turn_miss_m2[c[:, 0], c[:, 1]] + m.k3 * m.turn_research_m2[c[:, 0], c[:, 1]]
    ) / sa
    reverse = m.k3 * area / sa
    term = np.zeros((n, 5, 4))
    for din in range(4):
        for dout in range(4):
            if dout == (din + 2) % 4:
                term[:, din, dout] = reverse
            elif dout != din:
                term[:, din, dout] = turn
    step_j = m.k1_per_m * grid.cell_size_m
    return _Net(
        cells=cells,
        centres=np.array([grid.center(x) for x in cells]).reshape(n, 2),
        nbr=nbr,
        side=side,
        term=term,
        visit_new=-m.k2 * area / sa,
        visit_re=m.k3 * area / sa,
        gain=step_j - m.k2 * area / sa,
        step_j=step_j,
    )


class _DP:
    """One run of the layered DP; ``screening`` switches section 3.2 on."""

    def __init__(
        self,
        site: LocalScenario,
        grid: Grid,
        screening: bool,
        max_states: int,
        max_ties: int,
        max_steps: int | None,
        by_velocity: bool = False,
    ) -> None:
        self.by_velocity = by_velocity
        self.site, self.grid = site, grid
        self._steps: dict[tuple, float] = {}  # _step_scalar's answers
        self.model = cost_model(site, grid)
        self.net = _net(site, grid)
        self.screening = screening
        self.max_states = max(1, int(max_states))
        self.max_ties = max(1, int(max_ties)) if screening else 1
        n = len(self.net.cells)
        self.max_steps = max_steps if max_steps is not None else 3 * n + 16
        centres = self.net.centres
        ax, ay = site.airport_xy
        self.min_home_j = self.model.k1_per_m * float(
            np.min(np.hypot(centres[:, 0] - ax, centres[:, 1] - ay))
        )

    # -- pieces priced by the scalar model (rare: jumps, zone-cut arrivals) --

    def _cell(self, i: int) -> Cell | None:
        return None if i < 0 else self.net.cells[i]

    def _step_scalar(self, prev: int, cur: int, nxt: int, first: bool, visited: bool) -> float:
        key = (int(prev), int(cur), int(nxt), bool(first), bool(visited))
        cost = self._steps.get(key)
        if cost is None:
            cost = self._steps[key] = self.model.step_cost(
                self._cell(prev), self._cell(cur), self._cell(nxt), first, visited
            )
        return cost

    # -- the run --------------------------------------------------------------

    def run(self) -> tuple[tuple[Cell, ...], str, float]:
        """(route, notes, the DP's own J of the route; nan after the fallback)."""
        net, m = self.net, self.model
        n = len(net.cells)
        start_cell = nearest_cell(self.site, self.grid)
        s0 = net.cells.index(start_cell)
        if n == 1:
            return (
                (start_cell,),
                "",
                m.start_cost(start_cell) + m.finish_cost(None, start_cell, True),
            )
        cur = np.array([s0])
        prev = np.array([-1])
        code = np.array([_FREE])
        first = np.array([True])
        jsum = np.array([m.start_cost(start_cell)])
        tb = np.array([0], dtype=np.int64)
        vis = np.zeros((1, (n + 7) // 8), dtype=np.uint8)  # visited sets, packed bits
        _mark(vis, np.array([s0]))
        nvis = np.array([1])
        rem = np.array([float(net.gain.sum() - net.gain[s0])])
        layers: list[tuple[np.ndarray, np.ndarray]] = [(cur, np.array([-1]))]
        best_j, best_at = math.inf, None  # (layer, row, last cell)
        for _ in range(self.max_steps):
            s = len(cur)
            if s == 0:
                break
            # moves to the connected domain
            nb = net.nbr[cur]
            src, k = np.nonzero(nb >= 0)
            nxt = nb[src, k]
            seen = _test(vis, src, nxt)
            slow = code[src] == _SLOW
            term = net.term[cur[src], np.minimum(code[src], _FREE), k]
            inc = (
                net.step_j
                + np.where(first[src], term, 0.0)
                + np.where(seen, net.visit_re[nxt], net.visit_new[nxt])
            )
            for i in np.nonzero(slow)[0]:
                inc[i] = self._step_scalar(
                    prev[src[i]], cur[src[i]], nxt[i], first[src[i]], seen[i]
                )
            sides = net.side[cur[src], k]
            z = np.where(sides < 0, True, _test(vis, src[:, None], np.maximum(sides, 0))).sum(1)
            new_code = k.copy()
            # a jump to the nearest unvisited cell when the connected domain holds none
            open_nb = (nb >= 0) & ~_test(vis, np.arange(s)[:, None], np.maximum(nb, 0))
            jumpers = np.nonzero(~open_nb.any(1))[0]
            if len(jumpers):
                targets = self._nearest_unvisited(cur[jumpers], vis[jumpers])
                j_inc = np.array(
                    [
                        self._step_scalar(prev[r], cur[r], t, first[r], False)
                        for r, t in zip(jumpers, targets, strict=True)
                    ]
                )
                j_code = np.full(len(jumpers), _SLOW)
                src = np.concatenate([src, jumpers])
                nxt = np.concatenate([nxt, targets])
                seen = np.concatenate([seen, np.zeros(len(jumpers), dtype=bool)])
                inc = np.concatenate([inc, j_inc])
                z = np.concatenate([z, np.zeros(len(jumpers), dtype=z.dtype)])
                new_code = np.concatenate([new_code, j_code])
            jn = jsum[src] + inc
            tbn = tb[src] + (z if self.screening else 0)
            nvn = nvis[src] + (~seen)
            remn = rem[src] - np.where(seen, 0.0, net.gain[nxt])
            # complete routes: add the last cell's terms and the flight home
            done = nvn == n
            for i in np.nonzero(done)[0]:
                last_prev = net.cells[cur[src[i]]]
                jf = jn[i] + m.finish_cost(last_prev, net.cells[nxt[i]], True)
                if jf < best_j - _TIE_J:
                    best_j, best_at = jf, (len(layers), int(src[i]), int(nxt[i]))
            live = ~done
            lb = jn + remn + self.min_home_j
            live &= lb < best_j - _TIE_J
            idx = np.nonzero(live)[0]
            if len(idx) == 0:
                break
            key = nxt * 6 + new_code if self.by_velocity else nxt
            keep = self._select(idx, key, jn, tbn, lb)
            src_k = src[keep]
            cur, prev = nxt[keep], cur[src_k]
            code, first = new_code[keep], ~seen[keep]
            jsum, tb, nvis, rem = jn[keep], tbn[keep], nvn[keep], remn[keep]
            vis = vis[src_k]
            _mark(vis, cur)
            layers.append((cur.astype(np.int32), src_k.astype(np.int32)))
        if best_at is None:
            route = self._fallback(layers, jsum, rem)
            return route, "max_steps reached: completed by transits", math.nan
        layer, row, last = best_at
        return self._trace(layers, layer - 1, row) + (net.cells[last],), "", best_j

    def _select(self, idx, key, jn, tbn, lb) -> np.ndarray:
        """Per next cell (or cell and velocity) keep the best (section 3.2), then cap the layer."""
        order = np.lexsort((idx, -tbn[idx], jn[idx], key[idx]))
        cand = idx[order]
        cells = key[cand]
        starts = np.r_[0, np.nonzero(np.diff(cells))[0] + 1]
        group = np.repeat(np.arange(len(starts)), np.diff(np.r_[starts, len(cand)]))
        best = jn[cand][starts][group]
        tied = jn[cand] <= best + _TIE_J
        if self.screening:
            tb_t = np.where(tied, tbn[cand], np.iinfo(np.int64).min)
            top = np.maximum.reduceat(tb_t, starts)[group]
            tied &= tbn[cand] == top
            # among equals keep the first ``max_ties`` in the order found
            sub = np.lexsort((cand, ~tied, group))
            rank = np.empty(len(cand), dtype=np.int64)
            pos = np.arange(len(cand)) - np.repeat(starts, np.diff(np.r_[starts, len(cand)]))
            rank[sub] = pos
            tied &= rank < self.max_ties
        else:
            first_found = np.lexsort((cand, ~tied, group))
            tied = np.zeros(len(cand), dtype=bool)
            tied[first_found[starts]] = True
        keep = cand[tied]
        if len(keep) > self.max_states:
            rank = np.lexsort((keep, -tbn[keep], lb[keep]))
            keep = keep[rank[: self.max_states]]
        return np.sort(keep)

    def _nearest_unvisited(self, at: np.ndarray, vis: np.ndarray) -> np.ndarray:
        """Per row, the unvisited cell nearest cell ``at`` (first by number on a tie)."""
        n = len(self.net.cells)
        # only the cells some row has not visited can be an answer: the
        # distances to those alone, in cell order (the same first on a tie)
        everywhere = np.bitwise_and.reduce(vis, axis=0)
        todo = np.nonzero(~np.unpackbits(everywhere, count=n, bitorder="little").astype(bool))[0]
        cx, cy = self.net.centres[todo, 0], self.net.centres[todo, 1]
        ax, ay = self.net.centres[:, 0], self.net.centres[:, 1]
        out = np.empty(len(at), dtype=np.int64)
        step = max(1, (1 << 22) // max(1, len(todo)))  # rows per chunk: a few MB at a time
        for lo in range(0, len(at), step):
            a = at[lo : lo + step]
            d2 = (cx[None, :] - ax[a, None]) ** 2 + (cy[None, :] - ay[a, None]) ** 2
            seen = np.unpackbits(vis[lo : lo + step], axis=1, count=n, bitorder="little")
            d2[seen[:, todo].astype(bool)] = np.inf
            out[lo : lo + step] = todo[np.argmin(d2, axis=1)]
        return out

    def _trace(self, layers, layer: int, row: int) -> tuple[Cell, ...]:
        out = []
        while layer >= 0:
            cur, parent = layers[layer]
            out.append(self.net.cells[int(cur[row])])
            row = int(parent[row])
            layer -= 1
        return tuple(out[::-1])

    def _fallback(self, layers, jsum, rem) -> tuple[Cell, ...]:
        row = int(np.argmin(jsum + rem))
        route = list(self._trace(layers, len(layers) - 1, row))
        number = {c: i for i, c in enumerate(self.net.cells)}
        todo = np.ones(len(self.net.cells), dtype=bool)
        todo[[number[c] for c in route]] = False
        cx, cy = self.net.centres[:, 0], self.net.centres[:, 1]
        at = number[route[-1]]
        for _ in range(int(todo.sum())):
            d = np.where(todo, np.hypot(cx - cx[at], cy - cy[at]), np.inf)
            at = int(np.argmin(d))
            route.append(self.net.cells[at])
            todo[at] = False
        return tuple(route)


def _test(vis: np.ndarray, row: np.ndarray, cell: np.ndarray) -> np.ndarray:
    """Whether ``cell`` is in visited set ``row`` (packed bits, little bit order)."""
    return ((vis[row, cell >> 3] >> (cell & 7)) & 1).astype(bool)


def _mark(vis: np.ndarray, cell: np.ndarray) -> None:
    """Add ``cell[r]`` to visited set ``r`` for every row, in place."""
    vis[np.arange(len(cell)), cell >> 3] |= (1 << (cell & 7)).astype(np.uint8)


class _DPPlanner:
    name = ""
    screening = False
    by_velocity = False

    def __init__(
        self,
        max_states: int = 256,
        max_ties: int = 2,
        max_steps: int | None = None,
        by_velocity: bool | None = None,
    ) -> None:
        self.max_states = max_states
        self.max_ties = max_ties
        self.max_steps = max_steps
        if by_velocity is not None:
            self.by_velocity = by_velocity

    def plan(self, site: LocalScenario, grid: Grid) -> CellRoute:
        return self.plan_with_cost(site, grid)[0]

    def plan_with_cost(self, site: LocalScenario, grid: Grid) -> tuple[CellRoute, float]:
        """The route and the J the DP accumulated for it (equal to
        :func:`sarmission.model.score_route`'s J; nan if ``max_steps`` cut the
        DP short and the route was completed by transits)."""
        t0 = time.perf_counter()
        cells, notes, j = _DP(
            site,
            grid,
            self.screening,
            self.max_states,
            self.max_ties,
            self.max_steps,
            self.by_velocity,
        ).run()
        return CellRoute(self.name, cells, time.perf_counter() - t0, notes), j


class PaperDP(_DPPlanner):
    """The paper's improved DP: section 3.1 with the grid screening of section 3.2.

    ``max_states`` caps the rows per layer (default 256), ``max_ties`` the
    equally good sources kept per cell (default 2), ``max_steps`` the layers
    (default 3 N + 16 for N searchable cells).
    """

    name = "paper-dp"
    screening = True
    by_velocity = True


class ClassicDP(_DPPlanner):
    """The same DP without grid screening: the first-found source wins a tie."""

    name = "classic-dp"
    screening = False


__all__ = ["PaperDP", "ClassicDP", "nearest_cell"]
