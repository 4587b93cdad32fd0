"""The block layout's element-once scheme: each bar and bending triplet computed once per step.

The node scheme of :mod:`warpcat.kernels.block` lets every node compute the bars and bending
triplets it touches, so each bar is computed twice per step and each triplet three times. Here one
thread block still holds one variant's state in shared memory for a chunk of steps, but a step has
two phases:

1. **Elements.** Every lane computes items i = lane - SHIFT, lane - SHIFT + block_dim, ...: bar i
   (its force on its first node, its tension, the dropper bookkeeping) and the bending triplet of
   nodes (i, i + 1, i + 2) (its moment), from u_n, v_n, into the shared tile ``E`` (one slot per
   item: no two lanes write the same place, no atomics). The first SHIFT lanes (a warp) have no
   item in the first round: there lane 0 advances the pantographs from u_n meanwhile, and their
   contacts are broadcast through a small shared tile after the rounds.
2. **Nodes.** Every lane gathers its nodes' forces from ``E`` in the node slots of
   :func:`warpcat.kernels.block.block_slots` (the incidence order of the other layouts, so the
   sums are bit-identical to them on the CPU and equal to rounding on a GPU), adds the static
   load, mass damping, support spring and contact, and updates (u, v) in place (a node reads only
   its own state in this phase; every other read of the state happened in phase 1). A barrier that
   also carries "some node ran away" ends the step.

The state is held once (the node scheme holds two buffers), which makes room for ``E``: 4402
nodes x 24 B + 4490 items x 20 B = 195 kB for ``benchmark-55m`` at 0.25 m, within the 227 kB an
H100/H200 block may opt in to.

Every step reads the whole line's records from global memory (the state fills shared memory), so
they are packed small (:func:`element_records`): 32 B per bar, 16 B per triplet, 48 B per node,
425 kB per variant-step for ``benchmark-55m``. A triplet's nodes follow from its item, a dropper's
index and tension-only flag from its place among the bars, a node's spring constants come from the
small spring arrays; the records are read in 16-byte pieces (:mod:`warpcat.kernels.native`).

Warp's tile writes (``wp.tile_scatter_masked``, also ``T[i] = x``) end with a block barrier, which
every lane must reach the same number of times (on the CPU, where lanes are fibers, a barrier
reached by some lanes only silently desynchronises them; on a GPU it is undefined). A barrier per
round of block_dim items made 26 per step for ``benchmark-55m`` at 384 threads, each waiting for the
slowest warp. So the step loop writes its tiles with native stores without a barrier
(:data:`warpcat.kernels.native.TILE_PUT`) and has two barriers of its own
(:func:`warpcat.kernels.native.block_sync`, which every lane reaches): after phase 1 (``E`` and the
contacts complete, every read of the state for the step done) and after phase 2 (the state
complete, every read of ``E`` done). Within a phase no place is written twice and nothing written
is read: an item's slot is written by its lane only, a node's state by its lane only, which reads
no other node's state in phase 2. A record step adds a barrier for its stop flag. On an H100 this
is 1.23x the rate with a barrier per round (docs/performance.md).
"""

import functools

import numpy as np
import warp as wp

from warpcat.kernels.block import VEC8
from warpcat.kernels.native import FLOAT_BITS, LOADERS, TILE_PUT, block_sync, load4_i32
from warpcat.kernels.physics import make_funcs


def element_items(n_nodes: int, n_bars: int) -> int:
    """Items of the element-once kernel: item m holds bar m (droppers first) and the bending
    triplet whose first node is m, so max(bars, nodes)."""
    return max(n_bars, n_nodes, 1)


def element_shared_bytes(n_nodes: int, n_bars: int, n_bends: int, n_panto: int, precision: str) -> int:
    """Shared memory [B] of the element-once kernel: state (6 numbers per node), bar force and
    bending moment (5 per item, :func:`element_items` items and an item that stays zero, which
    empty node slots point to), contacts (4 per pantograph). ``n_bends`` does not count: the
    triplets sit in the items of their first nodes."""
    size = 4 if precision == "float32" else 8
    return (n_nodes * 6 + (element_items(n_nodes, n_bars) + 1) * 5 + n_panto * 4) * size + 64


