"""The timeline of a path and its space-time checks: when each point is flown (constant
speed along the path, optional waits at the waypoints), and the violations and threat cost of
the scenario's time-dependent airspace (timed zones, moving threats, other flights' intents)
for a batch of paths. Pieces a fleet planner and a replanner call as they are."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..airspace.timed import Dynamic, RoundMovers, TimedPolygons
from .scenario import Scenario

#: The violation kinds of the time-dependent airspace.
TIME_KINDS = ("timed_zone", "moving_threat", "intent")


@dataclass(frozen=True)
class Timeline:
    """Flight times of paths flown at ``speed`` (m/s), start at time 0 (departure)."""

    speed: float

    def times(self, seg_len: np.ndarray, waits: np.ndarray | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
        """Arrival and leaving times (N, P) of every point, seconds after departure, from the
        segment lengths (N, S) and the waits (N, P) at the points (hover, ≥ 0)."""
        N, S = seg_len.shape
        flight = np.concatenate([np.zeros((N, 1)), np.cumsum(seg_len / self.speed, axis=1)],
                                axis=1)
        if waits is None:
            return flight, flight
        waited = np.cumsum(waits, axis=1)
        arrive = flight + np.concatenate([np.zeros((N, 1)), waited[:, :-1]], axis=1)
        return arrive, flight + waited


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
    """The scenario's time-dependent airspace compiled for batch checks (None parts absent)."""

    def __init__(self, dynamic: Dynamic, departure: float, origin: np.ndarray, dim: int,
                 speed: float) -> None:
        """Compile ``dynamic`` for paths of ``dim`` coordinates in the frame on ``origin``;
        ``departure``: the clock seconds of time 0."""
        self.origin = np.asarray(origin, dtype=float)
        self.dim = dim
        self.timeline = Timeline(speed)
        movers = [t for t in dynamic.threats if t.moves]
        fixed = [t for t in dynamic.threats if not t.moves]
        self.moving = RoundMovers.of(movers, departure, origin) if movers else None
        self.timed_round = RoundMovers.of(fixed, departure, origin) if fixed else None
        self.timed_polygons = (TimedPolygons.of(dynamic.zones, departure, origin)
                               if dynamic.zones else None)
        self.intents = (TimedPolygons.of(dynamic.intents, departure, origin)
                        if dynamic.intents else None)

    @classmethod
    def of(cls, scenario: Scenario, origin: np.ndarray) -> SpaceTime | None:
        """The scenario's checks, or None for a static scenario."""
        if not scenario.dynamic:
            return None
        return cls(scenario.dynamic, scenario.departure_s, origin, scenario.dim, scenario.speed)

    def segments(self, paths: np.ndarray, seg_len: np.ndarray,
                 waits: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
        """Space-time segments (p, v, t0, t1) of paths (N, P, dim) at the timeline's speed."""
        arrive, leave = self.timeline.times(seg_len, waits)
        return space_time_segments(paths, arrive, leave, self.origin, waits is not None)

    def violations(self, paths: np.ndarray, seg_len: np.ndarray,
                   waits: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Per kind of TIME_KINDS the summed depth (N,) of the paths' pieces into what is
        active when they are flown."""
        N = paths.shape[0]
        p, v, t0, t1 = self.segments(paths, seg_len, waits)
        out = {}
        for kind, parts in (("timed_zone", (self.timed_polygons, self.timed_round)),
                            ("moving_threat", (self.moving,)), ("intent", (self.intents,))):
            total = np.zeros(len(t0))
            for part in parts:
                if part is not None:
                    total += part.depth(p, v, t0, t1)
            out[kind] = total.reshape(N, -1).sum(axis=1)
        return out

    def threat_cost(self, paths: np.ndarray, seg_len: np.ndarray, fractions: np.ndarray,
                    min_distance: float, waits: np.ndarray | None = None) -> np.ndarray:
        """Eq. 7's term (N,) of the moving and timed round threats, each sample at its time
        (a wait adds none: Eq. 7 weighs by length)."""
        N = paths.shape[0]
        out = np.zeros(N)
        parts = [m for m in (self.moving, self.timed_round) if m is not None]
        if not parts:
            return out
        arrive, leave = self.timeline.times(seg_len, waits)
        rows = space_time_segments(paths, arrive, leave, self.origin)
        for part in parts:
            out += part.threat_cost(*rows, seg_len.ravel(), fractions,
                                    min_distance).reshape(N, -1).sum(axis=1)
        return out


def point_times(scenario: Scenario, points: np.ndarray) -> np.ndarray:
    """Seconds after departure at which a path's points (M, dim) are flown (cruise speed)."""
    points = np.asarray(points, dtype=float)
    seg_len = np.linalg.norm(np.diff(points, axis=0), axis=1)[None]
    return Timeline(scenario.speed).times(seg_len)[0][0]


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
