"""Polygonal no-fly zones: the exact segment test against shapely on random polygons (convex,
concave, with holes), the penetration depth, 3D prisms, distances and polygon validation."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from scipy.spatial import ConvexHull
from shapely.geometry import LineString, Point, Polygon

from uavplan.airspace.zones import (
    PolygonZones,
    oriented,
    ring_arrays,
    ring_boxes,
    ring_problem,
    ring_vertices,
    rings_cross,
)
from uavplan.model.scenario import Zone

#: Depths at most this count as touching (the cost's FEASIBILITY_TOL).
TOL = 1e-9


def star(rng: np.random.Generator, radius: float, count: int, jag: float,
         center: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """A random star-shaped (generally concave) ring."""
    angle = np.sort(rng.uniform(0, 2 * np.pi, count))
    r = radius * (1 - jag * rng.uniform(0, 1, count))
    return np.asarray(center) + np.c_[r * np.cos(angle), r * np.sin(angle)]


def convex(rng: np.random.Generator, radius: float, count: int) -> np.ndarray:
    """A random convex ring (the hull of random points)."""
    points = rng.normal(size=(count * 3, 2)) * radius
    return points[ConvexHull(points).vertices]


def random_polygon(rng: np.random.Generator, kind: int) -> tuple[np.ndarray, list[np.ndarray]]:
    """Exterior and holes of kind 0 (convex), 1 (concave), 2 (concave with a hole)."""
    if kind == 0:
        return convex(rng, 3.0, 8), []
    if kind == 1:
        return star(rng, 4.0, 12, 0.7), []
    return star(rng, 5.0, 16, 0.3), [star(rng, 1.2, 6, 0.3)]


def zone_of(exterior: np.ndarray, holes: list[np.ndarray], **kw) -> Zone:
    """A Zone with the rings oriented as the parser leaves them."""
    return Zone(oriented(exterior), tuple(oriented(h, ccw=False) for h in holes), **kw)


def enters(polygon: Polygon, p: np.ndarray, v: np.ndarray) -> bool | None:
    """shapely's verdict: does the closed segment meet the polygon's interior? None when it
    does only over less than 1e-8 (a rounding-level contact the planner calls touching)."""
    geom = LineString([p, p + v]) if np.any(v) else Point(p)
    matrix = polygon.relate(geom)
    if matrix[0] == "F" and matrix[1] == "F":
        return False
    if geom.geom_type == "LineString" and geom.intersection(polygon).length < 1e-8:
        return None
    return True


def true_depth(polygon: Polygon, p: np.ndarray, v: np.ndarray, samples: int = 4001) -> float:
    """The largest depth of a point of the segment inside the polygon, densely sampled."""
    t = np.linspace(0.0, 1.0, samples)
    q = p + t[:, None] * v
    inside = shapely.contains_xy(polygon, q[:, 0], q[:, 1])
    if not inside.any():
        return 0.0
    d = shapely.distance(polygon.boundary, shapely.points(q[inside]))
    return float(d.max())


def test_segments_against_shapely_on_random_polygons() -> None:
    """≥ 10 000 random segments, a fifth of them through a vertex and some of zero length:
    the zone test agrees with shapely on every one (bar contacts under 1e-8)."""
    rng = np.random.default_rng(7)
    cases = disagreements = 0
    for trial in range(120):
        kind = trial % 3
        exterior, holes = random_polygon(rng, kind)
        polygon = Polygon(exterior, holes)
        assert polygon.is_valid
        zones = PolygonZones.of([zone_of(exterior, holes)])
        n = 100
        p = rng.uniform(-7, 7, (n, 2))
        v = rng.uniform(-8, 8, (n, 2))
        vertices = np.concatenate([exterior, *holes])
        k = rng.integers(0, len(vertices), 20)  # through a vertex, anywhere along the segment
        p[:20] = vertices[k] - v[:20] * rng.uniform(0, 1, 20)[:, None]
        v[20:25] = 0.0
        depth, _ = zones.pair_depth(p, v, np.zeros(n, dtype=int))
        for i in range(n):
            truth = enters(polygon, p[i], v[i])
            cases += 1
            if truth is not None and truth != (depth[i] > TOL):
                disagreements += 1
    assert cases >= 10_000
    assert disagreements == 0


def test_depth_is_exact_for_convex_zones_and_a_lower_bound_otherwise() -> None:
    """Convex zones: the depth is the largest depth along the segment; other zones: never
    more than it, and positive whenever the segment enters."""
    rng = np.random.default_rng(3)
    ratios = {0: [], 1: [], 2: []}
    for trial in range(36):
        kind = trial % 3
        exterior, holes = random_polygon(rng, kind)
        polygon = Polygon(exterior, holes)
        zones = PolygonZones.of([zone_of(exterior, holes)])
        p, v = rng.uniform(-7, 7, (25, 2)), rng.uniform(-8, 8, (25, 2))
        depth, t = zones.pair_depth(p, v, np.zeros(25, dtype=int))
        spacing = np.hypot(*v.T) / 4000
        for i in range(25):
            truth = true_depth(polygon, p[i], v[i])
            assert depth[i] <= truth + spacing[i] + 1e-9
            if truth > 1e-3:
                ratios[kind].append(depth[i] / truth)
                q = p[i] + t[i] * v[i]  # the deepest point found lies that deep
                assert polygon.boundary.distance(Point(q)) == pytest.approx(depth[i], abs=1e-9)
    assert min(ratios[0]) > 1 - 1e-3
    assert np.median(ratios[1]) > 0.9 and np.median(ratios[2]) > 0.9
    assert min(ratios[1] + ratios[2]) > 0.0


def test_touching_is_allowed_and_entering_is_not() -> None:
    """A unit square: along an edge, through a corner from outside, ending on an edge: clear;
    through a corner into the interior, wholly inside, crossing: depth as expected."""
    zones = PolygonZones.of([zone_of(np.array([[0, 0], [2, 0], [2, 2], [0, 2.0]]), [])])
    cases = [  # (p, v, depth)
        ((-1, 0), (4, 0), 0.0),  # along the bottom edge
        ((1, -1), (2, 2), 0.0),  # through the corner (2, 0)... touching it from outside
        ((3, 1), (-1, 0), 0.0),  # ending on the right edge
        ((3, 3), (-2, -2), 1.0),  # through the corner (2, 2) to the centre
        ((0.5, 0.5), (1, 0), 0.5),  # wholly inside
        ((-1, 1), (4, 0), 1.0),  # straight across the middle
        ((-1, 0.3), (4, 0), 0.3),  # across, near the bottom
        ((1.5, 1.5), (0, 0), 0.5),  # a point inside
    ]
    p = np.array([c[0] for c in cases], dtype=float)
    v = np.array([c[1] for c in cases], dtype=float)
    depth, _ = zones.pair_depth(p, v, np.zeros(len(cases), dtype=int))
    np.testing.assert_allclose(depth, [c[2] for c in cases], atol=1e-12)


def test_hole_is_flyable() -> None:
    """Inside the hole: clear; from the hole out through the zone: not."""
    outer = np.array([[0, 0], [10, 0], [10, 10], [0, 10.0]])
    hole = np.array([[3, 3], [7, 3], [7, 7], [3, 7.0]])
    zones = PolygonZones.of([zone_of(outer, [hole])])
    p = np.array([[4, 4], [5, 5]], dtype=float)
    v = np.array([[2, 2], [10, 0]], dtype=float)
    depth, _ = zones.pair_depth(p, v, np.zeros(2, dtype=int))
    assert depth[0] == 0.0
    assert depth[1] == pytest.approx(1.5)  # x from 7 to 10 at y = 5: deepest 1.5 from both


@pytest.mark.parametrize("kind", [0, 2])
def test_prism_band(kind: int) -> None:
    """3D: a prism floor 100 ≤ z ≤ 200 counts only within its band; the depth includes the
    distance to the floor and top; shapely agrees on the part of the segment in the band."""
    rng = np.random.default_rng(11 + kind)
    exterior, holes = random_polygon(rng, kind)
    polygon = Polygon(exterior, holes)
    zones = PolygonZones.of([zone_of(exterior, holes, floor=100.0, top=200.0)])
    n = 600
    p = np.column_stack([rng.uniform(-7, 7, (n, 2)), rng.uniform(0, 300, n)])
    v = np.column_stack([rng.uniform(-8, 8, (n, 2)), rng.uniform(-150, 150, n)])
    v[:50, 2] = 0.0  # level segments, some above, some below, some within the band
    depth, _ = zones.pair_depth(p, v, np.zeros(n, dtype=int))
    for i in range(n):
        z0, vz = p[i, 2], v[i, 2]
        if vz == 0.0:
            lo, hi = (0.0, 1.0) if 100 < z0 < 200 else (1.0, 0.0)
        else:
            ta, tb = (100 - z0) / vz, (200 - z0) / vz
            lo, hi = max(0.0, min(ta, tb)), min(1.0, max(ta, tb))
        if hi <= lo:
            assert depth[i] == 0.0
            continue
        a = p[i, :2] + lo * v[i, :2]
        truth = enters(polygon, a, (hi - lo) * v[i, :2])
        if truth is not None:
            assert truth == (depth[i] > TOL), i


def test_depth_sums_over_segments_and_zones() -> None:
    """depth() of rows (dim, M): Σ over zones per segment, zero for far segments."""
    square = np.array([[0, 0], [2, 0], [2, 2], [0, 2.0]])
    zones = PolygonZones.of([zone_of(square, []), zone_of(square + [1.0, 0.0], [])])
    starts = np.array([[-1.0, -1.0, 50.0], [1.0, 0.5, 50.0]])  # rows x, y
    steps = np.array([[5.0, 5.0, 1.0], [0.0, 0.0, 0.0]])
    out = zones.depth(starts, steps)
    np.testing.assert_allclose(out, [1.0 + 1.0, 0.5 + 0.5, 0.0])


def test_points_depth_and_distances_against_shapely() -> None:
    """Points inside: their depth; segments outside: their distance to the boundary."""
    rng = np.random.default_rng(5)
    exterior, holes = random_polygon(rng, 2)
    polygon = Polygon(exterior, holes)
    zones = PolygonZones.of([zone_of(exterior, holes)])
    q = rng.uniform(-6, 6, (400, 2))
    inside = shapely.contains_xy(polygon, q[:, 0], q[:, 1])
    expected = np.where(inside, shapely.distance(polygon.boundary, shapely.points(q)), 0.0)
    np.testing.assert_allclose(zones.points_depth(q), expected, atol=1e-12)
    p, v = rng.uniform(-9, 9, (300, 2)), rng.uniform(-3, 3, (300, 2))
    got = zones.pair_distance(p, v, np.zeros(300, dtype=int))
    lines = [LineString([a, a + b]) for a, b in zip(p, v, strict=True)]
    want = shapely.distance(polygon.boundary, lines)
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_signed_margin_changes_sign_at_contact() -> None:
    """Clear: the distance; entering: minus the depth; over a bounded zone: the height above."""
    square = np.array([[0, 0], [2, 0], [2, 2], [0, 2.0]])
    zones = PolygonZones.of([zone_of(square, [], top=100.0)])
    p = np.array([[-1, 3, 50], [-1, 1.5, 50], [-1, 1, 150]], dtype=float)
    v = np.array([[4, 0, 0], [4, 0, 0], [4, 0, 0]], dtype=float)
    margin = zones.signed_margin(p, v, np.zeros(3, dtype=int))
    np.testing.assert_allclose(margin, [1.0, -0.5, 50.0])
    big = PolygonZones.of([zone_of(np.array([[0, 0], [1000, 0], [1000, 1000], [0, 1000.0]]), [],
                                   top=100.0)])
    over = big.signed_margin(np.array([[400, 500, 120.0]]), np.array([[200, 0, 0.0]]),
                             np.zeros(1, dtype=int))
    assert over[0] == pytest.approx(20.0)  # 20 m over the top, far from every edge


def test_polygon_validation() -> None:
    """Simple rings pass; bow-ties, collinear rings, repeated vertices and crossing holes not."""
    tol = 1e-9
    assert ring_problem(np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]]), tol) is None
    assert ring_problem(np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2.0]]), tol) is None
    assert "self-intersecting" in ring_problem(np.array([[0, 0], [1, 1], [1, 0], [0, 1.0]]), tol)
    assert "no area" in ring_problem(np.array([[0, 0], [1, 0], [2, 0.0]]), tol)
    assert "repeats a vertex" in ring_problem(np.array([[0, 0], [1, 0], [1, 0], [0, 1.0]]), tol)
    assert "3" in ring_problem(np.array([[0, 0], [1, 0.0]]), tol)
    touching = np.array([[0, 0], [4, 0], [4, 4], [2, 0], [0, 4.0]])  # a vertex on an edge
    assert "self-intersecting" in ring_problem(touching, tol)
    outer = np.array([[0, 0], [4, 0], [4, 4], [0, 4.0]])
    assert not rings_cross(outer, np.array([[1, 1], [2, 1], [2, 2.0]]), tol)
    assert rings_cross(outer, np.array([[1, 1], [5, 1], [2, 2.0]]), tol)


def test_orientation_and_closing_vertex() -> None:
    """oriented() drops a repeated closing vertex and orders the ring as asked."""
    ring = [(0, 0), (0, 1), (1, 1), (1, 0), (0, 0)]
    ccw = oriented(ring)
    assert len(ccw) == 4
    assert ccw[0] == (1.0, 0.0) or ccw[-1] == (0.0, 0.0)
    x, y = np.array(ccw).T
    assert np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y) > 0
    cw = np.array(oriented(ring, ccw=False))
    assert np.dot(cw[:, 0], np.roll(cw[:, 1], -1)) - np.dot(np.roll(cw[:, 0], -1), cw[:, 1]) < 0


def test_tables_of_a_zone_tuple_are_made_once() -> None:
    """PolygonZones.of keeps the tables of the last few zone tuples: the same tuple and origin
    give the same table; another origin, an equal tuple that is another object, or a list
    give a table of their own, with the same arrays where the frame is the same."""
    from uavplan.airspace.zones import RECENT_TABLES

    square = ((0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0))
    zones = (Zone(square), Zone(tuple((x + 5, y) for x, y in square)))
    table = PolygonZones.of(zones, (1.0, 1.0))
    assert PolygonZones.of(zones, (1.0, 1.0)) is table
    assert PolygonZones.of(zones, (0.0, 1.0)) is not table
    twin = PolygonZones.of(tuple(zones), (1.0, 1.0))  # tuple() of a tuple: the same object
    assert twin is table
    other = PolygonZones.of(tuple(list(zones)), (1.0, 1.0))
    assert other is not table and np.array_equal(other.edges, table.edges)
    assert PolygonZones.of(list(zones), (1.0, 1.0)) is not table
    for k in range(RECENT_TABLES):  # the oldest tables go
        PolygonZones.of(tuple(Zone(tuple((x + 9 * k, y) for x, y in square)) for _ in range(1)))
    assert PolygonZones.of(zones, (1.0, 1.0)) is not table


def test_ring_arrays_convert_together_as_alone():
    """ring_vertices and ring_arrays give each ring's np.asarray(ring).reshape(-1, 2),
    read-only; rings that are not all pairs of numbers (a 3-column ring) ring by ring."""
    rng = np.random.default_rng(3)
    rings = [tuple(map(tuple, rng.normal(0, 1e4, (int(rng.integers(3, 40)), 2)).tolist()))
             for _ in range(50)]
    together = ring_arrays(rings)
    assert len(together) == len(rings)
    for ring, array in zip(rings, together, strict=True):
        np.testing.assert_array_equal(array, np.asarray(ring, dtype=float))
        assert not array.flags.writeable
    flat, size = ring_vertices(rings)
    np.testing.assert_array_equal(flat, np.concatenate([np.asarray(r) for r in rings]))
    assert size.tolist() == [len(r) for r in rings]
    odd = [*rings[:3], ((0.0, 1.0, 2.0), (3.0, 4.0, 5.0))]
    for ring, array in zip(odd, ring_arrays(odd), strict=True):
        np.testing.assert_array_equal(array, np.asarray(ring, dtype=float).reshape(-1, 2))
    assert ring_vertices(odd)[1].tolist() == [*size[:3].tolist(), 3]
    assert ring_arrays([]) == [] and ring_vertices([])[0].shape == (0, 2)
    boxes = [[min(x for x, _ in r), max(x for x, _ in r), min(y for _, y in r),
              max(y for _, y in r)] for r in rings]
    np.testing.assert_array_equal(ring_boxes(flat, size), boxes)
    assert ring_boxes(*ring_vertices([])).shape == (0, 4)
    as_arrays = ring_vertices([np.asarray(r) for r in rings])  # joined as they are
    np.testing.assert_array_equal(as_arrays[0], flat)
    assert as_arrays[1].tolist() == size.tolist()
    tables = [PolygonZones.of([Zone(oriented(r) if kind else np.asarray(oriented(r)))
                               for r in rings]) for kind in (True, False)]
    np.testing.assert_array_equal(tables[0].edges, tables[1].edges)
