"""A worker that times one version's default `plan()` for bench.pipeline: reads JSON requests
{"scenario", "seed", "waypoints"} on stdin, answers {"cpu_s"} per line. Run with PYTHONPATH set
to another checkout's src/ to time that version side by side with this one."""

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
        start = time.process_time()
        plan(req["scenario"], seed=req["seed"], waypoints=req.get("waypoints"))
        print(json.dumps({"cpu_s": time.process_time() - start}), flush=True)


if __name__ == "__main__":
    main()
