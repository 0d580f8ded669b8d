"""The plan's own operational intent: an ASTM F3548-21 OperationalIntentDetails (intent.json)
whose few Volume4Ds cover the flown path with its buffers (see docs/outputs.md).

The path is cut into ``intent_volumes`` stretches of equal flight time; a stretch's volume is
the convex hull of polygons circumscribing the buffer circle around each of its points (so it
holds every point of its segments with the horizontal buffer), from its lowest to its highest
altitude ± the vertical buffer, over the time it is flown ± the time buffer.
Conservative by construction (tests/test_intent_export.py checks it by dense sampling).
"""

from __future__ import annotations

import json
import math
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import UserError
from ..files import write_atomic
from ..terrain.wgs84 import local_to_geodetic
from .options import ExportOptions, Route

#: Sides of the polygon circumscribing each point's buffer circle.
BUFFER_SIDES = 16
#: Metres added to the horizontal buffer for the vertices' rounding to LATLON_DECIMALS and the
#: difference between the local frame's straight edges and the geodesic edges F3548 means
#: (sub-millimetre over a few kilometres).
EDGE_SLACK = 0.1
LATLON_DECIMALS = 8


def _time(seconds: float, up: bool) -> dict[str, str]:
    """An F3548 Time of POSIX seconds, rounded outward to the millisecond."""
    ms = math.ceil(seconds * 1000) if up else math.floor(seconds * 1000)
    text = datetime.fromtimestamp(ms / 1000, UTC).isoformat(timespec="milliseconds")
    return {"value": text.replace("+00:00", "Z"), "format": "RFC3339"}


def stretches(points: np.ndarray, times: np.ndarray, volumes: int
              ) -> list[tuple[np.ndarray, float, float]]:
    """The path cut into at most ``volumes`` stretches of equal flight time: each as its
    points (the path's vertices in it and its interpolated ends), its start and end time."""
    cuts = np.linspace(times[0], times[-1], max(1, volumes) + 1)
    out = []
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        inner = (times > a) & (times < b)
        ends = np.column_stack([np.interp([a, b], times, points[:, d])
                                for d in range(points.shape[1])])
        out.append((np.vstack([ends[:1], points[inner], ends[1:]]), float(a), float(b)))
    return out


def _hull(points: np.ndarray, radius: float) -> np.ndarray:
    """The counter-clockwise convex hull of circumscribed BUFFER_SIDES-gons of ``radius``
    around points (n, 2)."""
    from scipy.spatial import ConvexHull

    theta = (np.arange(BUFFER_SIDES) + 0.5) * (2 * math.pi / BUFFER_SIDES)
    r = radius / math.cos(math.pi / BUFFER_SIDES)
    ring = np.column_stack([np.cos(theta), np.sin(theta)]) * r
    cloud = (points[:, None, :] + ring[None]).reshape(-1, 2)
    hull = ConvexHull(cloud)
    return cloud[hull.vertices]  # counter-clockwise for 2D hulls


def operational_intent(points: np.ndarray, times: np.ndarray, departure: float,
                       origin: tuple[float, float], horizontal: float, vertical: float,
                       time_buffer: float, volumes: int, priority: int = 0) -> dict[str, Any]:
    """OperationalIntentDetails of a flown path: points (M, 3) local x, y and altitude (m),
    times (M,) seconds after ``departure`` (POSIX seconds), buffers in metres and seconds."""
    points = np.asarray(points, dtype=float)
    out = []
    times = np.asarray(times, dtype=float)
    for part, t_start, t_end in stretches(points, times, volumes):
        ring = _hull(part[:, :2], horizontal + EDGE_SLACK)
        lat, lon, _ = local_to_geodetic(ring[:, 0], ring[:, 1], np.zeros(len(ring)), origin)
        vertices = [{"lat": round(float(y), LATLON_DECIMALS), "lng": round(float(x),
                                                                            LATLON_DECIMALS)}
                    for y, x in zip(lat, lon, strict=True)]
        out.append({
            "volume": {
                "outline_polygon": {"vertices": vertices},
                "altitude_lower": {"value": float(part[:, 2].min() - vertical),
                                   "reference": "W84", "units": "M"},
                "altitude_upper": {"value": float(part[:, 2].max() + vertical),
                                   "reference": "W84", "units": "M"},
            },
            "time_start": _time(departure + t_start - time_buffer, up=False),
            "time_end": _time(departure + t_end + time_buffer, up=True),
        })
    return {"volumes": out, "off_nominal_volumes": [], "priority": int(priority)}


def write_intent(path: str | Path, route: Route, options: ExportOptions) -> Path:
    """intent.json of a route (its points' times and departure must be known)."""
    if route.times is None or route.departure is None:
        raise UserError("--export intent: needs a departure time (the scenario's departure or"
                        " --departure)")
    horizontal, seconds = options.intent_buffer
    doc = operational_intent(route.points, route.times, route.departure, route.origin,
                             horizontal, horizontal, seconds, options.intent_volumes)
    path = Path(path)
    write_atomic(path, json.dumps(doc, indent=1) + "\n")
    return path
