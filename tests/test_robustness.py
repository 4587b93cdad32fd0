"""Robustness: unstable variants in a batch, sweeps killed (SIGKILL) and interrupted (SIGINT) and
resumed, two sweeps on one directory, unwritable and full disks, determinism, size limits.

The sweeps are tiny (benchmark-55m on 3 spans, 1 m elements, one variant per batch) so that there are
several batches to kill between. The kill points are random (``WARPCAT_TEST_SEED`` fixes them; the
seed is in every failure message); ``-m slow`` adds a run with more kill points.
"""
from __future__ import annotations

import errno
import json
import os
import random
import signal
import socket
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import warpcat
from warpcat.cli import main
from warpcat.errors import InputError, OutputError
from warpcat.sweep import read_manifest, read_summary, read_timeseries, run_sweep
from warpcat.sweep import store
from warpcat.sweep.store import LOCK, acquire_lock, release_lock, summary_part
from tests.conftest import TINY_SWEEP

REPO = Path(__file__).resolve().parents[1]

TINY = TINY_SWEEP

EIGHT = TINY + """
[[axes]]
path = "scenario.speed_kmh"
values = [200.0, 220.0, 240.0, 260.0, 280.0, 300.0, 320.0, 340.0]
[output]
timeseries = true
timeseries_rate_hz = 500.0
[execution]
max_batch_size = 1
"""
N_BATCHES = 8


def seed() -> int:
    return int(os.environ.get("WARPCAT_TEST_SEED") or random.SystemRandom().randrange(10 ** 6))


@pytest.fixture(scope="module")
def baseline(tmp_path_factory):
    """The eight-batch sweep run once, uninterrupted, in-process: (spec file, summary, time series)."""
    d = tmp_path_factory.mktemp("baseline")
    spec = d / "eight.toml"
    spec.write_text(EIGHT)
    summary = run_sweep(spec, d / "out", progress=False)
    assert (summary["status"] == "ok").all() and len(summary) == N_BATCHES
    return spec, summary, read_timeseries(d / "out")


def assert_same_dataset(out: Path, baseline, where: str = "") -> None:
    """``out`` holds exactly the baseline's rows (bit for bit), complete, with nothing left over."""
    _, summary, ts = baseline
    got = read_summary(out).sort_values(["variant", "pantograph"]).reset_index(drop=True)
    pd.testing.assert_frame_equal(got, summary.sort_values(["variant", "pantograph"]).reset_index(drop=True),
                                  check_exact=True, obj=f"summary {where}")
    pd.testing.assert_frame_equal(read_timeseries(out), ts, check_exact=True, obj=f"time series {where}")
    man = read_manifest(out)
    assert man["complete"] and man["n_batches"] == N_BATCHES and all(b["done"] for b in man["batches"]), where
    assert not list(out.rglob("*.tmp")), (where, list(out.rglob("*.tmp")))
    assert not (out / LOCK).exists(), where


# --------------------------------------------------------------------------------------------------
# Subprocess sweeps
# --------------------------------------------------------------------------------------------------

# Runs the CLI with pyarrow's write_table slowed down for one summary part: it writes half the file,
# touches a marker and sleeps, so that a SIGKILL lands in the middle of that Parquet write.
SLOW_WRITER = '''
import os, sys, time
import pyarrow.parquet as pq
target, marker = os.environ["WARPCAT_TEST_SLOW_PART"], os.environ["WARPCAT_TEST_MARKER"]
original = pq.write_table
def write_table(table, where, *args, **kwargs):
    original(table, where, *args, **kwargs)
    if os.sep + "summary" + os.sep in str(where) and target in os.path.basename(str(where)):
        size = os.path.getsize(where)
        with open(where, "r+b") as f:
            f.truncate(size // 2)
        open(marker, "w").close()
        time.sleep(120)
pq.write_table = write_table
from warpcat.cli import main
sys.exit(main(sys.argv[1:]))
'''


