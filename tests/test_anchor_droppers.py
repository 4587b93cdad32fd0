"""Anchor spans with droppers of their own ([catenary.sections] anchor_droppers_m and
anchor_dropper_heights_m): where the droppers go, the heights they hold, a span without droppers against
the closed-form cable, the line's own layout given this way, and bad input."""
import json

import numpy as np
import pytest

import warpcat
from warpcat.errors import InputError
from warpcat.spec.sections import rise_at

from tests.test_sections import SECTIONS, small_sections

#: the four anchors of the small line (two overlaps): section 2's before overlap 1 (anchor span 55-110 m),
#: section 1's beyond it (275-330 m), section 3's before overlap 2 (330-385 m), section 2's beyond it
#: (550-605 m). Distances from the overlap's outer support (110, 275, 385, 550 m) towards the anchor.
PER_ANCHOR = [[6.0, 20.0, 34.0], [5.0, 15.0, 25.0, 35.0, 45.0], [], [10.0, 30.0]]


def own(**sections):
    return small_sections(**{"catenary.sections": {**SECTIONS, **sections}})


@pytest.fixture(scope="module")
def per_anchor():
    case = own(anchor_droppers_m=PER_ANCHOR)
    return case, warpcat.statics(case)


def _anchor_span(st, section: int, first: bool):
    """(x [m], design height [m], achieved height [m]) of the droppers of one anchor span of a section."""
    part = st.sections[section]
    m = part.mesh
    span = 0 if first else m.dropper_span.max()
    here = m.dropper_span == span
    return m.node_x_m[m.dropper_lower[here]], part.design_height_at_droppers_m[here], \
        part.contact_height_at_droppers_m[here]


def test_each_anchor_span_has_its_own_droppers_where_the_case_puts_them(per_anchor):
    case, st = per_anchor
    cats = case.catenary.tension_sections
    expected = {(1, True): [76.0, 90.0, 104.0],              # 34, 20, 6 m before the outer support at 110 m
                (0, False): [280.0, 290.0, 300.0, 310.0, 320.0],
                (2, True): [],                                # no droppers
                (1, False): [560.0, 580.0]}
    for (section, first), xs in expected.items():
        x, design, z = _anchor_span(st, section, first)
        assert x == pytest.approx(xs, abs=1e-9)
        # held at the rise to the anchor, without the line's pre-sag, within the 0.1 mm
        assert design == pytest.approx(rise_at(cats[section], x), abs=1e-12)
        assert np.abs(z - design).max(initial=0.0) < 1e-4
    # the ordinary and overlap spans keep the line's nine droppers
    m = st.sections[1].mesh
    assert [int(np.sum(m.dropper_span == s)) for s in range(1, 9)] == [9] * 8
    assert st.residual_N < 1e-3 and (st.dropper_forces_N > 0).all()
    err = np.abs(st.contact_height_at_droppers_m - st.design_height_at_droppers_m)
    assert err.max() < 1e-4


def test_the_anchor_spans_droppers_may_have_their_own_design_heights():
    """Heights given from the outer support towards the anchor: mirrored with the positions in the incoming
    section's anchor span (the anchor on its left)."""
    case = own(anchor_droppers_m=[5.0, 27.5, 50.0], anchor_dropper_heights_m=[0.32, 0.40, 0.55])
    st = warpcat.statics(case)
    x, design, z = _anchor_span(st, 1, True)
    assert x == pytest.approx([60.0, 82.5, 105.0]) and design.tolist() == [0.55, 0.40, 0.32]
    x, design, z = _anchor_span(st, 0, False)
    assert x == pytest.approx([280.0, 302.5, 325.0]) and design.tolist() == [0.32, 0.40, 0.55]
    assert np.abs(st.contact_height_at_droppers_m - st.design_height_at_droppers_m).max() < 1e-4


