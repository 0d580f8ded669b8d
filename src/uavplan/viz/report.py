"""Interactive HTML reports: one self-contained page for a Plan or a campaign's results.

The page needs no network: plotly.js is embedded once in the head, every figure has a fixed div
id, and nothing time-dependent is written, so the same data gives the same bytes. Tables are
rendered from the data objects (experiment.tables.Table), never parsed back from Markdown.
"""

from __future__ import annotations

import html
import math
from collections.abc import Sequence
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np
import plotly.graph_objects as go
from plotly.offline import get_plotlyjs

from ..experiment.records import median_run, padded_histories
from ..experiment.tables import Table
from ..model.schedule import path_profile
from ..model.timeline import is_timed
from .animation import fleet_figure, time_figure
from .figures import (
    MAP_HEIGHT,
    RAW_COLOR,
    SMOOTH_COLOR,
    DrawnPath,
    boxplot_figure,
    convergence_figure,
    map2d_figure,
    map3d_figure,
    profile_figure,
)
from .style import algorithm_colors, altitude_unit, origin_text

if TYPE_CHECKING:
    from ..experiment.outputs import CampaignResults
    from ..planning.planner import Plan

PLOT_CONFIG = {"displaylogo": False, "responsive": True}

STYLE = """
body { font-family: system-ui, sans-serif; margin: 0 auto; max-width: 1200px; padding: 0 16px;
       color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.6em; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.9em; }
td, th { border: 1px solid #ccc; padding: 3px 8px; text-align: right; }
th { background: #f2f2f2; } td:first-child, th:first-child { text-align: left; }
.bad { color: #b00; font-weight: bold; } .ok { color: #080; font-weight: bold; }
.note { color: #666; font-size: 0.9em; } .figure { margin: 0.5em 0; }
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
    """An HTML table; floats shown with 6 significant digits, text escaped."""
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{_cell(v)}</td>" for v in row) + "</tr>"
                   for row in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _table(table: Table) -> str:
    return table_html(table.header, table.rows)


def _cell(value: Any) -> str:
    if isinstance(value, bool | np.bool_):
        return '<span class="ok">yes</span>' if value else '<span class="bad">NO</span>'
    if isinstance(value, float):
        return "-" if math.isnan(value) else f"{value:.6g}"
    return html.escape(str(value))


def _paragraphs(sentences: Sequence[str]) -> str:
    return "".join(f'<p class="note">{html.escape(s)}</p>' for s in sentences)


# ---- a plan ---------------------------------------------------------------------------------

def plan_report(plan: Plan) -> str:
    """The report page of one plan."""
    scenario = plan.scenario
    paths = [DrawnPath("optimised polyline", plan.path,
                       {"mode": "lines+markers", "marker": {"size": 5},
                        "line": {"color": RAW_COLOR, "dash": "dash", "width": 1.5}}),
             DrawnPath(f"flown ({plan.flown.source})" if plan.flown is not None
                       else f"smoothed ({plan.smoothed.method})",
                       plan.flown.points if plan.flown is not None else plan.smoothed.points,
                       {"mode": "lines", "line": {"color": SMOOTH_COLOR, "width": 3}},
                       unit="point")]
    timed = is_timed(scenario)
    if timed:
        arrive, waits, _ = path_profile(scenario, paths[1].points)
        paths[1] = replace(paths[1], times=arrive)
    status = "feasible" if plan.feasible else "INFEASIBLE"
    title = f"length {plan.evaluation.length[0]:.4f}, {status}"
    curves = {plan.algorithm: {"median": np.asarray(plan.history, dtype=float)}}
    conv = convergence_figure(curves, f"convergence (final J + ρ·V ="
                                      f" {plan.evaluation.objective[0]:.4f})", height=MAP_HEIGHT)
    sections = ['<h2>Map and convergence</h2><div class="row" id="overview"><div>'
                + figure_html(map2d_figure(scenario, paths, f"map: {title}"), "map2d")
                + '</div><div>' + figure_html(conv, "convergence") + "</div></div>"]
    if scenario.dim == 3:
        sections.append("<h2>3D view</h2>"
                        + figure_html(map3d_figure(scenario, paths, f"3D: {title}"), "map3d"))
        flown = paths[1]
        sections.append("<h2>Altitude profile</h2>" + figure_html(
            profile_figure(scenario, flown.points, flown.label, plan.metrics.min_clearance_m),
            "profile"))
    if timed:
        flown = paths[1]
        leave = arrive + waits  # the UAV holds its position while it waits
        stamps = np.ravel(np.column_stack([arrive, leave]))
        sections.append("<h2>Time</h2>" + _paragraphs(
            ["The slider moves the UAV along the flown path, the moving threats along their"
             " tracks, and shows the timed zones and other flights' volumes while they are"
             " active."]) + figure_html(time_figure(scenario, replace(
                 flown, points=np.repeat(flown.points, 2, axis=0), times=stamps), stamps,
                 f"in time: flight {arrive[-1]:.0f} s"), "time"))
    sections.append(_plan_summary(plan))
    sections.append(_metrics_table(plan))
    return page_html(f"uavplan plan report — {scenario.name}, {plan.algorithm.upper()}"
                     f" seed {plan.seed}", sections)


def _plan_summary(plan: Plan) -> str:
    row = plan.evaluation.row(0)
    cost, smoothed = row["cost"], plan.smoothed
    rows = [("scenario", plan.scenario.name), ("algorithm", plan.algorithm), ("seed", plan.seed),
            ("population N", plan.population), ("iterations NC", plan.iterations),
            ("waypoints D", plan.waypoints), ("feasible", plan.feasible),
            ("cost J (Eq. 1)", cost["total"]), ("J + ρ·V (penalised)", row["objective"]),
            ("length term", cost["length"]),
            ("threat term", cost["threat"]), ("fuel term", cost["fuel"]),
            ("path length", row["path_length"]), ("smoothed", smoothed.method),
            ("smoothed length", smoothed.length), ("smoothed feasible", smoothed.feasible),
            ("evaluations", plan.evaluations), ("time (s)", plan.time_s),
            ("CPU time (s)", plan.cpu_s),
            ("time to 1 % (CPU s)", "-" if plan.time_to_target()["1%"] is None
             else plan.time_to_target()["1%"])]
    if plan.flown is not None:
        f = plan.flown.evaluation.row(0)
        rows += [("flown path", plan.flown.source), ("flown length", f["path_length"]),
                 ("flown J (integral altitude term)", f["cost"]["total"]),
                 ("flown feasible", f["feasible"])]
    rows += [(f"stage {s.name}", f"{s.evaluations} evaluations, {s.field_steps} field steps,"
                                 f" {s.cpu_s:.4f} CPU s") for s in plan.stages]
    parts = ["<h2>Summary</h2>", table_html(["quantity", "value"], rows),
             "<h2>Constraint violations</h2>",
             table_html(["constraint", "amount"], list(row["violations"].items()))]
    if plan.scenario.description:
        parts.insert(1, f'<p class="note">{html.escape(plan.scenario.description)}</p>')
    return "\n".join(parts)


def _metrics_table(plan: Plan) -> str:
    """The flight metrics of the flown path, with their units and what each one means."""
    m, scenario = plan.metrics, plan.scenario
    rows: list[tuple[str, Any, str]] = [
        ("flight time (s)", m.flight_time_s, f"path length at the cruise speed of"
                                             f" {scenario.speed:g} m/s")]
    if scenario.dim == 3:
        rows += [("min clearance (m)", m.min_clearance_m,
                  "lowest height above ground along the path"),
                 ("max climb (°)", m.max_climb_deg, "steepest segment")]
    rows += [("min turn radius (m)", "-" if m.min_turn_radius_m is None else m.min_turn_radius_m,
              "tightest turn the path asks for (Eq. 6's legs); - for a straight path"),
             ("min no-fly distance (m)",
              "-" if m.min_zone_distance_m is None else m.min_zone_distance_m,
              "closest approach to a threat or zone boundary, negative inside one")]
    if scenario.origin is not None:
        rows.append(("origin", origin_text(scenario),
                     f"x, y are metres east and north of it; z in {altitude_unit(scenario)}"))
    return "<h2>Flight metrics</h2>" + table_html(["metric", "value", "meaning"], rows)


# ---- a campaign -----------------------------------------------------------------------------

def campaign_report(results: CampaignResults) -> str:
    """The report page of a campaign: tables, statistics, convergence, costs and paths."""
    scenario = results.campaign.scenario
    sections = ["<h2>Summary</h2>" + f'<p class="note">{html.escape(results.settings_line())}.</p>']
    if results.incomplete():
        sections.append(f'<p class="bad">{html.escape(results.incomplete())}</p>')
    sections += [_table(results.summary()), _paragraphs(results.notes()[:1]),
                 "<h3>Feasible runs only</h3>", _table(results.feasible()),
                 _paragraphs(results.notes()[1:])]
    sections.append("<h2>Statistics</h2>" + (_table(results.tests()) if results.comparisons
                                             else "<p>No pair of algorithms to compare.</p>")
                    + _paragraphs(results.tests_note()))
    groups = results.groups
    curves = {}
    for algo, runs in groups.items():
        q1, med, q3 = np.percentile(padded_histories(runs), [25, 50, 75], axis=0)
        curves[f"{algo} (median of {len(runs)})"] = {"median": med, "q1": q1, "q3": q3}
    if curves:
        sections.append("<h2>Convergence</h2>" + figure_html(convergence_figure(
            curves, "median best-so-far J + ρ·V (band: interquartile range)"), "convergence"))
    scores = [(r.algorithm, r.seed, r.feasible, r.objective) for r in results.records]
    sections.append("<h2>Final cost</h2>" + figure_html(
        boxplot_figure(scores, "final penalised cost J + ρ·V"), "boxplot"))
    colors = algorithm_colors(results.campaign.algorithms)
    paths = []
    for algo, runs in groups.items():
        run = median_run(runs)
        paths.append(DrawnPath(f"{algo} median run (seed {run.seed})", run.path,
                               {"mode": "lines+markers", "marker": {"size": 4},
                                "line": {"color": colors[algo], "width": 2.5}}))
    title = f"{scenario.name}: median run of each algorithm"
    sections.append("<h2>Paths</h2>" + figure_html(map2d_figure(scenario, paths, title), "map2d"))
    if scenario.dim == 3:
        sections.append(figure_html(map3d_figure(scenario, paths, title), "map3d"))
    header = ["algorithm", "seed", "feasible", "J", "J + ρ·V", "path length", "evaluations",
              "time (s)", "success"]
    rows = [[r.algorithm, r.seed, r.feasible, r.total, r.objective, r.path_length,
             r.evaluations, r.time_s, "-" if r.success is None else r.success]
            for r in results.records]
    sections.append("<h2>Runs</h2><details><summary>every run</summary>"
                    + table_html(header, rows) + "</details>")
    return page_html(f"uavplan compare report — {scenario.name}", sections)


# ---- a fleet --------------------------------------------------------------------------------

def fleet_report(flights: Sequence[tuple[str, Plan]], summary_markdown: str) -> str:
    """The report page of a fleet: every flight on one map and one time slider, then the
    fleet's summary (fleet.md) as text."""
    scenario = flights[0][1].scenario
    tracks = []
    for name, plan in flights:
        points = plan.flown.points if plan.flown is not None else plan.smoothed.points
        arrive, waits, _ = path_profile(plan.scenario, points)
        times = np.column_stack([arrive, arrive + waits]).ravel() + plan.scenario.departure_s
        tracks.append((name, np.repeat(points, 2, axis=0), times))
    fig = fleet_figure(scenario, tracks, f"fleet: {len(flights)} flights")
    sections = ["<h2>Every flight in time</h2>" + _paragraphs(
        ["The slider moves each UAV along its flown path while it is in the air (times on the"
         " first flight's clock)."]) + figure_html(fig, "fleet"),
        "<h2>Summary</h2><pre>" + html.escape(summary_markdown) + "</pre>"]
    return page_html(f"uavplan fleet report — {scenario.name}", sections)
