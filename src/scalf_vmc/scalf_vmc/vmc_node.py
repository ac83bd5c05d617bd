"""VMC node: a thin adapter around `VmcCore` (stance QP + swing springs, paper §2.3).

Per sim tick k it waits for /joint_states and /torso_state of that tick (the estimate, the
same numbers as /odom in a form that is cheaper to deserialize), computes the torques and
publishes /joint_commands with the same stamp (the sim's lockstep waits for it),
/torso_wrench (eq. 10, base_link) and /force_distribution.

Gait inputs come from the previous tick: /gait_state (stance mask, gain ramps) and
/leg_targets (swing foot targets, torso targets). With no gait FSM or planner running the VMC
holds a stand. Once a source has been seen, lockstep determinism requires its message of
tick k-1 before tick k is computed; the VMC waits for it at most `input_wait` (wall). A source
whose newest message is older than `input_timeout` (sim time) is stale: the VMC says so once
and holds a stand with all four feet in stance; it never keeps walking blind.

Before the estimator is ready (no ground contact yet) the legs are held at the stand pose by
a joint PD (`StandSupervisor`).
"""

from __future__ import annotations

import time

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from scalf_description.params import JOINT_NAMES
from scalf_description.ros_params import (
    ConfigError, P, declare_all, declare_nested, load_robot, load_ros_params_section,
    robot_params_param, run_node, share_file, spin_events, stamp_to_ns)
from scalf_msgs.msg import ForceDistribution, GaitState, LegTargets as LegTargetsMsg, TorsoState
from scalf_vmc.bridge import (
    StandSupervisor, torso_state_from_estimate, velocity_force_scale)
from scalf_vmc.interfaces import LegTargets, TorsoTargets, rp_matrix
from scalf_vmc.vmc_core import VmcCore, vmc_gains_from_dict

RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)  # see sim_node.py
NODE_PARAMS = [
    robot_params_param(),
    P("control_rate", 500.0, "nominal control rate, for the first dt [Hz]", 50.0, 2000.0),
    P("input_timeout", 0.1, "gait/planner input older than this is stale [s, sim]", 0.004,
      10.0),
    P("input_wait", 0.2, "longest wall wait for the previous tick's gait inputs [s]", 0.0,
      10.0),
    P("lockstep_inputs", True, "wait for the previous tick's gait inputs (determinism)"),
    P("prestart_kp", 3000.0, "joint PD hold before the estimator is ready [N m/rad]", 0.0,
      1.0e5),
    P("prestart_kd", 80.0, "joint PD hold before the estimator is ready [N m s/rad]", 0.0,
      1.0e4),
    P("base_frame", "base_link", "torso frame id (REP-105)", read_only=True),
]
_STATUS = {"solved": ForceDistribution.STATUS_SOLVED,
           "no_stance": ForceDistribution.STATUS_NO_STANCE}


