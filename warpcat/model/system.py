"""The discrete model the engine advances, for one variant: :func:`build_system`.

:func:`build_system` turns a case and its statics into the typed arrays of
:mod:`warpcat.model.arrays` (NumPy, float64, SI units) and the time step;
:class:`warpcat.engine.batch.Batch` stacks systems of equal topology for a device.
Stiffness-proportional (beta) damping is applied to the transverse (tension) stiffness of the
wires, their bending, the droppers and the support springs, not to the wires' axial stiffness: the
axial modes reach ~2.6e4 rad/s at 0.25 m elements, where beta = 1e-4 s would over-damp them
(zeta = beta omega / 2 > 1) and cut the explicit stable step about three-fold; the vertical
dynamics that the data's damping describes is the transverse one (docs/engine.md).
"""
from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import numpy as np

from warpcat.errors import InputError
from warpcat.model.arrays import LineArrays, Topology, VariantParams
from warpcat.model.irregularity import worn_bending_ratio
from warpcat.model.mesh import CONTACT, MESSENGER, STITCH, YOKE
from warpcat.model.line import solve_line_statics
from warpcat.model.statics import BAR_DROPPER, BAR_WIRE, Statics, beam_forces, chain_triplets, yoke_wire
from warpcat.spec.case import Case

KMH = 1.0 / 3.6  # m/s per km/h
MAX_STEPS = 100_000_000  # a run longer than this is a wrong input (days of computing), not a study
#: contact wires whose first nodes are this close [m] start together (the statics moves the ends of
#: equal wires by different roundings)
START_TOLERANCE_M = 1e-6


@dataclass
class System:
    """Everything the engine needs for one variant.

    topology, line: shared read-only by the systems of one line (cached, see :func:`line_statics`);
    variant: this variant's parameters (its own object);
    dt_stable_s: the stable limit of the explicit step [s]; dt_s: the time step [s], an integer
    number ``steps_per_sample`` of which make one recorded sample; n_steps: steps of the run;
    topology_key: equal for systems that can share a batch (spans, droppers, element count, ...).
    """

    case: Case
    statics: Statics
    topology: Topology
    line: LineArrays
    variant: VariantParams
    dt_stable_s: float
    dt_s: float
    steps_per_sample: int
    n_steps: int
    topology_key: tuple


def _bending(statics: Statics, case: Case):
    """Bending triplets (i, j, k), coefficients (a, b, c) and EI*w [N m^3] of every wire.

    Linearised curvature at node j of a chain (:func:`warpcat.model.statics.chain_triplets`):
    kappa = a u_i + b u_j + c u_k; energy EI/2 kappa^2 w. A yoke (a twin contact wire's shared dropper)
    is a chain of three nodes with the EI of :func:`warpcat.model.statics.yoke_wire`.
    A worn contact wire's EI follows the wear at the triplet's middle node (model/irregularity.py).
    Each contact wire (a twin contact wire too) has its own EI.
    """
    cat = case.catenary
    EI = {CONTACT: cat.contact_wire.EI_N_m2, MESSENGER: cat.messenger_wire.EI_N_m2,
          STITCH: cat.stitch_wire.EI_N_m2 if cat.stitch_wire else 0.0}
    if cat.twin_contact_wire is not None and cat.twin_contact_wire.yoke:
        EI[YOKE] = yoke_wire(cat.twin_contact_wire).EI_N_m2
    X = statics.X_m
    real = statics.realisation
    I, J, K, abc, EIw = [], [], [], [], []
    mesh = statics.mesh
    for c, kind, w in zip(mesh.chains, mesh.chain_kind, mesh.chain_wire_index()):
        EI_c = cat.contact_wires[w].EI_N_m2 if kind == CONTACT else EI[kind]
        if EI_c <= 0 or len(c) < 3:
            continue
        i, j, k, weights, length = chain_triplets(X, c)
        I.append(i); J.append(j); K.append(k)
        abc.append(weights)
        EIw.append(EI_c * length / 2)
        if kind == CONTACT and real is not None and np.any(real.node_wear):
            EIw[-1] = EIw[-1] * worn_bending_ratio(real.node_wear[c[1:-1]])
    if not I:
        z = np.zeros(0, int)
        return z, z, z, np.zeros((0, 3)), np.zeros(0)
    return (np.concatenate(I), np.concatenate(J), np.concatenate(K), np.concatenate(abc), np.concatenate(EIw))


