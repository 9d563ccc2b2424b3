import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from sarmission.dubins import Piece, Pose, dubins_paths, dubins_paths_many, shortest_dubins

coord = st.floats(-5000, 5000)
heading = st.floats(-math.pi, math.pi)
radius = st.floats(50, 2000)


@settings(max_examples=40, deadline=None)
@given(coord, coord, heading, coord, coord, heading, radius)
def test_every_word_reaches_the_end_pose(x0, y0, h0, x1, y1, h1, r):
    start, end = Pose(x0, y0, h0), Pose(x1, y1, h1)
    paths = dubins_paths(start, end, r)
    assert paths, "some Dubins word always exists"
    for p in paths:
        e = p.end_pose()
        assert math.hypot(e.x_m - x1, e.y_m - y1) < 1e-3
        assert abs(math.remainder(e.heading_rad - h1, 2 * math.pi)) < 1e-6
        assert p.length_m >= math.dist(start.xy, end.xy) - 1e-6
    assert [p.length_m for p in paths] == sorted(p.length_m for p in paths)


def test_straight_ahead_is_the_distance():
    p = shortest_dubins(Pose(0, 0, 0.3), Pose(1000 * math.cos(0.3), 1000 * math.sin(0.3), 0.3), 200)
    assert math.isclose(p.length_m, 1000, rel_tol=1e-9)


def test_u_turn_wider_than_the_turn_circle_is_two_quarter_arcs_and_a_straight():
    r, d = 100.0, 500.0  # lanes d apart, d > 2 r: half circle plus straight
    p = shortest_dubins(Pose(0, 0, 0), Pose(0, d, math.pi), r)
    assert p.word == "LSL"
    assert math.isclose(p.length_m, math.pi * r + (d - 2 * r), rel_tol=1e-9)


def test_u_turn_of_exactly_the_turn_diameter_is_a_half_circle():
    r = 150.0
    p = shortest_dubins(Pose(0, 0, 0), Pose(0, 2 * r, math.pi), r)
    assert math.isclose(p.length_m, math.pi * r, rel_tol=1e-9)


def test_u_turn_narrower_than_the_turn_circle_is_the_bulb():
    # lanes d < 2 r apart: R L R bulb, closed form for the symmetric case
    r, d = 400.0, 300.0
    p = shortest_dubins(Pose(0, 0, 0), Pose(0, d, math.pi), r)
    assert p.word == "RLR"
    # circle centres: right circles at (0, -r) and (0, d + r); middle circle
    # tangent to both: its centre at distance 2 r from each
    half = (d + 2 * r) / 2
    t = math.acos(half / (2 * r))  # first and last arc: centre line vs the y axis
    mid = math.pi + 2 * t
    assert math.isclose(p.length_m, r * (2 * t + mid), rel_tol=1e-9)


def test_turning_on_the_spot_is_a_full_circle():
    r = 120.0
    p = shortest_dubins(Pose(10, 20, 1.0), Pose(10, 20, 1.0 + 1e-12), r)
    assert p.length_m < 1e-6 or math.isclose(p.length_m, 2 * math.pi * r, rel_tol=1e-6)
    q = shortest_dubins(Pose(0, 0, 0), Pose(0, 0, math.pi / 2), r)
    # quarter turn back onto the start point: a loop, at least 3/2 pi r
    assert q.length_m >= 1.5 * math.pi * r - 1e-6


@settings(max_examples=60, deadline=None)
@given(coord, coord, heading, radius)
def test_a_pose_joined_to_itself_is_no_flight_not_a_circle(x, y, h, r):
    # whatever the heading, rounding must not turn "no turn" into a full circle
    p = Pose(x, y, h)
    assert shortest_dubins(p, p, r).length_m < 1e-6
    assert dubins_paths_many([(p, p)], r).paths()[0][0].length_m < 1e-6


def test_sample_is_on_the_path_and_dense():
    p = shortest_dubins(Pose(0, 0, 0), Pose(300, 400, 2.0), 150)
    pts = p.sample(10.0)
    gaps = [math.dist(a, b) for a, b in zip(pts[:-1], pts[1:], strict=True)]
    assert max(gaps) <= 10.0 + 1e-9
    assert math.dist(pts[-1], (300, 400)) < 1e-6


pose = st.builds(Pose, coord, coord, heading)
# poses on a lattice at right-angle headings: the ties between words that a
# grid of lanes makes (equal lengths, zero-length pieces) are where an order
# or a last bit would differ first
lattice = st.builds(
    Pose,
    st.integers(-6, 6).map(lambda k: 150.0 * k),
    st.integers(-6, 6).map(lambda k: 150.0 * k),
    st.integers(-4, 4).map(lambda k: k * math.pi / 2),
)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(pose | lattice, pose | lattice), min_size=1, max_size=12), radius)
def test_the_batch_gives_the_very_paths_pair_by_pair(pairs, r):
    batch = dubins_paths_many(pairs, r)
    assert batch.paths() == [dubins_paths(a, b, r) for a, b in pairs]
    number, sign, x, y, h, length = batch.pieces()
    flat = [p for paths in batch.paths() for path in paths for p in path.pieces()]
    owner = [
        k for k, path in enumerate(p for ps in batch.paths() for p in ps) for _ in path.pieces()
    ]
    order = np.lexsort((np.arange(len(number)), number))  # per word, pieces in flight order
    kinds = {1.0: "L", -1.0: "R", 0.0: "S"}
    got = [
        (int(number[i]), Piece(Pose(x[i], y[i], h[i]), kinds[sign[i]], length[i], r)) for i in order
    ]
    assert got == list(zip(owner, flat, strict=True))


def test_the_batch_of_no_pairs_is_empty():
    assert dubins_paths_many([], 100.0).paths() == []
