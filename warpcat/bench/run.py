"""Throughput of the engine and of its baselines, as JSON and a markdown table (``warpcat bench``,
:mod:`warpcat.cli.bench`).

Workloads (issue 6): one full ``benchmark-55m`` run at 320 km/h; batches of variants; lines of
more spans; finer meshes; and, on the same machine in the same invocation, the NumPy step and the
Newmark reference solver as baselines.

How each number is measured:

- ``full``: a complete run, split into compile (kernel load/compile), statics, dynamics,
  evaluation and output (Parquet of the contact force and statistics) [s].
- ``step-rate`` workloads (batches, spans, meshes, baselines): the cost of a time step does not
  depend on where the pantograph is, so the dynamics of ``steps`` steps are timed after one warm-up
  launch and the full-run time is extrapolated as time_per_step x steps_of_a_full_run. The JSON
  marks every extrapolated number (``extrapolated: true``).
- node-steps per second = variants x nodes x steps / dynamics time; runs per second = variants /
  full-run dynamics time.
- peak host memory: the process's maximum resident set [MiB]; device memory: total minus free
  memory of the device after the allocation of the batch [MiB] (CUDA only).
- ``own lines`` (report key ``own_lines``, not a row): ``warpcat sweep`` of a Latin hypercube in which
  every variant is its own line (contact-wire and messenger tension, pre-sag, contact-wire EI), end to
  end into a temporary directory: variants per second of the wall time, and the manifest's ``run``
  entry (the phases' sums, ``device_busy_fraction``).
- ``long line``: one variant of ``benchmark-55m-sections`` (three tension sections, several contact
  wires, several times the nodes that fit one GPU block), beside the one-variant ``batch`` of the short
  line: report key ``long_line``, its node-steps per second as a share of the short line's.
- ``statics`` (report key ``statics``, not a row: no time steps): the engine systems of K distinct
  lines (contact-wire tensions), built one after the other in this process, then by a
  :class:`~warpcat.model.parallel.StaticsPool` of one process per usable core (started before the
  clock; its start-up reported apart), on two sets of tensions of equal size so that neither run
  reads the other's line cache; ``speedup`` = in-process time / pool time, measured side by side.

Nothing here asserts timings; tests only check that the report is complete.
"""
from __future__ import annotations

import json
import platform
import resource
import subprocess
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np

from warpcat.engine import (Batch, LayoutOptions, advance_steps, check_device, init_warp, make_stepper,
                            run_to_end)
from warpcat.engine.options import usable_cores
from warpcat.model.system import build_system
from warpcat.result import Result

FULL = dict(case="benchmark-55m", speed_kmh=320.0)
QUICK_OVERRIDES = {"catenary.spans": 3, "evaluation.analysis_spans": [2, 2], "scenario.element_length_m": 0.5}
#: the long-line workload's case: three tension sections with two overlaps (26 spans, 15,846 nodes at 0.25 m)
LONG_LINE = "benchmark-55m-sections"


@dataclass
class Measurement:
    """One benchmark row (times in s, memory in MiB)."""

    workload: str
    solver: str
    device: str
    variants: int
    spans: int
    element_length_m: float
    nodes: int
    steps_timed: int
    steps_full_run: int
    dynamics_s: float             # measured, for steps_timed steps
    full_run_dynamics_s: float    # = dynamics_s for full runs, else extrapolated
    extrapolated: bool
    runs_per_s: float
    node_steps_per_s: float
    phases_s: dict = field(default_factory=dict)
    peak_host_mib: float = 0.0
    device_mib: Optional[float] = None
    note: str = ""


def _peak_host_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _device_mib(device: str) -> Optional[float]:
    import warp as wp

    d = wp.get_device(device)
    if d.is_cpu:
        return None
    return (d.total_memory - d.free_memory) / 2 ** 20


def _case(overrides: dict, name: Optional[str] = None):
    """The case ``name`` (default: the full-run workload's) at the full run's speed, with ``overrides``."""
    import warpcat

    case = warpcat.load_case(name or FULL["case"])
    return case.with_overrides({"scenario.speed_kmh": FULL["speed_kmh"], **overrides})


def _variants(case, n: int):
    """n variants differing in contact-wire tension (one topology): +-10 % around the case's."""
    T = case.catenary.contact_wire.tension_N
    if n == 1:
        return [case]
    tensions = np.linspace(0.9 * T, 1.1 * T, n)
    return [case.with_overrides({"catenary.contact_wire.tension_N": float(t)}) for t in tensions]


