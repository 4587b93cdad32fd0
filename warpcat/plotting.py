"""Pictures of one run (drawn by ``warpcat plot``, :mod:`warpcat.cli.plot`).

Three PNG files per run (matplotlib, Agg canvas, no display; each written atomically):

* ``contact_force.png``: contact force against position for each pantograph, raw and low-pass
  filtered with the very filter of the statistics (:func:`warpcat.analysis.evaluate.filter_on_line`
  at the case's ``evaluation.lowpass_hz`` and ``filter_order``), the analysis window shaded, the
  window's Fm and Fm +- 3 sigma, the EN 50367 limits of ``criteria.toml`` (350 N, 0 N) and the
  supports (the seed paper's Figure 12);
* ``uplift.png``: uplift of the contact wire at one support against time, the passages of the
  pantographs marked and the maximum annotated (the paper's Figure 15);
* ``head_trajectory.png``: head height relative to its static height against position, with the
  vertical range Delta z over the window annotated;
* ``static_heights.png``, only for a line of several contact wires (a twin contact wire, tension
  sections with overlaps): the static height of every contact wire and messenger along the line, the
  overlaps shaded (:mod:`warpcat.wires`). On such a line ``contact_force.png`` also draws the force of
  each contact wire (filtered as the total), thin, beside the total.

The data drawn come from :func:`contact_force_data`, :func:`uplift_data`,
:func:`head_trajectory_data` and :func:`static_heights_data` (NumPy, no matplotlib), so they can be
checked; the figures from :func:`contact_force_figure`, :func:`uplift_figure`,
:func:`head_trajectory_figure` and :func:`static_heights_figure`; :func:`plot_result` writes them for a
simulated :class:`warpcat.result.Result` and :func:`plot_case` simulates a case first. Supports are
numbered from 0, as in ``uplift.parquet``; pantographs from 0 (the front one), as in ``statistics.parquet``.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from warpcat.errors import InputError, SimulationError
from warpcat.figure_style import DPI, FIGSIZE_IN, PANTOGRAPH_COLOURS, PANTOGRAPH_STYLES, WIRE_COLOURS, new_figure
from warpcat.static_heights import StaticHeightsData, heights_data, static_heights_figure

__all__ = [
    "FIGSIZE_IN", "DPI", "FILE_NAMES", "WIRE_FILE_NAMES", "OWN_FILE_NAMES", "result_figures", "save_figures",
    "ContactForceData", "UpliftData", "HeadTrajectoryData", "StaticHeightsData",
    "contact_force_data", "uplift_data", "head_trajectory_data", "static_heights_data", "default_support",
    "contact_force_figure", "uplift_figure", "head_trajectory_figure", "static_heights_figure",
    "plot_result", "plot_case",
]

#: the figures of every result
FILE_NAMES = ("contact_force.png", "uplift.png", "head_trajectory.png")
#: the figures of a result of several contact wires only, after those of FILE_NAMES
WIRE_FILE_NAMES = ("static_heights.png",)
#: every file a plot directory may hold (a plot of one wire replaces one of several as a whole)
OWN_FILE_NAMES = FILE_NAMES + WIRE_FILE_NAMES


# ------------------------------------------------------------------ data


@dataclass(frozen=True)
class PantographForce:
    """One pantograph's contact force over the samples where it is on the line.

    x_m: head position [m]; raw_N: recorded force (mean over each sample interval) [N];
    filtered_N: the low-passed force, as used for the statistics [N];
    in_window: bool, the samples of the analysis window; stats: the row of
    :func:`warpcat.evaluate` (mean_N, std_N, stat_max_N, stat_min_N, ...);
    wires_filtered_N: with several contact wires, (W, samples) the force of each contact wire
    (``contact_force_wire_N``) low-passed as the total; empty (0, samples) for one wire
    """

    pantograph: int
    x_m: np.ndarray
    raw_N: np.ndarray
    filtered_N: np.ndarray
    in_window: np.ndarray
    stats: dict
    wires_filtered_N: np.ndarray = None


@dataclass(frozen=True)
class ContactForceData:
    """What ``contact_force.png`` shows.

    window_spans: (first, last) analysed spans, 1-based; window_x_m: their end supports [m];
    lowpass_hz [Hz], filter_order [-]: the filter; support_x_m: supports [m];
    limit_max_N, limit_min_N: EN 50367 limits of Fm +- 3 sigma [N]
    """

    case_name: str
    speed_kmh: float
    window_spans: tuple[int, int]
    window_x_m: tuple[float, float]
    lowpass_hz: float
    filter_order: int
    support_x_m: np.ndarray
    limit_max_N: float
    limit_min_N: float
    pantographs: list


@dataclass(frozen=True)
class UpliftData:
    """What ``uplift.png`` shows.

    support: index (from 0) and support_x_m its position [m]; time_s [s], uplift_mm [mm]
    (positive upwards); pass_time_s: per pantograph the time its head passes the support [s]
    (None if it never does); max_uplift_mm [mm] at max_time_s [s]: the largest uplift of the record
    """

    case_name: str
    speed_kmh: float
    support: int
    support_x_m: float
    in_window: bool
    time_s: np.ndarray
    uplift_mm: np.ndarray
    pass_time_s: list
    max_uplift_mm: float
    max_time_s: float


@dataclass(frozen=True)
class PantographHead:
    """One pantograph's head over the samples where it is on the line.

    x_m: head position [m]; dz_mm: head height relative to its static height [mm];
    in_window: bool; range_mm: Delta z over the window from :func:`warpcat.evaluate` [mm];
    min_mm, max_mm: the lowest and highest dz_mm in the window [mm]
    """

    pantograph: int
    x_m: np.ndarray
    dz_mm: np.ndarray
    in_window: np.ndarray
    range_mm: float
    min_mm: float
    max_mm: float


@dataclass(frozen=True)
class HeadTrajectoryData:
    """What ``head_trajectory.png`` shows."""

    case_name: str
    speed_kmh: float
    window_spans: tuple[int, int]
    window_x_m: tuple[float, float]
    support_x_m: np.ndarray
    pantographs: list


def _one_variant(result, variant: int):
    """The result restricted to one variant (V = 1), so that other variants cannot interfere."""
    n = result.n_variants
    if isinstance(variant, (bool, np.bool_)) or int(variant) != variant or not 0 <= int(variant) < n:
        raise InputError("<api>", "variant", variant, f"an integer 0 .. {n - 1} (the result has {n} variants)")
    v = int(variant)
    if n == 1:
        return result
    sl = slice(v, v + 1)
    names = ("head_x_m", "contact_force_N", "contact_loss_fraction", "head_z_m", "stage_z_m", "uplift_m",
             "slack_droppers", "dropper_slack_time_s", "dropper_slack_events", "speed_kmh", "status",
             "failure_time_s", "variant_ids")
    changes = {k: np.asarray(getattr(result, k))[sl] for k in names + ("contact_force_wire_N",)}
    changes["cases"] = list(result.cases[sl])
    changes["statics"] = list(result.statics[sl])
    return dataclasses.replace(result, **changes)


def _check_ok(r) -> None:
    if int(r.status[0]) != 0:
        raise SimulationError(
            f"variant {r.variant_ids[0]}: the simulation became unstable at t = {r.failure_time_s[0]:.4f} s; "
            "nothing to plot"
        )


def _evaluated(r, window, lowpass_hz) -> list[dict]:
    """The rows of :func:`warpcat.evaluate` for a one-variant result, one per pantograph."""
    import warpcat

    try:
        df = warpcat.evaluate(r, window=window, lowpass_hz=lowpass_hz)
    except ValueError as exc:
        if window is not None and "spans" in str(exc):
            raise InputError("<api>", "window", window, str(exc)) from None
        raise
    return df.to_dict("records")


def _window(r, rows) -> tuple[tuple[int, int], tuple[float, float]]:
    from warpcat.analysis.window import window_bounds_m

    spans = (int(rows[0]["window_first_span"]), int(rows[0]["window_last_span"]))
    return spans, window_bounds_m(r.support_x_m, spans)


def _pass_time_s(r, p: int, x_m: float) -> Optional[float]:
    """Time at which pantograph ``p``'s head passes position ``x_m`` [s], None if it never does.

    head_x_m is the position at the middle of each sample interval, time_s its end.
    """
    hx = np.asarray(r.head_x_m[0, p], float)
    on = np.isfinite(hx)
    if not on.any() or not (hx[on].min() <= x_m <= hx[on].max()):
        return None
    tm = np.asarray(r.time_s, float) - 0.5 / float(r.sample_rate_hz)
    return float(np.interp(x_m, hx[on], tm[on]))


def contact_force_data(result, variant: int = 0, window=None, lowpass_hz=None) -> ContactForceData:
    """The contact-force curves and statistics of one variant, as drawn in ``contact_force.png``.

    window: (first, last) analysed spans, 1-based; None = the case's evaluation.analysis_spans.
    lowpass_hz: the cut-off [Hz]; None = the case's evaluation.lowpass_hz. The filtered force is
    computed by :func:`warpcat.analysis.evaluate.filter_on_line` with the cut-off and order that
    :func:`warpcat.evaluate` reports for the same run, so it is the force of the statistics.
    """
    from warpcat.analysis import load_criteria
    from warpcat.analysis.evaluate import filter_on_line

    r = _one_variant(result, variant)
    _check_ok(r)
    rows = _evaluated(r, window, lowpass_hz)
    spans, wx = _window(r, rows)
    fc, order = float(rows[0]["lowpass_hz"]), int(rows[0]["filter_order"])
    fs = float(r.sample_rate_hz)
    traces = []
    for p, row in enumerate(rows):
        hx = np.asarray(r.head_x_m[0, p], float)
        f = np.asarray(r.contact_force_N[0, p], float)
        on = np.isfinite(hx)
        with np.errstate(invalid="ignore"):
            win = (hx >= wx[0]) & (hx <= wx[1])
        filt = filter_on_line(f, hx, fs, fc, order, needed=win)
        fw = np.asarray(r.contact_force_wire_N[0, p], float)
        wires = [filter_on_line(fw[k], hx, fs, fc, order, needed=win)[on]
                 for k in range(fw.shape[0])] if fw.shape[0] > 1 else []
        traces.append(PantographForce(pantograph=p, x_m=hx[on], raw_N=f[on], filtered_N=filt[on],
                                      in_window=win[on], stats=row,
                                      wires_filtered_N=np.reshape(wires, (len(wires), int(on.sum())))))
    crit = load_criteria()
    return ContactForceData(
        case_name=r.cases[0].name, speed_kmh=float(r.speed_kmh[0]), window_spans=spans, window_x_m=wx,
        lowpass_hz=fc, filter_order=order, support_x_m=np.asarray(r.support_x_m, float),
        limit_max_N=float(crit["max_stat_force_N"]), limit_min_N=float(crit["min_stat_force_N"]),
        pantographs=traces,
    )


def default_support(support_x_m, window_x_m) -> int:
    """Index of the support nearest the middle of the window (the first of two equally near)."""
    sx = np.asarray(support_x_m, float)
    return int(np.argmin(np.abs(sx - 0.5 * (window_x_m[0] + window_x_m[1]))))


def _check_support(support, n_supports: int) -> int:
    """``support`` as an int, or :class:`InputError` (field ``support``) unless it is one of the line's."""
    allowed = f"an integer 0 .. {n_supports - 1} (the line's {n_supports} supports, numbered from 0)"
    if isinstance(support, (bool, np.bool_)):
        raise InputError("<api>", "support", support, allowed)
    try:
        ok = int(support) == support and 0 <= int(support) < n_supports
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise InputError("<api>", "support", support, allowed)
    return int(support)


