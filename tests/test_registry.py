"""The one algorithm registry: labels and variants, and a third-party optimizer registered from
Python or through the ``uavplan.algorithms`` entry-point group, run by `plan` and `compare`."""

from __future__ import annotations

import csv
import json
import os
import textwrap
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pytest
from helpers import assert_user_error, run_cli, run_main

from uavplan import plan
from uavplan.model.problem import PathProblem
from uavplan.model.scenario_file import load_scenario
from uavplan.optimize import (
    Algorithm,
    Optimizer,
    ParameterError,
    Termination,
    Variant,
    algorithms,
    get,
    labels,
    make_optimizer,
    parse_label,
    register,
    unregister,
)
from uavplan.optimize.cpfiba import PAPER_VARIANT
from uavplan.optimize.params import Param, real
from uavplan.optimize.registry import ENTRY_POINT_GROUP, markdown_table
from uavplan.planning.stages import Stages

e2e = pytest.mark.e2e
TINY = ("--population", "10", "--iterations", "3")
BARE = ("--no-seed", "--no-band", "--no-polish")  # the search alone, as a direct run


class Toy(Optimizer):
    """Pure random search over the box (a toy optimizer for the registry tests).

    ``share`` shrinks the box around its centre, so that a variant has something to change.
    """

    name: ClassVar[str] = "toy"
    PARAMS: ClassVar[dict[str, Param]] = {
        **Optimizer.PARAMS,
        "share": real(1.0, 0.0, 1.0, lo_open=True, doc="fraction of the box searched"),
    }

    def _sample(self) -> np.ndarray:
        share = self.params["share"]
        low = self.lower + 0.5 * (1.0 - share) * self.span
        return low + self.rng.random((self.population, self.dims)) * share * self.span

    def _initial(self) -> np.ndarray:
        return self._sample()

    def _init_state(self, X: np.ndarray, f: np.ndarray) -> None:
        """Random search keeps no state beyond the best point (the base class has it)."""

    def _propose(self) -> np.ndarray:
        return self._sample()

    def _update(self, X: np.ndarray, f: np.ndarray) -> None:
        """Nothing to fold in."""


@pytest.fixture
def toy() -> Any:
    """Toy registered under "toy" for one test, then removed again."""
    spec = register(Toy)
    try:
        yield spec
    finally:
        unregister("toy")
    assert "toy" not in algorithms()


def direct_run(scenario: str, cls: type[Optimizer], seed: int = 0, population: int = 10,
               iterations: int = 3, **params: Any) -> np.ndarray:
    """The best path of cls run by hand on the scenario's problem (no registry, no CLI)."""
    problem = PathProblem(load_scenario(scenario))
    result = cls(population, **params).run(problem, Termination(max_iter=iterations),
                                           np.random.default_rng(seed))
    return problem.decode(result.x[None])[0]


# ---- labels and variants ------------------------------------------------------------------

def test_builtin_labels_and_their_variants() -> None:
    assert list(algorithms())[:3] == ["ba", "deba", "cpfiba"]
    assert list(labels())[:4] == ["ba", "deba", "cpfiba", "cpfiba:paper"]
    for label, name, variant, canonical in (("ba", "ba", "default", "ba"),
                                            ("DEBA", "deba", "default", "deba"),
                                            ("cpfiba", "cpfiba", "improved", "cpfiba"),
                                            ("CPFIBA:improved", "cpfiba", "improved", "cpfiba"),
                                            ("CpFiBa:PAPER", "cpfiba", "paper", "cpfiba:paper"),
                                            (" cpfiba:paper ", "cpfiba", "paper", "cpfiba:paper")):
        method = parse_label(label)
        assert (method.algorithm.name, method.variant.name, method.label) == (name, variant,
                                                                              canonical)
    paper = get("cpfiba").variant("paper")
    assert dict(paper.params) == PAPER_VARIANT and paper.guidance == "paper"
    # the improved variant keeps the Jacobi band field ("band" is now the exact band solve)
    assert get("CPFIBA").default_variant.guidance == "jacobi"
    assert get("ba").default_variant.guidance == get("deba").default_variant.guidance == "band"


