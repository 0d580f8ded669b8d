"""RunRecord (the typed run a campaign stores and every output reads) and the SQLite store."""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pytest

from uavplan.errors import UserError
from uavplan.experiment.campaign import Campaign, execute_run, make_campaign
from uavplan.experiment.records import (
    RUN_COLUMNS,
    STORE_COLUMNS,
    RunRecord,
    runs_csv,
)
from uavplan.experiment.store import STORE_NAME, CodeChangedWarning, Store, open_store
from uavplan.planning.planner import plan
from uavplan.planning.stages import Stages


@pytest.fixture(scope="module")
def campaign() -> Campaign:
    return make_campaign("paper-2d", ["ba", "cpfiba:paper"], runs=2, population=10, iterations=2)


@pytest.fixture(scope="module")
def record(campaign: Campaign) -> RunRecord:
    return execute_run(list(campaign.tasks())[1])


def test_a_task_runs_to_the_record_of_the_same_plan(campaign: Campaign, record: RunRecord) -> None:
    task = list(campaign.tasks())[1]
    assert (task.algorithm, task.seed) == ("cpfiba:paper", 0)  # seed-major order
    single = plan("paper-2d", algorithm="cpfiba:paper", seed=0, population=10, iterations=2,
                  smooth=False, stages=Stages())  # a bare label in a campaign: the bare search
    assert record.algorithm == "cpfiba:paper" and record.seed == 0
    assert record.total == float(single.evaluation.total[0])
    assert record.objective == float(single.evaluation.objective[0])
    assert record.evaluations == single.evaluations == 30 and record.success is None
    np.testing.assert_array_equal(record.path, single.path)
    np.testing.assert_array_equal(record.history, single.history)
    assert record.feasible is single.polyline_feasible  # the polyline's, as in the paper
    assert record.flown_feasible is single.feasible
    assert record.flown_length == float(single.flown.evaluation.length[0]) == record.length
    assert record.cpu_s >= 0 and record.time_s >= 0
    # J + ρ·V of this tiny run stays above 1.01 × the reference: never reached
    assert record.objective > 1.01 * campaign.scenario.reference_cost
    assert record.time_to_1pct_s is None and record.time_to_01pct_s is None


def test_records_are_frozen_with_typed_fields(record: RunRecord) -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        record.total = 0.0  # type: ignore[misc]
    assert isinstance(record.feasible, bool) and isinstance(record.evaluations, int)
    flagged = record.with_success(True)
    assert flagged.success is True and record.success is None and flagged.total == record.total
    with pytest.raises(TypeError):
        record["total"]  # type: ignore[index]  # attributes, not dict keys


def test_columns_follow_the_fields() -> None:
    names = tuple(f.name for f in dataclasses.fields(RunRecord))
    assert STORE_COLUMNS == names
    assert RUN_COLUMNS == ("algorithm", "seed", "feasible", "total", "length", "threat", "fuel",
                           "path_length", "evaluations", "time_s", "cpu_s", "time_to_1pct_s",
                           "time_to_01pct_s", "flown_length", "flown_feasible", "success")
    assert set(STORE_COLUMNS) - set(RUN_COLUMNS) == {"objective", "history", "path"}


def test_runs_csv_keeps_full_precision(record: RunRecord) -> None:
    header, row = runs_csv([record.with_success(False)]).splitlines()
    assert header == ",".join(RUN_COLUMNS)
    cells = dict(zip(RUN_COLUMNS, row.split(","), strict=True))
    assert float(cells["total"]) == record.total and cells["total"] == repr(record.total)
    assert cells["feasible"] == ("true" if record.feasible else "false")
    assert cells["success"] == "false" and cells["algorithm"] == "cpfiba:paper"
    assert runs_csv([record]).splitlines()[1].endswith(",")  # unknown success: empty cell


def test_store_round_trip(tmp_path: Path, record: RunRecord) -> None:
    store = Store(tmp_path / STORE_NAME)
    try:
        assert store.settings() is None and store.done() == set()
        assert store.add(record) is True
        assert store.add(record) is False  # UNIQUE(algorithm, seed): never twice
        (back,) = store.records()
        assert store.done() == {("cpfiba:paper", 0)}
    finally:
        store.close()
    for name in STORE_COLUMNS:
        mine, theirs = getattr(record, name), getattr(back, name)
        if isinstance(mine, np.ndarray):
            np.testing.assert_array_equal(theirs, mine)
        else:
            assert theirs == mine and type(theirs) is type(mine), name


def test_open_store_checks_the_settings(tmp_path: Path, campaign: Campaign) -> None:
    settings = campaign.settings()
    open_store(tmp_path, settings, force=False).close()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        open_store(tmp_path, settings, force=False).close()  # same settings: silent
    with pytest.warns(CodeChangedWarning, match="sources changed"):
        open_store(tmp_path, {**settings, "code_hash": "f" * 64}, force=False).close()
    other = {**settings, "iterations": 5}
    with pytest.raises(UserError, match=r"iterations 2 \(now 5\).*--force"):
        open_store(tmp_path, other, force=False)
    open_store(tmp_path, other, force=True).close()
    assert (tmp_path / f"{STORE_NAME}.old").exists()
    store = Store(tmp_path / STORE_NAME)
    assert store.settings()["iterations"] == 5
    store.close()
