"""Issue 24, items 3, 5, 6, 13, 14, 15, 16 and 18 through the command line: the one-to-one
geographic frame and its refusals, swapped [lat, lon] in zone files and scenarios, plan.json's
scenario path, 3D over flat ground with --home-altitude, the kernel-compilation notice, weights
up to 1e12, stale mission files and the plan hash, and three small refusals."""

from __future__ import annotations

import hashlib
import json
import os
import re
from pathlib import Path

import numpy as np
import pytest
from helpers import assert_user_error, run_cli, run_main

pytestmark = pytest.mark.e2e

SCENARIOS = Path(__file__).resolve().parents[1] / "src" / "uavplan" / "scenarios"


def _write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text)
    return path


def _geojson(folder: Path, name: str, polygons: dict[str, list[list[float]]]) -> Path:
    """A FeatureCollection of named polygons whose rings are given as written (no reordering)."""
    features = [{"type": "Feature", "properties": {"name": k},
                 "geometry": {"type": "Polygon", "coordinates": [ring + ring[:1]]}}
                for k, ring in polygons.items()]
    return _write(folder, name, json.dumps({"type": "FeatureCollection", "features": features}))


# --- item 15: the frame ---------------------------------------------------------------------

def test_a_start_beyond_the_frame_is_refused_not_mirrored(tmp_path: Path) -> None:
    """origin [0, 0], start [0, 100]: was planned "feasible" at longitude 80; now exit 2."""
    scn = _write(tmp_path, "far.toml", 'coordinates = "wgs84"\norigin = [0, 0]\n'
                                       "start = [0, 100]\ngoal = [0, 100.01]\n")
    line = assert_user_error(run_main("plan", scn, "--out", tmp_path / "out"), "far.toml: start",
                             "11,116 km from the origin (0, 0)", "0.5%", "1,000 km")
    assert "[lon, lat]" not in line  # no swap brings it in: no hint
    assert not (tmp_path / "out" / "plan.json").exists()


def test_local_coordinates_beyond_the_frame_are_refused(tmp_path: Path) -> None:
    """A local scenario with an origin and a goal 7 000 km out (NaN in the orthographic frame,
    a traceback with --json) is refused in one line."""
    scn = _write(tmp_path, "wide.toml", "origin = [36.5, -84.2]\nstart = [0, 0]\n"
                                        "goal = [7000000, 0]\n")
    assert_user_error(run_main("plan", scn, "--json"), "wide.toml: goal", "7,000 km")


def test_export_with_an_origin_refuses_a_path_beyond_the_frame(tmp_path: Path) -> None:
    """A local scenario without origin, exported with --origin: a 7 000 km path gets no file
    (was WPL items at 0.0, 0.0)."""
    scn = _write(tmp_path, "long.toml", "start = [0, 0]\ngoal = [7000000, 0]\nwaypoints = 3\n")
    out = tmp_path / "out"
    assert run_main("plan", scn, "--out", out, "--iterations", "2").returncode == 0
    proc = run_main("export", out / "plan.json", "--format", "waypoints,geojson",
                    "--origin", "0,0", "--home-altitude", "10")
    assert_user_error(proc, "mission export: the path", "km from the origin (0, 0)")
    assert not list(out.glob("mission*")) and not list(out.glob("path.geojson"))
    assert "NaN" not in (out / "plan.json").read_text()


@pytest.mark.parametrize("text", [
    'coordinates = "wgs84"\nstart = [89.9, 0]\ngoal = [89.9, 170]\n',  # across the pole
    'coordinates = "wgs84"\norigin = [89.99, 0]\nstart = [89.95, 0]\ngoal = [89.95, 180]\n',
    'coordinates = "wgs84"\nstart = [40, 0]\ngoal = [44, 6]\n'  # 800 km wide
    "[[threat]]\ncenter = [42, 3]\nradius = 50000\nfactor = 1\n",
    'coordinates = "wgs84"\nstart = [-16.5, 179.99]\ngoal = [-16.45, -179.95]\n',  # antimeridian
])
def test_no_runtime_warning_near_the_poles_or_over_wide_areas(tmp_path: Path, text: str) -> None:
    """plan (with plan.png and the report) and report run with RuntimeWarnings as errors."""
    scn = _write(tmp_path, "s.toml", text)
    env = {**os.environ, "PYTHONWARNINGS": "error::RuntimeWarning",
           "PYTHONPATH": str(Path(__file__).resolve().parents[1] / "src")}
    out = tmp_path / "out"
    proc = run_cli("plan", scn, "--out", out, "--report", "--iterations", "5", env=env)
    assert proc.returncode == 0, proc.stderr
    assert "Warning" not in proc.stderr and (out / "plan.png").stat().st_size > 0
    proc = run_cli("report", out, env=env)
    assert proc.returncode == 0 and "Warning" not in proc.stderr, proc.stderr


