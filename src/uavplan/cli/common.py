"""What the commands share: exit codes, JSON output and the one-screen summary of a result."""

from __future__ import annotations

import json
import math
from typing import Any

import click

from ..errors import UserError
from ..model.cost import FEASIBILITY_TOL
from ..model.scenario import Scenario

#: Exit code when no feasible path was found (0: success, 2: bad input, 1: a bug).
EXIT_INFEASIBLE = 3


def echo_json(obj: Any) -> None:
    """One JSON object on stdout (no NaN or infinity: JSON has none)."""
    click.echo(json.dumps(obj, indent=None, allow_nan=False))


def check_finite(out: dict[str, Any], what: str) -> None:
    """UserError when a result's cost, objective or violations are not finite numbers: the
    input's values overflow the arithmetic, and no such figure is ever printed as a result."""
    figures = {f"cost.{k}": v for k, v in out["cost"].items() if isinstance(v, float)}
    figures.update({f"violations.{k}": v for k, v in out["violations"].items()})
    figures["objective"] = out.get("objective", 0.0)
    figures.update({f"metrics.{k}": v for k, v in out.get("metrics", {}).items()
                    if isinstance(v, float)})
    bad = [k for k, v in figures.items() if not math.isfinite(v)]
    if bad:
        raise UserError(f"{what}: {', '.join(bad)} not finite (the input's values overflow the"
                        f" arithmetic; see the limits in docs/scenarios.md)")


def print_summary(out: dict[str, Any]) -> None:
    """The text summary of an evaluation or a plan (the JSON layout of `--json`)."""
    c = out["cost"]
    click.echo(f"feasible     {'yes' if out['feasible'] else 'NO'}")
    click.echo(f"cost J       {c['total']:.4f}  (length {c['length']:.3f}, threat {c['threat']:.4f},"
               f" fuel {c['fuel']:.3f})")
    if "objective" in out and not out["feasible"]:
        click.echo(f"J + ρ·V      {out['objective']:.6g}  (penalised: ρ = cost.penalty times the"
                   f" violations below)")
    click.echo(f"path length  {out['path_length']:.3f}")
    bad = {k: v for k, v in out["violations"].items() if v > FEASIBILITY_TOL}
    click.echo("violations   " + (", ".join(f"{k} {v:.4g}" for k, v in bad.items()) or "none"))
    if "smoothed" in out:
        s = out["smoothed"]
        click.echo(f"smoothed     {s['method']}, length {s['length']:.3f},"
                   f" {'feasible' if s['feasible'] else 'INFEASIBLE'}")
    if "evaluations" in out:
        click.echo(f"algorithm    {out['algorithm']} (seed {out['seed']}, N {out['population']},"
                   f" NC {out['iterations']}, D {out['waypoints']})")
        target = out.get("time_to_target_s", {}).get("1%")
        reached = f"within 1 % at {target:.3f} CPU s" if target is not None else (
            "1 % of the reference not reached" if out.get("reference_cost") else "no reference")
        click.echo(f"evaluations  {out['evaluations']} in {out['time_s']:.3f} s ({reached})")
        for stage in out.get("stages", []):
            click.echo(f"  {stage['name']:10s} {stage['evaluations']:6d} evaluations,"
                       f" {stage['field_steps']:6d} field steps, {stage['cpu_s']:.3f} CPU s"
                       f"{'  ' + stage['note'] if stage['note'] else ''}")
        if "flown" in out:
            f = out["flown"]
            click.echo(f"flown        {f['source']} path, length {f['path_length']:.3f},"
                       f" J {f['cost']['total']:.4f} ({f['cost']['altitude_term']} altitude term),"
                       f" {'feasible' if f['feasible'] else 'INFEASIBLE'}")


def metrics_line(metrics: dict[str, Any], scn: Scenario) -> str:
    """The one-line text summary of a plan's flight metrics (the JSON key ``metrics``)."""
    parts = [f"flight {metrics['flight_time_s']:.1f} s at {scn.speed:g} m/s"]
    if scn.dim == 3:
        parts += [f"min clearance {metrics['min_clearance_m']:.2f} m",
                  f"max climb {metrics['max_climb_deg']:.2f}°"]
    radius = metrics["min_turn_radius_m"]
    parts.append("no turns" if radius is None else f"tightest turn radius {radius:.2f} m")
    zone = metrics["min_zone_distance_m"]
    parts.append("no no-fly zones" if zone is None else f"closest no-fly boundary {zone:.2f} m")
    return "metrics      " + ", ".join(parts)
