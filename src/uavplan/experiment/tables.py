"""Campaign tables as data: a header and rows of cells, rendered to Markdown here and to HTML by
the report, so no output is ever parsed back from text."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .records import RunRecord
from .stats import ALPHA, Comparison, Summary

#: Columns of summary.csv.
SUMMARY_COLUMNS = ("algorithm", "runs", "feasible", "success_rate", "mean_J", "std_J",
                   "median_J", "best_J", "worst_J", "median_path_length", "path_length_ratio",
                   "median_time_s", "reached_target", "median_time_to_target_s")


@dataclass(frozen=True)
class Table:
    """A table's header and its rows of already formatted cells ("–" for no value)."""

    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]

    def markdown(self) -> str:
        """The table as a Markdown pipe table."""
        lines = ["| " + " | ".join(self.header) + " |", "|" + "---|" * len(self.header)]
        lines += ["| " + " | ".join(row) + " |" for row in self.rows]
        return "\n".join(lines) + "\n"


def number(value: float | int | None, digits: int | None = None) -> str:
    """A cell: empty for None or non-finite, full precision unless digits is given."""
    if value is None:
        return ""
    if isinstance(value, int):
        return str(value)
    if not math.isfinite(value):
        return ""
    return repr(float(value)) if digits is None else f"{value:.{digits}f}"


def _summary_cells(s: Summary, digits: int | None) -> list[str]:
    short = None if digits is None else 3
    return [s.algorithm, str(s.runs), str(s.feasible), number(s.success_rate, digits),
            number(s.mean, digits), number(s.std, digits), number(s.median, digits),
            number(s.best, digits), number(s.worst, digits), number(s.median_path_length, digits),
            number(s.path_length_ratio, short), number(s.median_time_s, short),
            number(s.reached), number(s.median_time_to_target_s, short)]


def summary_csv(rows: Sequence[Summary]) -> str:
    """summary.csv text, one row per algorithm, full precision (the *_J columns hold the
    final J + ρ·V, as the summary table does)."""
    lines = [",".join(SUMMARY_COLUMNS)] + [",".join(_summary_cells(s, None)) for s in rows]
    return "\n".join(lines) + "\n"


def summary_table(rows: Sequence[Summary], digits: int = 2) -> Table:
    """The summary in the layout of the paper's Tables 2–3, over the final J + ρ·V."""
    head = ("algorithm", "runs", "feasible", "success", "mean J + ρ·V", "std J + ρ·V",
            "median J + ρ·V", "best J + ρ·V", "worst J + ρ·V", "median length",
            "length / geodesic", "median time (s)", "within 1 %", "median time to 1 % (CPU s)")
    body = []
    for s in rows:
        cells = _summary_cells(s, digits)
        cells[3] = "n/a" if s.success_rate is None else f"{100 * s.success_rate:.0f}%"
        body.append(tuple(c if c else "–" for c in cells))
    return Table(head, tuple(body))


def comparison_table(comparisons: Sequence[Comparison], digits: int = 2) -> Table:
    """Pairwise tests, one row per pair (z only where the normal approximation was used)."""
    head = ("A", "B", "median J + ρ·V A", "median J + ρ·V B", "U", "test", "z", "p",
            "p (Holm)", "A12", "rank-biserial r", "effect", f"verdict (α = {ALPHA:g})")
    body = tuple((c.a, c.b, f"{c.median_a:.{digits}f}", f"{c.median_b:.{digits}f}", f"{c.u:g}",
                  c.method, "–" if c.z is None else f"{c.z:.3f}", f"{c.pvalue:.3g}",
                  f"{c.pvalue_holm:.3g}", f"{c.a12:.3f}", f"{c.rank_biserial:.3f}", c.magnitude,
                  c.verdict) for c in comparisons)
    return Table(head, body)


def feasible_table(groups: dict[str, list[RunRecord]], geodesic: float | None) -> Table:
    """J and path length over each algorithm's feasible runs (the paper shows feasible paths)."""
    head = ("algorithm", "feasible runs", "median J", "best J", "median length",
            "length / geodesic")
    body = []
    for a, runs in groups.items():
        ok = [r for r in runs if r.feasible]
        if not ok:
            body.append((a, "0", "–", "–", "–", "–"))
            continue
        med = float(np.median([r.path_length for r in ok]))
        ratio = f"{med / geodesic:.3f}" if geodesic else "–"
        body.append((a, str(len(ok)), f"{np.median([r.total for r in ok]):.2f}",
                     f"{min(r.total for r in ok):.2f}", f"{med:.2f}", ratio))
    return Table(head, tuple(body))