def measure_full(overrides: dict, device: str, layout: Optional[str] = None,
                 options: Optional[LayoutOptions] = None) -> Measurement:
    """One complete run with the phases timed (compile, statics, dynamics, evaluation, output)."""
    import warpcat

    init_warp(device)
    case = _case(overrides)
    phases = {}
    t = time.perf_counter()
    system = build_system(case)
    phases["statics_s"] = time.perf_counter() - t
    batch = Batch([system], device)
    stepper = make_stepper(batch, layout, options or LayoutOptions.from_environment())
    t = time.perf_counter()
    stepper.load()
    phases["compile_s"] = time.perf_counter() - t
    t = time.perf_counter()
    run_to_end(stepper)
    phases["dynamics_s"] = time.perf_counter() - t
    dev_mib = _device_mib(device)
    result = Result.from_batch(batch, dict(phases))
    t = time.perf_counter()
    stats = warpcat.evaluate(result)
    phases["evaluation_s"] = time.perf_counter() - t
    t = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        result.contact().to_parquet(Path(tmp) / "contact.parquet")
        stats.to_parquet(Path(tmp) / "statistics.parquet")
    phases["output_s"] = time.perf_counter() - t
    n = system.statics.mesh.n_nodes
    dyn = phases["dynamics_s"]
    return Measurement("full run", "explicit", device, 1, case.catenary.spans, case.scenario.element_length_m, n,
                       batch.n_steps, batch.n_steps, dyn, dyn, False, 1.0 / dyn, n * batch.n_steps / dyn,
                       phases, _peak_host_mib(), dev_mib, note=f"layout {stepper.name}")


def measure_steps(workload: str, overrides: dict, variants: int, steps: int, device: str,
                  threads: int = 1, layout: Optional[str] = None, share_lines: bool = True,
                  options: Optional[LayoutOptions] = None, case: Optional[str] = None) -> Measurement:
    """Dynamics of ``steps`` steps of a batch of ``variants`` (after a warm-up launch), extrapolated.
    threads: CPU threads over the variants (1: one core); options: the layouts' settings (default:
    :meth:`LayoutOptions.from_environment`); case: a shipped case (default: benchmark-55m)."""
    import warp as wp

    init_warp(device)
    case = _case(overrides, case)
    t = time.perf_counter()
    s0 = build_system(case)
    # variants of one topology: statics once per distinct case would dominate large batches; the
    # dynamics cost does not depend on the values, so the batch repeats the case's arrays
    systems = [s0] * variants
    statics_s = time.perf_counter() - t
    batch = Batch(systems, device, share_lines=share_lines)
    stepper = make_stepper(batch, layout, options or LayoutOptions.from_environment())
    stepper.advance(0, 2)  # warm-up (and the CUDA graph capture of the gather layout, which steps in pairs)
    wp.synchronize_device(device)
    t = time.perf_counter()
    advance_steps(stepper, 2, steps, threads)
    wp.synchronize_device(device)
    dyn = time.perf_counter() - t
    n = s0.statics.mesh.n_nodes
    full = dyn / steps * batch.n_steps
    return Measurement(workload, "explicit", device, variants, case.catenary.spans, case.scenario.element_length_m, n,
                       steps, batch.n_steps, dyn, full, True, variants / full, variants * n * steps / dyn,
                       {"statics_s": statics_s}, _peak_host_mib(), _device_mib(device),
                       note=(f"{threads} CPU threads, " if wp.get_device(device).is_cpu else "")
                       + f"layout {stepper.name}, {batch.n_lines} line(s)")


def measure_numpy(overrides: dict, steps: int) -> Measurement:
    """The NumPy step (:mod:`warpcat.bench.numpy_step`) on the same model, one variant, float64."""
    from warpcat.bench.numpy_step import NumpyStepper
    from warpcat.model.system import build_system

    case = _case(overrides)
    system = build_system(case)
    stepper = NumpyStepper(system)
    stepper.step()
    t = time.perf_counter()
    for _ in range(steps):
        stepper.step()
    dyn = time.perf_counter() - t
    n = system.statics.mesh.n_nodes
    full = dyn / steps * system.n_steps
    return Measurement("numpy step", "numpy", "cpu", 1, case.catenary.spans, case.scenario.element_length_m, n,
                       steps, system.n_steps, dyn, full, True, 1.0 / full, n * steps / dyn, {}, _peak_host_mib())


