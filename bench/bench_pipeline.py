"""End to end: scenario file in, every method through path, mission and files out.

    python -m bench.bench_pipeline [--sizes 300 2500 10000 250000]
        [--scales uav aircraft] [--zones yes no] [--methods lanes paper-dp]
        [--cap-s 300] [--mem-gb 8] [--no-save]
    python -m bench.bench_pipeline --show bench/results/pipeline-<UTC>.json

Cases are the synthetic squares of :mod:`bench.cases` (about ``size``
searchable cells; UAV scale r_min > r_s, aircraft scale r_min < r_s; with or
without two zones). Each (case, method) runs in its own subprocess through
:func:`sarmission.pipeline.plan_site` and :func:`write_plan_result` (into a
temporary folder) with a :class:`sarmission.stages.StageLog`, which reports
every stage's wall time (grid, planner, score, path, mission, tracking,
coverage, writers; tracking is the prediction and choice of arcs and
guidance, the path and missions it rebuilds counted as path and mission),
its CPU time (steadier than the wall clock on a shared machine)
and the process's peak resident set when the stage ended. A run
still going after ``--cap-s`` is stopped: the stages it finished are kept,
the rest marked "capped". Results go to ``bench/results/pipeline-<UTC>.json``
(``--show`` prints a saved one, with each stage's peak memory); the table
shows each stage's CPU seconds and the ratio of each run's CPU time to the
newest earlier results file's (< 1: faster now) and, per method and stage, the growth
exponent of CPU time in the number of cells between consecutive sizes (n log
n from 2,500 to 250,000 cells is an exponent of about 1.1).
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench.cases import SCALES, Case

RESULTS = Path(__file__).resolve().parent / "results"
STAGES = ("grid", "planner", "score", "path", "mission", "tracking", "coverage", "writers")

_RUN = r"""
import json, resource, sys, tempfile
from pathlib import Path
from sarmission.pipeline import plan_site, write_plan_result
from sarmission.scenario import load_scenario, localize
from sarmission.stages import StageLog, StageRecord, peak_rss_mb

scenario, method, mem_b = sys.argv[1], sys.argv[2], int(sys.argv[3])
if mem_b > 0:
    resource.setrlimit(resource.RLIMIT_AS, (mem_b, mem_b))


def show(r: StageRecord) -> None:
    print(json.dumps({"stage": r.stage, "time_s": r.time_s, "cpu_s": r.cpu_s,
                      "peak_rss_mb": r.peak_rss_mb}), flush=True)


log = StageLog(on_record=show)
try:
    site = localize(load_scenario(scenario))
    print(json.dumps({"started": True, "peak_rss_mb": peak_rss_mb()}), flush=True)
    plan = plan_site(site, [method], hooks=log)
    with tempfile.TemporaryDirectory() as d:
        write_plan_result(Path(d), plan, hooks=log)
    r = plan.results[0]
    print(json.dumps({"done": True, "cells": int(plan.grid.searchable.sum()), "J": r.grid_J,
                      "flown_J": r.flown.J, "flown_km": r.path.length_m() / 1000, "missions": len(r.missions),
                      "items": r.mission_items}), flush=True)
except MemoryError:
    print(json.dumps({"error": "memory cap"}), flush=True)
except Exception as exc:
    print(json.dumps({"error": f"{type(exc).__name__}: {exc}"[:160]}), flush=True)
