"""``warpcat optimize``: CMA-ES over a sweep file's random axes, one engine batch per generation.

:func:`run_optimize` parses the sweep file and its ``[optimize]`` table (:mod:`warpcat.optimize.spec`)
and runs :func:`warpcat.optimize.loop.cma_loop`; each generation's designs (the unit cube mapped onto
every axis' ``low``..``high``, linearly or for ``loguniform`` logarithmically, then the derived
parameters) run as one batch of the sweep machinery (:func:`warpcat.sweep.batch.run_batch`, batch =
generation), so the directory is laid out as a sweep's:

* ``summary/part-GGGGG.parquet``: the summary rows of generation G (column ``generation``), written
  atomically, the last thing of a generation's batch (its presence marks the generation complete);
* ``variants.parquet``: every evaluated design (``variant`` = generation * population + k,
  ``generation``, ``batch``, the parameters): :func:`warpcat.read_results` reads the directory;
* ``manifest.json`` (``format`` ``warpcat-optimize/1``), ``best.json`` (the best feasible design:
  its parameters and its objective under the objective's text as key, e.g. ``"std_N": 11.8``) and
  ``convergence.png`` (the best feasible objective against the evaluations), rewritten atomically
  after every generation.

Objective and constraints per variant: with several pantographs the worst one counts (the largest
objective when minimising, the smallest when maximising) and a constraint must hold for every
pantograph. A variant that did not run (status != "ok") is infeasible and ranks last.

Robust objectives (``[sampling] replicates = N``, :mod:`warpcat.optimize.robust`): a design is N
variants, the same N lines as built for every design (:func:`design_variants`); ``variants.parquet``
and the summary parts carry ``design_point`` and ``replicate``; the design's objective is the
``aggregate`` of its N values and it is feasible when at least ``pass_probability`` of them meet every
constraint. best.json then names the ``design_point`` (not a variant) and the ``aggregate``;
``evaluations`` and ``budget`` count designs, ``runs`` the engine runs (designs x N).

Resuming (``resume=True``, ``--resume``): the loop is replayed from the seed (see
:mod:`warpcat.optimize.loop`); the generations whose summary part is complete are read back, after
checking that the replayed designs equal the stored parameters, and the others run. A run killed
after generation k and resumed ends with the same best design as an uninterrupted one.
"""
from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

import warpcat.sweep.store as store
from warpcat.errors import InputError, Interrupted
from warpcat.io.atomic import atomic_write_bytes, atomic_write_text, write_parquet
from warpcat.optimize.loop import Evaluation, cma_loop
from warpcat.optimize.robust import robust_evaluation
from warpcat.optimize.spec import OptimizeSpec, parse_optimize
from warpcat.sweep.design import _map_distribution, derived_values, replicate_seed
from warpcat.sweep.plan import BatchJob
from warpcat.sweep.spec import load_sweep
from warpcat.sweep.sweepspec import SEED_PATH

__all__ = ["run_optimize", "design_rows", "design_variants", "evaluate_summary", "FORMAT", "BEST", "CONVERGENCE"]

FORMAT = "warpcat-optimize/1"
BEST = "best.json"
CONVERGENCE = "convergence.png"
_DTYPES = {"float": "float64", "int": "int64"}


def design_rows(opt: OptimizeSpec, generation: int, U: np.ndarray) -> list:
    """The variant rows of one generation: unit designs U (population, d) mapped onto the axes' ranges,
    with the derived parameters. Design k of generation g is design ``g * population + k``; without
    replicates it is one variant of that number, with N replicates the variants ``design * N + r``
    (``design_point`` = the design, ``replicate`` = r) of :func:`design_variants`."""
    sweep = opt.sweep
    cols = {a.path: _map_distribution(a, U[:, j]) for j, a in enumerate(opt.variables)}
    rows = []
    for k in range(U.shape[0]):
        row = {p: float(c[k]) for p, c in cols.items()}
        row.update(derived_values(sweep, row)[0])
        rows.extend(design_variants(opt, generation * opt.population + k, row))
    return rows


def design_variants(opt: OptimizeSpec, design: int, row: dict) -> list:
    """The variant rows of one design. With replicates: N rows, realisation r with the line seed
    ``replicate_seed(sampling.seed, 0, r)`` for every design: common random numbers, so that all designs
    meet the same N lines as built and the optimiser ranks designs, not draws (with a seed per design the
    quantile of 16 realisations would carry their own sampling noise into every comparison)."""
    if opt.replicates is None:
        return [{"variant": design, **row}]
    seed = opt.sweep.sampling.seed
    return [{"variant": design * opt.replicates + r, "design_point": design, "replicate": r, **row,
             SEED_PATH: replicate_seed(seed, 0, r)} for r in range(opt.replicates)]


