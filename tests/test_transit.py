import math

import numpy as np
import pytest
import shapely.affinity
from hypothesis import example, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, box

from sarmission.dubins import Pose, dubins_paths, sample_pieces
from sarmission.errors import PlanningError
from sarmission.path import corner_fillet_radii, discretize, plan_radius_m
from sarmission.transit import Airspace, TransitGraph, _Option

STEP = math.radians(40)


def _flown(air, start, end, r_fly):
    radius = plan_radius_m(r_fly, STEP)
    pieces = air.transit(start, end, radius)
    xy, _ = discretize(pieces, radius, STEP)
    return pieces, xy


def _assert_clear(xy, keep_outs):
    for a, b in zip(xy[:-1], xy[1:], strict=True):
        seg = LineString([a, b])
        for k in keep_outs:
            assert seg.intersection(k).length < 1e-6


def test_straight_when_clear():
    g = TransitGraph([Point(0, 5000).buffer(500)])
    assert g.shortest_path((0, 0), (3000, 0)) == [(0, 0), (3000, 0)]
    air = Airspace([Point(0, 5000).buffer(500)])
    pieces = air.transit(Pose(0, 0, 0), Pose(3000, 0, 0), 200)
    assert [p.kind for p in pieces] == ["S"]
    assert math.isclose(pieces[0].length_m, 3000)


def test_visibility_path_around_a_circle():
    zone = Point(0, 0).buffer(1000)
    g = TransitGraph([zone], clearance_m=1.0)
    path = g.shortest_path((-3000, 0), (3000, 0))
    length = LineString(path).length
    # two tangents plus the arc between the tangent points
    tangent = math.sqrt(3000**2 - 1000**2)
    arc = 1000 * (math.pi - 2 * math.acos(1000 / 3000))
    assert tangent * 2 + arc - 1 < length < (tangent * 2 + arc) * 1.01
    assert LineString(path).intersection(zone).length < 1e-6


@pytest.mark.parametrize("r_fly", [100.0, 400.0, 1500.0])
def test_flyable_transit_around_a_circle(r_fly):
    zone = Point(0, 0).buffer(1000)
    air = Airspace([zone], inner_margin_m=plan_radius_m(r_fly, STEP) - r_fly)
    pieces, xy = _flown(air, Pose(-4000, 0, 0), Pose(4000, 0, 0), r_fly)
    _assert_clear(xy, [zone])
    assert corner_fillet_radii(xy).min() >= r_fly * (1 - 1e-9)
    assert math.dist(xy[0], (-4000, 0)) < 1e-6 and math.dist(xy[-1], (4000, 0)) < 1e-6
    # no loop: little more than the shortest way round
    assert LineString(xy).length < 1.6 * TransitGraph([zone]).distance_m((-4000, 0), (4000, 0))


@pytest.mark.parametrize("r_fly", [100.0, 600.0])
def test_flyable_transit_around_a_rectangle_free_headings(r_fly):
    zone = box(-1500, -400, 1500, 400)
    air = Airspace([zone], inner_margin_m=plan_radius_m(r_fly, STEP) - r_fly)
    pieces, xy = _flown(air, (-3000, 100), (3000, -100), r_fly)
    _assert_clear(xy, [zone])
    assert corner_fillet_radii(xy).min() >= r_fly * (1 - 1e-9)
    dense = sample_pieces(pieces, 5.0)
    assert LineString(dense).intersection(zone).length < 1e-6


def test_start_inside_a_zone_is_a_planning_error():
    air = Airspace([Point(0, 0).buffer(1000)])
    with pytest.raises(PlanningError, match="inside a no-fly zone"):
        air.transit((0, 0), (5000, 0), 100)


def test_enclosed_goal_is_a_planning_error():
    ring = Point(0, 0).buffer(3000).difference(Point(0, 0).buffer(2000))
    air = Airspace([ring])
    with pytest.raises(PlanningError):
        air.transit((0, 0), (9000, 0), 100)


