"""Errors that reach the user: each names where the problem is and what is allowed."""
from __future__ import annotations

from typing import Any


class WarpcatError(Exception):
    """Base class of warpcat's user-facing errors; the CLI prints it and exits with ``exit_code``."""

    exit_code = 1


class InputError(WarpcatError):
    """Bad input: names the file, the field (dotted path), the value and what is allowed.

    The CLI prints ``str(error)`` and exits with code 2.
    """

    exit_code = 2

    def __init__(self, file: str, field: str, value: Any, allowed: str):
        self.file = str(file) if file else "<input>"
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{self.file}: {field} = {value!r}: {allowed}")


class SimulationError(WarpcatError):
    """A simulation that could not be carried out (unstable, non-finite state, ...)."""

    exit_code = 1


def _os_error_text(error: BaseException) -> str:
    """``[Errno 28] No space left on device`` as ``No space left on device (ENOSPC)``."""
    import errno as _errno

    if isinstance(error, OSError) and error.strerror:
        name = _errno.errorcode.get(error.errno or -1)
        return f"{error.strerror} ({name})" if name else error.strerror
    return str(error) or type(error).__name__


class OutputError(WarpcatError):
    """An output file or directory that could not be written (permissions, a full disk, ...).

    ``str(error)`` is ``<path>: cannot <action>: <reason>``; the CLI exits with code 1. The writer
    leaves no partial file behind (see :mod:`warpcat.io.atomic`).
    """

    exit_code = 1

    def __init__(self, path: Any, action: str, error: BaseException | str):
        self.path = str(path)
        self.action = action
        self.reason = error if isinstance(error, str) else _os_error_text(error)
        self.errno = getattr(error, "errno", None)
        super().__init__(f"{self.path}: cannot {action}: {self.reason}")


class Interrupted(KeyboardInterrupt):
    """A run stopped by the user (SIGINT / Ctrl-C, or SIGTERM on the command line); ``str(error)`` says
    what was kept and how to go on.

    A subclass of KeyboardInterrupt (not of WarpcatError), so that ``except Exception`` does not
    swallow a Ctrl-C. The CLI prints the message and exits with code 130 (128 + SIGINT).
    """

    exit_code = 130


def terminate_as_interrupt(signum, frame):
    """A SIGTERM handler that raises KeyboardInterrupt, so that SIGTERM stops a command as Ctrl-C does:
    temporary files and directories removed, a sweep's lock released (the CLI installs it; a sweep
    treats SIGTERM as its first Ctrl-C)."""
    raise KeyboardInterrupt
