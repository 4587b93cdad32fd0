"""Parametric sweeps: spec validation, expansion, formulas, the dataset, resume, Dask and the CLI."""
import math
import shutil
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import warpcat
from warpcat.errors import InputError
from warpcat.sweep import (FormulaError, compile_formula, expand, load_sweep, parse_sweep, read_manifest,
                           read_summary, read_timeseries, read_variants, run_sweep, shipped_sweeps)
from warpcat.sweep.store import read_metadata, summary_part, timeseries_part
from tests.conftest import TINY_SWEEP

TINY = TINY_SWEEP


def spec_of(body: str, src="tiny.toml", base=TINY):
    return parse_sweep(textwrap.dedent(base) + textwrap.dedent(body), src)


def error_of(body: str, base=TINY) -> InputError:
    with pytest.raises(InputError) as info:
        spec_of(body, base=base)
    return info.value


# --------------------------------------------------------------------------------------------------
# Spec parsing and validation
# --------------------------------------------------------------------------------------------------


def test_shipped_sweeps_load_and_expand():
    assert {"quickstart", "speed_tension", "pantograph_lhs", "wuguang_speed"} <= set(shipped_sweeps())
    qs = load_sweep("quickstart")
    assert qs.base_case.catenary.spans == 4 and qs.base_case.scenario.element_length_m == 0.5
    assert 24 <= qs.n_variants <= 60
    for name in ("quickstart", "speed_tension", "pantograph_lhs", "wuguang_speed"):
        spec = load_sweep(name)
        df = expand(spec)
        assert len(df) == spec.n_variants and list(df.columns) == ["variant", *spec.parameters]
        assert df.notna().all().all()


AXIS = '[[axes]]\npath = "scenario.speed_kmh"\nvalues = [300.0]\n'