MAX_SLOTS = 3  # bars and bending triplets per node that the element-once scheme holds
MAX_INDEX = 32767  # nodes and bar slots (2 x (items + 1)): 15 bits each
MAX_SPRINGS = 4095  # support springs: 12 bits


def element_scheme_fits(n_nodes: int, topo: dict, slot: dict) -> bool:
    """True when the element-once scheme can hold the line (``topo``: a System's topology,
    ``slot``: :func:`warpcat.kernels.block.block_slots`'s maps): at most :data:`MAX_SLOTS` bars
    and triplets at a node; every node index and bar slot within 15 bits and at most
    :data:`MAX_SPRINGS` support springs; the tension-only bars are the droppers; every bending
    triplet is three consecutive nodes (i, i + 1, i + 2) and no two start at the same node (the
    meshes of :mod:`warpcat.model` number each wire's nodes in a row)."""
    bi = np.asarray(topo["bend_i"])
    return bool(slot["max_bars"] <= MAX_SLOTS and slot["max_bends"] <= MAX_SLOTS
                and max(n_nodes, 2 * element_items(n_nodes, len(topo["bar_i"])) + 1) <= MAX_INDEX
                and len(topo["spring_node"]) <= MAX_SPRINGS
                and np.array_equal(np.asarray(topo["bar_tonly"]) != 0, np.asarray(topo["bar_dropper"]) >= 0)
                and np.array_equal(topo["bend_j"], bi + 1) and np.array_equal(topo["bend_k"], bi + 2)
                and len(np.unique(bi)) == len(bi))


def _bits_as_floats(ints: np.ndarray, dtype) -> np.ndarray:
    """Non-negative integers below 2**30 stored bit for bit in floats of ``dtype`` (the kernel reads
    them back with :func:`warpcat.kernels.native.float_bits`): never a NaN or infinity pattern."""
    ints = np.asarray(ints, np.int64)
    assert ints.min(initial=0) >= 0 and ints.max(initial=0) < 2 ** 30
    if np.dtype(dtype) == np.float32:
        return ints.astype(np.int32).view(np.float32)
    return ints.view(np.float64)


