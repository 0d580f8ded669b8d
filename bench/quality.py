"""Quality and overhead of BA, DEBA and CPFIBA at the paper's budget, over many seeds.

    python -m bench.quality [--runs 30] [--scenarios paper-2d,paper-3d]

For every scenario and algorithm: feasible count, median / best / worst J, median path length and
its ratio to the exact geodesic (2D), median CPU time per run and its split into the objective,
the potential field and the rest. Then a one-sided Wilcoxon rank-sum test that CPFIBA's J is
lower than each other algorithm's.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
from scipy.stats import mannwhitneyu

from uavplan.model.shortest import scenario_geodesic
from uavplan.optimize import Termination, make_optimizer

from .harness import (
    PAPER_BUDGET,
    POPULATION,
    RESULTS,
    CountingObjective,
    build_problem,
    setup_process,
    timed_run,
    write_result,
)

ALGORITHMS = ("ba", "deba", "cpfiba")


def one_run(problem, algorithm: str, seed: int) -> dict:
    """One paper-budget run, measured by the counting objective."""
    def run(obj: CountingObjective, s: int) -> dict:
        res = make_optimizer(algorithm, population=POPULATION).run(
            obj, Termination(max_evals=PAPER_BUDGET), rng=np.random.default_rng(s))
        return {"nit": res.nit}

    rec = timed_run(CountingObjective(problem, PAPER_BUDGET), run, seed)
    return {"algorithm": algorithm, **{k: rec[k] for k in ("seed", "feasible", "J", "path_length",
                                                           "cpu_s", "eval_s", "field_s", "nfev")}}


def table(rows: list[dict], geodesic: float | None) -> list[str]:
    """Markdown rows, one per algorithm."""
    out = ["| algorithm | feasible | median J + ρ·V | best | worst | median length |"
           " length / geodesic | CPU ms per run | objective | field | rest |",
           "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for alg in ALGORITHMS:
        r = [x for x in rows if x["algorithm"] == alg]
        J = np.array([x["J"] for x in r])
        L = np.median([x["path_length"] for x in r])
        ratio = f"{L / geodesic:.4f}" if geodesic else "–"
        cpu, ev, fi = (1e3 * np.median([x[k] for x in r]) for k in ("cpu_s", "eval_s", "field_s"))
        out.append(f"| {alg.upper()} | {sum(x['feasible'] for x in r)}/{len(r)} |"
                   f" {np.median(J):.3f} | {J.min():.3f} | {J.max():.3f} | {L:.2f} | {ratio} |"
                   f" {cpu:.1f} | {ev:.1f} | {fi:.1f} | {cpu - ev - fi:.1f} |")
    return out


def main() -> None:
    """Run, write bench/results/quality.md and quality.jsonl."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=30)
    parser.add_argument("--scenarios", default="paper-2d,paper-3d")
    args = parser.parse_args()
    setup_process()
    lines = [f"N = {POPULATION}, budget {PAPER_BUDGET} evaluations, D = 20, seeds"
             f" 0..{args.runs - 1}; medians over the runs.", ""]
    all_rows = []
    for name in args.scenarios.split(","):
        problem = build_problem(name)
        geodesic = scenario_geodesic(problem.scenario)
        # seed by seed, each algorithm in turn, so a slow spell of the machine hits all alike
        rows = [one_run(problem, alg, seed) for seed in range(args.runs) for alg in ALGORITHMS]
        all_rows += [{"scenario": name, **r} for r in rows]
        lines += [f"### {name}" + (f" (exact geodesic {geodesic:.3f})" if geodesic else ""), ""]
        lines += table(rows, geodesic)
        cp = [x["J"] for x in rows if x["algorithm"] == "cpfiba"]
        for other in ("ba", "deba"):
            o = [x["J"] for x in rows if x["algorithm"] == other]
            p = mannwhitneyu(cp, o, alternative="less").pvalue
            lines.append(f"\nMann–Whitney U, CPFIBA J < {other.upper()} J: p = {p:.3g}")
        lines.append("")
    write_result("quality", "\n".join(lines))
    (RESULTS / "quality.jsonl").write_text("".join(json.dumps(r) + "\n" for r in all_rows))


if __name__ == "__main__":
    main()
