"""replan(): a new continuation from a state in flight, with airspace added, within a deadline.

    state (position, heading, time) + added zone files
      → the continuation scenario (the plan's scenario file re-read from the state)
      → a lead-in along the current heading (fixed-wing: the first turn fits the turn radius)
      → plan() from the lead-in's end under what is left of the deadline
      → the joined continuation, checked whole with the exact cost model from the state
      → or, when none is feasible in time, the safe fallback (hover, or a loiter circle)

The deadline is wall time from the call, building the scenario (reading the added files)
included. The continuation is a Plan like any other (its polyline starts at the state), so
export and report read it back from plan.json through the ``replan`` record it carries.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import UserError
from ..model.continuation import continuation_scenario
from ..model.cost import CostModel
from ..model.scenario import Scenario
from ..model.schedule import path_profile
from .flown import TAUT_ABSOLUTE_MARGIN, Flown, clear_of_obstacles
from .metrics import flight_metrics
from .planner import Plan, plan
from .seed import PlanarObstacles, class_geodesics
from .smoothing import Smoothed

#: Default deadline of a replan (wall seconds).
DEFAULT_TIME_LIMIT = 1.0
#: Lead-in lengths tried, in turn radii: 2 r lets the first turn reach 90° when the next leg is
#: as long; the longer ones allow sharper turns back; 1 r (a first turn of up to 53°) when a
#: zone close ahead blocks the longer ones.
LEAD_IN_RADII = (2.0, 4.0, 8.0, 1.0)
#: Share of the deadline's remainder one planning attempt may take (the rest: checks, retries).
ATTEMPT_SHARE = 0.7
#: Wall seconds a planning attempt takes before it can return anything (its problem, seed
#: stage and probe: 8-10 ms on paper-2d's continuation, idle machine, measured): with less
#: time left none is started, and the reply is the best found so far or the fallback.
MIN_ATTEMPT_S = 0.012
#: The lead-in's climb in 3D at most this share of the climb limit (the rest: the first turn's).
LEAD_IN_CLIMB = 0.9
#: The state lies on the remaining route when its first leg leaves within this of the heading.
HEADING_TOLERANCE = 1e-6
#: Rejoins: the knots of the remaining route's rest they may rejoin at (shares of its knots),
#: the homotopy classes of the detour to each, and the share of the deadline they may take.
REJOIN_POINTS = (0.3, 0.6, 1.0)
REJOIN_CLASSES = 2
REJOIN_SHARE = 0.3
#: Sides of the polygon circumscribing a loiter circle (its feasibility is checked on it).
LOITER_SIDES = 36


@dataclass(frozen=True)
class FlightState:
    """Where the vehicle is: local position (scenario dim), horizontal heading (radians from
    +x, counter-clockwise) and the time since the plan's departure (seconds)."""

    position: tuple[float, ...]
    heading: float
    time_s: float

    def to_dict(self) -> dict[str, Any]:
        """JSON form (the heading in degrees clockwise from north, as autopilots give it)."""
        return {"position": list(self.position), "time_s": self.time_s,
                "heading_deg": (90.0 - math.degrees(self.heading)) % 360.0}


@dataclass(frozen=True)
class Fallback:
    """What the vehicle does when no continuation is found in time: hover where it is
    (multirotor) or a loiter circle of the turn radius (fixed-wing), with its own feasibility."""

    kind: str  # "hover" or "loiter"
    center: tuple[float, ...]
    radius: float
    feasible: bool
    why: str  # "" when feasible

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        return {"kind": self.kind, "center": list(self.center), "radius": self.radius,
                "feasible": self.feasible, "why": self.why}


