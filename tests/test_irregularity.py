"""Lines as built ([catenary.irregularity]): each imperfection against an independent check.

- every tolerance zero: bit-identical to the line without the section (statics, arrays, records);
- small dropper-length and steady-arm height errors: the static heights against the linear
  influence calculation (the line's tangent stiffness at the form-found state);
- an imposed profile (a file, a band of harmonics) reproduced by form-finding at the droppers;
- the random draws: truncation, spread, the harmonics' rms against the PSD's integral;
- wear: zero wear is no wear; uniform wear scales mass and EA by (1 - w) and EI by the flat-worn
  round section's ratio (checked against the half disc's closed form); the worn line's rise
  against the linear response to the lost weight;
- seeds: the same seed, the same line and records bit for bit; other seeds, other lines.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse.linalg as spla

import warpcat
from tests.conftest import small_benchmark
from warpcat.errors import InputError, SimulationError
from warpcat.model.irregularity import TRUNCATION_SIGMAS, _harmonics, truncated_normal, worn_bending_ratio
from warpcat.model.mesh import CONTACT
from warpcat.model.statics import BAR_DROPPER, VerticalSprings, all_forces, solve_statics
from warpcat.model.system import build_system
from warpcat.spec.case import case_from_dict
from warpcat.spec.parts import IrregularitySpec

IRR = "catenary.irregularity."


def _case(spans: int = 4, **irregularity):
    over = {"catenary.spans": spans, "evaluation.analysis_spans": [2, 2]}
    over.update({IRR + k: v for k, v in irregularity.items()})
    return small_benchmark(**over)


@pytest.fixture(scope="module")
def design():
    """The design line (no irregularity section) and its statics."""
    case = _case()
    return case, solve_statics(case)


def _linear_heights(st, load_N: np.ndarray, springs: VerticalSprings | None) -> np.ndarray:
    """Contact-wire height change at the droppers [m] of the linear response K du = load at the free DOFs,
    K the tangent stiffness of the form-found state ``st`` (bars, plus the steady-arm springs)."""
    _, K = all_forces(st.X_m, st.bars, springs, tangent=True)
    free = ~st.fixed_static.reshape(-1)
    du = np.zeros(K.shape[0])
    du[free] = spla.spsolve(K[free][:, free].tocsc(), load_N.reshape(-1)[free])
    return du.reshape(-1, 3)[st.mesh.dropper_lower, 2]


def _arm_springs(case, st, dz=None) -> VerticalSprings:
    inner = st.mesh.support_contact_node[1:-1]
    k = case.catenary.supports.steady_arm_stiffness_N_per_m
    rest = st.X_m[inner, 2] + (0.0 if dz is None else dz)
    return VerticalSprings(inner, np.full(len(inner), k), rest)


# ---------------------------------------------------------------------------------------------- zero


def test_every_tolerance_zero_is_bit_identical_to_the_design_line(design):
    case, st = design
    zero = _case(seed=12345, dropper_length_std_m=0.0, support_height_std_m=0.0, stagger_std_m=0.0,
                 wear_fraction=0.0)
    assert zero.catenary.irregularity.is_perfect
    st0 = solve_statics(zero)
    assert st0.realisation is None
    np.testing.assert_array_equal(st0.X_m, st.X_m)
    np.testing.assert_array_equal(st0.external_N, st.external_N)
    a, b = build_system(case), build_system(zero)
    for name, value in vars(a.line).items():
        np.testing.assert_array_equal(getattr(b.line, name), value, err_msg=name)
    ra = warpcat.simulate(case.with_scenario(element_length_m=1.0), device="cpu")
    rb = warpcat.simulate(zero.with_scenario(element_length_m=1.0), device="cpu")
    np.testing.assert_array_equal(ra.contact_force_N, rb.contact_force_N)


# ---------------------------------------------------------------------------------- linear influence


def _dropper_error_heights(case, st, std_m: float):
    """Nonlinear and linear height changes at the droppers [m] for dropper-length errors of ``std_m``.

    Dropper i's unstretched length L0 changed by d at fixed geometry changes its tension by
    dT/dL0 d (dT/dL0 = -EA l / L0^2 for EA/L0 droppers); the nodal load of that change, through the
    form-found tangent stiffness (steady-arm springs included: they are installed at the form-found
    height), gives the linear height change."""
    built = solve_statics(_case(seed=7, dropper_length_std_m=std_m))
    d = built.realisation.dropper_dL0_m
    bars = st.bars
    is_d = np.nonzero(bars.kind == BAR_DROPPER)[0]
    i, j = bars.i[is_d], bars.j[is_d]
    dX = st.X_m[j] - st.X_m[i]
    length = np.linalg.norm(dX, axis=1)
    e = dX / length[:, None]
    dT = -case.catenary.droppers.EA_N * length / bars.L0_m[is_d] ** 2 * d
    load = np.zeros_like(st.X_m)
    np.add.at(load, i, dT[:, None] * e)
    np.add.at(load, j, -dT[:, None] * e)
    linear = _linear_heights(st, load, _arm_springs(case, st))
    return (built.contact_height_at_droppers_m - st.contact_height_at_droppers_m).reshape(-1), linear


def test_small_dropper_length_errors_match_the_linear_influence_calculation(design):
    """The nonlinear solve departs from the linear one by a second-order remainder, so its relative
    size grows in proportion to the errors: measured 0.16 % of the largest height change at 1 mm
    and 0.80 % at 5 mm (at 10 mm three droppers go slack and the response is no longer linear)."""
    case, st = design
    relative = []
    for std in (0.001, 0.005):
        nonlinear, linear = _dropper_error_heights(case, st, std)
        assert np.max(np.abs(nonlinear)) > std  # the errors move the wire by about their own size
        relative.append(np.max(np.abs(nonlinear - linear)) / np.max(np.abs(linear)))
    assert relative[0] < 0.005
    assert 4.0 < relative[1] / relative[0] < 6.0  # the remainder is of second order


def test_steady_arm_height_errors_match_the_linear_influence_calculation(design):
    """A spring arm's rest point raised by dz pulls the wire with k dz at the form-found state
    (measured: 0.03 % of the largest height change at 2 mm)."""
    case, st = design
    built = solve_statics(_case(seed=3, support_height_std_m=0.002))
    dz = built.realisation.support_dz_m
    assert len(dz) == case.catenary.spans - 1 and np.all(dz != 0)
    springs = _arm_springs(case, st)
    load = np.zeros_like(st.X_m)
    load[springs.nodes, 2] = springs.k_N_per_m * dz
    linear = _linear_heights(st, load, springs)
    nonlinear = (built.contact_height_at_droppers_m - st.contact_height_at_droppers_m).reshape(-1)
    assert np.max(np.abs(nonlinear - linear)) < 0.002 * np.max(np.abs(linear))
    # the arms carry what they were displaced by: k (rest - z) with z the wire's new height there
    z = built.X_m[springs.nodes, 2]
    np.testing.assert_allclose(built.steady_arm_load_N, springs.k_N_per_m * (st.X_m[springs.nodes, 2] + dz - z))


def test_stagger_errors_move_the_wire_at_the_arms_laterally(design):
    case, st = design
    built = solve_statics(_case(seed=5, stagger_std_m=0.02))
    inner = st.mesh.support_contact_node[1:-1]
    np.testing.assert_allclose(built.X_m[inner, 1] - st.X_m[inner, 1], built.realisation.support_dy_m, atol=1e-12)
    assert built.residual_N < 1e-3


def test_hinged_arms_take_the_errors_at_their_pins():
    """A hinged arm's pin moved by (dy, dz): the wire at the arm follows the lateral error (the arm
    is nearly horizontal, along its pull-off); vertically the arm's inclination takes up most of
    the height error (the droppers hold the wire), so the wire moves by less than dz."""
    case = warpcat.load_case("wuguang").with_overrides(
        {"catenary.spans": 4, "evaluation.analysis_spans": [2, 2], "scenario.element_length_m": 0.5})
    st = solve_statics(case)
    built = solve_statics(case.with_overrides({IRR + "seed": 2, IRR + "support_height_std_m": 0.005,
                                               IRR + "stagger_std_m": 0.02}))
    real, tips, pins = built.realisation, st.mesh.locator_tip, st.mesh.locator_pin
    np.testing.assert_allclose(built.X_m[pins, 1] - st.X_m[pins, 1], real.support_dy_m, atol=1e-15)
    np.testing.assert_allclose(built.X_m[pins, 2] - st.X_m[pins, 2], real.support_dz_m, atol=1e-15)
    np.testing.assert_allclose(built.X_m[tips, 1] - st.X_m[tips, 1], real.support_dy_m, atol=1e-3)
    assert np.all(np.abs(built.X_m[tips, 2] - st.X_m[tips, 2]) < np.abs(real.support_dz_m).max())
    assert built.residual_N < 1e-3


# ---------------------------------------------------------------------------------------------- profile


def test_a_profile_file_is_reproduced_by_form_finding_at_the_droppers(tmp_path, design):
    case, st = design
    x = np.array([0.0, 40.0, 90.0, 150.0, 220.0])
    dz = np.array([0.0, 0.004, -0.003, 0.006, 0.0])
    path = tmp_path / "profile.csv"
    path.write_text("# measured (made up for the test)\nx_m,dz_m\n" + "".join(f"{a},{b}\n" for a, b in zip(x, dz)))
    built = solve_statics(_case(profile_file=str(path)))
    x_d = st.X_m[st.mesh.dropper_lower, 0]
    target = st.design_height_at_droppers_m.reshape(-1) + np.interp(x_d, x, dz, left=0.0, right=0.0)
    assert np.max(np.abs(built.contact_height_at_droppers_m.reshape(-1) - target)) < 1e-4  # 0.1 mm


def test_a_random_profile_is_reproduced_and_has_the_seeds_phases(design):
    case, st = design
    band = dict(profile_rms_m=0.003, profile_wavelength_min_m=20.0, profile_wavelength_max_m=55.0)
    a = solve_statics(_case(seed=1, **band))
    b = solve_statics(_case(seed=2, **band))
    for built in (a, b):
        target = st.design_height_at_droppers_m.reshape(-1) + built.realisation.profile_dz_at_droppers_m
        assert np.max(np.abs(built.contact_height_at_droppers_m.reshape(-1) - target)) < 1e-4
    assert not np.allclose(a.realisation.profile_dz_at_droppers_m, b.realisation.profile_dz_at_droppers_m)


def test_a_profile_that_would_need_a_dropper_to_push_is_refused():
    """3 mm rms down to 5 m wavelengths bends the 27 kN contact wire by T kappa ~ 100 N/m between
    droppers, more than its weight and the droppers' pull allow: a dropper would have to push."""
    band = dict(profile_rms_m=0.003, profile_wavelength_min_m=5.0, profile_wavelength_max_m=55.0)
    with pytest.raises(SimulationError, match="dropper cannot push.*longer wavelengths"):
        solve_statics(_case(seed=2, **band))


