"""Shortest paths of bounded curvature between two poses (Dubins, 1957).

A Dubins path is three pieces, each a left arc (L), a right arc (R) or a
straight (S), all arcs of one radius: the words LSL, RSR, LSR, RSL, RLR, LRL.
One of the six is the shortest curvature-bounded path between any two poses.

Headings are in radians, counter-clockwise from local east (the ``x`` axis),
like :func:`math.atan2`; they are *not* compass bearings. Lengths are metres.
The closed forms follow Shkel & Lumelsky (2001); every candidate is checked by
integrating it to its end pose, so a word that does not reach the goal is
dropped rather than trusted.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

TWO_PI = 2.0 * math.pi
# An outer arc this close to a full turn is a rounding of no turn at all (the
# same pose joined to itself, or a straight ahead): it is flown as 0, never as
# a circle. No shortest word turns a full circle, and the end pose is checked.
FULL_TURN_EPS_RAD = 1e-9
WORDS = ("LSL", "RSR", "LSR", "RSL", "RLR", "LRL")


def mod2pi(angle_rad: float) -> float:
    """``angle_rad`` wrapped to [0, 2 pi)."""
    a = math.fmod(angle_rad, TWO_PI)
    return a + TWO_PI if a < 0 else (0.0 if a >= TWO_PI else a)


def wrap_pi(angle_rad: float) -> float:
    """``angle_rad`` wrapped to (-pi, pi]."""
    a = mod2pi(angle_rad + math.pi) - math.pi
    return math.pi if a == -math.pi else a


@dataclass(frozen=True)
class Pose:
    x_m: float
    y_m: float
    heading_rad: float  # CCW from local east

    @property
    def xy(self) -> tuple[float, float]:
        return (self.x_m, self.y_m)


@dataclass(frozen=True)
class Piece:
    """One primitive of a curve: ``kind`` "S" (straight), "L" (counter-clockwise
    arc) or "R" (clockwise arc) of ``length_m`` (arc length for arcs), started
    at ``start``. ``radius_m`` is ignored for straights."""

    start: Pose
    kind: str
    length_m: float
    radius_m: float = 0.0

    def pose_at(self, s_m: float) -> Pose:
        """The pose after ``s_m`` metres along the piece (0 <= s_m <= length_m)."""
        return advance(self.start, self.kind, s_m, self.radius_m)

    def end(self) -> Pose:
        return self.pose_at(self.length_m)

    @property
    def turn_rad(self) -> float:
        """Signed heading change over the piece (left positive)."""
        if self.kind == "S":
            return 0.0
        angle = self.length_m / self.radius_m
        return angle if self.kind == "L" else -angle


def advance(pose: Pose, kind: str, s_m: float, radius_m: float) -> Pose:
    """Fly ``s_m`` metres from ``pose`` straight or on an arc of ``radius_m``."""
    x, y, h = pose.x_m, pose.y_m, pose.heading_rad
    if kind == "S":
        return Pose(x + s_m * math.cos(h), y + s_m * math.sin(h), h)
    sign = 1.0 if kind == "L" else -1.0
    dh = sign * s_m / radius_m
    # centre of the turning circle, to the left (L) or right (R) of the heading
    cx = x - sign * radius_m * math.sin(h)
    cy = y + sign * radius_m * math.cos(h)
    h2 = h + dh
    return Pose(cx + sign * radius_m * math.sin(h2), cy - sign * radius_m * math.cos(h2), h2)


@dataclass(frozen=True)
class DubinsPath:
    start: Pose
    radius_m: float
    word: str  # e.g. "LSR"
    lengths_m: tuple[float, float, float]  # of the three pieces, metres

    @property
    def length_m(self) -> float:
        a, b, c = self.lengths_m  # summed in this order, as dubins_paths_many sums them
        return float(a + b + c)

    def pieces(self) -> list[Piece]:
        """The non-empty pieces, each with its own start pose (a new list)."""
        return list(self._pieces)

    @cached_property
    def _pieces(self) -> tuple[Piece, ...]:
        out = []
        pose = self.start
        for kind, length in zip(self.word, self.lengths_m, strict=False):
            if length > 0.0:
                piece = Piece(pose, kind, length, self.radius_m)
                out.append(piece)
                pose = piece.end()
        return tuple(out)

    def end_pose(self) -> Pose:
        pose = self.start
        for kind, length in zip(self.word, self.lengths_m, strict=False):
            pose = advance(pose, kind, length, self.radius_m)
        return pose

    def sample(self, step_m: float) -> np.ndarray:
        """Points every ``step_m`` metres or closer, both ends included, shape (n, 2)."""
        return sample_pieces(self.pieces(), step_m, self.start)


def sample_pieces(pieces: list[Piece], step_m: float, start: Pose | None = None) -> np.ndarray:
    """Points along consecutive pieces at most ``step_m`` apart, ends included."""
    first = pieces[0].start.xy if pieces else (start.xy if start is not None else None)
    if first is None:
        return np.zeros((0, 2))
    if not pieces:
        return np.asarray([first], dtype=float)
    m = len(pieces)
    length = np.fromiter((p.length_m for p in pieces), float, m)
    n = np.maximum(1, np.ceil(length / step_m)).astype(int)
    which = np.repeat(np.arange(m), n)
    k = np.arange(1, len(which) + 1) - np.repeat(np.cumsum(n) - n, n)
    s = length[which] * k / n[which]
    xy = advance_xy(pieces, which, s)
    return np.concatenate([np.asarray([first], dtype=float), xy])


def advance_xy(pieces: list[Piece], which: np.ndarray, s_m: np.ndarray) -> np.ndarray:
    """The points ``s_m`` metres along pieces ``pieces[which]``, shape (len(s_m), 2):
    :func:`advance` for many points at once."""
    m = len(pieces)
    x0 = np.fromiter((p.start.x_m for p in pieces), float, m)[which]
    y0 = np.fromiter((p.start.y_m for p in pieces), float, m)[which]
    h0 = np.fromiter((p.start.heading_rad for p in pieces), float, m)[which]
    radius = np.fromiter((p.radius_m for p in pieces), float, m)[which]
    sign = np.fromiter(
        (0.0 if p.kind == "S" else 1.0 if p.kind == "L" else -1.0 for p in pieces), float, m
    )[which]
    out = np.empty((len(s_m), 2))
    line = sign == 0.0
    out[line, 0] = x0[line] + s_m[line] * np.cos(h0[line])
    out[line, 1] = y0[line] + s_m[line] * np.sin(h0[line])
    arc = ~line
    if arc.any():
        sg, r, h = sign[arc], radius[arc], h0[arc]
        cx = x0[arc] - sg * r * np.sin(h)
        cy = y0[arc] + sg * r * np.cos(h)
        h2 = h + sg * s_m[arc] / r
        out[arc, 0] = cx + sg * r * np.sin(h2)
        out[arc, 1] = cy - sg * r * np.cos(h2)
    return out


def _candidates(alpha: float, beta: float, d: float) -> dict[str, tuple[float, float, float]]:
    """Normalised (radius 1) piece lengths of each word that has a solution."""
    sa, sb, ca, cb = math.sin(alpha), math.sin(beta), math.cos(alpha), math.cos(beta)
    cab = math.cos(alpha - beta)
    out: dict[str, tuple[float, float, float]] = {}

    p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb)
    if p2 >= 0.0:
        tmp = math.atan2(cb - ca, d + sa - sb)
        out["LSL"] = (mod2pi(tmp - alpha), math.sqrt(p2), mod2pi(beta - tmp))

    p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa)
    if p2 >= 0.0:
        tmp = math.atan2(ca - cb, d - sa + sb)
        out["RSR"] = (mod2pi(alpha - tmp), math.sqrt(p2), mod2pi(tmp - beta))

    p2 = -2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb)
    if p2 >= 0.0:
        p = math.sqrt(p2)
        tmp = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        out["LSR"] = (mod2pi(tmp - alpha), p, mod2pi(tmp - mod2pi(beta)))

    p2 = -2.0 + d * d + 2.0 * cab - 2.0 * d * (sa + sb)
    if p2 >= 0.0:
        p = math.sqrt(p2)
        tmp = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        out["RSL"] = (mod2pi(alpha - tmp), p, mod2pi(beta - tmp))

    c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0
    if abs(c) <= 1.0:
        p = mod2pi(TWO_PI - math.acos(c))
        t = mod2pi(alpha - math.atan2(ca - cb, d - sa + sb) + p / 2.0)
        out["RLR"] = (t, p, mod2pi(alpha - beta - t + p))

    c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0
    if abs(c) <= 1.0:
        p = mod2pi(TWO_PI - math.acos(c))
        t = mod2pi(-alpha - math.atan2(ca - cb, d + sa - sb) + p / 2.0)
        out["LRL"] = (t, p, mod2pi(beta - alpha - t + p))
    return out


def dubins_paths(start: Pose, end: Pose, radius_m: float) -> list[DubinsPath]:
    """Every Dubins word that joins ``start`` to ``end``, shortest first.

    A word is kept only if flying it lands on ``end`` (position within a
    millionth of the radius plus a micrometre, heading within 1e-6 rad).
    """
    if not radius_m > 0.0:
        raise ValueError(f"radius_m must be positive, got {radius_m!r}")
    dx, dy = end.x_m - start.x_m, end.y_m - start.y_m
    d = math.hypot(dx, dy) / radius_m
    phi = math.atan2(dy, dx) if d > 0.0 else 0.0
    alpha = mod2pi(start.heading_rad - phi)
    beta = mod2pi(end.heading_rad - phi)
    tol_m = 1e-6 * radius_m + 1e-6
    out = []
    for word, (t, p, q) in _candidates(alpha, beta, d).items():
        t = 0.0 if t > TWO_PI - FULL_TURN_EPS_RAD else t
        q = 0.0 if q > TWO_PI - FULL_TURN_EPS_RAD else q
        path = DubinsPath(start, radius_m, word, (t * radius_m, p * radius_m, q * radius_m))
        e = path.end_pose()
        if (
            math.hypot(e.x_m - end.x_m, e.y_m - end.y_m) <= tol_m
            and abs(wrap_pi(e.heading_rad - end.heading_rad)) <= 1e-6
        ):
            out.append(path)
    out.sort(key=lambda p: p.length_m)
    return out


def shortest_dubins(start: Pose, end: Pose, radius_m: float) -> DubinsPath:
    """The shortest curvature-bounded path from ``start`` to ``end``."""
    paths = dubins_paths(start, end, radius_m)
    if not paths:  # cannot happen for valid input: some word always exists
        raise ArithmeticError(f"no Dubins word joins {start} to {end} at {radius_m} m")
    return paths[0]


# --------------------------------------------------------------------------
# Many pose pairs at once: the same closed forms over numpy arrays.
#
# The batch must give the very paths dubins_paths gives (the path stage pins
# its output to 1e-6 m, and a last-bit change can flip a tie between words),
# so every operation is the scalar one in the same order. numpy's sqrt and
# fmod are exact, and its sin and cos give the math module's results (glibc's;
# tests/test_dubins.py compares batch and scalar bit for bit); its arctan2,
# arccos and hypot differ in the last bit (SIMD versions), so those three
# call the math functions element by element.

_SIGNS = np.array([[{"L": 1.0, "R": -1.0, "S": 0.0}[k] for k in w] for w in WORDS])
_atan2 = np.frompyfunc(math.atan2, 2, 1)
_acos = np.frompyfunc(math.acos, 1, 1)
_hypot = np.frompyfunc(math.hypot, 2, 1)


def _mod2pi_many(a: np.ndarray) -> np.ndarray:
    """:func:`mod2pi` elementwise."""
    a = np.fmod(a, TWO_PI)
    return np.where(a < 0, a + TWO_PI, np.where(a >= TWO_PI, 0.0, a))


def _wrap_pi_many(a: np.ndarray) -> np.ndarray:
    """:func:`wrap_pi` elementwise."""
    a = _mod2pi_many(a + math.pi) - math.pi
    return np.where(a == -math.pi, math.pi, a)


def advance_many(
    x: np.ndarray,
    y: np.ndarray,
    h: np.ndarray,
    sign: np.ndarray,
    s_m: np.ndarray,
    radius_m: float | np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`advance` elementwise; ``sign`` is 1 (L), -1 (R) or 0 (S)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        sr = sign * radius_m
        cx = x - sr * np.sin(h)
        cy = y + sr * np.cos(h)
        h2 = h + sign * s_m / radius_m
        line = sign == 0.0
        return (
            np.where(line, x + s_m * np.cos(h), cx + sr * np.sin(h2)),
            np.where(line, y + s_m * np.sin(h), cy - sr * np.cos(h2)),
            np.where(line, h, h2),
        )


def _candidates_many(alpha: np.ndarray, beta: np.ndarray, d: np.ndarray) -> np.ndarray:
    """:func:`_candidates` for arrays: shape (n, 6, 3), NaN where a word has
    no solution (words in the order of WORDS)."""
    sa, sb, ca, cb = np.sin(alpha), np.sin(beta), np.cos(alpha), np.cos(beta)
    cab = np.cos(alpha - beta)
    out = np.full((len(d), 6, 3), np.nan)

    def atan2(y, x):
        return _atan2(y, x).astype(float)

    with np.errstate(invalid="ignore"):
        p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb)
        tmp = atan2(cb - ca, d + sa - sb)
        ok = p2 >= 0.0
        out[ok, 0] = np.stack(
            [_mod2pi_many(tmp - alpha), np.sqrt(p2), _mod2pi_many(beta - tmp)], axis=1
        )[ok]

        p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa)
        tmp = atan2(ca - cb, d - sa + sb)
        ok = p2 >= 0.0
        out[ok, 1] = np.stack(
            [_mod2pi_many(alpha - tmp), np.sqrt(p2), _mod2pi_many(tmp - beta)], axis=1
        )[ok]

        p2 = -2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb)
        ok = p2 >= 0.0
        p = np.sqrt(p2)
        tmp = atan2(-ca - cb, d + sa + sb) - atan2(np.full_like(p, -2.0), p)
        out[ok, 2] = np.stack(
            [_mod2pi_many(tmp - alpha), p, _mod2pi_many(tmp - _mod2pi_many(beta))], axis=1
        )[ok]

        p2 = -2.0 + d * d + 2.0 * cab - 2.0 * d * (sa + sb)
        ok = p2 >= 0.0
        p = np.sqrt(p2)
        tmp = atan2(ca + cb, d - sa - sb) - atan2(np.full_like(p, 2.0), p)
        out[ok, 3] = np.stack([_mod2pi_many(alpha - tmp), p, _mod2pi_many(beta - tmp)], axis=1)[ok]

        c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0
        ok = np.abs(c) <= 1.0
        if ok.any():
            a, b, cc = alpha[ok], beta[ok], c[ok]
            p = _mod2pi_many(TWO_PI - _acos(cc).astype(float))
            t = _mod2pi_many(a - atan2(ca[ok] - cb[ok], d[ok] - sa[ok] + sb[ok]) + p / 2.0)
            out[ok, 4] = np.stack([t, p, _mod2pi_many(a - b - t + p)], axis=1)

        c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0
        ok = np.abs(c) <= 1.0
        if ok.any():
            a, b, cc = alpha[ok], beta[ok], c[ok]
            p = _mod2pi_many(TWO_PI - _acos(cc).astype(float))
            t = _mod2pi_many(-a - atan2(ca[ok] - cb[ok], d[ok] + sa[ok] - sb[ok]) + p / 2.0)
            out[ok, 5] = np.stack([t, p, _mod2pi_many(b - a - t + p)], axis=1)
    return out


@dataclass(frozen=True)
class DubinsBatch:
    """The Dubins words of many pose pairs, as :func:`dubins_paths` gives them
    pair by pair (see :func:`dubins_paths_many`). The words kept are flattened,
    each pair's shortest first: ``pair[k]`` is the pair word k joins, ``word``
    its index in WORDS, ``lengths_m`` (m, 3) its piece lengths."""

    starts: tuple[Pose, ...]
    ends: tuple[Pose, ...]
    radius_m: float
    pair: np.ndarray
    word: np.ndarray
    lengths_m: np.ndarray

    def paths(self) -> list[list[DubinsPath]]:
        """Per pair, its words shortest first (dubins_paths of that pair)."""
        out: list[list[DubinsPath]] = [[] for _ in self.starts]
        r = self.radius_m
        for k, w, lengths in zip(
            self.pair.tolist(), self.word.tolist(), self.lengths_m.tolist(), strict=True
        ):
            out[k].append(DubinsPath(self.starts[k], r, WORDS[w], tuple(lengths)))
        return out

    def pieces(self) -> tuple[np.ndarray, ...]:
        """The non-empty pieces of every word, as DubinsPath.pieces makes them:
        (word number, sign (1 L, -1 R, 0 S), start x, y, heading, length), each
        an array with one entry per piece."""
        m = len(self.pair)
        x = np.fromiter((self.starts[k].x_m for k in self.pair.tolist()), float, m)
        y = np.fromiter((self.starts[k].y_m for k in self.pair.tolist()), float, m)
        h = np.fromiter((self.starts[k].heading_rad for k in self.pair.tolist()), float, m)
        cols: list[list[np.ndarray]] = [[] for _ in range(6)]
        number = np.arange(m)
        for j in range(3):
            sign = _SIGNS[self.word, j]
            length = self.lengths_m[:, j]
            keep = length > 0.0
            for col, v in zip(cols, (number, sign, x, y, h, length), strict=True):
                col.append(v[keep])
            nx, ny, nh = advance_many(x, y, h, sign, length, self.radius_m)
            x, y, h = np.where(keep, nx, x), np.where(keep, ny, y), np.where(keep, nh, h)
        return tuple(np.concatenate(c) for c in cols)


def dubins_paths_many(pairs: Sequence[tuple[Pose, Pose]], radius_m: float) -> DubinsBatch:
    """:func:`dubins_paths` of every pose pair in ``pairs`` at once, the very
    same words, lengths and order (tests/test_dubins.py checks)."""
    if not radius_m > 0.0:
        raise ValueError(f"radius_m must be positive, got {radius_m!r}")
    n = len(pairs)
    starts = tuple(a for a, _ in pairs)
    ends = tuple(b for _, b in pairs)
    sx = np.fromiter((a.x_m for a in starts), float, n)
    sy = np.fromiter((a.y_m for a in starts), float, n)
    sh = np.fromiter((a.heading_rad for a in starts), float, n)
    ex = np.fromiter((b.x_m for b in ends), float, n)
    ey = np.fromiter((b.y_m for b in ends), float, n)
    eh = np.fromiter((b.heading_rad for b in ends), float, n)
    dx, dy = ex - sx, ey - sy
    d = _hypot(dx, dy).astype(float) / radius_m
    phi = np.where(d > 0.0, _atan2(dy, dx).astype(float), 0.0)
    alpha = _mod2pi_many(sh - phi)
    beta = _mod2pi_many(eh - phi)
    unit = _candidates_many(alpha, beta, d)
    outer = unit[:, :, ::2]
    outer[outer > TWO_PI - FULL_TURN_EPS_RAD] = 0.0  # as dubins_paths: no full circle
    lengths = unit * radius_m
    solved = ~np.isnan(lengths[:, :, 0])
    # fly each solved word to its end, as dubins_paths checks it (zero pieces too)
    k, w = np.nonzero(solved)
    x, y, h = sx[k], sy[k], sh[k]
    for j in range(3):
        x, y, h = advance_many(x, y, h, _SIGNS[w, j], lengths[k, w, j], radius_m)
    tol_m = 1e-6 * radius_m + 1e-6
    miss = _hypot(x - ex[k], y - ey[k]).astype(float) if len(k) else np.zeros(0)
    reach = (miss <= tol_m) & (np.abs(_wrap_pi_many(h - eh[k])) <= 1e-6)
    k, w = k[reach], w[reach]
    total = lengths[k, w, 0] + lengths[k, w, 1] + lengths[k, w, 2]
    order = np.lexsort((total, k))  # by pair, then by length; stable: WORDS order on a tie
    k, w = k[order], w[order]
    return DubinsBatch(starts, ends, radius_m, k, w, lengths[k, w])
