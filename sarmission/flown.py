"""The paper's index J measured on what is flown (the *flown J*).

    J_flown = k1 * l + k2 * S_miss / S_A + k3 * S_re / S_A

with the weights of :mod:`sarmission.model` (k1 = 2 r_s / S_A unless the
scenario sets ``k1_per_m``; S_A the area of the search polygon), and

l
    the flight from take-off to landing (every sortie, transits included);
S_miss
    searchable water (area minus keep-outs) that no SEARCH leg ever brings
    within r_s of the aircraft;
S_re
    searchable water seen by two or more *passes*. A pass over a point is a
    maximal stretch of the SEARCH flight during which the point stays within
    r_s; a later lane, a crossing, or the aircraft's own bulb turn coming back
    over the point starts a new one. Separate search legs (sorties) are
    separate passes.

How it is measured: a sample lattice, turned by ``LATTICE_ANGLE_RAD``
against the local axes so that lanes and area edges along the axes (what the
grid planners fly) never line up with its rows, and with its rows shifted by
a low-discrepancy sequence (:func:`row_shifts`), covers the searchable region
(row by row, from the exact intersection of each row with the region). The
search legs are cut into pieces no longer than 2 r_s; for a point p the number
of passes is

    #(pieces within r_s of p) - #(joints between consecutive pieces within r_s of p)

because along a polyline the time p is seen on one piece is an interval, and
two consecutive pieces' intervals meet exactly when p is within r_s of the
vertex they share. Each piece (and joint) is counted row by row of its own
lattice box, in a compiled kernel (:func:`_count_rows`, numba): the lattice
points well inside its capsule as one run of a row, only the few within a
rounding tolerance of its edge put to the exact distance test, so the cost is
the path length times r_s / spacing and not the number of points times the
number of pieces. (Against the numpy version it replaced: the same counts on
every lattice compared, the 250,000-cell plan's 12.9 million points included,
4-9 times faster.)

Areas are lattice counts times the exact searchable area over the count of
lattice points in it (a ratio estimate, so the region's own boundary adds no
error). The spacing is adaptive (:func:`lattice_spacing_m`): at least
``MIN_POINTS`` points over the region and at most r_s / ``RS_OVER_SPACING``
apart, which keeps the area error under 0.1 % of S_A (tested against exact
shapely areas and analytic ones).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from pymavlink.dialects.v20 import common as mavlink
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from sarmission.coverage import mission_search_lines, searchable_region
from sarmission.errors import PlanningError
from sarmission.tracking import compiled
from sarmission.types import FlightPath, LocalScenario, Mission, Phase

LATTICE_ANGLE_RAD = 0.2213  # generic: no rational slope that lanes or edges commonly take
MIN_POINTS = 250_000  # lattice points over the searchable region, at least
RS_OVER_SPACING = 3.0  # lattice spacing at most r_s / 3
PIECE_OVER_RS = 2.0  # search legs cut into pieces of at most 2 r_s
LATTICES_KEPT = 8  # lattices (region, spacing) kept for the next score of the same region
_LATTICES: dict[tuple[bytes, float], tuple] = {}  # by (region WKB, spacing), see pass_raster


@dataclass(frozen=True, eq=False)
class PassRaster:
    """Passes per lattice point, in the turned frame ``(u, v)``.

    ``u = (x - cx) cos a + (y - cy) sin a``, ``v = -(x - cx) sin a + (y - cy) cos a``
    with ``a = angle_rad``; point ``[i, j]`` sits at ``u = u0 + (i + s_j) h``,
    ``v = v0 + (j + 1/2) h``, with row shifts ``s_j = row_shift[j]`` in [0, 1)
    (see :func:`row_shifts`). ``passes`` is -1 outside the searchable region.
    """

    passes: np.ndarray  # int32 [nu, nv]
    spacing_m: float  # h
    u0_m: float
    v0_m: float
    center_xy: tuple[float, float]
    angle_rad: float
    point_area_m2: float  # area each lattice point stands for
    row_shift: np.ndarray  # float [nv], s_j

    def points_xy(self, mask: np.ndarray) -> np.ndarray:
        """Local x, y (metres) of the lattice points where ``mask`` holds."""
        i, j = np.nonzero(mask)
        u = self.u0_m + (i + self.row_shift[j]) * self.spacing_m
        v = self.v0_m + (j + 0.5) * self.spacing_m
        c, s = math.cos(self.angle_rad), math.sin(self.angle_rad)
        cx, cy = self.center_xy
        return np.stack([cx + u * c - v * s, cy + u * s + v * c], axis=1)

    def pockets(self, mask: np.ndarray) -> list[Polygon]:
        """The points where ``mask`` holds as pockets (local metres), largest
        first: each run of points along a row drawn as a box 1.5 spacings
        across, so that points within 1.5 spacings of each other are one
        pocket (a row's neighbours in the next row are within 1.12)."""
        m = np.zeros((mask.shape[0] + 2, mask.shape[1]), dtype=np.int8)
        m[1:-1] = mask
        step = np.diff(m, axis=0)  # along each row (axis 0 is i)
        i0, j0 = np.nonzero(step == 1)
        i1, j1 = np.nonzero(step == -1)
        if len(i0) == 0:
            return []
        # runs start and end in the same row order
        o0, o1 = np.lexsort((i0, j0)), np.lexsort((i1, j1))
        i0, j, i1 = i0[o0], j0[o0], i1[o1] - 1
        h, half = self.spacing_m, 0.75 * self.spacing_m
        u_lo = self.u0_m + (i0 + self.row_shift[j]) * h - half
        u_hi = self.u0_m + (i1 + self.row_shift[j]) * h + half
        v = self.v0_m + (j + 0.5) * h
        merged = shapely.union_all(shapely.box(u_lo, v - half, u_hi, v + half))
        c, s = math.cos(self.angle_rad), math.sin(self.angle_rad)
        cx, cy = self.center_xy
        back = shapely.transform(
            merged,
            lambda uv: np.stack(
                [cx + uv[:, 0] * c - uv[:, 1] * s, cy + uv[:, 0] * s + uv[:, 1] * c], axis=1
            ),
        )
        parts = list(getattr(back, "geoms", [back]))
        return sorted(
            (p for p in parts if isinstance(p, Polygon) and p.area > 0.0), key=lambda p: -p.area
        )


@dataclass(frozen=True, eq=False)
class FlownScore:
    """J on the flown path. Rates are fractions of S_A (``area_m2``), as in
    :class:`sarmission.model.RouteScore`; ``coverage_rate`` is of the searchable area."""

    J: float
    length_m: float  # take-off to landing, every sortie
    search_length_m: float  # the SEARCH legs
    area_m2: float  # S_A
    searchable_area_m2: float  # area minus keep-outs
    covered_area_m2: float  # searchable, seen by at least one pass
    missed_area_m2: float  # searchable, never seen
    research_area_m2: float  # searchable, seen by two passes or more
    missed_rate: float
    research_rate: float
    coverage_rate: float
    j_length: float
    j_missed: float
    j_research: float
    raster: PassRaster


# --------------------------------------------------------------------------
# Entry points.


def flown_score(site: LocalScenario, path: FlightPath) -> FlownScore:
    """Flown J of ``path``: its whole length, its SEARCH runs' coverage."""
    return score_lines(site, search_runs(path), path.length_m())


def mission_flown_score(site: LocalScenario, missions: Sequence[Mission]) -> FlownScore:
    """Flown J of the missions as written: the search legs read back from the
    items (as :func:`sarmission.coverage.mission_search_lines` reads them) and
    the length along the positioned items, home to home, in local metres."""
    lines = [
        np.asarray(line.coords, dtype=float)
        for m in missions
        for line in mission_search_lines(site, m)
    ]
    return score_lines(site, lines, sum(mission_length_m(site, m) for m in missions))


def mission_length_m(site: LocalScenario, mission: Mission) -> float:
    """Home -> every positioned item -> home (RTL or the landing), local metres."""
    home = np.asarray(site.frame.to_local(mission.home.lat_deg, mission.home.lon_deg), float)
    pts = [home]
    for item in mission.items:
        if item.command in (
            mavlink.MAV_CMD_NAV_TAKEOFF,
            mavlink.MAV_CMD_NAV_WAYPOINT,
            mavlink.MAV_CMD_NAV_LAND,
        ):
            pts.append(np.asarray(site.frame.to_local(item.lat_deg, item.lon_deg), float))
        elif item.command == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            pts.append(home)
    xy = np.array(pts)
    return float(np.hypot(*np.diff(xy, axis=0).T).sum()) if len(xy) > 1 else 0.0


def search_runs(path: FlightPath) -> list[np.ndarray]:
    """The runs of consecutive SEARCH points of ``path`` as (n, 2) arrays."""
    runs: list[np.ndarray] = []
    cur: list[tuple[float, float]] = []
    for p in path.points:
        if p.phase is Phase.SEARCH:
            cur.append((p.x_m, p.y_m))
        elif cur:
            runs.append(np.array(cur, dtype=float))
            cur = []
    if cur:
        runs.append(np.array(cur, dtype=float))
    return runs


def weights(site: LocalScenario) -> tuple[float, float, float, float]:
    """(S_A, k1 per metre, k2, k3) as :class:`sarmission.model.CostModel` takes them."""
    area = float(site.area.area)
    if area <= 0.0:
        raise PlanningError("the search area has no area", "give at least three distinct vertices")
    w = site.scenario.weights
    r_s = site.scenario.aircraft.sensor_radius_m
    k1 = w.k1_per_m if w.k1_per_m is not None else 2.0 * r_s / area
    return area, k1, w.k2, w.k3


def flown_lower_bound(site: LocalScenario) -> float:
    """A lower bound on any plan's flown J.

    Every path that sees a point must come within r_s of it, so it flies at
    least ``2 max(0, d - r_s)`` to and from the searchable region (d: the
    straight distance from the airport to it; zones only lengthen that), and
    a disc of radius r_s sweeps at most ``2 r_s`` new area per metre plus one
    disc where it starts. Water is either swept (k1 / (2 r_s) per m^2) or
    missed (k2 / S_A per m^2), whichever is cheaper; re-search costs >= 0.
    """
    area, k1, k2, _ = weights(site)
    r_s = site.scenario.aircraft.sensor_radius_m
    region = searchable_region(site)
    searchable = float(region.area)
    d = float(shapely.distance(shapely.points(*site.airport_xy), region))
    transit_m = 2.0 * max(0.0, d - r_s)
    per_m2 = min(k1 / (2.0 * r_s), k2 / area)
    return k1 * transit_m + per_m2 * max(0.0, searchable - math.pi * r_s * r_s)


def lattice_spacing_m(region_area_m2: float, r_s_m: float) -> float:
    """Spacing h: ``MIN_POINTS`` over the region, never coarser than r_s / 3."""
    return min(r_s_m / RS_OVER_SPACING, math.sqrt(region_area_m2 / MIN_POINTS))


def score_lines(
    site: LocalScenario,
    lines: Sequence[np.ndarray],
    length_m: float,
    spacing_m: float | None = None,
) -> FlownScore:
    """Flown J of SEARCH polylines ``lines`` (each an (n, 2) array, local
    metres; each a separate flight) for a flight of ``length_m`` in all."""
    area, k1, k2, k3 = weights(site)
    r_s = site.scenario.aircraft.sensor_radius_m
    region = searchable_region(site)
    searchable = float(region.area)
    h = spacing_m or lattice_spacing_m(max(searchable, 1e-9), r_s)
    raster = pass_raster(region, lines, r_s, h)
    inside = raster.passes >= 0
    n_in = int(inside.sum())
    point_area = searchable / n_in if n_in else 0.0
    raster = PassRaster(
        raster.passes,
        raster.spacing_m,
        raster.u0_m,
        raster.v0_m,
        raster.center_xy,
        raster.angle_rad,
        point_area,
        raster.row_shift,
    )
    covered = float((raster.passes >= 1).sum()) * point_area
    research = float((raster.passes >= 2).sum()) * point_area
    missed = max(0.0, searchable - covered)
    j_length = k1 * length_m
    j_missed = k2 * missed / area
    j_research = k3 * research / area
    search_len = sum(float(np.hypot(*np.diff(xy, axis=0).T).sum()) for xy in lines if len(xy) > 1)
    return FlownScore(
        J=j_length + j_missed + j_research,
        length_m=float(length_m),
        search_length_m=search_len,
        area_m2=area,
        searchable_area_m2=searchable,
        covered_area_m2=covered,
        missed_area_m2=missed,
        research_area_m2=research,
        missed_rate=missed / area,
        research_rate=research / area,
        coverage_rate=covered / searchable if searchable > 0 else 0.0,
        j_length=j_length,
        j_missed=j_missed,
        j_research=j_research,
        raster=raster,
    )


# --------------------------------------------------------------------------
# The lattice and the pass count.


def pass_raster(
    region: BaseGeometry, lines: Sequence[np.ndarray], r_s_m: float, spacing_m: float
) -> PassRaster:
    """Passes per lattice point of ``region`` (see the module docstring)."""
    a = LATTICE_ANGLE_RAD
    c, s = math.cos(a), math.sin(a)
    if region.is_empty:
        empty = np.zeros((0, 0), np.int32)
        return PassRaster(empty, spacing_m, 0.0, 0.0, (0.0, 0.0), a, 0.0, np.zeros(0))
    minx, miny, maxx, maxy = region.bounds
    cx, cy = 0.5 * (minx + maxx), 0.5 * (miny + maxy)

    def turn(xy: np.ndarray) -> np.ndarray:
        dx, dy = xy[:, 0] - cx, xy[:, 1] - cy
        return np.stack([dx * c + dy * s, -dx * s + dy * c], axis=1)

    h = spacing_m
    # the lattice depends on the region and the spacing only: a planner scores
    # many candidates on one region, each with the same lattice
    key = (shapely.to_wkb(region), h)
    lattice = _LATTICES.get(key)
    if lattice is None:
        ring = shapely.transform(region, turn)
        u_lo, v_lo, u_hi, v_hi = ring.bounds
        nu = max(1, int(math.ceil((u_hi - u_lo) / h))) + 1
        nv = max(1, int(math.ceil((v_hi - v_lo) / h)))
        u0, v0 = u_lo - h, v_lo
        shift = row_shifts(nv)
        inside = _rows_inside(ring, u0, v0, h, nu, nv, shift)
        inside.flags.writeable = False
        shift.flags.writeable = False
        lattice = (u0, v0, nu, nv, shift, inside)
        while len(_LATTICES) >= LATTICES_KEPT:
            del _LATTICES[next(iter(_LATTICES))]
        _LATTICES[key] = lattice
    u0, v0, nu, nv, shift, inside = lattice
    counts = np.zeros(nu * nv, dtype=np.int32)
    for xy in lines:
        xy = np.asarray(xy, dtype=float)
        if len(xy) == 0:
            continue
        uv = turn(xy)
        keep = np.concatenate([[True], np.hypot(*np.diff(uv, axis=0).T) > 0.0])
        uv = uv[keep]
        if len(uv) == 1:
            _add_discs(counts, uv, r_s_m, u0, v0, h, nu, nv, shift, +1)
            continue
        pieces = _cut(uv, PIECE_OVER_RS * r_s_m)
        _add_capsules(counts, pieces[:-1], pieces[1:], r_s_m, u0, v0, h, nu, nv, shift)
        _add_discs(counts, pieces[1:-1], r_s_m, u0, v0, h, nu, nv, shift, -1)
    passes = counts.reshape(nu, nv)
    # a joint and its pieces test the same distance, so counts stay >= 0 but for
    # rounding exactly at r_s; clip that away
    passes = np.where(inside, np.maximum(passes, 0), -1).astype(np.int32)
    return PassRaster(passes, h, u0, v0, (cx, cy), a, h * h, shift)


def row_shifts(nv: int) -> np.ndarray:
    """Each row's shift along itself, in spacings: frac(j * golden ratio).

    A square lattice counts a straight edge at a rational slope p/q with an
    error that grows with the edge's length (its points line up with the
    edge every q rows); shifting the rows by a low-discrepancy sequence breaks
    that period, so edges at any angle but the rows' own are counted to a few
    points."""
    return np.mod((np.arange(nv) + 1) * 0.6180339887498949, 1.0)


def _rows_inside(
    ring: BaseGeometry, u0: float, v0: float, h: float, nu: int, nv: int, shift: np.ndarray
):
    """Lattice points inside ``ring`` (turned frame), from each row's exact
    intersection with it."""
    v = v0 + (np.arange(nv) + 0.5) * h
    pad = 2.0 * h
    rows = shapely.linestrings(
        np.stack(
            [
                np.stack([np.full(nv, u0 - pad), v], axis=1),
                np.stack([np.full(nv, u0 + nu * h + pad), v], axis=1),
            ],
            axis=1,
        )
    )
    cuts = shapely.intersection(rows, ring)
    parts, row = shapely.get_parts(cuts, return_index=True)
    lines = (shapely.get_type_id(parts) == 1) & ~shapely.is_empty(parts)
    parts, row = parts[lines], row[lines]
    diff = np.zeros((nv, nu + 1), dtype=np.int32)  # rows contiguous for the cumsum
    if len(parts):
        b = shapely.bounds(parts)
        # point i is inside when u0 + (i + s_j) h lies in [b0, b2]
        s_row = shift[row]
        i0 = np.clip(np.ceil((b[:, 0] - u0) / h - s_row), 0, nu).astype(int)
        i1 = np.clip(np.floor((b[:, 2] - u0) / h - s_row) + 1, 0, nu).astype(int)
        ok = i1 > i0
        np.add.at(diff, (row[ok], i0[ok]), 1)
        np.add.at(diff, (row[ok], i1[ok]), -1)
    return (np.cumsum(diff, axis=1, dtype=np.int32)[:, :nu] > 0).T


def _cut(uv: np.ndarray, max_len: float) -> np.ndarray:
    """The polyline's vertices with extra ones so no piece is longer than ``max_len``."""
    seg = np.diff(uv, axis=0)
    n = np.maximum(1, np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / max_len).astype(int))
    start = np.repeat(uv[:-1], n, axis=0)
    step = np.repeat(seg / n[:, None], n, axis=0)
    k = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
    return np.concatenate([start + step * k[:, None], uv[-1:]], axis=0)


