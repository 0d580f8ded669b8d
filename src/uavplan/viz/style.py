"""What every figure shares, in one place: when an axis goes logarithmic, how threats and zones
are drawn and named, which colour each algorithm gets, what the axes are called (with units),
where a local point lies in WGS84, and the altitude profile along a path."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..model.scenario import Scenario, Zone
from ..terrain.dem import RasterTerrain
from ..terrain.wgs84 import LocalToGeodetic

#: An axis goes logarithmic when its positive values span more than this factor.
LOG_SPAN = 20.0
#: One colour per algorithm, in campaign order (matplotlib's default cycle).
ALGO_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b")
#: Polygon no-fly zones: one hatched purple, apart from the threats' reds.
ZONE_COLOR = "#6a3d9a"
ZONE_HATCH = "//"
#: The outline of a polygonal flight area.
AREA_COLOR = "#222222"
#: Profile samples per path segment at least, and in all at most (the page stays small).
PROFILE_MIN_STEPS = 8
PROFILE_MAX_SAMPLES = 20_000


def wants_log(values: Sequence[float] | np.ndarray) -> bool:
    """True when the finite values are all positive and span more than LOG_SPAN."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    return bool(v.size and v.min() > 0 and v.max() / v.min() > LOG_SPAN)


def threat_shades(scenario: Scenario) -> list[float]:
    """Per threat, a position in a red colour scale: darker for a larger threat factor."""
    top = max([t.factor for t in scenario.threats] or [1.0]) or 1.0
    return [0.3 + 0.6 * t.factor / top for t in scenario.threats]


def algorithm_colors(algorithms: Sequence[str]) -> dict[str, str]:
    """A colour per algorithm label, cycling through ALGO_COLORS."""
    return {a: ALGO_COLORS[i % len(ALGO_COLORS)] for i, a in enumerate(algorithms)}


def altitude_unit(scenario: Scenario) -> str:
    """The unit of z: metres above mean sea level over a DEM (its datum), else metres."""
    return "m AMSL" if isinstance(scenario.terrain, RasterTerrain) else "m"


def axis_titles(scenario: Scenario) -> tuple[str, str]:
    """The x and y axis titles: metres east and north of the origin when there is one."""
    if scenario.origin is None:
        return "x (m)", "y (m)"
    return "x (m east of origin)", "y (m north of origin)"


def geodetic(scenario: Scenario) -> LocalToGeodetic | None:
    """The local-to-WGS84 mapping of any scenario with an origin (whatever coordinates its file
    used: an origin makes every local point a position on the Earth), else None."""
    return None if scenario.origin is None else LocalToGeodetic(scenario.origin)


def origin_text(scenario: Scenario) -> str:
    """The origin as '36.58958° N, 84.24583° W' (empty without one)."""
    if scenario.origin is None:
        return ""
    lat, lon = scenario.origin
    return f"{abs(lat):.5f}° {'N' if lat >= 0 else 'S'}, {abs(lon):.5f}° {'E' if lon >= 0 else 'W'}"


def zone_label(index: int, zone: Zone, unit: str = "m") -> str:
    """A zone's name (or 'zone i') and, when it has a floor or a top, its altitude band."""
    name = zone.name or f"zone {index}"
    if zone.floor is None and zone.top is None:
        return name
    if zone.top is None:
        return f"{name} (above {zone.floor:g} {unit})"
    if zone.floor is None:
        return f"{name} (below {zone.top:g} {unit})"
    return f"{name} ({zone.floor:g}–{zone.top:g} {unit})"


def zone_rings(zone: Zone) -> list[np.ndarray]:
    """The exterior and the holes of a zone as closed rings (V + 1, 2), first vertex repeated."""
    rings = [np.asarray(r, dtype=float) for r in (zone.polygon, *zone.holes)]
    return [np.vstack([r, r[:1]]) for r in rings]


@dataclass(frozen=True, eq=False)
class Profile:
    """A path sampled along its length: what the altitude-profile figures draw."""

    distance: np.ndarray  # (n,) horizontal distance along the path from the start (m)
    points: np.ndarray  # (n, 3) the samples, the path's own points among them
    ground: np.ndarray  # (n,) ground height below each sample
    vertices: np.ndarray  # (M,) index of each of the path's points among the samples

    @property
    def altitude(self) -> np.ndarray:
        """The path's altitude at each sample."""
        return self.points[:, 2]


def flight_profile(scenario: Scenario, points: np.ndarray) -> Profile:
    """A 3D path (M, 3) sampled at least PROFILE_MIN_STEPS times per segment and at half the
    terrain's resolution, at most about PROFILE_MAX_SAMPLES samples in all."""
    pts = np.asarray(points, dtype=float)
    seg = np.diff(pts, axis=0)
    horizontal = np.hypot(seg[:, 0], seg[:, 1])
    res = scenario.ground.resolution
    steps = np.full(len(seg), PROFILE_MIN_STEPS, dtype=np.int64)
    if math.isfinite(res) and res > 0:
        steps = np.maximum(steps, np.ceil(horizontal / (res / 2)).astype(np.int64))
    if steps.sum() > PROFILE_MAX_SAMPLES:
        steps = np.maximum(1, steps * PROFILE_MAX_SAMPLES // steps.sum())
    owner = np.repeat(np.arange(len(seg)), steps)
    first = np.concatenate([[0], np.cumsum(steps)[:-1]])
    t = (np.arange(steps.sum()) - np.repeat(first, steps)) / np.repeat(steps, steps)
    dense = np.vstack([pts[owner] + t[:, None] * seg[owner], pts[-1:]])
    distance = np.concatenate([[0.0], np.cumsum(horizontal)])
    along = np.append(distance[owner] + t * horizontal[owner], distance[-1])
    ground = np.asarray(scenario.ground.height(dense[:, 0], dense[:, 1]), dtype=float)
    return Profile(along, dense, ground, np.append(first, len(dense) - 1))
