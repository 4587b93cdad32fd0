"""``warpcat run``'s complete outputs: the filtered force beside the raw one, the criteria verdicts with
margins, the figures, and the CSV copies of ``--csv``."""
import math

import numpy as np
import pandas as pd
import pytest

from warpcat.analysis.criteria import CRITERIA
from warpcat.analysis.verdicts import verdict_table, verdicts_text
from warpcat.cli import main

SMALL = ["run", "benchmark-55m", "--spans", "3", "--element-length", "1", "--speed", "250"]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "r"
    assert main(SMALL + ["--csv", "--out", str(out)]) == 0
    return out


def test_run_writes_tables_csv_copies_and_figures(run_dir):
    names = sorted(p.name for p in run_dir.iterdir())
    assert names == sorted(["contact.parquet", "uplift.parquet", "droppers.parquet", "statistics.parquet",
                            "contact.csv", "uplift.csv", "droppers.csv", "statistics.csv",
                            "contact_force.png", "uplift.png", "head_trajectory.png"])
    for table in ("contact", "uplift", "droppers", "statistics"):
        pq_df = pd.read_parquet(run_dir / f"{table}.parquet")
        csv_df = pd.read_csv(run_dir / f"{table}.csv")
        assert list(csv_df.columns) == list(pq_df.columns) and len(csv_df) == len(pq_df)
    for png in ("contact_force.png", "uplift.png", "head_trajectory.png"):
        assert (run_dir / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_contact_holds_the_filtered_force_the_statistics_use(run_dir):
    contact = pd.read_parquet(run_dir / "contact.parquet")
    stats = pd.read_parquet(run_dir / "statistics.parquet").iloc[0]
    assert {"contact_force_N", "contact_force_filtered_N"} <= set(contact.columns)
    # the analysis window, spans 2..2 of 55 m: the filtered force's mean and deviation are the statistics
    win = contact[(contact["x_m"] >= 55.0) & (contact["x_m"] <= 110.0)]
    assert win["contact_force_filtered_N"].notna().all()
    assert abs(win["contact_force_filtered_N"].mean() - stats["mean_N"]) < 1.0
    assert abs(win["contact_force_filtered_N"].std() - stats["std_N"]) < 1.0
    # filtered: smoother than the raw force
    assert np.diff(win["contact_force_filtered_N"]).std() < np.diff(win["contact_force_N"]).std()


def test_run_prints_verdicts_with_margins(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(SMALL + ["--no-figures", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    stats = pd.read_parquet(out / "statistics.parquet").iloc[0]
    assert "EN 50367 criterion" in text and "all criteria" in text
    for c in CRITERIA:
        word = "pass" if stats[c.pass_column] else "FAIL"
        assert f"{word} {stats[c.margin_column]:+.1f}" in text, c.key
    assert not any(p.suffix in (".png", ".csv") for p in out.iterdir())


def test_run_overwrites_its_own_csv_and_figures(run_dir, tmp_path, capsys):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(run_dir, out)
    assert main(SMALL + ["--no-figures", "--out", str(out)]) == 2  # a result there: refused without --overwrite
    assert main(SMALL + ["--no-figures", "--overwrite", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(["contact.parquet", "uplift.parquet", "droppers.parquet",
                                                            "statistics.parquet"])


def _row(**over):
    row = {"variant": 0, "pantograph": 0, "crit_all_pass": False, "crit_stat_max_speed_in_scope": True}
    for c in CRITERIA:
        row[c.pass_column], row[c.margin_column] = True, 1.25
    row.update(over)
    return row


def test_verdict_table_words_and_margins():
    stats = pd.DataFrame([_row(crit_std_pass=False, crit_std_margin_N=-3.04),
                          _row(pantograph=1, crit_uplift_pass=False, crit_uplift_margin_mm=math.nan)])
    table = verdict_table(stats)
    assert list(table.columns) == ["pantograph 0", "pantograph 1"]
    assert table.loc["σ < 0.3·Fm", "pantograph 0"] == "FAIL -3.0 N"
    assert table.loc["uplift ≤ 120 mm", "pantograph 1"] == "FAIL (no value)"
    assert table.loc["loss of contact ≤ 0.2 %", "pantograph 0"] == "pass +1.2 %"
    assert table.loc["all criteria", "pantograph 1"] == "FAIL"
    assert "note" not in verdicts_text(stats)
    assert "230 km/h" in verdicts_text(pd.DataFrame([_row(crit_stat_max_speed_in_scope=False)]))


def test_verdict_table_names_variants_when_several():
    table = verdict_table(pd.DataFrame([_row(), _row(variant=1)]))
    assert list(table.columns) == ["variant 0, pantograph 0", "variant 1, pantograph 0"]


def test_plot_takes_pantographs(tmp_path, monkeypatch, capsys):
    import warpcat.plotting

    seen = []
    monkeypatch.setattr(warpcat.plotting, "plot_case", lambda case, *a, **k: seen.append(case) or [])
    assert main(["plot", "benchmark-55m", "--spans", "3", "--pantographs", "2", "--out", str(tmp_path / "p")]) == 0
    assert seen[0].scenario.pantographs == 2
    assert main(["plot", "benchmark-55m", "--pantographs", "0", "--out", str(tmp_path / "q")]) == 2
    assert "--pantographs" in capsys.readouterr().err
