"""Campaigns: many runs of several algorithms on one scenario, stored as they finish, resumable.

Run r of every algorithm uses seed ``seed + r``; a run's result depends only on (scenario,
algorithm, seed, population, iterations, waypoints), never on the executor that ran it. Every
finished run is committed at once to the store (:mod:`.store`), so an interrupted campaign
resumes where it stopped. Executors: in-process, local processes or Dask (:mod:`.executors`).
"""

from __future__ import annotations

import functools
import hashlib
from collections.abc import Callable, Iterable, Iterator
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from ..airspace.buffer import MAX_ZONE_MARGIN
from ..errors import UserError
from ..limits import MAX_ITERATIONS, MAX_POPULATION, MAX_RUNS, MAX_SEED, MAX_WAYPOINTS
from ..model.reachability import check_reachable
from ..model.scenario import Scenario
from ..model.scenario_file import parse_scenario_text, scenario_text, with_zone_margin
from ..optimize import DEFAULT_ITERATIONS, DEFAULT_POPULATION
from ..planning.stages import parse_method
from ..version import __version__
from .executors import run_dask, run_pool, run_serial
from .records import RunRecord
from .store import STORE_NAME, Store, open_store

#: A run is a success when feasible and J ≤ SUCCESS_FACTOR × the scenario's reference_cost.
SUCCESS_FACTOR = 1.01
#: The algorithms `compare` runs when none are named.
DEFAULT_ALGORITHMS = ("ba", "deba", "cpfiba")


@dataclass(frozen=True)
class RunTask:
    """Everything a worker needs for one run (plain data, cheap to pickle to any executor)."""

    scenario_text: str
    scenario_file: str
    algorithm: str
    seed: int
    population: int
    iterations: int
    waypoints: int
    zone_margin: float | None = None


@functools.lru_cache(maxsize=4)
def _parse(text: str, file: str, zone_margin: float | None = None) -> Scenario:
    """The scenario of a stored file text, with the campaign's --zone-margin when it had one
    (cached per worker process)."""
    scn = parse_scenario_text(text, file)
    return scn if zone_margin is None else with_zone_margin(scn, zone_margin)


def execute_run(task: RunTask) -> RunRecord:
    """Run one (algorithm, seed) and return its record."""
    from ..planning.planner import plan

    scenario = _parse(task.scenario_text, task.scenario_file, task.zone_margin)
    method = parse_method(task.algorithm)
    result = plan(scenario, algorithm=task.algorithm, seed=task.seed, population=task.population,
                  iterations=task.iterations, waypoints=task.waypoints, stages=method.stages,
                  smooth=method.stages.polish)
    ev = result.evaluation
    targets = result.time_to_target()
    flown = result.flown
    return RunRecord(
        algorithm=task.algorithm, seed=task.seed, feasible=result.polyline_feasible,
        total=float(ev.total[0]), length=float(ev.length[0]), threat=float(ev.threat[0]),
        fuel=float(ev.fuel[0]), path_length=float(ev.path_length[0]),
        evaluations=result.evaluations, time_s=float(result.time_s), cpu_s=float(result.cpu_s),
        time_to_1pct_s=targets["1%"], time_to_01pct_s=targets["0.1%"],
        flown_length=float(flown.evaluation.length[0]) if flown else float(ev.length[0]),
        flown_feasible=flown.feasible if flown else result.polyline_feasible, success=None,
        objective=float(ev.objective[0]), history=result.history, path=result.path)


