"""The report page: :func:`make_report` chooses the figures of a sweep directory by what varies,
writes them as PNG and writes ``index.html`` (the PNGs embedded, no external resources) with the
design, the figures, the criteria pass rates, the replicates per design point (a sweep with
replicates, also as ``replicates.csv``), the Sobol' indices (a Saltelli sweep, also as ``sobol.csv``)
and the summary table; each file atomically.
"""
from __future__ import annotations

import base64
import datetime
import html
import io
import itertools
from pathlib import Path
from typing import Optional, Sequence

import numpy as np
import pandas as pd

from warpcat.analysis.criteria import criteria_limits
from warpcat.analysis.regression import standardised_regression
from warpcat.analysis.replicates import aggregate_replicates
from warpcat.analysis.sobol import sobol_indices
from warpcat.errors import InputError
from warpcat.report.caveat import CAVEAT, caveat, stamp
from warpcat.report.data import SweepData, _is_numeric, _n_unique, load_sweep_dir, pass_rates
from warpcat.report.figures import (DPI, _short, _slice_title, design_space_figure, heatmaps_figure,
                                    pass_probability_figure, pass_rates_figure, replicate_fan_figure, sobol_figure,
                                    src_figure, statistics_figure)

__all__ = ["make_report", "MAX_SLICES", "MAX_TABLE_ROWS", "HTML_NAME", "REPLICATES_CSV", "SOBOL_CSV",
           "REPORT_FILES"]

#: at most this many planes (combinations of the other axes and pantographs) get their own figures
MAX_SLICES = 6
#: at most this many rows of the summary are shown in the HTML table
MAX_TABLE_ROWS = 1000
HTML_NAME = "index.html"
#: the aggregated replicates of a sweep with replicates (:func:`warpcat.analysis.aggregate_replicates`)
REPLICATES_CSV = "replicates.csv"
#: the Sobol' indices of a Saltelli sweep (:func:`warpcat.analysis.sobol_indices`)
SOBOL_CSV = "sobol.csv"


def _png_bytes(fig) -> bytes:
    """The figure as PNG, its title led by the report's caveat (:data:`warpcat.report.caveat.CAVEAT`)."""
    stamp(fig, CAVEAT.get())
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
    seed = "catenary.irregularity.seed"
    if sd.replicates is not None and seed in sd.variants.columns:
        rows.append({"parameter": seed, "kind": f"replicates ({sd.replicates} per design point)",
                     "values": _n_unique(sd.variants[seed]), "range": "derived from sampling.seed"})
    return pd.DataFrame(rows)


def _summary_table(sd: SweepData) -> pd.DataFrame:
    stats = ["mean_N", "std_N", "stat_max_N", "stat_min_N", "actual_max_N", "actual_min_N", "max_uplift_mm",
             "vertical_range_mm", "loss_of_contact_percent"]
    cols = ["variant", "pantograph", "design_point", "replicate", *sd.parameters, "status",
            *[s for s in stats if s in sd.summary], *[c for c in ("crit_all_pass",) if c in sd.summary]]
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


