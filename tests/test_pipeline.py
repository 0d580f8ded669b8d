"""The planning pipeline: seed → band → search → polish → smooth → flown path, each stage
switchable, named in the label and accounted for (evaluations, field steps, CPU time)."""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import numpy as np
import pytest
from helpers import assert_user_error, run_main

from uavplan.errors import UserError
from uavplan.model.problem import PathProblem
from uavplan.model.scenario_file import builtin_path, load_scenario
from uavplan.model.shortest import scenario_geodesic
from uavplan.optimize import Termination, make_optimizer, parse_label
from uavplan.planning.planner import PROBE_SHARES, plan
from uavplan.planning.stages import STAGE_NAMES, PlanMethod, Stages, parse_method

e2e = pytest.mark.e2e
SMALL = {"population": 10, "iterations": 2}
DEFAULT_STAGES = ["seed", "search", "polish", "smooth"]
BARE = ("--no-seed", "--no-band", "--no-polish")
STAGE_KEYS = {"name", "evaluations", "field_steps", "cpu_s", "evaluations_equivalent", "note"}


def stage(p, name: str):
    """The plan's report of one stage."""
    (found,) = [s for s in p.stages if s.name == name]
    return found


# ---- the stages run and are reported ---------------------------------------------------------

@pytest.mark.parametrize("name", ["paper-2d", "paper-3d"])
def test_the_default_stages_run_and_are_reported(name: str) -> None:
    p = plan(name, seed=1, **SMALL)
    assert p.algorithm == "cpfiba+seed+polish"
    assert [s.name for s in p.stages] == DEFAULT_STAGES
    banded = plan(name, algorithm="cpfiba+seed+band+polish", seed=1, **SMALL)
    assert [s.name for s in banded.stages] == ["seed", "band", "search", "polish", "smooth"]
    for s in p.stages:
        assert isinstance(s.evaluations, int) and s.evaluations >= 0
        assert isinstance(s.field_steps, int) and s.field_steps >= 0
        assert s.cpu_s >= 0 and (s.equivalent is None or s.equivalent >= 0)
    # every evaluation of every stage, and nothing else, is in the plan's count
    assert p.evaluations == sum(s.evaluations for s in p.stages)
    search = stage(p, "search")
    assert search.evaluations == 10 * 3  # the initial batch and two iterations
    if search.equivalent is not None:  # the search's time in its own evaluations: itself
        assert search.equivalent == pytest.approx(search.evaluations, rel=1e-9)
    # the seed routes and the band are geometry: no evaluations, the band's field steps counted
    assert stage(p, "seed").evaluations == stage(banded, "band").evaluations == 0
    assert stage(banded, "band").field_steps > 0
    assert stage(p, "polish").evaluations > 0
    assert stage(p, "seed").note and stage(p, "smooth").note == f"flown: {p.flown.source}"
    assert 0 <= sum(s.cpu_s for s in p.stages) <= p.cpu_s + 1e-9
    out = json.loads(json.dumps(p.to_dict()))
    assert [s["name"] for s in out["stages"]] == DEFAULT_STAGES
    assert all(set(s) == STAGE_KEYS for s in out["stages"])
    assert out["stages"] == [s.to_dict() for s in p.stages]
    assert out["feasible"] is p.feasible is p.flown.feasible
    assert out["polyline_feasible"] is p.polyline_feasible


def test_a_label_with_stages_runs_exactly_those_stages() -> None:
    for label, names in (("ba+seed", ["seed", "search", "smooth"]),
                         ("cpfiba+polish", ["search", "polish", "smooth"]),
                         ("DEBA+Band", ["band", "search", "smooth"]),
                         ("cpfiba:paper+polish+seed", ["seed", "search", "polish", "smooth"])):
        p = plan("paper-2d", algorithm=label, **SMALL)
        assert [s.name for s in p.stages] == names, label
        assert p.algorithm == parse_method(label).label
    # stages= replaces the label's, and the bare search is named by the bare label
    p = plan("paper-2d", algorithm="ba+seed+polish", stages=Stages(band=True), **SMALL)
    assert p.algorithm == "ba+band" and [s.name for s in p.stages] == ["band", "search", "smooth"]
    bare = plan("paper-2d", algorithm="cpfiba:paper", stages=Stages(), **SMALL)
    assert bare.algorithm == "cpfiba:paper" and [s.name for s in bare.stages] == [
        "search", "smooth"]


# ---- labels -----------------------------------------------------------------------------------

