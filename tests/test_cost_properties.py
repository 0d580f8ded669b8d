"""Properties of the batch cost on random scenarios and random paths (hypothesis).

Scenarios: random disks (2D) or random spheres and vertical cylinders over flat ground (3D),
random weights, sample counts and constraints. Paths: random polylines of 2–8 points in and
around the area, with the awkward cases drawn on purpose (a point on a threat centre, repeated
points, i.e. zero-length segments). Checked against definitions and independent brute force,
each with a tolerance that a correct implementation cannot exceed, so nothing can flake.
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uavplan.model.cost import FEASIBILITY_TOL, VIOLATION_KINDS, CostModel, Evaluation
from uavplan.model.scenario_file import parse_scenario

#: Examples per property (a few seconds in all); UAVPLAN_HYPOTHESIS_EXAMPLES=2000 for a long hunt.
EXAMPLES = int(os.environ.get("UAVPLAN_HYPOTHESIS_EXAMPLES", "40"))
PROPERTY = settings(max_examples=EXAMPLES, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])
#: Relative size of a rounding error a correct kernel may make (coordinates of ~1e4 m: ~1e-12).
REL = 1e-9


def floats(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


@st.composite
def scenarios(draw: st.DrawFn, dim: int) -> dict[str, Any]:
    """A valid scenario mapping: area, start, goal, threats, weights and constraints."""
    width, height = draw(floats(5.0, 400.0)), draw(floats(5.0, 400.0))
    x0, y0 = draw(floats(-1e4, 1e4)), draw(floats(-1e4, 1e4))
    size = min(width, height)
    ceiling = draw(floats(50.0, 300.0)) if dim == 3 else None
    clearance = draw(floats(0.0, 20.0)) if dim == 3 else 0.0

    def point() -> list[float]:
        p = [x0 + draw(floats(0.0, 1.0)) * width, y0 + draw(floats(0.0, 1.0)) * height]
        return p + ([draw(floats(clearance, ceiling))] if dim == 3 else [])

    start, goal = point(), point()
    if math.dist(start[:2], goal[:2]) < 1e-3 * size:
        goal[0] = x0 + width if start[0] < x0 + width / 2 else x0
    threats = []
    for _ in range(draw(st.integers(0, 5))):
        center = [x0 + draw(floats(-0.1, 1.1)) * width, y0 + draw(floats(-0.1, 1.1)) * height]
        if dim == 3 and draw(st.booleans()):
            center.append(draw(floats(0.0, ceiling)))  # a sphere; else a vertical cylinder
        radius = draw(floats(0.02, 0.4)) * size
        clear = all(math.dist(p[:len(center)], center) > radius * (1 + 1e-6)
                    for p in (start, goal))
        if clear:  # start and goal must lie outside every zone
            threats.append({"center": center, "radius": radius, "factor": draw(floats(0, 10))})
    k1 = draw(floats(0.0, 1.0))
    cost = {"k1": k1, "k2": draw(floats(0.0, 1.0 - k1)), "samples": draw(st.integers(1, 6)),
            "fuel_per_length": draw(floats(0.0, 3.0)), "penalty": draw(floats(1.0, 1e4))}
    data: dict[str, Any] = {"start": start, "goal": goal, "threat": threats, "cost": cost,
                            "area": [[x0, x0 + width], [y0, y0 + height]]}
    if dim == 3:
        cost["hover_energy"] = draw(floats(0.0, 3.0))
        data["constraints"] = {"ceiling": ceiling, "min_clearance": clearance,
                               "max_climb_deg": draw(st.sampled_from([90.0, 60.0, 30.0, 5.0])),
                               "min_turn_radius": draw(floats(0.0, 0.05 * size))}
    else:
        data["constraints"] = {"min_turn_radius": draw(st.sampled_from([0.0, 0.02 * size]))}
    return data


@st.composite
def paths(draw: st.DrawFn, data: dict[str, Any], count: int) -> np.ndarray:
    """count random polylines (count, P, dim) in and around the area."""
    (xa, xb), (ya, yb) = data["area"]
    dim = len(data["start"])
    top = data["constraints"].get("ceiling") or 0.0
    points = draw(st.integers(2, 8))
    out = np.empty((count, points, dim))
    for n in range(count):
        for i in range(points):
            kind = draw(st.sampled_from(["free"] * 6 + ["centre", "repeat", "ends"]))
            if kind == "centre" and data["threat"]:
                c = draw(st.sampled_from(data["threat"]))["center"]
                p = list(c) + [draw(floats(0.0, top))] * (dim - len(c))
            elif kind == "repeat" and i > 0:
                p = list(out[n, i - 1])
            elif kind == "ends":
                p = data["start"] if i == 0 else data["goal"]
            else:
                p = [xa + draw(floats(-0.25, 1.25)) * (xb - xa),
                     ya + draw(floats(-0.25, 1.25)) * (yb - ya)]
                p += [draw(floats(-0.2, 1.2)) * top] if dim == 3 else []
            out[n, i] = p
    return out


def cases(dim: int, count: int = 1) -> st.SearchStrategy[tuple[dict[str, Any], np.ndarray]]:
    """A scenario and count paths in it."""
    return scenarios(dim).flatmap(lambda d: st.tuples(st.just(d), paths(d, count)))


def fields(ev: Evaluation) -> dict[str, np.ndarray]:
    """Every number an evaluation reports, by name."""
    out = {"total": ev.total, "length": ev.length, "threat": ev.threat, "fuel": ev.fuel,
           "objective": ev.objective}
    out.update({f"violations.{k}": ev.violations[k] for k in VIOLATION_KINDS})
    return out


def scale(data: dict[str, Any], path: np.ndarray) -> float:
    """The size of the coordinates involved (for absolute tolerances)."""
    coords = [abs(v) for row in data["area"] for v in row] + [float(np.abs(path).max())]
    return max(1.0, *coords)


def sample_distances(model: CostModel, path: np.ndarray) -> float:
    """Smallest distance from one of Eq. 7's sample points to a threat centre."""
    a, b = path[:-1], path[1:]
    f = model.sample_fractions
    q = a[:, None] + f[None, :, None] * (b - a)[:, None]  # (S, samples, dim)
    best = math.inf
    for centers in (model.disk_centers, model.sphere_centers):
        if len(centers):
            w = centers.shape[1]
            d = np.linalg.norm(q[..., None, :w] - centers, axis=-1)
            best = min(best, float(d.min()))
    return best


