"""Sobol' sensitivity indices of a Saltelli sweep (``[sampling] method = "saltelli"``), with SALib.

:func:`sobol_indices` takes a sweep's results (:func:`warpcat.read_results`, or any summary-like
DataFrame with ``variant``, ``status`` and statistic columns) and the sweep (a
:class:`~warpcat.sweep.sweepspec.SweepSpec` or a sweep directory) and returns, for every
statistic, random axis and pantograph (and grid point, when grid axes are combined with the random
design), the first-order index S1 and the total index ST with the half-widths of their bootstrap
confidence intervals (:func:`SALib.analyze.sobol.analyze`).

The design order: the sweep's design (``variants.parquet``, or :func:`warpcat.sweep.design.variants_table`
of the spec) lists the variants in design order; within each grid point (the values of the grid
axes) its design points, sorted by variant id, are the rows of Saltelli's matrix in SALib's order
(base point j: A_j, AB_j,1 .. AB_j,d, BA_j,1 .. BA_j,d, B_j; 2d + 2 rows). With replicates the
statistic of a design point is the mean over its replicates (the indices of the mean response).

Failed variants: Saltelli's estimators need every row of a base point's block. A block (base point)
with a variant that did not run (status != "ok"), or whose statistic is NaN, is dropped whole; the
indices are then estimated from the remaining blocks (columns ``n_base``, ``n_dropped``). This is
biased when failures depend on the parameters (they usually do: the result is then the sensitivity
over the region where the model runs). Fewer than :data:`MIN_BLOCKS` complete blocks: ValueError.
"""
from __future__ import annotations

import os
import tomllib
import warnings
from pathlib import Path
from typing import Optional, Sequence

import numpy as np
import pandas as pd

__all__ = ["sobol_indices", "saltelli_layout", "SaltelliLayout", "COLUMNS", "MIN_BLOCKS"]

#: the leading columns of :func:`sobol_indices` (and of ``sobol.csv``)
COLUMNS = ("parameter", "statistic", "S1", "S1_conf", "ST", "ST_conf")
#: at least this many complete base-point blocks per analysis
MIN_BLOCKS = 4
_NOT_GRID = ("variant", "batch", "design_point", "replicate", "catenary.irregularity.seed")


class SaltelliLayout:
    """What :func:`sobol_indices` needs to know of a Saltelli sweep.

    random_axes: the distribution axes' paths, in file order (the columns of Saltelli's matrix)
    n_base: base points N; grid: the grid axes' paths (the indices are computed per grid point)
    design: the design table (``variant``, optional ``design_point``, the parameters), in design order
    """

    def __init__(self, random_axes: list, n_base: int, grid: list, design: pd.DataFrame):
        self.random_axes, self.n_base, self.grid, self.design = random_axes, n_base, grid, design

    @property
    def block(self) -> int:
        """Rows of one base point's block: 2d + 2."""
        return 2 * len(self.random_axes) + 2


def _from_toml(text: str, design: pd.DataFrame, where: str) -> SaltelliLayout:
    spec = tomllib.loads(text)
    sampling = spec.get("sampling", {})
    if sampling.get("method") != "saltelli":
        raise ValueError(f"{where}: not a Saltelli sweep ([sampling] method = {sampling.get('method')!r}; "
                         "Sobol' indices need method = 'saltelli')")
    axes = [a for a in spec.get("axes", []) if isinstance(a, dict)]
    random_axes = [a["path"] for a in axes if "distribution" in a]
    grid = [a["path"] for a in axes if "distribution" not in a and a.get("path") in design.columns]
    return SaltelliLayout(random_axes, int(sampling["samples"]), grid, design)


def saltelli_layout(spec_or_sweep_dir) -> SaltelliLayout:
    """The :class:`SaltelliLayout` of a SweepSpec (:func:`warpcat.sweep.load_sweep` of a sweep file) or
    of a sweep directory (its ``variants.parquet`` and the spec text stored in it); ValueError if it is
    not a Saltelli sweep. (No sweep-file loading here: :mod:`warpcat.sweep.spec` imports the analysis.)"""
    if not hasattr(spec_or_sweep_dir, "sampling"):
        p = Path(os.fspath(spec_or_sweep_dir))
        if not p.is_dir():
            raise ValueError(f"{p}: a sweep directory or a SweepSpec (warpcat.sweep.load_sweep of a sweep file)")
        from warpcat.sweep.store import VARIANTS, read_metadata, read_variants

        design = read_variants(p)
        return _from_toml(read_metadata(p / VARIANTS).get("spec", ""), design, str(p))
    from warpcat.sweep.design import variants_table

    spec = spec_or_sweep_dir
    if spec.sampling is None or spec.sampling.method != "saltelli":
        raise ValueError(f"{spec.source}: not a Saltelli sweep (Sobol' indices need [sampling] method = 'saltelli')")
    return SaltelliLayout([a.path for a in spec.axes if a.kind == "distribution"], spec.sampling.samples,
                          [a.path for a in spec.axes if a.kind != "distribution"], variants_table(spec))


