"""The layouts (variant loop and chain on the CPU, node and block on GPUs) are the same computation."""
import numpy as np
import pytest

import warpcat
from tests.conftest import small_benchmark

#: the line of these tests: the small benchmark on a 1 m mesh (the gather layout, written for GPUs, is
#: about ten times slower than the others on the CPU; the equalities asserted do not depend on the mesh)
LINE = {"scenario.precision": "float64", "scenario.element_length_m": 1.0}
#: the layouts besides the variant loop; the gather layout's longer tests run in CI's slow step
#: (`pytest -m slow tests/test_layouts.py tests/test_engine.py`), its bit-for-bit test by default
SLOW_GATHER = pytest.param("gather", marks=pytest.mark.slow)


@pytest.mark.parametrize("layout", ["chain", "gather", "block"])
def test_layouts_equal_variant_layout_bit_for_bit(layout):
    """Same sums in the same order: the records agree exactly on the CPU (float64), with two
    variants of different tension so that per-variant arrays are indexed correctly. (On the CPU
    the block layout runs one lane per block here; tests/test_block_kernel.py runs it with
    multi-lane CPU blocks and tests/test_cuda.py on a GPU.)"""
    case = small_benchmark(**LINE)
    cases = [case, case.with_overrides({"catenary.contact_wire.tension_N": 20000.0})]
    a = warpcat.simulate(cases, 300.0, layout="variant")
    b = warpcat.simulate(cases, 300.0, layout=layout)
    assert not np.array_equal(a.contact_force_N[0], a.contact_force_N[1])
    for name in ("contact_force_N", "contact_loss_fraction", "head_z_m", "stage_z_m", "uplift_m",
                 "slack_droppers", "dropper_slack_time_s", "dropper_slack_events", "status"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.slack_droppers.max() > 0  # the bookkeeping was exercised


@pytest.mark.parametrize("layout", ["variant", "chain", SLOW_GATHER, "block"])
def test_variants_of_one_line_share_its_arrays_and_give_their_own_runs(layout):
    """A speed sweep's variants have the same line: the batch stores its arrays once (read from
    cache by every variant) and every variant still gives exactly its own separate run."""
    from warpcat.engine import Batch, init_warp, make_stepper
    from warpcat.model.system import build_system

    init_warp()
    case = small_benchmark(**LINE)
    fast = case.with_overrides({"scenario.speed_kmh": 320.0})
    systems = [build_system(case), build_system(fast)]
    assert make_stepper(Batch(systems, "cpu"), layout).batch.n_lines == 1
    tense = build_system(case.with_overrides({"catenary.contact_wire.tension_N": 20000.0}))
    batch = make_stepper(Batch([systems[0], tense, systems[1]], "cpu"), layout).batch
    assert batch.schedule.line_of.numpy().tolist() == [0, 1, 0]
    both = warpcat.simulate([case, fast], layout=layout)
    for v, c in enumerate((case, fast)):
        alone = warpcat.simulate(c, layout=layout)
        assert np.array_equal(both.contact_force_N[v], alone.contact_force_N[0])
        assert np.array_equal(both.uplift_m[v], alone.uplift_m[0])


@pytest.mark.parametrize("layout", ["variant", "chain", SLOW_GATHER, "block"])
def test_a_faster_variant_stops_at_its_own_end(layout):
    """A batch runs as long as its slowest variant. A faster one stops at its own end: every
    record of its own run and its slack totals equal its run alone bit for bit (before, it went
    on stepping and its slack totals grew with the batch), and its channels after its end are NaN."""
    case = small_benchmark(**LINE)
    fast = case.with_overrides({"scenario.speed_kmh": 320.0})
    slow = case.with_overrides({"scenario.speed_kmh": 250.0})
    alone = warpcat.simulate(fast, layout=layout)
    both = warpcat.simulate([fast, slow], layout=layout)
    n = alone.contact_force_N.shape[-1]
    assert both.contact_force_N.shape[-1] > n
    for name in ("contact_force_N", "contact_loss_fraction", "head_z_m", "stage_z_m", "uplift_m", "slack_droppers"):
        assert np.array_equal(getattr(both, name)[0][..., :n], getattr(alone, name)[0]), name
    for name in ("dropper_slack_time_s", "dropper_slack_events", "status"):
        assert np.array_equal(getattr(both, name)[0], getattr(alone, name)[0]), name
    assert alone.dropper_slack_events[0].sum() > 0
    assert np.array_equal(both.head_x_m[0][..., :n], alone.head_x_m[0], equal_nan=True)
    for name in ("head_x_m", "contact_force_N", "head_z_m", "stage_z_m", "uplift_m"):
        assert np.isnan(getattr(both, name)[0][..., n:]).all(), name
    assert not both.slack_droppers[0, n:].any()
    assert np.isfinite(both.contact_force_N[1]).all()  # the slow one runs to its end


def test_pantographs_of_the_most_stages_a_case_may_have():
    """The layouts with a runtime stage count hold MAX_STAGES stages in registers: a pantograph of
    that many stages runs (its stages follow the independent NumPy step, the chain layout equals
    the variant loop bit for bit), and a case file with one more is refused, naming the field."""
    from warpcat.bench.numpy_step import NumpyStepper
    from warpcat.engine import Batch, init_warp, make_stepper
    from warpcat.errors import InputError
    from warpcat.kernels.physics import MAX_STAGES
    from warpcat.model.system import build_system

    n = MAX_STAGES
    stages = {"pantograph.masses_kg": [5.0] * n, "pantograph.stiffness_N_per_m": [1.0e4] * n,
              "pantograph.damping_N_s_per_m": [50.0] * n, "pantograph.friction_N": [1.0] * n}
    case = small_benchmark(**{"scenario.precision": "float64", "scenario.element_length_m": 1.0, **stages})
    a = warpcat.simulate(case, 300.0, layout="variant")
    b = warpcat.simulate(case, 300.0, layout="chain")
    assert a.stage_z_m.shape[2] == n and np.nanmax(np.abs(a.stage_z_m[0, 0, n - 1])) > 0
    for name in ("contact_force_N", "stage_z_m", "uplift_m"):
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name
    init_warp()
    system = build_system(case.with_overrides({"scenario.speed_kmh": 300.0}))
    batch = Batch([system], "cpu")
    make_stepper(batch, "variant").advance(0, 1500)
    numpy_step = NumpyStepper(system)
    for _ in range(1500):
        numpy_step.step()
    assert np.abs(numpy_step.py[0, n - 1]) > 1e-6  # the lowest stage has moved
    assert np.allclose(batch.state.py.numpy()[0], numpy_step.py, rtol=0, atol=1e-12)
    assert np.allclose(batch.state.pv.numpy()[0], numpy_step.pv, rtol=0, atol=1e-12)
    more = {k: v + [v[0]] for k, v in stages.items()}
    with pytest.raises(InputError, match=f"pantograph.masses_kg.*at most {n} values"):
        small_benchmark(**more)
