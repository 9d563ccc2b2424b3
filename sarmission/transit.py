"""Shortest flight between two points around keep-out zones.

A visibility graph over the convex corners of the (merged) keep-out polygons,
searched with Dijkstra. Corners are pushed out by a small clearance so that a
path touching a corner stays strictly outside the zone; every edge is checked
against the keep-out polygons themselves. The graph among corners is built once
per set of zones and reused for every query.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon
from shapely.ops import unary_union

from sarmission.errors import PlanningError

XY = tuple[float, float]


def _convex_corners(poly: Polygon, clearance_m: float) -> list[XY]:
    """Corners of ``poly``'s outer ring where the free space can wrap round it."""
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
    return [(float(x), float(y)) for (x, y), c in zip(ring, cross) if c > 0]


class TransitGraph:
    """Reusable shortest-path oracle for one set of keep-out polygons (metres)."""

    def __init__(self, keep_outs: Sequence[Polygon], clearance_m: float = 1.0) -> None:
        self.clearance_m = clearance_m
        merged = unary_union([p for p in keep_outs if not p.is_empty])
        self.obstacles = [] if merged.is_empty else list(getattr(merged, "geoms", [merged]))
        self._blocker = merged if not merged.is_empty else None
        if self._blocker is not None:
            shapely.prepare(self._blocker)
        self.nodes: list[XY] = []
        for poly in self.obstacles:
            self.nodes.extend(
                c for c in _convex_corners(poly, clearance_m) if not self._inside(c)
            )
        n = len(self.nodes)
        self._adj: list[list[tuple[int, float]]] = [[] for _ in range(n)]
        if n > 1:
            i, j = np.triu_indices(n, k=1)
            pts = np.asarray(self.nodes)
            ok = self._visible_many(pts[i], pts[j])
            d = np.hypot(*(pts[i] - pts[j]).T)
            for a, b, dist in zip(i[ok], j[ok], d[ok]):
                self._adj[a].append((int(b), float(dist)))
                self._adj[b].append((int(a), float(dist)))

    def _inside(self, p: XY) -> bool:
        return self._blocker is not None and self._blocker.contains(Point(p))

    def _visible_many(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        if self._blocker is None or len(a) == 0:
            return np.ones(len(a), dtype=bool)
        segs = shapely.linestrings(np.stack([a, b], axis=1))
        # touching a zone's boundary is fine, entering its interior is not
        crossing = shapely.intersects(segs, self._blocker) & ~shapely.touches(segs, self._blocker)
        return ~crossing

    def is_clear(self, a: XY, b: XY) -> bool:
        """True if the straight segment a-b stays out of every keep-out interior."""
        return bool(self._visible_many(np.array([a]), np.array([b]))[0])

    def blocked_by(self, p: XY) -> bool:
        """True if ``p`` lies inside a keep-out."""
        return self._inside(p)

    def shortest_path(self, a: XY, b: XY) -> list[XY]:
        """Shortest zone-free polyline from a to b (both ends included)."""
        for name, p in (("start", a), ("end", b)):
            if self._inside(p):
                raise PlanningError(
                    f"transit {name} point ({p[0]:.0f}, {p[1]:.0f}) m lies inside a no-fly zone",
                    "move the point or shrink the zone's margin",
                )
        if self.is_clear(a, b):
            return [tuple(a), tuple(b)]
        n = len(self.nodes)
        pts = np.asarray(self.nodes) if n else np.zeros((0, 2))
        from_a = self._visible_many(np.repeat([a], n, axis=0), pts) if n else np.array([], bool)
        to_b = self._visible_many(pts, np.repeat([b], n, axis=0)) if n else np.array([], bool)
        start, goal = n, n + 1
        dist = {start: 0.0}
        prev: dict[int, int] = {}
        heap = [(0.0, start)]
        done: set[int] = set()
        while heap:
            d, u = heapq.heappop(heap)
            if u in done:
                continue
            done.add(u)
            if u == goal:
                break
            if u == start:
                edges = [(int(k), math.dist(a, self.nodes[k])) for k in np.nonzero(from_a)[0]]
            else:
                edges = list(self._adj[u])
                if to_b[u]:
                    edges.append((goal, math.dist(self.nodes[u], b)))
            for v, w in edges:
                nd = d + w
                if nd < dist.get(v, math.inf):
                    dist[v] = nd
                    prev[v] = u
                    heapq.heappush(heap, (nd, v))
        if goal not in dist:
            raise PlanningError(
                f"no zone-free transit from ({a[0]:.0f}, {a[1]:.0f}) to ({b[0]:.0f}, {b[1]:.0f}) m",
                "the no-fly zones close off the way; reduce their margins",
            )
        out = [tuple(b)]
        u = goal
        while u != start:
            u = prev[u]
            out.append(tuple(a) if u == start else self.nodes[u])
        return out[::-1]

    def distance_m(self, a: XY, b: XY) -> float:
        path = self.shortest_path(a, b)
        return float(LineString(path).length) if len(path) > 1 else 0.0
