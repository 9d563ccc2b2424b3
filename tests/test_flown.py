import math

import numpy as np
import pytest
import shapely
from hypothesis import example, given, settings
from hypothesis import strategies as st
from shapely.affinity import rotate
from shapely.geometry import LineString, box

from sarmission.coverage import searchable_region, swept_region
from sarmission.flown import (
    flown_lower_bound,
    flown_score,
    lattice_spacing_m,
    score_lines,
    search_runs,
)
from sarmission.model import _visibility_runs, turn_areas
from sarmission.types import FlightPath, PathPoint, Phase
from tests.sites import KM, km_box, make_site

S, T, H = Phase.SEARCH, Phase.TRANSIT_OUT, Phase.TRANSIT_HOME


def _turned(xy, angle_deg):
    a = math.radians(angle_deg)
    c, s = math.cos(a), math.sin(a)
    xy = np.asarray(xy, dtype=float)
    return np.stack([xy[:, 0] * c - xy[:, 1] * s, xy[:, 0] * s + xy[:, 1] * c], axis=1)


def _site(area, r_s):
    return make_site(area, (area.bounds[0] - 3 * r_s, area.bounds[1] - 3 * r_s), r_s_m=r_s)


@settings(max_examples=25, deadline=None)
@given(
    r_s=st.floats(100.0, 5000.0),
    length_over_rs=st.floats(4.0, 60.0),
    half_width_over_rs=st.floats(1.0, 4.0),
    angle_deg=st.floats(0.0, 180.0),
)
# a slope near 5/14 against the lattice: a plain square lattice is 0.11 % off
@example(r_s=100.0, length_over_rs=10.5, half_width_over_rs=3.0, angle_deg=147.6875)
def test_one_straight_lane_over_a_strip_sweeps_its_analytic_area_once(
    r_s, length_over_rs, half_width_over_rs, angle_deg
):
    length, w = length_over_rs * r_s, half_width_over_rs * r_s
    strip = rotate(box(0.0, -w, length, w), angle_deg, origin=(0, 0))
    site = _site(strip, r_s)
    lane = _turned([(-2 * r_s, 0.0), (length + 2 * r_s, 0.0)], angle_deg)
    f = score_lines(site, [lane], length_m=10 * length)
    tol = 1e-3 * f.area_m2
    assert f.covered_area_m2 == pytest.approx(2 * r_s * length, abs=tol)
    assert f.missed_area_m2 == pytest.approx(2 * (w - r_s) * length, abs=tol)
    assert f.research_area_m2 == 0.0  # a straight line never comes back over a point
    assert f.J == pytest.approx(
        f.j_length + 5 * f.missed_area_m2 / f.area_m2, rel=1e-12
    )  # k2 = 5, k3 = 1, k1 = 2 r_s / S_A
    assert f.j_length == pytest.approx(2 * r_s / f.area_m2 * 10 * length, rel=1e-12)


@settings(max_examples=15, deadline=None)
@given(
    r_s=st.floats(200.0, 3000.0),
    gap_over_rs=st.floats(0.3, 1.8),
    angle_deg=st.floats(0.0, 90.0),
)
def test_a_u_turn_narrower_than_two_sweep_radii_counts_its_overlap_once(
    r_s, gap_over_rs, angle_deg
):
    d = gap_over_rs * r_s  # lane spacing < 2 r_s: the bands overlap
    length = 30 * r_s
    arc = [
        (length + 0.5 * d * math.sin(t), 0.5 * d - 0.5 * d * math.cos(t))
        for t in np.linspace(0.0, math.pi, 65)
    ]
    xy = _turned([(0.0, 0.0), *arc, (0.0, d)], angle_deg)
    area = rotate(box(-4 * r_s, -4 * r_s, length + 4 * r_s, d + 4 * r_s), angle_deg, origin=(0, 0))
    site = _site(area, r_s)
    f = score_lines(site, [xy], length_m=1.0)
    tol = 1e-3 * f.area_m2
    # swept: the union of the sensor discs along the path, the overlap once
    exact = LineString(xy).buffer(r_s, quad_segs=256).area
    assert f.covered_area_m2 == pytest.approx(exact, abs=tol)
    # re-searched: the band both lanes see (width 2 r_s - d), except near the
    # turn, where the aircraft never flies out of range of it (at most 2 r_s
    # of the band), plus the lenses beyond the lane starts (inside the band)
    band = (2 * r_s - d) * length
    assert band - (2 * r_s - d) * 2 * r_s - tol <= f.research_area_m2
    assert f.research_area_m2 <= band + (2 * r_s - d) * r_s + tol
    assert f.covered_area_m2 + f.missed_area_m2 == pytest.approx(f.searchable_area_m2)


