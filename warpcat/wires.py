"""The contact wires of a line one by one: a twin contact wire, or a line of tension sections joined by
overlaps ([catenary.sections], :mod:`warpcat.spec.sections`).

What ``warpcat statics`` reports per wire and ``warpcat plot`` draws (``static_heights.png``):

* :func:`span_roles`: the role of every span for one tension section's wire: ``"ordinary"``,
  ``"overlap"`` (a span of an overlap), ``"hand-over"`` (the overlap's middle span, where the head
  passes from one wire to the other) or ``"anchor"`` (the span between an overlap and the wire's
  anchor). A twin contact wire's spans are all ordinary.
* :func:`dropper_table`: one row per (contact wire, span of its section): the dropper lengths' range
  and the largest departure of the contact wire from its design height at the droppers (None for an
  anchor span without droppers).
* :func:`contact_wire_heights`, :func:`messenger_heights`: the static height of every wire along x.
* :func:`overlap_clearances`: per overlap, the smallest height of the out-of-running wire above the
  running one over the overlap outside its hand-over span.

Numbering (docs/engine.md, "Numbering"): contact wires from 0 (section after section, each section's
wires in order: ``contact_force_wire_<k>_N``), sections, overlaps and spans along the line from 1.
"""
from __future__ import annotations

import numpy as np

from warpcat.spec.sections import section_bounds

__all__ = ["ROLES", "wire_sections", "section_bounds", "span_roles", "dropper_table", "contact_wire_heights",
           "messenger_heights", "overlap_clearances"]

#: the roles of a span for a contact wire
ROLES = ("ordinary", "overlap", "hand-over", "anchor")


def _parts(statics) -> list:
    """The statics of every tension section (the statics itself for a line of one section)."""
    return list(statics.sections) if statics.sections else [statics]


def wire_sections(statics) -> np.ndarray:
    """The tension section (from 0) of every contact wire of the line, shape (W,)."""
    parts = _parts(statics)
    return np.repeat(np.arange(len(parts)), [p.mesh.n_contact_wires for p in parts])


