"""Bad input through the real command line: exit 2 and one line naming the file, key or flag;
never a traceback, a hang or a memory blow-up (issue 15, "Bad input that crashes, hangs or eats
memory"). The documented limits (uavplan.limits, docs/scenarios.md) are checked at load time."""

from __future__ import annotations

import json
import os
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import assert_user_error, run_bounded, run_cli, run_main, warnings_of

from uavplan import limits
from uavplan.experiment.store import STORE_NAME
from uavplan.model.scenario_file import builtin_path

pytestmark = pytest.mark.e2e

PAPER_2D = builtin_path("paper-2d").read_text()
PAPER_3D = builtin_path("paper-3d").read_text()
TINY = ["--population", "6", "--iterations", "2"]


def scenario(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    """A scenario file in tmp_path."""
    path = tmp_path / name
    path.write_text(text)
    return path


def straight_csv(tmp_path: Path, rows: list[str], header: str = "x,y") -> Path:
    """A path CSV with these rows."""
    path = tmp_path / "p.csv"
    path.write_text(header + "\n" + "\n".join(rows) + "\n")
    return path


# ---- numbers beyond the float range, coordinates, limits ------------------------------------

BIG = str(10 ** 400)


@pytest.mark.parametrize("old, new, key", [
    ("reference_cost = 92.737563", f"reference_cost = {BIG}", "reference_cost"),
    ("radius = 10\nfactor = 8", f"radius = {BIG}\nfactor = 8", "threat[0].radius"),
    ("start = [0, 0]", f"start = [{BIG}, 0]", "start[0]"),
    ("goal = [80, 100]", "goal = [1e300, 100]", "goal[0]"),
    ("name = \"paper-2d\"", f"origin = [{BIG}, 0]\nname = \"x\"", "origin[0]"),
    ("waypoints = 20", "waypoints = 100000000000000000000", "waypoints"),
    ("waypoints = 20", "waypoints = 1000000", "waypoints"),
    ("factor = 8", "factor = 1e308", "threat[0].factor"),
    ("reference_cost = 92.737563", "reference_cost = 92.7\n[cost]\npenalty = 1e308",
     "cost.penalty"),
    ("reference_cost = 92.737563", "reference_cost = 92.7\n[cost]\nsamples = 1000000",
     "cost.samples"),
    ("name = \"paper-2d\"", f"name = \"{'n' * 300}\"", "name"),
    ("name = \"paper-2d\"", "name = \"two\\nlines\"", "name"),
])
def test_numbers_and_strings_beyond_the_limits_name_the_key(tmp_path, old, new, key) -> None:
    assert old in PAPER_2D
    f = scenario(tmp_path, PAPER_2D.replace(old, new, 1))
    assert_user_error(run_main("info", f), str(f), key)


@pytest.mark.parametrize("old, new, key", [
    ("ceiling = 200", f"ceiling = {BIG}", "constraints.ceiling"),
    ("height = 130", f"height = {BIG}", "terrain.peak[0].height"),
    ("spread = [9, 9]", "spread = 5e-324", "terrain.peak[0].spread"),
    ("spread = [9, 9]", "spread = [9, 1e-9]", "terrain.peak[0].spread"),
])
def test_3d_keys_beyond_the_limits_name_the_key(tmp_path, old, new, key) -> None:
    assert old in PAPER_3D
    f = scenario(tmp_path, PAPER_3D.replace(old, new, 1))
    assert_user_error(run_main("plan", f, *TINY), str(f), key)


def test_values_at_the_limits_run_without_runtime_warnings(tmp_path) -> None:
    """penalty, factor and fuel weights at their documented limits: a real process exits 0 or 3
    and prints no RuntimeWarning (nothing overflows)."""
    text = PAPER_2D.replace("factor = 8", f"factor = {limits.MAX_WEIGHT:g}")
    text += (f"\n[cost]\npenalty = {limits.MAX_PENALTY:g}\nfuel_per_length ="
             f" {limits.MAX_WEIGHT:g}\nhover_energy = {limits.MAX_WEIGHT:g}\n")
    f = scenario(tmp_path, text)
    proc = run_cli("plan", f, *TINY, "-a", "ba", "--json")
    assert proc.returncode in (0, 3) and warnings_of(proc.stderr) == "", proc.stderr
    out = json.loads(proc.stdout, parse_constant=lambda c: pytest.fail(f"JSON has {c}"))
    assert np.isfinite(out["cost"]["total"])


# ---- files that are not regular files, long names, rasters -----------------------------

@pytest.fixture
def fifo(tmp_path: Path) -> Path:
    path = tmp_path / "fifo.toml"
    os.mkfifo(path)
    return path


@pytest.mark.parametrize("what", ["/dev/zero", "fifo", "folder"])
def test_only_regular_files_are_read(tmp_path, fifo, what) -> None:
    """/dev/zero, a FIFO or a folder as the scenario, --path or PLAN.json: refused before
    anything is read (no hang, no MemoryError)."""
    given = {"/dev/zero": "/dev/zero", "fifo": str(fifo), "folder": str(tmp_path)}[what]
    reason = "is a folder" if what == "folder" else "not a regular file"
    assert_user_error(run_main("info", given), given, reason)
    assert_user_error(run_main("evaluate", "paper-2d", "--path", given), given, reason)
    assert_user_error(run_main("export", given, "--format", "plan"), given, reason)


def test_a_5000_character_source_and_name(tmp_path) -> None:
    f = scenario(tmp_path, PAPER_3D.replace('kind = "peaks"', f'kind = "raster"\nsource = '
                                            f'"{"d" * 5000}.tif"').split("\n[[terrain.peak]]")[0]
                 .replace("base = 0\n", ""))
    proc = run_main("info", f)
    assert_user_error(proc, "terrain.source")
    assert len(proc.stderr) < 400  # the long name is shortened in the message
    assert_user_error(run_main("info", "x" * 5000 + ".toml"), "cannot read scenario file")


def _geotiff(tmp_path: Path, z: np.ndarray, transform: tuple) -> Path:
    import rasterio
    from rasterio.transform import Affine

    path = tmp_path / "dem.tif"
    with rasterio.open(path, "w", driver="GTiff", height=z.shape[0], width=z.shape[1], count=1,
                       dtype="float32", crs="EPSG:32617", transform=Affine(*transform)) as dst:
        dst.write(z.astype(np.float32), 1)
    return path


RASTER_3D = """start = [20, 20, 150]
goal = [380, 380, 150]
area = [[10, 390], [10, 390]]
[constraints]
ceiling = 300
[terrain]
kind = "raster"
source = "dem.tif"
"""


def test_a_singular_geotransform_is_refused(tmp_path) -> None:
    pytest.importorskip("rasterio")
    _geotiff(tmp_path, np.full((40, 40), 100.0), (10, 0, 0, 10, 0, 400))  # rows along columns
    f = scenario(tmp_path, RASTER_3D)
    assert_user_error(run_main("info", f), "dem.tif", "singular")


def test_infinite_cells_are_nodata(tmp_path) -> None:
    pytest.importorskip("rasterio")
    z = np.full((40, 40), 100.0)
    z[20, 20], z[5, 5] = np.inf, -np.inf
    _geotiff(tmp_path, z, (10, 0, 0, 0, -10, 400))
    assert_user_error(run_main("info", scenario(tmp_path, RASTER_3D)), "dem.tif",
                      "touches 2 nodata cell(s)")
    z = np.full((60, 60), 100.0)
    z[59, 59] = np.inf  # far outside the area: harmless
    _geotiff(tmp_path, z, (10, 0, 0, 0, -10, 400))
    assert run_main("info", scenario(tmp_path, RASTER_3D)).returncode == 0


# ---- enclosed start: detected before any work --------------------------------------------

RING = "start = [50, 50]\ngoal = [95, 95]\narea = [[0, 100], [0, 100]]\n" + "".join(
    f"[[threat]]\ncenter = [{50 + 20 * np.cos(a):.6f}, {50 + 20 * np.sin(a):.6f}]\nradius = 9\n"
    f"factor = 1\n" for a in np.linspace(0, 2 * np.pi, 8, endpoint=False))


def test_an_enclosed_start_is_refused_before_any_work(tmp_path) -> None:
    f = scenario(tmp_path, RING)
    out = tmp_path / "cmp"
    proc = run_main("compare", f, "--runs", "3", "--algorithms", "ba", *TINY, "--out", out)
    assert_user_error(proc, "no collision-free path", "start (50, 50) is enclosed", "threat[")
    assert not out.exists()  # no store, no run
    assert_user_error(run_main("plan", f, *TINY, "--out", tmp_path / "p"), "enclosed")
    assert not (tmp_path / "p").exists()
    # the same ring with a gap lets the path out
    gap = scenario(tmp_path, RING.replace("radius = 9", "radius = 6"), "gap.toml")
    assert run_main("plan", gap, *TINY, "--json").returncode in (0, 3)


def test_an_enclosed_goal_in_3d_by_cylinders(tmp_path) -> None:
    text = ("start = [95, 95, 100]\ngoal = [50, 50, 100]\narea = [[0, 100], [0, 100]]\n"
            "[constraints]\nceiling = 200\n" + RING.split("area = [[0, 100], [0, 100]]\n")[1])
    assert_user_error(run_main("plan", scenario(tmp_path, text), *TINY), "goal (50, 50)",
                      "cylinders")


# ---- flags ------------------------------------------------------------------------------

@pytest.mark.parametrize("args, flag", [
    (["plan", "paper-2d", "--seed", "-1"], "--seed"),
    (["plan", "paper-2d", "--seed", str(-2 ** 63)], "--seed"),
    (["plan", "paper-2d", "--seed", str(2 ** 64)], "--seed"),
    (["compare", "paper-2d", "--seed", str(2 ** 64), "--out", "x"], "--seed"),
    (["compare", "paper-2d", "--seed", str(2 ** 63 - 1), "--runs", "2", "--out", "x"], "--seed"),
    (["plan", "paper-2d", "--population", str(2 ** 64)], "--population"),
    (["plan", "paper-2d", "--population", "100000", "--waypoints", "1000"], "--population"),
    (["compare", "paper-2d", "--runs", str(2 ** 62), "--out", "x"], "--runs"),
    (["compare", "paper-2d", "--workers", "100000", "--out", "x"], "--workers"),
    (["plan", "paper-2d", "--waypoints", "1000000"], "--waypoints"),
    (["plan", "paper-2d", "--variant", "paper", "-a", "ba"], "--variant"),
    (["plan", "paper-2d", "--variant", "improved", "-a", "cpfiba:paper"], "--variant"),
    (["plan", "paper-2d", "-a", "deba", "--population", "3"], "--population"),
    (["compare", "paper-2d", "--algorithms", "ba:paper", "--out", "x"], "--algorithms"),
    (["plan", "paper-2d", "--out", "o", "--export", "", "--origin", "1,2"], "--export"),
    (["plan", "paper-2d", "--out", "o", "--export", "plan", "--origin", "90,0"], "--origin"),
    (["plan", "paper-2d", "--origin", "45,7"], "--origin"),
    (["plan", "paper-2d", "--altitude", "60"], "--altitude"),
    (["plan", "paper-2d", "--out", "o", "--export", "plan", "--origin", "1,2",
      "--altitude", "-1e308"], "--altitude"),
    (["plan", "paper-2d", "--out", "o", "--export", "plan", "--origin", "1,2",
      "--altitude", "nan"], "--altitude"),
    (["compare", "--report-only", "--out", "x", "--runs", "3"], "--runs"),
])
def test_bad_flags_name_the_flag_before_any_work(tmp_path, args, flag) -> None:
    proc = run_main(*args, cwd=tmp_path)
    assert_user_error(proc, flag)
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_tasks_are_made_lazily() -> None:
    """A campaign of a million runs holds no task list: tasks() is an iterator."""
    from uavplan.experiment.campaign import make_campaign

    campaign = make_campaign("paper-2d", ["ba"], runs=limits.MAX_RUNS)
    tasks = campaign.tasks()
    assert iter(tasks) is tasks and next(tasks).seed == 0 and next(tasks).seed == 1


# ---- output paths ------------------------------------------------------------------------

@pytest.mark.parametrize("out, reason", [
    ("afile/sub", "Not a directory"),
    ("/dev/null", "exists and is not a folder"),
    ("n" * 300, "File name too long"),
])
def test_unwritable_outputs_are_one_line(tmp_path, out, reason) -> None:
    (tmp_path / "afile").write_text("")
    for args in (["plan", "paper-2d", *TINY, "--out", out],
                 ["compare", "paper-2d", "--algorithms", "ba", "--runs", "1", *TINY,
                  "--out", out, "-q"]):
        assert_user_error(run_main(*args, cwd=tmp_path), "--out", reason)
    plan = tmp_path / "p"
    assert run_main("plan", "paper-2d", *TINY, "--out", plan).returncode in (0, 3)
    assert_user_error(run_main("export", plan / "plan.json", "--format", "plan", "--origin",
                               "1,2", "--out", out, cwd=tmp_path), reason)
    assert_user_error(run_main("report", "/dev/null"), "not a folder")


def _mount_tmpfs(folder: Path, size: str, readonly: bool = False) -> None:
    """A small tmpfs at folder (skips the test where mounting is not allowed)."""
    folder.mkdir()
    opts = f"size={size}" + (",ro" if readonly else "")
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(folder)],
                          capture_output=True)
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {proc.stderr.decode().strip()}")


