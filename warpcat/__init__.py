"""warpcat: batched pantograph-catenary simulation on NVIDIA Warp.

Public API: :func:`load_case`, :func:`statics`, :func:`simulate`, :func:`evaluate`,
:func:`read_results` (a sweep directory), :func:`aggregate_replicates` (its replicates per design
point), :func:`sobol_indices` (Sobol' indices of a Saltelli sweep); sweeps in :mod:`warpcat.sweep`,
optimisation in :mod:`warpcat.optimize`.
"""
from __future__ import annotations

from warpcat.spec.case import Case
from warpcat.spec.load import load_case, shipped_cases
from warpcat.version import __version__


def statics(case):
    """Static equilibrium of a case: :class:`warpcat.model.statics.Statics` (dropper lengths etc.)."""
    from warpcat.model.statics import solve_statics

    return solve_statics(case)


def simulate(cases_or_case, speed_kmh=None, device="cpu", progress=None, solver="explicit", threads=None,
             layout=None, options=None):
    """Simulate a case or a batch of cases; see :func:`warpcat.engine.simulate`."""
    from warpcat.engine import simulate as _simulate

    return _simulate(cases_or_case, speed_kmh=speed_kmh, device=device, progress=progress, solver=solver,
                     threads=threads, layout=layout, options=options)


def evaluate(result, window=None, lowpass_hz=None, filter_order=None, criteria=None):
    """EN 50317/50318 statistics per variant and pantograph; see :func:`warpcat.analysis.evaluate`."""
    from warpcat.analysis import evaluate as _evaluate

    return _evaluate(result, window=window, lowpass_hz=lowpass_hz, filter_order=filter_order, criteria=criteria)


def read_results(sweep_dir):
    """A sweep's results: the summary (one row per variant and pantograph) joined with the design
    (``variants.parquet``: every varied parameter and the batch) on the variant id.

    Columns: ``variant``, ``pantograph``, ``batch``; with ``[sampling] replicates`` ``design_point``
    (0 .. P-1, the point of the grid of the axes, in design order), ``replicate`` (0 .. N-1) and
    ``catenary.irregularity.seed`` (the replicate's line seed); every varied parameter by dotted path;
    ``status``, ``status_code``, ``message``, ``dt_s``, ``failure_time_s``; the statistics of
    :func:`evaluate` and the ``crit_*`` criteria columns. Every replicate is a row of its own;
    :func:`aggregate_replicates` summarises them per design point."""
    from warpcat.sweep import read_summary, read_variants

    summary = read_summary(sweep_dir)
    variants = read_variants(sweep_dir)
    extra = [c for c in variants.columns if c == "variant" or c not in summary.columns]
    return summary.merge(variants[extra], on="variant", how="left", validate="many_to_one")


def sobol_indices(results, spec_or_sweep_dir, statistics=None, num_resamples=1000, conf_level=0.95, seed=0):
    """First-order and total Sobol' indices (with bootstrap intervals) of every statistic of a Saltelli
    sweep (``[sampling] method = "saltelli"``); see :func:`warpcat.analysis.sobol.sobol_indices`."""
    from warpcat.analysis.sobol import sobol_indices as _sobol

    return _sobol(results, spec_or_sweep_dir, statistics=statistics, num_resamples=num_resamples,
                  conf_level=conf_level, seed=seed)


def aggregate_replicates(summary, parameters=None, statistics=None, level=0.95):
    """Per design point of a sweep with replicates: mean and 5-95 % quantiles of the statistics, pass
    probabilities with Wilson intervals; see :func:`warpcat.analysis.aggregate_replicates`."""
    from warpcat.analysis.replicates import aggregate_replicates as _aggregate

    return _aggregate(summary, parameters=parameters, statistics=statistics, level=level)


__all__ = ["read_results", "aggregate_replicates", "sobol_indices",
           "load_case", "shipped_cases", "Case", "statics", "simulate",
           "evaluate", "__version__"]
