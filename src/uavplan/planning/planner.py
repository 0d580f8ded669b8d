"""plan(): scenario → problem → optimizer → smoothing → Plan (the one-call Python API)."""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..model.cost import Evaluation
from ..model.problem import PathProblem
from ..model.scenario import Scenario
from ..model.scenario_file import load_scenario
from ..optimize import DEFAULT_ITERATIONS, DEFAULT_POPULATION, Termination, parse_label
from .smoothing import Smoothed, smooth_path

#: The best-so-far counts as converged once within this relative distance of its final value.
CONVERGENCE_TOLERANCE = 1e-3


@dataclass(frozen=True, eq=False)
class Plan:
    """A planned path with its cost breakdown, feasibility, smoothing, timings and history."""

    scenario: Scenario
    algorithm: str  # the method's label, e.g. "cpfiba" or "cpfiba:paper"
    seed: int
    population: int
    iterations: int
    path: np.ndarray  # (D+2, dim)
    evaluation: Evaluation  # of the single best path
    smoothed: Smoothed
    history: np.ndarray  # best-so-far after each batch (index 0: the initial population)
    history_time: np.ndarray  # seconds since the start at each history entry
    evaluations: int
    time_s: float
    params: Mapping[str, Any] = field(default_factory=dict)
    x: np.ndarray | None = None  # the best decision vector (None for a plan read from a file)

    @property
    def feasible(self) -> bool:
        """Whether the optimised polyline meets every constraint."""
        return bool(self.evaluation.feasible[0])

    @property
    def waypoints(self) -> int:
        """Number D of interior waypoints."""
        return int(self.path.shape[0] - 2)

    @property
    def convergence_time_s(self) -> float:
        """Time until the best-so-far first came within 0.1% of its final value."""
        return convergence_time(self.history, self.history_time)

    def to_dict(self) -> dict[str, Any]:
        """The JSON layout of `uavplan plan --json` (and plan.json)."""
        row = self.evaluation.row(0)
        return {
            "scenario": self.scenario.name,
            "scenario_file": self.scenario.source,
            "algorithm": self.algorithm,
            "seed": self.seed,
            "population": self.population,
            "iterations": self.iterations,
            "waypoints": self.waypoints,
            "evaluations": self.evaluations,
            "time_s": self.time_s,
            "convergence_time_s": self.convergence_time_s,
            "feasible": row["feasible"],
            "cost": row["cost"],
            "violations": row["violations"],
            "path_length": row["path_length"],
            "path": self.path.tolist(),
            "smoothed": {"points": self.smoothed.points.tolist(), "length": self.smoothed.length,
                         "feasible": self.smoothed.feasible, "method": self.smoothed.method},
            "history": [float(v) for v in self.history],
            "history_time": [float(v) for v in self.history_time],
            "params": dict(self.params),
        }


def convergence_time(history: np.ndarray, times: np.ndarray) -> float:
    """First time at which the best-so-far is within CONVERGENCE_TOLERANCE of its final value."""
    history = np.asarray(history, dtype=float)
    if history.size == 0:
        return 0.0
    final = history[-1]
    close = np.abs(history - final) <= CONVERGENCE_TOLERANCE * max(abs(final), 1e-300)
    return float(np.asarray(times)[int(np.argmax(close))])


def plan(scenario: Scenario | str, algorithm: str = "cpfiba", seed: int = 0,
         population: int = DEFAULT_POPULATION, iterations: int = DEFAULT_ITERATIONS,
         waypoints: int | None = None, smooth: bool = True, max_evals: int | None = None,
         variant: str | None = None, callback=None, **params: Any) -> Plan:
    """Plan a path: optimise the penalised cost with one algorithm from one seed, then smooth.

    ``algorithm`` is a registered label (``ALGO`` or ``ALGO:VARIANT``, case-insensitive);
    ``variant`` names the variant instead (CPFIBA: "improved", the default, or "paper").
    """
    if isinstance(scenario, str):
        scenario = load_scenario(scenario)
    if waypoints is not None:
        scenario = scenario.with_waypoints(waypoints)
    method = parse_label(algorithm if variant is None else f"{algorithm}:{variant}")
    guidance_mode = params.pop("guidance_mode", method.variant.guidance)
    problem = PathProblem(scenario, guidance_mode=guidance_mode)
    optimizer = method.algorithm.make(population, method.variant.name, **params)
    termination = Termination(max_iter=iterations, max_evals=max_evals)
    started = time.perf_counter()
    result = optimizer.run(problem, termination, rng=np.random.default_rng(seed),
                           callback=callback)
    elapsed = time.perf_counter() - started
    path = problem.decode(result.x[None])[0]
    evaluation = problem.cost.evaluate(path[None])
    if smooth:
        smoothed = smooth_path(problem.cost, path)
    else:
        smoothed = Smoothed(path, float(evaluation.length[0]), bool(evaluation.feasible[0]),
                            "polyline")
    return Plan(scenario, method.label, seed, population, iterations, path, evaluation, smoothed,
                result.history, result.history_time, int(result.nfev), elapsed,
                {"variant": method.variant.name, "guidance_mode": guidance_mode, **params},
                x=result.x)
