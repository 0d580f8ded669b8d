"""Time: cost-evaluation throughput with moving threats and timed zones, and a generated
family of dynamic maps planned by the default pipeline.

    python -m bench.time [--quick] [--maps 30] [--repeats 7]

1. Throughput: paper-2d plus 50 moving threats (disks crossing the field at 0.5–2 m/s) and
   50 timed zones (hexagons active over one or two random windows), and paper-2d plus 50
   threats on short tracks (half of them windowed), N = 90, D = 20, through the plain API
   ``PathProblem(scenario)(X)`` (paths per CPU second, one core).
2. Family: maps of paper-2d's field with random moving threats crossing the start–goal line
   and random timed zones across it; a third of them also with a wall-to-wall zone active at
   the start (solvable only by waiting, allow_wait = true), a third with a zone on the static
   shortest route for the whole flight (a detour). Each map is planned by the default pipeline (seed 0,
   60 iterations); the best known flight time per map is the shortest feasible one among a
   longer independent search (3 other seeds, 200 iterations). Reported: success rate
   (feasible plans), median flight-time penalty against the best known, planning time (wall
   and CPU). ``--timed-seeds`` plans each map with the seed stage's time-aware variants on
   and off (``--skip-throughput`` leaves out part 1).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from uavplan.airspace.timed import ALWAYS, Dynamic, MovingThreat, TimedZone
from uavplan.airspace.zones import oriented
from uavplan.model.problem import PathProblem
from uavplan.model.scenario import Scenario, Zone
from uavplan.model.scenario_file import load_scenario
from uavplan.model.shortest import scenario_geodesic_result
from uavplan.planning.planner import plan

from .harness import POPULATION, median_rate, setup_process, write_result

SPEED = 5.0  # m/s on paper-2d's 100 m field: a flight of ~30 s


def hexagon(center: np.ndarray, radius: float) -> tuple[tuple[float, float], ...]:
    """A regular hexagon, counter-clockwise."""
    a = np.linspace(0, 2 * np.pi, 6, endpoint=False)
    return oriented([(float(center[0] + radius * np.cos(t)), float(center[1] + radius * np.sin(t)))
                     for t in a])


def dynamic_field(rng: np.random.Generator, movers: int, zones: int,
                  start: np.ndarray, goal: np.ndarray) -> Dynamic:
    """Moving disks that cross the start–goal line during the flight and hexagons on it with
    random windows, clear of start and goal."""
    axis = (goal - start) / np.linalg.norm(goal - start)
    normal = np.array([-axis[1], axis[0]])
    length = float(np.linalg.norm(goal - start))
    threats = []
    for _ in range(movers):
        s = rng.uniform(0.2, 0.8) * length
        t_cross = s / SPEED + rng.uniform(-5, 5)
        side = rng.choice([-1.0, 1.0])
        speed = rng.uniform(0.5, 2.0)
        center = start + s * axis + side * speed * t_cross * normal
        threats.append(MovingThreat(float(rng.uniform(1.0, 3.0)), float(rng.uniform(1, 5)),
                                    center=tuple(center), velocity=tuple(-side * speed * normal)))
    timed = []
    while len(timed) < zones:
        c = start + rng.uniform(0.15, 0.85) * length * axis + rng.uniform(-20, 20) * normal
        r = rng.uniform(1.0, 3.0)
        if min(np.linalg.norm(c - start), np.linalg.norm(c - goal)) < r + 2:
            continue
        windows = []
        for _ in range(int(rng.integers(1, 3))):
            a = rng.uniform(0, 40)
            windows.append((a, a + rng.uniform(3, 15)))
        timed.append(TimedZone(Zone(hexagon(c, r)), tuple(sorted(windows))))
    return Dynamic(tuple(timed), tuple(threats))


def tracked_threats(rng: np.random.Generator, count: int) -> Dynamic:
    """Threats on 4-knot tracks within 8 m of a random point of paper-2d's field over the first
    60 s, every other one active over a random 20 s window (the piecewise kernels)."""
    threats = []
    for k in range(count):
        times = np.sort(rng.uniform(0, 60, 4))
        knots = rng.uniform(0, 100, 2) + rng.uniform(-8, 8, (4, 2))
        a = float(rng.uniform(0, 30))
        threats.append(MovingThreat(float(rng.uniform(1, 3)), float(rng.uniform(1, 5)),
                                    track=tuple((float(t), *map(float, q))
                                                for t, q in zip(times, knots, strict=True)),
                                    windows=((a, a + 20.0),) if k % 2 else ALWAYS))
    return Dynamic((), tuple(threats))


def throughput(repeats: int) -> dict[str, float]:
    """Paths per CPU second on paper-2d, static, with 50 moving threats + 50 timed zones, and
    with 50 threats on tracks."""
    base = load_scenario("paper-2d")
    rng = np.random.default_rng(0)
    start, goal = np.array(base.start), np.array(base.goal)
    busy = replace(base, speed=SPEED, dynamic=dynamic_field(rng, 50, 50, start, goal))
    tracked = replace(base, speed=SPEED, dynamic=tracked_threats(np.random.default_rng(0), 50))
    out = {}
    for name, scn in (("paper-2d static", base), ("paper-2d + 50 moving + 50 timed", busy),
                      ("paper-2d + 50 threats on 4-knot tracks", tracked)):
        problem = PathProblem(scn)
        X = np.random.default_rng(0).uniform(problem.lower, problem.upper,
                                             (POPULATION, problem.dims))
        problem(X)  # compile
        out[name] = median_rate(lambda p=problem, x=X: p(x), POPULATION, repeats)
    return out


def family_map(index: int) -> Scenario:
    """Map ``index`` of the family: paper-2d's disks, moving threats and timed zones; every
    third with a wall zone active at departure (a wait is the only way), every third + 1 with a
    wide zone across the direct line active during the whole flight (a detour)."""
    base = replace(load_scenario("paper-2d"), speed=SPEED, name=f"dynamic-{index}",
                   waypoints=10)
    rng = np.random.default_rng(1000 + index)
    start, goal = np.array(base.start), np.array(base.goal)
    dyn = dynamic_field(rng, 4, 4, start, goal)
    (x0, x1), (y0, y1) = base.area
    if index % 3 == 0:  # a wall across the area for the first seconds: wait at the start
        mid = (start + goal) / 2
        wall = ((x0 - 1, mid[1] - 3), (x1 + 1, mid[1] - 3), (x1 + 1, mid[1] + 3),
                (x0 - 1, mid[1] + 3))
        dyn = replace(dyn, zones=(*dyn.zones, TimedZone(Zone(oriented(wall)),
                                                        ((0.0, float(rng.uniform(15, 25))),))))
        return replace(base, dynamic=dyn, allow_wait=True)
    if index % 3 == 1:  # a zone on the static shortest route for the whole flight: detour
        route = scenario_geodesic_result(base).points
        arc = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(route, axis=0), axis=1))])
        at = rng.uniform(0.4, 0.6) * arc[-1]
        c = np.array([np.interp(at, arc, route[:, d]) for d in (0, 1)])
        dyn = replace(dyn, zones=(*dyn.zones, TimedZone(Zone(hexagon(c, 6.0)),
                                                        ((0.0, 1e4),))))
    return replace(base, dynamic=dyn)


def gap_map(index: int) -> Scenario:
    """Map ``index`` of the gap family (the timed-seed ablation's): a 1 km crossing with three
    static disks, a closure across the whole area for the whole flight but for one gap 30–80 m
    wide somewhere along it (only a detour through the gap is feasible: no waits), and two
    threats moving across the route."""
    rng = np.random.default_rng(2000 + index)
    disks = []
    while len(disks) < 3:
        c = rng.uniform([150, -450], [850, 450])
        r = float(rng.uniform(40, 80))
        if abs(c[0] - 500) > r + 120 and np.linalg.norm(c) > r + 50 and \
                np.linalg.norm(c - [1000, 0]) > r + 50:
            disks.append((c, r))
    x0 = float(rng.uniform(420, 480))
    centre, width = float(rng.uniform(-480, 480)), float(rng.uniform(30, 80))
    low, high = centre - width / 2, centre + width / 2
    lines = [f'name = "gap-{index}"', "start = [0, 0]", "goal = [1000, 0]",
             "area = [[-100, 1100], [-600, 600]]", "waypoints = 10", "departure = 0",
             "[vehicle]", "speed = 10"]
    for c, r in disks:
        lines += ["[[threat]]", f"center = [{c[0]:.3f}, {c[1]:.3f}]", f"radius = {r:.3f}",
                  "factor = 1"]
    for y0, y1 in ((-650.0, low), (high, 650.0)):
        lines += ["[[zone]]", f"polygon = [[{x0:.3f}, {y0:.3f}], [{x0 + 60:.3f}, {y0:.3f}],"
                  f" [{x0 + 60:.3f}, {y1:.3f}], [{x0:.3f}, {y1:.3f}]]", "active = [[0, 10000]]"]
    for _ in range(2):
        x = float(rng.uniform(250, 750))
        side = float(rng.choice([-1.0, 1.0]))
        speed = float(rng.uniform(2, 6))
        lines += ["[[threat]]", f"center = [{x:.3f}, {side * speed * x / 10:.3f}]",
                  f"velocity = [0, {-side * speed:.3f}]",
                  f"radius = {rng.uniform(20, 40):.3f}", "factor = 1"]
    from uavplan.model.scenario_file import parse_scenario_text

    return parse_scenario_text("\n".join(lines) + "\n", f"<generated gap-{index}>")


def flight_time(result) -> float | None:
    """Arrival time of a feasible plan's flown path (None when infeasible)."""
    if not result.feasible:
        return None
    return float(result.to_dict()["flown"]["times"][-1])


#: The --timed-seeds comparison: the default pipeline with the seed stage's time-aware
#: variants (planning.timed_seed) on and off, against the same best known flight times.
TIMED_SEED_ROWS = (("timed seeds on", {"timed_seeds": True}),
                   ("timed seeds off", {"timed_seeds": False}))


def family(maps: int, quick: bool,
           configs: tuple[tuple[str, dict], ...] = (("default", {}),)) -> dict[str, object]:
    """Success rate, median flight-time penalty and planning time (wall and CPU) over the
    family, per configuration of the default pipeline (plan() keyword arguments); the best
    known flight time per map is the shortest feasible of every configuration's plan and the
    longer independent search."""
    rows = []
    for i in range(maps):
        scn = family_map(i)
        mine = {}
        for name, kwargs in configs:
            t0, c0 = time.perf_counter(), time.process_time()
            result = plan(scn, seed=0, iterations=60, **kwargs)
            mine[name] = (flight_time(result), time.perf_counter() - t0,
                          time.process_time() - c0)
        best = [f for f, _, _ in mine.values() if f is not None]
        for seed in ((1,) if quick else (1, 2, 3)):
            other = flight_time(plan(scn, seed=seed, iterations=60 if quick else 200))
            if other is not None:
                best.append(other)
        for name, (flight, seconds, cpu) in mine.items():
            rows.append({"config": name, "map": scn.name, "kind": ("wait", "detour", "cross")[i % 3],
                         "feasible": flight is not None, "flight_s": flight,
                         "best_s": min(best) if best else None, "plan_s": seconds,
                         "cpu_s": cpu})
    return {"maps": maps, "configs": {name: summary([r for r in rows if r["config"] == name])
                                      for name, _ in configs}, "rows": rows}


def summary(rows: list[dict[str, object]]) -> dict[str, object]:
    """One configuration's success rate, flight-time penalties and planning times."""
    ok = [r for r in rows if r["feasible"] and r["best_s"]]
    penalty = [r["flight_s"] / r["best_s"] - 1 for r in ok]
    return {"success": sum(r["feasible"] for r in rows) / len(rows),
            "median_penalty": float(np.median(penalty)) if penalty else None,
            "max_penalty": float(np.max(penalty)) if penalty else None,
            "median_plan_s": float(np.median([r["plan_s"] for r in rows])),
            "median_cpu_s": float(np.median([r["cpu_s"] for r in rows]))}


def markdown(rates: dict[str, float], fam: dict[str, object] | None) -> str:
    """The results as markdown tables."""
    lines = ["## Throughput (N = 90, D = 20, PathProblem(scenario)(X), one core)", "",
             "| scenario | paths/s |", "|---|---:|"]
    lines += [f"| {name} | {rate:,.0f} |" for name, rate in rates.items()]
    if fam is not None:
        lines += ["", f"## Family of {fam['maps']} dynamic maps", ""]
        for name, c in fam["configs"].items():
            lines.append(f"{name}: success {c['success']:.0%}; median flight-time penalty"
                         f" against the best known {_pct(c['median_penalty'])} (max"
                         f" {_pct(c['max_penalty'])}); median planning time"
                         f" {c['median_plan_s']:.2f} s wall, {c['median_cpu_s']:.2f} s CPU")
        lines += ["", "| config | map | kind | feasible | flight s | best known s | planning s"
                  " | CPU s |", "|---|---|---|---|---:|---:|---:|---:|"]
        for r in fam["rows"]:
            lines.append(f"| {r['config']} | {r['map']} | {r['kind']} | {r['feasible']} |"
                         f" {_num(r['flight_s'])} | {_num(r['best_s'])} | {r['plan_s']:.2f} |"
                         f" {r['cpu_s']:.2f} |")
    return "\n".join(lines) + "\n"


def _pct(value: float | None) -> str:
    return "-" if value is None else f"{100 * value:.2f} %"


def _num(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}"


def main() -> None:
    """Measure and write bench/results/time.md."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats and maps")
    parser.add_argument("--maps", type=int, default=30)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--skip-family", action="store_true", help="throughput only")
    parser.add_argument("--skip-throughput", action="store_true", help="the family only")
    parser.add_argument("--timed-seeds", action="store_true", help="the family with the seed"
                        " stage's time-aware variants on and off (planning.timed_seed)")
    args = parser.parse_args()
    setup_process()
    rates = {} if args.skip_throughput else throughput(3 if args.quick else args.repeats)
    fam = None
    if not args.skip_family:
        fam = family(min(args.maps, 6) if args.quick else args.maps, args.quick,
                     TIMED_SEED_ROWS if args.timed_seeds else (("default", {}),))
    write_result("time-timed-seeds" if args.timed_seeds else "time", markdown(rates, fam))


if __name__ == "__main__":
    main()
