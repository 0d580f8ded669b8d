"""`uavplan reference`: the best-known cost of a scenario, optionally written into its file."""

from __future__ import annotations

import json

import click

from .options import SEED, time_limit_option


@click.command("reference")
@click.argument("scenario")
@click.option("--restarts", type=click.IntRange(min=0), default=10, show_default=True,
              help="Pipeline runs from seeds SEED, SEED + 1, … beside the seed routes.")
@click.option("--evals", type=click.IntRange(min=180), default=30000, show_default=True,
              help="Evaluation budget of each restart.")
@time_limit_option(None, "Stop (between polished starts) after this much wall time.")
@click.option("--seed", type=SEED, default=0, show_default=True, help="Seed of restart 0.")
@click.option("--write", "write_file", type=click.Path(dir_okay=False), default=None,
              help="Store the result as reference_cost in this scenario TOML file.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
def reference_cmd(scenario: str, restarts: int, evals: int, time_limit: float | None,
                  seed: int, write_file: str | None, as_json: bool) -> None:
    """Best-known cost of a scenario: the seed routes and long pipeline restarts, each polished
    to convergence."""
    import sys

    from ..experiment.reference import compute_reference, write_reference_cost
    from ..model.scenario_file import load_scenario

    scn = load_scenario(scenario)
    tty = sys.stderr.isatty() and not as_json

    def show(done: int, total: int, best: float) -> None:
        bar = "#" * int(20 * done / max(total, 1))
        sys.stderr.write(f"\r[{bar:20s}] {done}/{total} starts polished, best J {best:.6g}")
        sys.stderr.flush()

    try:
        ref = compute_reference(scn, restarts=restarts, evals=evals, seed=seed,
                                time_limit=time_limit, progress=show if tty else None)
    finally:
        if tty:
            sys.stderr.write("\n")
    if write_file is not None:
        write_reference_cost(write_file, ref.cost)
    out = ref.to_dict()
    if as_json:
        click.echo(json.dumps(out, allow_nan=False))
        return
    click.echo(f"reference_cost {ref.cost:.6f}  (path length {ref.length:.4f},"
               f" {'feasible' if ref.feasible else 'INFEASIBLE'})")
    click.echo(f"found by       {ref.method}; polish improved"
               f" {ref.before_polish:.6f} -> {ref.cost:.6f}")
    if ref.lower_bound is not None:
        click.echo(f"lower bound    {ref.lower_bound:.6f}  ((k1 + k3*K) * geodesic"
                   f" {ref.geodesic:.4f})")
    click.echo(f"budget         every seed route and {restarts} pipeline restarts of {evals}"
               f" evaluations, each polished long: {ref.evaluations} evaluations in"
               f" {ref.time_s:.1f} s{' (' + ref.stopped + ')' if ref.stopped else ''}")
    if write_file is not None:
        click.echo(f"written        reference_cost = {ref.cost_text} to {write_file}")
    click.echo("path")
    for p in ref.path:
        click.echo("  " + ", ".join(repr(float(v)) for v in p))  # exact, so it re-scores the same
