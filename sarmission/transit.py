"""Shortest flight between two points around keep-out zones.

A visibility graph over the convex corners of the (merged) keep-out polygons,
searched with Dijkstra. Corners are pushed out by a small clearance so that a
path touching a corner stays strictly outside the zone; every edge is checked
against the keep-out polygons themselves. The graph among corners is built once
per set of zones, on the first query that needs it, and reused for every query.
The search over it is compiled (:func:`_settle`, numba) and resumable: one per
start point, settled only as far as each end needs, in the order a heapq
search settles the corners (tests/test_transit.py checks it against one).

Only corner pairs whose line is tangent at both ends can be edges of a shortest
path round convex corners, so only those are tested for visibility (the
reduced visibility graph). The test allows a line to cut into a corner's
pushed-out ring by the width of the band between the corner and its zone, as
the full graph's edges may, and then finds the same shortest transits
(tests/test_transit.py checks against the full graph). Beyond
``EXACT_CORNERS`` corners that band is capped at ``TANGENT_SLACK_CAP_M``: with
a wide clearance nearly every pair would pass, and the transits found keep the
pushed-out ring instead of cutting the band.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import shapely
import shapely.ops
from shapely.geometry import LineString, Point, Polygon
from shapely.ops import unary_union

from sarmission.dubins import DubinsPath, Piece, Pose, dubins_paths_many, wrap_pi
from sarmission.errors import PlanningError
from sarmission.tracking import compiled

XY = tuple[float, float]


def _convex_corners(poly: Polygon, clearance_m: float) -> list[tuple[XY, XY, XY]]:
    """Corners of ``poly``'s outer ring where the free space can wrap round it,
    each with the ring's vertices before and after it: ``(corner, prev, next)``."""
    grown = poly.buffer(clearance_m, quad_segs=2, join_style="mitre", mitre_limit=4.0)
    if grown.geom_type != "Polygon":
        grown = max(grown.geoms, key=lambda g: g.area)
    ring = np.asarray(grown.exterior.coords)[:-1]
    if not grown.exterior.is_ccw:
        ring = ring[::-1]
    prev = np.roll(ring, 1, axis=0)
    nxt = np.roll(ring, -1, axis=0)
    cross = (ring[:, 0] - prev[:, 0]) * (nxt[:, 1] - ring[:, 1]) - (ring[:, 1] - prev[:, 1]) * (
        nxt[:, 0] - ring[:, 0]
    )
    return [
        ((float(x), float(y)), (float(px), float(py)), (float(nx), float(ny)))
        for (x, y), (px, py), (nx, ny), c in zip(ring, prev, nxt, cross, strict=False)
        if c > 0
    ]


def _tangent_at(
    p: np.ndarray, q: np.ndarray, before: np.ndarray, after: np.ndarray, slack_m: float
) -> np.ndarray:
    """Whether the lines p -> q leave the ring at ``p`` without cutting into it
    by more than ``slack_m``: of the ring's vertices before and after ``p``, the
    one on the far side of each line (if they lie on both sides) is at most
    ``slack_m`` from it. Only lines tangent at both ends can be edges of a
    shortest path round convex corners; the slack lets a line graze the
    clearance band between a zone and its pushed-out corners, as a path
    through the full visibility graph may.
    """
    dx, dy = (q - p).T
    length = np.hypot(dx, dy)
    length[length == 0.0] = 1.0
    c1 = (dx * (before[:, 1] - p[:, 1]) - dy * (before[:, 0] - p[:, 0])) / length
    c2 = (dx * (after[:, 1] - p[:, 1]) - dy * (after[:, 0] - p[:, 0])) / length
    return (c1 * c2 >= 0.0) | (np.minimum(np.abs(c1), np.abs(c2)) <= slack_m)


TANGENT_SLACK = 1.01  # an edge may cut this many times its corner's band into the ring
TANGENT_SLACK_CAP_M = 1.0  # ... but never more than this in a graph of over EXACT_CORNERS
EXACT_CORNERS = 1_000
_PAIR_BLOCK_ROWS = 256  # corners whose pairs are screened at once
_CORE_SAMPLES = 3  # points per segment tested against the zones' core before GEOS's touches


