"""The output rules of every command (warpcat.io.outdir): existing results refused unless --overwrite,
foreign files never deleted, a result directory written as a whole (old or new, never a mix), errors
naming the final path; property-based over random directory contents and interruption points. The
simulation is stubbed where the test is about the directory rules."""
from __future__ import annotations

import errno
import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import warpcat
from warpcat.cli import main
from warpcat.errors import InputError, OutputError
from warpcat.io.atomic import atomic_write_text
from warpcat.io.outdir import NEW_TAG, OLD_TAG, RUN_FILES, ResultDir, check_output_file

OWN = ("a.txt", "b.txt", "c.txt", "*.png")
FAST = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def snapshot(d: Path) -> dict:
    """name -> content of every file under ``d`` (relative paths)."""
    return {p.relative_to(d).as_posix(): p.read_text() for p in sorted(d.rglob("*")) if p.is_file()}


def no_temporaries(parent: Path) -> bool:
    return not [p for p in parent.iterdir() if NEW_TAG in p.name or OLD_TAG in p.name]


class Stop(Exception):
    """The interruption of a writer (stands for a full disk, a crash of the command, Ctrl-C)."""


def writer(names, tag: str, fail_after=None, exc=Stop):
    """Writes ``names`` with content ``tag:name`` into the temporary directory, raising ``exc`` after
    ``fail_after`` files."""
    def write(tmp: Path):
        out = []
        for k, name in enumerate(names):
            if fail_after is not None and k == fail_after:
                raise exc("stopped")
            atomic_write_text(tmp / name, f"{tag}:{name}")
            out.append(tmp / name)
        return out
    return write


own_names = st.lists(st.sampled_from(["a.txt", "b.txt", "c.txt", "x.png", "y.png"]), min_size=1, max_size=5,
                     unique=True)
foreign_names = st.lists(st.sampled_from(["notes.md", "data.csv", "sub/keep.txt", "a.txt.bak", ".hidden"]),
                         max_size=3, unique=True)


@FAST
@given(old=st.one_of(st.none(), own_names), foreign=foreign_names, new=own_names,
       fail_after=st.one_of(st.none(), st.integers(0, 5)), overwrite=st.booleans(),
       interrupt=st.booleans())
def test_result_directory_is_old_or_new_never_a_mix(tmp_path_factory, old, foreign, new, fail_after, overwrite,
                                                    interrupt):
    parent = tmp_path_factory.mktemp("p")
    out = parent / "result"
    if old is not None or foreign:
        out.mkdir()
    for name in old or []:
        (out / name).write_text(f"old:{name}")
    for name in foreign:
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        (out / name).write_text("foreign")
    before = snapshot(out) if out.exists() else None
    fails = fail_after is not None and fail_after < len(new)
    exc = KeyboardInterrupt if interrupt else Stop
    try:
        target = ResultDir(out, overwrite, OWN, what="test")
    except InputError as e:
        # refused at once: foreign files, or an old result without overwrite; nothing touched
        assert foreign or (old and not overwrite), (old, foreign, overwrite)
        assert e.field == "out_dir" and e.value == str(out)
        assert (foreign and "never deletes" in e.allowed) or "--overwrite" in e.allowed
        assert (snapshot(out) if out.exists() else None) == before
        return
    assert not foreign and (not old or overwrite)
    try:
        paths = target.write(writer(new, "new", fail_after if fails else None, exc))
    except (Stop, KeyboardInterrupt):
        assert fails
        assert (snapshot(out) if out.exists() else None) == before  # the old result, untouched
    else:
        assert not fails
        assert snapshot(out) == {n: f"new:{n}" for n in new}  # the new result, nothing of the old one
        assert paths == [out / n for n in new]  # the final paths, not the temporary ones
    assert no_temporaries(parent)


@FAST
@given(names=own_names, k=st.integers(0, 4))
def test_an_output_error_names_the_final_path(tmp_path_factory, names, k):
    parent = tmp_path_factory.mktemp("p")
    out = parent / "result"
    bad = names[min(k, len(names) - 1)]

    def write(tmp: Path):
        for name in names:
            if name == bad:
                raise OutputError(tmp / name, "write", OSError(errno.ENOSPC, "No space left on device"))
            atomic_write_text(tmp / name, name)

    with pytest.raises(OutputError) as info:
        ResultDir(out, False, OWN).write(write)
    assert info.value.path == str(out / bad) and NEW_TAG not in str(info.value)
    assert not out.exists() and no_temporaries(parent)


def test_a_file_added_while_the_command_ran_is_not_deleted(tmp_path):
    out = tmp_path / "r"
    target = ResultDir(out, True, OWN)

    def write(tmp):
        out.mkdir()
        (out / "late.txt").write_text("someone else's")
        atomic_write_text(tmp / "a.txt", "new")

    with pytest.raises(InputError, match="late.txt"):
        target.write(write)
    assert snapshot(out) == {"late.txt": "someone else's"} and no_temporaries(tmp_path)


