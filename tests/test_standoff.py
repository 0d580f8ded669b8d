"""The zone margin (stand-off): airspace.buffer's offsets against shapely's buffer and dense
sampling, the scenario key and --zone-margin, the planned path's distance to the zones as
drawn, the fence as drawn, and bad margins, through the API and the command line."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from helpers import assert_user_error, run_main
from shapely.geometry import LineString, Point, Polygon

from uavplan.airspace.buffer import (
    ARC_EXCESS,
    MERGE_TOL,
    buffer_zone,
    buffer_zones,
    offset_ring,
    offset_rings,
    shrink_area,
)
from uavplan.airspace.types import Zone
from uavplan.airspace.zones import oriented, ring_problem
from uavplan.model.cost import CostModel
from uavplan.model.scenario_file import load_scenario, with_zone_margin
from uavplan.planning.metrics import flight_metrics


def star(rng: np.random.Generator, n: int, shift: tuple[float, float] = (0.0, 0.0)) -> list:
    """A random star-shaped (concave) ring of n vertices about shift."""
    a = np.sort(rng.uniform(0, 2 * np.pi, n))
    r = rng.uniform(3, 100, n)
    return list(zip(r * np.cos(a) + shift[0], r * np.sin(a) + shift[1], strict=True))


def teeth(count: int, width: float, depth: float) -> list:
    """A 100 × 50 block whose bottom is a saw of count teeth (short edges, sharp corners)."""
    xs = np.linspace(0, 100, 2 * count + 1)
    return [(x, -depth * (k % 2)) for k, x in enumerate(xs)] + [(100, 50), (0, 50)]


SQUARE_HOLED = [(0, 0), (100, 0), (100, 100), (0, 100)]
SHAPES = {
    "rectangle": ([(0, 0), (100, 0), (100, 50), (0, 50)], []),
    "notch 12 m": ([(0, 0), (100, 0), (100, 50), (56, 50), (56, 10), (44, 10), (44, 50),
                    (0, 50)], []),
    "notch 8 m (closes)": ([(0, 0), (100, 0), (100, 50), (54, 50), (54, 10), (46, 10),
                            (46, 50), (0, 50)], []),
    "hole": (SQUARE_HOLED, [[(20, 20), (80, 20), (80, 80), (20, 80)]]),
    "hole smaller than 2d": (SQUARE_HOLED, [[(20, 20), (28, 20), (28, 28), (20, 28)]]),
    "dumbbell hole (pinched)": ([(0, 0), (200, 0), (200, 100), (0, 100)],
                                [[(20, 20), (80, 20), (80, 45), (120, 45), (120, 20), (180, 20),
                                  (180, 80), (120, 80), (120, 53), (80, 53), (80, 80),
                                  (20, 80)]]),
    "saw of short edges": (teeth(100, 0.5, 1.0), []),
    "near-collinear tiny edges": ([(100 * math.cos(a), 100 * math.sin(a) + 1e-7 * math.sin(50 * a))
                                   for a in np.linspace(0, math.pi, 400)] + [(0, -5)], []),
    **{f"star {k}": (star(np.random.default_rng(k), 12 + 7 * k), []) for k in range(4)},
    "star far from the origin": (star(np.random.default_rng(9), 40, (3e5, -2e5)), []),
    "notch far from the origin": ([(x + 3e5, y - 2e5) for x, y in [
        (0, 0), (100, 0), (100, 50), (56, 50), (56, 10), (44, 10), (44, 50), (0, 50)]], []),
}


def pieces_union(pieces: tuple[Zone, ...]) -> shapely.Geometry:
    """The union of a buffer's pieces."""
    return shapely.union_all([Polygon(p.polygon, p.holes) for p in pieces])


