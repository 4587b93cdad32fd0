"""Every law of the engine, once: value-in/value-out ``@wp.func``s shared by all kernel layouts.

A layout decides only where the values come from (global arrays, shared-memory tiles, registers,
SIMD lanes) and calls these functions. They are generic (``typing.Any`` arguments), so one
definition serves every precision and every form of the values:

- *one value per thread*: scalars of ``float32``/``float64`` and ``vec3`` vectors (the variant
  loop, the gather layout, the block layout);
- *lanes*: Warp vectors of W values, one per node of a block of nodes (the chain layout's SIMD
  lanes); a "vector" quantity is then passed as its three components, each a lane vector.

The element-wise helpers :func:`emul`, :func:`ediv`, :func:`esqrt` are ``*``, ``/`` and ``sqrt``
on scalars and the component-wise operations on lane vectors, so a law written with them performs
the same operations in the same order in every layout: the layouts agree bit for bit on the CPU
(whose Warp code has no fused multiply-adds; tests/test_layouts.py, tests/test_chain_kernel.py,
tests/test_block_kernel.py) and to rounding on a GPU.

State is the displacement u from the static configuration X (and its velocity), never absolute
coordinates: a bar's elongation is computed as (2 dX.du + du.du) / (l + L), so float32 keeps its
relative precision on the small quantities (docs/engine.md, "precision").

Time stepping: central differences with lagged (half-step) velocities, i.e. the leapfrog
    v_{n+1/2} = v_{n-1/2} + dt M^-1 (f_ext + f_int(u_n) - C v_{n-1/2}),  u_{n+1} = u_n + dt v_{n+1/2}.
"""
from typing import Any

import warp as wp

from warpcat.spec.case_schema import MAX_PANTOGRAPH_STAGES

#: a node whose displacement exceeds this [m] (or is not finite) stops its variant: the run has
#: become unstable (a real catenary moves by centimetres)
RUNAWAY_DISPLACEMENT_M = 10.0
RUNAWAY_SQUARED_M2 = wp.constant(RUNAWAY_DISPLACEMENT_M * RUNAWAY_DISPLACEMENT_M)

#: stages of a pantograph that the layouts with a runtime stage count hold (the block layout is
#: compiled for its batch's count): the case files' limit (real lumped pantograph models have 2 to 4)
MAX_STAGES = MAX_PANTOGRAPH_STAGES


# --------------------------------------------------------------------------- element-wise helpers


@wp.func
def emul(a: wp.float32, b: wp.float32):
    """a * b (element-wise for lane vectors and vec3)."""
    return a * b


@wp.func
def emul(a: wp.float64, b: wp.float64):
    return a * b


@wp.func
def emul(a: Any, b: Any):
    return wp.cw_mul(a, b)


@wp.func
def ediv(a: wp.float32, b: wp.float32):
    """a / b (element-wise for lane vectors)."""
    return a / b


@wp.func
def ediv(a: wp.float64, b: wp.float64):
    return a / b


@wp.func
def ediv(a: Any, b: Any):
    return wp.cw_div(a, b)


@wp.func
def esqrt(x: wp.float32):
    """sqrt(x) (element-wise for lane vectors)."""
    return wp.sqrt(x)


@wp.func
def esqrt(x: wp.float64):
    return wp.sqrt(x)


@wp.func
def esqrt(x: Any):
    r = type(x)()
    for k in range(wp.static(len(x))):
        r[k] = wp.sqrt(x[k])
    return r


@wp.func
def tension_only_cut(T: wp.float32, tension_only: int):
    """A tension-only bar (a dropper) carries no compression: (max(T, 0), 1 if taut else 0)."""
    taut = wp.float32(1.0)
    if tension_only != 0 and T < wp.float32(0.0):
        return wp.float32(0.0), wp.float32(0.0)
    return T, taut


@wp.func
def tension_only_cut(T: wp.float64, tension_only: int):
    taut = wp.float64(1.0)
    if tension_only != 0 and T < wp.float64(0.0):
        return wp.float64(0.0), wp.float64(0.0)
    return T, taut


@wp.func
def tension_only_cut(T: Any, tension_only: int):
    taut = type(T)(1.0)
    out = T
    for k in range(wp.static(len(T))):
        if tension_only != 0 and T[k] < type(T[k])(0.0):
            out[k] = type(T[k])(0.0)
            taut[k] = type(T[k])(0.0)
    return out, taut


