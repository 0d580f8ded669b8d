"""Best-known costs of the generated maps, by a long search independent of any single plan.

    python -m bench.references --family 10 --family3d 10 [--restarts 4] [--evals 12000]
    python -m bench.references --family 0 --family3d 0 --terrain3d 12 --restarts 10 --evals 30000

For every map: `uavplan reference`'s search (every seed route and each of ``restarts``
pipeline runs of ``evals`` evaluations, all polished to convergence) and, beside it, a long
CMA-ES run polished the same way; the best feasible J wins. Written to bench/references.json
(map name → J), which the ablation and the peers tables read to count successes.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from uavplan.experiment.reference import LONG_POLISH, compute_reference
from uavplan.model.problem import PathProblem
from uavplan.planning.polish import polish

from .family import family, family3d, terrain3d
from .harness import build_scenario, setup_process

OUT = Path(__file__).with_name("references.json")
#: The CMA-ES run beside the reference search: evaluations, initial step (share of the box).
CMA_EVALS, CMA_SIGMA = 25_000, 0.3


def cma_best(problem: PathProblem, seed: int) -> float | None:
    """A long CMA-ES run in the unit cube from the box centre, then a long polish: the best
    feasible J (None when infeasible)."""
    import cma

    lo, span = problem.lower, problem.upper - problem.lower
    es = cma.CMAEvolutionStrategy(np.full(problem.dims, 0.5), CMA_SIGMA,
                                  {"bounds": [0.0, 1.0], "seed": seed + 1, "verbose": -9,
                                   "maxfevals": CMA_EVALS})
    while not es.stop():
        U = np.clip(np.asarray(es.ask()), 0.0, 1.0)
        es.tell(list(U), problem(lo + U * span).tolist())
    x = lo + np.clip(np.asarray(es.result.xbest), 0.0, 1.0) * span
    result = polish(problem, x, max_iter=LONG_POLISH)
    ev = problem.evaluate(result.x[None])
    return float(ev.total[0]) if bool(ev.feasible[0]) else None


def main() -> None:
    """Compute the references of the requested maps, keeping those already in the file."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--family", type=int, default=10)
    p.add_argument("--family3d", type=int, default=10)
    p.add_argument("--terrain3d", type=int, default=0,
                   help="maps of each half of the widened 3D family (bench/family.py)")
    p.add_argument("--restarts", type=int, default=4)
    p.add_argument("--evals", type=int, default=12_000)
    p.add_argument("--force", action="store_true", help="recompute maps already in the file")
    args = p.parse_args()
    setup_process()
    refs = json.loads(OUT.read_text()) if OUT.exists() else {}
    widened = [*terrain3d(args.terrain3d, "tune"), *terrain3d(args.terrain3d, "held-out")]
    for spec in [*family(args.family), *family3d(args.family3d), *widened]:
        scenario = build_scenario(spec)
        if scenario.name in refs and not args.force:
            continue
        found = [compute_reference(scenario, restarts=args.restarts, evals=args.evals,
                                   seed=1000).cost,
                 cma_best(PathProblem(scenario), seed=0)]
        refs[scenario.name] = min(v for v in found if v is not None)
        OUT.write_text(json.dumps(refs, indent=1, sort_keys=True) + "\n")
        print(f"{scenario.name}: {refs[scenario.name]:.6f}", flush=True)


if __name__ == "__main__":
    main()
