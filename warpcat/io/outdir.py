"""The rules of a command's output, in one place: an output file (``statics --json``, ``validate --json``)
or a result directory (``run``, ``plot``, ``report``).

* An empty path is refused (:class:`~warpcat.errors.InputError`, exit code 2).
* An output that already holds a result is refused unless ``overwrite`` (InputError). A directory that
  holds anything the command does not write (its *own* names, e.g. ``contact.parquet``) is refused even
  with ``overwrite``: files that warpcat did not write are never deleted.
* Writability is checked when the output is checked (:func:`check_output_file`, :class:`ResultDir`), that
  is before the simulation starts: a probe file in the directory that will receive the output. A
  directory that cannot be created or written is an :class:`~warpcat.errors.OutputError` (exit code 1).
* A result directory is written as a whole (:meth:`ResultDir.write`): into a temporary sibling
  ``.NAME.warpcat-new-XXXX``, moved into place at the end (an old result is first moved aside to
  ``.NAME.warpcat-old-XXXX`` and removed once the new one is in place). A write that fails or is
  interrupted leaves the old result, or the new one, never a mix, and removes the temporary sibling.
  Errors name the final path, never the temporary one.
"""
from __future__ import annotations

import fnmatch
import os
import shutil
import tempfile
from pathlib import Path
from typing import Callable, Sequence, TypeVar

from warpcat.errors import InputError, OutputError

__all__ = ["check_output_path", "check_output_file", "listed", "ResultDir", "RUN_FILES", "RUN_CSV_FILES", "RUN_FIGURES",
           "RUN_OWN_FILES", "NEW_TAG", "OLD_TAG"]

#: the temporary siblings of a result directory: ``.NAME.warpcat-new-XXXX`` and ``.NAME.warpcat-old-XXXX``
NEW_TAG = ".warpcat-new-"
OLD_TAG = ".warpcat-old-"
#: the files of ``warpcat run``
RUN_FILES = ("contact.parquet", "uplift.parquet", "droppers.parquet", "statistics.parquet")
#: the CSV copies of ``run --csv``, one per table of :data:`RUN_FILES`
RUN_CSV_FILES = tuple(name.replace(".parquet", ".csv") for name in RUN_FILES)
#: the figures of ``run`` (those of ``plot``, :data:`warpcat.plotting.OWN_FILE_NAMES`: ``static_heights.png`` for a
#: line of several contact wires only)
RUN_FIGURES = ("contact_force.png", "uplift.png", "head_trajectory.png", "static_heights.png")
#: every file ``run`` may write: a run directory holds only these
RUN_OWN_FILES = RUN_FILES + RUN_CSV_FILES + RUN_FIGURES

T = TypeVar("T")


def _umask() -> int:
    old = os.umask(0)
    os.umask(old)
    return old


_DIR_MODE = 0o777 & ~_umask()


def check_output_path(path, field: str, file: str = "<api>") -> Path:
    """``path`` as a Path; an InputError naming ``field`` for None or an empty (or blank) path."""
    if path is None or (isinstance(path, (str, os.PathLike)) and not str(os.fspath(path)).strip()):
        raise InputError(file, field, path, "a file or directory path (not empty)")
    if not isinstance(path, (str, os.PathLike)):
        raise InputError(file, field, path, "a file or directory path (a str or a pathlib.Path)")
    return Path(path)


def _overwrite(file: str) -> str:
    """How a message names the overwrite switch: the flag on the command line, the argument in the API
    (as ``overwrite=True (--overwrite)``, which :func:`warpcat.cli.common.flags_for` turns into the flag)."""
    return "--overwrite" if file == "<command line>" else "overwrite=True (--overwrite)"


