"""Read, validate and modify case files.

A case file is TOML; its sections map onto the dataclasses of :mod:`warpcat.spec.case`. All values are
SI (m, s, N, kg) with the unit in the key name (``tension_N``, ``span_length_m``); speeds are km/h
(``speed_kmh``). The schema is the table :data:`SCHEMA` below: one entry per key with its type, whether
it is required, its default and its allowed range. Checks that involve several keys (dropper positions
inside the span, stitch wire length, wave speed, wire strain, messenger sag within the encumbrance,
pre-sag against the span, mesh size, ...) are done after the per-key checks, while the dataclasses are
built. The ranges have upper bounds far above real lines, so that an absurd value (a typo, a wrong
unit) is refused here instead of exhausting the memory, running for days or leaving the statics
without a solution.

Every problem is reported as :class:`warpcat.errors.InputError`:
``<file>: <dotted.field> = <value>: <what is allowed>``.

Public functions: :func:`load_case`, :func:`shipped_cases`, :func:`case_from_dict`,
:func:`apply_overrides`.
"""
from __future__ import annotations

import copy
import difflib
import importlib.resources
import math
import numbers
import os
import re
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Callable, Optional, Union

from warpcat.errors import InputError
from warpcat.spec.case import (
    Case,
    CatenarySpec,
    DampingSpec,
    DropperSpec,
    EvaluationSpec,
    LocatorSpec,
    PantographSpec,
    PresagSpec,
    ScenarioSpec,
    SupportSpec,
    WireSpec,
)

__all__ = ["load_case", "shipped_cases", "case_from_dict", "apply_overrides", "wave_speed_kmh", "SCHEMA"]


class _Missing:
    """Stands for a value that is not in the file (shows as ``<missing>`` in messages)."""

    def __repr__(self) -> str:
        return "<missing>"


MISSING = _Missing()

# TOML files in warpcat/cases that are not cases.
_NOT_CASES = {"criteria"}


# --------------------------------------------------------------------------------------------------
# Value kinds: each parses one TOML value (after the type check) and applies a range check.
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Check:
    """A range condition on one number: ``test(x)`` must hold; ``text`` says what is allowed."""

    test: Callable[[float], bool]
    text: str


POSITIVE = Check(lambda x: x > 0, "must be > 0")
NON_NEGATIVE = Check(lambda x: x >= 0, "must be >= 0")
ANY = Check(lambda x: True, "any finite number")
AT_LEAST_ONE = Check(lambda x: x >= 1, "must be >= 1")
# An upper bound on the span count keeps a typo (spans = 1000000) from allocating huge tuples.
SPAN_COUNT = Check(lambda n: 1 <= n <= 10000, "must satisfy 1 <= spans <= 10000")
ELEMENT_LENGTH = Check(lambda x: 0 < x <= 5.0, "must satisfy 0 < element_length_m <= 5")
SAFETY = Check(lambda x: 1e-3 <= x <= 1.0, "must satisfy 0.001 <= time_step_safety <= 1")
# Upper bounds that keep absurd values (a typo, a wrong unit) from allocating huge arrays or running for
# days; they are far above any real line (spans of 30-80 m, 1-4 pantographs, 1-10 kHz, orders 2-8).
SPAN_LENGTH = Check(lambda x: 0 < x <= 1000.0, "must be > 0 and <= 1000 m")
PANTOGRAPH_COUNT = Check(lambda n: 1 <= n <= 16, "must be >= 1 and <= 16")
SAMPLE_RATE = Check(lambda x: 0 < x <= 1.0e6, "must be > 0 and <= 1e6 Hz")
FILTER_ORDER = Check(lambda n: 1 <= n <= 20, "must be >= 1 and <= 20")
ENCUMBRANCE = Check(lambda x: 0 < x <= 10.0, "must be > 0 and <= 10 m (real lines: 0.8-2 m)")
PRESAG = Check(lambda x: 0 <= x <= 5.0, "must be >= 0 and <= 5 m (real lines: up to 1/1000 of the span)")
ARM_LENGTH = Check(lambda x: 0 < x <= 10.0, "must be > 0 and <= 10 m (real steady arms: about 1 m)")
# Rayleigh damping far above real values (alpha ~ 0.01 /s, beta ~ 1e-4 s) shrinks the stable time step
# by orders of magnitude (beta = 1 s: a thousand-fold) and makes a run last for days.
RAYLEIGH_ALPHA = Check(lambda x: 0 <= x <= 100.0, "must be >= 0 and <= 100 /s (real: about 0.01)")
RAYLEIGH_BETA = Check(lambda x: 0 <= x <= 0.01, "must be >= 0 and <= 0.01 s (real: about 1e-4)")
# Wire stiffnesses: far above real ones they make the statics' rounding floor exceed its tolerance
# and the stable time step absurdly small.
WIRE_EA = Check(lambda x: 0 < x <= 1.0e9, "must be > 0 and <= 1e9 N (real wires: about 1e7)")
WIRE_EI = Check(lambda x: 0 <= x <= 1.0e5, "must be >= 0 and <= 1e5 N m^2 (real wires: 100-200)")
ARM_MASS = Check(lambda x: 0 <= x <= 100.0, "must be >= 0 and <= 100 kg (real steady arms: 1-3 kg)")
#: Largest pre-sag as a fraction of the shortest span (real lines: up to 1/1000; beyond about 1/100
#: the droppers near mid-span would have to push).
MAX_PRESAG_PER_SPAN = 0.01
# Droppers: softer than 1e3 N/m they stretch by tenths of a metre under their load, stiffer than 1e9 they
# are beyond what the statics resolves; and a gap below MIN_DROPPER_GAP_M (to a support or the previous
# dropper) makes a tiny element the statics cannot resolve either.
DROPPER_STIFFNESS = Check(lambda x: 1e3 <= x <= 1e9, "must be >= 1000 and <= 1e9 (real droppers: about 1e5-2e5)")
MIN_DROPPER_GAP_M = 0.1
STAGGER = Check(lambda x: 0 <= x <= 2.0, "must be >= 0 and <= 2 m (real lines: 0.2-0.4 m)")
#: Largest static strain tension_N / EA_N of a wire (real contact and messenger wires: about 0.002).
MAX_STRAIN = 0.1
#: Largest mesh: elements per wire (line length / element length), and the longest line [m] (the
#: statics resolves forces to its 1e-4 N tolerance in float64 coordinates up to a few tens of km;
#: real simulations: 0.5-6 km).
MAX_ELEMENTS_PER_WIRE = 200_000
MAX_LINE_LENGTH_M = 20_000.0


