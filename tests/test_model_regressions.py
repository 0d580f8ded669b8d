"""Regression tests of issue 15's model items, through `uavplan evaluate` and against brute
force: a duplicated waypoint no longer hides a turn and collinear points never change
feasibility (item 3); terrain clearance is exact over a bilinear DEM and provably conservative
over analytic peaks (item 2); the integral altitude term does not depend on how finely a path
is sampled (item 7)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from helpers import run_main
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uavplan.model.cost import CostModel
from uavplan.model.scenario_file import builtin_path, load_scenario, parse_scenario

TURN_2D = """name = "turns"
start = [0, 0]
goal = [80, 100]
area = [[-10, 90], [-10, 110]]
[constraints]
min_turn_radius = 5
"""


def write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text)
    return path


def csv(folder: Path, points: np.ndarray | list, name: str = "p.csv") -> Path:
    points = np.asarray(points, dtype=float)
    header = "x,y,z"[:2 * points.shape[1] - 1]
    return write(folder, name, header + "\n" + "\n".join(
        ",".join(repr(float(v)) for v in p) for p in points) + "\n")


def evaluate(scenario: Path | str, path: Path) -> dict:
    proc = run_main("evaluate", scenario, "--path", path, "--json")
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def densify(points: np.ndarray, factor: int) -> np.ndarray:
    """Each segment split into factor collinear pieces."""
    t = np.arange(factor) / factor
    inner = points[:-1, None] + t[None, :, None] * (points[1:] - points[:-1])[:, None]
    return np.concatenate([inner.reshape(-1, points.shape[1]), points[-1:]])


# ---- item 3: turns ------------------------------------------------------------------------

@pytest.mark.e2e
def test_a_duplicated_waypoint_does_not_hide_a_turn(tmp_path: Path) -> None:
    """The issue's path: 0,0 / 40,50 / 40,50 / 20,25 / 20,25 / 80,100 turns back twice."""
    scn = write(tmp_path, "turns.toml", TURN_2D)
    duplicated = evaluate(scn, csv(tmp_path, [[0, 0], [40, 50], [40, 50], [20, 25], [20, 25],
                                              [80, 100]]))
    plain = evaluate(scn, csv(tmp_path, [[0, 0], [40, 50], [20, 25], [80, 100]], "q.csv"))
    assert duplicated["feasible"] is False and duplicated["violations"]["turn"] > 1e6
    assert duplicated["violations"] == plain["violations"]


@pytest.mark.e2e
def test_a_densified_feasible_polyline_stays_feasible(tmp_path: Path) -> None:
    """A feasible CPFIBA polyline of paper-3d split 10× into collinear pieces: still feasible."""
    proc = run_main("plan", "paper-3d", "--json", "--no-smooth")
    assert proc.returncode == 0, proc.stderr
    path = np.array(json.loads(proc.stdout)["path"])
    once = evaluate("paper-3d", csv(tmp_path, path))
    tenfold = evaluate("paper-3d", csv(tmp_path, densify(path, 10), "dense.csv"))
    assert once["feasible"] is True and tenfold["feasible"] is True
    assert tenfold["violations"]["turn"] == 0.0


TURN_SCENARIO = parse_scenario({
    "start": [0, 0], "goal": [100, 60], "area": [[-20, 120], [-20, 80]],
    "threat": [{"center": [50, 30], "radius": 12, "factor": 1},
               {"center": [20, 45], "radius": 6, "factor": 1}],
    "constraints": {"min_turn_radius": 4}})
MODEL = CostModel(TURN_SCENARIO)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.floats(-15, 115), st.floats(-15, 75)), min_size=0, max_size=5),
       st.data())
def test_inserting_collinear_points_never_changes_feasibility(inner, data) -> None:
    """Split random segments of random polylines at random fractions (and repeat points)."""
    points = np.array([TURN_SCENARIO.start, *inner, TURN_SCENARIO.goal], dtype=float)
    out = [points[0]]
    for a, b in zip(points[:-1], points[1:], strict=True):
        for f in sorted(data.draw(st.lists(st.floats(0.0, 1.0), max_size=3))):
            out.append(a + f * (b - a))
        out.append(b)
    split = np.array(out)
    both = MODEL.evaluate(np.stack([points, points]))  # equal point counts: batch the original
    assert MODEL.evaluate(split[None]).feasible[0] == both.feasible[0]



