"""Dask distributed benchmark: LocalCluster of 2 worker processes x 1 thread."""
from __future__ import annotations

import json
import os
import sys
import tempfile
import time

import dask
from dask.distributed import Client, LocalCluster, as_completed

from common import (die_always, die_first, noop, raise_first, report_memory,
                    busy_cpu, busy_fraction, cpu_delta, cpu_idle_snapshot, loadavg, median,
                    n_for_one_second, tree_cpu_s, wait_quiet)

R: dict = {"engine": "dask", "version": dask.__version__}


def start() -> tuple[LocalCluster, Client, float, float]:
    t0 = time.perf_counter()
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                           dashboard_address=None)
    client = Client(cluster)
    client.wait_for_workers(2)
    t_up = time.perf_counter() - t0
    client.submit(noop, -1).result()
    return cluster, client, t_up, time.perf_counter() - t0


def stop(cluster: LocalCluster, client: Client) -> float:
    t0 = time.perf_counter()
    client.close()
    cluster.close()
    return time.perf_counter() - t0


def bench_main() -> None:
    n1 = n_for_one_second()
    cluster, client, t_up, t_first = start()
    R.update(startup_workers_ready_s=t_up, startup_first_task_s=t_first)
    print(f"startup: workers ready {t_up:.3f}s, first task done {t_first:.3f}s")
    time.sleep(2)
    report_memory(R, "idle")

    me = os.getpid()
    walls, cpus = [], []
    for rep in range(3):
        q = wait_quiet()
        c0, t0 = tree_cpu_s(me), time.perf_counter()
        futs = [client.submit(noop, rep * 1000 + i) for i in range(200)]
        res = [f.result() for f in as_completed(futs)]
        walls.append(time.perf_counter() - t0)
        cpus.append(cpu_delta(c0, tree_cpu_s(me)))
        assert len(res) == 200
        del futs, res
    R["noop200_wall_s"] = walls
    R["noop200_cpu_s"] = cpus
    print(f"200 no-op (busy before {q}): wall {[round(w, 3) for w in walls]} -> per task "
          f"{[round(w / 200 * 1e3, 2) for w in walls]} ms; engine CPU per task "
          f"{[round(c / 200 * 1e3, 2) for c in cpus]} ms")

    wait_quiet()
    lats = []
    for i in range(50):
        t0 = time.perf_counter()
        client.submit(noop, 10_000 + i).result()
        lats.append(time.perf_counter() - t0)
    R["rtt_median_ms"] = median(lats) * 1e3
    print(f"round trip one task: median {median(lats) * 1e3:.2f} ms, "
          f"min {min(lats) * 1e3:.2f}, max {max(lats) * 1e3:.2f}")

    q = wait_quiet()
    a, c0 = cpu_idle_snapshot(), tree_cpu_s(me)
    t0 = time.perf_counter()
    futs = [client.submit(busy_cpu, n1, pure=False) for _ in range(20)]
    inner = [f.result() for f in as_completed(futs)]
    wall = time.perf_counter() - t0
    b, cpu = cpu_idle_snapshot(), cpu_delta(c0, tree_cpu_s(me))
    iw = sum(x[0] for x in inner)
    ic = sum(x[1] for x in inner)
    R.update(cpu20_wall_s=wall, cpu20_inner_wall_s=iw, cpu20_inner_cpu_s=ic, cpu20_tree_cpu_s=cpu,
             cpu20_busy=busy_fraction(a, b))
    print(f"20 x 1s CPU (busy before {q}): wall {wall:.3f}s, overhead vs 10s {wall - 10:.3f}s "
          f"= {(wall - 10) / 10 * 1e3:.0f} ms per task; in-task wall sum {iw:.2f}s "
          f"(mean {iw / 20:.3f}s), in-task CPU sum {ic:.2f}s -> wall overhead vs in-task "
          f"{wall - iw / 2:.3f}s; engine CPU beyond task loops {cpu - ic:.2f}s "
          f"({(cpu - ic) / 20 * 1e3:.0f} ms per task); machine busy {busy_fraction(a, b)}, "
          f"load {loadavg()}")
    del futs
    time.sleep(2)
    report_memory(R, "after")
    t_down = stop(cluster, client)
    R["shutdown_s"] = t_down
    print(f"shutdown: {t_down:.3f}s")


def bench_failures() -> None:
    tmp = tempfile.mkdtemp(prefix="dask_fail_")
    # allowed-failures: how many times a task may be on a worker that dies before it is
    # declared bad (KilledWorker). Default 3. Set 1 => one retry, then give up.
    print("default allowed-failures:", dask.config.get("distributed.scheduler.allowed-failures"))
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        cluster, client, _, _ = start()
        try:
            pids0 = sorted(client.run(os.getpid).values())
            t0 = time.perf_counter()
            r = client.submit(die_first, os.path.join(tmp, "m1"), pure=False).result()
            dt = time.perf_counter() - t0
            client.wait_for_workers(2)
            pids1 = sorted(client.run(os.getpid).values())
            print(f"die_first (allowed-failures=1): result {r} after {dt:.3f}s; "
                  f"worker pids before {pids0} after {pids1}")
            R["die_first_s"] = dt

            counter = os.path.join(tmp, "count")
            t0 = time.perf_counter()
            try:
                client.submit(die_always, counter, pure=False).result()
                print("die_always: unexpectedly succeeded")
            except Exception as e:  # KilledWorker expected
                dt = time.perf_counter() - t0
                n = len(open(counter).read())
                print(f"die_always (allowed-failures=1): {type(e).__name__} after {n} attempts, "
                      f"{dt:.3f}s: {str(e)[:150]}")
                R["die_always"] = {"exc": type(e).__name__, "attempts": n, "s": dt}

            # retries= covers exceptions raised by the task (not worker death)
            r = client.submit(raise_first, os.path.join(tmp, "m2"), retries=1, pure=False).result()
            print(f"raise_first with retries=1: {r}")
            try:
                client.submit(raise_first, os.path.join(tmp, "m3"), pure=False).result()
            except RuntimeError as e:
                print(f"raise_first with retries=0: RuntimeError({e})")
        finally:
            stop(cluster, client)


if __name__ == "__main__":
    print(f"load at start {loadavg()}")
    if "noprof" in sys.argv[1:]:
        dask.config.set({"distributed.worker.profile.enabled": False})
        R["profile"] = False
    if "fail" in sys.argv[1:]:
        bench_failures()
    else:
        bench_main()
    out = "dask_" + ("_".join(sys.argv[1:]) or "main") + ".json"
    with open(out, "w") as f:
        json.dump(R, f, indent=1)
