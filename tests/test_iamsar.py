"""The IAMSAR patterns against the manual's definitions: legs, turns, spacing."""

from __future__ import annotations

import math

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from sarmission.errors import ScenarioError
from sarmission.iamsar import (
    MAX_LEGS,
    creeping_line,
    expanding_square,
    expanding_square_legs_to_reach,
    parallel_track,
    sector_search,
    track_line,
    turn_angles_deg,
)

spacing = st.floats(100.0, 20_000.0)


def same_bearing(a: float, b: float) -> bool:
    return abs((a - b + 180.0) % 360.0 - 180.0) < 1e-6


bearing = st.floats(0.0, 359.0)
datum = st.tuples(st.floats(-1e5, 1e5), st.floats(-1e5, 1e5))


@settings(max_examples=25)
@given(datum, spacing, st.integers(1, 30), bearing, st.sampled_from(["right", "left"]))
def test_expanding_square_legs_grow_by_s_every_second_leg_with_90_degree_turns(d, s, n, b, turn):
    legs = expanding_square(d, s, n, b, turn)
    assert len(legs) == n
    assert legs[0].start == pytest.approx(d)
    assert same_bearing(legs[0].bearing_deg, b)
    for k, leg in enumerate(legs):
        assert leg.length_m == pytest.approx((k // 2 + 1) * s, rel=1e-9)
    sign = 1 if turn == "right" else -1
    for a in turn_angles_deg(legs):
        assert a == pytest.approx(sign * 90.0, abs=1e-6)
    for a, b2 in zip(legs, legs[1:], strict=False):
        assert math.dist(a.end, b2.start) < 1e-6


def test_expanding_square_tracks_are_s_apart_round_the_datum():
    legs = expanding_square((0.0, 0.0), 1.0, 9)  # first leg north
    xs = sorted({round(leg.start[0], 6) for leg in legs if abs(leg.end[0] - leg.start[0]) < 1e-9})
    assert xs == [-2.0, -1.0, 0.0, 1.0, 2.0]


@settings(max_examples=20)
@given(st.floats(500.0, 50_000.0), spacing)
@example(49_951.0, 100.0)  # 2001 legs: over the limit
def test_expanding_square_reach_covers_the_half_width(h, s):
    n = expanding_square_legs_to_reach(h, s)
    if n > MAX_LEGS:  # a box far too wide for the spacing: refused, naming the field
        with pytest.raises(ScenarioError, match="search.legs"):
            expanding_square((0.0, 0.0), s, n)
        return
    legs = expanding_square((0.0, 0.0), s, n)
    xs = [p for leg in legs for p in (leg.start[0], leg.end[0])]
    ys = [p for leg in legs for p in (leg.start[1], leg.end[1])]
    for extreme in (min(xs), min(ys)):
        assert -extreme >= h - s / 2 - 1e-6
    for extreme in (max(xs), max(ys)):
        assert extreme >= h - s / 2 - 1e-6


@settings(max_examples=25)
@given(datum, st.floats(1000.0, 40_000.0), bearing, st.sampled_from([1, 2]))
def test_sector_search_nine_legs_of_r_120_degree_turns_back_at_the_datum(d, r, b, patterns):
    legs = sector_search(d, r, b, patterns)
    assert len(legs) == 9 * patterns
    for leg in legs:
        assert leg.length_m == pytest.approx(r, rel=1e-9)
    turns = turn_angles_deg(legs)
    for k, a in enumerate(turns):
        if k % 9 == 8:  # second pattern: turned 30 degrees from the first's last leg
            continue
        expected = 0.0 if k % 3 == 2 else 120.0  # straight on through the datum
        assert a == pytest.approx(expected, abs=1e-6)
    for k in range(patterns):
        assert legs[9 * k].start == pytest.approx(d)
        assert legs[9 * k + 8].end == pytest.approx(d)
    far = [leg.end for leg in legs[:9] if math.dist(leg.end, d) > r / 2]
    bearings = sorted(round(math.degrees(math.atan2(x - d[0], y - d[1])) % 360, 4) for x, y in far)
    gaps = [(b2 - b1) for b1, b2 in zip(bearings, bearings[1:] + [bearings[0] + 360], strict=True)]
    assert gaps == pytest.approx([60.0] * 6, abs=1e-4)  # six corners 60 degrees apart at R
    if patterns == 2:
        assert same_bearing(legs[9].bearing_deg, b + 30)


@settings(max_examples=25)
@given(spacing, st.floats(2.0, 20.0), st.floats(1.0, 10.0), bearing)
def test_parallel_track_lanes_along_the_axis_s_apart(s, lf, wf, b):
    length, width = lf * s, wf * s
    legs = parallel_track((0.0, 0.0), s, length, width, b)
    assert len(legs) == math.ceil(width / s - 1e-9)
    assert legs[0].start == pytest.approx((0.0, 0.0), abs=1e-6)
    for k, leg in enumerate(legs):
        assert leg.length_m == pytest.approx(length - s, rel=1e-9)
        assert same_bearing(leg.bearing_deg, b + 180 * (k % 2))
    for a, c in zip(legs, legs[1:], strict=False):
        assert math.dist(a.end, c.start) == pytest.approx(s, rel=1e-9)  # cross leg S


@settings(max_examples=25)
@given(spacing, st.floats(2.0, 20.0), st.floats(2.0, 10.0), bearing)
def test_creeping_line_lanes_across_the_axis_advancing_s_along_it(s, lf, wf, b):
    length, width = lf * s, wf * s
    legs = creeping_line((0.0, 0.0), s, length, width, b)
    assert len(legs) == math.ceil(length / s - 1e-9)
    for k, leg in enumerate(legs):
        assert leg.length_m == pytest.approx(width - s, rel=1e-9)
        assert same_bearing(leg.bearing_deg, b + 90 + 180 * (k % 2))
    u = (math.sin(math.radians(b)), math.cos(math.radians(b)))
    along = [leg.start[0] * u[0] + leg.start[1] * u[1] for leg in legs[::2]]
    assert [b2 - a for a, b2 in zip(along, along[1:], strict=False)] == pytest.approx(
        [2 * s] * (len(along) - 1)
    )


def test_track_line_return_lanes_s_over_2_each_side_ending_at_the_start():
    legs = track_line([(0.0, 0.0), (10_000.0, 0.0)], 1000.0, returning=True)
    assert [(leg.start, leg.end) for leg in legs] == [
        ((0.0, -500.0), (10_000.0, -500.0)),
        ((10_000.0, 500.0), (0.0, 500.0)),
    ]


def test_track_line_non_return_along_the_track_then_s_each_side_ending_at_the_far_end():
    legs = track_line([(0.0, 0.0), (0.0, 8000.0)], 1000.0, returning=False)
    ys = [(leg.start[1], leg.end[1]) for leg in legs]
    xs = [leg.start[0] for leg in legs]
    assert ys == [(0.0, 8000.0), (8000.0, 0.0), (0.0, 8000.0)]
    assert xs == pytest.approx([0.0, 1000.0, -1000.0])  # track, back S right, on S left


@settings(max_examples=15)
@given(spacing, st.sampled_from([2, 4, 6]))
def test_track_line_return_offsets_are_odd_multiples_of_half_s(s, n):
    legs = track_line([(0.0, 0.0), (50 * s, 0.0)], s, returning=True, traversals=n)
    ys = sorted(leg.start[1] for leg in legs)
    assert ys == pytest.approx(
        sorted((k + 0.5) * s * sgn for k in range(n // 2) for sgn in (1, -1))
    )


@pytest.mark.parametrize(
    "call",
    [
        lambda: expanding_square((0, 0), 0.0, 4),
        lambda: sector_search((0, 0), -1.0),
        lambda: sector_search((0, 0), 1.0, patterns=3),
        lambda: parallel_track((0, 0), 1.0, 0.0, 5.0, 0.0),
        lambda: track_line([(0, 0), (1, 0)], 1.0, returning=True, traversals=3),
        lambda: track_line([(0, 0)], 1.0),
        lambda: expanding_square((0, 0), 1.0, 4, turn="up"),
    ],
)
def test_bad_pattern_values_are_scenario_errors(call):
    with pytest.raises(ScenarioError):
        call()
