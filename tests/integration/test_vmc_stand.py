"""Stance VMC over ROS: sim + estimator + vmc, each started with `ros2 run`, lockstep.

The robot stands up from the crouched spawn, holds the stand, recovers from a lateral push and
tracks height commands. The same run in the in-process harness gives the same trajectory.
"""

from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile, ReliabilityPolicy
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import JointState

from graph_helpers import NO_GAIT_NODES
from harness import wait_for
from scalf_description.kinematics import LegKinematics
from scalf_description.params import load_robot_params
from scalf_description.ros_params import LOCKSTEP_QOS
from scalf_msgs.msg import FootContacts, ForceDistribution, LegTargets

QOS = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)  # a slow probe loses nothing
ROBOT = load_robot_params()
KIN = LegKinematics(ROBOT)


def _ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def _start_graph(graph) -> None:
    graph.start("scalf_sim", "sim", params={"spawn": "crouch", "command_timeout": 2.0})
    graph.start("scalf_estimator", "estimator")
    graph.start("scalf_vmc", "vmc", params=NO_GAIT_NODES)


def _clock(probe) -> float:
    m = probe.last("/ground_truth/odom")
    return _ns(m) * 1e-9 if m is not None else 0.0


def _push_at(probe, t: float, fy: float) -> None:
    pub = probe.node.create_publisher(WrenchStamped, "/disturbance", QOS)
    w = WrenchStamped()
    w.header.stamp.sec, w.header.stamp.nanosec = int(t), int(round((t % 1.0) * 1e9))
    w.wrench.force.y = fy
    wait_for(lambda: pub.get_subscription_count() > 0, 10.0, "the sim to subscribe")
    pub.publish(w)


def _feet_world(gt: Odometry, js: JointState) -> np.ndarray:
    p, o = gt.pose.pose.position, gt.pose.pose.orientation
    r = Rotation.from_quat([o.x, o.y, o.z, o.w])
    body = KIN.foot_in_body_all(np.asarray(js.position))
    return r.apply(body) + np.array([p.x, p.y, p.z])


def _rpy(m: Odometry) -> np.ndarray:
    o = m.pose.pose.orientation
    return Rotation.from_quat([o.x, o.y, o.z, o.w]).as_euler("xyz")