def test_discretize_fillets_on_a_pure_circle():
    from sarmission.dubins import Piece

    r_fly = 300.0
    radius = plan_radius_m(r_fly, STEP)
    pieces = [Piece(Pose(0, 0, 0), "L", 2 * math.pi * radius, radius)]
    xy, s = discretize(pieces, radius, STEP)
    assert len(xy) == 10  # 9 steps of 40 degrees, closed
    radii = corner_fillet_radii(xy)
    assert np.all(radii >= r_fly * (1 - 1e-9))
    assert np.all(radii <= r_fly * (1 + 1e-6))


def test_edge_headings_follow_the_nearest_boundary():
    air = Airspace([Point(0, 0).buffer(6000)])
    hs = air.edge_headings((6002.0, 0.0), 100.0)
    assert len(hs) == 2
    assert any(abs(math.remainder(h - math.pi / 2, 2 * math.pi)) < 0.05 for h in hs)
    assert air.edge_headings((9000.0, 0.0), 100.0) == []


def test_transit_from_a_pose_on_the_edge_of_a_big_circle():
    # 2 m off a 6 km keep-out, heading along its edge: the way round the far
    # side must be found (only turns away from the zone fit)
    r_fly = 600.0
    zone = Point(0, 0).buffer(6000)
    air = Airspace([zone], inner_margin_m=plan_radius_m(r_fly, STEP) - r_fly)
    start = Pose(6002.0, 0.0, math.pi / 2)
    pieces, xy = _flown(air, start, Pose(-6500.0, 0.0, -math.pi / 2), r_fly)
    _assert_clear(xy, [zone])
    assert corner_fillet_radii(xy).min() >= r_fly * (1 - 1e-9)
    assert math.dist(xy[0], start.xy) < 1e-6 and math.dist(xy[-1], (-6500, 0)) < 1e-6


def test_pose_aimed_into_a_close_zone_is_a_planning_error():
    # 2 m off the zone and heading straight at it: no turn fits
    air = Airspace([Point(0, 0).buffer(6000)])
    with pytest.raises(PlanningError, match="no flyable transit"):
        air.transit(Pose(6002.0, 0.0, math.pi), Pose(-7000.0, 0.0, math.pi), 639.0)


def test_roundabout_takes_the_wide_berth_to_any_end_option():
    # a long rectangle between the poses; two end options with costs of their
    # own, the cheaper one arriving heading north, from inside the zone: unreachable
    zone = box(-200, 200, 1800, 850)
    air = Airspace([zone], inner_margin_m=25.0)
    starts = [(0.0, _Option(Pose(-2000, -1500, h))) for h in (0.0, math.pi / 2)]
    ends = [(0.0, _Option(Pose(300, 900, math.pi / 2))), (100.0, _Option(Pose(300, 900, 0.0)))]
    found = air.roundabout(starts, ends, 730.0)
    assert found is not None
    i, j, pieces = found
    assert j == 1  # heading east along the zone's edge
    assert math.dist(pieces[0].start.xy, starts[i][1].pose.xy) < 1e-6
    end = pieces[-1].end()
    assert math.dist(end.xy, (300, 900)) < 1e-6
    assert air.pieces_clear(pieces)
    _assert_clear(sample_pieces(pieces, 50.0), [zone])


@settings(max_examples=80, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 40), st.integers()), max_size=300), st.integers(0, 40))
def test_the_k_smallest_of_a_heap_are_what_nsmallest_gives(items, k):
    """The roundabout batches the legs next in line by walking the heap from
    its root; that must be heapq.nsmallest's answer (ties included: entries
    are tuples, compared whole)."""
    import heapq

    from sarmission.transit import _smallest_of_heap

    heap = []
    for x in items:
        heapq.heappush(heap, x)
    assert _smallest_of_heap(heap, k) == heapq.nsmallest(k, heap)