def uplift_data(result, variant: int = 0, support=None, window=None) -> UpliftData:
    """The uplift at one support against time, as drawn in ``uplift.png``.

    support: index from 0; None = the support nearest the middle of the analysis window
    (``window``, or the case's evaluation.analysis_spans).
    """
    from warpcat.analysis.window import validate_spans, window_bounds_m

    r = _one_variant(result, variant)
    _check_ok(r)
    sx = np.asarray(r.support_x_m, float)
    spans = window if window is not None else r.cases[0].evaluation.analysis_spans
    try:
        spans = validate_spans(spans, sx.size - 1)
    except ValueError as exc:
        raise InputError("<api>", "window", spans, str(exc)) from None
    wx = window_bounds_m(sx, spans)
    s = default_support(sx, wx) if support is None else _check_support(support, sx.size)
    u = 1e3 * np.asarray(r.uplift_m[0, s], float)
    k = int(np.nanargmax(u))
    return UpliftData(
        case_name=r.cases[0].name, speed_kmh=float(r.speed_kmh[0]), support=s, support_x_m=float(sx[s]),
        in_window=bool(wx[0] <= sx[s] <= wx[1]), time_s=np.asarray(r.time_s, float), uplift_mm=u,
        pass_time_s=[_pass_time_s(r, p, float(sx[s])) for p in range(r.head_x_m.shape[1])],
        max_uplift_mm=float(u[k]), max_time_s=float(r.time_s[k]),
    )