def _is_number(value: Any) -> bool:
    """True for int/float (and numpy scalars), False for bool and everything else."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _to_float(value: Any, path: str, src: str) -> float:
    """A finite float from ``value`` or an InputError naming the expected type."""
    if not _is_number(value):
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


def _check(x: Union[int, float], check: Check, path: str, src: str, shown: Any) -> None:
    if not check.test(x):
        raise InputError(src, path, shown, check.text)


@dataclass(frozen=True)
class Number:
    """A finite float (ints accepted) within ``check``."""

    check: Check = ANY

    def describe(self) -> str:
        return f"a number ({self.check.text})"

    def parse(self, value: Any, path: str, src: str) -> float:
        x = _to_float(value, path, src)
        _check(x, self.check, path, src, value)
        return x


@dataclass(frozen=True)
class Integer:
    """An int within ``check``."""

    check: Check = ANY

    def describe(self) -> str:
        return f"an integer ({self.check.text})"

    def parse(self, value: Any, path: str, src: str) -> int:
        n = _to_int(value, path, src)
        _check(n, self.check, path, src, value)
        return n


@dataclass(frozen=True)
class Text:
    """A string."""

    def describe(self) -> str:
        return "a string"

    def parse(self, value: Any, path: str, src: str) -> str:
        if not isinstance(value, str):
            raise InputError(src, path, value, f"expected a string, got {type(value).__name__}")
        return value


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


def _check_length(items: list, path: str, src: str, value: Any, min_len: int, length: Optional[int]) -> None:
    if length is not None and len(items) != length:
        raise InputError(src, path, value, f"must be a list of exactly {length} values (got {len(items)})")
    if len(items) < min_len:
        raise InputError(src, path, value, f"must be a list of at least {min_len} value(s) (got {len(items)})")


@dataclass(frozen=True)
class NumberList:
    """A list of finite floats, each within ``check``; returned as a tuple."""

    check: Check = ANY
    min_len: int = 0
    length: Optional[int] = None

    def describe(self) -> str:
        return f"a list of numbers (each {self.check.text})"

    def parse(self, value: Any, path: str, src: str) -> tuple[float, ...]:
        items = _as_list(value, path, src, "numbers")
        _check_length(items, path, src, value, self.min_len, self.length)
        out = []
        for i, item in enumerate(items):
            out.append(Number(self.check).parse(item, f"{path}[{i}]", src))
        return tuple(out)


@dataclass(frozen=True)
class IntegerList:
    """A list of ints, each within ``check``; returned as a tuple."""

    check: Check = ANY
    min_len: int = 0
    length: Optional[int] = None

    def describe(self) -> str:
        return f"a list of integers (each {self.check.text})"

    def parse(self, value: Any, path: str, src: str) -> tuple[int, ...]:
        items = _as_list(value, path, src, "integers")
        _check_length(items, path, src, value, self.min_len, self.length)
        return tuple(Integer(self.check).parse(item, f"{path}[{i}]", src) for i, item in enumerate(items))


@dataclass(frozen=True)
class NumberOrList:
    """A single number (returned as a float) or a non-empty list of numbers (returned as a tuple)."""

    check: Check = ANY

    def describe(self) -> str:
        return f"a number or a list of numbers (each {self.check.text})"

    def parse(self, value: Any, path: str, src: str) -> Union[float, tuple[float, ...]]:
        if isinstance(value, (list, tuple)):
            return NumberList(self.check, min_len=1).parse(value, path, src)
        if not _is_number(value):
            raise InputError(src, path, value, f"expected {self.describe()}, got {type(value).__name__}")
        return Number(self.check).parse(value, path, src)


Kind = Union[Number, Integer, Text, Choice, NumberList, IntegerList, NumberOrList]


# --------------------------------------------------------------------------------------------------
# The schema
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Key:
    """One key of a section: its kind, whether it is required, and its default (None: resolved later)."""

    kind: Kind
    required: bool = False
    default: Any = None

    def describe(self) -> str:
        return self.kind.describe()


@dataclass(frozen=True)
class Section:
    """A TOML table: its keys (``Key`` or nested ``Section``); ``free`` tables are not checked inside."""

    entries: dict = field(default_factory=dict)
    required: bool = False
    free: bool = False

    def describe(self) -> str:
        return "a table"


def _default(cls: type, name: str) -> Any:
    """The dataclass default of ``cls.name`` (so that defaults live in one place, spec/case.py)."""
    for f in fields(cls):
        if f.name == name:
            return f.default
    raise KeyError(name)


def _wire_keys(stitch: bool = False) -> dict:
    keys = {
        "mass_per_length_kg_per_m": Key(Number(POSITIVE), required=True),
        "tension_N": Key(Number(POSITIVE), required=True),
        "EA_N": Key(Number(WIRE_EA), required=True),
        "EI_N_m2": Key(Number(WIRE_EI), default=0.0),
    }
    if stitch:
        keys["length_m"] = Key(Number(POSITIVE), required=True)
    return keys


SCHEMA = Section(
    {
        "case": Section(
            {
                "name": Key(Text(), required=True),
                "description": Key(Text(), default=""),
                "speeds_kmh": Key(NumberList(POSITIVE, min_len=1), required=True),
            },
            required=True,
        ),
        "catenary": Section(
            {
                "type": Key(Choice(("simple", "stitched")), required=True),
                "spans": Key(Integer(SPAN_COUNT), required=True),
                "span_length_m": Key(NumberOrList(SPAN_LENGTH), required=True),
                "encumbrance_m": Key(Number(ENCUMBRANCE), required=True),
                "stagger_m": Key(Number(STAGGER), default=0.0),
                "wire_ends": Key(Choice(("compensated", "anchored")), default="compensated"),
                "presag": Section(
                    {
                        "midspan_m": Key(Number(PRESAG)),
                        "at_droppers_m": Key(NumberList(PRESAG, min_len=1)),
                    }
                ),
                "contact_wire": Section(_wire_keys(), required=True),
                "messenger_wire": Section(_wire_keys(), required=True),
                "stitch_wire": Section(_wire_keys(stitch=True)),
                "droppers": Section(
                    {
                        "positions_m": Key(NumberList(ANY, min_len=1), required=True),
                        "EA_N": Key(Number(DROPPER_STIFFNESS)),
                        "stiffness_N_per_m": Key(Number(DROPPER_STIFFNESS)),
                        "mass_per_length_kg_per_m": Key(Number(NON_NEGATIVE), default=0.0),
                        "clamp_mass_messenger_kg": Key(Number(NON_NEGATIVE)),
                        "clamp_mass_contact_kg": Key(Number(NON_NEGATIVE)),
                        "clamp_mass_kg": Key(Number(NON_NEGATIVE)),
                    },
                    required=True,
                ),
                "supports": Section(
                    {
                        "messenger_support": Key(Choice(("fixed", "spring"))),
                        "messenger_support_stiffness_N_per_m": Key(Number(POSITIVE)),
                        "steady_arm": Key(Choice(("spring", "hinged"))),
                        "steady_arm_stiffness_N_per_m": Key(Number(NON_NEGATIVE)),
                        "steady_arm_mass_kg": Key(Number(ARM_MASS)),
                    }
                ),
                "locator": Section(
                    {
                        "mass_per_length_kg_per_m": Key(Number(NON_NEGATIVE), required=True),
                        "length_m": Key(Number(ARM_LENGTH), required=True),
                        "EA_N": Key(Number(POSITIVE), default=_default(LocatorSpec, "EA_N")),
                    }
                ),
                "damping": Section(
                    {
                        "rayleigh_alpha_per_s": Key(Number(RAYLEIGH_ALPHA), default=0.0),
                        "rayleigh_beta_s": Key(Number(RAYLEIGH_BETA), default=0.0),
                    }
                ),
            },
            required=True,
        ),
        "pantograph": Section(
            {
                "name": Key(Text(), default=""),
                "masses_kg": Key(NumberList(POSITIVE, min_len=1), required=True),
                "stiffness_N_per_m": Key(NumberList(NON_NEGATIVE, min_len=1), required=True),
                "damping_N_s_per_m": Key(NumberList(NON_NEGATIVE, min_len=1), required=True),
                "friction_N": Key(NumberList(NON_NEGATIVE, min_len=1)),
                "static_force_N": Key(Number(POSITIVE), required=True),
                "aero_a_N_per_kmh2": Key(Number(ANY), default=0.0),
                "aero_b_N_per_kmh": Key(Number(ANY), default=0.0),
                "aero_c_N": Key(Number(ANY), default=0.0),
                "friction_velocity_m_per_s": Key(
                    Number(POSITIVE), default=_default(PantographSpec, "friction_velocity_m_per_s")
                ),
            },
            required=True,
        ),
        "scenario": Section(
            {
                "speed_kmh": Key(Number(POSITIVE)),  # default: the first of case.speeds_kmh
                "pantographs": Key(Integer(PANTOGRAPH_COUNT), default=_default(ScenarioSpec, "pantographs")),
                "pantograph_spacing_m": Key(
                    Number(NON_NEGATIVE), default=_default(ScenarioSpec, "pantograph_spacing_m")
                ),
                "contact_stiffness_N_per_m": Key(
                    Number(POSITIVE), default=_default(ScenarioSpec, "contact_stiffness_N_per_m")
                ),
                "element_length_m": Key(Number(ELEMENT_LENGTH), default=_default(ScenarioSpec, "element_length_m")),
                "sample_rate_hz": Key(Number(SAMPLE_RATE), default=_default(ScenarioSpec, "sample_rate_hz")),
                "time_step_s": Key(Number(NON_NEGATIVE), default=_default(ScenarioSpec, "time_step_s")),
                "time_step_safety": Key(Number(SAFETY), default=_default(ScenarioSpec, "time_step_safety")),
                "precision": Key(Choice(("float32", "float64")), default=_default(ScenarioSpec, "precision")),
            }
        ),
        "evaluation": Section(
            {
                "analysis_spans": Key(IntegerList(AT_LEAST_ONE, length=2), required=True),
                "lowpass_hz": Key(Number(POSITIVE), required=True),
                "filter_order": Key(Integer(FILTER_ORDER), default=_default(EvaluationSpec, "filter_order")),
            },
            required=True,
        ),
        "reference": Section(free=True),
    },
    required=True,
)
"""The case-file schema: section -> key -> :class:`Key` (kind, required, default) or nested :class:`Section`."""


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


def _unknown_key_hint(key: str, allowed: list[str]) -> str:
    """Text for an unknown ``key``: a unit-suffix hint or a close match, then the allowed keys."""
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
    return f"unknown key{hint}; allowed keys: {', '.join(allowed)}"


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


# --------------------------------------------------------------------------------------------------
# Pass 1: per-key checks, driven by SCHEMA
# --------------------------------------------------------------------------------------------------


def _read_section(data: Any, schema: Section, path: str, src: str) -> dict:
    """Check one table against ``schema``; return key -> parsed value (default where absent).

    Absent optional sections come back as None, as do absent keys whose default depends on other keys.
    """
    if not isinstance(data, dict):
        where = f"[{path}]" if path else "the top level"
        raise InputError(src, path or "(top level)", data, f"expected a table ({where})")
    if schema.free:
        return copy.deepcopy(data)
    allowed = list(schema.entries)
    for key in data:
        if key not in schema.entries:
            raise InputError(src, _join(path, key), data[key], _unknown_key_hint(key, allowed))
    out: dict = {}
    for key, entry in schema.entries.items():
        sub = _join(path, key)
        if key not in data:
            if entry.required:
                what = f"required section [{sub}]" if isinstance(entry, Section) else f"required: {entry.describe()}"
                raise InputError(src, sub, MISSING, what)
            out[key] = None if isinstance(entry, Section) else entry.default
        elif isinstance(entry, Section):
            out[key] = _read_section(data[key], entry, sub, src)
        else:
            out[key] = entry.kind.parse(data[key], sub, src)
    return out


# --------------------------------------------------------------------------------------------------
# Pass 2: checks across keys, while the dataclasses are built
# --------------------------------------------------------------------------------------------------


def _given(section: Optional[dict], *keys: str) -> list[str]:
    """The keys of ``keys`` that were set in ``section`` (not None)."""
    if section is None:
        return []
    return [k for k in keys if section.get(k) is not None]


def _build_wire(w: dict) -> WireSpec:
    return WireSpec(
        mass_per_length_kg_per_m=w["mass_per_length_kg_per_m"],
        tension_N=w["tension_N"],
        EA_N=w["EA_N"],
        EI_N_m2=w["EI_N_m2"],
        length_m=w.get("length_m") or 0.0,
    )


def _span_lengths(c: dict, src: str) -> tuple[float, ...]:
    """Span lengths [m], one per span: a single span_length_m is repeated ``spans`` times."""
    lengths = c["span_length_m"]
    spans = c["spans"]
    if isinstance(lengths, float):
        return (lengths,) * spans
    if len(lengths) != spans:
        raise InputError(
            src, "catenary.span_length_m", list(lengths),
            f"a list must hold one length per span: catenary.spans = {spans}, got {len(lengths)}",
        )
    return lengths


def _build_droppers(d: dict, shortest_span: float, src: str) -> DropperSpec:
    """Droppers: positions strictly increasing inside the shortest span; exactly one stiffness."""
    pos = d["positions_m"]
    for i, x in enumerate(pos):
        if not 0.0 < x < shortest_span:
            raise InputError(
                src, f"catenary.droppers.positions_m[{i}]", x,
                f"must lie inside the span: 0 < x < {shortest_span:g} m (the shortest span length)",
            )
        if i > 0 and x <= pos[i - 1]:
            raise InputError(
                src, f"catenary.droppers.positions_m[{i}]", x,
                f"positions must be strictly increasing (previous position is {pos[i - 1]:g} m)",
            )
        gap = MIN_DROPPER_GAP_M
        if x < gap or shortest_span - x < gap:
            raise InputError(
                src, f"catenary.droppers.positions_m[{i}]", x,
                f"must be at least {gap:g} m from the supports (0 and {shortest_span:g} m, the shortest span "
                "length): a shorter gap makes a tiny wire element that the statics cannot resolve",
            )
        if i > 0 and x - pos[i - 1] < gap:
            raise InputError(
                src, f"catenary.droppers.positions_m[{i}]", x,
                f"must be at least {gap:g} m after the previous dropper ({pos[i - 1]:g} m): a shorter gap makes "
                "a tiny wire element that the statics cannot resolve",
            )
    stiffness = _given(d, "EA_N", "stiffness_N_per_m")
    if len(stiffness) != 1:
        shown = MISSING if not stiffness else {k: d[k] for k in stiffness}
        raise InputError(
            src, "catenary.droppers.EA_N", shown,
            "give exactly one of catenary.droppers.EA_N (> 0) or catenary.droppers.stiffness_N_per_m (> 0)",
        )
    both = d["clamp_mass_kg"]
    specific = _given(d, "clamp_mass_messenger_kg", "clamp_mass_contact_kg")
    if both is not None and specific:
        raise InputError(
            src, f"catenary.droppers.{specific[0]}", d[specific[0]],
            "not allowed together with catenary.droppers.clamp_mass_kg (which sets both clamp masses)",
        )
    messenger_clamp = both if both is not None else (d["clamp_mass_messenger_kg"] or 0.0)
    contact_clamp = both if both is not None else (d["clamp_mass_contact_kg"] or 0.0)
    return DropperSpec(
        positions_m=pos,
        EA_N=d["EA_N"],
        stiffness_N_per_m=d["stiffness_N_per_m"],
        mass_per_length_kg_per_m=d["mass_per_length_kg_per_m"],
        clamp_mass_messenger_kg=messenger_clamp,
        clamp_mass_contact_kg=contact_clamp,
    )


def _build_presag(p: Optional[dict], n_droppers: int, src: str) -> PresagSpec:
    """Pre-sag: midspan_m or at_droppers_m (one value per dropper), not both; none = no pre-sag."""
    if p is None:
        return PresagSpec()
    if p["midspan_m"] is not None and p["at_droppers_m"] is not None:
        raise InputError(
            src, "catenary.presag.at_droppers_m", list(p["at_droppers_m"]),
            "give either catenary.presag.midspan_m or catenary.presag.at_droppers_m, not both",
        )
    at = p["at_droppers_m"]
    if at is not None and len(at) != n_droppers:
        raise InputError(
            src, "catenary.presag.at_droppers_m", list(at),
            f"must hold one value per dropper ({n_droppers} droppers in catenary.droppers.positions_m), got {len(at)}",
        )
    return PresagSpec(midspan_m=p["midspan_m"] or 0.0, at_droppers_m=at)


def _build_stitch(c: dict, lengths: tuple[float, ...], positions: tuple[float, ...], src: str) -> Optional[WireSpec]:
    """Stitch wire: required iff type = "stitched"; must reach a dropper on each side of every support."""
    s = c["stitch_wire"]
    if c["type"] != "stitched":
        if s is not None:
            raise InputError(
                src, "catenary.stitch_wire", "[catenary.stitch_wire]",
                f"only allowed with catenary.type = 'stitched' (type is {c['type']!r})",
            )
        return None
    if s is None:
        raise InputError(src, "catenary.stitch_wire", MISSING, "required section when catenary.type = 'stitched'")
    length = s["length_m"]
    path = "catenary.stitch_wire.length_m"
    shortest = min(lengths)
    if length >= shortest:
        raise InputError(src, path, length, f"must be shorter than the shortest span ({shortest:g} m)")
    half = 0.5 * length
    first, last_gap = positions[0], max(span - positions[-1] for span in lengths)
    if not (first < half and last_gap < half):
        raise InputError(
            src, path, length,
            "must reach at least one dropper on each side of the support: length_m / 2 must exceed the first "
            f"dropper position ({first:g} m) and the distance from the last dropper to the next support "
            f"({last_gap:g} m)",
        )
    return _build_wire(s)


def _build_supports(c: dict, src: str) -> tuple[SupportSpec, Optional[LocatorSpec]]:
    """Supports and locator; resolves the defaults of messenger_support and steady_arm."""
    s = c["supports"] or {key: None for key in SCHEMA.entries["catenary"].entries["supports"].entries}
    base = "catenary.supports"
    k_messenger = s["messenger_support_stiffness_N_per_m"]
    messenger = s["messenger_support"] or ("spring" if k_messenger is not None else "fixed")
    if messenger == "spring" and k_messenger is None:
        raise InputError(
            src, f"{base}.messenger_support_stiffness_N_per_m", MISSING,
            "required (> 0) when catenary.supports.messenger_support = 'spring'",
        )
    if messenger == "fixed" and k_messenger is not None:
        raise InputError(
            src, f"{base}.messenger_support_stiffness_N_per_m", k_messenger,
            "only allowed with catenary.supports.messenger_support = 'spring' (it is 'fixed')",
        )

    loc = c["locator"]
    arm = s["steady_arm"] or ("hinged" if loc is not None else "spring")
    if arm == "hinged":
        if loc is None:
            raise InputError(
                src, "catenary.locator", MISSING, "required section when catenary.supports.steady_arm = 'hinged'"
            )
        spring_keys = _given(s, "steady_arm_stiffness_N_per_m", "steady_arm_mass_kg")
        if spring_keys:
            key = spring_keys[0]
            raise InputError(
                src, f"{base}.{key}", s[key],
                "only used by a spring steady arm; with steady_arm = 'hinged' the arm is [catenary.locator]",
            )
        if c["stagger_m"] <= 0.0:
            raise InputError(
                src, "catenary.stagger_m", c["stagger_m"],
                "must be > 0 with a hinged steady arm ([catenary.locator]): without a lateral pull-off a "
                "pinned arm has no static equilibrium",
            )
    elif loc is not None:
        raise InputError(
            src, "catenary.locator", "[catenary.locator]",
            "only allowed with catenary.supports.steady_arm = 'hinged' (it is 'spring')",
        )
    supports = SupportSpec(
        messenger_support=messenger,
        messenger_support_stiffness_N_per_m=k_messenger or 0.0,
        steady_arm=arm,
        steady_arm_stiffness_N_per_m=s["steady_arm_stiffness_N_per_m"] or 0.0,
        steady_arm_mass_kg=s["steady_arm_mass_kg"] or 0.0,
    )
    locator = None
    if loc is not None:
        locator = LocatorSpec(
            mass_per_length_kg_per_m=loc["mass_per_length_kg_per_m"], length_m=loc["length_m"], EA_N=loc["EA_N"]
        )
    return supports, locator


def _build_catenary(c: dict, src: str) -> CatenarySpec:
    lengths = _span_lengths(c, src)
    droppers = _build_droppers(c["droppers"], min(lengths), src)
    stitch = _build_stitch(c, lengths, droppers.positions_m, src)
    supports, locator = _build_supports(c, src)
    damping = c["damping"]
    return CatenarySpec(
        type=c["type"],
        spans=c["spans"],
        span_lengths_m=lengths,
        encumbrance_m=c["encumbrance_m"],
        contact_wire=_build_wire(c["contact_wire"]),
        messenger_wire=_build_wire(c["messenger_wire"]),
        droppers=droppers,
        supports=supports,
        presag=_build_presag(c["presag"], len(droppers.positions_m), src),
        stitch_wire=stitch,
        locator=locator,
        damping=DampingSpec(**damping) if damping is not None else DampingSpec(),
        stagger_m=c["stagger_m"],
        wire_ends=c["wire_ends"],
    )


def _build_pantograph(p: dict, src: str) -> PantographSpec:
    """Pantograph: every per-stage list has one value per mass; friction defaults to zeros."""
    n = len(p["masses_kg"])
    friction = p["friction_N"] if p["friction_N"] is not None else (0.0,) * n
    per_stage = {
        "stiffness_N_per_m": p["stiffness_N_per_m"],
        "damping_N_s_per_m": p["damping_N_s_per_m"],
        "friction_N": friction,
    }
    for key, values in per_stage.items():
        if len(values) != n:
            raise InputError(
                src, f"pantograph.{key}", list(values),
                f"must hold one value per stage ({n} stages in pantograph.masses_kg), got {len(values)}",
            )
    return PantographSpec(
        masses_kg=p["masses_kg"],
        stiffness_N_per_m=p["stiffness_N_per_m"],
        damping_N_s_per_m=p["damping_N_s_per_m"],
        friction_N=friction,
        static_force_N=p["static_force_N"],
        aero_a_N_per_kmh2=p["aero_a_N_per_kmh2"],
        aero_b_N_per_kmh=p["aero_b_N_per_kmh"],
        aero_c_N=p["aero_c_N"],
        friction_velocity_m_per_s=p["friction_velocity_m_per_s"],
        name=p["name"],
    )


def _build_scenario(s: Optional[dict], speeds: tuple[float, ...], src: str) -> ScenarioSpec:
    """Scenario: all keys optional; speed_kmh defaults to the first of case.speeds_kmh."""
    if s is None:
        s = {key: entry.default for key, entry in SCHEMA.entries["scenario"].entries.items()}
    if s["pantographs"] > 1 and s["pantograph_spacing_m"] <= 0.0:
        raise InputError(
            src, "scenario.pantograph_spacing_m", s["pantograph_spacing_m"],
            f"must be > 0 with more than one pantograph (scenario.pantographs = {s['pantographs']})",
        )
    values = dict(s)
    if values["speed_kmh"] is None:
        values["speed_kmh"] = speeds[0]
    return ScenarioSpec(**values)


def _build_evaluation(e: dict, spans: int, sample_rate_hz: float, src: str) -> EvaluationSpec:
    """Evaluation: 1 <= first <= last <= spans; the low-pass cut-off below the Nyquist frequency."""
    first, last = e["analysis_spans"]
    if not 1 <= first <= last <= spans:
        raise InputError(
            src, "evaluation.analysis_spans", [first, last],
            f"must be [first, last] with 1 <= first <= last <= catenary.spans = {spans} (1-based, inclusive)",
        )
    if e["lowpass_hz"] >= 0.5 * sample_rate_hz:
        raise InputError(
            src, "evaluation.lowpass_hz", e["lowpass_hz"],
            f"must be below half the sample rate (scenario.sample_rate_hz / 2 = {0.5 * sample_rate_hz:g} Hz)",
        )
    return EvaluationSpec(analysis_spans=(first, last), lowpass_hz=e["lowpass_hz"], filter_order=e["filter_order"])


def wave_speed_kmh(wire: WireSpec) -> float:
    """Transverse wave speed of a wire, 3.6 sqrt(T / rho) [km/h]."""
    return 3.6 * math.sqrt(wire.tension_N / wire.mass_per_length_kg_per_m)


def _check_speeds(case: Case, src: str) -> None:
    """Every speed must stay below the contact wire's wave speed."""
    c_kmh = wave_speed_kmh(case.catenary.contact_wire)
    allowed = (
        f"must be below the contact wire wave speed 3.6*sqrt(T/rho) = {c_kmh:.1f} km/h "
        "(catenary.contact_wire.tension_N / mass_per_length_kg_per_m)"
    )
    for i, v in enumerate(case.speeds_kmh):
        if v >= c_kmh:
            raise InputError(src, f"case.speeds_kmh[{i}]", v, allowed)
    if case.scenario.speed_kmh >= c_kmh:
        raise InputError(src, "scenario.speed_kmh", case.scenario.speed_kmh, allowed)


