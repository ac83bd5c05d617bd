"""Integration-test harness: real nodes as `ros2 run` subprocesses, plus an in-test probe node.

- `Graph` starts executables with `ros2 run` (each in its own process group), on the test's own
  ROS_DOMAIN_ID, localhost only. On `stop()` it sends SIGINT, then SIGTERM, then SIGKILL,
  collects every child's log and reports children that crashed.
- `Probe` is an rclpy node in the test process, on its own context and domain, spun in a
  background thread. Tests wait on conditions with `wait_for` (a timeout, never a bare sleep).
"""

from __future__ import annotations

import itertools
import os
import signal
import subprocess
import threading
import time
import warnings
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from scalf_tools.dds_env import localhost_dds_env

ROOT = Path(__file__).resolve().parents[1]
# The probe in this process too: Fast DDS reads the profile at its first participant.
os.environ.update(localhost_dds_env(os.environ))
_domain_counter = itertools.count()


def next_domain_id() -> int:
    """A ROS_DOMAIN_ID for one test: distinct within this pytest run, 1..100."""
    base = int(os.environ.get("SCALF_TEST_DOMAIN_BASE", str(os.getpid() % 40)))
    return 1 + (base + next(_domain_counter)) % 100


def wait_for(predicate: Callable[[], Any], timeout: float, what: str,
             poll: float = 0.01) -> Any:
    """Poll `predicate` until it returns a truthy value; raise TimeoutError naming `what`."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {timeout:.1f} s waiting for {what}")
        time.sleep(poll)


def proc_report(pids: list[int]) -> str:
    """State, signal masks and kernel wait channel of each process (why it did not stop)."""
    out = []
    for pid in pids:
        try:
            st = Path(f"/proc/{pid}/status").read_text()
            keep = [ln for ln in st.splitlines()
                    if ln.split(":")[0] in ("Name", "State", "PPid", "SigPnd", "ShdPnd",
                                            "SigBlk", "SigIgn", "SigCgt")]
            wchan = Path(f"/proc/{pid}/wchan").read_text().strip()
            out.append(f"pid {pid}: {'; '.join(keep)}; wchan {wchan}")
        except OSError as exc:
            out.append(f"pid {pid}: {exc}")
    return " | ".join(out)


@dataclass
class Child:
    """One started executable."""

    name: str
    cmd: list[str]
    proc: subprocess.Popen
    log_path: Path
    stopped_by_us: bool = False
    stop_signal: str = ""
    hang_report: str = ""  # proc_report() taken when the stop signal was not enough

    def log(self) -> str:
        """The child's combined stdout and stderr so far."""
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""


