"""Running a sweep: :func:`run_sweep`, in-process or on a Dask cluster, resumable and interruptible.

1. :func:`warpcat.sweep.design.variants_table` gives the variants table;
   :func:`warpcat.sweep.plan.plan_batches` cuts it into batches of one topology, stored with the
   design (``variants.parquet``, column ``batch``).
2. Every batch not yet complete runs as one task (:func:`warpcat.sweep.batch.run_batch`): in-process,
   where one thread prepares the next batch's statics and another evaluates the last one while the
   device runs the current one, or on a Dask cluster (:mod:`warpcat.sweep.cluster`).
3. The manifest (:func:`warpcat.sweep.store.manifest`) follows the progress; ``resume=True``
   continues a sweep in its directory, running only the batches whose part files are missing.

A first SIGINT (Ctrl-C) or SIGTERM stops the sweep after the current batch, a second one at once; either way
:class:`warpcat.errors.Interrupted` says what is complete and how to resume. Errors about the
arguments of :func:`run_sweep` name the argument (file ``<api>``).
"""
from __future__ import annotations

import contextlib
import shlex
import signal
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Optional

import pandas as pd

import warpcat.sweep.store as store
from warpcat.engine import check_device, init_warp
from warpcat.engine.options import usable_cores
from warpcat.errors import InputError, Interrupted, WarpcatError, terminate_as_interrupt
from warpcat.io.atomic import write_parquet
from warpcat.model.parallel import MIN_LINES, POOL_AVAILABLE, StaticsPool
from warpcat.sweep.batch import finish_batch, prepare_batch, simulate_batch
from warpcat.sweep.cluster import connect, local_cluster, require_dask, run_dask
from warpcat.sweep.design import variants_table
from warpcat.sweep.evaluate import plain_value
from warpcat.sweep.plan import BatchJob, device_kind, plan_batches
from warpcat.sweep.progress import format_report, progress_bar, time_budget
from warpcat.sweep.size import check_output_size
from warpcat.sweep.spec import load_sweep

__all__ = ["run_sweep", "resume_command"]


#: the signals that stop a sweep after its batch, with the handlers that they may have for it to take
#: them over (Python's default ones, or the CLI's SIGTERM handler; an application's own is left alone)
_STOP_SIGNALS = {signal.SIGINT: (signal.default_int_handler,),
                 signal.SIGTERM: (signal.SIG_DFL, terminate_as_interrupt)}


class _StopRequest:
    """SIGINT (Ctrl-C) or SIGTERM while a sweep runs: the first one asks to stop after the current batch,
    a second one stops at once (KeyboardInterrupt). Installed only in the main thread, and only where the
    signal has its default handler (see :data:`_STOP_SIGNALS`; an ignored signal is left alone)."""

    def __init__(self, enabled: bool = True):
        self.requested = False
        self.enabled = enabled
        self._previous: dict = {}

    def __enter__(self):
        if self.enabled and threading.current_thread() is threading.main_thread():
            for sig, defaults in _STOP_SIGNALS.items():
                if signal.getsignal(sig) in defaults:
                    self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, frame):
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True
        name = "SIGTERM" if signum == signal.SIGTERM else "Ctrl-C"
        print(f"\ninterrupt ({name}): the sweep stops after the current batch (Ctrl-C or SIGTERM again stops "
              "at once)", file=sys.stderr, flush=True)

    def __exit__(self, *exc):
        for sig, previous in self._previous.items():
            signal.signal(sig, previous)
        self._previous = {}
        return False


def resume_command(spec, out_dir, device: str = "cpu") -> str:
    """The command line that resumes the sweep of ``spec`` in ``out_dir``."""
    src = spec.source if not str(spec.source).startswith("<") else "SPEC"
    cmd = ["warpcat", "sweep", str(src), "--out", str(out_dir), "--resume"]
    if device != "cpu":
        cmd += ["--device", str(device)]
    return " ".join(shlex.quote(c) for c in cmd)


