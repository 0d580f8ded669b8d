"""Benchmark uavplan against the libraries a user would pick instead.

    python -m bench.peers --scenario paper-2d --runs 30 --budget paper
    python -m bench.peers --scenario paper-3d --budget long --runs 10 --no-ompl
    python -m bench.peers --scenario paper-2d --scenario paper-3d --budget cpu --runs 10
    python -m bench.peers --quick                      # a few minutes, for checks
    python -m bench.peers --tables-only --out DIR      # re-render DIR/tables.md

Rows (bench/methods.py): "uavplan" is the planner's default pipeline, plan(), measured by
its own accounting at the same total evaluation budget (max_evals = budget); every method
(ours bare: ba, deba, cpfiba; the peers) runs bare and as "<method>+help", from the pipeline's
seeded initial population and ending with its polish, the budget shared (bench/help.py).

Every method minimises the same PathProblem (same bounds, same budget) through a counting
wrapper (bench/harness.py); each run is one JSON line in OUT/runs.jsonl, OMPL runs go
to OUT/ompl.jsonl, and OUT/tables.md holds the tables over every record in OUT. Re-running
with the same OUT resumes: runs already recorded are skipped. Runs are sequential so that
wall times do not compete for cores.

Budgets count every evaluation, the initial population included (the paper's N = 90 and
NC = 30: 90 · 31 = 2 790, see bench/harness.py). ``--budget cpu`` is equal CPU time instead:
the default pipeline runs first on every seed, and every other row then runs until it has used
that pipeline's median CPU seconds on the scenario (the counting wrapper stops it; the best
within the limit counts). mealpy runs in its own virtual environment
(bench/.venv-mealpy, created on first use unless --no-create-venv) because mealpy 3.0.3 pins
numpy <= 1.26.0; its worker builds the same problem from this checkout's source, and the
fingerprint column proves the objective is the same.
"""

from __future__ import annotations

import argparse
import datetime as dt
import importlib
import json
import os
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uavplan.model.cost import evaluate_paths

from ..family import family
from ..harness import (
    BUDGETS,
    CPU_MODE_EVALS,
    POPULATION,
    REPO,
    RESULTS,
    CountingObjective,
    build_problem,
    build_scenario,
    command_line,
    cpu_time,
    fingerprint,
    header,
    setup_process,
    source_version,
    timed_run,
)
from .help import (
    RESERVE_SEEDS,
    Start,
    finish_with_polish,
    pipeline_profile,
    pipeline_run,
    seeded_start,
    shift_trace,
)
from .methods import HELP, PIPELINES, Method, all_names, lookup, unavailable_reason
from .tables import read_jsonl, render

