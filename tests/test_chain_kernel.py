"""The chain layout (warpcat.kernels.chain, warpcat.engine.chain) is the variant loop's computation,
faster on a CPU."""
import dataclasses

import numpy as np
import pytest
import warp as wp

import warpcat
from tests.conftest import small_benchmark
from warpcat.engine import Batch, LayoutOptions, init_warp
from warpcat.engine.chain import ChainLayoutError, ChainStepper, chain_topology
from warpcat.engine.variant import VariantStepper
from warpcat.model.system import build_system

STATE = ("u", "vel", "py", "pv", "p_elem", "acc_f", "acc_loss", "slack_prev", "status", "fail_step", "fail_node")


@pytest.fixture(scope="module", autouse=True)
def warp_ready():
    init_warp()


def _systems(precision, base=None, n=2):
    """n variants of one topology with different contact-wire tensions (so that rows are told apart)."""
    case = (base or small_benchmark()).with_overrides({"scenario.precision": precision})
    T = case.catenary.contact_wire.tension_N
    return [build_system(case.with_overrides({"catenary.contact_wire.tension_N": T * (1 + 0.1 * i)})) for i in range(n)]


def _records(b) -> dict:
    out = {k: getattr(b.state, k).numpy().copy() for k in STATE}
    out.update({k: v.numpy().copy() for k, v in vars(b.records).items()})
    return out


def _run(systems, steps, chain: bool, chunk=4000, inject=None, **chain_options):
    """Advance a batch by ``steps`` steps in chunks with the variant loop or the chain layout
    (``chain_options``: LayoutOptions' chain_width, chain_lag); ``inject(batch)`` is called after
    the first chunk."""
    b = Batch(systems, "cpu")
    stepper = ChainStepper if chain else VariantStepper
    advance = stepper(b, LayoutOptions(**chain_options)).advance
    done = 0
    while done < steps:
        n = min(chunk, steps - done)
        advance(done, n)
        done += n
        if inject is not None and done == min(chunk, steps):
            inject(b)
    wp.synchronize()
    return _records(b)


def _assert_same(a, b):
    for k in a:
        assert np.array_equal(a[k], b[k], equal_nan=True), k


def test_float64_records_bit_for_bit():
    """Small benchmark line (3 spans, 0.5 m), a whole run: every record and the final state agree
    exactly (the same sums in the same order); the dropper bookkeeping is exercised."""
    systems = _systems("float64")
    steps = systems[0].n_steps
    a, b = _run(systems, steps, False), _run(systems, steps, True)
    assert not np.array_equal(a["rec_force"][0], a["rec_force"][1])
    assert a["rec_slack"].max() > 0 and a["slack_events"].sum() > 0
    assert np.abs(a["rec_force"] - b["rec_force"]).max() <= 1e-9
    _assert_same(a, b)


def test_float32_contact_force_agrees():
    """float32: contact force within 0.05 N (in fact bit for bit on the CPU), other channels close."""
    systems = _systems("float32")
    steps = systems[0].n_steps
    a, b = _run(systems, steps, False), _run(systems, steps, True)
    assert np.abs(a["rec_force"] - b["rec_force"]).max() <= 0.05
    assert np.abs(a["rec_uplift"] - b["rec_uplift"]).max() <= 1e-5
    assert np.abs(a["rec_head_z"] - b["rec_head_z"]).max() <= 1e-5
    for k in ("rec_loss", "rec_slack", "slack_events", "status", "fail_node"):
        assert np.array_equal(a[k], b[k]), k
    assert np.abs(a["slack_time"] - b["slack_time"]).max() <= 1e-3


def test_stitched_hinged_two_pantographs_bit_for_bit():
    """The stitched line with hinged locators and two pantographs (wuguang on 3 spans, a whole run):
    stitch-wire clamps are in two chains (ghost positions), locator pins in none."""
    base = warpcat.load_case("wuguang").with_overrides(
        {"catenary.spans": 3, "evaluation.analysis_spans": [2, 2], "scenario.element_length_m": 0.5})
    systems = _systems("float64", base)
    b = Batch(systems, "cpu")
    layout = ChainStepper(b, LayoutOptions()).layout
    assert len(layout["ghost_pos"]) > 0 and b.n_panto == 2
    steps = systems[0].n_steps
    a, c = _run(systems, steps, False, chunk=20000), _run(systems, steps, True, chunk=20000)
    assert np.all(np.abs(a["rec_force"]).max(axis=2) > 50.0)  # both heads ran along the line
    _assert_same(a, c)


def test_runaway_and_pantograph_failure_match():
    """A non-finite or > 10 m displacement stops a variant at the same step with the same (lowest)
    node, at a plain node, at a chain's end node and at two nodes at once; a non-finite head state
    stops it as pantograph 0."""
    systems = [build_system(small_benchmark(**{"scenario.precision": "float64"}))] * 4

    def inject(batch):
        u = batch.state.u.numpy()
        u[0, 200] = (np.nan, 0.0, 0.0)      # a plain contact-wire node
        u[1, 0] = (0.0, 0.0, 1e3)           # the contact wire's first node (special)
        u[2, 500] = (0.0, 0.0, 1e3)         # two at once: the lower node is the place
        u[2, 100] = (0.0, 0.0, -1e3)
        batch.state.py.numpy()[3, 0, 1] = np.nan

    a = _run(systems, 600, False, chunk=300, inject=inject)
    b = _run(systems, 600, True, chunk=300, inject=inject)
    assert np.all(a["status"] == 1)
    # the bars carry a bad node's state to its neighbours within the step: the lowest is the place
    assert list(a["fail_node"]) == [199, 0, 99, -1]
    _assert_same(a, b)


def test_hand_over_and_variant_ranges():
    """The chain layout reads and writes the batch's state at every launch: launches may alternate
    with the variant loop, and launch disjoint variant ranges (v0, count) as the CPU threads do."""
    systems = _systems("float64", n=3)
    ref = _run(systems, 3000, False, chunk=1000)
    b = Batch(systems, "cpu")
    stepper = ChainStepper(b, LayoutOptions())
    stepper.advance(0, 1000)
    VariantStepper(b, LayoutOptions()).advance(1000, 1000)
    stepper.advance(2000, 1000, v0=0, count=1)
    stepper.advance(2000, 1000, v0=1, count=2)
    wp.synchronize()
    _assert_same(ref, _records(b))


def test_topology_refused_without_chain_structure():
    system = _systems("float64", n=1)[0]
    topo, chains, n = system.topology, system.statics.mesh.chains, system.statics.mesh.n_nodes
    chain_topology(topo, chains, n, 8)
    flipped = dataclasses.replace(topo, bar_i=topo.bar_j.copy(), bar_j=topo.bar_i.copy())  # bars j -> i
    with pytest.raises(ChainLayoutError, match="no bar"):
        chain_topology(flipped, chains, n, 8)
    shuffled = dataclasses.replace(topo, bend_k=np.roll(topo.bend_k, 1))  # triplets off the chains
    with pytest.raises(ChainLayoutError, match="triplet"):
        chain_topology(shuffled, chains, n, 8)
    with pytest.raises(ChainLayoutError, match="spring"):
        chain_topology(dataclasses.replace(topo, spring_node=np.repeat(topo.spring_node[:1], 2)), chains, n, 8)
