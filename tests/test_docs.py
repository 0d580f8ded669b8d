"""The docs match the program: what README.md and docs/*.md say a command prints or writes is
what it prints or writes, through the real command line."""

from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
from helpers import run_main

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
QUICK = ("--population", "10", "--iterations", "2")

#: A 2D scenario whose only way from start to goal crosses a zone without a height band.
WALL = """name = "wall"
start = [0, 0]
goal = [100, 0]
area = [[-10, 110], [-50, 50]]
origin = [36.6, -84.2]
waypoints = 4

[[zone]]
name = "wall"
polygon = [[45, -60], [55, -60], [55, 60], [45, 60]]
"""


@pytest.mark.e2e
def test_reference_names_how_it_found_the_path_once() -> None:
    """`found by restart (seed 0)`, not `restart (seed 0) (seed 0)`."""
    proc = run_main("reference", "paper-2d", "--restarts", "1", "--evals", "1500")
    assert proc.returncode == 0, proc.stderr
    (line,) = [ln for ln in proc.stdout.splitlines() if ln.startswith("found by")]
    assert re.fullmatch(r"found by {7}(seed route \d+ \([^()]+\)|restart \(seed \d+\));"
                        r" polish improved \S+ -> \S+", line), line


@pytest.mark.e2e
def test_2d_metrics_have_no_climb_or_clearance(tmp_path: Path) -> None:
    """docs/outputs.md: null where a metric does not apply (2D: no clearance or climb), in the
    JSON of `plan --json` and in plan.json."""
    proc = run_main("plan", "paper-2d", *QUICK, "--json", "--out", tmp_path)
    assert proc.returncode in (0, 3), proc.stderr
    for metrics in (json.loads(proc.stdout)["metrics"],
                    json.loads((tmp_path / "plan.json").read_text())["metrics"]):
        assert metrics["max_climb_deg"] is None and metrics["min_clearance_m"] is None
        assert metrics["flight_time_s"] > 0
    text = (ROOT / "docs" / "outputs.md").read_text()
    assert "null where they do not apply (2D: no clearance or climb)" in text


@pytest.mark.e2e
def test_speed_sets_the_flight_time_and_says_so(tmp_path: Path) -> None:
    """`plan --export ... --speed 12`: the metrics are at 12 m/s (text line, --json and
    plan.json), as is the mission's cruise speed."""
    args = ("plan", "paper-2d", *QUICK, "--out", tmp_path, "--export", "plan",
            "--origin", "36.6,-84.2", "--speed", "12")
    proc = run_main(*args, "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["metrics"]["flight_time_s"] == pytest.approx(out["flown"]["path_length"] / 12,
                                                            rel=1e-12)
    saved = json.loads((tmp_path / "plan.json").read_text())
    assert saved["metrics"]["flight_time_s"] == out["metrics"]["flight_time_s"]
    mission = json.loads((tmp_path / "mission.plan").read_text())["mission"]
    assert mission["cruiseSpeed"] == 12.0
    text = run_main(*args)
    (line,) = [ln for ln in text.stdout.splitlines() if ln.startswith("metrics ")]
    assert line.startswith(f"metrics      flight {out['metrics']['flight_time_s']:.1f} s at"
                           f" 12 m/s, "), line


@pytest.mark.e2e
def test_a_path_into_an_unbanded_zone_is_not_said_to_pass_under_or_over(tmp_path: Path) -> None:
    """A 2D path through a zone (no height band) enters it: the export calls the path
    INFEASIBLE and does not say it passes under or over the zone."""
    scenario = tmp_path / "wall.toml"
    scenario.write_text(WALL)
    proc = run_main("plan", scenario, *QUICK, "--out", tmp_path / "out", "--export", "plan",
                    "--allow-infeasible", "--json")
    assert proc.returncode == 3, proc.stderr
    out = json.loads(proc.stdout)
    assert out["violations"]["no_fly"] > 0 and out["export"]["fence_crossed"] == []
    assert "INFEASIBLE" in proc.stderr and "under or over" not in proc.stderr


# ---- every code block of README.md and docs/*.md runs, each on its own from an empty folder

