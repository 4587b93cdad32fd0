"""``warpcat run CASE --out DIR``: simulate a case and write the recorded channels and the statistics
to Parquet (contact, uplift, droppers, statistics), the figures of ``warpcat plot`` (contact_force.png,
uplift.png, head_trajectory.png; not with ``--no-figures``) and, with ``--csv``, a CSV copy of each
table; print the statistics and the EN 50367 verdicts with their margins.

``contact.parquet`` holds the filtered force (``contact_force_filtered_N``, the case's
``evaluation.lowpass_hz``, as the statistics use it) beside the raw one (``contact_force_N``).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

from warpcat.cli.common import (add_overwrite, add_simulation, add_solver, case_from_args, positive, progress_printer,
                                result_dir)
from warpcat.engine import LAYOUTS
from warpcat.io.atomic import atomic_write_text, write_parquet
from warpcat.io.outdir import RUN_CSV_FILES, RUN_FILES, RUN_OWN_FILES

#: the statistics ``run`` prints
STAT_COLUMNS = ["pantograph", "mean_N", "std_N", "stat_max_N", "stat_min_N", "actual_max_N", "actual_min_N",
                "max_uplift_mm", "loss_of_contact_percent"]


def cmd_run(args) -> int:
    import warpcat
    from warpcat.analysis.verdicts import verdicts_text

    case = case_from_args(args, **{"scenario.element_length_m": positive("--element-length", args.element_length),
                                   "scenario.precision": args.precision,
                                   "scenario.pantographs": positive("--pantographs", args.pantographs, True)})
    target = result_dir(args, RUN_OWN_FILES, "warpcat run")  # refused or unwritable: before the simulation
    speed = args.speed if args.speed is not None else case.scenario.speed_kmh
    if args.solver == "explicit":  # legal but probably not meant (warpcat.advice), before the run
        from warpcat.advice import run_warnings

        for text in run_warnings(case, speed, args.device):
            print(f"warning: {text}", file=sys.stderr)
    t0 = time.perf_counter()
    res = warpcat.simulate(case, speed, device=args.device, solver=args.solver, layout=args.layout,
                           progress=progress_printer(f"{case.name} {speed:g} km/h ({args.solver})"))
    wall = time.perf_counter() - t0
    if res.layout_note:
        print(f"note: {res.layout_note}", file=sys.stderr)
    if res.status[0] != 0:
        where = res.failure_where[0] if res.failure_where else ""
        print(f"error: the simulation became unstable at t = {res.failure_time_s[0]:.4f} s"
              f"{', ' + where if where else ''}", file=sys.stderr)
        return 1
    stats = warpcat.evaluate(res, per_wire=args.per_wire)
    total = stats[stats["wire"] == -1] if args.per_wire else stats  # the criteria judge the total only
    out = target.path
    meta = dict(version=warpcat.__version__, case=case.name, speed_kmh=speed, device=args.device, solver=args.solver,
                dt_s=res.dt_s, element_length_m=case.scenario.element_length_m,
                created=time.strftime("%Y-%m-%dT%H:%M:%S%z"))
    tables = (res.contact(filtered=True), res.uplift(), res.droppers(), stats)
    figures = []
    if not args.no_figures:
        from warpcat.plotting import result_figures

        figures = result_figures(res)
    written = list(RUN_FILES) + (list(RUN_CSV_FILES) if args.csv else []) + [name for name, _ in figures]

    def write(tmp: Path) -> None:
        from warpcat.plotting import save_figures

        for name, df in zip(RUN_FILES, tables):
            write_parquet(df, tmp / name, meta)
        if args.csv:
            for name, df in zip(RUN_CSV_FILES, tables):
                atomic_write_text(tmp / name, df.to_csv(index=False))
        save_figures(figures, tmp)

    target.write(write)  # the directory as a whole: the old result or the new one, never a mix
    print(total[STAT_COLUMNS].to_string(index=False, float_format=lambda v: f"{v:.1f}"))
    if args.per_wire:
        print("per contact wire (statistics only; the criteria judge the total):")
        wires = stats[stats["wire"] >= 0]
        print(wires[["pantograph", "wire"] + STAT_COLUMNS[1:]].to_string(index=False, float_format=lambda v: f"{v:.1f}",
                                                                        na_rep="-"))
    print(verdicts_text(total))
    print(f"dt = {res.dt_s:.3g} s, element {case.scenario.element_length_m} m, "
          f"wall {wall:.1f} s (statics {res.timings['statics_s']:.2f} s, dynamics {res.timings['dynamics_s']:.1f} s); "
          f"wrote {out}/{written[0]}, {', '.join(written[1:])}")
    return 0


def add_parser(sub) -> None:
    """Register the ``run`` subcommand on the argparse subparsers ``sub``."""
    r = sub.add_parser("run", help="simulate a case; write the recorded channels (Parquet) and the figures")
    add_simulation(r, "output directory", "wire element length [m]")
    r.add_argument("--precision", choices=["float32", "float64"])
    r.add_argument("--pantographs", type=int, help="number of pantographs (default: the case's scenario.pantographs)")
    add_solver(r)
    add_overwrite(r, "the result in the output directory")
    r.add_argument("--layout", choices=LAYOUTS,
                   help="the engine's kernel layout (default: chain on the CPU; on GPUs block for float32 "
                        "lines that fit, else gather; docs/engine.md)")
    r.add_argument("--csv", action="store_true",
                   help="also write a CSV copy of each table (contact.csv, uplift.csv, droppers.csv, statistics.csv)")
    r.add_argument("--no-figures", action="store_true",
                   help="do not write the figures (contact_force.png, uplift.png, head_trajectory.png)")
    r.add_argument("--per-wire", action="store_true",
                   help="statistics.parquet also holds the statistics of each contact wire's force (column wire; "
                        "-1 on the total's rows; the criteria judge the total only)")
    r.set_defaults(func=cmd_run)
