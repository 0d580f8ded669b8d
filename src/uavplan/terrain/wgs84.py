"""WGS84 geodetic ↔ ECEF ↔ local east/north frames about an origin, vectorised with NumPy.

Pure NumPy, not pyproj: the formulas are closed form (geodetic → ECEF, a rotation to ENU, a
line–ellipsoid intersection) plus a Bowring start refined twice for ECEF → geodetic, which is
exact to far below a micrometre near the Earth's surface.  They run on whole arrays with no
per-call set-up cost, so they can sit inside the terrain sampler's hot loop, and the core planner
needs no PROJ install.  The tests cross-check them against pyproj.

Two frames about an origin (lat0, lon0) on the ellipsoid (h0 = 0):

* **ENU** (:func:`geodetic_to_enu`, :func:`enu_to_geodetic`): the exact Cartesian east/north/up
  frame, tangent to the ellipsoid at the origin.
* **Local map frame** (:func:`geodetic_to_local`, :func:`local_to_geodetic`), the frame a
  geographic scenario plans in: x, y are the ENU east/north of the point's foot on the ellipsoid
  (orthographic projection along the origin's up axis) and z is the height, passed through
  unchanged in whatever vertical datum the DEM uses (SRTM: metres above mean sea level).  The
  planner's "z above ground" check then means exactly the same thing in the exported mission;
  in plain ENU the ground 5 km away would sit 2 m lower (Earth curvature) and be tilted.
  Horizontal distances in this frame are true to < 1 ppm within 5 km of the origin.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import UserError

#: WGS84 semi-major axis (m) and flattening.
A = 6378137.0
F = 1.0 / 298.257223563
B = A * (1.0 - F)
E2 = F * (2.0 - F)  # first eccentricity squared
EP2 = E2 / (1.0 - E2)  # second eccentricity squared

Origin = tuple[float, float]

#: The one message for a geographic step without an origin (export, imports, wgs84 files).
NEEDS_ORIGIN = ("needs a WGS84 origin: set `origin = [lat, lon]` (or `coordinates = \"wgs84\"`)"
                " in the scenario, or pass --origin LAT,LON")


def check_origin(lat: object, lon: object, where: str = "origin") -> Origin:
    """(lat, lon) as floats when they are a WGS84 latitude in (−90, 90) and longitude in
    [−180, 180] degrees (a frame about a pole has no east); UserError naming ``where``."""
    try:
        la, lo = float(lat), float(lon)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):
        la = lo = math.nan
    if not (math.isfinite(la) and math.isfinite(lo) and -90.0 < la < 90.0
            and -180.0 <= lo <= 180.0):
        raise UserError(f"{where}: must be a WGS84 latitude in (-90, 90) and longitude in"
                        f" [-180, 180] degrees, got ({lat}, {lon})")
    return la, lo


def parse_origin(text: str, where: str = "--origin") -> Origin:
    """'LAT,LON' in degrees → (lat, lon), checked by check_origin."""
    parts = str(text).split(",")
    if len(parts) != 2:
        raise UserError(f"{where}: expected LAT,LON in degrees, got {text!r}")
    try:
        lat, lon = (float(v) for v in parts)
    except ValueError:
        raise UserError(f"{where}: expected LAT,LON in degrees, got {text!r}") from None
    return check_origin(lat, lon, where)


def geodetic_to_ecef(lat: np.ndarray, lon: np.ndarray, h: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ECEF x, y, z (m) of geodetic latitude, longitude (degrees) and ellipsoidal height (m)."""
    phi = np.radians(lat)
    lam = np.radians(lon)
    sp, cp = np.sin(phi), np.cos(phi)
    n = A / np.sqrt(1.0 - E2 * sp * sp)
    h = np.asarray(h, dtype=float)
    return (n + h) * cp * np.cos(lam), (n + h) * cp * np.sin(lam), (n * (1.0 - E2) + h) * sp


