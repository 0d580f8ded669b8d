"""Fleet benchmark: flights crossing jacksboro-airspace, planned in priority order against each
other's intents, against a simple alternative (every flight planned alone, then only delayed
until it keeps separation from those before it).

    python -m bench.fleet --flights 20 50 100

Flights: random start and goal on opposite edges of the flight area, between their ground
plus the clearance and the ceiling, where the straight crossing stays under the ceiling (the
plateau is too high to cross), outside every zone; departures uniform within 10 minutes, each
with a 5-minute window, priorities 0–2. Reported per fleet size: flights
planned, conflicts (the independent separation check), planning CPU time per flight (its fleet
plans, every departure tried, without its solo plan) and wall time per flight (everything,
solo plans included, on a shared machine), total
and median delay, total length against the solo plans; for the alternative, the delays it needs
and its conflicts (0 by construction when it succeeds within 30 minutes of delay).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import tomli_w

from uavplan.fleet.file import Fleet, FleetFlight, read_fleet
from uavplan.fleet.planner import flight_problem, plan_fleet
from uavplan.model.scenario_file import load_scenario
from uavplan.model.separation import Trajectory, pair_separation
from uavplan.terrain.wgs84 import local_to_geodetic

from .harness import setup_process, write_result

SCENARIO = "jacksboro-airspace"
WINDOW_S = 600.0
DEPARTURE0 = 1_798_099_200.0  # 2026-12-24T09:00:00Z
#: The alternative's delay step and its largest delay (seconds).
DELAY_STEP, MAX_DELAY = 15.0, 1800.0


def _rfc3339(seconds: float) -> str:
    """POSIX seconds as RFC 3339 UTC text."""
    import datetime as dt

    return dt.datetime.fromtimestamp(seconds, dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


def fleet_file(count: int, seed: int, folder: Path) -> Path:
    """A fleet file of ``count`` random crossings of the scenario's area."""
    rng = np.random.default_rng(seed)
    scn = load_scenario(SCENARIO)
    (x0, x1), (y0, y1) = scn.area
    inset = 0.05
    flights = []
    probe = Fleet(SCENARIO, (30.0, 15.0), (), str(folder / "probe.toml"))
    ceiling, clearance = scn.constraints.ceiling, scn.constraints.min_clearance
    while len(flights) < count:
        side = int(rng.integers(0, 4))
        u, w = rng.uniform(inset, 1 - inset, 2)
        ends = {0: ((u, inset), (w, 1 - inset)), 1: ((u, 1 - inset), (w, inset)),
                2: ((inset, u), (1 - inset, w)), 3: ((1 - inset, u), (inset, w))}[side]
        points = []
        for fx, fy in ends:
            x, y = x0 + fx * (x1 - x0), y0 + fy * (y1 - y0)
            ground = float(scn.ground.height(np.array([x]), np.array([y]))[0])
            lat, lon, _ = local_to_geodetic(np.array([x]), np.array([y]), np.zeros(1), scn.origin)
            low, high = ground + clearance + 10.0, ceiling - 10.0
            points.append([float(lat[0]), float(lon[0]), float(rng.uniform(low, high))]
                          if low < high else None)
        if None in points:  # the ground there is too close to the ceiling: draw again
            continue
        xy = [np.array([x0 + fx * (x1 - x0), y0 + fy * (y1 - y0)]) for fx, fy in ends]
        line = xy[0] + np.linspace(0.0, 1.0, 200)[:, None] * (xy[1] - xy[0])
        if scn.ground.height(line[:, 0], line[:, 1]).max() + clearance + 10.0 > ceiling:
            continue  # over the plateau, above the ceiling: no crossing there is feasible
        i = len(flights)
        departure = DEPARTURE0 + float(rng.uniform(0, WINDOW_S))
        window = [_rfc3339(departure), _rfc3339(departure + 300)]
        candidate = FleetFlight(f"f{i:03d}", tuple(points[0]), tuple(points[1]), *window,
                                int(rng.integers(0, 3)))
        if flight_problem(probe, candidate):  # its ends in a zone: draw again
            continue
        flights.append({"name": candidate.name, "start": points[0], "goal": points[1],
                        "departure": window, "priority": candidate.priority})
    path = folder / f"fleet-{count}.toml"
    path.write_text(tomli_w.dumps({"scenario": SCENARIO, "separation": [30.0, 15.0],
                                   "flight": flights}))
    return path


def delays_only(solo: list[Trajectory], horizontal: float, vertical: float
                ) -> tuple[list[float], int]:
    """Each solo trajectory in order, delayed by DELAY_STEP until it keeps separation from
    every earlier one (or MAX_DELAY reached): the delays, and the conflicts left."""
    placed: list[Trajectory] = []
    delays, left = [], 0
    for t in solo:
        delay = 0.0
        while True:
            moved = replace(t, times=t.times + delay)
            if all(not pair_separation(moved, p, horizontal, vertical).conflict for p in placed):
                break
            if delay >= MAX_DELAY:
                left += 1
                break
            delay += DELAY_STEP
        placed.append(replace(t, times=t.times + delay))
        delays.append(delay)
    return delays, left


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--flights", type=int, nargs="+", default=[20, 50, 100])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--result", default="fleet", help="bench/results/RESULT.md")
    args = parser.parse_args(argv)
    setup_process()
    lines = ["| flights | planned | conflicts | CPU s / flight | wall s / flight | total delay s"
             " | median delay s | length / solo | delays-only: total delay s"
             " | delays-only: conflicts left |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for count in args.flights:
        with tempfile.TemporaryDirectory() as tmp:
            folder = Path(tmp)
            fleet = read_fleet(fleet_file(count, args.seed, folder))
            started = time.perf_counter()
            result = plan_fleet(fleet, folder / "out", seed=args.seed, workers=args.workers)
            wall = time.perf_counter() - started
            planned = [f for f in result.flights if f.planned]
            cpu = float(np.mean([f.cpu_s for f in result.flights]))
            delays = [f.delay_s for f in planned]
            ratio = sum(f.length for f in planned) / max(
                sum(f.solo_length or 0.0 for f in planned), 1e-9)
            alt_delays, alt_left = delays_only([f.solo for f in result.flights
                                                if f.solo is not None], *fleet.separation)
        lines.append(f"| {count} | {len(planned)}/{count} | {result.conflicts} |"
                     f" {cpu:.2f} | {wall / count:.2f} | {sum(delays):.0f} |"
                     f" {np.median(delays):.0f} | {ratio:.4f} | {sum(alt_delays):.0f} |"
                     f" {alt_left} |")
        write_result(args.result, "\n".join(lines))  # after each size: a long run keeps some
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
