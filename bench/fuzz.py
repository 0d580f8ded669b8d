"""Mutation fuzzer of the command line: scenario files, path CSVs, plan.json files and flags.

    python -m bench.fuzz [--minutes 10] [--seed 0] [--timeout 60] [--memory-mb 2048]

Each input starts from a built-in scenario (its TOML parsed, mutated as data — numbers, types,
deletions, huge and tiny values, strings, many threats — and written back, or mutated as raw
text), with a path CSV from start to goal (values, rows, header, BOM, long fields), and runs one
command (info, evaluate, plan with or without --out/--export, export, compare) in a subprocess
with a CPU-time limit (RLIMIT_CPU; five times as long in wall time) and a memory cap
(RLIMIT_AS). Expected of every input: exit 0, 2 or 3 (2: exactly one line on stderr), no
traceback, no RuntimeWarning, JSON without NaN, within the time and memory, and a 2D static
plan called feasible (out/plan.json) that enters no zone or circle and stays in the area
(checked with shapely). Inputs on the real files of the newer formats (OpenAir, ED-269, KML 3D,
QGC fences v1 and empty) mutate them, swap lat/lon, and add zone_margin, departure and class /
authorisation keys. Writes bench/results/fuzz.md: inputs tried, outcomes, and every input that
broke a rule (with its files, so it can be replayed).

The mutation operators take a Chooser, so the suite's hypothesis test (tests/test_fuzz_cli.py)
drives the same operators from hypothesis' data.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import signal
import subprocess
import sys
import tempfile
import time
import tomllib
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from .harness import REPO, write_result

#: The built-in scenarios every input starts from (jacksboro-airspace with its airspace files,
#: which are mutated too).
SCENARIOS = ("paper-2d", "paper-3d", "jacksboro", "jacksboro-airspace")
#: Exit codes the command line may give: success, bad input, no feasible path.
EXIT_CODES = (0, 2, 3)
#: The line the first run after install prints while numba compiles the kernels (issue 13),
#: before any error can be known: not counted in an exit 2's one line.
COMPILING = "uavplan: compiling the zone kernels"
#: A command's wall-clock limit, in multiples of its CPU-time limit (--timeout): on a loaded
#: machine a command waits for the processor; only one that spins or blocks is a hang.
WALL_FACTOR = 5
#: A tiny planning budget, so that an input runs in well under a second.
BUDGET = ["--population", "6", "--iterations", "2"]


class Chooser(Protocol):
    """Where the random decisions come from (NumPy here, hypothesis in the suite)."""

    def choice(self, options: Sequence[Any]) -> Any:
        """One of the options."""
        ...

    def integer(self, lo: int, hi: int) -> int:
        """An integer in [lo, hi]."""
        ...

    def unit(self) -> float:
        """A float in [0, 1)."""
        ...


@dataclass
class RngChooser:
    """A Chooser over a NumPy generator."""

    rng: np.random.Generator

    def choice(self, options: Sequence[Any]) -> Any:
        """One of the options, uniformly."""
        return options[int(self.rng.integers(len(options)))]

    def integer(self, lo: int, hi: int) -> int:
        """An integer in [lo, hi], uniformly."""
        return int(self.rng.integers(lo, hi + 1))

    def unit(self) -> float:
        """A float in [0, 1)."""
        return float(self.rng.random())


#: Values that have broken programs before: zero, signs, the float range's edges, huge
#: integers, non-finite numbers, wrong types, long and odd strings.
NASTY: tuple[Any, ...] = (
    0, -1, 1, 0.0, -0.0, 1e-300, 5e-324, 1e-9, 1e300, -1e300, 1.7976931348623157e308,
    10 ** 400, -(10 ** 400), 2 ** 63, 2 ** 64, -(2 ** 63), 10 ** 20, 10 ** 6, math.nan,
    math.inf, -math.inf, True, False, "", "x", "1e400", "a" * 5000, "/dev/zero", "\n", "ü∞",
    [], [1], [1, 2, 3], [[0, 0]], {}, {"x": 1},
)


def nasty_value(ch: Chooser, old: Any) -> Any:
    """A replacement for a value: one of NASTY, or the old number scaled or perturbed."""
    if isinstance(old, int | float) and not isinstance(old, bool) and ch.unit() < 0.7:
        how = ch.choice(("scale", "perturb", "negate", "integer"))
        if how == "scale":
            return old * 10.0 ** ch.integer(-12, 12)
        if how == "perturb":
            return old * (1 + (ch.unit() - 0.5) * 0.2) + (ch.unit() - 0.5)
        if how == "negate":
            return -old
        return ch.integer(-10 ** 6, 10 ** 6)
    return ch.choice(NASTY)


#: Valid values at the edges of what the scenario keys allow (paths into the TOML mapping).
EDGES: tuple[tuple[tuple, Any], ...] = (
    (("cost", "k1"), 0.0), (("cost", "k2"), 0.0), (("cost", "k1"), 1.0),
    (("cost", "fuel_per_length"), 0.0), (("cost", "hover_energy"), 1e6),
    (("cost", "samples"), 1), (("cost", "samples"), 1000), (("cost", "penalty"), 1e-300),
    (("cost", "penalty"), 1e9), (("cost", "altitude_term"), "integral"),
    (("constraints", "max_climb_deg"), 1e-9), (("constraints", "max_climb_deg"), 90),
    (("constraints", "min_turn_radius"), 1e9), (("constraints", "min_turn_radius"), 1e-9),
    (("constraints", "min_clearance"), 0), (("waypoints",), 1), (("waypoints",), 300),
    (("origin",), [89.999, 179.999]), (("origin",), [-89.9, -180]),
    (("threat", 0, "radius"), 1e-9), (("threat", 0, "factor"), 1e6),
    (("threat", 0, "factor"), 0), (("reference_cost",), 1e-300),
    (("terrain", "peak", 0, "height"), -1e4), (("terrain", "peak", 0, "height"), 1e6),
    (("terrain", "peak", 0, "spread"), 1e9), (("terrain", "base"), -1e6),
    (("constraints", "zone_margin"), 0), (("constraints", "zone_margin"), 1e5),
    (("constraints", "zone_margin"), 3.0), (("departure",), 0), (("departure",), 1e9),
    (("departure",), "2026-12-24T09:00:00Z"), (("vehicle", "min_speed"), 1e-9),
    (("vehicle", "max_speed"), 1000), (("vehicle", "allow_wait"), True),
    (("threat", 0, "velocity"), [1.0, -2.0]), (("threat", 0, "active"), [[0, 30]]),
    (("zone", 0, "active"), [[10, 1e9]]),
)


def edge(ch: Chooser, data: dict[str, Any]) -> None:
    """Set one key to a valid edge value (where the scenario has the table it belongs to), or
    put the start on a threat's rim."""
    if ch.unit() < 0.2 and isinstance(data.get("threat"), list) and data["threat"]:
        t = data["threat"][0]
        start = data.get("start")
        try:
            angle = ch.unit() * 2 * math.pi
            x = float(t["center"][0]) + float(t["radius"]) * math.cos(angle)
            y = float(t["center"][1]) + float(t["radius"]) * math.sin(angle)
            data["start"] = [x, y] + (list(start[2:]) if isinstance(start, list) else [])
        except (KeyError, TypeError, ValueError, IndexError, OverflowError):
            pass
        return
    path, value = ch.choice(EDGES)
    try:
        parent = _parent(data, path)
        if isinstance(parent, dict | list):
            parent[path[-1]] = value
    except (KeyError, IndexError, TypeError):
        if len(path) == 2 and isinstance(data.get(path[0], {}), dict):
            data.setdefault(path[0], {})[path[1]] = value
        elif len(path) == 1:
            data[path[0]] = value


