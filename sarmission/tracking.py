"""How ArduPlane flies a list of waypoints: a fast kinematic model of its L1
guidance, for predicting the track before the mission is flown.

The rules follow ArduPlane 4.7-dev's source:

- ``AP_L1_Control::update_waypoint``: L1 distance
  ``L1 = NAVL1_PERIOD * NAVL1_DAMPING * V / pi``; on the leg A -> B the
  bearing error ``Nu = asin(clamp(xtrack / L1, +-0.7071)) + (course - leg
  bearing)``, clamped to +-90 degrees; lateral acceleration
  ``4 NAVL1_DAMPING^2 V^2 / L1 * sin(Nu)``; behind A (more than L1 away and
  more than 45 degrees off the leg) it steers straight at A, more than 3 s of
  flight past B straight at B.
- the demanded bank ``atan(a / g)`` is limited to ``ROLL_LIMIT_DEG``
  (``Attitude.cpp``); the airframe follows the demand with a first-order lag
  (``roll_tau_s``) and a roll-rate limit, and turns at ``turn_efficiency``
  of the coordinated-turn rate ``g tan(bank) / V``; these three figures are
  calibrated against SITL flights (docs/sitl.md).
- waypoint switching (``Plane::verify_nav_wp``): a waypoint is done when the
  aircraft is within ``min(WP_RADIUS, L1) * min(|turn|, 90) / 90`` of it, turn
  being the heading change to the next leg (``AP_L1_Control::turn_distance``,
  ``Plane::setup_turn_angle``), or when it has crossed the line through it at
  right angles to the leg (``past_interval_finish_line``); the next leg then
  runs from that waypoint (``prev_WP_loc = next_WP_loc``).
- NAV_TAKEOFF: the aircraft climbs out on its heading at arming (the runway
  heading); NAV_LAND: the final is flown as a leg, touch-down at the landing
  point (the flare holds the wings within ``LEVEL_ROLL_LIMIT``, not modelled).

No wind, constant speed per leg, level flight: what matters for the
horizontal track in ArduPlane SITL's default plane model. Takes and returns
local metres (x east, y north), headings in radians counter-clockwise from x.

Each leg is stepped by a kernel compiled with numba (:func:`compiled`;
cached on disk after the first run) writing into growing arrays
(:class:`TrackBuffer`): the same arithmetic as the plain Python it is
(``jit=False``), which the tests compare it with. On uav_sitl's and the bench
case's missions the compiled flight was 4 - 14 times faster than the
list-building loop it replaced, and point for point the same.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba.extending import register_jitable

G_MPS2 = 9.80665
L1_DAMPING = 0.75  # NAVL1_DAMPING default (AP_L1_Control.cpp)


@dataclass(frozen=True)
class L1Settings:
    """The autopilot parameters that shape the track, and the airframe's roll response."""

    period_s: float = 17.0  # NAVL1_PERIOD (default 17; SITL's plane.parm sets 15)
    damping: float = L1_DAMPING  # NAVL1_DAMPING
    wp_radius_m: float = 90.0  # WP_RADIUS (default 90; plane.parm 50)
    roll_limit_deg: float = 45.0  # ROLL_LIMIT_DEG
    roll_tau_s: float = 0.3  # first-order lag of the bank behind its demand (calibrated)
    roll_rate_dps: float = 60.0  # steepest bank change the airframe makes (calibrated)
    # turn rate flown / (g tan(bank) / V): fitted to SITL flights at ROLL_LIMIT_DEG
    # 13 and 14.8 (its plane turned at the limit no faster than a coordinated
    # 9.6 degree bank would at 13); docs/sitl.md
    turn_efficiency: float = 0.70

    def l1_m(self, speed_mps: float) -> float:
        return self.damping * self.period_s * speed_mps / math.pi


@dataclass(frozen=True)
class PredictedTrack:
    xy: np.ndarray  # (n, 2) local metres, one row per step
    bank_deg: np.ndarray  # (n,) flown bank
    reached: tuple[int, ...]  # step index at which each waypoint was done
    # (n,) True where the point was laid along a leg the aircraft had settled
    # on (within SETTLED_XTRACK_M of it); None: every point integrated
    settled: np.ndarray | None = None

    def legs(self) -> np.ndarray:
        """Per track point, the leg (waypoint k to k + 1) it was flown on: the
        first whose end was reached at or after it (for the points after the
        last one reached, the leg after it, on which a stopped flight ended)."""
        return np.searchsorted(np.asarray(self.reached, dtype=np.int64), np.arange(len(self.xy)))


