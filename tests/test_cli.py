"""The command line as users meet it: info, evaluate, plan (JSON layout, files, exit codes).

The commands run in this process (helpers.run_main); what only a real process shows (its exit
code and everything on its stderr) is checked by launching `python -m uavplan` a few times.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers import assert_user_error, run_cli, run_main, warnings_of

from uavplan import __version__
from uavplan.model.cost import VIOLATION_KINDS, CostModel
from uavplan.model.scenario_file import load_scenario
from uavplan.planning.smoothing import smooth_path

PLAN_KEYS = {"scenario", "scenario_file", "algorithm", "seed", "population", "iterations",
             "waypoints", "evaluations", "time_s", "cpu_s", "time_to_target_s", "reference_cost",
             "feasible", "metrics", "polyline_feasible", "notes", "cost", "objective",
             "violations", "path_length", "path", "smoothed", "flown", "stages", "history",
             "history_time", "params"}
STAGE_KEYS = {"name", "evaluations", "field_steps", "cpu_s", "evaluations_equivalent", "note"}
#: The bare search: no seed, band or polish stage (what compares with a direct optimizer run).
BARE = ("--no-seed", "--no-band", "--no-polish")

e2e = pytest.mark.e2e


@e2e
def test_version():
    proc = run_main("--version")
    assert proc.returncode == 0 and __version__ in proc.stdout


@e2e
def test_a_real_process_exits_with_the_documented_codes():
    """`python -m uavplan`: 0 on success, 2 with exactly one stderr line on bad input, 3 when
    no feasible path was found (stdout still the JSON of the best path)."""
    proc = run_cli("--version")
    assert proc.returncode == 0 and __version__ in proc.stdout and proc.stderr == ""
    assert_user_error(run_cli("plan", "paper-2d", "--bogus"), "--bogus")
    assert_user_error(run_cli("info", "paper-2e"), "paper-2e", "did you mean 'paper-2d'")
    proc = run_cli("plan", "paper-2d", "--algorithm", "ba", "--iterations", "1",
                   "--population", "5", *BARE, "--no-smooth", "--json")
    assert proc.returncode == 3 and warnings_of(proc.stderr) == ""
    out = json.loads(proc.stdout)
    assert out["feasible"] is out["flown"]["feasible"] is False


@e2e
def test_info_reports_the_exact_geodesic():
    proc = run_main("info", "paper-2d", "--json")
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout)
    assert info["dimension"] == 2 and info["threats"] == 10
    assert round(info["geodesic_length"], 3) == 132.318
    assert info["straight_length"] == pytest.approx(np.hypot(80, 100))
    info3 = json.loads(run_main("info", "paper-3d", "--json").stdout)
    assert info3["geodesic_length"] is None and info3["dimension"] == 3


def write_csv(path, rows, header="x,y"):
    path.write_text(header + "\n" + "\n".join(",".join(map(str, r)) for r in rows) + "\n")
    return path


@e2e
def test_evaluate_scores_a_path_file(tmp_path):
    f = write_csv(tmp_path / "p.csv", [(0, 0), (40, 20), (70, 40), (80, 100)])
    proc = run_main("evaluate", "paper-2d", "--path", f, "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    expect = CostModel(load_scenario("paper-2d")).evaluate(
        np.array([[[0, 0], [40, 20], [70, 40], [80, 100]]], dtype=float)).row(0)
    assert out["cost"] == pytest.approx(expect["cost"])
    assert set(out["violations"]) == set(VIOLATION_KINDS)
    assert out["feasible"] is expect["feasible"]
    human = run_main("evaluate", "paper-2d", "--path", f)
    assert human.returncode == 0 and "cost J" in human.stdout


@e2e
def test_evaluate_smooth_reports_method(tmp_path):
    plan = json.loads(run_main("plan", "paper-2d", "--json", "--no-smooth").stdout)
    f = write_csv(tmp_path / "best.csv", plan["path"])
    out = json.loads(run_main("evaluate", "paper-2d", "--path", f, "--json",
                              "--smooth").stdout)
    assert out["feasible"] is True
    assert out["smoothed"]["feasible"] is True
    assert out["smoothed"]["method"].startswith("bspline")
    assert out["smoothed"]["length"] <= out["path_length"] + 1e-9  # corner cutting shortens


@pytest.mark.parametrize("rows, header, fragment", [
    ([(1, 0), (80, 100)], "x,y", "first row"),
    ([(0, 0), (80, 99)], "x,y", "last row"),
    ([(0, 0)], "x,y", "at least 2 rows"),
    ([(0, 0, 1), (80, 100, 1)], "x,y,z", "header"),
    ([(0, "a"), (80, 100)], "x,y", "not a number"),
])
@e2e
def test_evaluate_rejects_bad_path_files(tmp_path, rows, header, fragment):
    f = write_csv(tmp_path / "bad.csv", rows, header)
    assert_user_error(run_main("evaluate", "paper-2d", "--path", f), str(f), fragment)


@e2e
def test_evaluate_missing_file():
    assert_user_error(run_main("evaluate", "paper-2d", "--path", "/nonexistent.csv"),
                      "/nonexistent.csv")


@e2e
def test_plan_json_layout_and_files(tmp_path):
    proc = run_main("plan", "paper-2d", "--json", "--out", tmp_path, "--seed", "3")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert PLAN_KEYS <= set(out) and "convergence_time_s" not in out
    assert (out["algorithm"], out["seed"], out["population"], out["iterations"],
            out["waypoints"]) == ("cpfiba+seed+polish", 3, 90, 30, 20)
    # the variant and its field (the band stage may add the field mode it used)
    assert {k: out["params"][k] for k in ("variant", "guidance_mode")} == {
        "variant": "improved", "guidance_mode": "jacobi"}
    assert out["scenario_file"] == str(load_scenario("paper-2d").source)
    assert out["reference_cost"] == load_scenario("paper-2d").reference_cost
    # the search's history: the initial batch and 30 iterations
    assert len(out["history_time"]) == 31 and np.all(np.diff(out["history_time"]) >= 0)
    assert len(out["history"]) == 31
    assert np.all(np.diff(out["history"]) <= 0)  # best-so-far never gets worse
    stages = out["stages"]
    assert [s["name"] for s in stages] == ["seed", "search", "polish", "smooth"]
    assert all(set(s) == STAGE_KEYS and s["cpu_s"] >= 0 for s in stages)
    by_name = {s["name"]: s for s in stages}
    assert by_name["search"]["evaluations"] == 90 * 31
    assert out["evaluations"] == sum(s["evaluations"] for s in stages)
    assert 0 <= out["cpu_s"] and 0 <= out["time_s"]
    assert set(out["time_to_target_s"]) == {"1%", "0.1%"}
    one, tenth = out["time_to_target_s"]["1%"], out["time_to_target_s"]["0.1%"]
    assert one is not None and 0 <= one <= out["cpu_s"]  # the pipeline reaches 1 % here
    assert tenth is None or one <= tenth <= out["cpu_s"]
    assert len(out["path"]) == 22 and out["path"][0] == [0.0, 0.0]
    assert set(out["smoothed"]) >= {"points", "length", "feasible", "method"}
    flown = out["flown"]
    assert flown["source"] in ("taut", "smoothed", "polyline")
    assert out["feasible"] is flown["feasible"] and out["polyline_feasible"] is True
    assert flown["points"][0] == [0.0, 0.0] and flown["points"][-1] == [80.0, 100.0]
    assert out["objective"] == pytest.approx(out["cost"]["total"])  # feasible: J + ρ·V = J
    saved = json.loads((tmp_path / "plan.json").read_text())
    assert saved["path"] == out["path"] and saved["cost"] == out["cost"]
    # path.csv is what `evaluate` reads, and scores the same.
    again = json.loads(run_main("evaluate", "paper-2d", "--path", tmp_path / "path.csv",
                               "--json").stdout)
    assert again["cost"]["total"] == pytest.approx(out["cost"]["total"], rel=1e-12)
    assert (tmp_path / "smoothed.csv").read_text().startswith("x,y\n")
    assert (tmp_path / "plan.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@e2e
def test_plan_is_reproducible_from_the_seed():
    """The default pipeline: the same seed, the same plan bit for bit. Another seed gives
    another bare search; with the default stages the plan may well be the same for every seed
    (here the seed routes, which use no random numbers, are best from the first batch on)."""
    args = ("plan", "paper-3d", "--json", "--iterations", "5")
    a = json.loads(run_main(*args).stdout)
    b = json.loads(run_main(*args).stdout)
    assert a["path"] == b["path"] and a["history"] == b["history"]
    assert a["flown"]["points"] == b["flown"]["points"]
    assert [(s["name"], s["evaluations"]) for s in a["stages"]] == [
        (s["name"], s["evaluations"]) for s in b["stages"]]
    bare = [json.loads(run_main(*args, *BARE, "--seed", seed).stdout)["path"]
            for seed in ("0", "1")]
    assert bare[0] != bare[1]


@e2e
def test_plan_exit_3_when_infeasible():
    """Exit 3 means the flown path is infeasible: the bare search's polyline flown as it is."""
    proc = run_main("plan", "paper-2d", "--algorithm", "ba", "--iterations", "1",
                    "--population", "5", *BARE, "--no-smooth", "--json")
    assert proc.returncode == 3
    out = json.loads(proc.stdout)
    assert out["feasible"] is False and out["violations"]["no_fly"] > 0
    assert out["flown"]["source"] == "polyline" and out["flown"]["feasible"] is False
    assert out["flown"]["points"] == out["path"] and out["polyline_feasible"] is False


