"""Runs per second against batch size from a gpu_layouts.json (benchmarks/gpu_layouts.py) -> PNG.

    python benchmarks/plot_batch_scaling.py docs/results/gpu_layouts_h200.json docs/performance_batch.png
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

rows = [r for r in json.load(open(sys.argv[1])) if r.get("check") == "batch"]
V = [r["variants"] for r in rows]
fig, ax = plt.subplots(figsize=(6, 4))
ax.loglog(V, [r["runs_per_s"] for r in rows], "o-", label="gather layout (measured step rate)")
ax.axhline(100, color="C3", ls=":", label="issue 6 target, 100 runs/s")
ax.set_xlabel("variants per batch")
ax.set_ylabel("full benchmark-55m runs per second")
ax.set_title(sys.argv[3] if len(sys.argv) > 3 else "GPU throughput against batch size")
ax.grid(True, which="both", alpha=0.3)
ax.legend()
fig.tight_layout()
fig.savefig(sys.argv[2], dpi=120)
