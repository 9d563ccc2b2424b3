"""``sweep``: our path planner, lanes in continuous space ordered on the flown cost.

1. Lane sets for the searchable region (area minus every keep-out with its
   margin): the whole at its best angle, the same with each row a zone cuts
   flown round it as one lane (:func:`rows_passing_zones`), the same turned
   90 degrees, boustrophedon cells (:func:`sarmission.swaths.boustrophedon`)
   each at its own best angle, and two *combs*: a band 2 r_s wide along one end of the
   lanes swept across them, so that the tour can come back along it and end
   near where it began. The cheapest ``LANE_SETS`` by the estimate below go on.
2. Lanes are spaced so that the region's edges are covered, or one fewer where
   the gaps cost less than the lane and its overlap
   (:func:`sarmission.swaths.strip_lanes`), cut where they would enter a
   keep-out, pulled back from a keep-out ahead until a half turn either way
   fits, and what that leaves unswept gets lanes of its own
   (:func:`sarmission.swaths.mop_up`).
3. Order and direction: a TSP over the airport and the lane ends with the
   Dubins-and-detour cost between them (:mod:`sarmission.lane_order`), so
   skip-lane orders appear wherever lanes are closer than the turn diameter;
   take-off and landing are part of the tour, priced as flown along the
   runway (climb fix, approach fix: :func:`airport_legs_for`).
4. Flown by :func:`sarmission.lane_path.fly_lanes`: every turn and transit
   clear of the keep-outs, every corner flyable at r_min.
5. Lane ends away from the zones trimmed by each of ``END_TRIMS`` (of r_s;
   negative: only the ends the order joins along the edge to a neighbouring
   lane's, whose cross leg sweeps the band the trim leaves), each lane set
   flown and scored by flown J (:func:`sarmission.flown.score_lines` on a
   coarser lattice); then short lanes (slivers, mopped-up pockets) are left
   out one at a time while flown J drops, and lanes added where the flown
   path leaves a pocket unswept while flown J drops (:func:`_filled`). The
   lowest flown J is kept (of near-ties, the one that leaves least unswept).

Lane sets are ranked on an estimate of the flown J in metres of flight:
lane length + a half turn per lane + (5 x missed + re-searched area) / 2 r_s,
the paper's weights k2 = 5, k3 = 1 over k1 = 2 r_s / S_A.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
import shapely
import shapely.errors
from shapely import affinity
from shapely.geometry import LineString, box
from shapely.ops import unary_union

from sarmission.coverage import searchable_region
from sarmission.dubins import Piece, Pose
from sarmission.errors import PlanningError
from sarmission.flown import lattice_spacing_m, score_lines, search_runs, weights
from sarmission.lane_order import (
    AirportLegs,
    airport_leg_costs,
    cost_matrix,
    end_poses,
    order_lanes,
    tour_cost,
)
from sarmission.lane_path import JoinError, fly_lanes
from sarmission.path import _check_turn_size, _settings, plan_radius_m
from sarmission.runway import build_runway
from sarmission.swaths import (
    Swath,
    best_angle,
    boustrophedon,
    clip_to_free,
    lanes_cost_m,
    mop_up,
    pocket_lanes,
    polygons,
    strip_lanes,
    turn_cost_m,
    unswept,
)
from sarmission.transit import Airspace
from sarmission.types import Grid, LocalScenario, PathPlan

MOP_UP_ROUNDS = 2
END_TRIMS = (
    -1.0,
    0.75,
    -0.75,
    -0.5,
    1.0,
    0.5,
    0.0,
)  # of r_s: lane ends at the area edge, chosen on flown J
# (negative: only the ends joined along the edge to a neighbouring lane)
SET_TRIMS = 2  # the first END_TRIMS every lane set is tried at; the best sets get the rest
AGAIN_SETS = 2  # lane sets, best first, tried at the rest of END_TRIMS
JUDGE_POINTS = 40_000  # lattice points of the flown-J judge between candidates
LEAVE_UNSWEPT = 0.003  # share of the searchable water small pockets may add up to
MAX_REFUSED = 40  # lane-end pairs found unjoinable before giving up
DROP_AFTER = 2  # failed joins after which a lane is left out
NEIGHBOUR_RS = 2.02  # of r_s: trimmed ends this close are neighbours (spacing <= 2 r_s)
DROP_SHORTER_THAN = 2.0  # of r_s: lanes tried left out, judged by flown J
MAX_COMB_PARTS = 3  # combs are tried on regions of at most this many parts
TIE_J = 0.002  # flown J this close to the lowest counts as a tie (see _pick)
MANY_LANES = 60  # lanes beyond which only the plain set is flown, MANY_LANES_TRIMS first
MANY_LANES_TRIMS = (0.5, -1.0)
LANE_SETS = 8  # candidate lane sets (of sweep_lanes) ordered, flown and scored
MAX_LEAVE_OUT_TRIALS = 8  # short lanes tried left out, shortest first
MAX_FILL_TRIALS = 6  # unswept pockets of a flown candidate tried swept, largest first
MAX_FILL_ROUNDS = 4  # pockets swept one after another while flown J drops
FILL_MIN_RS2 = 0.05  # of r_s^2: pockets smaller than this are not tried
FINALISTS = 2  # lane sets (their best trim each) given the leave-out and the full score,
# and every other set whose best flown J is within FINALISTS_WITHIN of the lowest
FINALISTS_WITHIN = 0.10
RUNNERS_UP = 2  # next best finals handed on with the pick, for the tracking stage
RUNNERS_UP_WITHIN = 0.03  # ... when their flown J is within this share of the pick's
AHEAD_RS = 0.5  # of r_s: a zone this close to the lane's continuation keeps its end
IMPROVE_S = 20.0  # CPU seconds after which no more candidates are tried (a safety valve;
# CPU, not wall time, so a loaded machine does not change the plan)


def _blocked(air: Airspace):
    """The keep-outs grown by the arcs' inner margin (and a metre): lanes keep
    that from every zone, since the waypoint chords that run from a lane into
    a turn stray up to that far to the inside (None: no zone)."""
    return None if air.union is None else air.union.buffer(air.inner_margin_m + 1.0)


def _turn_room(air: Airspace, pose: Pose, radius_m: float) -> bool:
    """True if a half turn either way from ``pose`` stays clear of the keep-outs."""
    return any(air.pieces_clear([Piece(pose, kind, math.pi * radius_m, radius_m)]) for kind in "LR")


def pull_back(
    air: Airspace, lanes: list[Swath], radius_m: float, kept: dict | None = None
) -> list[Swath]:
    """Lane ends pulled back (steps of r / 4) until a half turn fits beyond them;
    a lane with no such room left is dropped (its water is mopped up later).
    ``kept``: each lane's answer by the lane, for the next call on the same
    ``air`` and ``radius_m`` (the lane sets share lanes)."""
    if air.union is None:
        return lanes
    kept = {} if kept is None else kept
    out = []
    for w in lanes:
        key = _lanes_key([w])
        if key not in kept:
            kept[key] = _pulled_back(air, w, radius_m)
        if kept[key] is not None:
            out.append(kept[key])
    return out


def _pulled_back(air: Airspace, w: Swath, radius_m: float) -> Swath | None:
    """One lane of :func:`pull_back` (None: dropped)."""
    near_m = 2.0 * radius_m + air.inner_margin_m + 1.0
    a, b = np.asarray(w.a), np.asarray(w.b)
    length = float(np.hypot(*(b - a)))
    if length <= 0.0:
        return w
    u = (b - a) / length
    h = math.atan2(u[1], u[0])
    cut_a = cut_b = None
    for end, sign in ((b, 1.0), (a, -1.0)):
        if not shapely.dwithin(air.union, shapely.points(*end), near_m):
            got = 0.0
        else:
            got = None
            s = 0.0
            while s <= length:
                p = end - sign * s * u
                if _turn_room(
                    air,
                    Pose(float(p[0]), float(p[1]), h if sign > 0 else h + math.pi),
                    radius_m,
                ):
                    got = s
                    break
                s += 0.25 * radius_m
        if sign > 0:
            cut_b = got
        else:
            cut_a = got
    if cut_a is None or cut_b is None or cut_a + cut_b > length:
        return None
    na, nb = a + cut_a * u, b - cut_b * u
    return Swath(
        (float(na[0]), float(na[1])),
        (float(nb[0]), float(nb[1])),
        w.part,
        w.row,
        w.spacing_m,
    )


def _estimate_m(region, lanes: list[Swath], r_s: float, radius_m: float) -> float:
    """The candidate's flown J in metres of flight (see the module doc)."""
    if not lanes:
        return math.inf
    geoms = np.asarray([w.line() for w in lanes], dtype=object)
    discs = shapely.intersection(shapely.buffer(geoms, r_s, quad_segs=8), region)
    swept = unary_union(discs)
    overlap = float(shapely.area(discs).sum()) - float(swept.area)
    missed = float(region.area) - float(swept.area)
    return lanes_cost_m(lanes, radius_m) + (5.0 * missed + overlap) / (2.0 * r_s)


