"""Warp kernels of the explicit engine.

One kernel, :func:`make_kernels` (``advance``), advances every variant of a batch by a chunk of
time steps, one thread per variant with the time loop inside the kernel: on the CPU that is a
plain compiled loop per variant (the fastest layout there), on a GPU it runs V threads in parallel.
The physics lives in ``@wp.func``s so that other layouts can share it.

State is the displacement u from the static configuration X (and its velocity), never absolute
coordinates: a bar's elongation is computed as (2 dX.du + du.du) / (l + L), so float32 keeps its
relative precision on the small quantities (docs/engine.md, "precision").

Time stepping: central differences with lagged (half-step) velocities, i.e. the leapfrog
    v_{n+1/2} = v_{n-1/2} + dt M^-1 (f_ext + f_int(u_n) - C v_{n-1/2}),  u_{n+1} = u_n + dt v_{n+1/2}.
"""

import functools
from types import SimpleNamespace

import warp as wp


@functools.lru_cache(maxsize=None)
def make_funcs(precision: str = "float32"):
    """The physics as ``@wp.func``s for state of ``precision``, shared by every kernel layout."""
    scalar = wp.float32 if precision == "float32" else wp.float64
    vec3 = wp.types.vector(3, scalar)

    @wp.func
    def bar_force(dX: vec3, du: vec3, dv: vec3, L: scalar, T0: scalar, k: scalar, ct: scalar,
                  ca: scalar, tension_only: int):
        """Perturbation force on node i of a bar i->j [N], and its tension [N].

        dX: static vector X_j - X_i [m]; du, dv: relative displacement and velocity [m], [m/s];
        L: static length [m]; T0: static tension [N]; k: axial stiffness [N/m];
        ct, ca: transverse and axial damping coefficients [N s/m].
        Force on i is T d/l minus its static value T0 dX/L (which the static loads balance).
        """
        d = dX + du
        dl = (scalar(2.0) * wp.dot(dX, du) + wp.dot(du, du)) / (wp.length(d) + L)
        l = L + dl
        T = T0 + k * dl
        # two reciprocals instead of nine divisions: a division costs several times a
        # multiplication on a GPU (docs/performance.md); chain.py's bar_lanes does the same
        il = scalar(1.0) / l
        iL = scalar(1.0) / L
        e0 = dX * iL
        taut = scalar(1.0)
        if tension_only != 0 and T < scalar(0.0):
            T = scalar(0.0)
            taut = scalar(0.0)
        # T d/l - T0 dX/L = (T - T0) d/l + T0 (du/l - dX dl/(l L))
        f = ((T - T0) * il) * d + T0 * (du * il - dX * ((dl * il) * iL))
        dva = wp.dot(dv, e0)
        f = f + ct * (dv - dva * e0) + taut * ca * dva * e0
        return f, T

    @wp.func
    def contact_locate(
        v: int, p: int, t: scalar, cw_x: wp.array2d(dtype=scalar), line_x0: wp.array(dtype=scalar),
        line_x1: wp.array(dtype=scalar), speed: wp.array(dtype=scalar), spacing: wp.array(dtype=scalar),
        p_elem: wp.array2d(dtype=int),
    ):
        """Contact-wire element e under pantograph p at time t and the head's place xi in it [0, 1];
        e = -1 while the head is off the line. Walks on from the last element (p_elem)."""
        x = line_x0[v] + speed[v] * t - scalar(p) * spacing[v]
        n_cw = cw_x.shape[1]
        e = int(-1)
        xi = scalar(0.0)
        if x >= line_x0[v] and x <= line_x1[v]:
            e = p_elem[v, p]
            while e < n_cw - 2 and cw_x[v, e + 1] <= x:
                e += 1
            p_elem[v, p] = e
            xi = (x - cw_x[v, e]) / (cw_x[v, e + 1] - cw_x[v, e])
        elif x < line_x0[v]:
            p_elem[v, p] = 0
        return e, xi

    @wp.func
    def pantograph_advance(
        v: int, p: int, e: int, xi: scalar, uz_a: scalar, uz_b: scalar, dt: scalar, n_stage: int,
        cw_z: wp.array2d(dtype=scalar), kc: wp.array(dtype=scalar), head_z0: wp.array(dtype=scalar),
        p_mass: wp.array2d(dtype=scalar), p_k: wp.array2d(dtype=scalar), p_c: wp.array2d(dtype=scalar),
        p_mu: wp.array2d(dtype=scalar), p_vreg: wp.array(dtype=scalar), p_uplift: wp.array(dtype=scalar),
        py: wp.array3d(dtype=scalar), pv: wp.array3d(dtype=scalar),
    ):
        """Contact force [N] of pantograph p on contact-wire element e (vertical displacements uz_a,
        uz_b [m] of its nodes, head at xi); advances the pantograph's stages by dt [s].

        Penalty contact on the contact wire interpolated linearly between its nodes; the stages
        from the head down, spring/damper/regularised friction s joining stage s to s+1 (or the
        roof); the uplift force (static + aerodynamic) acts on the lowest stage."""
        zero = scalar(0.0)
        one = scalar(1.0)
        fc = zero
        zw = (one - xi) * (cw_z[v, e] + uz_a) + xi * (cw_z[v, e + 1] + uz_b)
        pen = head_z0[v] + py[v, p, 0] - zw
        if pen > zero:
            fc = kc[v] * pen
        fup = -fc
        for s in range(n_stage):
            y_below = zero
            v_below = zero
            if s + 1 < n_stage:
                y_below = py[v, p, s + 1]
                v_below = pv[v, p, s + 1]
            rel = py[v, p, s] - y_below
            relv = pv[v, p, s] - v_below
            preload = p_uplift[v]
            if s + 1 == n_stage:
                preload = zero
            fs = preload - p_k[v, s] * rel - p_c[v, s] * relv - p_mu[v, s] * wp.clamp(relv / p_vreg[v], -one, one)
            ftot = fup + fs
            if s + 1 == n_stage:
                ftot = ftot + p_uplift[v]
            pv[v, p, s] = pv[v, p, s] + dt * ftot / p_mass[v, s]
            fup = -fs  # reaction on the stage below
        for s in range(n_stage):
            py[v, p, s] = py[v, p, s] + dt * pv[v, p, s]
        return fc

    @wp.func
    def dropper_slack(
        v: int, d: int, T: scalar, dt: scalar, slack_prev: wp.array2d(dtype=int),
        slack_time: wp.array2d(dtype=scalar), slack_events: wp.array2d(dtype=int),
    ):
        """Bookkeeping of dropper d at tension T [N] in a step of dt [s]: slack time [s], slack
        events (taut -> slack), the state for the next step. Returns 1 when the dropper is slack."""
        slack = int(0)
        if T <= scalar(0.0):
            slack = 1
            slack_time[v, d] = slack_time[v, d] + dt
        if slack == 1 and slack_prev[v, d] == 0:
            slack_events[v, d] = slack_events[v, d] + 1
        slack_prev[v, d] = slack
        return slack

    @wp.func
    def record_pantographs(
        v: int, smp: int, steps_per_sample: int, n_panto: int, n_stage: int, head_z0: wp.array(dtype=scalar),
        acc_f: wp.array2d(dtype=scalar), acc_loss: wp.array2d(dtype=scalar), py: wp.array3d(dtype=scalar),
        rec_force: wp.array3d(dtype=scalar), rec_loss: wp.array3d(dtype=scalar),
        rec_head_z: wp.array3d(dtype=scalar), rec_stage: wp.array4d(dtype=scalar), fail_node: wp.array(dtype=int),
    ):
        """Sample smp of every pantograph: the mean contact force [N] and loss-of-contact share over
        the last steps_per_sample steps (the sums are reset), the head height [m] and the stages [m].
        Returns 0, with fail_node = -1 - p, when pantograph p's force or head is not finite, else 1."""
        inv_n = scalar(1.0) / scalar(steps_per_sample)
        ok = int(1)
        for p in range(n_panto):
            rec_force[v, p, smp] = acc_f[v, p] * inv_n
            rec_loss[v, p, smp] = acc_loss[v, p] * inv_n
            rec_head_z[v, p, smp] = head_z0[v] + py[v, p, 0]
            if not wp.isfinite(acc_f[v, p]) or not wp.isfinite(py[v, p, 0]):
                ok = 0
                fail_node[v] = -1 - p  # pantograph p
            acc_f[v, p] = scalar(0.0)
            acc_loss[v, p] = scalar(0.0)
            for s in range(n_stage):
                rec_stage[v, p, s, smp] = py[v, p, s]
        return ok

    @wp.func
    def pantograph_contact(
        v: int, p: int, t: scalar, dt: scalar, n_stage: int,
        cw_node: wp.array(dtype=int), cw_x: wp.array2d(dtype=scalar), cw_z: wp.array2d(dtype=scalar),
        u: wp.array2d(dtype=vec3), line_x0: wp.array(dtype=scalar), line_x1: wp.array(dtype=scalar),
        speed: wp.array(dtype=scalar), spacing: wp.array(dtype=scalar), kc: wp.array(dtype=scalar),
        head_z0: wp.array(dtype=scalar), p_mass: wp.array2d(dtype=scalar), p_k: wp.array2d(dtype=scalar),
        p_c: wp.array2d(dtype=scalar), p_mu: wp.array2d(dtype=scalar), p_vreg: wp.array(dtype=scalar),
        p_uplift: wp.array(dtype=scalar), py: wp.array3d(dtype=scalar), pv: wp.array3d(dtype=scalar),
        p_elem: wp.array2d(dtype=int),
    ):
        """Contact force of pantograph p at time t [N], its two contact-wire nodes and the weight of
        the second; advances the pantograph's stages by dt. Node -1: the head is off the line
        (the pantograph then does not move: it is before or past the line)."""
        fc = scalar(0.0)
        na = int(-1)
        nb = int(-1)
        e, xi = contact_locate(v, p, t, cw_x, line_x0, line_x1, speed, spacing, p_elem)
        if e >= 0:
            na = cw_node[e]
            nb = cw_node[e + 1]
            fc = pantograph_advance(v, p, e, xi, u[v, na][2], u[v, nb][2], dt, n_stage, cw_z, kc, head_z0,
                                    p_mass, p_k, p_c, p_mu, p_vreg, p_uplift, py, pv)
        return fc, na, nb, xi

    return SimpleNamespace(scalar=scalar, vec3=vec3, bar_force=bar_force, pantograph_contact=pantograph_contact,
                           contact_locate=contact_locate, pantograph_advance=pantograph_advance,
                           record_pantographs=record_pantographs, dropper_slack=dropper_slack)


