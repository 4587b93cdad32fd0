"""The chain layout of the engine (CPU): one thread per variant, the wires computed W nodes at a time.

The variant-loop kernel (:mod:`warpcat.kernels.physics`) handles one bar, one bending triplet and one
node at a time through index arrays, on one SIMD lane. Here the structure of the mesh is used
instead (:func:`chain_topology` checks it and refuses a mesh without it):

- the wires are chains of nodes joined by consecutive wire bars (the k-th bar of a chain joins its
  nodes k -> k+1) and carry consecutive bending triplets (k-1, k, k+1);
- the other elements (droppers, locators) are few.

Layout. Every chain gets a region of "positions": a padding position, its nodes in order, padding up
to a multiple of W (16 in float32, 8 in float64: one AVX-512 register). One array per batch,
``D[v, field, block]``, holds every quantity of a variant at every position: the state u, vel twice
(the old and the new state of a step), the line's parameters of the bar and the bending triplet at
each position and of the node there, and the scratch of a step (:data:`N_FIELDS` fields). A block
is a Warp vector of length W, so ``wp.cw_mul``/``wp.cw_div`` on blocks compile to AVX-512 (or AVX2)
instructions; a position's neighbours are read through two more views of the same memory, shifted
by one position to the left (``Dm1``) and to the right (``Dp1``); ``S`` views it position by position.

Per step and variant (``advance``):

1. the bars outside the chains (droppers, locators) one by one with the shared ``bar_force``, with
   the droppers' slack bookkeeping; the pantographs and their contact (shared ``contact_locate`` and
   ``pantograph_advance``);
2. per chain, block by block: pass 1 computes the force of the bar (k -> k+1) and the bending moment
   at every position of block B and stores them; pass 2, ``lag`` blocks behind, sums the force on every
   node of its block and updates it into the other buffer (so its data are still in the L1 cache);
3. "special" nodes are then recomputed one by one from the stored bar forces and moments through
   incidence lists (in the order of the variant-loop kernel), overwriting what pass 2 wrote: the first
   two and the last two nodes of every chain, nodes in more than one chain (a stitch wire's clamps on
   the messenger; their other occurrences are "ghost" positions, which take the node's new state),
   nodes with more than one bar from outside their chain, nodes in no chain (locator pins), and the
   current contact nodes of every pantograph;
4. runaway check (the lowest bad node), records, as in the variant-loop kernel.

Every node's force is summed in the order of the variant-loop kernel (static loads minus damping,
bars by ascending index, bending triplets by ascending index, support spring, contact of pantograph
0, 1, ...) with the same operations per component, and the block version of ``bar_force``
(``bar_lanes``) repeats its operations lane by lane: the results agree with the variant-loop kernel
bit for bit, in float32 and float64 (tests/test_chain_kernel.py). The one liberty is in pass 2: it
adds the extra-bar force and the spring force also where they are zero, and it leaves out the x
component of the bending (0 by construction); both can change the sign of a zero, no value.
"""
import functools
from types import SimpleNamespace

import numpy as np
import warp as wp

from warpcat.kernels.physics import make_funcs


class ChainLayoutError(ValueError):
    """The mesh does not have the structure the chain layout needs (see :func:`chain_topology`)."""


BIG_NODE = 2 ** 31 - 1
#: block width W (nodes per Warp vector) by precision: one AVX-512 register
DEFAULT_WIDTH = {"float32": 16, "float64": 8}
#: blocks by which pass 2 follows pass 1 (best on an AMD EPYC Zen 5 core: benchmarks/cpu_chain_ab.py --configs)
DEFAULT_LAG = {"float32": 1, "float64": 2}
KIND_PAD, KIND_PLAIN, KIND_SPECIAL, KIND_GHOST = 0, 1, 2, 3


def _csr(n_nodes: int, nodes: np.ndarray, elems: np.ndarray, cols: np.ndarray):
    """Incidence lists (ptr, element, column) per node, every node's entries in ascending element order."""
    order = np.lexsort((cols, elems, nodes))
    ptr = np.zeros(n_nodes + 1, np.int64)
    np.add.at(ptr, nodes + 1, 1)
    return np.cumsum(ptr), elems[order], cols[order]


def chain_topology(topo: dict, chains, n_nodes: int, width: int) -> dict:
    """Integer arrays of the chain layout from a system's topology and its mesh's chains.

    topo: ``System.topo``; chains: ``statics.mesh.chains`` (node indices of every wire in order).
    Raises ChainLayoutError unless:

    - every chain has >= 2 distinct nodes; its bars are consecutive bar indices, the k-th joining
      chain nodes k -> k+1 in that orientation, none tension-only (droppers) or in another chain;
    - a chain has bending triplets on all of its interior nodes, as consecutive indices
      (c[k-1], c[k], c[k+1]), or none; every triplet lies along a chain;
    - a node has at most one support spring.

    A node may be in several chains (a stitch wire's end nodes are messenger nodes) and in none
    (locator pins); such nodes are "special" (recomputed one by one, see the module doc). Returns the
    kernel's arrays (:data:`KERNEL_TOPO`) and ``lane_bar``/``lane_bend``: the bar and the triplet
    computed at each position (-1: none), from which :class:`ChainStepper` lays out the line.
    """
    W = int(width)
    bi = np.asarray(topo["bar_i"], np.int64)
    bj = np.asarray(topo["bar_j"], np.int64)
    tonly = np.asarray(topo["bar_tonly"], np.int64)
    qi, qj, qk = (np.asarray(topo[k], np.int64) for k in ("bend_i", "bend_j", "bend_k"))
    n_bars, n_bend = len(bi), len(qi)
    bar_dropper = np.asarray(topo["bar_dropper"], np.int64)
    spring_node = np.asarray(topo["spring_node"], np.int64)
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


