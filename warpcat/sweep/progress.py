"""What a sweep shows while it runs and when it ends: the progress bar and the end-of-sweep report."""
from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Optional

import pandas as pd

__all__ = ["progress_bar", "PlainProgress", "format_report"]


class PlainProgress:
    """A progress line on stderr when tqdm is not installed (same methods as the tqdm bar used here)."""

    def __init__(self, total: int, initial: int, disable: bool):
        self.total, self.n, self.disable = total, initial, disable
        self.start = self.last = time.perf_counter()
        self.postfix = ""

    def update(self, x: float) -> None:
        self.n += x
        self.refresh()

    def set_postfix_str(self, text: str, refresh: bool = True) -> None:
        self.postfix = text

    def refresh(self) -> None:
        now = time.perf_counter()
        if self.disable or (now - self.last < 1.0 and self.n < self.total):
            return
        self.last = now
        el = now - self.start
        rate = self.n / el if el > 0 else 0.0
        eta = (self.total - self.n) / rate if rate > 0 else float("nan")
        print(f"\r{self.n:.0f}/{self.total} variants, {el:.0f} s, {rate:.2f} variants/s, ETA {eta:.0f} s"
              f"{', ' + self.postfix if self.postfix else ''}", end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        if not self.disable:
            print(file=sys.stderr)


def progress_bar(total: int, initial: int, enabled: bool):
    """A progress bar of ``total`` variants on stderr starting at ``initial`` (tqdm if installed, else
    :class:`PlainProgress`); ``enabled=False`` shows nothing."""
    try:
        from tqdm.auto import tqdm
    except ImportError:  # tqdm is optional: a plain progress line instead
        return PlainProgress(total, initial, not enabled)
    return tqdm(total=total, initial=initial, unit="variant", disable=not enabled, file=sys.stderr,
                dynamic_ncols=True, smoothing=0.1,
                bar_format="{l_bar}{bar}| {n:.0f}/{total_fmt} variants [{elapsed}<{remaining}, {rate_fmt}{postfix}]")


def time_budget(reports: list, wall_s: float) -> dict:
    """Where the wall time of a run went, from the reports of the batches it ran (their ``timings``):
    the sums of statics, dynamics (the engine: the device's busy time) and evaluation [s], the wall
    time [s] and ``device_busy_fraction`` = dynamics / wall (with several workers the sum over them,
    which may exceed 1). The manifest's ``run`` entry; issue 20's "device idle < 10 % of the wall"."""
    sums = {k: 0.0 for k in ("statics_s", "dynamics_s", "evaluation_s")}
    for r in reports:
        for k in sums:
            sums[k] += float(r.get("timings", {}).get(k, 0.0))
    busy = sums["dynamics_s"] / wall_s if wall_s > 0 else None
    return {"batches_run": len(reports), "wall_s": round(wall_s, 3), **{k: round(v, 3) for k, v in sums.items()},
            "device_busy_fraction": None if busy is None else round(busy, 4)}


def format_report(summary: pd.DataFrame, wall_s: float, n_run: int, n_skipped: int, out_dir,
                  n_run_variants: int = 0, budget: Optional[dict] = None) -> str:
    """The end-of-sweep summary: counts by status, wall time, throughput, where the time went
    (``budget``: :func:`time_budget`), files."""
    if summary.empty:
        return f"no results in {out_dir}"
    per_variant = summary.drop_duplicates("variant")
    counts = per_variant["status"].value_counts()
    n = len(per_variant)
    ok = int(counts.get("ok", 0))
    failed = ", ".join(f"{int(c)} {s}" for s, c in counts.items() if s != "ok")
    lines = [f"{n} variants in {summary['batch'].nunique()} batches: {ok} ok"
             + (f", {n - ok} failed ({failed})" if n > ok else "")]
    ran = f"{n_run} batches run" + (f", {n_skipped} already complete (resumed)" if n_skipped else "")
    lines.append(f"{ran}; wall {wall_s:.1f} s" + (f" ({n_run_variants / wall_s:.2f} variants/s)"
                                                   if wall_s > 0 and n_run_variants else ""))
    if budget and budget.get("device_busy_fraction") is not None and budget["batches_run"]:
        lines.append(f"engine {budget['dynamics_s']:.1f} s ({100 * budget['device_busy_fraction']:.0f} % of the wall), "
                     f"statics {budget['statics_s']:.1f} s, evaluation {budget['evaluation_s']:.1f} s "
                     "(sums over the batches run; in-process, one batch's statics and evaluation may overlap "
                     "another's engine)")
    if n > ok:
        bad = per_variant[per_variant["status"] != "ok"].head(5)
        for _, r in bad.iterrows():
            lines.append(f"  variant {r['variant']}: {r['status']}: {r['message']}")
        if n - ok > 5:
            lines.append(f"  ... and {n - ok - 5} more (see the summary's status and message columns)")
    if "crit_all_pass" in summary and ok:
        good = summary[summary["status"] == "ok"]
        lines.append(f"criteria met (all) by {int(good['crit_all_pass'].fillna(False).sum())} of {len(good)} "
                     "variant-pantograph rows")
    lines.append(f"wrote {out_dir}/variants.parquet, summary/, manifest.json"
                 + (", timeseries/" if (Path(out_dir) / "timeseries").is_dir() else ""))
    return "\n".join(lines)
