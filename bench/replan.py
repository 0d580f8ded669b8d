"""Replanning benchmark: pop-up zones ahead of the vehicle, replanned within a deadline.

    python -m bench.replan --cases 100 --unhurried 20

Cases: on jacksboro-airspace (3D, DEM) and on paper-2d / paper-3d given a WGS84 origin, a
square no-fly zone pops up across the flown path ahead of the vehicle at a random time (never
over the vehicle or the goal). Each is replanned through the plain API (uavplan.planning.replan)
with a 1 s deadline: success = a feasible continuation; latency = the replan's own wall time.
A subset is replanned again unhurried (30× the deadline): the length penalty is the 1 s
continuation's length over the unhurried one's. Then the deadline's overrun (wall time − limit)
at 0.01, 0.1 and 1 s over the same cases.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np

from uavplan.model.scenario_file import builtin_path, load_scenario
from uavplan.planning.planner import plan
from uavplan.planning.replan import flown_times, replan, state_at
from uavplan.terrain.wgs84 import local_to_geodetic

from .harness import setup_process, write_result

#: Local built-ins flown about this origin (lat, lon) so that GeoJSON pop-ups can be added.
ORIGIN = (47.0, 8.0)
LIMITS = (0.01, 0.1, 1.0)


def _scenarios(folder: Path) -> list[str]:
    """jacksboro-airspace, and paper-2d / paper-3d with a WGS84 origin, as files."""
    names = [str(builtin_path("jacksboro-airspace"))]
    for name in ("paper-2d", "paper-3d"):
        text = builtin_path(name).read_text()
        path = folder / f"{name}-geo.toml"
        path.write_text(f"origin = [{ORIGIN[0]}, {ORIGIN[1]}]\n" + text)
        names.append(str(path))
    return names


def _popup(base, rng: np.random.Generator, folder: Path, k: int):
    """A state and a pop-up square across the flown path ahead of it (or None: unusable)."""
    times = flown_times(base)
    t = float(rng.uniform(0.1, 0.6) * times[-1])
    state = state_at(base, t)
    ahead = state_at(base, min(t + float(rng.uniform(0.15, 0.35)) * (times[-1] - t),
                               0.95 * times[-1]))
    span = np.ptp(np.asarray(base.scenario.area), axis=1).max()
    half = float(rng.uniform(0.02, 0.06)) * span
    cx, cy = ahead.position[:2]
    if max(abs(state.position[0] - cx), abs(state.position[1] - cy)) < 1.5 * half or max(
            abs(base.scenario.goal[0] - cx), abs(base.scenario.goal[1] - cy)) < 1.5 * half:
        return None
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]], float) * half + (cx, cy)
    origin = base.scenario.origin
    lat, lon, _ = local_to_geodetic(corners[:, 0], corners[:, 1], np.zeros(5), origin)
    geo = {"type": "FeatureCollection", "features": [{
        "type": "Feature", "properties": {"name": "pop-up"},
        "geometry": {"type": "Polygon",
                     "coordinates": [[[float(b), float(a)] for a, b in zip(lat, lon, strict=True)]]}}]}
    path = folder / f"popup-{k}.geojson"
    path.write_text(json.dumps(geo))
    return state, path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cases", type=int, default=100)
    parser.add_argument("--unhurried", type=int, default=20,
                        help="cases replanned again with 30× the deadline")
    parser.add_argument("--overrun-cases", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    setup_process()
    rng = np.random.default_rng(args.seed)
    rows, overruns = [], {limit: [] for limit in LIMITS}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        bases = [plan(load_scenario(s), seed=0) for s in _scenarios(folder)]
        k = 0
        while len(rows) < args.cases:
            base = bases[k % len(bases)]
            k += 1
            case = _popup(base, rng, folder, k)
            if case is None:
                continue
            state, zone = case
            fast = replan(base, state, (zone,), time_limit=1.0, seed=len(rows))
            row = {"scenario": base.scenario.name, "feasible": fast.feasible,
                   "time_s": fast.time_s, "attempts": fast.attempts,
                   "length": fast.continuation.flown.evaluation.length[0]
                   if fast.feasible else None, "penalty": None}
            if len(rows) < args.unhurried and fast.feasible:
                slow = replan(base, state, (zone,), time_limit=30.0, seed=len(rows))
                if slow.feasible:
                    row["penalty"] = row["length"] / slow.continuation.flown.evaluation.length[0]
            if len(rows) < args.overrun_cases:
                for limit in LIMITS:
                    timed = replan(base, state, (zone,), time_limit=limit, seed=len(rows))
                    overruns[limit].append(timed.time_s - limit)
            rows.append(row)
    lines = ["| scenario | cases | feasible within 1 s | median latency s | max latency s |"
             " median length / unhurried |", "|---|---:|---:|---:|---:|---:|"]
    for name in sorted({r["scenario"] for r in rows}) + ["all"]:
        sel = [r for r in rows if name in ("all", r["scenario"])]
        pen = [r["penalty"] for r in sel if r["penalty"] is not None]
        lat = [r["time_s"] for r in sel]
        lines.append(f"| {name} | {len(sel)} | {sum(r['feasible'] for r in sel)}/{len(sel)} |"
                     f" {np.median(lat):.3f} | {np.max(lat):.3f} |"
                     f" {np.median(pen):.4f} ({len(pen)}) |" if pen else
                     f"| {name} | {len(sel)} | {sum(r['feasible'] for r in sel)}/{len(sel)} |"
                     f" {np.median(lat):.3f} | {np.max(lat):.3f} | – |")
    lines += ["", "| deadline s | cases | median overrun s | max overrun s | within max(20 %, 10 ms) |",
              "|---:|---:|---:|---:|---:|"]
    for limit, over in overruns.items():
        if over:
            ok = sum(o <= max(0.2 * limit, 0.01) for o in over)
            lines.append(f"| {limit:g} | {len(over)} | {np.median(over):+.4f} |"
                         f" {np.max(over):+.4f} | {ok}/{len(over)} |")
    print(write_result("replan", "\n".join(lines)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
