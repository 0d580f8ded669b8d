"""Raw run records (JSON lines) → the markdown tables of the peer benchmark.

Definitions (also printed under the tables):
- J: the best penalised objective found within the budget (J + penalty · violations), as the
  counting wrapper saw it: evaluations past the budget never count. For the uavplan rows, the
  D-waypoint polyline's J + ρ·V as plan() reports it.
- reference: the scenario's ``reference_cost`` when it has one, else the best feasible J any
  method reached on that scenario in these records ("best known").
- success: feasible and J ≤ 1.01 × reference. Time-to-target: CPU seconds until the first
  feasible J ≤ 1.01 × reference (for the uavplan rows, until plan.trace's J + ρ·V ≤ 1.01 ×
  reference, as plan.time_to_target() reads it); the median counts runs that never got there
  as infinite.
- p vs uavplan: two-sided Wilcoxon rank-sum (Mann–Whitney U) p-value of the J samples against
  the default pipeline's.
- L/L*: path length over the exact 2D geodesic, over feasible runs only; flown L/L*: the same
  for the pipeline's flown path (its taut path in 2D).
- cpu ÷ uavplan: the ratio of median process CPU times (wall times suffer from other load on a
  shared machine; both are listed). A +help row's CPU time includes its seed stage and polish.
- OMPL: "returned" is OMPL's own exact-solution flag; "found" adds our exact segment-to-disk
  check of the returned (simplified) path: a path that fails it counts as not found. "median J
  (our cost)" evaluates the planner's polyline with this project's cost model (OMPL minimises
  length only; J also weighs threat proximity and fuel).
- in objective: the share of the run's wall time spent inside the objective; the rest is the
  library's own work (per-solution Python loops, object copies, bookkeeping).
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
from scipy.stats import mannwhitneyu

TARGET = 1.01
#: The row every other is compared with: the default pipeline.
BASELINE = "uavplan"
#: Suffix of the rows that start from the pipeline's seeds and end with its polish.
HELP = "+help"


def read_jsonl(path: Path) -> list[dict[str, Any]]:
    """All records of a JSON-lines file (empty when it does not exist)."""
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def latest(runs: list[dict[str, Any]], ompl: list[dict[str, Any]]) -> tuple[list, list, int]:
    """Keep the newest record per run, and per scenario only the objective of its newest record.

    Returns the kept runs, the kept OMPL records and how many run records were set aside
    (older duplicates, or runs against an objective that has since changed).
    """
    current = {r["scenario"]: r.get("fingerprint") for r in runs}
    kept: dict[tuple, dict[str, Any]] = {}
    for r in runs:
        if r.get("fingerprint") == current[r["scenario"]]:
            kept[(r["method"], r["scenario"], r["budget"], r["seed"])] = r
    kept_ompl: dict[tuple, dict[str, Any]] = {}
    for r in ompl:
        if r.get("fingerprint", current.get(r["scenario"])) == current.get(r["scenario"]):
            kept_ompl[(r["planner"], r["scenario"], r["budget_s"], r["run"])] = r
    return list(kept.values()), list(kept_ompl.values()), len(runs) - len(kept)


def references(records: Iterable[dict[str, Any]]) -> dict[str, tuple[float, str]]:
    """Per scenario: (reference J, 'scenario' or 'best known')."""
    out: dict[str, tuple[float, str]] = {}
    for rec in records:
        name = rec["scenario"]
        if rec.get("reference_cost") is not None:
            out[name] = (float(rec["reference_cost"]), "scenario")
        elif rec.get("feasible") and rec["J"] < out.get(name, (math.inf, ""))[0]:
            out[name] = (float(rec["J"]), "best known")
    return out


def time_to_target(rec: dict[str, Any], target: float) -> float:
    """Seconds until the run first held a feasible J ≤ target (inf if never)."""
    for t, _nfev, j, feasible in rec.get("trace", []):
        if feasible is not False and j <= target:
            return float(t)
    return math.inf


def _median(values: list[float]) -> float:
    return float(np.median(values)) if values else math.nan


def _fmt(v: float, digits: int = 2) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    if math.isinf(v):
        return "not reached"
    if abs(v) >= 1e4:
        return f"{v:.3g}"
    return f"{v:.{digits}f}"


def _pct(share: float) -> str:
    return "—" if math.isnan(share) else f"{100 * share:.0f}%"


def _pfmt(p: float) -> str:
    if math.isnan(p):
        return "—"
    return f"{p:.1e}" if p < 0.001 else f"{p:.3f}"


def method_stats(runs: list[dict[str, Any]], ref: float) -> dict[str, Any]:
    """Aggregate measures of one method's runs on one scenario and budget."""
    ok = [r for r in runs if "error" not in r]
    js = [r["J"] for r in ok]
    feas = [r for r in ok if r["feasible"]]
    success = [r for r in feas if r["J"] <= TARGET * ref]
    ttt = [time_to_target(r, TARGET * ref) for r in ok]
    ratio = [r["path_length"] / r["geodesic"] for r in feas if r.get("geodesic")]
    flown = [r["flown_length"] / r["geodesic"] for r in ok
             if r.get("geodesic") and r.get("flown_feasible")]
    finite = [j for j in js if math.isfinite(j)]
    q1, q3 = (np.percentile(finite, [25, 75]) if finite else (math.nan, math.nan))
    return {"runs": len(runs), "errors": len(runs) - len(ok), "feasible": len(feas),
            "success": len(success), "median_J": _median(js), "iqr_J": float(q3 - q1),
            "best_J": min(js) if js else math.nan, "ratio": _median(ratio),
            "flown": _median(flown),
            "time": _median([r["time_s"] for r in ok]),
            "cpu": _median([r["cpu_s"] for r in ok if "cpu_s" in r]),
            "share": _median([r["eval_s"] / r["time_s"] for r in ok
                              if r.get("time_s") and r.get("eval_s") is not None]),
            "ttt": _median(ttt),
            "reached": sum(math.isfinite(t) for t in ttt),
            "nfev": _median([r["nfev_counted"] for r in ok]), "nfev_max": max(
                (r["nfev_counted"] for r in ok), default=0)}