def _overlaps(catenary) -> list[tuple[int, int, int]]:
    """(first span, middle span, last span) of every overlap, spans from 0 on the line."""
    sec = catenary.sections
    if sec is None:
        return []
    O = int(sec.overlap_spans)
    return [(int(s) - 1, int(s) - 1 + (O - 1) // 2, int(s) - 1 + O - 1) for s in sec.overlap_first_spans]


def span_roles(catenary, section: int = 0) -> dict[int, str]:
    """{span (from 0 on the line): role} of the spans of tension section ``section`` (from 0) of
    ``catenary``; roles as in :data:`ROLES`."""
    first, last = section_bounds(catenary)[section]
    roles = {s: "ordinary" for s in range(first, last)}
    ov = _overlaps(catenary)
    for j in (section - 1, section):  # the overlap it comes in at, the one it goes out at
        if 0 <= j < len(ov):
            a, m, b = ov[j]
            roles.update({s: "overlap" for s in range(a, b + 1)})
            roles[m] = "hand-over"
    if section > 0:
        roles[ov[section - 1][0] - 1] = "anchor"
    if section < len(ov):
        roles[ov[section][2] + 1] = "anchor"
    return roles


def dropper_table(case, statics) -> list[dict]:
    """One row per (contact wire, span of its tension section), wire after wire along the line:
    ``wire`` (from 0), ``section`` and ``span`` (from 1), ``role`` (:func:`span_roles`), ``droppers``
    (their count), ``length_min_m``, ``length_max_m`` (static dropper lengths [m]) and
    ``max_height_error_mm`` (the largest |contact-wire height - design height| at its droppers [mm]);
    the last three None in a span without droppers (an anchor span's own layout may have none)."""
    m = statics.mesh
    sections = wire_sections(statics)
    length = np.asarray(statics.dropper_lengths_m)
    design = np.asarray(statics.design_height_at_droppers_m)
    X = np.asarray(statics.X_m)
    roles = [span_roles(case.catenary, s) for s in range(len(_parts(statics)))]
    span = np.asarray(m.dropper_span)
    rows = []
    for k in range(m.n_contact_wires):
        sec = int(sections[k])
        dropper, node = m.held_contact_nodes(k)  # a yoke's dropper holds both wires: each at its own clamp
        err = np.abs(X[node, 2] - design[dropper])
        for s in sorted(roles[sec]):
            sel = span[dropper] == s
            row = dict(wire=k, section=sec + 1, span=int(s) + 1, role=roles[sec][s], droppers=int(sel.sum()),
                       length_min_m=None, length_max_m=None, max_height_error_mm=None)  # None: no droppers
            if sel.any():
                row.update(length_min_m=float(length[dropper[sel]].min()),
                           length_max_m=float(length[dropper[sel]].max()),
                           max_height_error_mm=float(1e3 * err[sel].max()))
            rows.append(row)
    return rows


def contact_wire_heights(statics) -> list[tuple[np.ndarray, np.ndarray]]:
    """(x [m], z [m]) of the static position of every node of every contact wire, wire k at [k]."""
    X = np.asarray(statics.X_m)
    return [(X[c, 0], X[c, 2]) for c in statics.mesh.contact_chains]


def messenger_heights(statics) -> list[tuple[np.ndarray, np.ndarray]]:
    """(x [m], z [m]) of every messenger wire, one per tension section, along the line."""
    from warpcat.model.mesh import MESSENGER

    X = np.asarray(statics.X_m)
    return [(X[c, 0], X[c, 2]) for c, kind in zip(statics.mesh.chains, statics.mesh.chain_kind) if kind == MESSENGER]


def overlap_clearances(case, statics) -> list[dict]:
    """Per overlap: the smallest height of the out-of-running contact wire above the running one over
    the overlap's spans outside its hand-over span (before it the outgoing section's wire runs, after
    it the incoming one's); both wires are compared at the same x (every node of either, the other
    interpolated linearly). With a twin contact wire in a section, its lowest wire against the running
    section's highest. Keys: ``overlap`` (from 1), ``first_span``, ``hand_over_span``, ``last_span``
    (from 1), ``outgoing_section``, ``incoming_section`` (from 1), ``min_clearance_mm`` [mm] at ``x_m``
    [m], ``running_section`` there (from 1). Empty for a line without overlaps."""
    ov = _overlaps(case.catenary)
    if not ov:
        return []
    sx = np.asarray(statics.mesh.support_x_m, float)
    heights = contact_wire_heights(statics)
    sections = wire_sections(statics)
    out = []
    for j, (a, m, b) in enumerate(ov):
        best = None
        for lo, hi, running, other in ((a, m - 1, j, j + 1), (m + 1, b, j + 1, j)):
            if hi < lo:
                continue
            x0, x1 = sx[lo], sx[hi + 1]
            run_w = [heights[k] for k in np.flatnonzero(sections == running)]
            out_w = [heights[k] for k in np.flatnonzero(sections == other)]
            xs = np.unique(np.concatenate([x[(x >= x0) & (x <= x1)] for x, _ in run_w + out_w] + [[x0, x1]]))
            z_run = np.max([np.interp(xs, x, z) for x, z in run_w], axis=0)
            z_out = np.min([np.interp(xs, x, z) for x, z in out_w], axis=0)
            gap = z_out - z_run
            i = int(np.argmin(gap))
            if best is None or gap[i] < best[0]:
                best = (float(gap[i]), float(xs[i]), running)
        out.append(dict(overlap=j + 1, first_span=a + 1, hand_over_span=m + 1, last_span=b + 1,
                        outgoing_section=j + 1, incoming_section=j + 2, min_clearance_mm=1e3 * best[0],
                        x_m=best[1], running_section=best[2] + 1))
    return out
