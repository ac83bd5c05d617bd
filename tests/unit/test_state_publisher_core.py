"""The state publisher's core: transforms for /tf and /tf_static, and its input checks."""
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
import yaml
from scalf_description.kinematics import LegKinematics
from scalf_description.params import JOINT_NAMES, LEG_NAMES, load_robot_params
from scalf_description.state_publisher_core import (
    BadInput, StatePublisherConfig, StatePublisherCore, default_config_path, frame_mismatch,
    load_state_publisher_config)
from scalf_description.urdf import IMU_LINK, RANGE_LINK, link_name, quat_to_matrix

# The worktree's file (an installed share file may be another checkout's).
CONFIG = Path(__file__).resolve().parents[2] / "src/scalf_description/config/state_publisher.yaml"
FEET = [link_name(leg, "foot") for leg in LEG_NAMES]


@pytest.fixture(scope="module")
def robot():
    return load_robot_params()


EVERY = StatePublisherConfig(publish_frequency=0.0)  # /tf for every input


def _compose(transforms, root, frame):
    """Pose (rotation, translation) of `frame` in `root` along the chain of `transforms`."""
    by_child = {t.child: t for t in transforms}
    rot, pos = np.eye(3), np.zeros(3)
    while frame != root:
        t = by_child[frame]
        r = quat_to_matrix(t.quat_wxyz)
        rot, pos = r @ rot, r @ pos + np.asarray(t.translation)
        frame = t.parent
    return rot, pos


def test_composed_foot_transforms_equal_the_kinematics(robot):
    core = StatePublisherCore(robot, EVERY)
    kin = LegKinematics(robot)
    rng = np.random.default_rng(7)
    order = rng.permutation(len(JOINT_NAMES))  # a message's joint order need not be ours
    names = [JOINT_NAMES[k] for k in order]
    worst = 0.0
    for tick in range(300):
        q = rng.uniform(robot.joint_lower, robot.joint_upper)
        moving = core.joint_tick(tick, names, q[order])
        assert moving is not None
        tf = moving + core.static_transforms()
        feet = np.stack([_compose(tf, "base_link", foot)[1] for foot in FEET])
        worst = max(worst, np.max(np.abs(feet - kin.foot_in_body_all(q))))
    assert worst < 1e-9
    # the stimulus mattered: another configuration moves the feet by centimetres
    q2 = robot.home_q + 0.1
    tf = core.joint_tick(1000, JOINT_NAMES, q2) + core.static_transforms()
    moved = _compose(tf, "base_link", FEET[0])[1] - kin.foot_in_body(0, robot.home_q[:3])
    assert np.linalg.norm(moved) > 0.01


def test_static_and_moving_transforms_split_the_tree(robot):
    core = StatePublisherCore(robot)
    static = core.static_transforms()
    moving = core.joint_tick(0, JOINT_NAMES, robot.home_q)
    assert {t.child for t in static} == set(FEET) | {IMU_LINK, RANGE_LINK}
    assert [t.child for t in moving] == [j.child for j in core.tree.movable]
    assert len(moving) == len(JOINT_NAMES) == 12
    children = [t.child for t in static + moving]
    assert len(children) == len(set(children))
    assert set(children) == {lk.name for lk in core.tree.links} - {"base_link"}
    assert "<robot" in core.urdf and 'name="rf_knee"' in core.urdf


def test_odom_and_ground_truth_poses_pass_through(robot):
    core = StatePublisherCore(robot)
    p, q = (1.5, -0.25, 0.8), (0.9, 0.1, -0.3, 0.2)
    (t,) = core.odom_tick(5, p, q)
    assert (t.parent, t.child, t.translation, t.quat_wxyz) == ("odom", "base_link", p, q)
    (g,) = core.ground_truth_tick(5, (0.0, 1.0, 2.0), (1.0, 0.0, 0.0, 0.0))
    assert (g.parent, g.child, g.translation) == ("odom", "ground_truth/base_link",
                                                  (0.0, 1.0, 2.0))
    # configured frames
    cfg = StatePublisherConfig(odom_frame="world", base_frame="torso", ground_truth_frame="",
                               publish_frequency=0.0)
    core = StatePublisherCore(robot, cfg)
    (t,) = core.odom_tick(5, p, q)
    assert (t.parent, t.child) == ("world", "torso")
    assert core.tree.base_link == "torso" and '<link name="torso">' in core.urdf
    assert core.joint_tick(0, JOINT_NAMES, robot.home_q)[0].parent == "torso"
    assert core.ground_truth_tick(5, p, q) is None


