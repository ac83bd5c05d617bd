"""State estimator node: a thin adapter around `EstimatorCore` (IMU + leg kinematics KF).

Subscribes only to sensor topics (/joint_states, /imu, /foot_contacts) and, optionally
(`use_gait_state`), to /gait_state for the planned stance. Contact trust comes from the
measured normal load of each foot (`contact_trust`) and, with that option, the gait plan. It
never reads /ground_truth. When the three sensor messages of one sim tick (same stamp) are
in, it runs one update and publishes /odom (nav_msgs/Odometry, `odom` -> `base_link`, twist
in `base_link`) and /torso_state (scalf_msgs/TorsoState), both with the sensors' stamp.

Start-up: the filter waits until `min_stance_feet_ready` feet touch the ground; /odom is
published from then on (`TorsoState.ready` tells).

Faults (TorsoState.faults): the core flags rejected IMU samples, contacts the kinematics
contradict and slips; the node adds FAULT_CONTACT for a tick whose contact flag disagrees
with the foot's load (`contact_flag_mismatch`: a flag under less than `flag_min_load`, or
none above `trust_force_high`), and says so once.
"""

from __future__ import annotations

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu, JointState

from scalf_description.liveliness import with_lease, watch
from scalf_description.params import JOINT_NAMES, joint_order
from scalf_description.ros_params import (
    LOCKSTEP_QOS, ConfigError, P, declare_all, declare_dataclass, load_robot, robot_params_param,
    run_node, share_file, spin_events, stamp_to_ns)
from scalf_estimator.contacts import ContactDebounce, contact_flag_mismatch, contact_trust
from scalf_estimator.estimator_config import EstimatorConfig
from scalf_estimator.estimator_core import EstimatorCore
from scalf_estimator.estimator_types import FAULT_CONTACT
from scalf_estimator.torso_state_msg import fill_torso_state_msg
from scalf_msgs.msg import FootContacts, GaitState, TorsoState

# Deep queues (the sim's are 100 too): off the lockstep path, or on a loaded machine, the
# node may fall behind by many ticks; it must still see every IMU sample, since in a
# flight nothing else tells where the torso goes.
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
NODE_PARAMS = [
    robot_params_param(),
    P("odom_frame", "odom", "world frame id (REP-105)", read_only=True),
    P("base_frame", "base_link", "torso frame id (REP-105)", read_only=True),
    P("control_rate", 500.0, "nominal tick rate, used for the first dt [Hz]", 50.0, 2000.0),
    # Off by default: /gait_state of tick k-1 races the sensors of tick k, so using it would
    # make lockstep runs depend on scheduling; the normal-load trust covers lift-off.
    P("use_gait_state", False, "lower the trust of feet the gait FSM plans in swing"),
    P("swing_contact_trust", 0.3, "trust of a contact the gait plans as swing [-]", 0.0, 1.0),
    P("contact_debounce_ticks", 3, "a contact counts after this many consecutive ticks [-]",
      1, 50),
    P("trust_force_low", 30.0, "a contact below this normal load is not trusted [N]", 0.0,
      5000.0),
    P("trust_force_high", 150.0, "full contact trust above this normal load [N]", 0.0,
      5000.0),
    P("flag_min_load", 0.5, "a contact flag with less normal load is a sensor fault [N] "
      "(no flag above trust_force_high too)", 0.0, 5000.0),
]


