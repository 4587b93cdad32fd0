"""The varied parameters of a sweep file: ``[[axes]]`` (values, ranges, distributions), ``[sampling]``
and ``[[derived]]`` (formulas of the other parameters, see :mod:`warpcat.formula`).

Every parameter path and value is checked against the case schema (:mod:`warpcat.sweep.parameters`);
every problem raises :class:`~warpcat.errors.InputError` naming the sweep file, the field (e.g.
``axes[1].path``), the value and what is allowed.
"""
from __future__ import annotations

import json
import math
from typing import Optional

import numpy as np

from warpcat.errors import InputError
from warpcat.formula import CONSTANTS, FormulaError, compile_formula
from warpcat.spec.case import Case
from warpcat.spec.schema import (ANY, AT_LEAST_ONE, MISSING, NON_NEGATIVE, POSITIVE, Boolean, Check, Choice, Integer,
                                 Number, Text, check_keys)
from warpcat.sweep.parameters import (base_value, check_indexed_base, check_value, dtype_of_kind, element_kind,
                                      schema_key)
from warpcat.sweep.sweepspec import DISTRIBUTIONS, MAX_REPLICATES, METHODS, SEED_PATH, Axis, Derived, Sampling

__all__ = ["parse_axes", "parse_sampling", "parse_derived", "check_replicate_seed", "AXIS_KEYS", "SAMPLING_KEYS",
           "DERIVED_KEYS", "REPLICATES"]

AXIS_KEYS = ("path", "values", "start", "stop", "step", "count", "spacing", "zip", "distribution", "low", "high",
             "mean", "std")
SAMPLING_KEYS = ("method", "samples", "seed", "scramble", "replicates")
#: the range of ``sampling.replicates``
REPLICATES = Check(lambda n: 1 <= n <= MAX_REPLICATES, f"must be >= 1 and <= {MAX_REPLICATES}")
DERIVED_KEYS = ("path", "formula")


def _range_values(ax: dict, src: str, fld: str, kind) -> list:
    """The values of a range axis (start, stop, step or count, spacing), checked and rounded to 12 digits."""
    for key in ("start", "stop"):
        if key not in ax:
            raise InputError(src, f"{fld}.{key}", MISSING, "a range needs start, stop and one of step or count")
    start = Number().parse(ax["start"], f"{fld}.start", src)
    stop = Number().parse(ax["stop"], f"{fld}.stop", src)
    has_step, has_count = "step" in ax, "count" in ax
    if has_step == has_count:
        raise InputError(src, f"{fld}.step", ax.get("step", MISSING),
                         "give exactly one of step or count for a range")
    spacing = Choice(("linear", "log")).parse(ax.get("spacing", "linear"), f"{fld}.spacing", src)
    integer = isinstance(kind, Integer)
    if has_step:
        if spacing == "log":
            raise InputError(src, f"{fld}.spacing", spacing, "'log' spacing needs count, not step")
        step = Number().parse(ax["step"], f"{fld}.step", src)
        if step == 0 or (stop - start) * step < 0:
            raise InputError(src, f"{fld}.step", ax["step"],
                             f"must be non-zero and point from start = {start:g} towards stop = {stop:g}")
        n = int(math.floor((stop - start) / step + 1e-9)) + 1
        if n > 10_000_000:
            raise InputError(src, f"{fld}.step", ax["step"], f"gives {n} values; at most 10000000")
        vals = [start + k * step for k in range(n)]
    else:
        n = Integer(AT_LEAST_ONE).parse(ax["count"], f"{fld}.count", src)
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


