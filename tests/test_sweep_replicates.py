"""Replicates of a sweep ([sampling] replicates = N): the spec, the design, the seeds that reach the
cases, batch independence, resume and the shipped sweeps/tolerances.toml."""
import shutil
import textwrap

import numpy as np
import pandas as pd
import pytest

import warpcat
from warpcat.errors import InputError
from warpcat.sweep import expand, load_sweep, parse_sweep, read_manifest, read_variants, run_sweep
from warpcat.sweep.batch import run_batch
from warpcat.sweep.design import replicate_seed
from warpcat.sweep.evaluate import plain_value
from warpcat.sweep.plan import BatchJob, variant_case
from warpcat.sweep.store import provenance, summary_part
from warpcat.sweep.sweepspec import MAX_REPLICATES, SEED_PATH
from tests.conftest import TINY_SWEEP

SPEEDS = '[[axes]]\npath = "scenario.speed_kmh"\nvalues = [250.0, 300.0]\n'
REPLICATES = SPEEDS + "[sampling]\nreplicates = 3\nseed = 11\n"
TOLERANCE = "catenary.irregularity.dropper_length_std_m = 0.005\n"  # a line of [fixed] (TINY_SWEEP ends there)


def spec_of(body: str, src="rep.toml"):
    return parse_sweep(TINY_SWEEP + textwrap.dedent(body), src)


def error_of(body: str) -> InputError:
    with pytest.raises(InputError) as info:
        spec_of(body)
    return info.value


# --------------------------------------------------------------------------------------------------
# The seed of a replicate
# --------------------------------------------------------------------------------------------------


def test_replicate_seed_is_a_63_bit_function_of_its_three_integers():
    seeds = {(p, r): replicate_seed(7, p, r) for p in range(40) for r in range(25)}
    assert all(isinstance(s, int) and 0 <= s < 2**63 for s in seeds.values())
    assert len(set(seeds.values())) == len(seeds)  # 1000 pairs, no collision
    assert all(replicate_seed(7, p, r) == s for (p, r), s in seeds.items())  # a pure function
    assert replicate_seed(8, 0, 0) != replicate_seed(7, 0, 0)
    # the documented recipe: two uint32 words of SeedSequence([seed, point, replicate]), high first, 63 bits
    hi, lo = np.random.SeedSequence([7, 3, 2]).generate_state(2, np.uint32)
    assert replicate_seed(7, 3, 2) == ((int(hi) << 32) | int(lo)) & (2**63 - 1)


# --------------------------------------------------------------------------------------------------
# The spec and the design
# --------------------------------------------------------------------------------------------------


def test_replicates_expand_every_design_point():
    spec = spec_of(REPLICATES)
    assert (spec.replicates, spec.n_design_points, spec.n_variants) == (3, 2, 6)
    assert spec.parameters == ["scenario.speed_kmh", SEED_PATH]
    df = expand(spec)
    assert list(df.columns) == ["variant", "design_point", "replicate", "scenario.speed_kmh", SEED_PATH]
    assert df["variant"].tolist() == list(range(6))
    assert df["design_point"].tolist() == [0, 0, 0, 1, 1, 1]
    assert df["replicate"].tolist() == [0, 1, 2, 0, 1, 2]
    assert df["scenario.speed_kmh"].tolist() == [250.0] * 3 + [300.0] * 3
    assert df[SEED_PATH].dtype == np.int64 and df[SEED_PATH].nunique() == 6
    assert df[SEED_PATH].tolist() == [replicate_seed(11, p, r) for p in range(2) for r in range(3)]
    pd.testing.assert_frame_equal(df, expand(spec_of(REPLICATES)))  # the same spec, the same seeds
    other = expand(spec_of(REPLICATES.replace("seed = 11", "seed = 12")))
    assert not set(other[SEED_PATH]) & set(df[SEED_PATH])
    # the derived seed reaches each variant's case
    for row in df.to_dict("records"):
        case = variant_case(spec, row)
        assert case.catenary.irregularity is not None
        assert case.catenary.irregularity.seed == row[SEED_PATH]
        assert case.scenario.speed_kmh == row["scenario.speed_kmh"]


