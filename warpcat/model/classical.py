"""Classical closed-form statics of a catenary (the design office's dropper-length calculation).

Each wire is a cable of constant horizontal tension H under its weight w per length and
concentrated loads, hanging between "held points" of known height. Between two held points a and
b (a distance L apart), the cable's height is

    z(x) = z_a + (z_b - z_a) (x - x_a) / L - M(x) / H                       (cable equation)

with M(x) the bending moment of a simply supported beam of span L under the same loads, and the
cable pulls its held points down by R_a - H (z_b - z_a)/L and R_b + H (z_b - z_a)/L, R the beam
reactions. The calculation, in the vertical plane:

1. contact wire: held at its design height (the pre-sag profile) at every dropper and at the line
   ends; between the last dropper of one span and the first of the next it hangs freely (the steady
   arm carries no static vertical load, the benchmark's convention) -> dropper forces; a twin contact
   wire is a second such cable, with its own weight and tension, held at the same design heights at its
   own droppers (or, with yokes, both held at the yokes' droppers, each dropper carrying both wires'
   loads and its yoke);
2. stitch wires (stitched catenary): held at their clamps on the messenger, loaded by their droppers;
3. messenger wire: held at the supports at the encumbrance height, loaded by the droppers (of both
   contact wires, which hang from the same nodes) and the stitch-wire clamps -> messenger height at
   every dropper;
4. dropper length = upper wire height - contact wire height at the dropper. Dropper masses depend
   on the lengths and the stitch-wire clamp loads on the messenger heights, so 2-4 are iterated.

This is independent of the finite-element statics (:mod:`warpcat.model.statics`), which solves the
full nonlinear 3-D equilibrium and is checked against it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from warpcat.model.mesh import Mesh
from warpcat.spec.case import CatenarySpec
from warpcat.spec.sections import rise_at

G = 9.81  # gravitational acceleration [m/s^2]


@dataclass
class ClassicalStatics:
    """Result of the closed-form calculation.

    node_z_m: design height of every node [m] (pins: 0), shape (n_nodes,)
    dropper_force_N: dropper tension at its lower (contact-wire) end [N], shape (n_droppers,)
    dropper_length_m: vertical dropper length [m], shape (n_droppers,)
    contact_design_z_m: contact-wire design height at every dropper [m], shape (n_droppers,)
    """

    node_z_m: np.ndarray
    dropper_force_N: np.ndarray
    dropper_length_m: np.ndarray
    contact_design_z_m: np.ndarray


def cable(held_x, held_z, w, H, load_x, load_P, x_eval, H_change_x=(), H_change=()):
    """Heights of a cable between held points, and the loads it puts on them.

    held_x, held_z: held points, sorted [m], shape (k,)
    w: weight per length [N/m]; H: horizontal tension [N]
    load_x, load_P: concentrated downward loads [m], [N]; points not strictly inside a segment
        are ignored (a load on a held point goes to that point directly)
    x_eval: where to evaluate the height [m]
    H_change_x, H_change: optional piecewise-constant tension: on [H_change_x[2i], H_change_x[2i+1]]
        the tension is H + H_change[i] [N] (a stitched messenger between its stitch-wire clamps)
    Returns (z at x_eval [m], downward load on each held point [N]).

    Between held points the vertical tension component V = H z' grows by w per metre and by P at
    each load (H z'' = w); z follows by integrating V/H exactly (V is linear between break points),
    and V at the segment's start is fixed by the height of its end. With constant H this is the
    textbook z = z_a + (z_b - z_a)(x - x_a)/L - M(x)/H.
    """
    held_x = np.asarray(held_x, float)
    held_z = np.asarray(held_z, float)
    load_x = np.asarray(load_x, float)
    load_P = np.asarray(load_P, float)
    x_eval = np.asarray(x_eval, float)
    hc_x = np.asarray(H_change_x, float).reshape(-1, 2)
    hc = np.asarray(H_change, float)

    def tension(xm):
        out = np.full(len(xm), float(H))
        for (a, b), dH in zip(hc_x, hc):
            out[(xm > a) & (xm < b)] += dH
        return out

    z = np.full(len(x_eval), np.nan)
    on_held = np.zeros(len(held_x))
    for s in range(len(held_x) - 1):
        xa, xb, za, zb = held_x[s], held_x[s + 1], held_z[s], held_z[s + 1]
        inside = (load_x > xa + 1e-9) & (load_x < xb - 1e-9)
        px, pP = load_x[inside], load_P[inside]
        sel = (x_eval >= xa - 1e-9) & (x_eval <= xb + 1e-9)
        pts = np.unique(np.concatenate([[xa, xb], px, np.clip(hc_x.ravel(), xa, xb), x_eval[sel]]))
        left, right = pts[:-1], pts[1:]
        Hm = tension((left + right) / 2)
        # V with V(x_a+) = 0: w (x - x_a) + loads to the left (a load at p acts from p on)
        V_l = w * (left - xa) + np.array([pP[px <= x + 1e-12].sum() for x in left])
        V_r = V_l + w * (right - left)
        I1 = np.concatenate([[0.0], np.cumsum((V_l + V_r) / 2 * (right - left) / Hm)])
        I0 = np.concatenate([[0.0], np.cumsum((right - left) / Hm)])
        Va = (zb - za - I1[-1]) / I0[-1]
        Vb = Va + w * (xb - xa) + pP.sum()
        on_held[s] += -Va
        on_held[s + 1] += Vb
        z[sel] = za + np.interp(x_eval[sel], pts, Va * I0 + I1)
    return z, on_held


def messenger_tension_changes(cat: CatenarySpec, mesh: Mesh):
    """Intervals where a stitched messenger carries H_m - H_s, and the change [m], [N].

    A stitch wire of tension H_s pulls its two clamps towards each other, so the messenger between
    them carries H_m - H_s (equilibrium of the clamps along the line).
    """
    if cat.stitch_wire is None or not mesh.stitch_support:
        return np.zeros((0, 2)), np.zeros(0)
    half = cat.stitch_wire.length_m / 2
    sx = mesh.support_x_m
    xs = np.array([[sx[s] - half, sx[s] + half] for s in mesh.stitch_support])
    return xs, np.full(len(xs), -cat.stitch_wire.tension_N)


def presag_at_droppers(cat: CatenarySpec) -> np.ndarray:
    """Design pre-sag of the contact wire at each dropper of a span, positive downwards [m]."""
    p = np.asarray(cat.droppers.positions_m, float)
    if cat.presag.at_droppers_m is not None:
        return np.asarray(cat.presag.at_droppers_m, float)
    if len(p) < 2:
        return np.zeros(len(p))
    a, b = p[0], p[-1]
    return 4.0 * cat.presag.midspan_m * (p - a) * (b - p) / (b - a) ** 2


def contact_design_heights(cat: CatenarySpec, mesh: Mesh) -> np.ndarray:
    """The contact wire's design height [m] at every dropper of ``mesh`` (of one tension section), shape
    (n_droppers,): minus the pre-sag at the dropper's place in its span, plus the rise towards the anchors;
    at the droppers of an anchor span with a layout of its own, its ``design_heights_m`` or the rise alone
    (the pre-sag belongs to the line's dropper layout)."""
    span, index = np.asarray(mesh.dropper_span), np.asarray(mesh.dropper_index)
    own = np.zeros(len(span), bool)
    if cat.own_droppers:
        own = np.array([cat.own_droppers[s] is not None for s in span], bool)
    design = np.zeros(len(span))
    design[~own] = -presag_at_droppers(cat)[index[~own]]
    x = mesh.node_x_m[mesh.dropper_lower]
    if cat.rise_points_m:
        design = design + rise_at(cat, x)
    for s in np.unique(span[own]):
        here = own & (span == s)
        given = cat.own_droppers[s].design_heights_m
        if given is not None:
            design[here] = np.asarray(given, float)[index[here]]
    return design


def classical_statics(cat: CatenarySpec, mesh: Mesh, iterations: int = 8) -> ClassicalStatics:
    """Closed-form dropper lengths and design geometry of ``cat`` on ``mesh`` (module docstring).

    With a twin contact wire each contact wire is held at the design heights at its own droppers (its
    own weight, tension and steady-arm masses), and the messenger (or stitch wire) is loaded at each
    shared upper node by the droppers of both wires that hang there."""
    x = mesh.node_x_m
    z = np.zeros(mesh.n_nodes)
    dr = cat.droppers
    d_lower_x = x[mesh.dropper_lower]
    n_d = len(d_lower_x)
    design = contact_design_heights(cat, mesh)
    sx = mesh.support_x_m
    line_start, line_end = sx[0], sx[-1]
    # a tension section of a longer line rises out of the running height towards its anchors: the
    # contact wire's design heights, its ends and the messenger's supports rise together
    end_z = [0.0, 0.0]
    messenger_z = np.full(len(sx), cat.encumbrance_m)
    if cat.rise_points_m:
        end_z = list(rise_at(cat, [line_start, line_end]))
        messenger_z = messenger_z + rise_at(cat, sx)

    # 1. contact wires: each held at its droppers and the line ends
    arm_x, arm_P = [], []
    if cat.supports.steady_arm == "spring" and cat.supports.steady_arm_mass_kg > 0:
        arm_x = mesh.support_x_m[1:-1]
        arm_P = np.full(len(arm_x), cat.supports.steady_arm_mass_kg * G)
    F_low_wire = np.zeros(n_d)
    wire_of = mesh.dropper_wire if mesh.dropper_wire is not None else np.zeros(n_d, int)
    for w, (cw, spec) in enumerate(zip(mesh.contact_chains, cat.contact_wires)):
        mine = (wire_of == w) | (wire_of < 0)  # its own droppers, or the yokes' (which hold both wires)
        held_x = np.concatenate([[line_start], d_lower_x[mine], [line_end]])
        held_z = np.concatenate([end_z[:1], design[mine], end_z[1:]])
        wc, Hc = spec.mass_per_length_kg_per_m * G, spec.tension_N
        z[cw], on_held = cable(held_x, held_z, wc, Hc, arm_x, arm_P, x[cw])
        F_low_wire[mine] += on_held[1:-1]
    clamp_c = dr.clamp_mass_contact_kg * G
    if mesh.dropper_yoke_clamps is not None:  # a yoke's middle: at the design height, carrying its weight
        yoke = wire_of < 0
        z[mesh.dropper_lower[yoke]] = design[yoke]
        clamp_c = clamp_c + np.where(yoke, cat.twin_contact_wire.yoke_mass_kg * G, 0.0)
    clamp_m = dr.clamp_mass_messenger_kg * G

    length = np.full(n_d, cat.encumbrance_m)
    wm, Hm = cat.messenger_wire.mass_per_length_kg_per_m * G, cat.messenger_wire.tension_N
    mw = mesh.chains[1]
    stitch_chains = list(zip(mesh.chains[2:2 + len(mesh.stitch_support)], mesh.stitch_support))
    stitch_end_load = {s: (0.0, 0.0) for s in mesh.stitch_support}
    half = cat.stitch_wire.length_m / 2 if cat.stitch_wire is not None else 0.0
    dH_m = messenger_tension_changes(cat, mesh)
    for _ in range(iterations):
        m_d = dr.mass_per_length_kg_per_m * length
        F_low = F_low_wire + clamp_c + m_d * G / 2
        F_up = F_low + clamp_m + m_d * G / 2
        # 3. messenger wire (uses the stitch clamp loads of the previous pass)
        lx = list(x[mesh.dropper_upper][~mesh.dropper_on_stitch])
        lP = list(F_up[~mesh.dropper_on_stitch])
        for s in mesh.stitch_support:
            lx += [sx[s] - half, sx[s] + half]
            lP += list(stitch_end_load[s])
        z[mw], _ = cable(sx, messenger_z, wm, Hm, lx, lP, x[mw], *dH_m)
        # 2. stitch wires, held at their clamps on the messenger
        for c, s in stitch_chains:
            mine = mesh.dropper_on_stitch & np.isin(mesh.dropper_upper, c)
            ws, Hs = cat.stitch_wire.mass_per_length_kg_per_m * G, cat.stitch_wire.tension_N
            zc, on_ends = cable([x[c[0]], x[c[-1]]], [z[c[0]], z[c[-1]]], ws, Hs,
                                x[mesh.dropper_upper[mine]], F_up[mine], x[c[1:-1]])
            z[c[1:-1]] = zc
            stitch_end_load[s] = (on_ends[0], on_ends[1])
        length = z[mesh.dropper_upper] - z[mesh.dropper_lower]

    return ClassicalStatics(node_z_m=z, dropper_force_N=F_low, dropper_length_m=length,
                            contact_design_z_m=design)
