"""Command-line options shared by several commands, the algorithm-label parameter type whose
choices come from the registry at parse time (so a newly registered optimizer runs), and the
checks of option combinations (every limit from uavplan.limits)."""

from __future__ import annotations

import math
import threading
from typing import Any

import click

from ..airspace.buffer import MAX_ZONE_MARGIN
from ..errors import ScenarioError, UserError
from ..limits import (
    HOME_ALTITUDE_RANGE,
    MAX_BATCH_POINTS,
    MAX_FLIGHT_ALTITUDE,
    MAX_ITERATIONS,
    MAX_POPULATION,
    MAX_SEED,
    MAX_WAYPOINTS,
)
from ..model.scenario import Scenario
from ..model.scenario_file import GLIDE_SLOPE_RANGE, MAX_SPEED, load_scenario, with_zone_margin
from ..optimize import DEFAULT_ITERATIONS, DEFAULT_POPULATION, labels, parse_label

#: --seed: a non-negative 64-bit integer (what SQLite stores and NumPy's generators take).
SEED = click.IntRange(0, MAX_SEED)


class AlgorithmLabel(click.ParamType):
    """ALGO[:VARIANT][+stage…], any case, checked against the registry; converts to the
    canonical label."""

    name = "algorithm"

    def get_metavar(self, param: click.Parameter, ctx: click.Context | None = None) -> str:
        """The registered labels and the stages, as click shows choices."""
        return "[" + "|".join(labels()) + "][+seed][+band][+polish]"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None
                ) -> str:
        """The canonical label (stages alone, such as seed+polish, run no search), or a usage
        error listing the registered ones."""
        from ..planning.stages import STAGE_NAMES, parse_method

        try:
            name, *stages = str(value).split("+")
            parse_method(value)
            if name.strip().lower() in STAGE_NAMES:
                return "+".join(s.strip().lower() for s in (name, *stages))
            return "+".join([parse_label(name).label, *(s.strip().lower() for s in stages)])
        except UserError as exc:
            self.fail(str(exc), param, ctx)


class FiniteFloat(click.ParamType):
    """A finite number in [lo, hi] (lo open on request): NaN and infinities name the flag."""

    name = "number"

    def __init__(self, lo: float, hi: float, lo_open: bool = False) -> None:
        """The accepted range."""
        self.lo, self.hi, self.lo_open = lo, hi, lo_open

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None
                ) -> float:
        """The value as a float, or a usage error saying the range."""
        try:
            number = float(value)
        except (TypeError, ValueError):
            self.fail(f"{value!r} is not a number", param, ctx)
        above = number > self.lo if self.lo_open else number >= self.lo
        if not (math.isfinite(number) and above and number <= self.hi):
            bracket = "(" if self.lo_open else "["
            self.fail(f"{value!r} is not a finite number in {bracket}{self.lo:g}, {self.hi:g}]",
                      param, ctx)
        return number


#: The largest --time-limit: Python's longest wait (threading.TIMEOUT_MAX, about 292 years on
#: 64-bit Linux), beyond which a timed wait overflows.
MAX_TIME_LIMIT = threading.TIMEOUT_MAX


def time_limit_option(default: float | None, help: str) -> Any:
    """--time-limit SECONDS: a finite number of seconds > 0 (NaN, which passes click's
    FloatRange because every comparison with it is false, names the flag)."""
    return click.option("--time-limit", type=FiniteFloat(0.0, MAX_TIME_LIMIT, lo_open=True),
                        default=default, show_default=default is not None, metavar="SECONDS",
                        help=help)


def zone_margin_option(func: Any) -> Any:
    """--zone-margin: the scenario's constraints.zone_margin, overridden."""
    return click.option("--zone-margin", type=FiniteFloat(0.0, MAX_ZONE_MARGIN), default=None,
                        metavar="METRES",
                        help="Stand-off kept from every no-fly zone and circle as drawn, and"
                             " inside the area polygon (default: the scenario's"
                             " constraints.zone_margin: 5 with coordinates = \"wgs84\", else"
                             " 0).")(func)


