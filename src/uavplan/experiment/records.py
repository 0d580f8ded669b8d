"""RunRecord: the one typed shape of a finished campaign run, shared by the store, runs.csv,
the figures and the report. Its fields define the runs.csv columns and the store's table."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np


def _column(kind: str, csv: bool = True) -> Any:
    """Field metadata: SQL type, and whether the field is a runs.csv column."""
    return field(metadata={"sql": kind, "csv": csv})


@dataclass(frozen=True, eq=False)
class RunRecord:
    """One run of one algorithm from one seed: final figures, best-so-far history and path."""

    algorithm: str = _column("TEXT NOT NULL")
    seed: int = _column("INTEGER NOT NULL")
    feasible: bool = _column("INTEGER NOT NULL")
    total: float = _column("REAL")  # the flight cost J of Eq. (1)
    length: float = _column("REAL")
    threat: float = _column("REAL")
    fuel: float = _column("REAL")
    path_length: float = _column("REAL")
    evaluations: int = _column("INTEGER")
    time_s: float = _column("REAL")  # wall seconds of the whole pipeline
    cpu_s: float = _column("REAL")  # CPU seconds of the whole pipeline
    time_to_1pct_s: float | None = _column("REAL")  # CPU s until J + ρ·V ≤ 1.01 × reference
    time_to_01pct_s: float | None = _column("REAL")  # ... ≤ 1.001 × reference (None: never)
    flown_length: float = _column("REAL")  # length of the flown path
    flown_feasible: bool = _column("INTEGER")
    success: bool | None = _column("INTEGER")
    objective: float = _column("REAL", csv=False)  # J + ρ·V, what the optimizer minimised
    history: np.ndarray = _column("TEXT NOT NULL", csv=False)  # best-so-far J + ρ·V per batch
    path: np.ndarray = _column("TEXT NOT NULL", csv=False)  # (D+2, dim)

    def with_success(self, success: bool | None) -> RunRecord:
        """A copy with the success flag set (it depends on the scenario's reference cost)."""
        return replace(self, success=success)

    def row(self) -> tuple[Any, ...]:
        """The values in STORE_COLUMNS order, as the store keeps them."""
        out = []
        for name in STORE_COLUMNS:
            value = getattr(self, name)
            if name in JSON_COLUMNS:
                value = json.dumps(np.asarray(value, dtype=float).tolist())
            elif isinstance(value, np.generic):
                value = value.item()
            out.append(value)
        return tuple(out)

    @classmethod
    def from_row(cls, row: dict[str, Any]) -> RunRecord:
        """A record from a store row (column name → value)."""
        values = dict(row)
        values["feasible"] = bool(values["feasible"])
        values["flown_feasible"] = bool(values["flown_feasible"])
        values["success"] = None if values["success"] is None else bool(values["success"])
        for name in JSON_COLUMNS:
            values[name] = np.asarray(json.loads(values[name]), dtype=float)
        return cls(**{k: values[k] for k in STORE_COLUMNS})

    def csv_cells(self) -> list[str]:
        """The runs.csv cells of this record: floats at full precision, booleans as words."""
        return [_cell(getattr(self, name)) for name in RUN_COLUMNS]


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool | np.bool_):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ""
    return str(value)


#: Columns of the store's runs table, in order, and those of runs.csv (a subset).
STORE_COLUMNS = tuple(f.name for f in fields(RunRecord))
RUN_COLUMNS = tuple(f.name for f in fields(RunRecord) if f.metadata["csv"])
JSON_COLUMNS = ("history", "path")


def create_table_sql() -> str:
    """The store's runs table, one column per RunRecord field, one row per (algorithm, seed)."""
    cols = ", ".join(f"{f.name} {f.metadata['sql']}" for f in fields(RunRecord))
    return f"CREATE TABLE IF NOT EXISTS runs ({cols}, UNIQUE(algorithm, seed));"


def runs_csv(records: list[RunRecord]) -> str:
    """runs.csv text: one row per run, the pinned columns, floats at full precision."""
    lines = [",".join(RUN_COLUMNS)] + [",".join(r.csv_cells()) for r in records]
    return "\n".join(lines) + "\n"


def by_algorithm(records: list[RunRecord], algorithms: tuple[str, ...]
                 ) -> dict[str, list[RunRecord]]:
    """Records grouped per algorithm, in the given order, algorithms without runs left out."""
    groups = {a: [r for r in records if r.algorithm == a] for a in algorithms}
    return {a: rs for a, rs in groups.items() if rs}


def median_run(runs: list[RunRecord]) -> RunRecord:
    """The run with the (lower) median final J + ρ·V: the representative one to draw."""
    order = np.argsort([r.objective for r in runs], kind="mergesort")
    return runs[int(order[(len(runs) - 1) // 2])]


def padded_histories(runs: list[RunRecord]) -> np.ndarray:
    """Best-so-far histories as one array (runs, batches), short ones padded by their end."""
    length = max(len(r.history) for r in runs)
    return np.array([np.concatenate([r.history, np.full(length - len(r.history), r.history[-1])])
                     for r in runs], dtype=float)
