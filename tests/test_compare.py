"""``warpcat compare A B``: runs, sweeps and validation JSONs side by side, the overlay figure, refusals."""
import json

import pandas as pd
import pytest

from warpcat.cli import main

from .conftest import TINY_SWEEP

RUN = ["run", "benchmark-55m", "--spans", "3", "--element-length", "1", "--speed", "250", "--no-figures"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("cmp")
    a, b = base / "a", base / "b"
    assert main(RUN + ["--out", str(a)]) == 0
    assert main(RUN + ["--set", "pantograph.static_force_N=90", "--out", str(b)]) == 0
    return a, b


def _table(text: str) -> dict:
    """statistic -> (A, B, difference) of a printed two-run comparison."""
    out = {}
    for line in text.splitlines():
        f = line.split()
        if len(f) == 7 and f[0] == "0":
            out[f[1]] = tuple(float(v) for v in f[3:6])
    return out


def test_two_runs_side_by_side_with_overlay(runs, tmp_path, capsys):
    a, b = runs
    fig = tmp_path / "overlay.png"
    capsys.readouterr()
    assert main(["compare", str(a), str(b), "--figure", str(fig)]) == 0
    rows = _table(capsys.readouterr().out)
    sa = pd.read_parquet(a / "statistics.parquet").iloc[0]
    sb = pd.read_parquet(b / "statistics.parquet").iloc[0]
    assert rows["mean_N"][:2] == (round(sa["mean_N"], 2), round(sb["mean_N"], 2))
    assert abs(rows["mean_N"][2] - 20.0) < 3.0  # 90 N instead of 70 N static force
    assert fig.read_bytes()[:4] == b"\x89PNG"
    assert main(["compare", str(a), str(b), "--figure", str(fig)]) == 2  # exists: --overwrite needed
    assert "--overwrite" in capsys.readouterr().err
    assert main(["compare", str(a), str(b), "--figure", str(fig), "--overwrite"]) == 0


def _validation_json(path, stats, speed):
    from warpcat.validate import STATS

    rows = [{"case": "benchmark-55m", "speed_kmh": speed, "pantograph": "single", "statistic": label, "unit": unit,
             "value": float(stats[col]) + 1.0, "reference": None, "kind": "info", "passed": None}
            for _, col, unit, label in STATS]
    rows.append({"case": "x", "speed_kmh": speed, "pantograph": "single", "statistic": "uplift vs measured at 250",
                 "unit": "mm", "value": 1.0, "reference": 2.0, "kind": "measured", "passed": None})
    path.write_text(json.dumps(rows))
    return path


def test_run_against_validation_json(runs, tmp_path, capsys):
    a, _ = runs
    stats = pd.read_parquet(a / "statistics.parquet").iloc[0]
    v = _validation_json(tmp_path / "v.json", stats, 250.0)
    capsys.readouterr()
    assert main(["compare", str(a), str(v)]) == 0
    text = capsys.readouterr().out
    assert "(validation)" in text and "max_uplift_mm" in text
    diffs = [float(line.split()[-2]) for line in text.splitlines() if line.split()[:1] == ["0"]]
    assert len(diffs) == 8 and all(abs(d - 1.0) < 1e-6 for d in diffs)  # the 8 statistics of validate
    other = _validation_json(tmp_path / "w.json", stats, 300.0)
    assert main(["compare", str(a), str(other)]) == 2
    err = capsys.readouterr().err
    assert "none match" in err and "300" in err and "250" in err


def test_two_sweeps_summarised(tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text(TINY_SWEEP + '[[axes]]\npath = "scenario.speed_kmh"\nvalues = [200.0, 250.0]\n')
    assert main(["sweep", str(spec), "--out", str(tmp_path / "s1"), "--quiet"]) == 0
    assert main(["sweep", str(spec), "--out", str(tmp_path / "s2"), "--quiet"]) == 0
    capsys.readouterr()
    assert main(["compare", str(tmp_path / "s1"), str(tmp_path / "s2")]) == 0
    text = capsys.readouterr().out
    assert "(sweep)" in text and "largest_difference" in text
    mean_line = next(line for line in text.splitlines() if line.split()[:1] == ["mean_N"])
    assert mean_line.split()[2] == "2" and float(mean_line.split()[4]) == 0.0  # 2 variants, identical
    assert main(["compare", str(tmp_path / "s1"), str(tmp_path / "s2"), "--figure", str(tmp_path / "f.png")]) == 2
    assert "only for two run directories" in capsys.readouterr().err


def test_neither_run_nor_sweep_exits_2(runs, tmp_path, capsys):
    a, _ = runs
    (tmp_path / "empty").mkdir()
    for other, why in ((tmp_path / "empty", "without statistics.parquet"), (tmp_path / "nope", "does not exist"),
                       (a / "statistics.parquet", "not a .json")):
        assert main(["compare", str(a), str(other)]) == 2
        err = capsys.readouterr().err
        assert "B = " in err and str(other) in err and why in err and "run directory" in err
    bad = tmp_path / "bad.json"
    bad.write_text('{"about": 1}')
    assert main(["compare", str(bad), str(a)]) == 2
    assert "A = " in capsys.readouterr().err