def element_records(topo: dict, arrays: dict, slot: dict, model: dict) -> dict:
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

    ``arrays``, ``slot``: block_slots's output; ``model``: the Batch's line arrays as numpy (lines
    first). The line must pass :func:`element_scheme_fits` (ValueError otherwise)."""
    n = len(arrays["node_int"])
    if not element_scheme_fits(n, topo, slot):
        raise ValueError("the element-once scheme cannot hold this line (element_scheme_fits)")
    dtype = np.asarray(model["bar_L"]).dtype
    lines = len(model["bar_L"])
    n_bars = len(topo["bar_i"])
    zero_item = element_items(n, n_bars)
    drop = np.asarray(topo["dropper_bar"], np.int64)
    order = np.concatenate([drop, np.setdiff1d(np.arange(n_bars), drop)])  # item -> bar
    item_of_bar = np.empty(n_bars, np.int64)
    item_of_bar[order] = np.arange(n_bars)
    r = lambda k, w: np.asarray(model[k]).reshape(lines, -1, w)
    ct, ca = r("bar_ct", 1), r("bar_ca", 1)
    is_drop = (np.asarray(topo["bar_dropper"]) >= 0)[None, :, None]
    if np.any(np.where(is_drop, ct, ca) != 0):
        raise ValueError("the element-once scheme holds one damping per bar: ct for wires, ca for droppers")
    ends = np.asarray(topo["bar_i"], np.int64) | (np.asarray(topo["bar_j"], np.int64) << 15)
    bar_r = np.concatenate([r("bar_dX", 3), r("bar_L", 1), r("bar_T0", 1), r("bar_k", 1), ct + ca,
                            np.broadcast_to(_bits_as_floats(ends, dtype)[None, :, None], (lines, n_bars, 1))],
                           axis=-1)[:, order]
    first = np.asarray(topo["bend_i"], np.int64)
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


@functools.lru_cache(maxsize=None)
def make_element_kernel(n_nodes: int, n_bars: int, n_droppers: int, n_panto: int, n_stages: int,
                        precision: str = "float32", block_dim: int = 512, fast_math: bool = False,
                        prefetch: bool = True):
    """The element-once block kernel for lines of ``n_nodes`` nodes, ``n_bars`` bars of which the
    first ``n_droppers`` are the droppers (:func:`element_records`' item order), and ``n_panto``
    pantographs of ``n_stages`` stages, launched with
    ``block_dim`` threads per block (also the CUDA launch bound). Tile shapes and the pantograph
    registers are compile-time constants: one kernel per line and pantograph size, cached by Warp.
    ``fast_math``: CUDA's approximate division and square root. ``prefetch``: each round issues
    the next round's loads of topology and constants (a benchmark option, benchmarks/gpu_block.py).

    Lane 0 keeps the pantographs' state (stage heights and speeds, contact element, sums), their
    constants and the contact-wire data of the element under each head in registers for the whole
    launch, with the same operations as :func:`warpcat.kernels.physics.make_funcs`'s
    ``contact_locate``, ``pantograph_advance`` and ``record_pantographs`` (bit-identical on the
    CPU): the serial part of a step then reads no global memory, except when a head enters the
    next element (every 0.25 m, about 50 steps at 320 km/h)."""
    fn = make_funcs(precision)
    scalar, vec3, bar_force = fn.scalar, fn.vec3, fn.bar_force
    dropper_slack = fn.dropper_slack
    vec5 = wp.types.vector(5, scalar)
    vec4 = wp.types.vector(4, scalar)
    vec6 = wp.types.vector(6, scalar)
    vec8 = VEC8[precision]
    N, NB, ND, NP, NS = int(n_nodes), int(n_bars), int(n_droppers), int(n_panto), int(n_stages)
    NI = element_items(N, NB)  # item m: bar m and the triplet (m, m + 1, m + 2); item NI stays zero
    NI1 = NI + 1
    # lanes without an item in the first element round: lane 0 advances the pantographs there,
    # the others of its warp wait for it (a whole warp on a GPU)
    SHIFT = min(32, int(block_dim) // 4)
    PREFETCH = bool(prefetch)
    load8, load4 = LOADERS[precision]
    float_bits = FLOAT_BITS[precision]

    vS = wp.types.vector(NS, scalar)  # one pantograph's stages
    mPS = wp.types.matrix(shape=(NP, NS), dtype=scalar)  # every pantograph's stages
    mP4 = wp.types.matrix(shape=(NP, 4), dtype=scalar)  # every pantograph's contact-wire data
    vP = wp.types.vector(NP, scalar)
    vPi = wp.types.vector(NP, wp.int32)

    @wp.func
    def wire_at(v: int, e: int, cw_x: wp.array2d(dtype=scalar), cw_z: wp.array2d(dtype=scalar),
                cw_node: wp.array(dtype=int)):
        """Contact-wire element e: its nodes' x [m] and static heights [m] (x_a, x_b, z_a, z_b),
        and its nodes (a, b)."""
        return vec4(cw_x[v, e], cw_x[v, e + 1], cw_z[v, e], cw_z[v, e + 1]), wp.vec2i(cw_node[e], cw_node[e + 1])

    # writes into the shared tiles without a barrier (native.TILE_PUT): a phase writes each place
    # once, and the kernel puts a barrier between the phases itself
    @wp.func_native(TILE_PUT)
    def put_state(t: wp.tile(dtype=vec6, shape=(N,), storage="shared"), i: int, value: vec6, has: bool):
        ...

    @wp.func_native(TILE_PUT)
    def put_item(t: wp.tile(dtype=vec5, shape=(NI1,), storage="shared"), i: int, value: vec5, has: bool):
        ...

    @wp.func_native(TILE_PUT)
    def put_contact(t: wp.tile(dtype=vec4, shape=(NP,), storage="shared"), i: int, value: vec4, has: bool):
        ...

    @wp.func_native(TILE_PUT)
    def put_flag(t: wp.tile(dtype=int, shape=(1,), storage="shared"), i: int, value: int, has: bool):
        ...

    @wp.func
    def slot16(ni: wp.vec4i, k: int):
        """Field k (0..7) of a node's packed slots (element_records' ``ns_int``)."""
        return (ni[k // 2] >> (16 * (k % 2))) & 65535

    @wp.func
    def stages_advance(y: vS, w: vS, fc: scalar, dt: scalar, ks: vS, cs: vS, mus: vS, ms: vS, vreg: scalar,
                       uplift: scalar):
        """One pantograph's stage heights y [m] and speeds w [m/s] advanced by dt [s] under the
        contact force fc [N]: pantograph_advance's stage loops, on registers."""
        zero = scalar(0.0)
        one = scalar(1.0)
        yy = y
        ww = w
        fup = -fc
        for s in range(NS):
            y_below = zero
            v_below = zero
            if s + 1 < NS:
                y_below = yy[wp.min(s + 1, NS - 1)]
                v_below = ww[wp.min(s + 1, NS - 1)]
            rel = yy[s] - y_below
            relv = ww[s] - v_below
            preload = uplift
            if s + 1 == NS:
                preload = zero
            fs = preload - ks[s] * rel - cs[s] * relv - mus[s] * wp.clamp(relv / vreg, -one, one)
            ftot = fup + fs
            if s + 1 == NS:
                ftot = ftot + uplift
            ww[s] = ww[s] + dt * ftot / ms[s]
            fup = -fs  # reaction on the stage below
        for s in range(NS):
            yy[s] = yy[s] + dt * ww[s]
        return yy, ww

    @wp.kernel(enable_backward=False, module="unique", launch_bounds=int(block_dim),
               module_options={"fast_math": bool(fast_math)})
    def advance_element(
        # Model (node slots, shared by the batch; see element_records):
        ns_int: wp.array(dtype=wp.vec4i), cw_node: wp.array(dtype=int),
        # Model (per line, packed: see element_records):
        bar_r: wp.array2d(dtype=vec8), bend_r: wp.array2d(dtype=vec4), node_r: wp.array2d(dtype=vec4),
        ns_w: wp.array2d(dtype=vec4),
        # Model (per line or per variant; n_stage is not read here: the stages are the kernel's NS):
        spring_k: wp.array2d(dtype=scalar), spring_c: wp.array2d(dtype=scalar),
        cw_x: wp.array2d(dtype=scalar), cw_z: wp.array2d(dtype=scalar),
        alpha: wp.array(dtype=scalar), beta: wp.array(dtype=scalar), dt_arr: wp.array(dtype=scalar),
        speed: wp.array(dtype=scalar), spacing: wp.array(dtype=scalar), kc: wp.array(dtype=scalar),
        head_z0: wp.array(dtype=scalar), line_x0: wp.array(dtype=scalar), line_x1: wp.array(dtype=scalar),
        p_mass: wp.array2d(dtype=scalar), p_k: wp.array2d(dtype=scalar), p_c: wp.array2d(dtype=scalar),
        p_mu: wp.array2d(dtype=scalar), p_vreg: wp.array(dtype=scalar), p_uplift: wp.array(dtype=scalar),
        n_stage: int, step0: int, n_steps: int, steps_per_sample: int, line_of: wp.array(dtype=int),
        end_step: wp.array(dtype=int),
        # Data in/out (state):
        u: wp.array2d(dtype=vec3), vel: wp.array2d(dtype=vec3),
        py: wp.array3d(dtype=scalar), pv: wp.array3d(dtype=scalar), p_elem: wp.array2d(dtype=int),
        acc_f: wp.array2d(dtype=scalar), acc_loss: wp.array2d(dtype=scalar),
        slack_prev: wp.array2d(dtype=int), status: wp.array(dtype=int), fail_step: wp.array(dtype=int),
        fail_node: wp.array(dtype=int),
        # Data out (records, per sample):
        rec_force: wp.array3d(dtype=scalar), rec_loss: wp.array3d(dtype=scalar),
        rec_head_z: wp.array3d(dtype=scalar), rec_stage: wp.array4d(dtype=scalar),
        rec_uplift: wp.array3d(dtype=scalar), rec_slack: wp.array2d(dtype=int),
        slack_time: wp.array2d(dtype=scalar), slack_events: wp.array2d(dtype=int),
    ):
        v, lane = wp.tid()
        if status[v] != 0:  # the same for every lane of the block: no barrier is skipped
            return
        nb_lanes = wp.block_dim()
        zero = scalar(0.0)
        one = scalar(1.0)
        dt = dt_arr[v]
        av = alpha[v]
        bv = beta[v]
        S = wp.tile_zeros(shape=N, dtype=vec6, storage="shared")  # (u, v) of every node
        # item i: force of bar i on its first node [N] (3), then triplet i's EI/w x curvature (y, z),
        # which times a node's curvature weight is the bending force on it [N] (2)
        E = wp.tile_zeros(shape=NI1, dtype=vec5, storage="shared")
        contact = wp.tile_zeros(shape=NP, dtype=vec4, storage="shared")  # (node a, node b, xi, force)
        stop = wp.tile_zeros(shape=1, dtype=int, storage="shared")
        for q in range((N + nb_lanes - 1) // nb_lanes):
            n = q * nb_lanes + lane
            x = u[v, wp.min(n, N - 1)]
            y = vel[v, wp.min(n, N - 1)]
            wp.tile_scatter_masked(S, wp.min(n, N - 1), vec6(x[0], x[1], x[2], y[0], y[1], y[2]), n < N)
        # lane 0's pantograph registers (see make_element_kernel); the other lanes hold zeros
        Y = mPS()  # stage heights [m]
        Wv = mPS()  # stage speeds [m/s]
        pe = vPi()  # contact element under each head
        ce = vPi()  # the element whose contact-wire data WX, naw, nbw hold
        WX = mP4()  # per pantograph: x_a, x_b, z_a, z_b of the element under the head [m]
        CT = mP4()  # per pantograph, this step: contact nodes a, b, xi, force (see contact)
        naw = vPi()  # its nodes
        nbw = vPi()
        accf = vP()
        accl = vP()
        ks = vS()
        cs = vS()
        mus = vS()
        ms = vS()
        x0 = line_x0[v]
        x1 = line_x1[v]
        spd = speed[v]
        spc = spacing[v]
        kcv = kc[v]
        hz0 = head_z0[v]
        vreg = p_vreg[v]
        upl = p_uplift[v]
        n_cw = cw_x.shape[1]
        if lane == 0:
            for s in range(NS):
                ks[s] = p_k[v, s]
                cs[s] = p_c[v, s]
                mus[s] = p_mu[v, s]
                ms[s] = p_mass[v, s]
            for p in range(NP):
                for s in range(NS):
                    Y[p, s] = py[v, p, s]
                    Wv[p, s] = pv[v, p, s]
                pe[p] = p_elem[v, p]
                ce[p] = -1
                accf[p] = acc_f[v, p]
                accl[p] = acc_loss[v, p]
        for step in range(step0, wp.min(step0 + n_steps, end_step[v])):  # the variant's own end (uniform per block)
            t = scalar(step) * dt
            record = (step + 1) % steps_per_sample == 0
            smp = (step + 1) // steps_per_sample - 1
            # --- phase 1: bars and triplets, and the pantographs (lane 0, round 0), all from u_n, v_n
            lve = line_of[v]
            ib = wp.clamp(lane - SHIFT, 0, NB - 1)
            ie = wp.clamp(lane - SHIFT, 0, N - 1)
            c8_n = load8(bar_r, lve, ib)
            c4_n = load4(bend_r, lve, ie)
            for q in range((NI + SHIFT + nb_lanes - 1) // nb_lanes):
                # item i of the lane in round q: the first SHIFT lanes have none in round 0, where
                # lane 0 advances the pantographs meanwhile (their contacts are published after
                # the rounds, before the nodes need them)
                i = q * nb_lanes + lane - SHIFT
                if q == 0 and lane == 0:
                    for p in range(NP):
                        fc = zero
                        c = vec4(-one, -one, zero, zero)
                        # contact_locate, on registers
                        xh = x0 + spd * t - scalar(int(p)) * spc  # the head's place [m] (int(): p stays an int)
                        if xh >= x0 and xh <= x1:
                            e = pe[p]
                            if e != ce[p]:
                                wxz, wn = wire_at(v, e, cw_x, cw_z, cw_node)
                                WX[p] = wxz
                                naw[p] = wn[0]
                                nbw[p] = wn[1]
                            while e < n_cw - 2 and WX[p, 1] <= xh:
                                e += 1
                                wxz, wn = wire_at(v, e, cw_x, cw_z, cw_node)
                                WX[p] = wxz
                                naw[p] = wn[0]
                                nbw[p] = wn[1]
                            ce[p] = e
                            pe[p] = e
                            xi = (xh - WX[p, 0]) / (WX[p, 1] - WX[p, 0])
                            # pantograph_advance, on registers
                            zw = (one - xi) * (WX[p, 2] + wp.tile_extract(S, naw[p])[2]) + xi * (
                                WX[p, 3] + wp.tile_extract(S, nbw[p])[2])
                            pen = hz0 + Y[p, 0] - zw
                            if pen > zero:
                                fc = kcv * pen
                            yy, ww = stages_advance(Y[p], Wv[p], fc, dt, ks, cs, mus, ms, vreg, upl)
                            Y[p] = yy
                            Wv[p] = ww
                            c = vec4(scalar(naw[p]), scalar(nbw[p]), xi, fc)
                        elif xh < x0:
                            pe[p] = 0
                        accf[p] = accf[p] + fc
                        if fc <= zero:
                            accl[p] = accl[p] + one
                        CT[p] = c
                if wp.static(PREFETCH):
                    # this round's loads were issued in the last round; the next round's go out
                    # now, so that their latency overlaps this round's work
                    c8 = c8_n
                    c4 = c4_n
                    ib = wp.clamp(i + nb_lanes, 0, NB - 1)
                    ie = wp.clamp(i + nb_lanes, 0, N - 1)
                    c8_n = load8(bar_r, lve, ib)
                    c4_n = load4(bend_r, lve, ie)
                else:
                    c8 = load8(bar_r, lve, wp.clamp(i, 0, NB - 1))
                    c4 = load4(bend_r, lve, wp.clamp(i, 0, N - 1))
                fb = vec3()
                mz = vec3()
                if i >= 0 and i < NB:
                    # c8: dX (3), L, T0, k, damping, the nodes i | j << 15; bar i < ND is dropper i:
                    # tension-only, its damping is ca (a wire's is ct)
                    ij = float_bits(c8[7])
                    si = wp.tile_extract(S, ij & 32767)
                    sj = wp.tile_extract(S, ij >> 15)
                    du = vec3(sj[0] - si[0], sj[1] - si[1], sj[2] - si[2])
                    dv = vec3(sj[3] - si[3], sj[4] - si[4], sj[5] - si[5])
                    is_drop = i < ND
                    fb, T = bar_force(vec3(c8[0], c8[1], c8[2]), du, dv, c8[3], c8[4], c8[5],
                                      wp.where(is_drop, zero, c8[6]), wp.where(is_drop, c8[6], zero),
                                      wp.where(is_drop, 1, 0))
                    if is_drop:
                        if dropper_slack(v, i, T, dt, slack_prev, slack_time, slack_events) == 1:
                            if record and smp < rec_slack.shape[1]:
                                wp.atomic_add(rec_slack, v, smp, 1)
                if i >= 0 and i < N - 2:
                    # the triplet (i, i + 1, i + 2); c4: a, b, c, EI / w (zeros: none starts at i)
                    ti = wp.tile_extract(S, i)
                    tj = wp.tile_extract(S, i + 1)
                    tk = wp.tile_extract(S, i + 2)
                    kap = (c4[0] * (vec3(ti[0], ti[1], ti[2]) + bv * vec3(ti[3], ti[4], ti[5]))
                           + c4[1] * (vec3(tj[0], tj[1], tj[2]) + bv * vec3(tj[3], tj[4], tj[5]))
                           + c4[2] * (vec3(tk[0], tk[1], tk[2]) + bv * vec3(tk[3], tk[4], tk[5])))
                    mz = c4[3] * vec3(zero, kap[1], kap[2])
                put_item(E, wp.clamp(i, 0, NI - 1), vec5(fb[0], fb[1], fb[2], mz[1], mz[2]), i >= 0 and i < NI)
            for p in range(NP):  # the contacts, for the nodes
                put_contact(contact, p, CT[p], lane == 0)
            # the phase's barrier: E and the contacts are complete, and every read of the state
            # for this step is done before a node overwrites its own
            block_sync()
            # --- phase 2: nodes gather E and the contacts; (u, v) updated in place (a node reads
            # only its own state here)
            bad = int(0)
            lv = line_of[v]
            nn = wp.min(lane, N - 1)
            nc_n = load4(node_r, lv, nn)
            ni_n = load4_i32(ns_int, nn)
            wc_n = load4(ns_w, lv, nn)
            for q in range((N + nb_lanes - 1) // nb_lanes):
                n = q * nb_lanes + lane
                # nc: f_static (3), mass; ni: bar slots (3), triplet slots (3), spring and free
                # directions, support (packed, see element_records); wc: the node's weight in
                # each triplet slot (3), its inverse mass
                if wp.static(PREFETCH):  # as in the element rounds
                    nc = nc_n
                    ni = ni_n
                    wc = wc_n
                    nn = wp.min(n + nb_lanes, N - 1)
                    nc_n = load4(node_r, lv, nn)
                    ni_n = load4_i32(ns_int, nn)
                    wc_n = load4(ns_w, lv, nn)
                else:
                    nc = load4(node_r, lv, wp.min(n, N - 1))
                    ni = load4_i32(ns_int, wp.min(n, N - 1))
                    wc = load4(ns_w, lv, wp.min(n, N - 1))
                s_new = vec6()
                if n < N:
                    sn = wp.tile_extract(S, n)
                    un = vec3(sn[0], sn[1], sn[2])
                    vn = vec3(sn[3], sn[4], sn[5])
                    f = vec3(nc[0], nc[1], nc[2]) - av * nc[3] * vn
                    # every slot is added, an empty one from the zero item with weight 0: no
                    # branches, and the same sums as the other layouts' (x + 0 = x, and
                    # x + (-1) y = x - y exactly)
                    for k in range(3):
                        bs = slot16(ni, k)
                        eb = wp.tile_extract(E, bs >> 1)
                        f = f + wp.where((bs & 1) != 0, -one, one) * vec3(eb[0], eb[1], eb[2])
                    for k in range(3):
                        em = wp.tile_extract(E, slot16(ni, 3 + k))
                        f = f - wc[k] * vec3(zero, em[3], em[4])
                    # the support spring (few nodes have one: its constants come from the small
                    # spring arrays, which stay in cache; stiffness and damping 0 without one)
                    sf = slot16(ni, 6)
                    spr = (sf & 4095) - 1
                    k_spr = zero
                    c_spr = zero
                    if spr >= 0:
                        k_spr = spring_k[lv, spr]
                        c_spr = spring_c[lv, spr]
                    f = f + vec3(zero, zero, -k_spr * un[2] - c_spr * vn[2])
                    for p in range(NP):
                        cn = wp.tile_extract(contact, p)
                        if int(cn[0]) == n:
                            f = f + vec3(zero, zero, (one - cn[2]) * cn[3])
                        if int(cn[1]) == n:
                            f = f + vec3(zero, zero, cn[2] * cn[3])
                    # the inverse mass in the directions the node moves in (bit c of sf >> 12)
                    im = wc[3]
                    free = sf >> 12
                    inv_m = vec3(wp.where((free & 1) != 0, im, zero), wp.where((free & 2) != 0, im, zero),
                                 wp.where((free & 4) != 0, im, zero))
                    v_new = vn + dt * wp.cw_mul(inv_m, f)
                    u_new = un + dt * v_new
                    s_new = vec6(u_new[0], u_new[1], u_new[2], v_new[0], v_new[1], v_new[2])
                    sup = slot16(ni, 7) - 1
                    if sup >= 0 and record and smp < rec_uplift.shape[2]:
                        rec_uplift[v, sup, smp] = u_new[2]
                    # a displacement above 10 m or not finite stops the variant; the lowest such
                    # node is the place (atomic min: deterministic whichever lane comes first)
                    if not (wp.dot(u_new, u_new) <= scalar(100.0)):
                        bad = 1
                        fail_step[v] = step
                        wp.atomic_min(fail_node, v, n)
                put_state(S, wp.min(n, N - 1), s_new, n < N)
            put_flag(stop, 0, 1, bad != 0)
            # the step's barrier: the state is complete for the next step, every read of E and of
            # the contacts is done before they are overwritten, and "some node ran away" is known
            block_sync()
            if wp.tile_extract(stop, 0) != 0:
                status[v] = 1
                break
            # --- records (lane 0), every steps_per_sample steps; a pantograph whose force or
            # head height is not finite stops the variant
            if record:  # the same for every lane: the barrier below is reached by all
                if lane == 0 and smp < rec_force.shape[2]:
                    # record_pantographs, on registers
                    inv_n = one / scalar(steps_per_sample)
                    for p in range(NP):
                        rec_force[v, p, smp] = accf[p] * inv_n
                        rec_loss[v, p, smp] = accl[p] * inv_n
                        rec_head_z[v, p, smp] = hz0 + Y[p, 0]
                        if not wp.isfinite(accf[p]) or not wp.isfinite(Y[p, 0]):
                            bad = 1
                            fail_node[v] = -1 - p  # pantograph p
                        accf[p] = zero
                        accl[p] = zero
                        for s in range(NS):
                            rec_stage[v, p, s, smp] = Y[p, s]
                    if bad != 0:
                        fail_step[v] = step
                wp.tile_scatter_masked(stop, 0, 1, bad != 0)
                if wp.tile_extract(stop, 0) != 0:
                    status[v] = 1
                    break
        # --- the state back to global memory
        if lane == 0:
            for p in range(NP):
                for s in range(NS):
                    py[v, p, s] = Y[p, s]
                    pv[v, p, s] = Wv[p, s]
                p_elem[v, p] = pe[p]
                acc_f[v, p] = accf[p]
                acc_loss[v, p] = accl[p]
        for q in range((N + nb_lanes - 1) // nb_lanes):
            n = q * nb_lanes + lane
            if n < N:
                sn = wp.tile_extract(S, n)
                u[v, n] = vec3(sn[0], sn[1], sn[2])
                vel[v, n] = vec3(sn[3], sn[4], sn[5])

    return advance_element
