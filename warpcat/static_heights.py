"""The static heights of every wire along a line of several contact wires (a twin contact wire,
tension sections with overlaps): the data and the figure of ``static_heights.png``
(:mod:`warpcat.plotting` writes it; :mod:`warpcat.wires` gives the heights and the clearances)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from warpcat.figure_style import PANTOGRAPH_STYLES, WIRE_COLOURS, new_figure

__all__ = ["WireHeight", "StaticHeightsData", "heights_data", "static_heights_figure"]


@dataclass(frozen=True)
class WireHeight:
    """One wire's static height along the line: ``kind`` "contact" or "messenger", ``wire`` (the contact
    wire, from 0; -1 for a messenger), ``section`` (from 1), x_m [m], z_m [m]."""

    kind: str
    wire: int
    section: int
    x_m: np.ndarray
    z_m: np.ndarray


@dataclass(frozen=True)
class StaticHeightsData:
    """What ``static_heights.png`` shows: the static height of every contact wire and messenger
    (:func:`warpcat.wires.contact_wire_heights`, :func:`warpcat.wires.messenger_heights`), the supports,
    the overlaps ((x0, x1) [m] of their spans, (x0, x1) of the hand-over span) and their clearances
    (:func:`warpcat.wires.overlap_clearances`)."""

    case_name: str
    support_x_m: np.ndarray
    wires: list
    overlaps_x_m: list
    hand_overs_x_m: list
    clearances: list


def heights_data(case, statics, support_x_m) -> StaticHeightsData:
    """The static heights of a line's wires (``statics`` of ``case``; ``support_x_m``: the line's
    supports [m]), as drawn in ``static_heights.png``."""
    from warpcat.wires import contact_wire_heights, messenger_heights, overlap_clearances, wire_sections

    sections = wire_sections(statics)
    wires = [WireHeight("contact", k, int(sections[k]) + 1, x, z)
             for k, (x, z) in enumerate(contact_wire_heights(statics))]
    wires += [WireHeight("messenger", -1, j + 1, x, z) for j, (x, z) in enumerate(messenger_heights(statics))]
    sx = np.asarray(support_x_m, float)
    clear = overlap_clearances(case, statics)
    return StaticHeightsData(
        case_name=case.name, support_x_m=sx, wires=wires,
        overlaps_x_m=[(float(sx[c["first_span"] - 1]), float(sx[c["last_span"]])) for c in clear],
        hand_overs_x_m=[(float(sx[c["hand_over_span"] - 1]), float(sx[c["hand_over_span"]])) for c in clear],
        clearances=clear,
    )


def static_heights_figure(data: StaticHeightsData):
    """The Figure of ``static_heights.png``: the messengers above, the contact wires below (own scales)."""
    fig, (top, ax) = new_figure(nrows=2, ncols=1, sharex=True, height_ratios=(1, 2))
    for a in (top, ax):
        for i, (x0, x1) in enumerate(data.overlaps_x_m):
            a.axvspan(x0, x1, color="0.93", zorder=-2, label="overlap" if i == 0 and a is ax else None)
        for i, (x0, x1) in enumerate(data.hand_overs_x_m):
            a.axvspan(x0, x1, color="0.85", zorder=-1, label="hand-over span" if i == 0 and a is ax else None)
        for i, x in enumerate(data.support_x_m):
            a.axvline(x, color="0.75", lw=0.6, zorder=0, label="supports" if i == 0 and a is ax else None)
    for w in data.wires:
        if w.kind == "contact":
            ax.plot(w.x_m, w.z_m, color=WIRE_COLOURS[w.wire % len(WIRE_COLOURS)], lw=1.1,
                    label=f"contact wire {w.wire} (section {w.section})", gid=f"contact-{w.wire}")
        else:
            top.plot(w.x_m, w.z_m, color="0.35", lw=0.9,
                     ls=PANTOGRAPH_STYLES[(w.section - 1) % len(PANTOGRAPH_STYLES)],
                     label=f"messenger (section {w.section})", gid=f"messenger-{w.section}")
    xs = np.concatenate([w.x_m for w in data.wires])
    ax.set_xlim(float(xs.min()), float(xs.max()))
    ax.set_xlabel("position x [m]")
    ax.set_ylabel("contact wire z [m]")
    top.set_ylabel("messenger z [m]")
    notes = [f"overlap {c['overlap']} (spans {c['first_span']}-{c['last_span']}): out-of-running wire "
             f">= {c['min_clearance_mm']:.1f} mm above the running one outside the hand-over span"
             for c in data.clearances]
    top.set_title(f"{data.case_name}: static heights of the wires" + "".join("\n" + t for t in notes), fontsize=10)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
    top.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
    return fig
