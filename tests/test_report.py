"""``warpcat report``: figures chosen by what varies, a self-contained HTML page, bad input, exit codes."""
import base64
import re
import shutil

import numpy as np
import pandas as pd
import pytest

from warpcat.cli import main
from warpcat.errors import InputError
from warpcat.report import (criteria_flags, limits, load_sweep_dir, make_report, pass_rates,
                            standardised_regression, wave_speed_ratio)
from warpcat.sweep import read_summary, run_sweep
from tests.conftest import TINY_SWEEP

BASE = TINY_SWEEP
GRID = BASE + """
[[axes]]
path = "scenario.speed_kmh"
values = [250.0, 300.0]
[[axes]]
path = "catenary.contact_wire.tension_N"
values = [20000.0, 25000.0]
zip = "t"
[[axes]]
path = "catenary.messenger_wire.tension_N"
values = [15000.0, 17000.0]
zip = "t"
"""
LINE = BASE + """
[[axes]]
path = "scenario.speed_kmh"
values = [240.0, 270.0, 300.0]
"""
RANDOM = BASE + """scenario.speed_kmh = 280.0
[sampling]
method = "lhs"
samples = 8
seed = 3
[[axes]]
path = "pantograph.static_force_N"
distribution = "uniform"
low = 60.0
high = 90.0
[[axes]]
path = "catenary.contact_wire.tension_N"
distribution = "uniform"
low = 18000.0
high = 26000.0
"""
REPLICATES = BASE + """
[[axes]]
path = "scenario.speed_kmh"
values = [250.0, 300.0]
[[axes]]
path = "catenary.irregularity.dropper_length_std_m"
values = [0.0, 0.01]
[sampling]
replicates = 2
seed = 5
"""
PNG = b"\x89PNG\r\n\x1a\n"


def _sweep(tmp_path_factory, name, text):
    d = tmp_path_factory.mktemp(name)
    (d / "spec.toml").write_text(text)
    run_sweep(d / "spec.toml", d / "out", progress=False)
    return d / "out"


@pytest.fixture(scope="module")
def grid_dir(tmp_path_factory):
    """A 2 x 2 grid (speed x contact-wire tension, the messenger tension zipped to it): 4 variants."""
    return _sweep(tmp_path_factory, "grid", GRID)


@pytest.fixture(scope="module")
def line_dir(tmp_path_factory):
    return _sweep(tmp_path_factory, "line", LINE)


@pytest.fixture(scope="module")
def random_dir(tmp_path_factory):
    return _sweep(tmp_path_factory, "random", RANDOM)


@pytest.fixture(scope="module")
def replicates_dir(tmp_path_factory):
    """2 speeds x 2 dropper-length tolerances x 2 replicates: 8 variants."""
    return _sweep(tmp_path_factory, "replicates", REPLICATES)


def _check_page(out, paths):
    page = (out / "index.html").read_text(encoding="utf-8")
    pngs = [p for p in paths if p.suffix == ".png"]
    assert paths[-1] == out / "index.html" and len(pngs) == len(paths) - 1
    embedded = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)
    assert len(embedded) == len(pngs)
    for p, b64 in zip(pngs, embedded):  # the page embeds exactly the PNG files, in order
        data = p.read_bytes()
        assert data.startswith(PNG) and base64.b64decode(b64) == data
    # self-contained: no external resources
    assert not re.search(r'(src|href)="(https?:|//|file:)', page) and "<script" not in page and "<link" not in page
    assert "Criteria pass rates" in page and "pass rate [%]" in page
    assert not list(out.glob(".*.tmp"))
    return page


