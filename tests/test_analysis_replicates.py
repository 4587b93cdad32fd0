"""aggregate_replicates and the Wilson score interval, on synthetic summaries with known answers."""
import math

import numpy as np
import pandas as pd
import pytest

import warpcat
from warpcat.analysis import aggregate_replicates, wilson_interval
from warpcat.analysis.replicates import criterion_columns, parameter_columns, statistic_columns

Z95 = 1.959963984540054  # the 97.5 % quantile of the standard normal distribution


def wilson_reference(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson interval written as the roots of the quadratic in p (Wilson 1927):
    (2k + z² ∓ z sqrt(z² + 4k(n - k)/n)) / (2(n + z²))."""
    root = z * math.sqrt(z * z + 4.0 * k * (n - k) / n)
    return (2 * k + z * z - root) / (2 * (n + z * z)), (2 * k + z * z + root) / (2 * (n + z * z))


@pytest.mark.parametrize("k, n, published", [
    (0, 10, (0.0, 0.2775)),      # e.g. Brown, Cai & DasGupta (2001); Newcombe (1998)
    (5, 10, (0.2366, 0.7634)),
    (10, 10, (0.7225, 1.0)),
    (3, 32, None),
    (1, 1, None),
    (17, 400, None),
])
def test_wilson_interval_against_the_closed_formula_and_published_values(k, n, published):
    lo, hi = wilson_interval(k, n)
    ref_lo, ref_hi = wilson_reference(k, n)
    assert float(lo) == pytest.approx(ref_lo, abs=1e-12)
    assert float(hi) == pytest.approx(ref_hi, abs=1e-12)
    assert 0.0 <= lo <= k / n <= hi <= 1.0
    if published is not None:
        assert (round(float(lo), 4), round(float(hi), 4)) == published
    if k == 0:
        assert lo == 0.0
    if k == n:
        assert hi == 1.0


def test_wilson_interval_vectorised_levels_and_refusals():
    lo, hi = wilson_interval([0, 5, 10, 3], [10, 10, 10, 32])
    assert lo.shape == hi.shape == (4,)
    assert hi[3] == pytest.approx(wilson_reference(3, 32)[1], abs=1e-12)
    lo99, hi99 = wilson_interval(3, 32, level=0.99)
    assert lo99 == pytest.approx(wilson_reference(3, 32, z=2.5758293035489004)[0], abs=1e-12)
    assert lo99 < lo[3] and hi99 > hi[3]  # wider at 99 %
    nan_lo, nan_hi = wilson_interval(0, 0)
    assert np.isnan(nan_lo) and np.isnan(nan_hi)
    with pytest.raises(ValueError, match="level"):
        wilson_interval(1, 2, level=1.0)
    with pytest.raises(ValueError, match="passed"):
        wilson_interval(3, 2)


def synthetic_summary() -> pd.DataFrame:
    """Two design points x 21 replicates + one failed replicate each, two pantographs.

    std_N of the ok replicates of point p, pantograph q: 100 p + 10 q + (0, 1, ..., 20) in a shuffled
    order (mean 100 p + 10 q + 10, linear 5 % / 95 % quantiles at +1 and +19); the criteria: the first
    k = 3 + 10 p ok replicates (in replicate order) meet crit_all_pass, the rest do not."""
    rng = np.random.default_rng(4)
    rows = []
    for p, speed in enumerate((250.0, 300.0)):
        order = rng.permutation(21)
        for r in range(22):
            for q in (0, 1):
                failed = r == 7
                i = r if r < 7 else r - 1
                rows.append({
                    "variant": 22 * p + r, "pantograph": q, "batch": p, "design_point": p, "replicate": r,
                    "scenario.speed_kmh": speed, "catenary.irregularity.seed": 1000 * p + r,
                    "status": "unstable" if failed else "ok", "status_code": 1 if failed else 0,
                    "dt_s": 1e-4, "speed_kmh": speed,
                    "std_N": np.nan if failed else 100.0 * p + 10.0 * q + float(order[i]),
                    "mean_N": np.nan if failed else 150.0,
                    "crit_std_margin_N": np.nan if failed else 5.0 - q,
                    "crit_all_pass": pd.NA if failed else i < 3 + 10 * p,
                    "crit_std_pass": pd.NA if failed else True,
                })
    df = pd.DataFrame(rows)
    for c in ("crit_all_pass", "crit_std_pass"):
        df[c] = df[c].astype("boolean")
    return df


def test_columns_of_a_summary_are_classified():
    df = synthetic_summary()
    assert parameter_columns(df) == ["scenario.speed_kmh"]
    assert statistic_columns(df, ["scenario.speed_kmh"]) == ["std_N", "mean_N", "crit_std_margin_N"]
    assert criterion_columns(df) == ["crit_all_pass", "crit_std_pass"]


def test_aggregate_replicates_of_a_synthetic_summary():
    agg = aggregate_replicates(synthetic_summary())
    assert len(agg) == 4 and agg["design_point"].tolist() == [0, 0, 1, 1] and agg["pantograph"].tolist() == [0, 1, 0, 1]
    assert agg["scenario.speed_kmh"].tolist() == [250.0, 250.0, 300.0, 300.0]
    assert "catenary.irregularity.seed" not in agg.columns and "variant" not in agg.columns
    assert agg["replicates"].tolist() == [22] * 4
    assert agg["ok"].tolist() == [21] * 4 and agg["failed"].tolist() == [1] * 4  # counted, not dropped
    offset = np.array([0.0, 10.0, 100.0, 110.0])
    np.testing.assert_allclose(agg["std_N_mean"], offset + 10.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(agg["std_N_q05"], offset + 1.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(agg["std_N_q95"], offset + 19.0, rtol=0, atol=1e-12)
    assert agg["mean_N_q05"].tolist() == [150.0] * 4
    assert agg["crit_std_margin_N_mean"].tolist() == [5.0, 4.0, 5.0, 4.0]
    # pass probabilities over the 21 evaluated replicates, with their Wilson intervals
    assert agg["passed_all"].tolist() == [3, 3, 13, 13]
    np.testing.assert_allclose(agg["p_all"], [3 / 21, 3 / 21, 13 / 21, 13 / 21], rtol=0, atol=1e-15)
    for k, lo, hi in zip(agg["passed_all"], agg["p_all_lo"], agg["p_all_hi"]):
        ref = wilson_reference(int(k), 21)
        assert lo == pytest.approx(ref[0], abs=1e-12) and hi == pytest.approx(ref[1], abs=1e-12)
    assert agg["p_std"].tolist() == [1.0] * 4 and agg["p_std_hi"].tolist() == [1.0] * 4
    assert agg["p_std_lo"].tolist() == pytest.approx([wilson_reference(21, 21)[0]] * 4, abs=1e-12)
    # the public wrapper gives the same table
    pd.testing.assert_frame_equal(warpcat.aggregate_replicates(synthetic_summary()), agg)


def test_aggregate_replicates_when_every_replicate_failed_and_bad_input():
    df = synthetic_summary()
    df.loc[df["design_point"] == 1, "status"] = "statics_failed"
    agg = aggregate_replicates(df)
    last = agg[agg["design_point"] == 1]
    assert last["ok"].tolist() == [0, 0] and last["failed"].tolist() == [22, 22]
    assert last["std_N_mean"].isna().all() and last["p_all"].isna().all() and last["p_all_lo"].isna().all()
    with pytest.raises(ValueError, match="design_point"):
        aggregate_replicates(df.drop(columns=["design_point"]))
    bad = synthetic_summary()
    bad.loc[3, "scenario.speed_kmh"] = 260.0
    with pytest.raises(ValueError, match="scenario.speed_kmh differs"):
        aggregate_replicates(bad)
    with pytest.raises(ValueError, match="not in the summary"):
        aggregate_replicates(synthetic_summary(), parameters=["catenary.spans"])
    only = aggregate_replicates(synthetic_summary(), statistics=["std_N"], parameters=[])
    assert [c for c in only.columns if c.startswith(("mean_N", "std_N"))] == ["std_N_mean", "std_N_q05", "std_N_q95"]
    assert "scenario.speed_kmh" not in only.columns
