"""The GPU layout of the engine: one thread per (variant, node), one launch pair per time step.

The variant-loop kernel of :mod:`warpcat.kernels.physics` runs one thread per variant, which a GPU
executes at the speed of one slow core per variant. Here every node of every variant is a thread:

- ``pantograph_step`` (one thread per variant): the contact force of each pantograph from u_n,
  its stages advanced, the contact nodes and weights stored for the node kernel; counts the step.
- ``node_step`` (one thread per variant and node): the node's force gathered from its bars,
  bending triplets, spring and contact (incidence lists in ascending element order, so the sum
  runs in the same order as the variant-loop kernel's scatter and the two layouts agree to
  rounding), then the leapfrog update into the other of two state buffers (u_n is read by the
  neighbours while u_{n+1} is written). The first node of each dropper keeps its slack bookkeeping,
  the contact-wire node at each support records the uplift.

No atomics on floats: results are deterministic. The launch pairs of two steps (there and back
between the buffers) are captured once as a CUDA graph and replayed (:class:`GatherStepper`).
"""

import functools

import numpy as np
import warp as wp

from warpcat.kernels.physics import make_funcs


def incidence(n_nodes: int, columns: list[np.ndarray]):
    """CSR incidence of elements on nodes: for element e and column c, node columns[c][e].

    Returns (ptr (n+1,), element (m,), column (m,)) with every node's entries in ascending element
    order (the order in which the variant-loop kernel adds them)."""
    elems = np.concatenate([np.arange(len(c)) for c in columns]) if columns else np.zeros(0, int)
    cols = np.concatenate([np.full(len(c), k) for k, c in enumerate(columns)]) if columns else np.zeros(0, int)
    nodes = np.concatenate(columns) if columns else np.zeros(0, int)
    order = np.lexsort((cols, elems, nodes))
    ptr = np.zeros(n_nodes + 1, np.int32)
    np.add.at(ptr, nodes + 1, 1)
    return np.cumsum(ptr).astype(np.int32), elems[order].astype(np.int32), cols[order].astype(np.int32)


def gather_topology(topo: dict, n_nodes: int) -> dict:
    """Integer arrays of the node layout from a system's topology (see :func:`incidence`)."""
    bar_ptr, bar_e, bar_c = incidence(n_nodes, [topo["bar_i"], topo["bar_j"]])
    bend_ptr, bend_e, bend_c = incidence(n_nodes, [topo["bend_i"], topo["bend_j"], topo["bend_k"]])
    node_spring = np.full(n_nodes, -1, np.int32)
    if len(np.unique(topo["spring_node"])) != len(topo["spring_node"]):
        raise ValueError("the node layout allows at most one support spring per node")
    node_spring[topo["spring_node"]] = np.arange(len(topo["spring_node"]), dtype=np.int32)
    node_support = np.full(n_nodes, -1, np.int32)
    node_support[topo["support_node"]] = np.arange(len(topo["support_node"]), dtype=np.int32)
    return dict(node_bar_ptr=bar_ptr, node_bar=bar_e, node_bar_end=bar_c, node_bend_ptr=bend_ptr,
                node_bend=bend_e, node_bend_col=bend_c, node_spring=node_spring, node_support=node_support)


