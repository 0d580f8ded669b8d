"""Time: the exact space-time checks against dense brute-force sampling (1 ms), time shifts and
reversals (hypothesis), the timeline in the outputs, and static plans unchanged by a departure."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from helpers import run_cli
from hypothesis import given, settings
from hypothesis import strategies as st

from uavplan.airspace.intents import read_intents
from uavplan.airspace.timed import MovingThreat, RoundMovers, TimedPolygons, TimedZone
from uavplan.airspace.types import Zone
from uavplan.model.cost import CostModel
from uavplan.model.scenario_file import load_scenario, parse_scenario

DATA = Path(__file__).parent / "data"
DT = 1e-3  # the brute force's time step (s)


def _sample_times(t0: float, t1: float, windows: list[tuple[float, float]]) -> np.ndarray:
    """1 ms steps over [t0, t1] that fall in a window, plus the windows' clipped ends."""
    grid = np.arange(t0, t1, DT)
    extra = [t0, t1] + [np.clip(w, t0, t1) for pair in windows for w in pair]
    ts = np.unique(np.concatenate([grid, np.array(extra, dtype=float).ravel()]))
    keep = np.zeros(len(ts), dtype=bool)
    for a, b in windows:
        keep |= (ts >= a) & (ts <= b)
    return ts[keep]


def _random_windows(rng: np.random.Generator) -> list[tuple[float, float]]:
    """One to three windows inside [-0.5, 2.5] s, or always."""
    if rng.random() < 0.3:
        return [(-np.inf, np.inf)]
    out = []
    for _ in range(int(rng.integers(1, 4))):
        a = rng.uniform(-0.5, 2.0)
        out.append((a, a + rng.uniform(0.05, 1.0)))
    return out


