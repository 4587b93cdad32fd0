"""The checkpoint of a long ``validate --uncertainty`` run: every engine batch kept on disk as it finishes.

A 256-sample band of a full line is hours of CPU time (Wuhan-Guangzhou: about 45 s a run on 2 cores). With a
checkpoint directory (``--checkpoint DIR``, ``uncertainty(..., checkpoint=DIR)``) each finished batch's
statistics are written at once, and the same command run again reads them back and runs only the batches
still missing: a killed, interrupted or timed-out run loses at most the batch it was in.

Layout::

    DIR/checkpoint.json                the run this directory belongs to (see :func:`identity`)
    DIR/speed-350-batch-00000.parquet  one engine batch's rows of :func:`warpcat.uncertainty.run_design`

Each file is written atomically (:mod:`warpcat.io.atomic`), so a file that exists is complete. A batch is
only reused by the same run: the same case (its whole table, overrides included), parameters and ranges,
drawn values, batch size and device; the batch cut matters because an engine batch steps with the smallest
time step of its variants. Anything else is refused, naming what differs, and the directory is left as it
is. A directory that holds files warpcat did not write there is refused too. Each batch file records the
warpcat version and git commit that computed it; the result lists them (:attr:`Checkpoint.commits`).
"""
from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path

import numpy as np
import pandas as pd

from warpcat.errors import InputError, OutputError
from warpcat.io.atomic import TEMPORARY_NAME, atomic_write_text, write_parquet
from warpcat.io.outdir import check_output_path, listed
from warpcat.sweep.store import git_commit
from warpcat.version import __version__

__all__ = ["Checkpoint", "identity", "MARKER"]

#: the file that marks a checkpoint directory and says which run it belongs to
MARKER = "checkpoint.json"
_BATCH = re.compile(r"^speed-[0-9.]+-batch-\d{5}\.parquet$")
KIND = "warpcat validate --uncertainty checkpoint"


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def identity(case, params, values: np.ndarray, speeds, batch: int, device: str, method: str, seed: int) -> dict:
    """What makes two runs the same run: a batch of one may be reused by the other only when all of this agrees.
    ``case_sha256`` hashes the case's whole table (overrides included) and ``values_sha256`` the drawn values
    (so the method, samples, seed and ranges); the rest is there to say in words what differs."""
    raw = json.dumps(case.raw, sort_keys=True, default=str).encode()
    return {
        "kind": KIND,
        "case": case.name,
        "case_sha256": _sha256(raw),
        "method": method,
        "seed": int(seed),
        "samples": int(len(values)),
        "parameters": [[p.path, float(p.low), float(p.high)] for p in params],
        "values_sha256": _sha256(np.ascontiguousarray(values, dtype=np.float64).tobytes()),
        "speeds_kmh": [float(s) for s in speeds],
        "batch": int(batch),
        "device": str(device),
    }


class Checkpoint:
    """The checkpoint directory of one uncertainty run (module docstring). Made by :meth:`open`, which checks
    the directory and writes its marker; :meth:`load` and :meth:`save` read and write one batch's rows."""

    def __init__(self, path: Path, ident: dict):
        self.path = path
        self.identity = ident
        self.commit = git_commit()  # now, at the start: the code that runs (the checkout may move on meanwhile)
        self.reused = 0
        self.ran = 0
        self.commits: set[str] = set()

    @classmethod
    def open(cls, path, ident: dict) -> "Checkpoint":
        """The checkpoint in ``path`` for the run ``ident``: a new or empty directory becomes one; the
        directory of the same run is continued; anything else raises an InputError naming ``checkpoint``
        (the CLI: ``--checkpoint``)."""
        p = check_output_path(path, "checkpoint")

        def refuse(allowed: str):
            return InputError("<api>", "checkpoint", str(p), allowed)

        if p.exists() and not p.is_dir():
            raise refuse("a directory (this is a file)")
        try:
            entries = sorted(e.name for e in p.iterdir()) if p.exists() else []
        except OSError as e:
            raise OutputError(p, "read", e) from None
        foreign = [e for e in entries if e != MARKER and not _BATCH.match(e) and not TEMPORARY_NAME.match(e)]
        if foreign:
            raise refuse(f"a new or empty directory, or the checkpoint of this uncertainty run; this one holds "
                         f"{listed(foreign)}, which warpcat did not write there: choose another directory")
        if MARKER not in entries and any(_BATCH.match(e) for e in entries):
            raise refuse(f"a new or empty directory, or the checkpoint of this uncertainty run; this one holds batch "
                         f"files without its {MARKER}: choose another directory")
        if MARKER in entries:
            try:
                old = json.loads((p / MARKER).read_text())
            except (OSError, ValueError) as e:
                raise refuse(f"a checkpoint whose {MARKER} can be read ({e}): choose another directory") from None
            differ = [k for k in ident if old.get(k) != ident[k]]
            if differ:
                said = "; ".join(f"{k}: {_short(old.get(k))} there, {_short(ident[k])} now" for k in differ)
                raise refuse(f"the checkpoint of this same run; this one belongs to another ({said}): choose "
                             "another directory, or delete this one to start afresh")
        else:
            try:
                p.mkdir(parents=True, exist_ok=True)
            except OSError as e:
                raise OutputError(p, "create", e) from None
            atomic_write_text(p / MARKER, json.dumps(dict(ident, version=__version__), indent=1))
        return cls(p, ident)

    def batch_path(self, speed: float, batch: int) -> Path:
        return self.path / f"speed-{float(speed):g}-batch-{batch:05d}.parquet"

    def load(self, speed: float, batch: int):
        """The rows of a finished batch, or None when it has not run yet."""
        path = self.batch_path(speed, batch)
        if not path.exists():
            return None
        import pyarrow.parquet as pq

        try:
            table = pq.read_table(path)
        except Exception as e:  # noqa: BLE001 -- any unreadable file is named, with what to do
            raise InputError(str(path), "batch file", path.name, f"a readable Parquet file written by warpcat ({e}); "
                             "delete it to run that batch again") from None
        meta = table.schema.metadata or {}
        self.commits.add(meta.get(b"warpcat.git_commit", b"unknown").decode())
        self.reused += 1
        return table.to_pandas()

    def save(self, speed: float, batch: int, rows: pd.DataFrame) -> None:
        """Write one batch's rows (atomically), with the version and git commit that computed them."""
        write_parquet(rows, self.batch_path(speed, batch),
                      {"version": __version__, "git_commit": self.commit, "case": self.identity["case"],
                       "values_sha256": self.identity["values_sha256"], "batch": batch})
        self.commits.add(self.commit)
        self.ran += 1

    def summary(self) -> dict:
        return {"dir": str(self.path), "batches_reused": self.reused, "batches_run": self.ran,
                "git_commits": sorted(self.commits)}


def _short(value) -> str:
    text = json.dumps(value, default=str)
    return text if len(text) <= 60 else text[:57] + "..."