def leaves(data: Any, prefix: tuple = ()) -> list[tuple]:
    """Paths (key / index tuples) to every value of a nested mapping, containers included."""
    out = []
    if isinstance(data, dict):
        for k, v in data.items():
            out.append(prefix + (k,))
            out += leaves(v, prefix + (k,))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            out.append(prefix + (i,))
            out += leaves(v, prefix + (i,))
    return out


def _parent(data: Any, path: tuple) -> Any:
    for key in path[:-1]:
        data = data[key]
    return data


def _area_box(data: dict[str, Any]) -> tuple[tuple[float, float], tuple[float, float]]:
    """The scenario's area box as ((xmin, xmax), (ymin, ymax)), or the unit field's."""
    try:
        (xmin, xmax), (ymin, ymax) = (tuple(map(float, a)) for a in data["area"])
    except (KeyError, TypeError, ValueError, OverflowError):
        (xmin, xmax), (ymin, ymax) = (0.0, 100.0), (0.0, 100.0)
    return (xmin, xmax), (ymin, ymax)


def add_zones(ch: Chooser, data: dict[str, Any]) -> None:
    """Add [[zone]] polygons inside the area box: 1–100 small triangles and, half the time,
    one large regular ring of 1 000–20 000 vertices, a third of those self-intersecting (two
    neighbouring vertices swapped) — sizes where a V² validation or padding blows up."""
    zones = data.setdefault("zone", [])
    if not isinstance(zones, list):
        return
    (xmin, xmax), (ymin, ymax) = _area_box(data)
    w, h = xmax - xmin, ymax - ymin
    for _ in range(ch.choice((1, 10, 100))):
        x, y = xmin + ch.unit() * w, ymin + ch.unit() * h
        d = 0.01 * min(w, h)
        zones.append({"polygon": [[x, y], [x + d, y], [x, y + d]]})
    if ch.unit() < 0.5:
        n = ch.choice((1000, 5000, 20000))
        cx, cy, r = xmin + ch.unit() * w, ymin + ch.unit() * h, ch.unit() * 0.3 * min(w, h)
        ring = [[cx + r * math.cos(2 * math.pi * k / n), cy + r * math.sin(2 * math.pi * k / n)]
                for k in range(n)]
        if ch.unit() < 0.3:
            k = ch.integer(0, n - 2)
            ring[k], ring[k + 1] = ring[k + 1], ring[k]
        zones.append({"polygon": ring, "name": f"large-{n}"})


