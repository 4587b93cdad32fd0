"""The sweep dataset on disk: its layout, the manifest, the lock of a sweep directory and the
provenance metadata of its Parquet files.

Layout of an output directory::

    DIR/manifest.json                       the sweep, its settings and the state of every batch
    DIR/variants.parquet                    the expanded design (variant, [design_point, replicate,]
                                            parameters, batch)
    DIR/summary/part-00000.parquet          one row per variant and pantograph, one file per batch
    DIR/timeseries/batch=0/part-00000.parquet   optional: long format, float32 channels

Every file is written atomically (:mod:`warpcat.io.atomic`: a temporary file in its own directory,
moved into place with :func:`os.replace`), so a file that exists is complete. A batch is complete when its summary part
exists, carries the sweep's spec hash and the batch's variant count (and, with time series, its
time-series part exists too): a resumed sweep skips exactly those.

Every Parquet file carries key-value metadata ``warpcat.*``: version, warp_version, git_commit,
spec (the sweep file's text), spec_sha256, base_case_sha256, device, dt_s, element_length_m,
created, kind, and batch / n_variants for part files.

``overwrite`` removes only what warpcat wrote there: the manifest, the design and the part files of the
batches that the manifest names (without a manifest: the parts that carry the design's spec hash),
warpcat's temporary files, and then the part folders if they are empty. Anything else in the directory
(a foreign file, a stray part) makes it refuse, naming those entries, and nothing is deleted.

:func:`read_summary` and :func:`read_timeseries` read only the part files of the batches that the
manifest names and that carry its spec hash, batch and variant count; a part of another sweep, a stray
or foreign file in the part folders, and a missing part of a batch the manifest marks done are
reported (:class:`SweepDataWarning`, and the frame's ``attrs["problems"]``), never silently counted or
dropped.

A write that fails (permissions, a full disk) raises :class:`warpcat.errors.OutputError` naming the
file and removes its temporary file; so does a directory that cannot be created or written.

While a sweep runs, ``DIR/.warpcat-sweep.lock`` (JSON: pid, host, process start, start time, command)
keeps a second sweep out of the directory (:mod:`warpcat.sweep.lock`); the lock of a process that no
longer runs on this host (a crashed or killed sweep) is taken over, with a note.
"""
from __future__ import annotations

import datetime
import functools
import json
import os
import shutil
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Iterable, Optional

import pandas as pd

from warpcat.errors import InputError, OutputError, WarpcatError, _os_error_text
from warpcat.io.atomic import TEMPORARY_NAME, _remove_quietly, atomic_write_text
from warpcat.io.outdir import listed
from warpcat.sweep.lock import LOCK, acquire_lock, release_lock
from warpcat.sweep.lock import check_writable as _check_writable
from warpcat.sweep.lock import make_dir as _make_dir
from warpcat.version import __version__

__all__ = ["read_metadata", "provenance", "summary_part", "timeseries_part", "batch_complete", "prepare_out_dir",
           "manifest", "write_manifest", "read_manifest", "read_summary", "read_variants", "read_timeseries",
           "OWN_ENTRIES", "MANIFEST", "VARIANTS", "LOCK", "acquire_lock", "release_lock", "sweep_files",
           "summary_parts", "SweepDataWarning"]

MANIFEST = "manifest.json"
VARIANTS = "variants.parquet"
OWN_ENTRIES = (MANIFEST, VARIANTS, "summary", "timeseries")
_TMP = TEMPORARY_NAME


class SweepDataWarning(UserWarning):
    """A sweep directory whose part files and manifest disagree (a part of another sweep, a stray file,
    a missing part): the rows read leave it out, and this says so."""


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
    """The installed Warp's version, or "unknown"."""
    try:
        import warp

        return str(getattr(warp, "__version__", None) or warp.config.version)
    except Exception:  # pragma: no cover
        return "unknown"


def now() -> str:
    """The local time with its UTC offset, to the second (ISO 8601)."""
    return datetime.datetime.now(datetime.timezone.utc).astimezone().isoformat(timespec="seconds")


