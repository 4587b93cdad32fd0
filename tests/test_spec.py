"""Tests of the case files and their loader (warpcat.spec.load)."""
from __future__ import annotations

import copy
import importlib.resources
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from warpcat.errors import InputError
from warpcat.spec.case import Case
from warpcat.spec.load import apply_overrides, case_from_dict, load_case, shipped_cases

SHIPPED = ["benchmark-55m", "benchmark-55m-sections", "benchmark-55m-twin", "en50318-2002", "wuguang"]


def shipped_text(name: str) -> str:
    return importlib.resources.files("warpcat").joinpath("cases").joinpath(f"{name}.toml").read_text(encoding="utf-8")


def edited(name: str, *replacements: tuple[str, str]) -> str:
    """The text of a shipped case with each ``(old, new)`` replaced once (``old`` must occur)."""
    text = shipped_text(name)
    for old, new in replacements:
        assert old in text, f"{old!r} not in {name}.toml"
        text = text.replace(old, new, 1)
    return text


def bad_case(tmp_path, text: str) -> InputError:
    """Write ``text`` to a file, load it, and return the InputError (failing if none is raised)."""
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(InputError) as info:
        load_case(str(path))
    error = info.value
    assert str(path) in str(error), "the message must name the file"
    return error


def assert_names(error: InputError, field: str, value: str) -> None:
    """The message names the field path and shows the offending value."""
    message = str(error)
    assert field in message, message
    assert value in message, message


# ---------------------------------------------------------------------------------------------------
# Shipped cases
# ---------------------------------------------------------------------------------------------------


def test_shipped_cases_are_listed():
    assert shipped_cases() == SHIPPED


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_case_loads(name):
    case = load_case(name)
    assert isinstance(case, Case)
    assert case.name == name
    assert case.source == f"<shipped:{name}>"
    assert case.raw["case"]["name"] == name
    assert isinstance(case.reference, dict)
    assert case.scenario.speed_kmh in case.speeds_kmh


def test_names_accept_dash_or_underscore():
    assert load_case("benchmark_55m").name == "benchmark-55m"
    assert load_case("en50318_2002").name == "en50318-2002"