# The clearance check as it was before it was vectorised (one Polygon per arc),
# kept as the reference the fast one must agree with.
def _reference_arc_band(piece, inner_m):
    from shapely.geometry import Polygon

    n = max(2, math.ceil(abs(piece.turn_rad) / math.radians(5.0)) + 1)
    grow = 1.0 / math.cos(abs(piece.turn_rad) / (n - 1) / 2.0)
    poses = [piece.pose_at(float(v)) for v in np.linspace(0.0, piece.length_m, n)]
    sign = 1.0 if piece.kind == "L" else -1.0
    h0 = piece.start.heading_rad
    cx = piece.start.x_m - sign * piece.radius_m * math.sin(h0)
    cy = piece.start.y_m + sign * piece.radius_m * math.cos(h0)
    outer = [(cx + (p.x_m - cx) * grow, cy + (p.y_m - cy) * grow) for p in poses]
    if inner_m <= 0.0:
        return LineString(outer)
    k = max(0.0, 1.0 - inner_m / piece.radius_m)
    inner = [(cx + (p.x_m - cx) * k, cy + (p.y_m - cy) * k) for p in poses]
    return Polygon(outer + inner[::-1])


def _reference_pieces_clear(union, inner_m, pieces):
    for p in pieces:
        if p.kind == "S":
            g = LineString([p.start.xy, p.end().xy])
            if g.intersection(union).length >= 1e-6:
                return False
        else:
            g = _reference_arc_band(p, inner_m)
            if g.geom_type == "LineString":
                if g.intersection(union).length >= 1e-6:
                    return False
            elif g.intersection(union).area > 1e-6:
                return False
    return True


@settings(max_examples=60, deadline=None)
@given(
    x=st.floats(-3000, 3000),
    y=st.floats(-3000, 3000),
    h=st.floats(-math.pi, math.pi),
    x2=st.floats(-3000, 3000),
    y2=st.floats(-3000, 3000),
    h2=st.floats(-math.pi, math.pi),
    radius=st.floats(50, 800),
    inner=st.sampled_from([0.0, 1.0, 30.0]),
)
def test_fast_clearance_agrees_with_the_reference(x, y, h, x2, y2, h2, radius, inner):
    zones = [Point(0, 0).buffer(700), box(900, -400, 1500, 1200)]
    air = Airspace(zones, inner_margin_m=inner)
    flights = [p.pieces() for p in dubins_paths(Pose(x, y, h), Pose(x2, y2, h2), radius)]
    surely = air.surely_blocked(flights)
    for flight, blocked in zip(flights, surely, strict=True):
        want = _reference_pieces_clear(air.union, inner, flight)
        assert air.pieces_clear(flight) == want
        if blocked:  # "surely blocked" is never wrong
            assert not want


def _full_graph_distance(graph: TransitGraph, a, b) -> float:
    """Shortest a -> b over every corner-to-corner segment that stays out of the
    keep-outs' interiors (the full visibility graph, built here with shapely
    one segment at a time), by Floyd-Warshall."""
    pts = [tuple(a), tuple(b), *graph.nodes]
    n = len(pts)
    blocker = graph._blocker
    d = np.full((n, n), np.inf)
    np.fill_diagonal(d, 0.0)
    for i in range(n):
        for j in range(i + 1, n):
            seg = LineString([pts[i], pts[j]])
            if blocker is None or not seg.intersects(blocker) or seg.touches(blocker):
                d[i, j] = d[j, i] = math.dist(pts[i], pts[j])
    for k in range(n):
        d = np.minimum(d, d[:, [k]] + d[[k], :])
    return float(d[0, 1])


_zone = st.one_of(
    st.builds(
        lambda x, y, r: Point(x, y).buffer(r, quad_segs=16),
        st.floats(-4000, 4000),
        st.floats(-4000, 4000),
        st.floats(100, 1500),
    ),
    st.builds(
        lambda x, y, w, h, a: shapely.affinity.rotate(
            box(x, y, x + w, y + h), a, origin="centroid"
        ),
        st.floats(-4000, 4000),
        st.floats(-4000, 4000),
        st.floats(50, 3000),
        st.floats(50, 3000),
        st.floats(0, 180),
    ),
)


