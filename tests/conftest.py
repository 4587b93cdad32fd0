import pytest

import warpcat


def small_benchmark(**overrides):
    """benchmark-55m shortened to 3 spans on a 0.5 m mesh: a fast physical case for unit tests."""
    over = {"catenary.spans": 3, "evaluation.analysis_spans": [2, 2], "scenario.element_length_m": 0.5}
    over.update(overrides)
    return warpcat.load_case("benchmark-55m").with_overrides(over)


@pytest.fixture(scope="session")
def small_case():
    return small_benchmark()