def threat_tolerance(model: CostModel, paths: np.ndarray, size: float
                     ) -> tuple[float, float] | None:
    """(rtol, atol) within which rounding of the coordinates (relative REL of size) may move the
    threat term of these paths; None when a sample comes too close to a centre to tell.

    d² = |q|² − 2 q·c + |c|² (the monomial form the kernel uses) is exact to a few ulps of |q|²,
    so 1/d⁴ to ~(|q| / d)² ulps; a segment length off by REL·size changes l·Σ t/d⁴ by that much.
    """
    paths = paths.reshape(-1, *paths.shape[-2:])
    dmin = min(sample_distances(model, p) for p in paths)
    if not dmin > 1e-3 * size:
        return None
    far = float(np.abs(paths - model.origin).max()) + 1.0
    rtol = 1e-12 + 64 * np.finfo(float).eps * (far / dmin) ** 2
    atol = REL * size * paths.shape[1] * float(np.sum(model.threat_factors)) / dmin ** 4
    return rtol, atol


#: Terms computed without BLAS products: a path's value cannot depend on its batch.
ELEMENTWISE = ("length", "fuel", "violations.area", "violations.ceiling", "violations.climb",
               "violations.turn", "violations.timed_zone", "violations.moving_threat",
               "violations.intent")
#: Terms that go through matrix products (BLAS), whose rounding depends on where a path's rows
#: fall in the batch (test_batch_dependence_is_a_few_ulps_at_most).
THROUGH_BLAS = ("threat", "violations.no_fly", "violations.clearance", "total", "objective")