def provenance(spec, device: str) -> dict:
    """Metadata common to every file of a sweep."""
    sc = spec.base_case.scenario
    return {
        "version": __version__,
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
    """The summary part file of ``batch``."""
    return Path(out_dir) / "summary" / f"part-{batch:05d}.parquet"


def timeseries_part(out_dir, batch: int) -> Path:
    """The time-series part file of ``batch`` (in its ``batch=N`` partition folder)."""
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
    ``overwrite`` (the sweep's own files are removed; other files make it refuse). The lock file
    (:data:`LOCK`, see :func:`acquire_lock`) does not count and is kept. Errors name the arguments
    of :func:`warpcat.sweep.run_sweep` (``out_dir``, ``resume``, ``overwrite``; file ``<api>``).
    """
    out = Path(out_dir)
    if resume and overwrite:
        raise InputError("<api>", "resume/overwrite", "both", "give at most one of them")
    if out.exists() and not out.is_dir():
        raise InputError("<api>", "out_dir", str(out), "a directory (this is a file)")
    try:
        entries = sorted(p.name for p in out.iterdir() if p.name != LOCK) if out.is_dir() else []
    except OSError as e:
        raise InputError("<api>", "out_dir", str(out), f"a readable directory ({_os_error_text(e)})") from None
    if not entries:
        _make_dir(out)
        _check_writable(out)
        return None
    top_foreign = [e for e in entries if e not in OWN_ENTRIES and not _TMP.match(e)]
    if resume:
        if not (out / MANIFEST).is_file():
            if not top_foreign and not _parts(out / "summary", "part-*.parquet"):
                # stopped while it started (the design written, not yet its manifest): start it again
                print(f"note: {out}: the sweep there stopped before its first batch; starting it again",
                      file=sys.stderr, flush=True)
                _check_writable(out)
                _remove_entries(out, entries)
                return None
            raise InputError("<api>", "out_dir", str(out),
                             f"resume=True (--resume) needs a sweep directory with {MANIFEST}; this one has none "
                             f"(it holds: {listed(entries)})")
        _check_writable(out)
        _clean_temporaries(out)
        return read_manifest(out)
    if not overwrite:
        raise InputError("<api>", "out_dir", str(out),
                         "the directory exists and is not empty: pass resume=True (--resume) to continue the sweep "
                         "in it, overwrite=True (--overwrite) to replace it, or choose another directory")
    own, foreign = sweep_files(out)
    if foreign:
        raise InputError("<api>", "out_dir", str(out),
                         "overwrite=True (--overwrite) only deletes what warpcat wrote; this directory also holds "
                         f"{listed(foreign)}, which it did not write (nothing was deleted): move them "
                         "or choose another directory")
    _check_writable(out)
    _remove_own(out, own)
    return None


def _manifest_or_none(out: Path) -> Optional[dict]:
    """The manifest of ``out`` if it has a readable one, else None."""
    try:
        doc = json.loads((out / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) else None


def _named_batches(man: Optional[dict]) -> dict:
    """batch -> its entry in the manifest ``man`` (the batches whose parts it names)."""
    out = {}
    for b in (man or {}).get("batches", []) or []:
        if isinstance(b, dict) and isinstance(b.get("batch"), int) and not isinstance(b.get("batch"), bool):
            out[b["batch"]] = b
    return out


def _spec_sha(path: Path) -> Optional[str]:
    try:
        return read_metadata(path).get("spec_sha256")
    except Exception:  # noqa: BLE001 -- not a Parquet file warpcat wrote
        return None


def sweep_files(out_dir) -> tuple[list[str], list[str]]:
    """(own, foreign): the entries of a sweep directory (paths relative to it, folders with a trailing
    ``/``) that warpcat wrote, and the others. Own: the manifest, the design, the summary and time-series
    parts of the batches that the manifest names (without a readable manifest: the parts that carry the
    design's spec hash), warpcat's temporary files in the sweep's folders and those folders. The lock
    file is neither (it is kept)."""
    out = Path(out_dir)
    man = _manifest_or_none(out)
    named = {str(summary_part(".", b)) for b in _named_batches(man)}
    named |= {str(timeseries_part(".", b)) for b in _named_batches(man)}
    spec_sha = man.get("spec_sha256") if man else (_spec_sha(out / VARIANTS) if (out / VARIANTS).is_file() else None)
    folders = {"summary", "timeseries"}
    own, foreign = [], []
    for p in sorted(out.rglob("*")):
        rel = p.relative_to(out).as_posix()
        parent = p.parent.relative_to(out).as_posix()
        in_own_folder = parent in (".", "summary", "timeseries") or (
            parent.startswith("timeseries/batch=") and "/" not in parent[len("timeseries/"):])
        if rel == LOCK:
            continue
        if p.is_dir() and not p.is_symlink():
            if rel in folders or (parent == "timeseries" and p.name.startswith("batch=")):
                own.append(rel + "/")
            elif not any(p.iterdir()):
                foreign.append(rel + "/")
            continue
        if (rel in (MANIFEST, VARIANTS) or (in_own_folder and _TMP.match(p.name)) or rel in named
                or (man is None and spec_sha and parent != "." and _spec_sha(p) == spec_sha)):
            own.append(rel)
        else:
            foreign.append(rel)
    return own, foreign


def _remove_own(out: Path, own: list[str]) -> None:
    """Remove warpcat's files of ``own`` (:func:`sweep_files`), then its folders where they are empty;
    OutputError naming the one that cannot go."""
    for rel in own:
        if not rel.endswith("/"):
            try:
                os.remove(out / rel)
            except FileNotFoundError:
                pass
            except OSError as err:
                raise OutputError(out / rel, "remove", err) from None
    for rel in sorted((r for r in own if r.endswith("/")), key=len, reverse=True):
        try:
            (out / rel).rmdir()
        except OSError:  # not empty: it holds something that is not warpcat's (refused above) or a race
            pass


def _remove_entries(out: Path, entries) -> None:
    """Remove the ``entries`` (files or folders) of ``out``; OutputError naming the one that cannot go."""
    for e in entries:
        p = out / e
        try:
            if p.is_dir():
                shutil.rmtree(p)
            else:
                os.remove(p)
        except OSError as err:
            raise OutputError(p, "remove", err) from None


def manifest(spec, device, scheduler, timeseries, batches, done, reports, created, complete, meta,
             run: Optional[dict] = None) -> dict:
    """The manifest of a sweep: the spec, its provenance (``meta``: :func:`provenance`), the settings of the
    run and the state of every batch of ``batches`` (``done``: the complete ones; ``reports``: their
    reports, by batch); ``run``: the last run's time budget (:func:`warpcat.sweep.progress.time_budget`)."""
    counts: dict = {}
    for r in reports.values():
        for s, c in r["status_counts"].items():
            counts[s] = counts.get(s, 0) + c
    return {
        "format": "warpcat-sweep/1", "sweep": spec.name, "description": spec.description,
        "spec_file": spec.source, "spec_sha256": spec.sha256, "base_case": spec.base_name,
        "base_case_sha256": spec.base_sha256, "warpcat_version": meta["version"],
        "warp_version": meta["warp_version"], "git_commit": meta["git_commit"], "device": device,
        "scheduler": scheduler, "timeseries": timeseries, "timeseries_rate_hz": spec.output.timeseries_rate_hz,
        "n_variants": sum(len(b["variants"]) for b in batches), "n_batches": len(batches),
        "n_design_points": spec.n_design_points, "replicates": spec.replicates,
        "created": created, "updated": now(), "complete": complete, "status_counts": counts,
        **({"run": run} if run is not None else {}),
        "batches": [
            {"batch": b["batch"], "group": b["group"], "n_variants": len(b["variants"]),
             "first_variant": b["variants"][0], "last_variant": b["variants"][-1],
             "memory_mb": b.get("memory_mb"), "done": b["batch"] in done,
             "part": str(summary_part(".", b["batch"])),
             **({k: reports[b["batch"]][k] for k in ("status_counts", "device", "host", "worker", "dt_s", "timings")
                 if k in reports[b["batch"]]} if b["batch"] in reports else {})}
            for b in batches
        ],
    }


def write_manifest(out_dir, manifest: dict) -> None:
    """Write the manifest (:func:`manifest`) of the sweep directory ``out_dir`` atomically."""
    atomic_write_text(Path(out_dir) / MANIFEST, json.dumps(manifest, indent=1, default=str))


def read_manifest(out_dir) -> dict:
    """The manifest of a sweep directory; InputError naming the file if it is missing or unreadable."""
    p = Path(out_dir) / MANIFEST
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise InputError(str(p), "manifest", str(p), f"a readable warpcat sweep manifest ({e})") from None


def _parts(folder: Path, pattern: str) -> list[Path]:
    return sorted(p for p in folder.glob(pattern) if p.is_file() and not _TMP.match(p.name))


def summary_parts(out_dir, kind: str = "summary") -> tuple[list[Path], list[str]]:
    """(parts, problems): the ``kind`` ("summary" or "timeseries") part files of a sweep directory that
    count, in batch order, and what is wrong with the others. A part counts when the manifest names its
    batch and its metadata carries the manifest's spec hash, the batch and the batch's variant count.
    Problems (each a sentence naming the file): a part of another sweep or batch, a file in the part
    folder that the manifest does not name (stray or foreign), a missing part of a batch marked done.
    Without a readable manifest no part counts (one problem says so)."""
    out = Path(out_dir)
    folder = out / kind
    found = sorted(p for p in folder.rglob("*") if p.is_file() and not _TMP.match(p.name)) if folder.is_dir() else []
    man = _manifest_or_none(out)
    if man is None:
        if not found:
            return [], []
        return [], [f"{out}: no readable {MANIFEST}: its {len(found)} {kind} part file(s) are not counted "
                    "(they cannot be checked against a sweep)"]
    path_of = summary_part if kind == "summary" else timeseries_part
    named = _named_batches(man)
    sha = man.get("spec_sha256")
    parts, problems = [], []
    expected = {path_of(out, b): (b, entry) for b, entry in named.items()}
    for p in found:
        if p not in expected:
            problems.append(f"{p}: not a part file that the manifest names (stray or foreign): not counted")
    for p, (b, entry) in sorted(expected.items(), key=lambda kv: kv[1][0]):
        if not p.is_file():
            if entry.get("done") and (kind == "summary" or man.get("timeseries")):
                problems.append(f"{p}: missing, though the manifest marks batch {b} done: its "
                                f"{entry.get('n_variants', '?')} variant(s) are not in the results (rerun with "
                                "--resume to recompute it)")
            continue
        try:
            meta = read_metadata(p)
        except Exception as e:  # noqa: BLE001 -- pyarrow raises several types for a damaged file
            raise WarpcatError(f"{p}: not a readable Parquet part file ({type(e).__name__}: {e}); delete it and "
                               "rerun with --resume to recompute its batch") from None
        if meta.get("spec_sha256") != sha:
            problems.append(f"{p}: a part of another sweep (spec sha256 {str(meta.get('spec_sha256'))[:12]}…, the "
                            f"manifest's {str(sha)[:12]}…): not counted")
        elif kind == "summary" and (meta.get("batch") != str(b)
                                    or meta.get("n_variants") != str(entry.get("n_variants"))):
            problems.append(f"{p}: holds batch {meta.get('batch')} with {meta.get('n_variants')} variant(s), the "
                            f"manifest's batch {b} has {entry.get('n_variants')}: not counted")
        else:
            parts.append(p)
    return parts, problems


def _report(problems: list[str], df: pd.DataFrame) -> pd.DataFrame:
    """``df`` with ``attrs["problems"]``; each problem also as a :class:`SweepDataWarning`."""
    for text in problems:
        warnings.warn(text, SweepDataWarning, stacklevel=3)
    df.attrs["problems"] = list(problems)
    return df


def read_summary(out_dir) -> pd.DataFrame:
    """The summary of a sweep directory: the part files that its manifest names (see
    :func:`summary_parts`), sorted by variant and pantograph. Parts left out are reported
    (:class:`SweepDataWarning`; ``attrs["problems"]`` of the frame)."""
    files, problems = summary_parts(out_dir, "summary")
    if not files:
        return _report(problems, pd.DataFrame())
    df = pd.concat([_read_part(f) for f in files], ignore_index=True)
    return _report(problems, df.sort_values(["variant", "pantograph"], kind="stable").reset_index(drop=True))


def _read_part(path: Path, **kw) -> pd.DataFrame:
    """One part file, or a WarpcatError naming it (a damaged file: not one that warpcat wrote)."""
    try:
        return pd.read_parquet(path, **kw)
    except Exception as e:  # noqa: BLE001 -- pyarrow raises several types for a damaged file
        raise WarpcatError(f"{path}: not a readable Parquet part file ({type(e).__name__}: {e}); delete it and "
                           "rerun with --resume to recompute its batch") from None


def read_variants(out_dir) -> pd.DataFrame:
    """The variants table of a sweep directory (``variants.parquet``)."""
    return pd.read_parquet(Path(out_dir) / VARIANTS)


def read_timeseries(out_dir, variants: Optional[Iterable[int]] = None) -> pd.DataFrame:
    """The time series of a sweep directory (long format, with the batch from the partition folder),
    optionally of some variants only: the parts that its manifest names (see :func:`summary_parts`)."""
    files, problems = summary_parts(out_dir, "timeseries")
    if not files:
        return _report(problems, pd.DataFrame())
    filters = [("variant", "in", [int(v) for v in variants])] if variants is not None else None
    frames = []
    for f in files:
        df = _read_part(f, filters=filters)
        frames.append(df.assign(batch=int(f.parent.name.split("=", 1)[1])))
    df = pd.concat(frames, ignore_index=True)
    return _report(problems, df.sort_values(["variant", "pantograph", "time_s"], kind="stable").reset_index(drop=True))
