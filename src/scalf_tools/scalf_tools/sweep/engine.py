"""Run sweep points on Dask distributed: a local cluster (one worker process per core) by
default, or an existing cluster at an address (docs/architecture.md, "Sweeps").

A worker that dies (segfault, OOM kill, os._exit) takes its point with it, and the
scheduler reschedules the point. Dask's own count (`allowed-failures`) charges a death to
every task assigned to the dying worker, running or only queued there, so a point that
shares a worker with a crashing one could become an error row without ever running. The
engine therefore counts the deaths of each point itself: every attempt logs a start event
on the scheduler before it runs and a done event after, and a point whose attempts died
ALLOWED_FAILURES + 1 times becomes an error row on its next start. An exception inside a
point is already an error row (`point.run_point` never raises)."""

from __future__ import annotations

import functools
import os
import uuid
from typing import Any, Callable, Iterable

ALLOWED_FAILURES = 1   # worker deaths a point may survive (one retry)
DASK_ALLOWED_FAILURES = 10   # Dask's own backstop, above ours (it also charges queued tasks)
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


def deaths(client: Any, topic: str, point_id: str) -> int:
    """Attempts of point `point_id` on `topic` (one sweep run) that started and never
    finished: each one died with its worker. A finished point whose result was lost with a
    worker that died later runs again, and that is not a death."""
    n = 0
    for _, msg in client.get_events(topic):
        if isinstance(msg, dict) and msg.get("id") == point_id:
            n += 1 if msg.get("event") == "start" else -1
    return n


def attempt(fn: Callable[[dict[str, Any]], dict[str, Any]], topic: str,
            task: dict[str, Any]) -> dict[str, Any]:
    """One attempt of a point on a worker: the error row if its earlier attempts already
    died ALLOWED_FAILURES + 1 times, else run it between a start and a done event logged
    on the scheduler."""
    from distributed import get_client

    client = get_client()
    died = deaths(client, topic, task["id"])
    if died > ALLOWED_FAILURES:
        return error_row(task, f"its worker died {died} times while running it")
    client.log_event(topic, {"id": task["id"], "event": "start", "pid": os.getpid()})
    row = fn(task)
    client.log_event(topic, {"id": task["id"], "event": "done", "pid": os.getpid()})
    return row


def run_tasks(tasks: Iterable[dict[str, Any]], on_row: Callable[[dict[str, Any]], None],
              fn: Callable[[dict[str, Any]], dict[str, Any]], address: str | None = None,
              workers: int | None = None) -> dict[str, Any]:
    """Run fn(task) for every task; call on_row(row) in the driver as each one finishes.
    Returns what the engine was: kind, address, workers."""
    import dask
    from distributed import Client, LocalCluster, as_completed
    from distributed.scheduler import KilledWorker

    tasks = list(tasks)
    dask.config.set({"distributed.scheduler.allowed-failures": DASK_ALLOWED_FAILURES,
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
        run = functools.partial(attempt, fn, f"scalf-sweep-{uuid.uuid4().hex}")
        futures = {client.submit(run, t, key=f"point-{t['id']}", pure=False): t
                   for t in tasks}
        for fut in as_completed(futures):
            task = futures.pop(fut)
            try:
                row = fut.result()
            except KilledWorker as exc:
                row = error_row(task, f"Dask gave up on it after {DASK_ALLOWED_FAILURES + 1} "
                                f"worker deaths (KilledWorker: {exc})")
            except Exception as exc:  # noqa: BLE001 - a task exception is that point's error
                row = error_row(task, f"{type(exc).__name__}: {exc}")
                row["attempts"] = 1
            fut.release()  # its result is in the row: a later worker death does not rerun it
            on_row(row)
        return info
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