@pytest.mark.parametrize("dim", [2, 3])
@PROPERTY
@given(data=st.data())
def test_a_path_scores_the_same_alone_and_in_any_batch(dim: int, data: st.DataObject) -> None:
    scenario, batch = data.draw(cases(dim, count=data.draw(st.integers(2, 6))), label="case")
    model = CostModel(parse_scenario(scenario))
    whole = fields(model.evaluate(batch))
    order = data.draw(st.permutations(range(len(batch))), label="order")
    shuffled = fields(model.evaluate(batch[order]))
    tol = REL * scale(scenario, batch) * batch.shape[1] * max(1, len(scenario["threat"]))
    for i, path in enumerate(batch):
        alone = fields(model.evaluate(path))  # one (P, dim) path is a batch of one
        assert set(alone) == set(ELEMENTWISE) | set(THROUGH_BLAS)
        for name, values in alone.items():
            assert values.shape == (1,)
            others = (whole[name][i], shuffled[name][order.index(i)])
            if name in ELEMENTWISE:
                assert values[0] == others[0] == others[1], (name, i)  # bit-identical
            elif name.startswith("violations."):
                np.testing.assert_allclose(others, values[0], rtol=1e-12, atol=tol,
                                           err_msg=name)
            elif (bound := threat_tolerance(model, path, scale(scenario, batch))) is not None:
                rtol, atol = bound  # threat, and total and objective that contain it
                atol = atol + tol * (1.0 + model.penalty)
                np.testing.assert_allclose(others, values[0], rtol=rtol, atol=atol, err_msg=name)


# A path's threat term and terrain clearance may change in the last bits with the batch it is
# evaluated in: BLAS rounds a row of a matrix product by its place in the batch, and uavplan
# keeps BLAS for speed (einsum would make them bit-identical at a quarter of the 2D throughput).
# The claim is therefore "a few ulps", checked here on the two cases that showed it.
BATCH_CASES = [pytest.param("tiny-3d", "threat", id="threat-of-a-3-point-path"),
               pytest.param("paper-3d", "clearance", id="clearance-on-paper-3d")]


@pytest.mark.parametrize("case, term", BATCH_CASES)
def test_batch_dependence_is_a_few_ulps_at_most(case: str, term: str) -> None:
    """One path alone and the same path first in a batch of two: equal to 8 ulps."""
    if case == "tiny-3d":
        scenario = parse_scenario({
            "start": [0.0, 13.0, 0.0], "goal": [5.0, 13.0, 0.0], "area": [[0, 5], [0, 13]],
            "threat": [{"center": [0.0, 0.0, 0.0], "radius": 1.25, "factor": 0.0},
                       {"center": [0.0, 0.0], "radius": 1.25, "factor": 5.0},
                       {"center": [0.0, 0.0], "radius": 1.25, "factor": 1.0}],
            "cost": {"samples": 1}, "constraints": {"ceiling": 50.0}})
        batch = np.array([[[0.0, 13.0, 0.0], [0.0, 13.0, 0.0], [0.0, 0.0, 0.0]],
                          [[0.0, 0.0, 0.0]] * 3])
    else:
        from uavplan.model.problem import PathProblem
        from uavplan.model.scenario_file import load_scenario

        scenario = load_scenario("paper-3d")
        problem = PathProblem(scenario)
        X = np.random.default_rng(739).uniform(problem.lower, problem.upper, (2, problem.dims))
        batch = problem.decode(X)
    model = CostModel(scenario)
    alone, first = fields(model.evaluate(batch[0])), fields(model.evaluate(batch))
    key = term if term == "threat" else f"violations.{term}"
    assert abs(alone[key][0] - first[key][0]) <= 8 * np.spacing(abs(alone[key][0]))
    assert all(alone[name][0] == first[name][0] for name in ELEMENTWISE)


@PROPERTY
@given(case=cases(2, count=2))
def test_2d_terms_are_finite_non_negative_and_add_up(case) -> None:
    scenario, batch = case
    model = CostModel(parse_scenario(scenario))
    ev = model.evaluate(batch)
    for name, values in fields(ev).items():
        assert np.all(np.isfinite(values)) and np.all(values >= 0), name
    np.testing.assert_array_equal(
        ev.total, model.k1 * ev.length + model.k2 * ev.threat + model.k3 * ev.fuel)
    np.testing.assert_array_equal(ev.objective, ev.total + model.penalty * ev.violation)
    assert np.array_equal(ev.feasible, np.all([ev.violations[k] <= FEASIBILITY_TOL
                                               for k in VIOLATION_KINDS], axis=0))
    seg = np.linalg.norm(np.diff(batch, axis=1), axis=2)
    np.testing.assert_allclose(ev.length, seg.sum(axis=1), rtol=1e-12, atol=1e-12)


