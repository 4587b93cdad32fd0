"""Replicates of a sweep (``[sampling] replicates = N``): statistics and pass probabilities per design point.

A sweep with replicates runs every design point N times, each time with another realisation of the
line as built (``catenary.irregularity.seed``). :func:`aggregate_replicates` turns its summary (one row
per variant and pantograph, columns ``design_point`` and ``replicate``) into one row per design point
and pantograph: the varied parameters, the replicate counts (failed ones counted, not dropped), the
mean and the 5 % / 95 % quantiles of every statistic, and the pass probability of every criterion
with its Wilson score interval (:func:`wilson_interval`). pandas in, pandas out; no Warp import.
"""
from __future__ import annotations

import statistics as _stats
from typing import Optional, Sequence

import numpy as np
import pandas as pd

__all__ = ["aggregate_replicates", "wilson_interval", "statistic_columns", "criterion_columns",
           "parameter_columns", "SEED_COLUMN", "QUANTILES"]

#: the line seed of each replicate (a parameter column of the summary, not aggregated)
SEED_COLUMN = "catenary.irregularity.seed"
#: the quantiles of every statistic: columns ``<statistic>_q05`` and ``<statistic>_q95``
QUANTILES = (0.05, 0.95)
#: ids and bookkeeping of the summary: neither statistics nor parameters
_BOOKKEEPING = ("variant", "pantograph", "batch", "design_point", "replicate", "status", "status_code", "message",
                "dt_s", "failure_time_s", "speed_kmh", "window_first_span", "window_last_span", "lowpass_hz",
                "filter_order", "n_samples_window", "target_mean_N")