def ecef_to_geodetic(x: np.ndarray, y: np.ndarray, z: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Geodetic latitude, longitude (degrees) and height (m) of ECEF points (Bowring + 2 steps)."""
    x, y, z = (np.asarray(v, dtype=float) for v in (x, y, z))
    p = np.hypot(x, y)
    theta = np.arctan2(z * A, p * B)
    phi = np.arctan2(z + EP2 * B * np.sin(theta) ** 3, p - E2 * A * np.cos(theta) ** 3)
    for _ in range(2):  # fixed-point refinement: each step squares the (already tiny) error
        sp = np.sin(phi)
        n = A / np.sqrt(1.0 - E2 * sp * sp)
        h = p * np.cos(phi) + z * sp - A * np.sqrt(1.0 - E2 * sp * sp)
        phi = np.arctan2(z, p * (1.0 - E2 * n / (n + h)))
    sp = np.sin(phi)
    h = p * np.cos(phi) + z * sp - A * np.sqrt(1.0 - E2 * sp * sp)
    return np.degrees(phi), np.degrees(np.arctan2(y, x)), h


def enu_basis(origin: Origin) -> tuple[np.ndarray, np.ndarray]:
    """ECEF position of the origin (3,) and rotation rows (3, 3) = east, north, up unit vectors."""
    lat0, lon0 = float(origin[0]), float(origin[1])
    p0 = np.array(geodetic_to_ecef(lat0, lon0, 0.0), dtype=float)
    sp, cp = np.sin(np.radians(lat0)), np.cos(np.radians(lat0))
    sl, cl = np.sin(np.radians(lon0)), np.cos(np.radians(lon0))
    rot = np.array([[-sl, cl, 0.0], [-sp * cl, -sp * sl, cp], [cp * cl, cp * sl, sp]])
    return p0, rot


def geodetic_to_enu(lat: np.ndarray, lon: np.ndarray, h: np.ndarray, origin: Origin
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """East, north, up (m) of geodetic points in the tangent frame at origin (lat0, lon0, 0)."""
    p0, rot = enu_basis(origin)
    x, y, z = geodetic_to_ecef(lat, lon, h)
    dx, dy, dz = x - p0[0], y - p0[1], z - p0[2]
    return tuple(r[0] * dx + r[1] * dy + r[2] * dz for r in rot)  # type: ignore[return-value]


def enu_to_geodetic(e: np.ndarray, n: np.ndarray, u: np.ndarray, origin: Origin
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Geodetic latitude, longitude (degrees) and height (m) of ENU points about origin."""
    p0, rot = enu_basis(origin)
    e, n, u = (np.asarray(v, dtype=float) for v in (e, n, u))
    x, y, z = (p0[k] + rot[0, k] * e + rot[1, k] * n + rot[2, k] * u for k in range(3))
    return ecef_to_geodetic(x, y, z)


def geodetic_to_local(lat: np.ndarray, lon: np.ndarray, h: np.ndarray, origin: Origin
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local map frame (x east, y north, z = h) of geodetic points: see the module docstring."""
    x, y, _ = geodetic_to_enu(lat, lon, np.zeros_like(np.asarray(lat, dtype=float)), origin)
    return x, y, np.broadcast_to(np.asarray(h, dtype=float), np.shape(x)).copy()


class LocalToGeodetic:
    """Inverse of :func:`geodetic_to_local`, with the per-origin constants precomputed.

    In ECEF axes turned by lon0 about the pole (X' towards the origin's meridian, Y' = east),
    the foot of (x, y) is P = p0 + x·E + y·N + t·U with E = (0, 1, 0): Y' = x, and t solves the
    ellipsoid's quadratic A·t² + B(y)·t + C(x, y) = 0, whose linear terms in x and y vanish
    because E and N are tangent at p0.  On the ellipsoid the geodetic latitude is closed form,
    atan2(Z, (1 − e²)·√(X'² + Y'²)), and lon − lon0 = atan2(Y', X').  About 25 array operations.
    """

    def __init__(self, origin: Origin) -> None:
        """Precompute the quadratic's and the rotation's coefficients for this origin."""
        self.lat0, self.lon0 = float(origin[0]), float(origin[1])
        phi = np.radians(self.lat0)
        sp, cp = float(np.sin(phi)), float(np.cos(phi))
        n0 = A / np.sqrt(1.0 - E2 * sp * sp)
        px, pz = n0 * cp, n0 * (1.0 - E2) * sp  # origin in the turned axes (Y' = 0)
        ia, ib = 1.0 / A**2, 1.0 / B**2
        self.qa = cp * cp * ia + sp * sp * ib
        self.b0 = 2.0 * (px * cp * ia + pz * sp * ib)
        self.b2 = 2.0 * cp * sp * (ib - ia)
        # C = c0 + c3·x² + c5·y², stored pre-multiplied by −2 (t = −2C / (B + √(B² − 4AC)))
        self.m0 = -2.0 * (px * px * ia + pz * pz * ib - 1.0)
        self.m3 = -2.0 * ia
        self.m5 = -2.0 * (sp * sp * ia + cp * cp * ib)
        self.px, self.sp, self.cp = px, sp, cp
        k = 1.0 / (1.0 - E2)  # latitude on the ellipsoid: atan2(Z / (1 − e²), √(X'² + Y'²))
        self.kz0, self.kzy, self.kzt = pz * k, cp * k, sp * k

    def radians(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Latitude and longitude − lon0 (radians) of local horizontal points (x, y)."""
        if np.ndim(x) == 0 and np.ndim(y) == 0:  # scalars: in-place ufuncs need arrays
            lat, dlon = self.radians(np.reshape(x, 1), np.reshape(y, 1))
            return lat.reshape(()), dlon.reshape(())
        x, y = np.asarray(x), np.asarray(y)
        if x.shape != y.shape:  # broadcast_arrays only when needed: ~6 us a call saved, the
            x, y = np.broadcast_arrays(x, y)  # kernel of dem.segment_shortfall calls it often
        qb = self.b2 * y
        qb += self.b0
        m = x * x
        m *= self.m3
        yy = y * y
        yy *= self.m5
        m += yy
        m += self.m0  # m = −2·C
        d = qb * qb
        d += (2.0 * self.qa) * m
        np.sqrt(d, out=d)
        d += qb
        t = np.divide(m, d, out=m)
        xe = self.cp * t
        xe -= self.sp * y
        xe += self.px  # X'
        z = self.kzt * t
        z += self.kzy * y
        z += self.kz0  # Z / (1 − e²)
        lat = np.arctan2(z, np.hypot(xe, x, out=t), out=z)
        return lat, np.arctan2(x, xe, out=xe)

    def latlon(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Latitude and longitude (degrees) of local horizontal points (x, y)."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        lat, dlon = self.radians(x, y)
        lon = np.degrees(dlon) + self.lon0
        return np.degrees(lat), (lon + 180.0) % 360.0 - 180.0


def local_to_geodetic(x: np.ndarray, y: np.ndarray, z: np.ndarray, origin: Origin
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Latitude, longitude (degrees) and height (= z) of local map-frame points about origin."""
    lat, lon = LocalToGeodetic(origin).latlon(x, y)
    return lat, lon, np.broadcast_to(np.asarray(z, dtype=float), np.shape(lat)).copy()
