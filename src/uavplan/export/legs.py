"""The legs a fixed-wing adds to its planned path — a climb-out from the ground at the start and
a landing approach down a glide slope to the ground at the goal — placed so that they meet the
scenario's constraints, checked with the scenario's own cost model.

The legs join the path at P_j and leave it at P_k, each a waypoint of the path or a point
JOIN_STEPS-th of the way along one of its legs.

* climb-out: from the ground at the start (home) straight toward P_j at the
  take-off climb angle (the lesser of TAKEOFF_CLIMB_DEG and max_climb_deg) until P_j's altitude,
  then level to P_j; the take-off item sits where the climb ends.
* approach: from P_k straight to the approach entry A (climbing or descending
  within the climb limit), then down the glide slope to touchdown on the ground at the goal. A
  lies on a glide line from one of APPROACH_HEADINGS headings about the goal (every
  HEADING_STEP_DEG) at one of ENTRY_LEVELS heights evenly up to the ceiling (in 2D at the
  path's altitude); the glide lines that fail on their own are dropped first.
* each whole route (launch, climb-out, the path from P_j to P_k, approach, touchdown) is one
  path for the scenario's CostModel — zones, threats, area, ceiling, the climb limit, the turn
  radius — and its clearance is the cost model's exact segment check (terrain.segment_shortfall)
  at min_clearance, except on the two legs that touch the ground: there the clearance asked for
  grows from 0 at the ground end with the height of the leg above a surface rising at half its
  angle (an obstacle clearance surface under the glide path, as instrument approaches have),
  up to min_clearance; the leg is checked in TAPER_STEPS pieces, each at the clearance asked
  for at its ground-side end. Of the routes that pass, the one whose added legs are the
  shortest is flown (the flown route plus the part of the plan it leaves out is the plan's
  length plus the legs', so this is also the one that strays least from the plan; ties: the one
  that keeps more of it); none passing is a LegsError (the command line exits 3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..model.cost import FEASIBILITY_TOL, CostModel
from ..model.scenario import Scenario
from ..terrain.ground import segment_shortfall
from .options import FixedWingLegs

#: Climb angle of a fixed-wing take-off (degrees; also the take-off item's pitch), unless the
#: scenario allows less.
TAKEOFF_CLIMB_DEG = 15.0
#: Approach headings tried about the goal, HEADING_STEP_DEG apart.
APPROACH_HEADINGS = 72
HEADING_STEP_DEG = 360.0 / APPROACH_HEADINGS
#: Approach entry heights tried in 3D, evenly up to the ceiling.
ENTRY_LEVELS = 24
#: Where legs may join the path: its waypoints and JOIN_STEPS − 1 points evenly along each leg.
JOIN_STEPS = 4
#: Approaches kept per join point (the shortest that pass on their own), and the most whole
#: routes checked (shortest first): bounds the work whatever the scenario.
KEEP_PER_JOIN, MAX_ROUTES_CHECKED = 8, 500
#: Pieces of the clearance taper on a leg that touches the ground.
TAPER_STEPS = 8
#: Shorter horizontal gaps (metres) are one point: a climb that ends at its waypoint.
SAME_POINT = 1e-6


class LegsError(Exception):
    """No take-off climb-out or landing approach of a fixed-wing meets the constraints."""


@dataclass(frozen=True)
class _Leg:
    """A climb-out (launch … P_j) or approach (P_k … touchdown) and what it needs."""

    points: np.ndarray  # (n, 3)
    item: int  # the take-off item's point (climb-out) or the approach entry A (approach)
    vertex: int  # the path waypoint it joins
    heading: float  # approach heading (degrees clockwise from north); the climb-out's likewise
    violations: dict[str, float]

    @property
    def violation(self) -> float:
        """The summed violation of the leg alone."""
        return sum(self.violations.values())

    @property
    def length(self) -> float:
        """Its length in 3D."""
        return float(np.linalg.norm(np.diff(self.points, axis=0), axis=1).sum())


class _Checker:
    """The scenario's cost model with the clearance of the legs that touch the ground tapered."""

    def __init__(self, scenario: Scenario, climb_slope: float, glide_slope: float) -> None:
        self.dim = scenario.dim
        low = replace(scenario.constraints, min_clearance=0.0)
        self.model = CostModel(replace(scenario, constraints=low))
        self.terrain = scenario.ground
        self.clearance = scenario.constraints.min_clearance
        #: How fast the asked-for clearance grows per metre from the ground end of each leg.
        self.growth = tuple(t - math.tan(math.atan(t) / 2) for t in (climb_slope, glide_slope))

    def violations(self, points: np.ndarray, from_ground: bool, to_ground: bool
                   ) -> dict[str, np.ndarray]:
        """Violations by kind (N,) of routes (N, P, 3) that leave the ground at their first
        point and / or land at their last (the clearance tapered on those legs)."""
        evaluation = self.model.evaluate(points[..., :self.dim])
        out = dict(evaluation.violations)
        if self.dim == 3 and self.clearance > 0.0:
            out["clearance"] = self.tapered_clearance(points, from_ground, to_ground)
        return out

    def tapered_clearance(self, points: np.ndarray, from_ground: bool, to_ground: bool
                          ) -> np.ndarray:
        """Σ over segments (the ground legs in pieces) of the worst shortfall below ground +
        the clearance asked for there, per route (N,): each piece lowered by its clearance c
        and checked at offset 0 (ground + c − z is ground − (z − c)), one exact check for all."""
        N, P = points.shape[:2]
        lo, hi = int(from_ground), P - 1 - int(to_ground)
        parts = [(points[:, lo:hi], np.diff(points[:, lo:hi + 1], axis=1),
                  np.full((N, max(hi - lo, 0)), self.clearance))]
        if from_ground:
            parts.append(self.taper(points[:, 0], points[:, 1], self.growth[0]))
        if to_ground:
            parts.append(self.taper(points[:, -1], points[:, -2], self.growth[1]))
        starts = np.concatenate([p[0] for p in parts], axis=1)
        steps = np.concatenate([p[1] for p in parts], axis=1)
        offsets = np.concatenate([p[2] for p in parts], axis=1)
        lowered = starts - np.stack([np.zeros_like(offsets), np.zeros_like(offsets), offsets],
                                    axis=-1)
        below = segment_shortfall(self.terrain, lowered.reshape(-1, 3), steps.reshape(-1, 3),
                                  0.0)
        return np.maximum(below.reshape(N, -1), 0.0).sum(axis=1)

    def taper(self, ground: np.ndarray, end: np.ndarray, growth: float
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Legs from points on the ground (N, 3) to ``end`` (N, 3) as pieces (starts, steps
        (N, K, 3), clearances (N, K)): TAPER_STEPS up to where the asked-for clearance reaches
        min_clearance, each at the clearance asked for at its start, then the rest."""
        step = end - ground
        run = np.maximum(np.hypot(step[:, 0], step[:, 1]), SAME_POINT)
        full = self.clearance / growth
        cuts = np.minimum(1.0, full * np.arange(TAPER_STEPS + 1) / TAPER_STEPS / run[:, None])
        cuts = np.column_stack([cuts, np.ones(len(run))])
        f0, f1 = cuts[:, :-1], cuts[:, 1:]
        starts = ground[:, None] + f0[..., None] * step[:, None]
        return (starts, (f1 - f0)[..., None] * step[:, None],
                np.minimum(self.clearance, growth * f0 * run[:, None]))


def _one(violations: dict[str, np.ndarray], i: int = 0) -> dict[str, float]:
    """Route i's violations as plain numbers."""
    return {k: float(v[i]) for k, v in violations.items()}


def _compass(dx: float, dy: float) -> float:
    """Heading of a horizontal direction, degrees clockwise from north in [0, 360)."""
    return math.degrees(math.atan2(dx, dy)) % 360.0


def _climb_out(launch: np.ndarray, path: np.ndarray, j: int, slope: float,
               checker: _Checker) -> _Leg | None:
    """Launch → end of climb → P_j, climbing at ``slope`` (tan of the climb angle)
    toward P_j up to its altitude; None when the climb cannot reach it before P_j."""
    target = path[j]
    step = target[:2] - launch[:2]
    d = float(np.hypot(*step))
    rise = float(target[2] - launch[2])
    run = rise / slope
    if rise <= 0.0 or d <= SAME_POINT or run > d + SAME_POINT:
        return None
    u = step / d
    pts = [launch]
    if run < d - SAME_POINT:
        pts.append(np.array([*(launch[:2] + run * u), target[2]]))
    pts.append(target)
    points = np.array(pts)
    return _Leg(points, 1, j, _compass(*u), _one(checker.violations(points[None], True, False)))


def _glides(touchdown: np.ndarray, heights: list[float], slope: float, checker: _Checker
            ) -> list[tuple[float, np.ndarray]]:
    """(heading, approach entry A) of every glide line to touchdown down ``slope`` (tan of the
    glide slope), from APPROACH_HEADINGS headings and the entry heights above touchdown, that
    meets the constraints on its own."""
    lines = []
    for i in range(APPROACH_HEADINGS):
        heading = i * HEADING_STEP_DEG
        u = np.array([math.sin(math.radians(heading)), math.cos(math.radians(heading))])
        lines += [(heading, np.array([*(touchdown[:2] - h / slope * u), touchdown[2] + h]))
                  for h in heights]
    pairs = np.array([[entry, touchdown] for _, entry in lines])
    bad = sum(checker.violations(pairs, False, True).values())
    return [line for line, b in zip(lines, bad, strict=True) if b <= FEASIBILITY_TOL]


def _approaches(path: np.ndarray, touchdown: np.ndarray, k: int,
                glides: list[tuple[float, np.ndarray]], checker: _Checker) -> list[_Leg]:
    """P_k → A → touchdown for every glide line (A reached in a straight line from P_k)."""
    if not glides:
        return []
    routes = np.array([[path[k], entry, touchdown] for _, entry in glides])
    violations = checker.violations(routes, False, True)
    return [_Leg(route, 1, k, heading, _one(violations, i))
            for i, (route, (heading, _)) in enumerate(zip(routes, glides, strict=True))
            if float(np.hypot(*(route[1, :2] - route[0, :2]))) > SAME_POINT]


def _kept(legs: list[_Leg]) -> list[_Leg]:
    """The KEEP_PER_JOIN shortest legs that pass on their own, and the least bad of the rest."""
    good = sorted((leg for leg in legs if leg.violation <= FEASIBILITY_TOL),
                  key=lambda leg: leg.length)[:KEEP_PER_JOIN]
    bad = [leg for leg in legs if leg.violation > FEASIBILITY_TOL]
    return good + ([min(bad, key=lambda leg: leg.violation)] if bad else [])


def _entry_heights(scenario: Scenario, path: np.ndarray, touchdown: np.ndarray) -> list[float]:
    """Approach entry heights above touchdown: in 3D ENTRY_LEVELS evenly up to the ceiling, in
    2D the path's own (it flies level)."""
    if scenario.dim == 2:
        return [float(path[1, 2] - touchdown[2])]
    ceiling = scenario.constraints.ceiling
    assert ceiling is not None
    top = ceiling - float(touchdown[2])
    return [top * i / ENTRY_LEVELS for i in range(1, ENTRY_LEVELS + 1) if top > 0.0]


def fixed_wing_legs(scenario: Scenario, path: np.ndarray, home: float,
                    glide_slope_deg: float, allow_infeasible: bool = False
                    ) -> tuple[np.ndarray, FixedWingLegs, dict[str, float]]:
    """The whole route of a fixed-wing (launch on the ground at the start, climb-out, the path,
    approach, touchdown on the ground at the goal: (M, 3) local x, y, z AMSL), where its legs
    are, and its violations by kind (all 0 unless allow_infeasible let a failing one through);
    LegsError naming what does not fit. ``path`` is the checked mission path (3D points, a 2D
    path at its flight altitude), ``home`` the AMSL ground height at the start."""
    max_climb = scenario.constraints.max_climb_deg
    if glide_slope_deg > max_climb:
        raise LegsError(f"the glide slope {glide_slope_deg:g}° ([vehicle] glide_slope_deg or"
                        f" --glide-slope) is steeper than the climb limit max_climb_deg"
                        f" {max_climb:g}°: no landing approach can meet both")
    climb_deg = min(TAKEOFF_CLIMB_DEG, max_climb)
    path = np.asarray(path, dtype=float)
    goal = path[-1]
    ground = (float(scenario.ground.height(np.array(goal[0]), np.array(goal[1])))
              if scenario.dim == 3 else home)
    launch = np.array([path[0, 0], path[0, 1], home])
    touchdown = np.array([goal[0], goal[1], ground])
    climb, glide = math.tan(math.radians(climb_deg)), math.tan(math.radians(glide_slope_deg))
    checker = _Checker(scenario, climb, glide)
    joins, kept = _join_points(path)
    vertices = range(1, len(joins))
    climbs = [leg for j in vertices
              if (leg := _climb_out(launch, joins, j, climb, checker)) is not None]
    heights = _entry_heights(scenario, path, touchdown)
    glides = _glides(touchdown, heights, glide, checker)
    approaches = [leg for k in vertices for leg in _kept(_approaches(joins, touchdown, k, glides,
                                                                     checker))]
    if allow_infeasible:  # the straight fallbacks, when nothing could even be placed
        climbs = climbs or [_straight(np.vstack([launch, joins[1]]), 1, 1, True, False,
                                      checker)]
        approaches = approaches or [_straight(np.vstack([joins[-3], joins[-2], touchdown]),
                                              len(joins) - 3, 1, False, True, checker)]
    if not climbs:
        raise LegsError(f"no take-off fits: a climb at {climb_deg:g}° from the ground at the"
                        f" start reaches no waypoint's altitude before that waypoint")
    if not approaches:
        raise LegsError(f"no landing approach fits: every glide line down {glide_slope_deg:g}°"
                        f" to the ground at the goal from {APPROACH_HEADINGS} headings and"
                        f" {len(heights)} entry height{'s' * (len(heights) != 1)} fails the"
                        f" scenario's constraints")
    along = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(joins, axis=0), axis=1))])
    good_climbs = [c for c in climbs if c.violation <= FEASIBILITY_TOL]
    good_approaches = [a for a in approaches if a.violation <= FEASIBILITY_TOL]
    pairs = sorted((c.length + a.length, along[c.vertex] + along[-1] - along[a.vertex], n, m)
                   for n, c in enumerate(good_climbs) for m, a in enumerate(good_approaches)
                   if c.vertex < a.vertex)
    for _, _, n, m in pairs[:MAX_ROUTES_CHECKED]:
        joined = _join(joins, kept, good_climbs[n], good_approaches[m], climb_deg,
                       glide_slope_deg, checker)
        if all(v <= FEASIBILITY_TOL for v in joined[2].values()):
            return joined
    climb_leg = min(climbs, key=lambda leg: (leg.violation, leg.vertex))
    later = [a for a in approaches if a.vertex > climb_leg.vertex]
    if allow_infeasible and later:
        approach_leg = min(later, key=lambda leg: (leg.violation, leg.length))
        return _join(joins, kept, climb_leg, approach_leg, climb_deg, glide_slope_deg, checker)
    raise LegsError(_why(climbs, approaches, climb_deg, glide_slope_deg))