def mutate_data(ch: Chooser, data: dict[str, Any]) -> str:
    """Mutate a parsed scenario in place by one operator; returns the operator's name."""
    paths = leaves(data)
    op = ch.choice(("replace", "replace", "replace", "delete", "unknown", "threats", "peaks",
                    "zones", "retype", "edge", "edge", "edge"))
    if op == "edge":
        edge(ch, data)
        return op
    if op == "zones":
        add_zones(ch, data)
        return op
    if op == "threats":
        count = ch.choice((1, 5, 50, 300))
        (xmin, xmax), (ymin, ymax) = _area_box(data)
        threats = data.setdefault("threat", [])
        if not isinstance(threats, list):
            return op
        for _ in range(count):
            threats.append({"center": [xmin + ch.unit() * (xmax - xmin),
                                       ymin + ch.unit() * (ymax - ymin)],
                            "radius": (xmax - xmin) * ch.choice((1e-9, 0.002, 0.02, 0.1, 0.3)),
                            "factor": ch.choice((0, 1, 5, 1e6))})
        return op
    if op == "peaks":
        terrain = data.get("terrain")
        if isinstance(terrain, dict) and isinstance(terrain.get("peak"), list):
            peaks = terrain["peak"]
            for _ in range(ch.choice((1, 10, 100))):
                model = peaks[ch.integer(0, len(peaks) - 1)] if peaks else None
                peaks.append(dict(model) if isinstance(model, dict) else
                             {"center": [50, 50], "height": 10, "spread": 5})
        return op
    if op == "unknown" or not paths:
        data[ch.choice(("colour", "threats", "Start", "cost"))] = ch.choice(NASTY)
        return op
    path = ch.choice(paths)
    parent = _parent(data, path)
    if op == "delete":
        del parent[path[-1]]
    elif op == "retype":
        parent[path[-1]] = ch.choice(("text", [parent[path[-1]]], {"v": 1}, None))
        if parent[path[-1]] is None:
            del parent[path[-1]]
    else:
        parent[path[-1]] = nasty_value(ch, parent[path[-1]])
    return op


def toml_value(value: Any) -> str:
    """A value as TOML text (inline tables and arrays; nan and inf as TOML spells them)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {toml_value(v)}"
                                for k, v in value.items()) + "}"
    raise TypeError(f"no TOML for {value!r}")


def toml_text(data: dict[str, Any], prefix: str = "") -> str:
    """A mapping as TOML: plain keys, then tables, then arrays of tables."""
    plain, tables, arrays = [], [], []
    for k, v in data.items():
        key = json.dumps(str(k))
        if isinstance(v, dict) and v:
            tables.append((key, v))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            arrays.append((key, v))
        else:
            plain.append(f"{key} = {toml_value(v)}")
    out = "\n".join(plain) + ("\n" if plain else "")
    for key, table in tables:
        name = f"{prefix}{key}"
        out += f"\n[{name}]\n" + toml_text(table, name + ".")
    for key, items in arrays:
        name = f"{prefix}{key}"
        for item in items:
            out += f"\n[[{name}]]\n" + toml_text(item, name + ".")
    return out


def mutate_text(ch: Chooser, text: str) -> str:
    """A raw-text mutation: truncate, drop or repeat a line, or change a character."""
    lines = text.splitlines(keepends=True)
    op = ch.choice(("truncate", "drop", "repeat", "char"))
    if op == "truncate":
        return text[:ch.integer(0, len(text))]
    if op in ("drop", "repeat") and lines:
        i = ch.integer(0, len(lines) - 1)
        return "".join(lines[:i] + ([lines[i]] * 2 if op == "repeat" else []) + lines[i + 1:])
    if not text:
        return text
    i = ch.integer(0, len(text) - 1)
    return text[:i] + ch.choice(("", "=", "[", "\"", "0", "\x00", "\u00e9")) + text[i + 1:]


def scenario_text(ch: Chooser, name: str) -> tuple[str, str]:
    """A mutated built-in scenario's TOML text and the operators applied."""
    from uavplan.model.scenario_file import builtin_path

    text = builtin_path(name).read_text(encoding="utf-8")
    ops = []
    if ch.unit() < 0.85:
        data = tomllib.loads(text)
        for _ in range(ch.integer(1, 3)):
            ops.append(mutate_data(ch, data))
        text = toml_text(data)
    if ch.unit() < 0.15:
        text = mutate_text(ch, text)
        ops.append("text")
    return text, "+".join(ops) or "none"


