"""The block layout (warpcat.engine.block; both schemes: element-once, warpcat.kernels.block_element,
and node-slot, warpcat.kernels.block_node) with real multi-lane blocks on the CPU.

Warp's experimental CPU block execution (``wp.config.enable_cpu_blocks``, Warp >= 1.18) runs the
lanes of a block as cooperative fibers, so the kernel's barriers, its split of the nodes and
elements over the lanes and its block-wide stop are exercised here without a GPU. A barrier that
some lanes skip desynchronises the fibers (lanes then read state of the wrong step): the records
then differ from the variant loop's within a few steps. The nodes add their forces in the
same order in every layout and Warp's CPU code has no fused multiply-adds, so the records equal the
variant loop's bit for bit, in float32 too.
"""
import dataclasses

import numpy as np
import pytest
import warp as wp

import warpcat
from tests.conftest import small_benchmark
from warpcat.engine import Batch, LayoutOptions, default_layout, init_warp, make_stepper
from warpcat.engine.block import BlockStepper, block_scheme
from warpcat.engine.block_records import (block_shared_bytes, block_slots, element_records, element_scheme_fits)
from warpcat.engine.options import BLOCK_FAST_MATH
from warpcat.kernels.block_element import element_items
from warpcat.model.system import build_system

STATE = ("u", "vel", "py", "pv", "p_elem", "acc_f", "acc_loss", "slack_prev", "status", "fail_step", "fail_node")
LANES = 32  # fewer lanes than nodes, and nodes not a multiple of them: every lane has several nodes


@pytest.fixture(params=["element", "node"])
def cpu_blocks(monkeypatch, request):
    """CPU blocks of LANES lanes for the block layout (each scheme): the layout options, with Warp's
    CPU blocks switched on (and off again afterwards)."""
    init_warp()  # wp.config.enable_cpu_blocks exists from Warp 1.18 (pyproject: warp-lang >= 1.19)
    monkeypatch.setattr(wp.config, "enable_cpu_blocks", True)
    return LayoutOptions(block_dim=LANES, block_scheme=request.param)


def _run(systems, layout, steps, chunk, inject=None, options=None):
    b = Batch(systems, "cpu")
    stepper = make_stepper(b, layout, options)
    done = 0
    while done < steps:
        n = min(chunk, steps - done)
        stepper.advance(done, n)
        done += n
        if inject is not None and done == chunk:
            inject(b)
    wp.synchronize()
    out = {k: getattr(b.state, k).numpy().copy() for k in STATE}
    out.update({k: v.numpy().copy() for k, v in vars(b.records).items()})
    return out


def test_lanes_cover_the_nodes_unevenly():
    n_nodes = build_system(small_benchmark()).statics.mesh.n_nodes
    assert n_nodes > 4 * LANES and n_nodes % LANES != 0


def test_multi_lane_blocks_equal_the_variant_loop_bit_for_bit(cpu_blocks):
    case = small_benchmark()  # float32, as on a GPU
    cases = [case, case.with_overrides({"catenary.contact_wire.tension_N": 20000.0})]
    stepper = make_stepper(Batch([build_system(case)], "cpu"), "block", cpu_blocks)
    assert stepper.scheme == cpu_blocks.block_scheme  # no fallback
    a = warpcat.simulate(cases, 300.0, layout="variant")
    b = warpcat.simulate(cases, 300.0, layout="block", options=cpu_blocks)
    assert not np.array_equal(a.contact_force_N[0], a.contact_force_N[1])
    for name in ("contact_force_N", "contact_loss_fraction", "head_z_m", "stage_z_m", "uplift_m",
                 "slack_droppers", "dropper_slack_time_s", "dropper_slack_events", "status"):
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name
    assert a.slack_droppers.max() > 0  # the dropper bookkeeping (lane-local, atomic records) ran


def test_multi_lane_blocks_stop_like_the_variant_loop(cpu_blocks):
    """A bad node on any lane stops the whole block at the same step, at the same (lowest) node,
    as the variant loop; a bad pantograph state (lane 0) stops it too. A lane that missed the stop
    would leave the others waiting at a barrier: the test would hang, not pass."""
    systems = [build_system(small_benchmark())] * 4

    def inject(batch):
        u = batch.state.u.numpy()
        u[0, 200] = (np.nan, 0.0, 0.0)  # a contact-wire node, lane 200 % 32 = 8
        u[1, 0] = (0.0, 0.0, 1e3)       # lane 0
        u[2, 500] = (0.0, 0.0, 1e3)     # two lanes at once: the lower node is the place
        u[2, 100] = (0.0, 0.0, -1e3)
        batch.state.py.numpy()[3, 0, 1] = np.nan

    a = _run(systems, "variant", 600, 300, inject)
    b = _run(systems, "block", 600, 300, inject, options=cpu_blocks)
    assert np.all(a["status"] == 1)
    assert list(a["fail_node"]) == [199, 0, 99, -1]
    for k in a:
        assert np.array_equal(a[k], b[k], equal_nan=True), k


