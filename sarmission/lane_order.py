"""The order and direction of the lanes: a generalised TSP on their ends.

Nodes: the airport (0) and both ends of every lane (lane i: 1 + 2 i and
2 + 2 i). The cost of flying from the end ``u`` of one lane to the end ``v`` of
another is the Dubins length (radius r) from ``u`` leaving the lane to ``v``
entering its lane, plus the detour round the keep-outs when the straight line
between them crosses one. A Dubins path flown backwards is one too, so the cost
is symmetric: the problem is a symmetric TSP with every lane's own edge forced
into the tour, solved by LKH-3 (``elkai``) with the lane edges at 0 and M added
to all others (a tour that skips a lane edge pays M more than any tour that
keeps all of them). Where the lanes are closer than the turn diameter the true
Dubins costs make the solver pick skip-lane orders (U-turns to a lane at least
2 r away) over bulb turns by itself.

elkai over OR-Tools: LKH-3 finds optimal or near-optimal tours on these
structured instances in well under a second for a few hundred lanes, with no
time limit to tune, and installs as one wheel. For up to ``EXACT_LANES``
lanes the order is exact (Held-Karp over lanes and directions) instead.

LKH's trials per run default to the number of nodes, each trial about linear
in it: beyond ``TRIAL_WORK`` nodes squared (158 nodes, about 78 lanes) the
trials are capped at ``TRIAL_WORK`` / nodes, and never fewer than
``MIN_TRIALS``, which is what every order of 124 lanes or more gets. On the
500-lane order of a 1,000 x 1,000 km area that is 100 trials, 1.1 s instead of
6.5 s, and the same tour. At 146 lanes (bench_pipeline's uav-10000-zones, 294
to 300 nodes) the solver took 46 of the plan's 67 CPU seconds at the node
count of trials; at 100 trials the plan takes 49 s. Single tours there come
out up to 7 % of their joins' length longer (38 of the plan's 78
orders, mean 0.3 %), but the plan's candidates differ in trims and arcs by
more than that: its written mission's flown J went 1.0389 -> 1.0313, and the
other bench_pipeline cases of over 78 lanes kept theirs (bench_flown's
scenarios have fewer lanes and do not change).
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely

from sarmission.dubins import FULL_TURN_EPS_RAD
from sarmission.swaths import Swath
from sarmission.transit import TransitGraph

EXACT_LANES = 8
TRIAL_WORK = 25_000  # LKH trials x nodes per run, beyond which the trials are capped
MIN_TRIALS = 100
DETOUR_BLOCK = 1 << 21  # pair-corner sums per block in _detours (16 MB a temporary)
TWO_PI = 2.0 * math.pi


def _mod2pi(a: np.ndarray) -> np.ndarray:
    """``a`` wrapped to [0, 2 pi), as :func:`sarmission.dubins.mod2pi`: a tiny
    negative angle, which np.mod rounds up to 2 pi, is 0 (no full circle)."""
    r = np.mod(a, TWO_PI)
    return np.where(r >= TWO_PI, 0.0, r)


def _arc(a: np.ndarray) -> np.ndarray:
    """An outer arc of a word: :func:`_mod2pi`, and 0 within FULL_TURN_EPS_RAD
    of a full turn, as :func:`sarmission.dubins.dubins_paths` flies it."""
    r = _mod2pi(a)
    return np.where(r > TWO_PI - FULL_TURN_EPS_RAD, 0.0, r)


def dubins_lengths(
    x0: np.ndarray,
    y0: np.ndarray,
    h0: np.ndarray,
    x1: np.ndarray,
    y1: np.ndarray,
    h1: np.ndarray,
    radius_m: float,
) -> np.ndarray:
    """Shortest Dubins length between pose arrays (broadcast), metres.

    The closed forms of :func:`sarmission.dubins._candidates`, vectorised."""
    dx, dy = x1 - x0, y1 - y0
    d = np.hypot(dx, dy) / radius_m
    phi = np.where(d > 0.0, np.arctan2(dy, dx), 0.0)
    a = _mod2pi(h0 - phi)
    b = _mod2pi(h1 - phi)
    sa, sb, ca, cb = np.sin(a), np.sin(b), np.cos(a), np.cos(b)
    cab = np.cos(a - b)
    best = np.full(np.broadcast(a, b).shape, np.inf)
    with np.errstate(invalid="ignore"):
        p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb)
        tmp = np.arctan2(cb - ca, d + sa - sb)
        val = _arc(tmp - a) + np.sqrt(p2) + _arc(b - tmp)
        best = np.where(p2 >= 0.0, np.minimum(best, val), best)

        p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa)
        tmp = np.arctan2(ca - cb, d - sa + sb)
        val = _arc(a - tmp) + np.sqrt(p2) + _arc(tmp - b)
        best = np.where(p2 >= 0.0, np.minimum(best, val), best)

        p2 = -2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb)
        p = np.sqrt(p2)
        tmp = np.arctan2(-ca - cb, d + sa + sb) - np.arctan2(-2.0, p)
        val = _arc(tmp - a) + p + _arc(tmp - b)
        best = np.where(p2 >= 0.0, np.minimum(best, val), best)

        p2 = -2.0 + d * d + 2.0 * cab - 2.0 * d * (sa + sb)
        p = np.sqrt(p2)
        tmp = np.arctan2(ca + cb, d - sa - sb) - np.arctan2(2.0, p)
        val = _arc(a - tmp) + p + _arc(b - tmp)
        best = np.where(p2 >= 0.0, np.minimum(best, val), best)

        c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0
        p = _mod2pi(TWO_PI - np.arccos(np.clip(c, -1.0, 1.0)))
        t = _mod2pi(a - np.arctan2(ca - cb, d - sa + sb) + p / 2.0)
        val = _arc(t) + p + _arc(a - b - t + p)
        best = np.where(np.abs(c) <= 1.0, np.minimum(best, val), best)

        c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0
        p = _mod2pi(TWO_PI - np.arccos(np.clip(c, -1.0, 1.0)))
        t = _mod2pi(-a - np.arctan2(ca - cb, d + sa - sb) + p / 2.0)
        val = _arc(t) + p + _arc(b - a - t + p)
        best = np.where(np.abs(c) <= 1.0, np.minimum(best, val), best)
    return best * radius_m


def end_poses(lanes: Sequence[Swath]) -> tuple[np.ndarray, np.ndarray]:
    """(xy (2n, 2), heading into the lane (2n,)) of nodes 1..2n (without the airport)."""
    xy = np.zeros((2 * len(lanes), 2))
    h_in = np.zeros(2 * len(lanes))
    for i, w in enumerate(lanes):
        h = math.atan2(w.b[1] - w.a[1], w.b[0] - w.a[0]) if w.a != w.b else 0.0
        xy[2 * i], xy[2 * i + 1] = w.a, w.b
        h_in[2 * i], h_in[2 * i + 1] = h, h + math.pi
    return xy, h_in


def _crossing(inner, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """True where segment a-b enters ``inner`` (the keep-outs shrunk by a
    metre, prepared): touching or grazing a zone's edge is not crossing it."""
    if inner is None or len(a) == 0:
        return np.zeros(len(a), dtype=bool)
    return shapely.intersects(inner, shapely.linestrings(np.stack([a, b], axis=1)))


