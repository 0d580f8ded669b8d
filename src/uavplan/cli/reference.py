"""`uavplan reference`: the best-known cost of a scenario, optionally written into its file."""

from __future__ import annotations

import json

import click


@click.command("reference")
@click.argument("scenario")
@click.option("--restarts", type=click.IntRange(min=1), default=10, show_default=True,
              help="Independent restarts of each method.")
@click.option("--evals", type=click.IntRange(min=180), default=30000, show_default=True,
              help="Evaluation budget of each restart.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of restart 0.")
@click.option("--write", "write_file", type=click.Path(dir_okay=False), default=None,
              help="Store the result as reference_cost in this scenario TOML file.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
def reference_cmd(scenario: str, restarts: int, evals: int, seed: int, write_file: str | None,
                  as_json: bool) -> None:
    """Best-known cost of a scenario: many long restarts, then a local polish of the best path."""
    from ..experiment.reference import compute_reference, write_reference_cost
    from ..model.scenario_file import load_scenario

    scn = load_scenario(scenario)
    ref = compute_reference(scn, restarts=restarts, evals=evals, seed=seed)
    if write_file is not None:
        write_reference_cost(write_file, ref.cost)
    out = ref.to_dict()
    if as_json:
        click.echo(json.dumps(out, allow_nan=False))
        return
    click.echo(f"reference_cost {ref.cost:.6f}  (path length {ref.length:.4f},"
               f" {'feasible' if ref.feasible else 'INFEASIBLE'})")
    click.echo(f"found by       {ref.method} (seed {ref.seed}); polish improved"
               f" {ref.before_polish:.6f} -> {ref.cost:.6f}")
    if ref.lower_bound is not None:
        click.echo(f"lower bound    {ref.lower_bound:.6f}  ((k1 + k3*K) * geodesic"
                   f" {ref.geodesic:.4f})")
    click.echo(f"budget         {restarts} restarts x {', '.join(ref.methods)} x {evals}"
               f" evaluations, {ref.time_s:.1f} s")
    if write_file is not None:
        click.echo(f"written        reference_cost = {ref.cost_text} to {write_file}")
    click.echo("path")
    for p in ref.path:
        click.echo("  " + ", ".join(repr(float(v)) for v in p))  # exact, so it re-scores the same
