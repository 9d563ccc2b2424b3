"""The autopilot parameters a planned flight needs, derived from the scenario and
its missions: without them the autopilot ignores or breaks the plan.

ArduPlane (4.5 and later names; the older names in ``ARDUPILOT_LEGACY_NAMES``;
rules from ArduPlane 4.7-dev's source):

- ``AIRSPEED_MIN`` <= and ``AIRSPEED_MAX`` >= every DO_CHANGE_SPEED airspeed:
  ArduPlane applies a speed change only within them and silently drops it
  otherwise (commands_logic.cpp, ``do_change_speed``). Both are integers
  (AP_Int16, m/s), documented range 5..100 m/s.
- ``AIRSPEED_CRUISE`` (m/s; ``TRIM_ARSPD_CM`` in cm/s before 4.5): the transit
  speed, flown from take-off to the first speed change. Written, not required.
- ``ROLL_LIMIT_DEG`` (``LIM_ROLL_CD`` in centidegrees before 4.5) no lower
  than the bank a turn of the flown radius r needs at the fastest planned
  speed v: tan(bank) = v^2 / (g r).
- ``FENCE_ENABLE`` = 1 (AC_Fence.cpp default 0: uploaded zones do nothing),
  ``FENCE_TYPE`` with bit 4 (inclusion/exclusion circles and polygons) and
  neither the max-altitude (1) nor the home-circle (2) fence, whose defaults
  (100 m, 300 m) this flight would breach; ``FENCE_ACTION`` not 0 (report
  only): 1 = RTL.
- ``RTL_AUTOLAND`` not 0 when the mission holds DO_LAND_START: ArduPlane will
  not arm otherwise (AP_Arming_Plane.cpp, "DO_LAND_START set and RTL_AUTOLAND
  disabled"). 3 passes that check and leaves RTL as it is: the landing
  sequence here starts at the approach fix, so jumping to it from far away
  would fly the whole way home as a glide.

PX4 (parameter metadata of the fixed-wing modules): ``FW_AIRSPD_MIN`` /
``FW_AIRSPD_MAX`` (documented 0.5..40 m/s) containing the speeds,
``FW_AIRSPD_TRIM`` the transit speed, ``FW_R_LIM`` (35..75 degrees) no lower
than the bank, ``GF_ACTION`` >= 2 (hold, return, terminate or land: 0 and 1
do not act on a breach). PX4 enforces an uploaded geofence without an enable
parameter. A PX4 plan tuned for its track (sarmission.trackplan) also sets
``NPFG_PERIOD`` (1..100 s) and ``NPFG_SW_DST_MLT`` (0.1..1), and FW_R_LIM at
the limit the track was predicted with (sarmission.tracking_px4).

A value a firmware documents as out of range (the paper's 125 m/s transit is
beyond AIRSPEED_MAX's 100 m/s) is a warning naming the parameter and its
range, not an error: the value is still written, and a large aircraft may
fly another autopilot.

:func:`flight_parameters` returns a :class:`FlightParameters`; its
:meth:`~FlightParameters.problems` judges a vehicle's values by the same rules.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from enum import Enum

from pymavlink.dialects.v20 import common as mavlink

from sarmission.mission import commanded_speed_mps
from sarmission.types import Firmware, LocalScenario, Mission

G_MPS2 = 9.80665


class Rule(str, Enum):
    AT_LEAST = ">="  # the vehicle's value must be >= ours
    AT_MOST = "<="
    EQUAL = "=="
    NONZERO = "!=0"
    BITS = "bits"  # every bit of ``value`` set, none of ``forbidden_bits``
    WRITE = "write"  # written with the others, never a reason to refuse


@dataclass(frozen=True)
class Parameter:
    name: str
    value: float
    rule: Rule
    reason: str
    integer: bool = False
    forbidden_bits: int = 0
    documented_range: tuple[float, float] | None = None
    threshold: float | None = None  # AT_LEAST / AT_MOST against this, not ``value``

    def text(self) -> str:
        """The value as a .parm / .params file writes it."""
        if self.integer:
            return str(int(round(self.value)))
        return f"{self.value:.6g}"

    def accepts(self, vehicle_value: float) -> bool:
        v = float(vehicle_value)
        tol = 1e-4 * max(1.0, abs(self.value))  # MAVLink carries float32
        bound = self.value if self.threshold is None else self.threshold
        if self.rule is Rule.AT_LEAST:
            return v >= bound - tol
        if self.rule is Rule.AT_MOST:
            return v <= bound + tol
        if self.rule is Rule.EQUAL:
            return abs(v - self.value) <= tol
        if self.rule is Rule.NONZERO:
            return v != 0
        if self.rule is Rule.BITS:
            bits = int(round(v))
            want = int(round(self.value))
            return bits & want == want and bits & self.forbidden_bits == 0
        return True

    def need(self) -> str:
        """What the vehicle needs, in words: '>= 125', '= 1', 'bit 4 set'."""
        example = "" if self.threshold is None else f" (e.g. {self.text()})"
        bound = self.text() if self.threshold is None else f"{self.threshold:g}"
        if self.rule is Rule.AT_LEAST:
            return f">= {bound}{example}"
        if self.rule is Rule.AT_MOST:
            return f"<= {bound}{example}"
        if self.rule is Rule.NONZERO:
            return f"not 0 (e.g. {self.text()})"
        if self.rule is Rule.BITS:
            return f"{self.text()} (bits {self.text()} set, {self.forbidden_bits} clear)"
        return f"= {self.text()}"


@dataclass(frozen=True)
class FlightParameters:
    firmware: Firmware
    parameters: tuple[Parameter, ...]
    warnings: tuple[str, ...] = ()

    def get(self, name: str) -> Parameter | None:
        for p in self.parameters:
            if p.name == name:
                return p
        return None

    def values(self) -> dict[str, float]:
        return {p.name: p.value for p in self.parameters}

    def problems(self, vehicle: Mapping[str, float | None]) -> list[str]:
        """One line per parameter the vehicle holds wrongly (or lacks), with the
        value it needs; empty when the vehicle flies the plan as planned."""
        out = []
        for p in self.parameters:
            if p.rule is Rule.WRITE:
                continue
            have = vehicle.get(p.name)
            if have is None:
                out.append(f"{p.name}: not on the vehicle, needs {p.need()} ({p.reason})")
            elif not p.accepts(have):
                shown = f"{have:g}" if isinstance(have, float) else str(have)
                out.append(f"{p.name} is {shown}, needs {p.need()} ({p.reason})")
        return out


# Names before ArduPlane 4.5, with the factor from the new unit to the old one.
ARDUPILOT_LEGACY_NAMES: dict[str, tuple[str, float]] = {
    "AIRSPEED_MIN": ("ARSPD_FBW_MIN", 1.0),
    "AIRSPEED_MAX": ("ARSPD_FBW_MAX", 1.0),
    "AIRSPEED_CRUISE": ("TRIM_ARSPD_CM", 100.0),
    "ROLL_LIMIT_DEG": ("LIM_ROLL_CD", 100.0),
}

ARDUPLANE_DEFAULT_AIRSPEED_MIN = 9  # ArduPlane/config.h AIRSPEED_FBW_MIN
ARDUPILOT_AIRSPEED_RANGE_MPS = (5.0, 100.0)  # AIRSPEED_MIN / AIRSPEED_MAX @Range
ARDUPILOT_ROLL_RANGE_DEG = (0.0, 90.0)
PX4_DEFAULT_AIRSPEED_MIN = 10.0
PX4_AIRSPEED_RANGE_MPS = (0.5, 40.0)
PX4_ROLL_RANGE_DEG = (35.0, 75.0)
FENCE_TYPE_POLYGON = 4  # "Inclusion/Exclusion Circles+Polygons"
FENCE_TYPE_ALT_MAX, FENCE_TYPE_CIRCLE = 1, 2
FENCE_ACTION_RTL = 1
RTL_AUTOLAND_GO_AROUND_ONLY = 3
GF_ACTION_RETURN = 3


def bank_deg(speed_mps: float, radius_m: float) -> float:
    """Bank angle of a level turn of ``radius_m`` at ``speed_mps``."""
    return math.degrees(math.atan2(speed_mps**2, G_MPS2 * radius_m))


def planned_airspeeds_mps(missions: Iterable[Mission]) -> list[float]:
    """Every DO_CHANGE_SPEED airspeed the missions ask for (speed type 0 as
    the autopilot truncates it; a NaN or infinite type asks for none, and
    ArduPilot refuses the item on upload; a speed as
    :func:`sarmission.mission.commanded_speed_mps` reads it)."""
    return [
        speed
        for m in missions
        for i in m.items
        if (speed := commanded_speed_mps(i)) is not None
        and math.isfinite(i.param1)
        and int(i.param1) == 0
    ]


def has_land_start(missions: Iterable[Mission]) -> bool:
    return any(i.command == mavlink.MAV_CMD_DO_LAND_START for m in missions for i in m.items)


def flight_parameters(
    site: LocalScenario, missions: Sequence[Mission], tracking=None
) -> FlightParameters:
    """The parameters the missions of ``site`` need (see the module docstring).

    With ``tracking`` (a :class:`sarmission.trackplan.TrackingPlan` chosen for
    these missions) an ArduPilot file also sets the guidance the track was
    predicted with: NAVL1_PERIOD and WP_RADIUS, and ROLL_LIMIT_DEG at the
    chosen limit (still required no lower than the planned turns' bank); a
    PX4 file NPFG_PERIOD, NPFG_SW_DST_MLT and FW_R_LIM alike
    (sarmission.tracking_px4; NAV_ACC_RAD is left alone: a fixed-wing PX4
    accepts its waypoints at NPFG's switch distance)."""
    scenario = site.scenario
    fly_r = scenario.aircraft.min_turn_radius_m * scenario.mission.turn_radius_factor
    fp = mission_parameters(missions, fly_r, scenario.mission.firmware)
    if tracking is None or not tracking.tuned:
        return fp
    g = tracking.l1
    if fp.firmware is Firmware.PX4:
        why = "the track was predicted with it (sarmission.tracking_px4)"
        return _with_guidance(
            fp,
            "FW_R_LIM",
            g.roll_limit_deg,
            [
                Parameter(
                    "NPFG_PERIOD",
                    g.period_s,
                    Rule.EQUAL,
                    why,
                    documented_range=PX4_NPFG_PERIOD_RANGE_S,
                ),
                Parameter(
                    "NPFG_SW_DST_MLT",
                    g.switch_distance_multiplier,
                    Rule.EQUAL,
                    why,
                    documented_range=PX4_NPFG_SW_DST_MLT_RANGE,
                ),
            ],
        )
    why = "the track was predicted with it (sarmission.tracking)"
    return _with_guidance(
        fp,
        "ROLL_LIMIT_DEG",
        g.roll_limit_deg,
        [
            Parameter("NAVL1_PERIOD", g.period_s, Rule.EQUAL, why, documented_range=(1.0, 60.0)),
            Parameter("WP_RADIUS", g.wp_radius_m, Rule.EQUAL, why, integer=True),
        ],
    )


def _with_guidance(
    fp: FlightParameters, roll_name: str, roll_limit_deg: float, guidance: list[Parameter]
) -> FlightParameters:
    """``fp`` with the guidance parameters the track was predicted with and
    its roll limit (``roll_name``) set to the one it was predicted at; a value
    now outside its documented range (PX4's FW_R_LIM below 35 degrees, say)
    is a warning."""
    params = [
        _with_roll_limit(p, roll_limit_deg) if p.name == roll_name else p for p in fp.parameters
    ]
    params += guidance
    new = tuple(w for w in _range_warning_lines(params) if w not in fp.warnings)
    return FlightParameters(fp.firmware, tuple(params), fp.warnings + new)


def _with_roll_limit(p: Parameter, limit_deg: float) -> Parameter:
    """The roll limit parameter ``p`` set to the limit the track was predicted
    with, still required no lower than the planned turns' bank."""
    limit = round(limit_deg, 1)
    return Parameter(
        p.name,
        limit,
        Rule.AT_LEAST,
        f"{p.reason}; the track was predicted with {limit:g} deg",
        documented_range=p.documented_range,
        threshold=min(p.value, limit),
    )


PX4_NPFG_PERIOD_RANGE_S = (1.0, 100.0)  # NPFG_PERIOD @min / @max
PX4_NPFG_SW_DST_MLT_RANGE = (0.1, 1.0)  # NPFG_SW_DST_MLT @min / @max


def _range_warning_lines(params: Sequence[Parameter]) -> tuple[str, ...]:
    return tuple(
        f"{p.name} = {p.text()} is outside its documented range "
        f"{p.documented_range[0]:g}..{p.documented_range[1]:g}: "
        f"the firmware may not fly it ({p.reason})"
        for p in params
        if p.documented_range is not None
        and not p.documented_range[0] <= p.value <= p.documented_range[1]
    )


def mission_parameters(
    missions: Sequence[Mission],
    turn_radius_m: float | None,
    firmware: Firmware | None = None,
    beside=None,
) -> FlightParameters:
    """The same from the missions alone. ``turn_radius_m`` None leaves the roll
    limit out (a mission file does not say how tight its turns are) unless
    ``beside`` (a mission file's path) has a ``.parm`` next to it that
    gives it."""
    firmware = Firmware(firmware or (missions[0].firmware if missions else Firmware.ARDUPILOT))
    if turn_radius_m is None and beside is not None:
        return _with_parm_roll(mission_parameters(missions, None, firmware), beside)
    speeds = planned_airspeeds_mps(missions)
    cruise = max((m.cruise_speed_mps for m in missions), default=0.0)
    v_lo = min(speeds, default=cruise)
    v_hi = max(speeds + [cruise])
    bank = bank_deg(v_hi, turn_radius_m) if turn_radius_m and v_hi > 0 else None
    fence = any(m.fence for m in missions)
    if firmware is Firmware.PX4:
        params = _px4(v_lo, v_hi, cruise, bank, fence)
    else:
        params = _ardupilot(v_lo, v_hi, cruise, bank, fence, has_land_start(missions))
    return FlightParameters(firmware, tuple(params), _range_warning_lines(params))


def _known_speeds(params: list[Parameter], v_lo, v_hi, cruise) -> list[Parameter]:
    """The (min, max, cruise) airspeed parameters of the speeds the missions
    give: a mission file without a speed (no DO_CHANGE_SPEED, no cruise speed:
    a .waypoints has none) flies at the vehicle's own, which is then neither a
    reason to refuse it nor a value to set."""
    lo, hi, trim = params
    return [p for p, v in ((lo, v_lo), (hi, v_hi), (trim, cruise)) if v > 0]


def _ardupilot(v_lo, v_hi, cruise, bank, fence, land_start) -> list[Parameter]:
    rng = ARDUPILOT_AIRSPEED_RANGE_MPS
    params = [
        Parameter(
            "AIRSPEED_MIN",
            # any value up to the slowest planned speed; ArduPlane's default
            # where that suffices, so that loading the file changes nothing needlessly
            float(max(1, min(ARDUPLANE_DEFAULT_AIRSPEED_MIN, math.floor(v_lo)))),
            Rule.AT_MOST,
            f"DO_CHANGE_SPEED {v_lo:.1f} m/s is dropped below AIRSPEED_MIN",
            integer=True,
            documented_range=rng,
        ),
        Parameter(
            "AIRSPEED_MAX",
            float(math.ceil(v_hi)),
            Rule.AT_LEAST,
            f"DO_CHANGE_SPEED {v_hi:.1f} m/s is dropped above AIRSPEED_MAX",
            integer=True,
            documented_range=rng,
        ),
        Parameter(
            "AIRSPEED_CRUISE",
            round(cruise, 2),
            Rule.WRITE,
            "flown from take-off to the first speed change",
        ),
    ]
    params = _known_speeds(params, v_lo, v_hi, cruise)
    if bank is not None:
        params.append(
            Parameter(
                "ROLL_LIMIT_DEG",
                float(math.ceil(bank)),
                Rule.AT_LEAST,
                f"turns at the planned radius need {bank:.1f} deg of bank at {v_hi:.1f} m/s",
                documented_range=ARDUPILOT_ROLL_RANGE_DEG,
            )
        )
    if fence:
        params += [
            Parameter(
                "FENCE_ENABLE", 1, Rule.EQUAL, "the no-fly zones are not enforced", integer=True
            ),
            Parameter(
                "FENCE_TYPE",
                FENCE_TYPE_POLYGON,
                Rule.BITS,
                "exclusion polygons and circles on, no max-altitude or home-circle fence",
                integer=True,
                forbidden_bits=FENCE_TYPE_ALT_MAX | FENCE_TYPE_CIRCLE,
            ),
            Parameter(
                "FENCE_ACTION",
                FENCE_ACTION_RTL,
                Rule.NONZERO,
                "a breach must make the aircraft leave the zone",
                integer=True,
            ),
        ]
    if land_start:
        params.append(
            Parameter(
                "RTL_AUTOLAND",
                RTL_AUTOLAND_GO_AROUND_ONLY,
                Rule.NONZERO,
                "ArduPlane does not arm with DO_LAND_START and RTL_AUTOLAND 0",
                integer=True,
            )
        )
    return params


def _px4(v_lo, v_hi, cruise, bank, fence) -> list[Parameter]:
    rng = PX4_AIRSPEED_RANGE_MPS
    params = [
        Parameter(
            "FW_AIRSPD_MIN",
            min(PX4_DEFAULT_AIRSPEED_MIN, math.floor(v_lo * 2) / 2),
            Rule.AT_MOST,
            f"DO_CHANGE_SPEED {v_lo:.1f} m/s is clipped at FW_AIRSPD_MIN",
            documented_range=rng,
        ),
        Parameter(
            "FW_AIRSPD_MAX",
            math.ceil(v_hi * 2) / 2,
            Rule.AT_LEAST,
            f"DO_CHANGE_SPEED {v_hi:.1f} m/s is clipped at FW_AIRSPD_MAX",
            documented_range=rng,
        ),
        Parameter(
            "FW_AIRSPD_TRIM",
            round(cruise, 2),
            Rule.WRITE,
            "flown from take-off to the first speed change",
            documented_range=rng,
        ),
    ]
    params = _known_speeds(params, v_lo, v_hi, cruise)
    if bank is not None:
        params.append(
            Parameter(
                "FW_R_LIM",
                float(max(math.ceil(bank), PX4_ROLL_RANGE_DEG[0])),
                Rule.AT_LEAST,
                f"turns at the planned radius need {bank:.1f} deg of bank at {v_hi:.1f} m/s",
                documented_range=PX4_ROLL_RANGE_DEG,
            )
        )
    if fence:
        params.append(
            Parameter(
                "GF_ACTION",
                GF_ACTION_RETURN,
                Rule.AT_LEAST,
                "a breach must make the aircraft act: 2 hold, 3 return, 4 terminate, 5 land",
                integer=True,
                threshold=2,
            )
        )
    return params


def _with_parm_roll(fp: FlightParameters, mission_file) -> FlightParameters:
    import re
    from pathlib import Path

    path = Path(mission_file)
    sortie = re.match(r"^(.*)_\d+$", path.stem)  # stem_2.plan: the split's stem.parm
    candidates = [path.with_suffix(".parm")]
    if sortie:
        candidates.append(path.with_name(sortie.group(1) + ".parm"))
    parm = next((c for c in candidates if c.is_file()), None)
    if parm is None:
        return fp
    values = read_parm_values(parm.read_text())
    name = "FW_R_LIM" if fp.firmware is Firmware.PX4 else "ROLL_LIMIT_DEG"
    if name not in values:
        return fp
    roll = Parameter(
        name,
        values[name],
        Rule.AT_LEAST,
        f"turns as planned need this bank ({parm.name})",
        documented_range=PX4_ROLL_RANGE_DEG
        if fp.firmware is Firmware.PX4
        else ARDUPILOT_ROLL_RANGE_DEG,
    )
    params = list(fp.parameters)
    speeds = sum(p.name.startswith(("AIRSPEED_", "FW_AIRSPD_")) for p in params)
    params.insert(speeds, roll)
    if fp.firmware is Firmware.PX4:
        why = f"the track was predicted with it ({parm.name})"
        for name, rng in (
            ("NPFG_PERIOD", PX4_NPFG_PERIOD_RANGE_S),
            ("NPFG_SW_DST_MLT", PX4_NPFG_SW_DST_MLT_RANGE),
        ):
            if name in values:
                params.append(Parameter(name, values[name], Rule.EQUAL, why, documented_range=rng))
    if fp.firmware is Firmware.ARDUPILOT:
        # the guidance the track was predicted with, when the plan set it
        why = f"the track was predicted with it ({parm.name})"
        if "NAVL1_PERIOD" in values:
            params.append(
                Parameter(
                    "NAVL1_PERIOD",
                    values["NAVL1_PERIOD"],
                    Rule.EQUAL,
                    why,
                    documented_range=(1.0, 60.0),
                )
            )
        if "WP_RADIUS" in values:
            params.append(
                Parameter("WP_RADIUS", values["WP_RADIUS"], Rule.EQUAL, why, integer=True)
            )
    return FlightParameters(fp.firmware, tuple(params), fp.warnings)


# --------------------------------------------------------------------------
# Files.

MAV_PARAM_TYPE_INT32 = 6
MAV_PARAM_TYPE_REAL32 = 9


def parm_text(fp: FlightParameters, title: str = "") -> str:
    """Mission Planner / MAVProxy parameter file: ``NAME VALUE`` lines, ``#`` comments."""
    lines = [f"# sarmission: parameters this flight needs{f' ({title})' if title else ''}"]
    lines += [f"# warning: {w}" for w in fp.warnings]
    for p in fp.parameters:
        lines.append(f"# {p.name} {p.need()}: {p.reason}")
        lines.append(f"{p.name} {p.text()}")
    return "\n".join(lines) + "\n"


def qgc_params_text(fp: FlightParameters, title: str = "") -> str:
    """QGroundControl's parameter file: tab-separated
    ``vehicle-id component-id name value type`` rows under ``#`` headers."""
    stack = "PX4" if fp.firmware is Firmware.PX4 else "ArduPilot"
    lines = [
        f"# Onboard parameters for Vehicle 1{f' ({title})' if title else ''}",
        "#",
        f"# Stack: {stack}",
        "# Vehicle: Fixed Wing",
        "#",
        "# Vehicle-Id Component-Id Name Value Type",
    ]
    for p in fp.parameters:
        kind = MAV_PARAM_TYPE_INT32 if p.integer else MAV_PARAM_TYPE_REAL32
        value = str(int(round(p.value))) if p.integer else f"{p.value:.18f}"
        lines.append(f"1\t1\t{p.name}\t{value}\t{kind}")
    return "\n".join(lines) + "\n"


def read_parm_values(text: str) -> dict[str, float]:
    """``NAME VALUE`` (or ``NAME,VALUE``) lines of a .parm file, comments skipped."""
    out: dict[str, float] = {}
    for line in text.splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        parts = line.replace(",", " ").replace("\t", " ").split()
        if len(parts) >= 2:
            out[parts[0]] = float(parts[1])
    return out