def mutate_json(ch: Chooser, data: Any) -> Any:
    """A parsed airspace file (GeoJSON or .plan) with one value replaced, retyped or deleted."""
    paths = leaves(data)
    if not paths:
        return ch.choice(NASTY)
    path = ch.choice(paths)
    parent = _parent(data, path)
    op = ch.choice(("replace", "replace", "delete", "retype", "swap"))
    if op == "swap":  # every [a, b] pair as [b, a]: lat/lon swapped all through the file
        return _swapped(data)
    if op == "delete":
        del parent[path[-1]]
    elif op == "retype":
        parent[path[-1]] = ch.choice(("text", [parent[path[-1]]], {"v": 1}, None))
    else:
        parent[path[-1]] = nasty_value(ch, parent[path[-1]])
    return data


def _swapped(data: Any) -> Any:
    """The data with every two-number array reversed (positions swapped lat/lon)."""
    if isinstance(data, dict):
        return {k: _swapped(v) for k, v in data.items()}
    if isinstance(data, list):
        if len(data) == 2 and all(isinstance(v, int | float) and not isinstance(v, bool)
                                  for v in data):
            return data[::-1]
        return [_swapped(v) for v in data]
    return data


def airspace_files(ch: Chooser, name: str) -> tuple[dict[str, str], str]:
    """The built-in scenario's airspace files (its ``zones``) as text, one of them maybe
    mutated (as JSON data or as raw text), and the operator applied."""
    from uavplan.model.scenario_file import builtin_path

    folder = builtin_path(name).parent
    names = tomllib.loads(builtin_path(name).read_text(encoding="utf-8")).get("zones", [])
    files = {n: (folder / n).read_text(encoding="utf-8") for n in names}
    if not files or ch.unit() < 0.4:
        return files, ""
    target = ch.choice(sorted(files))
    if ch.unit() < 0.75:
        data = mutate_json(ch, json.loads(files[target]))
        files[target] = json.dumps(data, allow_nan=True)
        return files, f"airspace {target} json"
    files[target] = mutate_text(ch, files[target])
    return files, f"airspace {target} text"


def path_csv(ch: Chooser, name: str) -> tuple[str, str]:
    """A path CSV from the built-in scenario's start to its goal, maybe mutated."""
    from uavplan.model.scenario_file import load_scenario

    scn = load_scenario(name)
    start, goal = np.array(scn.start, dtype=float), np.array(scn.goal, dtype=float)
    count = ch.choice((2, 3, 12, 200))
    pts = start + np.linspace(0.0, 1.0, count)[:, None] * (goal - start)
    if scn.dim == 3 and count > 2:
        pts[1:-1, 2] = scn.constraints.ceiling - 1.0
    rows = [["x", "y", "z"][:scn.dim]] + [[repr(float(v)) for v in p] for p in pts]
    op = ch.choice(("none", "value", "value", "drop", "repeat", "header", "bom", "column",
                    "long", "blank"))
    if op == "value":
        r, c = ch.integer(1, len(rows) - 1), ch.integer(0, scn.dim - 1)
        rows[r][c] = str(nasty_value(ch, float(rows[r][c])))
    elif op == "drop":
        del rows[ch.integer(1, len(rows) - 1)]
    elif op == "repeat":
        r = ch.integer(1, len(rows) - 1)
        rows.insert(r, list(rows[r]))
    elif op == "header":
        rows[0] = ch.choice((["x"], ["x", "y", "z", "w"], ["X", " Y "], ["a", "b"]))
    elif op == "column":
        rows[ch.integer(1, len(rows) - 1)].append("1")
    elif op == "long":
        rows[ch.integer(1, len(rows) - 1)][0] = "1" * ch.choice((200, 140_000))
    text = "\n".join(",".join(r) for r in rows) + "\n"
    if op == "bom":
        text = "\ufeff" + text
    elif op == "blank":
        text = text.replace("\n", "\n\n", 1)
    return text, op


