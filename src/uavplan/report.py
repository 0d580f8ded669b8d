"""Interactive HTML reports of plan and compare folders: one self-contained file, plotly inlined.

:func:`write_report` reads only what a folder holds: plan.json (and the scenario it names), or
a compare folder's runs.csv, summary.csv/.md and stats.md, with the per-run histories and paths
from its campaign store when :mod:`uavplan.experiment` can read it (otherwise the folder's PNGs
are embedded). The page needs no network: plotly.js is embedded once in the head, every figure
has a fixed div id, and nothing time-dependent is written, so the same folder gives the same
bytes.
"""

from __future__ import annotations

import base64
import csv
import html
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import plotly.graph_objects as go
from plotly.colors import sample_colorscale
from plotly.offline import get_plotlyjs

from .errors import UserError
from .pathio import read_plan_json, scenario_of_plan, write_atomic
from .scenario import Scenario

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
ALGO_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b")
MAP_HEIGHT = 600
#: Height of the 3D box in horizontal spans: outside this range the vertical is rescaled (a
#: taller box no longer fits the default camera's view).
MIN_BOX_HEIGHT, MAX_BOX_HEIGHT = 0.15, 1.0
PLOT_CONFIG = {"displaylogo": False, "responsive": True}


def write_report(directory: str | Path) -> Path:
    """Write DIR/report.html for a plan folder (plan.json) or a compare folder (runs.csv)."""
    folder = Path(directory)
    if not folder.is_dir():
        raise UserError(f"{folder}: no such folder")
    if (folder / "plan.json").is_file():
        page = plan_page(folder)
    elif (folder / "runs.csv").is_file() or (folder / "summary.csv").is_file():
        page = compare_page(folder)
    else:
        raise UserError(f"{folder}: not a plan folder (plan.json) nor a compare folder"
                        " (runs.csv, summary.csv)")
    out = folder / "report.html"
    write_atomic(out, page)
    return out


# ---- reading folders ----------------------------------------------------------------------

