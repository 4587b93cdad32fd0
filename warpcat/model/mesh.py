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
  support; a spring steady arm is a vertical spring on that node.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from warpcat.spec.case import CatenarySpec

CONTACT, MESSENGER, STITCH, PIN = 0, 1, 2, 3
WIRE_NAMES = ("contact_wire", "messenger_wire", "stitch_wire")


@dataclass
class Mesh:
    """Topology and plan geometry of one catenary.

    node_x_m, node_y_m: plan position of every node [m], shape (n_nodes,)
    node_kind: CONTACT, MESSENGER, STITCH or PIN per node, shape (n_nodes,)
    chains: node indices of every wire in order along x: [contact, messenger, stitch...]
    chain_kind: CONTACT / MESSENGER / STITCH of every chain
    elem_i, elem_j: end nodes of every wire element, shape (n_elem,)
    elem_kind: CONTACT / MESSENGER / STITCH of every element
    dropper_upper, dropper_lower: node on the messenger (or stitch) wire and on the contact wire,
        shape (n_droppers,), ordered span by span
    dropper_span, dropper_index: span (0-based) and position index within the span of each dropper
    dropper_on_stitch: whether the dropper hangs from a stitch wire
    support_x_m: support positions [m], shape (spans + 1,)
    support_contact_node, support_messenger_node: node of each wire at each support
    stagger_sign: +1 / -1 lateral side of the wires at each support
    locator_pin, locator_tip: pin node and contact-wire node of each hinged steady arm (interior supports)
    stitch_support: support index of each stitch wire (chains[2:])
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

    @property
    def n_nodes(self) -> int:
        return len(self.node_x_m)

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


def _zigzag_y(x: np.ndarray, support_x: np.ndarray, stagger: float) -> np.ndarray:
    """Plan offset of contact and messenger wire: linear between +-stagger at alternate supports [m]."""
    sign = np.where(np.arange(len(support_x)) % 2 == 0, 1.0, -1.0)
    return np.interp(x, support_x, stagger * sign)


def dropper_layout(cat: CatenarySpec):
    """Dropper positions along the line and whether each hangs from a stitch wire.

    Returns (x [m], span index, index within span, on_stitch, stitch support index or -1).
    """
    sx = np.asarray(cat.support_x_m)
    half = cat.stitch_wire.length_m / 2.0 if cat.type == "stitched" and cat.stitch_wire else 0.0
    xs, spans, idx, on_stitch, stitch_of = [], [], [], [], []
    for s in range(cat.spans):
        for k, p in enumerate(cat.droppers.positions_m):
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
    node_y = _zigzag_y(node_x, sx, cat.stagger_m)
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
    stagger_sign = np.where(np.arange(len(sx)) % 2 == 0, 1.0, -1.0)
    pins, tips = [], []
    if cat.supports.steady_arm == "hinged":
        for s in range(1, cat.spans):
            pins.append(len(node_x))
            tips.append(sup_cw[s])
            node_x = np.append(node_x, sx[s])  # the pin's position is set by the statics
            node_y = np.append(node_y, node_y[sup_cw[s]])
            node_kind = np.append(node_kind, PIN)

    return Mesh(
        node_x_m=node_x, node_y_m=node_y, node_kind=node_kind, chains=chains, chain_kind=chain_kind,
        elem_i=elem_i, elem_j=elem_j, elem_kind=elem_kind,
        dropper_upper=upper, dropper_lower=lower, dropper_span=dspan, dropper_index=didx,
        dropper_on_stitch=don_stitch, support_x_m=sx, support_contact_node=sup_cw,
        support_messenger_node=sup_mw, stagger_sign=stagger_sign,
        locator_pin=np.asarray(pins, dtype=int), locator_tip=np.asarray(tips, dtype=int),
        stitch_support=stitch_supports, element_length_m=h,
    )
