"""The pantographs of a variant on global arrays, for the layouts that keep their state there (the
variant loop, the gather layout and the chain layout; the block layout keeps it in registers).

Each function loads its values from the batch's arrays, calls the laws of
:mod:`warpcat.kernels.physics` and stores the result: the laws themselves are not repeated here.
"""
import functools
from types import SimpleNamespace

import warp as wp

from warpcat.kernels.physics import (MAX_STAGES, contact_force, contact_locate, element_place, head_position,
                                     pantograph_sample, pantograph_stages)


@functools.lru_cache(maxsize=None)
def pantograph_funcs(precision: str):
    """``locate``, ``advance`` and ``record`` for state of ``precision`` (a namespace)."""
    scalar = wp.float32 if precision == "float32" else wp.float64
    vstage = wp.types.vector(MAX_STAGES, scalar)

    @wp.func
    def locate(v: int, p: int, t: scalar, cw_node: wp.array(dtype=int), cw_x: wp.array2d(dtype=scalar),
               line_x0: wp.array(dtype=scalar), line_x1: wp.array(dtype=scalar), speed: wp.array(dtype=scalar),
               spacing: wp.array(dtype=scalar), lv: int, p_elem: wp.array2d(dtype=int)):
        """The contact-wire element e under pantograph p of variant v at time t (-1: off the line;
        lv: the variant's line), its nodes (na, nb) and the head's place xi in it; the element
        the next walk starts from is kept in ``p_elem``. Returns (e, na, nb, xi)."""
        x = head_position(line_x0[v], speed[v], t, p, spacing[v])
        e, walk = contact_locate(p_elem[v, p], x, line_x0[v], line_x1[v], cw_x, lv)
        p_elem[v, p] = walk
        na = int(-1)
        nb = int(-1)
        xi = scalar(0.0)
        if e >= 0:
            na = cw_node[e]
            nb = cw_node[e + 1]
            xi = element_place(x, cw_x[lv, e], cw_x[lv, e + 1])
        return e, na, nb, xi

    @wp.func
    def advance(v: int, p: int, e: int, xi: scalar, uz_a: scalar, uz_b: scalar, dt: scalar, n_stage: int,
                lv: int, cw_z: wp.array2d(dtype=scalar), kc: wp.array(dtype=scalar), head_z0: wp.array(dtype=scalar),
                p_mass: wp.array2d(dtype=scalar), p_k: wp.array2d(dtype=scalar), p_c: wp.array2d(dtype=scalar),
                p_mu: wp.array2d(dtype=scalar), p_vreg: wp.array(dtype=scalar), p_uplift: wp.array(dtype=scalar),
                py: wp.array3d(dtype=scalar), pv: wp.array3d(dtype=scalar)):
        """The contact force [N] of pantograph p of variant v on contact-wire element e (its nodes
        displaced vertically by uz_a, uz_b [m], the head at xi), and its stages advanced by dt."""
        y = vstage()
        w = vstage()
        for s in range(n_stage):
            y[s] = py[v, p, s]
            w[s] = pv[v, p, s]
        fc = contact_force(kc[v], head_z0[v] + y[0], xi, cw_z[lv, e], cw_z[lv, e + 1], uz_a, uz_b)
        y, w = pantograph_stages(y, w, n_stage, fc, dt, p_k[v], p_c[v], p_mu[v], p_mass[v], p_vreg[v], p_uplift[v])
        for s in range(n_stage):
            py[v, p, s] = y[s]
            pv[v, p, s] = w[s]
        return fc

    @wp.func
    def record(v: int, smp: int, steps_per_sample: int, n_panto: int, n_stage: int, head_z0: wp.array(dtype=scalar),
               acc_f: wp.array2d(dtype=scalar), acc_loss: wp.array2d(dtype=scalar), py: wp.array3d(dtype=scalar),
               rec_force: wp.array3d(dtype=scalar), rec_loss: wp.array3d(dtype=scalar),
               rec_head_z: wp.array3d(dtype=scalar), rec_stage: wp.array4d(dtype=scalar),
               fail_node: wp.array(dtype=int)):
        """Sample smp of every pantograph of variant v (:func:`pantograph_sample`; the sums are
        reset) and its stage heights. Returns 0, with fail_node = -1 - p, when pantograph p's force
        or head is not finite, else 1."""
        inv_n = scalar(1.0) / scalar(steps_per_sample)
        ok = int(1)
        for p in range(n_panto):
            f, loss, hz, finite = pantograph_sample(acc_f[v, p], acc_loss[v, p], inv_n, head_z0[v], py[v, p, 0])
            rec_force[v, p, smp] = f
            rec_loss[v, p, smp] = loss
            rec_head_z[v, p, smp] = hz
            if not finite:
                ok = 0
                fail_node[v] = -1 - p  # pantograph p
            acc_f[v, p] = scalar(0.0)
            acc_loss[v, p] = scalar(0.0)
            for s in range(n_stage):
                rec_stage[v, p, s, smp] = py[v, p, s]
        return ok

    return SimpleNamespace(scalar=scalar, locate=locate, advance=advance, record=record)
