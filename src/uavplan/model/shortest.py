"""A scenario's exact shortest collision-free length (2D): the geodesic of uavplan.airspace
over its threat disks and zone polygons, the reference L* every ratio is taken against."""

from __future__ import annotations

from ..airspace.geodesic import MAX_POLYGON_VERTICES, Geodesic, shortest_path
from .scenario import Scenario


def polygon_vertices(scenario: Scenario) -> int:
    """The vertices of a scenario's zone polygons, holes included (the tangent graph's)."""
    return sum(len(z.polygon) + sum(len(h) for h in z.holes) for z in scenario.zones)


def scenario_geodesic_result(scenario: Scenario) -> Geodesic | None:
    """The shortest collision-free path of a 2D scenario around its threat disks and zone
    polygons (None in 3D and above MAX_POLYGON_VERTICES): exact, or an upper bound (``exact``
    False) above MAX_EXACT_DISKS disks near the straight line."""
    if scenario.dim != 2 or polygon_vertices(scenario) > MAX_POLYGON_VERTICES:
        return None
    return shortest_path(scenario.start, scenario.goal,
                         [t.center[:2] for t in scenario.threats],
                         [t.radius for t in scenario.threats],
                         polygons=[[z.polygon, *z.holes] for z in scenario.zones])


def scenario_geodesic(scenario: Scenario) -> float | None:
    """The exact shortest collision-free length of a 2D scenario (None in 3D and where only an
    upper bound is known: a ratio to L* must not rest on a bound)."""
    geo = scenario_geodesic_result(scenario)
    return geo.length if geo is not None and geo.exact else None
