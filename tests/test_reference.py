"""The implicit Newmark reference solver: linear checks of its own, and agreement with the explicit engine."""
import math

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import warpcat
from warpcat import verification as V
from warpcat.analysis.evaluate import filter_on_line
from warpcat.model.system import build_system
from warpcat.reference.newmark import NewmarkModel, run_system, simulate_newmark
from tests.conftest import small_benchmark

SPEED = 320.0
# the tolerances: relative, per statistic of the 0-20 Hz contact force (uplift: at the supports)
TOLERANCES = {"mean_N": 0.01, "std_N": 0.03, "actual_max_N": 0.05, "actual_min_N": 0.05, "max_uplift_mm": 0.05}


def _compare(stats_newmark, stats_explicit):
    """Relative differences per statistic and pantograph; returns the failures as strings."""
    bad = []
    for p in range(len(stats_explicit)):
        for col, tol in TOLERANCES.items():
            e, n = float(stats_explicit[col].iloc[p]), float(stats_newmark[col].iloc[p])
            rel = abs(n - e) / abs(e)
            if not rel <= tol:
                bad.append(f"pantograph {p} {col}: newmark {n:.3f} explicit {e:.3f} "
                           f"({100 * rel:.2f} % > {100 * tol:g} %)")
    return bad


def _filtered(res, p=0):
    return filter_on_line(res.contact_force_N[0, p], res.head_x_m[0, p], res.sample_rate_hz)


@pytest.fixture(scope="module")
def small_320():
    return small_benchmark(**{"scenario.speed_kmh": SPEED})


@pytest.fixture(scope="module")
def explicit_run(small_320):
    return warpcat.simulate(small_320, SPEED)


@pytest.fixture(scope="module")
def newmark_runs(small_320):
    """The small case with 1, 2 and 4 Newmark steps per recorded sample (0.5, 0.25, 0.125 ms)."""
    return {k: simulate_newmark([small_320], steps_per_sample=k) for k in (1, 2, 4)}


# ----------------------------------------------------------------------------- linear checks

def _free_string(n_mode=None, EI=0.0, L=20.0, periods=5, duration_s=None):
    T, rho = 20000.0, 1.35
    f = None
    if n_mode:
        f = n_mode / (2 * L) * math.sqrt(T / rho) * math.sqrt(1 + (n_mode * math.pi) ** 2 * EI / (T * L ** 2))
    # any speed: the empty line below keeps the head off the wire
    sys_ = V.string_system(L=L, T=T, rho=rho, EI=EI, speed_kmh=100.0, record_x=(0.5 / (n_mode or 1),),
                           duration_s=duration_s if duration_s is not None else periods / f)
    sys_.variant.p_uplift = 0.0
    sys_.variant.line_x1 = -1.0      # an empty line: the head is never on the wire
    return sys_, f


@pytest.mark.parametrize("EI,modes", [(0.0, (1, 2, 3)), (2000.0, (1, 3))])
def test_string_and_beam_natural_frequencies(EI, modes):
    """Free vibration in a pure mode shape: f_n of the taut string / pinned tensioned beam within 0.2 %."""
    for n in modes:
        sys_, f_exact = _free_string(n, EI=EI)
        x = np.linspace(0, 20.0, sys_.statics.mesh.n_nodes)
        rec, _, _ = run_system(sys_, initial_u=0.01 * np.sin(n * math.pi * x / 20.0))
        f_sim = V._frequency(rec["uplift"][0], sys_.case.scenario.sample_rate_hz)
        assert abs(f_sim / f_exact - 1) < 2e-3, (EI, n, f_sim, f_exact)


