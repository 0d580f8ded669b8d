"""plan.json back into a Plan: the scenario it names, and its paths re-checked against it.

Nothing recorded about feasibility is trusted: the polyline and the smoothed path are evaluated
again with the scenario's own cost model, so an edited or stale file cannot pass a violation on.
The file's flight metrics are not read either: Plan.metrics computes them from the flown path.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np

from ..airspace.buffer import MAX_ZONE_MARGIN
from ..errors import UserError
from ..files import read_text_file
from ..limits import MAX_COORDINATE, MAX_PATH_POINTS, MAX_PLAN_BYTES, MAX_SEED, MAX_WAYPOINTS
from ..model.continuation import continuation_scenario
from ..model.cost import CostModel
from ..model.scenario import Scenario
from ..model.scenario_file import load_scenario, with_zone_margin
from .flown import Flown
from .planner import Plan, Trace
from .smoothing import Smoothed
from .stages import StageReport


def read_plan_json(path: str | Path) -> dict[str, Any]:
    """A plan.json (the layout of `uavplan plan --json`) as a dict; UserError if unreadable."""
    path = Path(path)
    text = read_text_file(path, "plan", MAX_PLAN_BYTES)
    try:
        data = json.loads(text, parse_int=lambda d: int(d) if len(d) <= 4000 else float(d))
    except (json.JSONDecodeError, RecursionError, ValueError) as exc:
        raise UserError(f"{path}: malformed JSON: {exc}") from None
    if not isinstance(data, dict):
        raise UserError(f"{path}: expected a JSON object (the layout of `uavplan plan --json`)")
    return data


def plan_hash(data: dict[str, Any]) -> str:
    """sha256 of a plan.json's canonical content (sorted keys, no spaces), so that the hash does
    not depend on the file's layout; its mission and report files record it."""
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def plan_file_hash(path: str | Path) -> str:
    """The plan_hash of a plan.json file."""
    return plan_hash(read_plan_json(path))


def scenario_of_plan(data: dict[str, Any], plan_file: str | Path) -> Scenario:
    """The scenario a plan.json was made on: its recorded file, else its (built-in) name; for
    a replan's continuation, that scenario re-read from the recorded state with the airspace
    files it added."""
    base = _recorded_scenario(data, plan_file)
    record = data.get("replan")
    if record is None:
        return base
    try:
        start, added = record["state"]["position"], record["added"]
        if not (isinstance(added, list) and all(isinstance(f, str) for f in added)):
            raise TypeError
    except (KeyError, TypeError):
        raise UserError(f"{plan_file}: replan: must hold state.position and added (the layout"
                        " `uavplan replan` writes)") from None
    return continuation_scenario(base, start, added)


def _recorded_scenario(data: dict[str, Any], plan_file: str | Path) -> Scenario:
    """The scenario of a plan.json's recorded file (absolute, as `plan --out` writes it; a
    relative one, from older files, next to plan.json, then from the current folder), else of
    its (built-in) name; with the departure and the distant-zones choice it was planned with."""
    recorded = data.get("scenario_file")
    if recorded is not None and not isinstance(recorded, str):
        raise UserError(f"{plan_file}: scenario_file: must be a string, got"
                        f" {type(recorded).__name__}")
    departure = data.get("departure")  # as planned (the file's or --departure)
    if departure is not None and (isinstance(departure, bool)
                                  or not isinstance(departure, str | int | float)):
        raise UserError(f"{plan_file}: departure: must be RFC 3339 text or seconds")
    allow = data.get("allow_distant_zones", False) is True
    if recorded:
        path = Path(recorded)
        for candidate in (path,) if path.is_absolute() else (Path(plan_file).parent / path,
                                                             path):
            if candidate.is_file():
                return load_scenario(candidate, departure=departure, allow_distant_zones=allow)
    name = data.get("scenario")
    if not isinstance(name, str):
        raise UserError(f"{plan_file}: scenario: missing (not written by `uavplan plan --out`?)")
    return load_scenario(name, departure=departure, allow_distant_zones=allow)


def plan_margin(data: dict[str, Any], plan_file: str | Path) -> float | None:
    """The zone margin a plan.json records (metres), or None (written before it was kept)."""
    value = data.get("zone_margin")
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not (
            0.0 <= value <= MAX_ZONE_MARGIN):
        raise UserError(f"{plan_file}: zone_margin: must be a number of metres in"
                        f" [0, {MAX_ZONE_MARGIN:g}]")
    return float(value)


def _points(data: dict[str, Any], key: str, value: Any, dim: int, file: Path,
            scenario: str) -> np.ndarray:
    """A (P, dim) finite array from a JSON list, or UserError naming the key."""
    try:
        pts = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        pts = None
    if pts is None or pts.ndim != 2 or pts.shape[1] != dim or len(pts) < 2:
        raise UserError(f"{file}: {key}: expected a list of at least 2 points of {dim}"
                        f" coordinates (the {dim}D scenario {scenario})")
    if len(pts) > MAX_PATH_POINTS:
        raise UserError(f"{file}: {key}: {len(pts)} points is over the limit of"
                        f" {MAX_PATH_POINTS}")
    if not (np.abs(pts) <= MAX_COORDINATE).all():
        raise UserError(f"{file}: {key}: coordinates must be finite and within"
                        f" ±{MAX_COORDINATE:g} m")
    return pts


def _number(data: dict[str, Any], key: str, default: float, file: Path) -> float:
    """A finite number of the JSON object, or UserError naming the key."""
    value = data.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int | float) or not (
            abs(value) <= MAX_SEED):
        raise UserError(f"{file}: {key}: must be a finite number (at most {MAX_SEED} in size)")
    return float(value)