def within_margin_points(drawn: Polygon, d: float, spacing: float) -> np.ndarray:
    """Points at distance d (and d/2) from the drawn zone's boundary, every direction: around
    each boundary sample, 32 directions (the extreme points of the buffer)."""
    rings = [drawn.exterior, *drawn.interiors]
    samples = []
    for ring in rings:
        steps = np.arange(0.0, ring.length, spacing)
        samples.append(shapely.get_coordinates(shapely.line_interpolate_point(ring, steps)))
    base = np.concatenate(samples)
    phi = np.linspace(0, 2 * np.pi, 32, endpoint=False)
    dirs = np.column_stack([np.cos(phi), np.sin(phi)])
    return np.concatenate([(base[:, None] + r * dirs[None]).reshape(-1, 2) for r in (d, d / 2)])


@pytest.mark.parametrize("margin", [0.5, 5.0, 20.0])
@pytest.mark.parametrize("name", list(SHAPES))
def test_buffer_contains_every_point_within_the_margin_and_little_more(name: str,
                                                                       margin: float) -> None:
    """Every point within the margin of the drawn zone lies in the buffer (dense sampling;
    shapely's buffer, whose arcs are inscribed, inside it too), and the buffer reaches at most
    ARC_EXCESS · margin (+ the merge tolerance) further; every piece is a valid ring."""
    exterior, holes = SHAPES[name]
    zone = Zone(oriented(exterior), tuple(oriented(h, ccw=False) for h in holes), name)
    pieces = buffer_zone(zone, margin)
    extent = float(np.max(np.abs(exterior)))
    tol = MERGE_TOL * max(1.0, extent)
    for piece in pieces:
        for ring in (piece.polygon, *piece.holes):
            assert ring_problem(np.array(ring), tol / 10) is None, name
    got = pieces_union(pieces)
    drawn = Polygon(zone.polygon, zone.holes)
    reference = drawn.buffer(margin, quad_segs=64)
    assert reference.difference(got).area <= 1e-9 * reference.area
    q = within_margin_points(drawn, margin, max(margin / 4, 0.25))
    gap = shapely.distance(got, shapely.points(q))
    assert gap.max() <= 2 * tol + 1e-9 * margin, (name, gap.max())
    # (shapely's arcs are inscribed: 1e-5 · margin inside the true circle at 256 segments)
    wider = drawn.buffer(margin * (1 + ARC_EXCESS + 1e-5) + 2 * tol + 1e-6, quad_segs=256)
    assert wider.covers(got), name


@pytest.mark.parametrize("margin", [0.5, 5.0, 20.0, 60.0])
def test_rings_offset_together_give_each_ring_its_offset_alone(margin: float) -> None:
    """offset_rings over many rings at once (the shapes, random stars near and far from the
    origin and tiny ones, each also reversed: holes) gives each ring exactly (bit for bit) what it gives
    alone, its results of every kind (rings, vanished, failed); and a counter-clockwise
    ring's offset covers shapely's buffer by the margin and reaches at most ARC_EXCESS more."""
    rng = np.random.default_rng(7)
    rings = [np.array(oriented(e)) for e, _ in SHAPES.values()]
    rings += [np.array(oriented(star(rng, int(rng.integers(3, 40)),
                                     tuple(rng.uniform(-3e5, 3e5, 2) * (k % 2)))))
              for k in range(120)]
    rings += [0.01 * r for r in rings[-20:]]  # stars of 3–100 cm
    rings += [r[::-1].copy() for r in rings]
    together = offset_rings(rings, margin)
    alone = [offset_ring(r, margin) for r in rings]
    kinds = set()
    for ring, got, want in zip(rings, together, alone, strict=True):
        assert (got is None) == (want is None)
        kinds.add("failed" if got is None else "ring" if len(got) else "vanished")
        if got is None:
            continue
        assert got.shape == want.shape and np.array_equal(got, want)
        # (zones narrower than the margin: see the xfail test below)
        if len(got) and ring_area_sign(ring) > 0 and np.ptp(ring, axis=0).min() > margin:
            tol = MERGE_TOL * max(1.0, float(np.max(np.abs(ring))))
            grown, drawn = Polygon(got), Polygon(ring)
            assert grown.covers(drawn.buffer(margin * (1 - 1e-9), quad_segs=64))
            assert drawn.buffer(margin * (1 + ARC_EXCESS + 1e-5) + 2 * tol + 1e-6,
                                quad_segs=256).covers(grown)
    assert "ring" in kinds and "vanished" in kinds  # (holes narrower than 2 margins vanish)


