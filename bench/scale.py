"""Planning at national scale: generated national drone-restriction GeoJSON files (thousands
of zones across 500 km, seeded) with a flight of a few km, planned through the command line;
CPU time, exit code, and the flown length against the exact shortest length computed
independently with shapely (a visibility graph over the zones that touch the area).

    PYTHONPATH=src python bench/scale.py [--case NAME] [--keep DIR] [--repeat N]

Each case is run once to compile the kernels (if needed) and write the interpreter's bytecode,
as a user's first run does, then ``--repeat`` times (default 3): the median CPU is reported,
each run's beside it.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

#: Where the generated countries lie (degrees) and how wide they are (km).
ORIGIN = (51.0, 10.0)
WIDTH_KM = 500.0
#: The cases: zones across the country, their vertices each, and zones packed near the
#: flight (the start–goal line, length_km long).
CASES = {
    "national": {"zones": 4000, "vertices": (6, 40), "near": 60, "length_km": 6.0},
    "national-900": {"zones": 900, "vertices": (15, 27), "near": 40, "length_km": 5.0},
    "near-1000": {"zones": 40, "vertices": (15, 25), "near": 1000, "length_km": 8.0,
                  "radius": (30.0, 120.0)},
    # one meandering zone of 100 000 positions (the closing one repeated: the reader's limit)
    # across the straight line (the route goes around)
    "big-ring": {"ring": 99_999, "length_km": 6.0, "radius": 1200.0},
}
M_PER_DEG = 111_320.0


def _star(rng: np.random.Generator, centre: np.ndarray, radius: float, n: int) -> np.ndarray:
    """A star-shaped ring (n, 2) about centre, counter-clockwise, metres."""
    angle = (np.arange(n) + rng.uniform(0.2, 0.8, n)) * (2 * np.pi / n)
    r = radius * rng.uniform(0.55, 1.0, n)
    return centre + np.c_[r * np.cos(angle), r * np.sin(angle)]


def national_zones(seed: int, zones: int, vertices: tuple[int, int], near: int,
                   length_km: float, radius: tuple[float, float] = (80.0, 400.0)
                   ) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    """Zones (rings in metres about ORIGIN) across a WIDTH_KM country, ``near`` of them
    within a few km of the flight from start to goal (metres), none holding either."""
    rng = np.random.default_rng(seed)
    half = WIDTH_KM * 500.0
    start = np.array([-length_km * 500.0, -length_km * 150.0])
    goal = -start
    rings = []
    while len(rings) < zones + near:
        if len(rings) < near:
            t = rng.uniform(-0.1, 1.1)
            centre = start + t * (goal - start) + rng.normal(0, length_km * 150.0, 2)
            size = rng.uniform(*radius)
        else:
            centre = rng.uniform(-half, half, 2)
            size = rng.uniform(200.0, 3000.0)
        if min(np.linalg.norm(centre - start), np.linalg.norm(centre - goal)) < size + 50:
            continue
        rings.append(_star(rng, centre, size, int(rng.integers(*vertices))))
    return rings, start, goal


def big_ring(seed: int, vertices: int, length_km: float, radius: float
             ) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    """One star-shaped ring of ``vertices`` vertices about a point beside the middle of the
    flight, which crosses it: seven lobes (15 % of the radius), meanders of 97 and 1 013
    waves (2 % and 0.5 %), every radius jittered by up to 0.01 %, like a traced border."""
    rng = np.random.default_rng(seed)
    start = np.array([-length_km * 500.0, -length_km * 150.0])
    goal = -start
    axis = (goal - start) / np.linalg.norm(goal - start)
    centre = 0.4 * radius * np.array([-axis[1], axis[0]])
    angle = (np.arange(vertices) + rng.uniform(0.1, 0.9, vertices)) * (2 * np.pi / vertices)
    phase = rng.uniform(0, 2 * np.pi, 2)
    r = radius * (1 + 0.15 * np.sin(7 * angle) + 0.02 * np.sin(97 * angle + phase[0])
                  + 0.005 * np.sin(1013 * angle + phase[1])) * rng.uniform(0.9999, 1.0,
                                                                            vertices)
    return [centre + np.c_[r * np.cos(angle), r * np.sin(angle)]], start, goal


def to_wgs84(points: np.ndarray) -> np.ndarray:
    """Local metres → (lon, lat) by uavplan's exact frame about ORIGIN."""
    from uavplan.terrain.wgs84 import local_to_geodetic

    lat, lon, _ = local_to_geodetic(points[:, 0], points[:, 1], np.zeros(len(points)), ORIGIN)
    return np.c_[lon, lat]


