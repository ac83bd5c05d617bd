"""Keyboard teleop node: `ros2 run scalf_tools teleop_keyboard` (in the manner of
teleop_twist_keyboard).

Reads single keys from the terminal (ICANON and ECHO off, restored on every exit path),
publishes /cmd_vel (geometry_msgs/Twist, base_link) on each key and every 1/`repeat_rate` s,
and /gait_request (scalf_msgs/GaitRequest) on the gait keys; calls the sim's /estop
(std_srvs/SetBool) on x / X and the gait FSM's /gait_fsm/reset_fall (std_srvs/Trigger) on r,
and prints their answers; shows the command and the gait FSM's /gait_state on one status
line. The key logic is `scalf_tools.operator.teleop_core`.

Ctrl-C, Ctrl-D, SIGTERM or a closed terminal: publish a zero command, restore the terminal,
exit 0. stdin that is not a terminal: one line saying so, exit 2.
"""

from __future__ import annotations

import os
import select
import shutil
import signal
import sys
import termios
import threading
import time
from typing import Any, TextIO

import rclpy
from geometry_msgs.msg import Twist
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
from std_srvs.srv import SetBool, Trigger

from scalf_description.ros_params import ConfigError, P, bounded_cleanup, declare_all
from scalf_msgs.msg import GaitRequest, GaitState
from scalf_tools.operator.teleop_core import (GAIT_NAMES, HELP, GaitView, KeyDecoder, TeleopConfig,
                                     TeleopCore, status_line)

RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
PARAMS = [
    P("vx_step", 0.1, "forward speed step per key [m/s]", 0.001, 5.0),
    P("vy_step", 0.05, "lateral speed step per key [m/s]", 0.001, 5.0),
    P("wz_step", 0.1, "yaw rate step per key [rad/s]", 0.001, 5.0),
    P("vx_max", 4.0, "largest forward command (the gait FSM limits per gait) [m/s]", 0.01,
      10.0),
    P("vx_min", -0.8, "most negative forward command [m/s]", -10.0, 0.0),
    P("vy_max", 0.3, "largest |lateral| command [m/s]", 0.01, 10.0),
    P("wz_max", 0.5, "largest |yaw rate| command [rad/s]", 0.01, 10.0),
    P("repeat_rate", 5.0, "re-publish /cmd_vel at this rate, 0 = only on keys [Hz]", 0.0,
      100.0),
    P("status_rate", 5.0, "status line refresh rate [Hz]", 0.5, 50.0),
]
NOT_A_TTY = ("teleop_keyboard: stdin is not a terminal; run it in an interactive terminal "
             "(e.g. `ros2 run scalf_tools teleop_keyboard` in its own window), not from a "
             "pipe or a launch file without a tty")


class TeleopNode(Node):
    """Publishes the operator's command and keeps the newest /gait_state (raw)."""

    def __init__(self) -> None:
        super().__init__("teleop_keyboard")
        self.p = declare_all(self, PARAMS)
        try:
            cfg = TeleopConfig(**{k: self.p[k] for k in (
                "vx_step", "vy_step", "wz_step", "vx_max", "vx_min", "vy_max", "wz_max")})
        except ValueError as exc:
            raise ConfigError(f"parameters of node 'teleop_keyboard': {exc}") from None
        self.core = TeleopCore(cfg)
        self.lock = threading.Lock()
        self.pub_cmd = self.create_publisher(Twist, "/cmd_vel", RELIABLE)
        self.pub_gait = self.create_publisher(GaitRequest, "/gait_request", RELIABLE)
        self.estop_client = self.create_client(SetBool, "/estop")
        self.reset_client = self.create_client(Trigger, "/gait_fsm/reset_fall")
        self.answers: list[str] = []   # service answers, printed by the key loop
        self._gait_raw: bytes | None = None
        self.last_status = ""
        self._fsm_checked = -1e9
        self._fsm = False
        # Raw: /gait_state comes at the control rate; it is deserialized only for display.
        self.create_subscription(GaitState, "/gait_state", self._on_gait_state, RELIABLE,
                                 raw=True)
        if self.p["repeat_rate"] > 0.0:
            self.create_timer(1.0 / self.p["repeat_rate"], self.publish_cmd)

    def _on_gait_state(self, data: bytes) -> None:
        self._gait_raw = data

    def publish_cmd(self) -> None:
        """Publish the current command on /cmd_vel."""
        with self.lock:
            vx, vy, wz = self.core.command
        m = Twist()
        m.linear.x, m.linear.y, m.angular.z = vx, vy, wz
        self.pub_cmd.publish(m)

    def publish_gait(self, gait: int) -> None:
        """Publish one /gait_request."""
        m = GaitRequest()
        m.header.stamp = self.get_clock().now().to_msg()
        m.gait = gait
        self.pub_gait.publish(m)

    def call(self, client, request, what: str) -> str:
        """Send a service request (the answer is printed when it comes); '' or why not."""
        if not client.service_is_ready():
            return f" ({what}: no {client.srv_name} service in the graph)"
        fut = client.call_async(request)

        def done(f) -> None:
            resp = f.result()
            with self.lock:
                self.answers.append(f"{what}: {resp.message}" if resp is not None
                                    else f"{what}: no answer")
        fut.add_done_callback(done)
        return ""

    def gait_view(self) -> GaitView | None:
        """The newest /gait_state, or None."""
        data = self._gait_raw
        if data is None:
            return None
        g = deserialize_message(data, GaitState)
        return GaitView(gait=g.gait, requested=g.requested,
                        cmd_vel=(g.cmd_vel.linear.x, g.cmd_vel.linear.y, g.cmd_vel.angular.z),
                        transition=g.transition_in_progress, reason=g.transition_reason,
                        t=g.header.stamp.sec + 1e-9 * g.header.stamp.nanosec)

    def fsm_connected(self) -> bool:
        """True when a node named gait_fsm subscribes to /gait_request (checked once a
        second: a graph query)."""
        now = time.monotonic()
        if now - self._fsm_checked >= 1.0:
            self._fsm_checked = now
            self._fsm = any(i.node_name == "gait_fsm" for i in
                            self.get_subscriptions_info_by_topic("/gait_request"))
        return self._fsm

    def on_key(self, key: str, out: TextIO) -> bool:
        """Apply one key; False when the operator quits."""
        with self.lock:
            action = self.core.handle(key)
        if action.publish_cmd:
            self.publish_cmd()
        if action.gait is not None:
            self.publish_gait(action.gait)
            if not self.fsm_connected():
                action.message += " (no gait_fsm subscribed to /gait_request yet)"
        if action.estop is not None:
            action.message += self.call(self.estop_client, SetBool.Request(data=action.estop),
                                        "/estop")
        if action.reset_fall:
            action.message += self.call(self.reset_client, Trigger.Request(),
                                        "/gait_fsm/reset_fall")
        if action.show_help:
            _println(out, HELP)
        if action.message:
            _println(out, f"[teleop] {action.message}")
        return not action.quit