def stable_time_step(statics: Statics, line: LineArrays, topo: Topology, case: Case) -> float:
    """Upper bound of the explicit stable time step [s], damping included.

    Gershgorin: every eigenvalue of M^-1 K is below max_i sum_j |K_ij| / m_i, so
    omega_max^2 <= max_i (row sum_i / m_i). With damping ratio zeta of the same row the
    central-difference limit is dt <= 2/omega (sqrt(1 + zeta^2) - zeta).
    """
    n = statics.mesh.n_nodes
    row = np.zeros(n)      # all stiffness
    row_d = np.zeros(n)    # beta-damped stiffness
    k = line.bar_k
    T_over_L = np.abs(line.bar_T0) / line.bar_L
    stiff = 2 * (k + T_over_L)
    damped = np.where(topo.bar_kind == BAR_WIRE, 2 * T_over_L, np.where(topo.bar_kind == BAR_DROPPER, 2 * k, 0.0))
    for ends in (topo.bar_i, topo.bar_j):
        np.add.at(row, ends, stiff)
        np.add.at(row_d, ends, damped)
    if len(topo.bend_i):
        abc = np.abs(line.bend_abc)
        s = abc.sum(axis=1) * line.bend_EIw
        for col, ends in enumerate((topo.bend_i, topo.bend_j, topo.bend_k)):
            np.add.at(row, ends, abc[:, col] * s)
            np.add.at(row_d, ends, abc[:, col] * s)
    np.add.at(row, topo.spring_node, line.spring_k)
    np.add.at(row_d, topo.spring_node, line.spring_k)
    for cw in statics.mesh.contact_chains:  # the head can touch every contact wire
        row[cw] += 2 * case.scenario.contact_stiffness_N_per_m
    free = ~np.all(statics.fixed_dynamic, axis=1)
    m = statics.mass_kg[free]
    omega = np.sqrt(row[free] / m)
    zeta = case.catenary.damping.rayleigh_beta_s * np.sqrt(row_d[free] / m) / 2 + \
        case.catenary.damping.rayleigh_alpha_per_s / (2 * np.maximum(omega, 1e-12))
    # 2/omega (sqrt(1 + zeta^2) - zeta), written without the cancellation at large zeta
    dt_cat = np.min(2 / omega / (np.sqrt(1 + zeta ** 2) + zeta))
    # pantograph stages: springs above/below plus contact on the head; dampers and friction
    pan = case.pantograph
    mk = np.asarray(pan.masses_kg)
    kk = np.asarray(pan.stiffness_N_per_m)
    friction = np.asarray(pan.friction_N or [0.0] * pan.stages)
    cc = np.asarray(pan.damping_N_s_per_m) + friction / pan.friction_velocity_m_per_s
    k_row = kk + np.concatenate([[case.scenario.contact_stiffness_N_per_m], kk[:-1]])
    c_row = cc + np.concatenate([[0.0], cc[:-1]])
    w_p = np.sqrt(2 * k_row / mk)
    z_p = c_row / (2 * mk * w_p)
    dt_pan = np.min(2 / w_p / (np.sqrt(1 + z_p ** 2) + z_p))
    return float(min(dt_cat, dt_pan))


def dropper_index_of_bars(dropper_bar: np.ndarray, n_bars: int) -> np.ndarray:
    """For every bar its dropper number (position in ``dropper_bar``), -1 for other bars."""
    out = np.full(n_bars, -1, np.int32)
    out[dropper_bar] = np.arange(len(dropper_bar), dtype=np.int32)
    return out


@functools.lru_cache(maxsize=32)
def _statics_of(catenary_repr: str, catenary, element_length_m: float) -> Statics:
    return solve_line_statics(catenary, element_length_m)


def line_statics(case: Case) -> Statics:
    """The static state of a case's line, solved once per distinct line: the statics depend only on
    the catenary and the element length, so the variants of a speed or pantograph sweep share it
    (a process-wide cache of the last 32 lines; the Statics are not modified by their users)."""
    return _statics_of(repr(case.catenary), case.catenary, float(case.scenario.element_length_m))


