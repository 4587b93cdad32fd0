"""``warpcat validate``: comparison rows, sensitivity to uncertain data, convergence of the statistics.

The fast tests use shortened lines (3-4 spans, 0.5 m mesh); the full comparisons of the issue are
the ``slow`` tests at the end (CI runs them as a separate step, see .ci/run).
"""
import json

import numpy as np
import pytest

import warpcat
from tests.conftest import small_benchmark
from warpcat.cli import main
from warpcat.convergence import changes, mesh_convergence, time_step_convergence
from warpcat.sensitivity import sensitivity, tagged_parameters
from warpcat.validate import STATS, validate_en50318, validate_wuguang


def short_en50318():
    return warpcat.load_case("en50318-2002").with_overrides(
        {"catenary.spans": 4, "evaluation.analysis_spans": [2, 3], "scenario.element_length_m": 0.5})


# --- tagged parameters ------------------------------------------------------------------------


def test_uncertain_parameters_of_en50318_are_the_tagged_s_and_a_values():
    params = {p.path: p for p in tagged_parameters("<shipped:en50318-2002>")}
    varied = sorted(p.path for p in params.values() if p.varied)
    assert varied == sorted([
        "catenary.contact_wire.EA_N", "catenary.contact_wire.EI_N_m2", "catenary.messenger_wire.EA_N",
        "catenary.messenger_wire.EI_N_m2", "catenary.droppers.stiffness_N_per_m",
        "catenary.supports.messenger_support_stiffness_N_per_m", "catenary.supports.steady_arm_stiffness_N_per_m",
        "catenary.supports.steady_arm_mass_kg", "catenary.damping.rayleigh_alpha_per_s",
        "catenary.damping.rayleigh_beta_s", "pantograph.masses_kg[0]", "pantograph.masses_kg[1]",
        "pantograph.stiffness_N_per_m[0]", "pantograph.stiffness_N_per_m[1]",
        "pantograph.damping_N_s_per_m[0]", "pantograph.damping_N_s_per_m[1]"])
    # read (R) and widely restated (M) values are never varied; zero values cannot be scaled
    assert not params["catenary.contact_wire.tension_N"].varied      # M
    assert not params["scenario.contact_stiffness_N_per_m"].varied   # R
    assert params["catenary.stagger_m"].reason == "zero"
    assert params["pantograph.masses_kg[0]"].value == 7.2


# --- sensitivity --------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def small_sensitivity():
    only = ["catenary.supports.steady_arm_stiffness_N_per_m", "pantograph.masses_kg[0]"]
    return sensitivity(short_en50318(), only=only, speeds_kmh=[250.0])


def test_sensitivity_runs_each_parameter_down_and_up(small_sensitivity):
    base, effects, _ = small_sensitivity
    assert list(base) == [250.0]
    assert [(e.path, e.factor) for e in effects] == [
        ("catenary.supports.steady_arm_stiffness_N_per_m", 0.8), ("catenary.supports.steady_arm_stiffness_N_per_m", 1.2),
        ("pantograph.masses_kg[0]", 0.8), ("pantograph.masses_kg[0]", 1.2)]
    assert all(e.status == "ok" for e in effects)
    for e in effects:
        for label, change in e.changes.items():
            assert change == pytest.approx(e.values[label] - base[250.0][label])


def test_sensitivity_base_equals_a_plain_run_of_the_case(small_sensitivity):
    base, _, _ = small_sensitivity
    stats = warpcat.evaluate(warpcat.simulate(short_en50318(), 250.0)).iloc[0]
    for _, col, _, label in STATS:  # the varied values leave the batch's time step unchanged here
        assert base[250.0][label] == pytest.approx(float(stats[col]), abs=1e-6)