def test_load_by_path(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(shipped_text("wuguang"), encoding="utf-8")
    for arg in (str(path), path):
        case = load_case(arg)
        assert case.source == str(path)
        assert case.catenary.spans == 20


def test_en50318_values():
    case = load_case("en50318-2002")
    cat = case.catenary
    assert cat.type == "simple"
    assert cat.spans == 10
    assert cat.span_lengths_m == (60.0,) * 10
    assert cat.length_m == 600.0
    assert cat.support_x_m[-1] == 600.0
    assert cat.droppers.stiffness_N_per_m == 1.0e5 and cat.droppers.EA_N is None
    assert len(cat.droppers.positions_m) == 9
    assert cat.droppers.clamp_mass_contact_kg == 0.0 == cat.droppers.clamp_mass_messenger_kg
    assert cat.presag.midspan_m == 0.0 and cat.presag.at_droppers_m is None
    assert cat.contact_wire.tension_N == 20000.0
    assert cat.messenger_wire.mass_per_length_kg_per_m == 1.07
    assert cat.supports.messenger_support == "spring"
    assert cat.supports.messenger_support_stiffness_N_per_m == 5.0e4
    assert cat.supports.steady_arm == "spring" and cat.supports.steady_arm_stiffness_N_per_m == 300.0
    assert cat.damping.rayleigh_alpha_per_s == 0.0125 and cat.damping.rayleigh_beta_s == 1.0e-4
    assert cat.stitch_wire is None and cat.locator is None
    pan = case.pantograph
    assert pan.masses_kg == (7.2, 15.0) and pan.stages == 2
    assert pan.friction_N == (0.0, 0.0)
    assert pan.uplift_force_N(300.0) == 120.0
    assert case.speeds_kmh == (250.0, 300.0)
    assert case.scenario.speed_kmh == 250.0
    assert case.scenario.contact_stiffness_N_per_m == 50000.0
    assert case.evaluation.analysis_spans == (5, 6)
    assert case.evaluation.lowpass_hz == 20.0 and case.evaluation.filter_order == 4
    assert case.reference["ranges"]["250"]["mean_N"] == [110.0, 120.0]
    assert case.reference["seed_results"]["300"]["std_N"] == 33.5


def test_benchmark_values():
    case = load_case("benchmark-55m")
    cat = case.catenary
    assert cat.spans == 10 and cat.span_lengths_m == (55.0,) * 10
    assert len(cat.droppers.positions_m) == 9
    assert cat.droppers.positions_m[0] == 4.5 and cat.droppers.positions_m[-1] == 50.5
    assert cat.droppers.EA_N == 200000.0 and cat.droppers.stiffness_N_per_m is None
    assert cat.droppers.clamp_mass_messenger_kg == 0.195
    assert cat.droppers.clamp_mass_contact_kg == 0.165
    assert cat.presag.at_droppers_m[4] == 0.055
    assert cat.supports.messenger_support == "spring"
    assert cat.supports.messenger_support_stiffness_N_per_m == 5.0e5
    assert cat.supports.steady_arm == "spring"
    assert cat.supports.steady_arm_stiffness_N_per_m == 2673.58
    assert cat.contact_wire.tension_N == 22000.0 and cat.contact_wire.EI_N_m2 == 195.0
    pan = case.pantograph
    assert pan.stages == 3
    # static + aerodynamic reproduces the reference formula 0.00097 v^2 + 70
    for v in (275.0, 320.0):
        assert math.isclose(pan.uplift_force_N(v), 0.00097 * v**2 + 70.0)
    assert case.scenario.speed_kmh == 320.0
    assert case.scenario.pantographs == 1
    assert case.scenario.pantograph_spacing_m == 200.0
    assert case.speeds_kmh == (275.0, 320.0)


def test_wuguang_values():
    case = load_case("wuguang")
    cat = case.catenary
    assert cat.type == "stitched"
    assert cat.spans == 20 and cat.span_lengths_m[0] == 48.0
    assert cat.stitch_wire is not None
    assert cat.stitch_wire.length_m == 18.0
    assert cat.stitch_wire.tension_N == 3500.0 and cat.stitch_wire.EA_N == 1.0e7
    assert cat.droppers.positions_m == (5.0, 14.5, 24.0, 33.5, 43.0)
    assert cat.droppers.clamp_mass_contact_kg == 0.15 == cat.droppers.clamp_mass_messenger_kg
    assert cat.stagger_m == 0.25
    assert cat.supports.steady_arm == "hinged"
    assert cat.supports.messenger_support == "fixed"
    assert cat.locator is not None
    assert cat.locator.length_m == 1.25 and cat.locator.mass_per_length_kg_per_m == 1.44
    assert cat.locator.EA_N == 2.0e7
    assert case.pantograph.friction_N == (0.5, 3.5, 3.5)
    assert math.isclose(case.pantograph.uplift_force_N(350.0), 0.00097 * 350.0**2 + 70.0)
    assert case.scenario.pantographs == 2 and case.scenario.pantograph_spacing_m == 200.0
    assert case.scenario.speed_kmh == 350.0
    assert case.evaluation.analysis_spans == (7, 13)
    assert case.reference["catmos"]["rear"]["std_N"] == 40.5
    assert case.reference["measured"]["agreement_tolerance"] == 0.20


def test_criteria_file_is_shipped_but_not_a_case():
    text = shipped_text("criteria")
    assert "max_std_fraction_of_mean" in text
    assert "criteria" not in shipped_cases()


# ---------------------------------------------------------------------------------------------------
# Overrides
# ---------------------------------------------------------------------------------------------------


def test_with_overrides_changes_a_copy():
    case = load_case("benchmark-55m")
    new = case.with_overrides({"catenary.contact_wire.tension_N": 25000.0, "scenario.speed_kmh": 300})
    assert new.catenary.contact_wire.tension_N == 25000.0
    assert new.scenario.speed_kmh == 300.0
    assert case.catenary.contact_wire.tension_N == 22000.0
    assert case.scenario.speed_kmh == 320.0
    assert case.raw["catenary"]["contact_wire"]["tension_N"] == 22000.0
    assert new.raw["catenary"]["contact_wire"]["tension_N"] == 25000.0


def test_overrides_of_lists_and_pantograph():
    case = load_case("en50318-2002")
    new = apply_overrides(
        case,
        {"catenary.droppers.positions_m": (10.0, 30.0, 50.0), "pantograph.static_force_N": 100.0},
    )
    assert new.catenary.droppers.positions_m == (10.0, 30.0, 50.0)
    assert new.pantograph.static_force_N == 100.0


def test_override_is_revalidated(tmp_path):
    case = load_case("benchmark-55m")
    with pytest.raises(InputError) as info:
        case.with_overrides({"catenary.contact_wire.tension_N": -5.0})
    assert info.value.field == "catenary.contact_wire.tension_N"
    assert_names(info.value, "catenary.contact_wire.tension_N", "-5.0")
    assert "<shipped:benchmark-55m>" in str(info.value)


def test_override_unknown_path_lists_allowed_keys():
    case = load_case("benchmark-55m")
    with pytest.raises(InputError) as info:
        case.with_overrides({"catenary.contact_wire.tension_kN": 22.0})
    assert info.value.field == "catenary.contact_wire.tension_kN"
    assert "tension_N" in info.value.allowed and "EA_N" in info.value.allowed
    with pytest.raises(InputError) as info:
        case.with_overrides({"scenario.nonsense": 1})
    assert "speed_kmh" in info.value.allowed
    with pytest.raises(InputError) as info:
        case.with_overrides({"catenary.spans.x": 1})
    assert info.value.field == "catenary.spans.x"


def test_override_creates_known_optional_keys(tmp_path):
    text = edited("en50318-2002", ("[scenario]", "[scenario_removed]"))
    # drop the whole [scenario] section from a copy of the file
    head, tail = text.split("[scenario_removed]")
    tail = tail[tail.index("[evaluation]"):]
    path = tmp_path / "noscenario.toml"
    path.write_text(head + tail, encoding="utf-8")
    case = load_case(path)
    assert "scenario" not in case.raw
    assert case.scenario.speed_kmh == 250.0  # the first of case.speeds_kmh
    new = case.with_overrides({"scenario.pantographs": 2, "pantograph.aero_b_N_per_kmh": 0.1})
    assert new.scenario.pantographs == 2
    assert new.pantograph.aero_b_N_per_kmh == 0.1
    assert "scenario" not in case.raw


def test_override_replaces_an_exclusive_alternative():
    case = load_case("benchmark-55m")
    new = case.with_overrides({"catenary.droppers.stiffness_N_per_m": 1.0e5, "catenary.presag.midspan_m": 0.03})
    assert new.catenary.droppers.stiffness_N_per_m == 1.0e5 and new.catenary.droppers.EA_N is None
    assert new.catenary.presag.midspan_m == 0.03 and new.catenary.presag.at_droppers_m is None
    wuguang = load_case("wuguang").with_overrides({"catenary.droppers.clamp_mass_contact_kg": 0.3})
    assert wuguang.catenary.droppers.clamp_mass_contact_kg == 0.3
    assert wuguang.catenary.droppers.clamp_mass_messenger_kg == 0.15


def test_override_none_removes_a_key():
    case = load_case("wuguang")
    new = case.with_overrides({"catenary.type": "simple", "catenary.stitch_wire": None})
    assert new.catenary.type == "simple" and new.catenary.stitch_wire is None


def test_override_inside_reference_is_free():
    case = load_case("wuguang")
    new = case.with_overrides({"reference.mine.value": 3})
    assert new.reference["mine"]["value"] == 3


# ---------------------------------------------------------------------------------------------------
# Bad input: one test per class, each checks file, field path and value in the message
# ---------------------------------------------------------------------------------------------------


def test_unknown_field_with_unit_hint(tmp_path):
    error = bad_case(tmp_path, edited("en50318-2002", ("tension_N = 20000.0", "tension_kN = 20.0")))
    assert_names(error, "catenary.contact_wire.tension_kN", "20.0")
    assert "did you mean 'tension_N'" in str(error)
    assert "unit suffix" in str(error)
    assert "EA_N" in str(error)  # lists the allowed keys


def test_unknown_field_without_unit(tmp_path):
    error = bad_case(tmp_path, edited("benchmark-55m", ("[catenary.damping]", "[catenary.damping]\nzeta = 0.1")))
    assert_names(error, "catenary.damping.zeta", "0.1")
    assert "rayleigh_alpha_per_s" in str(error)


def test_unknown_section(tmp_path):
    error = bad_case(tmp_path, shipped_text("benchmark-55m") + "\n[extra]\nx = 1\n")
    assert_names(error, "extra", "{'x': 1}")
    assert "catenary" in error.allowed


def test_wrong_type(tmp_path):
    error = bad_case(tmp_path, edited("en50318-2002", ("tension_N = 20000.0", 'tension_N = "20000"')))
    assert_names(error, "catenary.contact_wire.tension_N", "'20000'")
    assert "expected a number" in str(error)


def test_bool_is_not_a_number(tmp_path):
    error = bad_case(tmp_path, edited("en50318-2002", ("encumbrance_m = 1.2", "encumbrance_m = true")))
    assert_names(error, "catenary.encumbrance_m", "True")


def test_float_where_integer_needed(tmp_path):
    error = bad_case(tmp_path, edited("en50318-2002", ("spans = 10", "spans = 10.0")))
    assert_names(error, "catenary.spans", "10.0")
    assert "integer" in str(error)


def test_missing_required_field(tmp_path):
    text = edited("en50318-2002", ("EA_N = 1.44e7", "# EA_N removed"))
    error = bad_case(tmp_path, text)
    assert_names(error, "catenary.contact_wire.EA_N", "<missing>")
    assert "required" in str(error)


def test_missing_required_section(tmp_path):
    text = edited("en50318-2002", ("[evaluation]", "[reference.evaluation]"))
    error = bad_case(tmp_path, text)
    assert_names(error, "evaluation", "<missing>")
    assert "required" in str(error)


def test_negative_mass(tmp_path):
    error = bad_case(
        tmp_path, edited("en50318-2002", ("mass_per_length_kg_per_m = 1.35", "mass_per_length_kg_per_m = -1.35"))
    )
    assert_names(error, "catenary.contact_wire.mass_per_length_kg_per_m", "-1.35")
    assert "> 0" in str(error)


def test_negative_tension(tmp_path):
    error = bad_case(tmp_path, edited("benchmark-55m", ("tension_N = 16000.0", "tension_N = -16000.0")))
    assert_names(error, "catenary.messenger_wire.tension_N", "-16000.0")
    assert "> 0" in str(error)


def test_negative_pantograph_mass(tmp_path):
    error = bad_case(tmp_path, edited("wuguang", ("masses_kg = [7.12, 6.0, 5.8]", "masses_kg = [7.12, -6.0, 5.8]")))
    assert_names(error, "pantograph.masses_kg[1]", "-6.0")


@pytest.mark.parametrize("length", ["0.0", "-60.0"])
def test_zero_or_negative_length(tmp_path, length):
    error = bad_case(tmp_path, edited("en50318-2002", ("span_length_m = 60.0", f"span_length_m = {length}")))
    assert_names(error, "catenary.span_length_m", length)
    assert "> 0" in str(error)


def test_span_length_list_of_wrong_size(tmp_path):
    error = bad_case(tmp_path, edited("en50318-2002", ("span_length_m = 60.0", "span_length_m = [60.0, 60.0]")))
    assert_names(error, "catenary.span_length_m", "[60.0, 60.0]")
    assert "one length per span" in str(error)


def test_dropper_outside_its_span(tmp_path):
    error = bad_case(tmp_path, edited("en50318-2002", ("49.5, 55.0]", "49.5, 65.0]")))
    assert_names(error, "catenary.droppers.positions_m[8]", "65.0")
    assert "0 < x < 60" in str(error)


def test_dropper_positions_not_increasing(tmp_path):
    error = bad_case(tmp_path, edited("en50318-2002", ("[5.0, 10.5, 17.0", "[5.0, 17.0, 10.5")))
    assert_names(error, "catenary.droppers.positions_m[2]", "10.5")
    assert "strictly increasing" in str(error)


def test_dropper_stiffness_both_given(tmp_path):
    text = edited("en50318-2002", ("stiffness_N_per_m = 1.0e5", "stiffness_N_per_m = 1.0e5\nEA_N = 2e5"))
    error = bad_case(tmp_path, text)
    assert_names(error, "catenary.droppers.EA_N", "200000.0")
    assert "exactly one" in str(error)


def test_presag_count_must_match_droppers(tmp_path):
    error = bad_case(tmp_path, edited("benchmark-55m", ("0.024, 0.0]", "0.0]")))
    assert_names(error, "catenary.presag.at_droppers_m", "0.0]")
    assert "one value per dropper" in str(error)


def test_stitched_without_stitch_wire(tmp_path):
    error = bad_case(tmp_path, edited("en50318-2002", ('type = "simple"', 'type = "stitched"')))
    assert_names(error, "catenary.stitch_wire", "<missing>")
    assert "stitched" in str(error)


def test_stitch_wire_on_a_simple_catenary(tmp_path):
    error = bad_case(tmp_path, edited("wuguang", ('type = "stitched"', 'type = "simple"')))
    assert_names(error, "catenary.stitch_wire", "[catenary.stitch_wire]")
    assert "simple" in str(error)


def test_stitch_wire_must_reach_droppers(tmp_path):
    error = bad_case(tmp_path, edited("wuguang", ("length_m = 18.0", "length_m = 8.0")))
    assert_names(error, "catenary.stitch_wire.length_m", "8.0")
    assert "each side of the support" in str(error)


def test_hinged_locator_with_zero_stagger(tmp_path):
    error = bad_case(tmp_path, edited("wuguang", ("stagger_m = 0.25", "stagger_m = 0.0")))
    assert_names(error, "catenary.stagger_m", "0.0")
    assert "hinged" in str(error)


def test_hinged_without_locator(tmp_path):
    error = bad_case(tmp_path, edited("en50318-2002", ('steady_arm = "spring"', 'steady_arm = "hinged"')))
    # the spring steady-arm keys are refused first, or the locator is reported missing
    assert "catenary.locator" in str(error) or "steady_arm_" in str(error)


def test_speed_above_wave_speed(tmp_path):
    # contact wire 20 kN, 1.35 kg/m: 3.6 sqrt(T/rho) = 438.2 km/h
    error = bad_case(tmp_path, edited("en50318-2002", ("speed_kmh = 250.0", "speed_kmh = 450.0")))
    assert_names(error, "scenario.speed_kmh", "450.0")
    assert "438.2" in str(error)


def test_reference_speed_above_wave_speed_is_refused_where_it_is_run(tmp_path, monkeypatch):
    """A reference speed (case.speeds_kmh) above the wave speed does not stop a run at another speed; the
    commands that run every reference speed (validate, --sensitivity) refuse it before they start."""
    import warpcat.validate
    from warpcat.sensitivity import sensitivity

    path = tmp_path / "fast.toml"
    path.write_text(edited("en50318-2002", ("speeds_kmh = [250.0, 300.0]", "speeds_kmh = [250.0, 440.0]")))
    case = load_case(str(path))  # runs at scenario.speed_kmh = 250 km/h
    assert case.scenario.speed_kmh == 250.0 and case.speeds_kmh == (250.0, 440.0)
    monkeypatch.setattr(warpcat.validate, "_simulate", lambda *a, **k: pytest.fail("simulated"))
    for run_all in (lambda: warpcat.validate.validate(case), lambda: sensitivity(case)):
        with pytest.raises(InputError) as info:
            run_all()
        assert_names(info.value, "case.speeds_kmh[1]", "440.0")
        assert "wave speed" in str(info.value) and str(path) in str(info.value)


def test_a_run_is_never_refused_because_of_another_listed_speed():
    # contact wire 9400 N, 1.35 kg/m: wave speed 3.6 sqrt(9400 / 1.35) = 300.4 km/h, between 275 and 320
    case = load_case("benchmark-55m").with_overrides({"catenary.contact_wire.tension_N": 9400.0,
                                                      "scenario.speed_kmh": 275.0})
    assert case.speeds_kmh == (275.0, 320.0) and case.scenario.speed_kmh == 275.0
    with pytest.raises(InputError) as info:
        case.with_overrides({"scenario.speed_kmh": 320.0})
    assert_names(info.value, "scenario.speed_kmh", "320.0")
    assert "300.4" in str(info.value)


def test_default_run_speed_above_wave_speed_names_the_list_entry(tmp_path):
    text = edited("en50318-2002", ("speeds_kmh = [250.0, 300.0]", "speeds_kmh = [440.0, 250.0]"),
                  ("speed_kmh = 250.0", "# speed_kmh = 250.0"))
    error = bad_case(tmp_path, text)
    assert_names(error, "case.speeds_kmh[0]", "440.0")
    assert "scenario.speed_kmh is not given" in str(error)


@pytest.mark.parametrize("spans", ["[6, 5]", "[5, 11]", "[0, 2]", "[5]"])
def test_bad_analysis_spans(tmp_path, spans):
    error = bad_case(tmp_path, edited("en50318-2002", ("analysis_spans = [5, 6]", f"analysis_spans = {spans}")))
    assert "evaluation.analysis_spans" in str(error)
    shown = spans.split(",")[0].strip("[]") if spans == "[0, 2]" else spans
    assert shown in str(error), str(error)


def test_nan(tmp_path):
    error = bad_case(tmp_path, edited("en50318-2002", ("tension_N = 20000.0", "tension_N = nan")))
    assert_names(error, "catenary.contact_wire.tension_N", "nan")
    assert "finite" in str(error)


def test_infinity(tmp_path):
    error = bad_case(tmp_path, edited("benchmark-55m", ("lowpass_hz = 20.0", "lowpass_hz = inf")))
    assert_names(error, "evaluation.lowpass_hz", "inf")


def test_unparseable_toml(tmp_path):
    error = bad_case(tmp_path, edited("en50318-2002", ("tension_N = 20000.0", "tension_N = 20000 N")))
    assert_names(error, "line ", "tension_N = 20000 N")
    assert "column" in str(error) and "not valid TOML" in str(error)


def test_unknown_case_name():
    with pytest.raises(InputError) as info:
        load_case("en50318-2099")
    message = str(info.value)
    assert "en50318-2099" in message
    for name in SHIPPED:
        assert name in message


def test_missing_file(tmp_path):
    path = tmp_path / "nope.toml"
    with pytest.raises(InputError) as info:
        load_case(str(path))
    assert str(path) in str(info.value)


def test_reference_must_be_a_table(tmp_path):
    error = bad_case(tmp_path, "reference = 3\n" + shipped_text("benchmark-55m"))
    assert_names(error, "reference", "3")


def test_case_from_dict_names_the_source():
    raw = copy.deepcopy(load_case("benchmark-55m").raw)
    raw["pantograph"]["static_force_N"] = 0.0
    with pytest.raises(InputError) as info:
        case_from_dict(raw, "my-source.toml")
    assert_names(info.value, "pantograph.static_force_N", "0.0")
    assert str(info.value).startswith("my-source.toml: ")


# ---------------------------------------------------------------------------------------------------
# Property: whatever a numeric leaf becomes, the loader gives a Case or an InputError, nothing else
# ---------------------------------------------------------------------------------------------------


def numeric_leaves(node, path=()):
    """Paths (tuples of keys/indices) of every int/float leaf of a parsed TOML dict."""
    if isinstance(node, dict):
        items = node.items()
    elif isinstance(node, list):
        items = enumerate(node)
    else:
        if isinstance(node, (int, float)) and not isinstance(node, bool):
            yield path
        return
    for key, child in items:
        yield from numeric_leaves(child, path + (key,))


def set_leaf(node, path, value):
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value


RAW = {name: load_case(name).raw for name in SHIPPED}
LEAVES = {name: list(numeric_leaves(RAW[name])) for name in SHIPPED}

bad_values = st.one_of(
    st.sampled_from([0, 0.0, -1.0, -1, 1e300, -1e300, 10**400, float("nan"), float("inf"), -float("inf"), 1e-300]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**20), max_value=10**20),
    st.text(max_size=6),
    st.booleans(),
    st.lists(st.floats(-100, 100), max_size=3),
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_mutated_cases_raise_only_input_error(data):
    name = data.draw(st.sampled_from(SHIPPED))
    raw = copy.deepcopy(RAW[name])
    n = data.draw(st.integers(min_value=1, max_value=3))
    for _ in range(n):
        path = data.draw(st.sampled_from(LEAVES[name]))
        set_leaf(raw, path, data.draw(bad_values))
    try:
        case = case_from_dict(raw, f"<mutated:{name}>")
    except InputError as error:
        assert str(error).startswith(f"<mutated:{name}>: ")
    else:
        assert isinstance(case, Case)