def _designs(rows: list) -> list:
    """The designs of variant rows, in order: (design id, its first row, its variant ids)."""
    out: dict = {}
    for r in rows:
        d = int(r.get("design_point", r["variant"]))
        out.setdefault(d, (d, r, []))[2].append(int(r["variant"]))
    return list(out.values())


def _value(formula, rec: dict) -> float:
    vals = {k: (float(v) if v is not None and v is not pd.NA else math.nan) for k, v in rec.items()
            if k in formula.names}
    if any(math.isnan(v) for v in vals.values()):
        return math.nan
    try:
        return float(formula.evaluate_ieee(vals))
    except Exception:  # noqa: BLE001 -- a formula that cannot be evaluated for this row: unknown value
        return math.nan


def _flag_violation(flag: str, rec: dict) -> float:
    """0 when the flag is true; else 1 plus, for each criterion of the flag (all of them for
    crit_all_pass) with a negative margin m, -m / (1 - m) (in [0, 1), growing with the miss), so that
    CMA-ES can rank the infeasible designs by how far they miss."""
    v = rec.get(flag)
    if v is not None and v is not pd.NA and bool(v):
        return 0.0
    stem = "crit_" if flag == "crit_all_pass" else flag[: -len("pass")] + "margin"
    total = 1.0
    for k, m in rec.items():
        if k.startswith(stem) and "_margin" in k and m is not None and m is not pd.NA and np.isfinite(m) and m < 0:
            total += -float(m) / (1.0 - float(m))
    return total


def _violation(opt: OptimizeSpec, rec: dict) -> float:
    """The total constraint violation of one summary row (0: feasible); a flag counts 1 and more
    (:func:`_flag_violation`), a bound its excess relative to max(|limit|, 1) (plus 1e-9, so that a
    strict bound's equality violates), an unknown value 1."""
    total = 0.0
    for c in opt.constraints:
        if c.is_flag:
            total += _flag_violation(c.text, rec)
            continue
        x = _value(c.formula, rec)
        ok = {"<=": x <= c.limit, "<": x < c.limit, ">=": x >= c.limit, ">": x > c.limit}[c.op]
        if not ok:
            total += (abs(x - c.limit) / max(abs(c.limit), 1.0) + 1e-9) if math.isfinite(x) else 1.0
    return total


def evaluate_summary(opt: OptimizeSpec, summary: pd.DataFrame, rows: list) -> Evaluation:
    """Objective and violation of each design of the variant ``rows`` (in their order) from the summary
    rows (see the module docstring); with replicates through :func:`~warpcat.optimize.robust.robust_evaluation`."""
    worst = max if opt.direction == "minimize" else min
    by_variant = {v: g.to_dict("records") for v, g in summary.groupby("variant")}
    obj, vio = [], []
    for _, _, vids in _designs(rows):
        fo, fv = [], []
        for vid in vids:
            recs = by_variant.get(vid, [])
            if not recs or any(r["status"] != "ok" for r in recs):
                fo.append(math.nan)
                fv.append(math.nan)
                continue
            values = [_value(opt.formula, r) for r in recs]
            fo.append(math.nan if any(math.isnan(v) for v in values) else worst(values))
            fv.append(sum(_violation(opt, r) for r in recs))
        obj.append(fo)
        vio.append(fv)
    if opt.replicates is None:
        return Evaluation(np.asarray(obj, float)[:, 0], np.asarray(vio, float)[:, 0])
    return robust_evaluation(np.asarray(obj, float), np.asarray(vio, float), opt.aggregate, opt.pass_probability)[0]


def _best(opt: OptimizeSpec, history: list) -> dict:
    """best.json: the best feasible design evaluated so far (first one on ties)."""
    sign = 1.0 if opt.direction == "minimize" else -1.0
    best = None
    for g, rows, ev in history:
        for k, (d, row, _) in enumerate(_designs(rows)):
            f = ev.objective[k]
            if np.isfinite(f) and ev.violation[k] == 0.0 and (best is None or sign * f < sign * best[0]):
                best = (float(f), g, d, row)
    n = sum(len(_designs(rows)) for _, rows, _ in history)
    doc = {"objective": opt.objective, "direction": opt.direction,
           "constraints": [c.text for c in opt.constraints], "evaluations": n, "generations": len(history),
           "budget": opt.budget, "population": opt.population, "seed": opt.seed, "feasible": best is not None}
    if opt.replicates is not None:
        doc.update({"replicates": opt.replicates, "aggregate": opt.aggregate,
                    "pass_probability": opt.pass_probability,
                    "runs": sum(len(rows) for _, rows, _ in history)})
    design_key = "variant" if opt.replicates is None else "design_point"
    if best is None:
        doc.update({opt.objective: None, design_key: None, "generation": None, "parameters": None})
    else:
        f, g, d, row = best
        names = [p for p in opt.sweep.parameters if p != SEED_PATH or opt.replicates is None]
        doc.update({opt.objective: f, design_key: d, "generation": g,
                    "parameters": {p: row[p] for p in names}})
    return doc


