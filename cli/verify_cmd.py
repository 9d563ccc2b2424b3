"""``sarmission verify MISSION --connect URL``: does the vehicle hold this mission?"""

from __future__ import annotations

import argparse

from sarmission.link import DEFAULT_CONNECT_URL, check_timeout, check_url, verify
from sarmission.text import clean_text


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "verify",
        help="check that a vehicle holds a mission, without uploading",
        description=(
            "Download the mission (and the geofence, when MISSION has no-fly zones) from the "
            "vehicle and compare it item by item with MISSION (.plan, .waypoints or a scenario "
            ".toml), as the vehicle's firmware stores items. Exit 0 when it holds exactly "
            "that mission, 1 when it holds something else or cannot be reached."
        ),
    )
    p.add_argument("mission", metavar="MISSION", help=".plan, .waypoints or scenario .toml")
    p.add_argument("--connect", metavar="URL", default=DEFAULT_CONNECT_URL, help="MAVSDK URL")
    p.add_argument("--timeout", metavar="S", type=float, default=10.0, help="heartbeat wait, s")
    p.add_argument(
        "--method", default="best", help="planner for a scenario .toml (default best, as upload)"
    )
    p.add_argument("--part", type=int, default=None, metavar="N", help="which split mission")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cli.upload_cmd import load_mission

    check_url(args.connect)
    check_timeout(args.timeout)
    mission = load_mission(args.mission, args.method, args.part)
    n = verify(args.connect, mission, args.timeout)
    print(clean_text(f"the vehicle at {args.connect} holds {args.mission}: {n} items, all equal"))
    return 0
