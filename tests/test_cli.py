"""The command line: exit codes, messages, files."""
import json

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from warpcat.cli import main


def test_statics_json(tmp_path, capsys):
    out = tmp_path / "s.json"
    assert main(["statics", "benchmark-55m", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert len(doc["dropper_lengths_m"]) == 10 and len(doc["dropper_lengths_m"][4]) == 9
    assert abs(doc["dropper_lengths_m"][4][0] - 1.015) < 2e-3
    assert "contact_wire" in doc["static_heights_m"]


def test_run_writes_parquet_with_metadata(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "en50318-2002", "--speed", "250", "--element-length", "1.0", "--out", str(out)]) == 0
    df = pd.read_parquet(out / "contact.parquet")
    assert {"time_s", "x_m", "contact_force_N", "head_z_m"} <= set(df.columns)
    meta = pq.read_schema(out / "contact.parquet").metadata
    assert meta[b"warpcat.case"] == b"en50318-2002"
    stats = pd.read_parquet(out / "statistics.parquet")
    assert len(stats) == 1 and 80 < stats["mean_N"].iloc[0] < 160
    assert not list(out.glob(".*.tmp"))  # atomic writes leave no temporaries
    # --layout picks the kernels, not the result: the variant loop writes the same contact force
    other = tmp_path / "variant"
    assert main(["run", "en50318-2002", "--speed", "250", "--element-length", "1.0", "--out", str(other),
                 "--layout", "variant"]) == 0
    assert np.array_equal(pd.read_parquet(other / "contact.parquet")["contact_force_N"], df["contact_force_N"])


def test_bad_input_exits_2_with_one_message(tmp_path, capsys):
    assert main(["statics", "no-such-case"]) == 2
    err = capsys.readouterr().err
    assert "no-such-case" in err and "Traceback" not in err
    bad = tmp_path / "bad.toml"
    from importlib.resources import files

    text = files("warpcat").joinpath("cases", "benchmark-55m.toml").read_text()
    bad.write_text(text.replace("tension_N = 22000.0", "tension_N = -22000.0", 1))
    assert main(["run", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "catenary.contact_wire.tension_N" in err and "-22000" in err
    assert not (tmp_path / "o").exists()


def test_speed_above_wave_speed_exits_2(tmp_path, capsys):
    assert main(["run", "benchmark-55m", "--speed", "600", "--out", str(tmp_path / "o")]) == 2
    assert "speed_kmh" in capsys.readouterr().err


def test_unknown_device_exits_2(tmp_path, capsys):
    argv = ["run", "en50318-2002", "--device", "cuda:7", "--element-length", "1.0", "--out", str(tmp_path / "o")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "device" in err and "cuda:7" in err and "cpu" in err


def test_verify_passes_and_writes_json(tmp_path, capsys):
    out = tmp_path / "v.json"
    assert main(["verify", "--json", str(out)]) == 0
    rows = json.loads(out.read_text())
    assert len(rows) >= 12 and all(r["passed"] for r in rows)


# --------------------------------------------------------------------------------------------------
# What-ifs on the command line: --set PATH=VALUE and --spans N
# --------------------------------------------------------------------------------------------------


def test_set_changes_the_case_as_the_file_would(tmp_path, capsys):
    import warpcat
    from tests.conftest import small_benchmark

    out = tmp_path / "s.json"
    argv = ["statics", "benchmark-55m", "--spans", "3", "--set", "scenario.element_length_m=0.5",
            "--set", "catenary.contact_wire.tension_N=20000", "--set", "catenary.droppers.clamp_mass_kg=0.2",
            "--json", str(out)]
    assert main(argv) == 0
    doc = json.loads(out.read_text())
    st = warpcat.statics(small_benchmark(**{"catenary.contact_wire.tension_N": 20000.0,
                                            "catenary.droppers.clamp_mass_kg": 0.2}))
    assert np.array_equal(np.concatenate(doc["dropper_lengths_m"]), st.dropper_lengths_m)
    assert len(doc["dropper_lengths_m"]) == 3 and doc["dropper_rows"] == [{"wire": 0, "span": s} for s in (1, 2, 3)]


def test_set_takes_lists_and_bare_words(tmp_path, capsys):
    out = tmp_path / "show.json"
    argv = ["show", "en50318-2002", "--set", "catenary.wire_ends=anchored",
            "--set", 'pantograph.name="my pantograph"', "--set", "catenary.droppers.positions_m=[4.5, 10.0]",
            "--set", "catenary.presag.midspan_m=0.0", "--set", "scenario.element_length_m=1.0", "--json", str(out)]
    assert main(argv) == 0
    values = json.loads(out.read_text())["values"]
    assert values["catenary.wire_ends"] == {"value": "anchored", "origin": "set"}
    assert values["pantograph.name"]["value"] == "my pantograph"
    assert values["catenary.droppers.positions_m"] == {"value": [4.5, 10.0], "origin": "set"}


def test_set_bad_path_exits_2_naming_it(capsys):
    assert main(["statics", "benchmark-55m", "--set", "catenary.contact_wire.tension_kN=20"]) == 2
    err = capsys.readouterr().err
    assert "catenary.contact_wire.tension_kN" in err and "did you mean 'tension_N'" in err
    assert "with --set catenary.contact_wire.tension_kN=20" in err and "Traceback" not in err
    assert main(["statics", "benchmark-55m", "--set", "catenary.contact_wire.tension_N.x=20"]) == 2
    assert "is a value, not a table" in capsys.readouterr().err


@pytest.mark.parametrize("item, field, allowed", [
    ("catenary.droppers.positions_m=[4.5, 10.0", "--set catenary.droppers.positions_m", "not a TOML value"),
    ("catenary.contact_wire.tension_N=", "--set catenary.contact_wire.tension_N", "empty value"),
    ("catenary.contact_wire.tension_N=2e", "--set catenary.contact_wire.tension_N", "not a TOML value"),
    ("catenary.contact_wire.tension_N", "--set", "PATH=VALUE"),
    ("=20000", "--set", "PATH=VALUE"),
])
def test_set_bad_item_exits_2(capsys, item, field, allowed):
    assert main(["show", "benchmark-55m", "--set", item]) == 2
    err = capsys.readouterr().err
    assert f"<command line>: {field} = " in err and allowed in err, err


def test_set_value_is_checked_like_the_file(capsys):
    assert main(["show", "benchmark-55m", "--set", "catenary.contact_wire.tension_N=-5"]) == 2
    err = capsys.readouterr().err
    assert "catenary.contact_wire.tension_N = -5: must be > 0" in err and "benchmark-55m" in err
    assert main(["show", "benchmark-55m", "--set", "catenary.spans=x1"]) == 2  # a bare word, not an integer
    assert "catenary.spans = 'x1': expected an integer" in capsys.readouterr().err
    assert main(["show", "benchmark-55m", "--set", "scenario.speed_kmh=1", "--set", "scenario.speed_kmh=2"]) == 2
    assert "given twice" in capsys.readouterr().err
    assert main(["run", "benchmark-55m", "--element-length", "1", "--set", "scenario.element_length_m=1",
                 "--out", "unused"]) == 2
    assert "also set by a flag" in capsys.readouterr().err


@pytest.mark.parametrize("command", [["run", "--out", "o"], ["plot", "--out", "o"], ["statics"], ["validate"],
                                     ["show"], ["validate", "--sensitivity"]])
def test_every_case_command_takes_set_and_spans(tmp_path, capsys, command):
    """A bad --set or --spans is refused before any work (no simulation, no output)."""
    argv = [command[0], "benchmark-55m", *command[1:]]
    argv = [str(tmp_path / a) if a == "o" else a for a in argv]
    assert main(argv + ["--set", "catenary.no_such_key=1"]) == 2
    assert "catenary.no_such_key" in capsys.readouterr().err
    assert main(argv + ["--spans", "0"]) == 2
    assert "--spans = 0" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_spans_keeps_or_moves_the_analysis_window(tmp_path, capsys):
    out = tmp_path / "show.json"

    def shown(*extra):
        assert main(["show", "benchmark-55m", "--set", "scenario.element_length_m=1.0", "--json", str(out),
                     "--overwrite", *extra]) == 0  # the same file each time: replaced
        values = json.loads(out.read_text())["values"]
        return values["catenary.spans"]["value"], values["evaluation.analysis_spans"]["value"]

    assert shown("--spans", "8") == (8, [5, 6])          # the window fits: kept
    assert "note" not in capsys.readouterr().err
    assert shown("--spans", "4") == (4, [2, 3])          # moved to the central spans, width kept
    err = capsys.readouterr().err
    assert "note: --spans 4: evaluation.analysis_spans = [5, 6] does not fit" in err and "[2, 3]" in err
    assert shown("--spans", "3") == (3, [2, 2])          # narrowed to leave a span at each end
    assert shown("--spans", "3", "--set", "evaluation.analysis_spans=[1, 3]") == (3, [1, 3])  # as given
    assert main(["show", "benchmark-55m", "--spans", "3", "--set", "catenary.spans=3"]) == 2
    assert "not together with --set catenary.spans" in capsys.readouterr().err


def test_central_window():
    from warpcat.cli.common import _central_window

    assert _central_window(5, 6, 10) == (5, 6)
    assert _central_window(5, 6, 3) == (2, 2)
    assert _central_window(7, 13, 10) == (2, 8)
    assert _central_window(1, 1, 1) == (1, 1)
    assert _central_window(5, 6, 2) == (1, 1)


def test_run_with_set_and_spans(tmp_path, capsys):
    out, base = tmp_path / "run", tmp_path / "base"
    argv = ["run", "benchmark-55m", "--spans", "3", "--set", "scenario.element_length_m=1.0", "--speed", "250"]
    assert main(argv + ["--set", "pantograph.static_force_N=90", "--out", str(out)]) == 0
    assert main(argv + ["--out", str(base)]) == 0
    contact = pd.read_parquet(out / "contact.parquet")
    assert contact["x_m"].max() <= 3 * 55.0 + 1e-9
    meta = pq.read_schema(out / "contact.parquet").metadata
    assert meta[b"warpcat.element_length_m"] == b"1.0"
    # the mean contact force follows the static uplift force: 20 N more with 90 N instead of the file's 70 N
    more = pd.read_parquet(out / "statistics.parquet")["mean_N"].iloc[0]
    less = pd.read_parquet(base / "statistics.parquet")["mean_N"].iloc[0]
    assert abs(more - less - 20.0) < 3.0