@dataclass
class Graph:
    """A set of `ros2 run` children sharing one domain."""

    domain_id: int
    log_dir: Path
    children: list[Child] = field(default_factory=list)

    def env(self) -> dict[str, str]:
        """The environment of every child."""
        env = localhost_dds_env(os.environ)  # this host only, whatever the calling shell set
        env["ROS_DOMAIN_ID"] = str(self.domain_id)
        env["PYTHONUNBUFFERED"] = "1"
        env.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")
        return env

    def start(self, package: str, executable: str, *args: str, name: str | None = None,
              params: dict[str, Any] | None = None,
              params_files: list[str | Path] | None = None,
              netns: str | None = None, env: dict[str, str] | None = None) -> Child:
        """Start `ros2 run package executable args --ros-args ...` and return the child
        (in network namespace `netns` if given, with `env` instead of self.env())."""
        cmd = ["ros2", "run", package, executable, *args]
        ros_args: list[str] = []
        for pf in params_files or []:
            ros_args += ["--params-file", str(pf)]
        for key, value in (params or {}).items():
            if isinstance(value, bool):
                value = "true" if value else "false"
            ros_args += ["-p", f"{key}:={value}"]
        if ros_args:
            cmd += ["--ros-args", *ros_args] if "--ros-args" not in cmd else ros_args
        name = name or executable
        log_path = self.log_dir / f"{name}-{len(self.children)}.log"
        fh = open(log_path, "wb")
        # `ip netns exec` execs the command: the child's pid is the node's
        prefix = ["ip", "netns", "exec", netns] if netns else []
        proc = subprocess.Popen(prefix + cmd, stdout=fh, stderr=subprocess.STDOUT,
                                env=env if env is not None else self.env(),
                                start_new_session=True, stdin=subprocess.DEVNULL)
        fh.close()
        child = Child(name=name, cmd=cmd, proc=proc, log_path=log_path)
        self.children.append(child)
        return child

    def run(self, cmd: list[str], timeout: float = 60.0) -> subprocess.CompletedProcess:
        """Run a command to completion in the graph's environment."""
        return subprocess.run(cmd, env=self.env(), capture_output=True, text=True,
                              timeout=timeout, stdin=subprocess.DEVNULL)

    def assert_running(self) -> None:
        """Fail if a child already exited."""
        for c in self.children:
            if not c.stopped_by_us and c.proc.poll() is not None:
                raise AssertionError(
                    f"{c.name} exited early with {c.proc.returncode}:\n{c.log()[-4000:]}")

    def stop_child(self, child: Child, sig: int = signal.SIGINT, timeout: float = 5.0) -> float:
        """Stop one child: `sig`, then SIGTERM, then SIGKILL. Returns seconds it took."""
        child.stopped_by_us = True
        t0 = time.monotonic()
        for s, wait in ((sig, timeout), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            if child.proc.poll() is not None:
                break
            try:
                os.killpg(child.proc.pid, s)
            except ProcessLookupError:
                break
            child.stop_signal = signal.Signals(s).name
            try:
                child.proc.wait(timeout=wait)
            except subprocess.TimeoutExpired:
                if not child.hang_report:
                    child.hang_report = proc_report([child.proc.pid])
                continue
        return time.monotonic() - t0

    def stop(self) -> list[str]:
        """Stop every child; return a list of problems (crashes, unclean stops)."""
        from scalf_description.ros_params import CLEANUP_LIMIT, cleanup_hung

        children = list(reversed(self.children))
        crashed = [(not c.stopped_by_us) and c.proc.poll() is not None for c in children]
        # SIGINT to every running child at once, then wait; SIGTERM and SIGKILL to any left.
        running = [c for c in children if c.proc.poll() is None]
        for c in running:
            c.stopped_by_us = True
            try:
                os.killpg(c.proc.pid, signal.SIGINT)
                c.stop_signal = "SIGINT"
            except ProcessLookupError:
                pass
        # Long enough for a node's bounded clean-up (ros_params.CLEANUP_LIMIT) with its
        # native stack dump (gdb, about 2 s here); a prompt stop does not wait for it.
        deadline = time.monotonic() + 8.0
        for c in running:
            try:
                c.proc.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                c.hang_report = proc_report([c.proc.pid])
                self.stop_child(c, signal.SIGTERM, 3.0)
        problems = []
        for c, crashed_before in zip(children, crashed):
            rc = c.proc.returncode
            if crashed_before and rc != 0:
                problems.append(f"{c.name} crashed with exit code {rc}")
            elif c.stop_signal in ("SIGTERM", "SIGKILL"):
                # The node's own stack dump (run_node, STOP_DUMP_AFTER) is in its log.
                problems.append(f"{c.name} ignored SIGINT (needed {c.stop_signal}); "
                                f"{c.hang_report}; its log ends:\n{c.log()[-6000:]}")
            elif c.stop_signal == "SIGINT" and cleanup_hung(rc, c.log()):
                # rmw's clean-up hung after the node's own work was done, and run_node's
                # bound ended it: reported, not failed (docs/robustness.md).
                warnings.warn(f"{c.name}: its clean-up hung in the middleware and was ended "
                              f"after {CLEANUP_LIMIT:g} s; stacks in its log:\n"
                              f"{c.log()[-8000:]}", stacklevel=1)
            elif c.stop_signal == "SIGINT" and rc not in (0, -signal.SIGINT, 130):
                problems.append(f"{c.name} exited with {rc} on SIGINT")
            elif "Traceback (most recent call last)" in c.log():
                problems.append(f"{c.name} printed a traceback")
        return problems


class Probe:
    """An rclpy node in the test process: subscribes, records, publishes.

    Spun by rclpy's EventsExecutor in a background thread (SCALF_EXECUTOR=single: the
    SingleThreadedExecutor), as the nodes are. `subscribe` takes the CDR bytes and
    deserializes a message only when a test reads it (`last`, `snapshot`): the probe keeps up
    with every 500 Hz topic at a fraction of the CPU the graph under test needs.
    `single_executor=True` for callbacks that take the message info (msg, info): rclpy's
    EventsExecutor raises SystemError on those (rclpy 7.1.6)."""

    def __init__(self, domain_id: int, name: str = "test_probe",
                 single_executor: bool = False) -> None:
        import rclpy
        from rclpy.task import Future

        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = _executor(self.context, single_executor)
        self.executor.add_node(self.node)
        self._raw: dict[str, list[bytes]] = defaultdict(list)
        self._decoded: dict[str, list[Any]] = defaultdict(list)
        self._types: dict[str, type] = {}
        self.lock = threading.Lock()
        self._stop = False
        self._never = Future()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop and self.context.ok():
            try:
                self.executor.spin_until_future_complete(self._never, timeout_sec=0.05)
            except Exception:  # noqa: BLE001 - shutting down
                if self._stop:
                    return
                raise

    def subscribe(self, topic: str, msg_type: type, qos: Any = 10,
                  keep: int | None = None) -> None:
        """Record messages of `topic` (the last `keep`), read with `last` and `snapshot`."""
        def cb(data: bytes) -> None:
            with self.lock:
                buf, dec = self._raw[topic], self._decoded[topic]
                buf.append(data)
                if keep is not None and len(buf) > keep:
                    cut = len(buf) - keep
                    del buf[:cut]
                    del dec[:cut]
        self._types[topic] = msg_type
        self.node.create_subscription(msg_type, topic, cb, qos, raw=True)

    def _decode(self, topic: str, start: int) -> list[Any]:
        """The messages of `topic` from index `start` on, deserialized once each (lock held)."""
        from rclpy.serialization import deserialize_message

        buf, dec = self._raw[topic], self._decoded[topic]
        if len(dec) < len(buf):
            dec.extend([None] * (len(buf) - len(dec)))
        for i in range(start, len(buf)):
            if dec[i] is None:
                dec[i] = deserialize_message(buf[i], self._types[topic])
        return dec[start:]

    def count(self, topic: str) -> int:
        """Number of recorded messages."""
        with self.lock:
            return len(self._raw[topic])

    def last(self, topic: str) -> Any:
        """The newest recorded message, or None."""
        with self.lock:
            n = len(self._raw[topic])
            return self._decode(topic, n - 1)[0] if n else None

    def snapshot(self, topic: str) -> list[Any]:
        """A copy of the recorded messages."""
        with self.lock:
            return list(self._decode(topic, 0))

    def topic_types(self) -> dict[str, list[str]]:
        """The graph's topics and their types, as the probe sees them."""
        return dict(self.node.get_topic_names_and_types())

    def close(self) -> None:
        """Stop spinning and shut the context down."""
        self._stop = True
        self._thread.join(timeout=30.0)  # it returns within 0.05 s of spinning time
        if self._thread.is_alive():
            raise RuntimeError("the probe's spin thread did not stop within 30 s")
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


def _executor(context: Any, single: bool = False) -> Any:
    """rclpy's EventsExecutor on `context` (the nodes' executor), or SingleThreadedExecutor
    if `single`, with SCALF_EXECUTOR=single or an rclpy without it."""
    if not single and os.environ.get("SCALF_EXECUTOR", "events") != "single":
        try:
            from rclpy.experimental import EventsExecutor
            return EventsExecutor(context=context)
        except ImportError:  # pragma: no cover - older rclpy
            pass
    from rclpy.executors import SingleThreadedExecutor
    return SingleThreadedExecutor(context=context)
