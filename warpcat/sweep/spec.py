"""Sweep specifications (``sweeps/*.toml``): parsing and validation.

A sweep file names a base case, fixed overrides, the swept axes, derived parameters, how the
variants are evaluated and what is written::

    [sweep]
    name = "speed-tension"                 # default: the file's stem
    description = "..."
    base = "benchmark-55m"                 # a shipped case or a case file (relative to this file)

    [fixed]                                # dotted paths, applied to the base case (axes and derived
                                           # parameters may override them per variant)
    catenary.spans = 4
    evaluation.analysis_spans = [2, 3]

    [[axes]]                               # one table per axis; a grid (cartesian product) by default
    path = "scenario.speed_kmh"
    values = [250.0, 300.0, 350.0]         # a values list ...

    [[axes]]
    path = "catenary.contact_wire.tension_N"
    start = 18000.0                        # ... or a range: start, stop and step or count
    stop = 26000.0                         #     (stop included; spacing = "log" with count)
    step = 2000.0
    zip = "tensions"                       # axes with the same zip name vary together

    [[axes]]
    path = "pantograph.masses_kg[0]"       # an element of a list parameter
    distribution = "uniform"               # random axes: uniform (low, high), loguniform (low, high),
    low = 6.0                              #   normal (mean, std, optional low/high truncation)
    high = 9.0

    [sampling]                             # the design of the random axes (one factor of the grid)
    method = "lhs"                         # "random" | "lhs" | "sobol" (scipy.stats.qmc)
    samples = 16
    seed = 1

    [[derived]]                            # set from the variant's parameters by a formula
    path = "pantograph.static_force_N"     # (names: swept and earlier derived parameters, else the
    formula = "0.00097 * scenario.speed_kmh**2 + 70"   # base case's value; see warpcat.formula)

    [evaluation]                           # all optional: the case's settings by default
    window = [2, 3]                        # analysis spans, 1-based inclusive
    lowpass_hz = 20.0
    filter_order = 4
    criteria = true                        # true (packaged EN 50367 limits), false, or a criteria TOML
    statistics = ["mean_N", "std_N"]       # a subset of STATISTICS (default: all)

    [output]
    timeseries = false                     # keep the contact channels per sample (long, float32)
    timeseries_rate_hz = 200.0             # a divisor of scenario.sample_rate_hz (block means)
    max_variants = 100000                  # refuse larger designs
    max_timeseries_mb = 2048.0             # refuse larger (estimated) time-series output

    [execution]
    max_batch_size = 4                     # default: 4 on the CPU, 1024 on a GPU
    max_batch_memory_mb = 2048.0           # device memory per batch (estimate); default cpu 2048, GPU 8192

Every problem raises :class:`warpcat.errors.InputError` naming the sweep file, the field (e.g.
``axes[1].path``), the value and what is allowed.
"""
from __future__ import annotations

import dataclasses
import difflib
import hashlib
import json
import math
import numbers
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np

from warpcat.errors import InputError
from warpcat.spec import case_schema, schema
from warpcat.spec import load as case_load
from warpcat.spec.case import Case
from warpcat.formula import CONSTANTS, Formula, FormulaError, compile_formula

__all__ = ["SweepSpec", "Axis", "Derived", "Sampling", "EvaluationSettings", "OutputSettings",
           "ExecutionSettings", "load_sweep", "parse_sweep", "shipped_sweeps", "STATISTICS",
           "split_index", "overrides_for"]

#: Statistics of :func:`warpcat.evaluate` that ``evaluation.statistics`` may select (unit in the name).
STATISTICS = ("mean_N", "std_N", "stat_max_N", "stat_min_N", "actual_max_N", "actual_min_N",
              "loss_of_contact_percent", "max_uplift_mm", "vertical_range_mm")

DISTRIBUTIONS = ("uniform", "loguniform", "normal")
METHODS = ("random", "lhs", "sobol")

_TABLES = {
    "sweep": ("name", "description", "base"),
    "fixed": None,  # free: dotted paths
    "axes": ("path", "values", "start", "stop", "step", "count", "spacing", "zip", "distribution",
             "low", "high", "mean", "std"),
    "sampling": ("method", "samples", "seed", "scramble"),
    "derived": ("path", "formula"),
    "evaluation": ("window", "lowpass_hz", "filter_order", "criteria", "statistics"),
    "output": ("timeseries", "timeseries_rate_hz", "max_variants", "max_timeseries_mb"),
    "execution": ("max_batch_size", "max_batch_memory_mb", "layout"),
}

_INDEXED = re.compile(r"^(?P<path>[A-Za-z0-9_]+(?:\.[A-Za-z0-9_]+)*)(?:\[(?P<index>\d+)\])?$")


# --------------------------------------------------------------------------------------------------
# Data classes
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Axis:
    """One swept parameter.

    path: dotted path of the case parameter, optionally indexed (``pantograph.masses_kg[0]``)
    kind: "values", "range" or "distribution"
    values: the values (values and range axes), in order
    distribution: "uniform", "loguniform" or "normal" (distribution axes)
    params: the distribution's parameters (low, high, mean, std; as given)
    zip: name of the zip group (axes of one group vary together), or None
    index: position of the axis in the file's ``[[axes]]`` list
    dtype: "float", "int", "str" or "list": the column type in the variants table
    """

    path: str
    kind: str
    values: tuple = ()
    distribution: Optional[str] = None
    params: dict = field(default_factory=dict)
    zip: Optional[str] = None
    index: int = 0
    dtype: str = "float"

    @property
    def field(self) -> str:
        return f"axes[{self.index}]"