def _straight(points: np.ndarray, vertex: int, item: int, from_ground: bool, to_ground: bool,
              checker: _Checker) -> _Leg:
    """A leg as given (the straight fallback allow_infeasible flies when none fits), checked."""
    return _Leg(points, item, vertex, 0.0,
                _one(checker.violations(points[None], from_ground, to_ground)))


def _join_points(path: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The path's points with JOIN_STEPS − 1 more evenly along each leg (where a climb-out may
    end or an approach begin), and which of them are the path's own waypoints."""
    steps = JOIN_STEPS
    f = np.arange(steps) / steps
    legs = path[:-1, None] + f[None, :, None] * np.diff(path, axis=0)[:, None]
    joins = np.vstack([legs.reshape(-1, path.shape[1]), path[-1:]])
    kept = np.zeros(len(joins), dtype=bool)
    kept[::steps] = True
    return joins, kept


def _join(joins: np.ndarray, kept: np.ndarray, climb: _Leg, approach: _Leg, climb_deg: float,
          glide_slope_deg: float, checker: _Checker
          ) -> tuple[np.ndarray, FixedWingLegs, dict[str, float]]:
    """The route of one climb-out and one approach joined by the path between them (its own
    waypoints, and the points where the legs join it), checked."""
    j, k = climb.vertex, approach.vertex
    inside = [i for i in range(j, k + 1) if kept[i] or i in (j, k)]
    middle = joins[inside]
    head = climb.points[:-1]
    route = np.vstack([head, middle, approach.points[1:]])
    offset = len(head) + len(middle) - 1  # the index of P_k in the route
    legs = FixedWingLegs(takeoff=climb.item, approach=offset + approach.item,
                         climb_deg=climb_deg, glide_slope_deg=glide_slope_deg,
                         approach_heading_deg=round(approach.heading, 3))
    return route, legs, _one(checker.violations(route[None], True, True))


def _why(climbs: list[_Leg], approaches: list[_Leg], climb_deg: float,
         glide_slope_deg: float) -> str:
    """One sentence on what failed: the least-violating climb-out or approach."""
    def text(leg: _Leg) -> str:
        return ", ".join(f"{k} {v:.3g}" for k, v in leg.violations.items()
                         if v > FEASIBILITY_TOL) or "none alone; their turns where they join"

    best_climb = min(climbs, key=lambda leg: leg.violation)
    best = min(approaches, key=lambda leg: leg.violation)
    if best_climb.violation > FEASIBILITY_TOL:
        return (f"no take-off fits: every climb-out at {climb_deg:g}° from the ground at the"
                f" start toward the path fails the scenario's constraints (the least bad:"
                f" {text(best_climb)})")
    return (f"no landing approach fits: down a {glide_slope_deg:g}° glide slope to the ground at"
            f" the goal from {APPROACH_HEADINGS} headings and its entry heights,"
            f" joined from the path anywhere in {JOIN_STEPS} steps per leg, every one fails the"
            f" scenario's constraints (the least bad, heading {best.heading:.0f}°: {text(best)})")
