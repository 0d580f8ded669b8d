"""Paths as CSV: the rows `plan` writes (path.csv, smoothed.csv) and `evaluate` reads back,
checked against the scenario they belong to."""

from __future__ import annotations

import csv
import io
from array import array
from pathlib import Path

import numpy as np

from ..errors import UserError
from ..files import read_text_file
from ..limits import MAX_COORDINATE, MAX_CSV_BYTES, MAX_PATH_POINTS
from ..terrain.wgs84 import local_to_geodetic
from .scenario import Scenario


def read_path_csv(path: str | Path, scenario: Scenario) -> np.ndarray:
    """A path (P, dim) from a CSV whose first row is the scenario's start and last its goal
    (UTF-8, a byte-order mark allowed; at most MAX_PATH_POINTS rows of coordinates within
    ±MAX_COORDINATE)."""
    path = Path(path)
    text = read_text_file(path, "path file", MAX_CSV_BYTES, encoding="utf-8-sig")
    expected = ["x", "y", "z"][: scenario.dim]
    geographic = [*expected, "lat", "lon"]  # path_csv_text's columns with an origin
    values = array("d")  # 8 bytes a coordinate, whatever the row count
    lines = array("q")  # the file line of each row, for messages
    header = None
    width = scenario.dim
    try:
        for line, row in enumerate(csv.reader(io.StringIO(text, newline="")), start=1):
            if not row or not any(c.strip() for c in row):
                continue
            if header is None:
                header = [c.strip().lower() for c in row]
                timed = header[-1:] == ["t"]  # a column of times: not read
                names = header[:-1] if timed else header
                if names in (expected, geographic):  # with lat, lon: the local x, y are read
                    width = len(names) + timed
                    continue
                shown = ",".join(header)
                raise UserError(f"{path}: header: expected '{','.join(expected)}' for the"
                                f" {scenario.dim}D scenario {scenario.name}, got"
                                f" '{shown[:80]}{'...' if len(shown) > 80 else ''}'")
            if len(row) != width:
                raise UserError(f"{path}: row {line}: expected {width} values, got"
                                f" {len(row)}")
            row = row[:scenario.dim]
            if len(values) >= MAX_PATH_POINTS * scenario.dim:
                raise UserError(f"{path}: more than {MAX_PATH_POINTS} rows (the limit of path"
                                f" points)")
            try:
                values.extend([float(c) for c in row])
                lines.append(line)
            except ValueError:
                raise UserError(f"{path}: row {line}: not a number:"
                                f" {','.join(row)[:80]}") from None
    except csv.Error as exc:
        raise UserError(f"{path}: malformed CSV: {exc}") from None
    if header is None:
        raise UserError(f"{path}: empty file (expected a header {','.join(expected)})")
    points = np.frombuffer(values, dtype=float).reshape(-1, scenario.dim).copy()
    bad = ~(np.abs(points) <= MAX_COORDINATE).all(axis=1)  # also catches NaN
    if bad.any():
        raise UserError(f"{path}: row {lines[int(np.argmax(bad))]}: values must be finite and"
                        f" within ±{MAX_COORDINATE:g} m")
    if len(points) < 2:
        raise UserError(f"{path}: needs at least 2 rows (start and goal), got {len(points)}")
    scale = max(1.0, float(np.max(np.abs(points))))
    for name, row, want in (("first row", points[0], scenario.start),
                            ("last row", points[-1], scenario.goal)):
        if np.max(np.abs(row - np.array(want))) > 1e-6 * scale:
            label = "start" if name == "first row" else "goal"
            raise UserError(f"{path}: {name}: must be the scenario's {label}"
                            f" {tuple(want)}, got {tuple(float(v) for v in row)}")
    return points


def path_csv_text(points: np.ndarray, origin: tuple[float, float] | None = None,
                  times: np.ndarray | None = None) -> str:
    """CSV text of a path in the format read_path_csv reads: x, y[, z] in metres, with a
    WGS84 origin also lat, lon (degrees) of each point, and with ``times`` a column t (seconds
    after departure)."""
    dim = points.shape[1]
    columns = [np.asarray(points, dtype=float)]
    header = ["x", "y", "z"][:dim]
    if origin is not None:
        lat, lon, _ = local_to_geodetic(points[:, 0], points[:, 1], np.zeros(len(points)),
                                        origin)
        columns.append(np.column_stack([lat, lon]))
        header += ["lat", "lon"]
    if times is not None:
        columns.append(np.asarray(times, dtype=float)[:, None])
        header.append("t")
    rows = np.hstack(columns)
    if not np.isfinite(rows).all():
        raise UserError("path CSV: a coordinate is not finite; nothing written")
    lines = [",".join(header)] + [",".join(repr(float(v)) for v in p) for p in rows]
    return "\n".join(lines) + "\n"