@dataclass(frozen=True)
class Derived:
    """A parameter set by a formula of the variant's other parameters (evaluated in file order)."""

    path: str
    formula: Formula
    index: int
    dtype: str = "float"

    @property
    def field(self) -> str:
        return f"derived[{self.index}]"


@dataclass(frozen=True)
class Sampling:
    """The design of the distribution axes: ``method`` ("random", "lhs", "sobol"), ``samples``, ``seed``."""

    method: str
    samples: int
    seed: int
    scramble: bool = True


@dataclass(frozen=True)
class EvaluationSettings:
    """How each variant is evaluated (None: the case's own setting)."""

    window: Optional[tuple[int, int]] = None
    lowpass_hz: Optional[float] = None
    filter_order: Optional[int] = None
    criteria: Optional[dict] = None          # the loaded criteria (None when criteria_enabled is False)
    criteria_enabled: bool = True
    criteria_source: str = "packaged"
    statistics: tuple[str, ...] = STATISTICS


@dataclass(frozen=True)
class OutputSettings:
    timeseries: bool = False
    timeseries_rate_hz: float = 200.0
    max_variants: int = 100_000
    max_timeseries_mb: float = 2048.0


@dataclass(frozen=True)
class ExecutionSettings:
    max_batch_size: Optional[int] = None
    max_batch_memory_mb: Optional[float] = None
    layout: Optional[str] = None  # the engine's kernel layout (warpcat.engine.LAYOUTS); None: its default


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep.

    name, description: from ``[sweep]``; source: the file (for messages); text: its text, sha256 its hash
    base_name: the base as written; base_case: the base case with the fixed overrides applied
    base_sha256: hash of the base case's content (with the fixed overrides)
    fixed: dotted path -> value; axes, derived: in file order; sampling: the random design or None
    constants: values of the base case that formulas read (dotted path -> number)
    """

    name: str
    description: str
    source: str
    text: str
    sha256: str
    base_name: str
    base_case: Case
    base_sha256: str
    fixed: dict
    axes: tuple[Axis, ...]
    derived: tuple[Derived, ...]
    sampling: Optional[Sampling]
    evaluation: EvaluationSettings
    output: OutputSettings
    execution: ExecutionSettings
    constants: dict = field(default_factory=dict)

    @property
    def parameters(self) -> list[str]:
        """Columns of the variants table after ``variant``: the axes' paths, then the derived ones."""
        return [a.path for a in self.axes] + [d.path for d in self.derived]

    @property
    def n_variants(self) -> int:
        """Number of variants of the design (product of the factor sizes)."""
        return math.prod(size for _, size in factor_sizes(self.axes, self.sampling))

    def dtype_of(self, path: str) -> str:
        for a in self.axes:
            if a.path == path:
                return a.dtype
        for d in self.derived:
            if d.path == path:
                return d.dtype
        raise KeyError(path)


def factor_sizes(axes, sampling) -> list[tuple[str, int]]:
    """(factor label, size) of the grid's factors in order of first appearance.

    A plain axis is its own factor; the axes of a zip group form one; all distribution axes form one
    (``sampling.samples`` points).
    """
    out: list[tuple[str, int]] = []
    seen = set()
    for a in axes:
        if a.kind == "distribution":
            label, size = "<sampling>", sampling.samples
        elif a.zip is not None:
            label, size = f"zip:{a.zip}", len(a.values)
        else:
            label, size = f"axis:{a.index}", len(a.values)
        if label not in seen:
            seen.add(label)
            out.append((label, size))
    return out


# --------------------------------------------------------------------------------------------------
# Small checkers
# --------------------------------------------------------------------------------------------------


def _is_number(x: Any) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, bool)


def _hint(key: str, allowed) -> str:
    close = difflib.get_close_matches(key, list(allowed), n=1)
    did = f"; did you mean {close[0]!r}?" if close else ""
    return f"unknown key{did}; allowed keys: {', '.join(allowed)}"


def _number(value, src, fld, positive=False, nonneg=False) -> float:
    if not _is_number(value):
        raise InputError(src, fld, value, f"expected a number, got {type(value).__name__}")
    x = float(value)
    if not math.isfinite(x):
        raise InputError(src, fld, value, "must be a finite number")
    if positive and x <= 0:
        raise InputError(src, fld, value, "must be > 0")
    if nonneg and x < 0:
        raise InputError(src, fld, value, "must be >= 0")
    return x


def _integer(value, src, fld, minimum=None) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InputError(src, fld, value, f"expected an integer, got {type(value).__name__}")
    if minimum is not None and value < minimum:
        raise InputError(src, fld, value, f"must be >= {minimum}")
    return int(value)


def _bool(value, src, fld) -> bool:
    if not isinstance(value, bool):
        raise InputError(src, fld, value, "expected true or false")
    return value


def _string(value, src, fld) -> str:
    if not isinstance(value, str):
        raise InputError(src, fld, value, f"expected a string, got {type(value).__name__}")
    return value


