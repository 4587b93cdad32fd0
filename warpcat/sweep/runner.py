"""Running a sweep: batches of variants of one topology, in-process or on a Dask cluster.

1. :func:`warpcat.sweep.design.expand` gives the variants table.
2. :func:`plan_batches` builds every variant's Case (an invalid one goes to a batch of invalid
   variants), groups the variants by topology (mesh topology, support and bending layout,
   pantographs, stages, precision, sample rate) and cuts each group, in variant order, into batches
   of at most ``max_batch_size`` variants and ``max_batch_memory_mb`` of estimated device memory.
   The plan depends only on the spec and the device kind (CPU or GPU), so the same spec gives the
   same batches, and it is stored with the design (``variants.parquet``, column ``batch``): a
   resumed sweep runs exactly the batches of the first run.
3. :func:`run_batch` (one task per batch) solves the statics of each variant
   (:func:`warpcat.model.system.build_system`), advances the batch with the engine in one go
   (variants whose ``topology_key`` differs from the plan's prediction run as separate engine
   batches), evaluates every variant that ran (:func:`warpcat.evaluate`) and writes its part files.
   A variant that fails gets a status and a message and the batch goes on:

   ============== ==== ==========================================================================
   status         code meaning
   ============== ==== ==========================================================================
   ok             0    simulated and evaluated
   unstable       1    the engine stopped it: non-finite or runaway state (Result.status != 0)
   invalid_input  2    its parameters make an invalid case (InputError, e.g. a derived value)
   statics_failed 3    no static equilibrium (or another error while building the system)
   non_finite     4    non-finite contact force although the engine did not stop it
   evaluation_failed 5 the evaluation raised (e.g. an analysis window outside the line)
   engine_error   6    the engine raised for its batch (every variant of that engine batch)
   ============== ==== ==========================================================================

The time step is one per engine batch (the smallest of its variants'); the summary's ``dt_s``
column gives it.
"""
from __future__ import annotations

import math
import shlex
import signal
import socket
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Callable, Optional

import numpy as np
import pandas as pd

from warpcat.errors import InputError, Interrupted, SimulationError, WarpcatError
from warpcat.sweep import store
from warpcat.sweep.design import derived_values, expand
from warpcat.formula import FormulaError
from warpcat.sweep.spec import STATISTICS, SweepSpec, check_output_size, load_sweep, overrides_for

__all__ = ["run_sweep", "run_batch", "plan_batches", "variant_case", "BatchJob", "STATUS_CODES", "resume_command",
           "SUMMARY_EVAL_COLUMNS", "format_report"]

STATUS_CODES = {"ok": 0, "unstable": 1, "invalid_input": 2, "statics_failed": 3, "non_finite": 4,
                "evaluation_failed": 5, "engine_error": 6}

# Columns of warpcat.evaluate (unit in the name) with their dtypes in the summary (nullable for failed rows).
SUMMARY_EVAL_COLUMNS = {
    "speed_kmh": "float64",
    **{s: "float64" for s in STATISTICS},
    "window_first_span": "Int64", "window_last_span": "Int64", "lowpass_hz": "float64", "filter_order": "Int64",
    "n_samples_window": "Int64",
}
CRITERIA_COLUMNS = {
    "target_mean_N": "float64", "mean_deviation_from_target_N": "float64",
    "crit_std_pass": "boolean", "crit_std_margin_N": "float64",
    "crit_stat_max_pass": "boolean", "crit_stat_max_margin_N": "float64", "crit_stat_max_speed_in_scope": "boolean",
    "crit_stat_min_pass": "boolean", "crit_stat_min_margin_N": "float64",
    "crit_uplift_pass": "boolean", "crit_uplift_margin_mm": "float64",
    "crit_vertical_range_pass": "boolean", "crit_vertical_range_margin_mm": "float64",
    "crit_loss_of_contact_pass": "boolean", "crit_loss_of_contact_margin_percent": "float64",
    "crit_all_pass": "boolean",
}
TIMESERIES_COLUMNS = {"variant": "int32", "pantograph": "int16", "time_s": "float32", "x_m": "float32",
                      "contact_force_N": "float32", "contact_force_filtered_N": "float32",
                      "contact_loss_fraction": "float32", "head_z_m": "float32"}
DEFAULT_BATCH_SIZE = {"cpu": 4, "cuda": 1024}
DEFAULT_BATCH_MEMORY_MB = {"cpu": 2048.0, "cuda": 8192.0}


def _device_kind(device: str) -> str:
    return "cuda" if str(device).startswith("cuda") else "cpu"


def _plain(v):
    """numpy scalars to Python numbers; NA to None."""
    if v is None or v is pd.NA:
        return None
    if hasattr(v, "tolist") and not isinstance(v, (str, bytes)):
        return v.tolist()
    return v


def _is_missing(v) -> bool:
    return v is None or v is pd.NA or (isinstance(v, float) and math.isnan(v))


# --------------------------------------------------------------------------------------------------
# Cases of the variants and the batch plan
# --------------------------------------------------------------------------------------------------


