"""Airspace types: a polygon ring and a polygonal zone (a prism over a simple polygon), in local
metres; the scenario holds them, the zone kernels and the readers make and read them."""

from __future__ import annotations

from dataclasses import dataclass

Ring = tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class Zone:
    """A polygonal no-fly zone (a geofence exclusion, no threat cost): the prism
    floor ≤ z ≤ top over a simple polygon, holes flyable; local metres, rings counter-clockwise
    (holes clockwise), not closed (the last vertex is not the first repeated)."""

    polygon: Ring
    holes: tuple[Ring, ...] = ()
    name: str = ""
    floor: float | None = None  # None: unlimited below
    top: float | None = None  # None: unlimited above
