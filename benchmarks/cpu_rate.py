"""The CPU layouts' rates of one package version, best of several repeats in one process, for
side-by-side comparisons of two versions (issue 17): prints one JSON line.

The chain layout's full run of the quick benchmark-55m line (3 spans, 0.5 m; dynamics, best of 8),
the variant loop's step rate (best of 4) and a batch of 4 variants on 2 threads (best of 3). A
shared 2-core machine's speed changes by tens of percent from one minute to the next, so the two
versions alternate, each in its own process, and the best of each is compared:

    for i in 1 2 3 4 5; do PYTHONPATH=BASE python benchmarks/cpu_rate.py base
                           PYTHONPATH=. python benchmarks/cpu_rate.py new; done
"""
import json
import sys

import warpcat
from warpcat.bench.run import QUICK_OVERRIDES, measure_steps

tag = sys.argv[1] if len(sys.argv) > 1 else ""
case = warpcat.load_case("benchmark-55m").with_overrides({"scenario.speed_kmh": 320.0, **QUICK_OVERRIDES})
warpcat.simulate(case, threads=1)  # warm-up: the kernels loaded
chain = [warpcat.simulate(case, threads=1).timings["dynamics_s"] for _ in range(8)]
variant = [measure_steps("variant loop", dict(QUICK_OVERRIDES), 1, 300, "cpu", layout="variant").runs_per_s
           for _ in range(4)]
batch2 = [measure_steps("cpu cores", dict(QUICK_OVERRIDES), 4, 800, "cpu", threads=2).runs_per_s for _ in range(3)]
print(json.dumps({"tag": tag, "chain_quick_full_dyn_s": min(chain), "chain_all": chain,
                  "variant_runs_s": max(variant), "batch4_2thr_runs_s": max(batch2)}), flush=True)
