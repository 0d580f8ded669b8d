"""Reference cost of a scenario: the planning pipeline from many seeds, and a long polish of
every seed route and of every restart's result.

The result is the best-known J of a feasible path; `uavplan reference --write` stores it as
`reference_cost` in a scenario file, which `uavplan compare` uses to count successes. It is
found by a longer and wider search than any single plan makes: every seed route of the seed
stage polished to convergence, then ``restarts`` pipeline runs of ``evals`` evaluations each
(their search spends what the polish leaves), each also polished to convergence.
"""

from __future__ import annotations

import re
import time
import tomllib
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import UserError
from ..files import write_atomic
from ..model.problem import PathProblem
from ..model.scenario import Scenario
from ..model.shortest import scenario_geodesic_result
from ..optimize import DEFAULT_POPULATION

#: SLSQP iterations of each long polish.
LONG_POLISH = 1000


@dataclass(frozen=True)
class Reference:
    """The best-known path of a scenario, how it was found, and the geodesic bound in 2D."""

    cost: float
    length: float
    feasible: bool
    path: list[list[float]]
    method: str  # "seed route k" or "restart (seed s)"
    seed: int
    before_polish: float
    methods: tuple[str, ...]
    geodesic: float | None
    lower_bound: float | None
    evaluations: int
    time_s: float
    stopped: str = ""  # why it stopped early ("" when it ran its whole budget)

    @property
    def cost_text(self) -> str:
        """The value as written into a scenario file."""
        return repr(round(self.cost, 6))

    def to_dict(self) -> dict[str, Any]:
        """JSON layout of `uavplan reference --json`."""
        d = asdict(self)
        d["methods"] = list(self.methods)
        return d


Progress = Callable[[int, int, float], None]  # (done, total, best J so far)


def compute_reference(scenario: Scenario, restarts: int, evals: int, seed: int = 0,
                      time_limit: float | None = None, progress: Progress | None = None
                      ) -> Reference:
    """The best feasible J over the long polish of every seed route and ``restarts`` pipeline
    runs (seeds seed, seed + 1, …) of ``evals`` evaluations each, each polished long too.
    ``time_limit`` (wall seconds) stops between steps; ``progress`` hears of every step."""
    from ..planning.planner import plan
    from ..planning.polish import polish
    from ..planning.seed import seed_routes

    started = time.perf_counter()
    if evals < 2 * DEFAULT_POPULATION:
        raise UserError(f"--evals: must be >= {2 * DEFAULT_POPULATION} (two populations of"
                        f" {DEFAULT_POPULATION}), got {evals}")
    problem = PathProblem(scenario)
    seeds = seed_routes(problem)
    total = len(seeds.X) + restarts
    best: tuple[float, np.ndarray, str, int, float] | None = None
    nfev, done, stopped = 0, 0, ""

    def consider(x0: np.ndarray, method: str, run_seed: int) -> None:
        nonlocal best, nfev, done
        before = float(problem(x0[None])[0])
        result = polish(problem, x0, max_iter=LONG_POLISH)
        nfev += result.evaluations + 1
        ev = problem.evaluate(result.x[None])
        if bool(ev.feasible[0]) and (best is None or ev.total[0] < best[0]):
            best = (float(ev.total[0]), result.x, method, run_seed, before)
        done += 1
        if progress is not None:
            progress(done, total, best[0] if best else float("inf"))

    def out_of_time() -> bool:
        return time_limit is not None and time.perf_counter() - started > time_limit

    for k, x0 in enumerate(seeds.X):
        if out_of_time():
            stopped = "time limit reached"
            break
        consider(x0, f"seed route {k} ({seeds.labels[k]})", -1)
    for r in range(restarts):
        if stopped or out_of_time():
            stopped = "time limit reached"
            break
        p = plan(scenario, seed=seed + r, iterations=max(1, evals // DEFAULT_POPULATION - 1),
                 max_evals=evals, smooth=False)
        nfev += p.evaluations
        consider(p.x, f"restart (seed {seed + r})", seed + r)
    if best is None:
        raise UserError(f"{scenario.name}: no feasible path found in {done} polished starts;"
                        " try more --restarts or --evals")
    cost, x, method, run_seed, before = best
    ev = problem.evaluate(x[None])
    geo = scenario_geodesic_result(scenario)
    geodesic = geo.length if geo is not None and geo.exact else None
    lower = None
    if geo is not None:  # J >= (k1 + k3·fuel) · L >= that times the least length's bound
        c = scenario.cost
        lower = (c.k1 + c.k3 * c.fuel_per_length) * geo.lower_bound
    return Reference(cost=float(ev.total[0]), length=float(ev.length[0]),
                     feasible=bool(ev.feasible[0]), path=problem.decode(x[None])[0].tolist(),
                     method=method, seed=run_seed, before_polish=before,
                     methods=("seed routes", "pipeline restarts"), geodesic=geodesic,
                     lower_bound=lower, evaluations=nfev, time_s=time.perf_counter() - started,
                     stopped=stopped)


_HEADER = re.compile(r"^\s*\[\[?\s*[A-Za-z0-9_\"'.\- ]+\]\]?\s*(#.*)?$")
_REFERENCE_LINE = re.compile(r"^\s*reference_cost\s*=")


def set_reference_cost_text(text: str, value: str) -> str:
    """The TOML text with `reference_cost = value` at the top level; other lines unchanged."""
    lines = text.splitlines(keepends=True)
    first_table = next((i for i, ln in enumerate(lines) if _HEADER.match(ln)), len(lines))
    for i in range(first_table):
        if _REFERENCE_LINE.match(lines[i]):
            ending = lines[i][len(lines[i].rstrip("\r\n")):]
            lines[i] = f"reference_cost = {value}{ending or chr(10)}"
            return "".join(lines)
    at = first_table
    while at > 0 and first_table < len(lines) and not lines[at - 1].strip():
        at -= 1
    if at > 0 and not lines[at - 1].endswith("\n"):
        lines[at - 1] += "\n"
    lines.insert(at, f"reference_cost = {value}\n")
    return "".join(lines)


def write_reference_cost(file: str | Path, cost_text_or_value: float | str) -> None:
    """Store reference_cost in a scenario TOML file, keeping every other byte as it was."""
    path = Path(file)
    value = (cost_text_or_value if isinstance(cost_text_or_value, str)
             else repr(round(float(cost_text_or_value), 6)))
    try:
        text = path.read_text(encoding="utf-8")
        before = tomllib.loads(text)
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise UserError(f"{path}: cannot read the scenario file to write: {exc}") from None
    new = set_reference_cost_text(text, value)
    try:
        after = tomllib.loads(new)
    except tomllib.TOMLDecodeError:
        after = None
    if after != {**before, "reference_cost": float(value)}:
        raise UserError(f"{path}: cannot place reference_cost safely in this file; add"
                        f" `reference_cost = {value}` at the top level by hand")
    write_atomic(path, new)