def test_moving_threats_agree_with_dense_sampling():
    """10 000 random segment × moving-disk pairs: the exact closest approach against 1 ms
    sampling differs by at most the relative speed × half a step, and never exceeds it."""
    rng = np.random.default_rng(25)
    pairs = 10_000
    checked = active = hits = 0
    for _ in range(pairs // 100):
        threats, windows = [], []
        for _ in range(100):
            knots = int(rng.integers(1, 5))
            times = np.sort(rng.uniform(-0.5, 2.5, knots))
            pos = rng.uniform(-20, 20, (knots, 2))
            win = _random_windows(rng)
            windows.append(win)
            threats.append(MovingThreat(rng.uniform(1, 10), 1.0,
                                        track=tuple((t, *p) for t, p in zip(times, pos,
                                                                           strict=True)),
                                        windows=tuple(win)))
        movers = RoundMovers.of(threats, 0.0, (0.0, 0.0))
        p = rng.uniform(-20, 20, (100, 2))
        v = rng.uniform(-20, 20, (100, 2))
        t0 = rng.uniform(0, 1, 100)
        t1 = t0 + rng.uniform(0, 1, 100)
        gap = movers.closest(p, v, t0, t1)  # (M, K): radius − closest approach
        for k, threat in enumerate(threats):
            m = k  # segment k against threat k
            ts = _sample_times(t0[m], t1[m], windows[k])
            checked += 1
            if not len(ts):
                assert gap[m, k] == -np.inf
                continue
            u = (ts - t0[m]) / (t1[m] - t0[m])
            uav = p[m] + u[:, None] * v[m]
            knot_t = np.array([kn[0] for kn in threat.track])
            knot_x = np.array([kn[1:] for kn in threat.track])
            where = np.column_stack([np.interp(ts, knot_t, knot_x[:, d]) for d in (0, 1)])
            sampled = threat.radius - np.min(np.linalg.norm(uav - where, axis=1))
            speed = np.linalg.norm(v[m]) / max(t1[m] - t0[m], 1e-12)
            if len(knot_t) > 1:
                speed += np.max(np.linalg.norm(np.diff(knot_x, axis=0), axis=1)
                                / np.maximum(np.diff(knot_t), 1e-12))
            assert gap[m, k] >= sampled - 1e-9
            assert gap[m, k] <= sampled + speed * DT / 2 + 1e-9
            active += 1
            hits += gap[m, k] > 0
    assert checked == pairs and active > 7_000 and hits > 500  # the pairs do meet often


def _inside(q: np.ndarray, ring: np.ndarray) -> np.ndarray:
    """Even-odd point-in-polygon test (independent of the library)."""
    x, y = q[:, 0:1], q[:, 1:2]
    a, b = ring, np.roll(ring, -1, axis=0)
    crosses = ((a[:, 1] > y) != (b[:, 1] > y))
    with np.errstate(divide="ignore", invalid="ignore"):
        xi = a[:, 0] + (y - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    return (crosses & (x < xi)).sum(axis=1) % 2 == 1


def _boundary_distance(q: np.ndarray, ring: np.ndarray) -> np.ndarray:
    a, b = ring, np.roll(ring, -1, axis=0)
    w = b - a
    t = np.clip(np.einsum("qej,ej->qe", q[:, None] - a, w) / np.einsum("ej,ej->e", w, w), 0, 1)
    return np.min(np.linalg.norm(q[:, None] - (a + t[..., None] * w), axis=2), axis=1)


@pytest.mark.parametrize("three_d", [False, True])
def test_timed_zones_and_volumes_agree_with_dense_sampling(three_d: bool):
    """Random segment × timed polygon pairs (2D), and × Volume4D prisms with a floor and a top
    and one window (3D), 5 000 each: the active depth against 1 ms sampling (the same
    decision, a depth never above the sampled one + the step)."""
    rng = np.random.default_rng(26 + three_d)
    dim = 3 if three_d else 2
    checked = hits = 0
    for _ in range(50):
        zones, rings = [], []
        for _ in range(100):
            n = int(rng.integers(3, 8))
            angles = np.sort(rng.uniform(0, 2 * np.pi, n))
            radii = rng.uniform(3, 10, n)  # star-shaped: simple, often concave
            ring = np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])
            ring += rng.uniform(-8, 8, 2)
            rings.append(ring)
            floor, top = (sorted(rng.uniform(-10, 10, 2)) if three_d else (None, None))
            win = [(a, a + rng.uniform(0.1, 1.0)) for a in [rng.uniform(-0.5, 2.0)]] \
                if three_d else _random_windows(rng)
            zones.append(TimedZone(Zone(tuple(map(tuple, ring)), (), "z", floor, top),
                                   tuple(win), "intent" if three_d else "timed_zone"))
        compiled = TimedPolygons.of(zones, 0.0, (0.0,) * dim)
        M = 100
        p = rng.uniform(-15, 15, (M, dim))
        v = rng.uniform(-20, 20, (M, dim))
        if three_d:  # mostly level flight through the bands
            p[:, 2] *= 0.3
            v[:, 2] *= 0.2
        t0 = rng.uniform(0, 1, M)
        t1 = t0 + rng.uniform(0, 1, M)
        seg, zone, depth = compiled.pair_depths(p, v, t0, t1)
        exact = dict(zip(zip(seg.tolist(), zone.tolist(), strict=True), depth.tolist(),
                         strict=True))
        for m in range(M):
            k = m
            ts = _sample_times(t0[m], t1[m], list(zones[k].windows))
            u = (ts - t0[m]) / (t1[m] - t0[m])
            q = p[m] + u[:, None] * v[m]
            inside = _inside(q[:, :2], rings[k])
            if three_d:
                inside &= (q[:, 2] >= zones[k].zone.floor) & (q[:, 2] <= zones[k].zone.top)
            d = np.zeros(len(q))
            if inside.any():
                d[inside] = _boundary_distance(q[inside, :2], rings[k])
                if three_d:
                    d[inside] = np.minimum(d[inside], np.minimum(
                        q[inside, 2] - zones[k].zone.floor, zones[k].zone.top - q[inside, 2]))
            sampled = float(d.max()) if len(d) else 0.0
            got = exact.get((m, k), 0.0)
            step = np.linalg.norm(v[m]) / max(t1[m] - t0[m], 1e-12) * DT / 2
            # the depth is exact for convex zones, a lower bound (zero only when clear) for
            # the others (airspace/zones.py)
            assert got <= sampled + step + 1e-9
            if compiled.zones.convex[k]:
                assert got >= sampled - 1e-9
            assert (got > 0) == (sampled > 0) or min(got, sampled) <= step + 1e-9
            checked += 1
            hits += got > 0
    assert checked == 5_000 and hits > 100


