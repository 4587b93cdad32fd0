"""Tests of warpcat.analysis (EN 50317/50318/50367 evaluation): fast, synthetic signals only."""
from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from warpcat.analysis import (
    check_criteria,
    contact_force_statistics,
    evaluate,
    load_criteria,
    loss_of_contact_percent,
    lowpass,
    lowpass_gain,
    max_uplift_m,
    span_window,
    target_mean_force_N,
    vertical_range_m,
)
from warpcat.analysis.criteria import evaluate_formula, parse_formula
from warpcat.analysis.filters import min_samples

FS = 2000.0
#: the package's own criteria file (identical to the project's reference copy, shared/reference/criteria.toml,
#: from which it was made); found relative to this file, so the tests need nothing outside the repository
CRITERIA_TOML = Path(__file__).resolve().parents[1] / "warpcat" / "cases" / "criteria.toml"


@pytest.fixture(scope="module")
def criteria():
    return load_criteria()


def _fit_sine(t, y, f):
    """Least-squares amplitude and phase of y ~ A sin(2 pi f t + phi)."""
    w = 2 * np.pi * f * t
    a, b = np.linalg.lstsq(np.column_stack([np.sin(w), np.cos(w)]), y, rcond=None)[0]
    return math.hypot(a, b), math.atan2(b, a)


# ----------------------------------------------------------------------------------- filters

def test_theoretical_gain_values():
    g = lowpass_gain([0.0, 10.0, 20.0, 40.0], FS, 20.0, 4)
    assert g[0] == pytest.approx(1.0, abs=1e-12)
    assert g[2] == pytest.approx(0.5, abs=1e-9)  # -6 dB at the cut-off (|H|^2, |H| = 1/sqrt 2)
    # analogue prototype |H|^2 = 1/(1+(f/fc)^8); the digital filter differs by the bilinear warping
    for f, gi in ((10.0, g[1]), (40.0, g[3])):
        analog = 1.0 / (1.0 + (f / 20.0) ** 8)
        assert gi == pytest.approx(analog, rel=0.02)
    assert 0.99 < g[1] < 1.0
    assert g[3] < 0.004


@pytest.mark.parametrize("f", [10.0, 20.0, 40.0])
def test_measured_gain_matches_zero_phase_butterworth(f):
    t = np.arange(int(10 * FS)) / FS
    y = lowpass(np.sin(2 * np.pi * f * t), FS, 20.0, 4)
    core = slice(int(2 * FS), int(8 * FS))  # away from the end transients
    amp, phase = _fit_sine(t[core], y[core], f)
    expected = float(lowpass_gain(f, FS, 20.0, 4))
    assert amp == pytest.approx(expected, rel=1e-4, abs=1e-7)
    assert abs(phase) < 1e-6


def test_zero_phase_no_time_shift():
    t = np.arange(int(4 * FS)) / FS
    x = 100 + 30 * np.sin(2 * np.pi * 5.0 * t + 0.3)
    y = lowpass(x, FS)
    core = slice(int(1 * FS), int(3 * FS))
    amp, phase = _fit_sine(t[core], y[core] - 100, 5.0)
    assert phase == pytest.approx(0.3, abs=1e-6)
    assert amp == pytest.approx(30 * float(lowpass_gain(5.0, FS)), rel=1e-5)
    # the peak of one period lies at the same sample as the input's
    period = slice(int(2 * FS), int(2 * FS) + 400)
    assert np.argmax(y[period]) == np.argmax(x[period])