@pytest.mark.parametrize("label, message", [
    ("ba:paper", "ba has no variant 'paper' (variants: default)"),
    ("deba:improved", "deba has no variant 'improved' (variants: default)"),
    ("cpfiba:wild", "cpfiba has no variant 'wild' (variants: improved, paper)"),
    ("cpfiba:", "empty variant after ':'"),
    ("pso", "unknown algorithm 'pso'; choose from ba, deba, cpfiba"),
])
def test_bad_labels_are_parameter_errors(label: str, message: str) -> None:
    with pytest.raises(ParameterError) as err:
        parse_label(label)
    assert message in str(err.value)
    with pytest.raises(ParameterError):
        make_optimizer(label)


def test_ba_and_deba_have_only_their_default_variant() -> None:
    """variant="improved" (or "paper") was silently accepted for BA and DEBA; now an error."""
    for algorithm in ("ba", "deba"):
        for variant in ("improved", "paper"):
            with pytest.raises(ParameterError, match=f"{algorithm} has no variant '{variant}'"):
                plan("paper-2d", algorithm=algorithm, variant=variant, population=10,
                     iterations=1)
    ok = plan("paper-2d", algorithm="ba", variant="default", population=10, iterations=1)
    assert ok.algorithm == "ba+seed+polish" and ok.params["variant"] == "default"


def test_the_variant_argument_is_case_insensitive_like_the_label() -> None:
    """plan(algorithm="CPFIBA", variant="paper") is the paper's CPFIBA, exactly as the label
    "cpfiba:paper" (it used to run the paper's field with the improved settings)."""
    kwargs = {"seed": 3, "population": 20, "iterations": 5, "smooth": False, "stages": Stages()}
    by_label = plan("paper-2d", algorithm="cpfiba:paper", **kwargs)
    for algorithm, variant in (("CPFIBA", "paper"), ("Cpfiba", "PAPER"), ("CPFIBA:Paper", None)):
        other = plan("paper-2d", algorithm=algorithm, variant=variant, **kwargs)
        assert other.algorithm == "cpfiba:paper"
        np.testing.assert_array_equal(other.path, by_label.path)
        np.testing.assert_array_equal(other.history, by_label.history)
        assert other.params == by_label.params == {"variant": "paper", "guidance_mode": "paper"}
    improved = plan("paper-2d", algorithm="CPFIBA", **kwargs)
    assert improved.algorithm == "cpfiba" and not np.array_equal(improved.path, by_label.path)
    # with the default stages the variant argument names the same method in the label
    staged = plan("paper-2d", algorithm="CPFIBA", variant="PAPER", population=10, iterations=2)
    assert staged.algorithm == "cpfiba:paper+seed+polish"
    assert staged.params["variant"] == "paper" and staged.params["guidance_mode"] == "paper"


def test_register_validates_names_and_duplicates() -> None:
    class Upper(Toy):
        name = "Toy"

    with pytest.raises(ValueError, match="lower-case identifier"):
        register(Upper)
    with pytest.raises(TypeError, match="takes an Algorithm or an Optimizer subclass"):
        register(object)  # type: ignore[arg-type]
    spec = register(Toy)
    try:
        assert register(spec) is spec  # the same spec again is a no-op
        with pytest.raises(ValueError, match="'toy' is registered already"):
            register(Toy)  # a class makes a new spec each time
        with pytest.raises(ValueError, match="'ba' is registered already"):
            register(Algorithm("ba", Toy, "not the bat algorithm"))
        assert get("ba").cls.__name__ == "BA"
        again = register(Algorithm("toy", Toy, "replaced"), replace=True)
        assert get("TOY") is again and again.doc == "replaced"
    finally:
        unregister("toy")
    unregister("toy")  # removing twice is harmless


def test_markdown_table_lists_every_label() -> None:
    table = markdown_table()
    assert table.splitlines()[0] == ("| label | what | parameters over the class defaults |"
                                     " field |")
    rows = [line.split("|")[1].strip().strip("`") for line in table.splitlines()[2:]]
    assert rows == list(labels())
    assert "`guidance_to='position'`" in table and "| paper |" in table


# ---- a toy optimizer, registered in Python --------------------------------------------------