class _Corners:
    """What the detours need of one visibility graph, found once and kept
    while the graph lives (a planner prices many lane sets on one graph, and
    their lane ends recur): the keep-outs shrunk by a metre, the corners'
    shortest distances among themselves, and per point the corners it sees
    and its distance to the goal through them."""

    def __init__(self, graph: TransitGraph) -> None:
        self.graph = graph
        self.nodes = np.asarray(graph.nodes, dtype=float).reshape(-1, 2)
        inner = None
        if graph._blocker is not None:
            inner = graph._blocker.buffer(-1.0)
            inner = None if inner.is_empty else inner
        if inner is not None:
            shapely.prepare(inner)  # asked of many segments
        self.inner = inner
        self._dmat: np.ndarray | None = None
        self.seen: dict[tuple[float, float], np.ndarray] = {}  # point -> corners it sees
        self.via: dict[tuple[bool, tuple[float, float]], np.ndarray] = {}  # from each corner
        self._ids: dict[tuple[float, float], int] = {}  # point -> id, for the pair keys
        self._pair_keys = np.zeros(0, dtype=np.int64)  # sorted
        self._pair_hits = np.zeros(0, dtype=bool)  # crossing, per pair key

    @property
    def dmat(self) -> np.ndarray:
        """Shortest distances between the corners (Floyd-Warshall over few corners)."""
        if self._dmat is None:
            k = len(self.nodes)
            dmat = np.full((k, k), BIG)
            np.fill_diagonal(dmat, 0.0)
            for u, edges in enumerate(self.graph._adj):
                for v, w in edges:
                    dmat[u, v] = w
            for m in range(k):
                dmat = np.minimum(dmat, dmat[:, m, None] + dmat[None, m, :])
            self._dmat = dmat
        return self._dmat

    def seen_from(self, pts: np.ndarray) -> np.ndarray:
        """(n, k): which corners each point sees (the segment enters no keep-out)."""
        keys = [(x, y) for x, y in pts.tolist()]
        fresh = list(dict.fromkeys(key for key in keys if key not in self.seen))
        if fresh:
            k = len(self.nodes)
            q = np.asarray(fresh, dtype=float).reshape(-1, 2)
            ia = np.repeat(np.arange(len(q)), k)
            iu = np.tile(np.arange(k), len(q))
            rows = ~_crossing(self.inner, q[ia], self.nodes[iu]).reshape(len(q), k)
            for key, row in zip(fresh, rows, strict=True):
                self.seen[key] = row
        return np.stack([self.seen[key] for key in keys]).reshape(len(keys), len(self.nodes))

    def crossings(self, pts: np.ndarray, iu: np.ndarray, ju: np.ndarray) -> np.ndarray:
        """:func:`_crossing` of the segments pts[iu]-pts[ju], each pair of
        points asked once (pairs kept as sorted integer keys of the points' ids)."""
        ids = self._ids
        at = np.fromiter(
            (ids.setdefault(p, len(ids)) for p in map(tuple, pts.tolist())), int, len(pts)
        )
        keys = at[iu] * PAIR_KEY + at[ju]
        pos = np.searchsorted(self._pair_keys, keys)
        found = np.zeros(len(keys), dtype=bool)
        inside = pos < len(self._pair_keys)
        found[inside] = self._pair_keys[pos[inside]] == keys[inside]
        if not found.all():
            new_keys, first = np.unique(keys[~found], return_index=True)
            rows = np.nonzero(~found)[0][first]
            hits = _crossing(self.inner, pts[iu[rows]], pts[ju[rows]])
            merged = np.concatenate([self._pair_keys, new_keys])
            order = np.argsort(merged, kind="stable")
            self._pair_keys = merged[order]
            self._pair_hits = np.concatenate([self._pair_hits, hits])[order]
            pos = np.searchsorted(self._pair_keys, keys)
        return self._pair_hits[pos]