def test_a_point_nanometres_past_a_corner_makes_no_second_corner() -> None:
    """hypothesis's counterexample: splitting the leg after the corner at (36, 0) 1e-10 of
    the way along left a piece of 8.8 nm whose heading, rounded, differed by 1e-6 rad from the
    leg's; it counted as a corner with an 8.8 nm leg and the feasible path became infeasible."""
    points = np.array([TURN_SCENARIO.start, [36.0, 0.0], TURN_SCENARIO.goal], dtype=float)
    split = np.insert(points, 2, points[1] + 1e-10 * (points[2] - points[1]), axis=0)
    assert MODEL.evaluate(points[None]).feasible[0]
    assert MODEL.evaluate(split[None]).feasible[0]
    from uavplan.planning.metrics import flight_metrics

    assert flight_metrics(TURN_SCENARIO, split).min_turn_radius_m == pytest.approx(
        flight_metrics(TURN_SCENARIO, points).min_turn_radius_m)

# ---- item 2: exact clearance over a bilinear DEM, conservative over peaks ------------------

SPIKE_3D = """start = [10, 195, 100]
goal = [210, 195, 100]
area = [[5, 390], [5, 390]]
[constraints]
ceiling = 300
[terrain]
kind = "raster"
source = "spike.tif"
"""


def spike_dem(folder: Path) -> None:
    """Flat ground at 0 on 10 m cells (projected CRS, so the local frame is the CRS), one cell
    of 120 m whose centre is at x = 105, y = 195."""
    pytest.importorskip("rasterio")
    from uavplan.terrain import dem

    z = np.zeros((40, 40))
    z[20, 10] = 120.0  # centre at x = 10.5 * 10, y = 400 - 20.5 * 10
    dem.write_geotiff(folder / "spike.tif",
                      dem.GeoRaster(z, (10.0, 0.0, 0.0, 0.0, -10.0, 400.0), "EPSG:32617",
                                    "spike.tif"))


@pytest.mark.e2e
def test_a_segment_between_the_samples_dips_below_the_clearance(tmp_path: Path) -> None:
    """A 200 m segment at 100 m: its 1/20 samples (every 10 m, at x = 10, 20, …) straddle the
    120 m spike at x = 105 and see 60 m; the bilinear surface between them reaches 120 m."""
    spike_dem(tmp_path)
    scn = write(tmp_path, "spike.toml", SPIKE_3D)
    out = evaluate(scn, csv(tmp_path, [[10, 195, 100], [210, 195, 100]]))
    samples = np.linspace(10, 210, 21)
    ground = load_scenario(scn).ground.height(samples, np.full(21, 195.0))
    assert ground.max() == pytest.approx(60.0) and (100 - ground >= 0).all()  # samples clear
    assert out["feasible"] is False
    assert out["violations"]["clearance"] == pytest.approx(20.0, abs=1e-6)


@pytest.mark.parametrize("seed", range(3))
def test_raster_shortfall_is_exact_against_sampling_at_a_hundredth_cell(tmp_path, seed) -> None:
    pytest.importorskip("rasterio")
    from uavplan.terrain import dem

    rng = np.random.default_rng(seed)
    cell = 10.0
    z = rng.uniform(0, 80, (30, 30))
    dem.write_geotiff(tmp_path / "r.tif", dem.GeoRaster(z, (cell, 0.0, 0.0, 0.0, -cell, 300.0),
                                                        "EPSG:32617", "r.tif"))
    terrain = dem.load_dem(tmp_path / "r.tif")
    m = 40
    start = np.column_stack([rng.uniform(10, 290, (m, 2)), rng.uniform(40, 100, m)])
    end = np.column_stack([np.clip(start[:, :2] + rng.normal(0, 40, (m, 2)), 10, 290),
                           rng.uniform(40, 100, m)])
    delta = end - start
    offset = 5.0
    exact = terrain.segment_shortfall(start, delta, offset)
    grad = np.abs(np.diff(z, axis=0)).max() + np.abs(np.diff(z, axis=1)).max()  # per cell
    assert (exact > 0).sum() > 10  # most segments cut the ground: the exact solver's work
    for k in range(m):
        horizontal = float(np.hypot(*delta[k, :2]))
        n = max(2, int(np.ceil(horizontal / (cell / 100))) + 1)
        t = np.linspace(0.0, 1.0, n)
        p = start[k] + t[:, None] * delta[k]
        brute = float(np.max(terrain.height(p[:, 0], p[:, 1]) + offset - p[:, 2]))
        spacing = horizontal / (n - 1)
        slope = grad / cell + abs(delta[k, 2]) / max(horizontal, 1e-9)
        assert exact[k] >= brute - 1e-4  # never misses a dip between samples
        if exact[k] > 0:  # a shortfall is the exact one (clear segments may keep a bound)
            assert exact[k] <= brute + slope * spacing + 1e-6


