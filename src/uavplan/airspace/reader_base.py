"""What the airspace readers share (uavplan.airspace.readers picks one per file): the typed
result (GeoZone, GeoCircle, Airspace), the Sink a reader fills, the checks of values every format
has (numbers, latitudes and longitudes, rings, heights, radii, names) and the polygons that
stand for arcs and circles.  Every problem is a Bad that the code knowing where it sits turns
into one UserError "FILE: WHERE: what is wrong".
"""

from __future__ import annotations

import json
import math
import operator
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import UserError, shorten
from ..files import read_text_file
from ..limits import (
    MAX_AIRSPACE_BYTES,
    MAX_COORDINATE,
    MAX_WEIGHT,
    MAX_ZONE_RADIUS,
    MAX_ZONES,
)
from ..terrain.wgs84 import E2, LocalToGeodetic, geodetic_to_local
from ..terrain.wgs84 import A as EQUATOR
from .types import Applicability

LatLon = tuple[float, float]
#: A ring of (lat, lon) vertices, not closed (the first vertex is not repeated at the end).
Ring = tuple[LatLon, ...]

#: Vertices of the polygon that stands for an inclusion circle.
CIRCLE_VERTICES = 64
#: Longest zone name (characters), as for a scenario's name.
NAME_LENGTH = 200


#: The largest distance (m) between an arc or circle of a file and the polygon that stands for
#: it (OpenAir arcs and circles, ED-269 circles): the polygon covers the zone, growing it by at
#: most this much (vertices outside a convex arc, on a concave one).
ARC_ERROR = 1.0
#: Most vertices one arc or circle becomes (a huge radius is then coarser than ARC_ERROR).
MAX_ARC_VERTICES = 2048
#: Vertical references of a floor or top: metres in the scenario's vertical datum (AMSL over a
#: DEM) or above the ground under the zone.
AMSL, AGL = "AMSL", "AGL"


@dataclass(frozen=True)
class GeoZone:
    """A no-fly polygon (holes are flyable) from floor to top, in metres (None: from the ground,
    no top), each given in the scenario's vertical datum (AMSL) or above ground (AGL), with what
    the file says of it: its class (OpenAir ``AC``) or restriction (ED-269), identifier and times
    of applicability; ``avoid`` False for a zone that is shown, not avoided."""

    exterior: Ring
    holes: tuple[Ring, ...] = ()
    name: str = ""
    floor: float | None = None
    top: float | None = None
    floor_reference: str = AMSL
    top_reference: str = AMSL
    kind: str = ""
    identifier: str = ""
    applicability: tuple[Applicability, ...] = ()
    avoid: bool = True


@dataclass(frozen=True)
class GeoCircle:
    """A no-fly vertical cylinder: centre (lat, lon), radius (m) and threat factor (0: no cost
    beyond being forbidden)."""

    center: LatLon
    radius: float
    factor: float = 0.0
    name: str = ""


@dataclass(frozen=True)
class Airspace:
    """What one airspace file holds: no-fly zones and circles and the inclusion areas (rings to
    stay inside; the flight area is their union), with the file it came from and the one-line
    warnings of a reader that read less than the file holds (a QGroundControl fence it skips)."""

    zones: tuple[GeoZone, ...]
    circles: tuple[GeoCircle, ...]
    inclusions: tuple[Ring, ...]
    source: str
    warnings: tuple[str, ...] = ()

    @property
    def inclusion(self) -> Ring | None:
        """The first inclusion area, or None."""
        return self.inclusions[0] if self.inclusions else None


class Bad(Exception):
    """A value is wrong; the code that knows where it sits adds that and the file name."""


@contextmanager
def within(prefix: str) -> Iterator[None]:
    """Prefix a Bad raised inside with where it happened (a part, a ring, a position)."""
    try:
        yield
    except Bad as bad:
        raise Bad(f"{prefix}: {bad}") from None


