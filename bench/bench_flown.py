"""Flown J of every registered method on the paper's scenarios and 30+ generated ones.

    python -m bench.bench_flown [--quick] [--only NAME ...] [--count 30]
                                [--methods all] [--cap-s 120] [--json FILE]
    python -m bench.bench_flown --scale      # flown J's own speed at 250,000 cells

Scenarios: ``examples/paper_section4.toml``, ``examples/paper_no_zones.toml``
and ``--count`` seeded generated ones (:func:`generated_scenarios`), built as
:class:`sarmission.types.Scenario` values: areas 4 km to 400 km across,
convex and concave, 0-4 zones of every kind with margins, the airport inside,
beside or far from the area, r_min from 0.2 r_s to 3 r_s. ``--quick`` runs the
two paper scenarios and the first six generated ones.

Each (scenario, method) runs in its own subprocess through
:func:`sarmission.pipeline.plan_site` (so every figure is the one ``plan``
prints, measured on the written missions); one still running after
``--cap-s`` seconds is stopped and reported as capped.
Per scenario and method it prints flown J, grid J, flown length, flown missed
and re-search rates, plan time, the lower bound on flown J, and how far the
optimiser's flown-J surrogate is from the full score; then the summary
ratios (median of each method's flown J over paper-dp's and over the bound,
how often each is best).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from sarmission.frame import local_frame
from sarmission.types import (
    Aircraft,
    CircleZone,
    LatLon,
    MissionSettings,
    PolygonZone,
    RectangleZone,
    Scenario,
)

ROOT = Path(__file__).resolve().parents[1]
PAPER = ("paper_section4", "paper_no_zones")
ORIGIN = LatLon(13.0, 116.5)
QUICK_GENERATED = 6


# --------------------------------------------------------------------------
# The scenario set.


def _shape(rng: np.random.Generator, size_m: float, concave: bool) -> list[tuple[float, float]]:
    """An area of about ``size_m`` across, centred on the origin, counter-clockwise."""
    h = size_m / 2.0
    if concave:
        kind = int(rng.integers(3))
        if kind == 0:  # L: a corner cut out
            cut = rng.uniform(0.3, 0.6) * size_m
            pts = [(-h, -h), (h, -h), (h, h - cut), (h - cut, h - cut), (h - cut, h), (-h, h)]
        elif kind == 1:  # U: a notch from the north side
            w, d = rng.uniform(0.2, 0.4) * size_m, rng.uniform(0.3, 0.6) * size_m
            pts = [(-h, -h), (h, -h), (h, h), (w / 2, h), (w / 2, h - d), (-w / 2, h - d)]
            pts += [(-w / 2, h), (-h, h)]
        else:  # a star-ish polygon
            n = int(rng.integers(5, 8))
            t = np.sort(rng.uniform(0, 2 * math.pi, 2 * n))
            r = np.where(np.arange(2 * n) % 2 == 0, h, h * rng.uniform(0.5, 0.75))
            pts = [
                (float(r[k] * math.cos(t[k])), float(r[k] * math.sin(t[k]))) for k in range(2 * n)
            ]
    else:
        if rng.uniform() < 0.5:  # a rectangle, aspect up to 2.5
            a = h / math.sqrt(rng.uniform(1.0, 2.5))
            pts = [(-h, -a), (h, -a), (h, a), (-h, a)]
        else:  # a convex hexagon-like polygon
            t = np.sort(rng.uniform(0, 2 * math.pi, 6)) if rng.uniform() < 0.5 else None
            t = t if t is not None else np.arange(6) * math.pi / 3
            pts = [(h * math.cos(x), h * math.sin(x)) for x in t]
    angle = rng.uniform(0, math.pi)
    c, s = math.cos(angle), math.sin(angle)
    return [(x * c - y * s, x * s + y * c) for x, y in pts]


def _zone(rng: np.random.Generator, k: int, size_m: float, frame, area) -> object:
    from shapely.geometry import Point

    for _ in range(50):
        x0, y0, x1, y1 = area.bounds
        cx, cy = rng.uniform(x0, x1), rng.uniform(y0, y1)
        if not area.contains(Point(cx, cy)):
            continue
        scale = size_m * rng.uniform(0.04, 0.12)
        margin = size_m * rng.uniform(0.0, 0.03)
        kind = k % 3
        if kind == 0:
            return CircleZone(f"circle {k}", frame.latlon(cx, cy), scale, margin)
        if kind == 1:
            return RectangleZone(
                f"rectangle {k}",
                frame.latlon(cx, cy),
                2 * scale,
                scale * rng.uniform(0.4, 1.0),
                float(rng.uniform(-90, 90)),
                margin,
            )
        t = np.sort(rng.uniform(0, 2 * math.pi, int(rng.integers(3, 6))))
        verts = tuple(frame.latlon(cx + scale * math.cos(a), cy + scale * math.sin(a)) for a in t)
        return PolygonZone(f"polygon {k}", verts, margin)
    return None


def generated_scenarios(count: int = 30, seed: int = 7) -> list[Scenario]:
    """``count`` seeded scenarios spanning the issue's ranges (see module doc)."""
    return [generated_scenario(i, seed) for i in range(count)]