class _FakeGPU:
    """What default_layout and block_fits read of a CUDA device (an H100/H200 block's opt-in)."""

    is_cpu = False
    max_shared_memory_per_block = 232448


def test_gpu_default_layout_is_block_for_float32_lines_that_fit(monkeypatch):
    """On a GPU the default is the block layout for a float32 line whose state fits a block's
    shared memory; the gather layout for float64 (block speed measured in float32 only) and for a
    line too large for one block (the 3-span test line at 0.0625 m: 5282 nodes, 233 kB in the
    element-once scheme, 254 kB in the node-slot scheme)."""
    init_warp()
    monkeypatch.setattr(wp, "get_device", lambda device=None: _FakeGPU())
    fits = build_system(small_benchmark())
    items = lambda s: (s.topology.n_bars, s.topology.n_bends)
    need = lambda s: block_shared_bytes(s.statics.mesh.n_nodes, 1, "float32", items(s), "element")
    assert need(fits) <= _FakeGPU.max_shared_memory_per_block
    assert default_layout([fits], "cuda:0") == "block"
    assert default_layout([build_system(small_benchmark(**{"scenario.precision": "float64"}))], "cuda:0") == "gather"
    big = build_system(small_benchmark(**{"scenario.element_length_m": 0.0625}))
    assert need(big) > _FakeGPU.max_shared_memory_per_block
    assert default_layout([big], "cuda:0") == "gather"


def _element_records(case):
    s = build_system(case)
    n = s.statics.mesh.n_nodes
    b = Batch([s], "cpu")
    names = ("bar_dX", "bar_L", "bar_T0", "bar_k", "bar_ct", "bar_ca", "bend_abc", "bend_EIw", "f_static", "mass",
             "inv_mass")
    model = {k: getattr(b.line, k).numpy() for k in names}
    arrays, slot = block_slots(s.topology, n)
    return s, n, model, arrays, slot, element_records(s.topology, arrays, slot, model)


