"""``warpcat bench``: the NumPy baseline is the same computation as the kernel; the report is complete.

No timing is asserted (performance is measured by the benchmark, not by tests)."""
import json
import math

import numpy as np

from tests.conftest import small_benchmark
from warpcat.bench.numpy_step import NumpyStepper
from warpcat.cli import main
from warpcat.engine import Batch, init_warp, make_stepper
from warpcat.model.system import build_system


def test_numpy_step_follows_the_kernel_trajectory():
    system = build_system(small_benchmark(**{"scenario.precision": "float64"}))
    init_warp()
    batch = Batch([system], "cpu")
    steps = 1500
    make_stepper(batch).advance(0, steps)
    stepper = NumpyStepper(system)
    for _ in range(steps):
        stepper.step()
    u = batch.state.u.numpy()[0]
    assert np.abs(u).max() > 1e-3          # the wire has moved (contact and gravity waves)
    assert np.abs(u - stepper.u).max() < 1e-12
    assert np.allclose(batch.state.py.numpy()[0], stepper.py, rtol=0, atol=1e-12)


def test_bench_quick_report(tmp_path, capsys):
    out, md = tmp_path / "bench.json", tmp_path / "bench.md"
    assert main(["bench", "--quick", "--json", str(out), "--markdown", str(md)]) == 0
    report = json.loads(out.read_text())
    workloads = {r["workload"] for r in report["rows"]}
    assert {"full run", "variant loop", "batch", "spans", "mesh", "long line", "numpy step", "newmark run"} <= workloads
    for r in report["rows"]:
        assert r["runs_per_s"] > 0 and math.isfinite(r["node_steps_per_s"]) and r["peak_host_mib"] > 0
        assert r["extrapolated"] == (r["steps_timed"] < r["steps_full_run"])
    full = next(r for r in report["rows"] if r["workload"] == "full run")
    assert set(full["phases_s"]) == {"statics_s", "compile_s", "dynamics_s", "evaluation_s", "output_s"}
    assert report["warp_version"] and report["device"] == "cpu"
    g = report["growth"]  # fitted cost exponents (values not asserted: no timing in tests)
    assert set(g) == {"full_run_vs_spans", "full_run_vs_element", "step_vs_nodes"}
    assert all(math.isfinite(v) for v in g.values())
    assert md.read_text().count("\n| ") == len(report["rows"]) + 1
    assert "cost growth (fitted exponent, expected)" in md.read_text()
    own = report["own_lines"]  # a sweep of own lines end to end (values not asserted: no timing in tests)
    assert own["variants"] == own["ok"] == 8 and own["run"]["batches_run"] >= 1
    assert 0 < own["run"]["device_busy_fraction"] and "own-lines sweep" in md.read_text()
    ll = report["long_line"]  # the three-section line beside the short one, in the same call
    assert ll["nodes"] > 5 * ll["short_nodes"] and ll["share"] > 0 and "of the short line's" in md.read_text()
    st = report["statics"]  # the statics over worker processes (None with one usable core)
    if st is not None:
        assert st["all_built"] and st["lines"] == 8 and st["workers"] >= 2 and st["speedup"] > 0
        assert f"statics of {st['lines']} distinct lines" in md.read_text()


def test_gpu_block_parts_switch_kernel_parts_off():
    """benchmarks/gpu_block_parts.py switches parts of the block kernels off through the kernel
    factory's flags (BlockParts, wp.static): every part of both schemes is a valid setting, and a
    kernel built with a part switched off does what its name says (here on the CPU: the frozen
    kernel computes every force of the step but leaves the line at rest, the full one moves it)."""
    import importlib.util
    from pathlib import Path

    from warpcat.engine import LayoutOptions
    from warpcat.kernels.parts import BlockParts

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "gpu_block_parts.py"
    spec = importlib.util.spec_from_file_location("gpu_block_parts", path)
    parts = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(parts)
    for scheme in ("element", "node"):
        table = parts.parts(scheme)
        assert table["full"].complete and not table["nodes_only"].pantograph
        for p in table.values():
            assert isinstance(p, BlockParts) and LayoutOptions(block_scheme=scheme, block_parts=p)
    init_warp()
    system = build_system(small_benchmark(**{"scenario.element_length_m": 1.0}))
    moved = {}
    for name in ("full", "frozen"):
        batch = Batch([system], "cpu")
        options = LayoutOptions(block_scheme="element", block_parts=parts.parts("element")[name])
        make_stepper(batch, "block", options).advance(0, 400)
        moved[name] = np.abs(batch.state.u.numpy()).max()
    assert moved["full"] > 1e-4 and moved["frozen"] < 1e-9
