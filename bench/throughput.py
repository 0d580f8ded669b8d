"""Batch cost-evaluation throughput (paths per CPU second, one core) and how it scales.

    python -m bench.throughput [--repeats 7] [--quick]

Measures paper-2d and paper-3d at N = 90 (the paper's population), then scaling with the number
of waypoints (10 → 200), of threats (10 → 1000, random disks on paper-2d's field) and of the
population (10 → 10 000). Each figure is the median over repeats of a timed loop, through the
plain API a notebook uses, ``PathProblem(load_scenario(name))(X)``: no process tuning beyond one
BLAS thread, after a warm-up that a long run also has behind it (compiled peaks clearance).
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from uavplan.airspace.zones import oriented
from uavplan.model.problem import PathProblem
from uavplan.model.scenario import Threat, Zone
from uavplan.model.scenario_file import load_scenario
from uavplan.terrain.ground import COMPILE_AFTER_SAMPLES, compiled_sampling

from .harness import POPULATION, median_rate, setup_process, write_result


def paths_per_second(problem: PathProblem, population: int, repeats: int) -> float:
    """Median paths per CPU second of problem(X) on a random population inside the bounds."""
    X = np.random.default_rng(0).uniform(problem.lower, problem.upper,
                                         (population, problem.dims))
    return median_rate(lambda: problem(X), population, repeats)


def random_threats(count: int, seed: int = 0) -> tuple[Threat, ...]:
    """Small random disks on paper-2d's field that keep clear of start and goal."""
    rng = np.random.default_rng(seed)
    out: list[Threat] = []
    while len(out) < count:
        c = rng.uniform(0, 100, 2)
        r = rng.uniform(0.5, 2.0)
        if np.hypot(*c) > r + 1 and np.hypot(c[0] - 80, c[1] - 100) > r + 1:
            out.append(Threat((float(c[0]), float(c[1])), float(r), float(rng.uniform(1, 10))))
    return tuple(out)


def random_zones(count: int, vertices: int, convex: bool, seed: int = 0,
                 floor: float | None = None, top: float | None = None) -> tuple[Zone, ...]:
    """Random polygonal zones on paper-2d's field (radius 1–4, clear of start and goal):
    regular-ish convex polygons, or star-shaped concave ones (radii varying by half)."""
    rng = np.random.default_rng(seed)
    out: list[Zone] = []
    while len(out) < count:
        c, r = rng.uniform(5, 95, 2), rng.uniform(1.0, 4.0)
        if np.hypot(*c) <= r + 1 or np.hypot(c[0] - 80, c[1] - 100) <= r + 1:
            continue
        if convex:
            angle = np.linspace(0, 2 * np.pi, vertices, endpoint=False) + rng.uniform(0, np.pi)
            radius = np.full(vertices, r)
        else:
            angle = np.sort(rng.uniform(0, 2 * np.pi, vertices))
            radius = r * (1 - 0.5 * rng.uniform(0, 1, vertices))
        ring = c + np.column_stack([radius * np.cos(angle), radius * np.sin(angle)])
        out.append(Zone(oriented(ring), floor=floor, top=top))
    return tuple(out)


def warm_up(problem: PathProblem) -> None:
    """Evaluate random populations of a terrain scenario until the peaks clearance runs
    compiled, as it does in any run past its first COMPILE_AFTER_SAMPLES samples."""
    X = np.random.default_rng(1).uniform(problem.lower, problem.upper, (POPULATION, problem.dims))
    for _ in range(COMPILE_AFTER_SAMPLES // (POPULATION * problem.waypoints) + 1):
        if compiled_sampling(0):
            return
        problem(X)


def measure(repeats: int, quick: bool) -> dict[str, list[tuple[str, float]]]:
    """Every table's rows: (label, paths/s)."""
    p2, p3 = load_scenario("paper-2d"), load_scenario("paper-3d")
    warm_up(PathProblem(p3))
    rows: dict[str, list[tuple[str, float]]] = {}
    rows[f"headline (N = {POPULATION}, D = 20)"] = [
        ("paper-2d", paths_per_second(PathProblem(p2), POPULATION, repeats)),
        ("paper-3d", paths_per_second(PathProblem(p3), POPULATION, repeats))]
    waypoints = [10, 50] if quick else [10, 20, 50, 100, 200]
    for name, scn in (("paper-2d", p2), ("paper-3d", p3)):
        rows[f"{name}: waypoints D (N = {POPULATION})"] = [
            (str(d), paths_per_second(PathProblem(scn, waypoints=d), POPULATION, repeats))
            for d in waypoints]
    threats = [10, 100] if quick else [10, 30, 100, 300, 1000]
    rows[f"2D: threats K (N = {POPULATION}, D = 20)"] = [
        (str(k), paths_per_second(PathProblem(replace(p2, threats=random_threats(k))),
                                  POPULATION, repeats)) for k in threats]
    zones = [("convex", True), ("concave", False)]
    rows[f"polygon zones: 50 of 20 vertices (N = {POPULATION}, D = 20)"] = [
        (f"{label} 2D", paths_per_second(PathProblem(replace(p2, zones=random_zones(
            50, 20, convex))), POPULATION, repeats)) for label, convex in zones] + [
        (f"{label} 3D prisms (floor 20, top 80)", paths_per_second(PathProblem(replace(
            p3, zones=random_zones(50, 20, convex, floor=20.0, top=80.0))), POPULATION,
            repeats)) for label, convex in zones]
    edges = [5, 20] if quick else [5, 10, 20, 40, 80]
    rows[f"2D polygon zones: vertices per zone (50 convex zones, N = {POPULATION})"] = [
        (str(v), paths_per_second(PathProblem(replace(p2, zones=random_zones(50, v, True))),
                                  POPULATION, repeats)) for v in edges]
    populations = [10, 1000] if quick else [10, 100, 1000, 10_000]
    for name, scn in (("paper-2d", p2), ("paper-3d", p3)):
        rows[f"{name}: population N (D = 20)"] = [
            (str(n), paths_per_second(PathProblem(scn), n, repeats)) for n in populations]
    return rows


def main() -> None:
    """Measure and write bench/results/throughput.md."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--quick", action="store_true", help="fewer sizes, 3 repeats")
    args = parser.parse_args()
    setup_process()
    repeats = 3 if args.quick else args.repeats
    lines = [f"Median of {repeats} repeats, paths per CPU second, through the plain API"
             " (PathProblem(load_scenario(name))(X); no malloc or other process tuning, one"
             " BLAS thread).", ""]
    for title, entries in measure(repeats, args.quick).items():
        lines += [f"| {title} | paths/s | µs/path |", "|---|---:|---:|"]
        lines += [f"| {k} | {v:,.0f} | {1e6 / v:.1f} |" for k, v in entries]
        lines.append("")
    write_result("throughput", "\n".join(lines))


if __name__ == "__main__":
    main()
