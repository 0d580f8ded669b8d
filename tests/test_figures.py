"""The matplotlib figures show the data they are given: the lines of plan.png and paths.png are
the plan's and the median runs' paths, and the decoded PNG has the path's colour along the
projected path (not just PNG magic bytes)."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from matplotlib import image as mpimg  # noqa: E402
from matplotlib.colors import to_rgb  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from uavplan.experiment.campaign import make_campaign  # noqa: E402
from uavplan.experiment.outputs import CampaignResults  # noqa: E402
from uavplan.experiment.records import RunRecord, median_run, padded_histories  # noqa: E402
from uavplan.planning.planner import plan  # noqa: E402
from uavplan.viz import mapplot, plots  # noqa: E402
from uavplan.viz.style import algorithm_colors  # noqa: E402

DPI = 110  # what png_bytes renders at


@pytest.fixture(scope="module")
def plan_2d():
    return plan("paper-2d", algorithm="cpfiba", seed=1, population=30, iterations=10)


def captured(monkeypatch: pytest.MonkeyPatch, module, name: str) -> list[Figure]:
    """Keep every Figure that module.name (a PNG writer) renders."""
    figures: list[Figure] = []
    real = getattr(module, name)

    def keep(fig: Figure, *args, **kwargs) -> bytes:
        figures.append(fig)
        return real(fig, *args, **kwargs)

    monkeypatch.setattr(module, name, keep)
    return figures


def line(ax, label_start: str):
    """The one line of an axes whose legend label starts with label_start."""
    found = [ln for ln in ax.get_lines() if ln.get_label().startswith(label_start)]
    assert len(found) == 1, [ln.get_label() for ln in ax.get_lines()]
    return found[0]


def test_plan_figure_draws_the_plans_paths_threats_and_history(monkeypatch, plan_2d) -> None:
    figures = captured(monkeypatch, mapplot, "png_bytes")
    png = mapplot.plan_figure(plan_2d)
    assert len(figures) == 1 and png[:8] == b"\x89PNG\r\n\x1a\n"
    ax_map, ax_conv = figures[0].axes
    raw = line(ax_map, "optimised polyline")
    np.testing.assert_array_equal(np.column_stack(raw.get_data()), plan_2d.path)
    flown = line(ax_map, f"flown ({plan_2d.flown.source})")
    np.testing.assert_array_equal(np.column_stack(flown.get_data()), plan_2d.flown.points)
    assert to_rgb(flown.get_color()) == to_rgb("tab:blue")
    np.testing.assert_array_equal(line(ax_map, "start").get_data(), ([0.0], [0.0]))
    np.testing.assert_array_equal(line(ax_map, "goal").get_data(), ([80.0], [100.0]))
    circles = [p for p in ax_map.patches if isinstance(p, Circle)]
    assert [(tuple(c.center), c.radius) for c in circles] == [
        (t.center, t.radius) for t in plan_2d.scenario.threats]
    (history,) = ax_conv.get_lines()  # the best J + ρ·V over every stage, by evaluations
    np.testing.assert_array_equal(history.get_ydata(), plan_2d.trace.objective)
    np.testing.assert_array_equal(history.get_xdata(), plan_2d.trace.evaluations)
    assert history.get_ydata()[-1] == pytest.approx(plan_2d.evaluation.objective[0])
    assert (ax_map.get_xlim(), ax_map.get_ylim()) == plan_2d.scenario.area
    assert "paper-2d: CPFIBA+SEED+POLISH seed 1" in ax_map.get_title()  # the pipeline's label
    assert f"length {plan_2d.evaluation.length[0]:.2f}" in ax_map.get_title()


def blue_mask(img: np.ndarray, colour: str = "tab:blue", tol: float = 0.08) -> np.ndarray:
    """Pixels of the image (H, W, 3|4 floats) within tol of the colour in every channel."""
    return np.all(np.abs(img[..., :3] - np.array(to_rgb(colour))) < tol, axis=-1)


def test_plan_png_has_the_path_colour_along_the_projected_path(monkeypatch, plan_2d) -> None:
    """Decode plan.png and look at its pixels: the flown path's blue lies along the path's
    projection into the map, and (outside the legend) nowhere far from it."""
    figures = captured(monkeypatch, mapplot, "png_bytes")
    img = mpimg.imread(io.BytesIO(mapplot.plan_figure(plan_2d)), format="png")
    fig = figures[0]
    width, height = fig.get_size_inches() * DPI
    assert img.shape[:2] == (round(height), round(width))
    fig.set_dpi(DPI)  # the transforms below then map data to the PNG's pixels
    ax_map = fig.axes[0]
    pts = plan_2d.flown.points  # sampled every 0.2 m: a pixel or two on the figure
    dense = np.concatenate([np.linspace(a, b, max(2, int(np.linalg.norm(b - a) / 0.2)),
                                        endpoint=False)
                            for a, b in zip(pts[:-1], pts[1:], strict=True)])
    px = ax_map.transData.transform(dense)
    cols, rows = px[:, 0], img.shape[0] - px[:, 1]  # PNG rows run top-down
    blue = blue_mask(img)
    inner = slice(len(px) // 20, -len(px) // 20)  # the start and goal markers sit on the ends
    hits = [blue[int(r) - 2:int(r) + 3, int(c) - 2:int(c) + 3].any()
            for r, c in zip(rows[inner], cols[inner], strict=True)]
    assert np.mean(hits) > 0.9, np.mean(hits)
    # blue pixels inside the map axes are on the path, or in the legend (its line sample)
    box = ax_map.get_window_extent()
    legend = ax_map.get_legend().get_window_extent()
    r, c = np.nonzero(blue)
    y = img.shape[0] - r
    inside = (c > box.x0) & (c < box.x1) & (y > box.y0) & (y < box.y1)
    in_legend = (c >= legend.x0 - 2) & (c <= legend.x1 + 2) & (y >= legend.y0 - 2) & (
        y <= legend.y1 + 2)
    r, c = r[inside & ~in_legend], c[inside & ~in_legend]
    assert len(r) > 200  # a visible line
    far = np.min(np.hypot(r[:, None] - rows[None], c[:, None] - cols[None]), axis=1) > 4
    assert far.mean() < 0.01, far.mean()


def synthetic_results(tmp_path: Path) -> CampaignResults:
    """A 2-algorithm, 3-run campaign's results from hand-made records (no optimisation)."""
    campaign = make_campaign("paper-2d", ["ba", "deba"], runs=3, population=10, iterations=3)
    rng = np.random.default_rng(0)
    records = []
    for algorithm in campaign.algorithms:
        for seed in campaign.seeds():
            path = np.zeros((22, 2))
            path[-1] = (80.0, 100.0)
            path[1:-1] = rng.uniform(0, 100, (20, 2))
            objective = float(rng.uniform(100, 5000))
            history = np.sort(rng.uniform(objective, 3 * objective, 3 + seed))[::-1]
            history[-1] = objective
            records.append(RunRecord(algorithm=algorithm, seed=seed, feasible=False,
                                     total=objective / 2, length=150.0, threat=1.0, fuel=150.0,
                                     path_length=150.0, evaluations=40, time_s=0.1,
                                     cpu_s=0.1, time_to_1pct_s=None, time_to_01pct_s=None,
                                     flown_length=150.0, flown_feasible=False, success=False,
                                     objective=objective, history=history, path=path))
    return CampaignResults.of(campaign, records)


