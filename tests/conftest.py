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


#: The head of a tiny sweep file: benchmark-55m on 3 spans with 1 m elements (a run takes about a second).
TINY_SWEEP = """
[sweep]
base = "benchmark-55m"
[fixed]
catenary.spans = 3
scenario.element_length_m = 1.0
evaluation.analysis_spans = [2, 2]
"""
