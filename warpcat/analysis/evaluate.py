"""Evaluation of a simulation result per EN 50318 / EN 50367: one row per variant and pantograph.

Procedure, for each variant and pantograph:

1. the contact force is low-pass filtered (zero-phase Butterworth, default 20 Hz,
   :func:`warpcat.analysis.lowpass`) over the whole stretch where the pantograph is
   on the line (non-NaN head position; each contiguous stretch separately), so that
   the filter's end effects lie outside the analysis window;
2. the analysis window (spans ``(first, last)``, 1-based inclusive) selects the
   samples by the head's position (:func:`warpcat.analysis.span_window`);
3. statistics of the filtered force, loss of contact, uplift at the supports of
   the window attributed to this pantograph, vertical range of the head
   (unfiltered channels for the last three);
4. the criteria of EN 50367 / EN 50119 (:func:`warpcat.analysis.check_criteria`).

With ``per_wire=True`` rows of each contact wire's own force (``contact_force_wire_N``, filtered and
windowed as the total) follow: their statistics only. The criteria judge the force on the head, the
total; a single wire's force over a window that it leaves (an overlap's hand-over) or shares (a twin
contact wire) is not a contact-force signal to judge, so its criteria columns are NaN (<NA> for the
pass flags).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .criteria import check_criteria, load_criteria
from .filters import lowpass
from .statistics import (
    contact_force_statistics,
    loss_of_contact_percent,
    max_uplift_m,
    vertical_range_m,
)
from .window import span_window, window_bounds_m

__all__ = ["evaluate", "filter_on_line"]

DEFAULT_LOWPASS_HZ = 20.0
DEFAULT_FILTER_ORDER = 4


def _runs(on: np.ndarray) -> list[tuple[int, int]]:
    """Half-open index ranges [start, stop) of the contiguous True stretches of ``on``."""
    d = np.diff(np.concatenate(([0], on.astype(np.int8), [0])))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def filter_on_line(
    force_N: np.ndarray,
    head_x_m: np.ndarray,
    sample_rate_hz: float,
    cutoff_hz: float = DEFAULT_LOWPASS_HZ,
    order: int = DEFAULT_FILTER_ORDER,
    needed: np.ndarray | None = None,
) -> np.ndarray:
    """Low-pass filter one pantograph's force over the samples where it is on the line.

    Parameters
    ----------
    force_N : shape (S,), contact force [N]
    head_x_m : shape (S,), head position [m], NaN while not on the line
    sample_rate_hz : sampling rate [Hz]; cutoff_hz : cut-off [Hz]; order : filter order [-]
    needed : optional bool (S,), the samples that must be filtered (the window):
        an on-line stretch too short for the filter raises only if it contains one
        of them, otherwise it is left NaN

    Returns
    -------
    ndarray (S,): filtered force [N], NaN where the pantograph is not on the line
    """
    f = np.asarray(force_N, dtype=float)
    on = np.isfinite(np.asarray(head_x_m, dtype=float))
    out = np.full(f.shape, np.nan)
    for a, b in _runs(on):
        try:
            out[a:b] = lowpass(f[a:b], sample_rate_hz, cutoff_hz, order)
        except ValueError as exc:
            if needed is None or needed[a:b].any():
                raise ValueError(
                    f"contact force on the line (samples {a}..{b - 1}): {exc}"
                ) from None
    return out


def _evaluation_defaults(result, v: int) -> tuple[object, object, object]:
    """(analysis_spans, lowpass_hz, filter_order) of variant ``v``'s case, or Nones."""
    cases = getattr(result, "cases", None)
    if cases is None or v >= len(cases) or cases[v] is None:
        return None, None, None
    ev = getattr(cases[v], "evaluation", None)
    if ev is None:
        return None, None, None
    return (
        getattr(ev, "analysis_spans", None),
        getattr(ev, "lowpass_hz", None),
        getattr(ev, "filter_order", None),
    )


def _array(result, name: str, ndim: int) -> np.ndarray:
    try:
        a = np.asarray(getattr(result, name), dtype=float)
    except AttributeError:
        raise ValueError(f"result: has no attribute {name!r}") from None
    if a.ndim != ndim:
        raise ValueError(f"result.{name}: expected {ndim} dimensions, got shape {a.shape}")
    return a


def _max_uplift_of_wires(uplift_m, x_m, wire, head_x_m, window_x_m, time_s) -> float:
    """The largest uplift [m] of any contact wire's supports in the window while the head passes
    (:func:`max_uplift_m` per wire; NaN where no support of any wire is in the window)."""
    values = [max_uplift_m(uplift_m[wire == w], x_m[wire == w], head_x_m, window_x_m, time_s)
              for w in np.unique(wire)]
    return float(np.nanmax(values)) if np.any(np.isfinite(values)) else float("nan")


