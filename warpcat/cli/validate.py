"""``warpcat validate CASE``: the seed paper's comparisons (EN 50318 ranges, CATMOS, measurements) of a
shipped case, or (``--sensitivity``) the effects of its uncertain parameters, or (``--uncertainty``) the 5-95 %
bands of its statistics under their stated uncertainty beside the references (:mod:`warpcat.uncertainty`)."""
from __future__ import annotations

import json
import sys

from warpcat.cli.common import (COMMAND_LINE, add_case, add_device, add_overwrite, add_solver, case_and_overrides,
                                case_from_args, flags_for, output_file, progress_printer)
from warpcat.errors import InputError
from warpcat.io.atomic import atomic_write_text


def cmd_validate(args) -> int:
    from warpcat.validate import format_rows, rows_as_json, validate

    if args.sensitivity and args.uncertainty:
        raise InputError(COMMAND_LINE, "--uncertainty", True, "not together with --sensitivity: give one")
    if args.uncertainty:
        return _validate_uncertainty(args)
    for flag, value in (("--samples", args.samples), ("--method", args.method), ("--seed", args.seed),
                        ("--checkpoint", args.checkpoint), ("--batch", args.batch)):
        if value is not None:
            raise InputError(COMMAND_LINE, flag, value, "only with --uncertainty")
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


#: the default and the smallest allowed --samples (below the default a warning says the band is rough)
DEFAULT_SAMPLES, MIN_SAMPLES = 256, 8
#: the default --batch: the variants of one engine batch (256 fills a GPU; with --checkpoint a smaller batch
#: loses less to a kill)
DEFAULT_BATCH = 256


def _validate_uncertainty(args) -> int:
    from warpcat.uncertainty import METHODS, format_uncertainty, uncertainty, uncertainty_as_json

    samples = DEFAULT_SAMPLES if args.samples is None else args.samples
    if samples < MIN_SAMPLES:
        raise InputError(COMMAND_LINE, "--samples", samples,
                         f"an integer >= {MIN_SAMPLES} (default {DEFAULT_SAMPLES}; below {DEFAULT_SAMPLES} the "
                         "5-95 % band is rough)")
    method = args.method or "lhs"
    if method not in METHODS:
        raise InputError(COMMAND_LINE, "--method", method, f"one of {', '.join(METHODS)}")
    if not 0 < args.rel_change < 1:
        raise InputError(COMMAND_LINE, "--rel-change", args.rel_change, "a fraction between 0 and 1, e.g. 0.2")
    seed = 0 if args.seed is None else args.seed
    if samples < DEFAULT_SAMPLES:
        print(f"warning: --samples {samples} is below {DEFAULT_SAMPLES}: the 5-95 % bands are rough "
              "(illustrative only)", file=sys.stderr)
    case, over = case_and_overrides(args)
    json_path = output_file(args, "json")
    if over:
        print(f"note: {case.name} changed by --set/--spans: its bands are compared with the reference values of "
              "the unchanged case", file=sys.stderr)
    batch = DEFAULT_BATCH if args.batch is None else args.batch
    with flags_for(samples="--samples", method="--method", rel_range="--rel-change", case="CASE",
                   batch="--batch", checkpoint="--checkpoint"):
        res = uncertainty(case, samples=samples, method=method, rel_range=args.rel_change, seed=seed,
                          device=args.device, batch=batch, checkpoint=args.checkpoint,
                          progress=progress_printer(f"{case.name} uncertainty"))
    print(format_uncertainty(res))
    if json_path is not None:
        atomic_write_text(json_path, json.dumps(uncertainty_as_json(res), indent=1))
        print(f"wrote {args.json}")
    return 0 if all(b.inside is not False for b in res.bands) else 1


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
    va.add_argument("--rel-change", type=float, default=0.2,
                    help="relative change for --sensitivity, half-width of the uniform range for --uncertainty "
                         "(default 0.2)")
    va.add_argument("--uncertainty", action="store_true",
                    help="Monte Carlo over the uncertain (tag S, S/M, A) parameters: the 5-95 %% band of every "
                         "statistic beside the reference, whether the reference lies inside, and the parameters "
                         "that explain the band (exit 1 when a reference lies outside)")
    va.add_argument("--samples", type=int, metavar="N",
                    help=f"runs per speed for --uncertainty (default {DEFAULT_SAMPLES}; at least {MIN_SAMPLES}, with "
                         f"a warning below {DEFAULT_SAMPLES}); base points for --method saltelli (N*(d+2) runs)")
    va.add_argument("--method", help="design of --uncertainty: lhs (default; drivers by squared rank "
                                     "correlation), sobol, or saltelli (drivers by total Sobol' index)")
    va.add_argument("--seed", type=int, help="seed of the --uncertainty design (default 0)")
    va.add_argument("--batch", type=int, metavar="N",
                    help=f"variants per engine batch of --uncertainty (default {DEFAULT_BATCH})")
    va.add_argument("--checkpoint", metavar="DIR",
                    help="keep every finished batch of --uncertainty in DIR; the same command run again (after "
                         "a kill, say) reads them back and runs only the batches still missing")
    va.set_defaults(func=cmd_validate)
