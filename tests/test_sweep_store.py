"""A sweep directory's own files: ``--overwrite`` deletes only what warpcat wrote (and refuses, naming
them, when anything else is there), and the summary counts only the part files that the manifest names
and that belong to this sweep; the others are reported. The directories are made by hand here (no engine)."""
from __future__ import annotations

import json
import warnings
from pathlib import Path

import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from warpcat.cli import main
from warpcat.errors import InputError
from warpcat.io.atomic import write_parquet
from warpcat.sweep import read_summary, read_timeseries
from warpcat.sweep.store import (LOCK, MANIFEST, VARIANTS, SweepDataWarning, prepare_out_dir, summary_part,
                                 sweep_files, timeseries_part)
from tests.conftest import TINY_SWEEP

SHA = "a" * 64


def part(path: Path, batch: int, sha: str = SHA, n: int = 1, timeseries: bool = False) -> None:
    df = pd.DataFrame({"variant": [batch], "pantograph": [0], "status": ["ok"], "mean_N": [100.0 + batch]})
    if timeseries:
        df = pd.DataFrame({"variant": [batch], "pantograph": [0], "time_s": [0.1], "contact_force_N": [1.0]})
    write_parquet(df, path, {"spec_sha256": sha, "batch": batch, "n_variants": n, "kind": "summary"})


def make_sweep(d: Path, batches=(0, 1, 2), done=None, timeseries: bool = False, manifest: bool = True) -> Path:
    """A sweep directory as warpcat writes it: manifest, design, one summary part per batch."""
    d.mkdir(parents=True, exist_ok=True)
    write_parquet(pd.DataFrame({"variant": list(batches), "batch": list(batches)}), d / VARIANTS,
                  {"spec_sha256": SHA, "kind": "variants"})
    done = set(batches) if done is None else set(done)
    for b in done:
        part(summary_part(d, b), b)
        if timeseries:
            part(timeseries_part(d, b), b, timeseries=True)
    if manifest:
        (d / MANIFEST).write_text(json.dumps({
            "format": "warpcat-sweep/1", "spec_sha256": SHA, "timeseries": timeseries,
            "batches": [{"batch": b, "n_variants": 1, "done": b in done, "part": f"summary/part-{b:05d}.parquet"}
                        for b in batches]}))
    return d


def problems_of(read, d):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        df = read(d)
    texts = [str(w.message) for w in caught if issubclass(w.category, SweepDataWarning)]
    assert texts == df.attrs["problems"]
    return df, texts


def test_a_clean_sweep_has_no_problems(tmp_path):
    d = make_sweep(tmp_path / "s", timeseries=True)
    df, problems = problems_of(read_summary, d)
    assert df["variant"].tolist() == [0, 1, 2] and problems == []
    ts, problems = problems_of(read_timeseries, d)
    assert ts["variant"].tolist() == [0, 1, 2] and problems == []


def test_stray_foreign_and_missing_parts_are_reported_not_counted(tmp_path):
    d = make_sweep(tmp_path / "s")
    part(summary_part(d, 7), 7)  # a stray part: no batch 7 in the manifest
    part(summary_part(d, 1), 1, sha="b" * 64)  # a part of another sweep in batch 1's place
    summary_part(d, 2).unlink()  # batch 2 is marked done but its part is gone
    (d / "summary" / "notes.txt").write_text("mine")
    df, problems = problems_of(read_summary, d)
    assert df["variant"].tolist() == [0]
    assert len(problems) == 4, problems
    text = " | ".join(problems)
    assert f"{summary_part(d, 7)}: not a part file that the manifest names (stray or foreign): not counted" in text
    assert f"{d}/summary/notes.txt: not a part file that the manifest names" in text
    assert f"{summary_part(d, 1)}: a part of another sweep (spec sha256 bbbbbbbbbbbb…, the manifest's " \
           "aaaaaaaaaaaa…): not counted" in text
    assert f"{summary_part(d, 2)}: missing, though the manifest marks batch 2 done" in text


