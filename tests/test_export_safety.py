"""Mission export through the real command line: no mission file for a path that fails its
constraints unless --allow-infeasible (then a loud warning and files that say so), `export`
re-checks plan.json against its scenario, 2D missions in AMSL need --home-altitude, and every
file and output line says which altitude frame it uses."""

from __future__ import annotations

import json
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from helpers import assert_user_error, run_main, warnings_of

pytestmark = pytest.mark.e2e

ORIGIN = "47.397,8.545"
MISSION_NAMES = ("mission.plan", "mission.waypoints", "path.geojson", "path.kml")
KML = {"k": "http://www.opengis.net/kml/2.2"}
#: The bare search (no seed, no polish): BA on paper-3d then ends infeasible.
BARE = ("--no-seed", "--no-polish")


def mission_files(folder: Path) -> list[str]:
    """The mission files in a folder, plain or marked INFEASIBLE."""
    return sorted(p.name for p in folder.iterdir()
                  if p.suffix in (".plan", ".waypoints", ".geojson", ".kml"))


def one_stderr_line(proc) -> str:
    """The single stderr line of a command (no traceback)."""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    return lines[0]


@pytest.fixture(scope="module")
def infeasible(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The issue's case: BA on paper-3d ends infeasible (no_fly, climb, clearance)."""
    out = tmp_path_factory.mktemp("ba3d")
    proc = run_main("plan", "paper-3d", "-a", "ba", *BARE, "--out", out, "--export", "plan,kml",
                    "--origin", ORIGIN)
    assert proc.returncode == 3
    line = one_stderr_line(proc)
    assert line.startswith("uavplan: no mission files written: the polyline path is infeasible")
    for fragment in ("no_fly", "climb", "clearance", "--allow-infeasible",
                     "mission-INFEASIBLE.plan", "path-INFEASIBLE.kml"):
        assert fragment in line
    return out


def test_plan_writes_no_mission_file_for_an_infeasible_path(infeasible: Path) -> None:
    assert (infeasible / "plan.json").exists() and (infeasible / "plan.png").exists()
    assert mission_files(infeasible) == []
    assert json.loads((infeasible / "plan.json").read_text())["feasible"] is False


def test_plan_json_reports_the_refusal(tmp_path: Path) -> None:
    proc = run_main("plan", "paper-3d", "-a", "ba", *BARE, "--out", tmp_path, "--export", "kml",
                    "--origin", ORIGIN, "--json")
    assert proc.returncode == 3
    out = json.loads(proc.stdout)
    assert out["exported"] == {} and "no mission files written" in out["export"]["refused"]
    assert "no mission files written" in one_stderr_line(proc)


def test_allow_infeasible_warns_and_the_files_say_so(tmp_path: Path) -> None:
    proc = run_main("plan", "paper-3d", "-a", "ba", *BARE, "--out", tmp_path, "--export",
                    "plan,waypoints,geojson,kml", "--origin", ORIGIN, "--allow-infeasible")
    assert proc.returncode == 3  # still no feasible path
    warning = proc.stderr.splitlines()[0]
    assert warning.startswith("uavplan: WARNING: the exported polyline path is INFEASIBLE")
    assert "must not be flown" in warning and "mission-INFEASIBLE.plan" in warning
    assert mission_files(tmp_path) == ["mission-INFEASIBLE.plan", "mission-INFEASIBLE.waypoints",
                                       "path-INFEASIBLE.geojson", "path-INFEASIBLE.kml"]
    assert "INFEASIBLE polyline path" in proc.stdout
    about = json.loads((tmp_path / "mission-INFEASIBLE.plan").read_text())["uavplan"]
    assert about["feasible"] is False and about["status"].startswith("INFEASIBLE")
    assert "no_fly" in about["status"]
    path = json.loads((tmp_path / "path-INFEASIBLE.geojson").read_text())["features"][0]
    assert path["properties"]["feasible"] is False
    assert path["properties"]["description"].startswith("INFEASIBLE")
    doc = ET.parse(tmp_path / "path-INFEASIBLE.kml").getroot().find("k:Document", KML)
    assert doc.find("k:name", KML).text.endswith("(INFEASIBLE)")
    assert doc.find("k:description", KML).text.startswith("INFEASIBLE")


def test_export_rechecks_the_plan_and_exits_3(infeasible: Path, tmp_path: Path) -> None:
    proc = run_main("export", infeasible / "plan.json", "--format", "plan,geojson", "--out",
                    tmp_path, "--origin", ORIGIN)
    assert proc.returncode == 3 and proc.stdout == ""
    assert "no mission files written" in one_stderr_line(proc)
    assert mission_files(tmp_path) == []
    allowed = run_main("export", infeasible / "plan.json", "--format", "geojson", "--out",
                       tmp_path, "--origin", ORIGIN, "--allow-infeasible")
    assert allowed.returncode == 0
    assert one_stderr_line(allowed).startswith("uavplan: WARNING")
    assert mission_files(tmp_path) == ["path-INFEASIBLE.geojson"]


def test_an_edited_plan_claiming_feasibility_is_not_trusted(tmp_path: Path) -> None:
    """plan.json says feasible, but its path now cuts a threat: export re-evaluates, refuses."""
    good = tmp_path / "good"
    assert run_main("plan", "paper-2d", "--out", good, "--population", "30",
                    "--iterations", "10").returncode == 0
    data = json.loads((good / "plan.json").read_text())
    data["path"][10] = [50.0, 55.0]  # the centre of threat 4
    data["smoothed"]["points"][60] = [50.0, 55.0]
    data["flown"]["points"][len(data["flown"]["points"]) // 2] = [50.0, 55.0]
    assert data["feasible"] is True and data["smoothed"]["feasible"] is True
    (good / "plan.json").write_text(json.dumps(data))
    proc = run_main("export", good / "plan.json", "--format", "plan", "--origin", "45,7")
    assert proc.returncode == 3 and "no_fly" in one_stderr_line(proc)
    assert mission_files(good) == []


def test_a_stale_mission_file_cannot_pass_for_an_infeasible_path(infeasible: Path,
                                                                  tmp_path: Path) -> None:
    """A mission.plan left in the folder by an earlier export is removed, and the message says
    so: it could otherwise be flown as this plan's mission."""
    folder = tmp_path / "d"
    shutil.copytree(infeasible, folder)
    (folder / "mission.plan").write_text("{}")
    (folder / "path.kml").write_text("<kml/>")
    proc = run_main("export", folder / "plan.json", "--format", "plan", "--origin", ORIGIN)
    assert proc.returncode == 3
    line = one_stderr_line(proc)
    assert f"removed the earlier {folder / 'mission.plan'}" in line
    assert mission_files(folder) == ["path.kml"]  # not asked for: left alone


def test_a_feasible_export_names_its_frames(tmp_path: Path) -> None:
    proc = run_main("plan", "jacksboro", "--out", tmp_path, "--export", "plan,waypoints,kml",
                    "--altitude-mode", "relative")
    assert proc.returncode == 0, proc.stderr
    line = next(ln for ln in proc.stdout.splitlines() if ln.startswith("exported"))
    assert f"{tmp_path / 'mission.plan'} (relative to home)" in line
    assert f"{tmp_path / 'mission.waypoints'} (relative to home)" in line
    assert f"{tmp_path / 'path.kml'} (AMSL)" in line and " m AMSL)" in line
    about = json.loads((tmp_path / "mission.plan").read_text())["uavplan"]
    assert about["feasible"] is True and about["altitude_mode"] == "relative"
    assert about["altitudes"].startswith("metres above home") and about["home_amsl_m"] > 300
    assert mission_files(tmp_path) == ["mission.plan", "mission.waypoints", "path.kml"]
    assert warnings_of(proc.stderr) == ""


# ---- 2D missions and their home altitude -------------------------------------------------

@pytest.fixture(scope="module")
def plan_2d(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("p2")
    assert run_main("plan", "paper-2d", "--out", out, "--population", "30",
                    "--iterations", "10").returncode == 0
    return out / "plan.json"


@pytest.mark.parametrize("args, fragment", [
    (["--format", "plan", "--altitude-mode", "amsl"], "mission.plan"),
    (["--format", "waypoints", "--altitude-mode", "amsl"], "mission.waypoints"),
    (["--format", "geojson"], "path.geojson"),
    (["--format", "kml,plan"], "path.kml"),
])
def test_amsl_export_of_a_2d_plan_needs_the_home_altitude(plan_2d: Path, tmp_path: Path,
                                                          args: list[str], fragment: str) -> None:
    proc = run_main("export", plan_2d, *args, "--origin", "45,7", "--out", tmp_path)
    assert_user_error(proc, "--home-altitude", fragment, "2D")
    assert not tmp_path.exists() or mission_files(tmp_path) == []
    proc = run_main("plan", "paper-2d", "--out", tmp_path, "--export", args[1], "--origin",
                    "45,7", *args[2:], "--iterations", "1")
    assert_user_error(proc, "--home-altitude")
    assert not (tmp_path / "plan.json").exists()  # refused before any work


def test_2d_amsl_mission_flies_at_home_plus_altitude(plan_2d: Path, tmp_path: Path) -> None:
    proc = run_main("export", plan_2d, "--format", "plan,waypoints,geojson,kml", "--origin",
                    "45,7", "--home-altitude", "412", "--altitude", "60", "--altitude-mode",
                    "amsl", "--out", tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "home 412.00 m AMSL" in proc.stdout
    for name in MISSION_NAMES:
        assert f"{tmp_path / name} (AMSL)" in proc.stdout
    doc = json.loads((tmp_path / "mission.plan").read_text())
    assert doc["mission"]["plannedHomePosition"][2] == 412.0
    flown = [it for it in doc["mission"]["items"] if it["command"] in (16, 22)]
    assert {(it["frame"], it["AltitudeMode"], it["Altitude"]) for it in flown} == {(0, 2, 472.0)}
    assert doc["uavplan"]["altitudes"] == "metres above mean sea level (AMSL)"
    rows = [r.split("\t") for r in (tmp_path / "mission.waypoints").read_text().splitlines()[1:]]
    assert float(rows[0][10]) == 412.0  # home row, AMSL
    assert {(r[2], float(r[10])) for r in rows[1:-1]} == {("0", 472.0)}
    geo = json.loads((tmp_path / "path.geojson").read_text())["features"][0]
    assert {c[2] for c in geo["geometry"]["coordinates"]} == {472.0}
    assert geo["properties"]["altitude"] == "metres above mean sea level (AMSL)"
    kml = ET.parse(tmp_path / "path.kml").getroot()
    coords = kml.find(".//k:LineString/k:coordinates", KML).text.split()
    assert {float(c.split(",")[2]) for c in coords} == {472.0}
    assert "Altitudes: metres above mean sea level" in kml.find(".//k:description", KML).text


def test_2d_relative_mission_says_its_home_is_unknown(plan_2d: Path, tmp_path: Path) -> None:
    proc = run_main("export", plan_2d, "--format", "plan,waypoints", "--origin", "45,7",
                    "--out", tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "home's AMSL height not given" in proc.stdout
    assert f"{tmp_path / 'mission.plan'} (relative to home)" in proc.stdout
    about = json.loads((tmp_path / "mission.plan").read_text())["uavplan"]
    assert about["home_amsl_m"] is None and "was not given" in about["altitudes"]
    items = json.loads((tmp_path / "mission.plan").read_text())["mission"]["items"]
    assert {(it["frame"], it["Altitude"]) for it in items if it["command"] == 16} == {(3, 50.0)}


@pytest.mark.parametrize("scenario, args, flag", [
    ("paper-3d", ["--altitude", "60"], "--altitude"),
    ("jacksboro", ["--home-altitude", "300"], "--home-altitude"),  # flat 3D takes it (item 6)
])
def test_2d_only_options_are_refused_in_3d(tmp_path: Path, scenario: str, args: list[str],
                                           flag: str) -> None:
    proc = run_main("plan", scenario, "--out", tmp_path, "--export", "plan", "--origin",
                    ORIGIN, *args, "--iterations", "1")
    assert_user_error(proc, flag, "only for 2D")
    assert not (tmp_path / "plan.json").exists()


@pytest.mark.parametrize("args, flag", [
    (["--home-altitude", "1e6"], "--home-altitude"),
    (["--home-altitude", "nan"], "--home-altitude"),
    (["--altitude", "0"], "--altitude"),
    (["--altitude", "inf"], "--altitude"),
    (["--tolerance", "nan"], "--tolerance"),
])
def test_export_numbers_must_be_finite_and_in_range(plan_2d: Path, args: list[str],
                                                    flag: str) -> None:
    assert_user_error(run_main("export", plan_2d, "--format", "plan", "--origin", "45,7",
                               *args), flag)