def test_the_line_s_layout_given_as_its_own_is_the_default_line():
    """The benchmark's dropper positions are symmetric in the span, so giving them as every anchor span's
    own layout puts the droppers where the default line has them. Without pre-sag the line is the default
    one to rounding; with the benchmark's pre-sag only the anchor spans' design heights change, by exactly
    the pre-sag, which an own layout does not get."""
    positions = list(warpcat.load_case("benchmark-55m").catenary.droppers.positions_m)
    level = {"catenary.presag.at_droppers_m": [0.0] * len(positions)}
    a = warpcat.statics(small_sections(**level))
    b = warpcat.statics(small_sections(**level, **{"catenary.sections": {**SECTIONS,
                                                                         "anchor_droppers_m": positions}}))
    assert np.abs(a.X_m - b.X_m).max() < 1e-9
    c = warpcat.statics(own(anchor_droppers_m=positions))
    d = warpcat.statics(small_sections())
    change = c.design_height_at_droppers_m - d.design_height_at_droppers_m
    presag = np.asarray(small_sections().catenary.presag.at_droppers_m)
    anchor = np.zeros(len(change), bool)
    offset = 0
    for part in c.sections:  # the anchor spans: a section's first span unless it is the line's first, and its last
        m = part.mesh
        spans = m.dropper_span
        first_section, last_section = offset == 0, offset + len(spans) == len(change)
        ends = ([] if first_section else [0]) + ([] if last_section else [spans.max()])
        anchor[offset:offset + len(spans)] = np.isin(spans, ends)
        offset += len(spans)
    assert anchor.sum() == 4 * len(positions)
    assert np.array_equal(change[~anchor], np.zeros((~anchor).sum()))
    assert change[anchor] == pytest.approx(np.tile(presag, 4), abs=1e-15)


def test_an_anchor_span_without_droppers_hangs_as_the_closed_form_cable():
    """With no droppers the contact wire hangs freely from the last dropper before the overlap's outer
    support to its anchor (a steady arm carries no static vertical load): the finite-element statics
    against the closed-form cable of :mod:`warpcat.model.classical` (measured: 0.027 mm)."""
    case = own(anchor_droppers_m=[])
    st = warpcat.statics(case)
    for k, part in enumerate(st.sections):
        cw = part.mesh.contact_chains[0]
        x, z_fe, z_cable = part.mesh.node_x_m[cw], part.X_m[cw, 2], part.classical.node_z_m[cw]
        sx = part.mesh.support_x_m
        for lo, hi in ([(sx[0], sx[1])] if k > 0 else []) + ([(sx[-2], sx[-1])] if k < 2 else []):
            free = (x >= lo) & (x <= hi)
            assert not np.isin(part.mesh.dropper_lower, cw[free]).any()
            assert np.abs(z_fe[free] - z_cable[free]).max() < 1e-4
            assert z_fe[free].min() < rise_at(case.catenary.tension_sections[k], x[free]).min()  # free: below the rise
    # the rows of the dropper tables skip the spans without droppers: section 2's first span (line span 1)
    rows = {(w, s) for w, s, _ in st.dropper_rows()}
    assert (1, 1) not in rows and (1, 2) in rows and (0, 0) in rows


def test_a_stitched_line_may_leave_a_stitch_wire_without_droppers_on_its_anchor_side():
    """Wuhan-Guangzhou's stitched line: the stitch wire at the overlap's outer support holds droppers on the
    overlap's side only when the anchor span has none; every dropper still at its design height."""
    case = warpcat.load_case("wuguang").with_overrides({
        "scenario.element_length_m": 1.0, "catenary.spans": 13, "evaluation.analysis_spans": [4, 5],
        "catenary.sections": {**SECTIONS, "anchor_droppers_m": []}})
    st = warpcat.statics(case)
    part = st.sections[0]
    last = case.catenary.tension_sections[0].spans - 1  # section 1's anchor span: no droppers
    m = part.mesh
    assert not (m.dropper_span == last).any()
    outer = m.support_x_m[last]  # the overlap's outer support: its stitch wire holds droppers before it only
    near = m.dropper_on_stitch & (np.abs(m.node_x_m[m.dropper_lower] - outer) < 10.0)
    assert near.sum() >= 1 and (m.node_x_m[m.dropper_lower[near]] < outer).all()
    assert np.abs(st.contact_height_at_droppers_m - st.design_height_at_droppers_m).max() < 1e-4
    assert st.residual_N < 1e-3