def _html(sd: SweepData, figures: list, rates: pd.DataFrame, table: pd.DataFrame,
          replicates: Optional[pd.DataFrame] = None) -> str:
    e = html.escape
    m = sd.manifest
    counts = ", ".join(f"{v} {k}" for k, v in (m.get("status_counts") or {}).items())
    meta = [("sweep", sd.name), ("description", m.get("description", "")), ("base case", m.get("base_case", "")),
            ("variants", f"{len(sd.variants)} ({counts})" if counts else str(len(sd.variants))),
            ("complete", str(m.get("complete"))), ("device", m.get("device", "")),
            ("created", m.get("created", "")), ("warpcat", m.get("warpcat_version", "")),
            ("warp", m.get("warp_version", "")), ("git commit", m.get("git_commit", "")),
            ("spec sha256", m.get("spec_sha256", "")), ("directory", str(sd.path))]
    warn = caveat(sd)
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             f"<title>warpcat report: {e(sd.name)}{e(' (' + warn + ')') if warn else ''}</title>"
             f"<style>{_CSS}</style></head><body>",
             *([f'<p class="note" id="caveat"><b>{e(warn)}</b></p>'] if warn else []),
             f"<h1>warpcat report: {e(sd.name)}</h1>",
             *([f'<p class="note"><b>{len(sd.problems)} problem(s) with the part files: the results below leave '
                f'them out.</b></p><ul>' + "".join(f'<li class="note">{e(t)}</li>' for t in sd.problems) + "</ul>"]
               if sd.problems else []),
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
    if replicates is not None:
        parts += ["<h2>Replicates</h2>",
                  f"<p>{sd.replicates} realisations of the line (catenary.irregularity.seed) per design point: the "
                  "number of replicates, of those that succeeded (ok) and failed, the probability that all criteria "
                  "are met among the ok ones (p_all) with its Wilson 95 % interval, and the mean and 5 % / 95 % "
                  f"quantiles of the statistics; every statistic and criterion is in {REPLICATES_CSV}.</p>",
                  '<div class="scroll">' + replicates.head(MAX_TABLE_ROWS).to_html(
                      index=False, border=0, na_rep="–", classes="replicates",
                      float_format=lambda v: f"{v:.4g}") + "</div>"]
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
    if sd.sobol is not None:
        out += _sobol_figures(sd)
    if sd.replicates is not None and not ok.empty:
        out += _replicate_figures(sd, aggregate_replicates(sd.summary), numeric_grid, lim)
    rates = pass_rates(sd.summary, lim)
    out.append(("pass_rates.png", _png_bytes(pass_rates_figure(rates, f"{sd.name}: criteria pass rates")),
                "the share of the evaluated rows that meet each criterion."))
    return out


def _is_saltelli(sd: SweepData) -> bool:
    sampling = sd.spec.get("sampling", {})
    return isinstance(sampling, dict) and sampling.get("method") == "saltelli"


def _sobol_table(sd: SweepData) -> Optional[pd.DataFrame]:
    """The Sobol' indices of a Saltelli sweep (None for other sweeps, or with a note when they cannot be
    estimated, e.g. too few complete base points)."""
    if not _is_saltelli(sd):
        return None
    try:
        table = sobol_indices(sd.summary, sd.path)
    except ValueError as e:
        sd.notes.append(f"Sobol' indices: not computed ({e}).")
        return None
    dropped = int(table["n_dropped"].max()) if len(table) else 0
    if dropped:
        sd.notes.append(f"Sobol' indices: up to {dropped} of {table.attrs['n_base']} base points dropped (a failed "
                        "variant in their block of Saltelli's design); the indices use the complete ones.")
    return table


def _sobol_figures(sd: SweepData) -> list:
    """[(file name, png bytes, caption)]: ``sobol*.png``, one per pantograph and grid point (at most MAX_SLICES)."""
    table = sd.sobol
    keys = [c for c in table.columns if c not in ("parameter", "statistic", "S1", "S1_conf", "ST", "ST_conf",
                                                  "n_base", "n_dropped")]
    slices = [dict(zip(keys, k if isinstance(k, tuple) else (k,)))
              for k in table[keys].drop_duplicates().itertuples(index=False, name=None)]
    if len(slices) > MAX_SLICES:
        sd.notes.append(f"{len(slices)} slices of Sobol' indices: the figures show the first {MAX_SLICES} "
                        f"(all are in {SOBOL_CSV}).")
    out = []
    for k, key in enumerate(slices[:MAX_SLICES]):
        rows = _select(table, key)
        rows.attrs.update(table.attrs)
        title = ", ".join(f"{_short(a)} = {v:g}" if isinstance(v, float) else f"{_short(a)} {v}"
                          for a, v in key.items() if a != "pantograph" or len(sd.pantographs) > 1)
        tag = f"_{k + 1:02d}" if len(slices) > 1 else ""
        n = int(rows["n_base"].min())
        out.append((f"sobol{tag}.png", _png_bytes(sobol_figure(rows, f"{sd.name}: Sobol' indices"
                                                               + (f" ({title})" if title else ""))),
                    f"first-order (S1) and total (ST) Sobol' indices of every statistic (Saltelli's scheme, N = {n} "
                    f"base points, SALib) with {100 * table.attrs['conf_level']:g} % bootstrap intervals "
                    f"({table.attrs['num_resamples']} resamples)" + (f" ({title})" if title else "") + "."))
    return out