@dataclass
class Case:
    """One input: files to write into a fresh folder, and the argv that uses them."""

    label: str
    files: dict[str, str]
    argv: list[str]
    steps: list[list[str]] = field(default_factory=list)  # commands run before argv
    binary: dict[str, bytes] = field(default_factory=dict)  # files kept as bytes (Latin-1)


#: Real airspace files of the formats issue 24 added (tests/data) with a start and goal beside
#: their zones ([lat, lon]); each fuzz input of this kind plans on one, maybe mutated.
FORMAT_FILES = {
    "openair-openaip-circular.txt": ([53.4069, 10.35], [53.4069, 10.49]),
    "openair-openaip-arc-cw-ccw.txt": ([43.70, 7.60], [43.30, 8.50]),
    "openair-germany-excerpt.txt": ([48.268, 11.60], [48.268, 11.76]),
    "ed269-interuss-che-1.json": ([46.52, 6.60], [46.56, 6.66]),
    "ed269-interuss-cis-sample.json": ([46.21, 6.16], [46.22, 6.18]),
    "kml3d-interuss-conflicting-flights.kml": ([46.9752, 7.4740], [46.9752, 7.4820]),
    "qgc-fence-v1-mavsdk-without-mission.plan": ([47.39, 8.54], [47.40, 8.55]),
    "qgc-fence-v2-empty-mavsdk-sample.plan": ([47.39, 8.54], [47.40, 8.55]),
}
#: Values an OpenAir, ED-269 or KML field is replaced by.
FORMAT_NASTY = ("", "0", "-1", "1e400", "nan", "inf", "FL-5", "FL1e309", "99:99:99 N",
                "91:00:00 N 000:00:00 E", "00:00:00 N 181:00:00 E", "9" * 400, "UNL", "GND",
                "SFC", "AGL", "WGS84", "FT", "M", "Circle", "Polygon", "NO_RESTRICTION",
                "absolute", "relativeToGround", "1", "+", "-", "\u00e9", "ü∞")


def mutate_openair(ch: Chooser, text: str) -> tuple[str, str]:
    """An OpenAir text with one command's value replaced, a line dropped or repeated, or the
    bytes garbled (mutate_text); and the operator."""
    lines = text.splitlines(keepends=True)
    commands = [i for i, line in enumerate(lines) if line[:2] in
                ("AC", "AN", "AL", "AH", "DP", "DA", "DB", "DC", "V ")]
    op = ch.choice(("value", "value", "command", "text"))
    if op == "text" or not commands:
        return mutate_text(ch, text), "openair text"
    i = ch.choice(commands)
    if op == "command":  # the value moved to another command
        lines[i] = ch.choice(("DC ", "DA ", "DB ", "V X=", "V D=", "AL ", "AH ", "DY ", "AC ",
                              "ZZ ")) + lines[i][3:]
    else:
        lines[i] = lines[i][:3] + str(ch.choice(FORMAT_NASTY)) + "\n"
    return "".join(lines), f"openair {op}"


def mutate_kml(ch: Chooser, text: str) -> tuple[str, str]:
    """A KML text with an altitude mode, extrude flag or coordinate changed, or garbled."""
    op = ch.choice(("mode", "extrude", "altitude", "text"))
    if op == "mode":
        return text.replace("absolute", str(ch.choice(FORMAT_NASTY)), ch.integer(1, 3)), "kml mode"
    if op == "extrude":
        return text.replace("<altitudeMode>", "<extrude>1</extrude><altitudeMode>",
                            ch.integer(1, 20)), "kml extrude"
    if op == "altitude":
        return text.replace(",635.0", "," + str(ch.choice(FORMAT_NASTY)), 1), "kml altitude"
    return mutate_text(ch, text), "kml text"