@pytest.mark.parametrize("body, field, words", [
    ('[[axes]]\npath = "catenary.contact_wire.tensile_N"\nvalues = [1.0]\n', "axes[0].path", ["tension_N"]),
    ('[[axes]]\npath = "catenary.contact_wire.tension_kN"\nvalues = [20.0]\n', "axes[0].path",
     ["unit", "tension_N"]),
    ('[[axes]]\npath = "catenary.contact_wire"\nvalues = [1.0]\n', "axes[0].path", ["table"]),
    ('[[axes]]\npath = "scenario.speed_kmh"\nvalues = []\n', "axes[0].values", ["empty"]),
    ('[[axes]]\npath = "scenario.speed_kmh"\nvalues = ["fast"]\n', "axes[0].values[0]", ["number"]),
    ('[[axes]]\npath = "catenary.contact_wire.tension_N"\nvalues = [-5.0]\n', "axes[0].values[0]", ["> 0"]),
    ('[[axes]]\npath = "scenario.speed_kmh"\nstart = 200.0\nstop = 300.0\nstep = 50.0\ncount = 3\n',
     "axes[0].step", ["exactly one of step or count"]),
    ('[[axes]]\npath = "scenario.speed_kmh"\nstart = 300.0\nstop = 200.0\nstep = 50.0\n', "axes[0].step",
     ["towards stop"]),
    ('[[axes]]\npath = "scenario.speed_kmh"\nvalues = [1.0]\nstep = 2.0\n', "axes[0].step", ["not allowed"]),
    ('[[axes]]\npath = "scenario.speed_kmh"\nvalue = [1.0]\n', "axes[0].value", ["values"]),
    ('[axes]\npath = "scenario.speed_kmh"\n', "axes", ["[[axes]]"]),
    (AXIS + AXIS, "axes[1].path", ["already swept"]),
    ('[[axes]]\npath = "catenary.spans"\nvalues = [3.0]\n', "axes[0].values[0]", ["integer"]),
    ('[[axes]]\npath = "pantograph.masses_kg[3]"\nvalues = [1.0]\n', "axes[0].path", ["index 3", "3 elements"]),
    ('[[axes]]\npath = "scenario.speed_kmh[0]"\nvalues = [1.0]\n', "axes[0].path", ["not a list"]),
    ('[[axes]]\npath = "reference.foo"\nvalues = [1.0]\n', "axes[0].path", ["reference"]),
    ('[[axes]]\npath = "scenario.speed_kmh"\nvalues = [300.0, 320.0]\nzip = "z"\n'
     '[[axes]]\npath = "pantograph.static_force_N"\nvalues = [60.0, 70.0, 80.0]\nzip = "z"\n',
     "axes[1].values", ["zip group 'z'", "equal length"]),
    ('[[axes]]\npath = "pantograph.static_force_N"\ndistribution = "uniform"\nlow = 60.0\nhigh = 80.0\n',
     "axes[0].distribution", ["[sampling]"]),
    ('[[axes]]\npath = "pantograph.static_force_N"\ndistribution = "uniform"\nlow = 80.0\nhigh = 60.0\n'
     '[sampling]\nmethod = "lhs"\nsamples = 4\nseed = 1\n', "axes[0].high", ["> low"]),
    ('[[axes]]\npath = "pantograph.static_force_N"\ndistribution = "gamma"\n'
     '[sampling]\nmethod = "lhs"\nsamples = 4\nseed = 1\n', "axes[0].distribution", ["uniform", "normal"]),
    ('[[axes]]\npath = "pantograph.static_force_N"\ndistribution = "uniform"\nlow = 60.0\nhigh = 80.0\n'
     '[sampling]\nmethod = "sobol"\nsamples = 12\nseed = 1\n', "sampling.samples", ["power of 2", "8", "16"]),
    ('[[axes]]\npath = "pantograph.static_force_N"\ndistribution = "uniform"\nlow = 60.0\nhigh = 80.0\n'
     '[sampling]\nmethod = "mc"\nsamples = 4\nseed = 1\n', "sampling.method", ["lhs", "sobol"]),
    ('[[axes]]\npath = "catenary.spans"\nstart = 3\nstop = 5\ncount = 4\n', "axes[0]", ["integer"]),
    (AXIS + '[output]\nmax_variants = 0\n', "output.max_variants", [">= 1"]),
    ('[[axes]]\npath = "scenario.speed_kmh"\nstart = 200.0\nstop = 300.0\ncount = 11\n'
     '[output]\nmax_variants = 10\n', "axes", ["11 variants", "max_variants = 10"]),
    (AXIS + '[output]\ntimeseries = true\ntimeseries_rate_hz = 300.0\n', "output.timeseries_rate_hz",
     ["divisor", "2000"]),
    ('[[axes]]\npath = "scenario.speed_kmh"\nstart = 200.0\nstop = 300.0\ncount = 50\n'
     '[output]\ntimeseries = true\ntimeseries_rate_hz = 2000.0\nmax_timeseries_mb = 1.0\n',
     "output.timeseries", ["MB", "max_timeseries_mb"]),
    (AXIS + '[evaluation]\nwindow = [2, 5]\n', "evaluation.window", ["catenary.spans = 3"]),
    (AXIS + '[evaluation]\nstatistics = ["mean_N", "mean_kN"]\n', "evaluation.statistics[1]", ["mean_N"]),
    (AXIS + '[evaluation]\ncriteria = "no-such-criteria.toml"\n', "evaluation.criteria", ["criteria"]),
    (AXIS + '[evaluation]\ncriteria = ""\n', "evaluation.criteria", ["criteria TOML file"]),  # the directory
    (AXIS + '[evaluation]\nlowpass_hz = 1500.0\n', "evaluation.lowpass_hz", ["half the sample rate"]),
    (AXIS + '[execution]\nmax_batch_size = 0\n', "execution.max_batch_size", [">= 1"]),
    (AXIS + '[execution]\nlayout = "fast"\n', "execution.layout", ["chain", "variant", "gather", "block"]),
    (AXIS + '[derived]\npath = "pantograph.static_force_N"\n', "derived", ["[[derived]]"]),
    (AXIS + '[[derived]]\npath = "pantograph.static_force_N"\nformula = "0.001 * speed**2 + 70"\n',
     "derived[0].formula", ["unknown name 'speed'", "scenario.speed_kmh"]),
    (AXIS + '[[derived]]\npath = "pantograph.static_force_N"\nformula = "__import__(\'os\').getpid()"\n',
     "derived[0].formula", ["not allowed"]),
    (AXIS + '[[derived]]\npath = "scenario.speed_kmh"\nformula = "300"\n', "derived[0].path", ["already swept"]),
    (AXIS + '[[derived]]\npath = "pantograph.name"\nformula = "1"\n', "derived[0].path", ["numbers"]),
    (AXIS + '[[derived]]\npath = "pantograph.static_force_N"\nformula = "pantograph.aero_c_N + 1"\n'
     '[[derived]]\npath = "pantograph.aero_c_N"\nformula = "1"\n', "derived[0].formula", ["derived later"]),
    (AXIS + '[grid]\nx = 1\n', "grid", ["allowed tables"]),
    (AXIS + '[sweep.extra]\nx = 1\n', "sweep.extra", ["allowed keys"]),
])
def test_spec_errors_name_file_field_value_and_allowed(body, field, words):
    e = error_of(body)
    assert e.file == "tiny.toml"
    assert e.field == field, str(e)
    text = str(e)
    assert text.startswith(f"tiny.toml: {field} = ")
    for w in words:
        assert w in text, text