@pytest.mark.parametrize("angle_deg", [0.0, 17.0, 45.0])
def test_two_crossing_lanes_count_the_crossing_square_once(angle_deg):
    r_s, side = 1000.0, 40_000.0
    area = rotate(box(-side / 2, -side / 2, side / 2, side / 2), angle_deg, origin=(0, 0))
    site = _site(area, r_s)
    far = side
    # one SEARCH run: east over the area, a loop far outside it, then north
    xy = _turned(
        [(-far, 0.0), (far, 0.0), (far, -far), (0.0, -far), (0.0, far)],
        angle_deg,
    )
    f = score_lines(site, [xy], length_m=1.0)
    tol = 1e-3 * f.area_m2
    assert f.research_area_m2 == pytest.approx((2 * r_s) ** 2, abs=tol)
    assert f.covered_area_m2 == pytest.approx(2 * (2 * r_s * side) - (2 * r_s) ** 2, abs=tol)
    # the same two lanes as separate sorties: the same answer
    g = score_lines(site, [xy[:2], xy[3:]], length_m=1.0)
    assert g.research_area_m2 == pytest.approx(f.research_area_m2, rel=1e-9)
    assert g.covered_area_m2 == pytest.approx(f.covered_area_m2, rel=1e-9)


@settings(max_examples=12, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    n=st.integers(2, 12),
    r_s=st.floats(300.0, 3000.0),
)
def test_swept_area_of_a_random_polyline_matches_shapely_within_a_thousandth(seed, n, r_s):
    rng = np.random.default_rng(seed)
    area = km_box(0, 0, 30, 20).difference(shapely.Point(15 * KM, 10 * KM).buffer(4 * KM))
    site = make_site(area, (-5 * KM, -5 * KM), keep_outs=(), r_s_m=r_s)
    xy = rng.uniform([-2 * KM, -2 * KM], [32 * KM, 22 * KM], size=(n, 2))
    f = score_lines(site, [xy], length_m=1.0)
    exact = LineString(xy).buffer(r_s, quad_segs=128).intersection(area).area
    assert f.covered_area_m2 == pytest.approx(exact, abs=1e-3 * f.area_m2)


@settings(max_examples=12, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    sorties=st.lists(st.integers(2, 10), min_size=1, max_size=3),
    r_s=st.floats(300.0, 3000.0),
)
def test_covered_area_of_sorties_around_a_keep_out_matches_the_exact_coverage(seed, sorties, r_s):
    # the pipeline's only coverage measure against coverage.py's exact one: the
    # same search legs (one per sortie), the same keep-out cut from the water
    rng = np.random.default_rng(seed)
    area = km_box(0, 0, 30, 20)
    zone = shapely.Point(12 * KM, 9 * KM).buffer(5 * KM)
    site = make_site(area, (-5 * KM, -5 * KM), keep_outs=(zone,), r_s_m=r_s)
    lines = [rng.uniform([-2 * KM, -2 * KM], [32 * KM, 22 * KM], size=(n, 2)) for n in sorties]
    f = score_lines(site, lines, length_m=1.0)
    exact = swept_region(site, [LineString(xy) for xy in lines])
    assert f.covered_area_m2 == pytest.approx(exact.area, abs=1e-3 * f.area_m2)
    # one measure: what is not covered is missed, to rounding
    assert f.covered_area_m2 + f.missed_area_m2 == pytest.approx(f.searchable_area_m2, rel=1e-12)
    assert f.coverage_rate == pytest.approx(1.0 - f.missed_area_m2 / f.searchable_area_m2)


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(3, 30))
def test_pass_counts_agree_with_an_independent_interval_count(seed, n):
    # model._visibility_runs counts, per point, the separate time intervals a
    # disc flown along a polyline covers it: the same definition, other code
    rng = np.random.default_rng(seed)
    r_s = 1500.0
    area = km_box(0, 0, 20, 20)
    site = make_site(area, (-5 * KM, -5 * KM), r_s_m=r_s)
    xy = rng.uniform(-1 * KM, 21 * KM, size=(n, 2))
    f = score_lines(site, [xy], length_m=1.0)
    raster = f.raster
    inside = raster.passes >= 0
    pick = np.zeros(inside.size, dtype=bool)
    pick[rng.choice(np.flatnonzero(inside.ravel()), 2000, replace=False)] = True
    pick = pick.reshape(inside.shape)
    pts = raster.points_xy(pick)
    keep = np.concatenate([[True], np.hypot(*np.diff(xy, axis=0).T) > 0])
    expected = _visibility_runs(xy[keep], pts, r_s)
    assert np.array_equal(raster.passes[pick], expected)


