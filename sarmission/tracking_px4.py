"""How PX4 flies a list of waypoints: a fast kinematic model of its fixed-wing
NPFG guidance (the default lateral guidance of PX4 v1.14 and v1.15), for
predicting the track before the mission is flown. The PX4 counterpart of
:mod:`sarmission.tracking`, with the same output (:class:`PredictedTrack`).

The rules follow PX4-Autopilot's source (derived from it, not calibrated
against a PX4 flight: no PX4 SITL was flown for it, docs/sitl.md):

- guidance law (``src/lib/npfg/npfg.cpp``, ``NPFG::guideToPath``): the time
  constant ``NPFG_PERIOD * NPFG_DAMPING`` (``timeConst``), the track error
  bound ``ground speed x time constant`` (``trackErrorBound``), the normalised
  track error ``|e| / bound`` clamped to [0, 1], the look-ahead angle
  ``pi/2 (nte - 1)^2`` (``lookAheadAngle``) and the bearing
  ``cos(angle) x (unit vector to the path) + sin(angle) x (path tangent)``
  (``bearingVec``); the lateral acceleration ``p_gain V sin(bearing error)``
  with ``p_gain = 4 pi NPFG_DAMPING / period`` (``pGain``, ``lateralAccel``),
  held at ``p_gain V`` beyond 90 degrees of error. Without wind the air
  velocity reference is the bearing at the nominal airspeed
  (``refAirVelocity``), and waypoint legs have no curvature, so neither the
  feed-forward term nor the period's upper bound acts.
- the period's lower bound (``NPFG::adaptPeriod``, ``periodLowerBound``, on by
  default with ``NPFG_LB_PERIOD``): the period flown is at least
  ``pi NPFG_ROLL_TC / NPFG_DAMPING x NPFG_PERIOD_SF`` (3.37 s at the defaults).
- the roll setpoint ``atan(a / g)`` limited to ``FW_R_LIM``
  (``NPFG::updateRollSetpoint``), slewed at ``FW_PN_R_SLEW_MAX``
  (``FixedwingPositionControl``'s ``_roll_slew_rate``, PX4 v1.15); the
  attitude loop follows it with the roll time constant ``FW_R_TC`` and the
  rate limit ``FW_R_RMAX`` (``fw_att_control``), and the aircraft turns at
  the coordinated rate ``g tan(bank) / V`` times ``turn_efficiency`` (1: not
  calibrated for PX4).
- legs (``FixedwingPositionControl::control_auto_position``,
  ``navigateWaypoints``): the leg after NAV_TAKEOFF (previous setpoint of
  type TAKEOFF) is flown straight at its waypoint (``navigateWaypoint``);
  later legs follow the line from the previous waypoint (``navigateLine``),
  except behind the previous waypoint and farther from it than the switch
  distance (straight at it) and past the current one (straight back to it).
- waypoint acceptance (``NPFG::switchDistance``,
  ``FixedwingPositionControl::status_publish``,
  ``Navigator::get_acceptance_radius``, ``MissionBlock::position_achieved``):
  a waypoint is reached within ``max(NAV_WAYPOINT param2, switch distance)``
  of it, the switch distance being ``min(500 m, NPFG_SW_DST_MLT x track error
  bound)``; only when that is zero does ``NAV_ACC_RAD`` stand in. The
  missions here write param2 = 0, so a fixed-wing PX4 accepts its waypoints
  at the switch distance and NAV_ACC_RAD does not change the track. There
  is no "passed the waypoint" rule as in ArduPlane.
- NAV_LAND: the final is the line from the last waypoint to the landing point
  (``control_auto_landing_straight``); the track stops at the landing point.

Not modelled: wind, the altitude acceptance (``NAV_FW_ALT_RAD``; a waypoint
reached laterally but more than that off its altitude is circled until the
altitude is reached, ``handle_setpoint_type``), runway take-off. Takes and
returns local metres (x east, y north), headings in radians counter-clockwise
from x.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sarmission.tracking import (
    _SETTLED_MIN_STEPS,
    FULL,
    G_MPS2,
    OUT_OF_STEPS,
    REACHED,
    SETTLED_ANGLE_RAD,
    SETTLED_XTRACK_M,
    PredictedTrack,
    StopCheck,
    TrackBuffer,
    compiled,
    lay_settled,
    leg_ends,
    track_capacity,
)

# PX4's defaults (fw_path_navigation_params.c, navigator_params.c,
# fw_att_control_params.c): what a vehicle flies when no file sets them.
PX4_NPFG_PERIOD_S = 10.0
PX4_NPFG_DAMPING = 0.7
PX4_NPFG_SW_DST_MLT = 0.32
PX4_NAV_ACC_RAD_M = 10.0
PX4_FW_R_LIM_DEG = 50.0
SWITCH_DISTANCE_CAP_M = 500.0  # the wp_radius FixedwingPositionControl passes to switchDistance
NAV_EPSILON_POSITION_M = 0.001  # navigation.h: an acceptance radius below this is unset
# A waypoint the aircraft has not reached after flying its leg and this many
# full turns at the bank limit is given up and the next leg begins (PX4
# would keep turning back to it, navigateWaypoints; the cross-track shows it).
MISSED_TURNS = 2
# The model's time step, the roll setpoint held over it. PX4's position
# controller runs at 50 Hz (FixedwingPositionControl:
# _local_pos_sub.set_interval_ms(20)); stepping at 20 Hz moves the cross-track
# p95 and maximum of uav_sitl's missions by under 0.5 m against 100 Hz, at
# two fifths of the cost of 50 Hz.
STEP_S = 0.05


@dataclass(frozen=True)
class NPFGSettings:
    """PX4's parameters that shape the track, and the airframe's roll response."""

    period_s: float = PX4_NPFG_PERIOD_S  # NPFG_PERIOD
    damping: float = PX4_NPFG_DAMPING  # NPFG_DAMPING
    switch_distance_multiplier: float = PX4_NPFG_SW_DST_MLT  # NPFG_SW_DST_MLT
    roll_limit_deg: float = PX4_FW_R_LIM_DEG  # FW_R_LIM
    nav_acc_rad_m: float = PX4_NAV_ACC_RAD_M  # NAV_ACC_RAD
    item_acceptance_m: float = 0.0  # NAV_WAYPOINT param2, as sarmission.mission writes it
    period_lower_bound: bool = True  # NPFG_LB_PERIOD
    roll_time_const_s: float = 0.5  # NPFG_ROLL_TC (the period's lower bound only)
    period_safety_factor: float = 1.5  # NPFG_PERIOD_SF
    roll_slew_dps: float = 90.0  # FW_PN_R_SLEW_MAX (0: no slew limit)
    roll_tc_s: float = 0.4  # FW_R_TC
    roll_rate_dps: float = 70.0  # FW_R_RMAX
    turn_efficiency: float = 1.0  # turn rate flown / (g tan(bank) / V); not calibrated

    def adapted_period_s(self) -> float:
        """The period flown on a straight leg without wind (``NPFG::adaptPeriod``)."""
        if not self.period_lower_bound or self.roll_time_const_s <= 0.0:
            return self.period_s
        lower = math.pi * self.roll_time_const_s / self.damping * self.period_safety_factor
        return max(self.period_s, lower)

    def track_error_bound_m(self, speed_mps: float) -> float:
        """``NPFG::trackErrorBound`` at ground speed ``speed_mps``."""
        time_const = self.adapted_period_s() * self.damping
        if speed_mps > 1.0:
            return speed_mps * time_const
        return 0.5 * time_const * (speed_mps * speed_mps + 1.0)

    def switch_distance_m(self, speed_mps: float) -> float:
        """``NPFG::switchDistance(500)``: what the position controller publishes
        as its acceptance radius."""
        return min(
            SWITCH_DISTANCE_CAP_M,
            self.track_error_bound_m(speed_mps) * self.switch_distance_multiplier,
        )

    def acceptance_m(self, speed_mps: float) -> float:
        """Where a fixed-wing PX4 counts a waypoint reached
        (``MissionBlock::position_achieved`` with ``Navigator::get_acceptance_radius``)."""
        switch = self.switch_distance_m(speed_mps)
        radius = max(self.item_acceptance_m, switch)
        if radius < NAV_EPSILON_POSITION_M:
            radius = max(self.nav_acc_rad_m, switch)
        return radius

    def step_m(self, speed_mps: float) -> float:
        """The integration step: the flight of one STEP_S."""
        return max(0.25, speed_mps * STEP_S)


# fmt: off
def _npfg_leg(
    xs, ys, banks, settled, n, steps,  # the buffers, the points and steps so far
    x, y, psi, phi, roll_sp,  # the state
    max_steps, limit, ax, ay, bx, by, ab_len, v, dt, step_m,  # the leg
    bound, switch, accept, last, after_takeoff,
    lag_k, rate_step, slew_step, p_gain, roll_lim, eff_g, skip_settled,  # guidance and airframe
):
    # fmt: on
    """One leg, A to B, of :func:`predict_track`, steps written from index
    ``n`` of the buffers from the state (x, y, psi, phi, roll_sp), at most up
    to ``limit`` steps (the leg's budget). Returns (n, steps, x, y, psi, phi,
    roll_sp, status) for :meth:`sarmission.tracking.TrackBuffer.fly`; status
    OUT_OF_STEPS: missed, or ``max_steps`` (the next leg from here). Plain
    Python on floats, compiled by :func:`sarmission.tracking.compiled`."""
    pi = math.pi
    two_pi = 2.0 * math.pi
    cap = len(xs)
    ux, uy = (bx - ax) / ab_len, (by - ay) / ab_len
    bearing = math.atan2(uy, ux)
    settle_to = ab_len - (0.0 if last else accept) - 3.0 * step_m
    bufs, leg = (xs, ys, banks, settled), (ax, ay, ux, uy)  # for lay_settled
    while steps < limit:
        if n >= cap:
            return n, steps, x, y, psi, phi, roll_sp, FULL
        rx, ry = x - ax, y - ay
        along = ux * rx + uy * ry
        xtrack = ux * ry - uy * rx  # left of the leg positive
        # the final (NAV_LAND) is always the line: control_auto_landing_straight
        behind = not last and along < 0.0 and math.hypot(rx, ry) > switch
        if after_takeoff or behind:
            # navigateWaypoint: the bearing is the direction to the point
            tx, ty = (bx, by) if after_takeoff else (ax, ay)
            dx, dy = tx - x, ty - y
            norm = math.hypot(dx, dy)
            bear_x, bear_y = (dx / norm, dy / norm) if norm > 1e-9 else (0.0, 0.0)
        elif along > ab_len and not last:
            dx, dy = bx - x, by - y  # past B: straight back to it
            norm = math.hypot(dx, dy)
            bear_x, bear_y = (dx / norm, dy / norm) if norm > 1e-9 else (0.0, 0.0)
        else:
            if (
                skip_settled
                and abs(xtrack) < SETTLED_XTRACK_M
                and abs(phi) < SETTLED_ANGLE_RAD
                and abs(roll_sp) < SETTLED_ANGLE_RAD
                and abs((psi - bearing + pi) % two_pi - pi) < SETTLED_ANGLE_RAD
            ):
                k = min(int((settle_to - along) // step_m), max_steps - steps)
                if k >= _SETTLED_MIN_STEPS:
                    if n + k > cap:
                        return n, steps, x, y, psi, phi, roll_sp, FULL
                    n = lay_settled(bufs, n, k, along, step_m, leg, xtrack, abs(phi))
                    x, y = xs[n - 1], ys[n - 1]
                    steps += k
                    continue
            # navigateLine + NPFG::guideToPath: look-ahead from the track error
            nte = min(1.0, abs(xtrack) / bound)
            look = 0.5 * pi * (nte - 1.0) ** 2
            side = -1.0 if xtrack > 0.0 else 1.0  # towards the line: right when left of it
            nx, ny = -uy * side, ux * side
            c, s_ = math.cos(look), math.sin(look)
            bear_x, bear_y = c * nx + s_ * ux, c * ny + s_ * uy
        # NPFG::lateralAccel, counter-clockwise positive
        hx, hy = math.cos(psi), math.sin(psi)
        cross = hx * bear_y - hy * bear_x
        if hx * bear_x + hy * bear_y < 0.0:
            lat_acc = p_gain * v * (-1.0 if cross < 0.0 else 1.0)
        else:
            lat_acc = p_gain * v * cross
        demand = max(-roll_lim, min(roll_lim, math.atan(lat_acc / G_MPS2)))
        roll_sp = max(roll_sp - slew_step, min(roll_sp + slew_step, demand))
        dphi = (roll_sp - phi) * lag_k
        phi_next = phi + max(-rate_step, min(rate_step, dphi))
        # trapezoidal turn rate and the mid-step heading: second order in the step
        dpsi = eff_g * 0.5 * (math.tan(phi) + math.tan(phi_next)) / v * dt
        phi = phi_next
        x += v * math.cos(psi + 0.5 * dpsi) * dt
        y += v * math.sin(psi + 0.5 * dpsi) * dt
        psi = (psi + dpsi + pi) % two_pi - pi
        xs[n] = x
        ys[n] = y
        banks[n] = abs(phi)
        n += 1
        steps += 1
        if last:
            if ux * (x - bx) + uy * (y - by) >= 0.0:
                return n, steps, x, y, psi, phi, roll_sp, REACHED
        elif math.hypot(x - bx, y - by) <= accept:
            return n, steps, x, y, psi, phi, roll_sp, REACHED
    return n, steps, x, y, psi, phi, roll_sp, OUT_OF_STEPS


def predict_track(
    waypoints: np.ndarray,
    speeds_mps: np.ndarray | float,
    settings: NPFGSettings,
    start_heading_rad: float | None = None,
    step_m: float | None = None,
    max_steps: int = 2_000_000,
    skip_settled: bool = True,
    stop: StopCheck | None = None,
    jit: bool = True,
) -> PredictedTrack:
    """Fly ``waypoints`` (local metres; the first is the take-off point, the
    last the landing point) as PX4's NPFG guidance would. ``speeds_mps`` is
    one speed or one per leg. The aircraft starts at the first waypoint on
    ``start_heading_rad`` (default: along the first leg) and stops when it
    passes the last one. One track point per ``step_m`` of flight (default
    :meth:`NPFGSettings.step_m` at the slowest speed); ``skip_settled``,
    ``stop`` and ``jit`` as in :func:`sarmission.tracking.predict_track`."""
    wp = np.asarray(waypoints, float)
    n = len(wp)
    if n < 2:
        return PredictedTrack(wp.copy(), np.zeros(len(wp)), ())
    speeds = np.broadcast_to(np.asarray(speeds_mps, float), (n - 1,))
    if step_m is None:
        step_m = settings.step_m(float(np.min(speeds)))
    d = np.diff(wp, axis=0)
    lengths = np.hypot(d[:, 0], d[:, 1])
    bearings = np.arctan2(d[:, 1], d[:, 0])
    x, y = float(wp[0, 0]), float(wp[0, 1])
    psi = float(bearings[0]) if start_heading_rad is None else start_heading_rad
    phi = 0.0
    roll_sp = 0.0
    roll_lim = math.radians(settings.roll_limit_deg)
    period = settings.adapted_period_s()
    p_gain = 4.0 * math.pi * settings.damping / period
    eff_g = settings.turn_efficiency * G_MPS2
    fly_leg = compiled(_npfg_leg) if jit else _npfg_leg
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
        bound = settings.track_error_bound_m(v)
        # PX4 keeps turning back to a waypoint it missed; the model gives up
        # after the leg plus two full turns at the bank limit (MISSED_TURNS)
        turn_r = v * v / (eff_g * math.tan(roll_lim)) if roll_lim > 0 else math.inf
        budget = steps + int((ab_len + bound + MISSED_TURNS * 2 * math.pi * turn_r) / step_m) + 1
        params = (
            max_steps,
            min(max_steps, budget),
            *leg_ends(wp, leg),
            ab_len,
            v,
            dt,
            step_m,
            bound,
            settings.switch_distance_m(v),
            settings.acceptance_m(v),
            leg == n - 2,
            leg == 0,  # previous setpoint is the take-off: straight at B
            1.0 - math.exp(-dt / settings.roll_tc_s),  # the first-order lag over a step
            math.radians(settings.roll_rate_dps) * dt,
            math.radians(settings.roll_slew_dps) * dt if settings.roll_slew_dps > 0 else math.inf,
            p_gain,
            roll_lim,
            eff_g,
            skip_settled,
        )
        state = (x, y, psi, phi, roll_sp)
        steps, (x, y, psi, phi, roll_sp), _ = buf.fly(fly_leg, steps, state, params)
        # reached, or missed (or max_steps): the next leg from here
        reached.append(buf.n - 1)
    return buf.finished(reached, np.degrees(buf.banks[: buf.n]))
