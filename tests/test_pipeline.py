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
