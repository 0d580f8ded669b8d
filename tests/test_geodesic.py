"""Tests for the exact planar shortest path among disks (uavplan.geodesic)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from uavplan.airspace.geodesic import Geodesic, shortest_length, shortest_path
from uavplan.errors import UserError

PAPER_CENTERS = np.array(
    [(10, 50), (30, 80), (90, 80), (20, 20), (50, 55), (65, 38), (60, 80), (30, 42), (60, 10),
     (75, 65)], dtype=float)
PAPER_RADII = np.array([10, 10, 10, 9, 10, 12, 10, 8, 10, 8], dtype=float)


def polyline_length(points: np.ndarray) -> float:
    """Sum of the polyline's segment lengths."""
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))


def assert_valid_path(geo: Geodesic, start, goal, centers, radii) -> None:
    """The polyline runs start->goal, matches `length` and never enters a disk."""
    centers = np.asarray(centers, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float)
    pts = geo.points
    assert pts.ndim == 2 and pts.shape[1] == 2 and len(pts) >= 2
    assert np.all(np.linalg.norm(np.diff(pts[:-1], axis=0), axis=1) > 0)  # no repeated points
    np.testing.assert_allclose(pts[0], start, atol=1e-12)
    np.testing.assert_allclose(pts[-1], goal, atol=1e-12)
    assert polyline_length(pts) == pytest.approx(geo.length, rel=1e-3, abs=1e-9)
    assert polyline_length(pts) <= geo.length + 1e-9  # chords of arcs are never longer
    if len(radii):
        dist = np.linalg.norm(pts[:, None, :] - centers[None, :, :], axis=-1)
        assert np.all(dist >= radii - 1e-6)
        # points between polyline vertices: straight parts are exact, arc chords sag by
        # at most r * (1 - cos 1 degree)
        t = np.linspace(0, 1, 9)[1:-1, None, None]
        mid = (pts[:-1] + t * (pts[1:] - pts[:-1])).reshape(-1, 2)
        dist = np.linalg.norm(mid[:, None, :] - centers[None, :, :], axis=-1)
        assert np.all(dist >= radii * np.cos(np.deg2rad(1.0)) - 1e-6)


def polygon_reference(start, goal, centers, radii, sides: int, outer: bool) -> float:
    """Shortest path among regular polygons inscribed in (or circumscribing) the disks.

    Independent brute force: a visibility graph over polygon vertices (shapely for the
    segment tests). Inscribed polygons give a lower bound, circumscribed ones an upper bound.
    """
    scale = 1.0 / np.cos(np.pi / sides) if outer else 1.0
    theta = 2 * np.pi * np.arange(sides) / sides
    ring = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    polys = [c + r * scale * ring for c, r in zip(centers, radii, strict=True)]
    blocked = shapely.union_all([shapely.Polygon(p) for p in polys]).buffer(-1e-7)
    shapely.prepare(blocked)
    verts = np.concatenate([[start, goal], *polys])
    verts = verts[~shapely.contains_xy(blocked, verts[:, 0], verts[:, 1])]
    i, j = np.triu_indices(len(verts), k=1)
    lines = shapely.linestrings(np.stack([verts[i], verts[j]], axis=1))
    ok = ~shapely.intersects(blocked, lines)
    w = np.linalg.norm(verts[i] - verts[j], axis=1)
    graph = csr_matrix((w[ok], (i[ok], j[ok])), shape=(len(verts), len(verts)))
    return float(dijkstra(graph, directed=False, indices=0)[1])


def test_no_obstacles_is_straight_line():
    assert shortest_length((1, 2), (4, 6), np.zeros((0, 2)), []) == pytest.approx(5.0)
    geo = shortest_path((1, 2), (4, 6), [], [])
    assert geo.points.shape == (2, 2)


def test_disk_off_the_segment_is_straight_line():
    assert shortest_length((0, 0), (10, 0), [(5, 6)], [3]) == pytest.approx(10.0)


def test_disk_touching_the_segment_is_allowed():
    assert shortest_length((0, 0), (10, 0), [(5, 3)], [3]) == pytest.approx(10.0)


def test_path_may_squeeze_through_the_point_where_two_disks_touch():
    geo = shortest_path((0, 0), (10, 0), [(5, 3), (5, -3)], [3, 3])
    assert geo.length == pytest.approx(10.0)
    assert_valid_path(geo, (0, 0), (10, 0), [(5, 3), (5, -3)], [3, 3])