def rows_passing_zones(air: Airspace, lanes: list[Swath], radius_m: float) -> list[Swath]:
    """Pieces of one row that a zone cut apart (:func:`clip_to_free`) joined
    into one lane flown round the zone between them (``Swath.gaps``), where
    the way round (``Airspace.transit``, the sensor on) is longer than the gap
    by less than the two turns the split costs (:func:`turn_cost_m` each):
    the row passes the zone as the cell routes' rows do, instead of two
    pieces whose ends turn beside it."""
    rows: dict[tuple[int, int], list[Swath]] = {}
    for w in lanes:
        rows.setdefault((w.part, w.row), []).append(w)
    out: list[Swath] = []
    for w in lanes:
        pieces = rows.get((w.part, w.row))
        if pieces is None:
            continue  # its row is out already
        del rows[(w.part, w.row)]
        if len(pieces) == 1 or any(p.a == p.b for p in pieces):
            out.extend(pieces)
            continue
        ux, uy = w.b[0] - w.a[0], w.b[1] - w.a[1]
        h = math.atan2(uy, ux)
        pieces = sorted(pieces, key=lambda p: p.a[0] * ux + p.a[1] * uy)
        cur = pieces[0]
        for nxt in pieces[1:]:
            extra, leave, rejoin = _way_round(air, cur, nxt, h, radius_m)
            if extra < 2.0 * turn_cost_m(radius_m, cur.spacing_m):
                cur = replace(cur, b=nxt.b, gaps=(*cur.gaps, (leave, rejoin), *nxt.gaps))
            else:
                out.append(cur)
                cur = nxt
        out.append(cur)
    return out


LEAVE_EARLY = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0)  # of r: how far before a zone a row may leave its line