@settings(max_examples=60, deadline=None)
@given(shift=st.integers(-10 ** 6, 10 ** 6), seed=st.integers(0, 2 ** 32 - 1))
def test_shifting_every_time_changes_nothing(shift: int, seed: int):
    """Departure, windows and tracks all shifted by the same Δ: the same costs and violations."""
    rng = np.random.default_rng(seed)
    knots = np.round(np.sort(rng.uniform(0, 200, 3)))
    knots[1:] += np.arange(1, 3)  # strictly increasing
    track = [[float(t), float(x), float(y)] for t, (x, y) in
             zip(knots, rng.uniform(100, 900, (3, 2)), strict=True)]
    window = sorted(np.round(rng.uniform(0, 150, 2)).tolist())
    window[1] += 1

    def scenario(delta: int):
        return parse_scenario({
            "start": [0, 0], "goal": [1000, 0], "area": [[-100, 1100], [-600, 600]],
            "departure": delta, "vehicle": {"speed": 12},
            "zone": [{"polygon": [[400, -200], [600, -200], [600, 200], [400, 200]],
                      "active": [[window[0] + delta, window[1] + delta]]}],
            "threat": [{"track": [[t + delta, x, y] for t, x, y in track], "radius": 60,
                        "factor": 5}]})

    paths = np.concatenate([np.zeros((8, 1, 2)), rng.uniform(-500, 1100, (8, 4, 2)),
                            np.tile([[[1000.0, 0.0]]], (8, 1, 1))], axis=1)
    a = CostModel(scenario(0)).evaluate(paths)
    b = CostModel(scenario(shift)).evaluate(paths)
    assert np.array_equal(a.total, b.total)
    for kind in ("timed_zone", "moving_threat"):
        assert np.array_equal(a.violations[kind], b.violations[kind])


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1))
def test_reversal_keeps_the_closest_approach(seed: int):
    """A segment flown backwards in time against the threat's track reversed in time: the same
    closest approach (to rounding)."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 5))
    times = np.sort(rng.uniform(-1, 3, n))
    pos = rng.uniform(-20, 20, (n, 2))
    forward = MovingThreat(5.0, 1.0, track=tuple((t, *x) for t, x in zip(times, pos,
                                                                         strict=True)))
    backward = MovingThreat(5.0, 1.0, track=tuple((-t, *x) for t, x in
                                                  zip(times[::-1], pos[::-1], strict=True)))
    p, v = rng.uniform(-20, 20, (1, 2)), rng.uniform(-20, 20, (1, 2))
    t0 = rng.uniform(0, 1, 1)
    t1 = t0 + rng.uniform(0.01, 1, 1)
    a = RoundMovers.of([forward], 0.0, (0.0, 0.0)).closest(p, v, t0, t1)
    b = RoundMovers.of([backward], 0.0, (0.0, 0.0)).closest(p + v, -v, -t1, -t0)
    assert a[0, 0] == pytest.approx(b[0, 0], abs=1e-9)


@pytest.mark.e2e
def test_static_plan_is_unchanged_by_a_departure(tmp_path: Path):
    """A static scenario plans bit-identically with and without --departure: the flown points
    and J of plan.json are equal; the departure and one time per flown point are reported."""
    outs = []
    for extra in ([], ["--departure", "1234.5"]):
        out = tmp_path / f"run{len(extra)}"
        r = run_cli("plan", "paper-2d", "--iterations", "30", "--out", str(out), *extra)
        assert r.returncode == 0, r.stderr
        outs.append(json.loads((out / "plan.json").read_text()))
    a, b = outs
    assert a["flown"]["points"] == b["flown"]["points"]
    assert a["flown"]["cost"] == b["flown"]["cost"] and a["cost"] == b["cost"]
    assert a["departure"] is None and b["departure"] == 1234.5
    assert len(b["flown"]["times"]) == len(b["flown"]["points"])
    assert b["flown"]["times"][0] == 0.0
    assert (tmp_path / "run2" / "path.csv").read_text().splitlines()[0] == "x,y,t"
    assert (tmp_path / "run0" / "path.csv").read_text().splitlines()[0] == "x,y"


TIMED = """
name = "timed"
start = [0, 0]
goal = [1000, 0]
area = [[-100, 1100], [-600, 600]]
waypoints = 6
departure = 0
[vehicle]
speed = 10
[[zone]]
polygon = [[400, -650], [600, -650], [600, 650], [400, 650]]
active = [[0, 600]]
"""


@pytest.mark.e2e
def test_a_zone_active_while_crossing_is_avoided_or_reported(tmp_path: Path):
    """A wall-to-wall zone active for the first 600 s: no detour exists, so the plan is
    infeasible and says timed_zone; with departure 600 the zone is gone and the plan flies
    straight."""
    scn = tmp_path / "timed.toml"
    scn.write_text(TIMED)
    r = run_cli("plan", str(scn), "--iterations", "20", "--json")
    assert r.returncode == 3
    assert json.loads(r.stdout)["flown"]["violations"]["timed_zone"] > 0
    r = run_cli("plan", str(scn), "--iterations", "20")
    assert r.returncode == 3
    line = next(x for x in r.stdout.splitlines() if x.startswith("violations"))
    assert "timed_zone" in line  # the one-line summary names the new kind
    r = run_cli("plan", str(scn), "--iterations", "20", "--json", "--departure", "600")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["feasible"] and out["flown"]["violations"]["timed_zone"] == 0
    assert out["flown"]["times"][-1] == pytest.approx(100.0, rel=1e-6)


@pytest.mark.e2e
def test_moving_threat_is_dodged(tmp_path: Path):
    """A disk crossing the direct route when the UAV gets there: the plan is feasible and
    its flown path keeps out of the moving disk at every 1 ms."""
    scn = tmp_path / "moving.toml"
    scn.write_text(TIMED.split("[[zone]]")[0] + """