def head_trajectory_data(result, variant: int = 0, window=None) -> HeadTrajectoryData:
    """Head height relative to its static height against position, as drawn in ``head_trajectory.png``.

    The relative height is the head stage's displacement from its static position
    (``result.stage_z_m[:, :, 0]`` = ``head_z_m`` minus the static head height).
    """
    r = _one_variant(result, variant)
    _check_ok(r)
    rows = _evaluated(r, window, None)
    spans, wx = _window(r, rows)
    heads = []
    for p, row in enumerate(rows):
        hx = np.asarray(r.head_x_m[0, p], float)
        on = np.isfinite(hx)
        dz = 1e3 * np.asarray(r.stage_z_m[0, p, 0], float)[on]
        x = hx[on]
        win = (x >= wx[0]) & (x <= wx[1])
        heads.append(PantographHead(pantograph=p, x_m=x, dz_mm=dz, in_window=win,
                                    range_mm=float(row["vertical_range_mm"]),
                                    min_mm=float(dz[win].min()), max_mm=float(dz[win].max())))
    return HeadTrajectoryData(case_name=r.cases[0].name, speed_kmh=float(r.speed_kmh[0]), window_spans=spans,
                              window_x_m=wx, support_x_m=np.asarray(r.support_x_m, float), pantographs=heads)


