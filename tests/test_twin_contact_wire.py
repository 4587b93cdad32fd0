"""Twin contact wire ([catenary.twin_contact_wire]): the case keys, the mesh and the statics."""
from __future__ import annotations

import importlib.resources

import numpy as np
import pytest

import warpcat
from warpcat.errors import InputError
from warpcat.model.classical import classical_statics
from warpcat.model.mesh import CONTACT, build_mesh
from warpcat.model.statics import solve_statics
from warpcat.model.system import _bending, support_springs
from warpcat.spec.load import case_from_dict, parse_toml

SHORT = {"catenary.spans": 3, "evaluation.analysis_spans": [2, 2], "scenario.element_length_m": 1.0}
TWIN = {"catenary.twin_contact_wire.spacing_m": 0.1}


def short(**overrides):
    """benchmark-55m on 3 spans with 1 m elements, with ``overrides`` (dotted paths, '__' for '.')."""
    over = dict(SHORT)
    over.update({k.replace("__", "."): v for k, v in overrides.items()})
    return warpcat.load_case("benchmark-55m").with_overrides(over)


def twin(**overrides):
    return short(**{**{k.replace(".", "__"): v for k, v in TWIN.items()}, **overrides})


@pytest.fixture(scope="module")
def single_statics():
    return solve_statics(short())


@pytest.fixture(scope="module")
def twin_statics():
    return solve_statics(twin())


# ---------------------------------------------------------------------------------------------------
# Case keys
# ---------------------------------------------------------------------------------------------------


def test_absent_section_is_one_contact_wire():
    cat = short().catenary
    assert cat.twin_contact_wire is None
    assert cat.contact_wires == (cat.contact_wire,) and cat.contact_wire_offsets_m == (0.0,)


def test_twin_wire_keys_default_to_the_contact_wire():
    cat = twin(catenary__twin_contact_wire__tension_N=18000.0).catenary
    first, second = cat.contact_wires
    assert cat.twin_contact_wire.spacing_m == 0.1
    assert second.tension_N == 18000.0
    assert (second.mass_per_length_kg_per_m, second.EA_N, second.EI_N_m2) == \
        (first.mass_per_length_kg_per_m, first.EA_N, first.EI_N_m2)
    assert cat.contact_wire_offsets_m == (-0.05, 0.05)


@pytest.mark.parametrize("key,value", [("spacing_m", -0.1), ("spacing_m", 2.0), ("tension_N", -1.0),
                                       ("mass_per_length_kg_per_m", 0.0), ("EA_N", 0.0)])
def test_bad_twin_values_name_the_field(key, value):
    with pytest.raises(InputError) as info:
        twin(**{f"catenary__twin_contact_wire__{key}": value})
    assert f"catenary.twin_contact_wire.{key}" in str(info.value)
    assert str(value) in str(info.value)


def test_negative_spacing_in_a_case_file_names_file_and_field():
    text = importlib.resources.files("warpcat").joinpath("cases", "benchmark-55m-twin.toml").read_text()
    text = text.replace("spacing_m = 0.1 ", "spacing_m = -0.1 ", 1)
    assert "spacing_m = -0.1" in text
    with pytest.raises(InputError) as info:
        case_from_dict(parse_toml(text, "<twin>"), "<twin>")
    message = str(info.value)
    assert "<twin>" in message and "catenary.twin_contact_wire.spacing_m" in message and "-0.1" in message


def test_twin_strain_is_checked():
    with pytest.raises(InputError, match="catenary.twin_contact_wire.tension_N"):
        twin(catenary__twin_contact_wire__EA_N=1.0e5)


def test_shipped_twin_case():
    case = warpcat.load_case("benchmark-55m-twin")
    base = warpcat.load_case("benchmark-55m")
    assert case.catenary.twin_contact_wire.spacing_m == 0.1
    assert case.catenary.contact_wires[1] == base.catenary.contact_wire
    assert case.catenary.contact_wire == base.catenary.contact_wire
    assert case.catenary.messenger_wire == base.catenary.messenger_wire


# ---------------------------------------------------------------------------------------------------
# Mesh
# ---------------------------------------------------------------------------------------------------


def test_single_wire_mesh_fields():
    cat = short().catenary
    m = build_mesh(cat, 1.0)
    assert m.n_contact_wires == 1 and len(m.contact_chains) == 1
    assert np.array_equal(m.contact_chains[0], m.contact_nodes)
    assert m.support_contact_nodes.shape == (1, cat.spans + 1)
    assert np.array_equal(m.support_contact_nodes[0], m.support_contact_node)
    assert not np.any(m.dropper_wire)
    assert np.array_equal(m.elem_wire, np.repeat(np.arange(len(m.chains)), [len(c) - 1 for c in m.chains]))


