"""What the commands share: exit codes, JSON output and the one-screen summary of a result."""

from __future__ import annotations

import json
from typing import Any

import click

from ..model.cost import FEASIBILITY_TOL

#: Exit code when no feasible path was found (0: success, 2: bad input, 1: a bug).
EXIT_INFEASIBLE = 3


def echo_json(obj: Any) -> None:
    """One JSON object on stdout (no NaN or infinity: JSON has none)."""
    click.echo(json.dumps(obj, indent=None, allow_nan=False))


def print_summary(out: dict[str, Any]) -> None:
    """The text summary of an evaluation or a plan (the JSON layout of `--json`)."""
    c = out["cost"]
    click.echo(f"feasible     {'yes' if out['feasible'] else 'NO'}")
    click.echo(f"cost J       {c['total']:.4f}  (length {c['length']:.3f}, threat {c['threat']:.4f},"
               f" fuel {c['fuel']:.3f})")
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