# Asked at each waypoint reached, with the leg about to be flown (from
# waypoint ``leg`` to ``leg + 1``) and the track so far (its x, its y and,
# per point, whether it was laid along a settled leg; numpy views that the
# flight goes on writing past): True ends the prediction there. The
# prediction is causal, so what it has laid is what the whole flight would
# lay; a caller that only needs to know whether the track goes beyond some
# bound stops once it has (sarmission.trackplan).
StopCheck = Callable[[int, np.ndarray, np.ndarray, np.ndarray], bool]


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


# On a straight leg the aircraft settles onto the line (L1 guidance converges
# exponentially); once it is this close, with the wings this level, the steps up
# to the waypoint's acceptance change nothing the checks can see, so they are
# laid along the leg (lay_settled) instead of being integrated one by one.
SETTLED_XTRACK_M = 0.01
SETTLED_ANGLE_RAD = 1e-4
_SETTLED_MIN_STEPS = 8  # a shorter stretch is integrated as usual


# What a leg's kernel returns as its status: the leg's waypoint was done;
# the track buffers are full (TrackBuffer.fly grows them and the leg goes on
# exactly as if it had not stopped); the step budget ran out.
REACHED, FULL, OUT_OF_STEPS = 0, 1, 2


class TrackBuffer:
    """The points of a stepped flight as it is written: x, y, |bank| and
    whether the point was laid along a settled leg, in arrays grown by
    doubling (the compiled leg kernels write into them)."""

    def __init__(self, x: float, y: float, capacity: int) -> None:
        capacity = max(int(capacity), 16)
        self.xs = np.empty(capacity)
        self.ys = np.empty(capacity)
        self.banks = np.empty(capacity)
        self.settled = np.zeros(capacity, np.bool_)
        self.xs[0], self.ys[0], self.banks[0] = x, y, 0.0
        self.n = 1

    def grow(self) -> None:
        size = 2 * len(self.xs)
        for name in ("xs", "ys", "banks"):
            old = getattr(self, name)
            new = np.empty(size)
            new[: self.n] = old[: self.n]
            setattr(self, name, new)
        settled = np.zeros(size, np.bool_)
        settled[: self.n] = self.settled[: self.n]
        self.settled = settled

    def fly(self, kernel: Callable, steps: int, state: tuple, params: tuple):
        """One leg flown by ``kernel`` (``kernel(xs, ys, banks, settled, n,
        steps, *state, *params)`` returning ``(n, steps, *state, status)``),
        the buffers grown whenever it stops FULL and the leg flown on from
        where it stopped. Returns (steps, state, status)."""
        while True:
            n, steps, *state, status = kernel(
                self.xs, self.ys, self.banks, self.settled, self.n, steps, *state, *params
            )
            self.n = n
            if status != FULL:
                return steps, tuple(state), status
            self.grow()

    def views(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The track so far (x, y, settled), as :data:`StopCheck` gets it."""
        return self.xs[: self.n], self.ys[: self.n], self.settled[: self.n]

    def finished(self, reached: list[int], banks_deg: np.ndarray) -> PredictedTrack:
        n = self.n
        return PredictedTrack(
            np.column_stack([self.xs[:n], self.ys[:n]]),
            banks_deg,
            tuple(reached),
            self.settled[:n].copy(),
        )


def leg_ends(wp: np.ndarray, leg: int) -> tuple[float, float, float, float]:
    """The start and end of leg ``leg`` of ``wp`` as floats: ax, ay, bx, by."""
    return float(wp[leg, 0]), float(wp[leg, 1]), float(wp[leg + 1, 0]), float(wp[leg + 1, 1])


def track_capacity(lengths: np.ndarray, step_m: float) -> int:
    """A first size for the buffers of a flight over legs of ``lengths``."""
    return int(1.25 * float(np.sum(lengths)) / step_m) + 4 * len(lengths) + 1024


@functools.cache
def compiled(kernel: Callable) -> Callable:
    """``kernel`` compiled with numba (cached on disk beside the module; as it
    is with NUMBA_DISABLE_JIT=1): the same arithmetic either way. The
    guidance models' leg kernels and flown J's row count
    (:func:`sarmission.flown._count_rows`) are compiled by it; their tests
    compare each with its plain Python."""
    from numba import njit

    return njit(cache=True, nogil=True)(kernel)


@register_jitable
def lay_settled(bufs, n, k, along, step_m, leg, xtrack, bank):
    """``k`` steps of a settled stretch written from index ``n`` of ``bufs``
    (x, y, |bank|, settled): laid along the leg (``leg``: its start and unit
    direction, ax, ay, ux, uy) at the cross-track it settled at, from
    ``along``, at ``bank``. Returns the new ``n``. Part of both guidance
    models' compiled kernels (numba's register_jitable), plain Python when
    called from plain Python."""
    xs, ys, banks, settled = bufs
    ax, ay, ux, uy = leg
    for j in range(k):
        s = along + step_m * (j + 1)
        xs[n + j] = ax + s * ux - xtrack * uy
        ys[n + j] = ay + s * uy + xtrack * ux
        banks[n + j] = bank
        settled[n + j] = True
    return n + k


# fmt: off
def _l1_leg(
    xs, ys, rolls, settled, n, steps,  # the buffers, the points and steps so far
    x, y, psi, phi,  # the state
    max_steps, ax, ay, bx, by, ab_len, v, dt, step_m, l1, accept, last,  # the leg
    lat_gain, lag_k, rate_step, roll_lim, eff_g, skip_settled,  # the guidance and airframe
):
    # fmt: on
    """One leg, A to B, of :func:`predict_track`: steps written from index
    ``n`` of the buffers, from the state (x, y, psi, phi). Returns (n, steps,
    x, y, psi, phi, status) for :meth:`TrackBuffer.fly`.

    Plain Python on floats, compiled by :func:`compiled`: the velocity of the
    position update is kept for the next step, and the clamps are comparisons
    (the same arithmetic, in the same order, as the loop it replaced)."""
    pi = math.pi
    two_pi = 2.0 * math.pi
    half_pi = 0.5 * math.pi
    cap = len(xs)
    ux, uy = (bx - ax) / ab_len, (by - ay) / ab_len
    bearing = math.atan2(by - ay, bx - ax)
    # where a settled aircraft may be laid to: short of B's acceptance
    settle_to = ab_len - (0.0 if last else accept) - 3.0 * step_m
    bufs, leg = (xs, ys, rolls, settled), (ax, ay, ux, uy)  # for lay_settled
    behind_a = v * 3.0
    vx, vy = v * math.cos(psi), v * math.sin(psi)
    while steps < max_steps:
        if n >= cap:
            return n, steps, x, y, psi, phi, FULL
        # Cross track (left of track positive) and along track, from A.
        rx, ry = x - ax, y - ay
        xtrack = ux * ry - uy * rx
        along = ux * rx + uy * ry
        wp_a = math.hypot(rx, ry)
        if wp_a > l1 and along / (wp_a if wp_a > 1.0 else 1.0) < -0.7071:
            tx, ty = -rx / wp_a, -ry / wp_a
            nu = math.atan2(vy * tx - vx * ty, vx * tx + vy * ty)
        elif along > ab_len + behind_a:
            bxr, byr = x - bx, y - by
            dist = math.hypot(bxr, byr)
            tx, ty = -bxr / dist, -byr / dist
            nu = math.atan2(vy * tx - vx * ty, vx * tx + vy * ty)
        else:
            if (
                skip_settled
                and abs(xtrack) < SETTLED_XTRACK_M
                and abs(phi) < SETTLED_ANGLE_RAD
                and abs((psi - bearing + pi) % two_pi - pi) < SETTLED_ANGLE_RAD
            ):
                k = min(int((settle_to - along) // step_m), max_steps - steps)
                if k >= _SETTLED_MIN_STEPS:
                    if n + k > cap:
                        return n, steps, x, y, psi, phi, FULL
                    n = lay_settled(bufs, n, k, along, step_m, leg, xtrack, abs(phi))
                    x, y = xs[n - 1], ys[n - 1]
                    steps += k
                    continue
            nu2 = math.atan2(vy * ux - vx * uy, vx * ux + vy * uy)
            s1 = xtrack / l1
            s1 = -0.7071 if s1 < -0.7071 else (0.7071 if s1 > 0.7071 else s1)
            nu = math.asin(s1) + nu2
        # The cross products above are ArduPilot's (north, east) ones written
        # in (east, north): positive Nu banks right, i.e. clockwise here.
        nu = -half_pi if nu < -half_pi else (half_pi if nu > half_pi else nu)
        lat_acc = lat_gain * math.sin(nu)
        demand = -math.atan(lat_acc / G_MPS2)  # counter-clockwise positive bank
        demand = -roll_lim if demand < -roll_lim else (roll_lim if demand > roll_lim else demand)
        dphi = (demand - phi) * lag_k
        dphi = -rate_step if dphi < -rate_step else (rate_step if dphi > rate_step else dphi)
        phi += dphi
        psi = (psi + eff_g * math.tan(phi) / v * dt + pi) % two_pi - pi
        vx, vy = v * math.cos(psi), v * math.sin(psi)
        x += vx * dt
        y += vy * dt
        xs[n] = x
        ys[n] = y
        rolls[n] = abs(phi)
        n += 1
        steps += 1
        to_b = math.hypot(x - bx, y - by)
        past = ux * (x - bx) + uy * (y - by) >= 0.0
        if (not last and to_b <= accept) or past:
            return n, steps, x, y, psi, phi, REACHED
    return n, steps, x, y, psi, phi, OUT_OF_STEPS


def predict_track(
    waypoints: np.ndarray,
    speeds_mps: np.ndarray | float,
    settings: L1Settings,
    start_heading_rad: float | None = None,
    step_m: float = 2.0,
    max_steps: int = 2_000_000,
    skip_settled: bool = True,
    stop: StopCheck | None = None,
    jit: bool = True,
) -> PredictedTrack:
    """Fly ``waypoints`` (local metres; the first is the start, the last the
    landing point) as ArduPlane's L1 guidance would. ``speeds_mps`` is one
    speed or one per leg (the speed flown towards waypoint i+1). The aircraft
    starts at the first waypoint on ``start_heading_rad`` (default: along the
    first leg) and stops when it passes the last one.

    One track point per ``step_m`` of flight. With ``skip_settled`` the
    stretches where the aircraft has settled on a straight leg (within
    SETTLED_XTRACK_M of it, heading and bank within SETTLED_ANGLE_RAD) are laid
    along the leg instead of integrated: the same points to within
    SETTLED_XTRACK_M, and most of a long mission's steps (tests/test_tracking.py
    compares both ways).

    ``stop`` (:data:`StopCheck`) may end the flight at a waypoint: the track
    returned is then the part flown so far, point for point the start of the
    whole one. ``jit=False`` flies the legs in plain Python (the reference
    the compiled kernel is tested against)."""
    wp = np.asarray(waypoints, float)
    n = len(wp)
    if n < 2:
        return PredictedTrack(wp.copy(), np.zeros(len(wp)), ())
    speeds = np.broadcast_to(np.asarray(speeds_mps, float), (n - 1,))
    d = np.diff(wp, axis=0)
    lengths = np.hypot(d[:, 0], d[:, 1])
    bearings = np.arctan2(d[:, 1], d[:, 0])
    x, y = float(wp[0, 0]), float(wp[0, 1])
    psi = float(bearings[0]) if start_heading_rad is None else start_heading_rad
    phi = 0.0
    k_l1 = 4.0 * settings.damping**2
    roll_lim = math.radians(settings.roll_limit_deg)
    rate_lim = math.radians(settings.roll_rate_dps)
    lag = settings.roll_tau_s
    eff_g = settings.turn_efficiency * G_MPS2
    fly_leg = compiled(_l1_leg) if jit else _l1_leg
    buf = TrackBuffer(x, y, track_capacity(lengths, step_m))  # banks: |bank| in radians
    reached = []
    steps = 0
    for leg in range(n - 1):
        if steps >= max_steps or (stop is not None and leg and stop(leg, *buf.views())):
            break
        ab_len = float(lengths[leg])
        if ab_len < 1e-6:
            reached.append(buf.n - 1)
            continue
        v = float(speeds[leg])
        dt = step_m / v
        l1 = max(settings.l1_m(v), 1e-3)
        # Acceptance distance for B: AP_L1_Control::turn_distance.
        if leg + 2 < n:
            bearing = math.atan2(float(d[leg, 1]), float(d[leg, 0]))
            turn = abs(math.degrees(_wrap(float(bearings[leg + 1]) - bearing)))
        else:
            turn = 90.0
        accept = min(settings.wp_radius_m, l1) * min(turn, 90.0) / 90.0
        params = (
            max_steps,
            *leg_ends(wp, leg),
            ab_len,
            v,
            dt,
            step_m,
            l1,
            accept,
            leg == n - 2,
            k_l1 * v * v / l1,
            min(1.0, dt / lag),
            rate_lim * dt,
            roll_lim,
            eff_g,
            skip_settled,
        )
        steps, (x, y, psi, phi), status = buf.fly(fly_leg, steps, (x, y, psi, phi), params)
        if status == REACHED:
            reached.append(buf.n - 1)
    return buf.finished(reached, np.degrees(buf.banks[: buf.n]))
