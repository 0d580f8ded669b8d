"""The documented limits of every input (docs/scenarios.md lists them), checked when a file or
flag is read, so that no input can overflow the arithmetic, hang a command or exhaust memory.

They sit well above what a user can reasonably ask for (10⁴ threats, 10⁵-point paths, 10³
peaks, 10³ waypoints all work) and well below what the machine cannot do.
"""

from __future__ import annotations

#: Largest |value| of a coordinate, area bound, radius, height, clearance or ceiling (metres):
#: squares and sums of squares stay far inside the float range.
MAX_COORDINATE = 1e9
#: Smallest flight ceiling H (metres): Eq. 4 divides by it.
MIN_CEILING = 1e-3
#: Largest threat factor, fuel_per_length and hover_energy (Eqs. 4 and 7).
MAX_WEIGHT = 1e12
#: Largest penalty ρ of J + ρ·V.
MAX_PENALTY = 1e9
#: Interior waypoints D of a scenario or of --waypoints.
MAX_WAYPOINTS = 10_000
#: Threat samples per segment (cost.samples, Eq. 7).
MAX_SAMPLES = 1_000
#: Threats of one scenario.
MAX_THREATS = 100_000
#: Terrain peaks of one scenario.
MAX_PEAKS = 10_000
#: A peak's spread is at least this fraction of the area's larger side: the clearance check
#: samples segments at a fifth of the narrowest spread.
MIN_SPREAD_FRACTION = 1e-4
#: Points of a path file (CSV rows, or a plan.json path).
MAX_PATH_POINTS = 1_000_000
#: Points of a path `evaluate --smooth` smooths: the polylines the planner makes (D + 2); the
#: B-spline has 12 points per segment.
MAX_SMOOTH_POINTS = MAX_WAYPOINTS + 2
#: Population N of --population.
MAX_POPULATION = 100_000
#: Points of one population's paths, N · (D + 2): what one batch evaluation holds.
MAX_BATCH_POINTS = 4_000_000
#: Iterations NC of --iterations.
MAX_ITERATIONS = 1_000_000
#: Worker processes of `compare --workers`.
MAX_WORKERS = 256
#: Runs per algorithm of `compare --runs`.
MAX_RUNS = 1_000_000
#: Largest seed (and, in compare, seed + runs − 1): SQLite's and NumPy's 64-bit range.
MAX_SEED = 2 ** 63 - 1
#: Cells of a DEM raster (rows × columns).
MAX_RASTER_CELLS = 50_000_000
#: Bytes read from a scenario file, a path CSV and a plan.json.
MAX_SCENARIO_BYTES = 16 << 20
MAX_CSV_BYTES = 128 << 20
MAX_PLAN_BYTES = 64 << 20
#: Bytes read from an airspace file (GeoJSON, KML or QGroundControl .plan).
MAX_AIRSPACE_BYTES = 16 << 20
#: No-fly zones and circles of one airspace file.
MAX_ZONES = 10_000
#: Vertices of one zone, its exterior ring and holes together.
MAX_ZONE_VERTICES = 100_000
#: Largest radius of an airspace circle (metres): far beyond any flight area, and small enough
#: that the local frame about an inclusion circle's centre holds its whole 64-gon.
MAX_ZONE_RADIUS = 1e6
#: Radius about the WGS84 origin that a geographic flight area (start, goal, area, path) must
#: lie in: the local azimuthal equidistant frame's scale error, (ρ/R)²/6, stays below
#: FRAME_ACCURACY there (measured against PROJ's geodesics in tests/test_geo.py).
MAX_FRAME_RADIUS = 1_000_000.0
FRAME_ACCURACY = 0.005
#: Export: flight altitude of a 2D path above home (metres), and the AMSL range of home.
MAX_FLIGHT_ALTITUDE = 10_000.0
HOME_ALTITUDE_RANGE = (-1_000.0, 10_000.0)
