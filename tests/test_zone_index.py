"""The indexes that make zones of many vertices cheap give the answers of the full scans: the
tangent-pair filter of the geodesic's visibility graph, its rounds' memo, its edge-grid
inside and interior tests, the zones' edge grids in the depth, distance and extent kernels;
and a plan beside a meandering zone of 8 000 vertices (over the tangent graph's former limit
of 3 000 corners) forms its geodesic and flies clear of the zone, no longer than 1.01 × the
shortest path (shapely)."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest
import shapely
from helpers import run_bounded, warnings_of
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Polygon
from test_scale import shortest_among

from uavplan.airspace import geodesic, zone_kernel
from uavplan.airspace.geodesic import Polygons, shortest_path
from uavplan.airspace.types import Zone
from uavplan.airspace.zones import INDEXED_EDGES, PolygonZones

SEEDS = st.integers(min_value=0, max_value=2**32 - 1)


def star(rng: np.random.Generator, centre, radius: float, n: int) -> np.ndarray:
    """A star-shaped ring (n, 2), counter-clockwise, radii 55–100 % of ``radius``."""
    angle = (np.arange(n) + rng.uniform(0.2, 0.8, n)) * (2 * np.pi / n)
    r = radius * rng.uniform(0.55, 1.0, n)
    return np.asarray(centre, float) + np.c_[r * np.cos(angle), r * np.sin(angle)]


def meander(n: int, centre, radius: float, phase: float = 0.0) -> np.ndarray:
    """A ring (n, 2) of seven lobes with meanders of 97 waves, counter-clockwise."""
    angle = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    r = radius * (1 + 0.15 * np.sin(7 * angle) + 0.02 * np.sin(97 * angle + phase))
    return np.asarray(centre, float) + np.c_[r * np.cos(angle), r * np.sin(angle)]


@settings(max_examples=25, deadline=None)
@given(SEEDS)
def test_tangent_pairs_are_the_brute_force_ones(seed: int) -> None:
    """Every pair i < j whose segment leaves both ends' ring neighbours on one side of its
    line (free points always), in row-major order: the kernel against a direct NumPy test."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 60))
    points = rng.uniform(0, 10, (n, 2))
    before, after = points + rng.normal(0, 1, (n, 2)), points + rng.normal(0, 1, (n, 2))
    free = rng.random(n) < 0.2
    before[free], after[free] = np.nan, np.nan
    new = rng.random(n) < 0.7
    got = zone_kernel.tangent_pairs(points, before, after, 1e-9, new, 0, n)
    i, j = np.triu_indices(n, k=1)

    def tangent(p, q, a, b):
        d = q - p
        ca = d[:, 0] * (a - p)[:, 1] - d[:, 1] * (a - p)[:, 0]
        cb = d[:, 0] * (b - p)[:, 1] - d[:, 1] * (b - p)[:, 0]
        reach = 1e-18 * np.einsum("ij,ij->i", d, d)
        with np.errstate(invalid="ignore"):
            return ~((ca * cb < 0) & (ca * ca > reach) & (cb * cb > reach))

    keep = (new[i] | new[j]) & tangent(points[i], points[j], before[i], after[i]) \
        & tangent(points[j], points[i], before[j], after[j])
    assert np.array_equal(got, np.stack([i[keep], j[keep]], axis=1).reshape(-1, 2))
    # in blocks of rows (the deadline checked between them): the same pairs, in the same order
    turns = geodesic._Turns(before, after)
    for block in (1, 7, 10 ** 9):
        geodesic.TANGENT_BLOCK = block
        try:
            assert np.array_equal(turns.pairs(points, 1e-9, new, time.perf_counter() + 60), got)
        finally:
            geodesic.TANGENT_BLOCK = 2 ** 21
    with pytest.raises(geodesic.OutOfTime):
        turns.pairs(points, 1e-9, new, time.perf_counter() - 1)


