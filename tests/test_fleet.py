"""`uavplan fleet`: flights planned in priority order against each other's intents, checked
from the written files alone (separation by dense sampling in time, feasibility by reading each
plan back), resumed without replanning, and the same in parallel as in serial."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from helpers import assert_user_error, run_cli, run_main

from uavplan.fleet.file import read_fleet
from uavplan.fleet.planner import KEY_FILE, plan_fleet
from uavplan.model.scenario_file import load_scenario
from uavplan.planning.planfile import read_plan

T0 = "2026-12-24T09:00:00Z"


def _fleet_text(scn) -> str:
    """Three flights over jacksboro-airspace: two head-on at the same time, one on the same
    route as the first at the same time (it must wait or turn away)."""
    a = [36.5535153, -84.1788129, 520]
    b = [36.6706778, -84.2793893, 560]
    return f"""scenario = "jacksboro-airspace"
separation = [30, 15]

[[flight]]
name = "north"
start = {a}
goal = {b}
departure = "{T0}"
priority = 2

[[flight]]
name = "south"
start = {b}
goal = {a}
departure = ["{T0}", "2026-12-24T09:05:00Z"]
priority = 1

[[flight]]
name = "follower"
start = {a}
goal = {b}
departure = ["{T0}", "2026-12-24T09:05:00Z"]
priority = 1
"""


def _sampled_separation(folder: Path, names: list[str], horizontal: float, vertical: float
                        ) -> float:
    """The least horizontal distance between any two flights while vertically within the
    minimum, sampled every 0.25 s from their plan.json files (flown points, times, waits,
    departure)."""
    tracks = []
    for name in names:
        data = json.loads((folder / name / "plan.json").read_text())
        points = np.array(data["flown"]["points"])
        arrive = np.array(data["flown"]["times"]) + read_plan(
            folder / name / "plan.json").scenario.departure_s
        leave = arrive + np.array(data["flown"].get("waits", np.zeros(len(arrive))))
        times = np.column_stack([arrive, leave]).ravel()  # a wait holds its point
        tracks.append((np.repeat(points, 2, axis=0), times))
    least = np.inf
    for i, (pa, ta) in enumerate(tracks):
        for pb, tb in tracks[i + 1:]:
            lo, hi = max(ta[0], tb[0]), min(ta[-1], tb[-1])
            if lo > hi:
                continue
            t = np.arange(lo, hi, 0.25)
            a = np.column_stack([np.interp(t, ta, pa[:, k]) for k in range(3)])
            b = np.column_stack([np.interp(t, tb, pb[:, k]) for k in range(3)])
            near = np.abs(a[:, 2] - b[:, 2]) < vertical
            if near.any():
                least = min(least, float(np.min(np.hypot(*(a - b)[near, :2].T))))
    return least


@pytest.fixture(scope="module")
def fleet_run(tmp_path_factory) -> tuple[Path, Path]:
    folder = tmp_path_factory.mktemp("fleet")
    fleet = folder / "fleet.toml"
    fleet.write_text(_fleet_text(load_scenario("jacksboro-airspace")))
    proc = run_main("fleet", fleet, "--out", folder / "out")
    assert proc.returncode == 0, proc.stderr
    return fleet, folder / "out"


def test_fleet_keeps_separation_checked_from_the_files(fleet_run) -> None:
    _, out = fleet_run
    summary = json.loads((out / "fleet.json").read_text())
    names = [f["name"] for f in summary["flights"]]
    assert names[0] == "north"  # the highest priority first
    assert summary["conflicts"] == 0 and summary["planned"] == 3
    assert _sampled_separation(out, names, 30.0, 15.0) >= 30.0 - 0.5
    for name in names:
        assert read_plan(out / name / "plan.json").feasible
        assert (out / name / "intent.json").is_file() and (out / name / "path.csv").is_file()
    follower = next(f for f in summary["flights"] if f["name"] == "follower")
    assert follower["delay_s"] >= 0 and follower["length_ratio"] >= 1 - 1e-9
    assert (out / "fleet.md").read_text().startswith("# Fleet: 3 flights")


def test_a_rerun_replans_nothing_and_a_lost_key_replans_that_flight_only(fleet_run) -> None:
    fleet_file, out = fleet_run
    fleet = read_fleet(fleet_file)
    again = plan_fleet(fleet, out)
    assert all(f.reused for f in again.flights)
    before = json.loads((out / "south" / "plan.json").read_text())["flown"]["points"]
    (out / "south" / "fleet-key.txt").unlink()
    third = plan_fleet(fleet, out)
    assert {f.name: f.reused for f in third.flights} == {"north": True, "south": False,
                                                         "follower": True}
    assert json.loads((out / "south" / "plan.json").read_text())["flown"]["points"] == before


def test_workers_give_the_serial_plans(fleet_run, tmp_path) -> None:
    fleet_file, out = fleet_run
    parallel = plan_fleet(read_fleet(fleet_file), tmp_path / "p", workers=2)
    for f in parallel.flights:
        serial = json.loads((out / f.name / "plan.json").read_text())
        mine = json.loads((tmp_path / "p" / f.name / "plan.json").read_text())
        assert mine["flown"]["points"] == serial["flown"]["points"]
        assert mine["departure"] == serial["departure"]


#: One flight over jacksboro-airspace, without its departure.
ONE = ('scenario = "jacksboro-airspace"\n[[flight]]\nname="x"\nstart=[36.5535, -84.1788, 520]\n'
       'goal=[36.6707, -84.2794, 560]\n')


@pytest.mark.parametrize("text, fragments", [
    ('scenario = "jacksboro-airspace"\n', ("flight", "missing")),
    ('scenario = "nowhere.toml"\n[[flight]]\nstart=[0,0]\ngoal=[1,1]\n', ("scenario",)),
    ('scenario = "paper-2d"\n[[flight]]\nname="a"\nstart=[0,0]\ngoal=[80,100]\nspeeed=3\n',
     ("flight[0].speeed", "unknown key")),
    ('scenario = "paper-2d"\n[[flight]]\nname="a"\nstart=[0,0]\ngoal=[80,100]\n'
     '[[flight]]\nname="a"\nstart=[0,0]\ngoal=[80,100]\n', ("flight[1].name", "twice")),
    ('scenario = "paper-2d"\nseparation = [30]\n[[flight]]\nstart=[0,0]\ngoal=[80,100]\n',
     ("separation",)),
    (ONE + 'departure="tomorrow"\n', ("fleet.toml: flight[0].departure", "RFC 3339")),
    (ONE + 'departure=["2026-12-24T09:10:00Z", "2026-12-24T09:00:00Z"]\n',
     ("fleet.toml: flight[0].departure", "ends before it begins")),
    (ONE, ("fleet.toml: flight x: departure: missing",)),
    (ONE.replace("36.5535", "30.5535") + f'departure="{T0}"\n',
     ("fleet.toml: flight x: start", "outside the area")),
])
def test_bad_fleet_files_exit_2_with_one_line(tmp_path, text, fragments) -> None:
    path = tmp_path / "fleet.toml"
    path.write_text(text)
    assert_user_error(run_main("fleet", path, "--out", tmp_path / "out"), *fragments)


def test_a_relative_out_folder_works_from_any_folder(tmp_path) -> None:
    """The intents of earlier flights are found however --out was given (a relative folder
    once made later flights look for them inside their own folder)."""
    (tmp_path / "fleet.toml").write_text(f"""scenario = "jacksboro-airspace"