def test_a_repeated_stamp_is_not_published_again(robot):
    core = StatePublisherCore(robot, EVERY)
    assert core.joint_tick(10, JOINT_NAMES, robot.home_q) is not None
    assert core.joint_tick(10, JOINT_NAMES, robot.home_q) is None
    assert core.joint_tick(12, JOINT_NAMES, robot.home_q) is not None
    pose = ((0.0, 0.0, 0.8), (1.0, 0.0, 0.0, 0.0))
    assert core.odom_tick(10, *pose) is not None  # streams are separate
    assert core.odom_tick(10, *pose) is None
    assert core.ground_truth_tick(10, *pose) is not None


def test_publish_frequency_keeps_the_first_tick_of_each_window(robot):
    """At 50 Hz from 500 Hz inputs: one tick in ten, the same ticks for every stream, and
    `due` answers before the input is passed without using up the tick."""
    core = StatePublisherCore(robot)  # the default: 50 Hz
    assert core.cfg.publish_frequency == 50.0
    pose = ((0.0, 0.0, 0.8), (1.0, 0.0, 0.0, 0.0))
    period = 2_000_000  # 500 Hz ticks [ns]
    published = {"joints": [], "odom": [], "ground_truth": []}
    for k in range(100):
        ns = 1_000_000_000 + k * period
        due = {s: core.due(s, ns) for s in published}
        assert due == {s: core.due(s, ns) for s in published}  # asking records nothing
        got = {"joints": core.joint_tick(ns, JOINT_NAMES, robot.home_q),
               "odom": core.odom_tick(ns, *pose),
               "ground_truth": core.ground_truth_tick(ns, *pose)}
        for s, out in got.items():
            assert (out is not None) == due[s], (s, k)
            if out is not None:
                published[s].append(k)
    assert published["joints"] == list(range(0, 100, 10))
    assert published["odom"] == published["ground_truth"] == published["joints"]
    # a stream that starts mid-window waits for the window's tick: the estimate's first
    # tick is rarely the joints'
    late = StatePublisherCore(robot)
    for k in range(30):
        ns = k * period
        assert late.joint_tick(ns, JOINT_NAMES, robot.home_q) is not None or k % 10
        if k >= 7:
            assert (late.odom_tick(ns, *pose) is not None) == (k in (10, 20)), k
    # a re-sent tick is not due again; a stamp back in time (a restarted sim) is
    last = 1_000_000_000 + 90 * period
    assert not core.due("joints", last)
    assert core.due("joints", 0) and core.joint_tick(0, JOINT_NAMES, robot.home_q)
    # the stimulus mattered: with publish_frequency 0 every one of those ticks is due
    every = StatePublisherCore(robot, EVERY)
    assert all(every.joint_tick(1_000_000_000 + k * period, JOINT_NAMES, robot.home_q)
               for k in range(100))


def test_cdr_header_stamp_is_read_without_deserializing():
    """scalf_description.cdr.header_stamp_ns against rclpy's serialization, both byte
    orders' headers, and refused bytes."""
    serialization = pytest.importorskip("rclpy.serialization")
    from nav_msgs.msg import Odometry
    from scalf_description.cdr import header_stamp_ns
    from sensor_msgs.msg import JointState

    for msg in (JointState(name=list(JOINT_NAMES), position=[0.5] * 12), Odometry()):
        msg.header.stamp.sec, msg.header.stamp.nanosec = 1234, 567_000_001
        msg.header.frame_id = "odom"
        data = serialization.serialize_message(msg)
        assert header_stamp_ns(data) == 1234 * 10**9 + 567_000_001
    big = bytes([0, 0, 0, 0]) + (7).to_bytes(4, "big") + (9).to_bytes(4, "big")
    assert header_stamp_ns(big) == 7 * 10**9 + 9
    for bad in (b"", data[:8], bytes([0, 7]) + data[2:]):
        with pytest.raises(ValueError, match="not a CDR message"):
            header_stamp_ns(bad)