@pytest.fixture
def mounts():
    """Folders mounted by the test, unmounted after it."""
    done: list[Path] = []
    yield done
    for folder in done:
        subprocess.run(["umount", "-l", str(folder)], capture_output=True)


def test_a_read_only_folder_is_one_line(tmp_path, mounts) -> None:
    ro = tmp_path / "ro"
    _mount_tmpfs(ro, "1m", readonly=True)
    mounts.append(ro)
    for args in (["plan", "paper-2d", *TINY, "--out", ro],
                 ["plan", "paper-2d", *TINY, "--out", ro / "sub"],
                 ["compare", "paper-2d", "--algorithms", "ba", "--runs", "1", *TINY,
                  "--out", ro, "-q"],
                 ["report", ro]):
        proc = run_main(*args)
        assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
        assert "Read-only file system" in proc.stderr or "no plan folder" in proc.stderr \
            or "not a plan folder" in proc.stderr


def test_a_full_disk_is_one_line_and_the_store_stays_intact(tmp_path, mounts) -> None:
    """compare on a filling disk stops with SQLite's real reason ('database or disk is full',
    not 'cannot rollback'); every committed run is still in a consistent store; plan, export
    and report say which file could not be written."""
    disk = tmp_path / "disk"
    _mount_tmpfs(disk, "160k")
    mounts.append(disk)
    proc = run_main("compare", "paper-2d", "--algorithms", "ba", "--runs", "60", *TINY,
                    "--out", disk / "c", "-q")
    assert_user_error(proc, STORE_NAME, "database or disk is full")
    assert "rollback" not in proc.stderr
    with sqlite3.connect(disk / "c" / STORE_NAME) as db:
        assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        stored = db.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
    assert 0 < stored < 60
    proc = run_main("plan", "paper-2d", *TINY, "--out", disk / "p")
    assert proc.returncode == 2 and "No space left on device" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_a_full_store_without_a_mount(tmp_path, monkeypatch) -> None:
    """The same on any machine: SQLite's max_page_count makes the store 'full'."""
    real = sqlite3.connect

    def small(*args, **kwargs):
        db = real(*args, **kwargs)
        db.execute("PRAGMA max_page_count = 12")
        return db

    monkeypatch.setattr(sqlite3, "connect", small)
    proc = run_main("compare", "paper-2d", "--algorithms", "ba", "--runs", "40", *TINY,
                    "--out", tmp_path / "c", "-q")
    monkeypatch.undo()
    assert_user_error(proc, "database or disk is full")
    with sqlite3.connect(tmp_path / "c" / STORE_NAME) as db:
        assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"


