"""The block layout's stepper: one thread block per variant, its state in shared memory (GPUs).

Two schemes: the element-once scheme (:mod:`warpcat.kernels.block_element`, each bar and triplet
once per step; the default) and the node-slot scheme (:mod:`warpcat.kernels.block_node`, for the
lines the element-once scheme cannot hold). Their packed arrays are built by
:mod:`warpcat.engine.block_records`. On the CPU the kernels run one lane per block (or real
multi-lane blocks with ``wp.config.enable_cpu_blocks``, tests/test_block_kernel.py), which makes
them testable bit for bit against the variant loop.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, Optional

import numpy as np
import warp as wp

from warpcat.engine.block_records import (block_fits, block_shared_bytes, block_slots, element_records,
                                          element_scheme_fits, node_slot_constants)
from warpcat.engine.stepper import Stepper
from warpcat.kernels.block_element import make_element_kernel
from warpcat.kernels.block_node import make_node_slot_kernel
from warpcat.kernels.native import VEC8


@dataclass
class ElementRecords:
    """The element-once scheme's packed arrays (:func:`warpcat.engine.block_records.element_records`)."""

    ns_int: Any  #: every node's 8 slot fields of 16 bits, (n,) vec4i
    bar_r: Any   #: per line and item: bar dX (3), L, T0, k, damping, its nodes as bits, (lines, B) vec8
    bend_r: Any  #: per line and item: the triplet's weights a, b, c and EI w, (lines, n) vec4
    node_r: Any  #: per line and node: static load (3), mass, (lines, n) vec4
    ns_w: Any    #: per line and node: its weight in each triplet slot (3), its inverse mass, (lines, n) vec4


@dataclass
class NodeSlots:
    """The node-slot scheme's packed arrays (:func:`warpcat.engine.block_records.block_slots`,
    :func:`warpcat.engine.block_records.node_slot_constants`)."""

    sb_int: Any  #: per bar slot: the other node, which end, tension-only, dropper, (n MB,) vec4i
    se_int: Any  #: per triplet slot: its nodes i, j, k and the node's column, (n ME,) vec4i
    node_int: Any  #: per node: its support spring and support, -1 for none, (n,) vec2i
    sb_c: Any    #: per line and bar slot: dX (3), L, T0, k, ct, ca, (lines, n MB) vec8
    se_c: Any    #: per line and triplet slot: a, b, c, EI w, (lines, n ME) vec4
    node_c: Any  #: per line and node: static load (3), mass, inverse mass (3), 0, (lines, n) vec8


def block_scheme(systems, options) -> tuple[str, Optional[str], tuple]:
    """(the block layout's scheme for a batch of ``systems``, why its line cannot be held or None,
    the slots of :func:`block_slots`): ``options.block_scheme``, where "auto" is the element-once
    scheme for a line that fits it (:func:`element_scheme_fits`) and the node-slot scheme otherwise."""
    topo, n = systems[0].topology, systems[0].statics.mesh.n_nodes
    try:
        slots = block_slots(topo, n)
    except ValueError as e:  # a node that is the first node of two droppers
        return "node", f'a line the block layout can hold ({e}); use layout "gather"', None
    fits = element_scheme_fits(n, topo, slots[1])
    scheme = options.block_scheme
    if scheme == "auto":
        scheme = "element" if fits else "node"
    if scheme == "element" and not fits:
        return scheme, ('a line the element-once scheme can hold (at most 3 bars and triplets at a node, '
                        'triplets of consecutive nodes); use options.block_scheme "node" or "auto"'), slots
    return scheme, None, slots


class BlockStepper(Stepper):
    """The block layout: the GPU default for float32 lines whose state fits one block's shared memory."""

    name = "block"

    @classmethod
    def unfit(cls, systems, device, options) -> Optional[str]:
        if systems[0].topology.n_contact_wires > 1:
            return ('a line of one contact wire (its pantograph code holds one contact per head); use layout '
                    '"gather"')
        scheme, reason, _ = block_scheme(systems, options)
        if reason is not None:
            return reason
        s0 = systems[0]
        n, n_panto, precision = s0.statics.mesh.n_nodes, s0.case.scenario.pantographs, s0.case.scenario.precision
        items = (s0.topology.n_bars, s0.topology.n_bends)
        if not block_fits(n, n_panto, precision, device, items, scheme):
            need = block_shared_bytes(n, n_panto, precision, items, scheme)
            have = getattr(wp.get_device(device), "max_shared_memory_per_block", 0)
            return (f"a line whose state fits one block's shared memory ({need} B needed for {n} nodes "
                    f"in {precision}, {have} B on {device}); use layout \"gather\"")
        return None

    def __init__(self, batch, options):
        super().__init__(batch, options)
        self.scheme, _, (slot_arrays, slot) = block_scheme(batch.systems, options)
        topo = batch.systems[0].topology
        # CUDA fast math on a GPU only: the CPU block kernels stay bit-identical to the other layouts
        self.fast_math = fast_math = bool(options.block_fast_math) and not wp.get_device(batch.device).is_cpu
        model = {f.name: getattr(batch.line, f.name).numpy() for f in fields(batch.line)}
        vec4 = wp.types.vector(4, batch.scalar)
        vec8 = VEC8[batch.precision]
        if self.scheme == "element":
            self.kernel = make_element_kernel(batch.n_nodes, topo.n_bars, topo.n_droppers, batch.n_panto,
                                              batch.n_stage, batch.precision, options.block_dim, fast_math,
                                              options.block_prefetch, options.block_parts)
            packed = element_records(topo, slot_arrays, slot, model)
            types = dict(ns_int=wp.vec4i, bar_r=vec8, bend_r=vec4, node_r=vec4, ns_w=vec4)
            container = ElementRecords
        else:
            self.kernel = make_node_slot_kernel(batch.n_nodes, batch.n_panto, batch.precision, options.block_dim,
                                                slot["max_bars"], slot["max_bends"], fast_math, options.block_parts)
            packed = {**slot_arrays, **node_slot_constants(model, slot)}
            types = dict(sb_int=wp.vec4i, se_int=wp.vec4i, node_int=wp.vec2i, sb_c=vec8, se_c=vec4, node_c=vec8)
            container = NodeSlots
        self.packed = container(**{k: wp.array(np.ascontiguousarray(packed[k]), dtype=types[k], device=batch.device)
                                   for k in types})
        # the native loaders (kernels/native.py) index whole records of contiguous rows
        assert all(getattr(self.packed, f.name).is_contiguous for f in fields(self.packed))

    def kernels(self) -> list:
        return [self.kernel]

    def own_containers(self) -> tuple:
        return (self.packed,)

    def advance(self, step0: int, n_steps: int, v0: int = 0, count: Optional[int] = None) -> None:
        """All variants (v0, count are not used: one block per variant)."""
        inputs = self.arguments(self.kernel, step0, n_steps)
        wp.launch_tiled(self.kernel, dim=[len(self.batch.systems)], block_dim=self.options.block_dim,
                        device=self.batch.device, inputs=inputs)
