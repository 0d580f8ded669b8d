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


TERRAIN3D_SEED = 9000
#: The widened 3D family's map kinds, in turn: Gaussian peaks, long ridges (with passes between
#: them), valleys cut into a plateau, and crops of a real DEM (the SRTM-3 excerpt matplotlib
#: ships). Even indices are the tuning half, odd ones the held-out half.
TERRAIN3D_KINDS = ("peaks", "ridges", "valleys", "dem")
#: jacksboro's DEM about its origin: the local box the crops are drawn in (metres).
DEM_ORIGIN, DEM_BOX = (36.58958, -84.24583), ((-8000.0, 10000.0), (-7000.0, 12000.0))


def terrain3d_map(index: int) -> dict[str, Any]:
    """Widened 3D scenario #index: scale 100 m – 10 km (log-uniform), climb limit 10–45°, turn
    radius up to 5 % of the span, sphere and cylinder threats, over terrain of the kind
    TERRAIN3D_KINDS[index // 2 % 4]; start and goal at opposite corners above the ground."""
    rng = np.random.default_rng(TERRAIN3D_SEED + index)
    kind = TERRAIN3D_KINDS[(index // 2) % len(TERRAIN3D_KINDS)]  # both halves hold every kind
    climb = float(rng.uniform(10.0, 45.0))
    if kind == "dem":
        return _dem_map(index, rng, climb)
    side = float(10 ** rng.uniform(2.0, 4.0))
    relief = side * float(rng.uniform(0.15, 0.5))
    peaks: list[dict[str, Any]] = []
    base = 0.0
    if kind == "peaks":
        for _ in range(int(rng.integers(5, 13))):
            peaks.append({"center": [float(v) for v in rng.uniform(0.1, 0.9, 2) * side],
                          "height": float(rng.uniform(0.4, 1.0) * relief),
                          "spread": [float(v) for v in rng.uniform(0.05, 0.15, 2) * side]})
    elif kind == "ridges":
        along = int(rng.integers(0, 2))  # ridges along x or along y
        for _ in range(int(rng.integers(2, 5))):
            spread = [float(rng.uniform(0.25, 0.5) * side), float(rng.uniform(0.03, 0.07) * side)]
            center = [float(v) for v in rng.uniform(0.15, 0.85, 2) * side]
            peaks.append({"center": center, "height": float(rng.uniform(0.6, 1.0) * relief),
                          "spread": spread[::-1] if along else spread})
    else:  # valleys cut into a plateau: negative Gaussians below a raised base
        base = relief
        for _ in range(int(rng.integers(3, 7))):
            peaks.append({"center": [float(v) for v in rng.uniform(0.0, 1.0, 2) * side],
                          "height": -float(rng.uniform(0.5, 0.9) * relief),
                          "spread": [float(v) for v in rng.uniform(0.08, 0.3, 2) * side]})
    clearance = 0.02 * side
    top = base + (relief if kind != "valleys" else 0.0)
    start, goal = [0.0, 0.0, top + 2 * clearance], [side, side, top + 2 * clearance]
    threats: list[dict[str, Any]] = []
    while len(threats) < int(rng.integers(1, 4)):
        radius = float(rng.uniform(0.05, 0.12) * side)
        center = rng.uniform(0.2, 0.8, 2) * side
        if rng.random() < 0.5:
            center = np.append(center, rng.uniform(0.3, 0.9) * (top + 2 * clearance))
        ends = [np.array(p[:len(center)]) for p in (start, goal)]
        if min(np.linalg.norm(center - e) for e in ends) > radius + 0.1 * side:
            threats.append({"center": [float(c) for c in center], "radius": radius,
                            "factor": int(rng.integers(1, 11))})
    return {"name": f"t3d-{kind}-{index:02d}",
            "description": f"generated 3D ({kind}): side {side:.0f} m, climb {climb:.0f}°"
                           f" (seed {TERRAIN3D_SEED + index})",
            "start": start, "goal": goal, "area": [[0.0, side], [0.0, side]], "waypoints": 20,
            "constraints": {"ceiling": top + 0.6 * relief + 4 * clearance,
                            "min_clearance": clearance, "max_climb_deg": climb,
                            "min_turn_radius": float(rng.uniform(0.0, 0.05) * side)},
            "threat": threats, "terrain": {"kind": "peaks", "base": base, "peak": peaks}}


def _dem_map(index: int, rng: np.random.Generator, climb: float) -> dict[str, Any]:
    """A crop of jacksboro's DEM: a random square of 3–9 km inside the raster, corner to
    corner, start and goal 60–150 m above their ground, under a ceiling above every peak."""
    from uavplan.terrain.dem import load_matplotlib_dem

    side = float(rng.uniform(3000.0, 9000.0))
    (x0, x1), (y0, y1) = DEM_BOX
    ox = float(rng.uniform(x0, x1 - side))
    oy = float(rng.uniform(y0, y1 - side))
    ground = load_matplotlib_dem("jacksboro", DEM_ORIGIN).height(
        np.array([ox, ox + side]), np.array([oy, oy + side]))
    up = rng.uniform(60.0, 150.0, 2)
    threats = [{"center": [ox + float(f) * side for f in rng.uniform(0.3, 0.7, 2)],
                "radius": float(rng.uniform(0.05, 0.1) * side), "factor": 5}]
    return {"name": f"t3d-dem-{index:02d}",
            "description": f"jacksboro DEM crop {side:.0f} m, climb {climb:.0f}°"
                           f" (seed {TERRAIN3D_SEED + index})",
            "origin": list(DEM_ORIGIN), "start": [ox, oy, float(ground[0] + up[0])],
            "goal": [ox + side, oy + side, float(ground[1] + up[1])],
            "area": [[ox, ox + side], [oy, oy + side]], "waypoints": 20,
            "constraints": {"ceiling": 1200.0, "min_clearance": 50.0, "max_climb_deg": climb,
                            "min_turn_radius": float(rng.uniform(0.0, 0.05) * side)},
            "threat": threats, "terrain": {"kind": "raster", "source": "matplotlib:jacksboro"}}


def terrain3d(size: int, half: str = "all") -> list[dict[str, Any]]:
    """The first ``size`` valid maps of the widened 3D family of one half ("tune": even
    indices, "held-out": odd, "all"); maps whose start or goal the ground would bury are
    skipped."""
    from uavplan.errors import UserError
    from uavplan.model.scenario_file import parse_scenario

    out, index = [], {"tune": 0, "held-out": 1, "all": 0}[half]
    step = 1 if half == "all" else 2
    while len(out) < size:
        spec = terrain3d_map(index)
        index += step
        try:
            parse_scenario(spec, source=f"<generated {spec['name']}>")
        except UserError:
            continue
        out.append(spec)
    return out
