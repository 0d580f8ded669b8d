"""Cost and violations against hand-computed values; batch properties (hypothesis)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavplan.airspace.geometry import segment_distance, segment_offsets
from uavplan.model.cost import MIN_THREAT_DISTANCE, VIOLATION_KINDS, CostModel
from uavplan.model.problem import PathProblem
from uavplan.model.scenario_file import load_scenario, parse_scenario

TWO_D = {"start": [0, 0], "goal": [10, 0], "area": [[-5, 15], [-10, 10]],
         "threat": [{"center": [5, 5], "radius": 1, "factor": 2},
                    {"center": [8, -4], "radius": 2, "factor": 3}]}


def hand_threat(points, threats, S=5):
    """Eq. 7 written out with scalar loops: Σ_i l_i/S Σ_s Σ_k t_k / d⁴ at (2s−1)/(2S)."""
    total = 0.0
    for a, b in zip(points[:-1], points[1:], strict=True):
        length = math.dist(a, b)
        acc = 0.0
        for s in range(1, S + 1):
            f = (2 * s - 1) / (2 * S)
            q = [a[j] + f * (b[j] - a[j]) for j in range(len(a))]
            for center, factor in threats:
                d = math.dist(q[: len(center)], center)
                acc += factor / d ** 4
        total += length / S * acc
    return total


def test_two_segment_2d_cost_by_hand():
    scn = parse_scenario(TWO_D)
    path = np.array([[0, 0], [4, 3], [10, 0]], dtype=float)
    ev = CostModel(scn).evaluate(path[None])
    JL = 5 + math.hypot(6, 3)
    JT = hand_threat(path.tolist(), [((5, 5), 2), ((8, -4), 3)])
    JF = 1.0 * JL
    assert ev.length[0] == pytest.approx(JL, rel=1e-12)
    assert ev.threat[0] == pytest.approx(JT, rel=1e-12)
    assert ev.fuel[0] == pytest.approx(JF, rel=1e-12)
    assert ev.total[0] == pytest.approx(0.5 * JL + 0.3 * JT + 0.2 * JF, rel=1e-12)
    assert ev.feasible[0]
    assert all(ev.violations[k][0] == 0 for k in VIOLATION_KINDS)


def test_two_segment_3d_cost_by_hand():
    scn = parse_scenario({
        "start": [0, 0, 10], "goal": [10, 0, 20], "area": [[-5, 15], [-10, 10]],
        "threat": [{"center": [5, 5, 12], "radius": 1, "factor": 2},
                   {"center": [8, -4], "radius": 2, "factor": 3}],
        "cost": {"k1": 0.4, "k2": 0.2, "fuel_per_length": 1.5, "hover_energy": 2.0},
        "constraints": {"ceiling": 50}})
    path = np.array([[0, 0, 10], [4, 3, 16], [10, 0, 20]], dtype=float)
    ev = CostModel(scn).evaluate(path[None])
    JL = math.dist(path[0], path[1]) + math.dist(path[1], path[2])
    JT = hand_threat(path.tolist(), [((5, 5, 12), 2), ((8, -4), 3)])
    JF = 1.5 * JL + 2.0 * (10 ** 2 + 16 ** 2 + 20 ** 2) / (2 * 50)
    assert ev.length[0] == pytest.approx(JL, rel=1e-12)
    assert ev.threat[0] == pytest.approx(JT, rel=1e-12)
    assert ev.fuel[0] == pytest.approx(JF, rel=1e-12)
    assert ev.total[0] == pytest.approx(0.4 * JL + 0.2 * JT + 0.4 * JF, rel=1e-12)


def test_threat_cost_finite_on_a_center():
    scn = parse_scenario(TWO_D)
    # A sample point (the midpoint rule's 3rd of 5 samples) falls exactly on the first center.
    path = np.array([[0, 0], [5, 3], [5, 7], [10, 0]], dtype=float)
    ev = CostModel(scn).evaluate(path[None])
    assert np.isfinite(ev.total).all() and np.isfinite(ev.threat).all()
    assert ev.violations["no_fly"][0] == pytest.approx(1.0)  # passes the center: depth r = 1
    assert not ev.feasible[0]


def test_no_fly_touching_is_feasible_and_depth_is_measured():
    scn = parse_scenario({"start": [0, 0], "goal": [10, 0],
                          "threat": [{"center": [5, 1], "radius": 1, "factor": 1}]})
    model = CostModel(scn)
    straight = model.evaluate(np.array([[[0, 0], [10, 0]]], dtype=float))
    assert straight.violations["no_fly"][0] == pytest.approx(0.0, abs=1e-12)
    assert straight.feasible[0]
    cut = model.evaluate(np.array([[[0, 0.5], [10, 0.5]]], dtype=float))
    assert cut.violations["no_fly"][0] == pytest.approx(0.5)


def test_3d_violations_each_kind():
    scn = parse_scenario({
        "start": [0, 0, 20], "goal": [100, 0, 20], "area": [[0, 100], [-50, 50]],
        "constraints": {"ceiling": 60, "min_clearance": 5, "max_climb_deg": 45,
                        "min_turn_radius": 10},
        "terrain": {"kind": "peaks", "peak": [{"center": [50, 0], "height": 30, "spread": 5}]}})
    model = CostModel(scn)
    # Straight at 20 m across a 30 m peak: the middle of the segment is 15 m short of 30 + 5.
    ev = model.evaluate(np.array([[[0, 0, 20], [100, 0, 20]]], dtype=float))
    assert ev.violations["clearance"][0] == pytest.approx(15.0, abs=1e-6)
    assert ev.violations["climb"][0] == 0 and ev.violations["ceiling"][0] == 0
    # Climb 60 m over 10 m horizontal (limit 45°): excess 50; then 70 m is 10 above the ceiling.
    p = np.array([[[0, 0, 20], [10, 0, 80], [100, 0, 20]]], dtype=float)
    ev = model.evaluate(p)
    assert ev.violations["climb"][0] == pytest.approx(50.0)
    assert ev.violations["ceiling"][0] == pytest.approx(20.0)
    # A 90° turn with r_min 10 needs 10·tan 45° = 10 ≤ min(l)/2; legs of 4 and 50: short by 8.
    p = np.array([[[0, 0, 40], [4, 0, 40], [4, 50, 40], [100, 0, 20]]], dtype=float)
    ev = model.evaluate(p)
    need = 10 * math.tan(math.radians(45)) - 2
    assert ev.violations["turn"][0] >= need - 1e-9
    # Leaving the area by 7 m in y at one waypoint.
    p = np.array([[[0, 0, 40], [50, 57, 40], [100, 0, 20]]], dtype=float)
    assert model.evaluate(p).violations["area"][0] == pytest.approx(7.0)


def test_a_repeated_waypoint_does_not_hide_a_sharp_turn():
    scn = parse_scenario({"start": [0, 0], "goal": [0, 10], "area": [[-10, 60], [-10, 20]],
                          "constraints": {"min_turn_radius": 10}})
    model = CostModel(scn)
    u_turn = model.evaluate(np.array([[[0, 0], [50, 0], [0, 10]]], dtype=float))
    assert u_turn.violations["turn"][0] > 70 and not u_turn.feasible[0]
    repeated = model.evaluate(np.array([[[0, 0], [50, 0], [50, 0], [0, 10]]], dtype=float))
    assert repeated.violations["turn"][0] >= u_turn.violations["turn"][0]
    assert not repeated.feasible[0]


def test_clearance_checks_between_waypoints():
    """A segment whose ends are high enough but whose middle grazes a narrow peak is caught."""
    scn = parse_scenario({
        "start": [0, 0, 50], "goal": [100, 0, 50], "area": [[0, 100], [-50, 50]],
        "constraints": {"ceiling": 200},
        "terrain": {"kind": "peaks", "peak": [{"center": [50, 0], "height": 60, "spread": 1}]}})
    ev = CostModel(scn).evaluate(np.array([[[0, 0, 50], [100, 0, 50]]], dtype=float))
    assert ev.violations["clearance"][0] > 9.0


@st.composite
def populations(draw):
    n = draw(st.integers(1, 12))
    seed = draw(st.integers(0, 2 ** 31))
    return n, seed


@pytest.mark.parametrize("name", ["paper-2d", "paper-3d"])
@settings(max_examples=25, deadline=None)
@given(populations())
def test_batch_properties(name, data):
    n, seed = data
    problem = PathProblem(load_scenario(name))
    rng = np.random.default_rng(seed)
    X = rng.uniform(problem.lower, problem.upper, (n, problem.dims))
    ev = problem.evaluate(X)
    for arr in (ev.total, ev.length, ev.threat, ev.fuel, *ev.violations.values()):
        assert np.all(np.isfinite(arr)) and np.all(arr >= 0)
    order = rng.permutation(n)
    ev_perm = problem.evaluate(X[order])
    np.testing.assert_allclose(ev_perm.total, ev.total[order], rtol=1e-12)
    np.testing.assert_allclose(ev_perm.violation, ev.violation[order], rtol=1e-12, atol=1e-12)
    single = np.array([problem.objective_single(x) for x in X])
    np.testing.assert_allclose(single, problem(X), rtol=1e-12)


def test_encoding_round_trip_and_bounds_inside_area():
    problem = PathProblem(load_scenario("paper-2d"))
    rng = np.random.default_rng(1)
    X = rng.uniform(problem.lower, problem.upper, (50, problem.dims))
    np.testing.assert_allclose(problem.encoding.encode(problem.decode(X)), X, atol=1e-9)
    # Any decision vector inside the bounds decodes into the area.
    extremes = np.vstack([problem.lower, problem.upper])
    assert problem.evaluate(extremes).violations["area"].max() <= 1e-9
    straight = problem.decode(problem.encoding.straight()[None])[0]
    assert np.allclose(straight[:, 1], straight[:, 0] * 100 / 80)


def brute_segment_distance(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    """Distance from point c to segment ab, written out (the reference for the fast kernels)."""
    ab, ac = b - a, c - a
    denom = float(ab @ ab)
    t = 0.0 if denom == 0 else min(1.0, max(0.0, float(ac @ ab) / denom))
    return float(np.linalg.norm(a + t * ab - c))


def brute_closest_point(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Closest point of segment ab to c, written out."""
    ab, ac = b - a, c - a
    denom = float(ab @ ab)
    return a + (0.0 if denom == 0 else min(1.0, max(0.0, float(ac @ ab) / denom))) * ab