BENCH = REPO / "bench"
OMPL_TIMES = (0.01, 0.05, 0.2, 1.0)
MEALPY_PIN = "mealpy==3.0.3"
DEFAULT_VENV = BENCH / ".venv-mealpy"


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """Command-line options."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", action="append", help="built-in name, TOML path or 'family'"
                   " (repeatable; default paper-2d)")
    p.add_argument("--runs", type=int, default=30, help="seeds per method and scenario")
    p.add_argument("--budget", default="paper", help="paper (2790 evaluations), long (25000),"
                   " an integer, or cpu (equal CPU time: the default pipeline's median)")
    p.add_argument("--equal-cpu", action="store_true", help="the same as --budget cpu")
    p.add_argument("--methods", default=",".join(all_names()), help="comma-separated rows"
                   " (a method, METHOD+help, uavplan, uavplan-reserve)")
    p.add_argument("--no-help", action="store_true", help="leave out the +help rows")
    p.add_argument("--family-size", type=int, default=10, help="maps of the generated family")
    p.add_argument("--waypoints", type=int, default=None, help="interior waypoints D")
    p.add_argument("--ompl-runs", type=int, default=None, help="runs per OMPL planner and time"
                   " (default: --runs)")
    p.add_argument("--no-ompl", action="store_true", help="skip the OMPL comparison")
    p.add_argument("--venv", type=Path, default=DEFAULT_VENV, help="mealpy virtual environment")
    p.add_argument("--no-create-venv", action="store_true",
                   help="skip mealpy instead of creating its virtual environment")
    p.add_argument("--quick", action="store_true", help="2 runs, 2 family maps, short OMPL times")
    p.add_argument("--out", type=Path, default=RESULTS / "peers", help="output folder")
    p.add_argument("--force", default="", help="comma-separated methods (or OMPL planners) to"
                   " run again even where OUT already has their runs (the newest record wins)")
    p.add_argument("--tables-only", action="store_true", help="only re-render OUT/tables.md")
    args = p.parse_args(argv)
    args.scenario = args.scenario or ["paper-2d"]
    if args.equal_cpu:
        args.budget = "cpu"
    args.cpu_mode = args.budget == "cpu"
    args.budget_name = args.budget if args.budget in (*BUDGETS, "cpu") else "custom"
    args.budget_evals = CPU_MODE_EVALS if args.cpu_mode else (
        BUDGETS.get(args.budget) or int(args.budget))
    args.method_list = [m.strip() for m in args.methods.split(",") if m.strip()]
    if args.no_help:
        args.method_list = [m for m in args.method_list if not m.endswith(HELP)]
    args.force_list = [m.strip() for m in args.force.split(",") if m.strip()]
    unknown = [m for m in args.method_list if not _known(m)]
    if unknown:
        p.error(f"unknown methods {unknown}; choose from {', '.join(all_names())}")
    if args.cpu_mode and "uavplan" not in args.method_list:
        args.method_list.insert(0, "uavplan")  # it sets the CPU budget
    args.ompl_times = OMPL_TIMES
    args.reserve_seeds = RESERVE_SEEDS
    if args.quick:
        args.runs, args.family_size, args.ompl_times = min(args.runs, 2), 2, (0.01, 0.2)
        args.reserve_seeds = 2
    args.ompl_runs = args.ompl_runs or args.runs
    return args


def _known(name: str) -> bool:
    try:
        lookup(name)
    except KeyError:
        return False
    return True


def note(msg: str) -> None:
    """Progress and skip notices go to stderr; stdout carries the tables."""
    print(msg, file=sys.stderr, flush=True)


def scenario_specs(names: list[str], family_size: int) -> list[str | dict[str, Any]]:
    """Expand 'family' into its generated maps."""
    out: list[str | dict[str, Any]] = []
    for name in names:
        out.extend(family(family_size) if name == "family" else [name])
    return out


def geodesic_of(spec: str | dict[str, Any]) -> float | None:
    """Exact shortest collision-free length for 2D scenarios (None in 3D or if unavailable)."""
    from uavplan.model.shortest import scenario_geodesic

    return scenario_geodesic(build_scenario(spec))


def mealpy_python(venv: Path, create: bool, log: Path) -> tuple[Path | None, str]:
    """The venv's python with mealpy importable, creating the venv if allowed; else a reason."""
    python = venv / "bin" / "python"
    probe = [str(python), "-c", "import mealpy, click"]
    if python.exists() and subprocess.run(probe, capture_output=True).returncode == 0:
        return python, ""
    if not create:
        return None, f"no mealpy environment at {venv} (run python -m bench.peers without" \
                     " --no-create-venv once to create it)"
    note(f"creating {venv} with {MEALPY_PIN} (log: {log}) ...")
    log.parent.mkdir(parents=True, exist_ok=True)
    with log.open("w") as fh:
        steps = [[sys.executable, "-m", "venv", str(venv)],
                 [str(python), "-m", "pip", "install", "-q", MEALPY_PIN, "click"]]
        for cmd in steps:
            if subprocess.run(cmd, stdout=fh, stderr=subprocess.STDOUT).returncode != 0:
                return None, f"could not create the mealpy environment: {' '.join(cmd)} failed" \
                             f" (see {log})"
    return python, ""