@functools.lru_cache(maxsize=None)
def make_kernels(precision: str = "float32"):
    """The variant-loop kernel for state of ``precision`` ("float32" or "float64"); compiled once."""
    fn = make_funcs(precision)
    scalar, vec3, bar_force, pantograph_contact = fn.scalar, fn.vec3, fn.bar_force, fn.pantograph_contact
    record_pantographs, dropper_slack = fn.record_pantographs, fn.dropper_slack

    @wp.kernel(enable_backward=False, module="unique")
    def advance(
        # Model (topology, shared by the batch):
        bar_i: wp.array(dtype=int), bar_j: wp.array(dtype=int), bar_tonly: wp.array(dtype=int),
        bend_i: wp.array(dtype=int), bend_j: wp.array(dtype=int), bend_k: wp.array(dtype=int),
        spring_node: wp.array(dtype=int), cw_node: wp.array(dtype=int),
        support_node: wp.array(dtype=int), bar_dropper: wp.array(dtype=int),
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
        n_panto: int, n_stage: int, step0: int, n_steps: int, steps_per_sample: int, v0: int, line_of: wp.array(dtype=int),
        end_step: wp.array(dtype=int),
        # Data in/out (state):
        u: wp.array2d(dtype=vec3), vel: wp.array2d(dtype=vec3), force: wp.array2d(dtype=vec3),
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
        v = wp.tid() + v0  # v0: first variant of this launch (CPU threads advance disjoint ranges)
        lv = line_of[v]  # the variant's line: its arrays are shared by the variants of that line
        if status[v] != 0:
            return
        dt = dt_arr[v]
        n_nodes = u.shape[1]
        n_bars = bar_i.shape[0]
        n_bend = bend_i.shape[0]
        zero = scalar(0.0)
        one = scalar(1.0)
        for step in range(step0, wp.min(step0 + n_steps, end_step[v])):  # a variant stops at its own end
            t = scalar(step) * dt
            # --- constant loads (gravity, compensation, preloads) minus the static bar forces
            for n in range(n_nodes):
                force[v, n] = f_static[lv, n] - alpha[v] * mass[lv, n] * vel[v, n]
            # --- wires, droppers, locators (a dropper is slack in a step when its force from u_n is 0)
            n_slack = int(0)
            for b in range(n_bars):
                i = bar_i[b]
                j = bar_j[b]
                fb, T = bar_force(bar_dX[lv, b], u[v, j] - u[v, i], vel[v, j] - vel[v, i], bar_L[lv, b],
                                  bar_T0[lv, b], bar_k[lv, b], bar_ct[lv, b], bar_ca[lv, b], bar_tonly[b])
                force[v, i] = force[v, i] + fb
                force[v, j] = force[v, j] - fb
                d = bar_dropper[b]
                if d >= 0:
                    n_slack += dropper_slack(v, d, T, dt, slack_prev, slack_time, slack_events)
            # --- bending of the wires (transverse y, z), linear about the static shape
            for q in range(n_bend):
                a = bend_abc[lv, q]
                i = bend_i[q]
                j = bend_j[q]
                k = bend_k[q]
                kap = a[0] * (u[v, i] + beta[v] * vel[v, i]) + a[1] * (u[v, j] + beta[v] * vel[v, j]) + a[2] * (u[v, k] + beta[v] * vel[v, k])
                m = bend_EIw[lv, q] * vec3(zero, kap[1], kap[2])
                force[v, i] = force[v, i] - a[0] * m
                force[v, j] = force[v, j] - a[1] * m
                force[v, k] = force[v, k] - a[2] * m
            # --- support springs (vertical)
            for s in range(spring_node.shape[0]):
                n = spring_node[s]
                fz = -spring_k[lv, s] * u[v, n][2] - spring_c[lv, s] * vel[v, n][2]
                force[v, n] = force[v, n] + vec3(zero, zero, fz)
            # --- pantographs and penalty contact
            for p in range(n_panto):
                fc, na, nb, xi = pantograph_contact(v, p, t, dt, n_stage, cw_node, cw_x, cw_z, u, line_x0, line_x1,
                                                    speed, spacing, kc, head_z0, p_mass, p_k, p_c, p_mu, p_vreg,
                                                    p_uplift, py, pv, p_elem)
                if na >= 0:
                    force[v, na] = force[v, na] + vec3(zero, zero, (one - xi) * fc)
                    force[v, nb] = force[v, nb] + vec3(zero, zero, xi * fc)
                acc_f[v, p] = acc_f[v, p] + fc
                if fc <= zero:
                    acc_loss[v, p] = acc_loss[v, p] + one
            # --- update the catenary; a displacement above 10 m or not finite stops the variant
            # ("not <=" is also true for NaN), with the first such node as the place
            bad = int(-1)
            for n in range(n_nodes):
                vel[v, n] = vel[v, n] + dt * wp.cw_mul(inv_mass[lv, n], force[v, n])
                un = u[v, n] + dt * vel[v, n]
                u[v, n] = un
                if bad < 0 and not (wp.dot(un, un) <= scalar(100.0)):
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
                    ok = record_pantographs(v, smp, steps_per_sample, n_panto, n_stage, head_z0, acc_f, acc_loss,
                                            py, rec_force, rec_loss, rec_head_z, rec_stage, fail_node)
                    for s in range(support_node.shape[0]):
                        rec_uplift[v, s, smp] = u[v, support_node[s]][2]
                    rec_slack[v, smp] = n_slack
                    if ok == 0:
                        status[v] = 1
                        fail_step[v] = step
                        return

    return advance, scalar, vec3