def random_segments(width: int, count: int = 400) -> tuple[np.ndarray, ...]:
    """Segments as rows (width, count) with the awkward cases: points and one through a center."""
    rng = np.random.default_rng(width)
    starts = rng.uniform(-50, 50, (width, count))
    steps = rng.uniform(-30, 30, (width, count))
    steps[:, :5] = 0.0  # zero-length segments are points
    centers = rng.uniform(-50, 50, (7, width))
    starts[:, 5] = centers[0] - 0.5 * steps[:, 5]  # a segment through a center
    return starts, steps, centers


@pytest.mark.parametrize("width", [2, 3])
def test_segment_distance_kernel_matches_the_direct_formula(width):
    starts, steps, centers = random_segments(width)
    d = segment_distance(starts, steps, centers)
    want = np.array([[brute_segment_distance(starts[:, m], starts[:, m] + steps[:, m], c)
                      for m in range(starts.shape[1])] for c in centers])
    assert d.shape == (7, 400)
    np.testing.assert_allclose(d ** 2, want ** 2, rtol=1e-12, atol=1e-12)
    assert d[0, 5] == pytest.approx(0.0, abs=1e-6)  # through the center


@pytest.mark.parametrize("width", [2, 3])
def test_segment_offsets_locate_the_closest_point(width):
    """−(u − τ)·û − û × ((c − a) × û) is the vector center → closest point (what the APF uses)."""
    starts, steps, centers = random_segments(width)
    K = len(centers)
    offsets, frames = segment_offsets(starts, steps, centers)
    unit = frames[:width]
    for k in (0, 3, 6):
        along = offsets[k]
        if width == 2:  # perpendicular unit p = (u_y, −u_x), (c − a) × û = (c − a)·p
            cross = offsets[K + k]
            away = -along * unit - cross * np.array([unit[1], -unit[0]])
        else:
            w = np.array([offsets[K + k], offsets[2 * K + k], offsets[3 * K + k]])
            away = -along * unit - np.cross(unit.T, w.T).T
        want = np.array([brute_closest_point(starts[:, m], starts[:, m] + steps[:, m], centers[k])
                         - centers[k] for m in range(starts.shape[1])]).T
        np.testing.assert_allclose(away, want, rtol=1e-10, atol=1e-10)