def test_report_of_a_grid_sweep(grid_dir, tmp_path):
    sd = load_sweep_dir(grid_dir)
    assert sd.grid_axes == ["scenario.speed_kmh", "catenary.contact_wire.tension_N"]
    assert sd.zipped == {"catenary.contact_wire.tension_N": ["catenary.messenger_wire.tension_N"]}
    assert sd.random_axes == [] and sd.pantographs == [0] and sd.base_case is not None
    out = tmp_path / "report"
    paths = make_report(grid_dir, out)
    assert [p.name for p in paths] == ["heatmaps.png", "design_space.png", "pass_rates.png", "index.html"]
    page = _check_page(out, paths)
    # the summary table: one row per variant, with the parameters and the statistics
    summary = read_summary(grid_dir)
    table = page[page.index("<h2>Summary</h2>"):]
    assert table.count("<tr") == 1 + len(summary)
    for col in ("scenario.speed_kmh", "catenary.contact_wire.tension_N", "mean_N", "std_N", "stat_max_N", "status"):
        assert f"<th>{col}</th>" in table
    assert f"{summary['mean_N'].iloc[0]:.4g}" in table
    assert "grid (zipped with catenary.contact_wire.tension_N)" in page
    # a second report into the same folder replaces the files
    again = make_report(grid_dir, out)
    assert again == paths and not list(out.glob(".*.tmp"))


def test_report_of_one_axis_and_of_a_random_design(line_dir, random_dir, tmp_path):
    paths = make_report(line_dir, tmp_path / "line")
    assert [p.name for p in paths] == ["statistics.png", "pass_rates.png", "index.html"]
    _check_page(tmp_path / "line", paths)
    sd = load_sweep_dir(random_dir)
    assert sd.random_axes == ["pantograph.static_force_N", "catenary.contact_wire.tension_N"] and sd.grid_axes == []
    paths = make_report(random_dir, tmp_path / "random")
    assert [p.name for p in paths] == ["src.png", "pass_rates.png", "index.html"]
    page = _check_page(tmp_path / "random", paths)
    assert "standardised regression coefficients" in page


def test_report_of_a_sweep_with_replicates(replicates_dir, tmp_path):
    from warpcat.analysis import aggregate_replicates

    sd = load_sweep_dir(replicates_dir)
    assert sd.replicates == 2
    assert sd.grid_axes == ["scenario.speed_kmh", "catenary.irregularity.dropper_length_std_m"]
    assert sd.parameters == sd.grid_axes and sd.random_axes == []  # the line seed is no axis
    out = tmp_path / "report"
    paths = make_report(replicates_dir, out)
    assert [p.name for p in paths] == ["heatmaps.png", "design_space.png", "pass_probability.png",
                                       "replicates_fan.png", "pass_rates.png", "replicates.csv", "index.html"]
    page = _check_page(out, [p for p in paths if p.suffix != ".csv"])
    # replicates.csv: the aggregated table, one row per design point, as aggregate_replicates gives it
    table = pd.read_csv(out / "replicates.csv")
    expect = aggregate_replicates(read_summary(replicates_dir))
    assert len(table) == 4 and table["replicates"].tolist() == [2] * 4 and table["failed"].tolist() == [0] * 4
    pd.testing.assert_frame_equal(table, expect, check_dtype=False)
    for col in ("p_all", "p_all_lo", "p_all_hi", "std_N_mean", "std_N_q05", "std_N_q95", "stat_max_N_q95"):
        assert col in table.columns
    section = page[page.index("<h2>Replicates</h2>"):page.index("<h2>Summary</h2>")]
    assert section.count("<tr") == 1 + 4 and "<th>p_all</th>" in section and "replicates.csv" in section
    assert "replicates (2 per design point)" in page
    summary = page[page.index("<h2>Summary</h2>"):]
    assert "<th>design_point</th>" in summary and "<th>replicate</th>" in summary