def _println(out: TextIO, text: str) -> None:
    out.write("\r\x1b[K" + text.replace("\n", "\r\n") + "\r\n")
    out.flush()


def _status(node: TeleopNode, out: TextIO, force: bool = False) -> None:
    """Redraw the status line (only when it changed, unless `force`)."""
    with node.lock:
        line = status_line(node.core, node.gait_view(), node.fsm_connected())
    width = shutil.get_terminal_size((120, 24)).columns
    line = line[: max(20, width - 1)]
    if force or line != node.last_status:
        node.last_status = line
        out.write("\r" + line + "\x1b[K")
        out.flush()


class RawTerminal:
    """Context manager: terminal `fd` without line buffering and echo; restored on exit."""

    def __init__(self, fd: int) -> None:
        self.fd = fd
        self.saved: list[Any] | None = None

    def __enter__(self) -> "RawTerminal":
        self.saved = termios.tcgetattr(self.fd)
        mode = termios.tcgetattr(self.fd)
        mode[3] &= ~(termios.ICANON | termios.ECHO)   # lflag; ISIG stays: Ctrl-C = SIGINT
        mode[6][termios.VMIN] = 1
        mode[6][termios.VTIME] = 0
        termios.tcsetattr(self.fd, termios.TCSAFLUSH, mode)
        return self

    def __exit__(self, *exc: object) -> None:
        if self.saved is not None:
            termios.tcsetattr(self.fd, termios.TCSADRAIN, self.saved)


def run(node: TeleopNode, fd: int, out: TextIO, stop: threading.Event) -> None:
    """Read keys from `fd` until quit, EOF or `stop`; then send a zero command."""
    decoder = KeyDecoder()
    period = 1.0 / node.p["status_rate"]
    _println(out, HELP)
    _status(node, out)
    try:
        while not stop.is_set():
            ready, _, _ = select.select([fd], [], [], period)
            keys: list[str] = []
            if ready:
                data = os.read(fd, 64)
                if not data:  # the terminal went away
                    break
                keys = decoder.feed(data.decode("utf-8", errors="replace"))
            else:
                keys = decoder.flush()
            if not all(node.on_key(k, out) for k in keys):
                break
            with node.lock:
                answers, node.answers = node.answers, []
            for a in answers:
                _println(out, f"[teleop] {a}")
            _status(node, out, force=bool(keys))
    finally:
        with node.lock:
            node.core.stop()
        node.publish_cmd()
        node.pub_cmd.wait_for_all_acked(Duration(seconds=1.0))
        _status(node, out, force=True)
        out.write("\r\n")
        out.flush()


def main(args: list[str] | None = None) -> None:
    """Entry point: `ros2 run scalf_tools teleop_keyboard`."""
    fd = sys.stdin.fileno()
    if not os.isatty(fd):
        print(NOT_A_TTY, file=sys.stderr)
        sys.exit(2)
    stop = threading.Event()
    # A thread sets the event: the handler runs in the main thread, possibly inside a
    # set() of an earlier signal that holds the event's lock (ros_params.request_stop).
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, lambda *_: threading.Thread(target=stop.set, daemon=True).start())
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # noqa: BLE001 - rcl reports bad --ros-args here
        print(f"[FATAL] could not start: {exc}".splitlines()[0], file=sys.stderr)
        sys.exit(2)
    node: TeleopNode | None = None
    executor = SingleThreadedExecutor()
    spinner: threading.Thread | None = None
    code = 0
    try:
        node = TeleopNode()
        executor.add_node(node)
        spinner = threading.Thread(target=executor.spin, daemon=True)
        spinner.start()
        with RawTerminal(fd):
            run(node, fd, sys.stdout, stop)
    except ConfigError as exc:
        print(f"[FATAL] {exc}", file=sys.stderr)
        code = 2
    finally:
        executor.shutdown(timeout_sec=1.0)
        if spinner is not None:
            spinner.join(timeout=2.0)
        with bounded_cleanup():
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
    if code:
        sys.exit(code)
    print(f"[teleop] bye (last request: "
          f"{GAIT_NAMES.get(node.core.requested, 'none') if node else 'none'})")


if __name__ == "__main__":
    main()