def all_stats(runs: list[dict[str, Any]], ref: float, baseline: str = BASELINE
              ) -> dict[str, dict[str, Any]]:
    """method_stats per method, with the rank-sum p-value of its J against the baseline's."""
    by_method: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in runs:
        by_method[r["method"]].append(r)
    stats = {m: method_stats(rs, ref) for m, rs in by_method.items()}
    base_js = [r["J"] for r in by_method.get(baseline, []) if "error" not in r]
    for m, rs in by_method.items():
        js = [r["J"] for r in rs if "error" not in r]
        stats[m]["p"] = (mannwhitneyu(js, base_js).pvalue if m != baseline and js and base_js
                         and len(set(js) | set(base_js)) > 1 else math.nan)
    return stats


def _ordered(names: Iterable[str], order: list[str]) -> list[str]:
    names = set(names)
    return [m for m in order if m in names] + sorted(names - set(order))


def scenario_table(runs: list[dict[str, Any]], ref: float, order: list[str],
                   baseline: str = BASELINE) -> list[str]:
    """Markdown table rows for one scenario and budget, methods in `order`."""
    stats = all_stats(runs, ref, baseline)
    base_cpu = stats.get(baseline, {}).get("cpu", math.nan)
    lines = [f"| method | runs | feasible | success | median J | IQR J | best J | p vs {baseline}"
             " | L/L* | flown L/L* | median time s | cpu s | in objective"
             f" | cpu ÷ {baseline} | time-to-target s (reached) | evals (max) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for m in _ordered(stats, order):
        s = stats[m]
        n = s["runs"]
        err = f" ({s['errors']} errors)" if s["errors"] else ""
        lines.append(
            f"| {m} | {n}{err} | {s['feasible']}/{n} | {s['success']}/{n} | {_fmt(s['median_J'])}"
            f" | {_fmt(s['iqr_J'])} | {_fmt(s['best_J'])} | {_pfmt(s['p'])} | {_fmt(s['ratio'], 3)}"
            f" | {_fmt(s['flown'], 4)} | {_fmt(s['time'], 3)} | {_fmt(s['cpu'], 3)}"
            f" | {_pct(s['share'])} | {_fmt(s['cpu'] / base_cpu, 1)}"
            f" | {_fmt(s['ttt'], 3)} ({s['reached']}/{n}) | {s['nfev']:.0f} ({s['nfev_max']}) |")
    return lines


def help_table(runs: list[dict[str, Any]], ref: float, order: list[str]) -> list[str]:
    """Each method bare beside its +help row: what the optimizer adds, what the geometry adds
    (L/L* only where the scenario has an exact geodesic, in 2D)."""
    stats = all_stats(runs, ref)
    bases = [m for m in _ordered(stats, order) if not m.endswith(HELP) and m + HELP in stats]
    planar = any(r.get("geodesic") for r in runs)
    lines = ["| method | success bare → +help | median J bare → +help | best J bare → +help"
             + (" | L/L* bare → +help" if planar else "") + " | cpu s bare → +help"
             " | p bare vs +help |", "|---|---|---|---|" + ("---|" if planar else "") + "---|---|"]
    for m in bases:
        a, b = stats[m], stats[m + HELP]
        ja = [r["J"] for r in runs if r["method"] == m and "error" not in r]
        jb = [r["J"] for r in runs if r["method"] == m + HELP and "error" not in r]
        p = mannwhitneyu(ja, jb).pvalue if ja and jb and len(set(ja) | set(jb)) > 1 else math.nan
        ratio = f" | {_fmt(a['ratio'], 3)} → {_fmt(b['ratio'], 3)}" if planar else ""
        lines.append(f"| {m} | {a['success']}/{a['runs']} → {b['success']}/{b['runs']}"
                     f" | {_fmt(a['median_J'])} → {_fmt(b['median_J'])}"
                     f" | {_fmt(a['best_J'])} → {_fmt(b['best_J'])}{ratio}"
                     f" | {_fmt(a['cpu'], 3)} → {_fmt(b['cpu'], 3)} | {_pfmt(p)} |")
    return lines


def family_table(runs: list[dict[str, Any]], refs: dict[str, tuple[float, str]],
                 order: list[str]) -> list[str]:
    """One row per method over all generated maps: rates, median J / best known, L/L*."""
    by_method: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in runs:
        if "error" not in r:
            by_method[r["method"]].append(r)
    lines = ["| method | runs (maps) | feasible | success | median J / best known | L/L* "
             "| flown L/L* | median cpu s |", "|---|---|---|---|---|---|---|---|"]
    for m in _ordered(by_method, order):
        rs = by_method[m]
        ref = {r["scenario"]: refs.get(r["scenario"], (math.nan, ""))[0] for r in rs}
        feas = [r for r in rs if r["feasible"]]
        succ = [r for r in feas if r["J"] <= TARGET * ref[r["scenario"]]]
        rel = [r["J"] / ref[r["scenario"]] for r in rs if math.isfinite(ref[r["scenario"]])]
        ratio = [r["path_length"] / r["geodesic"] for r in feas if r.get("geodesic")]
        flown = [r["flown_length"] / r["geodesic"] for r in rs
                 if r.get("geodesic") and r.get("flown_feasible")]
        maps = len({r["scenario"] for r in rs})
        lines.append(f"| {m} | {len(rs)} ({maps}) | {len(feas)}/{len(rs)} | {len(succ)}/{len(rs)}"
                     f" | {_fmt(_median(rel), 3)} | {_fmt(_median(ratio), 3)}"
                     f" | {_fmt(_median(flown), 4)}"
                     f" | {_fmt(_median([r['cpu_s'] for r in rs]), 3)} |")
    return lines


def _ompl_group(r: dict[str, Any], maps: int) -> str:
    return f"family ({maps} maps)" if r["scenario"].startswith("disks-") else r["scenario"]


def _ompl_stats(rs: list[dict[str, Any]]) -> dict[str, Any]:
    found = [r for r in rs if r.get("found", r.get("feasible"))]
    ratio = [r["path_length"] / r["geodesic"] for r in found]
    return {"runs": len(rs), "returned": sum(bool(r.get("returned", r.get("found"))) for r in rs),
            "found": len(found), "ratio": _median(ratio), "best": min(ratio, default=math.nan),
            "length": _median([r["path_length"] for r in found]),
            "J": _median([r["J"] for r in found if "J" in r]),
            "wall": _median([r["time_s"] for r in rs])}


def _ompl_groups(records: list[dict[str, Any]]
                 ) -> dict[tuple[str, float], dict[str, list[dict[str, Any]]]]:
    """The OMPL records by (scenario, the family pooled; time budget), then by planner."""
    groups: dict[tuple[str, float], dict[str, list[dict[str, Any]]]] = defaultdict(
        lambda: defaultdict(list))
    maps = len({r["scenario"] for r in records if r["scenario"].startswith("disks-")})
    for r in records:
        groups[(_ompl_group(r, maps), r["budget_s"])][r["planner"]].append(r)
    return groups


def ompl_table(records: list[dict[str, Any]]) -> list[str]:
    """OMPL planners and the default pipeline at equal wall time: path length vs the geodesic,
    per scenario (the family pooled) and time budget."""
    groups = _ompl_groups(records)
    lines = ["| scenario | time budget s | planner | runs | returned | found (exact check)"
             " | median L/L* | best L/L* | median length | median J (our cost) | median wall s |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for (scn, budget), planners in sorted(groups.items()):
        for planner in sorted(planners, key=lambda p: (p == BASELINE, p)):
            s = _ompl_stats(planners[planner])
            name = f"**{planner}**" if planner == BASELINE else planner
            lines.append(f"| {scn} | {budget:g} | {name} | {s['runs']} | {s['returned']}/{s['runs']}"
                         f" | {s['found']}/{s['runs']} | {_fmt(s['ratio'], 4)}"
                         f" | {_fmt(s['best'], 4)} | {_fmt(s['length'])} | {_fmt(s['J'])}"
                         f" | {_fmt(s['wall'], 3)} |")
    return lines


def ompl_summary(records: list[dict[str, Any]]) -> list[str]:
    """Per scenario and time budget: the best OMPL planner (most found, then the lowest median
    L/L*) against the default pipeline."""
    groups = _ompl_groups(records)
    lines = ["| scenario | time budget s | best OMPL planner | its found | its median L/L*"
             " | uavplan found | uavplan median L/L* | uavplan median wall s |",
             "|---|---|---|---|---|---|---|---|"]
    for (scn, budget), planners in sorted(groups.items()):
        ompl = {p: _ompl_stats(rs) for p, rs in planners.items() if p != BASELINE}
        best = min(ompl, key=lambda p: (-ompl[p]["found"], ompl[p]["ratio"]
                                        if math.isfinite(ompl[p]["ratio"]) else math.inf),
                   default=None)
        ours = _ompl_stats(planners[BASELINE]) if BASELINE in planners else None
        cells = [scn, f"{budget:g}", best or "—"]
        for st in (ompl[best] if best else None, ours):
            cells += ["—", "—"] if st is None else [f"{st['found']}/{st['runs']}",
                                                     _fmt(st["ratio"], 4)]
        cells.append(_fmt(ours["wall"], 3) if ours else "—")
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def consistency(records: list[dict[str, Any]]) -> list[str]:
    """Lines that state, per scenario, whether every method saw the same objective and bounds."""
    prints: dict[str, set[tuple[str, int]]] = defaultdict(set)
    for r in records:
        if "fingerprint" in r:
            prints[r["scenario"]].add((r["fingerprint"], r["dims"]))
    out = []
    for scn, fps in sorted(prints.items()):
        state = "same objective for all methods" if len(fps) == 1 else "OBJECTIVE MISMATCH"
        out.append(f"- {scn}: {state} (fingerprint {', '.join(f for f, _ in sorted(fps))},"
                   f" dims {', '.join(str(d) for _, d in sorted(fps))})")
    return out


def cost_table(costs: list[dict[str, Any]]) -> list[str]:
    """Objective cost per path, batch vs one at a time (the newest measurement per scenario)."""
    newest = {c["scenario"]: c for c in costs if not c["scenario"].startswith("disks-")}
    lines = ["| scenario | batch of 90, CPU µs/path | objective_single, CPU µs/path | ratio |",
             "|---|---|---|---|"]
    for scn, c in sorted(newest.items()):
        lines.append(f"| {scn} | {c['batch_us']:.1f} | {c['single_us']:.1f}"
                     f" | {c['single_us'] / c['batch_us']:.1f} |")
    return lines


def _title(scn: str, bname: str, budget: int, rs: list[dict[str, Any]]) -> str:
    if bname == "cpu":
        cpu = next((r["cpu_budget_s"] for r in rs if r.get("cpu_budget_s")), math.nan)
        return (f"### {scn}, equal CPU time ({_fmt(cpu, 3)} s each: the default pipeline's"
                " median)")
    return f"### {scn}, budget {bname} ({budget} evaluations)"


def render(runs: list[dict[str, Any]], ompl: list[dict[str, Any]], order: list[str],
           skipped: dict[str, str], costs: list[dict[str, Any]] | None = None) -> str:
    """The whole markdown report for the records at hand."""
    newest = list({(r["method"], r["scenario"], r["budget"], r["seed"]): r for r in runs}.values())
    runs, ompl, dropped = latest(runs, ompl)
    refs = references(runs)
    out: list[str] = []
    if dropped:
        out += [f"({dropped} older or superseded run records set aside.)", ""]
    family = [r for r in runs if r["scenario"].startswith("disks-")]
    fixed = [r for r in runs if not r["scenario"].startswith("disks-")]
    keys = sorted({(r["scenario"], r["budget_name"], r["budget"]) for r in fixed})
    for scn, bname, budget in keys:
        ref, kind = refs.get(scn, (math.nan, "none feasible"))
        rs = [r for r in fixed if (r["scenario"], r["budget_name"]) == (scn, bname)]
        geo = rs[0].get("geodesic")
        geo_txt = f", geodesic L* = {geo:.3f}" if geo else ""
        versions = ", ".join(sorted({str(r.get("source", "?")) for r in rs}))
        # the reserve the +help rows ran with (the newest of them, as the tables keep)
        helped_rs = [r for r in rs if r.get("polish_reserve") is not None
                     and str(r["method"]).endswith("+help")]
        with_reserve = max(helped_rs, key=lambda r: str(r.get("date", "")), default=None)
        res_txt = "" if with_reserve is None else (
            f" Polish reserve of the +help rows: {with_reserve['polish_reserve']:.0f} evaluations"
            + (f" ({_fmt(with_reserve.get('polish_reserve_cpu_s', math.nan), 3)} CPU s)"
               if bname == "cpu" else "") + ".")
        out += [_title(scn, bname, budget, rs), "",
                f"Reference J = {_fmt(ref, 3)} ({kind}){geo_txt}. Source: {versions}.{res_txt}",
                ""]
        out += scenario_table(rs, ref, order) + [""]
        helped = help_table(rs, ref, order)
        if len(helped) > 2:
            out += [f"Bare vs +help ({scn}, {bname}): the same method from the pipeline's seeds"
                    " and with its polish.", ""] + helped + [""]
    for bname in sorted({r["budget_name"] for r in family}):
        rs = [r for r in family if r["budget_name"] == bname]
        out += [f"### Generated family (held out), budget {bname} ({rs[0]['budget']} evaluations)",
                "", "Reference per map: best feasible J any method found on it.", ""]
        out += family_table(rs, refs, order) + [""]
    if ompl:
        out += ["### OMPL vs uavplan at equal wall time (2D)", "",
                "Each OMPL planner plans and simplifies within the time budget; uavplan is"
                " plan(scenario, time_limit=t), its flown path compared. L* is the exact"
                " geodesic.", ""] + ompl_summary(ompl) + [""] + ompl_table(ompl) + [""]
    if costs and any(not c["scenario"].startswith("disks-") for c in costs):
        out += ["### Cost of one objective evaluation", ""] + cost_table(costs) + [""]
    out += ["### Same objective", ""] + consistency(newest) + [""]
    if skipped:
        out += ["### Skipped", ""] + [f"- {m}: {why}" for m, why in sorted(skipped.items())] + [""]
    return "\n".join(out)