def test_no_fly_is_exact_far_from_the_origin():
    """Kilometre coordinates: a tangent segment stays feasible, a cut is measured to 1e-9 m."""
    x0, y0, r = 4.0e6, 3.0e6, 750.0
    scn = parse_scenario({"start": [x0 - 5000, y0], "goal": [x0 + 5000, y0],
                          "area": [[x0 - 6000, x0 + 6000], [y0 - 6000, y0 + 6000]],
                          "threat": [{"center": [x0, y0 + r], "radius": r, "factor": 1},
                                     {"center": [x0 + 3000, y0 - 2000], "radius": 300,
                                      "factor": 1}]})
    model = CostModel(scn)
    tangent = np.array([[[x0 - 5000, y0], [x0 + 5000, y0]]])
    assert model.evaluate(tangent).violations["no_fly"][0] == 0.0
    assert model.evaluate(tangent).feasible[0]
    cut = tangent + [0.0, 1e-3]
    assert model.evaluate(cut).violations["no_fly"][0] == pytest.approx(1e-3, abs=1e-9)


def test_threat_clamp_is_the_documented_minimum_distance():
    """A sample on a center scores t / MIN_THREAT_DISTANCE⁴ for that center, like Eq. 7 clamped."""
    scn = parse_scenario(TWO_D)
    path = np.array([[0, 0], [5, 3], [5, 7], [10, 0]], dtype=float)
    threat = CostModel(scn).evaluate(path[None]).threat[0]
    want = 0.0
    for a, b in zip(path[:-1], path[1:], strict=True):
        for s in range(1, 6):
            q = a + (2 * s - 1) / 10 * (b - a)
            for center, factor in (((5, 5), 2), ((8, -4), 3)):
                d = max(math.dist(q, center), MIN_THREAT_DISTANCE)
                want += np.linalg.norm(b - a) / 5 * factor / d ** 4
    assert threat == pytest.approx(want, rel=1e-9)