def test_lattice_spacing_adapts_to_area_and_sensor_radius():
    assert lattice_spacing_m(1e12, 1000.0) == pytest.approx(1000.0 / 3)
    small = lattice_spacing_m(16e6, 150.0)
    assert small < 150.0 / 3 and (16e6 / small**2) == pytest.approx(250_000)


def test_flown_score_of_a_path_takes_its_whole_length_and_only_its_search_runs():
    r_s = 1000.0
    site = _site(km_box(0, 0, 20, 4), r_s)
    pts = [(-5e3, 0, T), (0, 1e3, S), (20e3, 1e3, S), (20e3, 3e3, S), (0, 3e3, S), (-5e3, 0, H)]
    path = FlightPath(tuple(PathPoint(x, y, p) for x, y, p in pts), 500.0)
    f = flown_score(site, path)
    assert f.length_m == pytest.approx(path.length_m())
    assert f.search_length_m == pytest.approx(42e3)
    assert len(search_runs(path)) == 1
    # transit legs do not count as seen
    assert f.coverage_rate > 0.97
    # each sharp 90 degree corner loses and regains the ground just inside it:
    # the paper's turn re-search, formula (5) with no waypoint offset
    assert f.research_area_m2 == pytest.approx(
        2 * turn_areas(0.0)[1] * r_s**2, abs=1e-3 * f.area_m2
    )


def test_lower_bound_is_below_an_ideal_boustrophedon_and_counts_the_airport_legs():
    r_s = 1000.0
    area = km_box(0, 0, 20, 20)
    near = make_site(area, (10 * KM, 10 * KM), r_s_m=r_s)
    far = make_site(area, (-50 * KM, 10 * KM), r_s_m=r_s)
    b_near, b_far = flown_lower_bound(near), flown_lower_bound(far)
    k1 = 2 * r_s / area.area
    assert b_far - b_near == pytest.approx(k1 * 2 * (50 * KM - r_s), rel=1e-9)
    lanes = []
    for k in range(10):
        y = (2 * k + 1) * r_s
        lanes += [(r_s, y), (19 * r_s, y)] if k % 2 == 0 else [(19 * r_s, y), (r_s, y)]
    xy = np.array(lanes)
    length = float(np.hypot(*np.diff(xy, axis=0).T).sum())
    f = score_lines(near, [xy], length_m=length)
    assert b_near <= f.J
    assert searchable_region(near).area == pytest.approx(area.area)


