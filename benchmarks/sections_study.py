"""Issue 18's study: benchmark-55m-sections (three tension sections, two 3-span overlaps) at 250, 300 and
350 km/h, one batch; the contact-force statistics over each overlap beside those over ordinary spans,
the wall time, and a figure of the hand-over (each wire's force and the total over overlap 1):

    python benchmarks/sections_study.py --out docs/results/issue18_sections_cpu [--device cuda:0]

writes ``<out>.csv`` (one row per speed and window), ``<out>_handover.png`` and prints the table.
"""
from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np
import pandas as pd

import warpcat

#: the windows of the case (spans from 1): its two overlaps and ordinary spans of section 2 alone
WINDOWS = {"overlap 1 (spans 8-10)": (8, 10), "ordinary (spans 13-14)": (13, 14),
           "overlap 2 (spans 17-19)": (17, 19)}
COLUMNS = ["mean_N", "std_N", "stat_max_N", "stat_min_N", "actual_max_N", "actual_min_N", "loss_of_contact_percent",
           "max_uplift_mm", "crit_all_pass"]


def handover_figure(result, variant: int, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sx = result.support_x_m
    x0, x1 = sx[6], sx[11]  # overlap 1 with a span either side
    hx = result.head_x_m[variant, 0]
    on = (hx >= x0) & (hx <= x1)
    fig, ax = plt.subplots(figsize=(9, 4))
    ax.plot(hx[on], result.contact_force_N[variant, 0, on], "k", lw=1.0, label="total")
    for k in range(result.n_contact_wires):
        f = result.contact_force_wire_N[variant, 0, k, on]
        if np.any(f > 0):
            ax.plot(hx[on], f, lw=0.8, label=f"wire {k} (section {k + 1})")
    for s in sx[(sx >= x0) & (sx <= x1)]:
        ax.axvline(s, color="0.8", lw=0.5)
    ax.axvspan(sx[8], sx[9], color="0.93", label="hand-over span 9")
    ax.set_xlabel("position along the line [m]")
    ax.set_ylabel("contact force [N] (raw, 2 kHz samples)")
    ax.set_title(f"benchmark-55m-sections, overlap 1, {result.speed_kmh[variant]:g} km/h")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speeds", type=float, nargs="+", default=[250.0, 300.0, 350.0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    case = warpcat.load_case("benchmark-55m-sections")
    cases = [case.with_overrides({"scenario.speed_kmh": s}) for s in args.speeds]
    t0 = time.perf_counter()
    result = warpcat.simulate(cases, device=args.device)
    wall = time.perf_counter() - t0
    frames = []
    for name, window in WINDOWS.items():
        stats = warpcat.evaluate(result, window=window)
        stats.insert(0, "window", name)
        frames.append(stats)
    table = pd.concat(frames, ignore_index=True).sort_values(["speed_kmh", "window"])[["speed_kmh", "window"] + COLUMNS]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.out.with_suffix(".csv"), index=False)
    handover_figure(result, int(np.argmin(np.abs(np.asarray(args.speeds) - 300.0))),
                    args.out.with_name(args.out.name + "_handover.png"))
    mesh = result.statics[0].mesh
    print(f"{len(cases)} variants, {mesh.n_nodes} nodes, {mesh.n_contact_wires} contact wires, dt {result.dt_s:.3g} s, "
          f"layout {result.layout}{' (' + result.layout_note + ')' if result.layout_note else ''}; wall {wall:.1f} s "
          f"(statics {result.timings['statics_s']:.1f} s, dynamics {result.timings['dynamics_s']:.1f} s) on "
          f"{args.device} ({platform.processor() or platform.machine()})")
    print(table.to_string(index=False, float_format=lambda v: f"{v:.1f}"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
