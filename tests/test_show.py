"""``warpcat show``: the resolved case and the derived quantities, and the static elasticity behind it."""
from __future__ import annotations

import json
import math

import pytest

from tests.conftest import small_benchmark
from warpcat.cli import main
from warpcat.errors import InputError
from warpcat.elasticity import classical_midspan_elasticity_mm_per_N, static_elasticity
from warpcat.model.statics import solve_statics
from warpcat.model.system import build_system
from warpcat.spec.checks import wave_speed_kmh
from warpcat.spec.resolved import resolved_values


@pytest.fixture()
def no_simulation(monkeypatch):
    """Make any simulation fail: show must not run one."""
    import warpcat
    import warpcat.engine

    def refuse(*args, **kwargs):
        raise AssertionError("warpcat show ran a simulation")

    monkeypatch.setattr(warpcat.engine, "simulate", refuse)
    monkeypatch.setattr(warpcat, "simulate", refuse)


def test_show_prints_the_resolved_case_and_the_derived_quantities(capsys, no_simulation):
    assert main(["show", "benchmark-55m"]) == 0
    out = capsys.readouterr().out
    assert "[catenary.droppers]" in out and "positions_m = [4.5, 10.25" in out
    assert "element_length_m = 0.25" in out and "# default" in out          # a default, marked
    assert "# stiffness_N_per_m: not set" in out                              # the alternative not chosen
    assert "# [catenary.stitch_wire]: not in this case" in out
    assert "wave speed 3.6 sqrt(T/rho), contact wire: 459.6 km/h" in out     # 3.6 sqrt(22000 / 1.35)
    assert "v/c = 0.598" in out and "v/c = 0.696" in out                     # 275 and 320 km/h
    assert "static elasticity" in out and "mm/N" in out and "stable time step" in out


def test_show_json_holds_every_value_and_the_derived_quantities(tmp_path, capsys, no_simulation):
    out = tmp_path / "show.json"
    argv = ["show", "benchmark-55m", "--spans", "3", "--set", "scenario.element_length_m=0.5",
            "--set", "catenary.contact_wire.tension_N=20000", "--speed", "300", "--json", str(out)]
    assert main(argv) == 0
    doc = json.loads(out.read_text())
    values = doc["values"]
    assert values["catenary.contact_wire.tension_N"] == {"value": 20000, "origin": "set"}
    assert values["catenary.spans"] == {"value": 3, "origin": "set"}
    assert values["evaluation.analysis_spans"] == {"value": [2, 2], "origin": "set"}  # moved by --spans
    assert values["evaluation.filter_order"] == {"value": 4, "origin": "default"}
    assert values["catenary.supports.messenger_support"] == {"value": "spring", "origin": "file"}
    assert values["scenario.speed_kmh"] == {"value": 300.0, "origin": "set"}
    case = small_benchmark(**{"catenary.contact_wire.tension_N": 20000.0, "scenario.speed_kmh": 300.0})
    assert set(values) == {r.path for r in resolved_values(case) if r.section_used}
    assert not any(p.startswith("catenary.stitch_wire.") for p in values)  # a simple line
    d = doc["derived"]
    c = wave_speed_kmh(case.catenary.contact_wire)
    assert d["wave_speed_kmh"]["contact_wire"] == pytest.approx(c)
    assert d["wave_speed_kmh"]["messenger_wire"] == pytest.approx(wave_speed_kmh(case.catenary.messenger_wire))
    assert [s["speed_kmh"] for s in d["speeds"]] == [275.0, 320.0, 300.0]
    assert d["speeds"][2]["v_over_c"] == pytest.approx(300.0 / c)
    assert d["dt_stable_s"] == pytest.approx(build_system(case).dt_stable_s, rel=1e-12)
    e = d["elasticity"]
    assert e["midspan_mm_per_N"] == pytest.approx(static_elasticity(case).midspan_mm_per_N, rel=1e-9)
    assert e["span"] == 2 and e["support"] == 1 and e["support_x_m"] == pytest.approx(55.0)


def test_show_marks_a_reference_speed_above_the_wave_speed(capsys, no_simulation):
    # contact wire 9400 N: wave speed 3.6 sqrt(9400 / 1.35) = 300.4 km/h, below 320 (the case's second speed)
    argv = ["show", "benchmark-55m", "--spans", "3", "--set", "catenary.contact_wire.tension_N=9400",
            "--set", "scenario.speed_kmh=275"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "320.0 km/h: v/c = 1.065" in out and "REFUSED when run" in out
    assert "275.0 km/h: v/c = 0.915" in out


@pytest.fixture(scope="module")
def small_statics():
    case = small_benchmark()
    return case, solve_statics(case)


def test_elasticity_linear_tangent_agrees_with_the_nonlinear_solve(small_statics):
    """The tangent stiffness at the static state and Newton's method with a small force added are two
    independent computations of the same uplift; a 10 N force keeps every dropper taut."""
    case, st = small_statics
    lin = static_elasticity(case, st)
    non = static_elasticity(case, st, force_N=10.0, method="nonlinear")
    assert lin.midspan_mm_per_N == pytest.approx(non.midspan_mm_per_N, rel=0.01)
    assert lin.support_mm_per_N == pytest.approx(non.support_mm_per_N, rel=0.01)
    assert static_elasticity(case, st, force_N=1.0).midspan_mm_per_N == pytest.approx(lin.midspan_mm_per_N)


def test_elasticity_near_the_classical_estimate(small_statics):
    """L / (4 (T_c + T_m)) treats both wires as strings between rigid supports tied together by rigid
    droppers: 0.362 mm/N for 55 m and 22 + 16 kN. The model's elastic droppers, spring supports and
    the neighbouring spans change it by some ten percent (0.34 mm/N here); 30 % would mean a wrong
    model or a wrong load point. At the support, held by the steady-arm spring, the line is stiffer."""
    case, st = small_statics
    e = static_elasticity(case, st)
    classical = classical_midspan_elasticity_mm_per_N(case)
    assert classical == pytest.approx(1e3 * 55.0 / (4 * 38000.0))
    assert 0.7 * classical < e.midspan_mm_per_N < 1.3 * classical
    assert 0 < e.support_mm_per_N < e.midspan_mm_per_N
    assert math.isclose(e.midspan_x_m, 55.0 + 27.5, abs_tol=0.3)


def test_elasticity_refuses_bad_arguments(small_statics):
    case, st = small_statics
    with pytest.raises(InputError, match="method"):
        static_elasticity(case, st, method="exact")
    with pytest.raises(InputError, match="force_N"):
        static_elasticity(case, st, force_N=0.0)