def _way_round(air: Airspace, cur: Swath, nxt: Swath, h: float, radius_m: float):
    """(extra metres, leave, rejoin): the way from the piece ``cur`` round a
    zone to the next piece ``nxt`` of its row, leaving the line up to 3 r
    before the zone and rejoining up to 3 r after it (``LEAVE_EARLY``; a way
    that leaves at the zone's edge must loop to turn away from it). The
    extra is the way round's length beyond the straight it replaces. Of the
    ways within a quarter circle of the shortest (a loop is a whole circle
    longer) the one that leaves latest and rejoins earliest, so that the
    least water beside the zone is left to the way round: first the ways
    leaving and rejoining as far from the zone, then, below the one these
    give, the uneven pairs (a zone nearer one piece's end than the other's)."""
    u = ((cur.b[0] - cur.a[0]) / cur.length_m, (cur.b[1] - cur.a[1]) / cur.length_m)
    gap = math.dist(cur.b, nxt.a)
    d_cur = [min(f * radius_m, 0.5 * cur.length_m) for f in LEAVE_EARLY]
    d_nxt = [min(f * radius_m, 0.5 * nxt.length_m) for f in LEAVE_EARLY]

    def ends(i: int, j: int):
        leave = (cur.b[0] - d_cur[i] * u[0], cur.b[1] - d_cur[i] * u[1])
        return leave, (nxt.a[0] + d_nxt[j] * u[0], nxt.a[1] + d_nxt[j] * u[1])

    def ways(pairs):
        tries = [(i, j, *ends(i, j)) for i, j in pairs]
        air.prepare_transits([(Pose(*a, h), Pose(*b, h)) for _, _, a, b in tries], radius_m)
        out = []
        for i, j, leave, rejoin in tries:
            try:
                # as the lane's flight asks it (lane_path: no roundabout for joins)
                way = air.transit(Pose(*leave, h), Pose(*rejoin, h), radius_m, last_resort=False)
            except PlanningError:
                continue
            pulled = d_cur[i] + d_nxt[j]
            out.append((sum(p.length_m for p in way) - (gap + pulled), pulled, leave, rejoin))
        return out

    def pick(found):
        low = min(w[0] for w in found)
        near = [w for w in found if w[0] <= low + quarter]
        return min(near, key=lambda w: (w[1], w[0]))

    quarter = 0.5 * math.pi * radius_m
    at_edge = ways([(0, 0)])
    if at_edge and at_edge[0][0] <= quarter:
        # leaving at the zone's edge, within a quarter circle of any way (all
        # are at least the straight they replace): no way leaves later
        return at_edge[0][0], at_edge[0][2], at_edge[0][3]
    even = at_edge + ways([(k, k) for k in range(1, len(LEAVE_EARLY))])
    if not even:
        return math.inf, cur.b, nxt.a
    first = pick(even)
    uneven = [
        (i, j)
        for i in range(len(LEAVE_EARLY))
        for j in range(len(LEAVE_EARLY))
        if i != j and d_cur[i] + d_nxt[j] < first[1]
    ]
    extra, _, leave, rejoin = pick(even + ways(uneven))
    return extra, leave, rejoin


def _complete(region, lanes, blocked, air, r_s, radius_m, first_part, leave_m2, kept, merge=False):
    """Clip to the free space, make room to turn (with ``merge``, rows a zone
    cut joined round it: :func:`rows_passing_zones`), then sweep what is left
    (``kept``: the lanes pulled back so far, see :func:`pull_back`)."""
    lanes = pull_back(air, clip_to_free(lanes, blocked), radius_m, kept)
    if merge:
        lanes = rows_passing_zones(air, lanes, radius_m)
    part = first_part
    for _ in range(MOP_UP_ROUNDS):
        left = unswept(region, lanes, r_s)
        extra = mop_up(left, r_s, radius_m, part, leave_m2)
        extra = pull_back(air, clip_to_free(extra, blocked), radius_m, kept)
        if not extra:
            break
        lanes = lanes + extra
        part += len(extra)
    return lanes