@pytest.mark.parametrize("hinged", [False, True])
def test_twin_mesh_appends_the_second_wire(hinged):
    extra = {}
    if hinged:
        extra = {"catenary__stagger_m": 0.3, "catenary__supports": None,
                 "catenary__locator__mass_per_length_kg_per_m": 1.0, "catenary__locator__length_m": 1.0}
    one = build_mesh(short(**extra).catenary, 1.0)
    cat = twin(**extra).catenary
    m = build_mesh(cat, 1.0)
    n1 = one.n_nodes
    W, S, P = 2, cat.spans, len(cat.droppers.positions_m)
    # single-wire numbering unchanged, the twin's nodes (and then its pins) after all others
    assert np.array_equal(m.node_x_m[:n1], one.node_x_m)
    assert np.array_equal(m.node_kind[:n1], one.node_kind)
    for a, b in zip(m.chains, one.chains):
        assert np.array_equal(a, b)
    assert len(m.chains) == len(one.chains) + 1 and m.chain_kind[-1] == CONTACT
    tw = m.chains[-1]
    assert tw[0] == n1 and np.array_equal(tw, n1 + np.arange(len(one.chains[0])))
    assert np.array_equal(m.node_x_m[tw], one.node_x_m[one.chains[0]])
    assert m.n_contact_wires == 2
    assert np.array_equal(m.contact_chains[0], one.chains[0]) and np.array_equal(m.contact_chains[1], tw)
    # plan: wire k at zig-zag + (k - 1/2) spacing
    assert np.allclose(m.node_y_m[tw] - m.node_y_m[m.chains[0]], 0.1, atol=1e-15)
    assert np.allclose(m.node_y_m[m.chains[0]], one.node_y_m[one.chains[0]] - 0.05, atol=1e-15)
    # elements
    assert np.array_equal(m.elem_i[:len(one.elem_i)], one.elem_i)
    assert (m.elem_kind[len(one.elem_i):] == CONTACT).all()
    assert (m.elem_wire[len(one.elem_i):] == len(m.chains) - 1).all()
    # droppers: wire-major, same upper nodes, same spans and indices
    D = S * P
    assert len(m.dropper_upper) == W * D
    assert np.array_equal(m.dropper_upper[:D], one.dropper_upper)
    assert np.array_equal(m.dropper_upper[D:], one.dropper_upper)
    assert np.array_equal(m.dropper_lower[:D], one.dropper_lower)
    assert np.isin(m.dropper_lower[D:], tw).all()
    assert np.array_equal(m.node_x_m[m.dropper_lower[D:]], m.node_x_m[m.dropper_lower[:D]])
    assert np.array_equal(m.dropper_wire, np.repeat([0, 1], D))
    for f in ("dropper_span", "dropper_index", "dropper_on_stitch"):
        assert np.array_equal(getattr(m, f), np.tile(getattr(one, f), 2))
    # supports
    assert m.support_contact_nodes.shape == (W, S + 1)
    assert np.array_equal(m.support_contact_node, one.support_contact_node)
    assert np.isin(m.support_contact_nodes[1], tw).all()
    assert (m.node_contact_wire[tw] == 1).all() and (m.node_contact_wire[m.chains[1]] == -1).all()
    if hinged:
        assert np.array_equal(m.locator_pin[:S - 1], one.locator_pin)
        assert np.array_equal(m.locator_tip[:S - 1], one.locator_tip)
        assert np.array_equal(m.locator_tip[S - 1:], m.support_contact_nodes[1, 1:-1])
        assert (m.locator_pin[S - 1:] > tw[-1]).all()
    else:
        assert len(m.locator_pin) == 0 and m.n_nodes == n1 + len(tw)


# ---------------------------------------------------------------------------------------------------
# Statics
# ---------------------------------------------------------------------------------------------------


def test_single_wire_statics_shapes(single_statics):
    st = single_statics
    S, P = 3, 9
    assert st.dropper_lengths_m.shape == (S * P,) and st.steady_arm_load_N.shape == (S - 1,)
    assert set(st.static_heights_m) == {"contact_wire", "messenger_wire"}


