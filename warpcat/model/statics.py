"""Static equilibrium of the full nonlinear 3-D catenary model.

Recipe (docs/engine.md):
1. the closed-form calculation (:mod:`warpcat.model.classical`) gives the design geometry and
   first dropper lengths;
2. every bar gets its unstretched length so that it carries the classical force in the design
   geometry (wires: tension H / cos of its slope; droppers: their force; locators: the pull-off);
3. Newton's method solves the nonlinear equilibrium of all nodes (wire elements as geometrically
   nonlinear bars, tension-only droppers, hinged locators, gravity, constant tension at
   compensated wire ends), with the exact tangent stiffness, in float64;
4. the dropper lengths are corrected by the remaining contact-wire height error at the droppers
   and 3 is repeated, until the contact wire passes through its design height at every dropper
   (form-finding; the design height includes an imposed height profile of [catenary.irregularity]);
5. a line as built (:mod:`warpcat.model.irregularity`: dropper-length, steady-arm height and
   stagger errors, wear) is solved once more by Newton's method with the droppers as cut: the
   steady arms, installed at the form-found position, are springs about their registration point
   (a hinged arm's pin moves instead), the worn contact wire is lighter and softer.

During statics the messenger supports are fixed at their design height and spring steady arms
carry nothing (their springs act about the static position in the dynamics); the support
reactions become the springs' preloads.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from warpcat.errors import SimulationError
from warpcat.model.classical import G, ClassicalStatics, classical_statics, messenger_tension_changes
from warpcat.model.irregularity import Realisation, realise
from warpcat.model.mesh import CONTACT, MESSENGER, STITCH, YOKE, Mesh, build_mesh
from warpcat.spec.case import Case
from warpcat.spec.parts import WireSpec

BAR_WIRE, BAR_DROPPER, BAR_LOCATOR, BAR_TIE = 0, 1, 2, 3
#: axial stiffness of the ties that hold a yoke's middle to its wires along the line [N/m]: far above the
#: dropper's geometric stiffness there (its tension over its length, some 1e2 N/m), far below a wire
#: element's EA / h (above 1e7 N/m); a numerical device, not a property of the yoke (:func:`yoke_ties`)
YOKE_TIE_STIFFNESS_N_PER_M = 1.0e4


@dataclass
class Bars:
    """All two-node bars of the model: wire elements, droppers, locators; and the yokes' bending.

    i, j: end nodes, shape (n_bars,); kind: BAR_WIRE / BAR_DROPPER / BAR_LOCATOR / BAR_TIE (a yoke's)
    k_N_per_m: axial stiffness EA/L0 (or the given dropper stiffness) [N/m]
    L0_m: unstretched length [m]; tension_only: True for droppers
    wire: CONTACT / MESSENGER / STITCH / YOKE for wire elements, -1 otherwise
    beam_nodes, beam_abc, beam_EIw: the bending triplets of the yokes (twin contact wires on shared
        droppers; None without): nodes (i, j, k), shape (m, 3), curvature weights [1/m^2], shape (m, 3),
        EI times the length share [N m^3], shape (m,). A yoke is straight at rest, so its bending is
        linear in the positions: kappa = sum_c a_c X_c in y and z, force -a_c EIw kappa on node c (the
        dynamics' bending law; the statics leaves out the wires' own bending).
    """

    i: np.ndarray
    j: np.ndarray
    kind: np.ndarray
    k_N_per_m: np.ndarray
    L0_m: np.ndarray
    tension_only: np.ndarray
    wire: np.ndarray
    beam_nodes: np.ndarray | None = None
    beam_abc: np.ndarray | None = None
    beam_EIw: np.ndarray | None = None


@dataclass
class Statics:
    """Static state of one catenary.

    X_m: static node positions [m], shape (n_nodes, 3)
    mass_kg: lumped node masses [kg], shape (n_nodes,)
    gravity_N: static gravity load of every node [N], shape (n_nodes, 3)
    external_N: constant external loads in the dynamics (gravity, compensation, spring preloads) [N]
    fixed_static, fixed_dynamic: fixed degrees of freedom, shape (n_nodes, 3)
    bars: the bars, with tension_N their static tension [N]
    dropper_lengths_m: static dropper length (clamp to clamp) [m], shape (n_droppers,), in the mesh's
        dropper order (span by span, and with W > 1 contact wires on their own droppers wire-major;
        ``mesh.dropper_span``, ``dropper_index`` and ``dropper_wire`` say where each is, and
        :meth:`dropper_rows` groups them by wire and span); the same for the other per-dropper arrays below
    dropper_unstretched_m: unstretched dropper length [m], same shape
    dropper_forces_N: static dropper tension [N], same shape
    contact_height_at_droppers_m: achieved height [m] (a yoke's dropper: the mean of its two clamps')
    design_height_at_droppers_m: form-finding's target height [m]: the design plus an imposed profile
    messenger_height_at_droppers_m: height of the dropper's upper clamp [m]
    messenger_support_reaction_N: vertical reaction at each messenger support [N], shape (spans+1,)
    classical: the closed-form result the statics started from
    residual_N: largest out-of-balance force at the free degrees of freedom [N]
    realisation: the imperfections of a line as built, None for the design line
    sections: the statics of every tension section of a line of several (:mod:`warpcat.model.line`),
        whose union this is; None for a line of one section
    steady_arm_load_N: static vertical force of each interior spring steady arm on the contact wire
        [N], shape (W * (spans - 1),), wire-major; zero for the design line (the arm is installed where
        the wire hangs)
    """

    mesh: Mesh
    X_m: np.ndarray
    mass_kg: np.ndarray
    gravity_N: np.ndarray
    external_N: np.ndarray
    fixed_static: np.ndarray
    fixed_dynamic: np.ndarray
    bars: Bars
    tension_N: np.ndarray
    dropper_lengths_m: np.ndarray
    dropper_unstretched_m: np.ndarray
    dropper_forces_N: np.ndarray
    contact_height_at_droppers_m: np.ndarray
    design_height_at_droppers_m: np.ndarray
    messenger_height_at_droppers_m: np.ndarray
    messenger_support_reaction_N: np.ndarray
    classical: ClassicalStatics
    residual_N: float
    newton_iterations: int
    realisation: Realisation | None = None
    steady_arm_load_N: np.ndarray | None = None
    sections: list | None = None

    def dropper_rows(self) -> list[tuple[int, int, np.ndarray]]:
        """The droppers grouped as the line lists them: (contact wire, span, their indices into the
        per-dropper arrays) for every run of droppers of one wire (-1: a yoke's) in one span, in the mesh's
        order (section by section; wire by wire; span by span). A span without droppers has no row."""
        m = self.mesh
        wire = np.asarray(m.dropper_wire) if m.dropper_wire is not None else np.zeros(len(m.dropper_span), int)
        span = np.asarray(m.dropper_span)
        new_row = np.flatnonzero((np.diff(wire) != 0) | (np.diff(span) != 0)) + 1
        return [(int(wire[r[0]]), int(span[r[0]]), r) for r in np.split(np.arange(len(span)), new_row) if len(r)]

    @property
    def static_heights_m(self) -> dict:
        """Static height z [m] along x [m] of each wire: {"contact_wire": (x, z), ...}; a second contact
        wire (a twin, or the next tension section's) is "contact_wire_1" and so on (the first contact
        wire stays "contact_wire"), the messengers of further tension sections "messenger_wire_1", ...;
        "stitch_wire" is a list of them."""
        out = {}
        wire_of = self.mesh.chain_wire_index()
        messengers = 0
        for c, kind, w in zip(self.mesh.chains, self.mesh.chain_kind, wire_of):
            if kind == YOKE:  # a yoke across the wires, not a wire along the line
                continue
            name = {CONTACT: "contact_wire", MESSENGER: "messenger_wire", STITCH: "stitch_wire"}[kind]
            if kind == CONTACT and w > 0:
                name = f"contact_wire_{w}"
            if kind == MESSENGER:
                name = f"messenger_wire_{messengers}" if messengers else name
                messengers += 1
            if kind == STITCH:
                out.setdefault(name, []).append((self.X_m[c, 0], self.X_m[c, 2]))
            else:
                out[name] = (self.X_m[c, 0], self.X_m[c, 2])
        return out


def bar_forces(X: np.ndarray, bars: Bars, tangent: bool = False):
    """Nodal forces of all bars at positions X [m]; optionally the tangent stiffness (sparse).

    Returns (force [N] shape (n,3), tension [N] shape (n_bars,), K or None).
    Tension T = k (l - L0), clipped at 0 for tension-only bars; force on i: +T e, on j: -T e; plus the
    yokes' bending (``bars.beam_*``).
    """
    d = X[bars.j] - X[bars.i]
    l = np.linalg.norm(d, axis=1)
    e = d / l[:, None]
    T = bars.k_N_per_m * (l - bars.L0_m)
    taut = ~(bars.tension_only & (T < 0))
    T = np.where(taut, T, 0.0)
    f = np.zeros_like(X)
    np.add.at(f, bars.i, T[:, None] * e)
    np.add.at(f, bars.j, -T[:, None] * e)
    f += beam_forces(X, bars)
    if not tangent:
        return f, T, None
    n = len(X)
    ee = e[:, :, None] * e[:, None, :]
    Ke = (bars.k_N_per_m * taut)[:, None, None] * ee + (T / l)[:, None, None] * (np.eye(3)[None] - ee)
    rows, cols, vals = [], [], []
    for a, b, s in ((bars.i, bars.i, 1.0), (bars.j, bars.j, 1.0), (bars.i, bars.j, -1.0), (bars.j, bars.i, -1.0)):
        for p in range(3):
            for q in range(3):
                rows.append(3 * a + p)
                cols.append(3 * b + q)
                vals.append(s * Ke[:, p, q])
    if bars.beam_nodes is not None:  # the yokes' bending, linear in the positions
        bn, a, EIw = bars.beam_nodes, bars.beam_abc, bars.beam_EIw
        for p in (1, 2):
            for c in range(3):
                for d in range(3):
                    rows.append(3 * bn[:, c] + p)
                    cols.append(3 * bn[:, d] + p)
                    vals.append(EIw * a[:, c] * a[:, d])
    K = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(3 * n, 3 * n))
    return f, T, K


def beam_forces(X: np.ndarray, bars: Bars) -> np.ndarray:
    """The yokes' bending forces at positions X [m] (``bars.beam_*``; zero without yokes) [N], shape (n, 3)."""
    f = np.zeros_like(X)
    if bars.beam_nodes is not None:
        kappa = np.einsum("mc,mcp->mp", bars.beam_abc, X[bars.beam_nodes][:, :, 1:])
        for c in range(3):
            np.add.at(f[:, 1:], bars.beam_nodes[:, c], -(bars.beam_abc[:, c] * bars.beam_EIw)[:, None] * kappa)
    return f


def held_height(mesh: Mesh, X: np.ndarray) -> np.ndarray:
    """The contact-wire height [m] that each dropper holds, shape (n_droppers,): its lower node's, or for a
    yoke's dropper the mean of the yoke's two clamps (the yoke rolls freely: the dropper sets the mean)."""
    z = X[mesh.dropper_lower, 2].copy()
    clamps = mesh.dropper_yoke_clamps
    if clamps is not None:
        yoke = clamps[:, 0] >= 0
        z[yoke] = X[clamps[yoke], 2].mean(axis=1)
    return z


def chain_triplets(X: np.ndarray, chain: np.ndarray):
    """The bending triplets along a chain of nodes at positions X [m]: (i, j, k), shapes (q,); the weights
    (a, b, c) of the three-node curvature kappa = a u_i + b u_j + c u_k [1/m^2], shape (q, 3), with
    a = 2/((h1+h2) h1), c = 2/((h1+h2) h2), b = -(a+c); the triplet's length h1 + h2 [m], shape (q,) (its
    length share is half of it)."""
    h1 = np.linalg.norm(X[chain[1:-1]] - X[chain[:-2]], axis=1)
    h2 = np.linalg.norm(X[chain[2:]] - X[chain[1:-1]], axis=1)
    a = 2 / ((h1 + h2) * h1)
    c = 2 / ((h1 + h2) * h2)
    return chain[:-2], chain[1:-1], chain[2:], np.stack([a, -(a + c), c], axis=1), h1 + h2


def yoke_ties(mesh: Mesh) -> tuple[np.ndarray, np.ndarray]:
    """The ties of the yokes (:data:`YOKE_TIE_STIFFNESS_N_PER_M`): from every yoke's middle node to the nodes
    before and after each of its two clamps on their wires, shapes (4 * yokes,). A yoke's bending (the
    wires' law, in y and z) and its elements (along y) give its middle no stiffness along the line, where
    a yoke clamped to the wires moves with them: the ties hold it there (and the wires to the messenger
    through the dropper, as their own droppers would). Their path from a clamp's one neighbour through the
    middle to the other runs beside the wire's two elements there, adding k h / EA < 1e-3 of their axial
    stiffness."""
    ti, tj = [], []
    for w, chain in enumerate(mesh.contact_chains):
        where = {int(n): k for k, n in enumerate(chain)}
        for mid, clamps in zip(mesh.dropper_lower, mesh.dropper_yoke_clamps):
            k = where[int(clamps[w])]
            for nb in (chain[k - 1], chain[k + 1]):
                ti.append(mid)
                tj.append(nb)
    return np.asarray(ti, int), np.asarray(tj, int)


def yoke_wire(twin) -> WireSpec:
    """The yoke of a twin contact wire on shared droppers as the "wire" of its three-node chain
    (clamp, middle, clamp; mass on the middle node, no tension): its middle held against the mean of
    its clamps by ``yoke_stiffness_N_per_m`` k both vertically and laterally. With h = spacing / 2 the
    middle node's bending row is b^2 EI h = 32 EI / s^3 and its two elements EA / h each give 2 EA / h,
    so EI = k s^3 / 32 and EA = k s / 4."""
    k, s = twin.yoke_stiffness_N_per_m, twin.spacing_m
    return WireSpec(mass_per_length_kg_per_m=0.0, tension_N=0.0, EA_N=k * s / 4, EI_N_m2=k * s ** 3 / 32)


@dataclass(frozen=True)
class VerticalSprings:
    """Linear vertical springs to fixed rest heights: nodes, shape (n,); k_N_per_m [N/m]; z_rest_m [m]."""

    nodes: np.ndarray
    k_N_per_m: np.ndarray
    z_rest_m: np.ndarray

    def force(self, X: np.ndarray) -> np.ndarray:
        """Vertical force on each spring's node [N], shape (n,): k (z_rest - z)."""
        return self.k_N_per_m * (self.z_rest_m - X[self.nodes, 2])


def all_forces(X, bars, springs: VerticalSprings | None, tangent: bool = False):
    """Bar forces plus spring forces at positions X; with ``tangent`` the stiffness -df/dX as well."""
    f, _, K = bar_forces(X, bars, tangent=tangent)
    if springs is not None:
        np.add.at(f[:, 2], springs.nodes, springs.force(X))
        if tangent:
            n = 3 * len(X)
            K = K + sp.csr_matrix((springs.k_N_per_m, (3 * springs.nodes + 2, 3 * springs.nodes + 2)), shape=(n, n))
    return f, K


def newton_equilibrium(X, bars, f_ext, fixed, tol_N=1e-4, max_iter=50, springs: VerticalSprings | None = None):
    """Solve f_ext + f_bars(X) (+ springs) = 0 at the free DOFs by Newton's method with a backtracking
    line search.

    The tolerance [N] is set by float64 rounding of absolute coordinates: at x = 600 m a position
    is resolved to 1e-13 m, which an axial stiffness EA/l ~ 6e7 N/m turns into ~1e-5 N.
    """
    free = ~fixed.reshape(-1)
    X = X.copy()
    for it in range(max_iter):
        f, K = all_forces(X, bars, springs, tangent=True)
        r = (f_ext + f).reshape(-1)[free]
        res = np.max(np.abs(r))
        if res < tol_N:
            return X, res, it
        Kff = K[free][:, free]
        dx = spla.spsolve(Kff.tocsc(), r)
        step = 1.0
        for _ in range(20):
            Xn = X.copy()
            Xn.reshape(-1)[free] += step * dx
            rn = (f_ext + all_forces(Xn, bars, springs)[0]).reshape(-1)[free]
            if np.max(np.abs(rn)) < res or step < 1e-3:
                break
            step *= 0.5
        X = Xn
    raise SimulationError(f"static equilibrium did not converge: residual {res:.3g} N after {max_iter} Newton steps")


def solve_statics(case_or_catenary, element_length_m: float | None = None,
                  height_tol_m: float = 1e-5, max_corrections: int = 20) -> Statics:
    """Static state of a case's catenary of one tension section (module docstring). Units SI. A line of
    several: :func:`warpcat.model.line.solve_line_statics`."""
    if isinstance(case_or_catenary, Case):
        cat = case_or_catenary.catenary
        h = element_length_m or case_or_catenary.scenario.element_length_m
    else:
        cat = case_or_catenary
        h = element_length_m or 0.25
    if cat.sections is not None:  # a programming error: lines of sections go through model/line.py
        raise ValueError("solve_statics solves one tension section; a line of several: "
                         "warpcat.model.line.solve_line_statics")
    mesh = build_mesh(cat, h)
    cls = classical_statics(cat, mesh)
    n = mesh.n_nodes
    X = np.stack([mesh.node_x_m, mesh.node_y_m, cls.node_z_m], axis=1)
    dr = cat.droppers
    chain_wire = _chain_wires(cat, mesh)  # the WireSpec of every chain (each contact wire its own)

    # --- masses and gravity
    mass = np.zeros(n)
    grav_mass = np.zeros(n)  # mass whose weight acts on the node in the statics
    d = X[mesh.elem_j] - X[mesh.elem_i]
    l_el = np.linalg.norm(d, axis=1)
    rho = np.array([chain_wire[c].mass_per_length_kg_per_m for c in mesh.elem_wire])
    np.add.at(mass, mesh.elem_i, rho * l_el / 2)
    np.add.at(mass, mesh.elem_j, rho * l_el / 2)
    L_d = np.linalg.norm(X[mesh.dropper_upper] - X[mesh.dropper_lower], axis=1)
    np.add.at(mass, mesh.dropper_lower, dr.mass_per_length_kg_per_m * L_d / 2 + dr.clamp_mass_contact_kg)
    np.add.at(mass, mesh.dropper_upper, dr.mass_per_length_kg_per_m * L_d / 2 + dr.clamp_mass_messenger_kg)
    yoke = mesh.dropper_yoke_clamps is not None
    if yoke:  # a yoke's mass on its middle node
        mass[mesh.node_kind == YOKE] += cat.twin_contact_wire.yoke_mass_kg
    grav_mass[:] = mass
    interior = mesh.support_contact_nodes[:, 1:-1].reshape(-1)  # every contact wire's, wire-major
    if cat.supports.steady_arm == "spring":
        mass[interior] += cat.supports.steady_arm_mass_kg
        grav_mass[interior] += cat.supports.steady_arm_mass_kg

    # --- bars: wire elements
    H = np.array([chain_wire[c].tension_N for c in mesh.elem_wire])
    xs_change, dH = messenger_tension_changes(cat, mesh)
    x_mid = (X[mesh.elem_i, 0] + X[mesh.elem_j, 0]) / 2
    for (a, b), change in zip(xs_change, dH):
        H[(mesh.elem_kind == MESSENGER) & (x_mid > a) & (x_mid < b)] += change
    EA = np.array([chain_wire[c].EA_N for c in mesh.elem_wire])
    l_plan = np.linalg.norm(d[:, :2], axis=1)
    T_ax = H * l_el / l_plan
    L0_w = l_el / (1.0 + T_ax / EA)
    bi, bj, kind, k_ax, L0, t_only, wire = ([mesh.elem_i], [mesh.elem_j], [np.full(len(l_el), BAR_WIRE)],
                                            [EA / L0_w], [L0_w], [np.zeros(len(l_el), bool)], [mesh.elem_kind])
    # droppers: carry the classical force in the design geometry
    dd = X[mesh.dropper_upper] - X[mesh.dropper_lower]
    F_ax = cls.dropper_force_N * L_d / dd[:, 2]
    if dr.EA_N is not None:
        L0_d = L_d / (1.0 + F_ax / dr.EA_N)
        k_d = dr.EA_N / L0_d
    else:
        k_d = np.full(len(L_d), dr.stiffness_N_per_m)
        L0_d = L_d - F_ax / k_d
    nd = len(L_d)
    bi.append(mesh.dropper_lower); bj.append(mesh.dropper_upper); kind.append(np.full(nd, BAR_DROPPER))
    k_ax.append(k_d); L0.append(L0_d); t_only.append(np.ones(nd, bool)); wire.append(np.full(nd, -1))

    # --- boundary conditions and external loads
    f_ext = np.zeros((n, 3))
    f_ext[:, 2] = -grav_mass * G
    fixed = np.zeros((n, 3), bool)
    ends = []
    for ci, (c, k) in enumerate(zip(mesh.chains, mesh.chain_kind)):
        if k in (CONTACT, MESSENGER):  # every contact wire and the messenger: their own tensioning
            ends += [(c[0], c[1], ci), (c[-1], c[-2], ci)]
    comp = np.zeros((n, 3))
    for node, nb, ci in ends:
        fixed[node, 1:] = True
        if cat.wire_ends == "anchored":
            fixed[node, 0] = True
        else:
            dvec = X[nb] - X[node]
            Hw = chain_wire[ci].tension_N
            comp[node, 0] = -Hw * dvec[0] / np.linalg.norm(dvec[:2])  # pulls the end away from the line
    fixed[mesh.support_messenger_node] = True
    if cat.supports.steady_arm == "spring":
        fixed[interior, 1] = True  # laterally rigid steady arm
    # hinged locators: a bar from a fixed pin, oriented to carry the pull-off and half its own weight
    if len(mesh.locator_pin):
        loc = cat.locator
        m_arm = loc.mass_per_length_kg_per_m * loc.length_m
        f_wire, _, _ = bar_forces(X, Bars(np.concatenate(bi), np.concatenate(bj), np.concatenate(kind),
                                          np.concatenate(k_ax), np.concatenate(L0), np.concatenate(t_only),
                                          np.concatenate(wire)))
        tips, pins = mesh.locator_tip, mesh.locator_pin
        F_arm = np.zeros((len(tips), 3))
        F_arm[:, 1] = -f_wire[tips, 1]
        F_arm[:, 2] = m_arm * G / 2
        N_arm = np.linalg.norm(F_arm, axis=1)
        e = F_arm / N_arm[:, None]
        X[pins] = X[tips] + loc.length_m * e
        fixed[pins] = True
        mass[pins] = 1.0
        mass[tips] += m_arm / 3.0          # rigid arm pinned at one end: equivalent tip mass m/3
        f_ext[tips, 2] -= m_arm * G / 2    # and half its weight at the tip
        L0_l = loc.length_m / (1.0 + N_arm / loc.EA_N)
        nl = len(tips)
        bi.append(tips); bj.append(pins); kind.append(np.full(nl, BAR_LOCATOR))
        k_ax.append(loc.EA_N / L0_l); L0.append(L0_l); t_only.append(np.zeros(nl, bool)); wire.append(np.full(nl, -1))
    if yoke:  # the ties along the line from every yoke's middle to its clamps' neighbours on the wires
        ti, tj = yoke_ties(mesh)
        nt = len(ti)
        bi.append(ti); bj.append(tj); kind.append(np.full(nt, BAR_TIE))
        k_ax.append(np.full(nt, YOKE_TIE_STIFFNESS_N_PER_M)); L0.append(np.linalg.norm(X[tj] - X[ti], axis=1))
        t_only.append(np.zeros(nt, bool)); wire.append(np.full(nt, -1))
    bars = Bars(*(np.concatenate(a) for a in (bi, bj, kind, k_ax, L0, t_only, wire)))
    if yoke:
        EI_yoke = chain_wire[mesh.chain_kind.index(YOKE)].EI_N_m2
        trips = [chain_triplets(X, c) for c, k in zip(mesh.chains, mesh.chain_kind) if k == YOKE]
        bars.beam_nodes = np.stack([np.concatenate([t[m] for t in trips]) for m in range(3)], axis=1)
        bars.beam_abc = np.concatenate([t[3] for t in trips])
        bars.beam_EIw = EI_yoke * np.concatenate([t[4] for t in trips]) / 2
    f_static = f_ext + comp

    # --- Newton, then dropper-length corrections (form-finding)
    is_dropper = bars.kind == BAR_DROPPER
    irr = cat.irregularity
    real = realise(irr, mesh) if irr is not None and not irr.is_perfect else None
    design = cls.contact_design_z_m
    if real is not None:
        design = design + real.profile_dz_at_droppers_m
    iters = 0
    for correction in range(max_corrections + 1):
        X, res, it = newton_equilibrium(X, bars, f_static, fixed)
        iters += it
        err = held_height(mesh, X) - design
        if np.max(np.abs(err)) < height_tol_m or correction == max_corrections:
            break
        # contact wire too low (err < 0) -> shorten the dropper by the error
        bars.L0_m[is_dropper] += err
        if dr.EA_N is not None:
            bars.k_N_per_m[is_dropper] = dr.EA_N / bars.L0_m[is_dropper]
    _check_form_found(err, mesh, X, bars, real is not None)

    # --- the line as built: the droppers as cut, then errors and wear
    springs = None
    arm_load = np.zeros(len(interior))
    if real is not None and real.changes_as_built:
        lost = _apply_as_built(real, cat, mesh, bars, X, rho * l_el / 2)
        np.subtract.at(mass, mesh.elem_i, lost)
        np.subtract.at(mass, mesh.elem_j, lost)
        np.add.at(f_ext[:, 2], mesh.elem_i, lost * G)
        np.add.at(f_ext[:, 2], mesh.elem_j, lost * G)
        f_static = f_ext + comp
        if cat.supports.steady_arm == "spring" and cat.supports.steady_arm_stiffness_N_per_m > 0:
            # installed at the form-found height, plus its registration error
            springs = VerticalSprings(interior, np.full(len(interior), cat.supports.steady_arm_stiffness_N_per_m),
                                      X[interior, 2] + real.support_dz_m)
        X, res, it = newton_equilibrium(X, bars, f_static, fixed, springs=springs)
        iters += it
        if springs is not None:
            arm_load = springs.force(X)

    f_bar, T, _ = bar_forces(X, bars)
    if springs is not None:
        f_bar[interior, 2] += arm_load
    reaction = -(f_static + f_bar)
    # dynamics: messenger supports become springs about the static position (preload = reaction);
    # the steady arms of a line as built keep their static load as a preload
    external = f_static.copy()
    if springs is not None:
        external[interior, 2] += arm_load
    fixed_dyn = fixed.copy()
    sup_m = mesh.support_messenger_node
    if cat.supports.messenger_support == "spring":
        fixed_dyn[sup_m, 2] = False
        external[sup_m, 2] += reaction[sup_m, 2]
    lengths = np.linalg.norm(X[mesh.dropper_upper] - X[mesh.dropper_lower], axis=1)
    return Statics(
        mesh=mesh, X_m=X, mass_kg=mass, gravity_N=f_ext, external_N=external,
        fixed_static=fixed, fixed_dynamic=fixed_dyn, bars=bars, tension_N=T,
        dropper_lengths_m=lengths,
        dropper_unstretched_m=bars.L0_m[is_dropper],
        dropper_forces_N=T[is_dropper],
        contact_height_at_droppers_m=held_height(mesh, X),
        design_height_at_droppers_m=design,
        messenger_height_at_droppers_m=X[mesh.dropper_upper, 2],
        messenger_support_reaction_N=reaction[sup_m, 2],
        classical=cls, residual_N=float(np.max(np.abs((f_static + f_bar)[~fixed]))),
        newton_iterations=iters, realisation=real, steady_arm_load_N=arm_load,
    )


def _chain_wires(cat, mesh: Mesh) -> list:
    """The :class:`~warpcat.spec.parts.WireSpec` of every chain of ``mesh``: contact wire w its own
    (``cat.contact_wires[w]``), the messenger and the stitch wires theirs."""
    wire_of = mesh.chain_wire_index()
    other = {MESSENGER: cat.messenger_wire, STITCH: cat.stitch_wire}
    if cat.twin_contact_wire is not None and cat.twin_contact_wire.yoke:
        other[YOKE] = yoke_wire(cat.twin_contact_wire)
    return [cat.contact_wires[w] if k == CONTACT else other[k] for k, w in zip(mesh.chain_kind, wire_of)]


#: largest height error [m] at a dropper that form-finding may leave (it reaches 1e-5 on real lines)
FORM_FINDING_TOLERANCE_M = 1e-4


def _check_form_found(err: np.ndarray, mesh: Mesh, X: np.ndarray, bars: Bars, profiled: bool) -> None:
    """SimulationError when form-finding could not bring the contact wire to its target heights:
    a tension-only dropper cannot push, so a target above what the wire's tension and weight allow
    between its neighbours leaves the dropper slack (a short-wavelength profile, a large pre-sag)."""
    worst = int(np.argmax(np.abs(err)))
    if abs(err[worst]) <= FORM_FINDING_TOLERANCE_M:
        return
    _, T, _ = bar_forces(X, bars)
    slack = int(np.sum(T[bars.kind == BAR_DROPPER] <= 0.0))
    hint = ("the imposed height profile ([catenary.irregularity]) asks for more curvature than the wire's "
            "tension allows between droppers: use longer wavelengths or a smaller amplitude" if profiled else
            "check the pre-sag and the dropper positions")
    wire = ""
    if mesh.n_contact_wires > 1:
        held = int(mesh.dropper_wire[worst])
        wire = f" of contact wire {held}" if held >= 0 else " (a yoke's)"  # an identifier: from 0
    raise SimulationError(
        f"static equilibrium: form-finding cannot hang the contact wire through its target heights: dropper "
        f"{mesh.dropper_index[worst] + 1}"
        f" of span {mesh.dropper_span[worst] + 1}{wire} stays {err[worst] * 1e3:+.2f} mm off its target "
        f"({slack} dropper(s) slack: a dropper cannot push); {hint}")


def _apply_as_built(real: Realisation, cat, mesh: Mesh, bars: Bars, X: np.ndarray,
                    element_half_mass_kg: np.ndarray) -> np.ndarray:
    """Turn the form-found line into the line as built, in place: the droppers' unstretched lengths
    get their errors, the worn contact-wire elements their lower EA, the steady arms' fixed degrees
    of freedom (a spring arm's lateral position, a hinged arm's pin) their registration errors.

    Returns the mass [kg] each wire element loses at each of its two nodes, shape (n_elements,).
    """
    is_dropper = bars.kind == BAR_DROPPER
    bars.L0_m[is_dropper] += real.dropper_dL0_m
    if cat.droppers.EA_N is not None:
        bars.k_N_per_m[is_dropper] = cat.droppers.EA_N / bars.L0_m[is_dropper]
    n_elem = len(mesh.elem_i)  # the wire elements are the first bars, in mesh order
    bars.k_N_per_m[:n_elem] *= real.element_area_ratio
    if cat.supports.steady_arm == "hinged":
        X[mesh.locator_pin, 1] += real.support_dy_m
        X[mesh.locator_pin, 2] += real.support_dz_m
    else:
        X[mesh.support_contact_nodes[:, 1:-1].reshape(-1), 1] += real.support_dy_m
    return element_half_mass_kg * (1.0 - real.element_area_ratio)
