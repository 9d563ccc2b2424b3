"""The paper's DP planners: coverage, start cell, moves, J bookkeeping."""

from __future__ import annotations

import math

import pytest
from shapely.geometry import Point, Polygon
from sites import KM, km_box, make_site

from sarmission.grid import build_grid
from sarmission.model import score_route
from sarmission.planners import get_planner
from sarmission.planners.dp import ClassicDP, PaperDP, nearest_cell

PAPER_AIRPORT = (200 * KM, 20 * KM)
SITES = {
    "paper-5x5": make_site(km_box(300, 300, 700, 700), PAPER_AIRPORT),
    "paper-zones": make_site(
        km_box(300, 300, 700, 700),
        PAPER_AIRPORT,
        [
            Point(350 * KM, 550 * KM).buffer(60 * KM, quad_segs=32),
            km_box(575, 410, 585, 430),  # blocks (3, 1)-(4, 1)
        ],
    ),
    # a wall from the south edge to the north edge: two halves joined only by transit
    "split": make_site(km_box(0, 0, 480, 320), (-50 * KM, 160 * KM), [km_box(235, -50, 245, 370)]),
    "triangle": make_site(Polygon([(0, 0), (800 * KM, 0), (0, 700 * KM)]), (-50 * KM, -50 * KM)),
    "one-cell": make_site(km_box(0, 0, 80, 80), (40 * KM, -60 * KM)),
    "strip": make_site(km_box(0, 0, 560, 80), (600 * KM, 40 * KM)),
}
PLANNERS = [PaperDP, ClassicDP]


def _check_route(site, grid, route):
    cells = route.cells
    assert set(cells) == set(grid.searchable_cells())
    assert cells[0] == nearest_cell(site, grid)
    seen = {cells[0]}
    for a, b in zip(cells[:-1], cells[1:], strict=True):
        if b not in grid.neighbors(a):
            # a transit jump: only from a dead end, to a nearest unvisited cell
            assert all(n in seen for n in grid.neighbors(a)), (a, b)
            assert b not in seen
            ax, ay = grid.center(a)
            unvisited = [c for c in grid.searchable_cells() if c not in seen]
            nearest = min(math.dist((ax, ay), grid.center(c)) for c in unvisited)
            assert math.dist((ax, ay), grid.center(b)) == pytest.approx(nearest)
        seen.add(b)


@pytest.mark.parametrize("name", sorted(SITES))
@pytest.mark.parametrize("planner", PLANNERS, ids=lambda p: p.name)
def test_covers_every_cell_from_the_nearest(name, planner):
    site = SITES[name]
    grid = build_grid(site)
    route, j = planner().plan_with_cost(site, grid)
    assert route.method == planner.name and route.notes == ""
    _check_route(site, grid, route)
    s = score_route(site, grid, route)
    assert s.n_unvisited == 0
    assert j == pytest.approx(s.J, rel=1e-12)  # the DP's own sum is score_route's J


def test_split_site_needs_a_transit():
    site = SITES["split"]
    grid = build_grid(site)
    assert any(frozenset(((2, j), (3, j))) in grid.blocked for j in range(grid.ny))
    s = score_route(site, grid, PaperDP().plan(site, grid))
    assert s.n_jumps >= 1 and s.n_unvisited == 0


def test_paper_dp_no_worse_than_classic_on_the_paper_grid():
    site = SITES["paper-5x5"]
    grid = build_grid(site)
    paper = score_route(site, grid, PaperDP().plan(site, grid))
    classic = score_route(site, grid, ClassicDP().plan(site, grid))
    assert paper.J <= classic.J + 1e-12
    assert paper.n_revisits == 0


def test_step_cap_still_covers():
    site = SITES["paper-zones"]
    grid = build_grid(site)
    route, j = PaperDP(max_steps=3).plan_with_cost(site, grid)
    assert "max_steps" in route.notes and math.isnan(j)
    assert set(route.cells) == set(grid.searchable_cells())


def test_small_state_cap_still_covers():
    site = SITES["triangle"]
    grid = build_grid(site)
    route = PaperDP(max_states=2).plan(site, grid)
    _check_route(site, grid, route)


def test_registered():
    assert isinstance(get_planner("paper-dp"), PaperDP)
    assert isinstance(get_planner("classic-dp"), ClassicDP)


def test_packed_visited_sets_and_nearest_unvisited():
    import numpy as np

    from sarmission.planners.dp import _DP, _mark, _test

    site = SITES["triangle"]
    grid = build_grid(site)
    dp = _DP(site, grid, True, 256, 2, None)
    n = len(dp.net.cells)
    rng = np.random.default_rng(1)
    dense = rng.random((5, n)) < 0.4
    vis = np.zeros((5, (n + 7) // 8), dtype=np.uint8)
    for cell in range(n):
        rows = np.nonzero(dense[:, cell])[0]
        sub = vis[rows]
        _mark(sub, np.full(len(rows), cell))
        vis[rows] = sub
    cells = np.arange(n)
    for r in range(5):
        assert np.array_equal(_test(vis, np.full(n, r), cells), dense[r])
    at = rng.integers(0, n, 5)
    got = dp._nearest_unvisited(at, vis)
    for r in range(5):
        d = [
            math.dist(dp.net.centres[at[r]], dp.net.centres[c]) if not dense[r, c] else math.inf
            for c in range(n)
        ]
        assert d[got[r]] == pytest.approx(min(d))
