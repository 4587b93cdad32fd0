"""Evaluation of simulated contact forces per EN 50317 / EN 50318 / EN 50367.

NumPy in, NumPy out (``evaluate`` and ``standardised_regression`` return pandas DataFrames); no Warp
import.

* :func:`lowpass` / :func:`lowpass_gain`: zero-phase 20 Hz Butterworth filter
* :func:`span_window`: analysis window by the head's position
* :func:`contact_force_statistics`, :func:`loss_of_contact_percent`,
  :func:`max_uplift_m`, :func:`vertical_range_m`: the evaluated quantities
* :func:`load_criteria`, :func:`target_mean_force_N`, :func:`check_criteria`:
  EN 50367 / EN 50119 criteria, each defined once in :data:`CRITERIA`
  (:func:`criteria_limits`, :func:`criteria_margins`, :func:`criteria_pass` on columns)
* :func:`standardised_regression`: standardised regression coefficients with bootstrap intervals
* :func:`evaluate`: all of it for a Result, one row per variant and pantograph
* :func:`sobol_indices`: first-order and total Sobol' indices of a Saltelli sweep (SALib), with
  bootstrap intervals
* :func:`aggregate_replicates`: a sweep's replicates per design point (statistics' mean and 5-95 %
  quantiles, criteria pass probabilities with :func:`wilson_interval`)
"""
from .criteria import (
    CRITERIA,
    check_criteria,
    criteria_limits,
    criteria_margins,
    criteria_pass,
    load_criteria,
    target_mean_force_N,
)
from .evaluate import evaluate
from .filters import lowpass, lowpass_gain
from .regression import standardised_regression
from .replicates import aggregate_replicates, wilson_interval
from .sobol import sobol_indices
from .statistics import (
    contact_force_statistics,
    loss_of_contact_percent,
    max_uplift_m,
    vertical_range_m,
)
from .window import span_window

__all__ = [
    "lowpass",
    "lowpass_gain",
    "span_window",
    "contact_force_statistics",
    "loss_of_contact_percent",
    "max_uplift_m",
    "vertical_range_m",
    "load_criteria",
    "check_criteria",
    "target_mean_force_N",
    "CRITERIA",
    "criteria_limits",
    "criteria_margins",
    "criteria_pass",
    "standardised_regression",
    "sobol_indices",
    "evaluate",
    "aggregate_replicates",
    "wilson_interval",
]
