"""``warpcat report DIR --out REPORT_DIR``: the figures (PNG) and the HTML page of a sweep directory
(:func:`warpcat.report.make_report`)."""
from __future__ import annotations

import sys

from warpcat.cli.common import add_overwrite, flags_for


def cmd_report(args) -> int:
    from warpcat.report import make_report

    with flags_for(out_dir="--out"):
        paths = make_report(args.dir, args.out, overwrite=args.overwrite)
    for p in paths:
        print(f"wrote {p}")
    sys.stdout.flush()
    return 0


def add_parser(sub) -> None:
    """Register the ``report`` subcommand on the argparse subparsers ``sub``."""
    p = sub.add_parser("report", help="figures (PNG) and an HTML page of a sweep directory",
                       description="Read a sweep directory (warpcat sweep) and write its key figures as PNG "
                                   "and a self-contained index.html (images embedded) with the design, the "
                                   "criteria pass rates and the summary table.")
    p.add_argument("dir", metavar="DIR", help="sweep directory (with manifest.json, variants.parquet, summary/)")
    p.add_argument("--out", required=True, metavar="REPORT_DIR", help="output directory of the report")
    add_overwrite(p, "a report in REPORT_DIR")
    p.set_defaults(func=cmd_report)
