"""Gait state machine node: a thin adapter around `scalf_gait_fsm.gait_core.GaitFsm`.

For every sim tick k for which /torso_state (the estimate; ready) and /foot_contacts have
arrived it steps the FSM and publishes /gait_state stamped t_k. It is off the lockstep
critical path: the VMC uses this message at tick k+1. The /terrain_range reading of tick k
is used when it has arrived (the sim publishes it before the estimator answers the tick;
the in-process harness uses the same tick's reading), else the newest one within
`range_timeout`, else none; it is not waited for (a wait on it stalled lockstep at start-up,
docs/robustness.md).
`scalf_gait_fsm.terrain_ahead.TerrainAhead` turns the reading, with the torso state, into
the terrain inclination (ahead and under the feet) of the FSM's terrain condition (§2.3.4);
invalid readings are counted and reported once per kind. /gait_request and /cmd_vel are
taken as the newest received; invalid values are rejected with one warning per kind (NaN,
inf, unknown gait; the FSM keeps the last valid command). A command beyond every gait's
limits is clamped with one warning. A request is passed to the core once, when it arrives
(the core keeps the last one).

A fall (`scalf_gait_fsm.fall_monitor`, run by the core on the estimate's attitude, height
above ground and speed, and the contact flags) is latched: the gait is STAND at once,
/gait_state carries `fallen` and `fall_reason` (the VMC crouches and damps), gait requests
are ignored, and an ERROR line says why. The `/gait_fsm/reset_fall` service
(std_srvs/Trigger) clears it; the robot then stands until the next request.
"""

from __future__ import annotations

import math

from geometry_msgs.msg import Twist
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Range
from std_srvs.srv import Trigger

from scalf_description.liveliness import publisher_matches, watch
from scalf_description.ros_params import (
    LOCKSTEP_QOS, ConfigError, P, declare_all, declare_dataclass, load_robot,
    robot_params_param, run_node, share_file, spin_events, stamp_to_ns)
from scalf_gait_fsm.gait_state_msg import fill_gait_state_msg
from scalf_gait_fsm.odom_state_msg import odom_state_from_msg
from scalf_gait_fsm.gait_config import GaitFsmConfig
from scalf_gait_fsm.gait_core import GaitFsm
from scalf_gait_fsm.gait_types import Gait, RequestedGait
from scalf_gait_fsm.terrain_ahead import TerrainAhead, TerrainAheadConfig, TerrainReading
from scalf_msgs.msg import FootContacts, GaitRequest, GaitState, TorsoState

RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)  # see sim_node.py
NODE_PARAMS = [
    robot_params_param(),
    P("control_rate", 500.0, "nominal tick rate, for the first dt [Hz]", 50.0, 2000.0),
]
# Ranges of the range sensor parameters (TerrainAheadConfig.validate checks the rest).
TERRAIN_RANGES = {"range_pitch": (0.01, 1.5), "range_position_x": (-2.0, 2.0),
                  "range_position_z": (-1.0, 1.0), "range_min": (0.0, 100.0),
                  "range_max": (0.01, 100.0), "range_min_run": (0.0, 5.0),
                  "range_hold_time": (0.0, 10.0), "range_timeout": (0.0, 10.0)}
_HANDLING = {"nan": "NaN", "no_return": "no return (inf)", "below_min": "below range_min",
             "above_max": "above range_max", "short_run": "a footprint less than "
             "range_min_run ahead of the front hips", "bad_state": "an unusable torso state",
             "missing": "no /terrain_range of this tick within range_timeout"}
_REQUESTS = {GaitRequest.STAND: RequestedGait.STAND, GaitRequest.TROT: RequestedGait.TROT,
             GaitRequest.FLYING_TROT: RequestedGait.FLYING_TROT,
             GaitRequest.AUTO: RequestedGait.AUTO}


def _fmt(cmd: tuple[float, float, float]) -> str:
    """(vx, vy, wz) for a log line."""
    return "(" + ", ".join(f"{v:g}" for v in cmd) + ")"


