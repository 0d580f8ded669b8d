"""The timeline of a path and its space-time checks: when each point is flown (constant
speed along the path, optional waits at the waypoints), and the violations and threat cost of
the scenario's time-dependent airspace (timed zones, moving threats, other flights' intents)
for a batch of paths. Pieces a fleet planner and a replanner call as they are."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..airspace.timed import Dynamic, RoundMovers, TimedPolygons
from ..workspace import Workspace
from .scenario import Scenario

#: The violation kinds of the time-dependent airspace.
TIME_KINDS = ("timed_zone", "moving_threat", "intent")


#: Waits tried at each waypoint when the vehicle may hover (seconds): 0, then 1 s doubling to
#: 1024 s; the wait chosen is the first that clears the next leg (every choice is checked
#: exactly afterwards, so the ladder decides only how good the schedule is, never whether a
#: path counts as feasible).
WAIT_LADDER = np.concatenate([[0.0], 2.0 ** np.arange(11)])
#: Constant speeds tried between min_speed and max_speed (besides the cruise speed).
SPEED_STEPS = 8
#: A timeline meets the time constraints when their summed depth is at most this (metres).
TIME_TOL = 1e-9


@dataclass(frozen=True)
class Timeline:
    """Flight times of paths flown at ``speed`` (m/s), start at time 0 (departure)."""

    speed: float

    def times(self, seg_len: np.ndarray, waits: np.ndarray | None = None,
              speed: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Arrival and leaving times (N, P) of every point, seconds after departure, from the
        segment lengths (N, S), the waits (N, P) at the points (hover, ≥ 0) and each path's
        constant speed (N,) (default: the timeline's)."""
        N, S = seg_len.shape
        rate = self.speed if speed is None else np.asarray(speed, dtype=float)[:, None]
        flight = np.empty((N, S + 1))
        flight[:, 0] = 0.0
        np.cumsum(np.divide(seg_len, rate, out=flight[:, 1:]), axis=1, out=flight[:, 1:])
        if waits is None:
            return flight, flight
        waited = np.cumsum(waits, axis=1)
        arrive = flight + np.concatenate([np.zeros((N, 1)), waited[:, :-1]], axis=1)
        return arrive, flight + waited


@dataclass(frozen=True, eq=False)
class Profile:
    """How each of N paths is flown in time: its constant speed (N,) and its waits (N, P) at
    the points (None: no waits)."""

    speed: np.ndarray
    waits: np.ndarray | None = None


def space_time_segments(paths: np.ndarray, arrive: np.ndarray, leave: np.ndarray,
                        origin: np.ndarray, waits: bool = False) -> tuple[np.ndarray, ...]:
    """The flight as space-time segments (p, v, t0, t1), rows in path order (p centred on
    ``origin``): the S segments of each path; with ``waits``, 2P − 1 rows a path, the wait at
    point i (v = 0, arrive → leave) at row 2i and segment i at row 2i + 1."""
    N, P, dim = paths.shape
    q = paths - origin[:dim]
    step = np.diff(paths, axis=1)
    if not waits:
        return (q[:, :-1].reshape(-1, dim), step.reshape(-1, dim), leave[:, :-1].reshape(-1),
                arrive[:, 1:].reshape(-1))
    p = np.empty((N, 2 * P - 1, dim))
    v = np.zeros((N, 2 * P - 1, dim))
    t0 = np.empty((N, 2 * P - 1))
    t1 = np.empty((N, 2 * P - 1))
    p[:, 0::2], p[:, 1::2] = q, q[:, :-1]
    v[:, 1::2] = step
    t0[:, 0::2], t1[:, 0::2] = arrive, leave
    t0[:, 1::2], t1[:, 1::2] = leave[:, :-1], arrive[:, 1:]
    return (p.reshape(-1, dim), v.reshape(-1, dim), t0.reshape(-1), t1.reshape(-1))


