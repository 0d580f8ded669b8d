"""bench.terrain3d: the widened 3D family's table in this process, and side by side with another
checkout (here this one), both versions planning each map and seed in turn in two workers."""

from __future__ import annotations

from pathlib import Path

import bench.harness as harness
from bench import terrain3d

REPO = Path(__file__).resolve().parents[1]


def test_the_family_table_in_process(tmp_path, monkeypatch) -> None:
    """One map of the tune half: a row per kind planned, with its runs within 1 %."""
    monkeypatch.setattr(harness, "RESULTS", tmp_path)
    assert terrain3d.main(["--maps", "1", "--runs", "1", "--half", "tune"]) == 0
    text = (tmp_path / "terrain3d.md").read_text()
    assert "| tune | peaks | 1 | 1/1 (100 %) |" in text
    assert "ratio" not in text


def test_side_by_side_with_a_baseline_gives_both_tables_and_the_cpu_ratio(tmp_path,
                                                                         monkeypatch) -> None:
    """Against a baseline (this checkout again): both versions' rows agree (same code, same
    seeds, same plans) and the CPU row counts one plan each."""
    monkeypatch.setattr(harness, "RESULTS", tmp_path)
    assert terrain3d.main(["--maps", "1", "--runs", "1", "--half", "tune",
                           "--baseline", str(REPO)]) == 0
    text = (tmp_path / "terrain3d.md").read_text()
    ours, theirs = (section for section in text.split("\n\n") if "kind" in section)
    assert ours.splitlines()[2].split("|")[3:6] == theirs.splitlines()[2].split("|")[3:6]
    assert "| tune | 1 |" in text and "ratio" in text
