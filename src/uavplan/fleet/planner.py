"""plan_fleet(): many flights in one airspace, each planned against the 4D intents of those
planned before it (ASTM F3548-21 strategic coordination), moved within its departure window
when it cannot fit, and checked afterwards by an independent separation test.

    flights in priority order (higher first, ties by earliest departure, then file order)
      → per flight: the airspace scenario re-read with its endpoints, vehicle and departure,
        plus the intents of the earlier flights it may meet (space-time boxes)
      → plan(); when infeasible, later departures within its window
      → its folder DIR/NAME/ (plan.json, path.csv, intent.json), committed as it completes
      → the fleet's pairwise separation (model/separation.py) and summary

Resumable: a flight whose folder holds a plan.json made from the same inputs (its key: the
flight, the airspace file, the seed, and the keys of the flights it was planned against) is
read back, not replanned. Parallel: flights of any priority level whose space-time boxes meet
no earlier unfinished flight's are planned at the same time (local processes or Dask, through the
experiment layer's executors), with the same inputs as in a serial run, hence the same plans.
"""

from __future__ import annotations

import hashlib
import json
import math
import multiprocessing
import tomllib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import UserError
from ..files import ensure_dir, write_atomic
from ..model.path_csv import path_csv_text
from ..model.scenario import Scenario
from ..model.scenario_file import parse_scenario, scenario_text
from ..model.schedule import path_profile
from ..model.separation import PairSeparation, Trajectory, fleet_separation, pair_separation
from ..planning.planfile import read_plan
from ..planning.planner import Plan, plan
from ..terrain.wgs84 import geodetic_to_local, local_to_geodetic
from .file import Fleet, FleetFlight

#: Later departures tried within a window: this many steps from earliest to latest.
WINDOW_STEPS = 8
#: A flight's potential box: it lasts at most this many times its straight-line flight time
#: and flies at most this many times the straight line (assumed before planning; an earlier
#: flight that flew beyond its box sends a later one planned beside it back to be planned
#: again, in order, so serial and parallel agree; a flight that flew beyond its own box near
#: an earlier flight it was not given is planned again with it).
DURATION_FACTOR = 4.0
KEY_FILE = "fleet-key.txt"
#: A planned flight's intent: at most this many Volume4Ds, each widened by this many seconds.
INTENT_VOLUMES = 40
INTENT_TIME_BUFFER = 1.0
#: Metres added to every side of a box: the flights' local frames may differ slightly.
FRAME_PAD_M = 10.0
#: A space-time box: (t0, t1, x0, x1, y0, y1), seconds on the scenario's clock and metres in
#: the fleet's common frame.
Box = tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class FlightTask:
    """Everything one flight's plan depends on, as plain data (it travels to worker processes):
    its scenario mapping (file names absolute; endpoints, vehicle and the earlier flights'
    intents set), the departures to try, its folder, its seed and its key."""

    name: str
    data: dict[str, Any]
    departures: tuple[Any, ...]
    folder: str
    seed: int
    solo: bool
    key: str


@dataclass(frozen=True, eq=False)
class FlightResult:
    """One flight's outcome: its plan (the last one tried when none fits), the departure it got
    and its delay (seconds after its earliest), the departures tried, its length planned alone,
    and for an unplannable flight the earlier flights its best plan conflicts with."""

    name: str
    plan: Plan
    departure: Any
    delay_s: float
    tried: int
    solo: Trajectory | None = None  # its plan alone at its earliest departure (None: not made)
    solo_length: float | None = None
    conflicts_with: tuple[str, ...] = ()
    reused: bool = False
    cpu_s: float | None = None  # CPU seconds its fleet plans took (every departure tried)

    @property
    def planned(self) -> bool:
        """Whether a feasible plan was found within the departure window."""
        return self.plan.feasible

    @property
    def length(self) -> float:
        """The flown length of its plan."""
        return float(self.plan.flown.evaluation.length[0]) if self.plan.flown is not None \
            else float(self.plan.smoothed.length)


@dataclass(frozen=True, eq=False)
class FleetResult:
    """Every flight's result (in planning order) and the pairwise separation of the planned
    ones, recomputed from their trajectories."""

    fleet: Fleet
    flights: tuple[FlightResult, ...]
    pairs: tuple[PairSeparation, ...] = field(default_factory=tuple)

    @property
    def conflicts(self) -> int:
        """Pairs of planned flights that lose separation."""
        return sum(p.conflict for p in self.pairs)