def test_registering_an_optimizer_class_makes_a_spec(toy: Algorithm) -> None:
    assert toy.name == "toy" and toy.cls is Toy
    assert toy.doc == "Pure random search over the box (a toy optimizer for the registry tests)."
    assert [v.name for v in toy.variants] == ["default"]
    assert "toy" in labels() and parse_label("TOY").label == "toy"
    np.testing.assert_array_equal(plan("paper-2d", algorithm="toy", population=10, iterations=3,
                                       smooth=False, stages=Stages()).path,
                                  direct_run("paper-2d", Toy))


@e2e
def test_a_registered_toy_plans_through_the_command_line(toy: Algorithm) -> None:
    proc = run_main("plan", "paper-2d", "-a", "TOY", *TINY, *BARE, "--json", "--no-smooth")
    assert proc.returncode in (0, 3), proc.stderr  # random search may well stay infeasible
    out = json.loads(proc.stdout)
    assert out["algorithm"] == "toy" and out["params"]["variant"] == "default"
    assert out["evaluations"] == 10 * 4 and len(out["history"]) == 4
    np.testing.assert_array_equal(out["path"], direct_run("paper-2d", Toy))
    helptext = run_main("plan", "--help").stdout
    assert "[ba|deba|cpfiba|cpfiba:paper|toy]" in " ".join(helptext.split())
    listing = run_main("algorithms")
    assert listing.returncode == 0
    assert any(line.split(None, 1) == ["toy", toy.doc] for line in listing.stdout.splitlines())
    assert "| `toy` |" in run_main("algorithms", "--markdown").stdout
    assert_user_error(run_main("plan", "paper-2d", "-a", "toy", "--variant", "paper"),
                      "toy has no variant 'paper' (variants: default)")


@e2e
def test_a_registered_toy_is_compared_with_the_bat_algorithm(toy: Algorithm,
                                                             tmp_path: Path) -> None:
    proc = run_main("compare", "paper-2d", "--algorithms", "toy,ba", "--runs", "2", *TINY,
                    "--out", tmp_path, "-q")
    assert proc.returncode == 0, proc.stderr
    with (tmp_path / "runs.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["algorithm"], r["seed"]) for r in rows] == [("toy", "0"), ("toy", "1"),
                                                          ("ba", "0"), ("ba", "1")]
    assert {int(r["evaluations"]) for r in rows} == {10 * 4}
    with (tmp_path / "summary.csv").open(newline="") as fh:
        assert [r["algorithm"] for r in csv.DictReader(fh)] == ["toy", "ba"]
    assert "| toy | 2 |" in (tmp_path / "summary.md").read_text()
    assert "| toy | ba |" in (tmp_path / "stats.md").read_text()
    toy_j = float(next(r for r in rows if r["algorithm"] == "toy" and r["seed"] == "1")["total"])
    alone = plan("paper-2d", algorithm="toy", seed=1, population=10, iterations=3, smooth=False,
                 stages=Stages())
    assert toy_j == float(alone.evaluation.total[0])


@e2e
def test_an_unregistered_algorithm_is_unknown_again(tmp_path: Path) -> None:
    register(Toy)
    unregister("toy")
    assert_user_error(run_main("plan", "paper-2d", "-a", "toy"), "--algorithm",
                      "unknown algorithm 'toy'")
    assert_user_error(run_main("compare", "paper-2d", "--algorithms", "toy", "--out", tmp_path),
                      "--algorithms: unknown algorithm 'toy'")


def test_a_registered_spec_with_variants() -> None:
    """An Algorithm spec brings its own variants; their parameters reach the optimizer."""
    register(Algorithm("toy", Toy, "random search", (Variant("default"),
                                                     Variant("narrow", {"share": 0.1},
                                                             doc="a tenth of the box"))))
    try:
        assert "toy:narrow" in labels()
        assert make_optimizer("toy:narrow").params["share"] == 0.1
        narrow = plan("paper-2d", algorithm="toy:narrow", population=10, iterations=3,
                      smooth=False, stages=Stages())
        assert narrow.algorithm == "toy:narrow"
        np.testing.assert_array_equal(narrow.path, direct_run("paper-2d", Toy, share=0.1))
        assert "| `toy:narrow` | a tenth of the box | `share=0.1` | band |" in markdown_table()
    finally:
        unregister("toy")