class Sweep:
    """``warpcat sweep SPEC --out OUT`` in a subprocess (stderr to a file)."""

    def __init__(self, spec: Path, out: Path, *extra: str, slow_part: int | None = None):
        self.out = out
        self.log = out.parent / f"{out.name}.{time.monotonic_ns()}.log"
        env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
        args = ["sweep", str(spec), "--out", str(out), "--quiet", *extra]
        if slow_part is None:
            cmd = [sys.executable, "-m", "warpcat", *args]
        else:
            self.marker = out.parent / f"{out.name}.writing"
            env.update(WARPCAT_TEST_SLOW_PART=f".part-{slow_part:05d}.parquet.", WARPCAT_TEST_MARKER=str(self.marker))
            cmd = [sys.executable, "-c", SLOW_WRITER, *args]
        with open(self.log, "w") as err:
            self.proc = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=err)

    def stderr(self) -> str:
        return self.log.read_text()

    def wait_for(self, condition, timeout: float = 120.0, what: str = "") -> None:
        end = time.monotonic() + timeout
        while not condition():
            if self.proc.poll() is not None:
                raise AssertionError(f"the sweep exited ({self.proc.returncode}) before {what}: {self.stderr()}")
            if time.monotonic() > end:
                self.kill()
                raise AssertionError(f"timeout waiting for {what}: {self.stderr()}")
            time.sleep(0.02)

    def kill(self, sig=signal.SIGKILL) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        return self.proc.wait(timeout=120)

    def finish(self, timeout: float = 300.0) -> int:
        return self.proc.wait(timeout=timeout)


def n_parts(out: Path) -> int:
    return len(list((out / "summary").glob("part-*.parquet")))


def first_missing(out: Path) -> int | None:
    for b in range(N_BATCHES):
        if not summary_part(out, b).exists():
            return b
    return None


def kill_points(spec: Path, out: Path, rng: random.Random, n_random: int, during_write: bool) -> list[str]:
    """Kill sweeps of ``spec`` in ``out`` with SIGKILL: (``during_write``) in the Parquet write of a
    summary part, then after random delays from the start of a run and from a batch's completion."""
    done = []
    if during_write:
        target = rng.randrange(0, 3)
        sw = Sweep(spec, out, slow_part=target)
        sw.wait_for(lambda: sw.marker.exists(), what=f"the write of summary part {target}")
        half = list((out / "summary").glob(f".part-{target:05d}.parquet.*.tmp"))
        assert len(half) == 1 and half[0].stat().st_size > 0, half  # a half-written temporary file
        assert sw.kill() == -signal.SIGKILL
        assert not summary_part(out, target).exists()
        done.append(f"during the Parquet write of summary part {target}")
    for k in range(n_random):
        if n_parts(out) >= N_BATCHES - 1:
            break
        sw = Sweep(spec, out, "--resume")
        if k % 2 == 0:  # early: start-up, planning, the design and manifest writes, the first batch
            sw.wait_for(lambda: (out / LOCK).exists(), what="the lock file")
            delay = rng.uniform(0.0, 0.8)
            time.sleep(delay)
            done.append(f"{delay:.2f} s after the lock ({n_parts(out)} parts)")
        else:  # mid-run: after a batch completes
            before = n_parts(out)
            sw.wait_for(lambda: n_parts(out) > before, what="a new part file")
            delay = rng.uniform(0.0, 0.3)
            time.sleep(delay)
            done.append(f"{delay:.2f} s after part {n_parts(out)}")
        rc = sw.kill()
        assert rc in (-signal.SIGKILL, 0), (rc, sw.stderr())
    return done


def test_killed_sweeps_resume_to_the_rows_of_an_uninterrupted_run(baseline, tmp_path):
    spec, _, _ = baseline
    s = seed()
    out = tmp_path / "killed"
    points = kill_points(spec, out, random.Random(s), n_random=2, during_write=True)
    assert len(points) >= 3, points
    final = Sweep(spec, out, "--resume")
    assert final.finish() == 0, final.stderr()
    assert_same_dataset(out, baseline, f"(seed {s}, killed {points})")


@pytest.mark.slow
def test_killed_many_times_at_random_points(baseline, tmp_path):
    spec, _, _ = baseline
    s = seed()
    out = tmp_path / "killed"
    points = kill_points(spec, out, random.Random(s), n_random=8, during_write=True)
    final = Sweep(spec, out, "--resume")
    assert final.finish() == 0, final.stderr()
    assert_same_dataset(out, baseline, f"(seed {s}, killed {points})")