# Fields of the lane array D[v, field, block] (one variant's row of every quantity at every position).
# State: two buffers of (ux, uy, uz, vx, vy, vz); then the model; then the scratch of a step.
F_U, F_V = 0, 3                      # + 6 * buffer, + component
F_DX, F_L, F_T0, F_K, F_CT, F_CA = 12, 15, 16, 17, 18, 19     # the bar k -> k+1 at each position
F_A0, F_A1, F_A2, F_EIW = 20, 21, 22, 23                      # the triplet centered at each position
F_FS, F_MASS, F_IM, F_SK, F_SC = 24, 27, 28, 31, 32           # the node at each position
F_FB, F_MY, F_MZ, F_X = 33, 36, 37, 38                        # bar force, moment, extra-bar force
N_FIELDS = 41


@functools.lru_cache(maxsize=None)
def make_chain_kernels(precision: str = "float32", width: int = 0):
    """The chain-layout kernel for state of ``precision`` and blocks of ``width`` nodes (0: the default
    of the precision, :data:`DEFAULT_WIDTH`); compiled once. Returns a namespace with ``advance``,
    ``scalar``, ``vec3``, ``vecw`` (the block vector type) and ``width``.

    The pantographs use ``make_funcs(precision).contact_locate`` and ``pantograph_advance`` (the two
    halves of ``pantograph_contact``) with the contact wire's displacement read from the lanes."""
    fn = make_funcs(precision)
    scalar, vec3, bar_force = fn.scalar, fn.vec3, fn.bar_force
    record_pantographs, dropper_slack = fn.record_pantographs, fn.dropper_slack
    W = int(width) or DEFAULT_WIDTH[precision]
    vecw = wp.types.vector(W, scalar)
    Dq = wp.array3d(dtype=vecw)      # D[v, field, block]: W positions
    Ds = wp.array3d(dtype=scalar)    # the same memory, D[v, field, position]

    @wp.func
    def vsqrt(x: vecw):
        r = vecw()
        for k in range(W):
            r[k] = wp.sqrt(x[k])
        return r

    @wp.func
    def bar_lanes(dXx: vecw, dXy: vecw, dXz: vecw, dux: vecw, duy: vecw, duz: vecw, dvx: vecw, dvy: vecw, dvz: vecw,
                  L: vecw, T0: vecw, k: vecw, ct: vecw, ca: vecw):
        """``bar_force`` of W wire bars (not tension-only), per component with the same operations in the
        same order: bit-identical to ``make_funcs(precision).bar_force`` lane by lane."""
        dd = wp.cw_mul(dXx, dux) + wp.cw_mul(dXy, duy) + wp.cw_mul(dXz, duz)
        uu = wp.cw_mul(dux, dux) + wp.cw_mul(duy, duy) + wp.cw_mul(duz, duz)
        sx = dXx + dux
        sy = dXy + duy
        sz = dXz + duz
        dl = wp.cw_div(scalar(2.0) * dd + uu, vsqrt(wp.cw_mul(sx, sx) + wp.cw_mul(sy, sy) + wp.cw_mul(sz, sz)) + L)
        l = L + dl
        T = T0 + wp.cw_mul(k, dl)
        il = wp.cw_div(vecw(scalar(1.0)), l)
        iL = wp.cw_div(vecw(scalar(1.0)), L)
        ex = wp.cw_mul(dXx, iL)
        ey = wp.cw_mul(dXy, iL)
        ez = wp.cw_mul(dXz, iL)
        c1 = wp.cw_mul(T - T0, il)
        q = wp.cw_mul(wp.cw_mul(dl, il), iL)
        fx = wp.cw_mul(c1, sx) + wp.cw_mul(T0, wp.cw_mul(dux, il) - wp.cw_mul(dXx, q))
        fy = wp.cw_mul(c1, sy) + wp.cw_mul(T0, wp.cw_mul(duy, il) - wp.cw_mul(dXy, q))
        fz = wp.cw_mul(c1, sz) + wp.cw_mul(T0, wp.cw_mul(duz, il) - wp.cw_mul(dXz, q))
        dva = wp.cw_mul(dvx, ex) + wp.cw_mul(dvy, ey) + wp.cw_mul(dvz, ez)
        fx = fx + wp.cw_mul(ct, dvx - wp.cw_mul(dva, ex)) + wp.cw_mul(wp.cw_mul(ca, dva), ex)
        fy = fy + wp.cw_mul(ct, dvy - wp.cw_mul(dva, ey)) + wp.cw_mul(wp.cw_mul(ca, dva), ey)
        fz = fz + wp.cw_mul(ct, dvz - wp.cw_mul(dva, ez)) + wp.cw_mul(wp.cw_mul(ca, dva), ez)
        return fx, fy, fz

    @wp.func
    def get3(D: Ds, v: int, f: int, p: int):
        return vec3(D[v, f, p], D[v, f + 1, p], D[v, f + 2, p])

    @wp.func
    def set3(D: Ds, v: int, f: int, p: int, x: vec3):
        D[v, f, p] = x[0]
        D[v, f + 1, p] = x[1]
        D[v, f + 2, p] = x[2]

    @wp.func
    def lanes_ok(r2: vecw):
        """1 if every lane's |u|^2 <= 100 (10 m), 0 if one is above or not finite."""
        ok = int(1)
        for k in range(W):
            if not (r2[k] <= scalar(100.0)):
                ok = 0
        return ok

    @wp.func
    def is_contact_node(v: int, n: int, n_panto: int, c_na: wp.array2d(dtype=int), c_nb: wp.array2d(dtype=int)):
        out = int(0)
        for p in range(n_panto):
            if c_na[v, p] == n or c_nb[v, p] == n:
                out = 1
        return out

    @wp.func
    def special_node(
        v: int, lv: int, n: int, fu: int, fud: int, dt: scalar, al: scalar, bad: int, S: Ds, xfb: wp.array2d(dtype=vec3),
        node_pos: wp.array(dtype=int), node_bar_ptr: wp.array(dtype=int), node_bar: wp.array(dtype=int),
        node_bar_end: wp.array(dtype=int), bar_src: wp.array(dtype=int), node_bend_ptr: wp.array(dtype=int),
        node_bend: wp.array(dtype=int), node_bend_col: wp.array(dtype=int), bend_pos: wp.array(dtype=int),
        bend_abc: wp.array2d(dtype=vec3), node_spring: wp.array(dtype=int), spring_k: wp.array2d(dtype=scalar),
        spring_c: wp.array2d(dtype=scalar), f_static: wp.array2d(dtype=vec3), mass: wp.array2d(dtype=scalar),
        inv_mass: wp.array2d(dtype=vec3), n_panto: int, c_na: wp.array2d(dtype=int), c_nb: wp.array2d(dtype=int),
        c_xi: wp.array2d(dtype=scalar), c_f: wp.array2d(dtype=scalar),
    ):
        """Force on node n from the stored bar forces and moments, in the variant-loop order, and its
        update from the buffer at field fu into the one at fud; returns the lowest bad node so far.
        lv: the variant's line (the row of the line arrays, Batch.model["line_of"])."""
        zero = scalar(0.0)
        one = scalar(1.0)
        p = node_pos[n]
        un = get3(S, v, fu, p)
        vn = get3(S, v, fu + 3, p)
        f = f_static[lv, n] - al * mass[lv, n] * vn
        for q in range(node_bar_ptr[n], node_bar_ptr[n + 1]):
            s = bar_src[node_bar[q]]
            fb = vec3(zero, zero, zero)
            if s >= 0:
                fb = get3(S, v, F_FB, s)
            else:
                fb = xfb[v, -1 - s]
            if node_bar_end[q] == 0:
                f = f + fb
            else:
                f = f - fb
        for q in range(node_bend_ptr[n], node_bend_ptr[n + 1]):
            e = node_bend[q]
            a = bend_abc[lv, e]
            ps = bend_pos[e]
            m = vec3(zero, S[v, F_MY, ps], S[v, F_MZ, ps])
            f = f - a[node_bend_col[q]] * m
        s = node_spring[n]
        if s >= 0:
            fz = -spring_k[lv, s] * un[2] - spring_c[lv, s] * vn[2]
            f = f + vec3(zero, zero, fz)
        for pp in range(n_panto):
            if c_na[v, pp] == n:
                f = f + vec3(zero, zero, (one - c_xi[v, pp]) * c_f[v, pp])
            if c_nb[v, pp] == n:
                f = f + vec3(zero, zero, c_xi[v, pp] * c_f[v, pp])
        v_new = vn + dt * wp.cw_mul(inv_mass[lv, n], f)
        u_new = un + dt * v_new
        set3(S, v, fud + 3, p, v_new)
        set3(S, v, fud, p, u_new)
        out = bad
        if not (wp.dot(u_new, u_new) <= scalar(100.0)):
            out = wp.min(bad, n)
        return out

    contact_locate, pantograph_advance = fn.contact_locate, fn.pantograph_advance

    @wp.func
    def pantograph(
        v: int, p: int, t: scalar, dt: scalar, n_stage: int, fuz: int, S: Ds, node_pos: wp.array(dtype=int),
        cw_node: wp.array(dtype=int), cw_x: wp.array2d(dtype=scalar), cw_z: wp.array2d(dtype=scalar),
        line_x0: wp.array(dtype=scalar), line_x1: wp.array(dtype=scalar), speed: wp.array(dtype=scalar),
        spacing: wp.array(dtype=scalar), kc: wp.array(dtype=scalar), head_z0: wp.array(dtype=scalar),
        p_mass: wp.array2d(dtype=scalar), p_k: wp.array2d(dtype=scalar), p_c: wp.array2d(dtype=scalar),
        p_mu: wp.array2d(dtype=scalar), p_vreg: wp.array(dtype=scalar), p_uplift: wp.array(dtype=scalar),
        py: wp.array3d(dtype=scalar), pv: wp.array3d(dtype=scalar), p_elem: wp.array2d(dtype=int),
    ):
        """``pantograph_contact`` with the contact wire's displacement read from the lanes."""
        fc = scalar(0.0)
        na = int(-1)
        nb = int(-1)
        e, xi = contact_locate(v, p, t, cw_x, line_x0, line_x1, speed, spacing, p_elem)
        if e >= 0:
            na = cw_node[e]
            nb = cw_node[e + 1]
            fc = pantograph_advance(v, p, e, xi, S[v, fuz, node_pos[na]], S[v, fuz, node_pos[nb]], dt, n_stage,
                                    cw_z, kc, head_z0, p_mass, p_k, p_c, p_mu, p_vreg, p_uplift, py, pv)
        return fc, na, nb, xi

    @wp.kernel(enable_backward=False, module="unique")
    def advance(
        # Model (topology, shared by the batch):
        bar_i: wp.array(dtype=int), bar_j: wp.array(dtype=int), bar_tonly: wp.array(dtype=int),
        bar_dropper: wp.array(dtype=int), cw_node: wp.array(dtype=int), support_node: wp.array(dtype=int),
        # Chain layout (chain_topology):
        reg_blk0: wp.array(dtype=int), reg_blk1: wp.array(dtype=int), reg_bend: wp.array(dtype=int),
        node_pos: wp.array(dtype=int), pos_node: wp.array(dtype=int), pos_kind: wp.array(dtype=int),
        spec_node: wp.array(dtype=int), ghost_pos: wp.array(dtype=int), ghost_home: wp.array(dtype=int),
        node_bar_ptr: wp.array(dtype=int), node_bar: wp.array(dtype=int), node_bar_end: wp.array(dtype=int),
        node_bend_ptr: wp.array(dtype=int), node_bend: wp.array(dtype=int), node_bend_col: wp.array(dtype=int),
        node_spring: wp.array(dtype=int), bar_src: wp.array(dtype=int), bend_pos: wp.array(dtype=int),
        xb_bar: wp.array(dtype=int), xb_pos_i: wp.array(dtype=int), xb_pos_j: wp.array(dtype=int),
        # Model (per variant, as in Batch.model):
        bar_dX: wp.array2d(dtype=vec3), bar_L: wp.array2d(dtype=scalar), bar_T0: wp.array2d(dtype=scalar),
        bar_k: wp.array2d(dtype=scalar), bar_ct: wp.array2d(dtype=scalar), bar_ca: wp.array2d(dtype=scalar),
        bend_abc: wp.array2d(dtype=vec3), spring_k: wp.array2d(dtype=scalar), spring_c: wp.array2d(dtype=scalar),
        inv_mass: wp.array2d(dtype=vec3), mass: wp.array2d(dtype=scalar), f_static: wp.array2d(dtype=vec3),
        cw_x: wp.array2d(dtype=scalar), cw_z: wp.array2d(dtype=scalar),
        alpha: wp.array(dtype=scalar), beta: wp.array(dtype=scalar), dt_arr: wp.array(dtype=scalar),
        speed: wp.array(dtype=scalar), spacing: wp.array(dtype=scalar), kc: wp.array(dtype=scalar),
        head_z0: wp.array(dtype=scalar), line_x0: wp.array(dtype=scalar), line_x1: wp.array(dtype=scalar),
        p_mass: wp.array2d(dtype=scalar), p_k: wp.array2d(dtype=scalar), p_c: wp.array2d(dtype=scalar),
        p_mu: wp.array2d(dtype=scalar), p_vreg: wp.array(dtype=scalar), p_uplift: wp.array(dtype=scalar),
        n_panto: int, n_stage: int, step0: int, n_steps: int, steps_per_sample: int, v0: int, lag: int,
        line_of: wp.array(dtype=int), end_step: wp.array(dtype=int),
        # Data in/out (state, as in Batch.state; u and vel are read at the start and written at the end):
        u: wp.array2d(dtype=vec3), vel: wp.array2d(dtype=vec3),
        py: wp.array3d(dtype=scalar), pv: wp.array3d(dtype=scalar), p_elem: wp.array2d(dtype=int),
        acc_f: wp.array2d(dtype=scalar), acc_loss: wp.array2d(dtype=scalar),
        slack_prev: wp.array2d(dtype=int), status: wp.array(dtype=int), fail_step: wp.array(dtype=int),
        fail_node: wp.array(dtype=int),
        # The lanes (state buffers, model, scratch) as blocks, blocks shifted by -1 and +1 position, positions:
        D: Dq, Dm1: Dq, Dp1: Dq, S: Ds,
        xfb: wp.array2d(dtype=vec3), c_na: wp.array2d(dtype=int), c_nb: wp.array2d(dtype=int),
        c_xi: wp.array2d(dtype=scalar), c_f: wp.array2d(dtype=scalar),
        # Data out (records, per sample):
        rec_force: wp.array3d(dtype=scalar), rec_loss: wp.array3d(dtype=scalar),
        rec_head_z: wp.array3d(dtype=scalar), rec_stage: wp.array4d(dtype=scalar),
        rec_uplift: wp.array3d(dtype=scalar), rec_slack: wp.array2d(dtype=int),
        slack_time: wp.array2d(dtype=scalar), slack_events: wp.array2d(dtype=int),
    ):
        v = wp.tid() + v0
        if status[v] != 0:
            return
        lv = line_of[v]  # the variant's line: the row of its line arrays (Batch.model)
        dt = dt_arr[v]
        al = alpha[v]
        bv = beta[v]
        zero = scalar(0.0)
        one = scalar(1.0)
        n_nodes = u.shape[1]
        n_reg = reg_blk0.shape[0]
        # --- the state into buffer 0 (padding positions to zero)
        for p in range(pos_node.shape[0]):
            n = pos_node[p]
            uu = vec3(zero, zero, zero)
            vv = vec3(zero, zero, zero)
            if n >= 0:
                uu = u[v, n]
                vv = vel[v, n]
            set3(S, v, F_U, p, uu)
            set3(S, v, F_V, p, vv)
        cur = int(0)
        for step in range(step0, wp.min(step0 + n_steps, end_step[v])):  # a variant stops at its own end
            fu = F_U + 6 * cur        # old state: u at fu, vel at fu + 3
            fud = F_U + 6 * (1 - cur)  # new state
            t = scalar(step) * dt
            # --- bars outside the chains (droppers, locators); a dropper is slack when its force is 0
            n_slack = int(0)
            for e in range(xb_bar.shape[0]):
                b = xb_bar[e]
                pi = xb_pos_i[e]
                pj = xb_pos_j[e]
                fb, T = bar_force(bar_dX[lv, b], get3(S, v, fu, pj) - get3(S, v, fu, pi),
                                  get3(S, v, fu + 3, pj) - get3(S, v, fu + 3, pi), bar_L[lv, b], bar_T0[lv, b],
                                  bar_k[lv, b], bar_ct[lv, b], bar_ca[lv, b], bar_tonly[b])
                xfb[v, e] = fb
                set3(S, v, F_X, pi, fb)
                set3(S, v, F_X, pj, -fb)
                d = bar_dropper[b]
                if d >= 0:
                    n_slack += dropper_slack(v, d, T, dt, slack_prev, slack_time, slack_events)
            # --- pantographs and penalty contact (from u_n)
            for p in range(n_panto):
                fc, na, nb, xi = pantograph(v, p, t, dt, n_stage, fu + 2, S, node_pos, cw_node, cw_x, cw_z,
                                            line_x0, line_x1, speed, spacing, kc, head_z0, p_mass, p_k, p_c, p_mu,
                                            p_vreg, p_uplift, py, pv, p_elem)
                c_na[v, p] = na
                c_nb[v, p] = nb
                c_xi[v, p] = xi
                c_f[v, p] = fc
                acc_f[v, p] = acc_f[v, p] + fc
                if fc <= zero:
                    acc_loss[v, p] = acc_loss[v, p] + one
            # --- per chain block by block: pass 1 (bar forces and bending moments at block B) and, `lag`
            # blocks behind it, pass 2 (forces and update of block B - lag into the new buffer), so that
            # pass 2 finds its data in the L1 cache
            bad = int(BIG_NODE)
            for c in range(n_reg):
                has_bend = reg_bend[c]
                b0 = reg_blk0[c]
                b1 = reg_blk1[c]
                for B in range(b0, b1 + lag):
                    if B < b1:
                        ux0 = D[v, fu, B]
                        uy0 = D[v, fu + 1, B]
                        uz0 = D[v, fu + 2, B]
                        vx0 = D[v, fu + 3, B]
                        vy0 = D[v, fu + 4, B]
                        vz0 = D[v, fu + 5, B]
                        uy1 = Dp1[v, fu + 1, B]
                        uz1 = Dp1[v, fu + 2, B]
                        vy1 = Dp1[v, fu + 4, B]
                        vz1 = Dp1[v, fu + 5, B]
                        fx, fy, fz = bar_lanes(D[v, F_DX, B], D[v, F_DX + 1, B], D[v, F_DX + 2, B],
                                               Dp1[v, fu, B] - ux0, uy1 - uy0, uz1 - uz0,
                                               Dp1[v, fu + 3, B] - vx0, vy1 - vy0, vz1 - vz0,
                                               D[v, F_L, B], D[v, F_T0, B], D[v, F_K, B], D[v, F_CT, B], D[v, F_CA, B])
                        D[v, F_FB, B] = fx
                        D[v, F_FB + 1, B] = fy
                        D[v, F_FB + 2, B] = fz
                        if has_bend != 0:
                            a0 = D[v, F_A0, B]
                            a1 = D[v, F_A1, B]
                            a2 = D[v, F_A2, B]
                            ky = (wp.cw_mul(a0, Dm1[v, fu + 1, B] + bv * Dm1[v, fu + 4, B]) + wp.cw_mul(a1, uy0 + bv * vy0)
                                  + wp.cw_mul(a2, uy1 + bv * vy1))
                            kz = (wp.cw_mul(a0, Dm1[v, fu + 2, B] + bv * Dm1[v, fu + 5, B]) + wp.cw_mul(a1, uz0 + bv * vz0)
                                  + wp.cw_mul(a2, uz1 + bv * vz1))
                            eiw = D[v, F_EIW, B]
                            D[v, F_MY, B] = wp.cw_mul(eiw, ky)
                            D[v, F_MZ, B] = wp.cw_mul(eiw, kz)
                    Bq = B - lag
                    if Bq >= b0:
                        ux0 = D[v, fu, Bq]
                        uy0 = D[v, fu + 1, Bq]
                        uz0 = D[v, fu + 2, Bq]
                        vx0 = D[v, fu + 3, Bq]
                        vy0 = D[v, fu + 4, Bq]
                        vz0 = D[v, fu + 5, Bq]
                        am = al * D[v, F_MASS, Bq]
                        fx = D[v, F_FS, Bq] - wp.cw_mul(am, vx0)
                        fy = D[v, F_FS + 1, Bq] - wp.cw_mul(am, vy0)
                        fz = D[v, F_FS + 2, Bq] - wp.cw_mul(am, vz0)
                        fx = fx - Dm1[v, F_FB, Bq]
                        fy = fy - Dm1[v, F_FB + 1, Bq]
                        fz = fz - Dm1[v, F_FB + 2, Bq]
                        fx = fx + D[v, F_FB, Bq]
                        fy = fy + D[v, F_FB + 1, Bq]
                        fz = fz + D[v, F_FB + 2, Bq]
                        fx = fx + D[v, F_X, Bq]
                        fy = fy + D[v, F_X + 1, Bq]
                        fz = fz + D[v, F_X + 2, Bq]
                        if has_bend != 0:
                            a2m = Dm1[v, F_A2, Bq]
                            a1 = D[v, F_A1, Bq]
                            a0p = Dp1[v, F_A0, Bq]
                            fy = fy - wp.cw_mul(a2m, Dm1[v, F_MY, Bq])
                            fz = fz - wp.cw_mul(a2m, Dm1[v, F_MZ, Bq])
                            fy = fy - wp.cw_mul(a1, D[v, F_MY, Bq])
                            fz = fz - wp.cw_mul(a1, D[v, F_MZ, Bq])
                            fy = fy - wp.cw_mul(a0p, Dp1[v, F_MY, Bq])
                            fz = fz - wp.cw_mul(a0p, Dp1[v, F_MZ, Bq])
                        fz = fz + (wp.cw_mul(-D[v, F_SK, Bq], uz0) - wp.cw_mul(D[v, F_SC, Bq], vz0))
                        vxn = vx0 + dt * wp.cw_mul(D[v, F_IM, Bq], fx)
                        vyn = vy0 + dt * wp.cw_mul(D[v, F_IM + 1, Bq], fy)
                        vzn = vz0 + dt * wp.cw_mul(D[v, F_IM + 2, Bq], fz)
                        uxn = ux0 + dt * vxn
                        uyn = uy0 + dt * vyn
                        uzn = uz0 + dt * vzn
                        D[v, fud, Bq] = uxn
                        D[v, fud + 1, Bq] = uyn
                        D[v, fud + 2, Bq] = uzn
                        D[v, fud + 3, Bq] = vxn
                        D[v, fud + 4, Bq] = vyn
                        D[v, fud + 5, Bq] = vzn
                        r2 = wp.cw_mul(uxn, uxn) + wp.cw_mul(uyn, uyn) + wp.cw_mul(uzn, uzn)
                        if lanes_ok(r2) == 0:
                            for k in range(W):
                                pk = Bq * W + k
                                if pos_kind[pk] == KIND_PLAIN and not (r2[k] <= scalar(100.0)):
                                    if is_contact_node(v, pos_node[pk], n_panto, c_na, c_nb) == 0:
                                        bad = wp.min(bad, pos_node[pk])
            # --- special nodes and the contact nodes, one by one
            for k in range(spec_node.shape[0]):
                bad = special_node(v, lv, spec_node[k], fu, fud, dt, al, bad, S, xfb, node_pos, node_bar_ptr, node_bar,
                                   node_bar_end, bar_src, node_bend_ptr, node_bend, node_bend_col, bend_pos, bend_abc,
                                   node_spring, spring_k, spring_c, f_static, mass, inv_mass, n_panto, c_na, c_nb,
                                   c_xi, c_f)
            for p in range(n_panto):
                if c_na[v, p] >= 0:
                    bad = special_node(v, lv, c_na[v, p], fu, fud, dt, al, bad, S, xfb, node_pos, node_bar_ptr, node_bar,
                                       node_bar_end, bar_src, node_bend_ptr, node_bend, node_bend_col, bend_pos,
                                       bend_abc, node_spring, spring_k, spring_c, f_static, mass, inv_mass, n_panto,
                                       c_na, c_nb, c_xi, c_f)
                    bad = special_node(v, lv, c_nb[v, p], fu, fud, dt, al, bad, S, xfb, node_pos, node_bar_ptr, node_bar,
                                       node_bar_end, bar_src, node_bend_ptr, node_bend, node_bend_col, bend_pos,
                                       bend_abc, node_spring, spring_k, spring_c, f_static, mass, inv_mass, n_panto,
                                       c_na, c_nb, c_xi, c_f)
            # --- ghost positions (a node's other chains) take the node's new state
            for g in range(ghost_pos.shape[0]):
                set3(S, v, fud, ghost_pos[g], get3(S, v, fud, ghost_home[g]))
                set3(S, v, fud + 3, ghost_pos[g], get3(S, v, fud + 3, ghost_home[g]))
            cur = 1 - cur
            # a displacement above 10 m or not finite stops the variant, the lowest such node is the place
            if bad < BIG_NODE:
                status[v] = 1
                fail_step[v] = step
                fail_node[v] = bad
                break
            # --- record one sample every steps_per_sample steps (as the variant-loop kernel)
            if (step + 1) % steps_per_sample == 0:
                smp = (step + 1) // steps_per_sample - 1
                if smp < rec_force.shape[2]:
                    ok = record_pantographs(v, smp, steps_per_sample, n_panto, n_stage, head_z0, acc_f, acc_loss,
                                            py, rec_force, rec_loss, rec_head_z, rec_stage, fail_node)
                    for s in range(support_node.shape[0]):
                        rec_uplift[v, s, smp] = S[v, fud + 2, node_pos[support_node[s]]]
                    rec_slack[v, smp] = n_slack
                    if ok == 0:
                        status[v] = 1
                        fail_step[v] = step
                        break
        # --- the state back into Batch.state
        fu = F_U + 6 * cur
        for n in range(n_nodes):
            p = node_pos[n]
            u[v, n] = get3(S, v, fu, p)
            vel[v, n] = get3(S, v, fu + 3, p)

    return SimpleNamespace(advance=advance, scalar=scalar, vec3=vec3, vecw=vecw, width=W)