def support_springs(case: Case, mesh) -> tuple[np.ndarray, np.ndarray]:
    """The vertical support springs of the dynamics (they act about the static position): spring
    messenger supports and interior spring steady arms (one per contact wire at every interior support,
    wire-major). Returns (node, shape (n,); k [N/m], shape (n,))."""
    nodes, k = [], []
    sup = case.catenary.supports
    if sup.messenger_support == "spring":
        nodes.append(mesh.support_messenger_node)
        k.append(np.full(len(mesh.support_messenger_node), sup.messenger_support_stiffness_N_per_m))
    if sup.steady_arm == "spring" and sup.steady_arm_stiffness_N_per_m > 0:
        inner = mesh.support_contact_nodes[:, 1:-1].reshape(-1)
        nodes.append(inner)
        k.append(np.full(len(inner), sup.steady_arm_stiffness_N_per_m))
    if not nodes:
        return np.zeros(0, int), np.zeros(0)
    return np.concatenate(nodes).astype(int), np.concatenate(k)


def contact_wire_nodes(mesh) -> tuple[np.ndarray, np.ndarray]:
    """The contact-wire nodes of every contact wire, wire after wire (each in order along the line),
    and where each wire starts among them: (nodes, shape (C,); starts, shape (W + 1,), int32)."""
    chains = mesh.contact_chains
    start = np.concatenate([[0], np.cumsum([len(c) for c in chains])]).astype(np.int32)
    return np.concatenate(chains).astype(np.int32), start


_LINE_PARTS: dict = {}  # (catenary repr, element length) -> (statics, line arrays, topology)


def _line_part(st: Statics, case: Case) -> tuple[LineArrays, Topology]:
    """The arrays and the topology of a system that depend on the line alone (its statics and its
    catenary), computed once per line: the variants of a speed or pantograph sweep share them (read
    only; a process-wide cache of the last 32 lines, checked against the Statics object itself)."""
    key = (repr(case.catenary), float(case.scenario.element_length_m))
    hit = _LINE_PARTS.get(key)
    if hit is not None and hit[0] is st:
        return hit[1], hit[2]
    if st.sections is not None:  # a line of tension sections: each section's arrays, side by side
        line, topo = merge_line_parts([_line_part(s, section_case(case, c))
                                       for s, c in zip(st.sections, case.catenary.tension_sections)],
                                      [s.mesh for s in st.sections])
    else:
        line, topo = _section_part(st, case)
    for a in list(vars(line).values()) + list(vars(topo).values()):
        a.flags.writeable = False  # shared by the variants of the line
    if len(_LINE_PARTS) >= 32:
        _LINE_PARTS.pop(next(iter(_LINE_PARTS)))
    _LINE_PARTS[key] = (st, line, topo)
    return line, topo


def section_case(case: Case, catenary) -> Case:
    """``case`` with one tension section's catenary (for the arrays of that section; not re-validated:
    the section's catenary was checked when the case was built)."""
    return dataclasses.replace(case, catenary=catenary)


def merge_line_parts(parts: list[tuple[LineArrays, Topology]], meshes: list) -> tuple[LineArrays, Topology]:
    """The arrays of a line of tension sections from its sections' (``parts``, in order; ``meshes``:
    the sections' meshes): every float array one section after the other, every index shifted by the
    nodes, bars, droppers, contact-wire nodes and contact wires of the sections before."""
    lines, topos = [p[0] for p in parts], [p[1] for p in parts]
    node = np.cumsum([0] + [m.n_nodes for m in meshes[:-1]])
    bar = np.cumsum([0] + [t.n_bars for t in topos[:-1]])
    dropper = np.cumsum([0] + [t.n_droppers for t in topos[:-1]])
    cw = np.cumsum([0] + [len(t.cw_node) for t in topos[:-1]])
    wire = np.cumsum([0] + [t.n_contact_wires for t in topos[:-1]])

    def shifted(name, offsets):
        return np.concatenate([getattr(t, name) + o for t, o in zip(topos, offsets)]).astype(np.int32)

    topo = Topology(
        bar_i=shifted("bar_i", node), bar_j=shifted("bar_j", node),
        bar_tonly=np.concatenate([t.bar_tonly for t in topos]),
        bar_dropper=np.concatenate([np.where(t.bar_dropper >= 0, t.bar_dropper + o, -1)
                                    for t, o in zip(topos, dropper)]).astype(np.int32),
        bend_i=shifted("bend_i", node), bend_j=shifted("bend_j", node), bend_k=shifted("bend_k", node),
        spring_node=shifted("spring_node", node), cw_node=shifted("cw_node", node),
        cw_start=np.concatenate([[0]] + [t.cw_start[1:] + o for t, o in zip(topos, cw)]).astype(np.int32),
        support_node=shifted("support_node", node), bar_kind=np.concatenate([t.bar_kind for t in topos]),
        dropper_bar=shifted("dropper_bar", bar), support_wire=shifted("support_wire", wire),
    )
    line = LineArrays(**{f.name: np.concatenate([getattr(a, f.name) for a in lines])
                         for f in dataclasses.fields(LineArrays)})
    return line, topo