def test_undamped_energy_is_conserved_exactly():
    """Average acceleration conserves 1/2 v'Mv + 1/2 u'Ku of an undamped linear system to round-off."""
    sys_, _ = _free_string(duration_s=1.0, L=100.0)
    x = np.linspace(0, 100.0, sys_.statics.mesh.n_nodes)
    u0 = 0.05 * np.sin(math.pi * x / 100.0) + 0.02 * np.sin(3 * math.pi * x / 100.0)
    mdl = NewmarkModel(sys_)
    u = np.zeros((len(x), 3))
    u[:, 2] = u0
    mdl.u = u.reshape(-1)[mdl.free_dofs].copy()
    mdl.a = -(mdl.K0 @ mdl.u) / mdl.m

    def energy():
        return 0.5 * mdl.u @ (mdl.K0 @ mdl.u) + 0.5 * np.sum(mdl.m * mdl.v ** 2)

    E0 = energy()
    for _ in range(2000):
        mdl.step()
    assert abs(energy() / E0 - 1) < 1e-9
    assert np.abs(mdl.v).max() > 0.1          # it did vibrate


@pytest.mark.parametrize("ratio", [0.5, 0.7])
def test_moving_force_on_string_matches_dalembert(ratio):
    """The contact path: a force moving at 0.5 c / 0.7 c over a string against the exact modal series."""
    L, T, rho = 100.0, 20000.0, 1.35
    v = ratio * math.sqrt(T / rho)
    sys_ = V.string_system(L=L, T=T, rho=rho, speed_kmh=v / V.KMH)
    rec, _, _ = run_system(sys_)
    fs = sys_.case.scenario.sample_rate_hz
    for k, f in enumerate((0.25, 0.5, 0.75)):
        s = int(round(f * L / v * fs)) - 1
        exact = V.moving_force_deflection(f * L, (s + 1) / fs, v, L, T, rho)
        assert abs(rec["uplift"][k, s] / exact - 1) < 0.02, (ratio, f, rec["uplift"][k, s], exact)


def test_low_rank_corrections_equal_a_direct_solve(small_320):
    """Woodbury with slack droppers and an active contact equals a direct sparse solve of the full matrix."""
    mdl = NewmarkModel(build_system(small_320), max_iter=1)   # one solve: the given states are kept
    rng = np.random.default_rng(1)
    N, S = mdl.N, mdl.S
    R = rng.normal(size=N)
    x0 = mdl.lu.solve(R)
    slack = np.zeros(mdl.nd, bool)
    slack[[3, 4, 10]] = True
    on, e, xi, g = np.array([True]), np.array([37]), np.array([0.3]), np.array([0.004])
    wy, hist = rng.normal(size=(1, S)), rng.normal(size=(1, S))
    wce = np.append(rng.normal(size=N), 0.0)
    dw = wce[mdl.d_jdof] - wce[mdl.d_idof]
    q_all = mdl.d_T0[:, None] * mdl.d_e0 - np.einsum("dab,db->da", mdl.d_Cd, dw)
    states = (slack, np.array([True]), np.ones((1, S), bool), np.zeros((1, S)))
    x, xp, pen, _, _ = mdl._solve_states(x0, np.append(x0, 0.0), (on, e, xi, g), (wy, hist), q_all, states)
    # the same system assembled directly: [catenary | pantograph] with the corrections in place
    A0 = (mdl.K0 + mdl.cd * mdl.C0 + sp.diags(mdl.c1 * mdl.m)).tolil()
    rhs = R.copy()
    for d in np.nonzero(slack)[0]:
        B = np.zeros((N + 1, 3))
        for c in range(3):
            B[mdl.d_idof[d, c], c] -= 1
            B[mdl.d_jdof[d, c], c] += 1
        B = B[:N]
        A0 -= sp.lil_matrix(B @ mdl.d_E[d] @ B.T)
        rhs += B @ q_all[d]
    w = np.zeros(N + S)                       # contact: pen = g + w.[x, y]
    for dof, c in ((mdl.cw_dof[e[0]], -(1 - xi[0])), (mdl.cw_dof[e[0] + 1], -xi[0])):
        assert dof < N
        w[dof] = c
    w[N] = 1.0                                # the head
    Ap_C = mdl.p_C + mdl.p_D.T @ np.diag(mdl.p_mu / mdl.p_vreg) @ mdl.p_D
    Ap = mdl.p_K + mdl.cd * Ap_C + mdl.c1 * mdl.p_M
    A = sp.bmat([[A0.tocsr(), None], [None, sp.csr_matrix(Ap)]]) + mdl.kc * sp.csr_matrix(np.outer(w, w))
    b = np.concatenate([rhs, mdl.p_f + hist[0] + Ap_C @ wy[0]]) - mdl.kc * g[0] * w
    ref = spla.spsolve(A.tocsc(), b)
    assert np.allclose(x, ref[:N], rtol=0, atol=1e-12 * np.abs(ref).max())
    assert np.allclose(xp[0], ref[N:], rtol=0, atol=1e-12 * np.abs(ref).max())
    assert np.isclose(pen[0], g[0] + w @ ref)


