"""The chain layout of the engine (CPU): one thread per variant, each step walks every wire chain once.

The variant-loop kernel (:mod:`warpcat.kernels.physics`) scatters every bar and bending triplet
into a force array and then updates every node in a second pass. Here the mesh's structure is used
instead (:func:`chain_topology` checks it and refuses a mesh without it):

- the wires are chains of nodes joined by consecutive wire bars (chain c's k-th bar joins its
  nodes k -> k+1), and the bending triplets of a chain are its consecutive node triples;
- the other elements (droppers, locators) are few.

Per step and variant (``advance``):

1. *Phase A*: the forces of the "extra" bars (every bar not in a chain: droppers, locators) are
   computed once, with the droppers' slack bookkeeping, into per-node slots; then the pantographs
   and their contact (the shared ``pantograph_contact``), whose nodes and weights are kept.
2. *Walk*: each chain is walked once. Node r's old state is read once and kept in registers
   (a sliding window of three nodes); the bar r-1 -> r and the bending moment at r-1 are computed
   once; a node's force is complete two nodes later (it needs the moment of the triplet centered
   at its next neighbour), so the leapfrog update of node r-2 is fused into the walk with a lag of
   two nodes and no force array is written.
3. Nodes in no chain (locator pins) are updated from their slots; then runaway check and records.

Force summation order: every node's force is summed in exactly the order of the variant-loop
kernel (static loads minus damping, bars by ascending index, bending triplets by ascending index,
support spring, contact of pantograph 0, 1, ...), with the same expressions, so in float64 the
records agree with the variant-loop kernel bit for bit (tests/test_chain_kernel.py), as far as the
compiler contracts the same products into FMAs.

Stitch wires: a stitch chain's end nodes are messenger nodes ("foreign" ends, owned by the
messenger chain). A chain with foreign ends is walked first; its contributions to the foreign
nodes go into slots of their owner (bar slots: ``fb`` and its sign; bending slots: coefficient and
moment, so that the owner forms ``f - a m`` as the variant-loop kernel does).
"""

import functools

import numpy as np
import warp as wp

from warpcat.kernels.physics import make_funcs


class ChainLayoutError(ValueError):
    """The mesh does not have the structure the chain layout needs (see :func:`chain_topology`)."""


BIG_NODE = 2 ** 31 - 1