def test_spec_errors_in_base_and_fixed():
    e = error_of(AXIS, base='[sweep]\nbase = "no-such-case"\n')
    assert (e.field, e.value) == ("sweep.base", "no-such-case") and "benchmark-55m" in e.allowed
    e = error_of(AXIS, base='[sweep]\nbase = "benchmark-55m"\n[fixed]\ncatenary.spans = 4\n')
    assert e.file == "tiny.toml" and e.field.startswith("fixed") and "analysis_spans" in str(e)
    e = error_of(AXIS, base='[sweep]\nbase = "benchmark-55m"\n[fixed]\ncatenary.contact_wire.tension_kN = 20.0\n')
    assert e.field == "fixed.catenary.contact_wire.tension_kN" and "tension_N" in e.allowed
    e = error_of(AXIS, base='[fixed]\ncatenary.spans = 3\n')
    assert e.field == "sweep.base"
    with pytest.raises(InputError) as info:
        parse_sweep("[sweep\nbase = 1", "bad.toml")
    assert info.value.file == "bad.toml" and "TOML" in str(info.value)
    with pytest.raises(InputError) as info:
        load_sweep("no-such-sweep")
    assert "quickstart" in info.value.allowed


def test_sweep_file_paths_are_relative_to_the_file(tmp_path):
    case_text = (Path(warpcat.__file__).parent / "cases" / "benchmark-55m.toml").read_text()
    (tmp_path / "cases").mkdir()
    (tmp_path / "cases" / "mine.toml").write_text(case_text)
    (tmp_path / "s.toml").write_text(TINY.replace('"benchmark-55m"', '"cases/mine.toml"') + AXIS)
    spec = load_sweep(tmp_path / "s.toml")
    assert spec.base_case.catenary.spans == 3 and spec.source == str(tmp_path / "s.toml")


# --------------------------------------------------------------------------------------------------
# Expansion
# --------------------------------------------------------------------------------------------------


def test_grid_zip_and_ranges():
    spec = spec_of("""
        [[axes]]
        path = "scenario.speed_kmh"
        start = 200.0
        stop = 300.0
        step = 50.0
        [[axes]]
        path = "catenary.contact_wire.tension_N"
        start = 20000.0
        stop = 24000.0
        count = 3
        zip = "t"
        [[axes]]
        path = "catenary.messenger_wire.tension_N"
        values = [14000.0, 15000.0, 16000.0]
        zip = "t"
        [[axes]]
        path = "pantograph.masses_kg[0]"
        values = [7.0, 8.0]
    """)
    assert spec.n_variants == 3 * 3 * 2
    df = expand(spec)
    assert list(df["variant"]) == list(range(18))
    assert list(df["scenario.speed_kmh"].unique()) == [200.0, 250.0, 300.0]  # stop included, first slowest
    assert list(df["catenary.contact_wire.tension_N"][:6]) == [20000.0, 20000.0, 22000.0, 22000.0, 24000.0, 24000.0]
    pairs = set(zip(df["catenary.contact_wire.tension_N"], df["catenary.messenger_wire.tension_N"]))
    assert pairs == {(20000.0, 14000.0), (22000.0, 15000.0), (24000.0, 16000.0)}
    assert list(df["pantograph.masses_kg[0]"][:2]) == [7.0, 8.0]
    # a variant's case: indexed paths set one element of the list
    from warpcat.sweep.plan import variant_case

    case = variant_case(spec, df.iloc[5].to_dict())
    assert case.pantograph.masses_kg == (8.0, 9.0, 6.0) and case.catenary.contact_wire.tension_N == 24000.0
    # step ranges do not accumulate float noise; log spacing; integer ranges stay integers
    s = spec_of("""
        [[axes]]
        path = "scenario.contact_stiffness_N_per_m"
        start = 1.0e4
        stop = 1.0e6
        count = 3
        spacing = "log"
        [[axes]]
        path = "catenary.stagger_m"
        start = 0.1
        stop = 0.3
        step = 0.1
        [[axes]]
        path = "scenario.pantographs"
        start = 1
        stop = 2
        step = 1
    """)
    assert s.axes[0].values == (1.0e4, 1.0e5, 1.0e6)
    assert s.axes[1].values == (0.1, 0.2, 0.3)
    assert s.axes[2].values == (1, 2) and expand(s)["scenario.pantographs"].dtype == np.int64