def test_sigint_stops_after_the_current_batch_and_says_how_to_resume(baseline, tmp_path):
    spec, _, _ = baseline
    out = tmp_path / "interrupted"
    sw = Sweep(spec, out)
    sw.wait_for(lambda: summary_part(out, 0).exists(), what="the first batch")
    rc = sw.kill(signal.SIGINT)
    err = sw.stderr()
    assert rc == 130, (rc, err)
    assert "stops after the current batch" in err and "Traceback" not in err, err
    last = [ln for ln in err.splitlines() if ln.strip()][-1]
    assert last.startswith("interrupted: ") and f"resume with: warpcat sweep {spec} --out {out} --resume" in last, err
    complete = n_parts(out)
    assert 1 <= complete < N_BATCHES, err  # the batch that ran when SIGINT came was finished, no other
    man = read_manifest(out)
    assert not man["complete"] and sum(b["done"] for b in man["batches"]) == complete
    assert not list(out.rglob("*.tmp")) and not (out / LOCK).exists()
    assert f"{complete} of {N_BATCHES} batches" in last
    assert main(["sweep", str(spec), "--out", str(out), "--resume", "--quiet"]) == 0
    assert_same_dataset(out, baseline, "(after SIGINT)")


def test_sigterm_behaves_like_sigint(baseline, tmp_path):
    spec, _, _ = baseline
    out = tmp_path / "terminated"
    sw = Sweep(spec, out)
    sw.wait_for(lambda: summary_part(out, 0).exists(), what="the first batch")
    rc = sw.kill(signal.SIGTERM)
    err = sw.stderr()
    assert rc == 130, (rc, err)
    assert "interrupt (SIGTERM): the sweep stops after the current batch" in err and "Traceback" not in err, err
    last = [ln for ln in err.splitlines() if ln.strip()][-1]
    assert last.startswith("interrupted: ") and f"resume with: warpcat sweep {spec} --out {out} --resume" in last, err
    complete = n_parts(out)
    assert 1 <= complete < N_BATCHES and f"{complete} of {N_BATCHES} batches" in last, err
    assert not list(out.rglob("*.tmp")) and not (out / LOCK).exists()  # the lock released
    assert main(["sweep", str(spec), "--out", str(out), "--resume", "--quiet"]) == 0
    assert_same_dataset(out, baseline, "(after SIGTERM)")


def test_a_second_sweep_on_the_same_directory_is_refused_and_a_dead_ones_lock_taken_over(baseline, tmp_path,
                                                                                           capsys):
    spec, _, _ = baseline
    out = tmp_path / "shared"
    first = Sweep(spec, out)
    first.wait_for(lambda: summary_part(out, 0).exists(), what="the first batch")
    for extra in ([], ["--resume"], ["--overwrite"]):
        capsys.readouterr()
        assert main(["sweep", str(spec), "--out", str(out), "--quiet", *extra]) == 2
        err = capsys.readouterr().err
        assert (f"--out = '{out}': another warpcat sweep is running in this directory "
                f"(pid {first.proc.pid} on host {socket.gethostname()}") in err, err
    assert first.kill() == -signal.SIGKILL  # a crashed sweep: its lock stays behind
    held = json.loads((out / LOCK).read_text())
    assert held["pid"] == first.proc.pid and held["host"] == socket.gethostname()
    capsys.readouterr()
    assert main(["sweep", str(spec), "--out", str(out), "--quiet", "--resume"]) == 0
    err = capsys.readouterr().err
    assert f"taking over the lock file of a sweep that no longer runs (pid {first.proc.pid}" in err, err
    assert_same_dataset(out, baseline, "(after a crash and a take-over)")


def test_lock_file_rules(tmp_path, capsys):
    out = tmp_path / "d"
    lock = acquire_lock(out)
    doc = json.loads(lock.read_text())
    assert doc["pid"] == os.getpid() and doc["host"] == socket.gethostname() and doc["started"]
    with pytest.raises(InputError, match="another warpcat sweep is running in this directory"):
        acquire_lock(out)
    release_lock(lock)
    assert not lock.exists()
    # another host: cannot be checked, respected, with the way out
    lock.write_text(json.dumps({"pid": 1, "host": "elsewhere.example", "started": "then"}))
    with pytest.raises(InputError, match=r"another host.*delete .*\.warpcat-sweep\.lock"):
        acquire_lock(out)
    # a dead process, an unreadable lock, a reused pid (another process start): taken over with a note
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    notes = []
    for content in (json.dumps({"pid": dead.pid, "host": socket.gethostname()}), "{half a lo",
                    json.dumps({"pid": os.getpid(), "host": socket.gethostname(), "process_start": "1"})):
        lock.write_text(content)
        got = acquire_lock(out, note=notes.append)
        assert json.loads(got.read_text())["pid"] == os.getpid()
        release_lock(got)
    assert len(notes) == 3 and all("taking over the lock file" in n for n in notes), notes
    assert "unreadable" in notes[1]
    assert not list(out.iterdir())  # nothing left (no temporaries, no lock)