def test_a_tiny_star_grown_by_a_large_margin_covers_its_buffer() -> None:
    """A concave star of 39 vertices, 2 m across, grown by 20 m: the offset by dropping
    vanished pieces missed 1.1 m² of its buffer (points 19.74 m from the star); the exact
    check of the offset refuses it, and the zone's pieces cover every point within 20 m."""
    rng = np.random.default_rng(7)  # the 106th star of the test above, scaled down
    stars = [star(rng, int(rng.integers(3, 40)), tuple(rng.uniform(-3e5, 3e5, 2) * (k % 2)))
             for k in range(106)]
    ring = 0.01 * np.array(oriented(stars[105]))
    assert offset_ring(ring, 20.0) is None  # not a cover: refused
    pieces = buffer_zone(Zone(tuple(map(tuple, ring))), 20.0)
    union = shapely.union_all([Polygon(p.polygon, p.holes) for p in pieces])
    assert union.covers(Polygon(ring).buffer(20.0 * (1 - 1e-9), quad_segs=64))


def test_points_tested_in_their_own_rings_at_once_as_one_by_one() -> None:
    """ring_union.strictly_inside_each (the buffer's cover check, all rings in one pass)
    answers as strictly_inside ring by ring: points inside, outside, beyond the box, at a
    vertex's height (where the crossing number's ties are)."""
    from uavplan.airspace.ring_union import strictly_inside, strictly_inside_each

    rng = np.random.default_rng(5)
    rings = [np.array(oriented(star(rng, int(rng.integers(3, 40)),
                                    tuple(rng.uniform(-50, 50, 2))))) for _ in range(300)]
    points = np.array([r[rng.integers(len(r))] * rng.uniform(0.0, 1.6, 2) if k % 3 else
                       [rng.uniform(-200, 200), r[0, 1]] for k, r in enumerate(rings)])
    each = strictly_inside_each(rings, points)
    alone = [strictly_inside(r, p[None])[0] for r, p in zip(rings, points, strict=True)]
    np.testing.assert_array_equal(each, alone)
    assert 0 < each.sum() < len(rings)


@pytest.mark.parametrize("margin", [0.0, 5.0])
def test_zones_buffered_together_are_buffered_alone(margin: float) -> None:
    """buffer_zones over all the shapes (with floors and tops) gives the pieces that
    buffer_zone gives zone by zone, in order: the cut, capsule and hole cases included."""
    zones = [Zone(oriented(e), tuple(oriented(h, ccw=False) for h in hs), name,
                  10.0 if k % 2 else None, 50.0 if k % 3 else None)
             for k, (name, (e, hs)) in enumerate(SHAPES.items())]
    together = buffer_zones(zones, margin)
    assert together == tuple(p for z in zones for p in buffer_zone(z, margin))
    assert len(together) == len(zones) + (1 + 16 if margin else 0)  # a cut, 16 capsules


def ring_area_sign(ring: np.ndarray) -> float:
    """+1 for a counter-clockwise ring, −1 for a clockwise one."""
    return float(np.sign(shapely.LinearRing(ring).is_ccw - 0.5))


