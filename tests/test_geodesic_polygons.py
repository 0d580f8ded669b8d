"""The geodesic among polygons against an independent visibility graph (issue 17).

The reference is the textbook construction, decided by shapely alone: nodes are start, goal and
every polygon vertex; an edge joins two nodes when the open segment between them meets no
polygon's interior (the DE-9IM interior/interior entry is empty); Dijkstra on that graph. On
maps with disks too, the disks become regular polygons inscribed in them (a lower bound) and
circumscribing them (an upper bound).
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from uavplan.airspace.geodesic import shortest_path

FIELD = 100.0
MAPS = 240


def random_polygon(rng: np.random.Generator) -> shapely.Polygon:
    """A convex hull of random points or a concave star-shaped polygon, 4-12 vertices."""
    centre = rng.uniform(10, FIELD - 10, 2)
    size = rng.uniform(4, 16)
    if rng.random() < 0.5:
        pts = centre + rng.uniform(-size, size, (int(rng.integers(5, 12)), 2))
        return shapely.convex_hull(shapely.multipoints(pts))
    n = int(rng.integers(5, 13))
    theta = np.sort(rng.uniform(0, 2 * np.pi, n))
    radius = size * rng.uniform(0.25, 1.0, n)
    return shapely.Polygon(centre + radius[:, None] * np.stack([np.cos(theta), np.sin(theta)], 1))


def random_map(seed: int) -> tuple[np.ndarray, np.ndarray, list[shapely.Polygon]]:
    """Start, goal and 2-7 disjoint valid polygons (at least 0.5 apart), start and goal outside."""
    rng = np.random.default_rng(seed)
    polys: list[shapely.Polygon] = []
    for _ in range(200):
        if len(polys) >= rng.integers(2, 8):
            break
        p = random_polygon(rng)
        if p.is_valid and p.area > 1.0 and all(p.distance(q) > 0.5 for q in polys):
            polys.append(p)
    blocked = shapely.union_all(polys)
    while True:
        start = np.array([rng.uniform(0, 10), rng.uniform(0, FIELD)])
        goal = np.array([rng.uniform(FIELD - 10, FIELD), rng.uniform(0, FIELD)])
        if blocked.distance(shapely.points(start)) > 0.1 and \
                blocked.distance(shapely.points(goal)) > 0.1:
            return start, goal, polys


def rings(poly: shapely.Polygon) -> list[np.ndarray]:
    """A shapely polygon as the rings shortest_path takes (exterior, then holes; unclosed)."""
    return [np.asarray(poly.exterior.coords)[:-1]] + [
        np.asarray(h.coords)[:-1] for h in poly.interiors]


def visibility_length(start: np.ndarray, goal: np.ndarray,
                      polys: list[shapely.Polygon]) -> float:
    """Shortest start-goal length on the visibility graph of the polygons' vertices."""
    verts = np.concatenate([[start, goal], *[np.concatenate(rings(p)) for p in polys]])
    i, j = np.triu_indices(len(verts), k=1)
    lines = shapely.linestrings(np.stack([verts[i], verts[j]], axis=1))
    line, poly = shapely.STRtree(polys).query(lines, predicate="intersects")
    enters = np.zeros(len(i), dtype=bool)
    enters[line[shapely.relate_pattern(lines[line], np.asarray(polys)[poly], "T********")]] = True
    w = np.linalg.norm(verts[i] - verts[j], axis=1)
    graph = csr_matrix((w[~enters], (i[~enters], j[~enters])), shape=(len(verts),) * 2)
    return float(dijkstra(graph, directed=False, indices=0)[1])


def polyline_enters(points: np.ndarray, polys: list[shapely.Polygon]) -> bool:
    """Whether some segment of the polyline meets a polygon's interior."""
    lines = shapely.linestrings(np.stack([points[:-1], points[1:]], axis=1))
    return any(shapely.relate_pattern(lines, p, "T********").any() for p in polys)


def polyline_length(points: np.ndarray) -> float:
    """Sum of the polyline's segment lengths."""
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))