@pytest.mark.parametrize("seed", range(3))
def test_peaks_clearance_never_reports_a_violated_segment_as_clear(seed) -> None:
    scn = load_scenario("paper-3d")
    terrain = scn.ground
    rng = np.random.default_rng(seed)
    m = 60
    start = np.column_stack([rng.uniform(0, 100, (m, 2)), rng.uniform(0, 160, m)])
    end = np.column_stack([np.clip(start[:, :2] + rng.normal(0, 12, (m, 2)), 0, 100),
                           rng.uniform(0, 160, m)])
    delta = end - start
    offset = scn.constraints.min_clearance
    bound = terrain.segment_shortfall(start, delta, offset)
    violated = 0
    for k in range(m):
        n = max(2, int(np.ceil(np.hypot(*delta[k, :2]) / 0.01)) + 1)
        t = np.linspace(0.0, 1.0, n)
        p = start[k] + t[:, None] * delta[k]
        brute = float(np.max(terrain.height(p[:, 0], p[:, 1]) + offset - p[:, 2]))
        if brute > 0:  # violated somewhere: never reported clear
            violated += 1
            assert bound[k] > 0
        else:  # clear: the reported value bounds the true worst from above
            assert bound[k] >= brute - 1e-9
    assert violated > 5  # the random segments do cut the peaks


# ---- item 7: the integral altitude term -------------------------------------------------

@pytest.mark.e2e
@pytest.mark.parametrize("term", ["integral", "waypoints"])
def test_the_integral_altitude_term_ignores_collinear_points(tmp_path: Path, term: str) -> None:
    # k2 = 0: the threat term, a midpoint rule per segment, depends on the sampling by design
    text = builtin_path("paper-3d").read_text().replace(
        "[constraints]", f'[cost]\nk2 = 0\naltitude_term = "{term}"\n\n[constraints]')
    scn = write(tmp_path, "alt.toml", text)
    proc = run_main("plan", scn, "--json", "--no-smooth", "--population", "30",
                    "--iterations", "5")
    path = np.array(json.loads(proc.stdout)["path"])
    once = evaluate(scn, csv(tmp_path, path))
    twice = evaluate(scn, csv(tmp_path, densify(path, 2), "two.csv"))
    tenfold = evaluate(scn, csv(tmp_path, densify(path, 10), "ten.csv"))
    assert once["cost"]["altitude_term"] == term
    if term == "integral":
        for dense in (twice, tenfold):
            assert dense["cost"]["total"] == pytest.approx(once["cost"]["total"], rel=1e-9)
            assert dense["cost"]["fuel"] == pytest.approx(once["cost"]["fuel"], rel=1e-9)
    else:
        assert once["cost"]["total"] < twice["cost"]["total"] < tenfold["cost"]["total"]
        assert tenfold["cost"]["fuel"] > 2 * once["cost"]["fuel"]


def test_a_vertical_climb_between_two_turns_counts_the_same_either_way() -> None:
    """A segment without heading (a vertical climb) lies between two legs: flown backwards the
    path has the same turn term (half its length goes to each leg; it went wholly to the leg
    before, so the two directions differed by the climb's length)."""
    scenario = parse_scenario({"start": [0.0, 0.0, 0.0], "goal": [5.0, 0.0, 0.0],
                               "area": [[0.0, 10.0], [0.0, 10.0]],
                               "constraints": {"ceiling": 50.0, "min_clearance": 0.0,
                                               "max_climb_deg": 90.0, "min_turn_radius": 0.5}})
    model = CostModel(scenario)
    path = np.array([[10.0, 0, 0], [5, 0, 0], [10, 0, 0], [10, 0, 4], [0, 0, 0]])
    forward = model.evaluate(path[None]).violations["turn"][0]
    backward = model.evaluate(path[::-1].copy()[None]).violations["turn"][0]
    assert forward == backward > 1e9
    # legs 5 | 5 + 4/2 | 4/2 + √116: the corners' room is min(5, 7)/2 + min(7, 2 + √116)/2 = 6
    need = 2 * 0.5 * np.tan((np.pi - 1e-9) / 2)
    assert forward == pytest.approx(need - 6.0, abs=1e-3)