def test_stand_hold_push_and_height(graph, probe) -> None:
    """Stand 10 s (< 1 cm, < 0.5 deg); 800 N push recovered in 2 s; +-5 cm height tracked."""
    for topic, typ in (("/ground_truth/odom", Odometry), ("/joint_states", JointState),
                       ("/foot_contacts", FootContacts),
                       ("/force_distribution", ForceDistribution)):
        probe.subscribe(topic, typ, QOS)
    height = {"h": ROBOT.stand_height}
    tgt_pub = probe.node.create_publisher(LegTargets, "/leg_targets", LOCKSTEP_QOS)

    def planner(msg: Odometry) -> None:  # the test plays the planner: height targets
        lt = LegTargets()
        lt.header.stamp = msg.header.stamp
        lt.height = height["h"]
        tgt_pub.publish(lt)
    probe.node.create_subscription(Odometry, "/odom", planner, QOS)
    _start_graph(graph)
    wait_for(lambda: _clock(probe) >= 12.0, 120.0, "12 s of standing")
    gt = {_ns(m): m for m in probe.snapshot("/ground_truth/odom")}
    hold = [gt[k] for k in sorted(gt) if 2.0e9 <= k <= 12.0e9]
    z = np.array([m.pose.pose.position.z for m in hold])
    rp = np.degrees(np.abs(np.array([_rpy(m)[:2] for m in hold])))
    print(f"stand 2-12 s: height error max {1000 * np.abs(z - 0.81).max():.2f} mm, "
          f"roll/pitch max {rp.max():.4f} deg")
    assert np.abs(z - ROBOT.stand_height).max() < 0.01
    assert rp.max() < 0.5

    _push_at(probe, 12.5, 800.0)
    wait_for(lambda: _clock(probe) >= 15.0, 120.0, "the push and 2.3 s after it")
    gt = {_ns(m): m for m in probe.snapshot("/ground_truth/odom")}
    js = {_ns(m): m for m in probe.snapshot("/joint_states")}
    after = [k for k in sorted(gt) if 12.5e9 <= k <= 15.0e9]
    roll = np.degrees(np.array([_rpy(gt[k])[0] for k in after]))
    t_after = np.array(after) * 1e-9
    late = np.abs(roll[t_after >= 14.5])
    print(f"push 800 N: peak roll {np.abs(roll).max():.3f} deg, max |roll| 2 s after "
          f"{late.max():.4f} deg")
    assert late.max() < 0.5
    fc = [m for m in probe.snapshot("/foot_contacts") if 12.5e9 <= _ns(m) <= 15.0e9]
    assert all(all(m.contact) for m in fc), "a foot left the ground"
    k0, k1 = after[0], after[-1]
    slip = np.linalg.norm((_feet_world(gt[k1], js[k1]) - _feet_world(gt[k0], js[k0]))[:, :2],
                          axis=1)
    print(f"foot slip during the push: {np.round(100 * slip, 2)} cm")
    assert slip.max() <= 0.02

    for h_cmd in (ROBOT.stand_height + 0.05, ROBOT.stand_height - 0.05):
        height["h"] = h_cmd
        t0 = _clock(probe)
        wait_for(lambda: _clock(probe) >= t0 + 2.0, 120.0, f"2 s at height {h_cmd}")
        z_now = probe.last("/ground_truth/odom").pose.pose.position.z
        print(f"height command {h_cmd:.3f} m: reached {z_now:.4f} m")
        assert abs(z_now - h_cmd) < 0.01
    fd = probe.snapshot("/force_distribution")
    solve = np.array([m.solve_time for m in fd if m.status == ForceDistribution.STATUS_SOLVED])
    print(f"QP solve time over {len(solve)} ticks: median {1e6 * np.median(solve):.1f} us, "
          f"p99 {1e6 * np.percentile(solve, 99):.1f} us; fallbacks {fd[-1].fallback_count}")
    assert fd[-1].fallback_count == 0


def test_in_process_harness_matches_ros(graph, probe) -> None:
    """Stand-up and a push: the in-process harness reproduces the ROS trajectory."""
    from scalf_tools.inprocess import InProcessHarness

    probe.subscribe("/ground_truth/odom", Odometry, QOS)
    # The sim re-sends tick 0 until the first command: let the probe see it before the
    # controllers start, so it records the run from its first tick.
    graph.start("scalf_sim", "sim", params={"spawn": "crouch", "command_timeout": 2.0})
    wait_for(lambda: probe.count("/ground_truth/odom") > 0, 30.0, "tick 0 at the probe")
    graph.start("scalf_estimator", "estimator")
    graph.start("scalf_vmc", "vmc", params=NO_GAIT_NODES)
    _push_at(probe, 1.5, 800.0)
    wait_for(lambda: _clock(probe) >= 3.0, 120.0, "3 s of sim time")
    gt = {_ns(m): m for m in probe.snapshot("/ground_truth/odom")}
    print(f"ground truth received: {len(gt)} ticks, {min(gt) * 1e-9:.3f}-{max(gt) * 1e-9:.3f} s")
    h = InProcessHarness(spawn="crouch")
    h.push(1.5, [0.0, 800.0, 0.0], 0.2)
    ros, local = [], []
    for _ in range(1500):
        log = h.tick()
        k = int(round(log.t * 1e9))
        if k in gt:
            p = gt[k].pose.pose.position
            ros.append((p.x, p.y, p.z))
            local.append(log.gt_position)
    diff = np.abs(np.array(ros) - np.array(local)).max()
    print(f"in-process vs ROS over {len(ros)} ticks: max torso position difference {diff:.3e} m")
    assert len(ros) >= 1400
    assert math.isfinite(diff) and diff < 1e-6
