"""Generic optimizer core: problem protocol, termination, result, and the ask/tell base class."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from types import MappingProxyType
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from uavplan.optimize.bounds import BoundaryHandler, boundary_handler
from uavplan.optimize.params import Param, ParameterError, choice, integer, resolve

#: Paper iteration count NC, used when a Termination sets no criterion at all.
DEFAULT_ITERATIONS = 30
DEFAULT_POPULATION = 90


@runtime_checkable
class Problem(Protocol):
    """A box-bounded, vectorised objective to minimise: (N, dims) -> (N,), already penalised.

    A problem may also offer ``guidance(X, attract, repel) -> (N, dims)``, a displacement in
    decision space (CPFIBA's potential-field step); optimizers look for it with getattr.
    """

    lower: np.ndarray
    upper: np.ndarray

    def __call__(self, X: np.ndarray) -> np.ndarray: ...


@dataclass
class Termination:
    """Stop criteria, any combination; a run stops at the first one met (checked per batch)."""

    max_evals: int | None = None
    max_iter: int | None = None
    max_time: float | None = None
    target: float | None = None
    stagnation: int | None = None  # iterations without improvement of the best

    def __post_init__(self) -> None:
        """Reject non-positive budgets early, with the field's name."""
        for name in ("max_evals", "max_iter", "stagnation"):
            v = getattr(self, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
                raise ParameterError(f"termination: {name}={v!r} must be an integer >= 1")
        if self.max_time is not None and not (
            isinstance(self.max_time, int | float) and self.max_time > 0
        ):
            raise ParameterError(f"termination: max_time={self.max_time!r} must be > 0 seconds")
        if self.target is not None and not isinstance(self.target, int | float):
            raise ParameterError(f"termination: target={self.target!r} must be a number")

    def is_empty(self) -> bool:
        """True when no criterion is set."""
        return all(getattr(self, f.name) is None for f in fields(self))


@dataclass
class OptimizeResult:
    """Outcome of a run: best point, value, counts, convergence history and why it stopped."""

    x: np.ndarray
    fun: float
    nfev: int
    nit: int
    history: np.ndarray  # best-so-far after the initial population (index 0) and each iteration
    history_nfev: np.ndarray  # evaluations spent at each history entry
    history_time: np.ndarray  # wall seconds since start at each history entry
    time_s: float
    message: str


@dataclass(frozen=True)
class Progress:
    """What a run's callback sees after each batch; return True from the callback to stop."""

    nit: int
    nfev: int
    best_f: float
    best_x: np.ndarray = field(repr=False)
    time_s: float


Callback = Callable[[Progress], bool | None]


class Optimizer:
    """Population optimizer with an ask/tell core; subclasses fill _initial, _propose, _update."""

    name: ClassVar[str] = "optimizer"
    min_population: ClassVar[int] = 1
    #: The parameter (an integer count of steps) of the optimizer's own guided start of the
    #: population, if it has one; a planning pipeline that prepares the initial population
    #: itself sets it to 0.
    guided_start: ClassVar[str | None] = None
    PARAMS: ClassVar[dict[str, Param]] = {
        "boundary": choice("clip", "clip", "reflect", callable_ok=True,
                           doc="how candidates outside the box are brought back"),
    }

    def __init__(self, population: int = DEFAULT_POPULATION, **params: Any) -> None:
        """Validate the population size and the parameters against the class's table."""
        if not integer(1, self.min_population).check(population):
            raise ParameterError(
                f"{self.name}: population={population!r} must be an integer >= "
                f"{self.min_population}"
            )
        self.population = population
        self.params: Mapping[str, Any] = MappingProxyType(resolve(self.PARAMS, params, self.name))
        self._problem: Problem | None = None

    def __repr__(self) -> str:
        """Name, population and the parameters that differ from the defaults."""
        changed = {k: v for k, v in self.params.items() if v != self.PARAMS[k].default}
        extra = "".join(f", {k}={v!r}" for k, v in changed.items())
        return f"{type(self).__name__}(population={self.population}{extra})"

    # -- ask/tell core -----------------------------------------------------------------------

    def setup(self, problem: Problem, rng: np.random.Generator,
              initial: np.ndarray | None = None) -> None:
        """Bind a problem and the run's generator and forget any previous state; ``initial``
        (k, dims) are the first k rows of the initial population (a warm start: seed routes,
        or a whole prepared population when k = population)."""
        if not isinstance(rng, np.random.Generator):
            raise TypeError("rng must be a numpy.random.Generator")
        lower = np.asarray(problem.lower, dtype=float).ravel()
        upper = np.asarray(problem.upper, dtype=float).ravel()
        if lower.shape != upper.shape or lower.size == 0:
            raise ParameterError("problem bounds: lower and upper must be non-empty, same shape")
        if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
            raise ParameterError("problem bounds must be finite")
        if np.any(upper < lower):
            raise ParameterError("problem bounds: every upper must be >= lower")
        self._problem = problem
        self.rng = rng
        self.lower, self.upper = lower, upper
        self.span = upper - lower
        self.dims = lower.size
        self.boundary: BoundaryHandler = boundary_handler(self.params["boundary"])
        self.nit = 0
        self._best_x: np.ndarray | None = None
        self._best_f = np.inf
        self._asked: np.ndarray | None = None
        self._started = False
        self._initial_rows = None
        if initial is not None:
            rows = np.atleast_2d(np.asarray(initial, dtype=float))
            if rows.shape[1] != self.dims or len(rows) > self.population:
                raise ParameterError(f"initial population: expected at most {self.population}"
                                     f" rows of {self.dims} values, got {rows.shape}")
            self._initial_rows = np.minimum(np.maximum(rows, lower), upper)

    def ask(self) -> np.ndarray:
        """The next batch of candidates to evaluate, shape (n, dims); tell() must follow."""
        if self._problem is None:
            raise RuntimeError("call setup(problem, rng) before ask()")
        if self._asked is not None:
            raise RuntimeError("ask() called twice: tell() the previous batch first")
        X = self._propose() if self._started else self._initial()
        self._asked = X
        return X.copy()

    def tell(self, X: np.ndarray, f: np.ndarray) -> None:
        """Take the objective values f (n,) of the batch X (n, dims) returned by ask()."""
        if self._asked is None:
            raise RuntimeError("tell() without a preceding ask()")
        X = np.asarray(X, dtype=float)
        f = np.asarray(f, dtype=float)
        if X.shape != self._asked.shape or f.shape != (X.shape[0],):
            raise ValueError(
                f"tell: expected X {self._asked.shape} and f ({self._asked.shape[0]},), "
                f"got {X.shape} and {f.shape}"
            )
        f = np.where(np.isnan(f), np.inf, f)
        self._asked = None
        i = int(np.argmin(f))
        if f[i] < self._best_f or self._best_x is None:
            self._best_f, self._best_x = float(f[i]), X[i].copy()
        if self._started:
            self.nit += 1
            self._update(X, f)
        else:
            self._started = True
            self._init_state(X, f)

    @property
    def best_x(self) -> np.ndarray | None:
        """Best point evaluated so far (a copy), None before the first tell."""
        return None if self._best_x is None else self._best_x.copy()

    @property
    def best_f(self) -> float:
        """Best objective value evaluated so far (inf before the first tell)."""
        return self._best_f

    # -- hooks for subclasses ----------------------------------------------------------------

    def _initial(self) -> np.ndarray:
        """Initial population: the warm-start rows, the rest uniform in the box."""
        return self._warm_start(lambda n: self.lower + self.rng.random((n, self.dims)) * self.span)

    def _warm_start(self, draw: Callable[[int], np.ndarray]) -> np.ndarray:
        """The warm-start rows followed by draw(n) for the n rows still to fill; the draw
        always covers the whole population, so a warm start leaves the generator's stream as it
        is without one."""
        X = draw(self.population)
        if self._initial_rows is not None:
            X[:len(self._initial_rows)] = self._initial_rows
        return X

    def _init_state(self, X: np.ndarray, f: np.ndarray) -> None:
        """Build the algorithm's state from the evaluated initial population."""
        raise NotImplementedError

    def _propose(self) -> np.ndarray:
        """Candidates of the next iteration."""
        raise NotImplementedError

    def _update(self, X: np.ndarray, f: np.ndarray) -> None:
        """Fold the evaluated candidates of an iteration into the state."""
        raise NotImplementedError

    # -- convenience loop --------------------------------------------------------------------

    def run(self, problem: Problem, termination: Termination, rng: np.random.Generator,
            callback: Callback | None = None, initial: np.ndarray | None = None
            ) -> OptimizeResult:
        """Ask, evaluate the whole batch once, tell, until a termination criterion or callback.

        max_evals is never exceeded: a batch that would cross it is not evaluated, so the
        budget is used in whole batches. An empty Termination means the paper's 30 iterations.
        """
        term = Termination(max_iter=DEFAULT_ITERATIONS) if termination.is_empty() else termination
        self.setup(problem, rng, initial)
        start = time.perf_counter()
        nfev, stall = 0, 0
        hist_f: list[float] = []
        hist_n: list[int] = []
        hist_t: list[float] = []
        message = ""
        while not message:
            X = self.ask()
            if term.max_evals is not None and nfev + len(X) > term.max_evals:
                if nfev == 0:
                    raise ParameterError(
                        f"termination: max_evals={term.max_evals} is smaller than the first "
                        f"batch ({len(X)} evaluations)"
                    )
                self._asked = None
                message = "max_evals reached (next batch would exceed it)"
                break
            f = np.asarray(problem(X), dtype=float)
            if f.shape != (len(X),):
                raise ValueError(f"problem returned shape {f.shape}, expected ({len(X)},)")
            nfev += len(X)
            before = self._best_f
            self.tell(X, f)
            stall = stall + 1 if (self.nit > 0 and not self._best_f < before) else 0
            elapsed = time.perf_counter() - start
            hist_f.append(self._best_f)
            hist_n.append(nfev)
            hist_t.append(elapsed)
            message = _stop_reason(term, self._best_f, nfev, self.nit, stall, elapsed)
            if callback is not None:
                stop = callback(Progress(self.nit, nfev, self._best_f, self.best_x, elapsed))
                message = message or ("stopped by callback" if stop else "")
        assert self._best_x is not None
        return OptimizeResult(
            x=self._best_x.copy(), fun=self._best_f, nfev=nfev, nit=self.nit,
            history=np.asarray(hist_f), history_nfev=np.asarray(hist_n, dtype=int),
            history_time=np.asarray(hist_t), time_s=time.perf_counter() - start,
            message=message,
        )


def _stop_reason(term: Termination, best: float, nfev: int, nit: int, stall: int,
                 elapsed: float) -> str:
    """The first criterion met after a batch, or '' to go on."""
    if term.target is not None and best <= term.target:
        return f"target {term.target:g} reached"
    if term.max_evals is not None and nfev >= term.max_evals:
        return "max_evals reached"
    if term.max_iter is not None and nit >= term.max_iter:
        return "max_iter reached"
    if term.stagnation is not None and stall >= term.stagnation:
        return f"no improvement in {term.stagnation} iterations"
    if term.max_time is not None and elapsed >= term.max_time:
        return "max_time reached"
    return ""
