"""Running the batches of a sweep on a Dask cluster: one task per batch (:func:`run_dask`), a
connection to a running scheduler (:func:`connect`) or a local cluster of CPU processes
(:func:`local_cluster`). ``dask.distributed`` is optional: it is imported only here, when needed.
"""
from __future__ import annotations

import time
from typing import Any, Callable, Optional

from warpcat.errors import InputError
from warpcat.sweep.batch import run_batch
from warpcat.sweep.plan import device_kind

__all__ = ["require_dask", "connect", "local_cluster", "run_dask"]


def require_dask(argument: str, value: Any) -> None:
    """InputError naming the API ``argument`` (``"client"`` or ``"workers"``) if dask.distributed is
    not installed."""
    try:
        import dask.distributed  # noqa: F401
    except ImportError:
        raise InputError("<api>", argument, value,
                         'needs dask.distributed: pip install "dask[distributed]" (or pip install -e ".[cluster]")'
                         ) from None


def connect(address: str):
    """A ``dask.distributed.Client`` of the scheduler at ``address``; InputError (argument ``client``)
    if there is none."""
    from dask.distributed import Client

    try:
        return Client(address, timeout="10s")
    except (OSError, TimeoutError, ValueError) as e:
        raise InputError("<api>", "client", address,
                         f"the address of a running Dask scheduler, e.g. tcp://host:8786 ({e})") from None


def local_cluster(workers: int):
    """(LocalCluster, Client) of ``workers`` single-threaded processes on this machine."""
    from dask.distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
    return cluster, Client(cluster)


def run_dask(client, jobs: list, device: str, resources: Optional[dict], finished: Callable[[dict], None],
             stop=None) -> list[str]:
    """Submit one task per batch (:func:`~warpcat.sweep.batch.run_batch`) and call ``finished(report)``
    as each completes; returns the errors of batches that failed on the cluster (a lost worker, a
    failed write: retried by a resumed sweep). An InputError of a task is raised. ``resources``: the
    tasks' Dask resources (default ``{"GPU": 1}`` on a CUDA device). When ``stop.requested`` becomes
    true, the remaining tasks are cancelled (a batch already running on a worker still finishes)."""
    from dask.distributed import as_completed

    if resources is None and device_kind(device) == "cuda":
        resources = {"GPU": 1}
    futures = []
    for job in jobs:
        kw: dict = {"pure": False, "key": f"warpcat-batch-{job.spec.sha256[:10]}-{job.batch:05d}-{time.time_ns()}"}
        if resources:
            kw["resources"] = resources
        futures.append(client.submit(run_batch, job, **kw))
    errors = []
    try:
        for fut in as_completed(futures):
            try:
                report = fut.result()
            except InputError:
                raise
            except Exception as e:  # noqa: BLE001 -- a lost worker or a failed write: retried by --resume
                errors.append(f"{type(e).__name__}: {e}")
                continue
            finished(report)
            if stop is not None and stop.requested:
                for f in futures:  # the batches running on workers finish (their part files are complete)
                    f.cancel()
                break
    except BaseException:
        for f in futures:
            f.cancel()
        raise
    return errors