def test_harmonic_amplitudes_carry_the_band_rms_and_the_psd_integral():
    band = IrregularitySpec(profile_rms_m=0.004, profile_wavelength_min_m=3.0, profile_wavelength_max_m=60.0,
                            profile_harmonics=17)
    f, a = _harmonics(band)
    assert math.isclose(math.sqrt(np.sum(a ** 2) / 2), 0.004, rel_tol=1e-12)
    assert math.isclose(f[0], 1 / 60.0) and math.isclose(f[-1], 1 / 3.0)
    # S = A f^-2 is a straight line in log-log (interpolated exactly): integral A (1/f1 - 1/f2)
    A, f1, f2 = 2e-8, 0.01, 0.5
    psd = IrregularitySpec(psd_frequency_per_m=(f1, 0.1, f2), psd_m3=(A / f1 ** 2, A / 0.1 ** 2, A / f2 ** 2),
                           profile_harmonics=4096)
    f, a = _harmonics(psd)
    assert math.isclose(np.sum(a ** 2) / 2, A * (1 / f1 - 1 / f2), rel_tol=1e-3)


def test_truncated_normal_stays_within_three_sigma_with_the_truncated_spread():
    z = truncated_normal(np.random.default_rng(0), 0.005, 200_000)
    assert np.max(np.abs(z)) <= TRUNCATION_SIGMAS * 0.005
    # variance of a standard normal truncated at +-3: 1 - 2*3*phi(3) / (2*Phi(3) - 1)
    phi3 = math.exp(-4.5) / math.sqrt(2 * math.pi)
    expected = 0.005 * math.sqrt(1 - 6 * phi3 / math.erf(3 / math.sqrt(2)))
    assert math.isclose(np.std(z), expected, rel_tol=0.01)


