"""Zones at scale, through the command line: a ring of tens of thousands of vertices is
validated by a sweep (not V² edge pairs), zones of very uneven sizes are stored without padding
to the largest, and the tangent graph declines more vertices than it can hold, in bounded
memory and without a hang."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
from helpers import assert_user_error, run_bounded, warnings_of
from shapely.geometry import LineString

from uavplan.airspace.geodesic import MAX_POLYGON_VERTICES

#: Vertices of the large ring, over the tangent graph's limit (MAX_POLYGON_VERTICES, 20 000):
#: before the sweep its validation checked 3·10⁸ edge pairs, and 300 triangles beside it
#: padded to its size took ~2 GB.
LARGE = 24_000


def circle(n: int, centre: tuple[float, float], radius: float) -> np.ndarray:
    """A regular n-gon, counter-clockwise."""
    angle = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    return np.asarray(centre) + radius * np.c_[np.cos(angle), np.sin(angle)]


def scenario(tmp_path: Path, large: np.ndarray, small: int = 300) -> Path:
    """A 2D scenario with the large zone and ``small`` triangles in a corner."""
    zones = [large] + [np.array([[5.0 + 3 * (k % 20), 150.0 + 3 * (k // 20)],
                                 [6.0 + 3 * (k % 20), 150.0 + 3 * (k // 20)],
                                 [5.0 + 3 * (k % 20), 151.0 + 3 * (k // 20)]])
                       for k in range(small)]
    text = "start = [0, 0]\ngoal = [200, 200]\narea = [[0, 200], [0, 200]]\n" + "".join(
        "[[zone]]\npolygon = [" + ", ".join(f"[{x!r}, {y!r}]" for x, y in z.tolist()) + "]\n"
        for z in zones)
    path = tmp_path / "scale.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_a_large_ring_beside_small_zones_is_checked_and_described(tmp_path) -> None:
    """`info` on a 24 000-vertex zone and 300 triangles: exit 0 under a 1.5 GB cap, and the
    geodesic reported as not computed (over the tangent graph's vertex limit)."""
    path = scenario(tmp_path, circle(LARGE, (100.0, 100.0), 40.0))
    proc = run_bounded(["info", path, "--json"], tmp_path)
    assert proc.returncode == 0 and warnings_of(proc.stderr) == "", proc.stderr[-800:]
    info = json.loads(proc.stdout)
    assert info["geodesic_length"] is None
    assert f"limit of {MAX_POLYGON_VERTICES}" in info["geodesic_kind"]
    assert f"{LARGE} polygon vertices near the way" in info["geodesic_kind"]  # the ring's


def test_a_large_self_intersecting_ring_names_two_edges_that_meet(tmp_path) -> None:
    """Two neighbouring vertices of the large ring swapped: exit 2, one line naming the zone's
    first pair of edges that meet, and shapely agrees that those edges do meet."""
    ring = circle(LARGE, (100.0, 100.0), 40.0)
    ring[[7000, 7001]] = ring[[7001, 7000]]
    proc = run_bounded(["info", scenario(tmp_path, ring, small=0)], tmp_path)
    line = assert_user_error(proc, "self-intersecting")
    i, j = map(int, re.search(r"edge (\d+) meets edge (\d+)", line).groups())
    edge = [LineString([ring[k], ring[(k + 1) % LARGE]]) for k in (i, j)]
    assert edge[0].intersects(edge[1]) and abs(i - j) > 1
    assert 6998 <= i <= 7001 <= j <= 7002
    assert LARGE > MAX_POLYGON_VERTICES


def test_interior_point_of_a_large_ring_with_a_hole_is_inside() -> None:
    """Above ALL_CANDIDATES vertices the interior point comes from scanlines: still inside the
    zone (outside its hole), and well inside (1 or more from its boundary)."""
    from shapely.geometry import Point, Polygon

    from uavplan.airspace.zones import ALL_CANDIDATES, interior_point, oriented

    n = 4 * ALL_CANDIDATES
    angle = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    radius = 10.0 * (1 + 0.3 * np.sin(7 * angle))  # a 7-lobed flower, concave
    outer = np.c_[radius * np.cos(angle), radius * np.sin(angle)]
    hole = circle(64, (0.0, 0.0), 3.0)
    point = interior_point([oriented(outer), oriented(hole, ccw=False)])
    polygon = Polygon(outer, [hole])
    assert polygon.contains(Point(point))
    assert polygon.boundary.distance(Point(point)) >= 1.0  # the flower lies 4–10 out of the hole


def test_plan_around_a_large_ring_runs_without_the_tangent_graph(tmp_path) -> None:
    """`plan` beside the 24 000-vertex ring: the seed stage and the taut path are skipped (over
    the graph's limit), the rest runs, in bounded memory, and the plan flies clear of it."""
    path = scenario(tmp_path, circle(LARGE, (100.0, 100.0), 40.0), small=30)
    proc = run_bounded(["plan", path, "--json", "--iterations", "5"], tmp_path)
    assert proc.returncode == 0 and warnings_of(proc.stderr) == "", proc.stderr[-800:]
    out = json.loads(proc.stdout)
    assert out["feasible"] is True
    assert out["metrics"]["min_zone_distance_m"] >= 0.0
    assert "over the tangent graph's limit" in out["stages"][0]["note"]