# --------------------------------------------------------------------------------------------------
# Numerics: an unstable variant does not touch its batch mates
# --------------------------------------------------------------------------------------------------

def _small(**over):
    base = {"catenary.spans": 3, "scenario.element_length_m": 1.0, "evaluation.analysis_spans": [2, 2]}
    return warpcat.load_case("benchmark-55m").with_overrides({**base, **over})


# 20 MN of uplift passes every check (a force > 0) but lifts the wire by metres within a few steps:
# the engine stops that variant. It leaves the time step alone (the batch's step is the smallest of
# its variants'), so that its batch mates run exactly as without it.
UNSTABLE = {"pantograph.static_force_N": 2.0e7}

_PER_VARIANT = ("head_x_m", "contact_force_N", "contact_loss_fraction", "head_z_m", "stage_z_m", "uplift_m",
                "slack_droppers", "dropper_slack_time_s", "dropper_slack_events", "status")


def test_an_unstable_variant_leaves_its_batch_mates_bit_identical():
    a, c = _small(**{"scenario.speed_kmh": 300.0}), _small(**{"scenario.speed_kmh": 320.0})
    bad = _small(**{"scenario.speed_kmh": 310.0, **UNSTABLE})
    three = warpcat.simulate([a, bad, c])
    two = warpcat.simulate([a, c])
    assert three.dt_s == two.dt_s
    assert list(three.status) == [0, 1, 0] and list(two.status) == [0, 0]
    for name in _PER_VARIANT:
        x3, x2 = np.asarray(getattr(three, name)), np.asarray(getattr(two, name))
        for i3, i2 in ((0, 0), (2, 1)):
            assert np.array_equal(x3[i3], x2[i2], equal_nan=True), name
    np.testing.assert_array_equal(three.time_s, two.time_s)
    t_fail = three.failure_time_s[1]
    assert 0 < t_fail < three.time_s[-1] and np.isnan(three.failure_time_s[[0, 2]]).all()
    where = getattr(three, "failure_where", None)
    if where is None:
        pytest.fail("the engine does not report where a variant failed (Result.failure_where)")
    assert " at x = " in where[1] and where[0] == where[2] == ""
    stats3, stats2 = warpcat.evaluate(three), warpcat.evaluate(two)
    for col in ("mean_N", "std_N", "stat_max_N", "actual_min_N", "max_uplift_mm"):
        assert stats3[col].iloc[[0, 2]].tolist() == stats2[col].tolist(), col


def test_an_unstable_variant_in_a_sweep_gets_status_time_and_place(tmp_path, capsys):
    def sweep(forces, name):
        f = tmp_path / f"{name}.toml"
        f.write_text(TINY + textwrap.dedent(f"""
            [[axes]]
            path = "pantograph.static_force_N"
            values = {forces}
            [execution]
            max_batch_size = 3
        """))
        capsys.readouterr()
        rc = main(["sweep", str(f), "--out", str(tmp_path / name)])
        return rc, read_summary(tmp_path / name), capsys.readouterr().err

    rc3, s3, err = sweep([70.0, 2.0e7, 90.0], "three")
    rc2, s2, _ = sweep([70.0, 90.0], "two")
    assert rc3 == rc2 == 0
    assert s3["batch"].nunique() == 1 and s3["status"].tolist() == ["ok", "unstable", "ok"]
    good = s3[s3["status"] == "ok"].drop(columns=["variant"]).reset_index(drop=True)
    pd.testing.assert_frame_equal(good, s2.drop(columns=["variant"]), check_exact=True)
    bad = s3.iloc[1]
    assert bad["status_code"] == 1 and 0 < bad["failure_time_s"] < 2.0 and pd.isna(bad["mean_N"])
    assert f"t = {bad['failure_time_s']:.4f} s" in bad["message"] and " at x = " in bad["message"], bad["message"]
    assert "1 unstable" in err and "variant 1: unstable: the engine stopped the variant" in err, err
    assert read_manifest(tmp_path / "three")["status_counts"] == {"ok": 2, "unstable": 1}


