"""Seeing the robot over ROS (issue 22): the state publisher's /robot_description, /tf_static
and /tf, and the Foxglove live view of a running graph, read by a real WebSocket client.

The graph is the stance graph (sim, estimator, VMC: the robot stands up and stands) plus the
state publisher and the bridge on a free localhost port. The client checks the advertised
schemas, subscribes and decodes what it receives as the ROS types.
"""

from __future__ import annotations

import re

import numpy as np
from rclpy.serialization import deserialize_message
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from graph_helpers import NO_GAIT_NODES
from harness import wait_for
from scalf_description.kinematics import LegKinematics
from scalf_description.params import JOINT_NAMES, LEG_NAMES, load_robot_params
from scalf_msgs.msg import FootContacts
from scalf_tools.evaluation.tf_check import TfTree
from scalf_tools.foxglove.ws_client import FoxgloveClient

ROBOT = load_robot_params()


def _start(graph) -> str:
    """The stance graph, the state publisher and the bridge; returns the bridge's URL."""
    graph.start("scalf_sim", "sim", params={"command_timeout": 2.0})
    graph.start("scalf_estimator", "estimator")
    graph.start("scalf_description", "state_publisher")
    bridge = graph.start("scalf_tools", "foxglove_bridge", params={"port": 0})
    graph.start("scalf_vmc", "vmc", params=NO_GAIT_NODES)
    found: list[str] = []

    def serving() -> bool:
        m = re.search(r"serving (ws://127\.0\.0\.1:\d+)", bridge.log())
        if m:
            found.append(m.group(1))
        return bool(m)
    wait_for(serving, 60.0, "the bridge's 'serving ws://127.0.0.1:PORT' line")
    return found[0]


def test_live_view_serves_tf_and_foot_forces_with_ros_schemas(graph) -> None:
    url = _start(graph)
    with FoxgloveClient(url) as client:
        want = {"/tf": "tf2_msgs/msg/TFMessage", "/tf_static": "tf2_msgs/msg/TFMessage",
                "/foot_contacts": "scalf_msgs/msg/FootContacts",
                "/robot_description": "std_msgs/msg/String"}
        for topic, schema in want.items():
            ch = client.wait_channel(topic, timeout=60.0)
            assert (ch.schema_name, ch.schema_encoding, ch.encoding) == (schema, "ros2msg",
                                                                         "cdr"), ch
        assert "geometry_msgs/TransformStamped[] transforms" in client.channels()["/tf"].schema

        # /tf: decoded as the ROS type; the joints' transforms and, once the estimate is
        # ready (the robot stood up), odom -> base_link. Collected until both were seen.
        tree = TfTree()
        joint_children: set[str] = set()
        odom_stamps: list[int] = []

        def got_tf() -> bool:
            for r in client.receive("/tf", 20, timeout=1.0):
                msg = deserialize_message(r.payload, TFMessage)
                for ts in msg.transforms:
                    if ts.header.frame_id == "odom" and ts.child_frame_id == "base_link":
                        odom_stamps.append(ts.header.stamp.sec * 10**9 + ts.header.stamp.nanosec)
                    else:
                        joint_children.add(ts.child_frame_id)
                tree.add(msg, static=False)
            return bool(odom_stamps) and len(joint_children) >= len(JOINT_NAMES)
        wait_for(got_tf, 120.0, "/tf with the joints and odom -> base_link over the bridge")
        assert {f"{leg}_{part}_link" for leg in LEG_NAMES
                for part in ("hip", "thigh", "shank")} <= joint_children

        static = client.receive("/tf_static", 1, timeout=30.0)
        assert static, "no /tf_static over the bridge"
        tree.add(deserialize_message(static[0].payload, TFMessage), static=True)
        assert {f"{leg}_foot" for leg in LEG_NAMES} <= set(tree.static)

        # The robot stands: the foot forces carry its weight (the stimulus happened).
        contacts = client.receive("/foot_contacts", 5, timeout=30.0)
        assert len(contacts) == 5 and contacts[0].schema_name == "scalf_msgs/msg/FootContacts"
        fc = deserialize_message(contacts[-1].payload, FootContacts)
        fz = sum(f.z for f in fc.force)
        assert 0.5 * ROBOT.total_mass * 9.81 < fz < 2.0 * ROBOT.total_mass * 9.81, fz

    # A client that connects later still gets the latched URDF and static transforms.
    with FoxgloveClient(url) as late:
        desc = late.receive("/robot_description", 1, timeout=30.0)
        assert desc, "a late client got no /robot_description"
        urdf = deserialize_message(desc[0].payload, String).data
        assert urdf.lstrip().startswith("<?xml") or "<robot" in urdf
        assert all(f'joint name="{j}"' in urdf for j in JOINT_NAMES)
        assert late.receive("/tf_static", 1, timeout=30.0)


