"""Full-run time against spans and element length from a `warpcat bench --json` report -> PNG,
with the expected growth drawn through the first point (spans^2: the line and the run both grow;
h^-2: nodes and the inverse stable step both grow).

    python benchmarks/plot_cost_growth.py docs/results/bench_cpu.json docs/performance_cost_growth.png
"""
import json
import sys

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

rows = json.load(open(sys.argv[1]))["rows"]
fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.8))
for ax, workload, key, power, label in ((a, "spans", "spans", 2, "spans"),
                                         (b, "mesh", "element_length_m", -2, "element length [m]")):
    sel = sorted((r for r in rows if r["workload"] == workload), key=lambda r: r[key])
    x = np.array([r[key] for r in sel], float)
    t = np.array([r["full_run_dynamics_s"] for r in sel], float)
    ax.loglog(x, t, "o-", label="measured (extrapolated from the step rate)")
    ax.loglog(x, t[0] * (x / x[0]) ** power, "k:", label=f"expected: {label}$^{{{power}}}$")
    ax.set_xlabel(label)
    ax.set_ylabel("full-run dynamics [s]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
fig.suptitle(f"benchmark-55m at 320 km/h, one variant, {json.load(open(sys.argv[1]))['device']}", fontsize=10)
fig.tight_layout()
fig.savefig(sys.argv[2], dpi=120)