# --- item 3: swapped coordinates ------------------------------------------------------------

ROUTE = 'coordinates = "wgs84"\nstart = [45.0, 7.0]\ngoal = [45.02, 7.03]\n'
NEAR = [[7.010, 45.008], [7.016, 45.008], [7.016, 45.014], [7.010, 45.014]]  # [lon, lat]


def test_a_zone_written_lat_lon_is_refused_with_the_swap_hint(tmp_path: Path) -> None:
    """A GeoJSON feature given as [lat, lon] lands in Africa as written; near the route swapped:
    an error naming the file and the feature."""
    _geojson(tmp_path, "swapped.geojson", {"airfield": [p[::-1] for p in NEAR]})
    scn = _write(tmp_path, "s.toml", ROUTE + 'zones = ["swapped.geojson"]\n')
    assert_user_error(run_main("info", scn), "swapped.geojson: airfield:", "swapped",
                      "[lat, lon]", "allow_distant_zones", "--allow-distant-zones")


def test_a_national_file_with_far_zones_is_accepted(tmp_path: Path) -> None:
    """One zone near the flight and others hundreds of km away (a national file) plans."""
    far = {f"far {k}": [[p[0] + 3 + k, p[1] - 2] for p in NEAR] for k in range(5)}
    _geojson(tmp_path, "national.geojson", {"near": NEAR, **far})
    scn = _write(tmp_path, "s.toml", ROUTE + 'zones = ["national.geojson"]\n'
                                             "area = [[44.9, 45.1], [6.9, 7.1]]\n")
    proc = run_main("info", scn)
    assert proc.returncode == 0, proc.stderr


