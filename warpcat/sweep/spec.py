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
    method = "lhs"                         # "random" | "lhs" | "sobol" (scipy.stats.qmc) | "saltelli"
    samples = 16                           #   (Sobol' indices: samples = N base points, a power of 2,
                                           #   N (2d + 2) points for d random axes, see below)
    seed = 1
    replicates = 32                        # optional: 32 realisations of the line per design point
                                           #   (1 .. 100000), each with its own catenary.irregularity.seed
                                           #   derived from seed, the design point and the replicate;
                                           #   without random axes [sampling] takes only replicates and seed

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

Replicates: every design point (a point of the grid of the axes) runs ``replicates`` variants that
differ only in ``catenary.irregularity.seed`` (the line as built: installation tolerances, a random
height profile, see ``[catenary.irregularity]`` of the case file); the design table and the summary
then have the columns ``design_point`` (0 .. P-1), ``replicate`` (0 .. N-1) and
``catenary.irregularity.seed``, and :func:`warpcat.analysis.aggregate_replicates` gives, per design
point, the statistics' mean and 5-95 % quantiles and each criterion's pass probability. The seed is
set by the replicates only: ``[fixed]``, an axis or a derived parameter that sets it is refused.
Without ``replicates`` nothing of this exists and the case's own seed is used.

``[optimize]``: the optimiser's settings, read by ``warpcat optimize`` (:mod:`warpcat.optimize.spec`);
``warpcat sweep`` of the same file ignores it and runs the ``[sampling]`` design (e.g. the Latin
hypercube to compare the optimiser with).

Saltelli (``method = "saltelli"``): Saltelli's scheme on a scrambled Sobol' sequence
(:func:`SALib.sample.sobol.sample`, second-order terms included) for Sobol' sensitivity indices: N
base points (``samples``, a power of 2) give N (2d + 2) design points for d >= 2 distribution axes,
stored in SALib's order (the variant ids follow it); :func:`warpcat.analysis.sobol_indices` gives the
first-order and total indices of every statistic with bootstrap intervals, ``warpcat report`` draws
them. Grid axes may be combined with it: the indices are then computed per grid point.

Every problem raises :class:`warpcat.errors.InputError` naming the sweep file, the field (e.g.
``axes[1].path``), the value and what is allowed (the value kinds and messages of
:mod:`warpcat.spec.schema`, shared with the case files).

This module reads the file and its ``[sweep]`` and ``[fixed]`` tables and puts the
:class:`~warpcat.sweep.sweepspec.SweepSpec` together; the other tables are parsed by
:mod:`warpcat.sweep.axes` (``[[axes]]``, ``[sampling]``, ``[[derived]]``) and
:mod:`warpcat.sweep.settings` (``[evaluation]``, ``[output]``, ``[execution]``), and the size limits
are checked by :mod:`warpcat.sweep.size`.
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Optional, Union

from warpcat.errors import InputError
from warpcat.spec.case import Case
from warpcat.spec.load import is_shipped, load_case, parse_toml, shipped_cases
from warpcat.spec.schema import MISSING, Text, check_keys
from warpcat.sweep.axes import check_replicate_seed, parse_axes, parse_derived, parse_sampling
from warpcat.sweep.parameters import (check_indexed_base, check_value, element_kind, overrides_for, schema_key,
                                      split_index)
from warpcat.sweep.settings import parse_evaluation, parse_execution, parse_output
from warpcat.sweep.size import check_output_size
from warpcat.sweep.specdiff import spec_sha256
from warpcat.sweep.sweepspec import SweepSpec

__all__ = ["parse_sweep", "load_sweep", "shipped_sweeps", "SweepSpec", "TABLES", "SWEEP_KEYS"]

#: The tables of a sweep file.
TABLES = ("sweep", "fixed", "axes", "sampling", "derived", "evaluation", "output", "execution", "optimize")
SWEEP_KEYS = ("name", "description", "base")


def _table(data: dict, name: str, src: str, array: bool = False):
    """The top-level table ``name`` ({} if absent), or with ``array`` the array of tables ([] if absent)."""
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