def test_offset_is_one_ring_unless_distant_parts_meet() -> None:
    """A single ring where the offset is simple (concave corners filled, small holes gone),
    the capsule pieces only where distant parts meet (the 8 m notch at 5 m)."""
    counts = {name: len(buffer_zone(Zone(oriented(e), tuple(oriented(h, ccw=False)
                                                            for h in hs)), 5.0))
              for name, (e, hs) in SHAPES.items()}
    assert counts["notch 8 m (closes)"] == 2  # cut along a diagonal into two grown pieces
    assert counts["dumbbell hole (pinched)"] == 1 + 4 + 12  # as drawn + a capsule per edge
    assert all(c == 1 for n, c in counts.items() if n not in ("notch 8 m (closes)",
                                                              "dumbbell hole (pinched)"))
    small = buffer_zone(Zone(oriented(SQUARE_HOLED), (oriented([(20, 20), (28, 20), (28, 28),
                                                                (20, 28)], ccw=False),)), 5.0)
    assert small[0].holes == ()  # an 8 m hole is gone at 5 m
    saw = offset_ring(np.array(oriented(teeth(100, 0.5, 1.0))), 5.0)
    assert saw is not None and len(saw) < 60  # the saw's 200 teeth filled in


def test_concave_zones_whose_offset_meets_itself_are_cut_not_exploded() -> None:
    """Very concave zones (shapely's concave hulls of random points, narrow inlets): wherever
    the offset meets itself, the diagonal cuts keep the pieces few and small (measured: 62 of
    400 such zones, 5 893 vertices, become 371 pieces of 15 666 vertices; a capsule per edge
    would be 20 vertices an edge), each piece a valid ring, their union the buffer."""
    rng = np.random.default_rng(11)
    vertices_in = vertices_out = 0
    for _ in range(60):
        points = shapely.MultiPoint(rng.uniform(0, 100, (int(rng.integers(20, 200)), 2)))
        drawn = shapely.concave_hull(points, ratio=float(rng.uniform(0.05, 0.4)))
        if drawn.geom_type != "Polygon" or not drawn.is_valid or len(drawn.interiors):
            continue
        d = float(rng.choice([0.3, 2, 5, 10]))
        pieces = buffer_zone(Zone(oriented(list(drawn.exterior.coords))), d)
        got = pieces_union(pieces)
        assert drawn.buffer(d, quad_segs=64).difference(got).area <= 1e-9 * drawn.area
        assert drawn.buffer(d * (1 + ARC_EXCESS + 1e-5) + 1e-6, quad_segs=256).covers(got)
        for piece in pieces:
            assert ring_problem(np.array(piece.polygon), 1e-10) is None
        if len(pieces) > 1:
            vertices_in += len(drawn.exterior.coords) - 1
            vertices_out += sum(len(p.polygon) for p in pieces)
    assert 0 < vertices_out < 4 * vertices_in


def test_prism_floor_and_top_move_by_the_margin() -> None:
    zone = Zone(oriented([(0, 0), (10, 0), (10, 10)]), (), "p", 100.0, 200.0)
    (grown,) = buffer_zone(zone, 5.0)
    assert (grown.floor, grown.top) == (95.0, 205.0)
    assert buffer_zone(Zone(zone.polygon), 5.0)[0].floor is None


@pytest.mark.parametrize("name", ["rectangle", "notch 12 m", "star 0", "star 3",
                                  "notch far from the origin"])
def test_shrunk_area_keeps_the_margin_inside(name: str) -> None:
    """Every point of the shrunk area is at least the margin inside the drawn one (dense
    samples of its boundary, shapely distance), and it leaves out little more."""
    ring = oriented(SHAPES[name][0])
    d = 3.0
    shrunk = shrink_area(ring, d)
    assert shrunk is not None
    area, inner = Polygon(ring), Polygon(shrunk)
    assert area.contains(inner) and inner.is_valid
    boundary = inner.exterior
    q = shapely.line_interpolate_point(boundary, np.arange(0.0, boundary.length, 0.1))
    tol = MERGE_TOL * max(1.0, float(np.max(np.abs(ring))))
    assert shapely.distance(area.exterior, q).min() >= d - 2 * tol
    assert inner.buffer(1e-6).covers(area.buffer(-d * (1 + ARC_EXCESS) - 2 * tol - 1e-6,
                                                 quad_segs=64))