@dataclass(frozen=True, eq=False)
class Replan:
    """A replan's outcome: the continuation (a Plan from the state, None when none was found
    in time), the flown prefix, the fallback, and the wall time it took."""

    state: FlightState
    scenario: Scenario
    continuation: Plan | None
    prefix: np.ndarray  # (K, dim): the original flown path up to the state
    fallback: Fallback
    added: tuple[str, ...]
    time_s: float  # wall seconds of the replan itself, from the inputs read to the reply
    attempts: int
    read_s: float = 0.0  # wall seconds reading the added files and building the scenario

    @property
    def feasible(self) -> bool:
        """Whether a feasible continuation was found."""
        return self.continuation is not None and self.continuation.feasible

    def record(self) -> dict[str, Any]:
        """plan.json's ``replan`` record: enough to rebuild the continuation's scenario."""
        return {"state": self.state.to_dict(), "added": list(self.added),
                "prefix": self.prefix.tolist(), "fallback": self.fallback.to_dict(),
                "time_s": self.time_s, "read_s": self.read_s, "attempts": self.attempts,
                "feasible": self.feasible}


def flown_track(plan_: Plan) -> tuple[np.ndarray, np.ndarray]:
    """The plan's flown path as knots (K, dim) at seconds after departure (K,), as the cost
    model schedules it: a wait at a point is a second knot there, later."""
    points = _flown_points(plan_)
    arrive, waits, _ = path_profile(plan_.scenario, points)
    knots = np.repeat(points, 2, axis=0)
    times = np.column_stack([arrive, arrive + waits]).ravel()
    keep = np.concatenate([[True], np.diff(times) > 0])
    return knots[keep], times[keep]


def flown_times(plan_: Plan) -> np.ndarray:
    """Seconds after departure at each knot of the plan's flown track (flown_track)."""
    return flown_track(plan_)[1]


def state_at(plan_: Plan, at_s: float) -> FlightState:
    """The state ``at_s`` seconds after departure along the plan's flown track (its schedule:
    cruise speed, waits); the heading is that of the leg being flown (or next, while waiting);
    UserError at or after arrival."""
    if not (math.isfinite(at_s) and at_s >= 0):
        raise UserError(f"--at: must be a finite number of seconds ≥ 0, got {at_s!r}")
    points, times = flown_track(plan_)
    if at_s >= times[-1]:
        raise UserError(f"--at: {at_s:g} s is at or after the arrival ({times[-1]:.1f} s after"
                        " departure): nothing is left to replan")
    k = min(int(np.searchsorted(times, at_s, side="right") - 1), len(points) - 2)
    u = (at_s - times[k]) / max(times[k + 1] - times[k], 1e-300)
    position = points[k] + u * (points[k + 1] - points[k])
    moving = np.flatnonzero(np.linalg.norm(np.diff(points[:, :2], axis=0), axis=1)[k:] > 0)
    step = points[k + 1 + moving[0]] - points[k + moving[0]] if len(moving) else points[-1] - \
        points[0]
    return FlightState(tuple(float(v) for v in position), math.atan2(step[1], step[0]),
                       float(at_s))


def prefix_until(plan_: Plan, state: FlightState) -> np.ndarray:
    """The flown track's knots before the state's time, then the state's position."""
    points, times = flown_track(plan_)
    return np.vstack([points[times < state.time_s], np.asarray(state.position)[None]])


def remaining_route(plan_: Plan, state: FlightState) -> np.ndarray:
    """The rest of the plan's flown track from the state: the state's position, then the knots
    after its time (zero-length legs, such as waits, dropped). (K, dim)."""
    points, times = flown_track(plan_)
    route = np.vstack([np.asarray(state.position, dtype=float)[None], points[times > state.time_s]])
    keep = np.concatenate([[True], np.linalg.norm(np.diff(route, axis=0), axis=1) > 1e-9])
    return route[keep]


def on_route(route: np.ndarray, state: FlightState) -> bool:
    """Whether the route leaves the state along its heading (the state lies on the route, as
    ``--at`` gives it): only then may the vehicle fly on along it without a turn."""
    if len(route) < 2:
        return False
    first = route[1, :2] - route[0, :2]
    gap = (math.atan2(first[1], first[0]) - state.heading + math.pi) % (2 * math.pi) - math.pi
    return abs(gap) <= HEADING_TOLERANCE


