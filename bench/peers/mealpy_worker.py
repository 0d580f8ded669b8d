"""mealpy runs, executed inside bench/.venv-mealpy (mealpy 3.0.3 pins numpy <= 1.26.0).

The worker builds the very same PathProblem from uavplan's source (PYTHONPATH, no install),
wraps it in the same CountingObjective, and prints one JSON line per run, with the objective's
fingerprint so the harness can verify that numpy 1.26 computes the same objective.
Job (JSON on stdin): {"scenario", "waypoints", "method", "runs": [{"seed", "budget",
"cpu_limit", "initial"}]}: per run the search's evaluation budget, its CPU limit (None: none)
and the starting population (None: mealpy's own uniform draw; a +help run passes the pipeline's
seeded population, built and timed by the harness, which also runs the closing polish).
"""

from __future__ import annotations

import json
import sys
from typing import Any

import numpy as np

from ..harness import POPULATION, CountingObjective, build_problem, fingerprint, timed_run
from .methods import BAT_PAPER

BIG_EPOCH = 100_000  # mealpy's largest epoch count; the evaluation budget (max_fe) stops it


def _model(name: str) -> Any:
    from mealpy import BA
    # mealpy rejects the paper's frequency range [0, 2] (it requires pf_max in [5, 20]), so the
    # frequencies stay at mealpy's defaults; loudness and pulse rate take the paper's values.
    if name == "mealpy-ba":
        return BA.OriginalBA(epoch=BIG_EPOCH, pop_size=POPULATION, loudness=BAT_PAPER["loudness"],
                             pulse_rate=BAT_PAPER["pulse_rate"])
    if name == "mealpy-aba":
        return BA.AdaptiveBA(epoch=BIG_EPOCH, pop_size=POPULATION)
    if name == "mealpy-devba":
        return BA.DevBA(epoch=BIG_EPOCH, pop_size=POPULATION, pulse_rate=BAT_PAPER["pulse_rate"])
    raise ValueError(f"unknown mealpy method {name}")


def _runner(name: str, initial: list[list[float]] | None) -> Any:
    def run(obj: CountingObjective, seed: int) -> dict[str, Any]:
        from mealpy import FloatVar
        problem = {"obj_func": obj.single, "minmax": "min", "log_to": None,
                   "bounds": FloatVar(lb=obj.lower.tolist(), ub=obj.upper.tolist())}
        start = None if initial is None else np.asarray(initial, dtype=float)
        best = _model(name).solve(problem, termination={"max_fe": obj.budget}, seed=seed,
                                  starting_solutions=start)
        return {"lib_best": float(best.target.fitness)}
    return run


def main() -> int:
    """Read the job, run every seed, stream JSON lines to stdout."""
    job = json.load(sys.stdin)
    import mealpy
    problem = build_problem(job["scenario"], job["waypoints"])
    fp = fingerprint(problem)
    name = job["method"]
    for run in job["runs"]:
        seed = int(run["seed"])
        obj = CountingObjective(problem, int(run["budget"]), cpu_limit=run.get("cpu_limit"))
        try:
            rec = timed_run(obj, _runner(name, run.get("initial")), seed)
        except Exception as exc:  # one failed run must not hide the others
            rec = {"seed": seed, "error": f"{type(exc).__name__}: {exc}"}
        rec.update(method=name, fingerprint=fp, dims=problem.dims,
                   library_version=f"mealpy {mealpy.__version__}, numpy {np.__version__}")
        print(json.dumps(rec), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