@pytest.mark.parametrize("label, canonical, stages", [
    ("cpfiba", "cpfiba", Stages()),
    ("CPFIBA+Seed", "cpfiba+seed", Stages(seed=True)),
    (" ba+polish+seed ", "ba+seed+polish", Stages(seed=True, polish=True)),  # pipeline order
    ("cpfiba:PAPER+band+polish+seed", "cpfiba:paper+seed+band+polish",
     Stages(seed=True, band=True, polish=True)),
    ("Seed+Polish", "seed+polish", Stages(seed=True, polish=True, search=False)),
    ("deba+band", "deba+band", Stages(band=True)),
])
def test_labels_with_stages_parse_and_round_trip(label: str, canonical: str,
                                                 stages: Stages) -> None:
    method = parse_method(label)
    assert isinstance(method, PlanMethod)
    assert method.stages == stages and method.label == canonical
    if stages.search:
        assert method.search == parse_label(label.split("+")[0])
    again = parse_method(method.label)
    assert again == method and again.label == canonical
    assert canonical.endswith(stages.suffix[1:]) and (stages.suffix == "") == (stages == Stages())


def test_stages_default_suffix_and_without() -> None:
    assert STAGE_NAMES == ("seed", "band", "polish")
    assert Stages.default() == Stages(seed=True, polish=True)
    assert Stages.default().suffix == "+seed+polish" and Stages().suffix == ""
    assert Stages.default().without("polish") == Stages(seed=True)
    assert Stages.default().without("seed", "band", "polish") == Stages()
    assert parse_method("ba+seed", Stages(polish=True)).label == "ba+polish"


@pytest.mark.parametrize("label, fragment", [
    ("cpfiba+wild", "unknown stage(s) wild"),
    ("ba+seed+smooth", "unknown stage(s) smooth"),
    ("cpfiba+seed+SEED", "a stage is named twice"),
    ("cpfiba+", "unknown stage(s)"),
])
def test_bad_stage_names_are_user_errors(label: str, fragment: str) -> None:
    with pytest.raises(UserError) as err:
        parse_method(label)
    assert fragment in str(err.value) and "\n" not in str(err.value)
    with pytest.raises(UserError, match="stage"):
        plan("paper-2d", algorithm=label, **SMALL)


@e2e
def test_unknown_stage_names_are_one_line_errors_on_the_command_line(tmp_path: Path) -> None:
    assert_user_error(run_main("plan", "paper-2d", "-a", "cpfiba+wild"), "--algorithm",
                      "unknown stage(s) wild", "seed, band, polish")
    assert_user_error(run_main("plan", "paper-2d", "-a", "ba+polish+polish"), "--algorithm",
                      "named twice")
    assert_user_error(run_main("compare", "paper-2d", "--algorithms", "ba,deba+nope", "--out",
                               tmp_path / "c"), "--algorithms", "unknown stage(s) nope")
    assert not (tmp_path / "c").exists()
    assert_user_error(run_main("plan", "paper-2d", "--max-evals", "0"), "--max-evals")
    assert_user_error(run_main("plan", "paper-2d", "--time-limit", "0"), "--time-limit")
    assert_user_error(run_main("plan", "paper-2d", "--population", "20", "--max-evals", "5"),
                      "max_evals=5 is smaller than the first batch")


# ---- the command line's stage flags ---------------------------------------------------------

def cli_plan(*args: str) -> dict:
    proc = run_main("plan", "paper-2d", "--population", "10", "--iterations", "2", "--json",
                    *args)
    assert proc.returncode in (0, 3), proc.stderr
    return json.loads(proc.stdout)


@e2e
def test_no_stage_flags_remove_their_stages_from_the_report() -> None:
    assert [s["name"] for s in cli_plan()["stages"]] == DEFAULT_STAGES
    out = cli_plan("--no-polish")
    assert out["algorithm"] == "cpfiba+seed"
    assert [s["name"] for s in out["stages"]] == ["seed", "search", "smooth"]
    out = cli_plan("-a", "cpfiba+seed+band+polish", "--no-polish")
    assert out["algorithm"] == "cpfiba+seed+band"
    assert [s["name"] for s in out["stages"]] == ["seed", "band", "search", "smooth"]
    out = cli_plan("--no-seed", "--no-band")
    assert out["algorithm"] == "cpfiba+polish"
    assert [s["name"] for s in out["stages"]] == ["search", "polish", "smooth"]
    out = cli_plan(*BARE)
    assert out["algorithm"] == "cpfiba" and [s["name"] for s in out["stages"]] == [
        "search", "smooth"]
    assert out["evaluations"] == 10 * 3