def test_pass_rates_and_criteria_flags(grid_dir):
    summary = read_summary(grid_dir)
    flags = criteria_flags(summary)
    # computed from the statistics, the flags equal the sweep's own crit_* columns
    bare = summary.drop(columns=[c for c in summary.columns if c.startswith("crit_")])
    again = criteria_flags(bare)
    for key, col in (("std", "crit_std_pass"), ("stat_max", "crit_stat_max_pass"), ("stat_min", "crit_stat_min_pass"),
                     ("uplift", "crit_uplift_pass"), ("vertical_range", "crit_vertical_range_pass"),
                     ("loss_of_contact", "crit_loss_of_contact_pass")):
        assert flags[key].tolist() == summary[col].astype(bool).tolist()
        assert again[key].tolist() == flags[key].tolist(), key
    assert again["all"].tolist() == summary["crit_all_pass"].astype(bool).tolist()
    rates = pass_rates(summary)
    assert rates["criterion"].iloc[0] == "simulated (status ok)" and rates["pass rate [%]"].iloc[0] == 100.0
    row = rates[rates["criterion"] == "all criteria"].iloc[0]
    assert row["rows"] == len(summary) and row["passed"] == int(summary["crit_all_pass"].sum())
    # a failed row counts as not simulated and is not evaluated
    bad = summary.copy()
    bad.loc[0, "status"] = "unstable"
    r = pass_rates(bad)
    assert r["passed"].iloc[0] == len(summary) - 1 and (r["rows"].iloc[1:] == len(summary) - 1).all()
    lim = limits()
    assert lim["stat_max_N"] == 350.0 and lim["std_fraction"] == 0.3 and lim["uplift_mm"] == 120.0
    # v/c of the contact wire, c = 3.6 sqrt(T / rho)
    sd = load_sweep_dir(grid_dir)
    rho = sd.base_case.catenary.contact_wire.mass_per_length_kg_per_m
    vc = wave_speed_ratio(sd)
    expect = summary["speed_kmh"] / (3.6 * np.sqrt(summary["catenary.contact_wire.tension_N"] / rho))
    assert np.allclose(vc, expect)


def test_criteria_boundary_is_the_one_of_check_criteria():
    """A statistic exactly at a strict limit (sigma = 0.3 Fm, Fm + 3 sigma = 350 N, Fm - 3 sigma = 0 N)
    fails, one exactly at an inclusive limit (uplift = 120 mm, dz = 80 mm, loss = 0.2 %) passes and a
    NaN statistic fails: the same in check_criteria and in the report's flags from the statistics."""
    from warpcat.analysis import check_criteria, load_criteria

    nominal = {"mean_N": 150.0, "std_N": 30.0, "stat_max_N": 240.0, "stat_min_N": 60.0, "max_uplift_mm": 60.0,
               "vertical_range_mm": 40.0, "loss_of_contact_percent": 0.0}
    at_limit = {  # criterion -> (statistics at its limit, passes)
        "std": ({"mean_N": 100.0, "std_N": 0.3 * 100.0}, False),
        "stat_max": ({"stat_max_N": 350.0}, False),
        "stat_min": ({"stat_min_N": 0.0}, False),
        "uplift": ({"max_uplift_mm": 120.0}, True),
        "vertical_range": ({"vertical_range_mm": 80.0}, True),
        "loss_of_contact": ({"loss_of_contact_percent": 0.2}, True),
    }
    cases = [("nominal", nominal, True)] + [(k, {**nominal, **v}, ok) for k, (v, ok) in at_limit.items()]
    cases.append(("uplift", {**nominal, "max_uplift_mm": float("nan")}, False))
    summary = pd.DataFrame([{**row, "status": "ok", "pantograph": 0} for _, row, _ in cases])
    flags = criteria_flags(summary)
    criteria = load_criteria()
    for i, (key, row, ok) in enumerate(cases):
        direct = check_criteria(row, 300.0, criteria)
        for k in at_limit:
            expect = ok if k == key else True
            assert direct[f"crit_{k}_pass"] is expect, (i, k)
            assert bool(flags.loc[i, k]) is expect, (i, k)
        assert bool(flags.loc[i, "all"]) is direct["crit_all_pass"] is ok, i


def test_standardised_regression_recovers_known_coefficients():
    rng = np.random.default_rng(0)
    X = pd.DataFrame({"a": rng.uniform(0, 1, 200), "b": rng.uniform(10, 30, 200), "c": rng.uniform(-1, 1, 200)})
    y = 3.0 * X["a"] - 0.1 * X["b"] + 0.0 * X["c"] + rng.normal(0, 0.05, 200)
    res = standardised_regression(X, y, n_boot=300, seed=1)
    sy = y.std(ddof=1)
    true = {"a": 3.0 * X["a"].std(ddof=1) / sy, "b": -0.1 * X["b"].std(ddof=1) / sy, "c": 0.0}
    for k, v in true.items():
        assert res.loc[k, "lo"] <= v <= res.loc[k, "hi"], (k, res.loc[k].tolist(), v)
        assert res.loc[k, "src"] == pytest.approx(v, abs=0.03)
    assert res.attrs["r2"] > 0.99 and res.attrs["n"] == 200 and res.attrs["level"] == 0.95
    assert (res["lo"] <= res["src"]).all() and (res["src"] <= res["hi"]).all()
    with pytest.raises(ValueError):
        standardised_regression(X.assign(c=1.0), y)
    with pytest.raises(ValueError):
        standardised_regression(X.head(4), y.head(4))


