"""The resolved case: every key of the schema with the value the case uses and where it comes from.

:func:`resolved_values` walks :data:`~warpcat.spec.case_schema.SCHEMA` and, for each key, takes the
value from the built :class:`~warpcat.spec.case.Case` (so that defaults that depend on other keys,
such as ``catenary.supports.messenger_support`` or ``scenario.speed_kmh``, show as resolved) or, for
keys that are not fields of the parts (``span_length_m``, ``clamp_mass_kg``, the irregularity's file
names), from the file. Each value's origin is ``"file"``, ``"set"`` (a ``--set`` override),
``"default"`` or ``"not set"`` (an optional key without a value: an alternative not chosen).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable, Optional

from warpcat.spec.case import Case
from warpcat.spec.case_schema import SCHEMA
from warpcat.spec.schema import Key, Section

__all__ = ["Resolved", "resolved_values", "resolved_toml"]

_ABSENT = object()


@dataclass(frozen=True)
class Resolved:
    """One key: ``path`` (dotted), ``value`` (None: not set), ``origin`` ("file", "set", "default", "not
    set"), ``note`` (what a default means when it depends on other keys); ``section_used``: False for
    the keys of an optional section the case does not have (``[catenary.stitch_wire]`` of a simple line)."""

    path: str
    value: Any
    origin: str
    note: str = ""
    section_used: bool = True


def _raw(case: Case, parts: list[str]) -> Any:
    table: Any = case.raw or {}
    for p in parts:
        if not isinstance(table, dict) or p not in table:
            return _ABSENT
        table = table[p]
    return table


def _part(case: Case, parts: list[str]) -> Any:
    """The dataclass of the section at ``parts`` (the Case itself for [case]); None when absent."""
    if parts == ["case"]:
        return case
    obj: Any = case
    for p in parts:
        obj = getattr(obj, p, None)
        if obj is None:
            return None
    return obj


# Keys that a case does not use, given its other keys: the parts hold a placeholder (0) for them.
_UNUSED = {
    "catenary.supports.messenger_support_stiffness_N_per_m": lambda c: c.catenary.supports.messenger_support == "fixed",
    "catenary.supports.steady_arm_stiffness_N_per_m": lambda c: c.catenary.supports.steady_arm == "hinged",
    "catenary.supports.steady_arm_mass_kg": lambda c: c.catenary.supports.steady_arm == "hinged",
    "catenary.presag.midspan_m": lambda c: c.catenary.presag.at_droppers_m is not None,
    "catenary.irregularity.profile_wavelength_min_m": lambda c: c.catenary.irregularity.profile_rms_m == 0,
    "catenary.irregularity.profile_wavelength_max_m": lambda c: c.catenary.irregularity.profile_rms_m == 0,
}


def _plain(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


def _walk(case: Case, sec: Section, parts: list[str], set_paths: set) -> Iterable[Resolved]:
    part = _part(case, parts)
    used = part is not None or _raw(case, parts) is not _ABSENT
    for key, entry in sec.entries.items():
        path = ".".join(parts + [key])
        if isinstance(entry, Section):
            if not entry.free:
                yield from _walk(case, entry, parts + [key], set_paths)
            continue
        assert isinstance(entry, Key)
        raw = _raw(case, parts + [key])
        if raw is not _ABSENT:
            value = getattr(part, key, raw) if part is not None else raw
            origin = "set" if path in set_paths else "file"
            yield Resolved(path, _plain(value), origin, section_used=used)
            continue
        value = getattr(part, key, None) if part is not None else None
        if path in _UNUSED and part is not None and _UNUSED[path](case):
            value = None
        if value is None and entry.default is not None:
            value = entry.default
        origin = "default" if value is not None else "not set"
        if origin == "default" and entry.default is None and not entry.default_doc:
            origin, value = "not set", None
        yield Resolved(path, _plain(value), origin, note=entry.default_doc, section_used=used)


def resolved_values(case: Case, set_paths: Optional[Iterable[str]] = None) -> list[Resolved]:
    """Every key of the case file (schema order) with its resolved value and origin; ``set_paths``: the
    dotted paths given by ``--set`` (marked "set" instead of "file"). [reference] is not listed."""
    return list(_walk(case, SCHEMA, [], set(set_paths or ())))


def _toml(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return repr(value)


def resolved_toml(rows: list[Resolved]) -> str:
    """The resolved case as TOML text, each value's origin in a comment (``# default``, ``# --set``,
    ``# not set: ...``); the keys of an absent optional section as one comment line."""
    lines: list[str] = []
    section = None
    for r in rows:
        head, key = r.path.rsplit(".", 1)
        if head != section:
            section = head
            if lines:
                lines.append("")
            lines.append(f"[{head}]" if r.section_used else f"# [{head}]: not in this case")
        if not r.section_used:
            continue
        if r.origin == "not set":
            lines.append(f"# {key}: not set" + (f" ({r.note})" if r.note else ""))
            continue
        text = f"{key} = {_toml(r.value)}"
        mark = {"default": "# default", "set": "# --set", "file": ""}[r.origin]
        if r.origin == "default" and r.note:
            mark += f": {r.note}"
        lines.append(f"{text:<44s} {mark}".rstrip() if mark else text)
    return "\n".join(lines) + "\n"
