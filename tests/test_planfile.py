"""plan.json back into a Plan: nothing recorded about feasibility or cost is trusted."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from uavplan.errors import UserError
from uavplan.model.cost import CostModel
from uavplan.model.scenario_file import builtin_path
from uavplan.planning.planfile import read_plan, read_plan_json, scenario_of_plan
from uavplan.planning.planner import Plan, plan
from uavplan.planning.stages import Stages


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> tuple[Plan, dict]:
    p = plan("paper-2d", algorithm="cpfiba", seed=2, population=20, iterations=5)
    return p, json.loads(json.dumps(p.to_dict()))


def write(folder: Path, data: dict) -> Path:
    path = folder / "plan.json"
    path.write_text(json.dumps(data))
    return path


def test_a_plan_reads_back_as_it_was(tmp_path: Path, saved) -> None:
    p, data = saved
    back = read_plan(write(tmp_path, data))
    assert isinstance(back, Plan) and back.x is None
    assert (back.algorithm, back.seed, back.population, back.iterations, back.evaluations) == (
        p.algorithm, p.seed, p.population, p.iterations, p.evaluations)
    np.testing.assert_array_equal(back.path, p.path)
    np.testing.assert_array_equal(back.smoothed.points, p.smoothed.points)
    np.testing.assert_array_equal(back.history, p.history)
    assert back.evaluation.row(0) == p.evaluation.row(0)
    assert (back.smoothed.method, back.smoothed.feasible) == (p.smoothed.method, p.smoothed.feasible)
    assert back.time_s == p.time_s
    # everything the file records apart from the pipeline's own record (flown path, stages,
    # CPU times: test_the_pipeline_record_reads_back) reads back as it was
    pipeline = {"flown", "stages", "cpu_s", "time_to_target_s"}
    assert ({k: v for k, v in back.to_dict().items() if k not in pipeline}
            == {k: v for k, v in p.to_dict().items() if k not in pipeline})


def test_the_pipeline_record_reads_back(tmp_path: Path) -> None:
    """The flown path decides plan.feasible; read back, it must still (here the bare search's
    polyline cuts a threat and the taut path of its class, which is flown, does not)."""
    p = plan("paper-2d", algorithm="ba", seed=0, population=5, iterations=1, stages=Stages())
    assert p.feasible and not p.polyline_feasible and p.flown.source == "taut"
    back = read_plan(write(tmp_path, json.loads(json.dumps(p.to_dict()))))
    assert back.feasible is p.feasible
    assert back.flown is not None and back.flown.source == p.flown.source
    np.testing.assert_array_equal(back.flown.points, p.flown.points)
    assert back.stages == p.stages and back.cpu_s == p.cpu_s
    assert back.time_to_target() == p.time_to_target()
    assert back.to_dict() == p.to_dict()


def test_recorded_feasibility_and_cost_are_not_trusted(tmp_path: Path, saved) -> None:
    """An edited plan.json whose path now cuts a threat reads back infeasible, whatever it says."""
    p, data = saved
    edited = json.loads(json.dumps(data))
    edited["path"][10] = [50.0, 55.0]  # the centre of threat 4
    edited["smoothed"]["points"][40] = [50.0, 55.0]
    edited["flown"]["points"][len(edited["flown"]["points"]) // 2] = [50.0, 55.0]
    edited["cost"] = {"total": 1.0, "length": 1.0, "threat": 0.0, "fuel": 1.0}
    back = read_plan(write(tmp_path, edited))
    assert edited["feasible"] is True and back.feasible is False
    assert back.evaluation.violations["no_fly"][0] > 0 and back.smoothed.feasible is False
    model = CostModel(p.scenario)
    assert back.evaluation.total[0] == model.evaluate(np.array(edited["path"])).total[0]


def test_the_scenario_file_recorded_is_used_and_may_be_relative(tmp_path: Path, saved) -> None:
    _, data = saved
    text = builtin_path("paper-2d").read_text().replace('name = "paper-2d"', 'name = "mine"')
    (tmp_path / "mine.toml").write_text(text)
    relative = {**data, "scenario_file": "mine.toml"}
    assert scenario_of_plan(relative, tmp_path / "plan.json").name == "mine"
    assert read_plan(write(tmp_path, relative)).scenario.name == "mine"
    gone = {**data, "scenario_file": str(tmp_path / "gone.toml")}
    assert scenario_of_plan(gone, tmp_path / "plan.json").name == "paper-2d"  # the built-in


@pytest.mark.parametrize("change, message", [
    (lambda d: d.pop("path"), "path: missing"),
    (lambda d: d.pop("smoothed"), "smoothed: missing"),
    (lambda d: d.update(path=[[0, 0, 0], [80, 100, 0]]), "path: expected a list of at least 2"
                                                          " points of 2 coordinates"),
    (lambda d: d.update(path=[[1, 0], [80, 100]]), "path: does not begin at the scenario's"
                                                   " start"),
    (lambda d: d["smoothed"].update(points=[[0, 0], [80, 99]]), "smoothed.points: does not end"),
    (lambda d: d.update(path=[[0, 0], [float("nan"), 1], [80, 100]]), "path: coordinates must"
                                                                       " be finite"),
    (lambda d: d.update(history=["a"]), "history: must be a list of numbers"),
    (lambda d: d.update(seed="x"), "seed: must be a finite number"),
    (lambda d: d.update(scenario_file=3), "scenario_file: must be a string"),
    (lambda d: d.update(smoothed=[1, 2]), "smoothed: must be an object with 'points'"),
])
def test_bad_plan_files_are_user_errors(tmp_path: Path, saved, change, message: str) -> None:
    _, data = saved
    bad = json.loads(json.dumps(data))
    change(bad)
    with pytest.raises(UserError, match="plan.json: " + re.escape(message)):
        read_plan(write(tmp_path, bad))


def test_unreadable_plan_files(tmp_path: Path) -> None:
    (tmp_path / "list.json").write_text("[1, 2]")
    with pytest.raises(UserError, match="expected a JSON object"):
        read_plan_json(tmp_path / "list.json")
    with pytest.raises(UserError, match="cannot read plan"):
        read_plan_json(tmp_path / "missing.json")
    with pytest.raises(UserError, match="is a folder, not a plan"):
        read_plan_json(tmp_path)
