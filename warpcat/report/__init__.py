"""Reports of a sweep: the key figures as PNG and one HTML page (``warpcat report DIR --out REPORT_DIR``,
:mod:`warpcat.cli.report`).

:func:`make_report` reads a sweep directory written by ``warpcat sweep`` (``manifest.json``,
``variants.parquet``, ``summary/``), decides from the design what is worth drawing and writes, each
file atomically (a temporary file in the same directory, then :func:`os.replace`):

* two or more numeric grid axes (zip groups count once, by their first axis): the plane of the first
  two, for each combination of the other axes and for each pantograph (at most :data:`MAX_SLICES`):
  ``heatmaps*.png``, heat maps of Fm, sigma, sigma/Fm, Fm+3 sigma, Fm-3 sigma and the uplift, each
  with its EN 50367 / EN 50119 limit contour (sigma = 0.3 Fm, Fm+3 sigma = 350 N, Fm-3 sigma = 0,
  uplift = 120 mm), the feasible region (all four met) hatched and the wave-speed ratio v/c of the
  contact wire as dotted lines where it varies over the plane; ``design_space*.png``, the four limit
  contours on one plane with the feasible region filled;
* one numeric grid axis: ``statistics.png``, Fm, Fm+-3 sigma, sigma and the uplift against it, with
  the limits (and the target mean force when the axis is the speed);
* random axes (``[sampling]``): ``src.png``, the standardised regression coefficients of sigma and
  Fm+3 sigma on every varied parameter with bootstrap confidence intervals
  (:func:`standardised_regression`);
* a Saltelli sweep (``[sampling] method = "saltelli"``): ``sobol*.png``, the first-order and total
  Sobol' indices of every statistic with their bootstrap intervals (:func:`warpcat.analysis.sobol_indices`),
  one figure per pantograph and grid point, and the table as ``sobol.csv``;
* replicates (``[sampling] replicates``, aggregated by :func:`warpcat.analysis.aggregate_replicates`):
  ``pass_probability*.png``, the probability that all criteria are met over the first two grid axes
  (with its Wilson 95 % interval), and ``replicates_fan*.png``, fan charts of sigma and Fm+3 sigma
  against the speed (or the first grid axis): the replicates' mean and 5-95 % band, one band per
  value of the next grid axis; the aggregated table as ``replicates.csv``;
* always: ``pass_rates.png``, the share of the evaluated rows that meet each criterion;
* ``index.html``: a self-contained page (the PNGs embedded as base64, no external resources) with
  the design, the figures, the criteria pass rates and the summary table.

The figures come from functions that return matplotlib Figures (Agg canvas, no display), so the
notebooks in ``notebooks/`` use the same pictures: :func:`heatmaps_figure`,
:func:`design_space_figure`, :func:`statistics_figure`, :func:`src_figure`, :func:`sobol_figure`,
:func:`pass_rates_figure`,
:func:`pass_probability_figure`, :func:`replicate_fan_figure`.
Bad input (a missing directory, one that is not a sweep directory, no completed batch) raises
:class:`warpcat.errors.InputError` (exit code 2 on the command line).

The package: :mod:`warpcat.report.data` (the sweep directory read and classified, the criteria
flags and pass rates), :mod:`warpcat.report.figures` (the figures), :mod:`warpcat.report.html`
(:func:`make_report` and the page); the criteria are those of :data:`warpcat.analysis.criteria.CRITERIA`
(:func:`limits` is :func:`warpcat.analysis.criteria.criteria_limits`), the regression that of
:mod:`warpcat.analysis.regression`. Everything named here is importable from :mod:`warpcat.report`.
"""
from __future__ import annotations

from warpcat.analysis.criteria import criteria_limits as limits
from warpcat.analysis.regression import standardised_regression
from warpcat.report.data import SweepData, criteria_flags, load_sweep_dir, pass_rates, plane, wave_speed_ratio
from warpcat.report.figures import (DPI, FAN_STATISTICS, FEASIBLE_KEYS, PLANE_STATISTICS, design_space_figure,
                                    heatmaps_figure, pass_probability_figure, pass_rates_figure, replicate_fan_figure,
                                    sobol_figure, src_figure, statistics_figure)
from warpcat.report.html import HTML_NAME, MAX_SLICES, MAX_TABLE_ROWS, REPLICATES_CSV, SOBOL_CSV, make_report

__all__ = [
    "SweepData", "load_sweep_dir", "limits", "criteria_flags", "pass_rates", "wave_speed_ratio",
    "plane", "standardised_regression", "heatmaps_figure", "design_space_figure", "statistics_figure",
    "src_figure", "sobol_figure", "pass_rates_figure", "pass_probability_figure", "replicate_fan_figure", "make_report",
    "PLANE_STATISTICS", "FAN_STATISTICS", "FEASIBLE_KEYS", "MAX_SLICES", "MAX_TABLE_ROWS", "HTML_NAME",
    "REPLICATES_CSV", "SOBOL_CSV", "DPI",
]