def test_an_area_narrower_than_twice_the_margin_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "narrow.toml"
    path.write_text("start = [1, 5]\ngoal = [99, 5]\n"
                    "area = [[0, 0], [100, 0], [100, 10], [60, 10], [60, 4], [40, 4], [40, 10],"
                    " [0, 10]]\n[constraints]\nzone_margin = 2.5\n", encoding="utf-8")
    assert_user_error(run_main("info", path), "constraints.zone_margin", "2.5 m",
                      "narrower than twice")


LOCAL = """name = "standoff"
start = [0, 0]
goal = [100, 0]
area = [[-20, 120], [-60, 60]]
[[zone]]
name = "block"
polygon = [[40, -10], [60, -10], [60, 10], [40, 10]]
[[threat]]
center = [80, 30]
radius = 8
factor = 1
"""


def scenario_file(tmp_path: Path, margin: float | None = None, text: str = LOCAL) -> Path:
    path = tmp_path / "standoff.toml"
    extra = "" if margin is None else f"[constraints]\nzone_margin = {margin!r}\n"
    path.write_text(text + extra, encoding="utf-8")
    return path


def test_the_key_grows_zones_and_circles_and_keeps_them_as_drawn(tmp_path: Path) -> None:
    plain = load_scenario(scenario_file(tmp_path))
    assert plain.constraints.zone_margin == 0.0 and plain.drawn is None  # local: 0 by default
    scn = load_scenario(scenario_file(tmp_path, 5))
    assert scn.constraints.zone_margin == 5.0
    assert scn.as_drawn().zones == plain.zones and scn.as_drawn().threats == plain.threats
    assert scn.threats[0].radius == 13.0 and scn.threats[0].factor == 1.0
    grown = Polygon(scn.zones[0].polygon)
    assert grown.buffer(1e-9).covers(Polygon(plain.zones[0].polygon).buffer(5.0, quad_segs=64))
    assert with_zone_margin(scn, 0.0).zones == plain.zones  # 0 gives the zones as drawn
    wgs = load_scenario("jacksboro-airspace")
    assert wgs.constraints.zone_margin == 5.0  # the default with coordinates = "wgs84"


def path_csv(tmp_path: Path, points: list[tuple[float, float]]) -> Path:
    path = tmp_path / "path.csv"
    path.write_text("x,y\n" + "".join(f"{x!r},{y!r}\n" for x, y in points), encoding="utf-8")
    return path


def test_a_path_1_m_from_a_zone_is_infeasible_with_margin_5(tmp_path: Path) -> None:
    """A hand-made path 1 m below the block (and 2 m from the circle): feasible as drawn,
    infeasible with the margin (no_fly named), and its metric the distance to the drawn zone."""
    path = path_csv(tmp_path, [(0, 0), (30, -11), (70, -11), (84, 20), (100, 0)])
    scenario = scenario_file(tmp_path, 5)
    out = json.loads(run_main("evaluate", scenario, "--path", path, "--json").stdout)
    assert not out["feasible"] and out["violations"]["no_fly"] > 0
    assert out["metrics"]["min_zone_distance_m"] == pytest.approx(1.0, abs=1e-9)
    text = run_main("evaluate", scenario, "--path", path).stdout
    assert "no_fly" in text and "closest no-fly boundary 1.00 m" in text
    clear = json.loads(run_main("evaluate", scenario, "--path", path, "--json",
                                "--zone-margin", "0.9").stdout)
    assert clear["feasible"] and clear["metrics"]["min_zone_distance_m"] == pytest.approx(1.0)
    circle = path_csv(tmp_path, [(0, 0), (30, -20), (70, -20), (80, 20), (100, 0)])
    near = json.loads(run_main("evaluate", scenario, "--path", circle, "--json").stdout)
    d = Point(80, 30).distance(LineString([(70, -20), (80, 20), (100, 0)])) - 8
    assert near["metrics"]["min_zone_distance_m"] == pytest.approx(d, abs=1e-9) == 2.0
    assert not near["feasible"] and near["violations"]["no_fly"] > 0