def budget_options(func: Any) -> Any:
    """--population, --iterations and --waypoints, shared by `plan` and `compare`."""
    func = click.option("--waypoints", type=click.IntRange(1, MAX_WAYPOINTS), default=None,
                        help="Interior waypoints D (default: the scenario's).")(func)
    func = click.option("--iterations", type=click.IntRange(1, MAX_ITERATIONS),
                        default=DEFAULT_ITERATIONS, show_default=True,
                        help="Iterations NC (the paper's 30).")(func)
    return click.option("--population", type=click.IntRange(2, MAX_POPULATION),
                        default=DEFAULT_POPULATION, show_default=True,
                        help="Population N (the paper's 90).")(func)


#: The parameters of the export options (refused on `plan` without --export).
EXPORT_FLAGS = ("origin", "altitude_mode", "tolerance", "altitude", "home_altitude",
                "allow_infeasible", "vehicle", "firmware", "speed", "no_fence", "glide_slope",
                "intent_volumes", "intent_buffer")


def export_options(func: Any) -> Any:
    """The options shared by `plan --export` and `export`."""
    func = click.option("--glide-slope", type=FiniteFloat(*GLIDE_SLOPE_RANGE), default=None,
                        metavar="DEG",
                        help="Fixed-wing landing glide slope in degrees (default: the"
                             " scenario's [vehicle] glide_slope_deg, 5).")(func)
    func = click.option("--no-fence", is_flag=True,
                        help="Leave the .plan's geofence empty (by default it holds every no-fly"
                             " zone and threat, and the flight-area polygon).")(func)
    func = click.option("--speed", type=FiniteFloat(0.0, MAX_SPEED, lo_open=True), default=None,
                        metavar="M/S",
                        help="Cruise speed: the .plan's cruiseSpeed and hoverSpeed, and a"
                             " DO_CHANGE_SPEED after take-off (default: the scenario's speed,"
                             " without the speed command).")(func)
    func = click.option("--firmware", type=click.Choice(["px4", "ardupilot"]), default="px4",
                        show_default=True, help="The .plan's firmwareType.")(func)
    func = click.option("--vehicle", type=click.Choice(["multirotor", "fixed-wing"]),
                        default=None,
                        help="The .plan's vehicleType and the take-off and landing items"
                             " (default: fixed-wing when the scenario has a min_turn_radius,"
                             " else multirotor).")(func)
    func = click.option("--allow-infeasible", is_flag=True,
                        help="Write mission files even for a path that fails its constraints"
                             " (named *-INFEASIBLE, with a warning).")(func)
    func = click.option("--home-altitude", type=FiniteFloat(*HOME_ALTITUDE_RANGE), default=None,
                        help="2D scenarios: AMSL height of the take-off point (m); needed for"
                             " AMSL altitudes (--altitude-mode amsl, geojson, kml).")(func)
    func = click.option("--altitude", type=FiniteFloat(0.0, MAX_FLIGHT_ALTITUDE, lo_open=True),
                        default=None,
                        help="2D scenarios: flight altitude above home (m; default 50).")(func)
    func = click.option("--tolerance", type=FiniteFloat(0.0, 1e9), default=None,
                        help="Cross-track tolerance of the thinned mission (m; default 0.5%"
                             " of the start-goal distance).")(func)
    func = click.option("--altitude-mode", type=click.Choice(["relative", "amsl", "terrain"]),
                        default=None,
                        help="Mission altitudes relative to home, above mean sea level, or above"
                             " the DEM under each waypoint (3D scenarios with a terrain;"
                             " default: amsl in 3D, relative in 2D).")(func)
    func = click.option("--intent-volumes", type=click.IntRange(1, 10_000), default=20,
                        show_default=True,
                        help="Most Volume4Ds of intent.json (--export intent).")(func)
    func = click.option("--intent-buffer", type=(FiniteFloat(0.0, 1e6), FiniteFloat(0.0, 1e6)),
                        default=(20.0, 30.0), show_default=True, metavar="METRES SECONDS",
                        help="intent.json's buffers: metres around the path (horizontally and"
                             " vertically) and seconds before and after.")(func)
    return click.option("--origin", default=None, metavar="LAT,LON",
                        help="WGS84 origin of the local frame (when the scenario has none).")(func)


