"""The linearised catenary of the Newmark reference solver: global sparse stiffness, damping and
lumped mass of a System, assembled about its static state (docs/reference.md)."""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from warpcat.model.system import System


def _block_coo(ni: np.ndarray, nj: np.ndarray, blocks: np.ndarray):
    """COO triplets of 3x3 blocks ``blocks[b]`` of two-node elements (i, j): +B at (i,i), (j,j), -B at (i,j), (j,i)."""
    ii = 3 * ni[:, None] + np.arange(3)
    jj = 3 * nj[:, None] + np.arange(3)
    rows, cols, vals = [], [], []
    for a, b, s in ((ii, ii, 1.0), (jj, jj, 1.0), (ii, jj, -1.0), (jj, ii, -1.0)):
        rows.append(np.broadcast_to(a[:, :, None], blocks.shape).ravel())
        cols.append(np.broadcast_to(b[:, None, :], blocks.shape).ravel())
        vals.append((s * blocks).ravel())
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)


def assemble_catenary(system: System):
    """Global (3 n_nodes) sparse stiffness K and damping C of the all-taut linearised catenary, and mass m.

    Returns (K, C, m_dof) with K, C scipy CSR [N/m], [N s/m] and m_dof the lumped mass per DOF [kg].
    Damping as in the engine (module docstring): alpha M + beta on the wires' transverse stiffness,
    the bending, the droppers' axial stiffness and the springs; none on axial wire stiffness or locators.
    """
    a, t, par = system.line, system.topology, system.variant
    n = len(a.mass)
    dX, L, T0, k = a.bar_dX, a.bar_L, a.bar_T0, a.bar_k
    e0 = dX / L[:, None]
    P = e0[:, :, None] * e0[:, None, :]
    Q = np.eye(3)[None] - P
    Kb = k[:, None, None] * P + (T0 / L)[:, None, None] * Q
    Cb = a.bar_ct[:, None, None] * Q + a.bar_ca[:, None, None] * P
    bi, bj = t.bar_i.astype(np.int64), t.bar_j.astype(np.int64)
    rK, cK, vK = [], [], []
    rC, cC, vC = [], [], []
    r, c, v = _block_coo(bi, bj, Kb)
    rK.append(r); cK.append(c); vK.append(v)
    r, c, v = _block_coo(bi, bj, Cb)
    rC.append(r); cC.append(c); vC.append(v)
    # bending of the wires: EI w (c c^T) on the y and z components of the triplet (i, j, k)
    if len(t.bend_i):
        nodes = np.stack([t.bend_i, t.bend_j, t.bend_k], axis=1).astype(np.int64)
        abc = a.bend_abc
        blk = a.bend_EIw[:, None, None] * abc[:, :, None] * abc[:, None, :]
        for comp in (1, 2):
            d = 3 * nodes + comp
            rr = np.broadcast_to(d[:, :, None], blk.shape).ravel()
            cc = np.broadcast_to(d[:, None, :], blk.shape).ravel()
            rK.append(rr); cK.append(cc); vK.append(blk.ravel())
            rC.append(rr); cC.append(cc); vC.append(par.beta * blk.ravel())
    # vertical support springs
    if len(t.spring_node):
        d = 3 * t.spring_node.astype(np.int64) + 2
        rK.append(d); cK.append(d); vK.append(np.asarray(a.spring_k, float))
        rC.append(d); cC.append(d); vC.append(np.asarray(a.spring_c, float))
    m_dof = np.repeat(np.asarray(a.mass, float), 3)
    d = np.arange(3 * n)
    rC.append(d); cC.append(d); vC.append(par.alpha * m_dof)
    shape = (3 * n, 3 * n)
    K = sp.coo_matrix((np.concatenate(vK), (np.concatenate(rK), np.concatenate(cK))), shape=shape).tocsr()
    C = sp.coo_matrix((np.concatenate(vC), (np.concatenate(rC), np.concatenate(cC))), shape=shape).tocsr()
    return K, C, m_dof