@settings(max_examples=80, deadline=None)
@example(zones=[Point(0, 0).buffer(100, quad_segs=16)], ends=[(-1500, 0), (1500, 0)])
@given(
    zones=st.lists(_zone, min_size=1, max_size=4),
    ends=st.lists(
        st.tuples(st.floats(-6000, 6000), st.floats(-6000, 6000)), min_size=2, max_size=2
    ),
)
def test_reduced_graph_finds_the_full_graphs_shortest_transit(zones, ends):
    """The graph keeps only corner-to-corner edges (nearly) tangent at both
    ends; its shortest transit is as short as the full visibility graph's."""
    graph = TransitGraph(zones, clearance_m=1.0)
    a, b = ends
    if graph.blocked_by(a) or graph.blocked_by(b):
        return
    want = _full_graph_distance(graph, a, b)
    if math.isinf(want):
        with pytest.raises(PlanningError):
            graph.shortest_path(a, b)
        return
    path = graph.shortest_path(a, b)
    assert abs(LineString(path).length - want) <= 1e-6 * max(1.0, want)
    # out of every interior (a transit may run along a zone's edge)
    _assert_clear(np.asarray(path), [z.buffer(-1e-6) for z in zones])


def test_large_graphs_keep_the_pushed_out_ring(monkeypatch):
    """Beyond EXACT_CORNERS corners an edge may cut only 1 m into a corner's
    ring: the graph loses band shortcuts, never safety, and its transits stay
    within a fraction of a percent of the full graph's."""
    import random

    import sarmission.transit as transit

    zones = [Point(1500 * k, 700 * (k % 3)).buffer(200) for k in range(6)]
    rnd = random.Random(7)
    ends = [
        (
            (rnd.uniform(-2000, 9500), rnd.uniform(-1500, 3000)),
            (rnd.uniform(-2000, 9500), rnd.uniform(-1500, 3000)),
        )
        for _ in range(40)
    ]
    exact = TransitGraph(zones, clearance_m=60.0)
    exact_edges = sum(map(len, exact._adj))  # built now, before the cap is lowered
    monkeypatch.setattr(transit, "EXACT_CORNERS", 10)
    capped = TransitGraph(zones, clearance_m=60.0)
    assert len(capped.nodes) > 10
    assert sum(map(len, capped._adj)) < exact_edges
    longer = 0
    for a, b in ends:
        if exact.blocked_by(a) or exact.blocked_by(b):
            continue
        want = LineString(exact.shortest_path(a, b)).length
        path = capped.shortest_path(a, b)
        got = LineString(path).length
        _assert_clear(np.asarray(path), zones)
        assert want - 1e-6 <= got <= want * 1.005
        longer += got > want + 1e-6
    assert longer > 0  # the cap does change some transits: the test sees the capped graph


# round the zones, where the shortest words graze them
pose = st.builds(Pose, st.floats(-1200, 1800), st.floats(-1200, 1800), st.floats(-math.pi, math.pi))


