"""The outputs of a line of several contact wires, wire by wire: the statics table (warpcat.wires, warpcat
statics), the plots (per-wire force, static_heights.png) and evaluate(per_wire=True)."""
import json

import numpy as np
import pandas as pd
import pytest

import warpcat
from tests.conftest import small_benchmark
from warpcat.cli import main
from warpcat.errors import InputError
from warpcat.plotting import (FILE_NAMES, OWN_FILE_NAMES, WIRE_FILE_NAMES, contact_force_data, plot_result,
                              static_heights_data)
from warpcat.wires import dropper_table, overlap_clearances, span_roles

#: a small line of three tension sections: overlaps on spans 3-5 and 8-10, hand-over in spans 4 and 9
SECTIONS = {"scenario.element_length_m": 1.0, "catenary.spans": 13, "evaluation.analysis_spans": [4, 5],
            "catenary.sections": {"overlap_first_spans": [3, 8], "overlap_offset_m": 0.2, "raise_inner_m": 0.1,
                                  "raise_outer_m": 0.3, "anchor_height_m": 0.6, "anchor_offset_m": 0.5}}


@pytest.fixture(scope="module")
def sections_case():
    return warpcat.load_case("benchmark-55m").with_overrides(SECTIONS)


@pytest.fixture(scope="module")
def sections_statics(sections_case):
    return warpcat.statics(sections_case)


@pytest.fixture(scope="module")
def sections_result(sections_case):
    return warpcat.simulate(sections_case)


@pytest.fixture(scope="module")
def twin_result():
    case = warpcat.load_case("benchmark-55m-twin").with_overrides(
        {"scenario.element_length_m": 1.0, "catenary.spans": 3, "evaluation.analysis_spans": [2, 2]})
    return warpcat.simulate(case)


# ------------------------------------------------------------------ statics


def test_span_roles_of_each_section(sections_case):
    cat = sections_case.catenary
    roles = [span_roles(cat, k) for k in range(3)]
    as_line = [{s + 1: r for s, r in x.items()} for x in roles]  # spans from 1
    assert as_line[0] == {1: "ordinary", 2: "ordinary", 3: "overlap", 4: "hand-over", 5: "overlap", 6: "anchor"}
    assert as_line[1] == {2: "anchor", 3: "overlap", 4: "hand-over", 5: "overlap", 6: "ordinary", 7: "ordinary",
                          8: "overlap", 9: "hand-over", 10: "overlap", 11: "anchor"}
    assert as_line[2] == {7: "anchor", 8: "overlap", 9: "hand-over", 10: "overlap", 11: "ordinary",
                          12: "ordinary", 13: "ordinary"}


def test_dropper_table_has_a_row_per_wire_and_span(sections_case, sections_statics):
    table = dropper_table(sections_case, sections_statics)
    assert sorted({(r["wire"], r["section"]) for r in table}) == [(0, 1), (1, 2), (2, 3)]
    wire0 = {r["span"]: r["role"] for r in table if r["wire"] == 0}
    assert wire0 == {1: "ordinary", 2: "ordinary", 3: "overlap", 4: "hand-over", 5: "overlap", 6: "anchor"}
    assert len(table) == 6 + 10 + 7
    n_droppers = len(sections_case.catenary.droppers.positions_m)
    for r in table:
        assert r["droppers"] == n_droppers
        assert 0.3 < r["length_min_m"] <= r["length_max_m"] < 1.5
        assert r["max_height_error_mm"] < 0.1
    # the hand-over span's droppers are longer (its wire is raised towards the out-of-running side)
    ordinary = next(r for r in table if r["wire"] == 1 and r["span"] == 6)
    hand_over = next(r for r in table if r["wire"] == 1 and r["span"] == 4)
    assert hand_over["length_min_m"] > ordinary["length_min_m"] + 0.05


def test_overlap_clearance_is_positive(sections_case, sections_statics):
    rows = overlap_clearances(sections_case, sections_statics)
    assert [(r["overlap"], r["first_span"], r["hand_over_span"], r["last_span"]) for r in rows] == [
        (1, 3, 4, 5), (2, 8, 9, 10)]
    inner = sections_case.catenary.sections.raise_inner_m
    for r in rows:
        assert 0.5 * inner * 1e3 < r["min_clearance_mm"] < sections_case.catenary.sections.raise_outer_m * 1e3
    assert overlap_clearances(warpcat.load_case("benchmark-55m-twin"),
                              warpcat.statics(warpcat.load_case("benchmark-55m-twin").with_overrides(
                                  {"scenario.element_length_m": 2.0}))) == []


