"""Side by side: a mixed-speed batch whose variants stop at their own end (the engine) against the
same batch run to the slowest variant's end by every variant (as before), on the CPU.

    python benchmarks/own_end_ab.py [--speeds 250,283,317,350] [--repeat 3]

The 3-span test line (float32, chain layout, one thread: ``LayoutOptions(cpu_threads=1)``); prints
the dynamics time of both and the work ratio expected from the steps (sum of own steps against
variants x the longest). "As before": every variant's ``schedule.end_step`` set to the batch's end.
"""
import argparse
import sys
import time
from pathlib import Path

import numpy as np
import warp as wp

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository root, for tests.conftest
from tests.conftest import small_benchmark  # noqa: E402
from warpcat.engine import Batch, LayoutOptions, init_warp, make_stepper, run_to_end  # noqa: E402
from warpcat.model.system import build_system  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--speeds", default="250,283,317,350")
ap.add_argument("--repeat", type=int, default=3)
args = ap.parse_args()
init_warp()
options = LayoutOptions.from_environment(cpu_threads=1)
case = small_benchmark()
systems = [build_system(case.with_overrides({"scenario.speed_kmh": float(v)})) for v in args.speeds.split(",")]


def run(own_end: bool) -> float:
    b = Batch(systems, "cpu")
    if not own_end:  # every variant runs to the batch's end
        b.schedule.end_step = wp.array(np.full(len(systems), b.n_steps), dtype=int, device="cpu")
    stepper = make_stepper(b, options=options)
    t = time.perf_counter()
    run_to_end(stepper)
    return time.perf_counter() - t


run_to_end(make_stepper(Batch(systems, "cpu"), options=options))  # warm-up (kernel load)
own = min(run(True) for _ in range(args.repeat))
full = min(run(False) for _ in range(args.repeat))
b = Batch(systems, "cpu")
work = (b.own_samples.sum() / (len(systems) * b.n_samples))
print(f"speeds {args.speeds} km/h: own ends {own:.3f} s, all to the longest {full:.3f} s, "
      f"ratio {full / own:.2f} (steps: {1 / work:.2f})")
