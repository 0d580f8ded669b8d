"""Standard test functions as vectorised Problems, for checking optimizers apart from UAVs."""

from __future__ import annotations

import numpy as np


class Sphere:
    """f(x) = sum x^2 on [-5.12, 5.12]^dims; minimum 0 at the origin."""

    def __init__(self, dims: int = 10, bound: float = 5.12) -> None:
        self.lower = np.full(dims, -bound)
        self.upper = np.full(dims, bound)

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """Row-wise sum of squares."""
        return np.sum(X * X, axis=1)


class Rastrigin(Sphere):
    """f(x) = 10 d + sum (x^2 - 10 cos 2 pi x) on [-5.12, 5.12]^dims; minimum 0 at the origin."""

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """Row-wise Rastrigin value."""
        return 10.0 * X.shape[1] + np.sum(X * X - 10.0 * np.cos(2.0 * np.pi * X), axis=1)
