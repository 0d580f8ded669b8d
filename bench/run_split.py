"""Where one optimizer run's CPU time goes: the batch objective, the potential field, the rest.

    python bench/run_split.py [--scenario paper-2d] [--algorithm cpfiba] [--runs 20] [--repeats 5]

Each call to the problem and to its guidance hook is timed with the process CPU clock; "rest" is
the run's time outside both (the algorithm's own work). Seeds 0..runs-1 at the paper budget
(2 700 evaluations); the figures are per run, from the fastest of the repeats (the least
disturbed by other work on the machine).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from peers_objective import build_problem, build_scenario

from uavplan.optimize import Termination, make_optimizer
from uavplan.problem import PathProblem


class TimedProblem:
    """A PathProblem whose objective and guidance calls add up their CPU time."""

    def __init__(self, problem: PathProblem) -> None:
        self.problem = problem
        self.lower, self.upper, self.dims = problem.lower, problem.upper, problem.dims
        self.objective_s = self.guidance_s = 0.0
        self.objective_calls = self.guidance_calls = 0

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """The batch objective, timed."""
        t = time.process_time()
        y = self.problem(X)
        self.objective_s += time.process_time() - t
        self.objective_calls += 1
        return y

    def guidance(self, X: np.ndarray, attract: float, repel: float) -> np.ndarray:
        """The potential-field hook, timed."""
        t = time.process_time()
        G = self.problem.guidance(X, attract, repel)
        self.guidance_s += time.process_time() - t
        self.guidance_calls += 1
        return G


def main() -> None:
    """Print one line: ms per run in total, in the objective, in the field and the rest."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper-2d")
    parser.add_argument("--algorithm", default="cpfiba")
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    problem = build_problem(args.scenario, build_scenario(args.scenario).waypoints)
    best = None
    for repeat in range(args.repeats + 1):  # the first round warms up and is not kept
        timed = TimedProblem(problem)
        t = time.process_time()
        for seed in range(args.runs):
            make_optimizer(args.algorithm, population=90).run(
                timed, Termination(max_evals=2700), rng=np.random.default_rng(seed))
        total = time.process_time() - t
        if repeat and (best is None or total < best[0]):
            best = (total, timed)
    assert best is not None
    total, timed = best
    n = args.runs
    print(f"{args.scenario} {args.algorithm}: {1e3 * total / n:.1f} ms per run = objective "
          f"{1e3 * timed.objective_s / n:.1f} ({timed.objective_calls // n} calls) + field "
          f"{1e3 * timed.guidance_s / n:.1f} ({timed.guidance_calls // n} calls) + rest "
          f"{1e3 * (total - timed.objective_s - timed.guidance_s) / n:.1f}")


if __name__ == "__main__":
    main()
