"""Run sweep points on Dask distributed: a local cluster (one worker process per core) by
default, or an existing cluster at an address (docs/architecture.md, "Sweeps").

A worker that dies (segfault, OOM kill, os._exit) takes its point with it; the scheduler
reschedules the point once (`distributed.scheduler.allowed-failures` = 1), and a second
death makes it a KilledWorker, which becomes an error row. An exception inside a point is
already an error row (`point.run_point` never raises)."""

from __future__ import annotations

import os
from typing import Any, Callable, Iterable

ALLOWED_FAILURES = 1   # worker deaths a point may survive (one retry)
DASK_REQUIREMENT = "dask[distributed]==2026.11.0"   # installed on first use: scripts/sweep.sh


class EngineError(RuntimeError):
    """The engine could not start or reach its cluster."""


def engine_available() -> bool:
    """True when dask.distributed can be imported."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


def error_row(task: dict[str, Any], why: str) -> dict[str, Any]:
    """The row of a point the engine could not run (its worker died twice)."""
    return {"id": task["id"], "index": task["index"], **task["values"], "status": "error",
            "passed": False, "survived": False, "attempts": ALLOWED_FAILURES + 1,
            "error": why}


def run_tasks(tasks: Iterable[dict[str, Any]], on_row: Callable[[dict[str, Any]], None],
              fn: Callable[[dict[str, Any]], dict[str, Any]], address: str | None = None,
              workers: int | None = None) -> dict[str, Any]:
    """Run fn(task) for every task; call on_row(row) in the driver as each one finishes.
    Returns what the engine was: kind, address, workers."""
    import dask
    from distributed import Client, LocalCluster, as_completed
    from distributed.scheduler import KilledWorker

    tasks = list(tasks)
    dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_FAILURES,
                     "distributed.worker.daemon": False})
    cluster = None
    try:
        if address:
            client = Client(address, timeout=30)
        else:
            n = workers or os.cpu_count() or 1
            # One single-threaded worker process per core: the cores are pure Python (GIL).
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                   dashboard_address=":0", host="127.0.0.1")
            client = Client(cluster)
    except (OSError, TimeoutError) as exc:
        raise EngineError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
    try:
        info = {"kind": "dask.distributed", "address": client.scheduler.address,
                "workers": len(client.scheduler_info().get("workers", {})),
                "local": cluster is not None}
        futures = {client.submit(fn, t, key=f"point-{t['id']}", pure=False): t
                   for t in tasks}
        for fut in as_completed(futures):
            task = futures[fut]
            try:
                row = fut.result()
            except KilledWorker as exc:
                row = error_row(task, f"its worker died {ALLOWED_FAILURES + 1} times "
                                f"(KilledWorker: {exc})")
            except Exception as exc:  # noqa: BLE001 - a task exception is that point's error
                row = error_row(task, f"{type(exc).__name__}: {exc}")
                row["attempts"] = 1
            on_row(row)
        return info
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
