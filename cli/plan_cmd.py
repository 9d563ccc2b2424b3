"""``sarmission plan SCENARIO``: plan, compare methods, write the mission files."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from sarmission.pipeline import (
    comparison_rows,
    format_bound,
    format_table,
    plan_scenario,
    write_plan_result,
)
from sarmission.stages import NO_HOOKS, ProgressBars
from sarmission.text import clean_text
from sarmission.writers.outset import check_out_dir


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "plan",
        help="plan a search scenario and write its missions",
        description=(
            "Plan the search in SCENARIO (a TOML file), score every method by the paper's "
            "index J on the grid model and on the flown mission (the recommendation goes by "
            "flown J), and with --out write the mission as QGroundControl .plan, Mission "
            "Planner .waypoints, GeoJSON, KML and a PNG map."
        ),
    )
    p.add_argument("scenario", metavar="SCENARIO", help="scenario TOML file (see docs/scenario.md)")
    p.add_argument(
        "--method",
        default="best",
        help="planner: best (default: sweep and optimised, the lower flown J kept), paper-dp, "
        "classic-dp, square, trapezoidal, lanes, optimised, sweep (a path planner), "
        "the IAMSAR patterns; 'all' or a comma-separated list compares several",
    )
    p.add_argument(
        "--out", metavar="DIR", help="write the files here (one sub-folder per method when several)"
    )
    p.add_argument(
        "--json",
        action="store_true",
        help="print the comparison as a JSON list instead of a table (and no progress bars)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    out_dir = None
    if args.out is not None:
        check_out_dir(args.out)  # refuse before the planning work, not after it
        out_dir = Path(args.out)
    # progress bars on stderr for stages over 2 s, only for a person at a terminal
    hooks = ProgressBars() if not args.json and sys.stderr.isatty() else NO_HOOKS
    plan = plan_scenario(args.scenario, args.method, hooks)
    for warning in plan.warnings():
        print(clean_text(f"sarmission: warning: {warning}"), file=sys.stderr)
    rows = comparison_rows(plan)
    # Everything printed is ready before the first file is written.
    if args.json:
        report = json.dumps(rows, indent=2, allow_nan=False)
    else:
        site = plan.site
        report = "\n".join(
            (
                f"{clean_text(site.scenario.name)}: {plan.grid.nx} x {plan.grid.ny} cells of "
                f"{plan.grid.cell_size_m / 1000:g} km, {int(plan.grid.searchable.sum())} searchable",
                format_table(rows),
                format_bound(plan),
            )
        )
    written: list[Path] = []
    if out_dir is not None:
        written = write_plan_result(out_dir, plan, hooks)
    print(report)
    if not args.json:
        for path in written:
            print(clean_text(f"wrote {path}"))
    return 0
