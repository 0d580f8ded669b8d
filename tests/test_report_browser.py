"""The HTML report in a real browser: headless Chromium renders it offline without console errors.

Chromium is driven through the DevTools protocol over ``--remote-debugging-pipe`` (JSON messages
separated by NUL bytes on file descriptors 3 and 4), so no driver, websocket library or network
port is needed. Chromium comes from Debian (packages chromium and chromium-driver), which
scripts/setup-test-env.sh installs; this module never installs anything and skips, saying why,
when no Chromium is found.

Set UAVPLAN_SCREENSHOT_DIR=docs/img to also write the README screenshots report-2d.png and
report-3d.png (paper-2d and paper-3d plans at the paper budget).
"""

from __future__ import annotations

import base64
import fcntl
import io
import json
import os
import select
import shutil
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers import run_main
from PIL import Image

from uavplan.model.scenario_file import load_scenario
from uavplan.optimize import algorithms

#: a browser, and the real command line to make what it shows
pytestmark = pytest.mark.e2e

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run",
         "--enable-unsafe-swiftshader"]
CANDIDATES = ("/usr/bin/chromium", "chromium", "chromium-browser", "google-chrome")
#: The strongest algorithm available, for plans that look like the README's.
ALGORITHM = next(a for a in ("cpfiba", "deba", "ba") if a in algorithms())
VIEWPORT = {"width": 1280, "height": 900, "deviceScaleFactor": 1, "mobile": False}
TIMEOUT = 90.0


def find_chromium() -> str | None:
    """Path of a Chromium binary, or None."""
    for name in CANDIDATES:
        found = shutil.which(name)
        if found:
            return found
    return None


