"""How a given path is flown in time, as the cost model schedules it: its arrival times,
waits and speed, and whether a route is clear in time by waiting or another speed (what
`info` reports). Above :mod:`.cost` and :mod:`.timeline`, which it joins."""

from __future__ import annotations

import numpy as np

from .cost import CostModel
from .scenario import Scenario
from .timeline import TIME_TOL, Profile, Timeline


def path_profile(scenario: Scenario, points: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                  float]:
    """How a path (M, dim) is flown: the arrival times at its points (seconds after
    departure), the waits there (seconds) and its speed (m/s), as the cost model chooses."""
    points = np.asarray(points, dtype=float)
    seg_len = np.linalg.norm(np.diff(points, axis=0), axis=1)[None]
    timeline = Timeline(scenario.speed)
    if not (scenario.dynamic and (scenario.allow_wait or scenario.min_speed or
                                  scenario.max_speed)):
        return timeline.times(seg_len)[0][0], np.zeros(len(points)), scenario.speed
    checks = CostModel(scenario).space_time
    assert checks is not None
    profile = checks.profile(points[None], seg_len)
    arrive = timeline.times(seg_len, profile.waits, profile.speed)[0][0]
    waits = np.zeros(len(points)) if profile.waits is None else profile.waits[0]
    return arrive, waits, float(profile.speed[0])


def point_times(scenario: Scenario, points: np.ndarray) -> np.ndarray:
    """Seconds after departure at which a path's points (M, dim) are reached."""
    return path_profile(scenario, points)[0]


#: The speed range `info` tries when the scenario gives none (fractions of the cruise speed).
TRY_SPEEDS = (0.5, 1.5)


def time_feasibility(scenario: Scenario, points: np.ndarray) -> dict[str, object]:
    """Whether a route (M, dim) meets the time constraints at cruise speed, by waiting at its
    points, or at another constant speed (within [min_speed, max_speed], or TRY_SPEEDS × the
    cruise speed when the scenario gives no range)."""
    from dataclasses import replace

    points = np.asarray(points, dtype=float)[None]
    seg_len = np.linalg.norm(np.diff(points, axis=1), axis=2)
    speed = scenario.speed
    low = scenario.min_speed or TRY_SPEEDS[0] * speed
    high = scenario.max_speed or TRY_SPEEDS[1] * speed
    checks = CostModel(replace(scenario, allow_wait=True, min_speed=low,
                               max_speed=high)).space_time
    assert checks is not None
    cruise = checks.depth(points, seg_len, Profile(np.array([speed]))) <= TIME_TOL
    waited = checks.wait_schedule(points, seg_len)
    by_wait = bool(checks.depth(points, seg_len, waited)[0] <= TIME_TOL)
    found = next((float(s) for s in checks.speeds
                  if checks.depth(points, seg_len, Profile(np.array([s])))[0] <= TIME_TOL), None)
    return {"at_cruise_speed": bool(cruise[0]),
            "by_waiting": {"feasible": by_wait, "wait_s": float(waited.waits.sum()) if by_wait
                           else None, "allowed": scenario.allow_wait},
            "by_speed": {"feasible": found is not None, "speed": found, "range": [low, high],
                         "allowed": bool(scenario.min_speed or scenario.max_speed)}}