def test_a_failed_write_leaves_no_partial_file(tmp_path, monkeypatch) -> None:
    from uavplan import files

    def full(*args):
        raise OSError(28, "No space left on device")

    (tmp_path / "a.txt").write_text("old")
    monkeypatch.setattr(files.os, "replace", full)
    with pytest.raises(files.UserError, match="a.txt: cannot write: No space left on device"):
        files.write_atomic(tmp_path / "a.txt", "new")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]
    assert (tmp_path / "a.txt").read_text() == "old"


# ---- path CSV and plan.json --------------------------------------------------------------

def test_path_csv_edge_cases(tmp_path) -> None:
    long = straight_csv(tmp_path, ["0,0", "1" * 140_000 + ",1", "80,100"])
    assert_user_error(run_main("evaluate", "paper-2d", "--path", long), "malformed CSV",
                      "field larger than field limit")
    huge = straight_csv(tmp_path, ["0,0", "1e+308,1e+308", "80,100"])
    assert_user_error(run_main("evaluate", "paper-2d", "--path", huge, "--json"), "row 3",
                      "finite and within")
    bom = tmp_path / "bom.csv"
    bom.write_bytes("\ufeffx,y\n0,0\n80,100\n".encode())
    proc = run_main("evaluate", "paper-2d", "--path", bom, "--json")
    assert proc.returncode == 0 and json.loads(proc.stdout)["path_length"] > 128


