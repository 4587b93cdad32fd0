"""``warpcat validate``: comparison rows, sensitivity to uncertain data, convergence of the statistics.

The fast tests use shortened lines (3-4 spans, 0.5 m mesh); the full comparisons of the issue are
the ``slow`` tests at the end (CI runs them as a separate step, see .ci/run): each shipped case is
validated once, its statistics are compared with tests/golden/validations.json, and its EN 50318
verdicts are asserted one by one (the known misses as strict expected failures).
"""
import json
from pathlib import Path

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
        ("catenary.supports.steady_arm_stiffness_N_per_m", 0.8),
        ("catenary.supports.steady_arm_stiffness_N_per_m", 1.2),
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
#
# One `warpcat validate CASE --json FILE` per case for the whole module (about 2 minutes for the
# three on 2 cores), shared by every slow test below.

CASES = ["en50318-2002", "benchmark-55m", "wuguang"]
GOLDEN_PATH = Path(__file__).resolve().parent / "golden" / "validations.json"
GOLDEN = json.loads(GOLDEN_PATH.read_text())
#: the pinned statistics (evaluate() columns) and their rows' labels
PINNED = {col: label for _, col, _, label in STATS if col != "loss_of_contact_percent"}
#: golden tolerances, absolute: see test_statistics_equal_the_golden_file
GOLDEN_TOL = {col: (0.002 if col == "max_uplift_mm" else 0.02) for col in PINNED}


@pytest.fixture(scope="module")
def validated(tmp_path_factory):
    """name -> (exit code, rows of ``warpcat validate name --json FILE``), each case run once."""
    done = {}

    def run(name):
        if name not in done:
            out = tmp_path_factory.mktemp("validate") / f"{name}.json"
            code = main(["validate", name, "--json", str(out)])
            done[name] = (code, json.loads(out.read_text()))
        return done[name]

    return run


def _statistic(rows, speed, pantograph, label):
    (row,) = [r for r in rows if r["speed_kmh"] == speed and r["pantograph"] == pantograph
              and r["statistic"] == label and r["kind"] != "measured"]
    return row


@pytest.mark.slow
@pytest.mark.parametrize("name", CASES)
def test_full_validate(name, validated):
    code, rows = validated(name)
    checked = [r for r in rows if r["passed"] is not None]
    assert code == (0 if all(r["passed"] for r in checked) else 1)
    assert all(np.isfinite(r["value"]) for r in rows)


@pytest.mark.slow
@pytest.mark.parametrize("name", CASES)
def test_golden_file_covers_every_speed_and_pantograph(name, validated):
    """The golden file pins exactly the speeds and pantographs that ``validate`` reports, and was
    made from the case's own precision and mesh."""
    _, rows = validated(name)
    got = {(f"{r['speed_kmh']:g}", r["pantograph"]) for r in rows}
    golden = GOLDEN["cases"][name]
    assert got == {(s, p) for s, pantos in golden["statistics"].items() for p in pantos}
    case = warpcat.load_case(name)
    assert (golden["precision"], golden["element_length_m"]) == (case.scenario.precision,
                                                                  case.scenario.element_length_m)


def _golden_params():
    return [pytest.param(name, speed, panto, col, id=f"{name}-{speed}-{panto}-{col}")
            for name, case in GOLDEN["cases"].items()
            for speed, pantos in case["statistics"].items()
            for panto in pantos for col in PINNED]


@pytest.mark.slow
@pytest.mark.parametrize("name,speed,pantograph,col", _golden_params())
def test_statistics_equal_the_golden_file(name, speed, pantograph, col, validated):
    """Each statistic of the shipped validations (Fm, sigma, Fm+-3sigma, actual max and min, uplift at
    the supports; per case, speed and pantograph) against tests/golden/validations.json.

    Tolerance: 0.02 N for the forces, 0.002 mm for the uplift, absolute. On one machine the runs
    are reproducible bit for bit (the layouts agree bit for bit, threads run whole variants), so
    the tolerance is there for another CPU (CI), whose compiler and instruction set may round the
    float32 sums differently. What float32 rounding can do was measured with
    tests/golden/measure_rounding.py (each case shortened to 4 spans, 6 for wuguang, own mesh and
    speeds; float32 against float64): at most 1.4e-3 N (actual minimum; 7.3e-4 N actual maximum,
    1.8e-4 N Fm-3sigma, 5.6e-5 N sigma, 2.5e-5 N Fm) and 7.2e-5 mm (uplift). Two float32 runs that
    round differently are then at most twice that apart, 2.8e-3 N and 1.4e-4 mm. On the full lines
    the outputs of an earlier kernel (docs/results/*.json, commit 2b055a6) differ from the golden
    values by at most 1.1e-3 N and 4.5e-5 mm. The tolerances are 7x and 14x those bounds: 0.02 N is
    0.006-0.2 % of the pinned forces (10.6-357 N; Fm-3sigma of benchmark-55m at 320 km/h is -28 N),
    0.002 mm is 0.002-0.005 % of the uplifts (40-94 mm). A change of the physics shows up well
    above them: each 20 % change of an uncertain parameter in
    docs/results/en50318-2002_sensitivity.txt moves some statistic by 0.1 N or more (5x the force
    tolerance), most by far more.

    A failure means the physics or the evaluation changed: fix the cause, or, if the change is
    intended, regenerate the file (tests/golden/make_golden.py) and justify it in the commit."""
    _, rows = validated(name)
    value = _statistic(rows, float(speed), pantograph, PINNED[col])["value"]
    golden = GOLDEN["cases"][name]["statistics"][speed][pantograph][col]
    assert abs(value - golden) <= GOLDEN_TOL[col], (
        f"{name} {speed} km/h {pantograph} {col}: {value!r}, golden {golden!r}, "
        f"difference {value - golden:+.4g} > {GOLDEN_TOL[col]}")


