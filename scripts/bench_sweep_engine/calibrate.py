"""Calibrate a ~1 s pure-Python busy loop and measure a stdlib baseline (Pool of 2)."""
from __future__ import annotations

import json
import multiprocessing as mp
import time

from common import CALIB, busy, busy_fraction, cpu_idle_snapshot, loadavg, median


def main() -> None:
    t = busy(2_000_000)
    n = int(2_000_000 / t)
    for _ in range(2):  # refine
        t = busy(n)
        n = int(n / t)
    runs = [busy(n) for _ in range(5)]
    CALIB.write_text(json.dumps({"n_1s": n, "runs_s": runs}))
    print(f"n_1s={n} single-process runs: {[round(r, 3) for r in runs]} median={median(runs):.3f}")

    # stdlib baseline: 20 one-second tasks on a Pool of 2 processes (ideal 10 s)
    a = cpu_idle_snapshot()
    t0 = time.perf_counter()
    with mp.get_context("spawn").Pool(2) as pool:
        t1 = time.perf_counter()
        inner = pool.map(busy, [n] * 20, chunksize=1)
    wall = time.perf_counter() - t0
    b = cpu_idle_snapshot()
    print(f"Pool(2) spawn: start {t1 - t0:.3f}s, 20x1s wall {wall:.3f}s "
          f"(in-task sum {sum(inner):.2f}s, mean {sum(inner) / 20:.3f}s), "
          f"overhead {wall - 10:.3f}s, machine busy {busy_fraction(a, b)}, load {loadavg()}")


if __name__ == "__main__":
    main()
