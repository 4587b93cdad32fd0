"""The chain layout's stepper (:mod:`warpcat.kernels.chain`, CPU): the mesh's wire chains laid out
as SIMD lanes.

:func:`chain_topology` checks that the mesh has the structure the layout needs and numbers its
positions; :class:`ChainStepper` copies the line into the lanes (:class:`ChainLanes`) and launches
the kernel. It reads the batch's state at the start of every launch and writes it back at its end,
so it can take over from (or hand over to) another layout between launches.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, Optional

import numpy as np
import warp as wp

from warpcat.engine.batch import own_cache_lines
from warpcat.engine.stepper import Stepper
from warpcat.kernels.chain import (DEFAULT_LAG, DEFAULT_WIDTH, F_A0, F_CA, F_CT, F_DX, F_EIW, F_FS, F_IM, F_K, F_L,
                                   F_MASS, F_SC, F_SK, F_T0, KIND_GHOST, KIND_PAD, KIND_PLAIN, KIND_SPECIAL, N_FIELDS,
                                   make_chain_kernels)


class ChainLayoutError(ValueError):
    """The mesh does not have the structure the chain layout needs (see :func:`chain_topology`)."""


def _csr(n_nodes: int, nodes: np.ndarray, elems: np.ndarray, cols: np.ndarray):
    """Incidence lists (ptr, element, column) per node, every node's entries in ascending element order."""
    order = np.lexsort((cols, elems, nodes))
    ptr = np.zeros(n_nodes + 1, np.int64)
    np.add.at(ptr, nodes + 1, 1)
    return np.cumsum(ptr), elems[order], cols[order]