def flight_order(fleet: Fleet) -> list[FleetFlight]:
    """Higher priority first; ties by earliest departure, then by the file's order."""
    def key(item: tuple[int, FleetFlight]) -> tuple[float, float, int]:
        i, f = item
        return (-f.priority, _seconds(f.earliest) if f.earliest is not None else -math.inf, i)

    return [f for _, f in sorted(enumerate(fleet.flights), key=key)]


def plan_fleet(fleet: Fleet, out_dir: str | Path | None = None, seed: int = 0,
               workers: int = 1, on_flight: Callable[[FlightResult], Any] | None = None,
               solo: bool = True, dask: str | None = None) -> FleetResult:
    """Plan every flight of the fleet (see the module docstring). Each flight's folder is
    written under ``out_dir`` (a temporary folder without one) as it completes and reused on a
    rerun with the same inputs. ``solo``: also plan each flight alone, for its delay and length
    against the fleet plan. ``workers`` local processes, or ``dask``: a scheduler's address
    ("" an embedded LocalCluster of ``workers`` processes, at least 2) whose workers see the
    same files; the plans are the same with every executor."""
    from ..experiment.executors import run_dask, run_pool, run_serial

    text, path = scenario_text(fleet.scenario)
    base = _absolute_files(tomllib.loads(text), Path(path).parent)
    scratch = None
    if out_dir is None:
        import tempfile

        scratch = tempfile.TemporaryDirectory(prefix="uavplan-fleet-")
        root = Path(scratch.name)
    else:
        root = ensure_dir(out_dir).resolve()  # the intents are named from other folders
    try:
        for flight in fleet.flights:  # every flight's own input first: bad input plans nothing
            problem = flight_problem(fleet, flight, base)
            if problem:
                raise UserError(problem)
        schedule = _Schedule(fleet, base, root, seed, solo, on_flight)
        if dask is not None:
            run_dask(schedule.tasks(), run_flight, dask, workers, schedule.commit,
                     name=lambda task: f"flight-{task.name}")
        elif workers > 1:  # forked where possible: a script read from stdin, or without a
            # main guard, can use workers (spawned workers import the caller's main module)
            run_pool(schedule.tasks(), run_flight, workers, schedule.commit,
                     "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn")
        else:
            run_serial(schedule.tasks(), run_flight, schedule.commit)
        results = tuple(schedule.done[f.name] for f in schedule.order)
        trajectories = [trajectory(r.plan, r.name) for r in results if r.planned]
        return FleetResult(fleet, results, tuple(fleet_separation(trajectories,
                                                                  *fleet.separation)))
    finally:
        if scratch is not None:
            scratch.cleanup()


