"""WGS84 geodetic ↔ ECEF ↔ local east/north frames about an origin, vectorised with NumPy.

Pure NumPy, not pyproj: the formulas are closed form (geodetic → ECEF, a rotation to ENU, a
line–ellipsoid intersection) plus a Bowring start refined twice for ECEF → geodetic, which is
exact to far below a micrometre near the Earth's surface.  They run on whole arrays with no
per-call set-up cost, so they can sit inside the terrain sampler's hot loop, and the core planner
needs no PROJ install.  The tests cross-check them against pyproj.

Two frames about an origin (lat0, lon0) on the ellipsoid (h0 = 0):

* **ENU** (:func:`geodetic_to_enu`, :func:`enu_to_geodetic`): the exact Cartesian east/north/up
  frame, tangent to the ellipsoid at the origin.
* **Local map frame** (:class:`LocalFrame`, :func:`geodetic_to_local`,
  :func:`local_to_geodetic`), the frame a geographic scenario plans in: x, y are an azimuthal
  equidistant projection about the origin (on Gauss's conformal sphere of the origin, closed
  form both ways) and z is the height, passed through unchanged in whatever vertical datum the
  DEM uses (SRTM: metres above mean sea level), so the planner's "z above ground" means the
  same in the exported mission.  The frame is one to one over the whole globe but the origin's
  antipode; its scale error grows as (ρ/R)²/6 with the distance ρ from the origin, so a flight
  area must lie within MAX_FRAME_RADIUS of it (:func:`check_in_frame`), where lengths are true
  to FRAME_ACCURACY (tests/test_geo.py measures it against PROJ's geodesics: 1.0e-7 within
  5 km, 4.0e-5 within 100 km, 0.40 % within 1 000 km).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import UserError
from ..limits import FRAME_ACCURACY, MAX_FRAME_RADIUS

#: WGS84 semi-major axis (m) and flattening.
A = 6378137.0
F = 1.0 / 298.257223563
B = A * (1.0 - F)
E2 = F * (2.0 - F)  # first eccentricity squared
E = math.sqrt(E2)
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


def frame_problem(x: np.ndarray, y: np.ndarray, origin: Origin) -> str:
    """Why local points do not fit the frame ("" when they do): beyond MAX_FRAME_RADIUS of the
    origin the frame no longer holds lengths to FRAME_ACCURACY (NaN never fits)."""
    rho = np.hypot(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    if not rho.size or bool(np.all(rho <= MAX_FRAME_RADIUS)):
        return ""
    far = float(np.nanmax(rho)) if np.any(np.isfinite(rho)) else math.inf
    return (f"{far / 1e3:,.0f} km from the origin ({origin[0]:g}, {origin[1]:g}); the local"
            f" frame holds lengths to {FRAME_ACCURACY:.1%} within {MAX_FRAME_RADIUS / 1e3:,.0f}"
            f" km of it: set `origin` (or --origin) inside the flight area")


def check_in_frame(x: np.ndarray, y: np.ndarray, origin: Origin, where: str) -> None:
    """UserError naming ``where`` when local points do not fit the frame (frame_problem)."""
    problem = frame_problem(x, y, origin)
    if problem:
        raise UserError(f"{where}: {problem}")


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
    x, y = LocalFrame(origin).local(lat, lon)
    return x, y, np.broadcast_to(np.asarray(h, dtype=float), np.shape(x)).copy()


def _isometric(sin_phi: np.ndarray) -> np.ndarray:
    """Isometric latitude of the ellipsoid from sin(latitude) (±inf at the poles, quietly)."""
    with np.errstate(divide="ignore"):
        return np.arctanh(sin_phi) - E * np.arctanh(E * sin_phi)


_N3 = F / (2.0 - F)  # third flattening
#: Series from conformal to geodetic latitude in the third flattening n (Krüger's, to n⁶,
#: truncation below 1e-15 rad): the coefficients of sin 2χ, 4χ, … 12χ.
_CONFORMAL_TO_GEODETIC = (
    _N3 * (2 + _N3 * (-2 / 3 + _N3 * (-2 + _N3 * (116 / 45 + _N3 * (26 / 45 + _N3 * -2854 / 675))))),
    _N3**2 * (7 / 3 + _N3 * (-8 / 5 + _N3 * (-227 / 45 + _N3 * (2704 / 315 + _N3 * 2323 / 945)))),
    _N3**3 * (56 / 15 + _N3 * (-136 / 35 + _N3 * (-1262 / 105 + _N3 * 73814 / 2835))),
    _N3**4 * (4279 / 630 + _N3 * (-332 / 35 + _N3 * -399572 / 14175)),
    _N3**5 * (4174 / 315 + _N3 * -144838 / 6237),
    _N3**6 * 601676 / 22275,
)


def _sine_series(coefs: tuple[float, ...], angle: np.ndarray) -> np.ndarray:
    """Σ coefs[j−1]·sin(2j·angle) by Clenshaw's recurrence (one sine and one cosine)."""
    two = 2.0 * angle
    k = 2.0 * np.cos(two)
    b1 = np.zeros_like(angle)
    b2 = np.zeros_like(angle)
    for coef in reversed(coefs):
        b1, b2 = k * b1 - b2 + coef, b1
    b1 *= np.sin(two)
    return b1


