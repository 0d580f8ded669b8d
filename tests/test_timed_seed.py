"""The seed stage's time-aware variants (planning.timed_seed): a seed that a timed zone or a
moving threat blocks gets a variant that goes around what it meets, clear in time by the cost
model's exact checks; static scenarios keep their seeds."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from helpers import run_cli

from uavplan.model.problem import PathProblem
from uavplan.model.scenario_file import load_scenario, parse_scenario_text
from uavplan.planning.planner import plan
from uavplan.planning.seed import seed_routes
from uavplan.planning.timed_seed import _Blockers, with_timed_variants

#: A square on the direct route, closed for the whole flight (about 100 s at 10 m/s), and a
#: disk that crosses the route northward at the moment the UAV passes x = 800.
TEXT = """
name = "timed-seed"
start = [0, 0]
goal = [1000, 0]
area = [[-100, 1100], [-600, 600]]
waypoints = 8
departure = 0
[vehicle]
speed = 10
[[zone]]
name = "closure"
polygon = [[400, -100], [500, -100], [500, 100], [400, 100]]
active = [[0, 1000]]
{threat}
"""
THREAT = "[[threat]]\ncenter = [800, -320]\nvelocity = [0, 4]\nradius = 40\nfactor = 1\n"


def scenario(threat: bool = False):
    """The closure scenario, with the crossing threat when asked."""
    return parse_scenario_text(TEXT.format(threat=THREAT if threat else ""), "timed-seed.toml")


def test_a_seed_through_a_closed_zone_gets_a_variant_around_it() -> None:
    problem = PathProblem(scenario())
    seeds = seed_routes(problem)
    blockers = _Blockers(problem)
    assert blockers.depth(seeds.routes[0]) > 1.0  # the static geodesic flies into the closure
    timed = with_timed_variants(problem, seeds)
    assert "timed 1" in timed.labels and len(timed.X) == len(seeds.X) + 1
    k = timed.labels.index("timed 1")
    assert k < timed.promising  # refined like the seeds worth refining
    assert blockers.depth(timed.routes[k]) == 0.0  # exact: clear of the closure in time
    assert np.allclose(timed.X[k], timed.X[k].clip(problem.lower, problem.upper))


def test_a_moving_threat_on_the_way_is_gone_around_where_it_then_is() -> None:
    problem = PathProblem(scenario(threat=True))
    seeds = seed_routes(problem)
    blockers = _Blockers(problem)
    zones, disks = blockers.met(seeds.routes[0])
    assert zones == {0} and set(disks) == {0}
    centre, radius = disks[0]
    # it crosses y = 0 at t = 80 s, when the UAV at 10 m/s is at x = 800
    assert np.allclose(centre, [800.0, 0.0], atol=15.0) and radius > 40.0
    timed = with_timed_variants(problem, seeds)
    k = timed.labels.index("timed 1")
    assert blockers.depth(timed.routes[k]) < blockers.depth(seeds.routes[0])


def test_static_scenarios_keep_their_seeds() -> None:
    problem = PathProblem(load_scenario("paper-2d"))
    seeds = seed_routes(problem)
    assert with_timed_variants(problem, seeds) is seeds


def test_plan_reports_the_variant_and_can_go_without(tmp_path: Path) -> None:
    toml = tmp_path / "timed-seed.toml"
    toml.write_text(TEXT.format(threat=""))
    r = run_cli("plan", str(toml), "--iterations", "10", "--out", str(tmp_path / "o"))
    assert r.returncode == 0, r.stderr
    out = json.loads((tmp_path / "o" / "plan.json").read_text())
    assert out["feasible"] and "timed 1" in out["stages"][0]["note"]
    without = plan(scenario(), iterations=10, timed_seeds=False)
    assert "timed" not in without.stages[0].note
