"""The geometry our pipeline adds, offered to every method: "<method>+help" rows, and the
pipeline itself as a benchmark method ("uavplan").

A +help run is the bare method with two changes, all of it counted:

1. its initial population is the pipeline's: the seed stage's routes first
   (uavplan.planning.seed.seed_routes), then uniform rows from the run's generator
   (numpy.random.default_rng(seed)), those rows band-relaxed when Stages.default() has the
   band. Our own optimizers get the seed rows alone, as the pipeline passes them, and fill the
   rest their own way (CPFIBA by its guided start); the seed stage's CPU time (and the band's)
   is added to the run's cpu_s, and the trace is shifted by it.
2. it ends with the pipeline's polish stage (uavplan.planning.polish.polish_best): a short
   polish of its best point and of each promising seed route in another class, then a full
   polish of the best of them, given the evaluations left; they are added to the run's nfev.

The budget is shared. The search gets the budget less a *polish reserve*: the median
evaluations the polish stage spends on that scenario, measured once per scenario on
RESERVE_SEEDS seeds with no evaluation cap, in the default pipeline (``plan(scenario, seed)``:
the default 30 iterations, then the polish to its own end) and in ``seed+polish`` (the polish
from the seed routes alone), the larger of the two. It is measured uncapped because under
``max_evals = 2 790`` the default pipeline's search spends the whole budget and its polish gets
nothing, so a capped measurement would say 0; uncapped, it says what the polish needs when it
is free to finish. The seed+polish measure is there because a +help run's polish starts from
the seed routes when its method finds nothing better, and from them it needs more than the
default pipeline's polish (paper-3d: ~1 500 evaluations to reach the low basin against the
default's median 1 074; with the default's figure alone the +help rows stopped at 186.19, and
whether they got there had hung on how their search's budget rounded to whole batches). In
equal-CPU mode the reserve is the polish's median CPU time instead (the larger too), and
the polish gets the CPU time left, converted to evaluations at the measured polish's CPU cost
per evaluation (polish() has only a wall-clock limit, which on a loaded machine would stop it
well short of its CPU share).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..harness import POPULATION, cpu_time

#: Seeds of the uncapped default pipeline that the polish reserve is the median over.
RESERVE_SEEDS = 5
#: Fewest evaluations left for the closing polish to run at all.
POLISH_MINIMUM = 10


@dataclass(frozen=True)
class Start:
    """A +help run's initial population: X (population, dims), of which the first ``routes``
    rows are the seed routes; cpu_s is what building it cost (seed stage and band)."""

    X: np.ndarray
    routes: int
    cpu_s: float
    wall_s: float
    promising: int = 0  # the first this many routes are worth polishing (Seeds.promising)

    @property
    def seeds(self) -> np.ndarray:
        """The seed routes alone (what the pipeline passes to our own optimizers)."""
        return self.X[:self.routes]


def seeded_start(problem: Any, seed: int, population: int = POPULATION) -> Start:
    """The pipeline's initial population for this run, timed."""
    from uavplan.model.guidance import PotentialField
    from uavplan.planning.planner import BAND_MODE, BAND_STEPS
    from uavplan.planning.seed import seed_routes
    from uavplan.planning.stages import Stages

    started, wall = cpu_time(), time.perf_counter()
    found = seed_routes(problem)
    routes = found.X[:population]
    rng = np.random.default_rng(seed)
    lower, upper = np.asarray(problem.lower, float), np.asarray(problem.upper, float)
    X = lower + rng.random((population, problem.dims)) * (upper - lower)
    if Stages.default().band:
        rest = X[len(routes):]
        band = PotentialField(problem.encoding, problem.cost, BAND_MODE)
        for _ in range(BAND_STEPS):
            rest = rest + band(rest, 1.0, 1.0)
        X[len(routes):] = rest
    X[:len(routes)] = routes
    X = np.minimum(np.maximum(X, lower), upper)
    return Start(X, len(routes), cpu_time() - started, time.perf_counter() - wall,
                 min(found.promising, len(routes)))


def pipeline_profile(scenario: Any, seeds: int = RESERVE_SEEDS) -> dict[str, float]:
    """The polish reserve of the +help rows, over ``seeds`` seeds: the median polish evaluations
    and CPU seconds of the uncapped default pipeline or of the uncapped ``seed+polish`` (the
    closing polish from the seed routes alone, what a +help run's polish does when its method
    adds nothing), whichever is larger; and the default pipeline's median total CPU seconds."""
    from uavplan.planning.planner import plan

    def polish_medians(algorithm: str) -> tuple[float, float, float]:
        evals, polish_s, total_s = [], [], []
        for seed in range(seeds):
            p = plan(scenario, algorithm=algorithm, seed=seed)
            stage = next((s for s in p.stages if s.name == "polish"), None)
            evals.append(stage.evaluations if stage else 0)
            polish_s.append(stage.cpu_s if stage else 0.0)
            total_s.append(p.cpu_s)
        return float(np.median(evals)), float(np.median(polish_s)), float(np.median(total_s))

    default_evals, default_s, total_s = polish_medians("cpfiba")
    seeded_evals, seeded_s, _ = polish_medians("seed+polish")
    return {"polish_evals": max(default_evals, seeded_evals),
            "polish_cpu_s": max(default_s, seeded_s), "pipeline_cpu_s": total_s,
            "default_polish_evals": default_evals, "seeded_polish_evals": seeded_evals,
            "seeds": seeds}


