"""scripts/setup-test-env.sh: says why it skips and exits 0; never installs from a test."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "setup-test-env.sh"
BASH = shutil.which("bash")

pytestmark = pytest.mark.skipif(BASH is None, reason="needs bash")


def run(tmp_path: Path, chromium: str, tools: tuple[str, ...]) -> subprocess.CompletedProcess:
    """The script with only the given tools on PATH (apt-get left out: nothing installs)."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir(exist_ok=True)
    for tool in tools:
        found = shutil.which(tool)
        assert found, tool
        (bin_dir / tool).symlink_to(found)
    env = {"PATH": str(bin_dir), "SETUP_TEST_ENV_CHROMIUM": chromium, "HOME": str(tmp_path)}
    return subprocess.run([BASH, str(SCRIPT)], capture_output=True, text=True, env=env,
                          timeout=60)


def test_the_script_is_executable_bash() -> None:
    assert os.access(SCRIPT, os.X_OK)
    assert SCRIPT.read_text().startswith("#!/usr/bin/env bash\n")
    assert subprocess.run([BASH, "-n", str(SCRIPT)]).returncode == 0


def test_nothing_to_do_when_chromium_is_there(tmp_path: Path) -> None:
    fake = tmp_path / "chromium"
    fake.write_text("#!/bin/sh\n")
    fake.chmod(0o755)
    done = run(tmp_path, str(fake), ("id",))
    assert done.returncode == 0
    assert done.stdout == f"setup-test-env: chromium is installed ({fake}); nothing to do\n"


def test_without_apt_get_or_root_it_says_why_and_exits_0(tmp_path: Path) -> None:
    done = run(tmp_path, str(tmp_path / "no-chromium"), ("id", "tail"))
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith(f"setup-test-env: skipped: {tmp_path / 'no-chromium'} is"
                                  " missing")
    reason = "needs root" if os.geteuid() != 0 else "there is no apt-get"
    assert reason in done.stdout and "the browser test will skip" in done.stdout