def static_heights_data(result, variant: int = 0) -> StaticHeightsData:
    """The static heights of one variant's wires, from its statics, as drawn in ``static_heights.png``
    (:func:`warpcat.static_heights.heights_data`)."""
    r = _one_variant(result, variant)
    return heights_data(r.cases[0], r.statics[0], r.support_x_m)


# ------------------------------------------------------------------ figures


def _figure():
    fig, ax = new_figure()
    return fig, ax


def _label(p: int, n: int) -> str:
    if n == 1:
        return "pantograph"
    return f"pantograph {p}" + (" (front)" if p == 0 else "")


def _supports(ax, support_x_m) -> None:
    """Light vertical ticks at the supports, along the bottom of the axes."""
    tr = ax.get_xaxis_transform()
    for i, x in enumerate(support_x_m):
        ax.axvline(x, color="0.75", lw=0.6, zorder=0, label="supports" if i == 0 else None)
        ax.plot([x, x], [0.0, 0.035], transform=tr, color="0.45", lw=1.2, zorder=1, clip_on=False)


def _window_span(ax, window_x_m, spans) -> None:
    a, b = spans
    ax.axvspan(*window_x_m, color="0.92", zorder=-1,
               label=f"analysis window (span{'s' if a != b else ''} {a}{f'..{b}' if a != b else ''})")