def sweep_lanes(
    site: LocalScenario, air: Airspace, radius_m: float
) -> list[tuple[str, list[Swath]]]:
    """Candidate lane sets (not yet ordered), each with a note on how it was
    made: the whole region spaced to cover every edge first, then the rest
    cheapest first (by the estimate of the module doc)."""
    r_s = site.scenario.aircraft.sensor_radius_m
    region = searchable_region(site)
    if region.is_empty or region.area <= 0.0:
        raise PlanningError("the search area has no searchable water", "check the area and zones")
    blocked = _blocked(air)
    # unswept pockets left without a lane of their own, together: well under the 0.5 % target
    leave_m2 = LEAVE_UNSWEPT * region.area
    parts = polygons(region)
    kept: dict = {}  # lanes pulled back, by lane: the lane sets share many
    # what a square metre missed or seen twice costs in metres of flight (flown J's weights)
    area_m2, k1, k2, k3 = weights(site)
    prices = (k2 / (k1 * area_m2), k3 / (k1 * area_m2))
    spacing = (radius_m, *prices)
    whole: list[Swath] = []
    across: list[Swath] = []
    edges: list[Swath] = []  # every edge covered, the angle by lane and turn cost alone
    for k, poly in enumerate(parts):
        edges += strip_lanes(poly, best_angle(poly, r_s, radius_m), r_s, k)
    plain = f"one angle per part, spaced to the edges ({len(parts)})"
    if len(edges) > MANY_LANES:  # only this one is flown (see SweepPlanner)
        return [
            (
                plain,
                _complete(region, edges, blocked, air, r_s, radius_m, len(parts), leave_m2, kept),
            )
        ]
    angles = []
    for k, poly in enumerate(parts):
        a = best_angle(poly, r_s, radius_m, prices)
        angles.append(a)
        whole += strip_lanes(poly, a, r_s, k, spacing)
        # the other way round: the lanes' ends, and so the tour's, fall elsewhere
        across += strip_lanes(poly, a + 0.5 * math.pi, r_s, k, spacing)
    # combs: a band 2 r_s wide along one end of the lanes swept across them,
    # so that the tour can come back along it (and end near where it began)
    combs: dict[str, list[Swath]] = {"start": [], "end": []}
    broken: set[str] = set()  # a comb some part could not be cut for
    for k, (poly, a) in enumerate(zip(parts, angles, strict=True)):
        try:
            bands = end_bands(poly, a, 2.0 * r_s)
            for side, band in zip(combs, bands, strict=True):
                if band is None:
                    broken.add(side)
                    continue
                combs[side] += strip_lanes(band, a + 0.5 * math.pi, r_s, 2 * k, spacing)
                combs[side] += strip_lanes(poly.difference(band), a, r_s, 2 * k + 1, spacing)
        except shapely.errors.GEOSException:  # a part GEOS cannot cut cleanly: no comb
            broken.update(combs)
    for side in broken:
        combs[side] = []
    cells = [c for poly, a in zip(parts, angles, strict=True) for c in boustrophedon(poly, a)]
    split: list[Swath] = []
    for k, cell in enumerate(cells):
        split += strip_lanes(cell, best_angle(cell, r_s, radius_m, prices), r_s, k, spacing)
    candidates = {
        f"one angle per part, spaced to the edges ({len(parts)})": _complete(
            region, edges, blocked, air, r_s, radius_m, len(parts), leave_m2, kept
        ),
        f"one angle per part ({len(parts)})": _complete(
            region, whole, blocked, air, r_s, radius_m, len(parts), leave_m2, kept
        ),
        f"boustrophedon cells ({len(cells)})": _complete(
            region, split, blocked, air, r_s, radius_m, len(cells), leave_m2, kept
        ),
        f"one angle per part turned 90 deg ({len(parts)})": _complete(
            region, across, blocked, air, r_s, radius_m, len(parts), leave_m2, kept
        ),
    }
    if air.union is not None:  # the same with the rows passing the zones
        for label, lanes in (
            (f"one angle per part, rows passing the zones ({len(parts)})", whole),
            (f"one angle per part turned 90 deg, rows passing the zones ({len(parts)})", across),
        ):
            candidates[label] = _complete(
                region, lanes, blocked, air, r_s, radius_m, len(parts), leave_m2, kept, merge=True
            )
    for side, lanes in combs.items():
        if lanes and len(parts) <= MAX_COMB_PARTS:
            candidates[f"comb, a band across the lanes' {side} ({len(parts)})"] = _complete(
                region, lanes, blocked, air, r_s, radius_m, 2 * len(parts), leave_m2, kept
            )
    scored = {k: _estimate_m(region, v, r_s, radius_m) for k, v in candidates.items() if v}
    ranked = sorted(scored, key=scored.get)
    # first the plain one (every edge covered): every trim is tried on it
    plain = [k for k in ranked if k.startswith("one angle per part, spaced to the edges")]
    if plain:
        ranked.remove(plain[0])
        ranked.insert(0, plain[0])
    return [(k, candidates[k]) for k in ranked]


def end_bands(poly, angle_rad: float, width_m: float) -> tuple:
    """The parts of ``poly`` within ``width_m`` of its two ends along lanes at
    ``angle_rad`` (None where the part is too short for a band and lanes)."""
    rot = affinity.rotate(poly, -angle_rad, origin=(0.0, 0.0), use_radians=True)
    minx, miny, maxx, maxy = rot.bounds
    if maxx - minx < 3.0 * width_m:
        return None, None
    out = []
    for lo, hi in ((minx - 1.0, minx + width_m), (maxx - width_m, maxx + 1.0)):
        band = rot.intersection(box(lo, miny - 1.0, hi, maxy + 1.0))
        back = affinity.rotate(band, angle_rad, origin=(0.0, 0.0), use_radians=True)
        out.append(back if back.area > 0.0 else None)
    return tuple(out)


def trimmed(site: LocalScenario, lanes: list[Swath], trim_m: float, zones=None) -> list[Swath]:
    """Lane ends at the area's edge (within r_s of it), or inside the region
    where no zone lies ahead of them (where a cell of the decomposition or a
    comb's band begins), pulled in by ``trim_m``: the turns beyond them sweep
    that water too, and k2 = 5 prices what they do not below the flight it
    saves (the trim is chosen on flown J). Ends that a zone (``zones``, the
    keep-outs' union) lies ahead of, within ``trim_m`` + r_s along the lane
    and ``AHEAD_RS`` r_s across it, keep their place: the way round the zone
    beyond them does not sweep what a trim would leave. A zone beside an end
    but not ahead of it (a band's rows passing a zone's corner) does not stop
    the trim: the turn beyond the end is flown clear of it."""
    if trim_m <= 0.0:
        return lanes
    r_s = site.scenario.aircraft.sensor_radius_m
    edge = site.area.exterior
    reach_m = trim_m + r_s

    def cuts(p, ux: float, uy: float) -> bool:
        """Whether the end ``p``, the lane leaving it along (ux, uy), is trimmed."""
        if edge.distance(shapely.points(*p)) < r_s:
            return True
        if zones is None:
            return True
        ahead = LineString([p, (p[0] + reach_m * ux, p[1] + reach_m * uy)])
        return zones.distance(ahead) > AHEAD_RS * r_s

    out = []
    for w in lanes:
        length = w.length_m
        if length <= 0.0:
            out.append(w)
            continue
        ux, uy = (w.b[0] - w.a[0]) / length, (w.b[1] - w.a[1]) / length
        cut_a = trim_m if cuts(w.a, -ux, -uy) else 0.0
        cut_b = trim_m if cuts(w.b, ux, uy) else 0.0
        if w.gaps:  # a lane passing a zone: its outer straights trimmed, at most by half
            pieces = w.straights()
            cut_a = min(cut_a, 0.5 * math.dist(*pieces[0]))
            cut_b = min(cut_b, 0.5 * math.dist(*pieces[-1]))
        scale = min(1.0, 0.5 * length / max(cut_a + cut_b, 1e-9))
        cut_a, cut_b = cut_a * scale, cut_b * scale
        a = (w.a[0] + cut_a * ux, w.a[1] + cut_a * uy)
        b = (w.b[0] - cut_b * ux, w.b[1] - cut_b * uy)
        out.append(replace(w, a=a, b=b))
    return out