def _analyze(y: np.ndarray, layout: SaltelliLayout, num_resamples: int, conf_level: float, seed: int) -> dict:
    """S1, S1_conf, ST, ST_conf (arrays of d) of one response ``y`` in Saltelli order (n_blocks * (2d + 2))."""
    from SALib.analyze import sobol as salib_sobol

    d = len(layout.random_axes)
    problem = {"num_vars": d, "names": list(layout.random_axes), "bounds": [[0.0, 1.0]] * d}
    if not np.isfinite(y).all() or np.ptp(y) == 0.0:
        nan = np.full(d, np.nan)
        return {"S1": nan, "S1_conf": nan, "ST": nan, "ST_conf": nan}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # SALib warns about N not being a power of 2 after dropped blocks
        res = salib_sobol.analyze(problem, y, calc_second_order=True, num_resamples=num_resamples,
                                  conf_level=conf_level, seed=seed)
    return {k: np.asarray(res[k], float) for k in ("S1", "S1_conf", "ST", "ST_conf")}


def sobol_indices(results: pd.DataFrame, spec_or_sweep_dir, statistics: Optional[Sequence[str]] = None,
                  num_resamples: int = 1000, conf_level: float = 0.95, seed: int = 0) -> pd.DataFrame:
    """First-order and total Sobol' indices of every statistic on every random axis of a Saltelli sweep.

    results: one row per variant and pantograph (``variant``, ``status``, the statistics; ``pantograph``
        optional), e.g. :func:`warpcat.read_results` of the sweep directory
    spec_or_sweep_dir: the sweep (a SweepSpec, e.g. ``warpcat.sweep.load_sweep(file)``, or the sweep directory)
    statistics: the columns to analyse (default: every numeric statistic of
        :data:`warpcat.sweep.sweepspec.STATISTICS` in ``results``)
    num_resamples, conf_level, seed: SALib's bootstrap (resamples of the base points, the confidence
        level of the intervals, its random seed)

    Returns a DataFrame with the columns :data:`COLUMNS` (``S1_conf`` and ``ST_conf``: half-widths of
    the ``conf_level`` bootstrap intervals, the indices are dimensionless shares of the variance), then
    ``pantograph``, the grid axes (one analysis per grid point), ``n_base`` (complete base points
    used) and ``n_dropped`` (base points dropped for a failed variant, see the module docstring).
    A statistic that does not vary gives NaN indices.
    """
    from warpcat.sweep.sweepspec import STATISTICS

    layout = saltelli_layout(spec_or_sweep_dir)
    design = layout.design.sort_values("variant", kind="stable").reset_index(drop=True)
    res = results.copy()
    if "pantograph" not in res.columns:
        res["pantograph"] = 0
    if statistics is None:
        statistics = [c for c in STATISTICS if c in res.columns and pd.api.types.is_numeric_dtype(res[c])]
    missing = [c for c in statistics if c not in res.columns]
    if missing or not statistics:
        raise ValueError(f"the results have no statistic column {missing or 'of warpcat.sweep.STATISTICS'}")
    point = "design_point" if "design_point" in design.columns else "variant"
    keys = design[[point, *layout.grid]].drop_duplicates(point).reset_index(drop=True)
    ok = res["status"] == "ok" if "status" in res.columns else pd.Series(True, index=res.index)
    vals = res[["variant", "pantograph"]].copy()
    for c in statistics:
        vals[c] = pd.to_numeric(res[c], errors="coerce").astype(float).where(ok)
    if point == "design_point":
        vals = vals.merge(design[["variant", "design_point"]], on="variant", how="inner")
    # a design point is known only when all its replicates ran (NaN propagates through the mean)
    per_point = vals.groupby([point, "pantograph"])[list(statistics)].agg(lambda s: s.mean(skipna=False))
    rows = []
    groups = keys.groupby(layout.grid, sort=False, dropna=False) if layout.grid else [((), keys)]
    B = layout.block
    for gkey, gpoints in groups:
        ids = gpoints[point].to_numpy()
        if len(ids) != layout.n_base * B:
            raise ValueError(f"a grid point has {len(ids)} design points; Saltelli's scheme with N = {layout.n_base} "
                             f"and d = {len(layout.random_axes)} needs N (2d + 2) = {layout.n_base * B}")
        gvals = dict(zip(layout.grid, gkey if isinstance(gkey, tuple) else (gkey,)))
        for pan in sorted(vals["pantograph"].unique()):
            sub = per_point.xs(pan, level="pantograph").reindex(ids)
            for stat in statistics:
                Y = sub[stat].to_numpy(float).reshape(layout.n_base, B)
                complete = np.isfinite(Y).all(axis=1)
                n_ok = int(complete.sum())
                if n_ok < MIN_BLOCKS:
                    where = f" at {gvals}" if gvals else ""
                    raise ValueError(f"{stat}, pantograph {pan}{where}: {n_ok} of {layout.n_base} base points of "
                                     f"Saltelli's design are complete (every one of their {B} variants ok); at least "
                                     f"{MIN_BLOCKS} are needed")
                r = _analyze(Y[complete].ravel(), layout, num_resamples, conf_level, seed)
                for j, name in enumerate(layout.random_axes):
                    rows.append({"parameter": name, "statistic": stat, "S1": r["S1"][j], "S1_conf": r["S1_conf"][j],
                                 "ST": r["ST"][j], "ST_conf": r["ST_conf"][j], "pantograph": int(pan), **gvals,
                                 "n_base": n_ok, "n_dropped": layout.n_base - n_ok})
    cols = [*COLUMNS, "pantograph", *layout.grid, "n_base", "n_dropped"]
    out = pd.DataFrame(rows, columns=cols)
    out.attrs.update(conf_level=conf_level, num_resamples=num_resamples, n_base=layout.n_base)
    return out
