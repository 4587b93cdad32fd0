"""Validation primitives shared by the case-file and the sweep-file parsers.

A value kind (:class:`Number`, :class:`Integer`, :class:`Boolean`, :class:`Text`, :class:`Choice`,
:class:`NumberList`, :class:`IntegerList`, :class:`NumberOrList`, :class:`NumberListOrLists`) parses
one TOML value and applies a range condition (:class:`Check`); a :class:`Section` is a table of
:class:`Key` entries and nested sections, read by :func:`read_section`. An unknown key is refused
with :func:`unknown_key_hint`, which points at a close match or at a unit-suffix mistake
(``tension_kN`` for ``tension_N``).

Every problem raises :class:`warpcat.errors.InputError` in one style:
``<file>: <dotted.field> = <value>: <what is allowed>``; ``parse(value, path, src)`` takes the
value, its dotted path and the file that holds it.
"""
from __future__ import annotations

import copy
import difflib
import math
import numbers
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Optional, Union

from warpcat.errors import InputError

__all__ = ["MISSING", "Check", "POSITIVE", "NON_NEGATIVE", "ANY", "AT_LEAST_ONE", "is_number", "Number",
           "Integer", "Boolean", "Text", "Choice", "NumberList", "IntegerList", "NumberOrList",
           "NumberListOrLists", "Kind", "Key",
           "Section", "unknown_key_hint", "check_keys", "join", "read_section"]


class _Missing:
    """Stands for a value that is not in the file (shows as ``<missing>`` in messages)."""

    def __repr__(self) -> str:
        return "<missing>"


MISSING = _Missing()


@dataclass(frozen=True)
class Check:
    """A range condition on one number: ``test(x)`` must hold; ``text`` says what is allowed."""

    test: Callable[[float], bool]
    text: str


POSITIVE = Check(lambda x: x > 0, "must be > 0")
NON_NEGATIVE = Check(lambda x: x >= 0, "must be >= 0")
ANY = Check(lambda x: True, "any finite number")
AT_LEAST_ONE = Check(lambda x: x >= 1, "must be >= 1")


def is_number(value: Any) -> bool:
    """True for int/float (and numpy scalars), False for bool and everything else."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _to_float(value: Any, path: str, src: str) -> float:
    """A finite float from ``value`` or an InputError naming the expected type."""
    if not is_number(value):
        raise InputError(src, path, value, f"expected a number (int or float), got {type(value).__name__}")
    try:
        x = float(value)
    except (OverflowError, ValueError):
        raise InputError(src, path, value, "must be a finite number") from None
    if not math.isfinite(x):
        raise InputError(src, path, value, "must be a finite number (not NaN or infinity)")
    return x


def _to_int(value: Any, path: str, src: str) -> int:
    """An int from ``value`` (bool and float are refused) or an InputError."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InputError(src, path, value, f"expected an integer, got {type(value).__name__}")
    return int(value)


@dataclass(frozen=True)
class _Scalar:
    """One number, converted by ``convert`` and within ``check``; the subclasses name the kind."""

    check: Check = ANY
    noun = "a number"              # class attributes, not fields
    convert = staticmethod(_to_float)

    def describe(self) -> str:
        return f"{self.noun} ({self.check.text})"

    def parse(self, value: Any, path: str, src: str) -> Union[int, float]:
        x = self.convert(value, path, src)
        if not self.check.test(x):
            raise InputError(src, path, value, self.check.text)
        return x


@dataclass(frozen=True)
class Number(_Scalar):
    """A finite float (ints accepted) within ``check``."""


@dataclass(frozen=True)
class Integer(_Scalar):
    """An int (bool and float refused) within ``check``."""

    noun = "an integer"
    convert = staticmethod(_to_int)


@dataclass(frozen=True)
class _OfType:
    """A value of one TOML type, taken as it is; the subclasses name the type."""

    python_type = str       # class attributes, not fields
    expected = "a string"

    def describe(self) -> str:
        return self.expected

    def parse(self, value: Any, path: str, src: str) -> Any:
        if not isinstance(value, self.python_type):
            raise InputError(src, path, value, f"expected {self.expected}, got {type(value).__name__}")
        return value


@dataclass(frozen=True)
class Boolean(_OfType):
    """``true`` or ``false``."""

    python_type = bool
    expected = "true or false"