def test_twin_statics_hangs_both_wires_at_their_design_heights(twin_statics):
    st = twin_statics
    S, P = 3, 9
    for name in ("dropper_lengths_m", "dropper_unstretched_m", "dropper_forces_N", "contact_height_at_droppers_m",
                 "design_height_at_droppers_m", "messenger_height_at_droppers_m"):
        assert getattr(st, name).shape == (2 * S * P,), name
    assert st.steady_arm_load_N.shape == (2 * (S - 1),)
    assert np.max(np.abs(st.contact_height_at_droppers_m - st.design_height_at_droppers_m)) < 1e-4
    # each wire through the same design heights
    assert np.array_equal(*st.design_height_at_droppers_m.reshape(2, -1))
    assert st.residual_N < 1e-3
    assert (st.dropper_forces_N > 0).all()
    # both droppers of a position hang from the same node
    assert np.array_equal(*st.messenger_height_at_droppers_m.reshape(2, -1))
    heights = st.static_heights_m
    assert set(heights) == {"contact_wire", "messenger_wire", "contact_wire_1"}
    assert np.allclose(heights["contact_wire_1"][0], heights["contact_wire"][0], rtol=0, atol=1e-9)
    # the compensated ends of the twin pull with its own tension
    tw = st.mesh.contact_chains[1]
    assert st.external_N[tw[0], 0] == pytest.approx(-22000.0, rel=1e-3)
    assert st.external_N[tw[-1], 0] == pytest.approx(22000.0, rel=1e-3)
    # every contact wire's interior support laterally fixed (spring steady arms)
    assert st.fixed_static[st.mesh.support_contact_nodes[:, 1:-1].reshape(-1), 1].all()


def test_twin_classical_and_fe_dropper_lengths_agree(twin_statics):
    """As tests/test_statics.py checks for one wire (1 mm). The FE dropper is clamp to clamp and leans
    laterally from the messenger to its wire; the closed form is vertical: compare the vertical length."""
    st = twin_statics
    classical = st.classical.dropper_length_m
    vertical = st.messenger_height_at_droppers_m - st.contact_height_at_droppers_m
    assert np.max(np.abs(vertical - classical)) < 1e-3
    # the 3-D length exceeds the vertical one by at most the lateral offset's share
    assert (st.dropper_lengths_m >= vertical - 1e-12).all()
    assert np.max(st.dropper_lengths_m - vertical) < 0.05 ** 2 / (2 * vertical.min())


def test_twin_classical_loads_the_messenger_with_both_droppers():
    cat_one, cat_two = short().catenary, twin().catenary
    one = classical_statics(cat_one, build_mesh(cat_one, 1.0))
    two = classical_statics(cat_two, build_mesh(cat_two, 1.0))
    D = len(one.dropper_force_N)
    assert np.allclose(two.dropper_force_N[:D], two.dropper_force_N[D:], rtol=1e-12)
    # the same wire: the same force but for the dropper's own weight (the dropper is shorter)
    half_weight = cat_one.droppers.mass_per_length_kg_per_m * 9.81 / 2
    expected = one.dropper_force_N + half_weight * (two.dropper_length_m[:D] - one.dropper_length_m)
    assert np.allclose(two.dropper_force_N[:D], expected, rtol=1e-9)
    assert (two.dropper_length_m[:D] < one.dropper_length_m).all()  # a messenger carrying twice sags more


def test_twin_wire_uses_its_own_data():
    st = solve_statics(twin(catenary__twin_contact_wire__tension_N=18000.0,
                            catenary__twin_contact_wire__mass_per_length_kg_per_m=1.0,
                            catenary__twin_contact_wire__EI_N_m2=100.0))
    m = st.mesh
    assert np.max(np.abs(st.contact_height_at_droppers_m - st.design_height_at_droppers_m)) < 1e-4
    tw = m.contact_chains[1]
    assert st.external_N[tw[-1], 0] == pytest.approx(18000.0, rel=1e-3)
    assert st.external_N[m.contact_chains[0][-1], 0] == pytest.approx(22000.0, rel=1e-3)
    # the lighter wire needs smaller dropper forces
    first, second = st.dropper_forces_N.reshape(2, -1)
    assert (second < first).all()
    case = twin(catenary__twin_contact_wire__EI_N_m2=100.0)
    st2 = solve_statics(case)
    bi, bj, bk, abc, EIw = _bending(st2, case)
    on_twin = np.isin(bj, st2.mesh.contact_chains[1])
    on_first = np.isin(bj, st2.mesh.contact_chains[0])
    # the two wires' triplets have the same lengths (same x, same heights): EI w in the ratio of the EIs
    assert on_twin.sum() == on_first.sum() > 0
    assert np.allclose(EIw[on_twin] / EIw[on_first], 100.0 / 195.0, rtol=1e-6)