#: Before a block: `<!-- not run: why -->` leaves it out of test_every_doc_block_runs.
NOT_RUN = re.compile(r"<!-- not run: (.+?) -->")
#: The install and test commands of the README: run by CI (.ci/run), checked against it here.
SETUP = (re.compile(r"python -m venv \.venv"),
         re.compile(r"(\.venv/bin/)?python -m pip install .*"),
         re.compile(r"scripts/setup-test-env\.sh"),
         re.compile(r"\.venv/bin/python -m pytest"))


@dataclass(frozen=True)
class Block:
    """A fenced code block of a doc: its language, text, where it starts and why it is not
    run (None: it is)."""

    doc: str
    line: int
    language: str
    text: str
    not_run: str | None

    @property
    def name(self) -> str:
        return f"{self.doc}:{self.line}"


def doc_blocks(path: Path) -> list[Block]:
    """The fenced code blocks of a Markdown file, each with the marker before it."""
    lines = path.read_text(encoding="utf-8").splitlines()
    blocks, k = [], 0
    while k < len(lines):
        fence = re.match(r"^```(\S*)\s*$", lines[k])
        if fence is None:
            k += 1
            continue
        end = next(j for j in range(k + 1, len(lines)) if lines[j].startswith("```"))
        before = next((ln for ln in reversed(lines[:k]) if ln.strip()), "")
        marker = NOT_RUN.fullmatch(before.strip())
        blocks.append(Block(str(path.relative_to(ROOT)), k + 1, fence.group(1),
                            "\n".join(lines[k + 1:end]) + "\n",
                            marker.group(1) if marker else None))
        k = end + 1
    return blocks


ALL_BLOCKS = [b for doc in DOCS for b in doc_blocks(doc)]
#: Python and shell blocks; blocks without a language are expected output, TOML a file's text.
CODE = [b for b in ALL_BLOCKS if b.language in ("python", "bash")]


def shell_commands(text: str) -> list[list[str] | tuple[str, str]]:
    """The commands of a bash block, in order: argv lists, or ("python-stdin", script) for a
    `python - <<'EOF'` here-document. Comments dropped, `&&` chains split."""
    lines, out, k = text.splitlines(), [], 0
    while k < len(lines):
        line = lines[k].split(" #")[0].strip() if not lines[k].lstrip().startswith("#") else ""
        k += 1
        here = re.fullmatch(r"python - <<'(\w+)'", line)
        if here:
            end = lines.index(here.group(1), k)
            out.append(("python-stdin", "\n".join(lines[k:end]) + "\n"))
            k = end + 1
        elif line:
            out += [shlex.split(part) for part in line.split(" && ")]
    return out


def runnable(argv: list[str]) -> list[str] | None:
    """The argv to run for a doc command (uavplan and python through this interpreter); None
    for the README's install and test commands; AssertionError for anything else."""
    if argv[0] in ("uavplan", ".venv/bin/uavplan"):
        return [sys.executable, "-m", "uavplan", *argv[1:]]
    if any(p.fullmatch(shlex.join(argv)) for p in SETUP):
        return None
    if argv[:2] == ["python", "-c"]:
        return [sys.executable, *argv[1:]]
    raise AssertionError(f"{shlex.join(argv)}: not a command the docs test runs; mark the"
                         f" block `<!-- not run: why -->`")


def run_block(block: Block, folder: Path) -> list[subprocess.CompletedProcess]:
    """Run a block in ``folder`` as a user would from there, with this checkout's package."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        p for p in (str(ROOT / "src"), os.environ.get("PYTHONPATH", "")) if p)}
    env.pop("UAVPLAN_SCREENSHOT_DIR", None)

    def run(argv: list[str], stdin: str | None = None) -> subprocess.CompletedProcess:
        return subprocess.run(argv, cwd=folder, env=env, input=stdin, capture_output=True,
                              text=True, timeout=300)

    if block.language == "python":
        return [run([sys.executable, "-"], block.text)]
    done = []
    for command in shell_commands(block.text):
        if isinstance(command, tuple):
            done.append(run([sys.executable, "-"], command[1]))
        elif (argv := runnable(command)) is not None:
            done.append(run(argv))
        if done and done[-1].returncode != 0:
            break
    return done


@pytest.fixture(scope="module")
def block_runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, list]]:
    """Every runnable block, run once in its own empty folder: (the folder, its runs)."""
    runs = {}
    for b in CODE:
        if b.not_run is None:
            folder = tmp_path_factory.mktemp("block")
            runs[b.name] = (folder, run_block(b, folder))
    return runs


@pytest.mark.e2e
@pytest.mark.parametrize("block", [b for b in CODE if b.not_run is None], ids=lambda b: b.name)
def test_every_doc_block_runs(block: Block, block_runs: dict[str, tuple[Path, list]]) -> None:
    """Each Python block and each bash block's commands exit 0 from an empty folder."""
    for proc in block_runs[block.name][1]:
        assert proc.returncode == 0, (proc.args, proc.stdout[-2000:], proc.stderr[-2000:])
        assert "Traceback" not in proc.stderr, proc.stderr[-2000:]