# ----------------------------------------------------------------------------- against the engine

def test_small_case_statistics_agree_with_the_engine(explicit_run, newmark_runs):
    r = newmark_runs[1]
    assert r.status[0] == 0 and explicit_run.status[0] == 0
    assert r.solver_info[0]["nonconverged_steps"] <= 0.001 * r.solver_info[0]["steps"]
    bad = _compare(warpcat.evaluate(r), warpcat.evaluate(explicit_run))
    assert not bad, bad
    # the same bookkeeping: droppers go slack in both, for about the same total time
    assert r.dropper_slack_events.sum() > 0
    t_e, t_n = explicit_run.dropper_slack_time_s.sum(), r.dropper_slack_time_s.sum()
    assert abs(t_n / t_e - 1) < 0.2, (t_n, t_e)
    # and the layout of the engine's Result
    for name in ("contact_force_N", "head_z_m", "uplift_m", "stage_z_m", "slack_droppers", "dropper_slack_time_s"):
        assert getattr(r, name).shape == getattr(explicit_run, name).shape, name
    assert np.array_equal(np.isnan(r.head_x_m), np.isnan(explicit_run.head_x_m))
    assert np.allclose(r.head_x_m, explicit_run.head_x_m, equal_nan=True)
    assert r.dt_s == 0.5e-3 and r.device == "cpu" and {"statics_s", "dynamics_s"} <= set(r.timings)


def test_time_step_convergence_is_second_order(newmark_runs):
    """0.5, 0.25, 0.125 ms: the filtered force's differences shrink about four-fold per halving."""
    F = {k: _filtered(r) for k, r in newmark_runs.items()}
    rms = lambda a: float(np.sqrt(np.nanmean(a ** 2)))
    d12, d24 = rms(F[1] - F[2]), rms(F[2] - F[4])
    assert d24 < d12 / 3.0, (d12, d24)
    assert d24 < 0.01 * np.nanstd(F[4]), (d24, np.nanstd(F[4]))


def test_nonlinear_bars_remove_most_of_the_difference(small_320, explicit_run, newmark_runs):
    """The diagnostic: with the engine's nonlinear bar force the same Newmark solver comes much closer."""
    nl = simulate_newmark([small_320], nonlinear_bars=True)
    assert nl.solver_info[0]["outer_iterations"] > nl.solver_info[0]["steps"]
    Fe = _filtered(explicit_run)
    rms = lambda a: float(np.sqrt(np.nanmean(a ** 2)))
    d_lin, d_nl = rms(_filtered(newmark_runs[1]) - Fe), rms(_filtered(nl) - Fe)
    assert d_nl < d_lin / 3.0, (d_lin, d_nl)
    assert np.abs(nl.uplift_m - explicit_run.uplift_m).max() < 0.5e-3


def test_newmark_through_simulate_and_friction_with_two_pantographs():
    """simulate(solver="newmark"), two pantographs and stage friction: the engine's statistics per pantograph."""
    case = small_benchmark(**{"pantograph.friction_N": [0.5, 3.5, 3.5], "scenario.pantographs": 2,
                              "scenario.pantograph_spacing_m": 60.0})
    rn = warpcat.simulate(case, 300.0, solver="newmark")
    re = warpcat.simulate(case, 300.0)
    sn, se = warpcat.evaluate(rn), warpcat.evaluate(re)
    assert len(sn) == 2
    assert rn.solver_info[0]["nonconverged_steps"] <= 0.001 * rn.solver_info[0]["steps"]
    # the rear pantograph loses contact (actual minimum near zero: a relative tolerance is meaningless there)
    for p in range(2):
        for col in ("mean_N", "std_N", "actual_max_N", "max_uplift_mm"):
            e, n = se[col].iloc[p], sn[col].iloc[p]
            assert abs(n / e - 1) <= TOLERANCES[col], (p, col, n, e)
    assert abs(sn["actual_min_N"].iloc[0] / se["actual_min_N"].iloc[0] - 1) <= 0.05