class _Schedule:
    """The flights' tasks in planning order, each handed out as soon as a serial run's inputs
    for it are known: when every earlier unfinished flight's potential space-time box misses
    its own. Outcomes are committed to their folders as they arrive and accepted in order; a
    flight whose earlier flights turned out to reach its box, or whose planned trajectory left
    its potential box and meets an earlier flight it was not given, is planned again with them."""

    def __init__(self, fleet: Fleet, base: dict[str, Any], root: Path, seed: int, solo: bool,
                 on_flight: Callable[[FlightResult], Any] | None) -> None:
        self.fleet, self.base, self.root, self.seed, self.solo = fleet, base, root, seed, solo
        self.on_flight = on_flight
        self.order = flight_order(fleet)
        self.potential = {f.name: _potential_box(f, fleet, base) for f in self.order}
        self.origin = _common_origin(fleet, base)
        self.done: dict[str, FlightResult] = {}
        self.boxes: dict[str, Box] = {}
        self.keys: dict[str, str] = {}
        #: earlier flights a flight is given beyond those its potential box meets (its planned
        #: trajectory reached them)
        self.extra: dict[str, frozenset[str]] = {}
        self.running: dict[str, FlightTask] = {}  # handed out, no outcome yet
        self.finished: dict[str, FlightTask] = {}  # in its folder, not yet accepted
        self.written: dict[str, Plan] = {}  # the plans this run wrote, until accepted

    def tasks(self) -> Iterator[FlightTask | None]:
        """The next task to plan, or None while none can start before a running one ends."""
        while len(self.done) < len(self.order):
            task = self._next_task()  # folders holding their results are accepted on the way
            if task is None and len(self.done) == len(self.order):
                return
            if task is None and not self.running:
                raise RuntimeError("fleet schedule: no flight can start and none is running")
            yield task

    def _next_task(self) -> FlightTask | None:
        """The first flight that can start now (folders already holding its result are
        accepted on the way), or None."""
        unfinished = self.order[len(self.done):]
        for i, flight in enumerate(unfinished):
            if flight.name in self.running or flight.name in self.finished:
                continue
            mine = self.potential[flight.name]
            if any(_meet(self.potential[e.name], mine) for e in unfinished[:i]):
                continue
            task = _task(flight, self.fleet, self.base, self.boxes, self.keys, self.root,
                         self.seed, self.solo, self.extra.get(flight.name, frozenset()))
            key_file = Path(task.folder) / KEY_FILE
            if key_file.is_file() and key_file.read_text() == task.key:
                self.finished[flight.name] = task
                self._accept()
                return self._next_task()
            self.running[flight.name] = task
            return task
        return None

    def commit(self, outcome: dict[str, Any]) -> None:
        """Write a flight's outcome to its folder, then accept what can be accepted."""
        task = self.running.pop(outcome["name"])
        self.written[task.name] = _write_outcome(task, outcome, self.fleet.separation)
        self.finished[task.name] = task
        self._accept()

    def _accept(self) -> None:
        """Accept finished flights in order while their inputs are those of a serial run."""
        while len(self.done) < len(self.order):
            flight = self.order[len(self.done)]
            task = self.finished.pop(flight.name, None)
            if task is None:
                return
            written = self.written.pop(flight.name, None)
            extra = self.extra.get(flight.name, frozenset())
            if _task(flight, self.fleet, self.base, self.boxes, self.keys, self.root,
                     self.seed, self.solo, extra).key != task.key:
                return  # planned without an earlier flight that reaches it: plan it again
            result = _read_result(flight, task, written, self.done, self.fleet.separation)
            actual = _actual_box(result.plan, self.origin, self.fleet.separation[0])
            given = set(_given(flight, self.fleet, self.base, self.boxes, extra))
            missed = {name for name, box in self.boxes.items()
                      if name not in given and _meet(box, actual)}
            if missed:  # it flew beyond its potential box, near flights it was not given
                self.extra[flight.name] = extra | missed
                return
            self.done[flight.name] = result
            self.keys[flight.name] = task.key
            self.boxes[flight.name] = actual
            if self.on_flight is not None:
                self.on_flight(result)


def trajectory(plan_: Plan, name: str) -> Trajectory:
    """A plan's flown path at its times on the scenario's clock: its departure plus the times
    the cost model schedules (waits at a point become a second knot, later, at that point)."""
    points = plan_.flown.points if plan_.flown is not None else plan_.smoothed.points
    arrive, waits, _ = path_profile(plan_.scenario, points)
    leave = arrive + waits
    knots = np.repeat(np.asarray(points, float), 2, axis=0)
    times = np.column_stack([arrive, leave]).ravel()
    keep = np.concatenate([[True], np.diff(times) > 0])  # a zero wait adds no knot
    return Trajectory(name, knots[keep], times[keep] + _departure_s(plan_.scenario))


def _departure_s(scenario: Scenario) -> float:
    """The scenario's departure on its clock (0 without one)."""
    return float(getattr(scenario, "departure_s", 0.0) or 0.0)


def flight_problem(fleet: Fleet, flight: FleetFlight, base: dict[str, Any] | None = None
                   ) -> str | None:
    """Why a flight cannot be planned at all (its endpoints inside a zone, over the ceiling,
    outside the area, a bad departure: the scenario's one-line error naming the flight), or
    None."""
    if base is None:
        text, path = scenario_text(fleet.scenario)
        base = _absolute_files(tomllib.loads(text), Path(path).parent)
    where = f"{fleet.source}: flight {flight.name}"
    try:
        task = _task(flight, fleet, base, {}, {}, Path("."), 0, False)
        flight_scenario(task, task.departures[0], with_intents=False, source=where)
    except UserError as exc:
        return str(exc) if str(exc).startswith(where) else f"{where}: {exc}"
    return None


