"""Files in and out: capped reads of regular files only, path CSV files (header x,y or x,y,z;
one waypoint per row), folders and atomic writes that fail in one line."""

from __future__ import annotations

import os
import secrets
import stat
from pathlib import Path

from .errors import UserError


def describe_os_error(exc: OSError) -> str:
    """An OSError's reason in words (its strerror, else its text)."""
    return exc.strerror or str(exc)


def read_regular_file(path: str | Path, what: str, limit: int) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes; UserError otherwise.

    A directory, FIFO, device or socket is refused before anything is read (the file is opened
    without blocking and checked with fstat), so /dev/zero or a pipe can neither hang the
    command nor fill its memory, and at most ``limit`` + 1 bytes are ever read.
    """
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except IsADirectoryError:
        raise UserError(f"{path}: is a folder, not a {what}") from None
    except OSError as exc:
        raise UserError(f"{path}: cannot read {what}: {describe_os_error(exc)}") from None
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise UserError(f"{path}: is a folder, not a {what}")
        if not stat.S_ISREG(info.st_mode):
            raise UserError(f"{path}: not a regular file (a {what} must be a file, not a"
                            f" pipe, device or socket)")
        if info.st_size > limit:
            raise UserError(f"{path}: {what} of {info.st_size} bytes is over the limit of"
                            f" {limit} bytes")
        with os.fdopen(fd, "rb", closefd=False) as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise UserError(f"{path}: cannot read {what}: {describe_os_error(exc)}") from None
    finally:
        os.close(fd)
    if len(data) > limit:
        raise UserError(f"{path}: {what} is over the limit of {limit} bytes")
    return data


def read_text_file(path: str | Path, what: str, limit: int, encoding: str = "utf-8") -> str:
    """read_regular_file decoded (UTF-8; a byte-order mark is dropped with "utf-8-sig")."""
    try:
        return read_regular_file(path, what, limit).decode(encoding)
    except UnicodeDecodeError as exc:
        raise UserError(f"{path}: {what} is not UTF-8 text ({exc.reason} at byte"
                        f" {exc.start})") from None


def ensure_dir(path: str | Path, flag: str = "--out") -> Path:
    """The folder ``path``, created with its parents if missing; UserError naming the flag when
    it cannot be (a file in the way, no permission, a name too long, a full disk)."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise UserError(f"{flag} {path}: exists and is not a folder") from None
    except OSError as exc:
        where = f" {exc.filename}" if exc.filename and str(exc.filename) != str(path) else ""
        raise UserError(f"{flag} {path}: cannot create the folder{where}:"
                        f" {describe_os_error(exc)}") from None
    if not path.is_dir():
        raise UserError(f"{flag} {path}: exists and is not a folder")
    return path


def check_writable(folder: str | Path, flag: str = "--out") -> Path:
    """ensure_dir, then create and remove a small file in it, so that a read-only folder or a
    full disk is reported before any work rather than after it."""
    folder = ensure_dir(folder, flag)
    probe = folder / f".uavplan-probe-{secrets.token_hex(6)}"
    try:
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    except OSError as exc:
        raise UserError(f"{flag} {folder}: cannot write in the folder:"
                        f" {describe_os_error(exc)}") from None
    try:
        os.write(fd, b"x")
    except OSError as exc:
        raise UserError(f"{flag} {folder}: cannot write in the folder:"
                        f" {describe_os_error(exc)}") from None
    finally:
        os.close(fd)
        probe.unlink(missing_ok=True)
    return folder


def write_atomic(path: str | Path, data: str | bytes) -> None:
    """Write a file so that readers see the old or the new content, never a partial one;
    UserError naming the file when it cannot be written (the old content then stays).

    The temporary file is created with mode 0o666, so the process umask gives it the usual
    permissions (the umask is never changed).
    """
    path = Path(path)
    payload = data if isinstance(data, bytes) else data.encode("utf-8")
    ensure_dir(path.parent, "folder")
    tmp = path.parent / f".{path.name[:100]}.{secrets.token_hex(6)}.tmp"
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    except OSError as exc:
        raise UserError(f"{path}: cannot write: {describe_os_error(exc)}") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(payload)
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise UserError(f"{path}: cannot write: {describe_os_error(exc)}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
