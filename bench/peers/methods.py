"""Adapters: each method (ours and the peers') minimises a CountingObjective within a budget.

Every adapter gets the same wrapped objective (same bounds, same budget) and returns what the
library itself reports as its best, for a cross-check; the measured result is the wrapper's.
Population libraries get the batch objective ``obj(X)``; one-solution-at-a-time libraries get
``obj.single(x)`` (the problem's fastest single-path evaluation).

Settings (the same for every scenario, never tuned on the generated family):
- population 90 everywhere except ``cma`` (its default λ = 4 + ⌊3 ln dims⌋);
- bat peers use the paper's constants where the library has the same parameter
  (loudness 0.95, pulse rate 0.6, α = γ = 0.9, frequency in [0, 2]); library defaults otherwise;
- scipy DE: exact population via ``init`` (uniform, from the run's generator), ``tol = 0`` so it
  spends the budget, ``polish = False`` (the polish would spend unbudgeted evaluations);
- pyswarms: Clerc's constriction constants w = 0.7298, c1 = c2 = 1.49618 (it has no defaults);
- cma: search in the unit cube (x = lower + u · (upper − lower)), x0 = centre, σ0 = 0.3.

"+help" (bench/help.py): every adapter also takes a Start, the pipeline's seeded initial
population, and hands it to its library the way that library takes one: ours through
``Optimizer.run(..., initial=<the seed rows>)``, scipy DE ``init=``, pyswarms ``init_pos=``, NiaPy
its ``initialization_function`` hook, mealpy ``starting_solutions`` (in the worker), and cma
x0 = the best row of the population (evaluated and counted), σ0 as without help.

"uavplan" is not an adapter: it is ``plan()`` itself, measured by its own accounting
(bench/help.pipeline_run), at the same total evaluation budget; "uavplan-reserve" is the
same pipeline with its search cut short so that the polish reserve is left, the split of the
+help rows (see bench/help.py).

Budget: every evaluation counts, the initial population included. NiaPy stops exactly at the
budget; ours, scipy, pyswarms and cma stop at the last whole batch that fits; mealpy checks its
``max_fe`` only at the end of an epoch, so it may overshoot by up to one epoch (DevBA's epoch
can hold up to two populations' worth); the wrapper ignores anything past the budget.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..harness import POPULATION, CountingObjective
from .help import Start

BAT_PAPER = {"loudness": 0.95, "pulse_rate": 0.6, "alpha": 0.9, "gamma": 0.9,
             "f_min": 0.0, "f_max": 2.0}

RunFn = Callable[[CountingObjective, int, Start | None], dict[str, Any]]
#: Suffix of the rows that start from the pipeline's seeded population and end with its polish.
HELP = "+help"


@dataclass(frozen=True)
class Method:
    """A named method: which library it needs, how it evaluates, and how to run it."""

    name: str
    library: str  # importable module name that must be present
    evaluation: str  # "batch" or "single"
    run: RunFn | None  # None: runs elsewhere (the mealpy worker, or plan() for the pipeline)
    note: str = ""
    overshoot: int = 0  # evaluations it may use past the budget (never counted in its result)
    modules: tuple[str, ...] = ()  # imported before any timed run, so no run pays for them


def _ours(algorithm: str) -> RunFn:
    def run(obj: CountingObjective, seed: int, start: Start | None) -> dict[str, Any]:
        from uavplan.optimize import Termination, make_optimizer
        from uavplan.planning.stages import parse_method
        opt = make_optimizer(algorithm, population=POPULATION)
        obj.field_mode = parse_method(algorithm).search.variant.guidance  # as plan() runs it
        res = opt.run(obj, Termination(max_evals=obj.budget), rng=np.random.default_rng(seed),
                      initial=None if start is None else start.seeds)
        return {"lib_best": float(res.fun), "lib_nfev": int(res.nfev)}
    return run


def _niapy(kind: str) -> RunFn:
    def run(obj: CountingObjective, seed: int, start: Start | None) -> dict[str, Any]:
        from niapy.algorithms.basic import BatAlgorithm
        from niapy.algorithms.modified import HybridBatAlgorithm
        from niapy.problems import Problem
        from niapy.task import Task

        class Wrapped(Problem):
            """NiaPy view of the shared objective: one solution per call."""

            def _evaluate(self, x: np.ndarray) -> float:
                return obj.single(x)

        def seeded(task: Task, population_size: int, **_: Any) -> tuple[np.ndarray, np.ndarray]:
            assert start is not None and population_size == len(start.X)
            X = start.X.copy()
            return X, np.array([task.eval(x) for x in X])

        hook = {} if start is None else {"initialization_function": seeded}
        cls = BatAlgorithm if kind == "ba" else HybridBatAlgorithm
        algo = cls(population_size=POPULATION, **hook, loudness=BAT_PAPER["loudness"],
                   pulse_rate=BAT_PAPER["pulse_rate"], alpha=BAT_PAPER["alpha"],
                   gamma=BAT_PAPER["gamma"], min_frequency=BAT_PAPER["f_min"],
                   max_frequency=BAT_PAPER["f_max"], seed=seed)
        task = Task(problem=Wrapped(dimension=obj.dims, lower=obj.lower, upper=obj.upper),
                    max_evals=obj.budget)
        _, best = algo.run(task)
        return {"lib_best": float(best), "lib_nfev": int(task.evals)}
    return run


def _scipy_de(obj: CountingObjective, seed: int, start: Start | None) -> dict[str, Any]:
    from scipy.optimize import Bounds, differential_evolution
    rng = np.random.default_rng(seed)
    lo, hi = obj.lower, obj.upper
    init = rng.uniform(lo, hi, (POPULATION, obj.dims)) if start is None else start.X.copy()
    generations = max(obj.budget // POPULATION - 1, 0)  # the initial population is one batch
    res = differential_evolution(lambda X: obj(X.T), Bounds(lo, hi), maxiter=generations,
                                 init=init, polish=False, tol=0.0, atol=0.0, vectorized=True,
                                 updating="deferred", rng=rng)
    return {"lib_best": float(res.fun), "lib_nfev": int(res.nfev)}


def _pyswarms(obj: CountingObjective, seed: int, start: Start | None) -> dict[str, Any]:
    import logging

    from pyswarms.single import GlobalBestPSO
    logging.getLogger("pyswarms").setLevel(logging.WARNING)
    # pyswarms draws from numpy's global generator and takes no seed: seeding it is the only way.
    np.random.seed(seed)  # noqa: NPY002
    opt = GlobalBestPSO(n_particles=POPULATION, dimensions=obj.dims,
                        options={"c1": 1.49618, "c2": 1.49618, "w": 0.7298},
                        bounds=(obj.lower, obj.upper),
                        init_pos=None if start is None else start.X.copy())
    best, _ = opt.optimize(obj, iters=obj.budget // POPULATION, verbose=False)
    return {"lib_best": float(best)}


def _cma(popsize: int | None) -> RunFn:
    def run(obj: CountingObjective, seed: int, start: Start | None) -> dict[str, Any]:
        import cma
        lo, hi = obj.lower, obj.upper
        x0 = np.full(obj.dims, 0.5)
        if start is not None:  # the best row of the seeded population, evaluated (counted)
            best = start.X[int(np.argmin(obj(start.X)))]
            x0 = (best - lo) / np.where(hi > lo, hi - lo, 1.0)
        opts: dict[str, Any] = {"bounds": [0.0, 1.0], "seed": seed + 1, "verbose": -9,
                                "verb_log": 0, "verb_disp": 0, "maxfevals": obj.budget}
        if popsize is not None:
            opts["popsize"] = popsize
        es = cma.CMAEvolutionStrategy(x0, 0.3, opts)
        while not es.stop() and obj.nfev + es.popsize <= obj.budget:
            U = np.clip(np.asarray(es.ask()), 0.0, 1.0)
            es.tell(list(U), obj(lo + U * (hi - lo)).tolist())
        return {"lib_best": float(es.result.fbest), "lib_nfev": int(es.result.evaluations),
                "lib_stop": {k: str(v) for k, v in es.stop().items()}}
    return run


OURS = ("uavplan.optimize", "uavplan.planning.polish", "uavplan.planning.seed")
NIAPY = ("niapy.algorithms.basic", "niapy.algorithms.modified", "niapy.problems", "niapy.task")
METHODS: dict[str, Method] = {m.name: m for m in [
    Method("ba", "uavplan.optimize", "batch", _ours("ba"), "ours", modules=OURS),
    Method("deba", "uavplan.optimize", "batch", _ours("deba"), "ours", modules=OURS),
    Method("cpfiba", "uavplan.optimize", "batch", _ours("cpfiba"), "ours", modules=OURS),
    Method("niapy-ba", "niapy", "single", _niapy("ba"), "NiaPy BatAlgorithm", modules=NIAPY),
    Method("niapy-hba", "niapy", "single", _niapy("hba"), "NiaPy HybridBatAlgorithm (DE)",
           modules=NIAPY),
    Method("mealpy-ba", "mealpy", "single", None, "mealpy BA.OriginalBA", 2 * POPULATION),
    Method("mealpy-aba", "mealpy", "single", None, "mealpy BA.AdaptiveBA", 2 * POPULATION),
    Method("mealpy-devba", "mealpy", "single", None, "mealpy BA.DevBA", 2 * POPULATION),
    Method("scipy-de", "scipy", "batch", _scipy_de, "scipy differential_evolution",
           modules=("scipy.optimize",)),
    Method("pso", "pyswarms", "batch", _pyswarms, "pyswarms GlobalBestPSO",
           modules=("pyswarms.single",)),
    Method("cma", "cma", "batch", _cma(None), "CMA-ES, default population", modules=("cma",)),
    Method("cma-90", "cma", "batch", _cma(POPULATION), "CMA-ES, population 90",
           modules=("cma",)),
]}
#: plan() itself (run by the harness, not an adapter): at max_evals = budget, and with its
#: search leaving the polish reserve.
PIPELINES: dict[str, Method] = {m.name: m for m in [
    Method("uavplan", "uavplan.planning", "batch", None, "plan(), default stages",
           modules=("uavplan.planning.planner",)),
    Method("uavplan-reserve", "uavplan.planning", "batch", None,
           "plan(), default stages, the search leaving the polish reserve",
           modules=("uavplan.planning.planner",)),
]}


def all_names() -> list[str]:
    """Every row name in table order: the pipelines, then each method bare and +help."""
    return [*PIPELINES, *(n for m in METHODS for n in (m, m + HELP))]


def lookup(name: str) -> tuple[Method, bool]:
    """A row name → its method and whether it is the +help row."""
    base, helped = (name[:-len(HELP)], True) if name.endswith(HELP) else (name, False)
    if base in PIPELINES and not helped:
        return PIPELINES[base], False
    if base not in METHODS:
        raise KeyError(name)
    return METHODS[base], helped


def unavailable_reason(method: Method) -> str | None:
    """Why a method cannot run here (missing library or optimizer), or None when it can."""
    if method.library == "mealpy":
        return None  # decided by the worker's virtual environment
    if importlib.util.find_spec(method.library) is None:
        return f"python module '{method.library}' is not installed"
    if method.library == "uavplan.optimize":
        try:
            from uavplan.optimize import Termination, make_optimizer  # noqa: F401
        except ImportError as exc:
            return f"uavplan.optimize is not ready: {exc}"
    return None
