"""A worker that times one version's default `plan()` for bench.pipeline and bench.terrain3d:
reads JSON requests {"scenario" (a built-in name) or "spec" (a scenario file's table), "seed",
"waypoints"} on stdin, answers {"cpu_s", "J", "feasible"} per line. Run with PYTHONPATH set to
another checkout's src/ to time that version side by side with this one."""

from __future__ import annotations

import json
import sys
import time


def _planner():
    """plan() of whichever layout this uavplan has (uavplan.planning.planner since the house
    of issue 14, uavplan.planner before)."""
    try:
        from uavplan.planning.planner import plan
    except ImportError:
        from uavplan.planner import plan
    return plan


def main() -> None:
    """Answer timing requests until stdin closes."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1, user_api="blas")
    plan = _planner()
    for line in sys.stdin:
        req = json.loads(line)
        scenario = req.get("scenario")
        if "spec" in req:  # a generated map: parsed outside the timing, as bench.terrain3d does
            from uavplan.model.scenario_file import parse_scenario

            scenario = parse_scenario(req["spec"], source=f"<generated {req['spec']['name']}>")
        start = time.process_time()
        result = plan(scenario, seed=req["seed"], waypoints=req.get("waypoints"))
        cpu = time.process_time() - start
        # older checkouts name the polyline's feasibility plainly
        feasible = getattr(result, "polyline_feasible", getattr(result, "feasible", False))
        print(json.dumps({"cpu_s": cpu, "J": float(result.evaluation.total[0]),
                          "feasible": bool(feasible)}), flush=True)


if __name__ == "__main__":
    main()
