"""Run batches of variants on a Warp device and collect the recorded channels.

``simulate(cases, speed_kmh, device)``: statics of every variant, grouping by topology, one
batch per topology advanced by :func:`warpcat.kernels.physics.make_kernels` in chunks of steps,
and a :class:`warpcat.result.Result`.
"""
from __future__ import annotations

import hashlib
import math
import os
import time
from concurrent.futures import ThreadPoolExecutor
from typing import Callable, Iterable, Optional, Sequence, Union

import numpy as np
import warp as wp

from warpcat.errors import InputError
from warpcat.kernels.physics import make_kernels
from warpcat.model.system import System, build_system
from warpcat.result import Result
from warpcat.spec.case import Case

_SHARED = ("alpha", "beta", "speed", "spacing", "kc", "head_z0", "line_x0", "line_x1", "p_vreg", "p_uplift", "dt")
# the line's arrays: stored once per distinct line of a batch (the variants of a speed or pantograph
# sweep share one), so that the kernels read them from cache, not once per variant
_LINE = ("bar_dX", "bar_L", "bar_T0", "bar_k", "bar_ct", "bar_ca", "bend_abc", "bend_EIw", "spring_k",
         "spring_c", "inv_mass", "mass", "f_static")
_PER_ITEM = _LINE + ("cw_x", "cw_z", "p_mass", "p_k", "p_c", "p_mu")


def cpu_threads() -> int:
    """CPU threads for a batch: $WARPCAT_CPU_THREADS, else the cores this process may use."""
    env = os.environ.get("WARPCAT_CPU_THREADS")
    if env:
        try:
            n = int(env)
        except ValueError:
            n = 0
        if n < 1:
            raise InputError("<environment>", "WARPCAT_CPU_THREADS", env, "an integer >= 1")
        return n
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


CACHE_LINE_BYTES = 64


