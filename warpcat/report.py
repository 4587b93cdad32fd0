"""``warpcat report DIR --out REPORT_DIR``: the key figures of a sweep as PNG and one HTML page.

:func:`make_report` reads a sweep directory written by ``warpcat sweep`` (``manifest.json``,
``variants.parquet``, ``summary/``), decides from the design what is worth drawing and writes, each
file atomically (a temporary file in the same directory, then :func:`os.replace`):

* two or more numeric grid axes (zip groups count once, by their first axis): the plane of the first
  two, for each combination of the other axes and for each pantograph (at most :data:`MAX_SLICES`):
  ``heatmaps*.png``, heat maps of Fm, sigma, sigma/Fm, Fm+3 sigma, Fm-3 sigma and the uplift, each
  with its EN 50367 / EN 50119 limit contour (sigma = 0.3 Fm, Fm+3 sigma = 350 N, Fm-3 sigma = 0,
  uplift = 120 mm), the feasible region (all four met) hatched and the wave-speed ratio v/c of the
  contact wire as dotted lines where it varies over the plane; ``design_space*.png``, the four limit
  contours on one plane with the feasible region filled;
* one numeric grid axis: ``statistics.png``, Fm, Fm+-3 sigma, sigma and the uplift against it, with
  the limits (and the target mean force when the axis is the speed);
* random axes (``[sampling]``): ``src.png``, the standardised regression coefficients of sigma and
  Fm+3 sigma on every varied parameter with bootstrap confidence intervals
  (:func:`standardised_regression`);
* always: ``pass_rates.png``, the share of the evaluated rows that meet each criterion;
* ``index.html``: a self-contained page (the PNGs embedded as base64, no external resources) with
  the design, the figures, the criteria pass rates and the summary table.

The figures come from functions that return matplotlib Figures (Agg canvas, no display), so the
notebooks in ``notebooks/`` use the same pictures: :func:`heatmaps_figure`,
:func:`design_space_figure`, :func:`statistics_figure`, :func:`src_figure`, :func:`pass_rates_figure`.
Bad input (a missing directory, one that is not a sweep directory, no completed batch) raises
:class:`warpcat.errors.InputError` (exit code 2 on the command line).
"""
from __future__ import annotations

import base64
import datetime
import html
import io
import itertools
import math
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional, Sequence

import numpy as np
import pandas as pd

from warpcat.errors import InputError

__all__ = [
    "SweepData", "load_sweep_dir", "limits", "criteria_flags", "pass_rates", "wave_speed_ratio",
    "plane", "standardised_regression", "heatmaps_figure", "design_space_figure", "statistics_figure",
    "src_figure", "pass_rates_figure", "make_report", "add_parser", "PLANE_STATISTICS", "MAX_SLICES",
    "HTML_NAME",
]

#: at most this many planes (combinations of the other axes and pantographs) get their own figures
MAX_SLICES = 6
#: at most this many rows of the summary are shown in the HTML table
MAX_TABLE_ROWS = 1000
HTML_NAME = "index.html"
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
_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:cyan")
_VC_LEVELS = (0.5, 0.6, 0.7, 0.8, 0.9, 0.95)


# ------------------------------------------------------------------ the sweep directory


@dataclass
class SweepData:
    """A sweep directory read for the report.

    summary: all rows (variant x pantograph); ok: the rows with status "ok"; variants: the design;
    grid_axes: numeric grid axes that vary, zip groups by their first axis, in file order;
    zipped: first axis of a zip group -> the other axes of the group; random_axes: distribution
    axes; derived: derived parameters; slice_axes: non-numeric varying axes (they split the planes);
    base_case: the sweep's base case with the fixed overrides, or None when it cannot be rebuilt.
    """

    path: Path
    manifest: dict
    summary: pd.DataFrame
    variants: pd.DataFrame
    spec_text: str
    spec: dict
    grid_axes: list
    zipped: dict
    random_axes: list
    derived: list
    slice_axes: list
    base_case: object = None
    notes: list = field(default_factory=list)

    @property
    def ok(self) -> pd.DataFrame:
        return self.summary[self.summary["status"] == "ok"]

    @property
    def pantographs(self) -> list:
        return sorted(int(p) for p in self.summary["pantograph"].dropna().unique())

    @property
    def name(self) -> str:
        return str(self.manifest.get("sweep") or self.path.name)

    @property
    def parameters(self) -> list:
        return [c for c in self.variants.columns if c not in ("variant", "batch")]


