"""The engine systems (statics and arrays) of many lines over the host's cores.

A sweep whose variants are each their own line (a Latin hypercube over tensions, replicates of a
line as built) spends its host time in :func:`warpcat.model.system.build_system`: about 0.1-0.3 s of
one core per benchmark-55m line, while the engine runs a whole batch in seconds. :class:`StaticsPool`
builds them in worker processes, one task per group of variants that share a line, so that a line is
solved once (the process-wide cache of :func:`~warpcat.model.system.line_statics` works inside each
worker).

Why ``fork`` (Linux only; elsewhere the statics are built in the process): ``spawn`` and
``forkserver`` re-import the user's main module in every worker, which runs a plain script's sweep
again unless it has an ``if __name__ == "__main__"`` guard; warpcat must not demand one. A fork is
safe here because the pool forks all its workers at once in :meth:`StaticsPool.start`, from the
thread that runs the sweep, before the sweep starts its own threads, and the workers run NumPy and
SciPy only, never Warp or CUDA (a CUDA context does not survive a fork, and the workers never touch
it). Python 3.12 warns about a fork in a process with threads (the CUDA driver's): that warning is
silenced for this one fork, for the reason above. Should a worker die anyway (or a task fail to reach it), the pool is
given up and the batch is built in the process (:meth:`StaticsPool.build` says so once on stderr).

The systems come back pickled; a batch recognises shared lines by the digest of their arrays
(:class:`warpcat.engine.Batch`), not by object identity, so it shares them as before.

The arithmetic is the same code on the same inputs: a system built in a worker equals the one built
in the process bit for bit (``tests/test_statics_pool.py``), and so do the sweep's results.

Errors: :func:`build_one` turns a failure into (kind, message), kind "invalid_input" for an
:class:`~warpcat.errors.InputError`, "statics_failed" otherwise, in the process and in a worker alike
(the exceptions themselves are not sent between processes).
"""
from __future__ import annotations

import math
import multiprocessing
import pickle
import sys
import warnings
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Optional

from warpcat.errors import InputError, SimulationError
from warpcat.model.system import System, build_system

__all__ = ["StaticsPool", "build_one", "build_here", "line_key", "MIN_LINES", "POOL_AVAILABLE"]

#: worker processes are used only where ``fork`` exists (see the module docstring)
POOL_AVAILABLE = sys.platform.startswith("linux")

#: a batch with fewer distinct lines than this is built in the process (a pool would not pay)
MIN_LINES = 8
#: tasks per worker: several, so that a worker that drew slow lines does not hold up the others
_TASKS_PER_WORKER = 4


def line_key(case) -> tuple:
    """What a variant's statics depend on (the key of the line cache): its catenary and element length."""
    return repr(case.catenary), float(case.scenario.element_length_m)


def build_one(case) -> tuple[Optional[System], str, str]:
    """(system, "", "") or (None, kind, message): kind "invalid_input" or "statics_failed"."""
    try:
        return build_system(case), "", ""
    except InputError as e:
        return None, "invalid_input", str(e)
    except SimulationError as e:
        return None, "statics_failed", str(e)
    except Exception as e:  # noqa: BLE001 -- any failure of one variant's statics is reported, not raised
        return None, "statics_failed", f"{type(e).__name__}: {e}"


def build_here(cases: dict) -> dict:
    """{variant: case} -> {variant: build_one(case)} in this process, in the order of ``cases``."""
    return {vid: build_one(case) for vid, case in cases.items()}


def _ready() -> bool:
    return True


def _build_task(payload: bytes) -> list:
    """A worker's task: pickled [(variant, case), ...] -> [(variant, build_one(case)), ...]. The parent
    pickles the task itself (:meth:`StaticsPool.build`), so that a task that cannot be pickled fails
    there, at once, and never inside the executor's own thread (where CPython 3.11 then hangs at exit)."""
    return [(vid, build_one(case)) for vid, case in pickle.loads(payload)]


class StaticsPool:
    """Worker processes that build engine systems; a context manager (``with StaticsPool(2) as pool``).

    workers: the number of processes (>= 2). :meth:`start` forks them (call it from the thread that
    runs the sweep, before it starts other threads); :meth:`build` starts them itself otherwise.
    """

    def __init__(self, workers: int):
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 2:
            raise ValueError(f"workers = {workers!r}: an integer >= 2 (one process builds in-process)")
        if not POOL_AVAILABLE:
            raise ValueError(f"no statics worker processes on {sys.platform} (fork is Linux-only here)")
        self.workers = workers
        self._executor: Optional[ProcessPoolExecutor] = None
        self._broken = False

    def __enter__(self) -> "StaticsPool":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def start(self) -> "StaticsPool":
        """Fork every worker now (all at once: ProcessPoolExecutor forks them before its own thread starts)."""
        if self._executor is None and not self._broken:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", DeprecationWarning)  # "multi-threaded, fork()": see the docstring
                self._executor = ProcessPoolExecutor(max_workers=self.workers,
                                                     mp_context=multiprocessing.get_context("fork"))
                self._executor.submit(_ready).result()
        return self

    def close(self) -> None:
        if self._executor is not None:
            self._executor.shutdown(wait=True, cancel_futures=True)
            self._executor = None

    def _stop_workers(self) -> None:
        """After a failure: end the workers that still live (a pending task would keep them, and the
        interpreter's exit would wait for them), then shut the executor down."""
        executor, self._executor = self._executor, None
        if executor is None:
            return
        for proc in list(getattr(executor, "_processes", {}).values()):  # no public way before Python 3.14
            if proc.is_alive():
                proc.terminate()
        executor.shutdown(wait=True, cancel_futures=True)

    def build(self, cases: dict) -> dict:
        """{variant: case} -> {variant: build_one(case)}, in the order of ``cases``: the variants of one
        line in one task; in this process when they hold fewer than :data:`MIN_LINES` distinct lines
        (a pool would not pay) or after the pool failed."""
        groups: dict = {}
        for vid, case in cases.items():
            groups.setdefault(line_key(case), []).append((vid, case))
        if self._broken or len(groups) < MIN_LINES:
            return build_here(cases)
        lines = list(groups.values())
        per_task = max(1, math.ceil(len(lines) / (self.workers * _TASKS_PER_WORKER)))
        tasks = [[item for group in lines[i:i + per_task] for item in group] for i in range(0, len(lines), per_task)]
        out: dict = {}
        try:
            payloads = [pickle.dumps(t, protocol=pickle.HIGHEST_PROTOCOL) for t in tasks]
            self.start()
            for future in [self._executor.submit(_build_task, b) for b in payloads]:
                out.update(future.result())
        except Exception as e:  # noqa: BLE001 -- a dead worker, a task that could not be sent: never lose the batch
            self._broken = True
            self._stop_workers()
            why = "a statics worker process died" if isinstance(e, BrokenProcessPool) else \
                f"the statics worker processes failed ({type(e).__name__})"
            print(f"warning: {why} ({e}); building the statics in this process from now on", file=sys.stderr)
            return build_here(cases)
        return {vid: out[vid] for vid in cases}
