"""Ray benchmark: local ray.init(num_cpus=2), tasks with num_cpus=1 (2 concurrent workers)."""
from __future__ import annotations

import json
import os
import sys
import tempfile
import time

os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # no telemetry attempts
import ray  # noqa: E402

import common  # noqa: E402

from common import (report_memory,  # noqa: E402
                    busy_cpu, busy_fraction, cpu_delta, cpu_idle_snapshot, loadavg,  # noqa: E402
                    median, n_for_one_second, tree_cpu_s, wait_quiet)

R: dict = {"engine": "ray", "version": ray.__version__}
SCALE = next((float(a.split("=")[1]) for a in sys.argv[1:] if a.startswith("scale=")), 1.0)


noop = ray.remote(common.noop)


@ray.remote
def pid_sleep(s: float) -> int:
    time.sleep(s)
    return os.getpid()


busy_remote = ray.remote(busy_cpu)


# system failures (worker died): retry once, then error
die_first = ray.remote(max_retries=1)(common.die_first)
die_always = ray.remote(max_retries=1)(common.die_always)
raise_first = ray.remote(common.raise_first)


def start() -> tuple[float, float, float]:
    t0 = time.perf_counter()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    t_init = time.perf_counter() - t0
    ray.get(noop.remote(-1))
    t_first = time.perf_counter() - t0
    pids = ray.get([pid_sleep.remote(0.2) for _ in range(2)])
    assert len(set(pids)) == 2, pids
    t_two = time.perf_counter() - t0 - 0.2
    return t_init, t_first, t_two


def stop() -> float:
    t0 = time.perf_counter()
    ray.shutdown()
    return time.perf_counter() - t0


def as_completed(refs: list) -> list:
    """Collect results one by one as they finish, like dask's as_completed."""
    out, pending = [], list(refs)
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        out.append(ray.get(done[0]))
    return out


def bench_main() -> None:
    n1 = int(n_for_one_second() * SCALE)
    t_init, t_first, t_two = start()
    R.update(startup_init_s=t_init, startup_first_task_s=t_first, startup_two_workers_s=t_two)
    print(f"startup: ray.init {t_init:.3f}s, first task done {t_first:.3f}s, "
          f"2 workers busy {t_two:.3f}s")
    time.sleep(2)
    report_memory(R, "idle")

    me = os.getpid()
    walls, cpus = [], []
    for rep in range(3):
        q = wait_quiet(20)
        c0, t0 = tree_cpu_s(me), time.perf_counter()
        res = as_completed([noop.remote(rep * 1000 + i) for i in range(200)])
        walls.append(time.perf_counter() - t0)
        cpus.append(cpu_delta(c0, tree_cpu_s(me)))
        assert len(res) == 200
    R["noop200_wall_s"] = walls
    R["noop200_cpu_s"] = cpus
    print(f"200 no-op (busy before {q}): wall {[round(w, 3) for w in walls]} -> per task "
          f"{[round(w / 200 * 1e3, 2) for w in walls]} ms; engine CPU per task "
          f"{[round(c / 200 * 1e3, 2) for c in cpus]} ms")

    wait_quiet(20)
    lats = []
    for i in range(50):
        t0 = time.perf_counter()
        ray.get(noop.remote(10_000 + i))
        lats.append(time.perf_counter() - t0)
    R["rtt_median_ms"] = median(lats) * 1e3
    print(f"round trip one task: median {median(lats) * 1e3:.2f} ms, "
          f"min {min(lats) * 1e3:.2f}, max {max(lats) * 1e3:.2f}")

    q = wait_quiet(20)
    a, c0 = cpu_idle_snapshot(), tree_cpu_s(me)
    t0 = time.perf_counter()
    inner = as_completed([busy_remote.remote(n1) for _ in range(20)])
    wall = time.perf_counter() - t0
    b, cpu = cpu_idle_snapshot(), cpu_delta(c0, tree_cpu_s(me))
    iw = sum(x[0] for x in inner)
    ic = sum(x[1] for x in inner)
    ideal = 10 * SCALE
    R.update(scale=SCALE, cpu20_wall_s=wall, cpu20_inner_wall_s=iw, cpu20_inner_cpu_s=ic,
             cpu20_tree_cpu_s=cpu, cpu20_busy=busy_fraction(a, b))
    print(f"20 x {SCALE}s CPU (busy before {q}): wall {wall:.3f}s, overhead vs {ideal}s "
          f"{wall - ideal:.3f}s = {(wall - ideal) / 10 * 1e3:.0f} ms per task; in-task wall sum "
          f"{iw:.2f}s (mean {iw / 20:.3f}s), in-task CPU sum {ic:.2f}s -> wall overhead vs "
          f"in-task {wall - iw / 2:.3f}s; engine CPU beyond task loops {cpu - ic:.2f}s "
          f"({(cpu - ic) / 20 * 1e3:.0f} ms per task); machine busy {busy_fraction(a, b)}, "
          f"load {loadavg()}")
    time.sleep(2)
    report_memory(R, "after")
    t_down = stop()
    R["shutdown_s"] = t_down
    print(f"shutdown: {t_down:.3f}s")


def bench_failures() -> None:
    tmp = tempfile.mkdtemp(prefix="ray_fail_")
    start()
    try:
        pids0 = sorted(set(ray.get([pid_sleep.remote(0.2) for _ in range(2)])))
        t0 = time.perf_counter()
        r = ray.get(die_first.remote(os.path.join(tmp, "m1")))
        dt = time.perf_counter() - t0
        print(f"die_first (max_retries=1): result {r} after {dt:.3f}s; "
              f"worker pids before {pids0}")
        R["die_first_s"] = dt

        counter = os.path.join(tmp, "count")
        t0 = time.perf_counter()
        try:
            ray.get(die_always.remote(counter))
            print("die_always: unexpectedly succeeded")
        except Exception as e:  # WorkerCrashedError expected
            dt = time.perf_counter() - t0
            n = len(open(counter).read())
            print(f"die_always (max_retries=1): {type(e).__name__} after {n} attempts, "
                  f"{dt:.3f}s: {str(e)[:150]!r}")
            R["die_always"] = {"exc": type(e).__name__, "attempts": n, "s": dt}

        # application exceptions are retried only with retry_exceptions=True
        r = ray.get(raise_first.options(max_retries=1, retry_exceptions=True)
                    .remote(os.path.join(tmp, "m2")))
        print(f"raise_first with max_retries=1, retry_exceptions=True: {r}")
        try:
            ray.get(raise_first.options(max_retries=1).remote(os.path.join(tmp, "m3")))
        except Exception as e:
            print(f"raise_first with retry_exceptions=False (default): {type(e).__name__}")
    finally:
        stop()


if __name__ == "__main__":
    print(f"load at start {loadavg()}")
    if "fail" in sys.argv[1:]:
        bench_failures()
    else:
        bench_main()
    out = "ray_" + ("_".join(sys.argv[1:]) or "main") + ".json"
    with open(out, "w") as f:
        json.dump(R, f, indent=1)
