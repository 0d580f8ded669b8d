"""What every figure shares, in one place: when an axis goes logarithmic, how threats are
shaded, which colour each algorithm gets."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..model.scenario import Scenario

#: An axis goes logarithmic when its positive values span more than this factor.
LOG_SPAN = 20.0
#: One colour per algorithm, in campaign order (matplotlib's default cycle).
ALGO_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b")


def wants_log(values: Sequence[float] | np.ndarray) -> bool:
    """True when the finite values are all positive and span more than LOG_SPAN."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    return bool(v.size and v.min() > 0 and v.max() / v.min() > LOG_SPAN)


def threat_shades(scenario: Scenario) -> list[float]:
    """Per threat, a position in a red colour scale: darker for a larger threat factor."""
    top = max([t.factor for t in scenario.threats] or [1.0]) or 1.0
    return [0.3 + 0.6 * t.factor / top for t in scenario.threats]


def algorithm_colors(algorithms: Sequence[str]) -> dict[str, str]:
    """A colour per algorithm label, cycling through ALGO_COLORS."""
    return {a: ALGO_COLORS[i % len(ALGO_COLORS)] for i, a in enumerate(algorithms)}
