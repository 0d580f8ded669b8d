"""Command-line options shared by several commands, and the algorithm-label parameter type
whose choices come from the registry at parse time (so a newly registered optimizer runs)."""

from __future__ import annotations

from typing import Any

import click

from ..errors import UserError
from ..optimize import DEFAULT_ITERATIONS, DEFAULT_POPULATION, labels, parse_label


class AlgorithmLabel(click.ParamType):
    """ALGO[:VARIANT][+stage…], any case, checked against the registry; converts to the
    canonical label."""

    name = "algorithm"

    def get_metavar(self, param: click.Parameter, ctx: click.Context | None = None) -> str:
        """The registered labels, as click shows choices."""
        return "[" + "|".join(labels()) + "]"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None
                ) -> str:
        """The canonical label, or a usage error listing the registered ones."""
        from ..planning.stages import parse_method

        try:
            name, *stages = str(value).split("+")
            parse_method(value)
            return "+".join([parse_label(name).label, *(s.strip().lower() for s in stages)])
        except UserError as exc:
            self.fail(str(exc), param, ctx)


def budget_options(func: Any) -> Any:
    """--population, --iterations and --waypoints, shared by `plan` and `compare`."""
    func = click.option("--waypoints", type=click.IntRange(min=1), default=None,
                        help="Interior waypoints D (default: the scenario's).")(func)
    func = click.option("--iterations", type=click.IntRange(min=1), default=DEFAULT_ITERATIONS,
                        show_default=True, help="Iterations NC (the paper's 30).")(func)
    return click.option("--population", type=click.IntRange(min=2), default=DEFAULT_POPULATION,
                        show_default=True, help="Population N (the paper's 90).")(func)


def export_options(func: Any) -> Any:
    """The options shared by `plan --export` and `export`."""
    func = click.option("--altitude", type=float, default=None,
                        help="2D scenarios: flight altitude above home (m; default 50).")(func)
    func = click.option("--tolerance", type=click.FloatRange(min=0), default=None,
                        help="Cross-track tolerance of the thinned mission (m; default 0.5%"
                             " of the start-goal distance).")(func)
    func = click.option("--altitude-mode", type=click.Choice(["relative", "amsl"]),
                        default=None, help="Mission altitudes relative to home or above mean sea"
                                           " level (default: amsl in 3D, relative in 2D).")(func)
    return click.option("--origin", default=None, metavar="LAT,LON",
                        help="WGS84 origin of the local frame (when the scenario has none).")(func)