def generated_scenario(i: int, seed: int = 7) -> Scenario:
    """Scenario ``i`` of the set; a draw the library refuses (a zone over the
    airport, water walled in by zones) is redrawn from the next sub-seed."""
    from shapely.geometry import Point, Polygon

    from sarmission.errors import PlanningError, ScenarioError
    from sarmission.grid import build_grid
    from sarmission.pipeline import unreachable_cells
    from sarmission.scenario import localize

    frame = local_frame(ORIGIN)
    for attempt in range(1000):
        rng = np.random.default_rng([seed, i, attempt])
        size_m = float(np.exp(rng.uniform(math.log(4e3), math.log(400e3))))
        concave = i % 2 == 1
        pts = _shape(rng, size_m, concave)
        area = Polygon(pts)
        cells_across = int(rng.integers(4, 13))
        r_s = size_m / (2 * cells_across)
        r_min = r_s * float(np.exp(rng.uniform(math.log(0.2), math.log(3.0))))
        where = ("inside", "beside", "far")[i % 3]
        if where == "inside":
            p = area.representative_point()
            airport = (p.x, p.y)
        else:
            bearing = rng.uniform(0, 2 * math.pi)
            reach = 0.5 * size_m + (0.15 * size_m if where == "beside" else 2.0 * size_m)
            airport = (reach * math.cos(bearing), reach * math.sin(bearing))
        uav = size_m < 40e3
        ac = Aircraft(
            sensor_radius_m=r_s,
            min_turn_radius_m=r_min,
            search_speed_mps=25.0 if uav else 350 / 3.6,
            transit_speed_mps=30.0 if uav else 450 / 3.6,
            search_altitude_m=150.0 if uav else 400.0,
            transit_altitude_m=150.0 if uav else 400.0,
        )
        zones = []
        for z in range(int(rng.integers(0, 5))):
            zone = _zone(rng, z + i, size_m, frame, area)
            if zone is not None:
                zones.append(zone)
        if where == "inside":  # keep the airport clear of every zone
            zones = [z for z in zones if _clear(z, airport, frame, 0.05 * size_m)]
        sc = Scenario(
            name=f"gen{i:02d}-{'concave' if concave else 'convex'}-{size_m / 1e3:.0f}km-"
            f"{len(zones)}z-{where}-rmin{r_min / r_s:.1f}rs",
            area=tuple(frame.latlon(x, y) for x, y in pts),
            airport=frame.latlon(*airport),
            zones=tuple(zones),
            aircraft=ac,
            mission=MissionSettings(max_items=10_000, max_fence_items=1_000),
            frame_origin=ORIGIN,
        )
        try:
            site = localize(sc)
            if unreachable_cells(site, build_grid(site)):
                continue
            if Point(site.airport_xy).within(site.area) and any(
                z.keep_out.distance(Point(site.airport_xy)) < r_s for z in site.zones
            ):
                continue
        except (ScenarioError, PlanningError):
            continue
        return sc
    raise RuntimeError(f"no valid draw for scenario {i}")


