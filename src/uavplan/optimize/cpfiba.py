"""CPFIBA (the paper's Algorithm 1, Eqs. 14-22): BA + potential-field guidance, success-rate
inertia and logistic-map chaos. The optimizer stays generic: the potential field is whatever
the problem's optional ``guidance(X, attract, repel)`` returns, in decision space.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from uavplan.optimize import operators as ops
from uavplan.optimize.ba import BA
from uavplan.optimize.base import DEFAULT_POPULATION
from uavplan.optimize.chaos import chaotic_population, guard, logistic_map, logistic_sequence
from uavplan.optimize.params import Param, ParameterError, choice, flag, integer, real

#: The paper-faithful settings (Algorithm 1 as printed, with the misprints resolved); the
#: defaults are our improved variant (docs/algorithms.md gives both, with measured numbers).
#: Our variant over the class defaults: the chaos and the success-rate inertia switched off
#: (constant w = 0.9), as bench/ablation.py finds neither changes the result (docs/algorithms.md,
#: "What carries the result"); both stay available.
IMPROVED_VARIANT: dict[str, Any] = {"chaos": "none", "w_min": 0.9, "w_max": 0.9}
PAPER_VARIANT: dict[str, Any] = {"guidance_to": "position", "guide_init": 0, "taut_init": 0,
                                 "push_every": 1, "attract": 0.2, "repel": 0.2}


class CPFIBA(BA):
    """BA with three additions, each switchable:

    * guidance: G = problem.guidance(x, attract=eps, repel=sigma) (Eqs. 14-17), when the
      problem offers it: by default applied to every candidate after its move, y + G(y), and
      guide_init times to the initial population, the first taut_init of them with the
      attraction alone; the repulsion acts every push_every-th iteration (our improvement);
      guidance_to="position" gives the paper's x + v + G(x) ("velocity" puts G into v);
    * inertia: v <- w v + (x - x*) f, w = w_min + (w_max - w_min) P_success (Eqs. 18-21),
      P_success = share of bats whose candidate beat their own value in the last iteration;
    * chaos (Eq. 22, logistic map): 'init' draws the initial population from logistic orbits;
      'perturb' replaces the candidates of the worst chaos_share of the bats by chaotic points
      around the best once the best has not improved for chaos_patience iterations;
      'perturb' is the default (the paper's "chaos strategy to avoid falling into a local
      optimum"); 'both' does both, 'none' neither.
    Without guidance on the problem CPFIBA still runs with inertia and chaos.
    """

    name: ClassVar[str] = "cpfiba"
    #: The parameter of its own guided start, switched off when a pipeline's band stage has
    #: already drawn the initial population taut (Optimizer.guided_start).
    guided_start: ClassVar[str | None] = "guide_init"
    PARAMS: ClassVar[dict[str, Param]] = {
        **BA.PARAMS,
        "w_min": real(0.4, 0.0, doc="inertia at zero success rate (Eq. 19)"),
        "w_max": real(0.9, 0.0, doc="inertia at full success rate (Eq. 19)"),
        "guidance": flag(True, doc="use problem.guidance when the problem has it"),
        "guidance_to": choice("candidate", "candidate", "position", "velocity", "init",
                              doc="where the APF displacement goes: onto each candidate after its"
                                  " move (improved), onto the position x + v + G(x) (paper), into"
                                  " the velocity, or only onto the initial population (init)"),
        "guide_init": integer(17, 0, doc="APF steps applied to the initial population before it"
                                         " is evaluated (0 in the paper)"),
        "taut_init": integer(15, 0, doc="how many of the guide_init steps come first with the"
                                        " attraction alone (repel 0): they draw the paths taut"
                                        " without the cost of the repulsion (0 in the paper)"),
        "push_every": integer(2, 1, doc="the repulsion acts in every push_every-th iteration,"
                                        " the attraction in every one (1 in the paper)"),
        "attract": real(0.8, 0.0, doc="APF attraction scale epsilon (Eq. 14; paper 0.2)"),
        "repel": real(1.0, 0.0, doc="APF repulsion scale sigma (Eq. 15; paper 0.2)"),
        "chaos": choice("perturb", "perturb", "init", "both", "none", doc="where chaos is used"),
        "mu": real(4.0, 0.0, 4.0, lo_open=True, doc="logistic-map control parameter (Eq. 22)"),
        "chaos_patience": integer(2, 1, doc="iterations without improvement before perturbing"),
        "chaos_share": real(0.2, 0.0, 1.0, lo_open=True,
                            doc="share of the bats (the worst) whose candidates become chaotic"),
        "chaos_radius": real(0.1, 0.0, lo_open=True,
                             doc="chaotic search radius around the best, fraction of box width"),
    }

    def __init__(self, population: int = DEFAULT_POPULATION, **params: Any) -> None:
        """Validate as BA does, plus w_min <= w_max."""
        super().__init__(population, **params)
        if self.params["w_min"] > self.params["w_max"]:
            raise ParameterError(f"{self.name}: w_min must be <= w_max")

    def _initial(self) -> np.ndarray:
        """Chaotic (logistic-orbit) initial population when chaos is 'init' or 'both', then
        guide_init potential-field steps (no evaluations: the field is geometry); warm-start
        rows take the first places before the steps."""
        if self.params["chaos"] in ("init", "both"):
            def draw(n: int) -> np.ndarray:
                X, self._z = chaotic_population(self.rng, n, self.lower, self.upper,
                                                self.params["mu"])
                return X

            X = self._warm_start(draw)
        else:
            self._z = guard(self.rng.random(self.dims), self.params["mu"])
            X = super()._initial()
        for step in range(self.params["guide_init"] if self._guide() else 0):
            repel = 0.0 if step < self.params["taut_init"] else self.params["repel"]
            X = self.boundary(X + self._field(X, repel), self.lower, self.upper)
        return X

    def _guide(self):
        """The problem's guidance hook when CPFIBA uses it, else None."""
        guide = getattr(self._problem, "guidance", None)
        return guide if self.params["guidance"] and callable(guide) else None

    def _field(self, X: np.ndarray, repel: float) -> np.ndarray:
        """The APF displacement at X with repulsion scale ``repel``, checked for shape."""
        G = np.asarray(self._guide()(X, attract=self.params["attract"], repel=repel), dtype=float)
        if G.shape != X.shape:
            raise ValueError(f"problem.guidance returned {G.shape}, expected {X.shape}")
        return G

    def _repel_now(self) -> float:
        """The repulsion scale for this iteration's field: sigma every push_every-th iteration
        (the first included), else 0 — the repulsion is the costly part of the field."""
        return self.params["repel"] if self.nit % self.params["push_every"] == 0 else 0.0

    def _init_state(self, X: np.ndarray, f: np.ndarray) -> None:
        """BA's state plus the inertia weight and the stagnation counter."""
        super()._init_state(X, f)
        self.inertia = self.params["w_max"]
        self.stall = 0
        self._last_best = self._best_f
        self.last_guidance: np.ndarray | None = None
        self.last_chaotic = np.zeros(self.population, dtype=bool)
        k = max(1, int(round(self.params["chaos_share"] * self.population)))
        self._z = logistic_sequence(self._z, k, self.params["mu"])  # k orbits, one per row

    def _propose(self) -> np.ndarray:
        """BA's candidates, then the chaotic replacement of the worst bats when stagnating."""
        cand = super()._propose()
        chaotic = np.zeros(self.population, dtype=bool)
        if self.params["chaos"] in ("perturb", "both") and self.stall >= self.params[
                "chaos_patience"]:
            self._z = logistic_map(self._z, self.params["mu"])
            worst = np.argsort(self.fx, kind="stable")[-len(self._z):]
            step = (2.0 * self._z - 1.0) * self.params["chaos_radius"] * self.span
            cand[worst] = self.boundary(self._best_x + step, self.lower, self.upper)
            chaotic[worst] = True
        self.last_chaotic = chaotic
        if self.params["guidance_to"] == "candidate" and self._guide():
            self.last_guidance = self._field(cand, self._repel_now())
            cand = self.boundary(cand + self.last_guidance, self.lower, self.upper)
        return cand

    def _velocity(self, freq: np.ndarray) -> np.ndarray:
        """Eq. 18 with Eq. 19's weight: w v + (x - x*) f."""
        p = self.params
        self.inertia = p["w_min"] + (p["w_max"] - p["w_min"]) * self.success_rate
        return ops.velocity_update(self.v, self.x, self._best_x, freq, self.inertia)

    def _global_moves(self) -> np.ndarray:
        """x + v; in the paper variant plus G(x) (position) or with G folded into v (velocity)."""
        self.last_guidance = None
        if self.params["guidance_to"] in ("candidate", "init") or not self._guide():
            return self.x + self.v
        G = self._field(self.x, self._repel_now())
        self.last_guidance = G
        if self.params["guidance_to"] == "velocity":
            self.v = self.v + G
            return self.x + self.v
        return self.x + self.v + G

    def _update(self, X: np.ndarray, f: np.ndarray) -> None:
        """BA's acceptance and Eqs. 12-13, then the stagnation counter for chaos."""
        super()._update(X, f)
        self.stall = 0 if self._best_f < self._last_best else self.stall + 1
        self._last_best = self._best_f