def evaluate(
    result,
    window=None,
    lowpass_hz: float | None = None,
    filter_order: int | None = None,
    criteria: dict | str | Path | None = None,
    per_wire: bool = False,
) -> pd.DataFrame:
    """Evaluate a result: statistics and criteria per variant and pantograph (EN 50318/50367).

    Parameters
    ----------
    result : a warpcat Result with ``time_s`` (S,) [s], ``sample_rate_hz`` [Hz],
        ``head_x_m`` (V, P, S) [m] (NaN while off the line), ``contact_force_N``
        (V, P, S) [N], ``contact_loss_fraction`` (V, P, S) [-], ``head_z_m``
        (V, P, S) [m], ``uplift_m`` (V, U, S) [m], ``support_x_m`` (N,) [m] (the line's supports),
        optionally ``uplift_x_m`` and ``uplift_wire`` (U,) (the position and contact wire of each
        uplift point; absent: U = N, the supports of one contact wire),
        ``speed_kmh`` (V,) [km/h], ``cases`` (V Case objects), ``variant_ids`` (V,)
    window : (first_span, last_span), 1-based inclusive; None = each variant's
        ``case.evaluation.analysis_spans``
    lowpass_hz : cut-off of the zero-phase filter [Hz]; None = the case's
        ``evaluation.lowpass_hz`` (20 Hz if there is no case)
    filter_order : single-pass Butterworth order [-]; None = the case's
        ``evaluation.filter_order`` (4 if there is no case)
    criteria : dict from :func:`load_criteria`, a path to a criteria TOML file, or
        None for the packaged ``warpcat/cases/criteria.toml``
    per_wire : also the statistics of each contact wire's force (``result.contact_force_wire_N``,
        (V, P, W, S) [N]; absent: the total is wire 0's), see "Returns"

    Returns
    -------
    pandas.DataFrame, one row per (variant, pantograph), columns:
    ``variant, pantograph`` (0 = front), ``speed_kmh`` [km/h], ``mean_N, std_N,
    stat_max_N, stat_min_N, actual_max_N, actual_min_N`` [N],
    ``loss_of_contact_percent`` [%], ``max_uplift_mm, vertical_range_mm`` [mm],
    ``window_first_span, window_last_span`` [-], ``lowpass_hz`` [Hz],
    ``filter_order`` [-], ``n_samples_window`` [-], then the columns of
    :func:`check_criteria` (``target_mean_N``, ``mean_deviation_from_target_N``,
    ``crit_*_pass`` / ``crit_*_margin_*``, ``crit_all_pass``).

    With ``per_wire``: a ``wire`` column after ``pantograph``, -1 on the rows above (the total on the
    head, unchanged), and after all of them one row per (variant, pantograph, contact wire) with
    ``wire`` = k (from 0): the force statistics (``mean_N`` .. ``actual_min_N``) of wire k's force,
    filtered and windowed as the total, ``max_uplift_mm`` at wire k's own supports in the window (NaN
    where it has none), ``loss_of_contact_percent`` and ``vertical_range_mm`` NaN (properties of the
    head), the window and filter columns as the total's, and every criteria column NaN (<NA> for the
    flags ``crit_*_pass`` and ``crit_stat_max_speed_in_scope``, which become pandas' nullable ``boolean``
    columns): the criteria judge the total only. Over a window where one wire alone
    touches the head, its rows equal the total's.

    Raises
    ------
    ValueError : inconsistent shapes, bad window, or a window with no samples
    """
    if criteria is None:
        crit = load_criteria()
    elif isinstance(criteria, (str, Path)):
        crit = load_criteria(criteria)
    else:
        crit = criteria

    hx_all = _array(result, "head_x_m", 3)
    V, P, S = hx_all.shape
    force_all = _array(result, "contact_force_N", 3)
    loss_all = _array(result, "contact_loss_fraction", 3)
    hz_all = _array(result, "head_z_m", 3)
    for name, a in (("contact_force_N", force_all), ("contact_loss_fraction", loss_all), ("head_z_m", hz_all)):
        if a.shape != (V, P, S):
            raise ValueError(f"result.{name}: shape {a.shape} differs from head_x_m's {(V, P, S)}")
    sx = _array(result, "support_x_m", 1)
    up_all = _array(result, "uplift_m", 3)
    # the uplift points: every support of every contact wire (a result of one wire: the supports)
    ux = getattr(result, "uplift_x_m", None)
    ux = sx if ux is None else np.asarray(ux, float)
    uw = getattr(result, "uplift_wire", None)
    uw = np.zeros(ux.size, int) if uw is None else np.asarray(uw)
    if up_all.shape != (V, ux.size, S) or uw.shape != ux.shape:
        raise ValueError(f"result.uplift_m: expected shape {(V, ux.size, S)}, got {up_all.shape}")
    speeds = _array(result, "speed_kmh", 1)
    if speeds.shape != (V,):
        raise ValueError(f"result.speed_kmh: expected shape ({V},), got {speeds.shape}")
    time_s = getattr(result, "time_s", None)
    if time_s is not None and np.shape(time_s) != (S,):
        raise ValueError(f"result.time_s: expected shape ({S},), got {np.shape(time_s)}")
    fs = float(result.sample_rate_hz)
    ids = getattr(result, "variant_ids", None)
    ids = np.arange(V) if ids is None else np.asarray(ids)
    if ids.shape != (V,):
        raise ValueError(f"result.variant_ids: expected shape ({V},), got {ids.shape}")

    force_wire_all = None
    if per_wire:
        fw = getattr(result, "contact_force_wire_N", None)
        force_wire_all = force_all[:, :, None, :] if fw is None else np.asarray(fw, dtype=float)
        if force_wire_all.ndim != 4 or force_wire_all.shape[:2] != (V, P) or force_wire_all.shape[3] != S:
            raise ValueError(f"result.contact_force_wire_N: expected shape {(V, P, 'W', S)}, "
                             f"got {force_wire_all.shape}")

    rows, wire_rows = [], []
    for v in range(V):
        d_spans, d_fc, d_order = _evaluation_defaults(result, v)
        spans = window if window is not None else d_spans
        if spans is None:
            raise ValueError(
                f"variant {ids[v]}: no analysis window: pass window=(first_span, last_span) "
                "or give the case an evaluation.analysis_spans"
            )
        fc = float(lowpass_hz if lowpass_hz is not None else (d_fc if d_fc is not None else DEFAULT_LOWPASS_HZ))
        default_order = d_order if d_order is not None else DEFAULT_FILTER_ORDER
        order = int(filter_order if filter_order is not None else default_order)
        x0, x1 = window_bounds_m(sx, spans)  # validates the spans
        first, last = int(spans[0]), int(spans[1])
        for p in range(P):
            hx = hx_all[v, p]
            mask = span_window(hx, sx, (first, last))
            n_win = int(mask.sum())
            if n_win == 0:
                raise ValueError(
                    f"variant {ids[v]}, pantograph {p}: the analysis window, spans {first}..{last} "
                    f"(x = {x0:g} .. {x1:g} m), contains no samples: the head never is there"
                )
            f_filt = filter_on_line(force_all[v, p], hx, fs, fc, order, needed=mask)
            stats = contact_force_statistics(f_filt, mask)
            stats["loss_of_contact_percent"] = loss_of_contact_percent(loss_all[v, p], mask)
            stats["max_uplift_mm"] = 1e3 * _max_uplift_of_wires(up_all[v], ux, uw, hx, (x0, x1), time_s)
            stats["vertical_range_mm"] = 1e3 * vertical_range_m(hz_all[v, p], mask)
            row = {
                "variant": ids[v].item() if hasattr(ids[v], "item") else ids[v],
                "pantograph": p,
                "speed_kmh": float(speeds[v]),
                **stats,
                "window_first_span": first,
                "window_last_span": last,
                "lowpass_hz": fc,
                "filter_order": order,
                "n_samples_window": n_win,
            }
            row.update(check_criteria(stats, float(speeds[v]), crit))
            rows.append(row)
            if per_wire:
                wire_rows += _wire_rows(row, force_wire_all[v, p], hx, mask, fs, fc, order, up_all[v], ux, uw,
                                        (x0, x1), time_s)
    df = pd.DataFrame(rows)
    if not per_wire:
        return df
    df.insert(df.columns.get_loc("pantograph") + 1, "wire", -1)
    out = pd.concat([df, pd.DataFrame(wire_rows, columns=df.columns)], ignore_index=True)
    flags = [c for c in df.columns if df[c].dtype == bool]  # True/False on the total's rows, <NA> on the wires'
    return out.astype({c: "boolean" for c in flags})


