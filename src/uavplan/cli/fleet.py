"""`uavplan fleet`: plan many flights in one airspace, each against the intents of those
before it; a folder per flight and the fleet's summary (exit 3 when a flight is unplannable)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click

from ..errors import UserError
from .common import EXIT_INFEASIBLE
from .options import SEED


@click.command("fleet")
@click.argument("fleet_file", metavar="FLEET.toml", type=click.Path())
@click.option("--out", "out_dir", type=click.Path(file_okay=False), required=True,
              help="A folder per flight (plan.json, path.csv, intent.json), fleet.json and"
                   " fleet.md; rerun to resume.")
@click.option("--workers", type=click.IntRange(1, 64), default=1, show_default=True,
              help="Plan flights that cannot meet at the same time in this many processes"
                   " (with --dask: LocalCluster workers, default 2).")
@click.option("--dask", "dask_address", is_flag=False, flag_value="", default=None,
              metavar="[ADDRESS]", help="Plan on Dask: at the scheduler ADDRESS (its workers"
              " must see the same files), or an embedded LocalCluster.")
@click.option("--seed", type=SEED, default=0, show_default=True)
@click.option("--no-solo", is_flag=True, help="Skip each flight's solo plan (its delay and"
              " length against flying alone).")
@click.option("--json", "as_json", is_flag=True, help="Print fleet.json.")
def fleet_cmd(fleet_file: str, out_dir: str, workers: int, dask_address: str | None, seed: int,
              no_solo: bool, as_json: bool) -> None:
    """Plan a fleet in priority order against each other's 4D intents (ASTM F3548-21)."""
    from ..files import check_writable, write_atomic
    from ..fleet.file import read_fleet
    from ..fleet.planner import plan_fleet
    from ..fleet.summary import fleet_markdown, fleet_summary

    fleet = read_fleet(fleet_file)
    out = Path(out_dir)
    check_writable(out)
    names = {f.name for f in fleet.flights}
    for reserved in ("fleet.json", "fleet.md"):
        if reserved in names:
            raise UserError(f"{fleet_file}: flight name {reserved!r} is the summary's file")

    def progress(result: Any) -> None:
        if not as_json:
            status = "reused" if result.reused else "planned" if result.planned else \
                "UNPLANNABLE"
            click.echo(f"flight       {result.name}: {status}, delay {result.delay_s:.1f} s,"
                       f" length {result.length:.1f} m", err=True)

    result = plan_fleet(fleet, out, seed=seed, workers=workers, on_flight=progress,
                        solo=not no_solo, dask=dask_address)
    summary = fleet_summary(result)
    write_atomic(out / "fleet.json", json.dumps(summary, indent=1) + "\n")
    write_atomic(out / "fleet.md", fleet_markdown(result))
    if as_json:
        click.echo(json.dumps(summary, indent=1))
    else:
        click.echo(fleet_markdown(result), nl=False)
        click.echo(f"written      {out}/fleet.json, fleet.md and a folder per flight")
    if summary["unplannable"]:
        click.echo(f"uavplan: unplannable within their departure windows:"
                   f" {', '.join(summary['unplannable'])}", err=True)
        raise SystemExit(EXIT_INFEASIBLE)
