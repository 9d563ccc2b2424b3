"""Ordered lanes -> the flyable FlightPath (airport, lanes with turns, airport).

Each lane is a straight piece, or straights that pass a zone
(``Swath.gaps``: flown round it between them, as one lane of the order);
consecutive lanes are joined, and the airport
legs flown, by :meth:`sarmission.transit.Airspace.transit` (the shortest
clear Dubins path, or the zone-free transit at radius r), so no turn enters a
keep-out. A join that cannot be flown (a lane end close to a zone, heading at
it) pulls the lane ends back along their lanes by steps of r / 2 until it can;
what that leaves unswept is measured on the path like everything else. The
curve is cut into waypoints by :func:`sarmission.path.discretize`, so every
corner is flyable at r_min exactly as for the cell-route planners.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from sarmission.dubins import Piece, Pose
from sarmission.errors import PlanningError
from sarmission.path import (
    airport_legs,
    discretize,
    drop_repeated_points,
    join_pulling_back,
    phased_path,
)
from sarmission.swaths import Swath
from sarmission.transit import Airspace
from sarmission.types import FlightPath, LocalScenario

XY = tuple[float, float]


def _heading(a: XY, b: XY, fallback: float = 0.0) -> float:
    return math.atan2(b[1] - a[1], b[0] - a[0]) if a != b else fallback


class JoinError(PlanningError):
    """No flyable join from the ``k``-th lane of an order to the next one."""

    def __init__(self, k: int, cause: PlanningError) -> None:
        super().__init__(cause.cause, cause.fix)
        self.k = k


def _join(
    air: Airspace, lanes: list[list[XY]], headings: list[float], i: int, radius_m: float
) -> list[Piece]:
    """Lane i's end to lane i + 1's start, pulling both back if need be."""
    try:
        return join_pulling_back(
            air, lanes, i, (headings[i], headings[i + 1]), radius_m, last_resort_when_pulled=False
        )
    except PlanningError as exc:
        raise JoinError(i, exc) from exc


def fly_lanes(
    site: LocalScenario,
    air: Airspace,
    lanes: Sequence[Swath],
    order: Sequence[tuple[int, bool]],
    radius_m: float,
    fly_radius_m: float,
    step_rad: float,
) -> tuple[FlightPath, list[tuple[XY, XY]]]:
    """The path flying ``lanes`` in ``order`` ((lane, reversed) pairs); also the
    lanes as flown (ends pulled back where a join needed it)."""
    if not order:
        raise PlanningError("no lane to fly", "the search area has no searchable water")
    seq: list[list[XY]] = []  # the straights flown, a lane passing a zone in pieces
    owner: list[int] = []  # each straight's place in ``order``
    for k, (i, rev) in enumerate(order):
        pieces = lanes[i].straights()
        if rev:
            pieces = [(b, a) for a, b in reversed(pieces)]
        seq.extend([a, b] for a, b in pieces)
        owner.extend([k] * len(pieces))
    headings = [_heading(a, b) for a, b in seq]
    for k, (a, b) in enumerate(seq):  # a one-point lane takes the heading towards the next
        if a == b and k + 1 < len(seq):
            headings[k] = _heading(a, seq[k + 1][0], headings[k])
    airport = (float(site.airport_xy[0]), float(site.airport_xy[1]))
    # the joins as the lanes end, in one batch (most need no pull-back)
    air.prepare_transits(
        [
            (Pose(*seq[k][1], headings[k]), Pose(*seq[k + 1][0], headings[k + 1]))
            for k in range(len(seq) - 1)
        ],
        radius_m,
    )
    joins = []
    for k in range(len(seq) - 1):
        try:
            joins.append(_join(air, seq, headings, k, radius_m))
        except JoinError as exc:
            if owner[k] == owner[k + 1]:  # round the zone a lane passes: no order helps
                raise PlanningError(exc.cause, exc.fix) from exc
            raise JoinError(owner[k], exc) from exc
    out, home = airport_legs(
        site,
        air,
        Pose(*seq[0][0], headings[0]),
        Pose(*seq[-1][1], headings[-1]),
        fly_radius_m,
        radius_m,
        step_rad,
    )
    search: list[Piece] = []
    for k, (a, b) in enumerate(seq):
        if a != b:
            search.append(Piece(Pose(*a, headings[k]), "S", math.dist(a, b)))
        if k < len(joins):
            search.extend(joins[k])
    s0 = sum(p.length_m for p in out)
    s1 = s0 + sum(p.length_m for p in search)
    xy, s = discretize(out + search + home, radius_m, step_rad)
    xy, s = drop_repeated_points(xy, s)
    if len(xy) < 3:  # the airport on the only lane point: still fly out and back
        xy = np.array([airport, seq[0][0], airport], dtype=float)
        s = np.array([0.0, s0, s1])
    path = phased_path(site, xy, s, s0, s1, fly_radius_m)
    flown: list[tuple[XY, XY]] = []
    for k, (a, b) in enumerate(seq):  # each lane from its first straight's start to its last's end
        if k and owner[k] == owner[k - 1]:
            flown[-1] = (flown[-1][0], tuple(b))
        else:
            flown.append((tuple(a), tuple(b)))
    return path, flown
