"""Planning time and J of every importable planner on synthetic square grids.

    python -m bench.bench_planners [--sizes 5 50 200] [--cap-s 60]

Each run (one planner, one grid) is its own subprocess, stopped after
``--cap-s`` seconds and reported as such; the grid is built inside it and its
build time is not counted. Grids: n x n cells of 80 km (r_s = 40 km), no zones,
airport 50 km off the south-west corner.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

_RUN = r"""
import json, sys
from shapely.geometry import box
from sarmission.frame import local_frame
from sarmission.grid import build_grid
from sarmission.model import score_route
from sarmission.planners import get_planner
from sarmission.types import Aircraft, LatLon, LocalScenario, Scenario

n, name = int(sys.argv[1]), sys.argv[2]
frame = local_frame(LatLon(13.0, 116.5))
side = n * 80e3
area = box(-side / 2, -side / 2, side / 2, side / 2)
airport = (-side / 2 - 50e3, -side / 2 - 50e3)
ac = Aircraft(40e3, 3e3, 350 / 3.6, 450 / 3.6, 400.0, 400.0)
sc = Scenario(
    f"bench-{n}", tuple(frame.latlon(x, y) for x, y in area.exterior.coords[:-1]),
    frame.latlon(*airport), (), ac,
)
site = LocalScenario(sc, frame, area, airport, ())
grid = build_grid(site)
planner = get_planner(name)
route = planner.plan(site, grid)
s = score_route(site, grid, route)
print(json.dumps({"time_s": route.plan_time_s, "J": s.J, "unvisited": s.n_unvisited}))
"""


def _importable(name: str) -> bool:
    from sarmission.planners import get_planner

    try:
        get_planner(name)
    except Exception:  # noqa: BLE001 - a planner still being written
        return False
    return True


def main(argv: list[str] | None = None) -> None:
    from sarmission.planners import planner_names

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[5, 50, 200])
    ap.add_argument("--cap-s", type=float, default=60.0, help="time cap per run (s)")
    args = ap.parse_args(argv)
    names = [n for n in planner_names() if _importable(n)]
    print(f"{'planner':12s} {'grid':>9s} {'plan s':>9s} {'J':>10s}")
    for size in args.sizes:
        for name in names:
            cmd = [sys.executable, "-c", _RUN, str(size), name]
            try:
                out = subprocess.run(
                    cmd, capture_output=True, text=True, timeout=args.cap_s, check=False
                )
            except subprocess.TimeoutExpired:
                print(
                    f"{name:12s} {size:>4d}x{size:<4d} {'> ' + str(args.cap_s):>9s} {'(capped)':>10s}"
                )
                continue
            if out.returncode != 0:
                err = (out.stderr.strip().splitlines() or ["?"])[-1]
                print(f"{name:12s} {size:>4d}x{size:<4d} {'error':>9s} {err[:60]}")
                continue
            r = json.loads(out.stdout.strip().splitlines()[-1])
            note = "" if r["unvisited"] == 0 else f"  ({r['unvisited']} cells unvisited)"
            print(f"{name:12s} {size:>4d}x{size:<4d} {r['time_s']:9.3f} {r['J']:10.4f}{note}")


if __name__ == "__main__":
    main()