def eval_cost(problem: Any, batches: int = 10) -> dict[str, float]:
    """CPU µs per path: the batch objective (N = 90) against one-at-a-time objective_single."""
    X = np.random.default_rng(0).uniform(problem.lower, problem.upper,
                                         (batches * POPULATION, problem.dims))
    t = cpu_time()
    for k in range(batches):
        problem(X[k * POPULATION:(k + 1) * POPULATION])
    batch = (cpu_time() - t) / len(X)
    t = cpu_time()
    for x in X:
        problem.objective_single(x)
    single = (cpu_time() - t) / len(X)
    return {"batch_us": 1e6 * batch, "single_us": 1e6 * single}


@dataclass(frozen=True)
class Row:
    """One row of the tables: a method, bare or +help (or the pipeline itself)."""

    name: str
    method: Method
    helped: bool

    @property
    def pipeline(self) -> bool:
        """True for plan() itself (uavplan, uavplan-reserve)."""
        return self.method.name in PIPELINES

    @property
    def remote(self) -> bool:
        """True when it runs in the mealpy worker."""
        return self.method.run is None and not self.pipeline


class Harness:
    """Runs the selected rows on each scenario and appends one record per run."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.out: Path = args.out
        self.runs_path = self.out / "runs.jsonl"
        self.ompl_path = self.out / "ompl.jsonl"
        self.profile_path = self.out / "profile.jsonl"
        self.skipped: dict[str, str] = {}
        self.source = source_version()
        force = set(args.force_list)
        self.done = {(r["method"], r["scenario"], r["budget"], r["seed"], r.get("fingerprint"))
                     for r in read_jsonl(self.runs_path) if r["method"] not in force}
        self.done_ompl = {(r["planner"], r["scenario"], r["budget_s"], r["run"])
                          for r in read_jsonl(self.ompl_path) if r["planner"] not in force}

    def append(self, path: Path, rec: dict[str, Any]) -> None:
        """Write one record as a JSON line, immediately."""
        rec = {**rec, "load1": os.getloadavg()[0]}
        with path.open("a") as fh:
            fh.write(json.dumps(rec) + "\n")

    def run(self) -> None:
        """Every scenario, every available row, every seed; then OMPL on 2D scenarios."""
        self.out.mkdir(parents=True, exist_ok=True)
        rows = []
        for name in self.args.method_list:
            method, helped = lookup(name)
            reason = unavailable_reason(method)
            if reason:
                self.skip(name, reason)
            elif name == "uavplan-reserve" and self.args.cpu_mode:
                self.skip(name, "no evaluation budget to split in equal-CPU mode")
            else:
                rows.append(Row(name, method, helped))
        for r in rows:  # imports happen here, not inside a timed run
            for module in r.method.modules:
                importlib.import_module(module)
        python = None
        if any(r.remote for r in rows):
            python, reason = mealpy_python(self.args.venv, not self.args.no_create_venv,
                                           self.out / "mealpy-venv.log")
            if python is None:
                for r in rows:
                    if r.remote:
                        self.skip(r.name, reason)
                rows = [r for r in rows if not r.remote]
        for spec in scenario_specs(self.args.scenario, self.args.family_size):
            self.run_scenario(spec, rows, python)

    def skip(self, name: str, reason: str) -> None:
        """Record and announce a skipped row."""
        self.skipped[name] = reason
        note(f"skipped {name}: {reason}")

    def meta(self, problem: Any, fp: str, geodesic: float | None) -> dict[str, Any]:
        """Fields shared by every record of one scenario."""
        scn = problem.scenario
        return {"scenario": scn.name, "budget_name": self.args.budget_name,
                "budget": self.args.budget_evals, "waypoints": problem.waypoints,
                "dims": problem.dims, "fingerprint": fp, "geodesic": geodesic,
                "reference_cost": scn.reference_cost, "source": self.source,
                "date": dt.datetime.now(dt.UTC).isoformat(timespec="seconds")}

    def profile(self, scenario: Any, fp: str) -> dict[str, float]:
        """The uncapped default pipeline's polish reserve on this scenario, measured once
        (kept in OUT/profile.jsonl for this objective and source)."""
        for rec in read_jsonl(self.profile_path):
            if (rec["scenario"], rec["fingerprint"], rec["source"]) == (
                    scenario.name, fp, self.source):
                return rec
        note(f"{scenario.name}: measuring the polish reserve ({self.args.reserve_seeds} plans)")
        rec = {"scenario": scenario.name, "fingerprint": fp, "source": self.source,
               **pipeline_profile(scenario, self.args.reserve_seeds)}
        self.append(self.profile_path, rec)
        return rec

    def cpu_budget(self, name: str, fp: str) -> float:
        """Equal-CPU mode: the median CPU seconds of the default pipeline's runs recorded for
        this scenario (its runs come first)."""
        cpu = [r["cpu_s"] for r in read_jsonl(self.runs_path)
               if (r["method"], r["scenario"], r["budget_name"], r.get("fingerprint")) == (
                   "uavplan", name, "cpu", fp) and "error" not in r]
        return float(np.median(cpu))

    def run_scenario(self, spec: str | dict[str, Any], rows: list[Row],
                     python: Path | None) -> None:
        """All rows and seeds on one scenario."""
        scenario = build_scenario(spec)
        problem = build_problem(spec, self.args.waypoints or scenario.waypoints)
        scenario = problem.scenario
        fp, geodesic = fingerprint(problem), geodesic_of(spec)
        meta = self.meta(problem, fp, geodesic)
        name, budget = meta["scenario"], meta["budget"]
        seeds = list(range(self.args.runs))
        self.append(self.out / "evalcost.jsonl", {**meta, **eval_cost(problem)})
        todo = {r.name: [s for s in seeds if (r.name, name, budget, s, fp) not in self.done]
                for r in rows}
        if any(r.helped or r.name == "uavplan-reserve" for r in rows if todo[r.name]):
            prof = self.profile(scenario, fp)
            meta.update(polish_reserve=prof["polish_evals"],
                        polish_reserve_cpu_s=prof["polish_cpu_s"])
        ordered = rows
        if self.args.cpu_mode:  # the pipeline first: its median CPU time is everyone's budget
            first = [r for r in rows if r.name == "uavplan"]
            self.run_rows(spec, problem, first, meta, seeds, todo)
            meta["cpu_budget_s"] = self.cpu_budget(name, fp)
            note(f"{name}: equal CPU budget {meta['cpu_budget_s']:.3f} s")
            ordered = [r for r in rows if r.name != "uavplan"]
        local = [r for r in ordered if not r.remote]
        self.run_rows(spec, problem, local, meta, seeds, todo)
        for r in ordered:
            if r.remote and python is not None and todo[r.name]:
                self.run_mealpy(spec, problem, r, python, meta, todo[r.name])
        if scenario.dim == 2 and not self.args.no_ompl and geodesic is not None:
            self.run_ompl(problem, meta, rows)

    def run_rows(self, spec: str | dict[str, Any], problem: Any, rows: list[Row],
                 meta: dict[str, Any], seeds: list[int], todo: dict[str, list[int]]) -> None:
        """Seed by seed, every row in turn: a slow spell of this shared machine then falls on
        all rows alike instead of on whichever ran during it, so the time ratios hold."""
        for r in rows:
            if todo[r.name]:
                note(f"{meta['scenario']}: {r.name} x {len(todo[r.name])} runs,"
                     f" budget {meta['budget_name']}")
        for seed in seeds:
            for r in rows:
                if seed not in todo[r.name]:
                    continue
                try:
                    rec = self.one_run(problem, r, seed, meta)
                except Exception as exc:  # a peer's failure is a result, not a crash
                    rec = {"seed": seed, "error": f"{type(exc).__name__}: {exc}"}
                self.append(self.runs_path, {"method": r.name, "evaluation": r.method.evaluation,
                                             **meta, **rec, "budget": meta["budget"]})

    def one_run(self, problem: Any, row: Row, seed: int, meta: dict[str, Any]
                ) -> dict[str, Any]:
        """One measured run of one row."""
        budget, cpu = meta["budget"], meta.get("cpu_budget_s")
        if row.pipeline:
            return pipeline_run(problem.scenario, seed, **self.pipeline_kwargs(row, meta))
        run = row.method.run
        assert run is not None
        if not row.helped:
            obj = CountingObjective(problem, budget, cpu_limit=cpu)
            return timed_run(obj, lambda o, s: run(o, s, None), seed)
        start = seeded_start(problem, seed)
        search, limit = self.search_share(meta, start)
        obj = CountingObjective(problem, search, cpu_limit=limit)
        rec = timed_run(obj, lambda o, s: run(o, s, start), seed)
        return self.finish(problem, rec, meta, start)

    def pipeline_kwargs(self, row: Row, meta: dict[str, Any]) -> dict[str, Any]:
        """plan()'s budget: none in equal-CPU mode (the default pipeline as it is); else
        max_evals = budget, the search running to it ("uavplan") or leaving the polish
        reserve ("uavplan-reserve")."""
        if self.args.cpu_mode:
            return {}
        budget = meta["budget"]
        if row.name == "uavplan":
            return {"max_evals": budget, "iterations": max(30, budget // POPULATION)}
        search = budget - int(meta["polish_reserve"])
        return {"max_evals": budget, "iterations": max(0, search // POPULATION - 1)}

    def search_share(self, meta: dict[str, Any], start: Start) -> tuple[int, float | None]:
        """A +help run's search budget: (evaluations, CPU limit) less the polish reserve (and,
        for the CPU limit, less what the seeded start took)."""
        if self.args.cpu_mode:
            limit = meta["cpu_budget_s"] - start.cpu_s - meta["polish_reserve_cpu_s"]
            return meta["budget"], max(limit, 0.0)
        return max(meta["budget"] - int(meta["polish_reserve"]), POPULATION), None

    def finish(self, problem: Any, rec: dict[str, Any], meta: dict[str, Any],
               start: Start) -> dict[str, Any]:
        """A +help search's record → the run's: the seed stage's CPU time, then the polish."""
        if "error" in rec:
            return rec
        rec["search_budget"] = rec.pop("budget")
        rec = shift_trace(rec, start)
        left = None
        if self.args.cpu_mode:  # the CPU time left, at the polish's measured cost per evaluation
            per_eval = meta["polish_reserve_cpu_s"] / max(meta["polish_reserve"], 1.0)
            left = int(max(meta["cpu_budget_s"] - rec["cpu_s"], 0.0) / max(per_eval, 1e-9))
        return finish_with_polish(problem, rec, meta["budget"], start, left)

    def run_mealpy(self, spec: str | dict[str, Any], problem: Any, row: Row, python: Path,
                   meta: dict[str, Any], seeds: list[int]) -> None:
        """One worker subprocess in the mealpy venv for this row's remaining runs."""
        note(f"{meta['scenario']}: {row.name} x {len(seeds)} runs, budget {meta['budget_name']}"
             " (mealpy venv)")
        starts: dict[int, Start] = {}
        runs = []
        for seed in seeds:
            run: dict[str, Any] = {"seed": seed, "budget": meta["budget"],
                                   "cpu_limit": meta.get("cpu_budget_s"), "initial": None}
            if row.helped:
                starts[seed] = start = seeded_start(problem, seed)
                run["budget"], run["cpu_limit"] = self.search_share(meta, start)
                run["initial"] = start.X.tolist()
            runs.append(run)
        job = {"scenario": spec, "waypoints": problem.waypoints, "method": row.method.name,
               "runs": runs}
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO / "src"), str(REPO)])}
        proc = subprocess.Popen([str(python), "-m", "bench.peers.mealpy_worker"], cwd=REPO,
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, env=env)
        assert proc.stdin is not None and proc.stdout is not None
        proc.stdin.write(json.dumps(job))
        proc.stdin.close()
        for line in proc.stdout:
            rec = json.loads(line)
            if row.helped:
                rec = self.finish(problem, rec, meta, starts[rec["seed"]])
            self.append(self.runs_path, {**meta, "evaluation": row.method.evaluation, **rec,
                                         "method": row.name, "budget": meta["budget"]})
        err = proc.stderr.read() if proc.stderr else ""
        if proc.wait() != 0:
            self.skip(row.name, f"mealpy worker failed: {err.strip().splitlines()[-1:]}")

    def run_ompl(self, problem: Any, meta: dict[str, Any], rows: list[Row]) -> None:
        """OMPL planners by wall-clock time, and the default pipeline at the same limit."""
        from . import ompl_planners
        reason = ompl_planners.unavailable_reason()
        if reason:
            self.skip("ompl", reason)
            return
        planners, missing = ompl_planners.available()
        for planner, why in missing.items():
            self.skip(f"ompl {planner}", why)
        scn, geo = problem.scenario, meta["geodesic"]
        base = {k: meta[k] for k in ("scenario", "geodesic", "date", "source", "fingerprint",
                                     "dims")}
        if any(r.name == "uavplan" for r in rows):
            planners = [*planners, "uavplan"]
        solve: dict[str, Callable[[float, int], dict[str, Any]]] = {
            p: (lambda t, i, p=p: ompl_planners.plan(scn, p, t)) for p in planners}
        solve["uavplan"] = lambda t, i: ompl_planners.pipeline(scn, t, seed=i)
        for budget_s in self.args.ompl_times:  # time by time, every planner in turn
            for planner in planners:
                todo = [i for i in range(self.args.ompl_runs)
                        if (planner, scn.name, budget_s, i) not in self.done_ompl]
                if todo:
                    note(f"{scn.name}: {planner} x {len(todo)} runs, {budget_s:g} s")
                for i in todo:
                    rec = solve[planner](budget_s, i)
                    if planner != "uavplan" and rec.get("points"):
                        ev = evaluate_paths(scn, np.asarray(rec["points"])[None])
                        rec.update(J=float(ev.objective[0]), cost_feasible=bool(ev.feasible[0]))
                    self.append(self.ompl_path, {**base, **rec, "run": i, "geodesic": geo})


def write_tables(args: argparse.Namespace, skipped: dict[str, str]) -> str:
    """Render OUT/tables.md from every record in OUT (after the provenance line: machine, date,
    commit, command); return the markdown."""
    runs = read_jsonl(args.out / "runs.jsonl")
    ompl = read_jsonl(args.out / "ompl.jsonl")
    costs = read_jsonl(args.out / "evalcost.jsonl")
    text = header(command_line()) + "\n\n" + render(runs, ompl, all_names(), skipped, costs)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "tables.md").write_text(text + "\n")
    (args.out / "skipped.json").write_text(json.dumps(skipped, indent=1) + "\n")
    return text


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark (or only re-render), write the tables, print them."""
    setup_process()
    args = parse_args(argv)
    skipped: dict[str, str] = {}
    if not args.tables_only:
        harness = Harness(args)
        harness.run()
        skipped = harness.skipped
    elif (args.out / "skipped.json").exists():
        skipped = json.loads((args.out / "skipped.json").read_text())
    print(write_tables(args, skipped))
    return 0