def _count_rows(
    counts, a, b, r, tol, u0, v0, h, nu, nv, shift, sign, i_first, i_count, j_first, j_count
):
    """counts[i * nv + j] += sign at every lattice point within ``r`` of
    segment a[k]-b[k] (a point where a[k] = b[k]), each k: per lattice row of
    the piece's box, the points strictly within r - tol as one run, those
    within r + tol put to the exact distance test, the rest left alone. The
    row's span within a distance is the union of the chords of the discs at
    both ends and of the band along the segment. Compiled by
    :func:`sarmission.tracking.compiled` (plain Python, the same arithmetic,
    with NUMBA_DISABLE_JIT=1)."""
    r2 = r * r
    for k in range(len(a)):
        au, av, bu, bv = a[k, 0], a[k, 1], b[k, 0], b[k, 1]
        du, dv = bu - au, bv - av
        length = np.hypot(du, dv)
        ok = length > 0.0
        safe = length if ok else 1.0
        cu, cv = du / safe, dv / safe
        len2 = max(du * du + dv * dv, 1e-300)
        i_lo = max(i_first[k], 0)
        i_hi = min(i_first[k] + i_count[k], nu) - 1  # inclusive
        for j in range(max(j_first[k], 0), min(j_first[k] + j_count[k], nv)):
            v = v0 + (j + 0.5) * h
            sj = shift[j]
            lo_in, hi_in, lo_out, hi_out = np.inf, -np.inf, np.inf, -np.inf
            for n_rho in range(2):  # within r - tol, then within r + tol
                rho = r - tol if n_rho == 0 else r + tol
                lo, hi = np.inf, -np.inf
                for eu, ev in ((au, av), (bu, bv)):
                    w2 = rho * rho - (v - ev) * (v - ev)
                    if w2 >= 0.0:
                        w = math.sqrt(w2)
                        lo = min(lo, eu - w)
                        hi = max(hi, eu + w)
                dva = v - av
                band_lo, band_hi = -np.inf, np.inf
                for n_c in range(2):  # along the segment, then across it: alpha u + beta
                    if n_c == 0:
                        alpha, beta, low, high = cu, dva * cv, 0.0, length
                    else:
                        alpha, beta, low, high = -cv, dva * cu, -rho, rho
                    if alpha == 0.0:
                        inside = beta >= low and beta <= high
                        first = -np.inf if inside else np.inf
                        last = np.inf if inside else -np.inf
                    else:
                        x0 = (low - beta) / alpha
                        x1 = (high - beta) / alpha
                        first, last = min(x0, x1), max(x0, x1)
                    band_lo = max(band_lo, first)
                    band_hi = min(band_hi, last)
                if ok and band_lo <= band_hi:
                    lo = min(lo, au + band_lo)
                    hi = max(hi, au + band_hi)
                if n_rho == 0:
                    lo_in, hi_in = lo, hi
                else:
                    lo_out, hi_out = lo, hi
            if lo_out > hi_out:
                continue
            # first point with u_i >= u, last with u_i <= u (u_i = u0 + (i + s_j) h)
            sure0, sure1 = 0, -1
            top = nu + 1.0
            if lo_in <= hi_in:
                first_in = math.ceil(min(max((lo_in - u0) / h - sj, -1.0), top))
                last_in = math.floor(min(max((hi_in - u0) / h - sj, -2.0), top))
                sure0 = max(int(first_in) + 1, i_lo)
                sure1 = min(int(last_in) - 1, i_hi)
            if sure1 < sure0:
                sure1 = sure0 - 1
            first_out = math.ceil(min(max((lo_out - u0) / h - sj, -1.0), top))
            last_out = math.floor(min(max((hi_out - u0) / h - sj, -2.0), top))
            out0 = max(int(first_out) - 1, i_lo)
            out1 = min(int(last_out) + 1, i_hi)
            run = sure1 >= sure0
            for i in range(sure0, sure1 + 1):
                counts[i * nv + j] += sign
            left1 = min(sure0 - 1, out1) if run else out1
            right0 = max(sure1 + 1, out0) if run else out1 + 1
            pv = v - av
            for i0, i1 in ((out0, left1), (right0, out1)):
                for i in range(i0, i1 + 1):
                    pu = u0 + (i + sj) * h - au
                    t = min(max((pu * du + pv * dv) / len2, 0.0), 1.0)
                    eu = pu - t * du
                    ev = pv - t * dv
                    if eu * eu + ev * ev <= r2:
                        counts[i * nv + j] += sign