def test_polygon_maps_match_the_visibility_graph():
    checked = 0
    for seed in range(MAPS):
        start, goal, polys = random_map(seed)
        expected = visibility_length(start, goal, polys)
        geo = shortest_path(start, goal, [], [], polygons=[rings(p) for p in polys])
        assert geo.length == pytest.approx(expected, rel=1e-9), seed
        assert not polyline_enters(geo.points, polys), seed
        assert polyline_length(geo.points) == pytest.approx(geo.length, rel=1e-9), seed
        np.testing.assert_allclose(geo.points[[0, -1]], [start, goal], atol=1e-12)
        checked += geo.length > np.linalg.norm(goal - start) * (1 + 1e-6)
    assert checked >= MAPS // 4  # enough maps where the polygons are in the way


def test_a_path_along_a_polygon_edge_is_allowed():
    square = [[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]]
    geo = shortest_path((-1.0, 0.5), (2.0, 0.5), [], [], polygons=[square])
    assert geo.length == pytest.approx(1.0 + 2 * np.hypot(1.0, 0.5), rel=1e-12)
    assert shortest_path((-1.0, 1.0), (2.0, 1.0), [], [], polygons=[square]).length == 3.0


def disk_polygons(centers: np.ndarray, radii: np.ndarray, sides: int, outer: bool
                  ) -> list[shapely.Polygon]:
    """Regular polygons inscribed in the disks, or circumscribing them."""
    scale = 1.0 / np.cos(np.pi / sides) if outer else 1.0
    theta = 2 * np.pi * (np.arange(sides) + 0.5) / sides
    ring = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    return [shapely.Polygon(c + r * scale * ring) for c, r in zip(centers, radii, strict=True)]


def union_visibility_length(start: np.ndarray, goal: np.ndarray,
                            polys: list[shapely.Polygon]) -> float:
    """The visibility-graph length among possibly overlapping polygons (merged first)."""
    merged = shapely.union_all(polys)
    parts = list(merged.geoms) if hasattr(merged, "geoms") else [merged]
    return visibility_length(start, goal, parts)


@pytest.mark.parametrize("seed", range(6))
def test_mixed_disk_and_polygon_maps_lie_between_polygon_bounds(seed):
    start, goal, polys = random_map(1000 + seed)
    rng = np.random.default_rng(seed)
    blocked = shapely.union_all(polys)
    centers, radii = [], []
    while len(radii) < 5:
        c, r = rng.uniform(15, FIELD - 15, 2), rng.uniform(2, 8)
        disk = shapely.points(c).buffer(r * 1.05)
        if (not disk.intersects(blocked) and np.linalg.norm(c - start) > r + 1
                and np.linalg.norm(c - goal) > r + 1):
            centers.append(c)
            radii.append(r)
    centers, radii = np.array(centers), np.array(radii)
    geo = shortest_path(start, goal, centers, radii, polygons=[rings(p) for p in polys])
    lo = union_visibility_length(start, goal, polys + disk_polygons(centers, radii, 64, False))
    hi = union_visibility_length(start, goal, polys + disk_polygons(centers, radii, 64, True))
    assert lo - 1e-9 * hi <= geo.length <= hi * (1 + 1e-9)
    assert hi - lo < 2e-3 * geo.length  # a bracket tight enough to mean something
    assert not polyline_enters(geo.points, polys)
    dist = np.linalg.norm(geo.points[:, None] - centers[None], axis=2)
    assert np.all(dist >= radii - 1e-6)


def test_the_two_crossing_tests_agree() -> None:
    """The walls-only array test (_crosses_any) and the compiled one (segments_clear) decide
    the same on random segments against random polygon edges and walls, touching cases
    included (segments from one edge's vertex to another's)."""
    from uavplan.airspace import zone_kernel
    from uavplan.airspace.geodesic import Polygons, _crosses_any

    rng = np.random.default_rng(11)
    rings = [[np.asarray(random_polygon(rng).exterior.coords)[:-1]] for _ in range(6)]
    polys = Polygons.of(rings, [rng.uniform(0, 100, (3, 2)) for _ in range(3)])
    n = len(polys.vertices)
    a = np.vstack([rng.uniform(0, 100, (3000, 2)), polys.vertices[rng.integers(0, n, 500)]])
    b = np.vstack([rng.uniform(0, 100, (3000, 2)), polys.vertices[rng.integers(0, n, 500)]])
    group, box = polys.groups
    compiled = ~zone_kernel.segments_clear(a, b, polys.edges_a, polys.edges_b, 1e-7, group, box)
    arrays = _crosses_any(a, b, polys.edges_a, polys.edges_b, 1e-7)
    assert compiled.any() and not compiled.all()
    np.testing.assert_array_equal(compiled, arrays)


