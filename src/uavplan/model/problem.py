"""The planning problem: encoding + cost as one vectorised objective over a population.

``PathProblem`` is what every optimizer sees: box bounds and ``problem(X) -> (N,)`` (the penalised
objective); CPFIBA additionally uses ``guidance`` (the artificial potential field).
"""

from __future__ import annotations

import numpy as np

from .cost import CostModel, Evaluation
from .encoding import Encoding
from .guidance import PotentialField
from .scenario import Scenario


class PathProblem:
    """Decision vectors (N, dims) → penalised flight cost (N,), for one scenario and waypoint count."""

    def __init__(self, scenario: Scenario, waypoints: int | None = None,
                 guidance_mode: str = "band") -> None:
        self.scenario = scenario
        self.encoding = Encoding.from_scenario(scenario, waypoints)
        self.cost = CostModel(scenario)
        self.guidance_mode = guidance_mode
        self.field = PotentialField(self.encoding, self.cost, guidance_mode)
        self.lower = self.encoding.lower
        self.upper = self.encoding.upper

    @property
    def dims(self) -> int:
        """Length of a decision vector."""
        return self.encoding.dims

    @property
    def waypoints(self) -> int:
        """Number D of interior waypoints."""
        return self.encoding.count

    def decode(self, X: np.ndarray) -> np.ndarray:
        """Decision vectors → paths (N, D+2, dim)."""
        return self.encoding.decode(X)

    def evaluate(self, X: np.ndarray) -> Evaluation:
        """Full breakdown (cost terms, violations, feasibility) of decision vectors."""
        return self.cost.evaluate(self.encoding.decode(X))

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """The penalised objective of a population (N, dims) → (N,)."""
        return self.evaluate(X).objective

    def objective_single(self, x: np.ndarray) -> float:
        """The penalised objective of one decision vector (for one-at-a-time optimizers)."""
        return float(self.evaluate(np.asarray(x, dtype=float)[None]).objective[0])

    def guidance(self, X: np.ndarray, attract: float, repel: float) -> np.ndarray:
        """APF displacement of every waypoint, expressed in decision space (N, dims)."""
        return self.field(X, attract, repel)