def test_lowpass_order_and_axis():
    t = np.arange(4000) / FS
    x = np.vstack([np.sin(2 * np.pi * 40 * t), np.cos(2 * np.pi * 40 * t)])
    y2 = lowpass(x, FS, 20.0, order=2, axis=1)
    y8 = lowpass(x.T, FS, 20.0, order=8, axis=0).T
    core = slice(1000, 3000)
    a2, _ = _fit_sine(t[core], y2[0, core], 40.0)
    a8, _ = _fit_sine(t[core], y8[0, core], 40.0)
    assert a2 == pytest.approx(float(lowpass_gain(40.0, FS, 20.0, 2)), rel=1e-3)
    assert a8 == pytest.approx(float(lowpass_gain(40.0, FS, 20.0, 8)), rel=1e-2, abs=1e-6)
    assert a8 < a2


def test_lowpass_validation():
    x = np.ones(1000)
    with pytest.raises(ValueError, match="Nyquist"):
        lowpass(x, 30.0, 20.0)
    with pytest.raises(ValueError, match="Nyquist"):
        lowpass(x, 40.0, 20.0)
    with pytest.raises(ValueError, match="non-finite"):
        lowpass(np.r_[x, np.nan], FS)
    n = min_samples(FS, 20.0, 4)
    with pytest.raises(ValueError, match="at least"):
        lowpass(np.ones(n - 1), FS)
    assert lowpass(np.ones(n), FS) == pytest.approx(np.ones(n))
    with pytest.raises(ValueError, match="order"):
        lowpass(x, FS, 20.0, order=0)
    with pytest.raises(ValueError):
        lowpass(x, FS, -1.0)


# ------------------------------------------------------------------------------------ window

def test_span_window_edges_and_nan():
    sx = np.array([0.0, 50.0, 100.0, 150.0, 200.0])
    hx = np.array([np.nan, 0.0, 49.9, 50.0, 120.0, 150.0, 150.1, np.nan, 100.0])
    m = span_window(hx, sx, (2, 3))  # [50, 150]
    assert m.dtype == bool
    assert m.tolist() == [False, False, False, True, True, True, False, False, True]
    assert span_window(hx, sx, (1, 4)).tolist() == [False, True, True, True, True, True, True, False, True]


@pytest.mark.parametrize("spans", [(0, 2), (2, 5), (3, 2), (1.5, 2), (1,), "ab"])
def test_span_window_bad_spans(spans):
    sx = np.array([0.0, 50.0, 100.0, 150.0, 200.0])
    with pytest.raises(ValueError):
        span_window(np.array([10.0]), sx, spans)


# -------------------------------------------------------------------------------- statistics

def test_force_statistics_constant_plus_sine():
    n = 2000  # exactly 10 periods
    t = np.arange(n) / 2000.0
    f = 120.0 + 30.0 * np.sin(2 * np.pi * 5.0 * t)
    s = contact_force_statistics(f)
    assert s["mean_N"] == pytest.approx(120.0, abs=1e-9)
    assert s["std_N"] == pytest.approx(30.0 / math.sqrt(2), rel=1e-12)  # population std
    assert s["stat_max_N"] == pytest.approx(120.0 + 3 * 30.0 / math.sqrt(2))
    assert s["stat_min_N"] == pytest.approx(120.0 - 3 * 30.0 / math.sqrt(2))
    assert s["actual_max_N"] == pytest.approx(150.0)
    assert s["actual_min_N"] == pytest.approx(90.0)


def test_force_statistics_mask_and_ddof():
    f = np.array([1.0, 2.0, 3.0, 4.0, 1000.0, np.nan])
    m = np.array([True, True, True, True, False, False])
    s = contact_force_statistics(f, m)
    assert s["mean_N"] == 2.5
    assert s["std_N"] == pytest.approx(math.sqrt(1.25))  # ddof = 0
    assert (s["actual_max_N"], s["actual_min_N"]) == (4.0, 1.0)
    with pytest.raises(ValueError, match="no samples"):
        contact_force_statistics(f, np.zeros(6, bool))
    with pytest.raises(ValueError, match="non-finite"):
        contact_force_statistics(f, np.ones(6, bool))