def test_an_endpoint_within_the_margin_is_refused(tmp_path: Path) -> None:
    text = LOCAL.replace("goal = [100, 0]", "goal = [63, 0]")
    assert run_main("info", scenario_file(tmp_path, None, text)).returncode == 0
    line = assert_user_error(run_main("info", scenario_file(tmp_path, 5, text)), "goal",
                             "zone 'block'", "zone margin of 5 m", "constraints.zone_margin")
    assert "Traceback" not in line
    assert_user_error(run_main("info", scenario_file(tmp_path, None, text), "--zone-margin",
                               "4"), "goal", "--zone-margin")


@pytest.mark.parametrize("value", ["-1", "nan", "inf", "1e9", "x"])
@pytest.mark.parametrize("command", ["plan", "info", "evaluate", "compare"])
def test_bad_flag_values_exit_2_naming_the_flag(tmp_path: Path, command: str, value: str
                                                ) -> None:
    args = {"plan": ["plan", "paper-2d"], "info": ["info", "paper-2d"],
            "evaluate": ["evaluate", "paper-2d", "--path", tmp_path / "p.csv"],
            "compare": ["compare", "paper-2d", "--out", tmp_path / "c"]}[command]
    assert_user_error(run_main(*args, "--zone-margin", value), "--zone-margin")


def test_bad_export_flag_value_exits_2(tmp_path: Path) -> None:
    assert_user_error(run_main("export", tmp_path / "plan.json", "--format", "plan",
                               "--zone-margin", "-3"), "--zone-margin")


@pytest.mark.parametrize("value", ["-1", "nan", "1e9", '"5"', "true"])
def test_bad_key_values_exit_2_naming_the_key(tmp_path: Path, value: str) -> None:
    path = tmp_path / "s.toml"
    path.write_text(LOCAL + f"[constraints]\nzone_margin = {value}\n", encoding="utf-8")
    assert_user_error(run_main("info", path), "constraints.zone_margin")


def test_compare_takes_the_margin_into_its_runs(tmp_path: Path) -> None:
    """compare --zone-margin: recorded in the store, the runs planned with it, refused with
    --report-only."""
    scenario, out = scenario_file(tmp_path), tmp_path / "cmp"
    proc = run_main("compare", scenario, "--algorithms", "ba", "--runs", "1", "--population",
                    "10", "--iterations", "2", "--out", out, "--zone-margin", "3", "-q")
    assert proc.returncode == 0, proc.stderr
    from uavplan.experiment.campaign import load_campaign

    campaign, records = load_campaign(out)
    assert campaign.zone_margin == 3.0 and campaign.scenario.threats[0].radius == 11.0
    assert len(records) == 1
    assert_user_error(run_main("compare", "--report-only", "--out", out, "--zone-margin", "3"),
                      "--zone-margin", "--report-only")


