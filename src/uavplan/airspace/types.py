"""Airspace types: a polygon ring and a polygonal zone (a prism over a simple polygon), in local
metres, with the times a zone applies; the scenario holds them, the zone kernels and the readers
make and read them."""

from __future__ import annotations

from dataclasses import dataclass

Ring = tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class DailyPeriod:
    """Days of the week ("MON" … "SUN", "ANY") and a time of day (UTC "HH:MM[:SS]", None: the
    whole day) when a zone applies (ED-269 ``schedule`` / ``dailyPeriod``)."""

    days: tuple[str, ...]
    start: str | None = None
    end: str | None = None


@dataclass(frozen=True)
class Applicability:
    """When a zone applies (one ED-269 ``applicability`` item): permanently, or from ``start``
    to ``end`` (ISO 8601 date-times as written, None: unbounded) in the daily periods given
    (none: all day). Kept as written so that plans with departure times can map it to windows."""

    permanent: bool
    start: str | None = None
    end: str | None = None
    periods: tuple[DailyPeriod, ...] = ()


@dataclass(frozen=True)
class Zone:
    """A polygonal no-fly zone (a geofence exclusion, no threat cost): the prism
    floor ≤ z ≤ top over a simple polygon, holes flyable; local metres, rings counter-clockwise
    (holes clockwise), not closed (the last vertex is not the first repeated). ``kind`` is the
    file's class or restriction of it (OpenAir AC, ED-269 restriction; "" otherwise) and
    ``applicability`` when it applies (empty: always)."""

    polygon: Ring
    holes: tuple[Ring, ...] = ()
    name: str = ""
    floor: float | None = None  # None: unlimited below
    top: float | None = None  # None: unlimited above
    kind: str = ""
    applicability: tuple[Applicability, ...] = ()