def test_loss_of_contact_percent():
    c = np.array([0.0, 0.5, 1.0, 0.0, 1.0])
    m = np.array([True, True, True, True, False])
    assert loss_of_contact_percent(c, m) == pytest.approx(100 * 1.5 / 4)
    assert loss_of_contact_percent(np.zeros(10), np.ones(10, bool)) == 0.0
    with pytest.raises(ValueError):
        loss_of_contact_percent(np.array([1.5]), np.array([True]))


def test_vertical_range():
    z = np.array([5.0, 5.01, 5.08, 4.99, 6.0])
    m = np.array([True, True, True, True, False])
    assert vertical_range_m(z, m) == pytest.approx(0.09)


def test_max_uplift_attribution_two_pantographs():
    sx = np.array([0.0, 50.0, 100.0, 150.0, 200.0])
    dt, speed, spacing = 0.01, 50.0, 100.0  # two pantographs 100 m apart
    t = np.arange(0, 7.0, dt)
    hx = np.stack([speed * t, speed * t - spacing])
    hx[(hx < 0) | (hx > 200)] = np.nan
    amp = np.array([0.05, 0.09])  # front raises 50 mm, rear 90 mm
    up = np.zeros((sx.size, t.size))
    for p in range(2):
        d = np.nan_to_num(hx[p] - sx[:, None], nan=1e9)
        up += amp[p] * (1 + 0.01 * np.arange(sx.size))[:, None] * np.exp(-((d / 3.0) ** 2))
    window = (50.0, 150.0)  # supports 1, 2, 3
    u0 = max_uplift_m(up, sx, hx[0], window, t)
    u1 = max_uplift_m(up, sx, hx[1], window, t)
    assert u0 == pytest.approx(0.05 * 1.03, rel=1e-9)  # own peak only (rear's is bigger)
    assert u1 == pytest.approx(0.09 * 1.03, rel=1e-9)
    # whole line: support 4 (x = 200) has the largest factor
    assert max_uplift_m(up, sx, hx[0], (0.0, 200.0)) == pytest.approx(0.05 * 1.04, rel=1e-9)
    # no support inside the window -> NaN
    assert math.isnan(max_uplift_m(up, sx, hx[0], (60.0, 90.0)))
    with pytest.raises(ValueError):
        max_uplift_m(up[:3], sx, hx[0], window)


def test_max_uplift_half_local_span():
    # unequal spans: support 1 at 40 m has neighbours at 0 and 100 -> half local span 20 m
    sx = np.array([0.0, 40.0, 100.0])
    hx = np.array([15.0, 21.0, 40.0, 59.0, 61.0])
    up = np.zeros((3, 5))
    up[1] = [9.0, 2.0, 1.0, 3.0, 8.0]
    assert max_uplift_m(up, sx, hx, (40.0, 40.0)) == 3.0  # 15 and 61 m are > 20 m away


# ---------------------------------------------------------------------------------- criteria

def test_load_criteria_and_target(criteria):
    for k in ("max_std_fraction_of_mean", "max_stat_force_N", "min_stat_force_N",
              "max_uplift_at_locating_point_mm", "max_pantograph_vertical_range_mm",
              "max_arcing_rate_percent"):
        assert isinstance(criteria[k], float)
    assert target_mean_force_N(300.0, criteria) == pytest.approx(0.00097 * 300**2 + 70)
    assert target_mean_force_N(0.0, criteria) == pytest.approx(70.0)
    np.testing.assert_allclose(target_mean_force_N(np.array([200.0, 250.0]), criteria),
                               0.00097 * np.array([200.0, 250.0]) ** 2 + 70)


@pytest.mark.parametrize("bad", [
    "__import__('os')", "__import__('os').system('echo hi')", "v_kmh.__class__",
    "open('x')", "x + 1", "v_kmh if 1 else 2", "[v_kmh]", "'a' * 3", "lambda: 1",
    "v_kmh; 1", "v_kmh // 2", "v_kmh % 2", "True + v_kmh", "", "1" * 300,
])
def test_formula_parser_rejects(bad):
    with pytest.raises(ValueError):
        parse_formula(bad)