class GaitFsmNode(Node):
    """ROS adapter of GaitFsm."""

    def __init__(self) -> None:
        super().__init__("gait_fsm")
        self.p = declare_all(self, NODE_PARAMS)
        yaml_path = share_file("scalf_gait_fsm", "config/gait_fsm.yaml")
        cfg = declare_dataclass(self, GaitFsmConfig, yaml_path)
        tcfg = declare_dataclass(self, TerrainAheadConfig, yaml_path, TERRAIN_RANGES)
        robot = load_robot(self.p["robot_params_file"])
        try:
            self.core = GaitFsm(cfg)
            self.terrain = TerrainAhead.from_robot(tcfg, robot)
        except ValueError as exc:
            raise ConfigError(f"gait FSM configuration: {exc}") from None
        self.range_timeout_ns = int(round(tcfg.range_timeout * 1e9))
        # The widest (vx_min, vx_max, vy_max, wz_max) over the gaits: a command beyond it is
        # no gait's, and is clamped with one warning (within it the FSM clamps silently to
        # the active gait: an auto-mode command above the trot limit is normal).
        lims = [cfg.limits(g) for g in (Gait.TROT, Gait.FLYING_TROT)]
        self.envelope = (min(x[0] for x in lims), max(x[1] for x in lims),
                         max(x[2] for x in lims), max(x[3] for x in lims))
        self.request: RequestedGait | None = None
        self.cmd: tuple[float, float, float] | None = None
        self.odom: dict[int, TorsoState] = {}
        self.fc: dict[int, FootContacts] = {}
        self.rng: dict[int, float] = {}
        self.newest_range_ns: int | None = None  # None: no /terrain_range seen yet
        self.newest_range = math.inf  # its reading [m]
        self.last_ns = -1
        self.last_reason = ""
        self.msg = GaitState()
        self.pub = self.create_publisher(GaitState, "/gait_state", LOCKSTEP_QOS,
                                         event_callbacks=publisher_matches(self, "/gait_state"))
        self.create_subscription(GaitRequest, "/gait_request", self._on_request, RELIABLE)
        self.create_subscription(Twist, "/cmd_vel", self._on_cmd, RELIABLE)
        self.create_subscription(TorsoState, "/torso_state", self._on_torso, LOCKSTEP_QOS)
        self.create_subscription(FootContacts, "/foot_contacts", self._on_contacts,
                                 LOCKSTEP_QOS,
                                 event_callbacks=watch(self, "/foot_contacts", "the sim"))
        self.create_subscription(Range, "/terrain_range", self._on_range, RELIABLE)
        self.create_service(Trigger, "/gait_fsm/reset_fall", self._on_reset_fall)
        self.warned: set[str] = set()
        self.fallen = False

    def _warn_once(self, key: str, text: str) -> None:
        if key not in self.warned:
            self.warned.add(key)
            self.get_logger().warning(text)

    def _on_request(self, msg: GaitRequest) -> None:
        req = _REQUESTS.get(msg.gait)
        if req is None:
            self._warn_once(f"req{msg.gait}", f"/gait_request with unknown gait {msg.gait} "
                            "rejected (STAND=0, TROT=1, FLYING_TROT=2, AUTO=3)")
            return
        self.request = req

    def _on_reset_fall(self, _req: Trigger.Request, resp: Trigger.Response
                       ) -> Trigger.Response:
        was = self.core.fallen
        resp.message = self.core.reset_fall()
        resp.success = was
        self.get_logger().warning(f"/gait_fsm/reset_fall: {resp.message}")
        return resp

    def _on_cmd(self, msg: Twist) -> None:
        cmd = (msg.linear.x, msg.linear.y, msg.angular.z)
        if any(math.isnan(v) for v in cmd):
            self._warn_once("nan", f"/cmd_vel {_fmt(cmd)} with NaN rejected: keeping the last "
                            "valid command (reported once)")
            return
        if any(math.isinf(v) for v in cmd):
            self._warn_once("inf", f"/cmd_vel {_fmt(cmd)} with inf rejected: keeping the last "
                            "valid command (reported once)")
            return
        vx_lo, vx_hi, vy_max, wz_max = self.envelope
        if not (vx_lo <= cmd[0] <= vx_hi and abs(cmd[1]) <= vy_max and abs(cmd[2]) <= wz_max):
            self._warn_once("limits", f"/cmd_vel {_fmt(cmd)} is beyond every gait's limits "
                            f"(vx [{vx_lo:g}, {vx_hi:g}] m/s, |vy| <= {vy_max:g} m/s, |wz| <= "
                            f"{wz_max:g} rad/s): clamped to the active gait's limits "
                            "(reported once)")
        self.cmd = cmd

    def _trace_start(self, topic: str, msg, extra: str = "") -> None:
        """Debug log of the inputs that arrive before the first step (a start-up that never
        steps shows which tick's input is missing): `--log-level gait_fsm:=debug`."""
        if self.last_ns < 0:
            self.get_logger().debug(f"before the first step: {topic} of "
                                    f"{stamp_to_ns(msg.header.stamp) * 1e-9:.3f} s{extra}")

    def _on_torso(self, msg: TorsoState) -> None:
        self._trace_start("/torso_state", msg, f" (ready {msg.ready})")
        if msg.ready:
            self._on(self.odom, msg)

    def _on_contacts(self, msg: FootContacts) -> None:
        self._trace_start("/foot_contacts", msg)
        self._on(self.fc, msg)

    def _on_range(self, msg: Range) -> None:
        ns = stamp_to_ns(msg.header.stamp)
        if self.newest_range_ns is None or ns > self.newest_range_ns:
            self.newest_range_ns = ns
            self.newest_range = float(msg.range)
        if ns > self.last_ns:
            self.rng[ns] = float(msg.range)

    def _on(self, buf: dict, msg, value=None) -> None:
        ns = stamp_to_ns(msg.header.stamp)
        if ns <= self.last_ns:
            return
        buf[ns] = msg if value is None else value
        # The range reading is not waited for: a lockstep wait on it stalled the graph at
        # start-up (docs/architecture.md §3, docs/robustness.md). The tick's own reading is
        # used when it is here (the sim publishes it before the estimator answers the tick),
        # else the newest within range_timeout.
        if ns in self.odom and ns in self.fc:
            self._step(ns)

    def _terrain(self, t: float, odom: TorsoState, rng: float | None) -> TerrainReading:
        """Terrain inclination of this tick; the first invalid reading of a kind is logged."""
        before = dict(self.terrain.counts)
        o = odom.orientation
        reading = self.terrain.update(t, rng, (o[3], o[0], o[1], o[2]),
                                      odom.height_above_ground, odom.terrain_pitch)
        for kind, n in self.terrain.counts.items():
            if kind == "missing" and self.newest_range_ns is None:
                continue  # counted; not a fault before the sensor's first reading
            if n > before[kind] and f"range:{kind}" not in self.warned:
                self.warned.add(f"range:{kind}")
                self.get_logger().warning(
                    f"/terrain_range: {_HANDLING[kind]} at t = {t:.3f} s (range {rng}): no "
                    f"slope ahead from it (the last valid one is held for range_hold_time); "
                    f"counted, reported once per kind")
        return reading

    def _step(self, ns: int) -> None:
        odom, fc = self.odom.pop(ns), self.fc.pop(ns)
        rng = self.rng.pop(ns, None)
        if rng is None and self.newest_range_ns is not None and \
                ns - self.range_timeout_ns <= self.newest_range_ns <= ns:
            rng = self.newest_range
        for buf in (self.odom, self.fc, self.rng):
            for k in [k for k in buf if k < ns]:
                del buf[k]
        dt = (ns - self.last_ns) * 1e-9 if self.last_ns >= 0 else 1.0 / self.p["control_rate"]
        self.last_ns = ns
        t = ns * 1e-9
        gs = self.core.step(t, dt, tuple(bool(c) for c in fc.contact), self.request,
                            self.cmd, odom_state_from_msg(odom, self._terrain(t, odom, rng)))
        self.request = None  # passed once; the core keeps it
        for w in gs.warnings:
            self.get_logger().warning(w)
        if gs.fallen != self.fallen:
            self.fallen = gs.fallen
            if gs.fallen:
                self.get_logger().error(f"FALL detected at t = {t:.3f} s: {gs.fall_reason}; "
                                        "standing, requests ignored until "
                                        "/gait_fsm/reset_fall")
        # Log each transition or refusal once (its text carries live numbers).
        key = f"{int(gs.gait)}:{gs.transition_reason.split(':')[0]}"
        if gs.transition_reason and key != self.last_reason:
            self.last_reason = key
            self.get_logger().info(f"gait {int(gs.gait)}: {gs.transition_reason}")
        self.msg.header.stamp = odom.header.stamp
        self.pub.publish(fill_gait_state_msg(self.msg, gs))


def main(args: list[str] | None = None) -> None:
    """Entry point: `ros2 run scalf_gait_fsm gait_fsm`."""
    run_node(GaitFsmNode, spin_events, args)


if __name__ == "__main__":
    main()