# EN 50318:2002's acceptance ranges (seed paper Table 1, warpcat/cases/en50318-2002.toml): the rows
# that miss today. The case file states the likely cause in general terms: the model data of Annex A
# could not be read in the standard and are reconstructed (tags S, S/M, A per value; the steady-arm
# stiffness "doubtful"); nothing is tuned to land inside a range. Fm+-3sigma follow from Fm and sigma.
_EN50318_CAUSE = ("Annex A model data reconstructed, not read (case file); the largest lever on sigma is the "
                  "head mass, S/M: -1.9 N at 0.8x (docs/results/en50318-2002_sensitivity.txt)")
EN50318_MISSES = {
    ("250", "std_N"): f"standard deviation at 250 km/h: 32.9 N, 1.9 N above the range [26, 31] N; {_EN50318_CAUSE}",
    ("250", "stat_max_N"): "statistical maximum Fm+3s at 250 km/h: 217.3 N, 7.3 N above the range [190, 210] N; "
                           f"follows from sigma 1.9 N above its range (Fm 118.6 N is inside); {_EN50318_CAUSE}",
    ("250", "stat_min_N"): "statistical minimum Fm-3s at 250 km/h: 19.87 N, 0.13 N below the range [20, 40] N; "
                           f"follows from sigma 1.9 N above its range; {_EN50318_CAUSE}",
}


def _en50318_params():
    case = warpcat.load_case("en50318-2002")
    out = []
    for speed in case.speeds_kmh:
        for key, col, unit, label in STATS:
            lo, hi = case.reference["ranges"][f"{speed:g}"][key]
            marks = [pytest.mark.slow]
            if (f"{speed:g}", col) in EN50318_MISSES:
                marks.append(pytest.mark.xfail(strict=True, reason=EN50318_MISSES[(f"{speed:g}", col)]))
            out.append(pytest.param(speed, label, lo, hi, marks=marks, id=f"{speed:g}-{col}"))
    return out


@pytest.mark.parametrize("speed,label,lo,hi", _en50318_params())
def test_en50318_statistic_lies_in_its_range(speed, label, lo, hi, validated):
    """Each statistic of en50318-2002 inside its EN 50318:2002 acceptance range, at 250 and 300 km/h;
    the known misses are strict expected failures: one that comes inside its range is reported."""
    _, rows = validated("en50318-2002")
    row = _statistic(rows, speed, "single", label)
    assert row["reference"] == [lo, hi]
    assert row["passed"] == (lo - 1e-9 <= row["value"] <= hi + 1e-9)
    assert lo <= row["value"] <= hi, (label, speed, row["value"], (lo, hi), row["note"])


# EN 50318 clause 10.1 for wuguang (standard deviation and uplift within +-20 % of CATMOS, seed
# paper Table 4). No cause is stated in the case file or the docs; the seed paper's own uplifts
# (74.9 and 71.1 mm) miss CATMOS's (28 and 46 mm) too, by +167 % and +55 %.
WUGUANG_MISSES = {
    ("front", "std_N"): "clause 10.1, front pantograph standard deviation: 22.9 N, -29.9 % vs CATMOS 32.7 N "
                        "(allowed +-20 %: [26.2, 39.2] N); the seed paper has 26.9 N",
    ("front", "max_uplift_mm"): "clause 10.1, front pantograph uplift at the steady arm: 86.3 mm, +208 % vs CATMOS "
                                "28 mm (allowed [22.4, 33.6] mm); the seed paper has 74.9 mm (+167 %)",
    ("rear", "max_uplift_mm"): "clause 10.1, rear pantograph uplift at the steady arm: 94.5 mm, +105 % vs CATMOS "
                               "46 mm (allowed [36.8, 55.2] mm); the seed paper has 71.1 mm (+55 %)",
}


def _wuguang_params():
    out = []
    for panto in ("front", "rear"):
        for col in ("std_N", "max_uplift_mm"):
            marks = [pytest.mark.slow]
            if (panto, col) in WUGUANG_MISSES:
                marks.append(pytest.mark.xfail(strict=True, reason=WUGUANG_MISSES[(panto, col)]))
            out.append(pytest.param(panto, col, marks=marks, id=f"{panto}-{col}"))
    return out


@pytest.mark.parametrize("pantograph,col", _wuguang_params())
def test_wuguang_clause_10_1_agreement(pantograph, col, validated):
    """wuguang, each pantograph: standard deviation and uplift within +-20 % of CATMOS (EN 50318
    clause 10.1); the known misses are strict expected failures."""
    _, rows = validated("wuguang")
    row = _statistic(rows, 350.0, pantograph, PINNED[col])
    assert row["kind"] == "clause 10.1"
    other = row["reference"]
    assert row["passed"] == (abs(row["value"] - other) <= 0.2 * other)
    assert 0.8 * other <= row["value"] <= 1.2 * other, (pantograph, col, row["value"], other, row["note"])