def chain_topology(topo: dict, chains, n_nodes: int) -> dict:
    """Integer arrays of the chain layout from a system's topology and its mesh's chains.

    topo: ``System.topo`` (bar_i, bar_j, bend_i, bend_j, bend_k, spring_node, bar_dropper, ...);
    chains: ``statics.mesh.chains`` (node indices of every wire in order along x).
    Raises ChainLayoutError when a fact the walk relies on does not hold:

    - every chain has >= 3 nodes; chain c's bars are consecutive bar indices, bar k joining
      chain nodes k -> k+1 in that orientation, no dropper among them;
    - a chain's bending triplets, if any, are consecutive indices (c[k-1], c[k], c[k+1]), k = 1..;
      every triplet belongs to a chain;
    - a node is in at most two chains; if in two, it is an end node of the later chain ("foreign"
      there) and that later chain has no node that is foreign elsewhere... (one level);
    - every node's own chain elements come first in the variant-loop order (lower bar and triplet
      indices than the bars/triplets that reach it from elsewhere); at most one spring per node.
    """
    bi = np.asarray(topo["bar_i"], np.int64)
    bj = np.asarray(topo["bar_j"], np.int64)
    qi, qj, qk = (np.asarray(topo[k], np.int64) for k in ("bend_i", "bend_j", "bend_k"))
    n_bars, n_bend = len(bi), len(qi)
    bar_dropper = np.asarray(topo["bar_dropper"], np.int64)
    chains = [np.asarray(c, np.int64) for c in chains]
    pair_bar = {(int(a), int(b)): e for e, (a, b) in enumerate(zip(bi, bj))}
    trip = {(int(a), int(b), int(c)): q for q, (a, b, c) in enumerate(zip(qi, qj, qk))}

    owner = np.full(n_nodes, -1, np.int64)       # chain owning (updating) each node
    bar_in_chain = np.zeros(n_bars, bool)
    bend_in_chain = np.zeros(n_bend, bool)
    info = []
    for ci, c in enumerate(chains):
        L = len(c)
        if L < 3:
            raise ChainLayoutError(f"chain {ci} has {L} nodes; the chain layout needs at least 3")
        if len(np.unique(c)) != L:
            raise ChainLayoutError(f"chain {ci} visits a node twice")
        bars = [pair_bar.get((int(c[k]), int(c[k + 1]))) for k in range(L - 1)]
        if any(b is None for b in bars):
            k = next(k for k, b in enumerate(bars) if b is None)
            raise ChainLayoutError(f"chain {ci}: no bar {c[k]} -> {c[k + 1]} (wire bars must join chain "
                                   "nodes in order)")
        bars = np.asarray(bars)
        if not np.array_equal(bars, bars[0] + np.arange(L - 1)):
            raise ChainLayoutError(f"chain {ci}: its bars are not consecutive bar indices")
        if np.any(bar_dropper[bars] >= 0):
            raise ChainLayoutError(f"chain {ci}: a dropper is among its bars")
        bar_in_chain[bars] = True
        trips = [trip.get((int(c[k - 1]), int(c[k]), int(c[k + 1]))) for k in range(1, L - 1)]
        if all(q is None for q in trips):
            q0 = -1
        elif any(q is None for q in trips):
            raise ChainLayoutError(f"chain {ci}: bending triplets on some of its nodes only")
        else:
            trips = np.asarray(trips)
            if not np.array_equal(trips, trips[0] + np.arange(L - 2)):
                raise ChainLayoutError(f"chain {ci}: its bending triplets are not consecutive indices")
            bend_in_chain[trips] = True
            q0 = int(trips[0])
        foreign = [False, False]
        for k in range(L):
            n = c[k]
            if owner[n] < 0:
                owner[n] = ci
            elif k in (0, L - 1):
                foreign[0 if k == 0 else 1] = True
            else:
                raise ChainLayoutError(f"node {n} is an interior node of chain {ci} and also in chain {owner[n]}")
        info.append(dict(nodes=c, bar0=int(bars[0]), bend0=q0, foreign=foreign))
    if not np.all(bend_in_chain):
        raise ChainLayoutError(f"{int(np.sum(~bend_in_chain))} bending triplets are not along a chain")
    has_foreign = [any(x["foreign"]) for x in info]
    for ci, x in enumerate(info):
        for k, fl in ((0, x["foreign"][0]), (-1, x["foreign"][1])):
            if fl and has_foreign[owner[x["nodes"][k]]]:
                raise ChainLayoutError(f"chain {ci}: its end node {x['nodes'][k]} belongs to a chain that has "
                                       "foreign ends itself (nested stitch wires)")

    # --- slots: every contribution a node gets from outside its own chain walk, in the
    # variant-loop order (bars by index, triplets by index)
    bar_slots = [[] for _ in range(n_nodes)]    # (bar index, sign)
    bend_slots = [[] for _ in range(n_nodes)]   # triplet index
    extra = np.nonzero(~bar_in_chain)[0]
    for b in extra:
        bar_slots[bi[b]].append((int(b), 1))
        bar_slots[bj[b]].append((int(b), -1))
    for x in info:
        c, L = x["nodes"], len(x["nodes"])
        if x["foreign"][0]:
            bar_slots[c[0]].append((x["bar0"], 1))
            if x["bend0"] >= 0:
                bend_slots[c[0]].append(x["bend0"])
        if x["foreign"][1]:
            bar_slots[c[-1]].append((x["bar0"] + L - 2, -1))
            if x["bend0"] >= 0:
                bend_slots[c[-1]].append(x["bend0"] + L - 3)
    # own elements of every owned node (to check the order)
    own_bar_max = np.full(n_nodes, -1, np.int64)
    own_bend_max = np.full(n_nodes, -1, np.int64)
    for ci, x in enumerate(info):
        c, L = x["nodes"], len(x["nodes"])
        for k in range(L):
            if owner[c[k]] != ci:
                continue
            own_bar_max[c[k]] = x["bar0"] + min(k, L - 2)
            if x["bend0"] >= 0:
                own_bend_max[c[k]] = x["bend0"] + min(k, L - 3)
    xptr, xslot_bar, xslot_sign = [0], [], []
    bptr, bslot_bend = [0], []
    spec_node = []
    spring_node = np.asarray(topo["spring_node"], np.int64)
    if len(np.unique(spring_node)) != len(spring_node):
        raise ChainLayoutError("the chain layout allows at most one support spring per node")
    node_spring = np.full(n_nodes, -1, np.int64)
    node_spring[spring_node] = np.arange(len(spring_node))
    node_spec = np.full(n_nodes, -1, np.int64)
    for n in range(n_nodes):
        bs = sorted(bar_slots[n])
        qs = sorted(bend_slots[n])
        if bs and bs[0][0] <= own_bar_max[n]:
            raise ChainLayoutError(f"node {n}: a bar from outside its chain comes before its chain's bars")
        if qs and qs[0] <= own_bend_max[n]:
            raise ChainLayoutError(f"node {n}: a triplet from outside its chain comes before its chain's triplets")
        if not bs and not qs and node_spring[n] < 0 and owner[n] >= 0:
            continue
        node_spec[n] = len(spec_node)
        spec_node.append(n)
        for b, sg in bs:
            xslot_bar.append(b)
            xslot_sign.append(sg)
        xptr.append(len(xslot_bar))
        bslot_bend.extend(qs)
        bptr.append(len(bslot_bend))
    # slot of (bar, end) and of (triplet, node)
    slot_of = {}
    for s, (b, sg) in enumerate(zip(xslot_bar, xslot_sign)):
        slot_of[(b, sg)] = s
    bslot_of = {}
    for k, n in enumerate(spec_node):
        for s in range(bptr[k], bptr[k + 1]):
            bslot_of[(bslot_bend[s], n)] = s
    # walk order: chains with foreign ends first
    order = [ci for ci in range(len(info)) if has_foreign[ci]] + [ci for ci in range(len(info)) if not has_foreign[ci]]
    ch_ptr, ch_node, ch_bar0, ch_bend0, ch_fslot = [0], [], [], [], []
    for ci in order:
        x = info[ci]
        c, L = x["nodes"], len(x["nodes"])
        ch_node.extend(c.tolist())
        ch_ptr.append(len(ch_node))
        ch_bar0.append(x["bar0"])
        ch_bend0.append(x["bend0"])
        f = [-1, -1, -1, -1]  # bar slot and bend slot of the first node, then of the last (-1: owned)
        if x["foreign"][0]:
            f[0] = slot_of[(x["bar0"], 1)]
            f[1] = bslot_of[(x["bend0"], int(c[0]))] if x["bend0"] >= 0 else -1
        if x["foreign"][1]:
            f[2] = slot_of[(x["bar0"] + L - 2, -1)]
            f[3] = bslot_of[(x["bend0"] + L - 3, int(c[-1]))] if x["bend0"] >= 0 else -1
        ch_fslot.append(f)
    own_first = [0 if info[ci]["foreign"][0] else 1 for ci in order]
    own_last = [0 if info[ci]["foreign"][1] else 1 for ci in order]
    loose = np.nonzero(owner < 0)[0]
    i32 = lambda a: np.ascontiguousarray(np.asarray(a, np.int64).astype(np.int32).reshape(-1))
    fs = np.asarray(ch_fslot, np.int64).reshape(-1, 4)
    return dict(
        ch_ptr=i32(ch_ptr), ch_node=i32(ch_node), ch_bar0=i32(ch_bar0), ch_bend0=i32(ch_bend0),
        ch_own_first=i32(own_first), ch_own_last=i32(own_last),
        ch_fbar0=i32(fs[:, 0]), ch_fbend0=i32(fs[:, 1]), ch_fbar1=i32(fs[:, 2]), ch_fbend1=i32(fs[:, 3]),
        node_spec=i32(node_spec), spec_xptr=i32(xptr), spec_bptr=i32(bptr),
        spec_spring=i32(node_spring[np.asarray(spec_node, np.int64)] if spec_node else []),
        xslot_sign=i32(xslot_sign), bslot_bend=i32(bslot_bend),
        xb_bar=i32(extra), xb_si=i32([slot_of[(int(b), 1)] for b in extra]),
        xb_sj=i32([slot_of[(int(b), -1)] for b in extra]),
        loose_node=i32(loose),
    )