def test_few_blocks_are_left_out_and_each_says_why() -> None:
    """The blocks not run are the long benchmarks, each marked with its reason."""
    left_out = {b.name: b.not_run for b in CODE if b.not_run is not None}
    assert len(left_out) <= 4, left_out
    assert all(len(why) >= 10 for why in left_out.values()), left_out
    assert len(CODE) - len(left_out) >= 8
    for b in ALL_BLOCKS:  # a marker is only for a block that would run
        assert b.not_run is None or b.language in ("python", "bash"), b.name


def test_ci_runs_the_readme_test_command() -> None:
    """.ci/run's command is the README's test command, a fresh .venv (git-ignored) with the
    latest versions pyproject allows; the quick start installs into the same .venv."""
    readme = [b for b in ALL_BLOCKS if b.doc == "README.md" and b.language == "bash"]
    (test,) = [b.text.strip() for b in readme if "pytest" in b.text]
    ci = (ROOT / ".ci" / "run").read_text().strip().splitlines()[-1]
    assert ci == test
    assert test.startswith("python -m venv .venv && .venv/bin/python -m pip install --upgrade")
    assert "scripts/setup-test-env.sh" in test and test.endswith(".venv/bin/python -m pytest")
    quick = readme[0].text.strip()
    assert quick.startswith("python -m venv .venv && .venv/bin/python -m pip install --upgrade")
    assert ".venv/" in (ROOT / ".gitignore").read_text().splitlines()


def readme_block(needle: str, runs: dict[str, tuple[Path, list]]) -> tuple[Path, list]:
    """The folder and runs of the one README block that holds ``needle``."""
    (name,) = [b.name for b in CODE if b.doc == "README.md" and needle in b.text]
    return runs[name]


@pytest.mark.e2e
def test_jacksboro_airspace_exports_as_the_docs_say(block_runs) -> None:
    """README: the path flies under the 500–650 m polygon and the export warns so;
    docs/airspace.md: 3 + 1 fence polygons and 3 circles, the .plan's circle is `threat 3`."""
    folder, (proc,) = readme_block("plan jacksboro-airspace", block_runs)
    assert "passes under or over Airport approach, whose geofence items" in proc.stderr
    fence = json.loads((folder / "out" / "jba" / "mission.plan").read_text())["geoFence"]
    assert len(fence["polygons"]) == 4 and len(fence["circles"]) == 3
    circle = json.loads((ROOT / "src" / "uavplan" / "scenarios" / "jacksboro-airspace.plan")
                        .read_text())["geoFence"]["circles"][0]["circle"]
    assert fence["circles"][2]["circle"]["center"] == pytest.approx(circle["center"], abs=1e-7)
    features = json.loads((folder / "out" / "jba" / "path.geojson").read_text())["features"]
    (third,) = [f for f in features if f["properties"]["name"] == "threat 3"]
    assert third["properties"]["radius_m"] == circle["radius"]
    lon, lat = zip(*third["geometry"]["coordinates"][0], strict=True)
    assert (sum(lat[:-1]) / len(lat[:-1]), sum(lon[:-1]) / len(lon[:-1])) == pytest.approx(
        tuple(circle["center"]), abs=1e-6)
    text = (ROOT / "docs" / "airspace.md").read_text()
    assert "fence circle is thus\n`threat 3`" in text


def help_flags(*command: str) -> set[str]:
    """The --flags that `uavplan COMMAND --help` lists."""
    proc = run_main(*command, "--help")
    assert proc.returncode == 0, proc.stderr
    return set(re.findall(r"(?<![\w-])--[a-z][a-z0-9-]*", proc.stdout))


