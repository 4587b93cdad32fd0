"""The command line: exit codes, messages, files."""
import json

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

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
