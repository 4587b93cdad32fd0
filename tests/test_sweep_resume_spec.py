"""``--resume`` compares the parsed spec, not its bytes, and a refusal says what changed."""
import shutil

import pytest

from warpcat.cli import main
from warpcat.sweep.spec import parse_sweep
from warpcat.sweep.specdiff import spec_changes, spec_sha256
from warpcat.sweep.store import summary_part

from .conftest import TINY_SWEEP

SPEC = TINY_SWEEP + """[execution]
max_batch_size = 1
[[axes]]
path = "scenario.speed_kmh"
values = [200.0, 250.0]
"""
# the same sweep: other comments, blank lines, key order, spacing and number spelling
REFORMATTED = """# a tiny sweep, reformatted
[sweep]
base = 'benchmark-55m'   # the base

[fixed]
scenario.element_length_m = 1.0
catenary.spans = 3
evaluation.analysis_spans = [ 2, 2 ]

[execution]
max_batch_size = 1

[[axes]]
values = [2.0e2, 250.0]
path = "scenario.speed_kmh"
"""


def test_formatting_does_not_change_the_hash_but_a_value_does():
    assert parse_sweep(SPEC).sha256 == parse_sweep(REFORMATTED).sha256
    assert parse_sweep(SPEC).sha256 != parse_sweep(SPEC.replace("250.0", "260.0")).sha256
    assert spec_sha256({"a": 1}) != spec_sha256({"a": 1.0})  # a type is content
    assert spec_changes(SPEC, REFORMATTED) == []
    assert spec_changes(SPEC, SPEC.replace("max_batch_size = 1", "")) == ["execution.max_batch_size: 1 -> (absent)"]
    assert spec_changes(SPEC, SPEC.replace("catenary.spans = 3", "catenary.spans = 4")) == \
        ["fixed.catenary.spans: 3 -> 4"]


@pytest.fixture(scope="module")
def interrupted(tmp_path_factory):
    """A sweep of two batches with its second part missing (as an interrupted run leaves it)."""
    d = tmp_path_factory.mktemp("resume")
    (d / "s.toml").write_text(SPEC)
    assert main(["sweep", str(d / "s.toml"), "--out", str(d / "out"), "--quiet"]) == 0
    summary_part(d / "out", 1).unlink()
    return d


def test_resume_accepts_a_reformatted_spec(interrupted, tmp_path, capsys):
    out = tmp_path / "out"
    shutil.copytree(interrupted / "out", out)
    (tmp_path / "s.toml").write_text(REFORMATTED)
    done = summary_part(out, 0).stat().st_mtime_ns
    assert main(["sweep", str(tmp_path / "s.toml"), "--out", str(out), "--resume", "--quiet"]) == 0
    assert summary_part(out, 1).is_file()
    assert summary_part(out, 0).stat().st_mtime_ns == done  # the complete batch is kept, not recomputed


def test_resume_refusal_names_the_changed_keys(interrupted, tmp_path, capsys):
    out = tmp_path / "out"
    shutil.copytree(interrupted / "out", out)
    changed = tmp_path / "s.toml"
    changed.write_text(SPEC.replace("250.0", "260.0").replace("max_batch_size = 1", "max_batch_size = 2"))
    capsys.readouterr()
    assert main(["sweep", str(changed), "--out", str(out), "--resume", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "the spec changed" in err and "axes[0].values: [200.0, 250.0] -> [200.0, 260.0]" in err
    assert "execution.max_batch_size: 1 -> 2" in err and "--overwrite" in err
    # the base case: a [fixed] override changes it too, and the message says so
    base = tmp_path / "b.toml"
    base.write_text(SPEC.replace("scenario.element_length_m = 1.0", "scenario.element_length_m = 0.5"))
    assert main(["sweep", str(base), "--out", str(out), "--resume", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "fixed.scenario.element_length_m: 1.0 -> 0.5" in err and "the base case 'benchmark-55m'" in err


def test_resume_of_a_sweep_hashed_by_its_bytes_says_so(interrupted, tmp_path, capsys):
    """A directory of an earlier warpcat (spec_sha256 of the text's bytes) with the same spec content."""
    import hashlib
    import json

    out = tmp_path / "out"
    shutil.copytree(interrupted / "out", out)
    man = json.loads((out / "manifest.json").read_text())
    man["spec_sha256"] = hashlib.sha256(SPEC.encode()).hexdigest()
    (out / "manifest.json").write_text(json.dumps(man))
    (tmp_path / "s.toml").write_text(SPEC)
    capsys.readouterr()
    assert main(["sweep", str(tmp_path / "s.toml"), "--out", str(out), "--resume", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "made by an earlier warpcat, which identified a spec by its bytes" in err and "--overwrite" in err
