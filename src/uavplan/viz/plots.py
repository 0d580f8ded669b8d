"""Campaign figures: convergence (Figs. 8/10), final-cost box plot, median paths (Figs. 7/9).

Each takes the campaign's results (a data object) and returns PNG bytes.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..experiment.records import median_run, padded_histories
from .mapplot import draw_map, png_bytes
from .style import algorithm_colors, altitude_unit, wants_log

if TYPE_CHECKING:
    from ..experiment.outputs import CampaignResults


def _png(fig: Figure) -> bytes:
    return png_bytes(fig, bbox_inches="tight")


def _reference_line(ax: Axes, results: CampaignResults) -> bool:
    """Dotted line at the scenario's reference cost, when it has one."""
    ref = results.campaign.scenario.reference_cost
    if ref is None:
        return False
    ax.axhline(ref, color="k", ls=":", lw=1.2, label=f"reference cost {ref:.2f}")
    return True


def convergence_png(results: CampaignResults) -> bytes:
    """Median best-so-far J + ρ·V per iteration with the interquartile band, one line per
    algorithm."""
    fig = Figure(figsize=(7.5, 4.8))
    ax = fig.subplots()
    colors = algorithm_colors(results.campaign.algorithms)
    shown = []
    for a, runs in results.groups.items():
        h = padded_histories(runs)
        q1, med, q3 = np.percentile(h, [25, 50, 75], axis=0)
        it = np.arange(h.shape[1])
        ax.fill_between(it, q1, q3, color=colors[a], alpha=0.2, lw=0)
        ax.plot(it, med, "-", color=colors[a], lw=2, label=f"{a.upper()} (median of {len(runs)})")
        shown.append(np.concatenate([q1, q3]))
    if shown:
        _reference_line(ax, results)
        if wants_log(np.concatenate(shown)):
            ax.set_yscale("log")
        ax.legend()
    ax.set_xlabel("iteration")
    ax.set_ylabel("best-so-far penalised cost J + ρ·V")
    ax.set_title(f"{results.campaign.scenario.name}: convergence (band: interquartile range)")
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return _png(fig)


def boxplot_png(results: CampaignResults) -> bytes:
    """Final penalised cost J + ρ·V of every run, one box per algorithm, runs as dots."""
    fig = Figure(figsize=(6.5, 4.8))
    ax = fig.subplots()
    groups = results.groups
    data = [np.array([r.objective for r in rs]) for rs in groups.values()]
    if data:
        ax.boxplot(data, showfliers=False)
        ax.set_xticks(range(1, len(groups) + 1), [a.upper() for a in groups])
        colors = algorithm_colors(results.campaign.algorithms)
        for i, (a, d) in enumerate(zip(groups, data, strict=True), start=1):
            jitter = np.linspace(-0.12, 0.12, len(d)) if len(d) > 1 else np.zeros(1)
            ax.plot(i + jitter, d, "o", color=colors[a], ms=3.5, alpha=0.7)
        if _reference_line(ax, results):
            ax.legend(loc="upper right", fontsize=8)
        if wants_log(np.concatenate(data)):
            ax.set_yscale("log")
    ax.set_ylabel("final penalised cost J + ρ·V")
    ax.set_title(f"{results.campaign.scenario.name}: final cost per run")
    ax.grid(alpha=0.3, axis="y", which="both")
    fig.tight_layout()
    return _png(fig)


def paths_png(results: CampaignResults) -> bytes:
    """Each algorithm's median run drawn on the map (3D: plus the altitude profile)."""
    scenario = results.campaign.scenario
    colors = algorithm_colors(results.campaign.algorithms)
    if scenario.dim == 3:
        fig = Figure(figsize=(13, 5.4))
        ax, ax_z = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.1, 1]})
    else:
        fig = Figure(figsize=(7, 7))
        ax, ax_z = fig.subplots(), None
    draw_map(ax, scenario)
    for a, runs in results.groups.items():
        run = median_run(runs)
        p = np.asarray(run.path, dtype=float)
        status = "" if run.feasible else ", infeasible"
        label = (f"{a.upper()} seed {run.seed}: J + ρ·V {run.objective:.2f},"
                 f" L {run.length:.1f}{status}")
        ax.plot(p[:, 0], p[:, 1], "o-", color=colors[a], ms=3, lw=1.8, label=label)
        if ax_z is not None:
            s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p[:, :2], axis=0).T))])
            fine = np.linspace(0.0, 1.0, 400)
            xs = np.interp(fine * s[-1], s, p[:, 0])
            ys = np.interp(fine * s[-1], s, p[:, 1])
            ax_z.plot(s, p[:, 2], "o-", color=colors[a], ms=3, lw=1.8, label=a.upper())
            ax_z.fill_between(fine * s[-1], scenario.ground.height(xs, ys), color=colors[a],
                              alpha=0.12, lw=0)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), fontsize=8, ncol=1)
    ax.set_title(f"{scenario.name}: median run of each algorithm")
    if ax_z is not None:
        ceiling = scenario.constraints.ceiling
        if ceiling is not None:
            ax_z.axhline(ceiling, color="k", ls="--", lw=1, label="ceiling")
        ax_z.set_xlabel("horizontal distance along the path (m)")
        ax_z.set_ylabel(f"altitude ({altitude_unit(scenario)}; shaded: ground below each path)")
        ax_z.legend(fontsize=8)
        ax_z.grid(alpha=0.3)
    fig.tight_layout()
    return _png(fig)


def campaign_figures(results: CampaignResults) -> dict[str, bytes]:
    """A campaign's figures by file name: convergence, box plot and paths (PNG bytes)."""
    return {"convergence.png": convergence_png(results), "boxplot.png": boxplot_png(results),
            "paths.png": paths_png(results)}
