"""plan(): the planning pipeline, one named stage after the other, every stage accounted for.

    seed (distinct routes) → band (the initial population drawn taut) → search (any registered
    optimizer) → polish (local refinement on the exact J) → smooth → flown path

Each optional stage is switchable (planning/stages.py); the search is the registered algorithm
itself, unchanged. Work the evaluation counter does not see (the seed graph, the potential
field) is reported in CPU time beside the evaluations, and every stage's time is also expressed
in evaluations at the search's own cost per evaluation. Randomness comes from one generator
made from the seed, so the same seed gives the same plan, bit for bit.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from functools import cache, cached_property
from typing import Any

import numpy as np
from threadpoolctl import ThreadpoolController

from ..errors import UserError
from ..model.cost import CostModel, Evaluation
from ..model.guidance import PotentialField
from ..model.problem import PathProblem
from ..model.scenario import Scenario
from ..model.scenario_file import load_scenario
from ..model.schedule import path_profile
from ..optimize import DEFAULT_ITERATIONS, DEFAULT_POPULATION, Progress, Termination
from .flown import Flown, flown_path
from .metrics import FlightMetrics, flight_metrics
from .polish import MAX_ITER, polish_best
from .seed import ROUTE_CLASSES, route_decision, seed_routes
from .smoothing import SAMPLES_PER_SEGMENT, Smoothed, smooth_path
from .stages import PlanMethod, StageReport, Stages, parse_method
from .timed_seed import with_timed_variants

#: Time-to-target thresholds: J + ρ·V ≤ factor × the scenario's reference cost.
TARGETS = {"1%": 1.01, "0.1%": 1.001}
#: Band steps (ε = σ = 1) the band stage applies to the drawn initial paths, and their field
#: ("band": the exact solve; "jacobi" for the ablation's comparison).
BAND_STEPS = 3
BAND_MODE = "band"
#: Whether the seed stage adds time-aware variants of its routes where the airspace is timed
#: (planning.timed_seed; plan(..., timed_seeds=...) overrides; bench/time.py measures it).
TIMED_SEEDS = True
#: Above this many decision variables the polish is skipped: SLSQP solves a dense least-squares
#: subproblem per iteration (D = 200 in 2D: 1.6 s per plan; D = 1000 would take minutes).
POLISH_MAX_VARIABLES = 400
#: Under a time limit: the share kept back for smoothing and the flown path, and the shares of
#: what is left that the seed stage and (before a polish) the search may take; the band stage
#: runs only while that much is left. The seed stage's share is the larger: its exact geodesic
#: (2D) is what a plan under a short deadline is made of (paper-2d at 0.05 s on a loaded
#: machine: with 0.3 the geodesic ran out of time and the plan was infeasible). The reserve
#: was 0.3 before the smoothing was budgeted (plans under 1 s returned 0.1–0.25 s early).
RESERVE = 0.15
SEED_SHARE = 0.6
#: In 2D the seed stage's exact geodesic is what the flown path is made of even when nothing
#: after it runs (the taut route of its class): it may take nearly all of the time left.
SEED_SHARE_2D = 0.9
SEARCH_SHARE = 0.5
BAND_SHARE = 0.5
#: Under an evaluation budget (max_evals), the share the search may spend before a polish: the
#: rest is the polish's (the default pipeline's polish takes about 500 evaluations in 2D and 1 500
#: in 3D; without a reserve it got none, and paper-3d at 2 790 evaluations fell from 28/30 runs
#: within 1 % of the reference to 0/30, bench/peers/'s uavplan-reserve row).
EVAL_SEARCH_SHARE = 0.5
#: Under a time limit the polish starts only when this many of its batches (1 + 3·(dim − 1)
#: paths each) fit in the time left at the probed cost per path.
POLISH_BATCHES = 4
#: The probe's straight routes beside the direct one: shares of the altitude range (3D) or of
#: the offset range (2D, 0.5 the middle).
PROBE_SHARES = (0.1, 0.3, 0.7, 0.9)


@dataclass(frozen=True)
class Trace:
    """The best J + ρ·V of the polyline so far against CPU time and evaluations, across every
    stage: what time-to-target is read from."""

    cpu_s: np.ndarray
    evaluations: np.ndarray
    objective: np.ndarray

    def first_below(self, value: float) -> float | None:
        """CPU seconds until the best first came to ≤ value (None: never)."""
        hit = np.flatnonzero(self.objective <= value)
        return float(self.cpu_s[hit[0]]) if len(hit) else None


@dataclass(frozen=True, eq=False)
class Plan:
    """A planned path: the D-waypoint polyline the optimizers score, the path that is flown,
    their evaluations, the stages with what each cost, and the search's history."""

    scenario: Scenario
    algorithm: str  # the method's label, e.g. "cpfiba+seed+band+polish" or "cpfiba:paper"
    seed: int
    population: int
    iterations: int
    path: np.ndarray  # the polyline (D+2, dim)
    evaluation: Evaluation  # of the polyline, with the scenario's altitude term
    smoothed: Smoothed
    history: np.ndarray  # the search's best-so-far after each batch (index 0: the initial one)
    history_time: np.ndarray  # wall seconds since the search's start at each history entry
    evaluations: int  # every evaluation of every stage
    time_s: float  # wall seconds of the whole pipeline
    params: Mapping[str, Any] = field(default_factory=dict)
    x: np.ndarray | None = None  # the polyline's decision vector (None when read from a file)
    flown: Flown | None = None  # None for a plan read from a file without one
    stages: tuple[StageReport, ...] = ()
    trace: Trace | None = None
    cpu_s: float = 0.0

    @property
    def feasible(self) -> bool:
        """Whether the path that is flown meets every constraint."""
        if self.flown is not None:
            return self.flown.feasible
        return bool(self.evaluation.feasible[0])

    @property
    def polyline_feasible(self) -> bool:
        """Whether the D-waypoint polyline meets every constraint."""
        return bool(self.evaluation.feasible[0])

    @cached_property
    def metrics(self) -> FlightMetrics:
        """Flight metrics of the path that is flown (the smoothed path of a plan without one)
        at the scenario's cruise speed, computed from the points, never read from a file."""
        points = self.flown.points if self.flown is not None else self.smoothed.points
        return flight_metrics(self.scenario, points)

    @property
    def waypoints(self) -> int:
        """Number D of interior waypoints."""
        return int(self.path.shape[0] - 2)

    def time_to_target(self) -> dict[str, float | None]:
        """CPU seconds until J + ρ·V ≤ 1.01 × and ≤ 1.001 × the reference cost (None: not
        reached, or no reference)."""
        ref = self.scenario.reference_cost
        if ref is None or self.trace is None:
            return {k: None for k in TARGETS}
        return {k: self.trace.first_below(f * ref) for k, f in TARGETS.items()}

    def _smoothed_dict(self) -> dict[str, Any]:
        """The smoothed path with its cost breakdown (J of Eq. 1 and its terms)."""
        row = CostModel(self.scenario).evaluate(self.smoothed.points[None]).row(0)
        return {"points": self.smoothed.points.tolist(), "length": self.smoothed.length,
                "feasible": self.smoothed.feasible, "method": self.smoothed.method,
                "cost": row["cost"], "objective": row["objective"]}

    def to_dict(self) -> dict[str, Any]:
        """The JSON layout of `uavplan plan --json` (and plan.json)."""
        row = self.evaluation.row(0)
        out = {
            "scenario": self.scenario.name,
            "scenario_file": self.scenario.source,
            "algorithm": self.algorithm,
            "seed": self.seed,
            "population": self.population,
            "iterations": self.iterations,
            "waypoints": self.waypoints,
            "evaluations": self.evaluations,
            "time_s": self.time_s,
            "cpu_s": self.cpu_s,
            "time_to_target_s": self.time_to_target(),
            "reference_cost": self.scenario.reference_cost,
            "zone_margin": self.scenario.constraints.zone_margin,
            "departure": self.scenario.departure,
            "feasible": self.feasible,
            "metrics": self.metrics.to_dict(),
            "notes": {"cost": "J, the flight cost of Eq. (1): k1·length + k2·threat + k3·fuel",
                      "objective": "J + ρ·V: J plus the penalty ρ times the summed violations,"
                                   " what the optimizers minimise (= J when feasible)",
                      "feasible": "of the flown path (flown.points), the path exported",
                      "metrics": "of the flown path at the scenario's cruise speed (metres,"
                                 " seconds, degrees; null where they do not apply)",
                      **({"zones": f"{len(self.scenario.zones)} zones relevant,"
                                   f" {self.scenario.dropped_zones} left out (they cannot"
                                   f" touch the flight area)"}
                         if self.scenario.dropped_zones else {})},
            "cost": row["cost"],
            "objective": row["objective"],
            "violations": row["violations"],
            "path_length": row["path_length"],
            "path": self.path.tolist(),
            "polyline_feasible": row["feasible"],
            "smoothed": self._smoothed_dict(),
            "history": [float(v) for v in self.history],
            "history_time": [float(v) for v in self.history_time],
            "stages": [s.to_dict() for s in self.stages],
            "trace": None if self.trace is None else {
                "cpu_s": self.trace.cpu_s.tolist(), "evaluations": self.trace.evaluations.tolist(),
                "objective": self.trace.objective.tolist()},
            "params": dict(self.params),
        }
        if self.flown is not None:
            f = self.flown.evaluation.row(0)
            times, waits, speed = path_profile(self.scenario, self.flown.points)
            out["flown"] = {"source": self.flown.source, "points": self.flown.points.tolist(),
                            "times": times.tolist(),
                            "feasible": f["feasible"], "cost": f["cost"],
                            "objective": f["objective"], "violations": f["violations"],
                            "path_length": f["path_length"]}
            if self.scenario.allow_wait or self.scenario.min_speed or self.scenario.max_speed:
                out["flown"].update(waits=waits.tolist(), speed=speed)
        if self.scenario.origin is not None:  # geographic: lat, lon beside the local x, y
            out["path_wgs84"] = _lat_lon(self.path, self.scenario.origin)
            if self.flown is not None:
                out["flown_wgs84"] = _lat_lon(self.flown.points, self.scenario.origin)
        return out


