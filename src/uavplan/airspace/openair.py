"""OpenAir airspace (.txt, .air, .openair; openAIP's and the gliding world's format, see
docs/airspace.md): every airspace (``AC`` class, ``AN`` name, ``AL``/``AH`` floor and top) with
a boundary of ``DP`` points, ``DA``/``DB`` arcs about the centre ``V X=`` in the direction
``V D=``, or a ``DC`` circle becomes a zone.  Arcs and circles become polygon sides that cover
them, at most ARC_ERROR outside (uavplan.airspace.readers).  Files are UTF-8 (a byte-order mark
allowed) or, when they are not, Latin-1, as many national files are.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import shorten
from ..files import read_regular_file
from ..limits import MAX_AIRSPACE_BYTES, MAX_COORDINATE, MAX_ZONE_RADIUS, MAX_ZONE_VERTICES
from .reader_base import (
    AGL,
    AMSL,
    Bad,
    GeoZone,
    LatLon,
    Sink,
    arc_vertices,
    at_polar,
    circle_polygon,
    label,
    latlon,
    polar,
    ring,
    zone_name,
)

OPENAIR_ORDER = "OpenAir coordinates are latitude N/S, then longitude E/W"
#: Metres per foot and per nautical mile (OpenAir radii are nautical miles).
FOOT, NAUTICAL_MILE = 0.3048, 1852.0
#: Commands that carry nothing uavplan uses (labels, styles, frequencies, codes, times) and
#: are skipped; any other command but the ones read is refused.
SKIPPED_COMMANDS = frozenset({"AT", "AF", "AG", "AR", "AX", "AI", "AA", "AZ", "SP", "SB", "TO",
                              "TC", "V W", "V Z"})
_COMMAND = re.compile(r"^(V\s*[A-Z]|[A-Z]{1,2})\b\s*=?\s*(.*)$", re.IGNORECASE)
_ANGLE = r"(\d{1,3})\s*:\s*(\d{1,2}(?:\.\d+)?)(?:\s*:\s*(\d{1,2}(?:\.\d+)?))?"
_COORDINATE = re.compile(rf"^\s*{_ANGLE}\s*([NS])\s*,?\s*{_ANGLE}\s*([EW])\s*", re.IGNORECASE)
_ALTITUDE = re.compile(r"^(\d+(?:\.\d+)?)\s*(FT|F|FEET|M|MTR|METERS?)?\s*(.*)$", re.IGNORECASE)
_REFERENCES = {"": AMSL, "MSL": AMSL, "AMSL": AMSL, "ALT": AMSL, "AGL": AGL, "GND": AGL,
               "SFC": AGL, "ASFC": AGL, "STD": "STD"}
_GROUND = frozenset({"GND", "SFC", "0", "AGL", "ASFC"})
_UNLIMITED = frozenset({"UNL", "UNLIM", "UNLIMITED", "UNLTD"})


class _Degenerate(Bad):
    """An airspace that bounds no volume: a line (such as a cable obstacle) or zero height."""


@dataclass
class _Arc:
    """An arc of a boundary: about ``center``, from ``bearing`` through ``sweep`` (rad,
    positive clockwise), radius from radii[0] to radii[1], ending at ``end``."""

    center: LatLon
    radii: tuple[float, float]
    bearing: float
    sweep: float
    end: LatLon


@dataclass
class _Airspace:
    """One airspace as its lines are read."""

    number: int
    line: int
    kind: str
    name: str = ""
    kinds: list[str] = field(default_factory=list)
    floor: tuple[float | None, str] = (None, AGL)
    top: tuple[float | None, str] = (None, AMSL)
    pieces: list[LatLon | _Arc] = field(default_factory=list)
    circle: tuple[LatLon, float] | None = None
    vertices: int = 0


def read(sink: Sink, path: Path) -> None:
    """The zones of an OpenAir file."""
    data = read_regular_file(path, "OpenAir file", MAX_AIRSPACE_BYTES)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    _Reader(sink).read(text)


class _Reader:
    """The state of the OpenAir commands: the airspace being read, the arc centre and
    direction."""

    def __init__(self, sink: Sink) -> None:
        """Nothing read yet."""
        self.sink = sink
        self.current: _Airspace | None = None
        self.center: LatLon | None = None
        self.clockwise = True
        self.count = 0
        self.skipped: list[str] = []  # airspaces bounding no volume, "name (why)"

    def read(self, text: str) -> None:
        """Read every line, then finish the last airspace; an error names the airspace and
        the line."""
        for number, raw in enumerate(text.splitlines(), start=1):
            line = raw.split("*", 1)[0].strip()
            if not line:
                continue
            where = self.where(number)
            with self.sink.at(where):
                self.command(line, number)
        self.finish()
        if self.count == 0:
            raise self.sink.fail("no airspace in the file (an OpenAir airspace starts with an"
                                 " AC line)")
        if self.skipped:
            self.sink.warnings.append(
                f"{shorten(self.sink.source)}: {len(self.skipped)} airspace(s) bounding no"
                f" volume skipped, the first {self.skipped[0]}: uavplan reads areas with a"
                f" height, not lines")
            self.sink.empty_allowed = True

    def where(self, number: int) -> str:
        """'airspace 3 'NAME': line 57', or 'line 57' before the first airspace."""
        if self.current is None:
            return f"line {number}"
        spot = f"airspace {self.current.number}"
        return f"{label(spot, self.current.name or spot)}: line {number}"

    def command(self, line: str, number: int) -> None:
        """One command line."""
        match = _COMMAND.match(line)
        if match is None:
            raise Bad(f"not an OpenAir command: {shorten(repr(line), 60)}")
        command, value = " ".join(match.group(1).upper().split()), match.group(2).strip()
        if command == "AC":
            self.finish()
            self.count += 1
            self.current = _Airspace(self.count, number, value.upper())
            self.clockwise = True
            return
        if command in SKIPPED_COMMANDS:
            return
        if command == "V X":
            self.center = _coordinate(value)
            return
        if command == "V D":
            if value not in ("+", "-"):
                raise Bad(f"V D= must be + (clockwise) or - (counter-clockwise), got"
                          f" {shorten(repr(value), 20)}")
            self.clockwise = value == "+"
            return
        airspace = self.current
        if airspace is None:
            raise Bad(f"{command} before the first AC line (an airspace starts with AC)")
        if command == "AN":
            airspace.name = zone_name(value, "")
        elif command == "AY":
            airspace.kinds.append(value.upper())
        elif command == "AL":
            airspace.floor = _altitude(value, "AL")
        elif command == "AH":
            airspace.top = _altitude(value, "AH")
        elif command == "DP":
            self.add(airspace, _coordinate(value))
        elif command == "DC":
            if airspace.pieces or airspace.circle:
                raise Bad("DC in an airspace that already has a boundary (a circle is an"
                          " airspace of its own)")
            airspace.circle = (self.centre(), _distance(value, "DC radius"))
        elif command == "DA":
            self.arc_by_angles(airspace, value)
        elif command == "DB":
            self.arc_by_points(airspace, value)
        elif command == "DY":
            raise Bad("DY (an airway segment) is not read: uavplan reads areas, not airways")
        else:
            raise Bad(f"unknown OpenAir command {shorten(command, 10)}")

    def centre(self) -> LatLon:
        """The arc centre set by V X=."""
        if self.center is None:
            raise Bad("an arc or circle needs its centre first (V X=)")
        return self.center

    def add(self, airspace: _Airspace, piece: LatLon | _Arc, vertices: int = 1) -> None:
        """A point or arc of the boundary, within MAX_ZONE_VERTICES."""
        if airspace.circle is not None:
            raise Bad("a boundary point after DC (a circle is an airspace of its own)")
        airspace.vertices += vertices
        if airspace.vertices > MAX_ZONE_VERTICES:
            raise Bad(f"over {MAX_ZONE_VERTICES} vertices (the limit a zone)")
        airspace.pieces.append(piece)

    def arc_by_angles(self, airspace: _Airspace, value: str) -> None:
        """DA radius, start bearing, end bearing (degrees) about the centre."""
        parts = [p.strip() for p in value.split(",")]
        if len(parts) != 3:
            raise Bad(f"DA needs radius, start angle, end angle, got {shorten(repr(value), 60)}")
        center = self.centre()
        radius_m = _distance(parts[0], "DA radius")
        start, end = (math.radians(_number(p, "DA angle")) for p in parts[1:])
        sweep = _sweep(start, end, self.clockwise)
        first = at_polar(center, radius_m, start)
        last = at_polar(center, radius_m, start + sweep)
        self.add(airspace, first)
        self.add(airspace, _Arc(center, (radius_m, radius_m), start, sweep, last), 2)

    def arc_by_points(self, airspace: _Airspace, value: str) -> None:
        """DB start point, end point: the arc about the centre between them."""
        match = _COORDINATE.match(value)
        rest = value[match.end():].lstrip(" ,") if match else ""
        if match is None or _COORDINATE.match(rest) is None:
            raise Bad(f"DB needs two coordinates separated by a comma, got"
                      f" {shorten(repr(value), 60)}")
        first, last = _coordinate(value[:match.end()]), _coordinate(rest)
        center = self.centre()
        (r0, b0), (r1, b1) = polar(center, first), polar(center, last)
        if min(r0, r1) <= 0.0:
            raise Bad("DB end points must differ from the centre (V X=)")
        self.add(airspace, first)
        self.add(airspace, _Arc(center, (r0, r1), b0, _sweep(b0, b1, self.clockwise), last), 2)

    def finish(self) -> None:
        """Turn the airspace read so far into a zone."""
        airspace, self.current = self.current, None
        if airspace is None:
            return
        spot = f"airspace {airspace.number}"
        where = f"{label(spot, airspace.name or spot)}: line {airspace.line}"
        with self.sink.at(where):
            try:
                zone = _zone(airspace, airspace.name or spot)
            except _Degenerate as why:
                self.skipped.append(f"{label(spot, airspace.name or spot)} ({why})")
                return
            self.sink.add(zone)


def _zone(airspace: _Airspace, name: str) -> GeoZone:
    """The zone of a whole airspace: its polygon (arcs and circles covered), floor and top."""
    (floor, floor_ref), (top, top_ref) = airspace.floor, airspace.top
    if floor is not None and top is not None and floor_ref == top_ref and floor >= top:
        if floor == top:
            raise _Degenerate(f"floor and top both {floor:g} m")
        raise Bad(f"floor {floor:g} m must be below top {top:g} m")
    if airspace.circle is not None:
        exterior = circle_polygon(*airspace.circle)
    elif airspace.pieces:
        points = _boundary(airspace.pieces)
        if len(set(points)) < 3:
            raise _Degenerate(f"a boundary of {len(set(points))} distinct points")
        exterior = ring(points, "boundary")
    else:
        raise Bad("has no boundary (DP points, DA/DB arcs or a DC circle)")
    kind = " ".join([airspace.kind, *airspace.kinds]).strip()
    return GeoZone(exterior, (), name, floor, top, floor_ref, top_ref, kind)


def _boundary(pieces: list[LatLon | _Arc]) -> list[LatLon]:
    """The vertices of a boundary of points and arcs: each arc covered from outside when the
    zone lies on its centre's side (its turn agrees with the ring's), else from inside."""
    rough: list[LatLon] = []
    for piece in pieces:
        rough.append(piece.end if isinstance(piece, _Arc) else piece)
        if isinstance(piece, _Arc):
            rough.append(at_polar(piece.center, piece.radii[0], piece.bearing + piece.sweep / 2))
    clockwise_ring = _signed_area(rough) < 0.0
    points: list[LatLon] = []
    for piece in pieces:
        if isinstance(piece, _Arc):
            convex = (piece.sweep > 0) == clockwise_ring
            points += arc_vertices(piece.center, piece.radii, piece.bearing, piece.sweep, convex)
            points.append(piece.end)
        else:
            points.append(piece)
    return points


def _signed_area(points: list[LatLon]) -> float:
    """Twice the signed area of a ring in (east, north) degrees (> 0 counter-clockwise)."""
    if len(points) < 3:
        return 0.0
    scale = math.cos(math.radians(points[0][0]))
    return sum((b[1] - a[1]) * scale * (b[0] + a[0]) for a, b in
               zip(points, points[1:] + points[:1], strict=True)) * -1.0


def _sweep(start: float, end: float, clockwise: bool) -> float:
    """The signed sweep (rad, positive clockwise) from one bearing to another in the
    direction given (a whole turn when they coincide)."""
    turn = 2.0 * math.pi
    sweep = (end - start) % turn if clockwise else -((start - end) % turn)
    if abs(sweep) < 1e-12:
        sweep = turn if clockwise else -turn
    return sweep


def _number(text: str, what: str) -> float:
    """A finite decimal number."""
    try:
        value = float(text)
    except ValueError:
        raise Bad(f"{what} must be a number, got {shorten(repr(text), 40)}") from None
    if not math.isfinite(value):
        raise Bad(f"{what} must be finite, got {shorten(repr(text), 40)}")
    return value


def _distance(text: str, what: str) -> float:
    """A radius in nautical miles (OpenAir's implied unit), as metres in (0, MAX_ZONE_RADIUS]."""
    metres = _number(text.strip().removesuffix("NM").removesuffix("nm").strip(), what) \
        * NAUTICAL_MILE
    if not 0.0 < metres <= MAX_ZONE_RADIUS:
        raise Bad(f"{what} must be in (0, {MAX_ZONE_RADIUS / NAUTICAL_MILE:g}] NM, got"
                  f" {shorten(text, 20)}")
    return metres


def _coordinate(text: str) -> LatLon:
    """(lat, lon) of 'DD:MM:SS N DDD:MM:SS E' or 'DD:MM.mmm N DDD:MM.mmm E'."""
    match = _COORDINATE.match(text)
    if match is None or text[match.end():].strip():
        raise Bad(f"expected a coordinate such as 52:22:39 N 013:08:15 E, got"
                  f" {shorten(repr(text), 60)}")
    g = match.groups()
    lat = _degrees(g[0:3], g[3].upper() == "S")
    lon = _degrees(g[4:7], g[7].upper() == "W")
    return latlon(lat, lon, OPENAIR_ORDER)


def _degrees(parts: tuple[str | None, ...], negative: bool) -> float:
    """Degrees of (degrees, minutes, seconds or None); minutes and seconds at most 60."""
    degrees, minutes, seconds = float(parts[0] or 0), float(parts[1] or 0), float(parts[2] or 0)
    if minutes > 60.0 or seconds > 60.0:
        raise Bad(f"minutes and seconds must be at most 60, got {parts[1]}:{parts[2] or '0'}")
    value = degrees + minutes / 60.0 + seconds / 3600.0
    return -value if negative else value


def _altitude(text: str, what: str) -> tuple[float | None, str]:
    """A floor or top: metres (None: the ground, or unlimited) and its reference, AMSL or AGL.
    Feet unless 'm' is given; FL n is n × 100 ft in the standard atmosphere (as STD)."""
    words = text.upper().replace("FL ", "FL").split()
    if not words or words[0] in _GROUND and len(words) == 1:
        return None, AGL
    if words[0] in _UNLIMITED:
        return None, AMSL
    if words[0].startswith("FL"):
        level = _number(words[0][2:], f"{what} flight level")
        return _metres(level * 100.0 * FOOT, what), AMSL
    match = _ALTITUDE.match(" ".join(words))
    if match is None:
        raise Bad(f"{what} must be GND, SFC, UNL, FLnnn or a height such as 2500ft MSL, got"
                  f" {shorten(repr(text), 40)}")
    value, unit, reference = match.groups()
    metres = float(value) * (1.0 if (unit or "FT")[0] == "M" else FOOT)
    ref = _REFERENCES.get(reference.strip())
    if ref is None:
        raise Bad(f"{what} reference must be MSL, AMSL, AGL, GND, SFC or STD, got"
                  f" {shorten(repr(reference), 20)}")
    if ref == AGL and metres == 0.0:
        return None, AGL
    return _metres(metres, what), AMSL if ref == "STD" else ref


def _metres(value: float, what: str) -> float:
    """A height within the coordinate range."""
    if abs(value) > MAX_COORDINATE:
        raise Bad(f"{what} must be within ±{MAX_COORDINATE:g} m, got {value:g}")
    return value
