"""Evaluating a simulated batch: the status of every variant, its summary rows and its time series.

:func:`evaluate_groups` evaluates every variant that the engine ran (:func:`warpcat.analysis.evaluate`)
and gives the variants that failed a status and a message; :func:`summary_table` makes the summary
rows (one per variant and pantograph) and :func:`timeseries_table` the time series of a batch.
The statuses and their codes (:data:`STATUS_CODES`, column ``status_code``):

============== ==== ==========================================================================
status         code meaning
============== ==== ==========================================================================
ok             0    simulated and evaluated
unstable       1    the engine stopped it: non-finite or runaway state (Result.status != 0)
invalid_input  2    its parameters make an invalid case (InputError, e.g. a derived value)
statics_failed 3    no static equilibrium (or another error while building the system)
non_finite     4    non-finite contact force although the engine did not stop it
evaluation_failed 5 the evaluation raised (e.g. an analysis window outside the line)
engine_error   6    the engine raised for its batch (every variant of that engine batch)
============== ==== ==========================================================================
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np
import pandas as pd

from warpcat.analysis import evaluate
from warpcat.analysis.evaluate import filter_on_line
from warpcat.sweep.sweepspec import STATISTICS, SweepSpec

__all__ = ["STATUS_CODES", "SUMMARY_EVAL_COLUMNS", "CRITERIA_COLUMNS", "TIMESERIES_COLUMNS", "Evaluated",
           "evaluate_groups", "summary_table", "timeseries_table", "plain_value"]

STATUS_CODES = {"ok": 0, "unstable": 1, "invalid_input": 2, "statics_failed": 3, "non_finite": 4,
                "evaluation_failed": 5, "engine_error": 6}

# Columns of warpcat.evaluate (unit in the name) with their dtypes in the summary (nullable for failed rows).
SUMMARY_EVAL_COLUMNS = {
    "speed_kmh": "float64",
    **{s: "float64" for s in STATISTICS},
    "window_first_span": "Int64", "window_last_span": "Int64", "lowpass_hz": "float64", "filter_order": "Int64",
    "n_samples_window": "Int64",
}
CRITERIA_COLUMNS = {
    "target_mean_N": "float64", "mean_deviation_from_target_N": "float64",
    "crit_std_pass": "boolean", "crit_std_margin_N": "float64",
    "crit_stat_max_pass": "boolean", "crit_stat_max_margin_N": "float64", "crit_stat_max_speed_in_scope": "boolean",
    "crit_stat_min_pass": "boolean", "crit_stat_min_margin_N": "float64",
    "crit_uplift_pass": "boolean", "crit_uplift_margin_mm": "float64",
    "crit_vertical_range_pass": "boolean", "crit_vertical_range_margin_mm": "float64",
    "crit_loss_of_contact_pass": "boolean", "crit_loss_of_contact_margin_percent": "float64",
    "crit_all_pass": "boolean",
}
TIMESERIES_COLUMNS = {"variant": "int32", "pantograph": "int16", "time_s": "float32", "x_m": "float32",
                      "contact_force_N": "float32", "contact_force_filtered_N": "float32",
                      "contact_loss_fraction": "float32", "head_z_m": "float32"}


def plain_value(v):
    """numpy scalars to Python numbers; NA to None."""
    if v is None or v is pd.NA:
        return None
    if hasattr(v, "tolist") and not isinstance(v, (str, bytes)):
        return v.tolist()
    return v


def _eval_columns(spec: SweepSpec) -> dict:
    cols = {k: v for k, v in SUMMARY_EVAL_COLUMNS.items() if k not in STATISTICS or k in spec.evaluation.statistics}
    if spec.evaluation.criteria_enabled:
        cols.update(CRITERIA_COLUMNS)
    return cols


def _sliced(result, idx: list[int], ids: list[int]):
    """A view of ``result`` with the variants ``idx`` only, for :func:`warpcat.evaluate`."""
    return SimpleNamespace(
        time_s=result.time_s, sample_rate_hz=result.sample_rate_hz, head_x_m=result.head_x_m[idx],
        contact_force_N=result.contact_force_N[idx], contact_loss_fraction=result.contact_loss_fraction[idx],
        head_z_m=result.head_z_m[idx], uplift_m=result.uplift_m[idx], support_x_m=result.support_x_m,
        uplift_x_m=result.uplift_x_m, uplift_wire=result.uplift_wire,
        speed_kmh=result.speed_kmh[idx], cases=[result.cases[i] for i in idx], variant_ids=np.asarray(ids),
    )


def _statistics(spec: SweepSpec, result, idx: list[int], ids: list[int]):
    """(statistics DataFrame, {variant id: error message}) of the variants ``idx`` of ``result``."""
    ev = spec.evaluation
    kw = dict(window=ev.window, lowpass_hz=ev.lowpass_hz, filter_order=ev.filter_order, criteria=ev.criteria)
    if not idx:
        return pd.DataFrame(), {}
    try:
        return evaluate(_sliced(result, idx, ids), **kw), {}
    except ValueError:
        pass
    frames, errors = [], {}
    for i, vid in zip(idx, ids):
        try:
            frames.append(evaluate(_sliced(result, [i], [vid]), **kw))
        except ValueError as e:
            errors[vid] = str(e)
    return (pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()), errors


def _block_mean(x: np.ndarray, valid: np.ndarray, k: int) -> np.ndarray:
    """Means over blocks of ``k`` samples of the ``valid`` samples of ``x`` (NaN where a block has none)."""
    pad = (-len(x)) % k
    xb = np.concatenate([np.where(valid, x, 0.0), np.zeros(pad)]).reshape(-1, k)
    cnt = np.concatenate([valid, np.zeros(pad, bool)]).reshape(-1, k).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(cnt > 0, xb.sum(axis=1) / np.maximum(cnt, 1), np.nan)


def _timeseries(spec: SweepSpec, result, idx: list[int], ids: list[int]) -> pd.DataFrame:
    """Long table of the contact channels of the variants ``idx``: means over blocks of samples at the
    output rate (only samples with the pantograph on the line); the filtered force is the evaluation's
    zero-phase low-pass."""
    frames = []
    for i, vid in zip(idx, ids):
        fs = result.sample_rate_hz
        k = max(1, int(round(fs / spec.output.timeseries_rate_hz)))
        case = result.cases[i]
        fc = spec.evaluation.lowpass_hz or case.evaluation.lowpass_hz
        order = spec.evaluation.filter_order or case.evaluation.filter_order
        for p in range(result.head_x_m.shape[1]):
            hx = result.head_x_m[i, p]
            on = np.isfinite(hx)
            if not on.any():
                continue
            force = result.contact_force_N[i, p]
            filt = filter_on_line(force, hx, fs, fc, order, needed=np.zeros(len(hx), bool))
            t_mid = result.time_s - 0.5 / fs  # the force is the mean over each sample interval
            keep = np.isfinite(_block_mean(t_mid, on, k))
            cols = {}
            for name, x in (("time_s", t_mid), ("x_m", hx), ("contact_force_N", force),
                            ("contact_force_filtered_N", filt),
                            ("contact_loss_fraction", result.contact_loss_fraction[i, p]),
                            ("head_z_m", result.head_z_m[i, p])):
                cols[name] = _block_mean(x, on & np.isfinite(x), k)[keep]
            m = int(keep.sum())
            frames.append(pd.DataFrame({"variant": np.full(m, vid), "pantograph": np.full(m, p), **cols}))
    df = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame({c: [] for c in TIMESERIES_COLUMNS})
    return df[list(TIMESERIES_COLUMNS)].astype(TIMESERIES_COLUMNS)


@dataclass
class Evaluated:
    """What the evaluation of a batch found: the statistics of every (variant, pantograph) that is ok,
    each variant's time step and failure time, and the time series of the variants that are ok."""

    stats: dict = field(default_factory=dict)
    dt_s: dict = field(default_factory=dict)
    failure_time_s: dict = field(default_factory=dict)
    timeseries: list = field(default_factory=list)


