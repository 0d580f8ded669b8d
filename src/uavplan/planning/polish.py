"""The polish stage: local refinement of a path on the exact flight cost J with the constraints.

SLSQP (scipy.optimize) minimises J over the decision vector subject to every margin of
model/margins.py being ≥ a small safety margin. All derivatives come from finite differences
taken in one batch evaluation: each cost piece and margin reads at most three consecutive
points, so perturbing every third waypoint at once (three colours per coordinate block) gives
the whole gradient and constraint Jacobian from 1 + 3·(dim − 1) paths, whatever the number of
waypoints. The polish never returns a path that is worse or less feasible than its start, as
scipy's differential_evolution(polish=True) keeps the better of the two.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from ..model.margins import MarginLayout
from ..model.problem import PathProblem
from .seed import ROUTE_CLASSES, PlanarObstacles, class_anchors, side_signature, track_classes

#: Zone pairs within this fraction of the area's extent of a segment get a no-fly margin.
PAIR_REACH = 0.1
#: Every margin is kept this far inside its constraint, relative to the area's extent (SLSQP
#: meets its constraints only to its own tolerance).
SAFETY = 1e-6
#: Finite-difference step, relative to the area's extent.
STEP = 1e-7
#: SLSQP's iteration limit and its tolerance on J, relative to the start's J (1e-8: 12 % less
#: CPU than an absolute 1e-10 on paper-3d and jacksboro, same successes over 30 and 12 seeds).
#: Of paper-3d (30 seeds), jacksboro (6) and the 3D family (10 maps × 3), only jacksboro's
#: polish reaches the limit; 150 instead of 200 (bench/ablation.py, row "polish to 200", 30
#: seeds) costs it 0.03 % of the median J (p = 1e-6, successes 29/30 either way) and saves 13 %
#: of its plan's CPU; paper-2d's and paper-3d's plans are the same.
MAX_ITER = 150
TOLERANCE = 1e-8
#: Distinct paths polish_best screens at most (the search's best first), the SLSQP iterations
#: of each screening polish before the best is refined to the end, and the fewest evaluations
#: left for a polish to start at all.
POLISH_STARTS = 6
SCREEN_ITERATIONS = 15
POLISH_MINIMUM = 10
#: With the 3D terrain classes, a seed or class route is screened when its objective is within
#: this share of the search's best: on the tuning half of bench/terrain3d.py, paper-3d and
#: jacksboro (3 seeds, every start screened) the screen's winners started at most 3.3 % above
#: it; paper-3d's and jacksboro's other starts, 6–90 % above, never won and cost CPU.
CLASS_SLACK = 0.05
#: With the 3D terrain classes, the distinct starts screened at most (the search's best, then
#: the cheapest of each other class) and each screen's SLSQP iterations. On the tuning half
#: (12 maps × 6 seeds, every start within the slack screened and fully polished: the screen's
#: pick against the best full polish) the third-cheapest class or beyond never held the best
#: basin that the first three missed (the same 2 picks of 72 off by more than 0.2 % with 3 or
#: 6 starts), and 25 iterations picked better than 15 (mean excess over the best full polish
#: 0.009 % against 0.023 %); on held-out t3d-valleys-05 (the diagnosis, bench/tables/
#: terrain3d-valleys.md) the best basin's class routes reach it only after 15–25 iterations.
#: Two starts, not three: on the tuning half (12 maps × 30 seeds, side by side with 24083b5)
#: 90/90 within 1 % on every kind with either, at 0.91 × the old CPU with two, 0.95–0.99 × with
#: three (`python -m bench.terrain3d --maps 12 --runs 30 --half tune --baseline DIR`).
CLASS_STARTS = 2
CLASS_SCREEN_ITERATIONS = 25


class _OutOfBudget(Exception):
    """Raised inside the objective when the polish's time or evaluations are spent."""


