"""benchmarks/multi_gpu_sweep.py (issue 9) on the CPU: two worker processes against one, a tiny line."""
import importlib.util
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks" / "multi_gpu_sweep.py"


def _script_module():
    spec = importlib.util.spec_from_file_location("multi_gpu_sweep", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _own_tracebacks(stderr: str) -> list[str]:
    """The tracebacks in ``stderr`` with a frame in warpcat's own code (the package or the script). Dask
    may log, while a cluster shuts down, a worker's failed heartbeat with a traceback of its own comm
    internals only ("Failed to communicate with scheduler during heartbeat"): not a failure of the run."""
    blocks = stderr.split("Traceback (most recent call last):")[1:]
    return [b for b in blocks if re.search(r'File "[^"]*(/warpcat/|multi_gpu_sweep\.py)', b)]


def test_cpu_workers_give_the_same_summary(tmp_path):
    pytest.importorskip("dask.distributed")
    out = tmp_path / "mg"
    cmd = [sys.executable, str(SCRIPT), "--device-kind", "cpu", "--gpus", "1,2", "--variants", "4",
           "--spans", "3", "--element-length", "1.0", "--batch-size", "1", "--quiet", "--out", str(out)]
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    assert _own_tracebacks(r.stderr) == [], r.stderr[-3000:]
    doc = json.loads((out / "multi_gpu_sweep.json").read_text())
    assert doc["device_kind"] == "cpu" and doc["variants"] == 4 and doc["batches"] == 4
    runs = {r["workers"]: r for r in doc["runs"]}
    assert sorted(runs) == [1, 2]
    for run in runs.values():
        assert run["variants"] == 4 and run["complete"] and run["status_counts"] == {"ok": 4}
        assert run["wall_s"] > 0 and run["variants_per_s"] > 0 and run["efficiency"] > 0
        assert all(info["WARPCAT_CPU_THREADS"] == "1" for info in run["pinning"].values())
    assert runs[1]["baseline"] and runs[1]["efficiency"] == pytest.approx(1.0)
    assert len(runs[2]["batches_per_worker"]) == 2  # both workers ran batches
    cmp_ = runs[2]["comparison"]
    assert cmp_["equal"] and cmp_["rows"] == 4 and cmp_["float_columns"] > 10
    assert cmp_["max_rel_diff"] <= doc["tolerance_rel"]
    assert doc["all_equal"]
    md = (out / "multi_gpu_sweep.md").read_text()
    assert "| 2 | 2 (1/group) | 4 | 4 |" in md
    assert "variants/s" in r.stdout  # the table on stdout


def test_too_few_gpus_is_a_clear_error(tmp_path):
    r = subprocess.run([sys.executable, str(SCRIPT), "--gpus", "1,512", "--variants", "4", "--out", str(tmp_path)],
                       cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 2
    assert "--gpus 1,512" in r.stderr and "512 GPUs" in r.stderr and "visible" in r.stderr
    assert "Traceback" not in r.stderr


def test_compare_summaries_finds_a_difference():
    mg = _script_module()
    a = pd.DataFrame({"variant": [1, 0], "pantograph": [0, 0], "mean_N": [120.0, 110.0], "std_N": [np.nan, 30.0],
                      "status": ["ok", "ok"]})
    b = a.iloc[::-1].reset_index(drop=True)  # other row order: the same summary
    same = mg.compare_summaries(a, b)
    assert same["equal"] and same["identical"] and same["max_rel_diff"] == 0.0
    c = b.copy()
    c.loc[0, "mean_N"] = 110.0 * (1 + 1e-9)
    near = mg.compare_summaries(a, c)
    assert near["equal"] and not near["identical"] and 0 < near["max_rel_diff"] < 1e-6
    c.loc[0, "mean_N"] = 110.1
    far = mg.compare_summaries(a, c)
    assert not far["equal"] and "mean_N" in far["mismatches"][0]
    d = b.copy()
    d.loc[1, "status"] = "unstable"
    assert not mg.compare_summaries(a, d)["equal"]
    assert mg.grid_shape(100_000) == (250, 400) and mg.grid_shape(7) == (1, 7)