def _fan_axes(numeric_grid: list) -> tuple[Optional[str], Optional[str]]:
    """(x, group) of the fan charts: the speed if it is a grid axis, else the first one; the group the
    next grid axis (None if there is none)."""
    if not numeric_grid:
        return None, None
    x = "scenario.speed_kmh" if "scenario.speed_kmh" in numeric_grid else numeric_grid[0]
    others = [a for a in numeric_grid if a != x]
    return x, (others[0] if others else None)


def _agg_slices(sd: SweepData, agg: pd.DataFrame, keep: Sequence[str]) -> list[dict]:
    """Combinations of the varying axes other than ``keep`` and of the pantograph in the aggregated table."""
    others = [a for a in sd.grid_axes + sd.slice_axes if a not in keep and a in agg.columns]
    values = [list(pd.unique(agg[a])) for a in others] + [sorted(agg["pantograph"].unique())]
    return [dict(zip(others + ["pantograph"], combo)) for combo in itertools.product(*values)]


def _replicate_figures(sd: SweepData, agg: pd.DataFrame, numeric_grid: list, lim: dict) -> list:
    """[(file name, png bytes, caption)] of a sweep with replicates: the pass probability of all criteria
    over the first two grid axes (``pass_probability*.png``) and the fan charts of σ and Fm + 3σ against
    the speed (``replicates_fan*.png``), one plane or chart per combination of the other axes and pantograph."""
    out = []
    n = sd.replicates
    if len(numeric_grid) >= 2 and "p_all" in agg.columns:
        x, y = numeric_grid[0], numeric_grid[1]
        slices = _agg_slices(sd, agg, (x, y))
        for k, key in enumerate(slices[:MAX_SLICES]):
            title = _slice_title(sd, key)
            tag = f"_{k + 1:02d}" if len(slices) > 1 else ""
            out.append((f"pass_probability{tag}.png",
                        _png_bytes(pass_probability_figure(_select(agg, key), x, y, title)),
                        f"probability that all criteria are met over {x} × {y}" + (f" ({title})" if title else "")
                        + f": the share of the {n} replicates per design point, with its Wilson 95 % interval."))
    x, group = _fan_axes(numeric_grid)
    if x is not None:
        slices = _agg_slices(sd, agg, tuple(a for a in (x, group) if a))
        if len(slices) > MAX_SLICES:
            sd.notes.append(f"{len(slices)} fan charts of the replicates: the figures show the first {MAX_SLICES}.")
        for k, key in enumerate(slices[:MAX_SLICES]):
            title = _slice_title(sd, key)
            tag = f"_{k + 1:02d}" if len(slices) > 1 else ""
            out.append((f"replicates_fan{tag}.png",
                        _png_bytes(replicate_fan_figure(_select(agg, key), x, group, title, lim=lim)),
                        f"σ and Fm + 3σ against {x}" + (f", one band per {group}" if group else "")
                        + (f" ({title})" if title else "") + f": mean of the {n} replicates (line) and their "
                        "5-95 % band, with the limits."))
    return out


