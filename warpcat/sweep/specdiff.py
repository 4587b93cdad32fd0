"""A sweep file's identity by its content, not its bytes, and what changed between two versions.

:func:`spec_sha256` hashes the parsed TOML (keys sorted): comments, blank lines, key order and the
spelling of strings and numbers (``1e3`` or ``1000.0``) do not change it; a value, a key or a type
(``1`` against ``1.0``) does. :func:`spec_changes` names the dotted keys whose values differ, for the
message of a refused ``--resume``.
"""
from __future__ import annotations

import hashlib
import json
import tomllib
from typing import Any

__all__ = ["spec_sha256", "spec_changes", "MAX_SHOWN"]

#: the changed keys a message lists at most
MAX_SHOWN = 6


def _canonical(data: dict) -> str:
    return json.dumps(data, sort_keys=True, default=str, separators=(",", ":"))


def spec_sha256(data: dict) -> str:
    """SHA-256 of a parsed sweep file (the dict of ``tomllib.loads``), independent of its formatting."""
    return hashlib.sha256(_canonical(data).encode("utf-8")).hexdigest()


def _flatten(value: Any, prefix: str, out: dict) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(v, f"{prefix}.{k}" if prefix else str(k), out)
    elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):  # an array of tables
        for i, v in enumerate(value):
            _flatten(v, f"{prefix}[{i}]", out)
    else:
        out[prefix] = value


def _shown(value: Any) -> str:
    return "(absent)" if value is _ABSENT else json.dumps(value, default=str)


_ABSENT = object()


def spec_changes(old_text: str, new_text: str) -> list[str]:
    """``["axes[0].values: [250.0, 300.0] -> [250.0, 330.0]", ...]``: the keys whose values differ
    between two sweep files' texts, in the new file's order (removed keys last); ``[]`` for the same
    content. An old text that does not parse gives one line saying so."""
    try:
        old = tomllib.loads(old_text)
    except tomllib.TOMLDecodeError:
        return ["the stored spec is not readable TOML"]
    new = tomllib.loads(new_text)
    a: dict = {}
    b: dict = {}
    _flatten(old, "", a)
    _flatten(new, "", b)
    keys = list(b) + [k for k in a if k not in b]
    return [f"{k}: {_shown(a.get(k, _ABSENT))} -> {_shown(b.get(k, _ABSENT))}"
            for k in keys if _canonical({"v": a.get(k, None)}) != _canonical({"v": b.get(k, None)})
            or (k in a) != (k in b)]