def airspace_class_option(func: Any) -> Any:
    """--airspace-class, shared by `plan`, `info` and `export`: the scenario's
    ``airspace_classes`` from the command line."""
    return click.option("--airspace-class", "airspace_classes", multiple=True, metavar="CLASS",
                        help="Keep only the imported zones of these classes (OpenAir AC/AY,"
                             " ED-269 restriction; repeat or comma-separate); zones without a"
                             " class are always kept. Replaces the scenario's"
                             " airspace_classes.")(func)


def load_for_cli(scenario: str, airspace_classes: tuple[str, ...] = (),
                 margin: float | None = None, departure: str | None = None,
                 allow_distant_zones: bool = False) -> Scenario:
    """The scenario with --airspace-class, --zone-margin and --departure applied (a bad value
    names its flag; the readers' warnings are printed by echo_warnings once every input is
    checked, so that bad input stays one line)."""
    classes = tuple(c.strip() for value in airspace_classes for c in value.split(",")
                    if c.strip())
    if airspace_classes and not classes:
        raise UserError("--airspace-class: give a class name such as R, P, D or CTR")
    when: str | float | None = departure
    if departure is not None:
        try:
            when = float(departure)  # seconds, in local scenarios
        except ValueError:
            pass
    try:
        scn = load_scenario(scenario, classes or None, departure=when,
                            allow_distant_zones=allow_distant_zones)
    except ScenarioError as exc:
        if departure is not None and exc.key == "departure":
            raise UserError(f"--departure: {exc.reason}") from None
        raise
    return scn if margin is None else with_zone_margin(scn, margin)


def echo_warnings(scn: Any) -> None:
    """The airspace readers' warnings of a scenario on stderr, one line each."""
    for warning in scn.warnings:
        click.echo(f"uavplan: warning: {warning}", err=True)


def given(ctx: click.Context, name: str) -> bool:
    """True when the option was typed on the command line (not its default)."""
    return ctx.get_parameter_source(name) is click.core.ParameterSource.COMMANDLINE


def flag_name(ctx: click.Context, name: str) -> str:
    """The command-line spelling of a parameter of the running command."""
    return next(p.opts[0] for p in ctx.command.params if p.name == name)


def check_method(algorithm: str, variant: str | None, population: int) -> str:
    """The canonical label of --algorithm (``ALGO[:VARIANT][+stage…]``, or stages alone) with
    --variant, checked (with the population) against the registry before any work;
    UserError naming the flag."""
    from ..planning.stages import NO_SEARCH_ALGORITHM, STAGE_NAMES, parse_method

    base, *stages = algorithm.split("+")
    searching = base.strip().lower() not in STAGE_NAMES
    label = base if searching else NO_SEARCH_ALGORITHM
    if variant is not None:
        name, colon, named = label.partition(":")
        if colon:
            raise UserError(f"--variant: --algorithm {algorithm} already names the variant"
                            f" {named!r}; give one or the other")
        if not searching:
            raise UserError(f"--variant: --algorithm {algorithm} runs no search")
        try:
            label = parse_label(f"{name}:{variant}").label
        except UserError as exc:
            raise UserError(f"--variant: {exc}") from None
    try:
        method = parse_label(label)
        parse_method("+".join([label, *stages]) if searching else algorithm)
    except UserError as exc:
        raise UserError(f"--algorithm: {exc}") from None
    try:
        method.algorithm.make(population, method.variant.name)
    except UserError as exc:
        raise UserError(f"--population: {exc}") from None
    return "+".join([method.label, *stages]) if searching else algorithm


def check_batch(population: int, waypoints: int) -> None:
    """N · (D + 2) within MAX_BATCH_POINTS: one population's paths must fit in memory."""
    if population * (waypoints + 2) > MAX_BATCH_POINTS:
        raise UserError(f"--population: N = {population} paths of D + 2 = {waypoints + 2} points"
                        f" is over the limit of {MAX_BATCH_POINTS} points per population"
                        f" (lower --population or --waypoints)")


def departure_option(func: Any) -> Any:
    """--departure: the departure time, overriding the scenario's `departure` key."""
    return click.option("--departure", default=None, metavar="TIME",
                        help="Departure time: RFC 3339 UTC (e.g. 2026-12-24T09:00:00Z) in wgs84"
                             " scenarios, seconds in local ones (overrides the scenario's"
                             " departure).")(func)

