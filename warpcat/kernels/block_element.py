"""The block layout's element-once scheme: each bar and bending triplet computed once per step.

The node-slot scheme of :mod:`warpcat.kernels.block_node` lets every node compute the bars and bending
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
   :func:`warpcat.engine.block_records.block_slots` (the incidence order of the other layouts, so the
   sums are bit-identical to them on the CPU and equal to rounding on a GPU), adds the static
   load, mass damping, support spring and contact, and updates (u, v) in place (a node reads only
   its own state in this phase; every other read of the state happened in phase 1). A barrier that
   also carries "some node ran away" ends the step.

The state is held once (the node-slot scheme holds two buffers), which makes room for ``E``: 4402
nodes x 24 B + 4490 items x 20 B = 195 kB for ``benchmark-55m`` at 0.25 m, within the 227 kB an
H100/H200 block may opt in to.

Every step reads the whole line's records from global memory (the state fills shared memory), so
they are packed small (:func:`warpcat.engine.block_records.element_records`): 32 B per bar, 16 B
per triplet, 48 B per node,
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

import warp as wp

from warpcat.kernels.parts import BlockParts
from warpcat.kernels.native import FLOAT_BITS, LOADERS, TILE_PUT, VEC8, block_sync, load4_i32
from warpcat.kernels.physics import (bar_force, bending_moment, contact_force, contact_on_nodes, dropper_slack,
                                     element_place,
                                     head_on_line, head_past, head_position, node_update, pantograph_sample,
                                     pantograph_stages, runaway, support_spring_force)


def element_items(n_nodes: int, n_bars: int) -> int:
    """Items of the element-once kernel: item m holds bar m (droppers first) and the bending
    triplet whose first node is m, so max(bars, nodes)."""
    return max(n_bars, n_nodes, 1)


@functools.lru_cache(maxsize=None)
def make_element_kernel(n_nodes: int, n_bars: int, n_droppers: int, n_panto: int, n_stages: int,
                        precision: str, block_dim: int, fast_math: bool, prefetch: bool, parts: BlockParts):
    """The element-once block kernel for lines of ``n_nodes`` nodes, ``n_bars`` bars of which the
    first ``n_droppers`` are the droppers (the item order of
    :func:`warpcat.engine.block_records.element_records`), and ``n_panto`` pantographs of
    ``n_stages`` stages, launched with ``block_dim`` threads per block (also the CUDA launch
    bound). Tile shapes and the pantograph registers are compile-time constants: one kernel per
    line and pantograph size, cached by Warp. ``fast_math``: CUDA's approximate division and square
    root. ``prefetch``: each round issues the next round's loads of topology and constants.
    ``parts``: the parts of the step to compute (:class:`warpcat.kernels.parts.BlockParts`;
    all, except in benchmarks), switched by ``wp.static``.

    Lane 0 keeps the pantographs' state (stage heights and speeds, contact element, sums), their
    constants and the contact-wire data of the element under each head in registers for the whole
    launch and calls the laws of :mod:`warpcat.kernels.physics` on them (bit-identical on the
    CPU to the other layouts): the serial part of a step then reads no global memory, except when
    a head enters the next element (every 0.25 m, about 50 steps at 320 km/h)."""
    scalar = wp.float32 if precision == "float32" else wp.float64
    vec3 = wp.types.vector(3, scalar)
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
    PANTOGRAPH, BARS, BENDS = bool(parts.pantograph), bool(parts.bars), bool(parts.bends)
    FROZEN, CACHED = bool(parts.frozen), bool(parts.cached)
    load8, load4 = LOADERS[precision]
    float_bits = FLOAT_BITS[precision]

    vS = wp.types.vector(NS, scalar)  # one pantograph's stages
    mPS = wp.types.matrix(shape=(NP, NS), dtype=scalar)  # every pantograph's stages
    mP4 = wp.types.matrix(shape=(NP, 4), dtype=scalar)  # every pantograph's contact-wire data
    vP = wp.types.vector(NP, scalar)
    vPi = wp.types.vector(NP, wp.int32)

    @wp.func
    def wire_at(lv: int, e: int, cw_x: wp.array2d(dtype=scalar), cw_z: wp.array2d(dtype=scalar),
                cw_node: wp.array(dtype=int)):
        """Contact-wire element e of line lv: its nodes' x [m] and static heights [m] (x_a, x_b, z_a,
        z_b), and its nodes (a, b)."""
        return vec4(cw_x[lv, e], cw_x[lv, e + 1], cw_z[lv, e], cw_z[lv, e + 1]), wp.vec2i(cw_node[e], cw_node[e + 1])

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

    @wp.kernel(enable_backward=False, module="unique", launch_bounds=int(block_dim),
               module_options={"fast_math": bool(fast_math)})
    def advance_element(
        # The packed records (ElementRecords: node slots shared by the batch, the rest per line):
        ns_int: wp.array(dtype=wp.vec4i), bar_r: wp.array2d(dtype=vec8), bend_r: wp.array2d(dtype=vec4),
        node_r: wp.array2d(dtype=vec4), ns_w: wp.array2d(dtype=vec4),
        # Topology, line arrays, variant parameters, schedule (the stages are the kernel's NS):
        cw_node: wp.array(dtype=int), spring_k: wp.array2d(dtype=scalar), spring_c: wp.array2d(dtype=scalar),
        cw_x: wp.array2d(dtype=scalar), cw_z: wp.array2d(dtype=scalar),
        alpha: wp.array(dtype=scalar), beta: wp.array(dtype=scalar), dt: wp.array(dtype=scalar),
        speed: wp.array(dtype=scalar), spacing: wp.array(dtype=scalar), kc: wp.array(dtype=scalar),
        head_z0: wp.array(dtype=scalar), line_x0: wp.array(dtype=scalar), line_x1: wp.array(dtype=scalar),
        p_mass: wp.array2d(dtype=scalar), p_k: wp.array2d(dtype=scalar), p_c: wp.array2d(dtype=scalar),
        p_mu: wp.array2d(dtype=scalar), p_vreg: wp.array(dtype=scalar), p_uplift: wp.array(dtype=scalar),
        line_of: wp.array(dtype=int), end_step: wp.array(dtype=int),
        step0: int, n_steps: int, steps_per_sample: int,
        # State (in/out):
        u: wp.array2d(dtype=vec3), vel: wp.array2d(dtype=vec3),
        py: wp.array3d(dtype=scalar), pv: wp.array3d(dtype=scalar), p_elem: wp.array2d(dtype=int),
        acc_f: wp.array2d(dtype=scalar), acc_loss: wp.array2d(dtype=scalar),
        slack_prev: wp.array2d(dtype=int), status: wp.array(dtype=int), fail_step: wp.array(dtype=int),
        fail_node: wp.array(dtype=int),
        # Records (out):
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
        h = dt[v]
        av = alpha[v]
        bv = beta[v]
        S = wp.tile_zeros(shape=N, dtype=vec6, storage="shared")  # (u, v) of every node
        # item i: force of bar i on its first node [N] (3), then triplet i's EI/w x curvature (y, z),
        # which times a node's curvature weight is the bending force on it [N] (2)
        E = wp.tile_zeros(shape=NI1, dtype=vec5, storage="shared")
        contact = wp.tile_zeros(shape=NP, dtype=vec4, storage="shared")  # (node a, node b, force on a, on b)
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
        CT = mP4()  # per pantograph, this step: contact nodes a, b and the force on each (see contact)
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
            t = scalar(step) * h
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
                if q == 0 and lane == 0 and wp.static(PANTOGRAPH):
                    for p in range(NP):
                        fc = zero
                        c = vec4(-one, -one, zero, zero)
                        # contact_locate with the element's wire data cached in registers
                        xh = head_position(x0, spd, t, int(p), spc)  # (int(): p stays an int)
                        if head_on_line(xh, x0, x1):
                            e = pe[p]
                            if e != ce[p]:
                                wxz, wn = wire_at(lve, e, cw_x, cw_z, cw_node)
                                WX[p] = wxz
                                naw[p] = wn[0]
                                nbw[p] = wn[1]
                            while head_past(e, xh, WX[p, 1], n_cw):
                                e += 1
                                wxz, wn = wire_at(lve, e, cw_x, cw_z, cw_node)
                                WX[p] = wxz
                                naw[p] = wn[0]
                                nbw[p] = wn[1]
                            ce[p] = e
                            pe[p] = e
                            xi = element_place(xh, WX[p, 0], WX[p, 1])
                            fc = contact_force(kcv, hz0 + Y[p, 0], xi, WX[p, 2], WX[p, 3],
                                               wp.tile_extract(S, naw[p])[2], wp.tile_extract(S, nbw[p])[2])
                            yy, ww = pantograph_stages(Y[p], Wv[p], NS, fc, h, ks, cs, mus, ms, vreg, upl)
                            Y[p] = yy
                            Wv[p] = ww
                            fca, fcb = contact_on_nodes(xi, fc)
                            c = vec4(scalar(naw[p]), scalar(nbw[p]), fca, fcb)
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
                    if wp.static(CACHED):  # the first round's records again (they stay in L1)
                        ib = wp.clamp(lane, 0, NB - 1)
                        ie = wp.clamp(lane, 0, N - 1)
                    c8_n = load8(bar_r, lve, ib)
                    c4_n = load4(bend_r, lve, ie)
                else:
                    c8 = load8(bar_r, lve, wp.clamp(i, 0, NB - 1))
                    c4 = load4(bend_r, lve, wp.clamp(i, 0, N - 1))
                fb = vec3()
                mz = vec3()
                if wp.static(BARS) and i >= 0 and i < NB:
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
                        if dropper_slack(v, i, T, h, slack_prev, slack_time, slack_events) == 1:
                            if record and smp < rec_slack.shape[1]:
                                wp.atomic_add(rec_slack, v, smp, 1)
                if wp.static(BENDS) and i >= 0 and i < N - 2:
                    # the triplet (i, i + 1, i + 2); c4: a, b, c, EI / w (zeros: none starts at i)
                    ti = wp.tile_extract(S, i)
                    tj = wp.tile_extract(S, i + 1)
                    tk = wp.tile_extract(S, i + 2)
                    mz = bending_moment(vec3(c4[0], c4[1], c4[2]), c4[3], vec3(ti[0], ti[1], ti[2]),
                                        vec3(ti[3], ti[4], ti[5]), vec3(tj[0], tj[1], tj[2]), vec3(tj[3], tj[4], tj[5]),
                                        vec3(tk[0], tk[1], tk[2]), vec3(tk[3], tk[4], tk[5]), bv)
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
                    if wp.static(CACHED):
                        nn = wp.min(lane, N - 1)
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
                    f = f + vec3(zero, zero, support_spring_force(k_spr, c_spr, un[2], vn[2]))
                    for p in range(NP):
                        cn = wp.tile_extract(contact, p)
                        if int(cn[0]) == n:
                            f = f + vec3(zero, zero, cn[2])
                        if int(cn[1]) == n:
                            f = f + vec3(zero, zero, cn[3])
                    # the inverse mass in the directions the node moves in (bit c of sf >> 12)
                    im = wc[3]
                    free = sf >> 12
                    inv_m = vec3(wp.where((free & 1) != 0, im, zero), wp.where((free & 2) != 0, im, zero),
                                 wp.where((free & 4) != 0, im, zero))
                    if wp.static(FROZEN):  # a benchmark's line at rest, every operation still done
                        f = f * scalar(1e-30)
                    u_new, v_new = node_update(un, vn, f, inv_m, h)
                    s_new = vec6(u_new[0], u_new[1], u_new[2], v_new[0], v_new[1], v_new[2])
                    sup = slot16(ni, 7) - 1
                    if sup >= 0 and record and smp < rec_uplift.shape[2]:
                        rec_uplift[v, sup, smp] = u_new[2]
                    # a runaway node stops the variant; the lowest such node is the place
                    # (atomic min: deterministic whichever lane comes first)
                    if runaway(u_new):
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
                    # the samples, from registers
                    inv_n = one / scalar(steps_per_sample)
                    for p in range(NP):
                        f_s, loss_s, hz_s, finite = pantograph_sample(accf[p], accl[p], inv_n, hz0, Y[p, 0])
                        rec_force[v, p, smp] = f_s
                        rec_loss[v, p, smp] = loss_s
                        rec_head_z[v, p, smp] = hz_s
                        if not finite:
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
