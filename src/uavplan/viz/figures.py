"""Interactive plotly figures of a scenario and its paths: the top-view map, the 3D terrain view,
convergence curves and final-cost box plots (the report embeds them)."""

from __future__ import annotations

import html
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import plotly.graph_objects as go
from plotly.colors import hex_to_rgb, sample_colorscale

from ..model.scenario import Scenario
from .style import (
    ALGO_COLORS,
    AREA_COLOR,
    ZONE_COLOR,
    altitude_unit,
    axis_titles,
    flight_profile,
    geodetic,
    origin_text,
    threat_shades,
    wants_log,
    zone_label,
    zone_rings,
)

#: Terrain samples per axis on the page at most: 160² heights keep the page well under 10 MB.
MAX_GRID = 160
#: Fewest terrain samples per axis, so smooth analytic terrain still looks smooth.
MIN_GRID = 40
#: Points on a threat outline (disk, sphere meridian, cylinder rim).
OUTLINE = 48
#: Low ground green, high ground brown to pale (like matplotlib's "terrain" upper half).
TERRAIN_COLORS = [[0.0, "#4f9a55"], [0.3, "#a9c77b"], [0.6, "#c8a66e"], [0.85, "#a07c5a"],
                  [1.0, "#f2eee6"]]
RAW_COLOR = "#404040"
SMOOTH_COLOR = "#1f77b4"
MAP_HEIGHT = 600
#: Height of the 3D box in horizontal spans: outside this range the vertical is rescaled (a
#: taller box no longer fits the default camera's view).
MIN_BOX_HEIGHT, MAX_BOX_HEIGHT = 0.15, 1.0


def terrain_grid(scenario: Scenario) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ground heights on a grid over the area, as fine as the terrain needs and at most MAX_GRID."""
    (xmin, xmax), (ymin, ymax) = scenario.area
    res = scenario.ground.resolution

    def count(span: float) -> int:
        if not math.isfinite(res):
            return 2
        return int(min(MAX_GRID, max(MIN_GRID, math.ceil(span / res) + 1)))

    xs = np.linspace(xmin, xmax, count(xmax - xmin))
    ys = np.linspace(ymin, ymax, count(ymax - ymin))
    gx, gy = np.meshgrid(xs, ys)
    gz = np.asarray(scenario.ground.height(gx, gy), dtype=float)
    return xs, ys, np.round(gz, 2).astype(np.float32)


def threat_colors(scenario: Scenario) -> list[str]:
    """One red per threat, darker for a larger threat factor (as in plan.png)."""
    return [sample_colorscale("Reds", [level])[0] for level in threat_shades(scenario)]


def _threat_label(i: int, t: Any, dim: int) -> str:
    kind = "sphere" if t.is_sphere else ("cylinder" if dim == 3 else "disk")
    centre = ", ".join(f"{c:g}" for c in t.center)
    return (f"threat {i} ({kind})<br>center ({centre}) m<br>radius {t.radius:g} m"
            f"<br>factor {t.factor:g}")


def _zone_hover(scenario: Scenario, i: int) -> str:
    """A polygon zone's hover text: its name, altitude band, size."""
    zone = scenario.zones[i]
    holes = f", {len(zone.holes)} holes" if zone.holes else ""
    return (f"no-fly zone {i}: {html.escape(zone_label(i, zone, altitude_unit(scenario)))}"
            f"<br>{len(zone.polygon)} vertices{holes}")


def _ring_xy(rings: Sequence[np.ndarray]) -> tuple[list[float | None], list[float | None]]:
    """Closed rings as one x and one y list, rings apart by None (plotly's gaps)."""
    xs: list[float | None] = []
    ys: list[float | None] = []
    for k, r in enumerate(rings):
        if k:
            xs.append(None)
            ys.append(None)
        xs += r[:, 0].tolist()
        ys += r[:, 1].tolist()
    return xs, ys


def _add_zones_2d(fig: go.Figure, scenario: Scenario) -> None:
    """Each polygon zone as a hatched purple fill (holes open: exterior and holes wind
    oppositely), then the area polygon's dash-dotted outline."""
    fill = "rgba({}, {}, {}, 0.3)".format(*hex_to_rgb(ZONE_COLOR))
    for i, zone in enumerate(scenario.zones):
        x, y = _ring_xy(zone_rings(zone))
        fig.add_trace(go.Scatter(
            x=x, y=y, mode="lines", fill="toself", fillcolor=fill,
            fillpattern={"shape": "/", "fgcolor": ZONE_COLOR, "fgopacity": 0.5},
            line={"color": ZONE_COLOR, "width": 1.5}, name="no-fly zones",
            legendgroup="zones", showlegend=i == 0, hoveron="fills+points",
            text=_zone_hover(scenario, i), hoverinfo="text"))
    if scenario.area_polygon is not None:
        ring = np.asarray(scenario.area_polygon, dtype=float)
        x, y = _ring_xy([np.vstack([ring, ring[:1]])])
        fig.add_trace(go.Scatter(x=x, y=y, mode="lines", name="flight area",
                                 line={"color": AREA_COLOR, "width": 1.5, "dash": "dashdot"},
                                 hoverinfo="skip"))


