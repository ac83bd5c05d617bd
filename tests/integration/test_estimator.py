"""Estimator against ground truth: sim + estimator over ROS, IMU noise on.

The test's own PD commander holds a stand; the test pushes the robot sideways, then lifts it
with an upward push so it leaves the ground (a ballistic phase) and lands again.

The commander answers a tick only once the estimator has published its /torso_state for it,
so the estimator is on the lockstep path as in the graph (sim -> estimator -> vmc -> sim): a
loaded machine slows the run down instead of making the estimator drop ticks. The pushes
start at fixed sim times (the /disturbance header stamp), so the run is reproducible.
"""

from __future__ import annotations

import math
import threading

import numpy as np
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from harness import wait_for
from ros_helpers import KD, KP
from scalf_description.params import JOINT_NAMES, load_robot_params
from scalf_description.ros_params import LOCKSTEP_QOS
from scalf_msgs.msg import FootContacts, TorsoState

QOS = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)  # a slow probe loses nothing


def _ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


class EstimatorGatedPd:
    """PD-to-home /joint_commands for a tick once both its /joint_states and the
    estimator's /torso_state of the same stamp are in."""

    def __init__(self, probe) -> None:
        self.home = np.array(load_robot_params().home_q, dtype=float)
        self.count = 0
        self.last_stamp_ns = -1
        self.lock = threading.Lock()
        self.joints: dict[int, JointState] = {}
        self.estimated: set[int] = set()
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.pub = probe.node.create_publisher(JointState, "/joint_commands", LOCKSTEP_QOS)
        probe.node.create_subscription(JointState, "/joint_states", self._on_joints, qos)
        probe.node.create_subscription(TorsoState, "/torso_state", self._on_estimate, qos)

    def _on_joints(self, msg: JointState) -> None:
        with self.lock:
            self.joints[_ns(msg)] = msg
            self._answer(_ns(msg))

    def _on_estimate(self, msg: TorsoState) -> None:
        with self.lock:
            self.estimated.add(_ns(msg))
            self._answer(_ns(msg))

    def _answer(self, ns: int) -> None:
        if ns <= self.last_stamp_ns or ns not in self.joints or ns not in self.estimated:
            return
        js = self.joints[ns]
        q, qd = np.asarray(js.position), np.asarray(js.velocity)
        cmd = JointState()
        cmd.header.stamp = js.header.stamp
        cmd.name = list(JOINT_NAMES)
        cmd.effort = (KP * (self.home - q) - KD * qd).tolist()
        self.pub.publish(cmd)
        self.last_stamp_ns = ns
        self.count += 1
        self.joints = {k: v for k, v in self.joints.items() if k > ns}
        self.estimated = {k for k in self.estimated if k > ns}


def _push(probe, qos, force: tuple[float, float, float], t_start: float) -> None:
    """A /disturbance push (the sim's disturbance_duration, 0.2 s) from sim time t_start."""
    pub = probe.node.create_publisher(WrenchStamped, "/disturbance", qos)
    w = WrenchStamped()
    ns = int(round(t_start * 1e9))
    w.header.stamp.sec, w.header.stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
    w.wrench.force.x, w.wrench.force.y, w.wrench.force.z = force
    pub.publish(w)


def _rpy(q) -> tuple[float, float, float]:
    from scipy.spatial.transform import Rotation
    return tuple(Rotation.from_quat([q.x, q.y, q.z, q.w]).as_euler("xyz"))


def _world_vel(msg: Odometry) -> np.ndarray:
    from scipy.spatial.transform import Rotation
    q = msg.pose.pose.orientation
    v = msg.twist.twist.linear
    return Rotation.from_quat([q.x, q.y, q.z, q.w]).apply([v.x, v.y, v.z])


def test_estimator_tracks_ground_truth_through_push_and_flight(graph, probe) -> None:
    """Horizontal velocity RMS <= 0.10 m/s, height <= 2 cm, roll/pitch <= 0.5 deg.

    Height is the estimated height above ground (/torso_state) against the ground-truth torso
    z on flat ground at z = 0; /odom z itself may drift slowly (REP-105 allows it).
    """
    graph.start("scalf_sim", "sim", params={
        "imu_gyro_noise": 0.01, "imu_accel_noise": 0.2, "imu_orientation_noise": 0.002,
        "seed": 3, "command_timeout": 1.0})
    graph.start("scalf_estimator", "estimator")
    for topic, typ in (("/odom", Odometry), ("/ground_truth/odom", Odometry),
                       ("/torso_state", TorsoState), ("/foot_contacts", FootContacts)):
        probe.subscribe(topic, typ, QOS)
    cmd = EstimatorGatedPd(probe)
    wait_for(lambda: probe.count("/odom") > 0, 30.0, "the estimator to become ready")
    wait_for(lambda: cmd.count >= 500, 60.0, "1 s of standing")
    _push(probe, QOS, (0.0, 700.0, 0.0), 1.1)  # a PD stand tips over at ~2 kN
    wait_for(lambda: cmd.count >= 1250, 60.0, "1.5 s after the lateral push")
    _push(probe, QOS, (0.0, 0.0, 300.0 * 9.81 * 1.6), 2.6)  # lift: net 0.6 g up for 0.2 s
    wait_for(lambda: cmd.count >= 2300, 60.0, "2 s of flight and landing")
    gt = {_ns(m): m for m in probe.snapshot("/ground_truth/odom")}
    est = {_ns(m): m for m in probe.snapshot("/odom")}
    hag = {_ns(m): m.height_above_ground for m in probe.snapshot("/torso_state")}
    stamps = sorted(set(gt) & set(est))
    assert len(stamps) > 1500, f"{len(gt)} ground-truth, {len(est)} /odom, {len(hag)} /torso_state"
    # A real ballistic phase happened: every foot off the ground at once.
    fc = probe.snapshot("/foot_contacts")
    airborne = [m for m in fc if not any(m.contact)]
    assert len(airborne) * 0.002 >= 0.1, f"only {len(airborne)} airborne ticks"
    dv, dz, dang = [], [], []
    for s in stamps:
        g, e = gt[s], est[s]
        dv.append((_world_vel(g) - _world_vel(e))[:2])
        dz.append(g.pose.pose.position.z - hag[s])  # flat ground at z = 0
        rg, re_ = _rpy(g.pose.pose.orientation), _rpy(e.pose.pose.orientation)
        dang.append(max(abs(rg[0] - re_[0]), abs(rg[1] - re_[1])))
    rms_v = float(np.sqrt(np.mean(np.sum(np.square(dv), axis=1))))
    max_dz = float(np.max(np.abs(dz)))
    max_ang = math.degrees(float(np.max(dang)))
    t_dz, t_ang = (stamps[int(np.argmax(np.abs(x)))] * 1e-9 for x in (dz, dang))
    print(f"estimator vs ground truth: horizontal velocity RMS {rms_v:.4f} m/s, "
          f"max height error {max_dz * 100:.2f} cm (t = {t_dz:.3f} s), max roll/pitch "
          f"error {max_ang:.3f} deg (t = {t_ang:.3f} s), {len(airborne)} airborne ticks "
          f"(first t = {_ns(airborne[0]) * 1e-9 if airborne else math.nan:.3f} s), "
          f"{len(stamps)} ticks from t = {stamps[0] * 1e-9:.3f} s")
    assert rms_v <= 0.10
    assert max_dz <= 0.02
    assert max_ang <= 0.5