# --------------------------------------------------------------------------- the line


@wp.func
def bar_force_xyz(dXx: Any, dXy: Any, dXz: Any, dux: Any, duy: Any, duz: Any, dvx: Any, dvy: Any, dvz: Any,
                  L: Any, T0: Any, k: Any, ct: Any, ca: Any, tension_only: int):
    """Perturbation force on node i of a bar i -> j [N] by component, and its tension [N].

    dX: static vector X_j - X_i [m]; du, dv: relative displacement and velocity [m], [m/s];
    L: static length [m]; T0: static tension [N]; k: axial stiffness [N/m];
    ct, ca: transverse and axial damping coefficients [N s/m]; tension_only: 1 for a dropper.
    The force on i is T d/l minus its static value T0 dX/L (which the static loads balance),
    written as (T - T0) d/l + T0 (du/l - dX dl/(l L)) so that it is small where the bar barely
    moves; then the damping, transverse ct and (while taut) axial ca.
    Returns (fx, fy, fz, T)."""
    dd = emul(dXx, dux) + emul(dXy, duy) + emul(dXz, duz)
    uu = emul(dux, dux) + emul(duy, duy) + emul(duz, duz)
    dx = dXx + dux
    dy = dXy + duy
    dz = dXz + duz
    two = type(L)(2.0)
    dl = ediv(emul(two, dd) + uu, esqrt(emul(dx, dx) + emul(dy, dy) + emul(dz, dz)) + L)
    l = L + dl
    T = T0 + emul(k, dl)
    # two reciprocals instead of nine divisions: a division costs several times a
    # multiplication on a GPU (docs/performance.md)
    one = type(L)(1.0)
    il = ediv(one, l)
    iL = ediv(one, L)
    ex = emul(dXx, iL)
    ey = emul(dXy, iL)
    ez = emul(dXz, iL)
    T, taut = tension_only_cut(T, tension_only)
    c1 = emul(T - T0, il)
    q = emul(emul(dl, il), iL)
    fx = emul(c1, dx) + emul(T0, emul(dux, il) - emul(dXx, q))
    fy = emul(c1, dy) + emul(T0, emul(duy, il) - emul(dXy, q))
    fz = emul(c1, dz) + emul(T0, emul(duz, il) - emul(dXz, q))
    dva = emul(dvx, ex) + emul(dvy, ey) + emul(dvz, ez)
    cad = emul(emul(taut, ca), dva)
    fx = fx + emul(ct, dvx - emul(dva, ex)) + emul(cad, ex)
    fy = fy + emul(ct, dvy - emul(dva, ey)) + emul(cad, ey)
    fz = fz + emul(ct, dvz - emul(dva, ez)) + emul(cad, ez)
    return fx, fy, fz, T


@wp.func
def bar_force(dX: Any, du: Any, dv: Any, L: Any, T0: Any, k: Any, ct: Any, ca: Any, tension_only: int):
    """:func:`bar_force_xyz` of vec3 values: (force on node i [N], tension [N])."""
    fx, fy, fz, T = bar_force_xyz(dX[0], dX[1], dX[2], du[0], du[1], du[2], dv[0], dv[1], dv[2],
                                  L, T0, k, ct, ca, tension_only)
    return type(dX)(fx, fy, fz), T


@wp.func
def bending_moment_component(a0: Any, a1: Any, a2: Any, EIw: Any, ui: Any, vi: Any, uj: Any, vj: Any,
                             uk: Any, vk: Any, beta: Any):
    """One transverse component of the bending of a triplet of wire nodes (i, j, k), linear about
    the static shape: EI w kappa [N m], kappa = a0 (u_i + beta v_i) + a1 (u_j + beta v_j) +
    a2 (u_k + beta v_k) the three-node curvature [1/m] of the displacement (with its
    stiffness-proportional damping). The force on each node is -a_c EI w kappa (its weight a_c)."""
    kap = emul(a0, ui + beta * vi) + emul(a1, uj + beta * vj) + emul(a2, uk + beta * vk)
    return emul(EIw, kap)