def formats_case(ch: Chooser) -> Case:
    """An input on one of the real files of the new formats: a wgs84 scenario (maybe with
    airspace_classes / authorisations, nasty or not), the file maybe mutated, one command."""
    name = ch.choice(sorted(FORMAT_FILES))
    start, goal = FORMAT_FILES[name]
    raw = (REPO / "tests" / "data" / name).read_bytes()
    op = "none"
    if ch.unit() < 0.7:
        if name.endswith(".json") or name.endswith(".plan"):
            data = mutate_json(ch, json.loads(raw))
            raw, op = json.dumps(data, allow_nan=True).encode(), "json"
        elif name.endswith(".kml"):
            text, op = mutate_kml(ch, raw.decode("utf-8"))
            raw = text.encode("utf-8", errors="surrogatepass")
        else:
            encoding = "latin-1" if b"\xb4" in raw else "utf-8-sig"
            text, op = mutate_openair(ch, raw.decode(encoding))
            raw = text.encode(encoding, errors="replace")
    keys = ""
    if ch.unit() < 0.5:
        key = ch.choice(("airspace_classes", "authorisations", "departure", "zone_margin",
                         "swap"))
        if key == "swap":  # start and goal given as [lon, lat]
            (start, goal), key = (start[::-1], goal[::-1]), ""
        elif key == "zone_margin":
            keys = f"constraints.zone_margin = {ch.choice((0, 0.5, 50, 2000, -1, math.nan))}\n"
        else:
            value = ch.choice(("2026-12-24T09:00:00Z", "2026-02-30T00:00:00Z", 0, "") if
                              key == "departure" else (["R"], ["CTR", "D"], ["PROHIBITED"],
                              ["Montreux Concert Area"], ["LSXX"], [], [""], "R", [1],
                              ["x" * 300]))
            keys = f"{key} = {toml_value(value)}\n"
    dim3 = ch.unit() < 0.3
    alt = ", 100" if dim3 else ""
    constraints = ("[constraints]\nceiling = 2000\n" if dim3 else "")
    if keys.startswith("constraints."):
        constraints = (constraints or "[constraints]\n") + keys.removeprefix("constraints.")
        keys = ""
    text = (f'coordinates = "wgs84"\nstart = [{start[0]}, {start[1]}{alt}]\n'
            f'goal = [{goal[0]}, {goal[1]}{alt}]\nzones = ["{name}"]\n{keys}' + constraints)
    command = ch.choice(("info", "plan", "plan-out", "flag"))
    if command == "info":
        argv = ["info", "s.toml"] + (["--json"] if ch.unit() < 0.5 else [])
    elif command == "plan":
        argv = ["plan", "s.toml", *BUDGET, "--json"]
    elif command == "plan-out":
        argv = ["plan", "s.toml", *BUDGET, "--out", "out", "--export", "plan,geojson"]
    else:
        argv = ["info", "s.toml", "--airspace-class", str(ch.choice(FORMAT_NASTY))]
    return Case(f"{name} {op}{' ' + keys.strip() if keys else ''} | {command}",
                {"s.toml": text}, argv, binary={name: raw})


def make_case(ch: Chooser) -> Case:
    """A random input: a mutated scenario (or a built-in), maybe a path CSV, one command; or
    one on a real file of the newer airspace formats (formats_case)."""
    if ch.unit() < 0.3:
        return formats_case(ch)
    base = ch.choice(SCENARIOS)
    mutate = ch.unit() < 0.8
    text, ops = scenario_text(ch, base) if mutate else ("", "builtin")
    scn = "s.toml" if mutate else base
    files = {"s.toml": text} if mutate else {}
    if mutate:
        extra, air_op = airspace_files(ch, base)
        files.update(extra)
        ops += f", {air_op}" if air_op else ""
    command = ch.choice(("info", "evaluate", "evaluate", "plan", "plan", "plan-out",
                         "export", "compare", "flags"))
    origin = ["--origin", "47.4,8.5"] if not base.startswith("jacksboro") else []
    if command == "info":
        argv = ["info", scn] + (["--json"] if ch.unit() < 0.5 else [])
    elif command == "evaluate":
        csv_text, csv_op = path_csv(ch, base)
        files["p.csv"] = csv_text
        ops += f", csv {csv_op}"
        argv = ["evaluate", scn, "--path", "p.csv"] + ch.choice(([], ["--json"], ["--smooth"]))
    elif command == "plan":
        argv = ["plan", scn, *BUDGET, "-a", ch.choice(("ba", "deba", "cpfiba", "cpfiba:paper")),
                "--json"]
    elif command == "plan-out":
        formats = ch.choice(("plan", "waypoints,kml", "geojson", "plan,waypoints,geojson,kml"))
        extra = ch.choice(([], ["--allow-infeasible"], ["--home-altitude", "300"],
                           ["--altitude-mode", "amsl", "--home-altitude", "10"]))
        argv = ["plan", scn, *BUDGET, "--out", "out", "--export", formats, *origin, *extra]
    elif command == "export":
        plan = ["plan", scn, *BUDGET, "--out", "out", "--no-smooth"]
        return Case(f"{base} {ops} | export", files,
                    ["export", "out/plan.json", "--format", "plan,kml", *origin,
                     "--home-altitude", "100"], steps=[plan])
    elif command == "compare":
        argv = ["compare", scn, "--runs", str(ch.choice((1, 2))), "--algorithms",
                ch.choice(("ba", "ba,deba", "cpfiba:paper")), *BUDGET, "--out", "cmp", "-q"]
    else:
        flag = ch.choice(("--seed", "--population", "--iterations", "--waypoints",
                          "--altitude", "--origin", "--home-altitude", "--tolerance",
                          "--export", "--variant"))
        # a valid large budget is no bug, only a long run: those values are left out
        work = ("--population", "--iterations", "--waypoints")
        value = str(ch.choice([v for v in NASTY if flag not in work or not (
            isinstance(v, int) and not isinstance(v, bool) and v > 50)]))
        argv = ["plan", base, *BUDGET, flag, value]
        if flag in ("--altitude", "--origin", "--home-altitude", "--tolerance"):
            argv += ["--out", "out", "--export", "plan"]
        return Case(f"{base} flag {flag}={value[:20]!r}", {}, argv)
    return Case(f"{base} {ops} | {command}", files, argv)