@functools.lru_cache(maxsize=None)
def make_gather_kernels(precision: str = "float32"):
    fn = make_funcs(precision)
    scalar, vec3, bar_force, pantograph_contact = fn.scalar, fn.vec3, fn.bar_force, fn.pantograph_contact
    record_pantographs, dropper_slack = fn.record_pantographs, fn.dropper_slack

    @wp.kernel(enable_backward=False, module="unique")
    def pantograph_step(
        cw_node: wp.array(dtype=int), cw_x: wp.array2d(dtype=scalar), cw_z: wp.array2d(dtype=scalar),
        dt_arr: wp.array(dtype=scalar), line_x0: wp.array(dtype=scalar), line_x1: wp.array(dtype=scalar),
        speed: wp.array(dtype=scalar), spacing: wp.array(dtype=scalar), kc: wp.array(dtype=scalar),
        head_z0: wp.array(dtype=scalar), p_mass: wp.array2d(dtype=scalar), p_k: wp.array2d(dtype=scalar),
        p_c: wp.array2d(dtype=scalar), p_mu: wp.array2d(dtype=scalar), p_vreg: wp.array(dtype=scalar),
        p_uplift: wp.array(dtype=scalar), n_panto: int, n_stage: int, steps_per_sample: int,
        end_step: wp.array(dtype=int),
        u: wp.array2d(dtype=vec3), py: wp.array3d(dtype=scalar), pv: wp.array3d(dtype=scalar),
        p_elem: wp.array2d(dtype=int), acc_f: wp.array2d(dtype=scalar), acc_loss: wp.array2d(dtype=scalar),
        step_ctr: wp.array(dtype=int), status: wp.array(dtype=int), fail_step: wp.array(dtype=int),
        fail_node: wp.array(dtype=int), active: wp.array(dtype=int),
        c_na: wp.array2d(dtype=int), c_nb: wp.array2d(dtype=int), c_xi: wp.array2d(dtype=scalar),
        c_f: wp.array2d(dtype=scalar),
        rec_force: wp.array3d(dtype=scalar), rec_loss: wp.array3d(dtype=scalar),
        rec_head_z: wp.array3d(dtype=scalar), rec_stage: wp.array4d(dtype=scalar),
    ):
        v = wp.tid()
        step = step_ctr[v]
        if status[v] != 0 or step >= end_step[v]:  # stopped, or at the variant's own end
            active[v] = 0
            return
        active[v] = 1
        zero = scalar(0.0)
        one = scalar(1.0)
        dt = dt_arr[v]
        t = scalar(step) * dt
        for p in range(n_panto):
            fc, na, nb, xi = pantograph_contact(v, p, t, dt, n_stage, cw_node, cw_x, cw_z, u, line_x0, line_x1,
                                                speed, spacing, kc, head_z0, p_mass, p_k, p_c, p_mu, p_vreg,
                                                p_uplift, py, pv, p_elem)
            c_na[v, p] = na
            c_nb[v, p] = nb
            c_xi[v, p] = xi
            c_f[v, p] = fc
            acc_f[v, p] = acc_f[v, p] + fc
            if fc <= zero:
                acc_loss[v, p] = acc_loss[v, p] + one
        if (step + 1) % steps_per_sample == 0:
            smp = (step + 1) // steps_per_sample - 1
            if smp < rec_force.shape[2]:
                if record_pantographs(v, smp, steps_per_sample, n_panto, n_stage, head_z0, acc_f, acc_loss, py,
                                      rec_force, rec_loss, rec_head_z, rec_stage, fail_node) == 0:
                    status[v] = 1
                    fail_step[v] = step
        step_ctr[v] = step + 1

    @wp.kernel(enable_backward=False, module="unique")
    def node_step(
        bar_i: wp.array(dtype=int), bar_j: wp.array(dtype=int), bar_tonly: wp.array(dtype=int),
        bar_dropper: wp.array(dtype=int), bend_i: wp.array(dtype=int), bend_j: wp.array(dtype=int),
        bend_k: wp.array(dtype=int),
        node_bar_ptr: wp.array(dtype=int), node_bar: wp.array(dtype=int), node_bar_end: wp.array(dtype=int),
        node_bend_ptr: wp.array(dtype=int), node_bend: wp.array(dtype=int), node_bend_col: wp.array(dtype=int),
        node_spring: wp.array(dtype=int), node_support: wp.array(dtype=int),
        bar_dX: wp.array2d(dtype=vec3), bar_L: wp.array2d(dtype=scalar), bar_T0: wp.array2d(dtype=scalar),
        bar_k: wp.array2d(dtype=scalar), bar_ct: wp.array2d(dtype=scalar), bar_ca: wp.array2d(dtype=scalar),
        bend_abc: wp.array2d(dtype=vec3), bend_EIw: wp.array2d(dtype=scalar),
        spring_k: wp.array2d(dtype=scalar), spring_c: wp.array2d(dtype=scalar),
        inv_mass: wp.array2d(dtype=vec3), mass: wp.array2d(dtype=scalar), f_static: wp.array2d(dtype=vec3),
        alpha: wp.array(dtype=scalar), beta: wp.array(dtype=scalar), dt_arr: wp.array(dtype=scalar),
        n_panto: int, steps_per_sample: int, line_of: wp.array(dtype=int),
        u: wp.array2d(dtype=vec3), vel: wp.array2d(dtype=vec3), u_out: wp.array2d(dtype=vec3),
        vel_out: wp.array2d(dtype=vec3), step_ctr: wp.array(dtype=int), status: wp.array(dtype=int),
        fail_step: wp.array(dtype=int), fail_node: wp.array(dtype=int), active: wp.array(dtype=int),
        slack_prev: wp.array2d(dtype=int),
        c_na: wp.array2d(dtype=int), c_nb: wp.array2d(dtype=int), c_xi: wp.array2d(dtype=scalar),
        c_f: wp.array2d(dtype=scalar),
        rec_uplift: wp.array3d(dtype=scalar), rec_slack: wp.array2d(dtype=int),
        slack_time: wp.array2d(dtype=scalar), slack_events: wp.array2d(dtype=int),
    ):
        v, n = wp.tid()
        lv = line_of[v]  # the variant's line: its arrays are shared by the variants of that line
        # a stopped or finished variant keeps its state (copied, so that it is in either buffer)
        if status[v] != 0 or active[v] == 0:
            u_out[v, n] = u[v, n]
            vel_out[v, n] = vel[v, n]
            return
        step = step_ctr[v] - 1
        zero = scalar(0.0)
        one = scalar(1.0)
        dt = dt_arr[v]
        un = u[v, n]
        vn = vel[v, n]
        f = f_static[lv, n] - alpha[v] * mass[lv, n] * vn
        record = (step + 1) % steps_per_sample == 0
        smp = (step + 1) // steps_per_sample - 1
        for q in range(node_bar_ptr[n], node_bar_ptr[n + 1]):
            b = node_bar[q]
            i = bar_i[b]
            j = bar_j[b]
            fb, T = bar_force(bar_dX[lv, b], u[v, j] - u[v, i], vel[v, j] - vel[v, i], bar_L[lv, b],
                              bar_T0[lv, b], bar_k[lv, b], bar_ct[lv, b], bar_ca[lv, b], bar_tonly[b])
            if node_bar_end[q] == 0:
                f = f + fb
                d = bar_dropper[b]
                if d >= 0:  # the dropper's first node keeps its bookkeeping
                    if dropper_slack(v, d, T, dt, slack_prev, slack_time, slack_events) == 1:
                        if record and smp < rec_slack.shape[1]:
                            wp.atomic_add(rec_slack, v, smp, 1)
            else:
                f = f - fb
        bv = beta[v]
        for q in range(node_bend_ptr[n], node_bend_ptr[n + 1]):
            e = node_bend[q]
            a = bend_abc[lv, e]
            i = bend_i[e]
            j = bend_j[e]
            k = bend_k[e]
            kap = a[0] * (u[v, i] + bv * vel[v, i]) + a[1] * (u[v, j] + bv * vel[v, j]) + a[2] * (u[v, k] + bv * vel[v, k])
            m = bend_EIw[lv, e] * vec3(zero, kap[1], kap[2])
            f = f - a[node_bend_col[q]] * m
        s = node_spring[n]
        if s >= 0:
            f = f + vec3(zero, zero, -spring_k[lv, s] * un[2] - spring_c[lv, s] * vn[2])
        for p in range(n_panto):
            if c_na[v, p] == n:
                f = f + vec3(zero, zero, (one - c_xi[v, p]) * c_f[v, p])
            if c_nb[v, p] == n:
                f = f + vec3(zero, zero, c_xi[v, p] * c_f[v, p])
        v_new = vn + dt * wp.cw_mul(inv_mass[lv, n], f)
        u_new = un + dt * v_new
        vel_out[v, n] = v_new
        u_out[v, n] = u_new
        sup = node_support[n]
        if sup >= 0 and record and smp < rec_uplift.shape[2]:
            rec_uplift[v, sup, smp] = u_new[2]
        # a displacement above 10 m or not finite stops the variant; the lowest such node is the
        # place (atomic min: deterministic whichever thread comes first)
        if not (wp.dot(u_new, u_new) <= scalar(100.0)):
            status[v] = 1
            fail_step[v] = step
            wp.atomic_min(fail_node, v, n)

    return pantograph_step, node_step