def test_formula_parser_accepts():
    assert evaluate_formula("0.00097*v_kmh**2 + 70", 100.0) == pytest.approx(79.7)
    assert evaluate_formula("-(v_kmh - 10) / 2 + +3", 20.0) == pytest.approx(-2.0)
    assert math.isinf(evaluate_formula("10**10**10", 1.0))  # float power: no hang


def test_load_criteria_rejects_code(tmp_path, criteria):
    p = tmp_path / "c.toml"
    text = CRITERIA_TOML.read_text()
    p.write_text(text.replace('"0.00097*v_kmh**2 + 70"', '"__import__(\'os\').getcwd()"'))
    with pytest.raises(ValueError, match="target_mean_force"):
        load_criteria(p)
    p.write_text('target_mean_force = "70"\n')
    with pytest.raises(ValueError, match="missing"):
        load_criteria(p)


def _stats(mean=150.0, std=30.0, uplift=60.0, dz=40.0, loc=0.0):
    return {"mean_N": mean, "std_N": std, "stat_max_N": mean + 3 * std, "stat_min_N": mean - 3 * std,
            "max_uplift_mm": uplift, "vertical_range_mm": dz, "loss_of_contact_percent": loc}


def test_check_criteria_nominal(criteria):
    r = check_criteria(_stats(), 300.0, criteria)
    assert r["target_mean_N"] == pytest.approx(157.3)
    assert r["mean_deviation_from_target_N"] == pytest.approx(150.0 - 157.3)
    assert r["crit_std_margin_N"] == pytest.approx(0.3 * 150 - 30)
    assert r["crit_stat_max_margin_N"] == pytest.approx(350 - 240)
    assert r["crit_stat_min_margin_N"] == pytest.approx(60)
    assert r["crit_uplift_margin_mm"] == pytest.approx(60)
    assert r["crit_vertical_range_margin_mm"] == pytest.approx(40)
    assert r["crit_loss_of_contact_margin_percent"] == pytest.approx(0.2)
    assert r["crit_stat_max_speed_in_scope"] is True
    assert all(r[k] is True for k in r if k.endswith("_pass"))
    # below 230 km/h the 350 N limit is applied anyway, flagged as out of its quoted scope
    r200 = check_criteria(_stats(), 200.0, criteria)
    assert r200["crit_stat_max_speed_in_scope"] is False and r200["crit_stat_max_pass"] is True


@pytest.mark.parametrize("eps, inside", [(-1e-6, True), (0.0, False), (1e-6, False)])
def test_check_criteria_strict_force_limits(criteria, eps, inside):
    # sigma < 0.3 Fm: sigma = 0.3 Fm + eps
    r = check_criteria(_stats(mean=100.0, std=0.3 * 100.0 + eps), 300.0, criteria)
    assert r["crit_std_pass"] is inside
    assert r["crit_std_margin_N"] == pytest.approx(-eps, abs=1e-9)
    # Fm + 3 sigma < 350
    s = _stats(mean=200.0, std=10.0)
    s["stat_max_N"] = 350.0 + eps
    r = check_criteria(s, 300.0, criteria)
    assert r["crit_stat_max_pass"] is inside
    assert r["crit_stat_max_margin_N"] == pytest.approx(-eps, abs=1e-12)
    # Fm - 3 sigma > 0
    s = _stats(mean=60.0, std=20.0)
    s["stat_min_N"] = 0.0 - eps
    r = check_criteria(s, 300.0, criteria)
    assert r["crit_stat_min_pass"] is inside
    assert r["crit_stat_min_margin_N"] == pytest.approx(-eps, abs=1e-12)
    # Fm - 3 sigma ~ 0 means sigma ~ Fm / 3 > 0.3 Fm: the sigma criterion fails too
    assert r["crit_std_pass"] is False and r["crit_all_pass"] is False


