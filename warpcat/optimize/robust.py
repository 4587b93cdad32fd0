"""Robust objectives: one design's objective and constraint violation from its N realisations of the
line as built (``[sampling] replicates = N`` in an optimize file; :mod:`warpcat.optimize.spec`).

No engine here: :func:`robust_evaluation` takes the per-realisation objective values and violations
(the numbers :func:`warpcat.optimize.run.evaluate_summary` computes from the summary rows) and returns
one :class:`~warpcat.optimize.loop.Evaluation` per design, so analytic test functions check it too.

* objective: ``aggregate`` over the realisations ("mean", "median", "min", "max", or "qNN": numpy's
  linear-interpolation quantile NN/100); a design with a realisation that did not run (NaN) did not run.
* feasibility: the share of realisations that meet every constraint (violation 0) must be at least
  ``pass_probability``; a design below it has violation ``pass_probability - share`` plus the mean
  violation of its failing realisations (> 0, growing with how far and how often it misses, so that
  CMA-ES can rank the infeasible designs).
"""
from __future__ import annotations

import re
from typing import Optional

import numpy as np

from warpcat.optimize.loop import Evaluation

__all__ = ["robust_evaluation", "aggregate_values", "quantile_of", "AGGREGATES"]

#: the named aggregates; besides them "qNN", the NN % quantile (NN from 01 to 99)
AGGREGATES = ("mean", "median", "min", "max")
_QUANTILE = re.compile(r"^q(?P<pct>\d{2})$")


def quantile_of(aggregate: str) -> Optional[float]:
    """The quantile that ``aggregate`` is ("median": 0.5, "q95": 0.95), None for "mean", "min", "max";
    ValueError for any other text."""
    m = _QUANTILE.match(aggregate)
    if m is not None and 1 <= int(m.group("pct")) <= 99:
        return int(m.group("pct")) / 100.0
    if aggregate not in AGGREGATES:
        raise ValueError(f"aggregate = {aggregate!r}: " + ", ".join(f'"{a}"' for a in AGGREGATES)
                         + ' or "qNN" with NN from 01 to 99 (the NN % quantile)')
    return 0.5 if aggregate == "median" else None


def aggregate_values(values: np.ndarray, aggregate: str) -> np.ndarray:
    """``aggregate`` of each row of ``values`` (designs, N): shape (designs,); NaN where a row holds a NaN."""
    v = np.asarray(values, float)
    q = quantile_of(aggregate)
    if q is not None:
        out = np.quantile(v, q, axis=1)  # the median too: np.quantile(v, 0.5) equals np.median(v)
    else:
        out = {"mean": np.mean, "min": np.min, "max": np.max}[aggregate](v, axis=1)
    return np.where(np.isnan(v).any(axis=1), np.nan, out)


def robust_evaluation(objective: np.ndarray, violation: np.ndarray, aggregate: str,
                      pass_probability: float = 1.0) -> tuple[Evaluation, np.ndarray]:
    """The Evaluation of designs from their realisations, and each design's share of feasible realisations.

    objective, violation: (designs, N) per realisation (NaN: that realisation did not run)
    Returns (Evaluation with (designs,) arrays, share (designs,) in [0, 1], NaN where a realisation failed).
    """
    f = np.asarray(objective, float)
    v = np.asarray(violation, float)
    if f.shape != v.shape or f.ndim != 2:
        raise ValueError(f"objective {f.shape} and violation {v.shape}: equal shapes (designs, realisations)")
    failed = np.isnan(f).any(axis=1) | np.isnan(v).any(axis=1)
    ok = v == 0.0
    share = ok.mean(axis=1)
    with np.errstate(invalid="ignore"):
        missing = np.where(ok, 0.0, v).sum(axis=1) / np.maximum((~ok).sum(axis=1), 1)
    vio = np.where(share >= pass_probability, 0.0, pass_probability - share + missing)
    obj = aggregate_values(f, aggregate)
    return (Evaluation(np.where(failed, np.nan, obj), np.where(failed, np.nan, vio)),
            np.where(failed, np.nan, share))