def plan(scenario: Scenario | str, algorithm: str = "cpfiba", seed: int = 0,
         population: int = DEFAULT_POPULATION, iterations: int = DEFAULT_ITERATIONS,
         waypoints: int | None = None, smooth: bool = True, max_evals: int | None = None,
         time_limit: float | None = None, variant: str | None = None,
         stages: Stages | None = None, callback: Callable[[Progress], Any] | None = None,
         seed_paths: tuple[np.ndarray, ...] = (), **params: Any) -> Plan:
    """Plan a path through the pipeline.

    ``algorithm`` is a label: ``ALGO[:VARIANT][+seed][+band][+polish]`` (case-insensitive); a
    label without stages runs ``Stages.default()`` unless ``stages`` says otherwise (compare
    passes its labels' stages exactly). ``max_evals`` bounds the evaluations of all stages
    together; ``time_limit`` (wall seconds) the whole pipeline; ``iterations=0`` has the search
    evaluate its initial population only. ``params`` go to the search, but for four the
    pipeline takes: ``guidance_mode`` and ``band_mode`` (the fields), ``polish_iterations``
    (the full polish's SLSQP iteration limit, default MAX_ITER) and ``route_classes`` (the 3D
    seed routes' classes: "terrain", the default, or "grid", planning/seed.py).
    ``seed_paths``: routes (M, dim) from the start to the goal put first among the seed
    stage's routes (a replan's remaining route).
    """
    if time_limit is not None and not (math.isfinite(time_limit) and time_limit > 0):
        # NaN passes every comparison-based range check (the CLI's FloatRange too)
        raise UserError(f"--time-limit: must be a positive finite number of seconds, got"
                        f" {time_limit!r}")
    if isinstance(scenario, str):
        scenario = load_scenario(scenario)
    if waypoints is not None:
        scenario = scenario.with_waypoints(waypoints)
    base, *extra = algorithm.split("+")
    if variant is not None:
        base = f"{base.partition(':')[0]}:{variant}"
    method = parse_method("+".join([base, *extra]), stages)
    if stages is None and not extra:
        method = PlanMethod(method.search, Stages.default())
    # One BLAS thread while planning: every product here is small, and OpenBLAS's threads
    # make the polish's SLSQP 70× slower on a busy 2-core machine (1.1 s against 0.015 s per
    # polish of paper-2d, measured); the limit is lifted again on return.
    with _thread_pools().limit(limits=1, user_api="blas"):
        return _Pipeline(scenario, method, seed, population, iterations, smooth, max_evals,
                         time_limit, callback, params, seed_paths).run()