def test_a_file_whose_zones_are_all_far_needs_the_key_or_the_flag(tmp_path: Path) -> None:
    """None within 100 km: exit 2 with the hint; allow_distant_zones = true or the flag plans."""
    _geojson(tmp_path, "far.geojson", {"elsewhere": [[p[0] + 5, p[1]] for p in NEAR]})
    scn = _write(tmp_path, "s.toml", ROUTE + 'zones = ["far.geojson"]\n'
                                             "area = [[44.9, 45.1], [6.9, 7.1]]\n")
    assert_user_error(run_main("plan", scn), "far.geojson: none of its 1 zones comes within"
                      " 100 km", "elsewhere", "--allow-distant-zones")
    out = tmp_path / "out"
    proc = run_main("plan", scn, "--allow-distant-zones", "--iterations", "3", "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((out / "plan.json").read_text())["allow_distant_zones"] is True
    assert run_main("export", out / "plan.json", "--format", "plan").returncode == 0
    keyed = _write(tmp_path, "k.toml", "allow_distant_zones = true\n" + scn.read_text())
    assert run_main("info", keyed).returncode == 0
    assert run_main("info", scn, "--allow-distant-zones").returncode == 0


def test_a_swapped_start_gets_the_hint(tmp_path: Path) -> None:
    """start given as [lon, lat] (the origin defaulting to it): the goal is 'far'; the hint
    names the start."""
    scn = _write(tmp_path, "s.toml", 'coordinates = "wgs84"\nstart = [-84.2458, 36.5896]\n'
                                     "goal = [36.59, -84.24]\n")
    assert_user_error(run_main("info", scn), "s.toml: goal", "`start` as [lon, lat]?")


def test_degrees_hint_only_where_it_can_apply(tmp_path: Path) -> None:
    """A tiny local scenario's error has no "[lat, lon]" hint (item 18); real-looking degrees
    still get it, and an error of another key (cost) never does."""
    threat = "[[threat]]\ncenter = [{0}, {1}]\nradius = 0.1\nfactor = 1\n"
    tiny = _write(tmp_path, "tiny.toml", "start = [0, 0]\ngoal = [0.5, 0.5]\n"
                  + threat.format(0, 0))
    line = assert_user_error(run_main("info", tiny), "start")
    assert "lat, lon" not in line
    real = "start = [36.59, -84.24]\ngoal = [36.6, -84.23]\n"
    degrees = _write(tmp_path, "deg.toml", real + threat.format(36.59, -84.24))
    assert_user_error(run_main("info", degrees), "look like [lat, lon]")
    cost = _write(tmp_path, "cost.toml", real + "[cost]\nk1 = 2\n")
    assert "lat, lon" not in assert_user_error(run_main("info", cost), "cost.k1")


# --- item 5: plan.json's scenario path -------------------------------------------------------

def test_export_and_report_work_from_any_folder(tmp_path: Path) -> None:
    """A scenario given as a relative path: export and report of the plan from elsewhere."""
    work = tmp_path / "work"
    work.mkdir()
    (work / "p.toml").write_text((SCENARIOS / "paper-2d.toml").read_text())
    assert run_main("plan", "p.toml", "--out", "../out", "--iterations", "3",
                    cwd=work).returncode == 0
    recorded = json.loads((tmp_path / "out" / "plan.json").read_text())["scenario_file"]
    assert Path(recorded).is_absolute() and Path(recorded) == work / "p.toml"
    other = tmp_path / "other"
    other.mkdir()
    proc = run_main("export", "../out/plan.json", "--format", "plan", "--origin", "45,7",
                    cwd=other)
    assert proc.returncode == 0, proc.stderr
    assert run_main("report", "../out", cwd=other).returncode == 0


# --- item 6: 3D over flat ground -------------------------------------------------------------

def test_home_altitude_sets_flat_grounds_amsl_in_3d(tmp_path: Path) -> None:
    """paper-3d (flat ground) with --home-altitude 300: home 300 m AMSL, every altitude +300;
    a DEM scenario still refuses the flag."""
    out = tmp_path / "out"
    proc = run_main("plan", "paper-3d", "--out", out, "--export", "plan", "--origin", "45,7",
                    "--home-altitude", "300", "--no-fence", "--vehicle", "multirotor")
    assert proc.returncode == 0, proc.stderr
    assert "home 300.00 m AMSL" in proc.stdout
    doc = json.loads((out / "mission.plan").read_text())
    plan = json.loads((out / "plan.json").read_text())
    takeoff = doc["mission"]["items"][0]
    assert takeoff["Altitude"] == pytest.approx(plan["scenario_start"][2] + 300 if
                                                "scenario_start" in plan else
                                                plan["flown"]["points"][0][2] + 300, abs=1e-3)
    assert doc["mission"]["plannedHomePosition"][2] == pytest.approx(300.0)
    assert_user_error(run_main("plan", "jacksboro", "--out", tmp_path / "j", "--export", "plan",
                               "--home-altitude", "300"), "--home-altitude", "DEM")


# --- item 13: the compilation notice -----------------------------------------------------------

def test_the_first_run_says_it_compiles_and_the_second_does_not(tmp_path: Path) -> None:
    """A fresh numba cache: one line on stderr while the zone kernels compile; cached: none."""
    scn = _write(tmp_path, "z.toml", "start = [0, 0]\ngoal = [10, 0]\n[[zone]]\n"
                                     "polygon = [[4, -1], [6, -1], [6, 1], [4, 1]]\n")
    csv = _write(tmp_path, "p.csv", "x,y\n0,0\n5,3\n10,0\n")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"),
           "PYTHONPATH": str(Path(__file__).resolve().parents[1] / "src")}
    first = run_cli("evaluate", scn, "--path", csv, env=env, timeout=600)
    assert first.returncode == 0, first.stderr
    assert first.stderr.count("compiling the zone kernels, once after install") == 1
    second = run_cli("evaluate", scn, "--path", csv, env=env, timeout=600)
    assert second.returncode == 0 and "compiling" not in second.stderr
    assert second.stdout == first.stdout