def _add_rows(counts, a, b, r, u0, v0, h, nu, nv, shift, sign, i_box, j_box) -> None:
    """:func:`_count_rows` with the rounding tolerance of this lattice."""
    scale = max(abs(u0), abs(v0), abs(u0) + nu * h, abs(v0) + nv * h, r)
    tol = 1e-9 * scale + 1e-9  # metres: far beyond the rounding of either test
    (i_first, i_count), (j_first, j_count) = i_box, j_box
    compiled(_count_rows)(
        counts, np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(b, dtype=float),
        float(r), float(tol), float(u0), float(v0), float(h), int(nu), int(nv),
        np.ascontiguousarray(shift, dtype=float), np.int32(sign),
        *(np.ascontiguousarray(x, dtype=np.int64) for x in (i_first, i_count, j_first, j_count)),
    )  # fmt: skip


def _add_capsules(counts, a, b, r, u0, v0, h, nu, nv, shift) -> None:
    """counts += 1 at every lattice point within ``r`` of segment a[k]-b[k], each k."""
    if len(a) == 0:
        return
    lo = np.minimum(a, b) - r
    hi = np.maximum(a, b) + r
    i_lo = np.floor((lo[:, 0] - u0) / h).astype(int) - 1  # any row shift in [0, 1)
    j_lo = np.floor((lo[:, 1] - v0) / h - 0.5).astype(int) + 1
    # each piece's own box: no point beyond it is within r
    span_u = np.floor((hi[:, 0] - u0) / h).astype(int) - i_lo + 1
    span_v = np.floor((hi[:, 1] - v0) / h - 0.5).astype(int) - j_lo + 1
    _add_rows(counts, a, b, r, u0, v0, h, nu, nv, shift, +1, (i_lo, span_u), (j_lo, span_v))


def _add_discs(counts, p, r, u0, v0, h, nu, nv, shift, sign: int) -> None:
    """counts += sign at every lattice point within ``r`` of each point p[k]
    (the capsule's test at a = b, so a joint and its pieces agree)."""
    if len(p) == 0:
        return
    i_lo = np.floor((p[:, 0] - r - u0) / h).astype(int) - 1
    j_lo = np.floor((p[:, 1] - r - v0) / h - 0.5).astype(int) + 1
    span = np.full(len(p), int(math.floor(2.0 * r / h)) + 3)  # u starts a spacing early
    _add_rows(counts, p, p, r, u0, v0, h, nu, nv, shift, sign, (i_lo, span), (j_lo, span))
