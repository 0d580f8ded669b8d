"""`uavplan compare --runs 5` through the real command line: the pairwise tests are scipy's
Mann–Whitney U (exact at this size), fully separated samples are significant after Holm, and
every table, figure and report names the penalised objective J + ρ·V as such."""

from __future__ import annotations

from itertools import combinations
from pathlib import Path

import pytest
from helpers import decoded_page, run_main
from scipy import stats as sps

from uavplan.experiment.campaign import load_campaign
from uavplan.experiment.records import by_algorithm

pytestmark = pytest.mark.e2e

ALGORITHMS = ("ba", "deba", "cpfiba", "cpfiba:paper")


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Four algorithms, five runs each, on paper-3d at a small budget (CPFIBA separates)."""
    out = tmp_path_factory.mktemp("five")
    proc = run_main("compare", "paper-3d", "--runs", "5", "--algorithms", ",".join(ALGORITHMS),
                    "--population", "20", "--iterations", "5", "--out", out, "--report", "-q")
    assert proc.returncode == 0, proc.stderr
    return out


def stats_rows(folder: Path) -> dict[tuple[str, str], dict[str, str]]:
    """The rows of stats.md's table by (A, B)."""
    lines = [ln for ln in (folder / "stats.md").read_text().splitlines() if ln.startswith("| ")]
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    rows = [dict(zip(header, (c.strip() for c in ln.strip("|").split("|")), strict=True))
            for ln in lines[1:]]
    return {(r["A"], r["B"]): r for r in rows}


def test_pairwise_p_values_are_scipys_exact_mann_whitney(campaign: Path) -> None:
    _, records = load_campaign(campaign)
    groups = {a: [r.objective for r in rs] for a, rs in by_algorithm(records, ALGORITHMS).items()}
    rows = stats_rows(campaign)
    assert set(rows) == set(combinations(ALGORITHMS, 2))  # 6 pairs
    raw = {}
    for (a, b), row in rows.items():
        want = sps.mannwhitneyu(groups[a], groups[b], alternative="two-sided", method="auto")
        assert row["test"] == "exact" and row["z"] == "–"
        assert float(row["U"]) == want.statistic
        assert row["p"] == f"{want.pvalue:.3g}"
        raw[a, b] = want.pvalue
    separated = [(a, b) for (a, b), row in rows.items() if float(row["A12"]) in (0.0, 1.0)]
    assert separated  # CPFIBA's runs beat every BA and DEBA run
    for pair in separated:
        # the numbers: 0.00794 per pair (not 0.00902), Holm 0.0476 (not 0.0541)
        assert rows[pair]["p"] == "0.00794"
        assert rows[pair]["p (Holm)"] == "0.0476"
        assert rows[pair]["verdict (α = 0.05)"].endswith("better")
    assert all(raw[p] == pytest.approx(2 / 252) for p in separated)


def test_tables_name_the_penalised_objective(campaign: Path) -> None:
    summary = (campaign / "summary.md").read_text()
    header = next(ln for ln in summary.splitlines() if ln.startswith("| algorithm | runs"))
    assert "median J + ρ·V" in header and "| median J |" not in header
    assert "J + ρ·V is the final penalised objective" in summary
    assert "J is the flight cost" not in summary or "Eq. (1)" in summary
    feasible = next(ln for ln in summary.splitlines() if ln.startswith("| algorithm | feasible"))
    assert "median J" in feasible and "ρ" not in feasible  # feasible runs: J itself
    stats = (campaign / "stats.md").read_text()
    assert "median J + ρ·V A" in stats and "mannwhitneyu" in stats and "exact" in stats
    assert "Wilcoxon rank-sum tests (normal approximation" not in stats


def test_report_hover_and_axes_say_j_plus_rho_v(campaign: Path) -> None:
    page = decoded_page((campaign / "report.html").read_text())
    assert "feasible %{customdata[1]}<br>J + ρ·V %{y:.4f}" in page  # box plot hover
    assert "best-so-far J + ρ·V" in page and "final penalised cost J + ρ·V" in page
    assert "<br>J %{y" not in page
