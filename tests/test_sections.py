"""A line of tension sections joined by overlaps: the case keys, the layout of the sections, the
statics of every section and span kind, and the hand-over of the head from one contact wire to the next."""
import dataclasses

import numpy as np
import pytest

import warpcat
from warpcat.errors import InputError
from warpcat.spec.sections import overlap_layout, rise_at

#: overlaps on spans 3-5 and 8-10 (from 1) of 13 spans: sections over supports 0-6, 1-11 and 6-13
SECTIONS = {"overlap_first_spans": [3, 8], "overlap_offset_m": 0.2, "raise_inner_m": 0.1, "raise_outer_m": 0.3,
            "anchor_height_m": 0.6, "anchor_offset_m": 0.5}
SMALL = {"scenario.precision": "float64", "scenario.element_length_m": 1.0, "catenary.spans": 13,
         "evaluation.analysis_spans": [4, 5], "catenary.sections": SECTIONS}


def small_sections(**overrides):
    return warpcat.load_case("benchmark-55m").with_overrides({**SMALL, **overrides})


@pytest.fixture(scope="module")
def case():
    return small_sections()


@pytest.fixture(scope="module")
def run(case):
    return warpcat.simulate(case, layout="chain")


def test_the_sections_span_from_anchor_to_anchor(case):
    cats = case.catenary.tension_sections
    assert [(c.x0_m, c.spans) for c in cats] == [(0.0, 6), (55.0, 10), (330.0, 7)]
    assert overlap_layout(13, [3, 8], 3, "f", "x") == [(0, 6), (1, 11), (6, 13)]
    assert overlap_layout(20, [3, 11], 5, "f", "x") == [(0, 8), (1, 16), (9, 20)]
    # the zig-zag keeps the line's sides: section 2 starts at support 1
    assert [c.stagger_first_sign for c in cats] == [1.0, -1.0, 1.0]
    # both wires of an overlap are at the running height at the middle of its middle span, and each is
    # raised where the other runs
    mid = 165.0 + 27.5
    assert rise_at(cats[0], [mid, 220.0, 275.0, 330.0]).tolist() == pytest.approx([0.0, 0.1, 0.3, 0.6])
    assert rise_at(cats[1], [55.0, 110.0, 165.0, mid, 300.0]).tolist() == pytest.approx([0.6, 0.3, 0.1, 0.0, 0.0])


def test_each_anchor_may_have_its_own_height_and_offset():
    """Anchors along the line: section 2's before overlap 1 (support 1), section 1's beyond it (support
    6), section 3's before overlap 2 (support 6), section 2's beyond it (support 11)."""
    case = small_sections(**{"catenary.sections": {**SECTIONS, "anchor_height_m": [0.6, 0.5, 0.4, 0.7],
                                                   "anchor_offset_m": [0.5, 0.6, 0.7, 0.8]}})
    cats = case.catenary.tension_sections
    assert rise_at(cats[1], [55.0, 605.0]).tolist() == pytest.approx([0.6, 0.7])
    assert rise_at(cats[0], [330.0]).tolist() == pytest.approx([0.5])
    assert rise_at(cats[2], [330.0]).tolist() == pytest.approx([0.4])
    # the incoming section's wires go out to +, the outgoing one's to -
    assert [dict(cats[1].offset_points_m)[x] for x in (55.0, 605.0)] == pytest.approx([0.5, -0.8])
    assert dict(cats[0].offset_points_m)[330.0] == pytest.approx(-0.6)
    assert dict(cats[2].offset_points_m)[330.0] == pytest.approx(0.7)