def read_csv_rows(path: Path) -> list[dict[str, str]]:
    """Rows of a CSV file with a header, as dicts of strings."""
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            return list(csv.DictReader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise UserError(f"{path}: cannot read CSV: {exc}") from None


def _float(text: str | None) -> float:
    """A CSV cell as a float; empty or unparsable cells become NaN."""
    try:
        return float(text) if text not in (None, "") else math.nan
    except ValueError:
        return math.nan


# ---- figures --------------------------------------------------------------------------------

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
    top = max([t.factor for t in scenario.threats] or [1.0]) or 1.0
    return [sample_colorscale("Reds", [0.3 + 0.6 * t.factor / top])[0] for t in scenario.threats]


def _threat_label(i: int, t: Any, dim: int) -> str:
    kind = "sphere" if t.is_sphere else ("cylinder" if dim == 3 else "disk")
    centre = ", ".join(f"{c:g}" for c in t.center)
    return f"threat {i} ({kind})<br>center ({centre})<br>radius {t.radius:g}<br>factor {t.factor:g}"


@dataclass(frozen=True, eq=False)
class DrawnPath:
    """A path to draw: legend label, points (P, dim), plotly line/marker style, hover word."""

    label: str
    points: np.ndarray
    style: dict[str, Any]
    unit: str = "waypoint"  # what the hover calls its points ("point" for a smoothed curve)


def _path_hover(scenario: Scenario, points: np.ndarray, label: str,
                unit: str) -> tuple[np.ndarray, str]:
    """customdata and hovertemplate: point index, position, and altitude/clearance in 3D."""
    index = np.arange(len(points), dtype=float)
    if scenario.dim == 2:
        template = (f"{label}<br>{unit} %{{customdata[0]}}<br>x %{{x:.2f}}<br>y %{{y:.2f}}"
                    "<extra></extra>")
        return index[:, None], template
    clearance = points[:, 2] - scenario.ground.height(points[:, 0], points[:, 1])
    template = (f"{label}<br>{unit} %{{customdata[0]}}<br>x %{{customdata[1]:.2f}}"
                "<br>y %{customdata[2]:.2f}<br>altitude %{customdata[3]:.2f}"
                "<br>clearance %{customdata[4]:.2f}<extra></extra>")
    return np.column_stack([index, points[:, 0], points[:, 1], points[:, 2], clearance]), template


def map2d_figure(scenario: Scenario, paths: Sequence[DrawnPath],
                 title: str) -> go.Figure:
    """Top view: terrain contours (3D), threat disks shaded by factor, start, goal and paths."""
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
    for p in paths:
        custom, template = _path_hover(scenario, p.points, p.label, p.unit)
        fig.add_trace(go.Scatter(x=p.points[:, 0], y=p.points[:, 1], name=p.label,
                                 customdata=custom, hovertemplate=template, **p.style))
    _add_endpoints_2d(fig, scenario)
    fig.update_layout(title={"text": title}, template="plotly_white", height=MAP_HEIGHT,
                      legend={"orientation": "h", "y": -0.12}, margin={"l": 50, "r": 20, "t": 60})
    fig.update_xaxes(range=[xmin, xmax], title_text="x", constrain="domain")
    fig.update_yaxes(range=[ymin, ymax], title_text="y", scaleanchor="x", scaleratio=1)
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
    zaspect, zlabel = vertical_scale((ztop - zbottom) / span)
    fig.update_layout(
        title={"text": title}, template="plotly_white", height=700,
        legend={"orientation": "h", "y": 0.0}, margin={"l": 0, "r": 0, "t": 60, "b": 0},
        scene={"xaxis": {"title": {"text": "x"}, "range": [xmin, xmax]},
               "yaxis": {"title": {"text": "y"}, "range": [ymin, ymax]},
               "zaxis": {"title": {"text": zlabel}, "range": [zbottom, ztop]},
               "aspectmode": "manual",
               "aspectratio": {"x": (xmax - xmin) / span, "y": (ymax - ymin) / span,
                               "z": zaspect},
               "camera": {"eye": {"x": -1.05, "y": -1.25, "z": 0.75}}})
    return fig


def vertical_scale(true_ratio: float) -> tuple[float, str]:
    """The 3D box's height (horizontal span = 1) and the altitude axis title.

    True scale (spheres look round) when the height is between 0.15 and 1 span; otherwise the
    height is clamped there and the axis says by how much the vertical is stretched.
    """
    shown = min(max(true_ratio, MIN_BOX_HEIGHT), MAX_BOX_HEIGHT)
    if true_ratio <= 0 or math.isclose(shown, true_ratio):
        return shown, "altitude"
    return shown, f"altitude (vertical ×{shown / true_ratio:.2g})"


def convergence_figure(curves: dict[str, dict[str, np.ndarray]], title: str,
                       height: int = 420) -> go.Figure:
    """Best-so-far J per iteration: a line per curve with an optional interquartile band."""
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
                                 hovertemplate="iteration %{x}<br>J %{y:.4f}<extra>"
                                               f"{html.escape(label)}</extra>"))
        lows.append(curve["median"])
    values = np.concatenate(lows) if lows else np.ones(1)
    log = bool(values.size and values.min() > 0 and values.max() / values.min() > 20)
    fig.update_layout(title={"text": title}, template="plotly_white", height=height,
                      legend={"orientation": "h", "y": -0.15}, xaxis_title="iteration",
                      yaxis_title="best penalised cost J",
                      yaxis={"type": "log", "dtick": "D2"} if log else {}, margin={"t": 60})
    return fig


def boxplot_figure(scores: list[tuple[str, Any, Any, float]], label: str) -> go.Figure:
    """Final cost per algorithm from (algorithm, seed, feasible, J) rows, every run a point."""
    fig = go.Figure()
    algos = list(dict.fromkeys(a for a, *_ in scores))
    for algo, color in zip(algos, _cycle(ALGO_COLORS, len(algos)), strict=True):
        rows = [r for r in scores if r[0] == algo]
        fig.add_trace(go.Box(
            y=[r[3] for r in rows], name=algo, boxpoints="all", jitter=0.4, pointpos=0,
            marker={"color": color, "size": 5}, line={"color": color},
            customdata=[[str(r[1]), str(r[2])] for r in rows],
            hovertemplate="seed %{customdata[0]}<br>feasible %{customdata[1]}<br>J %{y:.4f}"
                          "<extra></extra>"))
    values = np.array([r[3] for r in scores], dtype=float)
    values = values[np.isfinite(values)]
    log = bool(values.size and values.min() > 0 and values.max() / values.min() > 20)
    fig.update_layout(title={"text": f"{label} per algorithm"}, template="plotly_white",
                      height=440, showlegend=False, yaxis_title=label,
                      yaxis={"type": "log", "dtick": "D2"} if log else {}, margin={"t": 60})
    return fig


def _cycle(colors: Sequence[str], n: int) -> list[str]:
    return [colors[i % len(colors)] for i in range(n)]


