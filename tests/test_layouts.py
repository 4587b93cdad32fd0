"""The node layout (GPU) and the variant-loop layout (CPU) are the same computation."""
import numpy as np

import warpcat
from tests.conftest import small_benchmark


def test_gather_layout_equals_variant_layout_bit_for_bit():
    """Same sums in the same order: the records agree exactly on the CPU (float64), with two
    variants of different tension so that per-variant arrays are indexed correctly."""
    case = small_benchmark(**{"scenario.precision": "float64"})
    cases = [case, case.with_overrides({"catenary.contact_wire.tension_N": 20000.0})]
    a = warpcat.simulate(cases, 300.0, layout="variant")
    b = warpcat.simulate(cases, 300.0, layout="gather")
    assert not np.array_equal(a.contact_force_N[0], a.contact_force_N[1])
    for name in ("contact_force_N", "contact_loss_fraction", "head_z_m", "stage_z_m", "uplift_m",
                 "slack_droppers", "dropper_slack_time_s", "dropper_slack_events", "status"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.slack_droppers.max() > 0  # the bookkeeping was exercised
