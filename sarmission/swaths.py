"""Search lanes in continuous space: decomposition, sweep angle, spacing, clipping.

Takes the searchable region (area minus keep-outs, local metres) and returns
straight lanes (:class:`Swath`) whose r_s buffers cover it.

Spacing (why the edges are covered): a part is swept at angle theta in strips
of equal width d = H / n, n = ceil(H / 2 r_s), H the part's extent across the
lanes. Each lane runs along its strip's centre line, so every point of the
strip is within d / 2 <= r_s of the line across it, and the first and last
lanes lie d / 2 <= r_s from the part's edge. Along the lane, the lane spans the
strip's part of the region shortened by e = sqrt(r_s^2 - (d / 2)^2) at each
end: a point beyond the lane's end by at most e and within d / 2 across is
within r_s of the end point. Lanes are then cut where they would enter a
keep-out, and pulled back from keep-outs that leave no room for a turn; what
that leaves unswept is swept again by :func:`mop_up` lanes along it.

Decomposition: :func:`boustrophedon` cuts the region into cells that a family
of parallel lines crosses in one interval each (slabs between the region's
vertex heights, merged where one slab's piece meets exactly one piece of the
next); each cell then gets its own sweep angle (:func:`best_angle`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
import shapely.ops
from shapely import affinity
from shapely.geometry import LineString, MultiPolygon, Polygon, box
from shapely.geometry.base import BaseGeometry
from shapely.ops import unary_union

XY = tuple[float, float]


@dataclass(frozen=True)
class Swath:
    """One lane: flown straight from ``a`` to ``b`` or back (local metres)."""

    a: XY
    b: XY
    part: int  # which part of the decomposition it sweeps
    row: int  # its strip within the part, counted across the lanes
    spacing_m: float = 0.0  # distance to the neighbouring lanes of its part
    # where it leaves its line to pass a zone and comes back to it, (leave,
    # rejoin) in order from a to b: flown round the zone between (a row's
    # pieces that a zone cut apart, joined; see sweep.rows_passing_zones)
    gaps: tuple[tuple[XY, XY], ...] = ()

    @property
    def length_m(self) -> float:
        return math.dist(self.a, self.b)

    def line(self) -> BaseGeometry:
        """Its line from a to b (a point for a one-point lane), gaps and all."""
        return LineString([self.a, self.b]) if self.a != self.b else shapely.points(self.a)

    def straights(self) -> list[tuple[XY, XY]]:
        """Its straight pieces from a to b (one without gaps)."""
        pts = [self.a, *(p for g in self.gaps for p in g), self.b]
        return [(pts[k], pts[k + 1]) for k in range(0, len(pts), 2)]


def polygons(geom: BaseGeometry) -> list[Polygon]:
    """The non-empty polygons of any geometry."""
    if geom.is_empty:
        return []
    if isinstance(geom, Polygon):
        return [geom]
    if isinstance(geom, MultiPolygon):
        return [g for g in geom.geoms if not g.is_empty]
    if hasattr(geom, "geoms"):
        return [p for g in geom.geoms for p in polygons(g)]
    return []


def candidate_angles(poly: BaseGeometry, n_even: int = 12) -> list[float]:
    """Sweep angles (radians, 0..pi) worth trying: the edges of the part's
    minimum rotated rectangle, its longest edges, and every 180 / n_even degrees."""
    out = [k * math.pi / n_even for k in range(n_even)]
    mrr = poly.minimum_rotated_rectangle
    if isinstance(mrr, Polygon):
        c = np.asarray(mrr.exterior.coords)
        for p, q in zip(c[:2], c[1:3], strict=False):
            out.append(math.atan2(q[1] - p[1], q[0] - p[0]) % math.pi)
    edges = []
    for ring in [poly.exterior] if isinstance(poly, Polygon) else []:
        c = np.asarray(ring.coords)
        d = np.diff(c, axis=0)
        lengths = np.hypot(d[:, 0], d[:, 1])
        for k in np.argsort(lengths)[::-1][:4]:
            edges.append(math.atan2(d[k, 1], d[k, 0]) % math.pi)
    out += edges
    uniq: list[float] = []
    for a in out:
        if all(abs(math.remainder(a - b, math.pi)) > 1e-3 for b in uniq):
            uniq.append(a)
    return uniq


def strip_lanes(
    poly: BaseGeometry,
    angle_rad: float,
    r_s: float,
    part: int,
    prices: tuple[float, float, float] | None = None,
) -> list[Swath]:
    """Lanes at ``angle_rad`` (CCW from east) covering ``poly`` (see the module doc).

    With ``prices`` = (turn radius m, missed m^2, re-searched m^2 in metres of
    flight each), one lane fewer is taken where the gaps it leaves between the
    sweeps cost less than the lane and the overlap it saves (a part a little
    wider than a whole number of sweep widths)."""
    key = (shapely.to_wkb(poly), float(angle_rad).hex())  # -0.0 is not 0.0
    rot = _kept(
        _TURNED, key, lambda: affinity.rotate(poly, -angle_rad, origin=(0.0, 0.0), use_radians=True)
    )
    if rot.is_empty or rot.area <= 0.0:
        return []
    n = max(1, math.ceil((rot.bounds[3] - rot.bounds[1]) / (2.0 * r_s) - 1e-9))
    best = _kept(_STRIPS, (*key, r_s, part, n), lambda: _strips(rot, angle_rad, r_s, part, n))
    if prices is None or n == 1:
        return list(best)
    radius_m, missed_m, research_m = prices

    def cost(lanes: list[Swath], k: int) -> float:
        d = lanes[0].spacing_m
        gap = max(0.0, d - 2.0 * r_s) / d
        overlap = max(0.0, 2.0 * r_s - d) * (k - 1) / (k * d)
        return lanes_cost_m(lanes, radius_m) + rot.area * (missed_m * gap + research_m * overlap)

    fewer = _kept(
        _STRIPS, (*key, r_s, part, n - 1), lambda: _strips(rot, angle_rad, r_s, part, n - 1)
    )
    if fewer and cost(fewer, n - 1) < cost(best, n):
        return list(fewer)
    return list(best)


# The parts turned and cut into strips, kept per exact input: a planner asks for
# the same part at the same angles for each of its lane sets, and again for
# every arc setting it is planned at (the strips do not depend on the turns)
KEPT_STRIPS = 1024  # entries per store (a UAV case of 300 cells: about 100 per arc setting)
_TURNED: dict[tuple, BaseGeometry] = {}
_STRIPS: dict[tuple, tuple[Swath, ...]] = {}


def _kept(store: dict, key: tuple, make):
    found = store.get(key)
    if found is None:
        found = make()
        if isinstance(found, list):
            found = tuple(found)
        while len(store) >= KEPT_STRIPS:
            del store[next(iter(store))]
        store[key] = found
    return found


def _strips(rot: BaseGeometry, angle_rad: float, r_s: float, part: int, n: int) -> list[Swath]:
    """``n`` lanes along equal strips of ``rot`` (the part turned by -angle)."""
    minx, miny, maxx, maxy = rot.bounds
    height = maxy - miny
    d = height / n
    e = math.sqrt(max(0.0, r_s * r_s - 0.25 * d * d))
    k = np.arange(n)
    strips = shapely.box(minx - 1.0, miny + k * d, maxx + 1.0, miny + (k + 1) * d)
    pieces = shapely.intersection(strips, rot)
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    out: list[Swath] = []
    for k, piece in enumerate(pieces):
        spans = sorted((g.bounds[0], g.bounds[2]) for g in polygons(piece) if g.area > 0.0)
        merged: list[list[float]] = []
        for lo, hi in spans:  # pieces of one strip whose lanes would overlap: one lane
            if merged and lo - e <= merged[-1][1] + e:
                merged[-1][1] = max(merged[-1][1], hi)
            else:
                merged.append([lo, hi])
        y = miny + (k + 0.5) * d
        for lo, hi in merged:
            x0, x1 = lo + e, hi - e
            if x0 > x1:
                x0 = x1 = 0.5 * (lo + hi)
            a = (x0 * c - y * s, x0 * s + y * c)
            b = (x1 * c - y * s, x1 * s + y * c)
            out.append(Swath(a, b, part, k, d))
    return out


def turn_cost_m(radius_m: float, spacing_m: float) -> float:
    """What one lane end costs in flight beyond the lanes: a U-turn to the
    neighbouring lane (quarter turns and the straight between), at least a
    half circle (the skip-lane turn where lanes are closer than 2 r)."""
    return max(math.pi * radius_m, spacing_m + (math.pi - 2.0) * radius_m)


def lanes_cost_m(lanes: list[Swath], radius_m: float) -> float:
    return sum(w.length_m + turn_cost_m(radius_m, w.spacing_m) for w in lanes)


def best_angle(
    poly: BaseGeometry,
    r_s: float,
    radius_m: float,
    prices: tuple[float, float] | None = None,
) -> float:
    """The candidate angle whose lanes cost least (lane length plus a turn per
    lane; with ``prices`` (missed, re-searched m^2 in metres of flight) also
    the gaps and overlaps of the spacing, see :func:`strip_lanes`)."""
    full = None if prices is None else (radius_m, *prices)

    def cost(a: float) -> float:
        lanes = strip_lanes(poly, a, r_s, 0, full)
        if not lanes or prices is None:
            return lanes_cost_m(lanes, radius_m)
        d = lanes[0].spacing_m
        k = len({w.row for w in lanes})
        gap = max(0.0, d - 2.0 * r_s) / d
        overlap = max(0.0, 2.0 * r_s - d) * (k - 1) / (k * d) if k else 0.0
        return lanes_cost_m(lanes, radius_m) + poly.area * (prices[0] * gap + prices[1] * overlap)

    return min(candidate_angles(poly), key=cost)


def boustrophedon(region: BaseGeometry, angle_rad: float) -> list[Polygon]:
    """Cells of ``region`` that every line at ``angle_rad`` crosses in at most one interval."""
    rot = affinity.rotate(region, -angle_rad, origin=(0.0, 0.0), use_radians=True)
    parts = polygons(rot)
    if not parts:
        return []
    ys: set[float] = set()
    for p in parts:
        for ring in [p.exterior, *p.interiors]:
            ys.update(float(v) for v in np.asarray(ring.coords)[:, 1])
    minx, miny, maxx, maxy = rot.bounds
    # rotation leaves one vertex height as several a few ulps apart: one level
    tol = 1e-7 * max(maxx - minx, maxy - miny, 1.0)
    levels: list[float] = []
    for y in sorted(ys):
        if not levels or y - levels[-1] > tol:
            levels.append(y)
    levels[0], levels[-1] = miny, maxy
    slabs = [
        box(minx - 1.0, y0, maxx + 1.0, y1) for y0, y1 in zip(levels[:-1], levels[1:], strict=False)
    ]
    cut = shapely.intersection(np.asarray(slabs, dtype=object), rot)
    layers = [[g for g in polygons(piece) if g.area > tol * tol] for piece in cut]
    ids: list[list[int]] = []
    pieces: list[Polygon] = []
    for layer in layers:
        ids.append(list(range(len(pieces), len(pieces) + len(layer))))
        pieces.extend(layer)
    parent = list(range(len(pieces)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    xmin, _, xmax, _ = (
        shapely.bounds(np.asarray(pieces, dtype=object)).T if pieces else np.empty((4, 0))
    )
    for lo, hi in zip(ids[:-1], ids[1:], strict=False):
        up: dict[int, list[int]] = {i: [] for i in lo}
        down: dict[int, list[int]] = {j: [] for j in hi}
        if not lo or not hi:
            continue
        a, b = np.asarray(lo), np.asarray(hi)
        # pieces of neighbouring layers whose x-extents overlap, in layer order
        near = (xmax[a][:, None] >= xmin[b][None, :]) & (xmax[b][None, :] >= xmin[a][:, None])
        for ia, jb in zip(*np.nonzero(near), strict=True):
            i, j = int(a[ia]), int(b[jb])
            if pieces[i].intersection(pieces[j]).length > tol:
                up[i].append(j)
                down[j].append(i)
        for i in lo:
            if len(up[i]) == 1 and len(down[up[i][0]]) == 1:
                parent[find(up[i][0])] = find(i)
    groups: dict[int, list[Polygon]] = {}
    for i, p in enumerate(pieces):
        groups.setdefault(find(i), []).append(p)
    cells = []
    for members in groups.values():
        cell = unary_union(members).buffer(0)
        back = affinity.rotate(cell, angle_rad, origin=(0.0, 0.0), use_radians=True)
        cells.extend(polygons(back))
    return cells


def clip_to_free(lanes: list[Swath], blocked: BaseGeometry | None) -> list[Swath]:
    """Each lane cut where it would enter ``blocked`` (the grown keep-outs)."""
    if blocked is None or blocked.is_empty:
        return list(lanes)
    out: list[Swath] = []
    lines = [LineString([w.a, w.b]) if w.a != w.b else None for w in lanes]
    for w, line in zip(lanes, lines, strict=True):
        if line is None:
            if not blocked.intersects(shapely.points(w.a)):
                out.append(w)
            continue
        if not line.intersects(blocked):
            out.append(w)
            continue
        moved = _off_graze(w, line, blocked)
        if moved is not None:  # a lane that only grazes a zone: moved clear of it
            out.append(moved)
            continue
        rest = line.difference(blocked)
        parts = [rest] if rest.geom_type == "LineString" else list(getattr(rest, "geoms", []))
        for g in parts:
            if g.geom_type != "LineString" or g.is_empty:
                continue
            c = list(g.coords)
            # keep the lane's own direction
            out.append(Swath(tuple(c[0]), tuple(c[-1]), w.part, w.row, w.spacing_m))
    return out


GRAZE_M = 3.0  # a lane this close to a zone, but no deeper, is moved clear instead of cut


def _off_graze(w: Swath, line: LineString, blocked: BaseGeometry) -> Swath | None:
    """``w`` moved sideways by GRAZE_M away from a zone it only grazes (a
    tangent lane would be cut into two with a sliver of a join between them,
    flown straight past the zone's edge), or None."""
    if line.intersects(blocked.buffer(-GRAZE_M)):
        return None
    dx, dy = w.b[0] - w.a[0], w.b[1] - w.a[1]
    length = math.hypot(dx, dy)
    nx, ny = -dy / length, dx / length
    near = shapely.ops.nearest_points(blocked, line)[0]
    mid = line.interpolate(line.project(near))
    side = 1.0 if (mid.x - near.x) * nx + (mid.y - near.y) * ny >= 0.0 else -1.0
    off = side * GRAZE_M
    moved = Swath(
        (w.a[0] + off * nx, w.a[1] + off * ny),
        (w.b[0] + off * nx, w.b[1] + off * ny),
        w.part,
        w.row,
        w.spacing_m,
    )
    return None if LineString([moved.a, moved.b]).intersects(blocked) else moved


def unswept(region: BaseGeometry, lanes: list[Swath], r_s: float) -> BaseGeometry:
    """The part of ``region`` farther than r_s from every lane, without the
    slivers narrower than 1 % of r_s (where two lanes' sweeps only touch, and
    the buffers' polygon approximation) or than the gaps lanes spaced wider
    than 2 r_s leave on purpose (:func:`strip_lanes` with prices)."""
    if not lanes:
        return region
    geoms = [w.line() for w in lanes]
    swept = unary_union(shapely.buffer(np.asarray(geoms, dtype=object), r_s, quad_segs=8))
    left = region.difference(swept)
    gap = max(0.0, max(w.spacing_m for w in lanes) - 2.0 * r_s)
    opening = 0.005 * r_s + 0.5 * gap
    return left.buffer(-opening).buffer(opening).intersection(left)


def covering_lanes(poly: BaseGeometry, angle_rad: float, r_s: float, part: int) -> list[Swath]:
    """The shortest lanes at ``angle_rad`` whose r_s sweeps cover ``poly``, in
    strips of equal width d = H / n <= 2 r_s across (H: its extent across).

    A lane's sweep (a capsule) is convex, so it covers a strip's piece exactly
    when it covers the corners of the piece's convex hull: along its strip's
    centre line v = c, the lane runs from ``min(u_i + e_i)`` to ``max(u_i -
    e_i)`` over those corners (u_i along it, e_i = sqrt(r_s^2 - (v_i - c)^2)),
    and is a point where that interval is empty (a piece a disc covers). For a
    pocket whose far corners lie near the centre line (a wedge beside a zone)
    this is shorter than :func:`strip_lanes`, which shortens every lane by the
    worst case e at the strip's edge."""
    if poly.is_empty or poly.area <= 0.0:
        return []
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    hull = np.asarray(poly.convex_hull.exterior.coords)
    turned = np.stack([hull[:, 0] * c + hull[:, 1] * s, -hull[:, 0] * s + hull[:, 1] * c], axis=1)
    miny, maxy = float(turned[:, 1].min()), float(turned[:, 1].max())
    n = max(1, math.ceil((maxy - miny) / (2.0 * r_s) - 1e-9))
    d = (maxy - miny) / n
    rot = None if n == 1 else affinity.rotate(poly, -angle_rad, origin=(0.0, 0.0), use_radians=True)
    out: list[Swath] = []
    for k in range(n):
        lo = miny + k * d
        if rot is None:  # one strip: the whole hull's corners
            corners = turned
        else:
            minx, maxx = rot.bounds[0], rot.bounds[2]
            piece = rot.intersection(box(minx - 1.0, lo, maxx + 1.0, lo + d))
            if piece.is_empty or piece.area <= 0.0:
                continue
            corners = np.asarray(piece.convex_hull.exterior.coords)
        v = lo + 0.5 * d
        e = np.sqrt(np.maximum(0.0, r_s * r_s - (corners[:, 1] - v) ** 2))
        x0, x1 = float(np.min(corners[:, 0] + e)), float(np.max(corners[:, 0] - e))
        if x0 > x1:  # every corner within r_s of one point between them
            x0 = x1 = 0.5 * (x0 + x1)
        out.append(
            Swath((x0 * c - v * s, x0 * s + v * c), (x1 * c - v * s, x1 * s + v * c), part, k, d)
        )
    return out


def pocket_lanes(poly: BaseGeometry, r_s: float, radius_m: float, part: int) -> list[Swath]:
    """:func:`covering_lanes` for a pocket at the angle where they cost least
    (lane length and a turn per lane): the sides of its minimum rotated
    rectangle and :func:`candidate_angles`."""
    angles = list(candidate_angles(poly))
    mrr = poly.minimum_rotated_rectangle
    if isinstance(mrr, Polygon):
        ring = np.asarray(mrr.exterior.coords)
        angles += [math.atan2(*(ring[1] - ring[0])[::-1]), math.atan2(*(ring[2] - ring[1])[::-1])]
    options = [covering_lanes(poly, a, r_s, part) for a in angles]
    options = [lanes for lanes in options if lanes]
    return min(options, key=lambda lanes: lanes_cost_m(lanes, radius_m)) if options else []


def mop_up(
    left: BaseGeometry, r_s: float, radius_m: float, first_part: int, leave_m2: float
) -> list[Swath]:
    """Lanes along the unswept remainders (a sliver beside a zone, a corner the
    main lanes could not turn in), the smallest left out while together they
    stay under ``leave_m2``: a detour to a pocket costs more flight than its
    water is worth."""
    out: list[Swath] = []
    part = first_part
    pockets = sorted(polygons(left), key=lambda p: p.area)
    kept = 0.0
    for poly in pockets:
        if kept + poly.area <= leave_m2:
            kept += poly.area
            continue
        mrr = poly.minimum_rotated_rectangle
        if isinstance(mrr, Polygon):
            c = np.asarray(mrr.exterior.coords)
            sides = [(c[1] - c[0]), (c[2] - c[1])]
            long_side = max(sides, key=lambda v: float(np.hypot(*v)))
            angle = math.atan2(long_side[1], long_side[0]) % math.pi
        else:
            angle = best_angle(poly, r_s, radius_m)
        out += strip_lanes(poly, angle, r_s, part)
        part += 1
    return out