def test_empty_or_unwritable_outputs(tmp_path, monkeypatch):
    for bad in ("", "  ", None):
        with pytest.raises(InputError) as e:
            ResultDir(bad, False, OWN)
        assert e.value.field == "out_dir" and "not empty" in e.value.allowed
        with pytest.raises(InputError):
            check_output_file(bad, False, "--json")
    (tmp_path / "f").write_text("x")
    with pytest.raises(InputError, match="this is a file"):
        ResultDir(tmp_path / "f", True, OWN)
    with pytest.raises(InputError, match="exists: pass --overwrite"):
        check_output_file(tmp_path / "f", False, "--json", "<command line>")
    assert check_output_file(tmp_path / "f", True, "--json") == tmp_path / "f"
    with pytest.raises(InputError, match="this is a directory"):
        check_output_file(tmp_path, True, "--json")
    import warpcat.io.outdir as outdir

    def refuse(*args, **kwargs):
        raise PermissionError(errno.EACCES, "Permission denied")

    monkeypatch.setattr(outdir.tempfile, "mkstemp", refuse)
    with pytest.raises(OutputError) as info:
        ResultDir(tmp_path / "ro" / "out", False, OWN)
    assert str(info.value) == f"{tmp_path}/ro/out: cannot write: Permission denied (EACCES)"
    with pytest.raises(OutputError):
        check_output_file(tmp_path / "new.json", False, "--json")


# ---------------------------------------------------------------- the commands (simulation stubbed)

@pytest.fixture
def no_simulation(monkeypatch):
    """warpcat.simulate raises: a command refused before its simulation never gets there."""
    def simulate(*args, **kwargs):
        raise AssertionError("the simulation started")

    monkeypatch.setattr(warpcat, "simulate", simulate)


@pytest.mark.parametrize("command", ["run", "plot"])
def test_run_and_plot_refuse_an_existing_result_before_the_simulation(command, tmp_path, capsys, no_simulation):
    out = tmp_path / "out"
    out.mkdir()
    own = RUN_FILES[0] if command == "run" else "uplift.png"
    (out / own).write_text("old")
    assert main([command, "benchmark-55m", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"error: <command line>: --out = '{out}': a new or empty directory: this one holds a result ({own}); " \
           "pass --overwrite to replace it" in err, err
    (out / "mine.txt").write_text("keep")
    assert main([command, "benchmark-55m", "--out", str(out), "--overwrite"]) == 2
    err = capsys.readouterr().err
    assert "also holds mine.txt, which warpcat" in err and "never deletes" in err, err
    assert snapshot(out) == {own: "old", "mine.txt": "keep"}
    assert main([command, "benchmark-55m", "--out", ""]) == 2
    assert "--out = '': a file or directory path (not empty)" in capsys.readouterr().err


def test_statics_and_validate_refuse_an_existing_json(tmp_path, capsys, no_simulation):
    js = tmp_path / "s.json"
    js.write_text("{}")
    assert main(["validate", "benchmark-55m", "--json", str(js)]) == 2
    assert f"--json = '{js}': the file exists: pass --overwrite to replace it" in capsys.readouterr().err
    assert main(["statics", "benchmark-55m", "--spans", "3", "--json", str(js)]) == 2
    assert js.read_text() == "{}"
    assert main(["statics", "benchmark-55m", "--spans", "3", "--json", str(js), "--overwrite"]) == 0
    assert "dropper_lengths_m" in js.read_text()


@pytest.mark.parametrize("argv, message", [
    (["run", "benchmark-55m", "--out", "o", "--element-length", "0"], "--element-length = 0.0: a number > 0"),
    (["run", "benchmark-55m", "--out", "o", "--pantographs", "-1"], "--pantographs = -1: an integer >= 1"),
    (["plot", "benchmark-55m", "--out", "o", "--element-length", "-2"], "--element-length = -2.0: a number > 0"),
    (["statics", "benchmark-55m", "--element-length", "0"], "--element-length = 0.0: a number > 0"),
    (["statics", "benchmark-55m", "--spans", "0"], "--spans = 0: an integer >= 1"),
    (["verify", "--convergence", "benchmark-55m", "--spans", "0"], "--spans = 0: an integer >= 1"),
    (["bench", "--steps", "0"], "--steps = 0: an integer >= 1"),
    (["sweep", "quickstart", "--out", "o", "--workers", "0"], "--workers = 0: an integer >= 1"),
    (["sweep", "quickstart", "--out", ""], "--out = '': a path"),
    (["report", "somewhere", "--out", ""], "--out = '': a file or directory path (not empty)"),
])
def test_bad_counts_and_empty_paths_exit_2(argv, message, tmp_path, capsys, monkeypatch, no_simulation):
    monkeypatch.chdir(tmp_path)
    if argv[0] == "report":  # a sweep directory to report on, so that the output is what is wrong
        d = tmp_path / "somewhere"
        d.mkdir()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err, err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("variable, value, allowed", [
    ("WARPCAT_DEBUG", "yes", "1 (tracebacks of unexpected errors) or 0"),
    ("WARPCAT_CPU_THREADS", "0", "an integer >= 1"),
    ("WARPCAT_BLOCK_DIM", "100", "a multiple of 32 from 32 to 1024"),
    ("WARPCAT_BLOCK_FAST_MATH", "true", "1 (on) or 0 (off)"),
])
def test_bad_environment_variables_exit_2_before_any_work(variable, value, allowed, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv(variable, value)
    js = tmp_path / "s.json"
    assert main(["statics", "benchmark-55m", "--json", str(js)]) == 2
    assert capsys.readouterr().err.strip() == f"error: <environment>: {variable} = {value!r}: {allowed}"
    assert not js.exists()
    assert os.environ[variable] == value
