"""The figures of a report, as matplotlib Figures (Agg canvas, no display), shared with the
notebooks: :func:`heatmaps_figure`, :func:`design_space_figure`, :func:`statistics_figure`,
:func:`src_figure`, :func:`sobol_figure`, :func:`pass_rates_figure` and, for sweeps with replicates,
:func:`pass_probability_figure` and :func:`replicate_fan_figure`. The limit contours are the zero levels of the margins
of :func:`warpcat.analysis.criteria.criteria_margins`.
"""
from __future__ import annotations

import itertools
import math
from typing import Optional

import numpy as np
import pandas as pd

from warpcat.analysis.criteria import CRITERIA, criteria_limits, criteria_margins
from warpcat.report.data import SweepData, _with_ratio, criteria_flags, plane, wave_speed_ratio

__all__ = ["heatmaps_figure", "design_space_figure", "statistics_figure", "src_figure", "sobol_figure",
           "pass_rates_figure",
           "pass_probability_figure", "replicate_fan_figure", "PLANE_STATISTICS", "FAN_STATISTICS", "FEASIBLE_KEYS",
           "DPI"]

DPI = 110

#: the statistics of the heat maps: (column, label); "std_ratio" is std_N / mean_N
PLANE_STATISTICS = (
    ("mean_N", "Fm [N]"),
    ("std_N", "σ [N]"),
    ("std_ratio", "σ / Fm [-]"),
    ("stat_max_N", "Fm + 3σ [N]"),
    ("stat_min_N", "Fm − 3σ [N]"),
    ("max_uplift_mm", "uplift [mm]"),
)
#: the criteria whose limit contours bound the feasible region of the planes
FEASIBLE_KEYS = ("std", "stat_max", "stat_min", "uplift")
_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:cyan")
_VC_LEVELS = (0.5, 0.6, 0.7, 0.8, 0.9, 0.95)