def variant_case(spec: SweepSpec, row: dict):
    """The Case of one variant (a row of the variants table); InputError if its parameters are invalid."""
    params = {p: row[p] for p in spec.parameters}
    for d in spec.derived:
        if _is_missing(params.get(d.path)):
            axes_only = {a.path: params[a.path] for a in spec.axes}
            _, error = derived_values(spec, axes_only)
            raise InputError(spec.source, f"{d.field}.formula", d.formula.text, error or "the formula failed")
    try:
        over = overrides_for(params, spec.base_case.raw)
    except (KeyError, IndexError, TypeError) as e:
        raise InputError(spec.source, "axes", params, f"cannot set the parameters: {e}") from None
    return spec.base_case.with_overrides(over)


def _geometry(case) -> tuple:
    cat, sc = case.catenary, case.scenario
    return (cat.type, cat.spans, cat.span_lengths_m, cat.droppers.positions_m,
            cat.stitch_wire.length_m if cat.stitch_wire is not None else None,
            cat.supports.steady_arm, cat.locator is not None, sc.element_length_m)


def _layout(case) -> tuple:
    cat, sc = case.catenary, case.scenario
    sup = cat.supports
    return (sup.messenger_support, sup.steady_arm, sup.steady_arm_stiffness_N_per_m > 0, cat.wire_ends,
            cat.contact_wire.EI_N_m2 > 0, cat.messenger_wire.EI_N_m2 > 0,
            cat.stitch_wire.EI_N_m2 > 0 if cat.stitch_wire is not None else None,
            sc.pantographs, case.pantograph.stages, sc.precision, sc.sample_rate_hz)


def _engine_key(system) -> tuple:
    """Variants with equal keys can share one engine batch."""
    sc = system.case.scenario
    return tuple(system.topology_key) + (sc.precision, sc.sample_rate_hz)


def _variant_bytes(case, mesh) -> float:
    """Estimated device memory of one variant [bytes]: state, model arrays and recorded channels."""
    sc = case.scenario
    fsize = 4 if sc.precision == "float32" else 8
    n = mesh.n_nodes
    bars = len(mesh.elem_i) + len(mesh.dropper_upper) + len(mesh.locator_pin)
    duration = (case.catenary.length_m + (sc.pantographs - 1) * sc.pantograph_spacing_m) / (sc.speed_kmh / 3.6)
    ns = duration * sc.sample_rate_hz
    P, S, N = sc.pantographs, case.pantograph.stages, len(mesh.support_x_m)
    per = n * 3 * 5 + n * 2 + bars * 12 + ns * (P * (3 + S) + N + 1)
    return 2.0 * fsize * per  # x2: integer arrays, slack bookkeeping and headroom


def plan_batches(spec: SweepSpec, design: pd.DataFrame, device: str = "cpu") -> tuple[np.ndarray, list[dict]]:
    """The batch of every variant and the batches' descriptions (batch, group, variants, est. memory)."""
    from warpcat.model.mesh import build_mesh

    kind = _device_kind(device)
    max_size = spec.execution.max_batch_size or DEFAULT_BATCH_SIZE[kind]
    budget = (spec.execution.max_batch_memory_mb or DEFAULT_BATCH_MEMORY_MB[kind]) * 1e6
    meshes: dict = {}
    groups: dict = {}
    cols = ["variant"] + spec.parameters
    for row in design[cols].to_dict("records"):
        try:
            case = variant_case(spec, row)
            g = _geometry(case)
            if g not in meshes:
                meshes[g] = build_mesh(case.catenary, case.scenario.element_length_m)
            mesh = meshes[g]
            key = (mesh.topology_key(), _layout(case))
            nbytes = _variant_bytes(case, mesh)
        except (InputError, FormulaError, SimulationError, ValueError, ArithmeticError):
            key, nbytes = ("invalid",), 0.0
        groups.setdefault(key, []).append((int(row["variant"]), nbytes))
    batch_of = np.full(len(design), -1, dtype=np.int64)
    position = {int(v): i for i, v in enumerate(design["variant"])}
    batches: list[dict] = []
    for gi, (key, members) in enumerate(groups.items()):
        current: list[int] = []
        mem = 0.0

        def close():
            batches.append({"batch": len(batches), "group": gi, "invalid": key == ("invalid",),
                            "variants": list(current), "memory_mb": round(mem / 1e6, 3)})

        for vid, nbytes in members:
            if current and (len(current) >= max_size or mem + nbytes > budget):
                close()
                current, mem = [], 0.0
            current.append(vid)
            mem += nbytes
        if current:
            close()
    for b in batches:
        for vid in b["variants"]:
            batch_of[position[vid]] = b["batch"]
    return batch_of, batches


# --------------------------------------------------------------------------------------------------
# One batch
# --------------------------------------------------------------------------------------------------


@dataclass
class BatchJob:
    """Everything a worker needs for one batch (picklable)."""

    spec: SweepSpec
    batch: int
    rows: list            # variant rows: {"variant": id, <parameter>: value, ...}
    device: str
    out_dir: str
    timeseries: bool
    meta: dict = field(default_factory=dict)
    dtypes: dict = field(default_factory=dict)  # parameter column -> dtype of the variants table


def _eval_columns(spec: SweepSpec) -> dict:
    cols = {k: v for k, v in SUMMARY_EVAL_COLUMNS.items() if k not in STATISTICS or k in spec.evaluation.statistics}
    if spec.evaluation.criteria_enabled:
        cols.update(CRITERIA_COLUMNS)
    return cols