def loose_ends_restored(
    trimmed_lanes: list[Swath],
    full: list[Swath],
    order: list[tuple[int, bool]],
    r_s: float,
) -> list[Swath]:
    """Trimmed lanes whose trimmed ends are not joined to a neighbouring lane's
    trimmed end (the start of the first lane, the end of the last, a join to a
    lane far away) given back their full length: only a short join along the
    edge sweeps the band a trim leaves (the cross leg of a boustrophedon)."""
    n = len(order)
    keep_a = [False] * len(full)  # trimmed end a kept trimmed
    keep_b = [False] * len(full)
    seq = [(i, rev) for i, rev in order]
    for k in range(n - 1):
        (i, ri), (j, rj) = seq[k], seq[k + 1]
        end_i = trimmed_lanes[i].a if ri else trimmed_lanes[i].b
        start_j = trimmed_lanes[j].b if rj else trimmed_lanes[j].a
        cut_i = (full[i].a if ri else full[i].b) != end_i
        cut_j = (full[j].b if rj else full[j].a) != start_j
        if not (cut_i and cut_j) or math.dist(end_i, start_j) > NEIGHBOUR_RS * r_s:
            continue
        if ri:
            keep_a[i] = True
        else:
            keep_b[i] = True
        if rj:
            keep_b[j] = True
        else:
            keep_a[j] = True
    out = []
    for k, (w, f) in enumerate(zip(trimmed_lanes, full, strict=True)):
        a = w.a if keep_a[k] else f.a
        b = w.b if keep_b[k] else f.b
        out.append(replace(w, a=a, b=b))
    return out


def loose_end_costs(
    cut: list[Swath], full: list[Swath], r_s: float, airport_xy: tuple[float, float]
) -> np.ndarray:
    """What each join adds (metres) for the trimmed ends it leaves loose: a
    trimmed end not joined to a neighbouring lane's trimmed end is flown to its
    full length again (:func:`loose_ends_restored`), so it pays the trim (a
    leg to or from the airport: the trim and the change in the straight leg)."""
    n = len(cut)
    ends = np.zeros((2 * n, 2))
    whole = np.zeros((2 * n, 2))
    for i, (w, f) in enumerate(zip(cut, full, strict=True)):
        ends[2 * i], ends[2 * i + 1] = w.a, w.b
        whole[2 * i], whole[2 * i + 1] = f.a, f.b
    trim = np.hypot(*(whole - ends).T)
    home = np.asarray(airport_xy, dtype=float)
    via_airport = trim + np.hypot(*(whole - home).T) - np.hypot(*(ends - home).T)
    cutting = trim > 1e-6
    d = np.hypot(*(ends[:, None, :] - ends[None, :, :]).transpose(2, 0, 1))
    paired = cutting[:, None] & cutting[None, :] & (d <= NEIGHBOUR_RS * r_s)
    extra = np.zeros((2 * n + 1, 2 * n + 1))
    pay = np.where(paired, 0.0, trim[:, None] + trim[None, :])
    extra[1:, 1:] = pay
    extra[0, 1:] = extra[1:, 0] = via_airport
    return extra


def airport_legs_for(
    site: LocalScenario,
    air: Airspace,
    lanes: list[Swath],
    fly_r: float,
    radius: float,
    step: float,
    takeoff_from_xy: tuple[float, float],
) -> AirportLegs:
    """The runway legs the path stage flies (``path.airport_legs``) for a tour
    of ``lanes``: the climb fix of the runway a tour ending at
    ``takeoff_from_xy`` takes off on, and the approach fix for a tour ending at
    each lane end (the way home's heading, unless the scenario gives one)."""
    chord = radius * step
    take = build_runway(site, takeoff_from_xy, fly_r, chord, air.segment_clear)
    xy, _ = end_poses(lanes)
    approach = np.tile(np.asarray(take.approach_fix_xy, dtype=float), (len(xy), 1))
    heading = np.full(len(xy), take.heading_rad)
    if site.scenario.runway_heading_deg is None and len(xy):
        # the way home's heading from each end (as build_runway takes it), in numpy
        airport = np.asarray(take.airport_xy, dtype=float)
        d = airport - xy
        heading = np.where(np.hypot(*d.T) > 1e-6, np.arctan2(d[:, 1], d[:, 0]), 0.0)
        u = np.stack([np.cos(heading), np.sin(heading)], axis=1)
        approach = airport - take.approach_m * u
        if air.union is not None:
            climb = airport + take.climb_m * u
            a = tuple(take.airport_xy)
            for k, p in enumerate(xy):
                if air.segment_clear(tuple(approach[k]), a) and air.segment_clear(
                    a, tuple(climb[k])
                ):
                    continue
                try:  # a zone across that final or climb-out: the heading build_runway turns to
                    rwy = build_runway(
                        site, (float(p[0]), float(p[1])), fly_r, chord, air.segment_clear
                    )
                except PlanningError:  # no clear final from there: priced as the take-off's
                    approach[k], heading[k] = take.approach_fix_xy, take.heading_rad
                    continue
                approach[k], heading[k] = rwy.approach_fix_xy, rwy.heading_rad
    return AirportLegs(
        take.climb_fix_xy, take.heading_rad, take.climb_m, approach, heading, take.approach_m
    )