@functools.lru_cache(maxsize=None)
def make_chain_kernels(precision: str = "float32"):
    """The chain-walk kernel ``advance`` for state of ``precision``; compiled once (see the module doc)."""
    fn = make_funcs(precision)
    scalar, vec3, bar_force, pantograph_contact = fn.scalar, fn.vec3, fn.bar_force, fn.pantograph_contact

    @wp.func
    def add_bar_slots(f: vec3, v: int, sp: int, spec_xptr: wp.array(dtype=int), xslot_sign: wp.array(dtype=int),
                      xslot: wp.array2d(dtype=vec3)):
        """f plus the forces of the bars from outside the node's chain walk, in bar order."""
        for s in range(spec_xptr[sp], spec_xptr[sp + 1]):
            if xslot_sign[s] > 0:
                f = f + xslot[v, s]
            else:
                f = f - xslot[v, s]
        return f

    @wp.func
    def finish_node(f: vec3, v: int, n: int, sp: int, un: vec3, vn: vec3,
                    spec_bptr: wp.array(dtype=int), bslot_a: wp.array2d(dtype=scalar),
                    bslot_m: wp.array2d(dtype=vec3), spec_spring: wp.array(dtype=int),
                    spring_k: wp.array2d(dtype=scalar), spring_c: wp.array2d(dtype=scalar),
                    c_lo: int, c_hi: int, n_panto: int, c_na: wp.array2d(dtype=int), c_nb: wp.array2d(dtype=int),
                    c_xi: wp.array2d(dtype=scalar), c_f: wp.array2d(dtype=scalar)):
        """f plus the triplets from outside the chain walk, the support spring and the contact."""
        zero = scalar(0.0)
        one = scalar(1.0)
        if sp >= 0:
            for s in range(spec_bptr[sp], spec_bptr[sp + 1]):
                f = f - bslot_a[v, s] * bslot_m[v, s]
            si = spec_spring[sp]
            if si >= 0:
                fz = -spring_k[v, si] * un[2] - spring_c[v, si] * vn[2]
                f = f + vec3(zero, zero, fz)
        if n >= c_lo and n <= c_hi:
            for p in range(n_panto):
                if c_na[v, p] == n:
                    f = f + vec3(zero, zero, (one - c_xi[v, p]) * c_f[v, p])
                if c_nb[v, p] == n:
                    f = f + vec3(zero, zero, c_xi[v, p] * c_f[v, p])
        return f

    @wp.func
    def update_node(v: int, n: int, un: vec3, vn: vec3, f: vec3, dt: scalar, inv_mass: wp.array2d(dtype=vec3),
                    u: wp.array2d(dtype=vec3), vel: wp.array2d(dtype=vec3), bad: int):
        """Leapfrog update of node n from its old state and force; returns the lowest bad node so far."""
        v_new = vn + dt * wp.cw_mul(inv_mass[v, n], f)
        u_new = un + dt * v_new
        vel[v, n] = v_new
        u[v, n] = u_new
        out = bad
        if not (wp.dot(u_new, u_new) <= scalar(100.0)):
            out = wp.min(bad, n)
        return out

    @wp.kernel(enable_backward=False, module="unique")
    def advance(
        # Model (topology, shared by the batch):
        bar_i: wp.array(dtype=int), bar_j: wp.array(dtype=int), bar_tonly: wp.array(dtype=int),
        cw_node: wp.array(dtype=int), support_node: wp.array(dtype=int), bar_dropper: wp.array(dtype=int),
        # Chain topology (chain_topology):
        ch_ptr: wp.array(dtype=int), ch_node: wp.array(dtype=int), ch_bar0: wp.array(dtype=int),
        ch_bend0: wp.array(dtype=int), ch_own_first: wp.array(dtype=int), ch_own_last: wp.array(dtype=int),
        ch_fbar0: wp.array(dtype=int), ch_fbend0: wp.array(dtype=int), ch_fbar1: wp.array(dtype=int),
        ch_fbend1: wp.array(dtype=int), node_spec: wp.array(dtype=int), spec_xptr: wp.array(dtype=int),
        spec_bptr: wp.array(dtype=int), spec_spring: wp.array(dtype=int), xslot_sign: wp.array(dtype=int),
        xb_bar: wp.array(dtype=int), xb_si: wp.array(dtype=int), xb_sj: wp.array(dtype=int),
        loose_node: wp.array(dtype=int),
        # Model (per variant):
        bar_dX: wp.array2d(dtype=vec3), bar_L: wp.array2d(dtype=scalar), bar_T0: wp.array2d(dtype=scalar),
        bar_k: wp.array2d(dtype=scalar), bar_ct: wp.array2d(dtype=scalar), bar_ca: wp.array2d(dtype=scalar),
        bend_abc: wp.array2d(dtype=vec3), bend_EIw: wp.array2d(dtype=scalar),
        spring_k: wp.array2d(dtype=scalar), spring_c: wp.array2d(dtype=scalar),
        inv_mass: wp.array2d(dtype=vec3), mass: wp.array2d(dtype=scalar), f_static: wp.array2d(dtype=vec3),
        cw_x: wp.array2d(dtype=scalar), cw_z: wp.array2d(dtype=scalar),
        alpha: wp.array(dtype=scalar), beta: wp.array(dtype=scalar), dt_arr: wp.array(dtype=scalar),
        speed: wp.array(dtype=scalar), spacing: wp.array(dtype=scalar), kc: wp.array(dtype=scalar),
        head_z0: wp.array(dtype=scalar), line_x0: wp.array(dtype=scalar), line_x1: wp.array(dtype=scalar),
        p_mass: wp.array2d(dtype=scalar), p_k: wp.array2d(dtype=scalar), p_c: wp.array2d(dtype=scalar),
        p_mu: wp.array2d(dtype=scalar), p_vreg: wp.array(dtype=scalar), p_uplift: wp.array(dtype=scalar),
        n_panto: int, n_stage: int, step0: int, n_steps: int, steps_per_sample: int, v0: int,
        # Data in/out (state):
        u: wp.array2d(dtype=vec3), vel: wp.array2d(dtype=vec3),
        py: wp.array3d(dtype=scalar), pv: wp.array3d(dtype=scalar), p_elem: wp.array2d(dtype=int),
        acc_f: wp.array2d(dtype=scalar), acc_loss: wp.array2d(dtype=scalar),
        slack_prev: wp.array2d(dtype=int), status: wp.array(dtype=int), fail_step: wp.array(dtype=int),
        fail_node: wp.array(dtype=int),
        # Scratch of the chain layout (per variant):
        xslot: wp.array2d(dtype=vec3), bslot_a: wp.array2d(dtype=scalar), bslot_m: wp.array2d(dtype=vec3),
        c_na: wp.array2d(dtype=int), c_nb: wp.array2d(dtype=int), c_xi: wp.array2d(dtype=scalar),
        c_f: wp.array2d(dtype=scalar),
        # Data out (records, per sample):
        rec_force: wp.array3d(dtype=scalar), rec_loss: wp.array3d(dtype=scalar),
        rec_head_z: wp.array3d(dtype=scalar), rec_stage: wp.array4d(dtype=scalar),
        rec_uplift: wp.array3d(dtype=scalar), rec_slack: wp.array2d(dtype=int),
        slack_time: wp.array2d(dtype=scalar), slack_events: wp.array2d(dtype=int),
    ):
        v = wp.tid() + v0
        if status[v] != 0:
            return
        dt = dt_arr[v]
        al = alpha[v]
        bv = beta[v]
        n_walk = ch_bar0.shape[0]
        zero = scalar(0.0)
        one = scalar(1.0)
        for step in range(step0, step0 + n_steps):
            t = scalar(step) * dt
            # --- phase A: bars outside the chains (droppers, locators) into their nodes' slots
            n_slack = int(0)
            for e in range(xb_bar.shape[0]):
                b = xb_bar[e]
                i = bar_i[b]
                j = bar_j[b]
                fb, T = bar_force(bar_dX[v, b], u[v, j] - u[v, i], vel[v, j] - vel[v, i], bar_L[v, b],
                                  bar_T0[v, b], bar_k[v, b], bar_ct[v, b], bar_ca[v, b], bar_tonly[b])
                xslot[v, xb_si[e]] = fb
                xslot[v, xb_sj[e]] = fb
                d = bar_dropper[b]
                if d >= 0:
                    slack = int(0)
                    if T <= zero:
                        slack = 1
                        n_slack += 1
                        slack_time[v, d] = slack_time[v, d] + dt
                    if slack == 1 and slack_prev[v, d] == 0:
                        slack_events[v, d] = slack_events[v, d] + 1
                    slack_prev[v, d] = slack
            # --- pantographs and penalty contact (from u_n, before any node moves)
            c_lo = int(BIG_NODE)
            c_hi = int(-1)
            for p in range(n_panto):
                fc, na, nb, xi = pantograph_contact(v, p, t, dt, n_stage, cw_node, cw_x, cw_z, u, line_x0, line_x1,
                                                    speed, spacing, kc, head_z0, p_mass, p_k, p_c, p_mu, p_vreg,
                                                    p_uplift, py, pv, p_elem)
                c_na[v, p] = na
                c_nb[v, p] = nb
                c_xi[v, p] = xi
                c_f[v, p] = fc
                if na >= 0:
                    c_lo = wp.min(c_lo, wp.min(na, nb))
                    c_hi = wp.max(c_hi, wp.max(na, nb))
                acc_f[v, p] = acc_f[v, p] + fc
                if fc <= zero:
                    acc_loss[v, p] = acc_loss[v, p] + one
            # --- walk every chain: bars, bending and the update (lag 2) in one pass
            bad = int(BIG_NODE)
            for c in range(n_walk):
                p0 = ch_ptr[c]
                L = ch_ptr[c + 1] - p0
                b0 = ch_bar0[c]
                q0 = ch_bend0[c]
                own0 = ch_own_first[c]
                n_a = ch_node[p0]
                n_b = ch_node[p0 + 1]
                ua = u[v, n_a]
                va = vel[v, n_a]
                wa = ua + bv * va
                ub = u[v, n_b]
                vb = vel[v, n_b]
                wb = ub + bv * vb
                fb_prev, T0_ = bar_force(bar_dX[v, b0], ub - ua, vb - va, bar_L[v, b0], bar_T0[v, b0], bar_k[v, b0],
                                         bar_ct[v, b0], bar_ca[v, b0], bar_tonly[b0])
                sp_a = node_spec[n_a]
                Pa = vec3(zero, zero, zero)
                if own0 != 0:
                    Pa = f_static[v, n_a] - al * mass[v, n_a] * va
                    Pa = Pa + fb_prev
                    if sp_a >= 0:
                        Pa = add_bar_slots(Pa, v, sp_a, spec_xptr, xslot_sign, xslot)
                else:
                    xslot[v, ch_fbar0[c]] = fb_prev
                m_prev = vec3(zero, zero, zero)
                a_prev = vec3(zero, zero, zero)
                for r in range(2, L):
                    n_r = ch_node[p0 + r]
                    ur = u[v, n_r]
                    vr = vel[v, n_r]
                    wr = ur + bv * vr
                    b = b0 + r - 1
                    fb, T = bar_force(bar_dX[v, b], ur - ub, vr - vb, bar_L[v, b], bar_T0[v, b], bar_k[v, b],
                                      bar_ct[v, b], bar_ca[v, b], bar_tonly[b])
                    Pb = f_static[v, n_b] - al * mass[v, n_b] * vb
                    Pb = Pb - fb_prev
                    Pb = Pb + fb
                    sp_b = node_spec[n_b]
                    if sp_b >= 0:
                        Pb = add_bar_slots(Pb, v, sp_b, spec_xptr, xslot_sign, xslot)
                    m = vec3(zero, zero, zero)
                    a = vec3(zero, zero, zero)
                    first_foreign = r == 2 and own0 == 0
                    if q0 >= 0:
                        q = q0 + r - 2
                        a = bend_abc[v, q]
                        kap = a[0] * wa + a[1] * wb + a[2] * wr
                        m = bend_EIw[v, q] * vec3(zero, kap[1], kap[2])
                        if r >= 3:
                            Pb = Pb - a_prev[2] * m_prev
                        Pb = Pb - a[1] * m
                        if first_foreign:
                            bslot_a[v, ch_fbend0[c]] = a[0]
                            bslot_m[v, ch_fbend0[c]] = m
                        else:
                            Pa = Pa - a[0] * m
                    if not first_foreign:
                        Pa = finish_node(Pa, v, n_a, sp_a, ua, va, spec_bptr, bslot_a, bslot_m, spec_spring,
                                         spring_k, spring_c, c_lo, c_hi, n_panto, c_na, c_nb, c_xi, c_f)
                        bad = update_node(v, n_a, ua, va, Pa, dt, inv_mass, u, vel, bad)
                    n_a = n_b
                    ua = ub
                    va = vb
                    wa = wb
                    Pa = Pb
                    sp_a = sp_b
                    n_b = n_r
                    ub = ur
                    vb = vr
                    wb = wr
                    fb_prev = fb
                    m_prev = m
                    a_prev = a
                # the last two nodes: n_a (interior, owned) and n_b (the chain's last node)
                sp_b = node_spec[n_b]
                Pb = vec3(zero, zero, zero)
                if ch_own_last[c] != 0:
                    Pb = f_static[v, n_b] - al * mass[v, n_b] * vb
                    Pb = Pb - fb_prev
                    if sp_b >= 0:
                        Pb = add_bar_slots(Pb, v, sp_b, spec_xptr, xslot_sign, xslot)
                    if q0 >= 0:
                        Pb = Pb - a_prev[2] * m_prev
                else:
                    xslot[v, ch_fbar1[c]] = fb_prev
                    if q0 >= 0:
                        bslot_a[v, ch_fbend1[c]] = a_prev[2]
                        bslot_m[v, ch_fbend1[c]] = m_prev
                Pa = finish_node(Pa, v, n_a, sp_a, ua, va, spec_bptr, bslot_a, bslot_m, spec_spring,
                                 spring_k, spring_c, c_lo, c_hi, n_panto, c_na, c_nb, c_xi, c_f)
                bad = update_node(v, n_a, ua, va, Pa, dt, inv_mass, u, vel, bad)
                if ch_own_last[c] != 0:
                    Pb = finish_node(Pb, v, n_b, sp_b, ub, vb, spec_bptr, bslot_a, bslot_m, spec_spring,
                                     spring_k, spring_c, c_lo, c_hi, n_panto, c_na, c_nb, c_xi, c_f)
                    bad = update_node(v, n_b, ub, vb, Pb, dt, inv_mass, u, vel, bad)
            # --- nodes in no chain (locator pins): their slots only
            for k in range(loose_node.shape[0]):
                n = loose_node[k]
                un = u[v, n]
                vn = vel[v, n]
                sp = node_spec[n]
                f = f_static[v, n] - al * mass[v, n] * vn
                f = add_bar_slots(f, v, sp, spec_xptr, xslot_sign, xslot)
                f = finish_node(f, v, n, sp, un, vn, spec_bptr, bslot_a, bslot_m, spec_spring,
                                spring_k, spring_c, c_lo, c_hi, n_panto, c_na, c_nb, c_xi, c_f)
                bad = update_node(v, n, un, vn, f, dt, inv_mass, u, vel, bad)
            # a displacement above 10 m or not finite stops the variant, the lowest such node is the place
            if bad < BIG_NODE:
                status[v] = 1
                fail_step[v] = step
                fail_node[v] = bad
                return
            # --- record one sample every steps_per_sample steps (as the variant-loop kernel)
            if (step + 1) % steps_per_sample == 0:
                smp = (step + 1) // steps_per_sample - 1
                if smp < rec_force.shape[2]:
                    inv_n = one / scalar(steps_per_sample)
                    ok = int(1)
                    for p in range(n_panto):
                        rec_force[v, p, smp] = acc_f[v, p] * inv_n
                        rec_loss[v, p, smp] = acc_loss[v, p] * inv_n
                        rec_head_z[v, p, smp] = head_z0[v] + py[v, p, 0]
                        if not wp.isfinite(acc_f[v, p]) or not wp.isfinite(py[v, p, 0]):
                            ok = 0
                            fail_node[v] = -1 - p  # pantograph p
                        acc_f[v, p] = zero
                        acc_loss[v, p] = zero
                        for s in range(n_stage):
                            rec_stage[v, p, s, smp] = py[v, p, s]
                    for s in range(support_node.shape[0]):
                        rec_uplift[v, s, smp] = u[v, support_node[s]][2]
                    rec_slack[v, smp] = n_slack
                    if ok == 0:
                        status[v] = 1
                        fail_step[v] = step
                        return

    return advance, scalar, vec3