def parse_axes(axes_raw: list, base: Case, src: str, sampling_raw: dict) -> tuple[Axis, ...]:
    """The ``[[axes]]`` tables (``axes_raw``) as Axis objects, each checked against the case schema and
    the ``base`` case; ``sampling_raw``: the ``[sampling]`` table (random axes need one)."""
    axes: list[Axis] = []
    seen: dict[str, int] = {}
    zips: dict[str, Axis] = {}
    for i, ax in enumerate(axes_raw):
        fld = f"axes[{i}]"
        check_keys(ax, AXIS_KEYS, fld, src)
        if "path" not in ax:
            raise InputError(src, f"{fld}.path", MISSING, "required: the dotted parameter path of the axis")
        path = Text().parse(ax["path"], f"{fld}.path", src)
        if path in seen:
            raise InputError(src, f"{fld}.path", path, f"already swept by axes[{seen[path]}]; each parameter once")
        seen[path] = i
        entry, idx = schema_key(path, src, f"{fld}.path")
        check_indexed_base(path, base.raw, src, f"{fld}.path")
        kind = element_kind(entry, idx)
        dtype = dtype_of_kind(kind)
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
            zip_name = Text().parse(ax["zip"], f"{fld}.zip", src)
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
            parsed = [check_value(kind, v, src, f"{fld}.values[{j}]", path) for j, v in enumerate(values)]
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
            parsed = [check_value(kind, v, src, f"{fld}.values[{j}]", path) for j, v in enumerate(vals)]
            axis = Axis(path=path, kind="range", values=tuple(parsed), zip=zip_name, index=i, dtype=dtype)
        else:
            stray = [k for k in range_keys if k in ax]
            if stray:
                raise InputError(src, f"{fld}.{stray[0]}", ax[stray[0]], "not allowed with a distribution")
            if dtype != "float":
                raise InputError(src, f"{fld}.distribution", ax["distribution"],
                                 f"random axes need a real-valued parameter; {path} is {dtype}")
            dist = Choice(DISTRIBUTIONS).parse(ax["distribution"], f"{fld}.distribution", src)
            need = {"uniform": ("low", "high"), "loguniform": ("low", "high"), "normal": ("mean", "std")}[dist]
            allowed = need + (("low", "high") if dist == "normal" else ())
            for k in dist_keys:
                if k in ax and k not in allowed:
                    raise InputError(src, f"{fld}.{k}", ax[k], f"not a parameter of a {dist} distribution "
                                                                f"(it takes {', '.join(allowed)})")
            params = {}
            for k in need:
                if k not in ax:
                    raise InputError(src, f"{fld}.{k}", MISSING, f"a {dist} distribution needs {' and '.join(need)}")
            for k in allowed:
                if k in ax:
                    params[k] = Number(POSITIVE if k == "std" else ANY).parse(ax[k], f"{fld}.{k}", src)
            lo, hi = params.get("low"), params.get("high")
            if lo is not None and hi is not None and not lo < hi:
                raise InputError(src, f"{fld}.high", ax["high"], f"must be > low = {lo:g}")
            if dist == "loguniform" and lo <= 0:
                raise InputError(src, f"{fld}.low", ax["low"], "a loguniform distribution needs low > 0")
            for k in ("low", "high", "mean"):
                if k in params:
                    check_value(kind, params[k], src, f"{fld}.{k}", path)
            if not sampling_raw:
                raise InputError(src, f"{fld}.distribution", dist,
                                 "random axes need a [sampling] table (method = 'random' | 'lhs' | 'sobol' | "
                                 "'saltelli', samples, seed)")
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


def parse_sampling(s: dict, axes, src: str) -> Optional[Sampling]:
    """The ``[sampling]`` table (None without one): the design of the distribution axes (method,
    samples, seed, scramble) and the replicates (``replicates``, ``seed``).

    With distribution axes, method, samples and seed are required; without them the table may only
    give ``replicates`` and ``seed`` (every design point of the grid then runs ``replicates``
    realisations of the line, see :func:`warpcat.sweep.design.replicate_seed`).
    """
    if not s:
        return None
    check_keys(s, SAMPLING_KEYS, "sampling", src)
    random = any(a.kind == "distribution" for a in axes)
    replicates = _parse_replicates(s, src)
    if not random:
        _check_replicates_only(s, src, replicates)
        seed = Integer(NON_NEGATIVE).parse(s["seed"], "sampling.seed", src)
        return Sampling(method=None, samples=None, seed=seed, replicates=replicates)
    for key in ("method", "samples", "seed"):
        if key not in s:
            raise InputError(src, f"sampling.{key}", MISSING,
                             "required with distribution axes: method, samples and seed")
    method = Choice(METHODS).parse(s["method"], "sampling.method", src)
    samples = Integer(AT_LEAST_ONE).parse(s["samples"], "sampling.samples", src)
    seed = Integer(NON_NEGATIVE).parse(s["seed"], "sampling.seed", src)
    scramble = Boolean().parse(s.get("scramble", True), "sampling.scramble", src)
    if "scramble" in s and method not in ("sobol", "saltelli"):
        raise InputError(src, "sampling.scramble", s["scramble"], "only used with method = 'sobol' or 'saltelli'")
    if method in ("sobol", "saltelli") and samples & (samples - 1):
        raise InputError(src, "sampling.samples", samples,
                         "a power of 2 for Sobol' sequences (their balance properties need it), e.g. "
                         f"{1 << (samples.bit_length() - 1)} or {1 << samples.bit_length()}")
    d = sum(1 for a in axes if a.kind == "distribution")
    if method == "saltelli" and d < 2:
        raise InputError(src, "sampling.method", method,
                         f"Saltelli's scheme needs at least 2 axes with a distribution (this sweep has {d}); "
                         "for one use 'lhs' or 'sobol'")
    return Sampling(method=method, samples=samples, seed=seed, scramble=scramble, replicates=replicates,
                    dimensions=d)