@pytest.mark.parametrize("seed", range(4))
def test_polygons_entered_answers_as_each_polygon_alone(seed: int) -> None:
    """zone_kernel.polygons_entered (the geodesic's one call for which zones a path enters)
    marks exactly the polygons that _polygons_clear, asked polygon by polygon, finds some
    segment crossing or entering: convex, concave and holed polygons and one of 700 vertices
    (whose lone test takes the edge-grid kernels), with segments between vertices, along
    edges and at random, so that touching cases are many."""
    from uavplan.airspace import zone_kernel
    from uavplan.airspace.geodesic import GRID_EDGES, Polygons, _polygons_clear

    rng = np.random.default_rng(seed)
    shapes = [random_polygon(rng) for _ in range(8)]
    shapes.append(shapely.Point(50, 50).buffer(30).difference(shapely.Point(52, 48).buffer(12)))
    theta = np.linspace(0, 2 * np.pi, 700, endpoint=False)
    wiggle = 20 + 3 * np.sin(37 * theta)
    shapes.append(shapely.Polygon(np.c_[40 + wiggle * np.cos(theta), 60 + wiggle * np.sin(theta)]))
    polygons = [rings(p.buffer(0)) if not p.is_valid else rings(p) for p in shapes]
    assert sum(len(r) for r in polygons[-1]) > GRID_EDGES
    together = Polygons.of(polygons)
    v, n = together.vertices, len(together.vertices)
    i, j = rng.integers(0, n, 400), rng.integers(0, n, 400)
    own = [np.concatenate(p) for p in polygons]  # chords of one polygon: inside, no crossing
    chord = [(p[k], p[m]) for p in own[:-2] for k, m in rng.integers(0, len(p), (4, 2))]
    a = np.vstack([rng.uniform(0, 100, (300, 2)), v[i], v[:-1], [c[0] for c in chord]])
    b = np.vstack([rng.uniform(0, 100, (300, 2)), v[j], v[1:], [c[1] for c in chord]])
    group, box = together.groups
    counts = []
    for pick in (slice(0, 300), slice(300, 700), slice(700, n + 699), slice(n + 699, None)):
        sa, sb = np.ascontiguousarray(a[pick]), np.ascontiguousarray(b[pick])
        entered = zone_kernel.polygons_entered(sa, sb, together.edges_a, together.edges_b,
                                               group, box, 1e-7)
        alone = [not np.all(_polygons_clear(sa, sb, Polygons.of([p]), 1e-7)) for p in polygons]
        np.testing.assert_array_equal(entered, alone)
        counts.append(int(entered.sum()))
    assert counts[2] < len(polygons) and counts[3] > 0  # along edges: few; chords: some


def test_rings_opened_together_as_alone():
    """_open_rings (the zones' tuple rings in one conversion) gives _open_ring's arrays ring by
    ring: closing vertices dropped, open rings kept, other inputs taken ring by ring."""
    from uavplan.airspace.geodesic import _open_ring, _open_rings

    rng = np.random.default_rng(7)
    rings = []
    for k in range(60):
        ring = [tuple(p) for p in rng.uniform(-1e5, 1e5, (int(rng.integers(1, 30)), 2)).tolist()]
        if k % 3 == 0:
            ring.append(ring[0])  # closed
        rings.append(tuple(ring))
    rings.append(((1.0, 2.0), (1.0, 2.0)))  # two equal vertices: one left
    for given in (rings, [np.asarray(r) for r in rings], [*rings[:5], [[0, 0], [1, 0], [1, 1]]]):
        together = _open_rings(given)
        assert len(together) == len(given)
        for ring, opened in zip(given, together, strict=True):
            np.testing.assert_array_equal(opened, _open_ring(ring))
    assert sum(len(r) < len(g) for r, g in zip(_open_rings(rings), rings, strict=True)) == 21
