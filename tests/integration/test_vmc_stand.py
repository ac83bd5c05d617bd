"""Stance VMC over ROS: sim + estimator + vmc, each started with `ros2 run`, lockstep.

The robot stands up from the crouched spawn and takes a lateral push; the in-process harness
gives the same trajectory bit for bit. The stand's hold, push recovery and height tracking
are checked in the harness (tests/unit/test_vmc_stand_inprocess.py).
"""

from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile, ReliabilityPolicy

from graph_helpers import NO_GAIT_NODES
from harness import wait_for

QOS = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)  # a slow probe loses nothing


def _ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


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


def test_the_vmc_of_the_realistic_robot_runs_its_torque_loop(graph, probe) -> None:
    """Started as the scenario runner starts it for --profile realistic (a second
    --params-file, config/vmc.realistic.yaml), the VMC node reports the file's torque loop
    gains on its parameter service; started for the ideal robot, the loop is off."""
    from rclpy.parameter_client import AsyncParameterClient

    from scalf_tools.operator.processes import ros_cmd
    from scalf_tools.scenario.params import profile_params

    names = ["vmc.torque_loop_gain_stance", "vmc.torque_loop_gain_swing"]
    want = profile_params("vmc", "realistic")
    assert want[names[0]] > 0.0 and want[names[1]] > 0.0     # the file turns the loop on
    got = {}
    for profile in ("realistic", "ideal"):
        cmd = ros_cmd("scalf_vmc", "vmc", {}, profile)
        files = [cmd[i + 1] for i, a in enumerate(cmd) if a == "--params-file"]
        graph.start("scalf_vmc", "vmc", "--ros-args", "-r", f"__node:=vmc_{profile}",
                    params_files=files, name=f"vmc_{profile}")
        client = AsyncParameterClient(probe.node, f"vmc_{profile}")
        assert client.wait_for_services(timeout_sec=60.0), f"vmc_{profile}'s parameters"
        future = client.get_parameters(names)
        wait_for(future.done, 30.0, f"vmc_{profile}'s parameter values")
        got[profile] = [v.double_value for v in future.result().values]
    assert got["realistic"] == [want[n] for n in names]
    assert got["ideal"] == [0.0, 0.0]
    graph.assert_running()