G = 9.81  # [m/s^2]


def _check_wires(cat: CatenarySpec, src: str) -> None:
    """Each wire's static strain below :data:`MAX_STRAIN`; the pre-sag at most
    :data:`MAX_PRESAG_PER_SPAN` of the shortest span; the messenger able to carry the line within the
    encumbrance (else the droppers would need a negative length and the statics has no solution). The
    sag is the uniform-load estimate w L^2 / (8 T), about 10 % above the exact one."""
    for name in ("contact_wire", "messenger_wire", "stitch_wire"):
        wire = getattr(cat, name)
        if wire is None:
            continue
        strain = wire.tension_N / wire.EA_N
        if strain >= MAX_STRAIN:
            raise InputError(
                src, f"catenary.{name}.tension_N", wire.tension_N,
                f"must be below {MAX_STRAIN:g} * catenary.{name}.EA_N = {MAX_STRAIN * wire.EA_N:.4g} N: the static "
                f"strain tension_N / EA_N would be {strain:.3g} (real wires: about 0.002)",
            )
    d = cat.droppers
    presag = cat.presag.midspan_m
    presag_field = "catenary.presag.midspan_m"
    if cat.presag.at_droppers_m is not None:
        presag = max(cat.presag.at_droppers_m)
        presag_field = f"catenary.presag.at_droppers_m[{cat.presag.at_droppers_m.index(presag)}]"
    shortest = min(cat.span_lengths_m)
    if presag > MAX_PRESAG_PER_SPAN * shortest:
        raise InputError(
            src, presag_field, presag,
            f"must be at most {MAX_PRESAG_PER_SPAN:g} times the shortest span (catenary.span_length_m = "
            f"{shortest:g} m): {MAX_PRESAG_PER_SPAN * shortest:.4g} m (real lines: about 1/1000 of the span)",
        )
    per_dropper = d.clamp_mass_contact_kg + d.clamp_mass_messenger_kg + d.mass_per_length_kg_per_m * cat.encumbrance_m
    stitch = 0.0  # the stitch wires' weight hangs on the messenger too (one stitch wire per span)
    if cat.stitch_wire is not None:
        stitch = cat.stitch_wire.mass_per_length_kg_per_m * cat.stitch_wire.length_m * G
    for length in sorted(set(cat.span_lengths_m)):
        w = (cat.contact_wire.mass_per_length_kg_per_m + cat.messenger_wire.mass_per_length_kg_per_m) * G \
            + (len(d.positions_m) * per_dropper * G + stitch) / length
        sag = w * length ** 2 / (8.0 * cat.messenger_wire.tension_N)
        if sag >= cat.encumbrance_m + presag:  # the mid-span dropper: encumbrance - sag + pre-sag
            raise InputError(
                src, "catenary.messenger_wire.tension_N", cat.messenger_wire.tension_N,
                f"too low for this line: carrying both wires and the droppers ({w:.4g} N/m) over a span of "
                f"catenary.span_length_m = {length:g} m, the messenger would sag about w L^2 / (8 T) = {sag:.4g} m, "
                f"more than catenary.encumbrance_m = {cat.encumbrance_m:g} m plus the contact wire's pre-sag "
                f"({presag:g} m): the droppers would need a negative length",
            )