def _not_a_sweep(d: Path, why: str) -> InputError:
    return InputError(str(d), "DIR", str(d),
                      f"a sweep directory written by `warpcat sweep` (manifest.json, variants.parquet, "
                      f"summary/part-*.parquet): {why}")


def _is_numeric(s: pd.Series) -> bool:
    return pd.api.types.is_numeric_dtype(s) and not pd.api.types.is_bool_dtype(s)


def _n_unique(s: pd.Series) -> int:
    try:
        return int(s.nunique(dropna=True))
    except TypeError:  # lists
        return int(s.astype(str).nunique())


def load_sweep_dir(sweep_dir) -> SweepData:
    """Read and classify a sweep directory; :class:`InputError` when it is not one."""
    from warpcat.sweep.store import MANIFEST, VARIANTS, read_manifest, read_metadata, read_summary, read_variants

    d = Path(sweep_dir)
    if not d.exists():
        raise _not_a_sweep(d, "it does not exist")
    if not d.is_dir():
        raise _not_a_sweep(d, "this is a file")
    if not (d / MANIFEST).is_file():
        raise _not_a_sweep(d, f"there is no {MANIFEST}")
    manifest = read_manifest(d)
    if not isinstance(manifest, dict) or not str(manifest.get("format", "")).startswith("warpcat-sweep"):
        raise _not_a_sweep(d, f"{MANIFEST} is not a warpcat sweep manifest")
    if not (d / VARIANTS).is_file():
        raise _not_a_sweep(d, f"there is no {VARIANTS}")
    try:
        variants = read_variants(d)
        summary = read_summary(d)
        meta = read_metadata(d / VARIANTS)
    except Exception as e:  # unreadable Parquet
        raise _not_a_sweep(d, f"its Parquet files cannot be read ({type(e).__name__}: {e})") from None
    if summary.empty:
        raise InputError(str(d / "summary"), "summary", str(d / "summary"),
                         "at least one completed batch (summary/part-*.parquet): run or --resume the sweep first")
    for col in ("variant", "pantograph", "status"):
        if col not in summary.columns:
            raise _not_a_sweep(d, f"the summary has no column {col!r}")
    text = meta.get("spec", "")
    try:
        spec = tomllib.loads(text) if text else {}
    except tomllib.TOMLDecodeError:
        spec = {}
    sd = SweepData(path=d, manifest=manifest, summary=summary, variants=variants, spec_text=text, spec=spec,
                   grid_axes=[], zipped={}, random_axes=[], derived=[], slice_axes=[])
    _classify(sd)
    sd.base_case = _base_case(text, manifest)
    return sd


def _classify(sd: SweepData) -> None:
    params = sd.parameters
    axes = sd.spec.get("axes", []) if isinstance(sd.spec.get("axes", []), list) else []
    sd.derived = [t.get("path") for t in sd.spec.get("derived", []) if isinstance(t, dict) and t.get("path") in params]
    if not axes:  # no spec text: guess from the data (unique values in every variant -> random)
        n = len(sd.variants)
        for p in params:
            k = _n_unique(sd.variants[p])
            if k <= 1:
                continue
            if not _is_numeric(sd.variants[p]):
                sd.slice_axes.append(p)
            elif k == n and n > 8:
                sd.random_axes.append(p)
            else:
                sd.grid_axes.append(p)
        return
    seen_zip: dict = {}
    for t in axes:
        if not isinstance(t, dict) or t.get("path") not in params:
            continue
        p = t["path"]
        col = sd.variants[p]
        if "distribution" in t:
            sd.random_axes.append(p)
            continue
        if _n_unique(col) <= 1:
            continue
        z = t.get("zip")
        if z is not None:
            if z in seen_zip:
                sd.zipped[seen_zip[z]].append(p)
                continue
            seen_zip[z] = p
            sd.zipped[p] = []
        (sd.grid_axes if _is_numeric(col) else sd.slice_axes).append(p)


