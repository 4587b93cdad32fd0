"""The sweep dataset on disk: Parquet part files, the manifest, atomic writes and provenance metadata.

Layout of an output directory::

    DIR/manifest.json                       the sweep, its settings and the state of every batch
    DIR/variants.parquet                    the expanded design (variant, parameters, batch)
    DIR/summary/part-00000.parquet          one row per variant and pantograph, one file per batch
    DIR/timeseries/batch=0/part-00000.parquet   optional: long format, float32 channels

Every file is written to a temporary file in its own directory and moved into place with
:func:`os.replace`, so a file that exists is complete. A batch is complete when its summary part
exists, carries the sweep's spec hash and the batch's variant count (and, with time series, its
time-series part exists too): ``--resume`` skips exactly those.

Every Parquet file carries key-value metadata ``warpcat.*``: version, warp_version, git_commit,
spec (the sweep file's text), spec_sha256, base_case_sha256, device, dt_s, element_length_m,
created, kind, and batch / n_variants for part files.
"""
from __future__ import annotations

import datetime
import functools
import json
import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Iterable, Optional

import pandas as pd

__all__ = ["atomic_write_bytes", "atomic_write_text", "write_parquet", "read_metadata", "provenance",
           "summary_part", "timeseries_part", "batch_complete", "prepare_out_dir", "write_manifest",
           "read_manifest", "read_summary", "read_variants", "read_timeseries", "OWN_ENTRIES", "MANIFEST"]

MANIFEST = "manifest.json"
VARIANTS = "variants.parquet"
OWN_ENTRIES = (MANIFEST, VARIANTS, "summary", "timeseries")
_TMP = re.compile(r"^\..*\.tmp$")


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