def contact_force_figure(data: ContactForceData):
    """The Figure of ``contact_force.png`` (matplotlib Figure on an Agg canvas)."""
    fig, ax = _figure()
    n = len(data.pantographs)
    _window_span(ax, data.window_x_m, data.window_spans)
    _supports(ax, data.support_x_m)
    x0, x1 = data.window_x_m
    notes = []
    for tr in data.pantographs:
        c = PANTOGRAPH_COLOURS[tr.pantograph % len(PANTOGRAPH_COLOURS)]
        lab = _label(tr.pantograph, n)
        ax.plot(tr.x_m, tr.raw_N, color=c, lw=0.4, alpha=0.35, label=f"{lab}: raw")
        ax.plot(tr.x_m, tr.filtered_N, color=c, lw=1.3, label=f"{lab}: {data.lowpass_hz:g} Hz low pass",
                gid=f"filtered-{tr.pantograph}")
        wires = () if tr.wires_filtered_N is None else tr.wires_filtered_N
        for k, fk in enumerate(wires):  # several contact wires: each wire's part, thin, under the total
            ax.plot(tr.x_m, fk, color=WIRE_COLOURS[k % len(WIRE_COLOURS)], lw=0.7,
                    ls=PANTOGRAPH_STYLES[tr.pantograph % len(PANTOGRAPH_STYLES)], alpha=0.9, zorder=1.5,
                    label=f"{lab + ': ' if n > 1 else ''}wire {k}", gid=f"wire-{tr.pantograph}-{k}")
        st = tr.stats
        ax.hlines(st["mean_N"], x0, x1, colors=c, linestyles="-", lw=1.0, label=f"{lab}: Fm = {st['mean_N']:.1f} N")
        ax.hlines([st["stat_max_N"], st["stat_min_N"]], x0, x1, colors=c, linestyles="--", lw=1.0,
                  label=f"{lab}: Fm ± 3σ = {st['stat_max_N']:.1f} / {st['stat_min_N']:.1f} N")
        notes.append(f"{lab}: Fm {st['mean_N']:.1f} N, σ {st['std_N']:.1f} N, "
                     f"max {st['actual_max_N']:.1f} N, min {st['actual_min_N']:.1f} N")
    ax.axhline(data.limit_max_N, color="tab:red", ls=":", lw=1.2, label=f"EN 50367: Fm + 3σ < {data.limit_max_N:g} N")
    ax.axhline(data.limit_min_N, color="tab:red", ls="-.", lw=1.0, label=f"EN 50367: Fm − 3σ > {data.limit_min_N:g} N")
    xs = np.concatenate([t.x_m for t in data.pantographs]) if data.pantographs else np.array([0.0, 1.0])
    ax.set_xlim(float(np.nanmin(xs)), float(np.nanmax(xs)))
    # the y range covers the limits, the filtered force and the raw force in the window; raw peaks
    # outside the window (the run-in and run-out of the line) may be clipped
    ys = [data.limit_max_N, data.limit_min_N]
    for t in data.pantographs:
        ys += [np.nanmin(t.filtered_N), np.nanmax(t.filtered_N)]
        if t.in_window.any():
            ys += [t.raw_N[t.in_window].min(), t.raw_N[t.in_window].max()]
    lo, hi = float(np.nanmin(ys)), float(np.nanmax(ys))
    ax.set_ylim(lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo))
    ax.set_xlabel("position x [m]")
    ax.set_ylabel("contact force [N]")
    ax.set_title(f"{data.case_name}, {data.speed_kmh:g} km/h: contact force\n" + "\n".join(notes), fontsize=10)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
    return fig


