"""3D quality on terrain the defaults were not tuned beside: the widened family (bench/family.py
terrain3d: peaks, ridges, valleys and real-DEM crops; 100 m – 10 km, climb limits 10–45°, turn
radii up to 5 % of the span) in two halves, success = feasible and J within 1 % of the map's
best-known cost (bench/references.json, from `python -m bench.references --terrain3d N`).

    python -m bench.terrain3d --maps 12 --runs 30 [--half held-out]

The default plan through the plain API, seeds 0 … runs − 1; per map kind and half: runs within
1 %, median J / best-known, median CPU per plan.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict

import numpy as np

from uavplan.model.scenario_file import parse_scenario
from uavplan.planning.planner import plan

from .family import terrain3d
from .harness import setup_process, write_result
from .pipeline import references


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--maps", type=int, default=12, help="maps of each half")
    parser.add_argument("--runs", type=int, default=30)
    parser.add_argument("--half", choices=("tune", "held-out", "both"), default="both")
    args = parser.parse_args(argv)
    setup_process()
    refs = references()
    halves = ("tune", "held-out") if args.half == "both" else (args.half,)
    rows: dict[tuple[str, str], list[tuple[bool, float, float]]] = defaultdict(list)
    missing = []
    for half in halves:
        for spec in terrain3d(args.maps, half):
            ref = refs.get(spec["name"])
            if ref is None:
                missing.append(spec["name"])
                continue
            scenario = parse_scenario(spec, source=f"<generated {spec['name']}>")
            kind = spec["name"].split("-")[1]
            for seed in range(args.runs):
                started = time.process_time()
                result = plan(scenario, seed=seed)
                cpu = time.process_time() - started
                J = float(result.evaluation.total[0])
                ok = result.polyline_feasible and J <= 1.01 * ref
                rows[(half, kind)].append((ok, J / ref, cpu))
    lines = ["| half | kind | maps × runs | within 1 % | median J / best-known | worst | median CPU s |",
             "|---|---|---:|---:|---:|---:|---:|"]
    for (half, kind), values in sorted(rows.items()):
        ok = sum(v[0] for v in values)
        ratio = np.array([v[1] for v in values])
        lines.append(f"| {half} | {kind} | {len(values)} | {ok}/{len(values)}"
                     f" ({100 * ok / len(values):.0f} %) | {np.median(ratio):.5f} |"
                     f" {ratio.max():.4f} | {np.median([v[2] for v in values]):.3f} |")
    if missing:
        lines += ["", f"No best-known cost yet (run bench.references --terrain3d): {', '.join(missing)}"]
    write_result("terrain3d", "\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
