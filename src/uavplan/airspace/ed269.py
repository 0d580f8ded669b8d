"""EUROCAE ED-269 UAS geographical zones (a .json told from GeoJSON by its content; see
docs/airspace.md): each volume of a zone (``geometry[]``: a Polygon or Circle
``horizontalProjection`` with ``lowerLimit``/``upperLimit`` in ``uomDimensions`` M or FT above
AGL, AMSL or WGS84) becomes a zone with the feature's identifier, restriction and
applicability.  PROHIBITED, REQ_AUTHORISATION and CONDITIONAL zones are avoided (the scenario's
``authorisations`` lift the last two, and PROHIBITED too, by identifier); NO_RESTRICTION zones
are shown, not avoided.  Circles become polygons that cover them (ARC_ERROR).
"""

from __future__ import annotations

from typing import Any

from ..errors import shorten
from ..limits import MAX_COORDINATE, MAX_ZONE_RADIUS
from .geojson import lonlat_position, polygon_rings
from .reader_base import (
    AGL,
    AMSL,
    Bad,
    GeoZone,
    Sink,
    array,
    circle_polygon,
    label,
    number,
    shown,
    within,
    zone_name,
)
from .types import Applicability, DailyPeriod

#: Restrictions and whether a zone of each is avoided (unless authorised).
RESTRICTIONS = {"PROHIBITED": True, "REQ_AUTHORISATION": True, "CONDITIONAL": True,
                "NO_RESTRICTION": False}
#: Spellings read as the ED-269 ones (ED-318 and some national feeds write "AUTHORIZATION").
RESTRICTION_ALIASES = {"REQ_AUTHORIZATION": "REQ_AUTHORISATION"}
UNITS = {"M": 1.0, "FT": 0.3048}
#: WGS84 (ellipsoidal) limits are read as AMSL widened by this much (m), more than the geoid's
#: largest separation from the ellipsoid (about 106 m), so the zone only grows.
GEOID_MARGIN = 110.0
REFERENCES = ("AGL", "AMSL", "WGS84")
DAYS = ("MON", "TUE", "WED", "THU", "FRI", "SAT", "SUN", "ANY")
#: Longest identifier and date-time text kept (characters).
TEXT_LENGTH = 200


def is_ed269(doc: Any) -> bool:
    """True for an ED-269 document: an object with a ``UASZoneList``, or a ``features`` array
    (not a GeoJSON FeatureCollection) whose first zone has a ``geometry`` array or a
    ``restriction``."""
    if not isinstance(doc, dict):
        return False
    if isinstance(doc.get("UASZoneList"), list):
        return True
    features = doc.get("features")
    if doc.get("type") == "FeatureCollection" or not isinstance(features, list) or not features:
        return False
    first = features[0]
    return isinstance(first, dict) and (isinstance(first.get("geometry"), list)
                                        or "restriction" in first)


def read_document(sink: Sink, doc: dict[str, Any]) -> None:
    """The zones of an ED-269 document."""
    key = "UASZoneList" if isinstance(doc.get("UASZoneList"), list) else "features"
    for i, feature in enumerate(doc[key], start=1):
        where = f"zone {i}"
        with sink.at(where):
            if not isinstance(feature, dict):
                raise Bad(f"must be an object (a UASZoneVersion), got {shown(feature)}")
            identifier = _text(feature.get("identifier"), "identifier")
            name = zone_name(feature.get("name"), identifier or where)
        with sink.at(label(where, name)):
            restriction = _restriction(feature.get("restriction"))
            applicability = tuple(_applicability(a, k) for k, a in enumerate(
                array(feature.get("applicability", []) or [], "applicability"), start=1))
            volumes = array(feature.get("geometry"), "geometry")
            if not volumes:
                raise Bad("geometry has no volumes")
            for k, volume in enumerate(volumes, start=1):
                with within(f"geometry {k}") if len(volumes) > 1 else within("geometry"):
                    zone = _volume(volume, name, identifier, restriction, applicability)
                sink.add(zone)


def _text(value: Any, what: str) -> str:
    """An optional short string ("" when absent)."""
    if value is None:
        return ""
    if not isinstance(value, str):
        raise Bad(f"{what} must be a string, got {shown(value)}")
    text = " ".join(value.split())
    if len(text) > TEXT_LENGTH or any(ord(c) < 32 for c in text):
        raise Bad(f"{what} must be a line of at most {TEXT_LENGTH} characters")
    return text


def _restriction(value: Any) -> str:
    """The zone's restriction, one of RESTRICTIONS."""
    restriction = RESTRICTION_ALIASES.get(value, value) if isinstance(value, str) else value
    if restriction not in RESTRICTIONS:
        raise Bad(f"restriction must be one of {', '.join(RESTRICTIONS)}, got {shown(value)}")
    return restriction


