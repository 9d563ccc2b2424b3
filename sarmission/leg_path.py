"""Pattern legs -> the flyable FlightPath: airport, legs with turns, airport.

1. Each leg is cut to the search area outside the keep-outs grown by the
   plan radius R (so a leg's end leaves room to turn away from a zone; the
   sensor's reach r_s beyond the end sweeps most of that strip): what lies
   outside the area searches nothing, what crosses a zone is flown round.
   Pieces shorter than 1 m are dropped; consecutive pieces that continue
   each other in a straight line are merged.
2. Where one leg ends where the next begins (the corners of SS and VS), the
   corner is flown as an arc of the plan radius R: both legs are shortened
   by R tan(theta / 2), theta the turn, when both are long enough; when
   they are not (SS legs shorter than the turn, near the datum), the turn is
   the shortest Dubins path from the leg's end to the next leg's start.
3. Every join, and the airport legs, is
   :meth:`sarmission.transit.Airspace.transit`: the shortest clear Dubins
   path, or the zone-free transit at radius R. A join that cannot be flown
   (a leg end close to a zone, heading at it) pulls both ends back along
   their legs by R/2 steps until it can.
4. The curve is cut into waypoints by :func:`sarmission.path.discretize`, so
   every corner is flyable at r_min exactly as for the cell-route planners.

Phases: TRANSIT_OUT to the first leg's start, SEARCH from there to the last
leg's end (turns between legs included: the sensor stays on), TRANSIT_HOME.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import shapely
from shapely.geometry import LineString

from sarmission.dubins import Piece, Pose
from sarmission.errors import PlanningError
from sarmission.iamsar import XY, Leg
from sarmission.path import (
    _check_turn_size,
    _settings,
    airport_legs,
    discretize,
    drop_repeated_points,
    join_pulling_back,
    phased_path,
    plan_radius_m,
)
from sarmission.transit import Airspace
from sarmission.types import FlightPath, LocalScenario

MIN_LEG_M = 1.0


def _heading(a: XY, b: XY) -> float:
    return math.atan2(b[1] - a[1], b[0] - a[0])


def clip_legs(site: LocalScenario, legs: Sequence[Leg], room_m: float = 0.0) -> list[list[XY]]:
    """The legs' parts over the search area, ``room_m`` or more from every
    keep-out (room to turn away at a leg's end), in flight order and direction."""
    grown = [z.keep_out.buffer(room_m) if room_m > 0 else z.keep_out for z in site.zones]
    water = site.area.difference(shapely.union_all(grown)) if grown else site.area
    shapely.prepare(water)
    out: list[list[XY]] = []
    for leg in legs:
        line = LineString([leg.start, leg.end])
        if leg.length_m < MIN_LEG_M:
            continue
        part = line.intersection(water)
        pieces = [
            g
            for g in getattr(part, "geoms", [part])
            if g.geom_type == "LineString" and not g.is_empty
        ]
        spans = []
        for g in pieces:
            a, b = (line.project(shapely.Point(p)) for p in (g.coords[0], g.coords[-1]))
            lo, hi = min(a, b), max(a, b)
            if hi - lo >= MIN_LEG_M:
                spans.append((lo, hi))
        for lo, hi in sorted(spans):
            p, q = line.interpolate(lo), line.interpolate(hi)
            seg = [(p.x, p.y), (q.x, q.y)]
            if out and _continues(out[-1], seg):
                out[-1][1] = seg[1]
            else:
                out.append(seg)
    return out


def _continues(a: list[XY], b: list[XY]) -> bool:
    if math.dist(a[1], b[0]) > 1e-6:
        return False
    turn = (_heading(*b) - _heading(*a) + math.pi) % (2 * math.pi) - math.pi
    return abs(turn) < 1e-9


def _fillet(seq: list[list[XY]], radius_m: float) -> set[int]:
    """Shorten legs meeting at a corner by R tan(theta / 2) where both can spare
    it; returns the indices i whose join to leg i + 1 is now that arc."""
    used = [[0.0, 0.0] for _ in seq]  # trimmed at (start, end) of each leg
    arcs: set[int] = set()
    for i in range(len(seq) - 1):
        a, b = seq[i], seq[i + 1]
        if math.dist(a[1], b[0]) > 1e-6:
            continue
        turn = abs((_heading(*b) - _heading(*a) + math.pi) % (2 * math.pi) - math.pi)
        t = radius_m * math.tan(turn / 2.0)
        if turn > math.radians(170) or turn < 1e-9:
            continue
        la, lb = math.dist(*a), math.dist(*b)
        if la - used[i][0] - t < MIN_LEG_M or lb - t < MIN_LEG_M:
            continue
        used[i][1], used[i + 1][0] = t, t
        arcs.add(i)
    for (lo, hi), leg in zip(used, seq, strict=True):
        a, b = leg
        n = math.dist(a, b)
        u = ((b[0] - a[0]) / n, (b[1] - a[1]) / n)
        leg[0] = (a[0] + lo * u[0], a[1] + lo * u[1])
        leg[1] = (b[0] - hi * u[0], b[1] - hi * u[1])
    return arcs


def _arc(seq: list[list[XY]], i: int, radius_m: float) -> list[Piece]:
    """The fillet from leg i's end to leg i + 1's start (built, not searched
    for: a Dubins search can miss a zero-length straight by rounding)."""
    ha, hb = _heading(*seq[i]), _heading(*seq[i + 1])
    turn = (hb - ha + math.pi) % (2 * math.pi) - math.pi
    kind = "L" if turn > 0 else "R"
    return [Piece(Pose(*seq[i][1], ha), kind, abs(turn) * radius_m, radius_m)]


def _join(air: Airspace, seq: list[list[XY]], i: int, radius_m: float) -> list[Piece]:
    headings = (_heading(*seq[i]), _heading(*seq[i + 1]))
    return join_pulling_back(air, seq, i, headings, radius_m, last_resort_when_pulled=True)


def fly_legs(
    site: LocalScenario, legs: Sequence[Leg], method: str
) -> tuple[FlightPath, list[tuple[XY, XY]]]:
    """The FlightPath flying ``legs`` in order (see the module docstring), and
    the legs as flown (cut to the water, shortened at the corners)."""
    fly_r, step = _settings(site)
    _check_turn_size(site, fly_r)
    radius = plan_radius_m(fly_r, step)
    # a leg's end at least a turn radius (and the polyline's inner margin) from a zone
    seq = clip_legs(site, legs, room_m=radius + (radius - fly_r) + 1.0)
    if not seq:
        raise PlanningError(
            f"{method}: no leg of the pattern crosses the searchable water",
            "move the datum or CSP into the area, or widen the pattern",
        )
    arcs = _fillet(seq, radius)
    air = Airspace([z.keep_out for z in site.zones], inner_margin_m=radius - fly_r)
    joins = []
    for i in range(len(seq) - 1):
        arc = _arc(seq, i, radius) if i in arcs else None
        joins.append(arc if arc and air.pieces_clear(arc) else _join(air, seq, i, radius))
    out, home = airport_legs(
        site,
        air,
        Pose(*seq[0][0], _heading(*seq[0])),
        Pose(*seq[-1][1], _heading(*seq[-1])),
        fly_r,
        radius,
        step,
    )
    search: list[Piece] = []
    for i, (a, b) in enumerate(seq):
        search.append(Piece(Pose(*a, _heading(a, b)), "S", math.dist(a, b)))
        if i < len(joins):
            search.extend(joins[i])
    s0 = sum(p.length_m for p in out)
    s1 = s0 + sum(p.length_m for p in search)
    xy, s = discretize(out + search + home, radius, step)
    xy, s = drop_repeated_points(xy, s)
    path = phased_path(site, xy, s, s0, s1, fly_r)
    return path, [(tuple(a), tuple(b)) for a, b in seq]