def test_an_anchor_span_may_have_its_own_length():
    """Anchor spans of 50, 60, 45 and 65 m (the line's are 55 m): each anchor an anchor span beyond its
    overlap's outer support, the span's droppers the line's layout stretched to its length, the wires
    anchored there at their anchor height and offset, and every dropper at its design height."""
    spans = [50.0, 60.0, 45.0, 65.0]
    case = small_sections(**{"catenary.sections": {**SECTIONS, "anchor_span_m": spans}})
    cats = case.catenary.tension_sections
    # anchors: section 2's 50 m before support 2 (x = 110), section 1's 60 m beyond support 5 (275),
    # section 3's 45 m before support 7 (385), section 2's 65 m beyond support 10 (550)
    assert [c.x0_m for c in cats] == pytest.approx([0.0, 60.0, 340.0])
    assert [c.support_x_m[-1] for c in cats] == pytest.approx([335.0, 615.0, 715.0])
    assert cats[1].span_lengths_m[0] == 50.0 and cats[1].span_lengths_m[-1] == 65.0
    assert cats[1].dropper_scale[0] == pytest.approx(50 / 55) and cats[1].dropper_scale[1:-1] == (1.0,) * 8
    st = warpcat.statics(case)
    part = st.sections[1]
    first_span = part.mesh.dropper_span == 0
    positions = np.asarray(case.catenary.droppers.positions_m)
    assert part.mesh.node_x_m[part.mesh.dropper_lower[first_span]] == pytest.approx(60.0 + positions * 50 / 55)
    # the contact wire's ends at the anchors: height, lateral offset (incoming to +, outgoing to -)
    cw = part.mesh.contact_chains[0]
    assert part.X_m[cw[0]] == pytest.approx([60.0, 0.5, 0.6], abs=1e-3)
    assert part.X_m[cw[-1]] == pytest.approx([615.0, -0.5, 0.6], abs=1e-3)
    err = np.abs(st.contact_height_at_droppers_m - st.design_height_at_droppers_m)
    assert err.max() < 1e-4
    # the span roles and the spans' numbering stay the line's
    from warpcat.wires import span_roles
    assert span_roles(case.catenary, 1)[1] == "anchor" and span_roles(case.catenary, 1)[10] == "anchor"
    assert sorted(set(st.mesh.dropper_span[np.asarray(st.mesh.dropper_wire) == 1])) == list(range(1, 11))


def test_anchor_spans_of_the_line_s_length_are_the_default_line():
    """Anchor spans given as the line's own 55 m give the default line's statics (to rounding: the
    anchor's position is then computed from the next support back)."""
    a = warpcat.statics(small_sections())
    b = warpcat.statics(small_sections(**{"catenary.sections": {**SECTIONS, "anchor_span_m": 55.0}}))
    assert np.abs(a.X_m - b.X_m).max() < 1e-9


def test_a_line_without_sections_is_its_own_one_section():
    cat = warpcat.load_case("benchmark-55m").catenary
    assert cat.sections is None and cat.tension_sections == (cat,)


@pytest.mark.parametrize("change, field", [
    ({"overlap_first_spans": [2, 8]}, "overlap_first_spans"),   # no room for the anchor span before
    ({"overlap_first_spans": [3, 6]}, "overlap_first_spans"),   # the second overlap's anchor inside the first
    ({"overlap_first_spans": [3, 10]}, "overlap_first_spans"),  # its anchor span beyond the line
    ({"overlap_spans": 4}, "overlap_spans"),
    ({"anchor_height_m": [0.5, 0.6]}, "anchor_height_m"),       # two overlaps: four anchors
    ({"anchor_span_m": [50.0, 60.0]}, "anchor_span_m"),
    ({"anchor_span_m": 5.0}, "anchor_span_m"),                   # shorter than any anchor span
    ({"overrides": {"4": {"wire_ends": "anchored"}}}, "overrides.4"),
    ({"overrides": {"2": {"droppers": {"EA_N": 1e5}}}}, "overrides.2.droppers"),
])
def test_bad_sections_are_refused_naming_the_key(change, field):
    with pytest.raises(InputError, match=f"catenary.sections.{field}"):
        small_sections(**{"catenary.sections": {**SECTIONS, **change}})


def test_a_bad_value_of_one_section_names_its_override():
    bad = {"2": {"contact_wire": {"tension_N": -1.0}}}
    field = r"catenary.sections.overrides.2 \(section 2: catenary.contact_wire.tension_N\)"
    with pytest.raises(InputError, match=field):
        small_sections(**{"catenary.sections": {**SECTIONS, "overrides": bad}})


def test_each_section_has_its_own_data():
    own = {"2": {"contact_wire": {"tension_N": 20000.0}, "wire_ends": "anchored"}}
    case = small_sections(**{"catenary.sections": {**SECTIONS, "overrides": own}})
    cats = case.catenary.tension_sections
    assert [c.contact_wire.tension_N for c in cats] == [22000.0, 20000.0, 22000.0]
    assert [c.wire_ends for c in cats] == ["compensated", "anchored", "compensated"]
    st = warpcat.statics(case)
    # horizontal tension of the contact-wire elements of each section
    for part, tension in zip(st.sections, (22000.0, 20000.0, 22000.0)):
        contact = np.nonzero(part.mesh.elem_wire == 0)[0]  # the wire elements are the first bars, chain 0 first
        d = part.X_m[part.bars.j[contact]] - part.X_m[part.bars.i[contact]]
        H = part.tension_N[contact] * np.linalg.norm(d[:, :2], axis=1) / np.linalg.norm(d, axis=1)
        assert np.median(H) == pytest.approx(tension, rel=1e-3)


