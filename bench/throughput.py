"""Batch cost-evaluation throughput (paths per CPU second, one core) and how it scales.

    python -m bench.throughput [--repeats 7] [--quick]

Measures paper-2d and paper-3d at N = 90 (the paper's population), then scaling with the number
of waypoints (10 → 200), of threats (10 → 1000, random disks on paper-2d's field) and of the
population (10 → 10 000). Each figure is the median over repeats of a timed loop.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from uavplan.model.problem import PathProblem
from uavplan.model.scenario import Threat
from uavplan.model.scenario_file import load_scenario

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


def measure(repeats: int, quick: bool) -> dict[str, list[tuple[str, float]]]:
    """Every table's rows: (label, paths/s)."""
    p2, p3 = load_scenario("paper-2d"), load_scenario("paper-3d")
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
    lines = [f"Median of {repeats} repeats, paths per CPU second.", ""]
    for title, entries in measure(repeats, args.quick).items():
        lines += [f"| {title} | paths/s | µs/path |", "|---|---:|---:|"]
        lines += [f"| {k} | {v:,.0f} | {1e6 / v:.1f} |" for k, v in entries]
        lines.append("")
    write_result("throughput", "\n".join(lines))


if __name__ == "__main__":
    main()
