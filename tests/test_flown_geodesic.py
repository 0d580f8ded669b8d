"""The flown path takes the seed stage's geodesic when it is the better route, through the
command line: beside the 60 zones of bench/scale.py's national case (seed 0) the search's
20-waypoint polyline ends in a homotopy class whose taut path is 4 % longer than the shortest
path; the flown path must be within 1.01 × of it (shapely's independent graph) and clear."""

from __future__ import annotations

import json
from pathlib import Path

from helpers import run_cli

from bench.scale import CASES, exact_length, national_zones, write_rings


def near_zones_case(folder: Path) -> Path:
    """The national case's near zones only (the generator draws them first, so the far ones
    left out change none of them) as GeoJSON, and its WGS84 scenario."""
    spec = CASES["national"]
    rings, start, goal = national_zones(0, 0, spec["vertices"], spec["near"],
                                        spec["length_km"])
    return write_rings(folder, "near", rings, start, goal)


def test_the_flown_path_is_the_geodesic_when_the_polyline_class_is_longer(tmp_path) -> None:
    """Exit 0, feasible, clear of every (grown) zone and inside the area, and no longer than
    1.01 × the shortest path (before, 1.040 ×: the polyline's class was flown)."""
    path = near_zones_case(tmp_path)
    out = tmp_path / "out"
    proc = run_cli("plan", path, "--out", out)
    assert proc.returncode == 0, proc.stderr[-800:]
    plan = json.loads((out / "plan.json").read_text(encoding="utf-8"))
    assert plan["stages"][0]["note"].startswith("4 routes: geodesic")
    best, clear = exact_length(plan, path)
    assert plan["feasible"] and clear and best is not None
    assert plan["flown"]["path_length"] <= 1.01 * best
