"""The gather layout's kernels: one thread per (variant, node), one launch pair per time step (GPUs).

- ``pantograph_step`` (one thread per variant): the contact force of each pantograph from u_n,
  its stages advanced, the contact nodes and their shares of the force stored for the node
  kernel; counts the step.
- ``node_step`` (one thread per variant and node): the node's force gathered from its bars,
  bending triplets, spring and contact through incidence lists in ascending element order (so the
  sum runs in the variant loop's order and the layouts agree bit for bit on the CPU), then the
  leapfrog update into the other of two state buffers (u_n is read by the neighbours while u_{n+1}
  is written). The first node of each dropper keeps its slack bookkeeping, the contact-wire node at
  each support records the uplift.

No atomics on floats: results are deterministic. The host side (incidence lists, the buffers, the
CUDA graph of two steps) is :mod:`warpcat.engine.gather`.
"""
import functools

import warp as wp

from warpcat.kernels.pantograph import pantograph_funcs
from warpcat.kernels.physics import (bar_force, bending_moment, contact_on_nodes, dropper_slack, node_update, runaway,
                                     support_spring_force)


@functools.lru_cache(maxsize=None)
def make_gather_kernels(precision: str):
    """``(pantograph_step, node_step)`` for state of ``precision``."""
    pan = pantograph_funcs(precision)
    scalar = pan.scalar
    vec3 = wp.types.vector(3, scalar)

    @wp.kernel(enable_backward=False, module="unique")
    def pantograph_step(
        # Topology, line, variant parameters, schedule:
        cw_node: wp.array(dtype=int), cw_start: wp.array(dtype=int), cw_x: wp.array2d(dtype=scalar),
        cw_y: wp.array2d(dtype=scalar), cw_z: wp.array2d(dtype=scalar), dt: wp.array(dtype=scalar),
        line_x0: wp.array(dtype=scalar), line_x1: wp.array(dtype=scalar),
        speed: wp.array(dtype=scalar), spacing: wp.array(dtype=scalar), kc: wp.array(dtype=scalar),
        head_z0: wp.array(dtype=scalar), p_mass: wp.array2d(dtype=scalar), p_k: wp.array2d(dtype=scalar),
        p_c: wp.array2d(dtype=scalar), p_mu: wp.array2d(dtype=scalar), p_vreg: wp.array(dtype=scalar),
        p_uplift: wp.array(dtype=scalar), strip_half: wp.array(dtype=scalar), line_of: wp.array(dtype=int),
        end_step: wp.array(dtype=int), n_panto: int, n_stage: int, n_wire: int, steps_per_sample: int,
        # State (u_n from the buffer this step reads):
        u_in: wp.array2d(dtype=vec3), py: wp.array3d(dtype=scalar), pv: wp.array3d(dtype=scalar),
        p_elem: wp.array2d(dtype=int), acc_f: wp.array2d(dtype=scalar), acc_loss: wp.array2d(dtype=scalar),
        acc_fw: wp.array2d(dtype=scalar), status: wp.array(dtype=int), fail_step: wp.array(dtype=int),
        fail_node: wp.array(dtype=int),
        # The gather layout's own state (GatherState):
        step_ctr: wp.array(dtype=int), active: wp.array(dtype=int), c_na: wp.array2d(dtype=int),
        c_nb: wp.array2d(dtype=int), c_fa: wp.array2d(dtype=scalar), c_fb: wp.array2d(dtype=scalar),
        # Records:
        rec_force: wp.array3d(dtype=scalar), rec_loss: wp.array3d(dtype=scalar),
        rec_head_z: wp.array3d(dtype=scalar), rec_stage: wp.array4d(dtype=scalar),
        rec_force_wire: wp.array3d(dtype=scalar),
    ):
        v = wp.tid()
        step = step_ctr[v]
        if status[v] != 0 or step >= end_step[v]:  # stopped, or at the variant's own end
            active[v] = 0
            return
        active[v] = 1
        lv = line_of[v]
        zero = scalar(0.0)
        one = scalar(1.0)
        h = dt[v]
        t = scalar(step) * h
        for p in range(n_panto):
            fc = zero
            for w in range(n_wire):  # every contact wire on the head's strip
                e, na, nb, xi = pan.locate(v, p, w, n_wire, t, cw_node, cw_start, cw_x, cw_y, line_x0, line_x1, speed,
                                           spacing, strip_half, lv, p_elem)
                fw = zero
                if e >= 0:
                    fw = pan.wire_force(v, p, e, xi, u_in[v, na][2], u_in[v, nb][2], lv, cw_z, kc, head_z0, py)
                slot = p * n_wire + w
                c_na[v, slot] = na
                c_nb[v, slot] = nb
                fca, fcb = contact_on_nodes(xi, fw)  # once per step, for every node kernel thread
                c_fa[v, slot] = fca
                c_fb[v, slot] = fcb
                pan.add_wire_force(v, p, w, n_wire, fw, acc_fw)
                fc = fc + fw
            if pan.on_line(v, p, t, line_x0, line_x1, speed, spacing):
                pan.advance(v, p, fc, h, n_stage, p_mass, p_k, p_c, p_mu, p_vreg, p_uplift, py, pv)
            acc_f[v, p] = acc_f[v, p] + fc
            if fc <= zero:
                acc_loss[v, p] = acc_loss[v, p] + one
        if (step + 1) % steps_per_sample == 0:
            smp = (step + 1) // steps_per_sample - 1
            if smp < rec_force.shape[2]:
                if pan.record(v, smp, steps_per_sample, n_panto, n_stage, n_wire, head_z0, acc_f, acc_loss, acc_fw,
                              py, rec_force, rec_loss, rec_head_z, rec_stage, rec_force_wire, fail_node) == 0:
                    status[v] = 1
                    fail_step[v] = step
        step_ctr[v] = step + 1

    @wp.kernel(enable_backward=False, module="unique")
    def node_step(
        # Topology and the gather layout's incidence lists (GatherTopology):
        bar_i: wp.array(dtype=int), bar_j: wp.array(dtype=int), bar_tonly: wp.array(dtype=int),
        bar_dropper: wp.array(dtype=int), bend_i: wp.array(dtype=int), bend_j: wp.array(dtype=int),
        bend_k: wp.array(dtype=int),
        node_bar_ptr: wp.array(dtype=int), node_bar: wp.array(dtype=int), node_bar_end: wp.array(dtype=int),
        node_bend_ptr: wp.array(dtype=int), node_bend: wp.array(dtype=int), node_bend_col: wp.array(dtype=int),
        node_spring: wp.array(dtype=int), node_support: wp.array(dtype=int),
        # Line arrays, variant parameters, schedule:
        bar_dX: wp.array2d(dtype=vec3), bar_L: wp.array2d(dtype=scalar), bar_T0: wp.array2d(dtype=scalar),
        bar_k: wp.array2d(dtype=scalar), bar_ct: wp.array2d(dtype=scalar), bar_ca: wp.array2d(dtype=scalar),
        bend_abc: wp.array2d(dtype=vec3), bend_EIw: wp.array2d(dtype=scalar),
        spring_k: wp.array2d(dtype=scalar), spring_c: wp.array2d(dtype=scalar),
        inv_mass: wp.array2d(dtype=vec3), mass: wp.array2d(dtype=scalar), f_static: wp.array2d(dtype=vec3),
        alpha: wp.array(dtype=scalar), beta: wp.array(dtype=scalar), dt: wp.array(dtype=scalar),
        line_of: wp.array(dtype=int), n_panto: int, n_wire: int, steps_per_sample: int,
        # State: u_n, v_n from one buffer into the other
        u_in: wp.array2d(dtype=vec3), vel_in: wp.array2d(dtype=vec3), u_out: wp.array2d(dtype=vec3),
        vel_out: wp.array2d(dtype=vec3), status: wp.array(dtype=int), fail_step: wp.array(dtype=int),
        fail_node: wp.array(dtype=int), slack_prev: wp.array2d(dtype=int),
        step_ctr: wp.array(dtype=int), active: wp.array(dtype=int),
        c_na: wp.array2d(dtype=int), c_nb: wp.array2d(dtype=int), c_fa: wp.array2d(dtype=scalar),
        c_fb: wp.array2d(dtype=scalar),
        # Records:
        rec_uplift: wp.array3d(dtype=scalar), rec_slack: wp.array2d(dtype=int),
        slack_time: wp.array2d(dtype=scalar), slack_events: wp.array2d(dtype=int),
    ):
        v, n = wp.tid()
        lv = line_of[v]  # the variant's line: its arrays are shared by the variants of that line
        # a stopped or finished variant keeps its state (copied, so that it is in either buffer)
        if status[v] != 0 or active[v] == 0:
            u_out[v, n] = u_in[v, n]
            vel_out[v, n] = vel_in[v, n]
            return
        step = step_ctr[v] - 1
        zero = scalar(0.0)
        h = dt[v]
        un = u_in[v, n]
        vn = vel_in[v, n]
        f = f_static[lv, n] - alpha[v] * mass[lv, n] * vn
        record = (step + 1) % steps_per_sample == 0
        smp = (step + 1) // steps_per_sample - 1
        for q in range(node_bar_ptr[n], node_bar_ptr[n + 1]):
            b = node_bar[q]
            i = bar_i[b]
            j = bar_j[b]
            fb, T = bar_force(bar_dX[lv, b], u_in[v, j] - u_in[v, i], vel_in[v, j] - vel_in[v, i], bar_L[lv, b],
                              bar_T0[lv, b], bar_k[lv, b], bar_ct[lv, b], bar_ca[lv, b], bar_tonly[b])
            if node_bar_end[q] == 0:
                f = f + fb
                d = bar_dropper[b]
                if d >= 0:  # the dropper's first node keeps its bookkeeping
                    if dropper_slack(v, d, T, h, slack_prev, slack_time, slack_events) == 1:
                        if record and smp < rec_slack.shape[1]:
                            wp.atomic_add(rec_slack, v, smp, 1)
            else:
                f = f - fb
        for q in range(node_bend_ptr[n], node_bend_ptr[n + 1]):
            e = node_bend[q]
            a = bend_abc[lv, e]
            i = bend_i[e]
            j = bend_j[e]
            k = bend_k[e]
            m = bending_moment(a, bend_EIw[lv, e], u_in[v, i], vel_in[v, i], u_in[v, j], vel_in[v, j], u_in[v, k],
                               vel_in[v, k], beta[v])
            f = f - a[node_bend_col[q]] * m
        s = node_spring[n]
        if s >= 0:
            f = f + vec3(zero, zero, support_spring_force(spring_k[lv, s], spring_c[lv, s], un[2], vn[2]))
        for c in range(n_panto * n_wire):  # every contact of every head (pantograph p, wire w at p * n_wire + w)
            if c_na[v, c] == n:
                f = f + vec3(zero, zero, c_fa[v, c])
            if c_nb[v, c] == n:
                f = f + vec3(zero, zero, c_fb[v, c])
        u_new, v_new = node_update(un, vn, f, inv_mass[lv, n], h)
        vel_out[v, n] = v_new
        u_out[v, n] = u_new
        sup = node_support[n]
        if sup >= 0 and record and smp < rec_uplift.shape[2]:
            rec_uplift[v, sup, smp] = u_new[2]
        # a runaway node stops the variant; the lowest such node is the place (atomic min:
        # deterministic whichever thread comes first)
        if runaway(u_new):
            status[v] = 1
            fail_step[v] = step
            wp.atomic_min(fail_node, v, n)

    return pantograph_step, node_step