class SpaceTime:
    """The scenario's time-dependent airspace compiled for batch checks (None parts absent),
    and the choice of each path's speed and waits (a 1D schedule per candidate path)."""

    def __init__(self, dynamic: Dynamic, departure: float, origin: np.ndarray, dim: int,
                 speed: float, min_speed: float | None = None, max_speed: float | None = None,
                 allow_wait: bool = False) -> None:
        """Compile ``dynamic`` for paths of ``dim`` coordinates in the frame on ``origin``;
        ``departure``: the clock seconds of time 0; the vehicle's speeds and waits."""
        self.origin = np.asarray(origin, dtype=float)
        self.dim = dim
        self.timeline = Timeline(speed)
        self.allow_wait = allow_wait
        #: Whether a path clear at cruise speed flies it (the default) rather than the earliest
        #: clear arrival among the other speeds (bench/ablation.py --speed-plan compares both).
        self.cruise_first = True
        low, high = min_speed or speed, max_speed or speed
        ladder = np.geomspace(low, high, SPEED_STEPS) if high > low else np.zeros(0)
        #: Other constant speeds to try, nearest the cruise speed first.
        self.speeds = ladder[np.argsort(np.abs(np.log(ladder / speed)), kind="stable")]
        self.speeds = self.speeds[self.speeds != speed]
        #: The last time (s after departure) at which anything timed changes: after it, waiting
        #: helps nothing (None when only constant velocities move).
        self.horizon = _horizon(dynamic, departure)
        movers = [t for t in dynamic.threats if t.moves]
        fixed = [t for t in dynamic.threats if not t.moves]
        self.moving = RoundMovers.of(movers, departure, origin) if movers else None
        self.timed_round = RoundMovers.of(fixed, departure, origin) if fixed else None
        self.timed_polygons = (TimedPolygons.of(dynamic.zones, departure, origin)
                               if dynamic.zones else None)
        self.intents = (TimedPolygons.of(dynamic.intents, departure, origin)
                        if dynamic.intents else None)
        self._last: tuple[np.ndarray, np.ndarray, Profile] | None = None
        self._evaluated: tuple[np.ndarray, np.ndarray, tuple, Profile | None] | None = None
        #: The evaluation's work arrays (segment rows), reused from call to call.
        self.work = Workspace()
        #: Eq. 7's sample fractions and distance floor (the cost model's)
        self.fractions, self.min_distance = np.array([0.5]), 1e-6

    @classmethod
    def of(cls, scenario: Scenario, origin: np.ndarray, fractions: np.ndarray,
           min_distance: float) -> SpaceTime | None:
        """The scenario's checks (Eq. 7 sampled at ``fractions`` of each segment, distances
        clamped at ``min_distance``), or None for a static scenario."""
        if not scenario.dynamic:
            return None
        out = cls(scenario.dynamic, scenario.departure_s, origin, scenario.dim, scenario.speed,
                  scenario.min_speed, scenario.max_speed, scenario.allow_wait)
        out.fractions, out.min_distance = np.asarray(fractions, dtype=float), min_distance
        return out

    @property
    def schedules(self) -> bool:
        """Whether paths may be flown otherwise than at cruise speed without stopping."""
        return self.allow_wait or len(self.speeds) > 0

    def segments(self, paths: np.ndarray, seg_len: np.ndarray, profile: Profile | None = None,
                 waits: bool = True) -> tuple[np.ndarray, ...]:
        """Space-time segments (p, v, t0, t1) of paths (N, P, dim) flown by ``profile``
        (default: cruise speed); the waits as rows of their own unless ``waits`` is False."""
        if profile is None:
            arrive, leave = self.timeline.times(seg_len)
            return space_time_segments(paths, arrive, leave, self.origin)
        arrive, leave = self.timeline.times(seg_len, profile.waits, profile.speed)
        return space_time_segments(paths, arrive, leave, self.origin,
                                   waits and profile.waits is not None)

    def profile(self, paths: np.ndarray, seg_len: np.ndarray) -> Profile:
        """Each path's schedule: cruise speed without waits when that meets the time
        constraints; else, among the other speeds and (allow_wait) the waits, the one that
        meets them and arrives first; else the one of least violation."""
        N = paths.shape[0]
        if self._last is not None and self._last[0] is paths and self._last[1] is seg_len:
            return self._last[2]
        cruise = Profile(np.full(N, self.timeline.speed))
        if not self.schedules:
            return cruise
        candidates = [cruise] + [Profile(np.full(N, s)) for s in self.speeds]
        if self.allow_wait:
            candidates.append(self.wait_schedule(paths, seg_len))
        violation = np.stack([self.depth(paths, seg_len, c) for c in candidates])  # (C, N)
        arrival = np.stack([self.timeline.times(seg_len, c.waits, c.speed)[0][:, -1]
                            for c in candidates])
        ok = violation <= TIME_TOL
        rank = np.where(ok, arrival, np.inf)
        if self.cruise_first:
            rank[0] = np.where(ok[0], -np.inf, np.inf)  # cruise when it is clear
        best = np.where(ok.any(axis=0), np.argmin(rank, axis=0), np.argmin(violation, axis=0))
        rows = np.arange(N)
        speed = np.stack([c.speed for c in candidates])[best, rows]
        waits = None
        if self.allow_wait:
            waits = np.where((best == len(candidates) - 1)[:, None], candidates[-1].waits, 0.0)
        out = Profile(speed, waits)
        self._last = (paths, seg_len, out)
        return out

    def wait_schedule(self, paths: np.ndarray, seg_len: np.ndarray) -> Profile:
        """Waits at the points, leg by leg at cruise speed: at each point the first wait of
        WAIT_LADDER after which hovering there and flying the next leg meet the time
        constraints (the one of least violation when none does)."""
        N, P, dim = paths.shape
        C = len(WAIT_LADDER)
        waits = np.zeros((N, P))
        now = np.zeros(N)
        q = np.repeat(paths - self.origin[:dim], C, axis=0)  # (N·C, P, dim)
        steps = np.repeat(np.diff(paths, axis=1), C, axis=0)
        hold = np.tile(WAIT_LADDER, N)
        for i in range(P - 1):
            start = np.repeat(now, C)
            duration = np.repeat(seg_len[:, i], C) / self.timeline.speed
            p = np.concatenate([q[:, i], q[:, i]])
            v = np.concatenate([np.zeros_like(steps[:, i]), steps[:, i]])
            t0 = np.concatenate([start, start + hold])
            t1 = np.concatenate([start + hold, start + hold + duration])
            bad = self._rows_depth(p, v, t0, t1)
            bad = (bad[:N * C] + bad[N * C:]).reshape(N, C)
            clear = bad <= TIME_TOL
            pick = np.where(clear.any(axis=1), np.argmax(clear, axis=1), np.argmin(bad, axis=1))
            waits[:, i] = WAIT_LADDER[pick]
            now = now + waits[:, i] + seg_len[:, i] / self.timeline.speed
        return Profile(np.full(N, self.timeline.speed), waits)

    def _parts(self) -> tuple[tuple[str, tuple], ...]:
        return (("timed_zone", (self.timed_polygons, self.timed_round)),
                ("moving_threat", (self.moving,)), ("intent", (self.intents,)))

    def _rows_depth(self, p: np.ndarray, v: np.ndarray, t0: np.ndarray, t1: np.ndarray
                    ) -> np.ndarray:
        """Summed depth of space-time rows into everything timed (M,)."""
        total = np.zeros(len(t0))
        for _, parts in self._parts():
            for part in parts:
                if part is not None:
                    total += part.depth(p, v, t0, t1)
        return total

    def depth(self, paths: np.ndarray, seg_len: np.ndarray, profile: Profile) -> np.ndarray:
        """Summed time-constraint depth of each path (N,) flown by ``profile``."""
        rows = self.segments(paths, seg_len, profile)
        return self._rows_depth(*rows).reshape(paths.shape[0], -1).sum(axis=1)

    def violations(self, paths: np.ndarray, seg_len: np.ndarray, profile: Profile | None = None
                   ) -> dict[str, np.ndarray]:
        """Per kind of TIME_KINDS the summed depth (N,) of the paths' pieces into what is
        active when they are flown (each path by ``profile``, default: its 1D schedule)."""
        return self._evaluate(paths, seg_len, profile)[0]

    def threat_cost(self, paths: np.ndarray, seg_len: np.ndarray,
                    profile: Profile | None = None) -> np.ndarray:
        """Eq. 7's term (N,) of the moving and timed round threats, each sample at its time
        (a wait adds none: Eq. 7 weighs by length); paths flown as in :meth:`violations`."""
        return self._evaluate(paths, seg_len, profile)[1]

    def _evaluate_rows(self, paths: np.ndarray, seg_len: np.ndarray, profile: Profile | None
                       ) -> tuple[dict[str, np.ndarray], np.ndarray]:
        """:meth:`_evaluate` without waits, the segments built once as contiguous coordinate
        rows (3, M) for every kernel (the usual case: cruise or a constant speed)."""
        N, P, dim = paths.shape
        arrive, _ = (self.timeline.times(seg_len) if profile is None else
                     self.timeline.times(seg_len, None, profile.speed))
        rows = paths.transpose(2, 0, 1)
        # the rows in work arrays (z stays 0 in 2D), filled without temporaries: 0.19 → 0.12 ms
        # of bench/time.py's evaluation with the times' and the sums' below
        p, v = self.work("p", (3, N, P - 1)), self.work("v", (3, N, P - 1))
        np.subtract(rows[:, :, :-1], self.origin[:dim, None, None], out=p[:dim])
        np.subtract(rows[:, :, 1:], rows[:, :, :-1], out=v[:dim])
        p[dim:], v[dim:] = 0.0, 0.0
        p, v = p.reshape(3, -1), v.reshape(3, -1)
        t0, t1 = arrive[:, :-1].ravel(), arrive[:, 1:].ravel()
        per_row: dict[str, np.ndarray] = {}
        if self.timed_polygons is not None:
            per_row["timed_zone"] = self.timed_polygons.depth_rows(p[:dim], v[:dim], t0, t1)
        if self.intents is not None:
            per_row["intent"] = self.intents.depth_rows(p[:dim], v[:dim], t0, t1)
        cost = np.zeros(N)
        for kind, movers in (("moving_threat", self.moving), ("timed_zone", self.timed_round)):
            if movers is not None:
                depth, term = movers.depth_and_cost_rows(p, v, t0, t1, seg_len.ravel(),
                                                         self.fractions, self.min_distance)
                per_row[kind] = per_row[kind] + depth if kind in per_row else depth
                cost += term.reshape(N, -1).sum(axis=1)
        zero = np.zeros(N)
        return {kind: per_row[kind].reshape(N, -1).sum(axis=1) if kind in per_row else zero
                for kind in TIME_KINDS}, cost

    def _evaluate(self, paths: np.ndarray, seg_len: np.ndarray, given: Profile | None = None
                  ) -> tuple[dict[str, np.ndarray], np.ndarray]:
        """Violations by kind and the round threats' Eq. 7 term of a batch flown by ``given``
        (default: each path's 1D schedule), computed in one pass and kept for the arrays of
        one evaluation (the cost asks for both)."""
        cached = self._evaluated
        if (cached is not None and cached[0] is paths and cached[1] is seg_len
                and cached[3] is given):
            return cached[2]
        fractions, min_distance = self.fractions, self.min_distance
        N = paths.shape[0]
        profile = given if given is not None else (
            self.profile(paths, seg_len) if self.schedules else None)
        if profile is None or profile.waits is None:
            out = self._evaluate_rows(paths, seg_len, profile)
            self._evaluated = (paths, seg_len, out, given)
            return out
        rows = self.segments(paths, seg_len, profile)  # with the waits as rows of their own
        flight = self.segments(paths, seg_len, profile, waits=False)
        per_row = {kind: np.zeros(len(rows[3])) for kind in TIME_KINDS}
        if self.timed_polygons is not None:
            per_row["timed_zone"] += self.timed_polygons.depth(*rows)
        if self.intents is not None:
            per_row["intent"] += self.intents.depth(*rows)
        cost = np.zeros(N)
        length = seg_len.ravel()
        for kind, movers in (("moving_threat", self.moving), ("timed_zone", self.timed_round)):
            if movers is None:
                continue
            depth = movers.depth(*rows)  # the waits count here, not in Eq. 7's term
            term = movers.threat_cost(*flight, length, fractions, min_distance)
            per_row[kind] += depth
            cost += term.reshape(N, -1).sum(axis=1)
        out = ({kind: d.reshape(N, -1).sum(axis=1) for kind, d in per_row.items()}, cost)
        self._evaluated = (paths, seg_len, out, given)
        return out