@dataclass(frozen=True)
class Campaign:
    """The settings of a campaign and the scenario file they refer to."""

    scenario_text: str
    scenario_file: str
    algorithms: tuple[str, ...]
    runs: int
    seed: int
    population: int
    iterations: int
    waypoints: int
    version: str = __version__
    code_hash: str = ""
    zone_margin: float | None = None  # --zone-margin (None: the scenario's own)

    @property
    def scenario_hash(self) -> str:
        """SHA-256 of the scenario file's text (any edit, even a comment, is a new scenario)."""
        return hashlib.sha256(self.scenario_text.encode("utf-8")).hexdigest()

    @property
    def scenario(self) -> Scenario:
        """The parsed scenario."""
        return _parse(self.scenario_text, self.scenario_file, self.zone_margin)

    def settings(self) -> dict[str, Any]:
        """The settings recorded in the store (JSON-friendly)."""
        d = asdict(self)
        d["algorithms"] = list(self.algorithms)
        d["scenario_hash"] = self.scenario_hash
        d["scenario_name"] = self.scenario.name
        return d

    @classmethod
    def from_settings(cls, d: dict[str, Any]) -> Campaign:
        """Rebuild a campaign from the settings a store holds, checked (ValueError naming the
        first bad setting): texts are strings, counts integers in their limits, labels
        registered, and the scenario text a valid scenario."""
        def text(key: str) -> str:
            if not isinstance(d.get(key), str):
                raise ValueError(f"{key}: missing or not a string")
            return d[key]

        def count(key: str, lo: int, hi: int) -> int:
            value = d.get(key)
            if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
                raise ValueError(f"{key}: must be an integer in [{lo}, {hi}], got"
                                 f" {str(value)[:40]}")
            return value

        def margin(value: Any) -> float | None:
            if value is not None and (isinstance(value, bool) or not isinstance(
                    value, int | float) or not 0.0 <= value <= MAX_ZONE_MARGIN):
                raise ValueError(f"zone_margin: must be null or a number in"
                                 f" [0, {MAX_ZONE_MARGIN:g}], got {str(value)[:40]}")
            return None if value is None else float(value)

        algorithms = d.get("algorithms")
        if not isinstance(algorithms, list) or not algorithms or not all(
                isinstance(a, str) for a in algorithms):
            raise ValueError("algorithms: must be a non-empty list of labels")
        for label in algorithms:
            try:
                parse_method(label)
            except UserError as exc:
                raise ValueError(f"algorithms: {exc}") from None
        runs = count("runs", 1, MAX_RUNS)
        campaign = cls(text("scenario_text"), text("scenario_file"), tuple(algorithms), runs,
                       count("seed", 0, MAX_SEED - (runs - 1)),
                       count("population", 2, MAX_POPULATION),
                       count("iterations", 1, MAX_ITERATIONS),
                       count("waypoints", 1, MAX_WAYPOINTS), text("version"),
                       str(d.get("code_hash", "")), margin(d.get("zone_margin")))
        try:
            _parse(campaign.scenario_text, campaign.scenario_file, campaign.zone_margin)
        except UserError as exc:
            raise ValueError(f"scenario_text: {exc}") from None
        return campaign

    def seeds(self) -> range:
        """The seeds of this campaign: seed, seed + 1, ..., seed + runs − 1."""
        return range(self.seed, self.seed + self.runs)

    def tasks(self) -> Iterator[RunTask]:
        """All runs, seed-major so that partial results cover every algorithm evenly, made one
        at a time (a campaign of a million runs holds none of them in memory)."""
        for s in self.seeds():
            for a in self.algorithms:
                yield RunTask(self.scenario_text, self.scenario_file, a, s, self.population,
                              self.iterations, self.waypoints, self.zone_margin)

    def success(self, record: RunRecord) -> bool | None:
        """Feasible and J ≤ 1.01 × reference_cost; None when the scenario has no reference."""
        ref = self.scenario.reference_cost
        if ref is None:
            return None
        return bool(record.feasible) and record.total <= SUCCESS_FACTOR * ref