def test_twin_support_springs_cover_both_wires():
    case = twin()
    m = build_mesh(case.catenary, 1.0)
    nodes, k = support_springs(case, m)
    arms = m.support_contact_nodes[:, 1:-1].reshape(-1)
    assert np.isin(arms, nodes).all()
    assert np.allclose(k[np.isin(nodes, arms)], case.catenary.supports.steady_arm_stiffness_N_per_m)


def _halved(case):
    """``case`` as a twin line at spacing 0 whose two wires, droppers and steady arms each carry half."""
    cat = case.catenary
    cw, dr, sup = cat.contact_wire, cat.droppers, cat.supports
    over = {"catenary.twin_contact_wire.spacing_m": 0.0}
    for k in ("mass_per_length_kg_per_m", "tension_N", "EA_N", "EI_N_m2"):
        over[f"catenary.contact_wire.{k}"] = getattr(cw, k) / 2
    over["catenary.droppers.EA_N"] = dr.EA_N / 2
    over["catenary.droppers.mass_per_length_kg_per_m"] = dr.mass_per_length_kg_per_m / 2
    over["catenary.droppers.clamp_mass_messenger_kg"] = dr.clamp_mass_messenger_kg / 2
    over["catenary.droppers.clamp_mass_contact_kg"] = dr.clamp_mass_contact_kg / 2
    over["catenary.supports.steady_arm_stiffness_N_per_m"] = sup.steady_arm_stiffness_N_per_m / 2
    over["catenary.supports.steady_arm_mass_kg"] = sup.steady_arm_mass_kg / 2
    return case.with_overrides(over)


def test_two_half_wires_at_one_place_are_the_single_wire(single_statics):
    case = short()
    halved = _halved(case)
    assert halved.catenary.twin_contact_wire.wire == halved.catenary.contact_wire  # the defaults: the halves
    a, b = single_statics, solve_statics(halved)

    def rel(x, y):
        return np.max(np.abs(x - y)) / np.max(np.abs(y))

    ha, hb = a.static_heights_m, b.static_heights_m
    assert rel(hb["contact_wire"][1], ha["contact_wire"][1]) < 1e-9
    assert rel(hb["contact_wire_1"][1], ha["contact_wire"][1]) < 1e-9
    assert rel(hb["messenger_wire"][1], ha["messenger_wire"][1]) < 1e-9
    assert rel(b.dropper_forces_N.reshape(2, -1).sum(axis=0), a.dropper_forces_N) < 1e-9
    assert rel(b.messenger_support_reaction_N, a.messenger_support_reaction_N) < 1e-9
    cls = b.classical.dropper_force_N.reshape(2, -1)
    assert rel(cls[0] + cls[1], a.classical.dropper_force_N) < 1e-9
    # the masses: the two halves sum to the single wire's at every place
    n1 = a.mesh.n_nodes
    tw = b.mesh.contact_chains[1]
    mass = b.mass_kg[:n1].copy()
    mass[a.mesh.contact_chains[0]] += b.mass_kg[tw]
    assert rel(mass, a.mass_kg) < 1e-9


def test_twin_line_as_built():
    """Lines as built on twin lines: one error per dropper and per steady arm of each wire, wear on both."""
    irr = {"catenary__irregularity__seed": 3, "catenary__irregularity__dropper_length_std_m": 0.003,
           "catenary__irregularity__support_height_std_m": 0.01, "catenary__irregularity__stagger_std_m": 0.01,
           "catenary__irregularity__wear_fraction": 0.1}
    st = solve_statics(twin(**irr))
    real, m = st.realisation, st.mesh
    S, P = 3, 9
    assert real.dropper_dL0_m.shape == (2 * S * P,)
    assert real.support_dz_m.shape == real.support_dy_m.shape == (2 * (S - 1),)
    for c in m.contact_chains:
        assert (real.node_wear[c] == 0.1).all()
    on_contact = m.elem_kind == CONTACT
    assert np.allclose(real.element_area_ratio[on_contact], 0.9) and (real.element_area_ratio[~on_contact] == 1).all()
    assert st.steady_arm_load_N.shape == (2 * (S - 1),) and np.all(st.steady_arm_load_N != 0)
    assert st.residual_N < 1e-3
    # the stagger errors moved every wire's arm
    arms = m.support_contact_nodes[:, 1:-1].reshape(-1)
    design_y = build_mesh(twin().catenary, 1.0).node_y_m[arms]
    assert np.allclose(st.X_m[arms, 1] - design_y, real.support_dy_m, atol=1e-12)


def test_twin_elasticity_shares_the_force():
    from warpcat.elasticity import static_elasticity
    one, two = static_elasticity(short()), static_elasticity(twin())
    assert 0 < two.midspan_mm_per_N < one.midspan_mm_per_N  # two wires are stiffer