def _applicability(item: Any, k: int) -> Applicability:
    """One applicability item: permanent, or dates and daily periods (kept as written)."""
    with within(f"applicability {k}"):
        if not isinstance(item, dict):
            raise Bad(f"must be an object, got {shown(item)}")
        permanent = item.get("permanent", "NO")
        if permanent not in ("YES", "NO"):
            raise Bad(f"permanent must be YES or NO, got {shown(permanent)}")
        periods = [_period(p) for p in array(item.get("schedule", item.get("dailyPeriod"))
                                             or [], "schedule")]
        return Applicability(permanent == "YES",
                             _text(item.get("startDateTime"), "startDateTime") or None,
                             _text(item.get("endDateTime"), "endDateTime") or None,
                             tuple(p for p in periods if p != DailyPeriod(())))


def _period(item: Any) -> DailyPeriod:
    """A daily period: days of the week and a start and end time of day."""
    if not isinstance(item, dict):
        raise Bad(f"a schedule item must be an object, got {shown(item)}")
    days = array(item.get("day", []) or [], "day")
    for day in days:
        if day not in DAYS:
            raise Bad(f"day must be one of {', '.join(DAYS)}, got {shown(day)}")
    return DailyPeriod(tuple(days), _text(item.get("startTime"), "startTime") or None,
                       _text(item.get("endTime"), "endTime") or None)


def _limit(value: Any, unit: float, what: str) -> float | None:
    """A limit as metres (None: absent, null or UNL); numbers may be written as strings."""
    if value is None or value == "UNL":
        return None
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            raise Bad(f"{what} must be a number, got {shown(value)}") from None
    metres = number(value, what) * unit
    if abs(metres) > MAX_COORDINATE:
        raise Bad(f"{what} must be within ±{MAX_COORDINATE:g} m, got {metres:g}")
    return metres


def _reference(value: Any, what: str) -> str:
    """A vertical reference, AGL, AMSL or WGS84 (absent: AMSL when a limit is given)."""
    if value is None:
        return "AMSL"
    if value not in REFERENCES:
        raise Bad(f"{what} must be one of {', '.join(REFERENCES)}, got {shown(value)}")
    return value


def _volume(volume: Any, name: str, identifier: str, restriction: str,
            applicability: tuple[Applicability, ...]) -> GeoZone:
    """One UASZoneAirspaceVolume as a zone."""
    if not isinstance(volume, dict):
        raise Bad(f"must be an object, got {shown(volume)}")
    unit_name = volume.get("uomDimensions")
    if unit_name not in UNITS:
        raise Bad(f"uomDimensions must be M or FT, got {shown(unit_name)}")
    unit = UNITS[unit_name]
    floor = _limit(volume.get("lowerLimit"), unit, "lowerLimit")
    top = _limit(volume.get("upperLimit"), unit, "upperLimit")
    floor_ref = _reference(volume.get("lowerVerticalReference"), "lowerVerticalReference")
    top_ref = _reference(volume.get("upperVerticalReference"), "upperVerticalReference")
    if floor_ref == "WGS84" and floor is not None:
        floor -= GEOID_MARGIN
    if top_ref == "WGS84" and top is not None:
        top += GEOID_MARGIN
    floor_ref, top_ref = (AGL if r == "AGL" else AMSL for r in (floor_ref, top_ref))
    if floor is not None and floor_ref == AGL and floor <= 0.0:
        floor = None  # from the ground
    if floor is not None and top is not None and floor_ref == top_ref and floor >= top:
        raise Bad(f"lowerLimit {floor:g} m must be below upperLimit {top:g} m")
    exterior, holes = _projection(volume.get("horizontalProjection"), unit)
    return GeoZone(exterior, holes, name, floor, top, floor_ref, top_ref, restriction,
                   identifier, applicability, RESTRICTIONS[restriction])


def _projection(projection: Any, unit: float) -> tuple[Any, tuple[Any, ...]]:
    """The rings of a Polygon or Circle horizontal projection ([lon, lat] positions)."""
    if not isinstance(projection, dict):
        raise Bad(f"horizontalProjection must be an object, got {shown(projection)}")
    kind = projection.get("type")
    if kind == "Circle":
        with within("horizontalProjection center"):
            center = lonlat_position(projection.get("center"))
        radius_m = number(projection.get("radius"), "horizontalProjection radius") * unit
        if not 0.0 < radius_m <= MAX_ZONE_RADIUS:
            raise Bad(f"horizontalProjection radius must be in (0, {MAX_ZONE_RADIUS:g}] m, got"
                      f" {radius_m:g}")
        return circle_polygon(center, radius_m), ()
    if kind != "Polygon":
        raise Bad(f"horizontalProjection type must be Polygon or Circle, got"
                  f" {shorten(shown(kind), 40)}")
    return polygon_rings(projection.get("coordinates"), "horizontalProjection Polygon",
                         "horizontalProjection coordinates")
