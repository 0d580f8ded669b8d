"""Other flights' operational intents: ASTM F3548-21 Volume4D lists as UTM services exchange
them (see docs/airspace.md), read into plain volumes in WGS84 degrees, metres and POSIX
seconds; the scenario parser projects them and widens them by its intent margin.

A file holds one Volume4D, a list of them, an OperationalIntentDetails ``{"volumes": [...],
"off_nominal_volumes": [...], "priority": n}``, a PutOperationalIntentReferenceParameters'
``{"extents": [...]}``, or a list of details. Field names are those of the published
interface (astm-utm/Protocol, utm.yaml). Every problem is one UserError naming the file, the
intent and volume (counted from 1) and the field."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

from ..errors import UserError, shorten
from ..files import read_text_file
from ..limits import MAX_AIRSPACE_BYTES, MAX_ZONE_RADIUS, MAX_ZONE_VERTICES, MAX_ZONES

LatLon = tuple[float, float]
#: Length units of altitudes and radii: metres (the only one utm.yaml allows) and feet (FIXM).
UNITS = {"M": 1.0, "FT": 0.3048}


@dataclass(frozen=True)
class Volume4D:
    """One volume: a polygon (lat, lon) or a circle (centre, radius metres), an altitude band
    (metres above the WGS84 ellipsoid; None: unlimited) and a time window (POSIX seconds;
    None: unbounded)."""

    name: str
    polygon: tuple[LatLon, ...] = ()
    center: LatLon | None = None
    radius: float = 0.0
    lower: float | None = None
    upper: float | None = None
    start: float | None = None
    end: float | None = None


class _Bad(Exception):
    """A problem at a field, before the file and intent are prefixed."""


def rfc3339_seconds(text: Any, what: str = "time") -> float:
    """POSIX seconds of an RFC 3339 date-time with a time zone (UserError otherwise)."""
    if not isinstance(text, str):
        raise UserError(f"{what} must be an RFC 3339 string, got {shorten(repr(text), 60)}")
    try:
        value = datetime.fromisoformat(text.strip().replace("z", "Z"))
    except ValueError:
        raise UserError(f"{what}: {shorten(text, 60)!r} is not an RFC 3339 date-time"
                        f" (e.g. 2026-12-24T09:00:00Z)") from None
    if value.tzinfo is None:
        raise UserError(f"{what}: {shorten(text, 60)!r} has no time zone (add Z for UTC)")
    return value.timestamp()


def read_intents(path: str | Path) -> tuple[Volume4D, ...]:
    """Every volume (nominal and off-nominal) of an intents file."""
    path = Path(path)
    text = read_text_file(path, "intents file", MAX_AIRSPACE_BYTES, encoding="utf-8-sig")
    where = shorten(str(path))
    try:
        data = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise UserError(f"{where}: malformed JSON: {shorten(exc, 200)}") from None
    intents = data if isinstance(data, list) and data and all(
        isinstance(d, dict) and "volume" not in d for d in data) else [data]
    out: list[Volume4D] = []
    for i, intent in enumerate(intents, 1):
        label = f"intent {i}" if len(intents) > 1 else "intent"
        for j, (field, volume) in enumerate(_volumes(intent, where, label), 1):
            name = f"{where}: {label} volume {j}"
            try:
                out.append(_volume(volume, name))
            except (_Bad, UserError) as exc:
                raise UserError(f"{name} ({field}): {exc}") from None
        if len(out) > MAX_ZONES:
            raise UserError(f"{where}: more than {MAX_ZONES} volumes")
    if not out:
        raise UserError(f"{where}: no volumes")
    return tuple(out)


def _volumes(intent: Any, where: str, label: str) -> list[tuple[str, Any]]:
    """(field, Volume4D) pairs of one intent: a bare volume, a list, details or extents."""
    if isinstance(intent, list):
        return [("volumes", v) for v in intent]
    if not isinstance(intent, dict):
        raise UserError(f"{where}: {label}: must be a Volume4D, a list of them or an"
                        f" OperationalIntentDetails object, got {type(intent).__name__}")
    if "volume" in intent:
        return [("volume", intent)]
    fields = [f for f in ("volumes", "off_nominal_volumes", "extents") if f in intent]
    if not fields:
        raise UserError(f"{where}: {label}: no 'volumes', 'off_nominal_volumes', 'extents' or"
                        f" 'volume' field (an F3548 Volume4D list or OperationalIntentDetails)")
    if "priority" in intent and (isinstance(intent["priority"], bool)
                                 or not isinstance(intent["priority"], int)):
        raise UserError(f"{where}: {label}: priority must be an integer")
    out = []
    for f in fields:
        if not isinstance(intent[f], list):
            raise UserError(f"{where}: {label}: {f} must be an array of Volume4D")
        out += [(f, v) for v in intent[f]]
    return out


def _volume(item: Any, name: str) -> Volume4D:
    """One Volume4D."""
    if not isinstance(item, dict):
        raise _Bad("must be an object with 'volume'")
    volume = item.get("volume")
    if not isinstance(volume, dict):
        raise _Bad("volume: missing or not an object (a Volume3D)")
    has_polygon = volume.get("outline_polygon") is not None
    has_circle = volume.get("outline_circle") is not None
    if has_polygon == has_circle:
        raise _Bad("volume: exactly one of outline_polygon and outline_circle must be given")
    lower = _altitude(volume.get("altitude_lower"), "volume.altitude_lower")
    upper = _altitude(volume.get("altitude_upper"), "volume.altitude_upper")
    if lower is not None and upper is not None and not lower < upper:
        raise _Bad(f"volume.altitude_upper ({upper:g} m) must be above altitude_lower"
                   f" ({lower:g} m)")
    start = _time(item.get("time_start"), "time_start")
    end = _time(item.get("time_end"), "time_end")
    if start is not None and end is not None and not start < end:
        raise _Bad("time_end must be after time_start")
    if has_polygon:
        polygon = _polygon(volume["outline_polygon"])
        return Volume4D(name, polygon=polygon, lower=lower, upper=upper, start=start, end=end)
    center, radius = _circle(volume["outline_circle"])
    return Volume4D(name, center=center, radius=radius, lower=lower, upper=upper,
                    start=start, end=end)


def _number(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
            float(value)):
        raise _Bad(f"{what} must be a finite number, got {shorten(repr(value), 60)}")
    return float(value)


def _point(value: Any, what: str) -> LatLon:
    """A LatLngPoint {lat, lng}."""
    if not isinstance(value, dict) or "lat" not in value or "lng" not in value:
        raise _Bad(f"{what} must be {{\"lat\": ..., \"lng\": ...}}, got"
                   f" {shorten(repr(value), 60)}")
    lat, lng = _number(value["lat"], f"{what}.lat"), _number(value["lng"], f"{what}.lng")
    if not (-90 <= lat <= 90 and -180 <= lng <= 180):
        raise _Bad(f"{what}: ({lat:g}, {lng:g}) is outside lat [-90, 90], lng [-180, 180]")
    return lat, lng


def _polygon(value: Any) -> tuple[LatLon, ...]:
    vertices = value.get("vertices") if isinstance(value, dict) else None
    if not isinstance(vertices, list) or len(vertices) < 3:
        raise _Bad("volume.outline_polygon.vertices must be an array of >= 3 points")
    if len(vertices) > MAX_ZONE_VERTICES:
        raise _Bad(f"volume.outline_polygon: over {MAX_ZONE_VERTICES} vertices")
    points = [_point(v, f"volume.outline_polygon.vertices[{k}]") for k, v in enumerate(vertices)]
    if len(points) > 3 and points[0] == points[-1]:
        points = points[:-1]
    if len(set(points)) < 3:
        raise _Bad("volume.outline_polygon needs >= 3 distinct vertices")
    return tuple(points)


def _length(value: Any, what: str) -> float:
    """A {value, units} length in metres."""
    if not isinstance(value, dict) or "value" not in value:
        raise _Bad(f"{what} must be {{\"value\": ..., \"units\": \"M\"}}")
    units = value.get("units", "M")
    if units not in UNITS:
        raise _Bad(f"{what}.units must be one of {', '.join(UNITS)}, got {units!r}")
    return _number(value["value"], f"{what}.value") * UNITS[units]


def _circle(value: Any) -> tuple[LatLon, float]:
    if not isinstance(value, dict):
        raise _Bad("volume.outline_circle must be an object {center, radius}")
    center = _point(value.get("center"), "volume.outline_circle.center")
    radius = _length(value.get("radius"), "volume.outline_circle.radius")
    if not 0 < radius <= MAX_ZONE_RADIUS:
        raise _Bad(f"volume.outline_circle.radius must be in (0, {MAX_ZONE_RADIUS:g}] m, got"
                   f" {radius:g}")
    return center, radius


def _altitude(value: Any, what: str) -> float | None:
    """An Altitude {value, reference: W84, units} in metres (None when absent)."""
    if value is None:
        return None
    height = _length(value, what)
    reference = value.get("reference", "W84")
    if reference != "W84":
        raise _Bad(f"{what}.reference must be 'W84' (the WGS84 ellipsoid), got {reference!r}")
    return height


def _time(value: Any, what: str) -> float | None:
    """A Time {value: RFC 3339, format: RFC3339} in POSIX seconds (None when absent)."""
    if value is None:
        return None
    if not isinstance(value, dict) or "value" not in value:
        raise _Bad(f"{what} must be {{\"value\": \"...Z\", \"format\": \"RFC3339\"}}")
    if value.get("format", "RFC3339") != "RFC3339":
        raise _Bad(f"{what}.format must be 'RFC3339', got {value.get('format')!r}")
    try:
        return rfc3339_seconds(value["value"], f"{what}.value")
    except UserError as exc:
        raise _Bad(str(exc)) from None