def _check_size(case: Case, src: str) -> None:
    """The line within :data:`MAX_LINE_LENGTH_M` and the mesh within :data:`MAX_ELEMENTS_PER_WIRE` (an
    absurd size is refused here, before any array is made). The run length is not checked here (the verification runs a case at 1e-6 km/h
    for a set time); the sweep runner refuses variants of more than ``MAX_STEPS`` time steps."""
    cat, sc = case.catenary, case.scenario
    if cat.length_m > MAX_LINE_LENGTH_M:
        raise InputError(
            src, "catenary.spans", cat.spans,
            f"gives a line of {cat.length_m:g} m (catenary.spans times catenary.span_length_m); at most "
            f"{MAX_LINE_LENGTH_M:g} m",
        )
    elements = cat.length_m / sc.element_length_m
    if elements > MAX_ELEMENTS_PER_WIRE:
        raise InputError(
            src, "scenario.element_length_m", sc.element_length_m,
            f"gives {elements:.3g} elements per wire on a line of {cat.length_m:g} m (catenary.spans = {cat.spans} "
            f"times catenary.span_length_m); at most {MAX_ELEMENTS_PER_WIRE}: use longer elements or fewer spans",
        )


def case_from_dict(data: dict, source: str) -> Case:
    """Validate a parsed case file and build the :class:`Case`.

    ``data`` is the dict from ``tomllib``; ``source`` names it in error messages (a path or
    ``"<shipped:name>"``). Raises :class:`InputError` on the first problem found.
    """
    src = str(source)
    values = _read_section(data, SCHEMA, "", src)
    catenary = _build_catenary(values["catenary"], src)
    speeds = values["case"]["speeds_kmh"]
    scenario = _build_scenario(values["scenario"], speeds, src)
    case = Case(
        name=values["case"]["name"],
        catenary=catenary,
        pantograph=_build_pantograph(values["pantograph"], src),
        scenario=scenario,
        evaluation=_build_evaluation(values["evaluation"], catenary.spans, scenario.sample_rate_hz, src),
        speeds_kmh=speeds,
        description=values["case"]["description"],
        source=src,
        reference=values["reference"] if values["reference"] is not None else {},
        raw=copy.deepcopy(data),
    )
    _check_wires(catenary, src)
    _check_speeds(case, src)
    _check_size(case, src)
    return case


