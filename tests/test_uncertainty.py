"""``warpcat validate CASE --uncertainty``: the band machinery on known distributions, the CLI, the JSON, and
one tiny real run (a shortened EN 50318 line, 1 m elements, a few samples)."""
import json

import numpy as np
import pytest

import warpcat
from warpcat.cli import main
from warpcat.uncertainty import (Uncertain, band_of, design, drivers, format_uncertainty, inside, overrides,
                                 rank_importance, reference_targets, total_indices, uncertain_parameters,
                                 uncertainty, uncertainty_as_json)

SHORT = ["--spans", "4", "--set", "evaluation.analysis_spans=[2, 3]", "--set", "scenario.element_length_m=1.0"]


def short_en50318():
    return warpcat.load_case("en50318-2002").with_overrides(
        {"catenary.spans": 4, "evaluation.analysis_spans": [2, 3], "scenario.element_length_m": 1.0,
         "case.speeds_kmh": [250.0]})


# --- the band machinery on statistics of known distribution ------------------------------------


@pytest.mark.parametrize("method", ["lhs", "sobol"])
def test_band_of_a_uniform_parameter_matches_its_analytic_quantiles(method):
    # a statistic equal to a parameter drawn uniformly in [80, 120]: quantiles 82, 100, 118
    u = design(3, 2048, method, seed=1)
    y = 80.0 + 40.0 * u[:, 0]
    p5, p50, p95 = band_of(y)
    assert (p5, p50, p95) == pytest.approx((82.0, 100.0, 118.0), abs=0.1)
    assert inside(100.0, p5, p95) and not inside(121.0, p5, p95) and not inside(81.0, p5, p95)


def test_band_of_a_sum_of_two_uniforms_matches_the_triangular_quantiles():
    # y = a + b, a and b uniform in [0, 1]: triangular on [0, 2]; P(y <= q) = q^2 / 2 below 1
    u = design(2, 4096, "lhs", seed=2)
    p5, p50, p95 = band_of(u[:, 0] + u[:, 1])
    q5 = np.sqrt(2 * 0.05)
    # the sampling error of a 95 % quantile of 4096 values is sqrt(0.05 * 0.95 / 4096) / f(q) = 0.011 here: 4 of them
    assert (p5, p50, p95) == pytest.approx((q5, 1.0, 2 - q5), abs=0.045)


def test_band_leaves_out_failed_runs_and_a_range_is_inside_when_it_overlaps():
    assert band_of([1.0, np.nan, 3.0]) == pytest.approx((1.1, 2.0, 2.9))
    assert all(np.isnan(band_of([np.nan, np.nan])))
    assert inside([0.0, 1.5], 1.0, 2.0) and inside([1.2, 1.3], 1.0, 2.0) and not inside([2.1, 3.0], 1.0, 2.0)
    assert inside(None, 1.0, 2.0) is None and inside(1.5, np.nan, 2.0) is None


def test_rank_importance_finds_the_parameter_that_drives_a_statistic():
    u = design(3, 512, "lhs", seed=3)
    y = np.exp(3 * u[:, 1]) + 0.1 * u[:, 2]   # monotone, nonlinear in x1; x0 plays no part
    score = rank_importance(u, y)
    assert score[1] > 0.95 and score[0] < 0.02
    assert [n for n, _ in drivers(["x0", "x1", "x2"], score, top=2)] == ["x1", "x2"]
    assert np.isnan(rank_importance(u, np.ones(len(u)))).all()   # a constant statistic has no drivers


def test_total_indices_of_a_saltelli_design_match_the_analytic_values():
    # y = x0 + 2 x1 on the unit square: Var = 1/12 + 4/12, ST = (0.2, 0.8); x2 has ST 0
    u = design(3, 1024, "saltelli", seed=4)
    assert u.shape == (1024 * 5, 3)
    st = total_indices(u[:, 0] + 2 * u[:, 1], 3)
    assert st == pytest.approx([0.2, 0.8, 0.0], abs=0.05)
    y = u[:, 0].copy()
    y[3] = np.nan
    assert np.isnan(total_indices(y, 3)).all()   # the scheme needs every run


# --- parameters, overrides, references ---------------------------------------------------------


