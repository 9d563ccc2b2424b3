"""Fly a scenario's missions in ArduPlane SITL and compare the tracks with the plans.

    ARDUPLANE_SITL=.../arduplane python -m bench.fly_sitl examples/uav_sitl.toml \
        --method lanes,trapezoidal --speedup 8 [--set NAME=VALUE ...]

Prints one row per method (planned and flown km, cross-track p50 / p95 / max,
length inside the zones, landing distance) beside the tracking model's
prediction, and writes each track as CSV under --out. A split mission's
sorties are flown one after another, each from the ground (a row and a
track_K.csv each; the prediction is the worst sortie's). Needs SITL
(tests/sitl.py); one flight at a time.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import common as mavlink
from pyproj import Geod

from sarmission.mission import mission_stats
from sarmission.pipeline import plan_scenario, write_plan_result
from sarmission.trackcheck import check_track, planned_xy, track_xy
from tests.sitl import fly_mission


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("scenario")
    ap.add_argument("--method", default="lanes")
    ap.add_argument("--speedup", type=int, default=8)
    ap.add_argument("--out", default="out/sitl")
    ap.add_argument("--set", action="append", default=[], help="NAME=VALUE after the .parm")
    args = ap.parse_args(argv)
    extra = {k: float(v) for k, v in (s.split("=", 1) for s in args.set)}
    plan = plan_scenario(args.scenario, args.method)
    out = Path(args.out)
    write_plan_result(out, plan)
    several = len(plan.results) > 1
    site = plan.site
    home_ll = site.scenario.airport
    rows = []
    for r in plan.results:
        folder = out / r.method if several else out
        split = len(r.missions) > 1
        for k, mission in enumerate(r.missions, start=1):
            heading = _runway_heading_deg(site, mission)
            # simulated seconds: the planned flight at the slowest speed, twice over
            slowest = min(site.scenario.aircraft.search_speed_mps, mission.cruise_speed_mps)
            timeout_s = max(1200.0, 2.0 * mission_stats(mission).distance_m / slowest)
            # a split mission: each sortie from the ground, as after a landing
            stem = f"mission_{k}" if split else "mission"
            with tempfile.TemporaryDirectory() as tmp:
                track = fly_mission(
                    Path(tmp),
                    folder / f"{stem}.plan",
                    folder / "mission.parm",
                    (home_ll.lat_deg, home_ll.lon_deg, 0.0, heading),
                    speedup=args.speedup,
                    extra_params=extra,
                    flight_timeout_s=timeout_s,
                )
            xy = track_xy(site, track.lat_deg, track.lon_deg)
            np.savetxt(
                folder / f"track{f'_{k}' if split else ''}.csv",
                np.column_stack([track.time_s, xy, track.rel_alt_m]),
                delimiter=",",
                header="t_s,x_m,y_m,rel_alt_m",
                comments="",
            )
            check = check_track(site, planned_xy(site, mission), xy)
            row = {
                "method": r.method if not split else f"{r.method} sortie {k}/{len(r.missions)}",
                **check.row(),
                "landed": track.landed,
                "sim_s": track.sim_s,
                "wall_s": track.wall_s,
                "speedup_achieved": track.sim_s / track.wall_s if track.wall_s else 0.0,
                "predicted_xtrack_m": getattr(r, "predicted_xtrack_m", None),
            }
            rows.append(row)
            print(json.dumps(row), flush=True)
    print(
        "| method | planned km | flown km | cross-track p50 / p95 / max | inside a zone | landing |"
    )
    print("|---|---|---|---|---|---|")
    for row in rows:
        print(
            f"| {row['method']} | {row['planned_km']:.2f} | {row['flown_km']:.2f} | "
            f"{row['xtrack_p50_m']:.1f} / {row['xtrack_p95_m']:.1f} / {row['xtrack_max_m']:.0f} m | "
            f"{row['inside_zone_m']:.0f} m | {row['landing_distance_m']:.0f} m |"
        )
    return 0


def _runway_heading_deg(site, mission) -> float:
    """The heading SITL's aircraft stands on: the scenario's runway heading,
    else the one the mission climbs out on (take-off to its first waypoint:
    without a runway heading the plan picks one, sarmission.runway)."""
    h = site.scenario.runway_heading_deg
    if h is not None:
        return float(h)
    first = next(i for i in mission.items if i.command == mavlink.MAV_CMD_NAV_WAYPOINT)
    azimuth, _, _ = Geod(ellps="WGS84").inv(
        mission.home.lon_deg, mission.home.lat_deg, first.lon_deg, first.lat_deg
    )
    return azimuth % 360.0


if __name__ == "__main__":
    raise SystemExit(main())