def test_every_section_hangs_through_its_design_heights_also_in_overlap_and_anchor_spans(case):
    st = warpcat.statics(case)
    assert st.mesh.n_contact_wires == 3
    err = np.abs(st.contact_height_at_droppers_m - st.design_height_at_droppers_m)
    assert err.max() < 1e-4
    # the design includes the rise: up to the anchor height minus the pre-sag
    assert st.design_height_at_droppers_m.max() > 0.4
    # the union is each section solved alone, side by side
    offset = 0
    for cat, part in zip(case.catenary.tension_sections, st.sections):
        alone = warpcat.statics(dataclasses.replace(case, catenary=cat))
        n = alone.mesh.n_nodes
        assert np.array_equal(st.X_m[offset:offset + n], alone.X_m)
        offset += n
    assert offset == st.mesh.n_nodes


def test_the_out_of_running_wire_is_above_the_running_one_outside_the_hand_over_span(case):
    """Over overlap 1 (spans 3-5, supports 2-5), outside its middle span, the raised wire is at least
    its design rise at the inner support (0.1 m) minus the pre-sag and the free hang near the steady
    arms above the running wire; in the middle span they cross."""
    st = warpcat.statics(case)
    sx = st.mesh.support_x_m
    (x0, z0), (x1, z1) = [(st.X_m[c, 0], st.X_m[c, 2]) for c in st.mesh.contact_chains[:2]]
    for a, b, outgoing_up in ((2, 3, False), (4, 5, True)):
        xs = np.linspace(sx[a], sx[b], 400)
        gap = np.interp(xs, x0, z0) - np.interp(xs, x1, z1)
        gap = gap if outgoing_up else -gap
        assert gap.min() > 0.08
    xs = np.linspace(sx[3], sx[4], 400)
    gap = np.interp(xs, x0, z0) - np.interp(xs, x1, z1)
    assert gap.min() < 0 < gap.max()


def test_the_head_hands_over_inside_the_overlap_without_a_jump(run):
    """Both wires carry force only over a stretch of the overlap's middle span; the per-wire forces add
    up to the total; the total's largest change from one sample to the next over the hand-over is no
    larger than over the ordinary spans of the same run."""
    sx = run.support_x_m
    hx = run.head_x_m[0, 0]
    f = run.contact_force_N[0, 0]
    fw = run.contact_force_wire_N[0, 0]
    on = np.isfinite(hx)
    assert fw.shape[0] == 3
    np.testing.assert_allclose(fw.sum(axis=0)[on], f[on], rtol=0, atol=1e-9 * np.nanmax(f))
    for k, (lo, hi) in enumerate(((3, 4), (8, 9))):  # the middle spans of the two overlaps
        both = on & (fw[k] > 0) & (fw[k + 1] > 0)
        assert both.any()
        assert sx[lo] < hx[both].min() and hx[both].max() < sx[hi]
        assert not np.any(fw[k][on & (hx > sx[hi + 2])] > 0)      # wire k leaves beyond the overlap
        assert not np.any(fw[k + 1][on & (hx < sx[lo - 1])] > 0)  # wire k + 1 starts inside it
    jump = np.abs(np.diff(f))
    x = hx[1:]

    def worst(a, b):
        return np.nanmax(jump[(x >= sx[a]) & (x <= sx[b])])

    ordinary = max(worst(1, 2), worst(6, 7), worst(11, 12))
    assert worst(3, 4) <= ordinary and worst(8, 9) <= 1.2 * ordinary


@pytest.mark.slow  # CI's slow step (the default suite runs the chain layout on this line, and the variant
# loop against the chain layout on the twin line in tests/test_contact_wires.py)
@pytest.mark.parametrize("layout", ["variant", "gather"])
def test_the_layouts_agree_on_a_line_of_sections(case, run, layout):
    other = warpcat.simulate(case, layout=layout)
    for name in ("contact_force_N", "contact_force_wire_N", "uplift_m", "dropper_slack_time_s"):
        assert np.array_equal(getattr(run, name), getattr(other, name), equal_nan=True), name


