"""Scenario files: :func:`load_scenario` reads a built-in name or a TOML path (see
docs/scenarios.md), validates every key before any work starts, and raises
:class:`~uavplan.errors.ScenarioError` naming the file, the key and what is wrong."""

from __future__ import annotations

import difflib
import math
import os
import tomllib
from collections.abc import Iterator
from dataclasses import replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..airspace.buffer import MAX_ZONE_MARGIN, buffer_zones, shrink_area
from ..airspace.distance_check import ALLOW_KEY, distant_zones_problem, swapped_position_hint
from ..airspace.intents import Volume4D, read_intents, rfc3339_seconds
from ..airspace.ring_union import Face
from ..airspace.timed import ALWAYS, Dynamic, MovingThreat, TimedZone, applicability_windows
from ..airspace.zones import (
    PolygonZones,
    oriented,
    ring_problem,
    ring_problems,
    ring_vertices,
    ring_views,
    rings_cross,
)
from ..errors import ScenarioError, UserError, shorten
from ..limits import (
    HOME_ALTITUDE_RANGE,
    MAX_COORDINATE,
    MAX_FLIGHT_ALTITUDE,
    MAX_PEAKS,
    MAX_PENALTY,
    MAX_SAMPLES,
    MAX_SCENARIO_BYTES,
    MAX_THREATS,
    MAX_WAYPOINTS,
    MAX_WEIGHT,
    MAX_ZONE_VERTICES,
    MIN_CEILING,
    MIN_SPREAD_FRACTION,
)
from ..terrain.ground import FlatTerrain, PeaksTerrain, Terrain
from ..terrain.wgs84 import (
    NEEDS_ORIGIN,
    check_origin,
    frame_problem,
    geodetic_to_local,
    local_to_geodetic,
)
from .relevance import default_area, touching
from .scenario import (
    Area,
    Constraints,
    CostSettings,
    DrawnAirspace,
    RallyPoint,
    Ring,
    Scenario,
    Threat,
    Zone,
)


def builtin_names() -> list[str]:
    """Names of the scenarios shipped with the package."""
    folder = resources.files("uavplan") / "scenarios"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def builtin_path(name: str) -> Path:
    """Filesystem path of a built-in scenario."""
    return Path(str(resources.files("uavplan") / "scenarios" / f"{name}.toml"))


def load_scenario(spec: str | Path, airspace_classes: tuple[str, ...] | None = None,
                  departure: str | float | None = None, *,
                  allow_distant_zones: bool = False) -> Scenario:
    """Load a built-in scenario by name or a TOML file by path, fully validated;
    ``airspace_classes`` (the CLI's --airspace-class) and ``departure`` (RFC 3339 text or
    seconds, as the file's key) replace the file's keys of those names; allow_distant_zones as
    the scenario key (--allow-distant-zones)."""
    return parse_scenario_text(*scenario_text(spec), airspace_classes=airspace_classes,
                               departure=departure, allow_distant_zones=allow_distant_zones)


def scenario_text(spec: str | Path) -> tuple[str, Path]:
    """The text and path of a built-in scenario or a scenario file (a regular file of at most
    MAX_SCENARIO_BYTES; UserError otherwise)."""
    from ..files import read_text_file

    spec = str(spec)
    if not spec.endswith(".toml") and spec in builtin_names():
        path = builtin_path(spec)
    else:
        path = Path(spec)
        try:
            os.stat(path)
        except (FileNotFoundError, NotADirectoryError):
            hint = _did_you_mean(spec, builtin_names())
            raise UserError(f"{shorten(spec)}: no such scenario file or built-in name"
                            f" (built-ins: {', '.join(builtin_names())}){hint}") from None
        except OSError as exc:
            raise UserError(f"{shorten(spec)}: cannot read scenario file:"
                            f" {exc.strerror or exc}") from None
    return read_text_file(path, "scenario file", MAX_SCENARIO_BYTES), path


def parse_scenario_text(text: str, source: str | Path,
                        airspace_classes: tuple[str, ...] | None = None,
                        departure: str | float | None = None, *,
                        allow_distant_zones: bool = False) -> Scenario:
    """A scenario from the TOML text of the file ``source``, fully validated."""
    try:
        data = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, ValueError, RecursionError) as exc:
        raise ScenarioError(str(source), "", f"malformed TOML: {exc}") from None
    return parse_scenario(data, source=source, airspace_classes=airspace_classes,
                          departure=departure, allow_distant_zones=allow_distant_zones)


def parse_scenario(data: dict[str, Any], source: str | Path = "<scenario>",
                   airspace_classes: tuple[str, ...] | None = None,
                   departure: str | float | None = None, *,
                   allow_distant_zones: bool = False) -> Scenario:
    """Validate a scenario mapping (as read from TOML) and build the Scenario;
    ``airspace_classes`` and ``departure`` replace the mapping's keys of those names."""
    if airspace_classes is not None:
        data = {**data, "airspace_classes": list(airspace_classes)}
    if departure is not None:
        data = {**data, "departure": departure}
    parser = _Parser(str(source))
    parser.allow_distant = allow_distant_zones
    return parser.scenario(data)


