"""The docs match the program: what README.md and docs/*.md say a command prints or writes is
what it prints or writes, through the real command line."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from helpers import run_main

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
QUICK = ("--population", "10", "--iterations", "2")

#: A 2D scenario whose only way from start to goal crosses a zone without a height band.
WALL = """name = "wall"
start = [0, 0]
goal = [100, 0]
area = [[-10, 110], [-50, 50]]
origin = [36.6, -84.2]
waypoints = 4

[[zone]]
name = "wall"
polygon = [[45, -60], [55, -60], [55, 60], [45, 60]]
"""


@pytest.mark.e2e
def test_reference_names_how_it_found_the_path_once() -> None:
    """`found by restart (seed 0)`, not `restart (seed 0) (seed 0)`."""
    proc = run_main("reference", "paper-2d", "--restarts", "1", "--evals", "1500")
    assert proc.returncode == 0, proc.stderr
    (line,) = [ln for ln in proc.stdout.splitlines() if ln.startswith("found by")]
    assert re.fullmatch(r"found by {7}(seed route \d+ \([^()]+\)|restart \(seed \d+\));"
                        r" polish improved \S+ -> \S+", line), line


@pytest.mark.e2e
def test_2d_metrics_have_no_climb_or_clearance(tmp_path: Path) -> None:
    """docs/outputs.md: null where a metric does not apply (2D: no clearance or climb), in the
    JSON of `plan --json` and in plan.json."""
    proc = run_main("plan", "paper-2d", *QUICK, "--json", "--out", tmp_path)
    assert proc.returncode in (0, 3), proc.stderr
    for metrics in (json.loads(proc.stdout)["metrics"],
                    json.loads((tmp_path / "plan.json").read_text())["metrics"]):
        assert metrics["max_climb_deg"] is None and metrics["min_clearance_m"] is None
        assert metrics["flight_time_s"] > 0
    text = (ROOT / "docs" / "outputs.md").read_text()
    assert "null where they do not apply (2D: no clearance or climb)" in text


@pytest.mark.e2e
def test_speed_sets_the_flight_time_and_says_so(tmp_path: Path) -> None:
    """`plan --export ... --speed 12`: the metrics are at 12 m/s (text line, --json and
    plan.json), as is the mission's cruise speed."""
    args = ("plan", "paper-2d", *QUICK, "--out", tmp_path, "--export", "plan",
            "--origin", "36.6,-84.2", "--speed", "12")
    proc = run_main(*args, "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["metrics"]["flight_time_s"] == pytest.approx(out["flown"]["path_length"] / 12,
                                                            rel=1e-12)
    saved = json.loads((tmp_path / "plan.json").read_text())
    assert saved["metrics"]["flight_time_s"] == out["metrics"]["flight_time_s"]
    mission = json.loads((tmp_path / "mission.plan").read_text())["mission"]
    assert mission["cruiseSpeed"] == 12.0
    text = run_main(*args)
    (line,) = [ln for ln in text.stdout.splitlines() if ln.startswith("metrics ")]
    assert line.startswith(f"metrics      flight {out['metrics']['flight_time_s']:.1f} s at"
                           f" 12 m/s, "), line


@pytest.mark.e2e
def test_a_path_into_an_unbanded_zone_is_not_said_to_pass_under_or_over(tmp_path: Path) -> None:
    """A 2D path through a zone (no height band) enters it: the export calls the path
    INFEASIBLE and does not say it passes under or over the zone."""
    scenario = tmp_path / "wall.toml"
    scenario.write_text(WALL)
    proc = run_main("plan", scenario, *QUICK, "--out", tmp_path / "out", "--export", "plan",
                    "--allow-infeasible", "--json")
    assert proc.returncode == 3, proc.stderr
    out = json.loads(proc.stdout)
    assert out["violations"]["no_fly"] > 0 and out["export"]["fence_crossed"] == []
    assert "INFEASIBLE" in proc.stderr and "under or over" not in proc.stderr


def test_ci_runs_the_readme_test_command() -> None:
    """.ci/run's command is the README's test command, a fresh .venv (git-ignored) with the
    latest versions pyproject allows; the quick start installs into the same .venv."""
    text = (ROOT / "README.md").read_text()
    readme = re.findall(r"^```bash\n(.*?)^```", text, re.M | re.S)
    (test,) = [b.strip() for b in readme if "pytest" in b]
    ci = (ROOT / ".ci" / "run").read_text().strip().splitlines()[-1]
    assert ci == test
    assert test.startswith("python -m venv .venv && .venv/bin/python -m pip install --upgrade")
    assert "scripts/setup-test-env.sh" in test and test.endswith(".venv/bin/python -m pytest")
    quick = readme[0].strip()
    assert quick.startswith("python -m venv .venv && .venv/bin/python -m pip install --upgrade")
    assert ".venv/" in (ROOT / ".gitignore").read_text().splitlines()
