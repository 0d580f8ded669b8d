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
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from ..errors import UserError, shorten
from ..limits import MAX_RASTER_CELLS
from .wgs84 import E2, A, LocalToGeodetic, Origin, check_origin, geodetic_to_local

#: Points per block in height(): blocks stay in cache and avoid fresh page-faulted buffers.
_BLOCK = 8192
#: Largest raster (cells) for which segment_shortfall keeps a table of bilinear coefficients
#: (32 bytes a cell: 128 MiB here); above it they are computed per piece, to the same values.
_TABLE_CELLS = 1 << 22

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
        n = len(start)
        # both ends in one pixel() call (elementwise, so the same values as two calls), and
        # columns and rows side by side in (2, ·) arrays: half the NumPy calls
        col, row = self.pixel(np.concatenate([start[:, 0], start[:, 0] + delta[:, 0]]),
                              np.concatenate([start[:, 1], start[:, 1] + delta[:, 1]]))
        ends = np.concatenate([col, row]).reshape(2, 2, n)  # (col/row, start/end, segment)
        box = np.empty((2, 2, n))  # (low/high, col/row, segment): the pixel box, widened
        np.minimum(ends[:, 0], ends[:, 1], out=box[0])
        np.maximum(ends[:, 0], ends[:, 1], out=box[1])
        np.floor(box, out=box)
        box += self._box_pad
        np.maximum(box, 0.0, out=box)  # np.clip's operations, without its Python wrapper
        np.minimum(box, self._box_lim, out=box)
        box = box.astype(np.intp)
        if n and box[0].min() < 0:  # a NaN pixel (cast to INT_MIN): as the per-level fancy
            # indexing did, refuse instead of letting the flat index below wrap around
            raise IndexError("segment end with a non-finite pixel coordinate")
        span = np.maximum.reduce(np.subtract(box[1], box[0]), axis=0)
        span += 1
        level = np.ceil(np.log2(np.maximum(span, 1))).astype(np.intp)
        # every level at once: one flat gather of the four corners from the concatenated levels
        flat, first, last_row, widths = self._pyramid_flat
        shift = np.minimum(level, len(widths) - 1)
        w = widths[shift]
        box >>= shift
        rows = np.minimum(box[:, 1], last_row[shift])  # (low/high, segment)
        rows *= w
        rows += first[shift]
        cols = np.minimum(box[:, 0], w - 1)
        corners = flat.take(rows[:, None, :] + cols[None, :, :])  # (2, 2, segment)
        return np.maximum.reduce(corners.reshape(4, n), axis=0)

    @cached_property
    def _box_pad(self) -> np.ndarray:
        """upper_bound_along's widening of the floored pixel box: −1 low, +2 high."""
        return np.array([-1.0, 2.0]).reshape(2, 1, 1)

    @cached_property
    def _box_lim(self) -> np.ndarray:
        """upper_bound_along's clip of pixel columns and rows: the last column and row."""
        return np.array([self._cols - 1.0, self._rows - 1.0]).reshape(1, 2, 1)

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
        (i, j) stays there); level k + 1 the maximum of 2 × 2 blocks of level k."""
        z = np.pad(np.asarray(self.raster.elevation, dtype=float), ((0, 2), (0, 2)), mode="edge")
        rows, cols = self._rows, self._cols
        top = np.max([z[a:a + rows, b:b + cols] for a in range(3) for b in range(3)], axis=0)
        levels = [top]
        while max(levels[-1].shape) > 1:
            g = levels[-1]
            g = np.pad(g, ((0, g.shape[0] % 2), (0, g.shape[1] % 2)), mode="edge")
            levels.append(np.maximum.reduce([g[0::2, 0::2], g[1::2, 0::2], g[0::2, 1::2],
                                             g[1::2, 1::2]]))
        return levels

    @cached_property
    def _bilinear_rows(self) -> np.ndarray | None:
        """Per cell (flat index i·width + j of the padded grid) the bilinear coefficients
        (z00, z01 − z00, z10 − z00, z11 − z10 − z01 + z00) side by side, (cells, 4), evaluated
        as _bilinear_at does per piece (same operations, same order: the same values); None
        over _TABLE_CELLS cells, where the table (32 bytes a cell) would cost too much memory."""
        if self._rows * self._cols > _TABLE_CELLS:
            return None
        z00, z01, z10, z11 = self._corners
        n = len(z11)  # every cell index _steps_exact forms is below this
        z00, z01, z10 = z00[:n], z01[:n], z10[:n]
        return np.stack([z00, z01 - z00, z10 - z00, z11 - z10 - z01 + z00], axis=1)

    def _bilinear_at(self, flat: np.ndarray) -> tuple[np.ndarray, ...]:
        """z00, ex, ey, exy of the cells at flat indices: from the table when there is one
        (one gather of 32-byte rows instead of four; the four columns are then strided
        views, still ~10-25 % faster than four takes, microbenchmark), else from the corners."""
        table = self._bilinear_rows
        if table is not None:
            return tuple(table.take(flat, axis=0).T)
        z00, z01, z10, z11 = (z.take(flat) for z in self._corners)
        return z00, z01 - z00, z10 - z00, z11 - z10 - z01 + z00

    def _shortfall_block(self, start: np.ndarray, delta: np.ndarray, steps: np.ndarray,
                         offset: float) -> np.ndarray:
        """segment_shortfall of a block of segments cut into ``steps`` straight pieces each."""
        counts = steps + 1
        ends = counts.cumsum()
        first = ends - counts  # each segment's first point
        t = (np.arange(int(ends[-1])) - first.repeat(counts)) / steps.repeat(counts)
        # points (x, y, z) in segment-major order, as one (3, points) array: start + t·delta
        # by np.repeat instead of fancy indexing (same values); x, y become col, row in place
        pts = delta.T.repeat(counts, axis=1)
        pts *= t
        pts += start.T.repeat(counts, axis=1)
        col, row = self.pixel(pts[0], pts[1])
        np.minimum(np.maximum(col, 0.0, out=pts[0]), self._cols - 1.0, out=pts[0])
        np.minimum(np.maximum(row, 0.0, out=pts[1]), self._rows - 1.0, out=pts[1])
        # step q runs from point q to point q + 1: consecutive points, as views; the pairs that
        # straddle two segments (at each segment's last point) are set to −inf below.
        # A step of at most one cell stays within the 3 × 3 cell centres from its least cell:
        # its shortfall is at most their highest (the pyramid's level 0) + offset − its lowest
        # altitude; only the steps where that bound is positive are solved exactly
        low = np.minimum(pts[:, :-1], pts[:, 1:])  # least col, row, z of each step
        cell = low[:2].astype(np.intp)  # the values are ≥ 0, so astype's truncation is floor
        cell[1] *= self._cols
        cell[1] += cell[0]
        step_worst = self._pyramid[0].ravel().take(cell[1])
        step_worst += offset
        step_worst -= low[2]
        step_worst[ends[:-1] - 1] = -np.inf
        close = (step_worst > 0.0).nonzero()[0]
        if len(close):
            step_worst[close] = self._steps_exact(pts.take(close, axis=1), pts.take(close + 1, axis=1),
                                                  offset)
        return np.maximum.reduceat(step_worst, first)

    def _steps_exact(self, a: np.ndarray, b: np.ndarray, offset: float) -> np.ndarray:
        """Exact largest ground + offset − z on straight pixel steps a → b, each (3, n) of
        (col, row, z), z linear along, each step crossing at most one column and one row line.

        The fractions 0 ≤ fc, fr ≤ 1 of the step where it crosses its column and row line cut
        it into three pieces (some empty), [0, lo], [lo, hi], [hi, 1] with lo, hi the min and
        max of fc, fr; each piece lies in one cell, where the shortfall is a quadratic in the
        piece's parameter τ ∈ [0, 1]. The pieces are laid out piece-major, (3, n), so each
        piece's start and end are contiguous views of the four cut points (4, n); columns,
        rows and z are processed side by side as rows of (2 or 3, ·) arrays."""
        n = a.shape[1]
        d = b - a
        f0, f1 = np.floor(a[:2]), np.floor(b[:2])
        crosses = f0 != f1  # implies b != a
        line = np.maximum(f0, f1, out=f1)
        line -= a[:2]
        # fc, fr, 0 where the step crosses no line; the line lies between a and b, so the
        # fraction is in [0, 1] without a clip. A full divide and np.where: 1.7x faster than a
        # divide with where= from 3000 steps (the masked loop is not vectorised), equal at 300
        with np.errstate(invalid="ignore", divide="ignore"):
            line /= d[:2]
        cut = np.where(crosses, line, 0.0)
        lo = np.minimum(cut[0], cut[1])  # the sort of (0, 1, fc, fr) is (0, lo, hi, 1)
        hi = np.maximum(cut[0], cut[1], out=cut[1])
        p = np.empty((3, 4, n))  # (col/row/z, cut point a + f·d for f = 0, lo, hi, 1, step)
        p[:, 0] = a
        np.multiply(lo, d, out=p[:, 1])
        p[:, 1] += a
        np.multiply(hi, d, out=p[:, 2])
        p[:, 2] += a
        np.add(a, d, out=p[:, 3])
        pa, pb = p[:2, :3], p[:2, 1:]  # the pieces' start and end (col/row, piece, step)
        # the piece's cell, from its midpoint (at an edge cell the padded grid repeats values)
        cell = np.add(pa, pb)
        cell *= 0.5
        np.floor(cell, out=cell)
        np.minimum(cell, self._cell_lim, out=cell)
        cell = cell.astype(np.intp)
        uv0 = pa - cell
        duv = pb - pa
        u0, v0 = uv0[0].ravel(), uv0[1].ravel()
        du, dv = duv[0].ravel(), duv[1].ravel()
        flat = cell[1].ravel()
        flat *= self._width
        flat += cell[0].ravel()
        z00, ex, ey, exy = self._bilinear_at(flat)
        # s(τ) = h(τ) + offset − z(τ), τ ∈ [0, 1] over the piece: s0 + s1 τ + s2 τ², each
        # evaluated with the same operations in the same order as before (in place)
        s0 = ex * u0
        s0 += z00
        tmp = ey * v0
        s0 += tmp
        w = exy * u0
        w *= v0
        s0 += w
        s0 += offset
        s0 -= p[2, :3].ravel()
        s1 = ex * du
        np.multiply(ey, dv, out=tmp)
        s1 += tmp
        np.multiply(u0, dv, out=tmp)
        np.multiply(v0, du, out=w)
        tmp += w
        tmp *= exy
        s1 += tmp
        span = np.empty((3, n))  # fb − fa: lo − 0, hi − lo, 1 − hi
        span[0] = lo
        np.subtract(hi, lo, out=span[1])
        np.subtract(1.0, hi, out=span[2])
        span *= d[2]
        s1 -= span.ravel()
        s2 = exy * du
        s2 *= dv
        best = s0 + s1
        best += s2
        np.maximum(best, s0, out=best)
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            tau = np.multiply(s2, -2.0, out=tmp)
            np.divide(s1, tau, out=tau)  # −s1 / (2 s2), exactly
            inner = s2 < 0.0
            inner &= tau > 0.0
            inner &= tau < 1.0
            cand = np.multiply(s2, tau, out=w)
            cand += s1
            cand *= tau
            cand += s0
        np.maximum(best, cand, out=best, where=inner)
        return np.maximum.reduce(best.reshape(3, n), axis=0)

    @cached_property
    def _cell_lim(self) -> np.ndarray:
        """_steps_exact's clip of a piece's cell: the last column and row."""
        return np.array([self._cols - 1.0, self._rows - 1.0]).reshape(2, 1, 1)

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


def load_dem(path: str | Path, origin: Origin | None = None) -> RasterTerrain:
    """Load a DEM file as terrain in the local frame about ``origin`` (lat, lon); see module doc."""
    return raster_terrain(read_raster(path), origin)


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
    return raster_terrain(MATPLOTLIB_DEMS[key](), origin)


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