def test_cli_statics_prints_and_writes_the_wire_table(tmp_path, capsys):
    out = tmp_path / "s.json"
    argv = ["statics", "benchmark-55m", "--element-length", "1.0", "--json", str(out)]
    for key, value in SECTIONS.items():
        if key != "scenario.element_length_m":
            value = json.dumps(value) if not isinstance(value, dict) else \
                "{" + ", ".join(f"{k} = {json.dumps(v)}" for k, v in value.items()) + "}"
            argv += ["--set", f"{key}={value}"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "per contact wire and span:" in text and "hand-over" in text and "anchor" in text
    assert text.count("overlap 1 (spans 3-5, hand-over in span 4)") == 1 and "overlap 2 (spans 8-10" in text
    doc = json.loads(out.read_text())
    assert len(doc["wires"]) == 23 and doc["wires"][3] == {**doc["wires"][3], "wire": 0, "span": 4,
                                                          "role": "hand-over"}
    assert [w["wire"] for w in doc["contact_wire_heights_m"]] == [0, 1, 2]
    assert [w["section"] for w in doc["contact_wire_heights_m"]] == [1, 2, 3]
    assert len(doc["overlap_clearances"]) == 2


def test_cli_statics_of_one_wire_prints_no_wire_table(tmp_path, capsys):
    out = tmp_path / "s.json"
    assert main(["statics", "benchmark-55m", "--spans", "3", "--element-length", "1.0", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "per contact wire" not in text and "overlap" not in text
    assert "span 2 (middle): dropper" in text
    assert "wires" not in json.loads(out.read_text())


# ------------------------------------------------------------------ plots


@pytest.mark.parametrize("name", ["twin", "sections"])
def test_plot_result_writes_the_static_heights_of_several_wires(name, twin_result, sections_result, tmp_path):
    res = twin_result if name == "twin" else sections_result
    paths = plot_result(res, tmp_path / "plots")
    assert [p.name for p in paths] == list(FILE_NAMES) + list(WIRE_FILE_NAMES)
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000
    # a plot of one wire into the same directory replaces the whole result, static_heights.png too
    one = warpcat.simulate(small_benchmark(**{"scenario.element_length_m": 1.0}))
    assert [p.name for p in plot_result(one, tmp_path / "plots")] == list(FILE_NAMES)
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == sorted(FILE_NAMES)
    with pytest.raises(InputError):  # overwrite safety: refused without overwrite
        plot_result(res, tmp_path / "plots", overwrite=False)
    assert set(OWN_FILE_NAMES) == set(FILE_NAMES) | set(WIRE_FILE_NAMES)


def test_contact_force_data_holds_each_wire(sections_result, twin_result):
    d = contact_force_data(sections_result)
    tr = d.pantographs[0]
    assert tr.wires_filtered_N.shape == (3, tr.x_m.size)
    # the wires' parts add up to the total (the filter is linear)
    np.testing.assert_allclose(tr.wires_filtered_N.sum(axis=0), tr.filtered_N, atol=1e-6)
    # wire 0 carries the head before the first overlap, wire 2 after the last
    sx = np.asarray(sections_result.support_x_m)
    before, after = (tr.x_m > sx[0] + 20) & (tr.x_m < sx[2]), (tr.x_m > sx[10]) & (tr.x_m < sx[12])
    assert tr.wires_filtered_N[0, before].mean() > 50 and abs(tr.wires_filtered_N[1:, before]).max() < 1
    assert tr.wires_filtered_N[2, after].mean() > 50 and abs(tr.wires_filtered_N[:2, after]).max() < 1
    assert contact_force_data(twin_result).pantographs[0].wires_filtered_N.shape[0] == 2


def test_contact_force_data_of_one_wire_has_no_wire_curves(tmp_path):
    one = warpcat.simulate(small_benchmark(**{"scenario.element_length_m": 1.0}))
    assert contact_force_data(one).pantographs[0].wires_filtered_N.shape[0] == 0


def test_static_heights_data(sections_result):
    d = static_heights_data(sections_result)
    contact = [w for w in d.wires if w.kind == "contact"]
    messengers = [w for w in d.wires if w.kind == "messenger"]
    assert [(w.wire, w.section) for w in contact] == [(0, 1), (1, 2), (2, 3)]
    assert [w.section for w in messengers] == [1, 2, 3]
    assert d.overlaps_x_m == [(110.0, 275.0), (385.0, 550.0)]
    assert d.hand_overs_x_m == [(165.0, 220.0), (440.0, 495.0)]
    for w in contact:
        assert np.all(np.diff(w.x_m) > 0)


# ------------------------------------------------------------------ evaluate


def test_evaluate_per_wire_rows(sections_result):
    plain = warpcat.evaluate(sections_result)
    assert "wire" not in plain.columns
    df = warpcat.evaluate(sections_result, per_wire=True)
    assert list(df.columns) == list(plain.columns[:2]) + ["wire"] + list(plain.columns[2:])
    total = df[df["wire"] == -1].drop(columns="wire").reset_index(drop=True)
    pd.testing.assert_frame_equal(total, plain, check_dtype=False)  # the flags: nullable booleans
    wires = df[df["wire"] >= 0]
    assert list(wires["wire"]) == [0, 1, 2]
    assert wires[[c for c in df.columns if c.startswith("crit_") and not c.endswith("_pass")
                  and c != "crit_stat_max_speed_in_scope"]].isna().all().all()
    assert wires["crit_all_pass"].isna().all() and wires["target_mean_N"].isna().all()
    assert df["crit_all_pass"].dtype == "boolean" and not df["crit_all_pass"].iloc[:1].isna().any()
    assert wires["loss_of_contact_percent"].isna().all()
    # the window of the hand-over: both wires carry part of the force, their means add up to the total's
    np.testing.assert_allclose(wires["mean_N"].sum(), plain["mean_N"].iloc[0], rtol=1e-6)


def test_evaluate_per_wire_where_one_wire_carries_the_head(sections_result):
    # spans 6-7: only section 2's wire (wire 1) touches the head (the others go up to their anchors)
    df = warpcat.evaluate(sections_result, window=(6, 7), per_wire=True)
    total, wires = df[df["wire"] == -1].iloc[0], df[df["wire"] >= 0].set_index("wire")
    for c in ("mean_N", "std_N", "stat_max_N", "stat_min_N", "actual_max_N", "actual_min_N"):
        assert wires.loc[1, c] == pytest.approx(total[c], rel=1e-6, abs=1e-6)
    assert abs(wires.loc[0, "mean_N"]) < 1e-3 and abs(wires.loc[2, "mean_N"]) < 1e-3


def test_evaluate_per_wire_of_one_wire_and_bad_flag(twin_result):
    one = warpcat.simulate(small_benchmark(**{"scenario.element_length_m": 1.0}))
    df = warpcat.evaluate(one, per_wire=True)
    assert list(df["wire"]) == [-1, 0]
    assert df["mean_N"].iloc[1] == pytest.approx(df["mean_N"].iloc[0], rel=1e-12)
    with pytest.raises(InputError, match="per_wire"):
        warpcat.evaluate(one, per_wire="yes")
    tw = warpcat.evaluate(twin_result, per_wire=True)
    assert list(tw["wire"]) == [-1, 0, 1]
    # a twin contact wire shares the head: each wire carries part of the total
    parts = tw[tw["wire"] >= 0]["mean_N"]
    assert (parts > 0).all() and parts.sum() == pytest.approx(tw["mean_N"].iloc[0], rel=1e-6)  # float32 records


def test_cli_run_per_wire_and_plot_of_a_twin_line(tmp_path, capsys):
    import pandas as pd

    out = tmp_path / "run"
    twin = ["benchmark-55m-twin", "--spans", "3", "--element-length", "1.0"]
    assert main(["run", *twin, "--per-wire", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "per contact wire (statistics only" in text and "criteria (margin" in text
    stats = pd.read_parquet(out / "statistics.parquet")
    assert list(stats["wire"]) == [-1, 0, 1] and stats["crit_all_pass"].iloc[1:].isna().all()
    assert (out / "static_heights.png").is_file()
    # a one-wire run replaces the twin's result, static_heights.png included (a file run writes)
    assert main(["run", "benchmark-55m", "--spans", "3", "--element-length", "1.0", "--out", str(out),
                 "--overwrite"]) == 0
    assert not (out / "static_heights.png").exists()
    assert "wire" not in pd.read_parquet(out / "statistics.parquet").columns
    plots = tmp_path / "plots"
    assert main(["plot", *twin, "--out", str(plots)]) == 0
    assert sorted(p.name for p in plots.iterdir()) == sorted(OWN_FILE_NAMES)
    assert main(["plot", *twin, "--out", str(plots)]) == 2  # an existing result: refused without --overwrite
    assert main(["plot", *twin, "--out", str(plots), "--overwrite"]) == 0