@dataclass(frozen=True)
class Text(_OfType):
    """A string."""


@dataclass(frozen=True)
class Choice:
    """One of a fixed set of strings."""

    options: tuple[str, ...]

    def describe(self) -> str:
        return "one of " + ", ".join(repr(o) for o in self.options)

    def parse(self, value: Any, path: str, src: str) -> str:
        if not isinstance(value, str) or value not in self.options:
            raise InputError(src, path, value, f"must be {self.describe()}")
        return value


def _as_list(value: Any, path: str, src: str, what: str) -> list:
    if not isinstance(value, (list, tuple)):
        raise InputError(src, path, value, f"expected a list of {what}, got {type(value).__name__}")
    return list(value)


def _check_length(items: list, path: str, src: str, value: Any, min_len: int, length: Optional[int],
                  max_len: Optional[int] = None) -> None:
    if length is not None and len(items) != length:
        raise InputError(src, path, value, f"must be a list of exactly {length} values (got {len(items)})")
    if len(items) < min_len:
        raise InputError(src, path, value, f"must be a list of at least {min_len} value(s) (got {len(items)})")
    if max_len is not None and len(items) > max_len:
        raise InputError(src, path, value, f"must be a list of at most {max_len} values (got {len(items)})")


@dataclass(frozen=True)
class _ListOf:
    """A list of ``item`` values, each within ``check``, with at least ``min_len`` and at most
    ``max_len`` (or exactly ``length``) of them; returned as a tuple. The subclasses name the item
    kind."""

    check: Check = ANY
    min_len: int = 0
    length: Optional[int] = None
    max_len: Optional[int] = None
    item = Number     # the kind of one element (a class attribute, not a field)
    items = "numbers"  # what the elements are, for messages

    def describe(self) -> str:
        return f"a list of {self.items} (each {self.check.text})"

    def parse(self, value: Any, path: str, src: str) -> tuple:
        values = _as_list(value, path, src, self.items)
        _check_length(values, path, src, value, self.min_len, self.length, self.max_len)
        return tuple(self.item(self.check).parse(v, f"{path}[{i}]", src) for i, v in enumerate(values))


@dataclass(frozen=True)
class NumberList(_ListOf):
    """A list of finite floats, each within ``check``; returned as a tuple."""


@dataclass(frozen=True)
class IntegerList(_ListOf):
    """A list of ints, each within ``check``; returned as a tuple."""

    item = Integer
    items = "integers"


@dataclass(frozen=True)
class NumberOrList:
    """A single number (returned as a float) or a non-empty list of numbers (returned as a tuple)."""

    check: Check = ANY

    def describe(self) -> str:
        return f"a number or a list of numbers (each {self.check.text})"

    def parse(self, value: Any, path: str, src: str) -> Union[float, tuple[float, ...]]:
        if isinstance(value, (list, tuple)):
            return NumberList(self.check, min_len=1).parse(value, path, src)
        if not is_number(value):
            raise InputError(src, path, value, f"expected {self.describe()}, got {type(value).__name__}")
        return Number(self.check).parse(value, path, src)


@dataclass(frozen=True)
class NumberListOrLists:
    """A list of numbers (returned as a tuple of floats, empty allowed) or a non-empty list of such lists
    (returned as a tuple of tuples): one list for every item of something, or one list per item."""

    check: Check = ANY

    def describe(self) -> str:
        return f"a list of numbers, or a list of such lists (each number {self.check.text})"

    def parse(self, value: Any, path: str, src: str) -> tuple:
        values = _as_list(value, path, src, "numbers or of lists")
        if values and all(isinstance(v, (list, tuple)) for v in values):
            return tuple(NumberList(self.check).parse(v, f"{path}[{i}]", src) for i, v in enumerate(values))
        if any(isinstance(v, (list, tuple)) for v in values):
            raise InputError(src, path, value, f"expected {self.describe()}: not numbers and lists mixed")
        return NumberList(self.check).parse(values, path, src)


Kind = Union[Number, Integer, Boolean, Text, Choice, NumberList, IntegerList, NumberOrList, NumberListOrLists]


@dataclass(frozen=True)
class Key:
    """One key of a section: its kind, whether it is required, and its default (None: resolved later).

    ``doc`` is the one-line meaning shown in the case-file reference (:mod:`warpcat.spec.reference`);
    ``default_doc`` says in words what an absent key means when its default is not a plain value
    (it depends on other keys, or the key is one of exclusive alternatives).
    """

    kind: Kind
    required: bool = False
    default: Any = None
    doc: str = ""
    default_doc: str = ""

    def describe(self) -> str:
        return self.kind.describe()