@PROPERTY
@given(case=cases(3, count=2))
def test_3d_terms_are_finite_non_negative_and_add_up(case) -> None:
    scenario, batch = case
    model = CostModel(parse_scenario(scenario))
    ev = model.evaluate(batch)
    for name, values in fields(ev).items():
        assert np.all(np.isfinite(values)) and np.all(values >= 0), name
    np.testing.assert_array_equal(
        ev.total, model.k1 * ev.length + model.k2 * ev.threat + model.k3 * ev.fuel)
    hover = model.hover_energy * np.sum(batch[..., 2] ** 2, axis=1) / (2 * model.ceiling)
    np.testing.assert_allclose(ev.fuel, model.fuel_per_length * ev.length + hover,
                               rtol=1e-12, atol=1e-12)
    # over flat ground the clearance shortfall of a segment is at its lower end
    lowest = np.minimum(batch[:, :-1, 2], batch[:, 1:, 2])
    want = np.maximum(model.min_clearance - lowest, 0.0).sum(axis=1)
    np.testing.assert_allclose(ev.violations["clearance"], want, rtol=1e-12, atol=1e-9)
    want = np.maximum(batch[..., 2] - model.ceiling, 0.0).sum(axis=1)
    np.testing.assert_allclose(ev.violations["ceiling"], want, rtol=1e-12, atol=1e-12)


def brute_no_fly(scenario: dict[str, Any], path: np.ndarray, steps: int = 4000
                 ) -> tuple[float, float, float]:
    """Dense sampling of every segment against every zone, independently of the kernels:
    (Σ depth from the samples, smallest sampled margin distance − radius, sample spacing).

    The true distance of a segment to a centre is at most the sampled one and at least the
    sampled one less half the spacing, so each sampled depth is within spacing/2 of the truth.
    """
    t = np.linspace(0.0, 1.0, steps + 1)[:, None]
    total, margin, spacing = 0.0, math.inf, 0.0
    for a, b in zip(path[:-1], path[1:], strict=True):
        for threat in scenario["threat"]:
            c = np.asarray(threat["center"], dtype=float)
            w = len(c)
            pts = a[:w] + t * (b[:w] - a[:w])
            d = float(np.min(np.linalg.norm(pts - c, axis=1)))
            total += max(threat["radius"] - d, 0.0)
            margin = min(margin, d - threat["radius"])
            spacing = max(spacing, float(np.linalg.norm(b[:w] - a[:w])) / steps)
    return total, margin, spacing


def shapely_no_fly(scenario: dict[str, Any], path: np.ndarray, tiny: float
                   ) -> tuple[float, float]:
    """2D: Σ over segments and disks of max(r − distance, 0), distances by GEOS (shapely), and
    the smallest distance − radius. A segment shorter than ``tiny`` is taken as its start
    point (GEOS divides by the squared length, which underflows for denormal segments)."""
    total, margin = 0.0, math.inf
    for a, b in zip(path[:-1], path[1:], strict=True):
        short = math.dist(a, b) < tiny
        seg = shapely.Point(a) if short else shapely.LineString([a, b])
        for threat in scenario["threat"]:
            d = shapely.distance(seg, shapely.Point(threat["center"]))
            total += max(threat["radius"] - d, 0.0)
            margin = min(margin, d - threat["radius"])
    return total, margin


@PROPERTY
@given(case=cases(2))
def test_2d_no_fly_is_zero_exactly_when_no_segment_enters_a_disk(case) -> None:
    scenario, batch = case
    path = batch[0]
    no_fly = float(CostModel(parse_scenario(scenario)).evaluate(path).violations["no_fly"][0])
    tol = REL * scale(scenario, path)
    depth, margin = shapely_no_fly(scenario, path, tiny=tol)
    terms = (len(path) - 1) * max(1, len(scenario["threat"]))
    assert no_fly == pytest.approx(depth, abs=tol * terms)
    if margin > tol:  # clearly outside every disk
        assert no_fly == 0.0
    if margin < -tol:  # clearly inside one
        assert no_fly > 0.0
    sampled, _, spacing = brute_no_fly(scenario, path)
    assert abs(no_fly - sampled) <= (spacing / 2 + tol) * terms


@PROPERTY
@given(case=cases(3))
def test_3d_no_fly_is_zero_exactly_when_no_segment_enters_a_zone(case) -> None:
    scenario, batch = case
    path = batch[0]
    no_fly = float(CostModel(parse_scenario(scenario)).evaluate(path).violations["no_fly"][0])
    tol = REL * scale(scenario, path)
    depth, margin, spacing = brute_no_fly(scenario, path)
    terms = (len(path) - 1) * max(1, len(scenario["threat"]))
    assert abs(no_fly - depth) <= (spacing / 2 + tol) * terms
    if margin - spacing / 2 > tol:  # even the true distances are outside every zone
        assert no_fly == 0.0
    if margin < -tol:  # a sample point lies inside a zone
        assert no_fly > 0.0