def test_state_publisher_tf_matches_the_leg_kinematics(graph, probe) -> None:
    """/tf base_link -> every foot at a tick equals the leg kinematics of that tick's
    /joint_states (the tree built from the URDF source, checked against robot.yaml)."""
    from geometry_msgs.msg import WrenchStamped
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    kin = LegKinematics(ROBOT)
    qos = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    probe.subscribe("/tf", TFMessage, qos)
    probe.subscribe("/tf_static", TFMessage, latched)
    probe.subscribe("/joint_states", JointState, qos)
    graph.start("scalf_sim", "sim", params={"spawn": "crouch", "command_timeout": 2.0})
    graph.start("scalf_estimator", "estimator")
    graph.start("scalf_description", "state_publisher")
    graph.start("scalf_vmc", "vmc", params=NO_GAIT_NODES)
    def sim_t() -> float:
        m = probe.last("/joint_states")
        return m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 if m is not None else -1.0
    wait_for(lambda: probe.count("/tf_static") > 0 and sim_t() >= 1.0, 120.0,
             "/tf_static and 1 s of sim time")
    # The stimulus: a 1500 N lateral push 0.5 s ahead; the legs comply, so the check below
    # sees many poses, not one.
    t_push = sim_t() + 0.5
    push = probe.node.create_publisher(WrenchStamped, "/disturbance", qos)
    wait_for(lambda: push.get_subscription_count() > 0, 30.0, "the sim's /disturbance")
    w = WrenchStamped()
    w.header.stamp.sec, w.header.stamp.nanosec = int(t_push), int((t_push % 1.0) * 1e9)
    w.wrench.force.y = 1500.0
    push.publish(w)
    wait_for(lambda: sim_t() >= t_push + 1.5, 120.0, "1.5 s after the push")
    tree = TfTree()
    tree.add(probe.last("/tf_static"), static=True)
    for m in probe.snapshot("/tf"):
        tree.add(m, static=False)
    checked = 0
    poses = []
    for js in probe.snapshot("/joint_states"):  # the ticks with /tf (publish_frequency)
        ns = js.header.stamp.sec * 10**9 + js.header.stamp.nanosec
        if ns not in tree.dynamic.get("rf_hip_link", {}) or ns < t_push * 1e9:
            continue
        poses.append(np.asarray(js.position))
        idx = [list(js.name).index(n) for n in JOINT_NAMES]
        feet = kin.foot_in_body_all(np.asarray(js.position)[idx])
        for i, leg in enumerate(LEG_NAMES):
            p, _ = tree.lookup("base_link", f"{leg}_foot", ns)
            assert np.linalg.norm(p - feet[i]) < 1e-6, (leg, p, feet[i])
        checked += 1
    assert checked >= 50, f"only {checked} ticks after the push had /tf and /joint_states"
    moved = float(np.ptp(poses, axis=0).max())
    assert moved > 0.01, f"the joints moved only {moved:.4f} rad after the push"
    print(f"/tf vs kinematics: {checked} ticks after the push, joints moved {moved:.3f} rad")
