"""Write tests/data/sweep_reference.json: the path, lanes, notes and flown J
the ``sweep`` planner gives for examples/geojson_area.toml (15 lanes round two
zones, so the lane order goes through LKH and the detour costs), on the
scenario's own arcs and on the wider ones the tracking stage tries.

Run with the planner whose output is the reference:

    .venv/bin/python tests/make_sweep_reference.py

The test (tests/test_planners_sweep.py) plans again and asserts the same
vertices to 1e-6 m, the same lanes, notes and flown J, so a speed-up of the
planner cannot change its output unnoticed.
"""

from __future__ import annotations

import json
from pathlib import Path

from sarmission.flown import flown_score
from sarmission.grid import build_grid
from sarmission.planners import get_planner
from sarmission.scenario import load_scenario, localize
from sarmission.trackplan import with_arcs

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "examples/geojson_area.toml"
OUT = ROOT / "tests/data/sweep_reference.json"
ARCS = {"own": None, "1.3x-15deg": (1.3, 15.0)}  # arc settings: (turn radius factor, step)


def main() -> None:
    site = localize(load_scenario(SCENARIO))
    grid = build_grid(site)
    cases = {}
    for name, arcs in ARCS.items():
        s = site if arcs is None else with_arcs(site, *arcs)
        plan = get_planner("sweep").plan_path(s, grid)
        cases[name] = {
            "arcs": arcs,
            "xy": plan.path.xy().tolist(),
            "phases": [p.phase.value for p in plan.path.points],
            "lanes": [[list(a), list(b)] for a, b in plan.lanes],
            "notes": plan.notes,
            "flown_J": flown_score(site, plan.path).J,
        }
        print(f"{name}: {len(plan.path.points)} points, {plan.notes}", flush=True)
    data = {"file": str(SCENARIO.relative_to(ROOT)), "cases": cases}
    OUT.write_text(json.dumps(data) + "\n")


if __name__ == "__main__":
    main()