def wilson_interval(passed, n, level: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """Wilson score interval of a binomial proportion: ``passed`` successes of ``n`` trials.

    lo, hi = (p + z²/2n ∓ z sqrt(p(1 - p)/n + z²/4n²)) / (1 + z²/n), p = passed / n, z the
    (1 + level)/2 quantile of the standard normal distribution (1.96 for 95 %). Unlike the normal
    approximation it stays inside [0, 1] and is not empty at 0 or n successes. Arrays (or scalars)
    of equal shape; NaN where n = 0.
    """
    if not 0.0 < level < 1.0:
        raise ValueError(f"level = {level!r}: a confidence level strictly between 0 and 1 (e.g. 0.95)")
    k = np.asarray(passed, dtype=float)
    m = np.asarray(n, dtype=float)
    if np.any(k < 0) or np.any(k > m):
        raise ValueError("passed must satisfy 0 <= passed <= n")
    z = _stats.NormalDist().inv_cdf(0.5 + 0.5 * level)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = k / m
        denom = 1.0 + z * z / m
        centre = (p + z * z / (2.0 * m)) / denom
        half = z * np.sqrt(p * (1.0 - p) / m + z * z / (4.0 * m * m)) / denom
        lo = np.where(m > 0, np.clip(centre - half, 0.0, 1.0), np.nan)
        hi = np.where(m > 0, np.clip(centre + half, 0.0, 1.0), np.nan)
    lo = np.where(k == 0, np.where(m > 0, 0.0, np.nan), lo)  # exact bounds where rounding would leave 1e-17
    hi = np.where((k == m) & (m > 0), 1.0, hi)
    return lo, hi


def parameter_columns(summary: pd.DataFrame) -> list[str]:
    """The varied parameters of a summary: its dotted-path columns (``scenario.speed_kmh``, ...) but
    the line seed :data:`SEED_COLUMN`, in column order."""
    return [c for c in summary.columns if "." in str(c) and c != SEED_COLUMN]


def criterion_columns(summary: pd.DataFrame) -> list[str]:
    """The criteria flags of a summary: ``crit_<criterion>_pass`` columns (crit_all_pass included)."""
    return [c for c in summary.columns if str(c).startswith("crit_") and str(c).endswith("_pass")]


def statistic_columns(summary: pd.DataFrame, parameters: Sequence[str] = ()) -> list[str]:
    """The statistics of a summary: its numeric, non-boolean columns that are neither ids and
    bookkeeping (variant, batch, status_code, dt_s, the analysis window, ...) nor ``parameters`` nor the
    seed: the contact-force statistics [N], uplift [mm], loss of contact [%], the criteria margins."""
    skip = set(_BOOKKEEPING) | set(parameters) | {SEED_COLUMN}
    out = []
    for c in summary.columns:
        s = summary[c]
        if c in skip or "." in str(c) or pd.api.types.is_bool_dtype(s) or not pd.api.types.is_numeric_dtype(s):
            continue
        out.append(c)
    return out


def _criterion_key(column: str) -> str:
    """``crit_stat_max_pass`` -> ``stat_max``; ``crit_all_pass`` -> ``all``."""
    return column[len("crit_"):-len("_pass")]


def _quantile_name(q: float) -> str:
    return f"q{int(round(100 * q)):02d}"


def _constant(group: pd.DataFrame, column: str, point) -> object:
    """The value of ``column`` shared by every replicate of a design point; ValueError if they differ."""
    values = group[column]
    if values.astype(str).nunique(dropna=False) > 1:
        raise ValueError(f"design point {point}: {column} differs between its replicates "
                         f"({', '.join(map(str, pd.unique(values.astype(str))[:4]))}); not a summary of replicates")
    return values.iloc[0]


def _ok_rows(group: pd.DataFrame) -> pd.Series:
    """The replicates that were simulated and evaluated (status "ok"; all rows without a status column)."""
    if "status" in group.columns:
        return group["status"].eq("ok")
    return pd.Series(True, index=group.index)


def _point_row(key: tuple, group: pd.DataFrame, parameters, stats, flags, quantiles, level) -> dict:
    """One row of :func:`aggregate_replicates` for the replicates ``group`` of one design point and pantograph."""
    point = key[0]
    row = {"design_point": point}
    if len(key) > 1:
        row["pantograph"] = key[1]
    for c in parameters:
        row[c] = _constant(group, c, point)
    ok = _ok_rows(group)
    good = group[ok]
    row.update(replicates=len(group), ok=int(ok.sum()), failed=int((~ok).sum()))
    for c in stats:
        x = pd.to_numeric(good[c], errors="coerce").to_numpy(dtype=float)
        x = x[np.isfinite(x)]
        row[f"{c}_mean"] = float(x.mean()) if len(x) else np.nan
        for q in quantiles:
            row[f"{c}_{_quantile_name(q)}"] = float(np.quantile(x, q)) if len(x) else np.nan
    for c in flags:
        f = good[c].astype("boolean").dropna()
        n, k = len(f), int(f.sum())
        lo, hi = wilson_interval(k, n, level)
        name = _criterion_key(c)
        row[f"passed_{name}"] = k
        row[f"p_{name}"] = k / n if n else np.nan
        row[f"p_{name}_lo"] = float(lo)
        row[f"p_{name}_hi"] = float(hi)
    return row


def aggregate_replicates(summary: pd.DataFrame, parameters: Optional[Sequence[str]] = None,
                         statistics: Optional[Sequence[str]] = None, level: float = 0.95,
                         quantiles: Sequence[float] = QUANTILES) -> pd.DataFrame:
    """Per design point (and pantograph): the replicates' statistics and pass probabilities.

    summary: a sweep's summary (:func:`warpcat.read_results` or :func:`warpcat.sweep.read_summary`) with
        columns ``design_point`` and ``replicate`` (a sweep with ``[sampling] replicates``), one row per
        variant and pantograph
    parameters: the columns that identify a design point (default :func:`parameter_columns`: the
        dotted-path columns but the seed); each must be equal for all replicates of a design point
    statistics: the columns to aggregate (default :func:`statistic_columns`)
    level: confidence level of the Wilson intervals; quantiles: default 5 % and 95 %

    Returns one row per design point and pantograph, sorted by them, with the columns

    * ``design_point``, ``pantograph`` (when the summary has it), the ``parameters``;
    * ``replicates`` (rows), ``ok`` (status "ok") and ``failed`` (any other status: unstable, invalid
      input, no statics, ...): failed replicates are counted here and left out of everything below;
    * per statistic S: ``S_mean``, ``S_q05``, ``S_q95`` over the ok replicates with a finite value
      (NumPy's linear quantiles; NaN when there is none);
    * per criterion flag ``crit_C_pass`` (``crit_all_pass`` gives C = ``all``): ``passed_C`` (ok
      replicates that meet it), ``p_C`` = passed_C / (ok replicates where it was evaluated), and
      ``p_C_lo``, ``p_C_hi``, its Wilson score interval (:func:`wilson_interval`); NaN when no
      replicate was evaluated.

    ValueError if the summary has no ``design_point`` column or a parameter differs within a design point.
    """
    if "design_point" not in summary.columns:
        raise ValueError("the summary has no design_point column: it is not of a sweep with [sampling] replicates")
    params = parameter_columns(summary) if parameters is None else list(parameters)
    missing = [c for c in params if c not in summary.columns]
    if missing:
        raise ValueError(f"parameters not in the summary: {', '.join(missing)}")
    stats = statistic_columns(summary, params) if statistics is None else list(statistics)
    flags = criterion_columns(summary)
    keys = ["design_point"] + (["pantograph"] if "pantograph" in summary.columns else [])
    rows = [_point_row(key if isinstance(key, tuple) else (key,), group, params, stats, flags, quantiles, level)
            for key, group in summary.groupby(keys, sort=True)]
    out = pd.DataFrame(rows)
    for c in ("design_point", "pantograph", "replicates", "ok", "failed", *[f"passed_{_criterion_key(f)}"
                                                                             for f in flags]):
        if c in out.columns:
            out[c] = out[c].astype("int64")
    return out.reset_index(drop=True)
