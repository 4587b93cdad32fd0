"""The engine's explicit step written the obvious way in NumPy: the performance baseline.

Same model, same arrays (:func:`warpcat.model.system.build_system`), same leapfrog as
:mod:`warpcat.kernels.physics`, vectorised over elements with ``np.bincount`` scatters, one variant,
float64. It is what a user would write without Warp; ``warpcat bench`` times it against the kernel,
and tests/test_bench.py checks that it follows the same trajectory as the kernel, so that the
comparison is between two implementations of one computation.
"""
from __future__ import annotations

import numpy as np

from warpcat.model.system import System


class NumpyStepper:
    """State and one explicit step of one variant (SI units; u, vel: (n_nodes, 3) [m], [m/s])."""

    def __init__(self, system: System):
        if system.topology.n_contact_wires > 1:
            raise ValueError("the NumPy benchmark step models a line of one contact wire")
        self.s = system
        a, t, par = system.line, system.topology, system.variant
        self.a, self.t, self.par = a, t, par
        n = system.statics.mesh.n_nodes
        self.n = n
        self.u = np.zeros((n, 3))
        self.vel = np.zeros((n, 3))
        P = system.case.scenario.pantographs
        S = system.case.pantograph.stages
        self.py = np.zeros((P, S))
        self.pv = np.zeros((P, S))
        self.p_elem = np.zeros(P, int)
        self.dt = system.dt_s
        self.step_index = 0
        self.e0 = a.bar_dX / a.bar_L[:, None]
        self.last_contact_force = np.zeros(P)

    def _scatter(self, idx, values):
        """Sum rows of values (m, 3) into nodes idx -> (n, 3)."""
        out = np.empty((self.n, 3))
        for c in range(3):
            out[:, c] = np.bincount(idx, weights=values[:, c], minlength=self.n)
        return out

    def step(self):
        a, t, par = self.a, self.t, self.par
        u, vel, dt = self.u, self.vel, self.dt
        time = self.step_index * dt
        f = a.f_static - par.alpha * a.mass[:, None] * vel
        # bars (wires, droppers, locators): force on node i is T d/l minus its static value
        i, j = t.bar_i, t.bar_j
        dX, L, T0, k = a.bar_dX, a.bar_L, a.bar_T0, a.bar_k
        du = u[j] - u[i]
        dv = vel[j] - vel[i]
        d = dX + du
        dl = (2 * np.einsum("ij,ij->i", dX, du) + np.einsum("ij,ij->i", du, du)) / (np.linalg.norm(d, axis=1) + L)
        l = L + dl
        T = T0 + k * dl
        slack = (t.bar_tonly != 0) & (T < 0)
        T = np.where(slack, 0.0, T)
        fb = ((T - T0) / l)[:, None] * d + T0[:, None] * (du / l[:, None] - dX * (dl / (l * L))[:, None])
        dva = np.einsum("ij,ij->i", dv, self.e0)
        taut = np.where(slack, 0.0, 1.0)
        fb += a.bar_ct[:, None] * (dv - dva[:, None] * self.e0) + (taut * a.bar_ca * dva)[:, None] * self.e0
        f += self._scatter(i, fb) - self._scatter(j, fb)
        # bending of the wires, transverse components only
        if len(t.bend_i):
            bi, bj, bk = t.bend_i, t.bend_j, t.bend_k
            abc = a.bend_abc
            w = u + par.beta * vel
            kap = abc[:, 0:1] * w[bi] + abc[:, 1:2] * w[bj] + abc[:, 2:3] * w[bk]
            m = a.bend_EIw[:, None] * kap
            m[:, 0] = 0.0
            f -= (self._scatter(bi, abc[:, 0:1] * m) + self._scatter(bj, abc[:, 1:2] * m)
                  + self._scatter(bk, abc[:, 2:3] * m))
        # support springs (vertical)
        sn = t.spring_node
        if len(sn):
            f[:, 2] -= np.bincount(sn, weights=a.spring_k * u[sn, 2] + a.spring_c * vel[sn, 2], minlength=self.n)
        # pantographs and penalty contact (a Python loop: a handful of masses)
        cw, cw_x, cw_z = t.cw_node, a.cw_x, a.cw_z
        for p in range(self.py.shape[0]):
            x = par.line_x0 + par.speed * time - p * par.spacing
            fc = 0.0
            if par.line_x0 <= x <= par.line_x1:
                e = int(np.clip(np.searchsorted(cw_x, x, side="right") - 1, 0, len(cw) - 2))
                xi = (x - cw_x[e]) / (cw_x[e + 1] - cw_x[e])
                na, nb = cw[e], cw[e + 1]
                zw = (1 - xi) * (cw_z[e] + u[na, 2]) + xi * (cw_z[e + 1] + u[nb, 2])
                pen = par.head_z0 + self.py[p, 0] - zw
                fc = par.kc * pen if pen > 0 else 0.0
                f[na, 2] += (1 - xi) * fc
                f[nb, 2] += xi * fc
                self._pantograph(p, fc)
            self.last_contact_force[p] = fc
        vel += dt * a.inv_mass * f
        u += dt * vel
        self.step_index += 1

    def _pantograph(self, p, fc):
        par = self.par
        S = self.py.shape[1]
        fup = -fc
        for s in range(S):
            below = s + 1 < S
            rel = self.py[p, s] - (self.py[p, s + 1] if below else 0.0)
            relv = self.pv[p, s] - (self.pv[p, s + 1] if below else 0.0)
            preload = par.p_uplift if below else 0.0
            fs = preload - par.p_k[s] * rel - par.p_c[s] * relv - par.p_mu[s] * np.clip(relv / par.p_vreg, -1, 1)
            ftot = fup + fs + (0.0 if below else par.p_uplift)
            self.pv[p, s] += self.dt * ftot / par.p_mass[s]
            fup = -fs
        self.py[p] += self.dt * self.pv[p]