@pytest.mark.parametrize("method", ["lhs", "sobol", "random"])
def test_random_designs_in_bounds_and_reproducible(method):
    body = f"""
        [[axes]]
        path = "pantograph.static_force_N"
        distribution = "uniform"
        low = 60.0
        high = 90.0
        [[axes]]
        path = "pantograph.masses_kg[0]"
        distribution = "normal"
        mean = 7.5
        std = 0.5
        low = 6.5
        high = 8.5
        [[axes]]
        path = "scenario.contact_stiffness_N_per_m"
        distribution = "loguniform"
        low = 1.0e4
        high = 1.0e5
        [[axes]]
        path = "scenario.speed_kmh"
        values = [300.0, 320.0]
        [sampling]
        method = "{method}"
        samples = 16
        seed = 7
    """
    a, b = expand(spec_of(body)), expand(spec_of(body))
    pd.testing.assert_frame_equal(a, b)
    assert len(a) == 32  # the random design is one factor of the grid
    f = a["pantograph.static_force_N"]
    assert ((f >= 60.0) & (f <= 90.0)).all()
    m = a["pantograph.masses_kg[0]"]
    assert ((m >= 6.5) & (m <= 8.5)).all()
    k = a["scenario.contact_stiffness_N_per_m"]
    assert ((k >= 1e4) & (k <= 1e5)).all()
    other = expand(spec_of(body.replace("seed = 7", "seed = 8")))
    assert not np.allclose(other["pantograph.static_force_N"], f)
    first = f[a["scenario.speed_kmh"] == 300.0].to_numpy()
    assert np.array_equal(first, f[a["scenario.speed_kmh"] == 320.0].to_numpy())
    if method in ("lhs", "sobol"):  # one sample in each of the 16 strata of every axis
        u = (first - 60.0) / 30.0
        assert sorted(np.floor(u * 16).astype(int)) == list(range(16))


# --------------------------------------------------------------------------------------------------
# Formulas
# --------------------------------------------------------------------------------------------------


def test_formula_evaluation():
    f = compile_formula("0.00097 * scenario.speed_kmh**2 + 70")
    assert f.names == ("scenario.speed_kmh",)
    assert f.evaluate({"scenario.speed_kmh": 300.0}) == pytest.approx(0.00097 * 300**2 + 70)
    g = compile_formula("sqrt(catenary.contact_wire.tension_N / m) * 3.6 if m > 0 else -1")
    assert g.evaluate({"catenary.contact_wire.tension_N": 22000.0, "m": 1.35}) == pytest.approx(
        3.6 * math.sqrt(22000 / 1.35))
    h = compile_formula("max(pantograph.masses_kg[0], 2 * pi) + min(1, 2) + abs(-3) // 2 % 5")
    assert h.evaluate({"pantograph.masses_kg[0]": 7.5}) == pytest.approx(7.5 + 1 + 1)
    with pytest.raises(FormulaError, match="ValueError"):
        compile_formula("sqrt(x)").evaluate({"x": -1.0})
    with pytest.raises(FormulaError, match="ZeroDivisionError"):
        compile_formula("1 / x").evaluate({"x": 0.0})
    with pytest.raises(FormulaError, match="finite"):
        compile_formula("x * 1e308 * 10").evaluate({"x": 1.0})
    with pytest.raises(FormulaError, match="exponent"):
        compile_formula("2 ** 99999").evaluate({})


@pytest.mark.parametrize("text", [
    "__import__('os').system('true')", "open('/etc/passwd')", "().__class__", "x.__class__", "_x + 1",
    "(lambda: 1)()", "[1, 2][0]", "'a' * 3", "sqrt(x=4)", "eval('1')", "x[a]", "sqrt(4).real",
    "[i for i in range(3)]", "x := 3", "sqrt", "f'{x}'", "1 if x else", "", "x" * 600,
])
def test_unsafe_or_bad_formulas_are_refused(text):
    with pytest.raises(FormulaError):
        compile_formula(text)


