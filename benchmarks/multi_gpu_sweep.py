"""Multi-GPU sweep scaling (issue 9): one large sweep, end to end to Parquet, on 1, 2, 4, 8 GPUs.

For every GPU count n (``--gpus``) the script starts a Dask cluster on this machine with one worker
process per GPU (``--workers-per-gpu K``: K processes share each GPU), each worker pinned to its GPU
through ``CUDA_VISIBLE_DEVICES`` (it sees it as ``cuda:0``), with ``nthreads=1`` and the resource
``GPU=1`` that the sweep's tasks ask for on a CUDA device (:func:`warpcat.sweep.run_sweep` with
``client=``). It runs the same sweep through ``run_sweep`` and reports, per configuration, the
variants, the wall time, the variants per second and the scaling efficiency

    efficiency = rate / ((n / n0) * rate0)          (n0, rate0: the baseline, normally 1 GPU)

and checks that every run's summary equals the baseline's (same rows after sorting by variant and
pantograph, float columns within 1e-6 relative, every other column equal; they should be
bit-identical: the batches are the same and the variants independent). It writes
``DIR/multi_gpu_sweep.json`` and ``DIR/multi_gpu_sweep.md`` and prints the table on stdout;
progress goes to stderr.

The sweep (unless ``--spec``): benchmark-55m over speed 250-350 km/h x contact-wire tension
18-26 kN (the messenger tension zipped, 13-19 kN, as in ``sweeps/speed_tension.toml``), a grid of
``--variants`` variants (default 100,000), written to ``DIR/sweep.toml``. ``--spans`` and
``--element-length`` shorten the line for smoke runs; ``--batch-size`` sets
``execution.max_batch_size`` (default: the runner's, 1024 on a GPU, 4 on the CPU).

With ``--device-kind cpu`` the "GPUs" are single-threaded CPU worker processes (device "cpu", no GPU
resource, ``WARPCAT_CPU_THREADS=1``), so the script runs on a machine without a GPU.

Not timed: the cluster start and a warm-up on every worker (a one-variant run of the sweep's first
variant on a 3-span, 1 m line, which loads the Warp kernels); both are reported. Timed: the whole
``run_sweep`` call (expanding and planning the variants in this process, the batches on the
workers, the Parquet files, the manifest); the planning alone is reported as ``planning_s``.

Examples::

    # 8 GPUs, the full run (1 GPU alone needs hours for 100,000 full-line variants)
    python benchmarks/multi_gpu_sweep.py --gpus 1,2,4,8 --out out/multi_gpu
    # quick check on a shortened line
    python benchmarks/multi_gpu_sweep.py --gpus 1,2 --variants 4096 --spans 4 --out out/mg_small
    # one GPU shared by two worker processes
    python benchmarks/multi_gpu_sweep.py --gpus 1 --workers-per-gpu 1,2 --variants 2048 --spans 4 --out out/mg_k2
    # no GPU: two CPU worker processes
    python benchmarks/multi_gpu_sweep.py --device-kind cpu --gpus 1,2 --variants 8 --spans 3 \\
        --element-length 1.0 --batch-size 1 --out out/mg_cpu

Exit codes: 0 all runs complete and equal to the baseline, 1 a run failed or differs, 2 bad options
(too few GPUs visible, a bad value), 130 interrupted.
"""
from __future__ import annotations

import argparse
import datetime
import json
import logging
import math
import os
import platform
import shlex
import socket
import subprocess
import sys
import time
from pathlib import Path

TOLERANCE_REL = 1e-6
DEFAULT_VARIANTS = 100_000
SPEED_KMH = (250.0, 350.0)
CW_TENSION_N = (18000.0, 26000.0)
MW_TENSION_N = (13000.0, 19000.0)  # zipped with the contact-wire tension (sweeps/speed_tension.toml)
JSON_NAME = "multi_gpu_sweep.json"
MD_NAME = "multi_gpu_sweep.md"


class UsageError(Exception):
    """A bad option: printed as one line (no traceback), exit code 2."""


def log(msg: str) -> None:
    print(f"[multi-gpu] {msg}", file=sys.stderr, flush=True)


# --------------------------------------------------------------------------------------------------
# Options
# --------------------------------------------------------------------------------------------------


