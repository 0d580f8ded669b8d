"""Which zones can matter: the default flight area and the zones kept, so that a national
airspace file (thousands of zones across a country, a flight of a few km) costs what the
zones near the flight cost.

* The default area (the scenario gives none) is the box around start, goal, the threat
  disks and the zones that can matter, padded by DEFAULT_PAD of the start–goal distance.
  A zone can matter when it comes within the ellipse |s − p| + |p − g| ≤ B, B = (1 +
  ELLIPSE_SLACK) · U, U the length of the shortest path around every disk and zone footprint
  (airspace.geodesic, which itself only takes on the zones its paths enter): every path no
  longer than B lies in that ellipse, so a zone outside it cannot touch one. The zones'
  boxes are clipped to the ellipse's box, which holds every such path.
* Then every zone and imported no-fly circle that does not touch the area's box is dropped:
  exact, since a path that leaves the area is infeasible anyway. The same with an area the
  scenario gives.

Where the zones' boxes are tested against the ellipse, a box's distance to s and g is the
lower bound of the zone's, so the test keeps a superset. In 3D the footprints are taken as
full-height obstacles for U (a route clear of them is clear in 3D at any altitude): the area so
chosen holds that route and the room around it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..airspace.geodesic import shortest_path
from ..airspace.zones import ring_boxes, ring_vertices
from ..errors import UserError
from .scenario import Area, Threat, Zone

#: The default area's margin around what it holds, as a share of the start–goal distance.
DEFAULT_PAD = 0.1
#: How much longer than the shortest path around every zone a path may be and still have
#: its zones inside the default area.
ELLIPSE_SLACK = 0.25


@dataclass(frozen=True)
class Relevant:
    """The zones and imported no-fly circles kept, and how many were left out."""

    zones: tuple[Zone, ...]
    circles: tuple[Threat, ...]
    dropped: int


def zone_boxes(zones: Sequence[Zone]) -> np.ndarray:
    """Each zone's exterior's box (Z, 4): x_min, x_max, y_min, y_max."""
    if not zones:
        return np.zeros((0, 4))
    # converted together (np.array of the pairs: a national file's 4 060 zones in 42 ms)
    return ring_boxes(*ring_vertices([z.polygon for z in zones]))


def default_area(start: Sequence[float], goal: Sequence[float], threats: Sequence[Threat],
                 zones: Sequence[Zone], circles: Sequence[Threat]) -> Area:
    """The padded box around start, goal, the threats (kept whatever their distance: they
    weigh in the cost) and the zones and imported circles that can matter."""
    s, g = np.asarray(start[:2], dtype=float), np.asarray(goal[:2], dtype=float)
    boxes = np.concatenate([zone_boxes(zones), _circle_boxes(circles)])
    bound = (1 + ELLIPSE_SLACK) * _feasible_length(s, g, [*threats, *circles], zones)
    if len(boxes) and math.isfinite(bound):
        low, high = _ellipse_box(s, g, bound)
        boxes = boxes[_box_distance(boxes, s) + _box_distance(boxes, g) <= bound]
        boxes = np.clip(boxes, [low[0], low[0], low[1], low[1]],
                        [high[0], high[0], high[1], high[1]])
    xs = [start[0], goal[0]] + [t.center[0] + k * t.radius for t in threats for k in (-1, 1)]
    ys = [start[1], goal[1]] + [t.center[1] + k * t.radius for t in threats for k in (-1, 1)]
    xs += boxes[:, 0].tolist() + boxes[:, 1].tolist()
    ys += boxes[:, 2].tolist() + boxes[:, 3].tolist()
    pad = DEFAULT_PAD * math.dist(start[:2], goal[:2])
    return (min(xs) - pad, max(xs) + pad), (min(ys) - pad, max(ys) + pad)


def touching(area: Area, zones: Sequence[Zone], circles: Sequence[Threat]) -> Relevant:
    """The zones and circles whose boxes meet the area's box (the others cannot touch a
    path inside it), in their order."""
    (x0, x1), (y0, y1) = area
    keep_zone = _meets(zone_boxes(zones), x0, x1, y0, y1)
    keep_circle = _meets(_circle_boxes(circles), x0, x1, y0, y1)
    kept = tuple(z for z, k in zip(zones, keep_zone, strict=True) if k)
    kept_circles = tuple(c for c, k in zip(circles, keep_circle, strict=True) if k)
    return Relevant(kept, kept_circles, len(zones) + len(circles) - len(kept)
                    - len(kept_circles))


def _meets(boxes: np.ndarray, x0: float, x1: float, y0: float, y1: float) -> np.ndarray:
    """Mask: boxes (n, 4) meeting the box [x0, x1] × [y0, y1] (touching counts)."""
    return ((boxes[:, 0] <= x1) & (boxes[:, 1] >= x0) & (boxes[:, 2] <= y1)
            & (boxes[:, 3] >= y0))


def _circle_boxes(circles: Sequence[Threat]) -> np.ndarray:
    """The boxes (n, 4) of the circles' footprints."""
    return np.array([[c.center[0] - c.radius, c.center[0] + c.radius,
                      c.center[1] - c.radius, c.center[1] + c.radius] for c in circles],
                    dtype=float).reshape(-1, 4)


def _feasible_length(s: np.ndarray, g: np.ndarray, disks: Sequence[Threat],
                     zones: Sequence[Zone]) -> float:
    """The length of the shortest path around every disk and zone footprint (an upper bound
    when the graph was restricted), inf when the geodesic cannot be formed."""
    try:
        return shortest_path(s, g, [d.center[:2] for d in disks], [d.radius for d in disks],
                             polygons=[[z.polygon, *z.holes] for z in zones]).length
    except UserError:  # too many vertices near the way, or no path: everything may matter
        return math.inf


def _ellipse_box(s: np.ndarray, g: np.ndarray, bound: float) -> tuple[np.ndarray, np.ndarray]:
    """The box (low, high) of the ellipse |s − p| + |p − g| ≤ bound."""
    d = g - s
    focal = float(np.linalg.norm(d)) / 2
    major = bound / 2
    minor = math.sqrt(max(major * major - focal * focal, 0.0))
    c, sn = d / max(2 * focal, 1e-300)
    half = np.array([math.hypot(major * c, minor * sn), math.hypot(major * sn, minor * c)])
    middle = (s + g) / 2
    return middle - half, middle + half


def _box_distance(boxes: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Distance (n,) from the point p to each box (n, 4) (0 inside)."""
    dx = np.maximum(np.maximum(boxes[:, 0] - p[0], p[0] - boxes[:, 1]), 0.0)
    dy = np.maximum(np.maximum(boxes[:, 2] - p[1], p[1] - boxes[:, 3]), 0.0)
    return np.hypot(dx, dy)