RUNWAY_ROUNDS = 3  # orders solved while the take-off runway follows the tour's last end


def _order_and_fly(site, air, lanes, radius, fly_r, step, graph, full=None):
    """Order the lanes and fly them; a join that cannot be flown is forbidden
    and the lanes ordered again, a lane whose end no turn reaches left out.
    With ``full`` (the lanes before their ends were trimmed) every trimmed end
    left loose by the order is flown to its full length again.
    The airport legs are priced as flown: the take-off runway's climb fix and
    the approach fix of the runway each last lane end lands on.
    Returns (path, lanes as flown, joins refused, lanes dropped)."""
    airport = (float(site.airport_xy[0]), float(site.airport_xy[1]))
    region = searchable_region(site)
    shapely.prepare(region)
    r_s = site.scenario.aircraft.sensor_radius_m
    fixed_runway = site.scenario.runway_heading_deg is not None
    base: dict[str, object] = {}

    def costs():
        xy, _ = end_poses(lanes)
        # first guess of where the tour ends (the take-off runway depends on it)
        near = xy[int(np.argmin(np.hypot(*(xy - np.asarray(airport)).T)))]
        legs = airport_legs_for(site, air, lanes, fly_r, radius, step, (near[0], near[1]))
        c = cost_matrix(lanes, airport, radius, graph, region, r_s, legs)
        if full is not None:
            c = c + loose_end_costs(lanes, full, r_s, airport)
            np.fill_diagonal(c, 0.0)
        base["legs"] = legs
        return c

    def take_off_from(c, end_xy):
        """``c`` with the take-off of the runway a tour ending at ``end_xy`` takes."""
        legs = base["legs"]
        new = airport_legs_for(site, air, lanes[:0], fly_r, radius, step, end_xy)
        if new.climb_heading_rad == legs.climb_heading_rad and new.climb_xy == legs.climb_xy:
            return c
        xy, h_in = end_poses(lanes)
        moved = AirportLegs(
            new.climb_xy,
            new.climb_heading_rad,
            new.climb_m,
            legs.approach_xy,
            legs.approach_heading_rad,
            legs.approach_m,
        )
        out = c.copy()
        out[0, 1:] += airport_leg_costs(moved, xy, h_in, radius)[0]
        out[0, 1:] -= airport_leg_costs(legs, xy, h_in, radius)[0]
        return out

    def last_end(order):
        i, rev = order[-1]
        w = lanes[i]
        return w.a if rev else w.b

    def solve(c):
        if fixed_runway:
            return order_lanes(c, len(lanes))
        best = None
        guess = c
        # the guesses differ from c in the take-off row only, and a later round
        # may come back to an earlier one's: each is solved once
        solved: dict[bytes, list[tuple[int, bool]]] = {}
        # beyond MANY_LANES the airport legs weigh little beside the lanes: one round
        for _ in range(RUNWAY_ROUNDS if len(lanes) <= MANY_LANES else 1):
            key = guess[0].tobytes()
            if key not in solved:
                solved[key] = order_lanes(guess, len(lanes))
            order = solved[key]
            end = last_end(order)
            own = take_off_from(c, end)  # the take-off this order would fly
            cost = tour_cost(own, order)
            if best is None or cost < best[0]:
                best = (cost, order)
            if own is guess or np.array_equal(own[0], guess[0]):
                break
            guess = own
        return best[1]

    c = costs()
    refused = 0
    fails: dict[int, int] = {}
    dropped = 0
    while True:
        order = solve(c)
        flying = lanes if full is None else loose_ends_restored(lanes, full, order, r_s)
        try:
            path, flown = fly_lanes(site, air, flying, order, radius, fly_r, step)
            break
        except JoinError as exc:
            # that pair of lane ends cannot be joined: forbid it and order again
            refused += 1
            if refused > MAX_REFUSED or len(lanes) < 2:
                raise
            (i, ri), (j, rj) = order[exc.k], order[exc.k + 1]
            u = 1 + 2 * i if ri else 2 + 2 * i
            v = 2 + 2 * j if rj else 1 + 2 * j
            # blame the lane whose end is nearer a zone
            ends = {i: lanes[i].a if ri else lanes[i].b, j: lanes[j].b if rj else lanes[j].a}
            worst = min(ends, key=lambda k: air.union.distance(shapely.points(*ends[k])))
            fails[worst] = fails.get(worst, 0) + 1
            if fails[worst] >= DROP_AFTER or lanes[worst].length_m < 2.0 * radius:
                # a lane end no turn can reach (hemmed in by a zone): leave it out
                lanes = lanes[:worst] + lanes[worst + 1 :]
                if full is not None:
                    full = full[:worst] + full[worst + 1 :]
                fails = {}
                dropped += 1
                c = costs()
                continue
            c[u, v] = c[v, u] = 50.0 * float(c.max())
    return path, flown, refused, dropped


def _lanes_key(lanes: list[Swath]) -> tuple:
    """``lanes`` exactly (coordinates by their bits: -0.0 is not 0.0), as a dict key."""
    xy = np.asarray([(*w.a, *w.b, w.spacing_m) for w in lanes], dtype=float)
    return xy.tobytes(), tuple((w.part, w.row, w.gaps) for w in lanes)