def replan(original: Plan, state: FlightState, added: tuple[str | Path, ...] = (),
           time_limit: float = DEFAULT_TIME_LIMIT, seed: int = 0,
           **plan_options: Any) -> Replan:
    """A feasible continuation from ``state`` to the goal with the airspace files ``added``,
    respecting the turn radius from the current heading and the climb limit, found within
    ``time_limit`` wall seconds from the moment the added files are read and the scenario built
    (that reading is ``read_s``, apart); otherwise the fallback.

    The remaining route is tried first: when nothing new blocks it, it is the continuation;
    otherwise it seeds every planning attempt (the search can rejoin it)."""
    if not (math.isfinite(time_limit) and time_limit > 0):
        raise UserError(f"--time-limit: must be a positive number of seconds, got {time_limit!r}")
    reading = time.perf_counter()
    files = tuple(str(Path(f).resolve()) for f in added)
    scenario = continuation_scenario(original.scenario, state.position, files, state.time_s)
    # the clock starts once the inputs are read (start-up, reported apart as read_s): reading
    # files takes what their size takes, and a deadline cannot shorten it
    started = time.perf_counter()
    deadline = started + time_limit
    models = _Models(scenario)
    radius = scenario.constraints.min_turn_radius
    remaining = remaining_route(original, state)
    along = on_route(remaining, state) or radius <= 0
    attempts, found = 0, None
    if along and len(remaining) >= 2:
        found = _route_plan(models, remaining, "remaining route", "remaining", seed, started)
    route = remaining if along else None
    leads = [(lead, entry) for lead in (LEAD_IN_RADII if radius > 0 else (0.0,))
             if (entry := _lead_in(models, state, route, lead * radius)) is not None]
    rejoins: dict[float, tuple[np.ndarray, ...]] = {}
    # (polishing the seeds without a search first was tried: on 30 pop-up cases under load it
    # succeeded 27 times, the whole pipeline 29: the search's guided start repairs the seeds)
    for lead, entry in leads:
        left = deadline - time.perf_counter()
        if (found is not None and found.feasible) or left <= 0.02 * time_limit:
            break
        attempts += 1
        if lead not in rejoins:
            rejoins[lead] = tuple(_rejoins(models, entry, route, lead * radius,
                                           time.perf_counter() + REJOIN_SHARE * left))
            for path in rejoins[lead]:
                found = _better(found, _route_plan(models, path if lead <= 0 else np.vstack(
                    [np.asarray(scenario.start, dtype=float)[None], path]), "rejoin",
                    "rejoin", seed, started))
        left = deadline - time.perf_counter()
        if ATTEMPT_SHARE * left > MIN_ATTEMPT_S and left > 0.02 * time_limit:
            found = _better(found, _attempt(models, entry, route, lead * radius,
                                            ATTEMPT_SHARE * left, seed, plan_options,
                                            rejoins[lead]))
    fallback = safe_fallback(scenario, state, models.exact)
    return Replan(state, scenario, found, prefix_until(original, state), fallback, files,
                  time.perf_counter() - started, attempts, started - reading)


def _better(found: Plan | None, candidate: Plan) -> Plan:
    """The better continuation: feasible over infeasible, then the lower objective."""
    if found is None or (candidate.feasible, -_objective(candidate)) > (
            found.feasible, -_objective(found)):
        return candidate
    return found


def _rejoins(models: _Models, entry: np.ndarray, route: np.ndarray | None, lead_in: float,
             deadline: float) -> list[np.ndarray]:
    """Routes from the lead-in's end around every obstacle (the shortest and one of another
    homotopy class: exact geodesics, moved just clear) to a knot of the remaining route, then
    on along it, for knots at REJOIN_POINTS of its rest. 2D only (in 3D a detour's altitude
    would have to follow the terrain within the climb limit: linear altitudes broke the
    clearance on every jacksboro case tried; there the remaining route seeds the search
    instead). None after ``deadline``; none without a route the vehicle is on."""
    scenario = models.scenario
    if route is None or scenario.dim != 2 or time.perf_counter() > deadline:
        return []
    run = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(route[:, :2], axis=0).T))])
    rest = np.flatnonzero(run > lead_in + 1e-9)
    if not len(rest):
        return []
    obstacles = PlanarObstacles.of(scenario)
    margin = TAUT_ABSOLUTE_MARGIN * float(np.ptp(np.asarray(scenario.area, dtype=float)))
    picks = sorted({int(rest[round(f * (len(rest) - 1))]) for f in REJOIN_POINTS})
    out = []
    for j in picks:
        try:
            detours = class_geodesics(entry[:2], route[j, :2], obstacles, REJOIN_CLASSES,
                                      deadline=deadline)
        except UserError:  # out of time, or no way round to that knot
            continue
        for detour in detours:
            path = np.vstack([clear_of_obstacles(detour, obstacles, margin)[:-1], route[j:]])
            keep = np.concatenate([[True], np.linalg.norm(np.diff(path, axis=0), axis=1) > 0])
            out.append(path[keep])
    return out


