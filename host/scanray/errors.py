"""Exceptions the scanray tool raises for user errors.

Only `scanray.cli.main` turns them into `scanray: error: ...` and an exit
status; everything below it raises and never prints.
"""

from __future__ import annotations

#: Exit status for bad input: a bad scene, a bad argument, an unreadable file.
EXIT_USAGE = 2
#: Exit status for a failure outside the input: simulator missing or failing.
EXIT_FAILURE = 1


class ScanrayError(Exception):
    """A user-facing error: `message` is printed, `status` is the exit code."""

    def __init__(self, message: str, status: int = EXIT_USAGE) -> None:
        super().__init__(message)
        self.message = message
        self.status = status

    def __str__(self) -> str:
        return self.message


class SceneError(ScanrayError):
    """A scene that cannot be loaded or compiled: file, key path and reason.

    `path` is a key path such as ``sphere[2].radius`` or ``camera.position``,
    or a text position such as ``line 3, column 7`` for syntax errors.
    """

    def __init__(self, source: str, path: str, reason: str) -> None:
        where = f"{source}: {path}" if path else source
        super().__init__(f"{where}: {reason}", EXIT_USAGE)
        self.source = source
        self.path = path
        self.reason = reason