class Sink:
    """One file's zones, circles and inclusion area as they are read; its errors name the file."""

    def __init__(self, source: str) -> None:
        """An empty airspace read from ``source``."""
        self.source = source
        self.zones: list[GeoZone] = []
        self.circles: list[GeoCircle] = []
        self.inclusions: list[Ring] = []
        self.warnings: list[str] = []
        self.empty_allowed = False  # a reader that warned may return no airspace at all

    def fail(self, reason: str) -> UserError:
        """The one-line error 'FILE: reason'."""
        return UserError(f"{shorten(self.source)}: {reason}")

    @contextmanager
    def at(self, where: str) -> Iterator[None]:
        """Turn a Bad raised inside into 'FILE: where: reason'."""
        try:
            yield
        except Bad as bad:
            raise self.fail(f"{where}: {bad}") from None

    def add(self, item: GeoZone | GeoCircle) -> None:
        """Keep a zone or circle, at most MAX_ZONES of them (inclusion areas counted)."""
        if len(self.zones) + len(self.circles) + len(self.inclusions) >= MAX_ZONES:
            raise Bad(f"more than {MAX_ZONES} zones and circles in one file (the limit)")
        if isinstance(item, GeoZone):
            self.zones.append(item)
        else:
            self.circles.append(item)

    def include(self, ring: Ring) -> None:
        """Keep an inclusion area (within the MAX_ZONES of a file)."""
        if len(self.zones) + len(self.circles) + len(self.inclusions) >= MAX_ZONES:
            raise Bad(f"more than {MAX_ZONES} zones, circles and areas in one file (the limit)")
        self.inclusions.append(ring)

    def airspace(self) -> Airspace:
        """The Airspace read; an error when the file held none (unless a warning said why)."""
        if not (self.zones or self.circles or self.inclusions or self.empty_allowed):
            raise self.fail("no airspace in the file (no no-fly zone, circle or inclusion area)")
        return Airspace(tuple(self.zones), tuple(self.circles), tuple(self.inclusions),
                        self.source, tuple(self.warnings))


# --- values ---------------------------------------------------------------------------------

def shown(value: Any) -> str:
    """A value in a few words for a message (an array by its length, never its text)."""
    if isinstance(value, list):
        return f"an array of {len(value)} items"
    if isinstance(value, dict):
        return "an object"
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f"the string {shorten(repr(value), 60)}"
    return shorten(repr(value), 60)


def number(value: Any, what: str) -> float:
    """A JSON number as a finite float."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise Bad(f"{what} must be a number, got {shown(value)}")
    try:
        number = float(value)
    except OverflowError:
        raise Bad(f"{what} must be a finite number, got an integer of {value.bit_length()}"
                   f" bits") from None
    if not math.isfinite(number):
        raise Bad(f"{what} must be finite, got {number}")
    return number


def latlon(lat: float, lon: float, order: str) -> LatLon:
    """(lat, lon) when both are in range; ``order`` reminds the file's axis order."""
    if not -90.0 <= lat <= 90.0:
        raise Bad(f"latitude {lat:g} is outside [-90, 90] ({order})")
    if not -180.0 <= lon <= 180.0:
        raise Bad(f"longitude {lon:g} is outside [-180, 180] ({order})")
    return lat, lon


def ring(points: list[LatLon], ring_name: str) -> Ring:
    """A ring without repeated consecutive vertices or closing vertex, of >= 3 distinct ones.
    (A vertex is dropped when it equals the one before it, which equals the last kept; the
    comparisons run in map, not a Python loop: 100 000 vertices in rings of 25, 17 → 10 ms.)"""
    kept = list(points)
    if any(map(operator.eq, points[1:], points[:-1])):
        kept = [p for p, same in zip(points, [False, *map(operator.eq, points[1:], points[:-1])],
                                     strict=True) if not same]
    if len(kept) > 1 and kept[0] == kept[-1]:
        kept.pop()
    distinct = len(set(kept[:3]))
    if distinct < 3:  # (three distinct among the first three are enough)
        distinct = len(set(kept))
    if distinct < 3:
        raise Bad(f"{ring_name} has {distinct} distinct vertices (needs >= 3)")
    return tuple(kept)