# --------------------------------------------------------------------------------------------------
# Overrides
# --------------------------------------------------------------------------------------------------

# Keys that exclude each other: setting one by override removes the other(s) from the copy.
_ALTERNATIVES = {
    "catenary.droppers": (("EA_N", "stiffness_N_per_m"),),
    "catenary.presag": (("midspan_m", "at_droppers_m"),),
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
                raise InputError(src, path, value, f"{_unknown_key_hint(key, list(schema.entries))} ({where})")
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


def apply_overrides(case: Case, overrides: dict[str, Any]) -> Case:
    """A new :class:`Case` with values set by dotted TOML path in a copy of ``case.raw``, re-validated.

    ``apply_overrides(case, {"catenary.contact_wire.tension_N": 22000.0, "scenario.speed_kmh": 300})``.
    The original case is untouched. Setting one of two exclusive keys (droppers ``EA_N`` /
    ``stiffness_N_per_m``, presag ``midspan_m`` / ``at_droppers_m``, ``clamp_mass_kg`` / the two
    specific clamp masses) replaces the other; a value of None removes a key. Unknown paths raise
    :class:`InputError` listing the valid keys at that level.
    """
    src = case.source
    raw = copy.deepcopy(case.raw) if case.raw is not None else {}
    for path, value in overrides.items():
        _set_path(raw, str(path), _plain(value), src)
    return case_from_dict(raw, src)


# --------------------------------------------------------------------------------------------------
# Files and shipped cases
# --------------------------------------------------------------------------------------------------


def _cases_dir():
    return importlib.resources.files("warpcat").joinpath("cases")


def _normalise(name: str) -> str:
    return name.strip().lower().replace("_", "-")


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


def _parse_toml(text: str, src: str) -> dict:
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
    return case_from_dict(_parse_toml(text, src), src)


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
        return case_from_dict(_parse_toml(text, src), src)
    if _looks_like_path(name):
        return _load_file(Path(name))
    raise InputError(
        name, "case", name,
        f"unknown case name; shipped cases: {', '.join(shipped.values())} (or give the path of a .toml file)",
    )
