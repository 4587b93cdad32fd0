"""``warpcat sweep SPEC --out DIR``: run a parametric sweep to a Parquet dataset
(:func:`warpcat.sweep.run_sweep`)."""
from __future__ import annotations

import sys

from warpcat.cli.common import COMMAND_LINE, flags_for
from warpcat.errors import InputError

# the arguments of run_sweep that its errors name (file "<api>"), as the flags of this command
_FLAGS = {"out_dir": "--out", "resume": "--resume", "overwrite": "--overwrite",
          "resume/overwrite": "--resume/--overwrite", "device": "--device", "client": "--scheduler",
          "workers": "--workers", "statics_workers": "--statics-workers"}


def cmd_sweep(args) -> int:
    """Run the sweep; 0 when every batch completed and at least one variant succeeded, 1 otherwise."""
    from warpcat.sweep import run_sweep

    if args.scheduler and args.workers not in (None, 1):
        raise InputError(COMMAND_LINE, "--workers", args.workers,
                         "not together with --scheduler (the cluster's workers run the batches)")
    with flags_for(**_FLAGS):
        summary = run_sweep(args.spec, args.out, device=args.device, resume=args.resume, overwrite=args.overwrite,
                            client=args.scheduler, timeseries=True if args.timeseries else None,
                            progress=not args.quiet, workers=args.workers, statics_workers=args.statics_workers)
    if summary.empty or not (summary["status"] == "ok").any():
        print("error: no variant of the sweep succeeded (see the summary's status and message columns)",
              file=sys.stderr)
        return 1
    return 0


def add_parser(sub) -> None:
    """Register the ``sweep`` subcommand on the argparse subparsers ``sub``."""
    p = sub.add_parser("sweep", help="run a parametric sweep (sweeps/*.toml) to a Parquet dataset",
                       description="Expand a sweep file into variants, run them in batches on a device "
                                   "(in-process or on a Dask cluster) and write DIR/variants.parquet, "
                                   "DIR/summary/, optionally DIR/timeseries/, and DIR/manifest.json.")
    p.add_argument("spec", help="sweep file, or the name of a shipped sweep (e.g. quickstart)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--device", default="cpu", help='"cpu" or "cuda:N" (on a cluster: the device on each worker)')
    p.add_argument("--resume", action="store_true", help="continue the sweep in DIR, skipping complete batches")
    p.add_argument("--overwrite", action="store_true", help="replace the sweep in DIR")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="Dask scheduler (tcp://host:port): one task per batch; GPU workers need --resources GPU=1")
    p.add_argument("--timeseries", action="store_true",
                   help="keep the time series (DIR/timeseries/) even if the spec does not ask for them")
    p.add_argument("--workers", type=int, help="on the CPU: run a local cluster of N single-threaded processes")
    p.add_argument("--statics-workers", type=int, metavar="N",
                   help="processes that build the statics of a batch of many distinct lines (default: one per "
                        "usable core; 1: in the sweep's own process); the results do not depend on it")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no end-of-sweep summary")
    p.set_defaults(func=cmd_sweep)
