"""``warpcat bench``: the throughput of the engine and its baselines (:mod:`warpcat.bench.run`), printed
as a markdown table and written as JSON and markdown."""
from __future__ import annotations

import sys

from warpcat.cli.common import add_device, add_overwrite, output_file, positive
from warpcat.engine import LAYOUTS


def cmd_bench(args) -> int:
    from warpcat.bench.run import run_bench, to_markdown, write_report

    positive("--steps", args.steps, integer=True)
    json_path, markdown_path = output_file(args, "json"), output_file(args, "markdown")
    report = run_bench(device=args.device, quick=args.quick, steps=args.steps, layout=args.layout,
                       progress=lambda line: print(line, file=sys.stderr, flush=True))
    print(to_markdown(report))
    write_report(report, json_path, markdown_path)
    for path in (json_path, markdown_path):
        if path:
            print(f"wrote {path}")
    return 0


def add_parser(sub) -> None:
    """Register the ``bench`` subcommand on the argparse subparsers ``sub``."""
    b = sub.add_parser("bench", help="throughput of the engine and its baselines (JSON and markdown)")
    add_device(b)
    b.add_argument("--quick", action="store_true", help="small workloads (seconds; proves the path, for CI)")
    b.add_argument("--steps", type=int, help="time steps timed per step-rate workload (default 2000, quick 200)")
    b.add_argument("--json", help="write the report to this JSON file")
    b.add_argument("--markdown", help="write the table to this markdown file")
    b.add_argument("--layout", choices=LAYOUTS,
                   help="kernel layout of the full-run and batch workloads (default: the device's, docs/engine.md)")
    add_overwrite(b, "the --json and --markdown files")
    b.set_defaults(func=cmd_bench)