def _table(data: dict, name: str, src: str, array: bool = False):
    value = data.get(name)
    if value is None:
        return [] if array else {}
    if array:
        if isinstance(value, dict):
            raise InputError(src, name, "[" + name + "]",
                             f"must be an array of tables: write [[{name}]] (double brackets), one per entry")
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise InputError(src, name, value, f"must be an array of tables ([[{name}]])")
        return value
    if not isinstance(value, dict):
        raise InputError(src, name, value, f"must be a table ([{name}])")
    return value


def _check_keys(table: dict, allowed, src: str, prefix: str) -> None:
    for key in table:
        if key not in allowed:
            raise InputError(src, f"{prefix}.{key}", table[key], _hint(key, allowed))


def split_index(path: str) -> tuple[str, Optional[int]]:
    """``"pantograph.masses_kg[0]"`` -> ``("pantograph.masses_kg", 0)``; no index -> (path, None)."""
    m = _INDEXED.match(path)
    if not m:
        raise ValueError(path)
    idx = m.group("index")
    return m.group("path"), (int(idx) if idx is not None else None)


def _raw_get(raw: dict, path: str):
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
                current = _raw_get(raw, base)
            lists[base] = list(current)
        lists[base][idx] = value
    for base, lst in lists.items():
        out[base] = lst
    return out


# --------------------------------------------------------------------------------------------------
# Parameters: path and value checks against the case schema
# --------------------------------------------------------------------------------------------------


def _schema_key(path: str, src: str, fld: str):
    """(Key of the case schema, list index or None) for a sweep parameter ``path``; InputError if unknown."""
    try:
        base, idx = split_index(path)
    except ValueError:
        raise InputError(src, fld, path,
                         "a dotted parameter path like catenary.contact_wire.tension_N or pantograph.masses_kg[0]"
                         ) from None
    parts = base.split(".")
    table = case_schema.SCHEMA
    for i, key in enumerate(parts):
        level = ".".join(parts[:i])
        if table.free:
            raise InputError(src, fld, path, "parameters below [reference] are not simulation inputs")
        if key not in table.entries:
            where = f"in [{level}]" if level else "at the top level"
            raise InputError(src, fld, path,
                             f"not a case parameter: {schema.unknown_key_hint(key, list(table.entries))} ({where})")
        entry = table.entries[key]
        last = i == len(parts) - 1
        if isinstance(entry, schema.Section):
            if entry.free:
                raise InputError(src, fld, path, "parameters below [reference] are not simulation inputs")
            if last:
                raise InputError(src, fld, path,
                                 f"[{base}] is a table, not a value; give one of its keys: {', '.join(entry.entries)}")
            table = entry
        elif not last:
            raise InputError(src, fld, path, f"{'.'.join(parts[: i + 1])} is a value, not a table; it has no keys")
        else:
            if idx is not None and not isinstance(entry.kind, (schema.NumberList, schema.IntegerList)):
                raise InputError(src, fld, path, f"{base} is not a list; index only list parameters")
            return entry, idx
    raise InputError(src, fld, path, "a dotted parameter path")  # pragma: no cover


def _element_kind(entry, idx):
    kind = entry.kind
    if idx is None:
        return kind
    if isinstance(kind, schema.NumberList):
        return schema.Number(kind.check)
    return schema.Integer(kind.check)


def _dtype_of_kind(kind) -> str:
    if isinstance(kind, schema.Integer):
        return "int"
    if isinstance(kind, (schema.Number, schema.NumberOrList)):
        return "float"
    if isinstance(kind, (schema.Text, schema.Choice)):
        return "str"
    return "list"


def _check_value(kind, value, src: str, fld: str, path: str):
    """The parsed value (float for Number kinds, int, str, list) or an InputError naming the parameter."""
    try:
        parsed = kind.parse(value, fld, src)
    except InputError as e:
        raise InputError(src, fld, value, f"{path}: {e.allowed}") from None
    if isinstance(parsed, tuple):
        return list(parsed)
    return parsed


def _check_indexed_base(path: str, raw: dict, src: str, fld: str) -> None:
    base, idx = split_index(path)
    if idx is None:
        return
    try:
        current = _raw_get(raw, base)
    except KeyError:
        raise InputError(src, fld, path,
                         f"{base} is not set in the base case: only elements of lists the base case (or [fixed]) "
                         "sets can be swept") from None
    if not isinstance(current, list) or idx >= len(current):
        n = len(current) if isinstance(current, list) else 0
        raise InputError(src, fld, path, f"index {idx} outside {base}, which has {n} elements (0 .. {n - 1})")


# --------------------------------------------------------------------------------------------------
# Sections
# --------------------------------------------------------------------------------------------------


def _flatten(table: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in table.items():
        key = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict):
            out.update(_flatten(v, key))
        else:
            out[key] = v
    return out


def _resolve_base(base: str, src: str, base_dir: Optional[Path]) -> Case:
    if case_load.is_shipped(base):
        return case_load.load_case(base)
    p = Path(base)
    if not p.is_absolute() and base_dir is not None and (base_dir / p).exists():
        p = base_dir / p
    if p.is_file():
        return case_load.load_case(p)
    raise InputError(src, "sweep.base", base,
                     f"a shipped case ({', '.join(case_load.shipped_cases())}) or a case file (a path relative to "
                     "the sweep file or the working directory)")