def _flatten(table: dict, prefix: str = "") -> dict:
    """Nested tables as dotted path -> value (``[fixed]`` may be written either way)."""
    out = {}
    for k, v in table.items():
        key = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict):
            out.update(_flatten(v, key))
        else:
            out[key] = v
    return out


def _resolve_base(base: str, src: str, base_dir: Optional[Path]) -> Case:
    """The base case: a shipped case by name, or a case file (relative to ``base_dir`` first)."""
    if is_shipped(base):
        return load_case(base)
    p = Path(base)
    if not p.is_absolute() and base_dir is not None and (base_dir / p).exists():
        p = base_dir / p
    if p.is_file():
        return load_case(p)
    raise InputError(src, "sweep.base", base,
                     f"a shipped case ({', '.join(shipped_cases())}) or a case file (a path relative to "
                     "the sweep file or the working directory)")


def _apply_fixed(base: Case, fixed: dict, src: str) -> Case:
    """The base case with the ``[fixed]`` overrides; an InputError of the case names the ``fixed.`` field."""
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


def _case_sha(case: Case) -> str:
    """SHA-256 of the case's parsed file (with the fixed overrides), independent of key order."""
    doc = json.dumps(case.raw, sort_keys=True, default=str)
    return hashlib.sha256(doc.encode()).hexdigest()


def parse_sweep(text: str, source: str = "<string>", base_dir: Union[str, Path, None] = None) -> SweepSpec:
    """Validate the text of a sweep file and build the :class:`SweepSpec`.

    ``source`` names the file in messages; relative paths in it (base case, criteria) are looked up in
    ``base_dir`` first, then in the working directory.
    """
    src = str(source)
    base_dir = Path(base_dir) if base_dir is not None else None
    data = parse_toml(text, src)  # errors name the line and column
    check_keys(data, TABLES, "", src, noun="table")
    sweep = _table(data, "sweep", src)
    check_keys(sweep, SWEEP_KEYS, "sweep", src)
    if "base" not in sweep:
        raise InputError(src, "sweep.base", MISSING, "required: a shipped case name or the path of a case file")
    base_name = Text().parse(sweep["base"], "sweep.base", src)
    stem = Path(src).stem if not src.startswith("<") else "sweep"
    name = Text().parse(sweep.get("name", stem), "sweep.name", src)
    description = Text().parse(sweep.get("description", ""), "sweep.description", src)
    base0 = _resolve_base(base_name, src, base_dir)
    fixed = _flatten(_table(data, "fixed", src))
    for path, value in fixed.items():
        entry, idx = schema_key(path, src, f"fixed.{path}")
        check_indexed_base(path, base0.raw, src, f"fixed.{path}")
        check_value(element_kind(entry, idx), value, src, f"fixed.{path}", path)
    base = _apply_fixed(base0, fixed, src) if fixed else base0
    sampling_raw = _table(data, "sampling", src)
    axes = parse_axes(_table(data, "axes", src, array=True), base, src, sampling_raw)
    for a in axes:
        b, idx = split_index(a.path)
        if idx is None and any(split_index(o.path)[0] == b and o is not a for o in axes):
            raise InputError(src, f"{a.field}.path", a.path, "its elements are swept by another axis")
    sampling = parse_sampling(sampling_raw, axes, src)
    derived, constants = parse_derived(_table(data, "derived", src, array=True), base, axes, src)
    check_replicate_seed(sampling, fixed, axes, derived, src)
    evaluation = parse_evaluation(_table(data, "evaluation", src), base, axes, derived, src, base_dir)
    output = parse_output(_table(data, "output", src), base, src)
    execution = parse_execution(_table(data, "execution", src), src)
    spec = SweepSpec(
        name=name, description=description, source=src, text=text,
        sha256=spec_sha256(data), base_name=base_name, base_case=base,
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
    """Load a sweep by path or by the name of a shipped sweep (``"quickstart"`` -> ``sweeps/quickstart.toml``);
    a :class:`SweepSpec` is returned as it is."""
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
