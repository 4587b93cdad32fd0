"""``warpcat report DIR --out REPORT_DIR``: the figures (PNG) and the HTML page of a sweep directory
(:func:`warpcat.report.make_report`)."""
from __future__ import annotations

import sys

from warpcat.cli.common import add_overwrite, flags_for


def cmd_report(args) -> int:
    from warpcat.report import make_report

    with flags_for(out_dir="--out"):
        paths = make_report(args.dir, args.out, overwrite=args.overwrite)
    warn = _caveat(args.dir)
    if warn:
        print(f"warning: {warn}")  # the first line, as on the page and in every figure's title
    for p in paths:
        print(f"wrote {p}")
    sys.stdout.flush()
    return 0


def _caveat(sweep_dir) -> str:
    """The report's caveat (:func:`warpcat.report.caveat.caveat`) of the sweep directory just reported on
    (its part-file warnings were shown by the report already)."""
    import warnings

    from warpcat.report.caveat import caveat
    from warpcat.report.data import load_sweep_dir

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return caveat(load_sweep_dir(sweep_dir))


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