def test_uncertain_parameters_are_the_tagged_values_within_20_percent():
    case = warpcat.load_case("en50318-2002")
    params = {p.path: p for p in uncertain_parameters(case)}
    assert "catenary.contact_wire.tension_N" not in params   # M: not varied
    p = params["pantograph.masses_kg[0]"]
    assert (p.nominal, p.low, p.high) == pytest.approx((7.2, 5.76, 8.64))
    assert "+-20 %" in p.source


def test_overrides_merge_list_elements_and_leave_the_others():
    case = warpcat.load_case("en50318-2002")
    params = [Uncertain("pantograph.masses_kg[1]", "S/M", 15.0, 12, 18, ""),
              Uncertain("pantograph.masses_kg[0]", "S/M", 7.2, 5, 9, ""),
              Uncertain("catenary.contact_wire.EI_N_m2", "S", 195.0, 150, 230, "")]
    assert overrides(case, params, [16.0, 7.0, 200.0]) == {
        "pantograph.masses_kg": [7.0, 16.0], "catenary.contact_wire.EI_N_m2": 200.0}


def test_reference_targets_of_wuguang_hold_catmos_and_the_measured_uplifts():
    targets = reference_targets(warpcat.load_case("wuguang"))
    kinds = {(t[2], t[8]) for t in targets}
    assert ("front", "CATMOS") in kinds and ("rear", "measured at 345.7 km/h") in kinds
    measured = [t[7] for t in targets if t[8].startswith("measured")]
    assert sorted(measured) == pytest.approx(sorted([64.243, 75.177, 74.447, 52.202]))
    sigma = [t for t in targets if t[8] == "CATMOS" and t[3] == "std_N"]
    assert [t[7] for t in sigma] == [32.7, 40.5]


# --- a tiny real run -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def tiny():
    return uncertainty(short_en50318(), samples=8, seed=0)


def test_tiny_run_gives_a_band_around_the_nominal_value_of_every_statistic(tiny):
    assert tiny.samples == 8 and tiny.method == "lhs" and tiny.measure == "rho^2"
    assert len(tiny.bands) == 8   # every statistic at 250 km/h
    nominal = warpcat.evaluate(warpcat.simulate(short_en50318(), 250.0)).iloc[0]
    for b in tiny.bands:
        assert b.n == 8 and b.p5 <= b.p50 <= b.p95
        assert b.kind == "range" and b.inside == inside(b.reference, b.p5, b.p95)
    std = next(b for b in tiny.bands if b.statistic == "standard deviation")
    assert std.nominal == pytest.approx(float(nominal["std_N"]), abs=1e-6)
    assert std.p95 - std.p5 > 0.1   # +-20 % on 16 parameters moves sigma
    assert std.drivers and all(0 <= s <= 1 for _, s in std.drivers)


def test_tiny_saltelli_run_ranks_the_drivers_by_total_index():
    only = ["pantograph.masses_kg[0]", "catenary.supports.steady_arm_mass_kg"]
    res = uncertainty(short_en50318(), samples=4, method="saltelli", only=only, batch=5)  # 17 runs in 4 batches
    assert res.samples == 4 * (2 + 2) and res.measure == "ST" and sorted(p.path for p in res.parameters) == sorted(only)
    std = next(b for b in res.bands if b.statistic == "standard deviation")
    assert std.n == 16 and std.p5 < std.p95
    # the head mass moves sigma (test_validation: a heavier head raises it); its total index leads
    assert std.drivers[0][0] == "pantograph.masses_kg[0]"


def test_json_of_the_tiny_run(tiny):
    doc = json.loads(json.dumps(uncertainty_as_json(tiny)))
    assert doc["case"] == "en50318-2002" and doc["importance_measure"] == "rho^2"
    assert doc["quantiles"] == [0.05, 0.5, 0.95]
    assert len(doc["parameters"]) == 16 and {"path", "low", "high", "source"} <= set(doc["parameters"][0])
    b = doc["bands"][1]
    assert {"statistic", "p5", "p50", "p95", "reference", "inside", "drivers", "nominal"} <= set(b)
    assert b["statistic"] == "standard deviation" and b["reference"] == [26.0, 31.0]