@settings(max_examples=10, deadline=None)
@given(SEEDS)
def test_grid_inside_and_interior_tests_match_the_full_scans(seed: int) -> None:
    """Points and segments (many of them from or to polygon vertices) against polygons of
    over GRID_EDGES edges, a holed one and a wall among them: the edge-grid kernels give the
    masks of the kernels that scan every polygon's edges."""
    rng = np.random.default_rng(seed)
    rings = [[star(rng, rng.uniform(0, 100, 2), rng.uniform(3, 25), int(rng.integers(3, 120)))]
             for _ in range(int(rng.integers(1, 12)))]
    rings.append([meander(1500, (50, 50), 35, rng.uniform(0, 6)), star(rng, (50, 50), 6, 20)[::-1]])
    polys = Polygons.of(rings, [np.array([[0.0, 0.0], [100.0, 100.0]])])
    tol = 1e-7
    corners = polys.vertices[rng.integers(0, len(polys.vertices), 400)]
    points = np.vstack([rng.uniform(-5, 105, (600, 2)), corners])
    group, box = polys.groups
    full = zone_kernel.inside_polygons(points, polys.edges_a, polys.edges_b,
                                       polys.edge_polygon, group, box, tol)
    grid = zone_kernel.inside_polygons_grid(points, polys.edges_a, polys.edges_b,
                                            polys.edge_polygon, tol, *polys.grid)
    assert np.array_equal(full, grid) and 0 < full.sum() < len(full)
    a = np.vstack([rng.uniform(-5, 105, (300, 2)), corners[:300]])
    b = np.vstack([corners[100:400], rng.uniform(-5, 105, (300, 2))])
    full = zone_kernel.enters_interior(a, b, polys.edges_a, polys.edges_b, polys.edge_polygon,
                                       group, box, tol)
    grid = zone_kernel.enters_interior_grid(a, b, polys.edges_a, polys.edges_b,
                                            polys.edge_polygon, tol, *polys.grid)
    assert np.array_equal(full, grid) and 0 < full.sum() < len(full)


def gridded_zones(rng: np.random.Generator) -> PolygonZones:
    """Two zones with edge grids (a meander; a meander with a hole and an altitude band)
    around a small triangle without one."""
    big = meander(INDEXED_EDGES * 4, (0, 0), 50, rng.uniform(0, 6))
    holed = meander(INDEXED_EDGES * 2, (0, 90), 30)
    return PolygonZones.of([Zone(tuple(map(tuple, big))), Zone(((80, -5), (90, -5), (85, 5))),
                            Zone(tuple(map(tuple, holed)),
                                 holes=(tuple(map(tuple, star(rng, (0, 90), 6, 30)[::-1])),),
                                 floor=5.0, top=50.0)])


@settings(max_examples=8, deadline=None)
@given(SEEDS, st.sampled_from([2, 3]))
def test_indexed_depths_are_the_full_kernels_depths(seed: int, dim: int) -> None:
    """Segments (some from zone vertices) beside and through zones with edge grids (one with a
    hole and an altitude band) and a small one without: depth sums, depths and their t are
    bit-identical to the kernels that scan every edge."""
    rng = np.random.default_rng(seed)
    zones = gridded_zones(rng)
    assert zones.index is not None and list(zones.index.grid_of) == [0, -1, 1]
    n = 3000
    p = rng.uniform(-80, 110, (n, dim))
    v = rng.normal(0, 30, (n, dim))
    p[:500, :2] = zones.edges[:2].T[rng.integers(0, zones.edges.shape[1], 500)]
    if dim == 3:
        p[:, 2], v[:, 2] = rng.uniform(0, 60, n), rng.normal(0, 10, n)
    starts, steps = np.ascontiguousarray(p.T), np.ascontiguousarray(v.T)
    full = zone_kernel.depth_sum(starts, steps, zones.convex, zones.first, zones.lines,
                                 zones.edges, zones.frames, zones.circles.centers,
                                 zones.circles.radii, zones.box, zones.floor, zones.top)
    indexed = zones.depth(starts, steps)
    assert np.array_equal(full, indexed) and 0 < np.count_nonzero(full) < n
    k = rng.integers(0, 3, n)
    depth, t = zone_kernel.pair_depth(p, v, k, zones.convex, zones.first, zones.lines,
                                      zones.edges, zones.frames, zones.circles.centers,
                                      zones.floor, zones.top)
    depth_i, t_i = zones.pair_depth(p, v, k)
    assert np.array_equal(depth, depth_i) and np.array_equal(t, t_i, equal_nan=True)


