"""The lock of a sweep directory, and the checks that it can be created and written.

While a sweep runs, ``DIR/.warpcat-sweep.lock`` (JSON: pid, host, process start, start time, command)
keeps a second sweep out of the directory (:func:`acquire_lock`, :func:`release_lock`); the lock of a
process that no longer runs on this host (a crashed or killed sweep) is taken over, with a note.
"""
from __future__ import annotations

import json
import os
import socket
import sys
import tempfile
from pathlib import Path
from typing import Optional

from warpcat.errors import InputError, OutputError
from warpcat.io.atomic import _remove_quietly, _temporary

__all__ = ["LOCK", "acquire_lock", "release_lock", "make_dir", "check_writable"]

LOCK = ".warpcat-sweep.lock"


def _now() -> str:
    import datetime

    return datetime.datetime.now(datetime.timezone.utc).astimezone().isoformat(timespec="seconds")


def make_dir(out: Path) -> None:
    """Create ``out`` (and its parents); OutputError naming it if that fails (exit code 1)."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutputError(out, "create the directory", e) from None


def check_writable(out: Path) -> None:
    """OutputError (exit code 1) unless a file can be created in ``out`` (a probe file, removed at once).

    os.access is not enough: root ignores the mode bits, read-only mounts and quotas show only on writing."""
    try:
        fd, probe = tempfile.mkstemp(dir=out, prefix=".warpcat-probe.", suffix=".tmp")
    except OSError as e:
        raise OutputError(out, "write into the directory", e) from None
    os.close(fd)
    _remove_quietly(probe)


# --------------------------------------------------------------------------------------------------
# The lock of a sweep directory
# --------------------------------------------------------------------------------------------------


def _process_start(pid: int) -> Optional[str]:
    """The start time of process ``pid`` in clock ticks since boot (Linux /proc), None elsewhere."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            stat = f.read().decode("ascii", "replace")
    except OSError:
        return None
    fields = stat[stat.rfind(")") + 2:].split()  # after "pid (comm) "; comm may hold spaces
    return fields[19] if len(fields) > 19 else None


def _process_running(pid: int, start: Optional[str]) -> bool:
    """Whether process ``pid`` runs on this host (not a zombie; the same process if ``start`` is known)."""
    if not isinstance(pid, int) or isinstance(pid, bool) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # PermissionError: it exists, under another user
        pass
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            stat = f.read().decode("ascii", "replace")
        if stat[stat.rfind(")") + 2:].split()[0] in ("Z", "X"):  # killed, not yet reaped
            return False
    except (OSError, IndexError):
        pass
    now_start = _process_start(pid)
    return not (start and now_start and start != now_start)  # a pid reused by another process


def _read_lock(lock: Path) -> Optional[dict]:
    """The lock's content; {} for an unreadable one, None when it is gone."""
    try:
        text = lock.read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError):
        return {}
    try:
        doc = json.loads(text)
    except ValueError:
        return {}
    return doc if isinstance(doc, dict) else {}


def _create_exclusive(lock: Path, text: str) -> bool:
    """Create ``lock`` with ``text`` unless it exists (False); complete or absent, never half-written."""
    tmp = _temporary(lock)
    try:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
        try:
            os.link(tmp, lock)  # atomic, fails if the lock exists
        except FileExistsError:
            return False
        except OSError as e:
            if e.errno not in (1, 38, 95):  # EPERM/ENOSYS/EOPNOTSUPP: no hard links on this file system
                raise
            try:
                fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                return False
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(text)
        return True
    except OSError as e:
        raise OutputError(lock, "create the lock file", e) from None
    finally:
        _remove_quietly(tmp)


def _describe_holder(doc: dict) -> str:
    who = f"pid {doc.get('pid', '?')} on host {doc.get('host', '?')}"
    if doc.get("started"):
        who += f", started {doc['started']}"
    if doc.get("command"):
        who += f": {doc['command']}"
    return who


def acquire_lock(out_dir, note=None) -> Path:
    """Create the lock file of the sweep directory ``out_dir`` (created if needed); returns its path.

    Another running sweep's lock makes it refuse (InputError naming the holder's pid and host). A lock
    whose process no longer runs on this host (a crashed or killed sweep) is taken over, and
    ``note(text)`` (default: print to stderr) says so. A lock of another host cannot be checked: it is
    respected, and the message says how to remove it. Errors name the argument ``out_dir`` of
    :func:`warpcat.sweep.run_sweep` (file ``<api>``).
    """
    out = Path(out_dir)
    note = note or (lambda text: print(text, file=sys.stderr, flush=True))
    make_dir(out)
    check_writable(out)
    lock = out / LOCK
    me = {"pid": os.getpid(), "host": socket.gethostname(), "process_start": _process_start(os.getpid()),
          "started": _now(), "command": " ".join(sys.argv)}
    text = json.dumps(me, indent=1)
    for _ in range(5):
        if _create_exclusive(lock, text):
            return lock
        holder = _read_lock(lock)
        if holder is None:  # released meanwhile: try again
            continue
        if holder:
            same_host = holder.get("host") == me["host"]
            if not same_host:
                raise InputError("<api>", "out_dir", str(out),
                                 f"another warpcat sweep holds this directory ({_describe_holder(holder)}); "
                                 f"it runs on another host, so its state cannot be checked from here: if it is "
                                 f"no longer running, delete {lock}")
            if _process_running(holder.get("pid"), holder.get("process_start")):
                raise InputError("<api>", "out_dir", str(out),
                                 f"another warpcat sweep is running in this directory ({_describe_holder(holder)}): "
                                 "wait for it to finish, or choose another directory")
            what = f"of a sweep that no longer runs ({_describe_holder(holder)})"
        else:
            what = "that is unreadable (not a warpcat lock, or damaged)"
        # take over: move the stale lock aside (only one taker succeeds), check it is the one we read
        aside = out / f".{LOCK}.stale-{os.getpid()}.tmp"
        try:
            os.rename(lock, aside)
        except FileNotFoundError:
            continue
        except OSError as e:
            raise OutputError(lock, "take over the stale lock file", e) from None
        moved = _read_lock(aside)
        if moved != holder:  # another process took it over first: give its lock back
            try:
                os.rename(aside, lock)
            except OSError:
                pass
            continue
        _remove_quietly(aside)
        note(f"note: {out}: taking over the lock file {what}")
    raise InputError("<api>", "out_dir", str(out),
                     f"the lock file {lock} could not be taken (other sweeps are starting in this directory)")


def release_lock(lock: Optional[Path]) -> None:
    """Remove the lock file if it is still this process's."""
    if lock is None:
        return
    doc = _read_lock(Path(lock))
    if doc and doc.get("pid") == os.getpid() and doc.get("host") == socket.gethostname():
        _remove_quietly(lock)
