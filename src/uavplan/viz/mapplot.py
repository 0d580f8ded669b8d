"""Matplotlib figures of a scenario map and a plan (the paper's Figs. 7–10)."""

from __future__ import annotations

import io
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.layout_engine import TightLayoutEngine
from matplotlib.patches import Circle, PathPatch, Polygon
from matplotlib.path import Path as MplPath
from matplotlib.patheffects import withStroke
from matplotlib.ticker import FormatStrFormatter, FuncFormatter, MaxNLocator

from ..model.scenario import Scenario, Zone
from ..terrain.wgs84 import LocalToGeodetic
from .style import (
    AREA_COLOR,
    ZONE_COLOR,
    ZONE_HATCH,
    altitude_unit,
    axis_titles,
    flight_profile,
    geodetic,
    threat_shades,
    wants_log,
    zone_label,
    zone_rings,
)

if TYPE_CHECKING:
    from ..planning.planner import Plan


#: zlib's level for the PNG figures: 3 instead of Pillow's 6 encodes near-1000's plan figure
#: in 28 instead of 46 ms, and the file is 7 % smaller (paper-2d's 7 % larger).
PNG_COMPRESS_LEVEL = 3


def png_bytes(fig: Figure, **savefig: object) -> bytes:
    """A figure rendered to PNG bytes (a Figure needs no pyplot backend)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, pil_kwargs={"compress_level": PNG_COMPRESS_LEVEL},
                **savefig)
    return buf.getvalue()


#: More zones than this are drawn as one unhatched patch, only the LABELLED_ZONES nearest
#: the route named (3 000 hatched, named zones took 37 s to draw), and the legend placed
#: without matplotlib's search for the emptiest corner (quadratic in the artists).
DETAIL_ZONES = 40
LABELLED_ZONES = 20
#: The 2D plan figure's margins (figure fractions of its 12 × 5.2 inches): room for the map's
#: two-line title, the axis labels and, with an origin, the degree axes on top and right.
PLAN_MARGINS = {"left": 0.075, "right": 0.985, "bottom": 0.11, "top": 0.86, "wspace": 0.25}
PLAN_MARGINS_GEO = {**PLAN_MARGINS, "top": 0.8, "wspace": 0.4}
#: Title pads (points) over an axes, and over a map's axes with the degree axis on top.
TITLE_PAD, DEGREE_TITLE_PAD = 6.0, 40.0
#: Rings are drawn without the vertices that fall in the grid cell (this fraction of the
#: area's extent, far below a pixel) of the one before. Zone patches are added as artists:
#: the axes' limits are the area's, and add_patch's update of the data limits walked every
#: vertex in Python (one zone of 100 000 vertices: 2.9 CPU s of the figure's 3.2).
DRAW_RESOLUTION = 1.0 / 4000


def drawn_rings(zones: Sequence[Zone], step: float) -> list[list[np.ndarray]]:
    """Each zone's rings as closed rings (style.zone_rings) without the vertices that fall in
    the same ``step``-sized cell as the one before (the first and last kept; all of a ring
    that would keep fewer than 4), the vertices of all zones in one pass (near-1000's 979
    zones: a pass per ring took 30 ms)."""
    closed = [ring for zone in zones for ring in zone_rings(zone)]
    if not closed:
        return [[] for _ in zones]
    size = np.array([len(ring) for ring in closed])
    first = np.cumsum(size) - size
    points = np.concatenate(closed)
    cell = np.floor(points / step)
    keep = np.r_[True, np.any(cell[1:] != cell[:-1], axis=1)]
    keep[first] = True
    keep[first + size - 1] = True
    keep |= np.repeat(np.add.reduceat(keep.astype(int), first) < 4, size)
    ends = np.cumsum(size)[:-1]
    kept = iter([ring[mask] for ring, mask in zip(np.split(points, ends), np.split(keep, ends),
                                                  strict=True)])
    return [[next(kept) for _ in range(1 + len(zone.holes))] for zone in zones]


def route_gaps(points: np.ndarray, rings_of: list[list[np.ndarray]]) -> np.ndarray:
    """How close the points (M, 2) come to each zone's exterior vertices (Z,), all zones'
    vertices at once, point after point (a distance matrix per zone took near-1000's 979
    zones 40 ms; one for all, 20 MB)."""
    exteriors = [rings[0] for rings in rings_of]
    size = np.array([len(ring) for ring in exteriors])
    vertices = np.concatenate(exteriors)
    nearest = np.full(len(vertices), np.inf)
    for p in points:
        np.minimum(nearest, np.linalg.norm(vertices - p, axis=1), out=nearest)
    return np.minimum.reduceat(nearest, np.cumsum(size) - size)


def draw_map(ax: Axes, scenario: Scenario, route: np.ndarray | None = None) -> None:
    """Scenario background: terrain contours (3D), threat disks shaded by factor, hatched
    polygon zones, the area's outline, start and goal; axes in metres (and degrees when the
    scenario has an origin). ``route``: the points (M, ≥ 2) the zones nearest which are named
    when there are many (default: start and goal)."""
    scenario = scenario.as_drawn()  # the airspace as drawn, not grown by the zone margin
    (xmin, xmax), (ymin, ymax) = scenario.area
    geo = geodetic(scenario)
    if scenario.dim == 3:
        gx, gy = np.meshgrid(np.linspace(xmin, xmax, 160), np.linspace(ymin, ymax, 160))
        gz = scenario.ground.height(gx, gy)
        filled = ax.contourf(gx, gy, gz, levels=14, cmap="terrain", alpha=0.85)
        ax.contour(gx, gy, gz, levels=14, colors="k", linewidths=0.3, alpha=0.4)
        ax.figure.colorbar(filled, ax=ax, label=f"ground height ({altitude_unit(scenario)})",
                           shrink=0.8, pad=0.16 if geo is not None else 0.05)
    cmap = colormaps["Reds"]
    for t, level in zip(scenario.threats, threat_shades(scenario), strict=True):
        shade = cmap(level)
        ax.add_patch(Circle(t.center[:2], t.radius, facecolor=shade, edgecolor="darkred",
                            alpha=0.55 if not t.is_sphere else 0.35, lw=1.0,
                            ls="-" if not t.is_sphere else "--"))
    draw_zones(ax, scenario, route)
    if scenario.area_polygon is not None:
        ax.add_patch(Polygon(scenario.area_polygon, closed=True, fill=False, edgecolor=AREA_COLOR,
                             lw=1.2, ls="-.", label="flight area"))
    ax.plot(*scenario.start[:2], "o", color="green", ms=8, label="start", zorder=5)
    ax.plot(*scenario.goal[:2], "*", color="gold", mec="k", ms=13, label="goal", zorder=5)
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    xtitle, ytitle = axis_titles(scenario)
    ax.set_xlabel(xtitle)
    ax.set_ylabel(ytitle)
    if geo is not None:
        draw_degrees(ax, scenario, geo)


def draw_zones(ax: Axes, scenario: Scenario, route: np.ndarray | None = None) -> None:
    """The polygon zones as hatched patches (holes open), each named at its northernmost
    vertex with its altitude band when it has one; one legend entry for them all. Over
    DETAIL_ZONES zones: one plain patch for them all, the LABELLED_ZONES nearest the route
    named."""
    unit = altitude_unit(scenario)
    zones = scenario.zones
    step = DRAW_RESOLUTION * float(np.ptp(np.asarray(scenario.area, dtype=float)))
    rings_of = drawn_rings(zones, step)
    named: range | np.ndarray = range(len(zones))
    if len(zones) > DETAIL_ZONES:
        ax.add_artist(PathPatch(MplPath.make_compound_path(
            *(MplPath(r, closed=True) for rings in rings_of for r in rings)),
            facecolor=(*to_rgb(ZONE_COLOR), 0.3), edgecolor=ZONE_COLOR, lw=0.6,
            label="no-fly zones", zorder=3))
        points = np.asarray(route if route is not None else [scenario.start, scenario.goal],
                            dtype=float)[:, :2]
        named = np.argsort(route_gaps(points, rings_of), kind="stable")[:LABELLED_ZONES]
    for i in named:
        label = zone_label(int(i), zones[i], unit)
        rings = rings_of[i]
        if len(zones) <= DETAIL_ZONES:
            patch = PathPatch(MplPath.make_compound_path(*(MplPath(r, closed=True)
                                                           for r in rings)),
                              facecolor=(*to_rgb(ZONE_COLOR), 0.3), edgecolor=ZONE_COLOR,
                              lw=1.5, hatch=ZONE_HATCH,
                              label="no-fly zones" if i == 0 else "_nolegend_", zorder=3)
            patch.set_gid(label)
            ax.add_artist(patch)
        top = rings[0][np.argmax(rings[0][:, 1])]
        ax.annotate(label, top, xytext=(0, 3), textcoords="offset points", ha="center",
                    va="bottom", fontsize=7, color=ZONE_COLOR, zorder=6,
                    path_effects=[withStroke(linewidth=2, foreground="white")])


def draw_degrees(ax: Axes, scenario: Scenario, geo: LocalToGeodetic) -> None:
    """Longitude ticks on top (taken along the map's middle row) and latitude ticks on the
    right (along its middle column). Off those lines a point's degrees differ slightly (the
    meridians converge): 0.0002° at the corners of jacksboro's 18 × 19 km area, below the
    ticks' 0.001°. No degree axes where the degrees along those lines are not monotone (a map
    over a pole), where matplotlib's inverse scales would divide by zero."""
    (xmin, xmax), (ymin, ymax) = scenario.area
    mid_x, mid_y = (xmin + xmax) / 2, (ymin + ymax) / 2
    pad_x, pad_y = xmax - xmin, ymax - ymin
    xs = np.linspace(xmin - pad_x, xmax + pad_x, 513)
    ys = np.linspace(ymin - pad_y, ymax + pad_y, 513)
    lons = np.unwrap(geo.latlon(xs, np.full_like(xs, mid_y))[1], period=360.0)
    lats = geo.latlon(np.full_like(ys, mid_x), ys)[0]
    if not (np.all(np.diff(lons) > 0) and np.all(np.diff(lats) > 0)):
        return
    top = ax.secondary_xaxis("top", functions=(lambda x: np.interp(x, xs, lons),
                                               lambda lon: np.interp(lon, lons, xs)))
    right = ax.secondary_yaxis("right", functions=(lambda y: np.interp(y, ys, lats),
                                                   lambda lat: np.interp(lat, lats, ys)))
    formats = (FuncFormatter(lambda v, _: f"{(v + 180.0) % 360.0 - 180.0:.3f}"),
               FormatStrFormatter("%.3f"))
    for axis, label, fmt in ((top.xaxis, "longitude (°)", formats[0]),
                             (right.yaxis, "latitude (°)", formats[1])):
        axis.set_major_locator(MaxNLocator(4))
        axis.set_major_formatter(fmt)
        axis.set_label_text(label)


