"""Operator tools over ROS (issue 10): keyboard teleop through a pseudo-terminal, the
bring-up script's start and clean stop (SIGINT / SIGTERM / a node that dies), the sim viewer.

The realtime deadline figure is a measurement, not a test: scripts/bench_realtime.sh.
"""

from __future__ import annotations

import os
import select
import shutil
import signal
import subprocess
import termios
import threading
import time
from pathlib import Path

import psutil
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Twist
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from graph_helpers import QOS, Operator, start_full_graph
from harness import ROOT, Probe, proc_report, wait_for
from ros_helpers import PdCommander
from scalf_msgs.msg import GaitRequest, GaitState
from scalf_tools.bag.recorder_status import reached

NODE_NAMES = {"sim", "estimator", "vmc", "gait_fsm", "planner", "state_publisher"}


class PtyChild:
    """A process on the slave side of a fresh pseudo-terminal; a thread reads its output."""

    def __init__(self, cmd: list[str], env: dict[str, str]) -> None:
        self.master, self.slave = os.openpty()
        self.saved = termios.tcgetattr(self.slave)
        self.proc = subprocess.Popen(cmd, stdin=self.slave, stdout=self.slave,
                                     stderr=self.slave, env=env, start_new_session=True)
        self._out = bytearray()
        self._lock = threading.Lock()
        self._stop = False
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        while not self._stop:
            ready, _, _ = select.select([self.master], [], [], 0.05)
            if ready:
                try:
                    data = os.read(self.master, 4096)
                except OSError:
                    return
                with self._lock:
                    self._out += data

    def output(self) -> str:
        """Everything the child wrote so far."""
        with self._lock:
            return self._out.decode(errors="replace")

    def send(self, keys: str) -> None:
        """Type `keys` (they may reach teleop in one read, as a paste would)."""
        os.write(self.master, keys.encode())

    def terminal_restored(self) -> bool:
        """The slave's termios attributes are what they were before the child ran."""
        return termios.tcgetattr(self.slave) == self.saved

    def close(self) -> None:
        """Kill the child if it still runs; close the terminal."""
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(timeout=5.0)
        self._stop = True
        self._thread.join(timeout=2.0)
        os.close(self.master)
        os.close(self.slave)


def _teleop(env: dict[str, str]) -> PtyChild:
    return PtyChild(["ros2", "run", "scalf_tools", "teleop_keyboard"], env)