@e2e
def test_a_label_with_stages_on_the_command_line() -> None:
    out = cli_plan("-a", "BA+seed")
    assert out["algorithm"] == "ba+seed"
    assert [s["name"] for s in out["stages"]] == ["seed", "search", "smooth"]
    assert cli_plan("-a", "ba+seed+polish", "--no-polish")["algorithm"] == "ba+seed"
    mine = plan("paper-2d", algorithm="ba+seed", **SMALL)
    assert out["path"] == mine.path.tolist() and out["evaluations"] == mine.evaluations


# ---- the bare search is the optimizer itself ----------------------------------------------

def direct(name: str, label: str, seed: int, population: int, iterations: int):
    """The registered optimizer run by hand on the scenario's problem, with the field of the
    label's variant (as the planner builds it; CPFIBA's default variant uses "jacobi", not
    the problem's default "band")."""
    problem = PathProblem(load_scenario(name), guidance_mode=parse_label(label).variant.guidance)
    result = make_optimizer(label, population=population).run(
        problem, Termination(max_iter=iterations), np.random.default_rng(seed))
    return problem, result


@pytest.mark.parametrize("name", ["paper-2d", "paper-3d"])
@pytest.mark.parametrize("label", ["ba", "deba", "cpfiba", "cpfiba:paper"])
def test_a_bare_stage_plan_equals_the_direct_optimizer_run(name: str, label: str) -> None:
    p = plan(name, algorithm=label, seed=4, population=12, iterations=3, stages=Stages())
    problem, result = direct(name, label, 4, 12, 3)
    assert p.algorithm == label
    np.testing.assert_array_equal(p.x, result.x)
    np.testing.assert_array_equal(p.path, problem.decode(result.x[None])[0])
    np.testing.assert_array_equal(p.history, result.history)
    assert p.evaluations == result.nfev == 12 * 4
    assert float(p.evaluation.objective[0]) == float(result.fun)


@e2e
def test_the_bare_command_line_plan_equals_the_direct_run() -> None:
    out = cli_plan("-a", "cpfiba", "--seed", "2", *BARE)
    problem, result = direct("paper-2d", "cpfiba", 2, 10, 2)
    assert out["path"] == problem.decode(result.x[None])[0].tolist()
    assert out["history"] == result.history.tolist()


# ---- reproducibility, budgets --------------------------------------------------------------

@pytest.mark.parametrize("name", ["paper-2d", "paper-3d"])
def test_the_same_seed_gives_a_bit_identical_plan(name: str) -> None:
    a, b = (plan(name, seed=7, population=15, iterations=3) for _ in range(2))
    assert a.algorithm == b.algorithm == "cpfiba+seed+polish"
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.path, b.path)
    np.testing.assert_array_equal(a.history, b.history)
    np.testing.assert_array_equal(a.smoothed.points, b.smoothed.points)
    assert a.flown.source == b.flown.source
    np.testing.assert_array_equal(a.flown.points, b.flown.points)
    assert a.evaluations == b.evaluations
    assert [(s.name, s.evaluations, s.field_steps, s.note) for s in a.stages] == [
        (s.name, s.evaluations, s.field_steps, s.note) for s in b.stages]
    assert a.to_dict()["cost"] == b.to_dict()["cost"]


def test_max_evals_bounds_the_bare_search_in_whole_batches() -> None:
    for budget, used in ((45, 40), (50, 50), (200, 10 * 6)):  # 6 batches of 10: NC = 5
        p = plan("paper-2d", population=10, iterations=5, max_evals=budget, stages=Stages())
        assert p.evaluations == used, budget


def test_max_evals_bounds_the_search_stage_of_the_pipeline() -> None:
    for name in ("paper-2d", "paper-3d"):
        for budget in (50, 200, 1000):
            p = plan(name, population=20, iterations=5, max_evals=budget)
            assert stage(p, "search").evaluations <= budget, (name, budget)


def test_max_evals_bounds_every_stage_together() -> None:
    for name in ("paper-2d", "paper-3d"):
        for budget in (50, 200, 1000):
            p = plan(name, population=20, iterations=5, max_evals=budget)
            assert p.evaluations <= budget, (name, budget, [(s.name, s.evaluations)
                                                            for s in p.stages])