def test_json_never_carries_nan_or_infinity(tmp_path) -> None:
    far = limits.MAX_COORDINATE
    f = scenario(tmp_path, PAPER_2D.replace("goal = [80, 100]", f"goal = [{far:g}, 100]")
                 .replace("waypoints = 20", "area = [[-1, 1e9], [-1e9, 1e9]]\nwaypoints = 20"))
    path = straight_csv(tmp_path, ["0,0", f"{far / 2:g},-1e9", f"{far:g},100"])
    proc = run_cli("evaluate", f, "--path", path, "--json")
    assert proc.returncode == 0 and warnings_of(proc.stderr) == "", proc.stderr
    json.loads(proc.stdout, parse_constant=lambda c: pytest.fail(f"JSON has {c}"))


@pytest.fixture(scope="module")
def plan_json(tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("plan")
    assert run_main("plan", "paper-2d", *TINY, "--out", out).returncode in (0, 3)
    return json.loads((out / "plan.json").read_text())


@pytest.mark.parametrize("edit, fragment", [
    (lambda d: (d.pop("scenario_file"), d.update(scenario="paper-3d")),
     "path: expected a list of at least 2 points of 3 coordinates"),
    (lambda d: d.update(scenario_file=["x"]), "scenario_file: must be a string"),
    (lambda d: d.update(smoothed=None), "smoothed: must be an object"),
    (lambda d: d.update(waypoints=10 ** 400), "waypoints: must be an integer"),
    (lambda d: d["path"].insert(1, [10 ** 400, 0]), "path: expected a list"),
    (lambda d: d.update(seed=10 ** 400), "seed: must be a finite number"),
])
def test_an_edited_plan_json_is_one_line(tmp_path, plan_json, edit, fragment) -> None:
    data = json.loads(json.dumps(plan_json))
    edit(data)
    f = tmp_path / "plan.json"
    f.write_text(json.dumps(data))
    assert_user_error(run_main("export", f, "--format", "plan", "--origin", "1,2"), str(f),
                      fragment)


# ---- campaign stores ---------------------------------------------------------------------

@pytest.fixture(scope="module")
def store(tmp_path_factory) -> Path:
    """A finished two-algorithm campaign (BA and DEBA)."""
    out = tmp_path_factory.mktemp("store")
    proc = run_main("compare", "paper-2d", "--algorithms", "ba,deba", "--runs", "2", *TINY,
                    "--out", out, "-q")
    assert proc.returncode == 0, proc.stderr
    return out


def _damaged(store: Path, tmp_path: Path, how: str) -> Path:
    """A copy of the store, checkpointed and damaged in one way."""
    folder = tmp_path / how
    folder.mkdir()
    with sqlite3.connect(store / STORE_NAME) as src, sqlite3.connect(folder / STORE_NAME) as dst:
        src.backup(dst)
    path = folder / STORE_NAME
    with sqlite3.connect(path) as db:
        if how == "settings":
            db.execute("UPDATE meta SET value = '{not json' WHERE key = 'settings'")
        elif how == "history":
            db.execute("UPDATE runs SET history = '[1, 2' WHERE seed = 0")
        elif how == "table":
            db.execute("DROP TABLE runs")
            db.execute("CREATE TABLE runs (a, b)")
        elif how == "population":  # the throwaway campaign of the issue: DEBA at N = 2
            settings = json.loads(db.execute("SELECT value FROM meta").fetchone()[0])
            db.execute("UPDATE meta SET value = ?", (json.dumps({**settings, "population": 2}),))
    if how == "flipped":
        data = bytearray(path.read_bytes())
        for i in range(100, len(data), 97):
            data[i] ^= 0xFF
        path.write_bytes(bytes(data))
    elif how == "empty":
        path.write_bytes(b"")
    return folder


@pytest.mark.parametrize("how, fragment", [
    ("flipped", "corrupted"),
    ("settings", "settings are not valid JSON"),
    ("history", "seed 0) is corrupted"),
    ("table", "its runs table has the columns a, b"),
    ("empty", "empty file, not a campaign store"),
])
def test_a_damaged_store_is_one_line_and_force_starts_over(store, tmp_path, how,
                                                           fragment) -> None:
    folder = _damaged(store, tmp_path, how)
    before = (folder / STORE_NAME).read_bytes()
    assert_user_error(run_main("compare", "--report-only", "--out", folder), fragment)
    again = ["compare", "paper-2d", "--algorithms", "ba,deba", "--runs", "2", *TINY,
             "--out", folder, "-q"]
    proc = run_main(*again)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1
    assert (folder / STORE_NAME).read_bytes() == before  # never silently started over
    if how != "history":
        assert "--force" in proc.stderr
    assert run_main(*again, "--force").returncode == 0
    assert (folder / (STORE_NAME + ".old")).read_bytes() == before
    assert (folder / "runs.csv").read_text().count("\n") == 5


def test_report_only_on_a_store_with_deba_at_population_2(store, tmp_path) -> None:
    folder = _damaged(store, tmp_path, "population")
    proc = run_main("compare", "--report-only", "--out", folder)
    assert proc.returncode == 0, proc.stderr
    assert "population N = 2" in (folder / "summary.md").read_text()


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs Linux /proc")
def test_workers_exit_when_the_parent_is_killed(tmp_path) -> None:
    """kill -9 of only the parent of `compare --workers 2`: its workers exit within seconds."""
    import signal
    import time

    command = [sys.executable, "-m", "uavplan", "compare", "paper-2d", "--algorithms",
               "ba,deba", "--population", "30", "--iterations", "300", "--runs", "5",
               "--workers", "2", "--out", str(tmp_path / "c"), "-q"]
    proc = subprocess.Popen(command, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    workers: list[int] = []
    try:
        deadline = time.monotonic() + 60
        while len(workers) < 2 and time.monotonic() < deadline:
            children = Path(f"/proc/{proc.pid}/task/{proc.pid}/children").read_text().split()
            workers = [int(c) for c in children
                       if b"spawn_main" in Path(f"/proc/{c}/cmdline").read_bytes()]
            time.sleep(0.05)
        assert len(workers) == 2, "no pool workers started"
        os.kill(proc.pid, signal.SIGKILL)  # only the parent
        proc.wait()
        deadline = time.monotonic() + 5

        def alive(pid: int) -> bool:
            try:
                state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
            except (FileNotFoundError, ProcessLookupError):
                return False
            return state != "Z"

        while any(alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not any(alive(w) for w in workers), "workers outlived their parent"
    finally:
        for pid in [proc.pid, *workers]:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


# ---- reasonable sizes work, in bounded memory ---------------------------------------------

def test_reasonable_sizes_work_in_bounded_memory(tmp_path) -> None:
    """10⁴ threats, a 10⁵-row path, 10³ peaks and 10³ waypoints, each under a 1.5 GB cap."""
    rng = np.random.default_rng(0)
    centers = rng.uniform(5, 995, (10_000, 2))
    keep = (np.hypot(*centers.T) > 10) & (np.hypot(*(centers - 1000).T) > 10)
    threats = "".join(f"[[threat]]\ncenter = [{x:.3f}, {y:.3f}]\nradius = 0.8\nfactor = 1\n"
                      for x, y in centers[keep])
    many = scenario(tmp_path, "start = [0, 0]\ngoal = [1000, 1000]\narea = [[0, 1000], [0, 1000]]"
                              "\n" + threats, "many.toml")
    proc = run_bounded(["plan", str(many), *TINY, "-a", "ba", "--json"], tmp_path)
    assert proc.returncode in (0, 3) and warnings_of(proc.stderr) == "", proc.stderr[-500:]
    t = np.linspace(0.0, 1.0, 100_000)
    rows = [f"{80 * v!r},{100 * v!r}" for v in t.tolist()]
    long_path = straight_csv(tmp_path, rows)
    proc = run_bounded(["evaluate", "paper-2d", "--path", str(long_path), "--json"], tmp_path)
    assert proc.returncode == 0 and json.loads(proc.stdout)["path_length"] > 128
    peaks = "".join(f"[[terrain.peak]]\ncenter = [{x:.2f}, {y:.2f}]\nheight = 20\nspread = 6\n"
                    for x, y in rng.uniform(0, 100, (1000, 2)))
    hills = scenario(tmp_path, PAPER_3D.replace("ceiling = 200", "ceiling = 2000")
                     .replace("[100, 100, 100]", "[100, 100, 1500]")
                     .replace("[0, 0, 100]", "[0, 0, 1500]") + peaks, "hills.toml")
    proc = run_bounded(["plan", str(hills), *TINY, "--json"], tmp_path)
    assert proc.returncode in (0, 3) and warnings_of(proc.stderr) == "", proc.stderr[-500:]
    proc = run_bounded(["plan", "paper-2d", "--waypoints", "1000", *TINY, "--json"], tmp_path)
    assert proc.returncode in (0, 3) and len(json.loads(proc.stdout)["path"]) == 1002


@pytest.mark.filterwarnings("ignore::rasterio.errors.NotGeoreferencedWarning")
def test_a_raster_without_geotransform_is_one_line(tmp_path) -> None:
    """rasterio's NotGeoreferencedWarning never reaches stderr: one line says what is wrong."""
    rasterio = pytest.importorskip("rasterio")
    from rasterio.transform import Affine

    with rasterio.open(tmp_path / "dem.tif", "w", driver="GTiff", height=40, width=40, count=1,
                       dtype="float32", crs="EPSG:32617", transform=Affine(0, 0, 0, 0, 0, 0)
                       ) as dst:
        dst.write(np.zeros((40, 40), np.float32), 1)
    f = scenario(tmp_path, RASTER_3D)
    assert_user_error(run_cli("info", f), "dem.tif", "no geotransform")


def test_messages_stay_on_one_line_whatever_they_quote(tmp_path) -> None:
    odd = tmp_path / "two\nlines.toml"
    odd.write_text(PAPER_2D.replace("radius = 10", "raduis = 10", 1))
    assert_user_error(run_main("info", odd), "raduis")