@e2e
def test_plan_variant_flag_and_label_are_the_same_run() -> None:
    by_flag = run_main("plan", "paper-2d", "-a", "CPFIBA", "--variant", "paper", *TINY, "--json")
    by_label = run_main("plan", "paper-2d", "-a", "cpfiba:paper", *TINY, "--json")
    assert by_flag.returncode == by_label.returncode and by_flag.returncode in (0, 3)
    a, b = json.loads(by_flag.stdout), json.loads(by_label.stdout)
    assert a["algorithm"] == b["algorithm"] == "cpfiba:paper+seed+polish"
    assert a["path"] == b["path"] and a["history"] == b["history"]
    assert a["flown"]["points"] == b["flown"]["points"]
    bare = json.loads(run_main("plan", "paper-2d", "-a", "cpfiba", "--variant", "paper", *TINY,
                               *BARE, "--json").stdout)
    assert bare["algorithm"] == "cpfiba:paper"
    assert_user_error(run_main("plan", "paper-2d", "-a", "ba", "--variant", "improved"),
                      "ba has no variant 'improved' (variants: default)")
    assert_user_error(run_main("plan", "paper-2d", "-a", "ba:paper"), "--algorithm",
                      "ba has no variant 'paper'")


# ---- a toy optimizer from an installed distribution (entry points) -------------------------

TOY_MODULE = '''
"""A third-party optimizer package, as pip would install it."""
from uavplan.optimize import Optimizer


class Toy(Optimizer):
    """Random search from the toyalgo package."""

    name = "toy"

    def _init_state(self, X, f):
        pass

    def _propose(self):
        return self.lower + self.rng.random((self.population, self.dims)) * self.span

    def _update(self, X, f):
        pass
'''


@pytest.fixture
def toy_distribution(tmp_path: Path) -> dict[str, str]:
    """A toyalgo distribution (module + dist-info with its entry point) on PYTHONPATH."""
    site = tmp_path / "site"
    (site / "toyalgo-0.1.dist-info").mkdir(parents=True)
    (site / "toyalgo.py").write_text(textwrap.dedent(TOY_MODULE))
    (site / "toyalgo-0.1.dist-info" / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: toyalgo\nVersion: 0.1\n")
    (site / "toyalgo-0.1.dist-info" / "entry_points.txt").write_text(
        f"[{ENTRY_POINT_GROUP}]\ntoy = toyalgo:Toy\n")
    path = os.pathsep.join(p for p in (str(site), os.environ.get("PYTHONPATH")) if p)
    return {**os.environ, "PYTHONPATH": path}


@e2e
def test_an_entry_point_algorithm_runs_in_a_real_process(toy_distribution: dict[str, str],
                                                         tmp_path: Path) -> None:
    listing = run_cli("algorithms", env=toy_distribution)
    assert listing.returncode == 0, listing.stderr
    assert f"{'toy':14s} Random search from the toyalgo package." in listing.stdout.splitlines()
    proc = run_cli("plan", "paper-2d", "-a", "toy", *TINY, *BARE, "--json", env=toy_distribution)
    assert proc.returncode in (0, 3), proc.stderr
    out = json.loads(proc.stdout)
    assert out["algorithm"] == "toy" and out["evaluations"] == 10 * 4
    # spawned workers find the entry point too
    proc = run_cli("compare", "paper-2d", "--algorithms", "toy,ba", "--runs", "2", *TINY,
                   "--workers", "2", "--out", tmp_path / "cmp", "-q", env=toy_distribution)
    assert proc.returncode == 0, proc.stderr
    with (tmp_path / "cmp" / "runs.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert sorted((r["algorithm"], r["seed"], r["evaluations"]) for r in rows) == [
        ("ba", "0", "40"), ("ba", "1", "40"), ("toy", "0", "40"), ("toy", "1", "40")]


def test_the_docs_show_the_registry_as_it_is() -> None:
    """docs/algorithms.md holds exactly `uavplan algorithms --markdown` between its markers."""
    from pathlib import Path

    from uavplan.optimize.registry import markdown_table

    text = (Path(__file__).resolve().parents[1] / "docs" / "algorithms.md").read_text()
    begin = text.index("<!-- registry:begin")
    inner = text[text.index("\n", begin) + 1:text.index("<!-- registry:end -->")]
    assert inner == markdown_table()
