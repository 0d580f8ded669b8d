"""A campaign's output files — runs.csv, summary.csv/.md, stats.md and the figures — all
regenerated from the records, each written atomically."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..files import write_atomic
from ..model.shortest import scenario_geodesic
from . import stats
from .campaign import SUCCESS_FACTOR, Campaign
from .records import RunRecord, by_algorithm, runs_csv
from .tables import Table, comparison_table, feasible_table, summary_csv, summary_table


@dataclass(frozen=True)
class CampaignResults:
    """A campaign, its records and what is derived from them: the object reports and figures
    take (never the store)."""

    campaign: Campaign
    records: list[RunRecord]
    geodesic: float | None
    summaries: list[stats.Summary]
    comparisons: list[stats.Comparison]

    @classmethod
    def of(cls, campaign: Campaign, records: list[RunRecord]) -> CampaignResults:
        """Compute the summaries and pairwise tests of a campaign's records."""
        geodesic = scenario_geodesic(campaign.scenario)
        groups = by_algorithm(records, campaign.algorithms)
        rows = [stats.summarize(a, [r.objective for r in rs], [r.feasible for r in rs],
                                [r.success for r in rs], [r.path_length for r in rs],
                                [r.time_s for r in rs],
                                None if campaign.scenario.reference_cost is None
                                else [r.time_to_1pct_s for r in rs],
                                geodesic) for a, rs in groups.items()]
        comparisons = stats.pairwise({a: [r.objective for r in rs] for a, rs in groups.items()})
        return cls(campaign, records, geodesic, rows, comparisons)

    @property
    def groups(self) -> dict[str, list[RunRecord]]:
        """The records per algorithm, in the campaign's order."""
        return by_algorithm(self.records, self.campaign.algorithms)

    def settings_line(self) -> str:
        """One sentence with every setting that made these runs."""
        c = self.campaign
        return (f"scenario `{c.scenario.name}` (sha256 {c.scenario_hash[:12]}), algorithms"
                f" {', '.join(c.algorithms)}, {c.runs} runs with seeds {c.seed}..{c.seed + c.runs - 1},"
                f" population N = {c.population}, iterations NC = {c.iterations}, waypoints D ="
                f" {c.waypoints}, uavplan {c.version} (sources {c.code_hash[:12] or 'unknown'})")

    def summary(self) -> Table:
        """The summary table (the paper's Tables 2–3 layout)."""
        return summary_table(self.summaries)

    def feasible(self) -> Table:
        """J and length over the feasible runs only."""
        return feasible_table(self.groups, self.geodesic)

    def tests(self) -> Table:
        """The pairwise Mann–Whitney U tests."""
        return comparison_table(self.comparisons)

    def notes(self) -> list[str]:
        """What the summary's figures mean, as sentences."""
        scn = self.campaign.scenario
        out = ["J + ρ·V is the final penalised objective of the optimised polyline: J is the"
               " flight cost of Eq. (1), V the summed constraint violations and ρ ="
               f" {scn.cost.penalty:g} (cost.penalty); for a feasible run it equals J."
               " Times are the pipeline's wall time per run; the time to target is the CPU time"
               " until the best J + ρ·V first came within 1% of the reference cost (median over"
               " every run, those that never did counting as infinite; '–' when that median is"
               " not reached)."]
        if self.geodesic is not None:
            out.append(f"The exact shortest collision-free length (geodesic) is"
                       f" {self.geodesic:.3f}; 'length / geodesic' is the median path length"
                       " over it.")
        if scn.reference_cost is None:
            out.append("Success is not reported: the scenario has no `reference_cost` (compute"
                       " one with `uavplan reference SCENARIO --write FILE`).")
        else:
            out.append(f"A run is a success when it is feasible and J ≤ {SUCCESS_FACTOR:g} ×"
                       f" reference_cost = {SUCCESS_FACTOR * scn.reference_cost:.4f}"
                       f" (reference_cost {scn.reference_cost:g}).")
        return out

    def incomplete(self) -> str | None:
        """A warning when fewer runs are stored than the campaign asks for."""
        expected = self.campaign.runs * len(self.campaign.algorithms)
        if len(self.records) < expected:
            return f"Incomplete campaign: {len(self.records)} of {expected} runs stored."
        return None

    def tests_note(self) -> list[str]:
        """How the pairwise tests are computed and read."""
        return ["Two-sided Mann–Whitney U (Wilcoxon rank-sum) tests on the final penalised"
                " objective J + ρ·V of each run, by scipy.stats.mannwhitneyu with method 'auto':"
                f" the exact null distribution of U when a sample has at most"
                f" {stats.EXACT_MAX_SIZE} runs and no values tie, otherwise the normal"
                " approximation with tie and continuity correction (the 'test' column says"
                " which; z is shown for the approximation only). p-values are adjusted over"
                f" all pairs with Holm's method; significance at α = {stats.ALPHA:g} after"
                " adjustment.",
                "U counts the pairs of runs in which A's J + ρ·V exceeds B's (ties count ½)."
                " A12 = U / (n_A·n_B) is Vargha and Delaney's P(X_A > X_B) + ½·P(X_A = X_B) for"
                " the final J + ρ·V: below 0.5 means A tends to reach the lower (better) value."
                " The rank-biserial r = 2·A12 − 1"
                " (negative: A better). Effect labels from |A12 − 0.5|: < 0.06 negligible,"
                " < 0.14 small, < 0.21 medium, otherwise large."]


def summary_markdown(results: CampaignResults) -> str:
    """summary.md: the table in the layout of the paper's Tables 2–3, with what it means."""
    lines = [f"# Comparison on {results.campaign.scenario.name}", "",
             results.settings_line() + ".", ""]
    if results.incomplete():
        lines += [f"**{results.incomplete()}**", ""]
    lines += [results.summary().markdown().rstrip("\n"), "", results.notes()[0], "",
              "Feasible runs only (the paper's tables show feasible paths):", "",
              results.feasible().markdown().rstrip("\n"), ""]
    lines += results.notes()[1:]
    return "\n".join(lines) + "\n"


def stats_markdown(results: CampaignResults) -> str:
    """stats.md: pairwise Mann–Whitney U tests with Holm's correction and effect sizes."""
    lines = [f"# Pairwise tests on {results.campaign.scenario.name}", "",
             results.settings_line() + ".", ""]
    if results.comparisons:
        lines.append(results.tests().markdown().rstrip("\n"))
    else:
        lines.append("No pair of algorithms with runs to compare.")
    lines += [""] + results.tests_note()
    return "\n".join(lines) + "\n"


#: Draws a campaign's figures: file name → PNG bytes (uavplan.viz.plots.campaign_figures).
Figures = Callable[[CampaignResults], dict[str, bytes]]


def write_outputs(results: CampaignResults, out_dir: str | Path, figures: Figures | None = None
                  ) -> list[Path]:
    """Regenerate every output file from a campaign's results, each written atomically, and the
    figures ``figures`` draws (the caller passes the drawing: experiment does not import viz);
    return the files."""
    out_dir = Path(out_dir)
    files: dict[str, str | bytes] = {
        "runs.csv": runs_csv(results.records),
        "summary.csv": summary_csv(results.summaries),
        "summary.md": summary_markdown(results),
        "stats.md": stats_markdown(results),
        **(figures(results) if figures is not None else {}),
    }
    written = []
    for name, data in files.items():
        write_atomic(out_dir / name, data)
        written.append(out_dir / name)
    return written