def _objective(plan_: Plan) -> float:
    """The penalised objective of a continuation's flown path (to keep the least infeasible)."""
    assert plan_.flown is not None
    return float(plan_.flown.evaluation.objective[0])


class _Models:
    """The continuation scenario and its two cost models, made once per replan."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.exact = CostModel(scenario)
        self.integral = CostModel(scenario, altitude_term="integral")


def _route_plan(models: _Models, points: np.ndarray, label: str, source: str, seed: int,
                started: float) -> Plan:
    """A given route (the remaining one, a rejoin) as a continuation Plan: flown as it is,
    evaluated by the continuation scenario's exact cost model."""
    evaluation = models.exact.evaluate(points[None])
    smoothed = Smoothed(points, float(evaluation.length[0]), bool(evaluation.feasible[0]),
                        "polyline")
    flown = Flown(points, source, models.integral.evaluate(points[None]))
    return Plan(models.scenario.with_waypoints(len(points) - 2), label, seed, 0, 0, points,
                evaluation, smoothed, np.array([float(evaluation.objective[0])]), np.zeros(1),
                2, time.perf_counter() - started, flown=flown)


def _lead_in(models: _Models, state: FlightState, route: np.ndarray | None,
             length: float) -> np.ndarray | None:
    """The lead-in's end: ``length`` metres along the heading (none when 0: the state), in 3D
    at the altitude the route the vehicle is on has there (its climb carries on), else level,
    else climbing, whichever leg is clear first; None when it leaves the area or none is."""
    scenario = models.scenario
    start = np.asarray(scenario.start, dtype=float)
    if length <= 0:
        return start
    entry = start.copy()
    entry[:2] += length * np.array([math.cos(state.heading), math.sin(state.heading)])
    (lo_x, hi_x), (lo_y, hi_y) = scenario.area
    if not (lo_x <= entry[0] <= hi_x and lo_y <= entry[1] <= hi_y) or \
            math.dist(entry[:2], scenario.goal[:2]) <= 1e-6:
        return None
    if scenario.dim == 2:
        clear = models.exact.evaluate(np.stack([start, entry])[None]).feasible[0]
        return entry if clear else None
    rise = LEAD_IN_CLIMB * length * min(math.tan(math.radians(
        scenario.constraints.max_climb_deg)), 1.0)
    levels = [start[2], start[2] + rise, start[2] + rise / 2]
    if route is not None:
        run = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(route[:, :2], axis=0).T))])
        ahead = float(np.interp(length, run, route[:, 2]))
        levels.insert(0, min(max(ahead, start[2] - rise), start[2] + rise))
    legs = np.repeat(np.stack([start, entry])[None], len(levels), axis=0)
    legs[:, 1, 2] = levels
    evaluation = models.exact.evaluate(legs)
    clear = np.flatnonzero(evaluation.feasible)
    return legs[clear[0], 1] if len(clear) else None


def _attempt(models: _Models, entry: np.ndarray, route: np.ndarray | None, lead_in: float,
             time_limit: float, seed: int, plan_options: dict[str, Any],
             rejoins: tuple[np.ndarray, ...] = ()) -> Plan:
    """One continuation: plan from the lead-in's end (the state itself when ``lead_in`` is
    0), the rest of the route the vehicle is on and the rejoins as seeds, joined to the state
    and evaluated whole with the continuation scenario's models."""
    scenario = models.scenario
    tail = []
    if route is not None:
        run = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(route[:, :2], axis=0).T))])
        tail = [np.vstack([entry[None], route[run > lead_in + 1e-9]])]
    sub_scenario = replace(scenario, start=tuple(float(v) for v in entry)) if lead_in > 0 \
        else scenario
    sub = plan(sub_scenario, seed=seed, time_limit=max(time_limit, 1e-3),
               seed_paths=(*tail, *rejoins), **plan_options)
    return _joined(models, sub) if lead_in > 0 else sub


