"""The device arrays of a batch: systems of equal topology stacked for one Warp device.

A :class:`Batch` only builds arrays (typed containers, :mod:`warpcat.model.arrays` and
:mod:`warpcat.engine.arrays`); a layout's stepper (:mod:`warpcat.engine.layouts`) advances them.
"""
from __future__ import annotations

import hashlib
import math
from typing import Sequence

import numpy as np
import warp as wp

from warpcat.engine.arrays import Records, Schedule, State
from warpcat.model.arrays import LineArrays, Topology, VariantParams, device_fields
from warpcat.model.system import System

CACHE_LINE_BYTES = 64


def own_cache_lines(shape: tuple, dtype, device: str):
    """Zeros of ``shape`` whose last axis is padded to whole cache lines (a strided view).

    The small per-variant state written every step (the pantographs' stages and sums, the
    droppers' slack flags) would otherwise put two variants in one cache line; CPU threads
    advancing neighbouring variants then invalidate each other's line every step (false sharing:
    2 threads ran 1.4-1.7x one thread instead of 2x)."""
    item = wp.types.type_size_in_bytes(dtype)
    per_line = CACHE_LINE_BYTES // math.gcd(CACHE_LINE_BYTES, item)  # elements in whole cache lines
    padded = tuple(shape[:-1]) + (-(-max(shape[-1], 1) // per_line) * per_line,)
    full = wp.zeros(padded, dtype=dtype, device=device)
    index = tuple(slice(None) for _ in shape[:-1]) + (slice(0, shape[-1]),)
    return full[index]


def line_digest(line: LineArrays) -> bytes:
    """A digest of a line's arrays: equal for the variants of the same line."""
    h = hashlib.sha256()
    for f in device_fields(line):
        a = np.ascontiguousarray(getattr(line, f.name), dtype=float)
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.digest()


class Batch:
    """Device arrays of a batch of systems of equal topology.

    systems: the variants (:func:`warpcat.model.system.build_system`), of one topology
    device: a Warp device ("cpu", "cuda:0")
    share_lines: store the line arrays once per distinct line (default); False keeps one copy per
        variant (for benchmarks of batches whose lines all differ)

    Attributes: ``topology`` (:class:`Topology`), ``line`` (:class:`LineArrays`, (lines, ...)),
    ``variant`` (:class:`VariantParams`, (V, ...)), ``schedule``, ``state``, ``records``
    (:mod:`warpcat.engine.arrays`); ``n_lines``; the batch's time step ``dt`` [s] (the smallest of
    its variants), ``steps_per_sample``, ``n_samples``, ``n_steps`` (the slowest variant's run),
    ``own_samples`` (each variant's own run [samples]); ``scalar``, ``vec3``, ``np_float``: the
    precision's types."""

    def __init__(self, systems: Sequence[System], device: str, share_lines: bool = True):
        self.systems = list(systems)
        self.device = device
        s0 = self.systems[0]
        self.precision = s0.case.scenario.precision
        self.scalar = wp.float32 if self.precision == "float32" else wp.float64
        self.vec3 = wp.types.vector(3, self.scalar)
        self.np_float = np.float32 if self.precision == "float32" else np.float64
        V = len(self.systems)
        # one time step for the batch: the smallest of its variants
        self.steps_per_sample = max(s.steps_per_sample for s in self.systems)
        self.sample_dt = 1.0 / s0.case.scenario.sample_rate_hz
        self.dt = self.sample_dt / self.steps_per_sample
        # each variant's own end [samples]: a batch runs as long as its slowest variant, the others
        # stop at theirs, so that a variant's results do not depend on its batch
        self.own_samples = np.array([s.n_steps // s.steps_per_sample for s in self.systems])
        self.n_samples = int(self.own_samples.max())
        self.n_steps = self.n_samples * self.steps_per_sample
        self.n_panto = s0.case.scenario.pantographs
        self.n_stage = s0.case.pantograph.stages
        self.n_nodes = s0.statics.mesh.n_nodes
        self.n_wire = s0.topology.n_contact_wires

        self.topology = Topology(**{f.name: self._array(getattr(s0.topology, f.name), int)
                                    for f in device_fields(s0.topology)})
        line_of, first = self._lines(share_lines)
        self.n_lines = len(first)
        self.line = LineArrays(**{f.name: self._floats(np.stack([getattr(self.systems[i].line, f.name) for i in first]))
                                  for f in device_fields(s0.line)})
        per_variant = {f.name: np.stack([np.asarray(getattr(s.variant, f.name), float) for s in self.systems])
                       for f in device_fields(s0.variant)}
        per_variant["dt"] = np.full(V, self.dt)
        self.variant = VariantParams(**{k: self._floats(a) for k, a in per_variant.items()})
        self.schedule = Schedule(line_of=self._array(line_of, int),
                                 end_step=self._array(self.own_samples * self.steps_per_sample, int))
        P, S, n, W = self.n_panto, self.n_stage, self.n_nodes, self.n_wire
        N, D = len(s0.topology.support_node), s0.topology.n_droppers
        zeros = lambda shape, dtype=None: wp.zeros(shape, dtype=dtype or self.scalar, device=device)
        rows = lambda shape, dtype=None: own_cache_lines(shape, dtype or self.scalar, device)
        self.state = State(
            u=zeros((V, n), self.vec3), vel=zeros((V, n), self.vec3), force=zeros((V, n), self.vec3),
            py=rows((V, P, S)), pv=rows((V, P, S)), p_elem=rows((V, P * W), int),
            acc_f=rows((V, P)), acc_loss=rows((V, P)), acc_fw=rows((V, P * W if W > 1 else 0)),
            slack_prev=rows((V, D), int),
            status=zeros(V, int), fail_step=zeros(V, int),
            fail_node=wp.full(V, 2 ** 31 - 1, dtype=int, device=device),
        )
        m = self.n_samples
        self.records = Records(
            rec_force=zeros((V, P, m)), rec_loss=zeros((V, P, m)), rec_head_z=zeros((V, P, m)),
            rec_stage=zeros((V, P, S, m)), rec_uplift=zeros((V, N, m)), rec_slack=zeros((V, m), int),
            rec_force_wire=zeros((V, P * W if W > 1 else 0, m)), slack_time=rows((V, D)),
            slack_events=rows((V, D), int),
        )

    def _array(self, a, dtype):
        return wp.array(np.ascontiguousarray(a), dtype=dtype, device=self.device)

    def _floats(self, a: np.ndarray):
        """A float array in the batch's precision; a last axis of 3 becomes vec3."""
        a = np.asarray(a, float).astype(self.np_float)
        dtype = self.vec3 if a.ndim == 3 and a.shape[-1] == 3 else self.scalar
        return self._array(a, dtype)

    def _lines(self, share_lines: bool) -> tuple[np.ndarray, list[int]]:
        """Each variant's line and the first variant of each line. Systems built from one cached line
        share its LineArrays object (hashed once per such group); share_lines=False gives every
        variant a line of its own, as a batch of all-different lines would have."""
        if not share_lines:
            return np.arange(len(self.systems), dtype=np.int32), list(range(len(self.systems)))
        digest_of: dict = {}
        line_id: dict = {}
        line_of = []
        for s in self.systems:
            if id(s.line) not in digest_of:
                digest_of[id(s.line)] = line_digest(s.line)
            line_of.append(line_id.setdefault(digest_of[id(s.line)], len(line_id)))
        line_of = np.array(line_of, np.int32)
        return line_of, [int(np.argmax(line_of == k)) for k in range(len(line_id))]
