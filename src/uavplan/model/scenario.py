"""Scenario types: the frozen planning data (start, goal, threats, terrain, cost weights,
constraints) every later stage reads. Files are parsed and validated in :mod:`.scenario_file`."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from ..airspace.timed import Dynamic
from ..airspace.types import Ring, Zone
from ..terrain.ground import FlatTerrain, Terrain

__all__ = ["Area", "Constraints", "CostSettings", "DrawnAirspace", "RallyPoint", "Ring", "Scenario", "Threat",
           "Zone"]

Area = tuple[tuple[float, float], tuple[float, float]]


@dataclass(frozen=True)
class Threat:
    """A no-fly zone with a threat factor: a disk (2D), a vertical cylinder or a sphere (3D)."""

    center: tuple[float, ...]
    radius: float
    factor: float

    @property
    def is_sphere(self) -> bool:
        """True for a 3-coordinate center (a sphere); otherwise a disk or an infinite cylinder."""
        return len(self.center) == 3


@dataclass(frozen=True)
class CostSettings:
    """Weights of Eq. (1) and the parameters of Eqs. (4) and (7)."""

    k1: float = 0.5
    k2: float = 0.3
    fuel_per_length: float = 1.0
    hover_energy: float = 1.0
    samples: int = 5
    penalty: float = 1000.0
    #: Eq. 4's altitude term: "waypoints" (Σ over the path's points, as printed) or "integral"
    #: (the same for a constant altitude, but independent of how finely the path is sampled).
    altitude_term: str = "waypoints"

    @property
    def k3(self) -> float:
        """The fuel weight 1 − k1 − k2."""
        return 1.0 - self.k1 - self.k2


@dataclass(frozen=True)
class Constraints:
    """Flight constraints: the ceiling H, clearance h_min, climb angle θ (Eq. 5), turn radius
    (Eq. 6), and the stand-off kept from every no-fly zone and circle as drawn."""

    ceiling: float | None = None
    min_clearance: float = 0.0
    max_climb_deg: float = 90.0
    min_turn_radius: float = 0.0
    #: Metres between the path and any zone or circle as drawn (and inside the flight-area
    #: polygon): the scenario's zones, threats and area polygon are already buffered by it.
    zone_margin: float = 0.0


@dataclass(frozen=True)
class RallyPoint:
    """A place to return to instead of home: local (x, y) metres and the altitude above home
    (the take-off point) it is flown at, as QGroundControl's rally points are."""

    position: tuple[float, float]
    altitude: float


@dataclass(frozen=True)
class DrawnAirspace:
    """A scenario's airspace as drawn, before the zone margin grew its zones and circles and
    shrank its area polygon: what the exported fence holds and the metrics measure from."""

    zones: tuple[Zone, ...]
    threats: tuple[Threat, ...]
    area: Area
    area_polygon: Ring | None


@dataclass(frozen=True, eq=False)
class Scenario:
    """Everything a planning problem needs, already validated."""

    name: str
    start: tuple[float, ...]
    goal: tuple[float, ...]
    area: Area
    waypoints: int = 20
    threats: tuple[Threat, ...] = ()
    cost: CostSettings = field(default_factory=CostSettings)
    constraints: Constraints = field(default_factory=Constraints)
    terrain: Terrain | None = None
    description: str = ""
    reference_cost: float | None = None
    origin: tuple[float, float] | None = None
    source: str = ""
    #: Polygonal no-fly zones (geofence exclusions), beside the round threats.
    zones: tuple[Zone, ...] = ()
    #: The flight area as a polygon (every waypoint and segment inside it); ``area`` is then
    #: its bounding box. None for a box-shaped area.
    area_polygon: Ring | None = None
    #: How the scenario file gave horizontal positions: "local" (metres) or "wgs84" (lat, lon).
    coordinates: str = "local"
    #: Cruise speed of the vehicle (m/s), for flight times and mission files.
    speed: float = 15.0
    #: Zones and imported no-fly circles left out at loading: they cannot touch the flight
    #: area (model.relevance); ``zones`` holds the others.
    dropped_zones: int = 0
    #: With a zone margin: the airspace as drawn (zones, threats and area without the margin),
    #: which the exported fence holds and the closest-approach metric measures from.
    drawn: DrawnAirspace | None = None
    #: A fixed-wing's landing glide slope (degrees below the horizontal), for mission files.
    glide_slope_deg: float = 5.0
    #: Rally points ([[rally]] and those of a QGC .plan in `zones`), for mission files.
    rally: tuple[RallyPoint, ...] = ()
    #: Imported zones shown but not avoided (ED-269 NO_RESTRICTION, or lifted by the file's
    #: ``authorisations``): for `info` and the figures, never in the cost.
    advisory_zones: tuple[Zone, ...] = ()
    #: One-line warnings of the airspace readers (a QGroundControl fence read as none).
    warnings: tuple[str, ...] = ()
    #: The departure time as given (RFC 3339 text in wgs84 scenarios, seconds in local ones;
    #: None: not given) and as seconds on the scenario's clock (POSIX seconds in wgs84).
    departure: str | float | None = None
    departure_s: float = 0.0
    #: Timed zones, moving threats and other flights' intents (empty: a static scenario).
    dynamic: Dynamic = field(default_factory=Dynamic)
    #: Speed range (m/s) the vehicle may fly (None: the cruise speed only) and whether it may
    #: hover at a waypoint (multirotors).
    min_speed: float | None = None
    max_speed: float | None = None
    allow_wait: bool = False
    #: 3D without [terrain]: metres AMSL of the flat ground (the scenario key ground_altitude;
    #: None: the ground is at 0), which z, the zones' AMSL limits and the exports share.
    ground_altitude: float | None = None

    @property
    def dim(self) -> int:
        """2 for a planar scenario, 3 over terrain."""
        return len(self.start)

    @property
    def ground(self) -> Terrain:
        """The terrain, or flat ground (at ground_altitude, else 0) for 3D scenarios without
        one."""
        if self.terrain is not None:
            return self.terrain
        return FlatTerrain(self.ground_altitude or 0.0)

    def as_drawn(self) -> Scenario:
        """The scenario with its zones, threats and area as drawn and no zone margin (itself
        without one): every planning stage uses the grown ones, the fence these."""
        d = self.drawn
        if d is None:
            return self
        return replace(self, zones=d.zones, threats=d.threats, area=d.area,
                       area_polygon=d.area_polygon, drawn=None,
                       constraints=replace(self.constraints, zone_margin=0.0))

    def with_waypoints(self, count: int) -> Scenario:
        """A copy with another number of interior waypoints."""
        return replace(self, waypoints=int(count))