@dataclass
class Outcome:
    """What one input did."""

    code: int | None  # None: timed out
    stdout: str
    stderr: str
    seconds: float
    crossing: str = ""  # how a plan called feasible enters a zone or leaves the area


def crossing(folder: str, case: Case) -> str:
    """How the feasible 2D static plan in ``folder``/out/plan.json (and its flown path) enters
    a zone or no-fly circle as drawn or leaves the area, checked with shapely ("" when it does
    not, or when there is no such plan)."""
    from shapely.geometry import LineString, Point, Polygon, box

    from uavplan.model.scenario_file import load_scenario

    plan_file = Path(folder, "out", "plan.json")
    if not plan_file.is_file() or case.argv[0] != "plan":
        return ""
    plan = json.loads(plan_file.read_text(encoding="utf-8"))
    name = case.argv[1]
    scn = load_scenario(str(Path(folder, name)) if Path(folder, name).is_file() else name)
    if scn.dim != 2 or scn.dynamic:
        return ""
    scn = scn.as_drawn()
    (x0, x1), (y0, y1) = scn.area
    tol = 1e-6 + 1e-9 * max(x1 - x0, y1 - y0)
    area = box(x0, y0, x1, y1)
    if scn.area_polygon is not None:
        area = area.intersection(Polygon(scn.area_polygon))
    for label, feasible, points in (("path", plan.get("feasible"), plan.get("path")),
                                    ("flown path", plan.get("flown", {}).get("feasible"),
                                     plan.get("flown", {}).get("points"))):
        if feasible is not True or not points:
            continue
        line = LineString([p[:2] for p in points])
        if not area.buffer(tol).covers(line):
            return f"{label} leaves the area"
        for zone in scn.zones:
            if line.intersects(Polygon(zone.polygon, zone.holes).buffer(-tol)):
                return f"{label} enters zone {zone.name or zone.polygon[0]}"
        for threat in scn.threats:
            if line.distance(Point(threat.center[:2])) < threat.radius - tol:
                return f"{label} enters the circle at {threat.center[:2]}"
    return ""


def violations(case: Case, outcome: Outcome) -> list[str]:
    """The rules an outcome breaks (empty when it behaved)."""
    problems = []
    if outcome.code is None:
        return ["hang (timeout)"]
    if outcome.code not in EXIT_CODES:
        problems.append(f"exit {outcome.code}")
    if "Traceback" in outcome.stderr:
        problems.append("traceback")
    if "MemoryError" in outcome.stderr or outcome.code in (-9, 137):
        problems.append("memory")
    if "RuntimeWarning" in outcome.stderr:
        problems.append("RuntimeWarning")
    lines = [ln for ln in outcome.stderr.strip().splitlines() if not ln.startswith(COMPILING)]
    if outcome.code == 2 and len(lines) != 1:
        problems.append("exit 2 without exactly one stderr line")
    if outcome.crossing:
        problems.append(f"feasible plan {outcome.crossing}")
    if "--json" in case.argv and outcome.code in (0, 3):
        try:
            json.loads(outcome.stdout, parse_constant=_no_constant)
        except ValueError as exc:
            problems.append(f"bad JSON ({exc})")
    return problems


def _no_constant(name: str) -> None:
    raise ValueError(f"JSON has {name}")