def evaluate_groups(spec: SweepSpec, groups: list, status: dict, message: dict, timeseries: bool,
                    timings: dict) -> Evaluated:
    """Evaluate the engine groups ``[(variant ids, Result), ...]`` of a batch.

    Sets ``status[v]`` / ``message[v]`` of every variant (``"ok"`` or why not) and adds the time spent
    to ``timings["evaluation_s"]``; with ``timeseries`` the time series of the variants that are ok
    are kept too."""
    out = Evaluated()
    for members, result in groups:
        t0 = time.perf_counter()
        ok_idx, ok_ids = [], []
        for i, v in enumerate(members):
            out.dt_s[v] = float(result.dt_s)
            if result.status[i] != 0:
                t_fail = out.failure_time_s[v] = float(result.failure_time_s[i])
                status[v] = "unstable"
                where = result.failure_where[i] if result.failure_where else ""
                message[v] = (f"the engine stopped the variant: non-finite or runaway state at t = {t_fail:.4f} s"
                              f"{', ' + where if where else ''} (dt = {result.dt_s:.4g} s)")
                continue
            on = np.isfinite(result.head_x_m[i])
            if not np.isfinite(result.contact_force_N[i][on]).all():
                status[v], message[v] = "non_finite", "non-finite contact force on the line"
                continue
            ok_idx.append(i)
            ok_ids.append(v)
        df, errors = _statistics(spec, result, ok_idx, ok_ids)
        for v, msg in errors.items():
            status[v], message[v] = "evaluation_failed", msg
        if len(df):
            for rec in df.to_dict("records"):
                v = int(rec["variant"])
                if not np.isfinite(rec.get("mean_N", np.nan)):
                    status[v], message[v] = "non_finite", "non-finite mean contact force"
                    continue
                out.stats[(v, int(rec["pantograph"]))] = rec
                status.setdefault(v, "ok")
                message.setdefault(v, "")
        if timeseries:
            good = [(i, v) for i, v in zip(ok_idx, ok_ids) if status.get(v) == "ok"]
            if good:
                out.timeseries.append(_timeseries(spec, result, [g[0] for g in good], [g[1] for g in good]))
        timings["evaluation_s"] += time.perf_counter() - t0
    return out


