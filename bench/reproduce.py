"""Reproduce the paper's Table 3 and print it as Markdown (docs/reproduction.md).

    python -m bench.reproduce

Runs every planner on the two bundled paper scenarios, and on the same two with
the area grown by r_s on each side (so that the cell centres fall on a lattice
that includes the original area's boundary: one reading of the paper's route
lengths, see docs/reproduction.md). Prints what it measured; nothing is typed in.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

from shapely.geometry import box

from sarmission.pipeline import comparison_rows, plan_site
from sarmission.planners import planner_names
from sarmission.scenario import load_scenario, localize

ROOT = Path(__file__).resolve().parents[1]
PAPER = {
    "square": (30871.5, 3.5491e6, 0.0036, 0.0673, 1.8599),
    "trapezoidal": (31324.5, 3.7015e6, 0.0038, 0.0548, 1.9246),
    "optimal (paper's DP)": (30264.6, 3.475e6, 0.0042, 0.0554, 1.8139),
}


def grown(site):
    """The same scenario with the area grown by r_s on every side, k1 kept at the
    original 2 r_s / S_A so J stays comparable."""
    r_s = site.scenario.aircraft.sensor_radius_m
    x0, y0, x1, y1 = site.area.bounds
    k1 = 2 * r_s / site.area.area
    scenario = dataclasses.replace(
        site.scenario, weights=dataclasses.replace(site.scenario.weights, k1_per_m=k1)
    )
    return dataclasses.replace(
        site, scenario=scenario, area=box(x0 - r_s, y0 - r_s, x1 + r_s, y1 + r_s)
    )


def _f(value, fmt: str, scale: float = 1.0) -> str:
    """A grid-model figure, or "-" for a path planner (no cell route to score)."""
    return "-" if value is None else format(value * scale, fmt)


def table(rows) -> str:
    out = [
        "| method | flown J | J | length km | flight time s | missed % | re-search % "
        "| flown km | flown missed % | flown re-search % | plan s |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        out.append(
            f"| {r['method']} | {r['flown_J']:.4f} | {_f(r['J'], '.4f')} "
            f"| {_f(r['length_m'], '.1f', 1e-3)} | {_f(r['flight_time_s'], '.1f')} "
            f"| {_f(r['missed_rate'], '.2f', 100)} | {_f(r['research_rate'], '.2f', 100)} "
            f"| {r['flown_length_m'] / 1e3:.1f} | {100 * r['flown_missed_rate']:.2f} "
            f"| {100 * r['flown_research_rate']:.2f} | {r['plan_time_s']:.2f} |"
        )
    return "\n".join(out)


def main() -> int:
    print("### The paper's Table 3\n")
    print("| method | J | length km | flight time s | missed % | re-search % |")
    print("|---|---:|---:|---:|---:|---:|")
    for name, (t, length, miss, res, j) in PAPER.items():
        print(
            f"| {name} | {j:.4f} | {length / 1e3:.1f} | {t:.1f} | {100 * miss:.2f} | {100 * res:.2f} |"
        )
    for label, stem in (
        ("Section 4 (two no-fly zones)", "paper_section4"),
        ("Section 3.3 (no zones)", "paper_no_zones"),
    ):
        site = localize(load_scenario(ROOT / "examples" / f"{stem}.toml"))
        for variant, s in (
            ("cells of 2 r_s over the area", site),
            ("area grown by r_s (lattice reading)", grown(site)),
        ):
            # the grid methods of Table 3, and our path planner beside them
            plan = plan_site(s, [*planner_names("cells"), "sweep"])
            g = plan.grid
            print(f"\n### {label}: {variant}\n")
            print(
                f"{g.nx} x {g.ny} cells of {g.cell_size_m / 1e3:g} km, {int(g.searchable.sum())} searchable.\n"
            )
            print(table(comparison_rows(plan)))
            best = plan.best()
            print(
                f"\nbest flown J: {best.method} ({best.flown.J:.4f}); "
                f"lower bound on flown J {plan.flown_bound:.4f}"
            )
            opt = next((r for r in plan.results if r.method == "optimised"), None)
            if opt is not None and opt.route.notes:
                print(f"\noptimised: {opt.route.notes}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
