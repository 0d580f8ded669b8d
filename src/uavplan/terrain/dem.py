"""Digital elevation models as terrain: GeoTIFF / SRTM .hgt via rasterio, sampled bilinearly.

:class:`RasterTerrain` answers ``height(x, y)`` in the scenario's local metric frame (see
:mod:`uavplan.geo`): each query point is mapped to fractional pixel coordinates and the four
surrounding cell-centre values are blended bilinearly, so the surface is exact at cell centres
and on planes.  The mapping depends on the raster's CRS:

* geographic WGS84 (EPSG:4326, e.g. SRTM): local (x, y) → latitude/longitude with the exact
  closed-form inverse of the local map frame about ``origin`` → pixel, all in NumPy.  No
  approximation is involved, so the horizontal error is floating-point round-off (~1e-9 m);
* any other CRS with an ``origin``: local → WGS84 (NumPy) → raster CRS (pyproj) → pixel; exact
  but slower (PROJ is called per query batch);
* a projected CRS without an ``origin``: the local frame *is* the raster's CRS, shifted so the
  raster's south-west corner is (0, 0) (``crs_offset`` holds the shift); metres only.

Queries outside the raster take the value at the nearest edge cell; nodata cells (and cells of
±inf, treated as nodata) are NaN, so a
query touching one (or a NaN query) returns NaN.  :meth:`RasterTerrain.check_area` checks a flight area
up front and raises :class:`~uavplan.errors.UserError` if it leaves the raster or touches
nodata, which keeps both cases out of the planner.
"""

from __future__ import annotations

import math
import os
import stat
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import UserError, shorten
from ..limits import MAX_RASTER_CELLS
from .wgs84 import E2, A, LocalToGeodetic, Origin, check_origin, geodetic_to_local

#: Points per block in height(): blocks stay in cache and avoid fresh page-faulted buffers.
_BLOCK = 8192

Affine6 = tuple[float, float, float, float, float, float]  # a, b, c, d, e, f (GDAL order)


@dataclass(frozen=True, eq=False)
class GeoRaster:
    """An elevation grid with its georeferencing: row 0 is north, cell (i, j) centred at
    ``transform * (j + 0.5, i + 0.5)``; ``transform`` maps (col, row) of cell corners to CRS x, y."""

    elevation: np.ndarray  # (rows, cols), float, NaN where nodata
    transform: Affine6  # x = a·col + b·row + c ;  y = d·col + e·row + f
    crs: str  # e.g. "EPSG:4326"
    source: str  # file name (for messages)


def _inverse(t: Affine6) -> Affine6:
    """Inverse of an affine map given as (a, b, c, d, e, f)."""
    a, b, c, d, e, f = t
    det = a * e - b * d
    ia, ib, id_, ie = e / det, -b / det, -d / det, a / det
    return ia, ib, -(ia * c + ib * f), id_, ie, -(id_ * c + ie * f)


def _is_wgs84_geographic(crs: str) -> bool:
    """True for WGS84 longitude/latitude in degrees (EPSG:4326 or an equivalent definition)."""
    from pyproj import CRS

    c = CRS.from_user_input(crs)
    return c.is_geographic and c.equals(CRS.from_epsg(4326), ignore_axis_order=True)