# --- item 14: weights up to 1e12 ---------------------------------------------------------------

def test_threat_factors_up_to_1e12_plan_sanely(tmp_path: Path) -> None:
    """The benchmark's 1.7e6 is accepted; at 1e12 the plan is feasible, finite, and its J is no
    worse than the default plan's path scored with the same weights; 1e13 is refused."""
    base = (SCENARIOS / "paper-2d.toml").read_text()
    heavy = _write(tmp_path, "heavy.toml", re.sub(r"factor = [0-9.]+", "factor = 1e12", base))
    out = tmp_path / "out"
    proc = run_main("plan", heavy, "--json", "--out", out)
    assert proc.returncode == 0, proc.stderr
    got = json.loads(proc.stdout)
    assert got["feasible"] and np.isfinite(got["cost"]["total"])
    default = tmp_path / "default"
    assert run_main("plan", "paper-2d", "--out", default).returncode == 0
    scored = json.loads(run_main("evaluate", heavy, "--path", default / "path.csv",
                                 "--json").stdout)
    assert got["cost"]["total"] <= scored["cost"]["total"]
    assert run_main("info", _write(tmp_path, "b.toml", re.sub(
        r"factor = [0-9.]+", "factor = 1.7e6", base))).returncode == 0
    assert_user_error(run_main("info", _write(tmp_path, "c.toml", re.sub(
        r"factor = [0-9.]+", "factor = 1e13", base, count=1))), "factor")


# --- item 16: stale mission files and the plan hash ------------------------------------------

BLOCKED = ("start = [0, 0]\ngoal = [100, 0]\narea = [[-10, 110], [-10, 10]]\nwaypoints = 4\n"
           "[[zone]]\npolygon = [[40, -20], [60, -20], [60, 20], [40, 20]]\n")