# ---------------------------------------------------------------------------------------------- wear


def test_worn_bending_ratio_is_one_new_and_the_half_disc_at_half_wear():
    assert worn_bending_ratio(0.0) == 1.0
    # a semicircle about its own centroid: (pi/8 - 8/(9 pi)) r^4, over pi r^4 / 4
    assert math.isclose(worn_bending_ratio(0.5), 0.5 - 32 / (9 * math.pi ** 2), rel_tol=1e-12)
    w = np.linspace(0.0, 0.5, 11)
    ratio = worn_bending_ratio(w)
    assert np.all(np.diff(ratio) < 0) and np.all(ratio <= (1 - w) ** 2 + 1e-15)  # falls faster than area^2


def test_zero_wear_equals_no_wear(design):
    case, st = design
    np.testing.assert_array_equal(solve_statics(_case(wear_fraction=0.0)).X_m, st.X_m)


def test_uniform_wear_scales_mass_and_EA_by_the_area_and_EI_by_the_section(design):
    case, st = design
    w = 0.2
    worn = solve_statics(_case(wear_fraction=w))
    mesh = st.mesh
    n_elem = len(mesh.elem_i)
    on_contact = mesh.elem_kind == CONTACT
    k_new, k_worn = st.bars.k_N_per_m[:n_elem], worn.bars.k_N_per_m[:n_elem]
    np.testing.assert_allclose(k_worn[on_contact], (1 - w) * k_new[on_contact], rtol=1e-15)
    np.testing.assert_array_equal(k_worn[~on_contact], k_new[~on_contact])
    rho = case.catenary.contact_wire.mass_per_length_kg_per_m
    lost = w * rho * case.catenary.length_m  # the contact wire's weight lost, end to end
    # the elements follow the sag: their length exceeds the plan length by slope^2/2 ~ 4e-6
    assert math.isclose(st.mass_kg.sum() - worn.mass_kg.sum(), lost, rel_tol=1e-5)
    def EI(system):  # EIw over the triplet's weight (h1 + h2) / 2, the worn wire being longer
        t, X = system.topology, system.statics.X_m
        weight = (np.linalg.norm(X[t.bend_j] - X[t.bend_i], axis=1) + np.linalg.norm(X[t.bend_k] - X[t.bend_j], axis=1))
        return (system.line.bend_EIw / (weight / 2))[np.isin(t.bend_j, mesh.contact_nodes)]

    ratio = EI(build_system(_case(wear_fraction=w))) / EI(build_system(case))
    np.testing.assert_allclose(ratio, worn_bending_ratio(w), rtol=1e-12)