def _rank(score) -> float:
    """Candidates are compared by flown J: k2 prices what a trim leaves
    unswept against the flight it saves, as the headline does."""
    return score.J


def _pick(scored: list) -> tuple:
    """The lowest flown J; of candidates within ``TIE_J`` of it, the one that
    leaves least unswept (at the paper's k2 = 5 a corner reached or left is
    nearly a tie, and the water is worth more to whoever is in it)."""
    low = min(_rank(c[0]) for c in scored)
    near = [c for c in scored if _rank(c[0]) <= low * (1.0 + TIE_J)]
    return min(near, key=lambda c: (c[0].missed_rate, _rank(c[0])))


def _left_out(cand: tuple, attempt, r_s: float, cpu_started: float) -> tuple:
    """``cand`` (score, trim, flown, lanes, label) with its short lanes left
    out one at a time, shortest first, while flown J drops, and the number
    left out. ``attempt(lanes, trim)`` orders, flies and scores a lane set."""
    best, left_out = cand, 0
    small = sorted(
        (w for w in cand[3] if w.length_m < DROP_SHORTER_THAN * r_s), key=lambda w: w.length_m
    )
    for w in small[:MAX_LEAVE_OUT_TRIALS] if len(cand[3]) <= MANY_LANES else []:
        if time.process_time() - cpu_started > IMPROVE_S:
            break
        base = [v for v in best[3] if v is not w]
        if not base:
            break
        try:
            score, got = attempt(base, best[1])
        except PlanningError:
            continue
        if _rank(score) < _rank(best[0]):
            best = (score, best[1], got, base, best[4])
            left_out += 1
    return (*best, left_out)


def _filled(cand: tuple, full, attempt, pocket_fill, rescore, cpu_started: float):
    """``cand`` (judge score, trim, flown, lanes, label) with lanes added, one
    pocket at a time, where its flown path leaves water unswept (a wedge
    beside a zone, a band a trimmed turn did not reach), while flown J drops;
    ``full``: its score on the full lattice, whose pockets are looked at.
    ``pocket_fill(score, flown)`` gives each pocket's lanes, largest first;
    ``rescore(flown)`` scores a flown candidate on the full lattice.
    Returns (its full score, flown, extra lanes) or None when no pocket's
    lanes pay."""
    judge, trim, got, base, _ = cand
    extra: tuple[Swath, ...] = ()
    for _ in range(MAX_FILL_ROUNDS):
        step = None
        for lanes in pocket_fill(full, got):
            if time.process_time() - cpu_started > IMPROVE_S:
                break
            try:
                score, flown = attempt(base, trim, extra + lanes)
            except PlanningError:
                continue
            if _rank(score) < _rank(judge):
                step = (score, flown, extra + lanes)
                break
        if step is None:
            break
        judge, got, extra = step
        full = rescore(got)  # whose pockets the next round looks at
    return (full, got, extra) if extra else None


