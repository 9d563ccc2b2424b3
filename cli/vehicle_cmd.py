"""``sarmission vehicle``: a stand-in autopilot that takes and serves back uploads."""

from __future__ import annotations

import argparse
import queue
import signal
import sys

from sarmission.types import Firmware
from sarmission.vehicle import DEFAULT_LISTEN_URL, StandInVehicle


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "vehicle",
        help="run a stand-in autopilot for uploads (NOT a flight simulator)",
        description=(
            "A stand-in autopilot made of MAVSDK's own server components. It is NOT a flight "
            "simulator: it flies nothing. It accepts mission and geofence uploads over real "
            "MAVLink and stores each item as the firmware it announces (--firmware) stores it: "
            "ArduPilot's stand-in gives NAV_LAND's param4 back as a sign, DO_CHANGE_SPEED in "
            "frame 0, altitudes in whole centimetres and item 0 as its own home, and refuses "
            "what ArduPilot refuses; PX4's likewise. It serves the stored lists back to "
            "downloads and prints one line per upload. Runs until Ctrl-C or SIGTERM; for SITL "
            "use docs/sitl.md."
        ),
        epilog=(
            "`sarmission vehicle &` then `sarmission upload mission.plan` works with the "
            "defaults: the vehicle sends to 127.0.0.1:14540, where upload listens."
        ),
    )
    p.add_argument(
        "--listen",
        metavar="URL",
        default=DEFAULT_LISTEN_URL,
        help=f"MAVSDK URL of the vehicle's end (default {DEFAULT_LISTEN_URL}; "
        "udpin://127.0.0.1:PORT waits for `upload --connect udpout://127.0.0.1:PORT`)",
    )
    p.add_argument(
        "--firmware",
        choices=[f.value for f in Firmware],
        default=Firmware.ARDUPILOT.value,
        help="autopilot the heartbeat announces (default ardupilot)",
    )
    p.add_argument(
        "--once",
        action="store_true",
        help="exit after the first upload has been read back (or 3 s after it if nobody reads it)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    received: queue.Queue = queue.Queue()
    vehicle = StandInVehicle(args.listen, Firmware(args.firmware), on_upload=received.put)

    def stop(_signum, _frame) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        vehicle.start()
        print(
            f"stand-in {args.firmware} vehicle (not a simulator) on {args.listen}; Ctrl-C to stop",
            flush=True,
        )
        while True:
            try:
                upload = received.get(timeout=0.2)
            except queue.Empty:
                upload = None
            if upload is not None:
                print(upload.summary(), flush=True)
            if args.once and upload is None and vehicle.wait_session(timeout_s=0):
                break
    except KeyboardInterrupt:
        pass
    finally:
        vehicle.stop()
        signal.signal(signal.SIGTERM, previous)
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m cli.vehicle_cmd``: this command alone, without the rest of the CLI."""
    from sarmission.errors import SarmissionError

    parser = argparse.ArgumentParser(prog="sarmission")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["vehicle", *(argv if argv is not None else sys.argv[1:])])
    try:
        return args.func(args)
    except SarmissionError as exc:
        print(f"sarmission: error: {exc}", file=sys.stderr)
        return exc.exit_code


if __name__ == "__main__":
    sys.exit(main())
