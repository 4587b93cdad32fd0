"""Issue 19's study: how sigma, Fm+3sigma and the EN 50367 pass probability of benchmark-55m change
with the dropper-length tolerance (0, 5, 10 mm) at 300 and 320 km/h, N seeded replicates each.

Every replicate is its own line (form-finding, then the droppers' errors, then the line as built).
A tolerance of 0 is one line: it runs once and stands for all its replicates. Results go to
``--out`` (a Parquet file, rewritten whole after every batch) and a table is printed at the end:

    python benchmarks/tolerance_study.py --replicates 64 --out out/tolerance_study.parquet [--device cuda:0]
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import pandas as pd

import warpcat
from warpcat.analysis import wilson_interval


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--replicates", type=int, default=64)
    ap.add_argument("--speeds", type=float, nargs="+", default=[300.0, 320.0])
    ap.add_argument("--tolerances-mm", type=float, nargs="+", default=[0.0, 5.0, 10.0])
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    base = warpcat.load_case("benchmark-55m")
    jobs = []
    for speed in args.speeds:
        for tol in args.tolerances_mm:
            for rep in range(1 if tol == 0 else args.replicates):
                jobs.append((speed, tol, rep))
    rows = []
    t0 = time.perf_counter()
    for start in range(0, len(jobs), args.batch):
        chunk = jobs[start:start + args.batch]
        cases = [base.with_overrides({"scenario.speed_kmh": s, "catenary.irregularity.seed": 1000 + r,
                                      "catenary.irregularity.dropper_length_std_m": t / 1000.0})
                 for s, t, r in chunk]
        table = warpcat.evaluate(warpcat.simulate(cases, device=args.device))
        for (s, t, r), (_, row) in zip(chunk, table.iterrows()):
            rows.append(dict(row, speed_kmh=s, tolerance_mm=t, replicate=r))
        frame = pd.DataFrame(rows)
        tmp = args.out.with_suffix(".tmp")
        args.out.parent.mkdir(parents=True, exist_ok=True)
        frame.to_parquet(tmp)
        os.replace(tmp, args.out)
        print(f"{len(rows)}/{len(jobs)} runs, {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    wall = time.perf_counter() - t0
    frame = pd.DataFrame(rows)
    print(f"wall time {wall:.0f} s on {args.device} for {len(jobs)} runs")
    print(summarise(frame, args.replicates).to_string(index=False))
    return 0


def summarise(frame: pd.DataFrame, replicates: int) -> pd.DataFrame:
    out = []
    for (speed, tol), g in frame.groupby(["speed_kmh", "tolerance_mm"]):
        n = replicates if tol == 0 else len(g)
        g = g if tol > 0 else pd.concat([g] * n)  # one line stands for its identical replicates
        fm3 = g["mean_N"] + 3 * g["std_N"]
        row = dict(speed_kmh=speed, tolerance_mm=tol, n=n, mean_N=g["mean_N"].mean(),
                   std_mean=g["std_N"].mean(), std_q05=g["std_N"].quantile(0.05), std_q95=g["std_N"].quantile(0.95),
                   fm3s_mean=fm3.mean(), fm3s_q05=fm3.quantile(0.05), fm3s_q95=fm3.quantile(0.95),
                   uplift_q95_mm=g["max_uplift_mm"].quantile(0.95))
        for column in [c for c in g.columns if c.startswith("crit_") and c.endswith("_pass")]:
            ok = g[column].astype(bool)
            lo, hi = (float(b) for b in wilson_interval(int(ok.sum()), n))
            name = column[len("crit_"):-len("_pass")]
            row.update({f"p_{name}": ok.mean(), f"p_{name}_lo": lo, f"p_{name}_hi": hi})
        out.append(row)
    return pd.DataFrame(out)


if __name__ == "__main__":
    sys.exit(main())