def atomic_write_bytes(path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same directory and os.replace."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, _MODE)
        os.replace(tmp, path)
    except BaseException:
        _remove_quietly(tmp)
        raise


def atomic_write_text(path, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def _remove_quietly(path) -> None:
    try:
        os.remove(path)
    except OSError:
        pass


def write_parquet(df: pd.DataFrame, path, metadata: dict, schema=None) -> None:
    """Write ``df`` atomically as Parquet with ``warpcat.<key>`` key-value metadata."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(df, preserve_index=False, schema=schema)
    meta = dict(table.schema.metadata or {})
    meta.update({f"warpcat.{k}".encode(): str(v).encode() for k, v in metadata.items()})
    table = table.replace_schema_metadata(meta)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        pq.write_table(table, tmp)
        _fsync(tmp)
        os.chmod(tmp, _MODE)
        os.replace(tmp, path)
    except BaseException:
        _remove_quietly(tmp)
        raise


def read_metadata(path) -> dict:
    """The ``warpcat.*`` key-value metadata of a Parquet file (keys without the prefix)."""
    import pyarrow.parquet as pq

    meta = pq.read_schema(path).metadata or {}
    return {k.decode()[len("warpcat."):]: v.decode() for k, v in meta.items() if k.startswith(b"warpcat.")}


@functools.lru_cache(maxsize=1)
def git_commit() -> str:
    """The git commit of the warpcat source tree, or "unknown" (an installed package, no git)."""
    root = Path(__file__).resolve().parents[2]
    if not (root / ".git").exists():
        return "unknown"
    try:
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                             timeout=10)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() if out.returncode == 0 and out.stdout.strip() else "unknown"


def warp_version() -> str:
    try:
        import warp

        return str(getattr(warp, "__version__", None) or warp.config.version)
    except Exception:  # pragma: no cover
        return "unknown"


def now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).astimezone().isoformat(timespec="seconds")


def provenance(spec, device: str) -> dict:
    """Metadata common to every file of a sweep."""
    import warpcat

    sc = spec.base_case.scenario
    return {
        "version": warpcat.__version__,
        "warp_version": warp_version(),
        "git_commit": git_commit(),
        "sweep": spec.name,
        "spec": spec.text,
        "spec_sha256": spec.sha256,
        "spec_file": spec.source,
        "base_case": spec.base_name,
        "base_case_sha256": spec.base_sha256,
        "device": device,
        "time_step_s": sc.time_step_s if sc.time_step_s > 0 else "automatic (per batch: see dt_s)",
        "element_length_m": sc.element_length_m,
    }


def summary_part(out_dir, batch: int) -> Path:
    return Path(out_dir) / "summary" / f"part-{batch:05d}.parquet"


def timeseries_part(out_dir, batch: int) -> Path:
    return Path(out_dir) / "timeseries" / f"batch={batch}" / f"part-{batch:05d}.parquet"


def batch_complete(out_dir, batch: int, n_variants: int, spec_sha256: str, timeseries: bool) -> bool:
    """True when the batch's part files exist and belong to this sweep and batch."""
    part = summary_part(out_dir, batch)
    if not part.is_file():
        return False
    try:
        meta = read_metadata(part)
    except Exception:
        return False
    if (meta.get("spec_sha256") != spec_sha256 or meta.get("batch") != str(batch)
            or meta.get("n_variants") != str(n_variants)):
        return False
    if timeseries:
        ts = timeseries_part(out_dir, batch)
        if not ts.is_file():
            return False
        try:
            if read_metadata(ts).get("spec_sha256") != spec_sha256:
                return False
        except Exception:
            return False
    return True


def _clean_temporaries(out_dir: Path) -> None:
    for d in (out_dir, out_dir / "summary", out_dir / "timeseries", *(out_dir / "timeseries").glob("batch=*")):
        if d.is_dir():
            for f in d.iterdir():
                if f.is_file() and _TMP.match(f.name):
                    _remove_quietly(f)


def prepare_out_dir(out_dir, resume: bool, overwrite: bool) -> Optional[dict]:
    """Check and prepare the output directory; returns the existing manifest when resuming, else None.

    An existing non-empty directory is refused unless ``resume`` (it must hold a warpcat sweep) or
    ``overwrite`` (the sweep's own files are removed; other files make it refuse).
    """
    from warpcat.errors import InputError

    out = Path(out_dir)
    if resume and overwrite:
        raise InputError("<command line>", "--resume/--overwrite", "both", "give at most one of them")
    if out.exists() and not out.is_dir():
        raise InputError("<command line>", "--out", str(out), "a directory (this is a file)")
    entries = sorted(p.name for p in out.iterdir()) if out.is_dir() else []
    if not entries:
        out.mkdir(parents=True, exist_ok=True)
        return None
    foreign = [e for e in entries if e not in OWN_ENTRIES and not _TMP.match(e)]
    if resume:
        if not (out / MANIFEST).is_file():
            raise InputError("<command line>", "--out", str(out),
                             f"--resume needs a sweep directory with {MANIFEST}; this one has none "
                             f"(it holds: {', '.join(entries[:8])})")
        _clean_temporaries(out)
        return read_manifest(out)
    if not overwrite:
        raise InputError("<command line>", "--out", str(out),
                         "the directory exists and is not empty: pass --resume to continue the sweep in it, "
                         "--overwrite to replace it, or choose another directory")
    if foreign:
        raise InputError("<command line>", "--out", str(out),
                         "--overwrite only replaces a warpcat sweep directory; this one also holds "
                         f"{', '.join(foreign[:8])}: choose another directory")
    for e in entries:
        p = out / e
        if p.is_dir():
            shutil.rmtree(p)
        else:
            _remove_quietly(p)
    return None


def write_manifest(out_dir, manifest: dict) -> None:
    atomic_write_text(Path(out_dir) / MANIFEST, json.dumps(manifest, indent=1, default=str))


def read_manifest(out_dir) -> dict:
    from warpcat.errors import InputError

    p = Path(out_dir) / MANIFEST
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise InputError(str(p), "manifest", str(p), f"a readable warpcat sweep manifest ({e})") from None


def _parts(folder: Path, pattern: str) -> list[Path]:
    return sorted(p for p in folder.glob(pattern) if p.is_file() and not _TMP.match(p.name))


def read_summary(out_dir) -> pd.DataFrame:
    """The summary of a sweep directory: all part files, sorted by variant and pantograph."""
    files = _parts(Path(out_dir) / "summary", "part-*.parquet")
    if not files:
        return pd.DataFrame()
    df = pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)
    return df.sort_values(["variant", "pantograph"], kind="stable").reset_index(drop=True)


def read_variants(out_dir) -> pd.DataFrame:
    """The variants table of a sweep directory (``variants.parquet``)."""
    return pd.read_parquet(Path(out_dir) / VARIANTS)


def read_timeseries(out_dir, variants: Optional[Iterable[int]] = None) -> pd.DataFrame:
    """The time series of a sweep directory (long format, with the batch from the partition folder),
    optionally of some variants only."""
    files = _parts(Path(out_dir) / "timeseries", "batch=*/part-*.parquet")
    if not files:
        return pd.DataFrame()
    filters = [("variant", "in", [int(v) for v in variants])] if variants is not None else None
    frames = []
    for f in files:
        df = pd.read_parquet(f, filters=filters)
        frames.append(df.assign(batch=int(f.parent.name.split("=", 1)[1])))
    df = pd.concat(frames, ignore_index=True)
    return df.sort_values(["variant", "pantograph", "time_s"], kind="stable").reset_index(drop=True)
