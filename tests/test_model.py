"""The paper's index J: hand-checked small grids, turn geometry, zone terms,
and the DP's step-by-step sum against score_route."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point
from sites import KM, V_SEARCH, V_TRANSIT, km_box, make_site

from sarmission.grid import build_grid
from sarmission.model import (
    TURN_OFFSET_OVER_RS,
    cost_model,
    route_cost,
    s_re_stg,
    s_re_turn,
    score_route,
    turn_areas,
)
from sarmission.types import (
    CellRoute,
    Weights,
)

R_S = 40 * KM


AIRPORT = (40 * KM, -60 * KM)  # 100 km south of cell (0, 0)'s centre


def score(site, cells):
    grid = build_grid(site)
    return grid, score_route(site, grid, CellRoute("hand", tuple(cells)))


# -- turn geometry, formula (5) ----------------------------------------------


def test_turn_areas_at_the_centre_are_the_two_corners():
    miss, research = turn_areas(0.0)
    assert miss == pytest.approx(1 - math.pi / 4, abs=1e-3)
    assert research == pytest.approx(1 - math.pi / 4, abs=1e-3)


def test_turn_offset_optimum_is_near_the_papers():
    """Our geometry puts the optimum of 5 S_m + S_d at l = 0.244 r_s, 0.02 r_s
    below the paper's 0.2634 r_s; the index is flat there (J(0.2634) is 1.1 %
    above the minimum), so the test holds the optimum to 0.035 r_s of the
    paper's and J(0.2634) to 1.5 % of the minimum."""
    offsets = np.round(np.arange(0.20, 0.31, 0.01), 2)
    cost = [5 * m + d for m, d in (turn_areas(float(x), 360) for x in offsets)]
    best = float(offsets[int(np.argmin(cost))])
    assert abs(best - TURN_OFFSET_OVER_RS) <= 0.035
    m, d = turn_areas(TURN_OFFSET_OVER_RS, 360)
    assert 5 * m + d <= 1.015 * min(cost)
    assert 5 * m + d < 0.4 * (6 * (1 - math.pi / 4))  # far better than turning at the centre


# -- formulas (6) and (7) ----------------------------------------------------


def test_zone_formulas_as_written():
    r = R_S
    assert s_re_stg(0.0, r) == 0.0
    assert s_re_stg(r, r) == 0.0
    assert s_re_stg(r / 2, r) == pytest.approx(math.sqrt(0.75) * 0.5 * r * r)
    assert s_re_stg(2 * r, r) == 0.0  # clipped to r_s
    assert s_re_turn(0.4 * r, r) == 0.0
    assert s_re_turn(r, r) == pytest.approx(math.pi / 4 * r * r)
    dh = r - 0.7 * r
    th = math.asin(dh / (math.sqrt(2) * r))
    expect = (math.pi / 4 - th) * r * r - (math.cos(th) * r - dh / math.sqrt(2)) * dh / math.sqrt(2)
    assert s_re_turn(0.7 * r, r) == pytest.approx(expect)


# -- hand-checked grids --------------------------------------------------------


def test_paper_weights_reproduce_its_check():
    site = make_site(km_box(300, 300, 700, 700), (200 * KM, 20 * KM))
    m = cost_model(site, build_grid(site))
    assert m.area_m2 == pytest.approx(160_000 * KM * KM)
    assert m.k1_per_m * 3475 * KM == pytest.approx(1.7375)
    assert m.k1_per_m * 3475 * KM + 5 * 0.0042 + 0.0554 == pytest.approx(1.8139)


def test_one_cell():
    site = make_site(km_box(0, 0, 80, 80), AIRPORT)
    _, s = score(site, [(0, 0)])
    k1 = 80 / 6400 / KM
    assert s.length_m == pytest.approx(200 * KM)
    assert s.J == pytest.approx(k1 * 200 * KM)  # = 2.5: all searched, nothing re-searched
    assert s.missed_area_m2 == pytest.approx(0, abs=1e-3)
    assert s.flight_time_s == pytest.approx(200 * KM / V_TRANSIT)


def test_two_cells_straight():
    site = make_site(km_box(0, 0, 160, 80), AIRPORT)
    _, s = score(site, [(0, 0), (1, 0)])
    home = math.hypot(80, 100) * KM
    k1 = 80 / 12800 / KM
    assert s.length_m == pytest.approx(100 * KM + 80 * KM + home)
    assert s.J == pytest.approx(k1 * (180 * KM + home))
    assert s.flight_time_s == pytest.approx((100 * KM + home) / V_TRANSIT + 80 * KM / V_SEARCH)
    assert (s.n_turns, s.n_revisits, s.n_cells) == (0, 0, 2)


