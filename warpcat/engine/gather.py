"""The gather layout's stepper (:mod:`warpcat.kernels.gather`): one thread per (variant, node).

Its arrays: the incidence lists of the elements on the nodes (:class:`GatherTopology`) and a
second state buffer with the per-step contacts (:class:`GatherState`). Two steps, there and back
between the buffers, are captured once as a CUDA graph and replayed.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

import numpy as np
import warp as wp

from warpcat.engine.bind import kernel_arguments
from warpcat.engine.stepper import Stepper
from warpcat.kernels.gather import make_gather_kernels


def incidence(n_nodes: int, columns: list[np.ndarray]):
    """CSR incidence of elements on nodes: for element e and column c, node columns[c][e].

    Returns (ptr (n+1,), element (m,), column (m,)) with every node's entries in ascending element
    order (the order in which the variant loop adds them)."""
    elems = np.concatenate([np.arange(len(c)) for c in columns]) if columns else np.zeros(0, int)
    cols = np.concatenate([np.full(len(c), k) for k, c in enumerate(columns)]) if columns else np.zeros(0, int)
    nodes = np.concatenate(columns) if columns else np.zeros(0, int)
    order = np.lexsort((cols, elems, nodes))
    ptr = np.zeros(n_nodes + 1, np.int32)
    np.add.at(ptr, nodes + 1, 1)
    return np.cumsum(ptr).astype(np.int32), elems[order].astype(np.int32), cols[order].astype(np.int32)


@dataclass
class GatherTopology:
    """Incidence lists of the elements on the nodes (int32), every node's entries in ascending
    element order."""

    node_bar_ptr: Any   #: node n's bar entries are node_bar[ptr[n]:ptr[n + 1]], (n + 1,)
    node_bar: Any       #: the bar of each entry, (2 B,)
    node_bar_end: Any   #: which end of the bar the node is (0: its first node i), (2 B,)
    node_bend_ptr: Any  #: node n's triplet entries, (n + 1,)
    node_bend: Any      #: the triplet of each entry, (3 Q,)
    node_bend_col: Any  #: the node's column (0, 1, 2) in the triplet, (3 Q,)
    node_spring: Any    #: the node's support spring, -1 for none, (n,)
    node_support: Any   #: the support whose uplift the node records, -1 for none, (n,)


def gather_topology(topo, n_nodes: int) -> dict:
    """The fields of :class:`GatherTopology` (numpy) of a :class:`warpcat.model.arrays.Topology`."""
    bar_ptr, bar_e, bar_c = incidence(n_nodes, [topo.bar_i, topo.bar_j])
    bend_ptr, bend_e, bend_c = incidence(n_nodes, [topo.bend_i, topo.bend_j, topo.bend_k])
    node_spring = np.full(n_nodes, -1, np.int32)
    if len(np.unique(topo.spring_node)) != len(topo.spring_node):
        raise ValueError("the gather layout allows at most one support spring per node")
    node_spring[topo.spring_node] = np.arange(len(topo.spring_node), dtype=np.int32)
    node_support = np.full(n_nodes, -1, np.int32)
    node_support[topo.support_node] = np.arange(len(topo.support_node), dtype=np.int32)
    return dict(node_bar_ptr=bar_ptr, node_bar=bar_e, node_bar_end=bar_c, node_bend_ptr=bend_ptr,
                node_bend=bend_e, node_bend_col=bend_c, node_spring=node_spring, node_support=node_support)


@dataclass
class GatherState:
    """The gather layout's own state: the second buffer and what the pantograph kernel passes to
    the node kernel."""

    u2: Any        #: the other buffer of u [m], (V, n) vec3
    vel2: Any      #: the other buffer of vel [m/s], (V, n) vec3
    step_ctr: Any  #: steps done by each variant, (V,) int
    active: Any    #: 1 while the variant steps this launch, (V,) int
    c_na: Any      #: first contact-wire node under each head on each contact wire (p * W + w), -1 off it, (V, P W) int
    c_nb: Any      #: second node, (V, P W) int
    c_fa: Any      #: the contact force on the first node [N], (V, P W)
    c_fb: Any      #: the contact force on the second node [N], (V, P W)


class GatherStepper(Stepper):
    """The gather layout: GPUs, for float64 and for lines too large for the block layout."""

    name = "gather"

    @classmethod
    def unfit(cls, systems, device, options) -> Optional[str]:
        springs = systems[0].topology.spring_node
        if len(np.unique(springs)) != len(springs):
            return "a line with at most one support spring per node"
        return None

    def __init__(self, batch, options):
        super().__init__(batch, options)
        self.k_panto, self.k_node = make_gather_kernels(batch.precision)
        dev = batch.device
        V, n = len(batch.systems), batch.n_nodes
        PW = batch.n_panto * batch.n_wire  # the contacts: every head with every contact wire
        self.gtopo = GatherTopology(**{k: wp.array(a, dtype=int, device=dev)
                                       for k, a in gather_topology(batch.systems[0].topology, n).items()})
        zeros = lambda shape, dtype=None: wp.zeros(shape, dtype=dtype or batch.scalar, device=dev)
        self.gstate = GatherState(u2=zeros((V, n), batch.vec3), vel2=zeros((V, n), batch.vec3),
                                  step_ctr=zeros(V, int), active=zeros(V, int), c_na=zeros((V, PW), int),
                                  c_nb=zeros((V, PW), int), c_fa=zeros((V, PW)), c_fb=zeros((V, PW)))
        # the launches of a step from one buffer into the other, bound once: there and back (the
        # kernels count the steps themselves)
        self._pairs = [self._bound(self.launch_table(back=False)), self._bound(self.launch_table(back=True))]
        self._graph = None
        self._steps_done = 0

    def kernels(self) -> list:
        return [self.k_panto, self.k_node]

    def own_containers(self) -> tuple:
        return self.gtopo, self.gstate

    def launch_table(self, step0: int = 0, n_steps: int = 0, v0: int = 0, back: bool = False) -> dict:
        """The table of a step from the batch's state into the second buffer (``back``: the other
        way): u_in, vel_in are read, u_out, vel_out written (the state's u, vel are not bound)."""
        s, g = self.batch.state, self.gstate
        table = {k: v for k, v in super().launch_table(step0, n_steps, v0).items() if k not in ("u", "vel")}
        ends = [(s.u, s.vel), (g.u2, g.vel2)]
        (u_in, vel_in), (u_out, vel_out) = ends[::-1] if back else ends
        table.update(u_in=u_in, vel_in=vel_in, u_out=u_out, vel_out=vel_out)
        return table

    def _bound(self, table: dict) -> tuple:
        return kernel_arguments(self.k_panto, table), kernel_arguments(self.k_node, table)

    def _step(self, inputs: tuple) -> None:
        V, dev = len(self.batch.systems), self.batch.device
        wp.launch(self.k_panto, dim=V, device=dev, inputs=inputs[0])
        wp.launch(self.k_node, dim=(V, self.batch.n_nodes), device=dev, inputs=inputs[1])

    def _pair(self) -> None:
        """Two steps, there and back between the state buffers (a CUDA graph on GPUs)."""
        pair = lambda: (self._step(self._pairs[0]), self._step(self._pairs[1]))
        if wp.get_device(self.batch.device).is_cpu:
            pair()
            return
        if self._graph is None:
            self.load()
            with wp.ScopedCapture(device=self.batch.device) as capture:
                pair()
            self._graph = capture.graph
        wp.capture_launch(self._graph)

    def advance(self, step0: int, n_steps: int, v0: int = 0, count: Optional[int] = None) -> None:
        """All variants (v0, count are not used: the layout runs on a GPU), in pairs of steps: an odd
        ``n_steps`` runs one step more (a finished variant does not move)."""
        if step0 != self._steps_done:
            raise ValueError(f"the gather layout advances in sequence: at step {self._steps_done}, asked {step0}")
        for _ in range((n_steps + 1) // 2):
            self._pair()
        self._steps_done += 2 * ((n_steps + 1) // 2)