def test_replicates_with_a_random_design_and_derived_parameters():
    spec = spec_of("""
        [[axes]]
        path = "pantograph.static_force_N"
        distribution = "uniform"
        low = 60.0
        high = 90.0
        [[axes]]
        path = "scenario.speed_kmh"
        values = [250.0, 300.0]
        [[derived]]
        path = "pantograph.aero_c_N"
        formula = "pantograph.static_force_N / 10"
        [sampling]
        method = "lhs"
        samples = 4
        seed = 3
        replicates = 2
    """)
    df = expand(spec)
    assert spec.n_design_points == 8 and len(df) == spec.n_variants == 16
    assert list(df.columns) == ["variant", "design_point", "replicate", "pantograph.static_force_N",
                                "scenario.speed_kmh", "pantograph.aero_c_N", SEED_PATH]
    for _, point in df.groupby("design_point"):  # a design point's replicates differ in their seed only
        assert point["replicate"].tolist() == [0, 1] and point[SEED_PATH].nunique() == 2
        assert point.drop(columns=["variant", "replicate", SEED_PATH]).nunique().max() == 1
    plain = expand(spec_of(spec.text[len(TINY_SWEEP):].replace("replicates = 2\n", "")))
    assert list(plain.columns) == ["variant", "pantograph.static_force_N", "scenario.speed_kmh",
                                   "pantograph.aero_c_N"]  # without replicates: the design of today
    np.testing.assert_array_equal(df["pantograph.static_force_N"].to_numpy()[::2],
                                  plain["pantograph.static_force_N"].to_numpy())


def test_without_replicates_nothing_changes():
    spec = spec_of(SPEEDS)
    assert spec.replicates is None and spec.id_columns == [] and SEED_PATH not in spec.parameters
    assert list(expand(spec).columns) == ["variant", "scenario.speed_kmh"]
    assert variant_case(spec, expand(spec).to_dict("records")[0]).catenary.irregularity is None


@pytest.mark.parametrize("body, field, words", [
    (SPEEDS + "[sampling]\nreplicates = 0\nseed = 1\n", "sampling.replicates", [">= 1", f"<= {MAX_REPLICATES}"]),
    (SPEEDS + f"[sampling]\nreplicates = {MAX_REPLICATES + 1}\nseed = 1\n", "sampling.replicates",
     [f"<= {MAX_REPLICATES}"]),
    (SPEEDS + "[sampling]\nreplicates = 2.5\nseed = 1\n", "sampling.replicates", ["integer"]),
    (SPEEDS + '[sampling]\nreplicates = "many"\nseed = 1\n', "sampling.replicates", ["integer"]),
    (SPEEDS + "[sampling]\nreplicates = 4\n", "sampling.seed", ["required with replicates", SEED_PATH]),
    (SPEEDS + "[sampling]\nreplicates = 4\nseed = -1\n", "sampling.seed", [">= 0"]),
    (SPEEDS + '[sampling]\nreplicates = 4\nseed = 1\nmethod = "lhs"\n', "sampling.method",
     ["only used with axes that have a distribution", "replicates and seed"]),
    (SPEEDS + "[sampling]\nreplicates = 4\nseed = 1\nsamples = 8\n", "sampling.samples",
     ["only used with axes that have a distribution"]),
    (SPEEDS + '[sampling]\nmethod = "lhs"\nsamples = 4\nseed = 1\n', "sampling",
     ["none has", "replicates = N"]),
    (SPEEDS + "[sampling]\nseed = 1\n", "sampling", ["none has", "replicates = N"]),
    (SPEEDS + "[sampling]\nreplicates = 4\nseed = 1\ncopies = 2\n", "sampling.copies", ["replicates"]),
    ('[[axes]]\npath = "pantograph.static_force_N"\ndistribution = "uniform"\nlow = 60.0\nhigh = 80.0\n'
     "[sampling]\nreplicates = 4\nseed = 1\n", "sampling.method", ["required with distribution axes", "samples"]),
    (SPEEDS + f'[[axes]]\npath = "{SEED_PATH}"\nvalues = [1, 2]\n[sampling]\nreplicates = 2\nseed = 1\n',
     "axes[1].path", ["set per replicate"]),
    (SPEEDS + f'[[derived]]\npath = "{SEED_PATH}"\nformula = "3"\n[sampling]\nreplicates = 2\nseed = 1\n',
     "derived[0].path", ["set per replicate"]),
    (SPEEDS + "[fixed.catenary.irregularity]\nseed = 3\n[sampling]\nreplicates = 2\nseed = 1\n",
     f"fixed.{SEED_PATH}", ["set per replicate"]),
    ('[[axes]]\npath = "scenario.speed_kmh"\nstart = 200.0\nstop = 300.0\ncount = 11\n'
     "[sampling]\nreplicates = 10\nseed = 1\n[output]\nmax_variants = 100\n", "axes",
     ["110 variants", "max_variants = 100"]),
])
def test_replicate_errors_name_file_field_value_and_allowed(body, field, words):
    e = error_of(body)
    assert e.file == "rep.toml" and e.field == field, str(e)
    assert str(e).startswith(f"rep.toml: {field} = ")
    for w in words:
        assert w in str(e), str(e)


