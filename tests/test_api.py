"""The Python API a notebook user calls: the same results as the command line."""

from __future__ import annotations

import json
import stat

import numpy as np
import pytest
from helpers import run_main

import uavplan
from uavplan.experiment.records import RunRecord
from uavplan.planning.stages import Stages


@pytest.mark.e2e
def test_plan_api_matches_cli():
    """Both run the default pipeline (seed, band, search, polish) and name it in the label."""
    plan = uavplan.plan("paper-2d", seed=5)
    proc = run_main("plan", "paper-2d", "--seed", "5", "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    mine = plan.to_dict()
    assert mine["path"] == out["path"]
    assert mine["flown"]["points"] == out["flown"]["points"]
    assert [s["name"] for s in mine["stages"]] == [s["name"] for s in out["stages"]] == [
        "seed", "search", "polish", "smooth"]
    assert plan.evaluations == out["evaluations"]
    assert plan.feasible is out["feasible"] is out["flown"]["feasible"]
    assert plan.algorithm == out["algorithm"] == "cpfiba+seed+polish"


def test_bare_stages_api_run_the_search_alone():
    """stages=Stages(): the bare search, the label without stages."""
    plan = uavplan.plan("paper-2d", seed=5, population=10, iterations=2, stages=Stages())
    assert plan.algorithm == "cpfiba"
    assert [s.name for s in plan.stages] == ["search", "smooth"]
    assert plan.evaluations == 10 * 3


def test_problem_and_evaluate_api():
    scn = uavplan.load_scenario("paper-3d")
    problem = uavplan.PathProblem(scn)
    X = np.random.default_rng(0).uniform(problem.lower, problem.upper, (7, problem.dims))
    J = problem(X)
    ev = uavplan.evaluate(scn, problem.decode(X))
    np.testing.assert_array_equal(J, ev.objective)
    assert J.shape == (7,) and np.all(ev.objective >= ev.total)
    # by name too, and one path (P, dim) as a batch of one
    one = uavplan.evaluate("paper-3d", problem.decode(X)[3])
    assert one.objective.shape == (1,) and one.objective[0] == J[3]


def test_lazy_names_of_the_package():
    from uavplan.model.problem import PathProblem
    from uavplan.model.scenario import Scenario
    from uavplan.planning.planner import Plan

    assert (uavplan.PathProblem, uavplan.Plan, uavplan.Scenario) == (PathProblem, Plan, Scenario)
    with pytest.raises(AttributeError):
        uavplan.NoSuchThing  # noqa: B018


def test_compare_api_writes_outputs(tmp_path):
    records = uavplan.compare("paper-2d", tmp_path, algorithms=("ba", "cpfiba"), runs=2,
                              population=10, iterations=2)
    assert all(isinstance(r, RunRecord) for r in records)
    assert sorted((r.algorithm, r.seed) for r in records) == [
        ("ba", 0), ("ba", 1), ("cpfiba", 0), ("cpfiba", 1)]
    assert all(r.evaluations == 10 * 3 for r in records)
    assert (tmp_path / "summary.md").exists()


@pytest.mark.e2e
def test_plan_report_flag_writes_a_readable_page(tmp_path):
    proc = run_main("plan", "paper-2d", "--out", tmp_path, "--report", "--iterations", "3")
    assert proc.returncode in (0, 3), proc.stderr
    page = tmp_path / "report.html"
    assert page.stat().st_size > 100_000 and "plotly" in page.read_text()[:200_000].lower()
    assert page.stat().st_mode & stat.S_IROTH  # not left at mkstemp's 0600