def finish_with_polish(problem: Any, rec: dict[str, Any], budget: int, start: Start,
                       evals_left: int | None = None) -> dict[str, Any]:
    """The pipeline's polish stage from the run's best point and the start's promising seed
    routes, with the evaluations it has left (``evals_left`` when given, else the budget less
    those counted); fold the result into the record: nfev, cpu_s, time_s, J, the breakdown
    and the trace."""
    from uavplan.planning.polish import polish_best

    left = budget - min(rec.get("nfev_counted", rec["nfev"]), budget)
    if evals_left is not None:
        left = min(left, evals_left)
    if rec.get("x") is None or left < POLISH_MINIMUM:
        rec["polish"] = {"evaluations": 0, "cpu_s": 0.0, "improved": False,
                         "message": "nothing left to polish with"}
        return rec
    cpu0, wall0 = cpu_time(), time.perf_counter()
    result = polish_best(problem, np.asarray(rec["x"], dtype=float), float(rec["J"]),
                         start.seeds[:start.promising], max_evals=left)
    cpu, wall = cpu_time() - cpu0, time.perf_counter() - wall0
    rec["nfev"] += result.evaluations
    rec["nfev_counted"] = rec.get("nfev_counted", 0) + result.evaluations
    rec["cpu_s"] += cpu
    rec["time_s"] += wall
    rec["polish"] = {"evaluations": result.evaluations, "cpu_s": cpu,
                     "improved": bool(result.objective < rec["J"]),
                     "message": f"{result.starts} starts screened, the best refined"}
    if result.objective < rec["J"]:
        ev = problem.evaluate(result.x[None])
        rec.update(J=float(result.objective), feasible=bool(ev.feasible[0]),
                   path_length=float(ev.path_length[0]), x=[float(v) for v in result.x],
                   cost={"total": float(ev.total[0]), "length": float(ev.length[0]),
                         "threat": float(ev.threat[0]), "fuel": float(ev.fuel[0])})
        rec["trace"].append([rec["cpu_s"], rec["nfev_counted"], rec["J"], rec["feasible"]])
    return rec


def shift_trace(rec: dict[str, Any], start: Start) -> dict[str, Any]:
    """Add the work done before the search (the seeded start) to the record's CPU and wall
    times, and shift its trace by it."""
    cpu_s = start.cpu_s
    rec["cpu_s"] = rec.get("cpu_s", 0.0) + cpu_s
    rec["time_s"] = rec.get("time_s", 0.0) + start.wall_s
    rec["seed_cpu_s"] = cpu_s
    rec["trace"] = [[t + cpu_s, *rest] for t, *rest in rec.get("trace", [])]
    return rec


def pipeline_run(scenario: Any, seed: int, **kwargs: Any) -> dict[str, Any]:
    """One plan() of the default stages, measured by its own accounting, in the layout of a
    CountingObjective record: J is the polyline's J + ρ·V; the trace is plan.trace (its
    feasibility per point is not recorded: None); flown_* describe the flown path."""
    from uavplan.planning.planner import plan

    p = plan(scenario, seed=seed, **kwargs)
    ev, flown = p.evaluation, p.flown
    trace = [] if p.trace is None else [
        [float(t), int(n), float(j), None] for t, n, j in
        zip(p.trace.cpu_s, p.trace.evaluations, p.trace.objective, strict=True)]
    rec: dict[str, Any] = {
        "seed": seed, "cpu_s": p.cpu_s, "time_s": p.time_s, "nfev": p.evaluations,
        "nfev_counted": p.evaluations, "J": float(ev.objective[0]),
        "feasible": p.polyline_feasible, "path_length": float(ev.path_length[0]),
        "cost": {"total": float(ev.total[0]), "length": float(ev.length[0]),
                 "threat": float(ev.threat[0]), "fuel": float(ev.fuel[0])},
        "x": None if p.x is None else [float(v) for v in p.x], "trace": trace,
        "label": p.algorithm, "iterations": p.iterations,
        "stages": [s.to_dict() for s in p.stages]}
    if flown is not None:
        rec.update(flown_feasible=flown.feasible, flown_source=flown.source,
                   flown_length=float(flown.evaluation.length[0]),
                   flown_J=float(flown.evaluation.objective[0]))
    return rec