@dataclass(frozen=True)
class Section:
    """A TOML table: its keys (``Key`` or nested ``Section``); ``free`` tables are not checked inside.

    ``doc`` is the section's description in the case-file reference: what it holds and the rules
    that involve several of its keys (exclusive alternatives, defaults that depend on other keys).
    """

    entries: dict = field(default_factory=dict)
    required: bool = False
    free: bool = False
    doc: str = ""

    def describe(self) -> str:
        return "a table"


# --------------------------------------------------------------------------------------------------
# Unknown keys: say so, list the allowed ones, and point at a unit-suffix mistake
# --------------------------------------------------------------------------------------------------

# Tokens that make up unit suffixes of key names (lower case), e.g. tension_kN, mass_per_length_g_per_m.
_UNIT_TOKENS = {
    "n", "kn", "mn", "dan", "m", "mm", "cm", "km", "um", "kg", "g", "t", "s", "ms", "min", "h", "hr",
    "hz", "khz", "kmh", "kph", "mph", "mps", "per", "m2", "mm2", "cm2", "m3", "s2", "kmh2", "rad", "deg",
    "percent", "pct", "kgm", "nm",
}


def _stem(key: str) -> str:
    """``key`` without its unit suffix, lower case: ``tension_kN`` -> ``tension``."""
    tokens = key.split("_")
    while tokens and tokens[-1].lower() in _UNIT_TOKENS:
        tokens.pop()
    return "_".join(tokens).lower()


def unknown_key_hint(key: str, allowed: Iterable[str], noun: str = "key") -> str:
    """Text for an unknown ``key``: a unit-suffix hint or a close match, then the allowed ones.

    ``noun`` names what ``key`` is (``"key"``, ``"table"``, ``"statistic"``):
    ``unknown key; did you mean 'tension_N'? (...); allowed keys: ...``."""
    allowed = list(allowed)
    hint = ""
    stem = _stem(key)
    same_quantity = [a for a in allowed if stem and _stem(a) == stem]
    if same_quantity:
        hint = (
            f"; did you mean {same_quantity[0]!r}? (units are part of the key names: "
            f"{key!r} differs from {same_quantity[0]!r} only in its unit suffix)"
        )
    else:
        close = difflib.get_close_matches(key, allowed, n=1)
        if close:
            hint = f"; did you mean {close[0]!r}?"
    plural = "statistics" if noun == "statistic" else f"{noun}s"
    return f"unknown {noun}{hint}; allowed {plural}: {', '.join(allowed)}"


def join(path: str, key: str) -> str:
    """The dotted path of ``key`` in the table at ``path`` (``""``: the top level)."""
    return f"{path}.{key}" if path else key


def check_keys(table: dict, allowed: Iterable[str], path: str, src: str, noun: str = "key") -> None:
    """InputError for the first key of ``table`` (the table at dotted ``path``) not in ``allowed``."""
    allowed = list(allowed)
    for key in table:
        if key not in allowed:
            raise InputError(src, join(path, str(key)), table[key], unknown_key_hint(str(key), allowed, noun))


def read_section(data: Any, schema: Section, path: str, src: str) -> dict:
    """Check one table against ``schema``; return key -> parsed value (default where absent).

    Absent optional sections come back as None, as do absent keys whose default depends on other keys.
    """
    if not isinstance(data, dict):
        where = f"[{path}]" if path else "the top level"
        raise InputError(src, path or "(top level)", data, f"expected a table ({where})")
    if schema.free:
        return copy.deepcopy(data)
    check_keys(data, schema.entries, path, src)
    out: dict = {}
    for key, entry in schema.entries.items():
        sub = join(path, key)
        if key not in data:
            if entry.required:
                what = f"required section [{sub}]" if isinstance(entry, Section) else f"required: {entry.describe()}"
                raise InputError(src, sub, MISSING, what)
            out[key] = None if isinstance(entry, Section) else entry.default
        elif isinstance(entry, Section):
            out[key] = read_section(data[key], entry, sub, src)
        else:
            out[key] = entry.kind.parse(data[key], sub, src)
    return out