def run_case(case: Case, timeout: float, memory_mb: int) -> Outcome:
    """Run an input in a fresh folder, in a subprocess with a timeout and RLIMIT_AS."""
    def limit() -> None:
        cap = memory_mb << 20
        resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
        seconds = math.ceil(timeout)  # CPU seconds: a hang, whatever the machine's load
        resource.setrlimit(resource.RLIMIT_CPU, (seconds, seconds + 1))

    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(REPO / "src"), str(REPO), os.environ.get("PYTHONPATH", "")]),
        "PYTHONWARNINGS": "default", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    with tempfile.TemporaryDirectory(prefix="uavplan-fuzz-") as folder:
        for name, text in case.files.items():
            Path(folder, name).write_text(text, encoding="utf-8", errors="surrogatepass")
        for name, data in case.binary.items():
            Path(folder, name).write_bytes(data)
        started = time.perf_counter()
        proc = None
        for argv in [*case.steps, case.argv]:
            try:
                proc = subprocess.run([sys.executable, "-m", "uavplan", *argv], cwd=folder,
                                      env=env, capture_output=True, text=True,
                                      timeout=WALL_FACTOR * timeout,
                                      preexec_fn=limit)
            except subprocess.TimeoutExpired as exc:
                return Outcome(None, str(exc.stdout or ""), str(exc.stderr or ""),
                               time.perf_counter() - started)
            if proc.returncode == -signal.SIGXCPU:  # over the CPU-time limit
                return Outcome(None, proc.stdout, proc.stderr, time.perf_counter() - started)
            if argv is not case.argv and proc.returncode not in (0, 3):
                break  # the preparing command already reported the bad input
        assert proc is not None
        seconds = time.perf_counter() - started
        crossed = crossing(folder, case) if proc.returncode == 0 else ""
        return Outcome(proc.returncode, proc.stdout, proc.stderr, seconds, crossed)


def fuzz(minutes: float, seed: int, timeout: float, memory_mb: int) -> dict[str, Any]:
    """Run random inputs for so many minutes; returns counts and the failures."""
    ch = RngChooser(np.random.default_rng(seed))
    deadline = time.monotonic() + 60 * minutes
    codes: Counter[str] = Counter()
    commands: Counter[str] = Counter()
    failures: list[tuple[Case, Outcome, list[str]]] = []
    slowest = (0.0, "")
    tried = 0
    while time.monotonic() < deadline:
        case = make_case(ch)
        outcome = run_case(case, timeout, memory_mb)
        tried += 1
        codes["timeout" if outcome.code is None else str(outcome.code)] += 1
        commands[case.argv[0]] += 1
        slowest = max(slowest, (outcome.seconds, case.label))
        problems = violations(case, outcome)
        if problems:
            failures.append((case, outcome, problems))
            print(f"FAIL {problems}: {case.label}: {' '.join(case.argv)}", file=sys.stderr)
    return {"tried": tried, "codes": codes, "commands": commands, "failures": failures,
            "slowest": slowest}


def report(result: dict[str, Any], minutes: float, seed: int, timeout: float,
           memory_mb: int) -> str:
    """The Markdown of a fuzzing run."""
    lines = [f"{result['tried']} inputs in {minutes:g} minutes (seed {seed}; each in a"
             f" subprocess with a {timeout:g} s CPU-time limit and a {memory_mb} MiB address-space"
             f" cap).", "",
             "| exit code | inputs |", "|---|---:|"]
    lines += [f"| {code} | {n} |" for code, n in sorted(result["codes"].items())]
    lines += ["", "| command | inputs |", "|---|---:|"]
    lines += [f"| {cmd} | {n} |" for cmd, n in sorted(result["commands"].items())]
    seconds, label = result["slowest"]
    lines += ["", f"Slowest input: {seconds:.1f} s ({label}).", ""]
    failures = result["failures"]
    if not failures:
        lines.append("No input broke a rule: every exit code was 0, 2 or 3, every exit 2 had"
                     " one line on stderr, no traceback, RuntimeWarning, hang or memory"
                     " blow-up, every --json output was valid JSON without NaN, and no 2D plan"
                     " called feasible entered a zone or left its area.")
    else:
        lines.append(f"{len(failures)} inputs broke a rule:")
        for case, outcome, problems in failures[:30]:
            lines += ["", f"* {', '.join(problems)}: {case.label}: `uavplan"
                          f" {' '.join(case.argv)}` (exit {outcome.code})",
                      "", "  ```", *["  " + ln for ln in outcome.stderr.strip().splitlines()[-6:]],
                      "  ```"]
    return "\n".join(lines) + "\n"


def main() -> None:
    """Fuzz for --minutes and write bench/results/fuzz.md."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--timeout", type=float, default=60.0,
                        help="CPU seconds per command (wall: five times as many)")
    parser.add_argument("--memory-mb", type=int, default=2048, help="RLIMIT_AS per command")
    args = parser.parse_args()
    result = fuzz(args.minutes, args.seed, args.timeout, args.memory_mb)
    write_result("fuzz", report(result, args.minutes, args.seed, args.timeout, args.memory_mb))
    if result["failures"]:
        raise SystemExit(1)


if __name__ == "__main__":
    main()
