"""``warpcat optimize SPEC --out DIR [--device] [--resume]``: CMA-ES over the random axes of a sweep
file with an ``[optimize]`` table (:func:`warpcat.optimize.run_optimize`)."""
from __future__ import annotations

import json
import sys

from warpcat.cli.common import flags_for

_FLAGS = {"out_dir": "--out", "resume": "--resume", "device": "--device"}


def cmd_optimize(args) -> int:
    """Run the optimisation; 0 when a feasible design was found, 1 otherwise."""
    from warpcat.optimize import run_optimize

    with flags_for(**_FLAGS):
        best = run_optimize(args.spec, args.out, device=args.device, resume=args.resume, progress=not args.quiet)
    if not best["feasible"]:
        print(f"error: no feasible design in {best['evaluations']} evaluations (see {args.out}/best.json and the "
              "summary's constraint columns)", file=sys.stderr)
        return 1
    keys = (best["objective"], "parameters", "variant", "design_point", "aggregate", "generation")
    print(json.dumps({k: best[k] for k in keys if k in best}, indent=1))
    return 0


def add_parser(sub) -> None:
    """Register the ``optimize`` subcommand on the argparse subparsers ``sub``."""
    p = sub.add_parser("optimize", help="CMA-ES over a sweep file's random axes ([optimize] table)",
                       description="Minimise or maximise the [optimize] objective of a sweep file over its "
                                   "uniform/loguniform axes under its constraints, one engine batch per "
                                   "generation; writes DIR/summary/, DIR/variants.parquet, DIR/best.json, "
                                   "DIR/convergence.png and DIR/manifest.json.")
    p.add_argument("spec", help="sweep file with an [optimize] table, or the name of a shipped sweep")
    p.add_argument("--out", required=True, help="output directory (new or empty; with --resume an earlier run's)")
    p.add_argument("--device", default="cpu", help='"cpu" or "cuda:N"')
    p.add_argument("--resume", action="store_true", help="continue the run in DIR (replays the stored generations)")
    p.add_argument("--quiet", action="store_true", help="no line per generation")
    p.set_defaults(func=cmd_optimize)
