"""What every benchmark shares: one clock, one budget convention, one counting objective, and
one way to write a result table with the machine, date, commit and command that made it.

Run the benchmarks from the repository root as modules (``python -m bench.throughput``); they
import the installed uavplan. The entry points call :func:`setup_process` first: one thread for
the linear algebra (the command line does the same); nothing else about the process is tuned.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parent.parent
RESULTS = REPO / "bench" / "results"

#: The paper's population N and iterations NC; every budget counts the initial population, so
#: the paper budget is N·(NC + 1) = 2 790 evaluations, exactly what BA, DEBA and CPFIBA spend.
POPULATION = 90
ITERATIONS = 30
PAPER_BUDGET = POPULATION * (ITERATIONS + 1)
LONG_BUDGET = 25_000
BUDGETS = {"paper": PAPER_BUDGET, "long": LONG_BUDGET}
#: The evaluation cap of an equal-CPU run (its CPU limit stops it long before).
CPU_MODE_EVALS = 10_000_000
PROBE_SEED = 20190101  # fixed probe points for the objective fingerprint
PROBE_COUNT = 8


def setup_process() -> None:
    """One BLAS thread (the figures are per core), as the CLI sets."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1, user_api="blas")


def cpu_time() -> float:
    """The one clock of every benchmark: this process's CPU seconds (less sensitive than wall
    time to the other jobs on a shared machine; the runs are single-threaded)."""
    return time.process_time()


@contextmanager
def stopwatch() -> Iterator[dict[str, float]]:
    """``with stopwatch() as t: ...`` fills t["cpu_s"] and t["wall_s"] on exit."""
    out: dict[str, float] = {}
    cpu, wall = cpu_time(), time.perf_counter()
    try:
        yield out
    finally:
        out["cpu_s"] = cpu_time() - cpu
        out["wall_s"] = time.perf_counter() - wall


def source_version() -> str:
    """The checkout's commit, with '+dirty' when src/ has uncommitted changes (or 'unknown')."""
    try:
        head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain", "--", "src"],
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+dirty" if dirty else "")


def machine() -> str:
    """One line naming the machine and the software the figures depend on."""
    cpu = platform.processor() or platform.machine()
    return (f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()},"
            f" NumPy {np.__version__}, one thread")


def header(command: str) -> str:
    """The provenance line every result table starts with."""
    return (f"Machine: {machine()}; {dt.date.today().isoformat()}; commit {source_version()};"
            f" `{command}`")


def command_line() -> str:
    """How this benchmark was started, as a user would type it."""
    module = Path(sys.argv[0]).stem
    return " ".join([f"python -m bench.{module}", *sys.argv[1:]])


def write_result(name: str, markdown: str, out: Path | None = None) -> Path:
    """Write RESULTS/name.md (the provenance line, then the tables) and print it."""
    folder = out or RESULTS
    folder.mkdir(parents=True, exist_ok=True)
    text = header(command_line()) + "\n\n" + markdown.rstrip("\n") + "\n"
    path = folder / f"{name}.md"
    path.write_text(text)
    print(text)
    return path


def median_rate(work: Callable[[], Any], items: int, repeats: int, min_time: float = 0.2
                ) -> float:
    """Median items per CPU second of ``work`` (which handles ``items`` items per call)."""
    work()  # warm-up
    loops = 1
    while True:
        t = cpu_time()
        for _ in range(loops):
            work()
        if cpu_time() - t >= min_time / 4 or loops > 10_000:
            break
        loops *= 2
    rates = []
    for _ in range(repeats):
        t = cpu_time()
        for _ in range(loops):
            work()
        rates.append(items * loops / max(cpu_time() - t, 1e-9))
    return float(np.median(rates))


