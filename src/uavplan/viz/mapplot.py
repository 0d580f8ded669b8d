"""Matplotlib figures of a scenario map and a plan (the paper's Figs. 7–10)."""

from __future__ import annotations

import io
from typing import TYPE_CHECKING

import numpy as np
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from ..model.scenario import Scenario
from .style import threat_shades, wants_log

if TYPE_CHECKING:
    from ..planning.planner import Plan


def png_bytes(fig: Figure, **savefig: object) -> bytes:
    """A figure rendered to PNG bytes (a Figure needs no pyplot backend)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, **savefig)
    return buf.getvalue()


def draw_map(ax: Axes, scenario: Scenario) -> None:
    """Scenario background: terrain contours (3D), threat disks shaded by factor, start and goal."""
    (xmin, xmax), (ymin, ymax) = scenario.area
    if scenario.dim == 3:
        gx, gy = np.meshgrid(np.linspace(xmin, xmax, 160), np.linspace(ymin, ymax, 160))
        gz = scenario.ground.height(gx, gy)
        filled = ax.contourf(gx, gy, gz, levels=14, cmap="terrain", alpha=0.85)
        ax.contour(gx, gy, gz, levels=14, colors="k", linewidths=0.3, alpha=0.4)
        ax.figure.colorbar(filled, ax=ax, label="ground height", shrink=0.8)
    cmap = colormaps["Reds"]
    for t, level in zip(scenario.threats, threat_shades(scenario), strict=True):
        shade = cmap(level)
        ax.add_patch(Circle(t.center[:2], t.radius, facecolor=shade, edgecolor="darkred",
                            alpha=0.55 if not t.is_sphere else 0.35, lw=1.0,
                            ls="-" if not t.is_sphere else "--"))
    ax.plot(*scenario.start[:2], "o", color="green", ms=8, label="start", zorder=5)
    ax.plot(*scenario.goal[:2], "*", color="gold", mec="k", ms=13, label="goal", zorder=5)
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")


def draw_profile(ax: Axes, plan: Plan) -> None:
    """Altitude along the smoothed path against the ground below it, the clearance and ceiling."""
    pts = plan.flown.points if plan.flown is not None else plan.smoothed.points
    dense = np.concatenate([np.linspace(a, b, 8, endpoint=False) for a, b in zip(pts[:-1], pts[1:],
                                                                                   strict=True)]
                           + [pts[-1:]])
    dist = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(dense[:, :2], axis=0).T))])
    scn = plan.scenario
    ground = scn.ground.height(dense[:, 0], dense[:, 1])
    ax.fill_between(dist, ground.min() - 5, ground, color="saddlebrown", alpha=0.35, label="ground")
    ax.plot(dist, ground + scn.constraints.min_clearance, ":", color="saddlebrown",
            label="ground + clearance")
    if scn.constraints.ceiling is not None:
        ax.axhline(scn.constraints.ceiling, color="0.4", ls="--", lw=1, label="ceiling")
    ax.plot(dist, dense[:, 2], color="tab:blue", lw=2, label="flown path")
    ax.set_xlabel("horizontal distance along the path")
    ax.set_ylabel("altitude")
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
    draw_map(ax_map, plan.scenario)
    raw = plan.path
    flown = plan.flown.points if plan.flown is not None else plan.smoothed.points
    source = plan.flown.source if plan.flown is not None else plan.smoothed.method
    ax_map.plot(raw[:, 0], raw[:, 1], "o--", color="0.25", ms=3, lw=1, label="optimised polyline")
    ax_map.plot(flown[:, 0], flown[:, 1], "-", color="tab:blue", lw=2.2,
                label=f"flown ({source})")
    status = "feasible" if plan.feasible else "INFEASIBLE"
    ax_map.set_title(f"{plan.scenario.name}: {plan.algorithm.upper()} seed {plan.seed} — "
                     f"length {plan.evaluation.length[0]:.2f}, {status}")
    ax_map.legend(loc="best", fontsize=8, framealpha=0.85)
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
    ax_conv.set_title(f"convergence: {cost_caption(plan)}")
    fig.tight_layout()
    return png_bytes(fig)
