"""Several contact wires under one head: the contact with every wire on the strip, the per-wire
forces and uplifts, and the equivalence of a wire split into two identical halves."""
import numpy as np
import pytest

import warpcat
from tests.conftest import small_benchmark
from warpcat.errors import InputError

#: the small benchmark on a 1 m mesh in float64 (the equalities below hold to rounding)
LINE = {"scenario.precision": "float64", "scenario.element_length_m": 1.0}


def halved_twin(case, spacing_m: float = 0.0):
    """``case`` with its contact wire replaced by two identical wires ``spacing_m`` apart, each with half
    the mass, tension, EA, EI, dropper EA and masses and steady arm, each in contact with half the
    contact stiffness: mechanically the original line when the spacing is 0."""
    cat = case.catenary
    cw, dr, sup = cat.contact_wire, cat.droppers, cat.supports
    return case.with_overrides({
        "catenary.contact_wire.mass_per_length_kg_per_m": cw.mass_per_length_kg_per_m / 2,
        "catenary.contact_wire.tension_N": cw.tension_N / 2, "catenary.contact_wire.EA_N": cw.EA_N / 2,
        "catenary.contact_wire.EI_N_m2": cw.EI_N_m2 / 2, "catenary.droppers.EA_N": dr.EA_N / 2,
        "catenary.droppers.mass_per_length_kg_per_m": dr.mass_per_length_kg_per_m / 2,
        "catenary.droppers.clamp_mass_messenger_kg": dr.clamp_mass_messenger_kg / 2,
        "catenary.droppers.clamp_mass_contact_kg": dr.clamp_mass_contact_kg / 2,
        "catenary.supports.steady_arm_stiffness_N_per_m": sup.steady_arm_stiffness_N_per_m / 2,
        "catenary.supports.steady_arm_mass_kg": sup.steady_arm_mass_kg / 2,
        "scenario.contact_stiffness_N_per_m": case.scenario.contact_stiffness_N_per_m / 2,
        "catenary.twin_contact_wire.spacing_m": spacing_m,
    })


@pytest.fixture(scope="module")
def original():
    return small_benchmark(**LINE)


@pytest.fixture(scope="module")
def original_run(original):
    return warpcat.simulate(original, layout="chain")


@pytest.mark.parametrize("layout", ["variant", "chain", pytest.param("gather", marks=pytest.mark.slow)])
def test_a_wire_split_in_two_identical_halves_gives_the_original_contact_force(original, original_run, layout):
    """Two identical half wires at the same place carry half the original's every force each: the
    head sees the original contact force, to float64 rounding (the statics of the two equal halves
    differ by roundings only)."""
    twin = warpcat.simulate(halved_twin(original), layout=layout)
    a, b = original_run.contact_force_N, twin.contact_force_N
    on = np.isfinite(a)
    assert np.array_equal(on, np.isfinite(b))
    scale = np.abs(a[on]).max()
    assert np.abs(a[on] - b[on]).max() < 1e-9 * scale
    # each half carries half the force, and the parts add up to the total
    parts = twin.contact_force_wire_N[0, 0]
    assert parts.shape[0] == 2
    assert np.abs(parts[0][on[0, 0]] - parts[1][on[0, 0]]).max() < 1e-9 * scale
    assert np.abs(parts.sum(axis=0)[on[0, 0]] - b[0, 0][on[0, 0]]).max() <= 1e-12 * scale
    # the uplift at every support of both wires is the original's
    n = original_run.uplift_m.shape[1]
    assert twin.uplift_m.shape[1] == 2 * n
    for w in range(2):
        rows = twin.uplift_m[0, w * n:(w + 1) * n]
        assert np.nanmax(np.abs(rows - original_run.uplift_m[0])) < 1e-9 * np.nanmax(np.abs(original_run.uplift_m))


def test_a_wire_off_the_contact_strip_carries_no_force(original):
    """Twin wires 0.8 m apart on a staggered line: wire k lies at y = zigzag(x) -+ 0.4 m, beyond the
    strip's half length of 0.6 m near the supports where the zig-zag takes it outwards. It carries
    no force there, and force elsewhere; the head gets the sum."""
    case = halved_twin(original, spacing_m=0.8).with_overrides({"catenary.stagger_m": 0.3})
    res = warpcat.simulate(case, layout="chain")
    st = res.statics[0]
    hx = res.head_x_m[0, 0]
    on = np.isfinite(hx)
    half = case.pantograph.contact_strip_length_m / 2
    for w, chain in enumerate(st.mesh.contact_chains):
        y = np.interp(hx[on], st.X_m[chain, 0], st.X_m[chain, 1])
        force = res.contact_force_wire_N[0, 0, w, on]
        # a sample is the mean over its steps: keep clear of the sample in which the wire leaves the strip
        clear = np.abs(np.abs(y) - half) > 0.01
        assert np.all(force[clear & (np.abs(y) > half)] == 0.0)
        # on the strip it carries force, but not always: this short line loses contact (14 % of the
        # samples at 300 km/h), and a head under two wires may touch one only
        assert np.mean(force[clear & (np.abs(y) < half)] > 0) > 0.5
        assert (np.abs(y) > half).any() and (np.abs(y) < half).any()
    assert np.allclose(res.contact_force_wire_N[0, 0].sum(axis=0)[on], res.contact_force_N[0, 0, on], rtol=0,
                       atol=1e-9)


def test_tables_of_a_twin_run_name_every_wire(original):
    res = warpcat.simulate(halved_twin(original, spacing_m=0.1), layout="chain")
    contact = res.contact()
    assert {"contact_force_wire_0_N", "contact_force_wire_1_N"} <= set(contact.columns)
    np.testing.assert_allclose(contact.contact_force_wire_0_N + contact.contact_force_wire_1_N,
                               contact.contact_force_N, rtol=0, atol=1e-9)
    up = res.uplift()
    n_sup = len(res.support_x_m)
    assert sorted(up.wire.unique()) == [0, 1]
    assert up.groupby("wire").support.nunique().tolist() == [n_sup, n_sup]
    dr = res.droppers()
    assert sorted(dr.wire.unique()) == [0, 1]
    stats = warpcat.evaluate(res)
    worst = max(1e3 * np.nanmax(res.uplift_m[0, :, :]), 0)
    assert 0 < stats.max_uplift_mm.iloc[0] <= worst + 1e-9


def test_a_line_of_one_wire_has_its_force_as_its_one_wire_part(original_run):
    assert original_run.n_contact_wires == 1
    assert np.array_equal(original_run.contact_force_wire_N[:, :, 0], original_run.contact_force_N, equal_nan=True)
    assert "contact_force_wire_0_N" in original_run.contact().columns
    assert (original_run.uplift().wire == 0).all()


def test_the_layouts_that_hold_one_contact_wire_say_so(original):
    from warpcat.engine.block import BlockStepper
    from warpcat.engine.options import LayoutOptions
    from warpcat.model.system import build_system

    twin = build_system(halved_twin(original, spacing_m=0.1))
    reason = BlockStepper.unfit([twin], "cpu", LayoutOptions())
    assert reason is not None and "one contact wire" in reason and "gather" in reason
    with pytest.raises(InputError, match="one contact wire"):
        warpcat.simulate(halved_twin(original, spacing_m=0.1), solver="newmark")
