"""Finite-element mesh of a catenary: nodes, wire elements, droppers, supports.

Coordinates: x along the line from the first support [m], y lateral [m], z vertical, upwards,
from the contact wire's design level at the supports [m]. Every node has three translational
degrees of freedom.

The mesh holds the topology and the plan geometry (x, y); the vertical geometry comes from the
statics (:mod:`warpcat.model.classical`, :mod:`warpcat.model.statics`).

Layout choices (documented in docs/engine.md):
- wire nodes at every support, dropper, stitch-wire end, and in between at about
  ``element_length_m`` (each interval divided into equal elements);
- contact and messenger wire zig-zag in plan between the supports (y = +stagger, -stagger, ...,
  alternating); a stitch wire is straight in plan between its two clamps on the messenger;
- stitch wires at the interior supports only (the end supports are anchors); a stitch wire's two
  end nodes are messenger nodes (the clamps), the droppers inside it hang from it;
- droppers are single two-node bars (no interior nodes), their mass lumped on their end nodes;
- a hinged steady arm (locator) is a bar from a fixed pin node to the contact wire node at the
  support; a spring steady arm is a vertical spring on that node;
- a twin contact wire ([catenary.twin_contact_wire]) is a second contact-wire chain with the nodes of
  the first at the same x, laterally offset: wire k at y = zig-zag(x) + (k - 1/2) spacing; its chain
  comes last (chains: [contact 0, messenger, stitch..., contact 1]) and its nodes after all the others
  (then its locator pins), so that a single-wire line's numbering is unchanged; every dropper position
  has one dropper per contact wire, both hanging from the same messenger (or stitch) node;
- with shared droppers (``droppers = "yoke"``) every dropper position has one dropper, from the
  messenger (or stitch) node to the middle node of a yoke: a chain of three nodes (contact wire 0's
  node, the middle, contact wire 1's node) across the two wires, whose two elements and bending
  triplet make it a short stiff beam; the middle nodes come after every other node.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from warpcat.spec.case import CatenarySpec
from warpcat.spec.sections import offset_at

CONTACT, MESSENGER, STITCH, PIN, YOKE = 0, 1, 2, 3, 4
WIRE_NAMES = ("contact_wire", "messenger_wire", "stitch_wire")


@dataclass
class Mesh:
    """Topology and plan geometry of one catenary.

    node_x_m, node_y_m: plan position of every node [m], shape (n_nodes,)
    node_kind: CONTACT, MESSENGER, STITCH, PIN or YOKE (a yoke's middle) per node, shape (n_nodes,)
    chains: node indices of every wire in order along x: [contact, messenger, stitch...], and with a
        twin contact wire its chain next: [contact 0, messenger, stitch..., contact 1], then the yokes'
        (three nodes each, across the wires)
    chain_kind: CONTACT / MESSENGER / STITCH / YOKE of every chain
    elem_i, elem_j: end nodes of every wire element, shape (n_elem,), chain by chain
    elem_kind: CONTACT / MESSENGER / STITCH / YOKE of every element (CONTACT for both contact wires)
    elem_wire: the chain index (into ``chains``) of every element, shape (n_elem,)
    dropper_upper, dropper_lower: node on the messenger (or stitch) wire and on the contact wire,
        shape (n_droppers,) = (W * droppers of the spans,), contact wire by contact wire (wire-major), each
        span by span (every span the line's droppers, an anchor span with its own layout its own); with
        yokes (droppers of the spans,), the lower node a yoke's middle
    dropper_span, dropper_index: span (0-based) and position index within the span of each dropper
    dropper_on_stitch: whether the dropper hangs from a stitch wire
    dropper_wire: the contact wire (0 or 1) each dropper holds, -1 for a yoke's dropper (it holds both),
        shape (n_droppers,)
    dropper_yoke_clamps: the contact-wire nodes that each dropper's yoke is clamped to, (-1, -1) for a
        dropper on one wire, shape (n_droppers, 2); None: no yokes
    support_x_m: support positions [m], shape (spans + 1,)
    support_contact_node, support_messenger_node: node of contact wire 0 / the messenger at each support
    support_contact_nodes: node of every contact wire at each support, shape (W, spans + 1)
    stagger_sign: +1 / -1 lateral side of the wires at each support
    locator_pin, locator_tip: pin node and contact-wire node of each hinged steady arm (interior
        supports), shape (W * (spans - 1),), wire-major
    stitch_support: support index of each stitch wire (chains[2:2 + len(stitch_support)])
    node_contact_wire: the contact wire (0 or 1) of every contact-wire node and of its locator pin,
        -1 for other nodes, shape (n_nodes,)
    contact_offset_m: lateral offset of each contact wire from the zig-zag [m], shape (W,)
    uplift_nodes, uplift_wire: a line of tension sections only (None otherwise): see :meth:`support_points`
    W = n_contact_wires (1, or 2 with a twin contact wire; a line of tension sections: all its sections').
    """

    node_x_m: np.ndarray
    node_y_m: np.ndarray
    node_kind: np.ndarray
    chains: list
    chain_kind: list
    elem_i: np.ndarray
    elem_j: np.ndarray
    elem_kind: np.ndarray
    dropper_upper: np.ndarray
    dropper_lower: np.ndarray
    dropper_span: np.ndarray
    dropper_index: np.ndarray
    dropper_on_stitch: np.ndarray
    support_x_m: np.ndarray
    support_contact_node: np.ndarray
    support_messenger_node: np.ndarray
    stagger_sign: np.ndarray
    locator_pin: np.ndarray
    locator_tip: np.ndarray
    stitch_support: list
    element_length_m: float
    elem_wire: np.ndarray = None
    dropper_wire: np.ndarray = None
    support_contact_nodes: np.ndarray = None
    node_contact_wire: np.ndarray = None
    contact_offset_m: np.ndarray = None
    uplift_nodes: np.ndarray = None
    uplift_wire: np.ndarray = None
    dropper_yoke_clamps: np.ndarray = None

    @property
    def n_nodes(self) -> int:
        return len(self.node_x_m)

    def support_points(self) -> tuple[np.ndarray, np.ndarray]:
        """Every support of every contact wire, wire after wire: (its contact-wire node, shape (U,);
        the wire, shape (U,)). A line of tension sections (:mod:`warpcat.model.line`) lists them;
        one section has them in ``support_contact_nodes``."""
        if self.uplift_nodes is not None:
            return self.uplift_nodes, self.uplift_wire
        nodes = self.support_contact_nodes
        return nodes.reshape(-1), np.repeat(np.arange(nodes.shape[0]), nodes.shape[1])

    def held_contact_nodes(self, wire: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Where the droppers hold the contact wires: (dropper, its contact-wire node), one pair per wire a
        dropper holds (two for a yoke's dropper), in dropper order, shapes (H,); only those on contact
        wire ``wire`` (from 0) where given."""
        n = len(self.dropper_lower)
        node = np.stack([self.dropper_lower, np.full(n, -1)], axis=1)
        if self.dropper_yoke_clamps is not None:
            yoke = self.dropper_yoke_clamps[:, 0] >= 0
            node[yoke] = self.dropper_yoke_clamps[yoke]
        dropper = np.repeat(np.arange(n)[:, None], 2, axis=1)
        keep = node >= 0
        dropper, node = dropper[keep], node[keep]
        if wire is not None:
            mine = self.node_contact_wire[node] == wire
            dropper, node = dropper[mine], node[mine]
        return dropper, node

    @property
    def contact_chain_index(self) -> list:
        """Index into ``chains`` of every contact wire, in wire order: [0] or [0, len(chains) - 1]."""
        return [i for i, kind in enumerate(self.chain_kind) if kind == CONTACT]

    @property
    def contact_chains(self) -> list:
        """Node indices of every contact wire in order along x, one array per wire, wire 0 first."""
        return [self.chains[i] for i in self.contact_chain_index]

    @property
    def n_contact_wires(self) -> int:
        """Number of contact wires W (1, or 2 with a twin contact wire)."""
        return len(self.contact_chain_index)

    def chain_wire_index(self) -> np.ndarray:
        """For every chain its contact-wire number (0, 1), -1 for the messenger and stitch wires."""
        out = np.full(len(self.chains), -1)
        for w, i in enumerate(self.contact_chain_index):
            out[i] = w
        return out

    @property
    def contact_nodes(self) -> np.ndarray:
        """Contact-wire nodes in order along the line, shape (n_contact,)."""
        return self.chains[0]

    def topology_key(self) -> tuple:
        """Hashable description of the topology: variants with equal keys can share a batch."""
        return (self.n_nodes, len(self.elem_i), len(self.dropper_upper), len(self.locator_pin),
                tuple(len(c) for c in self.chains))


def _subdivide(breaks: np.ndarray, h: float) -> np.ndarray:
    """Points that divide every interval of the sorted ``breaks`` into equal parts of length <= h [m]."""
    pts = [breaks[0]]
    for a, b in zip(breaks[:-1], breaks[1:]):
        n = max(1, int(math.ceil((b - a) / h - 1e-9)))
        pts.extend(a + (b - a) * np.arange(1, n + 1) / n)
    return np.asarray(pts)


def _unique_sorted(values, tol: float = 1e-6) -> np.ndarray:
    v = np.sort(np.asarray(values, dtype=float))
    keep = np.concatenate([[True], np.diff(v) > tol])
    return v[keep]


def _zigzag_y(x: np.ndarray, cat: CatenarySpec) -> np.ndarray:
    """Plan offset of contact and messenger wire [m]: linear between +-stagger at alternate supports
    (the first on the side ``stagger_first_sign``), plus a tension section's lateral offset profile
    (:mod:`warpcat.spec.sections`)."""
    support_x = np.asarray(cat.support_x_m)
    sign = np.where(np.arange(len(support_x)) % 2 == 0, 1.0, -1.0)
    if cat.stagger_first_sign < 0:
        sign = -sign
    y = np.interp(x, support_x, cat.stagger_m * sign)
    if cat.offset_points_m:
        y = y + offset_at(cat, x)
    return y


def dropper_layout(cat: CatenarySpec):
    """Dropper positions along the line and whether each hangs from a stitch wire.

    Returns (x [m], span index, index within span, on_stitch, stitch support index or -1).
    """
    sx = np.asarray(cat.support_x_m)
    half = cat.stitch_wire.length_m / 2.0 if cat.type == "stitched" and cat.stitch_wire else 0.0
    xs, spans, idx, on_stitch, stitch_of = [], [], [], [], []
    for s in range(cat.spans):
        own = cat.own_droppers[s] if cat.own_droppers else None  # an anchor span's own layout
        stretch = cat.dropper_scale[s] if cat.dropper_scale else None  # an anchor span of its own length
        for k, p in enumerate(own.positions_m if own is not None else cat.droppers.positions_m):
            if stretch is not None and own is None:
                p = p * stretch
            x = sx[s] + p
            st = -1
            if half > 0.0:
                if p < half and s > 0:
                    st = s  # near the span's left support (interior)
                elif cat.span_lengths_m[s] - p < half and s + 1 < cat.spans:
                    st = s + 1
            xs.append(x)
            spans.append(s)
            idx.append(k)
            on_stitch.append(st >= 0)
            stitch_of.append(st)
    return (np.asarray(xs), np.asarray(spans), np.asarray(idx), np.asarray(on_stitch, bool),
            np.asarray(stitch_of))


def build_mesh(cat: CatenarySpec, element_length_m: float = 0.25) -> Mesh:
    """Build the mesh of ``cat`` with wire elements of about ``element_length_m`` [m]."""
    h = float(element_length_m)
    sx = np.asarray(cat.support_x_m)
    dx, dspan, didx, don_stitch, dstitch = dropper_layout(cat)
    stitched = cat.type == "stitched" and cat.stitch_wire is not None
    half = cat.stitch_wire.length_m / 2.0 if stitched else 0.0
    stitch_supports = list(range(1, cat.spans)) if stitched else []

    # --- plan positions of each wire's nodes
    cw_x = _subdivide(_unique_sorted(np.concatenate([sx, dx])), h)
    mw_breaks = [sx, dx[~don_stitch]]
    for s in stitch_supports:
        mw_breaks.append([sx[s] - half, sx[s] + half])
    mw_x = _subdivide(_unique_sorted(np.concatenate(mw_breaks)), h)

    node_x = [cw_x, mw_x]
    node_kind = [np.full(len(cw_x), CONTACT), np.full(len(mw_x), MESSENGER)]
    n_cw, n_mw = len(cw_x), len(mw_x)
    cw_nodes = np.arange(n_cw)
    mw_nodes = n_cw + np.arange(n_mw)
    chains = [cw_nodes, mw_nodes]
    chain_kind = [CONTACT, MESSENGER]

    def find(xs: np.ndarray, x: float, base: int) -> int:
        i = int(np.argmin(np.abs(xs - x)))
        assert abs(xs[i] - x) < 1e-6, (x, xs[i])
        return base + i

    next_node = n_cw + n_mw
    stitch_interior = {}
    for s in stitch_supports:
        inner = [sx[s]] + list(dx[dstitch == s])
        breaks = _unique_sorted(np.concatenate([[sx[s] - half, sx[s] + half], inner]))
        pts = _subdivide(breaks, h)[1:-1]
        ids = next_node + np.arange(len(pts))
        next_node += len(pts)
        left = find(mw_x, sx[s] - half, n_cw)
        right = find(mw_x, sx[s] + half, n_cw)
        chains.append(np.concatenate([[left], ids, [right]]))
        chain_kind.append(STITCH)
        node_x.append(pts)
        node_kind.append(np.full(len(pts), STITCH))
        stitch_interior[s] = (pts, ids)
    node_x = np.concatenate(node_x)
    node_kind = np.concatenate(node_kind)

    # plan offsets: zig-zag for contact and messenger; stitch straight between its clamps
    node_y = _zigzag_y(node_x, cat)
    for c, kind in zip(chains, chain_kind):
        if kind == STITCH:
            ya, yb = node_y[c[0]], node_y[c[-1]]
            xa, xb = node_x[c[0]], node_x[c[-1]]
            node_y[c[1:-1]] = ya + (yb - ya) * (node_x[c[1:-1]] - xa) / (xb - xa)

    # --- wire elements along every chain
    ei, ej, ek = [], [], []
    for c, kind in zip(chains, chain_kind):
        ei.append(c[:-1])
        ej.append(c[1:])
        ek.append(np.full(len(c) - 1, kind))
    elem_i, elem_j, elem_kind = (np.concatenate(a) for a in (ei, ej, ek))

    # --- droppers
    lower = np.array([find(cw_x, x, 0) for x in dx], dtype=int)
    upper = []
    for x, st in zip(dx, dstitch):
        if st >= 0:
            pts, ids = stitch_interior[st]
            upper.append(int(ids[int(np.argmin(np.abs(pts - x)))]))
        else:
            upper.append(find(mw_x, x, n_cw))
    upper = np.asarray(upper, dtype=int)

    # --- supports and steady arms
    sup_cw = np.array([find(cw_x, x, 0) for x in sx], dtype=int)
    sup_mw = np.array([find(mw_x, x, n_cw) for x in sx], dtype=int)
    stagger_sign = np.where(np.arange(len(sx)) % 2 == 0, 1.0, -1.0) * cat.stagger_first_sign
    offsets = np.asarray(cat.contact_wire_offsets_m, float)
    if len(offsets) > 1:
        node_y[cw_nodes] += offsets[0]
    node_cw = np.where(node_kind == CONTACT, 0, -1)
    pins, tips = [], []

    def add_pins(sup):
        nonlocal node_x, node_y, node_kind, node_cw
        if cat.supports.steady_arm == "hinged":
            for s in range(1, cat.spans):
                pins.append(len(node_x))
                tips.append(sup[s])
                node_x = np.append(node_x, sx[s])  # the pin's position is set by the statics
                node_y = np.append(node_y, node_y[sup[s]])
                node_kind = np.append(node_kind, PIN)
                node_cw = np.append(node_cw, node_cw[sup[s]])

    add_pins(sup_cw)
    sup_all = [sup_cw]
    elem_wire = np.repeat(np.arange(len(chains)), [len(c) - 1 for c in chains])
    dropper_wire = np.zeros(len(lower), dtype=int)
    # --- twin contact wire: the first wire's nodes at the same x, after every other node
    for w in range(1, len(offsets)):
        base = len(node_x)
        tw_nodes = base + np.arange(n_cw)
        chains.append(tw_nodes)
        chain_kind.append(CONTACT)
        node_x = np.concatenate([node_x, cw_x])
        node_y = np.concatenate([node_y, _zigzag_y(cw_x, cat) + offsets[w]])
        node_kind = np.concatenate([node_kind, np.full(n_cw, CONTACT)])
        node_cw = np.concatenate([node_cw, np.full(n_cw, w)])
        elem_i = np.concatenate([elem_i, tw_nodes[:-1]])
        elem_j = np.concatenate([elem_j, tw_nodes[1:]])
        elem_kind = np.concatenate([elem_kind, np.full(n_cw - 1, CONTACT)])
        elem_wire = np.concatenate([elem_wire, np.full(n_cw - 1, len(chains) - 1)])
        n_d = len(dx)
        upper = np.concatenate([upper, upper[:n_d]])
        lower = np.concatenate([lower, base + lower[:n_d]])
        dspan, didx = np.concatenate([dspan, dspan[:n_d]]), np.concatenate([didx, didx[:n_d]])
        don_stitch = np.concatenate([don_stitch, don_stitch[:n_d]])
        dropper_wire = np.concatenate([dropper_wire, np.full(n_d, w)])
        sup_all.append(base + sup_cw)
        add_pins(sup_all[-1])
    yoke_clamps = None
    if cat.twin_contact_wire is not None and cat.twin_contact_wire.yoke:
        # one dropper per position (wire 0's), to a yoke's middle node between the two wires' nodes
        n_d = len(dx)
        clamps = np.stack([lower[:n_d], lower[n_d:2 * n_d]], axis=1)
        mid = len(node_x) + np.arange(n_d)
        node_x = np.concatenate([node_x, dx])
        node_y = np.concatenate([node_y, 0.5 * (node_y[clamps[:, 0]] + node_y[clamps[:, 1]])])
        node_kind = np.concatenate([node_kind, np.full(n_d, YOKE)])
        node_cw = np.concatenate([node_cw, np.full(n_d, -1)])
        for d in range(n_d):
            chains.append(np.array([clamps[d, 0], mid[d], clamps[d, 1]]))
            chain_kind.append(YOKE)
        elem_i = np.concatenate([elem_i, np.stack([clamps[:, 0], mid], axis=1).reshape(-1)])
        elem_j = np.concatenate([elem_j, np.stack([mid, clamps[:, 1]], axis=1).reshape(-1)])
        elem_kind = np.concatenate([elem_kind, np.full(2 * n_d, YOKE)])
        elem_wire = np.concatenate([elem_wire, np.repeat(len(chains) - n_d + np.arange(n_d), 2)])
        upper, lower = upper[:n_d], mid
        dspan, didx, don_stitch = dspan[:n_d], didx[:n_d], don_stitch[:n_d]
        dropper_wire = np.full(n_d, -1)
        yoke_clamps = clamps

    return Mesh(
        node_x_m=node_x, node_y_m=node_y, node_kind=node_kind, chains=chains, chain_kind=chain_kind,
        elem_i=elem_i, elem_j=elem_j, elem_kind=elem_kind,
        dropper_upper=upper, dropper_lower=lower, dropper_span=dspan, dropper_index=didx,
        dropper_on_stitch=don_stitch, support_x_m=sx, support_contact_node=sup_cw,
        support_messenger_node=sup_mw, stagger_sign=stagger_sign,
        locator_pin=np.asarray(pins, dtype=int), locator_tip=np.asarray(tips, dtype=int),
        stitch_support=stitch_supports, element_length_m=h,
        elem_wire=elem_wire, dropper_wire=dropper_wire, support_contact_nodes=np.stack(sup_all),
        node_contact_wire=node_cw, contact_offset_m=offsets, dropper_yoke_clamps=yoke_clamps,
    )