def uplift_figure(data: UpliftData):
    """The Figure of ``uplift.png``."""
    fig, ax = _figure()
    ax.plot(data.time_s, data.uplift_mm, color="tab:blue", lw=1.2, label="contact-wire uplift", gid="uplift")
    ax.axhline(0.0, color="0.6", lw=0.6, zorder=0)
    n = len(data.pass_time_s)
    for p, t in enumerate(data.pass_time_s):
        if t is None:
            continue
        ax.axvline(t, color=PANTOGRAPH_COLOURS[p % len(PANTOGRAPH_COLOURS)], ls="--", lw=1.0,
                   label=f"{_label(p, n)} passes, t = {t:.3f} s")
    ax.plot([data.max_time_s], [data.max_uplift_mm], "v", color="tab:red", ms=6,
            label=f"max uplift {data.max_uplift_mm:.1f} mm")
    ax.annotate(f"max {data.max_uplift_mm:.1f} mm\nt = {data.max_time_s:.3f} s",
                xy=(data.max_time_s, data.max_uplift_mm), xytext=(12, -4), textcoords="offset points",
                fontsize=8, color="tab:red", va="top")
    ax.set_xlim(float(data.time_s[0]), float(data.time_s[-1]))
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("uplift [mm]")
    where = "in the analysis window" if data.in_window else "outside the analysis window"
    ax.set_title(f"{data.case_name}, {data.speed_kmh:g} km/h: uplift of the contact wire at support "
                 f"{data.support} (x = {data.support_x_m:g} m, {where})", fontsize=10)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
    return fig


def head_trajectory_figure(data: HeadTrajectoryData):
    """The Figure of ``head_trajectory.png``."""
    fig, ax = _figure()
    n = len(data.pantographs)
    _window_span(ax, data.window_x_m, data.window_spans)
    _supports(ax, data.support_x_m)
    x0, x1 = data.window_x_m
    notes = []
    for k, h in enumerate(data.pantographs):
        c = PANTOGRAPH_COLOURS[h.pantograph % len(PANTOGRAPH_COLOURS)]
        lab = _label(h.pantograph, n)
        ax.plot(h.x_m, h.dz_mm, color=c, lw=1.1, label=f"{lab}: head height", gid=f"head-{h.pantograph}")
        ax.hlines([h.min_mm, h.max_mm], x0, x1, colors=c, linestyles=":", lw=0.9)
        xa = x1 - (0.04 + 0.06 * k) * (x1 - x0)
        ax.annotate("", xy=(xa, h.max_mm), xytext=(xa, h.min_mm),
                    arrowprops=dict(arrowstyle="<->", color=c, lw=1.0, shrinkA=0, shrinkB=0))
        ax.annotate(f"Δz = {h.range_mm:.1f} mm", xy=(xa, h.max_mm), xytext=(-4, 2),
                    textcoords="offset points", ha="right", va="bottom", fontsize=8, color=c,
                    bbox=dict(fc="white", ec="none", alpha=0.8, pad=1.0))
        notes.append(f"{lab}: Δz = {h.range_mm:.1f} mm")
    ax.axhline(0.0, color="0.6", lw=0.6, zorder=0)
    xs = np.concatenate([h.x_m for h in data.pantographs]) if data.pantographs else np.array([0.0, 1.0])
    ax.set_xlim(float(np.nanmin(xs)), float(np.nanmax(xs)))
    ax.set_xlabel("position x [m]")
    ax.set_ylabel("head height − static height [mm]")
    ax.set_title(f"{data.case_name}, {data.speed_kmh:g} km/h: pantograph head trajectory\n"
                 f"vertical range over the window: " + ", ".join(notes), fontsize=10)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
    return fig


def _save_png(fig, path: Path) -> Path:
    """Write ``fig`` as PNG atomically (:mod:`warpcat.io.atomic`)."""
    from warpcat.io.atomic import atomic_write_with

    atomic_write_with(path, lambda tmp: fig.savefig(tmp, format="png", dpi=DPI,
                                                     metadata={"Software": "warpcat (matplotlib)"}))
    return path