def test_paths_png_draws_each_algorithms_median_run(monkeypatch, tmp_path) -> None:
    figures = captured(monkeypatch, plots, "_png")
    results = synthetic_results(tmp_path)
    assert plots.paths_png(results)[:8] == b"\x89PNG\r\n\x1a\n"
    (ax,) = figures[0].axes
    colors = algorithm_colors(results.campaign.algorithms)
    for algorithm, runs in results.groups.items():
        median = median_run(runs)
        drawn = line(ax, f"{algorithm.upper()} seed {median.seed}:")
        np.testing.assert_array_equal(np.column_stack(drawn.get_data()), median.path)
        assert to_rgb(drawn.get_color()) == to_rgb(colors[algorithm])
        assert f"J + ρ·V {median.objective:.2f}" in drawn.get_label()
        assert "infeasible" in drawn.get_label()


def test_convergence_and_boxplot_show_the_records(monkeypatch, tmp_path) -> None:
    figures = captured(monkeypatch, plots, "_png")
    results = synthetic_results(tmp_path)
    plots.convergence_png(results)
    plots.boxplot_png(results)
    conv, box = figures[0].axes[0], figures[1].axes[0]
    for algorithm, runs in results.groups.items():
        median = line(conv, f"{algorithm.upper()} (median of 3)")
        np.testing.assert_array_equal(median.get_ydata(),
                                      np.percentile(padded_histories(runs), 50, axis=0))
    dots = [ln for ln in box.get_lines() if ln.get_marker() == "o"]
    assert [sorted(ln.get_ydata()) for ln in dots] == [
        sorted(r.objective for r in runs) for runs in results.groups.values()]
    assert [t.get_text() for t in box.get_xticklabels()] == ["BA", "DEBA"]