def _base_case(text: str, manifest: dict):
    """The base case with the fixed overrides (for the wave speed), or None."""
    if not text:
        return None
    try:
        from warpcat.sweep.spec import parse_sweep

        src = str(manifest.get("spec_file") or "<sweep>")
        base_dir = Path(src).parent if not src.startswith("<") else None
        return parse_sweep(text, src, base_dir).base_case
    except Exception:
        return None


# ------------------------------------------------------------------ criteria and derived quantities


def limits(criteria: Optional[dict] = None) -> dict:
    """The EN 50367 / EN 50119 limits of ``criteria.toml``: std_fraction [-], stat_max_N, stat_min_N [N],
    uplift_mm, vertical_range_mm [mm], loss_percent [%]."""
    from warpcat.analysis import load_criteria

    c = load_criteria() if criteria is None else criteria
    return {
        "std_fraction": float(c["max_std_fraction_of_mean"]),
        "stat_max_N": float(c["max_stat_force_N"]),
        "stat_min_N": float(c["min_stat_force_N"]),
        "uplift_mm": float(c["max_uplift_at_locating_point_mm"]),
        "vertical_range_mm": float(c["max_pantograph_vertical_range_mm"]),
        "loss_percent": float(c["max_arcing_rate_percent"]),
    }


def _criteria_defs(lim: dict) -> list:
    """(key, label, summary flag column, statistic columns, function of the rows -> margin)."""
    return [
        ("std", f"σ < {lim['std_fraction']:g}·Fm", "crit_std_pass", ("mean_N", "std_N"),
         lambda r: lim["std_fraction"] * r["mean_N"] - r["std_N"]),
        ("stat_max", f"Fm + 3σ < {lim['stat_max_N']:g} N", "crit_stat_max_pass", ("stat_max_N",),
         lambda r: lim["stat_max_N"] - r["stat_max_N"]),
        ("stat_min", f"Fm − 3σ > {lim['stat_min_N']:g} N", "crit_stat_min_pass", ("stat_min_N",),
         lambda r: r["stat_min_N"] - lim["stat_min_N"]),
        ("uplift", f"uplift ≤ {lim['uplift_mm']:g} mm", "crit_uplift_pass", ("max_uplift_mm",),
         lambda r: lim["uplift_mm"] - r["max_uplift_mm"]),
        ("vertical_range", f"Δz ≤ {lim['vertical_range_mm']:g} mm", "crit_vertical_range_pass",
         ("vertical_range_mm",), lambda r: lim["vertical_range_mm"] - r["vertical_range_mm"]),
        ("loss_of_contact", f"loss of contact ≤ {lim['loss_percent']:g} %", "crit_loss_of_contact_pass",
         ("loss_of_contact_percent",), lambda r: lim["loss_percent"] - r["loss_of_contact_percent"]),
    ]


#: the criteria whose limit contours bound the feasible region of the planes
FEASIBLE_KEYS = ("std", "stat_max", "stat_min", "uplift")


