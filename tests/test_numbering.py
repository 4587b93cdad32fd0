"""The numbering convention of docs/engine.md ("Numbering") holds in the outputs: spans and droppers
within a span from 1; supports, variants and pantographs from 0."""
from pathlib import Path

import numpy as np
import pytest

import warpcat

from .conftest import small_benchmark


@pytest.fixture(scope="module")
def result():
    case = small_benchmark(**{"scenario.element_length_m": 1.0, "scenario.pantographs": 2})
    return warpcat.simulate(case, 250.0)


def test_spans_and_droppers_from_1(result):
    case = result.cases[0]
    d = result.droppers()
    assert sorted(d["span"].unique()) == list(range(1, case.catenary.spans + 1))
    per_span = len(case.catenary.droppers.positions_m)
    assert sorted(d["dropper"].unique()) == list(range(1, per_span + 1))
    # dropper 1 of span 2 is the first one after support 1, at x = 55 m + the first position
    first = d[(d["span"] == 2) & (d["dropper"] == 1)]["x_m"].iloc[0]
    assert first == pytest.approx(55.0 + case.catenary.droppers.positions_m[0], abs=1e-6)
    stats = warpcat.evaluate(result)
    assert (stats["window_first_span"] == 2).all()  # evaluation.analysis_spans = [2, 2] of the 3 spans


def test_supports_variants_pantographs_from_0(result):
    up = result.uplift()
    assert sorted(up["support"].unique()) == list(range(result.cases[0].catenary.spans + 1))
    assert up.loc[up["support"] == 0, "support_x_m"].iloc[0] == 0.0
    assert np.allclose(up.groupby("support")["support_x_m"].first().to_numpy(), [0.0, 55.0, 110.0, 165.0])
    contact = result.contact()
    assert sorted(contact["pantograph"].unique()) == [0, 1] and (contact["variant"] == 0).all()
    # pantograph 0 is the front one: at any time it is ahead of pantograph 1
    t = contact.pivot_table(index="time_s", columns="pantograph", values="x_m").dropna()
    assert (t[0] > t[1]).all()


def test_the_docs_state_the_convention():
    text = (Path(__file__).resolve().parents[1] / "docs" / "engine.md").read_text()
    section = text[text.index("## Numbering"):text.index("## Data flow")]
    for phrase in ("Spans", "from 1", "Droppers", "Supports", "support 0 at x = 0", "variants", "pantographs",
                   "0 = the front one", "from 0"):
        assert phrase in section, phrase