def _apply_fixed(base: Case, fixed: dict, src: str) -> Case:
    try:
        over = overrides_for(fixed, base.raw)
    except KeyError as e:
        raise InputError(src, f"fixed.{e.args[0]}", fixed, "only elements of lists the base case sets") from None
    try:
        return base.with_overrides(over)
    except InputError as e:
        where = f"fixed.{e.field}" if e.field in fixed or e.field in over else "fixed"
        shown = e.value
        extra = "" if e.field in fixed else f" (the base case's {e.field}, after the fixed overrides)"
        raise InputError(src, where, shown, f"{e.allowed}{extra}") from None


def _range_values(ax: dict, src: str, fld: str, kind) -> list:
    for key in ("start", "stop"):
        if key not in ax:
            raise InputError(src, f"{fld}.{key}", "<missing>", "a range needs start, stop and one of step or count")
    start = _number(ax["start"], src, f"{fld}.start")
    stop = _number(ax["stop"], src, f"{fld}.stop")
    has_step, has_count = "step" in ax, "count" in ax
    if has_step == has_count:
        raise InputError(src, f"{fld}.step", ax.get("step", "<missing>"),
                         "give exactly one of step or count for a range")
    spacing = _string(ax.get("spacing", "linear"), src, f"{fld}.spacing")
    if spacing not in ("linear", "log"):
        raise InputError(src, f"{fld}.spacing", spacing, "one of 'linear', 'log'")
    integer = isinstance(kind, schema.Integer)
    if has_step:
        if spacing == "log":
            raise InputError(src, f"{fld}.spacing", spacing, "'log' spacing needs count, not step")
        step = _number(ax["step"], src, f"{fld}.step")
        if step == 0 or (stop - start) * step < 0:
            raise InputError(src, f"{fld}.step", ax["step"],
                             f"must be non-zero and point from start = {start:g} towards stop = {stop:g}")
        n = int(math.floor((stop - start) / step + 1e-9)) + 1
        if n > 10_000_000:
            raise InputError(src, f"{fld}.step", ax["step"], f"gives {n} values; at most 10000000")
        vals = [start + k * step for k in range(n)]
    else:
        n = _integer(ax["count"], src, f"{fld}.count", minimum=1)
        if n > 10_000_000:
            raise InputError(src, f"{fld}.count", n, "at most 10000000")
        if spacing == "log":
            if start <= 0 or stop <= 0:
                raise InputError(src, f"{fld}.start", ax["start"], "'log' spacing needs start > 0 and stop > 0")
            vals = list(np.geomspace(start, stop, n)) if n > 1 else [start]
        else:
            vals = list(np.linspace(start, stop, n)) if n > 1 else [start]
    out = []
    for v in vals:
        v = float(f"{float(v):.12g}")  # no float noise like 0.30000000000000004
        if integer:
            if v != round(v):
                raise InputError(src, fld, v, "an integer parameter needs integer range values (use an integer step)")
            v = int(round(v))
        out.append(v)
    return out