def turns_well_conditioned(path: np.ndarray, size: float) -> bool:
    """False when rounding the coordinates by ~1e-12·size may change a turn a lot: a leg
    shorter than 1e-6·size that is not exactly zero, or a turn just short of a U-turn (tan(Δψ/2)
    blows up there)."""
    legs = np.diff(path[:, :2], axis=0)
    lengths = np.hypot(legs[:, 0], legs[:, 1])
    if np.any((lengths > 0) & (lengths < 1e-6 * size)):
        return False
    u, v = legs[:-1], legs[1:]
    angle = np.abs(np.arctan2(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0], np.sum(u * v, axis=1)))
    return not np.any((angle > math.pi - 1e-3) & (angle < math.pi))


@pytest.mark.parametrize("dim", [2, 3])
@PROPERTY
@given(data=st.data())
def test_translating_everything_keeps_the_violations(dim: int, data: st.DataObject) -> None:
    """Shift the scenario and the path horizontally: every violation, the length and the
    threat term stay (up to rounding of the shifted coordinates)."""
    scenario, batch = data.draw(cases(dim), label="case")
    dx, dy = data.draw(floats(-1e4, 1e4), label="dx"), data.draw(floats(-1e4, 1e4), label="dy")
    shift = np.zeros(dim)
    shift[:2] = dx, dy
    moved = {**scenario,
             "start": list(np.add(scenario["start"], shift)),
             "goal": list(np.add(scenario["goal"], shift)),
             "area": [[v + dx for v in scenario["area"][0]], [v + dy for v in scenario["area"][1]]],
             "threat": [{**t, "center": list(np.add(t["center"], shift[:len(t["center"])]))}
                        for t in scenario["threat"]]}
    model, model_moved = CostModel(parse_scenario(scenario)), CostModel(parse_scenario(moved))
    before, after = model.evaluate(batch), model_moved.evaluate(batch + shift)
    tol = REL * (scale(scenario, batch) + abs(dx) + abs(dy))
    terms = batch.shape[1] * max(1, len(scenario["threat"]))
    for kind in VIOLATION_KINDS:
        if kind == "turn" and not turns_well_conditioned(batch[0], scale(scenario, batch)):
            continue  # rounding the shifted points can turn such a leg by a lot
        np.testing.assert_allclose(after.violations[kind], before.violations[kind],
                                   rtol=1e-6 if kind == "turn" else 1e-9, atol=tol * terms,
                                   err_msg=kind)
    np.testing.assert_allclose(after.length, before.length, rtol=1e-9, atol=tol * terms)
    bound = threat_tolerance(model, batch, scale(scenario, batch) + abs(dx) + abs(dy))
    if bound is not None:
        np.testing.assert_allclose(after.threat, before.threat, rtol=bound[0], atol=bound[1])


@pytest.mark.parametrize("dim", [2, 3])
@PROPERTY
@given(data=st.data())
def test_reversing_a_path_keeps_every_term(dim: int, data: st.DataObject) -> None:
    """Flown backwards a path has the same length, threat samples (the midpoint fractions are
    symmetric), fuel, turns and violations; only the rounding differs."""
    scenario, batch = data.draw(cases(dim), label="case")
    path = batch[0]
    model = CostModel(parse_scenario(scenario))
    forward, backward = model.evaluate(path), model.evaluate(path[::-1].copy())
    tol = REL * scale(scenario, path) * path.shape[0] * max(1, len(scenario["threat"]))
    for kind in VIOLATION_KINDS:
        np.testing.assert_allclose(backward.violations[kind], forward.violations[kind],
                                   rtol=1e-9, atol=tol, err_msg=kind)
    for name in ("length", "fuel"):
        np.testing.assert_allclose(getattr(backward, name), getattr(forward, name), rtol=1e-9,
                                   atol=tol, err_msg=name)
    bound = threat_tolerance(model, path, scale(scenario, path))
    if bound is not None:
        np.testing.assert_allclose(backward.threat, forward.threat, rtol=bound[0], atol=bound[1])
