"""The flown path takes the seed stage's geodesic when it is the better route, through the
command line: beside the 60 zones of bench/scale.py's national case (seed 0) the search's
20-waypoint polyline ends in a homotopy class whose taut path is 4 % longer than the shortest
path; the flown path must be within 1.01 × of it (shapely's independent graph) and clear."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from helpers import run_cli

from bench.scale import CASES, exact_length, national_zones, write_rings
from uavplan.planning.flown import _clear_corners
from uavplan.planning.seed import PlanarObstacles


def near_zones_case(folder: Path) -> Path:
    """The national case's near zones only (the generator draws them first, so the far ones
    left out change none of them) as GeoJSON, and its WGS84 scenario."""
    spec = CASES["national"]
    rings, start, goal = national_zones(0, 0, spec["vertices"], spec["near"],
                                        spec["length_km"])
    return write_rings(folder, "near", rings, start, goal)


def test_the_flown_path_is_the_geodesic_when_the_polyline_class_is_longer(tmp_path) -> None:
    """Exit 0, feasible, clear of every (grown) zone and inside the area, and no longer than
    1.01 × the shortest path (before, 1.040 ×: the polyline's class was flown)."""
    path = near_zones_case(tmp_path)
    out = tmp_path / "out"
    proc = run_cli("plan", path, "--out", out)
    assert proc.returncode == 0, proc.stderr[-800:]
    plan = json.loads((out / "plan.json").read_text(encoding="utf-8"))
    assert plan["stages"][0]["note"].startswith("4 routes: geodesic")
    best, clear = exact_length(plan, path)
    assert plan["feasible"] and clear and best is not None
    assert plan["flown"]["path_length"] <= 1.01 * best


def test_corners_move_clear_of_every_vertex_they_sit_on() -> None:
    """flown._clear_corners against a plain loop over every ring and vertex (a point within
    the margin of vertices of several rings moves from the last one): random star zones with
    square holes, points on their vertices, near them and far off, three margins."""
    rng = np.random.default_rng(3)
    polygons = []
    for k in range(60):
        centre = rng.uniform(-2000, 2000, 2)
        n = int(rng.integers(5, 30))
        angle = np.sort(rng.uniform(0, 2 * np.pi, n))
        radius = rng.uniform(40, 100, n)
        ring = centre + np.c_[radius * np.cos(angle), radius * np.sin(angle)]
        hole = centre + np.array([[5.0, 5.0], [5.0, -5.0], [-5.0, -5.0], [-5.0, 5.0]])
        polygons.append((ring, hole) if k % 3 == 0 else (ring,))
    obstacles = PlanarObstacles(np.zeros((0, 2)), np.zeros(0), tuple(polygons),
                                np.zeros((len(polygons), 2)))
    vertices = np.concatenate([r for p in polygons for r in p])
    points = np.vstack([[-3000.0, -3000.0], vertices[rng.choice(len(vertices), 80)],
                        vertices[rng.choice(len(vertices), 40)] + rng.uniform(-1, 1, (40, 2)),
                        rng.uniform(-2500, 2500, (40, 2)), [3000.0, 3000.0]])
    for margin in (1e-6, 0.5, 3.0):
        want = points.copy()
        for rings in polygons:
            for k, ring in enumerate(rings):
                for v, corner in enumerate(ring):
                    e1 = corner - ring[v - 1]
                    e2 = ring[(v + 1) % len(ring)] - corner
                    e1, e2 = e1 / np.linalg.norm(e1), e2 / np.linalg.norm(e2)
                    normal = (1.0 if k == 0 else -1.0) * (np.array([e1[1], -e1[0]])
                                                          + np.array([e2[1], -e2[0]]))
                    bisector = normal / np.linalg.norm(normal)
                    for i in range(1, len(points) - 1):
                        if np.linalg.norm(points[i] - corner) <= margin:
                            want[i] = corner + 2 * margin * bisector
        got = _clear_corners(points, obstacles, margin)
        assert np.allclose(got, want, rtol=0, atol=1e-9)
        assert (got != points).any(axis=1).sum() >= 80  # the points on vertices moved