def _parse_axes(axes_raw: list, base: Case, src: str, sampling_raw: dict) -> tuple[Axis, ...]:
    axes: list[Axis] = []
    seen: dict[str, int] = {}
    zips: dict[str, Axis] = {}
    for i, ax in enumerate(axes_raw):
        fld = f"axes[{i}]"
        _check_keys(ax, _TABLES["axes"], src, fld)
        if "path" not in ax:
            raise InputError(src, f"{fld}.path", "<missing>", "required: the dotted parameter path of the axis")
        path = _string(ax["path"], src, f"{fld}.path")
        if path in seen:
            raise InputError(src, f"{fld}.path", path, f"already swept by axes[{seen[path]}]; each parameter once")
        seen[path] = i
        entry, idx = _schema_key(path, src, f"{fld}.path")
        _check_indexed_base(path, base.raw, src, f"{fld}.path")
        kind = _element_kind(entry, idx)
        dtype = _dtype_of_kind(kind)
        forms = [k for k in ("values", "start", "distribution") if k in ax]
        if "stop" in ax and "start" not in ax:
            forms.append("start")
        if len(forms) != 1:
            raise InputError(src, fld, {k: ax[k] for k in ax if k != "path"} or "<nothing>",
                             "give exactly one of: values = [...], a range (start, stop, step or count), "
                             "or distribution = 'uniform' | 'loguniform' | 'normal'")
        form = forms[0]
        zip_name = None
        if "zip" in ax:
            zip_name = _string(ax["zip"], src, f"{fld}.zip")
            if form == "distribution":
                raise InputError(src, f"{fld}.zip", zip_name,
                                 "distribution axes are sampled together by [sampling]; they cannot be zipped")
        range_keys = ("stop", "step", "count", "spacing")
        dist_keys = ("low", "high", "mean", "std")
        if form == "values":
            stray = [k for k in range_keys + dist_keys if k in ax]
            if stray:
                raise InputError(src, f"{fld}.{stray[0]}", ax[stray[0]], "not allowed with values = [...]")
            values = ax["values"]
            if not isinstance(values, list):
                raise InputError(src, f"{fld}.values", values, "a list of values, e.g. values = [250.0, 300.0]")
            if not values:
                raise InputError(src, f"{fld}.values", values, "empty axis: give at least one value")
            parsed = [_check_value(kind, v, src, f"{fld}.values[{j}]", path) for j, v in enumerate(values)]
            if any(isinstance(p, list) for p in parsed):
                if not all(isinstance(p, list) for p in parsed):
                    raise InputError(src, f"{fld}.values", values,
                                     "all lists or all single values (one column type per axis)")
                dtype = "list"  # e.g. catenary.span_length_m = [[55.0, 50.0, 55.0], ...]
            if dtype == "list":
                pass
            elif len({json.dumps(p) for p in parsed}) != len(parsed):
                raise InputError(src, f"{fld}.values", values, "values must not repeat")
            axis = Axis(path=path, kind="values", values=tuple(parsed), zip=zip_name, index=i, dtype=dtype)
        elif form == "start":
            stray = [k for k in dist_keys if k in ax]
            if stray:
                raise InputError(src, f"{fld}.{stray[0]}", ax[stray[0]], "not allowed with a range")
            if dtype not in ("float", "int"):
                raise InputError(src, fld, path, "a range needs a numeric parameter")
            vals = _range_values(ax, src, fld, kind)
            parsed = [_check_value(kind, v, src, f"{fld}.values[{j}]", path) for j, v in enumerate(vals)]
            axis = Axis(path=path, kind="range", values=tuple(parsed), zip=zip_name, index=i, dtype=dtype)
        else:
            stray = [k for k in range_keys if k in ax]
            if stray:
                raise InputError(src, f"{fld}.{stray[0]}", ax[stray[0]], "not allowed with a distribution")
            if dtype != "float":
                raise InputError(src, f"{fld}.distribution", ax["distribution"],
                                 f"random axes need a real-valued parameter; {path} is {dtype}")
            dist = _string(ax["distribution"], src, f"{fld}.distribution")
            if dist not in DISTRIBUTIONS:
                raise InputError(src, f"{fld}.distribution", dist, f"one of {', '.join(DISTRIBUTIONS)}")
            need = {"uniform": ("low", "high"), "loguniform": ("low", "high"), "normal": ("mean", "std")}[dist]
            allowed = need + (("low", "high") if dist == "normal" else ())
            for k in dist_keys:
                if k in ax and k not in allowed:
                    raise InputError(src, f"{fld}.{k}", ax[k], f"not a parameter of a {dist} distribution "
                                                                f"(it takes {', '.join(allowed)})")
            params = {}
            for k in need:
                if k not in ax:
                    raise InputError(src, f"{fld}.{k}", "<missing>", f"a {dist} distribution needs {' and '.join(need)}")
            for k in allowed:
                if k in ax:
                    params[k] = _number(ax[k], src, f"{fld}.{k}", positive=(k == "std"))
            lo, hi = params.get("low"), params.get("high")
            if lo is not None and hi is not None and not lo < hi:
                raise InputError(src, f"{fld}.high", ax["high"], f"must be > low = {lo:g}")
            if dist == "loguniform" and lo <= 0:
                raise InputError(src, f"{fld}.low", ax["low"], "a loguniform distribution needs low > 0")
            for k in ("low", "high", "mean"):
                if k in params:
                    _check_value(kind, params[k], src, f"{fld}.{k}", path)
            if not sampling_raw:
                raise InputError(src, f"{fld}.distribution", dist,
                                 "random axes need a [sampling] table (method = 'random' | 'lhs' | 'sobol', "
                                 "samples, seed)")
            axis = Axis(path=path, kind="distribution", distribution=dist, params=params, index=i, dtype="float")
        if zip_name is not None:
            if zip_name in zips and len(zips[zip_name].values) != len(axis.values):
                first = zips[zip_name]
                raise InputError(src, f"{fld}.values", f"{len(axis.values)} values",
                                 f"zip group {zip_name!r} needs axes of equal length: {first.field} "
                                 f"({first.path}) has {len(first.values)} values")
            zips.setdefault(zip_name, axis)
        axes.append(axis)
    return tuple(axes)


def _parse_sampling(s: dict, axes, src: str) -> Optional[Sampling]:
    if not s:
        return None
    _check_keys(s, _TABLES["sampling"], src, "sampling")
    if not any(a.kind == "distribution" for a in axes):
        raise InputError(src, "sampling", "[sampling]", "only used with axes that have a distribution; none has")
    for key in ("method", "samples", "seed"):
        if key not in s:
            raise InputError(src, f"sampling.{key}", "<missing>", "required: method, samples and seed")
    method = _string(s["method"], src, "sampling.method")
    if method not in METHODS:
        raise InputError(src, "sampling.method", method, f"one of {', '.join(METHODS)}")
    samples = _integer(s["samples"], src, "sampling.samples", minimum=1)
    seed = _integer(s["seed"], src, "sampling.seed", minimum=0)
    scramble = _bool(s.get("scramble", True), src, "sampling.scramble")
    if "scramble" in s and method != "sobol":
        raise InputError(src, "sampling.scramble", s["scramble"], "only used with method = 'sobol'")
    if method == "sobol" and samples & (samples - 1):
        raise InputError(src, "sampling.samples", samples,
                         "a power of 2 for Sobol' sequences (their balance properties need it), e.g. "
                         f"{1 << (samples.bit_length() - 1)} or {1 << samples.bit_length()}")
    return Sampling(method=method, samples=samples, seed=seed, scramble=scramble)


def _base_value(case: Case, name: str):
    """A number of the base case at dotted ``name`` (raw TOML first, then the dataclasses), or KeyError."""
    base, idx = split_index(name)
    try:
        value = _raw_get(case.raw, base)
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
    if not _is_number(value):
        raise KeyError(name)
    return float(value)