def _did_you_mean(word: str, options: list[str] | tuple[str, ...]) -> str:
    close = difflib.get_close_matches(word, list(options), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


TOP_KEYS = ("name", "description", "coordinates", "start", "goal", "area", "waypoints",
            "reference_cost", "threat", "zone", "zones", "vehicle", "cost", "constraints",
            "terrain", "origin", "rally", "airspace_classes", "authorisations",
            "departure", "intents", "intent_margin", "ground_altitude", ALLOW_KEY)
#: Keys whose errors [lat, lon] given as metres can cause (the degrees hint's only keys).
POSITION_KEYS = ("start", "goal", "area", "threat", "zone", "terrain", "origin")
#: Metres within which the boundaries of two inclusion areas meet (a vertex is moved onto the
#: other's edge): an edge two fences share in lat/lon is no straight line in metres (1.3 mm
#: off over 11 km), and 1 cm is far inside GPS error and the default zone margin.
JOIN_TOLERANCE = 0.01
#: The name of a no-fly zone made of a hole in the union of several inclusion areas.
UNION_HOLE = "outside the inclusion areas (a hole in their union)"
#: How horizontal positions are given: metres east/north of `origin`, or [lat, lon] degrees.
COORDINATES = ("local", "wgs84")
ZONE_KEYS = ("polygon", "name", "floor", "top", "active")
THREAT_KEYS = ("center", "radius", "factor", "active", "track", "velocity", "name")
VEHICLE_KEYS = ("speed", "glide_slope_deg", "min_speed", "max_speed", "allow_wait")
#: A fixed-wing's landing glide slope (degrees): PX4's landing-slope parameter FW_LND_ANG
#: takes 1-15 (5 by default); below 1° an approach needs > 57 m per metre of height.
GLIDE_SLOPE_RANGE = (1.0, 15.0)
RALLY_KEYS = ("position", "altitude")
#: Fastest cruise speed accepted (m/s).
MAX_SPEED = 1000.0
COST_KEYS = ("k1", "k2", "fuel_per_length", "hover_energy", "samples", "penalty",
             "altitude_term")
ALTITUDE_TERMS = ("waypoints", "integral")
CONSTRAINT_KEYS = ("ceiling", "min_clearance", "max_climb_deg", "min_turn_radius",
                   "zone_margin")
#: constraints.zone_margin when the file does not set it (metres): 5 m where positions are
#: real (lat/lon), 0 in local scenarios (their maps are drawn to be touched, as the paper's).
DEFAULT_ZONE_MARGIN = {"local": 0.0, "wgs84": 5.0}
CONSTRAINTS_3D = ("ceiling", "min_clearance", "max_climb_deg")
#: Largest |time| of a local scenario (seconds) and most windows of one zone.
MAX_TIME, MAX_WINDOWS = 1e12, 10_000
#: Sides of the polygon circumscribing an intent's circle.
CIRCLE_SIDES = 64
#: Longest name, description and terrain source (characters).
NAME_LENGTH, DESCRIPTION_LENGTH, SOURCE_LENGTH = 200, 10_000, 4_096


class _Parser:
    """Reads one scenario mapping, raising ScenarioError(file, key, reason) on the first problem."""

    def __init__(self, file: str) -> None:
        self.file = file
        self.geographic = False  # positions given as [lat, lon] (coordinates = "wgs84")
        self.origin: tuple[float, float] | None = None
        self.rally: list[tuple[str, RallyPoint]] = []  # (where it was given, the point)
        self.inclusions: list[tuple[Ring, str]] = []  # imported inclusion areas, where from
        self.advisories: list[Zone] = []  # imported zones shown, not avoided
        self.agl: list[tuple[int, bool, bool, str]] = []  # zones whose floor/top are AGL
        self.warnings: list[str] = []
        self.departure: float | None = 0.0  # clock seconds; None: wgs84 without one
        self.scheduled: list[TimedZone] = []  # imported zones of limited applicability
        self.allow_distant = False  # zone files far from the flight accepted (ALLOW_KEY)
        self.route: tuple[tuple[float, ...], tuple[float, ...]] | None = None  # start, goal

    def fail(self, key: str, reason: str) -> ScenarioError:
        return ScenarioError(self.file, key, reason)

    def check_keys(self, table: Any, allowed: tuple[str, ...], prefix: str) -> dict[str, Any]:
        if not isinstance(table, dict):
            raise self.fail(prefix.rstrip("."), "must be a table")
        for key in table:
            if key not in allowed:
                raise self.fail(prefix + key, "unknown key" + _did_you_mean(key, allowed))
        return table

    def number(self, value: Any, key: str, *, lo: float | None = None, hi: float | None = None,
               lo_open: bool = False) -> float:
        """A finite float in [lo, hi] (lo open on request)."""
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(key, f"must be a number, got {type(value).__name__}"
                                 f" {shorten(repr(value), 60)}")
        try:
            value = float(value)
        except OverflowError:
            raise self.fail(key, f"must be a finite number, got an integer of"
                                 f" {value.bit_length()} bits (beyond the float range)") from None
        if not math.isfinite(value):
            raise self.fail(key, f"must be a finite number, got {value}")
        if lo is not None and (value <= lo if lo_open else value < lo):
            raise self.fail(key, f"must be {'>' if lo_open else '>='} {lo:g}, got {value:g}")
        if hi is not None and value > hi:
            raise self.fail(key, f"must be <= {hi:g}, got {value:g}")
        return value

    def integer(self, value: Any, key: str, *, lo: int, hi: int) -> int:
        """An integer in [lo, hi]."""
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(key, f"must be an integer, got {type(value).__name__}"
                                 f" {shorten(repr(value), 60)}")
        if value < lo:
            raise self.fail(key, f"must be >= {lo}, got {shorten(str(value), 40)}")
        if value > hi:
            raise self.fail(key, f"must be <= {hi} (the documented limit), got"
                                 f" {shorten(str(value), 40)}")
        return int(value)

    def coordinate(self, value: Any, key: str, *, lo: float = -MAX_COORDINATE,
                   lo_open: bool = False) -> float:
        """A number within the coordinate range (metres)."""
        return self.number(value, key, lo=lo, hi=MAX_COORDINATE, lo_open=lo_open)

    def vector(self, value: Any, key: str, lengths: tuple[int, ...]) -> tuple[float, ...]:
        """An array of so many coordinates."""
        if not isinstance(value, list):
            raise self.fail(key, f"must be an array of {' or '.join(map(str, lengths))} numbers")
        if len(value) not in lengths:
            raise self.fail(key, f"must have {' or '.join(map(str, lengths))} numbers,"
                                 f" got {len(value)}")
        return tuple(self.coordinate(v, f"{key}[{i}]") for i, v in enumerate(value))

    def position(self, value: Any, key: str, lengths: tuple[int, ...]) -> tuple[float, ...]:
        """A point whose first two numbers are x, y (metres) or, with coordinates = "wgs84",
        lat, lon (degrees), mapped to the local frame; further numbers pass through."""
        if not self.geographic:
            return self.vector(value, key, lengths)
        if not isinstance(value, list) or len(value) not in lengths:
            want = " or ".join(f"[lat, lon{', alt' * (n - 2)}]" for n in lengths)
            raise self.fail(key, f"must be {want} (coordinates = \"wgs84\": degrees, then"
                                 f" metres)")
        lat = self.number(value[0], f"{key}[0]", lo=-90.0, hi=90.0)
        lon = self.number(value[1], f"{key}[1]", lo=-180.0, hi=180.0)
        rest = tuple(self.coordinate(v, f"{key}[{i}]") for i, v in enumerate(value[2:], 2))
        return (*self.to_local([(lat, lon)])[0], *rest)

    def to_local(self, points: list[tuple[float, float]]) -> list[tuple[float, float]]:
        """(lat, lon) degrees → local (x, y) metres about the origin (exact WGS84)."""
        assert self.origin is not None
        lat, lon = np.array(points, dtype=float).reshape(-1, 2).T
        x, y, _ = geodetic_to_local(lat, lon, np.zeros_like(lat), self.origin)
        return [(float(a), float(b)) for a, b in zip(x, y, strict=True)]

    def rings_to_local(self, rings: list[Ring]) -> Iterator[np.ndarray]:
        """Rings of (lat, lon) degrees → local (x, y) metres (V, 2), converted in one call and
        kept as arrays for the checks that follow, which took lists of pairs and converted
        them again each (a national file's warm load, with those checks: 1.60 → 0.90 CPU s)."""
        assert self.origin is not None
        if not rings:
            return iter(())
        lat_lon, sizes = ring_vertices(rings)
        x, y, _ = geodetic_to_local(lat_lon[:, 0], lat_lon[:, 1], np.zeros(len(lat_lon)),
                                    self.origin)
        return iter(ring_views(np.column_stack([x, y]), sizes))

    def choice(self, value: Any, key: str, options: tuple[str, ...]) -> str:
        """One of the named options."""
        if value not in options:
            raise self.fail(key, f"must be one of {', '.join(repr(o) for o in options)}, got"
                                 f" {value!r}")
        return value

    def text(self, value: Any, key: str, limit: int) -> str:
        """A string of at most limit characters, without control characters."""
        if not isinstance(value, str):
            raise self.fail(key, f"must be a string, got {type(value).__name__}")
        if len(value) > limit:
            raise self.fail(key, f"must have at most {limit} characters, got {len(value)}")
        if any(ord(c) < 32 or ord(c) == 127 for c in value):
            raise self.fail(key, "must not contain control characters (line breaks, tabs)")
        return value

    def scenario(self, data: dict[str, Any]) -> Scenario:
        """The scenario of a whole file's mapping."""
        self.check_keys(data, TOP_KEYS, "")
        for required in ("start", "goal"):
            if required not in data:
                raise self.fail(required, "missing (required)")
        coordinates = self.choice(data.get("coordinates", "local"), "coordinates", COORDINATES)
        self.geographic = coordinates == "wgs84"
        self.origin = self.origin_of(data)
        if data.get(ALLOW_KEY, False) is not False:
            if data[ALLOW_KEY] is not True:
                raise self.fail(ALLOW_KEY, "must be true or false")
            self.allow_distant = True
        try:
            return self.build(data, coordinates)
        except ScenarioError as exc:
            hint = "" if self.geographic or not exc.key.startswith(POSITION_KEYS) else \
                self.degrees_hint(data)
            if not hint:
                raise
            raise ScenarioError(exc.file, exc.key, exc.reason + hint) from None

    def origin_of(self, data: dict[str, Any]) -> tuple[float, float] | None:
        """The WGS84 origin: the file's, or with coordinates = "wgs84" the start's lat/lon."""
        if "origin" in data:
            if not isinstance(data["origin"], list):
                raise self.fail("origin", "must be an array of 2 numbers [lat, lon] (degrees)")
            if len(data["origin"]) != 2:
                raise self.fail("origin", f"must have 2 numbers, got {len(data['origin'])}")
            lat, lon = (self.number(v, f"origin[{i}]") for i, v in enumerate(data["origin"]))
        elif self.geographic:
            start = data["start"]
            if not isinstance(start, list) or len(start) not in (2, 3):
                raise self.fail("start", "must be [lat, lon] or [lat, lon, alt]"
                                         " (coordinates = \"wgs84\")")
            lat = self.number(start[0], "start[0]", lo=-90.0, hi=90.0)
            lon = self.number(start[1], "start[1]", lo=-180.0, hi=180.0)
        else:
            return None
        try:
            return check_origin(lat, lon)
        except UserError as exc:
            raise self.fail("", str(exc)) from None

    def degrees_hint(self, data: dict[str, Any]) -> str:
        """A hint when a local scenario's start and goal look like [lat, lon] degrees (near its
        origin, or anywhere when it has none): coordinates = "wgs84" was probably meant."""
        points = [data.get("start"), data.get("goal")]
        if not all(isinstance(p, list) and len(p) >= 2 and all(
                isinstance(v, int | float) and not isinstance(v, bool) for v in p[:2])
                for p in points):
            return ""
        if not all(abs(p[0]) <= 90 and abs(p[1]) <= 180 for p in points):
            return ""
        if all(abs(v) < 1.0 for p in points for v in p[:2]):  # a tiny local scenario, not the
            return ""  # Gulf of Guinea: metres were meant
        near = self.origin is None or all(abs(p[0] - self.origin[0]) < 5 and
                                          abs(p[1] - self.origin[1]) < 5 for p in points)
        if not near or math.dist(points[0][:2], points[1][:2]) > 5:
            return ""
        return (" (start and goal look like [lat, lon] in degrees; positions are metres"
                " east/north of `origin` unless the file sets coordinates = \"wgs84\")")

    def build(self, data: dict[str, Any], coordinates: str) -> Scenario:
        """Every part of the scenario, in the local frame."""
        start = self.position(data["start"], "start", (2, 3))
        goal = self.position(data["goal"], "goal", (len(start),))
        dim = len(start)
        if math.dist(start[:2], goal[:2]) <= 1e-9:
            raise self.fail("goal", "must differ horizontally from start")
        name = self.text(data.get("name", Path(self.file).stem[:NAME_LENGTH]), "name",
                         NAME_LENGTH)
        description = self.text(data.get("description", ""), "description", DESCRIPTION_LENGTH)
        waypoints = self.integer(data.get("waypoints", 20), "waypoints", lo=1, hi=MAX_WAYPOINTS)
        reference = data.get("reference_cost")
        reference = None if reference is None else self.number(reference, "reference_cost",
                                                                lo=0.0, lo_open=True)
        self.route = (start, goal)
        self.departure = self.departure_of(data.get("departure"))
        threats, moving = self.threats(data.get("threat", []), dim)
        tables = len(threats)  # the imported no-fly circles follow
        self.rally_tables(data.get("rally", []))
        zones, timed = self.zone_tables(data.get("zone", []), dim)
        self.import_zones(data, dim, zones, threats)
        timed += self.scheduled
        intents = self.intents(data.get("intents", []), data.get("intent_margin", [0.0, 0.0]),
                               dim)
        cost = self.cost(data.get("cost", {}))
        constraints = self.constraints(data.get("constraints", {}), dim)
        inclusion, outside = self.inclusion_area(start, goal)
        zones += [Zone(hole, name=UNION_HOLE) for hole in outside]  # counter-clockwise
        area, area_polygon = self.area(data.get("area"), start, goal, threats[:tables],
                                       zones + [t.zone for t in (*timed, *intents)],
                                       threats[tables:], inclusion)
        terrain = self.terrain(data.get("terrain"), dim, self.origin, area)
        ground_altitude = self.ground_altitude(data, dim)
        if self.agl:  # (before the relevance filter: self.agl holds indices into all zones)
            zones = self.resolve_agl(zones, terrain or FlatTerrain(ground_altitude or 0.0), area)
        relevant = touching(area, zones, threats[tables:])  # the others cannot matter
        zones, threats = list(relevant.zones), threats[:tables] + list(relevant.circles)
        scn = Scenario(name=name, description=description, start=start, goal=goal, area=area,
                       waypoints=waypoints, threats=tuple(threats), cost=cost,
                       constraints=constraints, terrain=terrain, reference_cost=reference,
                       origin=self.origin, source=self.file, zones=tuple(zones),
                       area_polygon=area_polygon, coordinates=coordinates,
                       dropped_zones=relevant.dropped,
                       glide_slope_deg=self.glide_slope(data.get("vehicle", {})),
                       rally=tuple(point for _, point in self.rally),
                       advisory_zones=tuple(self.advisories), warnings=tuple(self.warnings),
                       departure=data.get("departure"),
                       departure_s=0.0 if self.departure is None else self.departure,
                       dynamic=Dynamic(tuple(timed), tuple(moving), tuple(intents)),
                       ground_altitude=ground_altitude, **self.vehicle(data.get("vehicle", {})))
        self.check_frame(data, scn)
        self.check_rally(scn)
        return with_zone_margin(scn, constraints.zone_margin, "constraints.zone_margin")

    def ground_altitude(self, data: dict[str, Any], dim: int) -> float | None:
        """ground_altitude: the AMSL height of a 3D scenario's flat ground (no [terrain]),
        in the range of an exported home's (HOME_ALTITUDE_RANGE); None when absent."""
        value = data.get("ground_altitude")
        if value is None:
            return None
        if dim == 2:
            raise self.fail("ground_altitude", "only for 3D scenarios (a 2D plan's export takes"
                                               " --home-altitude)")
        if data.get("terrain") is not None:
            raise self.fail("ground_altitude", "only over flat ground: a DEM's heights are AMSL"
                                               " already, and peaks rise from terrain.base")
        low, high = HOME_ALTITUDE_RANGE
        return self.number(value, "ground_altitude", lo=low, hi=high)

    def vehicle(self, table: Any) -> dict[str, Any]:
        """[vehicle]: the cruise speed, the speed range (m/s) and whether it may hover."""
        self.check_keys(table, VEHICLE_KEYS, "vehicle.")
        speed = self.number(table.get("speed", 15.0), "vehicle.speed", lo=0.0, hi=MAX_SPEED,
                            lo_open=True)
        low = table.get("min_speed")
        low = None if low is None else self.number(low, "vehicle.min_speed", lo=0.0,
                                                   hi=speed, lo_open=True)
        high = table.get("max_speed")
        high = None if high is None else self.number(high, "vehicle.max_speed", lo=speed,
                                                     hi=MAX_SPEED)
        wait = table.get("allow_wait", False)
        if not isinstance(wait, bool):
            raise self.fail("vehicle.allow_wait", f"must be true or false, got {wait!r}")
        return {"speed": speed, "min_speed": low, "max_speed": high, "allow_wait": wait}

    def glide_slope(self, table: dict[str, Any]) -> float:
        """[vehicle] glide_slope_deg: a fixed-wing's landing glide slope (degrees)."""
        low, high = GLIDE_SLOPE_RANGE
        return self.number(table.get("glide_slope_deg", 5.0), "vehicle.glide_slope_deg", lo=low,
                           hi=high)

    def rally_tables(self, items: Any) -> None:
        """[[rally]] tables: a position (x, y or lat, lon) and an altitude above home."""
        for key, item in self.records(items, "rally", RALLY_KEYS, MAX_THREATS):
            x, y = self.position(item["position"], f"{key}.position", (2,))
            altitude = self.number(item["altitude"], f"{key}.altitude", lo=0.0, lo_open=True,
                                   hi=MAX_FLIGHT_ALTITUDE)
            self.rally.append((key, RallyPoint((x, y), altitude)))

    def check_rally(self, scn: Scenario) -> None:
        """Every rally point inside the flight area and outside every zone's and threat's
        footprint (whatever the zone's floor and top): an aircraft sent there must not leave
        the area or enter a no-fly zone (ScenarioError naming the point)."""
        (xmin, xmax), (ymin, ymax) = scn.area
        if not self.rally:
            return
        n = len(scn.zones)
        zones = PolygonZones.of([Zone(z.polygon, z.holes, z.name) for z in scn.zones]) if n \
            else None  # the footprints: no floor, no top
        area = PolygonZones.of([Zone(scn.area_polygon)]) if scn.area_polygon else None
        for where, rally in self.rally:
            p = np.array([rally.position], dtype=float)
            depth = np.zeros(0) if zones is None else zones.pair_depth(
                np.tile(p, (n, 1)), np.zeros((n, 2)), np.arange(n))[0]
            problem = ""
            if not (xmin <= p[0, 0] <= xmax and ymin <= p[0, 1] <= ymax) or (
                    area is not None and area.points_depth(p)[0] <= 0.0):
                problem = "lies outside the flight area"
            elif np.any(depth > 0.0):
                zone = scn.zones[int(np.flatnonzero(depth > 0.0)[0])].name
                problem = f"lies inside zone {zone!r}"
            else:
                for i, t in enumerate(scn.threats):
                    if math.dist(rally.position, t.center[:2]) < t.radius:
                        problem = f"lies inside threat[{i}] (radius {t.radius:g})"
                        break
            if problem:
                raise self.fail(where, f"{_fmt(rally.position)} {problem}: a vehicle sent"
                                       f" there would leave the area or fly into a no-fly zone")

    def instant(self, value: Any, key: str) -> float:
        """A time on the scenario's clock: RFC 3339 text (POSIX seconds) in wgs84 scenarios,
        seconds in local ones."""
        if self.geographic:
            try:
                return rfc3339_seconds(value, "must be")
            except UserError as exc:
                raise self.fail(key, str(exc).removeprefix("must be: ")) from None
        return self.number(value, key, lo=-MAX_TIME, hi=MAX_TIME)

    def departure_of(self, value: Any) -> float | None:
        """The departure on the scenario's clock (None: a wgs84 scenario without one)."""
        if value is None:
            return None if self.geographic else 0.0
        return self.instant(value, "departure")

    def windows(self, value: Any, key: str) -> tuple[tuple[float, float], ...]:
        """active = [[start, end], …]: the windows of a scheduled zone, start < end."""
        if not isinstance(value, list) or not value:
            raise self.fail(key, "must be a non-empty array of [start, end] windows")
        if len(value) > MAX_WINDOWS:
            raise self.fail(key, f"{len(value)} windows is over the limit of {MAX_WINDOWS}")
        out = []
        for j, pair in enumerate(value):
            if not isinstance(pair, list) or len(pair) != 2:
                raise self.fail(f"{key}[{j}]", "must be a window [start, end]")
            a, b = (self.instant(v, f"{key}[{j}][{i}]") for i, v in enumerate(pair))
            if not a < b:
                raise self.fail(f"{key}[{j}]", "the window must end after it starts")
            out.append((a, b))
        return tuple(out)

    def track(self, value: Any, key: str, dim: int) -> tuple[tuple[float, ...], ...]:
        """track = [[t, x, y(, z)], …] (t, lat, lon(, alt) in wgs84), times increasing."""
        if not isinstance(value, list) or not value:
            raise self.fail(key, "must be a non-empty array of [t, x, y] knots"
                            + (" ([t, lat, lon])" if self.geographic else ""))
        if len(value) > MAX_ZONE_VERTICES:
            raise self.fail(key, f"{len(value)} knots is over the limit of {MAX_ZONE_VERTICES}")
        lengths = (3, 4) if dim == 3 else (3,)
        out = []
        for j, knot in enumerate(value):
            if not isinstance(knot, list) or len(knot) not in lengths:
                raise self.fail(f"{key}[{j}]", f"must be [t, x, y{', z' * (dim == 3)}]"
                                f"{' with z optional' if dim == 3 else ''}")
            t = self.instant(knot[0], f"{key}[{j}][0]")
            if out and not t > out[-1][0]:
                raise self.fail(f"{key}[{j}][0]", "knot times must increase")
            out.append((t, *self.position(list(knot[1:]), f"{key}[{j}]", (len(knot) - 1,))))
        if len({len(k) for k in out}) > 1:
            raise self.fail(key, "every knot must have the same number of coordinates")
        return tuple(out)

    def zone_tables(self, items: Any, dim: int) -> tuple[list[Zone], list[TimedZone]]:
        """[[zone]] tables: a simple polygon, a name, in 3D a floor and a top, and windows
        (``active``): the static zones and the timed ones."""
        if not isinstance(items, list):
            raise self.fail("zone", "must be an array of tables ([[zone]])")
        out: list[Zone] = []
        timed: list[TimedZone] = []
        for i, item in enumerate(items):
            key = f"zone[{i}]"
            self.check_keys(item, ZONE_KEYS, key + ".")
            if "polygon" not in item:
                raise self.fail(f"{key}.polygon", "missing (required: >= 3 vertices)")
            ring = self.ring(item["polygon"], f"{key}.polygon")
            name = self.text(item.get("name", ""), f"{key}.name", NAME_LENGTH)
            floor, top = self.band(item, key, dim)
            problem = ring_problem(np.array(ring), self.tolerance(ring))
            if problem:
                raise self.fail(f"{key}.polygon", f"{problem}" + (f" (zone {name!r})"
                                                                  if name else ""))
            zone = Zone(oriented(ring), (), name or key, floor, top)
            if "active" in item:
                windows = self.windows(item["active"], f"{key}.active")
                if self.departure is not None:  # without one, scheduled zones are always on
                    timed.append(TimedZone(zone, windows))
                    continue
            out.append(zone)
        if len(out) + len(timed) > MAX_THREATS:
            raise self.fail("zone", f"{len(out) + len(timed)} zones is over the limit of"
                                    f" {MAX_THREATS}")
        return out, timed

    def ring(self, value: Any, key: str) -> list[tuple[float, float]]:
        """A polygon's vertices [[x, y], …] (or [[lat, lon], …]), at least 3, local metres."""
        if not isinstance(value, list) or len(value) < 3:
            raise self.fail(key, "must be an array of >= 3 vertices [[x, y], ...]"
                            + (" ([lat, lon] degrees)" if self.geographic else ""))
        if len(value) > MAX_ZONE_VERTICES:
            raise self.fail(key, f"{len(value)} vertices is over the limit of"
                                 f" {MAX_ZONE_VERTICES}")
        points = [self.position(v, f"{key}[{j}]", (2,)) for j, v in enumerate(value)]
        if len(points) > 3 and points[0] == points[-1]:
            points = points[:-1]  # a closed ring: the repeated vertex dropped
        return [(p[0], p[1]) for p in points]

    def band(self, item: dict[str, Any], key: str, dim: int) -> tuple[float | None, float | None]:
        """A zone's floor and top (metres, 3D only; None: unlimited)."""
        values = []
        for bound in ("floor", "top"):
            if bound in item and dim == 2:
                raise self.fail(f"{key}.{bound}", "only for 3D scenarios (start and goal have"
                                                  " 2 coordinates)")
            values.append(None if bound not in item else
                          self.coordinate(item[bound], f"{key}.{bound}"))
        floor, top = values
        if floor is not None and top is not None and not floor < top:
            raise self.fail(f"{key}.top", f"must be above the floor ({floor:g}), got {top:g}")
        return floor, top

    @staticmethod
    def tolerance(ring: Any) -> float:
        """Geometry tolerance of a ring: 1e-9 of its coordinates' size."""
        return 1e-9 * max(1.0, float(np.max(np.abs(np.asarray(ring, dtype=float)))))

    def import_zones(self, data: dict[str, Any], dim: int, zones: list[Zone],
                     threats: list[Threat]) -> None:
        """zones = ["file", …]: GeoJSON / ED-269 / KML / QGroundControl / OpenAir airspace,
        appended to the zones (polygons) and threats (no-fly cylinders), the zones kept by
        ``airspace_classes`` and those lifted by ``authorisations`` shown, not avoided; the
        inclusion areas, AGL limits and warnings are kept on the parser for later."""
        from ..airspace.rally import read_rally_points
        from ..airspace.readers import AGL, Airspace, read_airspace

        files = data.get("zones", [])
        if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
            raise self.fail("zones", "must be an array of file names (GeoJSON, ED-269, KML,"
                                     " QGroundControl .plan or OpenAir)")
        if files and self.origin is None:
            raise self.fail("zones", f"the airspace files are in WGS84 and {NEEDS_ORIGIN}")
        classes = self.names(data.get("airspace_classes"), "airspace_classes", upper=True)
        authorised = self.names(data.get("authorisations"), "authorisations", upper=False)
        lifted: set[str] = set()
        for i, name in enumerate(files):
            path = Path(self.text(name, f"zones[{i}]", SOURCE_LENGTH))
            if not path.is_absolute():
                path = Path(self.file).parent / path
            where = shorten(str(path))
            rally = read_rally_points(path) if path.suffix.lower() == ".plan" else None
            if rally is not None and rally.points and not rally.fenced:
                airspace = Airspace((), (), (), str(path))  # rally points only
            else:
                airspace = read_airspace(path)
                self.warnings += airspace.warnings
                self.check_distant(airspace, where)
            for k, (lat, lon, alt) in enumerate(rally.points if rally else (), start=1):
                if not 0.0 < alt <= MAX_FLIGHT_ALTITUDE:
                    raise UserError(f"{where}: rally point {k}: altitude {alt:g} must be in"
                                    f" (0, {MAX_FLIGHT_ALTITUDE:g}] m above home")
                point = RallyPoint(self.to_local([(lat, lon)])[0], alt)
                self.rally.append((f"{where}: rally point {k}", point))
            local = self.rings_to_local([r for geo in airspace.zones
                                         for r in (geo.exterior, *geo.holes)])
            per_zone = [[next(local) for _ in range(1 + len(geo.holes))]
                        for geo in airspace.zones]
            problems = iter(self.ring_problems(per_zone))
            for k, (geo, rings) in enumerate(zip(airspace.zones, per_zone, strict=True)):
                problem = next(problems)  # (skipped zones' too)
                if classes is not None and geo.kind and not classes & set(geo.kind.split()):
                    continue
                label = geo.name or f"zone {k + 1}"
                self.check_imported(rings, f"{where}: {label}", problem)
                # a 2D path has no altitude: the zone applies in full
                floor, top = (None, None) if dim == 2 else (geo.floor, geo.top)
                zone = Zone(oriented(rings[0]), tuple(oriented(h, ccw=False) for h in rings[1:]),
                            label, floor, top, geo.kind, geo.applicability)
                if geo.avoid and authorised and geo.identifier in authorised:
                    lifted.add(geo.identifier)
                if not geo.avoid or geo.identifier in lifted:
                    self.advisories.append(zone)
                    continue
                agl = dim == 3 and AGL in (geo.floor_reference, geo.top_reference)
                if geo.applicability and self.departure is not None and not agl:
                    # an obstacle only while it applies (an AGL one stays always on: safe)
                    windows = schedule_windows(geo.applicability, self.departure,
                                               f"{where}: {label}")
                    if windows:
                        self.scheduled.append(TimedZone(zone, windows))
                    continue
                if agl:
                    self.agl.append((len(zones), geo.floor_reference == AGL and floor is not None,
                                     geo.top_reference == AGL and top is not None,
                                     f"{where}: {label}"))
                zones.append(zone)
            for circle in airspace.circles:
                center = self.to_local([circle.center])[0]
                threats.append(Threat(center, circle.radius, circle.factor))
            for k, area_ring in enumerate(airspace.inclusions, start=1):
                ring = self.to_local(list(area_ring))
                problem = ring_problem(np.array(ring), self.tolerance(ring))
                if problem:
                    raise UserError(f"{where}: inclusion area {k}: {problem}")
                self.inclusions.append((oriented(ring), f"{where} (inclusion area {k})"))
        unknown = sorted((authorised or set()) - lifted)
        if unknown:
            raise self.fail("authorisations", f"{shorten(repr(unknown[0]), 60)} is the identifier"
                                              f" of no avoided ED-269 zone of the airspace files")
        if len(zones) > MAX_THREATS or len(threats) > MAX_THREATS:
            raise self.fail("zones", f"more than {MAX_THREATS} zones or circles in all")

    def names(self, value: Any, key: str, upper: bool) -> set[str] | None:
        """An optional array of short names (classes or identifiers); None when absent."""
        if value is None:
            return None
        if not isinstance(value, list) or not value:
            raise self.fail(key, "must be a non-empty array of strings")
        if len(value) > MAX_THREATS:
            raise self.fail(key, f"{len(value)} entries is over the limit of {MAX_THREATS}")
        out = set()
        for i, item in enumerate(value):
            text = self.text(item, f"{key}[{i}]", NAME_LENGTH).strip()
            if not text:
                raise self.fail(f"{key}[{i}]", "must not be empty")
            out.add(text.upper() if upper else text)
        return out

    def inclusion_area(self, start: tuple[float, ...], goal: tuple[float, ...]
                       ) -> tuple[Ring | None, tuple[Ring, ...]]:
        """The flight area of the imported inclusion areas: the connected piece of their union
        (uavplan.airspace.ring_union: overlapping or sharing an edge; a point in common joins
        nothing) that holds start and goal, as its exterior ring and its holes (no-fly: outside
        every area); an error when start and goal lie in pieces apart."""
        from ..airspace.ring_union import union_faces

        if len(self.inclusions) <= 1:
            return (self.inclusions[0][0] if self.inclusions else None), ()
        rings = [ring for ring, _ in self.inclusions]
        holding = [[k for k, ring in enumerate(rings) if _inside(ring, p)] for p in (start, goal)]
        if not holding[0]:  # check_endpoints names the end outside
            return rings[(holding[1] or [0])[0]], ()
        tol = max(JOIN_TOLERANCE, *(self.tolerance(ring) for ring in rings))
        cluster = _box_cluster(rings, holding[0][0], tol)
        if len(cluster) == 1:
            faces = [Face(rings[cluster[0]])]
        else:
            found = union_faces([rings[k] for k in cluster], tol)
            if found is None:
                raise self.fail("zones", f"the union of the inclusion areas of"
                                         f" {self.inclusions[cluster[0]][1]} and"
                                         f" {len(cluster) - 1} more could not be formed:"
                                         f" merge them into one polygon")
            faces = found
        face_of = [next((f for f in faces if _in_face(f, p)), None) for p in (start, goal)]
        here = face_of[0]
        if here is None:
            raise self.fail("zones", "start lies on the boundary of the union of the inclusion"
                                     " areas, in none of its pieces")
        if face_of[1] is here or not holding[1]:  # (check_endpoints names a goal outside)
            if ring_problem(np.array(here.exterior), tol):
                raise self.fail("zones", f"the union of the inclusion areas of"
                                         f" {self.inclusions[holding[0][0]][1]} is no simple"
                                         f" polygon: merge them into one")
            return oriented(list(here.exterior)), tuple(oriented(list(h)) for h in here.holes)
        where_a, where_b = self.inclusions[holding[0][0]][1], self.inclusions[holding[1][0]][1]
        there = face_of[1]
        corners = {v for ring in (here.exterior, *here.holes) for v in ring}
        meet = there is not None and any(v in corners for ring in (there.exterior, *there.holes)
                                         for v in ring)
        why = ("they meet only at a point, and no path of any width passes a point: merge them"
               " into one polygon, or let them overlap") if meet \
            else "they do not touch, so no path joins them"
        raise self.fail("zones", f"start lies in {where_a} and goal in {where_b}: {why}")

    def resolve_agl(self, zones: list[Zone], ground: Terrain, area: Area) -> list[Zone]:
        """Zones with AGL limits made AMSL prisms that hold them: the floor above the lowest
        ground under the zone's box, the top above the highest (clipped to the area; over a
        DEM from its cells, see _ground_bounds); flat ground without a DEM is at ground_altitude
        (else 0)."""
        from dataclasses import replace

        for index, floor_agl, top_agl, where in self.agl:
            zone = zones[index]
            ring = np.array(zone.polygon)
            (x0, y0), (x1, y1) = ring.min(axis=0), ring.max(axis=0)
            box = ((max(x0, area[0][0]), min(x1, area[0][1])),
                   (max(y0, area[1][0]), min(y1, area[1][1])))
            if box[0][0] > box[0][1] or box[1][0] > box[1][1]:  # outside the area: in full
                zones[index] = replace(zone, floor=None, top=None)
                continue
            low, high = _ground_bounds(ground, box)
            floor = zone.floor + low if floor_agl and zone.floor is not None else zone.floor
            top = zone.top + high if top_agl and zone.top is not None else zone.top
            if floor is not None and top is not None and floor >= top:
                raise UserError(f"{where}: its floor ({floor:g} m AMSL over the ground here) is"
                                f" not below its top ({top:g} m)")
            zones[index] = replace(zone, floor=floor, top=top)
        return zones

    def ring_problems(self, zones: list[list[np.ndarray]]) -> list[tuple[int, str] | None]:
        """Per imported zone (its rings (V, 2)), its first ring that is no simple polygon
        (index, ring_problem's reason) or None, at the zone exterior's tolerance; all zones'
        rings checked in one call (ring_problems: near-1000's 1 040 zones, 33 → 8 ms)."""
        tols = [self.tolerance(rings[0]) for rings in zones for _ in rings]
        found = iter(ring_problems([r for rings in zones for r in rings], tols))
        out: list[tuple[int, str] | None] = []
        for rings in zones:
            reasons = [next(found) for _ in rings]
            out.append(next(((j, p) for j, p in enumerate(reasons) if p), None))
        return out

    def check_imported(self, rings: list[np.ndarray], where: str,
                       problem: tuple[int, str] | None) -> None:
        """An imported zone's rings: simple (``problem``: its first ring that is not, from
        ring_problems), holes inside the exterior and apart (UserError naming the file and
        the feature)."""
        if problem:
            j, reason = problem
            part = "polygon" if j == 0 else f"hole {j}"
            raise UserError(f"{where}: {part} {reason}")
        if len(rings) == 1:
            return
        tol = self.tolerance(rings[0])
        outer = PolygonZones.of([Zone(oriented(rings[0]))])
        for j, hole in enumerate(rings[1:], 1):
            if rings_cross(rings[0], hole, tol) or outer.points_depth(hole[:1])[0] <= 0.0:
                raise UserError(f"{where}: hole {j} must lie inside the polygon")
            for m, other in enumerate(rings[j + 1:], j + 1):
                if rings_cross(hole, other, tol):
                    raise UserError(f"{where}: holes {j} and {m} overlap")

    def records(self, items: Any, name: str, fields: tuple[str, ...], limit: int
                ) -> list[tuple[str, dict[str, Any]]]:
        """An array of at most limit tables ([[name]]) whose tables all have exactly these
        fields."""
        if not isinstance(items, list):
            raise self.fail(name, f"must be an array of tables ([[{name}]])")
        if len(items) > limit:
            raise self.fail(name, f"{len(items)} entries is over the limit of {limit}")
        out = []
        for i, item in enumerate(items):
            key = f"{name}[{i}]"
            self.check_keys(item, fields, key + ".")
            for required in fields:
                if required not in item:
                    raise self.fail(f"{key}.{required}", "missing (required)")
            out.append((key, item))
        return out

    def threats(self, items: Any, dim: int) -> tuple[list[Threat], list[MovingThreat]]:
        """[[threat]] tables: the static threats, and those that move (``track`` or
        ``velocity``) or are scheduled (``active``)."""
        if not isinstance(items, list):
            raise self.fail("threat", "must be an array of tables ([[threat]])")
        if len(items) > MAX_THREATS:
            raise self.fail("threat", f"{len(items)} entries is over the limit of {MAX_THREATS}")
        out, moving = [], []
        for i, item in enumerate(items):
            key = f"threat[{i}]"
            self.check_keys(item, THREAT_KEYS, key + ".")
            required = ("radius", "factor") + (() if "track" in item else ("center",))
            for field_name in required:
                if field_name not in item:
                    raise self.fail(f"{key}.{field_name}", "missing (required)")
            if "track" in item and ("center" in item or "velocity" in item):
                raise self.fail(f"{key}.track", "give a track or a center (with a velocity),"
                                                " not both")
            radius = self.coordinate(item["radius"], f"{key}.radius", lo=0.0, lo_open=True)
            factor = self.number(item["factor"], f"{key}.factor", lo=0.0, hi=MAX_WEIGHT)
            name = self.text(item.get("name", key), f"{key}.name", NAME_LENGTH)
            if "track" in item:
                if self.departure is None:
                    raise self.fail(f"{key}.track", "a moving threat needs a departure time"
                                                    " (the departure key or --departure)")
                track = self.track(item["track"], f"{key}.track", dim)
                windows = (self.windows(item["active"], f"{key}.active") if "active" in item
                           else ALWAYS)
                moving.append(MovingThreat(radius, factor, track=track, windows=windows,
                                           name=name))
                continue
            center = self.position(item["center"], f"{key}.center", (2, 3) if dim == 3 else (2,))
            velocity = ()
            if "velocity" in item:
                velocity = self.vector(item["velocity"], f"{key}.velocity", (len(center),))
                if self.departure is None:
                    raise self.fail(f"{key}.velocity", "a moving threat needs a departure time"
                                                       " (the departure key or --departure)")
            windows = ALWAYS
            if "active" in item:
                windows = self.windows(item["active"], f"{key}.active")
            if velocity or (windows != ALWAYS and self.departure is not None):
                moving.append(MovingThreat(radius, factor, center=center, velocity=velocity,
                                           windows=windows, name=name))
            else:
                out.append(Threat(center, radius, factor))
        return out, moving

    def intents(self, files: Any, margin: Any, dim: int) -> list[TimedZone]:
        """intents = ["file.json", …]: other flights' F3548 volumes as timed zones of kind
        "intent", widened by intent_margin = [metres, seconds]."""
        if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
            raise self.fail("intents", "must be an array of file names (ASTM F3548 Volume4D"
                                       " JSON)")
        if not isinstance(margin, list) or len(margin) != 2:
            raise self.fail("intent_margin", "must be [metres, seconds]")
        metres = self.coordinate(margin[0], "intent_margin[0]", lo=0.0)
        seconds = self.number(margin[1], "intent_margin[1]", lo=0.0, hi=MAX_TIME)
        if files and self.origin is None:
            raise self.fail("intents", f"the intents are in WGS84 and {NEEDS_ORIGIN}")
        if files and self.departure is None:
            raise self.fail("intents", "other flights' intents need a departure time (the"
                                       " departure key or --departure)")
        out = []
        for i, name in enumerate(files):
            path = Path(self.text(name, f"intents[{i}]", SOURCE_LENGTH))
            if not path.is_absolute():
                path = Path(self.file).parent / path
            for volume in read_intents(path):
                out.append(self.intent_zone(volume, metres, seconds, dim))
        return out

    def intent_zone(self, volume: Volume4D, metres: float, seconds: float, dim: int
                    ) -> TimedZone:
        """One volume as a timed prism in the local frame, widened by the margins: a circle
        as the circumscribed 64-gon of radius + margin, a polygon offset outward with mitred
        corners (which contain the round buffer)."""
        if volume.center is not None:
            c = self.to_local([volume.center])[0]
            r = (volume.radius + metres) / math.cos(math.pi / CIRCLE_SIDES)
            theta = np.arange(CIRCLE_SIDES) * (2 * math.pi / CIRCLE_SIDES)
            ring = oriented([(c[0] + r * math.cos(a), c[1] + r * math.sin(a)) for a in theta])
        else:
            ring = oriented(self.to_local(list(volume.polygon)))
            problem = ring_problem(np.array(ring), self.tolerance(ring))
            if problem:
                raise UserError(f"{volume.name}: volume.outline_polygon: {problem}")
            if metres > 0:
                ring = mitre_offset(ring, metres)
                if ring_problem(np.array(ring), self.tolerance(ring)):
                    raise UserError(f"{volume.name}: intent_margin {metres:g} m folds the"
                                    f" polygon over itself; use a smaller margin")
        floor = top = None
        if dim == 3:
            floor = None if volume.lower is None else volume.lower - metres
            top = None if volume.upper is None else volume.upper + metres
        start = -np.inf if volume.start is None else volume.start - seconds
        end = np.inf if volume.end is None else volume.end + seconds
        return TimedZone(Zone(oriented(ring), (), volume.name, floor, top), ((start, end),),
                         kind="intent")

    def cost(self, table: Any) -> CostSettings:
        self.check_keys(table, COST_KEYS, "cost.")
        d = CostSettings()
        k1 = self.number(table.get("k1", d.k1), "cost.k1", lo=0.0, hi=1.0)
        k2 = self.number(table.get("k2", d.k2), "cost.k2", lo=0.0, hi=1.0)
        if k1 + k2 > 1.0 + 1e-12:
            raise self.fail("cost.k2", f"k1 + k2 must be <= 1 (the fuel weight is 1 - k1 - k2),"
                                       f" got {k1:g} + {k2:g} = {k1 + k2:g}")
        return CostSettings(
            k1=k1, k2=k2,
            fuel_per_length=self.number(table.get("fuel_per_length", d.fuel_per_length),
                                        "cost.fuel_per_length", lo=0.0, hi=MAX_WEIGHT),
            hover_energy=self.number(table.get("hover_energy", d.hover_energy),
                                     "cost.hover_energy", lo=0.0, hi=MAX_WEIGHT),
            samples=self.integer(table.get("samples", d.samples), "cost.samples", lo=1,
                                 hi=MAX_SAMPLES),
            penalty=self.number(table.get("penalty", d.penalty), "cost.penalty", lo=0.0,
                                hi=MAX_PENALTY, lo_open=True),
            altitude_term=self.choice(table.get("altitude_term", d.altitude_term),
                                      "cost.altitude_term", ALTITUDE_TERMS),
        )

    def constraints(self, table: Any, dim: int) -> Constraints:
        self.check_keys(table, CONSTRAINT_KEYS, "constraints.")
        if dim == 2:
            for key in CONSTRAINTS_3D:
                if key in table:
                    raise self.fail(f"constraints.{key}", "only for 3D scenarios (start and goal"
                                                          " have 2 coordinates)")
        ceiling = table.get("ceiling")
        if dim == 3 and ceiling is None:
            raise self.fail("constraints.ceiling", "missing (required in 3D: the flight ceiling H)")
        d = Constraints()
        return Constraints(
            ceiling=None if ceiling is None else self.coordinate(ceiling, "constraints.ceiling",
                                                                 lo=MIN_CEILING),
            min_clearance=self.coordinate(table.get("min_clearance", d.min_clearance),
                                          "constraints.min_clearance", lo=0.0),
            max_climb_deg=self.number(table.get("max_climb_deg", d.max_climb_deg),
                                      "constraints.max_climb_deg", lo=0.0, hi=90.0, lo_open=True),
            min_turn_radius=self.coordinate(table.get("min_turn_radius", d.min_turn_radius),
                                            "constraints.min_turn_radius", lo=0.0),
            zone_margin=self.number(table.get("zone_margin", DEFAULT_ZONE_MARGIN[
                "wgs84" if self.geographic else "local"]), "constraints.zone_margin", lo=0.0,
                hi=MAX_ZONE_MARGIN),
        )

    def area(self, value: Any, start: tuple[float, ...], goal: tuple[float, ...],
             threats: list[Threat], zones: list[Zone], circles: list[Threat],
             inclusion: Ring | None) -> tuple[Area, Ring | None]:
        """The flight area: its bounding box and, when it is a polygon (given as >= 3 vertices,
        a lat/lon box, or an imported inclusion area), the polygon; by default the padded box
        around what can matter (model.relevance)."""
        if value is not None and inclusion is not None:
            raise self.fail("area", "given twice: here and as the inclusion area of an airspace"
                                    " file in `zones`; keep one")
        polygon = inclusion
        if value is None and polygon is None:
            return default_area(start, goal, threats, zones, circles), None
        if value is not None:
            box = "[[lat_min, lat_max], [lon_min, lon_max]]" if self.geographic else \
                "[[xmin, xmax], [ymin, ymax]]"
            if not isinstance(value, list) or len(value) < 2:
                raise self.fail("area", f"must be a box {box} or a polygon of >= 3 vertices")
            if len(value) == 2:  # the box form
                lows = "lat" if self.geographic else "x", "lon" if self.geographic else "y"
                pairs = [self.vector(value[k], f"area[{k}]", (2,)) for k in (0, 1)]
                for k, (lo, hi) in enumerate(pairs):
                    if not lo < hi:
                        raise self.fail(f"area[{k}]", f"{lows[k]} minimum must be below the"
                                                      f" maximum, got [{lo:g}, {hi:g}]")
                if not self.geographic:
                    return ((pairs[0][0], pairs[0][1]), (pairs[1][0], pairs[1][1])), None
                (la, lb), (oa, ob) = pairs
                corners = [(la, oa), (la, ob), (lb, ob), (lb, oa)]
                for k, (lat, lon) in enumerate(corners):
                    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
                        raise self.fail("area", f"corner {k} ({lat:g}, {lon:g}) is no"
                                                f" [lat, lon] in degrees")
                polygon = oriented(self.to_local(corners))
            else:
                ring = self.ring(value, "area")
                problem = ring_problem(np.array(ring), self.tolerance(ring))
                if problem:
                    raise self.fail("area", f"polygon {problem}")
                polygon = oriented(ring)
        ring = np.array(polygon)
        lo, hi = ring.min(axis=0), ring.max(axis=0)
        return ((float(lo[0]), float(hi[0])), (float(lo[1]), float(hi[1]))), polygon

    def terrain(self, table: Any, dim: int, origin: tuple[float, float] | None,
                area: Area) -> Terrain | None:
        if table is None:
            return None
        if dim == 2:
            raise self.fail("terrain", "only for 3D scenarios (start and goal have 2 coordinates)")
        if not isinstance(table, dict):
            raise self.fail("terrain", "must be a table")
        kind = table.get("kind")
        if kind == "peaks":
            return self.peaks(table, area)
        if kind == "raster":
            return self.raster(table, origin, area)
        raise self.fail("terrain.kind", f"must be 'peaks' or 'raster', got {kind!r}"
                        + (_did_you_mean(kind, ("peaks", "raster")) if isinstance(kind, str)
                           else ""))

    def peaks(self, table: dict[str, Any], area: Area) -> PeaksTerrain:
        self.check_keys(table, ("kind", "base", "peak"), "terrain.")
        base = self.coordinate(table.get("base", 0.0), "terrain.base")
        # the clearance check samples at a fifth of the narrowest spread: not too fine
        narrowest = MIN_SPREAD_FRACTION * max(area[0][1] - area[0][0], area[1][1] - area[1][0])
        centers, heights, spreads = [], [], []
        for key, item in self.records(table.get("peak", []), "terrain.peak",
                                      ("center", "height", "spread"), MAX_PEAKS):
            centers.append(self.vector(item["center"], f"{key}.center", (2,)))
            heights.append(self.coordinate(item["height"], f"{key}.height"))
            spread = item["spread"]
            if isinstance(spread, list):
                sx, sy = self.vector(spread, f"{key}.spread", (2,))
            else:
                sx = sy = self.coordinate(spread, f"{key}.spread")
            for value in (sx, sy):
                if value < narrowest:
                    raise self.fail(f"{key}.spread", f"must be >= {narrowest:.6g}"
                                                     f" ({MIN_SPREAD_FRACTION:g} of the area's"
                                                     f" larger side), got {value:g}")
            spreads.append((sx, sy))
        return PeaksTerrain(base=base, centers=np.array(centers, dtype=float).reshape(-1, 2),
                            heights=np.array(heights, dtype=float),
                            spreads=np.array(spreads, dtype=float).reshape(-1, 2))

    def raster(self, table: dict[str, Any], origin: tuple[float, float] | None,
               area: Area) -> Terrain:
        self.check_keys(table, ("kind", "source"), "terrain.")
        if "source" not in table:
            raise self.fail("terrain.source", "missing (a GeoTIFF or .hgt file, or"
                                              " 'matplotlib:jacksboro')")
        source = self.text(table["source"], "terrain.source", SOURCE_LENGTH)
        try:
            from ..terrain import dem
        except ImportError as exc:  # rasterio/pyproj missing
            raise self.fail("terrain", f"raster terrain needs the 'terrain' extra"
                                       f" (pip install 'uavplan[terrain]'): {exc}") from None
        try:
            if source.startswith("matplotlib:"):
                terrain = dem.load_matplotlib_dem(source.split(":", 1)[1], origin)
            else:
                path = Path(source)
                if not path.is_absolute():
                    path = Path(self.file).parent / path
                terrain = dem.load_dem(path, origin)
            terrain.check_area(area[0][0], area[0][1], area[1][0], area[1][1])
        except UserError as exc:
            raise self.fail("terrain.source", str(exc)) from None
        return terrain

    def check_frame(self, data: dict[str, Any], scn: Scenario) -> None:
        """Start, goal and area within the local frame's radius about the origin (one line
        with the swap hint when a swapped [lon, lat] would bring them in)."""
        if self.origin is None:
            return
        (xmin, xmax), (ymin, ymax) = scn.area
        parts = (("start", [scn.start[0]], [scn.start[1]]), ("goal", [scn.goal[0]], [scn.goal[1]]),
                 ("area", [xmin, xmax, xmax, xmin], [ymin, ymin, ymax, ymax]))
        for key, xs, ys in parts:
            problem = frame_problem(np.array(xs), np.array(ys), self.origin)
            if problem:
                raise self.fail(key, problem + self.swap_hint(data))

    def swap_hint(self, data: dict[str, Any]) -> str:
        """The [lat, lon]-swapped hint for the scenario's origin, start and goal, or ""."""
        from ..limits import MAX_FRAME_RADIUS

        given = {}
        for key in ("start", "goal"):
            value = data.get(key)
            if not (self.geographic and isinstance(value, list) and len(value) >= 2):
                return ""
            given[key] = (float(value[0]), float(value[1]))
        origin = tuple(data["origin"]) if "origin" in data else None
        return swapped_position_hint(origin, given, MAX_FRAME_RADIUS)  # type: ignore[arg-type]

    def check_distant(self, airspace: Any, where: str) -> None:
        """A zone file whose zones all lie far from the flight, or one of whose features would
        lie near it with its coordinates swapped: UserError with the swap hint."""
        if self.allow_distant or self.route is None or self.origin is None:
            return
        ends = np.array([p[:2] for p in self.route], dtype=float)
        lat, lon, _ = local_to_geodetic(ends[:, 0], ends[:, 1], 0.0, self.origin)
        features = [(geo.name or f"zone {k + 1}", [geo.exterior], 0.0)
                    for k, geo in enumerate(airspace.zones)]
        features += [(c.name or f"circle {k + 1}", [(c.center,)], c.radius)
                     for k, c in enumerate(airspace.circles)]
        features += [(f"inclusion area {k}", [ring], 0.0)
                     for k, ring in enumerate(airspace.inclusions, start=1)]
        problem = distant_zones_problem(features, (float(lat[0]), float(lon[0])),
                                        (float(lat[1]), float(lon[1])))
        if problem:
            raise UserError(f"{where}: {problem}")

    def check_endpoints(self, scn: Scenario) -> None:
        """Start and goal inside the area, outside every zone and threat, within the altitude
        band."""
        (xmin, xmax), (ymin, ymax) = scn.area
        zones = PolygonZones.of(scn.zones) if scn.zones else None
        area = PolygonZones.of([Zone(scn.area_polygon)]) if scn.area_polygon else None
        for key, p in (("start", scn.start), ("goal", scn.goal)):
            if not (xmin <= p[0] <= xmax and ymin <= p[1] <= ymax):
                raise self.fail(key, f"{_fmt(p)} lies outside the area"
                                     f" [[{xmin:g}, {xmax:g}], [{ymin:g}, {ymax:g}]]")
            point = np.array([p[:2]], dtype=float)
            if area is not None and area.points_depth(point)[0] <= 0.0 and area.pair_distance(
                    point, np.zeros((1, 2)), np.zeros(1, dtype=int))[0] > 1e-9:
                raise self.fail(key, f"{_fmt(p)} lies outside the area polygon")
            if zones is not None:
                depth = zones.pair_depth(np.tile(np.asarray(p, dtype=float), (len(zones), 1)),
                                         np.zeros((len(zones), len(p))),
                                         np.arange(len(zones)))[0]
                if np.any(depth > 0.0):
                    k = int(np.flatnonzero(depth > 0.0)[0])
                    raise self.fail(key, f"{_fmt(p)} lies inside zone {scn.zones[k].name!r}")
            for i, t in enumerate(scn.threats):
                d = math.dist(p, t.center) if t.is_sphere else math.dist(p[:2], t.center[:2])
                if d < t.radius:
                    raise self.fail(key, f"{_fmt(p)} lies inside threat[{i}] (center"
                                         f" {_fmt(t.center)}, radius {t.radius:g})")
            if scn.dim == 3:
                ceiling = scn.constraints.ceiling
                assert ceiling is not None
                if p[2] > ceiling:
                    raise self.fail(key, f"altitude {p[2]:g} is above the ceiling {ceiling:g}")
                ground = float(scn.ground.height(np.array(p[0]), np.array(p[1])))
                floor = ground + scn.constraints.min_clearance
                if p[2] < floor - 1e-9:
                    raise self.fail(key, f"altitude {p[2]:g} is below ground + clearance"
                                         f" ({ground:.2f} + {scn.constraints.min_clearance:g})")


def with_zone_margin(scn: Scenario, margin: float, key: str = "--zone-margin") -> Scenario:
    """The scenario with its zones and no-fly circles grown, and its flight-area polygon shrunk,
    by ``margin`` metres from their drawn shapes (airspace.buffer; the drawn ones kept in
    ``drawn``); start and goal checked against both. Margin 0 gives the scenario as drawn.
    ScenarioError naming ``key`` when the margin leaves no room for them."""
    base = scn.as_drawn()
    base = replace(base, constraints=replace(base.constraints, zone_margin=0.0))
    parser = _Parser(scn.source)
    parser.check_endpoints(base)
    if margin == 0.0:
        return base
    area, polygon = base.area, base.area_polygon
    if polygon is not None:
        polygon = shrink_area(polygon, margin)
        if polygon is None:
            raise ScenarioError(scn.source, key, f"{margin:g} m leaves no single flight area"
                                                 f" (the area polygon is narrower than twice"
                                                 f" that somewhere); lower it")
        ring = np.array(polygon)
        lo, hi = ring.min(axis=0), ring.max(axis=0)
        area = ((float(lo[0]), float(hi[0])), (float(lo[1]), float(hi[1])))
    zones = buffer_zones(base.zones, margin)
    if len(zones) > MAX_THREATS:
        raise ScenarioError(scn.source, key, f"{margin:g} m makes {len(zones)} zone pieces,"
                                             f" over the limit of {MAX_THREATS}")
    threats = tuple(Threat(t.center, t.radius + margin, t.factor) for t in base.threats)
    drawn = DrawnAirspace(base.zones, base.threats, base.area, base.area_polygon)
    out = replace(base, zones=zones, threats=threats, area=area, area_polygon=polygon,
                  constraints=replace(base.constraints, zone_margin=margin), drawn=drawn)
    try:
        parser.check_endpoints(out)
    except ScenarioError as exc:
        raise ScenarioError(exc.file, exc.key, f"{exc.reason}, as grown (the area shrunk) by"
                                               f" the zone margin of {margin:g} m; lower it"
                                               f" with {key}") from None
    return out


def _ground_bounds(ground: Terrain, box: Area) -> tuple[float, float]:
    """Lowest and highest ground over a box: over a DEM (bilinear between cell centres) the
    extremes of the cells around the box's pixel footprint (its outline mapped to pixels, one
    cell of margin), which bound the surface exactly; other terrains sampled (ground_range)."""
    from ..terrain.ground import ground_range

    raster = getattr(ground, "raster", None)
    if raster is None or not hasattr(ground, "pixel"):
        return ground_range(ground, box, samples=101)
    t = np.linspace(0.0, 1.0, 101)
    (x0, x1), (y0, y1) = box
    xs = np.concatenate([x0 + (x1 - x0) * t, np.full_like(t, x1), x1 - (x1 - x0) * t,
                         np.full_like(t, x0)])
    ys = np.concatenate([np.full_like(t, y0), y0 + (y1 - y0) * t, np.full_like(t, y1),
                         y1 - (y1 - y0) * t])
    col, row = ground.pixel(xs, ys)
    z = np.asarray(raster.elevation, dtype=float)
    c0, c1 = (int(np.clip(v, 0, z.shape[1] - 1)) for v in (np.floor(col.min()) - 1,
                                                            np.ceil(col.max()) + 1))
    r0, r1 = (int(np.clip(v, 0, z.shape[0] - 1)) for v in (np.floor(row.min()) - 1,
                                                           np.ceil(row.max()) + 1))
    window = z[r0:r1 + 1, c0:c1 + 1]
    return float(np.nanmin(window)), float(np.nanmax(window))


def _box_cluster(rings: list[Ring], first: int, tol: float) -> list[int]:
    """The rings linked to ring ``first`` by overlapping bounding boxes (a chain of them): the
    only ones its union piece can hold."""
    lo = np.array([np.min(r, axis=0) for r in rings]) - tol
    hi = np.array([np.max(r, axis=0) for r in rings]) + tol
    linked, frontier = {first}, [first]
    while frontier:
        k = frontier.pop()
        meets = np.all((lo <= hi[k]) & (lo[k] <= hi), axis=1)
        for m in np.flatnonzero(meets):
            if int(m) not in linked:
                linked.add(int(m))
                frontier.append(int(m))
    return sorted(linked)


def _in_face(face: Face, point: tuple[float, ...]) -> bool:
    """True when a point lies in a union piece: in its exterior (or on it), in none of its
    holes."""
    return _inside(face.exterior, point) and not any(
        _inside(hole, point) for hole in face.holes)


def _inside(ring: Ring, point: tuple[float, ...]) -> bool:
    """True when a point lies inside a ring or on its boundary."""
    area = PolygonZones.of([Zone(ring)])
    xy = np.array([point[:2]], dtype=float)
    return bool(area.points_depth(xy)[0] > 0.0 or area.pair_distance(
        xy, np.zeros((1, 2)), np.zeros(1, dtype=int))[0] <= 1e-9)
def mitre_offset(ring: Ring, distance: float) -> Ring:
    """A counter-clockwise ring with every edge moved ``distance`` outward, corners mitred:
    it contains every point within ``distance`` of the ring's inside (while it stays simple)."""
    v = np.asarray(ring, dtype=float)
    d_next = np.roll(v, -1, axis=0) - v
    d_next /= np.linalg.norm(d_next, axis=1, keepdims=True)
    n_next = np.column_stack([d_next[:, 1], -d_next[:, 0]])  # outward of a ccw ring
    n_prev = np.roll(n_next, 1, axis=0)
    cos = np.einsum("ij,ij->i", n_prev, n_next)
    shift = (n_prev + n_next) / np.maximum(1.0 + cos, 1e-6)[:, None]
    return tuple(map(tuple, v + distance * shift))


def _fmt(p: tuple[float, ...]) -> str:
    return "(" + ", ".join(f"{v:g}" for v in p) + ")"


#: The horizon over which an imported zone's applicability becomes windows: from a day before
#: the departure to two days after it (a flight of more than two days is not planned here).
SCHEDULE_HORIZON = (-86_400.0, 172_800.0)


def schedule_windows(applicability: Any, departure: float, where: str
                     ) -> tuple[tuple[float, float], ...]:
    """The windows (clock seconds) of an imported zone's applicability (airspace.types
    Applicability items, as the ED-269 reader keeps them) within SCHEDULE_HORIZON of the
    departure; UserError naming the zone when a time does not read."""
    def day_time(text: str | None, default: str) -> str:
        text = (text or default).rstrip("Zz")
        return text if text.count(":") == 2 else text + ":00"

    items = [{"permanent": "YES" if a.permanent else "NO",
              **({"startDateTime": a.start} if a.start else {}),
              **({"endDateTime": a.end} if a.end else {}),
              "schedule": [{"day": list(p.days), "startTime": day_time(p.start, "00:00:00"),
                            "endTime": day_time(p.end, "23:59:59")} for p in a.periods]}
             for a in applicability]
    try:
        return applicability_windows(items, departure + SCHEDULE_HORIZON[0],
                                     departure + SCHEDULE_HORIZON[1])
    except ValueError as exc:
        raise UserError(f"{where}: applicability: {exc}") from None
