"""KML 2.2 of a planned path (absolute altitudes, for Google Earth) and its threats; the
document's description says whether the path is feasible and its altitude frame."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from ..files import write_atomic
from .common import geo_path, threat_rings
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


def kml_document(route: Route) -> ET.ElementTree:
    """KML tree: one LineString (altitudeMode absolute: metres AMSL) and one polygon per threat."""
    g = geo_path(route)
    name = route.name if route.feasible else f"{route.name} (INFEASIBLE)"
    root = ET.Element(f"{{{KML_NS}}}kml")
    doc = _sub(root, "Document")
    _sub(doc, "name", name)
    _sub(doc, "description", f"{route.status()}. Altitudes: {route.altitudes('AMSL')}.")
    _style(doc, "path", "ff00a5ff", "3", None)
    _style(doc, "threat", "ff0000ff", "2", "550000ff")
    pm = _sub(doc, "Placemark")
    _sub(pm, "name", name)
    _sub(pm, "styleUrl", "#path")
    ls = _sub(pm, "LineString")
    _sub(ls, "altitudeMode", "absolute")
    _sub(ls, "coordinates", " ".join(f"{a!r},{b!r},{c!r}" for a, b, c in
                                     zip(g.lon.tolist(), g.lat.tolist(), g.alt.tolist(),
                                         strict=True)))
    for k, (lat, lon) in enumerate(threat_rings(route.threats, route.origin), start=1):
        tp = _sub(doc, "Placemark")
        _sub(tp, "name", f"threat {k}")
        _sub(tp, "styleUrl", "#threat")
        ring = _sub(_sub(_sub(tp, "Polygon"), "outerBoundaryIs"), "LinearRing")
        _sub(ring, "coordinates", " ".join(f"{a!r},{b!r}" for a, b in
                                           zip(lon.tolist(), lat.tolist(), strict=True)))
    ET.register_namespace("", KML_NS)
    tree = ET.ElementTree(root)
    ET.indent(tree)
    return tree


def write_kml(path: str | Path, route: Route, options: object = None) -> Path:
    """Write a route's path and threats as a KML 2.2 document; returns the path."""
    p = Path(path)
    write_atomic(p, ET.tostring(kml_document(route).getroot(), encoding="UTF-8",
                                xml_declaration=True))
    return p