def read_plan(path: str | Path, zone_margin: float | None = None) -> Plan:
    """A Plan from plan.json, its paths re-evaluated against the scenario it names with the
    zone margin it was planned with (or ``zone_margin``, given)."""
    file = Path(path)
    data = read_plan_json(file)
    for key in ("path", "smoothed"):
        if key not in data:
            raise UserError(f"{file}: {key}: missing (not written by `uavplan plan --out`?)")
    scenario = scenario_of_plan(data, file)
    margin = plan_margin(data, file) if zone_margin is None else zone_margin
    if margin is not None and margin != scenario.constraints.zone_margin:
        key = "--zone-margin" if zone_margin is not None else f"zone_margin (of {file})"
        scenario = with_zone_margin(scenario, margin, key)
    waypoints = data.get("waypoints")
    if waypoints is not None:
        if isinstance(waypoints, bool) or not isinstance(waypoints, int) or not (
                1 <= waypoints <= MAX_WAYPOINTS):
            raise UserError(f"{file}: waypoints: must be an integer in [1, {MAX_WAYPOINTS}]")
        scenario = scenario.with_waypoints(waypoints)
    path_pts = _points(data, "path", data["path"], scenario.dim, file, scenario.name)
    smoothed = data["smoothed"]
    if not isinstance(smoothed, dict) or "points" not in smoothed:
        raise UserError(f"{file}: smoothed: must be an object with 'points' (the layout of"
                        " `uavplan plan --json`)")
    smooth_pts = _points(data, "smoothed.points", smoothed["points"], scenario.dim, file,
                         scenario.name)
    for key, pts in (("path", path_pts), ("smoothed.points", smooth_pts)):
        for end, want in ((0, scenario.start), (-1, scenario.goal)):
            if np.max(np.abs(pts[end] - np.asarray(want))) > 1e-6 * max(1.0, np.abs(pts).max()):
                label = "start" if end == 0 else "goal"
                raise UserError(f"{file}: {key}: does not {'begin' if end == 0 else 'end'} at"
                                f" the scenario's {label} {tuple(want)}")
    model = CostModel(scenario)
    evaluation = model.evaluate(path_pts[None])
    smooth_ev = model.evaluate(smooth_pts[None])
    method = smoothed.get("method", "polyline")
    history = data.get("history", [])
    try:
        history = np.asarray(history, dtype=float).reshape(-1)
        history_time = np.asarray(data.get("history_time", np.zeros(len(history))),
                                  dtype=float).reshape(-1)
    except (TypeError, ValueError, OverflowError):
        raise UserError(f"{file}: history: must be a list of numbers") from None
    if len(history_time) != len(history):
        history_time = np.zeros(len(history))
    params = data.get("params") if isinstance(data.get("params"), dict) else {}
    flown = None
    if isinstance(data.get("flown"), dict) and "points" in data["flown"]:
        pts = _points(data, "flown.points", data["flown"]["points"], scenario.dim, file,
                      scenario.name)
        flown = Flown(pts, str(data["flown"].get("source", "polyline")),
                      CostModel(scenario, altitude_term="integral").evaluate(pts[None]))
    return Plan(
        scenario=scenario, algorithm=str(data.get("algorithm", "unknown")),
        seed=int(_number(data, "seed", 0, file)),
        population=int(_number(data, "population", 0, file)),
        iterations=int(_number(data, "iterations", 0, file)), path=path_pts,
        evaluation=evaluation,
        smoothed=Smoothed(smooth_pts, float(smooth_ev.length[0]), bool(smooth_ev.feasible[0]),
                          str(method)),
        history=history, history_time=history_time,
        evaluations=int(_number(data, "evaluations", 0, file)),
        time_s=_number(data, "time_s", 0.0, file), params=params, flown=flown,
        stages=_stages(data.get("stages"), file), trace=_trace(data.get("trace"), file),
        cpu_s=_number(data, "cpu_s", 0.0, file))


def _stages(items: Any, file: Path) -> tuple[StageReport, ...]:
    """The stage reports of plan.json (none when absent)."""
    if not isinstance(items, list):
        return ()
    out = []
    for k, item in enumerate(items):
        if not isinstance(item, dict) or not isinstance(item.get("name"), str):
            raise UserError(f"{file}: stages[{k}]: must be an object with a name")
        out.append(StageReport(item["name"], int(_number(item, "evaluations", 0, file)),
                               int(_number(item, "field_steps", 0, file)),
                               _number(item, "cpu_s", 0.0, file), str(item.get("note", "")),
                               item.get("evaluations_equivalent")))
    return tuple(out)


def _trace(value: Any, file: Path) -> Trace | None:
    """The best-so-far trace of plan.json (None when absent)."""
    if not isinstance(value, dict):
        return None
    try:
        arrays = [np.asarray(value[k], dtype=float).reshape(-1)
                  for k in ("cpu_s", "evaluations", "objective")]
    except (KeyError, TypeError, ValueError, OverflowError):
        raise UserError(f"{file}: trace: must hold lists cpu_s, evaluations, objective of"
                        f" finite numbers") from None
    if not all(np.isfinite(a).all() for a in arrays):
        raise UserError(f"{file}: trace: must hold lists cpu_s, evaluations, objective of"
                        f" finite numbers")
    if len({len(a) for a in arrays}) != 1:
        raise UserError(f"{file}: trace: its lists must have one length")
    return Trace(*arrays)