# ----------------------------------------------------------------------------- full cases

FULL_CASES = [("benchmark-55m", 320.0), ("en50318-2002", 300.0)]
# Known disagreement of the linearised reference (docs/reference.md, "Results"): the messenger's
# geometric nonlinearity, which the engine keeps and the linearisation drops, moves the actual minimum
# of benchmark-55m at 320 km/h from 43.7 N (engine) to 48.4 N (+10.8 %); time-step refinement does not
# change it (48.6 N at 0.125 ms) and the same Newmark solver with nonlinear bars gives 43.8 N.
KNOWN = {("benchmark-55m", "actual_min_N", False):
         "linearised bars: actual minimum +10.8 % (geometric nonlinearity of the messenger)"}
_FULL: dict = {}


def _full_stats(name, speed, solver, nonlinear=False):
    key = (name, speed, solver, nonlinear)
    if key not in _FULL:
        case = warpcat.load_case(name)
        if solver == "explicit":
            r = warpcat.simulate(case, speed)
        elif not nonlinear:
            r = warpcat.simulate(case, speed, solver="newmark")
        else:
            r = simulate_newmark([case.with_overrides({"scenario.speed_kmh": speed})], nonlinear_bars=True)
        assert r.status[0] == 0, key
        _FULL[key] = warpcat.evaluate(r)
    return _FULL[key]


def _full_params(nonlinear):
    out = []
    for name, speed in FULL_CASES:
        for col in TOLERANCES:
            marks = [pytest.mark.slow]
            if (name, col, nonlinear) in KNOWN:
                marks.append(pytest.mark.xfail(strict=True, reason=KNOWN[(name, col, nonlinear)]))
            bars = "nonlinear-bars" if nonlinear else "linearised"
            out.append(pytest.param(name, speed, col, nonlinear, marks=marks, id=f"{name}-{speed:g}-{bars}-{col}"))
    return out


def _check_full_statistic(name, speed, col, nonlinear):
    e = float(_full_stats(name, speed, "explicit")[col].iloc[0])
    n = float(_full_stats(name, speed, "newmark", nonlinear)[col].iloc[0])
    assert abs(n - e) / abs(e) <= TOLERANCES[col], (name, col, n, e)


@pytest.mark.parametrize("name,speed,col,nonlinear", _full_params(nonlinear=False))
def test_full_case_statistic_agrees_with_the_engine(name, speed, col, nonlinear):
    """Full cases, the issue's tolerances, per statistic: the linearised reference (the default).

    This is the bounded subset that CI runs (.ci/run, in the slow step): both full cases, each at
    one speed, 4 simulations (engine and linearised Newmark; the one known disagreement, the actual
    minimum of benchmark-55m, as a strict expected failure). Measured on the 2-core development
    machine: 2 min 19 s CPU, 3 min 13 s wall with other jobs running (load average 3) when run alone;
    3.5 min wall in CI's slow-step command at load average 4-5. The engine's runs take about 10-13 s each,
    the rest is the two linearised Newmark runs."""
    _check_full_statistic(name, speed, col, nonlinear)


@pytest.mark.parametrize("name,speed,col,nonlinear", _full_params(nonlinear=True))
def test_full_case_statistic_with_nonlinear_bars_agrees_with_the_engine(name, speed, col, nonlinear):
    """The diagnostic of the linearisation: the same Newmark solver with the engine's nonlinear bars,
    against the engine, on the full cases. Not in CI: its fixed-point iteration makes each run 3-6
    minutes on one core (docs/reference.md, wall times); run it with ``pytest -m slow tests/test_reference.py``."""
    _check_full_statistic(name, speed, col, nonlinear)
