"""ENU / local-frame ↔ WGS84 conversions: round trips below 1 mm and agreement with PROJ."""

from __future__ import annotations

import numpy as np
import pytest
from pyproj import Geod, Transformer

from uavplan.errors import UserError
from uavplan.terrain import wgs84 as geo

ORIGINS = [(36.5896, -84.2458), (-33.87, 151.21), (0.0, 0.0), (78.2, 15.6), (51.5, -179.99)]


def _points(n: int = 20000, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """East, north within ±5 km and heights between −100 m and 900 m."""
    rng = np.random.default_rng(seed)
    return rng.uniform(-5e3, 5e3, n), rng.uniform(-5e3, 5e3, n), rng.uniform(-100, 900, n)


@pytest.mark.parametrize("origin", ORIGINS)
def test_enu_round_trip_below_a_millimetre(origin: tuple[float, float]) -> None:
    """ENU → geodetic → ENU returns every point to far better than 1 mm."""
    e, n, u = _points()
    lat, lon, h = geo.enu_to_geodetic(e, n, u, origin)
    e2, n2, u2 = geo.geodetic_to_enu(lat, lon, h, origin)
    err = np.sqrt((e2 - e) ** 2 + (n2 - n) ** 2 + (u2 - u) ** 2)
    assert err.max() < 1e-6


@pytest.mark.parametrize("origin", ORIGINS)
def test_local_frame_round_trip_and_height_passthrough(origin: tuple[float, float]) -> None:
    """Local map frame → geodetic → local is exact to < 1 mm and keeps z as the height."""
    x, y, z = _points(seed=1)
    lat, lon, h = geo.local_to_geodetic(x, y, z, origin)
    assert np.array_equal(h, z)
    assert np.all((lon >= -180) & (lon < 180))
    x2, y2, z2 = geo.geodetic_to_local(lat, lon, h, origin)
    assert np.hypot(x2 - x, y2 - y).max() < 1e-6
    assert np.array_equal(z2, z)


def test_ecef_matches_proj() -> None:
    """Geodetic ↔ ECEF agree with PROJ (EPSG:4979 ↔ EPSG:4978) to a micrometre."""
    rng = np.random.default_rng(2)
    lat, lon = rng.uniform(-89.9, 89.9, 5000), rng.uniform(-180, 180, 5000)
    h = rng.uniform(-500, 9000, 5000)
    x, y, z = geo.geodetic_to_ecef(lat, lon, h)
    tr = Transformer.from_crs("EPSG:4979", "EPSG:4978", always_xy=True)
    px, py, pz = tr.transform(lon, lat, h)
    assert max(np.abs(x - px).max(), np.abs(y - py).max(), np.abs(z - pz).max()) < 1e-6
    lat2, lon2, h2 = geo.ecef_to_geodetic(px, py, pz)
    assert np.abs(lat2 - lat).max() < 1e-11 and np.abs(h2 - h).max() < 1e-6
    assert np.abs((lon2 - lon + 180) % 360 - 180).max() < 1e-11


def test_enu_axes_point_east_north_up() -> None:
    """A point 1 km north has a higher latitude, 1 km east a larger longitude, up a larger h."""
    o = (36.59, -84.25)
    lat, lon, h = geo.enu_to_geodetic(np.array([0.0, 1000.0, 0.0]), np.array([1000.0, 0, 0]),
                                      np.array([0.0, 0.0, 100.0]), o)
    assert lat[0] > o[0] and abs(lon[0] - o[1]) < 1e-9
    assert lon[1] > o[1] and abs(lat[1] - o[0]) < 1e-3
    assert h[2] == pytest.approx(100.0, abs=1e-6)
    # 1 km of latitude at 36.6° is about 1/110.96 km⁻¹ degrees
    assert (lat[0] - o[0]) * 110_960 == pytest.approx(1000.0, rel=2e-3)


def test_local_frame_is_azimuthal_equidistant() -> None:
    """5 km east, the local frame's x is the arc (ENU east R·sin(d/R), up ≈ −d²/2R) and a
    point's distance from the origin is the geodesic's (radially exact to 1e-9)."""
    o = (36.59, -84.25)
    lat, lon, h = geo.local_to_geodetic(np.array([5000.0]), np.array([0.0]), np.array([0.0]), o)
    e, n, u = geo.geodetic_to_enu(lat, lon, h, o)
    radius = geo.LocalFrame(o).radius
    assert e[0] == pytest.approx(radius * np.sin(5000.0 / radius), abs=1e-3)
    assert u[0] == pytest.approx(-5000.0**2 / (2 * 6.38e6), rel=0.01)
    _, _, d = Geod(ellps="WGS84").inv(o[1], o[0], lon[0], lat[0])
    assert d == pytest.approx(5000.0, rel=1e-9)


def _disk(origin: tuple[float, float], radius: float, n: int = 20000, seed: int = 3
          ) -> tuple[np.ndarray, np.ndarray]:
    """Latitudes and longitudes of points spread over the disk of ``radius`` m about origin."""
    rng = np.random.default_rng(seed)
    r, a = radius * np.sqrt(rng.uniform(0, 1, n)), rng.uniform(0, 2 * np.pi, n)
    return geo.local_to_geodetic(r * np.sin(a), r * np.cos(a), np.zeros(n), origin)[:2]


#: (radius m, largest relative length error) of the accuracy the docs state (docs/scenarios.md).
ACCURACY = [(5e3, 2e-7), (100e3, 5e-5), (geo.MAX_FRAME_RADIUS, geo.FRAME_ACCURACY)]


@pytest.mark.parametrize("origin", ORIGINS)
@pytest.mark.parametrize(("radius", "bound"), ACCURACY)
def test_local_lengths_match_geodesics_to_the_stated_accuracy(
        origin: tuple[float, float], radius: float, bound: float) -> None:
    """Distances between points of the frame's disk agree with PROJ's WGS84 geodesics to the
    documented accuracy (measured: 1.0e-7 within 5 km, 4.0e-5 within 100 km, 0.40 % within
    1 000 km), and positions agree with PROJ's ellipsoidal azimuthal equidistant to 2 cm
    within 100 km."""
    lat, lon = _disk(origin, radius)
    x, y, _ = geo.geodetic_to_local(lat, lon, 0.0, origin)
    i = np.random.default_rng(4).permutation(len(x))
    _, _, d = Geod(ellps="WGS84").inv(lon, lat, lon[i], lat[i])
    ok = d > 1.0
    rel = np.abs(np.hypot(x - x[i], y - y[i])[ok] - d[ok]) / d[ok]
    assert rel.max() < bound
    if radius <= 100e3:
        tr = Transformer.from_crs("EPSG:4326", f"+proj=aeqd +lat_0={origin[0]} +lon_0={origin[1]}"
                                  " +ellps=WGS84", always_xy=True)
        px, py = tr.transform(lon, lat)
        assert np.hypot(px - x, py - y).max() < 0.02


@pytest.mark.parametrize("origin", ORIGINS)
def test_local_frame_is_one_to_one_over_the_globe(origin: tuple[float, float]) -> None:
    """Every point on Earth but the antipode's neighbourhood maps to one local point and back
    (< 1e-6 m), at a distance from the origin within 0.6 % of the geodesic: a far point stays
    far (an orthographic frame folded them onto the near side)."""
    rng = np.random.default_rng(5)
    lat = np.degrees(np.arcsin(rng.uniform(-1, 1, 50000)))
    lon = rng.uniform(-180, 180, 50000)
    x, y, _ = geo.geodetic_to_local(lat, lon, 0.0, origin)
    _, _, d = Geod(ellps="WGS84").inv(np.full_like(lon, origin[1]),
                                      np.full_like(lat, origin[0]), lon, lat)
    assert np.all(np.isfinite(x) & np.isfinite(y))
    keep = d < 19e6
    assert (np.abs(np.hypot(x, y) - d) / np.maximum(d, 1.0))[keep].max() < 6e-3
    lat2, lon2, _ = geo.local_to_geodetic(x, y, 0.0, origin)
    x2, y2, _ = geo.geodetic_to_local(lat2, lon2, 0.0, origin)
    assert np.hypot(x2 - x, y2 - y)[keep].max() < 1e-6


def test_frame_problem_names_the_distance_and_the_accuracy() -> None:
    """Beyond MAX_FRAME_RADIUS (or NaN) the frame refuses in one sentence; within, nothing."""
    o = (0.0, 0.0)
    assert geo.frame_problem(np.array([0.0, 9e5]), np.array([0.0, 0.0]), o) == ""
    msg = geo.frame_problem(np.array([2e6]), np.array([0.0]), o)
    assert msg.startswith("2,000 km from the origin (0, 0)") and "0.5%" in msg
    assert geo.frame_problem(np.array([np.nan]), np.array([0.0]), o)
    with pytest.raises(UserError, match=r"^the path: 2,000 km"):
        geo.check_in_frame(np.array([2e6]), np.array([0.0]), o, "the path")


def test_check_origin_accepts_wgs84_degrees_and_names_the_source() -> None:
    """(lat, lon) in (−90, 90) × [−180, 180] as floats; anything else a UserError naming where."""
    assert geo.check_origin(36, "-84.25") == (36.0, -84.25)
    assert geo.check_origin(-89.9, 180) == (-89.9, 180.0)
    for lat, lon in ((90, 0), (-90, 0), (0, 180.5), (0, -181), (float("nan"), 0), ("x", 0),
                     (None, 0), (0, float("inf"))):
        with pytest.raises(UserError, match=r"^scenario origin: must be a WGS84 latitude"):
            geo.check_origin(lat, lon, "scenario origin")


def test_parse_origin_reads_lat_comma_lon() -> None:
    assert geo.parse_origin("36.6,-84.25") == (36.6, -84.25)
    assert geo.parse_origin(" 45.5 , 7.1 ") == (45.5, 7.1)
    for text in ("36.6", "1,2,3", "north,east", ""):
        with pytest.raises(UserError, match=r"^--origin: expected LAT,LON in degrees"):
            geo.parse_origin(text)
    with pytest.raises(UserError, match=r"^--origin: must be a WGS84 latitude"):
        geo.parse_origin("95,2")
    assert "--origin LAT,LON" in geo.NEEDS_ORIGIN and "origin = [lat, lon]" in geo.NEEDS_ORIGIN
