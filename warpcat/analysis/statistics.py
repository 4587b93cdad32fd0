"""Contact-force statistics and geometric quantities of EN 50318 / EN 50367.

All functions take NumPy arrays of one pantograph's (already filtered, where
applicable) channels and a boolean mask of the analysis window.
"""
from __future__ import annotations

import numpy as np

__all__ = [
    "contact_force_statistics",
    "loss_of_contact_percent",
    "max_uplift_m",
    "vertical_range_m",
]


def _masked(values: np.ndarray, mask, name: str) -> np.ndarray:
    """Return ``values[mask]`` (1-D) after shape checks; ValueError if empty or non-finite."""
    v = np.asarray(values, dtype=float)
    if mask is None:
        sel = v.ravel()
    else:
        m = np.asarray(mask)
        if m.dtype != bool:
            raise ValueError(f"mask for {name}: must be boolean, got dtype {m.dtype}")
        if m.shape != v.shape:
            raise ValueError(f"mask for {name}: shape {m.shape} differs from the signal's {v.shape}")
        sel = v[m]
    if sel.size == 0:
        raise ValueError(f"{name}: the analysis window contains no samples")
    if not np.all(np.isfinite(sel)):
        raise ValueError(f"{name}: non-finite values (NaN/inf) inside the analysis window")
    return sel


def contact_force_statistics(force_N: np.ndarray, mask: np.ndarray | None = None) -> dict:
    """Statistics of the contact force over the analysis window (EN 50318, EN 50367).

    Parameters
    ----------
    force_N : contact force, already low-pass filtered (see
        :func:`warpcat.analysis.lowpass`) [N]
    mask : bool array of the same shape selecting the window's samples; None = all

    Returns
    -------
    dict with, all in [N]:

    * ``mean_N``: mean Fm
    * ``std_N``: standard deviation sigma, population form (ddof = 0,
      ``sqrt(mean((F - Fm)**2))``): the window is treated as the whole record, not a
      sample of a larger population; for the thousands of samples of a window the
      difference to ddof = 1 is negligible
    * ``stat_max_N``: statistical maximum Fm + 3 sigma (EN 50367)
    * ``stat_min_N``: statistical minimum Fm - 3 sigma (EN 50367)
    * ``actual_max_N``, ``actual_min_N``: extremes of the filtered force

    Raises
    ------
    ValueError : empty window, non-finite values in it, or mask/signal shape mismatch
    """
    f = _masked(force_N, mask, "contact force")
    mean = float(np.mean(f))
    std = float(np.std(f, ddof=0))
    return {
        "mean_N": mean,
        "std_N": std,
        "stat_max_N": mean + 3.0 * std,
        "stat_min_N": mean - 3.0 * std,
        "actual_max_N": float(np.max(f)),
        "actual_min_N": float(np.min(f)),
    }


def loss_of_contact_percent(contact_loss_fraction: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Percentage of loss of contact over the window [%].

    In simulation the arcing rate NQ of EN 50367 / EN 50119 is represented by the
    share of time with zero contact force.

    Parameters
    ----------
    contact_loss_fraction : per sample, the share of the integration steps in the
        sample interval with zero contact force, 0 .. 1 [-]
    mask : bool array of the same shape selecting the window's samples; None = all

    Returns
    -------
    float: ``100 * mean(contact_loss_fraction[mask])`` [%]
    """
    c = _masked(contact_loss_fraction, mask, "contact loss fraction")
    if np.any(c < 0.0) or np.any(c > 1.0):
        raise ValueError("contact loss fraction: values must lie in 0 .. 1 [-]")
    return float(100.0 * np.mean(c))


def _half_local_span_m(support_x_m: np.ndarray) -> np.ndarray:
    """Half the distance from each support to its nearest neighbouring support [m]."""
    sx = np.asarray(support_x_m, dtype=float)
    d = np.diff(sx)
    left = np.concatenate(([np.inf], d))
    right = np.concatenate((d, [np.inf]))
    return 0.5 * np.minimum(left, right)


def max_uplift_m(
    uplift_m: np.ndarray,
    support_x_m: np.ndarray,
    head_x_m: np.ndarray,
    window_x_m,
    time_s: np.ndarray | None = None,
) -> float:
    """Maximum uplift at the steady arms (supports) in the window, for one pantograph [m].

    EN 50367 / EN 50119 limit the uplift of the contact wire at the locating point
    (steady arm).  The uplift at a support is attributed to the pantograph that is
    passing it: for each support ``i`` inside the closed window ``[x0, x1]``, only the
    samples with ``|head_x_m - support_x_m[i]| <= h_i`` are considered, where ``h_i`` is
    half the local span length (half the distance to the nearest neighbouring
    support).  In a double-pantograph run each pantograph thus gets its own passage.

    Parameters
    ----------
    uplift_m : shape (n_supports, n_samples), vertical displacement of the contact
        wire at each support from its static position, positive upwards [m]
    support_x_m : shape (n_supports,), support positions, strictly increasing [m]
    head_x_m : shape (n_samples,), this pantograph's head position [m]; NaN where it
        is not on the line (never attributed)
    window_x_m : (x0, x1), closed interval of the analysis window along the line [m]
    time_s : optional shape (n_samples,), sample times [s]; only checked for
        consistency of the sample count

    Returns
    -------
    float: the largest attributed uplift [m]; NaN if no support lies inside the
    window or the pantograph never comes within half a span of one.
    """
    u = np.asarray(uplift_m, dtype=float)
    sx = np.asarray(support_x_m, dtype=float)
    hx = np.asarray(head_x_m, dtype=float)
    if u.ndim != 2 or u.shape[0] != sx.size:
        raise ValueError(
            f"uplift_m: expected shape (n_supports={sx.size}, n_samples), got {u.shape}"
        )
    if hx.shape != (u.shape[1],):
        raise ValueError(f"head_x_m: expected shape ({u.shape[1]},), got {hx.shape}")
    if time_s is not None and np.shape(time_s) != (u.shape[1],):
        raise ValueError(f"time_s: expected shape ({u.shape[1]},), got {np.shape(time_s)}")
    if sx.size >= 2 and not np.all(np.diff(sx) > 0):
        raise ValueError("support_x_m: support positions must be strictly increasing [m]")
    x0, x1 = (float(v) for v in window_x_m)
    if x1 < x0:
        raise ValueError(f"window_x_m = ({x0}, {x1}): x0 must not exceed x1 [m]")
    half = _half_local_span_m(sx)
    best = np.nan
    for i in np.flatnonzero((sx >= x0) & (sx <= x1)):
        with np.errstate(invalid="ignore"):
            near = np.abs(hx - sx[i]) <= half[i]  # NaN -> False
        if not near.any():
            continue
        vals = u[i, near]
        if not np.all(np.isfinite(vals)):
            raise ValueError(f"uplift_m: non-finite values at support {i} during the passage")
        m = float(vals.max())
        best = m if np.isnan(best) else max(best, m)
    return best


def vertical_range_m(head_z_m: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Vertical range of the pantograph head over the window, Delta z = max - min [m].

    EN 50367 / EN 50119 limit the vertical movement range of the contact point
    (pantograph head) within the analysed section.  Unfiltered head height is used.

    Parameters
    ----------
    head_z_m : head height [m]
    mask : bool array of the same shape selecting the window's samples; None = all

    Returns
    -------
    float: ``max(head_z_m[mask]) - min(head_z_m[mask])`` [m]
    """
    z = _masked(head_z_m, mask, "head height")
    return float(np.max(z) - np.min(z))