def plot_result(result, out_dir, variant: int = 0, window=None, lowpass_hz=None, support=None,
                overwrite: bool = True) -> list[Path]:
    """Write ``contact_force.png``, ``uplift.png`` and ``head_trajectory.png`` of one variant, and for a
    line of several contact wires ``static_heights.png``.

    Parameters
    ----------
    result : a :class:`warpcat.result.Result` (from :func:`warpcat.simulate`)
    out_dir : directory, created if missing, written as a whole (:class:`warpcat.io.outdir.ResultDir`:
        one holding other files than the PNGs of :data:`OWN_FILE_NAMES` is refused)
    overwrite : replace the plots in ``out_dir`` (False: refuse a directory that holds them)
    variant : which variant of the batch [-]
    window : (first, last) analysed spans, 1-based; None = the case's evaluation.analysis_spans
    lowpass_hz : low-pass cut-off [Hz]; None = the case's evaluation.lowpass_hz
    support : support of the uplift plot, from 0; None = the one nearest the window's middle

    Returns
    -------
    list of the written paths (in the order of :data:`FILE_NAMES`, then :data:`WIRE_FILE_NAMES`)

    Raises
    ------
    InputError : variant, support or window out of range; SimulationError : the variant failed
    """
    out = _result_dir(out_dir, overwrite)
    figs = result_figures(result, variant, window, lowpass_hz, support)
    return out.write(lambda tmp: save_figures(figs, tmp))


def result_figures(result, variant: int = 0, window=None, lowpass_hz=None, support=None) -> list[tuple[str, object]]:
    """The figures of one variant, ``[(file name, matplotlib Figure)]`` in the order of :data:`FILE_NAMES`,
    then (a result of several contact wires) :data:`WIRE_FILE_NAMES`; the parameters and errors as in
    :func:`plot_result` (nothing is written)."""
    cf = contact_force_data(result, variant, window, lowpass_hz)  # validates variant, window, status
    up = uplift_data(result, variant, support, window)
    hd = head_trajectory_data(result, variant, window)
    figs = list(zip(FILE_NAMES, (contact_force_figure(cf), uplift_figure(up), head_trajectory_figure(hd))))
    if result.n_contact_wires > 1:
        figs.append((WIRE_FILE_NAMES[0], static_heights_figure(static_heights_data(result, variant))))
    return figs


def save_figures(figures, directory) -> list[Path]:
    """Write ``figures`` (of :func:`result_figures`) as PNG files in ``directory``; returns their paths."""
    return [_save_png(fig, Path(directory) / name) for name, fig in figures]


def _result_dir(out_dir, overwrite: bool):
    """The plots' directory (a :class:`warpcat.io.outdir.ResultDir`), or ``out_dir`` if it is one."""
    from warpcat.io.outdir import ResultDir

    if isinstance(out_dir, ResultDir):
        return out_dir
    return ResultDir(out_dir, overwrite, OWN_FILE_NAMES, what="warpcat plot")


def plot_case(case_or_name, speed_kmh, out_dir, device: str = "cpu", solver: str = "explicit",
              element_length_m=None, support=None, window=None, lowpass_hz=None, progress=None,
              overwrite: bool = True) -> list[Path]:
    """Simulate one case (a Case, a shipped name or a TOML path) and write its plots (:func:`plot_result`).

    speed_kmh : [km/h], None = the case's scenario.speed_kmh; element_length_m : optional override
    of scenario.element_length_m [m]; progress : callback(done, total) of :func:`warpcat.simulate`;
    the other parameters as in :func:`plot_result`. The support index and ``out_dir`` (a path or a
    :class:`warpcat.io.outdir.ResultDir`) are checked before the run.
    """
    import warpcat

    case = case_or_name if isinstance(case_or_name, warpcat.Case) else warpcat.load_case(case_or_name)
    if element_length_m is not None:
        case = case.with_overrides({"scenario.element_length_m": element_length_m})
    if support is not None:
        _check_support(support, case.catenary.spans + 1)
    out = _result_dir(out_dir, overwrite)
    speed = case.scenario.speed_kmh if speed_kmh is None else speed_kmh
    res = warpcat.simulate(case, speed, device=device, solver=solver, progress=progress)
    return plot_result(res, out, window=window, lowpass_hz=lowpass_hz, support=support)
