"""warpcat optimize: the CMA-ES loop on analytic functions (fake evaluator), the penalty, the
[optimize] table's errors, and runs on a tiny line: stored as a sweep, resumed after a kill to the
same best design, and no worse than a Latin hypercube of the same budget."""
import json

import numpy as np
import pandas as pd
import pytest

import warpcat
from warpcat.errors import InputError, Interrupted
from warpcat.optimize import Evaluation, cma_loop, parse_optimize, penalised, run_optimize
from warpcat.sweep.spec import parse_sweep

from .conftest import TINY_SWEEP


def _best(gens, sign=1.0):
    cands = [(sign * e.objective[i], U[i]) for U, e in gens for i in range(len(U)) if e.violation[i] == 0]
    return min(cands, key=lambda t: t[0])


def test_cma_loop_finds_the_optimum_of_a_shifted_sphere():
    opt = np.array([0.2, 0.7, 0.4, 0.9])
    gens = cma_loop(lambda g, U: Evaluation(((U - opt) ** 2).sum(axis=1), np.zeros(len(U))), 4, 800, 10, seed=3)
    assert len(gens) == 80 and all(U.shape == (10, 4) for U, _ in gens)
    f, u = _best(gens)
    np.testing.assert_allclose(u, opt, atol=1e-3)
    assert f < 1e-6


def test_cma_loop_finds_the_rosenbrock_minimum_and_maximises_with_sign():
    def rosen(U):
        x, y = -2 + 4 * U[:, 0], -2 + 4 * U[:, 1]
        return (1 - x) ** 2 + 100 * (y - x ** 2) ** 2

    gens = cma_loop(lambda g, U: Evaluation(-rosen(U), np.zeros(len(U))), 2, 2000, 10, seed=1, sign=-1.0)
    f, u = _best(gens, sign=-1.0)
    np.testing.assert_allclose(-2 + 4 * u, [1.0, 1.0], atol=1e-2)


def test_cma_loop_respects_a_constraint_and_is_deterministic():
    opt = np.array([0.2, 0.7, 0.4])

    def ev(g, U):
        np.random.random(5)  # the evaluator's own use of numpy's global state must not change the run
        return Evaluation(((U - opt) ** 2).sum(axis=1), np.maximum(0.0, 0.5 - U[:, 0]))

    gens = cma_loop(ev, 3, 600, 10, seed=3)
    f, u = _best(gens)
    np.testing.assert_allclose(u, [0.5, 0.7, 0.4], atol=2e-3)  # on the constraint's boundary
    again = cma_loop(ev, 3, 600, 10, seed=3)
    for (U1, _), (U2, _) in zip(gens, again):
        np.testing.assert_array_equal(U1, U2)
    assert not np.array_equal(cma_loop(ev, 3, 20, 10, seed=4)[0][0], gens[0][0])


def test_penalty_ranks_feasible_then_infeasible_by_violation_then_failed():
    ev = Evaluation(np.array([5.0, 1.0, 0.5, np.nan, 3.0]), np.array([0.0, 0.2, 1.0, np.nan, 0.0]))
    fit = penalised(ev, 1.0)
    assert list(np.argsort(fit)) == [4, 0, 1, 2, 3]
    fit_max = penalised(ev, -1.0)  # maximising: 5 is the best feasible
    assert list(np.argsort(fit_max)) == [0, 4, 1, 2, 3]


def tiny_optimize(speed=250.0, budget=12, population=4, samples=None, extra="", objective="std_N",
                  constraints='["crit_all_pass", "max_uplift_mm <= 100"]', seed=3) -> str:
    return TINY_SWEEP + f"""scenario.speed_kmh = {speed}
[sampling]
method = "lhs"
samples = {samples or budget}
seed = 5
[[axes]]
path = "catenary.contact_wire.tension_N"
distribution = "uniform"
low = 15000.0
high = 30000.0
[[axes]]
path = "pantograph.static_force_N"
distribution = "uniform"
low = 60.0
high = 120.0
[execution]
max_batch_size = 64
[optimize]
objective = "{objective}"
direction = "minimize"
constraints = {constraints}
budget = {budget}
population = {population}
seed = {seed}
{extra}"""


