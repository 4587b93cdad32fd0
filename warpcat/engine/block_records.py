"""The block layout's packed arrays (host side): node slots, packed constants and records, and the
shared memory a line needs.

Both schemes of the block layout (:mod:`warpcat.kernels.block_node`, :mod:`warpcat.kernels.block_element`)
add a node's forces in the fixed order of its slots (:func:`block_slots`: the gather layout's
incidence lists, padded), which is the variant loop's order: bit-identical on the CPU. The
node-slot scheme reads its constants packed by slot (:func:`node_slot_constants`); the
element-once scheme reads compact per-item records (:func:`element_records`), small because every
step streams the whole line's records from global memory (the state fills shared memory).
"""
from __future__ import annotations

import numpy as np
import warp as wp

from warpcat.engine.gather import gather_topology
from warpcat.kernels.block_element import element_items

def block_shared_bytes(n_nodes: int, n_panto: int, precision: str, items: tuple, scheme: str) -> int:
    """Shared memory [B] of the block kernel of ``scheme`` for a line of ``n_nodes`` nodes and
    ``items`` = (bars, bending triplets): the node-slot scheme's two state buffers, or the
    element-once scheme's one state buffer and element tiles (:func:`element_shared_bytes`)."""
    if scheme == "element":
        return element_shared_bytes(n_nodes, items[0], items[1], n_panto, precision)
    size = 4 if precision == "float32" else 8
    return 2 * n_nodes * 6 * size + n_panto * 4 * size + 64


def element_shared_bytes(n_nodes: int, n_bars: int, n_bends: int, n_panto: int, precision: str) -> int:
    """Shared memory [B] of the element-once kernel: state (6 numbers per node), bar force and
    bending moment (5 per item, :func:`element_items` items and an item that stays zero, which
    empty node slots point to), contacts (4 per pantograph). ``n_bends`` does not count: the
    triplets sit in the items of their first nodes."""
    size = 4 if precision == "float32" else 8
    return (n_nodes * 6 + (element_items(n_nodes, n_bars) + 1) * 5 + n_panto * 4) * size + 64


def block_fits(n_nodes: int, n_panto: int, precision: str, device, items: tuple, scheme: str) -> bool:
    """True when the block kernel's shared state fits one block of ``device`` (a CUDA device)."""
    dev = wp.get_device(device)
    if dev.is_cpu:
        return True
    need = block_shared_bytes(n_nodes, n_panto, precision, items, scheme)
    return need <= int(getattr(dev, "max_shared_memory_per_block", 0))


def block_slots(topo, n_nodes: int) -> tuple[dict, dict]:
    """The node slots of the block layout: the incidence lists of the gather layout
    (:func:`warpcat.engine.gather.gather_topology`) padded to a fixed number of slots per node.

    Node n's bars are slots ``n * MB + k`` (k < MB, the most bars at any node) in the incidence
    order, each with the bar's other node (-1: empty slot), which end n is (0: node i), whether
    the bar is tension-only and its dropper (-1: none, or n is not the dropper's first node); its
    bending triplets likewise (``n * ME + k``: the triplet's three nodes, n's column in it). The
    kernel adds the slots in this order, so its sums are the other layouts' sums.

    Returns (topology arrays, slot -> bar / triplet index maps ``bar`` and ``bend``, which pick
    the per-line constants, -1 for an empty slot); numpy int32. ``topo``: a
    :class:`warpcat.model.arrays.Topology`."""
    g = gather_topology(topo, n_nodes)

    def pad(ptr, entries):
        count = np.diff(ptr)
        width = max(int(count.max()) if len(count) else 0, 1)
        slot = np.full((n_nodes, width), -1, np.int64)
        rows = np.repeat(np.arange(n_nodes), count)
        cols = np.arange(len(entries)) - np.repeat(ptr[:-1], count)
        slot[rows, cols] = np.arange(len(entries))
        return slot.ravel(), width

    bar_i, bar_j = np.asarray(topo.bar_i), np.asarray(topo.bar_j)
    r, mb = pad(g["node_bar_ptr"], g["node_bar"])
    full = r >= 0
    b = np.where(full, g["node_bar"][np.maximum(r, 0)], -1)
    end = np.where(full, g["node_bar_end"][np.maximum(r, 0)], 0)
    bb = np.maximum(b, 0)
    other = np.where(full, np.where(end == 0, bar_j[bb], bar_i[bb]), -1)
    dropper = np.where(full & (end == 0), np.asarray(topo.bar_dropper)[bb], -1)
    first = np.asarray(topo.bar_i)[np.asarray(topo.bar_dropper) >= 0]
    if len(np.unique(first)) != len(first):
        raise ValueError("the block layout allows each node to be the first node of at most one dropper")
    q, me = pad(g["node_bend_ptr"], g["node_bend"])
    full_e = q >= 0
    e = np.where(full_e, g["node_bend"][np.maximum(q, 0)], -1)
    ee = np.maximum(e, 0)
    tri = {k: np.where(full_e, np.asarray(getattr(topo, f"bend_{k}"))[ee], -1) for k in "ijk"}
    col = np.where(full_e, g["node_bend_col"][np.maximum(q, 0)], 0)
    i32 = lambda *cols: np.ascontiguousarray(np.stack(cols, axis=-1), np.int32)
    tonly = np.where(full, np.asarray(topo.bar_tonly)[bb], 0)
    arrays = dict(sb_int=i32(other, end, tonly, dropper), se_int=i32(tri["i"], tri["j"], tri["k"], col),
                  node_int=i32(g["node_spring"], g["node_support"]))
    return arrays, dict(bar=b.astype(np.int32), bend=e.astype(np.int32), max_bars=mb, max_bends=me)


