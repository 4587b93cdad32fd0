"""The variant loop: one thread per variant, the time loop inside the kernel, one element at a time.

On the CPU this is a plain compiled loop per variant; it is the reference the other layouts are
tested against bit for bit (tests/test_layouts.py), and the CPU layout for meshes without wire
chains (hand-made systems). Per step: the constant loads minus mass damping, every bar (droppers
with their slack bookkeeping), every bending triplet, the support springs, the pantographs and
their contact, then the leapfrog update of every node with the runaway check, and a record every
``steps_per_sample`` steps. The forces on a node are summed in this order; every other layout
sums them in the same order.
"""
import functools

import warp as wp

from warpcat.kernels.pantograph import pantograph_funcs
from warpcat.kernels.physics import (bar_force, bending_moment, contact_on_nodes, dropper_slack, node_update, runaway,
                                     support_spring_force)


@functools.lru_cache(maxsize=None)
def make_variant_kernel(precision: str):
    """The variant-loop kernel ``advance`` for state of ``precision`` ("float32" or "float64")."""
    pan = pantograph_funcs(precision)
    scalar = pan.scalar
    vec3 = wp.types.vector(3, scalar)

    @wp.kernel(enable_backward=False, module="unique")
    def advance(
        # Topology (shared by the batch):
        bar_i: wp.array(dtype=int), bar_j: wp.array(dtype=int), bar_tonly: wp.array(dtype=int),
        bar_dropper: wp.array(dtype=int), bend_i: wp.array(dtype=int), bend_j: wp.array(dtype=int),
        bend_k: wp.array(dtype=int), spring_node: wp.array(dtype=int), cw_node: wp.array(dtype=int),
        cw_start: wp.array(dtype=int), support_node: wp.array(dtype=int),
        # Line arrays (per line):
        bar_dX: wp.array2d(dtype=vec3), bar_L: wp.array2d(dtype=scalar), bar_T0: wp.array2d(dtype=scalar),
        bar_k: wp.array2d(dtype=scalar), bar_ct: wp.array2d(dtype=scalar), bar_ca: wp.array2d(dtype=scalar),
        bend_abc: wp.array2d(dtype=vec3), bend_EIw: wp.array2d(dtype=scalar),
        spring_k: wp.array2d(dtype=scalar), spring_c: wp.array2d(dtype=scalar),
        inv_mass: wp.array2d(dtype=vec3), mass: wp.array2d(dtype=scalar), f_static: wp.array2d(dtype=vec3),
        cw_x: wp.array2d(dtype=scalar), cw_y: wp.array2d(dtype=scalar), cw_z: wp.array2d(dtype=scalar),
        # Variant parameters:
        alpha: wp.array(dtype=scalar), beta: wp.array(dtype=scalar), dt: wp.array(dtype=scalar),
        speed: wp.array(dtype=scalar), spacing: wp.array(dtype=scalar), kc: wp.array(dtype=scalar),
        head_z0: wp.array(dtype=scalar), line_x0: wp.array(dtype=scalar), line_x1: wp.array(dtype=scalar),
        p_mass: wp.array2d(dtype=scalar), p_k: wp.array2d(dtype=scalar), p_c: wp.array2d(dtype=scalar),
        p_mu: wp.array2d(dtype=scalar), p_vreg: wp.array(dtype=scalar), p_uplift: wp.array(dtype=scalar),
        strip_half: wp.array(dtype=scalar),
        # Schedule:
        line_of: wp.array(dtype=int), end_step: wp.array(dtype=int),
        n_panto: int, n_stage: int, n_wire: int, step0: int, n_steps: int, steps_per_sample: int, v0: int,
        # State (in/out):
        u: wp.array2d(dtype=vec3), vel: wp.array2d(dtype=vec3), force: wp.array2d(dtype=vec3),
        py: wp.array3d(dtype=scalar), pv: wp.array3d(dtype=scalar), p_elem: wp.array2d(dtype=int),
        acc_f: wp.array2d(dtype=scalar), acc_loss: wp.array2d(dtype=scalar), acc_fw: wp.array2d(dtype=scalar),
        slack_prev: wp.array2d(dtype=int), status: wp.array(dtype=int), fail_step: wp.array(dtype=int),
        fail_node: wp.array(dtype=int),
        # Records (out):
        rec_force: wp.array3d(dtype=scalar), rec_loss: wp.array3d(dtype=scalar),
        rec_head_z: wp.array3d(dtype=scalar), rec_stage: wp.array4d(dtype=scalar),
        rec_uplift: wp.array3d(dtype=scalar), rec_slack: wp.array2d(dtype=int),
        rec_force_wire: wp.array3d(dtype=scalar), slack_time: wp.array2d(dtype=scalar),
        slack_events: wp.array2d(dtype=int),
    ):
        v = wp.tid() + v0  # v0: first variant of this launch (CPU threads advance disjoint ranges)
        lv = line_of[v]  # the variant's line: its arrays are shared by the variants of that line
        if status[v] != 0:
            return
        h = dt[v]
        n_nodes = u.shape[1]
        zero = scalar(0.0)
        one = scalar(1.0)
        for step in range(step0, wp.min(step0 + n_steps, end_step[v])):  # a variant stops at its own end
            t = scalar(step) * h
            # --- constant loads (gravity, compensation, preloads) minus the static bar forces
            for n in range(n_nodes):
                force[v, n] = f_static[lv, n] - alpha[v] * mass[lv, n] * vel[v, n]
            # --- wires, droppers, locators (a dropper is slack in a step when its force from u_n is 0)
            n_slack = int(0)
            for b in range(bar_i.shape[0]):
                i = bar_i[b]
                j = bar_j[b]
                fb, T = bar_force(bar_dX[lv, b], u[v, j] - u[v, i], vel[v, j] - vel[v, i], bar_L[lv, b],
                                  bar_T0[lv, b], bar_k[lv, b], bar_ct[lv, b], bar_ca[lv, b], bar_tonly[b])
                force[v, i] = force[v, i] + fb
                force[v, j] = force[v, j] - fb
                d = bar_dropper[b]
                if d >= 0:
                    n_slack += dropper_slack(v, d, T, h, slack_prev, slack_time, slack_events)
            # --- bending of the wires (transverse y, z), linear about the static shape
            for q in range(bend_i.shape[0]):
                a = bend_abc[lv, q]
                i = bend_i[q]
                j = bend_j[q]
                k = bend_k[q]
                m = bending_moment(a, bend_EIw[lv, q], u[v, i], vel[v, i], u[v, j], vel[v, j], u[v, k], vel[v, k],
                                   beta[v])
                force[v, i] = force[v, i] - a[0] * m
                force[v, j] = force[v, j] - a[1] * m
                force[v, k] = force[v, k] - a[2] * m
            # --- support springs (vertical)
            for s in range(spring_node.shape[0]):
                n = spring_node[s]
                fz = support_spring_force(spring_k[lv, s], spring_c[lv, s], u[v, n][2], vel[v, n][2])
                force[v, n] = force[v, n] + vec3(zero, zero, fz)
            # --- pantographs and penalty contact with every contact wire on the head's strip
            for p in range(n_panto):
                fc = zero
                for w in range(n_wire):
                    e, na, nb, xi = pan.locate(v, p, w, n_wire, t, cw_node, cw_start, cw_x, cw_y, line_x0, line_x1,
                                               speed, spacing, strip_half, lv, p_elem)
                    fw = zero
                    if e >= 0:
                        fw = pan.wire_force(v, p, e, xi, u[v, na][2], u[v, nb][2], lv, cw_z, kc, head_z0, py)
                        fca, fcb = contact_on_nodes(xi, fw)
                        force[v, na] = force[v, na] + vec3(zero, zero, fca)
                        force[v, nb] = force[v, nb] + vec3(zero, zero, fcb)
                    pan.add_wire_force(v, p, w, n_wire, fw, acc_fw)
                    fc = fc + fw
                if pan.on_line(v, p, t, line_x0, line_x1, speed, spacing):
                    pan.advance(v, p, fc, h, n_stage, p_mass, p_k, p_c, p_mu, p_vreg, p_uplift, py, pv)
                acc_f[v, p] = acc_f[v, p] + fc
                if fc <= zero:
                    acc_loss[v, p] = acc_loss[v, p] + one
            # --- update the catenary; a runaway node stops the variant, the first such node is the place
            bad = int(-1)
            for n in range(n_nodes):
                un, vn = node_update(u[v, n], vel[v, n], force[v, n], inv_mass[lv, n], h)
                vel[v, n] = vn
                u[v, n] = un
                if bad < 0 and runaway(un):
                    bad = n
            if bad >= 0:
                status[v] = 1
                fail_step[v] = step
                fail_node[v] = bad
                return
            # --- record one sample every steps_per_sample steps
            if (step + 1) % steps_per_sample == 0:
                smp = (step + 1) // steps_per_sample - 1
                if smp < rec_force.shape[2]:
                    ok = pan.record(v, smp, steps_per_sample, n_panto, n_stage, n_wire, head_z0, acc_f, acc_loss,
                                    acc_fw, py, rec_force, rec_loss, rec_head_z, rec_stage, rec_force_wire, fail_node)
                    for s in range(support_node.shape[0]):
                        rec_uplift[v, s, smp] = u[v, support_node[s]][2]
                    rec_slack[v, smp] = n_slack
                    if ok == 0:
                        status[v] = 1
                        fail_step[v] = step
                        return

    return advance
