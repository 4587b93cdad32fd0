"""The statics of many lines over worker processes (warpcat.model.parallel.StaticsPool): the same
systems bit for bit as in the process, the same errors, the same sweep results, a fallback when a
worker dies, and the argument checks of --statics-workers."""
import dataclasses
import os

import numpy as np
import pandas as pd
import pytest

import warpcat.model.parallel as parallel
from warpcat.model.parallel import MIN_LINES, StaticsPool, build_one
from tests.conftest import TINY_SWEEP, small_benchmark

pytestmark = pytest.mark.skipif(not parallel.POOL_AVAILABLE, reason="statics worker processes need fork (Linux)")


def _equal(a, b, where="system") -> None:
    """Every field of two systems (dataclasses, arrays, tuples, numbers) equal, bit for bit."""
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        assert type(a) is type(b), where
        for f in dataclasses.fields(a):
            _equal(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b, equal_nan=True), where
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for k, (x, y) in enumerate(zip(a, b)):
            _equal(x, y, f"{where}[{k}]")
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            _equal(a[k], b[k], f"{where}[{k!r}]")
    else:
        assert a == b or (a != a and b != b), where  # NaN equals NaN here


def _cases(n_lines: int, extra: dict = ()) -> dict:
    base = small_benchmark(**{"scenario.element_length_m": 1.0})
    cases = {v: base.with_overrides({"catenary.contact_wire.tension_N": 16000.0 + 1000.0 * v})
             for v in range(n_lines)}
    cases[n_lines] = cases[0].with_overrides({"scenario.speed_kmh": 250.0})  # shares line 0
    cases.update(extra)
    return cases


def test_pool_builds_the_same_systems_and_errors_as_the_process():
    bad = small_benchmark(**{"scenario.element_length_m": 1.0, "scenario.time_step_s": 1.0})  # above the stable step
    cases = _cases(MIN_LINES, {99: bad})
    with StaticsPool(2) as pool:
        got = pool.build(cases)
        assert pool._executor is not None  # MIN_LINES distinct lines: built by the workers
    assert list(got) == list(cases)  # in the order of the batch
    for vid, case in cases.items():
        want = build_one(case)
        assert got[vid][1:] == want[1:]
        if want[0] is None:
            assert got[vid][0] is None and want[1] == "invalid_input" and "time_step_s" in want[2]
        else:
            _equal(got[vid][0], want[0])
    line = {id(got[v][0].line) for v in (0, MIN_LINES)}
    assert len(line) == 1  # the variants of one line come from one task and share its arrays


def test_few_lines_are_built_in_the_process_and_bad_worker_counts_are_refused():
    cases = _cases(MIN_LINES - 1)
    with StaticsPool(2) as pool:
        got = pool.build(cases)
        assert pool._executor is None  # no process was started
    for vid, case in cases.items():
        _equal(got[vid][0], build_one(case)[0])
    for bad in (1, 0, True, 2.0):
        with pytest.raises(ValueError):
            StaticsPool(bad)


def _die(items):
    os._exit(3)


def test_a_dead_worker_gives_a_warning_and_the_same_systems_from_the_process(monkeypatch, capsys):
    import multiprocessing

    monkeypatch.setattr(parallel, "_build_task", _die)  # the forked workers inherit it
    cases = _cases(MIN_LINES)
    with StaticsPool(2) as pool:
        got = pool.build(cases)
        assert "statics worker process died" in capsys.readouterr().err
        pool.build(cases)  # given up for the rest of the sweep: no process started again, no second warning
        assert pool._executor is None and capsys.readouterr().err == ""
    assert not multiprocessing.active_children()
    for vid, case in cases.items():
        _equal(got[vid][0], build_one(case)[0])


def _sweep(tmp_path):
    spec = tmp_path / "own_lines.toml"
    spec.write_text(TINY_SWEEP + """[[axes]]
path = "catenary.contact_wire.tension_N"
start = 16000.0
stop = 27000.0
count = 12
[execution]
max_batch_size = 24
""")
    return spec


def test_a_sweep_gives_the_same_summary_with_and_without_statics_workers(tmp_path):
    from warpcat.sweep import run_sweep

    spec = _sweep(tmp_path)
    a = run_sweep(spec, tmp_path / "pool", progress=False, statics_workers=2)
    b = run_sweep(spec, tmp_path / "one", progress=False, statics_workers=1)
    assert len(a) == 12 and (a["status"] == "ok").all()
    pd.testing.assert_frame_equal(a, b)


@pytest.mark.parametrize("value", [0, -2, True, 1.5])
def test_bad_statics_workers_are_refused_by_the_api(tmp_path, value):
    from warpcat.errors import InputError
    from warpcat.sweep import run_sweep

    with pytest.raises(InputError, match="statics_workers"):
        run_sweep(_sweep(tmp_path), tmp_path / "o", progress=False, statics_workers=value)
    assert not (tmp_path / "o").exists()


def test_cli_statics_workers_zero_exits_2_naming_the_flag(tmp_path, capsys):
    from warpcat.cli import main

    assert main(["sweep", str(_sweep(tmp_path)), "--out", str(tmp_path / "o"), "--statics-workers", "0"]) == 2
    assert "--statics-workers = 0" in capsys.readouterr().err


def test_a_task_that_cannot_reach_the_workers_falls_back_and_leaves_no_process(monkeypatch, capsys):
    """A task that cannot be pickled fails in the parent (never in the executor's thread, where it
    would hang the interpreter's exit); the workers started before are ended."""
    import multiprocessing

    def unpicklable(obj, protocol=None):
        raise TypeError("cannot pickle this")

    cases = _cases(MIN_LINES)
    with StaticsPool(2) as pool:
        pool.start()
        workers = list(pool._executor._processes.values())
        monkeypatch.setattr(parallel.pickle, "dumps", unpicklable)
        got = pool.build(cases)
        monkeypatch.undo()
    assert "statics worker processes failed (TypeError)" in capsys.readouterr().err
    assert workers and not any(w.is_alive() for w in workers)
    assert not multiprocessing.active_children()
    for vid, case in cases.items():
        _equal(got[vid][0], build_one(case)[0])

