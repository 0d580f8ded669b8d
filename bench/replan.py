"""Replanning benchmark: pop-up zones ahead of the vehicle, replanned within a deadline; and
the deadline's overrun of replan() and plan() at 0.01, 0.1 and 1 s.

    python -m bench.replan --cases 100 --unhurried 20 --overrun-cases 20 --plan-runs 20

Cases: on jacksboro-airspace (3D, DEM) and on paper-2d / paper-3d given a WGS84 origin, a
square no-fly zone pops up across the flown path ahead of the vehicle at a random time. A case
is screened out (counted, per reason) when the zone would cover the vehicle or the goal, or
comes within one turn radius of the vehicle (a fixed-wing cannot turn away from it). Each case
is replanned through the plain API (uavplan.planning.replan) with a 1 s deadline: success = a
feasible continuation; latency = the replan's own wall time (and its CPU time). Every failure is
replanned again unhurried (30× the deadline): a failure that the unhurried replan solves is a
replanning failure, one it does not solve either is reported apart as "none found unhurried"
(likely no continuation exists from that state). The first ``--unhurried`` feasible cases are
also replanned unhurried for the length penalty (1 s continuation's length / unhurried one's).
Overrun = time − limit, in wall time and in CPU time (time.process_time, less sensitive to the
other jobs on a shared machine), over the first ``--overrun-cases`` cases (replan) and over
``--plan-runs`` seeds of plan() on paper-2d, paper-3d and jacksboro-airspace.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from uavplan.model.scenario_file import builtin_path, load_scenario
from uavplan.planning.planner import plan
from uavplan.planning.replan import flown_times, replan, state_at
from uavplan.terrain.wgs84 import local_to_geodetic

from .harness import REPO, setup_process, write_result

#: Local built-ins flown about this origin (lat, lon) so that GeoJSON pop-ups can be added.
ORIGIN = (47.0, 8.0)
LIMITS = (0.01, 0.1, 1.0)
UNHURRIED = 30.0
TABLES = REPO / "bench" / "tables"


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
    """A state and a pop-up square across the flown path ahead of it, or the reason the case is
    screened out (a str)."""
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
        return "the zone would cover the vehicle or the goal"
    gap = np.hypot(max(abs(state.position[0] - cx) - half, 0.0),
                   max(abs(state.position[1] - cy) - half, 0.0))
    if gap < base.scenario.constraints.min_turn_radius:
        return "the zone within one turn radius of the vehicle"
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


def _timed(call, *args, **kwargs):
    """(result, wall seconds, CPU seconds) of call(*args, **kwargs)."""
    wall, cpu = time.perf_counter(), time.process_time()
    out = call(*args, **kwargs)
    return out, time.perf_counter() - wall, time.process_time() - cpu


def _length(result) -> float:
    """The flown length of a replan's continuation."""
    return float(result.continuation.flown.evaluation.length[0])


def _quantiles(values: list[float]) -> str:
    """median, p95, max as table cells (signed milliseconds)."""
    v = np.asarray(values) * 1e3
    return f"{np.median(v):+.1f} | {np.percentile(v, 95):+.1f} | {np.max(v):+.1f}"