def draw_profile(ax: Axes, plan: Plan) -> None:
    """Altitude along the flown path against the ground below it, the clearance and ceiling."""
    pts = plan.flown.points if plan.flown is not None else plan.smoothed.points
    scn = plan.scenario
    profile = flight_profile(scn, pts)
    dist, ground = profile.distance, profile.ground
    ax.fill_between(dist, ground.min() - 5, ground, color="saddlebrown", alpha=0.35, label="ground")
    ax.plot(dist, ground + scn.constraints.min_clearance, ":", color="saddlebrown",
            label="ground + min clearance")
    if scn.constraints.ceiling is not None:
        ax.axhline(scn.constraints.ceiling, color="0.4", ls="--", lw=1, label="ceiling")
    ax.plot(dist, profile.altitude, color="tab:blue", lw=2, label="flown path")
    ax.set_xlabel("horizontal distance along the path (m)")
    ax.set_ylabel(f"altitude ({altitude_unit(scn)})")
    ax.set_xlim(0, dist[-1])
    ax.legend(loc="upper right", fontsize=8, ncol=4)
    ax.grid(alpha=0.3)


def cost_caption(plan: Plan) -> str:
    """The polyline's flight cost J of Eq. (1), and beside it the penalised objective J + ρ·V
    its convergence curve ends at when the two differ (an infeasible path)."""
    ev = plan.evaluation
    j, objective = float(ev.total[0]), float(ev.objective[0])
    if ev.feasible[0]:
        return f"J = {j:.3f} (feasible)"
    return f"J = {j:.3f}, J + ρ·V = {objective:.4g} (INFEASIBLE)"