def _int_list(option: str, text: str) -> list[int]:
    try:
        vals = [int(t) for t in str(text).replace(" ", "").split(",") if t != ""]
    except ValueError:
        vals = []
    if not vals or any(v < 1 for v in vals):
        raise UsageError(f"{option} {text}: a comma-separated list of integers >= 1, e.g. 1,2,4,8")
    return sorted(set(vals))


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="multi_gpu_sweep.py", description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, help="output directory (JSON, markdown, the sweep datasets)")
    p.add_argument("--gpus", default=None,
                   help="GPU counts to run, e.g. 1,2,4,8 (default: 1, 2, 4, ... up to the GPUs visible; "
                        "with --device-kind cpu: up to the CPU cores)")
    p.add_argument("--workers-per-gpu", default="1",
                   help="worker processes per GPU, a number or a list (1,2: both configurations); default 1")
    p.add_argument("--variants", type=int, default=None,
                   help=f"variants of the generated sweep (a speed x tension grid), default {DEFAULT_VARIANTS}")
    p.add_argument("--spec", default=None, help="a sweep file to run instead of the generated one")
    p.add_argument("--spans", type=int, default=None,
                   help="shorten the line to this many spans (>= 3; analysis window: the central spans)")
    p.add_argument("--element-length", type=float, default=None, help="element length [m] (default: the case's)")
    p.add_argument("--batch-size", type=int, default=None,
                   help="execution.max_batch_size (default: the runner's, 1024 on a GPU, 4 on the CPU)")
    p.add_argument("--layout", choices=("variant", "chain", "gather", "block"), default=None,
                   help="execution.layout (default: the engine's for the device)")
    p.add_argument("--device-kind", choices=("cuda", "cpu"), default="cuda",
                   help="cuda: one worker per GPU; cpu: single-threaded CPU worker processes")
    p.add_argument("--no-warmup", action="store_true", help="no warm-up run on the workers before timing")
    p.add_argument("--startup-timeout", type=float, default=300.0,
                   help="seconds to wait for the workers of a cluster (default 300)")
    p.add_argument("--quiet", action="store_true", help="no progress bars (the per-run lines stay)")
    return p.parse_args(argv)


def grid_shape(n: int) -> tuple[int, int]:
    """(speeds, tensions) with speeds * tensions == n, as square as the divisors of n allow."""
    best = 1
    for d in range(1, int(math.isqrt(n)) + 1):
        if n % d == 0:
            best = d
    return best, n // best


def _axis(path: str, lo: float, hi: float, count: int, zip_group: str | None = None) -> str:
    lines = ["[[axes]]", f'path = "{path}"']
    if count == 1:
        lines.append(f"values = [{0.5 * (lo + hi):.1f}]")
    else:
        lines += [f"start = {lo:.1f}", f"stop = {hi:.1f}", f"count = {count}"]
    if zip_group:
        lines.append(f'zip = "{zip_group}"')
    return "\n".join(lines) + "\n"