# --- the command line --------------------------------------------------------------------------------


def test_cli_refuses_too_few_samples(capsys):
    assert main(["validate", "en50318-2002", "--uncertainty", "--samples", "0"]) == 2
    err = capsys.readouterr().err
    assert "--samples" in err and ">= 8" in err


@pytest.mark.parametrize("args, flag", [
    (["--uncertainty", "--method", "grid"], "--method"),
    (["--uncertainty", "--rel-change", "1.5"], "--rel-change"),
    (["--uncertainty", "--sensitivity"], "--sensitivity"),
    (["--samples", "16"], "--samples"),
    (["--sensitivity", "--seed", "3"], "--seed"),
])
def test_cli_refuses_bad_options(args, flag, capsys):
    assert main(["validate", "en50318-2002", *args]) == 2
    assert flag in capsys.readouterr().err


def test_cli_refuses_an_existing_json_before_running(tmp_path, capsys):
    out = tmp_path / "u.json"
    out.write_text("{}")
    assert main(["validate", "en50318-2002", "--uncertainty", "--samples", "8", "--json", str(out)]) == 2
    assert "--json" in capsys.readouterr().err and out.read_text() == "{}"


def test_cli_tiny_run_writes_the_table_and_the_json(tmp_path, capsys):
    out = tmp_path / "u.json"
    rc = main(["validate", "en50318-2002", *SHORT, "--set", "case.speeds_kmh=[250.0]", "--uncertainty",
               "--samples", "8", "--json", str(out)])
    cap = capsys.readouterr()
    doc = json.loads(out.read_text())
    assert rc == (0 if all(b["inside"] is not False for b in doc["bands"]) else 1)
    assert "below 256" in cap.err and "references inside the band" in cap.out and "p95" in cap.out
    assert doc["samples"] == 8 and len(doc["bands"]) == 8


# --- the checkpoint of a long run --------------------------------------------------------------------


def _bands(res):
    return [(b.statistic, b.nominal, b.p5, b.p50, b.p95, b.n) for b in res.bands]


def test_a_killed_run_resumed_from_its_checkpoint_gives_the_uninterrupted_result(tmp_path, monkeypatch):
    # 8 samples and the nominal run in batches of 3: three engine batches
    whole = uncertainty(short_en50318(), samples=8, batch=3)
    ck = tmp_path / "ck"
    calls = []
    simulate = warpcat.simulate

    def killed_at_the_second_batch(*args, **kwargs):
        calls.append(len(args[0]))
        if len(calls) == 2:
            raise KeyboardInterrupt
        return simulate(*args, **kwargs)

    monkeypatch.setattr(warpcat, "simulate", killed_at_the_second_batch)
    with pytest.raises(KeyboardInterrupt):
        uncertainty(short_en50318(), samples=8, batch=3, checkpoint=ck)
    assert sorted(p.name for p in ck.iterdir()) == ["checkpoint.json", "speed-250-batch-00000.parquet"]

    calls.clear()
    monkeypatch.setattr(warpcat, "simulate", lambda *a, **k: calls.append(len(a[0])) or simulate(*a, **k))
    resumed = uncertainty(short_en50318(), samples=8, batch=3, checkpoint=ck)
    assert calls == [3, 3]   # only the two batches still missing ran
    assert _bands(resumed) == _bands(whole)   # bit for bit
    assert resumed.checkpoint["batches_reused"] == 1 and resumed.checkpoint["batches_run"] == 2
    assert len(resumed.checkpoint["git_commits"]) >= 1

    calls.clear()
    again = uncertainty(short_en50318(), samples=8, batch=3, checkpoint=ck)
    assert calls == [] and _bands(again) == _bands(whole) and again.checkpoint["batches_reused"] == 3
    assert "checkpoint " in format_uncertainty(again)
    assert json.loads(json.dumps(uncertainty_as_json(again)))["checkpoint"]["batches_reused"] == 3


def _identity(**change):
    from warpcat.uncertainty_checkpoint import identity

    case = short_en50318()
    params = uncertain_parameters(case)[:2]
    values = np.array([[p.low, p.high] for p in params]).T
    ident = identity(case, params, values, [250.0], 3, "cpu", "lhs", 0)
    ident.update(change)
    return ident


