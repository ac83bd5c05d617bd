"""The scenario runner's process supervisor: `ros2 run` children in their own process
groups, their logs, stopping them, their CPU time (no rclpy)."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from scalf_tools.scenario.params import installed_config, profile_config

TAG = "[scenario]"


class RunError(RuntimeError):
    """The run could not be completed (a node died, a timeout); the message is one line.

    `log` and `tail`: the log file of the node that died and its last lines."""

    def __init__(self, message: str, log: Path | None = None, tail: str = "") -> None:
        super().__init__(message)
        self.log = log
        self.tail = tail


def say(text: str) -> None:
    """A log line of the runner."""
    print(f"{TAG} {text}", flush=True)


@dataclass
class Child:
    """One `ros2 run` child in its own process group."""

    name: str
    cmd: list[str]
    proc: subprocess.Popen
    log: Path
    stopped: bool = False

    def text(self) -> str:
        """The child's log so far."""
        try:
            return self.log.read_text(errors="replace")
        except OSError:
            return ""

    def alive(self) -> bool:
        """True while the process runs."""
        return self.proc.poll() is None

    def stop(self, grace: float = 6.0) -> str:
        """SIGINT, then SIGTERM, then SIGKILL; returns the signal that ended it ('' if it had
        already exited)."""
        return stop_together([self], grace)[0]


def stop_together(children: list[Child], grace: float = 6.0) -> list[str]:
    """Stop children at once: SIGINT to each, after `grace` s SIGTERM to those still
    running, after 3 s more SIGKILL. Returns the last signal each got ('' if none)."""
    used = [""] * len(children)
    for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
        running = [i for i, c in enumerate(children) if c.alive()]
        for i in running:
            children[i].stopped = True
            try:
                os.killpg(children[i].proc.pid, sig)
                used[i] = signal.Signals(sig).name
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + wait
        for i in running:
            try:
                children[i].proc.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
    return used


class Processes:
    """The children of one run."""

    def __init__(self, log_dir: Path, env: dict[str, str]) -> None:
        self.log_dir = log_dir
        self.env = env
        self.children: list[Child] = []
        self.died: list[str] = []   # "name (status rc)" of children that exited on their own

    def start(self, name: str, cmd: list[str]) -> Child:
        """Start `cmd` with its output in log_dir/name.log."""
        log = self.log_dir / f"{name}.log"
        with open(log, "wb") as fh:
            proc = subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT, env=self.env,
                                    stdin=subprocess.DEVNULL, start_new_session=True)
        child = Child(name, cmd, proc, log)
        self.children.append(child)
        return child

    def dead(self) -> list[Child]:
        """Children that exited without being stopped."""
        return [c for c in self.children if not c.stopped and not c.alive()]

    def stop(self, names: list[str] | None = None) -> list[str]:
        """Stop children (all, or those named) together; return problems (unclean stops)."""
        chosen = [c for c in reversed(self.children) if names is None or c.name in names]
        crashed = [not c.stopped and not c.alive() for c in chosen]
        problems = []
        for c, was_crashed, sig in zip(chosen, crashed, stop_together(chosen)):
            c.stopped = True
            rc = c.proc.returncode
            if was_crashed and rc != 0:
                problems.append(f"{c.name} exited on its own with status {rc}")
                self.died.append(f"{c.name} (status {rc})")
            elif sig in ("SIGTERM", "SIGKILL"):
                problems.append(f"{c.name} ignored SIGINT (needed {sig})")
            elif "Traceback (most recent call last)" in c.text():
                problems.append(f"{c.name} printed a traceback (see {c.log})")
        return problems


def group_cpu_s(pgids: list[int]) -> dict[int, float]:
    """CPU time (user + system) [s] so far of every process in each process group, from
    /proc (Linux; {} elsewhere). The children run in their own sessions (`start`)."""
    tick = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
    out = dict.fromkeys(pgids, 0.0)
    try:
        entries = os.listdir("/proc")
    except OSError:
        return {}
    for pid in entries:
        if not pid.isdigit():
            continue
        try:
            with open(f"/proc/{pid}/stat", encoding="ascii", errors="replace") as fh:
                fields = fh.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        pgrp = int(fields[2])  # after ") ": state ppid pgrp ... utime(14) stime(15)
        if pgrp in out:
            out[pgrp] += (int(fields[11]) + int(fields[12])) / tick
    return out


def ros_cmd(pkg: str, exe: str, params: dict[str, Any], profile: str | None = None
            ) -> list[str]:
    """`ros2 run pkg exe --ros-args --params-file <share>/config/exe.yaml -p k:=v ...`, with
    the node's file for the sim profile's robot (`config/exe.<profile>.yaml`, if it has one)
    as a second --params-file; the `-p` values win over both."""
    cmd = ["ros2", "run", pkg, exe, "--ros-args"]
    cfg = installed_config(pkg, exe)
    if cfg is not None:
        cmd += ["--params-file", str(cfg)]
    extra = profile_config(pkg, exe, profile) if profile else None
    if extra is not None:
        cmd += ["--params-file", str(extra)]
    for k, v in params.items():
        if isinstance(v, bool):
            v = "true" if v else "false"
        cmd += ["-p", f"{k}:={v}"]
    return cmd


def wait_until(pred: Any, timeout: float, what: str, procs: Processes,
               spin: Any = None, detail: Any = None) -> None:
    """Poll `pred` (spinning `spin` if given); RunError on timeout (with `detail()`, if
    given: what is still missing) or a dead child."""
    deadline = time.monotonic() + timeout
    while not pred():
        dead = procs.dead()
        if dead:
            raise _died(dead[0], f"while waiting for {what}")
        if time.monotonic() > deadline:
            more = f": {detail()}" if detail is not None else ""
            raise RunError(f"timed out after {timeout:.0f} s waiting for {what}{more}")
        if spin is not None:
            spin(0.05)
        else:
            time.sleep(0.05)


def _tail(text: str, n: int = 15) -> str:
    return "\n".join(text.rstrip().splitlines()[-n:])


def _died(child: Child, when: str) -> RunError:
    """The RunError of a child that exited on its own."""
    return RunError(f"{child.name} exited {when} (status {child.proc.returncode}; log "
                    f"{child.log})", child.log, _tail(child.text()))