[[threat]]
center = [500, -500]
velocity = [0, 10]
radius = 80
factor = 1
""")
    r = run_cli("plan", str(scn), "--iterations", "40", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    pts, times = np.array(out["flown"]["points"]), np.array(out["flown"]["times"])
    ts = np.arange(0, times[-1], DT)
    where = np.column_stack([np.interp(ts, times, pts[:, d]) for d in (0, 1)])
    threat = np.column_stack([np.full(len(ts), 500.0), -500.0 + 10 * ts])
    assert np.min(np.linalg.norm(where - threat, axis=1)) >= 80 - 1e-6
    straight = np.column_stack([10 * ts[ts <= 100], np.zeros((ts <= 100).sum())])
    assert np.min(np.linalg.norm(straight - threat[ts <= 100], axis=1)) < 80  # it had to dodge


def test_real_interuss_operational_intent_reads():
    """InterUSS's prober request (a PutOperationalIntentReferenceParameters with 5 Volume4D
    extents) reads with its field values."""
    volumes = read_intents(DATA / "interuss_op_request_1.json")
    assert len(volumes) == 5
    v = volumes[0]
    assert v.polygon[0] == (32.59415886402617, -117.1035655786647)
    assert v.lower == pytest.approx(-7.827263749527558)
    assert v.upper == pytest.approx(114.09273234903256)
    assert v.end - v.start == pytest.approx(86400 + 240)


@pytest.mark.e2e
@pytest.mark.parametrize("edit, message", [
    (lambda d: d["extents"][1]["volume"].pop("outline_polygon"),
     "volume 2 (extents): volume: exactly one of outline_polygon and outline_circle"),
    (lambda d: d["extents"][0]["time_start"].update(value="yesterday"),
     "volume 1 (extents): time_start.value: 'yesterday' is not an RFC 3339 date-time"),
    (lambda d: d["extents"][2]["volume"]["altitude_lower"].update(reference="SFC"),
     "volume 3 (extents): volume.altitude_lower.reference must be 'W84'"),
])
def test_bad_intents_exit_2_naming_file_intent_and_field(tmp_path: Path, edit, message):
    data = json.loads((DATA / "interuss_op_request_1.json").read_text())
    edit(data)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    scn = tmp_path / "s.toml"
    shutil.copy(DATA / "interuss_op_request_1.json", tmp_path / "good.json")
    scn.write_text('coordinates = "wgs84"\nstart = [32.60, -117.12]\ngoal = [32.62, -117.09]\n'
                   'departure = "2020-06-09T17:00:00Z"\nintents = ["bad.json"]\n')
    r = run_cli("info", str(scn))
    assert r.returncode == 2
    assert "bad.json" in r.stderr and message in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_intents_in_a_scenario_are_avoided_in_time(tmp_path: Path):
    """The InterUSS volumes in a wgs84 scenario: a path through the first volume is an
    `intent` violation while the volume is active, and clear after its end (+ margin)."""
    shutil.copy(DATA / "interuss_op_request_1.json", tmp_path / "ops.json")
    body = ('coordinates = "wgs84"\nstart = [32.60, -117.12]\ngoal = [32.60, -117.09]\n'
            'intents = ["ops.json"]\nintent_margin = [10, 60]\n')
    during = tmp_path / "during.toml"
    during.write_text(body + 'departure = "2020-06-10T00:00:00Z"\n')
    after = tmp_path / "after.toml"
    after.write_text(body + 'departure = "2020-06-10T17:00:30Z"\n')  # crossing at 17:02:12
    scn = load_scenario(during)
    straight = np.array([[scn.start, scn.goal]], dtype=float)
    assert CostModel(scn).evaluate(straight).violations["intent"][0] > 0
    assert CostModel(load_scenario(after)).evaluate(straight).violations["intent"][0] > 0
    later = load_scenario(after, departure="2020-06-10T17:01:30Z")  # at 17:03:12
    assert CostModel(later).evaluate(straight).violations["intent"][0] == 0


@pytest.mark.e2e
def test_waiting_or_a_speed_change_clears_a_blocked_route(tmp_path: Path):
    """A wall-to-wall zone active for the first 60 s: `info` says waiting or a slower speed
    clears the straight route; with allow_wait the plan hovers before the zone and is
    feasible; with a speed range it flies slower and is feasible; its times say so."""
    base = TIMED.replace("active = [[0, 600]]", "active = [[0, 60]]")
    scn = tmp_path / "blocked.toml"
    scn.write_text(base)
    r = run_cli("info", str(scn), "--json")
    assert r.returncode == 0, r.stderr
    time = json.loads(r.stdout)["time"]
    assert not time["at_cruise_speed"]
    assert time["by_waiting"]["feasible"] and not time["by_waiting"]["allowed"]
    assert time["by_speed"]["feasible"] and time["by_speed"]["speed"] < 10
    r = run_cli("info", str(scn))
    assert "clear by waiting" in r.stdout and "needs [vehicle] allow_wait = true" in r.stdout
    for vehicle, check in (("allow_wait = true", "waits"), ("min_speed = 4", "speed")):
        scn.write_text(base.replace("speed = 10", f"speed = 10\n{vehicle}"))
        r = run_cli("plan", str(scn), "--iterations", "20", "--json")
        assert r.returncode == 0, r.stderr
        flown = json.loads(r.stdout)["flown"]
        assert flown["violations"]["timed_zone"] == 0
        times = np.array(flown["times"])
        pts = np.array(flown["points"])
        if check == "waits":
            assert max(flown["waits"]) > 0 and flown["speed"] == 10
        else:
            assert flown["speed"] < 10 and not any(flown["waits"])
        # independent: no point of the flight is inside the zone while it is active
        leave = times + np.array(flown["waits"])
        ts = np.arange(0, 60, DT)
        x = np.interp(ts, np.ravel(np.column_stack([times, leave])),
                      np.repeat(pts[:, 0], 2))
        assert not np.any((x > 400) & (x < 600))


@pytest.mark.parametrize("samples", [1, 3, 4, 5, 9])
def test_constant_velocity_fast_path_matches_the_general_kernels(samples: int):
    """Always-active threats of constant velocity take closed forms (timed_kernel.linear_fused):
    the same depths and Eq. 7 terms as the piecewise kernels, on 2 000 random pairs, 2D and
    3D (spheres and cylinders), whatever the number of samples (a first block of 4 with the
    depths, the others one by one; fewer than 4: the depths by linear_depth)."""
    from dataclasses import replace

    rng = np.random.default_rng(7)
    for dim in (2, 3):
        threats = [MovingThreat(float(rng.uniform(1, 8)), float(rng.uniform(0, 5)),
                                center=tuple(rng.uniform(-20, 20, dim if k % 2 else 2)),
                                velocity=tuple(rng.uniform(-5, 5, dim if k % 2 else 2)))
                   for k in range(40)]
        if dim == 2:
            threats = [replace(t, center=t.center[:2], velocity=t.velocity[:2]) for t in threats]
        fast = RoundMovers.of(threats, 0.0, (0.0,) * dim)
        slow = replace(fast, linear=np.zeros(len(threats), dtype=bool))
        p = rng.uniform(-20, 20, (50, dim))
        v = rng.uniform(-20, 20, (50, dim))
        t0 = rng.uniform(0, 5, 50)
        t1 = t0 + rng.uniform(0, 2, 50)
        length = np.linalg.norm(v, axis=1)
        fractions = (2 * np.arange(1, samples + 1) - 1) / (2 * samples)
        d_fast, c_fast = fast.depth_and_cost(p, v, t0, t1, length, fractions, 1e-6)
        d_slow, c_slow = slow.depth_and_cost(p, v, t0, t1, length, fractions, 1e-6)
        assert np.allclose(d_fast, d_slow, rtol=1e-9, atol=1e-9)
        assert np.allclose(c_fast, c_slow, rtol=1e-9, atol=0)
        assert (d_fast > 0).sum() > 10
        assert np.array_equal(fast.depth(p, v, t0, t1) > 0, d_slow > 0)


def test_time_doc_code_blocks_run():
    """Every python block of docs/time.md runs, in order, in one namespace."""
    import re

    text = (Path(__file__).parent.parent / "docs" / "time.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) >= 2
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, "docs/time.md", "exec"), namespace)  # noqa: S102


def test_ed269_applicability_maps_to_windows():
    """InterUSS's ED-269 geo-awareness sample: the weekend-evening concert area, a period
    without a schedule and a permanent zone, mapped onto windows within a horizon."""
    from datetime import datetime

    from uavplan.airspace.timed import applicability_windows

    features = json.loads((DATA / "interuss_geo_awareness_che_1.json").read_text())["features"]
    by_name = {f["identifier"]: f["applicability"] for f in features}

    def at(text: str) -> float:
        return datetime.fromisoformat(text).timestamp()

    week = (at("2022-06-20T00:00:00+00:00"), at("2022-06-27T00:00:00+00:00"))  # Mon–Mon
    concert = applicability_windows(by_name["Montreux Concert Area"], *week)
    assert concert == ((at("2022-06-25T17:00:00+00:00"), at("2022-06-25T23:59:59+00:00")),
                       (at("2022-06-26T17:00:00+00:00"), at("2022-06-26T23:59:59+00:00")))
    assert applicability_windows(by_name["Flugplatz Reichenbach"], *week) == (week,)
    late = (at("2023-07-01T00:00:00+00:00"), at("2023-07-02T00:00:00+00:00"))
    assert applicability_windows(by_name["Flugplatz Reichenbach"], *late) == ()
    assert applicability_windows(by_name["Lausanne Airport"], *late) == (late,)
    night = [{"permanent": "NO", "schedule": [{"day": ["ANY"], "startTime": "22:00:00Z",
                                               "endTime": "02:00:00Z"}]}]
    two = applicability_windows(night, week[0], week[0] + 2 * 86400)
    assert two[0] == (week[0], week[0] + 2 * 3600) and len(two) == 3
    with pytest.raises(ValueError, match="schedule\\[0\\].day"):
        applicability_windows([{"schedule": [{"day": ["MONDAY"]}]}], *week)