def test_derived_parameters_in_the_design():
    spec = spec_of("""
        [[axes]]
        path = "scenario.speed_kmh"
        values = [250.0, 300.0]
        [[derived]]
        path = "pantograph.static_force_N"
        formula = "0.00097 * scenario.speed_kmh**2 + 70"
        [[derived]]
        path = "pantograph.masses_kg[0]"
        formula = "pantograph.masses_kg[0] + pantograph.static_force_N / 1000"
    """, base=TINY + "pantograph.aero_a_N_per_kmh2 = 0.0\n")
    df = expand(spec)
    assert df["pantograph.static_force_N"].tolist() == pytest.approx([0.00097 * v * v + 70 for v in (250, 300)])
    assert df["pantograph.masses_kg[0]"].tolist() == pytest.approx(
        [7.5 + f / 1000 for f in df["pantograph.static_force_N"]])


# --------------------------------------------------------------------------------------------------
# Running: dataset, failures, resume, refusal, Dask, CLI
# --------------------------------------------------------------------------------------------------

RUN = TINY + """
pantograph.aero_a_N_per_kmh2 = 0.0
[[axes]]
path = "scenario.speed_kmh"
values = [300.0, 320.0]
[[axes]]
path = "scenario.time_step_s"
values = [0.0, 0.01]      # 0.01 s is far above the stable step: those variants fail
[[derived]]
path = "pantograph.static_force_N"
formula = "0.00097 * scenario.speed_kmh**2 + 70"
[output]
timeseries = true
timeseries_rate_hz = 500.0
[execution]
max_batch_size = 2
"""


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    spec_file = d / "run.toml"
    spec_file.write_text(RUN)
    out = d / "out"
    summary = run_sweep(spec_file, out, progress=False)
    return spec_file, out, summary


def test_execution_layout_changes_no_result(run_dir, tmp_path):
    """[execution] layout picks the engine's kernels: the variant loop gives the same summary as the
    default (chain) layout, value for value."""
    spec_file, _, summary = run_dir
    other = tmp_path / "variant.toml"
    other.write_text(RUN + 'layout = "variant"\n')
    again = run_sweep(other, tmp_path / "out", progress=False)
    stats = [c for c in summary.columns if c.endswith(("_N", "_mm", "_percent"))]
    assert stats and summary["status"].tolist() == again["status"].tolist()
    pd.testing.assert_frame_equal(summary[stats], again[stats])


def test_sweep_writes_the_dataset_with_metadata(run_dir):
    spec_file, out, summary = run_dir
    assert sorted(p.name for p in out.iterdir()) == ["manifest.json", "summary", "timeseries", "variants.parquet"]
    variants = read_variants(out)
    assert len(variants) == 4 and list(variants.columns) == [
        "variant", "scenario.speed_kmh", "scenario.time_step_s", "pantograph.static_force_N", "batch"]
    assert sorted(variants["batch"].unique()) == [0, 1]
    pd.testing.assert_frame_equal(summary, read_summary(out))
    assert len(summary) == 4 and summary["variant"].tolist() == [0, 1, 2, 3]
    for col in ("mean_N", "std_N", "stat_max_N", "max_uplift_mm", "loss_of_contact_percent", "crit_all_pass",
                "crit_std_margin_N", "status", "message", "dt_s", "pantograph.static_force_N"):
        assert col in summary.columns
    ok = summary[summary["status"] == "ok"]
    bad = summary[summary["status"] != "ok"]
    assert ok["scenario.time_step_s"].tolist() == [0.0, 0.0]
    assert (bad["status"] == "invalid_input").all() and (bad["status_code"] == 2).all()
    assert bad["message"].str.contains("scenario.time_step_s").all() and bad["mean_N"].isna().all()
    assert ok["mean_N"].notna().all() and ok["message"].eq("").all()
    # the same variant simulated alone gives the same statistics (batch independence)
    spec = load_sweep(spec_file)
    from warpcat.sweep.plan import variant_case

    row = variants.iloc[0].to_dict()
    res = warpcat.simulate(variant_case(spec, row))
    alone = warpcat.evaluate(res).iloc[0]
    assert res.dt_s == ok["dt_s"].iloc[0]
    assert ok["mean_N"].iloc[0] == pytest.approx(alone["mean_N"], rel=1e-12)
    assert ok["std_N"].iloc[0] == pytest.approx(alone["std_N"], rel=1e-12)
    # time series: long, float32, only the successful variants, at 500 Hz
    ts = read_timeseries(out)
    assert set(ts["variant"]) == set(ok["variant"])
    assert ts["contact_force_N"].dtype == np.float32 and ts["time_s"].dtype == np.float32
    dt = np.diff(ts[ts["variant"] == 0]["time_s"].to_numpy())
    assert np.allclose(dt[1:-1], 1 / 500.0, atol=1e-6)  # the first and last blocks may be partial
    assert abs(ts[ts["variant"] == 0]["contact_force_N"].mean() - ok["mean_N"].iloc[0]) < 0.2 * ok["mean_N"].iloc[0]
    # metadata in every Parquet file
    files = [out / "variants.parquet", *sorted((out / "summary").glob("*.parquet")),
             *sorted((out / "timeseries").glob("batch=*/*.parquet"))]
    assert len(files) == 1 + 2 + 2
    for f in files:
        meta = read_metadata(f)
        for key in ("version", "warp_version", "git_commit", "spec", "spec_sha256", "device", "time_step_s",
                    "element_length_m", "created"):
            assert key in meta, (f, key)
        assert meta["spec"] == RUN and meta["spec_sha256"] == spec.sha256 and meta["version"] == warpcat.__version__
    assert read_metadata(summary_part(out, 0))["dt_s"] != ""
    man = read_manifest(out)
    assert man["complete"] and man["n_variants"] == 4 and man["n_batches"] == 2
    assert man["status_counts"] == {"ok": 2, "invalid_input": 2}
    assert not list(out.rglob(".*.tmp"))


