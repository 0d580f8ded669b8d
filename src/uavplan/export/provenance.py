"""Which plan a folder's mission files belong to: the plan.json's hash, recorded in each file
uavplan writes there, and the files that do not belong to it (stale: removed or reported)."""

from __future__ import annotations

import re
from pathlib import Path

from ..errors import UserError
from ..planning.planfile import plan_hash
from .options import FILENAMES, mission_filename

__all__ = ["EXPORT_NAMES", "foreign", "plan_hash", "present", "recorded_hash", "remove",
           "stale"]

#: Every file of an output folder that an export or a report writes (never a user's own).
EXPORT_NAMES = tuple(mission_filename(fmt, ok) for fmt in FILENAMES for ok in (True, False)) + (
    "intent.json", "intent-INFEASIBLE.json", "report.html")
#: How each file records the hash: a JSON member, a KML Data element, an HTML meta tag.
_RECORDED = re.compile(rb'plan_sha256(?:\W|value|content){1,12}?([0-9a-f]{64})')
#: Bytes of a file searched for its hash (it sits near the top of each format but GeoJSON).
_SEARCHED = 64 << 20


def recorded_hash(path: Path) -> str | None:
    """The plan hash a mission file records, None when it records none (a .waypoints file has
    no place for it) or cannot be read."""
    try:
        with path.open("rb") as f:
            head = f.read(_SEARCHED)
    except OSError:
        return None
    found = _RECORDED.search(head)
    return found.group(1).decode() if found else None


def present(folder: Path) -> list[Path]:
    """The uavplan export and report files in a folder (none when it cannot be listed)."""
    return [folder / name for name in EXPORT_NAMES if is_file(folder / name)]


def is_file(path: Path) -> bool:
    """Whether path is a file, False when it cannot be looked at (a name too long, …)."""
    try:
        return path.is_file()
    except OSError:
        return False


def remove(path: Path) -> None:
    """Delete a mission or report file that does not belong to its folder's plan.json."""
    try:
        path.unlink(missing_ok=True)
    except OSError as exc:
        raise UserError(f"{path}: cannot remove this stale file of an earlier plan:"
                        f" {exc.strerror or exc}") from None


def foreign(folder: Path, sha256: str) -> list[Path]:
    """The export files of a folder that record another plan's hash."""
    return [f for f in present(folder) if recorded_hash(f) not in (None, sha256)]


def stale(folder: Path, sha256: str, keep: set[str], plan_beside: bool) -> list[Path]:
    """Export files of a folder that do not belong to the plan ``sha256``: those recording
    another hash, and those recording none (a .waypoints) unless the folder's plan.json is this
    plan (``plan_beside``); ``keep`` names the files being written now."""
    return [f for f in present(folder) if f.name not in keep
            and recorded_hash(f) != sha256 and not (plan_beside and recorded_hash(f) is None)]
