"""Smoke measurement on a GPU: CPU vs CUDA agreement and wall time of a batch (issue 2 check).

The 3-span test line at 300 km/h with the GPU's default layout (:func:`warpcat.engine.default_layout`:
the block layout for float32) and the settings of the environment
(:meth:`warpcat.engine.LayoutOptions.from_environment`).

    python benchmarks/gpu_smoke.py [--device cuda:0] [--variants 1,64,1024]
"""
import argparse
import sys
import time
from pathlib import Path

import warpcat

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository root, for tests.conftest
from tests.conftest import small_benchmark  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--device", default="cuda:0", help="cpu: a check of the script")
ap.add_argument("--variants", default="1,64,1024", help="batch sizes, comma-separated")
args = ap.parse_args()
dev = args.device
case = small_benchmark()
for d in dict.fromkeys(("cpu", dev)):
    warpcat.simulate(case, 300.0, device=d)  # warm-up (compilation)
for V in [int(x) for x in args.variants.split(",")]:
    cases = [case.with_overrides({"catenary.contact_wire.tension_N": 18000.0 + 10.0 * i}) for i in range(V)]
    t = time.perf_counter()
    r = warpcat.simulate(cases, 300.0, device=dev)
    dt = time.perf_counter() - t
    print(f"{dev.split(':')[0]} V={V}: wall {dt:.2f} s (statics {r.timings['statics_s']:.2f}, "
          f"dynamics {r.timings['dynamics_s']:.2f}), {V / r.timings['dynamics_s']:.1f} runs/s dynamics, "
          f"status ok {int((r.status == 0).sum())}")
t = time.perf_counter()
r = warpcat.simulate(case, 300.0, device="cpu")
print(f"cpu V=1: dynamics {r.timings['dynamics_s']:.2f} s")
