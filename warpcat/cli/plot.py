"""``warpcat plot CASE --out DIR``: simulate a case and write its contact-force, uplift and
head-trajectory plots (PNG, :func:`warpcat.plotting.plot_case`), and for a line of several contact wires the
static heights of its wires (``static_heights.png``)."""
from __future__ import annotations

import sys

from warpcat.cli.common import (add_overwrite, add_simulation, add_solver, case_from_args, flags_for, positive,
                                progress_printer, result_dir)


def cmd_plot(args) -> int:
    from warpcat.plotting import OWN_FILE_NAMES, plot_case

    case = case_from_args(args, **{"scenario.element_length_m": positive("--element-length", args.element_length),
                                   "scenario.pantographs": positive("--pantographs", args.pantographs, True)})
    target = result_dir(args, OWN_FILE_NAMES, "warpcat plot")  # refused or unwritable: before the simulation
    speed = args.speed if args.speed is not None else case.scenario.speed_kmh
    if args.solver == "explicit":  # legal but probably not meant (warpcat.advice), before the run
        from warpcat.advice import run_warnings

        for text in run_warnings(case, speed, args.device):
            print(f"warning: {text}", file=sys.stderr)
    with flags_for(support="--support"):  # plot_case checks the support before the run
        paths = plot_case(case, speed, target, device=args.device, solver=args.solver, support=args.support,
                          progress=progress_printer(f"{case.name} {speed:g} km/h ({args.solver})"))
    for p in paths:
        print(f"wrote {p}")
    sys.stdout.flush()
    return 0


def add_parser(sub) -> None:
    """Register the ``plot`` subcommand on the argparse subparsers ``sub``."""
    p = sub.add_parser("plot", help="simulate a case and plot contact force, uplift and head trajectory (PNG)")
    add_simulation(p, "output directory of the PNG files", "wire element length [m] (default: the case's)")
    p.add_argument("--pantographs", type=int, help="number of pantographs (default: the case's scenario.pantographs)")
    add_solver(p)
    add_overwrite(p, "the plots in the output directory")
    p.add_argument("--support", type=int, metavar="N",
                   help="support whose uplift is plotted, numbered from 0 "
                        "(default: the one nearest the middle of the analysis window)")
    p.set_defaults(func=cmd_plot)