def _section_part(st: Statics, case: Case) -> tuple[LineArrays, Topology]:
    """:func:`_line_part` of one tension section."""
    mesh = st.mesh
    bars = st.bars
    X = st.X_m
    beta = case.catenary.damping.rayleigh_beta_s
    dX = X[bars.j] - X[bars.i]
    L = np.linalg.norm(dX, axis=1)
    T0 = st.tension_N
    ct = np.where(bars.kind == BAR_WIRE, beta * T0 / L, 0.0)
    ca = np.where(bars.kind == BAR_DROPPER, beta * bars.k_N_per_m, 0.0)
    bi, bj, bk, abc, EIw = _bending(st, case)

    # static loads minus the static bar forces: ~0 at free DOFs (the statics residual); a yoke's bending
    # carries a static force (the dynamics' bending is linear about the static shape, from zero)
    f_static = st.external_N + beam_forces(X, bars)
    e0T = (T0 / L)[:, None] * dX
    np.add.at(f_static, bars.i, e0T)
    np.add.at(f_static, bars.j, -e0T)
    f_static[st.fixed_dynamic] = 0.0

    spring_node, spring_k = support_springs(case, mesh)

    inv_mass = np.where(st.fixed_dynamic, 0.0, 1.0 / st.mass_kg[:, None])
    cw, cw_start = contact_wire_nodes(mesh)
    support_node, support_wire = mesh.support_points()
    dropper_bar = np.nonzero(bars.kind == BAR_DROPPER)[0].astype(np.int32)
    topo = Topology(
        bar_i=bars.i.astype(np.int32), bar_j=bars.j.astype(np.int32),
        bar_tonly=bars.tension_only.astype(np.int32), bar_dropper=dropper_index_of_bars(dropper_bar, len(bars.i)),
        bend_i=bi.astype(np.int32), bend_j=bj.astype(np.int32), bend_k=bk.astype(np.int32),
        spring_node=spring_node.astype(np.int32), cw_node=cw.astype(np.int32), cw_start=cw_start,
        support_node=support_node.astype(np.int32), bar_kind=bars.kind, dropper_bar=dropper_bar,
        support_wire=support_wire.astype(np.int32),
    )
    line = LineArrays(
        bar_dX=dX, bar_L=L, bar_T0=T0, bar_k=bars.k_N_per_m, bar_ct=ct, bar_ca=ca,
        bend_abc=abc, bend_EIw=EIw, spring_k=spring_k, spring_c=beta * spring_k,
        inv_mass=inv_mass, mass=st.mass_kg, f_static=f_static, cw_x=X[cw, 0], cw_y=X[cw, 1], cw_z=X[cw, 2],
    )
    return line, topo


def build_systems(cases) -> list[System]:
    """The systems of ``cases``, which must share one topology (a batch); an InputError otherwise."""
    systems = [build_system(c) for c in cases]
    keys = {s.topology_key for s in systems}
    if len(keys) > 1:
        raise InputError("<api>", "cases", f"{len(keys)} topologies",
                         "one topology per simulate() call (equal spans, droppers, element count); "
                         "sweeps group variants by topology")
    return systems