def warm_up(scenario: Scenario) -> None:
    """Load the compiled kernels a plan of ``scenario`` uses: numba loads each from its cache at
    the first call in a process (paper-2d's geodesic: 0.4 s of CPU), work a deadline should not
    pay for. The command line calls this before the clock of --time-limit starts (start-up)."""
    from ..airspace.geodesic import OutOfTime
    from .seed import PlanarObstacles

    ends = np.array([scenario.start, scenario.goal], dtype=float)
    CostModel(scenario).evaluate(ends[None])
    obstacles = PlanarObstacles.of(scenario)
    if obstacles.graphable:
        try:  # the first kernel calls are what loads them; the route itself is not needed
            obstacles.geodesic(ends[0, :2], ends[1, :2], deadline=time.perf_counter() + 0.01)
        except (OutOfTime, UserError):
            pass


@cache
def _thread_pools() -> ThreadpoolController:
    """The process's thread pools, found once: finding them scans the loaded libraries, 2 ms
    a plan() (measured; a replan at a 10 ms deadline calls plan() several times)."""
    return ThreadpoolController()


class _Pipeline:
    """One run of the pipeline: the stages in order, their reports, the trace."""

    def __init__(self, scenario: Scenario, method: PlanMethod, seed: int, population: int,
                 iterations: int, smooth: bool, max_evals: int | None, time_limit: float | None,
                 callback: Callable[[Progress], Any] | None, params: dict[str, Any],
                 seed_paths: tuple[np.ndarray, ...] = ()) -> None:
        self.scenario, self.method, self.seed = scenario, method, seed
        self.population, self.iterations, self.smooth = population, iterations, smooth
        self.max_evals, self.callback = max_evals, callback
        self.guidance_mode = params.pop("guidance_mode", method.search.variant.guidance)
        self.band_mode = params.pop("band_mode", BAND_MODE)
        self.polish_iterations = int(params.pop("polish_iterations", MAX_ITER))
        self.timed_seeds = bool(params.pop("timed_seeds", TIMED_SEEDS))
        self.route_classes = params.pop("route_classes", ROUTE_CLASSES)
        self.params, self.seed_paths = params, seed_paths
        self.problem = PathProblem(scenario, guidance_mode=self.guidance_mode)
        self.rng = np.random.default_rng(seed)
        self.cpu0, self.wall0 = time.process_time(), time.perf_counter()
        self.deadline = None if time_limit is None else self.wall0 + time_limit
        self.limit = time_limit
        self.reports: list[StageReport] = []
        self.trace: list[tuple[float, int, float]] = []
        self.evaluations = 0
        self.routes: tuple[np.ndarray, ...] = ()
        self.obstacles = None  # the seed stage's planar obstacles (2D), for the flown path
        # the seed stage's terrain-class routes (3D), screened by the polish only
        self.class_starts: np.ndarray | None = None
        #: wall seconds to evaluate a batch of n paths (under a time limit, from the probe)
        self.batch_cost: Callable[[float], float] | None = None
        self.probed: tuple[np.ndarray, float, float, int] = (np.zeros(0), math.inf, 0.0, 0)

    def cpu(self) -> float:
        """CPU seconds since the pipeline began."""
        return time.process_time() - self.cpu0

    def left(self, reserve: bool = False) -> float | None:
        """Wall seconds left before the time limit (None: no limit), less the reserve for the
        flown path when ``reserve``."""
        if self.deadline is None:
            return None
        return self.deadline - time.perf_counter() - (RESERVE * self.limit if reserve else 0.0)

    def short_of_time(self, share: float) -> bool:
        """True when less than ``share`` of the time limit (beyond the reserve) is left."""
        left = self.left(reserve=True)
        return left is not None and left < share * self.limit

    def note(self, objective: float) -> None:
        """Add a point to the trace when the best improves."""
        best = self.trace[-1][2] if self.trace else math.inf
        self.trace.append((self.cpu(), self.evaluations, min(best, objective)))

    def run(self) -> Plan:
        """Every stage in order, then the Plan."""
        stages, problem = self.method.stages, self.problem
        seeds, promising = self.seed_stage() if stages.seed else (np.zeros((0, problem.dims)), 0)
        band = stages.band and not self.short_of_time(BAND_SHARE) and stages.search
        probing = stages.search and self.deadline is not None and (
            self.max_evals is None or self.evals_left() >= 2 * self.population)
        fits = self.probe(seeds, 0 if band else self.guided_steps()) if probing else True
        if stages.search and not fits:  # no time for one batch: the best probed candidate
            band = False
            x, objective, search_cpu, nfev = self.probed
            history, history_time = np.array([objective]), np.zeros(1)
            self.reports.append(StageReport("search", 0, 0, 0.0, "skipped: the time left"
                                            " would not hold one batch; the best of the seeds"
                                            " and the straight route"))
        elif stages.search:
            initial = self.band_stage(seeds) if band else (seeds if len(seeds) else None)
            result, search_cpu = self.search_stage(initial, guided=not band)
            x, objective, nfev = result.x, float(result.fun), result.nfev
            history, history_time = result.history, result.history_time
        else:  # the seeds are the candidates: the best of them, then the polish
            started = self.cpu()
            f = self.problem(seeds)
            self.evaluations += len(seeds)
            search_cpu, nfev = self.cpu() - started, len(seeds)
            i = int(np.argmin(f))
            x, objective = seeds[i], float(f[i])
            self.note(objective)
            history, history_time = np.array([objective]), np.zeros(1)
            seeds = np.delete(seeds, i, axis=0)
            seed_report = self.reports[-1]  # the seeds' evaluation belongs to their stage
            self.reports[-1] = replace(seed_report, evaluations=len(f),
                                       cpu_s=seed_report.cpu_s + search_cpu)
            promising = max(0, promising - 1) if i < promising else promising
        if stages.polish and self.fits(POLISH_BATCHES * (1 + 3 * (problem.encoding.dim - 1)),
                                       reserve=True):  # (POLISH_BATCHES batches as one: loose)
            x, objective = self.polish_stage(x, objective, seeds[:promising])
        elif stages.polish:
            self.reports.append(StageReport("polish", 0, 0, 0.0, "skipped: out of time"))
        per_eval = search_cpu / max(nfev, 1)
        self.reports = [StageReport(r.name, r.evaluations, r.field_steps, r.cpu_s, r.note,
                                    r.cpu_s / per_eval if per_eval > 0 else None)
                        for r in self.reports]
        path = problem.decode(x[None])[0]
        evaluation = problem.cost.evaluate(path[None])
        started = self.cpu()
        if self.smooth and not (problem.encoding.dim == 2 and self.short_of_time(0.0)) and \
                self.fits(2 * SAMPLES_PER_SEGMENT):
            smoothed = smooth_path(problem.cost, path, deadline=self.deadline)
        else:  # out of time in 2D: the taut path is the one flown anyway
            smoothed = Smoothed(path, float(evaluation.length[0]),
                                bool(evaluation.feasible[0]), "polyline")
        flown = flown_path(self.scenario, path, smoothed, taut=self.smooth,
                           routes=self.routes, deadline=self.deadline,
                           obstacles=self.obstacles)
        self.reports.append(StageReport("smooth", 0, 0, self.cpu() - started,
                                        f"flown: {flown.source}"))
        trace = Trace(*(np.array(v) for v in zip(*self.trace, strict=False))) if self.trace else None
        params = {"variant": self.method.search.variant.name, "guidance_mode": self.guidance_mode,
                  **({"band_mode": self.band_mode} if self.method.stages.band else {}),
                  **self.params}
        ran = PlanMethod(self.method.search, replace(stages, band=band))  # what actually ran
        return Plan(self.scenario, ran.label, self.seed, self.population,
                    self.iterations, path, evaluation, smoothed, history,
                    history_time, self.evaluations, time.perf_counter() - self.wall0,
                    params, x=x, flown=flown, stages=tuple(self.reports), trace=trace,
                    cpu_s=self.cpu())

    def load(self) -> float:
        """Wall seconds per CPU second of this pipeline so far (≥ 1: the machine's load)."""
        cpu = self.cpu()
        return max(1.0, (time.perf_counter() - self.wall0) / cpu) if cpu > 0 else 1.0

    def fits(self, paths: float, reserve: bool = False) -> bool:
        """Whether evaluating ``paths`` paths in one batch (at the probed cost) fits in the
        time left (less the reserve when ``reserve``); always without a time limit."""
        left = self.left(reserve)
        return left is None or self.batch_cost is None or self.batch_cost(paths) <= left

    def guided_steps(self) -> int:
        """Potential-field steps the search's guided start takes per path (0: none)."""
        spec = self.method.search
        name = spec.algorithm.cls.guided_start
        if not name:
            return 0
        optimizer = spec.algorithm.make(self.population, spec.variant.name, **self.params)
        return int(optimizer.params.get(name, 0))

    def probe(self, seeds: np.ndarray, guided_steps: int = 0) -> bool:
        """Under a time limit, what a batch costs: the straight route evaluated alone, then
        with the seeds and straight routes beside it (other altitudes in 3D, other sides in
        2D) — the candidates when no search batch fits; from the two CPU times, an affine cost
        per batch (vectorised: jacksboro 1.3 ms for 1 path, 2.8 ms for 5, 22 ms for 50).
        Returns whether the search's first batch, with the ``guided_steps`` field steps per
        path of its guided start (timed once on the candidates), fits in the time left (the
        guided start is kept: without it 30 pop-up replans under load succeeded 27 times, with
        it 29; not counting its field steps, jacksboro at --time-limit 0.01 overran by 19 ms)."""
        problem, enc = self.problem, self.problem.encoding
        D = enc.count
        straight = np.clip(np.zeros(problem.dims), problem.lower, problem.upper)
        lo, hi = problem.lower[D:] if enc.dim == 3 else problem.lower, \
            problem.upper[D:] if enc.dim == 3 else problem.upper
        others = np.repeat(straight[None], len(PROBE_SHARES), axis=0)
        for row, share in zip(others, PROBE_SHARES, strict=True):
            if enc.dim == 3:  # level routes across the altitude range
                row[D:] = lo + share * (hi - lo)
            else:  # the straight route shifted to either side
                row[:] = np.clip((share - 0.5) * (hi - lo), lo, hi)
        candidates = np.vstack([straight[None], seeds, others])
        cpu = self.cpu()
        first = problem(candidates[:1])
        single = self.cpu() - cpu
        rest = problem(candidates[1:])
        many = self.cpu() - cpu - single
        slope = max((many - single) / max(len(candidates) - 2, 1), 0.0)
        base = max(single - slope, 0.0)
        # measured in CPU time (a preempted wall-clock measurement can be off tenfold on a
        # loaded machine), turned into wall time by the pipeline's own wall/CPU ratio so far
        self.batch_cost = lambda n: (base + slope * n) * self.load()
        field = 0.0  # CPU seconds of one field step per path (one call over the candidates)
        if guided_steps > 0:
            before = self.cpu()
            problem.guidance(candidates, 1.0, 1.0)
            field = (self.cpu() - before) / len(candidates)
        f = np.concatenate([first, rest])
        self.evaluations += len(candidates)
        i = int(np.argmin(f))
        self.probed = (candidates[i], float(f[i]), self.cpu() - cpu, len(candidates))
        self.note(float(f[i]))
        left = self.left(reserve=True)
        assert left is not None
        guiding = guided_steps * field * self.population * self.load()
        return self.batch_cost(self.population) + guiding <= left

    def seed_stage(self) -> tuple[np.ndarray, int]:
        """Seed routes as decision vectors (at most the population), and how many of the first
        are worth polishing."""
        started = self.cpu()
        left = self.left(reserve=True)
        share = SEED_SHARE_2D if self.problem.encoding.dim == 2 else SEED_SHARE
        deadline = None if left is None else time.perf_counter() + share * left
        seeds = seed_routes(self.problem, deadline=deadline, classes=self.route_classes)
        if self.timed_seeds:
            seeds = with_timed_variants(self.problem, seeds, deadline)
        self.routes, self.obstacles = seeds.routes, seeds.obstacles
        given = [route_decision(self.problem, np.asarray(r, dtype=float))
                 for r in self.seed_paths]
        X = np.vstack([*given, seeds.X])[:self.population] if given else \
            seeds.X[:self.population]
        labels = ["given"] * len(given) + list(seeds.labels)
        note = f"{len(X)} routes: {', '.join(labels[:len(X)])}" if len(X) else \
            f"0 routes{': ' + seeds.why_none if seeds.why_none else ''}"
        if seeds.classes is not None:
            self.class_starts = seeds.classes
            note += f"; for the polish {', '.join(seeds.class_labels)}"
        if seeds.segments_scored:
            note += f"; {seeds.segments_scored} graph edges scored"
        self.reports.append(StageReport("seed", 0, 0, self.cpu() - started, note))
        return X, min(seeds.promising + len(given), len(X))

    def band_stage(self, seeds: np.ndarray) -> np.ndarray:
        """The initial population: the seeds as they are, then uniform draws after BAND_STEPS
        exact band steps (the seeds are routes already; the band would only bend them)."""
        started = self.cpu()
        problem = self.problem
        X = problem.lower + self.rng.random((self.population, problem.dims)) * (
            problem.upper - problem.lower)
        rest = X[len(seeds):]
        band = PotentialField(problem.encoding, problem.cost, self.band_mode)
        for _ in range(BAND_STEPS):
            rest = rest + band(rest, 1.0, 1.0)
        X[len(seeds):] = rest
        X[:len(seeds)] = seeds
        self.reports.append(StageReport("band", 0, BAND_STEPS * len(rest), self.cpu() - started,
                                        f"{BAND_STEPS} {self.band_mode} steps on {len(rest)}"
                                        " paths"))
        return np.minimum(np.maximum(X, problem.lower), problem.upper)

    def search_stage(self, initial: np.ndarray | None, guided: bool):
        """The registered algorithm on the problem, from the prepared initial population (its
        guided start off when not ``guided``: the band drew it)."""
        started = self.cpu()
        spec = self.method.search
        params = dict(self.params)
        if not guided and spec.algorithm.cls.guided_start:
            params.setdefault(spec.algorithm.cls.guided_start, 0)
        optimizer = spec.algorithm.make(self.population, spec.variant.name, **params)
        budget = None if self.max_evals is None else self.max_evals - self.evaluations
        if budget is not None and self.method.stages.polish:  # leave the polish its share
            budget = min(budget, max(self.population, int(EVAL_SEARCH_SHARE * budget)))
        if self.iterations == 0:  # the initial population only
            budget = min(budget or self.population, self.population)
        left = self.left(reserve=True)
        share = SEARCH_SHARE if self.method.stages.polish else 1.0
        termination = Termination(max_iter=self.iterations or None, max_evals=budget,
                                  max_time=None if left is None else max(left * share, 1e-4))
        counted = _FieldCounter(self.problem)

        def record(progress: Progress) -> Any:
            self.evaluations = base + progress.nfev
            self.note(progress.best_f)
            return self.callback(progress) if self.callback is not None else None

        base = self.evaluations
        result = optimizer.run(counted, termination, self.rng, callback=record, initial=initial)
        cpu = self.cpu() - started
        self.reports.append(StageReport("search", int(result.nfev), counted.steps, cpu,
                                        f"{spec.label}: {result.message}"))
        return result, cpu

    def polish_stage(self, x: np.ndarray, objective: float, seeds: np.ndarray
                     ) -> tuple[np.ndarray, float]:
        """Refine the search's best and the distinct seeds: a short polish of each (a seed's
        own objective says little of where its polish ends), then a full one of the best."""
        started = self.cpu()
        problem = self.problem
        if problem.dims > POLISH_MAX_VARIABLES:
            self.reports.append(StageReport(
                "polish", 0, 0, 0.0, f"skipped: {problem.dims} variables, over"
                f" {POLISH_MAX_VARIABLES} (SLSQP's dense subproblem grows as n³)"))
            return x, objective
        done = polish_best(problem, x, objective, seeds, time_limit=self.left(reserve=True),
                           max_evals=self.evals_left(), max_iter=self.polish_iterations,
                           classes=self.route_classes, class_starts=self.class_starts,
                           obstacles=self.obstacles)
        self.evaluations += done.evaluations
        self.note(done.objective)
        self.reports.append(StageReport("polish", done.evaluations, 0, self.cpu() - started,
                                        f"{done.starts} starts screened, the best refined"))
        return done.x, done.objective

    def evals_left(self) -> int | None:
        """Evaluations the budget still allows (None: no budget)."""
        return None if self.max_evals is None else self.max_evals - self.evaluations


class _FieldCounter:
    """The problem as the search sees it (bounds, objective, potential field), counting the
    field steps it takes: they are geometry, not evaluations, but they are work."""

    def __init__(self, problem: PathProblem) -> None:
        self.problem, self.steps = problem, 0
        self.lower, self.upper = problem.lower, problem.upper

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """The penalised objective (N,)."""
        return self.problem(X)

    def guidance(self, X: np.ndarray, attract: float, repel: float) -> np.ndarray:
        """The problem's potential field, counted per path."""
        self.steps += len(X)
        return self.problem.guidance(X, attract, repel)


def _lat_lon(points: np.ndarray, origin: tuple[float, float]) -> list[list[float]]:
    """[lat, lon] (degrees) of each point's local x, y about the origin."""
    from ..terrain.wgs84 import local_to_geodetic

    lat, lon, _ = local_to_geodetic(points[:, 0], points[:, 1], np.zeros(len(points)), origin)
    return np.column_stack([lat, lon]).tolist()
