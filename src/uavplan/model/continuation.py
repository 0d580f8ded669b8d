"""The scenario of a flight's continuation: the same scenario file read again from another start
(a state in flight), with airspace files added, so that every later command (export, report,
a second replan) can rebuild it from what plan.json records."""

from __future__ import annotations

import tomllib
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from ..errors import ScenarioError, UserError
from ..terrain.wgs84 import local_to_geodetic
from .scenario import Scenario
from .scenario_file import parse_scenario, scenario_text


def continuation_scenario(scenario: Scenario, start: Sequence[float],
                          added: Sequence[str | Path] = (), elapsed: float = 0.0) -> Scenario:
    """``scenario`` re-read from its file with ``start`` (local metres, the scenario's dim),
    departing ``elapsed`` seconds after the scenario's departure, and the airspace files
    ``added`` appended to its ``zones`` (each checked and converted like the file's own; relative
    names against the current directory). The WGS84 origin is kept, so the local frame does not
    move with the start; the default flight area counts the added zones."""
    if not scenario.source:
        raise UserError(f"{scenario.name}: a continuation needs the scenario's file (this"
                        " scenario was not read from one)")
    text, path = scenario_text(scenario.source)
    try:
        data = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, ValueError, RecursionError) as exc:
        raise ScenarioError(str(path), "", f"malformed TOML: {exc}") from None
    position = [float(v) for v in start]
    if len(position) != scenario.dim or not np.all(np.isfinite(position)):
        raise UserError(f"the continuation's start must be {scenario.dim} finite coordinates,"
                        f" got {start!r}")
    if scenario.coordinates == "wgs84":
        assert scenario.origin is not None  # a wgs84 scenario always has one
        lat, lon, _ = local_to_geodetic(np.array(position[:1]), np.array(position[1:2]),
                                        np.zeros(1), scenario.origin)
        data["origin"] = [float(scenario.origin[0]), float(scenario.origin[1])]
        data["start"] = [float(lat[0]), float(lon[0]), *position[2:]]
    else:
        data["start"] = position
    if scenario.departure is not None or elapsed:
        when = scenario.departure_s + float(elapsed)
        data["departure"] = (datetime.fromtimestamp(when, UTC).isoformat().replace("+00:00", "Z")
                             if scenario.coordinates == "wgs84" else when)
    files = [str(Path(f).resolve()) for f in added]
    if files:  # the file was valid, so its zones are a list of names
        data["zones"] = [*data.get("zones", []), *files]
    return parse_scenario(data, source=path)
