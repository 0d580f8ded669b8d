"""The default planning pipeline against the issue's targets: the flown path's and the D-point
polyline's length ratio to the exact geodesic as D grows, 3D success against each map's
best-known cost, and CPU time side by side with an older checkout's default plan.

    python -m bench.pipeline [--runs 30] [--baseline /path/to/old/checkout]

* waypoints: paper-2d (seeds 0…runs−1) and the generated 2D family (maps × seeds, runs in all)
  at D = 20, 50, 100, 200: feasible count, median L/L* of the polyline and of the flown path,
  median CPU s per plan, and the ratio of that time to the same maps' D = 20 time;
* 3D: paper-3d, jacksboro and the generated 3D family: runs within 1 % of the best-known J
  (the scenario's reference_cost, bench/references.json for the generated maps);
* speed: with --baseline (a git worktree of an older commit, e.g. cf25a99), both versions'
  default plan on paper-2d, paper-3d and jacksboro, timed in two worker processes that take
  turns seed by seed, so the machine's load falls on both alike; the median CPU s and the ratio.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np

from uavplan.model.shortest import scenario_geodesic
from uavplan.planning.planner import plan

from .family import family, family3d
from .harness import REPO, build_scenario, cpu_time, setup_process, write_result

WAYPOINTS = (20, 50, 100, 200)
TARGET = 1.01


def references() -> dict[str, float]:
    """Best-known J of the generated maps (bench/references.json)."""
    path = Path(__file__).with_name("references.json")
    return json.loads(path.read_text()) if path.exists() else {}


def cases(builtin: str, maps: list[dict[str, Any]], runs: int) -> list[tuple[Any, int]]:
    """(scenario, seed) pairs: the built-in over seeds 0…runs−1, then runs spread over maps."""
    out = [(build_scenario(builtin), s) for s in range(runs)]
    built = [build_scenario(m) for m in maps]
    out += [(built[k % len(built)], k // len(built)) for k in range(runs)] if built else []
    return out


def waypoint_rows(runs: int, family_size: int) -> list[str]:
    """The D-scaling table of paper-2d and the 2D family."""
    lines = ["| maps | D | runs | feasible (flown) | median L/L* polyline | median L/L* flown |"
             " median CPU s | × D = 20 |", "|---|---:|---:|---:|---:|---:|---:|---:|"]
    groups = {"paper-2d": cases("paper-2d", [], runs),
              f"2D family ({family_size} maps)": cases("paper-2d", family(family_size),
                                                       runs)[runs:]}
    for label, items in groups.items():
        geodesic = {id(s): scenario_geodesic(s) for s, _ in items}
        base = None
        for d in WAYPOINTS:
            rows = []
            for scn, seed in items:
                start = cpu_time()
                p = plan(scn, seed=seed, waypoints=d)
                rows.append((cpu_time() - start, p.feasible,
                             float(p.evaluation.length[0]) / geodesic[id(scn)],
                             float(p.flown.evaluation.length[0]) / geodesic[id(scn)]))
            cpu = float(np.median([r[0] for r in rows]))
            base = cpu if d == WAYPOINTS[0] else base
            lines.append(f"| {label} | {d} | {len(rows)} | {sum(r[1] for r in rows)} |"
                         f" {np.median([r[2] for r in rows]):.5f} |"
                         f" {np.median([r[3] for r in rows]):.6f} | {cpu:.3f} |"
                         f" {cpu / base:.1f} |")
    return lines


def success_rows(runs: int, family_size: int) -> list[str]:
    """3D: runs within 1 % of the best-known J."""
    refs = references()
    lines = ["| maps | runs | feasible | within 1 % of best-known | median J / best-known |"
             " median CPU s |", "|---|---:|---:|---:|---:|---:|"]
    groups = {"paper-3d": cases("paper-3d", [], runs), "jacksboro": cases("jacksboro", [], runs),
              f"3D family ({family_size} maps)": cases("paper-3d", family3d(family_size),
                                                       runs)[runs:]}
    for label, items in groups.items():
        rows = []
        for scn, seed in items:
            best = scn.reference_cost or refs[scn.name]
            start = cpu_time()
            p = plan(scn, seed=seed)
            J = float(p.evaluation.total[0])
            rows.append((cpu_time() - start, p.feasible, p.feasible and J <= TARGET * best,
                         J / best))
        lines.append(f"| {label} | {len(rows)} | {sum(r[1] for r in rows)} |"
                     f" {sum(r[2] for r in rows)} | {np.median([r[3] for r in rows]):.5f} |"
                     f" {np.median([r[0] for r in rows]):.3f} |")
    return lines


def worker(src: Path | None) -> subprocess.Popen:
    """A timing worker for this checkout (src None) or another one's src/ folder."""
    env = dict(os.environ)
    if src is not None:
        env["PYTHONPATH"] = str(src)
    return subprocess.Popen([sys.executable, str(Path(__file__).with_name("pipeline_worker.py"))],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env,
                            cwd=str(src.parent if src else REPO))