def _convergence_png(opt: OptimizeSpec, history: list) -> bytes:
    """The convergence figure: every evaluation's objective (feasible: dots, infeasible: crosses) and the
    best feasible objective so far against the evaluations."""
    import io

    from matplotlib.figure import Figure

    f = np.concatenate([ev.objective for _, _, ev in history]) if history else np.zeros(0)
    v = np.concatenate([ev.violation for _, _, ev in history]) if history else np.zeros(0)
    n = np.arange(1, len(f) + 1)
    feas = np.isfinite(f) & (v == 0.0)
    sign = 1.0 if opt.direction == "minimize" else -1.0
    best = np.full(len(f), np.nan)
    cur = np.nan
    for i in range(len(f)):
        if feas[i] and (np.isnan(cur) or sign * f[i] < sign * cur):
            cur = f[i]
        best[i] = cur
    fig = Figure(figsize=(7.0, 4.2), layout="constrained")
    ax = fig.add_subplot()
    ax.plot(n[feas], f[feas], ".", color="tab:blue", ms=4, label="feasible design")
    infeas = np.isfinite(f) & ~feas
    ax.plot(n[infeas], f[infeas], "x", color="tab:red", ms=4, label="infeasible design")
    ax.step(n, best, where="post", color="k", lw=1.6, label="best feasible")
    for g in range(1, len(history)):
        ax.axvline(g * opt.population + 0.5, color="0.85", lw=0.6, zorder=0)
    robust = opt.replicates is not None
    ax.set_xlabel(f"designs evaluated ({opt.replicates} realisations of the line each)" if robust else "evaluations")
    ax.set_ylabel(f"{opt.aggregate} of {opt.objective} over the realisations" if robust else opt.objective)
    ax.set_title(f"{opt.sweep.name}: CMA-ES, {opt.direction} {opt.objective}, population {opt.population}",
                 fontsize=10)
    ax.legend(fontsize=8)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def _manifest(opt: OptimizeSpec, device: str, history: list, created: str, complete: bool, meta: dict) -> dict:
    sweep = opt.sweep
    return {"format": FORMAT, "sweep": sweep.name, "spec_file": sweep.source, "spec_sha256": sweep.sha256,
            "base_case": sweep.base_name, "base_case_sha256": sweep.base_sha256,
            "warpcat_version": meta["version"], "git_commit": meta["git_commit"], "device": device,
            "objective": opt.objective, "direction": opt.direction, "budget": opt.budget,
            "population": opt.population, "seed": opt.seed, "generations_done": len(history),
            "n_variants": sum(len(r) for _, r, _ in history), "replicates": opt.replicates,
            "aggregate": opt.aggregate, "created": created, "updated": store.now(),
            "complete": complete,
            # one batch per generation: the parts that read_summary / read_results count (store.summary_parts)
            "batches": [{"batch": g, "n_variants": len(rows), "done": True, "part": str(store.summary_part(".", g))}
                        for g, rows, _ in history]}


def _write_state(opt, out: Path, device, history, created, complete, meta) -> dict:
    """variants.parquet, manifest.json, best.json and convergence.png after a generation (each atomically)."""
    sweep = opt.sweep
    ids = ["variant", *sweep.id_columns]
    recs = [{**{c: r[c] for c in ids}, "generation": g, "batch": g, **{p: r[p] for p in sweep.parameters}}
            for g, rows, _ in history for r in rows]
    design = pd.DataFrame.from_records(recs, columns=[*ids, "generation", "batch", *sweep.parameters])
    design = design.astype({**{c: "int64" for c in ids}, "generation": "int64", "batch": "int64",
                            **{p: _DTYPES.get(sweep.dtype_of(p), "object") for p in sweep.parameters}})
    write_parquet(design, out / store.VARIANTS, {**meta, "kind": "variants", "n_variants": len(design),
                                                 "created": created})
    best = _best(opt, history)
    atomic_write_text(out / BEST, json.dumps(best, indent=1, default=str))
    atomic_write_bytes(out / CONVERGENCE, _convergence_png(opt, history))
    store.write_manifest(out, _manifest(opt, device, history, created, complete, meta))
    return best