@settings(max_examples=10, deadline=None)
@given(SEEDS)
def test_distances_skip_only_edges_that_cannot_be_nearest(seed: int) -> None:
    """pair_distance skips the edges whose boxes lie beyond the least distance found so far:
    the same stars with their rings started at other vertices (other scan orders, so other
    edges skipped) give bit-identical distances, and shapely's to 1e-9 m; segments from and
    to vertices, along edges and of length zero among them."""
    rng = np.random.default_rng(seed)
    rings = [star(rng, rng.uniform(-80, 80, 2), rng.uniform(5, 60), int(rng.integers(3, 60)))
             for _ in range(6)]
    tables = [PolygonZones.of([Zone(tuple(map(tuple, np.roll(r, shift, axis=0))))
                               for r in rings]) for shift in (0, 1, 7, 23)]
    zones = tables[0]
    n = 1500
    p, v = rng.uniform(-150, 150, (n, 2)), rng.normal(0, 50, (n, 2))
    corner = rng.integers(0, zones.edges.shape[1], (2, 300))
    p[:300] = zones.edges[:2, corner[0]].T
    p[300:600] = zones.edges[:2, corner[1]].T
    v[300:600] = zones.edges[2:4, corner[1]].T * rng.choice([0.5, 1.0, 2.0], (300, 1))
    v[600:700] = 0.0
    k = rng.integers(0, len(rings), n)
    got = [zone_kernel.pair_distance(p, v, k, t.first, t.edges) for t in tables]
    for other in got[1:]:
        assert np.array_equal(got[0], other)
    boundary = [Polygon(r).boundary for r in rings]
    want = [boundary[j].distance(LineString([a, a + b]) if b.any() else shapely.Point(a))
            for a, b, j in zip(p, v, k, strict=True)]
    np.testing.assert_allclose(got[0], want, rtol=0, atol=1e-9)


@settings(max_examples=8, deadline=None)
@given(SEEDS, st.sampled_from([2, 3]))
def test_indexed_distances_and_extents_are_the_full_kernels(seed: int, dim: int) -> None:
    """Segments beside, through and far from zones with edge grids (a holed one among them)
    and a small one without — some from a zone vertex, some to one, some along an edge, some
    of length zero: distances, extents and depths are bit-identical to the full scans."""
    rng = np.random.default_rng(seed)
    zones = gridded_zones(rng)
    n = 2000
    p = rng.uniform(-300, 300, (n, dim))
    v = rng.normal(0, 40, (n, dim))
    corner = rng.integers(0, zones.edges.shape[1], (3, 400))
    p[:400, :2] = zones.edges[:2, corner[0]].T  # from a vertex
    v[400:800, :2] = zones.edges[:2, corner[1]].T - p[400:800, :2]  # to a vertex
    p[800:1200, :2] = zones.edges[:2, corner[2]].T  # along an edge, beyond it, or a part
    v[800:1200, :2] = zones.edges[2:4, corner[2]].T * rng.choice([0.5, 1.0, 3.0], (400, 1))
    v[1200:1300] = 0.0
    if dim == 3:
        p[:, 2], v[:, 2] = rng.uniform(0, 60, n), rng.normal(0, 10, n)
    k = rng.integers(0, 3, n)
    distance = zone_kernel.pair_distance(p, v, k, zones.first, zones.edges)
    assert np.array_equal(distance, zones.pair_distance(p, v, k))
    assert 0 < np.count_nonzero(distance == 0.0) < n
    n_max, n_min = zone_kernel.pair_extent(p, v, k, zones.first, zones.edges)
    got_max, got_min = zones.pair_extent(p, v, k)
    assert np.array_equal(n_max, got_max) and np.array_equal(n_min, got_min)
    assert 0 < np.isfinite(n_max).sum() < n
    depth, t = zone_kernel.pair_depth(p, v, k, zones.convex, zones.first, zones.lines,
                                      zones.edges, zones.frames, zones.circles.centers,
                                      zones.floor, zones.top)
    depth_i, t_i = zones.pair_depth(p, v, k)
    assert np.array_equal(depth, depth_i) and np.array_equal(t, t_i, equal_nan=True)
    assert 0 < np.count_nonzero(depth) < n


