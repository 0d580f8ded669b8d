"""Benchmark uavplan's bat algorithms against the libraries a user would pick instead.

    python -m bench.peers --scenario paper-2d --runs 30 --budget paper
    python -m bench.peers --scenario paper-3d --scenario family --budget long --runs 10
    python -m bench.peers --quick                      # < 2 minutes, for checks
    python -m bench.peers --tables-only --out DIR      # re-render DIR/tables.md

Every method minimises the same PathProblem (same bounds, same budget) through a counting
wrapper (bench/harness.py); each run is one JSON line in OUT/runs.jsonl, OMPL runs go
to OUT/ompl.jsonl, and OUT/tables.md holds the tables over every record in OUT. Re-running
with the same OUT resumes: runs already recorded are skipped. Runs are sequential so that
wall times do not compete for cores.

Budgets count every evaluation, the initial population included (the paper's N = 90 and
NC = 30: 90 · 31 = 2 790, see bench/harness.py). mealpy runs in its own virtual environment
(bench/.venv-mealpy, created on first use unless --no-create-venv) because mealpy 3.0.3 pins
numpy <= 1.26.0; its worker builds the same problem from this checkout's source, and the
fingerprint column proves the objective is the same.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from uavplan.model.cost import evaluate_paths

from .harness import (
    BUDGETS,
    POPULATION,
    REPO,
    RESULTS,
    CountingObjective,
    build_problem,
    build_scenario,
    cpu_time,
    fingerprint,
    setup_process,
    source_version,
    timed_run,
)
from .peers_family import family
from .peers_methods import METHODS, Method, unavailable_reason
from .peers_tables import read_jsonl, render

BENCH = REPO / "bench"
OMPL_TIMES = (0.05, 0.2, 1.0)
MEALPY_PIN = "mealpy==3.0.3"
DEFAULT_VENV = BENCH / ".venv-mealpy"


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """Command-line options."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", action="append", help="built-in name, TOML path or 'family'"
                   " (repeatable; default paper-2d)")
    p.add_argument("--runs", type=int, default=30, help="seeds per method and scenario")
    p.add_argument("--budget", default="paper", help="paper (2790), long (25000) or an integer")
    p.add_argument("--methods", default=",".join(METHODS), help="comma-separated subset")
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
    args.budget_name = args.budget if args.budget in BUDGETS else "custom"
    args.budget_evals = BUDGETS.get(args.budget) or int(args.budget)
    args.method_list = [m.strip() for m in args.methods.split(",") if m.strip()]
    args.force_list = [m.strip() for m in args.force.split(",") if m.strip()]
    unknown = [m for m in args.method_list if m not in METHODS]
    if unknown:
        p.error(f"unknown methods {unknown}; choose from {', '.join(METHODS)}")
    args.ompl_times = OMPL_TIMES
    if args.quick:
        args.runs, args.family_size, args.ompl_times = min(args.runs, 2), 2, (0.05, 0.2)
    args.ompl_runs = args.ompl_runs or args.runs
    return args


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
    from uavplan.model.geodesic import scenario_geodesic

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