class EstimatorNode(Node):
    """ROS adapter of EstimatorCore."""

    def __init__(self) -> None:
        super().__init__("estimator")
        self.p = declare_all(self, NODE_PARAMS)
        robot = load_robot(self.p["robot_params_file"])
        cfg = declare_dataclass(self, EstimatorConfig,
                                share_file("scalf_estimator", "config/estimator.yaml"))
        try:
            self.core = EstimatorCore(robot, cfg)
        except ValueError as exc:
            raise ConfigError(f"estimator configuration: {exc}") from None
        self.debounce = ContactDebounce(self.p["contact_debounce_ticks"])
        self.odom_ns = -1  # tick of the last published /odom
        self.idx: np.ndarray | None = None
        self.names: list[str] = []
        self.js: dict[int, JointState] = {}
        self.imu: dict[int, Imu] = {}
        self.fc: dict[int, FootContacts] = {}
        self.last_ns = -1
        self.published = False
        self.planned_stance: np.ndarray | None = None
        self.trust = np.ones(4)
        self.odom = Odometry()
        self.odom.header.frame_id = self.p["odom_frame"]
        self.odom.child_frame_id = self.p["base_frame"]
        self.ts = TorsoState()
        self.ts.header.frame_id = self.p["odom_frame"]
        self.pub_odom = self.create_publisher(Odometry, "/odom", RELIABLE)
        self.pub_ts = self.create_publisher(TorsoState, "/torso_state", LOCKSTEP_QOS)
        self.create_subscription(JointState, "/joint_states",
                                 lambda m: self._on(self.js, m), with_lease(RELIABLE),
                                 event_callbacks=watch(self, "/joint_states", "the sim"))
        self.create_subscription(Imu, "/imu", lambda m: self._on(self.imu, m), RELIABLE)
        self.create_subscription(FootContacts, "/foot_contacts",
                                 lambda m: self._on(self.fc, m), RELIABLE)
        if self.p["use_gait_state"]:
            self.create_subscription(GaitState, "/gait_state", self._on_gait,
                                     LOCKSTEP_QOS)
        self.warned: set[str] = set()

    def _on_gait(self, msg: GaitState) -> None:
        self.planned_stance = np.array(msg.stance, dtype=bool)

    def _on(self, buf: dict, msg) -> None:
        ns = stamp_to_ns(msg.header.stamp)
        if ns == self.last_ns and buf is self.js and self.published:
            # The sim re-sends its current tick while it waits for the first command, so
            # that late joiners see it: pass the answer on in the same way (a VMC started
            # after this tick was processed would otherwise wait for ever). Consumers drop
            # stamps they already processed, so this changes nothing for them.
            self.pub_ts.publish(self.ts)
            if self.odom_ns == ns:  # only an estimate that was published for this tick
                self.pub_odom.publish(self.odom)
            return
        if ns <= self.last_ns:
            return  # a re-sent tick already processed
        buf[ns] = msg
        if ns in self.js and ns in self.imu and ns in self.fc:
            self._update(ns)

    def _joint_arrays(self, js: JointState) -> tuple[np.ndarray, np.ndarray] | None:
        names = list(js.name)
        if names != self.names:
            try:
                self.idx = joint_order(names)
            except ValueError:
                if "names" not in self.warned:
                    self.warned.add("names")
                    self.get_logger().error(f"/joint_states lacks joints of {JOINT_NAMES}")
                return None
            self.names = names
        return (np.asarray(js.position, dtype=float)[self.idx],
                np.asarray(js.velocity, dtype=float)[self.idx])

    def _update(self, ns: int) -> None:
        js, imu, fc = self.js.pop(ns), self.imu.pop(ns), self.fc.pop(ns)
        for buf in (self.js, self.imu, self.fc):  # drop anything older
            for k in [k for k in buf if k < ns]:
                del buf[k]
        dt = (ns - self.last_ns) * 1e-9 if self.last_ns >= 0 else 1.0 / self.p["control_rate"]
        self.last_ns = ns
        arrays = self._joint_arrays(js)
        if arrays is None:
            return
        q, qd = arrays
        o = imu.orientation
        quat = np.array([o.w, o.x, o.y, o.z])
        gyro = np.array([imu.angular_velocity.x, imu.angular_velocity.y,
                         imu.angular_velocity.z])
        acc = np.array([imu.linear_acceleration.x, imu.linear_acceleration.y,
                        imu.linear_acceleration.z])
        contact = self.debounce.update(fc.contact)
        trust = contact_trust([f.z for f in fc.force], contact, self.p["trust_force_low"],
                              self.p["trust_force_high"], self.planned_stance,
                              self.p["swing_contact_trust"], out=self.trust)
        out = self.core.update(ns * 1e-9, dt, quat, gyro, acc, q, qd, contact, trust,
                               imu_stamp=stamp_to_ns(imu.header.stamp) * 1e-9,
                               contact_raw4=fc.contact)
        force = [(f.x, f.y, f.z) for f in fc.force]
        mismatch = contact_flag_mismatch(force, fc.contact, self.p["flag_min_load"],
                                         self.p["trust_force_high"])
        if mismatch.any() and "flag" not in self.warned:
            self.warned.add("flag")
            i = int(np.argmax(mismatch))
            self.get_logger().warning(
                f"foot {i}: contact flag {bool(fc.contact[i])} with {force[i][2]:.1f} N of "
                "normal load: a faulty contact sensor, flagged FAULT_CONTACT in /torso_state "
                "(reported once)")
        self._publish(js.header.stamp, out, FAULT_CONTACT if mismatch.any() else 0)

    def _publish(self, stamp, out, extra_faults: int = 0) -> None:
        ts = self.ts
        ts.header.stamp = stamp
        self.pub_ts.publish(fill_torso_state_msg(ts, out, extra_faults))
        self.published = True
        if not out.ready:
            return
        m = self.odom
        m.header.stamp = stamp
        pp, po = m.pose.pose.position, m.pose.pose.orientation
        pp.x, pp.y, pp.z = (float(v) for v in out.position)
        po.w, po.x, po.y, po.z = (float(v) for v in out.quat_wxyz)
        tl, ta = m.twist.twist.linear, m.twist.twist.angular
        tl.x, tl.y, tl.z = (float(v) for v in out.velocity_body)
        ta.x, ta.y, ta.z = (float(v) for v in out.angular_velocity_body)
        pc = np.zeros(36)
        pc.reshape(6, 6)[:3, :3] = out.position_covariance
        m.pose.covariance = pc.tolist()
        self.odom_ns = stamp_to_ns(stamp)
        self.pub_odom.publish(m)


def main(args: list[str] | None = None) -> None:
    """Entry point: `ros2 run scalf_estimator estimator`."""
    run_node(EstimatorNode, spin_events, args)


if __name__ == "__main__":
    main()