def test_element_records_unpack_to_the_line():
    """The element-once scheme's records give back the model's numbers and the topology: the bars
    with the droppers first and their nodes in 15-bit fields, each triplet at its first node, the
    node slots, springs, supports and free directions."""
    s, n, model, arrays, slot, r = _element_records(small_benchmark())
    t = vars(s.topology)
    nb, nd = len(t["bar_i"]), len(t["dropper_bar"])
    bars = r["bar_r"][0]
    ends = bars[:, 7].view(np.int32).astype(np.int64)
    order = np.concatenate([t["dropper_bar"], np.setdiff1d(np.arange(nb), t["dropper_bar"])])
    assert np.array_equal(ends & 0x7FFF, t["bar_i"][order]) and np.array_equal(ends >> 15, t["bar_j"][order])
    assert np.array_equal(t["bar_dropper"][order][:nd], np.arange(nd))  # item d is dropper d
    assert np.all(t["bar_tonly"][order][:nd] == 1) and not np.any(t["bar_tonly"][order][nd:])
    assert np.array_equal(bars[:, :3], model["bar_dX"][0][order])
    assert np.array_equal(bars[:, 3], model["bar_L"][0][order])
    assert np.array_equal(bars[:, 6], (model["bar_ct"] + model["bar_ca"])[0][order])
    assert np.all(model["bar_ct"][0][order][:nd] == 0) and np.all(model["bar_ca"][0][order][nd:] == 0)
    bend = r["bend_r"][0]
    assert np.array_equal(bend[t["bend_i"], :3], model["bend_abc"][0])
    assert np.array_equal(bend[t["bend_i"], 3], model["bend_EIw"][0])
    assert not np.delete(bend, t["bend_i"], axis=0).any()
    assert np.array_equal(r["node_r"][0], np.concatenate([model["f_static"][0], model["mass"][0][:, None]], 1))

    fields = np.stack([(r["ns_int"][:, k // 2].astype(np.int64) >> (16 * (k % 2))) & 0xFFFF for k in range(8)], 1)
    zero = element_items(n, nb)
    item_bar = slot["bar"].reshape(n, 3)
    want = np.where(item_bar >= 0, 2 * np.argsort(order)[np.maximum(item_bar, 0)]
                    + arrays["sb_int"][:, 1].reshape(n, 3), 2 * zero)
    assert np.array_equal(fields[:, :3], want)
    bends = slot["bend"].reshape(n, 3)
    assert np.array_equal(fields[:, 3:6], np.where(bends >= 0, t["bend_i"][np.maximum(bends, 0)], zero))
    assert np.array_equal((fields[:, 6] & 4095) - 1, arrays["node_int"][:, 0])  # the support spring
    free = (model["inv_mass"][0] != 0).astype(int) @ np.array([1, 2, 4])
    assert np.array_equal(fields[:, 6] >> 12, free) and (free != 7).any()
    assert np.array_equal(np.where(model["inv_mass"][0] != 0, r["ns_w"][0][:, 3:], 0), model["inv_mass"][0])
    assert np.array_equal(fields[:, 7] - 1, arrays["node_int"][:, 1])  # the support
    assert (arrays["node_int"] >= 0).any(axis=0).all()  # springs and supports are there


def test_lines_the_element_scheme_cannot_hold_run_in_the_node_scheme():
    """The node-slot scheme takes a line with 4 bars at a node, a bending triplet that is not three
    consecutive nodes, or a tension-only bar that is not a dropper (the scheme "auto" picks is the
    element-once one exactly where element_scheme_fits); element_records refuses them. A stitched
    line whose stitch wire has bending stiffness is such a line."""
    s, n, model, arrays, slot, _ = _element_records(small_benchmark())
    t = s.topology
    assert element_scheme_fits(n, t, slot) and block_scheme([s], LayoutOptions())[0] == "element"
    bent_k = t.bend_k.copy()
    bent_k[5] += 1
    bent = dataclasses.replace(t, bend_k=bent_k)
    tonly = dataclasses.replace(t, bar_tonly=np.ones_like(t.bar_tonly))
    for topo, sl in ((t, {**slot, "max_bars": 4}), (bent, slot), (tonly, slot)):
        assert not element_scheme_fits(n, topo, sl)
        with pytest.raises(ValueError):
            element_records(topo, arrays, sl, model)
    stiff = build_system(warpcat.load_case("wuguang").with_overrides({
        "catenary.spans": 4, "evaluation.analysis_spans": [2, 3], "scenario.element_length_m": 0.5,
        "catenary.stitch_wire.EI_N_m2": 10.0}))
    assert block_scheme([stiff], LayoutOptions())[0] == "node"


def test_multi_lane_blocks_with_two_pantographs_equal_the_variant_loop(cpu_blocks):
    """Lane 0 holds each pantograph's state and contact-wire data in its own registers (rows of
    the element-once kernel's matrices): two pantographs 20 m apart give the variant loop's
    records bit for bit."""
    case = small_benchmark(**{"scenario.pantographs": 2, "scenario.pantograph_spacing_m": 20.0})
    a = warpcat.simulate([case], 300.0, layout="variant")
    b = warpcat.simulate([case], 300.0, layout="block", options=cpu_blocks)
    assert np.nanmax(a.contact_force_N[0, 1]) > 0  # the second pantograph is on the line
    for name in ("contact_force_N", "contact_loss_fraction", "head_z_m", "stage_z_m", "uplift_m",
                 "slack_droppers", "dropper_slack_time_s", "dropper_slack_events", "status"):
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name


def test_block_environment_settings_are_checked(monkeypatch):
    """$WARPCAT_BLOCK_DIM and $WARPCAT_BLOCK_FAST_MATH: a bad value is an InputError naming the
    variable, the value and what is allowed (on every device: a bad value is never ignored); fast
    math is never used on the CPU."""
    from warpcat.errors import InputError

    init_warp()
    env = {"WARPCAT_BLOCK_DIM": "100"}
    with pytest.raises(InputError, match="WARPCAT_BLOCK_DIM.*100.*multiple of 32"):
        LayoutOptions.from_environment(env)
    assert LayoutOptions.from_environment({"WARPCAT_BLOCK_DIM": "256"}).block_dim == 256
    with pytest.raises(InputError, match="WARPCAT_BLOCK_FAST_MATH.*yes.*1 \\(on\\) or 0 \\(off\\)"):
        LayoutOptions.from_environment({"WARPCAT_BLOCK_FAST_MATH": "yes"})
    assert LayoutOptions.from_environment({"WARPCAT_BLOCK_FAST_MATH": "0"}).block_fast_math is False
    assert LayoutOptions.from_environment({}).block_fast_math is BLOCK_FAST_MATH
    monkeypatch.setenv("WARPCAT_BLOCK_FAST_MATH", "0")  # from_environment() reads os.environ
    assert LayoutOptions.from_environment().block_fast_math is False
    on_cpu = BlockStepper(Batch([build_system(small_benchmark())], "cpu"), LayoutOptions(block_fast_math=True))
    assert on_cpu.fast_math is False  # the CPU block kernels stay bit-identical to the other layouts