def test_a_part_of_another_batch_size_and_a_directory_without_manifest(tmp_path):
    d = make_sweep(tmp_path / "s")
    part(summary_part(d, 0), 0, n=5)
    df, problems = problems_of(read_summary, d)
    assert df["variant"].tolist() == [1, 2]
    assert problems == [f"{summary_part(d, 0)}: holds batch 0 with 5 variant(s), the manifest's batch 0 has 1: "
                        "not counted"]
    (d / MANIFEST).unlink()
    df, problems = problems_of(read_summary, d)
    assert df.empty and problems == [f"{d}: no readable manifest.json: its 3 summary part file(s) are not counted "
                                     "(they cannot be checked against a sweep)"]


def test_a_batch_not_yet_done_is_no_problem(tmp_path):
    d = make_sweep(tmp_path / "s", done=[0])
    df, problems = problems_of(read_summary, d)
    assert df["variant"].tolist() == [0] and problems == []


FOREIGN = ["notes.md", "summary/extra.parquet", "summary/part-00009.parquet", "timeseries/batch=0/x.csv",
           "plots/fig.png", "empty/"]


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(foreign=st.lists(st.sampled_from(FOREIGN), max_size=3, unique=True), manifest=st.booleans(),
       timeseries=st.booleans(), lock=st.booleans())
def test_overwrite_deletes_only_what_warpcat_wrote(tmp_path_factory, foreign, manifest, timeseries, lock):
    d = make_sweep(tmp_path_factory.mktemp("o") / "s", timeseries=timeseries, manifest=manifest)
    (d / "summary" / ".part-00003.parquet.x1.tmp").write_text("a crashed write")
    if lock:
        (d / LOCK).write_text("{}")
    for rel in foreign:
        p = d / rel
        if rel.endswith("/"):
            p.mkdir(parents=True, exist_ok=True)
        else:
            p.parent.mkdir(parents=True, exist_ok=True)
            if rel.endswith(".parquet"):
                part(p, 9, sha="c" * 64)
            else:
                p.write_text("foreign")
    before = sorted(p.relative_to(d).as_posix() for p in d.rglob("*"))
    own, found = sweep_files(d)
    assert sorted(found) == sorted(foreign)
    if foreign:
        with pytest.raises(InputError) as info:
            prepare_out_dir(d, resume=False, overwrite=True)
        assert info.value.field == "out_dir" and "only deletes what warpcat wrote" in info.value.allowed
        assert all(f in info.value.allowed for f in foreign) and "nothing was deleted" in info.value.allowed
        assert sorted(p.relative_to(d).as_posix() for p in d.rglob("*")) == before
    else:
        assert prepare_out_dir(d, resume=False, overwrite=True) is None
        assert [p.name for p in d.iterdir()] == ([LOCK] if lock else [])


def test_the_cli_names_what_overwrite_would_not_delete(tmp_path, capsys):
    spec = tmp_path / "tiny.toml"
    spec.write_text(TINY_SWEEP)
    d = make_sweep(tmp_path / "s")
    (d / "summary" / "my-notes.txt").write_text("keep")
    assert main(["sweep", str(spec), "--out", str(d), "--overwrite", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"error: <command line>: --out = '{d}': --overwrite only deletes what warpcat wrote; this directory also " \
           "holds summary/my-notes.txt, which it did not write (nothing was deleted)" in err, err
    assert (d / "summary" / "my-notes.txt").read_text() == "keep" and summary_part(d, 0).is_file()
    assert not (d / LOCK).exists()


def test_the_cli_prints_the_problems_as_warnings(tmp_path, capsys):
    d = make_sweep(tmp_path / "s")
    part(summary_part(d, 7), 7)
    assert main(["report", str(d), "--out", str(tmp_path / "r")]) in (0, 1, 2)
    err = capsys.readouterr().err
    assert f"warning: {summary_part(d, 7)}: not a part file that the manifest names" in err, err
