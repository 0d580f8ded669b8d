"""`uavplan reference`: the geodesic lower bound, the reported path, and --write's TOML edit."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from uavplan.airspace.geodesic import shortest_length
from uavplan.cli import main
from uavplan.experiment.reference import set_reference_cost_text
from uavplan.model.cost import CostModel
from uavplan.model.scenario_file import builtin_path, load_scenario

QUICK = ["--restarts", "1", "--evals", "1500"]


def run_cli(args: list[str], capsys) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as info:
        main(args)
    out, err = capsys.readouterr()
    return int(info.value.code or 0), out, err


def geodesic_bound(name: str) -> float:
    """(k1 + (1 − k1 − k2)·K) · exact geodesic: no 2D path can cost less."""
    scn = load_scenario(name)
    length = shortest_length(scn.start, scn.goal, [t.center for t in scn.threats],
                             [t.radius for t in scn.threats])
    assert length == pytest.approx(132.318, abs=1e-3)
    c = scn.cost
    return (c.k1 + (1 - c.k1 - c.k2) * c.fuel_per_length) * length


@pytest.mark.e2e
def test_reference_is_feasible_above_the_geodesic_bound(capsys) -> None:
    code, out, _ = run_cli(["reference", "paper-2d", *QUICK, "--json"], capsys)
    assert code == 0
    ref = json.loads(out)
    bound = geodesic_bound("paper-2d")
    assert ref["feasible"] is True
    assert ref["cost"] >= bound
    assert ref["lower_bound"] == pytest.approx(bound)
    assert ref["cost"] <= 1.02 * bound  # the polish from the geodesic lands close to it
    scn = load_scenario("paper-2d")
    path = np.array(ref["path"])
    assert path.shape == (22, 2)
    assert path[0].tolist() == list(scn.start) and path[-1].tolist() == list(scn.goal)
    ev = CostModel(scn).evaluate(path[None])
    assert bool(ev.feasible[0]) and ev.total[0] == pytest.approx(ref["cost"], rel=1e-12)


def test_shipped_reference_costs_are_feasible_values_above_the_bound() -> None:
    scn = load_scenario("paper-2d")
    assert scn.reference_cost is not None and scn.reference_cost >= geodesic_bound("paper-2d")
    assert load_scenario("paper-3d").reference_cost is not None


@pytest.mark.e2e
def test_write_inserts_then_replaces_one_line_only(tmp_path: Path, capsys) -> None:
    original = builtin_path("paper-2d").read_text(encoding="utf-8")
    lines = [ln for ln in original.splitlines(keepends=True) if
             not ln.startswith("reference_cost")]
    stripped = "".join(lines)
    file = tmp_path / "scn.toml"
    file.write_text(stripped, encoding="utf-8")
    code, out, _ = run_cli(["reference", "paper-2d", *QUICK, "--write", str(file)], capsys)
    assert code == 0 and "written" in out
    new = file.read_text(encoding="utf-8")
    added = [ln for ln in new.splitlines(keepends=True) if ln.startswith("reference_cost")]
    assert len(added) == 1
    assert new.replace(added[0], "", 1) == stripped  # every other byte unchanged
    before_table = new.split("[[threat]]")[0]
    assert added[0] in before_table  # top level, before the first table
    value = float(added[0].split("=")[1])
    assert load_scenario(str(file)).reference_cost == value
    again = set_reference_cost_text(new, "123.5")
    assert again == new.replace(added[0], "reference_cost = 123.5\n")


def test_text_edit_keeps_toml_structure() -> None:
    text = ('# comment\nname = "x"\narea = [\n  [0, 100],\n  [0, 100],\n]\n\n'
            '[cost]\nk1 = 0.5\nreference_cost = 7\n')
    new = set_reference_cost_text(text, "42.0")
    data = tomllib.loads(new)
    assert data["reference_cost"] == 42.0 and data["cost"]["reference_cost"] == 7
    assert new == text.replace("]\n\n[cost]", "]\nreference_cost = 42.0\n\n[cost]")
    no_tables = 'name = "x"'  # no trailing newline, no tables
    assert set_reference_cost_text(no_tables, "1.5") == 'name = "x"\nreference_cost = 1.5\n'
    crlf = 'reference_cost = 3\r\nname = "x"\r\n'
    assert set_reference_cost_text(crlf, "4.0") == 'reference_cost = 4.0\r\nname = "x"\r\n'


@pytest.mark.e2e
def test_bad_write_file_is_one_line_exit_2(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("name = \n", encoding="utf-8")
    for target in (bad, tmp_path / "missing.toml"):
        code, out, err = run_cli(["reference", "paper-2d", *QUICK, "--write", str(target)],
                                 capsys)
        assert code == 2 and err.count("\n") == 1 and str(target) in err