@pytest.fixture(scope="module")
def planned(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """jacksboro-airspace planned and exported (default margin: 5 m)."""
    out = tmp_path_factory.mktemp("standoff") / "plan"
    proc = run_main("plan", "jacksboro-airspace", "--out", out, "--export", "plan,geojson")
    assert proc.returncode == 0, proc.stderr
    return out


def test_jacksboro_airspace_keeps_5_m_from_every_zone_as_drawn(planned: Path) -> None:
    """The written path (plan.json's flown points and path.csv): ≥ 5 m from every polygon,
    circle and prism as drawn and inside the area polygon by 5 m (shapely distances; prisms
    by max(horizontal, vertical gap) every 0.5 m, a lower bound of the 3D distance)."""
    data = json.loads((planned / "plan.json").read_text())
    assert data["zone_margin"] == 5.0 and data["feasible"]
    drawn = load_scenario("jacksboro-airspace").as_drawn()
    csv = np.loadtxt(planned / "path.csv", delimiter=",", skiprows=1)[:, :3]
    for points in (np.array(data["flown"]["points"]), csv):
        line = LineString(points[:, :2])
        seg = np.diff(points, axis=0)
        n = np.maximum(np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / 0.5), 1).astype(int)
        q = np.concatenate([p + np.linspace(0, 1, k, endpoint=False)[:, None] * s
                            for p, s, k in zip(points[:-1], seg, n, strict=True)] + [points[-1:]])
        for zone in drawn.zones:
            polygon = Polygon(zone.polygon, zone.holes)
            if zone.floor is None and zone.top is None:
                assert line.distance(polygon) >= 5.0 - 1e-6, zone.name
                continue
            flat = shapely.distance(polygon, shapely.points(q[:, :2]))
            gap = np.maximum(zone.floor - q[:, 2], q[:, 2] - zone.top)
            assert np.maximum(flat, gap).min() >= 5.0 - 1e-6, zone.name
        for t in drawn.threats:
            assert line.distance(Point(t.center[:2])) - t.radius >= 5.0 - 1e-6
        area = Polygon(drawn.area_polygon)
        assert area.contains(line) and area.exterior.distance(line) >= 5.0 - 1e-6
    assert data["metrics"]["min_zone_distance_m"] >= 5.0 - 1e-6


def test_the_fence_and_geojson_keep_the_zones_as_drawn(planned: Path) -> None:
    drawn = load_scenario("jacksboro-airspace").as_drawn()
    fence = json.loads((planned / "mission.plan").read_text())["geoFence"]
    sizes = [len(p["polygon"]) for p in fence["polygons"]]
    assert sizes == [len(z.polygon) for z in drawn.zones] + [len(drawn.area_polygon)]
    assert [c["circle"]["radius"] for c in fence["circles"]] == [t.radius for t in drawn.threats]
    features = json.loads((planned / "path.geojson").read_text())["features"]
    rings = [f["geometry"]["coordinates"][0] for f in features
             if f["geometry"]["type"] == "Polygon"]
    assert sorted(len(r) - 1 for r in rings) == sorted(
        [len(z.polygon) for z in drawn.zones] + [len(drawn.area_polygon)] + [72] * 3)


def test_export_rechecks_with_the_recorded_or_the_given_margin(planned: Path,
                                                               tmp_path: Path) -> None:
    """A plan made with --zone-margin 0 rides the zones: export re-checks it with its recorded
    margin (0: written) and refuses it with --zone-margin 5 (exit 3, no file)."""
    out = tmp_path / "zero"
    proc = run_main("plan", "jacksboro-airspace", "--zone-margin", "0", "--out", out)
    assert proc.returncode == 0, proc.stderr
    data = json.loads((out / "plan.json").read_text())
    assert data["zone_margin"] == 0.0 and data["metrics"]["min_zone_distance_m"] < 1.0
    assert run_main("export", out / "plan.json", "--format", "plan").returncode == 0
    (out / "mission.plan").unlink()
    refused = run_main("export", out / "plan.json", "--format", "plan", "--zone-margin", "5")
    assert refused.returncode == 3 and "no_fly" in refused.stderr
    assert not (out / "mission.plan").exists()
    assert run_main("export", planned / "plan.json", "--format", "waypoints",
                    "--out", tmp_path / "again").returncode == 0  # 5 m recorded, kept


