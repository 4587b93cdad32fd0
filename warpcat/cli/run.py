"""``warpcat run CASE --out DIR``: simulate a case and write the recorded channels and the statistics
to Parquet (contact, uplift, droppers, statistics)."""
from __future__ import annotations

import sys
import time
from pathlib import Path

from warpcat.cli.common import add_simulation, add_solver, case_from_args, progress_printer
from warpcat.engine import LAYOUTS
from warpcat.io.atomic import write_parquet


def cmd_run(args) -> int:
    import warpcat

    case = case_from_args(args, **{"scenario.element_length_m": args.element_length or None,
                                   "scenario.precision": args.precision or None,
                                   "scenario.pantographs": args.pantographs or None})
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
    out = Path(args.out)
    meta = dict(version=warpcat.__version__, case=case.name, speed_kmh=speed, device=args.device, solver=args.solver,
                dt_s=res.dt_s, element_length_m=case.scenario.element_length_m,
                created=time.strftime("%Y-%m-%dT%H:%M:%S%z"))
    write_parquet(res.contact(), out / "contact.parquet", meta)
    write_parquet(res.uplift(), out / "uplift.parquet", meta)
    write_parquet(res.droppers(), out / "droppers.parquet", meta)
    write_parquet(stats, out / "statistics.parquet", meta)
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
    r.add_argument("--layout", choices=LAYOUTS,
                   help="the engine's kernel layout (default: chain on the CPU; on GPUs block for float32 "
                        "lines that fit, else gather; docs/engine.md)")
    r.set_defaults(func=cmd_run)