def _sliced(result, idx: list[int], ids: list[int]):
    """A view of ``result`` with the variants ``idx`` only, for :func:`warpcat.evaluate`."""
    return SimpleNamespace(
        time_s=result.time_s, sample_rate_hz=result.sample_rate_hz, head_x_m=result.head_x_m[idx],
        contact_force_N=result.contact_force_N[idx], contact_loss_fraction=result.contact_loss_fraction[idx],
        head_z_m=result.head_z_m[idx], uplift_m=result.uplift_m[idx], support_x_m=result.support_x_m,
        speed_kmh=result.speed_kmh[idx], cases=[result.cases[i] for i in idx], variant_ids=np.asarray(ids),
    )


def _evaluate(spec: SweepSpec, result, idx: list[int], ids: list[int]):
    """(statistics DataFrame, {variant id: error message}) of the variants ``idx`` of ``result``."""
    import warpcat

    ev = spec.evaluation
    kw = dict(window=ev.window, lowpass_hz=ev.lowpass_hz, filter_order=ev.filter_order, criteria=ev.criteria)
    if not idx:
        return pd.DataFrame(), {}
    try:
        return warpcat.evaluate(_sliced(result, idx, ids), **kw), {}
    except ValueError:
        pass
    frames, errors = [], {}
    for i, vid in zip(idx, ids):
        try:
            frames.append(warpcat.evaluate(_sliced(result, [i], [vid]), **kw))
        except ValueError as e:
            errors[vid] = str(e)
    return (pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()), errors


def _block_mean(x: np.ndarray, valid: np.ndarray, k: int) -> np.ndarray:
    """Means over blocks of ``k`` samples of the ``valid`` samples of ``x`` (NaN where a block has none)."""
    pad = (-len(x)) % k
    xb = np.concatenate([np.where(valid, x, 0.0), np.zeros(pad)]).reshape(-1, k)
    cnt = np.concatenate([valid, np.zeros(pad, bool)]).reshape(-1, k).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(cnt > 0, xb.sum(axis=1) / np.maximum(cnt, 1), np.nan)


def _timeseries(spec: SweepSpec, result, idx: list[int], ids: list[int]) -> pd.DataFrame:
    """Long table of the contact channels of the variants ``idx``: means over blocks of samples at the
    output rate (only samples with the pantograph on the line); the filtered force is the evaluation's
    zero-phase low-pass."""
    from warpcat.analysis.evaluate import filter_on_line

    frames = []
    for i, vid in zip(idx, ids):
        fs = result.sample_rate_hz
        k = max(1, int(round(fs / spec.output.timeseries_rate_hz)))
        case = result.cases[i]
        fc = spec.evaluation.lowpass_hz or case.evaluation.lowpass_hz
        order = spec.evaluation.filter_order or case.evaluation.filter_order
        for p in range(result.head_x_m.shape[1]):
            hx = result.head_x_m[i, p]
            on = np.isfinite(hx)
            if not on.any():
                continue
            force = result.contact_force_N[i, p]
            filt = filter_on_line(force, hx, fs, fc, order, needed=np.zeros(len(hx), bool))
            t_mid = result.time_s - 0.5 / fs  # the force is the mean over each sample interval
            keep = np.isfinite(_block_mean(t_mid, on, k))
            cols = {}
            for name, x in (("time_s", t_mid), ("x_m", hx), ("contact_force_N", force),
                            ("contact_force_filtered_N", filt),
                            ("contact_loss_fraction", result.contact_loss_fraction[i, p]),
                            ("head_z_m", result.head_z_m[i, p])):
                cols[name] = _block_mean(x, on & np.isfinite(x), k)[keep]
            m = int(keep.sum())
            frames.append(pd.DataFrame({"variant": np.full(m, vid), "pantograph": np.full(m, p), **cols}))
    df = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame({c: [] for c in TIMESERIES_COLUMNS})
    return df[list(TIMESERIES_COLUMNS)].astype(TIMESERIES_COLUMNS)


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


#: Most time steps of one variant: ten times the longest real runs (100 spans, 0.05 m elements).
#: A variant beyond it (a stiffness or a mass so extreme that the stable step is absurdly small) is
#: refused as invalid input instead of running for days.
from warpcat.model.system import MAX_STEPS  # noqa: E402  (build_system refuses longer runs itself)


def _check_steps(system) -> None:
    """InputError if the variant needs more than :data:`MAX_STEPS` time steps."""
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