@settings(max_examples=40, deadline=None)
@given(
    pairs=st.lists(st.tuples(pose, pose), min_size=1, max_size=20),
    radius=st.floats(50, 800),
    inner=st.sampled_from([0.0, 30.0]),
)
# a straight 1 cm inside the box's edge: blocked, yet not surely (the core
# is 5 cm in), so the answer is a longer word
@example(pairs=[(Pose(800, -399.99, 0), Pose(1600, -399.99, 0))], radius=200.0, inner=0.0)
@example(pairs=[(Pose(800, -399.99, 0), Pose(1600, -399.99, 0))], radius=200.0, inner=30.0)
def test_batched_pairs_answer_as_the_words_one_by_one(pairs, radius, inner):
    """prepare_pairs solves and checks many pairs in batches; each pair's
    answer is still its shortest word that pieces_clear passes."""
    zones = [Point(0, 0).buffer(700), box(900, -400, 1500, 1200)]
    air = Airspace(zones, inner_margin_m=inner)
    air.prepare_pairs(pairs, radius)
    for a, b in pairs:
        want = next((p for p in dubins_paths(a, b, radius) if air.pieces_clear(p.pieces())), None)
        assert air.best_dubins([a], [b], radius) == want
    # and the many-to-many query: the shortest of them, the first on a tie
    starts, ends = [a for a, _ in pairs[:4]], [b for _, b in pairs[:4]]
    found = Airspace(zones, inner_margin_m=inner).best_dubins(starts, ends, radius)
    options = [
        next((p for p in dubins_paths(s, e, radius) if air.pieces_clear(p.pieces())), None)
        for s in starts
        for e in ends
    ]
    options = [p for p in options if p is not None]
    assert found == (min(options, key=lambda p: p.length_m) if options else None)


def _heapq_search(adj, n, first):
    """The search the compiled one replaced: Python's heapq over (distance,
    corner), every corner settled; (order, dist, prev)."""
    import heapq

    dist, prev, done, order, heap = [math.inf] * n, [-1] * n, [False] * n, [], []
    for k, d in first:
        if d < dist[k]:
            dist[k] = d
            heapq.heappush(heap, (d, k))
    while heap:
        d, u = heapq.heappop(heap)
        if done[u]:
            continue
        done[u] = True
        order.append(u)
        for v, w in adj[u]:
            if d + w < dist[v]:
                dist[v], prev[v] = d + w, u
                heapq.heappush(heap, (d + w, v))
    return order, dist, prev


@st.composite
def _graphs(draw):
    n = draw(st.integers(1, 40))
    # lengths from a few values, so that equal distances (ties) are common
    length = st.sampled_from([0.0, 1.0, 2.0, 2.5, 3.0, 7.25])
    edges = draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1), length)))
    adj = [[] for _ in range(n)]
    for u, v, w in edges:
        if u != v:
            adj[u].append((v, w))
            adj[v].append((u, w))
    for edges_u in adj:
        edges_u.sort()
    first = draw(st.lists(st.tuples(st.integers(0, n - 1), length), min_size=1, max_size=6))
    limits = draw(st.lists(st.sampled_from([0.5, 2.0, 3.0, 4.5, 9.0, math.inf]), max_size=4))
    return adj, n, first, sorted(limits)


@given(_graphs())
@settings(max_examples=150, deadline=None)
def test_the_compiled_search_settles_as_heapq_does_and_resumes_where_it_stopped(graph):
    """The corner search of the transits (compiled, resumable) settles the
    corners in the order a heapq search does, ties to the lower number, with
    the same distances and predecessors, however its limits cut it."""
    from sarmission.transit import _Dijkstra

    adj, n, first, limits = graph
    indptr = np.zeros(n + 1, dtype=np.int64)
    indptr[1:] = np.cumsum([len(e) for e in adj])
    csr = (
        indptr,
        np.array([v for e in adj for v, _ in e], dtype=np.int64),
        np.array([w for e in adj for _, w in e], dtype=float),
    )
    want_order, want_dist, want_prev = _heapq_search(adj, n, first)
    search = _Dijkstra(csr, n, first)
    for limit in [*limits, math.inf]:
        search.settle_below(limit)
        got = search.order[: search.settled].tolist()
        # a prefix of the full order: every corner nearer than the limit, no other
        assert got == want_order[: len(got)]
        assert all(want_dist[u] < limit for u in got)
        assert all(want_dist[u] >= limit for u in want_order[len(got) :])
        assert [search.dist[u] for u in got] == [want_dist[u] for u in got]
        assert [int(search.prev[u]) for u in got] == [want_prev[u] for u in got]
    assert search.settled == len(want_order)