def _pairs_from(i0: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The corner pairs (i, j), i < j, for i in [i0, i0 + _PAIR_BLOCK_ROWS)."""
    rows = np.arange(i0, min(i0 + _PAIR_BLOCK_ROWS, n - 1))
    counts = n - 1 - rows
    i = np.repeat(rows, counts)
    j = np.arange(len(i)) - np.repeat(np.cumsum(counts) - counts, counts) + i + 1
    return i, j


ROUNDABOUT_BATCH = 32  # legs of the last-resort search solved at once


class TransitGraph:
    """Reusable shortest-path oracle for one set of keep-out polygons (metres)."""

    def __init__(self, keep_outs: Sequence[Polygon], clearance_m: float = 1.0) -> None:
        self.clearance_m = clearance_m
        merged = unary_union([p for p in keep_outs if not p.is_empty])
        self.obstacles = [] if merged.is_empty else list(getattr(merged, "geoms", [merged]))
        self._blocker = merged if not merged.is_empty else None
        if self._blocker is not None:
            shapely.prepare(self._blocker)
        core = None if self._blocker is None else self._blocker.buffer(-CORE_M)
        self._core = None if core is None or core.is_empty else core
        if self._core is not None:
            shapely.prepare(self._core)
        self._obstacle_array = np.array(self.obstacles, dtype=object)
        shapely.prepare(self._obstacle_array)  # the visibility tests ask of them many times
        self._tree = shapely.STRtree(self._obstacle_array)
        self.nodes: list[XY] = []
        before: list[XY] = []
        after: list[XY] = []
        for poly in self.obstacles:
            for c, b, a in _convex_corners(poly, clearance_m):
                if not self._inside(c):
                    self.nodes.append(c)
                    before.append(b)
                    after.append(a)
        self._pts = np.asarray(self.nodes, dtype=float).reshape(-1, 2)
        self._before = np.asarray(before, dtype=float).reshape(-1, 2)
        self._after = np.asarray(after, dtype=float).reshape(-1, 2)
        self._vis_cache: dict[tuple[XY, bool], np.ndarray] = {}
        self._path_cache: dict[tuple[XY, XY], list[XY] | PlanningError] = {}
        self._searches: dict[XY, _Dijkstra] = {}
        self._adjacency: list[list[tuple[int, float]]] | None = None
        self._csr_arrays: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    @property
    def _adj(self) -> list[list[tuple[int, float]]]:
        """The edges among the corners, found on first use (a graph asked only
        for its corners never builds them): corner pairs whose line is (nearly)
        tangent at both ends and clear of the keep-outs. The pairs are screened
        a block of corners at a time, so memory stays bounded."""
        if self._adjacency is None:
            n = len(self.nodes)
            adj: list[list[tuple[int, float]]] = [[] for _ in range(n)]
            edges: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
            pts = self._pts
            # how deep an edge may cut into a corner's pushed-out ring: the
            # band between that corner and the zone it was pushed out from
            slack = np.zeros(n)
            if n and self._blocker is not None:
                slack = TANGENT_SLACK * shapely.distance(shapely.points(pts), self._blocker)
                if n > EXACT_CORNERS:
                    # a wide band passes nearly every pair: beyond this many
                    # corners, edges keep the pushed-out ring (a little longer)
                    slack = np.minimum(slack, TANGENT_SLACK_CAP_M)
                slack += 1e-6
            for i0 in range(0, max(n - 1, 0), _PAIR_BLOCK_ROWS):
                i, j = _pairs_from(i0, n)
                tangent = _tangent_at(
                    pts[i], pts[j], self._before[i], self._after[i], slack[i]
                ) & _tangent_at(pts[j], pts[i], self._before[j], self._after[j], slack[j])
                i, j = i[tangent], j[tangent]
                ok = self._visible_many(pts[i], pts[j])
                i, j = i[ok], j[ok]
                edges.append((i, j, np.hypot(*(pts[i] - pts[j]).T)))
            # each corner's edges in the order of the corner at the other end
            if edges:
                i, j, d = (np.concatenate(e) for e in zip(*edges, strict=True))
                src, dst, dist = np.concatenate([i, j]), np.concatenate([j, i]), np.tile(d, 2)
                order = np.lexsort((dst, src))
                bounds = np.searchsorted(src[order], np.arange(n + 1)).tolist()
                pairs = list(zip(dst[order].tolist(), dist[order].tolist(), strict=True))
                adj = [pairs[bounds[k] : bounds[k + 1]] for k in range(n)]
            self._adjacency = adj
        return self._adjacency

    @property
    def _csr(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:attr:`_adj` as compressed rows (row starts, corners, lengths), for
        the compiled search (:func:`_settle`)."""
        if self._csr_arrays is None:
            adj = self._adj
            indptr = np.zeros(len(adj) + 1, dtype=np.int64)
            indptr[1:] = np.cumsum([len(edges) for edges in adj])
            pairs = [e for edges in adj for e in edges]
            indices = np.fromiter((v for v, _ in pairs), np.int64, len(pairs))
            weights = np.fromiter((w for _, w in pairs), float, len(pairs))
            self._csr_arrays = (indptr, indices, weights)
        return self._csr_arrays

    def _inside(self, p: XY) -> bool:
        return self._blocker is not None and self._blocker.contains(Point(p))

    def _visible_many(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        if self._blocker is None or len(a) == 0:
            return np.ones(len(a), dtype=bool)
        visible = np.ones(len(a), dtype=bool)
        if self._core is not None:
            # a segment with a point well inside a zone enters it: no need to
            # ask GEOS whether it only touches (the costly test below)
            t = np.arange(1, _CORE_SAMPLES + 1) / (_CORE_SAMPLES + 1)
            d = b - a
            x = (a[:, :1] + d[:, :1] * t).ravel()
            y = (a[:, 1:] + d[:, 1:] * t).ravel()
            visible = ~shapely.contains_xy(self._core, x, y).reshape(len(a), -1).any(axis=1)
        rest = np.flatnonzero(visible)
        if len(rest) == 0:
            return visible
        segs = shapely.linestrings(np.stack([a[rest], b[rest]], axis=1))
        # each segment against the zones it meets; touching a zone's boundary
        # is fine, entering its interior is not
        # (the prepared zones asked first: the tree's predicate would test each
        # segment against a zone's every edge)
        seg_i, obs_i = self._tree.query(segs)
        if len(seg_i):
            obs, cand = self._obstacle_array[obs_i], segs[seg_i]
            hit = shapely.intersects(obs, cand)
            seg_i, obs, cand = seg_i[hit], obs[hit], cand[hit]
            seg_i = seg_i[~shapely.touches(obs, cand)]
        visible[rest[seg_i]] = False
        return visible

    def _node_visibility(self, p: XY, towards: bool) -> np.ndarray:
        """Which nodes see ``p`` (segments node -> p when ``towards``, else p ->
        node), kept per point: a transit's ends recur across queries."""
        key = (p, towards)
        vis = self._vis_cache.get(key)
        if vis is None:
            n = len(self.nodes)
            if n == 0:
                vis = np.zeros(0, dtype=bool)
            elif towards:
                vis = self._visible_many(self._pts, np.repeat([p], n, axis=0))
            else:
                vis = self._visible_many(np.repeat([p], n, axis=0), self._pts)
            self._vis_cache[key] = vis
        return vis

    def is_clear(self, a: XY, b: XY) -> bool:
        """True if the straight segment a-b stays out of every keep-out interior."""
        return bool(self._visible_many(np.array([a]), np.array([b]))[0])

    def blocked_by(self, p: XY) -> bool:
        """True if ``p`` lies inside a keep-out."""
        return self._inside(p)

    def shortest_path(self, a: XY, b: XY) -> list[XY]:
        """Shortest zone-free polyline from a to b (both ends included); each
        answer (or PlanningError) is kept per (a, b)."""
        key = ((float(a[0]), float(a[1])), (float(b[0]), float(b[1])))
        found = self._path_cache.get(key)
        if found is None:
            try:
                found = self._shortest_path(a, b)
            except PlanningError as exc:
                found = exc
            self._path_cache[key] = found
        if isinstance(found, PlanningError):
            raise PlanningError(found.cause, found.fix) from None
        return list(found)

    def _shortest_path(self, a: XY, b: XY) -> list[XY]:
        for name, p in (("start", a), ("end", b)):
            if self._inside(p):
                raise PlanningError(
                    f"transit {name} point ({p[0]:.0f}, {p[1]:.0f}) m lies inside a no-fly zone",
                    "move the point or shrink the zone's margin",
                )
        if self.is_clear(a, b):
            return [tuple(a), tuple(b)]
        search = self._search_from((float(a[0]), float(a[1])))
        to_b = self._node_visibility((float(b[0]), float(b[1])), towards=True)
        # the goal's last leg from the first corner (in the order Dijkstra
        # settles them) that gives it its shortest distance, the corners
        # settled as far as needed: what a search for this goal alone finds
        # (no corner settled later could shorten it, each being at least as
        # far from the start)
        best, last = math.inf, -1
        nodes, order, dist = self.nodes, search.order, search.dist
        seen = 0
        while True:
            for u in order[seen : search.settled].tolist():
                if to_b[u]:
                    nd = float(dist[u]) + math.dist(nodes[u], b)
                    if nd < best:
                        best, last = nd, u
            seen = search.settled
            search.settle_below(best)
            if search.settled == seen:
                break
        if last < 0:
            raise PlanningError(
                f"no zone-free transit from ({a[0]:.0f}, {a[1]:.0f}) to ({b[0]:.0f}, {b[1]:.0f}) m",
                "the no-fly zones close off the way; reduce their margins",
            )
        out = [tuple(b)]
        u = last
        while u >= 0:
            out.append(nodes[u])
            u = int(search.prev[u])
        out.append(tuple(a))
        return out[::-1]

    def _search_from(self, a: XY) -> _Dijkstra:
        """Dijkstra from ``a`` over the corners it sees and the graph's edges,
        kept per point and resumed as far as each end needs: a transit's
        start recurs with many ends."""
        search = self._searches.get(a)
        if search is None:
            from_a = self._node_visibility(a, towards=False)
            first = [(k, math.dist(a, self.nodes[k])) for k in np.flatnonzero(from_a).tolist()]
            search = self._searches[a] = _Dijkstra(self._csr, len(self.nodes), first)
        return search

    def corner_distances(self, start: np.ndarray, big: float) -> np.ndarray:
        """Shortest distances through the corners to every corner from
        sources at the distances ``start`` gives (per corner; ``big``: not a
        source, and what a corner no source reaches gets), by the compiled
        search."""
        first = [(int(u), float(start[u])) for u in np.flatnonzero(start < big)]
        search = _Dijkstra(self._csr, len(self.nodes), first)
        search.settle_below(math.inf)
        return np.minimum(search.dist, big)

    def distance_m(self, a: XY, b: XY) -> float:
        path = self.shortest_path(a, b)
        return float(LineString(path).length) if len(path) > 1 else 0.0


def _settle(indptr, indices, weights, dist, prev, done, order, heap_d, heap_v, counts, limit):
    """Dijkstra's loop over a graph in CSR form (``indptr``, ``indices``,
    ``weights``), resumed from its state (``dist``, ``prev``, ``done``, the
    corners settled so far in ``order``, a binary heap of (distance, corner)
    in ``heap_d``/``heap_v``; ``counts`` = [heap size, corners settled]):
    settles corners while the nearest unsettled one is nearer than ``limit``.
    The heap is ordered by (distance, corner), as Python's heapq orders those
    tuples, so the corners are settled in the same order (ties: the lower
    number first). Compiled by :func:`sarmission.tracking.compiled`."""
    size, m = counts[0], counts[1]
    while size > 0:
        d, u = heap_d[0], heap_v[0]
        if not done[u] and d >= limit:
            break
        # pop the top: the last entry sifted down from the root
        size -= 1
        if size > 0:
            ld, lv = heap_d[size], heap_v[size]
            i = 0
            while True:
                c = 2 * i + 1
                if c >= size:
                    break
                if c + 1 < size and (
                    heap_d[c + 1] < heap_d[c]
                    or (heap_d[c + 1] == heap_d[c] and heap_v[c + 1] < heap_v[c])
                ):
                    c += 1
                if heap_d[c] < ld or (heap_d[c] == ld and heap_v[c] < lv):
                    heap_d[i], heap_v[i] = heap_d[c], heap_v[c]
                    i = c
                else:
                    break
            heap_d[i], heap_v[i] = ld, lv
        if done[u]:
            continue  # an entry left behind by a shorter one
        done[u] = True
        order[m] = u
        m += 1
        for e in range(indptr[u], indptr[u + 1]):
            v = indices[e]
            nd = d + weights[e]
            if nd < dist[v]:
                dist[v] = nd
                prev[v] = u
                # push (nd, v), sifted up
                i = size
                size += 1
                while i > 0:
                    p = (i - 1) // 2
                    if nd < heap_d[p] or (nd == heap_d[p] and v < heap_v[p]):
                        heap_d[i], heap_v[i] = heap_d[p], heap_v[p]
                        i = p
                    else:
                        break
                heap_d[i], heap_v[i] = nd, v
    counts[0], counts[1] = size, m


class _Dijkstra:
    """A shortest-path search over a graph's corners from one start, settled
    in order of distance (ties: the lower number first) by the compiled
    :func:`_settle`, resumable: ``order[:settled]`` the corners settled so
    far, ``dist`` and ``prev`` (-1: the start) final for those."""

    def __init__(self, csr: tuple[np.ndarray, np.ndarray, np.ndarray], n: int, first) -> None:
        self.csr = csr
        self.dist = np.full(n, math.inf)
        self.prev = np.full(n, -1, dtype=np.int64)
        self.done = np.zeros(n, dtype=np.bool_)
        self.order = np.zeros(n, dtype=np.int64)
        cap = len(first) + len(csr[1]) + 1  # a push per start edge and per relaxed edge at most
        self.heap_d = np.empty(cap)
        self.heap_v = np.empty(cap, dtype=np.int64)
        self.counts = np.zeros(2, dtype=np.int64)
        heap: list[tuple[float, int]] = []
        for k, d in first:  # the start's edges to the corners it sees
            if d < self.dist[k]:
                self.dist[k] = d
                heapq.heappush(heap, (d, k))
        for i, (d, k) in enumerate(heap):  # a valid heap, laid out as heapq left it
            self.heap_d[i], self.heap_v[i] = d, k
        self.counts[0] = len(heap)

    @property
    def settled(self) -> int:
        return int(self.counts[1])

    def settle_below(self, limit: float) -> None:
        """Settle every corner nearer than ``limit`` (those settled before kept)."""
        compiled(_settle)(
            *self.csr, self.dist, self.prev, self.done, self.order,
            self.heap_d, self.heap_v, self.counts, float(limit),
        )  # fmt: skip


# --------------------------------------------------------------------------
# Flyable transits: the shortest visibility path made flyable at a turn radius.


@dataclass(frozen=True)
class _ArcVertices:
    """The vertices of the clearance strips of many arcs, flattened: each arc
    has ``n`` of them, every 5 degrees or closer, ends included."""

    arc: np.ndarray  # which arc each vertex is on
    k: np.ndarray  # its number on that arc, 0 .. n - 1
    n: np.ndarray  # per arc: how many vertices
    first: np.ndarray  # per arc: the index of its vertex 0
    px: np.ndarray  # the vertex on the arc itself, metres
    py: np.ndarray
    cx: np.ndarray  # the centre of its arc
    cy: np.ndarray
    grow: np.ndarray  # per vertex: the outer edge's radius over the arc's
    radius: np.ndarray  # per arc


def _arc_vertices(pieces: Sequence[Piece]) -> _ArcVertices:
    m = len(pieces)
    return _arc_vertices_of(
        np.fromiter((p.start.x_m for p in pieces), float, m),
        np.fromiter((p.start.y_m for p in pieces), float, m),
        np.fromiter((p.start.heading_rad for p in pieces), float, m),
        np.fromiter((p.length_m for p in pieces), float, m),
        np.fromiter((p.radius_m for p in pieces), float, m),
        np.fromiter((1.0 if p.kind == "L" else -1.0 for p in pieces), float, m),
    )


def _arc_vertices_of(
    x0: np.ndarray,
    y0: np.ndarray,
    h0: np.ndarray,
    length: np.ndarray,
    radius: np.ndarray,
    sign: np.ndarray,
) -> _ArcVertices:
    """:func:`_arc_vertices` of arcs given as arrays (start pose, length,
    radius, 1 for left or -1 for right)."""
    m = len(x0)
    turn = np.abs(length / radius)
    n = np.maximum(2, np.ceil(turn / math.radians(5.0)).astype(int) + 1)
    # the outer edge circumscribes the arc so the strip contains it
    grow = 1.0 / np.cos(turn / (n - 1) / 2.0)
    cx = x0 - sign * radius * np.sin(h0)
    cy = y0 + sign * radius * np.cos(h0)
    arc = np.repeat(np.arange(m), n)
    first = np.cumsum(n) - n
    k = np.arange(len(arc)) - first[arc]
    s = k * (length / (n - 1))[arc]  # as np.linspace: the last one exactly the length
    s[first + n - 1] = length
    sg, r, c_x, c_y = sign[arc], radius[arc], cx[arc], cy[arc]
    h = h0[arc] + sg * s / r
    px = c_x + sg * r * np.sin(h)
    py = c_y - sg * r * np.cos(h)
    return _ArcVertices(arc, k, n, first, px, py, c_x, c_y, grow[arc], radius)


def _arc_bands(v: _ArcVertices, inner_m: float) -> np.ndarray:
    """For each arc of ``v`` (:func:`_arc_vertices`), the strip between it and
    its concentric copy ``inner_m`` closer to the centre (a LineString along
    the arc when ``inner_m`` <= 0): where the polyline's chords and the
    aircraft's fillets may run. All arcs at once, one ring per arc.
    """
    if len(v.n) == 0:
        return np.empty(0, dtype=object)
    outer = np.stack([v.cx + (v.px - v.cx) * v.grow, v.cy + (v.py - v.cy) * v.grow], axis=1)
    if inner_m <= 0.0:
        return shapely.linestrings(outer, indices=v.arc)
    shrink = np.maximum(0.0, 1.0 - inner_m / v.radius)[v.arc]
    inner = np.stack([v.cx + (v.px - v.cx) * shrink, v.cy + (v.py - v.cy) * shrink], axis=1)
    # each ring: the outer edge forward, then the inner edge backward
    rev = (v.first + v.n - 1)[v.arc] - v.k
    ring_xy = np.concatenate([outer, inner[rev]])
    ring_id = np.concatenate([v.arc, v.arc])
    by_ring = np.argsort(ring_id, kind="stable")
    rings = shapely.linearrings(ring_xy[by_ring], indices=ring_id[by_ring])
    return shapely.polygons(rings)


_SIGN = {"L": 1.0, "R": -1.0, "S": 0.0}  # a piece's kind as the array functions take it


class PieceArrays(NamedTuple):
    """Pieces of many flights as the array functions take them, one entry per
    piece: the flight it belongs to (0 .. n_flights - 1), 1 (L), -1 (R) or 0
    (S), its start pose, length and radius (no Piece objects needed)."""

    owner: np.ndarray
    sign: np.ndarray
    x0: np.ndarray
    y0: np.ndarray
    h0: np.ndarray
    length: np.ndarray
    radius: np.ndarray


def _piece_arrays(flights: Sequence[Sequence[Piece]]) -> PieceArrays:
    """The pieces of ``flights`` as :class:`PieceArrays`."""
    pieces = [(i, p) for i, f in enumerate(flights) for p in f]
    m = len(pieces)
    return PieceArrays(
        np.fromiter((i for i, _ in pieces), int, m),
        np.fromiter((_SIGN[p.kind] for _, p in pieces), float, m),
        np.fromiter((p.start.x_m for _, p in pieces), float, m),
        np.fromiter((p.start.y_m for _, p in pieces), float, m),
        np.fromiter((p.start.heading_rad for _, p in pieces), float, m),
        np.fromiter((p.length_m for _, p in pieces), float, m),
        np.fromiter((p.radius_m for _, p in pieces), float, m),
    )


_FIRST_EVERY = 12  # surely_blocked_of tests every this many points before the rest
CORE_M = 0.05  # keep-outs shrunk by this much: points surely inside (Airspace._surely_blocked)


def _smallest_of_heap(heap: list, k: int) -> list:
    """The ``k`` smallest entries of the binary min-heap ``heap``, smallest
    first (what ``heapq.nsmallest(k, heap)`` gives), walking down from the
    root: O(k log k) however large the heap, where nsmallest reads all of it."""
    if not heap:
        return []
    out = []
    front = [(heap[0], 0)]
    while front and len(out) < k:
        item, i = heapq.heappop(front)
        out.append(item)
        for j in (2 * i + 1, 2 * i + 2):
            if j < len(heap):
                heapq.heappush(front, (heap[j], j))
    return out


class Airspace:
    """The keep-out zones of one scenario and the flyability questions about them.

    ``inner_margin_m`` is how far inside a planned arc the flown polyline may run
    (chord sagitta, and the fillets the aircraft flies at the polyline's
    corners); an arc is clear only if that whole strip is outside every keep-out.
    """

    def __init__(self, keep_outs: Sequence[Polygon], inner_margin_m: float = 0.0) -> None:
        self.keep_outs = [p for p in keep_outs if not p.is_empty]
        self.inner_margin_m = inner_margin_m
        merged = unary_union(self.keep_outs)
        self.union = None if merged.is_empty else merged
        if self.union is not None:
            shapely.prepare(self.union)
            self._bounds = self.union.bounds
        core = None if self.union is None else self.union.buffer(-CORE_M)
        self._core = None if core is None or core.is_empty else core
        if self._core is not None:
            shapely.prepare(self._core)
            self._core_bounds = self._core.bounds
        self._graphs: dict[float, TransitGraph] = {}
        self._escape_cache: dict[tuple[Pose, float, bool], bool] = {}
        self._dubins_cache: dict[tuple, DubinsPath | None] = {}
        self._pair_cache: dict[tuple[Pose, Pose, float], list] = {}  # see _pair_dubins
        self._transit_cache: dict[tuple, list[Piece] | PlanningError] = {}

    def graph(self, clearance_m: float) -> TransitGraph:
        key = round(clearance_m, 6)
        if key not in self._graphs:
            self._graphs[key] = TransitGraph(self.keep_outs, clearance_m)
        return self._graphs[key]

    def contains(self, xy: XY) -> bool:
        """True if ``xy`` is strictly inside a keep-out."""
        return self.union is not None and bool(self.union.contains(Point(xy)))

    def edge_headings(self, xy: XY, within_m: float) -> list[float]:
        """Headings (radians) along the nearest keep-out boundary, both ways, when
        ``xy`` is within ``within_m`` of it; else none. A pose that close to a
        zone can only leave (or be reached) nearly along its edge."""
        if self.union is None:
            return []
        p = Point(xy)
        if not shapely.dwithin(self.union, p, within_m):
            return []
        edge = self.union.boundary
        q = shapely.ops.nearest_points(edge, p)[0]
        dx, dy = xy[0] - q.x, xy[1] - q.y
        if math.hypot(dx, dy) > 1e-6:
            h = math.atan2(dy, dx) + math.pi / 2.0
        else:
            s = edge.project(p)
            a, b = edge.interpolate(s - 1.0), edge.interpolate(s + 1.0)
            h = math.atan2(b.y - a.y, b.x - a.x)
        return [h, h + math.pi]

    def segment_clear(self, a: XY, b: XY) -> bool:
        if self.union is None:
            return True
        if a == b:
            return not self.contains(a)
        line = LineString([a, b])
        if not self.union.intersects(line):
            return True
        return bool(line.intersection(self.union).length < 1e-6)

    def segments_clear(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """:meth:`segment_clear` for many segments a[i] -> b[i] (shape (n, 2)) at once."""
        a = np.asarray(a, dtype=float).reshape(-1, 2)
        b = np.asarray(b, dtype=float).reshape(-1, 2)
        out = np.ones(len(a), dtype=bool)
        if self.union is None or len(a) == 0:
            return out
        same = (a == b).all(axis=1)
        if same.any():
            out[same] = ~shapely.contains_xy(self.union, a[same, 0], a[same, 1])
        idx = np.nonzero(~same)[0]
        if len(idx):
            lines = shapely.linestrings(np.stack([a[idx], b[idx]], axis=1))
            hit = shapely.intersects(lines, self.union)
            if hit.any():
                inside = shapely.length(shapely.intersection(lines[hit], self.union))
                out[idx[hit]] = inside < 1e-6
        return out

    def pieces_clear(self, pieces: Sequence[Piece]) -> bool:
        """True if flying ``pieces`` (and the polyline drawn from them) stays out
        of every keep-out interior."""
        if self.union is None or not pieces:
            return True
        return bool(self.clear_of(1, _piece_arrays([pieces]))[0])

    def clear_of(self, n_flights: int, pieces: PieceArrays) -> np.ndarray:
        """:meth:`pieces_clear` of many flights at once, their pieces given as
        arrays: one bulk call per geometry operation instead of one per flight."""
        owner, sign, x0, y0, h0, length, radius = pieces
        out = np.ones(n_flights, dtype=bool)
        if self.union is None or len(owner) == 0:
            return out
        # every point of a piece lies within its length of its start
        near = self._near(x0, y0, length + self.inner_margin_m + 1.0)
        if not near.any():
            return out
        line = near & (sign == 0.0)
        if line.any():
            x, y, h, s = x0[line], y0[line], h0[line], length[line]
            segs = shapely.linestrings(
                np.stack(
                    [
                        np.stack([x, y], axis=1),
                        np.stack([x + s * np.cos(h), y + s * np.sin(h)], axis=1),
                    ],
                    axis=1,
                )
            )
            hit = shapely.intersects(segs, self.union)
            if hit.any():
                inside = shapely.length(shapely.intersection(segs[hit], self.union))
                out[owner[line][hit][inside >= 1e-6]] = False
        arc = near & (sign != 0.0)
        if arc.any():
            v = _arc_vertices_of(x0[arc], y0[arc], h0[arc], length[arc], radius[arc], sign[arc])
            bands = _arc_bands(v, self.inner_margin_m)
            hit = shapely.intersects(bands, self.union)
            if hit.any():
                inside = shapely.intersection(bands[hit], self.union)
                if self.inner_margin_m <= 0.0:
                    blocked = shapely.length(inside) >= 1e-6
                else:
                    blocked = shapely.area(inside) > 1e-6
                out[owner[arc][hit][blocked]] = False
        return out

    def surely_blocked(self, flights: Sequence[Sequence[Piece]]) -> np.ndarray:
        """For each flight (a list of pieces), True if a point well inside one
        of its straights or arcs' strips lies in the keep-outs shrunk by CORE_M:
        then :meth:`pieces_clear` would find an overlap far above its 1e-6
        threshold, so the flight is blocked without building its strips. False
        says nothing. All flights at once.

        Points used: on straights, every 50 m (at most 31), >= 1 mm from the ends
        (the overlap then is >= 1 mm long); on arcs, the strip's interior
        vertex angles, on the arc itself (inner margin > 0: a disc of radius
        >= 2 mm round the point lies in the strip, so the overlap is >= 1e-5
        m^2) or on the outer edge (inner margin <= 0, the strip is that line).
        """
        if self._core is None or not flights:
            return np.zeros(len(flights), dtype=bool)
        return self.surely_blocked_of(len(flights), _piece_arrays(flights))

    def surely_blocked_of(self, n_flights: int, pieces: PieceArrays) -> np.ndarray:
        """:meth:`surely_blocked` of pieces given as arrays."""
        owner, sign, x0, y0, h0, length, radius = pieces
        out = np.zeros(n_flights, dtype=bool)
        if self._core is None:
            return out
        xs, ys, owners = [], [], []
        line = sign == 0.0
        if line.any():
            length_s = length[line]
            n = np.clip(np.ceil(length_s / 50.0), 2, 32).astype(int)
            which = np.repeat(np.arange(len(length_s)), n - 1)
            k = np.arange(1, len(which) + 1) - np.repeat(np.cumsum(n - 1) - (n - 1), n - 1)
            s = length_s[which] * k / n[which]
            keep = (s >= 1e-3) & (length_s[which] - s >= 1e-3)
            at = which[keep]
            h = h0[line][at]
            xs.append(x0[line][at] + s[keep] * np.cos(h))
            ys.append(y0[line][at] + s[keep] * np.sin(h))
            owners.append(owner[line][at])
        arc = ~line
        if arc.any():
            v = _arc_vertices_of(x0[arc], y0[arc], h0[arc], length[arc], radius[arc], sign[arc])
            n = v.n[v.arc]
            step = 2.0 * np.arccos(np.minimum(1.0, 1.0 / v.grow))  # the vertex spacing
            r = v.radius[v.arc]
            inner = v.k > 0
            inner &= v.k < n - 1
            if self.inner_margin_m > 0.0:
                ends = np.minimum(v.k, n - 1 - v.k) * step
                ends = np.minimum(ends, 2.0 * math.pi - np.maximum(v.k, n - 1 - v.k) * step)
                room = np.minimum(
                    np.minimum(r * (1.0 - np.cos(step / 2.0)), self.inner_margin_m),
                    r * np.sin(np.minimum(ends, math.pi / 2.0)),
                )
                use = inner & (room > 2e-3)
                xs.append(v.px[use])
                ys.append(v.py[use])
            else:
                use = inner & (2.0 * r * v.grow * np.sin(step / 2.0) > 1e-3)
                xs.append((v.cx + (v.px - v.cx) * v.grow)[use])
                ys.append((v.cy + (v.py - v.cy) * v.grow)[use])
            owners.append(owner[arc][v.arc[use]])
        if not xs:
            return out
        x, y, owner = np.concatenate(xs), np.concatenate(ys), np.concatenate(owners)
        minx, miny, maxx, maxy = self._core_bounds
        box = np.flatnonzero((x >= minx) & (x <= maxx) & (y >= miny) & (y <= maxy))
        # every few points first: the flights they find blocked need no more
        for pick in (box[::_FIRST_EVERY], box):
            pick = pick[~out[owner[pick]]]
            if len(pick):
                out[owner[pick[shapely.contains_xy(self._core, x[pick], y[pick])]]] = True
        return out

    def _near(self, x: np.ndarray, y: np.ndarray, reach_m: np.ndarray) -> np.ndarray:
        """Which points (x, y) are within ``reach_m`` of a keep-out: a bounding
        box test first, GEOS only for the points it cannot rule out."""
        minx, miny, maxx, maxy = self._bounds
        dx = np.maximum(np.maximum(minx - x, x - maxx), 0.0)
        dy = np.maximum(np.maximum(miny - y, y - maxy), 0.0)
        out = np.hypot(dx, dy) <= reach_m
        if out.any():
            idx = np.nonzero(out)[0]
            out[idx] = shapely.dwithin(self.union, shapely.points(x[idx], y[idx]), reach_m[idx])
        return out

    def transit(
        self,
        start: Pose | XY,
        end: Pose | XY,
        radius_m: float,
        last_resort: bool = True,
    ) -> list[Piece]:
        """A curvature-bounded flight from ``start`` to ``end`` outside every
        keep-out (see :meth:`_transit`); each answer, or PlanningError, is kept
        per (start, end, radius, last_resort), so the path stage asks each
        question of a scenario once however many routes it flies."""
        key = (
            start if isinstance(start, Pose) else (float(start[0]), float(start[1])),
            end if isinstance(end, Pose) else (float(end[0]), float(end[1])),
            radius_m,
            last_resort,
        )
        found = self._transit_cache.get(key)
        if found is None:
            try:
                found = self._transit(start, end, radius_m, last_resort)
            except PlanningError as exc:
                found = exc
            self._transit_cache[key] = found
        if isinstance(found, PlanningError):
            raise PlanningError(found.cause, found.fix) from None
        return list(found)

    def _transit(
        self,
        start: Pose | XY,
        end: Pose | XY,
        radius_m: float,
        last_resort: bool = True,
    ) -> list[Piece]:
        """A curvature-bounded flight from ``start`` to ``end`` outside every keep-out.

        A ``Pose`` fixes the heading; a bare ``(x, y)`` leaves it free (the
        airport: take-off and landing direction are the mission stage's).
        Candidates: the shortest Dubins path that is clear (the answer when the
        straight line is clear), and the shortest visibility path around the
        keep-outs grown by a clearance, flown through its corners at the
        bisector heading with Dubins pieces between them, so the arcs bulge away
        from the zone instead of cutting into it. Clearances of r, r/2 and the
        inner margin are tried; the shortest flyable candidate is
        kept. When none is flyable and ``last_resort``, :meth:`roundabout`
        searches the wide berth. Raises PlanningError when nothing is flyable.
        """
        a_xy = start.xy if isinstance(start, Pose) else (float(start[0]), float(start[1]))
        b_xy = end.xy if isinstance(end, Pose) else (float(end[0]), float(end[1]))
        for name, p in (("start", a_xy), ("end", b_xy)):
            if self.contains(p):
                raise PlanningError(
                    f"transit {name} point ({p[0]:.0f}, {p[1]:.0f}) m lies inside a no-fly zone",
                    "move the point or shrink the zone's margin",
                )
        direct = self.best_dubins(
            _pose_options(start, b_xy), _pose_options(end, a_xy, arriving=True), radius_m
        )
        best: list[Piece] | None = None
        best_len = math.inf
        if direct is not None:
            best, best_len = direct.pieces(), direct.length_m
            if self.segment_clear(a_xy, b_xy):
                return best  # nothing in the way: the Dubins path is the answer
        routes, last_error = self._routes(a_xy, b_xy, radius_m)
        # a flight through the corners is at least as long as their polyline
        near = [(c, _polyline_m(c)) for c in routes]
        near = [(c, m) for c, m in near if m <= best_len + 1e-6]
        # each corner at its bisector heading (see _through_corners); the legs
        # of every polyline solved in one batch
        layered = [
            (m, self._layers(start, end, [(float(x), float(y)) for x, y in c], radius_m, False))
            for c, m in near
        ]
        self.prepare_pairs([p for _, layers in layered for p in _layer_pairs(layers, 0)], radius_m)
        for polyline_m, layers in layered:
            if polyline_m > best_len + 1e-6:
                continue
            pieces = self._fly_layers(layers, radius_m, max_skip=0)
            if pieces is not None and sum(p.length_m for p in pieces) < best_len:
                best, best_len = pieces, sum(p.length_m for p in pieces)
        if best is None and self._escapes(start, radius_m) and self._escapes(end, radius_m, True):
            # the wider the berth, the likelier the turns fit: first success wins
            for corners in reversed(routes):
                best = self._through_corners(start, end, corners, radius_m, full=True)
                if best is not None:
                    break
        if best is None and last_resort and last_error is None:
            found = self.roundabout(
                [(0.0, o) for o in self._end_options(start, b_xy, radius_m, True)],
                [(0.0, o) for o in self._end_options(end, a_xy, radius_m, False)],
                radius_m,
            )
            if found is not None:
                best = found[2]
        if best is None:
            if last_error is not None and self._unreachable(a_xy, b_xy):
                raise last_error
            raise PlanningError(
                f"no flyable transit at turn radius {radius_m:.0f} m from "
                f"({a_xy[0]:.0f}, {a_xy[1]:.0f}) to ({b_xy[0]:.0f}, {b_xy[1]:.0f}) m",
                "the no-fly zones leave too little room to turn; reduce the turn radius "
                "or the zone margins",
            )
        return best

    def _routes(
        self, a_xy: XY, b_xy: XY, radius_m: float
    ) -> tuple[list[list[XY]], PlanningError | None]:
        """The shortest visibility polylines from ``a_xy`` to ``b_xy`` round the
        keep-outs grown by r, r/2 and the inner margin (each plus a metre), and
        the error of the last growth that has none."""
        growths = sorted(
            {
                radius_m + self.inner_margin_m + 1.0,
                0.5 * radius_m + self.inner_margin_m + 1.0,
                self.inner_margin_m + 1.0,
            }
        )
        last_error: PlanningError | None = None
        routes: list[list[XY]] = []
        for growth in growths:
            try:
                routes.append(self.graph(growth).shortest_path(a_xy, b_xy))
            except PlanningError as exc:
                last_error = exc
        return routes, last_error

    def prepare_transits(self, queries: Sequence[tuple[Pose, Pose]], radius_m: float) -> None:
        """Solve in one batch the Dubins pairs :meth:`transit` asks about first
        for each pose pair of ``queries``: its direct flight and the legs of
        its flights through the corners of the visibility polylines (the
        per-call cost of the bulk geometry is what a query at a time pays)."""
        pairs: list[tuple[Pose, Pose]] = []
        around: dict[tuple[XY, XY], list[list[XY]]] = {}  # the polylines, per end points
        cache = self._transit_cache
        for start, end in dict.fromkeys(queries):
            if (start, end, radius_m, False) in cache or (start, end, radius_m, True) in cache:
                continue  # answered already
            a, b = start.xy, end.xy
            pairs.append((start, end))
            if (a, b) not in around:
                blocked = not (self.contains(a) or self.contains(b) or self.segment_clear(a, b))
                around[(a, b)] = self._routes(a, b, radius_m)[0] if blocked else []
            for c in around[(a, b)]:
                pts = [(float(x), float(y)) for x, y in c]
                pairs += _layer_pairs(self._layers(start, end, pts, radius_m, False), 0)
        self.prepare_pairs(pairs, radius_m)

    def _end_options(
        self, p: Pose | XY, other: XY, radius_m: float, at_start: bool
    ) -> list[_Option]:
        """Ways to leave (``at_start``) or reach an end of a transit: a fixed pose
        itself and moved along its heading by a clear straight; a free point at
        every 22.5 degrees."""
        if isinstance(p, Pose):
            return [_Option(p), *self._lead_options(p, radius_m, at_start)]
        return [_Option(q) for q in _pose_options(p, other, arriving=not at_start)]

    def roundabout(
        self,
        starts: Sequence[tuple[float, _Option]],
        ends: Sequence[tuple[float, _Option]],
        radius_m: float,
    ) -> tuple[int, int, list[Piece]] | None:
        """Last resort: the shortest flight from one of ``starts`` to one of
        ``ends`` (each with a cost of its own, in metres) through the convex
        corners of the keep-outs grown by 2 r and by 3 r, passed at any of 16
        headings, every leg a Dubins path checked by :meth:`pieces_clear`.

        The berth leaves room for a full turn at every corner, so this finds a
        way where the tighter searches of :meth:`transit` do not; it is slower
        (lazy A*: a leg's Dubins path is computed only when its straight-line
        bound is the best candidate; corners closer than r to one kept are
        dropped, and the search gives up after 4000 legs). Returns (start
        index, end index, pieces) or None.
        """
        if not starts or not ends:
            return None
        corners: list[XY] = []
        for f in (2.0, 3.0):
            g = self.graph(f * radius_m + self.inner_margin_m + 1.0)
            # a round zone has a corner every few metres: one every r will do
            for c in g.nodes:
                if all(math.dist(c, k) >= radius_m for k in corners):
                    corners.append(c)
        budget = 4000  # Dubins legs flown before giving up: the search stays bounded
        headings = [k * math.pi / 8.0 for k in range(16)]
        states: list[Pose] = [o.pose for _, o in starts]
        n_start = len(states)
        states += [Pose(x, y, h) for x, y in corners for h in headings]
        n_mid = len(states)
        states += [o.pose for _, o in ends]
        goal_xy = np.asarray([states[k].xy for k in range(n_mid, len(states))])
        xy = np.asarray([q.xy for q in states])
        # each state's bound: the straight distance to the nearest goal, or an
        # end's own cost (what the search adds on reaching it); ``heur`` is the
        # bound a state's cost is ranked with (an end's cost already holds its own)
        bounds = np.empty(len(states))
        bounds[:n_mid] = np.hypot(
            goal_xy[None, :, 0] - xy[:n_mid, None, 0], goal_xy[None, :, 1] - xy[:n_mid, None, 1]
        ).min(axis=1)
        bounds[n_mid:] = [c for c, _ in ends]
        heur = bounds.copy()
        heur[n_mid:] = 0.0
        cost = np.full(len(states), math.inf)  # the best cost found to each state
        done = np.zeros(len(states), dtype=bool)  # states whose cost is final
        back: dict[int, tuple[int, list[Piece]]] = {}
        heap: list[tuple[float, int, int, int]] = []  # (f, tie, state, from or -1 if real)
        tie = 0
        for k, (c, o) in enumerate(starts):
            c += sum(p.length_m for p in o.before)
            if c < cost[k]:
                cost[k] = c
                heapq.heappush(heap, (float(c + heur[k]), tie, k, -1))
                tie += 1
        while heap:
            f, _, v, u = heapq.heappop(heap)
            if u >= 0:  # a tentative leg u -> v: fly it now
                if done[v]:
                    continue
                budget -= 1
                if budget < 0:
                    return None
                if (states[u], states[v], radius_m) not in self._pair_cache:
                    # this leg and the next ones in line solved in one batch
                    # (the same legs flown, in the same order)
                    ahead = _smallest_of_heap(heap, ROUNDABOUT_BATCH)
                    self.prepare_pairs(
                        [(states[u], states[v])]
                        + [
                            (states[a], states[b]) for _, _, b, a in ahead if a >= 0 and not done[b]
                        ],
                        radius_m,
                    )
                path = self.best_dubins([states[u]], [states[v]], radius_m)
                if path is None:
                    continue
                c = float(cost[u]) + path.length_m
                if v >= n_mid:
                    c += ends[v - n_mid][0] + sum(p.length_m for p in ends[v - n_mid][1].after)
                if c < cost[v]:
                    cost[v] = c
                    back[v] = (u, path.pieces())
                    heapq.heappush(heap, (float(c + heur[v]), tie, v, -1))
                    tie += 1
                continue
            if done[v] or f > cost[v] + heur[v] + 1e-9:
                continue
            done[v] = True
            if v >= n_mid:
                out = list(ends[v - n_mid][1].after)
                k = v
                while k in back:
                    k, pieces = back[k]
                    out[:0] = pieces
                out[:0] = starts[k][1].before
                return k, v - n_mid, out
            # every state not done, elsewhere, whose estimate through v beats its own
            here = xy[v]
            rest = xy[n_start:]
            est = cost[v] + np.hypot(rest[:, 0] - here[0], rest[:, 1] - here[1]) + bounds[n_start:]
            push = (
                ~done[n_start:]
                & ((rest[:, 0] != here[0]) | (rest[:, 1] != here[1]))
                & (est < cost[n_start:] + heur[n_start:])
            )
            for i in np.flatnonzero(push):
                heapq.heappush(heap, (float(est[i]), tie, n_start + int(i), v))
                tie += 1
        return None

    def _unreachable(self, a: XY, b: XY) -> bool:
        try:
            self.graph(self.inner_margin_m + 1.0).shortest_path(a, b)
        except PlanningError:
            return True
        return False

    def best_dubins(
        self, starts: Sequence[Pose], ends: Sequence[Pose], radius_m: float
    ) -> DubinsPath | None:
        """The shortest clear Dubins path from any of ``starts`` to any of ``ends``
        (the first such pair on a tie). Answers are kept per query."""
        key = (tuple(starts), tuple(ends), radius_m)
        if key in self._dubins_cache:
            return self._dubins_cache[key]
        if len(starts) * len(ends) > 1:
            self.prepare_pairs([(s, e) for s in starts for e in ends], radius_m)
        best: DubinsPath | None = None
        for s in starts:
            for e in ends:
                path = self._pair_dubins(
                    s, e, radius_m, math.inf if best is None else best.length_m
                )
                if path is not None:
                    best = path
        self._dubins_cache[key] = best
        return best

    def prepare_pairs(self, pairs: Sequence[tuple[Pose, Pose]], radius_m: float) -> None:
        """Solve the Dubins words of every pose pair not seen yet and find which
        are surely blocked, all pairs in one :meth:`surely_blocked` call (the
        per-call cost of the bulk geometry is what a pair at a time pays)."""
        new = [(a, b) for a, b in dict.fromkeys(pairs) if (a, b, radius_m) not in self._pair_cache]
        if not new:
            return
        batch = dubins_paths_many(new, radius_m)
        words = batch.paths()
        number, sign, x, y, h, length = batch.pieces()
        surely = self.surely_blocked_of(
            len(batch.pair),
            PieceArrays(number, sign, x, y, h, length, np.full(len(number), radius_m)),
        )
        # each pair's shortest word not surely blocked is the one a query asks
        # about first: check them all in one batch, and keep what is found;
        # where it is blocked after all, the next word in another batch, until
        # each pair has its shortest clear word or none
        pending: list[tuple[list, int]] = []  # (cache entry, its first word's number)
        at = 0
        for (a, b), paths in zip(new, words, strict=True):
            entry = [paths, 0, None, surely[at : at + len(paths)]]
            self._pair_cache[(a, b, radius_m)] = entry
            pending.append((entry, at))
            at += len(paths)
        while pending:
            asked = []
            for entry, at in pending:
                free = np.flatnonzero(~entry[3])
                if len(free):
                    asked.append((entry, at, int(free[0])))
            if not asked:
                break
            wanted = np.fromiter((at + k for _, at, k in asked), int, len(asked))
            mine = np.isin(number, wanted)
            clear = self.clear_of(
                len(asked),
                PieceArrays(
                    np.searchsorted(wanted, number[mine]),
                    sign[mine],
                    x[mine],
                    y[mine],
                    h[mine],
                    length[mine],
                    np.full(int(mine.sum()), radius_m),
                ),
            )
            pending = []
            for (entry, at, k), ok in zip(asked, clear.tolist(), strict=True):
                if ok:  # the shortest clear word: the answer to every query of the pair
                    entry[1], entry[2] = k, entry[0][k]
                else:  # blocked after all: the queries go on to the next word
                    entry[3][k] = True
                    pending.append((entry, at))

    def _pair_dubins(
        self, start: Pose, end: Pose, radius_m: float, below_m: float
    ) -> DubinsPath | None:
        """The shortest clear Dubins path from ``start`` to ``end`` if it is
        shorter than ``below_m``, else None. Per pose pair, the words are
        solved once and each is checked for clearance at most once, in order
        of length, only as far as a query's bound needs."""
        key = (start, end, radius_m)
        entry = self._pair_cache.get(key)
        if entry is None:  # [words by length, how many are known blocked, the clear one, blocked]
            self.prepare_pairs([(start, end)], radius_m)
            entry = self._pair_cache[key]
        paths, checked, clear, surely = entry
        if clear is not None:
            return clear if clear.length_m < below_m else None
        for k in range(checked, len(paths)):
            path = paths[k]
            if path.length_m >= below_m:
                return None
            if not surely[k] and self.pieces_clear(path.pieces()):
                entry[2] = path
                return path
            entry[1] = k + 1
        return None

    def _through_corners(
        self, start: Pose | XY, end: Pose | XY, corners: list[XY], radius_m: float, full: bool
    ) -> list[Piece] | None:
        """Fly the visibility polyline ``corners`` with Dubins pieces.

        Not ``full``: each corner at its bisector heading, one piece per leg
        (cheap, and the answer in open water). ``full``: the chain is searched as
        a layered graph: every corner may be passed at the
        bisector or along either of its two legs (tangent to the zone), up to
        two corners may be cut, and a fixed start (end) pose may first fly (last
        fly) a straight along its heading, so that a pose aimed at a zone close
        by can get clear of it before turning.
        """
        pts = [(float(c[0]), float(c[1])) for c in corners]
        layers = self._layers(start, end, pts, radius_m, full)
        return self._fly_layers(layers, radius_m, max_skip=2 if full else 0)

    def _escapes(self, p: Pose | XY, radius_m: float, arriving: bool = False) -> bool:
        """False if every short flight out of (arriving: into) pose ``p`` enters a
        keep-out: a straight of 2 r, or a straight of 0, r/2 or r and a quarter
        turn either way. Such a pose is not worth a full search."""
        if not isinstance(p, Pose) or self.union is None:
            return True
        key = (p, round(radius_m, 6), arriving)
        if key not in self._escape_cache:
            q = Pose(p.x_m, p.y_m, p.heading_rad + math.pi) if arriving else p
            probes = [[Piece(q, "S", 2.0 * radius_m)]]
            for f in (0.0, 0.5, 1.0):
                for kind in "LR":
                    first = [Piece(q, "S", f * radius_m)] if f else []
                    turn_start = first[0].end() if first else q
                    probes.append(
                        first + [Piece(turn_start, kind, 0.5 * math.pi * radius_m, radius_m)]
                    )
            # all probes in one batch
            self._escape_cache[key] = bool(self.clear_of(len(probes), _piece_arrays(probes)).any())
        return self._escape_cache[key]

    def _layers(
        self, start: Pose | XY, end: Pose | XY, pts: list[XY], radius_m: float, full: bool
    ) -> list[list[_Option]]:
        def heading(u: XY, v: XY) -> float:
            return math.atan2(v[1] - u[1], v[0] - u[0])

        layers: list[list[_Option]] = []
        for i in range(1, len(pts) - 1):
            h_in, h_out = heading(pts[i - 1], pts[i]), heading(pts[i], pts[i + 1])
            bis = h_in + 0.5 * wrap_pi(h_out - h_in)
            hs = [bis, h_in, h_out] if full else [bis]
            layers.append([_Option(Pose(*pts[i], h)) for h in hs])
        for at_start in (True, False):
            p = start if at_start else end
            if isinstance(p, Pose):
                opts = [_Option(p)]
                if full:
                    opts += self._lead_options(p, radius_m, at_start)
            else:
                h0 = heading(pts[0], pts[1]) if at_start else heading(pts[-2], pts[-1])
                hs = [h0]
                if full:
                    hs += [h0 + k * math.pi / 8.0 for k in range(1, 16)]
                    hs += self.edge_headings(pts[0] if at_start else pts[-1], 2.0 * radius_m)
                xy = pts[0] if at_start else pts[-1]
                opts = [_Option(Pose(*xy, h)) for h in hs]
            if at_start:
                layers.insert(0, opts)
            else:
                layers.append(opts)
        return layers

    def _lead_options(self, pose: Pose, radius_m: float, at_start: bool) -> list[_Option]:
        """``pose`` moved along its heading by a straight (forward from a start,
        backward to an end), where that straight is clear."""
        out = []
        for f in (0.25, 0.5, 1.0, 2.0):
            length = f * radius_m
            if at_start:
                piece = Piece(pose, "S", length)
                moved = piece.end()
            else:
                h = pose.heading_rad
                moved = Pose(pose.x_m - length * math.cos(h), pose.y_m - length * math.sin(h), h)
                piece = Piece(moved, "S", length)
            if not self.segment_clear(piece.start.xy, piece.end().xy):
                break
            if at_start:
                out.append(_Option(moved, before=(piece,)))
            else:
                out.append(_Option(moved, after=(piece,)))
        return out

    def _fly_layers(
        self, layers: list[list[_Option]], radius_m: float, max_skip: int
    ) -> list[Piece] | None:
        """Shortest clear flight through one option of the first layer, options
        of the middle layers (skipping at most ``max_skip`` in a row) and one of
        the last."""
        n = len(layers)
        inf = math.inf
        cost = [[inf] * len(layer) for layer in layers]
        back: list[list[tuple[int, int, list[Piece]] | None]] = [
            [None] * len(layer) for layer in layers
        ]
        for k, opt in enumerate(layers[0]):
            cost[0][k] = sum(p.length_m for p in opt.before)
        # every pair the search may fly, solved in one batch (the bulk
        # geometry's per-call cost is what a layer at a time pays)
        self.prepare_pairs(_layer_pairs(layers, max_skip), radius_m)
        for j in range(1, n):
            for k, opt in enumerate(layers[j]):
                for i in range(max(0, j - 1 - max_skip), j):
                    for m, prev in enumerate(layers[i]):
                        if cost[i][m] == inf:
                            continue
                        floor = cost[i][m] + math.dist(prev.pose.xy, opt.pose.xy)
                        if floor >= cost[j][k]:
                            continue
                        path = self.best_dubins([prev.pose], [opt.pose], radius_m)
                        if path is None:
                            continue
                        total = cost[i][m] + path.length_m
                        if total < cost[j][k]:
                            cost[j][k] = total
                            back[j][k] = (i, m, path.pieces())
        ends = [
            (cost[n - 1][k] + sum(p.length_m for p in opt.after), k)
            for k, opt in enumerate(layers[n - 1])
        ]
        total, k = min(ends, default=(inf, -1))
        if total == inf:
            return None
        out: list[Piece] = list(layers[n - 1][k].after)
        j = n - 1
        while back[j][k] is not None:
            i, m, pieces = back[j][k]
            out[:0] = pieces
            j, k = i, m
        out[:0] = layers[j][k].before
        return out


@dataclass(frozen=True)
class _Option:
    """A pose a transit may pass, with the straight flown before it (from a
    fixed start) or after it (to a fixed end)."""

    pose: Pose
    before: tuple[Piece, ...] = ()
    after: tuple[Piece, ...] = ()


def _layer_pairs(layers: list[list[_Option]], max_skip: int) -> list[tuple[Pose, Pose]]:
    """The pose pairs :meth:`Airspace._fly_layers` may join: each option to
    every option of the next 1 + ``max_skip`` layers."""
    return [
        (prev.pose, opt.pose)
        for j in range(1, len(layers))
        for i in range(max(0, j - 1 - max_skip), j)
        for prev in layers[i]
        for opt in layers[j]
    ]


def _pose_options(p: Pose | XY, other: XY, arriving: bool = False) -> list[Pose]:
    """``p`` itself if it is a pose, else ``p`` with a choice of headings: straight
    to (or, arriving, straight from) ``other``, then every 22.5 degrees."""
    if isinstance(p, Pose):
        return [p]
    x, y = float(p[0]), float(p[1])
    dx, dy = (x - other[0], y - other[1]) if arriving else (other[0] - x, other[1] - y)
    h0 = math.atan2(dy, dx) if (dx or dy) else 0.0
    return [Pose(x, y, h0 + k * math.pi / 8.0) for k in range(16)]


def _polyline_m(pts: Sequence[XY]) -> float:
    """Length of the polyline through ``pts``, metres."""
    return sum(math.dist(a, b) for a, b in zip(pts[:-1], pts[1:], strict=False))