@wp.func
def bending_moment(abc: Any, EIw: Any, ui: Any, vi: Any, uj: Any, vj: Any, uk: Any, vk: Any, beta: Any):
    """:func:`bending_moment_component` of vec3 node states: the moment vector (0, y, z), for the
    transverse displacements y and z (the bending acts on those only). ``abc``: the weights
    (a0, a1, a2) [1/m^2]; ``EIw``: EI times the triplet's length share [N m^3]."""
    my = bending_moment_component(abc[0], abc[1], abc[2], EIw, ui[1], vi[1], uj[1], vj[1], uk[1], vk[1], beta)
    mz = bending_moment_component(abc[0], abc[1], abc[2], EIw, ui[2], vi[2], uj[2], vj[2], uk[2], vk[2], beta)
    return type(ui)(type(my)(0.0), my, mz)


@wp.func
def support_spring_force(k: Any, c: Any, uz: Any, vz: Any):
    """Vertical force of a support spring [N]: stiffness k [N/m], damping c [N s/m] about the
    static position (uz [m], vz [m/s])."""
    return emul(-k, uz) - emul(c, vz)


@wp.func
def dropper_slack(v: int, d: int, T: Any, dt: Any, slack_prev: wp.array2d(dtype=int),
                  slack_time: wp.array2d(dtype=Any), slack_events: wp.array2d(dtype=int)):
    """Bookkeeping of dropper d of variant v at tension T [N] in a step of dt [s]: its slack time
    [s] (``slack_time``, (V, D)), its slack events (taut -> slack) and its state for the next step.
    Returns 1 when the dropper is slack."""
    slack = int(0)
    if T <= type(T)(0.0):
        slack = 1
        slack_time[v, d] = slack_time[v, d] + dt
    if slack == 1 and slack_prev[v, d] == 0:
        slack_events[v, d] = slack_events[v, d] + 1
    slack_prev[v, d] = slack
    return slack


@wp.func
def node_update(u: Any, vel: Any, f: Any, inv_mass: Any, dt: Any):
    """The leapfrog step of a node: v_{n+1/2} = v_{n-1/2} + dt M^-1 f, u_{n+1} = u_n + dt v_{n+1/2}
    (``inv_mass``: the inverse mass in each direction the node moves in, 0 where it is held).
    Returns (u_{n+1}, v_{n+1/2})."""
    v_new = vel + dt * emul(inv_mass, f)
    return u + dt * v_new, v_new


@wp.func
def runaway_squared(u2: Any):
    """True when a node with |u|^2 = u2 [m^2] has run away (beyond :data:`RUNAWAY_DISPLACEMENT_M`)
    or is not finite ("not <=" is also true for NaN)."""
    return not (u2 <= type(u2)(RUNAWAY_SQUARED_M2))


@wp.func
def runaway(u: Any):
    """:func:`runaway_squared` of a displacement vector u [m]."""
    return runaway_squared(wp.dot(u, u))


# --------------------------------------------------------------------------- pantograph and contact


@wp.func
def head_position(x0: Any, speed: Any, t: Any, p: int, spacing: Any):
    """Position along the line [m] of pantograph p's head at time t [s]: the front head (p = 0)
    starts at x0 [m] and moves at ``speed`` [m/s]; the others follow ``spacing`` [m] apart."""
    return x0 + speed * t - type(x0)(p) * spacing


@wp.func
def head_on_line(x: Any, x0: Any, x1: Any):
    """True while a head at x [m] is on the contact wire, whose first and last nodes are at x0, x1 [m]."""
    return x >= x0 and x <= x1


@wp.func
def head_past(e: int, x: Any, x_end: Any, last: int):
    """True when a head at x [m] has passed the end x_end [m] of contact-wire element e (a wire whose
    nodes end at index ``last`` - 1; its last element holds the head to the wire's end): the walk goes
    on to e + 1."""
    return e < last - 2 and x_end <= x


@wp.func
def contact_locate(e_walk: int, x: Any, x0: Any, x1: Any, cw_x: wp.array2d(dtype=Any), line: int, first: int,
                   last: int):
    """Where a head at x [m] is on one contact wire: its nodes are ``cw_x[line, first:last]`` (their
    positions [m], ascending); the head runs on the line from x0 to x1 [m]. Returns (the element
    under the head, -1 while it is off this wire; the element the next step's walk starts from).
    The walk goes forward from ``e_walk``, this step's start: the head moves forward; before the
    wire it starts again at its first element, past the wire it stays."""
    e = int(-1)
    walk = e_walk
    wx0 = wp.max(x0, cw_x[line, first])
    wx1 = wp.min(x1, cw_x[line, last - 1])
    if head_on_line(x, wx0, wx1):
        e = wp.max(e_walk, first)  # a walk not yet on this wire starts at its first element
        while head_past(e, x, cw_x[line, e + 1], last):
            e += 1
        walk = e
    elif x < wx0:
        walk = first
    return e, walk


