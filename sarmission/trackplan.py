"""Missions planned so that the autopilot's track stays on them.

The mission stage's use of :mod:`sarmission.tracking` (ArduPlane) and
:mod:`sarmission.tracking_px4` (PX4): predict how the autopilot flies a
mission (:func:`predict_mission`), and pick the arc radius
(``turn_radius_factor``), the heading step per arc waypoint and the guidance
parameters (NAVL1_PERIOD, WP_RADIUS, ROLL_LIMIT_DEG; on PX4 NPFG_PERIOD,
NPFG_SW_DST_MLT, FW_R_LIM; the roll limit up to what the airframe allows) so
that the predicted track keeps within ``track_tolerance_m`` of the planned
polyline and ``zone_buffer_m`` clear of every keep-out
(:func:`choose_tracking`).

It is on by default (``mission.tracking``), with a
tolerance of max(25 m, 0.1 r_s) (:func:`default_track_tolerance_m`) and a
buffer of 30 m. The cheapest answer comes first: the missions as the scenario
sets them, flown with the autopilot's default guidance, are predicted once, and
when that track already keeps both bounds (the paper-scale aircraft, whose
turns are small beside their lanes) nothing is searched and the parameter
file sets no guidance. Next the guidance candidates on those same missions
(no path rebuilt). Only then the search: candidates in order of growing arc
radius (the shortest flight first), then heading step and guidance setting,
keeping the first that meets both bounds (when it needs several sorties,
the other heading steps of its radius are tried too and the one with the
fewest sorties kept: a split costs whole transits out and home). The radii
are a coarse ladder (TURN_RADIUS_FACTORS); once one of them keeps both bounds
in one sortie, the radii between it and the ladder's one below it are
bisected on a grid of REFINE_FACTOR_STEP for the smallest that keeps them
too, with REFINE_SPARE_M to spare for the model's error at radii the
aircraft barely holds (uav_sitl: 1.3 r_min is 36 m off at the take-off's
reversal of bank, 1.5 is within, 1.4 is 19 m off and flies 6 % less: each
search turn is a bulb there). The
candidates fly the legs at transit speed (take-off to the search, the search
to the landing, a split mission's sorties out and home) at the radius the
predicted aircraft holds at that speed and the roll limit
(:func:`transit_turn_radius_m`) where that is wider than their arcs: a faster
transit needs a wider turn at the same bank, and widening every search turn
for it costs far more flight. A candidate tracked within the tolerance but
closer to a zone than the buffer is built once more with room beside the
zones for what it lacks (and the candidates after it with that room). A path
planner may hand on the plans it ranked next (``PathPlan.runners_up``: sweep's
other finals within 3 % of its pick's flown J): where a candidate came within
twice the tolerance but missed the bounds, they are predicted at its arcs
before anything wider is built, and one that keeps both bounds is flown (their
lanes differ, so one may keep them where the pick does not; on gen10 of
bench_flown the pick went on to 1.3 r_min, flown J 4.12, its runner-up keeps
them at r_min, 3.84). They do not count in the fallback below. When none
does, the one with the smallest predicted cross-track that clears the zones
by the buffer, and when
none clears them, PlanningError naming ``mission.zone_buffer_m`` (the
pipeline leaves that method out of a comparison). Where the plan itself
passes a zone too close, the path is rebuilt with room beside the zones
(``build(site, room_m)``: turns planned around grown keep-outs, lane ends
pulled back for them), on the scenario's own arcs first and with the
autopilot's default guidance first, so that a plan that then keeps both
bounds sets no guidance either; the own arcs are not rebuilt when every
guidance tried on them went beyond twice the tolerance (arcs the aircraft
cannot follow wherever the zones are: the room goes to the candidates
after them). Building the missions
for a radius is the caller's (the pipeline's): :func:`choose_tracking` takes
a function from a scenario to its missions, so this module never calls the
path stage itself.

What the search costs is the rebuilds (a path planned again per candidate);
it spends nothing on what cannot change its answer, and answers exactly what
predicting every candidate to the end would:

- the scenario's own arcs, when they are also one of the search's (a
  ``heading_step_deg`` of 15 or 20), are not built and predicted a second time;
- once a candidate that needs several sorties keeps both bounds, only the
  other heading steps of its radius are built, nothing wider (a wider radius
  could not be chosen over it);
- once a candidate clears the zones (the best so far), a later one can only
  be chosen with a smaller cross-track or one within the tolerance. Its
  missions are flown starting with the one that went furthest off (or was
  cut off) in the prediction before, each prediction watched as it goes (the
  model is causal: what it has flown is the start of the whole track) and
  stopped at the waypoint where its cross-track is at least the best's and
  beyond the tolerance (at the first guidance setting, beyond twice the
  tolerance, which goes on to the next radius either way); the candidate's
  other missions are then not flown at all. The watch measures a point
  against the whole plan only when the legs it flew leave it far enough off
  to matter, so watching costs little beside the flight;
- of a mission only its largest cross-track is measured
  (:func:`sarmission.trackcheck.crosstrack_max_m`: the points in order of
  falling bound, until none left can beat the largest found), and every
  point's with the full check (percentiles, zone intrusion) of the worst
  mission of a candidate only, the one whose figures the choice reports;
- a split mission's sorties fly to and from the airport through the
  candidate's own path airspace (sarmission.path.SortieLeg), whose transits
  the rebuilds on the same arcs share.

No cheaper bound decides a candidate before it is built: the cross-track is
measured to the nearest point anywhere on the mission's polyline, which only
the whole build gives, so a candidate is skipped only once its own missions
show that it cannot be chosen.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import TypeVar

import numpy as np
import shapely
from shapely.geometry import LineString

from sarmission.errors import PlanningError
from sarmission.mission import commanded_speed_mps, has_position
from sarmission.parameters import PX4_ROLL_RANGE_DEG, bank_deg
from sarmission.scenario import outer_buffer
from sarmission.trackcheck import (
    TrackCheck,
    check_track,
    crosstrack_m,
    planned_xy,
    segment_m,
    track_crosstrack_max_m,
)
from sarmission.tracking import G_MPS2, L1Settings, PredictedTrack, StopCheck, predict_track
from sarmission.tracking_px4 import PX4_NPFG_PERIOD_S, PX4_NPFG_SW_DST_MLT, NPFGSettings
from sarmission.tracking_px4 import predict_track as predict_track_px4
from sarmission.types import Aircraft, Firmware, LocalScenario, Mission

T = TypeVar("T")

# ArduPlane's defaults (AP_L1_Control.cpp, Parameters.cpp): what a vehicle
# flies when the parameter file does not set them.
ARDUPLANE_NAVL1_PERIOD_S = 17.0
ARDUPLANE_WP_RADIUS_M = 90.0

TURN_RADIUS_FACTORS = (1.0, 1.15, 1.3, 1.5, 1.75, 2.0)
# Once a factor of the ladder keeps both bounds in one sortie, the factors
# between it and the one below it that did not are bisected on this grid: the
# ladder's steps are 3-5 of it (uav_sitl: 1.5 kept, 1.3 not; 1.35 keeps both).
REFINE_FACTOR_STEP = 0.05
# A refined radius must keep its predicted track this much inside the
# tolerance (at most a fifth of it): the radii it finds are the ones the
# aircraft barely holds, where SITL flew 2-3 m beyond the model (uav_sitl at
# 1.35 r_min: predicted 23.2 m, flown 26.1 m against the 25 m tolerance).
REFINE_SPARE_M = 5.0
HEADING_STEPS_DEG = (15.0, 20.0)
# (NAVL1_PERIOD, WP_RADIUS), best first on SITL's plane: a short L1 distance
# holds the arcs, and a waypoint accepted a little early rounds each corner.
GUIDANCE_CANDIDATES = ((8.0, 30.0), (10.0, 30.0), (8.0, 10.0), (12.0, 30.0))
# PX4: (NPFG_PERIOD, NPFG_SW_DST_MLT), best first by the model alone
# (tracking_px4: not flown): a long period with an early switch flies coarse
# arcs as a curve, a short one holds fine arcs. NAV_ACC_RAD is not among them:
# a fixed-wing PX4 accepts its waypoints at the switch distance.
PX4_GUIDANCE_CANDIDATES = ((15.0, 0.5), (10.0, 0.5), (8.0, 0.32), (6.0, 0.32))
# The zone buffer when the scenario sets none: the model's error in the turns
# measured in SITL is under 10 m (docs/sitl.md); three times that.
DEFAULT_ZONE_BUFFER_M = 30.0
# Room beyond the predicted shortfall when a path is planned around grown keep-outs.
ROOM_SPARE_M = 20.0
# The clearance a rebuild with room must gain for the search to go on adding room.
ROOM_GAIN_M = 1.0
# The transit legs' radius over the one the predicted aircraft holds at the
# roll limit (transit_turn_radius_m): a turn flown at the limit lags its arc.
TRANSIT_RADIUS_MARGIN = 1.1


@dataclass(frozen=True)
class TrackingPlan:
    """The guidance a mission was planned for, and the track predicted with it."""

    l1: L1Settings | NPFGSettings  # the guidance: ArduPlane's L1 or PX4's NPFG
    turn_radius_factor: float
    heading_step_deg: float
    predicted: TrackCheck  # the predicted track against the planned polyline
    clearance_m: float  # least distance of the predicted track from a zone, minus its margin
    tuned: bool  # guidance chosen by choose_tracking (False: ArduPlane's defaults)
    tolerance_m: float | None = None  # the bound it was planned to (None: tracking off)
    buffer_m: float = 0.0  # the zone buffer it was planned to
    zone_room_m: float = (
        0.0  # the room beside the zones the path was built with (build_path, with_zone_room)
    )

    @property
    def zone_shortfall_m(self) -> float:
        """How much closer to a zone than margin + buffer the predicted track comes (0: none)."""
        if self.tolerance_m is None or not math.isfinite(self.clearance_m):
            return 0.0
        return max(0.0, self.buffer_m - self.clearance_m)

    @property
    def within_bounds(self) -> bool:
        """The predicted track keeps the tolerance and the zone buffer."""
        return (
            self.tolerance_m is not None
            and self.predicted_xtrack_m <= self.tolerance_m
            and self.clearance_m >= self.buffer_m
        )

    @property
    def flies_as_written(self) -> bool:
        """The missions are predicted to be flown as written: within both
        bounds, or tracking off (no tolerance: nothing predicted against)."""
        return self.tolerance_m is None or self.within_bounds

    @property
    def predicted_xtrack_m(self) -> float:
        """The predicted cross-track bound: the largest distance from the plan."""
        return self.predicted.crosstrack_max_m


def airframe_roll_limit_deg(aircraft: Aircraft) -> float:
    """The steepest bank the autopilot may command: ``max_roll_deg``, or the
    bank of a turn of r_min at the fastest planned speed, rounded up to the
    0.1 degree the parameter file writes (so r_min turns stay flyable)."""
    if aircraft.max_roll_deg is not None:
        return aircraft.max_roll_deg
    fastest = max(aircraft.search_speed_mps, aircraft.transit_speed_mps)
    return math.ceil(bank_deg(fastest, aircraft.min_turn_radius_m) * 10.0 - 1e-9) / 10.0


def guidance_roll_limit_deg(site: LocalScenario) -> float:
    """The roll limit the guidance is planned with: the airframe's
    (:func:`airframe_roll_limit_deg`); on PX4 no lower than FW_R_LIM's
    documented 35 degrees unless the scenario sets ``max_roll_deg``."""
    aircraft = site.scenario.aircraft
    roll = airframe_roll_limit_deg(aircraft)
    if site.scenario.mission.firmware is Firmware.PX4 and aircraft.max_roll_deg is None:
        return max(roll, PX4_ROLL_RANGE_DEG[0])
    return roll


def default_track_tolerance_m(aircraft: Aircraft) -> float:
    """The cross-track tolerance when the scenario sets none: 25 m (what a
    UAV flew in SITL, docs/sitl.md), or a tenth of the sensor radius for an
    aircraft whose swath makes 25 m immaterial."""
    return max(25.0, 0.1 * aircraft.sensor_radius_m)


def track_tolerance_m(site: LocalScenario) -> float | None:
    """The tolerance the missions are planned to; None when tracking-aware
    planning is off (``mission.tracking = false``)."""
    settings = site.scenario.mission
    if not settings.tracking:
        return None
    if settings.track_tolerance_m is not None:
        return settings.track_tolerance_m
    return default_track_tolerance_m(site.scenario.aircraft)


def zone_buffer_m(site: LocalScenario) -> float:
    """The zone buffer the missions are planned to: ``mission.zone_buffer_m``,
    else DEFAULT_ZONE_BUFFER_M."""
    buffer = site.scenario.mission.zone_buffer_m
    return DEFAULT_ZONE_BUFFER_M if buffer is None else buffer


def mission_legs(site: LocalScenario, mission: Mission) -> tuple[np.ndarray, np.ndarray]:
    """The positioned items in local metres and, per leg, the speed flown on it
    (the last DO_CHANGE_SPEED before the leg's end, else the cruise speed)."""
    speed = mission.cruise_speed_mps
    speeds = []
    for item in mission.items:
        if (commanded := commanded_speed_mps(item)) is not None:
            speed = commanded
        elif has_position(item):
            speeds.append(speed)
    return planned_xy(site, mission), np.asarray(speeds[1:], float)


def zone_clearance_m(site: LocalScenario, track_xy: np.ndarray) -> float:
    """Least distance of the track from any zone minus that zone's margin
    (negative when it enters a keep-out); inf without zones."""
    if not site.zones or len(track_xy) < 2:
        return math.inf
    line = LineString(track_xy)
    shapes = [z.shape for z in site.zones]
    margins = np.array([z.source.margin_m for z in site.zones])
    return float((shapely.distance(line, shapes) - margins).min())


def predict_mission(
    site: LocalScenario, mission: Mission, l1: L1Settings
) -> tuple[PredictedTrack, TrackCheck, float]:
    """The predicted track of ``mission`` with guidance ``l1``, checked against
    the planned polyline, and its zone clearance (:func:`zone_clearance_m`)."""
    xy, speeds = mission_legs(site, mission)
    track = _flight(mission, xy, speeds, l1)
    check = check_track(site, xy, track.xy, track.settled)
    return track, check, zone_clearance_m(site, track.xy)


def _flight(
    mission: Mission,
    xy: np.ndarray,
    speeds: np.ndarray,
    l1: L1Settings | NPFGSettings,
    stop: StopCheck | None = None,
) -> PredictedTrack:
    """The predicted track of ``mission`` (its positioned items ``xy`` and leg
    speeds, :func:`mission_legs`) with guidance ``l1``; ``stop`` as in
    :func:`sarmission.tracking.predict_track`."""
    if isinstance(l1, NPFGSettings):
        return predict_track_px4(xy, np.maximum(speeds, 1.0), l1, stop=stop)
    step_m = max(1.0, l1.l1_m(float(speeds.min(initial=mission.cruise_speed_mps))) / 20.0)
    return predict_track(xy, np.maximum(speeds, 1.0), l1, step_m=step_m, stop=stop)


# New track points a cut-off watch waits for before it looks at them.
_WATCH_POINTS = 512


@dataclass(frozen=True)
class _Cut:
    """A cross-track that changes nothing once a candidate clears the zones:
    at least the best so far's (``best_m``) and beyond ``over_m`` (the
    tolerance; at the first guidance setting twice that)."""

    best_m: float
    over_m: float

    def __call__(self, xtrack_m: float) -> bool:
        return xtrack_m >= self.best_m and xtrack_m > self.over_m

    def could_be(self, upper_m: np.ndarray) -> np.ndarray:
        """Where a point no further from the plan than ``upper_m`` might be cut,
        with a metre to spare for the rounding of the two measures."""
        return (upper_m + 1.0 >= self.best_m) & (upper_m + 1.0 > self.over_m)


class _CrosstrackWatch:
    """A :data:`sarmission.tracking.StopCheck` that ends a prediction once a
    point of it is as far from the plan (the whole planned polyline, as
    :func:`check_track` measures) as ``cut`` accepts, or once ``so_far_m``
    (the missions flown before) is: the prediction is causal, so the whole
    track's cross-track is at least that far too.

    Each point is first measured against the legs flown since the last look
    (the nearest point of the plan is no further than those): only the few
    that are then still far enough to matter are measured against the whole
    plan, so watching costs little beside the flight."""

    def __init__(self, planned: np.ndarray, cut: _Cut, so_far_m: float) -> None:
        self.planned = planned
        self.cut = cut
        self.done = 0  # track points looked at
        self.leg = 0  # the first leg not yet looked at
        self.stopped = cut(so_far_m)

    def __call__(self, leg: int, xs: np.ndarray, ys: np.ndarray, settled: np.ndarray) -> bool:
        n = len(xs)
        if self.stopped or n - self.done < _WATCH_POINTS:
            return self.stopped
        # settled points count as on the plan, as check_track counts them
        on_plan = settled[self.done : n]
        pts = np.column_stack([xs[self.done : n], ys[self.done : n]])[~on_plan]
        self.done = n
        lo, hi = max(self.leg - 1, 0), min(leg, len(self.planned) - 2)
        self.leg = leg
        if len(pts):
            a, b = self.planned[lo : hi + 1], self.planned[lo + 1 : hi + 2]
            upper = segment_m(pts[:, :1], pts[:, 1:], a, b).min(axis=1)
            far = pts[self.cut.could_be(upper)]
            if len(far):
                self.stopped = self.cut(float(crosstrack_m(self.planned, far).max()))
        return self.stopped


def _predicted(
    site: LocalScenario,
    missions: Sequence[Mission],
    l1: L1Settings | NPFGSettings,
    cut: _Cut | None = None,
    first: int = 0,
) -> tuple[tuple[TrackCheck, float] | None, int]:
    """The worst mission's check (the largest cross-track, the first of equals)
    and the least zone clearance of ``missions`` flown with ``l1`` (the same
    figures as :func:`predict_mission` of each), and the worst mission's index.

    None as soon as the largest cross-track is known to be one that ``cut``
    accepts, with the index of the mission that showed it: the missions are
    flown from ``first`` on (the one likely to go furthest: the worst of the
    candidate before), each prediction stopped once it has gone that far."""
    n = len(missions)
    order = [first] + [i for i in range(n) if i != first] if 0 <= first < n else list(range(n))
    worst_m = 0.0
    flown: list[tuple[np.ndarray, PredictedTrack, float] | None] = [None] * n
    for i in order:
        xy, speeds = mission_legs(site, missions[i])
        watch = None if cut is None else _CrosstrackWatch(xy, cut, worst_m)
        track = _flight(missions[i], xy, speeds, l1, watch)
        if watch is not None and watch.stopped:
            return None, i
        # a mission's largest cross-track is all the choice needs of it; every
        # point's is measured for the worst mission's check alone (below)
        xt_max = track_crosstrack_max_m(xy, track.xy, track.settled, track.legs())
        worst_m = max(worst_m, xt_max)
        if cut is not None and cut(worst_m):
            return None, i
        flown[i] = (xy, track, xt_max)
    xtracks = [f[2] for f in flown]
    w = xtracks.index(max(xtracks))
    xy, track, _ = flown[w]
    check = check_track(site, xy, track.xy, track.settled)
    return (check, min(zone_clearance_m(site, f[1].xy) for f in flown)), w


def _plan_clearance_m(site: LocalScenario, missions: Sequence[Mission]) -> float:
    """Least distance of the planned polylines from a zone, minus its margin."""
    return min(zone_clearance_m(site, planned_xy(site, m)) for m in missions)


def scenario_tracking(
    site: LocalScenario,
    missions: Sequence[Mission],
    tolerance_m: float | None = None,
    buffer_m: float = 0.0,
) -> TrackingPlan:
    """The prediction for missions flown with the scenario's own arc settings
    and ArduPlane's default guidance, the roll limit at the airframe's."""
    aircraft = site.scenario.aircraft
    settings = site.scenario.mission
    fly_r = aircraft.min_turn_radius_m * settings.turn_radius_factor
    fastest = max(aircraft.search_speed_mps, aircraft.transit_speed_mps)
    roll = max(guidance_roll_limit_deg(site), math.ceil(bank_deg(fastest, fly_r)))
    if settings.firmware is Firmware.PX4:
        l1 = _guidance(settings.firmware, PX4_NPFG_PERIOD_S, PX4_NPFG_SW_DST_MLT, roll)
    else:
        l1 = _guidance(settings.firmware, ARDUPLANE_NAVL1_PERIOD_S, ARDUPLANE_WP_RADIUS_M, roll)
    (check, clearance), _ = _predicted(site, missions, l1)
    return TrackingPlan(
        l1,
        settings.turn_radius_factor,
        settings.heading_step_deg,
        check,
        clearance,
        tuned=False,
        tolerance_m=tolerance_m,
        buffer_m=buffer_m,
    )


def _guidance(firmware: Firmware, period_s: float, accept: float, roll_deg: float):
    """ArduPlane's L1 (NAVL1_PERIOD, WP_RADIUS) or PX4's NPFG (NPFG_PERIOD,
    NPFG_SW_DST_MLT) settings, at the roll limit ``roll_deg``."""
    if firmware is Firmware.PX4:
        return NPFGSettings(period_s, switch_distance_multiplier=accept, roll_limit_deg=roll_deg)
    return L1Settings(period_s, wp_radius_m=accept, roll_limit_deg=roll_deg)


def transit_turn_radius_m(site: LocalScenario, roll_deg: float) -> float:
    """The radius the predicted aircraft can hold at transit speed with the
    roll limit ``roll_deg``: v^2 / (turn_efficiency g tan(roll)), with
    TRANSIT_RADIUS_MARGIN for the lag of the bank behind its demand. A
    faster leg needs a wider turn at the same bank: where the search speed
    holds r_min and the transit speed does not, the search's candidates fly
    their take-off, landing and sorties' legs at this radius instead of
    widening every search turn to it."""
    speed = site.scenario.aircraft.transit_speed_mps
    if site.scenario.mission.firmware is Firmware.PX4:
        efficiency = NPFGSettings().turn_efficiency
    else:
        efficiency = L1Settings().turn_efficiency
    rate = efficiency * G_MPS2 * math.tan(math.radians(roll_deg))
    return TRANSIT_RADIUS_MARGIN * speed**2 / rate


def with_arcs(
    site: LocalScenario, factor: float, step_deg: float, transit_radius_m: float | None = None
) -> LocalScenario:
    """``site`` with its arcs planned at ``factor`` x r_min, ``step_deg`` per
    waypoint, and the legs at transit speed at ``transit_radius_m`` (None:
    as the scenario sets them)."""
    mission = dataclasses.replace(
        site.scenario.mission, turn_radius_factor=factor, heading_step_deg=step_deg
    )
    if transit_radius_m is not None:
        mission = dataclasses.replace(mission, transit_turn_radius_m=transit_radius_m)
    scenario = dataclasses.replace(site.scenario, mission=mission)
    return dataclasses.replace(site, scenario=scenario)


def with_zone_room(site: LocalScenario, room_m: float) -> LocalScenario:
    """``site`` with every keep-out grown by ``room_m``: what a path planner
    places its lanes around when the turns beside a zone need room for the
    tracking bound (the fences and the checks keep the zones as they are; a
    cell route keeps its cells and gets the room in the path stage,
    ``build_path(zone_room_m=...)``)."""
    if room_m <= 0.0:
        return site
    zones = tuple(
        dataclasses.replace(z, keep_out=outer_buffer(z.keep_out, room_m)) for z in site.zones
    )
    return dataclasses.replace(site, zones=zones)


Build = Callable[[LocalScenario, float], tuple[T, Sequence[Mission]]]
RunnersUp = Callable[[LocalScenario, float, T], Iterable[tuple[T, Sequence[Mission]]]]


def choose_tracking(
    site: LocalScenario, build: Build, runners_up: RunnersUp | None = None
) -> tuple[TrackingPlan, LocalScenario, T, list[Mission]]:
    """Arc settings and guidance parameters whose predicted track keeps within
    the tolerance (:func:`track_tolerance_m`) of the plan and
    ``mission.zone_buffer_m`` clear of the zones (see the module docstring).
    ``build(scenario, room_m)`` turns a scenario into its path and missions,
    the path planned around keep-outs grown by ``room_m``;
    ``runners_up(scenario, room_m, built)`` the next best plans of the planner
    for a built candidate, each with its missions, tried at the candidate's
    arcs when it misses the bounds there. Returns the choice,
    the scenario with the chosen arc settings, and its missions.
    PlanningError when no candidate keeps clear of the zones."""
    tolerance = track_tolerance_m(site)
    buffer = zone_buffer_m(site)
    path, missions = build(site, 0.0)
    missions = list(missions)
    if tolerance is None:
        return scenario_tracking(site, missions), site, path, missions
    own = scenario_tracking(site, missions, tolerance, buffer)
    if own.within_bounds:
        return own, site, path, missions
    roll = guidance_roll_limit_deg(site)
    settings = site.scenario.mission
    best = None  # (xtrack, plan, site, path, missions) with the zones cleared
    closest = own.clearance_m  # the most clearance found, for the error when none clears
    if closest >= buffer:
        best = (own.predicted_xtrack_m, own, site, path, missions)
    room = 0.0
    own_arcs = (settings.turn_radius_factor, settings.heading_step_deg)
    worst_first = 0  # the mission that went furthest off (or was cut) in the last prediction
    own_off_m = own.predicted_xtrack_m  # the least cross-track of any guidance on the own missions

    # the search's candidates fly the legs at transit speed at a radius that
    # speed holds (the scenario's own arcs keep what it sets); the path stage
    # flies a leg the zones leave no room for at it at the arcs' radius
    transit_m = transit_turn_radius_m(site, roll)

    def built(factor: float, step: float, room_m: float, transit: float | None = None):
        tuned = with_arcs(site, factor, step, transit)
        try:
            built_path, items = build(tuned, room_m)
        except PlanningError:
            return None  # wider turns or keep-outs that no longer fit the area or the item limit
        return tuned, built_path, list(items)

    def candidates():
        # (factor, step, built or None, the room it was built with, and for a
        # rebuild with room the room and clearance it had before)
        nonlocal room
        yield (
            settings.turn_radius_factor,
            settings.heading_step_deg,
            (site, path, missions),
            0.0,
            None,
        )
        if best is None:
            # the plan itself passes too close: room beside the zones for the
            # track's excursion, on the scenario's own arcs first, unless every
            # guidance tried on them went beyond twice the tolerance (arcs the
            # aircraft cannot follow, wherever the zones are: the room is for
            # the candidates after them)
            room = buffer - closest + ROOM_SPARE_M
            if own_off_m <= 2.0 * tolerance:
                roomy = built(settings.turn_radius_factor, settings.heading_step_deg, room)
                yield settings.turn_radius_factor, settings.heading_step_deg, roomy, room, None
                if (
                    best is None
                    and settings.zone_buffer_m is None
                    and (roomy is None or _plan_clearance_m(site, roomy[2]) < buffer)
                ):
                    return  # the plan itself passes too close: no guidance keeps the buffer
        for factor in TURN_RADIUS_FACTORS:
            if factor < settings.turn_radius_factor:
                continue
            if split_pass is not None and factor != split_pass[1].turn_radius_factor:
                return  # a split pass at a smaller radius is kept: nothing wider is built
            for step in HEADING_STEPS_DEG:
                if (factor, step) == own_arcs:
                    # the scenario's own arcs at this room were tried above:
                    # the same missions, the same predictions, nothing new
                    continue
                at = room
                yield factor, step, built(factor, step, at, transit_m), at, None
                while retries:
                    yield retries.pop()

    # candidates within the tolerance that pass a zone too close, rebuilt with
    # room beside the zones for what they lack (once each); given up once a
    # rebuild gains no clearance (a cell route's lanes keep their cells)
    retries: list = []
    room_helps = True

    # A candidate within both bounds that needs several sorties is kept while
    # the other heading steps of its radius are tried: one with fewer sorties
    # (coarser arcs, fewer items) saves whole transits out and home.
    split_pass = None  # (sorties, plan, site, path, missions)

    # a refined radius is kept with the model's error to spare (REFINE_SPARE_M)
    refine_bound = tolerance - min(REFINE_SPARE_M, 0.2 * tolerance)

    def refined_pass(factor: float, step: float, candidate) -> TrackingPlan | None:
        """The first guidance setting that keeps ``candidate`` (one sortie)
        within the refinement's bound and the zone buffer, as the search
        tries them; None when none does."""
        nonlocal worst_first
        tuned, _, items = candidate
        if len(items) != 1:
            return None
        px4 = settings.firmware is Firmware.PX4
        for k, (period, accept) in enumerate(
            PX4_GUIDANCE_CANDIDATES if px4 else GUIDANCE_CANDIDATES
        ):
            l1 = _guidance(settings.firmware, period, accept, roll)
            over = 2.0 * tolerance if k == 0 else refine_bound
            got, worst_first = _predicted(site, items, l1, _Cut(over, over), worst_first)
            if got is None:
                if k == 0:
                    break  # beyond twice the tolerance with the best guess
                continue
            # a prediction that went beyond ``over`` was cut off (None above)
            check, clearance = got
            if check.crosstrack_max_m <= refine_bound and clearance >= buffer:
                return TrackingPlan(
                    l1, factor, step, check, clearance, True, tolerance, buffer, room
                )
        return None

    def refined(below: float | None, factor: float, found: tuple):
        """``found`` (a plan within both bounds in one sortie at ``factor``),
        or one at a smaller factor: the factors between ``below`` (the
        ladder's one below, which did not keep them) and ``factor`` bisected
        on REFINE_FACTOR_STEP, each with the heading steps in order."""
        if below is None:
            return found
        lo, hi = round(below / REFINE_FACTOR_STEP), round(factor / REFINE_FACTOR_STEP)
        while hi - lo > 1:
            mid = (lo + hi) // 2
            at = round(mid * REFINE_FACTOR_STEP, 6)
            for step in HEADING_STEPS_DEG:
                candidate = built(at, step, room, transit_m)
                plan = None if candidate is None else refined_pass(at, step, candidate)
                if plan is not None:
                    found, hi = (plan, *candidate), mid
                    break
            else:
                lo = mid
        return found

    def with_runners_up(candidate, room_m: float, wanted: Callable[[], bool]):
        """A built candidate's path and missions, then, if ``wanted()`` once
        that one is tried, those of the plans the planner ranked next for the
        same arcs and room (``runners_up``; their missions are built only
        then): a path planner's pick and the plans it ranked next differ in
        their lanes, so one of them may keep the bounds at arcs where the
        pick does not, before a wider radius is built at all."""
        tuned, built_path, items = candidate
        yield built_path, items
        if runners_up is not None and wanted():
            yield from runners_up(tuned, room_m, built_path)

    below = None  # the ladder's factor below the one being tried
    trying = settings.turn_radius_factor
    for factor, step, candidate, at_room, before in candidates():
        if factor != trying:
            below, trying = trying, factor
        if candidate is None:
            continue
        if split_pass is not None and factor != split_pass[1].turn_radius_factor:
            break
        tuned = candidate[0]
        passed = False
        near_clearance = None  # the most clearance of a guidance within the tolerance
        most_clearance = -math.inf  # of any guidance
        near = False  # the plan built at these arcs came within twice the tolerance
        # the plan built at these arcs, then the planner's runners-up for them:
        # only when it came near (lanes flown at the same arcs that go far off
        # with the best guess go far off whichever the planner ranked first),
        # and only to keep both bounds (the smallest cross-track that clears
        # the zones, when nothing keeps them, is the built plans')
        # ``near`` read when the built plan has been tried (late binding on
        # purpose: the generator is used up within this iteration)
        plans = with_runners_up(candidate, at_room, lambda: near)  # noqa: B023
        for n, (built_path, items) in enumerate(plans):
            primary = n == 0
            if room > 0.0 and built_path is not path and (factor, step) == own_arcs:
                # the plan rebuilt with room beside the zones on the scenario's own
                # arcs: the autopilot's default guidance first, as for the plan
                # itself, so the parameter file sets none when it is not needed
                plain = scenario_tracking(site, items, tolerance, buffer)
                closest = max(closest, plain.clearance_m)
                if plain.within_bounds:
                    return dataclasses.replace(plain, zone_room_m=room), tuned, built_path, items
            px4 = settings.firmware is Firmware.PX4
            for k, (period, accept) in enumerate(
                PX4_GUIDANCE_CANDIDATES if px4 else GUIDANCE_CANDIDATES
            ):
                l1 = _guidance(settings.firmware, period, accept, roll)
                # Once a candidate clears the zones, a track at least as far off as
                # it and beyond the tolerance changes nothing: neither kept nor
                # returned (and at the first guess, beyond twice the tolerance, it
                # breaks to the next radius either way). Its prediction stops there.
                cut = None if best is None else _Cut(best[0], (2 if k == 0 else 1) * tolerance)
                # the clearance is measured from the zones themselves (site), not the grown ones
                got, worst_first = _predicted(site, items, l1, cut, worst_first)
                if got is None:
                    if k == 0:
                        break
                    continue
                check, clearance = got
                xtrack = check.crosstrack_max_m
                plan = TrackingPlan(
                    l1, factor, step, check, clearance, True, tolerance, buffer, at_room
                )
                keeps = clearance >= buffer and xtrack <= tolerance
                if keeps and len(items) == 1:
                    return refined(below, factor, (plan, tuned, built_path, items))
                if primary:
                    # what the built plan shows is kept for the fallback, the
                    # split pass and the rebuilds with room; a runner-up is
                    # flown only to keep both bounds in one sortie (above)
                    near = near or xtrack <= 2.0 * tolerance
                    closest = max(closest, clearance)
                    most_clearance = max(most_clearance, clearance)
                    if built_path is path:
                        own_off_m = min(own_off_m, xtrack)
                    if clearance >= buffer and (best is None or xtrack < best[0]):
                        best = (xtrack, plan, tuned, built_path, items)
                    if keeps:
                        if split_pass is None or len(items) < split_pass[0]:
                            split_pass = (len(items), plan, tuned, built_path, items)
                        passed = True
                        break  # within bounds: no other guidance for these arcs
                    if clearance < buffer and xtrack <= tolerance:
                        near_clearance = max(clearance, near_clearance or -math.inf)
                if k == 0 and xtrack > 2.0 * tolerance:
                    break  # far off with the best guess: a wider radius, not other gains
            if passed:
                break
        if before is not None and not passed and most_clearance < before[1] + ROOM_GAIN_M:
            # the room bought no clearance: no more rebuilds, and the next
            # candidates at the room they had
            room_helps, room = False, before[0]
        elif (
            room_helps
            and before is None
            and not passed
            and near_clearance is not None
            and (factor, step) != own_arcs  # the own arcs get their room above
        ):
            # on the track, but too close to a zone: these arcs again with room
            # beside the zones for what the track lacks (and the next
            # candidates with it too)
            was = room
            room = max(room, at_room + buffer - near_clearance + ROOM_SPARE_M)
            transit = tuned.scenario.mission.transit_turn_radius_m
            retry = built(factor, step, room, transit)
            retries.append((factor, step, retry, room, (was, near_clearance)))
    if split_pass is not None:
        _, plan, tuned, built_path, items = split_pass
        return plan, tuned, built_path, items
    if best is None:
        given = "" if settings.zone_buffer_m is not None else " (the default)"
        raise PlanningError(
            f"mission.zone_buffer_m: no arc radius and guidance setting keeps the predicted "
            f"track clear of the zones by {buffer:g} m{given} beyond their margins "
            f"(closest {closest:.1f} m)",
            "raise the zones' margin_m, lower mission.zone_buffer_m, "
            "or set mission.tracking = false",
        )
    _, plan, tuned, built_path, items = best
    return plan, tuned, built_path, items