def build_system(case: Case, statics: Statics | None = None) -> System:
    """Engine arrays of one variant (float64, SI). Raises InputError for a too large time step."""
    sc = case.scenario
    st = statics if statics is not None else line_statics(case)
    mesh = st.mesh
    X = st.X_m
    line, topo = _line_part(st, case)
    chains = mesh.contact_chains
    pan = case.pantograph
    uplift = pan.uplift_force_N(sc.speed_kmh)
    kc = sc.contact_stiffness_N_per_m
    # the head starts where the line starts, on the first node of the contact wires that start there (the
    # last of them, so that it is on all), in static contact with them: penetration F / (their number kc)
    # below the lowest of them
    starts = np.array([X[c[0], 0] for c in chains])
    first = [c[0] for c, x in zip(chains, starts) if x <= starts.min() + START_TOLERANCE_M]
    line_x0 = float(max(X[n, 0] for n in first))
    line_x1 = float(max(X[c[-1], 0] for c in chains))
    head_z0 = float(min(X[n, 2] for n in first)) + uplift / (len(first) * kc)
    if st.sections is None:
        dt_stable = stable_time_step(st, line, topo, case)
    else:  # the smallest of the sections' (each section's arrays are cached by _line_part)
        dt_stable = min(stable_time_step(s, *_line_part(s, section_case(case, c)), section_case(case, c))
                        for s, c in zip(st.sections, case.catenary.tension_sections))
    sample_dt = 1.0 / sc.sample_rate_hz
    if sc.time_step_s > 0:
        if sc.time_step_s > dt_stable:
            raise InputError(case.source, "scenario.time_step_s", sc.time_step_s,
                             f"above the stable limit of the explicit scheme, {dt_stable:.4g} s for this mesh "
                             f"(use 0 for the automatic step, or at most {dt_stable:.4g})")
        dt_target = sc.time_step_s
    else:
        dt_target = sc.time_step_safety * dt_stable
    steps_per_sample = int(np.ceil(sample_dt / dt_target - 1e-9))
    dt = sample_dt / steps_per_sample  # an integer number of steps per recorded sample
    fr = pan.friction_N or (0.0,) * pan.stages
    variant = VariantParams(
        alpha=case.catenary.damping.rayleigh_alpha_per_s, beta=case.catenary.damping.rayleigh_beta_s, dt=dt,
        speed=sc.speed_kmh * KMH, spacing=sc.pantograph_spacing_m, kc=kc, head_z0=head_z0,
        line_x0=line_x0, line_x1=line_x1,
        p_mass=np.asarray(pan.masses_kg, float), p_k=np.asarray(pan.stiffness_N_per_m, float),
        p_c=np.asarray(pan.damping_N_s_per_m, float), p_mu=np.asarray(fr, float),
        p_vreg=pan.friction_velocity_m_per_s, p_uplift=uplift, strip_half=pan.contact_strip_length_m / 2,
    )
    # run until the last pantograph leaves the line
    duration = (line_x1 - line_x0 + (sc.pantographs - 1) * sc.pantograph_spacing_m) / (sc.speed_kmh * KMH)
    n_samples = int(np.floor(duration / sample_dt))
    n_steps = n_samples * steps_per_sample
    if n_steps > MAX_STEPS:
        raise InputError(
            case.source, "scenario.time_step_s", sc.time_step_s,
            f"the time step of this case, {dt:.3g} s (stable limit {dt_stable:.3g} s), needs {n_steps:.3g} "
            "steps for the run "
            f"over {line_x1 - line_x0:.0f} m at {sc.speed_kmh:g} km/h, more than {MAX_STEPS:.0e}: a speed "
            "too low, a stiffness too high or a mass too small (scenario.contact_stiffness_N_per_m, the wires' "
            "EA_N, the dropper and support stiffnesses, pantograph.masses_kg), or scenario.sample_rate_hz too high")
    key = mesh.topology_key() + (sc.pantographs, pan.stages, len(topo.spring_node), len(topo.bend_i))
    return System(case=case, statics=st, topology=topo, line=line, variant=variant, dt_stable_s=dt_stable, dt_s=dt,
                  steps_per_sample=steps_per_sample, n_steps=n_samples * steps_per_sample, topology_key=key)