def _clear(zone, xy, frame, gap_m: float) -> bool:
    cx, cy = frame.point(zone.center) if hasattr(zone, "center") else frame.point(zone.vertices[0])
    reach = getattr(zone, "radius_m", 0.0) or getattr(zone, "length_m", 0.0)
    if isinstance(zone, PolygonZone):
        pts = [frame.point(v) for v in zone.vertices]
        cx, cy = np.mean(pts, axis=0)
        reach = max(math.dist((cx, cy), p) for p in pts)
    return math.dist((cx, cy), xy) > reach + zone.margin_m + gap_m


def scenario_names(count: int) -> list[str]:
    return [*PAPER, *(f"gen{i:02d}" for i in range(count))]


def load(name: str, count: int):
    from sarmission.scenario import load_scenario, localize

    if name in PAPER:
        return localize(load_scenario(ROOT / "examples" / f"{name}.toml"))
    return localize(generated_scenario(int(name[3:])))


# --------------------------------------------------------------------------
# One scenario, in a subprocess.


def _worker(name: str, count: int, methods: list[str]) -> None:
    from sarmission.errors import PlanningError, ScenarioError
    from sarmission.flown import score_lines, search_runs
    from sarmission.grid import build_grid
    from sarmission.pipeline import comparison_rows, plan_site
    from sarmission.planners.optimise import FlownSearch

    site = load(name, count)
    print(json.dumps({"scenario": site.scenario.name}), flush=True)
    for method in methods:
        started = time.perf_counter()
        try:
            plan = plan_site(site, [method])
        except (PlanningError, ScenarioError) as exc:
            print(json.dumps({"method": method, "error": str(exc)[:120]}), flush=True)
            continue
        [row] = comparison_rows(plan)
        [r] = plan.results
        judge = FlownSearch(site, build_grid(site), 1.0)
        surrogate = score_lines(site, search_runs(r.path), r.path.length_m(), judge.spacing_m).J
        from sarmission.flown import flown_score

        full = flown_score(site, r.path).J
        row["surrogate_error"] = surrogate / full - 1.0
        row["wall_s"] = time.perf_counter() - started
        print(json.dumps(row), flush=True)


def run_scenario(name: str, count: int, methods: list[str], cap_s: float) -> dict:
    """Every method on scenario ``name``, each in its own subprocess capped at ``cap_s``."""
    started = time.perf_counter()
    title, rows = name, []
    for method in methods:
        lines, capped, err = _run_one(name, count, method, cap_s)
        title = next((x["scenario"] for x in lines if "scenario" in x), title)
        got = [x for x in lines if "method" in x]
        if capped and not got:
            got = [{"method": method, "capped": cap_s}]
        elif not got:
            got = [{"method": method, "error": (err or "no output").strip()[-120:]}]
        rows += got
    return {"name": name, "scenario": title, "rows": rows, "wall_s": time.perf_counter() - started}


def _run_one(name: str, count: int, method: str, cap_s: float) -> tuple[list[dict], bool, str]:
    with tempfile.NamedTemporaryFile("w+", suffix=".jsonl", delete=False) as out:
        log = out.name
    cmd = [sys.executable, "-m", "bench.bench_flown", "--worker", name, "--count", str(count)]
    cmd += ["--methods", method]
    with open(log, "w") as fh:
        proc = subprocess.Popen(cmd, stdout=fh, stderr=subprocess.PIPE, cwd=ROOT, text=True)
        try:
            _, err = proc.communicate(timeout=cap_s)
            capped = False
        except subprocess.TimeoutExpired:
            proc.kill()
            _, err = proc.communicate()
            capped = True
    lines = [json.loads(x) for x in Path(log).read_text().splitlines() if x.strip()]
    os.unlink(log)
    return lines, capped, err


