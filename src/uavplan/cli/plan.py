"""`uavplan plan`: plan a path and write its files, its report and (with --export, the part
it shares with `uavplan export` in .export) its missions."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import click

from ..airspace.distance_check import ALLOW_FLAG
from ..errors import UserError
from .common import EXIT_INFEASIBLE, check_finite, echo_json, metrics_line, print_summary
from .export import (
    echo_outcome,
    export_cmd,
    export_message,
    export_or_refuse,
    export_settings,
    export_summary,
    export_warnings,
)
from .options import (
    EXPORT_FLAGS,
    SEED,
    AlgorithmLabel,
    airspace_class_option,
    budget_options,
    check_batch,
    check_method,
    departure_option,
    echo_warnings,
    export_options,
    flag_name,
    given,
    load_for_cli,
    time_limit_option,
    zone_margin_option,
)

#: cli/__init__ registers both commands from here.
__all__ = ["export_cmd", "plan_cmd"]


def plan_json(result: Any, allow_distant_zones: bool) -> dict[str, Any]:
    """The plan.json of a plan: its dict, the scenario file as an absolute path (so that
    `export` and `report` find it from any folder) and the --allow-distant-zones it needed."""
    data = result.to_dict()
    recorded = data.get("scenario_file")
    if isinstance(recorded, str) and Path(recorded).is_file():
        data["scenario_file"] = str(Path(recorded).resolve())
    if allow_distant_zones:
        data["allow_distant_zones"] = True
    return data


def write_plan_outputs(result: Any, out_dir: Path, allow_distant_zones: bool = False) -> str:
    """plan.json, path.csv, smoothed.csv and plan.png of one plan, after removing the mission
    and report files an earlier plan left in out_dir; returns the plan's hash."""
    from ..export.provenance import plan_hash, present, remove
    from ..files import ensure_dir, write_atomic
    from ..model.path_csv import path_csv_text

    ensure_dir(out_dir)
    data = plan_json(result, allow_distant_zones)
    try:
        text = json.dumps(data, indent=1, allow_nan=False) + "\n"
    except ValueError:
        raise UserError("plan.json: the plan holds a number that is not finite (the input's"
                        " values overflow the arithmetic); nothing written") from None
    for old in present(out_dir):
        remove(old)
    write_atomic(out_dir / "plan.json", text)
    from ..model.schedule import point_times
    from ..model.timeline import is_timed

    scn = result.scenario
    for name, points in (("path.csv", result.path), ("smoothed.csv", result.smoothed.points)):
        times = point_times(scn, points) if is_timed(scn) else None
        write_atomic(out_dir / name, path_csv_text(points, scn.origin, times))
    try:
        from ..viz.mapplot import plan_figure
    except ImportError as exc:
        click.echo(f"plan.png skipped: plotting needs matplotlib (pip install 'uavplan[plot]'):"
                   f" {exc}", err=True)
        return plan_hash(data)
    write_atomic(out_dir / "plan.png", plan_figure(result))
    return plan_hash(data)


def write_plan_report(result: Any, out_dir: Path, sha256: str | None = None) -> Path:
    """DIR/report.html of one plan (recording the plan.json's hash when given)."""
    from ..files import write_atomic
    from .report import report_module, stamped

    out = out_dir / "report.html"
    write_atomic(out, stamped(report_module().plan_report(result), sha256))
    return out


@click.command("plan")
@click.argument("scenario")
@click.option("--algorithm", "-a", type=AlgorithmLabel(), default="cpfiba", show_default=True,
              help="A registered label, ALGO or ALGO:VARIANT (see `uavplan algorithms`).")
@click.option("--seed", type=SEED, default=0, show_default=True)
@budget_options
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default=None,
              help="Write plan.json, path.csv, smoothed.csv and plan.png here.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@click.option("--no-smooth", is_flag=True, help="Skip B-spline smoothing.")
@click.option("--variant", default=None,
              help="The algorithm's variant (CPFIBA: improved, the default, or paper as printed).")
@click.option("--export", "export_formats", default=None, metavar="FORMATS",
              help="Also write mission files into --out: any of plan,waypoints,geojson,kml"
                   " (none for an infeasible path unless --allow-infeasible).")
@click.option("--report", "with_report", is_flag=True,
              help="Also write the interactive DIR/report.html (needs --out).")
@click.option("--no-seed", is_flag=True, help="Skip the seed stage (distinct start routes).")
@click.option("--no-band", is_flag=True,
              help="Skip the band stage (the initial population drawn taut).")