def test_a_worn_wire_rises_as_the_linear_response_to_its_lost_weight(design):
    """1 % wear: the lost weight, through the tangent stiffness, lifts the wire (EA's part is second
    order under constant tension); measured: 0.2 % of the largest rise (0.5 % at 5 % wear)."""
    case, st = design
    w = 0.01
    worn = solve_statics(_case(wear_fraction=w))
    mesh = st.mesh
    rho = np.where(mesh.elem_kind == CONTACT, case.catenary.contact_wire.mass_per_length_kg_per_m, 0.0)
    length = np.linalg.norm(st.X_m[mesh.elem_j] - st.X_m[mesh.elem_i], axis=1)
    lost = w * rho * length / 2 * 9.81
    load = np.zeros_like(st.X_m)
    np.add.at(load[:, 2], mesh.elem_i, lost)
    np.add.at(load[:, 2], mesh.elem_j, lost)
    linear = _linear_heights(st, load, _arm_springs(case, st))
    nonlinear = (worn.contact_height_at_droppers_m - st.contact_height_at_droppers_m).reshape(-1)
    assert np.all(nonlinear > 0)
    assert np.max(np.abs(nonlinear - linear)) < 0.005 * np.max(np.abs(linear))


def test_a_wear_profile_wears_only_where_it_says(tmp_path, design):
    case, st = design
    path = tmp_path / "wear.csv"
    path.write_text("x_m,wear_fraction\n0,0\n100,0\n101,0.25\n140,0.25\n141,0\n")
    worn = solve_statics(_case(wear_file=str(path)))
    wear = worn.realisation.node_wear
    x = st.mesh.node_x_m
    contact = np.isin(np.arange(st.mesh.n_nodes), st.mesh.contact_nodes)
    assert np.all(wear[contact & (x > 101) & (x < 140)] == 0.25)
    assert np.all(wear[(x < 100) | (x > 141) | ~contact] == 0.0)