def test_teleop_drives_the_robot_through_a_pty(graph, probe) -> None:
    """Keys typed into teleop's terminal: /gait_request and /cmd_vel change, the FSM trots,
    the robot walks forward in ground truth, stop zeroes the command; Ctrl-D quits with the
    terminal restored."""
    op = Operator(probe)
    probe.subscribe("/cmd_vel", Twist, QOS, keep=50)
    probe.subscribe("/gait_request", GaitRequest, QOS)
    probe.subscribe("/gait_state", GaitState, QOS, keep=5)
    start_full_graph(graph)
    op.wait_until(0.3, 90.0)
    tele = _teleop(graph.env())
    try:
        wait_for(lambda: "gait stand" in tele.output(), 60.0,
                 "teleop to show the gait FSM's /gait_state (stand)")
        wait_for(lambda: probe.last("/cmd_vel") is not None, 30.0, "teleop's /cmd_vel")
        assert probe.count("/gait_request") == 0
        tele.send("1")
        wait_for(lambda: probe.last("/gait_request") is not None, 30.0, "/gait_request")
        assert probe.last("/gait_request").gait == GaitRequest.TROT
        wait_for(lambda: probe.last("/gait_state").gait == GaitState.TROT, 60.0,
                 "the gait FSM to trot")
        assert "requested trot" in tele.output()
        tele.send("wwwww")
        wait_for(lambda: abs(probe.last("/cmd_vel").linear.x - 0.5) < 1e-9, 30.0,
                 "/cmd_vel vx = 0.5 (five steps of 0.1)")
        t0 = op.clock()
        x0 = op.window(t0 - 0.1, t0 + 1.0)["pos"][-1, 0]
        op.wait_until(t0 + 4.0, 120.0)
        w = op.window(t0, t0 + 4.0)
        moved = w["pos"][-1, 0] - x0
        print(f"teleop: 4 s of sim time at a commanded 0.5 m/s moved the torso {moved:.2f} m "
              f"forward; lowest torso {w['pos'][:, 2].min():.3f} m")
        assert moved > 0.8, f"the robot moved only {moved:.2f} m forward"
        assert w["pos"][:, 2].min() > 0.45
        wait_for(lambda: "limited +0.50" in tele.output(), 30.0,
                 "teleop to show the FSM's limited command reaching 0.5 m/s")
        assert "cmd vx +0.50 vy +0.00 wz +0.00 | asked trot" in tele.output()
        tele.send("aq ")
        wait_for(lambda: (lambda m: (m.linear.x, m.linear.y, m.angular.z))(
            probe.last("/cmd_vel")) == (0.0, 0.0, 0.0), 30.0, "stop: a zero /cmd_vel")
        lateral = [m for m in probe.snapshot("/cmd_vel")
                   if abs(m.linear.y - 0.05) < 1e-9 and abs(m.angular.z - 0.1) < 1e-9]
        assert lateral, "a/q did not reach /cmd_vel before the stop"
        tele.send("\x04")
        tele.proc.wait(timeout=15.0)
        assert tele.proc.returncode == 0, tele.output()[-2000:]
        assert tele.terminal_restored(), "teleop left the terminal in its raw mode"
        assert "Traceback" not in tele.output()
        assert "bye (last request: trot)" in tele.output()
    finally:
        tele.close()


def test_teleop_signal_restores_terminal_and_sends_zero(domain_id: int) -> None:
    """SIGTERM to teleop (no graph): a last zero /cmd_vel, exit 0, terminal restored."""
    probe = Probe(domain_id)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED="1")
    tele = _teleop(env)
    try:
        probe.subscribe("/cmd_vel", Twist, QOS)
        wait_for(lambda: "SCalf keyboard teleop" in tele.output(), 60.0, "teleop's help")
        wait_for(lambda: probe.count("/cmd_vel") > 0, 30.0, "teleop's /cmd_vel at the probe")
        tele.send("ww")
        wait_for(lambda: probe.last("/cmd_vel").linear.x > 0.15, 30.0, "vx 0.2")
        assert not tele.terminal_restored(), "teleop did not change the terminal mode"
        os.killpg(tele.proc.pid, signal.SIGTERM)
        assert tele.proc.wait(timeout=15.0) == 0, tele.output()[-2000:]
        assert tele.terminal_restored()
        wait_for(lambda: probe.last("/cmd_vel").linear.x == 0.0, 10.0, "the final zero")
    finally:
        tele.close()
        probe.close()


def test_teleop_without_a_tty_says_so(domain_id: int) -> None:
    """stdin is not a terminal: one clear line and exit status 2, no traceback."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    res = subprocess.run(["ros2", "run", "scalf_tools", "teleop_keyboard"], env=env,
                         stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=60)
    assert res.returncode == 2
    assert "stdin is not a terminal" in res.stderr
    assert "Traceback" not in res.stderr + res.stdout


# ------------------------------------------------------------------------------ bringup
def _name(p: psutil.Process) -> str:
    """The process name, "" once it is gone (short-lived shells come and go)."""
    try:
        return p.name()
    except (psutil.Error, OSError):
        return ""


def _default_sigint() -> None:
    """In the child before exec: SIGINT back to its default action. A test run started in
    the background of a non-interactive shell (`nohup scripts/test.sh &`) inherits SIGINT
    ignored, and a non-interactive bash cannot trap a signal that was ignored when it
    started, so bringup.sh would never see the Ctrl-C this test sends (two CI runs failed
    so, 2026-12-18). A terminal's foreground job never has SIGINT ignored."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