def measure_newmark(overrides: dict, quick: bool) -> Optional[Measurement]:
    """One run of the Newmark reference solver (a full run unless ``quick``); None if unavailable."""
    try:
        from warpcat.reference.newmark import simulate_newmark
    except ImportError:
        return None
    case = _case(overrides)
    t = time.perf_counter()
    if quick:  # a shorter line: the quick bench only proves the path
        case = case.with_overrides({"catenary.spans": 2, "evaluation.analysis_spans": [1, 1]})
    res = simulate_newmark([case])
    wall = time.perf_counter() - t
    dyn = res.timings.get("dynamics_s", wall)
    n = res.statics[0].mesh.n_nodes
    steps = int(round(res.time_s[-1] / res.dt_s))
    return Measurement("newmark run", "newmark", "cpu", 1, case.catenary.spans, case.scenario.element_length_m, n,
                       steps, steps, dyn, dyn, False, 1.0 / dyn, n * steps / dyn, dict(res.timings), _peak_host_mib(),
                       note=f"implicit, dt = {res.dt_s:.3g} s")


def measure_statics(overrides: dict, lines: int) -> Optional[dict]:
    """The statics workload (see the module docstring); None where no worker processes are available
    (not Linux) or only one core is usable."""
    from warpcat.model.parallel import POOL_AVAILABLE, StaticsPool, build_here

    workers = usable_cores()
    if not POOL_AVAILABLE or workers < 2:
        return None
    case = _case(overrides)
    T = case.catenary.contact_wire.tension_N
    tensions = np.linspace(0.8 * T, 1.2 * T, 2 * lines)  # interleaved: two sets of equal cost
    sets = [{k: case.with_overrides({"catenary.contact_wire.tension_N": float(t)})
             for k, t in enumerate(tensions[i::2])} for i in (0, 1)]
    t0 = time.perf_counter()
    one = build_here(sets[0])
    in_process = time.perf_counter() - t0
    t0 = time.perf_counter()
    with StaticsPool(workers) as pool:
        pool.start()
        started = time.perf_counter() - t0
        t0 = time.perf_counter()
        many = pool.build(sets[1])
        pooled = time.perf_counter() - t0
    ok = all(r[0] is not None for r in (*one.values(), *many.values()))
    return dict(lines=lines, nodes=int(one[0][0].statics.mesh.n_nodes) if ok else None, workers=workers,
                in_process_s=in_process, pool_s=pooled, pool_start_s=started, speedup=in_process / pooled,
                lines_per_s_in_process=lines / in_process, lines_per_s_pool=lines / pooled, all_built=ok)


#: the own-lines sweep workload: a Latin hypercube in which every variant is its own line (issue 20):
#: (path, low, high) of each random axis
OWN_LINES_AXES = (("catenary.contact_wire.tension_N", 18000.0, 26000.0),
                  ("catenary.messenger_wire.tension_N", 13000.0, 19000.0),
                  ("catenary.presag.midspan_m", 0.0, 0.08),
                  ("catenary.contact_wire.EI_N_m2", 150.0, 250.0))


def _toml_value(value) -> str:
    """A case override's value in TOML (numbers, strings, lists of them)."""
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return repr(value)


def measure_own_lines(overrides: dict, variants: int, device: str) -> dict:
    """The own-lines sweep workload: ``warpcat sweep`` of a Latin hypercube of ``variants`` variants of
    the full run's case and speed over :data:`OWN_LINES_AXES` (every variant its own line: its own
    statics, arrays and records), end to end (expansion, statics, dynamics, evaluation, Parquet) into a
    temporary directory. Returns the variants per second of the wall time and the manifest's ``run``
    entry (the sums of the phases, ``device_busy_fraction``)."""
    from warpcat.sweep import read_manifest, run_sweep

    fixed = {"scenario.speed_kmh": FULL["speed_kmh"], **overrides}
    text = [f'[sweep]\nbase = "{FULL["case"]}"\n', "[fixed]"]
    text += [f"{k} = {_toml_value(v)}" for k, v in fixed.items()]
    text += ["", "[sampling]", 'method = "lhs"', f"samples = {int(variants)}", "seed = 20"]
    for path, low, high in OWN_LINES_AXES:
        text += ["", "[[axes]]", f'path = "{path}"', 'distribution = "uniform"', f"low = {low!r}", f"high = {high!r}"]
    text += ["", "[output]", f"max_variants = {int(variants)}"]
    with tempfile.TemporaryDirectory() as tmp:
        spec = Path(tmp) / "own_lines.toml"
        spec.write_text("\n".join(text) + "\n")
        t0 = time.perf_counter()
        summary = run_sweep(spec, Path(tmp) / "out", device=device, progress=False)
        wall = time.perf_counter() - t0
        run = read_manifest(Path(tmp) / "out").get("run", {})
    return dict(variants=int(variants), axes=[a[0] for a in OWN_LINES_AXES], wall_s=wall,
                variants_per_s=variants / wall, ok=int(summary["std_N"].notna().sum()), run=run)