@pytest.mark.e2e
def test_plan_png_names_j_and_the_penalised_objective(monkeypatch, tmp_path) -> None:
    """`uavplan plan --out`: the convergence curve is the penalised J + ρ·V and says so; the
    title gives the flight cost J, and J + ρ·V beside it when the path is infeasible."""
    from helpers import run_main

    figures = captured(monkeypatch, mapplot, "png_bytes")
    bad = run_main("plan", "paper-2d", "-a", "ba", "--no-seed", "--no-polish", "--no-smooth",
                   "--population", "5", "--iterations", "1",
                   "--out", tmp_path / "bad", "--json")
    assert bad.returncode == 3
    good = run_main("plan", "paper-2d", "--population", "30", "--iterations", "10",
                    "--out", tmp_path / "good", "--json")
    assert good.returncode == 0, good.stderr
    for fig, proc in zip(figures, (bad, good), strict=True):
        out = json.loads(proc.stdout)
        ax_conv = fig.axes[1]
        assert ax_conv.get_ylabel() == "best-so-far penalised objective J + ρ·V"
        title = ax_conv.get_title()
        assert f"J = {out['cost']['total']:.3f}" in title
        (curve,) = ax_conv.get_lines()
        objective = out["trace"]["objective"][-1]  # the best J + ρ·V over every stage
        assert curve.get_ydata()[-1] == objective
        if out["feasible"]:
            assert title.endswith("(feasible)") and "ρ" not in title
            assert objective == pytest.approx(out["cost"]["total"])
        else:
            assert f"J + ρ·V = {objective:.4g} (INFEASIBLE)" in title
            assert objective > 10 * out["cost"]["total"]


@pytest.fixture(scope="module")
def plan_airspace():
    return plan("jacksboro-airspace", algorithm="cpfiba", seed=2, population=20, iterations=5)


def axes_labelled(fig: Figure, xlabel: str):
    """The one axes of a figure whose x label is xlabel."""
    found = [ax for ax in fig.axes if ax.get_xlabel() == xlabel]
    assert len(found) == 1, [ax.get_xlabel() for ax in fig.axes]
    return found[0]


def closed(ring) -> np.ndarray:
    """A ring of the scenario with its first vertex repeated at the end."""
    r = np.asarray(ring, dtype=float)
    return np.vstack([r, r[:1]])


def test_plan_png_draws_zones_area_and_degrees_of_a_geographic_scenario(monkeypatch,
                                                                        plan_airspace) -> None:
    from matplotlib.patches import PathPatch, Polygon

    from uavplan.terrain.wgs84 import geodetic_to_local

    figures = captured(monkeypatch, mapplot, "png_bytes")
    mapplot.plan_figure(plan_airspace)
    fig, scn = figures[0], plan_airspace.scenario.as_drawn()  # drawn without the zone margin
    ax_map = axes_labelled(fig, "x (m east of origin)")
    assert ax_map.get_ylabel() == "y (m north of origin)"
    zones = [p for p in ax_map.patches if isinstance(p, PathPatch)]
    assert [z.get_gid() for z in zones] == ["Airport approach (500–650 m AMSL)",
                                            "Restricted area R-1", "Private land"]
    for patch, zone in zip(zones, scn.zones, strict=True):
        np.testing.assert_array_equal(patch.get_path().vertices,
                                      np.vstack([closed(r) for r in (zone.polygon, *zone.holes)]))
        assert patch.get_hatch() == "//"
        assert to_rgb(patch.get_edgecolor()) == to_rgb("#6a3d9a")  # not a threat's red
    assert [z.get_label() for z in zones] == ["no-fly zones", "_nolegend_", "_nolegend_"]
    assert {t.get_text() for t in ax_map.texts} == {z.get_gid() for z in zones}
    (area,) = [p for p in ax_map.patches if isinstance(p, Polygon)]
    assert area.get_label() == "flight area" and not area.get_fill()
    np.testing.assert_array_equal(area.get_xy(), closed(scn.area_polygon))
    # degrees on the top and right axes: their limits are the map's edges in lon / lat
    top, right = ax_map.child_axes
    assert (top.get_xlabel(), right.get_ylabel()) == ("longitude (°)", "latitude (°)")
    (xmin, xmax), (ymin, ymax) = scn.area
    lon0, lon1 = top.get_xlim()
    lat0, lat1 = right.get_ylim()
    for lon, want in ((lon0, xmin), (lon1, xmax)):
        x, _, _ = geodetic_to_local(np.array(36.61), np.array(lon), 0.0, scn.origin)
        assert float(x) == pytest.approx(want, abs=30.0)  # 0.0003° off the middle row
    for lat, want in ((lat0, ymin), (lat1, ymax)):
        _, y, _ = geodetic_to_local(np.array(lat), np.array(-84.235), 0.0, scn.origin)
        assert float(y) == pytest.approx(want, abs=30.0)
    colorbar = [ax for ax in fig.axes if ax.get_ylabel() == "ground height (m AMSL)"]
    assert len(colorbar) == 1