@dataclass(frozen=True)
class Polished:
    """The polish's result: the best point, its penalised objective, what it cost."""

    x: np.ndarray
    objective: float
    improved: bool
    evaluations: int  # paths evaluated (values and finite differences)
    iterations: int
    cpu_s: float
    message: str


def polish(problem: PathProblem, x0: np.ndarray, time_limit: float | None = None,
           max_iter: int = MAX_ITER, max_evals: int | None = None) -> Polished:
    """Refine x0 on J with the constraints; never worse or less feasible than x0. Within
    ``time_limit`` wall seconds and ``max_evals`` path evaluations (the final check of the
    candidates included) when given."""
    started, wall = time.process_time(), time.perf_counter()
    enc, cost = problem.encoding, problem.cost
    x0 = np.clip(np.asarray(x0, dtype=float), problem.lower, problem.upper)
    start_ev = problem.evaluate(x0[None])
    extent = float(np.ptp(np.asarray(problem.scenario.area, dtype=float)))
    layout = MarginLayout(cost, enc.decode(x0[None])[0], PAIR_REACH * extent)
    h = STEP * extent
    D, blocks = enc.count, enc.dims // enc.count
    perturb = np.zeros((3 * blocks, enc.dims))
    for b in range(blocks):
        for colour in range(3):
            perturb[3 * b + colour, b * D + np.arange(colour, D, 3)] = h
    # for each colour, the one interior waypoint (0-based) among a margin's support points
    support = layout.support - 1  # path points → interior waypoint indices
    support = np.where((support >= 0) & (support < D), support, -1)
    member = np.full((3, len(support)), -1)
    for colour in range(3):
        for j in range(3):
            hit = (support[:, j] >= 0) & (support[:, j] % 3 == colour)
            member[colour, hit] = support[hit, j]
    # where the finite differences go, as index arrays (one gather each instead of a loop over
    # the perturbation rows): variable j of block b at waypoint w moves with row 3·b + w % 3;
    # margin m's entry in that row belongs to the variable of its waypoint member[colour, m]
    var_wp = np.arange(enc.dims) % D
    var_row = 3 * (np.arange(enc.dims) // D) + var_wp % 3
    jac_row, jac_margin, jac_var = [], [], []
    for row in range(len(perturb)):
        b, colour = divmod(row, 3)
        m = np.flatnonzero(member[colour] >= 0)
        jac_row.append(np.full(len(m), row))
        jac_margin.append(m)
        jac_var.append(b * D + member[colour, m])
    jac_row, jac_margin, jac_var = (np.concatenate(v).astype(np.intp)
                                    for v in (jac_row, jac_margin, jac_var))
    count = {"paths": 0}
    best = {"x": x0, "f": float(start_ev.objective[0])}
    iterates: list[np.ndarray] = []  # the points SLSQP evaluated (its iterates, line search)
    deadline = None if time_limit is None else wall + time_limit
    # evaluations kept for the exact check at the end: the start, the end, the best seen
    budget = None if max_evals is None else max_evals - 3
    safety = SAFETY * extent

    def pieces(X: np.ndarray):
        if budget is not None and count["paths"] + len(X) > budget:
            raise _OutOfBudget
        count["paths"] += len(X)
        return layout.evaluate(enc.decode(X))

    cache: dict[bytes, tuple[float, np.ndarray, np.ndarray, np.ndarray]] = {}

    def at(x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """J, the margins, the gradient and the margins' Jacobian at x, from one batch of x and
        its perturbations: SLSQP asks for the derivatives at almost every point it asks the
        value of (it backtracks rarely), and one batch of 1 + 3·blocks paths costs about what
        the derivatives alone did (jacksboro: 0.53 ms for 8 paths, 0.28 ms for 1), so the
        polish evaluates nearly half as many batches as with separate value calls."""
        key = x.tobytes()
        if key not in cache:
            if deadline is not None and time.perf_counter() > deadline:
                raise _OutOfBudget
            iterates.append(x.copy())
            p = pieces(np.vstack([x, x + perturb]))
            f, margin = float(p.cost[0]), p.margins[0]
            if (margin >= 0).all() and f < best["f"]:
                best["x"], best["f"] = x.copy(), f
            dseg = (p.segment_cost[1:] - p.segment_cost[0]) / h
            dpoint = (p.point_cost[1:] - p.point_cost[0]) / h
            dmargin = (p.margins[1:] - p.margins[0]) / h
            grad = (dseg[var_row, var_wp] + dseg[var_row, var_wp + 1]
                    + dpoint[var_row, var_wp + 1])
            jac = np.zeros((len(layout), enc.dims))
            jac[jac_margin, jac_var] = dmargin[jac_row, jac_margin]
            cache.clear()
            cache[key] = (f, margin, grad, jac)
        return cache[key]

    message, iterations = "", 0
    try:
        res = minimize(lambda x: at(x)[0], x0, jac=lambda x: at(x)[2],
                       method="SLSQP", bounds=list(zip(problem.lower, problem.upper, strict=True)),
                       constraints=[{"type": "ineq", "fun": lambda x: at(x)[1] - safety,
                                     "jac": lambda x: at(x)[3]}],
                       options={"maxiter": max_iter,
                                "ftol": TOLERANCE * max(1.0, abs(float(start_ev.total[0])))})
        message, iterations = str(res.message), int(res.nit)
        end = np.clip(res.x, problem.lower, problem.upper)
    except _OutOfBudget:
        message, end = "time or evaluation budget reached", best["x"]
    # SLSQP may end a hair outside a constraint, and the margins here are a little stricter than
    # the exact check: every iterate and the points on the way back to the best margin-feasible
    # point are candidates too, all judged by the exact evaluation in one batch
    candidates = [best["x"] + f * (end - best["x"]) for f in (1.0, 0.9, 0.7, 0.4, 0.0)]
    candidates += iterates
    if max_evals is not None:  # the most recent candidates that the budget still allows
        room = max(1, max_evals - count["paths"] - 1)
        candidates = [end, best["x"], *iterates][:room]
    ev = problem.evaluate(np.array(candidates))
    count["paths"] += len(candidates)
    i = int(np.argmin(ev.objective))
    x, f = candidates[i], float(ev.objective[i])
    start_f = float(start_ev.objective[0])
    if not f < start_f:
        x, f = x0, start_f
    count["paths"] += 1  # the start, evaluated first
    return Polished(x, f, f < start_f, count["paths"], iterations,
                    time.process_time() - started, message)


@dataclass(frozen=True)
class Screened:
    """polish_best's result: the best point, its penalised objective, the evaluations spent and
    the distinct starts screened."""

    x: np.ndarray
    objective: float
    evaluations: int
    starts: int


def polish_best(problem: PathProblem, x: np.ndarray, objective: float, seeds: np.ndarray,
                time_limit: float | None = None, max_evals: int | None = None,
                max_iter: int = MAX_ITER, classes: str = ROUTE_CLASSES,
                class_starts: np.ndarray | None = None, obstacles: PlanarObstacles | None = None
                ) -> Screened:
    """The polish stage: a short polish of the search's best x and of each seed route in
    another class (a seed's own objective says little of where its polish ends), then a full
    polish of the best (up to ``max_iter`` SLSQP iterations); within ``time_limit`` wall
    seconds and ``max_evals`` evaluations; ``classes``: the 3D classes told apart (seed.py).
    With ``class_starts`` (3D: the seed stage's terrain-class routes) the seeds and they are
    screened when their objective is within CLASS_SLACK of x's, the cheapest of each class
    first, CLASS_STARTS at most (x even alone), each for CLASS_SCREEN_ITERATIONS iterations,
    and the pick refined for what its screen left of ``max_iter`` (alone: all of it).
    ``obstacles``: the seed stage's (2D; else made again, for the classes)."""
    deadline = None if time_limit is None else time.perf_counter() + time_limit

    def left() -> float | None:
        return None if deadline is None else deadline - time.perf_counter()

    def spent(pending: int) -> bool:
        remaining = left()
        return (remaining is not None and remaining <= 0) or (
            max_evals is not None and pending + POLISH_MINIMUM > max_evals)

    def evals(pending: int) -> int | None:
        return None if max_evals is None else max_evals - pending

    candidates, evaluations = [x, *seeds], 0
    count, screen, rest = POLISH_STARTS, SCREEN_ITERATIONS, max_iter
    if class_starts is not None:  # 3D terrain classes: the seeds within the slack of x
        others = np.vstack([np.reshape(seeds, (-1, problem.dims)), class_starts])
        value = problem(others) if len(others) else np.zeros(0)
        evaluations += len(value)
        order = np.argsort(value, kind="stable")  # the cheapest of each class stands for it
        candidates = [x, *others[order[value[order] <= (1 + CLASS_SLACK) * objective]]]
        count, screen = CLASS_STARTS, min(CLASS_SCREEN_ITERATIONS, max_iter)
    starts = distinct_classes(problem, candidates, classes, obstacles)[:count]
    if class_starts is not None and len(starts) > 1:
        # the pick goes on from where its screen ended for the rest of the limit (the other
        # screens took that CPU); screened alone, x is refined for the whole limit after it
        rest = max_iter - screen
    screened: list[tuple[float, np.ndarray]] = [(objective, x)]
    for x0 in starts if len(starts) > 1 or class_starts is not None else []:
        if spent(evaluations):
            break
        result = polish(problem, x0, time_limit=left(), max_iter=screen,
                        max_evals=evals(evaluations))
        evaluations += result.evaluations
        screened.append((result.objective, result.x))
    best_f, best_x = min(screened, key=lambda item: item[0])
    if rest > 0 and not spent(evaluations):
        result = polish(problem, best_x, time_limit=left(), max_iter=rest,
                        max_evals=evals(evaluations))
        evaluations += result.evaluations
        if result.objective < best_f:
            best_x, best_f = result.x, result.objective
    return Screened(best_x, best_f, evaluations, len(starts))


def distinct_classes(problem: PathProblem, starts: list[np.ndarray],
                     classes: str = ROUTE_CLASSES, obstacles: PlanarObstacles | None = None
                     ) -> list[np.ndarray]:
    """The starts in order, without those in the same class as an earlier one: in 2D the same
    side of every disk and zone, in 3D the same terrain class (seed.track_classes: the same
    side of, or over, every threat and terrain extremum) or with ``classes`` "grid" the same
    side of the axis and altitude band. ``obstacles``: the scenario's planar obstacles, if
    made already (2D: PlanarObstacles.of takes 0.1 s over near-1000's 979 zones)."""
    enc, scn = problem.encoding, problem.scenario
    if enc.dim == 2:
        anchors = (obstacles or PlanarObstacles.of(scn)).anchors
        keys = [tuple(side_signature(enc.decode(x[None])[0], anchors, enc.normal))
                for x in starts]
    elif classes == "grid":
        D, middle = enc.count, np.mean([enc.lower[enc.count], enc.upper[enc.count]])
        keys = [(bool(np.mean(x[:D]) >= 0), bool(np.mean(x[D:]) >= middle)) for x in starts]
    else:
        anchors, footprint = class_anchors(problem)
        tracks = enc.decode(np.asarray(starts).reshape(len(starts), -1))[..., :2]
        keys = [tuple(k) for k in track_classes(tracks, anchors, footprint, enc.normal)]
    seen, out = set(), []
    for key, x in zip(keys, starts, strict=True):
        if key not in seen:
            seen.add(key)
            out.append(x)
    return out
