"""`uavplan report DIR`: self-contained, deterministic HTML for plan and compare folders."""

from __future__ import annotations

import csv
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from helpers import run_main
from PIL import Image

from uavplan.experiment.campaign import load_campaign
from uavplan.experiment.outputs import CampaignResults
from uavplan.model.scenario_file import load_scenario
from uavplan.optimize import algorithms
from uavplan.planning.planfile import read_plan
from uavplan.planning.planner import plan as make_plan
from uavplan.viz.figures import MAX_GRID, terrain_grid, vertical_scale
from uavplan.viz.report import campaign_report, plan_report

ALGORITHM = next(a for a in ("cpfiba", "deba", "ba") if a in algorithms())
LIMIT = 10_000_000  # bytes: the page must stay under about 10 MB
ALGOS = ("ba", "deba", "cpfiba")
e2e = pytest.mark.e2e


def run_cli(*args: str) -> tuple[int, str, str]:
    """Run the real entry point in-process: exit code, stdout, stderr."""
    proc = run_main(*args)
    return proc.returncode, proc.stdout, proc.stderr


def quick_plan(scenario: str, folder: Path) -> Path:
    """A small-budget `uavplan plan --out` folder."""
    code, _, err = run_cli("plan", scenario, "-a", ALGORITHM, "--population", "10",
                           "--iterations", "3", "--out", str(folder))
    assert code in (0, 3), err
    return folder


def script_sources(page: str) -> list[str]:
    """External resources a page would fetch: script src and link href attributes."""
    return re.findall(r"<script[^>]*\ssrc=", page) + re.findall(r"<link[^>]*\shref=", page)


@e2e
def test_plan_2d_report_is_one_offline_file_and_deterministic(tmp_path: Path) -> None:
    folder = quick_plan("paper-2d", tmp_path / "a")
    code, out, err = run_cli("report", str(folder))
    assert code == 0, err
    report = folder / "report.html"
    assert str(report) in out
    page = report.read_text(encoding="utf-8")
    assert len(page.encode()) < LIMIT
    assert script_sources(page) == []
    assert "plotly.js v" in page[:5_000_000]  # the library itself is inline
    for div in ("map2d", "convergence"):
        assert f'id="{div}"' in page
    assert 'id="map3d"' not in page
    plan = json.loads((folder / "plan.json").read_text())
    assert f"{plan['cost']['total']:.6g}" in page
    first = report.read_bytes()
    run_cli("report", str(folder))
    assert report.read_bytes() == first
    moved = tmp_path / "elsewhere"
    shutil.copytree(folder, moved)
    (moved / "report.html").unlink()
    run_cli("report", str(moved))
    assert (moved / "report.html").read_bytes() == first


@e2e
def test_plan_3d_report_has_terrain_threat_solids_and_paths(tmp_path: Path) -> None:
    folder = quick_plan("paper-3d", tmp_path / "p")
    code, _, err = run_cli("report", str(folder))
    assert code == 0, err
    page = (folder / "report.html").read_text(encoding="utf-8")
    assert len(page.encode()) < LIMIT
    for div in ("map2d", "map3d", "convergence"):
        assert f'id="{div}"' in page
    data = newplot_data(page, "map3d")
    kinds = [t["type"] for t in data]
    scenario = load_scenario("paper-3d")
    assert kinds.count("surface") == 1 + len(scenario.threats)  # terrain + one solid per threat
    assert all(t["opacity"] < 1 for t in data[1:1 + len(scenario.threats)])
    names = [t.get("name") for t in data if t["type"] == "scatter3d"]
    assert "optimised polyline" in names and any(n.startswith("flown") for n in names)
    assert all("clearance" in t["hovertemplate"] for t in data
               if t["type"] == "scatter3d" and t.get("name") not in ("start", "goal"))


@e2e
def test_plan_json_with_a_moved_scenario_file_falls_back_to_the_builtin(tmp_path: Path) -> None:
    folder = quick_plan("paper-2d", tmp_path / "p")
    plan = json.loads((folder / "plan.json").read_text())
    plan["scenario_file"] = str(tmp_path / "gone" / "paper-2d.toml")
    (folder / "plan.json").write_text(json.dumps(plan))
    code, _, err = run_cli("report", str(folder))
    assert code == 0, err
    assert "paper-2d" in (folder / "report.html").read_text(encoding="utf-8")