def own_cache_lines(shape: tuple, dtype, device: str):
    """Zeros of ``shape`` whose last axis is padded to whole cache lines (a strided view).

    The small per-variant state written every step (the pantographs' stages and sums, the
    droppers' slack flags) would otherwise put two variants in one cache line; CPU threads
    advancing neighbouring variants then invalidate each other's line every step (false sharing:
    2 threads ran 1.4-1.7x one thread instead of 2x)."""
    item = wp.types.type_size_in_bytes(dtype)
    per_line = CACHE_LINE_BYTES // math.gcd(CACHE_LINE_BYTES, item)  # elements in whole cache lines
    padded = tuple(shape[:-1]) + (-(-max(shape[-1], 1) // per_line) * per_line,)
    full = wp.zeros(padded, dtype=dtype, device=device)
    index = tuple(slice(None) for _ in shape[:-1]) + (slice(0, shape[-1]),)
    return full[index]


def block_dim() -> int:
    """Threads per block of the block layout: $WARPCAT_BLOCK_DIM, else :data:`BLOCK_DIM`."""
    env = os.environ.get("WARPCAT_BLOCK_DIM")
    if not env:
        return BLOCK_DIM
    n = int(env) if env.isdigit() else 0
    if n < 32 or n > 1024 or n % 32:
        raise InputError("<environment>", "WARPCAT_BLOCK_DIM", env, "a multiple of 32 from 32 to 1024")
    return n


def block_fast_math(device) -> bool:
    """CUDA fast math in the block kernels on ``device``: $WARPCAT_BLOCK_FAST_MATH (1 or 0), else
    :data:`BLOCK_FAST_MATH`; never on the CPU, whose block kernels stay bit-identical to the other
    layouts."""
    if wp.get_device(device).is_cpu:
        return False
    env = os.environ.get("WARPCAT_BLOCK_FAST_MATH")
    if not env:
        return BLOCK_FAST_MATH
    if env not in ("0", "1"):
        raise InputError("<environment>", "WARPCAT_BLOCK_FAST_MATH", env, "1 (on) or 0 (off)")
    return env == "1"


def _init_warp():
    # no start-up banner or module-load lines on stdout (Warp >= 1.19: log_level; older: quiet)
    if hasattr(wp, "LOG_WARNING"):
        wp.config.log_level = wp.LOG_WARNING
    else:
        wp.config.quiet = True
    wp.init()


def default_layout(systems: Sequence[System], device: str) -> str:
    """The layout a batch runs with unless asked: on the CPU the chain layout (SIMD along the
    wires) where the mesh has its structure, else the variant loop; on a GPU the block layout
    (one thread block per variant; element-once scheme: 3.6x the node layout on an H100,
    docs/performance.md) for float32 lines whose state fits a block's shared memory, else the node
    layout."""
    s0 = systems[0]
    if not wp.get_device(device).is_cpu:
        from warpcat.kernels.block import block_fits, block_slots

        n = s0.statics.mesh.n_nodes
        precision = s0.case.scenario.precision
        if precision != "float32":  # the block layout's GPU speed and agreement are measured in float32
            return "gather"
        try:
            _, slot = block_slots(s0.topo, n)
        except ValueError:  # a node that is the first node of two droppers
            return "gather"
        scheme = block_scheme(s0.topo, n, slot)
        if not block_fits(n, s0.case.scenario.pantographs, precision, device, _block_items(s0.topo), scheme):
            return "gather"
        return "block"
    chains = getattr(s0.statics.mesh, "chains", None)  # None: a hand-made system (verification)
    if chains is None:
        return "variant"
    from warpcat.kernels.chain import ChainLayoutError, DEFAULT_WIDTH, chain_topology

    try:
        chain_topology(s0.topo, chains, s0.statics.mesh.n_nodes, DEFAULT_WIDTH[s0.case.scenario.precision])
    except ChainLayoutError:
        return "variant"
    return "chain"


def _line_key(system: System) -> bytes:
    """A digest of a system's line arrays (:data:`_LINE`): equal for variants of the same line."""
    h = hashlib.sha256()
    for k in _LINE:
        a = np.ascontiguousarray(system.arrays[k], dtype=float)
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.digest()


def _check_device(device: str) -> str:
    """The Warp device name, or an InputError naming the allowed devices."""
    try:
        return str(wp.get_device(device))
    except Exception:
        allowed = ["cpu"] + [f"cuda:{i}" for i in range(wp.get_cuda_device_count())]
        raise InputError("<command line>", "device", device, f"one of {', '.join(allowed)}") from None


def _as_cases(cases_or_case, speed_kmh) -> list[Case]:
    cases = [cases_or_case] if isinstance(cases_or_case, Case) else list(cases_or_case)
    if not cases:
        raise InputError("<api>", "cases", cases, "at least one case")
    if speed_kmh is None:
        return cases
    speeds = np.broadcast_to(np.asarray(speed_kmh, float), (len(cases),))
    out = []
    for c, v in zip(cases, speeds):
        out.append(c.with_overrides({"scenario.speed_kmh": float(v)}) if v != c.scenario.speed_kmh else c)
    return out


class Batch:
    """Device arrays of a batch of systems of equal topology, and its advance loop.

    layout: the kernels, see :data:`LAYOUTS` (default: :func:`default_layout`).
    share_lines: store the line arrays once per distinct line (default); False keeps one copy
    per variant (for benchmarks of batches whose lines all differ)."""

    def __init__(self, systems: Sequence[System], device: str, layout: Optional[str] = None,
                 share_lines: bool = True):
        self.systems = list(systems)
        self.device = device
        self.layout = layout or default_layout(self.systems, device)
        if self.layout not in LAYOUTS:
            raise InputError("<api>", "layout", self.layout, f"one of {', '.join(LAYOUTS)}")
        s0 = self.systems[0]
        precision = s0.case.scenario.precision
        self.kernel, self.scalar, self.vec3 = make_kernels(precision)
        self.np_float = np.float32 if precision == "float32" else np.float64
        V = len(self.systems)
        # one time step for the batch: the smallest of its variants
        self.steps_per_sample = max(s.steps_per_sample for s in self.systems)
        self.sample_dt = 1.0 / s0.case.scenario.sample_rate_hz
        self.dt = self.sample_dt / self.steps_per_sample
        self.n_samples = max(s.n_steps // s.steps_per_sample for s in self.systems)
        self.n_steps = self.n_samples * self.steps_per_sample
        self.n_panto = s0.case.scenario.pantographs
        self.n_stage = s0.case.pantograph.stages
        n = s0.statics.mesh.n_nodes
        f = self.np_float

        def arr(a, dtype):
            return wp.array(np.ascontiguousarray(a), dtype=dtype, device=device)

        def stack(name):
            return np.stack([np.asarray(s.arrays[name], float) for s in self.systems])

        self.topo = {k: arr(v, int) for k, v in s0.topo.items() if k != "bar_kind"}
        self.model = {}
        # the distinct lines of the batch, and each variant's line
        # (share_lines=False: one copy per variant, as a batch of all-different lines would have)
        # (systems built from one cached line share its array objects: hashed once per such group)
        keys: dict = {}
        by_id: dict = {}
        ident = lambda s: tuple(id(s.arrays[k]) for k in _LINE)
        if share_lines:
            for s in self.systems:
                if ident(s) not in by_id:
                    by_id[ident(s)] = _line_key(s)
        line_of = np.array([keys.setdefault(by_id[ident(s)] if share_lines else i, len(keys))
                            for i, s in enumerate(self.systems)], np.int32)
        first = [int(np.argmax(line_of == k)) for k in range(len(keys))]
        self.n_lines = len(keys)
        for name in _PER_ITEM:
            if name in _LINE:
                a = np.stack([np.asarray(self.systems[i].arrays[name], float) for i in first]).astype(f)
            else:
                a = stack(name).astype(f)
            dtype = self.vec3 if a.ndim == 3 and a.shape[-1] == 3 else self.scalar
            self.model[name] = arr(a, dtype)
        for name in _SHARED:
            vals = [self.dt] * V if name == "dt" else [s.arrays[name] for s in self.systems]
            self.model[name] = arr(np.asarray(vals, f), self.scalar)
        self.model["line_of"] = arr(line_of, int)
        # each variant's own end [steps]: a batch runs as long as its slowest variant, the others stop
        # at theirs, so that a variant's results do not depend on its batch
        self.own_samples = np.array([s.n_steps // s.steps_per_sample for s in self.systems])
        self.model["end_step"] = arr(self.own_samples * self.steps_per_sample, int)
        P, S, N = self.n_panto, self.n_stage, len(s0.topo["support_node"])
        nd = len(s0.topo["dropper_bar"])
        zeros = lambda shape, dtype=None: wp.zeros(shape, dtype=dtype or self.scalar, device=device)
        rows = lambda shape, dtype=None: own_cache_lines(shape, dtype or self.scalar, device)
        self.state = dict(
            u=zeros((V, n), self.vec3), vel=zeros((V, n), self.vec3), force=zeros((V, n), self.vec3),
            py=rows((V, P, S)), pv=rows((V, P, S)), p_elem=rows((V, P), int),
            acc_f=rows((V, P)), acc_loss=rows((V, P)), slack_prev=rows((V, nd), int),
            status=zeros(V, int), fail_step=zeros(V, int),
            fail_node=wp.full(V, 2 ** 31 - 1, dtype=int, device=device),
        )
        ns = self.n_samples
        self.records = dict(
            rec_force=zeros((V, P, ns)), rec_loss=zeros((V, P, ns)), rec_head_z=zeros((V, P, ns)),
            rec_stage=zeros((V, P, S, ns)), rec_uplift=zeros((V, N, ns)), rec_slack=zeros((V, ns), int),
            slack_time=rows((V, nd)), slack_events=rows((V, nd), int),
        )
        if self.layout == "gather":
            self._init_gather(n)
        elif self.layout == "block":
            self._init_block(n)
        elif self.layout == "chain":
            self._init_chain()

    def _init_chain(self):
        """The chain layout (warpcat.kernels.chain): the wires W nodes at a time (SIMD), CPU only."""
        from warpcat.kernels.chain import ChainLayoutError, ChainStepper

        if not wp.get_device(self.device).is_cpu:
            raise InputError("<api>", "layout", "chain", f'a CPU device, not {self.device} (GPUs: "gather" or "block")')
        try:
            self.chain = ChainStepper(self)
        except ChainLayoutError as e:
            raise InputError("<api>", "layout", "chain", f'a mesh of wire chains ({e}); use layout "variant"') from None

    def load_kernels(self):
        """Compile (or load from Warp's kernel cache) this layout's kernels for the device."""
        kernels = {"variant": lambda: [self.kernel], "gather": lambda: [self.k_panto, self.k_node],
                   "block": lambda: [self.k_block], "chain": lambda: [self.chain.k.advance]}[self.layout]()
        for k in kernels:
            wp.load_module(k.module, device=self.device)

    def _init_gather(self, n_nodes: int):
        """Arrays of the node layout (warpcat.kernels.gather): incidence lists, second state buffer."""
        from warpcat.kernels.gather import gather_topology, make_gather_kernels

        V, P = len(self.systems), self.n_panto
        self.k_panto, self.k_node = make_gather_kernels(self.systems[0].case.scenario.precision)
        topo = gather_topology(self.systems[0].topo, n_nodes)
        self.gtopo = {k: wp.array(v, dtype=int, device=self.device) for k, v in topo.items()}
        zeros = lambda shape, dtype=None: wp.zeros(shape, dtype=dtype or self.scalar, device=self.device)
        self.gstate = dict(u2=zeros((V, n_nodes), self.vec3), vel2=zeros((V, n_nodes), self.vec3),
                           step_ctr=zeros(V, int), active=zeros(V, int), c_na=zeros((V, P), int),
                           c_nb=zeros((V, P), int), c_xi=zeros((V, P)), c_f=zeros((V, P)))
        self._graph = None
        self._steps_done = 0

    def _init_block(self, n_nodes: int):
        """The block layout (warpcat.kernels.block, scheme :data:`BLOCK_SCHEME`): node slots, packed
        constants, the kernel for this line size."""
        from warpcat.kernels.block import (VEC8, block_constants, block_fits, block_shared_bytes, block_slots,
                                           make_block_kernel)
        from warpcat.kernels.block_element import element_records, make_element_kernel

        precision = self.systems[0].case.scenario.precision
        topo0 = self.systems[0].topo
        items = _block_items(topo0)
        try:
            topo, slot = block_slots(topo0, n_nodes)
        except ValueError as e:
            raise InputError("<api>", "layout", "block",
                             f'a line the block layout can hold ({e}); use layout "gather"') from None
        self.block_scheme = block_scheme(topo0, n_nodes, slot)
        if not block_fits(n_nodes, self.n_panto, precision, self.device, items, self.block_scheme):
            need = block_shared_bytes(n_nodes, self.n_panto, precision, items, self.block_scheme)
            have = getattr(wp.get_device(self.device), "max_shared_memory_per_block", 0)
            raise InputError("<api>", "layout", "block",
                             f"a line whose state fits one block's shared memory ({need} B needed for "
                             f"{n_nodes} nodes in {precision}, {have} B on {self.device}); use layout \"gather\"")
        self.block_dim = block_dim()
        fast_math = block_fast_math(self.device)
        model = {k: self.model[k].numpy() for k in ("bar_dX", "bar_L", "bar_T0", "bar_k", "bar_ct", "bar_ca",
                                                      "bend_abc", "bend_EIw", "f_static", "mass", "inv_mass")}
        vec4 = wp.types.vector(4, self.scalar)
        if self.block_scheme == "element":
            self.k_block = make_element_kernel(n_nodes, items[0], len(topo0["dropper_bar"]), self.n_panto,
                                               self.n_stage, precision, self.block_dim, fast_math,
                                               BLOCK_PREFETCH)
            ints = {}
            packed = element_records(topo0, topo, slot, model)
            types = {"ns_int": wp.vec4i, "bar_r": VEC8[precision], "bend_r": vec4, "node_r": vec4, "ns_w": vec4}
            order = ("ns_int", "cw_node", "bar_r", "bend_r", "node_r", "ns_w")
        else:
            self.k_block = make_block_kernel(n_nodes, self.n_panto, precision, self.block_dim,
                                             slot["max_bars"], slot["max_bends"], fast_math)
            ints = topo
            packed = block_constants(model, slot)
            types = {"sb_int": wp.vec4i, "se_int": wp.vec4i, "node_int": wp.vec2i,
                     "sb_c": VEC8[precision], "se_c": vec4, "node_c": VEC8[precision]}
            order = ("sb_int", "se_int", "node_int", "cw_node", "sb_c", "se_c", "node_c")
        self.gtopo = {k: wp.array(a, dtype=types[k], device=self.device) for k, a in {**ints, **packed}.items()}
        # the native loaders (kernels/native.py) index whole records of contiguous rows
        assert all(a.is_contiguous for a in self.gtopo.values())
        self.gtopo["cw_node"] = self.topo["cw_node"]
        self.block_args = [self.gtopo[k] for k in order]

    def _advance_block(self, step0: int, n_steps: int):
        m, s, r = self.model, self.state, self.records
        wp.launch_tiled(self.k_block, dim=[len(self.systems)], block_dim=self.block_dim, device=self.device, inputs=[
            *self.block_args, m["spring_k"], m["spring_c"],
            m["cw_x"], m["cw_z"], m["alpha"], m["beta"], m["dt"], m["speed"], m["spacing"], m["kc"],
            m["head_z0"], m["line_x0"], m["line_x1"], m["p_mass"], m["p_k"], m["p_c"], m["p_mu"],
            m["p_vreg"], m["p_uplift"],
            self.n_stage, int(step0), int(n_steps), self.steps_per_sample, m["line_of"], m["end_step"],
            s["u"], s["vel"], s["py"], s["pv"], s["p_elem"], s["acc_f"], s["acc_loss"],
            s["slack_prev"], s["status"], s["fail_step"], s["fail_node"],
            r["rec_force"], r["rec_loss"], r["rec_head_z"], r["rec_stage"], r["rec_uplift"], r["rec_slack"],
            r["slack_time"], r["slack_events"]])

    def _gather_launches(self, u, vel, u_out, vel_out):
        t, m, s, r, g, gt = self.topo, self.model, self.state, self.records, self.gstate, self.gtopo
        V, n = len(self.systems), u.shape[1]
        wp.launch(self.k_panto, dim=V, device=self.device, inputs=[
            t["cw_node"], m["cw_x"], m["cw_z"], m["dt"], m["line_x0"], m["line_x1"], m["speed"], m["spacing"],
            m["kc"], m["head_z0"], m["p_mass"], m["p_k"], m["p_c"], m["p_mu"], m["p_vreg"], m["p_uplift"],
            self.n_panto, self.n_stage, self.steps_per_sample, m["end_step"],
            u, s["py"], s["pv"], s["p_elem"], s["acc_f"], s["acc_loss"], g["step_ctr"], s["status"],
            s["fail_step"], s["fail_node"], g["active"], g["c_na"], g["c_nb"], g["c_xi"], g["c_f"],
            r["rec_force"], r["rec_loss"], r["rec_head_z"], r["rec_stage"]])
        wp.launch(self.k_node, dim=(V, n), device=self.device, inputs=[
            t["bar_i"], t["bar_j"], t["bar_tonly"], t["bar_dropper"], t["bend_i"], t["bend_j"], t["bend_k"],
            gt["node_bar_ptr"], gt["node_bar"], gt["node_bar_end"], gt["node_bend_ptr"], gt["node_bend"],
            gt["node_bend_col"], gt["node_spring"], gt["node_support"],
            m["bar_dX"], m["bar_L"], m["bar_T0"], m["bar_k"], m["bar_ct"], m["bar_ca"], m["bend_abc"],
            m["bend_EIw"], m["spring_k"], m["spring_c"], m["inv_mass"], m["mass"], m["f_static"],
            m["alpha"], m["beta"], m["dt"], self.n_panto, self.steps_per_sample, m["line_of"],
            u, vel, u_out, vel_out, g["step_ctr"], s["status"], s["fail_step"], s["fail_node"], g["active"],
            s["slack_prev"],
            g["c_na"], g["c_nb"], g["c_xi"], g["c_f"],
            r["rec_uplift"], r["rec_slack"], r["slack_time"], r["slack_events"]])

    def _gather_pair(self):
        """Two steps, there and back between the state buffers (a CUDA graph on GPUs)."""
        s, g = self.state, self.gstate
        pair = lambda: (self._gather_launches(s["u"], s["vel"], g["u2"], g["vel2"]),
                        self._gather_launches(g["u2"], g["vel2"], s["u"], s["vel"]))
        if wp.get_device(self.device).is_cpu:
            pair()
            return
        if self._graph is None:
            wp.load_module(self.k_panto.module, device=self.device)
            wp.load_module(self.k_node.module, device=self.device)
            with wp.ScopedCapture(device=self.device) as capture:
                pair()
            self._graph = capture.graph
        wp.capture_launch(self._graph)

    def _advance_gather(self, step0: int, n_steps: int):
        if step0 != self._steps_done:
            raise ValueError(f"the node layout advances in sequence: at step {self._steps_done}, asked {step0}")
        for _ in range((n_steps + 1) // 2):
            self._gather_pair()
        self._steps_done += 2 * ((n_steps + 1) // 2)

    def advance(self, step0: int, n_steps: int, v0: int = 0, count: Optional[int] = None):
        """Advance variants v0 .. v0+count-1 (default: all) by ``n_steps`` steps from step ``step0``."""
        count = len(self.systems) - v0 if count is None else count
        if self.layout == "gather":
            self._advance_gather(step0, n_steps)
            return
        if self.layout == "block":
            self._advance_block(step0, n_steps)
            return
        if self.layout == "chain":
            self.chain.advance(step0, n_steps, v0, count)
            return
        t, m, s, r = self.topo, self.model, self.state, self.records
        inputs = [
            t["bar_i"], t["bar_j"], t["bar_tonly"], t["bend_i"], t["bend_j"], t["bend_k"], t["spring_node"],
            t["cw_node"], t["support_node"], t["bar_dropper"],
            m["bar_dX"], m["bar_L"], m["bar_T0"], m["bar_k"], m["bar_ct"], m["bar_ca"], m["bend_abc"],
            m["bend_EIw"], m["spring_k"], m["spring_c"], m["inv_mass"], m["mass"], m["f_static"],
            m["cw_x"], m["cw_z"], m["alpha"], m["beta"], m["dt"], m["speed"], m["spacing"], m["kc"],
            m["head_z0"], m["line_x0"], m["line_x1"], m["p_mass"], m["p_k"], m["p_c"], m["p_mu"],
            m["p_vreg"], m["p_uplift"],
            self.n_panto, self.n_stage, int(step0), int(n_steps), self.steps_per_sample, int(v0), m["line_of"],
            m["end_step"],
            s["u"], s["vel"], s["force"], s["py"], s["pv"], s["p_elem"], s["acc_f"], s["acc_loss"],
            s["slack_prev"], s["status"], s["fail_step"], s["fail_node"],
            r["rec_force"], r["rec_loss"], r["rec_head_z"], r["rec_stage"], r["rec_uplift"], r["rec_slack"],
            r["slack_time"], r["slack_events"],
        ]
        wp.launch(self.kernel, dim=count, inputs=inputs, device=self.device)

    def _advance_all(self, step0: int, n_steps: int, threads: int, pool: Optional[ThreadPoolExecutor] = None):
        """All variants; on the CPU split into ``threads`` ranges launched from Python threads.

        A Warp CPU launch runs one thread per variant in sequence, inside a ctypes call that
        releases the GIL: launches of disjoint variant ranges from several Python threads run on
        several cores at once. Variants are independent, so the split changes no result."""
        V = len(self.systems)
        threads = max(1, min(threads, V))
        if threads == 1 or self.layout not in ("variant", "chain") or not wp.get_device(self.device).is_cpu:
            self.advance(step0, n_steps)
            return
        bounds = np.linspace(0, V, threads + 1).round().astype(int)
        own = pool is None
        pool = ThreadPoolExecutor(max_workers=threads) if own else pool
        try:
            futures = [pool.submit(self.advance, step0, n_steps, int(a), int(b - a))
                       for a, b in zip(bounds[:-1], bounds[1:])]
            for f in futures:
                f.result()
        finally:
            if own:
                pool.shutdown()

    def run(self, chunk_steps: int = 4000, progress: Optional[Callable[[int, int], None]] = None,
            threads: Optional[int] = None):
        """Advance the batch to its end in chunks; ``progress(done, total)`` after each chunk.

        threads: CPU threads (default: the usable cores, at most one per variant); ignored on GPUs."""
        threads = max(1, min(cpu_threads() if threads is None else threads, len(self.systems)))
        done = 0
        chunk_steps += chunk_steps % 2  # the node layout advances in pairs of steps
        with ThreadPoolExecutor(max_workers=threads) as pool:  # one pool for all chunks
            while done < self.n_steps:
                n = min(chunk_steps, self.n_steps - done)
                self._advance_all(done, n, threads, pool)
                done += n
                if progress is not None:
                    wp.synchronize_device(self.device)
                    progress(done, self.n_steps)
        wp.synchronize_device(self.device)


SOLVERS = ("explicit", "newmark")
# one thread per variant (CPU) / the same with SIMD along the wires (CPU) / one thread per variant
# and node (GPU) / one thread block per variant (GPU)
LAYOUTS = ("variant", "chain", "gather", "block")
# threads per block of the block layout: the fastest of those measured from 256 to 1024 for one line
# on an H100 (element-once scheme, fast math; docs/performance.md)
BLOCK_DIM = 384
# CUDA fast math (approximate division and square root, denormals flushed) in the block kernels on
# a GPU: 1.04-1.15x the rate, contact force within 0.01 N of the CPU's (docs/performance.md)
BLOCK_FAST_MATH = True
# the block layout's scheme: "element" (each bar and triplet once per step, warpcat.kernels.block_element)
# or "node" (each node computes the elements it touches, warpcat.kernels.block)
BLOCK_SCHEME = "element"
BLOCK_PREFETCH = True  # element-once scheme: each round issues the next round's loads (benchmarks/gpu_block.py)


def block_scheme(topo: dict, n_nodes: int, slot: dict) -> str:
    """The block layout's scheme for a line: :data:`BLOCK_SCHEME`, except "node" for a line the
    element-once scheme cannot hold (:func:`warpcat.kernels.block_element.element_scheme_fits`:
    more than 3 bars or triplets at a node, indices beyond its fields, bending triplets that are
    not three consecutive nodes, tension-only bars that are not droppers). ``slot``: the
    slot maps of :func:`warpcat.kernels.block.block_slots`."""
    from warpcat.kernels.block_element import element_scheme_fits

    if BLOCK_SCHEME == "element" and element_scheme_fits(n_nodes, topo, slot):
        return "element"
    return "node"


def _block_items(topo: dict) -> tuple[int, int]:
    """(bars, bending triplets) of a system's topology: the element-once scheme holds one slot each."""
    return len(topo["bar_i"]), len(topo["bend_i"])


def simulate(cases_or_case: Union[Case, Iterable[Case]], speed_kmh=None, device: str = "cpu",
             progress: Optional[Callable[[int, int], None]] = None, solver: str = "explicit",
             threads: Optional[int] = None, layout: Optional[str] = None) -> Result:
    """Simulate one case or a batch of cases; returns a :class:`Result`.

    cases_or_case: a Case or a list of Cases (the variants)
    speed_kmh: speed [km/h] for all variants (scalar) or per variant; None keeps each case's own
    device: "cpu" or "cuda:N"
    solver: "explicit" (this engine, Warp) or "newmark" (the implicit reference solver of
    :mod:`warpcat.reference`, SciPy on the CPU; ``device`` must then be "cpu")
    threads: CPU threads over the variants (default :func:`cpu_threads`); results do not depend on it
    layout: "chain" or "variant" (CPU), "gather" or "block" (GPUs); default :func:`default_layout`
    Variants of different topology run in separate batches; the Result keeps the input order.
    """
    if solver not in SOLVERS:
        raise InputError("<api>", "solver", solver, f"one of {', '.join(SOLVERS)}")
    if solver == "newmark":
        from warpcat.reference.newmark import simulate_newmark

        if device != "cpu":
            raise InputError("<command line>", "device", device, '"cpu" (the Newmark reference solver runs on the CPU)')
        return simulate_newmark(_as_cases(cases_or_case, speed_kmh), progress=progress)
    _init_warp()
    device = _check_device(device)
    cases = _as_cases(cases_or_case, speed_kmh)
    timings = {}
    t0 = time.perf_counter()
    systems = [build_system(c) for c in cases]
    timings["statics_s"] = time.perf_counter() - t0
    groups: dict = {}
    for idx, s in enumerate(systems):
        groups.setdefault(s.topology_key, []).append(idx)
    if len(groups) > 1:
        raise InputError("<api>", "cases", f"{len(groups)} topologies",
                         "one topology per simulate() call (equal spans, droppers, element count); "
                         "sweeps group variants by topology")
    t0 = time.perf_counter()
    batch = Batch(systems, device, layout=layout)
    timings["setup_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    batch.run(progress=progress, threads=threads)
    timings["dynamics_s"] = time.perf_counter() - t0
    return Result.from_batch(batch, timings)