def plan_figure(plan: Plan) -> bytes:
    """PNG bytes: the map with the raw and smoothed paths beside the convergence curve."""
    three_d = plan.scenario.dim == 3
    if three_d:
        fig = Figure(figsize=(12, 8.2))
        grid = fig.add_gridspec(2, 2, width_ratios=[1.15, 1], height_ratios=[2.2, 1])
        ax_map, ax_conv = fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1])
        draw_profile(fig.add_subplot(grid[1, :]), plan)
    else:
        fig = Figure(figsize=(12, 5.2))
        ax_map, ax_conv = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.15, 1]})
    raw = plan.path
    flown = plan.flown.points if plan.flown is not None else plan.smoothed.points
    draw_map(ax_map, plan.scenario, flown)
    source = plan.flown.source if plan.flown is not None else plan.smoothed.method
    ax_map.plot(raw[:, 0], raw[:, 1], "o--", color="0.25", ms=3, lw=1, label="optimised polyline")
    ax_map.plot(flown[:, 0], flown[:, 1], "-", color="tab:blue", lw=2.2,
                label=f"flown ({source})")
    status = "feasible" if plan.feasible else "INFEASIBLE"
    # titles at a fixed height (above the degree axis when there is one): matplotlib's own
    # placement measures the axes' extents by drawing them (0.17 of near-1000's 0.98 CPU s
    # of figure in a fresh process)
    ax_map.set_title(f"{plan.scenario.name}: {plan.algorithm.upper()} seed {plan.seed}\n"
                     f"length {plan.evaluation.length[0]:.2f}, {status}", y=1.0,
                     pad=DEGREE_TITLE_PAD if ax_map.child_axes else TITLE_PAD)
    many = len(plan.scenario.zones) > DETAIL_ZONES
    ax_map.legend(loc="upper right" if many else "best", fontsize=8, framealpha=0.85)
    if plan.trace is not None and len(plan.trace.objective):  # every stage, seed to polish
        history = np.asarray(plan.trace.objective)
        ax_conv.step(plan.trace.evaluations, history, "-", where="post", color="tab:blue")
        ax_conv.set_xlabel("evaluations (every stage)")
    else:  # a plan read from an older file: the search's history
        history = np.asarray(plan.history)
        ax_conv.plot(np.arange(len(history)), history, "-o", ms=3, color="tab:blue")
        ax_conv.set_xlabel("iteration")
    ax_conv.set_ylabel("best-so-far penalised objective J + ρ·V")
    if wants_log(history):
        ax_conv.set_yscale("log")
    ax_conv.grid(alpha=0.3)
    ax_conv.set_title(f"convergence:\n{cost_caption(plan)}", y=1.0, pad=TITLE_PAD)
    if three_d:
        # laid out as fig.tight_layout() does, but without the placeholder layout engine it
        # leaves, for which savefig draws the whole figure once more before rendering it
        TightLayoutEngine().execute(fig)
    else:  # fixed margins: the tight layout measures every text by drawing it, 0.19 of the
        # 0.55 CPU s of near-1000's figure; room for the degree axes when there are some
        fig.subplots_adjust(**(PLAN_MARGINS_GEO if geodetic(plan.scenario) else PLAN_MARGINS))
    return png_bytes(fig)
