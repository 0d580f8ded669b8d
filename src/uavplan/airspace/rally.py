"""Rally points of a QGroundControl .plan: its ``rallyPoints`` object, read as QGC's
RallyPointController loads it — ``{"points": [[lat, lon, alt], …], "version": 2}``, both keys
required, every point a [latitude, longitude, altitude] triple (altitude metres above home,
the frame QGC uploads rally points in). QGC skips version-1 rally data without a word; uavplan
refuses it (and any other version) rather than drop points silently. A plan without a
``rallyPoints`` object has none. Whether the plan's geoFence holds anything is said too: a plan
of rally points alone is no airspace file, and is read for its rally points only."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import UserError, shorten
from ..files import read_text_file
from ..limits import MAX_AIRSPACE_BYTES, MAX_THREATS

#: The rally-point version QGroundControl writes and reads.
RALLY_VERSION = 2

#: A rally point as (latitude, longitude) degrees and metres above home.
GeoRally = tuple[float, float, float]


@dataclass(frozen=True)
class PlanRally:
    """A plan's rally points, and whether its geoFence holds any polygon or circle (or is not
    one uavplan can judge here: the airspace reader then says what is wrong with it)."""

    points: tuple[GeoRally, ...]
    fenced: bool


def read_rally_points(path: str | Path) -> PlanRally:
    """The rally points of a QGroundControl .plan (UserError naming the file and the point)."""
    where = shorten(str(path))
    text = read_text_file(path, "QGroundControl plan", MAX_AIRSPACE_BYTES, encoding="utf-8-sig")
    try:
        doc = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise UserError(f"{where}: malformed JSON: {shorten(exc, 200)}") from None
    fence = doc.get("geoFence") if isinstance(doc, dict) else None
    fenced = not isinstance(fence, dict) or any(fence.get(k) != [] for k in ("polygons",
                                                                               "circles"))
    rally = doc.get("rallyPoints") if isinstance(doc, dict) else None
    if rally is None:
        return PlanRally((), fenced)
    if not isinstance(rally, dict) or not isinstance(rally.get("points"), list):
        raise UserError(f"{where}: rallyPoints must be an object with a points array")
    version = rally.get("version")
    if isinstance(version, bool) or version != RALLY_VERSION:
        raise UserError(f"{where}: rallyPoints version {shorten(repr(version), 40)} is not one"
                        f" uavplan reads (expected {RALLY_VERSION})")
    points = rally["points"]
    if len(points) > MAX_THREATS:
        raise UserError(f"{where}: {len(points)} rally points is over the limit of"
                        f" {MAX_THREATS}")
    return PlanRally(tuple(_point(p, f"{where}: rally point {k}")
                           for k, p in enumerate(points, start=1)), fenced)


def _point(value: Any, where: str) -> GeoRally:
    """One [latitude, longitude, altitude] triple, checked."""
    if not (isinstance(value, list) and len(value) == 3 and all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in value)):
        raise UserError(f"{where}: must be [latitude, longitude, altitude], got"
                        f" {shorten(repr(value), 60)}")
    lat, lon, alt = (float(v) for v in value)
    if not all(math.isfinite(v) for v in (lat, lon, alt)):
        raise UserError(f"{where}: values must be finite, got {shorten(repr(value), 60)}")
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise UserError(f"{where}: ({lat:g}, {lon:g}) is no [latitude, longitude] in degrees")
    return lat, lon, alt
