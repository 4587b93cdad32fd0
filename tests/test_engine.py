"""The explicit engine against analytic solutions, and its bookkeeping."""
import numpy as np
import pytest

import warpcat
from warpcat import verification as V
from warpcat.errors import InputError
from tests.conftest import small_benchmark


@pytest.mark.parametrize("ratio", [0.5, 0.7])
def test_moving_force_on_string_matches_dalembert(ratio):
    for c in V.check_moving_force(ratio):
        assert c.passed, c.as_dict()


def test_string_and_beam_frequencies():
    checks = V.check_frequencies() + V.check_frequencies(EI=2000.0, modes=(1, 3))
    for c in checks:
        assert c.passed, c.as_dict()
    # bending must be visible: f3 of the beam differs from the string's by more than the tolerance
    assert checks[-1].simulated / checks[2].simulated - 1 > 5 * checks[-1].tolerance


def test_energy_conserved_without_damping():
    (c,) = V.check_energy()
    assert c.passed, c.as_dict()


def test_contact_force_equals_static_force_on_rigid_wire():
    (c,) = V.check_rigid_contact()
    assert c.passed, c.as_dict()


@pytest.fixture(scope="module")
def small_run(small_case):
    return warpcat.simulate(small_case, 320.0)


def test_run_is_stable_and_mean_force_near_uplift(small_run, small_case):
    r = small_run
    assert r.status[0] == 0
    on = np.isfinite(r.head_x_m[0, 0])
    assert np.isfinite(r.contact_force_N[0, 0, on]).all()
    uplift = small_case.pantograph.uplift_force_N(320.0)
    # over the whole run the mean contact force equals the uplift force less the small change of the
    # soft frame spring's force (160 N/m times the frame's mean rise): within 10 %
    assert abs(r.contact_force_N[0, 0, on].mean() - uplift) < 0.1 * uplift


def test_droppers_go_slack_under_uplift_and_not_without(small_run, small_case):
    assert small_run.dropper_slack_events.sum() > 0
    gentle = warpcat.simulate(small_case.with_overrides({"pantograph.static_force_N": 5.0,
                                                         "pantograph.aero_a_N_per_kmh2": 0.0}), 100.0)
    assert gentle.status[0] == 0
    assert gentle.dropper_slack_events.sum() == 0


def test_batch_independence_bitwise(small_case):
    other = small_case.with_overrides({"catenary.contact_wire.tension_N": 27000.0})
    alone = warpcat.simulate(small_case, 300.0)
    both = warpcat.simulate([small_case, other], 300.0)
    n = alone.contact_force_N.shape[-1]
    assert np.array_equal(both.contact_force_N[0, :, :n], alone.contact_force_N[0])
    assert np.array_equal(both.uplift_m[0, :, :n], alone.uplift_m[0])
    assert not np.allclose(both.contact_force_N[1, :, :n], alone.contact_force_N[0])


def test_float32_close_to_float64(small_case):
    r32 = warpcat.simulate(small_case, 300.0)
    r64 = warpcat.simulate(small_case.with_overrides({"scenario.precision": "float64"}), 300.0)
    on = np.isfinite(r32.head_x_m[0, 0])
    diff = np.abs(r32.contact_force_N[0, 0, on] - r64.contact_force_N[0, 0, on])
    # displacements from the static state keep float32 within a fraction of a newton
    assert diff.max() < 0.5, diff.max()


def test_time_step_above_stable_limit_is_refused(small_case):
    with pytest.raises(InputError) as e:
        warpcat.simulate(small_case.with_overrides({"scenario.time_step_s": 1e-3}))
    assert "scenario.time_step_s" in str(e.value) and "stable" in str(e.value)


def test_two_pantographs_both_record(small_case):
    two = small_case.with_overrides({"scenario.pantographs": 2, "scenario.pantograph_spacing_m": 60.0})
    r = warpcat.simulate(two, 250.0)
    assert r.status[0] == 0
    for p in range(2):
        on = np.isfinite(r.head_x_m[0, p])
        assert on.sum() > 100
        assert r.contact_force_N[0, p, on].mean() > 50
    # the run lasts until the rear pantograph leaves the line
    assert r.time_s[-1] * 250 / 3.6 > 165.0 + 60.0 - 1.0


def test_stitched_catenary_with_hinged_locators_runs(tmp_path):
    case = warpcat.load_case("wuguang").with_overrides({
        "catenary.spans": 4, "evaluation.analysis_spans": [2, 3], "scenario.element_length_m": 0.5,
        "scenario.pantographs": 1})
    r = warpcat.simulate(case, 350.0)
    assert r.status[0] == 0
    stats = warpcat.evaluate(r)
    # the contact wire rises at the inner supports when the pantograph passes (tens of mm)
    assert 5.0 < stats["max_uplift_mm"].iloc[0] < 200.0
    assert 100.0 < stats["mean_N"].iloc[0] < 260.0


def test_anchored_wire_ends(small_case):
    anchored = small_case.with_overrides({"catenary.wire_ends": "anchored"})
    st = warpcat.statics(anchored)
    assert np.max(np.abs(st.contact_height_at_droppers_m - st.design_height_at_droppers_m)) < 1e-5
    r = warpcat.simulate(anchored, 300.0)
    assert r.status[0] == 0


def test_cpu_threads_split_variants_without_changing_results():
    """Variants advanced from two CPU threads give bit-identical records to one thread."""
    from tests.conftest import small_benchmark

    case = small_benchmark()
    cases = [case.with_overrides({"catenary.contact_wire.tension_N": t}) for t in (19000.0, 20000.0, 21000.0)]
    one = warpcat.simulate(cases, 300.0, threads=1)
    two = warpcat.simulate(cases, 300.0, threads=2)
    assert np.array_equal(one.contact_force_N, two.contact_force_N)
    assert np.array_equal(one.uplift_m, two.uplift_m)


@pytest.mark.parametrize("layout", ["variant", "chain", pytest.param("gather", marks=pytest.mark.slow), "block"])
def test_unstable_variant_is_stopped_with_time_and_place_others_untouched(layout):
    """A variant stepped at three times its time step blows up; it is stopped at the first step
    where a displacement exceeds 10 m (or is not finite), with the node, and its neighbours in
    the batch give the records of a clean run."""
    from warpcat.engine import Batch, init_warp, make_stepper, run_to_end
    from warpcat.model.system import build_system
    from warpcat.result import Result

    init_warp()
    system = build_system(small_benchmark(**{"scenario.element_length_m": 1.0}))  # 1 m: the CPU gather layout is slow
    batch = Batch([system] * 3, "cpu")
    stepper = make_stepper(batch, layout)
    dt = batch.variant.dt.numpy()
    dt[1] *= 3.0
    batch.variant.dt.assign(dt)
    run_to_end(stepper)
    res = Result.from_batch(batch, {})
    clean = warpcat.simulate(system.case, layout=layout)
    assert list(res.status) == [0, 1, 0]
    assert np.isnan(res.failure_time_s[[0, 2]]).all() and 0 < res.failure_time_s[1] < 0.1
    node = res.failure_node[1]
    assert 0 <= node < system.statics.mesh.n_nodes
    assert res.failure_where[1].endswith(f"node {node} at x = {system.statics.mesh.node_x_m[node]:.2f} m")
    for v in (0, 2):
        assert np.array_equal(res.contact_force_N[v], clean.contact_force_N[0])
