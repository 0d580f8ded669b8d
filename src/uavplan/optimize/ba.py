"""BA, the standard bat algorithm (Yang 2010; paper Eqs. 8-13), vectorised over the bats."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from uavplan.optimize import operators as ops
from uavplan.optimize.base import DEFAULT_POPULATION, Optimizer
from uavplan.optimize.params import Param, ParameterError, flag, real


class BA(Optimizer):
    """Frequency-tuned global moves, a random walk around the best with probability 1 - r_i,
    and acceptance by loudness; A and r follow Eqs. 12-13 for each bat that accepts.

    One iteration asks for exactly `population` candidates (one per bat), so the paper's
    N = 90, NC = 30 costs 90 + 30 * 90 evaluations (the initial population included).
    State open to inspection: x, fx, v, loudness, pulse_rate (population-first arrays) and
    last_freq, last_local, last_accept of the latest iteration.
    """

    name: ClassVar[str] = "ba"
    PARAMS: ClassVar[dict[str, Param]] = {
        **Optimizer.PARAMS,
        "f_min": real(0.0, doc="lowest pulse frequency (Eq. 8)"),
        "f_max": real(2.0, doc="highest pulse frequency (Eq. 8)"),
        "A0": real(0.95, 0.0, doc="initial loudness A_i^0"),
        "r0": real(0.6, 0.0, 1.0, doc="pulse emission rate r_i^0 (Eq. 13)"),
        "alpha": real(0.9, 0.0, 1.0, lo_open=True, doc="loudness decay A <- alpha A (Eq. 12)"),
        "gamma": real(0.9, 0.0, doc="pulse-rate growth r = r0 (1 - exp(-gamma t)) (Eq. 13)"),
        "walk_scale": real(0.03, 0.0, lo_open=True,
                           doc="random-walk step as a fraction of the box width (Eq. 11)"),
        "adapt": flag(True, doc="update A and r on acceptance (Eqs. 12-13); False keeps them"),
    }

    def __init__(self, population: int = DEFAULT_POPULATION, **params: Any) -> None:
        """Validate as the base does, plus f_min <= f_max."""
        super().__init__(population, **params)
        if self.params["f_min"] > self.params["f_max"]:
            raise ParameterError(f"{self.name}: f_min must be <= f_max")

    def _init_state(self, X: np.ndarray, f: np.ndarray) -> None:
        """Bats at the initial points, at rest, with A = A0 and r = r0."""
        n = X.shape[0]
        self.x = X.copy()
        self.fx = f.copy()
        self.v = np.zeros_like(X)
        self.loudness = np.full(n, float(self.params["A0"]))
        self.pulse_rate = np.full(n, float(self.params["r0"]))
        self.success_rate = 1.0

    def _propose(self) -> np.ndarray:
        """Eqs. 8-11 for all bats at once: velocity (kept), global move or local move per bat."""
        p = self.params
        freq = ops.frequencies(self.rng, self.population, p["f_min"], p["f_max"])
        self.v = self._velocity(freq)
        self.last_freq = freq
        moved = self._global_moves()
        local = self.rng.random(self.population) > self.pulse_rate
        cand = np.where(local[:, None], self._local_moves(), moved)
        self.last_local = local
        return self.boundary(cand, self.lower, self.upper)

    def _velocity(self, freq: np.ndarray) -> np.ndarray:
        """Eq. 9: v + (x - x*) f."""
        return ops.velocity_update(self.v, self.x, self._best_x, freq)

    def _global_moves(self) -> np.ndarray:
        """Eq. 10: x + v."""
        return self.x + self.v

    def _local_moves(self) -> np.ndarray:
        """Eq. 11: random walk around the best, scaled by the mean loudness and the box width."""
        mean_loudness = float(self.loudness.sum()) / len(self.loudness)
        return ops.random_walk(self.rng, self._best_x, self.population, mean_loudness, self.span,
                               self.params["walk_scale"])

    def _update(self, X: np.ndarray, f: np.ndarray) -> None:
        """Accept where f_new <= f_i and rand < A_i; accepted bats get Eqs. 12-13."""
        p = self.params
        self.success_rate = np.count_nonzero(f < self.fx) / len(f)
        accept = (f <= self.fx) & (self.rng.random(self.population) < self.loudness)
        self.x[accept] = X[accept]
        self.fx[accept] = f[accept]
        if p["adapt"]:
            self.loudness[accept] *= p["alpha"]
            self.pulse_rate[accept] = p["r0"] * (1.0 - np.exp(-p["gamma"] * self.nit))
        self.last_accept = accept