def criteria_flags(summary: pd.DataFrame, lim: Optional[dict] = None) -> pd.DataFrame:
    """Per row of ``summary`` and criterion: True (met), False or <NA> (not evaluated).

    The summary's ``crit_*_pass`` columns are used where the sweep evaluated the criteria; else the
    flags are computed from the statistics with :func:`limits`. Column ``all``: every available
    criterion met. Failed variants (status != "ok") are <NA>.
    """
    lim = limits() if lim is None else lim
    ok = summary["status"] == "ok"
    out = {}
    for key, _label, col, stats, margin in _criteria_defs(lim):
        if col in summary.columns:
            f = summary[col].astype("boolean")
        elif all(s in summary.columns for s in stats):
            m = margin(summary.astype({s: float for s in stats}))
            f = pd.Series(pd.array(np.where(m.isna(), None, m >= 0), dtype="boolean"), index=summary.index)
        else:
            continue
        out[key] = f.where(ok, pd.NA)
    df = pd.DataFrame(out, index=summary.index)
    if "crit_all_pass" in summary.columns:
        df["all"] = summary["crit_all_pass"].astype("boolean").where(ok, pd.NA)
    elif len(df.columns):
        df["all"] = df.all(axis=1, skipna=False).astype("boolean").where(ok, pd.NA)
    return df


def pass_rates(summary: pd.DataFrame, lim: Optional[dict] = None) -> pd.DataFrame:
    """The criteria pass rates: one row per criterion (and "all criteria"); columns ``criterion``,
    ``rows`` (evaluated rows), ``passed``, ``pass rate [%]`` and, with several pantographs,
    ``pantograph P [%]``. A first row counts the variant-pantograph rows with status "ok"."""
    lim = limits() if lim is None else lim
    flags = criteria_flags(summary, lim)
    labels = {k: lab for k, lab, *_ in _criteria_defs(lim)}
    labels["all"] = "all criteria"
    pans = sorted(int(p) for p in summary["pantograph"].dropna().unique())
    n_ok = int((summary["status"] == "ok").sum())
    rows = [{"criterion": "simulated (status ok)", "rows": len(summary), "passed": n_ok,
             "pass rate [%]": 100.0 * n_ok / len(summary) if len(summary) else np.nan}]
    for key in flags.columns:
        f = flags[key].dropna()
        row = {"criterion": labels[key], "rows": len(f), "passed": int(f.sum()),
               "pass rate [%]": 100.0 * float(f.mean()) if len(f) else np.nan}
        rows.append(row)
    df = pd.DataFrame(rows)
    if len(pans) > 1:
        for p in pans:
            sel = summary["pantograph"] == p
            col = []
            n = int(sel.sum())
            col.append(100.0 * int(((summary["status"] == "ok") & sel).sum()) / n if n else np.nan)
            for key in flags.columns:
                f = flags.loc[sel, key].dropna()
                col.append(100.0 * float(f.mean()) if len(f) else np.nan)
            df[f"pantograph {p} [%]"] = col
    return df


def _param_value(sd: SweepData, rows: pd.DataFrame, path: str, attr):
    """The value of ``path`` per row: the summary's column when it was varied, else the base case's."""
    if path in rows.columns:
        return rows[path].astype(float)
    if sd is not None and sd.base_case is not None:
        try:
            return pd.Series(float(attr(sd.base_case)), index=rows.index)
        except Exception:
            return None
    return None


def wave_speed_ratio(sd: SweepData, rows: Optional[pd.DataFrame] = None) -> Optional[pd.Series]:
    """v / c per row, c = 3.6 sqrt(T / rho) [km/h] of the contact wire (the varied or the base case's
    tension and mass per length; v = the evaluated speed); None if it cannot be known."""
    rows = sd.summary if rows is None else rows
    if "speed_kmh" in rows.columns:
        v = rows["speed_kmh"].astype(float)
    else:
        v = _param_value(sd, rows, "scenario.speed_kmh", lambda c: c.scenario.speed_kmh)
    t = _param_value(sd, rows, "catenary.contact_wire.tension_N", lambda c: c.catenary.contact_wire.tension_N)
    rho = _param_value(sd, rows, "catenary.contact_wire.mass_per_length_kg_per_m",
                       lambda c: c.catenary.contact_wire.mass_per_length_kg_per_m)
    if v is None or t is None or rho is None:
        return None
    return v / (3.6 * np.sqrt(t / rho))