# ---- HTML -------------------------------------------------------------------------------------

STYLE = """
body { font-family: system-ui, sans-serif; margin: 0 auto; max-width: 1200px; padding: 0 16px;
       color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.6em; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.9em; }
td, th { border: 1px solid #ccc; padding: 3px 8px; text-align: right; }
th { background: #f2f2f2; } td:first-child, th:first-child { text-align: left; }
.bad { color: #b00; font-weight: bold; } .ok { color: #080; font-weight: bold; }
.note { color: #666; font-size: 0.9em; } .figure { margin: 0.5em 0; }
img { max-width: 100%; }
.row { display: grid; grid-template-columns: minmax(0, 3fr) minmax(0, 2fr); gap: 8px; }
"""


def figure_html(fig: go.Figure, div_id: str) -> str:
    """A figure's div and script with a fixed id (plotly.js is in the page head)."""
    inner = fig.to_html(full_html=False, include_plotlyjs=False, div_id=div_id,
                        config=PLOT_CONFIG)
    return f'<div class="figure">{inner}</div>'


def page_html(title: str, sections: list[str]) -> str:
    """The whole self-contained page: plotly.js inline in the head, then the sections."""
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<title>{html.escape(title)}</title>\n<style>{STYLE}</style>\n"
            f"<script type=\"text/javascript\">{get_plotlyjs()}</script>\n</head>\n<body>\n"
            f"<h1>{html.escape(title)}</h1>\n" + "\n".join(sections) + "\n</body>\n</html>\n")


def table_html(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """An HTML table; numbers shown with 6 significant digits, text escaped."""
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{_cell(v)}</td>" for v in row) + "</tr>"
                   for row in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _cell(value: Any) -> str:
    if isinstance(value, bool):
        return '<span class="ok">yes</span>' if value else '<span class="bad">NO</span>'
    if isinstance(value, float):
        return "-" if math.isnan(value) else f"{value:.6g}"
    if isinstance(value, str):
        number = _float(value)
        if value.strip() and math.isfinite(number) and not value.strip().isdigit():
            return f"{number:.6g}"
    return html.escape(str(value))


def _inline(text: str) -> str:
    """Escaped text with Markdown's `code` and **bold**."""
    text = html.escape(text)
    text = re.sub(r"`([^`]+)`", r"<code>\1</code>", text)
    return re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", text)


def markdown_html(text: str) -> str:
    """The subset of Markdown that stats.md uses: headings, pipe tables, lists, paragraphs."""
    out: list[str] = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i].strip()
        if line.startswith("|"):
            block = []
            while i < len(lines) and lines[i].strip().startswith("|"):
                block.append([c.strip() for c in lines[i].strip().strip("|").split("|")])
                i += 1
            body = [r for r in block[1:] if not all(set(c) <= set(":- ") for c in r)]
            out.append(table_html(block[0], body))
            continue
        if line.startswith("#"):
            level = min(6, len(line) - len(line.lstrip("#")) + 2)
            out.append(f"<h{level}>{html.escape(line.lstrip('#').strip())}</h{level}>")
        elif line.startswith(("- ", "* ")):
            out.append(f"<ul><li>{_inline(line[2:])}</li></ul>")
        elif line:
            out.append(f"<p>{_inline(line)}</p>")
        i += 1
    return "\n".join(out)


def image_html(path: Path, alt: str) -> str:
    """A PNG from the folder embedded as a data URI (the page stays one file)."""
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">'


# ---- pages ----------------------------------------------------------------------------------

