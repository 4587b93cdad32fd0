"""Implicit Newmark average-acceleration reference solver (gamma = 1/2, beta = 1/4), SciPy on the CPU.

An independent solver of the SAME discrete model the explicit engine advances
(:func:`warpcat.model.system.build_system`: mesh, lumped masses, static state, bars with their
static tension T0 and axial stiffness k, bending triplets, support springs, fixed degrees of freedom
where ``inv_mass == 0``, Rayleigh damping, n-stage pantograph, penalty contact), integrated the way
the seed paper does it: implicitly, with one time step per recorded sample by default.

Formulation (docs/reference.md)
-------------------------------
*Linearised about the static state.* Every bar contributes its tangent stiffness at the static
state, ``K_b = k e0 e0^T + T0/L (I - e0 e0^T)`` (e0 = static unit vector, L = static length),
instead of the engine's geometrically nonlinear bar force ``T d/l - T0 dX/L``; this is the paper's
formulation (a linear FE catenary with the droppers and the contact as the only nonlinearities).
The engine's force expands to ``K_b du + O(|du|^2 / L)``: the difference is of second order in the
displacement gradients, i.e. its share of the response grows linearly with the amplitude. Measured
(docs/reference.md): at 20 N uplift force it is ~0.5 % of the contact force's standard deviation;
at the benchmark's 169 N at 320 km/h it is ~7 % (rms of the 0-20 Hz force difference), nearly all
from the *messenger*: it is held along the line at every support, so a span behaves like a cable
with fixed ends (Irvine's lambda^2 ~ 1 for benchmark-55m): a deflection w changes its tension by
(EA/L_span) * integral(z0' w' + w'^2 / 2) dx, of which the linearisation keeps only the first term;
with ~50 mm of uplift against the messenger's 0.52 m sag the dropped term is ~5-10 % of the kept one.
The compensated contact wire slides freely along the line and contributes little. On the 0-20 Hz statistics
that is < 1 % on the mean and the standard deviation and ~2 % on the maximum and the uplift, but up to
~11 % on the actual minimum (benchmark-55m, 320 km/h). ``nonlinear_bars=True`` replaces the linear
wire and locator bars by the engine's exact force (fixed-point iteration with the pre-factored
linear matrix; droppers stay piecewise linear): the diagnostic that separates the linearisation
from any other difference between the solvers.
Bending (linear about the static shape), support springs and the Rayleigh damping are linear in the
engine already; they are taken over unchanged: mass-proportional alpha on every catenary DOF,
stiffness-proportional beta on the wires' transverse stiffness T0/L (I - e0 e0^T), on the bending,
on the droppers' axial stiffness (while taut) and on the support springs, NOT on the wires' axial
stiffness and not on the locators (exactly as :func:`warpcat.kernels.physics.bar_force`).

*State nonlinearities, iterated within each step.* (1) Tension-only droppers (paper eq. 5): a
dropper is taut (stiffness K_b, axial damping beta k) while ``T0 + k e0.(u_j - u_i) >= 0`` and slack
otherwise; in perturbation form a slack dropper exerts minus its static force (``-T0 e0`` on its
lower node, ``+T0 e0`` on its upper), i.e. a total force of zero, and has no stiffness or damping.
(2) The penalty contact: force ``kc * pen`` when the penetration ``pen = head_z0 + y_head - z_wire``
is positive, zero otherwise, with the contact wire interpolated linearly between the contact-wire
nodes at the head's position x(t) (as in the engine). (3) The pantograph's regularised Coulomb
friction ``mu clamp(dv / v_reg, -1, 1)`` is piecewise linear in the relative velocity; it is treated
exactly (not lagged): a stage joint is "sticking" (a viscous damper mu / v_reg) while
``|dv| <= v_reg`` and "slipping" (a constant force -mu sign(dv)) otherwise. Within a step the
solver starts from the states of the previous step, solves the linear system of those states, and
re-derives the states from the solution, until they no longer change (at most ``max_iter``
iterations). A state revisited within a step is a cycle (a dropper whose law jumps at T = 0 by its
damping beta k and transverse stiffness T0/L: taut it solves slack, slack it solves taut): the
step is solved once more with the revisited state (the previous step's, a hysteresis) and ends.
Steps that cycle or hit the cap are counted in ``result.solver_info`` ("nonconverged_steps").

*Linear algebra.* The catenary's effective matrix ``A0 = K + 2/dt C + 4/dt^2 M`` of the all-taut
system (free DOFs only) is factored once (``scipy.sparse.linalg.splu``). The pantographs are a
small dense block per pantograph (their stage DOFs; the friction state changes only this block),
coupled to the catenary through the contact only. Slack droppers (rank 3 each: the dropper's 3x3
effective stiffness removed) and active contacts (rank 1 each: kc w w^T coupling the head to the
two contact-wire nodes) are exact low-rank corrections of the block-diagonal base matrix, solved by
the Woodbury identity ``A^-1 = A0^-1 - Z (I + E U^T Z)^-1 E U^T A0^-1`` with ``Z = A0^-1 U``.
The columns ``A0^-1 U`` are cached: three per dropper (computed the first time it goes slack) and
one per contact-wire node (least-recently-used cache). One sparse triangular solve per step.

*Recording* (the engine's channels, :class:`warpcat.result.Result`): the contact force of a sample
is the mean of the trapezoidal rule over the sample's steps, (f_n + f_{n+1}) / 2 averaged, which is
exactly the impulse the average-acceleration scheme applies; the loss-of-contact fraction is the
share of the sample's time with pen <= 0 (pen interpolated linearly within each step); head height,
stage displacements, uplift at the supports and the number of slack droppers at the sample's end;
slack time and slack events per dropper from the state at the end of each step.
"""
from __future__ import annotations

