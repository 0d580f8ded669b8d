"""`uavplan compare`: outputs, resume, refusal of other settings, determinism, Dask, crashes."""

from __future__ import annotations

import csv
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from uavplan.cli import main
from uavplan.experiment.campaign import make_campaign, run_campaign
from uavplan.experiment.records import RUN_COLUMNS, RunRecord, _cell
from uavplan.experiment.store import STORE_NAME
from uavplan.model.scenario_file import builtin_path, load_scenario
from uavplan.planning.planner import plan
from uavplan.planning.stages import Stages

#: every test here runs `uavplan compare` (in this process or a new one), some with workers/Dask
pytestmark = pytest.mark.e2e

TINY = ["--algorithms", "ba,deba", "--population", "10", "--iterations", "3", "-q"]
TIMING = {"time_s", "cpu_s"}
#: CPU seconds to the target: whether it was reached is deterministic, the time is not.
TARGET_TIMES = ("time_to_1pct_s", "time_to_01pct_s")
REFERENCE = load_scenario("paper-2d").reference_cost
OUTPUTS = ("runs.csv", "summary.csv", "summary.md", "stats.md", "convergence.png",
           "boxplot.png", "paths.png")


def run_cli(args: list[str], capsys) -> tuple[int, str, str]:
    """Run the real CLI entry point in-process; return (exit code, stdout, stderr)."""
    with pytest.raises(SystemExit) as info:
        main(args)
    out, err = capsys.readouterr()
    return int(info.value.code or 0), out, err


def read_runs(folder: Path) -> list[dict[str, str]]:
    with (folder / "runs.csv").open(newline="") as fh:
        return list(csv.DictReader(fh))


def untimed(rows: list[dict[str, str]]) -> list[dict[str, str]]:
    """Rows without the timing columns (the times to target reduced to whether they were
    reached), sorted by (algorithm, seed)."""
    keep = [{k: ("reached" if v else "") if k in TARGET_TIMES else v for k, v in r.items()
             if k not in TIMING} for r in rows]
    return sorted(keep, key=lambda r: (r["algorithm"], int(r["seed"])))


def stored_count(folder: Path) -> int:
    """Runs committed in the store (read while another process may be writing)."""
    path = folder / STORE_NAME
    if not path.exists():
        return 0
    try:
        with sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=5) as db:
            return int(db.execute("SELECT COUNT(*) FROM runs").fetchone()[0])
    except sqlite3.OperationalError:
        return 0


@pytest.fixture(scope="module")
def campaign(tmp_path_factory) -> Path:
    """One tiny 2D campaign shared by the output tests (3 runs of BA and DEBA)."""
    out = tmp_path_factory.mktemp("campaign")
    with pytest.raises(SystemExit) as info:
        main(["compare", "paper-2d", *TINY, "--runs", "3", "--out", str(out)])
    assert info.value.code == 0
    return out


