"""Saltelli designs and Sobol' indices: the design of ``[sampling] method = "saltelli"``, the indices of
:func:`warpcat.sobol_indices` checked on the Ishigami function through the same design -> indices code
path, failed variants, grid points, and ``warpcat report`` of a tiny Saltelli sweep."""
import numpy as np
import pandas as pd
import pytest

import warpcat
from warpcat.errors import InputError
from warpcat.sweep.design import variants_table
from warpcat.sweep.spec import parse_sweep

from .conftest import TINY_SWEEP

#: three random axes of the tiny line, mapped affinely onto [-pi, pi] for the Ishigami function
AXES = {"catenary.contact_wire.tension_N": (18000.0, 26000.0), "pantograph.static_force_N": (60.0, 90.0),
        "pantograph.masses_kg[0]": (6.0, 9.0)}
#: Ishigami (a = 7, b = 0.1): analytic first-order and total indices of x1, x2, x3
S1_TRUE = (0.3139, 0.4424, 0.0)
ST_TRUE = (0.5576, 0.4424, 0.2437)


def saltelli_text(n: int, axes=AXES, extra: str = "", seed: int = 7) -> str:
    text = TINY_SWEEP + f'[sampling]\nmethod = "saltelli"\nsamples = {n}\nseed = {seed}\n'
    for path, (lo, hi) in axes.items():
        text += f'[[axes]]\npath = "{path}"\ndistribution = "uniform"\nlow = {lo}\nhigh = {hi}\n'
    return text + extra


def ishigami_results(spec) -> pd.DataFrame:
    """A summary whose std_N column is Ishigami at the design's parameters (mapped onto [-pi, pi])."""
    d = variants_table(spec)
    x = [-np.pi + 2 * np.pi * (d[p] - lo) / (hi - lo) for p, (lo, hi) in AXES.items()]
    y = np.sin(x[0]) + 7.0 * np.sin(x[1]) ** 2 + 0.1 * x[2] ** 4 * np.sin(x[0])
    return pd.DataFrame({"variant": d["variant"], "pantograph": 0, "status": "ok", "std_N": y.to_numpy()})


def test_saltelli_design_has_n_times_2d_plus_2_points_in_salib_order():
    spec = parse_sweep(saltelli_text(8))
    assert spec.sampling.points == 8 * (2 * 3 + 2) and spec.n_variants == 64
    d = variants_table(spec)
    assert list(d["variant"]) == list(range(64))
    X = d[list(AXES)].to_numpy()
    # block j: A_j, AB_j,i (A_j with column i of B_j), BA_j,i, B_j
    for j in range(8):
        blk = X[8 * j: 8 * j + 8]
        A, B = blk[0], blk[7]
        for i in range(3):
            ab = A.copy()
            ab[i] = B[i]
            np.testing.assert_array_equal(blk[1 + i], ab)
    assert variants_table(parse_sweep(saltelli_text(8))).equals(d)  # deterministic
    assert not variants_table(parse_sweep(saltelli_text(8, seed=8))).equals(d)


@pytest.mark.parametrize("text, field, words", [
    (saltelli_text(12), "sampling.samples", ["power of 2", "8", "16"]),
    (saltelli_text(8, {"pantograph.static_force_N": (60.0, 90.0)}), "sampling.method", ["at least 2", "lhs"]),
    (TINY_SWEEP + '[sampling]\nmethod = "lhs"\nsamples = 4\nseed = 1\nscramble = false\n'
     '[[axes]]\npath = "pantograph.static_force_N"\ndistribution = "uniform"\nlow = 60.0\nhigh = 90.0\n',
     "sampling.scramble", ["sobol", "saltelli"]),
])
def test_saltelli_input_errors(text, field, words):
    with pytest.raises(InputError) as e:
        parse_sweep(text)
    assert e.value.field == field
    for w in words:
        assert w in str(e.value)


def test_ishigami_indices_lie_within_the_bootstrap_intervals():
    spec = parse_sweep(saltelli_text(1024))
    out = warpcat.sobol_indices(ishigami_results(spec), spec, seed=1)
    assert list(out.columns[:6]) == ["parameter", "statistic", "S1", "S1_conf", "ST", "ST_conf"]
    assert list(out["parameter"]) == list(AXES) and set(out["statistic"]) == {"std_N"}
    assert (out["n_base"] == 1024).all() and (out["n_dropped"] == 0).all()
    for j in range(3):
        r = out.iloc[j]
        assert abs(r["S1"] - S1_TRUE[j]) <= r["S1_conf"], (j, r["S1"], r["S1_conf"])
        assert abs(r["ST"] - ST_TRUE[j]) <= r["ST_conf"], (j, r["ST"], r["ST_conf"])
    # the intervals are informative at N = 1024 (not so wide that anything lies inside)
    assert (out["S1_conf"] < 0.07).all() and (out["ST_conf"] < 0.1).all()


