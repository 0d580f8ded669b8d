"""Issue 15 behaviour that other parts of the code base are being changed for (planner, plan
files, reference command, geodesic): the command-line tests are written, and marked xfail until
those changes land (strict: an unexpected pass fails, so the mark is removed then)."""

from __future__ import annotations

import json
import resource
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import assert_user_error, run_main

pytestmark = pytest.mark.e2e


def test_plan_json_names_j_and_the_penalised_objective(tmp_path: Path) -> None:
    proc = run_main("plan", "paper-2d", "-a", "ba", "--no-seed", "--no-polish", "--no-smooth",
                    "--population", "5", "--iterations", "1", "--out", tmp_path)
    assert proc.returncode == 3
    data = json.loads((tmp_path / "plan.json").read_text())
    assert data["objective"] > data["cost"]["total"]  # J + ρ·V beside J
    assert {"total", "length", "threat", "fuel"} <= set(data["smoothed"]["cost"])


def test_reference_rejects_a_negative_seed_in_one_line() -> None:
    assert_user_error(run_main("reference", "paper-2d", "--seed", "-1", "--restarts", "1",
                               "--evals", "180"), "--seed")


def test_plan_takes_an_evaluation_budget_and_a_time_limit() -> None:
    proc = run_main("plan", "paper-2d", "--max-evals", "500", "--json")
    assert proc.returncode in (0, 3) and json.loads(proc.stdout)["evaluations"] <= 500 + 90
    assert run_main("plan", "paper-2d", "--time-limit", "0.5", "--json").returncode in (0, 3)


def test_info_of_ten_thousand_threats_in_bounded_memory(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    centers = rng.uniform(5, 995, (10_000, 2))
    keep = (np.hypot(*centers.T) > 10) & (np.hypot(*(centers - 1000).T) > 10)
    text = "start = [0, 0]\ngoal = [1000, 1000]\narea = [[0, 1000], [0, 1000]]\n" + "".join(
        f"[[threat]]\ncenter = [{x:.3f}, {y:.3f}]\nradius = 0.8\nfactor = 1\n"
        for x, y in centers[keep])
    (tmp_path / "many.toml").write_text(text)

    def cap() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (1500 << 20, 1500 << 20))

    proc = subprocess.run([sys.executable, "-m", "uavplan", "info", "many.toml", "--json"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=60,
                          preexec_fn=cap)
    assert proc.returncode == 0, proc.stderr[-300:]
    assert json.loads(proc.stdout)["geodesic_length"] >= np.hypot(1000, 1000)
