"""Running one batch of a sweep (one task): statics, the engine, the evaluation and the part files.

:func:`run_batch` is :func:`prepare_batch` (the CPU part: each variant's case and its statics,
:func:`warpcat.model.system.build_system`), :func:`simulate_batch` (the batch advanced by the engine
in one go; variants whose ``topology_key`` differs from the plan's prediction run as separate engine
batches) and :func:`finish_batch` (every variant that ran evaluated, :mod:`warpcat.sweep.evaluate`,
and the batch's part files written: the summary part last, its presence marks the batch complete).
A variant that fails gets a status and a message and the batch goes on. The time step is one per
engine batch (the smallest of its variants'; with replicates, variants of another step run as an
engine batch of their own); the summary's ``dt_s`` column gives it.
"""
from __future__ import annotations

import socket
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

from warpcat.engine import Batch, LayoutOptions, check_device, init_warp, make_stepper, run_to_end
from warpcat.errors import InputError
from warpcat.io.atomic import write_parquet
from warpcat.model.parallel import StaticsPool, build_here
from warpcat.model.system import MAX_STEPS
from warpcat.result import Result
from warpcat.sweep.evaluate import evaluate_groups, summary_table, timeseries_table
from warpcat.sweep.plan import BatchJob, variant_case
from warpcat.sweep.store import now, summary_part, timeseries_part

__all__ = ["run_batch", "prepare_batch", "simulate_batch", "finish_batch", "PreparedBatch", "SimulatedBatch",
           "MAX_STEPS"]


def _engine_key(system, own_time_step: bool = False) -> tuple:
    """Variants with equal keys can share one engine batch. ``own_time_step``: only variants of one
    time step share a batch (a sweep with replicates: a replicate's line as built may move its stable
    step across a step-count boundary, and a batch runs at its variants' smallest step, so its
    result would depend on its batch companions)."""
    sc = system.case.scenario
    key = tuple(system.topology_key) + (sc.precision, sc.sample_rate_hz)
    return key + (system.steps_per_sample,) if own_time_step else key


def _worker_name() -> str:
    """The Dask worker running this task, or "in-process"."""
    if "distributed" not in sys.modules:
        return "in-process"
    try:
        from distributed import get_worker

        w = get_worker()
        return str(w.name if w.name is not None else w.address)
    except (ImportError, ValueError):
        return "in-process"


def _check_steps(system) -> None:
    """InputError if the variant needs more than :data:`~warpcat.model.system.MAX_STEPS` time steps (ten
    times the longest real runs: a stiffness or a mass so extreme that the stable step is absurdly
    small is refused as invalid input instead of running for days)."""
    if system.n_steps <= MAX_STEPS:
        return
    case = system.case
    raise InputError(
        case.source, "scenario.time_step_s", case.scenario.time_step_s,
        f"the time step of this variant, {system.dt_s:.3g} s (stable limit {system.dt_stable_s:.3g} s), needs "
        f"{system.n_steps:.3g} steps for the run, more than {MAX_STEPS:.0e}: a stiffness is too high or a mass too "
        "small (scenario.contact_stiffness_N_per_m, the wires' EA_N, the dropper and support stiffnesses, "
        "pantograph.masses_kg), or scenario.sample_rate_hz too high")


@dataclass
class PreparedBatch:
    """The CPU part of a batch before the engine runs: every variant's case and system, or why not."""

    cases: dict
    systems: dict
    status: dict
    message: dict
    n_panto: dict
    statics_s: float


def prepare_batch(job: BatchJob, pool: Optional[StaticsPool] = None) -> PreparedBatch:
    """Cases and engine systems (statics) of a batch's variants; a variant whose input or statics
    fail gets its status and message instead. Pure CPU work: the in-process runner does it for the
    next batch while the device runs the current one. pool: a :class:`~warpcat.model.parallel.StaticsPool`
    that builds the systems in worker processes when the batch has enough distinct lines (the same
    systems, bit for bit); None: in this process."""
    t_start = time.perf_counter()
    spec = job.spec
    status, message, cases, systems, n_panto = {}, {}, {}, {}, {}
    for row in job.rows:
        vid = int(row["variant"])
        n_panto[vid] = spec.base_case.scenario.pantographs
        try:
            cases[vid] = variant_case(spec, row)
            n_panto[vid] = cases[vid].scenario.pantographs
        except InputError as e:
            status[vid], message[vid] = "invalid_input", str(e)
        except Exception as e:  # noqa: BLE001 -- any failure of one variant is reported, not raised
            status[vid], message[vid] = "statics_failed", f"{type(e).__name__}: {e}"
    built = pool.build(cases) if pool is not None else build_here(cases)
    for vid, (system, kind, text) in built.items():
        if system is None:
            status[vid], message[vid] = kind, text
            continue
        try:
            _check_steps(system)
            systems[vid] = system
        except InputError as e:
            status[vid], message[vid] = "invalid_input", str(e)
    return PreparedBatch(cases, systems, status, message, n_panto, time.perf_counter() - t_start)