def test_a_checkpoint_of_another_run_is_refused_naming_what_differs(tmp_path):
    from warpcat.errors import InputError
    from warpcat.uncertainty_checkpoint import Checkpoint

    Checkpoint.open(tmp_path / "ck", _identity())
    before = sorted(p.name for p in (tmp_path / "ck").iterdir())
    Checkpoint.open(tmp_path / "ck", _identity())   # the same run: continued
    for change, said in [(dict(seed=1, values_sha256="0" * 64), "seed: 0 there, 1 now"),
                         (dict(batch=16), "batch: 3 there, 16 now"),
                         (dict(device="cuda:0"), 'device: "cpu" there, "cuda:0" now'),
                         (dict(case_sha256="f" * 64), "case_sha256")]:
        with pytest.raises(InputError) as e:
            Checkpoint.open(tmp_path / "ck", _identity(**change))
        assert e.value.field == "checkpoint" and said in str(e.value) and "another directory" in str(e.value)
    assert sorted(p.name for p in (tmp_path / "ck").iterdir()) == before


def test_a_checkpoint_directory_that_holds_other_files_is_refused(tmp_path):
    from warpcat.errors import InputError
    from warpcat.uncertainty_checkpoint import Checkpoint

    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("keep")
    stray = tmp_path / "stray"
    stray.mkdir()
    (stray / "speed-250-batch-00000.parquet").write_bytes(b"")
    a_file = tmp_path / "file"
    a_file.write_text("x")
    for path, said in [(foreign, "notes.txt"), (stray, "without its checkpoint.json"), (a_file, "this is a file")]:
        with pytest.raises(InputError) as e:
            Checkpoint.open(path, _identity())
        assert said in str(e.value) and e.value.field == "checkpoint"
    assert (foreign / "notes.txt").read_text() == "keep" and sorted(p.name for p in foreign.iterdir()) == ["notes.txt"]
    # what a write killed before the marker was in place leaves: a temporary file of warpcat's own
    killed = tmp_path / "killed"
    killed.mkdir()
    (killed / ".checkpoint.json.abc123.tmp").write_text("{")
    assert Checkpoint.open(killed, _identity()).path == killed and (killed / "checkpoint.json").exists()


def test_an_unreadable_batch_file_is_named_with_what_to_do(tmp_path):
    from warpcat.errors import InputError
    from warpcat.uncertainty_checkpoint import Checkpoint

    ck = Checkpoint.open(tmp_path / "ck", _identity())
    ck.batch_path(250.0, 0).write_bytes(b"not parquet")
    with pytest.raises(InputError) as e:
        ck.load(250.0, 0)
    assert "speed-250-batch-00000.parquet" in str(e.value) and "delete it" in str(e.value)
    assert ck.load(250.0, 1) is None


def test_the_api_and_the_cli_refuse_a_bad_batch_and_a_checkpoint_without_uncertainty(tmp_path, capsys):
    from warpcat.errors import InputError

    for bad in (0, 2.5, True):
        with pytest.raises(InputError, match="batch"):
            uncertainty(short_en50318(), samples=8, batch=bad)
    assert main(["validate", "en50318-2002", "--checkpoint", str(tmp_path / "ck")]) == 2
    assert "--checkpoint" in capsys.readouterr().err and not (tmp_path / "ck").exists()
    assert main(["validate", "en50318-2002", "--uncertainty", "--samples", "8", "--batch", "0"]) == 2
    assert "--batch" in capsys.readouterr().err


def test_the_progress_of_the_batches_runs_once_from_zero_to_the_whole_design():
    from warpcat.uncertainty import _batch_progress

    seen = []
    for_batch = _batch_progress(lambda done, total: seen.append((done, total)), 3)
    for j, steps in enumerate((1000, 990, 1010)):   # each batch steps with its own time step
        report = for_batch(j)
        for done in (0, steps // 2, steps):
            report(done, steps)
    done = [d for d, _ in seen]
    assert {t for _, t in seen} == {3000} and done == sorted(done) and done[0] == 0 and done[-1] == 3000
    assert _batch_progress(None, 3)(0) is None