PAIR_KEY = 1 << 32  # pair key: id of a * PAIR_KEY + id of b
BIG = 1e18  # no way (not seen, not reached)
_CORNERS: weakref.WeakKeyDictionary[TransitGraph, _Corners] = weakref.WeakKeyDictionary()


def _corners(graph: TransitGraph) -> _Corners:
    found = _CORNERS.get(graph)
    if found is None:
        found = _CORNERS[graph] = _Corners(graph)
    return found


@dataclass(frozen=True, eq=False)
class AirportLegs:
    """Take-off and landing as the path stage flies them (``path.airport_legs``):
    the airport along the runway to the climb fix, then a Dubins transit onto
    the first lane; from the last lane a transit to the approach fix, then the
    final along the runway to the airport (local metres, radians CCW from x).

    The approach fix is given per lane end (``approach_xy[k]`` for a tour whose
    last lane leaves at end node ``k + 1``): without a runway heading the path
    stage takes the way home's heading from the last search point."""

    climb_xy: tuple[float, float]
    climb_heading_rad: float
    climb_m: float  # airport to the climb fix
    approach_xy: np.ndarray  # (2n, 2)
    approach_heading_rad: np.ndarray  # (2n,)
    approach_m: float  # approach fix to the airport


def airport_leg_costs(
    legs: AirportLegs, xy: np.ndarray, h_in: np.ndarray, radius_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """(take-off to each end node entering its lane, each end node leaving its
    lane to the landing), metres, before any detour round the zones."""
    cx, cy = legs.climb_xy
    out = legs.climb_m + dubins_lengths(
        np.float64(cx),
        np.float64(cy),
        np.float64(legs.climb_heading_rad),
        xy[:, 0],
        xy[:, 1],
        h_in,
        radius_m,
    )
    home = (
        dubins_lengths(
            xy[:, 0],
            xy[:, 1],
            h_in + math.pi,
            legs.approach_xy[:, 0],
            legs.approach_xy[:, 1],
            legs.approach_heading_rad,
            radius_m,
        )
        + legs.approach_m
    )
    return out, home


FLOYD_WARSHALL_MAX_CORNERS = 400  # beyond: one Dijkstra per point instead of k^3 work


def _detours(graph: TransitGraph, pts: np.ndarray, blocked: np.ndarray) -> np.ndarray:
    """Shortest zone-free distance between the point pairs ``blocked`` marks."""
    out = np.zeros(blocked.shape)
    corners = _corners(graph)
    nodes = corners.nodes
    k = len(nodes)
    if k == 0 or not blocked.any():
        return out
    seen = corners.seen_from(pts)
    reach = np.where(seen, np.hypot(*(pts[:, None, :] - nodes[None, :, :]).transpose(2, 0, 1)), BIG)
    ii, jj = np.nonzero(blocked)
    # via[b]: from every corner to point b through the corners, kept per point
    floyd = k <= FLOYD_WARSHALL_MAX_CORNERS
    ends = np.unique(jj)
    via = np.empty((len(pts), k))
    for b in ends.tolist():
        key = (floyd, (float(pts[b, 0]), float(pts[b, 1])))
        got = corners.via.get(key)
        if got is None:
            if floyd:
                got = np.min(corners.dmat + reach[b][None, :], axis=1)
            else:
                got = graph.corner_distances(reach[b], BIG)
            corners.via[key] = got
        via[b] = got
    # pairs x corners at a time: a 500-lane order round large zones has
    # hundreds of thousands of blocked pairs, gigabytes at once
    total = np.empty(len(ii))
    step = max(1, DETOUR_BLOCK // k)
    for lo in range(0, len(ii), step):
        part = slice(lo, lo + step)
        total[part] = np.min(reach[ii[part]] + via[jj[part]], axis=1)
    out[ii, jj] = np.where(total >= BIG, 1e12, total)
    return out


def _inside_m(region, a: np.ndarray, b: np.ndarray, samples: int = 8) -> np.ndarray:
    """Length of each segment a-b inside ``region``, from ``samples`` points along it."""
    t = (np.arange(samples) + 0.5) / samples
    x = a[:, None, 0] + t[None, :] * (b[:, None, 0] - a[:, None, 0])
    y = a[:, None, 1] + t[None, :] * (b[:, None, 1] - a[:, None, 1])
    inside = shapely.contains_xy(region, x.ravel(), y.ravel()).reshape(x.shape)
    return inside.mean(axis=1) * np.hypot(*(b - a).T)


def cost_matrix(
    lanes: Sequence[Swath],
    airport_xy: tuple[float, float],
    radius_m: float,
    graph: TransitGraph | None,
    region=None,
    r_s: float = 0.0,
    legs: AirportLegs | None = None,
) -> np.ndarray:
    """Costs (metres) between the airport (0) and the lane ends.

    Between lane ends the costs are symmetric. Without ``legs`` so are the
    airport's (straight legs); with them ``c[0, k]`` is the take-off flown to
    end node ``k`` and ``c[k, 0]`` the landing from it (:class:`AirportLegs`),
    so row and column 0 differ.

    With ``region`` (the searchable water) a join between lanes also pays for
    the water it sweeps again: the sensor is on, so a join across swept water
    of length l re-searches about 2 r_s l, which flown J prices (k3 / k1) at
    l metres of flight. The first 2 r_s + 4 r are free: a turn to a nearby
    lane sweeps what the lanes' own ends sweep anyway."""
    xy, h_in = end_poses(lanes)
    h_out = h_in + math.pi
    n = len(xy)
    c = np.zeros((n + 1, n + 1))
    conn = dubins_lengths(
        xy[:, None, 0],
        xy[:, None, 1],
        h_out[:, None],
        xy[None, :, 0],
        xy[None, :, 1],
        h_in[None, :],
        radius_m,
    )
    pts = np.vstack([airport_xy, xy])
    straight = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
    c[1:, 1:] = np.minimum(conn, conn.T)
    if legs is None:
        c[0, 1:] = c[1:, 0] = straight[0, 1:]
    else:
        c[0, 1:], c[1:, 0] = airport_leg_costs(legs, xy, h_in, radius_m)
    if graph is not None and graph.obstacles:
        iu, ju = np.triu_indices(n + 1, k=1)
        crossing = _corners(graph).crossings(pts, iu, ju)
        blocked = np.zeros((n + 1, n + 1), dtype=bool)
        blocked[iu[crossing], ju[crossing]] = True
        detour = _detours(graph, pts, blocked)
        extra = np.where(blocked, np.maximum(0.0, detour - straight), 0.0)
        extra = extra + extra.T
        c += extra
    if region is not None and n > 1:
        iu, ju = np.triu_indices(n, k=1)
        free_m = 2.0 * r_s + 4.0 * radius_m  # a turn to a nearby lane: what its ends sweep
        extra = np.maximum(0.0, _inside_m(region, xy[iu], xy[ju]) - free_m)
        c[1 + iu, 1 + ju] += extra
        c[1 + ju, 1 + iu] += extra
    np.fill_diagonal(c, 0.0)
    return c


def tour_cost(c: np.ndarray, order: Sequence[tuple[int, bool]]) -> float:
    """Cost of flying lanes in ``order`` ((lane, reversed) pairs) from and to the airport."""
    total = 0.0
    prev = 0
    for i, rev in order:
        first, last = (2 + 2 * i, 1 + 2 * i) if rev else (1 + 2 * i, 2 + 2 * i)
        total += c[prev, first]
        prev = last
    return total + c[prev, 0]


def _exact(c: np.ndarray, n: int) -> list[tuple[int, bool]]:
    """Held-Karp over lanes and directions (n small)."""
    full = 1 << n
    inf = math.inf
    # best[mask][i][d]: cost of flying lanes in mask, ending with lane i flown direction d
    best = [[[inf, inf] for _ in range(n)] for _ in range(full)]
    back: dict[tuple[int, int, int], tuple[int, int]] = {}
    for i in range(n):
        for d in (0, 1):
            first = 2 + 2 * i if d else 1 + 2 * i
            best[1 << i][i][d] = c[0, first]
    for mask in range(1, full):
        for i in range(n):
            if not mask >> i & 1:
                continue
            for d in (0, 1):
                here = best[mask][i][d]
                if here == inf:
                    continue
                last = 1 + 2 * i if d else 2 + 2 * i
                for j in range(n):
                    if mask >> j & 1:
                        continue
                    for e in (0, 1):
                        first = 2 + 2 * j if e else 1 + 2 * j
                        v = here + c[last, first]
                        m2 = mask | 1 << j
                        if v < best[m2][j][e]:
                            best[m2][j][e] = v
                            back[(m2, j, e)] = (i, d)
    end = min(
        (
            (best[full - 1][i][d] + c[1 + 2 * i if d else 2 + 2 * i, 0], i, d)
            for i in range(n)
            for d in (0, 1)
        ),
    )
    _, i, d = end
    mask = full - 1
    order = []
    while True:
        order.append((i, bool(d)))
        if (mask, i, d) not in back:
            break
        pi, pd = back[(mask, i, d)]
        mask &= ~(1 << i)
        i, d = pi, pd
    return order[::-1]


def max_trials(nodes: int) -> int:
    """LKH trials per run for ``nodes`` (its default, the node count, up to
    ``TRIAL_WORK`` nodes squared)."""
    if nodes * nodes <= TRIAL_WORK:
        return nodes
    return max(MIN_TRIALS, TRIAL_WORK // nodes)


def _solve_tsp(q: np.ndarray, runs: int) -> list[int]:
    """LKH-3 (elkai's solver) on the symmetric integer matrix ``q``: the tour
    as node indices, each once. The problem goes to the solver as elkai's
    ``DistanceMatrix.solve_tsp`` writes it, with MAX_TRIALS set (which that
    wrapper does not expose) and without its per-element checks of a matrix
    built here."""
    import elkai

    nodes = len(q)
    solve = getattr(getattr(elkai, "_elkai", None), "solve_problem", None)
    if solve is None or not np.array_equal(q, q.T):  # elkai's own wrapper (ATSP, ...)
        tour = elkai.DistanceMatrix(q.tolist()).solve_tsp(runs=runs)
        return list(tour[:-1]) if tour[-1] == tour[0] else list(tour)
    params = f"RUNS = {runs}\nMAX_TRIALS = {max_trials(nodes)}\nPROBLEM_FILE = :stdin:\n"
    rows = "".join(" ".join(map(str, row)) + "\n" for row in q.tolist())
    problem = (
        f"TYPE : TSP\nDIMENSION : {nodes}\nEDGE_WEIGHT_TYPE : EXPLICIT\n"
        f"EDGE_WEIGHT_FORMAT : FULL_MATRIX\nEDGE_WEIGHT_SECTION\n{rows}"
    )
    return [k - 1 for k in solve(params, problem)]  # one-based


def _lkh(c: np.ndarray, n: int, runs: int) -> list[tuple[int, bool]]:
    """LKH-3 on a symmetric matrix: the airport is split into a take-off node
    (0, row 0 of ``c``) and a landing node (2n + 1, column 0 of ``c``) joined
    by a forced edge like a lane's, so the take-off and landing costs may differ."""
    land = 2 * n + 1
    m = np.zeros((land + 1, land + 1))
    m[:land, :land] = c
    m[land, :land] = m[:land, land] = c[:, 0]
    m[0, 1:land] = m[1:land, 0] = c[0, 1:]
    # every tour uses one take-off and one landing edge: shifting each row keeps
    # the optimum and the resolution
    m[0, 1:land] -= m[0, 1:land].min()
    m[1:land, 0] = m[0, 1:land]
    m[land, 1:land] -= m[land, 1:land].min()
    m[1:land, land] = m[land, 1:land]
    m[0, land] = m[land, 0] = 0.0
    top = float(m.max()) or 1.0
    units = max(10.0, min(4000.0, 1.5e9 / (n + 3) ** 2))
    q = np.rint(m / top * units).astype(np.int64)
    big = int(units * (n + 3)) + 1
    q = q + big
    np.fill_diagonal(q, 0)
    q[0, land] = q[land, 0] = 0
    for i in range(n):
        q[1 + 2 * i, 2 + 2 * i] = q[2 + 2 * i, 1 + 2 * i] = 0
    tour = _solve_tsp(q, runs)
    k = tour.index(0)
    tour = tour[k:] + tour[:k]
    if tour[1] == land:  # read it from take-off to landing
        tour = [0, *tour[:0:-1]]
    if tour[-1] != land:
        raise ArithmeticError("LKH tour broke the runway")
    order = []
    seq = tour[1:-1]
    for a, b in zip(seq[0::2], seq[1::2], strict=False):
        lane = (a - 1) // 2
        if (b - 1) // 2 != lane:  # a lane edge not kept (cannot happen with M): give up
            raise ArithmeticError("LKH tour broke a lane")
        order.append((lane, a == 2 + 2 * lane))
    return order


def order_lanes(c: np.ndarray, n: int, runs: int = 1) -> list[tuple[int, bool]]:
    """Lane order and directions (``(lane, reversed)``) for cost matrix ``c``."""
    if n == 0:
        return []
    if n <= EXACT_LANES:
        return _exact(c, n)
    return _lkh(c, n, runs)