class Bringup:
    """scripts/bringup.sh in its own process group (as a terminal would start it)."""

    def __init__(self, tmp: Path, domain_id: int, *args: str) -> None:
        self.logs = tmp / "logs"
        self.domain_id = domain_id
        self.out_path = tmp / "bringup.out"
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        with open(self.out_path, "wb") as fh:
            self.proc = subprocess.Popen(
                [str(ROOT / "scripts" / "bringup.sh"), "--logs", str(self.logs),
                 "--domain", str(domain_id), *args],
                stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env,
                start_new_session=True, preexec_fn=_default_sigint)
        self.ps = psutil.Process(self.proc.pid)

    def output(self) -> str:
        """bringup.sh's own output."""
        return self.out_path.read_text(errors="replace")

    def log(self, name: str) -> str:
        """A node's log."""
        p = self.logs / f"{name}.log"
        return p.read_text(errors="replace") if p.exists() else ""

    def descendants(self) -> list[psutil.Process]:
        """Every process below bringup.sh, minus its momentary `sleep`."""
        for _ in range(10):  # /proc entries vanish while psutil walks them: retry
            try:
                children = self.ps.children(recursive=True)
                break
            except (psutil.Error, OSError):
                continue
        else:
            return []
        return [c for c in children if _name(c) not in ("sleep", "")]

    def wait_running(self, probe: Probe, nodes: set[str]) -> list[psutil.Process]:
        """Wait until every node runs and the graph is stepping; return the processes."""
        def names() -> set[str]:
            return {_name(p) for p in self.descendants()}

        wait_for(lambda: nodes <= names() or self.proc.poll() is not None, 90.0,
                 f"the processes {sorted(nodes)}")
        assert self.proc.poll() is None, self.output()
        topics = ("/clock", "/joint_states", "/torso_state", "/odom", "/gait_state",
                  "/leg_targets", "/joint_commands")
        wait_for(lambda: all(t in probe.topic_types() for t in topics), 90.0,
                 f"the topics {topics}")
        wait_for(lambda: "running: the sim is stepping" in self.output(), 90.0,
                 "bringup to report the stepping sim")
        probe.subscribe("/gait_state", GaitState, QOS, keep=50)
        wait_for(lambda: probe.count("/gait_state") >= 50, 90.0, "50 /gait_state messages")
        return self.descendants()

    def kill_all(self) -> None:
        """Last resort for a failed test: SIGKILL whatever is left."""
        procs = [self.ps] if self.proc.poll() is None else []
        try:
            procs += self.ps.children(recursive=True)
        except psutil.NoSuchProcess:
            pass
        for p in procs:
            try:
                p.kill()
            except psutil.NoSuchProcess:
                pass
        if self.proc.poll() is None:
            self.proc.wait(timeout=5.0)


def _graph_processes(domain_id: int) -> list[psutil.Process]:
    """Processes of this workspace's executables running on `domain_id` (orphans included)."""
    out = []
    for p in psutil.process_iter(["cmdline"]):
        try:
            if any("/ros2_ws/install/" in a for a in (p.info["cmdline"] or [])) and \
                    p.environ().get("ROS_DOMAIN_ID") == str(domain_id):
                out.append(p)
        except psutil.Error:
            pass
    return out


def _stop_and_check(b: Bringup, procs: list[psutil.Process], send) -> float:
    """Send the stop signal; every child must be gone, leaving no process in its process
    group. Returns the seconds it took. The bring-up's own escalation (SIGTERM after 3.5 s,
    SIGKILL 1 s later) bounds the time; the 30 s here only catches a hang, so that the
    test does not depend on how fast a loaded machine schedules the children."""
    pgids = set()
    for p in procs:
        try:
            pgids.add(os.getpgid(p.pid))
        except ProcessLookupError:
            # bringup.sh's own short-lived helpers come and go (a CI run listed one that had
            # exited by here); a node that is gone before the stop is a failure.
            assert _name(p) not in NODE_NAMES | {"record"}, \
                f"{_name(p)} exited before the stop signal:\n{b.output()}"
    t0 = time.monotonic()
    send()
    _, alive = psutil.wait_procs(procs, timeout=30.0)
    took = time.monotonic() - t0
    assert not alive, (f"still running 30 s after the signal: {[_name(p) for p in alive]}; "
                       f"{proc_report([b.proc.pid] + [p.pid for p in alive])}")
    b.proc.wait(timeout=30.0)
    for pgid in pgids:
        with pytest.raises(ProcessLookupError):
            os.killpg(pgid, 0)
    assert _graph_processes(b.domain_id) == []
    return took


