"""The command line as a user meets it: exit codes, one-line errors, files written."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from cli.main import main

ROOT = Path(__file__).resolve().parents[1]
NO_ZONES = ROOT / "examples" / "paper_no_zones.toml"
PAPER = ROOT / "examples" / "paper_section4.toml"

BASE = """
name = "cli-test"
[frame]
origin = { lat_deg = 13.0, lon_deg = 116.5 }
origin_xy_km = [500, 500]
[airport]
xy_km = [200, 20]
[area]
xy_km = AREA
[aircraft]
sensor_radius_km = RS
min_turn_radius_km = 3
search_speed_kmh = 350
transit_speed_kmh = 450
search_altitude_m = 400
"""
SQUARE = "[[300, 300], [700, 300], [700, 700], [300, 700]]"


def scenario_text(area: str = SQUARE, rs: str = "40", extra: str = "") -> str:
    return BASE.replace("AREA", area).replace("RS", rs) + extra


def run_cli(args, capsys):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_json_comparison_has_the_keys_other_tools_read(capsys):
    code, out, err = run_cli(
        ["plan", NO_ZONES, "--method", "square,trapezoidal,paper-dp", "--json"], capsys
    )
    assert code == 0, err
    rows = json.loads(out)
    assert [r["method"] for r in rows] == ["square", "trapezoidal", "paper-dp"]
    for row in rows:
        for key in (
            "method",
            "length_m",
            "flight_time_s",
            "missed_rate",
            "research_rate",
            "J",
            "plan_time_s",
            "flown_J",
            "flown_missed_rate",
            "flown_research_rate",
            "flown_J_bound",
        ):
            assert key in row
        assert row["length_m"] > 0 and row["flight_time_s"] > 0 and row["J"] > 0
        assert 0 < row["flown_J_bound"] <= row["flown_J"]
        # no zone in the area: cover % and missed % are of the same water, one measure
        assert 0.9 < row["path_coverage_rate"] < 1.0
        assert row["path_coverage_rate"] + row["flown_missed_rate"] == pytest.approx(1.0, abs=1e-12)
        # search effectiveness: uniform POC, lanes 2 r_s apart, so POS ~ 1 - 1/e
        assert 0.55 < row["pos"] < 0.7 and 0.55 < row["pod_mean"] < 0.7
        assert 0 < row["time_to_pos50_s"] < row["time_to_pos90_s"] < row["path_flight_time_s"]
    assert len({r["flown_J_bound"] for r in rows}) == 1  # one scenario, one bound


def test_bad_search_values_are_one_line_and_exit_2(tmp_path, capsys):
    text = Path(NO_ZONES).read_text() + "\n[search]\ntrack_spacing_furlong = 3\n"
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    code, out, err = run_cli(["plan", bad, "--method", "square"], capsys)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "search.track_spacing_furlong: unknown unit 'furlong'" in err


def test_table_names_the_best_method(capsys):
    code, out, _ = run_cli(["plan", NO_ZONES, "--method", "square,paper-dp"], capsys)
    assert code == 0
    assert "square" in out and "paper-dp" in out and "best flown J:" in out
    assert "lower bound on flown J" in out


def test_out_writes_every_file_for_one_method(tmp_path, capsys):
    code, out, err = run_cli(
        ["plan", PAPER, "--method", "paper-dp", "--out", tmp_path / "o"], capsys
    )
    assert code == 0, err
    names = sorted(p.name for p in (tmp_path / "o").iterdir() if p.name != ".sarmission")
    assert names == sorted(
        [
            "mission.plan",
            "mission.waypoints",
            "mission.fence.waypoints",
            "mission.parm",
            "mission.params",
            "mission.geojson",
            "mission.kml",
            "mission.png",
        ]
    )
    plan = json.loads((tmp_path / "o" / "mission.plan").read_text())
    assert plan["fileType"] == "Plan" and plan["mission"]["items"]
    assert (tmp_path / "o" / "mission.waypoints").read_text().startswith("QGC WPL 110\n")


def test_out_with_several_methods_writes_a_folder_each_and_the_comparison(tmp_path, capsys):
    code, _, err = run_cli(
        ["plan", NO_ZONES, "--method", "square,trapezoidal", "--out", tmp_path], capsys
    )
    assert code == 0, err
    for method in ("square", "trapezoidal"):
        assert (tmp_path / method / "mission.plan").is_file()
    assert (tmp_path / "comparison.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = json.loads((tmp_path / "comparison.json").read_text())
    assert {r["method"] for r in rows} == {"square", "trapezoidal"}


def test_recommended_flown_j_recomputed_from_the_written_plan_equals_the_json(tmp_path, capsys):
    from sarmission.flown import mission_flown_score
    from sarmission.readers import read_plan
    from sarmission.scenario import load_scenario, localize

    code, out, err = run_cli(
        ["plan", PAPER, "--method", "trapezoidal,paper-dp,optimised", "--out", tmp_path], capsys
    )
    assert code == 0, err
    rows = json.loads((tmp_path / "comparison.json").read_text())
    best = min(rows, key=lambda r: r["flown_J"])
    assert f"best flown J: {best['method']} ({best['flown_J']:.4f})" in out
    site = localize(load_scenario(PAPER))
    for row in rows:
        mission = read_plan(tmp_path / row["method"] / "mission.plan")
        again = mission_flown_score(site, [mission])
        assert again.J == pytest.approx(row["flown_J"], abs=1e-6)
        assert again.missed_rate == pytest.approx(row["flown_missed_rate"], abs=1e-6)
        assert again.research_rate == pytest.approx(row["flown_research_rate"], abs=1e-6)


BAD_INPUTS = {
    "missing field": (
        scenario_text().replace("search_altitude_m = 400\n", ""),
        "aircraft.search_altitude",
    ),
    "self-intersecting area": (
        scenario_text(area="[[300, 300], [700, 700], [700, 300], [300, 700]]"),
        "area",
    ),
    "empty area": (scenario_text(area="[[300, 300], [700, 300], [500, 300]]"), "area"),
    "zero radius": (scenario_text(rs="0"), "aircraft.sensor_radius"),
    "negative radius": (scenario_text(rs="-4"), "aircraft.sensor_radius"),
    "zone over the airport": (
        scenario_text(
            extra='[[zones]]\nkind = "circle"\ncenter_xy_km = [200, 30]\nradius_km = 20\n'
        ),
        "zones[0]",
    ),
    "area beyond the projection": (
        scenario_text(area="[[300, 300], [4700, 300], [4700, 4700], [300, 4700]]"),
        "area",
    ),
    "unknown unit": (
        scenario_text().replace("search_speed_kmh", "search_speed_mph"),
        "search_speed",
    ),
    "unknown key": (scenario_text(extra="[mission]\nfirmwear = 'px4'\n"), "mission.firmwear"),
    "runway heading not a number": (
        scenario_text().replace(
            "xy_km = [200, 20]\n", 'xy_km = [200, 20]\nrunway_heading_deg = "27L"\n'
        ),
        "airport.runway_heading_deg",
    ),
    "runway heading of a full turn": (
        scenario_text().replace(
            "xy_km = [200, 20]\n", "xy_km = [200, 20]\nrunway_heading_deg = 360\n"
        ),
        "airport.runway_heading_deg",
    ),
    "slope steeper than the airframe flies": (
        scenario_text(extra="[mission]\napproach_slope_deg = 8\n"),
        "mission.approach_slope_deg",
    ),
    "negative fence tolerance": (
        scenario_text(extra="[mission]\nfence_tolerance_m = -1\n"),
        "mission.fence_tolerance_m",
    ),
    "negative fence tolerance share": (
        scenario_text(extra="[mission]\nfence_tolerance_fraction = -0.001\n"),
        "mission.fence_tolerance_fraction",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_INPUTS))
def test_bad_input_is_one_line_exit_2_and_writes_nothing(case, tmp_path, capsys):
    text, field = BAD_INPUTS[case]
    scenario = tmp_path / "s.toml"
    scenario.write_text(text)
    out_dir = tmp_path / "out"
    code, out, err = run_cli(["plan", scenario, "--out", out_dir], capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("sarmission: error: ") and field in lines[0], lines[0]
    assert "Traceback" not in err and out == ""
    assert not out_dir.exists() or not any(out_dir.iterdir())


def test_out_that_is_a_file_is_refused_before_planning(tmp_path, capsys):
    target = tmp_path / "taken"
    target.write_text("keep me")
    code, _, err = run_cli(["plan", NO_ZONES, "--out", target], capsys)
    assert code == 2 and "--out" in err
    assert target.read_text() == "keep me"


def test_unknown_method_names_the_choices(capsys):
    code, _, err = run_cli(["plan", NO_ZONES, "--method", "spiral"], capsys)
    assert code == 2 and "--method" in err and "paper-dp" in err


def test_console_script_runs_as_installed():
    proc = subprocess.run(
        [sys.executable, "-m", "cli.main", "plan", str(NO_ZONES), "--method", "square", "--json"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)[0]["method"] == "square"


ENCLOSURE = "".join(
    f'[[zones]]\nkind = "rectangle"\nname = "{name}"\ncenter_xy_km = [{x}, {y}]\n'
    f"length_km = 120\nwidth_km = 10\nangle_deg = {angle}\n"
    for name, x, y, angle in (
        ("south", 500, 450, 0),
        ("north", 500, 550, 0),
        ("west", 450, 500, 90),
        ("east", 550, 500, 90),
    )
)

INFEASIBLE = {
    "cells enclosed by zones": (scenario_text(extra=ENCLOSURE), "enclosed by no-fly zones"),
    "turn radius too large for the area": (
        scenario_text().replace("min_turn_radius_km = 3", "min_turn_radius_km = 300"),
        "turn",
    ),
    "mission over the item limit": (
        scenario_text(rs="10", extra="[mission]\nmax_items = 40\n"),
        "40",
    ),
    # the zone just ahead of the northern lane's end: no predicted track keeps
    # the default 30 m buffer
    "predicted track inside the zone buffer": (
        (ROOT / "examples" / "uav_sitl.toml")
        .read_text()
        .replace("center_xy_m = [1350, 1760]", "center_xy_m = [1350, 1529]")
        .replace("radius_m = 200", "radius_m = 150"),
        "mission.zone_buffer_m: ",
    ),
}


@pytest.mark.parametrize("case", sorted(INFEASIBLE))
def test_infeasible_plan_is_one_line_exit_2_and_writes_nothing(case, tmp_path, capsys):
    text, needle = INFEASIBLE[case]
    scenario = tmp_path / "s.toml"
    scenario.write_text(text)
    out_dir = tmp_path / "out"
    code, out, err = run_cli(
        ["plan", scenario, "--method", "trapezoidal", "--out", out_dir], capsys
    )
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sarmission: error: "), err
    assert needle in lines[0], lines[0]
    assert not out_dir.exists() or not any(out_dir.iterdir())


def test_an_area_too_fine_to_grid_is_refused_before_any_work(tmp_path, capsys):
    # a 1 m sensor radius over 400 x 400 km: 200,000 x 200,000 cells
    scenario = tmp_path / "fine.toml"
    scenario.write_text(scenario_text(rs="0.001"))
    code, out, err = run_cli(["plan", scenario, "--out", tmp_path / "out"], capsys)
    assert code == 2
    assert out == ""
    line = err.strip()
    assert "\n" not in line
    assert "aircraft.sensor_radius" in line
    assert "400 x 400 km" in line and "40,000,000,000 cells" in line
    assert "at least 100 m" in line
    assert not (tmp_path / "out").exists()


def test_a_path_planner_row_has_no_grid_j_null_in_json_and_dash_in_the_table(capsys):
    code, out, err = run_cli(["plan", NO_ZONES, "--method", "paper-dp,sweep", "--json"], capsys)
    assert code == 0, err
    dp, sweep = json.loads(out)
    assert (dp["kind"], sweep["kind"]) == ("cells", "path")
    assert isinstance(dp["J"], float) and sweep["J"] is None and sweep["length_m"] is None
    assert sweep["flown_J"] > 0 and sweep["path_length_m"] > 0
    code, out, err = run_cli(["plan", NO_ZONES, "--method", "paper-dp,sweep"], capsys)
    assert code == 0, err
    row = next(line for line in out.splitlines() if line.startswith("sweep"))
    flown_j, grid_j = row.split()[1:3]
    assert float(flown_j) == pytest.approx(sweep["flown_J"], abs=1e-4) and grid_j == "-"


def test_plan_by_default_writes_the_lower_flown_j_of_sweep_and_optimised(tmp_path, capsys):
    # no --method: our two planners through the whole pipeline, the written
    # mission with the lower flown J kept, one mission in --out, and the line
    # under the table saying what it was chosen from
    from sarmission.pipeline import plan_scenario

    out_dir = tmp_path / "out"
    code, out, err = run_cli(["plan", PAPER, "--out", out_dir], capsys)
    assert code == 0, err
    both = {r.method: r.flown.J for r in plan_scenario(PAPER, "sweep,optimised").results}
    kept = min(both, key=both.get)
    other = next(m for m in both if m != kept)
    rows = [line.split() for line in out.splitlines() if line.split()[:1] in ([kept], [other])]
    assert [r[0] for r in rows] == [kept]  # one row, the kept method's
    assert float(rows[0][1]) == pytest.approx(both[kept], abs=5e-5)
    assert f"method best: {kept} kept (flown J {other} {both[other]:.4f})" in out
    assert (out_dir / "mission.plan").is_file() and not (out_dir / kept).exists()
    from pymavlink import mavwp

    loader = mavwp.MAVWPLoader()
    assert loader.load(str(out_dir / "mission.waypoints")) > 0
    assert json.loads((out_dir / "mission.plan").read_text())["fileType"] == "Plan"


def test_best_with_other_methods_is_one_line_exit_2(capsys):
    code, out, err = run_cli(["plan", NO_ZONES, "--method", "best,paper-dp"], capsys)
    assert code == 2 and out == ""
    assert err.strip().splitlines() == [
        "sarmission: error: --method: 'best' stands alone in 'best,paper-dp'; "
        "use --method best, or list the planners to compare"
    ]