def commands() -> list[str]:
    """The commands `uavplan --help` lists."""
    proc = run_main("--help")
    return re.findall(r"^  ([a-z]+)  ", proc.stdout.split("Commands:")[1], re.M)


def test_every_command_is_in_the_readme_table() -> None:
    table = {m for m in re.findall(r"^\| `uavplan ([a-z]+)", (ROOT / "README.md").read_text(),
                                   re.M)}
    assert table and set(commands()) == table


def test_every_builtin_scenario_is_documented() -> None:
    from uavplan.model.scenario_file import builtin_names

    names = builtin_names()
    assert "jacksboro-airspace" in names
    listing = run_main("scenarios").stdout
    for name in names:
        assert re.search(rf"^{re.escape(name)} ", listing, re.M), name
        for doc in ("README.md", "docs/scenarios.md"):
            assert f"`{name}`" in (ROOT / doc).read_text(), (doc, name)


#: A command that flags follow on a line: `uavplan CMD`, `CMD --…` in code, or a bench tool.
CONTEXT = re.compile(r"`?(?:\.venv/bin/)?uavplan (?P<cmd>[a-z]+)\b|`(?P<code>[a-z]+)\b"
                     r"|python -m (?P<bench>bench\.[a-z_.]+)|(?P<script>bench/run_all\.sh)"
                     r"|(?P<other>python -m (?:pip|venv|pytest))")


def test_every_flag_in_the_docs_exists_where_it_is_given() -> None:
    """Each --flag in README.md and docs/*.md is in the help of the command before it on its
    line (a bench tool: its source; pip, venv, pytest: not checked), or of some command."""
    names = commands()
    flags = {name: help_flags(name) for name in names}
    anywhere = set().union(*flags.values())
    bench_text = "".join(p.read_text() for p in (ROOT / "bench").rglob("*.py"))
    bench_text += (ROOT / "bench" / "run_all.sh").read_text()
    checked = 0
    for doc in DOCS:
        for number, line in enumerate(doc.read_text().splitlines(), start=1):
            where, owner = f"{doc.name}:{number}", None
            tokens = re.finditer(rf"{CONTEXT.pattern}|(?P<flag>(?<![\w-])--[a-z][a-z0-9-]*)",
                                 line)
            for m in tokens:
                if m.group("flag") is None:
                    named = m.group("cmd") or m.group("code")  # `plan --export` too
                    if named:
                        owner = named if named in names else owner
                    else:
                        owner = m.group("bench") or m.group("script") or "other"
                    continue
                flag, checked = m.group("flag"), checked + 1
                if owner in flags:
                    assert flag in flags[owner], f"{where}: {flag} is not a flag of {owner}"
                elif owner and owner.startswith("bench"):
                    assert f'"{flag}"' in bench_text or f"{flag})" in bench_text, (where, flag)
                elif owner != "other":
                    assert flag in anywhere or f'"{flag}"' in bench_text, (where, flag)
    assert checked > 100


def test_benchmarks_is_a_guide_with_its_full_tables_in_git() -> None:
    """BENCHMARKS.md stays at most 250 lines; each table it cuts to its main rows links its
    full version in bench/tables/, and every row it shows is a row of that table."""
    text = (ROOT / "BENCHMARKS.md").read_text()
    assert len(text.splitlines()) <= 250
    linked = re.findall(r"\]\((bench/tables/[\w-]+\.md)\)", text)
    cut = ["bench/tables/ablation.md", "bench/tables/peers.md"]  # tables shown cut to rows
    assert set(cut) <= set(linked) and all((ROOT / name).is_file() for name in linked)
    lines = text.splitlines()
    for name in cut:
        full = (ROOT / name).read_text()
        rows = re.findall(r"^\|.*\|$", full, re.M)
        start = lines.index(rows[0])  # the guide's cut of the table: the same header
        end = next(k for k in range(start, len(lines)) if not lines[k].startswith("|"))
        shown = lines[start:end]
        assert all(r in rows for r in shown) and 4 < len(shown) < len(rows), name
        assert "python -m bench." in full and "Machine:" in full, name
