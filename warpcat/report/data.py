"""The data of a report: a sweep directory read and classified (:class:`SweepData`,
:func:`load_sweep_dir`), the EN 50367 criteria flags and pass rates of its summary
(:func:`criteria_flags`, :func:`pass_rates`, applying :data:`warpcat.analysis.criteria.CRITERIA`)
and the quantities the figures draw (:func:`wave_speed_ratio`, :func:`plane`). No matplotlib.
"""
from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np
import pandas as pd

from warpcat.analysis.criteria import CRITERIA, criteria_limits, criteria_pass
from warpcat.errors import InputError

__all__ = ["SweepData", "load_sweep_dir", "criteria_flags", "pass_rates", "wave_speed_ratio", "plane"]

#: columns of the design that are not parameters: ids, the batch and the replicates' line seed
_NOT_PARAMETERS = ("variant", "batch", "design_point", "replicate", "catenary.irregularity.seed")


# ------------------------------------------------------------------ the sweep directory


@dataclass
class SweepData:
    """A sweep directory read for the report.

    summary: all rows (variant x pantograph); ok: the rows with status "ok"; variants: the design;
    grid_axes: numeric grid axes that vary, zip groups by their first axis, in file order;
    zipped: first axis of a zip group -> the other axes of the group; random_axes: distribution
    axes; derived: derived parameters; slice_axes: non-numeric varying axes (they split the planes);
    base_case: the sweep's base case with the fixed overrides, or None when it cannot be rebuilt;
    replicates: realisations of the line per design point (None: a sweep without replicates).
    problems: part files left out of the summary, or missing (:func:`warpcat.sweep.store.summary_parts`)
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
    sobol: Optional[pd.DataFrame] = None  # the Sobol' indices of a Saltelli sweep (set by the report)
    problems: list = field(default_factory=list)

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
        """The varied parameters of the design (not the ids, the batch or the replicates' line seed)."""
        return [c for c in self.variants.columns if c not in _NOT_PARAMETERS]

    @property
    def replicates(self) -> Optional[int]:
        """Replicates per design point (``[sampling] replicates``), or None for a sweep without them."""
        if "replicate" not in self.variants.columns or self.variants.empty:
            return None
        return int(self.variants["replicate"].max()) + 1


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
                   grid_axes=[], zipped={}, random_axes=[], derived=[], slice_axes=[],
                   problems=list(summary.attrs.get("problems", [])))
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


def criteria_flags(summary: pd.DataFrame, lim: Optional[dict] = None) -> pd.DataFrame:
    """Per row of ``summary`` and criterion: True (met), False or <NA> (not evaluated).

    The summary's ``crit_*_pass`` columns are used where the sweep evaluated the criteria; else the
    flags are computed from the statistics with :func:`warpcat.analysis.criteria.criteria_pass`
    (the boundaries of :func:`warpcat.analysis.check_criteria`: sigma, Fm + 3 sigma and Fm - 3 sigma
    strictly inside, the others inclusive; a NaN statistic fails) and ``lim``, a dict of
    :func:`warpcat.analysis.criteria.criteria_limits` (default: the packaged limits). Column ``all``:
    every available criterion met. Failed variants (status != "ok") are <NA>.
    """
    lim = criteria_limits() if lim is None else lim
    ok = summary["status"] == "ok"
    computed = criteria_pass(summary, lim)
    out = {}
    for c in CRITERIA:
        if c.pass_column in summary.columns:
            f = summary[c.pass_column].astype("boolean")
        elif c.key in computed:
            f = computed[c.key].astype("boolean")
        else:
            continue
        out[c.key] = f.where(ok, pd.NA)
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
    lim = criteria_limits() if lim is None else lim
    flags = criteria_flags(summary, lim)
    labels = {c.key: c.text(lim) for c in CRITERIA}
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