def _seconds(value: Any) -> float:
    """A departure as seconds: RFC 3339 text as POSIX seconds, a number as it is."""
    if isinstance(value, str):
        try:
            stamp = datetime.fromisoformat(value.strip().replace("z", "Z"))
        except ValueError:
            raise UserError(f"departure: {value!r} is not an RFC 3339 date-time") from None
        if stamp.tzinfo is None:
            raise UserError(f"departure: {value!r} has no time zone (add Z for UTC)")
        return stamp.timestamp()
    return float(value)


def _as_clock(seconds: float, like: Any) -> Any:
    """Seconds written back in the form of ``like`` (RFC 3339 UTC text, or a number)."""
    if isinstance(like, str):
        return datetime.fromtimestamp(seconds, UTC).strftime("%Y-%m-%dT%H:%M:%S.%fZ")
    return float(seconds)


def _departures(flight: FleetFlight) -> tuple[Any, ...]:
    """The departures tried: the earliest, then WINDOW_STEPS equal steps to the latest."""
    if flight.earliest is None:
        return (None,)
    lo, hi = _seconds(flight.earliest), _seconds(flight.latest)
    if hi < lo:
        raise UserError(f"flight {flight.name}: its departure window ends before it begins")
    if hi == lo:
        return (flight.earliest,)
    return tuple(_as_clock(lo + (hi - lo) * k / WINDOW_STEPS, flight.earliest)
                 for k in range(WINDOW_STEPS + 1))


def _absolute_files(data: dict[str, Any], folder: Path) -> dict[str, Any]:
    """The scenario mapping with its file names (zones, intents, a raster terrain's source)
    made absolute, so that it can be written into another folder."""
    def absolute(name: Any) -> Any:
        return str((folder / name).resolve()) if isinstance(name, str) else name

    out = dict(data)
    for key in ("zones", "intents"):
        if isinstance(out.get(key), list):
            out[key] = [absolute(f) for f in out[key]]
    terrain = out.get("terrain")
    if isinstance(terrain, dict) and isinstance(terrain.get("source"), str) and not \
            terrain["source"].startswith("matplotlib:"):
        out["terrain"] = {**terrain, "source": absolute(terrain["source"])}
    return out


def _given(flight: FleetFlight, fleet: Fleet, base: dict[str, Any], boxes: dict[str, Box],
           extra: frozenset[str]) -> list[str]:
    """The earlier flights whose intents a flight is planned against: those whose boxes meet
    its potential box, and the extra ones its planned trajectory was found to reach."""
    mine = _potential_box(flight, fleet, base)
    return sorted(name for name in boxes if _meet(boxes[name], mine) or name in extra)


def _task(flight: FleetFlight, fleet: Fleet, base: dict[str, Any],
          boxes: dict[str, Box], keys: dict[str, str], root: Path, seed: int,
          solo: bool, extra: frozenset[str] = frozenset()) -> FlightTask:
    """The flight's task: the intents of the earlier flights whose boxes meet its own (and
    the extra ones its trajectory reached when it was planned without them)."""
    if flight.earliest is None and base.get("coordinates") == "wgs84" and \
            "departure" not in base:
        raise UserError(f"{fleet.source}: flight {flight.name}: departure: missing (the flights"
                        f" of a wgs84 scenario need RFC 3339 departure times to be"
                        f" deconflicted)")
    earlier = _given(flight, fleet, base, boxes, extra)
    data = json.loads(json.dumps(base))  # a deep copy of plain TOML data
    data["start"], data["goal"] = list(flight.start), list(flight.goal)
    data["name"] = flight.name
    vehicle = dict(flight.vehicle)
    if "speed" in vehicle:
        data.setdefault("vehicle", {})["speed"] = vehicle["speed"]
    for key in ("max_climb_deg", "min_turn_radius"):
        if key in vehicle:
            data.setdefault("constraints", {})[key] = vehicle[key]
    if earlier:
        data["intents"] = [*data.get("intents", []),
                           *(str(root / name / "intent.json") for name in earlier)]
    departures = _departures(flight)
    digest = hashlib.sha256(json.dumps(
        {"data": data, "departures": [str(d) for d in departures], "seed": seed,
         "solo": solo, "separation": fleet.separation,
         "against": [keys[name] for name in earlier]}, sort_keys=True).encode())
    return FlightTask(flight.name, data, departures, str(root / flight.name), seed, solo,
                      digest.hexdigest())


