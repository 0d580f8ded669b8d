"""Time-dependent airspace: zones active over time windows, round threats that move (or are
active over windows), other flights' 4D volumes; and their exact space-time checks of
segments flown at constant speed.

A space-time segment is p + u·v, u ∈ [0, 1], flown from time t0 to t1 (seconds after
departure; a wait is v = 0 with t1 > t0). Times are linear in u, so a window [a, b] of a zone
is the sub-segment u ∈ [(a − t0)/(t1 − t0), (b − t0)/(t1 − t0)] ∩ [0, 1], whose depth into
the zone the exact static kernel measures; a moving disk's relative motion is linear between
its track's knots, so the closest approach is the minimum of a quadratic per piece
(:mod:`.timed_kernel`). Nothing here samples."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .types import Zone
from .zones import PolygonZones

Window = tuple[float, float]
#: A threat given by a velocity moves for this long after departure (seconds, ~116 days),
#: then holds its position.
VELOCITY_HORIZON = 1e7
#: Always active: the one window of a zone without a schedule.
ALWAYS: tuple[Window, ...] = ((-np.inf, np.inf),)


@dataclass(frozen=True)
class TimedZone:
    """A polygonal zone (prism) that is an obstacle only over its windows (seconds on the
    scenario's clock); ``kind`` is the violation it counts as: "timed_zone" or "intent"."""

    zone: Zone
    windows: tuple[Window, ...]
    kind: str = "timed_zone"


@dataclass(frozen=True)
class MovingThreat:
    """A round threat (disk; in 3D a cylinder, or a sphere with a z) that moves along a
    piecewise-linear ``track`` of (t, x, y[, z]) knots (clock seconds; it holds its first and
    last positions before and after), or from ``center`` at departure with ``velocity``, and is
    active over ``windows`` (ALWAYS unless scheduled). A stationary one with windows is a
    timed threat."""

    radius: float
    factor: float
    track: tuple[tuple[float, ...], ...] = ()
    center: tuple[float, ...] = ()
    velocity: tuple[float, ...] = ()
    windows: tuple[Window, ...] = ALWAYS
    name: str = ""

    @property
    def is_sphere(self) -> bool:
        """True when the threat has an altitude (a sphere); otherwise a disk or cylinder."""
        return len(self.track[0]) == 4 if self.track else len(self.center) == 3

    @property
    def moves(self) -> bool:
        """True for a track of more than one knot or a non-zero velocity."""
        if self.track:
            return len({k[1:] for k in self.track}) > 1
        return any(v != 0.0 for v in self.velocity)

    def knots(self, departure: float) -> tuple[np.ndarray, np.ndarray]:
        """Knot times (seconds after departure) (J,) and positions (J, 3) (z 0 without one)."""
        if self.track:
            rows = np.array(self.track, dtype=float)
            times, pos = rows[:, 0] - departure, rows[:, 1:]
        else:
            c = np.array(self.center, dtype=float)
            v = np.zeros_like(c) if not self.velocity else np.array(self.velocity, dtype=float)
            times, pos = np.array([0.0, VELOCITY_HORIZON]), np.stack([c, c + VELOCITY_HORIZON * v])
        out = np.zeros((len(times), 3))
        out[:, :pos.shape[1]] = pos
        return times, out


@dataclass(frozen=True)
class Dynamic:
    """The time-dependent part of a scenario (local metres, clock seconds); empty for a static
    one."""

    zones: tuple[TimedZone, ...] = ()
    threats: tuple[MovingThreat, ...] = ()
    #: Other flights' volumes (kind "intent"), already widened by the intent margin.
    intents: tuple[TimedZone, ...] = ()

    def __bool__(self) -> bool:
        """True when anything depends on time."""
        return bool(self.zones or self.threats or self.intents)


def relative_windows(windows: Sequence[Sequence[Window]], departure: float) -> np.ndarray:
    """Windows of Z zones as (Z, W, 2) seconds after departure, padded with empty windows."""
    W = max([len(w) for w in windows] + [1])
    out = np.empty((len(windows), W, 2))
    out[..., 0], out[..., 1] = np.inf, -np.inf
    for k, ws in enumerate(windows):
        if len(ws):
            out[k, :len(ws)] = np.asarray(ws, dtype=float) - departure
    return out


def active_parts(t0: np.ndarray, t1: np.ndarray, windows: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The sub-segments flown while windows are active: segment times t0, t1 (n,) against
    windows (n, W, 2) → (i, u0, u1): pair index and segment parameters of each non-empty
    overlap (closed intervals; a segment flown in no time is active where its instant is)."""
    a = np.maximum(t0[:, None], windows[..., 0])
    b = np.minimum(t1[:, None], windows[..., 1])
    i, w = np.nonzero(a <= b)
    dt = (t1 - t0)[i]
    moving = dt > 0
    safe = np.where(moving, dt, 1.0)
    u0 = np.where(moving, (a[i, w] - t0[i]) / safe, 0.0)
    u1 = np.where(moving, (b[i, w] - t0[i]) / safe, 0.0)
    return i, np.clip(u0, 0.0, 1.0), np.clip(u1, 0.0, 1.0)


@dataclass(frozen=True, eq=False)
class TimedPolygons:
    """Timed polygonal zones compiled for the checks: the prisms and their windows (Z, W, 2)
    in seconds after departure."""

    zones: PolygonZones
    windows: np.ndarray

    @classmethod
    def of(cls, timed: Sequence[TimedZone], departure: float, origin: Sequence[float]
           ) -> TimedPolygons:
        """Compile timed zones in the frame centred on ``origin``."""
        return cls(PolygonZones.of([t.zone for t in timed], origin),
                   relative_windows([t.windows for t in timed], departure))

    def pair_depths(self, p: np.ndarray, v: np.ndarray, t0: np.ndarray, t1: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(segment, zone, depth) of every pair that meets an active zone: the largest depth of
        the segment's active parts (segments p (M, dim), v (M, dim), times t0, t1 (M,))."""
        seg, zone = self.zones.pairs(p.T, v.T)
        empty = np.zeros(0, dtype=np.intp)
        if not len(seg):
            return empty, empty, np.zeros(0)
        i, u0, u1 = active_parts(t0[seg], t1[seg], self.windows[zone])
        if not len(i):
            return empty, empty, np.zeros(0)
        step = v[seg[i]]
        depth = self.zones.pair_depth(p[seg[i]] + u0[:, None] * step,
                                      (u1 - u0)[:, None] * step, zone[i])[0]
        pair_depth = np.zeros(len(seg))
        np.maximum.at(pair_depth, i, depth)
        hit = np.flatnonzero(pair_depth > 0.0)
        return seg[hit], zone[hit], pair_depth[hit]

    def depth(self, p: np.ndarray, v: np.ndarray, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
        """Σ over zones of each segment's depth into the zones while they are active (M,):
        pair_depths' figures, summed by one compiled pass."""
        return self.depth_rows(np.ascontiguousarray(p.T, dtype=float),
                               np.ascontiguousarray(v.T, dtype=float), t0, t1)

    def depth_rows(self, p: np.ndarray, v: np.ndarray, t0: np.ndarray, t1: np.ndarray
                   ) -> np.ndarray:
        """:meth:`depth` of segments given as contiguous rows p, v (dim, M)."""
        from . import timed_kernel

        z = self.zones
        return timed_kernel.polygon_depth(
            p, v, np.ascontiguousarray(t0, dtype=float), np.ascontiguousarray(t1, dtype=float),
            self.windows, z.convex, z.first, z.lines, z.edges, z.frames, z.circles.centers,
            z.circles.radii, z.box, z.floor, z.top)


@dataclass(frozen=True, eq=False)
class RoundMovers:
    """Moving (or timed) round threats compiled for the kernels: knots of threat k are
    first[k]:first[k + 1] of times (J,) and positions (J, 3), seconds after departure;
    windows (K, W, 2); sphere (K,) whether z counts."""

    times: np.ndarray
    positions: np.ndarray
    first: np.ndarray
    radius: np.ndarray
    factor: np.ndarray
    sphere: np.ndarray
    windows: np.ndarray
    #: (K,) always active and of one constant velocity (two knots): the closed-form kernels
    linear: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    names: tuple[str, ...] = field(default=())
    #: The kernels' tables by the split of the threats between them (see _split).
    _splits: dict = field(default_factory=dict, init=False, repr=False)

    @classmethod
    def of(cls, threats: Sequence[MovingThreat], departure: float, origin: Sequence[float]
           ) -> RoundMovers:
        """Compile threats in the frame centred on ``origin`` (x, y[, z])."""
        shift = np.zeros(3)
        shift[:len(origin)] = np.asarray(origin, dtype=float)
        times, positions, counts = [], [], [0]
        for t in threats:
            tt, pos = t.knots(departure)
            pos = pos - shift
            if not t.is_sphere:
                pos[:, 2] = 0.0
            times.append(tt)
            positions.append(pos)
            counts.append(len(tt))
        return cls(np.concatenate(times) if times else np.zeros(0),
                   np.concatenate(positions) if positions else np.zeros((0, 3)),
                   np.cumsum(counts).astype(np.int64),
                   np.array([t.radius for t in threats], dtype=float),
                   np.array([t.factor for t in threats], dtype=float),
                   np.array([t.is_sphere for t in threats], dtype=bool),
                   relative_windows([t.windows for t in threats], departure),
                   np.array([not t.track and t.windows == ALWAYS for t in threats], dtype=bool),
                   tuple(t.name for t in threats))

    def __len__(self) -> int:
        """The number of threats."""
        return len(self.radius)

    def depth(self, p: np.ndarray, v: np.ndarray, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
        """Σ over threats of radius − closest approach while active, where positive (M,):
        always-active threats of constant velocity by a closed form, the others piece by
        piece."""
        from . import timed_kernel  # numba is imported lazily

        p, v = _rows(p, v)
        linear, other = self._split(t1)
        out = np.zeros(len(t0))
        if linear is not None:
            start, velocity, radius, _, sphere = linear
            out += timed_kernel.linear_depth(np.ascontiguousarray(p.T), np.ascontiguousarray(v.T),
                                             t0, t1, start, velocity, radius, sphere)
        if other is not None:
            out += timed_kernel.round_depth(p, v, t0, t1, *other[0], False)[0]
        return out

    def depth_and_cost(self, p: np.ndarray, v: np.ndarray, t0: np.ndarray, t1: np.ndarray,
                       length: np.ndarray, fractions: np.ndarray, min_distance: float
                       ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`depth` and :meth:`threat_cost` of flight segments (no waits) in one pass
        over the pairs."""
        p3, v3 = _rows(p, v)
        return self.depth_and_cost_rows(np.ascontiguousarray(p3.T), np.ascontiguousarray(v3.T),
                                        t0, t1, length, fractions, min_distance)

    def depth_and_cost_rows(self, p: np.ndarray, v: np.ndarray, t0: np.ndarray,
                            t1: np.ndarray, length: np.ndarray, fractions: np.ndarray,
                            min_distance: float) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`depth_and_cost` of segments given as contiguous rows p, v (3, M)."""
        from . import timed_kernel

        linear, other = self._split(t1)
        if linear is not None:  # the closed forms' sums as they are (0 + x: the same bits)
            depth, cost = timed_kernel.linear_fused(p, v, t0, t1, *linear, fractions,
                                                    min_distance)
            cost = cost * length / len(fractions)
        else:
            depth, cost = np.zeros(len(t0)), np.zeros(len(t0))
        if other is not None:
            tables, factor = other
            p3, v3 = np.ascontiguousarray(p.T), np.ascontiguousarray(v.T)
            depth += timed_kernel.round_depth(p3, v3, t0, t1, *tables, False)[0]
            cost += timed_kernel.round_cost(p3, v3, t0, t1, length, fractions, min_distance,
                                            *tables, factor)
        return depth, cost

    @cached_property
    def _linear_until(self) -> np.ndarray:
        """(K,) until when each threat is one constant velocity from time 0 on, always active
        (what the closed forms handle); −inf for the others."""
        handled = self.linear & (self.times[self.first[:-1]] <= 0.0)
        return np.where(handled, self.times[self.first[1:] - 1], -np.inf)

    def _split(self, t1: np.ndarray) -> tuple[tuple | None, tuple | None]:
        """The closed forms' tables (start, velocity, radius, factor, sphere) of the threats
        they handle for flights ending by max(t1), and the piecewise kernels' tables and the
        factors of the others (None where there are none); built once per split and kept
        (gathering them on every call cost 0.2 ms of a 2.3 ms evaluation, bench/time.py)."""
        fits = self._linear_until >= (float(t1.max()) if len(t1) else 0.0)
        key = fits.tobytes()
        found = self._splits.get(key)
        if found is None:
            linear, other = np.flatnonzero(fits), np.flatnonzero(~fits)
            found = ((*self._linear(linear), self.radius[linear], self.factor[linear],
                      self.sphere[linear]) if len(linear) else None,
                     (self._tables(other), self.factor[other]) if len(other) else None)
            self._splits[key] = found
        return found

    def _linear(self, which: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Position at time 0 and velocity (K, 3) of two-knot threats."""
        a, b = self.first[which], self.first[which] + 1
        span = (self.times[b] - self.times[a])[:, None]
        velocity = (self.positions[b] - self.positions[a]) / span
        return self.positions[a] - self.times[a][:, None] * velocity, velocity

    def closest(self, p: np.ndarray, v: np.ndarray, t0: np.ndarray, t1: np.ndarray
                ) -> np.ndarray:
        """Per segment and threat, radius − closest approach while active (M, K) (−inf where
        never active)."""
        from . import timed_kernel

        return timed_kernel.round_depth(*_rows(p, v), t0, t1, *self._tables())[1]

    def threat_cost(self, p: np.ndarray, v: np.ndarray, t0: np.ndarray, t1: np.ndarray,
                    length: np.ndarray, fractions: np.ndarray, min_distance: float
                    ) -> np.ndarray:
        """Eq. 7's term per segment (M,): length/S · Σ_s Σ_k t_k / d_k⁴ at the midpoint samples
        of the segment, each at its own time, the threat where it is then (active ones)."""
        from . import timed_kernel

        p, v = _rows(p, v)
        linear, other = self._split(t1)
        out = np.zeros(len(t0))
        if linear is not None:
            start, velocity, _, factor, sphere = linear
            S = len(fractions)
            q = (p[:, None, :] + fractions[None, :, None] * v[:, None, :]).reshape(-1, 3)
            t = (t0[:, None] + fractions[None] * (t1 - t0)[:, None]).ravel()
            inv4 = timed_kernel.linear_cost(np.ascontiguousarray(q.T), t, start, velocity,
                                            factor, sphere, min_distance)
            out += inv4.reshape(-1, S).sum(axis=1) * length / S
        if other is not None:
            out += timed_kernel.round_cost(p, v, t0, t1, length, fractions, min_distance,
                                           *other[0], other[1])
        return out

    def _tables(self, which: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
        """The kernels' tables of all threats, or of the threats ``which``."""
        if which is None:
            return (self.times, self.positions, self.first, self.radius, self.sphere,
                    self.windows)
        knots = [np.arange(self.first[k], self.first[k + 1]) for k in which]
        index = np.concatenate(knots)
        first = np.concatenate([[0], np.cumsum([len(k) for k in knots])]).astype(np.int64)
        return (self.times[index], self.positions[index], first, self.radius[which],
                self.sphere[which], self.windows[which])


def _rows(p: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Segments as contiguous (M, 3) arrays (z 0 in 2D)."""
    out = []
    for a in (p, v):
        full = np.zeros((len(a), 3))
        full[:, :a.shape[1]] = a
        out.append(full)
    return out[0], out[1]


#: ED-269 day codes, Monday first (datetime.weekday()).
ED269_DAYS = ("MON", "TUE", "WED", "THU", "FRI", "SAT", "SUN")


def applicability_windows(applicability: Sequence[dict], start: float, end: float
                          ) -> tuple[Window, ...]:
    """The windows (POSIX seconds, merged, within the horizon [start, end]) of an ED-269
    zone's ``applicability``: each item's period startDateTime–endDateTime (open where absent),
    all of it when ``permanent`` is "YES" or it has no ``schedule``, else the schedule's daily
    periods ({day: [MON…SUN | ANY], startTime, endTime}, UTC; an end before the start runs past
    midnight). ValueError naming the field when one does not read."""
    from datetime import UTC, datetime, timedelta

    from .intents import rfc3339_seconds

    def moment(text: object, what: str) -> float:
        try:
            return rfc3339_seconds(text, what)
        except Exception as exc:  # UserError: reported by the caller with the zone's name
            raise ValueError(str(exc)) from None

    def clock(text: object, what: str) -> timedelta:
        if not isinstance(text, str):
            raise ValueError(f"{what} must be a time of day 'HH:MM:SS[.ss]Z'")
        try:
            t = datetime.strptime(text.rstrip("Zz").split(".")[0], "%H:%M:%S")
        except ValueError:
            raise ValueError(f"{what}: {text!r} is not a time of day HH:MM:SS") from None
        return timedelta(hours=t.hour, minutes=t.minute, seconds=t.second)

    out: list[Window] = []
    for i, item in enumerate(applicability):
        where = f"applicability[{i}]"
        if not isinstance(item, dict):
            raise ValueError(f"{where} must be an object")
        lo = moment(item["startDateTime"], f"{where}.startDateTime") \
            if "startDateTime" in item else -np.inf
        hi = moment(item["endDateTime"], f"{where}.endDateTime") \
            if "endDateTime" in item else np.inf
        lo, hi = max(lo, start), min(hi, end)
        if lo > hi:
            continue
        schedule = item.get("schedule") or []
        if item.get("permanent") == "YES" or not schedule:
            out.append((lo, hi))
            continue
        first = datetime.fromtimestamp(lo, UTC).replace(hour=0, minute=0, second=0,
                                                        microsecond=0) - timedelta(days=1)
        days = int((hi - first.timestamp()) // 86400) + 1
        for j, period in enumerate(schedule):
            names = period.get("day", ["ANY"])
            if not isinstance(names, list) or not all(d in (*ED269_DAYS, "ANY") for d in names):
                raise ValueError(f"{where}.schedule[{j}].day must list days of {ED269_DAYS}"
                                 f" or ANY")
            a = clock(period.get("startTime", "00:00:00"), f"{where}.schedule[{j}].startTime")
            b = clock(period.get("endTime", "23:59:59"), f"{where}.schedule[{j}].endTime")
            span = b - a if b > a else b - a + timedelta(days=1)
            for k in range(days + 1):
                day = first + timedelta(days=k)
                if "ANY" in names or ED269_DAYS[day.weekday()] in names:
                    w0 = (day + a).timestamp()
                    w1 = (day + a + span).timestamp()
                    if w1 >= lo and w0 <= hi:
                        out.append((max(w0, lo), min(w1, hi)))
    out.sort()
    merged: list[Window] = []
    for a, b in out:
        if merged and a <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(merged[-1][1], b))
        else:
            merged.append((a, b))
    return tuple(merged)