def test_one_centred_disk_matches_tangents_plus_arc():
    d, r = 5.0, 3.0
    geo = shortest_path((0, 0), (2 * d, 0), [(d, 0)], [r])
    expected = 2 * np.sqrt(d**2 - r**2) + r * (np.pi - 2 * np.arccos(r / d))
    assert geo.length == pytest.approx(expected, rel=1e-12)
    assert_valid_path(geo, (0, 0), (2 * d, 0), [(d, 0)], [r])


def test_start_and_goal_on_the_boundary_follow_the_half_circle():
    geo = shortest_path((2, 0), (8, 0), [(5, 0)], [3])
    assert geo.length == pytest.approx(3 * np.pi)
    assert_valid_path(geo, (2, 0), (8, 0), [(5, 0)], [3])
    assert len(geo.points) == 91  # 180 degrees in 2-degree steps, start and goal included


def test_start_equal_to_goal_has_zero_length():
    geo = shortest_path((1, 1), (1, 1), [(5, 0)], [3])
    assert geo.length == 0.0
    assert geo.points.shape == (2, 2)


def test_two_overlapping_disks_form_a_wall_to_go_around():
    centers, radii = np.array([(0.0, -3.0), (0.0, 3.0)]), np.array([5.0, 5.0])
    start, goal = (-20.0, 0.0), (20.0, 0.0)
    geo = shortest_path(start, goal, centers, radii)
    # around one disk: two tangents of length sqrt(409 - 25), plus the arc over its top
    d = np.sqrt(409.0)
    arc = 2 * np.pi - 2 * np.arctan(20 / 3) - 2 * np.arccos(5 / d)
    assert geo.length == pytest.approx(2 * np.sqrt(d**2 - 25) + 5 * arc, rel=1e-12)
    assert_valid_path(geo, start, goal, centers, radii)
    lo = polygon_reference(start, goal, centers, radii, 256, outer=False)
    hi = polygon_reference(start, goal, centers, radii, 256, outer=True)
    assert lo - 1e-6 <= geo.length <= hi + 1e-6


def test_arc_through_an_overlapping_disk_is_not_taken():
    # a small disk B sits on top of disk A between the tangent points of the start and the
    # goal, so hugging A over the top would cross B although both tangent points are clear
    centers, radii = np.array([(0.0, 0.0), (0.0, 5.2)]), np.array([5.0, 0.8])
    start, goal = (-20.0, 1.0), (20.0, 1.0)
    geo = shortest_path(start, goal, centers, radii)
    around_a_only = shortest_length(start, goal, centers[:1], radii[:1])
    assert geo.length > around_a_only + 1e-3
    assert_valid_path(geo, start, goal, centers, radii)
    lo = polygon_reference(start, goal, centers, radii, 256, outer=False)
    hi = polygon_reference(start, goal, centers, radii, 256, outer=True)
    assert lo - 1e-6 <= geo.length <= hi + 1e-6


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_overlapping_fields_match_polygon_brute_force(seed):
    rng = np.random.default_rng(seed)
    centers = rng.uniform(5, 35, (6, 2))
    radii = rng.uniform(2, 7, 6)
    start, goal = np.array([0.0, 0.0]), np.array([40.0, 40.0])
    geo = shortest_path(start, goal, centers, radii)
    assert_valid_path(geo, start, goal, centers, radii)
    lo = polygon_reference(start, goal, centers, radii, 128, outer=False)
    hi = polygon_reference(start, goal, centers, radii, 128, outer=True)
    assert lo - 1e-6 <= geo.length <= hi + 1e-6
    assert hi - lo < 1e-2 * geo.length  # the bracket is tight enough to mean something


def test_paper_2d_reference_value():
    geo = shortest_path((0, 0), (80, 100), PAPER_CENTERS, PAPER_RADII)
    assert round(geo.length, 3) == 132.318
    assert_valid_path(geo, (0, 0), (80, 100), PAPER_CENTERS, PAPER_RADII)


def test_swapping_start_and_goal_gives_the_same_length():
    forward = shortest_length((0, 0), (80, 100), PAPER_CENTERS, PAPER_RADII)
    backward = shortest_length((80, 100), (0, 0), PAPER_CENTERS, PAPER_RADII)
    assert backward == pytest.approx(forward, rel=1e-12)


def test_start_inside_a_disk_is_a_user_error():
    with pytest.raises(UserError, match="start .* inside no-fly disk 0"):
        shortest_path((5, 1), (20, 0), [(5, 0)], [3])


def test_goal_inside_a_disk_is_a_user_error():
    with pytest.raises(UserError, match="goal .* inside no-fly disk 1"):
        shortest_path((0, 0), (30, 30), [(5, 0), (30, 31)], [3, 2])


