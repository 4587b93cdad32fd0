"""The block layout's node-slot scheme: one thread block per variant, its state in shared memory,
many steps per launch; every node computes the bars and bending triplets it touches.

The block layout's default is the element-once scheme (:mod:`warpcat.kernels.block_element`,
each bar and triplet once per step); this scheme serves the lines that one cannot hold
(:func:`warpcat.engine.block_records.element_scheme_fits`: more than 3 bars or triplets at a
node, triplets that are not three consecutive nodes, such as those of a stitch wire with bending
stiffness at its clamps).

The gather layout (:mod:`warpcat.kernels.gather`) reads and writes every node's state in global
memory twice per step and launches two kernels per step. Here a variant's whole catenary state
(u and v of every node, float32) lives in the shared memory of one streaming multiprocessor for a
whole chunk of steps:

- ``S[par, n]`` holds (u, v) of node n; step k reads buffer ``par = k % 2`` and writes ``1 - par``,
  so neighbours read u_n while u_{n+1} is written (the same double buffer as the gather layout).
- Lane 0 advances the pantographs from u_n (:mod:`warpcat.kernels.pantograph`) and broadcasts each
  contact (nodes, weight, force) through a small shared tile.
- Every lane then updates the nodes lane, lane + block_dim, ... by gathering the forces of the
  node's bars and bending triplets, which sit in a fixed number of slots per node
  (:func:`warpcat.engine.block_records.block_slots`, the gather layout's incidence lists padded;
  constants packed by slot, :func:`warpcat.engine.block_records.node_slot_constants`), so that a
  node's loads do not depend on each other. The summation
  order is the other layouts': bit-identical to them on the CPU (also with multi-lane CPU blocks,
  tests/test_block_kernel.py), equal to rounding on a GPU.
- Writes go through ``wp.tile_scatter_masked``, which ends with a block barrier; a one-element flag
  tile carries "some node ran away" to every lane so that the block stops as one.

Only the model's per-line and per-variant constants are read from global memory (L2-resident for
a speed sweep, whose variants share one line). The shared state costs 2 x 6 x 4 B per node: 211 kB for the
4402 nodes of ``benchmark-55m`` at 0.25 m, within the 227 kB an H100/H200 block may opt in to.
Longer lines, finer meshes or float64 do not fit; :func:`warpcat.engine.block_records.block_fits`
says so, and the block layout then refuses with an InputError that names the gather layout
instead. The block size is fixed at compile time with the kernel's launch bound.
"""

import functools

import warp as wp

from warpcat.kernels.native import VEC8
from warpcat.kernels.pantograph import pantograph_funcs
from warpcat.kernels.parts import BlockParts
from warpcat.kernels.physics import (bar_force, bending_moment, contact_on_nodes, dropper_slack, node_update, runaway,
                                     support_spring_force)