@pytest.mark.parametrize("eps, inside", [(-1e-6, True), (0.0, True), (1e-6, False)])
def test_check_criteria_inclusive_limits(criteria, eps, inside):
    r = check_criteria(_stats(uplift=120.0 + eps), 300.0, criteria)
    assert r["crit_uplift_pass"] is inside and r["crit_all_pass"] is inside
    assert r["crit_uplift_margin_mm"] == pytest.approx(-eps, abs=1e-12)
    r = check_criteria(_stats(dz=80.0 + eps), 300.0, criteria)
    assert r["crit_vertical_range_pass"] is inside and r["crit_all_pass"] is inside
    assert r["crit_vertical_range_margin_mm"] == pytest.approx(-eps, abs=1e-12)
    r = check_criteria(_stats(loc=0.2 + eps), 300.0, criteria)
    assert r["crit_loss_of_contact_pass"] is inside and r["crit_all_pass"] is inside
    assert r["crit_loss_of_contact_margin_percent"] == pytest.approx(-eps, abs=1e-12)


def test_check_criteria_nan_and_missing(criteria):
    r = check_criteria(_stats(uplift=float("nan")), 300.0, criteria)
    assert math.isnan(r["crit_uplift_margin_mm"])
    assert r["crit_uplift_pass"] is False and r["crit_all_pass"] is False
    s = _stats()
    del s["std_N"]
    with pytest.raises(ValueError, match="std_N"):
        check_criteria(s, 300.0, criteria)


# ---------------------------------------------------------------------------------- evaluate

SUPPORTS = np.arange(0.0, 251.0, 50.0)  # 5 spans of 50 m


def _fake_result(n_pantographs=2, spacing_m=100.0):
    # spacing > half a span, so that each support's passages are told apart
    fs = 1000.0
    t = np.arange(0, 7.1, 1 / fs)
    speeds = np.array([180.0, 300.0])
    V, P, S, N = speeds.size, n_pantographs, t.size, SUPPORTS.size
    hx = np.empty((V, P, S))
    for v in range(V):
        for p in range(P):
            x = speeds[v] / 3.6 * t - p * spacing_m
            x[(x < 0) | (x > SUPPORTS[-1])] = np.nan
            hx[v, p] = x
    low = (120.0 + 10.0 * np.arange(V)[:, None, None]
           + 15.0 * np.sin(2 * np.pi * 2.0 * t + 0.1 * np.arange(P)[None, :, None]))
    high = 20.0 * np.sin(2 * np.pi * 150.0 * t)  # removed by the 20 Hz filter
    force = low + high
    force = np.where(np.isnan(hx), np.nan, force)
    loss = np.zeros((V, P, S))
    loss[:, :, ::100] = 0.1  # 0.1 % loss of contact
    head_z = 5.3 + 0.02 * np.sin(2 * np.pi * 0.7 * t) * (1 + np.arange(P))[None, :, None] * np.ones((V, 1, 1))
    amp = np.array([[0.05, 0.07], [0.06, 0.10]])[:, :P]
    up = np.zeros((V, N, S))
    for v in range(V):
        for p in range(P):
            d = np.nan_to_num(hx[v, p][None, :] - SUPPORTS[:, None], nan=1e9)
            up[v] += amp[v, p] * (1 + 0.01 * np.arange(N))[:, None] * np.exp(-((d / 2.0) ** 2))
    cases = [SimpleNamespace(evaluation=SimpleNamespace(analysis_spans=(2, 4), lowpass_hz=20.0, filter_order=4)),
             SimpleNamespace(evaluation=SimpleNamespace(analysis_spans=(2, 3), lowpass_hz=20.0, filter_order=4))]
    res = SimpleNamespace(time_s=t, sample_rate_hz=fs, head_x_m=hx, contact_force_N=force,
                          contact_loss_fraction=loss, head_z_m=head_z, uplift_m=up, support_x_m=SUPPORTS,
                          speed_kmh=speeds, cases=cases, variant_ids=np.array([7, 8]))
    return res, low, amp


