"""CPU A/B of the chain layout (warpcat.engine.chain) against the variant-loop kernel (issue 6).

Workload: the full benchmark-55m line (10 spans, 0.25 m elements, 4402 nodes) at 320 km/h, one
variant. Both layouts' steppers advance their own Batch of the same system in the same process, alternating,
``--steps`` steps per launch after a warm-up launch; the best of ``--repeats`` is kept. The full-run
estimate is time per step x the run's steps (123,740). Pin it to a free core:

    taskset -c 0 python benchmarks/cpu_chain_ab.py [--precision float32,float64] [--json out.json]

Also prints the machine load (1-minute load average) before and after, and whether the two kernels'
states agree bit for bit after the timed steps. ``--configs`` adds chain-layout variants to the A/B:
width:lag pairs (block width W in nodes, blocks by which pass 2 follows pass 1), e.g. 16:1,32:2, each
a ``LayoutOptions(chain_width=W, chain_lag=lag)``.
"""
import argparse
import json
import os
import platform
import time

import numpy as np
import warp as wp

import warpcat
from warpcat.engine import Batch, LayoutOptions, init_warp, make_stepper
from warpcat.engine.chain import ChainStepper
from warpcat.model.system import build_system


def load() -> float:
    return os.getloadavg()[0]


def timed(fn) -> float:
    t = time.perf_counter()
    fn()
    wp.synchronize()
    return time.perf_counter() - t


def measure(precision: str, steps: int, repeats: int, configs) -> dict:
    case = warpcat.load_case("benchmark-55m").with_overrides(
        {"scenario.speed_kmh": 320.0, "scenario.precision": precision})
    system = build_system(case)
    base = Batch([system], "cpu")
    runs = {"variant loop": make_stepper(base, "variant", LayoutOptions()).advance}
    batches = {"variant loop": base}
    for width, lag in configs:
        b = Batch([system], "cpu")
        stepper = ChainStepper(b, LayoutOptions(chain_width=width, chain_lag=lag))
        name = f"chain W={stepper.W} lag={stepper.lag}"
        runs[name], batches[name] = stepper.advance, b
    for adv in runs.values():  # warm-up: compile or load the kernels, touch the memory
        adv(0, 2)
    wp.synchronize()
    load0 = load()
    times = {k: [] for k in runs}
    for r in range(repeats):
        for k, adv in runs.items():
            times[k].append(timed(lambda: adv(2 + r * steps, steps)))
    load1 = load()
    ref = base.state.u.numpy()
    n_steps = system.n_steps
    out = dict(precision=precision, nodes=system.statics.mesh.n_nodes, steps_timed=steps, repeats=repeats,
               steps_full_run=n_steps, load_before=load0, load_after=load1, kernels=[])
    t0 = min(times["variant loop"]) / steps
    for k in runs:
        t = min(times[k]) / steps
        same = bool(np.array_equal(ref, batches[k].state.u.numpy()))
        out["kernels"].append(dict(kernel=k, us_per_step=t * 1e6, full_run_s=t * n_steps, speedup=t0 / t,
                                   all_us_per_step=[x / steps * 1e6 for x in times[k]], same_state=same))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--precision", default="float32,float64")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--configs", default="0:0", help="chain layouts as width:lag (0: the default), comma-separated")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    init_warp()
    configs = [tuple(int(x) for x in c.split(":")) for c in args.configs.split(",")]
    try:
        cores = sorted(os.sched_getaffinity(0))
    except AttributeError:
        cores = []
    print(f"host {platform.processor() or platform.machine()}, {os.cpu_count()} cores, this process on {cores}, "
          f"Warp {wp.config.version}, mode {wp.config.mode}")
    report = dict(host=platform.processor() or platform.machine(), cores=cores, warp=wp.config.version,
                  created=time.strftime("%Y-%m-%dT%H:%M:%S%z"), results=[])
    for precision in args.precision.split(","):
        res = measure(precision, args.steps, args.repeats, configs)
        report["results"].append(res)
        print(f"\n{precision}: benchmark-55m, {res['nodes']} nodes, 320 km/h, {res['steps_timed']} steps, best of "
              f"{res['repeats']}; load {res['load_before']:.2f} -> {res['load_after']:.2f}")
        print(f"  {'kernel':24s} {'us/step':>9s} {'full run [s]':>13s} {'speed-up':>9s}  same state")
        for k in res["kernels"]:
            print(f"  {k['kernel']:24s} {k['us_per_step']:9.2f} {k['full_run_s']:13.2f} {k['speedup']:8.2f}x  "
                  f"{k['same_state']}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(report, f, indent=1)


if __name__ == "__main__":
    main()