def test_segments_ending_at_a_vertex_get_the_full_kernels_depths() -> None:
    """20 000 segments from random points to vertices of a zone with an edge grid (ending
    within rounding of the vertex): the indexed depths are the full kernel's, bit for bit
    (the grid's stay-out test once called 5 of them clear where the full kernel found
    depths of ~3e-15)."""
    ring = meander(INDEXED_EDGES * 4, (0, 0), 50, 1.0)
    zones = PolygonZones.of([Zone(tuple(map(tuple, ring)))])
    rng = np.random.default_rng(3)
    p = rng.uniform(-200, 200, (20_000, 2))
    v = ring[rng.integers(0, len(ring), len(p))] - p
    k = np.zeros(len(p), dtype=np.int64)
    depth, t = zone_kernel.pair_depth(p, v, k, zones.convex, zones.first, zones.lines,
                                      zones.edges, zones.frames, zones.circles.centers,
                                      zones.floor, zones.top)
    depth_i, t_i = zones.pair_depth(p, v, k)
    assert np.array_equal(depth, depth_i) and np.array_equal(t, t_i, equal_nan=True)
    assert 0 < np.count_nonzero(depth) < len(p)


def test_geodesic_over_rounds_is_the_one_among_all_zones(monkeypatch) -> None:
    """150 star-shaped zones (2 000 vertices: over EAGER_POLYGON_VERTICES, so the zones join
    round after round and each round reuses the last one's valid segments) across a
    corridor: the same path as the graph of every zone at once."""
    from uavplan.airspace import geodesic

    rng = np.random.default_rng(7)
    rings = []
    while len(rings) < 150:
        centre, radius = rng.uniform(5, 995, 2) * [1, 0.3] + [0, 350], rng.uniform(8, 30)
        if min(np.hypot(*(centre - [0, 500])), np.hypot(*(centre - [1000, 500]))) > radius + 1:
            rings.append(star(rng, centre, radius, int(rng.integers(6, 20))))
    polygons = [[r] for r in rings]
    found = shortest_path([0, 500], [1000, 500], np.zeros((0, 2)), [], polygons=polygons)
    assert 0 < len(found.zones) < len(rings)  # only the zones near the way joined
    monkeypatch.setattr(geodesic, "EAGER_POLYGON_VERTICES", 10**9)
    every = shortest_path([0, 500], [1000, 500], np.zeros((0, 2)), [], polygons=polygons)
    assert found.length == every.length and np.array_equal(found.points, every.points)


def test_plan_beside_a_zone_of_8000_vertices_forms_its_geodesic(tmp_path: Path) -> None:
    """A meandering 8 000-vertex zone across the straight line (about 4 000 convex corners):
    `plan` seeds from the geodesic, the flown path enters no zone, and its length is at most
    1.01 × the shortest path around the zone (which bends at its hull's corners only)."""
    ring = meander(8000, (500.0, 530.0), 250.0)
    text = ("start = [0, 500]\ngoal = [1000, 500]\narea = [[-100, 1100], [-100, 1100]]\n"
            "[[zone]]\npolygon = [" + ", ".join(f"[{x!r}, {y!r}]" for x, y in ring.tolist())
            + "]\n")
    path = tmp_path / "meander.toml"
    path.write_text(text, encoding="utf-8")
    proc = run_bounded(["plan", str(path), "--json", "--iterations", "5"], tmp_path)
    assert proc.returncode == 0 and warnings_of(proc.stderr) == "", proc.stderr[-800:]
    out = json.loads(proc.stdout)
    assert out["stages"][0]["note"].startswith("1 routes: geodesic"), out["stages"][0]
    flown = LineString(out["flown"]["points"])
    zone = Polygon(ring)
    assert out["feasible"] and not zone.buffer(-1e-6).intersects(flown)
    hull = shapely.geometry.polygon.orient(zone.convex_hull)
    exact = shortest_among([0, 500], [1000, 500], [hull], None, np.inf)
    assert out["flown"]["path_length"] <= 1.01 * exact