class SweepPlanner:
    """Continuous lanes, ordered as a TSP on the true turn and detour costs."""

    name = "sweep"

    def plan_path(self, site: LocalScenario, grid: Grid | None = None) -> PathPlan:
        started = time.perf_counter()
        cpu_started = time.process_time()
        fly_r, step = _settings(site)
        _check_turn_size(site, fly_r)
        radius = plan_radius_m(fly_r, step)
        air = Airspace([z.keep_out for z in site.zones], inner_margin_m=radius - fly_r)
        lane_sets = sweep_lanes(site, air, radius)[:LANE_SETS]
        if not lane_sets:
            raise PlanningError(
                "no lane fits in the searchable water with room to turn",
                "reduce the turn radius or the zones' margins",
            )
        graph = air.graph(air.inner_margin_m + 1.0) if air.union is not None else None
        r_s = site.scenario.aircraft.sensor_radius_m
        # candidates are compared on a coarser lattice than the full score (same measure)
        spacing_m = max(
            lattice_spacing_m(float(searchable_region(site).area), r_s),
            min(math.sqrt(float(searchable_region(site).area) / JUDGE_POINTS), r_s / 1.5),
        )

        # lane sets made differently, or trimmed differently, can come out the
        # same: each (lanes, full lanes) is ordered, flown and scored once
        attempts: dict[tuple, tuple | PlanningError] = {}

        def attempt(base: list[Swath], trim: float, extra: tuple[Swath, ...] = ()):
            # ``extra``: lanes sweeping what a flown candidate missed, never trimmed
            lanes = trimmed(site, base, abs(trim) * r_s, air.union) + list(extra)
            # negative: trimmed only where joined along the edge to a neighbouring lane
            full = base + list(extra) if trim < 0 else None
            key = (_lanes_key(lanes), None if full is None else _lanes_key(full))
            if key not in attempts:
                try:
                    got = _order_and_fly(site, air, lanes, radius, fly_r, step, graph, full=full)
                    score = score_lines(site, search_runs(got[0]), got[0].length_m(), spacing_m)
                    attempts[key] = (score, got)
                except PlanningError as exc:
                    attempts[key] = exc
            found = attempts[key]
            if isinstance(found, PlanningError):
                raise found
            return found

        tried = []
        failure: PlanningError | None = None

        def run(lanes: list[Swath], trim: float, label: str) -> None:
            nonlocal failure
            try:
                score, got = attempt(lanes, trim)
            except PlanningError as exc:  # this candidate cannot be flown; others may
                failure = failure or exc
                return
            tried.append((score, trim, got, lanes, label))

        if len(lane_sets[0][1]) > MANY_LANES:
            # many lanes: each candidate costs seconds and the airport legs and
            # edges weigh little; the plain set alone, at two trims first (then
            # at the rest, as the best set: at 10,000 cells the trims that won
            # were -0.75 and 1 r_s)
            for trim in MANY_LANES_TRIMS:
                run(lane_sets[0][1], trim, lane_sets[0][0])
            lane_sets = []
        # the lane sets compared at the first trims, then the best one at the rest
        for n_set, (label, lanes) in enumerate(lane_sets):
            if n_set and time.process_time() - cpu_started > 0.5 * IMPROVE_S:
                break
            for trim in END_TRIMS[:SET_TRIMS]:
                run(lanes, trim, label)
        # the best sets (``AGAIN_SETS``, by their best flown J so far), and the
        # first by the estimate, at the other trims: a set's best trim may be
        # one of the others
        again: list[tuple[str, list[Swath]]] = []
        for cand in sorted(tried, key=lambda c: _rank(c[0])):
            if len(again) >= AGAIN_SETS:
                break
            if all(cand[3] is not lanes for _, lanes in again):
                again.append((cand[4], cand[3]))
        if lane_sets and all(lane_sets[0][1] is not lanes for _, lanes in again):
            again.append(lane_sets[0])
        for label, lanes in again:
            for trim in END_TRIMS[SET_TRIMS:]:
                run(lanes, trim, label)
        if not tried:
            raise failure
        # lanes whose water is not worth the flight to them (a sliver beside a
        # zone, a pocket mopped up): left out one at a time while flown J drops,
        # in the pick and in the best other lane sets (a set whose short lanes
        # cost it the lead can win without them: gen07's lanes turned 90
        # degrees came 6-7 % behind with a short lane that looped); the
        # finalists are then scored on the full lattice, which decides: the
        # judge's coarser lattice is a few thousandths of J off, about what
        # separates them
        finalists = [_pick(tried)]
        lowest = min(_rank(c[0]) for c in tried)
        for cand in sorted(tried, key=lambda c: _rank(c[0])):
            if len(finalists) >= FINALISTS and _rank(cand[0]) > lowest * (1.0 + FINALISTS_WITHIN):
                break
            if all(_lanes_key(cand[3]) != _lanes_key(f[3]) for f in finalists):
                finalists.append(cand)
        blocked = _blocked(air)
        kept: dict = {}
        area_m2, k1, k2, _ = weights(site)

        def rescore(got):
            return score_lines(site, search_runs(got[0]), got[0].length_m())

        def pocket_fill(score, got) -> list[tuple[Swath, ...]]:
            """Lanes for each pocket the flown candidate ``got`` (scored
            ``score``) left unswept, largest first; a pocket whose water is
            worth less than the flight out to its lanes, k2 x its area against
            k1 x (their distance from the flown path + their length), is not
            tried (a screen, not a bound: a join passing near can take them in
            for less)."""
            raster = score.raster
            runs = [xy for xy in search_runs(got[0]) if len(xy) > 1]
            flown_path = shapely.multilinestrings(runs)
            out = []
            for k, pocket in enumerate(raster.pockets(raster.passes == 0)):
                if len(out) >= MAX_FILL_TRIALS or pocket.area < FILL_MIN_RS2 * r_s * r_s:
                    break
                lanes = pocket_lanes(pocket, r_s, radius, -1 - k)
                lanes = pull_back(air, clip_to_free(lanes, blocked), radius, kept)
                if not lanes:
                    continue
                reach = min(float(shapely.distance(flown_path, w.line())) for w in lanes)
                if k2 * pocket.area / area_m2 > k1 * (reach + sum(w.length_m for w in lanes)):
                    out.append(tuple(lanes))
            return out

        finals = []
        for n_final, cand in enumerate(finalists):
            if n_final and time.process_time() - cpu_started > IMPROVE_S:
                break
            score, trim, got, lanes, label, left_out = _left_out(cand, attempt, r_s, cpu_started)
            full = rescore(got)
            finals.append((full, trim, got, lanes, label, left_out, 0))
            if len(lanes) > MANY_LANES:
                continue
            filled = _filled(
                (score, trim, got, lanes, label), full, attempt, pocket_fill, rescore, cpu_started
            )
            if filled is not None:
                full, got, extra = filled
                finals.append((full, trim, got, lanes, label, left_out, len(extra)))
        best = _pick(finals)
        elapsed = time.perf_counter() - started
        # the next best finals, for the tracking stage to fly where the
        # pick's predicted track misses its bounds (sarmission.trackplan)
        runners_up = []
        for final in sorted(finals, key=lambda f: _rank(f[0])):
            if len(runners_up) >= RUNNERS_UP or _rank(final[0]) > _rank(best[0]) * (
                1.0 + RUNNERS_UP_WITHIN
            ):
                break
            if all(final[2][0] is not f[2][0] for f in [best, *runners_up]):
                runners_up.append(final)
        return replace(
            self._path_plan(best, elapsed),
            runners_up=tuple(self._path_plan(f, elapsed) for f in runners_up),
        )

    def _path_plan(self, final: tuple, elapsed: float) -> PathPlan:
        """A final (full score, trim, flown, lanes, label, left out, filled) as a PathPlan."""
        _, trim, (path, flown, refused, dropped), _, label, left_out, filled_n = final
        return PathPlan(
            method=self.name,
            path=path,
            plan_time_s=elapsed,
            notes=(
                f"{len(flown)} lanes, {label}, ends at the area edge trimmed by {trim:g} r_s, "
                f"{refused} join(s) re-ordered round, {dropped} dropped, "
                f"{left_out} short left out on flown J"
                + (
                    f", {filled_n} added where the flown path left water unswept"
                    if filled_n
                    else ""
                )
            ),
            lanes=tuple(flown),
        )