def test_geographic_raster_shortfall_is_exact_against_dense_sampling() -> None:
    """Over jacksboro's WGS84 DEM (the compiled kernel, the exact local → pixel map): never
    below the densest sampling, and a positive shortfall within the sampling's slack of it."""
    terrain = load_scenario("jacksboro").ground
    x0, x1, y0, y1 = terrain.bounds
    rng = np.random.default_rng(4)
    m = 30
    start = np.column_stack([rng.uniform(x0, x1, m), rng.uniform(y0, y1, m),
                             rng.uniform(300, 700, m)])
    end = np.column_stack([np.clip(start[:, 0] + rng.normal(0, 800, m), x0, x1),
                           np.clip(start[:, 1] + rng.normal(0, 800, m), y0, y1),
                           rng.uniform(300, 700, m)])
    delta = end - start
    exact = terrain.segment_shortfall(start, delta, 30.0)
    assert (exact > 0).sum() >= 5
    for k in range(m):
        horizontal = float(np.hypot(*delta[k, :2]))
        n = max(2, int(np.ceil(horizontal / (terrain.resolution / 50))) + 1)
        t = np.linspace(0.0, 1.0, n)
        p = start[k] + t[:, None] * delta[k]
        brute = float(np.max(terrain.height(p[:, 0], p[:, 1]) + 30.0 - p[:, 2]))
        assert exact[k] >= brute - 1e-6
        if exact[k] > 0:
            assert exact[k] <= brute + 0.5  # the samples are 1.5 m apart; slopes stay below 1/3


def test_raster_shortfall_beside_nodata_is_a_number_and_over_it_nan() -> None:
    """Nodata cells (NaN) beside the segments must not poison their bounds: the max-pyramid
    treats them as unbounded, so segments on valid cells get their exact shortfall (found
    when a void two cells away made every nearby segment's shortfall NaN, so its cost NaN);
    a segment over the void itself has no verdict (NaN); a non-finite end is refused."""
    from uavplan.terrain import dem

    z = np.full((20, 20), 50.0)
    z[10, 10] = np.nan  # the cell centred at x = 105, y = 95
    terrain = dem.RasterTerrain(dem.GeoRaster(z, (10.0, 0.0, 0.0, 0.0, -10.0, 200.0),
                                              "EPSG:32617", "t"), 10.0, None)
    start = np.array([[5.0, 95.0, 40.0], [5.0, 15.0, 40.0], [5.0, 15.0, 500.0],
                      [5.0, 125.0, 40.0]])
    delta = np.tile([190.0, 0.0, 0.0], (4, 1))
    out = terrain.segment_shortfall(start, delta, 5.0)
    assert np.isnan(out[0])  # crosses the nodata cell
    assert out[1] == pytest.approx(15.0)  # 50 + 5 − 40 all along, far from the void
    assert out[2] == pytest.approx(-445.0)  # far above, exact
    assert out[3] == pytest.approx(15.0)  # three cells from the void's centre
    with pytest.raises(IndexError):
        terrain.segment_shortfall(np.array([[np.nan, 5.0, 40.0]]), delta[:1], 5.0)


def test_a_climb_limit_near_zero_gives_no_seed_routes_not_a_crash(tmp_path) -> None:
    """jacksboro with max_climb_deg = 1e-9 (found by bench.fuzz): every edge of a seed-graph
    layer pair is refused; the seed stage used to take the maximum of an empty array. Now the
    plan ends as any infeasible one: exit 3, no traceback."""
    from pathlib import Path

    from helpers import run_main

    text = (Path(__file__).parent.parent / "src/uavplan/scenarios/jacksboro.toml").read_text()
    text = text.replace("max_climb_deg = 20", "max_climb_deg = 1e-9")
    assert "1e-9" in text
    (tmp_path / "flat.toml").write_text(text)
    proc = run_main("plan", tmp_path / "flat.toml", "--population", "6", "--iterations", "2",
                    "-a", "ba", "--json")
    assert proc.returncode == 3, proc.stderr
    assert "Traceback" not in proc.stderr
