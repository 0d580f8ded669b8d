"""`uavplan export`, and the mission-file part `plan --export` shares: the export flags as
ExportOptions, the export itself, and its lines of output."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from ..errors import UserError
from ..model.scenario import Scenario
from .common import EXIT_INFEASIBLE
from .options import (
    airspace_class_option,
    echo_warnings,
    export_options,
    load_for_cli,
    zone_margin_option,
)


def export_settings(scn: Scenario, opt: dict[str, Any], formats: str) -> Any:
    """The ExportOptions of the command line, resolved for the scenario and checked before any
    work (an origin; 2D-only options in 3D; terrain altitudes need a terrain; AMSL altitudes of
    a 2D plan need --home-altitude)."""
    from ..export import ExportOptions
    from ..export.mission import check_export
    from ..terrain.wgs84 import parse_origin

    speed = opt["speed"]
    origin = parse_origin(opt["origin"]) if opt["origin"] else None
    if origin is not None and scn.origin is not None and origin != scn.origin and \
            abs(origin[0] - scn.origin[1]) < 1e-6 and abs(origin[1] - scn.origin[0]) < 1e-6:
        raise UserError(f"--origin: {opt['origin']} is the scenario's origin"
                        f" ({scn.origin[0]:g}, {scn.origin[1]:g}) with latitude and longitude"
                        f" swapped: --origin is LAT,LON")
    options = ExportOptions(formats=formats, origin=origin,
                            altitude_mode=opt["altitude_mode"], tolerance=opt["tolerance"],
                            altitude=opt["altitude"], home_altitude=opt["home_altitude"],
                            allow_infeasible=opt["allow_infeasible"], firmware=opt["firmware"],
                            vehicle=opt["vehicle"], cruise_speed=speed, hover_speed=speed,
                            change_speed=speed is not None, fence=not opt["no_fence"],
                            glide_slope=opt["glide_slope"],
                            intent_volumes=opt["intent_volumes"],
                            intent_buffer=opt["intent_buffer"])
    return check_export(scn, options)


def export_message(export: Any) -> str:
    """The one-line summary of what an export wrote, with each file's altitude frame."""
    p = export.path
    home = (f"home {export.home:.2f} m AMSL" if export.home_known
            else "home's AMSL height not given")
    files = ", ".join(f"{path} ({export.options.frame(fmt)})" for fmt, path in export.files.items())
    status = "" if p.feasible else "INFEASIBLE "
    return (f"exported     {len(p.points)} waypoints ({status}{p.source} path, cross-track"
            f" tolerance {p.tolerance:.3g} m, {home}): {files}")


def export_warning(export: Any) -> str:
    """The loud one-line warning of an export of a path that fails its constraints."""
    from ..export.mission import violation_text

    p = export.path
    return (f"uavplan: WARNING: the exported {p.source} path is INFEASIBLE"
            f" ({violation_text(p.violations)}): {', '.join(map(str, export.files.values()))}"
            f" must not be flown as planned")


def fence_warning(export: Any) -> str | None:
    """The one-line warning that the path enters some of the .plan's fence items (flying under
    or over a zone or a sphere, which QGC's fence cannot bound in height), or None."""
    if not export.fence_crossed:
        return None
    return (f"uavplan: WARNING: the path passes under or over {', '.join(export.fence_crossed)},"
            f" whose geofence items in {export.files['plan']} have no floor or top (QGC's fence"
            f" cannot bound them in height): an autopilot enforcing that fence sees a breach;"
            f" remove those items or export with --no-fence")


def export_summary(export: Any) -> dict[str, Any]:
    """The JSON of an export: files, feasibility, altitude frames, home, fence items crossed."""
    return {"files": {fmt: str(p) for fmt, p in export.files.items()},
            "feasible": export.path.feasible, "source": export.path.source,
            "altitudes": {fmt: export.options.frame(fmt) for fmt in export.files},
            "home_amsl_m": export.home if export.home_known else None,
            "removed": [str(p) for p in export.removed],
            "fence_crossed": list(export.fence_crossed)}


def export_or_refuse(result: Any, out_dir: Path, options: Any) -> tuple[Any, str | None]:
    """Export a plan's missions: (the Export, None), or (None, why no file was written) when
    the path fails its constraints and --allow-infeasible was not given."""
    from ..export.mission import InfeasibleMissionError, export_plan

    try:
        return export_plan(result, out_dir, options), None
    except InfeasibleMissionError as exc:
        return None, str(exc)


def echo_outcome(warnings: list[str], refused: str | None) -> None:
    """An export's warnings on stderr, then exit 3 when it refused to write a mission (the
    path fails its constraints): what `plan --export` and `replan --export` end with."""
    for warning in warnings:
        click.echo(warning, err=True)
    if refused:
        click.echo(f"uavplan: {refused}", err=True)
        raise SystemExit(EXIT_INFEASIBLE)


def export_warnings(export: Any) -> list[str]:
    """The warnings of an export on stderr: an infeasible path, a fence the path crosses."""
    infeasible = None if export.path.feasible else export_warning(export)
    return [w for w in (infeasible, fence_warning(export)) if w]


@click.command("export")
@click.argument("plan_file", metavar="PLAN.json", type=click.Path())
@click.option("--format", "formats", required=True, metavar="FORMATS",
              help="Any of plan,waypoints,geojson,kml (comma-separated).")
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default=None,
              help="Folder for the files (default: the plan's folder).")
@zone_margin_option
@export_options
@airspace_class_option
def export_cmd(plan_file: str, formats: str, out_dir: str | None, **opt: Any) -> None:
    """Export an earlier plan (plan.json) as QGroundControl / MAVLink / GeoJSON / KML files,
    after checking its path against the scenario again (exit 3, no file, if it fails)."""
    from dataclasses import replace

    from ..export.provenance import is_file, remove, stale
    from ..planning.planfile import plan_file_hash, read_plan

    result = read_plan(plan_file, opt.pop("zone_margin"))
    if opt["airspace_classes"]:  # the scenario read again with the plan's class filter
        scn = load_for_cli(result.scenario.source, opt["airspace_classes"],
                           result.scenario.constraints.zone_margin)
        result = replace(result, scenario=scn.with_waypoints(result.scenario.waypoints))
    sha256 = plan_file_hash(plan_file)
    options = replace(export_settings(result.scenario, opt, formats), plan_sha256=sha256)
    echo_warnings(result.scenario)
    folder = Path(out_dir) if out_dir else Path(plan_file).parent
    beside = folder / "plan.json"
    if is_file(beside) and plan_file_hash(beside) != sha256:
        raise UserError(f"--out: {folder} holds another plan's plan.json; its mission files"
                        f" must belong to it: export into another folder")
    export, refused = export_or_refuse(result, folder, options)
    written = set() if export is None else {p.name for p in export.files.values()}
    for old in stale(folder, sha256, written, is_file(beside)):  # another plan's files
        remove(old)
    if export is None:
        click.echo(f"uavplan: {refused}", err=True)
        raise SystemExit(EXIT_INFEASIBLE)
    click.echo(export_message(export))
    for warning in export_warnings(export):
        click.echo(warning, err=True)
