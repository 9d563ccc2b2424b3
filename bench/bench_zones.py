"""Many no-fly zones: every method end to end on the zone-heavy scenarios that
the input ceilings still let through (docs/scenario.md, Ceilings).

    python -m bench.bench_zones [--cases circles31 rectangles21 rectangles100] [--methods all]

Each case is the paper's 400 x 400 km area (r_s 40 km, r_min 3 km) with a
row of small zones across it:

- ``circles31``: 31 circles of 50 m, the most the zone-vertex ceiling allows
  (a circle counts 64 vertices);
- ``rectangles21``: 21 rectangles of 300 x 100 m, the most ArduPilot's 84
  fence items hold;
- ``rectangles100``: 100 such rectangles, the zone-count ceiling, with
  ``max_fence_items`` raised to 400.

Each case runs ``sarmission plan --method METHODS --json`` in its own process
and prints, per method, the planner's time and flown J from the JSON, then the
whole run's wall time, CPU time and peak memory (the child's getrusage).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BASE = """
name = "bench-zones-{case}"
[frame]
origin = {{ lat_deg = 13.0, lon_deg = 116.5 }}
origin_xy_km = [500, 500]
[airport]
xy_km = [200, 20]
[area]
xy_km = [[300, 300], [700, 300], [700, 700], [300, 700]]
[aircraft]
sensor_radius_km = 40
min_turn_radius_km = 3
search_speed_kmh = 350
transit_speed_kmh = 450
search_altitude_m = 400
"""


def _circles(n: int) -> str:
    return "".join(
        f'[[zones]]\nkind = "circle"\ncenter_xy_km = [{310 + 4 * k}, 310]\nradius_m = 50\n'
        for k in range(n)
    )


def _rectangles(n: int) -> str:
    return "".join(
        f'[[zones]]\nkind = "rectangle"\ncenter_xy_km = [{310 + 4 * (k % 90)}, {310 + 4 * (k // 90)}]\n'
        f"length_m = 300\nwidth_m = 100\nangle_deg = {k % 180 - 90}\n"
        for k in range(n)
    )


# the CLI in a child process that reports its own CPU time and peak memory last
_RUN = (
    "import json, resource, sys\n"
    "from cli.main import main\n"
    "code = main(sys.argv[1:])\n"
    "r = resource.getrusage(resource.RUSAGE_SELF)\n"
    "sys.stderr.write('\\nRUSAGE ' + json.dumps([r.ru_utime + r.ru_stime, r.ru_maxrss]) + '\\n')\n"
    "raise SystemExit(code)\n"
)

CASES = {
    "circles31": ("", _circles(31)),
    "rectangles21": ("", _rectangles(21)),
    "rectangles100": ("[mission]\nmax_fence_items = 400\n", _rectangles(100)),
}


def run_case(case: str, methods: str, folder: Path) -> dict:
    mission, zones = CASES[case]
    scenario = folder / f"{case}.toml"
    scenario.write_text(BASE.format(case=case) + mission + zones, encoding="utf-8")
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", _RUN, "plan", str(scenario), "--method", methods, "--json"],
        capture_output=True,
        text=True,
        check=False,
    )
    wall = time.perf_counter() - t0
    lines = proc.stderr.strip().splitlines()
    cpu_s, peak_kb = json.loads(lines.pop()[len("RUSAGE ") :])
    rows = json.loads(proc.stdout) if proc.returncode == 0 else []
    return {
        "case": case,
        "exit": proc.returncode,
        "error": lines[-1] if proc.returncode and lines else "",
        "wall_s": wall,
        "cpu_s": cpu_s,
        "peak_mb": peak_kb / 1024,
        "rows": rows,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", choices=sorted(CASES), default=list(CASES))
    parser.add_argument("--methods", default="all")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        for case in args.cases:
            r = run_case(case, args.methods, Path(tmp))
            print(
                f"{case}: exit {r['exit']}, {r['wall_s']:.1f} s wall, {r['cpu_s']:.1f} s CPU, "
                f"peak {r['peak_mb']:.0f} MB {r['error']}"
            )
            for row in r["rows"]:
                print(
                    f"  {row['method']:<18} plan {row['plan_time_s']:7.2f} s"
                    f"  flown J {row['flown_J']:.4f}"
                )
            sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