def _check_api(spec_or_path, out_dir, device, resume, overwrite, client, timeseries, progress, resources,
               statics_workers=None) -> None:
    """The types of :func:`run_sweep`'s arguments (:mod:`warpcat.api_checks`); ``workers`` and the device's
    existence are :func:`_check_arguments`'."""
    import warpcat.api_checks as chk
    from warpcat.sweep.sweepspec import SweepSpec

    if not isinstance(spec_or_path, SweepSpec):
        try:
            chk.check_path(spec_or_path, "spec_or_path")
        except InputError as e:
            raise InputError(chk.API, e.field, e.value, "a SweepSpec, a sweep file or the name of a shipped sweep") \
                from None
    chk.check_path(out_dir, "out_dir")
    chk.check_device(device, "device")
    chk.check_flag(resume, "resume")
    chk.check_flag(overwrite, "overwrite")
    chk.check_optional_flag(timeseries, "timeseries")
    chk.check_flag(progress, "progress")
    chk.check_mapping(resources, "resources")
    if statics_workers is not None:  # None: one per usable core
        chk.check_count(statics_workers, "statics_workers", allow_none=False)
    # a client is a scheduler address or anything that submits tasks (a dask.distributed.Client)
    address = isinstance(client, str) and client.strip()
    if client is not None and not address and not callable(getattr(client, "submit", None)):
        raise InputError(chk.API, "client", client, "None, a dask.distributed.Client or a scheduler address "
                                                    "tcp://host:port")


def _check_arguments(device, client, workers) -> None:
    """InputError naming the argument of :func:`run_sweep` that is wrong."""
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InputError("<api>", "workers", workers, "an integer >= 1")
    if client is None and workers is not None and workers > 1 and device_kind(device) == "cuda":
        raise InputError("<api>", "workers", workers,
                         "only on the CPU; for several GPUs start a Dask cluster with one worker per GPU "
                         "and pass client=ADDRESS (--scheduler)")
    if client is None and (workers is None or workers <= 1):
        init_warp(device)
        check_device(device)
    if isinstance(client, str):
        require_dask("client", client)
    elif client is None and workers is not None and workers > 1:
        require_dask("workers", workers)


def run_sweep(spec_or_path, out_dir, device: str = "cpu", resume: bool = False, overwrite: bool = False,
              client=None, timeseries: Optional[bool] = None, progress: bool = True, workers: Optional[int] = None,
              resources: Optional[dict] = None, statics_workers: Optional[int] = None) -> pd.DataFrame:
    """Run a sweep and write its dataset to ``out_dir``; returns the summary (see :func:`read_summary`).

    spec_or_path: a :class:`SweepSpec`, a sweep file or a shipped sweep's name
    device: "cpu" or "cuda:N" (on a cluster: the device on each worker, e.g. "cuda:0" with one GPU per
        worker through CUDA_VISIBLE_DEVICES)
    resume: continue the sweep in ``out_dir``, skipping complete batches; overwrite: replace it
    client: a ``dask.distributed.Client`` (or a scheduler address "tcp://host:port"): one task per batch,
        with ``resources`` (default {"GPU": 1} for a CUDA device, none on the CPU); None runs in-process
    timeseries: keep the time series (None: the spec's ``output.timeseries``)
    workers: on the CPU without a client, run a LocalCluster of this many single-threaded processes
    statics_workers: in-process runs (no client, no workers): the processes that build the statics of a
        batch with at least :data:`~warpcat.model.parallel.MIN_LINES` distinct lines (None: one per usable
        core; 1: in this process). The results do not depend on it.

    Bad arguments raise :class:`~warpcat.errors.InputError` naming the argument (file ``<api>``); a
    bad sweep file, one naming the file and the field.
    """
    t_start = time.perf_counter()
    _check_api(spec_or_path, out_dir, device, resume, overwrite, client, timeseries, progress, resources,
               statics_workers)
    spec = load_sweep(spec_or_path)
    ts = spec.output.timeseries if timeseries is None else bool(timeseries)
    check_output_size(spec, ts)
    _check_arguments(device, client, workers)
    own_client = None
    if isinstance(client, str):  # connect first: a wrong address must not leave a half-made DIR
        client = own_client = connect(client)
    try:
        return _run(spec, out_dir, device, resume, overwrite, client, ts, timeseries, progress, workers, resources,
                    t_start, statics_workers)
    finally:
        if own_client is not None:
            own_client.close()