#: the statistics of a contact wire's own force (the rest of its row is the total's or NaN)
_FORCE_STATS = ("mean_N", "std_N", "stat_max_N", "stat_min_N", "actual_max_N", "actual_min_N")
#: the columns a per-wire row copies from the total's
_SHARED = ("variant", "pantograph", "speed_kmh", "window_first_span", "window_last_span", "lowpass_hz",
           "filter_order", "n_samples_window")


def _wire_rows(total: dict, force_wire, hx, mask, fs, fc, order, uplift_m, ux, uw, window_x_m, time_s) -> list[dict]:
    """The rows of each contact wire's force for one variant and pantograph (see :func:`evaluate`)."""
    out = []
    for k in range(force_wire.shape[0]):
        f_filt = filter_on_line(force_wire[k], hx, fs, fc, order, needed=mask)
        row = {c: (None if (c.startswith("crit_") and c.endswith("_pass")) or c == "crit_stat_max_speed_in_scope"
                   else np.nan) for c in total}
        row.update({c: total[c] for c in _SHARED})
        row.update(contact_force_statistics(f_filt, mask))
        own = uw == k
        row["max_uplift_mm"] = (1e3 * max_uplift_m(uplift_m[own], ux[own], hx, window_x_m, time_s) if own.any()
                                else float("nan"))
        row["wire"] = k
        out.append(row)
    return out