@dataclass(frozen=True, eq=False)
class DrawnPath:
    """A path to draw: legend label, points (P, dim), plotly line/marker style, hover word."""

    label: str
    points: np.ndarray
    style: dict[str, Any]
    unit: str = "waypoint"  # what the hover calls its points ("point" for a smoothed curve)
    times: np.ndarray | None = None  # seconds after departure of each point, for the hover


def _path_hover(scenario: Scenario, points: np.ndarray, label: str,
                unit: str, times: np.ndarray | None = None) -> tuple[np.ndarray, str]:
    """customdata and hovertemplate: point index, position (and its latitude and longitude
    when the scenario has an origin), altitude/clearance in 3D, and the time it is flown."""
    columns = [np.arange(len(points), dtype=float), points[:, 0], points[:, 1]]
    lines = [f"{label}", f"{unit} %{{customdata[0]}}", "x %{customdata[1]:.2f} m",
             "y %{customdata[2]:.2f} m"]
    if scenario.dim == 3:
        z_unit = altitude_unit(scenario)
        clearance = points[:, 2] - scenario.ground.height(points[:, 0], points[:, 1])
        columns += [points[:, 2], clearance]
        lines += [f"altitude %{{customdata[3]:.2f}} {z_unit}",
                  "clearance %{customdata[4]:.2f} m"]
    if times is not None:
        lines.append(f"t %{{customdata[{len(columns)}]:.1f}} s after departure")
        columns.append(np.asarray(times, dtype=float))
    geo = geodetic(scenario)
    if geo is not None:
        lat, lon = geo.latlon(points[:, 0], points[:, 1])
        k = len(columns)
        columns += [lat, lon]
        lines.append(f"lat %{{customdata[{k}]:.6f}}°, lon %{{customdata[{k + 1}]:.6f}}°")
    return np.column_stack(columns), "<br>".join(lines) + "<extra></extra>"


def map2d_figure(scenario: Scenario, paths: Sequence[DrawnPath],
                 title: str) -> go.Figure:
    """Top view: terrain contours (3D), threat disks shaded by factor, start, goal and paths."""
    scenario = scenario.as_drawn()  # the airspace as drawn, not grown by the zone margin
    fig = go.Figure()
    (xmin, xmax), (ymin, ymax) = scenario.area
    if scenario.dim == 3 and math.isfinite(scenario.ground.resolution):
        xs, ys, gz = terrain_grid(scenario)
        fig.add_trace(go.Contour(x=xs, y=ys, z=gz, colorscale=TERRAIN_COLORS, ncontours=14,
                                 opacity=0.8, name="ground", showlegend=False,
                                 colorbar={"title": {"text": "ground"}, "len": 0.8},
                                 hovertemplate="ground %{z:.1f}<extra></extra>"))
    angle = np.linspace(0.0, 2.0 * math.pi, OUTLINE + 1)
    for i, (t, color) in enumerate(zip(scenario.threats, threat_colors(scenario), strict=True)):
        fig.add_trace(go.Scatter(
            x=t.center[0] + t.radius * np.cos(angle), y=t.center[1] + t.radius * np.sin(angle),
            mode="lines", fill="toself", fillcolor=color, opacity=0.45 if t.is_sphere else 0.6,
            line={"color": "darkred", "width": 1, "dash": "dash" if t.is_sphere else "solid"},
            name="threats", legendgroup="threats", showlegend=i == 0, hoveron="fills",
            text=_threat_label(i, t, scenario.dim), hoverinfo="text"))
    _add_zones_2d(fig, scenario)
    for p in paths:
        custom, template = _path_hover(scenario, p.points, p.label, p.unit, p.times)
        fig.add_trace(go.Scatter(x=p.points[:, 0], y=p.points[:, 1], name=p.label,
                                 customdata=custom, hovertemplate=template, **p.style))
    _add_endpoints_2d(fig, scenario)
    xtitle, ytitle = axis_titles(scenario)
    if scenario.origin is not None:
        xtitle = f"x (m east of origin {origin_text(scenario)}; hover shows lat/lon)"
    fig.update_layout(title={"text": title}, template="plotly_white", height=MAP_HEIGHT,
                      legend={"orientation": "h", "y": -0.14}, margin={"l": 50, "r": 20, "t": 60})
    fig.update_xaxes(range=[xmin, xmax], title_text=xtitle, constrain="domain")
    fig.update_yaxes(range=[ymin, ymax], title_text=ytitle, scaleanchor="x", scaleratio=1)
    return fig