# --------------------------------------------------------------------------


def _fmt_row(r: dict) -> str:
    if "error" in r:
        return f"  {r['method']:<12} refused: {r['error']}"
    if "capped" in r:
        return f"  {r['method']:<12} capped at {r['capped']:.0f} s"
    grid_j = "-" if r["J"] is None else f"{r['J']:.4f}"  # None: a path planner
    return (
        f"  {r['method']:<12} {r['flown_J']:8.4f} {grid_j:>8} {r['flown_length_m'] / 1e3:10.1f} "
        f"{100 * r['flown_missed_rate']:8.2f} {100 * r['flown_research_rate']:8.2f} "
        f"{r['plan_time_s']:7.2f} {r['flown_J_bound']:8.4f} {100 * r['surrogate_error']:+7.3f}"
    )


def summary(results: list[dict], methods: list[str]) -> list[str]:
    lines = ["", "summary (scenarios where both ran):"]
    lines.append(
        f"  {'method':<12} {'n':>3} {'/paper-dp med':>13} {'max':>7} {'/bound med':>10} "
        f"{'best':>5} {'|surr| max %':>12}"
    )
    for m in methods:
        vs_dp, vs_bound, surr = [], [], []
        best = 0
        n = 0
        for res in results:
            ok = {r["method"]: r for r in res["rows"] if "flown_J" in r}
            if m not in ok:
                continue
            n += 1
            j = ok[m]["flown_J"]
            if "paper-dp" in ok:
                vs_dp.append(j / ok["paper-dp"]["flown_J"])
            vs_bound.append(j / ok[m]["flown_J_bound"])
            surr.append(abs(ok[m]["surrogate_error"]))
            best += int(j <= min(r["flown_J"] for r in ok.values()) + 1e-12)
        if not n:
            continue
        med = f"{statistics.median(vs_dp):13.3f}" if vs_dp else f"{'-':>13}"
        mx = f"{max(vs_dp):7.3f}" if vs_dp else f"{'-':>7}"
        lines.append(
            f"  {m:<12} {n:3d} {med} {mx} {statistics.median(vs_bound):10.3f} {best:5d} "
            f"{100 * max(surr):12.3f}"
        )
    lines += default_summary(results)
    return lines


def default_summary(results: list[dict]) -> list[str]:
    """The default method (``plan --method best``: the lower flown J of
    :data:`sarmission.pipeline.BEST_OF`, of those flown as written where one
    is, as the pipeline picks) against the issue's targets: on how many
    scenarios it is at or below every other method flown as written (a lower
    flown J of one whose predicted track misses the tolerance is listed, not
    counted: it is not what that aircraft would fly), and its median flown J
    over paper-dp's (target <= 0.85); None where a BEST_OF planner did not
    run. Rows of results saved before ``flies_as_written`` count as flown as
    written."""
    from sarmission.pipeline import BEST_OF

    ratios, lowest, n, behind = [], 0, 0, []
    for res in results:
        ok = {r["method"]: r for r in res["rows"] if "flown_J" in r}
        if not all(m in ok for m in BEST_OF):
            continue
        n += 1
        flies = {m: ok[m].get("flies_as_written", True) for m in ok}
        picks = [m for m in BEST_OF if flies[m]] or list(BEST_OF)
        ours = min(ok[m]["flown_J"] for m in picks)
        if "paper-dp" in ok:
            ratios.append(ours / ok["paper-dp"]["flown_J"])
        rivals = {m: r["flown_J"] for m, r in ok.items() if m not in BEST_OF and flies[m]}
        if all(ours <= j + 1e-12 for j in rivals.values()):
            lowest += 1
        else:
            m = min(rivals, key=rivals.get)
            behind.append(f"  beaten on {res['name']} ({m} {rivals[m]:.4f} < {ours:.4f})")
        off = [m for m, r in ok.items() if not flies[m] and r["flown_J"] < ours - 1e-12]
        if off:
            behind.append(
                f"  {res['name']}: lower but not flown as written: "
                + ", ".join(f"{m} {ok[m]['flown_J']:.4f}" for m in off)
                + " (not counted)"
            )
    if not n:
        return []
    med = f"{statistics.median(ratios):.3f}" if ratios else "-"
    out = [
        "",
        f"default (best of {', '.join(BEST_OF)}): at or below every other method flown as "
        f"written on {lowest} of {n} scenarios; median flown J / paper-dp's {med} "
        "(target <= 0.85)",
    ]
    out += behind
    return out


