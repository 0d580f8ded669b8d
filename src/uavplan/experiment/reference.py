"""Reference cost of a scenario: long restarts of the strongest methods, then a local polish.

The result is the best-known J of a feasible path; `uavplan reference --write` stores it as
`reference_cost` in a scenario file, which `uavplan compare` uses to count successes.
"""

from __future__ import annotations

import re
import time
import tomllib
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import UserError
from ..files import write_atomic
from ..model.geodesic import scenario_geodesic
from ..model.problem import PathProblem
from ..model.scenario import Scenario
from ..optimize import DEFAULT_POPULATION, algorithms

#: The strongest methods, tried in this order (those not registered are skipped).
REFERENCE_METHODS = ("cpfiba", "deba")
REFERENCE_POPULATION = DEFAULT_POPULATION
#: Candidates (best first) handed to the local polish.
POLISH_CANDIDATES = 3
#: Rounds of Nelder–Mead then L-BFGS-B; a round that gains less than POLISH_GAIN stops it.
POLISH_ROUNDS = 6
POLISH_GAIN = 1e-9


@dataclass(frozen=True)
class Reference:
    """The best-known path of a scenario, how it was found, and the geodesic bound in 2D."""

    cost: float
    length: float
    feasible: bool
    path: list[list[float]]
    method: str
    seed: int
    before_polish: float
    methods: tuple[str, ...]
    geodesic: float | None
    lower_bound: float | None
    evaluations: int
    time_s: float

    @property
    def cost_text(self) -> str:
        """The value as written into a scenario file."""
        return repr(round(self.cost, 6))

    def to_dict(self) -> dict[str, Any]:
        """JSON layout of `uavplan reference --json`."""
        d = asdict(self)
        d["methods"] = list(self.methods)
        return d


def compute_reference(scenario: Scenario, restarts: int, evals: int, seed: int = 0
                      ) -> Reference:
    """Restarts of CPFIBA and DEBA with evals evaluations each, then a polish of the best few.

    Each polished candidate (the best POLISH_CANDIDATES runs, and in 2D the exact geodesic read
    at the waypoint stations) gets another evals evaluations of local descent.
    """
    from ..planning.planner import plan

    started = time.perf_counter()
    methods = tuple(m for m in REFERENCE_METHODS if m in algorithms())
    if not methods:
        raise UserError("reference: none of the methods " + ", ".join(REFERENCE_METHODS)
                        + " is available")
    if evals < 2 * REFERENCE_POPULATION:
        raise UserError(f"--evals: must be >= {2 * REFERENCE_POPULATION} (two populations of"
                        f" {REFERENCE_POPULATION}), got {evals}")
    problem = PathProblem(scenario)
    candidates: list[tuple[float, np.ndarray, str, int]] = []
    nfev = 0
    for r in range(restarts):
        for m in methods:
            p = plan(scenario, algorithm=m, seed=seed + r, population=REFERENCE_POPULATION,
                     iterations=evals, max_evals=evals, smooth=False)
            nfev += p.evaluations
            candidates.append((float(p.history[-1]), p.x, m, seed + r))
    candidates.sort(key=lambda c: c[0])
    candidates = candidates[:POLISH_CANDIDATES]
    x_geo = _geodesic_start(scenario, problem)
    if x_geo is not None:
        candidates.append((problem.objective_single(x_geo), x_geo, "geodesic", -1))
    best: tuple[float, np.ndarray, str, int, float] | None = None
    for f0, x0, m, s in candidates:
        x, used = polish(problem, x0, evals)
        nfev += used
        for y in (x, x0):
            ev = problem.evaluate(y[None])
            if bool(ev.feasible[0]) and (best is None or ev.total[0] < best[0]):
                best = (float(ev.total[0]), y, m, s, f0)
    if best is None:  # nothing feasible: report the least-penalised candidate as it is
        f0, x0, m, s = candidates[0]
        best = (f0, x0, m, s, f0)
    geodesic = scenario_geodesic(scenario)
    _, x, method, run_seed, before = best
    ev = problem.evaluate(x[None])
    lower = None
    if geodesic is not None:
        c = scenario.cost
        lower = (c.k1 + c.k3 * c.fuel_per_length) * geodesic
    return Reference(cost=float(ev.total[0]), length=float(ev.length[0]),
                     feasible=bool(ev.feasible[0]), path=problem.decode(x[None])[0].tolist(),
                     method=method, seed=run_seed, before_polish=before, methods=methods,
                     geodesic=geodesic, lower_bound=lower, evaluations=nfev,
                     time_s=time.perf_counter() - started)


def polish(problem: Any, x: np.ndarray, budget: int) -> tuple[np.ndarray, int]:
    """Local descent on the penalised objective: rounds of Nelder–Mead and L-BFGS-B in the box.

    Returns the best point seen and the evaluations used (at most about budget). Powell was
    tried first and left the penalty's kinks at the no-fly boundaries worse than it found them.
    """
    from scipy.optimize import Bounds, minimize

    bounds = Bounds(problem.lower, problem.upper)
    f = problem.objective_single(x)
    used = 1
    for _ in range(POLISH_ROUNDS):
        f_round = f
        for method in ("Nelder-Mead", "L-BFGS-B"):
            left = budget - used
            if left < 2 * problem.dims + 2:
                return x, used
            options = ({"maxfev": left, "adaptive": True, "xatol": 1e-9, "fatol": 1e-12}
                       if method == "Nelder-Mead" else {"maxfun": left})
            res = minimize(problem.objective_single, x, method=method, bounds=bounds,
                           options=options)
            used += int(res.nfev)
            if res.fun < f:
                x, f = np.asarray(res.x, dtype=float), float(res.fun)
        if f > f_round - POLISH_GAIN * abs(f_round):
            break
    return x, used


def _geodesic_start(scenario: Scenario, problem: Any) -> np.ndarray | None:
    """In 2D, the exact geodesic read at the encoding's stations (a start for the polish)."""
    if scenario.dim != 2:
        return None
    from ..model.geodesic import shortest_path

    geo = shortest_path(scenario.start, scenario.goal, [t.center for t in scenario.threats],
                        [t.radius for t in scenario.threats])
    enc = problem.encoding
    rel = geo.points - enc.start
    along, across = rel @ enc.axis, rel @ enc.normal
    if np.any(np.diff(along) <= 0):
        return None  # the geodesic turns back along the axis: not expressible as offsets
    stations = (enc.stations - enc.start) @ enc.axis
    return np.clip(np.interp(stations, along, across), problem.lower, problem.upper)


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