@pytest.mark.parametrize("change, field, words", [
    (dict(objective="std_kN"), "optimize.objective", ["std_kN", "std_N"]),
    (dict(objective="std_N +"), "optimize.objective", ["formula"]),
    (dict(constraints='["crit_everything_pass"]'), "optimize.constraints[0]", ["crit_all_pass"]),
    (dict(constraints='["max_uplift_mm =< 100"]'), "optimize.constraints[0]", ["<="]),
    (dict(constraints='"crit_all_pass"'), "optimize.constraints", ["list"]),
    (dict(budget=10), "optimize.budget", ["multiple of population = 4", "8"]),
    (dict(population=1), "optimize.population", [">= 2"]),
    (dict(extra='direction = "minimise"'), "optimize.direction", ["minimize", "maximize"]),
    (dict(extra='generations = 4'), "optimize.generations", ["budget", "population"]),
    (dict(extra='sigma0 = 2.0'), "optimize.sigma0", ["<= 1"]),
])
def test_bad_optimize_tables_name_the_field(change, field, words):
    text = tiny_optimize(**change)
    if "direction" in change.get("extra", ""):
        text = text.replace('direction = "minimize"\n', "")
    with pytest.raises(InputError) as e:
        parse_optimize(parse_sweep(text, "opt.toml"))
    assert e.value.field == field and e.value.file == "opt.toml"
    for w in words:
        assert w in str(e.value)


def test_grid_axes_and_normal_distributions_are_refused():
    text = tiny_optimize() + '[[axes]]\npath = "pantograph.masses_kg[0]"\nvalues = [6.0, 7.0]\n'
    with pytest.raises(InputError, match="only the axes with a distribution"):
        parse_optimize(parse_sweep(text))
    text = tiny_optimize() + ('[[axes]]\npath = "pantograph.masses_kg[0]"\ndistribution = "normal"\n'
                              'mean = 7.0\nstd = 1.0\n')
    with pytest.raises(InputError, match="needs bounds"):
        parse_optimize(parse_sweep(text))