def _probe(directory: Path, final: Path) -> None:
    """Create ``directory`` (and its parents) and a probe file in it; OutputError naming ``final``."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=directory, prefix=".warpcat-probe.", suffix=".tmp")
    except OSError as e:
        raise OutputError(final, "write", e) from None
    os.close(fd)
    try:
        os.remove(probe)
    except OSError:
        pass


def check_output_file(path, overwrite: bool, field: str, file: str = "<api>") -> Path:
    """Check an output file before the work that produces it: not empty, not a directory, not an existing
    file unless ``overwrite`` (InputError naming ``field``), its directory writable (OutputError). The
    write itself is atomic (:mod:`warpcat.io.atomic`)."""
    p = check_output_path(path, field, file)
    if p.is_dir():
        raise InputError(file, field, str(p), "a file name (this is a directory)")
    if p.exists() and not overwrite:
        raise InputError(file, field, str(p), f"the file exists: pass {_overwrite(file)} to replace it, "
                                              "or choose another file")
    _probe(p.parent if str(p.parent) else Path("."), p)
    return p


def listed(names: Sequence[str], most: int = 8) -> str:
    """The first ``most`` names, comma-separated, and how many more there are: how errors name what a directory
    holds."""
    more = f" and {len(names) - most} more" if len(names) > most else ""
    return ", ".join(names[:most]) + more


def _matches(name: str, own: Sequence[str]) -> bool:
    return any(fnmatch.fnmatchcase(name, pattern) for pattern in own)


class ResultDir:
    """A result directory of a command, checked when made and written as a whole by :meth:`write`.

    path: the final directory; overwrite: replace a result there; own: the names (fnmatch patterns) of
    the files the command writes, e.g. :data:`RUN_FILES`; field, file: how errors name the argument
    (``"--out"``, ``"<command line>"``, or ``"out_dir"``, ``"<api>"``); what: the command, in messages.
    """

    def __init__(self, path, overwrite: bool, own: Sequence[str], field: str = "out_dir", file: str = "<api>",
                 what: str = "warpcat"):
        self.path = check_output_path(path, field, file)
        self.overwrite = bool(overwrite)
        self.own = tuple(own)
        self.field, self.file, self.what = field, file, what
        self.check()
        _probe(self.path.parent if str(self.path.parent) else Path("."), self.path)

    def _refuse(self, allowed: str) -> InputError:
        return InputError(self.file, self.field, str(self.path), allowed)

    def existing(self) -> list[str]:
        """The entries of the directory now (sorted; [] when it does not exist)."""
        if not self.path.exists():
            return []
        if not self.path.is_dir():
            raise self._refuse("a directory (this is a file)")
        try:
            return sorted(e.name for e in self.path.iterdir())
        except OSError as e:
            raise OutputError(self.path, "read", e) from None

    def check(self) -> list[str]:
        """The rules (see the module): InputError for a result without ``overwrite`` or foreign entries;
        returns the entries that a write will replace."""
        entries = self.existing()
        foreign = [e for e in entries if not (_matches(e, self.own) and (self.path / e).is_file())]
        if foreign:
            raise self._refuse(f"a new or empty directory, or one that holds only a result of {self.what}; this one "
                               f"also holds {listed(foreign)}, which {self.what} did not write and never deletes: "
                               "choose another directory (or move them)")
        if entries and not self.overwrite:
            raise self._refuse(f"a new or empty directory: this one holds a result ({listed(entries)}); pass "
                               f"{_overwrite(self.file)} to replace it, or choose another directory")
        return entries

    def write(self, writer: Callable[[Path], T]) -> T:
        """``writer(tmp)`` writes the result into a temporary sibling directory, which then replaces
        ``path`` as a whole; returns what ``writer`` returns, with paths under ``tmp`` (a Path or a list
        of them) given under ``path``. An OutputError of the writer names the final path."""
        parent = self.path.parent if str(self.path.parent) else Path(".")
        try:
            parent.mkdir(parents=True, exist_ok=True)
            tmp = Path(tempfile.mkdtemp(dir=parent, prefix=f".{self.path.name}{NEW_TAG}"))
            os.chmod(tmp, _DIR_MODE)
        except OSError as e:
            raise OutputError(self.path, "write", e) from None
        try:
            try:
                out = writer(tmp)
            except OutputError as e:
                raise OutputError(self._final(e.path, tmp), e.action, e.reason) from None
            self._commit(tmp)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return self._finals(out, tmp)

    def _final(self, path, tmp: Path) -> Path:
        p = Path(path)
        try:
            return self.path / p.relative_to(tmp)
        except ValueError:
            return p

    def _finals(self, out, tmp: Path):
        if isinstance(out, Path):
            return self._final(out, tmp)
        if isinstance(out, list):
            return [self._final(p, tmp) if isinstance(p, Path) else p for p in out]
        return out

    def _commit(self, tmp: Path) -> None:
        """Move ``tmp`` to ``path``: an old result moved aside first, removed last."""
        self.check()  # again: the directory may have changed while the command ran
        if not self.path.exists() or not any(self.path.iterdir()):
            try:
                os.replace(tmp, self.path)  # onto a missing or empty directory
            except OSError as e:
                raise OutputError(self.path, "write", e) from None
            return
        aside = Path(tempfile.mkdtemp(dir=tmp.parent, prefix=f".{self.path.name}{OLD_TAG}"))
        try:
            os.replace(self.path, aside)  # onto the empty directory just made
        except OSError as e:
            os.rmdir(aside)
            raise OutputError(self.path, "replace", e) from None
        try:
            os.replace(tmp, self.path)
        except BaseException as e:
            os.replace(aside, self.path)  # the old result back
            if isinstance(e, OSError):
                raise OutputError(self.path, "replace", e) from None
            raise
        shutil.rmtree(aside, ignore_errors=True)

