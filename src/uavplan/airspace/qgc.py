"""QGroundControl .plan airspace: the geoFence's exclusion polygons and circles become zones and
no-fly circles, its inclusion polygons and circles the flight area (see docs/airspace.md).

Lenient where QGroundControl's loader (GeoFenceController::load) is: a geoFence without a
version, of version 1 or absent loads in QGroundControl as no fence, so it is read as none with
a one-line warning; a plan with an empty fence likewise.  Strict where it is: version 2 needs
both the ``polygons`` and ``circles`` arrays, a vertex or centre is exactly [latitude,
longitude] (JsonHelper::loadGeoCoordinate without altitude), an item needs its version and its
boolean ``inclusion``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..errors import shorten
from ..limits import MAX_ZONE_VERTICES
from .reader_base import (
    Bad,
    GeoCircle,
    GeoZone,
    LatLon,
    Ring,
    Sink,
    array,
    circle_ring,
    json_document,
    latlon,
    number,
    radius,
    ring,
    shown,
    within,
)

PLAN_ORDER = ".plan positions are [latitude, longitude]"
#: The versions QGroundControl writes: the plan 1, its geoFence 2, a fence polygon 1 (2 with
#: breach actions), a fence circle 1 (2 centred on home, 3 with breach actions).
PLAN_VERSIONS, FENCE_VERSIONS, POLYGON_VERSIONS, CIRCLE_VERSIONS = (1,), (2,), (1, 2), (1, 2, 3)
#: geoFence versions QGroundControl loads as no fence at all (absent counts as 1).
IGNORED_FENCE_VERSIONS = (1,)


def _version(value: Any, accepted: tuple[int, ...], what: str) -> None:
    """Nothing when ``value`` is one of the accepted versions; Bad otherwise."""
    if isinstance(value, bool) or not isinstance(value, int | float) or value not in accepted:
        raise Bad(f"{what} version {shown(value)} is not one uavplan reads (expected"
                  f" {' or '.join(map(str, accepted))})")


def read(sink: Sink, path: Path) -> None:
    """Exclusion polygons and circles and the inclusion areas of a plan's geoFence."""
    doc = json_document(sink, path, "QGroundControl plan")
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise sink.fail('not a QGroundControl plan (its fileType must be "Plan")')
    with sink.at("plan"):
        _version(doc.get("version"), PLAN_VERSIONS, "plan")
    fence = doc.get("geoFence")
    with sink.at("geoFence"):
        if fence is not None and not isinstance(fence, dict):
            raise Bad(f"must be an object with polygons and circles, got {shown(fence)}")
        version = None if fence is None else fence.get("version", 1)
        if fence is None or (not isinstance(version, bool) and version in IGNORED_FENCE_VERSIONS):
            why = "the plan has no geoFence" if fence is None else \
                f"geoFence version {shown(version)}, which QGroundControl ignores"
            _no_fence(sink, why)
            return
        _version(version, FENCE_VERSIONS, "geoFence")
        for key in ("polygons", "circles"):
            if key not in fence:
                raise Bad(f"has no '{key}' array (QGroundControl requires both polygons and"
                          f" circles in a version 2 fence)")
        polygons = array(fence["polygons"], "polygons")
        circles = array(fence["circles"], "circles")
    for k, item in enumerate(polygons, start=1):
        where = f"geoFence polygon {k}"
        with sink.at(where):
            inclusion, fence_ring = _plan_polygon(item)
            if inclusion:
                sink.include(fence_ring)
            else:
                sink.add(GeoZone(fence_ring, name=where))
    for k, item in enumerate(circles, start=1):
        where = f"geoFence circle {k}"
        with sink.at(where):
            inclusion, circle = _plan_circle(item, where)
            if inclusion:
                sink.include(circle_ring(circle.center, circle.radius))
            else:
                sink.add(circle)
    if not (polygons or circles):
        _no_fence(sink, "its geoFence is empty")


def _no_fence(sink: Sink, why: str) -> None:
    """Read a plan whose fence QGroundControl loads as none: no airspace, one warning."""
    sink.warnings.append(f"no fence read from {shorten(sink.source)}: {why}")
    sink.empty_allowed = True


def _plan_position(position: Any) -> LatLon:
    """(lat, lon) of a [lat, lon] coordinate: exactly two numbers, as QGroundControl reads a
    fence vertex or centre."""
    if not (isinstance(position, list) and len(position) == 2):
        raise Bad(f"must be [latitude, longitude] (two numbers, as QGroundControl reads a fence"
                  f" coordinate), got {shown(position)}")
    lat, lon = number(position[0], "latitude"), number(position[1], "longitude")
    return latlon(lat, lon, PLAN_ORDER)


def _inclusion(item: dict[str, Any]) -> bool:
    """A fence item's inclusion flag."""
    inclusion = item.get("inclusion")
    if not isinstance(inclusion, bool):
        raise Bad(f"inclusion must be true or false, got {shown(inclusion)}")
    return inclusion


def _plan_polygon(item: Any) -> tuple[bool, Ring]:
    """Whether a fence polygon is an inclusion, and its ring."""
    if not isinstance(item, dict):
        raise Bad(f"must be an object, got {shown(item)}")
    _version(item.get("version"), POLYGON_VERSIONS, "polygon")
    inclusion = _inclusion(item)
    vertices = array(item.get("polygon"), "polygon")
    if len(vertices) > MAX_ZONE_VERTICES:
        raise Bad(f"polygon has {len(vertices)} vertices, over the limit of"
                  f" {MAX_ZONE_VERTICES} a zone")
    points = []
    for m, position in enumerate(vertices, start=1):
        try:
            points.append(_plan_position(position))
        except Bad as bad:
            raise Bad(f"vertex {m}: {bad}") from None
    return inclusion, ring(points, "ring")


def _plan_circle(item: Any, name: str) -> tuple[bool, GeoCircle]:
    """Whether a fence circle is an inclusion, and the circle (factor 0)."""
    if not isinstance(item, dict):
        raise Bad(f"must be an object, got {shown(item)}")
    _version(item.get("version"), CIRCLE_VERSIONS, "circle")
    inclusion = _inclusion(item)
    if item.get("homeCentered") is True:
        raise Bad("is centred on the vehicle's home at flight time (homeCentered), which is"
                  " not known when planning: give the circle a fixed center")
    circle = item.get("circle")
    if not isinstance(circle, dict):
        raise Bad(f"circle must be an object with center and radius, got {shown(circle)}")
    with within("center"):
        center = _plan_position(circle.get("center"))
    return inclusion, GeoCircle(center, radius(circle.get("radius")), 0.0, name)