def test_two_by_two_with_two_turns():
    site = make_site(km_box(0, 0, 160, 160), AIRPORT)
    _, s = score(site, [(0, 0), (1, 0), (1, 1), (0, 1)])
    m, d = turn_areas(TURN_OFFSET_OVER_RS)
    sa = 25600 * KM * KM
    miss, research = 2 * m * R_S**2, 2 * d * R_S**2
    k1 = 80 * KM / sa
    assert s.length_m == pytest.approx(520 * KM)  # 100 out, 3 x 80, 180 home
    assert s.n_turns == 2
    assert s.missed_area_m2 == pytest.approx(miss)
    assert s.research_area_m2 == pytest.approx(research)
    assert s.J == pytest.approx(k1 * 520 * KM + 5 * miss / sa + research / sa)
    assert s.J == pytest.approx(s.j_length + s.j_missed + s.j_research)


def test_reversal_and_revisit_and_unvisited():
    site = make_site(km_box(0, 0, 160, 160), AIRPORT)
    _, s = score(site, [(0, 0), (1, 0), (0, 0)])
    sa = 25600 * KM * KM
    cell = 6400 * KM * KM
    assert s.research_area_m2 == pytest.approx(2 * cell)  # the U-turn cell + the revisit
    assert s.missed_area_m2 == pytest.approx(2 * cell)  # two cells never visited
    assert (s.n_reversals, s.n_revisits, s.n_unvisited) == (1, 1, 2)
    assert s.J == pytest.approx(80 * KM / sa * 360 * KM + 5 * 0.5 + 0.5)


def test_zone_area_is_excluded_not_missed():
    zone = km_box(140, 140, 150, 150)
    site = make_site(km_box(0, 0, 160, 160), AIRPORT, [zone])
    _, s = score(site, [(0, 0), (0, 1), (1, 1), (1, 0)])
    m, _ = turn_areas(TURN_OFFSET_OVER_RS)
    assert s.excluded_area_m2 == pytest.approx(100 * KM * KM)
    frac = (6400 - 100) / 6400  # the turn in (1, 1) scales with its free share
    assert s.missed_area_m2 == pytest.approx(m * R_S**2 * (1 + frac))
    assert s.area_m2 == pytest.approx(25600 * KM * KM)


def test_blocked_link_is_a_transit_with_formula_6():
    wall = km_box(75, 30, 85, 50)  # across the segment between the two centres
    site = make_site(km_box(0, 0, 160, 80), AIRPORT, [wall])
    grid, s = score(site, [(0, 0), (1, 0)])
    link = cost_model(site, grid).link((0, 0), (1, 0))
    assert not link.straight and link.adjacent
    assert link.detour_m == pytest.approx(10 * KM, abs=10)
    assert link.length_m == pytest.approx(2 * math.hypot(35, 10) * KM + 10 * KM, abs=20)
    assert s.research_area_m2 == pytest.approx(s_re_stg(link.detour_m, R_S))
    assert s.search_length_m == pytest.approx(link.length_m)
    assert s.n_jumps == 1


def test_weights_from_the_scenario():
    site = make_site(km_box(0, 0, 160, 80), AIRPORT)
    site = replace(site, scenario=replace(site.scenario, weights=Weights(1e-6, 2.0, 3.0)))
    _, s = score(site, [(0, 0)])
    sa = 12800 * KM * KM
    assert s.J == pytest.approx(1e-6 * 200 * KM + 2.0 * 6400 * KM * KM / sa)


# -- the DP's incremental sum equals score_route --------------------------------


def _zone_site():
    circle = Point(350 * KM, 550 * KM).buffer(60 * KM, quad_segs=32)
    wall = km_box(575, 410, 585, 430)  # blocks (3, 1)-(4, 1)
    return make_site(km_box(300, 300, 700, 700), (200 * KM, 20 * KM), [circle, wall])


ZONE_SITE = _zone_site()
ZONE_GRID = build_grid(ZONE_SITE)
CELLS = ZONE_GRID.searchable_cells()


def _walks():
    """Routes mixing neighbour moves (straight, turns, reversals), revisits and jumps."""
    step = st.sampled_from([(1, 0), (0, 1), (-1, 0), (0, -1), None])
    return st.tuples(st.sampled_from(CELLS), st.lists(step, min_size=0, max_size=40))


@settings(max_examples=50, deadline=None)
@given(_walks(), st.randoms(use_true_random=False))
def test_step_costs_sum_to_score_route(walk, rnd):
    start, steps = walk
    cells = [start]
    for d in steps:
        x, y = cells[-1]
        nxt = (x + d[0], y + d[1]) if d is not None else rnd.choice(CELLS)
        if ZONE_GRID.is_searchable(nxt) and nxt != cells[-1]:
            cells.append(nxt)
    s = score_route(ZONE_SITE, ZONE_GRID, CellRoute("walk", tuple(cells)))
    assert route_cost(ZONE_SITE, ZONE_GRID, tuple(cells)) == pytest.approx(
        s.J, rel=1e-12, abs=1e-12
    )
    assert s.searched_area_m2 + s.missed_area_m2 + s.excluded_area_m2 == pytest.approx(s.area_m2)
    assert s.length_m == pytest.approx(s.transit_length_m + s.search_length_m)
