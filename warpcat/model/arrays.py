"""The typed arrays of the discrete model: what the kernels read about a line and a variant.

Three containers, each field with its unit and shape. A :class:`warpcat.model.system.System` holds
them as NumPy arrays of one variant (float64; the shapes below); a
:class:`warpcat.engine.batch.Batch` holds the same containers as Warp arrays on its device, in
the batch's precision, with a leading axis: the variants ``V`` for :class:`VariantParams`, the
distinct lines of the batch for :class:`LineArrays` (``Schedule.line_of`` gives each variant's
line); a :class:`Topology` is shared by the whole batch. The field names are the kernels' argument
names (:func:`warpcat.engine.bind.kernel_arguments` binds them by name).

Sizes: n nodes, B bars (wire elements, droppers, locators), Q bending triplets, K support springs,
W contact wires, C contact-wire nodes (of all W wires), N supports (of all W wires), D droppers,
S pantograph stages.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any


def host_only(doc: str = ""):
    """A field that stays on the host (a Batch does not upload it)."""
    return field(default=None, metadata={"host_only": True, "doc": doc})


def device_fields(container) -> list[dataclasses.Field]:
    """The fields of a container that a Batch holds on its device."""
    return [f for f in dataclasses.fields(container) if not f.metadata.get("host_only")]


@dataclass
class Topology:
    """Integer arrays (int32) of a line's elements, shared by the variants of a batch."""

    bar_i: Any        #: first node of each bar, (B,)
    bar_j: Any        #: second node of each bar, (B,)
    bar_tonly: Any    #: 1 for a tension-only bar (a dropper), else 0, (B,)
    bar_dropper: Any  #: the dropper number of each bar, -1 for the other bars, (B,)
    bend_i: Any       #: first node of each bending triplet, (Q,)
    bend_j: Any       #: middle node of each bending triplet, (Q,)
    bend_k: Any       #: last node of each bending triplet, (Q,)
    spring_node: Any  #: the node of each vertical support spring, (K,)
    cw_node: Any      #: the contact-wire nodes, wire after wire, each wire's in order along the line, (C,)
    cw_start: Any     #: where each contact wire's nodes start in cw_node, and C at the end, (W + 1,)
    support_node: Any  #: the contact-wire node at each support, wire after wire, (N,)
    bar_kind: Any = host_only("BAR_WIRE, BAR_DROPPER, BAR_LOCATOR or BAR_TIE (model.statics) of each bar, (B,)")
    dropper_bar: Any = host_only("the bar of each dropper, (D,)")
    support_wire: Any = host_only("the contact wire of each support point (support_node), (N,)")

    @property
    def n_contact_wires(self) -> int:
        return len(self.cw_start) - 1

    @property
    def n_bars(self) -> int:
        return len(self.bar_i)

    @property
    def n_bends(self) -> int:
        return len(self.bend_i)

    @property
    def n_droppers(self) -> int:
        return len(self.dropper_bar)


@dataclass
class LineArrays:
    """Float arrays of one line: its statics and its catenary data (shared by the variants of a
    line: a speed or pantograph sweep reads one copy)."""

    bar_dX: Any      #: static vector X_j - X_i of each bar [m], (B, 3)
    bar_L: Any       #: static length of each bar [m], (B,)
    bar_T0: Any      #: static tension of each bar [N], (B,)
    bar_k: Any       #: axial stiffness of each bar [N/m], (B,)
    bar_ct: Any      #: transverse damping of each wire bar (beta T0 / L) [N s/m], (B,)
    bar_ca: Any      #: axial damping of each dropper (beta k) [N s/m], (B,)
    bend_abc: Any    #: curvature weights (a, b, c) of each triplet [1/m^2], (Q, 3)
    bend_EIw: Any    #: bending stiffness times the triplet's length share [N m^3], (Q,)
    spring_k: Any    #: stiffness of each support spring [N/m], (K,)
    spring_c: Any    #: damping of each support spring (beta k) [N s/m], (K,)
    inv_mass: Any    #: inverse mass of each node in each direction, 0 where it is held [1/kg], (n, 3)
    mass: Any        #: mass of each node [kg], (n,)
    f_static: Any    #: static loads minus static bar forces (the statics residual) [N], (n, 3)
    cw_x: Any        #: position of each contact-wire node along the line [m], (C,)
    cw_y: Any        #: static lateral position of each contact-wire node from the track centre [m], (C,)
    cw_z: Any        #: static height of each contact-wire node [m], (C,)


@dataclass
class VariantParams:
    """Per-variant scalars: damping, time step, speed, contact and pantograph data."""

    alpha: Any       #: mass-proportional Rayleigh damping [1/s], ()
    beta: Any        #: stiffness-proportional Rayleigh damping [s], ()
    dt: Any          #: time step [s], () (a Batch: the batch's one step for every variant)
    speed: Any       #: train speed [m/s], ()
    spacing: Any     #: distance between successive pantographs [m], ()
    kc: Any          #: contact stiffness of each contact (a head on one contact wire) [N/m], ()
    head_z0: Any     #: static height of the heads [m], ()
    line_x0: Any     #: position of the first contact-wire node [m], ()
    line_x1: Any     #: position of the last contact-wire node [m], ()
    p_mass: Any      #: stage masses from the head down [kg], (S,)
    p_k: Any         #: stage spring stiffnesses [N/m], (S,)
    p_c: Any         #: stage dampers [N s/m], (S,)
    p_mu: Any        #: stage Coulomb friction forces [N], (S,)
    p_vreg: Any      #: friction regularisation speed [m/s], ()
    p_uplift: Any    #: uplift force (static + aerodynamic) [N], ()
    strip_half: Any  #: half the head's contact-strip length: a wire farther from the track centre is off it [m], ()