class Harness:
    """Runs the selected methods on each scenario and appends one record per run."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.out: Path = args.out
        self.runs_path = self.out / "runs.jsonl"
        self.ompl_path = self.out / "ompl.jsonl"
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
        """Every scenario, every available method, every seed; then OMPL on 2D scenarios."""
        self.out.mkdir(parents=True, exist_ok=True)
        methods = [METHODS[m] for m in self.args.method_list]
        local = []
        for m in methods:
            reason = unavailable_reason(m)
            if reason:
                self.skip(m.name, reason)
            elif m.run is not None:
                local.append(m)
        remote = [m for m in methods if m.run is None]
        python = None
        if remote:
            python, reason = mealpy_python(self.args.venv, not self.args.no_create_venv,
                                           self.out / "mealpy-venv.log")
            if python is None:
                for m in remote:
                    self.skip(m.name, reason)
        for spec in scenario_specs(self.args.scenario, self.args.family_size):
            self.run_scenario(spec, local, remote if python else [], python)

    def skip(self, name: str, reason: str) -> None:
        """Record and announce a skipped method."""
        self.skipped[name] = reason
        note(f"skipped {name}: {reason}")

    def meta(self, spec: str | dict[str, Any], problem: Any, fp: str,
             geodesic: float | None) -> dict[str, Any]:
        """Fields shared by every record of one scenario."""
        scn = problem.scenario
        return {"scenario": scn.name, "budget_name": self.args.budget_name,
                "budget": self.args.budget_evals, "waypoints": problem.waypoints,
                "dims": problem.dims, "fingerprint": fp, "geodesic": geodesic,
                "reference_cost": scn.reference_cost, "source": self.source,
                "date": dt.datetime.now(dt.UTC).isoformat(timespec="seconds")}

    def run_scenario(self, spec: str | dict[str, Any], local: list[Method], remote: list[Method],
                     python: Path | None) -> None:
        """All methods and seeds on one scenario."""
        problem = build_problem(spec, self.args.waypoints or build_scenario(spec).waypoints)
        fp, geodesic = fingerprint(problem), geodesic_of(spec)
        meta = self.meta(spec, problem, fp, geodesic)
        name, budget = meta["scenario"], meta["budget"]
        seeds = list(range(self.args.runs))
        self.append(self.out / "evalcost.jsonl", {**meta, **eval_cost(problem)})
        todo = {m.name: [s for s in seeds if (m.name, name, budget, s, fp) not in self.done]
                for m in local}
        for m in local:
            if todo[m.name]:
                note(f"{name}: {m.name} x {len(todo[m.name])} runs, budget {budget}")
        # Seed by seed, every method in turn: a slow spell of this shared machine then falls on
        # all methods alike instead of on whichever ran during it, so the time ratios hold.
        for seed in seeds:
            for m in local:
                if seed not in todo[m.name]:
                    continue
                obj = CountingObjective(problem, budget)
                try:
                    rec = timed_run(obj, m.run, seed)
                except Exception as exc:  # a peer's failure is a result, not a crash
                    rec = {"seed": seed, "error": f"{type(exc).__name__}: {exc}"}
                self.append(self.runs_path, {"method": m.name, "evaluation": m.evaluation,
                                             **meta, **rec})
        if remote and python is not None:
            self.run_mealpy(spec, problem, remote, python, meta, seeds)
        if problem.scenario.dim == 2 and not self.args.no_ompl and geodesic is not None:
            self.run_ompl(problem, meta)

    def run_mealpy(self, spec: str | dict[str, Any], problem: Any, methods: list[Method],
                   python: Path, meta: dict[str, Any], seeds: list[int]) -> None:
        """One worker subprocess in the mealpy venv for this scenario's remaining runs."""
        name, budget, fp = meta["scenario"], meta["budget"], meta["fingerprint"]
        for m in methods:
            todo = [s for s in seeds if (m.name, name, budget, s, fp) not in self.done]
            if not todo:
                continue
            note(f"{name}: {m.name} x {len(todo)} runs, budget {budget} (mealpy venv)")
            job = {"scenario": spec, "waypoints": problem.waypoints, "budget": budget,
                   "methods": [m.name], "seeds": todo}
            env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO / "src"), str(REPO)])}
            proc = subprocess.Popen([str(python), "-m", "bench.peers_mealpy_worker"], cwd=REPO,
                                    stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                    stderr=subprocess.PIPE, text=True, env=env)
            assert proc.stdin is not None and proc.stdout is not None
            proc.stdin.write(json.dumps(job))
            proc.stdin.close()
            for line in proc.stdout:
                rec = json.loads(line)
                self.append(self.runs_path, {**meta, "evaluation": m.evaluation, **rec})
            err = proc.stderr.read() if proc.stderr else ""
            if proc.wait() != 0:
                self.skip(m.name, f"mealpy worker failed: {err.strip().splitlines()[-1:]}")

    def run_ompl(self, problem: Any, meta: dict[str, Any]) -> None:
        """OMPL planners by planning time, and CPFIBA stopped at the same wall time."""
        from . import peers_ompl
        reason = peers_ompl.unavailable_reason()
        if reason:
            self.skip("ompl", reason)
            return
        scn, geo = problem.scenario, meta["geodesic"]
        base = {k: meta[k] for k in ("scenario", "geodesic", "date", "source")}
        planners = [*peers_ompl.PLANNERS, "cpfiba"]
        if "cpfiba" not in self.args.method_list or unavailable_reason(METHODS["cpfiba"]):
            planners.remove("cpfiba")
        for planner in planners:
            for budget_s in self.args.ompl_times:
                todo = [i for i in range(self.args.ompl_runs)
                        if (planner, scn.name, budget_s, i) not in self.done_ompl]
                if todo:
                    note(f"{scn.name}: {planner} x {len(todo)} runs, {budget_s:g} s")
                for i in todo:
                    if planner == "cpfiba":
                        rec = self.timed_ours(problem, meta, budget_s, i)
                    else:
                        rec = peers_ompl.plan(scn, planner, budget_s)
                        if rec.get("points"):
                            ev = evaluate_paths(scn, np.asarray(rec["points"])[None])
                            rec.update(J=float(ev.objective[0]), cost_feasible=bool(ev.feasible[0]))
                    self.append(self.ompl_path, {**base, **rec, "run": i, "geodesic": geo})

    def timed_ours(self, problem: Any, meta: dict[str, Any], budget_s: float,
                   seed: int) -> dict[str, Any]:
        """CPFIBA (population 90) stopped by wall time: the raw optimised path's length."""
        from uavplan.optimize import Termination, make_optimizer
        t0 = time.perf_counter()
        res = make_optimizer("cpfiba", population=POPULATION).run(
            problem, Termination(max_time=budget_s), rng=np.random.default_rng(seed))
        wall = time.perf_counter() - t0
        ev = problem.evaluate(np.asarray(res.x)[None, :])
        return {"planner": "cpfiba", "budget_s": budget_s, "time_s": wall, "found": True,
                "feasible": bool(ev.feasible[0]), "J": float(ev.objective[0]),
                "cost_feasible": bool(ev.feasible[0]), "path_length": float(ev.path_length[0]),
                "nfev": int(res.nfev), "fingerprint": meta["fingerprint"], "dims": meta["dims"]}


def write_tables(args: argparse.Namespace, skipped: dict[str, str]) -> str:
    """Render OUT/tables.md from every record in OUT; return the markdown."""
    runs = read_jsonl(args.out / "runs.jsonl")
    ompl = read_jsonl(args.out / "ompl.jsonl")
    costs = read_jsonl(args.out / "evalcost.jsonl")
    text = render(runs, ompl, list(METHODS), skipped, costs)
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


if __name__ == "__main__":
    sys.exit(main())