# ---------------------------------------------------------------------------------------------- seeds


def test_same_seed_same_line_and_records_other_seed_other_line():
    imperfect = dict(dropper_length_std_m=0.005, support_height_std_m=0.003, stagger_std_m=0.01)
    runs = [warpcat.simulate(_case(spans=3, seed=s, **imperfect).with_scenario(element_length_m=1.0), device="cpu")
            for s in (11, 11, 12)]
    np.testing.assert_array_equal(runs[0].contact_force_N, runs[1].contact_force_N)
    assert not np.allclose(runs[0].contact_force_N, runs[2].contact_force_N)
    a, b = (solve_statics(_case(seed=s, **imperfect)) for s in (11, 12))
    assert not np.allclose(a.realisation.dropper_dL0_m, b.realisation.dropper_dL0_m)


def test_one_imperfection_added_leaves_the_others_draws_unchanged():
    a = solve_statics(_case(seed=4, dropper_length_std_m=0.005))
    b = solve_statics(_case(seed=4, dropper_length_std_m=0.005, stagger_std_m=0.01))
    np.testing.assert_array_equal(a.realisation.dropper_dL0_m, b.realisation.dropper_dL0_m)


# ---------------------------------------------------------------------------------------------- input


@pytest.mark.parametrize("keys, field, text", [
    ({"profile_rms_m": 0.003}, "profile_wavelength_min_m", "needs its band"),
    ({"profile_rms_m": 0.003, "profile_wavelength_min_m": 60.0, "profile_wavelength_max_m": 5.0},
     "profile_wavelength_max_m", "must exceed"),
    ({"dropper_length_std_m": 0.2}, "dropper_length_std_m", "<= 0.05"),
    ({"wear_fraction": 0.9}, "wear_fraction", "<= 0.5"),
    ({"seed": -1}, "seed", ">= 0"),
    ({"profile_file": "does-not-exist.csv"}, "profile_file", "does not exist"),
])
def test_bad_irregularity_input_names_the_field(keys, field, text):
    with pytest.raises(InputError) as error:
        _case(**keys)
    assert field in str(error.value) and text in str(error.value)


def test_two_profile_sources_in_one_file_are_refused(small_case):
    raw = dict(small_case.raw)
    raw["catenary"] = dict(raw["catenary"], irregularity={"profile_rms_m": 0.003, "profile_file": "p.csv"})
    with pytest.raises(InputError, match="at most one of catenary.irregularity.profile_file"):
        case_from_dict(raw, "line.toml")


def test_a_support_height_tolerance_needs_an_arm_that_holds_the_wire():
    with pytest.raises(InputError, match="steady_arm_stiffness_N_per_m > 0"):
        _case(support_height_std_m=0.003).with_overrides(
            {"catenary.supports.steady_arm_stiffness_N_per_m": 0.0})


@pytest.mark.parametrize("text, where, what", [
    ("x,dz_m\n0,0\n1,0\n", "header", "exactly x_m, dz_m"),
    ("x_m,dz_m\n0,0\n0,1\n", "line 3, column x_m", "increase strictly"),
    ("x_m,dz_m\n0,0\n1,abc\n", "line 3, column dz_m", "finite number"),
    ("x_m,dz_m\n0,0\n", "rows", "at least 2"),
    ("x_m,dz_m\n0,0\n1,0.9\n", "profile_file", "within +-0.5 m"),
])
def test_bad_profile_files_name_the_file_line_and_column(tmp_path, text, where, what):
    path = tmp_path / "p.csv"
    path.write_text(text)
    with pytest.raises(InputError) as error:
        _case(profile_file=str(path))
    assert where in str(error.value) and what in str(error.value)
