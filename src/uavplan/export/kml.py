"""KML 2.2 of a planned path (absolute altitudes, for Google Earth), its threats, its no-fly
zones (with their holes) and its flight-area polygon; the document's description says whether
the path is feasible and its altitude frame. Each zone's and the area's ExtendedData carry
``kind`` ("no-fly zone" / "flight area") and a zone's ``floor`` and ``top`` (metres, empty when
unlimited). A plan with a departure gives the path a TimeSpan (departure to arrival) and its
ExtendedData the schedule: ``times_s``, ``waits_s`` (space-separated seconds per point),
``speed_m_s`` (empty when static airspace leaves it free) and ``times`` (RFC 3339 UTC)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from ..files import write_atomic
from .common import geo_path, latlon_ring, threat_rings, zone_name, zone_rings
from .options import Route

KML_NS = "http://www.opengis.net/kml/2.2"


def _sub(parent: ET.Element, tag: str, text: str | None = None) -> ET.Element:
    """A child element in the KML namespace, with optional text."""
    el = ET.SubElement(parent, f"{{{KML_NS}}}{tag}")
    if text is not None:
        el.text = text
    return el


def _style(doc: ET.Element, ident: str, line: str, width: str, fill: str | None) -> None:
    """A shared style: line colour/width and an optional polygon fill (aabbggrr)."""
    st = _sub(doc, "Style")
    st.set("id", ident)
    ls = _sub(st, "LineStyle")
    _sub(ls, "color", line)
    _sub(ls, "width", width)
    if fill is not None:
        _sub(_sub(st, "PolyStyle"), "color", fill)


def _ring_text(lat: np.ndarray, lon: np.ndarray) -> str:
    """A closed (lat, lon) ring as KML "lon,lat" coordinates."""
    return " ".join(f"{a!r},{b!r}" for a, b in zip(lon.tolist(), lat.tolist(), strict=True))


def _polygon_placemark(doc: ET.Element, name: str, style: str,
                       rings: list[tuple[np.ndarray, np.ndarray]],
                       data: dict[str, str] | None = None) -> None:
    """A placemark of one polygon (exterior first, then holes) with optional ExtendedData."""
    pm = _sub(doc, "Placemark")
    _sub(pm, "name", name)
    _sub(pm, "styleUrl", f"#{style}")
    if data:
        ext = _sub(pm, "ExtendedData")
        for key, value in data.items():
            d = _sub(ext, "Data")
            d.set("name", key)
            _sub(d, "value", value)
    poly = _sub(pm, "Polygon")
    for k, (lat, lon) in enumerate(rings):
        boundary = _sub(poly, "outerBoundaryIs" if k == 0 else "innerBoundaryIs")
        _sub(_sub(boundary, "LinearRing"), "coordinates", _ring_text(lat, lon))


def _metres(value: float | None) -> str:
    """A floor or top as KML data text: its metres, empty when unlimited."""
    return "" if value is None else repr(float(value))


def _clock(route: Route) -> list[str] | None:
    """The time each point is flown as RFC 3339 UTC text (None without a departure)."""
    if route.times is None or route.departure is None:
        return None
    return [datetime.fromtimestamp(route.departure + float(t), UTC).isoformat(
        timespec="milliseconds").replace("+00:00", "Z") for t in route.times]


def kml_document(route: Route, plan_sha256: str | None = None) -> ET.ElementTree:
    """KML tree: one LineString (altitudeMode absolute: metres AMSL), one polygon per threat,
    per zone, and the area polygon (and the plan.json it belongs to, as ExtendedData)."""
    g = geo_path(route)
    name = route.name if route.feasible else f"{route.name} (INFEASIBLE)"
    root = ET.Element(f"{{{KML_NS}}}kml")
    doc = _sub(root, "Document")
    _sub(doc, "name", name)
    _sub(doc, "description", f"{route.status()}. Altitudes: {route.altitudes('AMSL')}.")
    _style(doc, "path", "ff00a5ff", "3", None)
    _style(doc, "threat", "ff0000ff", "2", "550000ff")
    _style(doc, "zone", "ff0000c0", "2", "400000c0")
    _style(doc, "area", "ff00c000", "2", "0000c000")
    if plan_sha256 is not None:  # after the styles: KML 2.2's element order
        data = _sub(_sub(doc, "ExtendedData"), "Data")
        data.set("name", "plan_sha256")
        _sub(data, "value", plan_sha256)
    pm = _sub(doc, "Placemark")
    _sub(pm, "name", name)
    schedule = route.schedule()
    clock = _clock(route)
    if clock is not None:  # the flight's time span, for Google Earth's time slider
        span = _sub(pm, "TimeSpan")
        _sub(span, "begin", clock[0])
        _sub(span, "end", clock[-1])
    _sub(pm, "styleUrl", "#path")
    if schedule is not None:
        ext = _sub(pm, "ExtendedData")
        values = {"times_s": " ".join(map(repr, schedule["times_s"])),
                  "waits_s": " ".join(map(repr, schedule["waits_s"])),
                  "speed_m_s": "" if schedule["speed_m_s"] is None
                  else repr(schedule["speed_m_s"])}
        if clock is not None:
            values["times"] = " ".join(clock)
        for key, value in values.items():
            d = _sub(ext, "Data")
            d.set("name", key)
            _sub(d, "value", value)
    ls = _sub(pm, "LineString")
    _sub(ls, "altitudeMode", "absolute")
    _sub(ls, "coordinates", " ".join(f"{a!r},{b!r},{c!r}" for a, b, c in
                                     zip(g.lon.tolist(), g.lat.tolist(), g.alt.tolist(),
                                         strict=True)))
    for k, ring in enumerate(threat_rings(route.threats, route.origin), start=1):
        _polygon_placemark(doc, f"threat {k}", "threat", [ring])
    for k, (zone, rings) in enumerate(zip(route.zones, zone_rings(route.zones, route.origin),
                                          strict=True), start=1):
        _polygon_placemark(doc, zone_name(zone, k), "zone", rings,
                           {"kind": "no-fly zone", "floor": _metres(zone.floor),
                            "top": _metres(zone.top)})
    if route.area is not None:
        _polygon_placemark(doc, "flight area", "area", [latlon_ring(route.area, route.origin)],
                           {"kind": "flight area"})
    ET.register_namespace("", KML_NS)
    tree = ET.ElementTree(root)
    ET.indent(tree)
    return tree


def write_kml(path: str | Path, route: Route, options: object = None) -> Path:
    """Write a route's path, threats, zones and area as a KML 2.2 document; returns the
    path."""
    p = Path(path)
    tree = kml_document(route, getattr(options, "plan_sha256", None))
    write_atomic(p, ET.tostring(tree.getroot(), encoding="UTF-8",
                                xml_declaration=True))
    return p
