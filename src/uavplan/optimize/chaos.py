"""The logistic map x_{n+1} = mu x_n (1 - x_n) (paper Eq. 22, index misprint fixed), guarded."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

#: Shift used to move a value off a degenerate point: the golden-ratio conjugate, irrational,
#: so repeated shifts never return to the same point.
_KICK = 0.6180339887498949
_TOL = 1e-10


@lru_cache(maxsize=8)
def degenerate_points(mu: float = 4.0) -> tuple[float, ...]:
    """Points whose orbit is not chaotic: 0, 1, the fixed point 1 - 1/mu, and 0.25, 0.5, 0.75.

    0.5 -> 1 -> 0 (absorbed), 0.25 -> 0.75 (fixed for mu = 4), 0 and 1 - 1/mu are fixed.
    """
    pts = {0.0, 0.25, 0.5, 0.75, 1.0}
    if mu > 1.0:
        pts.add(1.0 - 1.0 / mu)
    return tuple(sorted(pts))


def _bad(x: np.ndarray, mu: float) -> np.ndarray:
    """Mask of values outside (0, 1), not finite, or within 1e-10 of a degenerate point.

    The quarters among degenerate_points take one test: near k/4 both x − k/4 and 4x − k are
    exact and scaling by 4 is exact, so |x − k/4| < tol exactly when |4x − k| < 4 tol.
    """
    with np.errstate(invalid="ignore"):  # ±inf − rint(±inf); such values are bad anyway
        quarters = 4.0 * x
        bad = np.abs(quarters - np.rint(quarters)) < 4.0 * _TOL
    bad |= ~((x > _TOL) & (x < 1.0 - _TOL))
    for point in degenerate_points(mu):
        if (4.0 * point) % 1.0:  # not a quarter: the fixed point 1 − 1/mu for most mu
            bad |= np.abs(x - point) < _TOL
    return bad


def guard(x: np.ndarray | float, mu: float = 4.0) -> np.ndarray:
    """Return x with values outside (0, 1) or within 1e-10 of a degenerate point moved off it."""
    x = np.array(x, dtype=float)
    bad = _bad(x, mu)
    while bad.any():
        x[bad] = np.mod(np.where(np.isfinite(x[bad]), x[bad], 0.0) + _KICK, 1.0)
        bad = _bad(x, mu)
    return x


def logistic_map(x: np.ndarray | float, mu: float = 4.0) -> np.ndarray:
    """One step of the logistic map, elementwise, guarded: the output stays in (0, 1), off the
    degenerate points, whatever the input."""
    x = np.asarray(x, dtype=float)
    return guard(mu * x * (1.0 - x), mu)


def logistic_sequence(x0: np.ndarray | float, steps: int, mu: float = 4.0) -> np.ndarray:
    """The orbit x_1..x_steps from x0, stacked on a new first axis: shape (steps, *x0.shape)."""
    x = guard(np.asarray(x0, dtype=float), mu)
    out = np.empty((steps, *x.shape))
    for k in range(steps):
        x = logistic_map(x, mu)
        out[k] = x
    return out


def chaotic_population(rng: np.random.Generator, n: int, lower: np.ndarray, upper: np.ndarray,
                       mu: float = 4.0) -> tuple[np.ndarray, np.ndarray]:
    """n points from one logistic orbit per dimension (seeded from rng), mapped to the box.

    Returns (X, last chaotic state) so the caller can keep iterating the same orbit.
    """
    z = logistic_sequence(rng.random(lower.shape), n, mu)
    return lower + z * (upper - lower), z[-1]