def test_evaluate_fake_result(criteria):
    res, low, amp = _fake_result()
    df = evaluate(res, criteria=criteria)
    assert len(df) == 4
    assert list(df["variant"]) == [7, 7, 8, 8]
    assert list(df["pantograph"]) == [0, 1, 0, 1]
    expected_cols = ["variant", "pantograph", "speed_kmh", "mean_N", "std_N", "stat_max_N", "stat_min_N",
                     "actual_max_N", "actual_min_N", "loss_of_contact_percent", "max_uplift_mm",
                     "vertical_range_mm", "window_first_span", "window_last_span", "lowpass_hz"]
    assert list(df.columns[: len(expected_cols)]) == expected_cols
    assert "n_samples_window" in df.columns and "crit_all_pass" in df.columns
    assert list(df.columns).index("n_samples_window") < list(df.columns).index("target_mean_N")
    for i, row in df.iterrows():
        v, p = i // 2, i % 2
        spans = res.cases[v].evaluation.analysis_spans
        assert (row.window_first_span, row.window_last_span) == spans
        m = span_window(res.head_x_m[v, p], SUPPORTS, spans)
        assert row.n_samples_window == m.sum()
        ref = contact_force_statistics(low[v, p], m)  # the 150 Hz part is filtered away
        for k, val in ref.items():
            assert row[k] == pytest.approx(val, rel=2e-4, abs=5e-3), (i, k)
        assert row.loss_of_contact_percent == pytest.approx(100 * res.contact_loss_fraction[v, p][m].mean())
        z = res.head_z_m[v, p][m]
        assert row.vertical_range_mm == pytest.approx(1e3 * (z.max() - z.min()))
        last_support = spans[1]  # 0-based index of the window's last support
        assert row.max_uplift_mm == pytest.approx(1e3 * amp[v, p] * (1 + 0.01 * last_support), rel=1e-6)
        assert row.speed_kmh == res.speed_kmh[v]
        assert row.target_mean_N == pytest.approx(0.00097 * res.speed_kmh[v] ** 2 + 70)
        direct = check_criteria(row.to_dict(), row.speed_kmh, criteria)
        for k, val in direct.items():
            assert row[k] == val
    assert df["crit_all_pass"].all()


def test_evaluate_overrides_and_errors(criteria):
    res, low, amp = _fake_result(n_pantographs=1)
    df = evaluate(res, window=(3, 3), lowpass_hz=30.0, filter_order=2, criteria=criteria)
    assert len(df) == 2
    assert (df.window_first_span == 3).all() and (df.window_last_span == 3).all()
    assert (df.lowpass_hz == 30.0).all()
    m = span_window(res.head_x_m[0, 0], SUPPORTS, (3, 3))
    ref = lowpass(res.contact_force_N[0, 0][np.isfinite(res.head_x_m[0, 0])], res.sample_rate_hz, 30.0, 2)
    full = np.full(m.shape, np.nan)
    full[np.isfinite(res.head_x_m[0, 0])] = ref
    assert df.loc[0, "mean_N"] == pytest.approx(full[m].mean(), rel=1e-12)
    with pytest.raises(ValueError):
        evaluate(res, window=(0, 2), criteria=criteria)
    res.head_x_m[1, 0] = np.where(res.head_x_m[1, 0] > 60.0, np.nan, res.head_x_m[1, 0])  # never reaches span 3
    with pytest.raises(ValueError, match="no samples"):
        evaluate(res, window=(3, 3), criteria=criteria)


def test_evaluate_default_criteria_file():
    res, _, _ = _fake_result(n_pantographs=1)
    df = evaluate(res)
    assert df["crit_all_pass"].dtype == bool