@pytest.mark.parametrize("enclosed", ["goal", "start"])
def test_enclosed_by_a_ring_of_overlapping_disks_is_a_user_error(enclosed):
    theta = 2 * np.pi * np.arange(12) / 12
    centers = np.array([50.0, 50.0]) + 8.0 * np.stack([np.cos(theta), np.sin(theta)], axis=1)
    inner, outer = (50.0, 50.0), (0.0, 0.0)
    start, goal = (outer, inner) if enclosed == "goal" else (inner, outer)
    with pytest.raises(UserError, match="no collision-free path"):
        shortest_path(start, goal, centers, np.full(12, 3.0))


def test_bad_input_is_a_user_error():
    with pytest.raises(UserError, match="radii"):
        shortest_path((0, 0), (1, 1), [(5, 5)], [-1])
    with pytest.raises(UserError, match="centres but"):
        shortest_path((0, 0), (1, 1), [(5, 5), (6, 6)], [1])


def test_duplicate_and_nested_disks_do_not_change_the_answer():
    warnings.simplefilter("error")  # coincident centres must not divide by zero
    base = shortest_length((0, 0), (10, 0), [(5, 0)], [3])
    nested = shortest_length((0, 0), (10, 0), [(5, 0), (5, 0), (5.5, 0.5)], [3, 3, 1])
    assert nested == pytest.approx(base, rel=1e-12)


disk_fields = st.lists(
    st.tuples(st.floats(0, 20), st.floats(0, 20), st.floats(0.3, 4)), min_size=0, max_size=7)


@settings(max_examples=60, deadline=None)
@given(
    disks=disk_fields,
    start=st.tuples(st.floats(-2, 22), st.floats(-2, 22)),
    goal=st.tuples(st.floats(-2, 22), st.floats(-2, 22)),
)
def test_random_fields_give_valid_paths_no_shorter_than_a_straight_line(disks, start, goal):
    centers = np.array([d[:2] for d in disks], dtype=float).reshape(-1, 2)
    radii = np.array([d[2] for d in disks], dtype=float)
    start, goal = np.array(start), np.array(goal)
    for p in (start, goal):  # keep start and goal clear of the disks
        keep = np.linalg.norm(centers - p, axis=1) > radii + 1e-3
        centers, radii = centers[keep], radii[keep]
    try:
        geo = shortest_path(start, goal, centers, radii)
    except UserError as err:  # a random field may wall off start or goal
        assert "no collision-free path" in str(err)
        # disks that enclose a point make circumscribed polygons enclose it too
        assert polygon_reference(start, goal, centers, radii, 64, outer=True) == np.inf
        return
    assert geo.length >= np.linalg.norm(goal - start) - 1e-9
    assert_valid_path(geo, start, goal, centers, radii)


def test_a_polygon_vertex_inside_a_disk_far_from_the_way_still_shapes_the_path():
    """The wall from a disk's centre blocks the way below it: the path goes over the disk,
    although the disk lies far off the straight line (not around the wall's far end)."""
    centers, radii = [(5.0, 5.0)], [1.0]
    wall = np.array([(5.0, 5.0), (5.0, -100.0)])
    geo = shortest_path((0, 0), (10, 0), centers, radii, walls=[wall])
    assert geo.exact and geo.length < 20
    assert np.all(geo.points[1:-1, 1] > 0)  # over the disk, never below the wall's top


def test_above_the_exact_limit_the_length_is_a_valid_upper_bound(monkeypatch):
    """With the exact graph capped at 3 disks the restricted graph answers: not exact, its
    path collision-free, the exact length within [lower_bound, length]."""
    import uavplan.airspace.geodesic as geodesic

    rng = np.random.default_rng(5)
    centers = rng.uniform(5, 95, (80, 2))
    radii = rng.uniform(1, 4, 80)
    keep = (np.linalg.norm(centers, axis=1) > radii + 1) & \
        (np.linalg.norm(centers - 100, axis=1) > radii + 1)
    centers, radii = centers[keep], radii[keep]
    exact = shortest_path((0, 0), (100, 100), centers, radii)
    monkeypatch.setattr(geodesic, "MAX_EXACT_DISKS", 3)
    bound = geodesic.shortest_path((0, 0), (100, 100), centers, radii)
    assert exact.exact and not bound.exact
    assert bound.lower_bound - 1e-9 <= exact.length <= bound.length + 1e-9
    assert_valid_path(bound, (0, 0), (100, 100), centers, radii)