def _joined(models: _Models, sub: Plan) -> Plan:
    """The sub-plan with the state's position put before each of its paths, evaluated with the
    continuation scenario's cost models (so the lead-in and its turn are checked)."""
    scenario, model, integral = models.scenario, models.exact, models.integral
    start = np.asarray(scenario.start, dtype=float)[None]
    path = np.vstack([start, sub.path])
    smooth_pts = np.vstack([start, sub.smoothed.points])
    smooth_ev = model.evaluate(smooth_pts[None])
    smoothed = Smoothed(smooth_pts, float(smooth_ev.length[0]), bool(smooth_ev.feasible[0]),
                        sub.smoothed.method)
    flown = None
    if sub.flown is not None:
        points = np.vstack([start, sub.flown.points])
        flown = Flown(points, sub.flown.source, integral.evaluate(points[None]))
    return replace(sub, scenario=scenario.with_waypoints(len(path) - 2), path=path,
                   evaluation=model.evaluate(path[None]), smoothed=smoothed, flown=flown,
                   x=None)


def safe_fallback(scenario: Scenario, state: FlightState,
                  model: CostModel | None = None) -> Fallback:
    """Hover at the state (no turn radius) or loiter on a circle of the turn radius beside the
    heading, on the side whose circle is clear; feasibility checked with the exact cost."""
    position = np.asarray(scenario.start, dtype=float)
    radius = scenario.constraints.min_turn_radius
    if radius <= 0:
        ahead = position.copy()
        ahead[0] += 1e-6 * max(1.0, float(np.max(np.abs(position))))  # a zero-length hop
        clear = flight_metrics(scenario, np.vstack([position, ahead])).min_zone_distance_m
        inside = clear is None or clear > 0
        return Fallback("hover", tuple(position.tolist()), 0.0, inside,
                        "" if inside else "the state is inside a no-fly zone")
    best = None
    for side in (1.0, -1.0):  # left, then right of the heading
        normal = np.array([-math.sin(state.heading), math.cos(state.heading)]) * side
        center = position.copy()
        center[:2] += radius * normal
        fallback = _loiter(scenario, center, radius, model or CostModel(scenario))
        if fallback.feasible:
            return fallback
        best = best or fallback
    assert best is not None
    return best


def _loiter(scenario: Scenario, center: np.ndarray, radius: float,
            model: CostModel) -> Fallback:
    """A loiter circle checked on its circumscribing polygon (which contains it) and by its
    centre's distance to the zones (a zone inside the polygon would not touch its edges)."""
    angles = np.linspace(0.0, 2.0 * math.pi, LOITER_SIDES + 1)
    outer = radius / math.cos(math.pi / LOITER_SIDES)
    ring = np.repeat(center[None], LOITER_SIDES + 1, axis=0)
    ring[:, 0] += outer * np.cos(angles)
    ring[:, 1] += outer * np.sin(angles)
    evaluation = model.evaluate(ring[None])
    broken = [k for k, v in evaluation.violations.items() if k != "turn" and v[0] > 0]
    ahead = center.copy()
    ahead[0] += 1e-6 * max(1.0, float(np.max(np.abs(center))))
    clear = flight_metrics(scenario, np.vstack([center, ahead])).min_zone_distance_m
    if clear is not None and clear <= outer:
        broken.append("no_fly")
    why = "" if not broken else "the loiter circle breaks " + ", ".join(sorted(set(broken)))
    return Fallback("loiter", tuple(center.tolist()), radius, not broken, why)


def _flown_points(plan_: Plan) -> np.ndarray:
    """The path the plan flies (its smoothed path when it has no flown one)."""
    return plan_.flown.points if plan_.flown is not None else plan_.smoothed.points