def write_case(folder: Path, name: str, seed: int = 0) -> Path:
    """The GeoJSON and the scenario of a case; the scenario's path."""
    spec = CASES[name]
    if "ring" in spec:
        rings, start, goal = big_ring(seed, spec["ring"], spec["length_km"], spec["radius"])
    else:
        rings, start, goal = national_zones(seed, spec["zones"], spec["vertices"],
                                            spec["near"], spec["length_km"],
                                            spec.get("radius", (80.0, 400.0)))
    return write_rings(folder, name, rings, start, goal)


def write_rings(folder: Path, name: str, rings: list[np.ndarray], start: np.ndarray,
                goal: np.ndarray) -> Path:
    """Rings (metres about ORIGIN) as NAME.geojson and a WGS84 scenario NAME.toml flying
    start → goal around them; the scenario's path."""
    features = []
    for k, ring in enumerate(rings):
        lonlat = to_wgs84(np.vstack([ring, ring[:1]]))
        features.append({"type": "Feature", "properties": {"name": f"zone {k}"},
                         "geometry": {"type": "Polygon",
                                      "coordinates": [np.round(lonlat, 8).tolist()]}})
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{name}.geojson").write_text(json.dumps(
        {"type": "FeatureCollection", "features": features}), encoding="utf-8")
    (s_lon, s_lat), (g_lon, g_lat) = to_wgs84(np.vstack([start, goal]))
    path = folder / f"{name}.toml"
    path.write_text(f'coordinates = "wgs84"\norigin = [{ORIGIN[0]}, {ORIGIN[1]}]\n'
                    f"start = [{float(s_lat)!r}, {float(s_lon)!r}]\n"
                    f"goal = [{float(g_lat)!r}, {float(g_lon)!r}]\n"
                    f'zones = ["{name}.geojson"]\n', encoding="utf-8")
    return path


#: Most vertices the independent visibility graph takes on (near-1000's ~10 000 buffered
#: corners took over 20 min of shapely tests on the loaded machine: not checked).
MAX_CHECK_VERTICES = 5_000