def test_info_computes_the_geodesic_with_the_margin_and_says_so(tmp_path: Path) -> None:
    """The geodesic around the grown zones: as long as shapely's exact check allows (it keeps
    the margin from the block drawn), longer than without, and `info` says which."""
    scenario = scenario_file(tmp_path, 5)
    with_margin = json.loads(run_main("info", scenario, "--json").stdout)
    without = json.loads(run_main("info", scenario, "--json", "--zone-margin", "0").stdout)
    assert with_margin["zone_margin"] == 5.0 and without["zone_margin"] == 0.0
    assert with_margin["geodesic_kind"].startswith("exact, around the zones and circles grown")
    assert "zone margin of 5 m" in with_margin["geodesic_kind"]
    assert without["geodesic_kind"] == "exact"
    # around the 20 × 20 block from (0, 0) to (100, 0): over its corners, or clear of them by
    # 5 m (tangent to the 5 m circles about the corners, their arcs, 20 m along the top)
    corner = 2 * math.hypot(40, 10) + 20
    assert without["geodesic_length"] == pytest.approx(corner, rel=1e-9)
    c = math.hypot(40, 10)
    turn = math.atan2(10, 40) + math.asin(5 / c)
    exact = 2 * (math.sqrt(c * c - 25) + 5 * turn) + 20
    assert exact <= with_margin["geodesic_length"] <= exact + 4 * 5 * ARC_EXCESS
    text = run_main("info", "paper-2d", "--zone-margin", "2").stdout
    assert "zone margin of 2 m" in text
    paper = json.loads(run_main("info", "paper-2d", "--json").stdout)
    assert paper["zone_margin"] == 0.0 and paper["geodesic_kind"] == "exact"
    assert paper["geodesic_length"] == pytest.approx(132.318, abs=1e-3)


def test_margin_zero_gives_the_scenario_as_drawn_to_the_cost() -> None:
    """--zone-margin 0 on a wgs84 scenario: the cost model sees exactly the drawn zones and
    circles, so the plan is today's (the same arrays in, the same numbers out)."""
    scn = load_scenario("jacksboro-airspace")
    zero = with_zone_margin(scn, 0.0)
    assert zero.zones == scn.as_drawn().zones and zero.threats == scn.as_drawn().threats
    assert zero.area_polygon == scn.as_drawn().area_polygon and zero.drawn is None
    path = np.array([scn.start, scn.goal])[None]
    a, b = CostModel(zero).evaluate(path), CostModel(scn.as_drawn()).evaluate(path)
    assert a.total[0] == b.total[0] and a.violations.keys() == b.violations.keys()
    assert flight_metrics(zero, path[0]) == flight_metrics(scn, path[0])


@pytest.mark.parametrize("value", ['"5"', "-1", "1e9", "true"])
def test_a_bad_recorded_margin_exits_2_naming_it(planned: Path, tmp_path: Path, value: str
                                                 ) -> None:
    data = json.loads((planned / "plan.json").read_text())
    data["zone_margin"] = json.loads(value)
    edited = tmp_path / "plan.json"
    edited.write_text(json.dumps(data), encoding="utf-8")
    assert_user_error(run_main("export", edited, "--format", "plan", "--out", tmp_path),
                      "plan.json: zone_margin")


def test_a_plan_json_without_a_margin_takes_the_scenarios(planned: Path, tmp_path: Path) -> None:
    """Older plan.json files have no zone_margin: the scenario's own (5 m here) applies."""
    data = json.loads((planned / "plan.json").read_text())
    del data["zone_margin"]
    edited = tmp_path / "plan.json"
    edited.write_text(json.dumps(data), encoding="utf-8")
    from uavplan.planning.planfile import read_plan

    assert read_plan(edited).scenario.constraints.zone_margin == 5.0
    assert read_plan(edited, 0.0).scenario.constraints.zone_margin == 0.0


def test_as_drawn_follows_other_changes_of_the_scenario(tmp_path: Path) -> None:
    """The drawn airspace is kept apart from the rest: a scenario changed by replace() (another
    speed, a start in flight) gives the same change as drawn, with the drawn zones."""
    from dataclasses import replace

    scn = load_scenario(scenario_file(tmp_path, 5))
    moved = replace(scn, speed=7.0, start=(1.0, -30.0)).with_waypoints(5)
    drawn = moved.as_drawn()
    assert (drawn.speed, drawn.start, drawn.waypoints) == (7.0, (1.0, -30.0), 5)
    assert drawn.zones == load_scenario(scenario_file(tmp_path)).zones
    assert drawn.constraints.zone_margin == 0.0 and moved.constraints.zone_margin == 5.0