def test_cli_bad_optimize_key_exits_2(tmp_path, capsys):
    from warpcat.cli import main

    spec = tmp_path / "opt.toml"
    spec.write_text(tiny_optimize(budget=10))
    assert main(["optimize", str(spec), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "optimize.budget" in err and "multiple of population" in err
    assert not (tmp_path / "o").exists()


def test_optimize_stores_a_sweep_and_resumes_after_a_kill_to_the_same_best(tmp_path, monkeypatch):
    spec = tmp_path / "opt.toml"
    spec.write_text(tiny_optimize())
    best = run_optimize(spec, tmp_path / "full", progress=False)
    assert best["feasible"] and best["evaluations"] == 12 and best["generations"] == 3
    res = warpcat.read_results(tmp_path / "full")
    assert len(res) == 12 and sorted(res["generation"].unique()) == [0, 1, 2]
    assert list(res["variant"]) == list(range(12)) and (res["batch"] == res["generation"]).all()
    row = res[res["variant"] == best["variant"]].iloc[0]
    assert row["std_N"] == best["std_N"] and row["crit_all_pass"] and row["max_uplift_mm"] <= 100
    ok = res[res["crit_all_pass"].astype(bool) & (res["max_uplift_mm"] <= 100)]
    assert best["std_N"] == ok["std_N"].min()
    for p, v in best["parameters"].items():
        assert row[p] == v
    assert (tmp_path / "full" / "convergence.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    import warpcat.sweep.batch as batch

    real = batch.run_batch

    def killed_in_generation_2(job, *a, **k):
        if job.batch == 2:
            raise KeyboardInterrupt
        return real(job, *a, **k)

    monkeypatch.setattr(batch, "run_batch", killed_in_generation_2)
    with pytest.raises(Interrupted, match="2 of 3 generations.*--resume"):
        run_optimize(spec, tmp_path / "killed", progress=False)
    assert json.loads((tmp_path / "killed" / "best.json").read_text())["generations"] == 2
    with pytest.raises(InputError, match="resume"):  # not without --resume
        run_optimize(spec, tmp_path / "killed", progress=False)
    monkeypatch.setattr(batch, "run_batch", real)
    calls = []
    monkeypatch.setattr(batch, "run_batch", lambda job, *a, **k: calls.append(job.batch) or real(job, *a, **k))
    resumed = run_optimize(spec, tmp_path / "killed", resume=True, progress=False)
    assert calls == [2]  # only the missing generation ran
    assert resumed == best
    pd.testing.assert_frame_equal(warpcat.read_results(tmp_path / "killed").drop(columns=["message"]),
                                  res.drop(columns=["message"]), check_like=True)


def test_optimizer_is_no_worse_than_a_latin_hypercube_of_the_same_budget(tmp_path, capsys):
    """The tiny line at 250 km/h: minimal sigma under EN 50367 (all criteria) and uplift <= 100 mm,
    48 evaluations each (CMA-ES: 6 generations of 8; LHS: the same file's [sampling], 48 samples)."""
    from warpcat.sweep import run_sweep

    spec = tmp_path / "opt.toml"
    spec.write_text(tiny_optimize(budget=48, population=8))
    best = run_optimize(spec, tmp_path / "cma", progress=False)
    lhs = run_sweep(spec, tmp_path / "lhs", progress=False)
    feasible = lhs[(lhs["status"] == "ok") & lhs["crit_all_pass"].astype(bool) & (lhs["max_uplift_mm"] <= 100)]
    assert best["feasible"] and len(feasible) and len(lhs) == 48
    with capsys.disabled():
        print(f"\nbest feasible std_N at 48 evaluations: CMA-ES {best['std_N']:.4f} N, "
              f"LHS {feasible['std_N'].min():.4f} N")
    assert best["std_N"] <= feasible["std_N"].min()


def test_the_shipped_optimize_tension_sweep_parses():
    from warpcat.sweep import load_sweep

    opt = parse_optimize(load_sweep("optimize_tension"))
    assert [a.path for a in opt.variables] == ["catenary.contact_wire.tension_N", "catenary.messenger_wire.tension_N",
                                               "pantograph.static_force_N"]
    assert opt.sweep.base_case.scenario.speed_kmh == 320.0 and opt.objective == "std_N"
    assert [c.text for c in opt.constraints] == ["crit_all_pass", "max_uplift_mm <= 100"]
    assert opt.budget == opt.sweep.sampling.samples == 320 and opt.generations == 20


# ---- robust objectives over realisations of the line as built ([sampling] replicates) ----

def test_robust_evaluation_aggregates_realisations_and_the_pass_share():
    from warpcat.optimize.robust import robust_evaluation

    f = np.array([[1.0, 2.0, 3.0, 4.0], [1.0, 1.0, 1.0, np.nan], [5.0, 5.0, 5.0, 5.0]])
    v = np.array([[0.0, 0.0, 0.0, 0.5], [0.0, 0.0, 0.0, 0.0], [0.2, 0.4, 0.0, 0.0]])
    ev, share = robust_evaluation(f, v, "q75", pass_probability=0.75)
    np.testing.assert_allclose(ev.objective, [np.quantile([1, 2, 3, 4], 0.75), np.nan, 5.0])
    np.testing.assert_allclose(share, [0.75, np.nan, 0.5])
    # design 0 meets the constraints in 3 of 4 realisations = 0.75: feasible; design 2 in 2 of 4:
    # violation = (0.75 - 0.5) + the mean violation of its failing realisations (0.3)
    np.testing.assert_allclose(ev.violation, [0.0, np.nan, 0.25 + 0.3])
    ev_all, _ = robust_evaluation(f, v, "max")  # pass_probability 1: every realisation must pass
    assert ev_all.violation[0] > 0 and ev_all.objective[0] == 4.0
    assert robust_evaluation(f[:1], v[:1], "median")[0].objective[0] == 2.5
    assert robust_evaluation(f[:1], v[:1], "mean")[0].objective[0] == 2.5
    assert robust_evaluation(f[:1], v[:1], "min")[0].objective[0] == 1.0
    from warpcat.optimize.robust import quantile_of
    assert (quantile_of("q05"), quantile_of("median"), quantile_of("max")) == (0.05, 0.5, None)
    for bad in ("q100", "q00", "q5", "p95", "average"):
        with pytest.raises(ValueError):
            quantile_of(bad)


def test_cma_with_a_robust_quantile_finds_the_sample_average_optimum_not_the_nominal_one():
    """f(x, xi) = (x - 0.9)^2 + 0.4 x xi with 16 fixed draws xi_r (common random numbers). For x > 0
    every aggregate used here commutes with the positive affine map xi -> (x - 0.9)^2 + 0.4 x xi, so
    the aggregate is (x - 0.9)^2 + 0.4 x A(xi), minimal at x* = 0.9 - 0.2 A(xi) (A: the mean, or the
    95 % quantile of the draws): CMA-ES on the aggregated values must find each closed-form optimum,
    and the robust one must lie far from the nominal one."""
    from warpcat.optimize.robust import robust_evaluation

    xi = np.random.default_rng(7).standard_normal(16)
    found = {}
    for aggregate, A in (("q95", np.quantile(xi, 0.95)), ("mean", xi.mean())):
        def ev(g, U, aggregate=aggregate):
            f = (U[:, :1] - 0.9) ** 2 + 0.4 * U[:, :1] * xi[None, :]
            return robust_evaluation(f, np.zeros_like(f), aggregate)[0]

        _, u = _best(cma_loop(ev, 1, 400, 8, seed=2))
        want = 0.9 - 0.2 * A
        assert 0 < want < 1
        assert abs(u[0] - want) < 2e-3, (aggregate, u, want)
        found[aggregate] = u[0]
    gap = 0.2 * (np.quantile(xi, 0.95) - xi.mean())  # 0.19 for these draws: 95 times the tolerance above
    assert gap > 50 * 2e-3 and found["mean"] - found["q95"] == pytest.approx(gap, abs=4e-3)  # robust is not nominal


@pytest.mark.parametrize("sampling, extra, field, words", [
    ("", 'aggregate = "q95"', "optimize.aggregate", ["replicates"]),
    ("", "pass_probability = 0.9", "optimize.pass_probability", ["replicates"]),
    ("replicates = 3\n", "", "optimize.aggregate", ["required", "q95"]),
    ("replicates = 3\n", 'aggregate = "q100"', "optimize.aggregate", ["01 to 99"]),
    ("replicates = 3\n", 'aggregate = "p95"', "optimize.aggregate", ["median"]),
    ("replicates = 3\n", 'aggregate = "q95"\npass_probability = 0.0', "optimize.pass_probability", ["> 0"]),
])
def test_bad_robust_keys_name_the_field(sampling, extra, field, words):
    text = tiny_optimize(extra=extra).replace("seed = 5\n", "seed = 5\n" + sampling)
    with pytest.raises(InputError) as e:
        parse_optimize(parse_sweep(text, "opt.toml"))
    assert e.value.field == field
    for w in words:
        assert w in str(e.value)


def test_robust_optimize_runs_the_same_realisations_for_every_design_and_aggregates_them(tmp_path):
    """The tiny line with a 5 mm dropper-length tolerance, 3 realisations per design, the 95 % quantile
    of Fm + 3 sigma: best.json must be the design whose quantile, recomputed here from the stored
    summary, is the smallest among the designs that pass in every realisation."""
    text = tiny_optimize(budget=8, population=4, objective="mean_N + 3 * std_N",
                         extra='aggregate = "q95"').replace(
        "seed = 5\n", "seed = 5\nreplicates = 3\n").replace(
        "[sampling]", "catenary.irregularity.dropper_length_std_m = 0.005\n[sampling]")
    spec = tmp_path / "robust.toml"
    spec.write_text(text)
    best = run_optimize(spec, tmp_path / "r", progress=False)
    res = warpcat.read_results(tmp_path / "r")
    assert len(res) == 8 * 3 and best["evaluations"] == 8 and best["runs"] == 24 and best["replicates"] == 3
    assert list(res["variant"]) == list(range(24))
    assert (res["variant"] == res["design_point"] * 3 + res["replicate"]).all()
    seeds = res.groupby("replicate")["catenary.irregularity.seed"].nunique()
    assert (seeds == 1).all() and res["catenary.irregularity.seed"].nunique() == 3  # common random numbers
    assert res.groupby("design_point")["mean_N"].nunique().max() == 3  # the realisations differ
    per = res.assign(obj=res["mean_N"] + 3 * res["std_N"],
                     ok=res["crit_all_pass"].astype(bool) & (res["max_uplift_mm"] <= 100))
    agg = per.groupby("design_point").agg(q=("obj", lambda s: np.quantile(s, 0.95)), ok=("ok", "all"))
    assert best["feasible"] and agg["ok"].any()
    want = agg[agg["ok"]]["q"]
    assert best["design_point"] == int(want.idxmin())
    assert best["mean_N + 3 * std_N"] == pytest.approx(want.min(), rel=1e-12)
    assert "catenary.irregularity.seed" not in best["parameters"]


def test_the_shipped_robust_optimize_sweep_parses():
    from warpcat.sweep import load_sweep

    opt = parse_optimize(load_sweep("optimize_tension_robust"))
    assert opt.replicates == 16 and opt.aggregate == "q95" and opt.pass_probability == 0.9
    assert opt.sweep.base_case.catenary.irregularity.dropper_length_std_m == 0.005
    assert opt.generations == 10 and opt.population * opt.replicates <= opt.sweep.execution.max_batch_size
