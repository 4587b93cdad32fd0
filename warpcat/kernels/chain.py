"""The chain layout of the engine (CPU): one thread per variant, the wires computed W nodes at a time.

The variant loop (:mod:`warpcat.kernels.variant`) handles one bar, one bending triplet and one node at
a time through index arrays, on one SIMD lane. Here the structure of the mesh is used instead
(:func:`warpcat.engine.chain.chain_topology` checks it and refuses a mesh without it):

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

1. the bars outside the chains (droppers, locators) one by one with ``bar_force``, with the
   droppers' slack bookkeeping; the pantographs and their contact (:mod:`warpcat.kernels.pantograph`);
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
0, 1, ...) with the same operations per component: the laws of :mod:`warpcat.kernels.physics` are
called with lane vectors (``bar_force_xyz``, ``bending_moment_component``, ``support_spring_force``,
``node_update`` one component at a time), so the results agree with the variant loop bit for bit,
in float32 and float64 (tests/test_chain_kernel.py). The one liberty is in pass 2: it adds the
extra-bar force and the spring force also where they are zero, and it leaves out the x component
of the bending (0 by construction); both can change the sign of a zero, no value. The host side
(the positions, the lanes, the launch) is :mod:`warpcat.engine.chain`.
"""
import functools
from types import SimpleNamespace

import warp as wp

from warpcat.kernels.pantograph import pantograph_funcs
from warpcat.kernels.physics import (bar_force, bar_force_xyz, bending_moment_component, contact_on_nodes,
                                     dropper_slack, node_update,
                                     runaway, runaway_squared, support_spring_force)

BIG_NODE = 2 ** 31 - 1
#: block width W (nodes per Warp vector) by precision: one AVX-512 register
DEFAULT_WIDTH = {"float32": 16, "float64": 8}
#: blocks by which pass 2 follows pass 1 (best on an AMD EPYC Zen 5 core: benchmarks/cpu_chain_ab.py --configs)
DEFAULT_LAG = {"float32": 1, "float64": 2}
#: the kinds of position: padding, a plain node (updated in pass 2), a special node (recomputed one
#: by one), a ghost (a node's occurrence in a second chain, which takes the node's new state)
KIND_PAD, KIND_PLAIN, KIND_SPECIAL, KIND_GHOST = 0, 1, 2, 3


# Fields of the lane array D[v, field, block] (one variant's row of every quantity at every position).
# State: two buffers of (ux, uy, uz, vx, vy, vz); then the model; then the scratch of a step.
F_U, F_V = 0, 3                      # + 6 * buffer, + component
F_DX, F_L, F_T0, F_K, F_CT, F_CA = 12, 15, 16, 17, 18, 19     # the bar k -> k+1 at each position
F_A0, F_A1, F_A2, F_EIW = 20, 21, 22, 23                      # the triplet centered at each position
F_FS, F_MASS, F_IM, F_SK, F_SC = 24, 27, 28, 31, 32           # the node at each position
F_FB, F_MY, F_MZ, F_X = 33, 36, 37, 38                        # bar force, moment, extra-bar force
N_FIELDS = 41