"""


def run_one(scenario: Path, method: str, cap_s: float, mem_gb: float) -> dict:
    """One method on one scenario in a subprocess: the stages it finished."""
    cmd = [sys.executable, "-c", _RUN, str(scenario), method, str(int(mem_gb * 2**30))]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    assert proc.stdout is not None
    fd = proc.stdout.fileno()
    os.set_blocking(fd, False)
    out = b""
    deadline = time.monotonic() + cap_s
    capped = False
    t0 = time.monotonic()
    while True:
        pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
        try:
            while chunk := os.read(fd, 65536):
                out += chunk
        except BlockingIOError:
            pass
        if pid:
            break
        if not capped and time.monotonic() > deadline:
            proc.kill()
            capped = True
        time.sleep(0.02)
    wall_s = time.monotonic() - t0
    proc.stdout.close()
    lines = [json.loads(x) for x in out.decode(errors="replace").splitlines() if x.startswith("{")]
    stages: dict[str, dict] = {}
    info: dict = {}
    for x in lines:
        if "stage" in x:
            s = stages.setdefault(x["stage"], {"time_s": 0.0, "cpu_s": 0.0, "peak_rss_mb": 0.0})
            s["time_s"] += x["time_s"]  # writers: the method's files and the comparison
            s["cpu_s"] += x["cpu_s"]
            s["peak_rss_mb"] = max(s["peak_rss_mb"], x["peak_rss_mb"])
        elif "done" in x or "error" in x:
            info.update(x)
    status = "capped" if capped else ("ok" if info.get("done") else "error")
    return {
        "method": method,
        "status": status,
        "wall_s": wall_s,
        "peak_rss_mb": usage.ru_maxrss / 1024.0,
        "stages": stages,
        "cells": info.get("cells"),
        "J": info.get("J"),  # the grid model's; None for a path planner
        "flown_J": info.get("flown_J"),
        "flown_km": info.get("flown_km"),
        "missions": info.get("missions"),
        "items": info.get("items"),
        "error": info.get("error", ""),
    }


def searchable_cells(scenario: Path) -> int:
    from sarmission.grid import build_grid
    from sarmission.scenario import load_scenario, localize

    return int(build_grid(localize(load_scenario(scenario))).searchable.sum())


def previous_results(before: str) -> dict | None:
    files = sorted(p for p in RESULTS.glob("pipeline-*.json") if p.stem < f"pipeline-{before}")
    return json.loads(files[-1].read_text()) if files else None


def _key(case: str, method: str) -> str:
    return f"{case}/{method}"


def growth_exponents(runs: list[dict]) -> list[dict]:
    """log(t2 / t1) / log(n2 / n1) per case family, method and stage between
    consecutive sizes that both finished the stage."""
    out = []
    families: dict[tuple, list[dict]] = {}
    for r in runs:
        families.setdefault((r["scale"], r["zones"], r["method"]), []).append(r)
    for (scale, zones, method), rs in families.items():
        rs = sorted((r for r in rs if r["cells"]), key=lambda r: r["cells"])
        for a, b in zip(rs[:-1], rs[1:], strict=False):
            for stage in STAGES:
                ta = a["stages"].get(stage, {}).get("cpu_s")
                tb = b["stages"].get(stage, {}).get("cpu_s")
                if not ta or not tb or ta < 0.05:  # below 50 ms the ratio is noise
                    continue
                out.append(
                    {
                        "scale": scale,
                        "zones": zones,
                        "method": method,
                        "stage": stage,
                        "cells": [a["cells"], b["cells"]],
                        "exponent": math.log(tb / ta) / math.log(b["cells"] / a["cells"]),
                    }
                )
    return out


def main(argv: list[str] | None = None) -> dict:
    from sarmission.planners import planner_names

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[300, 2500, 10000, 250000])
    ap.add_argument("--scales", nargs="+", choices=sorted(SCALES), default=["uav", "aircraft"])
    ap.add_argument("--zones", nargs="+", choices=["yes", "no"], default=["yes", "no"])
    ap.add_argument("--methods", nargs="+", help="planner names (default: every one)")
    ap.add_argument("--cap-s", type=float, default=300.0, help="wall time cap per run (s)")
    ap.add_argument("--mem-gb", type=float, default=8.0, help="address-space cap (GiB, 0: none)")
    ap.add_argument("--no-save", action="store_true", help="do not write bench/results/")
    ap.add_argument("--show", type=Path, help="print a saved results file's tables and stop")
    args = ap.parse_args(argv)
    if args.show:
        show(args.show)
        return json.loads(args.show.read_text())
    methods = args.methods or planner_names()
    stamp = dt.datetime.now(dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    prev = previous_results(stamp)
    prev_runs = {_key(r["case"], r["method"]): r for r in (prev or {}).get("runs", [])}
    runs = []
    print(_head())
    with tempfile.TemporaryDirectory() as folder:
        for size in args.sizes:
            for scale in args.scales:
                for zones in args.zones:
                    case = Case(size, scale, zones == "yes")
                    scenario = case.write(Path(folder))
                    cells = searchable_cells(scenario)
                    for method in methods:
                        r = run_one(scenario, method, args.cap_s, args.mem_gb)
                        r.update(case=case.name, scale=scale, zones=zones, size=size)
                        r["cells"] = r["cells"] or cells
                        runs.append(r)
                        print(_row(r, prev_runs.get(_key(case.name, method))), flush=True)
    exps = growth_exponents(runs)
    if exps:
        print("\ngrowth exponent of CPU time in cells (1.0 linear, ~1.1 n log n, 2.0 quadratic)")
        for e in exps:
            print(
                f"{e['scale']:8s} zones={e['zones']:3s} {e['method']:12s} {e['stage']:8s} "
                f"{e['cells'][0]:>7d} -> {e['cells'][1]:>7d}: {e['exponent']:5.2f}"
            )
    result = {
        "when_utc": stamp,
        "python": sys.version.split()[0],
        "cpus": os.cpu_count(),
        "cap_s": args.cap_s,
        "runs": runs,
        "growth": exps,
    }
    if not args.no_save:
        RESULTS.mkdir(exist_ok=True)
        path = RESULTS / f"pipeline-{stamp}.json"
        n = 1
        while path.exists():  # two runs started in the same second: both kept
            n += 1
            path = RESULTS / f"pipeline-{stamp}-{n}.json"
        path.write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
        print(f"\nwrote {path.relative_to(RESULTS.parent.parent)}")
    return result


def show(path: Path) -> None:
    """Print a saved results file: each run's CPU seconds per stage against the
    results file before it, then the peak resident set (MB) as each stage ended."""
    saved = json.loads(path.read_text())
    prev = previous_results(saved["when_utc"])
    prev_runs = {_key(r["case"], r["method"]): r for r in (prev or {}).get("runs", [])}
    if prev:
        print(f"vs prev: CPU s of this run / of pipeline-{prev['when_utc']}.json")
    print(_head())
    for r in saved["runs"]:
        print(_row(r, prev_runs.get(_key(r["case"], r["method"]))))
    print("\npeak resident set (MB) when each stage ended")
    print(f"{'case':22s} {'method':12s}" + "".join(f" {s[:8]:>8s}" for s in STAGES))
    for r in saved["runs"]:
        mb = [r["stages"].get(stage, {}).get("peak_rss_mb") for stage in STAGES]
        print(
            f"{r['case']:22s} {r['method']:12s}"
            + "".join(f" {'-' if m is None else format(m, '8.0f'):>8s}" for m in mb)
        )


def _head() -> str:
    head = f"{'case':22s} {'method':12s} {'cells':>7s} {'status':>6s} {'total s':>8s} {'cpu s':>8s}"
    return head + "".join(f" {s[:8]:>8s}" for s in STAGES) + f" {'peak MB':>8s} {'vs prev':>7s}"


def _row(r: dict, prev: dict | None) -> str:
    """One run: wall and CPU seconds in all, then each stage's CPU seconds."""
    total = sum(s["time_s"] for s in r["stages"].values())
    out = f"{r['case']:22s} {r['method']:12s} {r['cells'] or 0:>7d} {r['status']:>6s}"
    cpu = sum(s.get("cpu_s", 0.0) for s in r["stages"].values())
    out += f" {total:8.2f} {cpu:8.2f}"
    for stage in STAGES:
        t = r["stages"].get(stage, {}).get("cpu_s")
        out += f" {'-' if t is None else format(t, '8.2f'):>8s}"
    out += f" {r['peak_rss_mb']:8.0f}"
    if prev and prev.get("status") == "ok" and r["status"] == "ok":
        before = sum(s.get("cpu_s", s["time_s"]) for s in prev["stages"].values())
        out += f" {cpu / before if before else math.nan:7.2f}"
    else:
        out += f" {'':>7s}"
    if r["error"]:
        out += f"  {r['error'][:60]}"
    return out


if __name__ == "__main__":
    main()