def sweep_text(variants: int, spans: int | None, element_length: float | None, batch_size: int | None,
               layout: str | None = None) -> str:
    """The generated sweep file: benchmark-55m, speed x contact-wire tension (messenger zipped)."""
    ns, nt = grid_shape(variants)
    out = ["# Written by benchmarks/multi_gpu_sweep.py: the multi-GPU scaling sweep (issue 9).",
           f"# {ns} speeds x {nt} contact-wire tensions = {variants} variants; messenger tension zipped.",
           "", "[sweep]", 'name = "multi-gpu-scaling"',
           f'description = "benchmark-55m: speed {SPEED_KMH[0]:g}-{SPEED_KMH[1]:g} km/h x contact-wire tension '
           f'{CW_TENSION_N[0] / 1e3:g}-{CW_TENSION_N[1] / 1e3:g} kN, {variants} variants"',
           'base = "benchmark-55m"', ""]
    fixed = []
    if spans is not None:
        first = max(2, spans // 2)
        last = min(spans - 1, spans // 2 + 1)
        fixed += [f"catenary.spans = {spans}", f"evaluation.analysis_spans = [{first}, {last}]"]
    if element_length is not None:
        fixed.append(f"scenario.element_length_m = {element_length!r}")
    if fixed:
        out += ["[fixed]", *fixed, ""]
    out.append(_axis("scenario.speed_kmh", *SPEED_KMH, ns))
    out.append(_axis("catenary.contact_wire.tension_N", *CW_TENSION_N, nt, "tensions"))
    out.append(_axis("catenary.messenger_wire.tension_N", *MW_TENSION_N, nt, "tensions"))
    out += ["[evaluation]", "criteria = true", "", "[output]", "timeseries = false",
            f"max_variants = {max(variants, 100_000)}", ""]
    execution = ([f"max_batch_size = {batch_size}"] if batch_size is not None else []) + \
        ([f'layout = "{layout}"'] if layout is not None else [])
    if execution:
        out += ["[execution]", *execution, ""]
    return "\n".join(out)


# --------------------------------------------------------------------------------------------------
# GPUs and the cluster
# --------------------------------------------------------------------------------------------------


_PROBE = """
import json, warp as wp
wp.config.log_level = getattr(wp, "LOG_WARNING", 30)
wp.init()
n = wp.get_cuda_device_count()
print(json.dumps({"count": n, "names": [wp.get_device(f"cuda:{i}").name for i in range(n)]}))
"""


def visible_gpus() -> dict:
    """{"count", "names", "how"}: the CUDA devices this process may use, counted in a subprocess
    (warp.get_cuda_device_count(), which honours CUDA_VISIBLE_DEVICES) so that this process never
    creates CUDA contexts; ``nvidia-smi -L`` when Warp cannot tell."""
    try:
        r = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=120)
        if r.returncode == 0 and r.stdout.strip():
            doc = json.loads(r.stdout.strip().splitlines()[-1])
            return {"count": int(doc["count"]), "names": doc["names"], "how": "warp.get_cuda_device_count()"}
    except (OSError, subprocess.SubprocessError, ValueError, KeyError):
        pass
    try:
        r = subprocess.run(["nvidia-smi", "-L"], capture_output=True, text=True, timeout=60)
        lines = [ln for ln in r.stdout.splitlines() if ln.startswith("GPU ")] if r.returncode == 0 else []
    except (OSError, subprocess.SubprocessError):
        lines = []
    cvd = os.environ.get("CUDA_VISIBLE_DEVICES")
    count = len(lines)
    if cvd is not None:
        count = min(count, len([t for t in cvd.split(",") if t.strip()]))
    return {"count": count, "names": lines[:count], "how": "nvidia-smi -L"}


def physical_gpu_ids(n: int) -> list[str]:
    """The CUDA_VISIBLE_DEVICES value of GPU 0..n-1 as this process numbers them (through this
    process's own CUDA_VISIBLE_DEVICES, when set)."""
    cvd = os.environ.get("CUDA_VISIBLE_DEVICES")
    if cvd is None or not cvd.strip():
        return [str(i) for i in range(n)]
    ids = [t.strip() for t in cvd.split(",") if t.strip()]
    return ids[:n]


def start_cluster(kind: str, n_gpus: int, per_gpu: int, timeout: float):
    """A SpecCluster on this machine: n_gpus * per_gpu Nanny worker processes, nthreads=1, each with its
    own environment (CUDA_VISIBLE_DEVICES = its GPU on CUDA; no GPU and WARPCAT_CPU_THREADS=1 on the CPU)."""
    from distributed import Client, Nanny, Scheduler, SpecCluster
    from distributed.system import MEMORY_LIMIT

    total = n_gpus * per_gpu
    ids = physical_gpu_ids(n_gpus) if kind == "cuda" else []
    workers = {}
    for g in range(n_gpus):
        for k in range(per_gpu):
            name = f"{'gpu' if kind == 'cuda' else 'cpu'}{g}-w{k}"
            env = {"WARPCAT_CPU_THREADS": "1", "CUDA_VISIBLE_DEVICES": ids[g] if kind == "cuda" else ""}
            opts = {"nthreads": 1, "name": name, "env": env, "host": "127.0.0.1",
                    "memory_limit": int(MEMORY_LIMIT / total), "silence_logs": logging.ERROR}
            if kind == "cuda":
                opts["resources"] = {"GPU": 1}
            workers[name] = {"cls": Nanny, "options": opts}
    scheduler = {"cls": Scheduler, "options": {"dashboard_address": None, "host": "127.0.0.1"}}
    cluster = SpecCluster(workers=workers, scheduler=scheduler, silence_logs=logging.ERROR,
                          name=f"multi-gpu-{n_gpus}x{per_gpu}")
    try:
        client = Client(cluster)
        client.wait_for_workers(total, timeout=timeout)
    except BaseException:
        cluster.close()
        raise
    return cluster, client


def _worker_probe(kind: str) -> dict:
    """Runs on a worker: what it sees (its environment, and on CUDA the one device it may use)."""
    import os as _os

    info = {"pid": _os.getpid(), "CUDA_VISIBLE_DEVICES": _os.environ.get("CUDA_VISIBLE_DEVICES"),
            "WARPCAT_CPU_THREADS": _os.environ.get("WARPCAT_CPU_THREADS")}
    if kind == "cuda":
        import warp as wp

        from warpcat.engine import init_warp

        init_warp()
        info["cuda_devices"] = wp.get_cuda_device_count()
        if info["cuda_devices"]:
            d = wp.get_device("cuda:0")
            info["gpu"] = d.name
            for attr in ("pci_bus_id", "uuid"):
                v = getattr(d, attr, None)
                info[attr] = None if v is None else str(v)
    return info


def _workers(client) -> dict:
    """address -> worker info, for every worker (some dask versions list only 5 unless told)."""
    try:
        return client.scheduler_info(n_workers=-1)["workers"]
    except TypeError:  # older dask: no n_workers, all workers
        return client.scheduler_info()["workers"]


def check_pinning(client, kind: str, n_gpus: int, per_gpu: int) -> dict:
    """Each worker's view; raises RuntimeError if a CUDA worker sees other than exactly its one GPU."""
    probes = client.run(_worker_probe, kind)
    by_name = {}
    known = _workers(client)
    for addr, info in probes.items():
        name = known.get(addr, {}).get("name", addr)
        by_name[str(name)] = info
    if kind == "cuda":
        ids = physical_gpu_ids(n_gpus)
        phys = {}
        for name, info in by_name.items():
            g = int(name[3:].split("-")[0])
            if info.get("CUDA_VISIBLE_DEVICES") != ids[g] or info.get("cuda_devices") != 1:
                raise RuntimeError(f"worker {name} is not pinned to GPU {ids[g]}: CUDA_VISIBLE_DEVICES="
                                   f"{info.get('CUDA_VISIBLE_DEVICES')!r}, {info.get('cuda_devices')} CUDA devices")
            key = info.get("uuid") or info.get("pci_bus_id")
            if key is not None:
                phys.setdefault(g, set()).add(key)
        keys = [next(iter(s)) for s in phys.values() if len(s) == 1]
        if phys and (any(len(s) != 1 for s in phys.values()) or len(set(keys)) != n_gpus):
            raise RuntimeError(f"the workers do not see {n_gpus} distinct GPUs, one per group: {phys}")
    return dict(sorted(by_name.items()))


def _warm_up(case, device: str, layout: str | None = None) -> float:
    """Runs on a worker: one small simulation, which loads (or compiles) the Warp kernels."""
    import time as _time

    import warpcat

    t = _time.perf_counter()
    warpcat.simulate(case, device=device, layout=layout)
    return _time.perf_counter() - t


def warm_up(client, case, device: str, layout: str | None = None) -> float:
    """The warm-up on one worker first (it fills Warp's kernel cache), then on all the others at once."""
    t = time.perf_counter()
    workers = sorted(_workers(client))
    client.run(_warm_up, case, device, layout, workers=workers[:1])
    if len(workers) > 1:
        client.run(_warm_up, case, device, layout, workers=workers[1:])
    return time.perf_counter() - t


def warm_up_case(spec, design):
    """The first variant on a 3-span, 1 m line (None if it cannot be shortened)."""
    from warpcat.sweep.plan import variant_case

    try:
        row = design.iloc[0].to_dict()
        case = variant_case(spec, row)
        return case.with_overrides({"catenary.spans": 3, "scenario.element_length_m": 1.0,
                                    "evaluation.analysis_spans": [2, 2]})
    except Exception as e:  # noqa: BLE001 -- no warm-up is a note, not an error
        log(f"no warm-up case ({type(e).__name__}: {e}); the first batches include the kernel load")
        return None


# --------------------------------------------------------------------------------------------------
# Comparing summaries
# --------------------------------------------------------------------------------------------------


def compare_summaries(base, other, tol: float = TOLERANCE_REL) -> dict:
    """Rows sorted by (variant, pantograph); float columns within ``tol`` relative (NaN where NaN),
    every other column equal. Returns equal, identical (bit for bit), max_abs_diff, max_rel_diff,
    mismatches (a few descriptions)."""
    import numpy as np
    import pandas as pd

    keys = ["variant", "pantograph"]
    a = base.sort_values(keys, kind="stable").reset_index(drop=True)
    b = other.sort_values(keys, kind="stable").reset_index(drop=True)
    res = {"equal": True, "identical": True, "max_abs_diff": 0.0, "max_rel_diff": 0.0, "rows": len(b),
           "float_columns": 0, "mismatches": []}

    def bad(text):
        res["equal"] = res["identical"] = False
        res["mismatches"].append(text)

    if list(a.columns) != list(b.columns):
        bad(f"columns differ: only in baseline {sorted(set(a.columns) - set(b.columns))}, "
            f"only here {sorted(set(b.columns) - set(a.columns))}")
        return res
    if len(a) != len(b) or not (a[keys].to_numpy() == b[keys].to_numpy()).all():
        bad(f"rows differ: {len(a)} rows in the baseline, {len(b)} here, or other (variant, pantograph) pairs")
        return res
    for c in a.columns:
        x, y = a[c], b[c]
        if pd.api.types.is_float_dtype(x.dtype) and pd.api.types.is_float_dtype(y.dtype):
            res["float_columns"] += 1
            xv, yv = x.to_numpy(dtype=float), y.to_numpy(dtype=float)
            nx, ny = np.isnan(xv), np.isnan(yv)
            if (nx != ny).any():
                bad(f"{c}: NaN in {int((nx != ny).sum())} rows of one run only")
                continue
            m = ~nx
            if not m.any():
                continue
            xv, yv = xv[m], yv[m]
            if not np.array_equal(xv, yv):
                res["identical"] = False
            with np.errstate(invalid="ignore"):
                d = np.abs(xv - yv)
                scale = np.maximum(np.abs(xv), np.abs(yv))
                rel = np.where(d == 0, 0.0, d / np.where(scale > 0, scale, 1.0))
            if np.isinf(d).any():  # +inf against -inf, or inf against a number
                rel = np.where(np.isinf(d), np.inf, rel)
            res["max_abs_diff"] = max(res["max_abs_diff"], float(np.nanmax(np.where(np.isinf(d), 0, d))))
            res["max_rel_diff"] = max(res["max_rel_diff"], float(rel.max()))
            if float(rel.max()) > tol:
                i = int(rel.argmax())
                bad(f"{c}: relative difference {float(rel.max()):.3g} > {tol:g} (baseline {xv[i]!r}, here {yv[i]!r})")
        elif not x.equals(y):
            ne = ~((x == y).fillna(False) | (x.isna() & y.isna()))
            bad(f"{c}: {int(ne.sum())} rows differ")
    return res


# --------------------------------------------------------------------------------------------------
# One configuration
# --------------------------------------------------------------------------------------------------


def run_config(spec, kind, n_gpus, per_gpu, out_dir: Path, warm_case, args) -> tuple[dict, object]:
    """Start the cluster, check the pinning, warm up, run the sweep (timed), close; (row, summary)."""
    from warpcat.errors import InputError, WarpcatError
    from warpcat.sweep import read_manifest, run_sweep

    device = "cuda:0" if kind == "cuda" else "cpu"
    n_workers = n_gpus * per_gpu
    label = (f"{n_gpus} GPU{'s' if n_gpus > 1 else ''} x {per_gpu} worker{'s' if per_gpu > 1 else ''}" if kind == "cuda"
             else f"{n_gpus} CPU worker group{'s' if n_gpus > 1 else ''} x {per_gpu}")
    row = {"gpus": n_gpus, "workers_per_gpu": per_gpu, "workers": n_workers, "device": device,
           "out_dir": str(out_dir)}
    log(f"{label}: starting {n_workers} worker process{'es' if n_workers > 1 else ''}")
    t0 = time.perf_counter()
    cluster, client = start_cluster(kind, n_gpus, per_gpu, args.startup_timeout)
    summary = None
    try:
        row["cluster_start_s"] = round(time.perf_counter() - t0, 3)
        row["pinning"] = check_pinning(client, kind, n_gpus, per_gpu)
        if kind == "cuda":
            log(f"{label}: workers pinned: " + ", ".join(
                f"{w} -> CUDA_VISIBLE_DEVICES={i['CUDA_VISIBLE_DEVICES']} ({i.get('pci_bus_id') or i.get('gpu')})"
                for w, i in row["pinning"].items()))
        row["warmup_s"] = None
        if warm_case is not None:
            row["warmup_s"] = round(warm_up(client, warm_case, device, spec.execution.layout), 3)
            log(f"{label}: warm-up {row['warmup_s']:.1f} s")
        log(f"{label}: running the sweep into {out_dir}")
        t = time.perf_counter()
        try:
            summary = run_sweep(spec, out_dir, device=device, client=client, overwrite=True,
                                progress=not args.quiet)
        except InputError:
            raise
        except WarpcatError as e:  # batches that failed on the cluster
            row["error"] = str(e)
        wall = time.perf_counter() - t
    finally:
        client.close()
        cluster.close()
    man = read_manifest(out_dir)
    n_var = int(man.get("n_variants", 0))
    row.update(variants=n_var, batches=int(man.get("n_batches", 0)), wall_s=round(wall, 3),
               variants_per_s=(n_var / wall) if wall > 0 else None, status_counts=man.get("status_counts", {}),
               complete=bool(man.get("complete")))
    per_worker: dict = {}
    phase = {"statics_s": 0.0, "dynamics_s": 0.0, "evaluation_s": 0.0, "wall_s": 0.0}
    for b in man.get("batches", []):
        if not b.get("done"):
            continue
        per_worker[b.get("worker", "?")] = per_worker.get(b.get("worker", "?"), 0) + 1
        for k in phase:
            phase[k] += float((b.get("timings") or {}).get(k, 0.0))
    row["batches_per_worker"] = dict(sorted(per_worker.items()))
    row["batch_time_sums_s"] = {k: round(v, 3) for k, v in phase.items()}
    row["busy_fraction"] = round(phase["wall_s"] / (wall * n_workers), 4) if wall > 0 else None
    log(f"{label}: {n_var} variants in {wall:.1f} s, {row['variants_per_s']:.3g} variants/s"
        + (f" (ERROR: {row['error']})" if "error" in row else ""))
    return row, summary


# --------------------------------------------------------------------------------------------------
# Report
# --------------------------------------------------------------------------------------------------


def _fmt(v, spec="{:.3g}"):
    return "–" if v is None else spec.format(v)


def markdown(doc: dict) -> str:
    kind = doc["device_kind"]
    unit = "GPUs" if kind == "cuda" else "CPU worker groups"
    per = "GPU" if kind == "cuda" else "group"
    lines = [f"# Multi-GPU sweep scaling ({doc['created']})", "",
             f"- host: {doc['host']}, device kind: {kind}"
             + (f", GPUs visible: {doc['gpus_visible']} ({', '.join(doc['gpu_names'])})" if kind == "cuda" else
                f", CPU cores: {doc['cpu_count']}"),
             f"- sweep: `{doc['spec']}` ({doc['variants']} variants, {doc['batches']} batches of at most "
             f"{doc['max_batch_size']}); planning (in the client, part of every wall time): {doc['planning_s']:.1f} s",
             f"- warpcat {doc['warpcat_version']} ({doc['git_commit'][:10]}), Warp {doc['warp_version']}, "
             f"dask {doc['dask_version']}",
             f"- command: `{doc['command']}`", "",
             f"| {unit} | workers | variants | batches | wall [s] | variants/s | efficiency | busy | "
             f"equal to baseline | max rel. diff |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in doc["runs"]:
        eq = r.get("comparison", {})
        eq_text = "baseline" if r.get("baseline") else ("identical" if eq.get("identical") else
                                                          ("yes" if eq.get("equal") else "**NO**"))
        if "error" in r:
            eq_text = "**run failed**"
        lines.append(f"| {r['gpus']} | {r['workers']} ({r['workers_per_gpu']}/{per}) | {r['variants']} | "
                     f"{r['batches']} | {r['wall_s']:.1f} | {_fmt(r['variants_per_s'])} | "
                     f"{_fmt(r.get('efficiency'), '{:.2f}')} | {_fmt(r.get('busy_fraction'), '{:.2f}')} | {eq_text} | "
                     f"{_fmt(eq.get('max_rel_diff') if not r.get('baseline') else None, '{:.2g}')} |")
    lines += ["", "efficiency = rate / ((n / n0) × rate0), n0 = the baseline's GPU count "
              f"({doc['baseline']['gpus']}, {doc['baseline']['workers_per_gpu']} worker/GPU); busy = the summed "
              "batch times / (wall × workers); equal: same rows, float columns within "
              f"{doc['tolerance_rel']:g} relative; cluster start and warm-up are not in the wall time.", ""]
    return "\n".join(lines)


def _versions() -> dict:
    import warpcat
    from warpcat.sweep import store

    try:
        import distributed

        dask_version = distributed.__version__
    except ImportError:  # pragma: no cover
        dask_version = "missing"
    return {"warpcat_version": warpcat.__version__, "warp_version": store.warp_version(),
            "git_commit": store.git_commit(), "dask_version": dask_version}


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


# --------------------------------------------------------------------------------------------------
# Main
# --------------------------------------------------------------------------------------------------


def main(argv=None) -> int:
    args = parse_args(argv)
    try:
        return _main(args, argv)
    except UsageError as e:
        print(f"multi_gpu_sweep.py: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as e:  # also warpcat's Interrupted (the sweep stopped after a batch)
        print(f"multi_gpu_sweep.py: interrupted{': ' + str(e) if str(e) else ''}; the runs finished so far are in "
              f"{Path(args.out) / JSON_NAME}", file=sys.stderr)
        return 130


def _main(args, argv) -> int:
    kind = args.device_kind
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise UsageError('needs dask.distributed: pip install -e ".[cluster]"') from None
    from warpcat.errors import InputError

    per_gpu_list = _int_list("--workers-per-gpu", args.workers_per_gpu)
    if args.spec is not None:
        for opt, val in (("--variants", args.variants), ("--spans", args.spans),
                         ("--element-length", args.element_length), ("--batch-size", args.batch_size)):
            if val is not None:
                raise UsageError(f"{opt} {val}: only for the generated sweep, not with --spec "
                                 "(set it in the sweep file)")
    variants = DEFAULT_VARIANTS if args.variants is None else args.variants
    if variants < 1:
        raise UsageError(f"--variants {variants}: an integer >= 1")
    if args.spans is not None and args.spans < 3:
        raise UsageError(f"--spans {args.spans}: an integer >= 3 (the analysis window is the central spans)")
    if args.element_length is not None and not (args.element_length > 0):
        raise UsageError(f"--element-length {args.element_length}: a length > 0 [m]")
    if args.batch_size is not None and args.batch_size < 1:
        raise UsageError(f"--batch-size {args.batch_size}: an integer >= 1")

    gpu_info = {"count": None, "names": [], "how": None}
    if kind == "cuda":
        gpu_info = visible_gpus()
        avail = gpu_info["count"]
        if args.gpus is None:
            if avail < 1:
                raise UsageError(f"--device-kind cuda: no CUDA GPU is visible ({gpu_info['how']}); "
                                 "use --device-kind cpu to run on CPU worker processes")
            counts = sorted({2 ** k for k in range(int(math.log2(avail)) + 1)} | {avail})
        else:
            counts = _int_list("--gpus", args.gpus)
            if max(counts) > avail:
                visible = os.environ.get("CUDA_VISIBLE_DEVICES")
                raise UsageError(f"--gpus {args.gpus}: asks for {max(counts)} GPUs, but {avail} "
                                 f"{'is' if avail == 1 else 'are'} visible ({gpu_info['how']} = {avail}"
                                 f"{'' if visible is None else ', CUDA_VISIBLE_DEVICES=' + visible}"
                                 ")" + (f"; give counts up to {avail}" if avail else
                                        "; use --device-kind cpu to run on CPU worker processes"))
    else:
        cores = os.cpu_count() or 1
        counts = (sorted({2 ** k for k in range(int(math.log2(cores)) + 1)} | {cores}) if args.gpus is None
                  else _int_list("--gpus", args.gpus))
        if max(counts) * max(per_gpu_list) > cores:
            log(f"note: up to {max(counts) * max(per_gpu_list)} worker processes on {cores} CPU cores: "
                "the CPU runs cannot scale beyond the cores")

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out}: a directory (this is a file)")
    out.mkdir(parents=True, exist_ok=True)

    from warpcat.sweep import expand, load_sweep
    from warpcat.sweep.plan import DEFAULT_BATCH_SIZE, plan_batches

    if args.spec is not None:
        spec_path = Path(args.spec)
    else:
        spec_path = out / "sweep.toml"
        _write_atomic(spec_path, sweep_text(variants, args.spans, args.element_length, args.batch_size,
                                            args.layout))
    try:
        spec = load_sweep(spec_path)
        device = "cuda:0" if kind == "cuda" else "cpu"
        log(f"planning {spec_path} ...")
        t = time.perf_counter()
        design = expand(spec)
        _, batches = plan_batches(spec, design, device)
        planning_s = time.perf_counter() - t
    except InputError as e:
        raise UsageError(str(e)) from None
    n_workers_max = max(counts) * max(per_gpu_list)
    log(f"{len(design)} variants in {len(batches)} batches (planning {planning_s:.1f} s); configurations: "
        + ", ".join(f"{n}x{k}" for n in counts for k in per_gpu_list))
    if len(batches) < n_workers_max:
        log(f"note: {len(batches)} batches for up to {n_workers_max} workers: some workers get none "
            "(use --batch-size or more --variants)")
    warm_case = None if args.no_warmup else warm_up_case(spec, design)

    doc = {"script": "benchmarks/multi_gpu_sweep.py",
           "command": " ".join(shlex.quote(a) for a in [sys.executable, sys.argv[0], *(argv if argv is not None
                                                                                       else sys.argv[1:])]),
           "created": datetime.datetime.now(datetime.timezone.utc).astimezone().isoformat(timespec="seconds"),
           "host": socket.gethostname(), "platform": platform.platform(), "cpu_count": os.cpu_count(),
           "device_kind": kind, "gpus_visible": gpu_info["count"], "gpu_names": gpu_info["names"],
           "gpus_counted_by": gpu_info["how"], "spec": str(spec_path), "spec_sha256": spec.sha256,
           "variants": len(design), "batches": len(batches),
           "max_batch_size": spec.execution.max_batch_size or DEFAULT_BATCH_SIZE[kind],
           "planning_s": round(planning_s, 3), "warmup": warm_case is not None, "tolerance_rel": TOLERANCE_REL,
           **_versions(), "baseline": {"gpus": counts[0], "workers_per_gpu": per_gpu_list[0]}, "runs": []}
    base_summary = None
    base_row = None
    ok = True

    def save():
        _write_atomic(out / JSON_NAME, json.dumps(doc, indent=2, default=str) + "\n")
        _write_atomic(out / MD_NAME, markdown(doc))

    for n in counts:
        for k in per_gpu_list:
            run_dir = out / "runs" / f"gpus{n}-wpg{k}"
            try:
                row, summary = run_config(spec, kind, n, k, run_dir, warm_case, args)
            except InputError as e:
                raise UsageError(str(e)) from None
            except (RuntimeError, OSError, TimeoutError) as e:
                log(f"{n}x{k}: failed: {type(e).__name__}: {e}")
                row, summary = {"gpus": n, "workers_per_gpu": k, "workers": n * k, "variants": 0, "batches": 0,
                                "wall_s": 0.0, "variants_per_s": None, "error": f"{type(e).__name__}: {e}"}, None
            if base_row is None:
                row["baseline"] = True
                base_row, base_summary = row, summary
            if "error" in row or summary is None:
                ok = False
                row.setdefault("error", "no summary")
            else:
                if base_row.get("variants_per_s") and row.get("variants_per_s"):
                    row["efficiency"] = row["variants_per_s"] / ((n / base_row["gpus"]) * base_row["variants_per_s"])
                if row is not base_row and base_summary is not None:
                    row["comparison"] = compare_summaries(base_summary, summary)
                    c = row["comparison"]
                    verdict = 'identical' if c['identical'] else 'equal' if c['equal'] else 'DIFFERENT'
                    log(f"{n}x{k}: summary vs baseline: {verdict}"
                        f" ({c['rows']} rows, max abs diff {c['max_abs_diff']:.3g}, "
                        f"max rel diff {c['max_rel_diff']:.3g})"
                        + ("".join(f"\n    {m}" for m in c["mismatches"][:5])))
                    ok = ok and c["equal"]
                elif row is not base_row:
                    ok = False
                    row["comparison"] = {"equal": False, "identical": False, "max_abs_diff": None,
                                         "max_rel_diff": None, "mismatches": ["the baseline run failed"]}
            doc["runs"].append(row)
            save()
    compared = [r["comparison"] for r in doc["runs"] if "comparison" in r]
    doc["all_equal"] = ok and all(c["equal"] for c in compared)
    doc["max_abs_diff"] = max((c["max_abs_diff"] or 0.0 for c in compared), default=0.0)
    doc["max_rel_diff"] = max((c["max_rel_diff"] or 0.0 for c in compared), default=0.0)
    save()
    print(markdown(doc))
    log(f"wrote {out / JSON_NAME} and {out / MD_NAME}")
    return 0 if doc["all_equal"] else 1


if __name__ == "__main__":
    sys.exit(main())
