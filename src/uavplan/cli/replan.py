"""`uavplan replan`: a continuation of an earlier plan from a state in flight, with airspace
added, within a deadline (exit 3 with the safe fallback when none is found)."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import click

from ..errors import UserError
from .common import EXIT_INFEASIBLE, check_finite, echo_json, metrics_line, print_summary
from .export import echo_outcome, export_message, export_or_refuse, export_settings, export_warnings
from .options import EXPORT_FLAGS, SEED, export_options, flag_name, given, time_limit_option


@click.command("replan")
@click.argument("plan_file", metavar="PLAN.json", type=click.Path())
@click.option("--at", "at_s", type=float, default=None, metavar="SECONDS",
              help="The state: where the plan's flown path is SECONDS after departure (at"
                   " cruise speed), heading along it.")
@click.option("--from", "from_state", default=None, metavar="LAT,LON,ALT,T",
              help="The state given directly: lat,lon[,alt],t in wgs84 scenarios, x,y[,z],t"
                   " in local ones (t: seconds after departure; the heading is the plan's at t).")
@click.option("--add", "added", multiple=True, type=click.Path(), metavar="FILE",
              help="An airspace file to add (GeoJSON, KML, QGroundControl .plan); repeatable.")
@time_limit_option(1.0, "Wall-clock deadline of the replan, reading the added files included.")
@click.option("--seed", type=SEED, default=0, show_default=True)
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default=None,
              help="Write plan.json (with the replan record), path.csv, smoothed.csv, plan.png.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@click.option("--export", "export_formats", default=None, metavar="FORMATS",
              help="Also write mission files of the continuation into --out.")
@export_options
def replan_cmd(plan_file: str, **opt: Any) -> None:
    """Replan from a state in flight with new airspace, within a deadline (exit 3 if no
    feasible continuation was found: the fallback is reported)."""
    from ..files import check_writable
    from ..planning.planfile import read_plan
    from ..planning.planner import warm_up
    from ..planning.replan import replan

    entered = time.perf_counter()
    ctx = click.get_current_context()
    out_dir = Path(opt["out_dir"]) if opt["out_dir"] else None
    exporting = opt["export_formats"] is not None
    if exporting and out_dir is None:
        raise UserError("--export: needs --out DIR (the files are written there)")
    if not exporting:
        for name in EXPORT_FLAGS:
            if given(ctx, name):
                raise UserError(f"{flag_name(ctx, name)}: only with --export")
    limit = opt["time_limit"]
    if (opt["at_s"] is None) == (opt["from_state"] is None):
        raise UserError("give the state with exactly one of --at SECONDS and --from LAT,LON,ALT,T")
    original = read_plan(plan_file)
    for f in opt["added"]:
        if not Path(f).is_file():
            raise UserError(f"--add: {f}: no such file")
    state = _state(original, opt)
    if out_dir is not None:
        check_writable(out_dir)
    options = export_settings(original.scenario, opt, opt["export_formats"]) if exporting else None
    # The deadline is the replan's own (reading plan.json and start-up are reported apart).
    warm_up(original.scenario)
    startup_s = time.perf_counter() - entered  # the command's start-up: reading, kernels
    result = replan(original, state, tuple(opt["added"]), time_limit=limit, seed=opt["seed"])
    out = _output(result)
    out["replan"]["startup_s"] = startup_s
    if result.continuation is not None:
        check_finite(out, "the continuation")
    lines, refused, warnings = [], None, []
    cont = result.continuation
    if out_dir is not None and cont is not None:
        from .plan import write_plan_outputs

        write_plan_outputs(cont, out_dir)
        from ..files import write_atomic

        write_atomic(out_dir / "plan.json", json.dumps(out, indent=1) + "\n")
        lines.append(f"written      {out_dir}/plan.json, path.csv, smoothed.csv, plan.png")
    if options is not None and cont is not None:
        export, refused = export_or_refuse(cont, out_dir, options)
        if export is not None:
            lines.append(export_message(export))
            warnings = export_warnings(export)
    fb = result.fallback
    fallback = (f"fallback     {fb.kind} at {_fmt(fb.center)}"
                f"{f', radius {fb.radius:g} m' if fb.kind == 'loiter' else ''}:"
                f" {'feasible' if fb.feasible else 'INFEASIBLE (' + fb.why + ')'}")
    if opt["as_json"]:
        echo_json(out)
    else:
        click.echo(f"replan       from {_fmt(state.position)} at {state.time_s:.1f} s,"
                   f" heading {state.to_dict()['heading_deg']:.1f}°, {len(result.added)} files"
                   f" added (read in {result.read_s:.3f} s): {result.time_s:.3f} s wall,"
                   f" {result.attempts} attempt(s); start-up {startup_s:.3f} s apart")
        if cont is not None:
            print_summary(out)
            click.echo(metrics_line(out["metrics"], cont.scenario))
        click.echo(fallback)
        for line in lines:
            click.echo(line)
    echo_outcome(warnings, refused)
    if not result.feasible:
        click.echo(f"no feasible continuation found within {limit:g} s; {fallback.split(maxsplit=1)[1]}",
                   err=True)
        raise SystemExit(EXIT_INFEASIBLE)


def _state(original: Any, opt: dict[str, Any]) -> Any:
    """The state from --at, or from --from (heading: the plan's at that time)."""
    from ..planning.replan import FlightState, state_at
    from ..terrain.wgs84 import geodetic_to_local

    if opt["at_s"] is not None:
        return state_at(original, opt["at_s"])
    scn = original.scenario
    try:
        values = [float(v) for v in opt["from_state"].split(",")]
    except ValueError:
        raise UserError(f"--from: expected comma-separated numbers, got {opt['from_state']!r}"
                        ) from None
    if len(values) != scn.dim + 1 or not all(math.isfinite(v) for v in values):
        shape = "lat,lon" if scn.coordinates == "wgs84" else "x,y"
        raise UserError(f"--from: expected {shape}{',alt' if scn.dim == 3 else ''},t"
                        f" ({scn.dim + 1} finite numbers) for this {scn.dim}D scenario")
    *position, t = values
    if scn.coordinates == "wgs84":
        if not (-90 <= position[0] <= 90 and -180 <= position[1] <= 180):
            raise UserError("--from: latitude must be in [-90, 90] and longitude in [-180, 180]")
        x, y, _ = geodetic_to_local(*(float(v) for v in position[:2]), 0.0, scn.origin)
        position[:2] = float(x), float(y)
    planned = state_at(original, t)
    return FlightState(tuple(position), planned.heading, t)


def _output(result: Any) -> dict[str, Any]:
    """plan.json of the continuation with its replan record (or the record alone)."""
    body = result.continuation.to_dict() if result.continuation is not None else {
        "feasible": False}
    body["replan"] = result.record()
    body["time_s"] = result.time_s  # the replan's own wall time, start-up excluded
    return body


def _fmt(p: Any) -> str:
    """A position as (x, y[, z]) with two decimals."""
    return "(" + ", ".join(f"{v:.2f}" for v in p) + ")"