def height(value: Any, what: str) -> float | None:
    """An optional floor or top (m)."""
    if value is None:
        return None
    height = number(value, what)
    if abs(height) > MAX_COORDINATE:
        raise Bad(f"{what} must be within ±{MAX_COORDINATE:g} m, got {height:g}")
    return height


def band(floor_value: Any, top_value: Any) -> tuple[float | None, float | None]:
    """A zone's floor and top, the floor below the top when both are given."""
    floor, top = height(floor_value, "floor"), height(top_value, "top")
    if floor is not None and top is not None and floor >= top:
        raise Bad(f"floor {floor:g} m must be below top {top:g} m")
    return floor, top


def radius(value: Any) -> float:
    """A circle's radius (m), in (0, MAX_ZONE_RADIUS]."""
    radius = number(value, "radius")
    if radius <= 0:
        raise Bad(f"radius must be > 0 m, got {radius:g}")
    if radius > MAX_ZONE_RADIUS:
        raise Bad(f"radius must be <= {MAX_ZONE_RADIUS:g} m (the limit), got {radius:g}")
    return radius


def factor(value: Any) -> float:
    """A circle's threat factor in [0, MAX_WEIGHT] (absent: 0)."""
    if value is None:
        return 0.0
    factor = number(value, "factor")
    if not 0.0 <= factor <= MAX_WEIGHT:
        raise Bad(f"factor must be in [0, {MAX_WEIGHT:g}], got {factor:g}")
    return factor


def zone_name(value: Any, default: str) -> str:
    """A zone name on one line (whitespace runs become one space); ``default`` when absent."""
    if value is None:
        return default
    if not isinstance(value, str):
        raise Bad(f"name must be a string, got {shown(value)}")
    name = " ".join(value.split())
    if len(name) > NAME_LENGTH:
        raise Bad(f"name has {len(name)} characters, over the limit of {NAME_LENGTH}")
    if any(ord(c) < 32 or ord(c) == 127 for c in name):
        raise Bad("name must not contain control characters")
    return name or default


def label(where: str, name: str) -> str:
    """'feature 3' or, for a named one, "feature 3 'Airport'"."""
    return where if name == where else f"{where} '{name}'"


def array(value: Any, what: str) -> list[Any]:
    """A JSON array."""
    if not isinstance(value, list):
        raise Bad(f"{what} must be an array, got {shown(value)}")
    return value


def json_document(sink: Sink, path: Path, what: str) -> Any:
    """The JSON document of a file (UTF-8, a byte-order mark allowed)."""
    text = read_text_file(path, what, MAX_AIRSPACE_BYTES, encoding="utf-8-sig")
    try:
        return json.loads(text, parse_int=long_int_as_float)
    except RecursionError:
        raise sink.fail("malformed JSON: nested too deeply") from None
    except ValueError as exc:  # JSONDecodeError, and integers beyond Python's digit limit
        raise sink.fail(f"malformed JSON: {shorten(exc, 200)}") from None


def long_int_as_float(digits: str) -> int | float:
    """A JSON integer; one beyond Python's int-string limit (4 300 digits) read as the float it
    rounds to (±inf), which the readers refuse naming the feature, instead of json's advice."""
    return int(digits) if len(digits) <= 4000 else float(digits)


def circle_ring(center: LatLon, radius: float) -> Ring:
    """The 64-gon inscribed in a circle, clockwise from north: its vertices lie at ``radius``
    from the centre in the centre's local map frame (uavplan.terrain.wgs84), which is the
    geodesic distance to a relative (radius / 6371 km)² / 6 (< 1e-6 up to 15 km)."""
    if abs(center[0]) == 90.0:
        raise Bad("an inclusion circle cannot be centred on a pole")
    theta = np.arange(CIRCLE_VERTICES) * (2.0 * np.pi / CIRCLE_VERTICES)
    lat, lon = LocalToGeodetic(center).latlon(radius * np.sin(theta), radius * np.cos(theta))
    return tuple(zip(lat.tolist(), lon.tolist(), strict=True))




def arc_step(radius_m: float) -> float:
    """The angle (rad) between the vertices standing for an arc of this radius: a polygon side
    tangent to the arc at its middle then strays at most ARC_ERROR outside it (and a chord at
    most that inside)."""
    return 2.0 * math.acos(1.0 / (1.0 + ARC_ERROR / radius_m))


