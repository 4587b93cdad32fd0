"""Parametric sweeps: a base case, axes over any parameter by dotted path, a Parquet dataset.

``load_sweep(path_or_name) -> SweepSpec``, ``expand(spec) -> DataFrame`` (the variants table),
``run_sweep(spec_or_path, out_dir, ...) -> summary DataFrame`` (in-process or on a Dask cluster) and
``read_summary(dir)`` / ``read_variants(dir)`` / ``read_timeseries(dir)``. The file format is described in
:mod:`warpcat.sweep.spec`, the execution in :mod:`warpcat.sweep.runner`, the dataset in
:mod:`warpcat.sweep.store`.
"""
from __future__ import annotations

from warpcat.sweep.design import expand
from warpcat.formula import FormulaError, compile_formula
from warpcat.sweep.runner import STATUS_CODES, run_sweep
from warpcat.sweep.spec import SweepSpec, load_sweep, parse_sweep, shipped_sweeps
from warpcat.sweep.store import read_manifest, read_summary, read_timeseries, read_variants

__all__ = ["SweepSpec", "load_sweep", "parse_sweep", "shipped_sweeps", "expand", "run_sweep", "read_summary",
           "read_variants", "read_timeseries", "read_manifest", "compile_formula", "FormulaError", "STATUS_CODES"]
