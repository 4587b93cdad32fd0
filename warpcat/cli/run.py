"""``warpcat run CASE --out DIR``: simulate a case and write the recorded channels and the statistics
to Parquet (contact, uplift, droppers, statistics)."""
from __future__ import annotations

import sys
import time
from pathlib import Path

from warpcat.cli.common import (add_overwrite, add_simulation, add_solver, case_from_args, positive, progress_printer,
                                result_dir)
from warpcat.engine import LAYOUTS
from warpcat.io.atomic import write_parquet
from warpcat.io.outdir import RUN_FILES


def cmd_run(args) -> int:
    import warpcat

    case = case_from_args(args, **{"scenario.element_length_m": positive("--element-length", args.element_length),
                                   "scenario.precision": args.precision,
                                   "scenario.pantographs": positive("--pantographs", args.pantographs, True)})
    target = result_dir(args, RUN_FILES, "warpcat run")  # refused or unwritable: before the simulation
    speed = args.speed if args.speed is not None else case.scenario.speed_kmh
    t0 = time.perf_counter()
    res = warpcat.simulate(case, speed, device=args.device, solver=args.solver, layout=args.layout,
                           progress=progress_printer(f"{case.name} {speed:g} km/h ({args.solver})"))
    wall = time.perf_counter() - t0
    if res.status[0] != 0:
        where = res.failure_where[0] if res.failure_where else ""
        print(f"error: the simulation became unstable at t = {res.failure_time_s[0]:.4f} s"
              f"{', ' + where if where else ''}", file=sys.stderr)
        return 1
    stats = warpcat.evaluate(res)
    out = target.path
    meta = dict(version=warpcat.__version__, case=case.name, speed_kmh=speed, device=args.device, solver=args.solver,
                dt_s=res.dt_s, element_length_m=case.scenario.element_length_m,
                created=time.strftime("%Y-%m-%dT%H:%M:%S%z"))

    def write(tmp: Path) -> None:
        for name, df in zip(RUN_FILES, (res.contact(), res.uplift(), res.droppers(), stats)):
            write_parquet(df, tmp / name, meta)

    target.write(write)  # the directory as a whole: the old result or the new one, never a mix
    cols = ["pantograph", "mean_N", "std_N", "stat_max_N", "stat_min_N", "actual_max_N", "actual_min_N",
            "max_uplift_mm", "loss_of_contact_percent"]
    print(stats[cols].to_string(index=False, float_format=lambda v: f"{v:.1f}"))
    print(f"dt = {res.dt_s:.3g} s, element {case.scenario.element_length_m} m, "
          f"wall {wall:.1f} s (statics {res.timings['statics_s']:.2f} s, dynamics {res.timings['dynamics_s']:.1f} s); "
          f"wrote {out}/contact.parquet, uplift.parquet, droppers.parquet, statistics.parquet")
    return 0


def add_parser(sub) -> None:
    """Register the ``run`` subcommand on the argparse subparsers ``sub``."""
    r = sub.add_parser("run", help="simulate a case and write the recorded channels to Parquet")
    add_simulation(r, "output directory", "wire element length [m]")
    r.add_argument("--precision", choices=["float32", "float64"])
    r.add_argument("--pantographs", type=int)
    add_solver(r)
    add_overwrite(r, "the result in the output directory")
    r.add_argument("--layout", choices=LAYOUTS,
                   help="the engine's kernel layout (default: chain on the CPU; on GPUs block for float32 "
                        "lines that fit, else gather; docs/engine.md)")
    r.set_defaults(func=cmd_run)
