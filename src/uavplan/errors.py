"""Errors for bad user input; the CLI turns them into exit code 2 and one line on stderr."""

from __future__ import annotations


class UserError(Exception):
    """Bad input from the user (file, flag, value): reported in one line, never a traceback."""


class ScenarioError(UserError):
    """A scenario file is unreadable or invalid: names the file, the key and what is wrong."""

    def __init__(self, file: str, key: str, reason: str) -> None:
        self.file = str(file)
        self.key = key
        self.reason = reason
        super().__init__(f"{self.file}: {key}: {reason}" if key else f"{self.file}: {reason}")


def shorten(text: object, width: int = 120) -> str:
    """A name or value cut to about width characters for a one-line message (start and end
    kept)."""
    text = str(text)
    return text if len(text) <= width else f"{text[:width - 40]}...{text[-30:]}"
