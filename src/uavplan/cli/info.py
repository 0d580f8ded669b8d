"""`uavplan scenarios`, `uavplan info`, `uavplan evaluate` and `uavplan algorithms`."""

from __future__ import annotations

import math
from typing import Any

import click

from ..errors import UserError
from ..model.scenario import Scenario
from ..model.scenario_file import builtin_names, load_scenario
from .common import check_finite, echo_json, metrics_line, print_summary
from .options import load_with_margin, zone_margin_option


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
    from ..airspace.geodesic import MAX_EXACT_DISKS, MAX_POLYGON_VERTICES
    from ..model.shortest import polygon_vertices, scenario_geodesic_result

    geo = scenario_geodesic_result(scn)
    vertices = polygon_vertices(scn)
    kind = None if geo is None else "exact" if geo.exact else (
        f"upper bound (restricted tangent graph, K > {MAX_EXACT_DISKS});"
        f" the exact length is at least {geo.lower_bound:.3f}")
    margin = scn.constraints.zone_margin
    if kind is not None and margin > 0 and (scn.zones or scn.threats or scn.area_polygon):
        shrunk = ", the area polygon shrunk by it" if scn.area_polygon else ""
        kind += f", around the zones and circles grown by the zone margin of {margin:g} m{shrunk}"
    if scn.dim == 2 and vertices > MAX_POLYGON_VERTICES:
        kind = (f"not computed: {vertices} zone vertices, over the tangent graph's limit of"
                f" {MAX_POLYGON_VERTICES}")
    return {
        "name": scn.name,
        "description": scn.description,
        "dimension": scn.dim,
        "start": list(scn.start),
        "goal": list(scn.goal),
        "threats": len(scn.threats),
        "zone_margin": scn.constraints.zone_margin,
        "waypoints": scn.waypoints,
        "area": [list(scn.area[0]), list(scn.area[1])],
        "straight_length": math.dist(scn.start, scn.goal),
        "geodesic_length": None if geo is None else geo.length,
        "geodesic_kind": kind,
        "reference_cost": scn.reference_cost,
        "origin": list(scn.origin) if scn.origin else None,
    }


@click.command("info")
@click.argument("scenario")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@zone_margin_option
def info_cmd(scenario: str, as_json: bool, zone_margin: float | None) -> None:
    """Describe a scenario: geometry, straight-line and exact shortest lengths."""
    info = scenario_info(load_with_margin(scenario, zone_margin))
    if as_json:
        echo_json(info)
        return
    for key, value in info.items():
        if isinstance(value, float):
            value = f"{value:.3f}"
        click.echo(f"{key:16s} {value if value is not None else '-'}")


@click.command("evaluate")
@click.argument("scenario")
@click.option("--path", "path_file", required=True, type=click.Path(),
              help="CSV with header x,y (or x,y,z); first row start, last row goal.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@click.option("--smooth", is_flag=True, help="Also smooth the path (Section 3.4) and report it.")
@zone_margin_option
def evaluate_cmd(scenario: str, path_file: str, as_json: bool, smooth: bool,
                 zone_margin: float | None) -> None:
    """Score a path: cost breakdown, violations, feasibility and flight metrics."""
    from ..model.cost import CostModel
    from ..model.path_csv import read_path_csv
    from ..planning.metrics import flight_metrics

    scn = load_with_margin(scenario, zone_margin)
    points = read_path_csv(path_file, scn)
    model = CostModel(scn)
    out = model.evaluate(points[None]).row(0)
    out["metrics"] = flight_metrics(scn, points).to_dict()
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