def _parse_derived(derived_raw: list, base: Case, axes, fixed: dict, src: str):
    out: list[Derived] = []
    constants: dict = {}
    axis_paths = {a.path: a for a in axes}
    for i, d in enumerate(derived_raw):
        fld = f"derived[{i}]"
        _check_keys(d, _TABLES["derived"], src, fld)
        for key in ("path", "formula"):
            if key not in d:
                raise InputError(src, f"{fld}.{key}", "<missing>", "required: path and formula")
        path = _string(d["path"], src, f"{fld}.path")
        entry, idx = _schema_key(path, src, f"{fld}.path")
        _check_indexed_base(path, base.raw, src, f"{fld}.path")
        kind = _element_kind(entry, idx)
        dtype = _dtype_of_kind(kind)
        if dtype not in ("float", "int"):
            raise InputError(src, f"{fld}.path", path, f"derived parameters must be numbers; {path} is {dtype}")
        if path in axis_paths:
            raise InputError(src, f"{fld}.path", path, f"already swept by {axis_paths[path].field}")
        if any(o.path == path for o in out):
            raise InputError(src, f"{fld}.path", path, "derived twice")
        text = d["formula"]
        try:
            formula = compile_formula(text)
        except FormulaError as e:
            raise InputError(src, f"{fld}.formula", text, str(e)) from None
        earlier = {o.path for o in out}
        later = {o.get("path") for o in derived_raw[i + 1:]}
        for name in formula.names:
            if name in axis_paths or name in earlier:
                continue
            if name in later and name != path:
                raise InputError(src, f"{fld}.formula", text,
                                 f"{name} is derived later; derived parameters are evaluated in file order")
            try:
                constants[name] = _base_value(base, name)
            except KeyError:
                swept = ", ".join(list(axis_paths) + sorted(earlier)) or "none"
                raise InputError(src, f"{fld}.formula", text,
                                 f"unknown name {name!r}: a formula may use the swept parameters ({swept}), earlier "
                                 "derived parameters, numbers of the base case by dotted path (e.g. "
                                 f"scenario.speed_kmh), the constants {', '.join(CONSTANTS)} and math functions"
                                 ) from None
        out.append(Derived(path=path, formula=formula, index=i, dtype=dtype))
    return tuple(out), constants


def _parse_evaluation(e: dict, base: Case, axes, derived, src: str, base_dir: Optional[Path]) -> EvaluationSettings:
    _check_keys(e, _TABLES["evaluation"], src, "evaluation")
    varied = {a.path for a in axes} | {d.path for d in derived}
    window = None
    if "window" in e:
        w = e["window"]
        if (not isinstance(w, list) or len(w) != 2 or not all(isinstance(x, int) and not isinstance(x, bool) for x in w)):
            raise InputError(src, "evaluation.window", w, "[first_span, last_span]: two integers, 1-based inclusive")
        spans = base.catenary.spans
        if "catenary.spans" not in varied and not 1 <= w[0] <= w[1] <= spans:
            raise InputError(src, "evaluation.window", w,
                             f"1 <= first <= last <= catenary.spans = {spans} (the base case with [fixed])")
        window = (int(w[0]), int(w[1]))
    lowpass = None
    if "lowpass_hz" in e:
        lowpass = _number(e["lowpass_hz"], src, "evaluation.lowpass_hz", positive=True)
        fs = base.scenario.sample_rate_hz
        if lowpass >= 0.5 * fs:
            raise InputError(src, "evaluation.lowpass_hz", e["lowpass_hz"],
                             f"below half the sample rate (scenario.sample_rate_hz / 2 = {0.5 * fs:g} Hz)")
    order = _integer(e["filter_order"], src, "evaluation.filter_order", minimum=1) if "filter_order" in e else None
    if order is not None and not case_schema.FILTER_ORDER.test(order):
        raise InputError(src, "evaluation.filter_order", order, case_schema.FILTER_ORDER.text)
    crit_value = e.get("criteria", True)
    criteria, enabled, crit_src = None, True, "packaged"
    from warpcat.analysis import load_criteria

    if isinstance(crit_value, bool):
        enabled = crit_value
        if enabled:
            criteria = load_criteria()
    elif isinstance(crit_value, str):
        p = Path(crit_value)
        if not p.is_absolute() and base_dir is not None and (base_dir / p).exists():
            p = base_dir / p
        try:
            criteria = load_criteria(p)
        except FileNotFoundError:
            raise InputError(src, "evaluation.criteria", crit_value, "an existing criteria TOML file") from None
        except ValueError as exc:
            raise InputError(src, "evaluation.criteria", crit_value, f"a valid criteria file: {exc}") from None
        crit_src = str(p)
    else:
        raise InputError(src, "evaluation.criteria", crit_value,
                         "true (the packaged EN 50367 limits), false (no criteria) or the path of a criteria TOML file")
    stats = STATISTICS
    if "statistics" in e:
        s = e["statistics"]
        if not isinstance(s, list) or not s:
            raise InputError(src, "evaluation.statistics", s, f"a non-empty list of: {', '.join(STATISTICS)}")
        for j, name in enumerate(s):
            if name not in STATISTICS:
                raise InputError(src, f"evaluation.statistics[{j}]", name,
                                 f"{_hint(str(name), STATISTICS).replace('unknown key', 'unknown statistic').replace('allowed keys', 'allowed')}")
        stats = tuple(dict.fromkeys(s))
    return EvaluationSettings(window=window, lowpass_hz=lowpass, filter_order=order, criteria=criteria,
                              criteria_enabled=enabled, criteria_source=crit_src, statistics=stats)