@e2e
def test_a_time_limit_bounds_the_wall_time_and_still_gives_a_feasible_flown_path() -> None:
    plan("paper-2d", **SMALL)  # imports and first-use set-up out of the measurement
    started = time.perf_counter()
    proc = run_main("plan", "paper-2d", "--time-limit", "0.05", "--json")
    wall = time.perf_counter() - started
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert wall < 1.0 and out["time_s"] < 0.5, (wall, out["time_s"])
    assert out["feasible"] is True and out["flown"]["feasible"] is True
    # short of time the pipeline may leave the band stage out; the rest keep their order
    names = [s["name"] for s in out["stages"]]
    assert names in (DEFAULT_STAGES, [n for n in DEFAULT_STAGES if n != "band"]), names


def test_a_time_limit_in_the_api_bounds_the_pipeline() -> None:
    plan("paper-2d", **SMALL)
    p = plan("paper-2d", time_limit=0.05)
    assert p.time_s < 0.5 and p.feasible


def reported_stages(p) -> Stages:
    """The optional stages a plan reports having run."""
    names = {s.name for s in p.stages}
    return Stages(**{n: n in names for n in STAGE_NAMES})


def test_the_label_names_the_stages_that_ran() -> None:
    for label in ("cpfiba", "ba+seed", "cpfiba+polish", "deba+band+polish", "cpfiba:paper"):
        p = plan("paper-2d", algorithm=label, **SMALL)
        assert parse_method(p.algorithm).stages == reported_stages(p), label
    p = plan("paper-2d", **SMALL)
    assert parse_method(p.algorithm).stages == reported_stages(p) == Stages.default()


def test_the_label_names_the_stages_that_ran_under_a_time_limit() -> None:
    p = plan("paper-2d", time_limit=0.001)
    assert parse_method(p.algorithm).stages == reported_stages(p), (
        p.algorithm, [s.name for s in p.stages])


# ---- the flown path and time to target -----------------------------------------------------

@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_2d_flown_path_is_taut_and_as_short_as_the_geodesic(seed: int) -> None:
    scn = load_scenario("paper-2d")
    geodesic = scenario_geodesic(scn)
    p = plan(scn, seed=seed, **SMALL)
    assert p.flown.source == "taut" and p.feasible
    length = float(p.flown.evaluation.path_length[0])
    assert geodesic <= length <= geodesic * 1.001, (length, geodesic)
    assert length <= float(p.evaluation.path_length[0]) + 1e-9  # never longer than the polyline
    np.testing.assert_array_equal(p.flown.points[[0, -1]], [scn.start, scn.goal])


def test_time_to_target_is_none_without_a_reference_cost() -> None:
    scn = dataclasses.replace(load_scenario("paper-2d"), reference_cost=None)
    p = plan(scn, **SMALL)
    assert p.time_to_target() == {"1%": None, "0.1%": None}
    out = p.to_dict()
    assert out["time_to_target_s"] == {"1%": None, "0.1%": None}
    assert out["reference_cost"] is None
    # the same plan with the reference: the pipeline comes within 1 % (the geodesic's class)
    ref = plan("paper-2d", **SMALL)
    np.testing.assert_array_equal(ref.path, p.path)
    one, tenth = ref.time_to_target()["1%"], ref.time_to_target()["0.1%"]
    assert one is not None and 0 <= one <= ref.cpu_s
    assert tenth is None or one <= tenth <= ref.cpu_s


