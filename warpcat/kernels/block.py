"""The GPU block layout: one thread block per variant, its state in shared memory, many steps per launch.

The node layout (:mod:`warpcat.kernels.gather`) reads and writes every node's state in global
memory twice per step and launches two kernels per step. Here a variant's whole catenary state
(u and v of every node, float32) lives in the shared memory of one streaming multiprocessor for a
whole chunk of steps:

- ``S[par, n]`` holds (u, v) of node n; step k reads buffer ``par = k % 2`` and writes ``1 - par``,
  so neighbours read u_n while u_{n+1} is written (the same double buffer as the node layout).
- Lane 0 advances the pantographs from u_n (:func:`contact_locate`, :func:`pantograph_advance`) and
  broadcasts each contact (nodes, weight, force) through a small shared tile.
- Every lane then updates the nodes lane, lane + block_dim, ... with the node layout's gather
  (the same incidence lists and summation order, so it agrees with the other layouts to rounding;
  bit-identical on the CPU, where Warp runs one lane per block).
- Writes go through ``wp.tile_scatter_masked``, which ends with a block barrier; a one-element flag
  tile carries "some node ran away" to every lane so that the block stops as one.

Only the model's per-variant constants are read from global memory (L2-resident for a speed
sweep, whose variants share one line). The shared state costs 2 x 6 x 4 B per node: 211 kB for the
4402 nodes of ``benchmark-55m`` at 0.25 m, within the 227 kB an H100/H200 block may opt in to.
Longer lines, finer meshes or float64 do not fit; :func:`block_fits` says so, and a Batch asked for
the block layout then refuses with an InputError that names the node layout instead. The block
size is fixed at compile time with the kernel's launch bound (256 threads by default).
"""

import functools

import warp as wp

from warpcat.kernels.physics import make_funcs


def block_shared_bytes(n_nodes: int, n_panto: int, precision: str) -> int:
    """Shared memory [B] of the block kernel for a line of ``n_nodes`` nodes."""
    size = 4 if precision == "float32" else 8
    return 2 * n_nodes * 6 * size + n_panto * 4 * size + 64


def block_fits(n_nodes: int, n_panto: int, precision: str, device) -> bool:
    """True when the block kernel's shared state fits one block of ``device`` (a CUDA device)."""
    dev = wp.get_device(device)
    if dev.is_cpu:
        return True
    return block_shared_bytes(n_nodes, n_panto, precision) <= int(getattr(dev, "max_shared_memory_per_block", 0))


