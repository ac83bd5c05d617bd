"""Per-process scheduler accounting, sampled in a thread, to tell why a lockstep hop was late.

Every `period` s it reads, for each watched process, the sum over its threads of
/proc/PID/task/TID/schedstat: time on a CPU and time runnable but waiting on a run queue
(both ns). Over a stall, a node whose run-queue wait is most of the stall was starved of CPU;
a stall in which no node ran or waited was a wait on a message that did not come.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path


def schedstat(pid: int) -> tuple[int, int]:
    """(on-CPU ns, run-queue wait ns) summed over the threads of `pid`; (0, 0) if gone."""
    cpu = wait = 0
    try:
        tasks = list(Path(f"/proc/{pid}/task").iterdir())
    except OSError:
        return 0, 0
    for task in tasks:
        try:
            fields = (task / "schedstat").read_text().split()
        except OSError:
            continue
        cpu += int(fields[0])
        wait += int(fields[1])
    return cpu, wait


class SchedSampler(threading.Thread):
    """Samples `schedstat` of named processes every `period` s until `stop()`."""

    def __init__(self, pids: dict[str, int], period: float = 0.01) -> None:
        super().__init__(daemon=True)
        self.pids = dict(pids)
        self.period = period
        self.samples: list[tuple[float, dict[str, tuple[int, int]]]] = []
        self._halt = threading.Event()

    def run(self) -> None:
        while not self._halt.is_set():
            t = time.monotonic()
            self.samples.append((t, {n: schedstat(p) for n, p in self.pids.items()}))
            self._halt.wait(self.period)

    def stop(self) -> None:
        """End sampling and join."""
        self._halt.set()
        self.join(timeout=2.0)

    def window(self, t0: float, t1: float) -> dict[str, tuple[float, float]]:
        """Per process: (on-CPU s, run-queue wait s) between the samples around [t0, t1]."""
        before = [s for s in self.samples if s[0] <= t0]
        after = [s for s in self.samples if s[0] >= t1]
        if not before or not after:
            return {}
        a, b = before[-1][1], after[0][1]
        return {n: ((b[n][0] - a[n][0]) * 1e-9, (b[n][1] - a[n][1]) * 1e-9)
                for n in self.pids if n in a and n in b}


def classify(gap_s: float, usage: dict[str, tuple[float, float]]) -> str:
    """'starved: NODE' when a node waited on a run queue for over half the gap, 'idle' when
    no process ran or waited for a fifth of it, else 'busy'."""
    if not usage:
        return "unknown"
    name, (_, wait) = max(usage.items(), key=lambda kv: kv[1][1])
    if wait > 0.5 * gap_s:
        return f"starved: {name}"
    if all(cpu + w < 0.2 * gap_s for cpu, w in usage.values()):
        return "idle"
    return "busy"


def udp_counters() -> dict[str, int]:
    """The kernel's UDP counters (/proc/net/snmp): RcvbufErrors counts datagrams dropped
    because a socket's receive buffer was full."""
    lines = [ln.split() for ln in Path("/proc/net/snmp").read_text().splitlines()
             if ln.startswith("Udp:")]
    return dict(zip(lines[0][1:], map(int, lines[1][1:])))


def udp_drops(pids: dict[str, int]) -> dict[str, int]:
    """Per process: datagrams its UDP sockets dropped (/proc/net/udp 'drops', while open)."""
    inode_drops = {}
    for ln in Path("/proc/net/udp").read_text().splitlines()[1:]:
        f = ln.split()
        inode_drops[f[9]] = int(f[-1])
    out = {}
    for name, pid in pids.items():
        total = 0
        try:
            fds = list(Path(f"/proc/{pid}/fd").iterdir())
        except OSError:
            continue
        for fd in fds:
            try:
                target = fd.readlink().name
            except OSError:
                continue
            if target.startswith("socket:["):
                total += inode_drops.get(target[8:-1], 0)
        out[name] = total
    return out
