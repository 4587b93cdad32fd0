"""Command line: ``warpcat statics | run | verify | validate | cases``.

Bad input exits with code 2 and one message naming the file, the field, the value and what is
allowed; a failed verification exits with 1.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from warpcat.engine import LAYOUTS, SOLVERS
from warpcat.errors import InputError, WarpcatError
from warpcat.io.atomic import atomic_write_text, write_parquet
from warpcat.plotting import add_parser as add_plot_parser
from warpcat.report import add_parser as add_report_parser
from warpcat.sweep.cli import add_parser as add_sweep_parser


def cmd_statics(args) -> int:
    import warpcat

    case = warpcat.load_case(args.case)
    if args.element_length:
        case = case.with_overrides({"scenario.element_length_m": args.element_length})
    st = warpcat.statics(case)
    mid = case.catenary.spans // 2
    print(f"{case.name}: static equilibrium, {st.mesh.n_nodes} nodes, residual {st.residual_N:.2e} N, "
          f"{st.newton_iterations} Newton iterations")
    print(f"span {mid + 1} (middle): dropper  x [m]   length [m]  force [N]  contact z [mm]  design z [mm]")
    for k in range(st.dropper_lengths_m.shape[1]):
        x = case.catenary.support_x_m[mid] + case.catenary.droppers.positions_m[k]
        print(f"{k + 1:>27d} {x:7.2f} {st.dropper_lengths_m[mid, k]:11.4f} {st.dropper_forces_N[mid, k]:10.2f}"
              f" {st.contact_height_at_droppers_m[mid, k] * 1e3:14.3f} {st.design_height_at_droppers_m[mid, k] * 1e3:14.3f}")
    err = np.abs(st.contact_height_at_droppers_m - st.design_height_at_droppers_m).max()
    print(f"largest contact-wire height error at the droppers: {err * 1e3:.4f} mm")
    if args.json:
        heights = {k: v for k, v in st.static_heights_m.items() if k != "stitch_wire"}
        doc = dict(
            case=case.name, element_length_m=st.mesh.element_length_m, residual_N=st.residual_N,
            dropper_lengths_m=st.dropper_lengths_m.tolist(), dropper_unstretched_m=st.dropper_unstretched_m.tolist(),
            dropper_forces_N=st.dropper_forces_N.tolist(),
            contact_height_at_droppers_m=st.contact_height_at_droppers_m.tolist(),
            design_height_at_droppers_m=st.design_height_at_droppers_m.tolist(),
            classical_dropper_lengths_m=st.classical.dropper_length_m.reshape(st.dropper_lengths_m.shape).tolist(),
            messenger_support_reaction_N=st.messenger_support_reaction_N.tolist(),
            static_heights_m={k: {"x_m": v[0].tolist(), "z_m": v[1].tolist()} for k, v in heights.items()},
        )
        atomic_write_text(Path(args.json), json.dumps(doc, indent=1))
        print(f"wrote {args.json}")
    return 0


def _progress_printer(label: str):
    """A progress callback ``report(done, total)`` printing one line on stderr at most once a second.
    A new run (done falling back) restarts the clock, so that the ETA is that of the current run."""
    state = dict(start=time.perf_counter(), last=0.0, done=0, run=1)

    def report(done: int, total: int) -> None:
        now = time.perf_counter()
        if done < state["done"]:
            state.update(start=now, run=state["run"] + 1)
        state["done"] = done
        if now - state["last"] < 1.0 and done < total:
            return
        state["last"] = now
        el = now - state["start"]
        eta = el / done * (total - done) if done else float("nan")
        run = f" (run {state['run']})" if state["run"] > 1 else ""
        print(f"\r{label}{run}: {100 * done / total:5.1f} % of {total} steps, {el:6.1f} s, ETA {eta:6.1f} s",
              end="" if done < total else "\n", file=sys.stderr, flush=True)

    return report


def cmd_run(args) -> int:
    import warpcat

    case = warpcat.load_case(args.case)
    over = {}
    if args.element_length:
        over["scenario.element_length_m"] = args.element_length
    if args.precision:
        over["scenario.precision"] = args.precision
    if args.pantographs:
        over["scenario.pantographs"] = args.pantographs
    if over:
        case = case.with_overrides(over)
    speed = args.speed if args.speed is not None else case.scenario.speed_kmh
    t0 = time.perf_counter()
    res = warpcat.simulate(case, speed, device=args.device, solver=args.solver, layout=args.layout,
                           progress=_progress_printer(f"{case.name} {speed:g} km/h ({args.solver})"))
    wall = time.perf_counter() - t0
    if res.status[0] != 0:
        where = res.failure_where[0] if res.failure_where else ""
        print(f"error: the simulation became unstable at t = {res.failure_time_s[0]:.4f} s"
              f"{', ' + where if where else ''}", file=sys.stderr)
        return 1
    stats = warpcat.evaluate(res)
    out = Path(args.out)
    meta = dict(version=warpcat.__version__, case=case.name, speed_kmh=speed, device=args.device, solver=args.solver,
                dt_s=res.dt_s, element_length_m=case.scenario.element_length_m,
                created=time.strftime("%Y-%m-%dT%H:%M:%S%z"))
    write_parquet(res.contact(), out / "contact.parquet", meta)
    write_parquet(res.uplift(), out / "uplift.parquet", meta)
    write_parquet(res.droppers(), out / "droppers.parquet", meta)
    write_parquet(stats, out / "statistics.parquet", meta)
    cols = ["pantograph", "mean_N", "std_N", "stat_max_N", "stat_min_N", "actual_max_N", "actual_min_N",
            "max_uplift_mm", "loss_of_contact_percent"]
    print(stats[cols].to_string(index=False, float_format=lambda v: f"{v:.1f}"))
    print(f"dt = {res.dt_s:.3g} s, element {case.scenario.element_length_m} m, "
          f"wall {wall:.1f} s (statics {res.timings['statics_s']:.2f} s, dynamics {res.timings['dynamics_s']:.1f} s); "
          f"wrote {out}/contact.parquet, uplift.parquet, droppers.parquet, statistics.parquet")
    return 0


def cmd_verify(args) -> int:
    from warpcat.verification import run_all

    if args.convergence:
        return _verify_convergence(args)
    checks = run_all()
    print(f"{'case':38s} {'quantity':36s} {'analytic':>12s} {'simulated':>12s} {'rel.err':>9s} {'tol':>8s}  pass")
    for c in checks:
        print(f"{c.case:38s} {c.quantity:36s} {c.analytic:12.6g} {c.simulated:12.6g} {c.rel_error:9.2e}"
              f" {c.tolerance:8.1e}  {'yes' if c.passed else 'NO'}")
    ok = all(c.passed for c in checks)
    print(f"{sum(c.passed for c in checks)} of {len(checks)} checks pass")
    if args.json:
        atomic_write_text(Path(args.json), json.dumps([c.as_dict() for c in checks], indent=1))
    return 0 if ok else 1


def _verify_convergence(args) -> int:
    import warpcat
    from warpcat.convergence import format_levels, mesh_convergence, time_step_convergence

    case = warpcat.load_case(args.convergence)
    if args.spans:
        n = int(args.spans)
        case = case.with_overrides({"catenary.spans": n, "evaluation.analysis_spans": [(n + 1) // 2, (n + 1) // 2]})
    speed = args.speed if args.speed is not None else case.scenario.speed_kmh
    progress = _progress_printer(f"{case.name} {speed:g} km/h convergence")
    mesh = mesh_convergence(case, speed, progress=progress)
    print(format_levels(mesh))
    steps = time_step_convergence(case.with_overrides({"scenario.element_length_m": 0.25}), speed, progress=progress)
    print(format_levels(steps))
    if args.json:
        doc = [dict(study=lv.study, setting=lv.setting, dt_s=lv.dt_s, nodes=lv.nodes, values=lv.values)
               for lv in mesh + steps]
        atomic_write_text(Path(args.json), json.dumps(doc, indent=1))
        print(f"wrote {args.json}")
    return 0


def cmd_validate(args) -> int:
    from warpcat.validate import format_rows, rows_as_json, validate

    if args.sensitivity:
        return _validate_sensitivity(args)
    rows = validate(args.case, device=args.device, solver=args.solver, progress=_progress_printer(args.case))
    print(format_rows(rows))
    if args.json:
        atomic_write_text(Path(args.json), json.dumps(rows_as_json(rows), indent=1))
        print(f"wrote {args.json}")
    return 0 if all(r.passed is not False for r in rows) else 1


def _validate_sensitivity(args) -> int:
    import warpcat
    from warpcat.sensitivity import format_sensitivity, sensitivity, sensitivity_as_json

    if not 0 < args.rel_change < 1:
        raise InputError("<command line>", "--rel-change", args.rel_change, "a fraction between 0 and 1, e.g. 0.2")
    case = warpcat.load_case(args.case)
    base, effects, params = sensitivity(case, rel_change=args.rel_change, device=args.device,
                                        progress=_progress_printer(f"{case.name} sensitivity"))
    print(format_sensitivity(base, effects, params, args.rel_change))
    if args.json:
        atomic_write_text(Path(args.json), json.dumps(sensitivity_as_json(base, effects, params), indent=1))
        print(f"wrote {args.json}")
    return 0 if all(e.status == "ok" for e in effects) else 1


def cmd_bench(args) -> int:
    from warpcat.bench.run import run_bench, to_markdown, write_report

    report = run_bench(device=args.device, quick=args.quick, steps=args.steps, layout=args.layout,
                       progress=lambda line: print(line, file=sys.stderr, flush=True))
    print(to_markdown(report))
    write_report(report, args.json, args.markdown)
    for path in (args.json, args.markdown):
        if path:
            print(f"wrote {path}")
    return 0


def cmd_cases(args) -> int:
    import warpcat

    for name in warpcat.shipped_cases():
        print(name)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="warpcat", description="Pantograph-catenary simulation on NVIDIA Warp.")
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("statics", help="static equilibrium and dropper lengths of a case")
    s.add_argument("case", help="shipped case name or TOML file")
    s.add_argument("--json", help="write dropper lengths and static heights to this JSON file")
    s.add_argument("--element-length", type=float, help="wire element length [m]")
    s.set_defaults(func=cmd_statics)
    r = sub.add_parser("run", help="simulate a case and write the recorded channels to Parquet")
    r.add_argument("case", help="shipped case name or TOML file")
    r.add_argument("--speed", type=float, help="train speed [km/h] (default: the case's)")
    r.add_argument("--out", required=True, help="output directory")
    r.add_argument("--device", default="cpu", help='"cpu" or "cuda:N"')
    r.add_argument("--element-length", type=float, help="wire element length [m]")
    r.add_argument("--precision", choices=["float32", "float64"])
    r.add_argument("--pantographs", type=int)
    r.add_argument("--solver", choices=SOLVERS, default="explicit",
                   help="explicit (the Warp engine, default) or newmark (implicit reference solver, CPU)")
    r.add_argument("--layout", choices=LAYOUTS,
                   help="the engine's kernel layout (default: chain on the CPU; on GPUs block for float32 "
                        "lines that fit, else gather; docs/engine.md)")
    r.set_defaults(func=cmd_run)
    v = sub.add_parser("verify", help="built-in verification against analytic solutions")
    v.add_argument("--json", help="write the table to this JSON file")
    v.add_argument("--convergence", metavar="CASE",
                   help="instead: mesh (0.5/0.25/0.125 m) and time-step convergence of CASE's statistics")
    v.add_argument("--speed", type=float, help="speed for --convergence [km/h] (default: the case's)")
    v.add_argument("--spans", type=int, help="for --convergence: shorten the line to this many spans")
    v.set_defaults(func=cmd_verify)
    va = sub.add_parser("validate", help="the seed paper's comparisons: EN 50318 ranges, CATMOS, measurements")
    va.add_argument("case", help="en50318-2002, wuguang or benchmark-55m")
    va.add_argument("--device", default="cpu", help='"cpu" or "cuda:N"')
    va.add_argument("--json", help="write every compared statistic to this JSON file")
    va.add_argument("--solver", choices=SOLVERS, default="explicit",
                    help="explicit (the Warp engine, default) or newmark (implicit reference solver, CPU)")
    va.add_argument("--sensitivity", action="store_true",
                    help="vary each uncertain (tag S, S/M, A) parameter by -/+ --rel-change and print the effects")
    va.add_argument("--rel-change", type=float, default=0.2, help="relative change for --sensitivity (default 0.2)")
    va.set_defaults(func=cmd_validate)
    c = sub.add_parser("cases", help="list the shipped cases")
    c.set_defaults(func=cmd_cases)
    b = sub.add_parser("bench", help="throughput of the engine and its baselines (JSON and markdown)")
    b.add_argument("--device", default="cpu", help='"cpu" or "cuda:N"')
    b.add_argument("--quick", action="store_true", help="small workloads (seconds; proves the path, for CI)")
    b.add_argument("--steps", type=int, help="time steps timed per step-rate workload (default 2000, quick 200)")
    b.add_argument("--json", help="write the report to this JSON file")
    b.add_argument("--markdown", help="write the table to this markdown file")
    b.add_argument("--layout", choices=LAYOUTS,
                   help="kernel layout of the full-run and batch workloads (default: the device's, docs/engine.md)")
    b.set_defaults(func=cmd_bench)
    add_plot_parser(sub)
    add_sweep_parser(sub)
    add_report_parser(sub)
    return p


def main(argv=None) -> int:
    """Run a command; returns the exit code: 0 ok, 1 a failed run or check (or a file that could not be
    written), 2 bad input (one line naming the file, the field, the value and what is allowed), 130
    interrupted (Ctrl-C). Errors are one line on stderr, no traceback; ``WARPCAT_DEBUG=1`` re-raises
    unexpected exceptions to show theirs."""
    from warpcat.errors import Interrupted, SimulationError, _os_error_text

    def _one_line(text) -> str:  # TOML errors and values may hold line breaks
        return " ".join(str(text).split())

    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "speed", None) is not None and not (np.isfinite(args.speed) and args.speed > 0):
        print(f"error: --speed = {args.speed!r}: a speed > 0 km/h", file=sys.stderr)
        return 2
    try:
        return args.func(args)
    except InputError as e:
        print(f"error: {_one_line(e)}", file=sys.stderr)
        return 2
    except WarpcatError as e:
        text = _one_line(e)
        case = getattr(args, "case", None)
        if isinstance(e, SimulationError) and case and not text.startswith(str(case)):
            text = f"{case}: {text}"  # which file: the statics and the engine do not know it
        print(f"error: {text}", file=sys.stderr)
        return e.exit_code
    except Interrupted as e:
        print(_one_line(e), file=sys.stderr)
        return Interrupted.exit_code
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return Interrupted.exit_code
    except MemoryError:
        if os.environ.get("WARPCAT_DEBUG"):
            raise
        print("error: out of memory: the case or sweep is too large for this machine (fewer spans or variants, "
              "longer elements, smaller batches: [execution] max_batch_size)", file=sys.stderr)
        return 1
    except OSError as e:
        if os.environ.get("WARPCAT_DEBUG"):
            raise
        where = f"{e.filename}: " if getattr(e, "filename", None) else ""
        print(f"error: {where}{_one_line(_os_error_text(e))}", file=sys.stderr)
        return 1
    except Exception as e:  # noqa: BLE001: a bug; one line instead of a traceback from deep inside
        if os.environ.get("WARPCAT_DEBUG"):
            raise
        print(f"error: internal error: {type(e).__name__}: {_one_line(e)} (a bug in warpcat: please report it; "
              "WARPCAT_DEBUG=1 shows the traceback)", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