def test_a_sweep_may_choose_the_line_seed_itself_without_replicates():
    spec = spec_of(SPEEDS + f'[[axes]]\npath = "{SEED_PATH}"\nvalues = [5, 6]\n')
    rows = expand(spec).to_dict("records")
    assert [variant_case(spec, r).catenary.irregularity.seed for r in rows] == [5, 6, 5, 6]


# --------------------------------------------------------------------------------------------------
# Running: the dataset, batch independence, resume
# --------------------------------------------------------------------------------------------------

#: compared exactly between runs: everything but the batch and the timings
_SAME = ["variant", "pantograph", "design_point", "replicate", "scenario.speed_kmh", SEED_PATH, "status", "dt_s",
         "mean_N", "std_N", "stat_max_N", "stat_min_N", "actual_max_N", "actual_min_N", "loss_of_contact_percent",
         "max_uplift_mm", "vertical_range_mm", "crit_all_pass", "crit_std_margin_N"]


@pytest.fixture(scope="module")
def replicate_runs(tmp_path_factory):
    """The same 2 design points x 3 replicates of a line with a 5 mm dropper-length tolerance (each
    replicate its own line once the engine builds lines as built), in batches of 1 and of 4 variants."""
    d = tmp_path_factory.mktemp("replicates")
    out = {}
    for size in (1, 4):
        f = d / f"size{size}.toml"
        f.write_text(TINY_SWEEP + TOLERANCE + REPLICATES + f"[execution]\nmax_batch_size = {size}\n")
        out[size] = (f, d / f"out{size}", run_sweep(f, d / f"out{size}", progress=False))
    return out


def test_the_dataset_has_the_replicate_columns(replicate_runs):
    _, out, summary = replicate_runs[4]
    assert len(summary) == 6 and (summary["status"] == "ok").all()
    assert summary["design_point"].tolist() == [0, 0, 0, 1, 1, 1]
    assert summary["replicate"].tolist() == [0, 1, 2, 0, 1, 2]
    assert summary["design_point"].dtype == np.int64 and summary[SEED_PATH].dtype == np.int64
    spec = load_sweep(replicate_runs[4][0])
    assert spec.base_case.catenary.irregularity.dropper_length_std_m == 0.005
    design = read_variants(out)
    assert list(design.columns) == ["variant", "design_point", "replicate", "scenario.speed_kmh", SEED_PATH, "batch"]
    assert summary[SEED_PATH].tolist() == design[SEED_PATH].tolist() == [
        replicate_seed(11, p, r) for p in range(2) for r in range(3)]
    man = read_manifest(out)
    assert (man["n_design_points"], man["replicates"], man["n_variants"], man["n_batches"]) == (2, 3, 6, 2)
    results = warpcat.read_results(out)
    assert len(results) == 6
    for c in ("design_point", "replicate", SEED_PATH, "batch", "mean_N", "crit_all_pass"):
        assert c in results.columns
    pd.testing.assert_frame_equal(results[["variant", "design_point", "replicate", SEED_PATH]],
                                  design[["variant", "design_point", "replicate", SEED_PATH]])


def test_a_replicate_does_not_depend_on_its_batch(replicate_runs):
    """Batches of one variant and of four: the same rows, value for value (the batch column aside)."""
    s1, s4 = replicate_runs[1][2], replicate_runs[4][2]
    assert s1["batch"].nunique() == 6 and s4["batch"].nunique() == 2
    pd.testing.assert_frame_equal(s1[_SAME], s4[_SAME])


