"""`uavplan compare`: many seeded runs of several algorithms, stored, summarised and tested."""

from __future__ import annotations

import shutil
import sys
import time
import warnings
from pathlib import Path
from typing import IO, Any

import click

from ..errors import UserError
from ..limits import MAX_RUNS, MAX_WORKERS
from .options import SEED, budget_options, check_batch, flag_name, given, zone_margin_option

#: The options that set up runs, which --report-only does not make.
RUN_OPTIONS = ("algorithms", "runs", "seed", "population", "iterations", "waypoints", "workers",
               "dask_address", "force", "zone_margin")


class ProgressBar:
    """One self-rewriting stderr line: runs done/total, ETA and the best J so far per algorithm."""

    def __init__(self, stream: IO[str], algorithms: tuple[str, ...]) -> None:
        self.stream = stream
        self.best: dict[str, float] = {a: float("inf") for a in algorithms}
        self.started = time.monotonic()
        self.first_done: int | None = None
        self.shown = False

    def update(self, record: Any, done: int, total: int) -> None:
        """Fold in a finished run (a RunRecord) and redraw."""
        a = record.algorithm
        self.best[a] = min(self.best.get(a, float("inf")), record.objective)
        if self.first_done is None:
            self.first_done = done - 1  # runs already stored before this session
        new = done - self.first_done
        elapsed = time.monotonic() - self.started
        eta = elapsed / new * (total - done) if new > 0 else float("nan")
        width = shutil.get_terminal_size((100, 20)).columns
        bar_width = 20
        filled = int(bar_width * done / max(total, 1))
        best = "  ".join(f"{k} {v:.4g}" if v < float("inf") else f"{k} –"
                         for k, v in self.best.items())
        line = (f"[{'#' * filled}{'.' * (bar_width - filled)}] {done}/{total} runs"
                f"  ETA {_duration(eta)}  best J + ρ·V: {best}")
        self.stream.write("\r" + line[: width - 1].ljust(width - 1))
        self.stream.flush()
        self.shown = True

    def close(self) -> None:
        """End the line so that later output starts on a fresh one."""
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()


def _duration(seconds: float) -> str:
    if seconds != seconds:  # NaN
        return "--:--"
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m:02d}:{s:02d}"


@click.command("compare")
@click.argument("scenario", required=False)
@click.option("--algorithms", default=None,
              help="Comma-separated labels to compare, ALGO or ALGO:VARIANT (default"
                   " ba,deba,cpfiba; see `uavplan algorithms`).")
@click.option("--runs", type=click.IntRange(1, MAX_RUNS), default=30, show_default=True,
              help="Runs per algorithm; run r uses seed SEED + r.")
@click.option("--seed", type=SEED, default=0, show_default=True, help="Seed of run 0.")
@budget_options
@click.option("--workers", type=click.IntRange(1, MAX_WORKERS), default=1, show_default=True,
              help="Local worker processes (with --dask: LocalCluster workers, default 2).")
@click.option("--dask", "dask_address", is_flag=False, flag_value="", default=None,
              metavar="[ADDRESS]",
              help="Run on Dask: at the scheduler ADDRESS, or an embedded LocalCluster.")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False),
              help="Output directory (store, CSV, Markdown and PNG files).")
@click.option("--report-only", is_flag=True,
              help="Only regenerate the outputs from the store in --out.")
@click.option("--force", is_flag=True,
              help="Start over when the store in --out was made with other settings.")
@click.option("--report", "with_report", is_flag=True,
              help="Also write the interactive DIR/report.html.")
@click.option("--quiet", "-q", is_flag=True, help="No progress bar and no summary on stdout.")
@zone_margin_option
def compare_cmd(scenario: str | None, **opt: Any) -> None:
    """Compare algorithms over many seeded runs: store, tables, tests and figures (resumable)."""
    from ..experiment.campaign import DEFAULT_ALGORITHMS, load_campaign, make_campaign, run_campaign
    from ..experiment.outputs import CampaignResults, write_outputs
    from ..experiment.store import STORE_NAME, CodeChangedWarning

    out = Path(opt["out_dir"])
    if opt["report_only"]:
        ctx = click.get_current_context()
        for name in RUN_OPTIONS:
            if given(ctx, name):
                raise UserError(f"{flag_name(ctx, name)}: does not apply with --report-only (the"
                                f" outputs are made from the runs already stored)")
        campaign, records = load_campaign(out)
        if scenario is not None:
            stored_text = load_scenario_text(scenario)
            if stored_text != campaign.scenario_text:
                raise UserError(f"{scenario}: differs from the scenario stored in"
                                f" {out}/{STORE_NAME} (omit SCENARIO with --report-only)")
    else:
        if scenario is None:
            raise UserError("missing SCENARIO (a built-in name or a .toml file); only"
                            " --report-only may omit it")
        algorithms = (opt["algorithms"].split(",") if opt["algorithms"] is not None
                      else DEFAULT_ALGORITHMS)
        campaign = make_campaign(scenario, algorithms, opt["runs"], opt["seed"],
                                 opt["population"], opt["iterations"], opt["waypoints"],
                                 opt["zone_margin"])
        check_batch(campaign.population, campaign.waypoints)
        bar = ProgressBar(sys.stderr, campaign.algorithms) if (
            not opt["quiet"] and sys.stderr.isatty()) else None
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", CodeChangedWarning)
                records = run_campaign(campaign, out, workers=opt["workers"],
                                       dask=opt["dask_address"], force=opt["force"],
                                       on_result=bar.update if bar else None)
        finally:
            if bar is not None:
                bar.close()
        for w in caught:
            click.echo(f"uavplan: warning: {w.message}", err=True)
    from ..viz.plots import campaign_figures

    results = CampaignResults.of(campaign, records)
    written = write_outputs(results, out, campaign_figures)
    if opt["with_report"]:
        from ..files import write_atomic
        from .report import report_module

        write_atomic(out / "report.html", report_module().campaign_report(results))
        written.append(out / "report.html")
    if not opt["quiet"]:
        click.echo(results.summary().markdown(), nl=False)
        click.echo(f"written {out}/: {', '.join(p.name for p in written)}")


def load_scenario_text(scenario: str) -> str:
    """The text of a scenario file or built-in, after checking that it is a valid scenario."""
    from ..model.scenario_file import parse_scenario_text, scenario_text

    text, path = scenario_text(scenario)
    parse_scenario_text(text, path)
    return text
