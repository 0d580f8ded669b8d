"""`uavplan scenarios`, `uavplan info`, `uavplan evaluate` and `uavplan algorithms`."""

from __future__ import annotations

import math
from typing import Any

import click
import numpy as np

from ..errors import UserError
from ..model.scenario import Scenario
from ..model.scenario_file import builtin_names, load_scenario
from .common import check_finite, echo_json, metrics_line, print_summary
from .options import (
    airspace_class_option,
    departure_option,
    echo_warnings,
    load_for_cli,
    zone_margin_option,
)

#: Zones `info` lists one per line (the JSON lists them all).
LISTED_ZONES = 20


@click.command("scenarios")
def scenarios_cmd() -> None:
    """List the built-in scenarios."""
    for name in builtin_names():
        click.echo(f"{name:12s} {load_scenario(name).description}")


@click.command("algorithms")
@click.option("--markdown", is_flag=True, help="The table docs/algorithms.md shows.")
def algorithms_cmd(markdown: bool) -> None:
    """List the registered algorithms and their variants (the labels plan and compare take)."""
    from ..optimize import algorithms
    from ..optimize.registry import markdown_table

    if markdown:
        click.echo(markdown_table(), nl=False)
        return
    for spec in algorithms().values():
        click.echo(f"{spec.name:14s} {spec.doc}")
        for v in spec.variants[1:]:
            click.echo(f"{spec.name + ':' + v.name:14s} {v.doc}")


def scenario_info(scn: Scenario) -> dict[str, Any]:
    """The facts `uavplan info` reports."""
    from ..airspace.geodesic import MAX_EXACT_DISKS
    from ..model.schedule import time_feasibility
    from ..model.shortest import scenario_geodesic_why

    geo, why = scenario_geodesic_why(scn)
    kind = None if geo is None else "exact" if geo.exact else (
        f"upper bound (restricted tangent graph, K > {MAX_EXACT_DISKS});"
        f" the exact length is at least {geo.lower_bound:.3f}")
    if why:
        kind = f"not computed: {why}"
    margin = scn.constraints.zone_margin
    if kind is not None and not why and margin > 0 and (scn.zones or scn.threats
                                                        or scn.area_polygon):
        shrunk = ", the area polygon shrunk by it" if scn.area_polygon else ""
        kind += f", around the zones and circles grown by the zone margin of {margin:g} m{shrunk}"
    return {
        "name": scn.name,
        "description": scn.description,
        "dimension": scn.dim,
        "start": list(scn.start),
        "goal": list(scn.goal),
        "threats": len(scn.threats),
        "zones_read": f"{len(scn.zones) + scn.dropped_zones} read, {len(scn.zones)} relevant"
                 f" (touching the flight area)",
        "zone_margin": scn.constraints.zone_margin,
        "waypoints": scn.waypoints,
        "area": [list(scn.area[0]), list(scn.area[1])],
        "straight_length": math.dist(scn.start, scn.goal),
        "geodesic_length": None if geo is None else geo.length,
        "geodesic_kind": kind,
        "reference_cost": scn.reference_cost,
        "origin": list(scn.origin) if scn.origin else None,
        "zones": [zone_facts(z) for z in scn.zones],
        "shown_zones": [zone_facts(z) for z in scn.advisory_zones],
        "departure": scn.departure,
        "timed_zones": len(scn.dynamic.zones),
        "moving_threats": len(scn.dynamic.threats),
        "intent_volumes": len(scn.dynamic.intents),
        "time": None if not scn.dynamic else time_feasibility(
            scn, geo.points if geo is not None else np.array([scn.start, scn.goal])),
    }


def zone_facts(zone: Any) -> dict[str, Any]:
    """A zone's name, class or restriction, floor, top and times of applicability."""
    return {"name": zone.name, "kind": zone.kind, "floor": zone.floor, "top": zone.top,
            "applicability": [applicability_text(a) for a in zone.applicability]}


def applicability_text(item: Any) -> str:
    """One ED-269 applicability item in a few words."""
    if item.permanent:
        return "permanent"
    days = "; ".join(f"{','.join(p.days) or 'every day'} {p.start or '00:00'}-{p.end or '24:00'}"
                     for p in item.periods)
    return f"{item.start or '…'} to {item.end or '…'}" + (f" ({days})" if days else "")