def build_scenario(spec: str | dict[str, Any]) -> Any:
    """A built-in name / TOML path, a scenario mapping (the generated family), or
    ``dynamic-K`` / ``gap-K`` (map K of bench/time.py's dynamic or gap family) → Scenario."""
    from uavplan.model.scenario_file import load_scenario, parse_scenario

    if isinstance(spec, dict):
        return parse_scenario(spec, source=f"<generated {spec.get('name', '?')}>")
    head, _, index = spec.partition("-")
    if head in ("dynamic", "gap") and index.isdigit():
        from .time import family_map, gap_map

        return (family_map if head == "dynamic" else gap_map)(int(index))
    return load_scenario(spec)


def build_problem(spec: str | dict[str, Any], waypoints: int | None = None) -> Any:
    """The planning problem all methods share: the scenario with D interior waypoints."""
    from uavplan.model.problem import PathProblem

    return PathProblem(build_scenario(spec), waypoints=waypoints)


def fingerprint(problem: Any) -> str:
    """Short id of (dims, bounds, objective values at fixed probe points) to prove sameness."""
    rng = np.random.default_rng(PROBE_SEED)
    probes = rng.uniform(problem.lower, problem.upper, (PROBE_COUNT, problem.dims))
    values = np.asarray(problem(probes), dtype=float)
    text = ";".join([str(problem.dims),
                     ",".join(f"{v:.9e}" for v in problem.lower),
                     ",".join(f"{v:.9e}" for v in problem.upper),
                     ",".join(f"{v:.9e}" for v in values)])
    return hashlib.sha256(text.encode()).hexdigest()[:16]


class BudgetSpent(Exception):
    """Raised by CountingObjective when its CPU limit is spent; timed_run ends the run there."""