def _replicates_table(sd: SweepData, agg: pd.DataFrame) -> pd.DataFrame:
    """The columns of the aggregated replicates shown on the page (all of them are in replicates.csv)."""
    cols = ["design_point", "pantograph", *sd.parameters, "replicates", "ok", "failed", "p_all", "p_all_lo", "p_all_hi"]
    for s in ("std_N", "stat_max_N", "max_uplift_mm"):
        cols += [f"{s}_mean", f"{s}_q05", f"{s}_q95"]
    return agg[[c for c in dict.fromkeys(cols) if c in agg.columns]]


#: the names of the files a report writes (the ``own`` of its :class:`warpcat.io.outdir.ResultDir`)
REPORT_FILES = ("*.png", HTML_NAME, REPLICATES_CSV, SOBOL_CSV)


def make_report(sweep_dir, out_dir, criteria: Optional[dict] = None, overwrite: bool = True) -> list[Path]:
    """Write the report of a sweep directory to ``out_dir``: the PNG figures and ``index.html``.

    Parameters
    ----------
    sweep_dir : a directory written by ``warpcat sweep`` / :func:`warpcat.sweep.run_sweep`
    out_dir : directory of the report, created if missing and written as a whole
        (:class:`warpcat.io.outdir.ResultDir`): one that holds other files than a report's (PNG files,
        ``index.html``, ``replicates.csv``) is refused
    overwrite : replace a report in ``out_dir`` (False: refuse a directory that holds one)
    criteria : a dict of :func:`warpcat.analysis.load_criteria` (default: the packaged limits)

    Returns
    -------
    the written paths: the PNG files in the order of the page, then (a sweep with replicates)
    ``replicates.csv``, the table of :func:`warpcat.analysis.aggregate_replicates`, (a Saltelli sweep)
    ``sobol.csv``, the table of :func:`warpcat.analysis.sobol_indices`, then ``index.html``

    Raises
    ------
    InputError : a missing directory, one that is not a sweep directory, no completed batch (field
        ``DIR`` or ``summary``), or ``out_dir`` is a file or inside the sweep's own folders (field
        ``out_dir``), or holds a report and not ``overwrite``, or other files
    """
    from warpcat.io.atomic import atomic_write_bytes, atomic_write_text
    from warpcat.io.outdir import ResultDir, check_output_path

    out = check_output_path(out_dir, "out_dir")
    sd = load_sweep_dir(sweep_dir)
    if out.exists() and not out.is_dir():
        raise InputError("<api>", "out_dir", str(out), "a directory for the report (this is a file)")
    own = [sd.path.resolve() / n for n in ("summary", "timeseries")]
    if out.resolve() == sd.path.resolve() or any(o == out.resolve() or o in out.resolve().parents for o in own):
        raise InputError("<api>", "out_dir", str(out), "a directory outside the sweep's own folders")
    target = ResultDir(out, overwrite, REPORT_FILES, what="warpcat report")
    lim = criteria_limits(criteria)
    sd.sobol = _sobol_table(sd)
    token = CAVEAT.set(caveat(sd))  # every figure's title says it
    try:
        figures = _figures(sd, lim)
    finally:
        CAVEAT.reset(token)
    rates = pass_rates(sd.summary, lim)
    agg = aggregate_replicates(sd.summary) if sd.replicates is not None else None
    page = _html(sd, figures, rates, _summary_table(sd), None if agg is None else _replicates_table(sd, agg))

    def write(tmp: Path) -> list[Path]:
        paths = []
        for name, png, _caption in figures:
            atomic_write_bytes(tmp / name, png)
            paths.append(tmp / name)
        if agg is not None:
            atomic_write_text(tmp / REPLICATES_CSV, agg.to_csv(index=False))
            paths.append(tmp / REPLICATES_CSV)
        if sd.sobol is not None:
            atomic_write_text(tmp / SOBOL_CSV, sd.sobol.to_csv(index=False))
            paths.append(tmp / SOBOL_CSV)
        atomic_write_text(tmp / HTML_NAME, page)
        paths.append(tmp / HTML_NAME)
        return paths

    return target.write(write)

