"""The fleet file: one airspace, many missions, the separation between them.

    scenario = "jacksboro-airspace"        # a built-in name or a scenario file (relative to here)
    separation = [30, 15]                  # metres horizontal and vertical (the default)
    [[flight]]
    name = "survey-1"
    start = [36.5535, -84.1788, 520]       # in the scenario's coordinates
    goal = [36.6707, -84.2794, 560]
    departure = "2026-12-24T09:00:00Z"     # or a window ["…", "…"]; seconds in local scenarios
    priority = 2                           # higher plans first; ties: the earlier departure
    speed = 15                             # vehicle keys: speed, max_climb_deg, min_turn_radius

Read into a frozen Fleet; every problem is a ScenarioError naming the file and the key.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

from ..errors import ScenarioError
from ..files import read_text_file
from ..model.scenario_file import builtin_names

#: The largest fleet file (bytes) and number of flights read.
MAX_FLEET_BYTES = 4 << 20
MAX_FLIGHTS = 1000
#: The default separation (metres horizontal, vertical).
DEFAULT_SEPARATION = (30.0, 15.0)
TOP_KEYS = ("scenario", "separation", "flight")
FLIGHT_KEYS = ("name", "start", "goal", "departure", "priority", "speed", "max_climb_deg",
               "min_turn_radius")


@dataclass(frozen=True)
class FleetFlight:
    """One mission: its endpoints (as the scenario file gives positions), its departure window
    (earliest = latest for a fixed departure; RFC 3339 text or seconds, as the scenario's
    clock), its priority and its vehicle keys."""

    name: str
    start: tuple[float, ...]
    goal: tuple[float, ...]
    earliest: str | float | None
    latest: str | float | None
    priority: int
    vehicle: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class Fleet:
    """A fleet file, validated: the airspace scenario (a path or a built-in name), the
    separation minima and the flights in the file's order."""

    scenario: str
    separation: tuple[float, float]
    flights: tuple[FleetFlight, ...]
    source: str


def read_fleet(path: str | Path) -> Fleet:
    """The fleet file at ``path``, validated (ScenarioError naming file and key)."""
    file = str(path)
    text = read_text_file(path, "fleet file", MAX_FLEET_BYTES)
    try:
        data = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, ValueError, RecursionError) as exc:
        raise ScenarioError(file, "", f"malformed TOML: {exc}") from None
    return _parse(data, file)


def _parse(data: dict[str, Any], file: str) -> Fleet:
    """Validate a fleet mapping."""
    def fail(key: str, reason: str) -> ScenarioError:
        return ScenarioError(file, key, reason)

    for key in data:
        if key not in TOP_KEYS:
            raise fail(key, "unknown key (expected one of " + ", ".join(TOP_KEYS) + ")")
    scenario = data.get("scenario")
    if not isinstance(scenario, str) or not scenario:
        raise fail("scenario", "missing: a built-in scenario name or a scenario file")
    if scenario not in builtin_names() or scenario.endswith(".toml"):
        candidate = Path(scenario)
        if not candidate.is_absolute():
            candidate = Path(file).parent / candidate
        if not candidate.is_file():
            raise fail("scenario", f"{scenario}: no such scenario file or built-in name")
        scenario = str(candidate)
    separation = data.get("separation", list(DEFAULT_SEPARATION))
    if not (isinstance(separation, list) and len(separation) == 2 and all(
            _is_number(v) and 0 <= v <= 1e5 for v in separation)):
        raise fail("separation", "must be [horizontal, vertical] metres in [0, 100000]")
    flights = data.get("flight")
    if not isinstance(flights, list) or not flights:
        raise fail("flight", "missing: at least one [[flight]] table")
    if len(flights) > MAX_FLIGHTS:
        raise fail("flight", f"more than {MAX_FLIGHTS} flights")
    parsed, names = [], set()
    for i, item in enumerate(flights):
        where = f"flight[{i}]"
        if not isinstance(item, dict):
            raise fail(where, "must be a table")
        for key in item:
            if key not in FLIGHT_KEYS:
                raise fail(f"{where}.{key}", "unknown key (expected one of "
                           + ", ".join(FLIGHT_KEYS) + ")")
        name = item.get("name", f"flight-{i + 1}")
        if not isinstance(name, str) or not name or not all(
                c.isalnum() or c in "-_." for c in name) or name.startswith("."):
            raise fail(f"{where}.name", "must be a non-empty name of letters, digits, '-', '_'"
                       " and '.' (it names the flight's folder)")
        if name in names:
            raise fail(f"{where}.name", f"{name!r} is used twice")
        names.add(name)
        ends = []
        for key in ("start", "goal"):
            value = item.get(key)
            if not (isinstance(value, list) and len(value) in (2, 3) and all(
                    _is_number(v) for v in value)):
                raise fail(f"{where}.{key}", "must be 2 or 3 finite numbers")
            ends.append(tuple(float(v) for v in value))
        earliest, latest = _departure(item.get("departure"), f"{where}.departure", fail)
        priority = item.get("priority", 0)
        if isinstance(priority, bool) or not isinstance(priority, int) or abs(priority) > 10**6:
            raise fail(f"{where}.priority", "must be an integer in [-1000000, 1000000]")
        vehicle = []
        for key in ("speed", "max_climb_deg", "min_turn_radius"):
            if key in item:
                if not _is_number(item[key]) or item[key] < 0:
                    raise fail(f"{where}.{key}", "must be a finite number ≥ 0")
                vehicle.append((key, float(item[key])))
        parsed.append(FleetFlight(name, ends[0], ends[1], earliest, latest, priority,
                                  tuple(vehicle)))
    return Fleet(scenario, (float(separation[0]), float(separation[1])), tuple(parsed), file)


def _departure(value: Any, key: str, fail: Any) -> tuple[Any, Any]:
    """(earliest, latest) of a departure or a window (checked on the scenario's clock later)."""
    if value is None:
        return None, None
    if isinstance(value, list):
        if len(value) != 2 or not (all(isinstance(v, str) for v in value) or
                                   all(_is_number(v) for v in value)):
            raise fail(key, "a window must be [earliest, latest], both texts or both numbers")
        if _instant(value[1], key, fail) < _instant(value[0], key, fail):
            raise fail(key, "the window ends before it begins")
        return value[0], value[1]
    if isinstance(value, str) or _is_number(value):
        _instant(value, key, fail)
        return value, value
    raise fail(key, "must be a time (RFC 3339 text, or seconds in local scenarios) or a window")


def _instant(value: str | float, key: str, fail: Any) -> float:
    """A departure as seconds (RFC 3339 text with its time zone, or a number of seconds)."""
    if not isinstance(value, str):
        return float(value)
    try:
        stamp = datetime.fromisoformat(value.strip().replace("z", "Z"))
    except ValueError:
        raise fail(key, f"{value!r} is not an RFC 3339 date-time") from None
    if stamp.tzinfo is None:
        raise fail(key, f"{value!r} has no time zone (add Z for UTC)")
    return stamp.timestamp()


def _is_number(value: Any) -> bool:
    """A finite int or float, not a bool."""
    return (not isinstance(value, bool) and isinstance(value, int | float)
            and math.isfinite(value))