@functools.lru_cache(maxsize=None)
def make_block_kernel(n_nodes: int, n_panto: int, precision: str = "float32", block_dim: int = 256):
    """The block kernel for lines of ``n_nodes`` nodes and ``n_panto`` pantographs, launched with
    ``block_dim`` threads per block (tile shapes are compile-time constants, so one kernel per line
    size; Warp caches the compiled module). The block size is also the kernel's CUDA launch bound,
    so that the compiler keeps the registers per thread within what a block of that size may use
    (without it, 512 threads ask for more registers than an SM has)."""
    fn = make_funcs(precision)
    scalar, vec3, bar_force = fn.scalar, fn.vec3, fn.bar_force
    contact_locate, pantograph_advance = fn.contact_locate, fn.pantograph_advance
    record_pantographs, dropper_slack = fn.record_pantographs, fn.dropper_slack
    vec4 = wp.types.vector(4, scalar)
    vec6 = wp.types.vector(6, scalar)
    N = int(n_nodes)
    NP = int(n_panto)

    @wp.kernel(enable_backward=False, module="unique", launch_bounds=int(block_dim))
    def advance_block(
        # Model (topology, shared by the batch):
        bar_i: wp.array(dtype=int), bar_j: wp.array(dtype=int), bar_tonly: wp.array(dtype=int),
        bar_dropper: wp.array(dtype=int), bend_i: wp.array(dtype=int), bend_j: wp.array(dtype=int),
        bend_k: wp.array(dtype=int), cw_node: wp.array(dtype=int),
        node_bar_ptr: wp.array(dtype=int), node_bar: wp.array(dtype=int), node_bar_end: wp.array(dtype=int),
        node_bend_ptr: wp.array(dtype=int), node_bend: wp.array(dtype=int), node_bend_col: wp.array(dtype=int),
        node_spring: wp.array(dtype=int), node_support: wp.array(dtype=int),
        # Model (per variant):
        bar_dX: wp.array2d(dtype=vec3), bar_L: wp.array2d(dtype=scalar), bar_T0: wp.array2d(dtype=scalar),
        bar_k: wp.array2d(dtype=scalar), bar_ct: wp.array2d(dtype=scalar), bar_ca: wp.array2d(dtype=scalar),
        bend_abc: wp.array2d(dtype=vec3), bend_EIw: wp.array2d(dtype=scalar),
        spring_k: wp.array2d(dtype=scalar), spring_c: wp.array2d(dtype=scalar),
        inv_mass: wp.array2d(dtype=vec3), mass: wp.array2d(dtype=scalar), f_static: wp.array2d(dtype=vec3),
        cw_x: wp.array2d(dtype=scalar), cw_z: wp.array2d(dtype=scalar),
        alpha: wp.array(dtype=scalar), beta: wp.array(dtype=scalar), dt_arr: wp.array(dtype=scalar),
        speed: wp.array(dtype=scalar), spacing: wp.array(dtype=scalar), kc: wp.array(dtype=scalar),
        head_z0: wp.array(dtype=scalar), line_x0: wp.array(dtype=scalar), line_x1: wp.array(dtype=scalar),
        p_mass: wp.array2d(dtype=scalar), p_k: wp.array2d(dtype=scalar), p_c: wp.array2d(dtype=scalar),
        p_mu: wp.array2d(dtype=scalar), p_vreg: wp.array(dtype=scalar), p_uplift: wp.array(dtype=scalar),
        n_stage: int, step0: int, n_steps: int, steps_per_sample: int, line_of: wp.array(dtype=int),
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
        lv = line_of[v]  # the variant's line: its arrays are shared by the variants of that line
        if status[v] != 0:  # the same for every lane of the block: no barrier is skipped
            return
        nb_lanes = wp.block_dim()
        npt = (N + nb_lanes - 1) // nb_lanes  # nodes per lane
        zero = scalar(0.0)
        one = scalar(1.0)
        dt = dt_arr[v]
        av = alpha[v]
        bv = beta[v]
        S = wp.tile_zeros(shape=(2, N), dtype=vec6, storage="shared")
        contact = wp.tile_zeros(shape=NP, dtype=vec4, storage="shared")  # (node a, node b, xi, force)
        stop = wp.tile_zeros(shape=1, dtype=int, storage="shared")
        for q in range(npt):
            n = q * nb_lanes + lane
            ok = n < N
            nn = wp.min(n, N - 1)
            x = u[v, nn]
            y = vel[v, nn]
            wp.tile_scatter_masked(S, 0, nn, vec6(x[0], x[1], x[2], y[0], y[1], y[2]), ok)
        par = int(0)
        for step in range(step0, step0 + n_steps):
            t = scalar(step) * dt
            record = (step + 1) % steps_per_sample == 0
            smp = (step + 1) // steps_per_sample - 1
            # --- pantographs from u_n (lane 0), contacts broadcast to the block
            for p in range(NP):
                c = vec4(-one, -one, zero, zero)
                if lane == 0:
                    fc = zero
                    e, xi = contact_locate(v, p, t, cw_x, line_x0, line_x1, speed, spacing, p_elem)
                    if e >= 0:
                        na = cw_node[e]
                        nb = cw_node[e + 1]
                        fc = pantograph_advance(v, p, e, xi, wp.tile_extract(S, par, na)[2],
                                                wp.tile_extract(S, par, nb)[2], dt, n_stage, cw_z, kc, head_z0,
                                                p_mass, p_k, p_c, p_mu, p_vreg, p_uplift, py, pv)
                        c = vec4(scalar(na), scalar(nb), xi, fc)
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
                    f = f_static[lv, n] - av * mass[lv, n] * vn
                    for r in range(node_bar_ptr[n], node_bar_ptr[n + 1]):
                        b = node_bar[r]
                        si = wp.tile_extract(S, par, bar_i[b])
                        sj = wp.tile_extract(S, par, bar_j[b])
                        fb, T = bar_force(bar_dX[lv, b], vec3(sj[0] - si[0], sj[1] - si[1], sj[2] - si[2]),
                                          vec3(sj[3] - si[3], sj[4] - si[4], sj[5] - si[5]), bar_L[lv, b],
                                          bar_T0[lv, b], bar_k[lv, b], bar_ct[lv, b], bar_ca[lv, b], bar_tonly[b])
                        if node_bar_end[r] == 0:
                            f = f + fb
                            d = bar_dropper[b]
                            if d >= 0:  # the dropper's first node keeps its bookkeeping
                                if dropper_slack(v, d, T, dt, slack_prev, slack_time, slack_events) == 1:
                                    if record and smp < rec_slack.shape[1]:
                                        wp.atomic_add(rec_slack, v, smp, 1)
                        else:
                            f = f - fb
                    for r in range(node_bend_ptr[n], node_bend_ptr[n + 1]):
                        e = node_bend[r]
                        a = bend_abc[lv, e]
                        si = wp.tile_extract(S, par, bend_i[e])
                        sj = wp.tile_extract(S, par, bend_j[e])
                        sk = wp.tile_extract(S, par, bend_k[e])
                        kap = (a[0] * (vec3(si[0], si[1], si[2]) + bv * vec3(si[3], si[4], si[5]))
                               + a[1] * (vec3(sj[0], sj[1], sj[2]) + bv * vec3(sj[3], sj[4], sj[5]))
                               + a[2] * (vec3(sk[0], sk[1], sk[2]) + bv * vec3(sk[3], sk[4], sk[5])))
                        m = bend_EIw[lv, e] * vec3(zero, kap[1], kap[2])
                        f = f - a[node_bend_col[r]] * m
                    sp = node_spring[n]
                    if sp >= 0:
                        f = f + vec3(zero, zero, -spring_k[lv, sp] * un[2] - spring_c[lv, sp] * vn[2])
                    for p in range(NP):
                        c = wp.tile_extract(contact, p)
                        if int(c[0]) == n:
                            f = f + vec3(zero, zero, (one - c[2]) * c[3])
                        if int(c[1]) == n:
                            f = f + vec3(zero, zero, c[2] * c[3])
                    v_new = vn + dt * wp.cw_mul(inv_mass[lv, n], f)
                    u_new = un + dt * v_new
                    s_new = vec6(u_new[0], u_new[1], u_new[2], v_new[0], v_new[1], v_new[2])
                    sup = node_support[n]
                    if sup >= 0 and record and smp < rec_uplift.shape[2]:
                        rec_uplift[v, sup, smp] = u_new[2]
                    # a displacement above 10 m or not finite stops the variant; the lowest such
                    # node is the place (atomic min: deterministic whichever lane comes first)
                    if not (wp.dot(u_new, u_new) <= scalar(100.0)):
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
                    if record_pantographs(v, smp, steps_per_sample, NP, n_stage, head_z0, acc_f, acc_loss, py,
                                          rec_force, rec_loss, rec_head_z, rec_stage, fail_node) == 0:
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

    return advance_block