def test_a_variant_with_an_absurdly_small_time_step_is_refused_not_run(tmp_path, capsys):
    """A pantograph head of 1e-12 kg passes the checks (a mass > 0) but makes the stable step about
    6e-9 s (3e8 steps): refused per variant as invalid input, at once, instead of running for days."""
    f = tmp_path / "light.toml"
    f.write_text(TINY + textwrap.dedent("""
        [[axes]]
        path = "pantograph.masses_kg[0]"
        values = [7.5, 1.0e-12]
    """))
    t0 = time.perf_counter()
    assert main(["sweep", str(f), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    assert time.perf_counter() - t0 < 60
    s = read_summary(tmp_path / "out")
    assert s["status"].tolist() == ["ok", "invalid_input"]
    assert "scenario.time_step_s" in s["message"].iloc[1] and "steps" in s["message"].iloc[1]
    # a speed of 1 m/h: 165 m take 7 days, 4e9 steps
    f.write_text(TINY + '[[axes]]\npath = "scenario.speed_kmh"\nvalues = [0.001]\n')
    t0 = time.perf_counter()
    assert main(["sweep", str(f), "--out", str(tmp_path / "slow"), "--quiet"]) == 1  # no variant succeeded
    assert time.perf_counter() - t0 < 60
    s = read_summary(tmp_path / "slow")
    assert s["status"].tolist() == ["invalid_input"] and "steps for the run" in s["message"].iloc[0]


# --------------------------------------------------------------------------------------------------
# Disk: unwritable directories and full disks
# --------------------------------------------------------------------------------------------------

@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0,
                    reason="running as root: chmod does not stop root from writing (the monkeypatched "
                           "tests below cover the same paths)")
def test_unwritable_directory_chmod(baseline, tmp_path, capsys):
    spec, _, _ = baseline
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o500)
    try:
        assert main(["sweep", str(spec), "--out", str(d / "out")]) == 1  # exit 1: an unwritable output
        assert str(d / "out") in capsys.readouterr().err
        assert main(["sweep", str(spec), "--out", str(d)]) == 1
        assert "cannot" in capsys.readouterr().err
    finally:
        d.chmod(0o700)
    assert not list(d.iterdir())


def test_unwritable_directory_is_refused_before_anything_runs(baseline, tmp_path, capsys, monkeypatch):
    spec, _, _ = baseline
    out = tmp_path / "ro"
    out.mkdir()
    real = tempfile.mkstemp

    def mkstemp(*args, dir=None, **kwargs):
        if dir is not None and Path(dir) == out:
            raise PermissionError(errno.EACCES, "Permission denied", str(dir))
        return real(*args, dir=dir, **kwargs)

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    assert main(["sweep", str(spec), "--out", str(out)]) == 1  # exit 1: an unwritable output, as on every command
    err = capsys.readouterr().err
    assert f"error: {out}: cannot write into the directory: Permission denied (EACCES)" in err, err
    assert not list(out.iterdir())