def answer(proc: subprocess.Popen, request: dict[str, Any]) -> dict[str, Any]:
    """One timed plan in a worker: its answer (cpu_s, J, feasible)."""
    assert proc.stdin is not None and proc.stdout is not None
    proc.stdin.write(json.dumps(request) + "\n")
    proc.stdin.flush()
    return json.loads(proc.stdout.readline())


def ask(proc: subprocess.Popen, request: dict[str, Any]) -> float:
    """One timed plan in a worker: its CPU seconds."""
    return float(answer(proc, request)["cpu_s"])


def ask_result(proc: subprocess.Popen, spec: dict[str, Any], seed: int) -> tuple[bool, float, float]:
    """A generated map's default plan in a worker: feasible, J, CPU seconds."""
    reply = answer(proc, {"spec": spec, "seed": seed})
    return bool(reply["feasible"]), float(reply["J"]), float(reply["cpu_s"])


def speed_rows(baseline: Path, runs: int) -> list[str]:
    """Both versions' default plan, taking turns seed by seed."""
    head = subprocess.run(["git", "-C", str(baseline), "rev-parse", "--short", "HEAD"],
                          capture_output=True, text=True).stdout.strip() or str(baseline)
    ours, theirs = worker(None), worker(baseline / "src")
    lines = [f"| scenario | runs | this checkout: median CPU s | {head}: median CPU s | ratio |",
             "|---|---:|---:|---:|---:|"]
    try:
        for name in ("paper-2d", "paper-3d", "jacksboro"):
            a, b = [], []
            for seed in range(runs):
                a.append(ask(ours, {"scenario": name, "seed": seed}))
                b.append(ask(theirs, {"scenario": name, "seed": seed}))
            ma, mb = float(np.median(a)), float(np.median(b))
            lines.append(f"| {name} | {runs} | {ma:.3f} | {mb:.3f} | {ma / mb:.2f} |")
    finally:
        for proc in (ours, theirs):
            proc.stdin.close()
            proc.wait()
    return lines


def main() -> None:
    """Measure and write bench/results/pipeline.md."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=30)
    parser.add_argument("--family-size", type=int, default=10)
    parser.add_argument("--baseline", type=Path, help="another checkout (git worktree) to time")
    parser.add_argument("--only", choices=("waypoints", "success", "speed"), action="append")
    args = parser.parse_args()
    setup_process()
    parts = args.only or ["waypoints", "success", "speed"]
    lines: list[str] = []
    if "waypoints" in parts:
        lines += ["### The flown path and the polyline as D grows (2D)", "",
                  *waypoint_rows(args.runs, args.family_size), ""]
    if "success" in parts:
        lines += ["### 3D: within 1 % of the best-known J", "",
                  *success_rows(args.runs, args.family_size), ""]
    if "speed" in parts and args.baseline is not None:
        lines += ["### Side by side with an older checkout (default plan, D = 20)", "",
                  *speed_rows(args.baseline.resolve(), args.runs), ""]
    write_result("pipeline", "\n".join(lines))


if __name__ == "__main__":
    main()