def _figure(w: float, h: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _short(path: str) -> str:
    """A readable axis label of a dotted path: ``catenary.contact_wire.tension_N`` -> ``contact_wire.tension_N``."""
    parts = path.split(".")
    return ".".join(parts[-2:]) if len(parts) > 2 else path


def _can_contour(Z: np.ndarray) -> bool:
    return Z.shape[0] >= 2 and Z.shape[1] >= 2 and np.isfinite(Z).sum() >= 4


def _limit_contour(ax, xs, ys, G, label, color="tab:red", ls="-", lw=1.8):
    """Draw the zero level of the margin G (positive = met); True if something was drawn."""
    if not _can_contour(G) or not (np.nanmin(G) < 0 < np.nanmax(G)):
        return False
    cs = ax.contour(xs, ys, G, levels=[0.0], colors=[color], linestyles=[ls], linewidths=lw)
    ax.plot([], [], color=color, ls=ls, lw=lw, label=label)
    return bool(cs.allsegs and any(len(s) for s in cs.allsegs[0]))


def _feasible(ax, xs, ys, G, filled=False):
    """Shade where G >= 0 (G: the smallest normalised margin of the feasible-region criteria)."""
    if not _can_contour(G) or not np.nanmax(G) >= 0:
        return
    top = max(float(np.nanmax(G)), 0.0) + 1.0
    if filled:
        ax.contourf(xs, ys, G, levels=[0.0, top], colors=["tab:green"], alpha=0.22)
        ax.fill_between([], [], color="tab:green", alpha=0.22, label="feasible (all four limits met)")
    else:
        cs = ax.contourf(xs, ys, G, levels=[0.0, top], colors="none", hatches=["///"])
        try:
            cs.set_edgecolor("0.25")
        except AttributeError:  # pragma: no cover (old matplotlib)
            pass
        cs.set_linewidth(0.0)


def _vc_lines(ax, xs, ys, R):
    """Dotted contour lines of v/c over the plane (only where it varies)."""
    if R is None or not _can_contour(R) or not np.nanmax(R) - np.nanmin(R) > 1e-3:
        return
    levels = [lv for lv in _VC_LEVELS if np.nanmin(R) < lv < np.nanmax(R)]
    if not levels:
        step = (np.nanmax(R) - np.nanmin(R)) / 3
        levels = [round(float(np.nanmin(R) + k * step), 3) for k in (1, 2)]
    cs = ax.contour(xs, ys, R, levels=levels, colors=["0.15"], linestyles=[":"], linewidths=1.0)
    ax.clabel(cs, fmt=lambda v: f"v/c={v:g}", fontsize=6, inline=True)


def _margins_plane(rows, x, y, lim):
    """{criterion key: (label, margin plane)} of the feasible-region criteria and G, the smallest
    normalised margin (for the feasible region); margins of :func:`criteria_margins`."""
    scale = {"std": 10.0, "stat_max": 10.0, "stat_min": 10.0, "uplift": 10.0}
    planes, norm = {}, []
    margins = criteria_margins(rows, lim)
    for c in CRITERIA:
        if c.key not in FEASIBLE_KEYS or c.key not in margins:
            continue
        xs, ys, M = plane(rows.assign(__m=margins[c.key]), x, y, "__m")
        planes[c.key] = (c.text(lim), M)
        norm.append(M / scale[c.key])
    G = np.nanmin(np.stack(norm), axis=0) if norm else None
    if G is not None:
        G = np.where(np.all(np.isfinite(np.stack(norm)), axis=0), G, np.nan)
    return planes, G


def _slice_title(sd, key: dict) -> str:
    parts = [f"{_short(k)} = {v:g}" if isinstance(v, (int, float, np.number)) else f"{_short(k)} = {v}"
             for k, v in key.items() if k != "pantograph"]
    if "pantograph" in key and len(sd.pantographs) > 1:
        parts.append(f"pantograph {key['pantograph']}" + (" (front)" if key["pantograph"] == 0 else ""))
    return ", ".join(parts)


def heatmaps_figure(rows: pd.DataFrame, x: str, y: str, sd: Optional[SweepData] = None, title: str = "",
                    statistics=PLANE_STATISTICS, lim: Optional[dict] = None, annotate: bool = True):
    """Heat maps of the statistics over the plane (x, y) of ``rows`` (one pantograph, the other axes fixed).

    Each panel: the statistic (pcolormesh, the cell centres are the grid points, values written in the
    cells of grids up to 10 x 10), its limit contour (red; sigma/Fm and sigma: sigma = 0.3 Fm, Fm+3 sigma:
    350 N, Fm-3 sigma: 0 N, uplift: 120 mm), the feasible region where all four are met (hatched) and
    the wave-speed ratio v/c (dotted, labelled) where it varies over the plane.
    """
    lim = criteria_limits() if lim is None else lim
    rows = _with_ratio(rows[rows["status"] == "ok"])
    stats = [(c, lab) for c, lab in statistics if c in rows.columns]
    ncol = 3 if len(stats) > 4 else max(1, len(stats))
    nrow = max(1, math.ceil(len(stats) / ncol))
    fig = _figure(4.6 * ncol, 3.7 * nrow + 0.5)
    planes, G = _margins_plane(rows, x, y, lim)
    R = None
    if sd is not None:
        r = wave_speed_ratio(sd, rows)
        if r is not None:
            R = plane(rows.assign(__vc=r), x, y, "__vc")[2]
    limit_of = {"std_N": "std", "std_ratio": "std", "stat_max_N": "stat_max", "stat_min_N": "stat_min",
                "max_uplift_mm": "uplift"}
    cmaps = {"stat_min_N": "viridis"}
    for k, (col, label) in enumerate(stats):
        ax = fig.add_subplot(nrow, ncol, k + 1)
        xs, ys, Z = plane(rows, x, y, col)
        mesh = ax.pcolormesh(xs, ys, np.ma.masked_invalid(Z), shading="nearest",
                             cmap=cmaps.get(col, "viridis_r" if col != "mean_N" else "cividis"))
        fig.colorbar(mesh, ax=ax, label=label, shrink=0.9)
        if annotate and Z.shape[0] <= 10 and Z.shape[1] <= 10:
            for i, j in itertools.product(range(Z.shape[0]), range(Z.shape[1])):
                if np.isfinite(Z[i, j]):
                    ax.text(xs[j], ys[i], f"{Z[i, j]:.3g}", ha="center", va="center", fontsize=6, color="white",
                            bbox=dict(boxstyle="round,pad=0.1", fc="black", ec="none", alpha=0.35))
        key = limit_of.get(col)
        if key in planes:
            _limit_contour(ax, xs, ys, planes[key][1], planes[key][0])
        if G is not None:
            _feasible(ax, xs, ys, G)
        _vc_lines(ax, xs, ys, R)
        ax.set_xlabel(_short(x))
        ax.set_ylabel(_short(y))
        ax.set_title(label, fontsize=10)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper right", fontsize=6, framealpha=0.8)
    fig.suptitle((title + "\n" if title else "") + "hatched: all four limits met "
                 f"(σ < {lim['std_fraction']:g}·Fm, Fm+3σ < {lim['stat_max_N']:g} N, "
                 f"Fm−3σ > {lim['stat_min_N']:g} N, uplift ≤ {lim['uplift_mm']:g} mm); "
                 "dotted: v/c of the contact wire", fontsize=9)
    return fig


def design_space_figure(rows: pd.DataFrame, x: str, y: str, sd: Optional[SweepData] = None, title: str = "",
                        lim: Optional[dict] = None):
    """The four limit contours on one plane, the feasible region filled, the grid points marked by
    whether every criterion (``all``) is met there, v/c dotted."""
    lim = criteria_limits() if lim is None else lim
    rows = rows[rows["status"] == "ok"]
    fig = _figure(8.0, 5.2)
    ax = fig.add_subplot()
    planes, G = _margins_plane(rows, x, y, lim)
    xs, ys, _ = plane(rows.assign(__one=1.0), x, y, "__one")
    if G is not None:
        _feasible(ax, xs, ys, G, filled=True)
    styles = {"std": ("tab:purple", "-"), "stat_max": ("tab:red", "-"), "stat_min": ("tab:blue", "--"),
              "uplift": ("tab:orange", "-.")}
    for key, (label, M) in planes.items():
        c, ls = styles[key]
        _limit_contour(ax, xs, ys, M, label, color=c, ls=ls)
    flags = criteria_flags(rows, lim)
    if "all" in flags:
        pts = rows.assign(__all=flags["all"].astype("float"))
        _, _, A = plane(pts, x, y, "__all")
        X, Y = np.meshgrid(xs, ys)
        good, bad = A >= 0.5, A < 0.5
        ax.plot(X[good], Y[good], "o", color="tab:green", ms=6, label="all criteria met")
        ax.plot(X[bad], Y[bad], "x", color="0.3", ms=6, label="a criterion missed")
    if sd is not None:
        r = wave_speed_ratio(sd, rows)
        if r is not None:
            _vc_lines(ax, xs, ys, plane(rows.assign(__vc=r), x, y, "__vc")[2])
    ax.set_xlim(xs.min() - 0.02 * np.ptp(xs), xs.max() + 0.02 * np.ptp(xs))
    ax.set_ylim(ys.min() - 0.02 * np.ptp(ys), ys.max() + 0.02 * np.ptp(ys))
    ax.set_xlabel(_short(x))
    ax.set_ylabel(_short(y))
    ax.set_title((title + "\n" if title else "") + "design space: limit contours, feasible region (green), "
                 "v/c dotted", fontsize=10)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
    return fig


def statistics_figure(rows: pd.DataFrame, x: str, title: str = "", lim: Optional[dict] = None):
    """Fm, Fm+-3 sigma, actual max/min; sigma and 0.3 Fm; the uplift against one axis, per pantograph
    (the colour), with the limits (red) and the target Fm of EN 50367 when the axis is the speed."""
    from matplotlib.lines import Line2D

    from warpcat.analysis import target_mean_force_N

    lim = criteria_limits() if lim is None else lim
    rows = rows[rows["status"] == "ok"].sort_values(x)
    fig = _figure(14.0, 4.4)
    axs = [fig.add_subplot(1, 3, k + 1) for k in range(3)]
    pans = sorted(int(p) for p in rows["pantograph"].unique())
    quantities = (("mean_N", "-", "o", "Fm"), ("stat_max_N", "--", "^", "Fm + 3σ"),
                  ("stat_min_N", "--", "v", "Fm − 3σ"),
                  ("actual_max_N", ":", "", "actual max / min"), ("actual_min_N", ":", "", None))
    for p in pans:
        r = rows[rows["pantograph"] == p].groupby(x, as_index=False).mean(numeric_only=True)
        c = _COLOURS[p % len(_COLOURS)]
        v = r[x].to_numpy(float)
        for col, ls, mk, _lab in quantities:
            if col in r:
                axs[0].plot(v, r[col], ls=ls, marker=mk or None, ms=4, color=c)
        if "std_N" in r:
            axs[1].plot(v, r["std_N"], "-", marker="o", ms=4, color=c)
            if "mean_N" in r:
                axs[1].plot(v, lim["std_fraction"] * r["mean_N"], "--", color=c, alpha=0.7)
        if "max_uplift_mm" in r:
            axs[2].plot(v, r["max_uplift_mm"], "-", marker="o", ms=4, color=c)
    axs[0].axhline(lim["stat_max_N"], color="tab:red", ls=":")
    axs[0].axhline(lim["stat_min_N"], color="tab:red", ls="-.")
    axs[2].axhline(lim["uplift_mm"], color="tab:red", ls=":")
    speed_axis = x in ("scenario.speed_kmh", "speed_kmh")
    if speed_axis:
        vv = np.linspace(rows[x].min(), rows[x].max(), 50)
        axs[0].plot(vv, target_mean_force_N(vv), color="0.4", lw=0.8)
    pan_handles = ([Line2D([], [], color=_COLOURS[p % len(_COLOURS)], lw=2,
                           label=f"pantograph {p}" + (" (front)" if p == 0 else "")) for p in pans]
                   if len(pans) > 1 else [])
    h0 = [Line2D([], [], color="0.2", ls=ls, marker=mk or None, ms=4, label=lab)
          for _c, ls, mk, lab in quantities if lab]
    h0 += [Line2D([], [], color="tab:red", ls=":", label=f"Fm + 3σ < {lim['stat_max_N']:g} N"),
           Line2D([], [], color="tab:red", ls="-.", label=f"Fm − 3σ > {lim['stat_min_N']:g} N")]
    if speed_axis:
        h0.append(Line2D([], [], color="0.4", lw=0.8, label="target Fm (EN 50367)"))
    h1 = [Line2D([], [], color="0.2", marker="o", ms=4, label="σ"),
          Line2D([], [], color="0.2", ls="--", alpha=0.7, label=f"limit {lim['std_fraction']:g}·Fm")]
    h2 = [Line2D([], [], color="0.2", marker="o", ms=4, label="max uplift"),
          Line2D([], [], color="tab:red", ls=":", label=f"limit {lim['uplift_mm']:g} mm")]
    for ax, yl, hs in zip(axs, ("contact force [N]", "σ [N]", "uplift [mm]"), (h0, h1, h2)):
        ax.set_xlabel(_short(x))
        ax.set_ylabel(yl)
        ax.legend(handles=hs + pan_handles, fontsize=6, loc="best", framealpha=0.85)
    fig.suptitle(title or f"statistics against {_short(x)}", fontsize=10)
    return fig


def src_figure(results: dict, title: str = ""):
    """Bars of standardised regression coefficients with their bootstrap intervals.

    results: {panel title: DataFrame of :func:`standardised_regression`} or
    {panel title: {series label: DataFrame}} (e.g. one series per pantograph).
    """
    n = len(results)
    fig = _figure(5.4 * max(n, 1), 0.9 + 0.45 * max(len(next(iter(_series(results.values()))).index), 3))
    for k, (name, res) in enumerate(results.items()):
        ax = fig.add_subplot(1, max(n, 1), k + 1)
        series = res if isinstance(res, dict) else {"": res}
        m = len(series)
        h = 0.8 / m
        for s, (lab, df) in enumerate(series.items()):
            pos = np.arange(len(df)) + (s - (m - 1) / 2) * h
            err = np.vstack([df["src"] - df["lo"], df["hi"] - df["src"]]).clip(min=0)
            r2 = df.attrs.get("r2", np.nan)
            ax.barh(pos, df["src"], height=h * 0.9, xerr=err, capsize=2, color=_COLOURS[s % len(_COLOURS)],
                    label=(f"{lab}: " if lab else "") + f"R² = {r2:.2f}, n = {df.attrs.get('n', '?')}")
        first = next(iter(series.values()))
        ax.set_yticks(np.arange(len(first)), [_short(i) for i in first.index], fontsize=8)
        ax.invert_yaxis()
        ax.axvline(0.0, color="0.3", lw=0.8)
        ax.set_xlabel(f"SRC [-] ({100 * first.attrs.get('level', 0.95):.0f} % bootstrap CI)")
        ax.set_title(name, fontsize=10)
        ax.legend(fontsize=7, loc="lower right")
    fig.suptitle(title or "standardised regression coefficients (OLS on z-scores)", fontsize=10)
    return fig


def sobol_figure(indices: pd.DataFrame, title: str = "", labels: Optional[dict] = None):
    """Bars of the first-order (S1) and total (ST) Sobol' indices with their bootstrap intervals, one
    panel per statistic.

    indices: rows of :func:`warpcat.analysis.sobol_indices` of one slice (one pantograph and grid
    point): columns ``parameter``, ``statistic``, ``S1``, ``S1_conf``, ``ST``, ``ST_conf``;
    labels: statistic -> panel title (default: the column name). The error bars are the intervals'
    half-widths (``attrs["conf_level"]``, default 95 %).
    """
    stats = list(dict.fromkeys(indices["statistic"]))
    params = list(dict.fromkeys(indices["parameter"]))
    ncol = min(3, max(len(stats), 1))
    nrow = max(1, math.ceil(len(stats) / ncol))
    fig = _figure(4.6 * ncol, 0.8 + nrow * (0.7 + 0.42 * max(len(params), 2)))
    level = indices.attrs.get("conf_level", 0.95)
    h = 0.38
    for k, stat in enumerate(stats):
        ax = fig.add_subplot(nrow, ncol, k + 1)
        df = indices[indices["statistic"] == stat].set_index("parameter").reindex(params)
        y = np.arange(len(params))
        for s, (col, lab) in enumerate((("S1", "first order S1"), ("ST", "total ST"))):
            ax.barh(y + (s - 0.5) * h, df[col].fillna(0.0), height=h * 0.9, color=_COLOURS[s],
                    xerr=df[f"{col}_conf"].fillna(0.0), capsize=2, label=lab)
        ax.set_yticks(y, [_short(p) for p in params], fontsize=8)
        ax.invert_yaxis()
        ax.axvline(0.0, color="0.3", lw=0.8)
        ax.set_xlim(-0.2, 1.2)  # the indices lie in [0, 1]; estimates (and intervals) beyond are noise of a small N
        ax.set_xlabel(f"Sobol' index [-] ({100 * level:.0f} % bootstrap CI)", fontsize=8)
        ax.set_title((labels or {}).get(stat, stat), fontsize=9)
        if k == 0:
            ax.legend(fontsize=7, loc="lower right")
    fig.suptitle(title or "Sobol' indices (Saltelli's scheme, SALib)", fontsize=10)
    return fig


def _series(values):
    for v in values:
        yield from (v.values() if isinstance(v, dict) else [v])


def pass_rates_figure(rates: pd.DataFrame, title: str = ""):
    """Horizontal bars of the pass rates of :func:`pass_rates` (one bar per pantograph when several)."""
    fig = _figure(8.0, 0.8 + 0.42 * len(rates))
    ax = fig.add_subplot()
    cols = [c for c in rates.columns if c.startswith("pantograph ")] or ["pass rate [%]"]
    h = 0.8 / len(cols)
    y = np.arange(len(rates))
    for s, c in enumerate(cols):
        pos = y + (s - (len(cols) - 1) / 2) * h
        vals = rates[c].to_numpy(float)
        ax.barh(pos, np.nan_to_num(vals), height=h * 0.9, color=_COLOURS[s % len(_COLOURS)],
                label=c.replace(" [%]", "") if len(cols) > 1 else None)
        for yy, v in zip(pos, vals):
            if np.isfinite(v):
                ax.text(min(v, 100.0) + 1.0, yy, f"{v:.0f} %", va="center", fontsize=7)
    ax.set_yticks(y, rates["criterion"], fontsize=8)
    ax.invert_yaxis()
    ax.set_xlim(0, 112)
    ax.set_xlabel("rows that meet the criterion [%]")
    ax.set_title(title or "criteria pass rates", fontsize=10)
    if len(cols) > 1:
        ax.legend(fontsize=7, loc="lower right")
    return fig



def pass_probability_figure(agg: pd.DataFrame, x: str, y: str, title: str = "", criterion: str = "all"):
    """Heat map of the pass probability of one criterion over the plane (x, y) of a table of
    :func:`warpcat.analysis.aggregate_replicates` (one pantograph, the other axes fixed): the cell
    colour is ``p_<criterion>``, the text its value and Wilson 95 % interval (grids up to 10 x 10)."""
    col = f"p_{criterion}"
    fig = _figure(7.2, 5.0)
    ax = fig.add_subplot()
    xs, ys, P = plane(agg, x, y, col)
    _, _, lo = plane(agg, x, y, f"{col}_lo")
    _, _, hi = plane(agg, x, y, f"{col}_hi")
    mesh = ax.pcolormesh(xs, ys, np.ma.masked_invalid(P), shading="nearest", cmap="RdYlGn", vmin=0.0, vmax=1.0)
    fig.colorbar(mesh, ax=ax, label=f"pass probability ({criterion}) [-]")
    if P.shape[0] <= 10 and P.shape[1] <= 10:
        for i, j in itertools.product(range(P.shape[0]), range(P.shape[1])):
            if np.isfinite(P[i, j]):
                ax.text(xs[j], ys[i], f"{P[i, j]:.2f}\n[{lo[i, j]:.2f}, {hi[i, j]:.2f}]", ha="center", va="center",
                        fontsize=7, bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.7))
    ax.set_xlabel(_short(x))
    ax.set_ylabel(_short(y))
    ax.set_title((title + "\n" if title else "") + f"probability that the line as built meets {criterion} criteria "
                 "(replicates; Wilson 95 % interval)", fontsize=9)
    return fig