def flight_scenario(task: FlightTask, departure: Any, with_intents: bool = True,
                    source: str | None = None) -> Scenario:
    """The flight's scenario at one departure (without the earlier flights' intents for its
    solo plan); ``source`` names it in errors (default: its folder's scenario.toml)."""
    data = dict(task.data)
    if departure is not None:
        data["departure"] = departure
    if not with_intents:
        data.pop("intents", None)
        data.pop("intent_margin", None)
    return parse_scenario(data, source=source or str(Path(task.folder) / "scenario.toml"))


def run_flight(task: FlightTask) -> dict[str, Any]:
    """Plan one flight: each departure in turn until a plan is feasible, and alone at its
    earliest departure; plain data back (it runs in worker processes)."""
    import time

    started = time.process_time()
    result = departure = None
    tried = 0
    for departure in task.departures:
        tried += 1
        result = plan(flight_scenario(task, departure), seed=task.seed)
        if result.feasible:
            break
    assert result is not None
    cpu_s = time.process_time() - started
    solo = None
    if task.solo:
        alone = plan(flight_scenario(task, task.departures[0], with_intents=False),
                     seed=task.seed)
        if alone.flown is not None:
            path = trajectory(alone, task.name)
            solo = {"length": float(alone.flown.evaluation.length[0]),
                    "feasible": alone.feasible, "points": path.points.tolist(),
                    "times": path.times.tolist()}
    return {"name": task.name, "plan": result.to_dict(), "departure": departure, "tried": tried,
            "solo": solo, "cpu_s": cpu_s}


def _write_outcome(task: FlightTask, outcome: dict[str, Any],
                   separation: tuple[float, float]) -> Plan:
    """Commit a flight's outcome to its folder, its key written last (a folder without it is
    planned again); its plan as read back."""
    import tomli_w

    folder = ensure_dir(Path(task.folder))
    data = dict(task.data)
    if outcome["departure"] is not None:
        data["departure"] = outcome["departure"]
    write_atomic(folder / "scenario.toml", tomli_w.dumps(data))
    write_atomic(folder / "plan.json", json.dumps(outcome["plan"], indent=1) + "\n")
    result = read_plan(folder / "plan.json")
    points = result.flown.points if result.flown is not None else result.smoothed.points
    write_atomic(folder / "path.csv", path_csv_text(points, result.scenario.origin))
    write_intent(result, folder / "intent.json", separation)
    meta = {"departure": outcome["departure"], "tried": outcome["tried"],
            "solo": outcome["solo"], "cpu_s": outcome["cpu_s"]}
    write_atomic(folder / "fleet-flight.json", json.dumps(meta, indent=1) + "\n")
    write_atomic(folder / KEY_FILE, task.key)
    return result


def _read_result(flight: FleetFlight, task: FlightTask, written: Plan | None,
                 done: dict[str, FlightResult], separation: tuple[float, float]) -> FlightResult:
    """A finished flight's result from its folder (its plan read back unless ``written`` here
    now), with, when it is unplannable, the earlier flights its best plan would lose
    separation with."""
    folder = Path(task.folder)
    result = written if written is not None else read_plan(folder / "plan.json")
    meta = json.loads((folder / "fleet-flight.json").read_text())
    conflicts: tuple[str, ...] = ()
    if not result.feasible:  # which earlier flights its best plan would lose separation with
        mine = trajectory(result, flight.name)
        conflicts = tuple(name for name, other in done.items() if other.planned and
                          pair_separation(mine, trajectory(other.plan, name),
                                          *separation).conflict)
    earliest = task.departures[0]
    delay = 0.0 if earliest is None or meta["departure"] is None else \
        _seconds(meta["departure"]) - _seconds(earliest)
    solo = meta["solo"]
    alone = None if not solo or not solo["feasible"] else Trajectory(
        flight.name, np.array(solo["points"], float), np.array(solo["times"], float))
    return FlightResult(flight.name, result, meta["departure"], delay, meta["tried"], alone,
                        solo["length"] if solo else None, conflicts,
                        reused=written is None, cpu_s=meta.get("cpu_s"))


