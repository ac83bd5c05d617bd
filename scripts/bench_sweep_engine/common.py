"""Shared helpers for the engine benchmarks: busy loop, process-tree memory, machine load."""
from __future__ import annotations

import json
import os
import time
from pathlib import Path

CALIB = Path(__file__).with_name("calib.json")


def busy(n: int) -> float:
    """Pure-Python CPU loop of n iterations; returns its own elapsed seconds."""
    t0 = time.perf_counter()
    x = 0
    for i in range(n):
        x += i * i
    return time.perf_counter() - t0


def n_for_one_second() -> int:
    """Iteration count calibrated by calibrate.py."""
    return int(json.loads(CALIB.read_text())["n_1s"])


def _proc_children() -> dict[int, list[int]]:
    kids: dict[int, list[int]] = {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            stat = Path(f"/proc/{d}/stat").read_text()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        kids.setdefault(ppid, []).append(int(d))
    return kids


def descendants(pid: int) -> list[int]:
    """pid and all of its descendants."""
    kids = _proc_children()
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        todo.extend(kids.get(p, []))
    return out


def mem_kib(pid: int) -> tuple[int, int]:
    """(RSS, PSS) of one process in KiB from /proc/PID/smaps_rollup."""
    rss = pss = 0
    try:
        for line in Path(f"/proc/{pid}/smaps_rollup").read_text().splitlines():
            if line.startswith("Rss:"):
                rss = int(line.split()[1])
            elif line.startswith("Pss:"):
                pss = int(line.split()[1])
    except OSError:
        pass
    return rss, pss


def cmdline(pid: int) -> str:
    try:
        raw = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return "?"
    return raw.replace(b"\0", b" ").decode(errors="replace").strip()[:110]


def tree_memory(root: int, extra: list[int] | None = None) -> list[dict]:
    """Memory of every process under root (plus extra roots)."""
    pids: list[int] = []
    for r in [root, *(extra or [])]:
        for p in descendants(r):
            if p not in pids:
                pids.append(p)
    rows = []
    for p in pids:
        rss, pss = mem_kib(p)
        rows.append({"pid": p, "rss_mib": round(rss / 1024, 1), "pss_mib": round(pss / 1024, 1),
                     "cmd": cmdline(p)})
    return rows


def cpu_idle_snapshot() -> tuple[int, int]:
    """(idle jiffies, total jiffies) from /proc/stat."""
    vals = [int(v) for v in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    return vals[3] + vals[4], sum(vals)


def busy_fraction(a: tuple[int, int], b: tuple[int, int]) -> float:
    """Machine-wide busy CPU fraction between two snapshots."""
    idle, total = b[0] - a[0], b[1] - a[1]
    return round(1 - idle / total, 3) if total else 0.0


def loadavg() -> str:
    return Path("/proc/loadavg").read_text().split()[0]


def median(xs: list[float]) -> float:
    s = sorted(xs)
    n = len(s)
    return s[n // 2] if n % 2 else (s[n // 2 - 1] + s[n // 2]) / 2


def busy_cpu(n: int) -> tuple[float, float]:
    """busy(n) returning (wall seconds, CPU seconds of this thread)."""
    c0 = time.thread_time()
    w = busy(n)
    return w, time.thread_time() - c0


TICK = os.sysconf("SC_CLK_TCK")


def tree_cpu_s(root: int, extra: list[int] | None = None) -> dict[int, float]:
    """utime+stime seconds of every process under root (plus extra roots)."""
    out: dict[int, float] = {}
    for r in [root, *(extra or [])]:
        for p in descendants(r):
            try:
                f = Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            out[p] = (int(f[11]) + int(f[12])) / TICK
    return out


def cpu_delta(a: dict[int, float], b: dict[int, float]) -> float:
    """CPU seconds used between two tree_cpu_s snapshots (processes alive at b)."""
    return sum(v - a.get(p, 0.0) for p, v in b.items())


def wait_quiet(limit_s: float = 90.0, thresh: float = 0.15) -> float:
    """Wait until the machine is mostly idle for 1 s (busy < thresh); returns busy seen."""
    t_end = time.time() + limit_s
    while True:
        a = cpu_idle_snapshot()
        time.sleep(1.0)
        f = busy_fraction(a, cpu_idle_snapshot())
        if f < thresh or time.time() > t_end:
            return f


# Tasks both engines run (bench_ray wraps them in ray.remote).
def noop(i: int) -> dict:
    """Tiny task returning a small dict."""
    return {"i": i, "ok": True}


def die_first(marker: str) -> dict:
    """Kill the worker process on the first attempt (marker absent), succeed afterwards."""
    if not os.path.exists(marker):
        open(marker, "w").close()
        os._exit(1)
    return {"pid": os.getpid(), "ok": True}


def die_always(counter: str) -> dict:
    """Count attempts in a file, then kill the worker process every time."""
    with open(counter, "a") as f:
        f.write("x")
    os._exit(1)


def raise_first(marker: str) -> str:
    """Raise on the first attempt, succeed afterwards (Dask: retries=; Ray: retry_exceptions)."""
    if not os.path.exists(marker):
        open(marker, "w").close()
        raise RuntimeError("first attempt fails")
    return "ok"


def report_memory(results: dict, tag: str) -> None:
    """Print the RSS/PSS of this process tree and store it in results['mem_<tag>']."""
    rows = tree_memory(os.getpid())
    results[f"mem_{tag}"] = rows
    tot_rss = sum(r["rss_mib"] for r in rows)
    tot_pss = sum(r["pss_mib"] for r in rows)
    print(f"memory {tag}: total RSS {tot_rss:.0f} MiB, PSS {tot_pss:.0f} MiB")
    for r in rows:
        print(f"   {r['pid']:>7} RSS {r['rss_mib']:>7.1f} PSS {r['pss_mib']:>7.1f}  {r['cmd']}")