def test_at_the_coarsest_spacing_areas_stay_within_a_thousandth_of_the_area():
    # 200 x 200 km at r_s = 1 km: the spacing is capped at r_s / 3, the lattice
    # coarsest relative to the swath; lanes 1.7 r_s apart overlap by 0.3 r_s
    r_s = 1000.0
    area = km_box(0, 0, 200, 200)
    site = make_site(area, (-5 * KM, -5 * KM), r_s_m=r_s)
    assert lattice_spacing_m(area.area, r_s) == pytest.approx(r_s / 3)
    pts = []
    for k in range(30):
        y = 10 * KM + k * 1.7 * r_s
        pts += [(5 * KM, y), (195 * KM, y)] if k % 2 == 0 else [(195 * KM, y), (5 * KM, y)]
    xy = _turned(np.array(pts) - 100 * KM, 7.0) + 100 * KM
    f = score_lines(site, [xy], length_m=1.0)
    exact = LineString(xy).buffer(r_s, quad_segs=128).intersection(area).area
    assert f.covered_area_m2 == pytest.approx(exact, abs=1e-3 * f.area_m2)
    # 29 overlaps of 0.3 r_s along 190 km lanes, less what the joining legs
    # keep in view near the lane ends (at most 2 r_s of each band)
    band = 0.3 * r_s
    assert 29 * band * (190 * KM - 4 * r_s) - 1e-3 * f.area_m2 <= f.research_area_m2
    assert f.research_area_m2 <= 29 * band * 190 * KM + 1e-3 * f.area_m2


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 40), h=st.floats(20.0, 400.0))
def test_the_compiled_row_count_is_the_plain_one_and_a_brute_force_count(seed, n, h):
    """Per lattice point, the pieces within r (points where a = b) counted by
    the compiled kernel, by the same code as plain Python, and by putting
    every point of the lattice to the exact distance test: all three equal
    (but at distance r itself, to rounding)."""
    from sarmission.flown import _count_rows, row_shifts
    from sarmission.tracking import compiled

    rng = np.random.default_rng(seed)
    r = 500.0
    nu, nv = int(6000 / h) + 1, int(5000 / h) + 1
    u0, v0 = -300.0, 200.0
    shift = row_shifts(nv)
    a = rng.uniform(-800.0, 6500.0, size=(n, 2))
    b = np.where(rng.random((n, 1)) < 0.2, a, a + rng.uniform(-1500.0, 1500.0, size=(n, 2)))
    a[0] = (2000.0, 2500.0)
    b[0] = a[0] + [1000.0, 0.0]  # along the rows
    lo, hi = np.minimum(a, b) - r, np.maximum(a, b) + r
    i_lo = np.floor((lo[:, 0] - u0) / h).astype(np.int64) - 1
    j_lo = np.floor((lo[:, 1] - v0) / h - 0.5).astype(np.int64) + 1
    i_n = np.floor((hi[:, 0] - u0) / h).astype(np.int64) - i_lo + 1
    j_n = np.floor((hi[:, 1] - v0) / h - 0.5).astype(np.int64) - j_lo + 1
    args = (r, 1e-6, u0, v0, h, nu, nv, shift, np.int32(1), i_lo, i_n, j_lo, j_n)
    fast = np.zeros(nu * nv, np.int32)
    compiled(_count_rows)(fast, a, b, *args)
    plain = np.zeros(nu * nv, np.int32)
    _count_rows(plain, a, b, *args)
    ii, jj = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    pu = u0 + (ii + shift[jj]) * h
    pv = v0 + (jj + 0.5) * h
    # a point at r itself (a row exactly r beside a piece along the rows) is
    # counted or not by rounding: brute force brackets it
    inner = np.zeros((nu, nv), np.int32)
    outer = np.zeros((nu, nv), np.int32)
    for (au, av), (bu, bv) in zip(a, b, strict=True):
        du, dv = bu - au, bv - av
        t = np.clip(((pu - au) * du + (pv - av) * dv) / max(du * du + dv * dv, 1e-300), 0, 1)
        d2 = (pu - au - t * du) ** 2 + (pv - av - t * dv) ** 2
        inner += (d2 < r * r * (1.0 - 1e-9)).astype(np.int32)
        outer += (d2 <= r * r * (1.0 + 1e-9)).astype(np.int32)
    assert np.array_equal(fast, plain)
    assert (inner <= fast.reshape(nu, nv)).all() and (fast.reshape(nu, nv) <= outer).all()
    assert inner.any()
