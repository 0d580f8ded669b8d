"""uavplan: UAV path planning with the bat algorithm family (BA, DEBA, CPFIBA).

The Python API a notebook uses is the one the command line uses:
``load_scenario`` → ``plan`` (or ``PathProblem`` for the bare vectorised objective), ``evaluate``
to score paths, ``compare`` for multi-run campaigns.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

__all__ = ["PathProblem", "Plan", "Scenario", "compare", "evaluate", "load_scenario", "plan"]

if TYPE_CHECKING:
    from .model.problem import PathProblem
    from .model.scenario import Scenario
    from .planning.planner import Plan


def load_scenario(spec: Any) -> Scenario:
    """A built-in scenario by name, or a TOML file by path, validated."""
    from .model.scenario_file import load_scenario as _load

    return _load(spec)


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


def compare(scenario: Any, out_dir: Any, **kwargs: Any) -> list[Any]:
    """Run (or resume) a campaign into out_dir, write its tables and figures, return the runs
    (see uavplan.experiment.campaign.compare for the options)."""
    from .experiment.campaign import compare as _compare

    return _compare(scenario, out_dir, **kwargs)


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