FINE_TERRAIN = """
name = "fine"
start = [0, 0, 150]
goal = [1000, 1000, 150]
area = [[0, 1000], [0, 1000]]
waypoints = 3
[constraints]
ceiling = 400
[terrain]
kind = "peaks"
[[terrain.peak]]
center = [500, 500]
height = 100
spread = 0.5
"""


@e2e
def test_fine_terrain_is_downsampled_so_the_page_stays_small(tmp_path: Path) -> None:
    scenario_file = tmp_path / "fine.toml"
    scenario_file.write_text(FINE_TERRAIN)
    scenario = load_scenario(scenario_file)
    assert scenario.ground.resolution < 0.2  # 5000+ samples per axis at full resolution
    xs, ys, gz = terrain_grid(scenario)
    assert len(xs) == len(ys) == MAX_GRID and gz.shape == (MAX_GRID, MAX_GRID)
    path = [[0, 0, 150], [300, 300, 150], [500, 520, 160], [700, 700, 150], [1000, 1000, 150]]
    plan = {"scenario": "fine", "scenario_file": str(scenario_file), "algorithm": "ba",
            "seed": 0, "feasible": True, "cost": {"total": 1.0}, "path": path,
            "path_length": 1414.2, "history": [3.0, 2.0, 1.0],
            "smoothed": {"points": path, "length": 1414.2, "feasible": True,
                         "method": "polyline"}}
    folder = tmp_path / "plan"
    folder.mkdir()
    (folder / "plan.json").write_text(json.dumps(plan))
    code, _, err = run_cli("report", str(folder))
    assert code == 0, err
    assert (folder / "report.html").stat().st_size < LIMIT