class _LocalToCrs:
    """Local frame → WGS84 (NumPy) → a raster CRS (PROJ); picklable (PROJ rebuilt on load)."""

    def __init__(self, origin: Origin, crs: str) -> None:
        """Remember the origin and target CRS; build the transformer."""
        self.origin, self.crs = origin, crs
        self.__setstate__((origin, crs))

    def __getstate__(self) -> tuple[Origin, str]:
        """Only the origin and CRS travel; the PROJ object is rebuilt."""
        return self.origin, self.crs

    def __setstate__(self, state: tuple[Origin, str]) -> None:
        """Rebuild the converters."""
        from pyproj import Transformer

        self.origin, self.crs = state
        self._geo = LocalToGeodetic(self.origin)
        self._tr = Transformer.from_crs("EPSG:4326", self.crs, always_xy=True)

    def __call__(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Raster-CRS coordinates of local points."""
        lat, lon = self._geo.latlon(x, y)
        return self._tr.transform(lon, lat)


@dataclass(eq=False)
class RasterTerrain:
    """Ground height from a raster, bilinear between cell centres, in the local metric frame."""

    raster: GeoRaster
    resolution: float  # metres: the smaller cell side, at the raster's poleward edge if geographic
    origin: Origin | None  # WGS84 (lat, lon) of the local frame's origin, None for a CRS frame
    crs_offset: tuple[float, float] = (0.0, 0.0)  # CRS (x, y) of local (0, 0) without an origin
    bounds: tuple[float, float, float, float] | None = field(default=None)
    _to_crs: _LocalToCrs | None = None
    _geo: LocalToGeodetic | None = None

    def __post_init__(self) -> None:
        """Precompute the pixel mapping constants, the padded grid and the covered local box."""
        z = np.asarray(self.raster.elevation, dtype=float)
        self._rows, self._cols = z.shape
        # One edge-replicated extra column and row, so the right/lower neighbour of any clamped
        # cell exists; four shifted flat views give the four corners with one index array.
        zp = np.pad(z, ((0, 1), (0, 1)), mode="edge")
        w = self._cols + 1
        flat = zp.ravel()
        self._width = w
        self._corners = (flat, flat[1:], flat[w:], flat[w + 1:])
        # Pixel coordinates with cell centres at integers: shift GDAL's corner convention by ½.
        ia, ib, ic, id_, ie, if_ = _inverse(self.raster.transform)
        ic, if_ = ic - 0.5, if_ - 0.5
        self._inv = (ia, ib, ic, id_, ie, if_)
        if self._geo is not None:  # fold degrees and lon0 into the affine (applied to radians)
            k = 180.0 / math.pi
            lon0 = self._geo.lon0
            self._inv_rad = (ia * k, ib * k, ia * lon0 + ic, id_ * k, ie * k, id_ * lon0 + if_)
        if self.bounds is None:
            self.bounds = self._inscribed_box()

    def __reduce__(self) -> tuple:
        """Pickle only the inputs (for process pools / Dask); derived arrays are rebuilt."""
        return (RasterTerrain, (self.raster, self.resolution, self.origin, self.crs_offset,
                                self.bounds, self._to_crs, self._geo))

    def __repr__(self) -> str:
        """Short description: source, shape, origin, resolution."""
        return (f"RasterTerrain({self.raster.source!r}, {self._rows}×{self._cols} cells, "
                f"origin={self.origin}, resolution={self.resolution:.1f} m)")

    # ---- mapping -------------------------------------------------------------------------
    def pixel(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fractional (col, row) of local points, cell centres at integers, row 0 north."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        if self._geo is not None:  # WGS84 geographic raster: exact closed form, NumPy only
            lat, dlon = self._geo.radians(x, y)
            ia, ib, ic, id_, ie, if_ = self._inv_rad
            if ib == 0.0 and id_ == 0.0:  # north-up raster: separable
                dlon *= ia
                dlon += ic
                lat *= ie
                lat += if_
                return dlon, lat
            return ia * dlon + ib * lat + ic, id_ * dlon + ie * lat + if_
        if self._to_crs is not None:  # other CRS with an origin: via WGS84 and PROJ
            u, v = self._to_crs(x, y)
        else:
            u, v = x + self.crs_offset[0], y + self.crs_offset[1]
        ia, ib, ic, id_, ie, if_ = self._inv
        return ia * u + ib * v + ic, id_ * u + ie * v + if_

    def local_of_pixel(self, col: np.ndarray, row: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Local (x, y) of fractional pixel coordinates (cell centres at integers)."""
        a, b, c, d, e, f = self.raster.transform
        cc, rr = np.asarray(col, dtype=float) + 0.5, np.asarray(row, dtype=float) + 0.5
        u, v = a * cc + b * rr + c, d * cc + e * rr + f
        if self.origin is None:
            return u - self.crs_offset[0], v - self.crs_offset[1]
        if self._geo is not None:
            lat, lon = v, u
        else:
            from pyproj import Transformer

            tr = Transformer.from_crs(self.raster.crs, "EPSG:4326", always_xy=True)
            lon, lat = tr.transform(u, v)
        x, y, _ = geodetic_to_local(lat, lon, 0.0, self.origin)
        return x, y

    # ---- sampling ------------------------------------------------------------------------
    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Ground height at local points of any broadcastable shapes (bilinear, vectorised)."""
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        shape = x.shape
        xf, yf = x.ravel(), y.ravel()
        out = np.empty(xf.size)
        with np.errstate(invalid="ignore"):  # NaN queries give NaN heights, quietly
            for s in range(0, xf.size, _BLOCK):
                out[s:s + _BLOCK] = self._sample(*self.pixel(xf[s:s + _BLOCK],
                                                             yf[s:s + _BLOCK]))
        return out.reshape(shape)

    def _sample(self, col: np.ndarray, row: np.ndarray) -> np.ndarray:
        """Bilinear blend of the four cell centres around (col, row), clamped to the raster."""
        col = np.minimum(np.maximum(col, 0.0, out=col), self._cols - 1.0, out=col)
        row = np.minimum(np.maximum(row, 0.0, out=row), self._rows - 1.0, out=row)
        j = col.astype(np.intp)
        i = row.astype(np.intp)
        col -= j  # fractional parts
        row -= i
        i *= self._width
        i += j
        z00, z01, z10, z11 = self._corners
        a = np.take(z00, i, mode="clip")  # clip: a NaN query gives NaN, not an IndexError
        b = np.take(z01, i, mode="clip")
        c = np.take(z10, i, mode="clip")
        d = np.take(z11, i, mode="clip")
        b -= a  # b − a
        d -= c
        d -= b  # d − c − b + a
        c -= a  # c − a
        d *= col
        c += d
        c *= row
        b *= col
        a += b
        a += c
        return a

    def segment_shortfall(self, start: np.ndarray, delta: np.ndarray, offset: float
                          ) -> np.ndarray:
        """Exact largest ground + offset − z along each segment start + t·delta (M, 3).

        The bilinear surface is a quadratic in t between the segment's crossings of the grid
        lines, and z is linear, so the largest shortfall sits at a crossing, an end, or the
        stationary point of one of those quadratics. The segment is cut into steps of at most
        one cell, each treated as straight in pixel space (the local frame maps to the raster's
        grid slightly nonlinearly: over a cell the chord misses the true image by ~1e-6 px, a
        few micrometres), so every step crosses at most one column and one row line. Segments
        that clear the max-pyramid's bound (upper_bound_along) are not cut at all.
        """
        lowest = np.minimum(start[:, 2], start[:, 2] + delta[:, 2])
        worst = self.upper_bound_along(start[:, :2], delta[:, :2]) + offset - lowest
        todo = (worst > 0.0).nonzero()[0]  # the others clear the highest cell they pass
        if len(todo) == 0:
            return worst
        a, d = (start, delta) if len(todo) == len(start) else (start[todo], delta[todo])
        horizontal = np.hypot(d[:, 0], d[:, 1])
        steps = np.maximum(1, np.ceil(horizontal / self.resolution).astype(np.int64))
        # blocks of about _BLOCK steps; cumsum is monotone, so each block is a slice
        block = steps.cumsum() // _BLOCK
        edges = [0, *(np.flatnonzero(block[1:] != block[:-1]) + 1).tolist(), len(todo)]
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            worst[todo[lo:hi]] = self._shortfall_block(a[lo:hi], d[lo:hi], steps[lo:hi], offset)
        return worst

    def upper_bound_along(self, start: np.ndarray, delta: np.ndarray) -> np.ndarray:
        """An upper bound of the ground anywhere on each segment (M, 2): the largest cell of a
        max-pyramid level at which the segment's pixel box spans at most 2 × 2 blocks."""
        from . import dem_kernel  # here, not at the top: numba takes tenths of a second to import

        # both ends in one pixel() call (elementwise, so the same values as two calls)
        col, row = self.pixel(np.concatenate([start[:, 0], start[:, 0] + delta[:, 0]]),
                              np.concatenate([start[:, 1], start[:, 1] + delta[:, 1]]))
        flat, first, last_row, widths = self._pyramid_flat
        bound, undefined = dem_kernel.segment_bound(col, row, flat, first, last_row, widths,
                                                    self._cols - 1.0, self._rows - 1.0)
        if undefined:
            raise IndexError("segment end with a non-finite pixel coordinate")
        return bound

    @cached_property
    def _pyramid_flat(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The _pyramid's levels raveled end to end, with each level's first flat index, last
        row index and width (for upper_bound_along's one-gather lookup); _pyramid becomes
        views into it, so the pyramid is held once."""
        levels = self._pyramid
        first = np.cumsum([0] + [g.size for g in levels[:-1]]).astype(np.intp)
        last_row = np.array([g.shape[0] - 1 for g in levels], dtype=np.intp)
        widths = np.array([g.shape[1] for g in levels], dtype=np.intp)
        flat = np.concatenate([g.ravel() for g in levels])
        self.__dict__["_pyramid"] = [flat[f:f + g.size].reshape(g.shape)
                                     for f, g in zip(first.tolist(), levels, strict=True)]
        return flat, first, last_row, widths

    @cached_property
    def _pyramid(self) -> list[np.ndarray]:
        """Max-pyramid of the elevation: level 0 holds, per cell (i, j), the maximum of the
        3 × 3 cell centres from (i, j), so it bounds the bilinear surface anywhere in the two
        bilinear cells each way from (i, j) (a step of at most one cell starting in cell
        (i, j) stays there); level k + 1 the maximum of 2 × 2 blocks of level k. A nodata
        cell bounds nothing (+inf, not NaN): the segments and steps near one are solved from
        their own cells, so a void outside the area cannot turn their shortfall into NaN."""
        z = np.pad(np.asarray(self.raster.elevation, dtype=float), ((0, 2), (0, 2)), mode="edge")
        z[np.isnan(z)] = np.inf
        rows, cols = self._rows, self._cols
        top = np.max([z[a:a + rows, b:b + cols] for a in range(3) for b in range(3)], axis=0)
        levels = [top]
        while max(levels[-1].shape) > 1:
            g = levels[-1]
            g = np.pad(g, ((0, g.shape[0] % 2), (0, g.shape[1] % 2)), mode="edge")
            levels.append(np.maximum.reduce([g[0::2, 0::2], g[1::2, 0::2], g[0::2, 1::2],
                                             g[1::2, 1::2]]))
        return levels

    def _shortfall_block(self, start: np.ndarray, delta: np.ndarray, steps: np.ndarray,
                         offset: float) -> np.ndarray:
        """segment_shortfall of a block of segments cut into ``steps`` straight pieces each.

        A step of at most one cell stays within the 3 × 3 cell centres from its least cell: its
        shortfall is at most their highest (the pyramid's level 0) + offset − its lowest
        altitude, and only the steps where that bound is positive are solved exactly, each cut
        at its column and row line into pieces within one cell (dem_kernel.steps_worst)."""
        from . import dem_kernel  # here, not at the top: numba takes tenths of a second to import

        pts = dem_kernel.step_points(start, delta, steps)  # (3, points), segment after segment
        col, row = self.pixel(pts[0], pts[1])
        level0 = self._pyramid_flat[0][:self._rows * self._cols]
        return dem_kernel.steps_worst(col, row, pts[2], steps, level0, self._corners[0],
                                      self._cols, self._width, self._cols - 1.0,
                                      self._rows - 1.0, offset)

    # ---- coverage ------------------------------------------------------------------------
    def _pixel_box(self, xmin: float, xmax: float, ymin: float, ymax: float
                   ) -> tuple[float, float, float, float]:
        """Pixel-space bounding box (col0, col1, row0, row1) of a local rectangle's outline."""
        s = np.linspace(0.0, 1.0, 65)
        xs = np.concatenate([xmin + (xmax - xmin) * s, np.full(65, xmax),
                             xmax - (xmax - xmin) * s, np.full(65, xmin)])
        ys = np.concatenate([np.full(65, ymin), ymin + (ymax - ymin) * s,
                             np.full(65, ymax), ymax - (ymax - ymin) * s])
        col, row = self.pixel(xs, ys)
        return float(col.min()), float(col.max()), float(row.min()), float(row.max())

    def coverage_problem(self, xmin: float, xmax: float, ymin: float, ymax: float) -> str | None:
        """Why the raster cannot serve this local rectangle (outside, nodata), or None if it can."""
        c0, c1, r0, r1 = self._pixel_box(xmin, xmax, ymin, ymax)
        tol = 1e-6  # pixels: round-off at an area that ends exactly on the last cell centre
        if c0 < -tol or r0 < -tol or c1 > self._cols - 1 + tol or r1 > self._rows - 1 + tol:
            return (f"the area x∈[{xmin:g}, {xmax:g}] m, y∈[{ymin:g}, {ymax:g}] m leaves the "
                    f"raster (covered: x∈[{self.bounds[0]:.1f}, {self.bounds[1]:.1f}], "
                    f"y∈[{self.bounds[2]:.1f}, {self.bounds[3]:.1f}])")
        j0, i0 = max(int(math.floor(c0 + tol)), 0), max(int(math.floor(r0 + tol)), 0)
        # the +1 neighbour is read even at weight 0 (and NaN·0 is NaN), so it must be valid too
        j1 = min(int(math.floor(c1)) + 1, self._cols - 1)
        i1 = min(int(math.floor(r1)) + 1, self._rows - 1)
        window = np.asarray(self.raster.elevation)[i0:i1 + 1, j0:j1 + 1]
        bad = int(np.count_nonzero(np.isnan(window)))
        if bad:
            return (f"the area x∈[{xmin:g}, {xmax:g}] m, y∈[{ymin:g}, {ymax:g}] m touches "
                    f"{bad} nodata cell(s)")
        return None

    def covers(self, xmin: float, xmax: float, ymin: float, ymax: float) -> bool:
        """True if every point of the local rectangle has a height from valid cells only."""
        return self.coverage_problem(xmin, xmax, ymin, ymax) is None

    def check_area(self, xmin: float, xmax: float, ymin: float, ymax: float) -> None:
        """Raise UserError naming the raster file if the local rectangle is not fully covered."""
        problem = self.coverage_problem(xmin, xmax, ymin, ymax)
        if problem:
            raise UserError(f"{self.raster.source}: {problem}")

    def _inscribed_box(self) -> tuple[float, float, float, float]:
        """Largest local axis-aligned box inside the cell-centre footprint (edges sampled)."""
        s = np.linspace(0.0, 1.0, 257)
        nc, nr = self._cols - 1.0, self._rows - 1.0
        west = self.local_of_pixel(np.zeros_like(s), s * nr)[0]
        east = self.local_of_pixel(np.full_like(s, nc), s * nr)[0]
        north = self.local_of_pixel(s * nc, np.zeros_like(s))[1]
        south = self.local_of_pixel(s * nc, np.full_like(s, nr))[1]
        xs, ys = (float(west.max()), float(east.min())), (float(south.max()), float(north.min()))
        return min(xs), max(xs), min(ys), max(ys)


def _cell_metres(raster: GeoRaster, geographic: bool) -> float:
    """Smaller cell side in metres; for degrees, at the raster's poleward edge (the narrowest)."""
    a, b, c, d, e, f = raster.transform
    du, dv = math.hypot(a, d), math.hypot(b, e)
    if not geographic:
        return min(du, dv)
    rows = raster.elevation.shape[0]
    lats = [f, f + e * rows]
    lat = math.radians(max(abs(v) for v in lats))
    w = math.sqrt(1.0 - E2 * math.sin(lat) ** 2)
    n_radius = A / w  # prime vertical
    m_radius = A * (1.0 - E2) / w**3  # meridian
    return min(math.radians(du) * n_radius * math.cos(lat), math.radians(dv) * m_radius)


def raster_terrain(raster: GeoRaster, origin: Origin | None = None) -> RasterTerrain:
    """A RasterTerrain over ``raster``; a geographic raster without an origin uses its centre.
    UserError naming the raster when it has no valid cell or a singular or non-finite
    geotransform."""
    if not np.isfinite(raster.elevation).any():
        raise UserError(f"{raster.source}: the raster has no valid elevation cells")
    a, b, c, d, e, f = raster.transform
    det = a * e - b * d
    if not (all(math.isfinite(v) for v in raster.transform) and math.isfinite(det)
            and det != 0.0 and math.isfinite(1.0 / det)):
        raise UserError(f"{raster.source}: the raster's geotransform {raster.transform} is"
                        f" singular or not finite (no cell size)")
    from pyproj import CRS

    crs = CRS.from_user_input(raster.crs)
    wgs84 = _is_wgs84_geographic(raster.crs)
    rows, cols = raster.elevation.shape
    if origin is None and crs.is_geographic:
        lon_c, lat_c = a * cols / 2 + b * rows / 2 + c, d * cols / 2 + e * rows / 2 + f
        if not wgs84:
            from pyproj import Transformer

            lon_c, lat_c = Transformer.from_crs(crs, "EPSG:4326", always_xy=True).transform(
                lon_c, lat_c)
        origin = check_origin(lat_c, lon_c, where=f"{raster.source}: the raster's centre")
    res = _cell_metres(raster, crs.is_geographic)
    if origin is None:
        xs = [c, a * cols + c, b * rows + c, a * cols + b * rows + c]
        ys = [f, d * cols + f, e * rows + f, d * cols + e * rows + f]
        return RasterTerrain(raster, res, None, crs_offset=(min(xs), min(ys)))
    origin = (float(origin[0]), float(origin[1]))
    geo = LocalToGeodetic(origin)
    if wgs84:
        return RasterTerrain(raster, res, origin, _geo=geo)
    return RasterTerrain(raster, res, origin, _to_crs=_LocalToCrs(origin, raster.crs))


def read_raster(path: str | Path) -> GeoRaster:
    """Band 1 of a GeoTIFF / SRTM .hgt / any GDAL raster, nodata and ±inf cells as NaN (nodata);
    UserError if it is not a regular file, unreadable, or over MAX_RASTER_CELLS cells."""
    import rasterio
    from rasterio.errors import NotGeoreferencedWarning, RasterioError

    p = Path(path)
    shown = shorten(str(p))
    try:
        info = os.stat(p)
    except FileNotFoundError:
        raise UserError(f"{shown}: DEM file not found") from None
    except OSError as exc:
        raise UserError(f"{shown}: cannot read the DEM file: {exc.strerror or exc}") from None
    if not stat.S_ISREG(info.st_mode):
        raise UserError(f"{shown}: the DEM must be a regular file (not a folder, pipe or"
                        f" device)")
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", NotGeoreferencedWarning)
            src = rasterio.open(p)
        with src:
            if src.crs is None:
                raise UserError(f"{shown}: the raster has no coordinate reference system")
            if any(issubclass(w.category, NotGeoreferencedWarning) for w in caught):
                raise UserError(f"{shown}: the raster has no geotransform (it is not"
                                f" georeferenced)")
            if src.width * src.height > MAX_RASTER_CELLS:
                raise UserError(f"{shown}: {src.height} x {src.width} cells is over the limit"
                                f" of {MAX_RASTER_CELLS} cells")
            band = src.read(1, masked=True)
            t = src.transform
            crs = src.crs.to_wkt()
    except (RasterioError, ValueError, MemoryError) as exc:
        raise UserError(f"{shown}: cannot read the raster ({exc})") from None
    z = np.ma.filled(band.astype(float), np.nan)
    z[~np.isfinite(z)] = np.nan  # ±inf cells are no heights: nodata
    return GeoRaster(z, (t.a, t.b, t.c, t.d, t.e, t.f), crs, shown)


#: Terrains already loaded, by (source, file stamp, origin), newest last: a replan re-reads its
#: scenario file under a deadline (jacksboro's DEM took 10 ms of CPU each time); RasterTerrain
#: is not changed after it is made (its pyramids are built once, lazily), so it can be shared.
_LOADED: dict[tuple[Any, ...], RasterTerrain] = {}
LOADED_KEEP = 4


def _memo(key: tuple[Any, ...], load: Callable[[], RasterTerrain]) -> RasterTerrain:
    """The terrain loaded under ``key`` before, or ``load()`` kept for next time."""
    if key not in _LOADED:
        _LOADED[key] = load()
        while len(_LOADED) > LOADED_KEEP:
            del _LOADED[next(iter(_LOADED))]
    return _LOADED[key]


def load_dem(path: str | Path, origin: Origin | None = None) -> RasterTerrain:
    """Load a DEM file as terrain in the local frame about ``origin`` (lat, lon); see module doc.
    A file loaded before and not changed since (same size and modification time) is reused."""
    try:
        info = Path(path).stat()
        stamp: tuple[Any, ...] = (str(Path(path).resolve()), info.st_mtime_ns, info.st_size)
    except OSError:  # read_raster names the file
        return raster_terrain(read_raster(path), origin)
    return _memo(("file", *stamp, origin), lambda: raster_terrain(read_raster(path), origin))


# ---- matplotlib's Jacksboro sample ------------------------------------------------------------

def load_matplotlib_jacksboro() -> GeoRaster:
    """The SRTM-3 excerpt matplotlib ships (344×403 cells of 3″, lon −84.414…−84.078).

    The npz's xmin/xmax and ymin/ymax are cell *edges*: (xmax − xmin)/dx = 403.000 = the
    column count (centres would give 402), and the edges fall on half-multiples of 3″, so the
    centres sit on SRTM's whole 3″ grid.  Its ``ymin`` is the north edge (row 0 is north).
    """
    from matplotlib import cbook

    try:
        with cbook.get_sample_data("jacksboro_fault_dem.npz") as data:
            z = np.asarray(data["elevation"], dtype=float)
            west, north = float(data["xmin"]), float(data["ymin"])
            dx, dy = float(data["dx"]), float(data["dy"])
    except (OSError, KeyError) as exc:
        raise UserError(f"matplotlib sample data jacksboro_fault_dem.npz: {exc}") from None
    return GeoRaster(z, (dx, 0.0, west, 0.0, -dy, north), "EPSG:4326",
                     "matplotlib:jacksboro_fault_dem.npz")


#: Terrain rasters matplotlib ships as sample data, by the name a scenario uses.
MATPLOTLIB_DEMS = {"jacksboro": load_matplotlib_jacksboro}


def load_matplotlib_dem(name: str, origin: Origin | None = None) -> RasterTerrain:
    """A matplotlib sample DEM ("jacksboro") as terrain about ``origin`` (default: its centre)."""
    key = name.removesuffix("_fault_dem.npz")
    if key not in MATPLOTLIB_DEMS:
        raise UserError(f"matplotlib:{name}: unknown sample DEM; available: "
                        f"{', '.join(MATPLOTLIB_DEMS)}")
    return _memo(("matplotlib", key, origin),
                 lambda: raster_terrain(MATPLOTLIB_DEMS[key](), origin))


def write_geotiff(path: str | Path, raster: GeoRaster, nodata: float | None = None) -> Path:
    """Write a GeoRaster as a single-band float32 GeoTIFF (NaN stored as ``nodata`` if given)."""
    import rasterio
    from rasterio.transform import Affine

    z = np.asarray(raster.elevation, dtype=np.float32)
    if nodata is not None:
        z = np.where(np.isnan(z), np.float32(nodata), z)
    p = Path(path)
    profile = dict(driver="GTiff", height=z.shape[0], width=z.shape[1], count=1,
                   dtype="float32", crs=raster.crs, transform=Affine(*raster.transform),
                   nodata=nodata)
    with rasterio.open(p, "w", **profile) as dst:
        dst.write(z, 1)
    return p
