"""A line of several tension sections as one model: the sections' meshes and statics side by side.

The tension sections of a line are mechanically independent (each has its own wires, anchors and
tensioning; the masts of an overlap carry both sections' wires on separate cantilevers), so each is
solved alone (:func:`solve_line_statics`: :func:`warpcat.model.statics.solve_statics` of its
catenary) and the line is their union: nodes, bars and droppers section after section, every index
shifted by the nodes (bars, droppers, chains, contact wires) of the sections before it. Only the
pantograph couples them.

Numbering on the merged line: spans and supports on the line's support grid (a section's dropper in
its span s is in line span s + its first support); contact wires section after section, each
section's in its own order (contact wire k of the line: ``contact_force_wire_<k>_N``).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from warpcat.model.classical import ClassicalStatics
from warpcat.model.irregularity import Realisation
from warpcat.model.mesh import Mesh, build_mesh
from warpcat.errors import SimulationError
from warpcat.model.statics import Bars, Statics, solve_statics
from warpcat.spec.case import Case
from warpcat.spec.sections import section_bounds


def solve_line_statics(case_or_catenary, element_length_m: float | None = None) -> Statics:
    """The static state of a case's line (or a CatenarySpec's): :func:`warpcat.model.statics.solve_statics`
    of its one tension section, or of each of its sections, merged (:func:`merge_statics`). A section
    that form-finding cannot hang is named in the SimulationError."""
    if isinstance(case_or_catenary, Case):
        cat = case_or_catenary.catenary
        h = element_length_m or case_or_catenary.scenario.element_length_m
    else:
        cat, h = case_or_catenary, element_length_m
    if cat.sections is None:
        return solve_statics(cat, h)
    parts = []
    for k, (c, first) in enumerate(zip(cat.tension_sections, section_first_supports(cat))):
        try:
            parts.append(solve_statics(c, h))
        except SimulationError as e:  # its spans and wires are the section's own: say which section
            raise SimulationError(f"tension section {k + 1} (its span 1 is span {first + 1} of the line): {e}") \
                from None
    return merge_statics(parts, cat)


def section_first_supports(line) -> list[int]:
    """The line support (from 0) at which each tension section of ``line`` (a CatenarySpec) starts (its
    anchor span the line's span there, whatever its own length)."""
    return [first for first, _ in section_bounds(line)]


def _cat(arrays, offsets=None) -> np.ndarray:
    """The arrays one after the other, each shifted by its offset (where given)."""
    if offsets is None:
        return np.concatenate([np.asarray(a) for a in arrays])
    return np.concatenate([np.asarray(a) + o for a, o in zip(arrays, offsets)])


def _shifted_where_set(arrays, offsets) -> np.ndarray:
    """Index arrays with -1 for "none", each shifted by its offset where set."""
    return np.concatenate([np.where(np.asarray(a) >= 0, np.asarray(a) + o, -1) for a, o in zip(arrays, offsets)])


def merge_meshes(meshes: list[Mesh], line) -> Mesh:
    """One mesh of the sections' ``meshes`` (of the CatenarySpec ``line``'s tension sections)."""
    nodes = np.cumsum([0] + [m.n_nodes for m in meshes[:-1]])
    chains = np.cumsum([0] + [len(m.chains) for m in meshes[:-1]])
    wires = np.cumsum([0] + [m.n_contact_wires for m in meshes[:-1]])
    first = section_first_supports(line)
    uplift_nodes = [m.support_contact_nodes.reshape(-1) + o for m, o in zip(meshes, nodes)]
    uplift_wire = [np.repeat(np.arange(m.n_contact_wires), m.support_contact_nodes.shape[1]) + w
                   for m, w in zip(meshes, wires)]
    sx = np.asarray(line.support_x_m)
    return Mesh(
        node_x_m=_cat([m.node_x_m for m in meshes]), node_y_m=_cat([m.node_y_m for m in meshes]),
        node_kind=_cat([m.node_kind for m in meshes]),
        chains=[c + o for m, o in zip(meshes, nodes) for c in m.chains],
        chain_kind=[k for m in meshes for k in m.chain_kind],
        elem_i=_cat([m.elem_i for m in meshes], nodes), elem_j=_cat([m.elem_j for m in meshes], nodes),
        elem_kind=_cat([m.elem_kind for m in meshes]),
        dropper_upper=_cat([m.dropper_upper for m in meshes], nodes),
        dropper_lower=_cat([m.dropper_lower for m in meshes], nodes),
        dropper_span=_cat([m.dropper_span for m in meshes], first),
        dropper_index=_cat([m.dropper_index for m in meshes]),
        dropper_on_stitch=_cat([m.dropper_on_stitch for m in meshes]),
        support_x_m=sx, support_contact_node=None, support_messenger_node=_cat(
            [m.support_messenger_node for m in meshes], nodes),
        stagger_sign=np.where(np.arange(len(sx)) % 2 == 0, 1.0, -1.0),
        locator_pin=_cat([m.locator_pin for m in meshes], nodes).astype(int),
        locator_tip=_cat([m.locator_tip for m in meshes], nodes).astype(int),
        stitch_support=[s + f for m, f in zip(meshes, first) for s in m.stitch_support],
        element_length_m=meshes[0].element_length_m,
        elem_wire=_cat([m.elem_wire for m in meshes], chains),
        dropper_wire=_cat([m.dropper_wire for m in meshes], wires),
        support_contact_nodes=None,
        node_contact_wire=_shifted_where_set([m.node_contact_wire for m in meshes], wires),
        contact_offset_m=_cat([m.contact_offset_m for m in meshes]),
        uplift_nodes=_cat(uplift_nodes), uplift_wire=_cat(uplift_wire),
        dropper_yoke_clamps=_yoke_clamps(meshes, nodes),
    )


def _yoke_clamps(meshes: list[Mesh], nodes) -> np.ndarray | None:
    """The sections' ``dropper_yoke_clamps`` merged (None: no section has yokes)."""
    if all(m.dropper_yoke_clamps is None for m in meshes):
        return None
    parts = [m.dropper_yoke_clamps if m.dropper_yoke_clamps is not None
             else np.full((len(m.dropper_lower), 2), -1) for m in meshes]
    return _shifted_where_set(parts, nodes)


def line_mesh(cat, element_length_m: float) -> Mesh:
    """The mesh of the CatenarySpec ``cat``: its sections' meshes merged, or its own for one section."""
    if cat.sections is None:
        return build_mesh(cat, element_length_m)
    return merge_meshes([build_mesh(c, element_length_m) for c in cat.tension_sections], cat)


def _merge_realisations(parts: list) -> Realisation | None:
    if all(r is None for r in parts):
        return None
    if any(r is None for r in parts):  # a section as designed in a line as built cannot happen
        raise ValueError("every tension section of a line as built has its realisation")
    return Realisation(**{f.name: _cat([getattr(r, f.name) for r in parts]) for f in dataclasses.fields(Realisation)})


def merge_statics(parts: list[Statics], line) -> Statics:
    """One :class:`Statics` of the tension sections' statics ``parts`` (in order) of the CatenarySpec
    ``line``; its ``sections`` keeps the parts (the dynamics builds its arrays per section)."""
    mesh = merge_meshes([p.mesh for p in parts], line)
    nodes = np.cumsum([0] + [p.mesh.n_nodes for p in parts[:-1]])
    bars = Bars(i=_cat([p.bars.i for p in parts], nodes), j=_cat([p.bars.j for p in parts], nodes),
                kind=_cat([p.bars.kind for p in parts]), k_N_per_m=_cat([p.bars.k_N_per_m for p in parts]),
                L0_m=_cat([p.bars.L0_m for p in parts]), tension_only=_cat([p.bars.tension_only for p in parts]),
                wire=_cat([p.bars.wire for p in parts]))
    beams = [(p.bars, o) for p, o in zip(parts, nodes) if p.bars.beam_nodes is not None]
    if beams:  # the yokes' bending of the sections that have yokes
        bars.beam_nodes = _cat([b.beam_nodes for b, _ in beams], [o for _, o in beams])
        bars.beam_abc = _cat([b.beam_abc for b, _ in beams])
        bars.beam_EIw = _cat([b.beam_EIw for b, _ in beams])
    cls = ClassicalStatics(**{f.name: _cat([getattr(p.classical, f.name) for p in parts])
                              for f in dataclasses.fields(ClassicalStatics)})
    per_node = ("X_m", "mass_kg", "gravity_N", "external_N", "fixed_static", "fixed_dynamic", "tension_N",
                "dropper_lengths_m", "dropper_unstretched_m", "dropper_forces_N", "contact_height_at_droppers_m",
                "design_height_at_droppers_m", "messenger_height_at_droppers_m", "messenger_support_reaction_N",
                "steady_arm_load_N")
    return Statics(
        mesh=mesh, bars=bars, classical=cls, residual_N=max(p.residual_N for p in parts),
        newton_iterations=sum(p.newton_iterations for p in parts),
        realisation=_merge_realisations([p.realisation for p in parts]), sections=list(parts),
        **{name: _cat([getattr(p, name) for p in parts]) for name in per_node},
    )