def _parse_replicates(s: dict, src: str) -> Optional[int]:
    """``sampling.replicates``: an integer 1 .. MAX_REPLICATES, or None when the table does not give it."""
    if "replicates" not in s:
        return None
    return Integer(REPLICATES).parse(s["replicates"], "sampling.replicates", src)


def _check_replicates_only(s: dict, src: str, replicates: Optional[int]) -> None:
    """A ``[sampling]`` table without distribution axes: only ``replicates`` and ``seed``, both given."""
    if replicates is None:
        raise InputError(src, "sampling", "[sampling]",
                         "without axes that have a distribution (none has), [sampling] only gives replicates = N "
                         "(realisations of the line per design point) and seed")
    stray = [k for k in ("method", "samples", "scramble") if k in s]
    if stray:
        raise InputError(src, f"sampling.{stray[0]}", s[stray[0]],
                         "only used with axes that have a distribution (none has); for replicates alone give "
                         "replicates and seed")
    if "seed" not in s:
        raise InputError(src, "sampling.seed", MISSING,
                         f"required with replicates: the seed from which every replicate's {SEED_PATH} is derived")


def parse_derived(derived_raw: list, base: Case, axes, src: str) -> tuple[tuple[Derived, ...], dict]:
    """The ``[[derived]]`` tables as Derived objects (formulas compiled, in file order) and the
    constants they read from the ``base`` case (dotted path -> number)."""
    out: list[Derived] = []
    constants: dict = {}
    axis_paths = {a.path: a for a in axes}
    for i, d in enumerate(derived_raw):
        fld = f"derived[{i}]"
        check_keys(d, DERIVED_KEYS, fld, src)
        for key in ("path", "formula"):
            if key not in d:
                raise InputError(src, f"{fld}.{key}", MISSING, "required: path and formula")
        path = Text().parse(d["path"], f"{fld}.path", src)
        entry, idx = schema_key(path, src, f"{fld}.path")
        check_indexed_base(path, base.raw, src, f"{fld}.path")
        kind = element_kind(entry, idx)
        dtype = dtype_of_kind(kind)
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
                constants[name] = base_value(base, name)
            except KeyError:
                swept = ", ".join(list(axis_paths) + sorted(earlier)) or "none"
                raise InputError(src, f"{fld}.formula", text,
                                 f"unknown name {name!r}: a formula may use the swept parameters ({swept}), earlier "
                                 "derived parameters, numbers of the base case by dotted path (e.g. "
                                 f"scenario.speed_kmh), the constants {', '.join(CONSTANTS)} and math functions"
                                 ) from None
        out.append(Derived(path=path, formula=formula, index=i, dtype=dtype))
    return tuple(out), constants


def check_replicate_seed(sampling: Optional[Sampling], fixed: dict, axes, derived, src: str) -> None:
    """With replicates, :data:`SEED_PATH` is set per replicate: an InputError if ``[fixed]``, an axis or a
    derived parameter sets it too."""
    if sampling is None or sampling.replicates is None:
        return
    why = ("set per replicate by [sampling] replicates (derived from sampling.seed); remove it here, or remove "
           "replicates to choose the line's seed yourself")
    if SEED_PATH in fixed:
        raise InputError(src, f"fixed.{SEED_PATH}", fixed[SEED_PATH], why)
    for a in axes:
        if a.path == SEED_PATH:
            raise InputError(src, f"{a.field}.path", a.path, why)
    for d in derived:
        if d.path == SEED_PATH:
            raise InputError(src, f"{d.field}.path", d.path, why)