def test_uplift_is_recorded_at_every_support_of_every_wire(case, run):
    cats = case.catenary.tension_sections
    assert run.uplift_m.shape[1] == sum(c.spans + 1 for c in cats)
    for k, c in enumerate(cats):
        assert np.allclose(run.uplift_x_m[run.uplift_wire == k], c.support_x_m, atol=1e-6)


def test_a_line_of_sections_as_built_and_with_twin_wires():
    """Lines as built: every section its own seeded errors (independent streams from the line's seed),
    the same seed the same line bit for bit; twin contact wires in every section."""
    irr = {"catenary.irregularity.seed": 5, "catenary.irregularity.dropper_length_std_m": 0.005}
    a, b = warpcat.statics(small_sections(**irr)), warpcat.statics(small_sections(**irr))
    assert np.array_equal(a.X_m, b.X_m)
    errors = [p.realisation.dropper_dL0_m for p in a.sections]
    assert all(0.003 < np.sqrt(np.mean(e ** 2)) < 0.007 for e in errors)
    assert not np.allclose(errors[0][:10], errors[1][:10])
    twin = warpcat.statics(small_sections(**{"catenary.twin_contact_wire.spacing_m": 0.1}))
    assert twin.mesh.n_contact_wires == 6
    assert np.abs(twin.contact_height_at_droppers_m - twin.design_height_at_droppers_m).max() < 1e-4


def test_a_rise_that_droppers_cannot_hold_is_refused_naming_the_section():
    """A 1.5 m rise over half a span bends the wire upwards far beyond what its weight over its tension
    allows between droppers that cannot push: form-finding refuses it and names the section."""
    from warpcat.errors import SimulationError

    case = small_sections(**{"catenary.sections": {**SECTIONS, "raise_inner_m": 1.5, "raise_outer_m": 1.6,
                                                   "anchor_height_m": 1.7}})
    with pytest.raises(SimulationError, match=r"tension section 1 \(its span 1 is span 1 of the line\).*cannot push"):
        warpcat.statics(case)


def test_the_elasticity_of_an_ordinary_span_is_the_one_section_lines():
    """The static elasticity at the middle span of benchmark-55m-sections (an ordinary span of section 2)
    against benchmark-55m's (the same wires, one section): the sections are independent, so an ordinary
    span far from the anchors is the same line, to the share of the wires' length that differs."""
    from warpcat.elasticity import static_elasticity

    over = {"scenario.element_length_m": 1.0}
    lines = warpcat.load_case("benchmark-55m-sections").with_overrides(over)
    one = warpcat.load_case("benchmark-55m").with_overrides(over)
    a, b = static_elasticity(lines), static_elasticity(one)
    assert a.span == 14 and a.support == 13
    assert a.midspan_mm_per_N == pytest.approx(b.midspan_mm_per_N, rel=0.01)
    assert a.support_mm_per_N == pytest.approx(b.support_mm_per_N, rel=0.01)


@pytest.mark.slow  # CI's slow step: a sweep of two lines of sections end to end
def test_a_sweep_over_the_overlap_geometry(tmp_path):
    """Every variant its own line of sections: a sweep axis on a [catenary.sections] key; the plan groups
    the variants by the merged mesh, and the raise of the out-of-running wire changes the statistics."""
    from warpcat.sweep import run_sweep

    spec = tmp_path / "s.toml"
    spec.write_text('[sweep]\nbase = "benchmark-55m"\n[fixed]\ncatenary.spans = 13\n'
                    'catenary.sections = { overlap_first_spans = [3, 8], overlap_offset_m = 0.2, raise_inner_m = 0.1, '
                    'raise_outer_m = 0.3, anchor_height_m = 0.6, anchor_offset_m = 0.5 }\n'
                    'scenario.element_length_m = 1.0\nevaluation.analysis_spans = [4, 5]\n'
                    '[[axes]]\npath = "catenary.sections.raise_inner_m"\nvalues = [0.08, 0.12]\n')
    summary = run_sweep(spec, tmp_path / "out", progress=False)
    assert len(summary) == 2 and summary.std_N.notna().all()
    assert summary.std_N.iloc[0] != summary.std_N.iloc[1]
