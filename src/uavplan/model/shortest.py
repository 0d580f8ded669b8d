"""A scenario's exact shortest collision-free length (2D): the geodesic of uavplan.airspace
over its threat disks and zone polygons, inside its flight area, the reference L* every ratio
is taken against."""

from __future__ import annotations

import numpy as np

from ..airspace.geodesic import Geodesic, TooManyVertices, shortest_path
from .scenario import Scenario


def polygon_vertices(scenario: Scenario) -> int:
    """The vertices of a scenario's zone polygons, holes included (the tangent graph's)."""
    return sum(len(z.polygon) + sum(len(h) for h in z.holes) for z in scenario.zones)


def area_rings(scenario: Scenario) -> tuple[np.ndarray, ...]:
    """The rings (exterior, then holes) of the scenario's flight area: its polygon, else its
    box; the region every path stays in (the one place to give the holes of an area)."""
    if scenario.area_polygon is not None:
        return (np.asarray(scenario.area_polygon, dtype=float),)
    (x0, x1), (y0, y1) = scenario.area
    return (np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float),)


def scenario_geodesic_result(scenario: Scenario) -> Geodesic | None:
    """The shortest collision-free path of a 2D scenario around its threat disks and zone
    polygons and inside its area (None in 3D and over MAX_POLYGON_VERTICES zone vertices near
    the way): exact, or an upper bound (``exact`` False) above MAX_EXACT_DISKS disks near the
    way."""
    return scenario_geodesic_why(scenario)[0]


def scenario_geodesic_why(scenario: Scenario) -> tuple[Geodesic | None, str]:
    """scenario_geodesic_result, and why there is none ("" when there is one, or in 3D)."""
    if scenario.dim != 2:
        return None, ""
    try:
        return _geodesic(scenario), ""
    except TooManyVertices as exc:
        return None, str(exc).removeprefix("geodesic: ")


def _geodesic(scenario: Scenario) -> Geodesic:
    return shortest_path(scenario.start, scenario.goal,
                         [t.center[:2] for t in scenario.threats],
                         [t.radius for t in scenario.threats],
                         polygons=[[z.polygon, *z.holes] for z in scenario.zones],
                         area=area_rings(scenario))


def scenario_geodesic(scenario: Scenario) -> float | None:
    """The exact shortest collision-free length of a 2D scenario (None in 3D, where only an
    upper bound is known, and where it cannot be formed: a ratio to L* must not rest on a
    bound)."""
    geo = scenario_geodesic_result(scenario)
    return geo.length if geo is not None and geo.exact else None