def _run(spec, out_dir, device, resume, overwrite, client, ts, timeseries, progress, workers, resources, t_start,
         statics_workers=None):
    """Lock the output directory (a second sweep in it is refused), run, unlock."""
    out = Path(out_dir)
    if resume and overwrite:
        raise InputError("<api>", "resume/overwrite", "both", "give at most one of them")
    if out.exists() and not out.is_dir():
        raise InputError("<api>", "out_dir", str(out), "a directory (this is a file)")
    created = not out.exists()
    lock = None
    try:
        lock = store.acquire_lock(out)
        return _run_locked(spec, out, device, resume, overwrite, client, ts, timeseries, progress, workers,
                           resources, t_start, statics_workers)
    finally:
        store.release_lock(lock)
        if created:  # refused before writing anything: leave no empty directory behind
            try:
                out.rmdir()
            except OSError:
                pass


def _batches_from_design(design: pd.DataFrame, old_manifest: dict) -> list[dict]:
    """The batches of a resumed sweep, from its variants table (column ``batch``) and old manifest."""
    groups = {b["batch"]: b.get("group", 0) for b in old_manifest.get("batches", [])}
    out = []
    for bid, sub in design.groupby("batch", sort=True):
        out.append({"batch": int(bid), "group": groups.get(int(bid), 0),
                    "variants": [int(v) for v in sub["variant"]], "memory_mb": None})
    return out


def _check_same_sweep(spec, out: Path, old: dict) -> None:
    """InputError unless the sweep in ``out`` (manifest ``old``) was made from the same spec content and
    base case; the message says what changed: the spec's keys (old -> new), or the base case."""
    from warpcat.sweep.specdiff import MAX_SHOWN, spec_changes

    same_spec = old.get("spec_sha256") == spec.sha256
    if same_spec and old.get("base_case_sha256") == spec.base_sha256:
        return
    what = []
    if not same_spec:
        try:
            old_text = str(store.read_metadata(out / store.VARIANTS).get("spec", ""))
        except (OSError, ValueError):
            old_text = ""
        changes = spec_changes(old_text, spec.text) if old_text else []
        if changes:
            shown = "; ".join(changes[:MAX_SHOWN]) + (f"; and {len(changes) - MAX_SHOWN} more"
                                                       if len(changes) > MAX_SHOWN else "")
            what.append(f"the spec changed: {shown}")
        elif old_text:
            what.append("the sweep was made by an earlier warpcat, which identified a spec by its bytes")
        else:
            what.append(f"the spec changed (spec sha256 {str(old.get('spec_sha256'))[:12]}…, now "
                        f"{spec.sha256[:12]}…; {store.VARIANTS} holds no copy of the old one)")
    if old.get("base_case_sha256") != spec.base_sha256:
        what.append(f"the base case {spec.base_name!r} (with the [fixed] overrides) is not the one the sweep was "
                    "made from")
    raise InputError("<api>", "resume", str(out),
                     f"a sweep directory made from this spec's content (comments and formatting may differ): "
                     f"{'; '.join(what)}; use overwrite=True (--overwrite) or another directory")


def _design(spec, out: Path, device, old, meta, ts, timeseries):
    """(variants table, batches, created, time series on) of the sweep: the stored ones when resuming
    (``old``: the manifest there), else planned now and ``variants.parquet`` written."""
    if old is None:
        design = variants_table(spec)
        batch_of, batches = plan_batches(spec, design, device)
        design = design.assign(batch=batch_of)
        created = store.now()
        write_parquet(design, out / store.VARIANTS,
                      {**meta, "kind": "variants", "n_variants": len(design), "created": created})
        return design, batches, created, ts
    _check_same_sweep(spec, out, old)
    try:
        design = store.read_variants(out)
    except (OSError, ValueError) as e:
        raise InputError("<api>", "resume", str(out),
                         f"a sweep directory with a readable {store.VARIANTS} ({e}); use overwrite=True "
                         "(--overwrite)") from None
    if timeseries is None:  # resuming keeps the first run's choice unless told otherwise
        ts = ts or bool(old.get("timeseries", False))
    return design, _batches_from_design(design, old), old.get("created", store.now()), ts