class VmcNode(Node):
    """ROS adapter of VmcCore."""

    def __init__(self) -> None:
        super().__init__("vmc")
        self.p = declare_all(self, NODE_PARAMS)
        robot = load_robot(self.p["robot_params_file"])
        cfg_path = share_file("scalf_vmc", "config/vmc.yaml")
        gains_dict = declare_nested(self, "vmc", load_ros_params_section(cfg_path, "vmc"),
                                    "VMC gain, documented in config/vmc.yaml")
        try:
            self.core = VmcCore(robot, vmc_gains_from_dict(gains_dict, "vmc parameters"))
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        self.supervisor = StandSupervisor(robot, self.p["prestart_kp"], self.p["prestart_kd"])
        self.period_ns = int(round(1e9 / self.p["control_rate"]))
        self.idx: np.ndarray | None = None
        self.names: list[str] = []
        self.js: dict[int, JointState] = {}
        self.ts: dict[int, TorsoState] = {}
        self.gait: GaitState | None = None
        self.targets: LegTargetsMsg | None = None
        self.seen_gait = self.seen_targets = False
        self.waiting_since: float | None = None
        self.last_ns = -1
        self.stale_reported: set[str] = set()
        self.leg_targets = LegTargets(position=np.zeros((4, 3)), velocity=np.zeros((4, 3)))
        self.torso_targets = TorsoTargets()
        self.cmd = JointState()
        self.cmd.name = list(JOINT_NAMES)
        self.wrench = WrenchStamped()
        self.wrench.header.frame_id = self.p["base_frame"]
        self.fd = ForceDistribution()
        self.fd.header.frame_id = self.p["base_frame"]
        self.pub_cmd = self.create_publisher(JointState, "/joint_commands", RELIABLE)
        self.pub_wrench = self.create_publisher(WrenchStamped, "/torso_wrench", RELIABLE)
        self.pub_fd = self.create_publisher(ForceDistribution, "/force_distribution", RELIABLE)
        self.create_subscription(JointState, "/joint_states",
                                 lambda m: self._on(self.js, m), RELIABLE)
        self.create_subscription(TorsoState, "/torso_state",
                                 lambda m: self._on(self.ts, m), RELIABLE)
        self.create_subscription(GaitState, "/gait_state", self._on_gait, RELIABLE)
        self.create_subscription(LegTargetsMsg, "/leg_targets", self._on_targets, RELIABLE)
        self.create_timer(0.02, self._on_wait_timer)

    # ------------------------------------------------------------------ inputs
    def _on_gait(self, msg: GaitState) -> None:
        self.gait, self.seen_gait = msg, True
        self._try_compute()

    def _on_targets(self, msg: LegTargetsMsg) -> None:
        self.targets, self.seen_targets = msg, True
        self._try_compute()

    def _on(self, buf: dict, msg) -> None:
        ns = stamp_to_ns(msg.header.stamp)
        if ns <= self.last_ns:
            return
        buf[ns] = msg
        self._try_compute()

    def _ready_tick(self) -> int | None:
        """The newest tick whose sensor-side inputs are complete, or None."""
        for ns in sorted(self.js):
            if ns in self.ts:
                return ns
        return None

    def _gait_inputs_current(self, ns: int) -> bool:
        """True when every seen gait source has delivered tick k-1 (or is stale)."""
        if not self.p["lockstep_inputs"]:
            return True
        prev = ns - self.period_ns
        for seen, msg in ((self.seen_gait, self.gait), (self.seen_targets, self.targets)):
            if seen and stamp_to_ns(msg.header.stamp) < prev:
                if self._stale(msg, ns):
                    continue
                return False
        return True

    def _stale(self, msg, ns: int) -> bool:
        return msg is not None and (ns - stamp_to_ns(msg.header.stamp)) > \
            self.p["input_timeout"] * 1e9

    def _try_compute(self, force: bool = False) -> None:
        ns = self._ready_tick()
        if ns is None:
            return
        if not force and not self._gait_inputs_current(ns):
            if self.waiting_since is None:
                self.waiting_since = time.monotonic()
            return
        self.waiting_since = None
        self._compute(ns)

    def _on_wait_timer(self) -> None:
        if self.waiting_since is not None and \
                time.monotonic() - self.waiting_since > self.p["input_wait"]:
            self._try_compute(force=True)

    # ------------------------------------------------------------------ compute
    def _joint_arrays(self, js: JointState) -> tuple[np.ndarray, np.ndarray] | None:
        names = list(js.name)
        if names != self.names:
            try:
                self.idx = np.array([names.index(j) for j in JOINT_NAMES])
            except ValueError:
                self.get_logger().error(f"/joint_states lacks joints of {JOINT_NAMES}",
                                        once=True)
                return None
            self.names = names
        return (np.asarray(js.position, dtype=float)[self.idx],
                np.asarray(js.velocity, dtype=float)[self.idx])

    def _gait_view(self, ns: int) -> tuple[tuple[bool, ...], LegTargets | None,
                                           TorsoTargets | None]:
        """Stance mask and targets from the gait inputs, or a stand if missing/stale."""
        stance: tuple[bool, ...] = (True,) * 4
        legs: LegTargets | None = None
        torso: TorsoTargets | None = None
        if self.gait is not None:
            if self._stale(self.gait, ns):
                self._report_stale("/gait_state")
            else:
                self.stale_reported.discard("/gait_state")
                stance = tuple(bool(s) for s in self.gait.stance)
        if self.targets is not None:
            if self._stale(self.targets, ns):
                self._report_stale("/leg_targets")
                stance = (True,) * 4
            else:
                self.stale_reported.discard("/leg_targets")
                m = self.targets
                lt = self.leg_targets
                for i in range(4):
                    fp, fv = m.foot_position[i], m.foot_velocity[i]
                    lt.position[i] = (fp.x, fp.y, fp.z)
                    lt.velocity[i] = (fv.x, fv.y, fv.z)
                legs = lt if any(m.swing) else None
                tt = self.torso_targets
                tt.height, tt.height_rate = m.height, m.height_rate
                tt.vx, tt.vy, tt.yaw_rate = m.vx, m.vy, m.yaw_rate
                tt.roll, tt.pitch = m.roll, m.pitch
                tt.velocity_force_scale = 1.0 if self.gait is None else velocity_force_scale(
                    self.gait.step_frequency, self.gait.t_stand)
                torso = tt
        if "/gait_state" in self.stale_reported:
            stance, legs = (True,) * 4, None
        return stance, legs, torso

    def _report_stale(self, topic: str) -> None:
        if topic not in self.stale_reported:
            self.stale_reported.add(topic)
            self.get_logger().error(f"{topic} is stale (older than input_timeout="
                                    f"{self.p['input_timeout']} s): holding a stand")

    def _compute(self, ns: int) -> None:
        js, ts = self.js.pop(ns), self.ts.pop(ns)
        for buf in (self.js, self.ts):
            for k in [k for k in buf if k < ns]:
                del buf[k]
        dt = (ns - self.last_ns) * 1e-9 if self.last_ns >= 0 else 1.0 / self.p["control_rate"]
        self.last_ns = ns
        arrays = self._joint_arrays(js)
        if arrays is None:
            return
        q, qd = arrays
        report = None
        if not ts.ready:
            tau = self.supervisor.hold(q, qd)
        else:
            o, v = ts.orientation, ts.velocity_body
            state = torso_state_from_estimate(
                np.array(ts.position, dtype=float), np.array([o[3], o[0], o[1], o[2]]),
                np.array([v.x, v.y, v.z]), np.array(ts.angular_velocity, dtype=float),
                ts.height_above_ground)
            stance, legs, torso = self._gait_view(ns)
            ramps = None
            try:
                tau, report = self.core.compute(state, q, qd, stance, legs, torso, dt, ramps)
            except ValueError as exc:
                self.get_logger().error(f"VMC input rejected ({exc}): joint PD hold",
                                        throttle_duration_sec=1.0)
                tau = self.supervisor.hold(q, qd)
        self.cmd.header.stamp = js.header.stamp
        self.cmd.effort = tau.tolist()
        self.pub_cmd.publish(self.cmd)
        if report is not None:
            self._publish_report(js.header.stamp, report)

    def _publish_report(self, stamp, rep) -> None:
        r = rp_matrix(rep.roll, rep.pitch)
        fb = r.T @ rep.wrench[:3] if rep.frame == "yaw" else rep.wrench[:3]
        tb = r.T @ rep.wrench[3:] if rep.frame == "yaw" else rep.wrench[3:]
        w = self.wrench
        w.header.stamp = stamp
        w.wrench.force.x, w.wrench.force.y, w.wrench.force.z = (float(x) for x in fb)
        w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z = (float(x) for x in tb)
        self.pub_wrench.publish(w)
        fd = self.fd
        fd.header.stamp = stamp
        fd.status = _STATUS.get(rep.qp_status, ForceDistribution.STATUS_FALLBACK)
        fd.num_stance = int(sum(rep.stance_mask))
        fd.solve_time = float(rep.solve_time_us) * 1e-6
        fd.iterations = int(rep.iterations)
        fd.fallback_count = int(rep.fallback_count)
        bb = (r.T @ rep.b[:3], r.T @ rep.b[3:]) if rep.frame == "yaw" else (rep.b[:3],
                                                                             rep.b[3:])
        dw = fd.desired_wrench
        dw.force.x, dw.force.y, dw.force.z = (float(x) for x in bb[0])
        dw.torque.x, dw.torque.y, dw.torque.z = (float(x) for x in bb[1])
        for i in range(4):
            f = fd.desired_force[i]
            f.x, f.y, f.z = (float(x) for x in rep.forces_body[i])
        stance = np.array(rep.stance_mask, dtype=bool)
        f_sum = rep.forces[stance].sum(axis=0)
        t_sum = np.cross(rep.feet[stance], rep.forces[stance]).sum(axis=0)
        fd.residual_force = float(np.linalg.norm(f_sum - rep.b[:3]))
        fd.residual_torque = float(np.linalg.norm(t_sum - rep.b[3:]))
        self.pub_fd.publish(fd)


def main(args: list[str] | None = None) -> None:
    """Entry point: `ros2 run scalf_vmc vmc`."""
    run_node(VmcNode, spin_events, args)


if __name__ == "__main__":
    main()