class Chromium:
    """Headless Chromium with a minimal DevTools-protocol client over the debugging pipe."""

    def __init__(self, binary: str, profile: Path) -> None:
        to_child, self._w = os.pipe()
        self._r, from_child = os.pipe()
        # Move the child's ends above the fds 3 and 4 they will be copied onto.
        hi_in = fcntl.fcntl(to_child, fcntl.F_DUPFD_CLOEXEC, 10)
        hi_out = fcntl.fcntl(from_child, fcntl.F_DUPFD_CLOEXEC, 10)
        os.close(to_child)
        os.close(from_child)

        def onto_3_and_4() -> None:
            os.dup2(hi_in, 3)
            os.dup2(hi_out, 4)

        self.stderr_path = profile / "chromium.stderr"
        with self.stderr_path.open("wb") as err:
            self.proc = subprocess.Popen(
                [binary, *FLAGS, f"--user-data-dir={profile / 'user-data'}",
                 "--remote-debugging-pipe", "about:blank"],
                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=err,
                pass_fds=(3, 4), preexec_fn=onto_3_and_4)
        os.close(hi_in)
        os.close(hi_out)
        self._buf = b""
        self._id = 0
        self._replies: dict[int, dict[str, Any]] = {}
        self.events: list[dict[str, Any]] = []

    def _pump(self, timeout: float) -> None:
        ready, _, _ = select.select([self._r], [], [], max(0.0, timeout))
        if not ready:
            return
        chunk = os.read(self._r, 1 << 20)
        if not chunk:
            raise RuntimeError("Chromium closed the pipe: " + self.stderr_tail())
        *messages, self._buf = (self._buf + chunk).split(b"\0")
        for raw in messages:
            msg = json.loads(raw)
            if "id" in msg:
                self._replies[msg["id"]] = msg
            else:
                self.events.append(msg)

    def send(self, method: str, params: dict[str, Any] | None = None, session: str | None = None,
             timeout: float = TIMEOUT) -> dict[str, Any]:
        """Call a DevTools method and return its result (raises on a protocol error)."""
        self._id += 1
        msg: dict[str, Any] = {"id": self._id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        data = json.dumps(msg).encode() + b"\0"
        while data:
            data = data[os.write(self._w, data):]
        end = time.monotonic() + timeout
        while self._id not in self._replies:
            if time.monotonic() > end:
                raise TimeoutError(f"{method}: no reply in {timeout} s")
            self._pump(end - time.monotonic())
        reply = self._replies.pop(self._id)
        if "error" in reply:
            raise RuntimeError(f"{method}: {reply['error']}")
        return reply["result"]

    def wait_event(self, method: str, timeout: float = TIMEOUT) -> dict[str, Any]:
        """The first event of that name (waiting for it if it has not come yet)."""
        end = time.monotonic() + timeout
        while True:
            for event in self.events:
                if event["method"] == method:
                    return event
            if time.monotonic() > end:
                raise TimeoutError(f"no {method} in {timeout} s")
            self._pump(min(0.2, end - time.monotonic()))

    def stderr_tail(self) -> str:
        """The last lines Chromium wrote on stderr (for failure messages)."""
        return "\n".join(self.stderr_path.read_text(errors="replace").splitlines()[-10:])

    def close(self) -> None:
        """Ask Chromium to quit, kill it if it does not, and close the pipe."""
        try:
            self.send("Browser.close", timeout=5)
        except (OSError, RuntimeError, TimeoutError):
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        os.close(self._w)
        os.close(self._r)


class Page:
    """One tab: navigate, evaluate JavaScript, screenshot elements, collect console problems."""

    def __init__(self, browser: Chromium) -> None:
        self.browser = browser
        target = browser.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        self.session = browser.send("Target.attachToTarget",
                                    {"targetId": target, "flatten": True})["sessionId"]
        for domain in ("Page", "Runtime", "Log", "Network"):
            self.call(f"{domain}.enable")
        self.call("Emulation.setDeviceMetricsOverride", VIEWPORT)

    def call(self, method: str, params: dict[str, Any] | None = None) -> dict[str, Any]:
        """A DevTools method in this tab."""
        return self.browser.send(method, params, session=self.session)

    def open(self, url: str) -> None:
        """Navigate and wait for the load event."""
        self.call("Page.navigate", {"url": url})
        end = time.monotonic() + TIMEOUT
        while not any(e["method"] == "Page.loadEventFired" for e in self.own_events()):
            if time.monotonic() > end:
                raise TimeoutError(f"{url} did not load: " + self.browser.stderr_tail())
            self.browser._pump(0.2)

    def own_events(self) -> list[dict[str, Any]]:
        return [e for e in self.browser.events if e.get("sessionId") == self.session]

    def js(self, expression: str) -> Any:
        """Evaluate JavaScript (awaiting promises) and return its JSON value."""
        out = self.call("Runtime.evaluate", {"expression": expression, "returnByValue": True,
                                             "awaitPromise": True})
        if "exceptionDetails" in out:
            raise AssertionError(f"{expression[:80]}: {out['exceptionDetails']}")
        return out["result"].get("value")

    def wait_for(self, expression: str, timeout: float = TIMEOUT) -> Any:
        """Poll a JavaScript expression until it is truthy; then let two frames render."""
        end = time.monotonic() + timeout
        while not (value := self.js(expression)):
            if time.monotonic() > end:
                raise AssertionError(f"timed out waiting for {expression}")
            time.sleep(0.2)
        self.js("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
        return value

    def screenshot(self, selector: str) -> Image.Image:
        """A PNG screenshot of the first element matching a CSS selector, as a PIL image."""
        # Plotly's tool bar would cover the figure titles in the (README) pictures.
        self.js("document.querySelectorAll('.modebar').forEach(e => e.style.display = 'none')")
        x, y, w, h = self.js(f"(() => {{ const r = document.querySelector('{selector}')"
                             ".getBoundingClientRect(); return [r.x + scrollX, r.y + scrollY,"
                             " r.width, r.height]; })()")
        data = self.call("Page.captureScreenshot", {
            "format": "png", "captureBeyondViewport": True,
            "clip": {"x": x, "y": y, "width": w, "height": h, "scale": 1}})["data"]
        return Image.open(io.BytesIO(base64.b64decode(data))).convert("RGB")

    def console_errors(self) -> list[str]:
        """Console errors, uncaught exceptions and error log entries of this tab."""
        found = []
        for e in self.own_events():
            p = e["params"]
            if e["method"] == "Runtime.consoleAPICalled" and p["type"] in ("error", "assert"):
                found.append("console: " + " ".join(str(a.get("value", a.get("description")))
                                                    for a in p["args"]))
            elif e["method"] == "Runtime.exceptionThrown":
                found.append("exception: " + json.dumps(p["exceptionDetails"])[:300])
            elif e["method"] == "Log.entryAdded" and p["entry"]["level"] == "error":
                found.append("log: " + p["entry"]["text"])
        return found

    def requested_urls(self) -> list[str]:
        """Every URL the tab fetched (data: URIs are part of the page, not fetched)."""
        return [e["params"]["request"]["url"] for e in self.own_events()
                if e["method"] == "Network.requestWillBeSent"
                and not e["params"]["request"]["url"].startswith("data:")]


@pytest.fixture(scope="module")
def chromium(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Chromium]:
    """A running headless Chromium; the tests skip, saying why, when there is none."""
    binary = find_chromium()
    if binary is None:
        pytest.skip(f"no Chromium for the browser test (looked for {', '.join(CANDIDATES)});"
                    " install Debian's chromium and chromium-driver, e.g. as root with"
                    " scripts/setup-test-env.sh")
    browser = Chromium(binary, tmp_path_factory.mktemp("chromium"))
    try:
        yield browser
    finally:
        browser.close()


def uavplan(*args: str) -> subprocess.CompletedProcess[str]:
    """Run the real command line (its entry point, in this process)."""
    return run_main(*args)


@pytest.fixture(scope="module")
def reports(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Plan folders (paper-2d, paper-3d at the paper budget) with report.html, via the CLI."""
    out = {}
    for name in ("paper-2d", "paper-3d"):
        folder = tmp_path_factory.mktemp(name)
        done = uavplan("plan", name, "--algorithm", ALGORITHM, "--out", str(folder))
        assert done.returncode in (0, 3), done.stderr
        done = uavplan("report", str(folder))
        assert done.returncode == 0, done.stderr
        out[name] = folder
    return out


def blankness(image: Image.Image) -> tuple[float, int]:
    """Fraction of non-white pixels and the number of distinct colours."""
    a = np.asarray(image).reshape(-1, 3).astype(int)
    nonwhite = float(np.mean(np.any(a < 245, axis=1)))
    distinct = len(np.unique(a[:, 0] << 16 | a[:, 1] << 8 | a[:, 2]))
    return nonwhite, distinct


def save_for_readme(image: Image.Image, name: str) -> None:
    """Write a README screenshot when UAVPLAN_SCREENSHOT_DIR is set."""
    folder = os.environ.get("UAVPLAN_SCREENSHOT_DIR")
    if folder:
        Path(folder).mkdir(parents=True, exist_ok=True)
        image.save(Path(folder) / name, optimize=True)


RENDERED = ("(() => {{ const ids = {ids}; return ids.every(id => {{ const g ="
            " document.getElementById(id); return g && g._fullLayout &&"
            " g.querySelector('.main-svg'); }}) && {extra}; }})()")


def test_2d_report_renders_offline_without_console_errors(chromium: Chromium,
                                                          reports: dict[str, Path]) -> None:
    page = Page(chromium)
    report = reports["paper-2d"] / "report.html"
    page.open(report.as_uri())
    page.wait_for(RENDERED.format(ids='["map2d", "convergence"]', extra="true"))
    assert page.js("typeof Plotly") == "object"
    assert page.js("document.getElementById('map3d')") is None  # no 3D view for a 2D plan
    image = page.screenshot("#overview")  # map beside convergence: the README picture
    nonwhite, distinct = blankness(page.screenshot("#map2d .nsewdrag"))  # the plot area
    assert nonwhite > 0.15 and distinct > 50, (nonwhite, distinct)
    conv_nonwhite, _ = blankness(page.screenshot("#convergence .nsewdrag"))
    assert conv_nonwhite > 0.01
    # Hovering waypoint 3 of the optimised polyline shows its index.
    trace = page.js("document.getElementById('map2d').data"
                    ".findIndex(t => t.name === 'optimised polyline')")
    page.js(f"Plotly.Fx.hover('map2d', [{{curveNumber: {trace}, pointNumber: 3}}])")
    assert "waypoint 3" in page.js("document.querySelector('#map2d .hoverlayer').textContent")
    assert page.console_errors() == []
    assert page.requested_urls() == [report.as_uri()]  # nothing from the network
    save_for_readme(image, "report-2d.png")


def test_3d_report_draws_webgl_terrain_and_hover_clearance(chromium: Chromium,
                                                           reports: dict[str, Path]) -> None:
    page = Page(chromium)
    report = reports["paper-3d"] / "report.html"
    page.open(report.as_uri())
    page.wait_for(RENDERED.format(ids='["map2d", "map3d", "convergence"]',
                                  extra="document.querySelector('#map3d canvas') !== null"))
    image = page.screenshot("#map3d")
    w, h = image.size  # WebGL draws the scene and its axes: a failed context leaves it white
    nonwhite, distinct = blankness(image.crop((w // 4, h // 4, 3 * w // 4, 3 * h // 4)))
    assert nonwhite > 0.25 and distinct > 200, (nonwhite, distinct)
    assert page.js("document.querySelector('#map3d canvas').getContext('webgl') !== null"
                   " || document.querySelector('#map3d canvas').getContext('webgl2') !== null")
    # The hover data of the polyline: waypoint index, altitude and clearance above the ground.
    custom = page.js("(() => { const t = document.getElementById('map3d')._fullData"
                     ".find(t => t.name === 'optimised polyline'); const c = t.customdata;"
                     " return Array.from(c, row => Array.from(row)); })()")
    plan = json.loads((reports["paper-3d"] / "plan.json").read_text())
    path = np.array(plan["path"])
    ground = load_scenario("paper-3d").ground.height(path[:, 0], path[:, 1])
    custom = np.array(custom)
    np.testing.assert_array_equal(custom[:, 0], np.arange(len(path)))
    np.testing.assert_allclose(custom[:, 3], path[:, 2])
    np.testing.assert_allclose(custom[:, 4], path[:, 2] - ground, atol=1e-9)
    assert page.console_errors() == []
    assert page.requested_urls() == [report.as_uri()]
    save_for_readme(image, "report-3d.png")


def test_compare_report_renders_without_console_errors(chromium: Chromium,
                                                       tmp_path: Path) -> None:
    from test_report import make_real_compare_folder

    folder = make_real_compare_folder(tmp_path, "paper-2d")
    ids, images = ["convergence", "boxplot", "map2d"], 0
    assert uavplan("report", str(folder)).returncode == 0
    page = Page(chromium)
    page.open((folder / "report.html").as_uri())
    page.wait_for(RENDERED.format(ids=json.dumps(ids), extra="true"))
    for div in ids:
        nonwhite, distinct = blankness(page.screenshot(f"#{div} .nsewdrag"))
        assert nonwhite > 0.02 and distinct > 20, (div, nonwhite, distinct)
    assert page.js("document.querySelectorAll('#boxplot .box').length") == 3
    assert page.js("document.querySelectorAll('table').length") >= 3
    assert page.js("Array.from(document.images).filter(i => i.naturalWidth > 0).length") == images
    assert page.console_errors() == []
    assert page.requested_urls() == [(folder / "report.html").as_uri()]