def plan_page(folder: Path) -> str:
    """The report of one `uavplan plan --out` folder."""
    data = read_plan_json(folder / "plan.json",
                          required=("scenario", "algorithm", "path", "history", "cost"))
    scenario = scenario_of_plan(data, folder / "plan.json")
    raw = np.asarray(data["path"], dtype=float)
    smoothed = data.get("smoothed") or {}
    if raw.ndim != 2 or raw.shape[1] != scenario.dim:
        raise UserError(f"{folder / 'plan.json'}: path: expected a list of"
                        f" {scenario.dim}-coordinate points for {scenario.name}")
    paths = [DrawnPath("optimised polyline", raw,
                       {"mode": "lines+markers", "marker": {"size": 5},
                        "line": {"color": RAW_COLOR, "dash": "dash", "width": 1.5}})]
    if smoothed.get("points"):
        paths.append(DrawnPath(f"smoothed ({smoothed.get('method', '')})",
                               np.asarray(smoothed["points"], dtype=float),
                               {"mode": "lines", "line": {"color": SMOOTH_COLOR, "width": 3}},
                               unit="point"))
    status = "feasible" if data.get("feasible") else "INFEASIBLE"
    title = f"length {_num(data.get('path_length'))}, {status}"
    history = np.asarray(data["history"], dtype=float)
    curves = {str(data["algorithm"]): {"median": history}}
    conv = convergence_figure(curves, f"convergence (final J = {_num(data['cost'].get('total'))})",
                              height=MAP_HEIGHT)
    sections = ['<h2>Map and convergence</h2><div class="row" id="overview"><div>'
                + figure_html(map2d_figure(scenario, paths, f"map: {title}"), "map2d")
                + '</div><div>' + figure_html(conv, "convergence")
                + "</div></div>"]
    if scenario.dim == 3:
        sections.append("<h2>3D view</h2>"
                        + figure_html(map3d_figure(scenario, paths, f"3D: {title}"), "map3d"))
    sections.append(_plan_summary(data, scenario))
    return page_html(f"uavplan plan report — {scenario.name}, {str(data['algorithm']).upper()}"
                     f" seed {data.get('seed', '?')}", sections)


def _num(value: Any) -> str:
    return f"{value:.4f}" if isinstance(value, int | float) else "-"


def _plan_summary(data: dict[str, Any], scenario: Scenario) -> str:
    cost = data.get("cost", {})
    smoothed = data.get("smoothed") or {}
    rows = [("scenario", scenario.name), ("algorithm", data.get("algorithm")),
            ("seed", data.get("seed")), ("population N", data.get("population")),
            ("iterations NC", data.get("iterations")), ("waypoints D", data.get("waypoints")),
            ("feasible", bool(data.get("feasible"))), ("cost J", cost.get("total")),
            ("length term", cost.get("length")), ("threat term", cost.get("threat")),
            ("fuel term", cost.get("fuel")), ("path length", data.get("path_length")),
            ("smoothed", smoothed.get("method", "-")), ("smoothed length", smoothed.get("length")),
            ("smoothed feasible", bool(smoothed.get("feasible"))),
            ("evaluations", data.get("evaluations")), ("time (s)", data.get("time_s")),
            ("convergence time (s)", data.get("convergence_time_s"))]
    rows = [(k, "-" if v is None else v) for k, v in rows]
    violations = data.get("violations") or {}
    parts = ["<h2>Summary</h2>", table_html(["quantity", "value"], rows)]
    if violations:
        parts.append("<h2>Constraint violations</h2>")
        parts.append(table_html(["constraint", "amount"], list(violations.items())))
    if scenario.description:
        parts.insert(1, f'<p class="note">{html.escape(scenario.description)}</p>')
    return "\n".join(parts)


@dataclass(frozen=True)
class CampaignData:
    """What a compare folder's store adds to its CSV files: the scenario and each run's record."""

    scenario: Scenario
    algorithms: tuple[str, ...]
    records: list[dict[str, Any]]  # runs.csv fields plus objective, history and path


def read_campaign(folder: Path) -> CampaignData | str:
    """The campaign in DIR/campaign.sqlite (read by its owner, uavplan.experiment), or why not."""
    if not (folder / "campaign.sqlite").is_file():
        return "no campaign store (campaign.sqlite) in this folder"
    try:
        from .experiment import load_campaign
    except ImportError as exc:
        return f"the campaign store cannot be read here: {exc}"
    try:
        campaign, records = load_campaign(folder)
    except UserError as exc:
        return str(exc)
    return CampaignData(campaign.scenario, tuple(campaign.algorithms), records)