class LocalFrame:
    """The local map frame about one origin, forward and inverse, with its constants precomputed.

    Two closed-form steps.  (1) Gauss's conformal sphere at the origin: radius √(M₀N₀),
    isometric latitude ψ_s = n·ψ + k, and longitude Λ with Δλ = Λ − (1 − 1/n)·sin Λ (Gauss's
    Λ = n·Δλ to third order, but periodic, so that the map has no seam on the far meridian;
    explicit in the inverse, the terrain sampler's direction).  (2) The
    azimuthal equidistant projection of that sphere about the origin's image.  Both are one to
    one, so the frame is one to one everywhere but at the origin's antipode.
    """

    def __init__(self, origin: Origin) -> None:
        """Precompute the sphere's radius, exponent and offset for this origin."""
        self.lat0, self.lon0 = float(origin[0]), float(origin[1])
        sp = math.sin(math.radians(self.lat0))
        cp2 = 1.0 - sp * sp
        self.radius = A * math.sqrt(1.0 - E2) / (1.0 - E2 * sp * sp)  # √(M₀·N₀)
        self.n = math.sqrt(1.0 + E2 * cp2 * cp2 / (1.0 - E2))
        psi0 = self.n * float(_isometric(np.float64(sp)))
        self.k = math.atanh(sp / self.n) - psi0  # Gauss: sin χ₀ = sin φ₀ / n
        self.chi0 = math.atan(math.sinh(psi0 + self.k))  # as local() computes it: (0, 0) exact
        self.sin_chi0, self.cos_chi0 = math.sin(self.chi0), math.cos(self.chi0)

    def local(self, lat: np.ndarray, lon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Local (x, y) metres of geodetic latitude and longitude (degrees)."""
        lat = np.asarray(lat, dtype=float)
        lon = np.asarray(lon, dtype=float)
        psi = _isometric(np.sin(np.radians(lat)))
        psi *= self.n
        psi += self.k
        chi = np.arctan(np.sinh(psi))
        dlon = np.radians((lon - self.lon0 + 180.0) % 360.0 - 180.0)
        m = 1.0 - 1.0 / self.n
        lam = dlon * self.n  # Λ − m·sin Λ = Δλ (Kepler's equation): two Newton steps (5e-17 rad)
        for _ in range(2):
            lam -= (lam - m * np.sin(lam) - dlon) / (1.0 - m * np.cos(lam))
        cos_chi = np.cos(chi)
        half = np.sin(lam / 2.0)
        half *= half
        half *= 2.0 * cos_chi  # cos χ · (1 − cos Λ)
        east = cos_chi * np.sin(lam)
        north = np.sin(chi - self.chi0) + self.sin_chi0 * half
        up = np.cos(chi - self.chi0) - self.cos_chi0 * half
        s = np.hypot(east, north)
        c = np.arctan2(s, up)
        antipode = s == 0.0
        scale = self.radius * np.divide(c, s, out=np.ones_like(s), where=~antipode)
        if np.any(antipode & (up < 0.0)):  # the antipode: put it due north, πR away
            north = np.where(antipode & (up < 0.0), 1.0, north)
            scale = np.where(antipode & (up < 0.0), self.radius * math.pi, scale)
        return scale * east, scale * north

    def radians(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Latitude and longitude − lon0 (radians) of local horizontal points (x, y)."""
        if np.ndim(x) == 0 and np.ndim(y) == 0:  # scalars: in-place ufuncs need arrays
            lat, dlon = self.radians(np.reshape(x, 1), np.reshape(y, 1))
            return lat.reshape(()), dlon.reshape(())
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        rho = np.hypot(x, y)
        c = rho / self.radius
        q = np.sin(c)
        np.divide(q, rho, out=q, where=rho > 0.0)  # sin(c) / ρ
        q[rho == 0.0] = 1.0 / self.radius
        cc = np.cos(c)
        east = q * x
        north = q * y
        xp = cc * self.cos_chi0
        xp -= north * self.sin_chi0
        zp = cc * self.sin_chi0
        zp += north * self.cos_chi0
        horizontal = np.hypot(xp, east)
        lam = np.arctan2(east, xp)
        with np.errstate(divide="ignore"):
            psi = np.arcsinh(zp / horizontal)  # isometric latitude on the sphere (tan χ = Z/H)
        psi -= self.k
        psi /= self.n
        chi = np.arctan(np.sinh(psi))  # the ellipsoid's conformal latitude
        lat = _sine_series(_CONFORMAL_TO_GEODETIC, chi)
        lat += chi
        dlon = np.sin(lam)
        dlon *= self.n - 1.0
        dlon /= -self.n
        dlon += lam
        return lat, dlon

    def latlon(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Latitude and longitude (degrees) of local horizontal points (x, y)."""
        lat, dlon = self.radians(x, y)
        lon = np.degrees(dlon) + self.lon0
        return np.degrees(lat), (lon + 180.0) % 360.0 - 180.0


#: The inverse direction's historical name (terrain, readers and figures use it).
LocalToGeodetic = LocalFrame


def local_to_geodetic(x: np.ndarray, y: np.ndarray, z: np.ndarray, origin: Origin
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Latitude, longitude (degrees) and height (= z) of local map-frame points about origin."""
    lat, lon = LocalFrame(origin).latlon(x, y)
    return lat, lon, np.broadcast_to(np.asarray(z, dtype=float), np.shape(lat)).copy()
