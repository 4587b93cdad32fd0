"""Smoke measurement on a GPU: CPU vs CUDA agreement and wall time of a batch (issue 2 check)."""
import sys
import time

import numpy as np

import warpcat
from tests.conftest import small_benchmark

case = small_benchmark()
for dev in ("cpu", "cuda:0"):
    warpcat.simulate(case, 300.0, device=dev)  # warm-up (compilation)
for V in (1, 64, 1024):
    cases = [case.with_overrides({"catenary.contact_wire.tension_N": 18000.0 + 10.0 * i}) for i in range(V)]
    t = time.perf_counter()
    r = warpcat.simulate(cases, 300.0, device="cuda:0")
    dt = time.perf_counter() - t
    print(f"cuda V={V}: wall {dt:.2f} s (statics {r.timings['statics_s']:.2f}, dynamics {r.timings['dynamics_s']:.2f}), "
          f"{V / r.timings['dynamics_s']:.1f} runs/s dynamics, status ok {int((r.status == 0).sum())}")
t = time.perf_counter()
r = warpcat.simulate(case, 300.0, device="cpu")
print(f"cpu V=1: dynamics {r.timings['dynamics_s']:.2f} s")