def _parse_output(o: dict, base: Case, src: str) -> OutputSettings:
    _check_keys(o, _TABLES["output"], src, "output")
    ts = _bool(o.get("timeseries", False), src, "output.timeseries")
    fs = base.scenario.sample_rate_hz
    rate = OutputSettings.timeseries_rate_hz
    if "timeseries_rate_hz" in o:
        rate = _number(o["timeseries_rate_hz"], src, "output.timeseries_rate_hz", positive=True)
    k = fs / rate
    if abs(k - round(k)) > 1e-9 * k or round(k) < 1:
        divisors = [fs / n for n in (1, 2, 4, 5, 10, 20) if fs / n == int(fs / n)]
        raise InputError(src, "output.timeseries_rate_hz", o.get("timeseries_rate_hz", rate),
                         f"a divisor of scenario.sample_rate_hz = {fs:g} Hz (block means of whole samples), e.g. "
                         + ", ".join(f"{d:g}" for d in divisors))
    maxv = _integer(o.get("max_variants", OutputSettings.max_variants), src, "output.max_variants", minimum=1)
    maxmb = _number(o.get("max_timeseries_mb", OutputSettings.max_timeseries_mb), src, "output.max_timeseries_mb",
                    positive=True)
    return OutputSettings(timeseries=ts, timeseries_rate_hz=rate, max_variants=maxv, max_timeseries_mb=maxmb)


def _parse_execution(x: dict, src: str) -> ExecutionSettings:
    _check_keys(x, _TABLES["execution"], src, "execution")
    size = _integer(x["max_batch_size"], src, "execution.max_batch_size", minimum=1) if "max_batch_size" in x else None
    mem = (_number(x["max_batch_memory_mb"], src, "execution.max_batch_memory_mb", positive=True)
           if "max_batch_memory_mb" in x else None)
    layout = None
    if "layout" in x:
        from warpcat.engine import LAYOUTS

        layout = _string(x["layout"], src, "execution.layout")
        if layout not in LAYOUTS:
            raise InputError(src, "execution.layout", layout, f"one of {', '.join(LAYOUTS)}")
    return ExecutionSettings(max_batch_size=size, max_batch_memory_mb=mem, layout=layout)


_DURATION_PATHS = ("scenario.speed_kmh", "catenary.spans", "catenary.span_length_m", "scenario.pantographs",
                   "scenario.pantograph_spacing_m")


def estimate_timeseries_mb(spec: "SweepSpec") -> float:
    """Estimated size of the time-series output [MB] (uncompressed, float32 columns).

    Rows = sum over the variants of pantographs * run duration * ``output.timeseries_rate_hz``, the
    duration (line length + spacing of the pantographs, over the speed) from each variant's own values
    where the axes or derived parameters set them (speed, spans, span lengths, pantographs, spacing)."""
    case = spec.base_case
    sc, cat = case.scenario, case.catenary
    base = {"scenario.speed_kmh": sc.speed_kmh, "catenary.spans": cat.spans,
            "catenary.span_length_m": list(cat.span_lengths_m), "scenario.pantographs": sc.pantographs,
            "scenario.pantograph_spacing_m": sc.pantograph_spacing_m}
    varied = [p for p in spec.parameters if split_index(p)[0] in _DURATION_PATHS]
    if varied:
        from warpcat.sweep.design import expand

        rows = expand(spec)[varied].to_dict("records")
    else:
        rows = [{}]
    total = 0.0
    for row in rows:
        values = dict(base)
        lists: dict = {}
        for path, v in row.items():
            b, idx = split_index(path)
            if v is None or (isinstance(v, float) and math.isnan(v)):
                continue
            if idx is None:
                values[b] = v
            else:
                lists.setdefault(b, list(values[b]) if isinstance(values[b], list) else [values[b]] * cat.spans)
                if idx < len(lists[b]):
                    lists[b][idx] = v
        values.update(lists)
        lengths = values["catenary.span_length_m"]
        spans = int(values["catenary.spans"])
        if isinstance(lengths, (list, tuple)):
            line = float(sum(lengths)) if len(lengths) == spans else float(np.mean(lengths)) * spans
        else:
            line = float(lengths) * spans
        panto = int(values["scenario.pantographs"])
        speed = float(values["scenario.speed_kmh"])
        if speed <= 0:
            continue
        duration = (line + (panto - 1) * float(values["scenario.pantograph_spacing_m"])) / (speed / 3.6)
        total += panto * duration * spec.output.timeseries_rate_hz
    n_rows = total * (spec.n_variants / len(rows))
    return n_rows * 9 * 4 / 1e6


