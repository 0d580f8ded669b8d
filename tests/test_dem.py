"""DEM terrain: exact at cell centres and on planes, GeoTIFF / .hgt through rasterio, nodata."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest
import rasterio
from matplotlib import cbook
from rasterio.transform import Affine

from uavplan.errors import UserError
from uavplan.terrain import dem
from uavplan.terrain import wgs84 as geo

ORIGIN = (36.60, -84.25)  # inside the Jacksboro excerpt, off its centre


@pytest.fixture(scope="module")
def raw() -> dict[str, np.ndarray]:
    """matplotlib's raw Jacksboro arrays, read independently of uavplan."""
    with cbook.get_sample_data("jacksboro_fault_dem.npz") as d:
        return {k: np.asarray(d[k]) for k in d.files}


@pytest.fixture(scope="module")
def jacksboro() -> dem.RasterTerrain:
    """The Jacksboro DEM as terrain about ORIGIN."""
    return dem.load_matplotlib_dem("jacksboro", ORIGIN)


def _cell_centres_local(raw: dict[str, np.ndarray], rows: np.ndarray, cols: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Local x, y of Jacksboro cell centres from the npz's own edges (row 0 at the north edge)."""
    lon = float(raw["xmin"]) + (cols + 0.5) * float(raw["dx"])
    lat = float(raw["ymin"]) - (rows + 0.5) * float(raw["dy"])
    x, y, _ = geo.geodetic_to_local(lat, lon, 0.0, ORIGIN)
    return x, y


def test_jacksboro_edges_are_cell_edges(raw: dict[str, np.ndarray]) -> None:
    """(xmax − xmin)/dx equals the column count and (north − south)/dy the row count."""
    rows, cols = raw["elevation"].shape
    assert (raw["xmax"] - raw["xmin"]) / raw["dx"] == pytest.approx(cols, abs=1e-6)
    assert (raw["ymin"] - raw["ymax"]) / raw["dy"] == pytest.approx(rows, abs=1e-6)


def test_heights_equal_raw_array_at_every_cell_centre(raw, jacksboro) -> None:
    """Sampling at the local coordinates of all 138 632 cell centres returns elevation[i, j]."""
    rows, cols = np.indices(raw["elevation"].shape)
    x, y = _cell_centres_local(raw, rows, cols)
    z = jacksboro.height(x, y)
    assert np.abs(z - raw["elevation"]).max() < 1e-6


def test_north_is_row_zero(raw, jacksboro) -> None:
    """The northernmost cell row is sampled at the largest y (no flipped raster)."""
    x, y = _cell_centres_local(raw, np.array([0, 343]), np.array([200, 200]))
    assert y[0] > y[1]
    assert jacksboro.height(x[0], y[0]) == pytest.approx(raw["elevation"][0, 200], abs=1e-6)


def test_between_centres_is_bilinear(raw, jacksboro) -> None:
    """Midway between four centres the height is their mean; it stays within their range."""
    e = raw["elevation"].astype(float)
    lon = float(raw["xmin"]) + 101.0 * float(raw["dx"])  # edge between columns 100 and 101
    lat = float(raw["ymin"]) - 51.0 * float(raw["dy"])  # edge between rows 50 and 51
    x, y, _ = geo.geodetic_to_local(lat, lon, 0.0, ORIGIN)
    assert jacksboro.height(x, y) == pytest.approx(e[50:52, 100:102].mean(), abs=1e-6)


def test_broadcasting_and_shape(jacksboro) -> None:
    """height() broadcasts (N, 1) against (1, M) and returns (N, M)."""
    z = jacksboro.height(np.linspace(-100, 100, 4)[:, None], np.linspace(-50, 50, 3)[None, :])
    assert z.shape == (4, 3) and np.isfinite(z).all()


def test_satisfies_the_terrain_protocol(jacksboro) -> None:
    """RasterTerrain is a uavplan.terrain.Terrain with a metric resolution and bounds."""
    from uavplan.terrain.ground import Terrain

    assert isinstance(jacksboro, Terrain)
    # 3″ of longitude at 36.73° N is ~74.4 m, 3″ of latitude ~92.5 m
    assert 74.0 < jacksboro.resolution < 75.0
    xmin, xmax, ymin, ymax = jacksboro.bounds
    assert xmin < -14_000 and xmax > 14_000 and ymin < -15_000 and ymax > 14_000
    assert jacksboro.covers(xmin, xmax, ymin, ymax)
    assert not jacksboro.covers(xmin - 100, xmax, ymin, ymax)


def test_coverage_errors_name_the_file(jacksboro) -> None:
    """An area leaving the raster raises UserError naming the source and the covered box."""
    with pytest.raises(UserError, match=r"jacksboro_fault_dem\.npz: .*leaves the raster"):
        jacksboro.check_area(-20_000, 0, 0, 1000)
    jacksboro.check_area(-5000, 5000, -5000, 5000)


def test_geotiff_round_trip_is_identical(tmp_path: Path, jacksboro) -> None:
    """Jacksboro written as a GeoTIFF loads back through rasterio with identical heights."""
    path = dem.write_geotiff(tmp_path / "jacksboro.tif", dem.load_matplotlib_jacksboro())
    with rasterio.open(path) as src:
        assert src.crs.to_epsg() == 4326
        assert src.transform.c == pytest.approx(-84.41375) and src.transform.e < 0
    t = dem.load_dem(path, ORIGIN)
    assert np.array_equal(t.raster.elevation, jacksboro.raster.elevation)
    rng = np.random.default_rng(3)
    x, y = rng.uniform(-8000, 8000, 5000), rng.uniform(-8000, 8000, 5000)
    assert np.abs(t.height(x, y) - jacksboro.height(x, y)).max() < 1e-9
    assert t.bounds == pytest.approx(jacksboro.bounds, abs=1e-6)


def _write(path: Path, z: np.ndarray, transform: Affine, crs: str, nodata=None) -> Path:
    """A single-band float64 GeoTIFF."""
    with rasterio.open(path, "w", driver="GTiff", height=z.shape[0], width=z.shape[1], count=1,
                       dtype="float64", crs=crs, transform=transform, nodata=nodata) as dst:
        dst.write(z, 1)
    return path


def test_exact_on_a_plane_in_a_projected_crs(tmp_path: Path) -> None:
    """A UTM plane z = 300 + 0.02·E − 0.05·N is reproduced exactly anywhere inside the centres."""
    e0, n0, cell = 500_000.0, 4_050_000.0, 30.0
    rows, cols = 60, 80
    r, c = np.indices((rows, cols))
    east, north = e0 + (c + 0.5) * cell, n0 - (r + 0.5) * cell
    path = _write(tmp_path / "plane.tif", 300 + 0.02 * east - 0.05 * north,
                  Affine(cell, 0, e0, 0, -cell, n0), "EPSG:32617")
    t = dem.load_dem(path)  # no origin: the CRS shifted so the south-west corner is (0, 0)
    assert t.origin is None and t.crs_offset == (e0, n0 - rows * cell)
    assert t.resolution == pytest.approx(cell)
    xmin, xmax, ymin, ymax = t.bounds
    assert (xmin, xmax) == pytest.approx((15.0, cols * cell - 15.0))
    rng = np.random.default_rng(4)
    x, y = rng.uniform(xmin, xmax, 10_000), rng.uniform(ymin, ymax, 10_000)
    want = 300 + 0.02 * (x + t.crs_offset[0]) - 0.05 * (y + t.crs_offset[1])
    assert np.abs(t.height(x, y) - want).max() < 1e-9


def test_exact_on_a_lonlat_plane_with_an_origin(tmp_path: Path) -> None:
    """A plane in (lon, lat) degrees is reproduced at the geodetic position of each query."""
    dx = 1 / 1200
    west, north = -84.30, 36.65
    r, c = np.indices((120, 150))
    lon, lat = west + (c + 0.5) * dx, north - (r + 0.5) * dx
    path = _write(tmp_path / "geo_plane.tif", 500 + 900 * (lon + 84.3) - 1500 * (lat - 36.6),
                  Affine(dx, 0, west, 0, -dx, north), "EPSG:4326")
    origin = (36.60, -84.24)
    t = dem.load_dem(path, origin)
    rng = np.random.default_rng(5)
    x, y = rng.uniform(-3000, 3000, 10_000), rng.uniform(-3000, 3000, 10_000)
    qlat, qlon, _ = geo.local_to_geodetic(x, y, 0.0, origin)
    want = 500 + 900 * (qlon + 84.3) - 1500 * (qlat - 36.6)
    assert np.abs(t.height(x, y) - want).max() < 1e-6


def test_projected_raster_with_an_origin_goes_through_proj(tmp_path: Path) -> None:
    """A UTM raster in a geographic scenario: a cell centre's local position samples its value."""
    e0, n0, cell = 740_000.0, 4_070_000.0, 30.0
    rng = np.random.default_rng(6)
    z = rng.uniform(200, 900, (100, 100))
    path = _write(tmp_path / "utm.tif", z, Affine(cell, 0, e0, 0, -cell, n0), "EPSG:32616")
    from pyproj import Transformer

    lon0, lat0 = Transformer.from_crs("EPSG:32616", "EPSG:4326", always_xy=True).transform(
        e0 + 1500, n0 - 1500)
    t = pickle.loads(pickle.dumps(dem.load_dem(path, (lat0, lon0))))  # as a worker gets it
    i, j = rng.integers(1, 99, 200), rng.integers(1, 99, 200)
    lon, lat = Transformer.from_crs("EPSG:32616", "EPSG:4326", always_xy=True).transform(
        e0 + (j + 0.5) * cell, n0 - (i + 0.5) * cell)
    x, y, _ = geo.geodetic_to_local(lat, lon, 0.0, (lat0, lon0))
    assert np.abs(t.height(x, y) - z[i, j]).max() < 1e-5


def test_nodata_is_detected(tmp_path: Path) -> None:
    """Nodata cells become NaN; an area touching them is refused with the file and reason."""
    z = np.full((50, 50), 100.0)
    z[10:15, 30:40] = -9999.0
    path = _write(tmp_path / "holes.tif", z, Affine(10, 0, 0, 0, -10, 500), "EPSG:32617",
                  nodata=-9999.0)
    t = dem.load_dem(path)
    assert np.isnan(t.raster.elevation).sum() == 50
    assert t.covers(10, 250, 10, 490)  # west half: no nodata
    assert not t.covers(250, 480, 300, 400)
    with pytest.raises(UserError, match=r"holes\.tif: .*touches 50 nodata cell"):
        t.check_area(250, 480, 300, 400)
    assert np.isnan(t.height(350.0, 375.0))
    # an area ending exactly on the centre next to a hole reads the hole (weight 0, NaN·0 = NaN)
    assert np.isnan(t.height(295.0, 375.0)) and not t.covers(10, 295, 350, 400)
    gx, gy = np.meshgrid(np.linspace(10, 294.9, 200), np.linspace(350, 400, 50))
    assert t.covers(10, 294.9, 350, 400) and np.isfinite(t.height(gx, gy)).all()


def test_srtm_hgt_tile_loads(tmp_path: Path) -> None:
    """A synthetic SRTM-3 tile N36W085.hgt (1201², big-endian int16) reads with the right grid."""
    n = 1201
    r, c = np.indices((n, n))
    z = (100 + r + 2 * c).astype(">i2")
    z[600, 600] = -32768  # SRTM void
    path = tmp_path / "N36W085.hgt"
    path.write_bytes(z.tobytes())
    origin = (36.5, -84.5)
    t = dem.load_dem(path, origin)
    assert t.raster.elevation.shape == (n, n)
    assert np.isnan(t.raster.elevation[600, 600])
    # SRTM samples sit on whole 3″ positions: row i at 37° − i·3″, column j at −85° + j·3″
    i, j = np.array([500, 700, 1000]), np.array([400, 650, 1100])
    x, y, _ = geo.geodetic_to_local(37 - i / 1200, -85 + j / 1200, 0.0, origin)
    assert t.height(x, y) == pytest.approx(100 + i + 2 * j, abs=1e-6)
    assert not t.covers(-100, 100, -100, 100)  # the void at the tile centre (36.5, −84.5)


def test_missing_and_unreadable_files_raise_user_error(tmp_path: Path) -> None:
    """Missing file and a non-raster file give UserError naming the path."""
    with pytest.raises(UserError, match="nope.tif: DEM file not found"):
        dem.load_dem(tmp_path / "nope.tif")
    bad = tmp_path / "bad.tif"
    bad.write_text("not a raster")
    with pytest.raises(UserError, match="bad.tif: cannot read the raster"):
        dem.load_dem(bad)


@pytest.mark.filterwarnings("ignore::rasterio.errors.NotGeoreferencedWarning")
def test_raster_without_crs_is_refused(tmp_path: Path) -> None:
    """A GeoTIFF without a CRS cannot be placed in the local frame: UserError."""
    path = tmp_path / "nocrs.tif"
    with rasterio.open(path, "w", driver="GTiff", height=4, width=4, count=1,
                       dtype="float32") as dst:
        dst.write(np.zeros((4, 4), np.float32), 1)
    with pytest.raises(UserError, match="no coordinate reference system"):
        dem.load_dem(path)


def test_outside_queries_clamp_to_the_edge_and_nan_stays_nan(raw, jacksboro) -> None:
    """Far outside, the nearest edge cell's height; a NaN coordinate gives NaN, no exception."""
    z = jacksboro.height(np.array([-1e5, 1e5, np.nan]), np.array([1e5, -1e5, 0.0]))
    assert z[0] == pytest.approx(raw["elevation"][0, 0], abs=1e-9)  # north-west corner
    assert z[1] == pytest.approx(raw["elevation"][-1, -1], abs=1e-9)  # south-east corner
    assert np.isnan(z[2])


def test_pickles_compactly_and_samples_the_same(jacksboro) -> None:
    """A pickled RasterTerrain (for process pools) carries the grid once and samples alike."""
    blob = pickle.dumps(jacksboro)
    assert len(blob) < 1.5 * jacksboro.raster.elevation.nbytes
    back = pickle.loads(blob)
    x, y = np.linspace(-9000, 9000, 500), np.linspace(-7000, 8000, 500)
    assert np.array_equal(back.height(x, y), jacksboro.height(x, y))
    assert back.bounds == jacksboro.bounds and "344×403" in repr(back)


def test_matplotlib_dem_by_name() -> None:
    """"jacksboro" (or its file name) loads, centred by default; other names are refused."""
    t = dem.load_matplotlib_dem("jacksboro_fault_dem.npz")
    assert t.origin == pytest.approx((36.5896, -84.2458), abs=1e-4)
    with pytest.raises(UserError, match="unknown sample DEM; available: jacksboro"):
        dem.load_matplotlib_dem("everest")
