"""Statics: the closed-form cable calculation, the FE equilibrium against it, wire sag."""
import numpy as np
import pytest

import warpcat
from warpcat.model.classical import cable
from warpcat.verification import check_sag


def test_cable_uniform_load_is_the_parabola():
    L, H, w = 55.0, 16000.0, 10.6
    x = np.linspace(0, L, 111)
    z, on_held = cable([0, L], [0, 0], w, H, [], [], x)
    assert np.allclose(z, -w * x * (L - x) / (2 * H), atol=1e-12)
    assert np.allclose(on_held, [w * L / 2, w * L / 2])


def test_cable_point_load_and_inclined_chord():
    L, H, P = 40.0, 20000.0, 300.0
    z, on_held = cable([0, L], [0.0, 0.5], 0.0, H, [10.0], [P], [10.0, 20.0])
    # simple-beam moment under the load: P a b / L; chord height 0.5 * 10/40
    assert z[0] == pytest.approx(0.125 - P * 10 * 30 / L / H, abs=1e-12)
    # vertical loads on the held points balance the point load
    assert on_held.sum() == pytest.approx(P, rel=1e-12)


def test_cable_piecewise_tension_matches_two_subcables():
    # H changes on [10, 30]: integrate V/H exactly -> slope jumps by the tension ratio
    z, _ = cable([0, 40], [0, 0], 5.0, 1000.0, [], [], np.linspace(0, 40, 401), [10.0, 30.0], [-500.0])
    assert np.isfinite(z).all() and abs(z[0]) < 1e-12 and abs(z[-1]) < 1e-12
    # symmetric, and sagging more than with constant tension
    assert np.allclose(z, z[::-1], atol=1e-9)
    assert z[200] < -5.0 * 40 ** 2 / (8 * 1000.0)


def test_benchmark_droppers_match_closed_form_within_1mm():
    case = warpcat.load_case("benchmark-55m")
    st = warpcat.statics(case)
    assert np.max(np.abs(st.dropper_lengths_m - st.classical.dropper_length_m)) < 1e-3
    # the contact wire passes through its design height at every dropper
    assert np.max(np.abs(st.contact_height_at_droppers_m - st.design_height_at_droppers_m)) < 1e-5
    assert st.residual_N < 1e-3
    # the restated benchmark dropper lengths (Bruni et al. 2015), middle span [m]
    restated = [1.017, 0.896, 0.810, 0.758, 0.741, 0.758, 0.810, 0.896, 1.017]
    assert np.allclose(st.dropper_lengths_m[st.mesh.dropper_span == 4], restated, atol=3e-3)


def test_stitched_statics_converges_to_the_design_heights():
    case = warpcat.load_case("wuguang").with_overrides({"catenary.spans": 5, "evaluation.analysis_spans": [2, 3],
                                                        "scenario.element_length_m": 0.5})
    st = warpcat.statics(case)
    assert np.max(np.abs(st.contact_height_at_droppers_m - st.design_height_at_droppers_m)) < 1e-5
    assert np.max(np.abs(st.dropper_lengths_m - st.classical.dropper_length_m)) < 1e-3
    assert (st.dropper_forces_N > 0).all()


def test_wire_sag_against_catenary_formula():
    (c,) = check_sag()
    assert c.passed, c.as_dict()
    assert c.rel_error < 1e-5


def test_statics_are_solved_once_per_line():
    """Variants that differ only in speed (or pantograph) share one solved line; another
    tension is another line."""
    from tests.conftest import small_benchmark
    from warpcat.model.system import build_system

    case = small_benchmark()
    a = build_system(case)
    b = build_system(case.with_overrides({"scenario.speed_kmh": 250.0, "pantograph.static_force_N": 80.0}))
    c = build_system(case.with_overrides({"catenary.contact_wire.tension_N": 20000.0}))
    assert a.statics is b.statics
    assert c.statics is not a.statics
    assert c.statics.tension_N.max() < a.statics.tension_N.max() - 1000.0  # 20 kN instead of 22 kN


def test_line_arrays_are_shared_read_only_by_the_variants_of_a_line():
    """The line part of a system (bars, bending, masses, static loads, topology) is built once per
    line and shared, read-only; it equals a build from a fresh statics object."""
    from tests.conftest import small_benchmark
    from warpcat.model.statics import solve_statics
    from warpcat.model.system import build_system

    case = small_benchmark()
    a = build_system(case)
    b = build_system(case.with_overrides({"scenario.speed_kmh": 250.0}))
    assert a.line.bar_T0 is b.line.bar_T0 and a.topology is b.topology
    assert not a.line.f_static.flags.writeable
    fresh = build_system(case, statics=solve_statics(case))  # another Statics object: rebuilt
    assert fresh.line.bar_T0 is not a.line.bar_T0
    for k in ("bar_dX", "bar_T0", "bend_abc", "f_static", "inv_mass"):
        assert np.array_equal(getattr(fresh.line, k), getattr(a.line, k)), k