def prepare_batch(job: BatchJob) -> PreparedBatch:
    """Cases and engine systems (statics) of a batch's variants; a variant whose input or statics
    fail gets its status and message instead. Pure CPU work: the in-process runner does it for the
    next batch while the device runs the current one."""
    from warpcat.model.system import build_system

    t_start = time.perf_counter()
    spec = job.spec
    status, message, cases, systems, n_panto = {}, {}, {}, {}, {}
    for row in job.rows:
        vid = int(row["variant"])
        n_panto[vid] = spec.base_case.scenario.pantographs
        try:
            case = variant_case(spec, row)
            cases[vid] = case
            n_panto[vid] = case.scenario.pantographs
            system = build_system(case)
            _check_steps(system)
            systems[vid] = system
        except InputError as e:
            status[vid], message[vid] = "invalid_input", str(e)
        except SimulationError as e:
            status[vid], message[vid] = "statics_failed", str(e)
        except Exception as e:  # noqa: BLE001: any failure of one variant's statics is reported, not raised
            status[vid], message[vid] = "statics_failed", f"{type(e).__name__}: {e}"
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
    from warpcat.engine import Batch, _check_device, _init_warp
    from warpcat.result import Result

    t_start = time.perf_counter()
    spec = job.spec
    tick = progress or (lambda x: None)
    _init_warp()
    device = _check_device(job.device)
    prep = prepared if prepared is not None else prepare_batch(job)
    systems = prep.systems
    status, message = dict(prep.status), dict(prep.message)
    tick(float(len(status)))  # the variants that failed before the engine
    groups: dict = {}
    for vid, s in systems.items():
        groups.setdefault(_engine_key(s), []).append(vid)
    timings = {"statics_s": prep.statics_s if prepared is not None else time.perf_counter() - t_start,
               "dynamics_s": 0.0, "evaluation_s": 0.0}
    done = []
    for members in groups.values():
        t0 = time.perf_counter()
        V = len(members)
        try:
            batch = Batch([systems[v] for v in members], device, layout=spec.execution.layout)
            last = [0]

            def engine_progress(done, total, V=V, last=last):
                tick(V * (done - last[0]) / total)
                last[0] = done

            batch.run(progress=engine_progress)
            result = Result.from_batch(batch, {})
        except Exception as e:  # noqa: BLE001
            for v in members:
                status[v], message[v] = "engine_error", f"{type(e).__name__}: {e}"
            continue
        finally:
            batch = None  # the device arrays go before the next group's
        timings["dynamics_s"] += time.perf_counter() - t0
        done.append((members, result))
    return SimulatedBatch(job, prep, device, done, status, message, timings, t_start)


def finish_batch(sim: SimulatedBatch) -> dict:
    """The evaluation part of :func:`run_batch`: statistics of every variant the engine ran, the
    summary (and time-series) part files written, the batch's report."""
    job, spec, device = sim.job, sim.job.spec, sim.device
    cases, n_panto = sim.prep.cases, sim.prep.n_panto
    status, message, timings, t_start = sim.status, sim.message, sim.timings, sim.t_start
    n = len(job.rows)
    stats = {}
    dts = {}
    fail_t = {}
    ts_frames = []
    for members, result in sim.groups:
        t0 = time.perf_counter()
        ok_idx, ok_ids = [], []
        for i, v in enumerate(members):
            dts[v] = float(result.dt_s)
            if result.status[i] != 0:
                fail_t[v] = float(result.failure_time_s[i])
                status[v] = "unstable"
                where = result.failure_where[i] if result.failure_where else ""
                message[v] = (f"the engine stopped the variant: non-finite or runaway state at t = {fail_t[v]:.4f} s"
                              f"{', ' + where if where else ''} (dt = {result.dt_s:.4g} s)")
                continue
            on = np.isfinite(result.head_x_m[i])
            if not np.isfinite(result.contact_force_N[i][on]).all():
                status[v], message[v] = "non_finite", "non-finite contact force on the line"
                continue
            ok_idx.append(i)
            ok_ids.append(v)
        df, errors = _evaluate(spec, result, ok_idx, ok_ids)
        for v, msg in errors.items():
            status[v], message[v] = "evaluation_failed", msg
        if len(df):
            for rec in df.to_dict("records"):
                v = int(rec["variant"])
                if not np.isfinite(rec.get("mean_N", np.nan)):
                    status[v], message[v] = "non_finite", "non-finite mean contact force"
                    continue
                stats[(v, int(rec["pantograph"]))] = rec
                status.setdefault(v, "ok")
                message.setdefault(v, "")
        if job.timeseries:
            good = [(i, v) for i, v in zip(ok_idx, ok_ids) if status.get(v) == "ok"]
            if good:
                ts_frames.append(_timeseries(spec, result, [g[0] for g in good], [g[1] for g in good]))
        timings["evaluation_s"] += time.perf_counter() - t0

    eval_cols = _eval_columns(spec)
    records = []
    for row in job.rows:
        vid = int(row["variant"])
        st = status.get(vid, "engine_error")
        for p in range(max(1, int(n_panto[vid]))):
            rec = {"variant": vid, "pantograph": p, "batch": job.batch}
            for c in spec.parameters:
                rec[c] = _plain(row[c])
            rec.update(status=st, status_code=STATUS_CODES[st], message=message.get(vid, ""),
                       dt_s=dts.get(vid, np.nan), failure_time_s=fail_t.get(vid, np.nan))
            s = stats.get((vid, p), {})
            for c in eval_cols:
                rec[c] = _plain(s.get(c)) if st == "ok" else None
            records.append(rec)
    columns = ["variant", "pantograph", "batch", *spec.parameters, "status", "status_code", "message", "dt_s",
               "failure_time_s", *eval_cols]
    summary = pd.DataFrame.from_records(records, columns=columns)
    dtypes = {"variant": "int64", "pantograph": "int64", "batch": "int64", "status": "object",
              "status_code": "int64", "message": "object", "dt_s": "float64", "failure_time_s": "float64",
              **eval_cols}
    for c in spec.parameters:
        dtypes[c] = job.dtypes.get(c, "object")
    for c, t in dtypes.items():
        if t == "float64":
            summary[c] = pd.to_numeric(summary[c], errors="coerce").astype("float64")
        elif t != "object":
            summary[c] = summary[c].astype(t)
    element = sorted({c.scenario.element_length_m for c in cases.values()})
    meta = dict(job.meta)
    meta.update(kind="summary", batch=job.batch, n_variants=n, device=str(device), host=socket.gethostname(),
                dt_s=",".join(f"{d:.6g}" for d in sorted(set(dts.values()))) or "none",
                element_length_m=",".join(f"{e:g}" for e in element) or meta.get("element_length_m", ""),
                created=store.now())
    out = Path(job.out_dir)
    if job.timeseries:
        ts = pd.concat(ts_frames, ignore_index=True) if ts_frames else _timeseries(spec, None, [], [])
        store.write_parquet(ts, store.timeseries_part(out, job.batch),
                            {**meta, "kind": "timeseries", "timeseries_rate_hz": spec.output.timeseries_rate_hz})
    # the summary part last: its presence marks the batch complete
    store.write_parquet(summary, store.summary_part(out, job.batch), meta)
    counts: dict = {}
    for row in job.rows:
        st = status.get(int(row["variant"]), "engine_error")
        counts[st] = counts.get(st, 0) + 1
    timings["wall_s"] = time.perf_counter() - t_start
    return {"batch": job.batch, "n_variants": n, "status_counts": counts, "device": str(device),
            "host": socket.gethostname(), "worker": _worker_name(), "dt_s": sorted(set(dts.values())),
            "timings": {k: round(v, 3) for k, v in timings.items()}}