@pytest.mark.parametrize("name", ["paper-2d", "paper-3d"])
def test_batch_evaluation_does_not_page_fault_after_warm_up(name: str):
    """The batch temporaries live in the cost model's workspace (uavplan.workspace), whatever
    the malloc settings: evaluating again costs no page faults (with a temporary allocated
    and freed per call, glibc's malloc gave back and faulted in ~200 pages per 90 paths)."""
    resource = pytest.importorskip("resource")
    problem = PathProblem(load_scenario(name))
    X = np.random.default_rng(0).uniform(problem.lower, problem.upper, (90, problem.dims))
    for _ in range(5):
        problem(X)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(50):
        problem(X)
    faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before
    assert faults < 50


@pytest.mark.parametrize("name, waypoints", [("paper-3d", 20), ("jacksboro", 200)])
def test_the_compiled_turn_check_gives_numpys_values_bit_for_bit(name: str, waypoints: int,
                                                                 monkeypatch):
    """CostModel.turn with numba loaded (model.turn_kernel) and without, on random and
    near-straight populations (corners from sharp to collinear within rounding; jacksboro's
    150 m turn radius needs legs shorter than its default 20 waypoints give)."""
    import sys

    import numba  # noqa: F401  (loaded: the compiled pass)

    from uavplan.model.cost import coordinate_scale

    problem = PathProblem(load_scenario(name), waypoints=waypoints)
    rng = np.random.default_rng(3)
    X = rng.uniform(problem.lower, problem.upper, (300, problem.dims))
    X[::3] = np.clip(problem.encoding.straight() + rng.normal(0, 1e-3, X[::3].shape),
                     problem.lower, problem.upper)
    D = problem.waypoints
    X[1::3, :D] = 0.0  # straight over the ground: collinear vertices
    zigzag = np.where(np.arange(D) % 2, problem.lower[:D], problem.upper[:D])
    X[2::6, :D] = 0.9 * zigzag  # hairpins on short legs
    paths = problem.decode(X)
    seg = np.diff(paths, axis=1)
    seg_len = np.sqrt(np.einsum("nsd,nsd->ns", seg, seg))
    scale = coordinate_scale(paths)
    compiled = problem.cost.turn(seg, seg_len, scale)
    monkeypatch.delitem(sys.modules, "numba")
    plain = problem.cost.turn(seg, seg_len, scale)
    assert np.array_equal(compiled, plain)
    assert (plain > 0).any() and (plain == 0).any()