def summary_table(spec: SweepSpec, rows: list, batch: int, dtypes: dict, n_panto: dict, status: dict,
                  message: dict, ev: Evaluated) -> pd.DataFrame:
    """The summary rows of a batch: one per variant of ``rows`` and pantograph, with the variant's
    ids (with replicates: ``design_point``, ``replicate``), parameters, status (a variant without one:
    ``engine_error``), message, time step and statistics; the parameter columns get the variants
    table's ``dtypes``."""
    eval_cols = _eval_columns(spec)
    records = []
    for row in rows:
        vid = int(row["variant"])
        st = status.get(vid, "engine_error")
        for p in range(max(1, int(n_panto[vid]))):
            rec = {"variant": vid, "pantograph": p, "batch": batch}
            for c in [*spec.id_columns, *spec.parameters]:
                rec[c] = plain_value(row[c])
            rec.update(status=st, status_code=STATUS_CODES[st], message=message.get(vid, ""),
                       dt_s=ev.dt_s.get(vid, np.nan), failure_time_s=ev.failure_time_s.get(vid, np.nan))
            s = ev.stats.get((vid, p), {})
            for c in eval_cols:
                rec[c] = plain_value(s.get(c)) if st == "ok" else None
            records.append(rec)
    columns = ["variant", "pantograph", "batch", *spec.id_columns, *spec.parameters, "status", "status_code", "message",
               "dt_s", "failure_time_s", *eval_cols]
    summary = pd.DataFrame.from_records(records, columns=columns)
    types = {"variant": "int64", "pantograph": "int64", "batch": "int64", **{c: "int64" for c in spec.id_columns},
             "status": "object", "status_code": "int64", "message": "object", "dt_s": "float64",
             "failure_time_s": "float64", **eval_cols}
    for c in spec.parameters:
        types[c] = dtypes.get(c, "object")
    for c, t in types.items():
        if t == "float64":
            summary[c] = pd.to_numeric(summary[c], errors="coerce").astype("float64")
        elif t != "object":
            summary[c] = summary[c].astype(t)
    return summary


def timeseries_table(spec: SweepSpec, ev: Evaluated) -> pd.DataFrame:
    """The time series of a batch (long format, :data:`TIMESERIES_COLUMNS`; empty if none is ok)."""
    return pd.concat(ev.timeseries, ignore_index=True) if ev.timeseries else _timeseries(spec, None, [], [])
