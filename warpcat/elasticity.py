"""Static elasticity of a line: the contact wire's uplift per unit upward force [mm/N].

A small vertical force on the contact wire at mid-span of a middle span and at a middle support,
with the line held as in the dynamics (``Statics.fixed_dynamic``: spring messenger supports and
spring steady arms act as vertical springs about the static position, a hinged arm turns about its
pin, compensated wire ends keep their tension). Two ways, from the statics of
:mod:`warpcat.model.statics`:

- ``"linear"`` (default): the tangent stiffness at the static state (``bar_forces(..., tangent=True)``
  plus the support springs), solved once for the force; the elasticity of a small force;
- ``"nonlinear"``: Newton's method on the full nonlinear model with the force added (tension-only
  droppers may go slack); the uplift of that force divided by it.

The model's bars carry no bending stiffness (the wires' EI acts in the dynamics only), which the
elasticity of a real line hardly feels (EI / (T L^2) ~ 1e-4). The classical estimate of a simple
catenary at mid-span is L / (4 (T_contact + T_messenger)) (wires as strings, rigid droppers).

With a twin contact wire the pantograph presses both wires: the force is shared equally by the two
wires' nodes at the same x, and the uplift is their mean. On a line of tension sections the middle
span is taken in the section that holds it farthest from its ends (the sections are independent: that
section alone is the line there); spans and supports keep the line's numbering.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
import scipy.sparse.linalg as spla

from warpcat.model.statics import Statics, VerticalSprings, all_forces, newton_equilibrium
from warpcat.model.system import support_springs
from warpcat.spec.case import Case

__all__ = ["Elasticity", "static_elasticity", "load_nodes", "classical_midspan_elasticity_mm_per_N"]

METHODS = ("linear", "nonlinear")


@dataclass(frozen=True)
class Elasticity:
    """Uplift per force [mm/N] at mid-span of span ``span`` (1-based) and at support ``support``
    (numbered from 0; None where the line has no interior support), the points' x [m], the force [N]
    and the method ("linear" or "nonlinear")."""

    midspan_mm_per_N: float
    support_mm_per_N: Optional[float]
    span: int
    support: Optional[int]
    midspan_x_m: float
    support_x_m: Optional[float]
    force_N: float
    method: str


def section_of_middle_span(case: Case, st: Statics) -> tuple[Case, Statics, int]:
    """The case, statics and first line support of the tension section that holds the middle span
    (``spans // 2``, 0-based) farthest from its ends: the line itself for a line of one section."""
    if st.sections is None:
        return case, st, 0
    from warpcat.model.line import section_first_supports
    from warpcat.model.system import section_case

    cat = case.catenary
    mid = cat.spans // 2
    best = max((min(mid - f, f + c.spans - 1 - mid), k) for k, (c, f) in
               enumerate(zip(cat.tension_sections, section_first_supports(cat))) if f <= mid < f + c.spans)[1]
    return (section_case(case, cat.tension_sections[best]), st.sections[best],
            section_first_supports(cat)[best])


def load_nodes(case: Case, st: Statics) -> tuple[int, Optional[int], int, Optional[int]]:
    """The contact-wire nodes where the force is applied: (mid-span node, support node or None, span
    index 0-based, support index or None; the nodes of a section's statics on a line of sections, see
    :func:`section_of_middle_span`). The middle span is ``spans // 2`` (0-based, as in ``warpcat
    statics``), the support its left one when that is an interior support."""
    cat = case.catenary
    mid = cat.spans // 2
    sec_case, part, first = section_of_middle_span(case, st)
    cw = part.mesh.contact_nodes
    x_mid = cat.support_x_m[mid] + 0.5 * cat.span_lengths_m[mid]
    node_mid = int(cw[np.argmin(np.abs(part.X_m[cw, 0] - x_mid))])
    local = mid - first
    if 0 < local < sec_case.catenary.spans:
        return node_mid, int(part.mesh.support_contact_node[local]), mid, mid
    return node_mid, None, mid, None


def _springs(case: Case, st: Statics) -> Optional[VerticalSprings]:
    """The vertical support springs of the dynamics, about the static position."""
    nodes, k = support_springs(case, st.mesh)
    if not len(nodes):
        return None
    return VerticalSprings(nodes, k, st.X_m[nodes, 2].copy())


def _same_place(st: Statics, node: int) -> np.ndarray:
    """``node`` of contact wire 0 and the node of every other contact wire at the same x (a twin contact
    wire has the first wire's nodes at the same x): shape (W,)."""
    mesh = st.mesh
    if mesh.n_contact_wires == 1:
        return np.array([node])
    k = int(np.nonzero(mesh.contact_chains[0] == node)[0][0])
    return np.array([c[k] for c in mesh.contact_chains])


def _uplift_m(st: Statics, springs: Optional[VerticalSprings], node: int, force_N: float, method: str) -> float:
    """Vertical displacement [m] of ``node`` under ``force_N`` upwards at it (with a twin contact wire:
    the mean of the wires' nodes at that x, the force shared equally)."""
    nodes = _same_place(st, node)
    share = force_N / len(nodes)
    fixed = st.fixed_dynamic
    if method == "linear":
        _, K = all_forces(st.X_m, st.bars, springs, tangent=True)
        free = ~fixed.reshape(-1)
        load = np.zeros(st.X_m.size)
        load[3 * nodes + 2] = share
        du = np.zeros(st.X_m.size)
        du[free] = spla.spsolve(K[free][:, free].tocsc(), load[free])
        return float(np.mean(du[3 * nodes + 2]))
    f_ext = st.external_N.copy()
    f_ext[nodes, 2] += share
    X, _, _ = newton_equilibrium(st.X_m, st.bars, f_ext, fixed, springs=springs)
    return float(np.mean(X[nodes, 2] - st.X_m[nodes, 2]))


def static_elasticity(case: Case, statics: Optional[Statics] = None, force_N: float = 100.0,
                      method: str = "linear") -> Elasticity:
    """The static elasticity [mm/N] of ``case``'s line at mid-span of the middle span and at its left
    support (module docstring); ``statics``: the case's static state (solved here if None);
    ``force_N``: the upward force [N] (> 0; for "linear" any force gives the same result)."""
    from warpcat.errors import InputError
    from warpcat.model.line import solve_line_statics

    if method not in METHODS:
        raise InputError("<api>", "method", method, f"one of {', '.join(METHODS)}")
    if not force_N > 0:
        raise InputError("<api>", "force_N", force_N, "a force > 0 N")
    line_st = statics if statics is not None else solve_line_statics(case)
    node_mid, node_sup, span, support = load_nodes(case, line_st)
    case, st, _ = section_of_middle_span(case, line_st)  # the section that holds it (the line: itself)
    springs = _springs(case, st)
    e_mid = 1e3 * _uplift_m(st, springs, node_mid, force_N, method) / force_N
    e_sup = None if node_sup is None else 1e3 * _uplift_m(st, springs, node_sup, force_N, method) / force_N
    return Elasticity(
        midspan_mm_per_N=e_mid, support_mm_per_N=e_sup, span=span + 1, support=support,
        midspan_x_m=float(st.X_m[node_mid, 0]), support_x_m=None if node_sup is None else float(st.X_m[node_sup, 0]),
        force_N=float(force_N), method=method,
    )


def classical_midspan_elasticity_mm_per_N(case: Case) -> float:
    """The textbook estimate L / (4 (T_c + T_m)) [mm/N] at mid-span of the middle span: both wires
    as strings of their tension, held rigidly together by the droppers."""
    cat = case.catenary
    length = cat.span_lengths_m[cat.spans // 2]
    return 1e3 * length / (4.0 * (cat.contact_wire.tension_N + cat.messenger_wire.tension_N))
