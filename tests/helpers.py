"""Shared test helpers: run the real command line, in a new process or in this one."""

from __future__ import annotations

import contextlib
import io
import json
import socket
import subprocess
import sys
from pathlib import Path


def run_cli(*args: str, cwd: str | Path | None = None, timeout: float = 300,
            env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """Run `python -m uavplan ARGS` as a user would; capture stdout and stderr.

    For what only a real process shows: exit codes of a crash, everything a process writes on
    stderr (warnings at import, messages at exit), workers, entry points, signals.
    """
    return subprocess.run([sys.executable, "-m", "uavplan", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, timeout=timeout, env=env)


def warnings_of(stderr: str) -> str:
    """stderr without uavplan's notice that it is compiling its kernels (printed by whichever
    process first meets a kernel signature numba has not cached yet: which test that is
    depends on the order the workers take the tests in), for tests that want stderr silent."""
    from uavplan.cli import COMPILING

    return "".join(line for line in stderr.splitlines(keepends=True)
                   if line.rstrip("\n") != COMPILING)


def run_bounded(args: list[str], cwd: str | Path, megabytes: int = 1500
                ) -> subprocess.CompletedProcess:
    """run_cli under an address-space cap (and a 120 s timeout): a memory blow-up fails."""
    import resource

    def cap() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (megabytes << 20, megabytes << 20))

    return subprocess.run([sys.executable, "-m", "uavplan", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=120, preexec_fn=cap)


def run_main(*args: str, cwd: str | Path | None = None) -> subprocess.CompletedProcess:
    """Run the real entry point ``uavplan.cli.main(ARGS)`` in this process, as run_cli does in
    a new one: the exit code it raises, and what it writes on stdout and stderr.

    An exception other than SystemExit is a bug of the command line and propagates (with its
    traceback) instead of being turned into exit code 1.
    """
    from uavplan.cli import main

    out, err = io.StringIO(), io.StringIO()
    code: int | str | None = None
    where = contextlib.chdir(cwd) if cwd is not None else contextlib.nullcontext()
    with where, contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            main([str(a) for a in args])
        except SystemExit as exc:
            code = exc.code
        else:  # main() always ends with SystemExit
            raise AssertionError(f"uavplan.cli.main{tuple(args)} returned without SystemExit")
    returncode = code if isinstance(code, int) else (0 if code is None else 1)
    return subprocess.CompletedProcess(["uavplan", *map(str, args)], returncode, out.getvalue(),
                                       err.getvalue())


def assert_user_error(proc: subprocess.CompletedProcess, *fragments: str) -> str:
    """Exit 2, exactly one line on stderr containing every fragment, no traceback; the line."""
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])
    return lines[0]


_MAVSDK_IMPORT = r"""
import json, sys
from mavsdk import Mavsdk, Configuration, ComponentType
from mavsdk.plugins.mission_raw.mission_raw import MissionRaw
url = "127.0.0.1:" + sys.argv[2]
ap = Mavsdk(Configuration.create_with_component_type(ComponentType.AUTOPILOT))
gcs = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
gcs.add_any_connection("udpin://" + url)
ap.add_any_connection("udpout://" + url)
system = gcs.first_autopilot(10.0)
data = MissionRaw(system).import_qgroundcontrol_mission(sys.argv[1])
keys = ("seq", "frame", "command", "current", "autocontinue", "param1", "param2", "param3",
        "x", "y", "z")
print(json.dumps({"mission": [{k: getattr(i, k) for k in keys} for i in data.mission_items],
                  "fence": [{k: getattr(i, k) for k in ("command", "param1", "x", "y")}
                            for i in data.geofence_items],
                  "rally": [{k: getattr(i, k) for k in ("command", "frame", "x", "y", "z")}
                            for i in data.rally_items]}))
"""


def _free_udp_port() -> int:
    """A UDP port nobody is using right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def mavsdk_import(plan_file: str | Path) -> dict:
    """What MAVSDK's mission_raw QGroundControl importer reads from a .plan (a ground station
    and an autopilot over loopback UDP, in a subprocess): {"mission": [items], "fence":
    [geofence items], "rally": [rally items]}. The caller skips the test when mavsdk is not installed."""
    run = subprocess.run([sys.executable, "-c", _MAVSDK_IMPORT, str(plan_file),
                          str(_free_udp_port())], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr[-2000:]
    return json.loads(run.stdout.strip().splitlines()[-1])


def approx_values(want: dict, rel: float = 1e-12, abs: float = 0.0) -> dict:
    """``want`` with every number compared to relative tolerance ``rel`` (and ``abs``), and
    None left as is (pytest.approx refuses None since pytest 9.2): ``got == approx_values(want)``.
    Recomputed floats can differ in the last digit between NumPy builds (summation order)."""
    import pytest

    return {k: v if v is None or isinstance(v, bool | str) else pytest.approx(v, rel=rel, abs=abs)
            for k, v in want.items()}


def decoded_page(text: str) -> str:
    """An HTML page with the JSON escapes plotly writes (``\\u03c1``, ``\\u003c``) decoded,
    so that tests compare the text a reader sees whatever plotly version escaped it."""
    import re

    return re.sub(r"\\u([0-9a-fA-F]{4})", lambda m: chr(int(m.group(1), 16)), text)
