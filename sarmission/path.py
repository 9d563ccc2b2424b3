"""Cell route -> a polyline a fixed-wing aircraft can fly.

Construction
------------
1. The route's cells (consecutive repeats dropped) are cut into *lanes*: runs of
   cells joined by straight 4-neighbour steps in one direction whose
   centre-to-centre flight is clear of every keep-out. A lane ends where the
   direction changes, the route jumps, or a zone is in the way; the next lane
   starts at the next cell. A one-cell lane has no direction of its own: it gets
   the heading (one of eight compass points, or straight from / to its
   neighbours) that makes the two Dubins turns next to it shortest.
2. Each lane is flown straight through its cell centres. The end pose of one
   lane (last centre, heading) is joined to the start pose of the next by the
   shortest Dubins path that is clear of the keep-outs, or when none is, by the
   zone-free transit of :meth:`sarmission.transit.Airspace.transit`. With lanes
   2 r_s apart and r_min > r_s the Dubins turn is the bulb (RLR / LRL); lanes are
   flown in the route's order (no skip-lane reordering: the route is the
   planner's). With ``zone_room_m`` (the room beside the zones the tracking
   stage asks for, sarmission.trackplan) each join keeps out of the
   keep-outs grown by it where it can, pulling the lanes' ends back along
   them (a one-cell lane's point away from the zone) by up to r_s for it.
3. Take-off and landing are lanes on the runway heading (:mod:`sarmission.runway`):
   airport -> climb fix, and approach fix -> airport. The climb fix -> first
   lane (TRANSIT_OUT) and last lane -> approach fix (TRANSIT_HOME) are transits.
4. The resulting curve (straights and arcs) is turned into waypoints.

Waypoints and the fillet rule
-----------------------------
The mission stage checks each interior vertex with :func:`corner_fillet_radii`:
half the shorter neighbouring chord over tan(half the heading change) must be at
least the flown radius r = r_min * turn_radius_factor. Arcs are therefore planned
at R = r / cos(dpsi / 2), dpsi = MissionSettings.heading_step_deg (40 degrees by
default: an L1-guided ArduPlane tracks arcs best at about 30-45 degrees of
heading change per waypoint; denser points only cost mission items). The curve
is cut at every straight of length >= R dpsi (each such straight is one chord);
every other stretch (arcs, short straights, one-cell lanes) is sampled at equal
arc-length steps l <= R dpsi. For a curve of curvature <= 1/R, two consecutive
chords of equal arc length l turn by at most l / R and are each at least the
chord 2 R sin(l / 2R) of the circle, so every vertex's fillet is at least
R cos(l / 2R) >= r; at a long straight the bound only improves. On arcs the
polyline and the aircraft's fillets run up to R (1 - cos(dpsi / 2)) inside the
planned arc: the keep-out checks of the transit stage include that strip.

Phases: points before the first cell centre are TRANSIT_OUT, after the last
cell centre TRANSIT_HOME; the vertex at or just before the first centre and the
vertex at or just after the last one are already / still SEARCH, so the SEARCH
polyline covers every route cell.

Infeasibility (PlanningError): an empty route; a route cell outside the grid or
whose centre is inside a keep-out; a cell no zone-free transit reaches; a turn
radius so large that turns leave the search area by more than the area's size:
2 r (how far a bulb turn reaches beyond a lane's end) > sqrt(area), the side of
a square of the same area.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np
import shapely
import shapely.ops
from shapely.geometry import LineString, Point

from sarmission.dubins import Piece, Pose, shortest_dubins, wrap_pi
from sarmission.errors import PlanningError, ScenarioError
from sarmission.runway import build_runway
from sarmission.scenario import outer_buffer
from sarmission.stages import NO_HOOKS, StageHooks
from sarmission.transit import Airspace, _Option
from sarmission.types import Cell, CellRoute, FlightPath, Grid, LocalScenario, PathPoint, Phase

_AIRSPACES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_JOINS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # per Airspace, see _join

_STEPS = {(1, 0): 0.0, (0, 1): math.pi / 2, (-1, 0): math.pi, (0, -1): -math.pi / 2}


@dataclass(frozen=True)
class Lane:
    """Cells flown in one straight line, centre to centre."""

    cells: tuple[Cell, ...]
    heading_rad: float | None  # None: a single cell, heading chosen later


def corner_fillet_radii(xy) -> np.ndarray:
    """The largest turn radius that fits at each interior vertex of a polyline.

    At vertex i with heading change theta (radians, 0..pi) and neighbouring
    chords a, b (metres): min(a, b) / 2 / tan(theta / 2), so each fillet uses at
    most half of each chord. Straight-through vertices give inf; a vertex with
    a zero-length chord, or a full reversal, gives 0. Shape (n - 2,).
    """
    pts = np.asarray(xy, dtype=float).reshape(-1, 2)
    if len(pts) < 3:
        return np.zeros(0)
    d = np.diff(pts, axis=0)
    length = np.hypot(d[:, 0], d[:, 1])
    h = np.arctan2(d[:, 1], d[:, 0])
    turn = np.abs((h[1:] - h[:-1] + np.pi) % (2 * np.pi) - np.pi)
    shorter = np.minimum(length[:-1], length[1:])
    with np.errstate(divide="ignore", invalid="ignore"):
        r = shorter / 2.0 / np.tan(turn / 2.0)
    r = np.where(turn < 1e-12, np.inf, r)
    r = np.where(shorter <= 0.0, 0.0, r)
    return np.where(np.isfinite(r) | np.isinf(r), r, 0.0)


def plan_radius_m(fly_radius_m: float, heading_step_rad: float) -> float:
    """Radius to plan arcs at so that their waypoint polyline is flyable at
    ``fly_radius_m`` with ``heading_step_rad`` of heading change per waypoint."""
    return fly_radius_m / math.cos(heading_step_rad / 2.0) * (1.0 + 1e-9)


def discretize(
    pieces: list[Piece], radius_m: float, step_rad: float
) -> tuple[np.ndarray, np.ndarray]:
    """Waypoints of a C1 curve whose arcs have radius >= ``radius_m``.

    Returns (xy (n, 2), s (n,) arc length of each point along the curve). See the
    module docstring for why every vertex is flyable at radius_m cos(step / 2).
    """
    if not pieces:
        return np.zeros((0, 2)), np.zeros(0)
    l_max = radius_m * step_rad
    pts = [pieces[0].start.xy]
    ss = [0.0]
    chain: list[Piece] = []
    chain_s0 = 0.0
    s_total = 0.0

    def flush() -> None:
        total = sum(p.length_m for p in chain)
        if total <= 1e-9:
            return
        n = math.ceil(total / l_max)
        ends = np.cumsum([p.length_m for p in chain])
        j = 0
        for k in range(1, n + 1):
            s = total * k / n
            while j < len(chain) - 1 and s > ends[j]:
                j += 1
            local = min(chain[j].length_m, max(0.0, s - (ends[j] - chain[j].length_m)))
            pts.append(chain[j].pose_at(local).xy)
            ss.append(chain_s0 + s)

    for p in pieces:
        if p.kind == "S" and p.length_m >= l_max:
            flush()
            chain = []
            s_total += p.length_m
            pts.append(p.end().xy)
            ss.append(s_total)
            chain_s0 = s_total
        else:
            chain.append(p)
            s_total += p.length_m
    flush()
    return np.asarray(pts, dtype=float), np.asarray(ss, dtype=float)


def _steps(grid: Grid, air: Airspace, cells: list[Cell]) -> np.ndarray:
    """For each consecutive pair of ``cells``: is it a straight 4-neighbour step
    (not a blocked pair, its centre-to-centre flight clear)? All pairs at once."""
    if len(cells) < 2:
        return np.zeros(0, dtype=bool)
    ij = np.asarray(cells, dtype=np.int64)
    d = np.abs(np.diff(ij, axis=0)).sum(axis=1)
    ok = d == 1
    if grid.blocked:
        for k in np.nonzero(ok)[0]:
            if frozenset((cells[k], cells[k + 1])) in grid.blocked:
                ok[k] = False
    idx = np.nonzero(ok)[0]
    if len(idx):
        size = grid.cell_size_m
        cx = grid.origin_x_m + (ij[:, 0] + 0.5) * size
        cy = grid.origin_y_m + (ij[:, 1] + 0.5) * size
        a = np.stack([cx[idx], cy[idx]], axis=1)
        b = np.stack([cx[idx + 1], cy[idx + 1]], axis=1)
        ok[idx] = air.segments_clear(a, b)
    return ok


def split_lanes(grid: Grid, air: Airspace, cells: list[Cell]) -> list[Lane]:
    """Cut a route (no consecutive repeats) into straight lanes, in order."""
    lanes: list[Lane] = []
    cur = [cells[0]]
    step: tuple[int, int] | None = None
    is_step = _steps(grid, air, cells)
    for k, (a, b) in enumerate(zip(cells[:-1], cells[1:], strict=False)):
        d = (b[0] - a[0], b[1] - a[1])
        if (step is None or d == step) and is_step[k]:
            cur.append(b)
            step = d
        else:
            lanes.append(Lane(tuple(cur), None if step is None else _STEPS[step]))
            cur, step = [b], None
    lanes.append(Lane(tuple(cur), None if step is None else _STEPS[step]))
    return lanes


def _choose_headings(grid: Grid, lanes: list[Lane], radius_m: float) -> list[Lane]:
    """Give every one-cell lane the heading that makes its two turns shortest."""
    out = list(lanes)
    for i, lane in enumerate(out):
        if lane.heading_rad is not None:
            continue
        c = grid.center(lane.cells[0])
        prev = _end_pose(grid, out[i - 1]) if i > 0 else None
        nxt = None
        if i + 1 < len(out):
            nl = out[i + 1]
            h = nl.heading_rad
            nc = grid.center(nl.cells[0])
            if h is None:
                h = math.atan2(nc[1] - c[1], nc[0] - c[0])
            nxt = Pose(nc[0], nc[1], h)
        options = [k * math.pi / 4 for k in range(8)]
        if prev is not None and (prev.x_m, prev.y_m) != c:
            options.append(math.atan2(c[1] - prev.y_m, c[0] - prev.x_m))
        if nxt is not None and nxt.xy != c:
            options.append(math.atan2(nxt.y_m - c[1], nxt.x_m - c[0]))

        def cost(h: float, c=c, prev=prev, nxt=nxt) -> float:
            pose = Pose(c[0], c[1], h)
            total = 0.0
            if prev is not None:
                total += shortest_dubins(prev, pose, radius_m).length_m
            if nxt is not None:
                total += shortest_dubins(pose, nxt, radius_m).length_m
            return total

        out[i] = Lane(lane.cells, min(options, key=cost))
    return out


def _join(
    air: Airspace,
    stations: list[list[Pose]],
    i: int,
    radius_m: float,
    reach_m: float,
    far_m: float,
    joins: list[list[Piece]],
) -> list[Piece]:
    """The flight from lane i's last station to lane i + 1's first one.

    When the lane poses leave no flyable way (a zone right ahead of a lane's
    end, closer than the turn needs), the heading over lane i's last centre
    and / or lane i + 1's first centre is freed (16 choices): the aircraft then
    starts turning up to three centres before the last one, or is still turning
    over the first ones, passing the centres in between within ``reach_m``.
    The changed stations are written back into ``stations``.
    """
    a_lane, b_lane = stations[i], stations[i + 1]
    try:
        return air.transit(a_lane[-1], b_lane[0], radius_m, last_resort=False)
    except PlanningError as exc:
        first_error = exc
    # a join reads (and may change) at most four stations each side, the
    # previous join and the station before a one-cell lane: routes flown over
    # one scenario (the lane candidates of a planner) share many joins
    before = stations[i - 1][-1] if i > 0 and len(a_lane) == 1 else None
    key = (
        tuple(a_lane[-4:]),
        tuple(b_lane[:4]),
        before,
        tuple(joins[i - 1]) if before is not None else None,
        i == 0,
        radius_m,
        reach_m,
        far_m,
    )
    memo = _JOINS.setdefault(air, {})
    found = memo.get(key)
    if found is None:
        try:
            mid = _bent_join(air, stations, i, radius_m, reach_m, far_m, joins, first_error)
            found = (
                mid,
                a_lane[-4:],
                b_lane[:4],
                list(joins[i - 1]) if before is not None else None,
            )
        except PlanningError as exc:
            found = exc
        memo[key] = found
    if isinstance(found, PlanningError):
        raise PlanningError(found.cause, found.fix) from None
    mid, a_end, b_start, prev = found
    a_lane[-len(a_end) :] = a_end
    b_lane[: len(b_start)] = b_start
    if prev is not None:
        joins[i - 1] = list(prev)
    return list(mid)


BENT_BATCH = 32  # combos of a bent join whose transits are prepared at once


def _bent_join(
    air: Airspace,
    stations: list[list[Pose]],
    i: int,
    radius_m: float,
    reach_m: float,
    far_m: float,
    joins: list[list[Piece]],
    first_error: PlanningError,
) -> list[Piece]:
    """:func:`_join` when the lane poses leave no flyable way: the stations
    changed are written back into ``stations`` (and ``joins[i - 1]``)."""
    a_lane, b_lane = stations[i], stations[i + 1]
    before = stations[i - 1][-1] if i > 0 and len(a_lane) == 1 else None
    a0, b0 = a_lane[-1], b_lane[0]
    turns = [k * math.pi / 8 for k in range(1, 16)]
    near_m = 2.0 * radius_m
    a_turns = turns + [h - a0.heading_rad for h in air.edge_headings(a0.xy, near_m)]
    b_turns = turns + [h - b0.heading_rad for h in air.edge_headings(b0.xy, near_m)]
    _prepare_bent(
        air, a_lane, [Pose(a0.x_m, a0.y_m, a0.heading_rad + h) for h in a_turns], True, radius_m
    )
    _prepare_bent(
        air, b_lane, [Pose(b0.x_m, b0.y_m, b0.heading_rad + h) for h in b_turns], False, radius_m
    )
    leads = [(0.0, a0, 0)]
    for h in a_turns:
        pa = Pose(a0.x_m, a0.y_m, a0.heading_rad + h)
        if len(a_lane) >= 2:
            lead = _bent(air, a_lane, pa, radius_m, reach_m, at_end=True)
            if lead is not None:
                leads.append((lead[0], pa, lead[1]))
        elif i == 0 or before is not None:
            # a one-cell lane: its heading is free if the way into it can follow
            leads.append((0.0, pa, 0))
    tails = [(0.0, b0, 0)]
    for h in b_turns:
        pb = Pose(b0.x_m, b0.y_m, b0.heading_rad + h)
        if len(b_lane) >= 2:
            tail = _bent(air, b_lane, pb, radius_m, reach_m, at_end=False)
            if tail is not None:
                tails.append((tail[0], pb, tail[1]))
        else:
            tails.append((0.0, pb, 0))
    floor_m = math.dist(a0.xy, b0.xy)
    combos = sorted(
        ((la + lb, pa, ka, pb, kb) for la, pa, ka in leads for lb, pb, kb in tails),
        key=lambda c: c[0],
    )
    best: tuple | None = None
    prepared = 0
    for n, (extra, pa, ka, pb, kb) in enumerate(combos):
        if best is not None and extra + floor_m >= best[0]:
            break
        if n >= prepared:
            # the Dubins pairs of the next combos' transits in one batch
            # (most searches stop after a few dozen)
            prepared = n + BENT_BATCH
            air.prepare_transits([(c[1], c[3]) for c in combos[n:prepared]], radius_m)
        if (
            best is not None
            and (before is None or pa is a0)
            and extra + shortest_dubins(pa, pb, radius_m).length_m >= best[0] + 1e-6
        ):
            # no transit is shorter than the Dubins path that ignores the
            # zones: this one cannot beat the best (the metre's millionth
            # covers the rounding of a sum of pieces; with a redone previous
            # join, which may come out shorter, no such bound holds)
            continue
        try:
            mid = air.transit(pa, pb, radius_m, last_resort=False)
            redo = None
            if before is not None and pa is not a0:
                redo = air.transit(before, pa, radius_m, last_resort=False)
                extra += sum(p.length_m for p in redo) - sum(p.length_m for p in joins[i - 1])
        except PlanningError:
            continue
        total = extra + sum(p.length_m for p in mid)
        if best is None or total < best[0]:
            best = (total, pa, ka, pb, kb, mid, redo)
    if best is None:
        best = _join_off_centre(air, a_lane, b_lane, radius_m, far_m, i == 0)
    if best is None and before is not None:
        # a one-cell lane no flight passes over at any heading (a zone a few
        # centimetres off its centre): flown past, the way into it redone
        best = _join_off_centre(air, a_lane, b_lane, radius_m, far_m, False, before)
    if best is None:
        raise first_error
    _, pa, ka, pb, kb, mid, redo = best
    if redo is not None:
        joins[i - 1] = redo
    # stations passed while turning keep their place but lose their heading
    for k in range(1, ka):
        a_lane[-1 - k] = Pose(a_lane[-1 - k].x_m, a_lane[-1 - k].y_m, math.nan)
    for k in range(1, kb):
        b_lane[k] = Pose(b_lane[k].x_m, b_lane[k].y_m, math.nan)
    a_lane[-1], b_lane[0] = pa, pb
    return mid


def _join_off_centre(
    air: Airspace,
    a_lane: list[Pose],
    b_lane: list[Pose],
    radius_m: float,
    reach_m: float,
    free_a: bool,
    before: Pose | None = None,
) -> tuple | None:
    """Last resort of :func:`_join`: a lane end whose centre cannot be flown
    over at any heading (a zone just ahead, closer than the turn needs) is
    flown past instead, at a pose within ``reach_m`` of the centre (8
    directions, 16 headings), bent to the lane 1..3 stations on as in
    :func:`_bent`; the transit between is :meth:`Airspace.roundabout`, from all
    the lead options to all the tail options at once. Returns the ``best``
    tuple of :func:`_join` or None.

    ``before`` (a one-cell lane i, after the first): lane i's station is
    what moves, each pose reached from ``before`` (the previous lane's end)
    by a transit, which the ``best`` tuple carries as the join to redo."""

    def near(p: Pose, lane: list[Pose], at_end: bool) -> list[tuple[float, Pose, int]]:
        headings = [k * math.pi / 8 for k in range(16)]
        if len(lane) < 2:  # the airport or a one-cell lane: only its heading is free
            if at_end and not free_a:
                return []
            return [(0.0, Pose(p.x_m, p.y_m, h), 0) for h in headings]
        out = []
        for d in (0.0, 0.5 * reach_m, reach_m) if reach_m > 0.0 else (0.0,):
            for j in range(8 if d else 1):
                x = p.x_m + d * math.cos(j * math.pi / 4)
                y = p.y_m + d * math.sin(j * math.pi / 4)
                if air.contains((x, y)):
                    continue
                for h in headings:
                    q = Pose(x, y, h)
                    if not air._escapes(q, radius_m, arriving=not at_end):
                        continue
                    bent = _bent(air, lane, q, radius_m, reach_m, at_end=at_end)
                    if bent is not None:
                        out.append((bent[0], q, bent[1]))
        # the cheapest few: every option is a goal (or source) of the search
        return sorted(out, key=lambda o: o[0])[:24]

    def moved(p: Pose) -> list[tuple[float, Pose, int, list[Piece] | None]]:
        out = []
        for d in (0.5 * reach_m, reach_m) if reach_m > 0.0 else ():
            for j in range(8):
                x = p.x_m + d * math.cos(j * math.pi / 4)
                y = p.y_m + d * math.sin(j * math.pi / 4)
                if air.contains((x, y)):
                    continue
                for k in range(16):
                    q = Pose(x, y, k * math.pi / 8)
                    if not (air._escapes(q, radius_m) and air._escapes(q, radius_m, True)):
                        continue
                    try:
                        redo = air.transit(before, q, radius_m, last_resort=False)
                    except PlanningError:
                        continue
                    out.append((sum(r.length_m for r in redo), q, 0, redo))
        return sorted(out, key=lambda o: o[0])[:24]

    a0, b0 = a_lane[-1], b_lane[0]
    if before is None:
        leads = [(c, p, k, None) for c, p, k in [(0.0, a0, 0), *near(a0, a_lane, True)]]
    else:
        leads = moved(a0)
    tails = [(0.0, b0, 0)] + near(b0, b_lane, False)
    found = air.roundabout(
        [(c, _Option(p)) for c, p, _, _ in leads],
        [(c, _Option(p)) for c, p, _ in tails],
        radius_m,
    )
    if found is None:
        return None
    ia, ib, mid = found
    (la, pa, ka, redo), (lb, pb, kb) = leads[ia], tails[ib]
    return (la + lb + sum(p.length_m for p in mid), pa, ka, pb, kb, mid, redo)


def _prepare_bent(
    air: Airspace, lane: list[Pose], poses: list[Pose], at_end: bool, radius_m: float
) -> None:
    """Solve at once the Dubins pairs :func:`_bent` will ask for ``poses``."""
    if len(lane) < 2:
        return
    others = []
    for k in range(1, min(3, len(lane) - 1) + 1):
        other = lane[-1 - k] if at_end else lane[k]
        if math.isnan(other.heading_rad):
            break
        others.append(other)
    pairs = [(o, p) if at_end else (p, o) for p in poses for o in others]
    air.prepare_pairs(pairs, radius_m)


def _bent(
    air: Airspace, lane: list[Pose], pose: Pose, radius_m: float, reach_m: float, at_end: bool
) -> tuple[float, int] | None:
    """Cost of flying the lane into (at_end) or out of ``pose`` with a Dubins
    path from / to a station 1..3 steps away: (length beyond the straight lane,
    steps), or None."""
    best: tuple[float, int] | None = None
    for k in range(1, min(3, len(lane) - 1) + 1):
        other = lane[-1 - k] if at_end else lane[k]
        if math.isnan(other.heading_rad):
            break
        a, b = (other, pose) if at_end else (pose, other)
        path = air.best_dubins([a], [b], radius_m)
        if path is None:
            continue
        between = lane[-k:-1] if at_end else lane[1:k]
        if between:
            line = LineString(path.sample(radius_m * 0.1))
            if any(line.distance(Point(p.xy)) > reach_m for p in between):
                continue
        extra = path.length_m - math.dist(a.xy, b.xy)
        if best is None or extra < best[0]:
            best = (extra, k)
    return best


ROOM_BATCH = 64  # combos of a join kept out of the room whose transits are prepared at once
PULL_STEPS = 8  # a lane end beside a zone is pulled back in steps of r_s / 8, up to r_s


def _join_with_room(
    air: Airspace,
    roomy: Airspace | None,
    stations: list[list[Pose]],
    i: int,
    radius_m: float,
    reach_m: float,
    far_m: float,
    joins: list[list[Piece]],
    pull_max_m: float,
) -> list[Piece]:
    """:func:`_join`, kept out of ``roomy`` (the keep-outs grown by the room
    the autopilot's track needs beside a zone) where it can be: as the lanes
    end, else with the search lanes' ends pulled back along them (the end of
    lane i, the start of lane i + 1) by up to ``pull_max_m`` (r_s, so the end
    cell's centre stays within the sensor's reach of the lane), the least
    total pull first; else in ``air`` as the lanes end (the tracking stage
    then finds the track too close and says so)."""
    if roomy is None:
        return _join(air, stations, i, radius_m, reach_m, far_m, joins)
    a0, b0 = stations[i][-1], stations[i + 1][0]
    onward = None
    if len(stations[i + 1]) == 1 and i + 2 < len(stations):
        # a one-cell lane is also where the next join starts: it must leave from there
        onward = _lane_starts(air, roomy, stations, i + 2, pull_max_m)
        onward = [q for _, q in onward if not roomy.contains(q.xy)]
    if not roomy.contains(a0.xy) and not roomy.contains(b0.xy):
        saved = (list(stations[i]), list(stations[i + 1]), list(joins[i - 1]) if i else None)
        try:
            pieces = _join(roomy, stations, i, radius_m, reach_m, far_m, joins)
            if onward is None or _leaves(roomy, stations[i + 1][0], onward, radius_m):
                return pieces
        except PlanningError:
            pass
        stations[i][:], stations[i + 1][:] = saved[0], saved[1]
        if saved[2] is not None:
            joins[i - 1] = saved[2]
    leads = _pulled_ends(stations[i], True, pull_max_m) if i >= 1 else [(0.0, a0)]
    tails = _lane_starts(air, roomy, stations, i + 1, pull_max_m)
    combos = sorted(((da + db, pa, pb) for da, pa in leads for db, pb in tails), key=lambda c: c[0])
    inside: dict[tuple[float, float], bool] = {}  # roomy.contains, per point (few per join)

    def clear(c: tuple) -> bool:
        for p in (c[1].xy, c[2].xy):
            if p not in inside:
                inside[p] = roomy.contains(p)
            if inside[p]:
                return False
        return True

    first = None  # the first clear join, should none leave the one-cell lane clear
    leaving: dict[Pose, bool] = {}  # whether a way on leaves the one-cell lane clear, per pose
    readied: set[Pose] = set()  # the ends whose ways on are prepared
    ahead = [1]  # how many of the next ends' ways on to prepare at once (doubling)

    def leaves(pb: Pose, n: int) -> bool:
        if pb not in leaving:
            # most ends of a pass too close leave no way on: the ways on of
            # the next few ends asked about are prepared in one batch
            if pb not in readied:
                ahead[0] = min(2 * ahead[0], ROOM_BATCH)
                nxt = []
                for c in combos[n:]:
                    if c[2] not in readied and clear(c):
                        readied.add(c[2])
                        nxt.append(c[2])
                        if len(nxt) == ahead[0]:
                            break
                roomy.prepare_transits([(q, e) for q in nxt for e in onward], radius_m)
            leaving[pb] = _leaves(roomy, pb, onward, radius_m, prepared=True)
        return leaving[pb]

    prepared = 0
    for n, (_, pa, pb) in enumerate(combos):
        # once a clear join is known, a combo whose end leaves no way on
        # clear cannot be the answer: its transit is not asked for (the
        # same answer as asking, far fewer failing transits)
        wanted = first is None or onward is None
        if not wanted and pb in leaving and not leaving[pb]:
            continue
        if n >= prepared:
            # the Dubins pairs of the next combos' transits in one batch
            prepared = n + ROOM_BATCH
            roomy.prepare_transits(
                [
                    (c[1], c[2])
                    for c in combos[n:prepared]
                    if clear(c) and (wanted or leaving.get(c[2], True))
                ],
                radius_m,
            )
        if not clear(combos[n]):
            continue
        if not wanted and not leaves(pb, n):
            continue
        try:
            pieces = roomy.transit(pa, pb, radius_m, last_resort=False)
        except PlanningError:
            continue
        if onward is not None and not leaves(pb, n):
            first = first or (pa, pb, pieces)
            continue
        first = (pa, pb, pieces)
        break
    if first is None:
        return _join(air, stations, i, radius_m, reach_m, far_m, joins)
    stations[i][-1], stations[i + 1][0], pieces = first
    return pieces


def _lane_starts(
    air: Airspace, roomy: Airspace, stations: list[list[Pose]], j: int, pull_max_m: float
) -> list[tuple[float, Pose]]:
    """Where station list ``j`` may start, (distance moved, pose): a search
    lane's start pulled into it, a one-cell lane's station moved away from the
    zone; the landing legs (the last station list) as they are."""
    lane = stations[j]
    if j > len(stations) - 2:
        return [(0.0, lane[0])]
    if len(lane) == 1:
        return _moved_cell(air, roomy, lane[0], pull_max_m)
    return _pulled_ends(lane, False, pull_max_m)


def _leaves(
    air: Airspace, pose: Pose, ends: list[Pose], radius_m: float, prepared: bool = False
) -> bool:
    """Some transit from ``pose`` to one of ``ends`` is clear of ``air``
    (``prepared``: their transits are prepared already)."""
    for n, q in enumerate(ends):
        if n % ROOM_BATCH == 0 and not prepared:  # the next ends' transits in one batch
            air.prepare_transits([(pose, e) for e in ends[n : n + ROOM_BATCH]], radius_m)
        try:
            air.transit(pose, q, radius_m, last_resort=False)
        except PlanningError:
            continue
        return True
    return False


def _pulled_ends(lane: list[Pose], at_end: bool, pull_max_m: float) -> list[tuple[float, Pose]]:
    """A straight lane's end (``at_end``) or start, and the same moved back
    into the lane by pull_max_m / PULL_STEPS steps, never past the lane's
    middle: (distance moved, pose)."""
    p = lane[-1] if at_end else lane[0]
    out = [(0.0, p)]
    if len(lane) < 2:
        return out
    q = lane[-2] if at_end else lane[1]
    if math.isnan(p.heading_rad) or q.heading_rad != p.heading_rad:
        return out  # a lane a join has bent: not a straight to pull along
    span_m = 0.5 * math.dist(p.xy, q.xy) * (1.0 + 1e-9)
    for k in range(1, PULL_STEPS + 1):
        d = pull_max_m * k / PULL_STEPS
        if d > span_m:
            break
        out.append((d, Pose(*_moved(p.xy, q.xy, d), p.heading_rad)))
    return out


def _moved_cell(
    air: Airspace, roomy: Airspace, pose: Pose, pull_max_m: float
) -> list[tuple[float, Pose]]:
    """A one-cell lane's station, and the same moved straight away from the
    nearest keep-out by pull_max_m / PULL_STEPS steps (its cell's centre
    stays within r_s of it), each at the lane's heading, along the grown
    keep-out's edge or at a compass point: (distance moved, pose)."""
    out = [(0.0, pose)]
    if air.union is None or math.isnan(pose.heading_rad):
        return out
    near = shapely.ops.nearest_points(air.union.boundary, Point(pose.xy))[0]
    dx, dy = pose.x_m - near.x, pose.y_m - near.y
    norm = math.hypot(dx, dy)
    if norm < 1e-6:
        return out
    for k in range(PULL_STEPS + 1):
        d = pull_max_m * k / PULL_STEPS
        xy = (pose.x_m + d * dx / norm, pose.y_m + d * dy / norm)
        headings = [pose.heading_rad, *roomy.edge_headings(xy, pull_max_m)]
        headings += [j * math.pi / 4 for j in range(8)]
        out += [(d, Pose(*xy, h)) for h in headings]
    return out


def _roomy_lane_pieces(
    air: Airspace, roomy: Airspace | None, lane: list[Pose], radius_m: float
) -> list[Piece]:
    """:func:`_lane_pieces`, its bent parts kept out of ``roomy`` where they can be."""
    if roomy is not None:
        try:
            return _lane_pieces(roomy, lane, radius_m)
        except PlanningError:
            pass
    return _lane_pieces(air, lane, radius_m)


def _lane_pieces(air: Airspace, lane: list[Pose], radius_m: float) -> list[Piece]:
    """Straight between stations flown at the lane heading, Dubins where a join
    changed a station's heading (stations with a NaN heading are passed on the
    way and are not poses of their own)."""
    poses = [p for p in lane if not math.isnan(p.heading_rad)]
    pieces: list[Piece] = []
    for a, b in zip(poses[:-1], poses[1:], strict=False):
        if (
            a.heading_rad == b.heading_rad
            and abs(wrap_pi(math.atan2(b.y_m - a.y_m, b.x_m - a.x_m) - a.heading_rad)) < 1e-9
        ):
            length = math.dist(a.xy, b.xy)
            if pieces and pieces[-1].kind == "S" and pieces[-1].start.heading_rad == a.heading_rad:
                pieces[-1] = Piece(pieces[-1].start, "S", pieces[-1].length_m + length)
            else:
                pieces.append(Piece(a, "S", length))
        else:
            pieces.extend(air.transit(a, b, radius_m))
    return pieces


def _start_pose(grid: Grid, lane: Lane) -> Pose:
    x, y = grid.center(lane.cells[0])
    return Pose(x, y, float(lane.heading_rad))


def _end_pose(grid: Grid, lane: Lane) -> Pose:
    x, y = grid.center(lane.cells[-1])
    return Pose(x, y, float(lane.heading_rad))


def _check_cells(site: LocalScenario, grid: Grid, cells: list[Cell]) -> None:
    """PlanningError for the first route cell outside the grid or centred in a
    keep-out (all cells checked at once)."""
    unique = list(dict.fromkeys(cells))
    ij = np.asarray(unique, dtype=np.int64).reshape(-1, 2)
    outside = (ij[:, 0] < 0) | (ij[:, 0] >= grid.nx) | (ij[:, 1] < 0) | (ij[:, 1] >= grid.ny)
    cx = grid.origin_x_m + (ij[:, 0] + 0.5) * grid.cell_size_m
    cy = grid.origin_y_m + (ij[:, 1] + 0.5) * grid.cell_size_m
    inside = [shapely.contains_xy(zone.keep_out, cx, cy) for zone in site.zones]
    bad = outside | np.any(inside, axis=0) if inside else outside
    if not bad.any():
        return
    k = int(np.argmax(bad))
    cell = unique[k]
    if outside[k]:
        raise PlanningError(
            f"route cell {cell} is outside the {grid.nx} x {grid.ny} grid",
            "the planner must return cells of this grid",
        )
    zone = next(z for z, hit in zip(site.zones, inside, strict=True) if hit[k])
    x, y = grid.center(cell)
    raise PlanningError(
        f"route cell {cell} centre ({x:.0f}, {y:.0f}) m lies inside "
        f"no-fly zone {zone.name!r} (with its margin)",
        "drop the cell from the route (the grid marks it unsearchable)",
    )


def _settings(site: LocalScenario) -> tuple[float, float]:
    aircraft = site.scenario.aircraft
    mission = site.scenario.mission
    if not aircraft.min_turn_radius_m > 0.0:
        raise ScenarioError(
            "aircraft.min_turn_radius_m",
            f"must be positive, got {aircraft.min_turn_radius_m}",
            "give the aircraft's minimum turn radius in metres",
        )
    if not mission.turn_radius_factor >= 1.0:
        raise ScenarioError(
            "mission.turn_radius_factor",
            f"must be >= 1, got {mission.turn_radius_factor}",
            "use 1 to plan at r_min, more for a margin",
        )
    if not 5.0 <= mission.heading_step_deg <= 60.0:
        raise ScenarioError(
            "mission.heading_step_deg",
            f"must be within 5..60 degrees, got {mission.heading_step_deg}",
            "use 30-45 (40 is the default)",
        )
    return aircraft.min_turn_radius_m * mission.turn_radius_factor, math.radians(
        mission.heading_step_deg
    )


def transit_radius_m(site: LocalScenario, fly_r: float) -> float:
    """The radius the legs at transit speed are flown at: the take-off to the
    search, the search to the landing and a split mission's sorties out and
    home (``mission.transit_turn_radius_m``, never below the search arcs'
    ``fly_r``)."""
    given = site.scenario.mission.transit_turn_radius_m
    return fly_r if given is None else max(fly_r, given)


class _Shared:
    """An airspace and the keep-out polygons it was built from (held, so
    their ids name them while it lives)."""

    __slots__ = ("__weakref__", "air", "sources")

    def __init__(self, sources: tuple, air: Airspace) -> None:
        self.sources, self.air = sources, air


# (keep-out ids, margin key) -> _Shared, alive while a scenario object uses it
_SHARED: weakref.WeakValueDictionary = weakref.WeakValueDictionary()


def _airspace(site: LocalScenario, key: float | tuple, build) -> Airspace:
    """The airspace ``build()`` makes for ``site``, kept per scenario object
    and ``key``, and shared by the scenario objects with the very same
    keep-out polygons (the arc settings the tracking stage tries keep the
    zones: with the same margin the transits are the same)."""
    by_margin = _AIRSPACES.setdefault(site, {})
    if key not in by_margin:
        sources = tuple(z.keep_out for z in site.zones)
        shared_key = (tuple(id(p) for p in sources), key)
        shared = _SHARED.get(shared_key)
        if shared is None or any(a is not b for a, b in zip(shared.sources, sources, strict=True)):
            shared = _Shared(sources, build())
            _SHARED[shared_key] = shared
        by_margin[key] = shared
    return by_margin[key].air


def path_airspace(site: LocalScenario) -> Airspace:
    """The keep-outs of ``site`` as the path stage checks them, with the
    visibility graphs and the transit answers it has found so far: built once
    per set of keep-outs and margin, shared by every route flown over it (the
    methods of one plan, the lane candidates a planner compares, the arc
    settings of the tracking stage with that margin)."""
    fly_r, step = _settings(site)
    inner_m = plan_radius_m(fly_r, step) - fly_r
    return _airspace(
        site, inner_m, lambda: Airspace([z.keep_out for z in site.zones], inner_margin_m=inner_m)
    )


def room_airspace(site: LocalScenario, room_m: float) -> Airspace:
    """:func:`path_airspace` with every keep-out grown by ``room_m``: where the
    turns keep out of when the autopilot's track needs room beside a zone
    (sarmission.trackplan); built once per set of keep-outs, margin and room."""
    fly_r, step = _settings(site)
    inner_m = plan_radius_m(fly_r, step) - fly_r
    return _airspace(
        site,
        (inner_m, room_m),
        lambda: Airspace(
            [outer_buffer(z.keep_out, room_m) for z in site.zones], inner_margin_m=inner_m
        ),
    )


def build_path(
    site: LocalScenario,
    grid: Grid,
    route: CellRoute,
    airspace: Airspace | None = None,
    hooks: StageHooks = NO_HOOKS,
    zone_room_m: float = 0.0,
) -> FlightPath:
    """The flyable polyline for ``route``: airport -> cells in order -> airport.

    Points are in local metres, each tagged with its Phase (TRANSIT_OUT, then
    SEARCH, then TRANSIT_HOME). Every interior vertex is flyable at
    ``FlightPath.min_turn_radius_m`` = r_min * turn_radius_factor (see
    :func:`corner_fillet_radii`) and no segment enters a keep-out.
    ``airspace`` (default :func:`path_airspace`) holds the keep-outs and the
    transits found so far; ``hooks.loop`` is told of each join flown.
    ``zone_room_m`` > 0: every turn and transit keeps that far outside the
    keep-outs where it can, lane ends beside a zone pulled back along their
    lanes to make room (:func:`_join_with_room`); the lanes themselves still
    run through the cell centres.
    """
    fly_r, step = _settings(site)
    radius = plan_radius_m(fly_r, step)
    cells = [c for i, c in enumerate(route.cells) if i == 0 or c != route.cells[i - 1]]
    if not cells:
        raise PlanningError(
            f"route {route.method!r} has no cells", "the planner found nothing to search"
        )
    cells = [(int(c[0]), int(c[1])) for c in cells]
    _check_cells(site, grid, cells)
    _check_turn_size(site, fly_r)
    air = airspace if airspace is not None else path_airspace(site)
    roomy = room_airspace(site, zone_room_m) if zone_room_m > 0.0 and site.zones else None
    lanes = _choose_headings(grid, split_lanes(grid, air, cells), radius)

    airport = (float(site.airport_xy[0]), float(site.airport_xy[1]))
    # stations: every lane's cell centres with the heading flown over them; the
    # airport is a one-station lane at each end (its heading is free)
    # ... and take-off and landing are runway lanes: airport -> climb fix, approach fix -> airport
    # take-off and landing, and the transits to and from the search, are flown
    # at transit speed: at the transit radius (the same as the arcs' unless set)
    fly_t = transit_radius_m(site, fly_r)
    radius_t = plan_radius_m(fly_t, step) if fly_t > fly_r else radius
    rwy = build_runway(
        site, grid.center(lanes[-1].cells[-1]), fly_t, radius_t * step, air.segment_clear
    )
    stations = (
        [rwy.takeoff_poses()]
        + [[Pose(*grid.center(c), float(lane.heading_rad)) for c in lane.cells] for lane in lanes]
        + [rwy.landing_poses()]
    )
    joins: list[list[Piece]] = []
    reach_m = 0.5 * site.scenario.aircraft.sensor_radius_m
    # off-centre passes: the flown polyline runs up to radius - fly_r inside the arcs
    far_m = max(
        0.0,
        min(0.85 * site.scenario.aircraft.sensor_radius_m, 2.0 * reach_m - (radius - fly_r) - 1.0),
    )
    tick = hooks.loop("joins", len(stations) - 1)
    pull_max_m = site.scenario.aircraft.sensor_radius_m
    for i in range(len(stations) - 1):
        join = None
        if radius_t > radius and i in (0, len(stations) - 2):
            # the take-off's and the landing's joins at the transit radius where
            # the zones leave room for it (as airport_legs), else at the arcs'
            try:
                join = _join_with_room(
                    air, roomy, stations, i, radius_t, reach_m, far_m, joins, pull_max_m
                )
            except PlanningError:
                pass
        if join is None:
            join = _join_with_room(
                air, roomy, stations, i, radius, reach_m, far_m, joins, pull_max_m
            )
        joins.append(join)
        tick(1)
    out = _lane_pieces(air, stations[0], radius_t) + joins[0]
    home = joins[-1] + _lane_pieces(air, stations[-1], radius_t)
    search: list[Piece] = []
    for i in range(1, len(stations) - 1):
        search.extend(_roomy_lane_pieces(air, roomy, stations[i], radius))
        if i < len(stations) - 2:
            search.extend(joins[i])

    s0 = sum(p.length_m for p in out)
    s1 = s0 + sum(p.length_m for p in search)
    xy, s = discretize(out + search + home, radius, step)
    if len(xy) < 2:  # airport on the only cell centre: nothing to fly
        xy = np.array([airport, grid.center(cells[0]), airport], dtype=float)
        s = np.array([0.0, 0.0, 0.0])
    xy, s = drop_repeated_points(xy, s)
    return phased_path(site, xy, s, s0, s1, fly_r)


def airport_legs(
    site: LocalScenario,
    air: Airspace,
    first: Pose,
    last: Pose,
    fly_r: float,
    radius: float,
    step: float,
) -> tuple[list[Piece], list[Piece]]:
    """Take-off and landing for a path whose search starts at ``first`` and ends
    at ``last``, as :func:`build_path` flies them: the airport to the climb fix
    on the runway heading, then a transit to ``first``; a transit from ``last``
    to the approach fix, then the final to the airport (:mod:`sarmission.runway`).
    Shared by the path planners (lanes, pattern legs)."""
    fly_t = transit_radius_m(site, fly_r)
    wide = plan_radius_m(fly_t, step) if fly_t > fly_r else radius
    rwy = build_runway(site, last.xy, fly_t, wide * step, air.segment_clear)
    takeoff, landing = rwy.takeoff_poses(), rwy.landing_poses()

    def leg(a: Pose, b: Pose) -> list[Piece]:
        # the legs at transit speed turn wider than the search arcs where the
        # zones leave room for it (no last resort at that radius: a leg it
        # cannot fly directly is flown at the arcs' radius, as without it)
        if wide > radius:
            try:
                return air.transit(a, b, wide, last_resort=False)
            except PlanningError:
                pass
        return air.transit(a, b, radius)

    out = _lane_pieces(air, takeoff, wide) + leg(takeoff[-1], first)
    home = leg(last, landing[0]) + _lane_pieces(air, landing, wide)
    return out, home


class SortieLeg:
    """The flight between two poses as :func:`build_path` flies its transits,
    for a split mission's sorties (sarmission.mission): called with (pose,
    pose), the waypoint polyline (n, 2) from the one to the other, both
    included, turning at the plan radius (the fillet rule of the module
    docstring) and clear of the keep-outs, kept ``room_m`` outside them where
    it can as the path was; PlanningError when only the path stage's last
    resort would fly it. ``chord_max_m`` is the longest chord the curve is
    cut into: a straight at least that long next to a pose is a chord of its
    own, so a vertex between it and the curve keeps the fillet rule."""

    def __init__(self, site: LocalScenario, room_m: float = 0.0) -> None:
        fly_r, self._step = _settings(site)
        # the sorties' ways out and home are flown at transit speed
        self._radius = plan_radius_m(transit_radius_m(site, fly_r), self._step)
        self.chord_max_m = self._radius * self._step
        self._site = site
        self._room_m = room_m if site.zones else 0.0

    def segment_clear(self, a: tuple[float, float], b: tuple[float, float]) -> bool:
        """The straight from ``a`` to ``b`` is clear of the keep-outs."""
        return path_airspace(self._site).segment_clear(a, b)

    def __call__(self, a: Pose, b: Pose) -> np.ndarray:
        # the airspaces are the path stage's, built (and their transits kept)
        # once per scenario object: nothing is built for a mission not split
        pieces = None
        if self._room_m > 0.0:
            try:
                roomy = room_airspace(self._site, self._room_m)
                pieces = roomy.transit(a, b, self._radius, last_resort=False)
            except PlanningError:
                pieces = None  # an end within the room itself: around the keep-outs alone
        if pieces is None:
            # no last resort (Airspace.roundabout, seconds per answer): a
            # sortie that cannot reach an end directly ends elsewhere
            pieces = path_airspace(self._site).transit(a, b, self._radius, last_resort=False)
        xy, _ = discretize(pieces, self._radius, self._step)
        if len(xy) < 2:  # the poses coincide: nothing to fly between them
            return np.array([a.xy, b.xy], dtype=float)
        xy[0], xy[-1] = a.xy, b.xy  # exactly the given ends, not the curve's rounding
        return drop_repeated_points(xy, np.zeros(len(xy)))[0]


PULL_BACK = (0.5, 1.0, 1.5, 2.0)  # of r: how far a lane or leg end may be pulled back for a join


def _moved(a: tuple[float, float], toward: tuple[float, float], by_m: float) -> tuple[float, float]:
    length = math.dist(a, toward)
    if length <= 0.0:
        return a
    f = min(by_m, length) / length
    return (a[0] + f * (toward[0] - a[0]), a[1] + f * (toward[1] - a[1]))


def join_pulling_back(
    air: Airspace,
    ends: list[list[tuple[float, float]]],
    i: int,
    headings: tuple[float, float],
    radius_m: float,
    *,
    last_resort_when_pulled: bool,
) -> list[Piece]:
    """The transit from the end of straight ``i`` to the start of straight
    ``i + 1`` (lanes, pattern legs), pulling both ends back by up to
    2 ``radius_m`` (never past a straight's middle) when it cannot be flown
    as they are; the ends in ``ends`` are moved in place. Raises the first
    PlanningError when no pull-back helps."""
    (a0, a1), (b0, b1) = ends[i], ends[i + 1]
    ha, hb = headings
    first: PlanningError | None = None
    tries = [
        (
            f,
            _moved(a1, a0, min(f * radius_m, 0.5 * math.dist(a0, a1))),
            _moved(b0, b1, min(f * radius_m, 0.5 * math.dist(b0, b1))),
        )
        for f in (0.0, *PULL_BACK)
    ]
    for f, ea, sb in tries:
        if f == PULL_BACK[0]:  # the ends as they are failed: the pulls' transits in one batch
            air.prepare_transits([(Pose(*a, ha), Pose(*b, hb)) for _, a, b in tries[1:]], radius_m)
        try:
            pieces = air.transit(
                Pose(*ea, ha),
                Pose(*sb, hb),
                radius_m,
                last_resort=last_resort_when_pulled and f > 0.0,
            )
        except PlanningError as exc:
            first = first or exc
            continue
        ends[i][1], ends[i + 1][0] = ea, sb
        return pieces
    assert first is not None
    raise first


def drop_repeated_points(xy: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The polyline (and its arc lengths ``s``) without points within 1 um of
    the one kept before them; the last point (the airport) always ends it."""
    kept = [0]
    for i in range(1, len(xy)):
        if math.dist(xy[i], xy[kept[-1]]) > 1e-6:
            kept.append(i)
    if kept[-1] != len(xy) - 1:  # the airport itself ends the path, not a point next to it
        if len(kept) > 1:
            kept[-1] = len(xy) - 1
        else:
            kept.append(len(xy) - 1)
    return xy[kept], s[kept]


def phased_path(
    site: LocalScenario, xy: np.ndarray, s: np.ndarray, s0: float, s1: float, fly_r: float
) -> FlightPath:
    """A FlightPath from points at arc lengths ``s``: TRANSIT_OUT before ``s0``,
    SEARCH up to ``s1``, TRANSIT_HOME after; PlanningError if a leg enters a
    keep-out. Shared by every stage that flies a path (cell routes, lanes, legs)."""
    n = len(xy)
    tol = 1e-6 * max(1.0, s[-1])
    first = int(np.searchsorted(s, s0 + tol, side="right")) - 1
    last = int(np.searchsorted(s, s1 - tol, side="left"))
    first = min(max(first, 1), n - 2) if n > 2 else 0
    last = max(min(last, n - 2), first) if n > 2 else n - 1
    phases = [
        Phase.TRANSIT_OUT if i < first else Phase.TRANSIT_HOME if i > last else Phase.SEARCH
        for i in range(n)
    ]
    path = FlightPath(
        tuple(PathPoint(float(x), float(y), ph) for (x, y), ph in zip(xy, phases, strict=False)),
        min_turn_radius_m=fly_r,
    )
    _check_keep_outs(site, xy)
    return path


def _check_keep_outs(site: LocalScenario, xy: np.ndarray) -> None:
    if not site.zones or len(xy) < 2:
        return
    segs = shapely.linestrings(np.stack([xy[:-1], xy[1:]], axis=1))
    for zone in site.zones:
        hit = shapely.intersects(segs, zone.keep_out)
        for seg in np.asarray(segs)[hit]:
            if seg.intersection(zone.keep_out).length >= 1e-6:
                raise PlanningError(
                    f"the smoothed path crosses no-fly zone {zone.name!r}",
                    "increase the zone's margin room or reduce the turn radius",
                )


def _check_turn_size(site: LocalScenario, fly_r: float) -> None:
    """A turn (the bulb between lanes reaches about 2 r beyond a lane's end)
    must not leave the area by more than the area's own size, sqrt(area)."""
    size_m = math.sqrt(site.area.area)
    if 2.0 * fly_r > size_m:
        raise PlanningError(
            f"turn radius {fly_r:.0f} m: turns would leave the area by about {2 * fly_r:.0f} m, "
            f"more than the area's size {size_m:.0f} m",
            "use a smaller turn radius or a larger search area",
        )


def search_polyline(path: FlightPath) -> LineString | Point | None:
    """The SEARCH part of ``path`` as a shapely geometry (None if it has none)."""
    pts = [(p.x_m, p.y_m) for p in path.points if p.phase is Phase.SEARCH]
    if not pts:
        return None
    if len(pts) == 1:
        return Point(pts[0])
    return LineString(pts)