def tangent_pairs(pts: np.ndarray, before: np.ndarray, after: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """The pairs i < j of the points whose segment leaves both ends' ring neighbours (NaN:
    none) on one side of its line (a shortest path uses no other: it could cut the corner),
    row by row in NumPy: the bench's own reduced visibility graph."""
    rows_i, rows_j = [], []
    for i in range(len(pts) - 1):
        q = pts[i + 1:]
        d = q - pts[i]
        ok = np.ones(len(q), dtype=bool)
        on_line = 1e-6 * np.hypot(d[:, 0], d[:, 1])  # |d| times 1 µm
        for p, a, b in ((pts[i][None], before[i][None], after[i][None]),
                        (q, before[i + 1:], after[i + 1:])):
            ca = d[:, 0] * (a - p)[:, 1] - d[:, 1] * (a - p)[:, 0]
            cb = d[:, 0] * (b - p)[:, 1] - d[:, 1] * (b - p)[:, 0]
            with np.errstate(invalid="ignore"):  # NaN neighbours: free points
                ok &= ~((ca * cb < 0) & (np.abs(ca) > on_line) & (np.abs(cb) > on_line))
        rows_i.append(np.full(int(ok.sum()), i))
        rows_j.append(i + 1 + np.flatnonzero(ok))
    return np.concatenate(rows_i), np.concatenate(rows_j)


def exact_length(plan: dict, scenario: Path) -> tuple[float | None, bool]:
    """The shortest length inside the area (a shapely visibility graph over the convex
    vertices of the zones within the ellipse of the flown length, which holds every shorter
    path, the vertex pairs tangent at both ends; Dijkstra), None above MAX_CHECK_VERTICES;
    and whether the flown path stays clear of every zone and inside the area (shapely)."""
    import shapely
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra
    from shapely.geometry import LineString, Polygon, box

    from uavplan.model.scenario_file import load_scenario

    scn = load_scenario(scenario)
    polys = [Polygon(z.polygon, z.holes) for z in scn.zones]
    (x0, x1), (y0, y1) = scn.area
    area = box(x0, y0, x1, y1)
    flown = LineString(plan["flown"]["points"])
    shrunk = [p.buffer(-1e-6) for p in polys]
    tree = shapely.STRtree(shrunk)
    clear = area.covers(flown) and len(tree.query(flown, predicate="intersects")) == 0
    s, g = np.array(scn.start[:2]), np.array(scn.goal[:2])
    bound = plan["flown"]["path_length"] * (1 + 1e-9)
    nodes, before, after = [s, g], [np.full(2, np.nan)] * 2, [np.full(2, np.nan)] * 2
    for z, p in zip(scn.zones, polys, strict=True):
        if p.distance(shapely.Point(s)) + p.distance(shapely.Point(g)) > bound:
            continue
        ring = np.array(z.polygon)
        hull = p.convex_hull
        if len(scn.zones) == 1 and not hull.intersects(shapely.MultiPoint([s, g])):
            # one zone, start and goal outside its hull: the shortest path bends at hull
            # vertices only
            ring = np.array(hull.exterior.coords)[:-1]
            if shapely.LinearRing(ring).is_ccw is False:
                ring = ring[::-1]
        u, v = ring - np.roll(ring, 1, axis=0), np.roll(ring, -1, axis=0) - ring
        turn = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
        convex = turn > 0  # a taut path bends at convex vertices only
        nodes += list(ring[convex])
        before += list(np.roll(ring, 1, axis=0)[convex])
        after += list(np.roll(ring, -1, axis=0)[convex])
    if len(nodes) > MAX_CHECK_VERTICES:
        return None, bool(clear)
    pts = np.array(nodes)
    i, j = tangent_pairs(pts, np.array(before), np.array(after))
    lines = shapely.linestrings(np.stack([pts[i], pts[j]], axis=1))
    bad = np.zeros(len(lines), dtype=bool)
    bad[tree.query(lines, predicate="intersects")[0]] = True
    bad |= ~shapely.covers(area, lines)
    keep = ~bad
    graph = csr_matrix((shapely.length(lines[keep]), (i[keep], j[keep])),
                       shape=(len(pts), len(pts)))
    return float(dijkstra(graph, directed=False, indices=0)[1]), bool(clear)


def run(name: str, folder: Path, repeat: int = 3) -> dict:
    """Plan the case once to warm up, then ``repeat`` times: the median CPU and wall seconds
    (each run's CPU beside them), the last run's exit code and length ratio."""
    scenario = write_case(folder, name)
    out = folder / f"{name}-out"
    command = [sys.executable, "-m", "uavplan", "plan", str(scenario), "--out", str(out),
               "--export", "plan"]
    # the interpreter's default: bytecode written on the first run and read after it (an
    # environment that turns it off would compile uavplan's sources on every run)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    cpus, walls = [], []
    for k in range(1 + repeat):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        wall = time.perf_counter()
        proc = subprocess.run(command, capture_output=True, text=True, env=env)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if k:
            cpus.append((after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime))
            walls.append(time.perf_counter() - wall)
    row = {"case": name, "exit": proc.returncode, "cpu_s": round(statistics.median(cpus), 2),
           "cpu_runs": [round(c, 2) for c in cpus],
           "wall_s": round(statistics.median(walls), 2),
           "max_rss_mb": round(after.ru_maxrss / 1024, 1)}
    if proc.returncode in (0, 3):
        plan = json.loads((out / "plan.json").read_text(encoding="utf-8"))
        best, clear = exact_length(plan, scenario)
        length = plan["flown"]["path_length"]
        row.update(feasible=plan["feasible"], clear=clear, length=length, exact=best,
                   ratio=None if best is None else length / best,
                   note=plan["notes"].get("zones", ""))
    else:
        row["stderr"] = proc.stderr.strip()[-300:]
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", choices=sorted(CASES), action="append")
    parser.add_argument("--keep", type=Path, help="Write the cases here (else a temp dir).")
    parser.add_argument("--repeat", type=int, default=3,
                        help="Measured runs of each case after the warm-up (the median is kept).")
    args = parser.parse_args()
    if args.repeat < 1:
        parser.error("--repeat: at least 1")
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.keep or Path(tmp)
        for name in args.case or list(CASES):
            row = run(name, folder, args.repeat)
            print(json.dumps({k: round(v, 4) if isinstance(v, float) and math.isfinite(v)
                              else v for k, v in row.items()}), flush=True)


if __name__ == "__main__":
    main()