def zone_lines(label: str, zones: list[dict[str, Any]]) -> list[str]:
    """`info`'s lines for a list of zones: a count, then up to LISTED_ZONES of them."""
    if not zones:
        return []
    lines = [f"{label:16s} {len(zones)}"]
    for z in zones[:LISTED_ZONES]:
        band = " ".join(f"{k} {z[k]:g} m" for k in ("floor", "top") if z[k] is not None)
        when = f"; applies {' | '.join(z['applicability'])}" if z["applicability"] else ""
        lines.append(f"  {z['name']}" + (f" [{z['kind']}]" if z["kind"] else "")
                     + (f" {band}" if band else "") + when)
    if len(zones) > LISTED_ZONES:
        lines.append(f"  … and {len(zones) - LISTED_ZONES} more (--json lists them all)")
    if any(z["applicability"] for z in zones):
        lines.append("  zones with times of applicability are treated as always active (the"
                     " scenario has no departure time; with one they apply only then)")
    return lines


@click.command("info")
@click.argument("scenario")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@airspace_class_option
@zone_margin_option
@departure_option
@click.option("--allow-distant-zones", is_flag=True,
              help="Accept zone files whose zones all lie far from the flight (docs/airspace.md).")
def info_cmd(scenario: str, as_json: bool, airspace_classes: tuple[str, ...],
             zone_margin: float | None, departure: str | None, allow_distant_zones: bool
             ) -> None:
    """Describe a scenario: geometry, straight-line and exact shortest lengths, its zones,
    and whether its route is clear in time."""
    scn = load_for_cli(scenario, airspace_classes, zone_margin, departure, allow_distant_zones)
    info = scenario_info(scn)
    echo_warnings(scn)
    if as_json:
        echo_json(info)
        return
    time = info.pop("time")
    zones, shown = info.pop("zones"), info.pop("shown_zones")
    for key, value in info.items():
        if isinstance(value, float):
            value = f"{value:.3f}"
        click.echo(f"{key:16s} {value if value is not None else '-'}")
    for line in zone_lines("zones", zones) + zone_lines("shown, not avoided", shown):
        click.echo(line)
    if time is not None:
        click.echo(f"{'time':16s} {time_line(time)}")


def time_line(time: dict[str, Any]) -> str:
    """One line on how the shortest route meets the time constraints."""
    if time["at_cruise_speed"]:
        return "the shortest route is clear in time at cruise speed"
    wait, speed = time["by_waiting"], time["by_speed"]
    ways = []
    if wait["feasible"]:
        ways.append(f"by waiting {wait['wait_s']:g} s in all"
                    + ("" if wait["allowed"] else " (needs [vehicle] allow_wait = true)"))
    if speed["feasible"]:
        ways.append(f"at {speed['speed']:.3g} m/s"
                    + ("" if speed["allowed"] else " (needs [vehicle] min_speed/max_speed)"))
    if not ways:
        return ("the shortest route is blocked in time: neither waiting nor a constant speed"
                f" in [{speed['range'][0]:.3g}, {speed['range'][1]:.3g}] m/s clears it; a"
                " detour is needed")
    return "the shortest route is blocked in time at cruise speed; it is clear " + \
        " or ".join(ways)


@click.command("evaluate")
@click.argument("scenario")
@click.option("--path", "path_file", required=True, type=click.Path(),
              help="CSV with header x,y (or x,y,z); first row start, last row goal.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@click.option("--smooth", is_flag=True, help="Also smooth the path (Section 3.4) and report it.")
@zone_margin_option
@departure_option
def evaluate_cmd(scenario: str, path_file: str, as_json: bool, smooth: bool,
                 zone_margin: float | None, departure: str | None) -> None:
    """Score a path: cost breakdown, violations, feasibility and flight metrics."""
    from ..model.cost import CostModel
    from ..model.path_csv import read_path_csv
    from ..model.schedule import point_times
    from ..planning.metrics import flight_metrics

    scn = load_for_cli(scenario, (), zone_margin, departure)
    points = read_path_csv(path_file, scn)
    model = CostModel(scn)
    out = model.evaluate(points[None]).row(0)
    out["metrics"] = flight_metrics(scn, points).to_dict()
    out["departure"] = scn.departure
    out["times"] = point_times(scn, points).tolist()
    check_finite(out, str(path_file))
    if smooth:
        from ..limits import MAX_SMOOTH_POINTS
        from ..planning.smoothing import smooth_path

        if len(points) > MAX_SMOOTH_POINTS:
            raise UserError(f"--smooth: {path_file} has {len(points)} points; smoothing is for"
                            f" polylines of at most {MAX_SMOOTH_POINTS} points (a planned"
                            f" path's D + 2)")

        s = smooth_path(model, points)
        out["smoothed"] = {"points": s.points.tolist(), "length": s.length,
                           "feasible": s.feasible, "method": s.method}
    if as_json:
        echo_json(out)
    else:
        metrics = out.pop("metrics")
        print_summary(out)
        click.echo(metrics_line(metrics, scn))