def _with_ratio(rows: pd.DataFrame) -> pd.DataFrame:
    rows = rows.copy()
    if "mean_N" in rows and "std_N" in rows:
        rows["std_ratio"] = rows["std_N"].astype(float) / rows["mean_N"].astype(float)
    return rows


def plane(rows: pd.DataFrame, x: str, y: str, value: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(xs, ys, Z) with Z[i, j] the mean of ``value`` at (xs[j], ys[i]); NaN where nothing is known."""
    sub = rows[[x, y, value]].copy()
    sub[value] = pd.to_numeric(sub[value], errors="coerce").astype(float)
    tab = sub.pivot_table(index=y, columns=x, values=value, aggfunc="mean", dropna=False)
    xs = np.sort(rows[x].dropna().astype(float).unique())
    ys = np.sort(rows[y].dropna().astype(float).unique())
    tab = tab.reindex(index=ys, columns=xs)
    return xs, ys, tab.to_numpy(dtype=float)


# ------------------------------------------------------------------ sensitivity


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


# ------------------------------------------------------------------ figures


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
    """{criterion key: margin plane} and G, the smallest normalised margin (for the feasible region)."""
    scale = {"std": 10.0, "stat_max": 10.0, "stat_min": 10.0, "uplift": 10.0}
    planes, norm = {}, []
    for key, label, _col, stats, margin in _criteria_defs(lim):
        if key not in FEASIBLE_KEYS or not all(s in rows.columns for s in stats):
            continue
        m = rows.assign(__m=margin(rows.astype({s: float for s in stats})))
        xs, ys, M = plane(m, x, y, "__m")
        planes[key] = (label, M)
        norm.append(M / scale[key])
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
    lim = limits() if lim is None else lim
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
    fig.suptitle((title + "\n" if title else "") + "hatched: all four limits met (σ < 0.3·Fm, Fm+3σ < "
                 f"{lim['stat_max_N']:g} N, Fm−3σ > {lim['stat_min_N']:g} N, uplift ≤ {lim['uplift_mm']:g} mm); "
                 "dotted: v/c of the contact wire", fontsize=9)
    return fig


def design_space_figure(rows: pd.DataFrame, x: str, y: str, sd: Optional[SweepData] = None, title: str = "",
                        lim: Optional[dict] = None):
    """The four limit contours on one plane, the feasible region filled, the grid points marked by
    whether every criterion (``all``) is met there, v/c dotted."""
    lim = limits() if lim is None else lim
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

    lim = limits() if lim is None else lim
    rows = rows[rows["status"] == "ok"].sort_values(x)
    fig = _figure(14.0, 4.4)
    axs = [fig.add_subplot(1, 3, k + 1) for k in range(3)]
    pans = sorted(int(p) for p in rows["pantograph"].unique())
    quantities = (("mean_N", "-", "o", "Fm"), ("stat_max_N", "--", "^", "Fm + 3σ"), ("stat_min_N", "--", "v", "Fm − 3σ"),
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
    h0 = [Line2D([], [], color="0.2", ls=ls, marker=mk or None, ms=4, label=lab) for _c, ls, mk, lab in quantities if lab]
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


# ------------------------------------------------------------------ the report


def _png_bytes(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, metadata={"Software": "warpcat report (matplotlib)"})
    return buf.getvalue()


def _slices(sd: SweepData, keep: Sequence[str]) -> list[dict]:
    """Combinations of the varying axes other than ``keep`` (and the pantograph), in order."""
    others = [a for a in sd.grid_axes + sd.slice_axes if a not in keep]
    ok = sd.ok
    values = [list(pd.unique(ok[a])) for a in others] + [sorted(ok["pantograph"].unique())]
    return [dict(zip(others + ["pantograph"], combo)) for combo in itertools.product(*values)]


def _select(rows: pd.DataFrame, key: dict) -> pd.DataFrame:
    m = np.ones(len(rows), bool)
    for k, v in key.items():
        m &= (rows[k] == v).to_numpy()
    return rows[m]


def _src_results(sd: SweepData, responses=(("std_N", "σ"), ("stat_max_N", "Fm + 3σ"))) -> dict:
    params = [p for p in sd.random_axes + sd.grid_axes if p in sd.ok.columns and _is_numeric(sd.ok[p])]
    out = {}
    for col, label in responses:
        if col not in sd.ok.columns:
            continue
        per = {}
        for p in sd.pantographs:
            rows = sd.ok[sd.ok["pantograph"] == p]
            try:
                per[f"pantograph {p}" if len(sd.pantographs) > 1 else ""] = standardised_regression(
                    rows[params], rows[col], n_boot=500)
            except ValueError as e:
                sd.notes.append(f"SRC of {label}, pantograph {p}: not computed ({e}).")
        if per:
            out[label] = per if len(per) > 1 else next(iter(per.values()))
    return out


def _design_rows(sd: SweepData) -> pd.DataFrame:
    rows = []
    zipped_with = {o: a for a, others in sd.zipped.items() for o in others}
    for p in sd.parameters:
        col = sd.variants[p]
        if p in sd.random_axes:
            kind = "random"
        elif p in sd.derived:
            kind = "derived"
        elif p in zipped_with:
            kind = f"grid (zipped with {zipped_with[p]})"
        elif p in sd.grid_axes or p in sd.slice_axes:
            kind = "grid"
        else:
            kind = "constant"
        if _is_numeric(col):
            rng = f"{col.min():.4g} … {col.max():.4g}"
        else:
            rng = ", ".join(map(str, pd.unique(col.astype(str))[:6]))
        rows.append({"parameter": p, "kind": kind, "values": _n_unique(col), "range": rng})
    return pd.DataFrame(rows)


def _summary_table(sd: SweepData) -> pd.DataFrame:
    stats = ["mean_N", "std_N", "stat_max_N", "stat_min_N", "actual_max_N", "actual_min_N", "max_uplift_mm",
             "vertical_range_mm", "loss_of_contact_percent"]
    cols = ["variant", "pantograph", *sd.parameters, "status", *[s for s in stats if s in sd.summary],
            *[c for c in ("crit_all_pass",) if c in sd.summary]]
    if "message" in sd.summary and sd.summary["message"].fillna("").astype(str).str.len().gt(0).any():
        cols.append("message")
    return sd.summary[[c for c in dict.fromkeys(cols) if c in sd.summary.columns]]


_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;margin:1.5em auto;max-width:1400px;
color:#222;padding:0 1em}
h1{font-size:1.5em}h2{font-size:1.2em;margin-top:1.6em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;font-size:0.8em;margin:0.5em 0}
th,td{border:1px solid #ccc;padding:2px 6px;text-align:right}th{background:#f0f0f0}
td:first-child,th:first-child{text-align:left}
figure{margin:1em 0}img{max-width:100%;border:1px solid #eee}figcaption{font-size:0.85em;color:#444}
.meta td{text-align:left}.note{color:#7a4b00}
.scroll{max-height:40em;overflow:auto}
"""


def _html(sd: SweepData, figures: list, rates: pd.DataFrame, table: pd.DataFrame) -> str:
    e = html.escape
    m = sd.manifest
    counts = ", ".join(f"{v} {k}" for k, v in (m.get("status_counts") or {}).items())
    meta = [("sweep", sd.name), ("description", m.get("description", "")), ("base case", m.get("base_case", "")),
            ("variants", f"{len(sd.variants)} ({counts})" if counts else str(len(sd.variants))),
            ("complete", str(m.get("complete"))), ("device", m.get("device", "")),
            ("created", m.get("created", "")), ("warpcat", m.get("warpcat_version", "")),
            ("warp", m.get("warp_version", "")), ("git commit", m.get("git_commit", "")),
            ("spec sha256", m.get("spec_sha256", "")), ("directory", str(sd.path))]
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             f"<title>warpcat report: {e(sd.name)}</title><style>{_CSS}</style></head><body>",
             f"<h1>warpcat report: {e(sd.name)}</h1>",
             '<table class="meta">' + "".join(f"<tr><th>{e(k)}</th><td>{e(str(v))}</td></tr>" for k, v in meta)
             + "</table>",
             "<h2>Design</h2>", _design_rows(sd).to_html(index=False, border=0)]
    parts.append("<h2>Figures</h2>")
    for name, png, caption in figures:
        b64 = base64.b64encode(png).decode("ascii")
        parts.append(f'<figure id="{e(Path(name).stem)}"><img alt="{e(name)}" src="data:image/png;base64,{b64}">'
                     f"<figcaption><b>{e(name)}</b>: {e(caption)}</figcaption></figure>")
    parts += ["<h2>Criteria pass rates</h2>",
              '<p>Share of the variant-pantograph rows with status "ok" that meet each criterion '
              "(EN 50367 / EN 50119 limits of warpcat/cases/criteria.toml; the 350 N limit of Fm + 3σ is stated "
              "for speeds above 230 km/h).</p>",
              rates.to_html(index=False, border=0, float_format=lambda v: f"{v:.1f}", na_rep="–",
                            classes="rates")]
    shown = table.head(MAX_TABLE_ROWS)
    parts.append("<h2>Summary</h2>")
    if len(table) > len(shown):
        parts.append(f'<p class="note">the first {len(shown)} of {len(table)} rows; all rows are in '
                     f"{e(str(sd.path / 'summary'))}</p>")
    parts.append('<div class="scroll">' + shown.to_html(index=False, border=0, na_rep="–", classes="summary",
                                                         float_format=lambda v: f"{v:.4g}") + "</div>")
    if sd.notes:
        parts.append("<h2>Notes</h2><ul>" + "".join(f'<li class="note">{e(n)}</li>' for n in sd.notes) + "</ul>")
    now = datetime.datetime.now(datetime.timezone.utc).astimezone().isoformat(timespec="seconds")
    parts.append(f"<p><small>made by warpcat report on {e(now)}</small></p></body></html>")
    return "\n".join(parts)