#: the statistics of the fan charts of the replicates: (column, label)
FAN_STATISTICS = (("std_N", "σ [N]"), ("stat_max_N", "Fm + 3σ [N]"))


def replicate_fan_figure(agg: pd.DataFrame, x: str, group: Optional[str] = None, title: str = "",
                         lim: Optional[dict] = None, statistics=FAN_STATISTICS):
    """Fan charts of the replicates against ``x`` (e.g. the speed) from a table of
    :func:`warpcat.analysis.aggregate_replicates` (one pantograph, the axes but ``x`` and ``group``
    fixed): per statistic a panel with the mean over the replicates (line) and the band of their 5 %
    to 95 % quantiles, one line and band per value of ``group`` (None: one), with the limit (σ: 0.3 Fm of
    the mean Fm, dashed; Fm + 3σ: 350 N, red)."""
    lim = criteria_limits() if lim is None else lim
    stats = [(c, lab) for c, lab in statistics if f"{c}_mean" in agg.columns]
    fig = _figure(6.0 * max(1, len(stats)), 4.4)
    groups = [(None, agg)] if group is None else [(g, agg[agg[group] == g]) for g in sorted(agg[group].unique())]
    for k, (col, label) in enumerate(stats):
        ax = fig.add_subplot(1, max(1, len(stats)), k + 1)
        for s, (g, rows) in enumerate(groups):
            rows = rows.sort_values(x)
            c = _COLOURS[s % len(_COLOURS)]
            v = rows[x].to_numpy(float)
            name = "" if group is None else f"{_short(group)} = {g:g}"
            ax.fill_between(v, rows[f"{col}_q05"].to_numpy(float), rows[f"{col}_q95"].to_numpy(float), color=c,
                            alpha=0.2, lw=0, label=(name + ": " if name else "") + "5-95 % of the replicates")
            ax.plot(v, rows[f"{col}_mean"].to_numpy(float), "-o", ms=3.5, color=c,
                    label=(name + ": " if name else "") + "mean")
            if col == "std_N" and "mean_N_mean" in rows:
                ax.plot(v, lim["std_fraction"] * rows["mean_N_mean"].to_numpy(float), "--", color=c, alpha=0.6, lw=1)
        if col == "stat_max_N":
            ax.axhline(lim["stat_max_N"], color="tab:red", ls=":", label=f"limit {lim['stat_max_N']:g} N")
        if col == "std_N":
            ax.plot([], [], "--", color="0.4", label=f"limit {lim['std_fraction']:g}·Fm (mean Fm)")
        ax.set_xlabel(_short(x))
        ax.set_ylabel(label)
        ax.set_title(label, fontsize=10)
        ax.legend(fontsize=6, loc="best", framealpha=0.85)
    fig.suptitle(title or f"replicates against {_short(x)}: mean and 5-95 % band", fontsize=10)
    return fig
