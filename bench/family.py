"""A seeded family of random 2D disk fields (10–40 threats): held-out maps nobody tunes on.

Disks stay inside the square, so the exact geodesic (which ignores the area) never leaves it,
and no slit narrower than MIN_GAP is left between two disks or a disk and the border (a
zero-width gap is a geodesic no finite-precision planner can fly).
"""

from __future__ import annotations

from typing import Any

import numpy as np

FAMILY_SEED = 5000
SIDE = 100.0
START, GOAL = (0.0, 0.0), (SIDE, SIDE)
ENDPOINT_CLEARANCE = 3.0
MIN_GAP = 2.0  # no slit narrower than this between two disks or a disk and the border


def _fits(center: np.ndarray, radius: float, disks: list[tuple[np.ndarray, float]]) -> bool:
    """Inside the square with MIN_GAP to the border; each other disk overlaps or leaves MIN_GAP."""
    if np.any(center - radius < MIN_GAP) or np.any(center + radius > SIDE - MIN_GAP):
        return False
    for other, r in disks:
        gap = float(np.hypot(*(center - other))) - radius - r
        if 0.0 <= gap < MIN_GAP:
            return False
    return True


def family_map(index: int) -> dict[str, Any]:
    """Scenario mapping #index: K ~ U{10..40} disks, radius U[4, 10], factor U{1..10}."""
    rng = np.random.default_rng(FAMILY_SEED + index)
    count = int(rng.integers(10, 41))
    threats: list[dict[str, Any]] = []
    disks: list[tuple[np.ndarray, float]] = []
    while len(threats) < count:
        center = rng.uniform(5.0, SIDE - 5.0, 2)
        radius = float(rng.uniform(4.0, 10.0))
        factor = int(rng.integers(1, 11))
        gap = min(np.hypot(*(center - START)), np.hypot(*(center - GOAL))) - radius
        if gap >= ENDPOINT_CLEARANCE and _fits(center, radius, disks):
            disks.append((center, radius))
            threats.append({"center": [float(c) for c in center], "radius": radius,
                            "factor": factor})
    return {"name": f"disks-{index:02d}",
            "description": f"generated: {count} random disks (seed {FAMILY_SEED + index})",
            "start": list(START), "goal": list(GOAL), "area": [[0.0, SIDE], [0.0, SIDE]],
            "waypoints": 20, "threat": threats}


def family(size: int) -> list[dict[str, Any]]:
    """The first `size` maps of the family."""
    return [family_map(i) for i in range(size)]


FAMILY3D_SEED = 7000
CEILING, CLEARANCE = 200.0, 5.0


def family3d_map(index: int) -> dict[str, Any]:
    """3D scenario mapping #index: 6–12 Gaussian peaks (60–150 high), one to three threats
    (spheres or cylinders), start and goal at opposite corners 90 m up; the paper-3d rules."""
    rng = np.random.default_rng(FAMILY3D_SEED + index)
    peaks = []
    for _ in range(int(rng.integers(6, 13))):
        peaks.append({"center": [float(v) for v in rng.uniform(10.0, 90.0, 2)],
                      "height": float(rng.uniform(60.0, 150.0)),
                      "spread": [float(v) for v in rng.uniform(7.0, 12.0, 2)]})
    start, goal = [0.0, 0.0, 90.0], [SIDE, SIDE, 90.0]
    threats: list[dict[str, Any]] = []
    while len(threats) < int(rng.integers(1, 4)):
        center = rng.uniform(20.0, 80.0, 2)
        radius = float(rng.uniform(5.0, 12.0))
        if rng.random() < 0.5:
            center = np.append(center, rng.uniform(50.0, 130.0))
        ends = [np.array(p[:len(center)]) for p in (start, goal)]
        if min(np.linalg.norm(center - e) for e in ends) > radius + 10.0:
            threats.append({"center": [float(c) for c in center], "radius": radius,
                            "factor": int(rng.integers(1, 11))})
    return {"name": f"peaks-{index:02d}",
            "description": f"generated: {len(peaks)} peaks, {len(threats)} threats"
                           f" (seed {FAMILY3D_SEED + index})",
            "start": start, "goal": goal, "area": [[0.0, SIDE], [0.0, SIDE]], "waypoints": 20,
            "constraints": {"ceiling": CEILING, "min_clearance": CLEARANCE, "max_climb_deg": 45.0,
                            "min_turn_radius": 3.0},
            "threat": threats, "terrain": {"kind": "peaks", "base": 0.0, "peak": peaks}}


def family3d(size: int) -> list[dict[str, Any]]:
    """The first `size` maps of the 3D family (maps whose start or goal the ground would bury
    are skipped, so the indices may jump)."""
    from uavplan.errors import UserError
    from uavplan.model.scenario_file import parse_scenario

    out, index = [], 0
    while len(out) < size:
        spec = family3d_map(index)
        index += 1
        try:
            parse_scenario(spec, source=f"<generated {spec['name']}>")
        except UserError:
            continue
        out.append(spec)
    return out