def test_bad_joint_states_and_poses_are_refused(robot):
    core = StatePublisherCore(robot)
    with pytest.raises(BadInput, match="rf_knee") as e:
        core.joint_tick(0, JOINT_NAMES[:-1] + ("rf_kneee",), robot.home_q)
    assert e.value.kind == "joint_names"
    with pytest.raises(BadInput, match="12 names but 11 positions") as e:
        core.joint_tick(0, JOINT_NAMES, robot.home_q[:11])
    assert e.value.kind == "joint_names"
    q = robot.home_q.copy()
    q[4] = np.nan
    with pytest.raises(BadInput, match="lf_hip_pitch") as e:
        core.joint_tick(0, JOINT_NAMES, q)
    assert e.value.kind == "joint_values"
    for p, quat in (((0.0, np.inf, 0.0), (1.0, 0.0, 0.0, 0.0)),
                    ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0))):
        with pytest.raises(BadInput) as e:
            core.odom_tick(0, p, quat)
        assert e.value.kind == "pose"
    # a refused message does not use up its stamp
    assert core.joint_tick(0, JOINT_NAMES, robot.home_q) is not None


def test_frame_mismatch_names_the_topic():
    assert frame_mismatch("/odom", "odom", "base_link", "odom", "base_link") is None
    assert frame_mismatch("/ground_truth/odom", "odom", "base_link", "odom") is None
    text = frame_mismatch("/odom", "map", "base_link", "odom", "base_link")
    assert text is not None and "/odom" in text and "'map'" in text
    assert frame_mismatch("/odom", "odom", "torso", "odom", "base_link") is not None


def test_config_file_matches_the_defaults_and_bad_values_are_refused():
    params = yaml.safe_load(CONFIG.read_text())["/**"]["ros__parameters"]
    assert set(params) == {f.name for f in fields(StatePublisherConfig)}
    assert load_state_publisher_config(CONFIG) == StatePublisherConfig()
    assert default_config_path().name == CONFIG.name
    with pytest.raises(ValueError, match="unknown"):
        StatePublisherConfig.from_mapping({"odom_frame": "odom", "bse_frame": "x"})
    with pytest.raises(ValueError, match="base_frame must not be empty"):
        StatePublisherConfig(base_frame="")
    with pytest.raises(ValueError, match="must differ"):
        StatePublisherConfig(ground_truth_frame="base_link")
    for bad in (-1.0, float("nan"), float("inf"), "50", True):
        with pytest.raises(ValueError, match="publish_frequency"):
            StatePublisherConfig(publish_frequency=bad)


def test_tf_message_filler_converts_the_quaternion_order():
    pytest.importorskip("tf2_msgs.msg", reason="tf2_msgs not built (scripts/setup.sh)")
    from builtin_interfaces.msg import Time
    from scalf_description.tf_convert import TfMessageFiller
    from scalf_description.urdf import FrameTransform

    filler = TfMessageFiller()
    stamp = Time(sec=3, nanosec=4)
    two = [FrameTransform("a", "b", (1.0, 2.0, 3.0), (0.5, 0.1, 0.2, 0.3)),
           FrameTransform("b", "c", (4.0, 5.0, 6.0), (1.0, 0.0, 0.0, 0.0))]
    msg = filler.fill(two, stamp)
    assert len(msg.transforms) == 2
    t = msg.transforms[0]
    assert (t.header.frame_id, t.child_frame_id, t.header.stamp) == ("a", "b", stamp)
    r = t.transform.rotation
    assert (r.x, r.y, r.z, r.w) == (0.1, 0.2, 0.3, 0.5)
    assert t.transform.translation.z == 3.0
    msg = filler.fill(two[1:], Time(sec=9))
    assert len(msg.transforms) == 1 and msg.transforms[0].child_frame_id == "c"
    assert msg.transforms[0].header.stamp.sec == 9