def _resume_command(opt: OptimizeSpec, out: Path, device: str) -> str:
    cmd = f"warpcat optimize {opt.sweep.source} --out {out} --resume"
    return cmd + (f" --device {device}" if device != "cpu" else "")


def run_optimize(spec_or_path, out_dir, device: str = "cpu", resume: bool = False, progress: bool = True) -> dict:
    """Optimise the ``[optimize]`` objective of a sweep file over its random axes; returns best.json's content.

    spec_or_path: a sweep file (or shipped name, or SweepSpec) with an ``[optimize]`` table
    out_dir: the output directory (new or empty; with ``resume`` the directory of an earlier run of
        the same file); device: "cpu" or "cuda:N"

    Bad input raises :class:`~warpcat.errors.InputError` (file, field, value, what is allowed); a
    Ctrl-C, :class:`~warpcat.errors.Interrupted` with the command that resumes.
    """
    from warpcat.engine import check_device, init_warp
    from warpcat.sweep.batch import run_batch

    opt = parse_optimize(load_sweep(spec_or_path))
    sweep = opt.sweep
    init_warp(device)
    check_device(device)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError("<api>", "out_dir", str(out), "a directory (this is a file)")
    if not resume and out.is_dir() and any(p.name != store.LOCK for p in out.iterdir()):
        raise InputError("<api>", "out_dir", str(out), "a new or empty directory: pass resume=True (--resume) to "
                                                       "continue the optimisation in it, or choose another directory")
    lock = store.acquire_lock(out)
    try:
        old = store.prepare_out_dir(out, resume, False)
        if old is not None and (old.get("format") != FORMAT or old.get("spec_sha256") != sweep.sha256):
            raise InputError("<api>", "resume", str(out),
                             f"the directory of a warpcat optimize run of this file (this one holds "
                             f"{old.get('format', '?')}, spec sha256 {str(old.get('spec_sha256'))[:12]}…)")
        meta = {**store.provenance(sweep, device), "optimize": "1"}
        created = old.get("created", store.now()) if old else store.now()
        history: list = []
        if old is None:
            store.write_manifest(out, _manifest(opt, device, history, created, False, meta))
        dtypes = {p: _DTYPES.get(sweep.dtype_of(p), "object") for p in sweep.parameters}
        sign = 1.0 if opt.direction == "minimize" else -1.0
        t0 = time.perf_counter()

        def evaluate(g: int, U: np.ndarray) -> Evaluation:
            rows = design_rows(opt, g, U)
            ids = [r["variant"] for r in rows]
            if store.batch_complete(out, g, len(rows), sweep.sha256, False):
                summary = pd.read_parquet(store.summary_part(out, g))
                stored = summary.drop_duplicates("variant").set_index("variant").reindex(ids)
                for a in opt.variables:
                    if not np.allclose(stored[a.path].to_numpy(float), [r[a.path] for r in rows], rtol=1e-12, atol=0):
                        raise InputError("<api>", "resume", str(out),
                                         f"generation {g}: the replayed designs differ from the stored ones (another "
                                         "cma or warpcat version?); start again in a new directory")
                how = "read back"
            else:
                job = BatchJob(spec=sweep, batch=g, rows=rows, device=device, out_dir=str(out), timeseries=False,
                               meta=meta, dtypes=dtypes, extra={"generation": g})
                run_batch(job)
                summary = pd.read_parquet(store.summary_part(out, g))
                how = "ran"
            ev = evaluate_summary(opt, summary, rows)
            history.append((g, rows, ev))
            best = _write_state(opt, out, device, history, created, g + 1 == opt.generations, meta)
            if progress:
                shown = best[opt.objective]
                print(f"generation {g + 1}/{opt.generations} ({how}): {int(np.sum(ev.violation == 0))} of "
                      f"{len(ev.violation)} designs "
                      f"feasible; best feasible {opt.objective} = "
                      f"{'none yet' if shown is None else f'{shown:.6g}'} [{time.perf_counter() - t0:.0f} s]",
                      file=sys.stderr, flush=True)
            return ev

        try:
            cma_loop(evaluate, len(opt.variables), opt.budget, opt.population, opt.seed, sign=sign, sigma0=opt.sigma0)
        except KeyboardInterrupt:
            raise Interrupted(f"interrupted: {len(history)} of {opt.generations} generations are complete in {out}; "
                              f"resume with: {_resume_command(opt, out, device)}") from None
        best = _write_state(opt, out, device, history, created, True, meta)
    finally:
        store.release_lock(lock)
    return best
