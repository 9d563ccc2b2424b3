"""``sarmission upload MISSION --connect URL [--set-params]``: check the vehicle's
parameters, send a mission, read it back, compare."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sarmission.errors import ScenarioError
from sarmission.link import DEFAULT_CONNECT_URL, check_timeout, check_url, upload
from sarmission.text import clean_text


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "upload",
        help="upload a mission to SITL or a vehicle and verify it",
        description=(
            "Upload MISSION (a .plan, a .waypoints, or a scenario .toml planned on the spot) "
            "through MAVSDK: mission items, then the no-fly zones as a geofence. The mission "
            "and the fence are then downloaded again and compared item by item; the exit "
            "code is 0 only if the vehicle holds exactly what was sent."
        ),
        epilog=(
            "URLs: udpin://127.0.0.1:14540 (PX4 SITL; udpin://0.0.0.0:14540 to accept other "
            "hosts), tcpout://127.0.0.1:5760 or udpin://0.0.0.0:14550 (ArduPilot SITL), "
            "serial:///dev/ttyUSB0:57600 (telemetry radio). See docs/sitl.md."
        ),
    )
    p.add_argument("mission", metavar="MISSION", help=".plan, .waypoints or scenario .toml")
    p.add_argument(
        "--connect",
        metavar="URL",
        default=DEFAULT_CONNECT_URL,
        help=f"MAVSDK connection URL (default {DEFAULT_CONNECT_URL}, where `sarmission vehicle` "
        "and PX4 SITL send)",
    )
    p.add_argument(
        "--timeout",
        metavar="S",
        type=float,
        default=10.0,
        help="seconds to wait for the autopilot's heartbeat (default 10, at most 3600)",
    )
    p.add_argument(
        "--allow-open-end",
        action="store_true",
        help="send a mission that does not end in a landing or RTL (refused otherwise: "
        "a file cut short looks like that)",
    )
    p.add_argument(
        "--method",
        default="best",
        help="planner for a scenario .toml (default best: sweep and optimised, the lower flown J "
        "sent; with several, the best flown J is sent)",
    )
    p.add_argument(
        "--set-params",
        action="store_true",
        help="write the parameters the plan needs (AIRSPEED_MAX, FENCE_ENABLE, RTL_AUTOLAND, ...) "
        "where the vehicle's are wrong, and read them back; without it, upload refuses such a "
        "vehicle",
    )
    p.add_argument(
        "--part",
        type=int,
        default=None,
        metavar="N",
        help="for a scenario planned with split = true: which mission to send (1, 2, ...)",
    )
    p.set_defaults(func=run)


def _mission_from_scenario(path: Path, method: str, part: int | None):
    from sarmission.pipeline import plan_scenario

    result = plan_scenario(path, method).best()
    missions = result.missions
    mission = _pick(path, missions, part, result.method)
    return mission, result.parameters


def _pick(path: Path, missions, part: int | None, method: str):
    if not missions:
        raise ScenarioError(str(path), f"method {method} produced no mission", "check the scenario")
    if part is None:
        if len(missions) > 1:
            raise ScenarioError(
                "--part",
                f"{path} plans {len(missions)} missions (split = true)",
                f"choose one with --part 1..{len(missions)}",
            )
        return missions[0]
    if not 1 <= part <= len(missions):
        raise ScenarioError(
            "--part", f"{part} is not in 1..{len(missions)}", "pick an existing part"
        )
    return missions[part - 1]


def load_mission(
    path: str, method: str = "best", part: int | None = None, *, allow_open_end: bool = False
):
    """The Mission a MISSION argument names."""
    return load_mission_and_parameters(path, method, part, allow_open_end=allow_open_end)[0]


def load_mission_and_parameters(
    path: str, method: str = "best", part: int | None = None, *, allow_open_end: bool = False
):
    """(Mission, FlightParameters) for a MISSION argument. For a mission file
    the parameters come from its items, with the roll limit from the .parm
    written beside it (a mission file does not say how tight its turns are)."""
    from sarmission.parameters import mission_parameters
    from sarmission.readers import read_mission_file

    p = Path(path)
    if p.suffix.lower() == ".toml":
        return _mission_from_scenario(p, method, part)
    mission = read_mission_file(p, allow_open_end=allow_open_end)
    return mission, mission_parameters([mission], None, mission.firmware, beside=p)


class _ProgressBar:
    """A one-line bar on stderr; only ever built when stderr is a terminal."""

    def __init__(self, stream, width: int = 30) -> None:
        self.stream = stream
        self.width = width
        self.shown = -1

    def __call__(self, fraction: float) -> None:
        percent = int(fraction * 100)
        if percent == self.shown:
            return
        self.shown = percent
        filled = int(fraction * self.width)
        bar = "#" * filled + "." * (self.width - filled)
        self.stream.write(f"\rupload [{bar}] {percent:3d}%")
        self.stream.flush()

    def close(self) -> None:
        if self.shown >= 0:
            self.stream.write("\n")
            self.stream.flush()


def run(args: argparse.Namespace) -> int:
    check_url(args.connect)
    check_timeout(args.timeout)
    mission, parameters = load_mission_and_parameters(
        args.mission, args.method, args.part, allow_open_end=args.allow_open_end
    )
    for warning in parameters.warnings if parameters else ():
        print(clean_text(f"sarmission: warning: {warning}"), file=sys.stderr)
    _check_parameters(args, parameters)
    bar = _ProgressBar(sys.stderr) if sys.stderr.isatty() else None
    try:
        report = upload(
            args.connect, mission, args.timeout, progress=bar, allow_open_end=args.allow_open_end
        )
    finally:
        if bar is not None:
            bar.close()
    print(clean_text(report.summary()))
    return 0


def _check_parameters(args: argparse.Namespace, parameters) -> None:
    """Refuse a vehicle whose parameters would ignore or break the plan, or
    with --set-params fix them and verify the read-back."""
    from sarmission.errors import LinkError
    from sarmission.vehicle_params import vehicle_parameters

    if parameters is None or not parameters.parameters:
        return
    report = vehicle_parameters(args.connect, parameters, args.timeout, set_params=args.set_params)
    # One line per parameter on stderr, then the error's own single line.
    if not args.set_params:
        if report.problems:
            for line in report.problems:
                print(clean_text(f"  {line}"), file=sys.stderr)
            raise LinkError(
                f"the vehicle's parameters would ignore or break this plan "
                f"({len(report.problems)} listed above); set them (sarmission upload "
                "--set-params, or load the mission.parm written beside the mission) and retry"
            )
        return
    if report.remaining:
        for line in report.remaining:
            print(clean_text(f"  {line}"), file=sys.stderr)
        raise LinkError(
            f"parameters set but the read-back is still wrong ({len(report.remaining)} listed above)"
        )
    print(report.summary())