def test_unstable_variant_gets_a_status_and_its_batch_mates_succeed(tmp_path):
    spec = spec_of("""
        [[axes]]
        path = "pantograph.static_force_N"
        values = [70.0, 2.0e7]      # 20 MN lifts the wire beyond 10 m: the engine stops that variant
        [[axes]]
        path = "scenario.speed_kmh"
        values = [320.0]
    """)
    summary = run_sweep(spec, tmp_path / "out", progress=False)
    assert summary["batch"].nunique() == 1  # one engine batch for both
    ok, bad = summary.iloc[0], summary.iloc[1]
    assert ok["status"] == "ok" and np.isfinite(ok["mean_N"])
    assert bad["status"] == "unstable" and bad["status_code"] == 1 and 0 < bad["failure_time_s"] < 1.0
    assert "t = " in bad["message"] and pd.isna(bad["mean_N"]) and pd.isna(bad["crit_all_pass"])


def test_resume_after_losing_a_part_file_gives_identical_rows(run_dir, tmp_path):
    _, out, summary = run_dir
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    summary_part(copy, 1).unlink()
    timeseries_part(copy, 0).unlink()
    (copy / "summary" / ".part-00001.parquet.x.tmp").write_bytes(b"half a file")  # a killed write
    before = {p: p.stat().st_mtime_ns for p in [summary_part(copy, 0)]}
    resumed = run_sweep(out.parent / "run.toml", copy, resume=True, progress=False)
    pd.testing.assert_frame_equal(resumed, summary)
    pd.testing.assert_frame_equal(read_timeseries(copy), read_timeseries(out))
    assert summary_part(copy, 0).stat().st_mtime_ns != before[summary_part(copy, 0)]  # batch 0 lacked its series
    assert not list(copy.rglob(".*.tmp"))
    # nothing left to do: a second resume runs no batch and changes nothing
    mtime = summary_part(copy, 1).stat().st_mtime_ns
    pd.testing.assert_frame_equal(run_sweep(out.parent / "run.toml", copy, resume=True, progress=False), summary)
    assert summary_part(copy, 1).stat().st_mtime_ns == mtime


def test_existing_output_directories_are_refused(run_dir, tmp_path):
    spec_file, out, _ = run_dir
    with pytest.raises(InputError, match="--resume.*--overwrite"):
        run_sweep(spec_file, out, progress=False)
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    with pytest.raises(InputError, match="notes.txt"):
        run_sweep(spec_file, foreign, overwrite=True, progress=False)
    with pytest.raises(InputError, match="manifest"):
        run_sweep(spec_file, foreign, resume=True, progress=False)
    assert (foreign / "notes.txt").read_text() == "mine"
    other = tmp_path / "other.toml"
    other.write_text(RUN.replace("320.0", "330.0"))
    changed = r"the spec changed: axes\[0\]\.values: \[300\.0, 320\.0\] -> \[300\.0, 330\.0\]"
    with pytest.raises(InputError, match=changed):
        run_sweep(other, out, resume=True, progress=False)


