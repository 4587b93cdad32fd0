"""Sweep parameters by dotted path: their place in the case schema, their values, and the overrides
they make.

A parameter is a dotted TOML path of the case, optionally indexed into a list parameter
(``pantograph.masses_kg[0]``). :func:`schema_key` finds its key in
:data:`~warpcat.spec.case_schema.SCHEMA` (an unknown path is refused with the allowed keys),
:func:`check_value` parses a value with that key's kind, :func:`overrides_for` turns a variant's
parameters into overrides for :meth:`~warpcat.spec.case.Case.with_overrides`, and
:func:`base_value` reads a number of the base case (for formulas).
"""
from __future__ import annotations

import dataclasses
import re
from typing import Any, Optional

from warpcat.errors import InputError
from warpcat.spec.case import Case
from warpcat.spec.case_schema import SCHEMA
from warpcat.spec.schema import (Choice, Integer, IntegerList, Number, NumberList, NumberOrList, Section, Text,
                                 is_number, unknown_key_hint)

__all__ = ["split_index", "raw_get", "overrides_for", "schema_key", "element_kind", "dtype_of_kind", "check_value",
           "check_indexed_base", "base_value"]

_INDEXED = re.compile(r"^(?P<path>[A-Za-z0-9_]+(?:\.[A-Za-z0-9_]+)*)(?:\[(?P<index>\d+)\])?$")


def split_index(path: str) -> tuple[str, Optional[int]]:
    """``"pantograph.masses_kg[0]"`` -> ``("pantograph.masses_kg", 0)``; no index -> (path, None)."""
    m = _INDEXED.match(path)
    if not m:
        raise ValueError(path)
    idx = m.group("index")
    return m.group("path"), (int(idx) if idx is not None else None)


def raw_get(raw: dict, path: str):
    """The value at dotted ``path`` of a case's raw TOML dict, or a KeyError."""
    node = raw
    for part in path.split("."):
        if not isinstance(node, dict) or part not in node:
            raise KeyError(path)
        node = node[part]
    return node


def overrides_for(values: dict, raw: dict) -> dict:
    """Overrides for :meth:`Case.with_overrides` from dotted (possibly indexed) paths.

    Indexed paths (``pantograph.masses_kg[0]``) are folded into the whole list, taken from ``raw``
    (the case the overrides apply to) or from an unindexed entry of ``values``.
    """
    out: dict = {}
    lists: dict = {}
    for path, value in values.items():
        base, idx = split_index(path)
        if idx is None:
            out[base] = value
            continue
        if base not in lists:
            current = values.get(base)
            if current is None:
                current = raw_get(raw, base)
            lists[base] = list(current)
        lists[base][idx] = value
    for base, lst in lists.items():
        out[base] = lst
    return out


def schema_key(path: str, src: str, fld: str):
    """(Key of the case schema, list index or None) for a sweep parameter ``path``; InputError if unknown."""
    try:
        base, idx = split_index(path)
    except ValueError:
        raise InputError(src, fld, path,
                         "a dotted parameter path like catenary.contact_wire.tension_N or pantograph.masses_kg[0]"
                         ) from None
    parts = base.split(".")
    table = SCHEMA
    for i, key in enumerate(parts):
        level = ".".join(parts[:i])
        if table.free:
            raise InputError(src, fld, path, "parameters below [reference] are not simulation inputs")
        if key not in table.entries:
            where = f"in [{level}]" if level else "at the top level"
            raise InputError(src, fld, path,
                             f"not a case parameter: {unknown_key_hint(key, list(table.entries))} ({where})")
        entry = table.entries[key]
        last = i == len(parts) - 1
        if isinstance(entry, Section):
            if entry.free:
                raise InputError(src, fld, path, "parameters below [reference] are not simulation inputs")
            if last:
                raise InputError(src, fld, path,
                                 f"[{base}] is a table, not a value; give one of its keys: {', '.join(entry.entries)}")
            table = entry
        elif not last:
            raise InputError(src, fld, path, f"{'.'.join(parts[: i + 1])} is a value, not a table; it has no keys")
        else:
            if idx is not None and not isinstance(entry.kind, (NumberList, IntegerList)):
                raise InputError(src, fld, path, f"{base} is not a list; index only list parameters")
            return entry, idx
    raise InputError(src, fld, path, "a dotted parameter path")  # pragma: no cover


def element_kind(entry, idx):
    """The value kind of the parameter: the key's kind, or that of one element of a list key."""
    kind = entry.kind
    if idx is None:
        return kind
    if isinstance(kind, NumberList):
        return Number(kind.check)
    return Integer(kind.check)


def dtype_of_kind(kind) -> str:
    """The column type of a parameter of ``kind`` in the variants table: "int", "float", "str" or "list"."""
    if isinstance(kind, Integer):
        return "int"
    if isinstance(kind, (Number, NumberOrList)):
        return "float"
    if isinstance(kind, (Text, Choice)):
        return "str"
    return "list"


def check_value(kind, value, src: str, fld: str, path: str):
    """The parsed value (float for Number kinds, int, str, list) or an InputError naming the parameter."""
    try:
        parsed = kind.parse(value, fld, src)
    except InputError as e:
        raise InputError(src, fld, value, f"{path}: {e.allowed}") from None
    if isinstance(parsed, tuple):
        return list(parsed)
    return parsed


def check_indexed_base(path: str, raw: dict, src: str, fld: str) -> None:
    """For an indexed ``path``: InputError unless the base case (``raw``) sets that list with the element."""
    base, idx = split_index(path)
    if idx is None:
        return
    try:
        current = raw_get(raw, base)
    except KeyError:
        raise InputError(src, fld, path,
                         f"{base} is not set in the base case: only elements of lists the base case (or [fixed]) "
                         "sets can be swept") from None
    if not isinstance(current, list) or idx >= len(current):
        n = len(current) if isinstance(current, list) else 0
        raise InputError(src, fld, path, f"index {idx} outside {base}, which has {n} elements (0 .. {n - 1})")


def base_value(case: Case, name: str):
    """A number of the base case at dotted ``name`` (raw TOML first, then the dataclasses), or KeyError."""
    base, idx = split_index(name)
    try:
        value = raw_get(case.raw, base)
    except KeyError:
        obj: Any = case
        for part in base.split("."):
            if not dataclasses.is_dataclass(obj) or part not in {f.name for f in dataclasses.fields(obj)}:
                raise KeyError(name) from None
            obj = getattr(obj, part)
        value = obj
    if idx is not None:
        if not isinstance(value, (list, tuple)) or idx >= len(value):
            raise KeyError(name)
        value = value[idx]
    if not is_number(value):
        raise KeyError(name)
    return float(value)