[[flight]]
name = "early"
start = [36.5535153, -84.1788129, 520]
goal = [36.6706778, -84.2793893, 560]
departure = "{T0}"
[[flight]]
name = "late"
start = [36.6706778, -84.2793893, 560]
goal = [36.5535153, -84.1788129, 520]
departure = "{T0}"
priority = -1
""")
    proc = run_main("fleet", "fleet.toml", "--out", "rel", "--no-solo", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "rel" / "fleet.json").read_text())
    assert summary["conflicts"] == 0 and summary["planned"] == 2


def test_report_on_a_fleet_folder_animates_every_flight(fleet_run) -> None:
    """`uavplan report DIR` on a fleet folder: one page, one slider, a UAV per flight."""
    from helpers import decoded_page

    _, out = fleet_run
    proc = run_main("report", out)
    assert proc.returncode == 0, proc.stderr
    page = decoded_page((out / "report.html").read_text())
    assert "uavplan fleet report" in page and '"sliders"' in page
    for name in ("north", "south", "follower"):
        assert f"{name} (UAV)" in page


def test_a_flight_starting_inside_a_zone_stops_the_fleet_before_planning(tmp_path) -> None:
    """Bad input of one flight (its start inside Restricted area R-1) is exit 2 with one line
    naming the flight, and no flight is planned."""
    (tmp_path / "fleet.toml").write_text(f"""scenario = "jacksboro-airspace"