def _overrun_rows(label: str, runs: dict[float, list[tuple[float, float]]]) -> list[str]:
    """One table row per deadline: wall and CPU overrun quantiles, and how many held."""
    rows = []
    for limit, pairs in runs.items():
        if not pairs:
            continue
        wall = [w - limit for w, _ in pairs]
        cpu = [c - limit for _, c in pairs]
        bound = max(0.2 * limit, 0.01)
        rows.append(f"| {label} | {limit:g} | {len(pairs)} | {_quantiles(wall)} |"
                    f" {sum(o <= bound for o in wall)}/{len(wall)} | {_quantiles(cpu)} |"
                    f" {sum(o <= bound for o in cpu)}/{len(cpu)} |")
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cases", type=int, default=100)
    parser.add_argument("--unhurried", type=int, default=20,
                        help="feasible cases replanned again with 30× the deadline (penalty)")
    parser.add_argument("--overrun-cases", type=int, default=20)
    parser.add_argument("--plan-runs", type=int, default=20,
                        help="seeds of plan() per built-in scenario and deadline")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=TABLES,
                        help="where replan.md goes (default bench/tables, the quoted table)")
    args = parser.parse_args(argv)
    setup_process()
    rng = np.random.default_rng(args.seed)
    rows: list[dict] = []
    screened: dict[str, int] = {}
    replan_runs: dict[float, list[tuple[float, float]]] = {limit: [] for limit in LIMITS}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        bases = [plan(load_scenario(s), seed=0) for s in _scenarios(folder)]
        k = 0
        while len(rows) < args.cases:
            base = bases[k % len(bases)]
            k += 1
            case = _popup(base, rng, folder, k)
            if isinstance(case, str):
                screened[case] = screened.get(case, 0) + 1
                continue
            state, zone = case
            fast, _, cpu = _timed(replan, base, state, (zone,), time_limit=1.0,
                                  seed=len(rows))
            row = {"scenario": base.scenario.name, "feasible": fast.feasible,
                   "time_s": fast.time_s, "cpu_s": cpu, "penalty": None,
                   "kept": fast.feasible and fast.continuation.flown.source == "remaining",
                   "class": "solved" if fast.feasible else None}
            if not fast.feasible or (len(rows) < args.unhurried and not row["kept"]):
                slow = replan(base, state, (zone,), time_limit=UNHURRIED, seed=len(rows))
                if fast.feasible and slow.feasible:
                    row["penalty"] = _length(fast) / _length(slow)
                elif not fast.feasible:
                    row["class"] = "missed" if slow.feasible else "none found unhurried"
            if len(rows) < args.overrun_cases:
                for limit in LIMITS:
                    timed, _, cpu = _timed(replan, base, state, (zone,), time_limit=limit,
                                           seed=len(rows))
                    replan_runs[limit].append((timed.time_s, cpu))
            rows.append(row)
    plan_runs: dict[str, dict[float, list[tuple[float, float]]]] = {}
    for name in ("paper-2d", "paper-3d", "jacksboro-airspace"):
        scenario = load_scenario(name)
        plan(scenario, seed=0, time_limit=0.01)  # warm: the kernels loaded
        plan_runs[name] = {limit: [] for limit in LIMITS}
        for limit in LIMITS:
            for seed in range(args.plan_runs):
                _, wall, cpu = _timed(plan, scenario, seed=seed, time_limit=limit)
                plan_runs[name][limit].append((wall, cpu))
    lines = ["| scenario | cases | feasible within 1 s | remaining route kept | missed (unhurried"
             " solves) | none found unhurried | median latency s | max latency s |"
             " median CPU s | median length / unhurried |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for name in sorted({r["scenario"] for r in rows}) + ["all"]:
        sel = [r for r in rows if name in ("all", r["scenario"])]
        pen = [r["penalty"] for r in sel if r["penalty"] is not None]
        lat = [r["time_s"] for r in sel]
        lines.append(
            f"| {name} | {len(sel)} | {sum(r['feasible'] for r in sel)}/{len(sel)} |"
            f" {sum(r['kept'] for r in sel)} | {sum(r['class'] == 'missed' for r in sel)} |"
            f" {sum(r['class'] == 'none found unhurried' for r in sel)} |"
            f" {np.median(lat):.3f} | {np.max(lat):.3f} |"
            f" {np.median([r['cpu_s'] for r in sel]):.3f} |"
            + (f" {np.median(pen):.4f} ({len(pen)}) |" if pen else " – |"))
    solvable = [r for r in rows if r["class"] != "none found unhurried"]
    lines += ["", f"Success over the cases an unhurried replan solves:"
              f" {sum(r['feasible'] for r in solvable)}/{len(solvable)}."
              f" Screened out before replanning: "
              + (", ".join(f"{n} ({why})" for why, n in sorted(screened.items())) or "none")
              + ".", "",
              "| what | deadline s | runs | wall overrun ms: median | p95 | max |"
              " wall within max(20 %, 10 ms) | CPU overrun ms: median | p95 | max |"
              " CPU within |",
              "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    lines += _overrun_rows("replan (replan's own time_s)", replan_runs)
    for name, runs in plan_runs.items():
        lines += _overrun_rows(f"plan {name} (around the call)", runs)
    print(write_result("replan", "\n".join(lines), out=args.out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