def _figures(sd: SweepData, lim: dict) -> list:
    """[(file name, png bytes, caption)] chosen by what varies."""
    out = []
    ok = sd.ok
    if ok.empty:
        sd.notes.append("no variant succeeded: no statistics to draw.")
    numeric_grid = [a for a in sd.grid_axes if _n_unique(ok[a]) > 1] if not ok.empty else []
    if len(numeric_grid) >= 2 and not sd.random_axes:
        x, y = numeric_grid[0], numeric_grid[1]
        slices = _slices(sd, (x, y))
        if len(slices) > MAX_SLICES:
            sd.notes.append(f"{len(slices)} planes of {_short(x)} x {_short(y)}: the figures show the first "
                            f"{MAX_SLICES}.")
        many = len(slices) > 1
        for k, key in enumerate(slices[:MAX_SLICES]):
            rows = _select(ok, key)
            title = _slice_title(sd, key)
            if rows[x].nunique() < 2 or rows[y].nunique() < 2:
                sd.notes.append(f"{title or 'the plane'}: fewer than two successful values on an axis, no heat maps.")
                continue
            tag = f"_{k + 1:02d}" if many else ""
            out.append((f"heatmaps{tag}.png", _png_bytes(heatmaps_figure(rows, x, y, sd, title, lim=lim)),
                        f"Fm, σ, σ/Fm, Fm±3σ and uplift over {x} × {y}" + (f" ({title})" if title else "")
                        + " with the limit contours (red), the feasible region hatched and v/c dotted."))
            out.append((f"design_space{tag}.png", _png_bytes(design_space_figure(rows, x, y, sd, title, lim=lim)),
                        f"the four limit contours over {x} × {y}" + (f" ({title})" if title else "")
                        + "; green: every one of them met; markers: all criteria met (o) or not (x)."))
    elif len(numeric_grid) == 1 and not sd.random_axes:
        x = numeric_grid[0]
        slices = [k for k in _slices(sd, (x,))]
        groups = {}
        for key in slices:  # one figure per combination of the non-numeric axes, pantographs together
            groups.setdefault(tuple((k, v) for k, v in key.items() if k != "pantograph"), []).append(key)
        for k, (g, _keys) in enumerate(list(groups.items())[:MAX_SLICES]):
            rows = _select(ok, dict(g))
            tag = f"_{k + 1:02d}" if len(groups) > 1 else ""
            title = _slice_title(sd, dict(g))
            out.append((f"statistics{tag}.png", _png_bytes(statistics_figure(rows, x, title, lim=lim)),
                        f"statistics against {x}" + (f" ({title})" if title else "") + " with the limits."))
    if sd.random_axes:
        res = _src_results(sd)
        if res:
            out.append(("src.png", _png_bytes(src_figure(res)),
                        "standardised regression coefficients (OLS of the z-scored statistic on the z-scored "
                        "varied parameters) with 95 % percentile bootstrap intervals (500 resamples) and R²."))
    rates = pass_rates(sd.summary, lim)
    out.append(("pass_rates.png", _png_bytes(pass_rates_figure(rates, f"{sd.name}: criteria pass rates")),
                "the share of the evaluated rows that meet each criterion."))
    return out