def test_a_failed_variant_drops_its_whole_block():
    spec = parse_sweep(saltelli_text(256))
    res = ishigami_results(spec)
    full = warpcat.sobol_indices(res, spec, seed=1)
    res.loc[res["variant"] == 8 * 5 + 2, "status"] = "engine_error"   # block of base point 5
    res.loc[res["variant"] == 8 * 9, "std_N"] = np.nan                 # block of base point 9
    out = warpcat.sobol_indices(res, spec, seed=1)
    assert (out["n_base"] == 254).all() and (out["n_dropped"] == 2).all()
    # the same estimator on the 254 complete blocks (SALib directly), not just "something close"
    from SALib.analyze import sobol as salib_sobol

    Y = res["std_N"].to_numpy().reshape(256, 8)
    keep = np.ones(256, bool)
    keep[[5, 9]] = False
    ref = salib_sobol.analyze({"num_vars": 3, "names": list(AXES), "bounds": [[0, 1]] * 3}, Y[keep].ravel(),
                              num_resamples=1000, seed=1)
    np.testing.assert_allclose(out["S1"], ref["S1"])
    np.testing.assert_allclose(out["ST"], ref["ST"])
    assert not np.allclose(out["S1"], full["S1"])


def test_too_few_complete_blocks_is_refused():
    spec = parse_sweep(saltelli_text(4))
    res = ishigami_results(spec)
    res.loc[res["variant"] == 0, "status"] = "statics_failed"
    with pytest.raises(ValueError, match="3 of 4 base points"):
        warpcat.sobol_indices(res, spec)


def test_grid_axes_give_indices_per_grid_point():
    axes = dict(list(AXES.items())[:2])
    spec = parse_sweep(saltelli_text(64, axes, '[[axes]]\npath = "scenario.speed_kmh"\nvalues = [250.0, 300.0]\n'))
    d = variants_table(spec)
    # speed 250: only the tension matters; speed 300: only the static force
    x1 = d["catenary.contact_wire.tension_N"] / 1000.0
    x2 = d["pantograph.static_force_N"]
    y = np.where(d["scenario.speed_kmh"] == 250.0, x1, x2)
    res = pd.DataFrame({"variant": d["variant"], "status": "ok", "mean_N": y})
    out = warpcat.sobol_indices(res, spec, statistics=["mean_N"])
    assert set(out["scenario.speed_kmh"]) == {250.0, 300.0}
    st = out.set_index(["scenario.speed_kmh", "parameter"])["ST"]
    assert st[(250.0, "catenary.contact_wire.tension_N")] > 0.99 and st[(250.0, "pantograph.static_force_N")] < 1e-9
    assert st[(300.0, "pantograph.static_force_N")] > 0.99 and st[(300.0, "catenary.contact_wire.tension_N")] < 1e-9


def test_report_of_a_saltelli_sweep_writes_sobol_csv_and_figure(tmp_path):
    from warpcat.report import make_report
    from warpcat.sweep import run_sweep

    spec = parse_sweep(saltelli_text(4, dict(list(AXES.items())[:2]), "[execution]\nmax_batch_size = 24\n"),
                       str(tmp_path / "salt.toml"))
    run_sweep(spec, tmp_path / "sweep", progress=False)
    paths = make_report(tmp_path / "sweep", tmp_path / "report")
    names = [p.name for p in paths]
    assert "sobol.png" in names and "sobol.csv" in names
    assert (tmp_path / "report" / "sobol.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    csv = pd.read_csv(tmp_path / "report" / "sobol.csv")
    assert list(csv.columns[:6]) == ["parameter", "statistic", "S1", "S1_conf", "ST", "ST_conf"]
    direct = warpcat.sobol_indices(warpcat.read_results(tmp_path / "sweep"), tmp_path / "sweep")
    assert len(csv) == len(direct) == 2 * direct["statistic"].nunique()
    np.testing.assert_allclose(csv["ST"].to_numpy(float), direct["ST"].to_numpy(float), equal_nan=True)
    assert "Sobol" in (tmp_path / "report" / "index.html").read_text()