@dataclass
class CountingObjective:
    """A problem behind a counter: evaluations, the best point within the budget, the trace of
    improvements, and CPU time split into the objective, the potential field and the rest.

    Feasibility checks made on each improvement are bookkeeping: timed apart and subtracted, so
    they never count against a method. With ``cpu_limit`` (CPU seconds since start) a call made
    after the limit raises BudgetSpent, and a batch that ends past it does not count: the best
    kept is the best within the CPU budget. The first batch always counts, whenever it ends (a
    run that has evaluated nothing has no result at all).
    """

    problem: Any
    budget: int
    cpu_limit: float | None = None
    nfev: int = 0
    best_j: float = np.inf
    best_x: np.ndarray | None = None
    trace: list[tuple[float, int, float, bool]] = field(default_factory=list)  # (cpu s, nfev, J, ok)
    eval_s: float = 0.0  # CPU seconds inside the objective
    field_s: float = 0.0  # CPU seconds inside the potential field
    field_calls: int = 0
    late: int = 0  # evaluations that ended past the CPU limit (not counted)
    #: the potential field CPFIBA's guidance uses (None: the problem's own); our optimizers
    #: get the field of their variant, as plan() gives it them
    field_mode: str | None = None
    _cpu0: float = 0.0
    _wall0: float = 0.0
    _paused: float = 0.0

    @property
    def dims(self) -> int:
        """Decision-space dimension (the problem's)."""
        return self.problem.dims

    @property
    def lower(self) -> np.ndarray:
        """Lower box bounds (a copy, so no library can alter the problem's)."""
        return np.array(self.problem.lower, dtype=float)

    @property
    def upper(self) -> np.ndarray:
        """Upper box bounds (a copy)."""
        return np.array(self.problem.upper, dtype=float)

    def start(self) -> None:
        """Start the run's clocks."""
        self._cpu0, self._wall0 = cpu_time(), time.perf_counter()
        self._paused = self.eval_s = self.field_s = 0.0

    def cpu_elapsed(self) -> float:
        """CPU seconds since start, without the wrapper's own bookkeeping."""
        return cpu_time() - self._cpu0 - self._paused

    def wall_elapsed(self) -> float:
        """Wall seconds since start, without the bookkeeping."""
        return time.perf_counter() - self._wall0 - self._paused

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """Batch objective (N, dims) → (N,), counted."""
        X = np.asarray(X, dtype=float)
        self._check_cpu()
        t = cpu_time()
        y = np.asarray(self.problem(X), dtype=float)
        self.eval_s += cpu_time() - t
        self._record(X, y)
        return y

    def single(self, x: np.ndarray) -> float:
        """One-solution objective (dims,) → float via the problem's fastest single path, counted."""
        x = np.asarray(x, dtype=float)
        self._check_cpu()
        t = cpu_time()
        y = float(self.problem.objective_single(x))
        self.eval_s += cpu_time() - t
        self._record(x[None, :], np.array([y]))
        return y

    def _check_cpu(self) -> None:
        """Raise BudgetSpent once the CPU limit is used up."""
        if self.cpu_limit is not None and self.nfev and self.cpu_elapsed() >= self.cpu_limit:
            raise BudgetSpent

    def guidance(self, X: np.ndarray, attract: float, repel: float) -> np.ndarray:
        """CPFIBA's potential-field hook, passed through and timed (not an evaluation)."""
        t = cpu_time()
        G = (self.problem.guidance(X, attract, repel) if self.field_mode is None
             else self._field(X, attract, repel))
        self.field_s += cpu_time() - t
        self.field_calls += 1
        return G

    @cached_property
    def _field(self) -> Any:
        from uavplan.model.guidance import PotentialField

        return PotentialField(self.problem.encoding, self.problem.cost, self.field_mode)

    def _record(self, X: np.ndarray, y: np.ndarray) -> None:
        t = self.cpu_elapsed()
        within = max(0, min(len(y), self.budget - self.nfev))
        self.nfev += len(y)
        if self.cpu_limit is not None and self.nfev > len(y) and t > self.cpu_limit:
            self.late += len(y)
            raise BudgetSpent  # the batch ended past the limit: it does not count
        if within == 0:
            return
        i = int(np.argmin(y[:within]))
        if y[i] < self.best_j:
            t_pause = cpu_time()
            self.best_j = float(y[i])
            self.best_x = X[i].copy()
            feasible = bool(self.problem.evaluate(X[i:i + 1]).feasible[0])
            self.trace.append((t, self.nfev - len(y) + i + 1, self.best_j, feasible))
            self._paused += cpu_time() - t_pause

    def summary(self) -> dict[str, Any]:
        """The run's measured outcome: best within budget, its breakdown, evaluations, trace."""
        counted = min(self.nfev - self.late, self.budget)
        out: dict[str, Any] = {"nfev": self.nfev, "nfev_counted": counted,
                               "budget": self.budget, "J": self.best_j, "eval_s": self.eval_s,
                               "field_s": self.field_s, "field_calls": self.field_calls,
                               "trace": [list(row) for row in self.trace]}
        if self.best_x is None:
            out.update(feasible=False, path_length=None, cost=None)
            return out
        ev = self.problem.evaluate(self.best_x[None, :])
        out.update(feasible=bool(ev.feasible[0]), path_length=float(ev.path_length[0]),
                   cost={"total": float(ev.total[0]), "length": float(ev.length[0]),
                         "threat": float(ev.threat[0]), "fuel": float(ev.fuel[0])},
                   x=[float(v) for v in self.best_x])
        return out


def timed_run(obj: CountingObjective, run: Callable[[CountingObjective, int], dict[str, Any]],
              seed: int) -> dict[str, Any]:
    """Run one method on the counting objective from fresh clocks → its measured record; a run
    stopped by the objective's CPU limit keeps its best within the limit."""
    obj.start()
    try:
        reported = run(obj, seed)
    except BudgetSpent:
        reported = {"stopped": "cpu limit"}
    cpu_s, wall_s = obj.cpu_elapsed(), obj.wall_elapsed()
    return {"seed": seed, "cpu_s": cpu_s, "time_s": wall_s, **reported, **obj.summary()}
