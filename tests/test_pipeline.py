"""plan_site's collector setting: raised while planning, put back after."""

from __future__ import annotations

import gc
from contextlib import contextmanager
from pathlib import Path

import pytest

from sarmission import pipeline
from sarmission.pipeline import plan_site
from sarmission.scenario import load_scenario, localize
from sarmission.stages import StageHooks

ROOT = Path(__file__).resolve().parents[1]


class _Thresholds(StageHooks):
    def __init__(self) -> None:
        self.seen: list[tuple[int, int, int]] = []

    @contextmanager
    def stage(self, name, method="", total=None):
        self.seen.append(gc.get_threshold())
        yield lambda n=1: None


def test_planning_runs_with_fewer_collections_and_restores_the_setting():
    site = localize(load_scenario(ROOT / "examples/paper_no_zones.toml"))
    before = gc.get_threshold()
    hooks = _Thresholds()
    plan = plan_site(site, ["track-line"], hooks=hooks)
    assert plan.results and hooks.seen
    assert all(t[0] >= pipeline._GC_THRESHOLD0 and t[1:] == before[1:] for t in hooks.seen)
    assert gc.get_threshold() == before


def test_the_setting_comes_back_when_planning_fails():
    before = gc.get_threshold()
    with pytest.raises(RuntimeError), pipeline._fewer_collections():
        assert gc.get_threshold()[0] >= pipeline._GC_THRESHOLD0
        raise RuntimeError("planning failed")
    assert gc.get_threshold() == before


def test_the_flown_figures_of_a_split_mission_count_every_sortie(tmp_path):
    # two sorties, each out from and home to the airport: the table's flown
    # km and time, the JSON and the map legend are the written missions', not
    # the planned path's (which has one transit out and one home)
    import dataclasses

    from shapely.geometry import LineString

    from sarmission.trackcheck import planned_xy

    site = localize(load_scenario(Path(__file__).parents[1] / "examples/uav_sitl.toml"))
    settings = dataclasses.replace(site.scenario.mission, split=True, max_items=80)
    site = dataclasses.replace(site, scenario=dataclasses.replace(site.scenario, mission=settings))
    plan = plan_site(site, ["lanes"])
    r = plan.results[0]
    assert len(r.missions) == 2
    sorties_m = sum(LineString(planned_xy(site, m)).length for m in r.missions)
    assert r.flown.length_m == pytest.approx(sorties_m, rel=1e-3)
    assert r.flown.length_m > 1.2 * r.path.length_m()
    row = pipeline.comparison_rows(plan)[0]
    assert row["flown_length_m"] == r.flown.length_m
    # every leg at 22 m/s (search and transit speeds alike)
    assert row["flown_flight_time_s"] == pytest.approx(sorties_m / 22.0, rel=1e-3)
    table = pipeline.format_table([row])
    assert f"{r.flown.length_m / 1000:.1f}" in table.splitlines()[2].split()
    legend = pipeline._metrics_legend(r)
    assert legend["flown length"] == f"{r.flown.length_m / 1000:.1f} km"
    assert legend["sorties"] == "2"


def test_the_recommendation_goes_to_a_mission_the_autopilot_flies_as_written():
    """bench_flown's gen13 (r_min 1.3 r_s at 25-30 m/s: a roll limit of
    1.5 degrees): the lanes route's written mission has the lower flown J,
    but no arc setting keeps its predicted track within the tolerance (it
    goes about twice as far off), so that flown J is not what its aircraft
    would fly. The recommendation, the bound line and ``--method best`` go
    to sweep, which keeps the bounds; the JSON row and a warning say why."""
    from bench.bench_flown import load
    from sarmission.pipeline import comparison_rows, format_bound, keep_best

    plan = plan_site(load("gen13", 30), ["sweep", "lanes"])
    by = {r.method: r for r in plan.results}
    assert by["lanes"].flown.J < by["sweep"].flown.J
    assert not by["lanes"].flies_as_written and by["sweep"].flies_as_written
    t = by["lanes"].tracking
    assert t.predicted_xtrack_m > t.tolerance_m
    assert plan.best() is by["sweep"]
    assert plan.lower_off_track() == [by["lanes"]]
    rows = {r["method"]: r for r in comparison_rows(plan)}
    for name, r in rows.items():
        assert r["flies_as_written"] is (
            r["predicted_xtrack_m"] <= r["track_tolerance_m"]
            and r["predicted_zone_clearance_m"] >= by[name].tracking.buffer_m
        )
    assert rows["lanes"]["flies_as_written"] is False
    line = format_bound(plan)
    assert line.startswith("best flown J: sweep (")
    assert f"lanes {by['lanes'].flown.J:.4f} lower but not flown as written" in line
    (warning,) = [w for w in plan.warnings() if w.startswith("method lanes:")]
    assert f"up to {t.predicted_xtrack_m:.0f} m off its mission" in warning
    assert "mission.track_tolerance_m" in warning and "\n" not in warning
    kept = keep_best(plan)
    assert [r.method for r in kept.results] == ["sweep"]
    assert "(flown J lanes " in format_bound(kept) and "not flown as written" in format_bound(kept)