def _run_locked(spec, out, device, resume, overwrite, client, ts, timeseries, progress, workers, resources,
                t_start, statics_workers=None):
    own_cluster = own_client = None
    old = store.prepare_out_dir(out, resume, overwrite)
    meta = store.provenance(spec, device)
    design, batches, created, ts = _design(spec, out, device, old, meta, ts, timeseries)
    dtypes = {c: str(design[c].dtype) for c in spec.parameters}
    rows_by_batch: dict = {}
    cols = ["variant", *spec.id_columns, *spec.parameters]
    for rec in design[cols + ["batch"]].to_dict("records"):
        rows_by_batch.setdefault(int(rec.pop("batch")), []).append({k: plain_value(v) for k, v in rec.items()})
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
    ran: list = []  # the batches this run ran (not those read back on --resume), in finishing order

    def save(complete=False, force=False):
        now = time.perf_counter()
        if force or now - write_state["last"] > 2.0:
            budget = time_budget([reports[b] for b in ran], now - t_start)
            store.write_manifest(out, store.manifest(spec, device, scheduler, ts, batches, done, reports, created,
                                                     complete, meta, run=budget))
            write_state["last"] = now

    save(force=True)
    n_skip_variants = sum(len(b["variants"]) for b in batches if b["batch"] in done)
    bar = progress_bar(len(design), n_skip_variants, progress)
    failures = {"n": 0}

    finished_variants = [n_skip_variants]

    def finished(report, in_flight=0.0):
        """A batch's report is in; ``in_flight``: the variants credited to a batch simulated since
        and not finished yet (the in-process runner evaluates one batch while it runs the next)."""
        reports[report["batch"]] = report
        done.add(report["batch"])
        ran.append(report["batch"])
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
            _run_in_process(jobs, bar, finished, stop, statics_workers)
        elif jobs:
            if client is None:
                own_cluster, own_client = local_cluster(workers)
                client = own_client
            errors = run_dask(client, jobs, device, resources, finished, stop)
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
                            sum(len(j.rows) for j in jobs), time_budget([reports[b] for b in ran], wall)),
              file=sys.stderr)
    if errors:
        raise WarpcatError(f"{len(errors)} of {len(batches)} batches did not complete ({errors[0]}); "
                           f"rerun with --resume to retry them")
    return summary


def _run_in_process(jobs: list, bar, finished, stop: _StopRequest, statics_workers: Optional[int] = None) -> None:
    """The batches one after the other on this process's device: while the device runs a batch, one
    thread prepares the next batch's statics (over ``statics_workers`` processes, see
    :class:`~warpcat.model.parallel.StaticsPool`) and another evaluates and writes the last one (the
    engine waits for the device in Warp calls that release the GIL); at most one batch waits for its
    evaluation."""
    n_statics = (usable_cores() if statics_workers is None else statics_workers) if POOL_AVAILABLE else 1
    # forked before this function starts its threads (warpcat.model.parallel), and only for batches large
    # enough to hold MIN_LINES lines: a CPU sweep's batches of a few variants never start a process
    big = any(len(job.rows) >= MIN_LINES for job in jobs)
    statics = StaticsPool(n_statics).start() if n_statics > 1 and big else None
    with ThreadPoolExecutor(max_workers=1) as prep_pool, ThreadPoolExecutor(max_workers=1) as finish_pool, \
            (statics or contextlib.nullcontext()):
        upcoming = prep_pool.submit(prepare_batch, jobs[0], statics) if jobs else None
        finishing = None
        try:
            for i, job in enumerate(jobs):
                if stop.requested:
                    break
                prepared = upcoming.result()
                upcoming = prep_pool.submit(prepare_batch, jobs[i + 1], statics) if i + 1 < len(jobs) else None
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