def node_slot_constants(model: dict, slot: dict) -> dict:
    """The per-line constants of the node-slot scheme, packed so that a node slot is one load:
    ``sb_c`` (lines, nodes x MB, 8) = bar dX [m] (3), L [m], T0 [N], k [N/m], ct, ca [N s/m];
    ``se_c`` (lines, nodes x ME, 4) = the triplet's curvature weights a, b, c [1/m^2] and EI/w;
    ``node_c`` (lines, nodes, 8) = static load [N] (3), mass [kg], 1/mass [1/kg] (3), 0.
    ``model``: the Batch's line arrays as numpy (bar_dX, bar_L, ..., f_static, mass, inv_mass);
    ``slot``: the slot maps of :func:`block_slots`. Empty slots hold zeros (the kernel skips them)."""
    def pick(name, index):
        a = np.asarray(model[name])
        a = a.reshape(a.shape[0], a.shape[1], -1)
        return np.where((index >= 0)[None, :, None], a[:, np.maximum(index, 0)], 0)

    bar, bend = slot["bar"], slot["bend"]
    sb_c = np.concatenate([pick(k, bar) for k in ("bar_dX", "bar_L", "bar_T0", "bar_k", "bar_ct", "bar_ca")], axis=-1)
    se_c = np.concatenate([pick("bend_abc", bend), pick("bend_EIw", bend)], axis=-1)
    fs, m, im = (np.asarray(model[k]).reshape(len(model[k]), -1, 1 if k == "mass" else 3)
                 for k in ("f_static", "mass", "inv_mass"))
    node_c = np.concatenate([fs, m, im, np.zeros_like(m)], axis=-1)
    dtype = np.asarray(model["bar_L"]).dtype
    return {k: np.ascontiguousarray(v, dtype) for k, v in dict(sb_c=sb_c, se_c=se_c, node_c=node_c).items()}


MAX_SLOTS = 3  # bars and bending triplets per node that the element-once scheme holds
MAX_INDEX = 32767  # nodes and bar slots (2 x (items + 1)): 15 bits each
MAX_SPRINGS = 4095  # support springs: 12 bits


def element_scheme_fits(n_nodes: int, topo, slot: dict) -> bool:
    """True when the element-once scheme can hold the line (``topo``: a System's topology,
    ``slot``: :func:`block_slots`'s maps): at most :data:`MAX_SLOTS` bars
    and triplets at a node; every node index and bar slot within 15 bits and at most
    :data:`MAX_SPRINGS` support springs; the tension-only bars are the droppers; every bending
    triplet is three consecutive nodes (i, i + 1, i + 2) and no two start at the same node (the
    meshes of :mod:`warpcat.model` number each wire's nodes in a row)."""
    bi = np.asarray(topo.bend_i)
    return bool(slot["max_bars"] <= MAX_SLOTS and slot["max_bends"] <= MAX_SLOTS
                and max(n_nodes, 2 * element_items(n_nodes, len(topo.bar_i)) + 1) <= MAX_INDEX
                and len(topo.spring_node) <= MAX_SPRINGS
                and np.array_equal(np.asarray(topo.bar_tonly) != 0, np.asarray(topo.bar_dropper) >= 0)
                and np.array_equal(topo.bend_j, bi + 1) and np.array_equal(topo.bend_k, bi + 2)
                and len(np.unique(bi)) == len(bi))


def _bits_as_floats(ints: np.ndarray, dtype) -> np.ndarray:
    """Non-negative integers below 2**30 stored bit for bit in floats of ``dtype`` (the kernel reads
    them back with :func:`warpcat.kernels.native.float_bits`): never a NaN or infinity pattern."""
    ints = np.asarray(ints, np.int64)
    assert ints.min(initial=0) >= 0 and ints.max(initial=0) < 2 ** 30
    if np.dtype(dtype) == np.float32:
        return ints.astype(np.int32).view(np.float32)
    return ints.view(np.float64)