def test_bad_input_names_the_directory(grid_dir, tmp_path):
    with pytest.raises(InputError) as e:
        make_report(tmp_path / "missing", tmp_path / "r")
    assert e.value.field == "DIR" and "does not exist" in e.value.allowed
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError) as e:
        make_report(tmp_path / "empty", tmp_path / "r")
    assert "manifest.json" in e.value.allowed
    (tmp_path / "afile").write_text("x")
    with pytest.raises(InputError):
        make_report(tmp_path / "afile", tmp_path / "r")
    (tmp_path / "fake").mkdir()
    (tmp_path / "fake" / "manifest.json").write_text('{"format": "something else"}')
    with pytest.raises(InputError) as e:
        make_report(tmp_path / "fake", tmp_path / "r")
    assert "not a warpcat sweep manifest" in e.value.allowed
    # a sweep directory without a completed batch
    partial = tmp_path / "partial"
    shutil.copytree(grid_dir, partial)
    shutil.rmtree(partial / "summary")
    with pytest.raises(InputError) as e:
        make_report(partial, tmp_path / "r")
    assert e.value.field == "summary"
    # the report may not go into the sweep's own folders, nor onto a file
    with pytest.raises(InputError):
        make_report(grid_dir, grid_dir)
    with pytest.raises(InputError):
        make_report(grid_dir, tmp_path / "afile")
    assert not (tmp_path / "r").exists()


def test_cli_report_exit_codes(grid_dir, tmp_path, capsys):
    out = tmp_path / "cli"
    assert main(["report", str(grid_dir), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"wrote {out / 'index.html'}" in printed and (out / "heatmaps.png").is_file()
    assert main(["report", str(tmp_path / "nothing"), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "error:" in err and "DIR" in err and "nothing" in err
    (tmp_path / "plain").mkdir()
    assert main(["report", str(tmp_path / "plain"), "--out", str(tmp_path / "r")]) == 2
    assert "manifest.json" in capsys.readouterr().err


def test_cli_report_refuses_an_existing_report_unless_overwrite(grid_dir, tmp_path, capsys):
    out = tmp_path / "cli"
    assert main(["report", str(grid_dir), "--out", str(out)]) == 0
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    capsys.readouterr()
    assert main(["report", str(grid_dir), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"--out = '{out}': a new or empty directory: this one holds a result" in err and "--overwrite" in err, err
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before
    (out / "mine.txt").write_text("keep")
    assert main(["report", str(grid_dir), "--out", str(out), "--overwrite"]) == 2
    assert "also holds mine.txt" in capsys.readouterr().err
    (out / "mine.txt").unlink()
    assert main(["report", str(grid_dir), "--out", str(out), "--overwrite"]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(before)


def test_the_report_names_parts_it_left_out(grid_dir, tmp_path):
    from warpcat.sweep.store import SweepDataWarning, summary_part

    d = tmp_path / "sweep"
    shutil.copytree(grid_dir, d)
    stray = summary_part(d, 99)
    shutil.copy(summary_part(d, 0), stray)  # a copy: the manifest names no batch 99
    with pytest.warns(SweepDataWarning, match="not a part file that the manifest names"):
        paths = make_report(d, tmp_path / "r")
    page = paths[-1].read_text()
    assert "1 problem(s) with the part files" in page and str(stray) in page
    with pytest.warns(SweepDataWarning):
        assert len(load_sweep_dir(d).summary) == len(read_summary(grid_dir))  # the stray copy not counted