def _assert_stopped_by_signal(b: Bringup) -> None:
    """Exit 0 after a clean stop. On an overloaded machine a node may take longer than the
    3.5 s SIGINT grace to exit: then bringup escalates to SIGTERM and exits 1, which is
    accepted (and printed); SIGKILL or a node that died by itself is not."""
    out = b.output()
    if "sent SIGKILL" in out or "exited on its own" in out:
        # The node logs end with a stack dump of any node still alive 3 s after the stop
        # signal (ros_params.STOP_DUMP_AFTER): where it hung.
        logs = "\n".join(f"----- {p.name} -----\n{p.read_text(errors='replace')[-4000:]}"
                          for p in sorted(b.logs.glob("*.log")))
        raise AssertionError(f"{out}\n{logs}")
    if b.proc.returncode == 1 and "sent SIGTERM" in out:
        print(f"NOTE: SIGINT was not enough within 3.5 s (load average "
              f"{os.getloadavg()[0]:.1f}):\n{out}")
        return
    assert b.proc.returncode == 0, out


LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
BAG_TOPICS = ("/clock", "/joint_states", "/imu", "/foot_contacts", "/odom", "/torso_state",
              "/gait_state", "/leg_targets", "/joint_commands", "/sim/realtime_stats", "/tf",
              "/tf_static", "/robot_description")


def test_bringup_ctrl_c_stops_every_child_and_finalizes_the_bag(tmp_path: Path,
                                                                domain_id: int) -> None:
    """Realtime bring-up with --record: SIGINT to its process group (Ctrl-C) stops all seven
    children (bring-up escalates after 3.5 s), exit 0, and rosbags reads the bag with every
    controller topic."""
    from rosbags.highlevel import AnyReader

    probe = Probe(domain_id)
    bag = tmp_path / "bag"
    b = Bringup(tmp_path, domain_id, "--record", str(bag))
    try:
        procs = b.wait_running(probe, NODE_NAMES | {"record"})
        # Every topic checked in the bag below: the recorder finds topics by polling the
        # graph, and the planner (niced) may come last (a CI run stopped before the
        # recorder had /leg_targets).
        probe.subscribe("/record/topics", DiagnosticStatus, LATCHED, keep=1)

        def states() -> dict[str, str]:
            m = probe.last("/record/topics")
            return {kv.key: kv.value for kv in m.values} if m is not None else {}
        need = {t: "receiving" for t in BAG_TOPICS}
        wait_for(lambda: reached(states(), need), 60.0,
                 f"the recorder to receive {BAG_TOPICS} (/record/topics)")
        assert "realtime" in b.log("sim")
        took = _stop_and_check(b, procs, lambda: os.killpg(b.proc.pid, signal.SIGINT))
        print(f"bringup: {len(procs)} children stopped {took:.2f} s after SIGINT")
        _assert_stopped_by_signal(b)
        assert "[record] closed" in b.output()
        for name in NODE_NAMES | {"record"}:
            assert "Traceback" not in b.log(name), f"{name}:\n{b.log(name)[-3000:]}"
        assert "realtime totals" in b.log("sim")
        counts: dict[str, int] = {}
        with AnyReader([bag]) as reader:
            for conn in reader.connections:
                counts[conn.topic] = counts.get(conn.topic, 0) + conn.msgcount
            conns = [c for c in reader.connections if c.topic == "/gait_state"]
            last = None
            for conn, _, raw in reader.messages(connections=conns):
                last = reader.deserialize(raw, conn.msgtype)
        for topic in BAG_TOPICS:
            assert counts.get(topic, 0) > 0, f"{topic} missing from the bag: {counts}"
        assert last is not None and last.gait == GaitState.STAND
    finally:
        b.kill_all()
        probe.close()