def test_replicates_of_a_design_point_are_different_lines(replicate_runs):
    summary = replicate_runs[4][2]
    for _, point in summary.groupby("design_point"):
        assert point["std_N"].nunique() == len(point)  # a 5 mm tolerance: every seed its own line


def test_replicates_of_another_time_step_run_at_their_own(tmp_path):
    """One batch, two design points whose automatic time steps differ: each runs at its own step (a
    batch shares one step, so a replicate would otherwise take its companions' smallest)."""
    f = tmp_path / "dt.toml"
    f.write_text(TINY_SWEEP + TOLERANCE + '[[axes]]\npath = "scenario.time_step_safety"\nvalues = [0.8, 0.4]\n'
                 "[sampling]\nreplicates = 2\nseed = 3\n[execution]\nmax_batch_size = 4\n")
    summary = run_sweep(f, tmp_path / "out", progress=False)
    assert summary["batch"].nunique() == 1 and (summary["status"] == "ok").all()
    dt = summary.groupby("design_point")["dt_s"].unique()
    assert len(dt[0]) == len(dt[1]) == 1 and dt[0][0] > dt[1][0]


def test_a_replicate_does_not_depend_on_its_place_in_the_batch(replicate_runs, tmp_path):
    """All six variants in one engine batch, in reverse order: the same rows as the sweep's batches."""
    spec_file, out, summary = replicate_runs[4]
    spec = load_sweep(spec_file)
    design = read_variants(out)
    cols = ["variant", *spec.id_columns, *spec.parameters]
    rows = [{k: plain_value(v) for k, v in r.items()} for r in design[cols].to_dict("records")][::-1]
    job = BatchJob(spec=spec, batch=0, rows=rows, device="cpu", out_dir=str(tmp_path), timeseries=False,
                   meta=provenance(spec, "cpu"), dtypes={c: str(design[c].dtype) for c in spec.parameters})
    report = run_batch(job)
    assert report["n_variants"] == 6 and report["status_counts"] == {"ok": 6}
    # the batch's part alone (no manifest here, so read_summary would count no part: it reports them)
    again = pd.read_parquet(summary_part(tmp_path, 0)).sort_values(["variant", "pantograph"], kind="stable")
    again = again.reset_index(drop=True)
    pd.testing.assert_frame_equal(again[_SAME], summary[_SAME])


def test_resume_keeps_the_replicates(replicate_runs, tmp_path):
    spec_file, out, summary = replicate_runs[1]
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    for b in (2, 5):
        summary_part(copy, b).unlink()
    resumed = run_sweep(spec_file, copy, resume=True, progress=False)
    pd.testing.assert_frame_equal(resumed, summary)
    man = read_manifest(copy)
    assert man["complete"] and (man["n_design_points"], man["replicates"]) == (2, 3)


# --------------------------------------------------------------------------------------------------
# The shipped sweep
# --------------------------------------------------------------------------------------------------


def test_shipped_tolerances_sweep_parses_and_expands():
    spec = load_sweep("tolerances")
    assert spec.base_name == "benchmark-55m" and spec.replicates == 32
    assert spec.evaluation.criteria_enabled and not spec.output.timeseries
    df = expand(spec)
    assert len(df) == spec.n_variants == 5 * 3 * 32 and spec.n_design_points == 15
    assert sorted(df["scenario.speed_kmh"].unique()) == [250.0, 275.0, 300.0, 325.0, 350.0]
    std = "catenary.irregularity.dropper_length_std_m"
    assert sorted(df[std].unique()) == [0.0, 0.005, 0.01]
    assert df[SEED_PATH].nunique() == len(df)  # distinct within and across the design points
    for _, point in df.groupby("design_point"):
        assert point["replicate"].tolist() == list(range(32))
        assert point[["scenario.speed_kmh", std]].nunique().max() == 1
    perfect = df[df[std] == 0.0]
    assert len(perfect) == 5 * 32 and perfect[SEED_PATH].notna().all()  # the 0-tolerance rows carry seeds too
    case = variant_case(spec, df.to_dict("records")[-1])
    assert case.catenary.irregularity.dropper_length_std_m == 0.01
    assert case.catenary.irregularity.seed == df[SEED_PATH].iloc[-1]
