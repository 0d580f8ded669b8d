"""CPFIBA settings side by side: quality over seeded runs and CPU time, in one process.

    python -m bench.cpfiba_settings --scenario paper-2d '{}' '{"push_every": 1}' ...

Each argument is a JSON object of CPFIBA parameters (``{}`` is the default); the first is the
baseline. Per setting: feasible runs, runs within 1 % of the scenario's reference J, median and
IQR of J, the rank-sum p of its J against the baseline's (seeds 0..runs-1 at the paper budget,
2 790 evaluations), and the CPU time per run. The settings take turns, round after round, on
seeds 0..9, and each keeps its fastest round, so a slow spell of the machine falls on all of them.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
from scipy.stats import mannwhitneyu

from uavplan.optimize import Termination, make_optimizer

from .harness import PAPER_BUDGET, POPULATION, build_problem, build_scenario, cpu_time, setup_process

TIMED_SEEDS = 10


def main() -> None:
    """Print one line per setting, then the CPU times and their ratios to the baseline."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("settings", nargs="+", help="JSON objects of CPFIBA parameters")
    parser.add_argument("--scenario", default="paper-2d")
    parser.add_argument("--runs", type=int, default=30)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    setup_process()
    settings = [json.loads(text) for text in args.settings]
    scenario = build_scenario(args.scenario)
    problem = build_problem(args.scenario, scenario.waypoints)

    def run(params: dict, seed: int):
        return make_optimizer("cpfiba", population=POPULATION, **params).run(
            problem, Termination(max_evals=PAPER_BUDGET), rng=np.random.default_rng(seed))

    baseline = None
    for params in settings:
        J, feasible, success = [], 0, 0
        for seed in range(args.runs):
            res = run(params, seed)
            ok = bool(problem.evaluate(res.x[None]).feasible[0])
            J.append(res.fun)
            feasible += ok
            success += ok and res.fun <= 1.01 * scenario.reference_cost
        p = 1.0 if baseline is None else mannwhitneyu(J, baseline).pvalue
        baseline = J if baseline is None else baseline
        q1, median, q3 = np.percentile(J, [25, 50, 75])
        print(f"{args.scenario} {json.dumps(params)}: feasible {feasible}/{args.runs}, within 1 % "
              f"{success}/{args.runs}, median J {median:.3f} (IQR {q1:.3f}-{q3:.3f}), p {p:.2f}",
              flush=True)
    fastest = [np.inf] * len(settings)
    for _ in range(args.rounds):
        for i, params in enumerate(settings):
            t = cpu_time()
            for seed in range(TIMED_SEEDS):
                run(params, seed)
            fastest[i] = min(fastest[i], (cpu_time() - t) / TIMED_SEEDS)
    for params, seconds in zip(settings, fastest, strict=True):
        print(f"{args.scenario} {json.dumps(params)}: {1e3 * seconds:.1f} ms per run "
              f"({seconds / fastest[0]:.3f} x the first)")


if __name__ == "__main__":
    main()