def _horizon(dynamic: Dynamic, departure: float) -> float | None:
    """The last finite time (s after departure) at which a window opens or closes or a track
    knot lies, or None."""
    times = [t for z in (*dynamic.zones, *dynamic.intents) for w in z.windows for t in w]
    for threat in dynamic.threats:
        times += [t for w in threat.windows for t in w] + [k[0] for k in threat.track]
    finite = [t - departure for t in times if np.isfinite(t)]
    return max(finite) if finite else None


#: Largest wait gene (s) of the searched schedule when nothing timed ends (constant velocities
#: only): the wait ladder's last step.
MAX_WAIT = float(WAIT_LADDER[-1])
#: speed_plan "search" adds this × k1 × cruise speed × (arrival − cruise arrival) (s) to the
#: objective the search minimises: a second late weighs as this fraction of the length flown
#: in a second (J weighs no time; without it the searched waits drift: map 0 of bench/time.py's
#: family arrived at 154 s against the 1D schedule's 43 s).
DELAY_WEIGHT = 0.1


@dataclass(frozen=True, eq=False)
class ScheduleGenes:
    """The time part of the decision vector where the search plans the speed (PathProblem's
    speed_plan "search", the alternative to the 1D schedule per candidate): one speed gene in
    [low, high] when the vehicle has a speed range, and where it may hover one wait gene per
    leg in [−max_wait, max_wait], the wait at the leg's first point being max(gene, 0) (half the
    box waits nothing, so that a search reaches exactly 0)."""

    points: int
    cruise: float
    low: float
    high: float
    waits: bool
    max_wait: float

    @classmethod
    def of(cls, checks: SpaceTime, points: int, cruise_duration: float) -> ScheduleGenes:
        """The genes of paths of ``points`` points under ``checks``' vehicle; waits up to the
        last change in time (or MAX_WAIT), at least the straight flight's duration."""
        speed = checks.timeline.speed
        low = min([speed, *checks.speeds])
        high = max([speed, *checks.speeds])
        horizon = MAX_WAIT if checks.horizon is None else min(checks.horizon, MAX_WAIT)
        return cls(points, speed, float(low), float(high), checks.allow_wait,
                   max(horizon, cruise_duration, 1.0))

    @property
    def dims(self) -> int:
        """How many genes."""
        return int(self.high > self.low) + (self.points - 1 if self.waits else 0)

    @property
    def lower(self) -> np.ndarray:
        """Lower bounds (dims,)."""
        return np.array([self.low] * (self.high > self.low)
                        + [-self.max_wait] * (self.points - 1) * self.waits, dtype=float)

    @property
    def upper(self) -> np.ndarray:
        """Upper bounds (dims,)."""
        return np.array([self.high] * (self.high > self.low)
                        + [self.max_wait] * (self.points - 1) * self.waits, dtype=float)

    def decode(self, G: np.ndarray) -> Profile:
        """Genes (N, dims) → each path's speed (clipped into [low, high]) and waits (N, P)
        (≥ 0, none at the goal; None without allow_wait)."""
        G = np.atleast_2d(np.asarray(G, dtype=float))
        N, ranged = G.shape[0], int(self.high > self.low)
        speed = (np.clip(G[:, 0], self.low, self.high) if ranged else
                 np.full(N, self.cruise))
        if not self.waits:
            return Profile(speed)
        waits = np.zeros((N, self.points))
        waits[:, :-1] = np.clip(G[:, ranged:], 0.0, self.max_wait)
        return Profile(speed, waits)

    def neutral(self, n: int) -> np.ndarray:
        """Genes (n, dims) of the cruise speed without waits (for warm starts)."""
        row = np.concatenate([[self.cruise] * (self.high > self.low),
                              [-self.max_wait / 2] * (self.points - 1) * self.waits])
        return np.tile(row, (n, 1))


def is_timed(scenario: Scenario) -> bool:
    """Whether the scenario has a clock worth reporting: a departure given or anything that
    depends on time."""
    return scenario.departure is not None or bool(scenario.dynamic)


def clock_text(scenario: Scenario, seconds: np.ndarray) -> list[str] | None:
    """Times after departure as RFC 3339 UTC text (a wgs84 scenario with a departure), else
    None."""
    if scenario.coordinates != "wgs84" or scenario.departure is None:
        return None
    from datetime import UTC, datetime

    return [datetime.fromtimestamp(scenario.departure_s + float(s), UTC)
            .isoformat(timespec="milliseconds").replace("+00:00", "Z") for s in seconds]
