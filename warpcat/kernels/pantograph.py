"""The pantographs of a variant on global arrays, for the layouts that keep their state there (the
variant loop, the gather layout and the chain layout; the block layout keeps it in registers).

Each function loads its values from the batch's arrays, calls the laws of
:mod:`warpcat.kernels.physics` and stores the result: the laws themselves are not repeated here.
"""
import functools
from types import SimpleNamespace

import warp as wp

from warpcat.kernels.physics import (MAX_STAGES, contact_force, contact_locate, element_place, head_on_line,
                                     head_position, on_strip, pantograph_sample, pantograph_stages)


@functools.lru_cache(maxsize=None)
def pantograph_funcs(precision: str):
    """``on_line``, ``locate``, ``wire_force``, ``add_wire_force``, ``advance`` and ``record`` for state of
    ``precision`` (a namespace)."""
    scalar = wp.float32 if precision == "float32" else wp.float64
    vstage = wp.types.vector(MAX_STAGES, scalar)

    @wp.func
    def on_line(v: int, p: int, t: scalar, line_x0: wp.array(dtype=scalar), line_x1: wp.array(dtype=scalar),
                speed: wp.array(dtype=scalar), spacing: wp.array(dtype=scalar)):
        """True while pantograph p of variant v is on the line at time t (its stages move only then)."""
        return head_on_line(head_position(line_x0[v], speed[v], t, p, spacing[v]), line_x0[v], line_x1[v])

    @wp.func
    def locate(v: int, p: int, w: int, n_wire: int, t: scalar, cw_node: wp.array(dtype=int),
               cw_start: wp.array(dtype=int), cw_x: wp.array2d(dtype=scalar), cw_y: wp.array2d(dtype=scalar),
               line_x0: wp.array(dtype=scalar), line_x1: wp.array(dtype=scalar), speed: wp.array(dtype=scalar),
               spacing: wp.array(dtype=scalar), strip_half: wp.array(dtype=scalar), lv: int,
               p_elem: wp.array2d(dtype=int)):
        """The element e of contact wire w under pantograph p of variant v at time t (-1: the head is
        off the wire's length, or the wire off its contact strip; lv: the variant's line), its nodes
        (na, nb) and the head's place xi in it; the element the next walk on this wire starts from
        is kept in ``p_elem[v, p * n_wire + w]``. Returns (e, na, nb, xi)."""
        x = head_position(line_x0[v], speed[v], t, p, spacing[v])
        slot = p * n_wire + w
        e, walk = contact_locate(p_elem[v, slot], x, line_x0[v], line_x1[v], cw_x, lv, cw_start[w], cw_start[w + 1])
        p_elem[v, slot] = walk
        na = int(-1)
        nb = int(-1)
        xi = scalar(0.0)
        if e >= 0:
            xi = element_place(x, cw_x[lv, e], cw_x[lv, e + 1])
            one = scalar(1.0)
            if on_strip((one - xi) * cw_y[lv, e] + xi * cw_y[lv, e + 1], strip_half[v]):
                na = cw_node[e]
                nb = cw_node[e + 1]
            else:
                e = -1
                xi = scalar(0.0)
        return e, na, nb, xi

    @wp.func
    def wire_force(v: int, p: int, e: int, xi: scalar, uz_a: scalar, uz_b: scalar, lv: int,
                   cw_z: wp.array2d(dtype=scalar), kc: wp.array(dtype=scalar), head_z0: wp.array(dtype=scalar),
                   py: wp.array3d(dtype=scalar)):
        """The contact force [N] of pantograph p of variant v's head on contact-wire element e (its
        nodes displaced vertically by uz_a, uz_b [m], the head at xi)."""
        return contact_force(kc[v], head_z0[v] + py[v, p, 0], xi, cw_z[lv, e], cw_z[lv, e + 1], uz_a, uz_b)

    @wp.func
    def add_wire_force(v: int, p: int, w: int, n_wire: int, fw: scalar, acc_fw: wp.array2d(dtype=scalar)):
        """Adds contact wire w's force fw [N] on pantograph p to its sample sum (lines of several
        contact wires; with one, the wire's force is the total)."""
        if n_wire > 1:
            acc_fw[v, p * n_wire + w] = acc_fw[v, p * n_wire + w] + fw

    @wp.func
    def advance(v: int, p: int, fc: scalar, dt: scalar, n_stage: int, p_mass: wp.array2d(dtype=scalar),
                p_k: wp.array2d(dtype=scalar), p_c: wp.array2d(dtype=scalar), p_mu: wp.array2d(dtype=scalar),
                p_vreg: wp.array(dtype=scalar), p_uplift: wp.array(dtype=scalar), py: wp.array3d(dtype=scalar),
                pv: wp.array3d(dtype=scalar)):
        """Pantograph p of variant v's stages advanced by dt under the contact force fc [N] on its head
        (the sum over the contact wires)."""
        y = vstage()
        w = vstage()
        for s in range(n_stage):
            y[s] = py[v, p, s]
            w[s] = pv[v, p, s]
        y, w = pantograph_stages(y, w, n_stage, fc, dt, p_k[v], p_c[v], p_mu[v], p_mass[v], p_vreg[v], p_uplift[v])
        for s in range(n_stage):
            py[v, p, s] = y[s]
            pv[v, p, s] = w[s]

    @wp.func
    def record(v: int, smp: int, steps_per_sample: int, n_panto: int, n_stage: int, n_wire: int,
               head_z0: wp.array(dtype=scalar), acc_f: wp.array2d(dtype=scalar), acc_loss: wp.array2d(dtype=scalar),
               acc_fw: wp.array2d(dtype=scalar), py: wp.array3d(dtype=scalar), rec_force: wp.array3d(dtype=scalar),
               rec_loss: wp.array3d(dtype=scalar), rec_head_z: wp.array3d(dtype=scalar),
               rec_stage: wp.array4d(dtype=scalar), rec_force_wire: wp.array3d(dtype=scalar),
               fail_node: wp.array(dtype=int)):
        """Sample smp of every pantograph of variant v (:func:`pantograph_sample`; the sums are
        reset), its stage heights and, on a line of several contact wires, the force of each wire.
        Returns 0, with fail_node = -1 - p, when pantograph p's force or head is not finite, else 1."""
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
            if n_wire > 1:
                for w in range(n_wire):
                    rec_force_wire[v, p * n_wire + w, smp] = acc_fw[v, p * n_wire + w] * inv_n
                    acc_fw[v, p * n_wire + w] = scalar(0.0)
        return ok

    return SimpleNamespace(scalar=scalar, on_line=on_line, locate=locate, wire_force=wire_force,
                           add_wire_force=add_wire_force, advance=advance, record=record)