[[flight]]
name = "fine"
start = [36.5535153, -84.1788129, 520]
goal = [36.6706778, -84.2793893, 560]
departure = "{T0}"
[[flight]]
name = "bad"
start = [36.6184, -84.2347, 560]
goal = [36.6706778, -84.2793893, 560]
departure = "{T0}"
""")
    proc = run_main("fleet", tmp_path / "fleet.toml", "--out", tmp_path / "out")
    assert_user_error(proc, "flight bad", "R-1")
    assert not (tmp_path / "out" / "fine").exists()


A = [36.5535153, -84.1788129, 520]
B = [36.6706778, -84.2793893, 560]
#: Four flights over three priority levels: "first" and "head-on" meet, "later" (two hours
#: on) and "last" (four hours on) can meet no one, so they are planned beside "first".
PARALLEL_FLEET = f"""scenario = "jacksboro-airspace"
[[flight]]
name = "first"
start = {A}
goal = {B}
departure = "{T0}"
priority = 2
[[flight]]
name = "head-on"
start = {B}
goal = {A}
departure = ["{T0}", "2026-12-24T09:05:00Z"]
priority = 1
[[flight]]
name = "later"
start = {B}
goal = {A}
departure = "2026-12-24T11:00:00Z"
priority = 1
[[flight]]
name = "last"
start = {A}
goal = {B}
departure = "2026-12-24T13:00:00Z"
"""


def test_flights_that_cannot_meet_start_together_across_priority_levels(tmp_path) -> None:
    """The schedule hands out "first", "later" and "last" at once; "head-on" waits for
    "first" (None: nothing else can start until a running flight is committed)."""
    import tomllib

    from uavplan.fleet.planner import _Schedule
    from uavplan.model.scenario_file import scenario_text

    (tmp_path / "fleet.toml").write_text(PARALLEL_FLEET)
    fleet = read_fleet(tmp_path / "fleet.toml")
    schedule = _Schedule(fleet, tomllib.loads(scenario_text(fleet.scenario)[0]), tmp_path, 0,
                         False, None)
    tasks = schedule.tasks()
    handed = [next(tasks) for _ in range(4)]
    assert [t and t.name for t in handed] == ["first", "later", "last", None]


def _untimed_plan(path: Path) -> dict:
    """plan.json without the fields that measure time taken, and its own folder."""
    data = json.loads(path.read_text())
    untimed = ("scenario_file", "time_s", "cpu_s", "time_to_target_s", "stages", "history_time",
               "trace")
    return {k: v for k, v in data.items() if k not in untimed}


@pytest.fixture(scope="module")
def parallel_runs(tmp_path_factory) -> dict[str, Path]:
    """The four-flight fleet through the command line: serial, --workers 2, --dask (embedded)."""
    folder = tmp_path_factory.mktemp("parallel")
    (folder / "fleet.toml").write_text(PARALLEL_FLEET)
    outs = {}
    for label, extra in (("serial", ()), ("workers", ("--workers", "2")),
                         ("dask", ("--dask",))):
        outs[label] = folder / label
        proc = run_cli("fleet", folder / "fleet.toml", "--out", outs[label], "--no-solo", *extra)
        assert proc.returncode == 0, proc.stderr
    return outs


@pytest.mark.e2e
def test_serial_workers_and_dask_write_the_same_fleet(parallel_runs) -> None:
    serial = json.loads((parallel_runs["serial"] / "fleet.json").read_text())
    assert serial["planned"] == 4 and serial["conflicts"] == 0
    for label in ("workers", "dask"):
        other = json.loads((parallel_runs[label] / "fleet.json").read_text())
        assert {**other, "fleet_file": None} == {**serial, "fleet_file": None}, label
        for name in ("first", "head-on", "later", "last"):
            assert _untimed_plan(parallel_runs[label] / name / "plan.json") == \
                _untimed_plan(parallel_runs["serial"] / name / "plan.json"), (label, name)


def _valid_keys(out: Path) -> set[str]:
    """The flights whose folders hold a finished result (their key written last)."""
    return {p.parent.name for p in out.glob(f"*/{KEY_FILE}")}


@pytest.mark.e2e
@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs Linux /proc")
@pytest.mark.parametrize("executor", [("--workers", "2"), ("--dask",)], ids=["workers", "dask"])
def test_kill_9_in_parallel_then_rerun_loses_and_replans_nothing(parallel_runs, tmp_path,
                                                                  executor) -> None:
    """kill -9 of the whole process group once a flight is committed; the rerun reuses every
    committed flight and ends with the serial fleet; a third run reuses them all."""
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "out"
    command = [sys.executable, "-m", "uavplan", "fleet", str(parallel_runs["serial"].parent /
               "fleet.toml"), "--out", str(out), "--no-solo", *executor]
    proc = subprocess.Popen(command, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 240
        while not _valid_keys(out):
            assert proc.poll() is None, "the fleet ended before the kill"
            assert time.monotonic() < deadline, "no flight committed"
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    committed = _valid_keys(out)
    assert 1 <= len(committed) < 4 and not (out / "fleet.json").exists()
    done = subprocess.run(command, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    summary = json.loads((out / "fleet.json").read_text())
    assert {f["name"] for f in summary["flights"] if f["reused"]} == committed
    serial = json.loads((parallel_runs["serial"] / "fleet.json").read_text())
    strip = [{**f, "reused": None} for f in summary["flights"]]
    assert strip == [{**f, "reused": None} for f in serial["flights"]]
    assert summary["pairs"] == serial["pairs"]
    third = subprocess.run(command, capture_output=True, text=True)  # all done: nothing to plan
    assert third.returncode == 0, third.stderr
    assert all(f["reused"] for f in json.loads((out / "fleet.json").read_text())["flights"])


def test_short_flights_far_apart_start_together_and_a_near_one_waits(tmp_path) -> None:
    """At the same departure, 1 km flights in opposite corners of jacksboro-airspace cannot
    meet (their space-time boxes are apart), whatever their priorities; one beside the first
    waits for it."""
    import tomllib

    from uavplan.fleet.planner import _Schedule
    from uavplan.model.scenario_file import scenario_text
    from uavplan.terrain.wgs84 import local_to_geodetic

    def at(x: float, y: float) -> list[float]:
        lat, lon, _ = local_to_geodetic(np.array([x]), np.array([y]), np.zeros(1),
                                        (36.58958, -84.24583))
        return [float(lat[0]), float(lon[0]), 700.0]

    ends = {"west": ((-7000, -6000), (-6000, -6000)), "east": ((9000, 11000), (9000, 10000)),
            "west-2": ((-7000, -5800), (-6000, -5800))}
    text = 'scenario = "jacksboro-airspace"\n' + "".join(
        f'[[flight]]\nname = "{name}"\nstart = {at(*a)}\ngoal = {at(*b)}\ndeparture = "{T0}"\n'
        f"priority = {-i}\n" for i, (name, (a, b)) in enumerate(ends.items()))
    (tmp_path / "fleet.toml").write_text(text)
    fleet = read_fleet(tmp_path / "fleet.toml")
    schedule = _Schedule(fleet, tomllib.loads(scenario_text(fleet.scenario)[0]), tmp_path, 0,
                         False, None)
    tasks = schedule.tasks()
    assert [t and t.name for t in (next(tasks) for _ in range(3))] == ["west", "east", None]


def test_a_flight_beyond_its_potential_box_is_planned_again_with_the_flights_it_reaches(
        tmp_path, monkeypatch) -> None:
    """With potential boxes that meet nothing (as if every flight flew far beyond its box),
    each flight is first planned without intents; its planned trajectory then reaches the
    earlier flights, so it is planned again against them: no conflict, and each later flight's
    scenario names the earlier flights' intents."""
    import uavplan.fleet.planner as planner

    monkeypatch.setattr(planner, "_potential_box",
                        lambda flight, fleet, base: (-1e12, -1e12, 0.0, 0.0, 0.0, 0.0))
    fleet = tmp_path / "fleet.toml"
    fleet.write_text(_fleet_text(load_scenario("jacksboro-airspace")))
    result = plan_fleet(read_fleet(fleet), tmp_path / "out", solo=False)
    assert result.conflicts == 0
    first, *later = [f.name for f in result.flights]
    for name in later:
        given = (tmp_path / "out" / name / "scenario.toml").read_text()
        assert f"{first}/intent.json" in given
