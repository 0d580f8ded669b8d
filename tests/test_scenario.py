"""Scenario loading: the built-ins exactly as specified, and every rejection rule via the CLI."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import assert_user_error, run_cli, run_main

from uavplan.errors import ScenarioError
from uavplan.model.scenario_file import load_scenario, parse_scenario

BASE_2D = """
start = [0, 0]
goal = [80, 100]
[[threat]]
center = [40, 50]
radius = 5
factor = 2
"""

BASE_3D = """
start = [0, 0, 50]
goal = [100, 100, 50]
area = [[0, 100], [0, 100]]
[constraints]
ceiling = 200
min_clearance = 5
[terrain]
kind = "peaks"
[[terrain.peak]]
center = [50, 50]
height = 40
spread = 10
"""


def test_paper_2d_is_table_1():
    scn = load_scenario("paper-2d")
    assert scn.dim == 2 and scn.start == (0.0, 0.0) and scn.goal == (80.0, 100.0)
    table = [((10, 50), 10, 8), ((30, 80), 10, 4), ((90, 80), 10, 10), ((20, 20), 9, 6),
             ((50, 55), 10, 7), ((65, 38), 12, 6), ((60, 80), 10, 7), ((30, 42), 8, 5),
             ((60, 10), 10, 6), ((75, 65), 8, 8)]
    assert [(t.center, t.radius, t.factor) for t in scn.threats] == [
        (tuple(map(float, c)), float(r), float(f)) for c, r, f in table]
    assert scn.cost.k1 == 0.5 and scn.cost.k2 == 0.3 and scn.cost.samples == 5
    assert scn.waypoints == 20


def test_paper_3d_is_pinned():
    scn = load_scenario("paper-3d")
    assert scn.start == (0.0, 0.0, 100.0) and scn.goal == (100.0, 100.0, 100.0)
    assert scn.area == ((0.0, 100.0), (0.0, 100.0))
    assert [t.is_sphere for t in scn.threats] == [True, True, False]
    assert scn.constraints.ceiling == 200 and scn.constraints.min_clearance == 5
    assert scn.constraints.max_climb_deg == 45 and scn.constraints.min_turn_radius == 3
    # z(x, y) = Σ h·exp(−((x−cx)/sx)² − ((y−cy)/sy)²): at a peak's centre the others add a little.
    z = float(scn.ground.height(np.array(45.0), np.array(62.0)))
    others = sum(h * math.exp(-((45 - cx) / sx) ** 2 - ((62 - cy) / sy) ** 2)
                 for (cx, cy), h, (sx, sy) in [((20, 25), 130, (9, 9)), ((70, 30), 140, (10, 12)),
                                               ((30, 80), 120, (8, 10)), ((80, 75), 135, (9, 9)),
                                               ((55, 10), 90, (8, 8)), ((10, 60), 100, (8, 8)),
                                               ((90, 50), 110, (7, 9))])
    assert z == pytest.approx(150 + others, rel=1e-12)


def test_default_area_is_padded_bounding_box():
    scn = parse_scenario({"start": [0, 0], "goal": [30, 40],
                          "threat": [{"center": [50, 10], "radius": 5, "factor": 1}]})
    pad = 0.1 * 50
    assert scn.area == ((0 - pad, 55 + pad), (0 - pad, 40 + pad))


@pytest.mark.e2e
def test_cli_scenarios_lists_builtins():
    proc = run_main("scenarios")
    assert proc.returncode == 0
    assert "paper-2d" in proc.stdout and "paper-3d" in proc.stdout


@pytest.mark.parametrize("text, key, reason", [
    ("colour = 3\n" + BASE_2D, "colour", "unknown key"),
    (BASE_2D.replace("radius = 5", "raduis = 5"), "threat[0].raduis", "did you mean 'radius'"),
    (BASE_2D + "[cost]\nk1 = 'half'\n", "cost.k1", "must be a number"),
    (BASE_2D.replace("goal = [80, 100]", "goal = [80, 100, 3]"), "goal", "must have 2 numbers"),
    (BASE_2D.replace("goal = [80, 100]", "goal = [80, nan]"), "goal[1]", "finite"),
    (BASE_2D.replace("goal = [80, 100]", "goal = [80, inf]"), "goal[1]", "finite"),
    (BASE_2D.replace("start = [0, 0]", "start = [40, 52]"), "start", "inside threat[0]"),
    ("area = [[10, 90], [0, 110]]\n" + BASE_2D, "start", "outside the area"),
    (BASE_2D.replace("goal = [80, 100]", "goal = [0, 0]"), "goal", "differ"),
    (BASE_2D + "[constraints]\nceiling = 100\n", "constraints.ceiling", "only for 3D"),
    (BASE_2D + "[terrain]\nkind = 'peaks'\n", "terrain", "only for 3D"),
    (BASE_2D + "[cost]\nk1 = 0.7\nk2 = 0.4\n", "cost.k2", "k1 + k2 must be <= 1"),
    (BASE_2D.replace("radius = 5", "radius = 0"), "threat[0].radius", "must be > 0"),
    (BASE_2D.replace("factor = 2", "factor = -1"), "threat[0].factor", "must be >= 0"),
    (BASE_2D.replace("center = [40, 50]", "center = [40, 50, 3]"), "threat[0].center",
     "must have 2 numbers"),
    ("waypoints = 0\n" + BASE_2D, "waypoints", "must be >= 1"),
    ("waypoints = 2.5\n" + BASE_2D, "waypoints", "must be an integer"),
    (BASE_2D.replace("start = [0, 0]\n", ""), "start", "missing"),
    (BASE_2D + "[cost]\nsamples = 0\n", "cost.samples", ">= 1"),
    (BASE_3D.replace("ceiling = 200\n", ""), "constraints.ceiling", "required in 3D"),
    (BASE_3D.replace("start = [0, 0, 50]", "start = [0, 0, 250]"), "start", "above the ceiling"),
    (BASE_3D.replace("start = [0, 0, 50]", "start = [50, 50, 30]"), "start",
     "below ground + clearance"),
    (BASE_3D.replace("min_clearance = 5", "max_climb_deg = 0"), "constraints.max_climb_deg",
     "must be > 0"),
    (BASE_3D.replace('kind = "peaks"', 'kind = "peak"'), "terrain.kind", "did you mean 'peaks'"),
    (BASE_3D.replace("spread = 10", "spread = -1"), "terrain.peak[0].spread", ">= 0.01"),
    (BASE_3D + "[constraints.extra]\n", "constraints", "unknown key"),
    ("origin = [95, 0]\n" + BASE_2D, "origin", "must be a WGS84 latitude in (-90, 90)"),
    ("origin = [36.6]\n" + BASE_2D, "origin", "must have 2 numbers"),
])
@pytest.mark.e2e
def test_cli_rejects_bad_scenario(tmp_path, text, key, reason):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    proc = run_main("info", f)
    assert_user_error(proc, str(f), key, reason)


@pytest.mark.e2e
def test_cli_rejects_malformed_toml_with_line(tmp_path):
    f = tmp_path / "broken.toml"
    f.write_text("start = [0, 0]\ngoal = [1, 1\nname = 'x'\n")
    proc = run_main("info", f)
    assert_user_error(proc, str(f), "malformed TOML", "line")


@pytest.mark.e2e
def test_cli_rejects_missing_scenario():
    assert_user_error(run_main("info", "paper-2e"), "paper-2e", "did you mean 'paper-2d'")


@pytest.mark.e2e
def test_a_real_process_reports_a_bad_scenario_in_one_line(tmp_path):
    """`python -m uavplan info` on a bad file: exit 2 and one stderr line, nothing else."""
    f = tmp_path / "bad.toml"
    f.write_text(BASE_2D.replace("radius = 5", "raduis = 5"))
    assert_user_error(run_cli("info", f), str(f), "threat[0].raduis", "did you mean 'radius'")
    f.write_text("start = [0, 0]\ngoal = [1, 1\n")
    assert_user_error(run_cli("info", f), str(f), "malformed TOML")


def test_parse_error_names_file_key_reason():
    with pytest.raises(ScenarioError) as err:
        parse_scenario({"start": [0, 0], "goal": [1, 1], "cost": {"k3": 0.1}}, source="s.toml")
    assert (err.value.file, err.value.key) == ("s.toml", "cost.k3")
    assert "unknown key" in err.value.reason
