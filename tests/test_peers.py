"""The peer benchmark harness (python -m bench.peers): quick smoke run with the pipeline rows,
the +help rows and OMPL; same objective and budget; the CPU limit."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bench.harness import (
    CountingObjective,
    build_problem,
    fingerprint,
    timed_run,
)
from bench.peers.methods import HELP, METHODS, PIPELINES, all_names

REPO = Path(__file__).resolve().parents[1]
BENCH = REPO / "bench"

SMOKE_BUDGET = 900
VENV = BENCH / ".venv-mealpy"


@pytest.fixture(scope="module")
def smoke(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """One --quick run of the harness (small budget); mealpy only if its venv already exists."""
    out = tmp_path_factory.mktemp("peers")
    cmd = [sys.executable, "-m", "bench.peers", "--quick", "--runs", "1",
           "--budget", str(SMOKE_BUDGET),
           "--out", str(out), "--no-create-venv", "--venv", str(VENV)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=REPO)
    runs = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    return {"proc": proc, "out": out, "runs": runs,
            "skipped": json.loads((out / "skipped.json").read_text())}


def table_rows(markdown: str, header_start: str) -> list[list[str]]:
    """Cells of every row of the first table whose header starts with header_start."""
    lines = markdown.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(header_start))
    header = [c.strip() for c in lines[start].strip("|").split("|")]
    rows = []
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip("|").split("|")]
        assert len(cells) == len(header), line
        rows.append(cells)
    return rows


@pytest.mark.e2e  # runs the bench harness as a command line
def test_quick_mode_runs_and_tables_parse(smoke: dict) -> None:
    proc = smoke["proc"]
    assert proc.returncode == 0, proc.stderr[-2000:]
    tables = (smoke["out"] / "tables.md").read_text()
    assert tables.strip() in proc.stdout
    rows = table_rows(tables, "| method | runs | feasible | success | median J")
    listed = {r[0] for r in rows}
    assert {"uavplan", "uavplan-reserve", "cpfiba+help", "scipy-de+help"} <= listed
    for name in all_names():
        assert name in listed or name in smoke["skipped"], f"{name} neither ran nor was skipped"
    paired = table_rows(tables, "| method | success bare → +help")
    assert {r[0] for r in paired} >= {"ba", "deba", "cpfiba", "scipy-de"}
    for cells in rows:
        feasible, runs = cells[2].split("/")
        assert 0 <= int(feasible) <= int(runs) == 1
        float(cells[4])  # median J is a number
    for name, reason in smoke["skipped"].items():
        assert reason and f"- {name}: {reason}" in tables
        assert f"skipped {name}: {reason}" in proc.stderr
    if not (VENV / "bin" / "python").exists():
        assert "mealpy-ba" in smoke["skipped"]
    if "ompl" not in smoke["skipped"]:
        ompl = table_rows(tables, "| scenario | time budget s | planner |")
        planners = {r[2] for r in ompl} | {k.removeprefix("ompl ") for k in smoke["skipped"]}
        assert planners >= {"InformedRRTstar", "BITstar", "SORRTstar", "AORRTC", "**uavplan**"}
        best = table_rows(tables, "| scenario | time budget s | best OMPL planner")
        assert {r[1] for r in best} == {"0.01", "0.2"}


@pytest.mark.e2e  # runs the bench harness as a command line
def test_all_methods_share_objective_and_budget(smoke: dict) -> None:
    runs = [r for r in smoke["runs"] if "error" not in r]
    assert {r["method"] for r in runs} >= {"scipy-de", "niapy-ba"}
    expected = fingerprint(build_problem("paper-2d", 20))
    for r in runs:
        name = r["method"]
        assert (r["fingerprint"], r["dims"], r["budget"]) == (expected, 20, SMOKE_BUDGET), name
        base = METHODS.get(name.removesuffix(HELP)) or PIPELINES[name]
        assert r["nfev"] <= SMOKE_BUDGET + base.overshoot, name
        assert r["nfev_counted"] <= SMOKE_BUDGET
        assert r["trace"] and r["trace"][-1][2] == pytest.approx(r["J"]), name
        assert all(row[1] <= SMOKE_BUDGET for row in r["trace"])
        if name.endswith(HELP):  # the search left the polish its reserve, and the polish ran
            assert r["search_budget"] == SMOKE_BUDGET - int(r["polish_reserve"]), name
            assert r["seed_cpu_s"] > 0 and "polish" in r, name
    pipeline = next(r for r in runs if r["method"] == "uavplan")
    assert pipeline["flown_feasible"] and pipeline["flown_length"] > 0


def test_counting_wrapper_ignores_evaluations_past_the_budget() -> None:
    problem = build_problem("paper-2d", 20)
    X = np.random.default_rng(1).uniform(problem.lower, problem.upper, (30, problem.dims))
    y = problem(X)
    obj = CountingObjective(problem, budget=10)
    obj.start()
    obj(X[:8])
    assert obj.single(X[8]) == pytest.approx(y[8])
    obj(X[9:])  # only the first of these 21 is within budget
    assert obj.nfev == 30
    assert obj.best_j == pytest.approx(y[:10].min())
    assert obj.summary()["nfev_counted"] == 10
    times = [row[0] for row in obj.trace]
    assert times == sorted(times) and [row[1] for row in obj.trace][-1] <= 10


def test_cpu_limit_stops_the_run_and_keeps_the_best_within_it() -> None:
    """A CPU limit of 0: the first batch still counts, the next call stops the run, and the
    record is the first batch's best."""
    problem = build_problem("paper-2d", 20)
    X = np.random.default_rng(2).uniform(problem.lower, problem.upper, (20, problem.dims))
    obj = CountingObjective(problem, budget=10**6, cpu_limit=0.0)

    def run(o: CountingObjective, seed: int) -> dict:
        o(X[:10])
        o(X[10:])  # past the limit: raises
        raise AssertionError("not reached")

    rec = timed_run(obj, run, 0)
    assert rec["stopped"] == "cpu limit" and rec["nfev_counted"] == 10
    assert rec["J"] == pytest.approx(problem(X[:10]).min())
