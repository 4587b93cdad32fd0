"""``warpcat compare A B``: the statistics of two results side by side, their differences, and an overlay
of the contact force of two runs.

A result is a run directory (``warpcat run``: ``statistics.parquet``, ``contact.parquet``), a sweep
directory (``warpcat sweep``: ``manifest.json``, its summary) or a validation JSON (``warpcat validate
--json``: one row per compared statistic). Rows are matched on the pantograph (two runs), on variant and
pantograph (two sweeps), or on pantograph and speed (any other pair). Differences are B − A.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np
import pandas as pd

from warpcat.errors import InputError

__all__ = ["Side", "STATISTICS", "load_side", "compare", "format_comparison", "contact_overlay_figure"]

#: the compared statistics (columns of :func:`warpcat.evaluate`) and their units
STATISTICS = (("mean_N", "N"), ("std_N", "N"), ("stat_max_N", "N"), ("stat_min_N", "N"), ("actual_max_N", "N"),
              ("actual_min_N", "N"), ("max_uplift_mm", "mm"), ("vertical_range_mm", "mm"),
              ("loss_of_contact_percent", "%"))
#: the pantograph names of a validation JSON and their numbers (0 = front)
_PANTOGRAPHS = {"single": 0, "front": 0, "rear": 1}
_WHAT = ("a run directory (warpcat run: statistics.parquet), a sweep directory (warpcat sweep: manifest.json) "
         "or a validation JSON (warpcat validate --json)")


@dataclass
class Side:
    """One compared result: kind ("run", "sweep" or "validation"), path, statistics (one row per variant
    and pantograph: ``variant, pantograph, speed_kmh`` and the :data:`STATISTICS` it has), and the
    contact table of a run (None otherwise)."""

    kind: str
    path: Path
    stats: pd.DataFrame
    contact: Optional[pd.DataFrame] = None


def _validation_stats(path: Path, field: str) -> pd.DataFrame:
    """The statistics of a validation JSON (rows of :func:`warpcat.validate.rows_as_json`), by label."""
    from warpcat.validate import STATS

    col_of = {label: col for _, col, _, label in STATS}
    try:
        rows = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise InputError("<command line>", field, str(path), f"{_WHAT}; this file is not readable JSON ({e})") from None
    if not isinstance(rows, list) or not all(isinstance(r, dict) and {"statistic", "value"} <= set(r) for r in rows):
        raise InputError("<command line>", field, str(path), f"{_WHAT}; this JSON is not a list of validation rows")
    table: dict = {}
    for r in rows:
        col = col_of.get(r["statistic"])
        if col is None or r.get("pantograph") not in _PANTOGRAPHS:
            continue  # e.g. "uplift vs measured": a reference, not a statistic of the run
        key = (_PANTOGRAPHS[r["pantograph"]], float(r["speed_kmh"]))
        table.setdefault(key, {"variant": 0, "pantograph": key[0], "speed_kmh": key[1]})[col] = float(r["value"])
    return pd.DataFrame(list(table.values()))


def load_side(path, field: str = "A") -> Side:
    """The result at ``path``, or an InputError naming ``field`` when it is none of the three kinds."""
    p = Path(path)
    if p.is_dir() and (p / "statistics.parquet").is_file():
        contact = pd.read_parquet(p / "contact.parquet") if (p / "contact.parquet").is_file() else None
        return Side("run", p, pd.read_parquet(p / "statistics.parquet"), contact)
    if p.is_dir() and (p / "manifest.json").is_file():
        from warpcat.sweep.store import read_summary

        return Side("sweep", p, read_summary(p))
    if p.is_file() and p.suffix.lower() == ".json":
        return Side("validation", p, _validation_stats(p, field))
    what = "does not exist" if not p.exists() else ("is a directory without statistics.parquet or manifest.json"
                                                    if p.is_dir() else "is a file that is not a .json")
    raise InputError("<command line>", field, str(p), f"{_WHAT}; this {what}")


def _keys(a: Side, b: Side) -> list[str]:
    if a.kind == b.kind == "run":
        return ["pantograph"]
    if a.kind == b.kind == "sweep":
        return ["variant", "pantograph"]
    return ["pantograph", "speed_kmh"]


def compare(a: Side, b: Side) -> pd.DataFrame:
    """One row per matched (keys, statistic): ``statistic, unit, A, B, difference`` (B − A) and
    ``relative_percent`` (100 (B − A) / |A|, NaN where A is 0). An InputError when no row matches."""
    keys = _keys(a, b)
    stats = [(c, u) for c, u in STATISTICS if c in a.stats and c in b.stats]
    sa, sb = a.stats.copy(), b.stats.copy()
    if "speed_kmh" in keys:  # speeds from different files: matched to the km/h's thousandth
        sa["speed_kmh"], sb["speed_kmh"] = sa["speed_kmh"].round(3), sb["speed_kmh"].round(3)
    merged = sa.merge(sb, on=keys, suffixes=("_A", "_B"))
    if merged.empty or not stats:
        speeds = lambda s: ", ".join(f"{v:g}" for v in sorted(set(s.stats.get("speed_kmh", []))))  # noqa: E731
        raise InputError("<command line>", "B", str(b.path),
                         f"a result with rows to match those of {a.path} on {', '.join(keys)} (A: speeds {speeds(a)} "
                         f"km/h, pantographs {sorted(set(a.stats.get('pantograph', [])))}; B: speeds {speeds(b)} "
                         f"km/h, pantographs {sorted(set(b.stats.get('pantograph', [])))}); none match")
    rows = []
    for _, m in merged.iterrows():
        for col, unit in stats:
            va, vb = float(m[f"{col}_A"]), float(m[f"{col}_B"])
            rel = 100.0 * (vb - va) / abs(va) if va != 0 else np.nan
            rows.append({**{k: m[k] for k in keys}, "statistic": col, "unit": unit, "A": va, "B": vb,
                         "difference": vb - va, "relative_percent": rel})
    return pd.DataFrame(rows)


def format_comparison(a: Side, b: Side, table: pd.DataFrame) -> str:
    """The comparison as text: every row for runs and validations; for sweeps (many variants) per
    statistic the number of matched rows, the mean and the largest difference and where it is."""
    head = f"A: {a.path} ({a.kind})\nB: {b.path} ({b.kind})\ndifference = B - A\n"
    if "variant" not in table:
        return head + table.to_string(index=False, float_format=lambda v: f"{v:.2f}")
    out = []
    for col, g in table.groupby("statistic", sort=False):
        worst = g.loc[g["difference"].abs().idxmax()]
        out.append({"statistic": col, "unit": g["unit"].iloc[0], "rows": len(g),
                    "mean_difference": g["difference"].mean(), "largest_difference": worst["difference"],
                    "at_variant": int(worst["variant"]), "at_pantograph": int(worst["pantograph"])})
    return head + pd.DataFrame(out).to_string(index=False, float_format=lambda v: f"{v:.2f}")


def contact_overlay_figure(a: Side, b: Side):
    """A matplotlib Figure: the contact force of both runs (filtered where both runs wrote it, else raw)
    against the position, one line per run and pantograph. Only for two runs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # the same channel of both: the filtered force where both runs wrote it, else the raw one
    both = all("contact_force_filtered_N" in s.contact for s in (a, b))
    col, kind = ("contact_force_filtered_N", "filtered") if both else ("contact_force_N", "raw")
    fig, ax = plt.subplots(figsize=(11, 5), dpi=110)
    for side, label, style in ((a, "A", "-"), (b, "B", "--")):
        c = side.contact[side.contact["variant"] == side.contact["variant"].iloc[0]]
        for p, g in c.groupby("pantograph"):
            ax.plot(g["x_m"], g[col], style, lw=1.2, label=f"{label}: {side.path.name}, pantograph {p}")
    ax.set_xlabel("position x [m]")
    ax.set_ylabel(f"contact force, {kind} [N]")
    ax.set_title(f"contact force: A = {a.path.name}, B = {b.path.name}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig
