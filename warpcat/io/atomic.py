"""The one atomic writer: a file that exists is complete.

Every output of warpcat (Parquet parts, JSON, PNG, HTML, Markdown) is written to a temporary file
in its own directory, flushed to disk (fsync) and moved into place with :func:`os.replace`. A
write that fails (permissions, a full disk) raises :class:`warpcat.errors.OutputError` naming the
final path (never the temporary name) and removes its temporary file; an interruption removes it
too. The file gets the permissions that :func:`open` would give (mkstemp's are 0600).
"""
from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path
from typing import Callable

from warpcat.errors import OutputError

__all__ = ["atomic_write_bytes", "atomic_write_text", "atomic_write_with", "write_parquet", "TEMPORARY_NAME"]

#: the names of the temporary files (``.NAME.XXXX.tmp``), which a crashed write may leave behind
TEMPORARY_NAME = re.compile(r"^\..*\.tmp$")


def _umask() -> int:
    old = os.umask(0)
    os.umask(old)
    return old


_MODE = 0o666 & ~_umask()  # what open() would give; mkstemp's files are 0600


def _fsync(path: str) -> None:
    try:
        with open(path, "rb") as f:
            os.fsync(f.fileno())
    except OSError:  # pragma: no cover (file systems without fsync)
        pass


def _remove_quietly(path) -> None:
    try:
        os.remove(path)
    except OSError:
        pass


def _temporary(path: Path) -> str:
    """A new temporary file next to ``path`` (its directory created); OutputError if that fails."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as e:
        raise OutputError(path, "write", e) from None
    os.close(fd)
    return tmp


def atomic_write_with(path, write: Callable[[str], None]) -> None:
    """``write(tmp)`` into a temporary file beside ``path``, fsync, then move it to ``path``.

    On any failure the temporary file is removed; an OSError (no permission, a full disk, ...)
    becomes an OutputError naming ``path``."""
    path = Path(path)
    tmp = _temporary(path)
    try:
        write(tmp)
        _fsync(tmp)
        os.chmod(tmp, _MODE)
        os.replace(tmp, path)
    except OSError as e:
        _remove_quietly(tmp)
        raise OutputError(path, "write", e) from None
    except BaseException:
        _remove_quietly(tmp)
        raise


def atomic_write_bytes(path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""

    def write(tmp):
        with open(tmp, "wb") as f:
            f.write(data)

    atomic_write_with(path, write)


def atomic_write_text(path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    atomic_write_bytes(path, text.encode("utf-8"))


def write_parquet(df, path, metadata: dict, schema=None) -> None:
    """Write the DataFrame ``df`` atomically as Parquet with ``warpcat.<key>`` key-value metadata
    (``schema``: an optional pyarrow schema for the columns)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(df, preserve_index=False, schema=schema)
    meta = dict(table.schema.metadata or {})
    meta.update({f"warpcat.{k}".encode(): str(v).encode() for k, v in metadata.items()})
    table = table.replace_schema_metadata(meta)
    atomic_write_with(path, lambda tmp: pq.write_table(table, tmp))