@wp.func
def on_strip(y_wire: Any, strip_half: Any):
    """True when a contact wire at lateral position y_wire [m] (from the track centre, where the head
    runs) lies on the contact strip of half length strip_half [m]."""
    return wp.abs(y_wire) <= strip_half


@wp.func
def element_place(x: Any, xa: Any, xb: Any):
    """The place xi in [0, 1] of x [m] on an element from xa to xb [m]."""
    return (x - xa) / (xb - xa)


@wp.func
def contact_force(kc: Any, head_z: Any, xi: Any, za: Any, zb: Any, uza: Any, uzb: Any):
    """Penalty contact force [N] of a head at height head_z [m] on a contact-wire element with nodes
    at static heights za, zb [m] displaced by uza, uzb [m], the head at xi in [0, 1] along it: kc
    [N/m] times the penetration into the wire (interpolated linearly), unilateral."""
    one = type(xi)(1.0)
    zw = (one - xi) * (za + uza) + xi * (zb + uzb)
    pen = head_z - zw
    fc = type(xi)(0.0)
    if pen > type(xi)(0.0):
        fc = kc * pen
    return fc


@wp.func
def contact_on_nodes(xi: Any, fc: Any):
    """The contact force fc [N] of a head at xi in [0, 1] along a contact-wire element, shared by the
    element's two nodes as the penetration was interpolated: ((1 - xi) fc, xi fc) [N]."""
    return (type(xi)(1.0) - xi) * fc, xi * fc


@wp.func
def pantograph_stages(y: Any, w: Any, n_stage: int, fc: Any, dt: Any, ks: Any, cs: Any, mus: Any, ms: Any,
                      vreg: Any, uplift: Any):
    """One pantograph's stage heights y [m] and speeds w [m/s] (vectors; stage 0 is the head)
    advanced by dt [s] under the contact force fc [N] on the head.

    Stage s is joined to s + 1 (the last to the roof) by a spring ks [N/m] preloaded with the
    uplift force, a damper cs [N s/m] and Coulomb friction mus [N] regularised as
    mu clamp(dv / vreg, -1, 1) (an exact sign function makes an explicit scheme chatter); the
    uplift force (static + aerodynamic) [N] acts on the lowest stage; ms: the stage masses [kg]
    (ks, cs, mus, ms: indexable by stage, vectors or arrays). The first ``n_stage`` entries of the
    vectors are the stages; the loops run over the vectors' length (unrolled, so the vectors stay
    in registers on a GPU) and leave the other entries alone. Returns (y, w)."""
    zero = type(fc)(0.0)
    one = type(fc)(1.0)
    yy = y
    ww = w
    fup = -fc
    for s in range(wp.static(len(y))):
        if s < n_stage:
            y_below = zero
            v_below = zero
            if s + 1 < n_stage:
                y_below = yy[wp.min(s + 1, wp.static(len(y)) - 1)]
                v_below = ww[wp.min(s + 1, wp.static(len(y)) - 1)]
            rel = yy[s] - y_below
            relv = ww[s] - v_below
            preload = uplift
            if s + 1 == n_stage:
                preload = zero
            fs = preload - ks[s] * rel - cs[s] * relv - mus[s] * wp.clamp(relv / vreg, -one, one)
            ftot = fup + fs
            if s + 1 == n_stage:
                ftot = ftot + uplift
            ww[s] = ww[s] + dt * ftot / ms[s]
            fup = -fs  # reaction on the stage below
    for s in range(wp.static(len(y))):
        if s < n_stage:
            yy[s] = yy[s] + dt * ww[s]
    return yy, ww


@wp.func
def pantograph_sample(acc_f: Any, acc_loss: Any, inv_n: Any, head_z0: Any, y0: Any):
    """A recorded sample of a pantograph from its sums over the sample's steps: the mean contact
    force [N] and the share of steps without contact [-] (``inv_n`` = 1 / steps per sample), the
    head height [m] (``y0``: the head's displacement); and whether force and head are finite.
    Returns (force, loss, head_z, finite)."""
    finite = wp.isfinite(acc_f) and wp.isfinite(y0)
    return acc_f * inv_n, acc_loss * inv_n, head_z0 + y0, finite
