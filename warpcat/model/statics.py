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
from warpcat.model.mesh import CONTACT, MESSENGER, STITCH, Mesh, build_mesh
from warpcat.spec.case import Case

BAR_WIRE, BAR_DROPPER, BAR_LOCATOR = 0, 1, 2


@dataclass
class Bars:
    """All two-node bars of the model: wire elements, droppers, locators.

    i, j: end nodes, shape (n_bars,); kind: BAR_WIRE / BAR_DROPPER / BAR_LOCATOR
    k_N_per_m: axial stiffness EA/L0 (or the given dropper stiffness) [N/m]
    L0_m: unstretched length [m]; tension_only: True for droppers
    wire: CONTACT / MESSENGER / STITCH for wire elements, -1 otherwise
    """

    i: np.ndarray
    j: np.ndarray
    kind: np.ndarray
    k_N_per_m: np.ndarray
    L0_m: np.ndarray
    tension_only: np.ndarray
    wire: np.ndarray


@dataclass
class Statics:
    """Static state of one catenary.

    X_m: static node positions [m], shape (n_nodes, 3)
    mass_kg: lumped node masses [kg], shape (n_nodes,)
    gravity_N: static gravity load of every node [N], shape (n_nodes, 3)
    external_N: constant external loads in the dynamics (gravity, compensation, spring preloads) [N]
    fixed_static, fixed_dynamic: fixed degrees of freedom, shape (n_nodes, 3)
    bars: the bars, with tension_N their static tension [N]
    dropper_lengths_m: static dropper length (clamp to clamp) [m], shape (spans, droppers per span);
        with W > 1 contact wires (a twin contact wire) shape (W * spans, droppers per span), wire-major
        (rows w * spans + s: contact wire w, span s), so that ``reshape(-1)`` is the mesh's dropper order;
        the same for the other per-dropper arrays below
    dropper_unstretched_m: unstretched dropper length [m], same shape
    dropper_forces_N: static dropper tension [N], same shape
    contact_height_at_droppers_m: achieved height [m]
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
    Tension T = k (l - L0), clipped at 0 for tension-only bars; force on i: +T e, on j: -T e.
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
    K = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(3 * n, 3 * n))
    return f, T, K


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
        if k != STITCH:  # every contact wire and the messenger: their own tensioning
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
    bars = Bars(*(np.concatenate(a) for a in (bi, bj, kind, k_ax, L0, t_only, wire)))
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
        err = X[mesh.dropper_lower, 2] - design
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
    shape = (mesh.n_contact_wires * cat.spans, len(dr.positions_m))
    lengths = np.linalg.norm(X[mesh.dropper_upper] - X[mesh.dropper_lower], axis=1)
    return Statics(
        mesh=mesh, X_m=X, mass_kg=mass, gravity_N=f_ext, external_N=external,
        fixed_static=fixed, fixed_dynamic=fixed_dyn, bars=bars, tension_N=T,
        dropper_lengths_m=lengths.reshape(shape),
        dropper_unstretched_m=bars.L0_m[is_dropper].reshape(shape),
        dropper_forces_N=T[is_dropper].reshape(shape),
        contact_height_at_droppers_m=X[mesh.dropper_lower, 2].reshape(shape),
        design_height_at_droppers_m=design.reshape(shape),
        messenger_height_at_droppers_m=X[mesh.dropper_upper, 2].reshape(shape),
        messenger_support_reaction_N=reaction[sup_m, 2],
        classical=cls, residual_N=float(np.max(np.abs((f_static + f_bar)[~fixed]))),
        newton_iterations=iters, realisation=real, steady_arm_load_N=arm_load,
    )


def _chain_wires(cat, mesh: Mesh) -> list:
    """The :class:`~warpcat.spec.parts.WireSpec` of every chain of ``mesh``: contact wire w its own
    (``cat.contact_wires[w]``), the messenger and the stitch wires theirs."""
    wire_of = mesh.chain_wire_index()
    other = {MESSENGER: cat.messenger_wire, STITCH: cat.stitch_wire}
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
        wire = f" of contact wire {int(mesh.dropper_wire[worst])}"  # an identifier: from 0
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
