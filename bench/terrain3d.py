"""3D quality on terrain the defaults were not tuned beside: the widened family (bench/family.py
terrain3d: peaks, ridges, valleys and real-DEM crops; 100 m – 10 km, climb limits 10–45°, turn
radii up to 5 % of the span) in two halves, success = feasible and J within 1 % of the map's
best-known cost (bench/references.json, from `python -m bench.references --terrain3d N`).

    python -m bench.terrain3d --maps 12 --runs 30 [--half held-out] [--baseline DIR]

The default plan through the plain API, seeds 0 … runs − 1; per map kind and half: runs within
1 %, median J / best-known, median CPU per plan. With ``--baseline`` (an older checkout) every
map and seed is planned by both versions in two worker processes taking turns (bench.pipeline's
worker; who goes first alternates), so the machine's load falls on both alike: both versions'
rows, and per half the median CPU of each and their ratio.
"""

from __future__ import annotations

import argparse
import subprocess
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path

import numpy as np

from uavplan.model.scenario_file import parse_scenario
from uavplan.planning.planner import plan

from .family import terrain3d
from .harness import setup_process, write_result
from .pipeline import ask_result, references, worker

#: One plan's outcome: feasible, J, CPU seconds.
Outcome = tuple[bool, float, float]


def in_process(spec: dict, seed: int) -> Outcome:
    """The default plan of a generated map in this process."""
    scenario = parse_scenario(spec, source=f"<generated {spec['name']}>")
    started = time.process_time()
    result = plan(scenario, seed=seed)
    cpu = time.process_time() - started
    return result.polyline_feasible, float(result.evaluation.total[0]), cpu


def quality_rows(label: str, rows: dict[tuple[str, str], list[tuple[bool, float, float]]]
                 ) -> list[str]:
    """Per half and kind: runs within 1 %, median and worst J / best-known, median CPU."""
    lines = [f"| {label}: half | kind | maps × runs | within 1 % | median J / best-known | worst"
             " | median CPU s |", "|---|---|---:|---:|---:|---:|---:|"]
    for (half, kind), values in sorted(rows.items()):
        ok = sum(v[0] for v in values)
        ratio = np.array([v[1] for v in values])
        lines.append(f"| {half} | {kind} | {len(values)} | {ok}/{len(values)}"
                     f" ({100 * ok / len(values):.0f} %) | {np.median(ratio):.5f} |"
                     f" {ratio.max():.4f} | {np.median([v[2] for v in values]):.3f} |")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--maps", type=int, default=12, help="maps of each half")
    parser.add_argument("--runs", type=int, default=30)
    parser.add_argument("--half", choices=("tune", "held-out", "both"), default="both")
    parser.add_argument("--baseline", type=Path, help="an older checkout to plan side by side")
    args = parser.parse_args(argv)
    setup_process()
    refs = references()
    halves = ("tune", "held-out") if args.half == "both" else (args.half,)
    versions: dict[str, Callable[[dict, int], Outcome]] = {"this checkout": in_process}
    workers = []
    if args.baseline is not None:
        workers = [worker(None), worker(args.baseline.resolve() / "src")]
        versions = {"this checkout": lambda spec, seed: ask_result(workers[0], spec, seed),
                    str(args.baseline): lambda spec, seed: ask_result(workers[1], spec, seed)}
    rows = {name: defaultdict(list) for name in versions}
    lowest: dict[str, float] = {}  # per map, the least feasible J / best-known of any run
    missing = []
    try:
        for half in halves:
            for spec in terrain3d(args.maps, half):
                ref = refs.get(spec["name"])
                if ref is None:
                    missing.append(spec["name"])
                    continue
                kind = spec["name"].split("-")[1]
                for seed in range(args.runs):
                    turn = list(versions.items())
                    for name, run in turn[::-1] if seed % 2 else turn:
                        feasible, J, cpu = run(spec, seed)
                        rows[name][(half, kind)].append(
                            (feasible and J <= 1.01 * ref, J / ref, cpu))
                        if feasible:
                            lowest[spec["name"]] = min(lowest.get(spec["name"], np.inf), J / ref)
    finally:
        for proc in workers:
            assert proc.stdin is not None
            proc.stdin.close()
            proc.wait()
    lines: list[str] = []
    for name, table in rows.items():
        lines += [*quality_rows(name, table), ""]
    if args.baseline is not None:
        head = subprocess.run(["git", "-C", str(args.baseline), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True).stdout.strip() or str(args.baseline)
        lines += [f"| half | plans each | this checkout: median CPU s | {head}: median CPU s |"
                  " ratio |", "|---|---:|---:|---:|---:|"]
        ours, theirs = rows.values()
        for half in halves:
            a = [v[2] for (h, _), values in ours.items() if h == half for v in values]
            b = [v[2] for (h, _), values in theirs.items() if h == half for v in values]
            lines.append(f"| {half} | {len(a)} | {np.median(a):.3f} | {np.median(b):.3f} |"
                         f" {np.median(a) / np.median(b):.2f} |")
    beaten = [f"{name} ({ratio:.5f})" for name, ratio in sorted(lowest.items())
              if ratio < 1 - 1e-5]
    if beaten:
        lines += ["", "Best-known costs beaten by a run (least J / best-known; bench/references.json"
                  f" is not changed here): {', '.join(beaten)}"]
    if missing:
        lines += ["", f"No best-known cost yet (run bench.references --terrain3d): {', '.join(missing)}"]
    write_result("terrain3d", "\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