#: the model arrays that Batch stores once per line (indexed by Batch.model["line_of"][v])
LINE_ARRAYS = ("bar_dX", "bar_L", "bar_T0", "bar_k", "bar_ct", "bar_ca", "bend_abc", "bend_EIw", "spring_k",
               "spring_c", "inv_mass", "mass", "f_static")

#: chain_topology's arrays in the order of the kernel's "chain layout" parameters
KERNEL_TOPO = ("reg_blk0", "reg_blk1", "reg_bend", "node_pos", "pos_node", "pos_kind", "spec_node", "ghost_pos",
               "ghost_home", "node_bar_ptr", "node_bar", "node_bar_end", "node_bend_ptr", "node_bend",
               "node_bend_col", "node_spring", "bar_src", "bend_pos", "xb_bar", "xb_pos_i", "xb_pos_j")


class ChainStepper:
    """The chain layout on the arrays of a :class:`warpcat.engine.Batch` (its ``topo``, ``model``,
    ``state`` and ``records``), CPU only.

    ``ChainStepper(batch).advance(step0, n_steps, v0, count)`` does what ``Batch.advance`` does with the
    variant-loop kernel, with the same results: it reads ``state["u"]``/``state["vel"]`` at the start
    of every launch and writes them back at its end, so it can take over from (or hand over to) the
    variant-loop kernel between launches. Raises ChainLayoutError for a mesh without the chain
    structure and ValueError for a non-CPU device.

    width: nodes per block (0: :data:`DEFAULT_WIDTH`); lag: blocks by which pass 2 follows pass 1
    (0: :data:`DEFAULT_LAG`). The line's parameters
    are copied into the lanes here, from ``batch.model``: change them there before, not after.
    Memory: N_FIELDS x (positions, about the nodes) scalars per variant, 0.73 MB for benchmark-55m
    in float32 (1.5 MB in float64), besides the Batch's own arrays."""

    def __init__(self, batch, width: int = 0, lag: int = 0):
        if not wp.get_device(batch.device).is_cpu:
            raise ValueError(f"the chain layout runs on the CPU, not on {batch.device}")
        self.batch = batch
        s0 = batch.systems[0]
        precision = s0.case.scenario.precision
        self.lag = max(1, int(lag or DEFAULT_LAG[precision]))
        self.k = make_chain_kernels(precision, width)
        W = self.W = self.k.width
        n_nodes = s0.statics.mesh.n_nodes
        ct = self.layout = chain_topology(s0.topo, s0.statics.mesh.chains, n_nodes, W)
        dev = batch.device
        self.ctopo = {k: wp.array(ct[k], dtype=int, device=dev) for k in KERNEL_TOPO}
        f = np.float32 if precision == "float32" else np.float64
        n_pos = len(ct["pos_node"])
        n_blk = n_pos // W
        V, P = len(batch.systems), batch.n_panto
        # the line arrays are stored once per distinct line (Batch.model["line_of"]: each variant's row)
        self.line_of = batch.model["line_of"]
        line_of = self.line_of.numpy()
        m = {k: batch.model[k].numpy()[line_of] for k in LINE_ARRAYS}
        # the lanes, with a padding row (of every field) before and after
        it = np.dtype(f).itemsize
        row = N_FIELDS * n_pos
        self._mem = wp.zeros((V + 2) * row, dtype=self.k.scalar, device=dev)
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
        for field, name in ((F_T0, "bar_T0"), (F_K, "bar_k"), (F_CT, "bar_ct"), (F_CA, "bar_ca")):
            put(field, m[name], lb, 0.0)
        put(F_EIW, m["bend_EIw"], lq, 0.0)
        put(F_MASS, m["mass"], pn, 0.0)
        put(F_SK, m["spring_k"], sp, 0.0)
        put(F_SC, m["spring_c"], sp, 0.0)
        base = self._mem.ptr + row * it
        vecw = self.k.vecw
        self.lanes = dict(
            D=wp.array(ptr=base, dtype=vecw, shape=(V, N_FIELDS, n_blk), device=dev),
            Dm1=wp.array(ptr=base - it, dtype=vecw, shape=(V, N_FIELDS, n_blk), device=dev),
            Dp1=wp.array(ptr=base + it, dtype=vecw, shape=(V, N_FIELDS, n_blk), device=dev),
            S=wp.array(ptr=base, dtype=self.k.scalar, shape=(V, N_FIELDS, n_pos), device=dev),
        )
        from warpcat.engine import own_cache_lines  # each variant's scratch in its own cache lines

        rows = lambda shape, dtype=None: own_cache_lines(shape, dtype or batch.scalar, dev)
        self.work = dict(xfb=rows((V, max(1, len(ct["xb_bar"]))), batch.vec3), c_na=rows((V, P), int),
                         c_nb=rows((V, P), int), c_xi=rows((V, P)), c_f=rows((V, P)))

    def inputs(self, step0: int, n_steps: int, v0: int = 0) -> list:
        b = self.batch
        t, m, s, r, ct, ln, w = b.topo, b.model, b.state, b.records, self.ctopo, self.lanes, self.work
        return [
            t["bar_i"], t["bar_j"], t["bar_tonly"], t["bar_dropper"], t["cw_node"], t["support_node"],
            *(ct[k] for k in KERNEL_TOPO),
            m["bar_dX"], m["bar_L"], m["bar_T0"], m["bar_k"], m["bar_ct"], m["bar_ca"], m["bend_abc"],
            m["spring_k"], m["spring_c"], m["inv_mass"], m["mass"], m["f_static"],
            m["cw_x"], m["cw_z"], m["alpha"], m["beta"], m["dt"], m["speed"], m["spacing"], m["kc"],
            m["head_z0"], m["line_x0"], m["line_x1"], m["p_mass"], m["p_k"], m["p_c"], m["p_mu"],
            m["p_vreg"], m["p_uplift"],
            b.n_panto, b.n_stage, int(step0), int(n_steps), b.steps_per_sample, int(v0), self.lag, self.line_of,
            b.model["end_step"],
            s["u"], s["vel"], s["py"], s["pv"], s["p_elem"], s["acc_f"], s["acc_loss"],
            s["slack_prev"], s["status"], s["fail_step"], s["fail_node"],
            ln["D"], ln["Dm1"], ln["Dp1"], ln["S"],
            w["xfb"], w["c_na"], w["c_nb"], w["c_xi"], w["c_f"],
            r["rec_force"], r["rec_loss"], r["rec_head_z"], r["rec_stage"], r["rec_uplift"], r["rec_slack"],
            r["slack_time"], r["slack_events"],
        ]

    def advance(self, step0: int, n_steps: int, v0: int = 0, count=None):
        """Advance variants v0 .. v0+count-1 (default: all) by ``n_steps`` steps from step ``step0``."""
        count = len(self.batch.systems) - v0 if count is None else count
        wp.launch(self.k.advance, dim=count, inputs=self.inputs(step0, n_steps, v0), device=self.batch.device)