@dataclass
class SimulatedBatch:
    """A batch after the engine, before evaluation: each engine group's variants and its Result
    (a group whose engine failed is left out; its variants have their status already)."""

    job: BatchJob
    prep: PreparedBatch
    device: str
    groups: list
    status: dict
    message: dict
    timings: dict
    t_start: float


def run_batch(job: BatchJob, progress: Optional[Callable[[float], None]] = None,
              prepared: Optional[PreparedBatch] = None) -> dict:
    """Simulate and evaluate one batch and write its part files; returns a small report.

    ``progress(variants)`` is called with fractions of variants as the engine advances.
    prepared: the batch's :func:`prepare_batch`, if done already (else it is done here).
    """
    return finish_batch(simulate_batch(job, progress, prepared))


def simulate_batch(job: BatchJob, progress: Optional[Callable[[float], None]] = None,
                   prepared: Optional[PreparedBatch] = None) -> SimulatedBatch:
    """The engine part of :func:`run_batch`: the batch's variants simulated, grouped by engine
    key (one Batch each). The in-process runner evaluates one batch (:func:`finish_batch`) in a
    thread while the device runs the next."""
    t_start = time.perf_counter()
    spec = job.spec
    tick = progress or (lambda x: None)
    init_warp(job.device)
    device = check_device(job.device)
    options = LayoutOptions.from_environment()
    prep = prepared if prepared is not None else prepare_batch(job)
    systems = prep.systems
    status, message = dict(prep.status), dict(prep.message)
    tick(float(len(status)))  # the variants that failed before the engine
    groups: dict = {}
    for vid, s in systems.items():
        groups.setdefault(_engine_key(s, own_time_step=spec.replicates is not None), []).append(vid)
    timings = {"statics_s": prep.statics_s if prepared is not None else time.perf_counter() - t_start,
               "dynamics_s": 0.0, "evaluation_s": 0.0}
    done = []
    for members in groups.values():
        t0 = time.perf_counter()
        V = len(members)
        try:
            batch = Batch([systems[v] for v in members], device)
            stepper = make_stepper(batch, spec.execution.layout, options)
            last = [0]

            def engine_progress(done, total, V=V, last=last):
                tick(V * (done - last[0]) / total)
                last[0] = done

            run_to_end(stepper, progress=engine_progress)
            result = Result.from_batch(batch, {})
        except Exception as e:  # noqa: BLE001
            for v in members:
                status[v], message[v] = "engine_error", f"{type(e).__name__}: {e}"
            continue
        finally:
            batch = stepper = None  # the device arrays go before the next group's
        timings["dynamics_s"] += time.perf_counter() - t0
        done.append((members, result))
    return SimulatedBatch(job, prep, device, done, status, message, timings, t_start)


def finish_batch(sim: SimulatedBatch) -> dict:
    """The evaluation part of :func:`run_batch`: statistics of every variant the engine ran, the
    summary (and time-series) part files written, the batch's report."""
    job, spec, device = sim.job, sim.job.spec, sim.device
    status, message, timings = sim.status, sim.message, sim.timings
    n = len(job.rows)
    ev = evaluate_groups(spec, sim.groups, status, message, job.timeseries, timings)
    summary = summary_table(spec, job.rows, job.batch, job.dtypes, sim.prep.n_panto, status, message, ev)
    for k, (name, value) in enumerate(job.extra.items()):  # e.g. the optimiser's generation, after "batch"
        summary.insert(3 + k, name, value)
    dts = sorted(set(ev.dt_s.values()))
    element = sorted({c.scenario.element_length_m for c in sim.prep.cases.values()})
    meta = dict(job.meta)
    meta.update(kind="summary", batch=job.batch, n_variants=n, device=str(device), host=socket.gethostname(),
                dt_s=",".join(f"{d:.6g}" for d in dts) or "none",
                element_length_m=",".join(f"{e:g}" for e in element) or meta.get("element_length_m", ""),
                created=now())
    out = Path(job.out_dir)
    if job.timeseries:
        write_parquet(timeseries_table(spec, ev), timeseries_part(out, job.batch),
                      {**meta, "kind": "timeseries", "timeseries_rate_hz": spec.output.timeseries_rate_hz})
    # the summary part last: its presence marks the batch complete
    write_parquet(summary, summary_part(out, job.batch), meta)
    counts: dict = {}
    for row in job.rows:
        st = status.get(int(row["variant"]), "engine_error")
        counts[st] = counts.get(st, 0) + 1
    timings["wall_s"] = time.perf_counter() - sim.t_start
    return {"batch": job.batch, "n_variants": n, "status_counts": counts, "device": str(device),
            "host": socket.gethostname(), "worker": _worker_name(), "dt_s": dts,
            "timings": {k: round(v, 3) for k, v in timings.items()}}