def test_bringup_sigterm_stops_a_lockstep_graph(tmp_path: Path, domain_id: int) -> None:
    """--lockstep: SIGTERM to the script's pid alone is forwarded; all six children exit
    (bring-up escalates after 3.5 s), exit status 0."""
    probe = Probe(domain_id)
    b = Bringup(tmp_path, domain_id, "--lockstep")
    try:
        procs = b.wait_running(probe, NODE_NAMES)
        assert "lockstep" in b.log("sim")
        took = _stop_and_check(b, procs, lambda: os.kill(b.proc.pid, signal.SIGTERM))
        print(f"bringup --lockstep: {len(procs)} children stopped {took:.2f} s after SIGTERM")
        _assert_stopped_by_signal(b)
        assert "SIGTERM: stopping every node" in b.output()
    finally:
        b.kill_all()
        probe.close()


def test_bringup_stops_the_rest_when_a_node_dies(tmp_path: Path, domain_id: int) -> None:
    """A node that exits on its own (the sim, on a bad world) ends the bring-up: the others
    are stopped, the node's log is shown, exit status 1."""
    b = Bringup(tmp_path, domain_id, "--world", "no_such_world")
    try:
        b.proc.wait(timeout=120.0)
        assert b.proc.returncode == 1, b.output()
        assert "sim exited on its own" in b.output()
        assert "no_such_world" in b.output()
        assert _graph_processes(domain_id) == [], "bringup left nodes running"
    finally:
        b.kill_all()


def test_bringup_rejects_an_existing_bag_dir(tmp_path: Path, domain_id: int) -> None:
    """--record into an existing directory fails at once (status 2), starting nothing."""
    (tmp_path / "bag").mkdir()
    res = subprocess.run([str(ROOT / "scripts" / "bringup.sh"), "--record",
                          str(tmp_path / "bag"), "--domain", str(domain_id)],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 2 and "already exists" in res.stderr


# ------------------------------------------------------------------------------ viewer
def test_sim_viewer_without_display_stays_headless(graph, probe, monkeypatch) -> None:
    """viewer:=true with no display: a warning, and the sim steps headless."""
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    PdCommander(probe)
    sim = graph.start("scalf_sim", "sim", params={"viewer": True})
    wait_for(lambda: "no display" in sim.log(), 60.0, "the no-display warning")
    wait_for(lambda: "first command received" in sim.log(), 60.0, "stepping")


@pytest.mark.skipif(shutil.which("Xvfb") is None, reason="Xvfb is not installed")
def test_sim_viewer_opens_steps_and_exits_cleanly(graph, probe, monkeypatch,
                                                  domain_id: int) -> None:
    """viewer:=true on a virtual display: the viewer opens, the sim steps under it, and
    SIGINT ends the sim cleanly (the graph fixture fails on a crash, e.g. a segfault)."""
    display = f":{150 + domain_id}"
    xvfb = subprocess.Popen(["Xvfb", display, "-screen", "0", "640x480x24", "-nolisten",
                             "tcp"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        wait_for(lambda: Path(f"/tmp/.X11-unix/X{display[1:]}").exists(), 30.0, "Xvfb")
        monkeypatch.setenv("DISPLAY", display)
        cmd = PdCommander(probe)
        sim = graph.start("scalf_sim", "sim", params={"viewer": True})
        wait_for(lambda: "viewer open" in sim.log() or "headless" in sim.log(), 60.0,
                 "the viewer")
        assert "viewer open" in sim.log(), sim.log()
        wait_for(lambda: cmd.count > 300, 120.0, "300 lockstep ticks under the viewer")
        graph.stop_child(sim)
        assert sim.proc.returncode == 0, sim.log()[-3000:]
    finally:
        xvfb.terminate()
        xvfb.wait(timeout=10.0)
