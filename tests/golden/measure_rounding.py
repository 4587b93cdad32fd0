"""The rounding spread behind the tolerances of tests/test_validation.py's golden comparison.

    cd <repository root>
    PYTHONPATH=. python tests/golden/measure_rounding.py      # about 2 minutes on 2 cores

Each shipped validation case shortened (4 spans, 6 for wuguang so that both pantographs cross the
window; the case's own mesh, time step and speeds) is run three ways on the CPU: float32 with the
default layout (what ``warpcat validate`` runs), float32 with the variant-loop layout (other
kernels, and another summation order where the compiler vectorises differently) and float64.
It prints, per statistic, the largest absolute difference over the cases, speeds and pantographs,
in N (mm for the uplift) and relative to the value. float32 against float64 bounds what float32
rounding can do to a statistic: a CPU with another instruction set or compiler (fused multiply-add,
vector width) changes the float32 rounding of the same sums, by at most about the float32 error.
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import warpcat  # noqa: E402

COLS = ["mean_N", "std_N", "stat_max_N", "stat_min_N", "actual_max_N", "actual_min_N", "max_uplift_mm"]
SHORT = {"en50318-2002": (4, [2, 3]), "benchmark-55m": (4, [2, 3]), "wuguang": (6, [3, 4])}


def runs(name):
    spans, window = SHORT[name]
    case = warpcat.load_case(name).with_overrides({"catenary.spans": spans, "evaluation.analysis_spans": window})
    out = {}
    for speed in case.speeds_kmh:
        f32 = warpcat.evaluate(warpcat.simulate(case, speed))
        var = warpcat.evaluate(warpcat.simulate(case, speed, layout="variant"))
        f64 = warpcat.evaluate(warpcat.simulate(case.with_overrides({"scenario.precision": "float64"}), speed))
        out[speed] = (f32, var, f64)
    return out


def main():
    worst = {k: {c: (0.0, 0.0, "") for c in COLS} for k in ("float32 layouts", "float32-float64")}
    for name in SHORT:
        for speed, (f32, var, f64) in runs(name).items():
            for p in range(len(f32)):
                for c in COLS:
                    v = float(f32[c].iloc[p])
                    for key, other in (("float32 layouts", var), ("float32-float64", f64)):
                        d = abs(v - float(other[c].iloc[p]))
                        if d > worst[key][c][0]:
                            worst[key][c] = (d, d / abs(v), f"{name} {speed:g} p{p}")
                    print(f"{name:14s} {speed:5g} p{p} {c:14s} f32 {v:12.6f}  "
                          f"f32-variant {v - float(var[c].iloc[p]):+.2e}"
                          f"  f32-f64 {v - float(f64[c].iloc[p]):+.2e}", flush=True)
    for key, cols in worst.items():
        print(f"\nlargest |difference|, {key}:")
        for c, (d, rel, where) in cols.items():
            print(f"  {c:14s} {d:.2e} ({100 * rel:.4f} %)  {where}")


if __name__ == "__main__":
    main()