def make_campaign(scenario: str | Path, algorithms: Iterable[str] = DEFAULT_ALGORITHMS,
                  runs: int = 30, seed: int = 0, population: int = DEFAULT_POPULATION,
                  iterations: int = DEFAULT_ITERATIONS, waypoints: int | None = None,
                  zone_margin: float | None = None) -> Campaign:
    """Load and validate the scenario and the settings of a campaign (``zone_margin``: the
    scenario's constraints.zone_margin overridden)."""
    text, path = scenario_text(scenario)
    scn = _parse(text, str(path), zone_margin)
    labels = []
    for given in algorithms:
        if not given.strip():
            continue
        try:
            method = parse_method(given)
            method.search.algorithm.make(population, method.search.variant.name)  # fail now
        except UserError as exc:
            raise UserError(f"--algorithms: {exc}") from None
        labels.append(method.label)
    if not labels:
        raise UserError("--algorithms: give at least one algorithm")
    if len(set(labels)) != len(labels):
        raise UserError("--algorithms: an algorithm is listed twice")
    if not 1 <= runs <= MAX_RUNS:
        raise UserError(f"--runs: must be in [1, {MAX_RUNS}], got {runs}")
    if not 0 <= seed <= MAX_SEED - (runs - 1):
        raise UserError(f"--seed: the seeds {seed}..{seed + runs - 1} of the runs must lie in"
                        f" [0, {MAX_SEED}]")
    check_reachable(scn)
    return Campaign(text, scn.source, tuple(labels), runs, seed, population, iterations,
                    waypoints if waypoints is not None else scn.waypoints,
                    code_hash=source_hash(), zone_margin=zone_margin)


@functools.lru_cache(maxsize=1)
def source_hash() -> str:
    """SHA-256 over the package's Python sources: which code made a run, finer than the version."""
    digest = hashlib.sha256()
    root = Path(__file__).resolve().parent.parent
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


OnResult = Callable[[RunRecord, int, int], None]


def run_campaign(campaign: Campaign, out_dir: str | Path, workers: int = 1,
                 dask: str | None = None, force: bool = False,
                 on_result: OnResult | None = None) -> list[RunRecord]:
    """Run the missing runs of a campaign, committing each as it finishes; return all records.

    dask: None for local execution, "" for an embedded LocalCluster, else a scheduler address.
    on_result(record, done, total) is called in this process after each commit.
    """
    store = open_store(Path(out_dir), campaign.settings(), force)
    try:
        seeds, algorithms = campaign.seeds(), set(campaign.algorithms)
        done = {(a, s) for a, s in store.done() if a in algorithms and s in seeds}
        todo = (t for t in campaign.tasks() if (t.algorithm, t.seed) not in done)
        total = campaign.runs * len(campaign.algorithms)
        count = len(done)

        def commit(record: RunRecord) -> None:
            nonlocal count
            record = record.with_success(campaign.success(record))
            if store.add(record):
                count += 1
            if on_result is not None:
                on_result(record, count, total)

        if count < total:
            if dask is not None:
                run_dask(todo, execute_run, dask, workers, commit)
            elif workers > 1:
                run_pool(todo, execute_run, workers, commit)
            else:
                run_serial(todo, execute_run, commit)
        return campaign_records(store, campaign)
    finally:
        store.close()


def campaign_records(store: Store, campaign: Campaign) -> list[RunRecord]:
    """The stored runs belonging to this campaign's algorithms and seeds, in a stable order."""
    seeds = set(campaign.seeds())
    order = {a: i for i, a in enumerate(campaign.algorithms)}
    recs = [r for r in store.records() if r.algorithm in order and r.seed in seeds]
    return sorted(recs, key=lambda r: (order[r.algorithm], r.seed))


def load_campaign(out_dir: str | Path) -> tuple[Campaign, list[RunRecord]]:
    """The campaign and its records from an existing store (for --report-only and reports)."""
    path = Path(out_dir) / STORE_NAME
    if not path.exists():
        raise UserError(f"{path}: no campaign store here (run `uavplan compare SCENARIO --out"
                        f" {out_dir}` first)")
    store = Store(path)
    try:
        settings = store.settings()
        if settings is None:
            raise UserError(f"{path}: the store holds no campaign settings")
        try:
            campaign = Campaign.from_settings(settings)
        except ValueError as exc:
            raise UserError(f"{path}: the stored settings are corrupted: {exc}") from None
        return campaign, campaign_records(store, campaign)
    finally:
        store.close()
