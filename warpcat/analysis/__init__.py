"""Evaluation of simulated contact forces per EN 50317 / EN 50318 / EN 50367.

NumPy in, NumPy out (``evaluate`` returns a pandas DataFrame); no Warp import.

* :func:`lowpass` / :func:`lowpass_gain`: zero-phase 20 Hz Butterworth filter
* :func:`span_window`: analysis window by the head's position
* :func:`contact_force_statistics`, :func:`loss_of_contact_percent`,
  :func:`max_uplift_m`, :func:`vertical_range_m`: the evaluated quantities
* :func:`load_criteria`, :func:`target_mean_force_N`, :func:`check_criteria`:
  EN 50367 / EN 50119 criteria
* :func:`evaluate`: all of it for a Result, one row per variant and pantograph
"""
from .criteria import check_criteria, load_criteria, target_mean_force_N
from .evaluate import evaluate
from .filters import lowpass, lowpass_gain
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
    "evaluate",
]