def test_dask_local_cluster_gives_the_same_summary(run_dir, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    spec_file, _, summary = run_dir
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        got = run_sweep(spec_file, tmp_path / "dask", client=client, progress=False)
        assert len(client.scheduler_info()["workers"]) == 2
    pd.testing.assert_frame_equal(got, summary)
    assert len(list((tmp_path / "dask" / "summary").glob("part-*.parquet"))) == 2
    man = read_manifest(tmp_path / "dask")
    assert man["complete"] and all(b["worker"] != "in-process" for b in man["batches"])
    assert all(b["worker"] == "in-process" for b in read_manifest(run_dir[1])["batches"])


def test_cli_sweep_exit_codes(run_dir, tmp_path, capsys):
    from warpcat.cli import main

    spec_file, out, summary = run_dir
    target = tmp_path / "cli"
    assert main(["sweep", str(spec_file), "--out", str(target), "--quiet"]) == 0
    pd.testing.assert_frame_equal(read_summary(target), summary)
    assert main(["sweep", str(spec_file), "--out", str(target)]) == 2
    assert "not empty" in capsys.readouterr().err
    assert main(["sweep", str(spec_file), "--out", str(target), "--resume", "--quiet"]) == 0
    bad = tmp_path / "bad.toml"
    bad.write_text(TINY + '[[axes]]\npath = "catenary.contact_wire.tension_kN"\nvalues = [20.0]\n')
    assert main(["sweep", str(bad), "--out", str(tmp_path / "never")]) == 2
    err = capsys.readouterr().err
    assert "bad.toml: axes[0].path" in err and "tension_N" in err
    assert not (tmp_path / "never").exists()
    assert main(["sweep", str(spec_file), "--out", str(tmp_path / "never"), "--device", "cuda:99"]) == 2
    assert main(["sweep", "no-such-sweep", "--out", str(tmp_path / "never")]) == 2


def test_read_results_joins_summary_and_design(run_dir):
    _, out, summary = run_dir
    df = warpcat.read_results(out)
    assert len(df) == len(summary) and "batch" in df.columns and "mean_N" in df.columns
    design = read_variants(out).set_index("variant")
    for _, row in df.iterrows():
        assert row["batch"] == design.loc[row["variant"], "batch"]
        assert row["scenario.speed_kmh"] == design.loc[row["variant"], "scenario.speed_kmh"]
    # the dataset opens directly with pyarrow.dataset as well
    import pyarrow.dataset as ds

    assert ds.dataset(out / "summary", format="parquet").count_rows() == len(summary)


def test_the_manifest_says_where_the_wall_time_went(tmp_path, capsys):
    """manifest["run"]: the sums of the batches' own timings and the engine's share of the wall time
    (issue 20's device-idle measure), also printed at the end of the sweep."""
    import json

    from warpcat.sweep import run_sweep

    spec = tmp_path / "two.toml"
    spec.write_text(TINY_SWEEP + '[[axes]]\npath = "scenario.speed_kmh"\nvalues = [250.0, 300.0]\n'
                    "[execution]\nmax_batch_size = 1\n")
    run_sweep(spec, tmp_path / "o", progress=True)
    m = json.loads((tmp_path / "o" / "manifest.json").read_text())
    run = m["run"]
    assert run["batches_run"] == 2 == len(m["batches"])
    for k in ("statics_s", "dynamics_s", "evaluation_s"):
        assert run[k] == pytest.approx(sum(b["timings"][k] for b in m["batches"]), abs=2e-3)
    assert 0 < run["dynamics_s"] < run["wall_s"]
    # the manifest rounds the times to 1 ms and the fraction to 1e-4, the fraction from the unrounded
    # times: their ratio may differ by what 0.5 ms on each does to it (a tiny sweep's wall is under 1 s)
    busy = run["dynamics_s"] / run["wall_s"]
    rounding = 5e-4 / run["wall_s"] * (1.0 + busy) + 5e-5
    assert run["device_busy_fraction"] == pytest.approx(busy, abs=rounding)
    assert f"engine {run['dynamics_s']:.1f} s" in capsys.readouterr().err