def write_intent(result: Plan, path: Path, separation: tuple[float, float]) -> None:
    """The flight's F3548 operational intent, for the flights planned after it: its flown
    trajectory covered with the separation as the volumes' horizontal and vertical buffer (a
    later flight outside every volume keeps the separation), in INTENT_VOLUMES volumes."""
    from ..export.intent import operational_intent

    track = trajectory(result, "")
    scn = result.scenario
    points = track.points if scn.dim == 3 else np.column_stack(
        [track.points, np.zeros(len(track.points))])  # 2D: intents apply at every altitude
    departure = _departure_s(scn)
    intent = operational_intent(points, track.times - departure, departure, scn.origin,
                                horizontal=separation[0], vertical=separation[1],
                                time_buffer=INTENT_TIME_BUFFER, volumes=INTENT_VOLUMES)
    write_atomic(path, json.dumps(intent, indent=1) + "\n")


def _common_origin(fleet: Fleet, base: dict[str, Any]) -> tuple[float, float] | None:
    """The origin of the frame that every flight's boxes are compared in (the scenario's, else
    the first flight's start); None when positions are given in metres already."""
    if base.get("coordinates") != "wgs84":
        return None
    origin = base.get("origin")
    if isinstance(origin, list) and len(origin) == 2:
        return float(origin[0]), float(origin[1])
    return float(fleet.flights[0].start[0]), float(fleet.flights[0].start[1])


def _xy(position: tuple[float, ...], origin: tuple[float, float] | None) -> np.ndarray:
    """A flight's position (as the fleet file gives it) in the common frame (metres)."""
    if origin is None:
        return np.array(position[:2], float)
    x, y, _ = geodetic_to_local(np.array([position[0]]), np.array([position[1]]), np.zeros(1),
                                origin)
    return np.array([x[0], y[0]])


def _potential_box(flight: FleetFlight, fleet: Fleet, base: dict[str, Any]) -> Box:
    """The space-time box a flight may occupy before it is planned: from its earliest
    departure to its latest plus DURATION_FACTOR × its straight-line flight time, and around
    the ellipse that holds every path no longer than DURATION_FACTOR × the straight line
    (its endpoints the foci)."""
    lo = _seconds(flight.earliest) if flight.earliest is not None else 0.0
    hi = _seconds(flight.latest) if flight.latest is not None else 0.0
    speed = dict(flight.vehicle).get("speed") or float(base.get("vehicle", {}).get("speed", 15))
    origin = _common_origin(fleet, base)
    start, goal = _xy(flight.start, origin), _xy(flight.goal, origin)
    straight = float(np.hypot(*(goal - start)))
    reach = DURATION_FACTOR * straight
    major, minor = reach / 2, math.sqrt(max(reach ** 2 - straight ** 2, 0.0)) / 2
    ux, uy = (goal - start) / straight if straight > 0 else (1.0, 0.0)
    half_x = math.hypot(major * ux, minor * uy) + FRAME_PAD_M
    half_y = math.hypot(major * uy, minor * ux) + FRAME_PAD_M
    mx, my = (start + goal) / 2
    return (lo, hi + reach / max(speed, 1e-9), mx - half_x, mx + half_x, my - half_y,
            my + half_y)


def _actual_box(plan_: Plan, origin: tuple[float, float] | None, horizontal: float) -> Box:
    """The space-time box a planned flight occupies, its sides moved out by the horizontal
    separation (as its intent's volumes are)."""
    track = trajectory(plan_, "")
    xy = track.points[:, :2]
    own = plan_.scenario.origin
    if origin is not None and own is not None and tuple(own) != tuple(origin):
        zeros = np.zeros(len(xy))
        lat, lon, _ = local_to_geodetic(xy[:, 0], xy[:, 1], zeros, own)
        x, y, _ = geodetic_to_local(lat, lon, zeros, origin)
        xy = np.column_stack([x, y])
    grow = horizontal + FRAME_PAD_M
    return (float(track.times[0]), float(track.times[-1]), float(xy[:, 0].min() - grow),
            float(xy[:, 0].max() + grow), float(xy[:, 1].min() - grow),
            float(xy[:, 1].max() + grow))


def _meet(a: Box, b: Box) -> bool:
    """Whether two space-time boxes overlap (in time, east and north)."""
    return all(a[k] <= b[k + 1] and b[k] <= a[k + 1] for k in (0, 2, 4))
