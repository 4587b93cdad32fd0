"""Warnings (not refusals) for a run that is legal but probably not meant: a high v/c, a contact
stiffness far above the line's, a run of hours."""
import pytest

import warpcat.advice as advice
from warpcat.advice import estimated_run_s, run_warnings
from warpcat.cli import main

from .conftest import small_benchmark

RUN = ["run", "benchmark-55m", "--spans", "3", "--element-length", "1", "--no-figures"]


def test_a_plain_run_has_no_warning(tmp_path, capsys):
    assert run_warnings(small_benchmark(), 250.0) == []
    assert main(RUN + ["--speed", "250", "--out", str(tmp_path / "r")]) == 0
    assert "warning" not in capsys.readouterr().err


def test_high_speed_and_stiff_contact_warn_and_still_run(tmp_path, capsys):
    argv = RUN + ["--speed", "330", "--set", "scenario.contact_stiffness_N_per_m=5e6", "--out", str(tmp_path / "r")]
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "warning: speed 330 km/h is 0.72 of the contact wire's wave speed" in err and "above 0.7" in err
    assert "warning: scenario.contact_stiffness_N_per_m = 5e+06 is" in err and "more than 100 times" in err
    assert (tmp_path / "r" / "statistics.parquet").is_file()


def test_the_shipped_stiffness_does_not_warn():
    # EN 50318's 50 kN/m is 15-20 times the line's mid-span stiffness: the standard's choice, no warning
    case = small_benchmark()
    assert case.scenario.contact_stiffness_N_per_m == 50000.0
    assert not any("contact_stiffness" in w for w in run_warnings(case, 250.0))


def test_long_run_estimate_and_warning(monkeypatch):
    assert estimated_run_s(1000, 390, "cpu") == pytest.approx(1e-3)
    assert estimated_run_s(1000, 390, "cpu", "float64") == pytest.approx(2.3e-3)
    assert estimated_run_s(100_000, 10**6, "cuda:0") == pytest.approx(1.0)  # one run on a GPU: per step
    monkeypatch.setattr(advice, "LONG_RUN_S", 1e-6)  # every run is "long"
    (text,) = run_warnings(small_benchmark(), 250.0)
    assert text.startswith("this run will take about 0 min on cpu (") and "steps x" in text and "nodes" in text