# --------------------------------------------------------------------------------------------------
# The sweep
# --------------------------------------------------------------------------------------------------


class _PlainProgress:
    """A progress line on stderr when tqdm is not installed (same methods as the tqdm bar used here)."""

    def __init__(self, total: int, initial: int, disable: bool):
        self.total, self.n, self.disable = total, initial, disable
        self.start = self.last = time.perf_counter()
        self.postfix = ""

    def update(self, x: float) -> None:
        self.n += x
        self.refresh()

    def set_postfix_str(self, text: str, refresh: bool = True) -> None:
        self.postfix = text

    def refresh(self) -> None:
        now = time.perf_counter()
        if self.disable or (now - self.last < 1.0 and self.n < self.total):
            return
        self.last = now
        el = now - self.start
        rate = self.n / el if el > 0 else 0.0
        eta = (self.total - self.n) / rate if rate > 0 else float("nan")
        print(f"\r{self.n:.0f}/{self.total} variants, {el:.0f} s, {rate:.2f} variants/s, ETA {eta:.0f} s"
              f"{', ' + self.postfix if self.postfix else ''}", end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        if not self.disable:
            print(file=sys.stderr)


def _progress_bar(total: int, initial: int, enabled: bool):
    try:
        from tqdm.auto import tqdm
    except ImportError:  # tqdm is optional: a plain progress line instead
        return _PlainProgress(total, initial, not enabled)
    return tqdm(total=total, initial=initial, unit="variant", disable=not enabled, file=sys.stderr,
                dynamic_ncols=True, smoothing=0.1,
                bar_format="{l_bar}{bar}| {n:.0f}/{total_fmt} variants [{elapsed}<{remaining}, {rate_fmt}{postfix}]")


def format_report(summary: pd.DataFrame, wall_s: float, n_run: int, n_skipped: int, out_dir,
                  n_run_variants: int = 0) -> str:
    """The end-of-sweep summary: counts by status, wall time, throughput, files."""
    if summary.empty:
        return f"no results in {out_dir}"
    per_variant = summary.drop_duplicates("variant")
    counts = per_variant["status"].value_counts()
    n = len(per_variant)
    ok = int(counts.get("ok", 0))
    failed = ", ".join(f"{int(c)} {s}" for s, c in counts.items() if s != "ok")
    lines = [f"{n} variants in {summary['batch'].nunique()} batches: {ok} ok"
             + (f", {n - ok} failed ({failed})" if n > ok else "")]
    ran = f"{n_run} batches run" + (f", {n_skipped} already complete (resumed)" if n_skipped else "")
    lines.append(f"{ran}; wall {wall_s:.1f} s" + (f" ({n_run_variants / wall_s:.2f} variants/s)"
                                                   if wall_s > 0 and n_run_variants else ""))
    if n > ok:
        bad = per_variant[per_variant["status"] != "ok"].head(5)
        for _, r in bad.iterrows():
            lines.append(f"  variant {r['variant']}: {r['status']}: {r['message']}")
        if n - ok > 5:
            lines.append(f"  ... and {n - ok - 5} more (see the summary's status and message columns)")
    if "crit_all_pass" in summary and ok:
        good = summary[summary["status"] == "ok"]
        lines.append(f"criteria met (all) by {int(good['crit_all_pass'].fillna(False).sum())} of {len(good)} "
                     "variant-pantograph rows")
    lines.append(f"wrote {out_dir}/variants.parquet, summary/, manifest.json"
                 + (", timeseries/" if (Path(out_dir) / "timeseries").is_dir() else ""))
    return "\n".join(lines)


def _manifest(spec, device, scheduler, timeseries, batches, done, reports, created, complete, meta) -> dict:
    counts: dict = {}
    for r in reports.values():
        for s, c in r["status_counts"].items():
            counts[s] = counts.get(s, 0) + c
    return {
        "format": "warpcat-sweep/1", "sweep": spec.name, "description": spec.description,
        "spec_file": spec.source, "spec_sha256": spec.sha256, "base_case": spec.base_name,
        "base_case_sha256": spec.base_sha256, "warpcat_version": meta["version"],
        "warp_version": meta["warp_version"], "git_commit": meta["git_commit"], "device": device,
        "scheduler": scheduler, "timeseries": timeseries, "timeseries_rate_hz": spec.output.timeseries_rate_hz,
        "n_variants": sum(len(b["variants"]) for b in batches), "n_batches": len(batches),
        "created": created, "updated": store.now(), "complete": complete, "status_counts": counts,
        "batches": [
            {"batch": b["batch"], "group": b["group"], "n_variants": len(b["variants"]),
             "first_variant": b["variants"][0], "last_variant": b["variants"][-1],
             "memory_mb": b.get("memory_mb"), "done": b["batch"] in done,
             "part": str(store.summary_part(".", b["batch"])),
             **({k: reports[b["batch"]][k] for k in ("status_counts", "device", "host", "worker", "dt_s", "timings")
                 if k in reports[b["batch"]]} if b["batch"] in reports else {})}
            for b in batches
        ],
    }


def _batches_from_design(design: pd.DataFrame, old_manifest: dict) -> list[dict]:
    groups = {b["batch"]: b.get("group", 0) for b in old_manifest.get("batches", [])}
    out = []
    for bid, sub in design.groupby("batch", sort=True):
        out.append({"batch": int(bid), "group": groups.get(int(bid), 0),
                    "variants": [int(v) for v in sub["variant"]], "memory_mb": None})
    return out


class _StopRequest:
    """SIGINT (Ctrl-C) while a sweep runs: the first one asks to stop after the current batch, a second
    one stops at once (KeyboardInterrupt). Installed only in the main thread, and only where SIGINT has
    Python's default handler (an ignored SIGINT, or an application's own handler, is left alone)."""

    def __init__(self, enabled: bool = True):
        self.requested = False
        self.enabled = enabled
        self._previous = None

    def __enter__(self):
        if (self.enabled and threading.current_thread() is threading.main_thread()
                and signal.getsignal(signal.SIGINT) is signal.default_int_handler):
            self._previous = signal.signal(signal.SIGINT, self._handle)
        return self

    def _handle(self, signum, frame):
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True
        print("\ninterrupt: the sweep stops after the current batch (Ctrl-C again stops at once)",
              file=sys.stderr, flush=True)

    def __exit__(self, *exc):
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None
        return False


def resume_command(spec, out_dir, device: str = "cpu") -> str:
    """The command line that resumes the sweep of ``spec`` in ``out_dir``."""
    src = spec.source if not str(spec.source).startswith("<") else "SPEC"
    cmd = ["warpcat", "sweep", str(src), "--out", str(out_dir), "--resume"]
    if device != "cpu":
        cmd += ["--device", str(device)]
    return " ".join(shlex.quote(c) for c in cmd)


def run_sweep(spec_or_path, out_dir, device: str = "cpu", resume: bool = False, overwrite: bool = False,
              client=None, timeseries: Optional[bool] = None, progress: bool = True, workers: Optional[int] = None,
              resources: Optional[dict] = None) -> pd.DataFrame:
    """Run a sweep and write its dataset to ``out_dir``; returns the summary (see :func:`read_summary`).

    spec_or_path: a :class:`SweepSpec`, a sweep file or a shipped sweep's name
    device: "cpu" or "cuda:N" (on a cluster: the device on each worker, e.g. "cuda:0" with one GPU per
        worker through CUDA_VISIBLE_DEVICES)
    resume: continue the sweep in ``out_dir``, skipping complete batches; overwrite: replace it
    client: a ``dask.distributed.Client`` (or a scheduler address "tcp://host:port"): one task per batch,
        with ``resources`` (default {"GPU": 1} for a CUDA device, none on the CPU); None runs in-process
    timeseries: keep the time series (None: the spec's ``output.timeseries``)
    workers: on the CPU without a client, run a LocalCluster of this many single-threaded processes
    """
    t_start = time.perf_counter()
    spec = load_sweep(spec_or_path)
    ts = spec.output.timeseries if timeseries is None else bool(timeseries)
    check_output_size(spec, ts)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InputError("<command line>", "--workers", workers, "an integer >= 1")
    own_client = None
    if client is None and workers is not None and workers > 1:
        if _device_kind(device) == "cuda":
            raise InputError("<command line>", "--workers", workers,
                             "only on the CPU; for several GPUs start a Dask cluster with one worker per GPU "
                             "and pass --scheduler")
    if client is None and (workers is None or workers <= 1):
        from warpcat.engine import _check_device, _init_warp

        _init_warp()
        _check_device(device)
    if isinstance(client, str) or (client is None and workers is not None and workers > 1):
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            option = "--workers" if client is None else "--scheduler"
            raise InputError("<command line>", option, workers if client is None else client,
                             'needs dask.distributed: pip install "dask[distributed]" (or pip install -e ".[cluster]")'
                             ) from None
    if isinstance(client, str):  # connect first: a wrong address must not leave a half-made DIR
        from dask.distributed import Client

        address = client
        try:
            client = own_client = Client(address, timeout="10s")
        except (OSError, TimeoutError, ValueError) as e:
            raise InputError("<command line>", "--scheduler", address,
                             f"the address of a running Dask scheduler, e.g. tcp://host:8786 ({e})") from None
    try:
        return _run(spec, out_dir, device, resume, overwrite, client, ts, timeseries, progress, workers, resources,
                    t_start)
    finally:
        if own_client is not None:
            own_client.close()


def _run(spec, out_dir, device, resume, overwrite, client, ts, timeseries, progress, workers, resources, t_start):
    """Lock the output directory (a second sweep in it is refused), run, unlock."""
    out = Path(out_dir)
    if resume and overwrite:
        raise InputError("<command line>", "--resume/--overwrite", "both", "give at most one of them")
    if out.exists() and not out.is_dir():
        raise InputError("<command line>", "--out", str(out), "a directory (this is a file)")
    created = not out.exists()
    lock = None
    try:
        lock = store.acquire_lock(out)
        return _run_locked(spec, out, device, resume, overwrite, client, ts, timeseries, progress, workers,
                           resources, t_start)
    finally:
        store.release_lock(lock)
        if created:  # refused before writing anything: leave no empty directory behind
            try:
                out.rmdir()
            except OSError:
                pass


def _run_locked(spec, out, device, resume, overwrite, client, ts, timeseries, progress, workers, resources,
                t_start):
    own_cluster = own_client = None
    old = store.prepare_out_dir(out, resume, overwrite)
    meta = store.provenance(spec, device)
    if old is not None:
        if old.get("spec_sha256") != spec.sha256 or old.get("base_case_sha256") != spec.base_sha256:
            raise InputError("<command line>", "--resume", str(out),
                             f"the sweep in {out} was made from a different spec or base case "
                             f"(spec sha256 {str(old.get('spec_sha256'))[:12]}…, now {spec.sha256[:12]}…): "
                             "use --overwrite or another directory")
        try:
            design = store.read_variants(out)
        except (OSError, ValueError) as e:
            raise InputError("<command line>", "--resume", str(out),
                             f"a sweep directory with a readable {store.VARIANTS} ({e}); use --overwrite") from None
        batches = _batches_from_design(design, old)
        created = old.get("created", store.now())
        if timeseries is None:  # resuming keeps the first run's choice unless told otherwise
            ts = ts or bool(old.get("timeseries", False))
    else:
        design = expand(spec)
        batch_of, batches = plan_batches(spec, design, device)
        design = design.assign(batch=batch_of)
        created = store.now()
        store.write_parquet(design, out / store.VARIANTS,
                            {**meta, "kind": "variants", "n_variants": len(design), "created": created})
    dtypes = {c: str(design[c].dtype) for c in spec.parameters}
    rows_by_batch: dict = {}
    cols = ["variant"] + spec.parameters
    for rec in design[cols + ["batch"]].to_dict("records"):
        rows_by_batch.setdefault(int(rec.pop("batch")), []).append({k: _plain(v) for k, v in rec.items()})
    done = {b["batch"] for b in batches
            if store.batch_complete(out, b["batch"], len(b["variants"]), spec.sha256, ts)}
    todo = [b for b in batches if b["batch"] not in done]
    reports: dict = {}
    if old is not None:
        for b in old.get("batches", []):
            if b.get("batch") in done and "status_counts" in b:
                reports[b["batch"]] = {k: b[k] for k in ("status_counts", "device", "host", "worker", "dt_s", "timings")
                                       if k in b}
    scheduler = "in-process"
    if client is not None:
        scheduler = str(getattr(getattr(client, "scheduler", None), "address", None) or "dask")
    elif workers is not None and workers > 1:
        scheduler = f"LocalCluster({workers} processes)"
    write_state = {"last": 0.0}

    def save(complete=False, force=False):
        now = time.perf_counter()
        if force or now - write_state["last"] > 2.0:
            store.write_manifest(out, _manifest(spec, device, scheduler, ts, batches, done, reports, created,
                                                complete, meta))
            write_state["last"] = now

    save(force=True)
    n_skip_variants = sum(len(b["variants"]) for b in batches if b["batch"] in done)
    bar = _progress_bar(len(design), n_skip_variants, progress)
    failures = {"n": 0}

    finished_variants = [n_skip_variants]

    def finished(report, in_flight=0.0):
        """A batch's report is in; ``in_flight``: the variants credited to a batch simulated since
        and not finished yet (the in-process runner evaluates one batch while it runs the next)."""
        reports[report["batch"]] = report
        done.add(report["batch"])
        failures["n"] += sum(c for s, c in report["status_counts"].items() if s != "ok")
        if failures["n"]:
            bar.set_postfix_str(f"{failures['n']} failed", refresh=False)
        finished_variants[0] += report["n_variants"]
        # exact, whatever the engine's fractional ticks added up to
        bar.n = finished_variants[0] + in_flight
        bar.refresh()
        save()

    jobs = [BatchJob(spec=spec, batch=b["batch"], rows=rows_by_batch[b["batch"]], device=device, out_dir=str(out),
                     timeseries=ts, meta=meta, dtypes=dtypes) for b in todo]
    errors: list[str] = []
    stop = _StopRequest()
    failed = False
    try:
        stop.__enter__()
        if client is None and (workers is None or workers <= 1):
            # while the device runs a batch, one thread prepares the next batch's statics and
            # another evaluates and writes the last one (the engine waits for the device in Warp
            # calls that release the GIL); at most one batch waits for its evaluation
            with ThreadPoolExecutor(max_workers=1) as prep_pool, ThreadPoolExecutor(max_workers=1) as finish_pool:
                upcoming = prep_pool.submit(prepare_batch, jobs[0]) if jobs else None
                finishing = None
                try:
                    for i, job in enumerate(jobs):
                        if stop.requested:
                            break
                        prepared = upcoming.result()
                        upcoming = prep_pool.submit(prepare_batch, jobs[i + 1]) if i + 1 < len(jobs) else None
                        credited = [0.0]

                        def tick(x, credited=credited, cap=len(job.rows) - 1e-6):
                            x = min(x, cap - credited[0])
                            if x > 0:
                                credited[0] += x
                                bar.update(x)

                        simulated = simulate_batch(job, progress=tick, prepared=prepared)
                        if finishing is not None:
                            finished(finishing.result(), in_flight=credited[0])
                        finishing = finish_pool.submit(finish_batch, simulated)
                finally:
                    if finishing is not None:  # the last batch simulated is written, also on a stop
                        finished(finishing.result())
                if upcoming is not None:
                    upcoming.cancel()
        elif jobs:
            if client is None:
                from dask.distributed import Client, LocalCluster

                own_cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                           dashboard_address=None)
                client = own_client = Client(own_cluster)
            errors = _run_dask(client, jobs, device, resources, finished, stop)
    except KeyboardInterrupt:  # a second Ctrl-C: at once, during a batch (the manifest is saved below)
        failed = True
        raise Interrupted(_interrupted_text(spec, out, device, done, batches)) from None
    except BaseException:
        failed = True
        raise
    finally:
        stop.__exit__()
        bar.close()
        if failed:
            _save_quietly(save, len(done) == len(batches))  # the error in flight is the one to report
        else:
            save(complete=len(done) == len(batches), force=True)
        if own_client is not None:
            own_client.close()
        if own_cluster is not None:
            own_cluster.close()
    if stop.requested and len(done) < len(batches):
        if progress:
            print(format_report(store.read_summary(out), time.perf_counter() - t_start, len(todo), 0, out,
                                0).splitlines()[0], file=sys.stderr)
        raise Interrupted(_interrupted_text(spec, out, device, done, batches))
    summary = store.read_summary(out)
    wall = time.perf_counter() - t_start
    if progress:
        print(format_report(summary, wall, len(todo), len(batches) - len(todo), out,
                            sum(len(j.rows) for j in jobs)), file=sys.stderr)
    if errors:
        raise WarpcatError(f"{len(errors)} of {len(batches)} batches did not complete ({errors[0]}); "
                           f"rerun with --resume to retry them")
    return summary