@e2e
def test_time_to_target_is_null_in_plan_json_without_a_reference_cost(tmp_path: Path) -> None:
    text = builtin_path("paper-2d").read_text(encoding="utf-8")
    scenario = tmp_path / "noref.toml"
    scenario.write_text("".join(ln for ln in text.splitlines(keepends=True)
                                if not ln.startswith("reference_cost")), encoding="utf-8")
    proc = run_main("plan", scenario, "--population", "10", "--iterations", "2", "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["reference_cost"] is None
    assert out["time_to_target_s"] == {"1%": None, "0.1%": None}
    human = run_main("plan", scenario, "--population", "10", "--iterations", "2")
    assert "no reference" in human.stdout


def test_the_exported_mission_is_the_flown_path(tmp_path: Path) -> None:
    from uavplan.export import ExportOptions
    from uavplan.export.mission import export_plan

    p = plan("paper-2d", algorithm="ba", seed=0, population=5, iterations=1, stages=Stages())
    assert p.feasible and not p.polyline_feasible and p.flown.source == "taut"
    mission = export_plan(p, tmp_path, ExportOptions(formats=("geojson",), origin=(45.0, 7.0),
                                                     home_altitude=0.0)).path
    assert mission.feasible is True
    assert mission.source == p.flown.source


def test_polish_iterations_bound_the_full_polish() -> None:
    """jacksboro's full polish runs to its iteration limit: a lower limit stops it at a higher
    J, the default (150) lies between, and 200 refines further (bench/ablation.py's row
    "polish to 200" measures what that costs and gains over 30 seeds)."""
    from uavplan.planning.polish import MAX_ITER

    scn = load_scenario("jacksboro")
    J = {n: float(plan(scn, seed=1, polish_iterations=n).evaluation.total[0])
         for n in (20, MAX_ITER, 200)}
    assert J[200] < J[MAX_ITER] < J[20]
    assert float(plan(scn, seed=1).evaluation.total[0]) == J[MAX_ITER]


# ---- every stage holds an expired deadline: the best found so far ---------------------------

def test_the_3d_seed_graph_gives_no_routes_after_its_deadline() -> None:
    from uavplan.planning.seed import seed_routes

    problem = PathProblem(load_scenario("paper-3d"))
    assert len(seed_routes(problem).X) > 0
    late = seed_routes(problem, deadline=time.perf_counter() - 1.0)
    assert late.X.shape == (0, problem.dims) and "out of time" in late.why_none


def test_the_smoothing_curve_is_scipys_clamped_b_spline() -> None:
    """bspline_curve (de Boor over all samples at once) gives scipy's BSpline of the same
    clamped knots to a few ulps, and starts and ends exactly at the end control points
    (the path's start and goal), for 2 to 39 control points in 2D and 3D."""
    from scipy.interpolate import BSpline

    from uavplan.planning.smoothing import bspline_curve

    rng = np.random.default_rng(1)
    for n in range(2, 40):
        for dim in (2, 3):
            control = rng.uniform(-1e4, 1e4, (n, dim))
            k = min(3, n - 1)
            knots = np.r_[np.zeros(k + 1), np.linspace(0.0, 1.0, n - k + 1)[1:-1], np.ones(k + 1)]
            samples = 12 * (n - 1) + 1
            curve = bspline_curve(control, samples)
            reference = BSpline(knots, control, k)(np.linspace(0.0, 1.0, samples))
            np.testing.assert_allclose(curve, reference, rtol=0, atol=1e-10)
            assert np.array_equal(curve[[0, -1]], control[[0, -1]])


def test_smoothing_after_its_deadline_keeps_the_polyline() -> None:
    from uavplan.planning.smoothing import smooth_path

    p = plan("paper-2d", **SMALL)  # a feasible polyline whose corners can be cut
    cost, path = PathProblem(p.scenario).cost, p.path
    assert smooth_path(cost, path).method.startswith("bspline")
    late = smooth_path(cost, path, deadline=time.perf_counter() - 1.0)
    assert late.method == "polyline" and np.array_equal(late.points, path)


@pytest.mark.parametrize("name", ["paper-2d", "paper-3d"])
def test_a_deadline_too_short_for_one_batch_returns_the_best_probed_candidate(name: str) -> None:
    """Past the deadline the search, the polish and the smoothing do not start: the plan is the
    best of the seeds and the straight routes the probe evaluated (those evaluations only)."""
    plan(name, **SMALL)
    p = plan(name, time_limit=1e-6)
    assert "skipped" in stage(p, "search").note and "skipped" in stage(p, "polish").note
    assert p.smoothed.method == "polyline" and p.history.shape == (1,)
    seeds = int(stage(p, "seed").note.split()[0])
    assert p.evaluations == 1 + seeds + len(PROBE_SHARES)  # the probe's candidates only
    problem = PathProblem(p.scenario)
    straight = problem.evaluate(np.clip(np.zeros(problem.dims), problem.lower, problem.upper
                                        )[None]) if name == "paper-2d" else None
    assert p.history[0] == pytest.approx(float(p.evaluation.objective[0]))
    if straight is not None:  # the best probed is no worse than the straight route
        assert p.history[0] <= float(straight.objective[0]) + 1e-9


def test_without_a_time_limit_nothing_is_probed() -> None:
    """The probe runs only under a time limit: default plans stay as they were (the search's
    evaluations are all the plan's, but for the polish)."""
    p = plan("paper-2d", **SMALL)
    assert stage(p, "search").evaluations + stage(p, "polish").evaluations == p.evaluations