@settings(max_examples=10, deadline=None)
@given(SEEDS, st.sampled_from([2, 3]), st.sampled_from([0.0, 7.5]))
def test_zones_found_through_their_cells_are_the_full_scans(seed: int, dim: int,
                                                            reach: float) -> None:
    """Over CELL_ZONES zones, the depth sums and the candidate pairs take each segment's zones
    from the cells its box meets: the same sums bit for bit as the scan over every zone, and
    the same pairs in the same order but for pairs within rounding of the widened circle (the
    two distance formulas round differently there: a segment from the vertex that sets a
    bounding circle touches it); short, long (past the cell count: every zone), zero-length
    segments and segments from vertices among them, 2D and 3D bands."""
    from uavplan.airspace.zones import CELL_ZONES

    rng = np.random.default_rng(seed)
    zones = []
    for _ in range(CELL_ZONES + int(rng.integers(1, 120))):
        floor = float(rng.uniform(0, 40)) if dim == 3 and rng.random() < 0.5 else None
        zones.append(Zone(tuple(map(tuple, star(rng, rng.uniform(-2000, 2000, 2),
                                                 rng.uniform(10, 120), int(rng.integers(3, 25))))),
                          floor=floor, top=None if floor is None else floor + 30))
    table = PolygonZones.of(tuple(zones))
    assert table.cells is not None
    n = 1500
    starts = rng.uniform(-2200, 2200, (dim, n))
    steps = rng.normal(0, 150, (dim, n)) * rng.choice([0.0, 1.0, 1.0, 12.0], n)
    vertex = table.edges[:2, rng.integers(0, table.edges.shape[1], 200)]
    starts[:2, :200] = vertex
    if dim == 3:
        starts[2], steps[2] = rng.uniform(0, 80, n), rng.normal(0, 20, n)
    args = (table.convex, table.first, table.lines, table.edges, table.frames,
            table.circles.centers, table.circles.radii, table.box, table.floor, table.top)
    full = zone_kernel.depth_sum(starts, steps, *args)
    assert np.array_equal(table.depth(starts, steps), full) and np.count_nonzero(full) > 0
    cells = table.cells
    object.__setattr__(table, "cells", None)  # the scan over every zone, for the reference
    try:
        want = table.pairs(starts, steps, reach)
    finally:
        object.__setattr__(table, "cells", cells)
    got = table.pairs(starts, steps, reach)
    got_set, want_set = (set(zip(*pairs, strict=True)) for pairs in (got, want))
    both = got_set & want_set
    for m, k in got_set ^ want_set:  # only where the circle is touched
        c, p, v = table.circles.centers[k], starts[:2, m], steps[:2, m]
        t = np.clip(np.dot(c - p, v) / max(float(np.dot(v, v)), 1e-300), 0.0, 1.0)
        gap = np.linalg.norm(p + t * v - c) - table.circles.radii[k] - reach
        assert abs(gap) <= 1e-9 * 5000
    kept = [[(m, k) for m, k in zip(*pairs, strict=True) if (m, k) in both]
            for pairs in (got, want)]
    assert kept[0] == kept[1] and len(both) > 0.99 * len(want[0]) > 0


def test_cells_stay_small_beside_zones_far_larger_than_the_others() -> None:
    """Cells are about a typical zone's size, but a few zones thousands of times larger do not
    each fill the grid: the cells grow until the filing holds at most CELL_ENTRIES a zone, and
    the depth sums stay the full scan's."""
    from uavplan.airspace.zones import CELL_ENTRIES

    rng = np.random.default_rng(4)
    small = [star(rng, rng.uniform(-50_000, 50_000, 2), 30.0, 12) for _ in range(200)]
    huge = [star(rng, rng.uniform(-50_000, 50_000, 2), 40_000.0, 12) for _ in range(40)]
    table = PolygonZones.of(tuple(Zone(tuple(map(tuple, r))) for r in small + huge))
    x0, y0, size, nx, ny, first, members = table.cells
    assert len(members) <= CELL_ENTRIES * len(table) and size > 60.0
    starts, steps = rng.uniform(-60_000, 60_000, (2, 800)), rng.normal(0, 500, (2, 800))
    full = zone_kernel.depth_sum(starts, steps, table.convex, table.first, table.lines,
                                 table.edges, table.frames, table.circles.centers,
                                 table.circles.radii, table.box, table.floor, table.top)
    assert np.array_equal(table.depth(starts, steps), full) and np.count_nonzero(full) > 0
