"""Scenario files: :func:`load_scenario` reads a built-in name or a TOML path (see
docs/scenarios.md), validates every key before any work starts, and raises
:class:`~uavplan.errors.ScenarioError` naming the file, the key and what is wrong."""

from __future__ import annotations

import difflib
import math
import os
import tomllib
from dataclasses import replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..airspace.buffer import MAX_ZONE_MARGIN, buffer_zone, shrink_area
from ..airspace.zones import PolygonZones, oriented, ring_problem, rings_cross
from ..errors import ScenarioError, UserError, shorten
from ..limits import (
    MAX_COORDINATE,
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
from ..terrain.ground import PeaksTerrain, Terrain
from ..terrain.wgs84 import NEEDS_ORIGIN, check_origin, geodetic_to_local
from .scenario import (
    Area,
    Constraints,
    CostSettings,
    DrawnAirspace,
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


def load_scenario(spec: str | Path) -> Scenario:
    """Load a built-in scenario by name or a TOML file by path, fully validated."""
    return parse_scenario_text(*scenario_text(spec))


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


def parse_scenario_text(text: str, source: str | Path) -> Scenario:
    """A scenario from the TOML text of the file ``source``, fully validated."""
    try:
        data = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, ValueError, RecursionError) as exc:
        raise ScenarioError(str(source), "", f"malformed TOML: {exc}") from None
    return parse_scenario(data, source=source)



def parse_scenario(data: dict[str, Any], source: str | Path = "<scenario>") -> Scenario:
    """Validate a scenario mapping (as read from TOML) and build the Scenario."""
    return _Parser(str(source)).scenario(data)


def _did_you_mean(word: str, options: list[str] | tuple[str, ...]) -> str:
    close = difflib.get_close_matches(word, list(options), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


TOP_KEYS = ("name", "description", "coordinates", "start", "goal", "area", "waypoints",
            "reference_cost", "threat", "zone", "zones", "vehicle", "cost", "constraints",
            "terrain", "origin")
#: How horizontal positions are given: metres east/north of `origin`, or [lat, lon] degrees.
COORDINATES = ("local", "wgs84")
ZONE_KEYS = ("polygon", "name", "floor", "top")
VEHICLE_KEYS = ("speed",)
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
#: Longest name, description and terrain source (characters).
NAME_LENGTH, DESCRIPTION_LENGTH, SOURCE_LENGTH = 200, 10_000, 4_096


class _Parser:
    """Reads one scenario mapping, raising ScenarioError(file, key, reason) on the first problem."""

    def __init__(self, file: str) -> None:
        self.file = file
        self.geographic = False  # positions given as [lat, lon] (coordinates = "wgs84")
        self.origin: tuple[float, float] | None = None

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
        try:
            return self.build(data, coordinates)
        except ScenarioError as exc:
            hint = "" if self.geographic else self.degrees_hint(data)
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
        threats = list(self.threats(data.get("threat", []), dim))
        zones = list(self.zone_tables(data.get("zone", []), dim))
        inclusion = self.import_zones(data.get("zones", []), dim, zones, threats)
        cost = self.cost(data.get("cost", {}))
        constraints = self.constraints(data.get("constraints", {}), dim)
        area, area_polygon = self.area(data.get("area"), start, goal, threats, zones, inclusion)
        terrain = self.terrain(data.get("terrain"), dim, self.origin, area)
        scn = Scenario(name=name, description=description, start=start, goal=goal, area=area,
                       waypoints=waypoints, threats=tuple(threats), cost=cost,
                       constraints=constraints, terrain=terrain, reference_cost=reference,
                       origin=self.origin, source=self.file, zones=tuple(zones),
                       area_polygon=area_polygon, coordinates=coordinates,
                       speed=self.vehicle(data.get("vehicle", {})))
        return with_zone_margin(scn, constraints.zone_margin, "constraints.zone_margin")

    def vehicle(self, table: Any) -> float:
        """[vehicle]: the cruise speed (m/s)."""
        self.check_keys(table, VEHICLE_KEYS, "vehicle.")
        return self.number(table.get("speed", 15.0), "vehicle.speed", lo=0.0, hi=MAX_SPEED,
                           lo_open=True)

    def zone_tables(self, items: Any, dim: int) -> list[Zone]:
        """[[zone]] tables: a simple polygon, a name, and in 3D a floor and a top."""
        if not isinstance(items, list):
            raise self.fail("zone", "must be an array of tables ([[zone]])")
        out = []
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
            out.append(Zone(oriented(ring), (), name or key, floor, top))
        if len(out) > MAX_THREATS:
            raise self.fail("zone", f"{len(out)} zones is over the limit of {MAX_THREATS}")
        return out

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

    def import_zones(self, files: Any, dim: int, zones: list[Zone], threats: list[Threat]
                     ) -> Ring | None:
        """zones = ["file", …]: GeoJSON / KML / QGroundControl airspace, appended to the zones
        (polygons) and threats (no-fly cylinders); returns the inclusion area, if one."""
        from ..airspace.readers import read_airspace

        if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
            raise self.fail("zones", "must be an array of file names (GeoJSON, KML or"
                                     " QGroundControl .plan)")
        if files and self.origin is None:
            raise self.fail("zones", f"the airspace files are in WGS84 and {NEEDS_ORIGIN}")
        inclusion: Ring | None = None
        first_inclusion = ""
        for i, name in enumerate(files):
            path = Path(self.text(name, f"zones[{i}]", SOURCE_LENGTH))
            if not path.is_absolute():
                path = Path(self.file).parent / path
            airspace = read_airspace(path)
            where = shorten(str(path))
            for k, geo in enumerate(airspace.zones):
                label = geo.name or f"zone {k + 1}"
                rings = [self.to_local(list(r)) for r in (geo.exterior, *geo.holes)]
                self.check_imported(rings, f"{where}: {label}")
                if dim == 2:  # a 2D path has no altitude: the zone applies in full
                    floor = top = None
                else:
                    floor, top = geo.floor, geo.top
                zones.append(Zone(oriented(rings[0]), tuple(oriented(h, ccw=False)
                                                            for h in rings[1:]),
                                  label, floor, top))
            for circle in airspace.circles:
                center = self.to_local([circle.center])[0]
                threats.append(Threat(center, circle.radius, circle.factor))
            if airspace.inclusion is not None:
                if inclusion is not None:
                    raise UserError(f"{where}: a second inclusion area (the first is in"
                                    f" {first_inclusion}); a scenario has one flight area")
                ring = self.to_local(list(airspace.inclusion))
                problem = ring_problem(np.array(ring), self.tolerance(ring))
                if problem:
                    raise UserError(f"{where}: inclusion area {problem}")
                inclusion, first_inclusion = oriented(ring), where
        if len(zones) > MAX_THREATS or len(threats) > MAX_THREATS:
            raise self.fail("zones", f"more than {MAX_THREATS} zones or circles in all")
        return inclusion

    def check_imported(self, rings: list[list[tuple[float, float]]], where: str) -> None:
        """An imported zone's rings: simple, holes inside the exterior and apart (UserError
        naming the file and the feature)."""
        tol = self.tolerance(rings[0])
        arrays = [np.array(r) for r in rings]
        for j, ring in enumerate(arrays):
            problem = ring_problem(ring, tol)
            if problem:
                part = "polygon" if j == 0 else f"hole {j}"
                raise UserError(f"{where}: {part} {problem}")
        outer = PolygonZones.of([Zone(oriented(rings[0]))])
        for j, hole in enumerate(arrays[1:], 1):
            if rings_cross(arrays[0], hole, tol) or outer.points_depth(hole[:1])[0] <= 0.0:
                raise UserError(f"{where}: hole {j} must lie inside the polygon")
            for m, other in enumerate(arrays[j + 1:], j + 1):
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

    def threats(self, items: Any, dim: int) -> tuple[Threat, ...]:
        out = []
        for key, item in self.records(items, "threat", ("center", "radius", "factor"),
                                      MAX_THREATS):
            center = self.position(item["center"], f"{key}.center", (2, 3) if dim == 3 else (2,))
            radius = self.coordinate(item["radius"], f"{key}.radius", lo=0.0, lo_open=True)
            factor = self.number(item["factor"], f"{key}.factor", lo=0.0, hi=MAX_WEIGHT)
            out.append(Threat(center, radius, factor))
        return tuple(out)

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
             threats: list[Threat], zones: list[Zone], inclusion: Ring | None
             ) -> tuple[Area, Ring | None]:
        """The flight area: its bounding box and, when it is a polygon (given as >= 3 vertices,
        a lat/lon box, or an imported inclusion area), the polygon."""
        if value is not None and inclusion is not None:
            raise self.fail("area", "given twice: here and as the inclusion area of an airspace"
                                    " file in `zones`; keep one")
        polygon = inclusion
        if value is None and polygon is None:
            xs = [start[0], goal[0]] + [t.center[0] + s * t.radius for t in threats for s in (-1, 1)]
            ys = [start[1], goal[1]] + [t.center[1] + s * t.radius for t in threats for s in (-1, 1)]
            for z in zones:
                xs += [p[0] for p in z.polygon]
                ys += [p[1] for p in z.polygon]
            pad = 0.1 * math.dist(start[:2], goal[:2])
            return ((min(xs) - pad, max(xs) + pad), (min(ys) - pad, max(ys) + pad)), None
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
    zones = tuple(piece for zone in base.zones for piece in buffer_zone(zone, margin))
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


def _fmt(p: tuple[float, ...]) -> str:
    return "(" + ", ".join(f"{v:g}" for v in p) + ")"
