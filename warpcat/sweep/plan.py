"""The batch plan of a sweep: every variant's case, grouped by topology and cut into batches.

:func:`plan_batches` builds every variant's Case (:func:`variant_case`; an invalid one goes to a
batch of invalid variants), groups the variants by topology (mesh topology, support and bending
layout, pantographs, stages, precision, sample rate) and cuts each group, in variant order, into
batches of at most ``max_batch_size`` variants and ``max_batch_memory_mb`` of estimated device
memory (defaults: :data:`DEFAULT_BATCH_SIZE`, :data:`DEFAULT_BATCH_MEMORY_MB`). The plan depends only
on the spec and the device kind (CPU or GPU), so the same spec gives the same batches, and it is
stored with the design (``variants.parquet``, column ``batch``): a resumed sweep runs exactly the
batches of the first run. A :class:`BatchJob` is what a worker gets for one batch.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from warpcat.errors import InputError, SimulationError
from warpcat.formula import FormulaError
from warpcat.sweep.design import derived_values
from warpcat.sweep.parameters import overrides_for
from warpcat.sweep.sweepspec import SweepSpec

__all__ = ["plan_batches", "variant_case", "BatchJob", "device_kind", "DEFAULT_BATCH_SIZE", "DEFAULT_BATCH_MEMORY_MB"]

DEFAULT_BATCH_SIZE = {"cpu": 4, "cuda": 1024}
DEFAULT_BATCH_MEMORY_MB = {"cpu": 2048.0, "cuda": 8192.0}


def device_kind(device: str) -> str:
    """"cuda" for a CUDA device name ("cuda", "cuda:1"), else "cpu"."""
    return "cuda" if str(device).startswith("cuda") else "cpu"


def _is_missing(v) -> bool:
    return v is None or v is pd.NA or (isinstance(v, float) and math.isnan(v))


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
    """What the mesh depends on: variants with equal geometry share one mesh while the plan is made."""
    cat, sc = case.catenary, case.scenario
    return (cat.type, cat.spans, cat.span_lengths_m, cat.droppers.positions_m,
            cat.stitch_wire.length_m if cat.stitch_wire is not None else None,
            cat.supports.steady_arm, cat.locator is not None, sc.element_length_m,
            cat.twin_contact_wire is not None, repr(cat.sections))


def _layout(case) -> tuple:
    """The parts of the engine's topology that the mesh does not show (supports, bending, pantographs, ...)."""
    cat, sc = case.catenary, case.scenario
    sup = cat.supports
    return (sup.messenger_support, sup.steady_arm, sup.steady_arm_stiffness_N_per_m > 0, cat.wire_ends,
            cat.contact_wire.EI_N_m2 > 0, cat.messenger_wire.EI_N_m2 > 0,
            cat.stitch_wire.EI_N_m2 > 0 if cat.stitch_wire is not None else None,
            cat.twin_contact_wire.wire.EI_N_m2 > 0 if cat.twin_contact_wire is not None else None,
            tuple(c.wire_ends for c in cat.tension_sections),
            sc.pantographs, case.pantograph.stages, sc.precision, sc.sample_rate_hz)


def _variant_bytes(case, mesh) -> float:
    """Estimated device memory of one variant [bytes]: state, model arrays and recorded channels."""
    sc = case.scenario
    fsize = 4 if sc.precision == "float32" else 8
    n = mesh.n_nodes
    bars = len(mesh.elem_i) + len(mesh.dropper_upper) + len(mesh.locator_pin)
    duration = (case.catenary.length_m + (sc.pantographs - 1) * sc.pantograph_spacing_m) / (sc.speed_kmh / 3.6)
    ns = duration * sc.sample_rate_hz
    P, S, N = sc.pantographs, case.pantograph.stages, len(mesh.support_points()[0])  # N: every wire's supports
    W = mesh.n_contact_wires
    per = n * 3 * 5 + n * 2 + bars * 12 + ns * (P * (3 + S + (W if W > 1 else 0)) + N + 1)
    return 2.0 * fsize * per  # x2: integer arrays, slack bookkeeping and headroom


def plan_batches(spec: SweepSpec, design: pd.DataFrame, device: str = "cpu") -> tuple[np.ndarray, list[dict]]:
    """The batch of every variant and the batches' descriptions (batch, group, variants, est. memory)."""
    from warpcat.model.line import line_mesh

    kind = device_kind(device)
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
                meshes[g] = line_mesh(case.catenary, case.scenario.element_length_m)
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
    extra: dict = field(default_factory=dict)   # constant columns added to the summary part (optimiser: generation)