def _git_commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              cwd=Path(__file__).resolve().parent, timeout=5).stdout.strip() or "unknown"
    except Exception:
        return "unknown"


def run_bench(device: str = "cpu", quick: bool = False, steps: Optional[int] = None,
              batches=None, spans=None, meshes=None, baselines: bool = True, progress=print,
              layout: Optional[str] = None) -> dict:
    """Every workload on ``device``; returns the report (see :func:`to_markdown`).

    layout: the kernel layout of the full run and the batches (None: the device's default); the
    spans and mesh workloads use the default (the block layout does not fit their longer lines)."""
    import warp as wp

    init_warp(device)
    device = check_device(device)
    base = dict(QUICK_OVERRIDES) if quick else {}
    steps = steps or (200 if quick else 2000)
    batches = batches or ([1, 4] if quick else ([1, 16, 256, 4096, 16384] if device != "cpu" else [1, 2, 8]))
    spans = spans or ([3, 6] if quick else [10, 20, 50, 100])
    meshes = meshes or ([1.0, 0.5] if quick else [0.5, 0.25, 0.125])
    rows: list[Measurement] = []

    def add(m):
        if m is not None:
            rows.append(m)
            progress(f"{m.workload:12s} {m.solver:8s} V={m.variants:<6d} spans={m.spans:<4d} "
                     f"h={m.element_length_m:<6g} "
                     f"{m.runs_per_s:10.4g} runs/s {m.node_steps_per_s:10.4g} node-steps/s")

    add(measure_full(base, device, layout=layout))
    if wp.get_device(device).is_cpu:  # the scalar variant-loop kernel beside the default chain layout
        add(measure_steps("variant loop", base, 1, steps, device, layout="variant"))
    for v in batches:
        add(measure_steps("batch", base, v, steps, device, layout=layout))
    if wp.get_device(device).is_cpu:
        n_thr = LayoutOptions.from_environment().cpu_threads or usable_cores()
        v = max(batches[-1], 2 * n_thr)
        # 4x the steps: the per-launch cost (argument packing, thread hand-off) is then below 1 %
        add(measure_steps("cpu cores", base, v, 4 * steps, device, threads=1))
        add(measure_steps("cpu cores", base, v, 4 * steps, device, threads=n_thr))
    for n in spans:
        add(measure_steps("spans", {**base, "catenary.spans": n}, 1, steps, device))
    # the long line beside the short one (batch, one variant), in the same call: its spans and sections
    # are the case's (a quick run coarsens its mesh only)
    mesh_only = {k: v for k, v in base.items() if k == "scenario.element_length_m"}
    add(measure_steps("long line", mesh_only, 1, steps, device, layout=layout, case=LONG_LINE))
    for h in meshes:
        add(measure_steps("mesh", {**base, "scenario.element_length_m": h}, 1, steps, device))
    own = measure_own_lines(base, 8 if quick else (16 if wp.get_device(device).is_cpu else 1024), device)
    progress(f"{'own lines':12s} {own['variants']} variants, each its own line: {own['variants_per_s']:.3g} "
             f"variants/s, device busy {own['run'].get('device_busy_fraction')}")
    statics = measure_statics(base, 8 if quick else 32)
    if statics is not None:
        progress(f"{'statics':12s} {statics['lines']} lines: in-process {statics['in_process_s']:.3g} s, "
                 f"{statics['workers']} processes {statics['pool_s']:.3g} s ({statics['speedup']:.2f}x)")
    if baselines:
        if device != "cpu":
            add(measure_steps("engine cpu", base, 1, steps, "cpu"))
        add(measure_numpy(base, max(20, steps // 4)))
        add(measure_newmark(base, quick))
    dev = wp.get_device(device)
    report = dict(
        device=device, device_name=dev.name, host=platform.processor() or platform.machine(),
        warp_version=wp.config.version, commit=_git_commit(), quick=quick, steps_timed=steps,
        created=time.strftime("%Y-%m-%dT%H:%M:%S%z"), rows=[asdict(r) for r in rows], statics=statics,
        own_lines=own,
    )
    report["growth"] = growth_exponents(report)
    report["long_line"] = long_line_share(report)
    return report


def long_line_share(report: dict) -> Optional[dict]:
    """The long line's node-steps per second as a share of the short line's (the one-variant batch), on
    the same device in the same call; None without both rows."""
    rows = report["rows"]
    long = next((r for r in rows if r["workload"] == "long line"), None)
    short = next((r for r in rows if r["workload"] == "batch" and r["variants"] == 1), None)
    if long is None or short is None:
        return None
    return dict(nodes=long["nodes"], short_nodes=short["nodes"], note=long["note"], short_note=short["note"],
                share=long["node_steps_per_s"] / short["node_steps_per_s"])


def growth_exponents(report: dict) -> dict:
    """Fitted power laws of the cost (least squares in log-log), for the expected-scaling check:

    - ``full_run_vs_spans``: full-run time ~ spans^p, expected p = 2 (the line and the run grow);
    - ``full_run_vs_element``: full-run time ~ h^q, expected q = -2 (nodes and 1/dt grow);
    - ``step_vs_nodes``: time per step ~ nodes^r over both, expected r = 1 (linear per step).
    Only workloads with at least two points are fitted."""
    def fit(rows, x_of, y_of):
        if len(rows) < 2:
            return None
        x = np.log([x_of(r) for r in rows])
        y = np.log([y_of(r) for r in rows])
        return float(np.polyfit(x, y, 1)[0]) if np.ptp(x) > 0 else None

    spans = [r for r in report["rows"] if r["workload"] == "spans"]
    mesh = [r for r in report["rows"] if r["workload"] == "mesh"]
    step = lambda r: r["full_run_dynamics_s"] / r["steps_full_run"]
    return dict(full_run_vs_spans=fit(spans, lambda r: r["spans"], lambda r: r["full_run_dynamics_s"]),
                full_run_vs_element=fit(mesh, lambda r: r["element_length_m"], lambda r: r["full_run_dynamics_s"]),
                step_vs_nodes=fit(spans + mesh, lambda r: r["nodes"], step))


def to_markdown(report: dict) -> str:
    lines = [f"device: {report['device']} ({report['device_name']}), Warp {report['warp_version']}, "
             f"commit {report['commit']}, {report['created']}" + (", quick" if report["quick"] else ""), "",
             "| workload | solver | device | variants | spans | element [m] | nodes | steps timed | "
             "full-run dynamics [s] | runs/s | node-steps/s | peak host [MiB] | note |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in report["rows"]:
        full = f"{r['full_run_dynamics_s']:.4g}" + (" (extrap.)" if r["extrapolated"] else "")
        lines.append(f"| {r['workload']} | {r['solver']} | {r['device']} | {r['variants']} | {r['spans']} | "
                     f"{r['element_length_m']:g} | {r['nodes']} | {r['steps_timed']} | {full} | "
                     f"{r['runs_per_s']:.4g} | "
                     f"{r['node_steps_per_s']:.4g} | {r['peak_host_mib']:.0f} | {r['note']} |")
    full = [r for r in report["rows"] if r["workload"] == "full run"]
    if full:
        ph = full[0]["phases_s"]
        lines += ["", "full run phases [s]: " + ", ".join(f"{k[:-2]} {v:.3f}" for k, v in ph.items())]
    st = report.get("statics")
    if st:
        lines += ["", f"statics of {st['lines']} distinct lines ({st['nodes']} nodes each): in this process "
                      f"{st['in_process_s']:.3g} s, {st['workers']} worker processes {st['pool_s']:.3g} s "
                      f"(**{st['speedup']:.2f}x**; their start {st['pool_start_s']:.2g} s)"]
    own = report.get("own_lines")
    if own:
        run = own["run"]
        lines += ["", f"own-lines sweep ({own['variants']} variants, each its own line, end to end): "
                      f"**{own['variants_per_s']:.3g} variants/s** (wall {own['wall_s']:.3g} s: statics "
                      f"{run.get('statics_s')} s, dynamics {run.get('dynamics_s')} s, evaluation "
                      f"{run.get('evaluation_s')} s; device busy {run.get('device_busy_fraction')})"]
    ll = report.get("long_line")
    if ll:
        lines += ["", f"long line ({ll['nodes']} nodes, {ll['note']}): **{100 * ll['share']:.0f} %** of the short "
                      f"line's node-steps per second ({ll['short_nodes']} nodes, {ll['short_note']})"]
    g = report.get("growth") or growth_exponents(report)
    expected = dict(full_run_vs_spans=2, full_run_vs_element=-2, step_vs_nodes=1)
    lines += ["", "cost growth (fitted exponent, expected): " + ", ".join(
        f"{k} {v:.2f} ({expected[k]})" for k, v in g.items() if v is not None)]
    return "\n".join(lines)


def write_report(report: dict, json_path: Optional[str], md_path: Optional[str]) -> None:
    from warpcat.io.atomic import atomic_write_text

    if json_path:
        atomic_write_text(Path(json_path), json.dumps(report, indent=1))
    if md_path:
        atomic_write_text(Path(md_path), to_markdown(report) + "\n")
