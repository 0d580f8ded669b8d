"""Export settings in one object: which files, which frame and altitudes, which vehicle."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import UserError
from ..limits import HOME_ALTITUDE_RANGE, MAX_FLIGHT_ALTITUDE
from ..model.scenario import Ring, Scenario, Zone
from ..model.scenario_file import GLIDE_SLOPE_RANGE
from ..terrain.wgs84 import Origin, check_in_frame, check_origin

#: Export format → file name inside the output directory.
FILENAMES = {"plan": "mission.plan", "waypoints": "mission.waypoints",
             "geojson": "path.geojson", "kml": "path.kml", "intent": "intent.json"}
#: The operational intent's default volume count and buffers (metres, seconds).
INTENT_VOLUMES = 20
INTENT_BUFFER = (20.0, 30.0)
#: What the name of a file for a path that fails its constraints carries before its suffix.
INFEASIBLE_MARK = "-INFEASIBLE"
#: Formats whose altitudes follow the altitude mode (the others are always AMSL).
MODE_FORMATS = ("plan", "waypoints")
#: MAV_AUTOPILOT (QGC's firmwareType) and MAV_TYPE (its vehicleType) of each choice.
FIRMWARE = {"px4": 12, "ardupilot": 3}
VEHICLE = {"multirotor": 2, "fixed-wing": 1}
#: Altitude frames: relative to home, above mean sea level, above the DEM under each waypoint.
ALTITUDE_MODES = ("relative", "amsl", "terrain")
#: Default flight altitude above home for 2D scenarios (metres).
DEFAULT_2D_ALTITUDE = 50.0
#: QGC's estimates of an unresolved export (the command line resolves the scenario's speed).
DEFAULT_SPEED = 15.0
#: A threat as (centre (x, y[, z]) in the local frame, radius in metres).
ThreatSpec = tuple[Sequence[float], float]


def vehicle_name(name: str) -> str:
    """The canonical vehicle name ("fixed-wing" also spelled "fixedwing"); UserError naming
    --vehicle for another."""
    canonical = {v.replace("-", ""): v for v in VEHICLE}.get(str(name).lower().replace("-", ""))
    if canonical is None:
        raise UserError(f"--vehicle: must be one of {', '.join(VEHICLE)}, got {name!r}")
    return canonical


def parse_formats(formats: str | Iterable[str]) -> tuple[str, ...]:
    """Formats from "plan,kml" or an iterable, in canonical order; UserError on unknown ones."""
    items = formats.split(",") if isinstance(formats, str) else list(formats)
    wanted = {f.strip().lower() for f in items if f.strip()}
    unknown = sorted(wanted - FILENAMES.keys())
    if unknown or not wanted:
        raise UserError(f"--export: unknown export format(s) {', '.join(unknown) or '(none given)'};"
                        f" choose from {', '.join(FILENAMES)}")
    return tuple(f for f in FILENAMES if f in wanted)


def mission_filename(fmt: str, feasible: bool = True) -> str:
    """The file name of a format: mission.plan, or mission-INFEASIBLE.plan for a path that
    fails its constraints."""
    name = FILENAMES[fmt]
    if feasible:
        return name
    stem, dot, suffix = name.rpartition(".")
    return f"{stem}{INFEASIBLE_MARK}{dot}{suffix}"


@dataclass(frozen=True)
class ExportOptions:
    """How a plan becomes mission files. None means: ``altitude_mode`` AMSL in 3D and relative
    to home in 2D; ``origin`` the scenario's; ``altitude`` DEFAULT_2D_ALTITUDE (2D only, as is
    ``home_altitude``); ``vehicle`` fixed-wing when the scenario asks for a turn radius, else
    multirotor; ``cruise_speed`` the scenario's speed; ``hover_speed`` the cruise speed;
    ``glide_slope`` the scenario's [vehicle] glide_slope_deg (:meth:`for_scenario` resolves
    them; a writer given None reads relative, multirotor and DEFAULT_SPEED)."""

    formats: tuple[str, ...] = ("plan",)
    origin: Origin | None = None
    altitude_mode: str | None = None
    tolerance: float | None = None  # cross-track tolerance of the thinned path (m)
    altitude: float | None = None  # 2D: flight altitude above home (m)
    home_altitude: float | None = None  # 2D: AMSL height of the take-off point (m)
    allow_infeasible: bool = False  # write the files of a path that fails its constraints
    firmware: str = "px4"
    vehicle: str | None = None
    cruise_speed: float | None = None  # m/s: QGC's cruiseSpeed (its time estimates)
    hover_speed: float | None = None  # m/s: QGC's hoverSpeed
    change_speed: bool = False  # also command cruise_speed (DO_CHANGE_SPEED after take-off)
    fence: bool = False  # the .plan geofence: zones, threats, area (the CLI: on unless --no-fence)
    glide_slope: float | None = None  # fixed-wing landing glide slope (degrees; the scenario's)
    intent_volumes: int = INTENT_VOLUMES  # most Volume4Ds of intent.json
    intent_buffer: tuple[float, float] = INTENT_BUFFER  # metres (horizontal and vertical), s
    plan_sha256: str | None = None  # the plan.json the files belong to (provenance.plan_hash)

    def __post_init__(self) -> None:
        """Normalise the formats and reject values no writer could use, naming the flag."""
        object.__setattr__(self, "formats", parse_formats(self.formats))
        if self.origin is not None:
            object.__setattr__(self, "origin", check_origin(*self.origin, where="--origin"))
        if self.altitude_mode is not None and self.altitude_mode not in ALTITUDE_MODES:
            raise UserError(f"--altitude-mode: must be one of {', '.join(ALTITUDE_MODES)}, got"
                            f" {self.altitude_mode!r}")
        if self.tolerance is not None and not (math.isfinite(self.tolerance)
                                               and self.tolerance >= 0):
            raise UserError(f"--tolerance: must be a finite number >= 0, got {self.tolerance}")
        if self.altitude is not None and not (math.isfinite(self.altitude)
                                              and 0.0 < self.altitude <= MAX_FLIGHT_ALTITUDE):
            raise UserError(f"--altitude: must be a finite number in (0, {MAX_FLIGHT_ALTITUDE:g}]"
                            f" m, got {self.altitude}")
        low, high = HOME_ALTITUDE_RANGE
        if self.home_altitude is not None and not (math.isfinite(self.home_altitude)
                                                   and low <= self.home_altitude <= high):
            raise UserError(f"--home-altitude: must be a finite number in [{low:g}, {high:g}] m"
                            f" AMSL, got {self.home_altitude}")
        if self.firmware not in FIRMWARE:
            raise UserError(f"--firmware: must be one of {', '.join(FIRMWARE)}, got"
                            f" {self.firmware!r}")
        if self.vehicle is not None:
            object.__setattr__(self, "vehicle", vehicle_name(self.vehicle))
        low, high = GLIDE_SLOPE_RANGE
        if self.glide_slope is not None and not (math.isfinite(self.glide_slope)
                                                 and low <= self.glide_slope <= high):
            raise UserError(f"--glide-slope: must be a finite number in [{low:g}, {high:g}]"
                            f" degrees, got {self.glide_slope}")
        if not (isinstance(self.intent_volumes, int) and 1 <= self.intent_volumes <= 10_000):
            raise UserError(f"--intent-volumes: must be an integer in [1, 10000], got"
                            f" {self.intent_volumes!r}")
        if not (len(self.intent_buffer) == 2 and all(
                math.isfinite(v) and 0 <= v <= 1e6 for v in self.intent_buffer)):
            raise UserError(f"--intent-buffer: must be METRES,SECONDS, each in [0, 1e6], got"
                            f" {self.intent_buffer!r}")
        for name in ("cruise_speed", "hover_speed"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                raise UserError(f"--speed: {name.replace('_', ' ')} must be > 0 m/s, got {value}")

    def for_scenario(self, scenario: Scenario) -> ExportOptions:
        """A copy with the altitude mode, the 2D flight altitude, the vehicle and the speeds
        resolved for a scenario."""
        mode = self.altitude_mode or ("amsl" if scenario.dim == 3 else "relative")
        altitude = self.altitude
        if scenario.dim == 2 and altitude is None:
            altitude = DEFAULT_2D_ALTITUDE
        vehicle = self.vehicle or ("fixed-wing" if scenario.constraints.min_turn_radius > 0
                                   else "multirotor")
        cruise = self.cruise_speed if self.cruise_speed is not None else scenario.speed
        hover = self.hover_speed if self.hover_speed is not None else cruise
        glide = self.glide_slope if self.glide_slope is not None else scenario.glide_slope_deg
        return replace(self, altitude_mode=mode, altitude=altitude, vehicle=vehicle,
                       cruise_speed=cruise, hover_speed=hover, glide_slope=glide)

    def frame(self, fmt: str) -> str:
        """Short name of the altitude frame a format's file uses: "relative to home", "above
        terrain" or "AMSL" (GeoJSON and KML are always AMSL; an unresolved mode is relative,
        as the writers read it)."""
        if fmt not in MODE_FORMATS:
            return "AMSL"
        return {"relative": "relative to home", "terrain": "above terrain",
                "amsl": "AMSL"}[self.altitude_mode or "relative"]


@dataclass(frozen=True)
class FixedWingLegs:
    """Where a fixed-wing route's own legs are (uavplan.export.legs places and checks them):
    its point 0 is the launch on the ground at the start, point ``takeoff`` the end of the
    climb-out at ``climb_deg`` (the take-off item), points ``approach`` … the last the landing
    approach (its entry, the clearance gate, touchdown on the ground at the goal) down
    ``glide_slope_deg`` on the compass heading ``approach_heading_deg``."""

    takeoff: int
    approach: int
    climb_deg: float
    glide_slope_deg: float
    approach_heading_deg: float


@dataclass(frozen=True, eq=False)
class Route:
    """What every mission file carries: waypoints (M, 3) in the local frame (x east, y north, z
    AMSL in the DEM's datum), the frame's WGS84 origin, the AMSL height of home (the take-off
    point; ``home_known`` False when a 2D plan was given none, the altitudes then being above
    home, which sits at 0), the no-fly threats, polygon zones and flight-area polygon to draw
    or fence, the AMSL ground height under each waypoint (``ground``, None when unknown: no
    terrain altitudes), the steepest climb the scenario allows, and whether the path meets its
    scenario's constraints (``violations`` says how it does not); a fixed-wing route also says
    where its checked climb-out and approach are (``legs``), and any route may carry rally
    points and its time profile (``times``, ``waits``, ``speed``)."""

    points: np.ndarray
    origin: Origin
    home_alt: float
    threats: tuple[ThreatSpec, ...] = field(default=())
    name: str = "uavplan path"
    feasible: bool = True
    violations: str = ""
    home_known: bool = True
    zones: tuple[Zone, ...] = field(default=())
    area: Ring | None = None
    ground: np.ndarray | None = None
    max_climb_deg: float = 90.0
    legs: FixedWingLegs | None = None  # a fixed-wing's climb-out and approach in ``points``
    rally: tuple[tuple[float, float, float], ...] = ()  # local x, y and metres above home
    #: Seconds after departure of each point, and the departure in POSIX seconds (None: no
    #: departure known).
    times: np.ndarray | None = None
    departure: float | None = None
    #: The plan's time profile where timed airspace makes it matter (None: static airspace):
    #: the seconds hovered at each point (M,) and the constant ground speed flown (m/s).
    waits: np.ndarray | None = None
    speed: float | None = None

    def altitudes(self, frame: str) -> str:
        """The altitude frame of a file in words (its metadata note)."""
        if frame == "AMSL":
            return "metres above mean sea level (AMSL)"
        if frame == "above terrain":
            return "metres above the ground (the DEM) under each waypoint"
        home = (f"at {self.home_alt:g} m AMSL" if self.home_known
                else "whose AMSL height was not given")
        return f"metres above home, the take-off point ({home})"

    def status(self) -> str:
        """One sentence on the path's feasibility for a file's metadata."""
        if self.feasible:
            return "feasible: the path meets every constraint of its scenario"
        return (f"INFEASIBLE: the path violates its scenario's constraints ({self.violations});"
                f" exported on request (--allow-infeasible), not to be flown as planned")

    def schedule(self) -> dict[str, object] | None:
        """The plan's time profile as the files record it (None without a departure or timed
        airspace): the departure on the scenario's clock (seconds; POSIX in a wgs84 scenario),
        the arrival at each point and the hover there (seconds after departure), the ground
        speed flown (m/s; null when the airspace is static and timing does not matter)."""
        if self.times is None or (self.departure is None and self.speed is None):
            return None
        waits = np.zeros(len(self.points)) if self.waits is None else self.waits
        return {"departure_s": self.departure, "speed_m_s": self.speed,
                "times_s": [round(float(t), 3) for t in self.times],
                "waits_s": [round(float(w), 3) for w in waits],
                "arrival_s": round(float(self.times[-1]), 3)}

    def __post_init__(self) -> None:
        """Check the points, the ground heights and the origin once, for every writer."""
        p = np.asarray(self.points, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 2 or not np.isfinite(p).all():
            raise UserError(f"mission export needs a finite (M, 3) path with M ≥ 2, got shape"
                            f" {p.shape}")
        object.__setattr__(self, "points", p)
        if self.ground is not None:
            g = np.asarray(self.ground, dtype=float)
            if g.shape != (len(p),) or not np.isfinite(g).all():
                raise UserError(f"mission export needs a finite ground height under each of the"
                                f" {len(p)} waypoints, got shape {g.shape}")
            object.__setattr__(self, "ground", g)
        if self.legs is not None and not 0 < self.legs.takeoff < self.legs.approach < len(p) - 1:
            raise UserError(f"mission export: the fixed-wing legs (take-off {self.legs.takeoff},"
                            f" approach {self.legs.approach}) do not fit the {len(p)} points")
        if self.waits is not None:
            w = np.asarray(self.waits, dtype=float)
            if w.shape != (len(p),) or not np.isfinite(w).all() or (w < 0).any():
                raise UserError(f"mission export needs a finite wait >= 0 at each of the"
                                f" {len(p)} waypoints, got shape {w.shape}")
            object.__setattr__(self, "waits", w)
        if self.speed is not None and not (math.isfinite(self.speed) and self.speed > 0):
            raise UserError(f"mission export: the planned speed must be > 0 m/s, got"
                            f" {self.speed}")
        object.__setattr__(self, "origin", check_origin(*self.origin))
        check_in_frame(p[:, 0], p[:, 1], self.origin, "mission export: the path")
        if not math.isfinite(self.home_alt):
            raise UserError(f"home altitude must be a finite AMSL height, got {self.home_alt}")
