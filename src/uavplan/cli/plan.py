"""`uavplan plan` and `uavplan export`: plan a path and write its files and missions."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click

from ..errors import UserError
from ..model.scenario import Scenario
from ..model.scenario_file import load_scenario
from .common import EXIT_INFEASIBLE, echo_json, print_summary
from .options import AlgorithmLabel, budget_options, export_options


def export_settings(scn: Scenario, formats: str, origin: str | None, altitude_mode: str | None,
                    tolerance: float | None, altitude: float | None) -> Any:
    """The ExportOptions of the command line, checked before any work (needs an origin)."""
    from ..export import ExportOptions
    from ..export.mission import mission_origin
    from ..model.wgs84 import parse_origin

    options = ExportOptions(formats=formats, origin=parse_origin(origin) if origin else None,
                            altitude_mode=altitude_mode, tolerance=tolerance,
                            **({} if altitude is None else {"altitude": altitude}))
    mission_origin(scn, options)
    return options


def export_message(written: dict[str, Path], path: Any, options: Any) -> str:
    """The one-line summary of what an export wrote."""
    return (f"exported     {len(path.points)} waypoints ({path.source} path, cross-track"
            f" tolerance {path.tolerance:.3g} m, {options.altitude_mode} altitudes):"
            f" {', '.join(str(p) for p in written.values())}")


def write_plan_outputs(result: Any, out_dir: Path) -> None:
    """plan.json, path.csv, smoothed.csv and plan.png of one plan."""
    from ..files import path_csv_text, write_atomic

    out_dir.mkdir(parents=True, exist_ok=True)
    write_atomic(out_dir / "plan.json", json.dumps(result.to_dict(), indent=1) + "\n")
    write_atomic(out_dir / "path.csv", path_csv_text(result.path))
    write_atomic(out_dir / "smoothed.csv", path_csv_text(result.smoothed.points))
    try:
        from ..viz.mapplot import plan_figure
    except ImportError as exc:
        click.echo(f"plan.png skipped: plotting needs matplotlib (pip install 'uavplan[plot]'):"
                   f" {exc}", err=True)
        return
    write_atomic(out_dir / "plan.png", plan_figure(result))


def write_plan_report(result: Any, out_dir: Path) -> Path:
    """DIR/report.html of one plan."""
    from ..files import write_atomic
    from .report import report_module

    out = out_dir / "report.html"
    write_atomic(out, report_module().plan_report(result))
    return out


@click.command("plan")
@click.argument("scenario")
@click.option("--algorithm", "-a", type=AlgorithmLabel(), default="cpfiba", show_default=True,
              help="A registered label, ALGO or ALGO:VARIANT (see `uavplan algorithms`).")
@click.option("--seed", type=int, default=0, show_default=True)
@budget_options
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default=None,
              help="Write plan.json, path.csv, smoothed.csv and plan.png here.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@click.option("--no-smooth", is_flag=True, help="Skip B-spline smoothing.")
@click.option("--variant", default=None,
              help="The algorithm's variant (CPFIBA: improved, the default, or paper as printed).")
@click.option("--export", "export_formats", default=None, metavar="FORMATS",
              help="Also write mission files into --out: any of plan,waypoints,geojson,kml.")
@click.option("--report", "with_report", is_flag=True,
              help="Also write the interactive DIR/report.html (needs --out).")
@click.option("--no-seed", is_flag=True, help="Skip the seed stage (distinct start routes).")
@click.option("--no-band", is_flag=True,
              help="Skip the band stage (the initial population drawn taut).")
@click.option("--no-polish", is_flag=True, help="Skip the polish stage (local refinement).")
@click.option("--max-evals", type=click.IntRange(min=1), default=None,
              help="Evaluation budget of all stages together.")
@click.option("--time-limit", type=click.FloatRange(min=0, min_open=True), default=None,
              metavar="SECONDS", help="Wall-clock limit of the whole pipeline.")
@export_options
def plan_cmd(scenario: str, **opt: Any) -> None:
    """Plan a path with a registered algorithm, smooth it, and report (exit 3 if infeasible)."""
    from ..planning.planner import plan

    out_dir = Path(opt["out_dir"]) if opt["out_dir"] else None
    for flag, wanted in (("--export", opt["export_formats"]), ("--report", opt["with_report"])):
        if wanted and out_dir is None:
            raise UserError(f"{flag}: needs --out DIR (the files are written there)")
    scn = load_scenario(scenario)
    options = None
    if opt["export_formats"] is not None:
        options = export_settings(scn, opt["export_formats"], opt["origin"],
                                  opt["altitude_mode"], opt["tolerance"], opt["altitude"])
    from ..planning.stages import Stages, parse_method

    algorithm = opt["algorithm"]
    base, *given = algorithm.split("+")
    if opt["variant"] is not None:
        base = f"{base.partition(':')[0]}:{opt['variant']}"
    stages = parse_method("+".join([base, *given])).stages if given else Stages.default()
    stages = stages.without(*(name for name in ("seed", "band", "polish")
                              if opt[f"no_{name}"]))
    result = plan(scn, algorithm=base, seed=opt["seed"], population=opt["population"],
                  iterations=opt["iterations"], waypoints=opt["waypoints"],
                  smooth=not opt["no_smooth"], stages=stages, max_evals=opt["max_evals"],
                  time_limit=opt["time_limit"])
    out = result.to_dict()
    lines = []
    if out_dir is not None:
        write_plan_outputs(result, out_dir)
        lines.append(f"written      {out_dir}/plan.json, path.csv, smoothed.csv, plan.png")
    if opt["with_report"]:
        lines.append(f"report       {write_plan_report(result, out_dir)}")
    if options is not None:
        from ..export.mission import export_plan

        written, path = export_plan(result, out_dir, options)
        out["exported"] = {fmt: str(p) for fmt, p in written.items()}
        lines.append(export_message(written, path, options.for_dimension(scn.dim)))
    if opt["as_json"]:
        echo_json(out)
    else:
        print_summary(out)
        for line in lines:
            click.echo(line)
    if not result.feasible:
        if not opt["as_json"]:
            click.echo("no feasible path found: the best path is reported with its violations",
                       err=True)
        raise SystemExit(EXIT_INFEASIBLE)


@click.command("export")
@click.argument("plan_file", metavar="PLAN.json", type=click.Path())
@click.option("--format", "formats", required=True, metavar="FORMATS",
              help="Any of plan,waypoints,geojson,kml (comma-separated).")
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default=None,
              help="Folder for the files (default: the plan's folder).")
@export_options
def export_cmd(plan_file: str, formats: str, out_dir: str | None, origin: str | None,
               altitude_mode: str | None, tolerance: float | None, altitude: float | None) -> None:
    """Export an earlier plan (plan.json) as QGroundControl / MAVLink / GeoJSON / KML files."""
    from ..export.mission import export_plan
    from ..planning.planfile import read_plan

    result = read_plan(plan_file)
    options = export_settings(result.scenario, formats, origin, altitude_mode, tolerance,
                              altitude)
    folder = Path(out_dir) if out_dir else Path(plan_file).parent
    written, path = export_plan(result, folder, options)
    click.echo(export_message(written, path, options.for_dimension(result.scenario.dim)))