def test_every_output_is_written_and_parseable(campaign: Path) -> None:
    for name in OUTPUTS:
        assert (campaign / name).stat().st_size > 0, name
    for name in ("convergence.png", "boxplot.png", "paths.png"):
        assert (campaign / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with (campaign / "runs.csv").open(newline="") as fh:
        reader = csv.reader(fh)
        assert tuple(next(reader)) == RUN_COLUMNS
        rows = list(reader)
    assert sorted((r[0], int(r[1])) for r in rows) == [(a, s) for a in ("ba", "deba")
                                                       for s in range(3)]
    assert "convergence_time_s" not in RUN_COLUMNS
    reached = {"ba": 0, "deba": 0}
    for r in read_runs(campaign):
        assert r["feasible"] in ("true", "false") and r["flown_feasible"] in ("true", "false")
        assert float(r["total"]) > 0 and int(r["evaluations"]) == 10 * 4
        expected = r["feasible"] == "true" and float(r["total"]) <= 1.01 * REFERENCE
        assert r["success"] == ("true" if expected else "false")
        assert float(r["time_s"]) >= 0 and float(r["cpu_s"]) >= 0
        # the bare search flies its polyline: the flown path is the polyline
        assert float(r["flown_length"]) == float(r["length"])
        assert r["flown_feasible"] == r["feasible"]
        # J + ρ·V ≤ 1.01 × reference exactly when the run succeeded (ρ·V is never that small)
        one, tenth = r["time_to_1pct_s"], r["time_to_01pct_s"]
        assert (one != "") == (r["success"] == "true")
        assert one == "" or 0 <= float(one) <= float(r["cpu_s"])
        assert tenth == "" or (one != "" and float(one) <= float(tenth) <= float(r["cpu_s"]))
        reached[r["algorithm"]] += one != ""
    with (campaign / "summary.csv").open(newline="") as fh:
        reader = csv.DictReader(fh)
        summary = list(reader)
    assert "reached_target" in reader.fieldnames and "median_time_to_target_s" in reader.fieldnames
    assert "median_convergence_time_s" not in reader.fieldnames
    assert [s["algorithm"] for s in summary] == ["ba", "deba"]
    for s in summary:
        assert int(s["runs"]) == 3
        assert float(s["best_J"]) <= float(s["median_J"]) <= float(s["worst_J"])
        assert float(s["path_length_ratio"]) >= 1.0  # never shorter than the exact geodesic
        assert int(s["reached_target"]) == reached[s["algorithm"]]
        # the median over 3 runs, the unreached counting as infinite: set iff 2 reached
        assert (s["median_time_to_target_s"] != "") == (reached[s["algorithm"]] >= 2)
    md = (campaign / "summary.md").read_text()
    assert "| ba | 3 |" in md and "132.318" in md and "J ≤ 1.01 × reference_cost" in md
    stats = (campaign / "stats.md").read_text()
    assert "| ba | deba |" in stats and "Holm" in stats


def test_without_reference_cost_success_is_empty_and_explained(tmp_path: Path, capsys) -> None:
    text = builtin_path("paper-2d").read_text(encoding="utf-8")
    scenario = tmp_path / "noref.toml"
    scenario.write_text("".join(ln for ln in text.splitlines(keepends=True)
                                if not ln.startswith("reference_cost")), encoding="utf-8")
    code, _, _ = run_cli(["compare", str(scenario), *TINY, "--runs", "1", "--out",
                          str(tmp_path / "out")], capsys)
    assert code == 0
    assert [r["success"] for r in read_runs(tmp_path / "out")] == ["", ""]
    assert "no `reference_cost`" in (tmp_path / "out" / "summary.md").read_text()
    with (tmp_path / "out" / "summary.csv").open(newline="") as fh:
        assert [r["success_rate"] for r in csv.DictReader(fh)] == ["", ""]


def test_a_run_equals_a_single_plan_with_seed_plus_r(tmp_path: Path, capsys) -> None:
    code, _, _ = run_cli(["compare", "paper-2d", *TINY, "--runs", "2", "--seed", "5",
                          "--out", str(tmp_path)], capsys)
    assert code == 0
    rows = {(r["algorithm"], int(r["seed"])): r for r in read_runs(tmp_path)}
    assert set(rows) == {("ba", 5), ("ba", 6), ("deba", 5), ("deba", 6)}
    single = plan("paper-2d", algorithm="deba", seed=6, population=10, iterations=3,
                  smooth=False, stages=Stages())  # a bare label is the bare search
    assert float(rows["deba", 6]["total"]) == float(single.evaluation.total[0])
    assert int(rows["deba", 6]["evaluations"]) == single.evaluations == 10 * 4


def test_rerun_skips_stored_runs_and_report_only_regenerates(campaign: Path, capsys) -> None:
    before = (campaign / "runs.csv").read_text()
    code, _, _ = run_cli(["compare", "paper-2d", *TINY, "--runs", "3", "--out", str(campaign)],
                         capsys)
    assert code == 0
    assert (campaign / "runs.csv").read_text() == before  # same timings: nothing re-ran
    for name in OUTPUTS:
        (campaign / name).unlink()
    code, out, _ = run_cli(["compare", "--out", str(campaign), "--report-only", "--report"],
                           capsys)
    assert code == 0 and "written" in out and "report.html" in out
    assert "<html" in (campaign / "report.html").read_text(encoding="utf-8").lower()
    assert (campaign / "runs.csv").read_text() == before
    assert all((campaign / name).exists() for name in OUTPUTS)


def test_more_runs_extend_a_stored_campaign(tmp_path: Path, capsys) -> None:
    args = ["compare", "paper-2d", *TINY, "--out", str(tmp_path)]
    assert run_cli([*args, "--runs", "1"], capsys)[0] == 0
    first = read_runs(tmp_path)
    assert run_cli([*args, "--runs", "2"], capsys)[0] == 0
    rows = read_runs(tmp_path)
    assert len(rows) == 4 and [r for r in rows if r["seed"] == "0"] == first
    assert stored_count(tmp_path) == 4


def test_store_with_other_settings_is_refused_unless_force(tmp_path: Path, capsys) -> None:
    args = ["compare", "paper-2d", *TINY, "--runs", "2", "--out", str(tmp_path)]
    assert run_cli(args, capsys)[0] == 0
    code, out, err = run_cli([*args, "--population", "12"], capsys)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "other settings" in err and "population 10 (now 12)" in err
    assert "--force" in err
    code, _, _ = run_cli([*args, "--population", "12", "--force"], capsys)
    assert code == 0
    assert (tmp_path / (STORE_NAME + ".old")).exists()
    assert {int(r["evaluations"]) for r in read_runs(tmp_path)} == {12 * 4}


def test_changed_sources_resume_with_a_warning(campaign: Path, tmp_path: Path, capsys) -> None:
    args = ["compare", "paper-2d", *TINY, "--runs", "1", "--out", str(tmp_path)]
    assert run_cli(args, capsys)[0] == 0
    with sqlite3.connect(tmp_path / STORE_NAME) as db:
        settings = json.loads(db.execute("SELECT value FROM meta").fetchone()[0])
        settings["code_hash"] = "0" * 64
        db.execute("UPDATE meta SET value = ?", (json.dumps(settings),))
    code, _, err = run_cli(args, capsys)
    assert code == 0
    assert err.startswith("uavplan: warning:") and "sources changed" in err
    assert err.count("\n") == 1
    assert run_cli(args, capsys)[2] == ""  # the store now records the current sources


def test_bad_input_is_one_line_exit_2(tmp_path: Path, capsys) -> None:
    for args, needle in ((["paper-2d", "--algorithms", "ba,nope"], "unknown algorithm 'nope'"),
                         (["paper-2d", "--algorithms", "cpfiba:wild"],
                          "cpfiba has no variant 'wild' (variants: improved, paper)"),
                         (["paper-2d", "--algorithms", "ba:paper"],
                          "ba has no variant 'paper' (variants: default)"),
                         (["paper-2d", "--algorithms", "ba,BA"], "listed twice"),
                         (["no-such-scenario"], "no such scenario"),
                         ([], "missing SCENARIO")):
        code, _, err = run_cli(["compare", *args, "--out", str(tmp_path / "x")], capsys)
        assert code == 2 and err.count("\n") == 1 and needle in err, err
    code, _, err = run_cli(["compare", "paper-2d", "--algorithms", "ba,deba", "--population",
                            "3", "--out", str(tmp_path / "small")], capsys)
    assert code == 2 and "population=3" in err and not (tmp_path / "small").exists()
    code, _, err = run_cli(["compare", "--out", str(tmp_path / "empty"), "--report-only"], capsys)
    assert code == 2 and "no campaign store" in err


def test_variant_labels_run_the_papers_cpfiba(tmp_path: Path, capsys) -> None:
    code, _, _ = run_cli(["compare", "paper-2d", "--algorithms", "cpfiba,CPFIBA:Paper",
                          "--population", "10", "--iterations", "3", "--runs", "1", "-q",
                          "--out", str(tmp_path)], capsys)
    assert code == 0
    rows = {r["algorithm"]: r for r in read_runs(tmp_path)}
    paper = plan("paper-2d", algorithm="cpfiba", seed=0, population=10, iterations=3,
                 smooth=False, variant="paper", stages=Stages())
    assert float(rows["cpfiba:paper"]["total"]) == float(paper.evaluation.total[0])
    assert rows["cpfiba:paper"]["total"] != rows["cpfiba"]["total"]


def test_labels_with_stages_run_exactly_those_stages(tmp_path: Path, capsys) -> None:
    """"cpfiba+seed+polish" in compare is plan() with those stages (and the flown path it
    smooths); the bare "cpfiba" beside it is the bare search."""
    code, _, err = run_cli(["compare", "paper-2d", "--algorithms", "cpfiba,CPFIBA+Polish+seed",
                            "--population", "10", "--iterations", "2", "--runs", "1", "-q",
                            "--out", str(tmp_path)], capsys)
    assert code == 0, err
    rows = {r["algorithm"]: r for r in read_runs(tmp_path)}
    assert set(rows) == {"cpfiba", "cpfiba+seed+polish"}  # canonical labels
    staged = plan("paper-2d", algorithm="cpfiba+seed+polish", seed=0, population=10,
                  iterations=2)
    assert staged.algorithm == "cpfiba+seed+polish"
    assert [s.name for s in staged.stages] == ["seed", "search", "polish", "smooth"]
    row = rows["cpfiba+seed+polish"]
    assert float(row["total"]) == float(staged.evaluation.total[0])
    assert int(row["evaluations"]) == staged.evaluations > 10 * 3  # the polish evaluates too
    assert row["feasible"] == ("true" if staged.polyline_feasible else "false")
    assert row["flown_feasible"] == ("true" if staged.feasible else "false")
    assert float(row["flown_length"]) == float(staged.flown.evaluation.length[0])
    # the polished seed route comes within 1 % of the reference (paper-2d's optimum)
    assert row["success"] == "true" and staged.time_to_target()["1%"] is not None
    assert 0 <= float(row["time_to_1pct_s"]) <= float(row["cpu_s"])
    bare = plan("paper-2d", algorithm="cpfiba", seed=0, population=10, iterations=2,
                smooth=False, stages=Stages())
    assert float(rows["cpfiba"]["total"]) == float(bare.evaluation.total[0])
    assert int(rows["cpfiba"]["evaluations"]) == bare.evaluations == 10 * 3
    code, _, err = run_cli(["compare", "paper-2d", "--algorithms", "cpfiba+wild",
                            "--out", str(tmp_path / "bad")], capsys)
    assert code == 2 and err.count("\n") == 1
    assert "--algorithms" in err and "unknown stage(s) wild" in err


def test_results_do_not_depend_on_worker_count(campaign: Path, tmp_path: Path, capsys) -> None:
    code, _, _ = run_cli(["compare", "paper-2d", *TINY, "--runs", "3", "--workers", "2",
                          "--out", str(tmp_path)], capsys)
    assert code == 0
    assert untimed(read_runs(tmp_path)) == untimed(read_runs(campaign))


def test_dask_local_cluster_and_scheduler_address(campaign: Path, tmp_path: Path,
                                                  capsys) -> None:
    distributed = pytest.importorskip("distributed")
    code, _, _ = run_cli(["compare", "paper-2d", *TINY, "--runs", "3", "--dask", "--workers",
                          "2", "--out", str(tmp_path / "local")], capsys)
    assert code == 0
    assert untimed(read_runs(tmp_path / "local")) == untimed(read_runs(campaign))
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        code, _, _ = run_cli(["compare", "paper-2d", *TINY, "--runs", "3", "--dask",
                              cluster.scheduler_address, "--out", str(tmp_path / "remote")],
                             capsys)
    assert code == 0
    assert untimed(read_runs(tmp_path / "remote")) == untimed(read_runs(campaign))


SLOW = ["--algorithms", "ba,deba", "--population", "30", "--iterations", "100", "--runs", "5",
        "-q"]
SLOW_RUNS = 10


def _wait_for_runs(proc: subprocess.Popen, out: Path, count: int) -> None:
    deadline = time.monotonic() + 60
    while stored_count(out) < count:
        assert proc.poll() is None, proc.stderr.read().decode()
        assert time.monotonic() < deadline, "campaign made no progress"
        time.sleep(0.005)


def _spawned_workers(pid: int) -> list[int]:
    """Pids of the pool workers that process pid spawned (not its resource tracker)."""
    out = []
    for child in Path(f"/proc/{pid}/task/{pid}/children").read_text().split():
        if b"spawn_main" in Path(f"/proc/{child}/cmdline").read_bytes():
            out.append(int(child))
    return out


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs Linux /proc")
def test_killed_worker_then_kill_9_then_resume_loses_and_duplicates_nothing(
        tmp_path: Path) -> None:
    reference = run_campaign(make_campaign("paper-2d", ["ba", "deba"], 5, 0, 30, 100, None),
                             tmp_path / "uninterrupted")
    out = tmp_path / "crashed"
    command = [sys.executable, "-m", "uavplan", "compare", "paper-2d", *SLOW, "--workers", "2",
               "--out", str(out)]
    proc = subprocess.Popen(command, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    try:
        _wait_for_runs(proc, out, 1)
        workers = _spawned_workers(proc.pid)
        assert workers, "no pool worker found"
        os.kill(workers[0], signal.SIGKILL)  # one worker dies: the pool is rebuilt
        _wait_for_runs(proc, out, stored_count(out) + 2)
        os.killpg(proc.pid, signal.SIGKILL)  # then the whole campaign, main process included
        proc.wait()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert 3 <= stored_count(out) < SLOW_RUNS, "kill came too late to test a resume"
    assert not (out / "runs.csv").exists()
    done = subprocess.run(command, capture_output=True)
    assert done.returncode == 0, done.stderr.decode()
    rows = read_runs(out)
    assert len(rows) == SLOW_RUNS == stored_count(out)
    assert len({(r["algorithm"], r["seed"]) for r in rows}) == SLOW_RUNS
    assert all(isinstance(r, RunRecord) for r in reference)
    expected = [{k: _cell(getattr(r, k)) for k in RUN_COLUMNS} for r in reference]
    assert untimed(rows) == untimed(expected)


def test_store_records_settings_history_and_path(campaign: Path) -> None:
    with sqlite3.connect(campaign / STORE_NAME) as db:
        assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        settings = json.loads(db.execute("SELECT value FROM meta WHERE key='settings'")
                              .fetchone()[0])
        history, path = db.execute("SELECT history, path FROM runs WHERE algorithm='ba' AND"
                                   " seed=1").fetchone()
    assert settings["population"] == 10 and settings["algorithms"] == ["ba", "deba"]
    assert len(settings["scenario_hash"]) == 64
    history = json.loads(history)
    assert len(history) == 4 and history == sorted(history, reverse=True)
    assert len(json.loads(path)) == 22  # start, 20 waypoints, goal