def make_compare_folder(root: Path) -> Path:
    """The files of a compare folder in the pinned layout of `uavplan compare --out` (issue 4),
    without its campaign store."""
    folder = root / "cmp"
    folder.mkdir()
    rng = np.random.default_rng(1)
    header = ["algorithm", "seed", "feasible", "total", "length", "threat", "fuel",
              "path_length", "evaluations", "time_s", "convergence_time_s", "success"]
    with (folder / "runs.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for k, algo in enumerate(ALGOS):
            for seed in range(6):
                total = 150.0 - 20 * k + rng.normal(0, 5)
                w.writerow([algo, seed, "true", total, total * 0.8, 0.01, total, total * 1.1,
                            2700, 0.5, 0.3, ""])
    with (folder / "summary.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["algorithm", "runs", "feasible", "median_J", "best_J"])
        for k, algo in enumerate(ALGOS):
            w.writerow([algo, 6, 6, 150.0 - 20 * k, 140.123456789 - 20 * k])
    (folder / "summary.md").write_text("| algorithm | runs |\n|---|---|\n| ba | 6 |\n")
    (folder / "stats.md").write_text(
        "# Pairwise Wilcoxon rank-sum tests\n\nHolm-corrected p values on J.\n\n"
        "| pair | p | p_holm | effect |\n|:---|---:|---:|---:|\n"
        "| ba vs cpfiba | 0.0022 | 0.0065 | 1.00 |\n| deba vs cpfiba | 0.0411 | 0.0822 | 0.72 |\n"
        "- effect: Vargha-Delaney A\n")
    for name in ("convergence.png", "paths.png"):
        Image.new("RGB", (40, 30), (200, 30, 30)).save(folder / name)
    return folder


@e2e
def test_compare_files_without_their_store_are_refused_in_one_line(tmp_path: Path) -> None:
    """The report no longer parses a compare folder's Markdown and CSV files: without its
    campaign.sqlite a folder is not a compare folder (exit 2, one line, nothing written)."""
    folder = make_compare_folder(tmp_path)
    code, out, err = run_cli("report", str(folder))
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("uavplan: error: ")
    assert (f"{folder}: not a plan folder (plan.json), a fleet folder (fleet.json) nor a"
            f" compare folder (campaign.sqlite)") in err
    assert not (folder / "report.html").exists()


@pytest.fixture(scope="module")
def real_3d_campaign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One small paper-3d campaign folder, shared (the tests copy it before changing it)."""
    return make_real_compare_folder(tmp_path_factory.mktemp("campaign"), "paper-3d")


@e2e
def test_a_compare_folder_whose_store_was_removed_is_refused(real_3d_campaign: Path,
                                                             tmp_path: Path) -> None:
    folder = tmp_path / "copy"
    shutil.copytree(real_3d_campaign, folder)
    for name in ("campaign.sqlite", "campaign.sqlite-wal", "campaign.sqlite-shm"):
        (folder / name).unlink(missing_ok=True)
    assert (folder / "runs.csv").exists() and (folder / "summary.md").exists()
    code, _, err = run_cli("report", str(folder))
    assert code == 2 and err.count("\n") == 1 and "nor a compare folder (campaign.sqlite)" in err
    assert not (folder / "report.html").exists()


def make_real_compare_folder(root: Path, scenario: str) -> Path:
    """A small `uavplan compare --out` folder with its campaign store."""
    folder = root / "real"
    code, _, err = run_cli("compare", scenario, "--runs", "3", "--population", "10",
                           "--iterations", "4", "--out", str(folder), "--quiet")
    assert code == 0, err
    return folder


def newplot_data(page: str, div: str) -> list[dict]:
    """The traces a page passes to Plotly.newPlot for one div."""
    call = page[page.index(f'Plotly.newPlot(                        "{div}"'):]
    return json.loads(call[call.index("["):call.index("],                        {") + 1])


def newplot_layout(page: str, div: str) -> dict:
    """The layout a page passes to Plotly.newPlot for one div (the object after the traces)."""
    call = page[page.index(f'Plotly.newPlot(                        "{div}"'):]
    start = call.index("{", call.index("],                        {"))
    return json.JSONDecoder().raw_decode(call[start:])[0]


@e2e
def test_compare_report_from_the_store_draws_curves_costs_and_median_paths(
        real_3d_campaign: Path, tmp_path: Path) -> None:
    folder = tmp_path / "copy"
    shutil.copytree(real_3d_campaign, folder)
    before = sorted(p.name for p in folder.iterdir())
    code, _, err = run_cli("report", str(folder))
    assert code == 0, err
    assert sorted(p.name for p in folder.iterdir()) == sorted(before + ["report.html"])
    page = (folder / "report.html").read_text(encoding="utf-8")
    assert page == campaign_report(CampaignResults.of(*load_campaign(folder)))  # from data
    assert "uavplan compare report — paper-3d" in page
    assert "<h2>Statistics</h2>" in page and "<h2>Summary</h2>" in page
    assert "<img alt=" not in page  # interactive figures instead of the PNGs
    results = CampaignResults.of(*load_campaign(folder))
    # the tables are the data's own cells (experiment.tables), the summary.md ones
    for table in (results.summary(), results.feasible(), results.tests()):
        assert "<tr>" + "".join(f"<th>{h}</th>" for h in table.header) + "</tr>" in page
        for row in table.rows:
            assert "<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>" in page
            assert "| " + " | ".join(row) + " |" in (folder / "summary.md").read_text() + (
                folder / "stats.md").read_text()
    assert len(results.tests().rows) == 3  # every pair of the three algorithms
    curves = newplot_data(page, "convergence")
    medians = [t["name"] for t in curves if t.get("mode") == "lines+markers"]
    assert medians == [f"{a} (median of 3)" for a in ALGOS]
    assert sum(t.get("fill") == "toself" for t in curves) == 3  # interquartile bands
    boxes = newplot_data(page, "boxplot")
    assert [t["name"] for t in boxes] == list(ALGOS)
    runs = list(csv.DictReader((folder / "runs.csv").open()))
    for name in ("map2d", "map3d"):
        drawn = [t["name"] for t in newplot_data(page, name) if "median run" in t.get("name", "")]
        assert [d.split()[0] for d in drawn] == list(ALGOS)
        for d in drawn:  # the seed drawn is one of that algorithm's runs
            algo, seed = d.split()[0], d.split("seed ")[1].rstrip(")")
            assert any(r["algorithm"] == algo and r["seed"] == seed for r in runs)


@pytest.mark.parametrize("setup, message", [
    ("missing", "no such folder"),
    ("empty", "not a plan folder (plan.json), a fleet folder (fleet.json) nor a compare folder"),
    ("bad-json", "plan.json: malformed JSON"),
    ("no-path", "plan.json: path: missing"),
    ("files-only", "not a plan folder (plan.json), a fleet folder (fleet.json) nor a compare"
                   " folder (campaign.sqlite)"),
    ("bad-store", "campaign.sqlite: not a campaign store"),
    ("empty-store", "campaign.sqlite: empty file, not a campaign store"),
])
@e2e
def test_bad_folders_exit_2_with_one_line(tmp_path: Path, setup: str, message: str) -> None:
    folder = tmp_path / "d"
    if setup != "missing":
        folder.mkdir()
    if setup == "bad-json":
        (folder / "plan.json").write_text("{not json")
    if setup == "no-path":
        (folder / "plan.json").write_text(json.dumps({"scenario": "paper-2d", "algorithm": "ba",
                                                      "history": [], "cost": {}}))
    if setup == "files-only":
        (folder / "runs.csv").write_text("alg,J\nba,1\n")
        (folder / "summary.md").write_text("| algorithm |\n|---|\n| ba |\n")
    if setup == "bad-store":
        (folder / "campaign.sqlite").write_bytes(b"not a database, " * 64)
    if setup == "empty-store":
        (folder / "campaign.sqlite").write_bytes(b"")
    code, out, err = run_cli("report", str(folder))
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("uavplan: error: ") and message in err
    assert not (folder / "report.html").exists()


@pytest.mark.parametrize(("ratio", "height", "label"), [
    (0.6, 0.6, "altitude"),  # true scale: spheres stay round
    (0.02, 0.15, "altitude (vertical ×7.5)"),  # jacksboro-like: a flat box would hide the relief
    (2.0, 1.0, "altitude (vertical ×0.5)"),  # paper-3d: 200 m of altitude band over 100 m
])
def test_3d_box_is_true_scale_unless_that_would_be_unreadable(ratio, height, label):
    assert vertical_scale(ratio) == (pytest.approx(height), label)


@e2e
def test_paper_3d_report_says_how_the_vertical_is_scaled(tmp_path: Path) -> None:
    folder = quick_plan("paper-3d", tmp_path / "p")
    assert run_cli("report", str(folder))[0] == 0
    page = (folder / "report.html").read_text(encoding="utf-8")
    layout = newplot_layout(page, "map3d")["scene"]
    (xmin, xmax), _ = load_scenario("paper-3d").area
    zmin, zmax = layout["zaxis"]["range"]
    true_ratio = (zmax - zmin) / (xmax - xmin)
    shown = layout["aspectratio"]["z"]
    assert shown == pytest.approx(min(true_ratio, 1.0))
    assert layout["zaxis"]["title"]["text"] == f"altitude (m, vertical ×{shown / true_ratio:.2g})"


def _without_cpu_times(page: str) -> str:
    """The page without its rows of CPU time and time to target (which a plan read back from
    plan.json does not have: see test_plan_report_of_a_plan_read_back_is_the_same_page)."""
    for row in (r"CPU time \(s\)", r"time to 1 % \(CPU s\)"):
        cut = re.sub(rf"<tr><td>{row}</td><td>[^<]*</td></tr>", "", page)
        assert cut != page, row  # the row was there
        page = cut
    return page


def test_plan_report_of_a_plan_read_back_is_the_same_page(tmp_path: Path) -> None:
    p = make_plan("paper-2d", algorithm="ba", population=10, iterations=2)
    (tmp_path / "plan.json").write_text(json.dumps(p.to_dict(), indent=1))
    assert plan_report(read_plan(tmp_path / "plan.json")) == plan_report(p)


def test_plan_report_is_drawn_from_the_plan_object_alone(tmp_path: Path) -> None:
    """plan_report(Plan) is a pure function of the plan: the same page for the Plan in memory
    and for the one read back from its plan.json, and the same page twice."""
    p = make_plan("paper-3d", algorithm="cpfiba:paper", population=10, iterations=3)
    (tmp_path / "plan.json").write_text(json.dumps(p.to_dict(), indent=1))
    page = plan_report(p)
    assert page == plan_report(p)
    assert _without_cpu_times(page) == _without_cpu_times(plan_report(read_plan(tmp_path /
                                                                                "plan.json")))
    assert "uavplan plan report — paper-3d, CPFIBA:PAPER+SEED+POLISH seed 0" in page
    assert f"<td>CPU time (s)</td><td>{p.cpu_s:.6g}</td>" in page
    assert script_sources(page) == []
    for div in ("map2d", "map3d", "convergence"):
        assert f'id="{div}"' in page
    assert f"<td>{p.evaluation.total[0]:.6g}</td>" in page
    assert f"<td>{p.smoothed.method}</td>" in page


def plotly_array(value) -> np.ndarray:
    """A trace's array as the page has it: a plain list (None for gaps) or plotly's typed
    array {"dtype", "bdata"[, "shape"]}."""
    import base64

    if isinstance(value, dict):
        out = np.frombuffer(base64.b64decode(value["bdata"]), dtype=np.dtype(value["dtype"]))
        if "shape" in value:
            out = out.reshape([int(n) for n in str(value["shape"]).split(",")])
        return out.astype(float)
    return np.array([np.nan if v is None else v for v in value], dtype=float)


@pytest.fixture(scope="module")
def airspace_page() -> tuple:
    """A small jacksboro-airspace plan and its report page."""
    p = make_plan("jacksboro-airspace", algorithm=ALGORITHM, seed=1, population=20,
                  iterations=4)
    return p, plan_report(p)


def closed_ring(ring) -> np.ndarray:
    r = np.asarray(ring, dtype=float)
    return np.vstack([r, r[:1]])


def test_report_map_draws_the_zones_and_area_with_units_and_lat_lon(airspace_page) -> None:
    from uavplan.terrain.wgs84 import geodetic_to_local

    p, page = airspace_page
    scn = p.scenario.as_drawn()  # the figures draw the zones as drawn (no zone margin)
    data = newplot_data(page, "map2d")
    zones = [t for t in data if t.get("name") == "no-fly zones"]
    assert len(zones) == 3 and [t["showlegend"] for t in zones] == [True, False, False]
    for trace, zone in zip(zones, scn.zones, strict=True):
        x, y = plotly_array(trace["x"]), plotly_array(trace["y"])
        np.testing.assert_array_equal(np.column_stack([x, y]), closed_ring(zone.polygon))
        assert trace["fill"] == "toself" and trace["fillpattern"]["shape"] == "/"
        assert zone.name in trace["text"]
    assert "Airport approach (500–650 m AMSL)" in zones[0]["text"]
    (area,) = [t for t in data if t.get("name") == "flight area"]
    np.testing.assert_array_equal(np.column_stack([plotly_array(area["x"]),
                                                   plotly_array(area["y"])]),
                                  closed_ring(scn.area_polygon))
    layout = newplot_layout(page, "map2d")
    assert layout["xaxis"]["title"]["text"] == ("x (m east of origin 36.58958° N, 84.24583° W;"
                                                " hover shows lat/lon)")
    assert layout["yaxis"]["title"]["text"] == "y (m north of origin)"
    # every path point's hover has its lat/lon: mapped back, they are the point itself
    for name in ("map2d", "map3d"):
        for trace in newplot_data(page, name):
            if trace.get("name") not in ("optimised polyline", f"flown ({p.flown.source})"):
                continue
            assert "lat %{customdata[5]:.6f}°, lon %{customdata[6]:.6f}°" in trace["hovertemplate"]
            custom = plotly_array(trace["customdata"])
            x, y, _ = geodetic_to_local(custom[:, 5], custom[:, 6], 0.0, scn.origin)
            np.testing.assert_allclose(np.column_stack([x, y]), custom[:, 1:3], atol=1e-6)
            np.testing.assert_array_equal(custom[:, 1], plotly_array(trace["x"]))
    scene = newplot_layout(page, "map3d")["scene"]
    assert scene["xaxis"]["title"]["text"] == "x (m east of origin)"
    assert scene["zaxis"]["title"]["text"].startswith("altitude (m AMSL, vertical ×")


def test_report_3d_view_has_each_zone_as_a_prism(airspace_page) -> None:
    p, page = airspace_page
    walls = [t for t in newplot_data(page, "map3d") if t["type"] == "mesh3d"]
    assert len(walls) == 3
    for trace, zone in zip(walls, p.scenario.as_drawn().zones, strict=True):  # as drawn
        x, y, z = (plotly_array(trace[k]) for k in "xyz")
        ring = closed_ring(zone.polygon)
        np.testing.assert_array_equal(np.column_stack([x, y]), np.vstack([ring, ring]))
        if zone.floor is not None:
            assert set(z) == {zone.floor, zone.top}  # the airport approach: 500 to 650 m
        assert len(plotly_array(trace["i"])) == 2 * (len(ring) - 1)  # two triangles an edge
        assert zone.name in trace["text"]


def test_report_profile_is_the_flown_altitude_over_the_dem(airspace_page) -> None:
    p, page = airspace_page
    scn, pts = p.scenario, p.flown.points
    traces = {t["name"]: t for t in newplot_data(page, "profile")}
    flown = traces[f"flown ({p.flown.source})"]
    dist, alt = plotly_array(flown["x"]), plotly_array(flown["y"])
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts[:, :2], axis=0).T))])
    at = np.searchsorted(dist, along - 1e-9)
    np.testing.assert_allclose(dist[at], along, atol=1e-9)
    np.testing.assert_allclose(alt[at], pts[:, 2], rtol=1e-12)  # the flown path's altitudes
    x, y = np.interp(dist, along, pts[:, 0]), np.interp(dist, along, pts[:, 1])
    ground = scn.ground.height(x, y)  # the DEM below every sample
    np.testing.assert_allclose(plotly_array(traces["ground"]["y"]), ground, atol=1e-6)
    np.testing.assert_allclose(plotly_array(traces["ground + min clearance"]["y"]),
                               ground + scn.constraints.min_clearance, atol=1e-6)
    custom = plotly_array(flown["customdata"])
    np.testing.assert_allclose(custom[:, 0], alt - ground, atol=1e-6)  # clearance in the hover
    assert "lat %{customdata[1]:.6f}°" in flown["hovertemplate"]
    layout = newplot_layout(page, "profile")
    assert layout["xaxis"]["title"]["text"] == "horizontal distance along the path (m)"
    assert layout["yaxis"]["title"]["text"] == "altitude (m AMSL)"
    assert f"lowest clearance {p.metrics.min_clearance_m:.2f} m" in layout["title"]["text"]


def test_report_lists_the_flight_metrics(airspace_page) -> None:
    p, page = airspace_page
    m = p.metrics
    for label, value in (("flight time (s)", m.flight_time_s),
                         ("min clearance (m)", m.min_clearance_m),
                         ("max climb (°)", m.max_climb_deg),
                         ("min turn radius (m)", m.min_turn_radius_m),
                         ("min no-fly distance (m)", m.min_zone_distance_m)):
        assert f"<tr><td>{label}</td><td>{value:.6g}</td>" in page
    assert "<td>origin</td><td>36.58958° N, 84.24583° W</td>" in page
    assert "cruise speed of 18 m/s" in page


def test_report_of_a_local_2d_plan_has_metres_and_no_lat_lon() -> None:
    p = make_plan("paper-2d", algorithm=ALGORITHM, population=10, iterations=2)
    page = plan_report(p)
    layout = newplot_layout(page, "map2d")
    assert (layout["xaxis"]["title"]["text"], layout["yaxis"]["title"]["text"]) == ("x (m)",
                                                                                    "y (m)")
    assert all("lat" not in t.get("hovertemplate", "") for t in newplot_data(page, "map2d"))
    assert 'id="profile"' not in page and "<td>min clearance (m)</td>" not in page
    assert f"<tr><td>flight time (s)</td><td>{p.metrics.flight_time_s:.6g}</td>" in page


def test_vertical_scale_names_the_unit() -> None:
    assert vertical_scale(0.6, "m") == (pytest.approx(0.6), "altitude (m)")
    assert vertical_scale(0.02, "m AMSL") == (pytest.approx(0.15),
                                              "altitude (m AMSL, vertical ×7.5)")
