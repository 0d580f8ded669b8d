"""What every mission format shares: geodetic waypoints, threat and zone outlines, rounded
alike."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import UserError
from ..model.scenario import Ring, Zone
from ..terrain.wgs84 import Origin, local_to_geodetic
from .options import Route, ThreatSpec

#: Decimal places for latitude / longitude in every file (1e-7° ≈ 1.1 cm), as QGC writes them.
LATLON_DECIMALS = 7
#: Decimal places for altitudes (millimetres).
ALT_DECIMALS = 3


@dataclass(frozen=True)
class GeoPath:
    """Waypoints as rounded WGS84 latitude, longitude (degrees) and altitude AMSL (metres)."""

    lat: np.ndarray
    lon: np.ndarray
    alt: np.ndarray


def geo_path(route: Route) -> GeoPath:
    """A route's local (x east, y north, z AMSL) points → rounded latitude, longitude, altitude."""
    p = route.points
    lat, lon, alt = local_to_geodetic(p[:, 0], p[:, 1], p[:, 2], route.origin)
    finite_or_refuse("the path", lat, lon, alt)
    return GeoPath(np.round(lat, LATLON_DECIMALS), np.round(lon, LATLON_DECIMALS),
                   np.round(alt, ALT_DECIMALS))


def threat_rings(threats: Sequence[ThreatSpec], origin: Origin, vertices: int = 72
                 ) -> list[tuple[np.ndarray, np.ndarray]]:
    """Each threat's horizontal circle as a closed counter-clockwise (lat, lon) ring.

    The ring's vertices lie on the circle, so the polygon is slightly inside it (by
    r·(1 − cos(π/vertices)), 0.1 % of r at 72 vertices); a sphere shows its footprint.
    """
    angles = np.linspace(0.0, 2.0 * np.pi, vertices + 1)
    rings = []
    for centre, radius in threats:
        cx, cy = float(centre[0]), float(centre[1])
        x, y = cx + radius * np.cos(angles), cy + radius * np.sin(angles)
        lat, lon, _ = local_to_geodetic(x, y, 0.0, origin)
        finite_or_refuse("a threat's circle", lat, lon)
        lat, lon = np.round(lat, LATLON_DECIMALS), np.round(lon, LATLON_DECIMALS)
        lat[-1], lon[-1] = lat[0], lon[0]  # closed exactly
        rings.append((lat, lon))
    return rings


def latlon_ring(ring: Ring | np.ndarray, origin: Origin) -> tuple[np.ndarray, np.ndarray]:
    """A local (x, y) ring as a closed, rounded (lat, lon) ring (the first vertex repeated last),
    its orientation kept (x east and y north turn as longitude and latitude do)."""
    return latlon_rings([ring], origin)[0]


def latlon_rings(rings: Sequence[Ring | np.ndarray], origin: Origin
                 ) -> list[tuple[np.ndarray, np.ndarray]]:
    """latlon_ring of each ring, all converted in one call (the same element-wise arithmetic,
    so the same numbers; near-1000's fence of 979 zones: 118 → 19 ms)."""
    local = [np.asarray(ring, dtype=float).reshape(-1, 2) for ring in rings]
    if not local:
        return []
    r = np.concatenate(local)
    lat, lon, _ = local_to_geodetic(r[:, 0], r[:, 1], 0.0, origin)
    finite_or_refuse("a polygon", lat, lon)
    lat, lon = np.round(lat, LATLON_DECIMALS), np.round(lon, LATLON_DECIMALS)
    ends = np.cumsum([len(ring) for ring in local])[:-1]
    return [(np.append(a, a[0]), np.append(b, b[0]))
            for a, b in zip(np.split(lat, ends), np.split(lon, ends), strict=True)]


def finite_or_refuse(what: str, *values: np.ndarray) -> None:
    """UserError when a coordinate to be written is not finite: no file ever holds NaN,
    infinity or a stand-in such as 0, 0."""
    if not all(bool(np.all(np.isfinite(v))) for v in values):
        raise UserError(f"mission export: {what} has a coordinate that is not finite; no file"
                        f" written")


def zone_name(zone: Zone, k: int) -> str:
    """A zone's name, or "zone K" (1-based) when it has none."""
    return zone.name or f"zone {k}"


def zone_rings(zones: Sequence[Zone], origin: Origin
               ) -> list[list[tuple[np.ndarray, np.ndarray]]]:
    """Each zone's rings as closed (lat, lon) rings: the exterior (counter-clockwise) first,
    then its holes (clockwise), as RFC 7946 orders and orients them."""
    rings = iter(latlon_rings([r for z in zones for r in (z.polygon, *z.holes)], origin))
    return [[next(rings) for _ in range(1 + len(z.holes))] for z in zones]