def _earth_radius(center: LatLon) -> float:
    """The Gaussian radius of curvature √(M·N) of the WGS84 ellipsoid at a latitude (m)."""
    s2 = math.sin(math.radians(center[0])) ** 2
    return EQUATOR * math.sqrt(1.0 - E2) / (1.0 - E2 * s2)


def _planar(center: LatLon, distance: np.ndarray | float) -> np.ndarray:
    """The radius in the centre's local map frame (an orthographic view of the ground) of the
    circle at this geodesic distance: R·sin(d/R), shorter than d by d·(d/R)²/6 (3.7 m at
    96 km), so that arcs and circles keep their geodesic radius."""
    radius = _earth_radius(center)
    return radius * np.sin(np.asarray(distance, dtype=float) / radius)


def circle_polygon(center: LatLon, radius_m: float) -> Ring:
    """The polygon circumscribed about a circle of geodesic radius ``radius_m``, its sides
    tangent to it, at most ARC_ERROR outside it (MAX_ARC_VERTICES vertices at most: below 1 m up
    to 850 km), built in the centre's local map frame (uavplan.terrain.wgs84); it covers the
    circle, so a no-fly zone only grows."""
    if abs(center[0]) == 90.0:
        raise Bad("a circle cannot be centred on a pole")
    count = min(MAX_ARC_VERTICES, max(8, math.ceil(2.0 * math.pi / arc_step(radius_m))))
    step = 2.0 * math.pi / count
    bearings = (np.arange(count) + 0.5) * step
    reach = _planar(center, radius_m) / math.cos(step / 2.0)
    lat, lon = LocalToGeodetic(center).latlon(reach * np.sin(bearings), reach * np.cos(bearings))
    return tuple(zip(lat.tolist(), lon.tolist(), strict=True))


def polar(center: LatLon, point: LatLon) -> tuple[float, float]:
    """Geodesic distance (m, through the local frame's orthographic relation) and bearing (rad,
    clockwise from north) of a point from a centre."""
    x, y, _ = geodetic_to_local(np.array([point[0]]), np.array([point[1]]), np.zeros(1), center)
    radius = _earth_radius(center)
    planar = min(float(math.hypot(x[0], y[0])), radius)
    return radius * math.asin(planar / radius), float(math.atan2(x[0], y[0]))


def at_polar(center: LatLon, distance: float, bearing: float) -> LatLon:
    """The point at this geodesic distance (m) and bearing (rad) from a centre."""
    reach = float(_planar(center, distance))
    lat, lon = LocalToGeodetic(center).latlon(np.array([reach * math.sin(bearing)]),
                                              np.array([reach * math.cos(bearing)]))
    return float(lat[0]), float(lon[0])


def arc_vertices(center: LatLon, radii: tuple[float, float], bearing: float, sweep: float,
                 convex: bool) -> list[LatLon]:
    """The vertices between an arc's end points (not included): from ``bearing`` through
    ``sweep`` (rad, positive clockwise), the radius going linearly from radii[0] to radii[1].
    A convex arc (the zone on the centre's side) gets the corners of tangent sides, outside it;
    a concave one points on it, so that the polygon covers the zone either way."""
    if abs(center[0]) == 90.0:
        raise Bad("an arc cannot be centred on a pole")
    count = min(MAX_ARC_VERTICES, max(1, math.ceil(abs(sweep) / arc_step(max(radii)))))
    step = sweep / count
    if convex:
        t = (np.arange(count) + 0.5) / count
        reach = _planar(center, radii[0] + (radii[1] - radii[0]) * t) / math.cos(step / 2.0)
    else:
        t = np.arange(1, count) / count
        reach = _planar(center, radii[0] + (radii[1] - radii[0]) * t)
    bearings = bearing + sweep * t
    lat, lon = LocalToGeodetic(center).latlon(reach * np.sin(bearings), reach * np.cos(bearings))
    return list(zip(lat.tolist(), lon.tolist(), strict=True))
