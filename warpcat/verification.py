"""Built-in verification: the engine against analytic solutions (``warpcat verify``).

Each check builds a small model, runs it through the same kernels as every simulation and
compares with an independent result:

- moving constant force on a fixed-fixed taut string at 0.5 c and 0.7 c: deflection under the
  force against the exact modal (d'Alembert) series;
- first natural frequencies of a taut string, f_n = n c / 2L, and of a pinned tensioned beam,
  f_n = n/(2L) sqrt(T/rho) sqrt(1 + (n pi)^2 EI / (T L^2));
- static sag of a wire against the catenary formula H/w (cosh(wL/2H) - 1);
- energy conservation of the undamped string in free vibration;
- contact force equal to the static uplift force on a rigid wire;
- statics of the benchmark catenary against the closed-form dropper-length calculation.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from warpcat.engine import Batch, init_warp, make_stepper, run_to_end
from warpcat.model.arrays import LineArrays, Topology, VariantParams
from warpcat.model.statics import BAR_WIRE, Bars, newton_equilibrium
from warpcat.model.system import KMH, System
from warpcat.result import Result

FORCE_N = 100.0


@dataclass
class Check:
    """One verification row: analytic against simulated, relative error against tolerance."""

    case: str
    quantity: str
    analytic: float
    simulated: float
    tolerance: float

    @property
    def rel_error(self) -> float:
        return abs(self.simulated - self.analytic) / max(abs(self.analytic), 1e-300)

    @property
    def passed(self) -> bool:
        return bool(np.isfinite(self.simulated) and self.rel_error <= self.tolerance)

    def as_dict(self) -> dict:
        return dict(case=self.case, quantity=self.quantity, analytic=self.analytic, simulated=self.simulated,
                    rel_error=self.rel_error, tolerance=self.tolerance, passed=self.passed)


def _base_case(speed_kmh: float, precision: str = "float64"):
    """A case used only for its pantograph/scenario fields: a near-massless one-stage head."""
    from warpcat.spec.load import load_case

    return load_case("benchmark-55m").with_overrides({
        "pantograph.masses_kg": [0.01], "pantograph.stiffness_N_per_m": [0.0],
        "pantograph.damping_N_s_per_m": [0.0], "pantograph.friction_N": [0.0],
        "pantograph.static_force_N": FORCE_N, "pantograph.aero_a_N_per_kmh2": 0.0,
        "scenario.speed_kmh": speed_kmh, "scenario.contact_stiffness_N_per_m": 1.0e4,
        "scenario.precision": precision, "scenario.sample_rate_hz": 5000.0,
    })


def string_system(L=100.0, T=20000.0, rho=1.35, EA=1.44e7, EI=0.0, h=0.25, speed_kmh=100.0,
                  record_x=(0.25, 0.5, 0.75), rigid=False, precision="float64", duration_s=None) -> System:
    """A straight fixed-fixed wire without gravity, under a moving one-stage "pantograph".

    L [m], T [N], rho [kg/m], EA [N], EI [N m^2], h element length [m]. The records of
    "uplift" are the vertical displacements at the fractions ``record_x`` of L.
    """
    case = _base_case(speed_kmh, precision)
    n_el = int(round(L / h))
    x = np.linspace(0.0, L, n_el + 1)
    n = len(x)
    X = np.stack([x, np.zeros(n), np.zeros(n)], axis=1)
    i, j = np.arange(n - 1), np.arange(1, n)
    le = np.diff(x)
    L0 = le / (1 + T / EA)
    mass = np.zeros(n)
    np.add.at(mass, i, rho * le / 2)
    np.add.at(mass, j, rho * le / 2)
    fixed = np.zeros((n, 3), bool)
    fixed[[0, -1]] = True
    if rigid:
        fixed[:] = True
    dX = X[j] - X[i]
    Lr = np.linalg.norm(dX, axis=1)
    h1, h2 = le[:-1], le[1:]
    a = 2 / ((h1 + h2) * h1)
    c = 2 / ((h1 + h2) * h2)
    bend = EI > 0
    rec = np.array([int(round(f * n_el)) for f in record_x], dtype=np.int32)
    kc = case.scenario.contact_stiffness_N_per_m
    topo = Topology(
        bar_i=i.astype(np.int32), bar_j=j.astype(np.int32), bar_tonly=np.zeros(n - 1, np.int32),
        bar_dropper=np.full(n - 1, -1, np.int32),
        bend_i=(i[:-1] if bend else i[:0]).astype(np.int32), bend_j=(i[1:] if bend else i[:0]).astype(np.int32),
        bend_k=(j[1:] if bend else i[:0]).astype(np.int32), spring_node=np.zeros(0, np.int32),
        cw_node=np.arange(n, dtype=np.int32), cw_start=np.array([0, n], np.int32), support_node=rec,
        bar_kind=np.full(n - 1, BAR_WIRE),
        dropper_bar=np.zeros(0, np.int32),
    )
    line = LineArrays(
        bar_dX=dX, bar_L=Lr, bar_T0=EA / L0 * (Lr - L0), bar_k=EA / L0, bar_ct=np.zeros(n - 1),
        bar_ca=np.zeros(n - 1),
        bend_abc=np.stack([a, -(a + c), c], 1) if bend else np.zeros((0, 3)),
        bend_EIw=EI * (h1 + h2) / 2 if bend else np.zeros(0),
        spring_k=np.zeros(0), spring_c=np.zeros(0),
        inv_mass=np.where(fixed, 0.0, 1.0 / mass[:, None]), mass=mass, f_static=np.zeros((n, 3)),
        cw_x=x, cw_y=np.zeros(n), cw_z=np.zeros(n),
    )
    c_ax = math.sqrt(EA / rho)
    dt = 0.5 * h / c_ax
    fs = case.scenario.sample_rate_hz
    sps = int(math.ceil(1 / fs / dt))
    dur = duration_s if duration_s is not None else L / (speed_kmh * KMH)
    n_samples = int(dur * fs)
    statics = SimpleNamespace(mesh=SimpleNamespace(n_nodes=n, support_x_m=x[rec]), X_m=X, mass_kg=mass)
    variant = VariantParams(
        alpha=0.0, beta=0.0, dt=1 / fs / sps, speed=speed_kmh * KMH, spacing=0.0, kc=kc,
        head_z0=FORCE_N / kc, line_x0=0.0, line_x1=L, p_mass=np.array([0.01]), p_k=np.zeros(1),
        p_c=np.zeros(1), p_mu=np.zeros(1), p_vreg=1e-3, p_uplift=FORCE_N, strip_half=0.6,
    )
    return System(case=case, statics=statics, topology=topo, line=line, variant=variant, dt_stable_s=dt,
                  dt_s=1 / fs / sps, steps_per_sample=sps, n_steps=n_samples * sps, topology_key=("string", n))


def moving_force_deflection(x, t, v, L, T, rho, F=FORCE_N, modes=4000):
    """Exact deflection of a fixed-fixed string under a constant force F moving at v from x=0 at t=0 [m].

    Modal series: w = sum_n 2F/(rho L) sin(n pi x/L) [sin(W t) - (W/w_n) sin(w_n t)] / (w_n^2 - W^2),
    with w_n = n pi c/L, W = n pi v/L, c = sqrt(T/rho) (the d'Alembert solution expanded in modes).
    """
    c = math.sqrt(T / rho)
    nn = np.arange(1, modes + 1)
    wn = nn * math.pi * c / L
    W = nn * math.pi * v / L
    q = 2 * F / (rho * L) * (np.sin(W * t) - W / wn * np.sin(wn * t)) / (wn ** 2 - W ** 2)
    return float(np.sum(q * np.sin(nn * math.pi * x / L)))


def _run(system: System, device="cpu", initial_u=None):
    init_warp(device)
    batch = Batch([system], device)
    if initial_u is not None:
        u = np.zeros((1, len(initial_u), 3))
        u[0, :, 2] = initial_u
        batch.state.u.assign(u.astype(batch.np_float))
    run_to_end(make_stepper(batch))
    return Result.from_batch(batch, {}), batch


def check_moving_force(ratio: float, L=100.0, T=20000.0, rho=1.35, h=0.25, tol=0.02) -> list[Check]:
    """Deflection under a force moving at ``ratio`` times the wave speed, at 0.25, 0.5, 0.75 L."""
    c = math.sqrt(T / rho)
    v = ratio * c
    sys_ = string_system(L=L, T=T, rho=rho, h=h, speed_kmh=v / KMH)
    res, _ = _run(sys_)
    out = []
    for k, f in enumerate((0.25, 0.5, 0.75)):
        t = f * L / v
        # the recorded sample whose interval ends closest to t; deflection at the load's node
        s = int(round(t * res.sample_rate_hz)) - 1
        sim = res.uplift_m[0, k, s]
        exact = moving_force_deflection(f * L, res.time_s[s], v, L, T, rho)
        out.append(Check(f"string, force at {ratio:g} c", f"deflection at {f:g} L [mm]", exact * 1e3, sim * 1e3, tol))
    return out


def _frequency(signal: np.ndarray, fs: float) -> float:
    """Dominant frequency of a zero-mean signal by zero crossings, linearly interpolated [Hz]."""
    s = signal - signal.mean()
    idx = np.nonzero((s[:-1] < 0) & (s[1:] >= 0))[0]
    tc = idx + (-s[idx]) / (s[idx + 1] - s[idx])
    return float((len(tc) - 1) / ((tc[-1] - tc[0]) / fs))


def check_frequencies(L=20.0, T=20000.0, rho=1.35, EI=0.0, h=0.25, modes=(1, 2, 3), tol=0.002) -> list[Check]:
    """Natural frequencies from free vibration in a pure mode shape (string, or pinned beam if EI > 0)."""
    out = []
    for n in modes:
        f_exact = n / (2 * L) * math.sqrt(T / rho) * math.sqrt(1 + (n * math.pi) ** 2 * EI / (T * L ** 2))
        periods = 8
        sys_ = string_system(L=L, T=T, rho=rho, EI=EI, h=h, speed_kmh=1e-6, record_x=(0.5 / n,),
                             duration_s=periods / f_exact)
        sys_.variant.p_uplift = 0.0
        sys_.variant.line_x1 = -1.0  # an empty line: the head is never on the wire
        x = np.linspace(0, L, sys_.statics.mesh.n_nodes)
        res, _ = _run(sys_, initial_u=0.01 * np.sin(n * math.pi * x / L))
        f_sim = _frequency(res.uplift_m[0, 0], res.sample_rate_hz)
        what = "beam" if EI > 0 else "string"
        out.append(Check(f"taut {what}" + (f" EI={EI:g}" if EI else ""), f"f{n} [Hz]", f_exact, f_sim, tol))
    return out


def check_energy(L=100.0, T=20000.0, rho=1.35, h=0.25, tol=1e-3) -> list[Check]:
    """Total energy of the undamped string in free vibration: initial against final."""
    sys_ = string_system(L=L, T=T, rho=rho, h=h, speed_kmh=1e-6, duration_s=1.0)
    sys_.variant.p_uplift = 0.0
    sys_.variant.line_x1 = -1.0  # an empty line: the head is never on the wire
    n = sys_.statics.mesh.n_nodes
    x = np.linspace(0, L, n)
    u0 = 0.05 * np.sin(math.pi * x / L) + 0.02 * np.sin(3 * math.pi * x / L)
    res, batch = _run(sys_, initial_u=u0)
    a, tp = sys_.line, sys_.topology

    def energy(u, vel):
        du = u[tp.bar_j] - u[tp.bar_i]
        l = np.linalg.norm(a.bar_dX + du, axis=1)
        dl = l - a.bar_L
        strain = np.sum(a.bar_T0 * dl + 0.5 * a.bar_k * dl ** 2)
        return strain + 0.5 * np.sum(a.mass[:, None] * vel ** 2)

    E0 = energy(np.stack([0 * x, 0 * x, u0], 1), np.zeros((n, 3)))
    u1 = batch.state.u.numpy()[0].astype(float)
    # the stored velocity is the leapfrog's half-step velocity: its energy differs from the exact
    # one by O((omega dt)^2), far below the tolerance here
    v1 = batch.state.vel.numpy()[0].astype(float)
    E1 = energy(u1, v1)
    return [Check("string, free vibration, undamped", "total energy [J]", E0, E1, tol)]


def check_sag(L=50.0, H=20000.0, rho=1.35, EA=1.44e7, h=0.25, tol=1e-3) -> list[Check]:
    """Mid-span sag of a wire between two fixed points at equal height, H horizontal tension."""
    w = rho * 9.81
    n_el = int(round(L / h))
    x = np.linspace(0, L, n_el + 1)
    n = len(x)
    sag_exact = H / w * (math.cosh(w * L / (2 * H)) - 1)
    # unstretched lengths chosen for horizontal tension H on the exact catenary shape
    z_cat = H / w * (np.cosh(w * (x - L / 2) / H) - math.cosh(w * L / (2 * H)))
    X_exact = np.stack([x, 0 * x, z_cat], 1)
    d = np.diff(X_exact, axis=0)
    l = np.linalg.norm(d, axis=1)
    T_el = H * l / np.abs(d[:, 0])
    L0 = l / (1 + T_el / EA)
    bars = Bars(np.arange(n - 1), np.arange(1, n), np.zeros(n - 1, int), EA / L0, L0, np.zeros(n - 1, bool),
                np.zeros(n - 1, int))
    mass = np.zeros(n)
    np.add.at(mass, bars.i, rho * l / 2)  # rho per length of the tensioned wire, as in the catenary
    np.add.at(mass, bars.j, rho * l / 2)
    f = np.zeros((n, 3))
    f[:, 2] = -mass * 9.81
    fixed = np.zeros((n, 3), bool)
    fixed[[0, -1]] = True
    X0 = np.stack([x, 0 * x, 0 * x], 1)
    X0[:, 2] = -4 * 0.9 * sag_exact * x * (L - x) / L ** 2  # a wrong start: Newton must find the shape
    Xs, _, _ = newton_equilibrium(X0, bars, f, fixed)
    sim = -Xs[n // 2, 2]
    return [Check("wire under its weight", "mid-span sag [mm]", sag_exact * 1e3, sim * 1e3, tol)]


def check_rigid_contact(tol=1e-6) -> list[Check]:
    """On a rigid straight wire the contact force equals the uplift force at every sample."""
    sys_ = string_system(L=50.0, rigid=True, speed_kmh=200.0)
    res, _ = _run(sys_)
    on = np.isfinite(res.head_x_m[0, 0])
    worst = res.contact_force_N[0, 0, on][np.argmax(np.abs(res.contact_force_N[0, 0, on] - FORCE_N))]
    return [Check("rigid wire", "contact force, worst sample [N]", FORCE_N, float(worst), tol)]


def check_dropper_statics(tol=1e-3) -> list[Check]:
    """benchmark-55m statics: middle-span dropper lengths against the closed-form calculation (1 mm)."""
    from warpcat.model.statics import solve_statics
    from warpcat.spec.load import load_case

    case = load_case("benchmark-55m")
    st = solve_statics(case)
    mid = case.catenary.spans // 2 - 1
    here = st.mesh.dropper_span == mid
    fe, cf = st.dropper_lengths_m[here], st.classical.dropper_length_m[here]
    out = []
    for k in (0, len(fe) // 2):
        out.append(Check("benchmark-55m statics", f"dropper {k + 1} length, span {mid + 1} [m]", float(cf[k]),
                         float(fe[k]), tol / cf[k]))
    return out


def run_all() -> list[Check]:
    """Every built-in check, in the order of the module docstring."""
    checks = []
    checks += check_moving_force(0.5)
    checks += check_moving_force(0.7)
    checks += check_frequencies()
    checks += check_frequencies(EI=2000.0, modes=(1, 3))
    checks += check_sag()
    checks += check_energy()
    checks += check_rigid_contact()
    checks += check_dropper_statics()
    return checks