def check_output_size(spec: "SweepSpec", timeseries: bool, src: Optional[str] = None) -> None:
    """InputError if the design is larger than the output settings allow."""
    src = src or spec.source
    n = spec.n_variants
    if n > spec.output.max_variants:
        raise InputError(src, "axes", f"{n} variants",
                         f"at most output.max_variants = {spec.output.max_variants} variants; reduce the axes or raise "
                         "output.max_variants")
    if timeseries:
        mb = estimate_timeseries_mb(spec)
        if mb > spec.output.max_timeseries_mb:
            raise InputError(src, "output.timeseries", True,
                             f"about {mb:.4g} MB of time series (estimated) for {n} variants at "
                             f"{spec.output.timeseries_rate_hz:g} Hz, above output.max_timeseries_mb = "
                             f"{spec.output.max_timeseries_mb:g}; lower output.timeseries_rate_hz, use fewer variants, "
                             "raise output.max_timeseries_mb or switch the time series off")


def _case_sha(case: Case) -> str:
    doc = json.dumps(case.raw, sort_keys=True, default=str)
    return hashlib.sha256(doc.encode()).hexdigest()


def parse_sweep(text: str, source: str = "<string>", base_dir: Union[str, Path, None] = None) -> SweepSpec:
    """Validate the text of a sweep file and build the :class:`SweepSpec`.

    ``source`` names the file in messages; relative paths in it (base case, criteria) are looked up in
    ``base_dir`` first, then in the working directory.
    """
    src = str(source)
    base_dir = Path(base_dir) if base_dir is not None else None
    data = case_load.parse_toml(text, src)  # errors name the line and column
    for key in data:
        if key not in _TABLES:
            raise InputError(src, key, data[key], _hint(key, _TABLES).replace("allowed keys", "allowed tables"))
    sweep = _table(data, "sweep", src)
    _check_keys(sweep, _TABLES["sweep"], src, "sweep")
    if "base" not in sweep:
        raise InputError(src, "sweep.base", "<missing>", "required: a shipped case name or the path of a case file")
    base_name = _string(sweep["base"], src, "sweep.base")
    stem = Path(src).stem if not src.startswith("<") else "sweep"
    name = _string(sweep.get("name", stem), src, "sweep.name")
    description = _string(sweep.get("description", ""), src, "sweep.description")
    base0 = _resolve_base(base_name, src, base_dir)
    fixed = _flatten(_table(data, "fixed", src))
    for path, value in fixed.items():
        entry, idx = _schema_key(path, src, f"fixed.{path}")
        _check_indexed_base(path, base0.raw, src, f"fixed.{path}")
        _check_value(_element_kind(entry, idx), value, src, f"fixed.{path}", path)
    base = _apply_fixed(base0, fixed, src) if fixed else base0
    sampling_raw = _table(data, "sampling", src)
    axes = _parse_axes(_table(data, "axes", src, array=True), base, src, sampling_raw)
    for a in axes:
        b, idx = split_index(a.path)
        if idx is None and any(split_index(o.path)[0] == b and o is not a for o in axes):
            raise InputError(src, f"{a.field}.path", a.path, "its elements are swept by another axis")
    sampling = _parse_sampling(sampling_raw, axes, src)
    derived, constants = _parse_derived(_table(data, "derived", src, array=True), base, axes, fixed, src)
    evaluation = _parse_evaluation(_table(data, "evaluation", src), base, axes, derived, src, base_dir)
    output = _parse_output(_table(data, "output", src), base, src)
    execution = _parse_execution(_table(data, "execution", src), src)
    spec = SweepSpec(
        name=name, description=description, source=src, text=text,
        sha256=hashlib.sha256(text.encode("utf-8")).hexdigest(), base_name=base_name, base_case=base,
        base_sha256=_case_sha(base), fixed=fixed, axes=axes, derived=derived, sampling=sampling,
        evaluation=evaluation, output=output, execution=execution, constants=constants,
    )
    check_output_size(spec, output.timeseries)
    return spec


def _sweeps_dirs() -> list[Path]:
    here = Path(__file__).resolve().parents[2] / "sweeps"
    dirs = [Path.cwd() / "sweeps", here]
    out = []
    for d in dirs:
        if d.is_dir() and d.resolve() not in [o.resolve() for o in out]:
            out.append(d)
    return out


def shipped_sweeps() -> list[str]:
    """Names of the sweeps in ``sweeps/`` (of the working directory and of the source tree), sorted."""
    names = set()
    for d in _sweeps_dirs():
        names.update(p.stem for p in d.glob("*.toml"))
    return sorted(names)


def load_sweep(path_or_name: Union[str, os.PathLike]) -> SweepSpec:
    """Load a sweep by path or by the name of a shipped sweep (``"quickstart"`` -> ``sweeps/quickstart.toml``)."""
    if isinstance(path_or_name, SweepSpec):
        return path_or_name
    name = os.fspath(path_or_name)
    p = Path(name)
    if not p.is_file() and not isinstance(path_or_name, os.PathLike) and "/" not in name and os.sep not in name:
        stem = name[: -len(".toml")] if name.endswith(".toml") else name
        for d in _sweeps_dirs():
            if (d / f"{stem}.toml").is_file():
                p = d / f"{stem}.toml"
                break
        else:
            raise InputError(name, "sweep", name,
                             f"no such file and no shipped sweep of that name; shipped: {', '.join(shipped_sweeps())}")
    try:
        text = p.read_bytes().decode("utf-8")
    except OSError as error:
        raise InputError(str(p), "file", str(p), f"cannot read the sweep file: {error.strerror or error}") from None
    except UnicodeDecodeError as error:
        raise InputError(str(p), "file", str(p), f"not UTF-8 text: {error}") from None
    return parse_sweep(text, str(p), p.parent)
