"""uavplan: UAV path planning with the bat algorithm family (BA, DEBA, CPFIBA).

The Python API a notebook uses is the one the command line uses:
``load_scenario`` → ``plan`` (or ``PathProblem`` for the bare vectorised objective), ``evaluate``
to score paths, ``compare`` for multi-run campaigns.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .version import __version__ as __version__

__all__ = ["PathProblem", "Plan", "Scenario", "compare", "evaluate", "load_scenario", "plan"]

if TYPE_CHECKING:
    from .model.problem import PathProblem
    from .model.scenario import Scenario
    from .planning.planner import Plan


def load_scenario(spec: Any, departure: Any = None) -> Scenario:
    """A built-in scenario by name, or a TOML file by path, validated; ``departure`` (RFC 3339
    text or seconds) overrides the file's."""
    from .model.scenario_file import load_scenario as _load

    return _load(spec, departure=departure)


def plan(scenario: Any, **kwargs: Any) -> Plan:
    """Optimise and smooth one path (see uavplan.planning.planner.plan)."""
    from .planning.planner import plan as _plan

    return _plan(scenario, **kwargs)


def evaluate(scenario: Any, paths: Any) -> Any:
    """Cost breakdown, violations and feasibility of paths (N, P, dim) or one path (P, dim)."""
    from .model.cost import evaluate_paths

    if not hasattr(scenario, "start"):
        scenario = load_scenario(scenario)
    return evaluate_paths(scenario, paths)


def compare(scenario: Any, out_dir: Any, algorithms: Any = None, runs: int = 30, seed: int = 0,
            population: int | None = None, iterations: int | None = None,
            waypoints: int | None = None, workers: int = 1, dask: str | None = None,
            force: bool = False, on_result: Any = None) -> list[Any]:
    """The Python API of `uavplan compare`: run (or resume) a campaign into out_dir, write its
    tables and figures, return the runs (labels and options as in uavplan.experiment.campaign)."""
    from .experiment.campaign import DEFAULT_ALGORITHMS, make_campaign, run_campaign
    from .experiment.outputs import CampaignResults, write_outputs
    from .optimize import DEFAULT_ITERATIONS, DEFAULT_POPULATION
    from .viz.plots import campaign_figures

    campaign = make_campaign(scenario, DEFAULT_ALGORITHMS if algorithms is None else algorithms,
                             runs, seed, DEFAULT_POPULATION if population is None else population,
                             DEFAULT_ITERATIONS if iterations is None else iterations, waypoints)
    records = run_campaign(campaign, out_dir, workers=workers, dask=dask, force=force,
                           on_result=on_result)
    write_outputs(CampaignResults.of(campaign, records), out_dir, campaign_figures)
    return records


def __getattr__(name: str) -> Any:
    """Lazy access to the main classes without importing numpy at package import."""
    if name == "PathProblem":
        from .model.problem import PathProblem

        return PathProblem
    if name == "Plan":
        from .planning.planner import Plan

        return Plan
    if name == "Scenario":
        from .model.scenario import Scenario

        return Scenario
    raise AttributeError(name)
