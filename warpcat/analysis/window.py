"""Analysis window by the pantograph head's position (EN 50318: a few central spans).

The contact force is evaluated only over some central spans, away from the run-in
and run-out of the line; the samples are selected by where the pantograph head is.
"""
from __future__ import annotations

import numpy as np

__all__ = ["span_window", "window_bounds_m", "validate_spans"]


def validate_spans(spans, n_spans: int) -> tuple[int, int]:
    """Check a 1-based inclusive span range and return it as ``(first, last)`` ints.

    Parameters
    ----------
    spans : (first, last), 1-based and inclusive [-]
    n_spans : number of spans of the line [-]

    Returns
    -------
    tuple (first, last) [-]

    Raises
    ------
    ValueError : not two integers with ``1 <= first <= last <= n_spans``
    """
    try:
        first, last = spans
    except (TypeError, ValueError):
        raise ValueError(f"spans = {spans!r}: must be a pair (first, last) of 1-based span numbers") from None
    for name, value in (("first", first), ("last", last)):
        if isinstance(value, (bool, np.bool_)) or not float(value).is_integer():
            raise ValueError(f"spans = {spans!r}: {name} span must be an integer")
    first, last = int(first), int(last)
    if not 1 <= first <= last <= n_spans:
        raise ValueError(
            f"spans = ({first}, {last}): must satisfy 1 <= first <= last <= {n_spans} "
            f"(the line has {n_spans} spans, numbered from 1)"
        )
    return first, last


def window_bounds_m(support_x_m: np.ndarray, spans) -> tuple[float, float]:
    """Positions of the window's end supports ``(x0, x1)`` [m].

    Parameters
    ----------
    support_x_m : shape (n_spans + 1,), support positions along the line, increasing [m]
    spans : (first, last), 1-based inclusive span numbers [-]; span k lies between
        supports k-1 and k (0-based support indices)

    Returns
    -------
    tuple (x0, x1) = (support_x_m[first - 1], support_x_m[last]) [m]
    """
    sx = np.asarray(support_x_m, dtype=float)
    if sx.ndim != 1 or sx.size < 2:
        raise ValueError(f"support_x_m: must be 1-D with at least 2 supports, got shape {sx.shape}")
    if not np.all(np.diff(sx) > 0):
        raise ValueError("support_x_m: support positions must be strictly increasing [m]")
    first, last = validate_spans(spans, sx.size - 1)
    return float(sx[first - 1]), float(sx[last])


def span_window(head_x_m: np.ndarray, support_x_m: np.ndarray, spans) -> np.ndarray:
    """Mask of the samples whose head position lies in the analysed spans.

    Parameters
    ----------
    head_x_m : position of the pantograph head along the line [m], any shape; NaN
        where the pantograph is not on the line (such samples are outside the window)
    support_x_m : shape (n_spans + 1,), support positions, strictly increasing [m]
    spans : (first, last), 1-based inclusive; the window is the closed interval
        ``[support_x_m[first - 1], support_x_m[last]]`` [m]

    Returns
    -------
    ndarray of bool, shape of ``head_x_m``

    Raises
    ------
    ValueError : spans out of range or supports not increasing
    """
    x0, x1 = window_bounds_m(support_x_m, spans)
    hx = np.asarray(head_x_m, dtype=float)
    with np.errstate(invalid="ignore"):
        return (hx >= x0) & (hx <= x1)  # NaN compares False