import time
from collections import OrderedDict
from typing import Callable, Optional, Sequence

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from warpcat.errors import InputError
from warpcat.model.system import System, build_systems
from warpcat.reference.assembly import assemble_catenary
from warpcat.result import Result
from warpcat.spec.case import Case

GAMMA = 0.5      # Newmark gamma (average acceleration)
BETA_NM = 0.25   # Newmark beta (average acceleration)


class NewmarkModel:
    """The linearised model of one :class:`System` and its Newmark time stepping.

    steps_per_sample: Newmark steps per recorded sample (1 = one step per sample, the default)
    max_iter: cap of the state iterations (droppers, contact, friction) per step
    """

    def __init__(self, system: System, steps_per_sample: int = 1, max_iter: int = 30, node_cache: int = 16,
                 nonlinear_bars: bool = False, max_outer: int = 50, nl_tol_N: float = 1e-4):
        if int(steps_per_sample) != steps_per_sample or steps_per_sample < 1:
            raise InputError("<api>", "steps_per_sample", steps_per_sample, "a positive integer")
        if system.topology.n_contact_wires > 1:
            raise InputError(system.case.source, "catenary", f"{system.topology.n_contact_wires} contact wires",
                             'a line of one contact wire for the Newmark reference (solver "explicit" runs any line)')
        self.system = system
        a, t, par = system.line, system.topology, system.variant
        sc = system.case.scenario
        self.sample_dt = 1.0 / sc.sample_rate_hz
        self.sps = int(steps_per_sample)
        self.dt = dt = self.sample_dt / self.sps
        self.c1, self.c2, self.cd = 1.0 / (BETA_NM * dt * dt), 1.0 / (BETA_NM * dt), GAMMA / (BETA_NM * dt)
        self.max_iter = int(max_iter)
        n_nodes = len(a.mass)
        self.n_nodes = n_nodes

        # --- catenary: free DOFs, assembly, factorisation of the all-taut effective matrix
        free = np.asarray(a.inv_mass, float).reshape(-1) != 0.0
        self.free_dofs = np.nonzero(free)[0]
        N = len(self.free_dofs)
        self.N = N
        gmap = np.full(3 * n_nodes, N, dtype=np.int64)   # fixed DOFs map to N (a zero entry)
        gmap[self.free_dofs] = np.arange(N)
        self.gmap = gmap
        K, C, m_dof = assemble_catenary(system)
        fd = self.free_dofs
        self.K0 = K[fd][:, fd].tocsr()
        self.C0 = C[fd][:, fd].tocsr()
        self.m = m_dof[fd]
        A0 = (self.K0 + self.cd * self.C0 + sp.diags(self.c1 * self.m)).tocsc()
        self.lu = spla.splu(A0, permc_spec="COLAMD")
        self.f_static = np.asarray(a.f_static, float).reshape(-1)[fd]

        # --- droppers (tension only)
        db = t.dropper_bar.astype(np.int64)
        self.nd = len(db)
        di, dj = t.bar_i[db].astype(np.int64), t.bar_j[db].astype(np.int64)
        self.d_idof = gmap[3 * di[:, None] + np.arange(3)]     # (nd, 3), N where fixed
        self.d_jdof = gmap[3 * dj[:, None] + np.arange(3)]
        L = a.bar_L[db]
        self.d_e0 = a.bar_dX[db] / L[:, None]
        self.d_T0 = np.asarray(a.bar_T0[db], float)
        self.d_k = np.asarray(a.bar_k[db], float)
        P = self.d_e0[:, :, None] * self.d_e0[:, None, :]
        Kb = self.d_k[:, None, None] * P + (self.d_T0 / L)[:, None, None] * (np.eye(3)[None] - P)
        self.d_Cd = a.bar_ca[db][:, None, None] * P + a.bar_ct[db][:, None, None] * (np.eye(3)[None] - P)
        self.d_E = Kb + self.cd * self.d_Cd          # effective 3x3 block of a taut dropper
        self._zd: dict = {}                          # dropper -> A0^-1 B_d, (N, 3)

        # --- contact wire and supports
        self.cw_x = np.asarray(a.cw_x, float)
        self.cw_z = np.asarray(a.cw_z, float)
        self.cw_dof = gmap[3 * t.cw_node.astype(np.int64) + 2]
        self.support_dof = gmap[3 * t.support_node.astype(np.int64) + 2]
        self._zn: OrderedDict = OrderedDict()        # contact-wire DOF -> A0^-1 e_dof, (N,)
        self._zn_size = max(int(node_cache), 4 * sc.pantographs + 4)

        # --- pantographs: one dense block of S stage DOFs per pantograph
        self.P = P_ = int(sc.pantographs)
        self.S = S = len(par.p_mass)
        self.kc = float(par.kc)
        self.head_z0 = float(par.head_z0)
        self.line_x0, self.line_x1 = float(par.line_x0), float(par.line_x1)
        self.speed, self.spacing = float(par.speed), float(par.spacing)
        self.p_uplift = float(par.p_uplift)
        self.p_mass = np.asarray(par.p_mass, float)
        self.p_mu = np.asarray(par.p_mu, float)
        self.p_vreg = float(par.p_vreg)
        # stage joint s joins stage s to s+1 (the last one to the roof): incidence D (S x S), rel = D y
        D = np.eye(S)
        for s in range(S - 1):
            D[s, s + 1] = -1.0
        self.p_D = D
        self.p_K = D.T @ np.diag(np.asarray(par.p_k, float)) @ D
        self.p_C = D.T @ np.diag(np.asarray(par.p_c, float)) @ D
        self.p_M = np.diag(self.p_mass)
        self.p_f = np.zeros(S)
        self.p_f[0] = self.p_uplift      # net constant load in perturbation form (preloads cancel)
        self.has_friction = bool(np.any(self.p_mu > 0))
        self._pan_cache: dict = {}

        # --- optional diagnostic: geometrically nonlinear wire and locator bars (engine's bar force)
        self._nl = None
        self.max_outer, self.nl_tol_N, self.outer_iterations = int(max_outer), float(nl_tol_N), 0
        if nonlinear_bars:
            sel = np.asarray(t.bar_tonly) == 0
            Lb = a.bar_L[sel]
            e0b = a.bar_dX[sel] / Lb[:, None]
            Pb = e0b[:, :, None] * e0b[:, None, :]
            nb = int(sel.sum())
            # incidence: du (3 nb) = Dm u (free DOFs); fixed DOFs drop out
            rows = np.repeat(np.arange(3 * nb), 2)
            cols = np.stack([gmap[3 * t.bar_j[sel].astype(np.int64)[:, None] + np.arange(3)].ravel(),
                             gmap[3 * t.bar_i[sel].astype(np.int64)[:, None] + np.arange(3)].ravel()], axis=1).ravel()
            vals = np.tile([1.0, -1.0], 3 * nb)
            keep = cols < N
            Dm = sp.csr_matrix((vals[keep], (rows[keep], cols[keep])), shape=(3 * nb, N))
            self._nl = dict(D=Dm, DT=Dm.T.tocsr(), dX=a.bar_dX[sel], L=Lb, T0=a.bar_T0[sel], k=a.bar_k[sel],
                            Kb=a.bar_k[sel][:, None, None] * Pb
                            + (a.bar_T0[sel] / Lb)[:, None, None] * (np.eye(3)[None] - Pb))

        # --- state
        self.u = np.zeros(N)
        self.v = np.zeros(N)
        self.a = self.f_static / self.m          # M a0 = f(0): the statics residual
        self.y = np.zeros((P_, S))
        self.yv = np.zeros((P_, S))
        self.ya = np.zeros((P_, S))
        self.slack = self.d_T0 < 0.0
        self.contact = np.zeros(P_, bool)
        self.stick = np.ones((P_, S), bool)      # friction joint states
        self.slip_sign = np.zeros((P_, S))
        self.step_index = 0
        self.nonconverged_steps = 0
        self.iterations = 0
        self.max_rank = 0
        x, on, e, xi, g = self._head(0.0)
        pen = g.copy()                           # u = y = 0
        self.contact = on & (pen > 0)
        self.fc = np.where(self.contact, self.kc * pen, 0.0)
        self.pen = np.where(on, pen, -np.inf)

    # ------------------------------------------------------------------ helpers
    def _head(self, t: float):
        """Head positions x [m], on-line mask, element e, local coordinate xi and static gap g [m] at time t."""
        x = self.line_x0 + self.speed * t - np.arange(self.P) * self.spacing
        on = (x >= self.line_x0) & (x <= self.line_x1)
        ncw = len(self.cw_x)
        e = np.clip(np.searchsorted(self.cw_x, x, side="right") - 1, 0, ncw - 2)
        xi = (x - self.cw_x[e]) / (self.cw_x[e + 1] - self.cw_x[e])
        g = self.head_z0 - ((1 - xi) * self.cw_z[e] + xi * self.cw_z[e + 1])
        return x, on, e, xi, g

    def _node_column(self, dof: int) -> np.ndarray:
        """A0^-1 e_dof for a contact-wire DOF (zeros for a fixed one), LRU-cached."""
        col = self._zn.get(dof)
        if col is not None:
            self._zn.move_to_end(dof)
            return col
        if dof >= self.N:
            col = np.zeros(self.N)
        else:
            rhs = np.zeros(self.N)
            rhs[dof] = 1.0
            col = self.lu.solve(rhs)
        self._zn[dof] = col
        if len(self._zn) > self._zn_size:
            self._zn.popitem(last=False)
        return col

    def _dropper_columns(self, ds) -> None:
        """Compute and cache A0^-1 B_d for the droppers ``ds`` not cached yet (B_d = -I at i, +I at j)."""
        new = [d for d in ds if d not in self._zd]
        if not new:
            return
        rhs = np.zeros((self.N + 1, 3 * len(new)))
        for q, d in enumerate(new):
            for c in range(3):
                rhs[self.d_idof[d, c], 3 * q + c] -= 1.0
                rhs[self.d_jdof[d, c], 3 * q + c] += 1.0
        sol = self.lu.solve(np.ascontiguousarray(rhs[: self.N]))
        for q, d in enumerate(new):
            self._zd[d] = np.ascontiguousarray(sol[:, 3 * q: 3 * q + 3])

    def _pan_block(self, p: int, stick: np.ndarray, sign: np.ndarray, wy: np.ndarray, hist: np.ndarray):
        """Effective matrix inverse and right-hand side of pantograph p for friction states (stick, sign)."""
        key = stick.tobytes()
        blk = self._pan_cache.get(key)
        if blk is None:
            cf = np.where(stick, self.p_mu / self.p_vreg, 0.0)   # sticking joints: damper mu / v_reg
            Cp = self.p_C + self.p_D.T @ np.diag(cf) @ self.p_D
            blk = (np.linalg.inv(self.p_K + self.cd * Cp + self.c1 * self.p_M), Cp)
            self._pan_cache[key] = blk
        Ainv, Cp = blk
        fr = np.where(stick, 0.0, -self.p_mu * sign)            # slipping joints: constant force -mu sign
        R = self.p_f + hist + Cp @ wy + self.p_D.T @ fr
        return Ainv, Ainv @ R

    # ------------------------------------------------------------------ one step
    def _solve_states(self, x0, x0e, geo, pan, q_all, states):
        """Solve the step's linear system for fixed states and iterate the states to consistency.

        x0: A0^-1 R of the catenary (all taut, no contact); geo: (on, e, xi, g) of the heads;
        pan: (wy, hist) of the pantographs; q_all: slack-dropper right-hand side per dropper.
        Returns (x, xp, pen, states, converged).
        """
        N, S, cd = self.N, self.S, self.cd
        on, e, xi, g = geo
        wy, hist = pan
        slack, contact, stick, sign = states
        on_idx = np.nonzero(on)[0]
        na_dof, nb_dof = self.cw_dof[e], self.cw_dof[e + 1]
        converged = False
        visited = set()
        final = False          # set when a cycle was found: one last solve with the revisited states
        for it in range(self.max_iter):
            self.iterations += 1
            visited.add(self._signature(slack, contact, stick, sign))
            x0p = np.zeros((self.P, S))
            zp = np.zeros((self.P, S))
            for p in on_idx:
                Ainv, x0p[p] = self._pan_block(p, stick[p], sign[p], wy[p], hist[p])
                zp[p] = Ainv[:, 0]
            sl = np.nonzero(slack)[0]
            ct = np.nonzero(contact)[0]
            ns = 3 * len(sl)
            r = ns + len(ct)
            self.max_rank = max(self.max_rank, r)
            Zc = None
            if r:
                # low-rank corrections: U (columns), E (their effective stiffness), q (their load)
                self._dropper_columns(sl)
                Zc = np.zeros((N + 1, r))                  # A0^-1 U, zero row N for fixed DOFs
                idx = np.full((r, 2), N, dtype=np.int64)   # catenary DOFs of each column of U
                coef = np.zeros((r, 2))
                pidx = np.zeros(r, dtype=np.int64)         # head of the pantograph of each column
                pcoef = np.zeros(r)
                q = np.zeros(r)
                E = np.zeros((r, r))
                for m_, d in enumerate(sl):                # slack dropper: its taut 3x3 block removed
                    b = 3 * m_
                    Zc[:N, b:b + 3] = self._zd[d]
                    idx[b:b + 3, 0] = self.d_idof[d]
                    idx[b:b + 3, 1] = self.d_jdof[d]
                    coef[b:b + 3] = (-1.0, 1.0)
                    q[b:b + 3] = q_all[d]
                    E[b:b + 3, b:b + 3] = -self.d_E[d]
                Zp = np.zeros((self.P, r))                 # head rows of A_pan^-1 U
                for m_, p in enumerate(ct):                # active contact: kc w w^T, load -kc g w
                    b = ns + m_
                    Zc[:N, b] = -(1 - xi[p]) * self._node_column(na_dof[p]) - xi[p] * self._node_column(nb_dof[p])
                    idx[b] = (na_dof[p], nb_dof[p])
                    coef[b] = (-(1 - xi[p]), -xi[p])
                    pidx[b] = p
                    pcoef[b] = 1.0
                    Zp[p, b] = zp[p, 0]
                    q[b] = -self.kc * g[p]
                    E[b, b] = self.kc
                coef[idx == N] = 0.0
                # Woodbury: x = x0 + Z (q - (I + E U^T Z)^-1 E U^T (x0 + Z q))
                UtZ = np.einsum("rk,rkc->rc", coef, Zc[idx]) + pcoef[:, None] * Zp[pidx]
                y_ = (coef * x0e[idx]).sum(axis=1) + pcoef * x0p[pidx, 0] + UtZ @ q
                cvec = q - np.linalg.solve(np.eye(r) + E @ UtZ, E @ y_)
                rel = x0e[self.d_jdof] - x0e[self.d_idof] + \
                    np.einsum("dkc,c->dk", Zc[self.d_jdof] - Zc[self.d_idof], cvec)
                xa = x0e[na_dof] + Zc[na_dof] @ cvec
                xb = x0e[nb_dof] + Zc[nb_dof] @ cvec
                xp = x0p.copy()
                for m_, p in enumerate(ct):
                    xp[p] += zp[p] * cvec[ns + m_]
            else:
                rel = x0e[self.d_jdof] - x0e[self.d_idof]
                xa, xb = x0e[na_dof], x0e[nb_dof]
                xp = x0p
            # the states of the solution
            T = self.d_T0 + self.d_k * np.einsum("dk,dk->d", self.d_e0, rel)
            new_slack = T < 0.0
            pen = g + xp[:, 0] - (1 - xi) * xa - xi * xb
            new_contact = on & (pen > 0.0)
            same = np.array_equal(new_slack, slack) and np.array_equal(new_contact, contact)
            new_stick, new_sign = stick.copy(), sign.copy()
            if self.has_friction and len(on_idx):
                relv = (cd * (xp - self.y) - self.yv) @ self.p_D.T
                st = np.abs(relv) <= self.p_vreg
                new_stick[on_idx] = st[on_idx]
                new_sign[on_idx] = np.where(st, 0.0, np.sign(relv))[on_idx]
                same = same and np.array_equal(new_stick, stick) and np.array_equal(new_sign, sign)
            if same:
                converged = True
                break
            if final or it == self.max_iter - 1:
                break          # keep the solution and the states it was computed with
            if self._signature(new_slack, new_contact, new_stick, new_sign) in visited:
                # a cycle (e.g. a dropper whose taut solution is slack and whose slack solution is
                # taut: its law jumps at T = 0 by the damping beta k and the transverse T0/L):
                # solve once more with the revisited states and stop (counted as not converged)
                final = True
            slack, contact, stick, sign = new_slack, new_contact, new_stick, new_sign
        x = x0 if Zc is None else x0 + Zc[:N] @ cvec
        return x, xp, pen, (slack, contact, stick, sign), converged

    @staticmethod
    def _signature(slack, contact, stick, sign) -> bytes:
        return slack.tobytes() + contact.tobytes() + stick.tobytes() + sign.tobytes()

    def _bar_correction(self, u: np.ndarray) -> np.ndarray:
        """Nonlinear minus linearised force of the wire and locator bars at displacement u [N] (free DOFs).

        Only with ``nonlinear_bars=True``: the engine's force T d/l - T0 dX/L of
        :func:`warpcat.kernels.physics.bar_force` (stiffness part) minus K_b du.
        """
        nl = self._nl
        du = (nl["D"] @ u).reshape(-1, 3)
        dX, L = nl["dX"], nl["L"]
        d = dX + du
        dl = (2 * np.einsum("bk,bk->b", dX, du) + np.einsum("bk,bk->b", du, du)) / (np.linalg.norm(d, axis=1) + L)
        l = L + dl
        f = (nl["k"] * dl / l)[:, None] * d + nl["T0"][:, None] * (du / l[:, None] - dX * (dl / (l * L))[:, None])
        h = f - np.einsum("bpq,bq->bp", nl["Kb"], du)
        return -(nl["DT"] @ h.reshape(-1))       # +h on node i, -h on node j

    def step(self) -> None:
        """Advance by one Newmark step, iterating the dropper, contact and friction states."""
        c1, c2, cd, dt = self.c1, self.c2, self.cd, self.dt
        t1 = (self.step_index + 1) * dt
        _, on, e, xi, g = self._head(t1)
        wc = cd * self.u + self.v
        R = self.f_static + self.m * (c1 * self.u + c2 * self.v + self.a) + self.C0 @ wc
        wce = np.append(wc, 0.0)
        # slack-dropper right-hand side: the static force removed, and the axial damping removed
        dw = wce[self.d_jdof] - wce[self.d_idof]
        q_all = self.d_T0[:, None] * self.d_e0 - np.einsum("dab,db->da", self.d_Cd, dw)
        pan = (cd * self.y + self.yv, (c1 * self.y + c2 * self.yv + self.ya) * self.p_mass)
        states0 = (self.slack, self.contact & on, self.stick, self.slip_sign)
        geo = (on, e, xi, g)
        if self._nl is None:
            x0 = self.lu.solve(R)
            x, xp, pen, states, converged = self._solve_states(x0, np.append(x0, 0.0), geo, pan, q_all, states0)
        else:
            # fixed-point iteration on the nonlinear bar forces, with the pre-factored linear matrix
            h = self._bar_correction(self.u + dt * self.v + 0.5 * dt * dt * self.a)
            for _ in range(self.max_outer):
                x0 = self.lu.solve(R + h)
                x, xp, pen, states, converged = self._solve_states(x0, np.append(x0, 0.0), geo, pan, q_all, states0)
                h_new = self._bar_correction(x)
                self.outer_iterations += 1
                done = np.max(np.abs(h_new - h)) <= self.nl_tol_N
                h = h_new
                if done:
                    break
            else:
                converged = False
        if not converged:
            self.nonconverged_steps += 1
        # --- Newmark update with the states the solution was computed with
        du = x - self.u
        self.a = c1 * du - c2 * self.v - self.a
        self.v = cd * du - self.v
        self.u = x
        for p in np.nonzero(on)[0]:      # a pantograph off the line stays as it is
            dy = xp[p] - self.y[p]
            self.ya[p] = c1 * dy - c2 * self.yv[p] - self.ya[p]
            self.yv[p] = cd * dy - self.yv[p]
            self.y[p] = xp[p]
        self.slack, self.contact, self.stick, self.slip_sign = states
        self.fc_prev, self.pen_prev = self.fc, self.pen
        self.fc = np.where(self.contact, self.kc * pen, 0.0)
        self.pen = np.where(on, pen, -np.inf)
        self.step_index += 1

    # ------------------------------------------------------------------ records
    def uz(self, dofs: np.ndarray) -> np.ndarray:
        """Vertical displacement [m] at catenary DOFs (free-DOF indices, N = fixed -> 0)."""
        return np.append(self.u, 0.0)[dofs]

    @staticmethod
    def loss_fraction(p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
        """Share of a step without contact, the penetration interpolated linearly from p0 to p1."""
        out = np.where((p0 <= 0) & (p1 <= 0), 1.0, 0.0)
        mixed = (p0 > 0) != (p1 > 0)
        fin = mixed & np.isfinite(p0) & np.isfinite(p1)
        with np.errstate(invalid="ignore", divide="ignore"):
            neg = np.where(p0 <= 0, -p0, -p1)
            frac = neg / np.abs(p1 - p0)
        out = np.where(fin, frac, out)
        return np.where(mixed & ~fin, 0.5, out)


def run_system(system: System, steps_per_sample: int = 1, n_samples: Optional[int] = None,
               initial_u: Optional[np.ndarray] = None, progress: Optional[Callable[[int, int], None]] = None,
               max_iter: int = 30, nonlinear_bars: bool = False, _progress_state: Optional[dict] = None):
    """Run one system with the Newmark solver; returns (records dict, model, setup time [s]).

    n_samples: recorded samples (default: the system's run, ``system.n_steps // system.steps_per_sample``)
    initial_u: optional initial vertical displacement of every node [m], shape (n_nodes,) (free vibration tests)
    """
    t0 = time.perf_counter()
    mdl = NewmarkModel(system, steps_per_sample=steps_per_sample, max_iter=max_iter, nonlinear_bars=nonlinear_bars)
    setup = time.perf_counter() - t0
    if initial_u is not None:
        u0 = np.zeros((mdl.n_nodes, 3))
        u0[:, 2] = initial_u
        mdl.u = u0.reshape(-1)[mdl.free_dofs].copy()
        # a0 from the equation of motion at t = 0 (no contact: the tests using this have no head on the line)
        mdl.a = (mdl.f_static - mdl.K0 @ mdl.u) / mdl.m
    ns = system.n_steps // system.steps_per_sample if n_samples is None else int(n_samples)
    P, S, nd = mdl.P, mdl.S, mdl.nd
    nsup = len(mdl.support_dof)
    rec = dict(
        force=np.zeros((P, ns)), loss=np.zeros((P, ns)), head_z=np.zeros((P, ns)), stage=np.zeros((P, S, ns)),
        uplift=np.zeros((nsup, ns)), slack=np.zeros(ns, int), slack_time=np.zeros(nd),
        slack_events=np.zeros(nd, int), status=0, fail_step=-1,
    )
    sps = mdl.sps
    ps = _progress_state if _progress_state is not None else {"done": 0, "total": ns * sps, "last": time.perf_counter()}
    for smp in range(ns):
        acc_f = np.zeros(P)
        acc_l = np.zeros(P)
        for _ in range(sps):
            was_slack = mdl.slack.copy()
            mdl.step()
            acc_f += 0.5 * (mdl.fc_prev + mdl.fc)
            acc_l += mdl.loss_fraction(mdl.pen_prev, mdl.pen)
            rec["slack_time"] += mdl.dt * mdl.slack
            rec["slack_events"] += mdl.slack & ~was_slack
        rec["force"][:, smp] = acc_f / sps
        rec["loss"][:, smp] = acc_l / sps
        rec["head_z"][:, smp] = mdl.head_z0 + mdl.y[:, 0]
        rec["stage"][:, :, smp] = mdl.y
        uz = mdl.uz(mdl.support_dof)
        rec["uplift"][:, smp] = uz
        rec["slack"][smp] = int(mdl.slack.sum())
        ps["done"] += sps
        if progress is not None:
            now = time.perf_counter()
            if now - ps["last"] >= 1.0 or ps["done"] >= ps["total"]:
                ps["last"] = now
                progress(ps["done"], ps["total"])
        ok = np.all(np.isfinite(acc_f)) and np.all(np.isfinite(mdl.y[:, 0])) and \
            np.all(np.isfinite(uz)) and np.all(np.abs(uz) <= 10.0)
        if not ok:
            rec["status"] = 1
            rec["fail_step"] = mdl.step_index - 1
            break
    return rec, mdl, setup


def simulate_newmark(cases: Sequence[Case], progress: Optional[Callable[[int, int], None]] = None,
                     steps_per_sample: int = 1, max_iter: int = 30, nonlinear_bars: bool = False) -> Result:
    """Simulate cases (each with its own speed) with the implicit Newmark solver; a :class:`Result`.

    The Result has the engine's channels and layout (see :meth:`Result.from_batch`); its extra attribute
    ``solver_info`` holds per variant the Newmark time step, the state iterations, the number of steps
    whose state iteration hit ``max_iter`` and the largest low-rank correction.
    steps_per_sample: Newmark steps per recorded sample (default 1: dt = 1 / sample_rate_hz).
    """
    cases = [cases] if isinstance(cases, Case) else list(cases)
    if not cases:
        raise InputError("<api>", "cases", cases, "at least one case")
    timings = {}
    t0 = time.perf_counter()
    systems = build_systems(cases)
    timings["statics_s"] = time.perf_counter() - t0
    s0 = systems[0]
    sample_dt = 1.0 / s0.case.scenario.sample_rate_hz
    if any(1.0 / s.case.scenario.sample_rate_hz != sample_dt for s in systems):
        raise InputError("<api>", "scenario.sample_rate_hz", "differs between variants", "one sample rate per call")
    V, P, S = len(systems), s0.case.scenario.pantographs, s0.case.pantograph.stages
    n = max(s.n_steps // s.steps_per_sample for s in systems)
    N, D = len(s0.topology.support_node), s0.topology.n_droppers
    out = dict(force=np.zeros((V, P, n)), loss=np.zeros((V, P, n)), head_z=np.zeros((V, P, n)),
               stage=np.zeros((V, P, S, n)), uplift=np.zeros((V, N, n)), slack=np.zeros((V, n), int),
               slack_time=np.zeros((V, D)), slack_events=np.zeros((V, D), int))
    status = np.zeros(V, int)
    fail = np.full(V, np.nan)
    info = []
    ps = {"done": 0, "total": V * n * int(steps_per_sample), "last": time.perf_counter()}
    setup = 0.0
    t0 = time.perf_counter()
    for v, s in enumerate(systems):
        rec, mdl, su = run_system(s, steps_per_sample=steps_per_sample, n_samples=n, progress=progress,
                                  max_iter=max_iter, nonlinear_bars=nonlinear_bars, _progress_state=ps)
        setup += su
        for k in ("force", "loss", "head_z", "stage", "uplift", "slack", "slack_time", "slack_events"):
            out[k][v] = rec[k]
        status[v] = rec["status"]
        if rec["status"] != 0:
            fail[v] = (rec["fail_step"] + 1) * mdl.dt
        info.append(dict(dt_s=mdl.dt, steps=mdl.step_index, state_iterations=mdl.iterations,
                         nonconverged_steps=mdl.nonconverged_steps, max_rank=mdl.max_rank,
                         free_dofs=mdl.N, nonlinear_bars=bool(nonlinear_bars),
                         outer_iterations=mdl.outer_iterations))
    timings["setup_s"] = setup
    timings["dynamics_s"] = time.perf_counter() - t0 - setup
    t = (np.arange(n) + 1) * sample_dt
    tm = t - sample_dt / 2          # the force is the mean of its interval: position at the middle
    head_x = np.full((V, P, n), np.nan)
    for v, s in enumerate(systems):
        a = s.variant
        for p in range(P):
            x = a.line_x0 + a.speed * tm - p * a.spacing
            on = (x >= a.line_x0) & (x <= a.line_x1)
            head_x[v, p, on] = x[on]
    res = Result(
        time_s=t, sample_rate_hz=1.0 / sample_dt, head_x_m=head_x,
        contact_force_N=out["force"], contact_loss_fraction=out["loss"], head_z_m=out["head_z"],
        stage_z_m=out["stage"], uplift_m=out["uplift"], support_x_m=np.asarray(s0.statics.mesh.support_x_m),
        slack_droppers=out["slack"], dropper_slack_time_s=out["slack_time"],
        dropper_slack_events=out["slack_events"],
        speed_kmh=np.array([s.case.scenario.speed_kmh for s in systems]), status=status, failure_time_s=fail,
        dt_s=sample_dt / int(steps_per_sample), cases=[s.case for s in systems],
        statics=[s.statics for s in systems], variant_ids=np.arange(V), timings=timings, device="cpu",
    )
    res.solver_info = info
    return res