def chain_topology(topo, chains, n_nodes: int, width: int) -> dict:
    """Integer arrays of the chain layout from a system's topology and its mesh's chains.

    topo: a System's :class:`warpcat.model.arrays.Topology`; chains: ``statics.mesh.chains`` (node
    indices of every wire in order).
    Raises ChainLayoutError unless:

    - every chain has >= 2 distinct nodes; its bars are consecutive bar indices, the k-th joining
      chain nodes k -> k+1 in that orientation, none tension-only (droppers) or in another chain;
    - a chain has bending triplets on all of its interior nodes, as consecutive indices
      (c[k-1], c[k], c[k+1]), or none; every triplet lies along a chain;
    - a node has at most one support spring.

    A node may be in several chains (a stitch wire's end nodes are messenger nodes) and in none
    (locator pins); such nodes are "special" (recomputed one by one, see :mod:`warpcat.kernels.chain`).
    Returns the fields of :class:`ChainTopology` and ``lane_bar``/``lane_bend``: the bar and the
    triplet computed at each position (-1: none), from which :class:`ChainStepper` lays out the line.
    """
    W = int(width)
    bi = np.asarray(topo.bar_i, np.int64)
    bj = np.asarray(topo.bar_j, np.int64)
    tonly = np.asarray(topo.bar_tonly, np.int64)
    qi, qj, qk = (np.asarray(a, np.int64) for a in (topo.bend_i, topo.bend_j, topo.bend_k))
    n_bars, n_bend = len(bi), len(qi)
    bar_dropper = np.asarray(topo.bar_dropper, np.int64)
    spring_node = np.asarray(topo.spring_node, np.int64)
    chains = [np.asarray(c, np.int64) for c in chains]
    pair_bar = {(int(a), int(b)): e for e, (a, b) in enumerate(zip(bi, bj))}
    trip = {(int(a), int(b), int(c)): q for q, (a, b, c) in enumerate(zip(qi, qj, qk))}

    bar_chain = np.full(n_bars, -1, np.int64)
    bend_in_chain = np.zeros(n_bend, bool)
    info = []
    for ci, c in enumerate(chains):
        L = len(c)
        if L < 2 or len(np.unique(c)) != L:
            raise ChainLayoutError(f"chain {ci}: {L} nodes, {len(np.unique(c))} distinct; the chain layout needs "
                                   "at least 2 distinct nodes")
        bars = [pair_bar.get((int(c[k]), int(c[k + 1]))) for k in range(L - 1)]
        if any(b is None for b in bars):
            k = next(k for k, b in enumerate(bars) if b is None)
            raise ChainLayoutError(f"chain {ci}: no bar {c[k]} -> {c[k + 1]} (the chain layout needs wire bars "
                                   "that join a chain's nodes in order)")
        bars = np.asarray(bars)
        if not np.array_equal(bars, bars[0] + np.arange(L - 1)):
            raise ChainLayoutError(f"chain {ci}: its bars are not consecutive bar indices")
        if np.any(bar_chain[bars] >= 0) or np.any(tonly[bars] != 0) or np.any(bar_dropper[bars] >= 0):
            raise ChainLayoutError(f"chain {ci}: a bar of it is tension-only, a dropper or in another chain")
        bar_chain[bars] = ci
        trips = [trip.get((int(c[k - 1]), int(c[k]), int(c[k + 1]))) for k in range(1, L - 1)]
        q0 = -1
        if trips and all(q is not None for q in trips):
            trips = np.asarray(trips)
            if not np.array_equal(trips, trips[0] + np.arange(L - 2)):
                raise ChainLayoutError(f"chain {ci}: its bending triplets are not consecutive indices")
            bend_in_chain[trips] = True
            q0 = int(trips[0])
        elif any(q is not None for q in trips):
            raise ChainLayoutError(f"chain {ci}: bending triplets on some of its nodes only")
        info.append((c, int(bars[0]), q0))
    if not np.all(bend_in_chain):
        raise ChainLayoutError(f"{int(np.sum(~bend_in_chain))} bending triplets do not lie along a chain")
    if len(np.unique(spring_node)) != len(spring_node):
        raise ChainLayoutError("the chain layout allows at most one support spring per node")

    # --- positions: a leading padding block, one region per chain, the nodes in no chain, a trailing block
    regions, pos = [], W
    node_pos = np.full(n_nodes, -1, np.int64)
    occurrences = np.zeros(n_nodes, np.int64)
    for c, _, _ in info:
        occurrences[c] += 1
    loose = np.nonzero(occurrences == 0)[0]
    for c, _, _ in info:
        size = -(-(len(c) + 2) // W) * W
        regions.append((pos, pos + size))
        pos += size
    loose0 = pos
    pos += -(-len(loose) // W) * W
    n_pos = pos + W
    pos_node = np.full(n_pos, -1, np.int64)
    pos_kind = np.full(n_pos, KIND_PAD, np.int64)
    ghost_pos, ghost_home = [], []
    extra = np.nonzero(bar_chain < 0)[0]
    n_extra = np.zeros(n_nodes, np.int64)
    first_extra = np.full(n_nodes, n_bars, np.int64)
    for b in extra:
        for n in (bi[b], bj[b]):
            n_extra[n] += 1
            first_extra[n] = min(first_extra[n], b)
    bar_src = np.zeros(n_bars, np.int64)
    bar_src[extra] = -1 - np.arange(len(extra))
    bend_pos = np.zeros(n_bend, np.int64)
    lane_bar = np.full(n_pos, -1, np.int64)    # the bar (k -> k+1) computed at each position
    lane_bend = np.full(n_pos, -1, np.int64)   # the triplet centered at each position
    for (c, b0, q0), (r0, _) in zip(info, regions):
        L = len(c)
        p = r0 + 1 + np.arange(L)
        lane_bar[p[:-1]] = b0 + np.arange(L - 1)
        bar_src[b0:b0 + L - 1] = p[:-1]
        if q0 >= 0:
            lane_bend[p[1:-1]] = q0 + np.arange(L - 2)
            bend_pos[q0:q0 + L - 2] = p[1:-1]
        for k in range(L):
            n = c[k]
            pos_node[p[k]] = n
            if node_pos[n] >= 0:
                pos_kind[p[k]] = KIND_GHOST
                ghost_pos.append(p[k])
                ghost_home.append(node_pos[n])
                continue
            node_pos[n] = p[k]
            plain = (2 <= k <= L - 3 and occurrences[n] == 1 and n_extra[n] <= 1
                     and (n_extra[n] == 0 or first_extra[n] > b0 + k))
            pos_kind[p[k]] = KIND_PLAIN if plain else KIND_SPECIAL
    for k, n in enumerate(loose):
        node_pos[n] = loose0 + k
        pos_node[loose0 + k] = n
        pos_kind[loose0 + k] = KIND_SPECIAL
    spec_node = pos_node[pos_kind == KIND_SPECIAL]

    bar_ptr, bar_e, bar_c = _csr(n_nodes, np.concatenate([bi, bj]), np.tile(np.arange(n_bars), 2),
                                 np.repeat([0, 1], n_bars))
    bend_ptr, bend_e, bend_c = _csr(n_nodes, np.concatenate([qi, qj, qk]), np.tile(np.arange(n_bend), 3),
                                    np.repeat([0, 1, 2], n_bend))
    node_spring = np.full(n_nodes, -1, np.int64)
    node_spring[spring_node] = np.arange(len(spring_node))
    i32 = lambda a: np.ascontiguousarray(np.asarray(a, np.int64).astype(np.int32).reshape(-1))
    return dict(
        reg_blk0=i32([a // W for a, _ in regions]), reg_blk1=i32([b // W for _, b in regions]),
        reg_bend=i32([1 if q0 >= 0 else 0 for _, _, q0 in info]),
        node_pos=i32(node_pos), pos_node=i32(pos_node), pos_kind=i32(pos_kind), spec_node=i32(spec_node),
        ghost_pos=i32(ghost_pos), ghost_home=i32(ghost_home),
        node_bar_ptr=i32(bar_ptr), node_bar=i32(bar_e), node_bar_end=i32(bar_c),
        node_bend_ptr=i32(bend_ptr), node_bend=i32(bend_e), node_bend_col=i32(bend_c),
        node_spring=i32(node_spring), bar_src=i32(bar_src), bend_pos=i32(bend_pos),
        xb_bar=i32(extra), xb_pos_i=i32(node_pos[bi[extra]]), xb_pos_j=i32(node_pos[bj[extra]]),
        lane_bar=i32(lane_bar), lane_bend=i32(lane_bend),
    )


_LAYOUTS: dict = {}  # (id of the line's Topology, width) -> (the Topology, chain_topology's result)


def line_layout(system, width: int) -> dict:
    """:func:`chain_topology` of a system's line, computed once per line and width (the systems of
    a line share its Topology object; a cache of the last 32 lines, checked against the object)."""
    key = (id(system.topology), int(width))
    hit = _LAYOUTS.get(key)
    if hit is not None and hit[0] is system.topology:
        return hit[1]
    out = chain_topology(system.topology, system.statics.mesh.chains, system.statics.mesh.n_nodes, width)
    if len(_LAYOUTS) >= 32:
        _LAYOUTS.pop(next(iter(_LAYOUTS)))
    _LAYOUTS[key] = (system.topology, out)
    return out


@dataclass
class ChainTopology:
    """The chain layout's integer arrays (int32, :func:`chain_topology`): positions and regions."""

    reg_blk0: Any      #: first block of each chain's region, (chains,)
    reg_blk1: Any      #: end block of each region, (chains,)
    reg_bend: Any      #: 1 where the chain has bending triplets, (chains,)
    node_pos: Any      #: each node's (home) position, (n,)
    pos_node: Any      #: each position's node, -1 for padding, (positions,)
    pos_kind: Any      #: KIND_PAD, KIND_PLAIN, KIND_SPECIAL or KIND_GHOST, (positions,)
    spec_node: Any     #: the special nodes, recomputed one by one, (special,)
    ghost_pos: Any     #: a node's positions in its other chains, (ghosts,)
    ghost_home: Any    #: the home position of each ghost's node, (ghosts,)
    node_bar_ptr: Any  #: CSR incidence of the bars on the nodes (ascending bar order), (n + 1,)
    node_bar: Any      #: (2 B,)
    node_bar_end: Any  #: which end of the bar the node is, (2 B,)
    node_bend_ptr: Any  #: CSR incidence of the triplets, (n + 1,)
    node_bend: Any     #: (3 Q,)
    node_bend_col: Any  #: the node's column in the triplet, (3 Q,)
    node_spring: Any   #: each node's support spring, -1 for none, (n,)
    bar_src: Any       #: where each bar's force is stored: a position, or -1 - k for extra bar k, (B,)
    bend_pos: Any      #: the position of each triplet's moment, (Q,)
    xb_bar: Any        #: the bars outside the chains (droppers, locators), (extra,)
    xb_pos_i: Any      #: the position of each extra bar's first node, (extra,)
    xb_pos_j: Any      #: and of its second node, (extra,)


@dataclass
class ChainLanes:
    """The lanes D[v, field, block] (the fields of :mod:`warpcat.kernels.chain`) as blocks of W
    positions, the same blocks shifted by one position left and right, and position by position."""

    D: Any
    Dm1: Any
    Dp1: Any
    S: Any


@dataclass
class ChainWork:
    """The chain layout's scratch per variant: the extra bars' forces [N] and this step's contacts."""

    xfb: Any   #: force of each extra bar on its first node [N], (V, extra) vec3
    c_na: Any  #: first contact-wire node under each head on each contact wire (p * W + w), -1 off it, (V, P W) int
    c_nb: Any  #: second node, (V, P W) int
    c_fa: Any  #: the contact force on the first node [N], (V, P W)
    c_fb: Any  #: the contact force on the second node [N], (V, P W)


class ChainStepper(Stepper):
    """The chain layout on a batch's arrays (CPU only): the CPU default for meshes of wire chains.

    ``options.chain_width``: nodes per block (0: :data:`DEFAULT_WIDTH`); ``options.chain_lag``:
    blocks by which pass 2 follows pass 1 (0: :data:`DEFAULT_LAG`). The line's arrays are copied
    into the lanes here. Memory: N_FIELDS x (positions, about the nodes) scalars per variant,
    0.73 MB for benchmark-55m in float32 (1.5 MB in float64), besides the batch's own arrays."""

    name = "chain"
    splits_variants = True

    @classmethod
    def unfit(cls, systems, device, options) -> Optional[str]:
        if not wp.get_device(device).is_cpu:
            return f'a CPU device, not {device} (GPUs: "gather" or "block")'
        mesh = systems[0].statics.mesh
        chains = getattr(mesh, "chains", None)  # None: a hand-made system (verification)
        if chains is None:
            return 'a mesh of wire chains (this system has none); use layout "variant"'
        try:
            line_layout(systems[0], cls.width(systems[0].case.scenario.precision, options))
        except ChainLayoutError as e:
            return f'a mesh of wire chains ({e}); use layout "variant"'
        return None

    @staticmethod
    def width(precision: str, options) -> int:
        return int(options.chain_width or DEFAULT_WIDTH[precision])

    def __init__(self, batch, options):
        super().__init__(batch, options)
        s0 = batch.systems[0]
        self.lag = max(1, int(options.chain_lag or DEFAULT_LAG[batch.precision]))
        W = self.W = self.width(batch.precision, options)
        self.k = make_chain_kernels(batch.precision, W)
        ct = self.layout = line_layout(s0, W)
        dev = batch.device
        self.ctopo = ChainTopology(**{f.name: wp.array(ct[f.name], dtype=int, device=dev)
                                      for f in fields(ChainTopology)})
        self.lanes = self._lanes(ct)
        V = len(batch.systems)
        PW = batch.n_panto * batch.n_wire  # the contacts: every head with every contact wire
        rows = lambda shape, dtype=None: own_cache_lines(shape, dtype or batch.scalar, dev)  # no false sharing
        self.work = ChainWork(xfb=rows((V, max(1, len(ct["xb_bar"]))), batch.vec3), c_na=rows((V, PW), int),
                              c_nb=rows((V, PW), int), c_fa=rows((V, PW)), c_fb=rows((V, PW)))

    def _lanes(self, ct: dict) -> ChainLanes:
        """The lanes, with a padding row (of every field) before and after the variants' rows, holding
        every variant's line at every position."""
        batch, W = self.batch, self.W
        n_pos = len(ct["pos_node"])
        V = len(batch.systems)
        line_of = batch.schedule.line_of.numpy()
        m = {f.name: getattr(batch.line, f.name).numpy()[line_of] for f in fields(batch.line)}
        it = np.dtype(batch.np_float).itemsize
        row = N_FIELDS * n_pos
        self._mem = wp.zeros((V + 2) * row, dtype=batch.scalar, device=batch.device)
        lanes = self._mem.numpy()[row:(V + 1) * row].reshape(V, N_FIELDS, n_pos)

        def put(field, values, index, fill):
            """Field ``field`` at every position from values (V, m) per element (fill where index < 0)."""
            lanes[:, field, :] = fill
            ok = index >= 0
            if values.shape[1]:
                lanes[:, field, ok] = values[:, index[ok]]

        lb, lq, pn = ct["lane_bar"], ct["lane_bend"], ct["pos_node"]
        sp = np.where(pn >= 0, ct["node_spring"][np.maximum(pn, 0)], -1)
        # padding bars: unit length along x, no tension or stiffness (a finite zero force)
        for c in range(3):
            put(F_DX + c, m["bar_dX"][..., c], lb, 1.0 if c == 0 else 0.0)
            put(F_A0 + c, m["bend_abc"][..., c], lq, 0.0)
            put(F_FS + c, m["f_static"][..., c], pn, 0.0)
            put(F_IM + c, m["inv_mass"][..., c], pn, 0.0)
        put(F_L, m["bar_L"], lb, 1.0)
        for fld, name in ((F_T0, "bar_T0"), (F_K, "bar_k"), (F_CT, "bar_ct"), (F_CA, "bar_ca")):
            put(fld, m[name], lb, 0.0)
        put(F_EIW, m["bend_EIw"], lq, 0.0)
        put(F_MASS, m["mass"], pn, 0.0)
        put(F_SK, m["spring_k"], sp, 0.0)
        put(F_SC, m["spring_c"], sp, 0.0)
        base = self._mem.ptr + row * it
        vecw, dev, n_blk = self.k.vecw, batch.device, n_pos // W
        return ChainLanes(
            D=wp.array(ptr=base, dtype=vecw, shape=(V, N_FIELDS, n_blk), device=dev),
            Dm1=wp.array(ptr=base - it, dtype=vecw, shape=(V, N_FIELDS, n_blk), device=dev),
            Dp1=wp.array(ptr=base + it, dtype=vecw, shape=(V, N_FIELDS, n_blk), device=dev),
            S=wp.array(ptr=base, dtype=batch.scalar, shape=(V, N_FIELDS, n_pos), device=dev),
        )

    def kernels(self) -> list:
        return [self.k.advance]

    def own_containers(self) -> tuple:
        return self.ctopo, self.lanes, self.work

    def launch_values(self, step0: int = 0, n_steps: int = 0, v0: int = 0) -> dict:
        return dict(super().launch_values(step0, n_steps, v0), lag=self.lag)

    def advance(self, step0: int, n_steps: int, v0: int = 0, count: Optional[int] = None) -> None:
        count = len(self.batch.systems) - v0 if count is None else count
        inputs = self.arguments(self.k.advance, step0, n_steps, v0)
        wp.launch(self.k.advance, dim=count, inputs=inputs, device=self.batch.device)