def scale_check() -> None:
    """Time :func:`sarmission.flown.score_lines` on a 1,000 x 1,000 km area,
    r_s = 1 km (250,000 cells of 2 r_s), flown as 500 lanes."""
    from shapely.geometry import box

    from sarmission.flown import score_lines
    from sarmission.types import LocalScenario

    frame = local_frame(ORIGIN)
    km = 1000.0
    area = box(-500 * km, -500 * km, 500 * km, 500 * km)
    ac = Aircraft(1 * km, 0.5 * km, 100.0, 120.0, 400.0, 400.0)
    sc = Scenario(
        "scale",
        tuple(frame.latlon(x, y) for x, y in area.exterior.coords[:-1]),
        frame.latlon(-550 * km, -550 * km),
        (),
        ac,
    )
    site = LocalScenario(sc, frame, area, (-550 * km, -550 * km), ())
    pts = []
    for k in range(500):
        y = -500 * km + (2 * k + 1) * km
        xs = (-499 * km, 499 * km) if k % 2 == 0 else (499 * km, -499 * km)
        pts += [(xs[0], y), (xs[1], y)]
    started = time.perf_counter()
    f = score_lines(site, [np.array(pts)], length_m=5e8)
    took = time.perf_counter() - started
    n = f.raster.passes.size
    print(
        f"1,000 x 1,000 km, r_s 1 km, 500 lanes: {took:.1f} s, lattice {n:,} points "
        f"({f.raster.spacing_m:.0f} m), covered {100 * f.coverage_rate:.3f} %, "
        f"re-searched {100 * f.research_rate:.3f} % of S_A, flown J {f.J:.4f}"
    )


def main(argv: list[str] | None = None) -> int:
    from sarmission.planners import planner_names

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="paper scenarios + first 6 generated")
    ap.add_argument("--only", nargs="+", metavar="NAME", help="paper_section4, gen03, ...")
    ap.add_argument("--count", type=int, default=30, help="generated scenarios (default 30)")
    ap.add_argument("--methods", default="all", help="comma-separated planners (default all)")
    ap.add_argument("--cap-s", type=float, default=120.0, help="time cap per scenario and method")
    ap.add_argument("--json", metavar="FILE", help="also write every row here")
    ap.add_argument("--scale", action="store_true", help="time flown J at 250,000 cells only")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.scale:
        scale_check()
        return 0
    methods = planner_names() if args.methods == "all" else args.methods.split(",")
    if args.worker:
        _worker(args.worker, args.count, methods)
        return 0
    names = scenario_names(args.count)
    if args.quick:
        names = names[: len(PAPER) + QUICK_GENERATED]
    if args.only:
        names = [n for n in names if n in args.only]
    header = (
        f"  {'method':<12} {'flown J':>8} {'grid J':>8} {'flown km':>10} {'miss %':>8} "
        f"{'re-s %':>8} {'plan s':>7} {'bound':>8} {'surr %':>7}"
    )
    results = []
    for name in names:
        res = run_scenario(name, args.count, methods, args.cap_s)
        results.append(res)
        print(f"{res['scenario']}  ({res['wall_s']:.1f} s)")
        print(header)
        for r in res["rows"]:
            print(_fmt_row(r))
        sys.stdout.flush()
    for line in summary(results, methods):
        print(line)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
