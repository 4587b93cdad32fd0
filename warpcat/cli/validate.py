"""``warpcat validate CASE``: the seed paper's comparisons (EN 50318 ranges, CATMOS, measurements) of a
shipped case, or (``--sensitivity``) the effects of its uncertain parameters."""
from __future__ import annotations

import json
import sys

from warpcat.cli.common import (COMMAND_LINE, add_case, add_device, add_overwrite, add_solver, case_and_overrides,
                                case_from_args, flags_for, output_file, progress_printer)
from warpcat.errors import InputError
from warpcat.io.atomic import atomic_write_text


def cmd_validate(args) -> int:
    from warpcat.validate import format_rows, rows_as_json, validate

    if args.sensitivity:
        return _validate_sensitivity(args)
    case, over = case_and_overrides(args)
    json_path = output_file(args, "json")  # refused or unwritable: before the simulations
    if over:
        print(f"note: {case.name} changed by --set/--spans: its results are compared with the reference values of "
              "the unchanged case", file=sys.stderr)
    with flags_for(name="CASE"):
        rows = validate(case, device=args.device, solver=args.solver, progress=progress_printer(args.case))
    print(format_rows(rows))
    if json_path is not None:
        atomic_write_text(json_path, json.dumps(rows_as_json(rows), indent=1))
        print(f"wrote {args.json}")
    return 0 if all(r.passed is not False for r in rows) else 1


def _validate_sensitivity(args) -> int:
    from warpcat.sensitivity import format_sensitivity, sensitivity, sensitivity_as_json

    if not 0 < args.rel_change < 1:
        raise InputError(COMMAND_LINE, "--rel-change", args.rel_change, "a fraction between 0 and 1, e.g. 0.2")
    case = case_from_args(args)
    json_path = output_file(args, "json")
    base, effects, params = sensitivity(case, rel_change=args.rel_change, device=args.device,
                                        progress=progress_printer(f"{case.name} sensitivity"))
    print(format_sensitivity(base, effects, params, args.rel_change))
    if json_path is not None:
        atomic_write_text(json_path, json.dumps(sensitivity_as_json(base, effects, params), indent=1))
        print(f"wrote {args.json}")
    return 0 if all(e.status == "ok" for e in effects) else 1


def add_parser(sub) -> None:
    """Register the ``validate`` subcommand on the argparse subparsers ``sub``."""
    va = sub.add_parser("validate", help="the seed paper's comparisons: EN 50318 ranges, CATMOS, measurements")
    add_case(va, help="en50318-2002, wuguang or benchmark-55m (a shipped case or a file of one of these names)")
    add_device(va)
    va.add_argument("--json", help="write every compared statistic to this JSON file")
    add_solver(va)
    add_overwrite(va, "the --json file")
    va.add_argument("--sensitivity", action="store_true",
                    help="vary each uncertain (tag S, S/M, A) parameter by -/+ --rel-change and print the effects")
    va.add_argument("--rel-change", type=float, default=0.2, help="relative change for --sensitivity (default 0.2)")
    va.set_defaults(func=cmd_validate)
