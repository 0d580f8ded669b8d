"""Douglas–Peucker thinning: endpoints kept, stated cross-track tolerance holds."""

from __future__ import annotations

import numpy as np
import pytest

from uavplan.errors import UserError
from uavplan.export import max_deviation, thin_path, thin_path_clear


def _wiggly(n: int = 1500, seed: int = 0) -> np.ndarray:
    """A dense 3D path: a smooth curve plus small random wiggles."""
    rng = np.random.default_rng(seed)
    s = np.linspace(0, 1, n)
    return np.column_stack([4000 * s + 300 * np.sin(7 * s), 1500 * np.sin(3 * s),
                            400 + 80 * np.cos(11 * s)]) + rng.normal(0, 0.5, (n, 3))


@pytest.mark.parametrize("tol", [1.5, 5.0, 20.0, 80.0])
def test_tolerance_holds_and_endpoints_kept(tol: float) -> None:
    """Every dropped point is within tol of its span; indices increase from 0 to M − 1."""
    p = _wiggly()
    idx = thin_path(p, tol)
    assert idx[0] == 0 and idx[-1] == len(p) - 1 and np.all(np.diff(idx) > 0)
    assert max_deviation(p, idx) <= tol
    # and brute force: distance of each point to the whole thinned polyline
    q = p[idx]
    a, b = q[:-1], q[1:]
    ab = b - a
    t = np.clip(np.einsum("mkd,kd->mk", p[:, None] - a, ab) / np.einsum("kd,kd->k", ab, ab),
                0, 1)
    d = np.linalg.norm(p[:, None] - (a + t[..., None] * ab), axis=2).min(axis=1)
    assert d.max() <= tol + 1e-9


def test_thinning_reduces_a_smooth_path_a_lot() -> None:
    """A dense smooth curve at 5 m tolerance needs far fewer waypoints."""
    s = np.linspace(0, 1, 2000)
    p = np.column_stack([3000 * s, 800 * np.sin(2 * np.pi * s), 500 + 100 * s])
    idx = thin_path(p, 5.0)
    assert 5 < len(idx) < 60


def test_straight_line_keeps_only_endpoints() -> None:
    """Collinear points collapse to the two endpoints."""
    p = np.linspace([0, 0, 100], [1000, 500, 300], 101)
    assert thin_path(p, 0.01).tolist() == [0, 100]


def test_vertical_tolerance_bounds_each_component() -> None:
    """With vertical_tolerance, horizontal ≤ tol and vertical ≤ vtol at every dropped point."""
    p = _wiggly(seed=1)
    tol, vtol = 20.0, 2.0
    idx = thin_path(p, tol, vertical_tolerance=vtol)
    scale = np.array([1.0, 1.0, tol / vtol])
    for i, j in zip(idx[:-1], idx[1:], strict=True):
        seg = p[i + 1:j]
        if len(seg) == 0:
            continue
        a, b = p[i] * scale, p[j] * scale
        t = np.clip((seg * scale - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
        near = p[i] + t[:, None] * (p[j] - p[i])
        assert np.hypot(*(seg - near)[:, :2].T).max() <= tol + 1e-9
        assert np.abs(seg - near)[:, 2].max() <= vtol + 1e-9
    assert len(idx) > len(thin_path(p, tol))  # the tighter vertical bound keeps more points


def test_bad_arguments_raise_user_error() -> None:
    """Non-positive tolerance or a malformed path is a UserError."""
    with pytest.raises(UserError, match="tolerance"):
        thin_path(np.zeros((3, 3)), 0.0)
    with pytest.raises(UserError, match="points"):
        thin_path(np.zeros((1, 3)), 1.0)


def test_thin_path_clear_puts_back_points_over_a_ridge() -> None:
    """A path hugging a sharp ridge: plain thinning shortcuts into it, the clear variant not."""
    from uavplan.terrain.ground import PeaksTerrain

    ridge = PeaksTerrain(base=0.0, centers=np.array([[500.0, 0.0]]), heights=np.array([300.0]),
                         spreads=np.array([[40.0, 4000.0]]))
    x = np.linspace(0, 1000, 2001)
    y = np.zeros_like(x)
    dense = np.column_stack([x, y, ridge.height(x, y) + 60.0])  # 60 m above the ground
    loose = thin_path(dense, 200.0)
    q = dense[loose]
    assert any(not _clear(q[k], q[k + 1], ridge, 50.0) for k in range(len(q) - 1))
    idx = thin_path_clear(dense, 200.0, ridge, 50.0)
    q = dense[idx]
    assert idx[0] == 0 and idx[-1] == len(dense) - 1 and len(idx) < 100
    assert all(_clear(q[k], q[k + 1], ridge, 50.0) for k in range(len(q) - 1))


def _clear(a: np.ndarray, b: np.ndarray, terrain, clearance: float) -> bool:
    """Fine (1 m) check that segment a–b stays clearance above the ground."""
    s = np.linspace(0, 1, int(np.hypot(*(b - a)[:2])) + 2)[:, None]
    p = a + s * (b - a)
    return bool(np.all(p[:, 2] >= terrain.height(p[:, 0], p[:, 1]) + clearance - 1e-9))
