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
