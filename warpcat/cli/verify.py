"""``warpcat verify``: the built-in verification against analytic solutions, or (``--convergence
CASE``) the mesh and time-step convergence of a case's statistics."""
from __future__ import annotations

import json
from warpcat.cli.common import add_overwrite, output_file, positive, progress_printer
from warpcat.io.atomic import atomic_write_text


def cmd_verify(args) -> int:
    from warpcat.verification import run_all

    if args.convergence:
        return _verify_convergence(args)
    json_path = output_file(args, "json")
    checks = run_all()
    print(f"{'case':38s} {'quantity':36s} {'analytic':>12s} {'simulated':>12s} {'rel.err':>9s} {'tol':>8s}  pass")
    for c in checks:
        print(f"{c.case:38s} {c.quantity:36s} {c.analytic:12.6g} {c.simulated:12.6g} {c.rel_error:9.2e}"
              f" {c.tolerance:8.1e}  {'yes' if c.passed else 'NO'}")
    ok = all(c.passed for c in checks)
    print(f"{sum(c.passed for c in checks)} of {len(checks)} checks pass")
    if json_path is not None:
        atomic_write_text(json_path, json.dumps([c.as_dict() for c in checks], indent=1))
    return 0 if ok else 1


def _verify_convergence(args) -> int:
    import warpcat
    from warpcat.convergence import format_levels, mesh_convergence, time_step_convergence

    case = warpcat.load_case(args.convergence)
    json_path = output_file(args, "json")
    if positive("--spans", args.spans, integer=True) is not None:
        n = int(args.spans)
        case = case.with_overrides({"catenary.spans": n, "evaluation.analysis_spans": [(n + 1) // 2, (n + 1) // 2]})
    speed = args.speed if args.speed is not None else case.scenario.speed_kmh
    progress = progress_printer(f"{case.name} {speed:g} km/h convergence")
    mesh = mesh_convergence(case, speed, progress=progress)
    print(format_levels(mesh))
    steps = time_step_convergence(case.with_overrides({"scenario.element_length_m": 0.25}), speed, progress=progress)
    print(format_levels(steps))
    if json_path is not None:
        doc = [dict(study=lv.study, setting=lv.setting, dt_s=lv.dt_s, nodes=lv.nodes, values=lv.values)
               for lv in mesh + steps]
        atomic_write_text(json_path, json.dumps(doc, indent=1))
        print(f"wrote {args.json}")
    return 0


def add_parser(sub) -> None:
    """Register the ``verify`` subcommand on the argparse subparsers ``sub``."""
    v = sub.add_parser("verify", help="built-in verification against analytic solutions")
    v.add_argument("--json", help="write the table to this JSON file")
    v.add_argument("--convergence", metavar="CASE",
                   help="instead: mesh (0.5/0.25/0.125 m) and time-step convergence of CASE's statistics")
    v.add_argument("--speed", type=float, help="speed for --convergence [km/h] (default: the case's)")
    v.add_argument("--spans", type=int, help="for --convergence: shorten the line to this many spans")
    add_overwrite(v, "the --json file")
    v.set_defaults(func=cmd_verify)