def _full_disk(monkeypatch, match: str):
    """pyarrow's write_table writes half of the files whose path contains ``match``, then fails ENOSPC."""
    import pyarrow.parquet as pq

    real = pq.write_table

    def write_table(table, where, *args, **kwargs):
        real(table, where, *args, **kwargs)
        if match in str(where):
            with open(where, "r+b") as f:
                f.truncate(os.path.getsize(where) // 2)
            raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(pq, "write_table", write_table)


def test_full_disk_in_a_batch_names_the_file_leaves_no_partial_file_and_resumes(baseline, tmp_path, capsys,
                                                                               monkeypatch):
    spec, _, _ = baseline
    out = tmp_path / "full"
    _full_disk(monkeypatch, f"{os.sep}summary{os.sep}.part-00002.parquet.")
    capsys.readouterr()
    assert main(["sweep", str(spec), "--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == f"error: {out}/summary/part-00002.parquet: cannot write: No space left on device (ENOSPC)", err
    assert not list(out.rglob("*.tmp")) and not (out / LOCK).exists()
    assert n_parts(out) == 2 and not read_manifest(out)["complete"]
    monkeypatch.undo()
    assert main(["sweep", str(spec), "--out", str(out), "--quiet", "--resume"]) == 0
    assert_same_dataset(out, baseline, "(after a full disk)")


def test_full_disk_at_the_start_leaves_nothing(baseline, tmp_path, capsys, monkeypatch):
    spec, _, _ = baseline
    out = tmp_path / "full"
    real = os.replace

    def replace(src, dst, *args, **kwargs):
        if str(dst).endswith("variants.parquet"):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(src, dst, *args, **kwargs)

    monkeypatch.setattr(store.os, "replace", replace)
    assert main(["sweep", str(spec), "--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert f"error: {out}/variants.parquet: cannot write: No space left on device (ENOSPC)" in err, err
    assert not out.exists() or not list(out.iterdir())


def test_output_error_of_the_api(baseline, tmp_path, monkeypatch):
    spec, _, _ = baseline
    _full_disk(monkeypatch, "variants.parquet")
    with pytest.raises(OutputError) as info:
        run_sweep(spec, tmp_path / "api", progress=False)
    assert info.value.errno == errno.ENOSPC and info.value.path.endswith("variants.parquet")


def test_resume_of_a_sweep_killed_before_its_manifest_starts_it_again(baseline, tmp_path, capsys):
    spec, summary, _ = baseline
    out = tmp_path / "early"
    out.mkdir()
    (out / "variants.parquet").write_bytes(b"PAR1 half a design")  # the kill came before manifest.json
    (out / ".manifest.json.x1y2.tmp").write_text("{")
    assert main(["sweep", str(spec), "--out", str(out), "--quiet", "--resume"]) == 0
    assert "starting it again" in capsys.readouterr().err
    assert_same_dataset(out, baseline, "(killed before its manifest)")


# --------------------------------------------------------------------------------------------------
# Determinism and limits
# --------------------------------------------------------------------------------------------------

def test_the_same_spec_gives_bit_identical_summaries(baseline, tmp_path):
    spec, _, _ = baseline
    again = run_sweep(spec, tmp_path / "again", progress=False)
    assert_same_dataset(tmp_path / "again", baseline, "(second run)")
    assert again["mean_N"].notna().all()


def test_too_much_time_series_is_refused_before_the_start_with_the_estimate(tmp_path, capsys):
    f = tmp_path / "big.toml"
    f.write_text(textwrap.dedent("""
        [sweep]
        base = "benchmark-55m"
        [[axes]]
        path = "scenario.speed_kmh"
        start = 200.0
        stop = 380.0
        count = 10
        [[axes]]
        path = "catenary.contact_wire.tension_N"
        start = 18000.0
        stop = 27000.0
        count = 100
        [[axes]]
        path = "pantograph.static_force_N"
        start = 60.0
        stop = 160.0
        count = 100
    """))
    out = tmp_path / "never"
    t0 = time.perf_counter()
    assert main(["sweep", str(f), "--out", str(out), "--timeseries"]) == 2
    assert time.perf_counter() - t0 < 30
    err = capsys.readouterr().err
    assert f"error: {f}: output.timeseries = True: about " in err and "MB of time series (estimated) for 100000 " \
        "variants at 200 Hz, above output.max_timeseries_mb = 2048" in err, err
    mb = float(err.split("about ")[1].split(" MB")[0])
    assert 2048 < mb < 20000
    assert not out.exists()
    f.write_text(f.read_text().replace("count = 10\n", "count = 11\n", 1))
    assert main(["sweep", str(f), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "axes = '110000 variants': at most output.max_variants = 100000" in err, err
    assert not out.exists()


def test_the_time_series_estimate_matches_the_output(baseline):
    from warpcat.sweep import load_sweep
    from warpcat.sweep.size import estimate_timeseries_mb

    spec_file, _, ts = baseline
    spec = load_sweep(spec_file)
    actual_mb = len(ts) * 9 * 4 / 1e6
    assert 0.8 * actual_mb < estimate_timeseries_mb(spec) < 1.25 * actual_mb


def test_main_turns_unexpected_errors_into_one_line(monkeypatch, capsys):
    import warpcat.cli.cases as cli

    def boom(args):
        raise ValueError("deep inside\nsomething")

    def interrupted(args):
        raise KeyboardInterrupt

    def disk(args):
        raise OSError(errno.EROFS, "Read-only file system", "/x/y.json")

    for func, code, text in ((boom, 1, "error: internal error: ValueError: deep inside something (a bug"),
                             (interrupted, 130, "interrupted"),
                             (disk, 1, "error: /x/y.json: Read-only file system (EROFS)")):
        monkeypatch.setattr(cli, "cmd_cases", func)
        assert main(["cases"]) == code
        err = capsys.readouterr().err
        assert err.startswith(text) and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    monkeypatch.setenv("WARPCAT_DEBUG", "1")
    monkeypatch.setattr(cli, "cmd_cases", boom)
    with pytest.raises(ValueError):
        main(["cases"])
