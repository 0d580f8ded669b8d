"""Files in and out: path CSV files (header x,y or x,y,z; one waypoint per row) and atomic writes."""

from __future__ import annotations

import csv
import math
import os
import secrets
from pathlib import Path

import numpy as np

from .errors import UserError
from .model.scenario import Scenario


def read_path_csv(path: str | Path, scenario: Scenario) -> np.ndarray:
    """A path (P, dim) from a CSV whose first row is the scenario's start and last its goal."""
    path = Path(path)
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"{path}: cannot read path file: {exc}") from None
    expected = ["x", "y", "z"][: scenario.dim]
    if not rows:
        raise UserError(f"{path}: empty file (expected a header {','.join(expected)})")
    header = [c.strip().lower() for c in rows[0]]
    if header != expected:
        raise UserError(f"{path}: header: expected '{','.join(expected)}' for the"
                        f" {scenario.dim}D scenario {scenario.name}, got '{','.join(header)}'")
    points = []
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != scenario.dim:
            raise UserError(f"{path}: row {line}: expected {scenario.dim} values, got {len(row)}")
        try:
            values = [float(c) for c in row]
        except ValueError:
            raise UserError(f"{path}: row {line}: not a number: {','.join(row)}") from None
        if not all(math.isfinite(v) for v in values):
            raise UserError(f"{path}: row {line}: values must be finite")
        points.append(values)
    if len(points) < 2:
        raise UserError(f"{path}: needs at least 2 rows (start and goal), got {len(points)}")
    pts = np.array(points)
    scale = max(1.0, float(np.max(np.abs(pts))))
    for name, row, want in (("first row", pts[0], scenario.start), ("last row", pts[-1],
                                                                     scenario.goal)):
        if np.max(np.abs(row - np.array(want))) > 1e-6 * scale:
            label = "start" if name == "first row" else "goal"
            raise UserError(f"{path}: {name}: must be the scenario's {label}"
                            f" {tuple(want)}, got {tuple(float(v) for v in row)}")
    return pts


def path_csv_text(points: np.ndarray) -> str:
    """CSV text of a path in the format read_path_csv reads."""
    dim = points.shape[1]
    lines = [",".join(["x", "y", "z"][:dim])]
    lines += [",".join(repr(float(v)) for v in p) for p in points]
    return "\n".join(lines) + "\n"


def write_atomic(path: str | Path, data: str | bytes) -> None:
    """Write a file so that readers see the old or the new content, never a partial one.

    The temporary file is created with mode 0o666, so the process umask gives it the usual
    permissions (the umask is never changed).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = data if isinstance(data, bytes) else data.encode("utf-8")
    tmp = path.parent / f".{path.name}.{secrets.token_hex(6)}.tmp"
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(payload)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
