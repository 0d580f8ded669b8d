"""Importing uavplan and using its objects leaves the process alone: no matplotlib backend
switch, no umask toggling, no malloc tuning (the batch evaluation reuses its own work arrays
instead, uavplan.workspace), no changed warnings filters, NumPy error state, signal handlers or logging.

Each check runs in a fresh interpreter, so that nothing this test process did before counts.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest


def run_python(code: str, *args: str) -> dict:
    """Run code in a fresh interpreter (no MPLBACKEND from outside); its last stdout line is
    a JSON object, which is returned."""
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(code), *args],
                          capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


STATE = """
import json, logging, os, signal, sys, warnings
import numpy as np
# the libraries uavplan builds on, first: their own import-time settings (SciPy adds warnings
# filters) are not uavplan's
import scipy.interpolate, scipy.optimize, scipy.sparse.csgraph, scipy.spatial


def state():
    return {"filters": repr(warnings.filters), "numpy_err": np.geterr(),
            "printoptions": repr(np.get_printoptions()),
            "recursion": sys.getrecursionlimit(), "cwd": os.getcwd(),
            "signals": {s.name: repr(signal.getsignal(s)) for s in
                        (signal.SIGINT, signal.SIGTERM, signal.SIGPIPE)},
            "logging": [repr(logging.getLogger().handlers), logging.getLogger().level],
            "environ": dict(os.environ), "path": list(sys.path)}
"""


def test_import_model_plan_and_figures_change_no_process_state() -> None:
    """Also: drawing plan.png neither resolves nor switches matplotlib's default backend."""
    out = run_python(STATE + """
import matplotlib
before = state()
backend = matplotlib.rcParams._get_backend_or_none()
umask = os.umask(0o022); os.umask(umask)
import uavplan
from uavplan.model.cost import CostModel
from uavplan.model.problem import PathProblem
scn = uavplan.load_scenario("paper-3d")
CostModel(scn).evaluate(np.zeros((1, 3, 3)) + 100.0)
PathProblem(scn)(np.random.default_rng(0).uniform(size=(4, PathProblem(scn).dims)))
p = uavplan.plan("paper-2d", population=10, iterations=2)
uavplan.evaluate("paper-2d", np.array([[0.0, 0.0], [80.0, 100.0]]))
import uavplan.viz.mapplot, uavplan.viz.plots
png = uavplan.viz.mapplot.plan_figure(p)
after = state()
now = os.umask(0o022); os.umask(now)
print(json.dumps({"same": before == after,
                  "changed": [k for k in before if before[k] != after[k]],
                  "umask": [umask, now],
                  "pyplot": "matplotlib.pyplot" in sys.modules,
                  "backend": [backend, matplotlib.rcParams._get_backend_or_none()],
                  "png": png[:4].hex()}))
""")
    assert out["changed"] == [] and out["same"]
    assert out["umask"][0] == out["umask"][1]
    assert out["pyplot"] is False and out["png"] == "89504e47"
    assert out["backend"] == [None, None]  # not even resolved: no pyplot, no backend


@pytest.mark.e2e
@pytest.mark.parametrize("chosen", ["svg"])
def test_drawing_a_plan_figure_keeps_the_matplotlib_backend(chosen: str | None) -> None:
    """With a backend the user picked (or the default one, not yet resolved), importing
    uavplan.viz and drawing plan.png keep it, and need no pyplot."""
    out = run_python("""
import json, sys
import matplotlib
chosen = sys.argv[1] if len(sys.argv) > 1 else None
if chosen:
    matplotlib.use(chosen)
raw = matplotlib.rcParams._get_backend_or_none()
resolved = matplotlib.get_backend() if chosen else None
import uavplan
import uavplan.viz.mapplot as mapplot
import uavplan.viz.plots
import uavplan.viz.style
png = mapplot.plan_figure(uavplan.plan("paper-2d", population=10, iterations=2))
print(json.dumps({"raw": [raw, matplotlib.rcParams._get_backend_or_none()],
                  "resolved": [resolved, matplotlib.get_backend() if chosen else None],
                  "pyplot": "matplotlib.pyplot" in sys.modules, "png": png[:4].hex()}))
""", *([chosen] if chosen else []))
    assert out["raw"][0] == out["raw"][1]
    assert out["resolved"][0] == out["resolved"][1]
    if chosen:
        assert out["resolved"][1] == chosen
    else:
        assert out["raw"][1] is None and out["pyplot"] is False  # never even resolved
    assert out["png"] == "89504e47"


def test_default_backend_unchanged_when_resolved_first() -> None:
    """matplotlib.get_backend() before and after importing uavplan.viz.mapplot and drawing."""
    out = run_python("""
import json
import matplotlib
before = matplotlib.get_backend()
import uavplan, uavplan.viz.mapplot as mapplot
mapplot.plan_figure(uavplan.plan("paper-2d", population=10, iterations=2))
print(json.dumps([before, matplotlib.get_backend()]))
""")
    assert out[0] == out[1]


@pytest.mark.e2e
def test_files_are_written_without_touching_the_umask(tmp_path) -> None:
    """write_atomic and `uavplan plan --out` never call os.umask; files get 0o666 & ~umask."""
    out = run_python("""
import json, os, stat, sys
folder = sys.argv[1]
os.umask(0o027)
calls = []
real = os.umask
os.umask = lambda mask: (calls.append(mask), real(mask))[1]
from uavplan.files import write_atomic
write_atomic(os.path.join(folder, "a.txt"), "data")
from uavplan.cli import main
try:
    main(["plan", "paper-2d", "--population", "10", "--iterations", "2",
          "--out", os.path.join(folder, "plan"), "--report"])
except SystemExit as exc:
    code = exc.code
os.umask = real
mask = os.umask(0); os.umask(mask)
modes = {name: oct(stat.S_IMODE(os.stat(os.path.join(root, name)).st_mode))
         for root, _, names in os.walk(folder) for name in names}
print(json.dumps({"calls": calls, "mask": oct(mask), "modes": modes, "code": code}))
""", str(tmp_path))
    assert out["calls"] == [] and out["mask"] == oct(0o027)
    assert out["code"] in (0, 3)
    assert set(out["modes"]) == {"a.txt", "plan.json", "path.csv", "smoothed.csv", "plan.png",
                                 "report.html"}
    assert set(out["modes"].values()) == {oct(0o640)}  # 0o666 & ~0o027, no stray temp files
