"""Standardised regression coefficients (SRC) of a response on varied parameters, with bootstrap
confidence intervals: the sensitivity measure of random (LHS / Sobol') sweeps.

NumPy and pandas in and out, no plotting: :mod:`warpcat.report` draws the result
(:func:`warpcat.report.src_figure`).
"""
from __future__ import annotations

import numpy as np
import pandas as pd

__all__ = ["standardised_regression"]


def standardised_regression(X: pd.DataFrame, y: pd.Series, n_boot: int = 1000, level: float = 0.95,
                            seed: int = 0) -> pd.DataFrame:
    """Standardised regression coefficients (SRC) of ``y`` on the columns of ``X``, with bootstrap CIs.

    Method: ordinary least squares of the standardised response (y - mean) / sd on the standardised
    inputs (x_j - mean_j) / sd_j with an intercept; SRC_j = b_j sd_j / sd_y is the change of y, in
    standard deviations of y, per standard deviation of x_j, the others held fixed. For nearly
    uncorrelated inputs (a Latin hypercube) SRC_j**2 is the share of the variance of y explained by
    x_j and their sum is about R**2; the coefficients mean little where R**2 is low (a nonlinear
    response). The confidence intervals are percentile intervals of ``n_boot`` bootstrap resamples
    of the rows (drawn with replacement, numpy default_rng(seed)), refitted in full.

    Returns a DataFrame indexed by parameter: ``src``, ``lo``, ``hi`` and attrs ``r2``, ``n``, ``level``.
    """
    data = pd.concat([X.astype(float), y.astype(float).rename("__y")], axis=1).dropna()
    cols = list(X.columns)
    A, b = data[cols].to_numpy(float), data["__y"].to_numpy(float)
    n, p = A.shape
    if n < p + 2:
        raise ValueError(f"{n} complete rows for {p} parameters: at least {p + 2} are needed")

    def fit(A, b):
        sa, sb = A.std(axis=0, ddof=1), b.std(ddof=1)
        if sb == 0 or np.any(sa == 0):
            return None, np.nan
        Z = (A - A.mean(axis=0)) / sa
        zb = (b - b.mean()) / sb
        M = np.column_stack([np.ones(len(zb)), Z])
        coef, *_ = np.linalg.lstsq(M, zb, rcond=None)
        res = zb - M @ coef
        return coef[1:], 1.0 - float(res @ res) / float(zb @ zb)

    src, r2 = fit(A, b)
    if src is None:
        raise ValueError("a parameter or the response does not vary")
    rng = np.random.default_rng(seed)
    boots = []
    for _ in range(int(n_boot)):
        k = rng.integers(0, n, n)
        s, _r = fit(A[k], b[k])
        if s is not None:
            boots.append(s)
    boots = np.asarray(boots) if boots else np.full((1, p), np.nan)
    a = (1.0 - level) / 2.0
    lo, hi = np.nanquantile(boots, a, axis=0), np.nanquantile(boots, 1.0 - a, axis=0)
    out = pd.DataFrame({"src": src, "lo": lo, "hi": hi}, index=pd.Index(cols, name="parameter"))
    out.attrs.update(r2=r2, n=n, level=level, n_boot=len(boots))
    return out

