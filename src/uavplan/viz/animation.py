"""The time view of a plan: the top-view map with a time slider that moves the UAV along its
flown path and the moving threats along their tracks, and shows each timed zone and other
flight's volume only while it is active."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import plotly.graph_objects as go

from ..model.scenario import Scenario
from ..model.timeline import clock_text
from .figures import DrawnPath, map2d_figure

#: Frames of the slider (the flight's duration cut evenly) and the circle outline's points.
FRAMES = 60
OUTLINE = 48
ZONE_COLORS = {"timed_zone": "rgba(230, 120, 0, 0.35)", "intent": "rgba(120, 60, 200, 0.3)"}


def _active(windows: np.ndarray, t: float) -> bool:
    return bool(np.any((windows[:, 0] <= t) & (t <= windows[:, 1])))


def _ring(points: Sequence[Sequence[float]]) -> tuple[list[float | None], list[float | None]]:
    ring = np.asarray(points, dtype=float)
    ring = np.vstack([ring, ring[:1]])
    return ring[:, 0].tolist(), ring[:, 1].tolist()


def time_figure(scenario: Scenario, path: DrawnPath, times: np.ndarray, title: str,
                frames: int = FRAMES) -> go.Figure:
    """The map with the flown path, and a slider over [0, arrival] (seconds after departure;
    clock times in wgs84 scenarios) moving the UAV and the threats and showing the active
    zones."""
    fig = map2d_figure(scenario, [path], title)
    times = np.asarray(times, dtype=float)
    points = np.asarray(path.points, dtype=float)
    departure = scenario.departure_s
    dyn = scenario.dynamic
    zones = [(z.kind, z.zone.polygon, np.asarray(z.windows, dtype=float) - departure)
             for z in (*dyn.zones, *dyn.intents)]
    movers = [(t, *t.knots(departure), np.asarray(t.windows, dtype=float) - departure)
              for t in dyn.threats]
    first = len(fig.data)
    angle = np.linspace(0.0, 2.0 * math.pi, OUTLINE + 1)
    fig.add_trace(go.Scatter(x=[points[0, 0]], y=[points[0, 1]], mode="markers",
                             marker={"size": 14, "color": "black", "symbol": "triangle-up"},
                             name="UAV"))
    for k, (kind, _, _) in enumerate(zones):
        fig.add_trace(go.Scatter(x=[None], y=[None], mode="lines", fill="toself",
                                 fillcolor=ZONE_COLORS[kind], line={"color": "darkorange"
                                                                    if kind == "timed_zone"
                                                                    else "purple"},
                                 name="active " + ("zones" if kind == "timed_zone"
                                                   else "other flights' intents"),
                                 legendgroup=kind, showlegend=k == 0 or zones[k - 1][0] != kind))
    for k, _ in enumerate(movers):
        fig.add_trace(go.Scatter(x=[None], y=[None], mode="lines", fill="toself",
                                 fillcolor="rgba(200, 0, 0, 0.4)", line={"color": "darkred"},
                                 name="moving threats", legendgroup="moving",
                                 showlegend=k == 0))
    stamps = np.linspace(0.0, float(times[-1]), max(2, frames))
    labels = clock_text(scenario, stamps) or [f"{t:.0f} s" for t in stamps]
    fig_frames = []
    for t, label in zip(stamps, labels, strict=True):
        data = [go.Scatter(x=[float(np.interp(t, times, points[:, 0]))],
                           y=[float(np.interp(t, times, points[:, 1]))])]
        for _, polygon, windows in zones:
            x, y = _ring(polygon) if _active(windows, t) else ([None], [None])
            data.append(go.Scatter(x=x, y=y))
        for threat, knot_t, knot_x, windows in movers:
            if not _active(windows, t):
                data.append(go.Scatter(x=[None], y=[None]))
                continue
            cx = float(np.interp(t, knot_t, knot_x[:, 0]))
            cy = float(np.interp(t, knot_t, knot_x[:, 1]))
            data.append(go.Scatter(x=(cx + threat.radius * np.cos(angle)).tolist(),
                                   y=(cy + threat.radius * np.sin(angle)).tolist()))
        fig_frames.append(go.Frame(data=data, name=label,
                                   traces=list(range(first, first + len(data)))))
    return _animated(fig, fig_frames, first)


def fleet_figure(scenario: Scenario, flights: Sequence[tuple[str, np.ndarray, np.ndarray]],
                 title: str, frames: int = FRAMES) -> go.Figure:
    """The map with every flight's flown path and one time slider over the whole fleet: each
    UAV moves along its path while it is in the air. ``flights``: (name, points (K, dim),
    times (K,) on the scenario's clock, waits as repeated knots)."""
    palette = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b",
               "#e377c2", "#7f7f7f", "#bcbd22")
    paths = [DrawnPath(name, points, {"mode": "lines", "line": {
        "color": palette[k % len(palette)], "width": 2}}, unit="point")
        for k, (name, points, _) in enumerate(flights)]
    fig = map2d_figure(scenario, paths, title)
    first = len(fig.data)
    for k, (name, _, _) in enumerate(flights):
        fig.add_trace(go.Scatter(x=[None], y=[None], mode="markers", name=f"{name} (UAV)",
                                 marker={"size": 12, "symbol": "triangle-up",
                                         "color": palette[k % len(palette)]},
                                 showlegend=False))
    start = min(float(times[0]) for _, _, times in flights)
    end = max(float(times[-1]) for _, _, times in flights)
    stamps = np.linspace(start, end, max(2, frames))
    labels = clock_text(scenario, stamps - scenario.departure_s) or [
        f"{t - start:.0f} s" for t in stamps]
    fig_frames = []
    for t, label in zip(stamps, labels, strict=True):
        data = []
        for _, points, times in flights:
            airborne = times[0] <= t <= times[-1]
            data.append(go.Scatter(
                x=[float(np.interp(t, times, points[:, 0]))] if airborne else [None],
                y=[float(np.interp(t, times, points[:, 1]))] if airborne else [None]))
        fig_frames.append(go.Frame(data=data, name=label,
                                   traces=list(range(first, first + len(data)))))
    return _animated(fig, fig_frames, first)


def _animated(fig: go.Figure, frames: list[go.Frame], first: int) -> go.Figure:
    """The figure with its frames, a time slider and a play button; the traces from ``first``
    on drawn as the first frame has them."""
    fig.frames = frames
    steps = [{"args": [[f.name], {"frame": {"duration": 0, "redraw": True},
                                  "mode": "immediate"}], "label": f.name, "method": "animate"}
             for f in frames]
    fig.update_layout(
        sliders=[{"active": 0, "steps": steps, "currentvalue": {"prefix": "time "},
                  "pad": {"t": 40}}],
        updatemenus=[{"type": "buttons", "showactive": False, "x": 0.0, "y": -0.25,
                      "buttons": [{"label": "play", "method": "animate",
                                   "args": [None, {"frame": {"duration": 150, "redraw": True},
                                                   "fromcurrent": True}]}]}])
    for index, trace in enumerate(frames[0].data):
        fig.data[first + index].update(x=trace.x, y=trace.y)
    return fig
