"""What each stage and mechanism adds: the default pipeline against it with one part switched
off or replaced, seed for seed, with rank-sum p-values against the default.

    python -m bench.ablation --runs 30                       # every row, the built-in maps
    python -m bench.ablation --family 10 --family3d 10       # the held-out generated families
    python -m bench.ablation --dynamic 30 --gap 10 --rows "default,no timed seeds"   # timed maps
    python -m bench.ablation --scenario bench/closure-edge.toml --rows "default,no timed seeds"
    python -m bench.ablation --quick                         # 2 seeds, for checks
    python -m bench.ablation --speed-plan 30 --runs 5        # who plans the timing (below)

Each run is one JSON line in OUT/runs.jsonl (re-running with the same OUT resumes); OUT/
ablation.md holds the tables over every record. J is the D-waypoint polyline's J + ρ·V (what
the optimizers minimise; the references are in its terms); success is J ≤ 1.01 × reference
with a feasible flown path; L/L* is the flown path's length over the exact 2D geodesic.

--speed-plan MAPS: on bench/time.py's family of dynamic maps, every map with waits allowed and
speeds in [0.5, 1.5] × cruise, CPFIBA (N = 90) on PathProblem with speed_plan "dp" (a 1D
schedule per candidate; also taking the earliest clear arrival where cruise speed is clear)
against "search" (the decision vector grows by a speed and a wait per leg), seed for seed:
success (the searched polyline flown by its schedule meets every constraint, exactly), median
flight-time penalty against the best known (the earliest feasible arrival of any run on the
map), runs flying above cruise speed, median CPU s per plan; OUT/speedplan.md.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from scipy.stats import mannwhitneyu

from uavplan.model.shortest import scenario_geodesic
from uavplan.optimize import Algorithm, Optimizer, register
from uavplan.optimize.registry import algorithms
from uavplan.planning.planner import plan
from uavplan.planning.stages import Stages

from .family import family, family3d
from .harness import RESULTS, build_scenario, setup_process, source_version, write_result

#: Success: the polyline's J + ρ·V within this factor of the reference.
TARGET = 1.01
#: CMA-ES's initial step from the guided best, as a fraction of the box.
SIGMA0 = 0.03


class BandMultiStart(Optimizer):
    """No bat moves: every iteration a fresh uniform population drawn taut by the problem's
    potential field (guide steps with ε, σ as CPFIBA's), then evaluated; the best is kept."""

    name: ClassVar[str] = "bandrestart"

    def _fresh(self) -> np.ndarray:
        X = self.lower + self.rng.random((self.population, self.dims)) * self.span
        guide = getattr(self._problem, "guidance", None)
        for _ in range(17 if guide else 0):
            X = np.minimum(np.maximum(X + guide(X, 0.8, 1.0), self.lower), self.upper)
        return X

    def _initial(self) -> np.ndarray:
        return self._fresh()

    def _init_state(self, X: np.ndarray, f: np.ndarray) -> None:
        pass

    def _propose(self) -> np.ndarray:
        return self._fresh()

    def _update(self, X: np.ndarray, f: np.ndarray) -> None:
        pass


class GuidedCMA(Optimizer):
    """CPFIBA's guided initial population (one batch), then CMA-ES (cma) from its best with
    σ0 = SIGMA0 of the box, batch by batch, in the unit cube."""

    name: ClassVar[str] = "guidedcma"
    min_population = 2

    def _initial(self) -> np.ndarray:
        from uavplan.optimize import CPFIBA

        cp = CPFIBA(self.population)
        cp.setup(self._problem, self.rng)
        return cp._initial()

    def _init_state(self, X: np.ndarray, f: np.ndarray) -> None:
        import cma

        best = (X[int(np.argmin(f))] - self.lower) / np.where(self.span > 0, self.span, 1.0)
        self.es = cma.CMAEvolutionStrategy(best, SIGMA0, {"bounds": [0.0, 1.0], "verbose": -9,
                                                      "seed": int(self.rng.integers(1, 2**31)),
                                                      "popsize": self.population})

    def _propose(self) -> np.ndarray:
        self._u = np.clip(np.asarray(self.es.ask()), 0.0, 1.0)
        return self.lower + self._u * self.span

    def _update(self, X: np.ndarray, f: np.ndarray) -> None:
        self.es.tell(list(self._u), list(f))


@dataclass(frozen=True)
class Row:
    """One configuration: a label, what it passes to plan(), and the row it is tested
    against (the default, or the bare search for the paper's own mechanisms)."""

    name: str
    kwargs: dict[str, Any]
    note: str
    base: str = "default"
    measure: str = "J"  # the per-run value the rank-sum test compares ("flown_J": the flown path's)


BARE = Stages()
DEFAULT = Stages.default()
ROWS = [
    Row("default", {}, "the planner's default (Stages.default())"),
    Row("no seed", {"stages": DEFAULT.without("seed")}, "default without the seed stage"),
    Row("no polish", {"stages": DEFAULT.without("polish")}, "default without the polish"),
    Row("polish to 200", {"polish_iterations": 200},
        "default, the polish's SLSQP allowed 200 iterations instead of 150"),
    Row("grid classes", {"route_classes": "grid"},
        "default, the 3D seed routes' earlier fixed left/right × low/high classes instead of"
        " the terrain classes (no class routes for the polish, every distinct seed screened)"),
    Row("no smooth", {"smooth": False},
        "default without smoothing and the taut flown path: the polyline is flown (p on the"
        " flown path's J)", measure="flown_J"),
    Row("no timed seeds", {"timed_seeds": False},
        "default without the seed stage's time-aware variants (planning.timed_seed: 2D, timed"
        " airspace only)"),
    Row("no search", {"algorithm": "seed+polish"},
        "the seed routes polished, no search (label seed+polish)"),
    Row("with band", {"stages": replace(DEFAULT, band=True)},
        "default plus the band stage (exact solve) on the drawn initial paths"),
    Row("with jacobi band", {"stages": replace(DEFAULT, band=True), "band_mode": "jacobi"},
        "default plus the band stage by Jacobi steps"),
    Row("exact field", {"guidance_mode": "band"},
        "default, CPFIBA's field solved exactly instead of by Jacobi steps"),
    Row("default with chaos", {"chaos": "perturb"}, "default, CPFIBA's chaos on"),
    Row("default adaptive inertia", {"w_min": 0.4, "w_max": 0.9},
        "default, CPFIBA's success-rate inertia (Eq. 19)"),
    Row("default loop without field", {"guidance_to": "init"},
        "default, CPFIBA's field on its initial population only"),
    Row("default no guided start", {"guide_init": 0},
        "default, CPFIBA's initial population not drawn taut"),
    Row("default with ba", {"algorithm": "ba"}, "default stages around BA instead of CPFIBA"),
    Row("default with deba", {"algorithm": "deba"},
        "default stages around DEBA instead of CPFIBA"),
    Row("bare cpfiba", {"stages": BARE, "chaos": "perturb", "w_min": 0.4, "w_max": 0.9},
        "CPFIBA alone, all three of its ideas (the field, the inertia, the chaos)"),
    Row("guided initial only", {"stages": BARE, "iterations": 0, "chaos": "perturb",
                                "w_min": 0.4, "w_max": 0.9},
        "bare CPFIBA's guided initial population, no iterations", "bare cpfiba"),
    Row("loop without field", {"stages": BARE, "guidance_to": "init", "chaos": "perturb",
                               "w_min": 0.4, "w_max": 0.9},
        "bare CPFIBA with the field on its initial population only", "bare cpfiba"),
    Row("chaos none", {"stages": BARE, "chaos": "none", "w_min": 0.4, "w_max": 0.9},
        "bare CPFIBA without chaos", "bare cpfiba"),
    Row("constant inertia", {"stages": BARE, "chaos": "perturb", "w_min": 0.9, "w_max": 0.9},
        "bare CPFIBA, w_min = w_max", "bare cpfiba"),
    Row("band multi-start", {"stages": BARE, "algorithm": "bandrestart"},
        "fresh guided populations each iteration, no bat moves", "bare cpfiba"),
    Row("cma from guided best", {"stages": BARE, "algorithm": "guidedcma"},
        "CMA-ES from the best of CPFIBA's guided initial population", "bare cpfiba"),
    Row("paper variant", {"stages": BARE, "algorithm": "cpfiba:paper"},
        "the paper's CPFIBA as printed, alone", "bare cpfiba"),
]


def register_rows() -> None:
    """The ablation's own methods in the registry (run through the same plan())."""
    for cls, doc in ((BandMultiStart, "band multi-start (ablation)"),
                     (GuidedCMA, "CMA-ES from the guided best (ablation)")):
        if cls.name not in algorithms():
            register(Algorithm(cls.name, cls, doc))


def one_run(spec: Any, row: Row, seed: int) -> dict[str, Any]:
    """One plan of one row, measured."""
    scenario = build_scenario(spec)
    kwargs = dict(row.kwargs)
    algorithm = kwargs.pop("algorithm", "cpfiba")
    try:
        p = plan(scenario, algorithm=algorithm, seed=seed, **kwargs)
    except Exception as exc:  # a configuration's failure is a result, not a crash
        return {"error": f"{type(exc).__name__}: {exc}"}
    geodesic = scenario_geodesic(scenario)
    flown = p.flown.evaluation if p.flown is not None else p.evaluation
    return {"J": float(p.evaluation.objective[0]), "feasible": bool(p.polyline_feasible),
            "flown_feasible": bool(p.feasible), "flown_J": float(flown.total[0]),
            "flown_length": float(flown.length[0]),
            "L_ratio": None if geodesic is None else float(flown.length[0]) / geodesic,
            "cpu_s": p.cpu_s, "evaluations": p.evaluations,
            "field_steps": sum(s.field_steps for s in p.stages),
            "equivalent": sum(s.equivalent or 0.0 for s in p.stages if s.name != "search"),
            "stages": {s.name: s.cpu_s for s in p.stages},
            "time_to_target": p.time_to_target()["1%"]}


def scenario_specs(args: argparse.Namespace) -> list[Any]:
    """The maps of this run: built-in names, then the generated families."""
    return [*args.scenario, *family(args.family), *family3d(args.family3d),
            *(f"dynamic-{i}" for i in range(args.dynamic)),
            *(f"gap-{i}" for i in range(args.gap))]


def references(path: Path) -> dict[str, float]:
    """Best-known J per generated map (bench/references.py writes them), if computed."""
    return json.loads(path.read_text()) if path.exists() else {}


def table(records: list[dict[str, Any]], name: str, reference: float | None) -> list[str]:
    """The markdown rows of one scenario; p against each row's base row."""
    lines = [f"### {name}" + (f" (reference {reference:.4f})" if reference else ""), "",
             "| row | runs | flown feasible | success | median J | best J | p vs base |"
             " median L/L* | median CPU s | evaluations | field steps | what |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for row in ROWS:
        rs = [r for r in records if r["row"] == row.name and "J" in r]
        if not rs:
            continue
        J = np.array([r["J"] for r in rs])
        ok = sum(r["flown_feasible"] for r in rs)
        success = "–" if reference is None else str(
            sum(r["flown_feasible"] and r["J"] <= TARGET * reference for r in rs))
        base = [r[row.measure] for r in records if r["row"] == row.base and "J" in r]
        mine = [r[row.measure] for r in rs]
        what = row.base if row.measure == "J" else f"{row.base}, {row.measure}"
        p = "–" if row.name == row.base or len(base) < 2 else (
            f"{mannwhitneyu(mine, base, alternative='two-sided').pvalue:.2g} ({what})")
        ratios = [r["L_ratio"] for r in rs if r["L_ratio"] is not None and r["flown_feasible"]]
        ratio = f"{np.median(ratios):.5f}" if ratios else "–"
        lines.append(f"| {row.name} | {len(rs)} | {ok} | {success} | {np.median(J):.4f} |"
                     f" {J.min():.4f} | {p} | {ratio} | {np.median([r['cpu_s'] for r in rs]):.3f} |"
                     f" {int(np.median([r['evaluations'] for r in rs]))} |"
                     f" {int(np.median([r['field_steps'] for r in rs]))} | {row.note} |")
    return lines


def pooled(records: list[dict[str, Any]], refs: dict[str, float]) -> list[str]:
    """Per generated family (maps named FAMILY-NN), each row's successes over all its maps'
    runs and the median J / reference: the check on maps the defaults were not tuned on."""
    families: dict[str, list[dict[str, Any]]] = {}
    for r in records:
        group = _group(r["scenario"])
        if group != r["scenario"]:
            families.setdefault(group, []).append(r)
    lines: list[str] = []
    for name, rs in families.items():
        maps = len({r["scenario"] for r in rs})
        lines += [f"### {name} ({maps} maps, pooled)", "",
                  "| row | runs | success | median J / reference | median CPU s |",
                  "|---|---:|---:|---:|---:|"]
        for row in ROWS:
            mine = [r for r in rs if r["row"] == row.name and "J" in r]
            ref = [r.get("reference") or refs.get(r["scenario"]) for r in mine]
            if not mine or not all(ref):
                continue
            ok = sum(r["flown_feasible"] and r["J"] <= TARGET * f for r, f in zip(mine, ref,
                                                                                 strict=True))
            ratio = np.median([r["J"] / f for r, f in zip(mine, ref, strict=True)])
            lines.append(f"| {row.name} | {len(mine)} | {ok} | {ratio:.5f} |"
                         f" {np.median([r['cpu_s'] for r in mine]):.3f} |")
        lines.append("")
    return lines


def _group(name: str) -> str:
    """A generated map's family (maps are named FAMILY-NN), else the scenario itself."""
    head, _, tail = name.rpartition("-")
    return f"family {head}" if head and tail.isdigit() else name


def overview(records: list[dict[str, Any]], refs: dict[str, float]) -> list[str]:
    """One line per row, one column per scenario or family: successes / runs and the median CPU
    seconds per plan (the summary BENCHMARKS.md quotes)."""
    groups = list(dict.fromkeys(_group(r["scenario"]) for r in records))
    lines = ["### Overview: successes / runs (median CPU s per plan)", "",
             "| row | " + " | ".join(groups) + " |", "|---|" + "---:|" * len(groups)]
    for row in ROWS:
        cells = []
        for g in groups:
            mine = [r for r in records if _group(r["scenario"]) == g and r["row"] == row.name
                    and "J" in r]
            ref = [r.get("reference") or refs.get(r["scenario"]) for r in mine]
            if not mine or not all(ref):
                cells.append("–")
                continue
            ok = sum(r["flown_feasible"] and r["J"] <= TARGET * f
                     for r, f in zip(mine, ref, strict=True))
            cells.append(f"{ok}/{len(mine)} ({np.median([r['cpu_s'] for r in mine]):.3f})")
        if any(c != "–" for c in cells):
            lines.append(f"| {row.name} | " + " | ".join(cells) + " |")
    return lines + [""]


def render(records: list[dict[str, Any]], refs: dict[str, float]) -> str:
    """The overview, every scenario's table, then the families' pooled success rates."""
    out = overview(records, refs)
    for name in dict.fromkeys(r["scenario"] for r in records):
        rs = [r for r in records if r["scenario"] == name]
        out += table(rs, name, rs[0].get("reference") or refs.get(name)) + [""]
    return "\n".join(out + pooled(records, refs))


#: The speed-plan rows: label, PathProblem's speed_plan, CPFIBA's iterations ("search" also
#: at about the CPU time "dp" takes for 60); "dp, earliest": the 1D schedule taking the
#: earliest clear arrival even where cruise speed is clear (as the search's delay term does).
SPEED_PLAN_ROWS = (("dp, 60 iterations", "dp", 60), ("dp, earliest, 60 iterations", "dp", 60),
                   ("search, 60 iterations", "search", 60),
                   ("search, 300 iterations", "search", 300))


def speed_plan_run(scenario: Any, speed_plan: str, iterations: int, seed: int,
                   cruise_first: bool = True) -> dict[str, Any]:
    """One search of one map: feasibility of the best polyline flown by its schedule, its
    arrival (s), whether it flies above cruise speed, J and the CPU seconds."""
    import time

    from uavplan.model.problem import PathProblem
    from uavplan.optimize import CPFIBA
    from uavplan.optimize.base import Termination

    cpu = time.process_time()
    problem = PathProblem(scenario, speed_plan=speed_plan)
    problem.cost.space_time.cruise_first = cruise_first
    result = CPFIBA(90).run(problem, Termination(max_iter=iterations),
                            np.random.default_rng(seed))
    cpu = time.process_time() - cpu
    x = result.x[None]
    ev = problem.evaluate(x)
    paths = problem.decode(x)
    seg_len = np.linalg.norm(np.diff(paths, axis=1), axis=2)
    checks = problem.cost.space_time
    profile = problem.schedule(x) or checks.profile(paths, seg_len)
    arrival = checks.timeline.times(seg_len, profile.waits, profile.speed)[0][0, -1]
    return {"feasible": bool(ev.feasible[0]), "arrival": float(arrival),
            "fast": bool(profile.speed[0] > scenario.speed), "J": float(ev.total[0]),
            "cpu_s": cpu}


def speed_plan_table(records: list[dict[str, Any]]) -> str:
    """Per row and per kind of map: success, median flight-time penalty, median CPU s."""
    best: dict[str, float] = {}
    for r in records:
        if r["feasible"]:
            best[r["map"]] = min(best.get(r["map"], np.inf), r["arrival"])
    kinds = ("all", "wait", "detour", "cross")
    lines = ["| speed plan | kind | runs | success | median flight-time penalty | above cruise |"
             " median J | median CPU s per plan |", "|---|---|---:|---:|---:|---:|---:|---:|"]
    for label, _, _ in SPEED_PLAN_ROWS:
        for kind in kinds:
            rs = [r for r in records if r["row"] == label and kind in ("all", r["kind"])]
            if not rs:
                continue
            pen = [r["arrival"] / best[r["map"]] - 1 for r in rs if r["feasible"]]
            lines.append(f"| {label} | {kind} | {len(rs)} |"
                         f" {sum(r['feasible'] for r in rs) / len(rs):.0%} |"
                         f" {100 * np.median(pen) if pen else np.nan:.2f} % |"
                         f" {sum(r.get('fast', False) for r in rs)} |"
                         f" {np.median([r['J'] for r in rs]):.3f} |"
                         f" {np.median([r['cpu_s'] for r in rs]):.3f} |")
    return "\n".join(lines) + "\n"


def speed_plan_ablation(maps: int, runs: int, out: Path) -> None:
    """Every map × seed × SPEED_PLAN_ROWS (one JSON line each in OUT/speedplan.jsonl, resumed),
    then OUT/speedplan.md."""
    from bench.time import SPEED, family_map

    path = out / "speedplan.jsonl"
    source = source_version()
    records = ([json.loads(line) for line in path.read_text().splitlines() if line.strip()]
               if path.exists() else [])
    records = [r for r in records if r.get("source") == source]
    done = {(r["map"], r["row"], r["seed"]) for r in records}
    for i in range(maps):
        scenario = replace(family_map(i), allow_wait=True, min_speed=0.5 * SPEED,
                           max_speed=1.5 * SPEED)
        for seed in range(runs):
            for label, speed_plan, iterations in SPEED_PLAN_ROWS:
                if (scenario.name, label, seed) in done:
                    continue
                rec = {"map": scenario.name, "kind": ("wait", "detour", "cross")[i % 3],
                       "row": label, "seed": seed, "source": source,
                       **speed_plan_run(scenario, speed_plan, iterations, seed,
                                        "earliest" not in label)}
                records.append(rec)
                with path.open("a") as fh:
                    fh.write(json.dumps(rec) + "\n")
    write_result("speedplan", speed_plan_table(records), out)


def main() -> None:
    """Run the missing runs, then write OUT/ablation.md."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", action="append", help="built-in name or TOML path"
                   " (repeatable; default paper-2d, paper-3d, jacksboro)")
    p.add_argument("--family", type=int, default=0, help="maps of the generated 2D family")
    p.add_argument("--family3d", type=int, default=0, help="maps of the generated 3D family")
    p.add_argument("--dynamic", type=int, default=0, help="maps of bench/time.py's dynamic"
                   " family (timed zones, moving threats)")
    p.add_argument("--gap", type=int, default=0, help="maps of bench/time.py's gap family (a"
                   " closure with one gap: a detour only)")
    p.add_argument("--runs", type=int, default=30)
    p.add_argument("--rows", default=",".join(r.name for r in ROWS))
    p.add_argument("--quick", action="store_true", help="2 runs")
    p.add_argument("--out", type=Path, default=RESULTS / "ablation")
    p.add_argument("--speed-plan", type=int, default=0, metavar="MAPS",
                   help="only the speed-plan ablation, on this many maps of bench/time.py's"
                        " dynamic family")
    p.add_argument("--render", metavar="SOURCE", help="only write ablation.md from the stored"
                   " runs of this source version (as recorded in runs.jsonl)")
    args = p.parse_args()
    args.scenario = args.scenario or ([] if (args.family or args.family3d or args.dynamic or args.gap) else
                                      ["paper-2d", "paper-3d", "jacksboro"])
    if args.quick:
        args.runs = min(args.runs, 2)
    setup_process()
    if args.speed_plan:
        args.out.mkdir(parents=True, exist_ok=True)
        speed_plan_ablation(args.speed_plan, args.runs, args.out)
        return
    register_rows()
    wanted = [r for r in ROWS if r.name in args.rows.split(",")]
    args.out.mkdir(parents=True, exist_ok=True)
    runs_path = args.out / "runs.jsonl"
    source = source_version()
    records = ([json.loads(line) for line in runs_path.read_text().splitlines() if line.strip()]
               if runs_path.exists() else [])
    refs = references(Path(__file__).with_name("references.json"))
    if args.render:
        write_result("ablation", render([r for r in records if r.get("source") == args.render],
                                        refs), args.out)
        return
    done = {(r["scenario"], r["row"], r["seed"]) for r in records if r.get("source") == source}
    for spec in scenario_specs(args):
        scenario = build_scenario(spec)
        for seed in range(args.runs):  # seed by seed, every row in turn: noise falls alike
            for row in wanted:
                if (scenario.name, row.name, seed) in done:
                    continue
                rec = {"scenario": scenario.name, "row": row.name, "seed": seed,
                       "source": source,
                       "reference": scenario.reference_cost or refs.get(scenario.name),
                       **one_run(spec, row, seed)}
                records.append(rec)
                with runs_path.open("a") as fh:
                    fh.write(json.dumps(rec) + "\n")
    current = [r for r in records if r.get("source") == source]
    write_result("ablation", render(current, refs), args.out)


if __name__ == "__main__":
    main()

