"""The planning problem: encoding + cost as one vectorised objective over a population.

``PathProblem`` is what every optimizer sees: box bounds and ``problem(X) -> (N,)`` (the penalised
objective); CPFIBA additionally uses ``guidance`` (the artificial potential field).

Where the vehicle may wait or change speed, ``speed_plan`` says who plans each path's timing:
"dp" (the default), a 1D schedule per candidate inside the cost (timeline.SpaceTime.profile);
"search", the decision vector grows by timeline.ScheduleGenes (a speed, a wait per leg) that
the optimizer searches with the waypoints (bench/ablation.py --speed-plan measures both).
"""

from __future__ import annotations

import numpy as np

from .cost import CostModel, Evaluation
from .encoding import Encoding
from .guidance import PotentialField
from .scenario import Scenario
from .timeline import DELAY_WEIGHT, Profile, ScheduleGenes

#: Who plans a path's speed and waits (see the module's docstring).
SPEED_PLANS = ("dp", "search")


class PathProblem:
    """Decision vectors (N, dims) → penalised flight cost (N,), for one scenario and waypoint count."""

    def __init__(self, scenario: Scenario, waypoints: int | None = None,
                 guidance_mode: str = "band", speed_plan: str = "dp") -> None:
        if speed_plan not in SPEED_PLANS:
            raise ValueError(f"speed_plan must be one of {SPEED_PLANS}, got {speed_plan!r}")
        self.scenario = scenario
        self.encoding = Encoding.from_scenario(scenario, waypoints)
        self.cost = CostModel(scenario)
        self.guidance_mode = guidance_mode
        self.field = PotentialField(self.encoding, self.cost, guidance_mode)
        checks = self.cost.space_time
        #: The searched schedule's genes (speed_plan "search" where the vehicle may wait or
        #: change speed), after the waypoints' decision variables; None otherwise.
        self.genes: ScheduleGenes | None = None
        if speed_plan == "search" and checks is not None and checks.schedules:
            straight = float(np.linalg.norm(self.encoding.goal - self.encoding.start))
            self.genes = ScheduleGenes.of(checks, self.encoding.count + 2,
                                          straight / checks.timeline.speed)
        self.speed_plan = speed_plan
        self.lower, self.upper = self.encoding.lower, self.encoding.upper
        if self.genes is not None:
            self.lower = np.concatenate([self.lower, self.genes.lower])
            self.upper = np.concatenate([self.upper, self.genes.upper])

    @property
    def dims(self) -> int:
        """Length of a decision vector."""
        return self.encoding.dims + (0 if self.genes is None else self.genes.dims)

    @property
    def waypoints(self) -> int:
        """Number D of interior waypoints."""
        return self.encoding.count

    def decode(self, X: np.ndarray) -> np.ndarray:
        """Decision vectors → paths (N, D+2, dim)."""
        return self.encoding.decode(np.atleast_2d(X)[:, :self.encoding.dims])

    def schedule(self, X: np.ndarray) -> Profile | None:
        """How the paths of decision vectors are flown in time: their searched schedules
        (speed_plan "search"), or None (the cost model's 1D schedule)."""
        if self.genes is None:
            return None
        return self.genes.decode(np.atleast_2d(X)[:, self.encoding.dims:])

    def evaluate(self, X: np.ndarray) -> Evaluation:
        """Full breakdown (cost terms, violations, feasibility) of decision vectors."""
        return self.cost.evaluate(self.decode(X), self.schedule(X))

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """The penalised objective of a population (N, dims) → (N,) (with a searched schedule,
        plus its delay against the cruise speed without waits, weighed by DELAY_WEIGHT)."""
        objective = self.evaluate(X).objective
        profile = self.schedule(X)
        if profile is None:
            return objective
        paths = self.decode(X)
        seg_len = np.linalg.norm(np.diff(paths, axis=1), axis=2)
        timeline = self.cost.space_time.timeline
        arrival = timeline.times(seg_len, profile.waits, profile.speed)[0][:, -1]
        delay = arrival - timeline.times(seg_len)[0][:, -1]
        return objective + DELAY_WEIGHT * self.cost.k1 * timeline.speed * delay

    def objective_single(self, x: np.ndarray) -> float:
        """The penalised objective of one decision vector (for one-at-a-time optimizers)."""
        return float(self(np.asarray(x, dtype=float)[None])[0])

    def guidance(self, X: np.ndarray, attract: float, repel: float) -> np.ndarray:
        """APF displacement of every waypoint, expressed in decision space (N, dims); the
        schedule's genes, if any, stay where they are."""
        if self.genes is None:
            return self.field(X, attract, repel)
        out = np.zeros(X.shape)
        out[:, :self.encoding.dims] = self.field(X[:, :self.encoding.dims], attract, repel)
        return out
