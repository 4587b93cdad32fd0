"""Reading case files: TOML text to a validated :class:`~warpcat.spec.case.Case`, and the shipped cases.

A case file is TOML; its sections map onto the dataclasses of :mod:`warpcat.spec.parts`. The
schema (one entry per key with its type, whether it is required, its default and its allowed
range) is :data:`warpcat.spec.case_schema.SCHEMA`; the checks across keys are in
:mod:`warpcat.spec.build` and :mod:`warpcat.spec.checks`.

Every problem is reported as :class:`warpcat.errors.InputError`:
``<file>: <dotted.field> = <value>: <what is allowed>``; a TOML syntax error names the line and
column.

Public functions: :func:`load_case`, :func:`shipped_cases`, :func:`parse_toml`; and, from the
modules that hold them, :func:`~warpcat.spec.case.case_from_dict`, :func:`apply_overrides`,
:func:`~warpcat.spec.checks.wave_speed_kmh` and :data:`~warpcat.spec.case_schema.SCHEMA`.
"""
from __future__ import annotations

import importlib.resources
import os
import re
import tomllib
from pathlib import Path
from typing import Any, Union

from warpcat.errors import InputError
from warpcat.spec.case import Case, case_from_dict
from warpcat.spec.case_schema import SCHEMA
from warpcat.spec.checks import wave_speed_kmh
from warpcat.spec.schema import MISSING

__all__ = ["load_case", "shipped_cases", "is_shipped", "parse_toml", "case_from_dict", "apply_overrides",
           "wave_speed_kmh", "SCHEMA"]

# TOML files in warpcat/cases that are not cases.
_NOT_CASES = {"criteria"}


def apply_overrides(case: Case, overrides: dict[str, Any]) -> Case:
    """A new :class:`Case` with values set by dotted TOML path, re-validated: ``case.with_overrides(overrides)``.

    ``apply_overrides(case, {"catenary.contact_wire.tension_N": 22000.0, "scenario.speed_kmh": 300})``;
    see :meth:`Case.with_overrides`.
    """
    return case.with_overrides(overrides)


def _cases_dir():
    return importlib.resources.files("warpcat").joinpath("cases")


def _normalise(name: str) -> str:
    return name.strip().lower().replace("_", "-")


def is_shipped(name: str) -> bool:
    """Whether ``name`` is the name of a shipped case (case-insensitive; ``_`` and ``-`` alike)."""
    return _normalise(name) in {_normalise(n) for n in shipped_cases()}


def shipped_cases() -> list[str]:
    """Names of the cases shipped in ``warpcat/cases`` (e.g. ``"en50318-2002"``), sorted."""
    names = []
    for entry in _cases_dir().iterdir():
        if entry.name.endswith(".toml"):
            stem = entry.name[: -len(".toml")]
            if stem not in _NOT_CASES:
                names.append(stem)
    return sorted(names)


_LOCATION = re.compile(r"\s*\(at line (\d+), column (\d+)\)\s*$")


def parse_toml(text: str, src: str) -> dict:
    """``tomllib.loads`` with errors turned into InputError naming the line and column."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        message = str(error)
        match = _LOCATION.search(message)
        lines = text.splitlines()
        if not match:
            end = re.search(r"\s*\(at end of document\)\s*$", message)
            if end:  # e.g. an unclosed array or string: the end of the file is where it shows
                line, col = max(1, len(lines)), len(lines[-1]) + 1 if lines else 1
                shown = lines[-1].strip() if lines else ""
                raise InputError(
                    src, f"line {line}, column {col}", shown,
                    f"not valid TOML: {message[: end.start()]} (at the end of the file)",
                ) from None
            raise InputError(src, "(TOML)", MISSING, f"not valid TOML: {message}") from None
        line, col = int(match.group(1)), int(match.group(2))
        shown = lines[line - 1].strip() if 0 < line <= len(lines) else ""
        raise InputError(
            src, f"line {line}, column {col}", shown, f"not valid TOML: {message[: match.start()]}"
        ) from None


def _load_file(path: Path) -> Case:
    src = str(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as error:
        raise InputError(src, "file", src, f"cannot read the case file: {error.strerror or error}") from None
    except UnicodeDecodeError as error:
        raise InputError(src, "file", src, f"not UTF-8 text: {error}") from None
    return case_from_dict(parse_toml(text, src), src)


def _looks_like_path(name: str) -> bool:
    return "/" in name or os.sep in name or name.endswith(".toml") or Path(name).is_file()


def load_case(name_or_path: Union[str, os.PathLike]) -> Case:
    """Load a shipped case by name (``"en50318-2002"``, ``"benchmark_55m"``, ...) or a TOML file by path."""
    if isinstance(name_or_path, os.PathLike):
        return _load_file(Path(name_or_path))
    name = str(name_or_path)
    shipped = {_normalise(n): n for n in shipped_cases()}
    if _normalise(name) in shipped:
        stem = shipped[_normalise(name)]
        src = f"<shipped:{stem}>"
        text = _cases_dir().joinpath(f"{stem}.toml").read_text(encoding="utf-8")
        return case_from_dict(parse_toml(text, src), src)
    if _looks_like_path(name):
        return _load_file(Path(name))
    raise InputError(
        name, "case", name,
        f"unknown case name; shipped cases: {', '.join(shipped.values())} (or give the path of a .toml file)",
    )
