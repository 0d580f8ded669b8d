"""Boundary handlers: plain functions that bring a batch of points back into the box."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

BoundaryHandler = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def clip(X: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Project every coordinate onto [lower, upper] (the usual bat-algorithm choice)."""
    return np.minimum(np.maximum(X, lower), upper)  # np.clip, without its Python-level wrapper


def reflect(X: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Mirror coordinates at the walls (periodic folding, so far-out points land inside too)."""
    span = upper - lower
    safe = np.where(span > 0, span, 1.0)
    t = np.mod(X - lower, 2.0 * safe)
    folded = lower + np.where(t > safe, 2.0 * safe - t, t)
    return np.where(span > 0, folded, lower)


BOUNDARY_HANDLERS: dict[str, BoundaryHandler] = {"clip": clip, "reflect": reflect}


def boundary_handler(spec: str | BoundaryHandler) -> BoundaryHandler:
    """The handler named by spec ('clip', 'reflect') or spec itself when it is a function."""
    return BOUNDARY_HANDLERS[spec] if isinstance(spec, str) else spec
