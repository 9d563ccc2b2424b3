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
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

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


# Asked at each waypoint reached, with the leg about to be flown (from
# waypoint ``leg`` to ``leg + 1``) and the track so far (xs, ys and the laid
# stretches as (first index, count)): True ends the prediction there. The
# prediction is causal, so what it has laid is what the whole flight would
# lay; a caller that only needs to know whether the track goes beyond some
# bound stops once it has (sarmission.trackplan).
StopCheck = Callable[[int, list[float], list[float], list[tuple[int, int]]], bool]


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


# On a straight leg the aircraft settles onto the line (L1 guidance converges
# exponentially); once it is this close, with the wings this level, the steps up
# to the waypoint's acceptance change nothing the checks can see, so they are
# laid along the leg in one numpy call instead of being integrated one by one.
SETTLED_XTRACK_M = 0.01
SETTLED_ANGLE_RAD = 1e-4
_SETTLED_MIN_STEPS = 8  # a shorter stretch is integrated as usual


def predict_track(
    waypoints: np.ndarray,
    speeds_mps: np.ndarray | float,
    settings: L1Settings,
    start_heading_rad: float | None = None,
    step_m: float = 2.0,
    max_steps: int = 2_000_000,
    skip_settled: bool = True,
    stop: StopCheck | None = None,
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
    whole one."""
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
    # The loop runs once per step of a long mission: math's functions bound
    # to locals, the clamps as comparisons, and the velocity of the position
    # update kept for the next step (the same arithmetic, in the same order).
    sin, cos, tan, atan, atan2 = math.sin, math.cos, math.tan, math.atan, math.atan2
    asin, hypot = math.asin, math.hypot
    pi, two_pi, half_pi = math.pi, 2 * math.pi, math.pi / 2
    xs, ys, rolls = [x], [y], [0.0]  # rolls: |bank| in radians, degrees at the end
    append_x, append_y, append_roll = xs.append, ys.append, rolls.append
    laid = []  # (first index, count) of each settled stretch
    reached = []
    steps = 0
    for leg in range(n - 1):
        if steps >= max_steps or (stop is not None and leg and stop(leg, xs, ys, laid)):
            break
        ab_len = float(lengths[leg])
        if ab_len < 1e-6:
            reached.append(len(xs) - 1)
            continue
        v = float(speeds[leg])
        dt = step_m / v
        ax, ay = float(wp[leg, 0]), float(wp[leg, 1])
        bx, by = float(wp[leg + 1, 0]), float(wp[leg + 1, 1])
        ux, uy = (bx - ax) / ab_len, (by - ay) / ab_len
        bearing = atan2(by - ay, bx - ax)
        l1 = max(settings.l1_m(v), 1e-3)
        # Acceptance distance for B: AP_L1_Control::turn_distance.
        if leg + 2 < n:
            turn = abs(math.degrees(_wrap(float(bearings[leg + 1]) - bearing)))
        else:
            turn = 90.0
        accept = min(settings.wp_radius_m, l1) * min(turn, 90.0) / 90.0
        last = leg == n - 2
        lat_gain = k_l1 * v * v / l1
        lag_k = min(1.0, dt / lag)
        rate_step = rate_lim * dt
        # where a settled aircraft may be laid to: short of B's acceptance
        settle_to = ab_len - (0.0 if last else accept) - 3.0 * step_m
        behind_a = v * 3.0
        vx, vy = v * cos(psi), v * sin(psi)
        while steps < max_steps:
            # Cross track (left of track positive) and along track, from A.
            rx, ry = x - ax, y - ay
            xtrack = ux * ry - uy * rx
            along = ux * rx + uy * ry
            wp_a = hypot(rx, ry)
            if wp_a > l1 and along / (wp_a if wp_a > 1.0 else 1.0) < -0.7071:
                tx, ty = -rx / wp_a, -ry / wp_a
                nu = atan2(vy * tx - vx * ty, vx * tx + vy * ty)
            elif along > ab_len + behind_a:
                bxr, byr = x - bx, y - by
                dist = hypot(bxr, byr)
                tx, ty = -bxr / dist, -byr / dist
                nu = atan2(vy * tx - vx * ty, vx * tx + vy * ty)
            else:
                if (
                    skip_settled
                    and abs(xtrack) < SETTLED_XTRACK_M
                    and abs(phi) < SETTLED_ANGLE_RAD
                    and abs((psi - bearing + pi) % two_pi - pi) < SETTLED_ANGLE_RAD
                ):
                    k = min(int((settle_to - along) // step_m), max_steps - steps)
                    if k >= _SETTLED_MIN_STEPS:
                        lay_settled(xs, ys, laid, along, k, step_m, (ax, ay), (ux, uy), xtrack)
                        rolls.extend([abs(phi)] * k)
                        x, y = xs[-1], ys[-1]
                        steps += k
                        continue
                nu2 = atan2(vy * ux - vx * uy, vx * ux + vy * uy)
                s1 = xtrack / l1
                s1 = -0.7071 if s1 < -0.7071 else (0.7071 if s1 > 0.7071 else s1)
                nu = asin(s1) + nu2
            # The cross products above are ArduPilot's (north, east) ones written
            # in (east, north): positive Nu banks right, i.e. clockwise here.
            nu = -half_pi if nu < -half_pi else (half_pi if nu > half_pi else nu)
            lat_acc = lat_gain * sin(nu)
            demand = -atan(lat_acc / G_MPS2)  # counter-clockwise positive bank
            demand = (
                -roll_lim if demand < -roll_lim else (roll_lim if demand > roll_lim else demand)
            )
            dphi = (demand - phi) * lag_k
            dphi = -rate_step if dphi < -rate_step else (rate_step if dphi > rate_step else dphi)
            phi += dphi
            psi = (psi + eff_g * tan(phi) / v * dt + pi) % two_pi - pi
            vx, vy = v * cos(psi), v * sin(psi)
            x += vx * dt
            y += vy * dt
            append_x(x)
            append_y(y)
            append_roll(abs(phi))
            steps += 1
            to_b = hypot(x - bx, y - by)
            past = ux * (x - bx) + uy * (y - by) >= 0.0
            if (not last and to_b <= accept) or past:
                reached.append(len(xs) - 1)
                break
    return finished_track(xs, ys, np.degrees(np.asarray(rolls)), reached, laid)


def lay_settled(
    xs: list[float],
    ys: list[float],
    laid: list[tuple[int, int]],
    along_m: float,
    k: int,
    step_m: float,
    a: tuple[float, float],
    u: tuple[float, float],
    xtrack_m: float,
) -> None:
    """Extend the track by ``k`` steps of a settled stretch: laid along the
    leg from ``a`` (unit direction ``u``) at the cross-track it settled at,
    from ``along_m``; recorded in ``laid`` as (first index, count)."""
    (ax, ay), (ux, uy) = a, u
    laid.append((len(xs), k))
    s = along_m + step_m * np.arange(1, k + 1)
    xs.extend((ax + s * ux - xtrack_m * uy).tolist())
    ys.extend((ay + s * uy + xtrack_m * ux).tolist())


def finished_track(
    xs: list[float],
    ys: list[float],
    banks_deg: np.ndarray,
    reached: list[int],
    laid: list[tuple[int, int]],
) -> PredictedTrack:
    """The PredictedTrack of a stepped flight, its laid stretches marked settled."""
    settled = np.zeros(len(xs), bool)
    for first, k in laid:
        settled[first : first + k] = True
    return PredictedTrack(np.column_stack([xs, ys]), banks_deg, tuple(reached), settled)