@e2e
def test_plan_exit_code_follows_the_flown_path_not_the_polyline():
    """The same infeasible polyline with smoothing on: the taut path of its class is flown,
    feasible, so the plan succeeds (exit 0) and says the polyline is not."""
    proc = run_main("plan", "paper-2d", "--algorithm", "ba", "--iterations", "1",
                    "--population", "5", *BARE, "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["polyline_feasible"] is False and out["violations"]["no_fly"] > 0
    assert out["feasible"] is True and out["flown"]["feasible"] is True
    assert out["flown"]["source"] == "taut"
    assert all(v == 0 for v in out["flown"]["violations"].values())


@pytest.mark.parametrize("args, fragment", [
    (["--algorithm", "pso"], "--algorithm"),
    (["--population", "0"], "--population"),
    (["--iterations", "x"], "--iterations"),
    (["--bogus"], "--bogus"),
])
@e2e
def test_plan_rejects_bad_flags(args, fragment):
    assert_user_error(run_main("plan", "paper-2d", *args), fragment)


def test_smoothing_keeps_feasibility_or_falls_back():
    from uavplan.planning.planner import plan

    scn = load_scenario("paper-2d")
    model = CostModel(scn)
    poly = plan(scn, seed=1, smooth=False).path
    assert model.evaluate(poly[None]).feasible[0]
    s = smooth_path(model, poly)
    assert s.feasible and model.evaluate(s.points[None]).feasible[0]
    assert s.method == "bspline" or s.method.startswith("bspline-reduced")
    assert np.allclose(s.points[0], poly[0]) and np.allclose(s.points[-1], poly[-1])
    assert len(s.points) > 5 * len(poly)  # densely resampled
    # An infeasible polyline is reported as such, not hidden.
    bad = np.array([[0, 0], [50, 55], [80, 100]], dtype=float)
    result = smooth_path(model, bad)
    assert not result.feasible and result.method == "polyline"