@click.option("--no-polish", is_flag=True, help="Skip the polish stage (local refinement).")
@click.option("--timed-seeds/--no-timed-seeds", default=None,
              help="Add (or leave out) the seed stage's time-aware variants: routes around the"
                   " timed zones and moving threats the seeds meet (2D; default: the planner's,"
                   " docs/time.md).")
@click.option("--max-evals", type=click.IntRange(min=1), default=None,
              help="Evaluation budget of all stages together.")
@time_limit_option(None, "Wall-clock limit of the whole pipeline.")
@zone_margin_option
@click.option(ALLOW_FLAG, "allow_distant_zones", is_flag=True,
              help="Accept zone files whose zones all lie far from the flight (see"
                   " docs/airspace.md: swapped [lat, lon]).")
@export_options
@airspace_class_option
@departure_option
def plan_cmd(scenario: str, **opt: Any) -> None:
    """Plan a path with a registered algorithm, smooth it, and report (exit 3 if infeasible)."""
    from ..files import check_writable
    from ..model.reachability import check_reachable
    from ..planning.planner import plan, warm_up

    ctx = click.get_current_context()
    out_dir = Path(opt["out_dir"]) if opt["out_dir"] else None
    exporting = opt["export_formats"] is not None
    for flag, wanted in (("--export", exporting), ("--report", opt["with_report"])):
        if wanted and out_dir is None:
            raise UserError(f"{flag}: needs --out DIR (the files are written there)")
    if not exporting:
        for name in EXPORT_FLAGS:
            if given(ctx, name):
                raise UserError(f"{flag_name(ctx, name)}: only with --export (it sets how mission"
                                f" files are written)")
    algorithm = check_method(opt["algorithm"], opt["variant"], opt["population"])
    scn = load_for_cli(scenario, opt["airspace_classes"], opt["zone_margin"],
                       opt["departure"], opt["allow_distant_zones"])
    if opt["speed"] is not None:  # the metrics (flight time) at the speed the mission will fly
        scn = replace(scn, speed=opt["speed"])
    check_batch(opt["population"], opt["waypoints"] or scn.waypoints)
    options = export_settings(scn, opt, opt["export_formats"]) if exporting else None
    check_reachable(scn)
    if out_dir is not None:
        check_writable(out_dir)
    echo_warnings(scn)
    from ..planning.stages import Stages, parse_method

    staged = "+" in algorithm
    stages = parse_method(algorithm).stages if staged else Stages.default()
    stages = stages.without(*(name for name in ("seed", "band", "polish")
                              if opt[f"no_{name}"]))
    if opt["time_limit"] is not None:  # start-up, before the deadline's clock
        warm_up(scn)
    result = plan(scn, algorithm=algorithm, seed=opt["seed"], population=opt["population"],
                  iterations=opt["iterations"], waypoints=opt["waypoints"],
                  smooth=not opt["no_smooth"], stages=stages, max_evals=opt["max_evals"],
                  time_limit=opt["time_limit"],
                  **({} if opt["timed_seeds"] is None else {"timed_seeds": opt["timed_seeds"]}))
    out = result.to_dict()
    check_finite(out, "the planned path")
    lines, refused, warnings, sha256 = [], None, [], None
    if out_dir is not None:
        sha256 = write_plan_outputs(result, out_dir, opt["allow_distant_zones"])
        lines.append(f"written      {out_dir}/plan.json, path.csv, smoothed.csv, plan.png")
    if opt["with_report"]:
        lines.append(f"report       {write_plan_report(result, out_dir, sha256)}")
    if options is not None:
        options = replace(options, plan_sha256=sha256)
        export, refused = export_or_refuse(result, out_dir, options)
        out["exported"] = {} if export is None else {f: str(p) for f, p in export.files.items()}
        out["export"] = {"refused": refused} if export is None else export_summary(export)
        if export is not None:
            lines.append(export_message(export))
            warnings = export_warnings(export)
    if opt["as_json"]:
        echo_json(out)
    else:
        print_summary(out)
        click.echo(metrics_line(out["metrics"], scn))
        for line in lines:
            click.echo(line)
    echo_outcome(warnings, refused)
    if not result.feasible:
        if not opt["as_json"]:
            click.echo("no feasible path found: the best path is reported with its violations",
                       err=True)
        raise SystemExit(EXIT_INFEASIBLE)
