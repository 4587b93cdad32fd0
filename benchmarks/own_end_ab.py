"""Side by side: a mixed-speed batch whose variants stop at their own end (the engine) against the
same batch run to the slowest variant's end by every variant (as before), on the CPU.

    python benchmarks/own_end_ab.py [--speeds 250,283,317,350] [--repeat 3]

The 3-span test line (float32, chain layout, one thread); prints the dynamics time of both and
the work ratio expected from the steps (sum of own steps against variants x the longest).
"""
import argparse
import sys
import time

import numpy as np
import warp as wp

sys.path.insert(0, ".")  # run from the repository root
from tests.conftest import small_benchmark  # noqa: E402
from warpcat.engine import Batch, _init_warp  # noqa: E402
from warpcat.model.system import build_system  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--speeds", default="250,283,317,350")
ap.add_argument("--repeat", type=int, default=3)
args = ap.parse_args()
_init_warp()
case = small_benchmark()
systems = [build_system(case.with_overrides({"scenario.speed_kmh": float(v)})) for v in args.speeds.split(",")]


def run(own_end: bool) -> float:
    b = Batch(systems, "cpu")
    if not own_end:  # every variant runs to the batch's end
        b.model["end_step"] = wp.array(np.full(len(systems), b.n_steps), dtype=int, device="cpu")
    t = time.perf_counter()
    b.run(threads=1)
    return time.perf_counter() - t


Batch(systems, "cpu").run(threads=1)  # warm-up (kernel load)
own = min(run(True) for _ in range(args.repeat))
full = min(run(False) for _ in range(args.repeat))
b = Batch(systems, "cpu")
work = (b.own_samples.sum() / (len(systems) * b.n_samples))
print(f"speeds {args.speeds} km/h: own ends {own:.3f} s, all to the longest {full:.3f} s, "
      f"ratio {full / own:.2f} (steps: {1 / work:.2f})")
