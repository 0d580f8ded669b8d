"""The built-in jacksboro-traffic: its default plan is feasible where the static route is not,
and `report` animates it (a time slider moving the UAV and the threat, the timed zone and the
intents shown while active)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from helpers import run_cli

import uavplan
from uavplan.model.cost import CostModel
from uavplan.model.scenario_file import load_scenario

pytestmark = pytest.mark.e2e


@pytest.fixture(scope="module")
def traffic(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("traffic")
    r = run_cli("plan", "jacksboro-traffic", "--out", str(out), "--report")
    assert r.returncode == 0, r.stderr + r.stdout
    return out


def test_default_plan_is_feasible_and_the_time_matters(traffic: Path):
    plan = json.loads((traffic / "plan.json").read_text())
    assert plan["feasible"] and plan["departure"] == "2026-12-24T09:00:00Z"
    assert all(plan["flown"]["violations"][k] == 0 for k in ("timed_zone", "moving_threat",
                                                              "intent"))
    assert len(plan["flown"]["times"]) == len(plan["flown"]["points"])
    scn = load_scenario("jacksboro-traffic")
    assert len(scn.dynamic.zones) == 1 and len(scn.dynamic.threats) == 1
    assert len(scn.dynamic.intents) == 3
    # jacksboro-airspace's default flown path, best without time, meets every kind of
    # time-dependent airspace here
    static = uavplan.plan("jacksboro-airspace").flown.points
    ev = CostModel(scn, altitude_term="integral").evaluate(static[None])
    assert all(ev.violations[k][0] > 0 for k in ("timed_zone", "moving_threat", "intent"))


def test_report_animates_the_flight(traffic: Path):
    page = (traffic / "report.html").read_text()
    assert "<h2>Time</h2>" in page and '"sliders"' in page
    names = re.findall(r'"name":"(2026-12-24T09:[0-9:.]+Z)"', page)
    assert len(set(names)) >= 30  # one frame per slider step, clock times
    assert names[0] == "2026-12-24T09:00:00.000Z"


def test_animation_frames_move_the_threat_and_switch_the_zone():
    """The figure itself: the patrol's circle moves west frame by frame, the TFR is drawn
    only in frames before 09:10, and the UAV marker follows the path."""
    from uavplan.viz.animation import time_figure
    from uavplan.viz.figures import DrawnPath

    scn = load_scenario("jacksboro-traffic")
    points = np.array([scn.start, scn.goal], dtype=float)
    times = np.array([0.0, 900.0])
    fig = time_figure(scn, DrawnPath("flown", points, {"mode": "lines"}), times, "t", 31)
    assert len(fig.frames) == 31
    uav, tfr, *_, patrol = range(len(fig.frames[0].data))
    first = [np.nanmean(np.array(f.data[patrol].x, dtype=float)) for f in fig.frames]
    assert np.all(np.diff(first) < 0)  # heading west
    drawn = [f.data[tfr].x[0] is not None for f in fig.frames]
    stamps = np.linspace(0, 900, 31)
    assert drawn == list(stamps <= 600)
    assert fig.frames[-1].data[uav].x[0] == pytest.approx(scn.goal[0])
