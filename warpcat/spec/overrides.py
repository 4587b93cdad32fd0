"""Overrides of a case by dotted TOML path (``catenary.contact_wire.tension_N``), on the parsed file.

:func:`overridden` sets the values in a copy of a case's raw dict, checking every path against
:data:`~warpcat.spec.case_schema.SCHEMA`; :meth:`warpcat.spec.case.Case.with_overrides` then
re-validates the result as a whole.
"""
from __future__ import annotations

import copy
from typing import Any, Optional

from warpcat.errors import InputError
from warpcat.spec.case_schema import SCHEMA
from warpcat.spec.schema import Section, unknown_key_hint

__all__ = ["overridden"]

# Keys that exclude each other: setting one by override removes the other(s) from the copy.
_ALTERNATIVES = {
    "catenary.droppers": (("EA_N", "stiffness_N_per_m"),),
    "catenary.presag": (("midspan_m", "at_droppers_m"),),
    "catenary.irregularity": (("profile_file", "profile_rms_m", "profile_psd_file"), ("wear_fraction", "wear_file")),
}


def _plain(value: Any) -> Any:
    """Numpy arrays/scalars to Python lists/numbers, tuples to lists (as tomllib would give)."""
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def _make_room(table: dict, section_path: str, key: str) -> None:
    """Before setting ``key`` in ``table``, drop the keys it excludes (see _ALTERNATIVES, clamp masses)."""
    for group in _ALTERNATIVES.get(section_path, ()):
        if key in group:
            for other in group:
                if other != key:
                    table.pop(other, None)
    if section_path == "catenary.droppers":
        specific = ("clamp_mass_messenger_kg", "clamp_mass_contact_kg")
        if key == "clamp_mass_kg":
            for other in specific:
                table.pop(other, None)
        elif key in specific and "clamp_mass_kg" in table:
            both = table.pop("clamp_mass_kg")
            for other in specific:
                table.setdefault(other, both)


def _set_path(raw: dict, path: str, value: Any, src: str) -> None:
    """Set ``raw[a][b][c] = value`` for ``path = "a.b.c"``, checking each step against SCHEMA.

    Missing tables of known sections are created; ``value = None`` removes the key (back to its default).
    Below [reference] any path is accepted.
    """
    parts = path.split(".")
    table, schema = raw, SCHEMA
    for i, key in enumerate(parts):
        here = ".".join(parts[: i + 1])
        level = ".".join(parts[:i])
        last = i == len(parts) - 1
        if not schema.free:
            if key not in schema.entries:
                where = f"in [{level}]" if level else "at the top level"
                raise InputError(src, path, value, f"{unknown_key_hint(key, list(schema.entries))} ({where})")
            entry = schema.entries[key]
            if not last and not isinstance(entry, Section):
                raise InputError(src, path, value, f"{here} is a value, not a table; it has no keys")
        else:
            entry = schema  # free table: anything goes below
        if last:
            _make_room(table, level, key)
            if value is None:
                table.pop(key, None)
            else:
                table[key] = value
            return
        if key not in table:
            table[key] = {}
        elif not isinstance(table[key], dict):
            raise InputError(src, path, value, f"{here} is a value in this case, not a table")
        table, schema = table[key], entry


def overridden(raw: Optional[dict], overrides: dict[str, Any], src: str) -> dict:
    """A copy of the parsed case file ``raw`` with ``overrides`` (dotted path -> value) set.

    Setting one of two exclusive keys (droppers ``EA_N`` / ``stiffness_N_per_m``, presag
    ``midspan_m`` / ``at_droppers_m``, ``clamp_mass_kg`` / the two specific clamp masses) removes the
    other; a value of None removes a key (back to its default); numpy values become Python ones.
    Unknown paths raise :class:`~warpcat.errors.InputError` (file ``src``) listing the valid keys at
    that level. ``raw`` is untouched.
    """
    out = copy.deepcopy(raw) if raw is not None else {}
    for path, value in overrides.items():
        _set_path(out, str(path), _plain(value), src)
    return out