def test_plan_png_profile_is_the_flown_altitude_over_the_dem(monkeypatch, plan_airspace) -> None:
    figures = captured(monkeypatch, mapplot, "png_bytes")
    mapplot.plan_figure(plan_airspace)
    scn, pts = plan_airspace.scenario, plan_airspace.flown.points
    ax = axes_labelled(figures[0], "horizontal distance along the path (m)")
    assert ax.get_ylabel() == "altitude (m AMSL)"
    flown = line(ax, "flown path")
    dist, alt = flown.get_data()
    # every flown point is a sample, at its horizontal distance along the path
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts[:, :2], axis=0).T))])
    at = np.searchsorted(dist, along - 1e-9)
    np.testing.assert_allclose(dist[at], along, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(alt[at], pts[:, 2], rtol=1e-12)
    # the samples lie on the path: the altitude is linear in distance between flown points
    np.testing.assert_allclose(alt, np.interp(dist, along, pts[:, 2]), atol=1e-9)
    # and the ground is the DEM's below each, with the minimum clearance above it
    x, y = np.interp(dist, along, pts[:, 0]), np.interp(dist, along, pts[:, 1])
    floor = line(ax, "ground + min clearance")
    np.testing.assert_allclose(floor.get_ydata(), scn.ground.height(x, y) + 50.0, atol=1e-6)
    assert len(dist) >= 8 * (len(pts) - 1)
    assert line(ax, "ceiling").get_ydata()[0] == 750


def test_map_of_a_local_scenario_says_metres_and_shows_no_degrees(monkeypatch, plan_2d) -> None:
    figures = captured(monkeypatch, mapplot, "png_bytes")
    mapplot.plan_figure(plan_2d)
    ax_map = figures[0].axes[0]
    assert (ax_map.get_xlabel(), ax_map.get_ylabel()) == ("x (m)", "y (m)")
    assert ax_map.child_axes == []


def test_zone_with_a_hole_is_drawn_open_inside_the_hole() -> None:
    """A zone with a hole: its patch has both rings, and the rendered map is tinted in the
    zone but white in the hole."""
    from dataclasses import replace

    from matplotlib.patches import PathPatch

    from uavplan.airspace.zones import oriented
    from uavplan.model.scenario import Zone
    from uavplan.model.scenario_file import load_scenario

    hole = oriented([(30, 70), (50, 70), (50, 85), (30, 85)], ccw=False)
    zone = Zone(oriented([(20, 60), (60, 60), (60, 95), (20, 95)]), (hole,), "ring")
    scn = replace(load_scenario("paper-2d"), threats=(), zones=(zone,))
    fig = Figure(figsize=(5, 5))
    ax = fig.subplots()
    mapplot.draw_map(ax, scn)
    (patch,) = [p for p in ax.patches if isinstance(p, PathPatch)]
    np.testing.assert_array_equal(patch.get_path().vertices,
                                  np.vstack([closed(zone.polygon), closed(hole)]))
    assert patch.get_gid() == "ring"
    img = mpimg.imread(io.BytesIO(mapplot.png_bytes(fig)), format="png")[..., :3]
    fig.set_dpi(DPI)

    def pixel(x: float, y: float) -> np.ndarray:
        c, r = ax.transData.transform((x, y))
        return img[img.shape[0] - int(round(r)) - 3:img.shape[0] - int(round(r)) + 3,
                   int(round(c)) - 3:int(round(c)) + 3].reshape(-1, 3).mean(axis=0)

    np.testing.assert_allclose(pixel(40, 77.5), [1.0, 1.0, 1.0], atol=0.02)  # the hole
    tint = pixel(25, 65)  # the zone: purple (more blue than green)
    assert tint[2] - tint[1] > 0.1 and tint.mean() < 0.95