def test_heavier_head_raises_the_force_scatter(small_sensitivity):
    # physics: a heavier pantograph head follows the wire's irregularity with larger inertial forces
    _, effects, _ = small_sensitivity
    head = {e.factor: e for e in effects if e.path == "pantograph.masses_kg[0]"}
    assert head[0.8].changes["standard deviation"] < 0 < head[1.2].changes["standard deviation"]
    # the mean force is set by the static and aerodynamic uplift, not by the head mass
    assert abs(head[1.2].changes["mean contact force"]) < 0.01 * 116


def test_cli_sensitivity_rejects_a_bad_relative_change(capsys):
    assert main(["validate", "en50318-2002", "--sensitivity", "--rel-change", "1.5"]) == 2
    assert "--rel-change" in capsys.readouterr().err


# --- convergence ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def mesh_levels():
    return mesh_convergence(small_benchmark(), 300.0)


def test_statistics_converge_with_the_mesh(mesh_levels):
    """Halving the element length 0.5 -> 0.25 -> 0.125 m: the second change is several times
    smaller than the first (second-order elements and scheme) and small in absolute terms."""
    d1, d2 = changes(mesh_levels)
    for label, rel in (("mean contact force", 0.002), ("standard deviation", 0.01),
                       ("statistical maximum Fm+3s", 0.005), ("uplift at steady arm", 0.01)):
        fine = mesh_levels[-1].values[label]
        assert abs(d2[label]) < abs(d1[label]) or abs(d2[label]) < 1e-3 * abs(fine), label
        assert abs(d2[label]) <= rel * abs(fine), (label, d2[label], fine)
    assert [lv.nodes for lv in mesh_levels] == sorted(lv.nodes for lv in mesh_levels)


def test_statistics_do_not_depend_on_the_time_step():
    levels = time_step_convergence(small_benchmark(), 300.0, levels=(0.8, 0.4))
    assert levels[1].dt_s < 0.6 * levels[0].dt_s
    (d,) = changes(levels)
    for label in ("mean contact force", "standard deviation", "actual maximum", "uplift at steady arm"):
        assert abs(d[label]) <= 1e-3 * abs(levels[0].values[label]) + 1e-3, (label, d[label])


# --- comparison rows -------------------------------------------------------------------------------


def test_en50318_rows_compare_every_statistic_with_its_range():
    case = short_en50318().with_overrides({"case.speeds_kmh": [300.0]})
    rows = validate_en50318(case)
    assert [r.statistic for r in rows] == [label for _, _, _, label in STATS]
    for r in rows:
        lo, hi = r.reference
        assert r.passed == bool(lo - 1e-9 <= r.value <= hi + 1e-9)
        assert (r.note == "") == r.passed   # a miss says by how much
        assert r.paper is not None


def test_wuguang_rows_apply_clause_10_1():
    case = warpcat.load_case("wuguang").with_overrides(
        {"catenary.spans": 4, "evaluation.analysis_spans": [2, 3], "scenario.element_length_m": 0.5})
    rows = validate_wuguang(case)
    clause = [r for r in rows if r.kind == "clause 10.1"]
    assert {r.pantograph for r in clause} == {"front", "rear"}
    assert {r.statistic for r in clause} == {"standard deviation", "uplift at steady arm"}
    for r in clause:
        assert r.passed == (abs(r.value - r.reference) <= 0.2 * r.reference)
    assert any(r.kind == "measured" for r in rows)


def test_validate_rejects_an_unknown_case(capsys):
    assert main(["validate", "no-such-case"]) == 2


# --- the full comparisons (slow) ------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("name", ["en50318-2002", "benchmark-55m", "wuguang"])
def test_full_validate(name, tmp_path, capsys):
    out = tmp_path / f"{name}.json"
    code = main(["validate", name, "--json", str(out)])
    rows = json.loads(out.read_text())
    checked = [r for r in rows if r["passed"] is not None]
    assert code == (0 if all(r["passed"] for r in checked) else 1)
    assert all(np.isfinite(r["value"]) for r in rows)
    print(capsys.readouterr().out)