#: names of chain_topology's arrays in the order of the kernel's "chain topology" parameters
CHAIN_TOPO = ("ch_ptr", "ch_node", "ch_bar0", "ch_bend0", "ch_own_first", "ch_own_last", "ch_fbar0", "ch_fbend0",
              "ch_fbar1", "ch_fbend1", "node_spec", "spec_xptr", "spec_bptr", "spec_spring", "xslot_sign",
              "xb_bar", "xb_si", "xb_sj", "loose_node")


class ChainStepper:
    """The chain layout on the arrays of a :class:`warpcat.engine.Batch` (its topo, model, state, records).

    ``ChainStepper(batch).advance(step0, n_steps, v0, count)`` does what ``Batch.advance`` does with
    the variant-loop kernel. Raises ChainLayoutError for a mesh without the chain structure."""

    def __init__(self, batch):
        self.batch = batch
        s0 = batch.systems[0]
        self.kernel, _, _ = make_chain_kernels(s0.case.scenario.precision)
        ct = chain_topology(s0.topo, s0.statics.mesh.chains, s0.statics.mesh.n_nodes)
        dev = batch.device
        self.ctopo = {k: wp.array(v, dtype=int, device=dev) for k, v in ct.items()}
        V, P = len(batch.systems), batch.n_panto
        zeros = lambda shape, dtype=None: wp.zeros(shape, dtype=dtype or batch.scalar, device=dev)
        n_x, n_b = max(1, len(ct["xslot_sign"])), max(1, int(ct["spec_bptr"][-1]))
        self.scratch = dict(xslot=zeros((V, n_x), batch.vec3), bslot_a=zeros((V, n_b)),
                            bslot_m=zeros((V, n_b), batch.vec3), c_na=zeros((V, P), int), c_nb=zeros((V, P), int),
                            c_xi=zeros((V, P)), c_f=zeros((V, P)))

    def inputs(self, step0: int, n_steps: int, v0: int = 0) -> list:
        b = self.batch
        t, m, s, r, ct, x = b.topo, b.model, b.state, b.records, self.ctopo, self.scratch
        return [
            t["bar_i"], t["bar_j"], t["bar_tonly"], t["cw_node"], t["support_node"], t["bar_dropper"],
            *(ct[k] for k in CHAIN_TOPO),
            m["bar_dX"], m["bar_L"], m["bar_T0"], m["bar_k"], m["bar_ct"], m["bar_ca"], m["bend_abc"],
            m["bend_EIw"], m["spring_k"], m["spring_c"], m["inv_mass"], m["mass"], m["f_static"],
            m["cw_x"], m["cw_z"], m["alpha"], m["beta"], m["dt"], m["speed"], m["spacing"], m["kc"],
            m["head_z0"], m["line_x0"], m["line_x1"], m["p_mass"], m["p_k"], m["p_c"], m["p_mu"],
            m["p_vreg"], m["p_uplift"],
            b.n_panto, b.n_stage, int(step0), int(n_steps), b.steps_per_sample, int(v0),
            s["u"], s["vel"], s["py"], s["pv"], s["p_elem"], s["acc_f"], s["acc_loss"],
            s["slack_prev"], s["status"], s["fail_step"], s["fail_node"],
            x["xslot"], x["bslot_a"], x["bslot_m"], x["c_na"], x["c_nb"], x["c_xi"], x["c_f"],
            r["rec_force"], r["rec_loss"], r["rec_head_z"], r["rec_stage"], r["rec_uplift"], r["rec_slack"],
            r["slack_time"], r["slack_events"],
        ]

    def advance(self, step0: int, n_steps: int, v0: int = 0, count=None):
        count = len(self.batch.systems) - v0 if count is None else count
        wp.launch(self.kernel, dim=count, inputs=self.inputs(step0, n_steps, v0), device=self.batch.device)