@functools.lru_cache(maxsize=None)
def make_chain_kernels(precision: str, width: int):
    """The chain-layout kernel for state of ``precision`` and blocks of ``width`` nodes (one SIMD
    register: :data:`DEFAULT_WIDTH`); compiled once. Returns a namespace with ``advance``,
    ``scalar``, ``vec3``, ``vecw`` (the block vector type) and ``width``.

    The laws are those of :mod:`warpcat.kernels.physics`, called with lane vectors (one component
    of W nodes at a time) in the passes and with vec3 values for the special nodes; the pantographs
    are :mod:`warpcat.kernels.pantograph`'s, with the contact wire's displacement read from the lanes."""
    pan = pantograph_funcs(precision)
    scalar = pan.scalar
    vec3 = wp.types.vector(3, scalar)
    W = int(width)
    vecw = wp.types.vector(W, scalar)
    Dq = wp.array3d(dtype=vecw)      # D[v, field, block]: W positions
    Ds = wp.array3d(dtype=scalar)    # the same memory, D[v, field, position]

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
        """1 unless a lane's node has run away (|u|^2 = r2, :func:`runaway_squared`)."""
        ok = int(1)
        for k in range(W):
            if runaway_squared(r2[k]):
                ok = 0
        return ok

    @wp.func
    def is_contact_node(v: int, n: int, n_contacts: int, c_na: wp.array2d(dtype=int), c_nb: wp.array2d(dtype=int)):
        out = int(0)
        for p in range(n_contacts):
            if c_na[v, p] == n or c_nb[v, p] == n:
                out = 1
        return out

    @wp.func
    def special_node(
        v: int, lv: int, n: int, fu: int, fud: int, dt: scalar, al: scalar, bad: int, S: Ds,
        xfb: wp.array2d(dtype=vec3),
        node_pos: wp.array(dtype=int), node_bar_ptr: wp.array(dtype=int), node_bar: wp.array(dtype=int),
        node_bar_end: wp.array(dtype=int), bar_src: wp.array(dtype=int), node_bend_ptr: wp.array(dtype=int),
        node_bend: wp.array(dtype=int), node_bend_col: wp.array(dtype=int), bend_pos: wp.array(dtype=int),
        bend_abc: wp.array2d(dtype=vec3), node_spring: wp.array(dtype=int), spring_k: wp.array2d(dtype=scalar),
        spring_c: wp.array2d(dtype=scalar), f_static: wp.array2d(dtype=vec3), mass: wp.array2d(dtype=scalar),
        inv_mass: wp.array2d(dtype=vec3), n_contacts: int, c_na: wp.array2d(dtype=int), c_nb: wp.array2d(dtype=int),
        c_fa: wp.array2d(dtype=scalar), c_fb: wp.array2d(dtype=scalar),
    ):
        """Force on node n from the stored bar forces and moments, in the variant-loop order, and its
        update from the buffer at field fu into the one at fud; returns the lowest bad node so far.
        lv: the variant's line (the row of the line arrays, Batch.schedule.line_of)."""
        zero = scalar(0.0)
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
            f = f + vec3(zero, zero, support_spring_force(spring_k[lv, s], spring_c[lv, s], un[2], vn[2]))
        for pp in range(n_contacts):  # every head with every contact wire (p * n_wire + w)
            if c_na[v, pp] == n:
                f = f + vec3(zero, zero, c_fa[v, pp])
            if c_nb[v, pp] == n:
                f = f + vec3(zero, zero, c_fb[v, pp])
        u_new, v_new = node_update(un, vn, f, inv_mass[lv, n], dt)
        set3(S, v, fud + 3, p, v_new)
        set3(S, v, fud, p, u_new)
        out = bad
        if runaway(u_new):
            out = wp.min(bad, n)
        return out

    @wp.kernel(enable_backward=False, module="unique")
    def advance(
        # Model (topology, shared by the batch):
        bar_i: wp.array(dtype=int), bar_j: wp.array(dtype=int), bar_tonly: wp.array(dtype=int),
        bar_dropper: wp.array(dtype=int), cw_node: wp.array(dtype=int), cw_start: wp.array(dtype=int),
        support_node: wp.array(dtype=int),
        # Chain layout (chain_topology):
        reg_blk0: wp.array(dtype=int), reg_blk1: wp.array(dtype=int), reg_bend: wp.array(dtype=int),
        node_pos: wp.array(dtype=int), pos_node: wp.array(dtype=int), pos_kind: wp.array(dtype=int),
        spec_node: wp.array(dtype=int), ghost_pos: wp.array(dtype=int), ghost_home: wp.array(dtype=int),
        node_bar_ptr: wp.array(dtype=int), node_bar: wp.array(dtype=int), node_bar_end: wp.array(dtype=int),
        node_bend_ptr: wp.array(dtype=int), node_bend: wp.array(dtype=int), node_bend_col: wp.array(dtype=int),
        node_spring: wp.array(dtype=int), bar_src: wp.array(dtype=int), bend_pos: wp.array(dtype=int),
        xb_bar: wp.array(dtype=int), xb_pos_i: wp.array(dtype=int), xb_pos_j: wp.array(dtype=int),
        # Line arrays and variant parameters (Batch.line, Batch.variant):
        bar_dX: wp.array2d(dtype=vec3), bar_L: wp.array2d(dtype=scalar), bar_T0: wp.array2d(dtype=scalar),
        bar_k: wp.array2d(dtype=scalar), bar_ct: wp.array2d(dtype=scalar), bar_ca: wp.array2d(dtype=scalar),
        bend_abc: wp.array2d(dtype=vec3), spring_k: wp.array2d(dtype=scalar), spring_c: wp.array2d(dtype=scalar),
        inv_mass: wp.array2d(dtype=vec3), mass: wp.array2d(dtype=scalar), f_static: wp.array2d(dtype=vec3),
        cw_x: wp.array2d(dtype=scalar), cw_y: wp.array2d(dtype=scalar), cw_z: wp.array2d(dtype=scalar),
        alpha: wp.array(dtype=scalar), beta: wp.array(dtype=scalar), dt: wp.array(dtype=scalar),
        speed: wp.array(dtype=scalar), spacing: wp.array(dtype=scalar), kc: wp.array(dtype=scalar),
        head_z0: wp.array(dtype=scalar), line_x0: wp.array(dtype=scalar), line_x1: wp.array(dtype=scalar),
        p_mass: wp.array2d(dtype=scalar), p_k: wp.array2d(dtype=scalar), p_c: wp.array2d(dtype=scalar),
        p_mu: wp.array2d(dtype=scalar), p_vreg: wp.array(dtype=scalar), p_uplift: wp.array(dtype=scalar),
        strip_half: wp.array(dtype=scalar),
        n_panto: int, n_stage: int, n_wire: int, step0: int, n_steps: int, steps_per_sample: int, v0: int, lag: int,
        line_of: wp.array(dtype=int), end_step: wp.array(dtype=int),
        # Data in/out (state, as in Batch.state; u and vel are read at the start and written at the end):
        u: wp.array2d(dtype=vec3), vel: wp.array2d(dtype=vec3),
        py: wp.array3d(dtype=scalar), pv: wp.array3d(dtype=scalar), p_elem: wp.array2d(dtype=int),
        acc_f: wp.array2d(dtype=scalar), acc_loss: wp.array2d(dtype=scalar), acc_fw: wp.array2d(dtype=scalar),
        slack_prev: wp.array2d(dtype=int), status: wp.array(dtype=int), fail_step: wp.array(dtype=int),
        fail_node: wp.array(dtype=int),
        # The lanes (state buffers, model, scratch) as blocks, blocks shifted by -1 and +1 position, positions:
        D: Dq, Dm1: Dq, Dp1: Dq, S: Ds,
        xfb: wp.array2d(dtype=vec3), c_na: wp.array2d(dtype=int), c_nb: wp.array2d(dtype=int),
        c_fa: wp.array2d(dtype=scalar), c_fb: wp.array2d(dtype=scalar),
        # Data out (records, per sample):
        rec_force: wp.array3d(dtype=scalar), rec_loss: wp.array3d(dtype=scalar),
        rec_head_z: wp.array3d(dtype=scalar), rec_stage: wp.array4d(dtype=scalar),
        rec_uplift: wp.array3d(dtype=scalar), rec_slack: wp.array2d(dtype=int),
        rec_force_wire: wp.array3d(dtype=scalar),
        slack_time: wp.array2d(dtype=scalar), slack_events: wp.array2d(dtype=int),
    ):
        v = wp.tid() + v0
        if status[v] != 0:
            return
        lv = line_of[v]  # the variant's line: the row of its line arrays
        h = dt[v]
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
            t = scalar(step) * h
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
                    n_slack += dropper_slack(v, d, T, h, slack_prev, slack_time, slack_events)
            # --- pantographs and penalty contact with every contact wire on the head's strip (from u_n)
            for p in range(n_panto):
                fc = zero
                for w in range(n_wire):
                    e, na, nb, xi = pan.locate(v, p, w, n_wire, t, cw_node, cw_start, cw_x, cw_y, line_x0, line_x1,
                                               speed, spacing, strip_half, lv, p_elem)
                    fw = zero
                    if e >= 0:
                        fw = pan.wire_force(v, p, e, xi, S[v, fu + 2, node_pos[na]], S[v, fu + 2, node_pos[nb]], lv,
                                            cw_z, kc, head_z0, py)
                    slot = p * n_wire + w
                    c_na[v, slot] = na
                    c_nb[v, slot] = nb
                    fca, fcb = contact_on_nodes(xi, fw)
                    c_fa[v, slot] = fca
                    c_fb[v, slot] = fcb
                    pan.add_wire_force(v, p, w, n_wire, fw, acc_fw)
                    fc = fc + fw
                if pan.on_line(v, p, t, line_x0, line_x1, speed, spacing):
                    pan.advance(v, p, fc, h, n_stage, p_mass, p_k, p_c, p_mu, p_vreg, p_uplift, py, pv)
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
                        # the chains' wire bars are never tension-only
                        fx, fy, fz, t_wire = bar_force_xyz(D[v, F_DX, B], D[v, F_DX + 1, B], D[v, F_DX + 2, B],
                                                      Dp1[v, fu, B] - ux0, uy1 - uy0, uz1 - uz0,
                                                      Dp1[v, fu + 3, B] - vx0, vy1 - vy0, vz1 - vz0,
                                                      D[v, F_L, B], D[v, F_T0, B], D[v, F_K, B], D[v, F_CT, B],
                                                      D[v, F_CA, B], 0)
                        D[v, F_FB, B] = fx
                        D[v, F_FB + 1, B] = fy
                        D[v, F_FB + 2, B] = fz
                        if has_bend != 0:
                            a0 = D[v, F_A0, B]
                            a1 = D[v, F_A1, B]
                            a2 = D[v, F_A2, B]
                            eiw = D[v, F_EIW, B]
                            D[v, F_MY, B] = bending_moment_component(a0, a1, a2, eiw, Dm1[v, fu + 1, B],
                                                                     Dm1[v, fu + 4, B], uy0, vy0, uy1, vy1, bv)
                            D[v, F_MZ, B] = bending_moment_component(a0, a1, a2, eiw, Dm1[v, fu + 2, B],
                                                                     Dm1[v, fu + 5, B], uz0, vz0, uz1, vz1, bv)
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
                        fz = fz + support_spring_force(D[v, F_SK, Bq], D[v, F_SC, Bq], uz0, vz0)
                        uxn, vxn = node_update(ux0, vx0, fx, D[v, F_IM, Bq], h)
                        uyn, vyn = node_update(uy0, vy0, fy, D[v, F_IM + 1, Bq], h)
                        uzn, vzn = node_update(uz0, vz0, fz, D[v, F_IM + 2, Bq], h)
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
                                if pos_kind[pk] == KIND_PLAIN and runaway_squared(r2[k]):
                                    if is_contact_node(v, pos_node[pk], n_panto * n_wire, c_na, c_nb) == 0:
                                        bad = wp.min(bad, pos_node[pk])
            # --- special nodes and the contact nodes, one by one
            for k in range(spec_node.shape[0]):
                bad = special_node(v, lv, spec_node[k], fu, fud, h, al, bad, S, xfb, node_pos, node_bar_ptr, node_bar,
                                   node_bar_end, bar_src, node_bend_ptr, node_bend, node_bend_col, bend_pos, bend_abc,
                                   node_spring, spring_k, spring_c, f_static, mass, inv_mass, n_panto * n_wire, c_na,
                                   c_nb, c_fa, c_fb)
            for p in range(n_panto * n_wire):  # every head's contact with every contact wire
                if c_na[v, p] >= 0:
                    bad = special_node(v, lv, c_na[v, p], fu, fud, h, al, bad, S, xfb, node_pos, node_bar_ptr, node_bar,
                                       node_bar_end, bar_src, node_bend_ptr, node_bend, node_bend_col, bend_pos,
                                       bend_abc, node_spring, spring_k, spring_c, f_static, mass, inv_mass,
                                       n_panto * n_wire, c_na, c_nb, c_fa, c_fb)
                    bad = special_node(v, lv, c_nb[v, p], fu, fud, h, al, bad, S, xfb, node_pos, node_bar_ptr, node_bar,
                                       node_bar_end, bar_src, node_bend_ptr, node_bend, node_bend_col, bend_pos,
                                       bend_abc, node_spring, spring_k, spring_c, f_static, mass, inv_mass,
                                       n_panto * n_wire, c_na, c_nb, c_fa, c_fb)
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
                    ok = pan.record(v, smp, steps_per_sample, n_panto, n_stage, n_wire, head_z0, acc_f, acc_loss,
                                    acc_fw, py, rec_force, rec_loss, rec_head_z, rec_stage, rec_force_wire,
                                    fail_node)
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