def _add_endpoints_2d(fig: go.Figure, scenario: Scenario) -> None:
    fig.add_trace(go.Scatter(x=[scenario.start[0]], y=[scenario.start[1]], mode="markers",
                             marker={"color": "green", "size": 11}, name="start"))
    fig.add_trace(go.Scatter(x=[scenario.goal[0]], y=[scenario.goal[1]], mode="markers",
                             marker={"color": "gold", "size": 16, "symbol": "star",
                                     "line": {"color": "black", "width": 1}}, name="goal"))


def _solid(color: str, opacity: float, label: str, x: np.ndarray, y: np.ndarray, z: np.ndarray,
           first: bool) -> go.Surface:
    """A translucent one-colour parametric surface (a sphere or a cylinder)."""
    return go.Surface(x=x, y=y, z=z, surfacecolor=np.zeros_like(z), cmin=0, cmax=1,
                      colorscale=[[0, color], [1, color]], showscale=False, opacity=opacity,
                      name="threats", legendgroup="threats", showlegend=first, text=label,
                      hoverinfo="text", lighting={"ambient": 0.7})


def map3d_figure(scenario: Scenario, paths: Sequence[DrawnPath],
                 title: str) -> go.Figure:
    """3D view: terrain surface, translucent threat spheres and cylinders, start, goal, paths."""
    scenario = scenario.as_drawn()  # the airspace as drawn, not grown by the zone margin
    xs, ys, gz = terrain_grid(scenario)
    ceiling = scenario.constraints.ceiling
    zbottom = float(gz.min())
    # Cylinders reach the ceiling; the axis shows all of the ground and every path as well.
    zcap = float(ceiling) if ceiling is not None else float(gz.max()) * 1.5 + 1.0
    ztop = max([zcap, float(gz.max())] + [float(p.points[:, 2].max()) for p in paths])
    fig = go.Figure(go.Surface(x=xs, y=ys, z=gz, colorscale=TERRAIN_COLORS, name="ground",
                               colorbar={"title": {"text": "ground"}, "len": 0.6},
                               hovertemplate="ground %{z:.1f}<extra></extra>"))
    u = np.linspace(0.0, 2.0 * math.pi, OUTLINE + 1)
    for i, (t, color) in enumerate(zip(scenario.threats, threat_colors(scenario), strict=True)):
        label = _threat_label(i, t, 3)
        if t.is_sphere:
            v = np.linspace(0.0, math.pi, OUTLINE // 2 + 1)[:, None]
            x = t.center[0] + t.radius * np.sin(v) * np.cos(u)
            y = t.center[1] + t.radius * np.sin(v) * np.sin(u)
            z = t.center[2] + t.radius * np.cos(v) * np.ones_like(u)
        else:
            h = np.array([zbottom, zcap])[:, None]
            x = np.broadcast_to(t.center[0] + t.radius * np.cos(u), (2, u.size))
            y = np.broadcast_to(t.center[1] + t.radius * np.sin(u), (2, u.size))
            z = np.broadcast_to(h, (2, u.size))
        fig.add_trace(_solid(color, 0.35, label, np.asarray(x), np.asarray(y), np.asarray(z),
                             i == 0))
    for i, zone in enumerate(scenario.zones):
        floor = zbottom if zone.floor is None else max(zone.floor, zbottom)
        top = zcap if zone.top is None else min(zone.top, ztop)
        fig.add_trace(_walls(zone_rings(zone), floor, top, _zone_hover(scenario, i), i == 0))
    for p in paths:
        custom, template = _path_hover(scenario, p.points, p.label, p.unit)
        color = p.style.get("line", {}).get("color", SMOOTH_COLOR)
        mode = p.style.get("mode", "lines")
        fig.add_trace(go.Scatter3d(
            x=p.points[:, 0], y=p.points[:, 1], z=p.points[:, 2], name=p.label,
            customdata=custom, hovertemplate=template, mode=mode,
            line={"color": color, "width": 3 if "markers" in mode else 5},
            marker={"size": 3, "color": color}))
    for name, p, color, symbol in (("start", scenario.start, "green", "circle"),
                                   ("goal", scenario.goal, "gold", "diamond")):
        fig.add_trace(go.Scatter3d(x=[p[0]], y=[p[1]], z=[p[2]], mode="markers", name=name,
                                   marker={"color": color, "size": 7, "symbol": symbol}))
    (xmin, xmax), (ymin, ymax) = scenario.area
    span = max(xmax - xmin, ymax - ymin)
    zaspect, zlabel = vertical_scale((ztop - zbottom) / span, altitude_unit(scenario))
    xtitle, ytitle = axis_titles(scenario)
    fig.update_layout(
        title={"text": title}, template="plotly_white", height=700,
        legend={"orientation": "h", "y": 0.0}, margin={"l": 0, "r": 0, "t": 60, "b": 0},
        scene={"xaxis": {"title": {"text": xtitle}, "range": [xmin, xmax]},
               "yaxis": {"title": {"text": ytitle}, "range": [ymin, ymax]},
               "zaxis": {"title": {"text": zlabel}, "range": [zbottom, ztop]},
               "aspectmode": "manual",
               "aspectratio": {"x": (xmax - xmin) / span, "y": (ymax - ymin) / span,
                               "z": zaspect},
               "camera": {"eye": {"x": -1.05, "y": -1.25, "z": 0.75}}})
    return fig


def _walls(rings: Sequence[np.ndarray], floor: float, top: float, label: str,
           first: bool) -> go.Mesh3d:
    """A zone's prism walls from floor to top: two triangles per edge of every closed ring."""
    bottom = np.vstack([np.column_stack([r, np.full(len(r), floor)]) for r in rings])
    upper = bottom.copy()
    upper[:, 2] = top
    V = len(bottom)
    ends = np.cumsum([len(r) for r in rings])
    a = np.setdiff1d(np.arange(V), ends - 1)  # each edge a → a + 1 within its ring
    i = np.concatenate([a, a + 1])
    j = np.concatenate([a + 1, V + a + 1])
    k = np.concatenate([V + a, V + a])
    xyz = np.vstack([bottom, upper])
    return go.Mesh3d(x=xyz[:, 0], y=xyz[:, 1], z=xyz[:, 2], i=i, j=j, k=k, color=ZONE_COLOR,
                     opacity=0.35, name="no-fly zones", legendgroup="zones", showlegend=first,
                     text=label, hoverinfo="text", flatshading=True)


def vertical_scale(true_ratio: float, unit: str = "") -> tuple[float, str]:
    """The 3D box's height (horizontal span = 1) and the altitude axis title (with the unit).

    True scale (spheres look round) when the height is between 0.15 and 1 span; otherwise the
    height is clamped there and the axis says by how much the vertical is stretched.
    """
    shown = min(max(true_ratio, MIN_BOX_HEIGHT), MAX_BOX_HEIGHT)
    notes = [unit] if unit else []
    if not (true_ratio <= 0 or math.isclose(shown, true_ratio)):
        notes.append(f"vertical ×{shown / true_ratio:.2g}")
    return shown, f"altitude ({', '.join(notes)})" if notes else "altitude"


def profile_figure(scenario: Scenario, points: np.ndarray, label: str,
                   lowest: float | None = None) -> go.Figure:
    """Altitude along a 3D path (M, 3) against horizontal distance (style.flight_profile, as
    plan.png's): the ground below it, ground + the minimum clearance, the ceiling, and in the
    title the lowest clearance when given (the flight metrics')."""
    unit = altitude_unit(scenario)
    profile = flight_profile(scenario, points)
    dist, ground, alt = profile.distance, profile.ground, profile.altitude
    floor = ground + scenario.constraints.min_clearance
    fig = go.Figure()
    fig.add_trace(go.Scatter(x=dist, y=ground, mode="lines", name="ground", fill="tozeroy",
                             fillcolor="rgba(139, 69, 19, 0.3)", line={"color": "saddlebrown"},
                             hovertemplate=f"ground %{{y:.2f}} {unit}<extra></extra>"))
    fig.add_trace(go.Scatter(x=dist, y=floor, mode="lines", name="ground + min clearance",
                             line={"color": "saddlebrown", "dash": "dot"},
                             hovertemplate=f"ground + min clearance %{{y:.2f}} {unit}"
                                           "<extra></extra>"))
    ceiling = scenario.constraints.ceiling
    if ceiling is not None:
        fig.add_trace(go.Scatter(x=[dist[0], dist[-1]], y=[ceiling, ceiling], mode="lines",
                                 name="ceiling", line={"color": "#666666", "dash": "dash"},
                                 hovertemplate=f"ceiling %{{y:.2f}} {unit}<extra></extra>"))
    custom = np.column_stack([alt - ground])
    template = (f"{html.escape(label)}<br>distance %{{x:.1f}} m<br>altitude %{{y:.2f}} {unit}"
                "<br>clearance %{customdata[0]:.2f} m")
    geo = geodetic(scenario)
    if geo is not None:
        lat, lon = geo.latlon(profile.points[:, 0], profile.points[:, 1])
        custom = np.column_stack([custom, lat, lon])
        template += "<br>lat %{customdata[1]:.6f}°, lon %{customdata[2]:.6f}°"
    fig.add_trace(go.Scatter(x=dist, y=alt, mode="lines", name=label, customdata=custom,
                             line={"color": SMOOTH_COLOR, "width": 3},
                             hovertemplate=template + "<extra></extra>"))
    title = "altitude profile along the flown path"
    if lowest is not None:
        title += f" (lowest clearance {lowest:.2f} m)"
    low = float(min(ground.min(), alt.min()))
    high = float(max(alt.max(), ceiling if ceiling is not None else alt.max()))
    margin = 0.05 * max(high - low, 1.0)
    fig.update_layout(title={"text": title}, template="plotly_white", height=420,
                      legend={"orientation": "h", "y": -0.2}, margin={"t": 60},
                      xaxis_title="horizontal distance along the path (m)",
                      yaxis_title=f"altitude ({unit})",
                      xaxis={"range": [0.0, float(dist[-1])]},
                      yaxis={"range": [low - margin, high + margin]})
    return fig


def convergence_figure(curves: dict[str, dict[str, np.ndarray]], title: str,
                       height: int = 420) -> go.Figure:
    """Best-so-far J + ρ·V per iteration: a line per curve with an optional interquartile
    band."""
    fig = go.Figure()
    lows = []
    for (label, curve), color in zip(curves.items(), _cycle(ALGO_COLORS, len(curves)),
                                     strict=True):
        it = np.arange(len(curve["median"]))
        if "q1" in curve:
            fig.add_trace(go.Scatter(
                x=np.concatenate([it, it[::-1]]),
                y=np.concatenate([curve["q3"], curve["q1"][::-1]]), fill="toself",
                fillcolor=color, opacity=0.2, line={"width": 0}, hoverinfo="skip",
                name=f"{label} IQR", showlegend=False))
        fig.add_trace(go.Scatter(x=it, y=curve["median"], mode="lines+markers", name=label,
                                 line={"color": color}, marker={"size": 4},
                                 hovertemplate="iteration %{x}<br>J + ρ·V %{y:.4f}<extra>"
                                               f"{html.escape(label)}</extra>"))
        lows.append(curve["median"])
    log = wants_log(np.concatenate(lows)) if lows else False
    fig.update_layout(title={"text": title}, template="plotly_white", height=height,
                      legend={"orientation": "h", "y": -0.15}, xaxis_title="iteration",
                      yaxis_title="best-so-far J + ρ·V",
                      yaxis={"type": "log", "dtick": "D2"} if log else {}, margin={"t": 60})
    return fig


def boxplot_figure(scores: list[tuple[str, Any, Any, float]], label: str) -> go.Figure:
    """Final J + ρ·V per algorithm from (algorithm, seed, feasible, J + ρ·V) rows, every run
    a point."""
    fig = go.Figure()
    algos = list(dict.fromkeys(a for a, *_ in scores))
    for algo, color in zip(algos, _cycle(ALGO_COLORS, len(algos)), strict=True):
        rows = [r for r in scores if r[0] == algo]
        fig.add_trace(go.Box(
            y=[r[3] for r in rows], name=algo, boxpoints="all", jitter=0.4, pointpos=0,
            marker={"color": color, "size": 5}, line={"color": color},
            customdata=[[str(r[1]), str(r[2])] for r in rows],
            hovertemplate="seed %{customdata[0]}<br>feasible %{customdata[1]}<br>J + ρ·V"
                          " %{y:.4f}<extra></extra>"))
    log = wants_log([r[3] for r in scores])
    fig.update_layout(title={"text": f"{label} per algorithm"}, template="plotly_white",
                      height=440, showlegend=False, yaxis_title=label,
                      yaxis={"type": "log", "dtick": "D2"} if log else {}, margin={"t": 60})
    return fig


def _cycle(colors: Sequence[str], n: int) -> list[str]:
    return [colors[i % len(colors)] for i in range(n)]
