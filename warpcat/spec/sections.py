"""The tension sections of a line with overlaps: which supports each section spans, and how its wires
rise to their anchors and move aside over the overlaps ([catenary.sections]).

Supports are numbered on the line from 0 (x = 0) to N, spans from 0; the case file numbers spans from
1. Overlap j takes the spans o_j .. o_j + O - 1 (supports o_j .. o_j + O), O = 3 or 5; its middle
span is m_j = o_j + (O - 1) / 2. Section k runs from the anchor at support o_{k-1} - 1 (the line's
start for the first) to the anchor at support o_k + O + 1 (the line's end for the last), so that the
two sections of an overlap each have one anchor span beyond it.

Design height above the running height (the rise), interpolated linearly between its points (the
pre-sag comes on top, in every span):
- the outgoing section's contact wire runs at the running height up to the middle of the middle
  span, rises along a parabola (level there) to ``raise_inner_m`` at the next support, then linearly
  to ``raise_outer_m`` at the overlap's last support and to ``anchor_height_m`` at its anchor;
- the incoming section's wire mirrors it: from its anchor down to the running height at the middle
  of the middle span.
Both wires are at the running height at the middle of the middle span, where the head hands over.

An anchor stands at the support beyond the overlap, or ``anchor_span_m`` beyond the overlap's outer
support (an anchor span of its own length keeps the line's dropper layout there, stretched to it). An
anchor span may have droppers of its own (``anchor_droppers_m``: their distances from the overlap's outer
support; none at all), held at the rise to the anchor or at ``anchor_dropper_heights_m``, without the
line's pre-sag.

Lateral offset from the zig-zag: the outgoing wire moves to -overlap_offset_m / 2 over the span
before the overlap, stays there over the overlap and goes out to -anchor_offset_m at its anchor; the
incoming wire mirrors it on the + side. The messenger (and stitch wires) of a section follow its
contact wire's rise and offset (constant encumbrance at the supports).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from warpcat.errors import InputError
from warpcat.spec.checks import check_dropper_positions
from warpcat.spec.parts import OwnDroppers


def overlap_layout(n_spans: int, first_spans, overlap_spans: int, src: str, field: str) -> list[tuple[int, int]]:
    """The (first, last) support of every section from the overlaps' first spans (from 1); an
    InputError when the overlaps do not fit the line with an anchor span beyond each and at least one
    ordinary span between them."""
    o = [int(s) - 1 for s in first_spans]
    O = int(overlap_spans)
    if O not in (3, 5):
        raise InputError(src, "catenary.sections.overlap_spans", overlap_spans, "3 or 5")
    allowed = (f"overlaps whose anchor spans lie inside the line (the first overlap from span 3, the last "
               f"ending by span {n_spans - 2} of {n_spans}), in increasing order with at least one span between "
               f"one overlap's anchor span and the next's ({O + 2} spans from one overlap's start to the next)")
    if not o:
        raise InputError(src, field, list(first_spans), "at least one overlap (without overlaps, leave out "
                                                         "[catenary.sections])")
    if o[0] < 2 or o[-1] + O + 1 > n_spans - 1 or any(b < a + O + 2 for a, b in zip(o[:-1], o[1:])):
        raise InputError(src, field, list(first_spans), allowed)
    starts = [0] + [a - 1 for a in o]
    ends = [a + O + 1 for a in o] + [n_spans]
    return list(zip(starts, ends))


#: points of the parabolic rise over half the middle span (linear between them: 0.2 % of the rise off)
TRANSITION_POINTS = 12


def _transition(x_mid: float, half: float, rise: float) -> list:
    """The rise from the running height at the middle of the middle span (x_mid [m]) to ``rise`` [m]
    at its support, ``half`` [m] away (negative: before x_mid): a parabola, level at x_mid. A linear
    rise would put its whole change of slope at x_mid, a kink that the contact wire, hung from
    droppers that cannot push, cannot follow (form-finding refuses it)."""
    s = np.linspace(0.0, 1.0, TRANSITION_POINTS + 1)
    return [(x_mid + half * t, rise * t * t) for t in s]


def anchor_x(support_x, first_spans, overlap_spans: int, sections) -> tuple:
    """The position [m] along the line of every anchor (two per overlap, along the line): at the line's
    support beyond the overlap, or ``sections.anchor_span_m`` beyond the overlap's outer support (the
    incoming section's before its first support, the outgoing one's beyond its last)."""
    S = np.asarray(support_x, float)
    O = int(overlap_spans)
    o = [int(s) - 1 for s in first_spans]
    if sections.anchor_span_m is None:  # at the line's supports, as they are
        return tuple(float(x) for j in o for x in (S[j - 1], S[j + O + 1]))
    La = anchor_values(sections.anchor_span_m, len(o))
    return tuple(float(x) for i, j in enumerate(o) for x in (S[j] - La[2 * i], S[j + O] + La[2 * i + 1]))


def section_profiles(support_x, span_lengths, first_spans, overlap_spans: int, sections) -> list[tuple]:
    """(rise points, offset points) of every section: ((x [m], dz [m]), ...), ((x [m], dy [m]), ...)."""
    S = np.asarray(support_x, float)
    L = np.asarray(span_lengths, float)
    O = int(overlap_spans)
    o = [int(s) - 1 for s in first_spans]
    half_d = sections.overlap_offset_m / 2
    heights = anchor_values(sections.anchor_height_m, len(o))
    offsets = anchor_values(sections.anchor_offset_m, len(o))
    xa = anchor_x(S, first_spans, O, sections)
    out = []
    for k in range(len(o) + 1):
        rise, offset = [], []
        if k > 0:  # incoming at overlap k - 1
            j = o[k - 1]
            m = j + (O - 1) // 2
            a = xa[2 * (k - 1)]
            rise += [(a, heights[2 * (k - 1)]), (S[j], sections.raise_outer_m)]
            rise += _transition(S[m] + L[m] / 2, -L[m] / 2, sections.raise_inner_m)[::-1]
            offset += [(a, offsets[2 * (k - 1)]), (S[j], half_d), (S[j + O], half_d), (S[j + O + 1], 0.0)]
        if k < len(o):  # outgoing at overlap k
            j = o[k]
            m = j + (O - 1) // 2
            a = xa[2 * k + 1]
            rise += _transition(S[m] + L[m] / 2, L[m] / 2, sections.raise_inner_m)
            rise += [(S[j + O], sections.raise_outer_m), (a, heights[2 * k + 1])]
            offset += [(S[j - 1], 0.0), (S[j], -half_d), (S[j + O], -half_d), (a, -offsets[2 * k + 1])]
        out.append((tuple((float(x), float(z)) for x, z in rise), tuple((float(x), float(y)) for x, y in offset)))
    return out


def anchor_values(value, n_overlaps: int) -> tuple:
    """One value per anchor (two per overlap, along the line) from a number or such a list."""
    if isinstance(value, (int, float)):
        return (float(value),) * (2 * n_overlaps)
    return tuple(float(v) for v in value)


def _one_per_anchor(value) -> bool:
    """Whether ``value`` (a NumberListOrLists) is a list of lists, one per anchor, not one list for all."""
    return bool(value) and isinstance(value[0], tuple)


def _per_anchor(value, n_anchors: int, src: str, key: str) -> tuple | None:
    """One tuple per anchor from a list of numbers (every anchor's) or a list of such lists (one per anchor)."""
    if value is None:
        return None
    if _one_per_anchor(value):
        if len(value) != n_anchors:
            raise InputError(src, f"catenary.sections.{key}", [list(v) for v in value],
                             f"one list for every anchor span, or {n_anchors} lists (one per anchor: two per overlap, "
                             "in their order along the line)")
        return tuple(value)
    return (tuple(value),) * n_anchors


def anchor_droppers(sections, anchor_span_lengths, src: str) -> tuple | None:
    """The :class:`OwnDroppers` of every anchor span (two per overlap, along the line) from
    ``sections.anchor_droppers_m``, their positions from the span's left support; None: the line's layout.

    anchor_span_lengths: the length [m] of every anchor span. The case gives distances from the overlap's
    outer support: the incoming section's anchor span has that support on its right."""
    n = len(anchor_span_lengths)
    given = _per_anchor(sections.anchor_droppers_m, n, src, "anchor_droppers_m")
    heights = _per_anchor(sections.anchor_dropper_heights_m, n, src, "anchor_dropper_heights_m")
    if given is None:
        if heights is not None:
            raise InputError(src, "catenary.sections.anchor_dropper_heights_m", sections.anchor_dropper_heights_m,
                             "only with catenary.sections.anchor_droppers_m (the droppers they belong to)")
        return None
    nested = _one_per_anchor(sections.anchor_droppers_m)
    out = []
    for a, (d, La) in enumerate(zip(given, anchor_span_lengths)):
        field = f"catenary.sections.anchor_droppers_m{f'[{a}]' if nested else ''}"
        check_dropper_positions(d, La, f"the length of anchor span {a + 1} along the line", src, field)
        z = None
        if heights is not None:
            z = heights[a]
            if len(z) != len(d):
                raise InputError(src, "catenary.sections.anchor_dropper_heights_m", sections.anchor_dropper_heights_m,
                                 f"one height per dropper of catenary.sections.anchor_droppers_m (anchor span "
                                 f"{a + 1}: {len(d)} droppers, {len(z)} heights)")
        if a % 2 == 0:  # the incoming section's: the anchor on the left, the overlap's outer support on the right
            d, z = tuple(La - x for x in reversed(d)), (tuple(reversed(z)) if z is not None else None)
        out.append(OwnDroppers(positions_m=tuple(float(x) for x in d), design_heights_m=z))
    return tuple(out)


def section_seed(seed: int, k: int) -> int:
    """The seed of section k's imperfections from the line's (section 0 keeps it): independent streams."""
    if k == 0:
        return int(seed)
    return int(np.random.SeedSequence([int(seed), int(k)]).generate_state(1, dtype=np.uint64)[0] % (2 ** 63))


def section_catenaries(line, sections, per_section: list, src: str) -> tuple:
    """The catenary of every tension section of ``line`` (a CatenarySpec without sections).

    per_section: for each section, the line's catenary with the section's own data (wires, tensioning;
    [catenary.sections.overrides]); its spans, supports, rise and offset are set here."""
    field = "catenary.sections.overlap_first_spans"
    bounds = overlap_layout(line.spans, sections.overlap_first_spans, sections.overlap_spans, src, field)
    n_anchors = 2 * len(sections.overlap_first_spans)
    for key in ("anchor_height_m", "anchor_offset_m", "anchor_span_m"):
        value = getattr(sections, key)
        if value is not None and not isinstance(value, (int, float)) and len(value) != n_anchors:
            raise InputError(src, f"catenary.sections.{key}", list(value),
                             f"one number, or {n_anchors} (one per anchor: two per overlap, in their order along "
                             "the line)")
    S = line.support_x_m
    profiles = section_profiles(S, line.span_lengths_m, sections.overlap_first_spans, sections.overlap_spans,
                                sections)
    if sections.anchor_span_m is not None:
        span_of_anchor = anchor_values(sections.anchor_span_m, len(bounds) - 1)
    else:  # the line's spans there: the incoming section's first, the outgoing one's last
        span_of_anchor = [float(line.span_lengths_m[j]) for k in range(len(bounds) - 1)
                          for j in (bounds[k + 1][0], bounds[k][1] - 1)]
    own_layouts = anchor_droppers(sections, span_of_anchor, src)
    out = []
    for k, ((first, last), (rise, offset), own) in enumerate(zip(bounds, profiles, per_section)):
        irr = own.irregularity
        if irr is not None:
            irr = dataclasses.replace(irr, seed=section_seed(irr.seed, k))
        lengths = list(line.span_lengths_m[first:last])
        x0, scale = float(S[first]), ()
        if sections.anchor_span_m is not None:  # anchor spans of their own length: stretch their droppers
            La = span_of_anchor
            scale = [1.0] * len(lengths)
            if k > 0:
                scale[0], lengths[0] = La[2 * k - 2] / lengths[0], La[2 * k - 2]
                x0 = float(S[first + 1]) - lengths[0]
            if k < len(bounds) - 1:
                scale[-1], lengths[-1] = La[2 * k + 1] / lengths[-1], La[2 * k + 1]
            scale = tuple(scale)
        own_droppers = ()
        if own_layouts is not None:  # anchor spans with droppers of their own
            own_droppers = [None] * len(lengths)
            if k > 0:
                own_droppers[0] = own_layouts[2 * k - 2]
            if k < len(bounds) - 1:
                own_droppers[-1] = own_layouts[2 * k + 1]
            own_droppers = tuple(own_droppers)
        out.append(dataclasses.replace(
            own, spans=last - first, span_lengths_m=tuple(lengths), x0_m=x0, dropper_scale=scale,
            own_droppers=own_droppers,
            stagger_first_sign=1.0 if first % 2 == 0 else -1.0, rise_points_m=rise, offset_points_m=offset,
            sections=None, irregularity=irr))
    return tuple(out)


def section_bounds(line) -> list[tuple[int, int]]:
    """The (first, last) line support (from 0) of every tension section of the CatenarySpec ``line``: the
    anchor span of a section counts as the line's span there, whatever its own length."""
    sec = line.sections
    if sec is None:
        return [(0, int(line.spans))]
    return overlap_layout(int(line.spans), sec.overlap_first_spans, sec.overlap_spans, "<case>",
                          "catenary.sections.overlap_first_spans")


def _profile_at(points, x) -> np.ndarray:
    """A profile of (x [m], value) points interpolated linearly at x [m] (0 without points)."""
    x = np.asarray(x, float)
    if not points:
        return np.zeros(x.shape)
    px, pv = np.asarray(points, float).T
    return np.interp(x, px, pv)


def rise_at(cat, x) -> np.ndarray:
    """The design height of ``cat``'s contact wire above the running height at x [m] (0 without a rise)."""
    return _profile_at(cat.rise_points_m, x)


def offset_at(cat, x) -> np.ndarray:
    """The lateral offset of ``cat``'s wires from the zig-zag at x [m] (0 without an offset)."""
    return _profile_at(cat.offset_points_m, x)