def make_report(sweep_dir, out_dir, criteria: Optional[dict] = None) -> list[Path]:
    """Write the report of a sweep directory to ``out_dir``: the PNG figures and ``index.html``.

    Parameters
    ----------
    sweep_dir : a directory written by ``warpcat sweep`` / :func:`warpcat.sweep.run_sweep`
    out_dir : directory of the report, created if missing (existing files of the same names are replaced)
    criteria : a dict of :func:`warpcat.analysis.load_criteria` (default: the packaged limits)

    Returns
    -------
    the written paths: the PNG files in the order of the page, then ``index.html``

    Raises
    ------
    InputError : a missing directory, one that is not a sweep directory, no completed batch, or
        ``out_dir`` is a file
    """
    from warpcat.io.atomic import atomic_write_bytes, atomic_write_text

    sd = load_sweep_dir(sweep_dir)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError("<command line>", "--out", str(out), "a directory for the report (this is a file)")
    own = [sd.path.resolve() / n for n in ("summary", "timeseries")]
    if out.resolve() == sd.path.resolve() or any(o == out.resolve() or o in out.resolve().parents for o in own):
        raise InputError("<command line>", "--out", str(out), "a directory outside the sweep's own folders")
    lim = limits(criteria)
    figures = _figures(sd, lim)
    rates = pass_rates(sd.summary, lim)
    page = _html(sd, figures, rates, _summary_table(sd))
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, png, _caption in figures:
        atomic_write_bytes(out / name, png)
        paths.append(out / name)
    atomic_write_text(out / HTML_NAME, page)
    paths.append(out / HTML_NAME)
    return paths


# ------------------------------------------------------------------ command line


def cmd_report(args) -> int:
    paths = make_report(args.dir, args.out)
    for p in paths:
        print(f"wrote {p}")
    sys.stdout.flush()
    return 0


def add_parser(sub) -> None:
    """Register the ``report`` subcommand on the argparse subparsers ``sub``."""
    p = sub.add_parser("report", help="figures (PNG) and an HTML page of a sweep directory",
                       description="Read a sweep directory (warpcat sweep) and write its key figures as PNG "
                                   "and a self-contained index.html (images embedded) with the design, the "
                                   "criteria pass rates and the summary table.")
    p.add_argument("dir", metavar="DIR", help="sweep directory (with manifest.json, variants.parquet, summary/)")
    p.add_argument("--out", required=True, metavar="REPORT_DIR", help="output directory of the report")
    p.set_defaults(func=cmd_report)
