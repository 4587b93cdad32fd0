"""Parametric sweeps: a base case, axes over any parameter by dotted path, a Parquet dataset.

``load_sweep(path_or_name) -> SweepSpec``, ``expand(spec) -> DataFrame`` (the variants table),
``run_sweep(spec_or_path, out_dir, ...) -> summary DataFrame`` (in-process or on a Dask cluster) and
``read_summary(dir)`` / ``read_variants(dir)`` / ``read_timeseries(dir)`` / ``read_manifest(dir)``.

The modules: the file format and its parser in :mod:`warpcat.sweep.spec` (with
:mod:`~warpcat.sweep.axes`, :mod:`~warpcat.sweep.settings`, :mod:`~warpcat.sweep.parameters` and
:mod:`~warpcat.sweep.size`), the validated sweep in :mod:`warpcat.sweep.sweepspec`, the variants in
:mod:`warpcat.sweep.design`, the batches in :mod:`warpcat.sweep.plan`, the execution in
:mod:`warpcat.sweep.run` (one batch: :mod:`~warpcat.sweep.batch` and :mod:`~warpcat.sweep.evaluate`;
Dask: :mod:`~warpcat.sweep.cluster`; progress: :mod:`~warpcat.sweep.progress`) and the dataset in
:mod:`warpcat.sweep.store`. Derived parameters are formulas of :mod:`warpcat.formula`. Replicates
(``[sampling] replicates = N``: N realisations of the line per design point, each with the
``catenary.irregularity.seed`` of :func:`warpcat.sweep.design.replicate_seed`) are aggregated by
:func:`warpcat.analysis.aggregate_replicates`.
"""
from __future__ import annotations

import pandas as pd

from warpcat.formula import FormulaError, compile_formula
from warpcat.sweep.design import variants_table
from warpcat.sweep.evaluate import STATUS_CODES
from warpcat.sweep.run import run_sweep
from warpcat.sweep.spec import load_sweep, parse_sweep, shipped_sweeps
from warpcat.sweep.store import read_manifest, read_summary, read_timeseries, read_variants
from warpcat.sweep.sweepspec import SweepSpec

__all__ = ["SweepSpec", "load_sweep", "parse_sweep", "shipped_sweeps", "expand", "run_sweep", "read_summary",
           "read_variants", "read_timeseries", "read_manifest", "compile_formula", "FormulaError", "STATUS_CODES"]


def expand(spec) -> pd.DataFrame:
    """The variants table of a sweep: one row per variant, ``variant`` (0, 1, ...) and every varied
    parameter (see :func:`warpcat.sweep.design.variants_table`).

    ``spec`` is a :class:`SweepSpec`, a sweep file or the name of a shipped sweep.
    """
    return variants_table(load_sweep(spec))
