"""The low-pass filtered contact force of a Result, as :func:`~warpcat.analysis.evaluate` filters it.

Each variant's force is filtered with its case's ``evaluation.lowpass_hz`` and ``evaluation.filter_order``
(20 Hz and 4 without a case), zero-phase, over the stretches where the pantograph is on the line
(:func:`~warpcat.analysis.evaluate.filter_on_line`). A stretch too short for the filter stays NaN.
"""
from __future__ import annotations

import numpy as np

from .evaluate import DEFAULT_FILTER_ORDER, DEFAULT_LOWPASS_HZ, _evaluation_defaults, filter_on_line

__all__ = ["filtered_contact_force"]


def filtered_contact_force(result) -> np.ndarray:
    """Filtered contact force [N], shape (V, P, n) like ``result.contact_force_N``; NaN off the line."""
    force = np.asarray(result.contact_force_N, dtype=float)
    head_x = np.asarray(result.head_x_m, dtype=float)
    fs = float(result.sample_rate_hz)
    out = np.full(force.shape, np.nan)
    nothing_needed = np.zeros(force.shape[-1], dtype=bool)  # no stretch is required: a short one stays NaN
    for v in range(force.shape[0]):
        _, fc, order = _evaluation_defaults(result, v)
        fc = float(fc if fc is not None else DEFAULT_LOWPASS_HZ)
        order = int(order if order is not None else DEFAULT_FILTER_ORDER)
        for p in range(force.shape[1]):
            out[v, p] = filter_on_line(force[v, p], head_x[v, p], fs, fc, order, needed=nothing_needed)
    return out