def _canonical_hash(plan_json: Path) -> str:
    data = json.loads(plan_json.read_text())
    text = json.dumps(data, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def test_every_mission_file_records_its_plan_and_stale_ones_go(tmp_path: Path) -> None:
    """A feasible export records the plan's hash in .plan, GeoJSON and KML; an infeasible plan
    into the same folder, with or without --export, leaves none of the earlier files."""
    out = tmp_path / "out"
    flags = ("--origin", "45,7", "--home-altitude", "100")
    proc = run_main("plan", "paper-2d", "--out", out, "--export", "plan,waypoints,geojson,kml",
                    "--report", *flags)
    assert proc.returncode == 0, proc.stderr
    sha = _canonical_hash(out / "plan.json")
    assert json.loads((out / "mission.plan").read_text())["uavplan"]["plan_sha256"] == sha
    assert json.loads((out / "path.geojson").read_text())["uavplan"]["plan_sha256"] == sha
    assert f"<value>{sha}</value>" in (out / "path.kml").read_text()
    assert sha in (out / "report.html").read_text()
    blocked = _write(tmp_path, "blocked.toml", BLOCKED)
    assert run_main("plan", blocked, "--out", out, "--iterations", "3").returncode == 3
    left = sorted(p.name for p in out.iterdir())
    assert left == ["path.csv", "plan.json", "plan.png", "smoothed.csv"]
    assert run_main("plan", "paper-2d", "--out", out, "--export", "plan", *flags).returncode == 0
    proc = run_main("plan", blocked, "--out", out, "--iterations", "3", "--export", "plan",
                    *flags)
    assert proc.returncode == 3 and not list(out.glob("mission*"))


def test_export_and_report_check_the_hash(tmp_path: Path) -> None:
    """Exporting plan A into plan B's folder is refused; a mission file of another plan copied
    beside plan.json: `report` warns, `export` removes it."""
    a, b = tmp_path / "a", tmp_path / "b"
    for folder, seed in ((a, "1"), (b, "2")):
        assert run_main("plan", "paper-2d", "--out", folder, "--seed", seed, "--export", "plan",
                        "--origin", "45,7").returncode == 0
    assert_user_error(run_main("export", a / "plan.json", "--format", "plan", "--origin", "45,7",
                               "--out", b), "--out", "another plan's plan.json")
    assert run_main("export", a / "plan.json", "--format", "geojson", "--origin", "45,7",
                    "--home-altitude", "100").returncode == 0
    (b / "path.geojson").write_text((a / "path.geojson").read_text())
    proc = run_main("report", b)
    assert proc.returncode == 0 and "belong to another plan" in proc.stderr
    assert str(b / "path.geojson") in proc.stderr
    assert run_main("export", b / "plan.json", "--format", "plan",
                    "--origin", "45,7").returncode == 0
    assert not (b / "path.geojson").exists() and (b / "mission.plan").exists()


# --- item 18: three small refusals -------------------------------------------------------------

def test_a_trace_integer_beyond_float_range_is_one_line(tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert run_main("plan", "paper-2d", "--out", out, "--iterations", "2").returncode == 0
    text = (out / "plan.json").read_text()
    data = json.loads(text)
    data["trace"]["objective"][0] = 0  # placeholder replaced by a 400-digit integer below
    (out / "plan.json").write_text(json.dumps(data).replace('"objective": [0', '"objective": ['
                                                            + "9" * 400, 1))
    for args in (("export", out / "plan.json", "--format", "geojson", "--origin", "45,7"),
                 ("report", out)):
        assert_user_error(run_main(*args), "plan.json: trace", "finite numbers")


def test_plan_refuses_a_nan_time_limit(tmp_path) -> None:
    """NaN passes the option's range check (every comparison with it is false): plan()
    refuses it, one line naming the flag, nothing planned."""
    proc = run_main("plan", "paper-2d", "--time-limit", "nan", "--out", tmp_path / "o")
    assert_user_error(proc, "--time-limit", "finite")
    assert not (tmp_path / "o" / "plan.json").exists()


@pytest.mark.parametrize("command", ["plan", "reference"])
@pytest.mark.parametrize("value", ["nan", "inf", "1e300", "0"])
def test_a_time_limit_not_finite_and_positive_names_the_flag(command: str, value: str) -> None:
    """One option type for every --time-limit: NaN, infinity, beyond the longest timed wait,
    or zero."""
    assert_user_error(run_main(command, "paper-2d", "--time-limit", value), "--time-limit",
                      "finite number in (0,")


def test_a_5000_digit_integer_names_the_feature(tmp_path: Path) -> None:
    path = _geojson(tmp_path, "big.geojson", {"airfield": NEAR})
    path.write_text(path.read_text().replace("45.008", "9" * 5000, 1))
    scn = _write(tmp_path, "s.toml", ROUTE + 'zones = ["big.geojson"]\n')
    line = assert_user_error(run_main("info", scn), "big.geojson: feature 1 'airfield'",
                             "must be finite")
    assert "set_int_max_str_digits" not in line


def test_writers_refuse_non_finite_coordinates() -> None:
    """The guard every writer shares: NaN or infinity is never written, nor a stand-in 0, 0."""
    from uavplan.errors import UserError
    from uavplan.export.common import finite_or_refuse
    from uavplan.model.path_csv import path_csv_text

    finite_or_refuse("the path", np.array([1.0]), np.array([2.0]))
    for bad in (np.nan, np.inf):
        with pytest.raises(UserError, match="not finite; no file written"):
            finite_or_refuse("the path", np.array([1.0, bad]))
        with pytest.raises(UserError, match="path CSV: a coordinate is not finite"):
            path_csv_text(np.array([[0.0, 0.0], [bad, 1.0]]))


def test_export_refuses_the_scenarios_origin_swapped(tmp_path: Path) -> None:
    """--origin LON,LAT of a geographic scenario would move the whole mission: refused."""
    out = tmp_path / "out"
    assert run_main("plan", "jacksboro-airspace", "--out", out, "--iterations", "2").returncode \
        in (0, 3)
    assert_user_error(run_main("export", out / "plan.json", "--format", "plan", "--origin",
                               "-84.24583,36.58958"), "--origin", "swapped")
