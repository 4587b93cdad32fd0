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