@pytest.mark.parametrize("change, field", [
    ({"anchor_droppers_m": [[5.0], [5.0]]}, "anchor_droppers_m"),             # two lists for four anchors
    ({"anchor_droppers_m": [5.0, 60.0]}, r"anchor_droppers_m\[1\]"),          # beyond the 55 m anchor span
    ({"anchor_droppers_m": [20.0, 10.0]}, r"anchor_droppers_m\[1\]"),         # not increasing
    ({"anchor_droppers_m": [0.05, 10.0]}, r"anchor_droppers_m\[0\]"),         # too close to the support
    ({"anchor_droppers_m": [[5.0], [5.0], [5.0], [5.0, 58.0]]}, r"anchor_droppers_m\[3\]\[1\]"),
    ({"anchor_droppers_m": [5.0, 35.0], "anchor_span_m": 30.0}, r"anchor_droppers_m\[1\]"),
    ({"anchor_droppers_m": [5.0, [15.0]]}, "anchor_droppers_m"),              # numbers and lists mixed
    ({"anchor_dropper_heights_m": [0.3]}, "anchor_dropper_heights_m"),        # heights without droppers
    ({"anchor_droppers_m": [5.0, 15.0], "anchor_dropper_heights_m": [0.3]}, "anchor_dropper_heights_m"),
    ({"anchor_droppers_m": [5.0], "anchor_dropper_heights_m": [2.5]}, r"anchor_dropper_heights_m\[0\]"),
])
def test_bad_anchor_droppers_are_refused_naming_the_key(change, field):
    with pytest.raises(InputError, match=f"catenary.sections.{field}"):
        own(**change)


@pytest.mark.slow  # CI's slow step: the variant loop, the tests' oracle, against the chain layout
def test_the_layouts_agree_on_anchor_spans_of_their_own(per_anchor):
    case, _ = per_anchor
    a, b = warpcat.simulate(case, layout="chain"), warpcat.simulate(case, layout="variant")
    for name in ("contact_force_N", "contact_force_wire_N", "uplift_m", "dropper_slack_time_s"):
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name


def test_statics_reports_an_anchor_span_without_droppers(per_anchor, tmp_path, capsys):
    """The per-wire table has a row for every span of every section, also one without droppers; the JSON
    lists the droppers by (wire, span) rows, as `Statics.dropper_rows` groups them."""
    from warpcat.cli import main
    from warpcat.wires import dropper_table

    case, st = per_anchor
    table = {(r["wire"], r["span"]): r for r in dropper_table(case, st)}
    assert table[(2, 7)]["droppers"] == 0 and table[(2, 7)]["length_min_m"] is None  # section 3's anchor span
    assert table[(1, 2)]["droppers"] == 3 and table[(1, 11)]["droppers"] == 2
    assert table[(0, 6)]["droppers"] == 5 and table[(0, 6)]["role"] == "anchor"
    out = tmp_path / "statics.json"
    argv = ["statics", "benchmark-55m-sections", "--element-length", "2.0", "--json", str(out),
            "--set", "catenary.sections.anchor_droppers_m=[[6.0, 20.0, 34.0], [], [5.0, 25.0, 45.0], [10.0]]"]
    assert main(argv) == 0
    assert "anchor            0               -" in capsys.readouterr().out
    doc = json.loads(out.read_text())
    rows = [(r["wire"], r["span"]) for r in doc["dropper_rows"]]
    assert len(rows) == len(doc["dropper_lengths_m"]) == len(doc["design_height_at_droppers_m"])
    counts = dict(zip(rows, map(len, doc["dropper_lengths_m"])))
    assert counts[(1, 7)] == 3 and (0, 11) not in counts and counts[(2, 16)] == 3 and counts[(1, 20)] == 1
    assert set(counts.values()) == {1, 3, 9}
    assert next(r for r in doc["wires"] if (r["wire"], r["span"]) == (0, 11))["droppers"] == 0
