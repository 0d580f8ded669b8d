"""Scenario files: :func:`load_scenario` reads a built-in name or a TOML path (see
docs/scenarios.md), validates every key before any work starts, and raises
:class:`~uavplan.errors.ScenarioError` naming the file, the key and what is wrong."""

from __future__ import annotations

import difflib
import math
import os
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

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
    MIN_CEILING,
    MIN_SPREAD_FRACTION,
)
from .scenario import Area, Constraints, CostSettings, Scenario, Threat
from .terrain import PeaksTerrain, Terrain
from .wgs84 import check_origin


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


TOP_KEYS = ("name", "description", "start", "goal", "area", "waypoints", "reference_cost",
            "threat", "cost", "constraints", "terrain", "origin")
COST_KEYS = ("k1", "k2", "fuel_per_length", "hover_energy", "samples", "penalty",
             "altitude_term")
ALTITUDE_TERMS = ("waypoints", "integral")
CONSTRAINT_KEYS = ("ceiling", "min_clearance", "max_climb_deg", "min_turn_radius")
CONSTRAINTS_3D = ("ceiling", "min_clearance", "max_climb_deg")
#: Longest name, description and terrain source (characters).
NAME_LENGTH, DESCRIPTION_LENGTH, SOURCE_LENGTH = 200, 10_000, 4_096


class _Parser:
    """Reads one scenario mapping, raising ScenarioError(file, key, reason) on the first problem."""

    def __init__(self, file: str) -> None:
        self.file = file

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
        self.check_keys(data, TOP_KEYS, "")
        for required in ("start", "goal"):
            if required not in data:
                raise self.fail(required, "missing (required)")
        start = self.vector(data["start"], "start", (2, 3))
        goal = self.vector(data["goal"], "goal", (len(start),))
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
        origin = None
        if "origin" in data:
            if not isinstance(data["origin"], list):
                raise self.fail("origin", "must be an array of 2 numbers [lat, lon] (degrees)")
            if len(data["origin"]) != 2:
                raise self.fail("origin", f"must have 2 numbers, got {len(data['origin'])}")
            lat, lon = (self.number(v, f"origin[{i}]") for i, v in enumerate(data["origin"]))
            try:
                origin = check_origin(lat, lon)
            except UserError as exc:
                raise self.fail("", str(exc)) from None
        threats = self.threats(data.get("threat", []), dim)
        cost = self.cost(data.get("cost", {}))
        constraints = self.constraints(data.get("constraints", {}), dim)
        area = self.area(data.get("area"), start, goal, threats)
        terrain = self.terrain(data.get("terrain"), dim, origin, area)
        scn = Scenario(name=name, description=description, start=start, goal=goal, area=area,
                       waypoints=waypoints, threats=threats, cost=cost, constraints=constraints,
                       terrain=terrain, reference_cost=reference, origin=origin, source=self.file)
        self.check_endpoints(scn)
        return scn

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
            center = self.vector(item["center"], f"{key}.center", (2, 3) if dim == 3 else (2,))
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
        )

    def area(self, value: Any, start: tuple[float, ...], goal: tuple[float, ...],
             threats: tuple[Threat, ...]) -> Area:
        if value is None:
            xs = [start[0], goal[0]] + [t.center[0] + s * t.radius for t in threats for s in (-1, 1)]
            ys = [start[1], goal[1]] + [t.center[1] + s * t.radius for t in threats for s in (-1, 1)]
            pad = 0.1 * math.dist(start[:2], goal[:2])
            return (min(xs) - pad, max(xs) + pad), (min(ys) - pad, max(ys) + pad)
        if not isinstance(value, list) or len(value) != 2:
            raise self.fail("area", "must be [[xmin, xmax], [ymin, ymax]]")
        x = self.vector(value[0], "area[0]", (2,))
        y = self.vector(value[1], "area[1]", (2,))
        for k, (lo, hi) in (("area[0]", x), ("area[1]", y)):
            if not lo < hi:
                raise self.fail(k, f"minimum must be below maximum, got [{lo:g}, {hi:g}]")
        return (x[0], x[1]), (y[0], y[1])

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
            from . import dem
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
        (xmin, xmax), (ymin, ymax) = scn.area
        for key, p in (("start", scn.start), ("goal", scn.goal)):
            if not (xmin <= p[0] <= xmax and ymin <= p[1] <= ymax):
                raise self.fail(key, f"{_fmt(p)} lies outside the area"
                                     f" [[{xmin:g}, {xmax:g}], [{ymin:g}, {ymax:g}]]")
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


def _fmt(p: tuple[float, ...]) -> str:
    return "(" + ", ".join(f"{v:g}" for v in p) + ")"