def element_records(topo, arrays: dict, slot: dict, model: dict) -> dict:
    """The per-line records and the node slots of the element-once kernel (numpy, in the model's
    precision), packed so that an item or a node is a few 16-byte loads (docs/performance.md):

    - ``bar_r`` (lines, bars, 8), item m = bar m with the droppers first (dropper d is item d):
      dX [m] (3), L [m], T0 [N], k [N/m], its damping [N s/m] (ct for a wire, ca for a dropper,
      which has no ct), and its nodes i | j << 15 stored bit for bit;
    - ``bend_r`` (lines, nodes, 4), item m = the triplet (m, m + 1, m + 2): curvature weights
      a, b, c [1/m^2] and EI/w (zeros where no triplet starts at m);
    - ``node_r`` (lines, nodes, 4): static load [N] (3), mass [kg];
    - ``ns_w`` (lines, nodes, 4): the weight of the node's column in each of its triplet slots
      [1/m^2] (0: empty), and its inverse mass [1/kg] in the directions it moves in;
    - ``ns_int`` (nodes, 4) int32: 8 fields of 16 bits, two per int: 3 bar slots (item x 2 + which
      end the node is), 3 triplet slots (the item), (support spring + 1) | free directions << 12
      (bit c: the node moves in direction c), support + 1 (0: none). An empty slot points to the
      zero item :func:`element_items`, so a node adds all its slots without a branch.

    ``topo``: the line's Topology; ``arrays``, ``slot``: block_slots's output; ``model``: the
    batch's line arrays as numpy (lines first). The line must pass :func:`element_scheme_fits`
    (ValueError otherwise)."""
    n = len(arrays["node_int"])
    if not element_scheme_fits(n, topo, slot):
        raise ValueError("the element-once scheme cannot hold this line (element_scheme_fits)")
    dtype = np.asarray(model["bar_L"]).dtype
    lines = len(model["bar_L"])
    n_bars = len(topo.bar_i)
    zero_item = element_items(n, n_bars)
    drop = np.asarray(topo.dropper_bar, np.int64)
    order = np.concatenate([drop, np.setdiff1d(np.arange(n_bars), drop)])  # item -> bar
    item_of_bar = np.empty(n_bars, np.int64)
    item_of_bar[order] = np.arange(n_bars)
    r = lambda k, w: np.asarray(model[k]).reshape(lines, -1, w)
    ct, ca = r("bar_ct", 1), r("bar_ca", 1)
    is_drop = (np.asarray(topo.bar_dropper) >= 0)[None, :, None]
    if np.any(np.where(is_drop, ct, ca) != 0):
        raise ValueError("the element-once scheme holds one damping per bar: ct for wires, ca for droppers")
    ends = np.asarray(topo.bar_i, np.int64) | (np.asarray(topo.bar_j, np.int64) << 15)
    bar_r = np.concatenate([r("bar_dX", 3), r("bar_L", 1), r("bar_T0", 1), r("bar_k", 1), ct + ca,
                            np.broadcast_to(_bits_as_floats(ends, dtype)[None, :, None], (lines, n_bars, 1))],
                           axis=-1)[:, order]
    first = np.asarray(topo.bend_i, np.int64)
    bend_r = np.zeros((lines, n, 4), dtype)
    bend_r[:, first] = np.concatenate([r("bend_abc", 3), r("bend_EIw", 1)], axis=-1)
    node_r = np.concatenate([r("f_static", 3), r("mass", 1)], axis=-1)
    mb, me = slot["max_bars"], slot["max_bends"]
    bar = slot["bar"].reshape(n, mb)
    end = arrays["sb_int"][:, 1].reshape(n, mb)
    bend = slot["bend"].reshape(n, me)
    col = arrays["se_int"][:, 3].reshape(n, me)
    ns_w = np.zeros((lines, n, 4))
    ns_w[:, :, :me] = np.where(bend >= 0, r("bend_abc", 3)[:, np.maximum(bend, 0), col], 0.0)
    inv_mass = r("inv_mass", 3)
    free = inv_mass != 0
    if np.any(free != free[:1]):
        raise ValueError("the variants' lines differ in which directions their nodes move")
    ns_w[:, :, 3] = inv_mass.max(axis=-1)  # the same in every direction a node moves in
    ns = np.empty((n, 8), np.int64)
    ns[:, :3] = 2 * zero_item
    ns[:, 3:6] = zero_item
    ns[:, :mb] = np.where(bar >= 0, item_of_bar[np.maximum(bar, 0)] * 2 + end, 2 * zero_item)
    ns[:, 3:3 + me] = np.where(bend >= 0, first[np.maximum(bend, 0)], zero_item)
    node_int = np.asarray(arrays["node_int"], np.int64)
    ns[:, 6] = (node_int[:, 0] + 1) | ((free[0].astype(np.int64) @ np.array([1, 2, 4])) << 12)
    ns[:, 7] = node_int[:, 1] + 1
    pack = lambda lo, hi: lo | (hi << 16)
    out = dict(bar_r=bar_r, bend_r=bend_r, node_r=node_r, ns_w=ns_w)
    out = {k: np.ascontiguousarray(v, dtype) for k, v in out.items()}
    out["ns_int"] = np.ascontiguousarray(np.stack([pack(ns[:, 2 * w], ns[:, 2 * w + 1]) for w in range(4)], -1),
                                         np.int32)
    return out