def _save_quietly(save, complete: bool) -> None:
    """The final manifest while an error or an interrupt is on its way out: a failure to write it
    (a full disk, say) must not replace that error; the part files on disk are what --resume reads."""
    try:
        save(complete=complete, force=True)
    except (WarpcatError, OSError):
        pass


def _interrupted_text(spec, out, device, done, batches) -> str:
    n_done = len(done)
    return (f"interrupted: {n_done} of {len(batches)} batches of the sweep are complete in {out}; "
            f"resume with: {resume_command(spec, out, device)}")


def _run_dask(client, jobs: list, device: str, resources: Optional[dict], finished,
              stop: Optional[_StopRequest] = None) -> list[str]:
    """Submit one task per batch; returns the errors of batches that failed on the cluster."""
    from dask.distributed import as_completed

    if resources is None and _device_kind(device) == "cuda":
        resources = {"GPU": 1}
    futures = []
    for job in jobs:
        kw: dict = {"pure": False, "key": f"warpcat-batch-{job.spec.sha256[:10]}-{job.batch:05d}-{time.time_ns()}"}
        if resources:
            kw["resources"] = resources
        futures.append(client.submit(run_batch, job, **kw))
    errors = []
    try:
        for fut in as_completed(futures):
            try:
                report = fut.result()
            except InputError:
                raise
            except Exception as e:  # noqa: BLE001: a lost worker or a failed write: retried by --resume
                errors.append(f"{type(e).__name__}: {e}")
                continue
            finished(report)
            if stop is not None and stop.requested:
                for f in futures:  # the batches running on workers finish (their part files are complete)
                    f.cancel()
                break
    except BaseException:
        for f in futures:
            f.cancel()
        raise
    return errors