def median_run(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """The run with the (lower) median final penalised cost: the representative one to draw."""
    order = sorted(range(len(runs)), key=lambda i: runs[i]["objective"])
    return runs[order[(len(runs) - 1) // 2]]


def campaign_curves(data: CampaignData) -> dict[str, dict[str, np.ndarray]]:
    """Median and interquartile best-so-far J per iteration for each algorithm."""
    curves = {}
    for algo in data.algorithms:
        hist = [r["history"] for r in data.records if r["algorithm"] == algo and r["history"]]
        if hist:
            n = max(len(h) for h in hist)  # a run stopped early keeps its final value
            h = np.array([list(h) + [h[-1]] * (n - len(h)) for h in hist], dtype=float)
            q1, med, q3 = np.percentile(h, [25, 50, 75], axis=0)
            curves[f"{algo} (median of {len(hist)})"] = {"median": med, "q1": q1, "q3": q3}
    return curves


def campaign_paths(data: CampaignData) -> list[DrawnPath]:
    """Each algorithm's median run as a path to draw, in the algorithm's colour."""
    out = []
    for algo, color in zip(data.algorithms, _cycle(ALGO_COLORS, len(data.algorithms)),
                           strict=True):
        runs = [r for r in data.records if r["algorithm"] == algo]
        if runs:
            run = median_run(runs)
            out.append(DrawnPath(f"{algo} median run (seed {run['seed']})",
                                 np.asarray(run["path"], dtype=float),
                                 {"mode": "lines+markers", "marker": {"size": 4},
                                  "line": {"color": color, "width": 2.5}}))
    return out


def compare_page(folder: Path) -> str:
    """The report of one `uavplan compare --out` folder."""
    runs = read_csv_rows(folder / "runs.csv") if (folder / "runs.csv").is_file() else []
    if runs and ("algorithm" not in runs[0] or "total" not in runs[0]):
        raise UserError(f"{folder / 'runs.csv'}: header: needs the columns algorithm and"
                        " total (the layout of `uavplan compare`)")
    data = read_campaign(folder)
    sections = _tables(folder)
    if isinstance(data, CampaignData):
        sections += _store_figures(data)
        name = data.scenario.name
    else:
        sections.insert(0, f'<p class="note">Drawn from the folder\'s files only'
                           f" ({html.escape(data)}).</p>")
        sections += _file_figures(folder, runs)
        name = folder.name
    if runs:
        header = list(runs[0].keys())
        sections.append("<h2>Runs</h2><details><summary>runs.csv</summary>"
                        + table_html(header, [[r.get(h, "") for h in header] for r in runs])
                        + "</details>")
    return page_html(f"uavplan compare report — {name}", sections)


def _tables(folder: Path) -> list[str]:
    """summary.md (or summary.csv), the exact summary.csv values, and stats.md."""
    out = []
    summary_md = folder / "summary.md"
    if summary_md.is_file():
        out.append("<h2>Summary</h2>" + markdown_html(summary_md.read_text(encoding="utf-8")))
    rows = read_csv_rows(folder / "summary.csv") if (folder / "summary.csv").is_file() else []
    if rows:
        header = list(rows[0].keys())
        table = table_html(header, [[r.get(h, "") for h in header] for r in rows])
        out.append(f"<details><summary>summary.csv</summary>{table}</details>"
                   if summary_md.is_file() else "<h2>Summary</h2>" + table)
    if (folder / "stats.md").is_file():
        out.append("<h2>Statistics</h2>"
                   + markdown_html((folder / "stats.md").read_text(encoding="utf-8")))
    return out


def _store_figures(data: CampaignData) -> list[str]:
    """Interactive convergence, box plot and median paths from the stored runs."""
    out = []
    curves = campaign_curves(data)
    if curves:
        out.append("<h2>Convergence</h2>" + figure_html(convergence_figure(
            curves, "median best-so-far J (band: interquartile range)"), "convergence"))
    scores = [(r["algorithm"], r["seed"], r["feasible"], r["objective"]) for r in data.records]
    out.append("<h2>Final cost</h2>" + figure_html(
        boxplot_figure(scores, "final penalised cost J + ρ·V"), "boxplot"))
    paths = campaign_paths(data)
    title = f"{data.scenario.name}: median run of each algorithm"
    out.append("<h2>Paths</h2>" + figure_html(map2d_figure(data.scenario, paths, title),
                                              "map2d"))
    if data.scenario.dim == 3:
        out.append(figure_html(map3d_figure(data.scenario, paths, title), "map3d"))
    return out


def _file_figures(folder: Path, runs: list[dict[str, str]]) -> list[str]:
    """Without a readable store: the folder's PNGs embedded, and a box plot from runs.csv."""
    out = []
    if (folder / "convergence.png").is_file():
        out.append("<h2>Convergence</h2>" + image_html(folder / "convergence.png", "convergence"))
    if runs:
        scores = [(r["algorithm"], r.get("seed", ""), r.get("feasible", ""),
                   _float(r.get("total"))) for r in runs]
        out.append("<h2>Final cost</h2>" + figure_html(boxplot_figure(scores, "final J"),
                                                       "boxplot"))
    if (folder / "paths.png").is_file():
        out.append("<h2>Paths</h2>" + image_html(folder / "paths.png", "paths"))
    return out