@functools.lru_cache(maxsize=None)
def make_node_slot_kernel(n_nodes: int, n_panto: int, precision: str, block_dim: int, max_bars: int,
                          max_bends: int, fast_math: bool, parts: BlockParts):
    """The node-slot kernel for lines of ``n_nodes`` nodes and ``n_panto`` pantographs, launched with
    ``block_dim`` threads per block, with ``max_bars`` and ``max_bends`` node slots
    (:func:`warpcat.engine.block_records.block_slots`) (tile shapes and slot counts are compile-time
    constants, so one kernel per line size; Warp caches the compiled module). The block size is also
    the kernel's CUDA launch bound, so that the compiler keeps the registers per thread within what a
    block of that size may use (without it, 512 threads ask for more registers than an SM has).
    ``fast_math``: CUDA's approximate division and square root. ``parts``: the parts of the step
    to compute (:class:`warpcat.kernels.parts.BlockParts`; all, except in benchmarks)."""
    pan = pantograph_funcs(precision)
    scalar = pan.scalar
    vec3 = wp.types.vector(3, scalar)
    vec4 = wp.types.vector(4, scalar)
    vec6 = wp.types.vector(6, scalar)
    vec8 = VEC8[precision]
    N = int(n_nodes)
    NP = int(n_panto)
    MB = int(max_bars) if parts.bars else 0
    ME = int(max_bends) if parts.bends else 0
    PANTOGRAPH = bool(parts.pantograph)

    @wp.kernel(enable_backward=False, module="unique", launch_bounds=int(block_dim),
               module_options={"fast_math": bool(fast_math)})
    def advance_node_slots(
        # The node slots (NodeSlots: topology shared by the batch, constants per line):
        sb_int: wp.array(dtype=wp.vec4i), se_int: wp.array(dtype=wp.vec4i), node_int: wp.array(dtype=wp.vec2i),
        sb_c: wp.array2d(dtype=vec8), se_c: wp.array2d(dtype=vec4), node_c: wp.array2d(dtype=vec8),
        # Topology, line arrays, variant parameters, schedule:
        cw_node: wp.array(dtype=int), cw_start: wp.array(dtype=int), spring_k: wp.array2d(dtype=scalar),
        spring_c: wp.array2d(dtype=scalar), cw_x: wp.array2d(dtype=scalar), cw_y: wp.array2d(dtype=scalar),
        cw_z: wp.array2d(dtype=scalar),
        alpha: wp.array(dtype=scalar), beta: wp.array(dtype=scalar), dt: wp.array(dtype=scalar),
        speed: wp.array(dtype=scalar), spacing: wp.array(dtype=scalar), kc: wp.array(dtype=scalar),
        head_z0: wp.array(dtype=scalar), line_x0: wp.array(dtype=scalar), line_x1: wp.array(dtype=scalar),
        p_mass: wp.array2d(dtype=scalar), p_k: wp.array2d(dtype=scalar), p_c: wp.array2d(dtype=scalar),
        p_mu: wp.array2d(dtype=scalar), p_vreg: wp.array(dtype=scalar), p_uplift: wp.array(dtype=scalar),
        strip_half: wp.array(dtype=scalar), n_stage: int, step0: int, n_steps: int, steps_per_sample: int,
        line_of: wp.array(dtype=int),
        end_step: wp.array(dtype=int),
        # Data in/out (state):
        u: wp.array2d(dtype=vec3), vel: wp.array2d(dtype=vec3),
        py: wp.array3d(dtype=scalar), pv: wp.array3d(dtype=scalar), p_elem: wp.array2d(dtype=int),
        acc_f: wp.array2d(dtype=scalar), acc_loss: wp.array2d(dtype=scalar), acc_fw: wp.array2d(dtype=scalar),
        slack_prev: wp.array2d(dtype=int), status: wp.array(dtype=int), fail_step: wp.array(dtype=int),
        fail_node: wp.array(dtype=int),
        # Data out (records, per sample):
        rec_force: wp.array3d(dtype=scalar), rec_loss: wp.array3d(dtype=scalar),
        rec_head_z: wp.array3d(dtype=scalar), rec_stage: wp.array4d(dtype=scalar),
        rec_uplift: wp.array3d(dtype=scalar), rec_slack: wp.array2d(dtype=int),
        rec_force_wire: wp.array3d(dtype=scalar),
        slack_time: wp.array2d(dtype=scalar), slack_events: wp.array2d(dtype=int),
    ):
        v, lane = wp.tid()
        lv = line_of[v]  # the variant's line: its arrays are shared by the variants of that line
        if status[v] != 0:  # the same for every lane of the block: no barrier is skipped
            return
        nb_lanes = wp.block_dim()
        npt = (N + nb_lanes - 1) // nb_lanes  # nodes per lane
        zero = scalar(0.0)
        one = scalar(1.0)
        h = dt[v]
        av = alpha[v]
        bv = beta[v]
        S = wp.tile_zeros(shape=(2, N), dtype=vec6, storage="shared")
        # (node a, node b, force on a, force on b), shared once per step by lane 0
        contact = wp.tile_zeros(shape=NP, dtype=vec4, storage="shared")
        stop = wp.tile_zeros(shape=1, dtype=int, storage="shared")
        for q in range(npt):
            n = q * nb_lanes + lane
            ok = n < N
            nn = wp.min(n, N - 1)
            x = u[v, nn]
            y = vel[v, nn]
            wp.tile_scatter_masked(S, 0, nn, vec6(x[0], x[1], x[2], y[0], y[1], y[2]), ok)
        par = int(0)
        for step in range(step0, wp.min(step0 + n_steps, end_step[v])):  # the variant's own end (uniform per block)
            t = scalar(step) * h
            record = (step + 1) % steps_per_sample == 0
            smp = (step + 1) // steps_per_sample - 1
            # --- pantographs from u_n (lane 0), contacts broadcast to the block
            for p in range(NP):
                c = vec4(-one, -one, zero, zero)
                if lane == 0 and wp.static(PANTOGRAPH):
                    fc = zero
                    # a line of one contact wire (BlockStepper.unfit): its wire 0 of 1
                    e, na, nb, xi = pan.locate(v, p, 0, 1, t, cw_node, cw_start, cw_x, cw_y, line_x0, line_x1, speed,
                                               spacing, strip_half, lv, p_elem)
                    if e >= 0:
                        fc = pan.wire_force(v, p, e, xi, wp.tile_extract(S, par, na)[2],
                                            wp.tile_extract(S, par, nb)[2], lv, cw_z, kc, head_z0, py)
                        fca, fcb = contact_on_nodes(xi, fc)
                        c = vec4(scalar(na), scalar(nb), fca, fcb)
                    if pan.on_line(v, p, t, line_x0, line_x1, speed, spacing):
                        pan.advance(v, p, fc, h, n_stage, p_mass, p_k, p_c, p_mu, p_vreg, p_uplift, py, pv)
                    acc_f[v, p] = acc_f[v, p] + fc
                    if fc <= zero:
                        acc_loss[v, p] = acc_loss[v, p] + one
                wp.tile_scatter_masked(contact, p, c, lane == 0)
            # --- nodes: forces gathered from u_n, v_n in S[par]; new state into S[1 - par]
            bad = int(0)
            for q in range(npt):
                n = q * nb_lanes + lane
                ok = n < N
                s_new = vec6()
                if ok:
                    sn = wp.tile_extract(S, par, n)
                    un = vec3(sn[0], sn[1], sn[2])
                    vn = vec3(sn[3], sn[4], sn[5])
                    # lv re-read here: otherwise the compiler keeps every per-line array's row
                    # address in registers across the step loop, and spills (ptxas -v)
                    lv = line_of[v]
                    nc = node_c[lv, n]  # f_static (3), mass, 1 / mass (3)
                    f = vec3(nc[0], nc[1], nc[2]) - av * nc[3] * vn
                    # the slots are unrolled (MB, ME are constants) and every load in them depends
                    # on n alone, so the compiler issues them together instead of one chain of
                    # dependent loads per incidence entry; the dropper bookkeeping (stores) waits
                    # until the forces are summed so that no store sits between the loads
                    pend_d = int(-1)
                    pend_T = zero
                    for k in range(MB):
                        sl = n * MB + k
                        si4 = sb_int[sl]  # other node (-1: empty), end, tension-only, dropper
                        if si4[0] >= 0:
                            so = wp.tile_extract(S, par, si4[0])
                            si = sn
                            sj = so
                            if si4[1] != 0:
                                si = so
                                sj = sn
                            c8 = sb_c[lv, sl]  # dX (3), L, T0, k, ct, ca
                            du = vec3(sj[0] - si[0], sj[1] - si[1], sj[2] - si[2])
                            dv = vec3(sj[3] - si[3], sj[4] - si[4], sj[5] - si[5])
                            fb, T = bar_force(vec3(c8[0], c8[1], c8[2]), du, dv, c8[3], c8[4], c8[5], c8[6], c8[7],
                                              si4[2])
                            if si4[1] == 0:
                                f = f + fb
                                if si4[3] >= 0:  # the dropper's first node keeps its bookkeeping
                                    pend_d = si4[3]
                                    pend_T = T
                            else:
                                f = f - fb
                    for k in range(ME):
                        sl = n * ME + k
                        e4 = se_int[sl]  # the triplet's nodes i, j, k (-1: empty), n's column
                        if e4[0] >= 0:
                            c4 = se_c[lv, sl]  # a, b, c, EI / w
                            si = wp.tile_extract(S, par, e4[0])
                            sj = wp.tile_extract(S, par, e4[1])
                            sk = wp.tile_extract(S, par, e4[2])
                            m = bending_moment(vec3(c4[0], c4[1], c4[2]), c4[3], vec3(si[0], si[1], si[2]),
                                               vec3(si[3], si[4], si[5]), vec3(sj[0], sj[1], sj[2]),
                                               vec3(sj[3], sj[4], sj[5]), vec3(sk[0], sk[1], sk[2]),
                                               vec3(sk[3], sk[4], sk[5]), bv)
                            acol = c4[0]
                            if e4[3] == 1:
                                acol = c4[1]
                            if e4[3] == 2:
                                acol = c4[2]
                            f = f - acol * m
                    if pend_d >= 0:
                        if dropper_slack(v, pend_d, pend_T, h, slack_prev, slack_time, slack_events) == 1:
                            if record and smp < rec_slack.shape[1]:
                                wp.atomic_add(rec_slack, v, smp, 1)
                    ni = node_int[n]  # support spring, support (-1: none)
                    if ni[0] >= 0:
                        f = f + vec3(zero, zero, support_spring_force(spring_k[lv, ni[0]], spring_c[lv, ni[0]], un[2],
                                                                      vn[2]))
                    for p in range(NP):
                        c = wp.tile_extract(contact, p)
                        if int(c[0]) == n:
                            f = f + vec3(zero, zero, c[2])
                        if int(c[1]) == n:
                            f = f + vec3(zero, zero, c[3])
                    u_new, v_new = node_update(un, vn, f, vec3(nc[4], nc[5], nc[6]), h)
                    s_new = vec6(u_new[0], u_new[1], u_new[2], v_new[0], v_new[1], v_new[2])
                    sup = ni[1]
                    if sup >= 0 and record and smp < rec_uplift.shape[2]:
                        rec_uplift[v, sup, smp] = u_new[2]
                    # a runaway node stops the variant; the lowest such node is the place
                    # (atomic min: deterministic whichever lane comes first)
                    if runaway(u_new):
                        bad = 1
                        fail_step[v] = step
                        wp.atomic_min(fail_node, v, n)
                wp.tile_scatter_masked(S, 1 - par, wp.min(n, N - 1), s_new, ok)
            par = 1 - par
            wp.tile_scatter_masked(stop, 0, 1, bad != 0)
            if wp.tile_extract(stop, 0) != 0:
                status[v] = 1
                break
            # --- records (lane 0), every steps_per_sample steps; a pantograph whose force or
            # head height is not finite stops the variant
            if record:  # the same for every lane: the barrier below is reached by all
                if lane == 0 and smp < rec_force.shape[2]:
                    if pan.record(v, smp, steps_per_sample, NP, n_stage, 1, head_z0, acc_f, acc_loss, acc_fw, py,
                                  rec_force, rec_loss, rec_head_z, rec_stage, rec_force_wire, fail_node) == 0:
                        bad = 1
                        fail_step[v] = step
                wp.tile_scatter_masked(stop, 0, 1, bad != 0)
                if wp.tile_extract(stop, 0) != 0:
                    status[v] = 1
                    break
        # --- the state back to global memory
        for q in range(npt):
            n = q * nb_lanes + lane
            if n < N:
                sn = wp.tile_extract(S, par, n)
                u[v, n] = vec3(sn[0], sn[1], sn[2])
                vel[v, n] = vec3(sn[3], sn[4], sn[5])

    return advance_node_slots
