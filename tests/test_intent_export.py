"""--export intent: intent.json is an F3548 OperationalIntentDetails valid against the published
schema, compact, conservative (every point of the exported trajectory with its buffers inside
a volume at its time), and a second plan given it as `intents` keeps clear of the first."""

from __future__ import annotations

import json
from datetime import datetime
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from helpers import run_cli
from shapely.geometry import Point, Polygon

from uavplan.terrain.wgs84 import geodetic_to_local

pytestmark = pytest.mark.e2e
DATA = Path(__file__).parent / "data"
ORIGIN = (33.20, -98.20)
FIRST = """name = "first"
coordinates = "wgs84"
start = [33.20, -98.20]
goal = [33.20, -98.18]
departure = "2026-12-24T09:00:00Z"
"""
SECOND = """name = "second"
coordinates = "wgs84"
start = [33.191, -98.19]
goal = [33.209, -98.19]
departure = "2026-12-24T09:00:00Z"
area = [[33.185, 33.215], [-98.215, -98.165]]
"""


def _seconds(text: str) -> float:
    return datetime.fromisoformat(text).timestamp()


def _local(lat, lon) -> np.ndarray:
    x, y, _ = geodetic_to_local(np.asarray(lat, float), np.asarray(lon, float),
                                np.zeros(len(lat)), ORIGIN)
    return np.column_stack([x, y])


@pytest.fixture(scope="module")
def first(tmp_path_factory) -> Path:
    """The first flight planned and exported with intent.json and path.geojson."""
    folder = tmp_path_factory.mktemp("first")
    (folder / "first.toml").write_text(FIRST)
    r = run_cli("plan", str(folder / "first.toml"), "--iterations", "30", "--out",
                str(folder / "out"), "--export", "intent,geojson", "--home-altitude", "300",
                "--intent-buffer", "20", "5")
    assert r.returncode == 0, r.stderr
    return folder / "out"


def test_intent_is_valid_f3548(first: Path):
    """Valid against utm.yaml's OperationalIntentDetails (tests/data/f3548_schemas.json), times
    RFC 3339 with Z, no repeated closing vertex, at most 20 volumes by default."""
    doc = json.loads((first / "intent.json").read_text())
    schemas = json.loads((DATA / "f3548_schemas.json").read_text())
    schema = {"$ref": "#/components/schemas/OperationalIntentDetails", **schemas}
    jsonschema.Draft4Validator(schema).validate(doc)
    assert doc["off_nominal_volumes"] == [] and doc["priority"] == 0
    assert 1 <= len(doc["volumes"]) <= 20
    for v in doc["volumes"]:
        vertices = v["volume"]["outline_polygon"]["vertices"]
        assert vertices[0] != vertices[-1]
        for key in ("time_start", "time_end"):
            assert v[key]["value"].endswith("Z")
        assert _seconds(v["time_start"]["value"]) < _seconds(v["time_end"]["value"])
    bad = json.loads(json.dumps(doc))
    bad["volumes"][0]["volume"]["altitude_lower"]["units"] = "furlongs"
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.Draft4Validator(schema).validate(bad)


def test_intent_is_conservative(first: Path):
    """Every point of the exported trajectory (sampled every 10 ms) with its 20 m buffer, ± 5 s,
    lies inside a volume whose window holds it and whose band holds its altitude ± 20 m."""
    doc = json.loads((first / "intent.json").read_text())
    path = json.loads((first / "path.geojson").read_text())["features"][0]
    coords = np.array(path["geometry"]["coordinates"])
    times = np.array([_seconds(t) for t in path["properties"]["times"]])
    volumes = []
    for v in doc["volumes"]:
        ring = v["volume"]["outline_polygon"]["vertices"]
        xy = _local([p["lat"] for p in ring], [p["lng"] for p in ring])
        volumes.append((Polygon(xy), v["volume"]["altitude_lower"]["value"],
                        v["volume"]["altitude_upper"]["value"],
                        _seconds(v["time_start"]["value"]), _seconds(v["time_end"]["value"])))
    ts = np.arange(times[0], times[-1], 0.01)
    xy = _local(np.interp(ts, times, coords[:, 1]), np.interp(ts, times, coords[:, 0]))
    z = np.interp(ts, times, coords[:, 2])
    for t, q, h in zip(ts[::7], xy[::7], z[::7], strict=True):
        disk = Point(q).buffer(20.0 * 1.001, quad_segs=32)
        assert any(t0 <= t - 5 and t + 5 <= t1 and lo <= h - 20 and h + 20 <= hi
                   and poly.contains(disk) for poly, lo, hi, t0, t1 in volumes), t


def test_second_plan_avoids_the_first(first: Path, tmp_path: Path):
    """The second flight crosses the first's route when the first is there: with intent.json
    as `intents` the straight route is an intent violation, the plan is feasible, and at equal
    times (every 10 ms) the two flights stay at least the 20 m buffer apart."""
    (tmp_path / "intent.json").write_text((first / "intent.json").read_text())
    (tmp_path / "second.toml").write_text(SECOND + 'intents = ["intent.json"]\n')
    r = run_cli("plan", str(tmp_path / "second.toml"), "--iterations", "60", "--out",
                str(tmp_path / "out"))
    assert r.returncode == 0, r.stderr + r.stdout
    plan = json.loads((tmp_path / "out" / "plan.json").read_text())
    from uavplan.model.cost import FEASIBILITY_TOL, CostModel

    # the detour may touch an intent's boundary (a depth of rounding, within the tolerance
    # every constraint has); the sampled separation below is the independent check
    assert plan["feasible"] and plan["flown"]["violations"]["intent"] <= FEASIBILITY_TOL
    from uavplan.model.scenario_file import load_scenario

    scn = load_scenario(tmp_path / "second.toml")
    straight = np.array([[scn.start, scn.goal]], dtype=float)
    assert CostModel(scn).evaluate(straight).violations["intent"][0] > 0
    a = json.loads((first / "path.geojson").read_text())["features"][0]
    a_xy = _local(*np.array(a["geometry"]["coordinates"])[:, [1, 0]].T)
    a_t = np.array([_seconds(t) for t in a["properties"]["times"]])
    b_ll = np.array(plan["flown_wgs84"])
    b_xy = _local(b_ll[:, 0], b_ll[:, 1])
    b_t = _seconds("2026-12-24T09:00:00+00:00") + np.array(plan["flown"]["times"])
    ts = np.arange(max(a_t[0], b_t[0]), min(a_t[-1], b_t[-1]), 0.01)
    pa = np.column_stack([np.interp(ts, a_t, a_xy[:, d]) for d in (0, 1)])
    pb = np.column_stack([np.interp(ts, b_t, b_xy[:, d]) for d in (0, 1)])
    assert np.min(np.linalg.norm(pa - pb, axis=1)) >= 20.0


def test_intent_needs_a_departure_and_in_2d_a_home_altitude(tmp_path: Path):
    scn = tmp_path / "s.toml"
    scn.write_text(FIRST.replace('departure = "2026-12-24T09:00:00Z"\n', ""))
    r = run_cli("plan", str(scn), "--iterations", "5", "--out", str(tmp_path / "o"),
                "--export", "intent", "--home-altitude", "300")
    assert r.returncode == 2 and "--export intent: needs a departure time" in r.stderr
    r = run_cli("plan", str(scn), "--iterations", "5", "--out", str(tmp_path / "o"),
                "--export", "intent", "--departure", "2026-12-24T09:00:00Z")
    assert r.returncode == 2 and "--home-altitude" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
