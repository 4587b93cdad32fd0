"""warpcat: batched pantograph-catenary simulation on NVIDIA Warp.

Public API: :func:`load_case`, :func:`statics`, :func:`simulate`, :func:`evaluate`,
:func:`read_results` (a sweep directory), :func:`aggregate_replicates` (its replicates per design
point), :func:`sobol_indices` (Sobol' indices of a Saltelli sweep); sweeps in :mod:`warpcat.sweep`,
optimisation in :mod:`warpcat.optimize`.

The functions check their arguments before any work (:mod:`warpcat.api_checks`): a bad one raises
:class:`InputError` naming it (its ``field``), the value and what is allowed.
"""
from __future__ import annotations

from warpcat.errors import InputError, OutputError, SimulationError, WarpcatError
from warpcat.spec.case import Case
from warpcat.spec.load import load_case, shipped_cases
from warpcat.version import __version__


def statics(case):
    """Static equilibrium of a case (a Case, a shipped case name or a TOML path):
    :class:`warpcat.model.statics.Statics` (dropper lengths etc.)."""
    from warpcat.api_checks import check_case
    from warpcat.model.line import solve_line_statics

    return solve_line_statics(check_case(case, "case"))


def simulate(cases_or_case, speed_kmh=None, device="cpu", progress=None, solver="explicit", threads=None,
             layout=None, options=None):
    """Simulate a case or a batch of cases; see :func:`warpcat.engine.simulate`.

    cases_or_case: a Case, a shipped case name or a TOML path, or a non-empty list of them; speed_kmh:
    None (each case's own), a speed > 0 [km/h] or a sequence of one per case; progress: None or a
    callable ``progress(done, total)``; threads: None or an integer >= 1; layout: None or one of
    :data:`warpcat.engine.LAYOUTS`; options: None or a :class:`warpcat.engine.LayoutOptions`."""
    import warpcat.api_checks as chk
    from warpcat.engine import LAYOUTS, SOLVERS, LayoutOptions
    from warpcat.engine import simulate as _simulate

    cases = chk.check_cases(cases_or_case, "cases_or_case")
    speed_kmh = chk.check_speeds(speed_kmh, len(cases), "speed_kmh")
    chk.check_device(device, "device")
    chk.check_progress(progress, "progress")
    chk.check_choice(solver, "solver", SOLVERS)
    chk.check_count(threads, "threads")
    chk.check_choice(layout, "layout", LAYOUTS, allow_none=True)
    if options is not None and not isinstance(options, LayoutOptions):
        raise InputError(chk.API, "options", options, "None or a warpcat.engine.LayoutOptions")
    return _simulate(cases, speed_kmh=speed_kmh, device=device, progress=progress, solver=solver,
                     threads=threads, layout=layout, options=options)


def evaluate(result, window=None, lowpass_hz=None, filter_order=None, criteria=None, per_wire=False):
    """EN 50317/50318 statistics per variant and pantograph; see :func:`warpcat.analysis.evaluate`.

    result: a Result of :func:`simulate`; window: None or (first, last) spans, 1-based; lowpass_hz: None or
    a number > 0 [Hz]; filter_order: None or an integer >= 1; criteria: None, a dict or a TOML path;
    per_wire: True or False, also the statistics of each contact wire's force (rows with a ``wire`` column;
    the criteria judge the total only)."""
    import warpcat.api_checks as chk
    from warpcat.analysis import evaluate as _evaluate

    chk.check_result(result, "result")
    window = chk.check_window(window, "window")
    chk.check_positive(lowpass_hz, "lowpass_hz")
    chk.check_count(filter_order, "filter_order")
    chk.check_mapping(criteria, "criteria", allow_path=True)
    per_wire = chk.check_flag(per_wire, "per_wire")

    return _evaluate(result, window=window, lowpass_hz=lowpass_hz, filter_order=filter_order, criteria=criteria,
                     per_wire=per_wire)


def read_results(sweep_dir):
    """A sweep's results: the summary (one row per variant and pantograph) joined with the design
    (``variants.parquet``: every varied parameter and the batch) on the variant id.

    Columns: ``variant``, ``pantograph``, ``batch``; with ``[sampling] replicates`` ``design_point``
    (0 .. P-1, the point of the grid of the axes, in design order), ``replicate`` (0 .. N-1) and
    ``catenary.irregularity.seed`` (the replicate's line seed); every varied parameter by dotted path;
    ``status``, ``status_code``, ``message``, ``dt_s``, ``failure_time_s``; the statistics of
    :func:`evaluate` and the ``crit_*`` criteria columns. Every replicate is a row of its own;
    :func:`aggregate_replicates` summarises them per design point. Only the part files that the manifest
    names and that belong to this sweep count; the others are reported (``attrs["problems"]``, a
    :class:`warpcat.sweep.store.SweepDataWarning`)."""
    from warpcat.sweep import read_summary, read_variants

    summary = read_summary(sweep_dir)
    variants = read_variants(sweep_dir)
    extra = [c for c in variants.columns if c == "variant" or c not in summary.columns]
    if summary.empty:
        return summary
    out = summary.merge(variants[extra], on="variant", how="left", validate="many_to_one")
    out.attrs["problems"] = list(summary.attrs.get("problems", []))  # parts left out (see read_summary)
    return out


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


__all__ = ["read_results", "aggregate_replicates", "sobol_indices", "load_case", "shipped_cases", "Case",
           "statics", "simulate", "evaluate", "InputError", "OutputError", "SimulationError", "WarpcatError",
           "__version__"]
